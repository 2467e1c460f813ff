/*
 * How a primary hit becomes a colour, one source for the CPU renderer (render_cpu.cpp) and the
 * GPU kernels (shaders/raycast.comp, shaders/depth_grey.comp), written in the common subset of
 * C++ and GLSL as traverse.h is: #defines and functions over scalar floats, no pointers,
 * references or templates. The kernels paste this file after traverse.h (render/shaders.cpp).
 *
 * The rules, for every renderer:
 *   full shading   base colour (the hit's colour, or SBR_SHADE_BASE without colours) times
 *                  sbr_shade_level(Lambert): ambient plus the rest scaled by the Lambert term of
 *                  the unit normal and the unit light direction; a shadow ray (optional) is cast
 *                  only where sbr_shade_wants_shadow holds, and a blocked one zeroes the Lambert
 *                  term; a miss is the sky colour
 *   normals        the unit normal mapped to RGB (sbr_shade_normal_channel); a miss is black
 *   depth          grey levels over the image's depth range, SBR_SHADE_GREY of the position in
 *                  the range (near 1, far 0.2); a miss is black
 * Channels become bytes by sbr_shade_byte (clamped to [0, 1], rounded to nearest) and pack into
 * a word with R in the low byte (sbr_shade_pack), as the GPU's colour image holds them.
 *
 * The float literals carry an f suffix (valid GLSL since 1.30) so that both sides compute in
 * float, bit for bit the same operations.
 */
#ifndef SBR_TRACE_SHADING_H
#define SBR_TRACE_SHADING_H

#ifdef __cplusplus
#include "sabre/sabre.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#define SBR_SHADE_FN static inline
typedef uint32_t sbr_shade_uint;
/* std::max's and std::min's results (a NaN input gives the other argument). */
static inline float sbr_shade_max(float A, float B) { return std::max(A, B); }
static inline float sbr_shade_unit(float V) { return std::min(1.0f, std::max(0.0f, V)); }
static inline double sbr_shade_unit(double V) { return std::min(1.0, std::max(0.0, V)); }
#else
#define SBR_SHADE_FN
#define sbr_shade_uint uint
#define sbr_shade_max(A, B) max(A, B)
#define sbr_shade_unit(V) clamp(V, 0.0, 1.0)
#endif

/* ---- shared part (C++ and GLSL) ------------------------------------------------------------ */

/* The light every lit surface gets, as a fraction of its base colour. */
#define SBR_SHADE_AMBIENT 0.25f
/* The base colour (each channel) of a scene without colours. */
#define SBR_SHADE_BASE 0.8f
/* The light direction (towards the light, not unit length) and the sky colour when the render
 * options leave them zero. */
#define SBR_SHADE_LIGHT_X 0.35f
#define SBR_SHADE_LIGHT_Y 1.0f
#define SBR_SHADE_LIGHT_Z 0.25f
#define SBR_SHADE_SKY_R 0.53f
#define SBR_SHADE_SKY_G 0.72f
#define SBR_SHADE_SKY_B 0.92f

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

/* The fraction of the base colour a surface with this Lambert term shows. */
SBR_SHADE_FN float sbr_shade_level(float Lambert) { return SBR_SHADE_AMBIENT + (1.0f - SBR_SHADE_AMBIENT) * Lambert; }

/* One channel of normal shading from the same component of the unit normal. */
SBR_SHADE_FN float sbr_shade_normal_channel(float N) { return N * 0.5f + 0.5f; }

/* A channel in [0, 1] (clamped) as a byte, rounded to nearest. */
SBR_SHADE_FN sbr_shade_uint sbr_shade_byte(float V) { return sbr_shade_uint(sbr_shade_unit(V) * 255.0f + 0.5f); }

/* An opaque RGB colour as a word, R in the low byte. */
SBR_SHADE_FN sbr_shade_uint sbr_shade_pack(float R, float G, float B)
{
    return sbr_shade_byte(R) | (sbr_shade_byte(G) << 8u) | (sbr_shade_byte(B) << 16u) | 0xFF000000u;
}

#ifdef __cplusplus
/* ---- C++ helpers over the shared part --------------------------------------------------------- */
namespace sbr {

// The light direction (unit) and the sky colour a render uses: the options', or the defaults
// where they are zero.
inline void ShadingLight(const sbr_render_options& Opt, float Light[3], float Sky[3])
{
    sbrv3 L = Opt.LightDir;
    if (L.X == 0 && L.Y == 0 && L.Z == 0) L = sbrv3{SBR_SHADE_LIGHT_X, SBR_SHADE_LIGHT_Y, SBR_SHADE_LIGHT_Z};
    const float Len = std::sqrt(L.X * L.X + L.Y * L.Y + L.Z * L.Z);
    Light[0] = L.X / Len;
    Light[1] = L.Y / Len;
    Light[2] = L.Z / Len;
    sbrv3 S = Opt.SkyColour;
    if (S.X == 0 && S.Y == 0 && S.Z == 0) S = sbrv3{SBR_SHADE_SKY_R, SBR_SHADE_SKY_G, SBR_SHADE_SKY_B};
    Sky[0] = S.X;
    Sky[1] = S.Y;
    Sky[2] = S.Z;
}

} // namespace sbr
#endif /* __cplusplus */

#endif /* SBR_TRACE_SHADING_H */
