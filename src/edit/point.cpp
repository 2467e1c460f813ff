// Single-voxel edits without the general engine (edit.cpp): one descent, then changes in place.
//
// An insert below an empty octant grows the parent's sibling array by one (at the end of its
// block when it is the last run there, else into a free run or the block's tail) and hangs a chain
// of one-child nodes below it, all in the block of that array, so every pointer stays near. A
// delete shrinks arrays in place and frees what empties. Interior attributes and weights are
// recomputed along the path only.
//
// All or nothing without an undo log: every allocation the edit can need (vector capacity, a new
// block) is made before the first write, so nothing after it can fail. When the block of the
// array is full, the largest subtree around the path that fits a quarter block moves to a block
// with room (evict): a change of layout only, never of what the tree represents, complete before
// the edit starts. Cases these paths do not handle (merging eight leaves, splitting a coarse leaf,
// no subtree small enough to move) return false before any change and go to the engine.
//
// Geometry-only scenes try the lean paths first (Lean, at the end): the same edits for the common
// cases, from the cell table down, without the path bookkeeping attributes need; whatever they
// decline goes to Point unchanged.
#include "core/bits.h"
#include "edit/edit.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <type_traits>

namespace sbr {
namespace {

inline uint32_t LowestBit(uint32_t X) // X != 0
{
#if defined(__GNUC__)
    return LowBit32(X);
#else
    uint32_t I = 0;
    while (!(X >> I & 1u)) ++I;
    return I;
#endif
}

// A run of K node slots in block B: the smallest free run that fits (the rest of it stays free),
// else the tail (the caller makes sure it has room; attribute offsets and weights are its own).
inline uint32_t TakeNodes(Block& B, EditState& E, uint32_t K)
{
    if (const uint32_t Fit = B.Edit.FreeMask >> K << K & 0x1FEu)
    {
        const uint32_t M = LowestBit(Fit), Head = PopFreeNodes(B, M);
        B.Edit.WasteSlots -= K;
        E.Waste -= K;
        if (M > K)
        {
            const uint32_t Rest = Head + K, R = M - K;
            B.Entries[Rest] = B.Edit.FreeNodes[R];
            B.Edit.FreeNodes[R] = Rest;
            B.Edit.FreeMask |= 1u << R;
            B.Edit.FreeRuns[R] += 1;
        }
        return Head;
    }
    const uint32_t Slot = B.NextFreeSlot;
    B.NextFreeSlot = Slot + K;
    E.Used += K;
    return Slot;
}

struct Path
{
    NodeRef R[SBR_MAX_DEPTH];
    uint32_t W[SBR_MAX_DEPTH];
    uint32_t O[SBR_MAX_DEPTH];
    uint32_t Top; // R, W, O are set from this level down (0, or the cell table's level)
    uint64_t M;   // the voxel's Morton code (the bits of levels Top and below)
};

// Grows a vector's capacity to at least Need (geometrically, at most Cap entries); may throw.
// The check inline (every edit asks), the growth out of line.
template <typename T>
SBR_NOINLINE void Grow(Vec<T>& V, size_t Need, size_t Cap)
{
    size_t N = V.capacity() + V.capacity() / 2 + 16;
    if (N > Cap) N = Cap;
    if (N < Need) N = Need;
    V.reserve(N);
}
template <typename T>
inline void Room(Vec<T>& V, size_t Need, size_t Cap = SIZE_MAX)
{
    if (V.capacity() < Need) Grow(V, Need, Cap);
}

struct Point
{
    sbr_svo& S;
    EditState& E;
    const bool Attrs, Weights;
    const uint32_t Stride, RecWords, MaxDepth;
    // Whether descents may start from the cell table: attribute scenes need the whole path to
    // update the summaries above, and shallow scenes have nothing to skip.
    const bool UseCells;

    Point(sbr_svo& Scene, EditState& State)
        : S(Scene), E(State), Attrs(Scene.AttrStride != 0), Weights(State.Weights), Stride(Scene.AttrStride),
          RecWords(Scene.AttrStride / 4), MaxDepth(Scene.MaxDepth), UseCells(!Attrs && MaxDepth >= CellTable::kLevel + 2)
    {
    }

    // ---- the cell table (edit.h) ----
    // Whether it may start this descent: valid, or due for a rebuild that succeeds (never throws;
    // without memory for it, edits descend from the root).
    bool Cells()
    {
        if (!UseCells) return false;
        CellTable& T = E.Cells;
        if (T.Valid) return true;
        if (++T.Without < CellTable::kRebuildAfter || S.Blocks.size() > CellTable::kMaxBlocks) return false;
        try
        {
            BuildCells(S, T.Ref);
        }
        catch (const std::bad_alloc&)
        {
            T.Without = 0;
            return false;
        }
        T.Valid = true;
        return true;
    }
    bool Tracking() const { return UseCells && E.Cells.Valid; }
    uint32_t CellOf(int32_t X, int32_t Y, int32_t Z) const
    {
        const uint32_t Sh = MaxDepth - CellTable::kLevel;
        return (uint32_t(X) >> Sh) + CellTable::kSide * ((uint32_t(Y) >> Sh) + CellTable::kSide * (uint32_t(Z) >> Sh));
    }
    // The cell of octant O of the node of level kLevel - 1 holding voxel (X, Y, Z).
    uint32_t SiblingCell(int32_t X, int32_t Y, int32_t Z, uint32_t O) const
    {
        const uint32_t Sh = MaxDepth - CellTable::kLevel;
        const uint32_t Cx = (uint32_t(X) >> Sh & ~1u) | (O & 1u), Cy = (uint32_t(Y) >> Sh & ~1u) | (O >> 1 & 1u),
                       Cz = (uint32_t(Z) >> Sh & ~1u) | (O >> 2);
        return Cx + CellTable::kSide * (Cy + CellTable::kSide * Cz);
    }
    void PutCell(uint32_t Cell, NodeRef R)
    {
        if (R.Blk >= CellTable::kMaxBlocks) return DropCells(E);
        E.Cells.Ref[Cell] = CellTable::Pack(R);
    }
    // The stored children (mask NL, the first at First) of the node of level kLevel - 1 holding
    // voxel (X, Y, Z): their array moved or changed.
    void PutSiblings(int32_t X, int32_t Y, int32_t Z, uint32_t NL, NodeRef First)
    {
        for (uint32_t O = 0, I = 0; O < 8; ++O)
            if (NL >> O & 1u) PutCell(SiblingCell(X, Y, Z, O), NodeRef{First.Blk, First.Slot + I++});
    }

    // Descends to the level whose octant O[L] holds the voxel: empty or a leaf. From the cell
    // table's level when it holds the voxel's cell (unless Full: the caller needs the path from
    // the root).
    uint32_t Descend(int32_t X, int32_t Y, int32_t Z, Path& P, bool Full = false)
    {
        NodeRef R = S.Root;
        uint32_t L = 0;
        if (!Full && Cells())
        {
            const uint32_t V = E.Cells.Ref[CellOf(X, Y, Z)];
            if (V != kNone)
            {
                R = CellTable::Unpack(V);
                L = CellTable::kLevel;
            }
        }
        P.Top = L;
        P.M = MaxDepth - L <= 8 ? Morton8(X, Y, Z) : Morton(X, Y, Z); // the octants of levels L and below
        for (;; ++L)
        {
            const uint32_t W = S.Blocks[R.Blk]->Entries[R.Slot], O = OctantAt(P.M, MaxDepth - 1 - L), Bit = 1u << O;
            P.R[L] = R;
            P.W[L] = W;
            P.O[L] = O;
            if (!(OccupiedMask(W) & Bit) || (LeafMask(W) & Bit) || L + 1 >= MaxDepth) return L;
            NodeRef C = S.FirstChildOf(R, W);
            C.Slot += PopCount(NonLeafMask(W) & (Bit - 1u));
            R = C;
        }
    }
    static void Prefetch(const Block* B, uint32_t Slot)
    {
#if defined(__GNUC__)
        SBR_PREFETCH(&B->Entries[Slot]);
#else
        (void)B, (void)Slot;
#endif
    }
    // The run AllocSlots(K) would pop from the free lists, if any.
    static void PrefetchFree(const Block* B, uint32_t K)
    {
        if (const uint32_t Fit = B->Edit.FreeMask >> K << K & 0x1FEu) Prefetch(B, B->Edit.FreeNodes[LowestBit(Fit)]);
    }

    // ---- change tracking (E.Changed has room for every block: see Prepare) ----
    void Mark(uint32_t Blk) { ListChanged(S, E, Blk); }
    static void Widen(DirtyRanges& R, uint32_t Lo, uint32_t Hi) { WidenRange(R, Lo, Hi); }
    void DirtyNodes(uint32_t Blk, uint32_t Lo, uint32_t Hi) { MarkNodes(S, E, Blk, Lo, Hi); }
    void DirtyFar(uint32_t Blk, uint32_t I) { Mark(Blk); Widen(S.Blocks[Blk]->Edit.DirtyFar, I, I + 1); }
    void DirtyRecs(uint32_t Blk, uint32_t Lo, uint32_t Hi) { Mark(Blk); Widen(S.Blocks[Blk]->Edit.DirtyAttr, Lo * Stride, Hi * Stride); }

    // ---- capacity (may throw; changes nothing the tree or its counts can see) ----
    void Prepare(uint32_t Blk, uint32_t Slots, uint32_t Recs, uint32_t Far)
    {
        Block* B = S.Blocks[Blk];
        if (Attrs && Slots) Room(B->AttrBase, size_t(B->NextFreeSlot) + Slots, kEntriesPerBlock);
        if (Weights && Slots) Room(B->Weight, size_t(B->NextFreeSlot) + Slots, kEntriesPerBlock);
        if (Attrs && Recs) Room(B->AttrRecords, B->AttrRecords.size() + size_t(Recs) * Stride);
        if (Far) Room(B->FarPtrs, B->FarPtrs.size() + Far);
    }
    void PrepareChanges() { Room(E.Changed, S.Blocks.size() + 1); }

    // ---- slot, record and far pointer runs (never throw once prepared) ----
    // Tail slots that runs of the lengths Seq[0..N) take in block B, allocated in that order by
    // AllocSlots (smallest free run that fits, split; else the tail).
    static uint32_t TailUse(const Block* B, const uint8_t* Seq, size_t N)
    {
        uint32_t Cnt[9], T = 0, Has = B->Edit.FreeMask & 0x1FEu; // Has: bit M set while runs of length M are left
        std::memcpy(Cnt, B->Edit.FreeRuns, sizeof(Cnt));
        for (size_t I = 0; I < N; ++I)
        {
            const uint32_t K = Seq[I], Fit = Has >> K << K;
            if (!Fit)
            {
                T += K;
                continue;
            }
            const uint32_t M = LowestBit(Fit);
            if (!--Cnt[M]) Has &= ~(1u << M);
            if (M > K)
            {
                const uint32_t R = M - K;
                Cnt[R] += 1;
                Has |= 1u << R;
            }
        }
        return T;
    }
    // The runs an insert allocates: its array (Array slots, 0: grown in place) and its chain.
    static size_t InsertRuns(uint32_t Array, uint32_t Chain, uint8_t* Seq)
    {
        size_t N = 0;
        if (Array) Seq[N++] = uint8_t(Array);
        for (uint32_t I = 1; I < Chain; ++I) Seq[N++] = 1; // the chain: one-node arrays (reusing free singles)
        return N;
    }
    uint32_t AllocSlots(uint32_t Blk, uint32_t K)
    {
        Block* B = S.Blocks[Blk];
        const uint32_t Tail = B->NextFreeSlot, Slot = TakeNodes(*B, E, K);
        if (B->NextFreeSlot != Tail) // from the tail
        {
            if (Attrs) B->AttrBase.resize(B->NextFreeSlot);
            if (Weights) B->Weight.resize(B->NextFreeSlot);
        }
        return Slot;
    }
    void FreeSlots(uint32_t Blk, uint32_t Slot, uint32_t K) { PushFreeNodes(*S.Blocks[Blk], E, Slot, K); }
    // Frees slots [Lo, Hi) of block Blk (none when Lo is kNone) as runs of 8 and the rest.
    void FreeStretch(uint32_t Blk, uint32_t Lo, uint32_t Hi)
    {
        if (Lo == kNone) return;
        for (; Lo < Hi; Lo += 8) FreeSlots(Blk, Lo, Hi - Lo < 8 ? Hi - Lo : 8);
    }
    uint32_t* Rec(uint32_t Blk, uint32_t R) { return reinterpret_cast<uint32_t*>(S.Blocks[Blk]->AttrRecords.data()) + size_t(R) * RecWords; }
    uint32_t AllocRecs(uint32_t Blk, uint32_t K)
    {
        Block* B = S.Blocks[Blk];
        for (uint32_t M = K; M <= 8; ++M)
        {
            const uint32_t Head = B->Edit.FreeRecs[M];
            if (Head == kNone) continue;
            B->Edit.FreeRecs[M] = *Rec(Blk, Head);
            B->Edit.WasteRecords -= K;
            if (M > K)
            {
                const uint32_t Rest = Head + K, R = M - K;
                *Rec(Blk, Rest) = B->Edit.FreeRecs[R];
                B->Edit.FreeRecs[R] = Rest;
            }
            return Head;
        }
        const uint32_t First = uint32_t(B->AttrRecords.size() / Stride);
        B->AttrRecords.resize(B->AttrRecords.size() + size_t(K) * Stride);
        return First;
    }
    void FreeRecs(uint32_t Blk, uint32_t First, uint32_t K)
    {
        if (K) PushFreeRecs(*S.Blocks[Blk], RecWords, First, K);
    }
    uint32_t AllocFar(uint32_t Blk) { return TakeFarSlot(*S.Blocks[Blk]); } // room reserved (FarRoom)
    void FreeFar(uint32_t Blk, uint32_t I) { PushFreeFar(*S.Blocks[Blk], I); }
    // Whether N more far pointers surely fit the block's table (15-bit indices).
    bool FarRoom(uint32_t Blk, size_t N) const { return S.Blocks[Blk]->FarPtrs.size() + N <= size_t(SBR_NODE_MAX_CHILD_PTR) + 1u; }
    // The word of the node at Self with masks Leaf/Occ and children at C (reusing its far slot OldFar).
    uint32_t Encode(NodeRef Self, uint32_t Leaf, uint32_t Occ, NodeRef C, uint32_t OldFar)
    {
        if (C.Blk == Self.Blk)
        {
            if (OldFar != kNone) FreeFar(Self.Blk, OldFar);
            return MakeNode(Leaf, Occ, C.Slot, false);
        }
        const uint32_t I = OldFar != kNone ? OldFar : AllocFar(Self.Blk);
        S.Blocks[Self.Blk]->FarPtrs[I] = FarPtr{C.Blk, C.Slot};
        DirtyFar(Self.Blk, I);
        return MakeNode(Leaf, Occ, I, true);
    }
    void SetNode(NodeRef R, uint32_t W) { WriteNode(S, E, R, W); }
    // Moves the node at slot From to slot To of the same block (word, attribute offset, weight).
    void Shift(Block* B, uint32_t From, uint32_t To)
    {
        B->Entries[To] = B->Entries[From];
        if (Attrs) B->AttrBase[To] = B->AttrBase[From];
        if (Weights) B->Weight[To] = B->Weight[From];
    }

    // ---- attributes along the path ----
    Val GetVal(uint32_t Blk, uint32_t R)
    {
        Val V;
        const uint32_t* W = Rec(Blk, R);
        if (S.HasColour) V.C = W[S.ColourOffset / 4];
        if (S.HasNormal) V.N = W[S.NormalOffset / 4];
        return V;
    }
    void PutVal(uint32_t Blk, uint32_t R, Val V)
    {
        uint32_t* W = Rec(Blk, R);
        if (S.HasColour) W[S.ColourOffset / 4] = V.C;
        if (S.HasNormal) W[S.NormalOffset / 4] = V.N;
        DirtyRecs(Blk, R, R + 1);
    }
    uint32_t RecOf(NodeRef R, uint32_t W, uint32_t Oct) const
    {
        return S.Blocks[R.Blk]->AttrBase[R.Slot] + PopCount(OccupiedMask(W) & ((1u << Oct) - 1u));
    }
    // Summary and weight of the stored node at R on level Level, from its records (as the engine).
    Val Summary(NodeRef R, uint32_t Level, float& Weight)
    {
        const Block* B = S.Blocks[R.Blk];
        const uint32_t W = B->Entries[R.Slot], H = MaxDepth - Level - 1;
        const NodeRef C = NonLeafMask(W) ? S.FirstChildOf(R, W) : NodeRef{0, 0};
        uint32_t Base = B->AttrBase[R.Slot], Kid = 0;
        Sum A;
        Weight = 0;
        for (uint32_t I = 0; I < 8; ++I)
        {
            if (!(OccupiedMask(W) >> I & 1u)) continue;
            float Wi;
            if (LeafMask(W) >> I & 1u)
                Wi = OctantVoxels(H);
            else
                Wi = Weights ? S.Blocks[C.Blk]->Weight[C.Slot + Kid++] : 0.f;
            Weight += Wi;
            A.Add(S, Wi, GetVal(R.Blk, Base++));
        }
        return Summarise(S, A);
    }
    // Recomputes weights and summaries from level From up to the root (P.R[0..From] current), or
    // with Stop > 0 only those of levels From..Stop + 1: their summaries reach the records of the
    // node of level Stop, which the caller recomputes with a path of its own.
    void UpdatePath(const Path& P, uint32_t From, uint32_t Stop = 0)
    {
        if (!Attrs) return;
        for (uint32_t J = From; J > Stop || J == 0; --J)
        {
            float Wt;
            const Val V = Summary(P.R[J], J, Wt);
            if (Weights) S.Blocks[P.R[J].Blk]->Weight[P.R[J].Slot] = Wt;
            if (J == 0)
            {
                if (S.HasColour) S.RootAttr[0] = V.C;
                if (S.HasNormal) S.RootAttr[1] = V.N;
                E.RootChanged = 1;
                return;
            }
            const NodeRef Up = P.R[J - 1];
            PutVal(Up.Blk, RecOf(Up, S.Blocks[Up.Blk]->Entries[Up.Slot], P.O[J - 1]), V);
        }
    }
    // Inserts (Grow) a record at rank Rank into the K records of the node at R, or removes it.
    void GrowRecs(NodeRef R, uint32_t K, uint32_t Rank)
    {
        Block* B = S.Blocks[R.Blk];
        const uint32_t Old = B->AttrBase[R.Slot];
        const bool AtTail = K && size_t(Old + K) * Stride == B->AttrRecords.size();
        const uint32_t New = AtTail ? AllocRecsTail(R.Blk) - K : AllocRecs(R.Blk, K + 1);
        if (AtTail)
            std::memmove(Rec(R.Blk, New + Rank + 1), Rec(R.Blk, New + Rank), size_t(K - Rank) * Stride);
        else
        {
            std::memcpy(Rec(R.Blk, New), Rec(R.Blk, Old), size_t(Rank) * Stride);
            std::memcpy(Rec(R.Blk, New + Rank + 1), Rec(R.Blk, Old + Rank), size_t(K - Rank) * Stride);
            FreeRecs(R.Blk, Old, K);
            B->AttrBase[R.Slot] = New;
        }
        std::memset(Rec(R.Blk, New + Rank), 0, Stride);
        DirtyRecs(R.Blk, New, New + K + 1);
        DirtyNodes(R.Blk, R.Slot, R.Slot + 1);
    }
    uint32_t AllocRecsTail(uint32_t Blk)
    {
        Block* B = S.Blocks[Blk];
        B->AttrRecords.resize(B->AttrRecords.size() + Stride);
        return uint32_t(B->AttrRecords.size() / Stride) - 1;
    }
    void ShrinkRecs(NodeRef R, uint32_t K, uint32_t Rank)
    {
        const uint32_t Base = S.Blocks[R.Blk]->AttrBase[R.Slot];
        std::memmove(Rec(R.Blk, Base + Rank), Rec(R.Blk, Base + Rank + 1), size_t(K - 1 - Rank) * Stride);
        FreeRecs(R.Blk, Base + K - 1, 1);
        if (K > 1) DirtyRecs(R.Blk, Base + Rank, Base + K - 1);
    }

    // ---- evict: move a subtree out of a full block ----
    struct Count
    {
        uint32_t Slots = 0, Recs = 0, Far = 0;
    };
    // Counts the run of K nodes at A and what is below it in the same block (near pointers), all
    // but the near descendants of node Skip of the run (counted already); false past Limit slots.
    bool Measure(NodeRef A, uint32_t K, Count& C, uint32_t Limit, uint32_t Skip = kNone)
    {
        return Attrs ? MeasureAs<true>(A, K, C, Limit, Skip) : MeasureAs<false>(A, K, C, Limit, Skip);
    }
    template <bool kRecs> // whether records are counted (attribute scenes)
    bool MeasureAs(NodeRef A, uint32_t K, Count& C, uint32_t Limit, uint32_t Skip)
    {
        const Block* B = S.Blocks[A.Blk];
        uint32_t Stack[2 * (8 * SBR_MAX_DEPTH + 1)], N = 0; // (slot, length) of arrays to count
        Stack[N++] = A.Slot;
        Stack[N++] = K;
        while (N)
        {
            const uint32_t Len = Stack[--N], First = Stack[--N];
            C.Slots += Len;
            if (C.Slots > Limit) return false;
            for (uint32_t I = 0; I < Len; ++I)
            {
                const uint32_t W = B->Entries[First + I];
                if constexpr (kRecs) C.Recs += PopCount(OccupiedMask(W));
                if (!NonLeafMask(W) || First + I == Skip) continue;
                if (IsFar(W)) ++C.Far;
                else
                {
                    if (N + 2 > sizeof(Stack) / sizeof(Stack[0])) return false; // deeper than a tree can be
                    Stack[N++] = ChildPtr(W);
                    Stack[N++] = PopCount(NonLeafMask(W));
                }
            }
        }
        return true;
    }
    // Copies the run of K nodes at A and its near descendants to the tail of block Bn, arrays in
    // depth-first pre-order (an array's first child array right after it), and frees their old
    // runs. Returns the new place of the run. The tail has room (Evict), nothing throws.
    uint32_t CopyOut(NodeRef A, uint32_t K, uint32_t Bn)
    {
        return !Attrs ? CopyOutAs<false, false>(A, K, Bn) : Weights ? CopyOutAs<true, true>(A, K, Bn) : CopyOutAs<true, false>(A, K, Bn);
    }
    template <bool kAttrs, bool kWeights> // one copy of the loop per kind of scene
    uint32_t CopyOutAs(NodeRef A, uint32_t K, uint32_t Bn)
    {
        Block* BA = S.Blocks[A.Blk];
        Block* BN = S.Blocks[Bn];
        const uint32_t To = BN->NextFreeSlot;
        uint32_t Next = To, GoneLo = kNone, GoneHi = 0;
        // (source slot, length, slot of the parent's new word or kNone for the top run)
        uint32_t Stack[3 * (8 * SBR_MAX_DEPTH + 1)], N = 0;
        Stack[N++] = A.Slot;
        Stack[N++] = K;
        Stack[N++] = kNone;
        while (N)
        {
            const uint32_t Parent = Stack[--N], Len = Stack[--N], From = Stack[--N], At = Next;
            Next += Len;
            if (Parent != kNone) BN->Entries[Parent] |= At << SBR_NODE_CHILD_PTR_SHIFT;
            if constexpr (kAttrs) BN->AttrBase.resize(Next);
            if constexpr (kWeights) BN->Weight.resize(Next);
            for (uint32_t I = Len; I-- > 0;) // pushed last first: the first child's array comes next
            {
                const uint32_t W = BA->Entries[From + I];
                uint32_t Word = MakeNode(LeafMask(W), OccupiedMask(W), 0, false);
                if (NonLeafMask(W))
                {
                    if (!IsFar(W))
                    {
                        Stack[N++] = ChildPtr(W);
                        Stack[N++] = PopCount(NonLeafMask(W));
                        Stack[N++] = At + I;
                    }
                    else
                    {
                        const FarPtr F = BA->FarPtrs[ChildPtr(W)];
                        FreeFar(A.Blk, ChildPtr(W));
                        Word = Encode(NodeRef{Bn, At + I}, LeafMask(W), OccupiedMask(W), NodeRef{F.BlkIndex, F.NodeOffset}, kNone);
                    }
                }
                BN->Entries[At + I] = Word;
                if constexpr (kAttrs)
                {
                    const uint32_t K2 = PopCount(OccupiedMask(W)), Old = BA->AttrBase[From + I];
                    const uint32_t New = K2 ? AllocRecs(Bn, K2) : 0;
                    std::memcpy(Rec(Bn, New), Rec(A.Blk, Old), size_t(K2) * Stride);
                    FreeRecs(A.Blk, Old, K2);
                    BN->AttrBase[At + I] = New;
                    if (K2) DirtyRecs(Bn, New, New + K2);
                }
                if constexpr (kWeights) BN->Weight[At + I] = BA->Weight[From + I];
            }
            // The old places: runs that follow each other (a subtree laid out in pre-order before)
            // are freed as one stretch, cut into runs of 8, so later arrays of any length fit there.
            if (From == GoneHi && GoneLo != kNone) GoneHi += Len;
            else
            {
                FreeStretch(A.Blk, GoneLo, GoneHi);
                GoneLo = From;
                GoneHi = From + Len;
            }
        }
        FreeStretch(A.Blk, GoneLo, GoneHi);
        BN->NextFreeSlot = Next;
        E.Used += Next - To;
        DirtyNodes(Bn, To, Next);
        return To;
    }
    // A new block, given back if preparing it fails.
    uint32_t FreshBlock(uint32_t Slots, uint32_t Recs, uint32_t Far)
    {
        const uint32_t Bn = S.NewBlock();
        try
        {
            Prepare(Bn, Slots, Recs, Far);
            PrepareChanges();
        }
        catch (...)
        {
            Block* B = S.Blocks.back();
            S.Blocks.pop_back();
            B->~Block();
            S.Mem.Release(B, sizeof(Block));
            throw;
        }
        return Bn;
    }
    // Moves a subtree holding the array of P.R[Lowest] (in block Ba) to the tail of a block with
    // room for it plus the edit's own runs (Array slots and Singles chain nodes, NeedRecs records).
    // The subtree is the largest around the path that fits a quarter block, found from the bottom
    // up (each level's count adds to the one below). False when none qualifies (nothing changed).
    bool Evict(int32_t X, int32_t Y, int32_t Z, const Path& P, uint32_t Lowest, uint32_t Ba, uint32_t Array, uint32_t Singles,
               uint32_t NeedRecs)
    {
        const uint32_t Need = Array + Singles;
        const uint32_t Limit = kEntriesPerBlock / 4;
        if (Need + Limit > kEntriesPerBlock) return false;
        uint32_t Top = Lowest;
        while (Top > 0 && P.R[Top].Blk == Ba && !IsFar(P.W[Top])) --Top;
        // Top..Lowest: nodes whose arrays lie in Ba with a near chain down to Lowest's. The array of
        // P.R[Q] holds P.R[Q + 1], whose near descendants are the subtree of level Q + 1.
        Count C, Fit;
        uint32_t Q = kNone;
        for (uint32_t J = Lowest + 1; J-- > Top;)
        {
            const NodeRef A = S.FirstChildOf(P.R[J], P.W[J]);
            if (A.Blk != Ba) break;
            const uint32_t Skip = J < Lowest ? P.R[J + 1].Slot : kNone;
            if (!Measure(A, PopCount(NonLeafMask(P.W[J])), C, Limit, Skip)) break;
            Fit = C;
            Q = J;
        }
        if (Q == kNone) return false;
        C = Fit;
        const uint32_t W = P.W[Q];
        const NodeRef A = S.FirstChildOf(P.R[Q], W), Self = P.R[Q];
        if (!IsFar(W) && !FarRoom(Self.Blk, 1)) return false;
        if (!IsFar(W)) Prepare(Self.Blk, 0, 0, 1);
        // Then the edit's own array and chain (as the retried insert allocates them).
        uint8_t Seq[SBR_MAX_DEPTH + 2];
        const size_t NS = InsertRuns(Array, Singles + 1, Seq);
        // The block to move it to: the one with most tail room, if the move leaves it the edit's
        // runs and a little more room; else the allocation block; else a new one.
        uint32_t Bn = kNone;
        {
            uint32_t Best = kNone, BestTail = 0;
            for (uint32_t I = 0; I < S.Blocks.size(); ++I)
            {
                const uint32_t Tail = kEntriesPerBlock - S.Blocks[I]->NextFreeSlot;
                if (I != Ba && Tail > BestTail && FarRoom(I, C.Far + 2)) { BestTail = Tail; Best = I; }
            }
            const uint32_t Try[2] = {Best, E.AllocBlock};
            for (uint32_t I : Try)
            {
                if (I == kNone || I == Ba || I >= S.Blocks.size() || !FarRoom(I, C.Far + 2)) continue;
                const Block* B = S.Blocks[I];
                const uint32_t Tail = kEntriesPerBlock - B->NextFreeSlot;
                if (Tail < C.Slots + kEntriesPerBlock / 16 || TailUse(B, Seq, NS) > Tail - C.Slots) continue;
                Bn = I;
                break;
            }
        }
        if (Bn == kNone)
            Bn = FreshBlock(C.Slots + Need, C.Recs + NeedRecs, C.Far + 2);
        else
        {
            Prepare(Bn, C.Slots + Need, C.Recs + NeedRecs, C.Far + 2);
            PrepareChanges();
        }
        E.AllocBlock = Bn;
        // Nothing below throws.
        const uint32_t To = CopyOut(A, PopCount(NonLeafMask(W)), Bn);
        const uint32_t Word = Encode(Self, LeafMask(W), OccupiedMask(W), NodeRef{Bn, To}, IsFar(W) ? ChildPtr(W) : kNone);
        SetNode(Self, Word);
        if (Q + 1 <= CellTable::kLevel && Tracking()) // nodes of the table's level moved: find them again
        {
            const uint32_t Sh = MaxDepth - Q;
            if (!FillCells(S, E.Cells.Ref.data(), Self, Q, uint32_t(X) >> Sh, uint32_t(Y) >> Sh, uint32_t(Z) >> Sh)) DropCells(E);
        }
        return true;
    }

    // ---- repack: pack one block in place ----
    // The arrays stored in block Ba are found from what points into it (far pointers of any block,
    // the root) and their near descendants, then laid out again without the free runs between
    // them. Only those pointers change. False when it cannot be done (nothing changed).
    bool Repack(uint32_t Ba)
    {
        Block* B = S.Blocks[Ba];
        const uint32_t Used = B->NextFreeSlot;
        struct Entry
        {
            uint32_t Blk, Far, Slot, Len; // Far == kNone: the root
        };
        Vec<Entry> Entries(HookAllocator<Entry>(&S.Mem));
        if (S.Root.Blk == Ba) Entries.push_back(Entry{Ba, kNone, S.Root.Slot, 1});
        // Far pointers into Ba, from the far pointer tables alone: the length of the array one
        // points to follows from where the next array or free run of Ba starts (every slot below
        // NextFreeSlot is in exactly one of them), so no block is scanned for the owner nodes.
        for (uint32_t Src = 0; Src < S.Blocks.size(); ++Src)
        {
            const Vec<FarPtr>& T = S.Blocks[Src]->FarPtrs;
            for (uint32_t I = 0; I < T.size(); ++I)
                if (T[I].BlkIndex == Ba) Entries.push_back(Entry{Src, I, T[I].NodeOffset, 0});
        }
        // Scratch, uninitialised: a mark per slot, the new place of each slot, the new words.
        struct Scratch
        {
            Memory& M;
            size_t Bytes;
            char* P;
            Scratch(Memory& Mem, size_t N) : M(Mem), Bytes(N), P(static_cast<char*>(Mem.Allocate(N, 4))) {}
            ~Scratch() { M.Release(P, Bytes); }
        };
        const size_t N = size_t(Used) + 1;
        Scratch Buf(S.Mem, N * (4 + sizeof(uint16_t) + 1) + (Attrs ? N * 4 : 0) + (Weights ? N * 4 : 0));
        uint32_t* Words = reinterpret_cast<uint32_t*>(Buf.P);
        uint32_t* Base = Words + N;
        float* Wt = reinterpret_cast<float*>(Base + (Attrs ? N : 0));
        uint16_t* NewSlot = reinterpret_cast<uint16_t*>(Wt + (Weights ? N : 0));
        uint8_t* Mark = reinterpret_cast<uint8_t*>(NewSlot + N);
        enum : uint8_t { kFree = 1, kArrayStart = 2, kSeen = 4 }; // kFree or kArrayStart: an array ends before this slot
        std::memset(Mark, 0, N);
        for (uint32_t M = 1; M <= 8; ++M)
            for (uint32_t H = B->Edit.FreeNodes[M]; H != kNone; H = B->Entries[H])
            {
                if (H + M > Used || Mark[H]) return false;
                for (uint32_t I = 0; I < M; ++I) Mark[H + I] = kFree;
            }
        for (uint32_t I = 0; I < Used; ++I)
        {
            const uint32_t W = B->Entries[I];
            if (!NonLeafMask(W) || IsFar(W) || Mark[I] == kFree) continue;
            if (ChildPtr(W) >= Used) return false;
            Mark[ChildPtr(W)] = kArrayStart;
        }
        for (const Entry& En : Entries)
        {
            if (En.Slot >= Used) return false;
            Mark[En.Slot] = kArrayStart;
        }
        Mark[Used] = kArrayStart;
        for (Entry& En : Entries)
        {
            if (En.Len) continue;
            En.Len = 1;
            while (En.Len < 8 && !Mark[En.Slot + En.Len]) ++En.Len;
            if (!Mark[En.Slot + En.Len]) return false; // longer than an array can be
        }
        // New places, arrays in depth-first pre-order (each array contiguous, as before), so that
        // an array's first child array follows it and a small subtree shares a few cache lines:
        // the deep levels of a descent then cost one miss, not one per level. Each new word is
        // written as its array is placed; its child pointer once the child array is placed.
        // A stack of (slot, length, new place of the parent word): an expanded array pushes at
        // most 8 arrays one level down, and arrays within one block span at most MaxDepth levels.
        uint32_t Order[3 * (8 * SBR_MAX_DEPTH + 1)];
        uint32_t Next = 0;
        size_t Depth = 0;
        // One copy of the loop per kind of scene (no per-node tests of what the scene stores).
        auto Place = [&](auto HasAttrs, auto HasWeights) {
            constexpr bool kAttrs = decltype(HasAttrs)::value, kWeights = decltype(HasWeights)::value;
            for (const Entry& En : Entries)
            {
                Order[Depth++] = En.Slot;
                Order[Depth++] = En.Len;
                Order[Depth++] = kNone;
                while (Depth)
                {
                    const uint32_t Parent = Order[--Depth], K = Order[--Depth], A = Order[--Depth], At = Next;
                    if (A + K > Used) return false;
                    if (Depth + 3 * K > sizeof(Order) / sizeof(Order[0])) return false; // deeper than a tree can be
                    if (Parent != kNone) Words[Parent] |= At << SBR_NODE_CHILD_PTR_SHIFT;
                    Next += K;
                    for (uint32_t I = K; I-- > 0;) // pushed last first: the first child's array comes next
                    {
                        if (Mark[A + I] & (kSeen | kFree)) return false; // reached twice, or free: leave it alone
                        Mark[A + I] |= kSeen;
                        NewSlot[A + I] = uint16_t(At + I);
                        uint32_t W = B->Entries[A + I];
                        if (NonLeafMask(W) && !IsFar(W))
                        {
                            Order[Depth++] = ChildPtr(W);
                            Order[Depth++] = PopCount(NonLeafMask(W));
                            Order[Depth++] = At + I;
                            W &= ~SBR_NODE_CHILD_PTR_MASK;
                        }
                        Words[At + I] = W;
                        if constexpr (kAttrs) Base[At + I] = B->AttrBase[A + I];
                        if constexpr (kWeights) Wt[At + I] = B->Weight[A + I];
                    }
                }
            }
            return true;
        };
        const bool Placed = !Attrs ? Place(std::false_type{}, std::false_type{})
                            : Weights ? Place(std::true_type{}, std::true_type{}) : Place(std::true_type{}, std::false_type{});
        if (!Placed) return false;
        if (Next + B->Edit.WasteSlots != Used) return false; // not every slot accounted for
        PrepareChanges();
        // Nothing below throws.
        std::memcpy(B->Entries, Words, size_t(Next) * 4);
        if (Attrs)
        {
            std::memcpy(B->AttrBase.data(), Base, size_t(Next) * 4);
            B->AttrBase.resize(Next);
        }
        if (Weights)
        {
            std::memcpy(B->Weight.data(), Wt, size_t(Next) * sizeof(float));
            B->Weight.resize(Next);
        }
        if (Tracking())
            for (uint32_t& V : E.Cells.Ref)
                if (V != kNone && CellTable::Unpack(V).Blk == Ba) V = CellTable::Pack(NodeRef{Ba, NewSlot[V & 0x7FFFu]});
        for (const Entry& En : Entries)
        {
            if (En.Far == kNone)
            {
                S.Root.Slot = NewSlot[En.Slot];
                E.RootChanged = 1;
            }
            else
            {
                S.Blocks[En.Blk]->FarPtrs[En.Far].NodeOffset = NewSlot[En.Slot];
                DirtyFar(En.Blk, En.Far);
            }
        }
        for (uint32_t M = 0; M <= 8; ++M)
        {
            B->Edit.FreeNodes[M] = kNone;
            B->Edit.FreeRuns[M] = 0;
        }
        B->Edit.FreeMask = 0;
        E.Waste -= B->Edit.WasteSlots;
        E.Used -= Used - Next;
        B->Edit.WasteSlots = 0;
        B->NextFreeSlot = Next;
        if (Next) DirtyNodes(Ba, 0, Next);
        return true;
    }

    // ---- insert ----
    // False: the engine must do it (nothing changed).
    bool Insert(int32_t X, int32_t Y, int32_t Z, Val V)
    {
        bool Repacked = false, Evicted = false, Full = false;
        for (;;)
        {
            Path P;
            const uint32_t L = Descend(X, Y, Z, P, Full);
            const uint32_t W = P.W[L], Bit = 1u << P.O[L];
            const NodeRef N = P.R[L];
            if (OccupiedMask(W) & Bit) // a leaf already: same attributes, or a voxel to repaint
            {
                if (!Attrs) return true;
                const uint32_t R = RecOf(N, W, P.O[L]);
                if (GetVal(N.Blk, R) == V) return true;
                if (L + 1 != MaxDepth) return false; // a coarse leaf to split
                PrepareChanges();
                PutVal(N.Blk, R, V);
                UpdatePath(P, L);
                return true;
            }
            const uint32_t Occ = OccupiedMask(W), Leaf = LeafMask(W), NL = NonLeafMask(W);
            if (L + 1 == MaxDepth) // set a voxel bit in the deepest node
            {
                if ((Leaf | Bit) == 0xFFu && L > 0) return false; // eight leaves: the engine merges
                if (Attrs) Prepare(N.Blk, 0, PopCount(Occ) + 1, 0);
                PrepareChanges();
                SetNode(N, (W & ~(SBR_NODE_LEAF_MASK | SBR_NODE_OCCUPIED_MASK)) | MakeNode(Leaf | Bit, Occ | Bit, 0, false));
                if (Attrs)
                {
                    GrowRecs(N, PopCount(Occ), PopCount(Occ & (Bit - 1u)));
                    PutVal(N.Blk, RecOf(N, MakeNode(Leaf | Bit, Occ | Bit, 0, false), P.O[L]), V);
                }
                UpdatePath(P, L);
                return true;
            }
            // A new branch: N's array grows by one, with a chain of one-child nodes below.
            const uint32_t K = PopCount(NL), Chain = MaxDepth - 1 - L;
            const NodeRef Old = K ? S.FirstChildOf(N, W) : NodeRef{N.Blk, kNone};
            const uint32_t Ba = Old.Blk;
            Block* BA = S.Blocks[Ba];
            const bool Tail = K && Old.Slot + K == BA->NextFreeSlot && BA->NextFreeSlot < kEntriesPerBlock;
            // The words read next are far apart and mostly not cached: start loading the old array
            // and the free runs the allocations will pop (their links), so the misses overlap.
            if (K) Prefetch(BA, Old.Slot);
            PrefetchFree(BA, K + 1);
            if (Chain > 1) PrefetchFree(BA, 1);
            // (A near pointer means the same block: N.Blk != Ba only behind N's own far pointer.)
            uint8_t Seq[SBR_MAX_DEPTH + 2];
            const size_t NS = InsertRuns(Tail ? 0 : K + 1, Chain, Seq);
            const bool Fits = TailUse(BA, Seq, NS) + (Tail ? 1u : 0u) <= kEntriesPerBlock - BA->NextFreeSlot;
            if (!Fits)
            {
                // A block with much free room in runs too short for this: pack it in place.
                if (!Repacked && BA->Edit.WasteSlots >= kEntriesPerBlock / 8 && Repack(Ba))
                {
                    Repacked = true;
                    continue; // the path moved: descend again
                }
                if (Evicted || (K == 0 && L == 0)) return false;
                if (P.Top > 0)
                {
                    Full = true; // Evict looks for the subtree to move from the root down
                    continue;
                }
                if (!Evict(X, Y, Z, P, K ? L : L - 1, Ba, K + 1, Chain - 1, Chain + 8)) return false;
                Evicted = true;
                continue;
            }
            if (N.Blk == Ba)
                Prepare(Ba, K + Chain, Attrs ? Chain + PopCount(Occ) + 1 : 0, 0);
            else
            {
                Prepare(Ba, K + Chain, Attrs ? Chain : 0, 0);
                if (Attrs) Prepare(N.Blk, 0, PopCount(Occ) + 1, 0);
            }
            PrepareChanges();
            // Nothing below throws.
            const uint32_t Rank = PopCount(NL & (Bit - 1u));
            uint32_t Arr;
            if (Tail)
            {
                Arr = Old.Slot;
                BA->NextFreeSlot += 1;
                if (Attrs) BA->AttrBase.resize(BA->NextFreeSlot);
                if (Weights) BA->Weight.resize(BA->NextFreeSlot);
                E.Used += 1;
                for (uint32_t I = K; I > Rank; --I) Shift(BA, Arr + I - 1, Arr + I);
            }
            else
            {
                Arr = AllocSlots(Ba, K + 1);
                for (uint32_t I = 0; I < Rank; ++I) Shift(BA, Old.Slot + I, Arr + I);
                for (uint32_t I = Rank; I < K; ++I) Shift(BA, Old.Slot + I, Arr + I + 1);
                if (K) FreeSlots(Ba, Old.Slot, K);
            }
            DirtyNodes(Ba, Arr, Arr + K + 1);
            // The chain: levels L+1 .. MaxDepth-1, the first at Arr + Rank.
            uint32_t Slot[SBR_MAX_DEPTH];
            Slot[L + 1] = Arr + Rank;
            for (uint32_t J = L + 2; J < MaxDepth; ++J) Slot[J] = AllocSlots(Ba, 1);
            for (uint32_t J = L + 1; J < MaxDepth; ++J)
            {
                const uint32_t O = OctantAt(P.M, MaxDepth - 1 - J), B = 1u << O;
                P.R[J] = NodeRef{Ba, Slot[J]};
                P.O[J] = O;
                BA->Entries[Slot[J]] = J + 1 < MaxDepth ? MakeNode(0, B, Slot[J + 1], false) : MakeNode(B, B, 0, false);
                DirtyNodes(Ba, Slot[J], Slot[J] + 1);
                if (Attrs)
                {
                    const uint32_t R = AllocRecs(Ba, 1);
                    BA->AttrBase[Slot[J]] = R;
                    std::memset(Rec(Ba, R), 0, Stride);
                    if (J + 1 == MaxDepth) PutVal(Ba, R, V);
                    else DirtyRecs(Ba, R, R + 1);
                }
                if (Weights) BA->Weight[Slot[J]] = 1.f;
            }
            // N itself.
            const uint32_t OldFar = K && IsFar(W) ? ChildPtr(W) : kNone;
            SetNode(N, Encode(N, Leaf, Occ | Bit, NodeRef{Ba, Arr}, OldFar));
            if (L + 1 == CellTable::kLevel && Tracking()) PutSiblings(X, Y, Z, NL | Bit, NodeRef{Ba, Arr}); // the array moved
            else if (L + 1 < CellTable::kLevel && Tracking()) PutCell(CellOf(X, Y, Z), P.R[CellTable::kLevel]); // a new cell
            if (Attrs) GrowRecs(N, PopCount(Occ), PopCount(Occ & (Bit - 1u)));
            UpdatePath(P, MaxDepth - 1);
            return true;
        }
    }

    // ---- delete ----
    // Removes voxel (X, Y, Z), a leaf at level L (the deepest); nodes that empty disappear.
    // Returns the level of the deepest node left on the voxel's path; Update false: its path is
    // left for the caller to recompute (UpdatePath(P, level)).
    uint32_t RemoveAt(int32_t X, int32_t Y, int32_t Z, Path& P, uint32_t L, bool Update = true)
    {
        uint32_t J = L;
        bool ChildGone = false; // octant O[J] of R[J] held a stored node that just disappeared
        for (;;)
        {
            const NodeRef N = P.R[J];
            Block* B = S.Blocks[N.Blk];
            const uint32_t W = B->Entries[N.Slot], Bit = 1u << P.O[J];
            const uint32_t Occ = OccupiedMask(W) & ~Bit, Leaf = LeafMask(W) & ~Bit;
            if (J > 0 && !Occ)
            {
                // N empties: free its array (its one stored child), far slot and record.
                if (ChildGone)
                {
                    const NodeRef A = S.FirstChildOf(N, W);
                    FreeSlots(A.Blk, A.Slot, 1);
                    if (IsFar(W)) FreeFar(N.Blk, ChildPtr(W));
                }
                if (Attrs) FreeRecs(N.Blk, B->AttrBase[N.Slot], 1);
                ChildGone = true;
                --J;
                continue;
            }
            uint32_t Word = (W & ~(SBR_NODE_LEAF_MASK | SBR_NODE_OCCUPIED_MASK)) | MakeNode(Leaf, Occ, 0, false);
            if (ChildGone)
            {
                const uint32_t NL = NonLeafMask(W), K = PopCount(NL), Rank = PopCount(NL & (Bit - 1u));
                const NodeRef A = S.FirstChildOf(N, W);
                if (K == 1)
                {
                    FreeSlots(A.Blk, A.Slot, 1);
                    if (IsFar(W)) FreeFar(N.Blk, ChildPtr(W));
                    Word = MakeNode(Leaf, Occ, 0, false);
                }
                else
                {
                    Block* BA = S.Blocks[A.Blk];
                    for (uint32_t I = Rank; I + 1 < K; ++I) Shift(BA, A.Slot + I + 1, A.Slot + I);
                    FreeSlots(A.Blk, A.Slot + K - 1, 1);
                    DirtyNodes(A.Blk, A.Slot + Rank, A.Slot + K - 1);
                }
                // The nodes of levels J+1..L went: the table's cell may have gone, its siblings moved.
                if (J + 1 <= CellTable::kLevel && Tracking())
                {
                    E.Cells.Ref[CellOf(X, Y, Z)] = kNone;
                    if (J + 1 == CellTable::kLevel && K > 1) PutSiblings(X, Y, Z, NL & ~Bit, A);
                }
            }
            SetNode(N, Word);
            if (Attrs) ShrinkRecs(N, PopCount(OccupiedMask(W)), PopCount(OccupiedMask(W) & (Bit - 1u)));
            if (Update) UpdatePath(P, J);
            return J;
        }
    }

    // Level of the leaf holding voxel (X, Y, Z), or -1 when it is empty or outside.
    int LeafLevel(int32_t X, int32_t Y, int32_t Z, Path& P)
    {
        const int32_t Side = int32_t(1) << MaxDepth;
        if (X < 0 || Y < 0 || Z < 0 || X >= Side || Y >= Side || Z >= Side) return -1;
        const uint32_t L = Descend(X, Y, Z, P);
        return OccupiedMask(P.W[L]) >> P.O[L] & 1u ? int(L) : -1;
    }

    bool Delete(int32_t X, int32_t Y, int32_t Z, bool& Removed)
    {
        Removed = false;
        Path P;
        const uint32_t L = Descend(X, Y, Z, P);
        if (!(OccupiedMask(P.W[L]) >> P.O[L] & 1u)) return true;
        if (L + 1 != MaxDepth) return false; // a coarse leaf to split
        if (P.Top > 0) // the nodes that empty reach above the path read: read it from the root
        {
            uint32_t J = L;
            while (J >= P.Top && OccupiedMask(P.W[J]) == 1u << P.O[J]) --J;
            if (J < P.Top) Descend(X, Y, Z, P, true);
        }
        static const int32_t D[6][3] = {{-1, 0, 0}, {1, 0, 0}, {0, -1, 0}, {0, 1, 0}, {0, 0, -1}, {0, 0, 1}};
        const bool Normals = S.HasNormal && E.NeighbourNormals;
        if (Normals)
            for (const auto& d : D)
            {
                Path Q;
                const int Lv = LeafLevel(X + d[0], Y + d[1], Z + d[2], Q);
                if (Lv >= 0 && uint32_t(Lv) + 1 != MaxDepth) return false; // a coarse neighbour would split
            }
        PrepareChanges();
        // Nothing below throws.
        const uint32_t J = RemoveAt(X, Y, Z, P, L, !Normals);
        Removed = true;
        if (Normals)
        {
            RefreshNeighbours(X, Y, Z, D);
            UpdatePath(P, J); // once for the voxel's path and the neighbours' records on it
        }
        return true;
    }
    // The six face neighbours of a removed voxel get normals derived from their neighbours. Each
    // one's summaries are recomputed only below the deepest node it shares with the removed
    // voxel (a node on the voxel's path, which survives: it holds the neighbour), as any node
    // holding two face neighbours holds the voxel too; the caller then recomputes the voxel's
    // path once (before: six paths to the root more, most of a delete with normals).
    void RefreshNeighbours(int32_t X, int32_t Y, int32_t Z, const int32_t (*D)[3])
    {
        for (int I = 0; I < 6; ++I)
        {
            const int32_t Qx = X + D[I][0], Qy = Y + D[I][1], Qz = Z + D[I][2];
            Path Q;
            const int Lv = LeafLevel(Qx, Qy, Qz, Q);
            if (Lv < 0) continue;
            uint32_t Nm;
            if (!DeriveNormal(S, Qx, Qy, Qz, Nm)) continue;
            const NodeRef N = Q.R[Lv];
            const uint32_t R = RecOf(N, Q.W[Lv], Q.O[Lv]);
            Val V = GetVal(N.Blk, R);
            if (V.N == Nm) continue;
            V.N = Nm;
            PutVal(N.Blk, R, V);
            // The deepest level whose node holds both voxels: below the highest differing bit.
            const uint32_t Diff = uint32_t(X ^ Qx) | uint32_t(Y ^ Qy) | uint32_t(Z ^ Qz);
            const uint32_t Shared = MaxDepth - 1 - HighBit32(Diff);
            if (uint32_t(Lv) > Shared) UpdatePath(Q, uint32_t(Lv), Shared);
        }
    }
};

// ---- the lean paths of geometry-only scenes ----
// Scenes without attributes, with a valid cell table: the voxel's descent starts at its cell and
// records only the words and places of the levels below; nothing is recomputed above. These are
// every W3 edit but a few (docs/PERFORMANCE.md); whatever they decline (a cell the table lacks, a
// coarse leaf, nodes of the table's level that empty) goes to Point, before any change.
struct Lean
{
    sbr_svo& S;
    EditState& E;
    uint32_t MaxDepth;
    uint64_t M; // the voxel's Morton code (levels kLevel and below)
    NodeRef R[SBR_MAX_DEPTH];
    uint32_t W[SBR_MAX_DEPTH];
    uint8_t Bits[SBR_MAX_DEPTH]; // the voxel's octant bit at each level of the descent

    Lean(sbr_svo& Scene, EditState& State) : S(Scene), E(State), MaxDepth(Scene.MaxDepth), M(0) {}
    static bool Applies(const sbr_svo& S, const EditState& E)
    {
        return !S.AttrStride && E.Cells.Valid && S.MaxDepth >= CellTable::kLevel + 2;
    }
    uint32_t BitAt(uint32_t L) const { return 1u << OctantAt(M, MaxDepth - 1 - L); }
    // Descends from the voxel's cell to the level whose octant holds it (empty or a leaf):
    // kNone when the table has no node for the cell.
    uint32_t Descend(int32_t X, int32_t Y, int32_t Z)
    {
        const uint32_t Sh = MaxDepth - CellTable::kLevel;
        const uint32_t V = E.Cells.Ref[(uint32_t(X) >> Sh) + CellTable::kSide * ((uint32_t(Y) >> Sh) + CellTable::kSide * (uint32_t(Z) >> Sh))];
        if (V == kNone) return kNone;
        M = Sh <= 8 ? Morton8(X, Y, Z) : Morton(X, Y, Z);
        NodeRef N = CellTable::Unpack(V);
        for (uint32_t L = CellTable::kLevel;; ++L)
        {
            const uint32_t Wd = S.Blocks[N.Blk]->Entries[N.Slot], Bit = BitAt(L);
            R[L] = N;
            W[L] = Wd;
            Bits[L] = uint8_t(Bit);
            if (!(NonLeafMask(Wd) & Bit) || L + 1 == MaxDepth) return L;
            N = S.FirstChildOf(N, Wd);
            N.Slot += PopCount(NonLeafMask(Wd) & (Bit - 1u));
        }
    }
    // Starts loading the first two free singles of block B (a list of two or more): the second's
    // place is the first's link, so it is read (not waited for) while the edit goes on. W3 inserts
    // 2-2.5% faster in ten interleaved rounds.
    static void PrefetchSingles(const Block* B)
    {
        const uint32_t H = B->Edit.FreeNodes[1];
        Point::Prefetch(B, H);
        const uint32_t Next = B->Entries[H];
        if (Next < kEntriesPerBlock) Point::Prefetch(B, Next);
    }

    // 1: inserted (or set already), -1: declined (nothing changed): eight leaves to merge, or a
    // block too full for the new runs (Point packs it or moves a subtree out).
    int Insert(int32_t X, int32_t Y, int32_t Z)
    {
        const uint32_t L = Descend(X, Y, Z);
        if (L == kNone) return -1;
        const uint32_t Wd = W[L], Bit = Bits[L];
        const NodeRef N = R[L];
        if (OccupiedMask(Wd) & Bit) return 1; // a leaf already
        if (L + 1 == MaxDepth) // a voxel bit in the deepest node
        {
            if ((LeafMask(Wd) | Bit) == 0xFFu) return -1;
            Room(E.Changed, S.Blocks.size() + 1);
            WriteNode(S, E, N, Wd | Bit | Bit << SBR_NODE_OCCUPIED_SHIFT);
            return 1;
        }
        // A new branch: N's array grows by one (in its block), with a chain of one-child nodes below.
        const uint32_t NL = NonLeafMask(Wd), K = PopCount(NL), Chain = MaxDepth - 1 - L;
        const NodeRef Old = K ? S.FirstChildOf(N, Wd) : NodeRef{N.Blk, kNone};
        const uint32_t Ba = Old.Blk;
        Block* BA = S.Blocks[Ba];
        const bool Tail = K && Old.Slot + K == BA->NextFreeSlot && BA->NextFreeSlot < kEntriesPerBlock;
        if (K) Point::Prefetch(BA, Old.Slot);
        Point::PrefetchFree(BA, K + 1);
        if (Chain > 2 && BA->Edit.FreeRuns[1] > 1) PrefetchSingles(BA); // the chain takes two singles or more
        else if (Chain > 1) Point::PrefetchFree(BA, 1);
        uint8_t Seq[SBR_MAX_DEPTH + 2];
        const size_t NS = Point::InsertRuns(Tail ? 0 : K + 1, Chain, Seq);
        if (Point::TailUse(BA, Seq, NS) + (Tail ? 1u : 0u) > kEntriesPerBlock - BA->NextFreeSlot) return -1;
        Room(E.Changed, S.Blocks.size() + 1);
        // Nothing below throws.
        const uint32_t Rank = PopCount(NL & (Bit - 1u));
        uint32_t Arr;
        if (Tail)
        {
            Arr = Old.Slot;
            BA->NextFreeSlot += 1;
            E.Used += 1;
            for (uint32_t I = K; I > Rank; --I) BA->Entries[Arr + I] = BA->Entries[Arr + I - 1];
        }
        else
        {
            Arr = TakeNodes(*BA, E, K + 1);
            for (uint32_t I = 0; I < Rank; ++I) BA->Entries[Arr + I] = BA->Entries[Old.Slot + I];
            for (uint32_t I = Rank; I < K; ++I) BA->Entries[Arr + I + 1] = BA->Entries[Old.Slot + I];
            if (K) PushFreeNodes(*BA, E, Old.Slot, K);
        }
        MarkNodes(S, E, Ba, Arr, Arr + K + 1);
        // The chain: levels L+1 .. MaxDepth-1, the first at Arr + Rank, the others single runs.
        uint32_t At = Arr + Rank;
        for (uint32_t J = L + 1;; ++J)
        {
            const uint32_t B = BitAt(J);
            if (J + 1 == MaxDepth)
            {
                BA->Entries[At] = MakeNode(B, B, 0, false);
                if (J > L + 1) MarkNodes(S, E, Ba, At, At + 1);
                break;
            }
            const uint32_t Next = TakeNodes(*BA, E, 1);
            BA->Entries[At] = MakeNode(0, B, Next, false);
            if (J > L + 1) MarkNodes(S, E, Ba, At, At + 1);
            At = Next;
        }
        // N itself: a near pointer, or its far pointer (to another block) re-aimed.
        if (Ba == N.Blk)
        {
            if (K && IsFar(Wd)) PushFreeFar(*S.Blocks[N.Blk], ChildPtr(Wd));
            WriteNode(S, E, N, MakeNode(LeafMask(Wd), OccupiedMask(Wd) | Bit, Arr, false));
        }
        else
        {
            S.Blocks[N.Blk]->FarPtrs[ChildPtr(Wd)] = FarPtr{Ba, Arr};
            ListChanged(S, E, N.Blk);
            S.Blocks[N.Blk]->Edit.DirtyFar.Add(ChildPtr(Wd), ChildPtr(Wd) + 1);
            WriteNode(S, E, N, MakeNode(LeafMask(Wd), OccupiedMask(Wd) | Bit, ChildPtr(Wd), true));
        }
        return 1;
    }

    // 1: removed, 0: it was empty, -1: declined (nothing changed).
    int Delete(int32_t X, int32_t Y, int32_t Z)
    {
        const uint32_t L = Descend(X, Y, Z);
        if (L == kNone) return -1;
        if (!(OccupiedMask(W[L]) & Bits[L])) return 0;
        if (L + 1 != MaxDepth) return -1; // a coarse leaf to split
        // J: the deepest node that keeps a child; the ones below it empty and go.
        uint32_t J = L;
        while (OccupiedMask(W[J]) == Bits[J])
        {
            if (J == CellTable::kLevel) return -1; // the cell's node empties: the table changes
            --J;
        }
        Room(E.Changed, S.Blocks.size() + 1);
        // Nothing below throws.
        for (uint32_t I = J + 2; I <= L; ++I) // the one-node arrays of the emptied nodes
        {
            PushFreeNodes(*S.Blocks[R[I].Blk], E, R[I].Slot, 1);
            if (IsFar(W[I - 1])) PushFreeFar(*S.Blocks[R[I - 1].Blk], ChildPtr(W[I - 1]));
        }
        const uint32_t Wj = W[J], B = Bits[J];
        uint32_t Word = Wj & ~(B | B << SBR_NODE_OCCUPIED_SHIFT);
        if (J < L) // node J loses the stored child of octant B
        {
            const uint32_t NL = NonLeafMask(Wj), K = PopCount(NL), Rank = PopCount(NL & (B - 1u));
            const NodeRef A = S.FirstChildOf(R[J], Wj);
            Block* BA = S.Blocks[A.Blk];
            if (K == 1)
            {
                PushFreeNodes(*BA, E, A.Slot, 1);
                if (IsFar(Wj)) PushFreeFar(*S.Blocks[R[J].Blk], ChildPtr(Wj));
                Word &= SBR_NODE_LEAF_MASK | SBR_NODE_OCCUPIED_MASK;
            }
            else
            {
                for (uint32_t I = Rank; I + 1 < K; ++I) BA->Entries[A.Slot + I] = BA->Entries[A.Slot + I + 1];
                PushFreeNodes(*BA, E, A.Slot + K - 1, 1);
                MarkNodes(S, E, A.Blk, A.Slot + Rank, A.Slot + K - 1);
            }
        }
        WriteNode(S, E, R[J], Word);
        return 1;
    }
};

} // namespace

bool PointInsert(sbr_svo& S, EditState& E, int32_t X, int32_t Y, int32_t Z, Val V)
{
    if (Lean::Applies(S, E) && Lean(S, E).Insert(X, Y, Z) > 0) return true;
    Point P(S, E);
    return P.Insert(X, Y, Z, V);
}

bool PointDelete(sbr_svo& S, EditState& E, int32_t X, int32_t Y, int32_t Z, bool& Removed)
{
    if (Lean::Applies(S, E))
    {
        const int R = Lean(S, E).Delete(X, Y, Z);
        if (R >= 0)
        {
            Removed = R > 0;
            return true;
        }
    }
    Point P(S, E);
    return P.Delete(X, Y, Z, Removed);
}

bool FillCells(const sbr_svo& S, uint32_t* Out, NodeRef R, uint32_t L, uint32_t X, uint32_t Y, uint32_t Z)
{
    constexpr uint32_t Level = CellTable::kLevel, Side = CellTable::kSide;
    struct Item
    {
        NodeRef R;
        uint32_t L, X, Y, Z; // level, cell of that level
    };
    Item Stack[8 * Level + 1];
    uint32_t N = 0;
    Stack[N++] = Item{R, L, X, Y, Z};
    while (N)
    {
        const Item It = Stack[--N];
        if (It.L == Level)
        {
            if (It.R.Blk >= CellTable::kMaxBlocks) return false;
            Out[It.X + Side * (It.Y + Side * It.Z)] = CellTable::Pack(It.R);
            continue;
        }
        const uint32_t W = S.Node(It.R);
        for (uint32_t O = 0; O < 8; ++O)
            if (NonLeafMask(W) >> O & 1u)
                Stack[N++] = Item{S.Child(It.R, O), It.L + 1, It.X * 2 + (O & 1u), It.Y * 2 + (O >> 1 & 1u), It.Z * 2 + (O >> 2)};
    }
    return true;
}

void RefreshCells(sbr_svo& S, EditState& E, int32_t X, int32_t Y, int32_t Z)
{
    constexpr uint32_t Level = CellTable::kLevel, Side = CellTable::kSide;
    if (!E.Cells.Valid) return;
    // From the root to the voxel's node of level Level - 1, or to the first level whose octant
    // holds no stored node (a leaf or empty: no cells below it now).
    const uint32_t Sh = S.MaxDepth - Level;
    const uint32_t Cx = uint32_t(X) >> Sh, Cy = uint32_t(Y) >> Sh, Cz = uint32_t(Z) >> Sh; // the voxel's cell
    NodeRef R = S.Root;
    uint32_t L = 0;
    for (; L + 1 < Level; ++L)
    {
        const uint32_t B = Level - 1 - L, O = (Cx >> B & 1u) | (Cy >> B & 1u) << 1 | (Cz >> B & 1u) << 2;
        if (!(NonLeafMask(S.Node(R)) >> O & 1u)) break;
        R = S.Child(R, O);
    }
    // Level L's node R stands: its cells (side 2^(Level - L) of them per axis) are written again.
    const uint32_t B = Level - L, X0 = Cx >> B << B, Y0 = Cy >> B << B, Z0 = Cz >> B << B, N = 1u << B;
    for (uint32_t Z1 = Z0; Z1 < Z0 + N; ++Z1)
        for (uint32_t Y1 = Y0; Y1 < Y0 + N; ++Y1)
            for (uint32_t X1 = X0; X1 < X0 + N; ++X1) E.Cells.Ref[X1 + Side * (Y1 + Side * Z1)] = kNone;
    if (!FillCells(S, E.Cells.Ref.data(), R, L, Cx >> B, Cy >> B, Cz >> B)) DropCells(E);
}

void BuildCells(const sbr_svo& S, Vec<uint32_t>& Out)
{
    constexpr uint32_t Side = CellTable::kSide;
    Out.assign(size_t(Side) * Side * Side, kNone);
    if (!FillCells(S, Out.data(), S.Root, 0, 0, 0, 0)) throw std::bad_alloc(); // callers check the block count first
}

} // namespace sbr
