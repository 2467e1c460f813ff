// A scene's channels as the API shows them: the table (SBR_GetChannelInfo, SBR_FindChannel), a
// channel's value at a record.
#include "core/channels.h"
#include "core/error.h"
#include "core/scene.h"

#include <algorithm>
#include <cstring>

namespace sbr {

ChannelTable ChannelsOf(const sbr_svo& S)
{
    return S.Channels ? S.Channels->Table : BuiltinChannels(S.HasColour, S.HasNormal);
}

uint32_t BlockRecordCount(const sbr_svo& S, const Block& B)
{
    if (S.AttrStride) return uint32_t(B.Records().size() / S.AttrStride);
    if (!S.HasRecords()) return 0;
    // User channels only: a stream that holds a value per record says it, else the count an edit
    // kept (edit/group_records.h), else the block is as built.
    for (uint32_t St = 1; St < B.Streams.Count(); ++St)
        if (!B.Streams[St].Uniform)
            return uint32_t(B.Streams[St].Bytes.size() / ValueBytes(S.Channels->Table.Entries[S.Channels->Builtins + St - 1]));
    return B.Edit.Records != kNone ? B.Edit.Records : BuiltRecordCount(B);
}

void ReadChannelValue(const sbr_svo& S, uint32_t C, uint32_t Blk, uint32_t Index, ChannelValue& Out)
{
    std::memset(Out.Bytes, 0, sizeof Out.Bytes);
    const uint32_t Builtins = S.Channels ? S.Channels->Builtins : uint32_t(S.HasColour) + uint32_t(S.HasNormal);
    if (C >= Builtins)
    {
        const uint32_t Bytes = ValueBytes(S.Channels->Table.Entries[C]);
        if (Blk == kNoRecordBlock) std::memcpy(Out.Bytes, S.Channels->Root[C].Bytes, Bytes);
        else std::memcpy(Out.Bytes, S.StreamValue(Blk, C - Builtins + 1, Bytes, Index), Bytes);
        return;
    }
    // A built-in: colour is the first built-in when present.
    const bool Colour = S.HasColour && C == 0;
    if (Blk == kNoRecordBlock)
    {
        std::memcpy(Out.Bytes, &S.RootAttr[Colour ? 0 : 1], 4);
        return;
    }
    const uint8_t* Rec = S.Blocks[Blk]->Records().data() + size_t(Index) * S.AttrStride;
    std::memcpy(Out.Bytes, Rec + (Colour ? S.ColourOffset : S.NormalOffset), 4);
}

PublicChannels::PublicChannels(const sbr_channel_desc* Channels, uint32_t N)
{
    Count = Channels ? std::min(N, kMaxChannels + 1) : 0;
    for (uint32_t I = 0; I < Count; ++I)
    {
        const sbr_channel_desc& C = Channels[I];
        Descs[I].Name = C.Name;
        Descs[I].Type = uint32_t(C.Type);
        Descs[I].Components = C.Components;
        Descs[I].Reduction = uint32_t(C.Reduction);
        std::memcpy(Descs[I].Default.Bytes, &C.Default, sizeof Descs[I].Default.Bytes);
    }
}

} // namespace sbr

extern "C" {

SBR_API sbr_result SBR_GetChannelInfo(const sbr_svo* Scene, uint32_t Channel, sbr_channel_info* Out)
{
    return sbr::Guard("SBR_GetChannelInfo", [&]() -> sbr_result {
        if (!Scene || !Out) return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_GetChannelInfo: %s is NULL", !Scene ? "Scene" : "OutInfo");
        const sbr::ChannelTable T = sbr::ChannelsOf(*Scene);
        if (Channel >= T.Count)
            return sbr::Fail(SBR_ERROR_OUT_OF_RANGE, "SBR_GetChannelInfo: channel %u is outside the scene's %u channels", Channel,
                             T.Count);
        const sbr::Channel& C = T.Entries[Channel];
        *Out = sbr::ChannelInfoOf(C);
        const uint32_t Stream = C.Builtin ? 0u : Channel - (Scene->Channels ? Scene->Channels->Builtins : 0u) + 1u;
        for (const sbr::Block* B : Scene->Blocks)
        {
            const sbr::RecordStream& St = B->Streams[Stream];
            Out->Bytes += St.Bytes.size();
            Out->UniformBlocks += St.Uniform;
        }
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_FindChannel(const sbr_svo* Scene, const char* Name, uint32_t* OutChannel)
{
    return sbr::Guard("SBR_FindChannel", [&]() -> sbr_result {
        if (!Scene || !Name || !OutChannel)
            return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_FindChannel: %s is NULL", !Scene ? "Scene" : !Name ? "Name" : "OutChannel");
        const sbr::ChannelTable T = sbr::ChannelsOf(*Scene);
        const int I = sbr::FindChannel(T, Name);
        if (I < 0) return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_FindChannel: the scene has no channel \"%.64s\"", Name);
        *OutChannel = uint32_t(I);
        return SBR_OK;
    });
}

SBR_API uint16_t SBR_HalfFromFloat(float Value) { return sbr::FloatToHalf(Value); }
SBR_API float SBR_FloatFromHalf(uint16_t Half) { return sbr::HalfToFloat(Half); }

} // extern "C"
