// Change tracking for GPU uploads: SBR_TakeChanges hands over the dirty ranges of the blocks the
// edits changed since the last call (and clears them), SBR_GetBlockData a block's arrays to copy
// them from.
#include "edit/edit.h"

#include <algorithm>
#include <vector>

using namespace sbr;

extern "C" {

SBR_API sbr_result SBR_TakeChanges(sbr_svo* Scene, sbr_block_change* Out, size_t Capacity, sbr_change_info* Info)
{
    return Guard("SBR_TakeChanges", [&]() -> sbr_result {
        if (!Scene || !Info) return Fail(SBR_ERROR_NULL_POINTER, "SBR_TakeChanges: %s is NULL", !Scene ? "Scene" : "OutInfo");
        *Info = sbr_change_info{};
        Info->Blocks = uint32_t(Scene->Blocks.size());
        Info->RootBlock = Scene->Root.Blk;
        Info->RootSlot = Scene->Root.Slot;
        // The palette flag is taken with the list: by a call with Out, not by counting.
        Info->PaletteChanged = Scene->PaletteChanged;
        if (!Scene->Edit)
        {
            if (Out) Scene->PaletteChanged = false;
            return SBR_OK;
        }
        EditState& E = *Scene->Edit;
        Info->RootChanged = E.RootChanged;
        Info->Relaid = E.Relaid;
        // A block has one entry per dirty range, the i-th entry holding its i-th node, far pointer
        // and record range (empty where that array has fewer); at least one entry per block.
        auto Entries = [&](const Block* B) {
            return std::max<uint32_t>({1u, B->Edit.DirtyNodes.CountBelow(B->NextFreeSlot),
                                       B->Edit.DirtyFar.CountBelow(uint32_t(B->FarPtrs.size())),
                                       B->Edit.DirtyAttr.CountBelow(uint32_t(B->Records().size()))});
        };
        uint64_t Total = 0;
        for (uint32_t Bi : E.Changed) Total += Entries(Scene->Blocks[Bi]);
        Info->ChangedBlocks = Total;
        if (!Out) return SBR_OK; // count only
        if (Capacity < Total)
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_TakeChanges: %llu change entries do not fit %zu entries",
                        (unsigned long long)Total, Capacity);
        const uint64_t NodeBytes = 4 + (Scene->AttrStride ? 4 : 0);
        size_t N = 0;
        for (uint32_t Bi : E.Changed)
        {
            Block* B = Scene->Blocks[Bi];
            auto Range = [](const DirtyRanges& R, uint32_t I, uint32_t Limit, uint32_t& Lo, uint32_t& Hi) {
                Lo = Hi = 0;
                if (I < R.CountBelow(Limit))
                {
                    Lo = R.R[I].Lo;
                    Hi = std::min(R.R[I].Hi, Limit);
                }
            };
            for (uint32_t I = 0, K = Entries(B); I < K; ++I)
            {
                sbr_block_change C{};
                C.Block = Bi;
                Range(B->Edit.DirtyNodes, I, B->NextFreeSlot, C.NodeBegin, C.NodeEnd);
                Range(B->Edit.DirtyFar, I, uint32_t(B->FarPtrs.size()), C.FarPtrBegin, C.FarPtrEnd);
                Range(B->Edit.DirtyAttr, I, uint32_t(B->Records().size()), C.AttrBegin, C.AttrEnd);
                Info->Bytes += (C.NodeEnd - C.NodeBegin) * NodeBytes + uint64_t(C.FarPtrEnd - C.FarPtrBegin) * sizeof(FarPtr) +
                               (C.AttrEnd - C.AttrBegin);
                Out[N++] = C;
            }
            B->Edit.DirtyNodes.Clear();
            B->Edit.DirtyFar.Clear();
            B->Edit.DirtyAttr.Clear();
            B->Edit.Listed = 0;
        }
        E.Changed.clear();
        E.RootChanged = 0;
        E.Relaid = 0;
        Scene->PaletteChanged = false;
        return SBR_OK;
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
