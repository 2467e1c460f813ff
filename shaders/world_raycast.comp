// The world's GPU ray caster: one invocation per pixel, the tile-grid walk of the CPU world renderer
// (src/world/world_ray.cpp, Amanatides and Woo over the tiles), then each resident tile's octree
// by src/trace/traverse.h over the world's tile pool (svo_gpu.glsl, with the tile's first block as
// the traversal's buffer handle), shaded by src/trace/shading.h's rules as raycast.comp does, the
// shadow rays traced through the tiles too.
//
// Everything is relative to the corner of the eye's tile: uEye is the eye's offset in it (voxels),
// the table holds the tiles around it, so a world 2^40 voxels out runs the same arithmetic as one
// at the origin.
//
// The tile table (binding SBR_BIND_TILES): for tile (EyeX + X - R, MinY + Y, EyeZ + Z - R), entry
// (Y * N + Z) * N + X of 8 words: the tile's first block in the pool, its root block and slot, an
// info word (bit 31 resident; bits 0-7 its level, 8-15 its depth, bit 16: drawn down to its leaves
// under a level-of-detail cut, as the CPU renderer's policy rule), the root cell's colour and normal
// words, two spare words. After the N x N x layers entries, each entry's root-cell channel values,
// SBR_CHANNEL_COUNT values of 4 words (sbr_root_value). A "material" channel (SBR_MATERIAL_CHANNEL)
// shades from the world's palette as raycast.comp does.
//
// Variants as raycast.comp: SBR_SHADING (0 full, 1 depth, 2 normals, 3 albedo, 4 user), SBR_SHADOWS,
// SBR_CELLS (the hit cell, world voxels relative to the eye tile's corner).

layout(local_size_x = SBR_WG_X, local_size_y = SBR_WG_Y) in;

layout(r32ui, binding = 0) writeonly restrict uniform uimage2D SbrColour;
layout(r32f, binding = 1) writeonly restrict uniform image2D SbrDepth;
#if SBR_CELLS
layout(rgba32i, binding = 2) writeonly restrict uniform iimage2D SbrCells;
#endif

layout(std430, binding = SBR_BIND_TILES) readonly restrict buffer SbrTileTable { uint SbrTab[]; };

// The camera's uniforms (uSize, uForward, uRight, uUp, uTanHalf, uLight), CameraRay and the entry
// and shading helpers come from pixel_common.glsl, shared with raycast.comp.
uniform sbr_vec3 uEye;     // the eye's offset in its tile, voxels
uniform sbr_real uLod;     // level of detail factor (0: off)
uniform sbr_real uVoxelSize;
uniform sbr_real uSide;    // voxels per tile side
uniform sbr_real uMaxT;    // the view distance, voxels
uniform ivec4 uGrid;       // R, N = 2R + 1, layers, the eye tile's layer
uniform uint uMiss;        // packed colour of a miss (sbr::ShadingSetup)

#if SBR_CHANNEL_COUNT > 0
// Channel Channel's value at the root cell of the tile at table entry Entry (svo_gpu.glsl's
// sbr_channel_value reads a root cell through it: a hit at a tile's root has Blk 0xFFFFFFFF and
// Rec its entry).
uvec4 sbr_root_value(uint Entry, uint Channel)
{
    uint B = 8u * uint(uGrid.y * uGrid.y * uGrid.z) + 4u * (Entry * uint(SBR_CHANNEL_COUNT) + Channel);
    return uvec4(SbrTab[B], SbrTab[B + 1u], SbrTab[B + 2u], SbrTab[B + 3u]);
}
#endif

// The table entry of the tile at offset D from the eye's tile (-1: absent or outside the table).
int TileAt(ivec3 D)
{
    int X = D.x + uGrid.x, Z = D.z + uGrid.x, Y = uGrid.w + D.y;
    if (X < 0 || Z < 0 || Y < 0 || X >= uGrid.y || Z >= uGrid.y || Y >= uGrid.z) return -1;
    int E = (Y * uGrid.y + Z) * uGrid.y + X;
    return (SbrTab[8 * E + 3] & 0x80000000u) != 0u ? E : -1;
}

struct WorldHit
{
    bool Hit;
    sbr_real T;    // voxels from the ray's origin
    ivec3 D;       // the tile, relative to the eye's
    int Entry;     // its table entry
    sbr_tr_ray Ray; // the ray in the tile's scene
    sbr_tr_hit H;
};

// The first hit along unit direction Dir from L (voxels from the eye tile's corner), up to MaxT
// voxels: the CPU world renderer's Trace.
WorldHit Trace(sbr_vec3 L, sbr_vec3 Dir, sbr_real MaxT, sbr_real Lod, bool PolicyCut)
{
    WorldHit Out;
    Out.Hit = false;
    Out.T = sbr_real(0);
    Out.D = ivec3(0);
    Out.Entry = -1;
    sbr_real S = uSide;
    ivec3 Cell, Step;
    sbr_vec3 Next, Delta;
    for (int K = 0; K < 3; ++K)
    {
        Cell[K] = int(floor(L[K] / S));
        if (Dir[K] > sbr_real(0))
        {
            Step[K] = 1;
            Delta[K] = S / Dir[K];
            Next[K] = (sbr_real(Cell[K] + 1) * S - L[K]) / Dir[K];
        }
        else if (Dir[K] < sbr_real(0))
        {
            Step[K] = -1;
            Delta[K] = -S / Dir[K];
            Next[K] = (sbr_real(Cell[K]) * S - L[K]) / Dir[K];
        }
        else
        {
            Step[K] = 0;
            Delta[K] = SBR_TR_BIG;
            Next[K] = SBR_TR_BIG;
        }
    }
    sbr_real T = sbr_real(0);
    int MaxSteps = int(sbr_real(3) * (MaxT / S + sbr_real(2))) + 8;
    for (int I = 0; I < MaxSteps && T <= MaxT; ++I)
    {
        int E = TileAt(Cell);
        if (E >= 0)
        {
            uint Info = SbrTab[8 * E + 3];
            int Level = int(Info & 0xFFu), Depth = int((Info >> 8u) & 0xFFu);
            sbr_real Scale = sbr_real(1 << Level);
            sbr_vec3 O = (L - sbr_vec3(Cell) * S) / Scale;
            sbr_real TileLod = PolicyCut && (Info & 0x10000u) != 0u ? sbr_real(0) : Lod;
            sbr_tr_scene Sc;
            Sc.MaxDepth = Depth;
            Sc.RootBlk = SbrTab[8 * E + 1];
            Sc.RootSlot = SbrTab[8 * E + 2];
            sbr_tr_ray R = sbr_tr_setup(Depth, O.x, O.y, O.z, Dir.x, Dir.y, Dir.z, MaxT / Scale, TileLod);
            sbr_tr_hit H;
            sbr_tr_cast(SbrTab[8 * E], Sc, R, H);
            if (H.Hit && H.T * Scale <= MaxT)
            {
                Out.Hit = true;
                Out.T = H.T * Scale;
                Out.D = Cell;
                Out.Entry = E;
                Out.Ray = R;
                Out.H = H;
                return Out;
            }
        }
        // Below or above every layer and moving away: nothing more to meet.
        int Layer = uGrid.w + Cell.y;
        if ((Layer < 0 && Step.y <= 0) || (Layer >= uGrid.z && Step.y >= 0)) break;
        int K = Next.x < Next.y ? (Next.x < Next.z ? 0 : 2) : (Next.y < Next.z ? 1 : 2);
        T = Next[K];
        Next[K] += Delta[K];
        Cell[K] += Step[K];
    }
    return Out;
}

#if SBR_REC_CHUNKS > 0
// The record of hit W: block and record index, or (0xFFFFFFFF, its table entry) where the ray
// stopped at the tile's root (the root cell's values, sbr_root_value).
uvec2 HitRecord(WorldHit W)
{
    int Depth = int((SbrTab[8 * W.Entry + 3] >> 8u) & 0xFFu);
    if (W.H.Scale >= Depth) return uvec2(0xFFFFFFFFu, uint(W.Entry));
    uint Blk = SbrTab[8 * W.Entry] + W.H.ParentBlk;
    return uvec2(Blk, sbr_record_index(Blk, W.H.ParentSlot, W.H.Oct));
}
#endif

#if SBR_MATERIAL_CHANNEL >= 0
// The palette index of hit W: its record's material value.
uint HitMaterial(WorldHit W)
{
    uvec2 R = HitRecord(W);
    return sbr_channel_value(R.x, R.y, uint(SBR_MATERIAL_CHANNEL)).x & 255u;
}
#endif

#if SBR_SHADING != 1
// The hit cell's colour and packed normal words (zero where the world has no such attribute).
uvec2 HitAttributes(WorldHit W)
{
    uint HitColour = 0u, HitNormal = 0u;
#if SBR_REC_WORDS > 0
    uint Depth = (SbrTab[8 * W.Entry + 3] >> 8u) & 0xFFu;
    if (W.H.Scale >= int(Depth))
    {
        HitColour = SbrTab[8 * W.Entry + 4];
        HitNormal = SbrTab[8 * W.Entry + 5];
    }
    else
    {
        uint A = sbr_attr_record(SbrTab[8 * W.Entry] + W.H.ParentBlk, W.H.ParentSlot, W.H.Oct);
#if SBR_COLOUR_WORD >= 0
        HitColour = sbr_rec_word(A + uint(SBR_COLOUR_WORD));
#endif
#if SBR_NORMAL_WORD >= 0
        HitNormal = sbr_rec_word(A + uint(SBR_NORMAL_WORD));
#endif
    }
#endif
    return uvec2(HitColour, HitNormal);
}

// The packed colour of hit W by shading.h's rules (as raycast.comp's ShadeHit; the shadow ray goes
// through the tiles from the entry point, in the eye tile's frame).
uint ShadeWorldHit(WorldHit W)
{
    uvec2 Attr = HitAttributes(W);
    sbr_tr_ray R = W.Ray;
    sbr_tr_hit Hit = W.H;
    int Depth = int((SbrTab[8 * W.Entry + 3] >> 8u) & 0xFFu);
    SbrEntry E = sbr_hit_entry(Depth, R, Hit);
#if SBR_NORMAL_WORD >= 0
    vec3 N = vec3(sbr_unpack_normal(Attr.y));
#else
    vec3 N = sbr_face_normal(E, R, Hit);
#endif
#if SBR_SHADING == 4
    // The user's shading (SBR_SetWorldRenderShader), with the inputs SBR_RenderWorldCPU gives its
    // callback: positions and distances in world units relative to the eye tile's corner.
    SbrHit H = sbr_user_hit(E, R, Hit, N, Depth);
    sbr_real LevelScale = sbr_real(1 << int(SbrTab[8 * W.Entry + 3] & 0xFFu));
    H.Position = vec3((sbr_vec3(W.D) * uSide +
                       LevelScale * sbr_vec3(R.OX + R.DX * Hit.T, R.OY + R.DY * Hit.T, R.OZ + R.DZ * Hit.T)) * uVoxelSize);
    H.Distance = float(W.T * uVoxelSize);
    H.Rec = uint(W.Entry);
#if SBR_REC_CHUNKS > 0
    uvec2 Rec = HitRecord(W);
    H.Blk = Rec.x;
    H.Rec = Rec.y;
#endif
    vec3 User = sbr_user_shade(H);
    return sbr_shade_pack_colour(User.x, User.y, User.z);
#elif SBR_SHADING == 2
    return sbr_shade_pack(sbr_shade_normal_channel(N.x), sbr_shade_normal_channel(N.y), sbr_shade_normal_channel(N.z));
#else
    vec3 Base = vec3(SBR_SHADE_BASE), Emission = vec3(0.0);
#if SBR_MATERIAL_CHANNEL >= 0
    SbrPaletteGpu Pal = SbrPalette[HitMaterial(W)];
    Base = Pal.AlbedoRoughness.xyz;
    Emission = Pal.EmissionMetalness.xyz;
#elif SBR_COLOUR_WORD >= 0
    Base = sbr_unpack_colour(Attr.x);
#endif
#if SBR_SHADING == 3
    return sbr_shade_pack_colour(Base.x, Base.y, Base.z);
#else
    float Lambert = sbr_shade_lambert(N.x, N.y, N.z, uLight.x, uLight.y, uLight.z);
#if SBR_SHADOWS
    if (sbr_shade_wants_shadow(Lambert, Hit.EntryMask))
    {
        sbr_real Scale = sbr_real(1 << int(SbrTab[8 * W.Entry + 3] & 0xFFu));
        sbr_vec3 P = sbr_vec3(W.D) * uSide + Scale * sbr_entry_point(E, R, Hit);
        if (Trace(P, sbr_vec3(uLight), uMaxT, sbr_real(0), false).Hit) Lambert = 0.0;
    }
#endif
    return sbr_shade_full_pack(Base, Emission, N.y, Lambert);
#endif
#endif
}
#endif

void main()
{
    // The 4x2 pixel runs of raycast.comp (llvmpipe runs 8 consecutive invocations at once).
#if SBR_WG_X == 8 && SBR_WG_Y == 8
    uint Lane = gl_LocalInvocationID.x, Run = gl_LocalInvocationID.y;
    ivec2 Sub = ivec2(int((Run & 1u) * 4u + (Lane & 3u)), int((Run >> 1u) * 2u + (Lane >> 2u)));
#else
    ivec2 Sub = ivec2(gl_LocalInvocationID.xy);
#endif
    ivec2 Px = ivec2(gl_WorkGroupID.xy) * ivec2(SBR_WG_X, SBR_WG_Y) + Sub;
    if (Px.x >= uSize.x || Px.y >= uSize.y) return;
    WorldHit W = Trace(uEye, CameraRay(Px), uMaxT, uLod, uLod > sbr_real(0));
    uint Colour = uMiss;
    float Depth = uintBitsToFloat(0x7F800000u); // +infinity
    if (W.Hit)
    {
        Depth = float(W.T * uVoxelSize);
#if SBR_SHADING != 1
        Colour = ShadeWorldHit(W);
#endif
    }
#if SBR_CELLS
    if (W.Hit)
    {
        int Level = int(SbrTab[8 * W.Entry + 3] & 0xFFu);
        ivec3 C = W.D * int(uSide) + ivec3(W.H.CX, W.H.CY, W.H.CZ) * (1 << Level);
        imageStore(SbrCells, Px, ivec4(C, W.H.Scale + Level));
    }
    else imageStore(SbrCells, Px, ivec4(-1));
#endif
    imageStore(SbrColour, Px, uvec4(Colour)); // depth shading: depth_grey.comp rewrites the colours
    imageStore(SbrDepth, Px, vec4(Depth));
}
