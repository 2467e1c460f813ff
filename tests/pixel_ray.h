// The CPU renderer's camera ray of one pixel, for tests that check frames pixel by pixel against
// SBR_CastRay.
#pragma once

#include "sabre/sabre.h"

#include <cmath>
#include <cstdint>

namespace sbr_test {

// The ray of pixel (X, Y) of view V (SBR_LookAt's documented camera, the direction not
// normalised), with the level-of-detail factor of LodPixels (sbr_render_options.LodPixels).
inline sbr_ray PixelRay(const sbr_view_data& V, uint32_t X, uint32_t Y, double LodPixels)
{
    const double TanHalf = std::tan((V.FovY == 0 ? 3.14159265358979323846 / 3 : V.FovY) / 2);
    const double Sx = (2.0 * (X + 0.5) / V.Width - 1.0) * TanHalf * V.Width / V.Height;
    const double Sy = (1.0 - 2.0 * (Y + 0.5) / V.Height) * TanHalf;
    sbr_ray R{};
    R.Origin = V.Position;
    R.Dir = sbr_dvec3{V.Forward.X + Sx * V.Right.X + Sy * V.Up.X, V.Forward.Y + Sx * V.Right.Y + Sy * V.Up.Y,
                      V.Forward.Z + Sx * V.Right.Z + Sy * V.Up.Z};
    R.LodFactor = LodPixels * 2 * TanHalf / V.Height;
    return R;
}

} // namespace sbr_test
