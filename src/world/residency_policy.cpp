// The residency policy: the wanted level of every tile within reach of a camera, from its distance
// and whether the view cone meets it, and the order of refinements.
#include "world/residency_policy.h"

#include <algorithm>
#include <cmath>

namespace sbr {
namespace world {

namespace {

// Half the angle of the view's diagonal (the cone InView tests against).
double HalfDiagonal(const sbr_view_data& V)
{
    const double Fov = V.FovY > 0 ? V.FovY : 1.0471975511965976;
    const double Aspect = V.Height ? double(V.Width) / double(V.Height) : 1.0;
    return std::atan(std::tan(Fov / 2) * std::sqrt(1 + Aspect * Aspect));
}

bool InView(const sbr_world& W, const LocalPos& Eye, TileCoord Key, const sbr_view_data& V, double HalfDiag)
{
    const double H = double(W.Side) * 0.5;
    const double C[3] = {double(Key.X - Eye.Tile.X) * double(W.Side) + H - Eye.L[0],
                         double(Key.Y - Eye.Tile.Y) * double(W.Side) + H - Eye.L[1],
                         double(Key.Z - Eye.Tile.Z) * double(W.Side) + H - Eye.L[2]};
    const double Len = std::sqrt(C[0] * C[0] + C[1] * C[1] + C[2] * C[2]);
    const double R = H * 1.7320508075688772;
    if (Len <= R) return true;
    const double Cos = (C[0] * V.Forward.X + C[1] * V.Forward.Y + C[2] * V.Forward.Z) / Len;
    const double Angle = std::acos(std::max(-1.0, std::min(1.0, Cos)));
    return Angle <= HalfDiag + std::asin(std::min(1.0, R / Len));
}

} // namespace

// Distance in voxels from the eye to the nearest point of tile Key (eye-relative arithmetic).
double TileDistance(const sbr_world& W, const LocalPos& Eye, TileCoord Key)
{
    const int64_t D[3] = {Key.X - Eye.Tile.X, Key.Y - Eye.Tile.Y, Key.Z - Eye.Tile.Z};
    double S = 0;
    for (int K = 0; K < 3; ++K)
    {
        const double Lo = double(D[K]) * double(W.Side) - Eye.L[K], Hi = Lo + double(W.Side);
        const double G = Lo > 0 ? Lo : (Hi < 0 ? -Hi : 0);
        S += G * G;
    }
    return std::sqrt(S);
}

// The level the policy wants at a distance.
int32_t LevelFor(const sbr_world& W, double D)
{
    int32_t K = 0;
    double Reach = W.FullDistance;
    while (K < W.Coarsest && D > Reach)
    {
        ++K;
        Reach *= 2;
    }
    return K;
}

// The level the policy wants at distance D: ViewLevels finer than by distance in view (at least
// 0), ViewLevels coarser out of view (at most the coarsest); past the view distance, the coarsest.
int32_t WantedLevel(const sbr_world& W, double D, bool Visible)
{
    if (D > W.Desc.ViewDistance) return W.Coarsest;
    const int32_t V = int32_t(W.Desc.Lod.ViewLevels);
    const int32_t K = LevelFor(W, D);
    return Visible ? std::max(0, K - V) : std::min(W.Coarsest, K + V);
}

// Marks every tile within reach with its wanted level, distance and visibility.
Scan Survey(sbr_world& W, const sbr_world_camera& Cam)
{
    Scan S;
    S.Eye = Localise(Cam.Eye, W.T);
    const double Reach = W.Desc.ViewDistance + W.Prefetch;
    const int64_t R = int64_t(std::ceil(Reach / double(W.Side))) + 1;
    const double HalfDiag = HalfDiagonal(Cam.View);
    ++W.Serial;
    for (int64_t Y = W.Desc.MinTileY; Y < W.Desc.MinTileY + int64_t(W.Desc.TileLayers); ++Y)
        for (int64_t DZ = -R; DZ <= R; ++DZ)
            for (int64_t DX = -R; DX <= R; ++DX)
            {
                const TileCoord Key{S.Eye.Tile.X + DX, Y, S.Eye.Tile.Z + DZ};
                const double D = TileDistance(W, S.Eye, Key);
                if (D > Reach) continue;
                TileState& T = Entry(W, Key);
                T.Distance = D;
                T.InView = InView(W, S.Eye, Key, Cam.View, HalfDiag);
                T.Wanted = WantedLevel(W, D, T.InView);
                T.Seen = W.Serial;
                S.InRange.push_back(&T);
            }
    return S;
}

// Refinements go largest voxels on screen first: the tile's distance over its voxel size (the
// inverse of its voxels' projected size), so that under the budget every tile in view is
// refined a level before the nearest ones are refined again.
double RefineOrder(const TileState& T) { return T.Distance / std::ldexp(1.0, T.Level); }

} // namespace world
} // namespace sbr
