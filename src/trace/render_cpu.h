// Internal entry to the CPU renderer (for tests): SBR_RenderImageCPU with the beam start switched
// on or off, and optionally every pixel's primary hit (W x H, row 0 at the top).
#ifndef SBR_SVO_RENDER_CPU_H
#define SBR_SVO_RENDER_CPU_H

#include "trace/traverse.h"

#include "trace/shading.h"

namespace sbr {

static_assert(SBR_SHADE_BASE == kPaletteAlbedo, "the palette's default albedo is the grey of scenes without colours");

// What a render shades from beyond the built-in colour and normal, found once per render: the
// "material" channel and the palette (built-in shading), and the user callback.
struct ShadeSource
{
    bool Material = false;        // the scene has a "material" channel
    uint32_t MaterialStream = 0;  // its stream (>= 1) and channel index
    uint32_t MaterialChannel = 0;
    const sbr_palette_entry* Palette = nullptr;
    sbr_shade_fn ShadeFn = nullptr;
    void* ShadeUserData = nullptr;
    // A world render's frame for the callback's Position and Distance (world units, Position
    // relative to the eye tile's corner), set per hit; false: the scene's own.
    bool HasFrame = false;
    sbr_dvec3 FramePosition{0, 0, 0};
    double FrameDistance = 0;
};
// The source of scenes with channel table Table (Builtins of them colour and normal), shaded
// from Palette (a world's tiles share one table and the world's palette).
inline ShadeSource ShadeSourceOf(const ChannelTable& Table, uint32_t Builtins, const sbr_palette_entry* Palette,
                                 const sbr_render_options* Opt)
{
    ShadeSource Src;
    Src.Palette = Palette;
    if (Opt)
    {
        Src.ShadeFn = Opt->ShadeFn;
        Src.ShadeUserData = Opt->ShadeUserData;
    }
    const int C = FindChannel(Table, "material");
    if (C >= int(Builtins))
    {
        Src.Material = true;
        Src.MaterialChannel = uint32_t(C);
        Src.MaterialStream = uint32_t(C) - Builtins + 1;
    }
    return Src;
}
inline ShadeSource ShadeSourceOf(const sbr_svo& Scene, const sbr_render_options* Opt)
{
    if (!Scene.Channels) return ShadeSourceOf(ChannelTable{}, 0, PaletteOf(Scene), Opt);
    return ShadeSourceOf(Scene.Channels->Table, Scene.Channels->Builtins, PaletteOf(Scene), Opt);
}

// The material (palette index) of a hit cell; Src.Material must hold.
inline uint32_t HitMaterial(const sbr_svo& Scene, const ShadeSource& Src, const sbr_tr_hit& H)
{
    if (H.Scale >= int32_t(Scene.MaxDepth)) return Scene.Channels->Root[Src.MaterialChannel].Bytes[0];
    const uint32_t Index = Scene.RecordIndex(NodeRef{H.ParentBlk, H.ParentSlot}, H.Oct);
    return *Scene.StreamValue(H.ParentBlk, Src.MaterialStream, 1, Index);
}

// The packed colour of hit Hit of ray Ray in Scene by shading.h's rules (normal shading, albedo,
// full shading, or Src's callback for SBR_SHADING_USER; with Shadows, InShadow() is asked where
// full shading wants a shadow ray), as raycast.comp's ShadeHit. Shared by the scene and world
// renderers.
template <typename ShadowFn>
uint32_t ShadeHit(const sbr_svo& Scene, const ShadeSource& Src, const sbr_tr_ray& Ray, const sbr_tr_hit& Hit,
                  sbr_shading Shading, const float Light[3], bool Shadows, ShadowFn&& InShadow)
{
    uint32_t Colour, Packed;
    sbr::HitAttributes(Scene, Hit, Colour, Packed);
    float N[3];
    // The entered face (user shading gets it too), or towards the eye where the ray starts in the
    // cell: the normal where the scene stores none.
    sbr_ivec3 Face{0, 0, 0};
    if (!Scene.HasNormal || Shading == SBR_SHADING_USER) Face = sbr::EntryOf(Scene, Ray, Hit).Face;
    if (Scene.HasNormal)
    {
        sbrv3 V = SBR_UnpackNormal(Packed);
        N[0] = V.X; N[1] = V.Y; N[2] = V.Z;
    }
    else
    {
        N[0] = float(Face.X); N[1] = float(Face.Y); N[2] = float(Face.Z);
        if (!Hit.EntryMask) { N[0] = -float(Ray.DX); N[1] = -float(Ray.DY); N[2] = -float(Ray.DZ); }
    }
    if (Shading == SBR_SHADING_NORMALS)
        return sbr_shade_pack(sbr_shade_normal_channel(N[0]), sbr_shade_normal_channel(N[1]),
                              sbr_shade_normal_channel(N[2]));
    if (Shading == SBR_SHADING_USER)
    {
        sbr_shade_input In{};
        In.Scene = &Scene;
        In.Record = HitRecord(Scene, Hit);
        const double VS = Scene.VoxelSize;
        In.Position = sbr_dvec3{Scene.Origin.X + (Ray.OX + Ray.DX * Hit.T) * VS, Scene.Origin.Y + (Ray.OY + Ray.DY * Hit.T) * VS,
                                Scene.Origin.Z + (Ray.OZ + Ray.DZ * Hit.T) * VS};
        In.Dir = sbr_dvec3{Ray.DX, Ray.DY, Ray.DZ};
        In.Distance = Hit.T * VS;
        if (Src.HasFrame)
        {
            In.Position = Src.FramePosition;
            In.Distance = Src.FrameDistance;
        }
        In.FaceNormal = Face;
        In.Normal = sbrv3{N[0], N[1], N[2]};
        In.Light = sbrv3{Light[0], Light[1], Light[2]};
        In.Depth = Scene.MaxDepth - uint32_t(Hit.Scale);
        const sbrv3 C = Src.ShadeFn(&In, Src.ShadeUserData);
        return sbr_shade_pack_colour(C.X, C.Y, C.Z);
    }
    float Base[3] = {SBR_SHADE_BASE, SBR_SHADE_BASE, SBR_SHADE_BASE};
    float Emission[3] = {0.0f, 0.0f, 0.0f};
    if (Src.Material)
    {
        const sbr_palette_entry& E = Src.Palette[HitMaterial(Scene, Src, Hit)];
        Base[0] = E.Albedo.X; Base[1] = E.Albedo.Y; Base[2] = E.Albedo.Z;
        Emission[0] = E.Emission.X; Emission[1] = E.Emission.Y; Emission[2] = E.Emission.Z;
    }
    else if (Scene.HasColour)
    {
        sbrv3 C = SBR_UnpackColour(Colour);
        Base[0] = C.X; Base[1] = C.Y; Base[2] = C.Z;
    }
    if (Shading == SBR_SHADING_ALBEDO) return sbr_shade_pack_colour(Base[0], Base[1], Base[2]);
    float Lambert = sbr_shade_lambert(N[0], N[1], N[2], Light[0], Light[1], Light[2]);
    if (Shadows && sbr_shade_wants_shadow(Lambert, Hit.EntryMask) && InShadow()) Lambert = 0;
    const float Shade = sbr_shade_level(N[1], Lambert);
    return sbr_shade_pack_colour(sbr_shade_lit(Base[0], Shade, Emission[0]), sbr_shade_lit(Base[1], Shade, Emission[1]),
                                 sbr_shade_lit(Base[2], Shade, Emission[2]));
}

sbr_result RenderImageCPU(const sbr_svo* Scene, const sbr_view_data* View, const sbr_render_options* Options,
                          uint8_t* OutRGBA, float* OutDepth, sbr_render_stats* OutStats, bool Beam, sbr_tr_hit* OutHits);

} // namespace sbr

#endif
