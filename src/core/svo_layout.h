/*
 * The SVO node layout: the one place it is defined. This file is read by the C++ library and,
 * pasted in front of the shaders at build time, by GLSL; it therefore holds only comments and
 * #defines (plus C++ static asserts, hidden from GLSL).
 *
 * A node is one 32-bit word, the node of the design report ("Sabre: A reusable GPU Voxel
 * Renderer", after Laine and Karras 2010); this file defines it completely:
 *
 *   bit  31  30                      16 15            8 7             0
 *       +---+--------------------------+---------------+---------------+
 *       | F |   child pointer (15)     | occupied mask |   leaf mask   |
 *       +---+--------------------------+---------------+---------------+
 *
 *   leaf mask      bit i set: child octant i is a leaf (a voxel, or a coarse leaf above MaxDepth).
 *   occupied mask  bit i set: child octant i holds geometry. Leaf bits are a subset of these.
 *   child pointer  F = 0: slot, in this node's block, of the first stored child.
 *                  F = 1: index into this node's block's far pointer table; the far pointer
 *                         {block index, node offset} locates the first stored child.
 *
 * Octant i covers the half-open box whose x half is (i & 1), y half (i >> 1 & 1), z half (i >> 2).
 * Only occupied non-leaf children are stored, as one contiguous sibling array in octant order;
 * child i of a node is at first child + bitCount(occupied & ~leaf & ((1 << i) - 1)).
 * A sibling array never straddles two blocks.
 *
 * Attributes (colour, normal, ...) are kept per block, one fixed-size record per occupied child
 * octant: the record of (node, octant i) is
 *   stream[first(slot) + bitCount(occupied & ((1 << i) - 1))]
 * in each record stream of the block (stream 0: colour and normal interleaved; one stream per
 * user channel), where first(slot) is the node's first record. On the CPU it comes from the
 * block's rank directory, one 32-bit base per group of 8 slots (the group's records follow one
 * another in slot order): first(slot) = GroupBase[slot / 8] + the occupied counts of the slots
 * 8 (slot / 8) .. slot - 1; edited blocks keep a 32-bit offset per slot instead (core/scene.h).
 * The GPU copy holds a 32-bit offset per slot, AttrBase, in the same block.
 */
#ifndef SBR_SVO_LAYOUT_H
#define SBR_SVO_LAYOUT_H

#define SBR_NODE_LEAF_MASK 0x000000FFu
#define SBR_NODE_OCCUPIED_MASK 0x0000FF00u
#define SBR_NODE_OCCUPIED_SHIFT 8u
#define SBR_NODE_CHILD_PTR_MASK 0x7FFF0000u
#define SBR_NODE_CHILD_PTR_SHIFT 16u
#define SBR_NODE_FAR_BIT 0x80000000u
#define SBR_NODE_MAX_CHILD_PTR 0x7FFFu

/* Nodes per block: a build-time parameter (CMake SABRE_ENTRIES_PER_BLOCK), at most 2^15 so that
 * a 15-bit child pointer addresses any slot of its block. */
#ifndef SVO_ENTRIES_PER_BLOCK
#define SVO_ENTRIES_PER_BLOCK 32768
#endif

/* A far pointer is two 32-bit words: block index, then node offset in that block. */
#define SBR_FAR_PTR_WORDS 2u

/* Attribute record: colour (RGBA8, R in the low byte) then normal (octahedral, x in the low
 * 16 bits, y in the high 16 bits, each a signed normalised 16-bit value). */
#define SBR_ATTR_COLOUR_BYTES 4u
#define SBR_ATTR_NORMAL_BYTES 4u

#ifdef __cplusplus
#include <cstdint>
static_assert(SVO_ENTRIES_PER_BLOCK >= 16 && SVO_ENTRIES_PER_BLOCK <= 32768,
              "SVO_ENTRIES_PER_BLOCK must be in [16, 32768] (15-bit child pointers)");
static_assert((SBR_NODE_LEAF_MASK | SBR_NODE_OCCUPIED_MASK | SBR_NODE_CHILD_PTR_MASK | SBR_NODE_FAR_BIT) ==
                  0xFFFFFFFFu,
              "node fields must cover 32 bits");
static_assert((SBR_NODE_LEAF_MASK & SBR_NODE_OCCUPIED_MASK) == 0 &&
                  (SBR_NODE_CHILD_PTR_MASK & SBR_NODE_FAR_BIT) == 0 &&
                  (SBR_NODE_OCCUPIED_MASK & SBR_NODE_CHILD_PTR_MASK) == 0,
              "node fields must not overlap");
static_assert((SBR_NODE_CHILD_PTR_MASK >> SBR_NODE_CHILD_PTR_SHIFT) == SBR_NODE_MAX_CHILD_PTR,
              "child pointer is 15 bits");
static_assert(SVO_ENTRIES_PER_BLOCK - 1 <= SBR_NODE_MAX_CHILD_PTR, "slots must fit the child pointer");
#endif

#endif /* SBR_SVO_LAYOUT_H */
