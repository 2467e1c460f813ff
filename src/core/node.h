// Helpers over the 32-bit node word (layout in core/svo_layout.h), far pointers and block size.
#pragma once

#include "core/svo_layout.h"

#include <cstdint>

namespace sbr {

inline uint32_t LeafMask(uint32_t N) { return N & SBR_NODE_LEAF_MASK; }
inline uint32_t OccupiedMask(uint32_t N) { return (N & SBR_NODE_OCCUPIED_MASK) >> SBR_NODE_OCCUPIED_SHIFT; }
inline uint32_t ChildPtr(uint32_t N) { return (N & SBR_NODE_CHILD_PTR_MASK) >> SBR_NODE_CHILD_PTR_SHIFT; }
inline bool IsFar(uint32_t N) { return (N & SBR_NODE_FAR_BIT) != 0; }
inline uint32_t NonLeafMask(uint32_t N) { return OccupiedMask(N) & ~LeafMask(N) & 0xFFu; }
inline uint32_t MakeNode(uint32_t Leaf, uint32_t Occupied, uint32_t Ptr, bool Far)
{
    return (Leaf & 0xFFu) | ((Occupied & 0xFFu) << SBR_NODE_OCCUPIED_SHIFT) |
           ((Ptr & SBR_NODE_MAX_CHILD_PTR) << SBR_NODE_CHILD_PTR_SHIFT) | (Far ? SBR_NODE_FAR_BIT : 0u);
}
// Population count of an 8-bit mask (all node masks are 8 bits; a table needs no POPCNT).
struct PopTable
{
    uint8_t V[256];
    constexpr PopTable() : V()
    {
        for (int I = 0; I < 256; ++I) V[I] = uint8_t((I & 1) + (I >> 1 & 1) + (I >> 2 & 1) + (I >> 3 & 1) + (I >> 4 & 1) +
                                                     (I >> 5 & 1) + (I >> 6 & 1) + (I >> 7 & 1));
    }
};
inline constexpr PopTable kPop{};
inline uint32_t PopCount(uint32_t X) { return kPop.V[X & 0xFFu]; }

struct FarPtr
{
    uint32_t BlkIndex;
    uint32_t NodeOffset;
};
static_assert(sizeof(FarPtr) == 4 * SBR_FAR_PTR_WORDS, "far pointer is two words");

constexpr uint32_t kEntriesPerBlock = SVO_ENTRIES_PER_BLOCK;

// The "no such entry" index (free lists, unset links).
constexpr uint32_t kNone = 0xFFFFFFFFu;

// Where a node lives.
struct NodeRef
{
    uint32_t Blk;
    uint32_t Slot;
};

} // namespace sbr
