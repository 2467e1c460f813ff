// Sabre's GPU ray caster: one invocation per pixel, the traversal of src/trace/traverse.h (Laine &
// Karras 2010) over the scene in storage buffers (svo_gpu.glsl), shaded by the rules of
// src/trace/shading.h that the CPU renderer (src/trace/render_cpu.cpp) shares: the base colour (a
// "material" channel's palette entry, else the colour channel) x (hemisphere ambient + key light)
// plus the entry's emission, with an optional shadow ray, or the unlit base, encoded to sRGB; depth; or
// normals as RGB; the options' miss colour on a miss.
//
// Outputs: SbrColour (r32ui, RGBA8 packed with R in the low byte, row 0 = top of the image) and
// SbrDepth (r32f, world distance, +infinity on a miss), and on request SbrCells (the hit cell). In
// depth shading the grey levels need the image's depth range: depth_grey.comp finds it and writes
// the colours. (No barrier or shared memory here: on llvmpipe a barrier splits the kernel into
// coroutines.)
//
// Variants, compiled on demand (the library's #defines): SBR_SHADING (0 full, 1 depth, 2 normals, 3 albedo),
// SBR_SHADOWS (0/1), SBR_CELLS (0/1: write SbrCells), SBR_BEAM (0/1: start each ray at its tile's
// bound from beam.comp). They are compile-time rather than uniform branches because llvmpipe runs
// both sides of every branch under a lane mask (only loops end early): code a mode does not use
// costs every pixel its full time there.

layout(local_size_x = SBR_WG_X, local_size_y = SBR_WG_Y) in;

layout(r32ui, binding = 0) writeonly restrict uniform uimage2D SbrColour;
layout(r32f, binding = 1) writeonly restrict uniform image2D SbrDepth;
#if SBR_CELLS
layout(rgba32i, binding = 2) writeonly restrict uniform iimage2D SbrCells;
#endif

// The camera's uniforms (uSize, uForward, uRight, uUp, uTanHalf, uLight), CameraRay and the entry
// and shading helpers come from pixel_common.glsl, shared with world_raycast.comp.
uniform sbr_vec3 uEye;     // eye, voxel units
uniform sbr_real uLod;     // level of detail factor (0: off)
uniform sbr_real uVoxelSize;
uniform sbr_vec3 uOrigin;  // world position of voxel (0, 0, 0)
uniform int uMaxDepth;
uniform uvec2 uRoot;       // root block, slot
uniform uvec2 uRootAttr;   // colour and packed normal of the whole scene
uniform uint uMiss;        // packed colour of a miss (sbr::ShadingSetup)
#if SBR_BEAM
uniform int uTilesX;       // tiles across (8x8 pixels)

// The tiles some ray of which may hit, each with a t below every first hit of its rays
// (beam.comp): one work group per entry, an indirect dispatch. The other pixels keep the miss
// result the library clears the images to.
#if SBR_WG_X != 8 || SBR_WG_Y != 8
#error "the beam tiles are 8x8 pixels: one work group each"
#endif
struct SbrTileEntry { uint Tile; sbr_real Start; };
layout(std430, binding = SBR_BIND_TILES) readonly restrict buffer SbrTilesBuf
{
    uint SbrTileCount, SbrTileGroupsY, SbrTileGroupsZ, SbrTilePad;
    SbrTileEntry SbrTileList[];
};
#endif

#if SBR_SHADING != 1
// The hit cell's colour and packed normal words (zero where the scene has no such attribute).
uvec2 HitAttributes(sbr_tr_hit Hit)
{
    uint HitColour = 0u, HitNormal = 0u;
#if SBR_REC_WORDS > 0
    if (Hit.Scale >= uMaxDepth)
    {
        HitColour = uRootAttr.x;
        HitNormal = uRootAttr.y;
    }
    else
    {
        uint A = sbr_attr_record(Hit.ParentBlk, Hit.ParentSlot, Hit.Oct);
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

#if SBR_MATERIAL_CHANNEL >= 0
// The palette index of the hit cell: its record's material value (the root cell's value where the
// ray stopped at the root).
uint HitMaterial(sbr_tr_hit Hit)
{
    if (Hit.Scale >= uMaxDepth) return uRootValues[SBR_MATERIAL_CHANNEL].x & 255u;
    uint Rec = sbr_record_index(Hit.ParentBlk, Hit.ParentSlot, Hit.Oct);
    return sbr_channel_value(Hit.ParentBlk, Rec, uint(SBR_MATERIAL_CHANNEL)).x & 255u;
}
#endif


// The packed colour of hit Hit of ray R by shading.h's rules: normal shading, albedo, or full
// shading with its optional shadow ray.
uint ShadeHit(sbr_tr_scene Sc, sbr_tr_ray R, sbr_tr_hit Hit)
{
    uvec2 Attr = HitAttributes(Hit);
    SbrEntry E = sbr_hit_entry(uMaxDepth, R, Hit);
#if SBR_NORMAL_WORD >= 0
    vec3 N = vec3(sbr_unpack_normal(Attr.y));
#else
    vec3 N = sbr_face_normal(E, R, Hit);
#endif
#if SBR_SHADING == 4
    SbrHit H = sbr_user_hit(E, R, Hit, N, uMaxDepth);
    H.Position = vec3(uOrigin + sbr_vec3(R.OX + R.DX * Hit.T, R.OY + R.DY * Hit.T, R.OZ + R.DZ * Hit.T) * uVoxelSize);
    H.Distance = float(Hit.T * uVoxelSize);
#if SBR_REC_CHUNKS > 0
    if (Hit.Scale < uMaxDepth)
    {
        H.Blk = Hit.ParentBlk;
        H.Rec = sbr_record_index(Hit.ParentBlk, Hit.ParentSlot, Hit.Oct);
    }
#endif
    vec3 User = sbr_user_shade(H);
    return sbr_shade_pack_colour(User.x, User.y, User.z);
#elif SBR_SHADING == 2
    return sbr_shade_pack(sbr_shade_normal_channel(N.x), sbr_shade_normal_channel(N.y), sbr_shade_normal_channel(N.z));
#else
    vec3 Base = vec3(SBR_SHADE_BASE), Emission = vec3(0.0);
#if SBR_MATERIAL_CHANNEL >= 0
    SbrPaletteGpu Pal = SbrPalette[HitMaterial(Hit)];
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
        sbr_vec3 P = sbr_entry_point(E, R, Hit);
        sbr_tr_ray S = sbr_tr_setup(uMaxDepth, P.x, P.y, P.z, sbr_real(uLight.x), sbr_real(uLight.y), sbr_real(uLight.z),
                                    SBR_TR_BIG, sbr_real(0));
        sbr_tr_hit SH;
        sbr_tr_cast(0u, Sc, S, SH);
        if (SH.Hit) Lambert = 0.0;
    }
#endif
    return sbr_shade_full_pack(Base, Emission, N.y, Lambert);
#endif
#endif
}
#endif

void main()
{
    // llvmpipe runs 8 invocations of a work group at once, consecutive in x (a row of the 8x8
    // group): give each such run a 4x2 block of pixels instead, whose rays are closer together and
    // so take more similar paths (the run lasts as long as its longest ray).
#if SBR_WG_X == 8 && SBR_WG_Y == 8
    uint Lane = gl_LocalInvocationID.x, Run = gl_LocalInvocationID.y;
    ivec2 Sub = ivec2(int((Run & 1u) * 4u + (Lane & 3u)), int((Run >> 1u) * 2u + (Lane >> 2u)));
#else
    ivec2 Sub = ivec2(gl_LocalInvocationID.xy);
#endif
#if SBR_BEAM
    uint Tile = SbrTileList[gl_WorkGroupID.x].Tile;
    ivec2 Px = ivec2(int(Tile % uint(uTilesX)), int(Tile / uint(uTilesX))) * 8 + Sub;
#else
    ivec2 Px = ivec2(gl_WorkGroupID.xy) * ivec2(SBR_WG_X, SBR_WG_Y) + Sub;
#endif
    bool Inside = Px.x < uSize.x && Px.y < uSize.y;
    uint Colour = 0xFF000000u;
    float Depth = uintBitsToFloat(0x7F800000u); // +infinity
    if (Inside)
    {
        sbr_vec3 D = CameraRay(Px);
        sbr_tr_scene Sc;
        Sc.MaxDepth = uMaxDepth;
        Sc.RootBlk = uRoot.x;
        Sc.RootSlot = uRoot.y;
        sbr_tr_ray R = sbr_tr_setup(uMaxDepth, uEye.x, uEye.y, uEye.z, D.x, D.y, D.z, SBR_TR_BIG, uLod);
        sbr_tr_hit Hit;
        Hit.Hit = false;
        Hit.T = sbr_real(0);
        Hit.Scale = 0;
        Hit.CX = 0; Hit.CY = 0; Hit.CZ = 0;
        Hit.ParentBlk = 0u; Hit.ParentSlot = 0u; Hit.Oct = 0u; Hit.EntryMask = 0u;
#if SBR_BEAM
        R.TStart = SbrTileList[gl_WorkGroupID.x].Start;
#endif
        sbr_tr_cast(0u, Sc, R, Hit);

        Colour = uMiss;
        if (Hit.Hit)
        {
            Depth = float(Hit.T * uVoxelSize);
#if SBR_SHADING != 1
            Colour = ShadeHit(Sc, R, Hit);
#endif
        }
#if SBR_CELLS
        imageStore(SbrCells, Px, Hit.Hit ? ivec4(Hit.CX, Hit.CY, Hit.CZ, Hit.Scale) : ivec4(-1));
#endif
#if SBR_SHADING != 1
        imageStore(SbrColour, Px, uvec4(Colour)); // depth shading: depth_grey.comp writes the colours
#endif
        imageStore(SbrDepth, Px, vec4(Depth));
    }
}
