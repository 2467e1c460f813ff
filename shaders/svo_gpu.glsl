// The GLSL side of src/trace/traverse.h: the names its shared part needs (types, parameter modes,
// bit functions) and the node fetches, reading the scene from shader storage buffers; and the
// decoding of a hit's attribute record (colour, normal).
//
// The library pastes, in this order: #version 450, its configuration #defines (below), svo_layout.h,
// this file, traverse.h, shading.h, then the kernel (raycast.comp or beam.comp). Configuration:
//   SBR_FP64                1: the traversal runs in double (GLSL 4.00 core), 0: in float
//   SBR_BLOCK_WORDS         words per block in the block heap: SVO_ENTRIES_PER_BLOCK nodes, then
//                           (with attributes) SVO_ENTRIES_PER_BLOCK first-record offsets (AttrBase)
//   SBR_BLOCKS_PER_CHUNK    blocks per block-heap buffer (each buffer within the SSBO size limit)
//   SBR_BLOCK_CHUNKS        block-heap buffers, 1..8, bindings 0.. SBR_BLOCK_CHUNKS - 1
//   SBR_REC_WORDS           words per attribute record (0: no attributes, 1 or 2)
//   SBR_REC_CHUNK_LOG2      log2 of the words per record-heap buffer
//   SBR_REC_CHUNKS          record-heap buffers, 0..8, bindings SBR_BIND_REC ..
//   SBR_COLOUR_WORD, SBR_NORMAL_WORD   word of each channel in a record (-1: channel absent)
//   SBR_BIND_META           binding of the meta buffer: per block {far table word, first record},
//                           then the far pointer tables ({block, slot} pairs)
//
// A buffer is chosen with a switch over a fixed set of bindings, never by indexing an array of
// buffers with a divergent index (undefined in GLSL, although Mesa happens to accept it).

#if SBR_FP64
#define sbr_real double
#define sbr_vec3 dvec3
#define SBR_TR_BIG 1e300lf
#else
#define sbr_real float
#define sbr_vec3 vec3
#define SBR_TR_BIG 1e30
#endif
#define sbr_uint uint
#define sbr_int int
#define SBR_TR_FN
#define SBR_INOUT(T) inout T
#define SBR_OUT(T) out T
#define sbr_bitcount(X) bitCount(X)
#define sbr_findmsb(X) findMSB(X)
#define sbr_floor(X) floor(X)
#define sbr_min(A, B) min(A, B)
#define sbr_max(A, B) max(A, B)
#define sbr_tr_buf uint

#define SBR_DECLARE_CHUNK(Binding, Block, Array) \
    layout(std430, binding = Binding) readonly restrict buffer Block { uint Array[]; };

SBR_DECLARE_CHUNK(0, SbrBlocks0, SbrB0)
#if SBR_BLOCK_CHUNKS > 1
SBR_DECLARE_CHUNK(1, SbrBlocks1, SbrB1)
#endif
#if SBR_BLOCK_CHUNKS > 2
SBR_DECLARE_CHUNK(2, SbrBlocks2, SbrB2)
#endif
#if SBR_BLOCK_CHUNKS > 3
SBR_DECLARE_CHUNK(3, SbrBlocks3, SbrB3)
#endif
#if SBR_BLOCK_CHUNKS > 4
SBR_DECLARE_CHUNK(4, SbrBlocks4, SbrB4)
#endif
#if SBR_BLOCK_CHUNKS > 5
SBR_DECLARE_CHUNK(5, SbrBlocks5, SbrB5)
#endif
#if SBR_BLOCK_CHUNKS > 6
SBR_DECLARE_CHUNK(6, SbrBlocks6, SbrB6)
#endif
#if SBR_BLOCK_CHUNKS > 7
SBR_DECLARE_CHUNK(7, SbrBlocks7, SbrB7)
#endif
SBR_DECLARE_CHUNK(SBR_BIND_META, SbrMetaBuf, SbrMeta)

// Word W (< SBR_BLOCK_WORDS) of block Blk in the block heap.
uint sbr_block_word(uint Blk, uint W)
{
#if SBR_BLOCK_CHUNKS == 1
    return SbrB0[Blk * uint(SBR_BLOCK_WORDS) + W];
#else
    uint C = Blk / uint(SBR_BLOCKS_PER_CHUNK);
    uint L = (Blk - C * uint(SBR_BLOCKS_PER_CHUNK)) * uint(SBR_BLOCK_WORDS) + W;
    switch (C)
    {
    case 0u: return SbrB0[L];
    case 1u: return SbrB1[L];
#if SBR_BLOCK_CHUNKS > 2
    case 2u: return SbrB2[L];
#endif
#if SBR_BLOCK_CHUNKS > 3
    case 3u: return SbrB3[L];
#endif
#if SBR_BLOCK_CHUNKS > 4
    case 4u: return SbrB4[L];
#endif
#if SBR_BLOCK_CHUNKS > 5
    case 5u: return SbrB5[L];
#endif
#if SBR_BLOCK_CHUNKS > 6
    case 6u: return SbrB6[L];
#endif
#if SBR_BLOCK_CHUNKS > 7
    case 7u: return SbrB7[L];
#endif
    }
    return 0u;
#endif
}

// The traversal's buffer handle B is the block index of the tree's block 0 in the block heap: 0 for
// a scene, a world tile's first block in the world's pool (its blocks lie in one run; its far
// pointers name blocks of the tile).
uint sbr_tr_fetch_node(sbr_tr_buf B, uint Blk, uint Slot) { return sbr_block_word(B + Blk, Slot); }
uint sbr_tr_fetch_far_block(sbr_tr_buf B, uint Blk, uint Index) { return SbrMeta[SbrMeta[2u * (B + Blk)] + 2u * Index]; }
uint sbr_tr_fetch_far_offset(sbr_tr_buf B, uint Blk, uint Index) { return SbrMeta[SbrMeta[2u * (B + Blk)] + 2u * Index + 1u]; }

#if SBR_REC_CHUNKS > 0
SBR_DECLARE_CHUNK(SBR_BIND_REC + 0, SbrRecs0, SbrR0)
#if SBR_REC_CHUNKS > 1
SBR_DECLARE_CHUNK(SBR_BIND_REC + 1, SbrRecs1, SbrR1)
#endif
#if SBR_REC_CHUNKS > 2
SBR_DECLARE_CHUNK(SBR_BIND_REC + 2, SbrRecs2, SbrR2)
#endif
#if SBR_REC_CHUNKS > 3
SBR_DECLARE_CHUNK(SBR_BIND_REC + 3, SbrRecs3, SbrR3)
#endif
#if SBR_REC_CHUNKS > 4
SBR_DECLARE_CHUNK(SBR_BIND_REC + 4, SbrRecs4, SbrR4)
#endif
#if SBR_REC_CHUNKS > 5
SBR_DECLARE_CHUNK(SBR_BIND_REC + 5, SbrRecs5, SbrR5)
#endif
#if SBR_REC_CHUNKS > 6
SBR_DECLARE_CHUNK(SBR_BIND_REC + 6, SbrRecs6, SbrR6)
#endif
#if SBR_REC_CHUNKS > 7
SBR_DECLARE_CHUNK(SBR_BIND_REC + 7, SbrRecs7, SbrR7)
#endif

// Word W of the record heap.
uint sbr_rec_word(uint W)
{
    uint C = W >> uint(SBR_REC_CHUNK_LOG2);
    uint L = W & ((1u << uint(SBR_REC_CHUNK_LOG2)) - 1u);
    switch (C)
    {
    case 0u: return SbrR0[L];
#if SBR_REC_CHUNKS > 1
    case 1u: return SbrR1[L];
#endif
#if SBR_REC_CHUNKS > 2
    case 2u: return SbrR2[L];
#endif
#if SBR_REC_CHUNKS > 3
    case 3u: return SbrR3[L];
#endif
#if SBR_REC_CHUNKS > 4
    case 4u: return SbrR4[L];
#endif
#if SBR_REC_CHUNKS > 5
    case 5u: return SbrR5[L];
#endif
#if SBR_REC_CHUNKS > 6
    case 6u: return SbrR6[L];
#endif
#if SBR_REC_CHUNKS > 7
    case 7u: return SbrR7[L];
#endif
    }
    return 0u;
}

// First word of the attribute record of (node, octant): constant time, as on the CPU
// (svo_layout.h): the block's first record, plus the node's AttrBase, plus the octant's rank.
uint sbr_attr_record(uint Blk, uint Slot, uint Oct)
{
    uint Node = sbr_block_word(Blk, Slot);
    uint Base = sbr_block_word(Blk, uint(SVO_ENTRIES_PER_BLOCK) + Slot);
    uint Occ = (Node & SBR_NODE_OCCUPIED_MASK) >> SBR_NODE_OCCUPIED_SHIFT;
    uint Rec = SbrMeta[2u * Blk + 1u] + Base + uint(bitCount(Occ & ((1u << Oct) - 1u)));
    return Rec * uint(SBR_REC_WORDS);
}
#endif

// A record's colour word as RGB in [0, 1]: SBR_UnpackColour's steps.
vec3 sbr_unpack_colour(uint C)
{
    return vec3(float(C & 0xFFu), float((C >> 8u) & 0xFFu), float((C >> 16u) & 0xFFu)) / 255.0;
}

// A record's packed normal as a unit vector: SBR_UnpackNormal's steps, in the traversal's
// precision.
sbr_vec3 sbr_unpack_normal(uint P)
{
    sbr_real X = max(sbr_real(-1), sbr_real(int(P << 16u) >> 16) / sbr_real(32767));
    sbr_real Y = max(sbr_real(-1), sbr_real(int(P) >> 16) / sbr_real(32767));
    sbr_real Z = sbr_real(1) - abs(X) - abs(Y);
    if (Z < sbr_real(0))
    {
        sbr_real Ox = (sbr_real(1) - abs(Y)) * (X >= sbr_real(0) ? sbr_real(1) : sbr_real(-1));
        sbr_real Oy = (sbr_real(1) - abs(X)) * (Y >= sbr_real(0) ? sbr_real(1) : sbr_real(-1));
        X = Ox;
        Y = Oy;
    }
    sbr_real L = sqrt(X * X + Y * Y + Z * Z);
    return sbr_vec3(X / L, Y / L, Z / L);
}
