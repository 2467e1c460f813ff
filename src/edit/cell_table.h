// The cell table: the node of level kLevel of every cell (side 2^(MaxDepth - kLevel)) of a
// scene, so that the fast path's descents in scenes without attributes start there, skipping the
// top levels with their far pointer hops and unpredictable branches (scenes with attributes
// descend from the root: they recompute the summaries along the whole path).
//
// The table is exact while Valid. The fast path keeps it so where it moves, makes or frees nodes
// of level <= kLevel, and RefreshCells does after a single-voxel edit of the engine; every other
// change of layout (a brush, a compaction) drops it. It is rebuilt once kRebuildAfter fast-path
// edits have run without it (a rebuild walks levels 0..kLevel: at most 4,681 nodes), so a burst
// of brushes does not pay a rebuild after each. Level 4 (16 KB) is the best trade: a deeper
// table costs more in rebuilds than it saves in descents (docs/PERFORMANCE.md).
#pragma once

#include "core/scene.h"

namespace sbr {

struct EditState;

struct CellTable
{
    static constexpr uint32_t kLevel = 4, kSide = 1u << kLevel;
    static constexpr uint32_t kRebuildAfter = 128;
    static constexpr uint32_t kMaxBlocks = 1u << 17; // block << 15 | slot in 32 bits
    Vec<uint32_t> Ref;                                // kSide^3 cells, x fastest: block << 15 | slot, or kNone
    bool Valid = false;                               // Ref describes the tree
    uint32_t EditsSinceDrop = 0;                      // fast-path edits since it was dropped
    explicit CellTable(Memory* M) : Ref(HookAllocator<uint32_t>(M)) {}
    static uint32_t Pack(NodeRef R) { return R.Blk << 15 | R.Slot; }
    static NodeRef Unpack(uint32_t V) { return NodeRef{V >> 15, V & 0x7FFFu}; }
    // The cell holding voxel (X, Y, Z) of a scene of depth MaxDepth.
    static uint32_t CellOf(uint32_t MaxDepth, int32_t X, int32_t Y, int32_t Z)
    {
        const uint32_t Sh = MaxDepth - kLevel;
        return (uint32_t(X) >> Sh) + kSide * ((uint32_t(Y) >> Sh) + kSide * (uint32_t(Z) >> Sh));
    }
};

// The table as a fresh walk of the tree gives it (Out: kSide^3 entries; may throw; the scene has
// at most CellTable::kMaxBlocks blocks). FillCells writes the cells below node R of level L (cell
// X, Y, Z of that level) into Out; false when one lies past kMaxBlocks.
void BuildCells(const sbr_svo& S, Vec<uint32_t>& Out);
bool FillCells(const sbr_svo& S, uint32_t* Out, NodeRef R, uint32_t L, uint32_t X, uint32_t Y, uint32_t Z);
// After the general engine edited the single voxel (X, Y, Z) (a transaction that committed): the
// nodes of the table's level it can have made, moved or freed all lie below the voxel's node of
// level kLevel - 1 (its sibling array is the only one of that level the edit can reallocate), or
// below the deepest node above it that the edit kept. Those cells are found again; the table
// stays valid (it drops itself when a node lies past kMaxBlocks).
void RefreshCells(sbr_svo& S, EditState& E, int32_t X, int32_t Y, int32_t Z);

} // namespace sbr
