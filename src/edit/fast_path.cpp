// The single-voxel fast path's insert and delete (fast_path.h), their attribute bookkeeping, and
// the entry points FastInsert and FastDelete (edit.h) that choose the instantiation.
#include "edit/fast_path.h"

namespace sbr {

// ---- attributes along the path (kAttrs) ----

// Summary and weight of the stored node at R on level Level, from its records (as the engine).
template <bool kAttrs>
VoxelAttrs FastPath<kAttrs>::Summary(NodeRef R, uint32_t Level, float& Weight)
{
    const Block* B = S.Blocks[R.Blk];
    const uint32_t W = B->Entries[R.Slot], H = MaxDepth - Level - 1;
    const NodeRef C = NonLeafMask(W) ? S.FirstChildOf(R, W) : NodeRef{0, 0};
    uint32_t Kid = 0;
    AttrSum A;
    Weight = 0;
    E.Groups.EachRecord(S, R, W, [&](uint32_t I, const uint8_t* P) {
        float Wi;
        if (LeafMask(W) >> I & 1u)
            Wi = OctantVoxels(H);
        else
            Wi = Weights ? S.Blocks[C.Blk]->Weight[C.Slot + Kid++] : 0.f;
        Weight += Wi;
        VoxelAttrs V;
        if (S.HasColour) std::memcpy(&V.C, P + S.ColourOffset, 4);
        if (S.HasNormal) std::memcpy(&V.N, P + S.NormalOffset, 4);
        A.Add(S, Wi, V);
    });
    return Summarise(S, A);
}

// Recomputes the weights and summaries of levels From up to the root (P.R[0..From] current).
template <bool kAttrs>
void FastPath<kAttrs>::UpdatePath(const DescentPath& P, uint32_t From)
{
    for (uint32_t J = From;; --J)
    {
        float Wt;
        const VoxelAttrs V = Summary(P.R[J], J, Wt);
        if (Weights) S.Blocks[P.R[J].Blk]->Weight[P.R[J].Slot] = Wt;
        if (J == 0)
        {
            if (S.HasColour) S.RootAttr[0] = V.C;
            if (S.HasNormal) S.RootAttr[1] = V.N;
            E.RootChanged = 1;
            return;
        }
        PutVal(P.R[J - 1], LowBit32(P.Bit[J - 1]), V);
    }
}

// ---- insert ----

// The voxel lies in a leaf already (attribute scenes): same attributes, or a voxel to repaint.
template <bool kAttrs>
bool FastPath<kAttrs>::Repaint(DescentPath& P, uint32_t L, VoxelAttrs V)
{
    const NodeRef N = P.R[L];
    const uint32_t Oct = LowBit32(P.Bit[L]);
    if (GetVal(N, Oct) == V) return true;
    if (L + 1 != MaxDepth) return false; // a coarse leaf to split
    ReserveChanges();
    PutVal(N, Oct, V); // no occupancy changes: the records are written where they are
    UpdatePath(P, L);
    return true;
}

// The voxel's octant of the deepest node P.R[L] is empty: it becomes a leaf.
template <bool kAttrs>
bool FastPath<kAttrs>::SetVoxelBit(DescentPath& P, uint32_t L, VoxelAttrs V)
{
    const NodeRef N = P.R[L];
    const uint32_t W = P.W[L], Bit = P.Bit[L], Occ = OccupiedMask(W);
    if ((LeafMask(W) | Bit) == 0xFFu && L > 0) return false; // eight leaves: the engine merges them
    (void)Occ;
    ReserveGroups(N.Blk, 1, 1);
    ReserveChanges();
    // Nothing below throws.
    const uint32_t Word = W | Bit | Bit << SBR_NODE_OCCUPIED_SHIFT;
    if constexpr (kAttrs) Touch(N);
    SetNode(N, Word);
    if constexpr (kAttrs)
    {
        PutVal(N, LowBit32(Bit), V);
        UpdatePath(P, L);
        Relay();
    }
    return true;
}

// The chain below a new branch in block Ba: one-child nodes of levels L+1 .. MaxDepth-1, the
// first at slot At (in the grown array, marked with it), the others in the runs InsertRuns
// names; the last holds the voxel as a leaf (with attributes V). Attribute scenes record the
// chain in P.
template <bool kAttrs>
SBR_ALWAYS_INLINE void FastPath<kAttrs>::HangChain(DescentPath& P, uint32_t L, Block* BA, uint32_t Ba, uint32_t At, VoxelAttrs V)
{
    // (The chain nodes' records are their groups' rows: UpdatePath writes the interior ones.)
    auto Records = [&](uint32_t J, uint32_t B, bool Last) {
        P.R[J] = NodeRef{Ba, At};
        P.Bit[J] = uint8_t(B);
        if (Last) PutVal(NodeRef{Ba, At}, LowBit32(B), V);
        if (Weights) BA->Weight[At] = 1.f;
    };
    uint32_t Run = 0, Left = 0; // with records: the chain's run being filled (InsertRuns)
    for (uint32_t J = L + 1;; ++J)
    {
        const uint32_t B = 1u << OctantAt(P.M, MaxDepth - 1 - J);
        if constexpr (kAttrs) Touch(NodeRef{Ba, At});
        if (J + 1 == MaxDepth)
        {
            BA->Entries[At] = MakeNode(B, B, 0, false);
            if (J > L + 1) DirtyNodes(Ba, At, At + 1);
            if constexpr (kAttrs) Records(J, B, true);
            return;
        }
        uint32_t Next;
        if constexpr (kAttrs)
        {
            if (!Left)
            {
                Left = std::min<uint32_t>(MaxDepth - 1 - J, 8);
                Run = AllocSlots(BA, Ba, Left);
            }
            Next = Run++;
            --Left;
        }
        else
            Next = AllocSlots(BA, Ba, 1);
        BA->Entries[At] = MakeNode(0, B, Next, false);
        if (J > L + 1) DirtyNodes(Ba, At, At + 1);
        if constexpr (kAttrs) Records(J, B, false);
        At = Next;
    }
}

template <bool kAttrs>
template <bool kFromCell>
SBR_ALWAYS_INLINE bool FastPath<kAttrs>::Insert(int32_t X, int32_t Y, int32_t Z, VoxelAttrs V)
{
    RoomTried Tried;
    for (;;)
    {
        DescentPath P;
        const uint32_t L = Descend<kFromCell>(X, Y, Z, P);
        if (kFromCell && L == kNone) return InsertFromRoot(S, E, X, Y, Z, V);
        const uint32_t W = P.W[L], Bit = P.Bit[L];
        const NodeRef N = P.R[L];
        if (OccupiedMask(W) & Bit) // a leaf already
        {
            if constexpr (kAttrs) return Repaint(P, L, V);
            else return true;
        }
        if (L + 1 == MaxDepth) return SetVoxelBit(P, L, V);
        // A new branch: N's array grows by one (in its block), with a chain of one-child nodes
        // below. (A near pointer means the same block: N.Blk != Ba only behind N's far pointer.)
        const uint32_t NL = NonLeafMask(W), K = PopCount(NL), Chain = MaxDepth - 1 - L;
        const NodeRef Old = K ? S.FirstChildOf(N, W) : NodeRef{N.Blk, kNone};
        const uint32_t Ba = Old.Blk;
        Block* BA = S.Blocks[Ba];
        const bool Tail = K && Old.Slot + K == BA->NextFreeSlot && BA->NextFreeSlot < kEntriesPerBlock;
        if (K) Prefetch(BA, Old.Slot);
        PrefetchFree(BA, K + 1);
        if constexpr (kAttrs)
        {
            if (Chain > 1) PrefetchFree(BA, std::min(Chain - 1, 8u)); // the chain's first run
        }
        else if (Chain > 2 && BA->Edit.FreeRuns[1] > 1)
            PrefetchSingles(BA); // the chain takes two singles or more
        else if (Chain > 1)
            PrefetchFree(BA, 1);
        uint8_t Seq[SBR_MAX_DEPTH + 2];
        const size_t NS = InsertRuns(Tail ? 0 : K + 1, Chain, Seq);
        if (TailUse(*BA, Seq, NS) + (Tail ? 1u : 0u) > kEntriesPerBlock - BA->NextFreeSlot)
        {
            if constexpr (kFromCell) return InsertFromRoot(S, E, X, Y, Z, V); // making room needs the path from the root
            if (!MakeRoom(X, Y, Z, P, L, Tried)) return false;
            continue; // the path moved: descend again
        }
        if constexpr (kAttrs)
        {
            // The groups it changes: N's, the old array's and the new one's (two each at most),
            // and the chain's.
            Reserve(Ba, K + Chain, 0, 0);
            ReserveGroups(Ba, Chain + 6, Chain + 6);
            ReserveGroups(N.Blk, Chain + 6, Chain + 6);
        }
        ReserveChanges();
        // Nothing below throws.
        const uint32_t Rank = PopCount(NL & (Bit - 1u));
        uint32_t Arr;
        if (Tail)
        {
            Arr = Old.Slot;
            ExtendTail(*BA, E, 1, kAttrs, kAttrs && Weights);
            for (uint32_t I = K; I > Rank; --I) Shift(Ba, BA, Arr + I - 1, Arr + I);
        }
        else
        {
            Arr = AllocSlots(BA, Ba, K + 1);
            for (uint32_t I = 0; I < Rank; ++I) Shift(Ba, BA, Old.Slot + I, Arr + I);
            for (uint32_t I = Rank; I < K; ++I) Shift(Ba, BA, Old.Slot + I, Arr + I + 1);
            if (K) FreeSlots(Ba, Old.Slot, K);
        }
        DirtyNodes(Ba, Arr, Arr + K + 1);
        HangChain(P, L, BA, Ba, Arr + Rank, V);
        // N itself: a near pointer, or its far pointer (to another block) re-aimed.
        const uint32_t OldFar = K && IsFar(W) ? ChildPtr(W) : kNone;
        if constexpr (kAttrs) Touch(N);
        SetNode(N, Encode(N, LeafMask(W), OccupiedMask(W) | Bit, NodeRef{Ba, Arr}, OldFar));
        // Nodes of the table's level moved or appeared (never below a cell: L >= kLevel there).
        if (!kFromCell && L + 1 <= CellTable::kLevel && Tracking())
        {
            if (L + 1 == CellTable::kLevel) PutSiblings(X, Y, Z, NL | Bit, NodeRef{Ba, Arr}); // the array moved
            else // a new cell: the chain's node of the table's level
            {
                uint32_t C = Arr + Rank;
                for (uint32_t J = L + 1; J < CellTable::kLevel; ++J) C = ChildPtr(BA->Entries[C]);
                PutCell(CellOf(X, Y, Z), NodeRef{Ba, C});
            }
        }
        if constexpr (kAttrs)
        {
            UpdatePath(P, MaxDepth - 1);
            Relay();
        }
        return true;
    }
}

// ---- delete ----

template <bool kAttrs>
template <bool kFromCell>
SBR_ALWAYS_INLINE bool FastPath<kAttrs>::Delete(int32_t X, int32_t Y, int32_t Z, bool& Removed)
{
    DescentPath P;
    const uint32_t L = Descend<kFromCell>(X, Y, Z, P);
    if (kFromCell && L == kNone) return DeleteFromRoot(S, E, X, Y, Z, Removed);
    if (!(OccupiedMask(P.W[L]) & P.Bit[L])) return true;   // empty already
    if (L + 1 != MaxDepth) return false;                    // a coarse leaf to split
    // J: the deepest node that keeps a child; the ones below it empty and go (the root stays).
    uint32_t J = L;
    while (OccupiedMask(P.W[J]) == P.Bit[J])
    {
        if (J == P.Top)
        {
            if constexpr (kFromCell) return DeleteFromRoot(S, E, X, Y, Z, Removed); // the cell's node empties: the table changes
            break;
        }
        --J;
    }
    if constexpr (kAttrs)
    {
        // The groups it changes: one per emptied node and J's, and the shrunk array's (two).
        const uint32_t Groups = L - J + 3;
        for (uint32_t I = J; I <= L; ++I) ReserveGroups(P.R[I].Blk, Groups, Groups);
        if (J < L) ReserveGroups(S.FirstChildOf(P.R[J], P.W[J]).Blk, Groups, Groups);
    }
    ReserveChanges();
    // Nothing below throws.
    for (uint32_t I = J + 2; I <= L; ++I) // the one-node arrays of the emptied nodes, and their far pointers
    {
        if constexpr (kAttrs) Touch(P.R[I]);
        FreeSlots(P.R[I].Blk, P.R[I].Slot, 1);
        if (IsFar(P.W[I - 1])) FreeFar(P.R[I - 1].Blk, ChildPtr(P.W[I - 1]));
    }
    const uint32_t Wj = P.W[J], B = P.Bit[J];
    uint32_t Word = Wj & ~(B | B << SBR_NODE_OCCUPIED_SHIFT);
    if (J < L) // node J loses the stored child of octant B
    {
        const uint32_t NL = NonLeafMask(Wj), K = PopCount(NL), Rank = PopCount(NL & (B - 1u));
        const NodeRef A = S.FirstChildOf(P.R[J], Wj);
        Block* BA = S.Blocks[A.Blk];
        if (K == 1)
        {
            if constexpr (kAttrs) Touch(A);
            FreeSlots(A.Blk, A.Slot, 1);
            if (IsFar(Wj)) FreeFar(P.R[J].Blk, ChildPtr(Wj));
            Word &= SBR_NODE_LEAF_MASK | SBR_NODE_OCCUPIED_MASK;
        }
        else
        {
            for (uint32_t I = Rank; I + 1 < K; ++I) Shift(A.Blk, BA, A.Slot + I + 1, A.Slot + I);
            if constexpr (kAttrs) Touch(NodeRef{A.Blk, A.Slot + K - 1});
            FreeSlots(A.Blk, A.Slot + K - 1, 1);
            DirtyNodes(A.Blk, A.Slot + Rank, A.Slot + K - 1);
        }
        // The nodes of levels J+1..L went: the table's cell may have gone, its siblings moved
        // (never below a cell: J >= kLevel there).
        if (!kFromCell && J + 1 <= CellTable::kLevel && Tracking())
        {
            E.Cells.Ref[CellOf(X, Y, Z)] = kNone;
            if (J + 1 == CellTable::kLevel && K > 1) PutSiblings(X, Y, Z, NL & ~B, A);
        }
    }
    if constexpr (kAttrs) Touch(P.R[J]);
    SetNode(P.R[J], Word);
    if constexpr (kAttrs)
    {
        UpdatePath(P, J);
        Relay();
    }
    Removed = true;
    return true;
}

template <bool kAttrs>
SBR_NOINLINE bool FastPath<kAttrs>::InsertFromRoot(sbr_svo& S, EditState& E, int32_t X, int32_t Y, int32_t Z, VoxelAttrs V)
{
    return FastPath(S, E).Insert<false>(X, Y, Z, V);
}
template <bool kAttrs>
SBR_NOINLINE bool FastPath<kAttrs>::DeleteFromRoot(sbr_svo& S, EditState& E, int32_t X, int32_t Y, int32_t Z, bool& Removed)
{
    return FastPath(S, E).Delete<false>(X, Y, Z, Removed);
}

// ---- entry points (edit.h) ----

// (The attribute instantiation stays out of line, so that its size never changes how the
// geometry-only edit inlines.)
bool FastInsert(sbr_svo& S, EditState& E, int32_t X, int32_t Y, int32_t Z, VoxelAttrs V)
{
    // User channels (or records without the built-ins): the engine's value rows (value_rows.h).
    if (S.UserChannels() || (!S.AttrStride && S.HasRecords())) return false;
    if (!S.AttrStride) return FastPath<false>(S, E).Insert<true>(X, Y, Z, V);
    return FastPath<true>::InsertFromRoot(S, E, X, Y, Z, V);
}

bool FastDelete(sbr_svo& S, EditState& E, int32_t X, int32_t Y, int32_t Z, bool& Removed)
{
    if (S.UserChannels() || (!S.AttrStride && S.HasRecords())) return false;
    if (!S.AttrStride) return FastPath<false>(S, E).Delete<true>(X, Y, Z, Removed);
    // The exposed neighbours' normals: the engine's one-voxel remove brush re-derives them.
    if (S.HasNormal && E.NeighbourNormals) return false;
    return FastPath<true>::DeleteFromRoot(S, E, X, Y, Z, Removed);
}

} // namespace sbr
