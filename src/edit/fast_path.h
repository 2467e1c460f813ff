// The single-voxel fast path: an insert or delete as one descent, then changes in place, for
// every kind of scene. FastPath<kAttrs> is one template; kAttrs (the scene has attribute records)
// adds the record runs, weights and the summaries along the path, and the instantiation without
// attributes compiles to the geometry alone. Scenes without attributes descend from the cell
// table (cell_table.h) where it is valid; scenes with attributes descend from the root, as they
// recompute every summary on the path.
//
// An insert below an empty octant grows the parent's sibling array by one (in place at the end of
// its block when it is the last run there, else into a free run or the block's tail) and hangs a
// chain of one-child nodes below it, all in the block of that array, so every pointer stays near.
// A delete shrinks arrays in place and frees what empties.
//
// All or nothing without an undo log: every allocation the edit can need (vector capacity, a new
// block, room for the groups it captures) is made before the first write, so nothing after it
// can fail (the allocator runs with DirectWrites, allocator.h). In a scene with records, every
// node slot whose occupancy or node changes has its group captured first (group_records.h); the
// edit reads and writes those groups' records by (slot, octant) and lays them out at its end,
// in place where they fit. When the block of the array has no room, the edit makes some first
// (fast_path_room.cpp): it packs the block in place, or moves the largest subtree around the path
// that fits a quarter block to a block with room. Both change the layout only, never what the
// tree represents, and are complete before the edit starts.
#pragma once

#include "core/bits.h"
#include "edit/allocator.h"
#include "edit/edit.h"

#include <algorithm>
#include <cstring>

namespace sbr {

// The nodes a descent visits, from level Top down: R[L] is the node of level L, W[L] its word,
// Bit[L] the bit of its octant holding the voxel.
struct DescentPath
{
    NodeRef R[SBR_MAX_DEPTH];
    uint32_t W[SBR_MAX_DEPTH];
    uint8_t Bit[SBR_MAX_DEPTH];
    uint32_t Top; // 0, or the cell table's level (a descent from the voxel's cell)
    uint64_t M;   // the voxel's Morton code (the bits of levels Top and below)
};

// Grows a vector's capacity to at least Need (geometrically, at most Cap entries); may throw.
// The check is inline (every edit asks), the growth out of line.
template <typename T>
SBR_NOINLINE void GrowCapacity(Vec<T>& V, size_t Need, size_t Cap)
{
    size_t N = V.capacity() + V.capacity() / 2 + 16;
    if (N > Cap) N = Cap;
    if (N < Need) N = Need;
    V.reserve(N);
}
template <typename T>
inline void Room(Vec<T>& V, size_t Need, size_t Cap = SIZE_MAX)
{
    if (V.capacity() < Need) GrowCapacity(V, Need, Cap);
}

// The ways of making room an insert has tried (each at most once).
struct RoomTried
{
    bool Repacked = false, Evicted = false;
};

// What a subtree holds in its block: node slots, attribute records, far pointers.
struct SubtreeSize
{
    uint32_t Slots = 0, Recs = 0, Far = 0;
};

// One single-voxel edit of a scene with (kAttrs) or without attribute records: made for one
// Insert or Delete call (FastInsert, FastDelete).
template <bool kAttrs>
struct FastPath
{
    sbr_svo& S;
    EditState& E;
    const bool Weights;                        // Block::Weight is kept (attribute scenes, once edited)
    const uint32_t Stride, RecWords, MaxDepth; // record bytes and words (0 without attributes)
    // Whether descents may start from the cell table: attribute scenes need the whole path to
    // update the summaries above, and shallow scenes have nothing to skip.
    const bool UseCells;

    FastPath(sbr_svo& Scene, EditState& State)
        : S(Scene), E(State), Weights(kAttrs && State.Weights), Stride(kAttrs ? Scene.AttrStride : 0),
          RecWords(kAttrs ? Scene.AttrStride / 4 : 0), MaxDepth(Scene.MaxDepth),
          UseCells(!kAttrs && Scene.MaxDepth >= CellTable::kLevel + 2)
    {
        if constexpr (kAttrs) E.Groups.Begin(Scene);
    }

    // False: the engine must do the edit (nothing changed). kFromCell: the descent starts at the
    // cell table (scenes without attributes); whatever needs the path above the cell (a cell the
    // table lacks, a node of the table's level that empties, making room in a full block)
    // restarts the edit from the root, before any change. fast_path.cpp.
    template <bool kFromCell>
    bool Insert(int32_t X, int32_t Y, int32_t Z, VoxelAttrs V);
    template <bool kFromCell>
    bool Delete(int32_t X, int32_t Y, int32_t Z, bool& Removed);
    // The same from the root, out of line: the common edit from the cell keeps a small frame.
    static bool InsertFromRoot(sbr_svo& S, EditState& E, int32_t X, int32_t Y, int32_t Z, VoxelAttrs V);
    static bool DeleteFromRoot(sbr_svo& S, EditState& E, int32_t X, int32_t Y, int32_t Z, bool& Removed);

    // ---- descent and the cell table ----
    // Whether the table may start this descent: valid, or due for a rebuild that succeeds (never
    // throws; without memory for it, edits descend from the root).
    bool Cells()
    {
        if (!UseCells) return false;
        CellTable& T = E.Cells;
        if (T.Valid) return true;
        if (++T.EditsSinceDrop < CellTable::kRebuildAfter || S.Blocks.size() > CellTable::kMaxBlocks) return false;
        try
        {
            BuildCells(S, T.Ref);
        }
        catch (const std::bad_alloc&)
        {
            T.EditsSinceDrop = 0;
            return false;
        }
        T.Valid = true;
        return true;
    }
    bool Tracking() const { return UseCells && E.Cells.Valid; }
    uint32_t CellOf(int32_t X, int32_t Y, int32_t Z) const { return CellTable::CellOf(MaxDepth, X, Y, Z); }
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
    // Descends to the level whose octant O[L] holds the voxel: empty or a leaf (or the deepest
    // level). kFromCell: from the voxel's cell, or kNone when the table is not in use or lacks
    // the cell; else from the root.
    template <bool kFromCell>
    uint32_t Descend(int32_t X, int32_t Y, int32_t Z, DescentPath& P)
    {
        NodeRef R = S.Root;
        uint32_t L = 0;
        if constexpr (kFromCell)
        {
            if (!Cells()) return kNone;
            const uint32_t V = E.Cells.Ref[CellOf(X, Y, Z)];
            if (V == kNone) return kNone;
            R = CellTable::Unpack(V);
            L = CellTable::kLevel;
        }
        P.Top = L;
        P.M = MaxDepth - L <= 8 ? Morton8(X, Y, Z) : Morton(X, Y, Z); // the octants of levels L and below
        for (;; ++L)
            if (!DescendStep(R, L, P)) return L;
    }
    // One level of a descent: node R of level L joins P; false when the descent ends there, else
    // R becomes the child holding the voxel.
    SBR_ALWAYS_INLINE bool DescendStep(NodeRef& R, uint32_t L, DescentPath& P) const
    {
        const uint32_t W = S.Blocks[R.Blk]->Entries[R.Slot], Bit = 1u << OctantAt(P.M, MaxDepth - 1 - L);
        P.R[L] = R;
        P.W[L] = W;
        P.Bit[L] = uint8_t(Bit);
        if (!(NonLeafMask(W) & Bit) || L + 1 == MaxDepth) return false;
        R = S.FirstChildOf(R, W);
        R.Slot += PopCount(NonLeafMask(W) & (Bit - 1u));
        return true;
    }
    // The descents from the root for the voxels of the Morton codes Keys[0, N) (N <= 32) side by
    // side, one level at a time for all of them, each next node fetched ahead (Prefetch), so that
    // their cache misses overlap instead of following one another. Depth[J]: Descend's result
    // for Keys[J]; P[J] holds only the end of its path (R, W and Bit at Depth[J], Top and M: a
    // caller that needs the levels above descends again, Descend). The loop keeps the scene's
    // block table and each level's shift in locals: it writes nothing the descents read.
    void DescendMany(const uint64_t* Keys, size_t N, DescentPath* P, uint32_t* Depth) const
    {
        Block* const* Blocks = S.Blocks.data();
        NodeRef R[32];
        uint32_t Live = 0;
        for (size_t J = 0; J < N; ++J)
        {
            P[J].Top = 0;
            P[J].M = Keys[J];
            R[J] = S.Root;
            Live |= 1u << J;
        }
        for (uint32_t L = 0; Live; ++L)
        {
            const uint32_t Shift = 3 * (MaxDepth - 1 - L);
            const bool Last = L + 1 == MaxDepth;
            for (uint32_t M = Live; M; M &= M - 1)
            {
                const uint32_t J = LowBit32(M);
                const NodeRef Cur = R[J];
                const Block* B = Blocks[Cur.Blk];
                const uint32_t W = B->Entries[Cur.Slot], Bit = 1u << (uint32_t(Keys[J] >> Shift) & 7u), NL = NonLeafMask(W);
                if (!(NL & Bit) || Last)
                {
                    P[J].R[L] = Cur;
                    P[J].W[L] = W;
                    P[J].Bit[L] = uint8_t(Bit);
                    Depth[J] = L;
                    Live &= ~(1u << J);
                    continue;
                }
                NodeRef C{Cur.Blk, ChildPtr(W)};
                if (IsFar(W))
                {
                    const FarPtr& F = B->FarPtrs[ChildPtr(W)];
                    C = NodeRef{F.BlkIndex, F.NodeOffset};
                }
                C.Slot += PopCount(NL & (Bit - 1u));
                R[J] = C;
                Prefetch(Blocks[C.Blk], C.Slot);
            }
        }
    }
    // The words an insert reads next are far apart and mostly not cached: it starts loading them
    // (the old array, the free runs its allocations pop) so that the misses overlap.
    static void Prefetch(const Block* B, uint32_t Slot) { SBR_PREFETCH(&B->Entries[Slot]); }
    // The run TakeNodes(K) pops from the free lists, if any.
    static void PrefetchFree(const Block* B, uint32_t K)
    {
        if (const uint32_t Fit = FreeFits(*B, K)) Prefetch(B, B->Edit.FreeNodes[LowBit32(Fit)]);
    }
    // The first two free singles of block B (a list of two or more): the second's place is the
    // first's link, so it is read (not waited for) while the edit goes on.
    static void PrefetchSingles(const Block* B)
    {
        const uint32_t H = B->Edit.FreeNodes[1];
        Prefetch(B, H);
        const uint32_t Next = FreeLinkNext(B->Entries[H], kAttrs);
        if (Next < kEntriesPerBlock) Prefetch(B, Next);
    }

    // ---- change tracking (E.Changed has room for every block: see ReserveChanges) ----
    void DirtyNodes(uint32_t Blk, uint32_t Lo, uint32_t Hi) { MarkNodes(S, E, Blk, Lo, Hi); }
    void DirtyFar(uint32_t Blk, uint32_t I)
    {
        ListChanged(S, E, Blk);
        WidenRange(S.Blocks[Blk]->Edit.DirtyFar, I, I + 1);
    }
    void DirtyRecs(uint32_t Blk, uint32_t Lo, uint32_t Hi)
    {
        ListChanged(S, E, Blk);
        WidenRange(S.Blocks[Blk]->Edit.DirtyAttr, Lo * Stride, Hi * Stride);
    }
    void SetNode(NodeRef R, uint32_t W) { WriteNode(S, E, R, W); }

    // ---- capacity (may throw; changes nothing the tree or its counts can see) ----
    // Room in block Blk for Slots more node slots (their directory entries and weights), Recs
    // more records and Far far pointers, and for Groups groups to lay out (their free record runs).
    void Reserve(uint32_t Blk, uint32_t Slots, uint32_t Recs, uint32_t Far, uint32_t Groups = 0)
    {
        Block* B = S.Blocks[Blk];
        if (kAttrs && Slots) Room(B->GroupBase, (size_t(B->NextFreeSlot) + Slots + 7) / 8, kEntriesPerBlock / 8);
        if (kAttrs && Weights && Slots) Room(B->Weight, size_t(B->NextFreeSlot) + Slots, kEntriesPerBlock);
        if (kAttrs && Recs) E.Groups.L.Reserve(*B, size_t(E.Groups.L.Count(*B)) + Recs);
        if (kAttrs && Groups) Room(B->FreeRecs, B->FreeRecs.size() + 2 * size_t(Groups));
        if (Far) Room(B->FarPtrs, B->FarPtrs.size() + Far);
    }
    // Room for an edit that lays out at most Groups groups in block Blk (all its calls name the
    // same bound: each makes room for that many, not that many more) and captures at most
    // Captures groups in all: records at the end for each group, their free runs, the captures.
    void ReserveGroups(uint32_t Blk, uint32_t Groups, uint32_t Captures)
    {
        if constexpr (kAttrs)
        {
            Reserve(Blk, 0, Groups * kMaxRecordRun, 0, Groups);
            E.Groups.Reserve(Captures);
        }
    }
    void ReserveChanges() { Room(E.Changed, S.Blocks.size() + 1); }

    // ---- runs of slots, records and far pointers (allocator.h; never throw once reserved) ----
    // The runs an insert takes: its array (Array slots, 0: grown in place) and its chain's nodes
    // below the first (which is in the array), in the order HangChain takes them. Without
    // records each is a one-node array (reusing free singles); with records they are runs of
    // up to 8 consecutive slots, so that the chain lies in one or two groups and its insert (and
    // its delete) re-lays those instead of a group per node.
    static size_t InsertRuns(uint32_t Array, uint32_t Chain, uint8_t* Seq)
    {
        size_t N = 0;
        if (Array) Seq[N++] = uint8_t(Array);
        if constexpr (!kAttrs)
            for (uint32_t I = 1; I < Chain; ++I) Seq[N++] = 1;
        else
            for (uint32_t Left = Chain ? Chain - 1 : 0; Left;)
            {
                const uint32_t K = std::min<uint32_t>(Left, 8);
                Seq[N++] = uint8_t(K);
                Left -= K;
            }
        return N;
    }
    uint32_t AllocSlots(Block* B, uint32_t Blk, uint32_t K) { return TakeNodes(*B, Blk, E, K, kAttrs, kAttrs && Weights, DirectWrites{}); }
    // Frees K slots (their groups captured already, in a scene with records, where the freed
    // words become 0 and are uploaded as such).
    void FreeSlots(uint32_t Blk, uint32_t Slot, uint32_t K)
    {
        PushFreeNodes(*S.Blocks[Blk], E, Slot, K, kAttrs);
        if constexpr (kAttrs) DirtyNodes(Blk, Slot, Slot + K);
    }
    // Frees slots [Lo, Hi) of block Blk (none when Lo is kNone) as runs of 8 and the rest.
    void FreeStretch(uint32_t Blk, uint32_t Lo, uint32_t Hi)
    {
        if (Lo == kNone) return;
        for (; Lo < Hi; Lo += 8) FreeSlots(Blk, Lo, Hi - Lo < 8 ? Hi - Lo : 8);
    }
    uint32_t AllocFar(uint32_t Blk) { return TakeFarSlot(*S.Blocks[Blk], Blk, DirectWrites{}); } // room checked (FarRoom)
    void FreeFar(uint32_t Blk, uint32_t I) { PushFreeFar(*S.Blocks[Blk], I); }
    // Whether N more far pointers surely fit the block's table (15-bit indices).
    bool FarRoom(uint32_t Blk, size_t N) const { return S.Blocks[Blk]->FarPtrs.size() + N <= size_t(SBR_NODE_MAX_CHILD_PTR) + 1u; }
    // The word of the node at Self with masks Leaf/Occ and children at C (reusing its far slot
    // OldFar, or freeing it when C is near).
    SBR_ALWAYS_INLINE uint32_t Encode(NodeRef Self, uint32_t Leaf, uint32_t Occ, NodeRef C, uint32_t OldFar)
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
    // Captures the group of the node slot R (kAttrs; room reserved): before its word changes.
    uint32_t Touch(NodeRef R) { return E.Groups.Ensure(S, R.Blk, R.Slot); }
    // Moves the node at slot From to slot To of block Blk (word, records, weight).
    void Shift(uint32_t Blk, Block* B, uint32_t From, uint32_t To)
    {
        if constexpr (kAttrs)
        {
            const uint32_t IF = Touch(NodeRef{Blk, From}), IT = Touch(NodeRef{Blk, To});
            E.Groups.Move(IF, From, IT, To);
            if (Weights) B->Weight[To] = B->Weight[From];
        }
        B->Entries[To] = B->Entries[From];
    }

    // ---- attributes along the path (kAttrs) ----
    // The built-in attributes of octant Oct (occupied) of the node at R, as they are now.
    VoxelAttrs GetVal(NodeRef R, uint32_t Oct)
    {
        const uint8_t* P = E.Groups.Live(S, R, Oct);
        VoxelAttrs V;
        if (S.HasColour) std::memcpy(&V.C, P + S.ColourOffset, 4);
        if (S.HasNormal) std::memcpy(&V.N, P + S.NormalOffset, 4);
        return V;
    }
    void PutVal(NodeRef R, uint32_t Oct, VoxelAttrs V)
    {
        const uint32_t G = E.Groups.Find(R.Blk, R.Slot >> 3);
        uint8_t* P;
        if (G != kNone) P = E.Groups.Row(G, R.Slot, Oct);
        else
        {
            const uint32_t Rec = S.RecordIndex(R, Oct);
            P = S.Blocks[R.Blk]->Records().data() + size_t(Rec) * Stride;
            DirtyRecs(R.Blk, Rec, Rec + 1);
        }
        if (S.HasColour) std::memcpy(P + S.ColourOffset, &V.C, 4);
        if (S.HasNormal) std::memcpy(P + S.NormalOffset, &V.N, 4);
    }
    VoxelAttrs Summary(NodeRef R, uint32_t Level, float& Weight);
    void UpdatePath(const DescentPath& P, uint32_t From);
    // Lays the captured groups out again (group_records.h), in place where they fit.
    void Relay();

    // ---- the insert's pieces (fast_path.cpp) ----
    bool Repaint(DescentPath& P, uint32_t L, VoxelAttrs V);
    bool SetVoxelBit(DescentPath& P, uint32_t L, VoxelAttrs V);
    void HangChain(DescentPath& P, uint32_t L, Block* BA, uint32_t Ba, uint32_t At, VoxelAttrs V);

    // ---- making room (fast_path_room.cpp) ----
    bool MakeRoom(int32_t X, int32_t Y, int32_t Z, const DescentPath& P, uint32_t L, RoomTried& Tried);
    bool Repack(uint32_t Ba);
    bool Evict(int32_t X, int32_t Y, int32_t Z, const DescentPath& P, uint32_t Lowest, uint32_t Ba, uint32_t Array,
               uint32_t Singles);
    bool Measure(NodeRef A, uint32_t K, SubtreeSize& C, uint32_t Limit, uint32_t Skip = kNone);
    uint32_t CopyOut(NodeRef A, uint32_t K, uint32_t Bn);
    template <bool kWeights>
    uint32_t CopyOutAs(NodeRef A, uint32_t K, uint32_t Bn);
    uint32_t FreshBlock(uint32_t Slots, uint32_t Recs, uint32_t Far, uint32_t Groups);
};

// Before a batch insert's walk (batch_insert.cpp) of a scene without attributes: makes room, as the
// single insert does (MakeRoom), in the blocks that the new sibling arrays and chains of the
// sorted, distinct Morton codes Keys[0, N) will go to (the block of the array that grows), each
// block's share of the batch counted together. A change of layout only, complete at each step
// (an exception leaves a valid scene with the same voxels); where no room can be made, the walk
// puts those runs in another block. fast_path_room.cpp.
void MakeRoomForInserts(sbr_svo& S, EditState& E, const uint64_t* Keys, size_t N);

} // namespace sbr
