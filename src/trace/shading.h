/*
 * How a primary hit becomes a colour, one source for the CPU renderer (render_cpu.cpp) and the
 * GPU kernels (shaders/raycast.comp, shaders/depth_grey.comp), written in the common subset of
 * C++ and GLSL as traverse.h is: #defines and functions over scalar floats, no pointers,
 * references or templates. The kernels paste this file after traverse.h (render/shaders.cpp).
 *
 * Colours are linear RGB (sabre.h's colour convention) until the last step, which encodes them
 * to sRGB (sbr_shade_pack_colour). The rules, for every renderer:
 *   full shading   base colour (the hit's colour, or SBR_SHADE_BASE without colours; in a scene
 *                  with a "material" channel the albedo of the hit's palette entry) times
 *                  sbr_shade_level: a sky/ground hemisphere ambient by the normal's Y plus a key
 *                  light scaled by the Lambert term of the unit normal and the unit light
 *                  direction; a shadow ray (optional) is cast only where sbr_shade_wants_shadow
 *                  holds, and a blocked one zeroes the Lambert term; then the palette entry's
 *                  emission is added (sbr_shade_lit; zero without a material channel)
 *   albedo         the base colour, unlit
 *   user           (CPU only) the callback's linear colour, encoded like the others
 *   normals        the unit normal mapped to RGB (sbr_shade_normal_channel), not sRGB-encoded
 *   depth          grey levels over the image's depth range, SBR_SHADE_GREY of the position in
 *                  the range (near 1, far 0.2), not sRGB-encoded
 * A miss is the background colour of the options, else the sky colour in full, albedo and user
 * shading and black otherwise (sbr::ShadingSetup), sRGB-encoded.
 * Channels become bytes by sbr_shade_byte (clamped to [0, 1], rounded to nearest) and pack into
 * a word with R in the low byte (sbr_shade_pack), as the GPU's colour image holds them.
 *
 * The float literals carry an f suffix (valid GLSL since 1.30) so that both sides compute in
 * float, the same operations in the same order.
 */
#ifndef SBR_TRACE_SHADING_H
#define SBR_TRACE_SHADING_H

#ifdef __cplusplus
#include "sabre/sabre.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#define SBR_SHADE_FN static inline
#define SBR_SHADE_PRECISE
typedef uint32_t sbr_shade_uint;
/* std::max's and std::min's results (a NaN input gives the other argument). */
static inline float sbr_shade_max(float A, float B) { return std::max(A, B); }
static inline float sbr_shade_unit(float V) { return std::min(1.0f, std::max(0.0f, V)); }
static inline double sbr_shade_unit(double V) { return std::min(1.0, std::max(0.0, V)); }
static inline float sbr_shade_pow(float X, float Y) { return std::pow(X, Y); }
#else
#define SBR_SHADE_FN
/* precise (sbr_shade_lit) only in a kernel with a material channel: the GLSL compiler extends it
 * to every value the lit colour depends on (the normal's decoding, the light terms), which costs
 * the whole shading its optimisations. Without one the emission is the constant 0, and Base *
 * Level + 0 is Base * Level rounded once however it is compiled, as on the CPU. */
#if SBR_MATERIAL_CHANNEL >= 0
#define SBR_SHADE_PRECISE precise
#else
#define SBR_SHADE_PRECISE
#endif
#define sbr_shade_uint uint
#define sbr_shade_max(A, B) max(A, B)
#define sbr_shade_unit(V) clamp(V, 0.0, 1.0)
#define sbr_shade_pow(X, Y) pow(X, Y)
#endif

/* ---- shared part (C++ and GLSL) ------------------------------------------------------------ */

/* The hemisphere ambient, as a fraction of the base colour: SBR_SHADE_SKY_LIGHT on a surface
 * facing up (+Y), SBR_SHADE_GROUND_LIGHT facing down, linear in the normal's Y between. With the
 * key light on top, a surface the key light misses keeps at least 0.3 of its colour and one
 * facing sideways 0.425 (in sRGB about two thirds of its albedo), and none exceeds 1. */
#define SBR_SHADE_SKY_LIGHT 0.55f
#define SBR_SHADE_GROUND_LIGHT 0.3f
/* The key light's share at normal incidence. */
#define SBR_SHADE_KEY 0.45f
/* The base colour (each channel, linear; sRGB about 0.8) of a scene without colours. */
#define SBR_SHADE_BASE 0.6f
/* The light direction (towards the light, not unit length) and the sky colour (linear; sRGB
 * (0.53, 0.72, 0.92)) when the render options leave them zero. */
#define SBR_SHADE_LIGHT_X 0.35f
#define SBR_SHADE_LIGHT_Y 1.0f
#define SBR_SHADE_LIGHT_Z 0.25f
#define SBR_SHADE_SKY_R 0.2429f
#define SBR_SHADE_SKY_G 0.477f
#define SBR_SHADE_SKY_B 0.8276f

/* Depth shading's grey level at position X in [0, 1] of the depth range (0 nearest). The literals
 * have no suffix: the CPU computes it in double, the kernel in float. */
#define SBR_SHADE_GREY(X) (1.0 - 0.8 * sbr_shade_unit(X))

/* The Lambert term of unit normal N and unit light direction L. */
SBR_SHADE_FN float sbr_shade_lambert(float NX, float NY, float NZ, float LX, float LY, float LZ)
{
    return sbr_shade_max(0.0f, NX * LX + NY * LY + NZ * LZ);
}

/* Whether full shading casts a shadow ray: the surface faces the light and the ray entered the
 * hit cell across a face (EntryMask != 0; a ray starting inside the cell has no entry point). */
SBR_SHADE_FN bool sbr_shade_wants_shadow(float Lambert, sbr_shade_uint EntryMask)
{
    return Lambert > 0.0f && EntryMask != 0u;
}

/* The fraction of the base colour a surface with unit normal Y component NY and this Lambert
 * term shows: the hemisphere ambient plus the key light. */
SBR_SHADE_FN float sbr_shade_level(float NY, float Lambert)
{
    float Up = 0.5f * NY + 0.5f;
    return SBR_SHADE_GROUND_LIGHT + (SBR_SHADE_SKY_LIGHT - SBR_SHADE_GROUND_LIGHT) * Up + SBR_SHADE_KEY * Lambert;
}

/* One channel of full shading: the base colour's channel lit by sbr_shade_level, plus the
 * emission's (0 where nothing emits, which leaves Base * Level exact). Rounded once per
 * operation on both sides: GLSL's precise forbids a fused multiply-add. */
SBR_SHADE_FN float sbr_shade_lit(float Base, float Level, float Emission)
{
    SBR_SHADE_PRECISE float Lit = Base * Level + Emission;
    return Lit;
}

/* One channel, linear in [0, 1] (clamped), encoded by the sRGB transfer function (IEC 61966-2-1). */
SBR_SHADE_FN float sbr_shade_to_srgb(float L)
{
    float V = sbr_shade_unit(L);
    return V <= 0.0031308f ? V * 12.92f : 1.055f * sbr_shade_pow(V, 1.0f / 2.4f) - 0.055f;
}

/* One sRGB-encoded channel in [0, 1] (clamped) decoded to linear: sbr_shade_to_srgb's inverse. */
SBR_SHADE_FN float sbr_shade_from_srgb(float S)
{
    float V = sbr_shade_unit(S);
    return V <= 0.04045f ? V / 12.92f : sbr_shade_pow((V + 0.055f) / 1.055f, 2.4f);
}

/* One channel of normal shading from the same component of the unit normal. */
SBR_SHADE_FN float sbr_shade_normal_channel(float N) { return N * 0.5f + 0.5f; }

/* A channel in [0, 1] (clamped) as a byte, rounded to nearest. */
SBR_SHADE_FN sbr_shade_uint sbr_shade_byte(float V) { return sbr_shade_uint(sbr_shade_unit(V) * 255.0f + 0.5f); }

/* An opaque RGB colour as a word, R in the low byte. */
SBR_SHADE_FN sbr_shade_uint sbr_shade_pack(float R, float G, float B)
{
    return sbr_shade_byte(R) | (sbr_shade_byte(G) << 8u) | (sbr_shade_byte(B) << 16u) | 0xFF000000u;
}

/* A linear RGB colour encoded to sRGB, as a word (sbr_shade_pack): what an image shows of it. */
SBR_SHADE_FN sbr_shade_uint sbr_shade_pack_colour(float R, float G, float B)
{
    return sbr_shade_pack(sbr_shade_to_srgb(R), sbr_shade_to_srgb(G), sbr_shade_to_srgb(B));
}

#ifdef __cplusplus
/* ---- C++ helpers over the shared part --------------------------------------------------------- */
namespace sbr {

// The light direction (unit) a render uses, the options' or the default where they are zero, and
// the packed miss colour: the background where the options set one, else the sky (the options'
// or the default) in full, albedo and user shading and black otherwise.
inline void ShadingSetup(const sbr_render_options& Opt, float Light[3], uint32_t& Miss)
{
    sbrv3 L = Opt.LightDir;
    if (L.X == 0 && L.Y == 0 && L.Z == 0) L = sbrv3{SBR_SHADE_LIGHT_X, SBR_SHADE_LIGHT_Y, SBR_SHADE_LIGHT_Z};
    const float Len = std::sqrt(L.X * L.X + L.Y * L.Y + L.Z * L.Z);
    Light[0] = L.X / Len;
    Light[1] = L.Y / Len;
    Light[2] = L.Z / Len;
    sbrv3 M{0, 0, 0};
    if (Opt.HasBackground) M = Opt.Background;
    else if (Opt.Shading == SBR_SHADING_FULL || Opt.Shading == SBR_SHADING_ALBEDO || Opt.Shading == SBR_SHADING_USER)
    {
        M = Opt.SkyColour;
        if (M.X == 0 && M.Y == 0 && M.Z == 0) M = sbrv3{SBR_SHADE_SKY_R, SBR_SHADE_SKY_G, SBR_SHADE_SKY_B};
    }
    Miss = sbr_shade_pack_colour(M.X, M.Y, M.Z);
}

} // namespace sbr
#endif /* __cplusplus */

#endif /* SBR_TRACE_SHADING_H */
