// Internal entry to the CPU renderer (for tests): SBR_RenderImageCPU with the beam start switched
// on or off, and optionally every pixel's primary hit (W x H, row 0 at the top).
#ifndef SBR_SVO_RENDER_CPU_H
#define SBR_SVO_RENDER_CPU_H

#include "trace/traverse.h"

#include "trace/shading.h"

namespace sbr {

// The packed colour of hit Hit of ray Ray in Scene by shading.h's rules (normal shading, albedo,
// or full shading; with Shadows, InShadow() is asked where the rules want a shadow ray), as
// raycast.comp's ShadeHit. Shared by the scene and world renderers.
template <typename ShadowFn>
uint32_t ShadeHit(const sbr_svo& Scene, const sbr_tr_ray& Ray, const sbr_tr_hit& Hit, sbr_shading Shading,
                  const float Light[3], bool Shadows, ShadowFn&& InShadow)
{
    uint32_t Colour, Packed;
    sbr::HitAttributes(Scene, Hit, Colour, Packed);
    float N[3];
    if (Scene.HasNormal)
    {
        sbrv3 V = SBR_UnpackNormal(Packed);
        N[0] = V.X; N[1] = V.Y; N[2] = V.Z;
    }
    else
    {
        // The entered face, or towards the eye where the ray starts in the cell.
        sbr_ivec3 Face = sbr::EntryOf(Scene, Ray, Hit).Face;
        N[0] = float(Face.X); N[1] = float(Face.Y); N[2] = float(Face.Z);
        if (!Hit.EntryMask) { N[0] = -float(Ray.DX); N[1] = -float(Ray.DY); N[2] = -float(Ray.DZ); }
    }
    if (Shading == SBR_SHADING_NORMALS)
        return sbr_shade_pack(sbr_shade_normal_channel(N[0]), sbr_shade_normal_channel(N[1]),
                              sbr_shade_normal_channel(N[2]));
    float Base[3] = {SBR_SHADE_BASE, SBR_SHADE_BASE, SBR_SHADE_BASE};
    if (Scene.HasColour)
    {
        sbrv3 C = SBR_UnpackColour(Colour);
        Base[0] = C.X; Base[1] = C.Y; Base[2] = C.Z;
    }
    if (Shading == SBR_SHADING_ALBEDO) return sbr_shade_pack_colour(Base[0], Base[1], Base[2]);
    float Lambert = sbr_shade_lambert(N[0], N[1], N[2], Light[0], Light[1], Light[2]);
    if (Shadows && sbr_shade_wants_shadow(Lambert, Hit.EntryMask) && InShadow()) Lambert = 0;
    const float Shade = sbr_shade_level(N[1], Lambert);
    return sbr_shade_pack_colour(Base[0] * Shade, Base[1] * Shade, Base[2] * Shade);
}


sbr_result RenderImageCPU(const sbr_svo* Scene, const sbr_view_data* View, const sbr_render_options* Options,
                          uint8_t* OutRGBA, float* OutDepth, sbr_render_stats* OutStats, bool Beam, sbr_tr_hit* OutHits);

} // namespace sbr

#endif
