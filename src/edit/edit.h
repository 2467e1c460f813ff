// Dynamic edits: internal state shared by the edit module's files.
//
// Every edit is all or nothing. The general engine (engine.cpp) runs as a transaction: writes to
// storage that existed before the edit are logged (kind, block, index, old word) and each touched
// block's header is snapshotted once, so that an exception (an allocation failure) rolls the
// scene back exactly; runs orphaned by the edit are freed only when it commits, so an edit never
// reuses storage it may have to restore. The single-voxel fast path (fast_path.h) needs no log:
// it reserves everything it can need before its first write. Both take storage from the one
// allocator (allocator.h).
#pragma once

#include "core/error.h"
#include "core/progress.h"
#include "core/scene.h"
#include "edit/cell_table.h"
#include "edit/group_records.h"
#include "edit/value_rows.h"

namespace sbr {

// The stored attributes of one voxel or octant, packed as in its record: the built-ins, and the
// user channels' row as a handle into the edit's ValueRows (value_rows.h; equal handles, equal
// values).
struct VoxelAttrs
{
    uint32_t C = 0, N = 0; // packed colour and normal (0 for channels the scene lacks)
    uint32_t U = 0;        // the user channels' row (0: none, in scenes without user channels)
    bool operator==(const VoxelAttrs& O) const { return C == O.C && N == O.N && U == O.U; }
    bool operator!=(const VoxelAttrs& O) const { return !(*this == O); }
};

// Morton codes: X, Y and Z interleaved (octants numbered x, then y, then z), so the octant of
// every level is 3 bits of one word. kSpread[V]: the 8 bits of V three apart (a 1 KB table).
struct SpreadTable
{
    uint32_t V[256];
    constexpr SpreadTable() : V()
    {
        for (uint32_t I = 0; I < 256; ++I)
            for (uint32_t B = 0; B < 8; ++B) V[I] |= (I >> B & 1u) << (3 * B);
    }
};
inline constexpr SpreadTable kSpread;
inline uint64_t Spread3(uint32_t V) // up to 21 bits
{
    return uint64_t(kSpread.V[V & 0xFFu]) | uint64_t(kSpread.V[V >> 8 & 0xFFu]) << 24 | uint64_t(kSpread.V[V >> 16 & 0x1Fu]) << 48;
}
inline uint64_t Morton(int32_t X, int32_t Y, int32_t Z) { return Spread3(uint32_t(X)) | Spread3(uint32_t(Y)) << 1 | Spread3(uint32_t(Z)) << 2; }
// The same for the low 16 bits only (scenes of up to 2^16 voxels a side: two lookups a coordinate).
inline uint64_t Spread16(uint32_t V) { return uint64_t(kSpread.V[V & 0xFFu]) | uint64_t(kSpread.V[V >> 8 & 0xFFu]) << 24; }
inline uint64_t Morton16(int32_t X, int32_t Y, int32_t Z)
{
    return Spread16(uint32_t(X)) | Spread16(uint32_t(Y)) << 1 | Spread16(uint32_t(Z)) << 2;
}
// The same for the low 8 bits only (the levels below a cell of the table, in most scenes).
inline uint64_t Morton8(int32_t X, int32_t Y, int32_t Z)
{
    return uint64_t(kSpread.V[uint32_t(X) & 0xFFu]) | uint64_t(kSpread.V[uint32_t(Y) & 0xFFu]) << 1 |
           uint64_t(kSpread.V[uint32_t(Z) & 0xFFu]) << 2;
}
// The octant of bit Bit of the coordinates (Bit = MaxDepth - 1 - level).
inline uint32_t OctantAt(uint64_t M, uint32_t Bit) { return uint32_t(M >> (3 * Bit)) & 7u; }

// Voxels in an octant of side 2^H (H < 21), as the float weights count them: a power of two,
// converted exactly with a shift (std::ldexp costs far more, and the first attribute edit calls
// this for every node).
inline float OctantVoxels(uint32_t H) { return float(uint64_t(1) << (3 * H)); }

struct EditState
{
    struct LogEntry
    {
        uint32_t Kind, Blk, Index, Old;
    };
    struct Snap
    {
        uint32_t Blk, NextFreeSlot;
        BlockEdit Edit;
        size_t Far, Base, Weight, Recs, FreeRecs;
        size_t Streams; // the first of the block's user streams' entries in StreamSnaps
    };
    // A user stream of a snapshotted block: its bytes, whether it was uniform, and its one value
    // then (an expansion and later writes replace it).
    struct StreamSnap
    {
        size_t Bytes;
        bool Uniform;
        ChannelValue Value;
    };
    struct Pending
    {
        uint32_t Kind, Blk, Index, Size;
    };
    Vec<LogEntry> Log;
    Vec<Snap> Snaps;
    Vec<StreamSnap> StreamSnaps;
    Vec<Pending> Frees;
    Vec<uint32_t> Changed; // blocks whose BlockEdit dirty ranges are set
    Vec<int32_t> RemovedBoxes; // leaf boxes (x, y, z, side) a remove brush emptied (exposed normals)
    CellTable Cells;           // the fast path's shortcut past the top levels (cell_table.h)
    GroupRecords Groups;       // the running edit's captured groups (group_records.h)
    ValueRows Values;          // the running edit's user-channel rows (value_rows.h)
    uint32_t Epoch = 0;
    uint32_t AllocBlock = kNone; // block new runs go to when the preferred one is full
    uint32_t RootChanged = 0, Relaid = 0;
    bool Weights = false;        // Block::Weight filled (attribute scenes, after the first edit)
    double CompactWaste = 0.5;
    bool NeighbourNormals = true;
    uint64_t Compactions = 0;
    uint64_t Used = 0, Waste = 0; // node slots below NextFreeSlot over all blocks, and those in free runs
    // scene-level snapshot of the running edit
    size_t SnapBlocks = 0, SnapChanged = 0;
    NodeRef SnapRoot{0, 0};
    uint32_t SnapRootAttr[2] = {0, 0};
    ChannelValue SnapChannelRoot[kMaxChannels] = {};
    uint32_t SnapAllocBlock = kNone, SnapRootChanged = 0;
    uint64_t SnapUsed = 0, SnapWaste = 0;

    explicit EditState(Memory* M)
        : Log(HookAllocator<LogEntry>(M)), Snaps(HookAllocator<Snap>(M)), StreamSnaps(HookAllocator<StreamSnap>(M)),
          Frees(HookAllocator<Pending>(M)), Changed(HookAllocator<uint32_t>(M)), RemovedBoxes(HookAllocator<int32_t>(M)), Cells(M),
          Groups(M), Values(M)
    {
    }
};

// Change tracking: block Blk goes into E.Changed (once; may throw unless E.Changed has room for
// every block); [Lo, Hi) joins the block's dirty ranges R (never throws).
inline void ListChanged(sbr_svo& S, EditState& E, uint32_t Blk)
{
    Block* B = S.Blocks[Blk];
    if (B->Edit.Listed) return;
    E.Changed.push_back(Blk);
    B->Edit.Listed = 1;
}
inline void WidenRange(DirtyRanges& R, uint32_t Lo, uint32_t Hi) { R.Add(Lo, Hi); }
// The units of BlockEdit::DirtyAttr per record: stream 0's bytes, so that SBR_TakeChanges hands
// them out as they are, or 1 (record indices) where stream 0 is empty.
inline uint32_t DirtyRecordUnit(const sbr_svo& S) { return S.AttrStride ? S.AttrStride : 1u; }
// A write the fast path makes without undo (its changes are all prepared first): nodes [Lo, Hi)
// of block Blk join its dirty ranges; WriteNode stores one word and marks it.
inline void MarkNodes(sbr_svo& S, EditState& E, uint32_t Blk, uint32_t Lo, uint32_t Hi)
{
    ListChanged(S, E, Blk);
    WidenRange(S.Blocks[Blk]->Edit.DirtyNodes, Lo, Hi);
}
inline void WriteNode(sbr_svo& S, EditState& E, NodeRef N, uint32_t W)
{
    S.Blocks[N.Blk]->Entries[N.Slot] = W;
    MarkNodes(S, E, N.Blk, N.Slot, N.Slot + 1);
}

EditState& CreateEditState(sbr_svo& S); // S.Edit, made and counted (may throw; edit_state.cpp)
// The scene's edit state, created on first use (may throw); inline, as every edit asks for it.
inline EditState& GetEditState(sbr_svo& S) { return S.Edit ? *S.Edit : CreateEditState(S); }
void EnsureWeights(sbr_svo& S, EditState& E); // fills Block::Weight for attribute scenes (may throw)
// The same, calling it only when there is something to do (every single-voxel edit asks).
inline void NeedWeights(sbr_svo& S, EditState& E)
{
    if (S.HasRecords() && !E.Weights) EnsureWeights(S, E);
}
// Re-packs every block, all or nothing (may throw; Prog's Cancelled too, leaving the tree as it was).
// Workers > 1, in a scene without records and without Prog: the subtrees below level 2 are
// re-packed on up to Workers threads (core/parallel.h), each worker's into blocks of its own;
// the same tree, a layout that depends on which worker took which subtree.
void CompactScene(sbr_svo& S, ProgressReporter* Prog = nullptr, uint32_t Workers = 1);
// CompactScene (Workers as there) in a scene without records, less the voxels of the sorted,
// distinct Morton codes Keys[0, N): the tree the delete of those voxels then the compaction
// would leave, made in one re-pack of the old tree, which stays untouched until the new one is
// in place (may throw: the scene as it was). Returns the voxels it removed (those occupied).
uint64_t CompactWithout(sbr_svo& S, const uint64_t* Keys, size_t N, uint32_t Workers);
// Compacts when the waste is over E.CompactWaste of the used slots (and at least 4096 slots);
// without memory for the copy, the tree stays as it is. The counts are below 2^63: converted as
// signed (one instruction each, where unsigned takes a branchy sequence).
void AutoCompact(sbr_svo& S) noexcept;
// Whether a scene of E's used slots with Waste of them wasted is over the limit.
inline bool OverWaste(const EditState& E, uint64_t Waste)
{
    return Waste >= 4096 && double(int64_t(Waste)) > E.CompactWaste * double(int64_t(E.Used)) && E.CompactWaste >= 0;
}
inline void MaybeAutoCompact(sbr_svo& S) noexcept
{
    if (OverWaste(*S.Edit, S.Edit->Waste)) AutoCompact(S);
}
uint64_t UsedSlots(const sbr_svo& S);
uint64_t WastedSlots(const sbr_svo& S);

// Point queries: whether voxel (X, Y, Z) is occupied (and its attributes); the normal of a voxel
// from its 26 neighbours (away from the occupied ones), false when they cancel.
bool Lookup(const sbr_svo& S, int32_t X, int32_t Y, int32_t Z, VoxelAttrs* V);
bool DeriveNormal(const sbr_svo& S, int32_t X, int32_t Y, int32_t Z, uint32_t& Packed);

// Single-voxel edits try two paths, in this order: the fast path (fast_path.cpp), which edits
// in place after one descent; when it declines (false: nothing changed), the general engine
// (engine.cpp) as a one-voxel brush in a transaction. The fast path is all or nothing without an
// undo log: it changes nothing until every allocation it needs has succeeded. It declines merging
// eight leaves, splitting a coarse leaf, a block too full for its runs with no subtree small
// enough to move out, and deletes in scenes that keep exposed normals (the engine's remove brush
// re-derives them: one mechanism). FastDelete sets Removed when the voxel was occupied.
bool FastInsert(sbr_svo& S, EditState& E, int32_t X, int32_t Y, int32_t Z, VoxelAttrs V);
bool FastDelete(sbr_svo& S, EditState& E, int32_t X, int32_t Y, int32_t Z, bool& Removed);
inline void DropCells(EditState& E) { E.Cells.Valid = false; E.Cells.EditsSinceDrop = 0; }

// The running sums behind an interior record: W voxels, and the sums of W * colour and W *
// normal; Summarise turns them into the count-weighted mean colour and normalised mean normal
// (core's SummariseAttributes, as the build computes them).
// With user channels it also keeps each octant's row and weight (up to 8), which Summarise
// reduces channel by channel (ValueRows::Reduce).
struct AttrSum
{
    double W = 0, C[3] = {0, 0, 0}, N[3] = {0, 0, 0};
    uint32_t K = 0, U[8];
    float UW[8];
    void Add(const sbr_svo& S, double Weight, VoxelAttrs V);
};
VoxelAttrs Summarise(const sbr_svo& S, const AttrSum& A);

} // namespace sbr
