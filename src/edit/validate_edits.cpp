// The validator's edit invariants (SBR_ValidateScene on an edited scene): every stored node is
// reached once, every slot, far pointer and attribute record is either reached or on exactly one
// free list, the free lists and their counts agree, weights match the voxels below, the change
// list matches the blocks' marks, and a valid cell table matches a fresh walk of the tree. In a
// scene with records, every block has one directory entry per group of 8 used slots, each group's
// records lie in one run inside the block's records (the reached nodes' runs, as the directory
// finds them, share no record), free node slots hold occupied mask 0 (so they hold no records),
// and the group runs and the free record runs of the side table partition the records.
#include "edit/allocator.h"

#include <cmath>
#include <cstdio>

namespace sbr {

namespace {

struct Checker
{
    const sbr_svo& S;
    char* Problem;
    size_t Size;
    Vec<uint8_t> SlotMark, FarMark, RecMark;
    Vec<size_t> SlotAt, FarAt, RecAt; // per block: offset of its marks
    bool Weights;
    Checker(const sbr_svo& Sc, char* P, size_t N, Memory* M)
        : S(Sc), Problem(P), Size(N), SlotMark(HookAllocator<uint8_t>(M)), FarMark(HookAllocator<uint8_t>(M)),
          RecMark(HookAllocator<uint8_t>(M)), SlotAt(HookAllocator<size_t>(M)), FarAt(HookAllocator<size_t>(M)),
          RecAt(HookAllocator<size_t>(M)), Weights(Sc.Edit && Sc.Edit->Weights)
    {
    }
    bool Bad(const char* Fmt, uint32_t A, uint32_t B, uint32_t C = 0)
    {
        std::snprintf(Problem, Size, Fmt, A, B, C);
        return false;
    }
    bool Walk(NodeRef R, uint32_t Level, double& Voxels)
    {
        const Block* B = S.Blocks[R.Blk];
        uint8_t& M = SlotMark[SlotAt[R.Blk] + R.Slot];
        if (M) return Bad("node %u:%u is reached twice", R.Blk, R.Slot);
        M = 1;
        uint32_t W = B->Entries[R.Slot];
        uint32_t H = S.MaxDepth - Level - 1;
        Voxels = double(PopCount(LeafMask(W))) * std::ldexp(1.0, int(3 * H));
        if (S.AttrStride)
        {
            uint32_t Base = FirstRecord(*B, R.Slot);
            for (uint32_t I = 0, K = PopCount(OccupiedMask(W)); I < K; ++I)
            {
                uint8_t& RM = RecMark[RecAt[R.Blk] + Base + I];
                if (RM) return Bad("node %u:%u shares attribute record %u with another node", R.Blk, R.Slot, Base + I);
                RM = 1;
            }
        }
        if (NonLeafMask(W))
        {
            if (IsFar(W))
            {
                uint8_t& FM = FarMark[FarAt[R.Blk] + ChildPtr(W)];
                if (FM) return Bad("far pointer %u of block %u is used twice (node slot %u)", ChildPtr(W), R.Blk, R.Slot);
                FM = 1;
            }
            NodeRef C = S.FirstChild(R);
            for (uint32_t I = 0, K = PopCount(NonLeafMask(W)); I < K; ++I)
            {
                double V;
                if (!Walk(NodeRef{C.Blk, C.Slot + I}, Level + 1, V)) return false;
                Voxels += V;
            }
        }
        if (Weights)
        {
            double Wt = B->Weight[R.Slot];
            if (std::fabs(Wt - Voxels) > 1e-4 * Voxels + 0.5)
                return Bad("node %u:%u weight %u differs from the voxels below it", R.Blk, R.Slot, uint32_t(Wt));
        }
        return true;
    }
    bool Run()
    {
        size_t NS = 0, NF = 0, NR = 0;
        for (const Block* B : S.Blocks)
        {
            SlotAt.push_back(NS);
            FarAt.push_back(NF);
            RecAt.push_back(NR);
            NS += B->NextFreeSlot;
            NF += B->FarPtrs.size();
            NR += S.AttrStride ? B->Records().size() / S.AttrStride : 0;
        }
        SlotMark.assign(NS, 0);
        FarMark.assign(NF, 0);
        RecMark.assign(NR, 0);
        for (uint32_t Bi = 0; Bi < S.Blocks.size(); ++Bi)
        {
            const Block* B = S.Blocks[Bi];
            if (S.AttrStride && B->GroupBase.size() != (size_t(B->NextFreeSlot) + 7) / 8)
                return Bad("block %u has %u directory entries for %u slots", Bi, uint32_t(B->GroupBase.size()), B->NextFreeSlot);
            if (S.AttrStride)
            {
                const uint32_t Recs = uint32_t(B->Records().size() / S.AttrStride);
                for (uint32_t G = 0; G < B->GroupBase.size(); ++G)
                    if (uint64_t(B->GroupBase[G]) + GroupCount(*B, G) > Recs)
                        return Bad("block %u group %u runs past the block's %u records", Bi, G, Recs);
            }
            if (Weights && B->Weight.size() < B->NextFreeSlot) return Bad("block %u has %u weights for more slots", Bi, uint32_t(B->Weight.size()));
        }
        double V;
        if (!Walk(S.Root, 0, V)) return false;
        uint64_t Waste = 0;
        for (uint32_t Bi = 0; Bi < S.Blocks.size(); ++Bi)
        {
            const Block* B = S.Blocks[Bi];
            uint32_t Free = 0;
            for (uint32_t L = 1; L <= 8; ++L)
            {
                uint32_t Steps = 0;
                const bool Attrs = S.HasRecords();
                for (uint32_t P = B->Edit.FreeNodes[L]; P != kNone; P = FreeLinkNext(B->Entries[P], Attrs))
                {
                    if (++Steps > B->NextFreeSlot || P + L > B->NextFreeSlot) return Bad("block %u free run list %u is broken at %u", Bi, L, P);
                    for (uint32_t K = 0; K < L; ++K)
                    {
                        uint8_t& M = SlotMark[SlotAt[Bi] + P + K];
                        if (M) return Bad("block %u slot %u is both free and in use (or free twice)", Bi, P + K);
                        M = 1;
                        const uint32_t W = B->Entries[P + K];
                        if (Attrs && (K ? W != 0 : (W & (SBR_NODE_LEAF_MASK | SBR_NODE_OCCUPIED_MASK)) != 0))
                            return Bad("block %u free slot %u holds word %x (a scene with records keeps free slots empty)", Bi, P + K, W);
                    }
                    Free += L;
                }
                if ((B->Edit.FreeMask >> L & 1u) != (Steps != 0)) return Bad("block %u: free run list %u and its bit of the free mask disagree", Bi, L);
                if (Steps != B->Edit.FreeRuns[L]) return Bad("block %u counts %u free runs of length %u, its list holds more or fewer", Bi, B->Edit.FreeRuns[L], L);
            }
            if (Free != B->Edit.WasteSlots) return Bad("block %u counts %u wasted slots, its free runs hold %u", Bi, B->Edit.WasteSlots, Free);
            Waste += Free;
            for (uint32_t K = 0; K < B->NextFreeSlot; ++K)
                if (!SlotMark[SlotAt[Bi] + K]) return Bad("block %u slot %u is neither reachable nor free (leaked)", Bi, K);
            uint32_t FreeFar = 0, Steps = 0;
            for (uint32_t P = B->Edit.FreeFar; P != kNone; P = B->FarPtrs[P].NodeOffset)
            {
                if (++Steps > B->FarPtrs.size() || P >= B->FarPtrs.size() || B->FarPtrs[P].BlkIndex != kNone)
                    return Bad("block %u far pointer free list is broken at %u%c", Bi, P, ' ');
                uint8_t& M = FarMark[FarAt[Bi] + P];
                if (M) return Bad("block %u far pointer %u is both free and in use", Bi, P);
                M = 1;
                ++FreeFar;
            }
            if (FreeFar != B->Edit.WasteFarPtrs) return Bad("block %u counts %u wasted far pointers, its free list holds %u", Bi, B->Edit.WasteFarPtrs, FreeFar);
            for (uint32_t K = 0; K < B->FarPtrs.size(); ++K)
                if (!FarMark[FarAt[Bi] + K]) return Bad("block %u far pointer %u is neither used nor free (leaked)", Bi, K);
            if (S.AttrStride)
            {
                // The free record runs: the side table's lists by length, each entry in one list
                // or among the unused ones, exactly once.
                const uint32_t Recs = uint32_t(B->Records().size() / S.AttrStride), Entries = uint32_t(B->FreeRecs.size());
                uint32_t FreeRecs = 0, Seen = 0;
                Vec<uint8_t> EntryMark(Entries, uint8_t(0), HookAllocator<uint8_t>(const_cast<Memory*>(&S.Mem)));
                auto Entry = [&](uint32_t I) {
                    if (I >= Entries || EntryMark[I]) return false;
                    EntryMark[I] = 1;
                    ++Seen;
                    return true;
                };
                for (uint32_t L = 1; L <= kMaxRecordRun; ++L)
                {
                    uint32_t St = 0;
                    for (uint32_t I = B->Edit.RecHead[L]; I != kNone; I = B->FreeRecs[I].Next)
                    {
                        if (!Entry(I)) return Bad("block %u free record list %u is broken at entry %u", Bi, L, I);
                        const uint32_t P = B->FreeRecs[I].First;
                        if (P > Recs || P + L > Recs) return Bad("block %u free record run %u is past the records (list %u)", Bi, P, L);
                        for (uint32_t K = 0; K < L; ++K)
                        {
                            uint8_t& M = RecMark[RecAt[Bi] + P + K];
                            if (M) return Bad("block %u record %u is both free and in use (or free twice)", Bi, P + K);
                            M = 1;
                        }
                        FreeRecs += L;
                        ++St;
                    }
                    if ((B->Edit.RecMask >> (L - 1) & 1u) != (St != 0))
                        return Bad("block %u: free record list %u and its bit of the mask disagree%c", Bi, L, ' ');
                }
                for (uint32_t I = B->Edit.RecSpare; I != kNone; I = B->FreeRecs[I].Next)
                    if (!Entry(I)) return Bad("block %u unused free record entries are broken at %u%c", Bi, I, ' ');
                if (Seen != Entries) return Bad("block %u: %u of %u free record entries are neither listed nor unused", Bi, Entries - Seen, Entries);
                if (B->Edit.RecFreesQueued) return Bad("block %u has %u record runs queued outside an edit", Bi, B->Edit.RecFreesQueued);
                if (FreeRecs != B->Edit.WasteRecords) return Bad("block %u counts %u wasted records, its free runs hold %u", Bi, B->Edit.WasteRecords, FreeRecs);
                for (uint32_t K = 0; K < Recs; ++K)
                    if (!RecMark[RecAt[Bi] + K]) return Bad("block %u attribute record %u is neither used nor free (leaked)", Bi, K);
            }
        }
        const EditState& E = *S.Edit;
        if (E.Waste != Waste) return Bad("the scene counts %u wasted slots, the blocks %u%c", uint32_t(E.Waste), uint32_t(Waste), ' ');
        if (E.Used != UsedSlots(S)) return Bad("the scene counts %u used slots, the blocks %u%c", uint32_t(E.Used), uint32_t(UsedSlots(S)), ' ');
        uint32_t Listed = 0;
        for (const Block* B : S.Blocks) Listed += B->Edit.Listed;
        if (Listed != E.Changed.size()) return Bad("%u blocks are marked changed, %u listed%c", Listed, uint32_t(E.Changed.size()), ' ');
        for (uint32_t Bi : E.Changed)
            if (Bi >= S.Blocks.size() || !S.Blocks[Bi]->Edit.Listed) return Bad("changed block %u is not marked%c%c", Bi, ' ', ' ');
        if (E.Cells.Valid)
        {
            Vec<uint32_t> Fresh(HookAllocator<uint32_t>(const_cast<Memory*>(&S.Mem)));
            BuildCells(S, Fresh);
            for (uint32_t I = 0; I < Fresh.size(); ++I)
                if (I >= E.Cells.Ref.size() || Fresh[I] != E.Cells.Ref[I])
                    return Bad("cell table entry %u holds %u, the tree %u", I, I < E.Cells.Ref.size() ? E.Cells.Ref[I] : kNone, Fresh[I]);
        }
        return true;
    }
};

} // namespace

bool ValidateEdits(const sbr_svo& S, char* Problem, size_t ProblemSize)
{
    if (!S.Edit) return true; // as built: packed exactly, nothing orphaned
    Checker C(S, Problem, ProblemSize, const_cast<Memory*>(&S.Mem));
    return C.Run();
}


} // namespace sbr
