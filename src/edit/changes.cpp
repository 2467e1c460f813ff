// Change tracking for GPU uploads: SBR_TakeChanges hands over the dirty ranges of the blocks the
// edits changed since the last call (and clears them), SBR_GetBlockData a block's arrays to copy
// them from.
#include "edit/edit.h"

#include <algorithm>
#include <vector>

using namespace sbr;

namespace {

// One range of R clipped to [0, Limit): the I-th, or [0, 0) where R has fewer.
void RangeOf(const DirtyRanges& R, uint32_t I, uint32_t Limit, uint32_t& Lo, uint32_t& Hi)
{
    Lo = Hi = 0;
    if (I < R.CountBelow(Limit))
    {
        Lo = R.R[I].Lo;
        Hi = std::min(R.R[I].Hi, Limit);
    }
}

// Entry I of block Bi (B) as a sbr_block_change or sbr_block_range: the block and its I-th node
// and far pointer ranges, the rest zero. Returns those ranges' bytes (NodeBytes per node).
template <class Entry> Entry NodeAndFarEntry(uint32_t Bi, const Block& B, uint32_t I, uint64_t NodeBytes, uint64_t& Bytes)
{
    Entry C{};
    C.Block = Bi;
    RangeOf(B.Edit.DirtyNodes, I, B.NextFreeSlot, C.NodeBegin, C.NodeEnd);
    RangeOf(B.Edit.DirtyFar, I, uint32_t(B.FarPtrs.size()), C.FarPtrBegin, C.FarPtrEnd);
    Bytes = uint64_t(C.NodeEnd - C.NodeBegin) * NodeBytes + uint64_t(C.FarPtrEnd - C.FarPtrBegin) * sizeof(FarPtr);
    return C;
}

// The take both SBR_TakeChanges and SBR_TakeBlockRanges make: the info, then (with Out) per
// changed block its entries through Emit(Block index, Block, entry I) and the lists cleared. A
// block has one entry per dirty range, the i-th entry holding its i-th node, far pointer and
// record range (empty where that array has fewer; the records' below RecordLimit(B) in
// DirtyAttr's units); at least one entry per block. Entries are counted and written by the same
// rule, so Capacity is checked first.
template <class LimitFn, class EmitFn>
sbr_result Take(const char* Function, sbr_svo* Scene, bool WithOut, size_t Capacity, sbr_change_info* Info,
                LimitFn RecordLimit, EmitFn Emit)
{
    auto Entries = [&](const Block& B) {
        return std::max<uint32_t>({1u, B.Edit.DirtyNodes.CountBelow(B.NextFreeSlot),
                                   B.Edit.DirtyFar.CountBelow(uint32_t(B.FarPtrs.size())),
                                   B.Edit.DirtyAttr.CountBelow(RecordLimit(B))});
    };
    if (!Scene || !Info) return Fail(SBR_ERROR_NULL_POINTER, "%s: %s is NULL", Function, !Scene ? "Scene" : "OutInfo");
    *Info = sbr_change_info{};
    Info->Blocks = uint32_t(Scene->Blocks.size());
    Info->RootBlock = Scene->Root.Blk;
    Info->RootSlot = Scene->Root.Slot;
    Info->UserRanges = Scene->UserChannels() ? 1 : 0;
    // The palette flag is taken with the list: by a call with Out, not by counting.
    Info->PaletteChanged = Scene->PaletteChanged;
    if (!Scene->Edit)
    {
        if (WithOut) Scene->PaletteChanged = false;
        return SBR_OK;
    }
    EditState& E = *Scene->Edit;
    Info->RootChanged = E.RootChanged;
    Info->Relaid = E.Relaid;
    uint64_t Total = 0;
    for (uint32_t Bi : E.Changed) Total += Entries(*Scene->Blocks[Bi]);
    Info->ChangedBlocks = Total;
    if (!WithOut) return SBR_OK; // count only
    if (Capacity < Total)
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: %llu change entries do not fit %zu entries", Function,
                    (unsigned long long)Total, Capacity);
    for (uint32_t Bi : E.Changed)
    {
        Block* B = Scene->Blocks[Bi];
        for (uint32_t I = 0, K = Entries(*B); I < K; ++I) Info->Bytes += Emit(Bi, *B, I);
        B->Edit.DirtyNodes.Clear();
        B->Edit.DirtyFar.Clear();
        B->Edit.DirtyAttr.Clear();
        B->Edit.StreamsChanged = 0;
        B->Edit.Listed = 0;
    }
    E.Changed.clear();
    E.RootChanged = 0;
    E.Relaid = 0;
    Scene->PaletteChanged = false;
    return SBR_OK;
}

} // namespace

extern "C" {

SBR_API sbr_result SBR_TakeChanges(sbr_svo* Scene, sbr_block_change* Out, size_t Capacity, sbr_change_info* Info)
{
    return Guard("SBR_TakeChanges", [&]() -> sbr_result {
        auto RecordLimit = [](const Block& B) { return uint32_t(B.Records().size()); };
        const uint64_t NodeBytes = Scene ? 4 + (Scene->AttrStride ? 4 : 0) : 0;
        size_t N = 0;
        return Take("SBR_TakeChanges", Scene, Out != nullptr, Capacity, Info, RecordLimit,
                    [&](uint32_t Bi, const Block& B, uint32_t I) {
                        uint64_t Bytes = 0;
                        sbr_block_change C = NodeAndFarEntry<sbr_block_change>(Bi, B, I, NodeBytes, Bytes);
                        RangeOf(B.Edit.DirtyAttr, I, uint32_t(B.Records().size()), C.AttrBegin, C.AttrEnd);
                        Out[N++] = C;
                        return Bytes + (C.AttrEnd - C.AttrBegin);
                    });
    });
}

SBR_API sbr_result SBR_TakeBlockRanges(sbr_svo* Scene, sbr_block_range* Out, size_t Capacity, sbr_change_info* Info)
{
    return Guard("SBR_TakeBlockRanges", [&]() -> sbr_result {
        // As SBR_TakeChanges, the record ranges in record indices: DirtyAttr's units
        // (DirtyRecordUnit) rounded out to whole records.
        const uint32_t Unit = Scene ? DirtyRecordUnit(*Scene) : 1;
        auto RecordLimit = [&](const Block& B) { return BlockRecordCount(*Scene, B) * Unit; };
        const uint64_t NodeBytes = Scene ? 4 + (Scene->HasRecords() ? 4 : 0) : 0;
        const uint32_t Builtins = Scene && Scene->Channels ? Scene->Channels->Builtins
                                                           : Scene ? uint32_t(Scene->HasColour) + uint32_t(Scene->HasNormal) : 0;
        size_t N = 0;
        return Take("SBR_TakeBlockRanges", Scene, Out != nullptr, Capacity, Info, RecordLimit,
                    [&](uint32_t Bi, const Block& B, uint32_t I) {
                        uint64_t Bytes = 0;
                        sbr_block_range C = NodeAndFarEntry<sbr_block_range>(Bi, B, I, NodeBytes, Bytes);
                        const uint32_t Records = BlockRecordCount(*Scene, B);
                        uint32_t Lo = 0, Hi = 0;
                        RangeOf(B.Edit.DirtyAttr, I, Records * Unit, Lo, Hi);
                        C.RecordBegin = Lo / Unit;
                        C.RecordEnd = std::min((Hi + Unit - 1) / Unit, Records);
                        // The channels whose streams hold a value per record: stream 0 (the built-ins)
                        // where it has bytes, each user stream that is not uniform.
                        uint64_t RecordBytes = 0;
                        if (C.RecordEnd > C.RecordBegin)
                        {
                            if (Scene->AttrStride)
                            {
                                C.ChannelMask |= (1u << Builtins) - 1;
                                RecordBytes += Scene->AttrStride;
                            }
                            for (uint32_t St = 1; St < B.Streams.Count(); ++St)
                                if (!B.Streams[St].Uniform)
                                {
                                    C.ChannelMask |= 1u << (Builtins + St - 1);
                                    RecordBytes += ValueBytes(Scene->Channels->Table.Entries[Builtins + St - 1]);
                                }
                        }
                        if (I == 0 && B.Edit.StreamsChanged) C.Flags |= SBR_RANGE_STREAMS_CHANGED;
                        Out[N++] = C;
                        return Bytes + uint64_t(C.RecordEnd - C.RecordBegin) * RecordBytes;
                    });
    });
}

SBR_API sbr_result SBR_GetBlockData(const sbr_svo* Scene, uint32_t Block, sbr_block_data* Out)
{
    return Guard("SBR_GetBlockData", [&]() -> sbr_result {
        if (!Scene || !Out) return Fail(SBR_ERROR_NULL_POINTER, "SBR_GetBlockData: %s is NULL", !Scene ? "Scene" : "OutData");
        if (Block >= Scene->Blocks.size())
            return Fail(SBR_ERROR_OUT_OF_RANGE, "SBR_GetBlockData: block %u of %zu", Block, Scene->Blocks.size());
        const sbr::Block* B = Scene->Blocks[Block];
        *Out = sbr_block_data{};
        Out->Nodes = B->Entries;
        Out->NodeCount = B->NextFreeSlot;
        Out->FarPtrs = reinterpret_cast<const uint32_t*>(B->FarPtrs.data());
        Out->FarPtrCount = uint32_t(B->FarPtrs.size());
        if (Scene->AttrStride)
        {
            // The per-node offsets the rank directory implies, in a per-thread copy.
            thread_local std::vector<uint32_t> Offsets;
            Offsets.resize(B->NextFreeSlot);
            for (uint32_t K = 0; K < B->NextFreeSlot; ++K) Offsets[K] = FirstRecord(*B, K);
            Out->AttrBase = Offsets.data();
        }
        Out->AttrRecords = B->Records().data();
        Out->AttrBytes = B->Records().size();
        return SBR_OK;
    });
}

} // extern "C"
