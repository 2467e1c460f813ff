// Dynamic edits (report chapter 4): internal state shared by the edit module's files.
//
// Every edit runs as a transaction: writes to storage that existed before the edit are logged
// (kind, block, index, old word) and each touched block's header is snapshotted once, so that an
// exception (an allocation failure) rolls the scene back exactly. Runs orphaned by the edit are
// freed only when it commits, so an edit never reuses storage it may have to restore.
#pragma once

#include "core/error.h"
#include "core/progress.h"
#include "core/scene.h"

namespace sbr {

struct Val
{
    uint32_t C = 0, N = 0; // packed colour and normal (0 for channels the scene lacks)
    bool operator==(const Val& O) const { return C == O.C && N == O.N; }
    bool operator!=(const Val& O) const { return !(*this == O); }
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
// The same for the low 8 bits only (the levels below a cell of the table, in most scenes).
inline uint64_t Morton8(int32_t X, int32_t Y, int32_t Z)
{
    return uint64_t(kSpread.V[uint32_t(X) & 0xFFu]) | uint64_t(kSpread.V[uint32_t(Y) & 0xFFu]) << 1 |
           uint64_t(kSpread.V[uint32_t(Z) & 0xFFu]) << 2;
}
// The octant of bit Bit of the coordinates (Bit = MaxDepth - 1 - level).
inline uint32_t OctantAt(uint64_t M, uint32_t Bit) { return uint32_t(M >> (3 * Bit)) & 7u; }

// Voxels in an octant of side 2^H (H < 21), as the float weights count them: a power of two,
// converted exactly (std::ldexp was a tenth of the first attribute edit's weight fill).
inline float OctantVoxels(uint32_t H) { return float(uint64_t(1) << (3 * H)); }

// The node of level kLevel of every cell (side 2^(MaxDepth - kLevel)) of a scene, for the
// single-voxel paths (point.cpp) of scenes without attributes: their descent starts there,
// skipping the top levels with their far pointer hops and unpredictable branches. W3, interleaved
// with the build before it: 621 -> 585 ns per insert, 396 -> 370 per delete (16 KB). Levels 5 and
// 6 (128 KB, 1 MB) measured no better and worse: their rebuilds cost more than they save. Only
// point.cpp keeps it exact, where it moves, makes or frees nodes of level <= kLevel, and so does
// RefreshCells after the single-voxel edits the engine does; every other change of layout (a
// brush, a compaction) drops it, and it is rebuilt once kRebuildAfter point edits have run
// without it (a rebuild walks levels 0..kLevel: at most 4,681 nodes). Level 6 measured slower again
// on 2026-12-22, with engine edits no longer dropping it (docs/PERFORMANCE.md).
struct CellTable
{
    static constexpr uint32_t kLevel = 4, kSide = 1u << kLevel;
    static constexpr uint32_t kRebuildAfter = 128;
    static constexpr uint32_t kMaxBlocks = 1u << 17; // block << 15 | slot in 32 bits
    Vec<uint32_t> Ref;                                // kSide^3 cells, x fastest: block << 15 | slot, or kNone
    bool Valid = false;                               // Ref describes the tree
    uint32_t Without = 0;                             // point edits since it was dropped
    explicit CellTable(Memory* M) : Ref(HookAllocator<uint32_t>(M)) {}
    static uint32_t Pack(NodeRef R) { return R.Blk << 15 | R.Slot; }
    static NodeRef Unpack(uint32_t V) { return NodeRef{V >> 15, V & 0x7FFFu}; }
};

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
        size_t Far, Base, Weight, Recs;
    };
    struct Pending
    {
        uint32_t Kind, Blk, Index, Size;
    };
    Vec<LogEntry> Log;
    Vec<Snap> Snaps;
    Vec<Pending> Frees;
    Vec<uint32_t> Changed; // blocks whose BlockEdit dirty ranges are set
    Vec<int32_t> RemovedBoxes; // leaf boxes (x, y, z, side) a remove brush emptied (exposed normals)
    CellTable Cells;           // point.cpp's shortcut past the top levels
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
    uint32_t SnapAllocBlock = kNone, SnapRootChanged = 0;
    uint64_t SnapUsed = 0, SnapWaste = 0;

    explicit EditState(Memory* M)
        : Log(HookAllocator<LogEntry>(M)), Snaps(HookAllocator<Snap>(M)), Frees(HookAllocator<Pending>(M)),
          Changed(HookAllocator<uint32_t>(M)), RemovedBoxes(HookAllocator<int32_t>(M)), Cells(M)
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
// A write the single-voxel paths make without undo (their changes are all prepared first): nodes
// [Lo, Hi) of block Blk join its dirty ranges; WriteNode stores one word and marks it.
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

// Per-block free lists: one per run length 1..8 of node slots and of attribute records, and one
// of far pointer slots, each linked through the first word of its free places. Returning places
// (the engine at commit, the single-voxel path at once) and taking a far pointer slot are the same
// for both; taking runs differs (the engine logs its writes for undo).
inline void PushFreeNodes(Block& B, EditState& E, uint32_t Slot, uint32_t K)
{
    B.Entries[Slot] = B.Edit.FreeNodes[K];
    B.Edit.FreeNodes[K] = Slot;
    B.Edit.FreeMask |= 1u << K;
    B.Edit.FreeRuns[K] += 1;
    B.Edit.WasteSlots += K;
    E.Waste += K;
}
// Pops the first run of block B's free list of length M (not empty): its first slot. The
// caller accounts the waste and returns what it does not use.
inline uint32_t PopFreeNodes(Block& B, uint32_t M)
{
    const uint32_t Head = B.Edit.FreeNodes[M];
    B.Edit.FreeNodes[M] = B.Entries[Head];
    if (B.Edit.FreeNodes[M] == kNone) B.Edit.FreeMask &= ~(1u << M);
    B.Edit.FreeRuns[M] -= 1;
    return Head;
}
inline void PushFreeFar(Block& B, uint32_t I)
{
    B.FarPtrs[I] = FarPtr{kNone, B.Edit.FreeFar};
    B.Edit.FreeFar = I;
    B.Edit.WasteFarPtrs += 1;
}
inline void PushFreeRecs(Block& B, uint32_t RecWords, uint32_t First, uint32_t K)
{
    reinterpret_cast<uint32_t*>(B.AttrRecords.data())[size_t(First) * RecWords] = B.Edit.FreeRecs[K];
    B.Edit.FreeRecs[K] = First;
    B.Edit.WasteRecords += K;
}
// A far pointer slot: the head of the free list, else a new entry at the end of the table (the
// caller makes sure the table may grow: 15-bit indices, and capacity where it must not throw).
inline uint32_t TakeFarSlot(Block& B)
{
    const uint32_t I = B.Edit.FreeFar;
    if (I != kNone)
    {
        B.Edit.FreeFar = B.FarPtrs[I].NodeOffset;
        B.Edit.WasteFarPtrs -= 1;
        return I;
    }
    B.FarPtrs.push_back(FarPtr{kNone, kNone});
    return uint32_t(B.FarPtrs.size() - 1);
}

EditState& CreateEditState(sbr_svo& S); // S.Edit, made and counted (may throw; edit_state.cpp)
// The scene's edit state, created on first use (may throw); inline, as every edit asks for it.
inline EditState& GetEditState(sbr_svo& S) { return S.Edit ? *S.Edit : CreateEditState(S); }
void EnsureWeights(sbr_svo& S, EditState& E); // fills Block::Weight for attribute scenes (may throw)
// The same, calling it only when there is something to do (every single-voxel edit asks).
inline void NeedWeights(sbr_svo& S, EditState& E)
{
    if (S.AttrStride && !E.Weights) EnsureWeights(S, E);
}
// Re-packs every block, all or nothing (may throw; Prog's Cancelled too, leaving the tree as it was).
void CompactScene(sbr_svo& S, ProgressReporter* Prog = nullptr);
// Compacts when the waste is over E.CompactWaste of the used slots (and at least 4096 slots);
// without memory for the copy, the tree stays as it is. The counts are below 2^63: converted as
// signed (one instruction each, where unsigned takes a branchy sequence).
void AutoCompact(sbr_svo& S) noexcept;
inline void MaybeAutoCompact(sbr_svo& S) noexcept
{
    const EditState& E = *S.Edit;
    if (E.Waste < 4096 || double(int64_t(E.Waste)) <= E.CompactWaste * double(int64_t(E.Used)) || E.CompactWaste < 0) return;
    AutoCompact(S);
}
uint64_t UsedSlots(const sbr_svo& S);
uint64_t WastedSlots(const sbr_svo& S);

// Point queries: whether voxel (X, Y, Z) is occupied (and its attributes); the normal of a voxel
// from its 26 neighbours (away from the occupied ones), false when they cancel.
bool Lookup(const sbr_svo& S, int32_t X, int32_t Y, int32_t Z, Val* V);
bool DeriveNormal(const sbr_svo& S, int32_t X, int32_t Y, int32_t Z, uint32_t& Packed);

// Single-voxel fast paths (point.cpp). False: the general engine must do the edit, and nothing
// changed. They change nothing until every allocation they need has succeeded (all or nothing
// without an undo log). Delete sets Removed when the voxel was occupied, and re-derives the
// normals of the neighbours it exposes (as the engine path does).
bool PointInsert(sbr_svo& S, EditState& E, int32_t X, int32_t Y, int32_t Z, Val V);
bool PointDelete(sbr_svo& S, EditState& E, int32_t X, int32_t Y, int32_t Z, bool& Removed);
// The cell table as a fresh walk of the tree gives it (Out: kSide^3 entries; may throw; the
// scene has at most CellTable::kMaxBlocks blocks). FillCells writes the cells below node R of
// level L (cell X, Y, Z of that level) into Out; false when one lies past kMaxBlocks.
void BuildCells(const sbr_svo& S, Vec<uint32_t>& Out);
bool FillCells(const sbr_svo& S, uint32_t* Out, NodeRef R, uint32_t L, uint32_t X, uint32_t Y, uint32_t Z);
inline void DropCells(EditState& E) { E.Cells.Valid = false; E.Cells.Without = 0; }
// After the general engine edited the single voxel (X, Y, Z) (a transaction that committed): the
// nodes of the table's level it can have made, moved or freed all lie below the voxel's node of
// level kLevel - 1 (its sibling array is the only one of that level the edit can reallocate), or
// below the deepest node above it that the edit kept. Those cells are found again; the table
// stays valid (it drops itself when a node lies past kMaxBlocks).
void RefreshCells(sbr_svo& S, EditState& E, int32_t X, int32_t Y, int32_t Z);

// Summaries: count-weighted mean colour, normalised mean normal (as build.cpp's Summarise).
struct Sum
{
    double W = 0, C[3] = {0, 0, 0}, N[3] = {0, 0, 0};
    void Add(const sbr_svo& S, double Weight, Val V);
};
Val Summarise(const sbr_svo& S, const Sum& A);

} // namespace sbr
