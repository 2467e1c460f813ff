// The GLSL side of src/trace/traverse.h: the names its shared part needs (types, parameter modes,
// bit functions) and the node fetches, reading the scene from shader storage buffers; the record
// lookup (rank directory) and the channel heap's reads (any channel's value in constant time); and
// the decoding of the built-in colour and normal.
//
// The library pastes, in this order: #version 450, its configuration #defines (below), svo_layout.h,
// this file, traverse.h, shading.h, then the kernel (raycast.comp or beam.comp). Configuration:
//   SBR_FP64                1: the traversal runs in double (GLSL 4.00 core), 0: in float
//   SBR_BLOCK_WORDS         words per block in the block heap: SVO_ENTRIES_PER_BLOCK nodes, then
//                           (with attributes) SVO_ENTRIES_PER_BLOCK / 8 rank directory words (the
//                           CPU's GroupBase: the first record of each group of 8 slots)
//   SBR_BLOCKS_PER_CHUNK    blocks per block-heap buffer (each buffer within the SSBO size limit)
//   SBR_BLOCK_CHUNKS        block-heap buffers, 1..8, bindings 0.. SBR_BLOCK_CHUNKS - 1
//   SBR_REC_WORDS           words per built-in record, stream 0 (0: no colour or normal, 1 or 2)
//   SBR_REC_CHUNK_LOG2      log2 of the words per channel-heap buffer
//   SBR_REC_CHUNKS          channel-heap buffers, 0..8 (0: no records), bindings SBR_BIND_REC ..
//   SBR_COLOUR_WORD, SBR_NORMAL_WORD   word of each built-in in a stream-0 record (-1: absent)
//   SBR_STREAMS             streams per block: stream 0 (the built-ins), then one per user channel
//   SBR_CHANNEL_COUNT       channels; SBR_CHANNEL_<name> each one's index; the constant tables
//                           SbrChStream, SbrChOffset, SbrChBytes, SbrChType (sbr_channel_type),
//                           SbrChComponents by channel; SBR_COLOUR_CHANNEL, SBR_NORMAL_CHANNEL,
//                           SBR_MATERIAL_CHANNEL (-1 when absent)
//   SBR_BIND_META           binding of the meta buffer: per block SBR_DIR_WORDS words {far table
//                           word, then per stream {first word, stride in bytes}}, then the far
//                           pointer tables ({block, slot} pairs)
//   SBR_NODE_RUNS           1 (a world's pool): each block's nodes are a run of words anywhere in the
//                           block heap, its directory entry two words longer: after the stream pairs
//                           {the run's first word, the slots it has room for} (a multiple of 8; the
//                           rank directory words follow the nodes at first word + room);
//                           SBR_NODE_CHUNK_LOG2 is log2 of the words per block-heap buffer.
//                           0: block B at word B x SBR_BLOCK_WORDS.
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

// The block-heap buffers, listed once: SBR_BLOCK_CHUNK_LIST(Item) is Item(N, Words, WordArray,
// Groups, GroupArray) for each buffer N below SBR_BLOCK_CHUNKS (SBR_BLOCK_CHUNK<N>(X) is X for
// those, nothing for the others); the declarations and the buffer switches expand it. Buffer N has
// a word view (uint WordArray[] in block Words) and, without SBR_NODE_RUNS, a group view at the
// same binding (uvec4 GroupArray[] in block Groups), so that each half of a group of 8 node words
// (an aligned 32-byte span: the block's first word and every group's first slot are multiples of
// 8) is one vector load. A world's pool places its node runs at any word, so there a half is 4
// word reads.
#define SBR_BLOCK_CHUNK0(X) X
#if SBR_BLOCK_CHUNKS > 1
#define SBR_BLOCK_CHUNK1(X) X
#else
#define SBR_BLOCK_CHUNK1(X)
#endif
#if SBR_BLOCK_CHUNKS > 2
#define SBR_BLOCK_CHUNK2(X) X
#else
#define SBR_BLOCK_CHUNK2(X)
#endif
#if SBR_BLOCK_CHUNKS > 3
#define SBR_BLOCK_CHUNK3(X) X
#else
#define SBR_BLOCK_CHUNK3(X)
#endif
#if SBR_BLOCK_CHUNKS > 4
#define SBR_BLOCK_CHUNK4(X) X
#else
#define SBR_BLOCK_CHUNK4(X)
#endif
#if SBR_BLOCK_CHUNKS > 5
#define SBR_BLOCK_CHUNK5(X) X
#else
#define SBR_BLOCK_CHUNK5(X)
#endif
#if SBR_BLOCK_CHUNKS > 6
#define SBR_BLOCK_CHUNK6(X) X
#else
#define SBR_BLOCK_CHUNK6(X)
#endif
#if SBR_BLOCK_CHUNKS > 7
#define SBR_BLOCK_CHUNK7(X) X
#else
#define SBR_BLOCK_CHUNK7(X)
#endif
#define SBR_BLOCK_CHUNK_LIST(Item) \
    SBR_BLOCK_CHUNK0(Item(0, SbrBlocks0, SbrB0, SbrGroups0, SbrG0)) \
    SBR_BLOCK_CHUNK1(Item(1, SbrBlocks1, SbrB1, SbrGroups1, SbrG1)) \
    SBR_BLOCK_CHUNK2(Item(2, SbrBlocks2, SbrB2, SbrGroups2, SbrG2)) \
    SBR_BLOCK_CHUNK3(Item(3, SbrBlocks3, SbrB3, SbrGroups3, SbrG3)) \
    SBR_BLOCK_CHUNK4(Item(4, SbrBlocks4, SbrB4, SbrGroups4, SbrG4)) \
    SBR_BLOCK_CHUNK5(Item(5, SbrBlocks5, SbrB5, SbrGroups5, SbrG5)) \
    SBR_BLOCK_CHUNK6(Item(6, SbrBlocks6, SbrB6, SbrGroups6, SbrG6)) \
    SBR_BLOCK_CHUNK7(Item(7, SbrBlocks7, SbrB7, SbrGroups7, SbrG7))

#if SBR_NODE_RUNS
#define SBR_DECLARE_BLOCK_CHUNK(N, Words, WordArray, Groups, GroupArray) SBR_DECLARE_CHUNK(N, Words, WordArray)
#else
#define SBR_DECLARE_BLOCK_CHUNK(N, Words, WordArray, Groups, GroupArray) \
    SBR_DECLARE_CHUNK(N, Words, WordArray) \
    layout(std430, binding = N) readonly restrict buffer Groups { uvec4 GroupArray[]; };
#endif
SBR_BLOCK_CHUNK_LIST(SBR_DECLARE_BLOCK_CHUNK)

// The cases of a switch over the block-heap buffers: buffer N's word (or group) at index L.
#define SBR_BLOCK_WORD_CASE(N, Words, WordArray, Groups, GroupArray) case uint(N): return WordArray[L];
#define SBR_BLOCK_GROUP_CASE(N, Words, WordArray, Groups, GroupArray) case uint(N): return GroupArray[L];

SBR_DECLARE_CHUNK(SBR_BIND_META, SbrMetaBuf, SbrMeta)

// Words of a block's entry in the meta directory: its far table's first word, then per stream
// {first word in the channel heap, stride in bytes (0: the stream's one uniform value)}
// (SBR_STREAM_DIR_WORDS), then with SBR_NODE_RUNS its node run {first word, room in slots}.
#define SBR_STREAM_DIR_WORDS (1u + 2u * uint(SBR_STREAMS))
#if SBR_NODE_RUNS
#define SBR_DIR_WORDS (SBR_STREAM_DIR_WORDS + 2u)
#else
#define SBR_DIR_WORDS SBR_STREAM_DIR_WORDS
#endif

// Word W (< SBR_BLOCK_WORDS: a node, then from SVO_ENTRIES_PER_BLOCK the rank directory words) of
// block Blk in the block heap.
uint sbr_block_word(uint Blk, uint W)
{
#if SBR_NODE_RUNS
    uint Run = SBR_DIR_WORDS * Blk + SBR_STREAM_DIR_WORDS;
    uint At = SbrMeta[Run] + (W < uint(SVO_ENTRIES_PER_BLOCK) ? W : SbrMeta[Run + 1u] + W - uint(SVO_ENTRIES_PER_BLOCK));
#if SBR_BLOCK_CHUNKS == 1
    return SbrB0[At];
#else
    uint C = At >> uint(SBR_NODE_CHUNK_LOG2);
    uint L = At & ((1u << uint(SBR_NODE_CHUNK_LOG2)) - 1u);
#endif
#elif SBR_BLOCK_CHUNKS == 1
    return SbrB0[Blk * uint(SBR_BLOCK_WORDS) + W];
#else
    uint C = Blk / uint(SBR_BLOCKS_PER_CHUNK);
    uint L = (Blk - C * uint(SBR_BLOCKS_PER_CHUNK)) * uint(SBR_BLOCK_WORDS) + W;
#endif
#if SBR_BLOCK_CHUNKS > 1
    switch (C)
    {
    SBR_BLOCK_CHUNK_LIST(SBR_BLOCK_WORD_CASE)
    }
    return 0u;
#endif
}

// The traversal's buffer handle B is the block index of the tree's block 0 in the block heap: 0 for
// a scene, a world tile's first block in the world's pool (its blocks lie in one run; its far
// pointers name blocks of the tile).
uint sbr_tr_fetch_node(sbr_tr_buf B, uint Blk, uint Slot) { return sbr_block_word(B + Blk, Slot); }
#if SBR_NODE_RUNS
uint sbr_tr_fetch_far_block(sbr_tr_buf B, uint Blk, uint Index) { return SbrMeta[SbrMeta[SBR_DIR_WORDS * (B + Blk)] + 2u * Index]; }
uint sbr_tr_fetch_far_offset(sbr_tr_buf B, uint Blk, uint Index)
{
    return SbrMeta[SbrMeta[SBR_DIR_WORDS * (B + Blk)] + 2u * Index + 1u];
}
#else
// A scene's far tables start at even words of meta (render_residency.cpp, PlaceFarTable), so each
// {block, slot} pair is one uvec2 of this view of the meta buffer (same binding): both fetches of a
// far pointer read the same element, one load (on llvmpipe one loop over the lanes, not two).
layout(std430, binding = SBR_BIND_META) readonly restrict buffer SbrMetaPairBuf { uvec2 SbrMetaPairs[]; };
uvec2 sbr_far_pointer(uint Blk, uint Index) { return SbrMetaPairs[(SbrMeta[SBR_DIR_WORDS * Blk] >> 1u) + Index]; }
uint sbr_tr_fetch_far_block(sbr_tr_buf B, uint Blk, uint Index) { return sbr_far_pointer(B + Blk, Index).x; }
uint sbr_tr_fetch_far_offset(sbr_tr_buf B, uint Blk, uint Index) { return sbr_far_pointer(B + Blk, Index).y; }
#endif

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

// Node words Q .. Q + 3 of block Blk (Q a multiple of 4: half a group).
uvec4 sbr_block_quad(uint Blk, uint Q)
{
#if SBR_NODE_RUNS
    return uvec4(sbr_block_word(Blk, Q), sbr_block_word(Blk, Q + 1u), sbr_block_word(Blk, Q + 2u), sbr_block_word(Blk, Q + 3u));
#elif SBR_BLOCK_CHUNKS == 1
    return SbrG0[(Blk * uint(SBR_BLOCK_WORDS) + Q) >> 2u];
#else
    uint C = Blk / uint(SBR_BLOCKS_PER_CHUNK);
    uint L = ((Blk - C * uint(SBR_BLOCKS_PER_CHUNK)) * uint(SBR_BLOCK_WORDS) + Q) >> 2u;
    switch (C)
    {
    SBR_BLOCK_CHUNK_LIST(SBR_BLOCK_GROUP_CASE)
    }
    return uvec4(0u);
#endif
}

// Index of the record of (node, octant) in its block's record index space, which every stream
// shares: constant time, as on the CPU (sbr_svo::RecordIndex): the group's directory word, plus
// the records of the group's nodes before the node (core/scene.h's GroupRank: the occupied masks
// of the words before Slot summed, with no data-dependent exit; words at and past Slot are never
// counted, they may be stale past the block's used slots), plus the octant's rank. The node's own
// word is one of the group's.
uint sbr_record_index(uint Blk, uint Slot, uint Oct)
{
    uint G = Slot & ~7u, K = Slot & 7u;
    uvec4 Lo = sbr_block_quad(Blk, G), Hi = uvec4(0u);
    if (K >= 4u) Hi = sbr_block_quad(Blk, G + 4u); // the upper half holds the node
    uvec4 T = uvec4(0u, 1u, 2u, 3u);
    uvec4 Before = mix(uvec4(0u), uvec4(bitCount(Lo & SBR_NODE_OCCUPIED_MASK)), lessThan(T, uvec4(K))) +
                   mix(uvec4(0u), uvec4(bitCount(Hi & SBR_NODE_OCCUPIED_MASK)), lessThan(T + 4u, uvec4(K)));
    uint N = Before.x + Before.y + Before.z + Before.w;
    uvec4 Half = K < 4u ? Lo : Hi;
    uint J = K & 3u;
    uint Node = J == 0u ? Half.x : J == 1u ? Half.y : J == 2u ? Half.z : Half.w;
    uint Base = sbr_block_word(Blk, uint(SVO_ENTRIES_PER_BLOCK) + (Slot >> 3u)) + N;
    uint Occ = (Node & SBR_NODE_OCCUPIED_MASK) >> SBR_NODE_OCCUPIED_SHIFT;
    return Base + uint(bitCount(Occ & ((1u << Oct) - 1u)));
}

// First word of the built-in record (stream 0: colour and normal, SBR_REC_WORDS words, word
// aligned) of (node, octant) in the channel heap.
uint sbr_attr_record(uint Blk, uint Slot, uint Oct)
{
    return SbrMeta[SBR_DIR_WORDS * Blk + 1u] + sbr_record_index(Blk, Slot, Oct) * uint(SBR_REC_WORDS);
}

// Bytes (1..16) of the channel heap from byte ByteOff of word BaseWord, as little-endian words
// (the bytes past Bytes zero): the 1 to 5 words that cover them, shifted. Words past those are
// never read.
uvec4 sbr_heap_read(uint BaseWord, uint ByteOff, uint Bytes)
{
    uint W = BaseWord + (ByteOff >> 2u), Sh = (ByteOff & 3u) * 8u;
    uint N = ((ByteOff & 3u) + Bytes + 3u) >> 2u;
    uint V[5] = uint[](0u, 0u, 0u, 0u, 0u);
    for (uint K = 0u; K < 5u; ++K)
        if (K < N) V[K] = sbr_rec_word(W + K);
    uvec4 R;
    for (uint K = 0u; K < 4u; ++K)
        R[K] = Sh == 0u ? V[K] : (V[K] >> Sh) | (V[K + 1u] << (32u - Sh));
    for (uint K = 0u; K < 4u; ++K)
    {
        uint Have = Bytes > 4u * K ? Bytes - 4u * K : 0u; // bytes of this word that belong to the value
        if (Have < 4u) R[K] &= Have == 0u ? 0u : (1u << (8u * Have)) - 1u;
    }
    return R;
}

// The Bytes bytes at Offset in record Rec of stream Stream of block Blk (the stream's one value
// where the block's stream is uniform: its stride is 0).
uvec4 sbr_stream_value(uint Blk, uint Stream, uint Rec, uint Offset, uint Bytes)
{
    uint D = SBR_DIR_WORDS * Blk + 1u + 2u * Stream;
    return sbr_heap_read(SbrMeta[D], Rec * SbrMeta[D + 1u] + Offset, Bytes);
}

#if SBR_CHANNEL_COUNT > 0
#ifdef SBR_WORLD
// Every channel's value at a root cell (a ray stopped above the root's children shows it): a
// world's are per tile, Rec naming the tile (world_raycast.comp defines it over its tile table).
uvec4 sbr_root_value(uint Rec, uint Channel);
#else
// Every channel's value at the root cell (a ray stopped above the root's children shows it).
uniform uvec4 uRootValues[SBR_CHANNEL_COUNT];
uvec4 sbr_root_value(uint Rec, uint Channel) { return uRootValues[Channel]; }
#endif

// Channel Channel's value (its bytes as little-endian words, zero past them) at record Rec of
// block Blk, or at the root cell where Blk is 0xFFFFFFFF (sbr_root_value of Rec).
uvec4 sbr_channel_value(uint Blk, uint Rec, uint Channel)
{
    if (Blk == 0xFFFFFFFFu) return sbr_root_value(Rec, Channel);
    return sbr_stream_value(Blk, SbrChStream[Channel], Rec, SbrChOffset[Channel], SbrChBytes[Channel]);
}
#endif
#endif

#if SBR_MATERIAL_CHANNEL >= 0 || SBR_SHADING == 4
// The material palette (256 entries, the CPU's floats; a scene's or a world's), which raycast.comp
// and world_raycast.comp shade a "material" channel with.
struct SbrPaletteGpu
{
    vec4 AlbedoRoughness;
    vec4 EmissionMetalness;
    uvec4 User;
};
layout(std140, binding = 0) uniform SbrPaletteBuf { SbrPaletteGpu SbrPalette[256]; };
#endif

#if SBR_SHADING == 4
// User shading (SBR_SetRenderShader, SBR_SetWorldRenderShader): the documented inputs of a hit and
// the helpers a user's sbr_user_shade reads channels and the palette with (raycast.comp and
// world_raycast.comp fill SbrHit); its source follows the kernel.
struct SbrHit
{
    vec3 Position;     // world point where the ray enters the cell
    float Distance;    // world distance from the eye
    vec3 Dir;          // unit ray direction
    ivec3 FaceNormal;  // the face entered (zero if the eye is inside the cell)
    vec3 Normal;       // stored normal, or the face normal without normals
    vec3 Light;        // unit direction towards the key light
    uint Depth;        // depth of the cell (MaxDepth for a voxel)
    uint Blk, Rec;     // the record (a root cell: Blk = 0xFFFFFFFF)
};
struct SbrPaletteEntry
{
    vec3 Albedo;
    float Roughness;
    float Metalness;
    vec3 Emission;
    uint User;
};
#if SBR_CHANNEL_COUNT > 0
// The value's bytes as little-endian words (zero past them).
uvec4 sbr_channel_raw(SbrHit H, uint Channel) { return sbr_channel_value(H.Blk, H.Rec, Channel); }
// Component Component of an integer channel (its bits for a float channel).
uint sbr_channel_uint(SbrHit H, uint Channel, uint Component)
{
    uvec4 V = sbr_channel_raw(H, Channel);
    uint TB = SbrChBytes[Channel] / SbrChComponents[Channel], Off = Component * TB;
    uint W = V[Off >> 2u] >> ((Off & 3u) * 8u);
    return TB == 4u ? W : W & ((1u << (8u * TB)) - 1u);
}
// Component Component as a float: f16 and f32 as stored, integers converted.
float sbr_channel_float(SbrHit H, uint Channel, uint Component)
{
    uint Bits = sbr_channel_uint(H, Channel, Component);
    if (SbrChType[Channel] == 4u) return unpackHalf2x16(Bits).x;
    if (SbrChType[Channel] == 5u) return uintBitsToFloat(Bits);
    return float(Bits);
}
#endif
SbrPaletteEntry sbr_palette(uint Index)
{
    SbrPaletteGpu G = SbrPalette[Index & 255u];
    SbrPaletteEntry E;
    E.Albedo = G.AlbedoRoughness.xyz;
    E.Roughness = G.AlbedoRoughness.w;
    E.Metalness = G.EmissionMetalness.w;
    E.Emission = G.EmissionMetalness.xyz;
    E.User = G.User.x;
    return E;
}
// The user's function: the linear RGB of a hit, encoded to sRGB as the built-in shading.
vec3 sbr_user_shade(SbrHit H);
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
