// Adding and removing user channels of an existing scene (SBR_AddChannel, SBR_RemoveChannel;
// design docs/design/attributes.md, 2.5 and 2.11). A new channel costs one uniform stream per
// block holding its default, so it costs nothing until written (the first differing write
// expands a block's stream, edits/transaction.cpp). A scene that held no records yet is compacted
// first (its blocks then hold no free runs, so their rank directories are the built layout).
// Removing a channel drops its stream from every block; later channels move down by one. Both
// are all or nothing.
#include "edit/edit.h"

#include <cstring>

namespace sbr {

namespace {

sbr_result AddChannel(sbr_svo& S, const sbr_channel_desc& Desc, uint32_t& Out)
{
    const PublicChannels P(&Desc, 1);
    ChannelTable T = ChannelsOf(S);
    if (sbr_result R = AddChannels("SBR_AddChannel", T, P.Descs, 1)) return R;
    const uint32_t C = T.Count - 1;
    const Channel& Ch = T.Entries[C];
    const uint32_t K = ValueBytes(Ch);
    // Everything that may fail first: the scene's records (a geometry-only scene), the streams.
    if (!S.HasRecords())
    {
        if (S.Edit) CompactScene(S);
        for (Block* B : S.Blocks) BuildDirectory(*B);
    }
    Vec<RecordStream> New(HookAllocator<RecordStream>(&S.Mem));
    New.reserve(S.Blocks.size());
    for (Block* B : S.Blocks)
    {
        B->Streams.User.reserve(B->Streams.User.size() + 1);
        New.emplace_back(&S.Mem);
        New.back().Bytes.assign(Ch.Default.Bytes, Ch.Default.Bytes + K);
        New.back().Uniform = true;
    }
    if (!S.Channels) AttachChannels(S, T); // (the last allocation)
    // Nothing below fails.
    S.Channels->Table = T;
    S.Channels->Root[C] = Ch.Default;
    for (size_t I = 0; I < S.Blocks.size(); ++I) S.Blocks[I]->Streams.User.push_back(std::move(New[I]));
    if (S.Edit) DropCells(*S.Edit);
    Out = C;
    return SBR_OK;
}

sbr_result RemoveChannel(sbr_svo& S, uint32_t C)
{
    const ChannelTable T = ChannelsOf(S);
    if (C >= T.Count)
        return Fail(SBR_ERROR_OUT_OF_RANGE, "SBR_RemoveChannel: channel %u is outside the scene's %u channels", C, T.Count);
    if (T.Entries[C].Builtin)
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_RemoveChannel: channel %u (\"%s\") is a built-in", C, T.Entries[C].Name);
    SceneChannels& Sc = *S.Channels;
    const uint32_t St = C - Sc.Builtins + 1;
    for (Block* B : S.Blocks)
    {
        // The block's record count stays known once no stream holds a value per record.
        if (B->Edit.Records == kNone) B->Edit.Records = BlockRecordCount(S, *B);
        B->Streams.User.erase(B->Streams.User.begin() + (St - 1));
    }
    for (uint32_t I = C; I + 1 < Sc.Table.Count; ++I)
    {
        Sc.Table.Entries[I] = Sc.Table.Entries[I + 1];
        Sc.Root[I] = Sc.Root[I + 1];
    }
    --Sc.Table.Count;
    if (S.Edit) DropCells(*S.Edit);
    return SBR_OK;
}

} // namespace

} // namespace sbr

using namespace sbr;

extern "C" {

SBR_API sbr_result SBR_AddChannel(sbr_svo* Scene, const sbr_channel_desc* Desc, uint32_t* OutChannel)
{
    return Guard("SBR_AddChannel", [&]() -> sbr_result {
        if (!Scene || !Desc) return Fail(SBR_ERROR_NULL_POINTER, "SBR_AddChannel: %s is NULL", !Scene ? "Scene" : "Desc");
        uint32_t C = 0;
        if (sbr_result R = AddChannel(*Scene, *Desc, C)) return R;
        if (OutChannel) *OutChannel = C;
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_RemoveChannel(sbr_svo* Scene, uint32_t Channel)
{
    return Guard("SBR_RemoveChannel", [&]() -> sbr_result {
        if (!Scene) return Fail(SBR_ERROR_NULL_POINTER, "SBR_RemoveChannel: Scene is NULL");
        return RemoveChannel(*Scene, Channel);
    });
}

} // extern "C"
