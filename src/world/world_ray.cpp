// Rays through the world: a grid traversal over the tiles (Amanatides and Woo), then each
// resident tile's octree (trace/traverse.h) at its finest resident level, all in eye-relative
// coordinates (the eye's offset within its tile plus whole tiles), so a ray 2^40 voxels out runs
// the same arithmetic as one at the origin. SBR_WorldCastRay, the nearest slots and
// SBR_RenderWorldCPU.
#include "world/world.h"

#include "core/error.h"
#include "core/parallel.h"
#include "trace/render_cpu.h"
#include "trace/shading.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <vector>

namespace sbr {
namespace world {
namespace {

constexpr double kPi = 3.14159265358979323846;

// The resident tiles around an eye, for lookups without hashing: Grid[(Y * N + Z) * N + X] for
// tile (Eye.X + X - R, MinTileY + Y, Eye.Z + Z - R).
struct TileGrid
{
    TileCoord Eye;
    int64_t R = 0, N = 0, Layers = 0, MinY = 0;
    std::vector<const TileState*> Cells;

    void Build(const sbr_world& W, TileCoord EyeTile, double Reach)
    {
        Eye = EyeTile;
        R = int64_t(std::ceil(Reach / double(W.Side))) + 1;
        N = 2 * R + 1;
        Layers = int64_t(W.Desc.TileLayers);
        MinY = W.Desc.MinTileY;
        Cells.assign(size_t(N * N * Layers), nullptr);
        for (const auto& KV : W.Tiles)
        {
            const TileState& S = *KV.second;
            if (!S.Scene) continue;
            const int64_t X = S.Key.X - Eye.X + R, Z = S.Key.Z - Eye.Z + R, Y = S.Key.Y - MinY;
            if (X < 0 || Z < 0 || Y < 0 || X >= N || Z >= N || Y >= Layers) continue;
            Cells[size_t((Y * N + Z) * N + X)] = &S;
        }
    }
    // Tile at offset (DX, DY, DZ) from the eye's tile (null: absent or outside the grid).
    const TileState* At(int64_t DX, int64_t DY, int64_t DZ) const
    {
        const int64_t X = DX + R, Z = DZ + R, Y = Eye.Y + DY - MinY;
        if (X < 0 || Z < 0 || Y < 0 || X >= N || Z >= N || Y >= Layers) return nullptr;
        return Cells[size_t((Y * N + Z) * N + X)];
    }
};

struct WorldHit
{
    bool Hit = false;
    double T = 0;                 // voxels from the eye
    int64_t D[3] = {0, 0, 0};     // the tile, relative to the eye's
    const TileState* Tile = nullptr;
    sbr_tr_ray Ray{};             // the ray in that tile's scene
    sbr_tr_hit H{};
};

// The first hit along unit direction Dir from eye-local position L (voxels from the corner of
// the eye's tile), up to MaxT voxels, with the traversal's level of detail Lod. PolicyCut: a tile
// at or coarser than the level the policy wants for it is traversed down to its leaves (the
// policy made them cover at most the cut's pixels at the tile's nearest point, so they are the
// level-of-detail cut there, and stopping on a coarser interior cell would stop a grazing ray on
// a cell top above ground it does not reach); only a tile finer than wanted (kept for an edit, or
// not yet coarsened) is cut at Lod.
WorldHit Trace(const sbr_world& W, const TileGrid& G, const double L[3], const double Dir[3], double MaxT, double Lod,
               bool PolicyCut)
{
    WorldHit Out;
    const double S = double(W.Side);
    int64_t Cell[3];
    double Next[3], Delta[3];
    int Step[3];
    for (int K = 0; K < 3; ++K)
    {
        Cell[K] = int64_t(std::floor(L[K] / S));
        if (Dir[K] > 0)
        {
            Step[K] = 1;
            Delta[K] = S / Dir[K];
            Next[K] = (double(Cell[K] + 1) * S - L[K]) / Dir[K];
        }
        else if (Dir[K] < 0)
        {
            Step[K] = -1;
            Delta[K] = -S / Dir[K];
            Next[K] = (double(Cell[K]) * S - L[K]) / Dir[K];
        }
        else
        {
            Step[K] = 0;
            Delta[K] = Next[K] = std::numeric_limits<double>::infinity();
        }
    }
    double T = 0;
    const int64_t MaxSteps = int64_t(3 * (MaxT / S + 2)) + 8;
    for (int64_t I = 0; I < MaxSteps && T <= MaxT; ++I)
    {
        const TileState* Tile = G.At(Cell[0], Cell[1], Cell[2]);
        if (Tile)
        {
            const sbr_svo& Sc = *Tile->Scene;
            const double Scale = std::ldexp(1.0, Tile->Level);
            const double O[3] = {(L[0] - double(Cell[0]) * S) / Scale, (L[1] - double(Cell[1]) * S) / Scale,
                                 (L[2] - double(Cell[2]) * S) / Scale};
            const double TileLod = PolicyCut && Tile->Wanted >= 0 && Tile->Level >= Tile->Wanted ? 0.0 : Lod;
            sbr_tr_ray R =
                sbr_tr_setup(int32_t(Sc.MaxDepth), O[0], O[1], O[2], Dir[0], Dir[1], Dir[2], MaxT / Scale, TileLod);
            sbr_tr_hit H;
            sbr_tr_cast(sbr_tr_make_buf(&Sc), TraversalScene(Sc), R, H);
            if (H.Hit && H.T * Scale <= MaxT)
            {
                Out.Hit = true;
                Out.T = H.T * Scale;
                for (int K = 0; K < 3; ++K) Out.D[K] = Cell[K];
                Out.Tile = Tile;
                Out.Ray = R;
                Out.H = H;
                return Out;
            }
        }
        // Below or above every layer and moving away: nothing more to meet.
        const int64_t AbsY = G.Eye.Y + Cell[1];
        if ((AbsY < G.MinY && Step[1] <= 0) || (AbsY >= G.MinY + G.Layers && Step[1] >= 0)) break;
        int K = Next[0] < Next[1] ? (Next[0] < Next[2] ? 0 : 2) : (Next[1] < Next[2] ? 1 : 2);
        T = Next[K];
        Next[K] += Delta[K];
        Cell[K] += Step[K];
    }
    return Out;
}

// True when the light is blocked from the entry point of hit H: a shadow ray towards Light (unit)
// from there, started exactly on the voxel planes the hit crossed (as the scene renderer's, so it
// cannot see the cell it leaves), traced through the tiles up to MaxT voxels.
bool InShadow(const sbr_world& W, const TileGrid& G, const WorldHit& H, const float Light[3], double MaxT)
{
    const HitEntry E = EntryOf(*H.Tile->Scene, H.Ray, H.H);
    const double Scale = std::ldexp(1.0, H.Tile->Level), S = double(W.Side);
    const double P[3] = {
        double(H.D[0]) * S + Scale * sbr_tr_entry_coord(H.Ray.OX, H.Ray.DX, H.H.T, (E.Crossed & 1u) != 0,
                                                        (H.Ray.Mirror & 1u) != 0, E.Voxel.X),
        double(H.D[1]) * S + Scale * sbr_tr_entry_coord(H.Ray.OY, H.Ray.DY, H.H.T, (E.Crossed & 2u) != 0,
                                                        (H.Ray.Mirror & 2u) != 0, E.Voxel.Y),
        double(H.D[2]) * S + Scale * sbr_tr_entry_coord(H.Ray.OZ, H.Ray.DZ, H.H.T, (E.Crossed & 4u) != 0,
                                                        (H.Ray.Mirror & 4u) != 0, E.Voxel.Z)};
    const double L[3] = {Light[0], Light[1], Light[2]};
    return Trace(W, G, P, L, MaxT, 0.0, false).Hit;
}

bool UnitOf(const sbr_dvec3& D, double Out[3])
{
    if (!std::isfinite(D.X) || !std::isfinite(D.Y) || !std::isfinite(D.Z)) return false;
    sbr_dvec3 U;
    if (!UnitDir(D, U)) return false;
    Out[0] = U.X;
    Out[1] = U.Y;
    Out[2] = U.Z;
    return true;
}

// A single ray from a world position: the grid around the origin, then Trace.
sbr_result CastFrom(const char* Fn, const sbr_world& W, sbr_world_pos Origin, const sbr_dvec3& Dir, double MaxT,
                    double Lod, LocalPos& Eye, TileGrid& G, WorldHit& Hit, double U[3])
{
    if (!Normalise(Origin)) return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: the origin's offset is not finite", Fn);
    if (!UnitOf(Dir, U)) return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: the direction is zero or not finite", Fn);
    Eye = Localise(Origin, W.T);
    G.Build(W, Eye.Tile, MaxT);
    Hit = Trace(W, G, Eye.L, U, MaxT, Lod, false);
    return SBR_OK;
}

sbr_lvec3 ToWorld(const sbr_world& W, const LocalPos& Eye, const WorldHit& H, const sbr_ivec3& V)
{
    const int64_t Scale = int64_t(1) << H.Tile->Level;
    return sbr_lvec3{(Eye.Tile.X + H.D[0]) * W.Side + int64_t(V.X) * Scale,
                     (Eye.Tile.Y + H.D[1]) * W.Side + int64_t(V.Y) * Scale,
                     (Eye.Tile.Z + H.D[2]) * W.Side + int64_t(V.Z) * Scale};
}

sbr_result Slot(const char* Fn, const sbr_world* W, sbr_world_pos Origin, sbr_dvec3 Dir, uint32_t* Found,
                sbr_lvec3* Voxel, bool Free)
{
    if (!W || !Found || !Voxel)
        return Fail(SBR_ERROR_NULL_POINTER, "%s: %s is NULL", Fn, !W ? "World" : !Found ? "OutFound" : "OutVoxel");
    *Found = 0;
    *Voxel = sbr_lvec3{0, 0, 0};
    LocalPos Eye;
    TileGrid G;
    WorldHit H;
    double U[3];
    if (sbr_result R = CastFrom(Fn, *W, Origin, Dir, W->Desc.ViewDistance, 0, Eye, G, H, U)) return R;
    if (!H.Hit) return SBR_OK;
    const HitEntry E = EntryOf(*H.Tile->Scene, H.Ray, H.H);
    if (!Free)
    {
        *Found = 1;
        *Voxel = ToWorld(*W, Eye, H, E.Voxel);
        // A coarse tile's voxel is 2^Level world voxels: name the finest one at the entry point.
        if (H.Tile->Level > 0)
        {
            const double P[3] = {Eye.L[0] + U[0] * H.T, Eye.L[1] + U[1] * H.T, Eye.L[2] + U[2] * H.T};
            int64_t* C[3] = {&Voxel->X, &Voxel->Y, &Voxel->Z};
            const int64_t Base[3] = {Eye.Tile.X * W->Side, Eye.Tile.Y * W->Side, Eye.Tile.Z * W->Side};
            const int64_t Scale = int64_t(1) << H.Tile->Level;
            for (int K = 0; K < 3; ++K)
                *C[K] = std::min(std::max(Base[K] + int64_t(std::floor(P[K])), *C[K]), *C[K] + Scale - 1);
        }
        return SBR_OK;
    }
    if (!E.Crossed) return SBR_OK;
    // The empty voxel just before the entry point, across every plane crossed there (the same
    // rule as SBR_GetNearestFreeSlot; at a tile border the previous voxel is in the neighbour).
    const int64_t Scale = int64_t(1) << H.Tile->Level;
    sbr_lvec3 V = ToWorld(*W, Eye, H, E.Voxel);
    const int32_t Dv[3] = {E.Previous.X - E.Voxel.X, E.Previous.Y - E.Voxel.Y, E.Previous.Z - E.Voxel.Z};
    V.X += Dv[0] * Scale;
    V.Y += Dv[1] * Scale;
    V.Z += Dv[2] * Scale;
    *Found = 1;
    *Voxel = V;
    return SBR_OK;
}

} // namespace
} // namespace world
} // namespace sbr

using namespace sbr;
using namespace sbr::world;

extern "C" {

SBR_API sbr_result SBR_WorldCastRay(const sbr_world* World, const sbr_world_ray* Ray, sbr_world_hit* OutHit)
{
    return Guard("SBR_WorldCastRay", [&]() -> sbr_result {
        if (!World || !Ray || !OutHit)
            return Fail(SBR_ERROR_NULL_POINTER, "SBR_WorldCastRay: %s is NULL", !World ? "World" : !Ray ? "Ray" : "OutHit");
        *OutHit = sbr_world_hit{};
        const double VS = World->Desc.VoxelSize;
        if (!(Ray->MaxDistance >= 0) || std::isinf(Ray->MaxDistance))
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_WorldCastRay: MaxDistance %g must be finite and >= 0", Ray->MaxDistance);
        if (!(Ray->LodFactor >= 0) || std::isinf(Ray->LodFactor))
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_WorldCastRay: LodFactor %g must be finite and >= 0", Ray->LodFactor);
        const double MaxT = Ray->MaxDistance > 0 ? Ray->MaxDistance / VS : World->Desc.ViewDistance;
        LocalPos Eye;
        TileGrid G;
        WorldHit H;
        double U[3];
        if (sbr_result R = CastFrom("SBR_WorldCastRay", *World, Ray->Origin, Ray->Dir, MaxT, Ray->LodFactor, Eye, G, H, U))
            return R;
        if (!H.Hit) return SBR_OK;
        const sbr_svo& Sc = *H.Tile->Scene;
        const int64_t Scale = int64_t(1) << H.Tile->Level;
        OutHit->Hit = 1;
        OutHit->Level = uint32_t(H.Tile->Level);
        OutHit->Distance = H.T * VS;
        OutHit->Tile = sbr_lvec3{H.Tile->Key.X, H.Tile->Key.Y, H.Tile->Key.Z};
        OutHit->CellMin = ToWorld(*World, Eye, H, sbr_ivec3{H.H.CX, H.H.CY, H.H.CZ});
        OutHit->CellSize = (int64_t(1) << H.H.Scale) * Scale;
        const HitEntry E = EntryOf(Sc, H.Ray, H.H);
        OutHit->Voxel = ToWorld(*World, Eye, H, E.Voxel);
        OutHit->FaceNormal = E.Face;
        uint32_t Colour, Normal;
        HitAttributes(Sc, H.H, Colour, Normal);
        OutHit->Colour = Colour;
        OutHit->Normal = Sc.HasNormal ? SBR_UnpackNormal(Normal) : sbrv3{0, 0, 0};
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_WorldNearestLeafSlot(const sbr_world* World, sbr_world_pos Origin, sbr_dvec3 Dir,
                                            uint32_t* OutFound, sbr_lvec3* OutVoxel)
{
    return Guard("SBR_WorldNearestLeafSlot", [&]() -> sbr_result {
        return Slot("SBR_WorldNearestLeafSlot", World, Origin, Dir, OutFound, OutVoxel, false);
    });
}

SBR_API sbr_result SBR_WorldNearestFreeSlot(const sbr_world* World, sbr_world_pos Origin, sbr_dvec3 Dir,
                                            uint32_t* OutFound, sbr_lvec3* OutVoxel)
{
    return Guard("SBR_WorldNearestFreeSlot", [&]() -> sbr_result {
        return Slot("SBR_WorldNearestFreeSlot", World, Origin, Dir, OutFound, OutVoxel, true);
    });
}

SBR_API sbr_result SBR_RenderWorldCPU(const sbr_world* World, const sbr_world_camera* Camera,
                                      const sbr_render_options* Options, uint8_t* OutRGBA, float* OutDepth,
                                      sbr_render_stats* OutStats)
{
    return Guard("SBR_RenderWorldCPU", [&]() -> sbr_result {
        const auto Start = std::chrono::steady_clock::now();
        if (!World || !Camera || !OutRGBA)
            return Fail(SBR_ERROR_NULL_POINTER, "SBR_RenderWorldCPU: %s is NULL",
                        !World ? "World" : !Camera ? "Camera" : "OutRGBA");
        if (OutStats) *OutStats = sbr_render_stats{};
        sbr_render_options Opt{};
        if (Options) Opt = *Options;
        const sbr_view_data& V = Camera->View;
        if (V.Width == 0 || V.Height == 0 || uint64_t(V.Width) * V.Height > (uint64_t(1) << 31))
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_RenderWorldCPU: image size %ux%u is empty or too large", V.Width,
                        V.Height);
        const double Fov = V.FovY == 0 ? kPi / 3 : V.FovY;
        if (!(Fov > 0 && Fov < kPi)) return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_RenderWorldCPU: FovY %g must be in (0, pi)", V.FovY);
        if (!(Opt.LodPixels >= 0) || std::isinf(Opt.LodPixels))
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_RenderWorldCPU: LodPixels %g must be finite and >= 0", Opt.LodPixels);
        if (Opt.Shading == SBR_SHADING_USER && !Opt.ShadeFn)
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_RenderWorldCPU: SBR_SHADING_USER needs Options->ShadeFn");
        if (Opt.Shading != SBR_SHADING_FULL && Opt.Shading != SBR_SHADING_DEPTH && Opt.Shading != SBR_SHADING_NORMALS &&
            Opt.Shading != SBR_SHADING_ALBEDO && Opt.Shading != SBR_SHADING_USER)
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_RenderWorldCPU: unknown shading mode %d", int(Opt.Shading));
        sbr_world_pos EyeP = Camera->Eye;
        if (!Normalise(EyeP)) return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_RenderWorldCPU: the eye's offset is not finite");
        const sbr_world& W = *World;
        // Every tile has the world's channel table; the material channel shades from the world's palette.
        const ShadeSource Src = ShadeSourceOf(W.Table, uint32_t(W.HasColour) + uint32_t(W.HasNormal), W.Palette.data(), &Opt);
        const bool Shadows = Opt.Shadows != 0 && Opt.Shading != SBR_SHADING_USER;
        const LocalPos Eye = Localise(EyeP, W.T);
        const double MaxT = W.Desc.ViewDistance;
        TileGrid G;
        G.Build(W, Eye.Tile, MaxT);
        float Light[3];
        uint32_t Miss;
        ShadingSetup(Opt, Light, Miss);
        const double TanHalf = std::tan(Fov / 2);
        const double Lod = Opt.LodPixels * 2 * TanHalf / V.Height;
        std::vector<float> DepthTmp;
        if (!OutDepth) DepthTmp.resize(size_t(V.Width) * V.Height);
        float* Depth = OutDepth ? OutDepth : DepthTmp.data();
        const double VS = W.Desc.VoxelSize;
        struct RowStats
        {
            uint64_t Hits = 0;
            double Sum = 0, Min = std::numeric_limits<double>::infinity(), Max = -std::numeric_limits<double>::infinity();
        };
        std::vector<RowStats> Rows(V.Height);
        ParallelFor(V.Height, ThreadCount(Opt.Threads), [&](size_t Py, uint32_t) {
            RowStats& St = Rows[Py];
            for (uint32_t Px = 0; Px < V.Width; ++Px)
            {
                // Pixel rays exactly as SBR_LookAt documents.
                const double Sx = (2.0 * (Px + 0.5) / V.Width - 1.0) * TanHalf * V.Width / V.Height;
                const double Sy = (1.0 - 2.0 * (double(Py) + 0.5) / V.Height) * TanHalf;
                const sbr_dvec3 D{V.Forward.X + Sx * V.Right.X + Sy * V.Up.X, V.Forward.Y + Sx * V.Right.Y + Sy * V.Up.Y,
                                  V.Forward.Z + Sx * V.Right.Z + Sy * V.Up.Z};
                double U[3] = {0, 0, -1};
                UnitOf(D, U);
                const WorldHit H = Trace(W, G, Eye.L, U, MaxT, Lod, Lod > 0);
                uint32_t Colour = Miss;
                const size_t I = size_t(Py) * V.Width + Px;
                if (!H.Hit) Depth[I] = std::numeric_limits<float>::infinity();
                else
                {
                    const double Dist = H.T * VS;
                    Depth[I] = float(Dist);
                    ++St.Hits;
                    St.Sum += Dist;
                    St.Min = std::min(St.Min, Dist);
                    St.Max = std::max(St.Max, Dist);
                    if (Opt.Shading == SBR_SHADING_USER)
                    {
                        ShadeSource User = Src;
                        User.HasFrame = true;
                        User.FramePosition = sbr_dvec3{(Eye.L[0] + U[0] * H.T) * VS, (Eye.L[1] + U[1] * H.T) * VS,
                                                       (Eye.L[2] + U[2] * H.T) * VS};
                        User.FrameDistance = Dist;
                        Colour = ShadeHit(*H.Tile->Scene, User, H.Ray, H.H, Opt.Shading, Light, false, [] { return false; });
                    }
                    else if (Opt.Shading != SBR_SHADING_DEPTH)
                        Colour = ShadeHit(*H.Tile->Scene, Src, H.Ray, H.H, Opt.Shading, Light, Shadows,
                                          [&]() { return InShadow(W, G, H, Light, MaxT); });
                }
                for (int K = 0; K < 4; ++K) OutRGBA[4 * I + size_t(K)] = uint8_t(Colour >> (8 * K));
            }
        });
        sbr_render_stats St{};
        St.Rays = uint64_t(V.Width) * V.Height;
        St.DepthMin = std::numeric_limits<double>::infinity();
        St.DepthMax = -std::numeric_limits<double>::infinity();
        double Sum = 0;
        for (const RowStats& R : Rows)
        {
            St.Hits += R.Hits;
            Sum += R.Sum;
            St.DepthMin = std::min(St.DepthMin, R.Min);
            St.DepthMax = std::max(St.DepthMax, R.Max);
        }
        if (St.Hits) St.DepthMean = Sum / double(St.Hits);
        else St.DepthMin = St.DepthMax = 0;
        if (Opt.Shading == SBR_SHADING_DEPTH)
        {
            const double Range = St.DepthMax - St.DepthMin;
            for (size_t I = 0; I < size_t(V.Width) * V.Height; ++I)
            {
                uint32_t C = Miss;
                if (std::isfinite(Depth[I]))
                {
                    const double X = Range > 0 ? (double(Depth[I]) - St.DepthMin) / Range : 0.0;
                    const uint32_t G8 = uint32_t(sbr_shade_byte(float(SBR_SHADE_GREY(X))));
                    C = G8 | G8 << 8 | G8 << 16 | 0xFF000000u;
                }
                for (int K = 0; K < 4; ++K) OutRGBA[4 * I + size_t(K)] = uint8_t(C >> (8 * K));
            }
        }
        St.WallMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - Start).count();
        if (OutStats) *OutStats = St;
        return SBR_OK;
    });
}

} // extern "C"
