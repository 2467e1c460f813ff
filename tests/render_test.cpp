// The CPU renderer's beam start (render_cpu.cpp, traverse.h TStart) against per-pixel SBR_CastRay:
// depth, hit t and hit cell bit for bit, on scenes and cameras chosen for the edge cases (rays
// through voxel edges, axis-aligned views, eyes inside the scene, deep trees, LOD); and the beam
// renderer's RGBA against the plain renderer's in every shading mode; and the traversal's shared
// start node (sbr_tr_cast_from) against the plain traversal, for start nodes right and wrong.
#include "sabre/sabre.h"

#include <cstdint>
// Step counts of this file's copy of the traversal (traverse.h's hook): 0 push, 3 start descent.
static uint64_t gTrSteps[4];
#define SBR_TR_STEP(K) { ++gTrSteps[K]; }
#include "trace/render_cpu.h"

#include <gtest/gtest.h>

#include "pixel_ray.h"
#include "test_scenes.h"

#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

namespace {

using sbr_test::Hash;
using sbr_test::HashColour;
using sbr_test::HashNormal;
using sbr_test::SceneHandle;

constexpr double kPi = 3.14159265358979323846;

// ---- scenes ------------------------------------------------------------------------------------
// Noise (1% of voxels) plus a solid block, whose aligned cubes become coarse leaves (d = 7).
sbr_shape_class NoiseShape(sbr_box B, const sbr_svo*, const void*)
{
    const int Lo[3] = {40, 24, 8}, Hi[3] = {88, 64, 40};
    bool Inside = true;
    const int Mn[3] = {B.Min.X, B.Min.Y, B.Min.Z};
    for (int K = 0; K < 3; ++K) Inside = Inside && Mn[K] >= Lo[K] && Mn[K] + B.Size <= Hi[K];
    if (Inside) return SBR_SHAPE_FULL;
    if (B.Size == 1)
    {
        bool InBlock = true;
        for (int K = 0; K < 3; ++K) InBlock = InBlock && Mn[K] >= Lo[K] && Mn[K] < Hi[K];
        return InBlock || Hash(B.Min.X, B.Min.Y, B.Min.Z) % 100 == 0 ? SBR_SHAPE_PARTIAL : SBR_SHAPE_EMPTY;
    }
    return SBR_SHAPE_PARTIAL;
}

// Terrain (d = 8): column (x, z) is solid for y < height(x, z).
constexpr int kTerrainN = 256;
int TerrainHeight(int X, int Z)
{
    double H = 60 + 25 * std::sin(X * 0.05) * std::cos(Z * 0.07) + 10 * std::sin((X + 2 * Z) * 0.13) + (Hash(X, 0, Z) % 4);
    return int(H);
}
sbr_shape_class TerrainShape(sbr_box B, const sbr_svo*, const void* User)
{
    const int* Hts = static_cast<const int*>(User);
    int Min = 1 << 30, Max = -1;
    for (int Z = B.Min.Z; Z < B.Min.Z + B.Size; ++Z)
        for (int X = B.Min.X; X < B.Min.X + B.Size; ++X)
        {
            const int H = Hts[Z * kTerrainN + X];
            Min = std::min(Min, H);
            Max = std::max(Max, H);
        }
    if (B.Min.Y >= Max) return SBR_SHAPE_EMPTY;
    if (B.Min.Y + B.Size <= Min) return SBR_SHAPE_FULL;
    return SBR_SHAPE_PARTIAL;
}

struct Scenes
{
    SceneHandle Shell, Noise, NoiseAttr, Terrain, Deep;
    std::vector<int> Heights;
    sbr_sphere_params ShellP{}, DeepP{};
};

Scenes& GetScenes()
{
    static Scenes* S = [] {
        Scenes* Sc = new Scenes;
        sbr_scene_desc D{};
        // W2 at d = 8: the unit cube, as in W4.
        D.MaxDepth = 8;
        Sc->ShellP.Centre = sbr_dvec3{128, 128, 128};
        Sc->ShellP.Radius = 0.45 * 256;
        D.Shape = SBR_SphereShellSampler(&Sc->ShellP);
        EXPECT_EQ(SBR_CreateScene(&D, &Sc->Shell.S), SBR_OK) << SBR_GetLastError();

        sbr_scene_desc N{};
        N.MaxDepth = 7;
        N.Shape.SamplerFn = NoiseShape;
        EXPECT_EQ(SBR_CreateScene(&N, &Sc->Noise.S), SBR_OK) << SBR_GetLastError();
        N.Colour.SamplerFn = HashColour;
        N.Normal.SamplerFn = HashNormal;
        EXPECT_EQ(SBR_CreateScene(&N, &Sc->NoiseAttr.S), SBR_OK) << SBR_GetLastError();

        Sc->Heights.resize(kTerrainN * kTerrainN);
        for (int Z = 0; Z < kTerrainN; ++Z)
            for (int X = 0; X < kTerrainN; ++X) Sc->Heights[Z * kTerrainN + X] = TerrainHeight(X, Z);
        sbr_scene_desc T{};
        T.MaxDepth = 8;
        T.Shape.SamplerFn = TerrainShape;
        T.Shape.UserData = Sc->Heights.data();
        T.Colour.SamplerFn = HashColour;
        EXPECT_EQ(SBR_CreateScene(&T, &Sc->Terrain.S), SBR_OK) << SBR_GetLastError();

        // Deep: d = 17, a solid sphere of radius 60 voxels (coarse leaves inside, voxels on the
        // surface), off-centre so that the path from the root is not symmetric.
        sbr_scene_desc Dp{};
        Dp.MaxDepth = 17;
        Sc->DeepP.Centre = sbr_dvec3{70000.5, 51000.25, 90000.75};
        Sc->DeepP.Radius = 60;
        Dp.Shape = SBR_SolidSphereSampler(&Sc->DeepP);
        EXPECT_EQ(SBR_CreateScene(&Dp, &Sc->Deep.S), SBR_OK) << SBR_GetLastError();
        return Sc;
    }();
    return *S;
}

// ---- the comparison ------------------------------------------------------------------------------
struct Cam
{
    sbr_dvec3 Eye, Target, Up;
    uint32_t W, H;
    double FovY;
};

sbr_view_data MakeView(const Cam& C)
{
    sbr_view_data V{};
    EXPECT_EQ(SBR_LookAt(&V, C.Eye, C.Target, C.Up), SBR_OK) << SBR_GetLastError();
    V.Width = C.W;
    V.Height = C.H;
    V.FovY = C.FovY;
    return V;
}

// Renders with the beam (1 and 2 threads) and checks every pixel against SBR_CastRay; then the
// RGBA of full shading with shadows and of normal shading against the plain renderer. Returns
// the number of hits.
uint64_t CheckView(const sbr_svo* S, const sbr_view_data& V, double LodPixels, const char* What)
{
    SCOPED_TRACE(What);
    const size_t Px = size_t(V.Width) * V.Height;
    std::vector<uint8_t> Rgba(Px * 4), Rgba2(Px * 4);
    std::vector<float> Depth(Px), Depth2(Px);
    std::vector<sbr_tr_hit> Hits(Px), Hits2(Px);
    sbr_render_options O{};
    O.Shading = SBR_SHADING_DEPTH;
    O.LodPixels = LodPixels;
    O.Threads = 1;
    sbr_render_stats St{}, St2{};
    EXPECT_EQ(sbr::RenderImageCPU(S, &V, &O, Rgba.data(), Depth.data(), &St, true, Hits.data()), SBR_OK);
    O.Threads = 2;
    EXPECT_EQ(sbr::RenderImageCPU(S, &V, &O, Rgba2.data(), Depth2.data(), &St2, true, Hits2.data()), SBR_OK);
    EXPECT_EQ(0, std::memcmp(Depth.data(), Depth2.data(), Px * 4));
    EXPECT_EQ(0, std::memcmp(Rgba.data(), Rgba2.data(), Px * 4));
    EXPECT_EQ(St.Hits, St2.Hits);
    EXPECT_EQ(std::memcmp(&St.DepthMean, &St2.DepthMean, sizeof(double)), 0) << "stats depend on the thread count";

    const double VS = S->VoxelSize;
    uint64_t HitCount = 0, Bad = 0;
    for (uint32_t Y = 0; Y < V.Height; ++Y)
        for (uint32_t X = 0; X < V.Width; ++X)
        {
            const sbr_ray R = sbr_test::PixelRay(V, X, Y, LodPixels);
            sbr_ray_hit Ref{};
            EXPECT_EQ(SBR_CastRay(S, &R, &Ref), SBR_OK);
            const size_t I = size_t(Y) * V.Width + X;
            const sbr_tr_hit& H = Hits[I];
            bool Ok = bool(Ref.Hit) == H.Hit;
            if (Ok && H.Hit)
            {
                ++HitCount;
                const double Dist = H.T * VS;
                Ok = std::memcmp(&Dist, &Ref.Distance, sizeof Dist) == 0 && Ref.Cell.Min.X == H.CX && Ref.Cell.Min.Y == H.CY &&
                     Ref.Cell.Min.Z == H.CZ && Ref.Cell.Size == (int32_t(1) << H.Scale) && float(Ref.Distance) == Depth[I];
            }
            else if (Ok)
                Ok = std::isinf(Depth[I]);
            const sbr_tr_hit& H2 = Hits2[I];
            Ok = Ok && H.Hit == H2.Hit &&
                 (!H.Hit || (std::memcmp(&H.T, &H2.T, sizeof H.T) == 0 && H.Scale == H2.Scale && H.CX == H2.CX && H.CY == H2.CY &&
                             H.CZ == H2.CZ && H.ParentBlk == H2.ParentBlk && H.ParentSlot == H2.ParentSlot && H.Oct == H2.Oct &&
                             H.EntryMask == H2.EntryMask));
            if (!Ok && Bad++ < 5)
                ADD_FAILURE() << "pixel (" << X << ", " << Y << "): beam hit " << H.Hit << " t " << H.T * VS << " cell (" << H.CX
                              << ", " << H.CY << ", " << H.CZ << ") scale " << H.Scale << "; SBR_CastRay hit " << Ref.Hit
                              << " distance " << Ref.Distance << " cell (" << Ref.Cell.Min.X << ", " << Ref.Cell.Min.Y << ", "
                              << Ref.Cell.Min.Z << ") size " << Ref.Cell.Size;
        }
    EXPECT_EQ(Bad, 0u);
    EXPECT_EQ(HitCount, St.Hits);

    // Shading: the beam changes nothing but the start of the traversal.
    for (sbr_shading Mode : {SBR_SHADING_FULL, SBR_SHADING_NORMALS})
    {
        O.Shading = Mode;
        O.Shadows = Mode == SBR_SHADING_FULL;
        O.Threads = 2;
        EXPECT_EQ(sbr::RenderImageCPU(S, &V, &O, Rgba.data(), Depth.data(), &St, true, nullptr), SBR_OK);
        EXPECT_EQ(sbr::RenderImageCPU(S, &V, &O, Rgba2.data(), Depth2.data(), &St2, false, nullptr), SBR_OK);
        EXPECT_EQ(0, std::memcmp(Rgba.data(), Rgba2.data(), Px * 4)) << "shading " << int(Mode);
        EXPECT_EQ(0, std::memcmp(Depth.data(), Depth2.data(), Px * 4)) << "shading " << int(Mode);
        EXPECT_EQ(St.Rays, St2.Rays);
    }
    return HitCount;
}

const double kFov60 = 60.0 * kPi / 180.0;

TEST(RenderBeam, W4CamerasOnW2Shell)
{
    const sbr_svo* S = GetScenes().Shell.S;
    // The W4 cameras (the scene is the unit cube), small images of the same aspect.
    const Cam Far{{1.6, 1.2, -0.9}, {0.5, 0.5, 0.5}, {0, 1, 0}, 160, 90, kFov60};
    const Cam Close{{0.5, 0.62, -0.25}, {0.5, 0.5, 0.5}, {0, 1, 0}, 160, 90, kFov60};
    EXPECT_GT(CheckView(S, MakeView(Far), 0, "far"), 1000u);
    EXPECT_GT(CheckView(S, MakeView(Close), 0, "close"), 5000u);
    CheckView(S, MakeView(Close), 1.5, "close, LOD 1.5 px");
    CheckView(S, MakeView(Far), 4, "far, LOD 4 px");
    // Inside the shell, looking at its inner wall.
    CheckView(S, MakeView(Cam{{0.5, 0.5, 0.5}, {0.9, 0.6, 0.55}, {0, 1, 0}, 97, 61, kFov60}), 0, "inside the shell");
}

TEST(RenderBeam, NoiseScene)
{
    const Scenes& Sc = GetScenes();
    std::mt19937_64 Rng(7);
    std::uniform_real_distribution<double> U(-0.3, 1.3), In(0.02, 0.98);
    for (int I = 0; I < 12; ++I)
    {
        // Eyes outside the cube and inside it (in empty space, in the noise, in the solid block).
        const bool Inside = I % 2 == 1;
        sbr_dvec3 Eye = Inside ? sbr_dvec3{In(Rng), In(Rng), In(Rng)} : sbr_dvec3{U(Rng) * 2 - 0.8, 1.6, U(Rng) - 1.2};
        if (I == 3) Eye = sbr_dvec3{0.5, 0.35, 0.2}; // inside the solid block
        const sbr_dvec3 Target{In(Rng), In(Rng), In(Rng)};
        const Cam C{Eye, Target, {0, 1, 0}, 61 + 8 * uint32_t(I % 3), 37 + 3 * uint32_t(I % 4), kFov60 * (0.5 + 0.25 * (I % 4))};
        const std::string What = "noise camera " + std::to_string(I);
        CheckView(I % 4 == 2 ? Sc.NoiseAttr.S : Sc.Noise.S, MakeView(C), I % 3 == 0 ? 2.0 : 0.0, What.c_str());
    }
}

TEST(RenderBeam, AxisAlignedViewsAndVoxelEdges)
{
    const Scenes& Sc = GetScenes();
    const double V = 1.0 / 128; // the noise scene's voxel
    // Eyes on voxel corners and edges, views along the axes (odd image sizes: the middle row and
    // column of rays lie in voxel planes, and with an integer step of Sx some rays run along edges).
    const Cam Cams[] = {
        {{0.5, 0.5, -0.5}, {0.5, 0.5, 0.5}, {0, 1, 0}, 65, 65, kPi / 2},
        {{-0.25, 40 * V, 30 * V}, {1, 40 * V, 30 * V}, {0, 0, 1}, 33, 33, kPi / 2},
        {{64 * V, 1.5, 64 * V}, {64 * V, 0, 64 * V}, {1, 0, 0}, 41, 41, kPi / 2},
        {{20 * V, 20 * V, 20 * V}, {21 * V, 21 * V, 21 * V}, {0, 1, 0}, 31, 31, kPi / 2}, // a diagonal through corners
        {{0.5, 0.5, 1.5}, {0.5, 0.5, 0.5}, {0, 1, 0}, 129, 3, kPi / 3},
        {{100 * V, 70 * V, 90 * V}, {100 * V, 0, 90 * V}, {0, 0, 1}, 25, 25, kPi / 2}, // inside, looking down
    };
    int I = 0;
    for (const Cam& C : Cams)
    {
        const std::string What = "axis camera " + std::to_string(I++);
        CheckView(Sc.Noise.S, MakeView(C), 0, What.c_str());
    }
    const Cam Corner{{0.5, 0.5, -0.5}, {0.5, 0.5, 0.5}, {0, 1, 0}, 64, 64, kPi / 2};
    CheckView(GetScenes().Shell.S, MakeView(Corner), 0, "shell, axis-aligned");
}

TEST(RenderBeam, Terrain)
{
    const Scenes& Sc = GetScenes();
    const double V = 1.0 / 256;
    const Cam Cams[] = {
        {{0.1, 0.5, 0.1}, {0.6, 0.2, 0.7}, {0, 1, 0}, 120, 68, kFov60},     // overview
        {{0.3, 0.36, 0.4}, {0.9, 0.25, 0.5}, {0, 1, 0}, 100, 40, kFov60},   // grazing, near the ground
        {{-0.5, 0.3, 0.5}, {0.5, 0.25, 0.5}, {0, 1, 0}, 80, 45, kFov60},    // from outside the cube
        {{128 * V, 0.6, 128 * V}, {128 * V, 0, 128 * V}, {0, 0, 1}, 63, 63, kFov60}, // straight down
    };
    int I = 0;
    for (const Cam& C : Cams)
    {
        const std::string What = "terrain camera " + std::to_string(I);
        CheckView(Sc.Terrain.S, MakeView(C), I == 1 ? 1.0 : 0.0, What.c_str());
        ++I;
    }
}

TEST(RenderBeam, DeepSceneCloseToTheSurface)
{
    const Scenes& Sc = GetScenes();
    const sbr_svo* S = Sc.Deep.S;
    const double VS = S->VoxelSize;
    const sbr_dvec3 C = Sc.DeepP.Centre;
    const double R = Sc.DeepP.Radius;
    auto W = [&](double X, double Y, double Z) { return sbr_dvec3{X * VS, Y * VS, Z * VS}; };
    const Cam Cams[] = {
        // 3 voxels above the surface, looking at it and along it.
        {W(C.X, C.Y + R + 3, C.Z), W(C.X + 5, C.Y, C.Z + 2), {1, 0, 0}, 64, 48, kFov60},
        {W(C.X + 0.3, C.Y + R + 1.5, C.Z - 0.2), W(C.X + 40, C.Y + R - 4, C.Z + 3), {0, 1, 0}, 64, 48, kFov60},
        // 30 voxels off, the whole sphere in view; and from far away in the tree.
        {W(C.X - R - 30, C.Y + 7, C.Z - 11), W(C.X, C.Y, C.Z), {0, 1, 0}, 64, 48, kFov60},
        {W(C.X - 5000, C.Y + 3000, C.Z - 4000), W(C.X, C.Y, C.Z), {0, 1, 0}, 48, 48, 0.05},
        // On integer voxel coordinates, axis-aligned, grazing the top of the sphere.
        {W(C.X - R - 10, std::floor(C.Y + R - 1), std::floor(C.Z)), W(C.X, std::floor(C.Y + R - 1), std::floor(C.Z)),
         {0, 1, 0}, 33, 33, kFov60},
    };
    int I = 0;
    for (const Cam& Cm : Cams)
    {
        const std::string What = "deep camera " + std::to_string(I);
        EXPECT_GT(CheckView(S, MakeView(Cm), 0, What.c_str()), 0u) << What;
        if (I == 2) CheckView(S, MakeView(Cm), 2.0, "deep camera 2, LOD 2 px");
        ++I;
    }
}


// ---- shared start node (sbr_tr_cast_from) ------------------------------------------------------
// The chain of occupied non-leaf nodes from the root toward the point Q (voxel units), at most
// Levels below the root.
sbr_tr_start StartToward(const sbr_svo* S, const double Q[3], int Levels)
{
    const sbr_tr_buf Buf = sbr_tr_make_buf(S);
    const sbr_tr_scene Sc = sbr::TraversalScene(*S);
    sbr_tr_start St{};
    int32_t L[3] = {0, 0, 0};
    int32_t K = Sc.MaxDepth - 1;
    uint32_t Blk = Sc.RootBlk, Slot = Sc.RootSlot, P = sbr_tr_fetch_node(Buf, Blk, Slot);
    St.StackNode[K] = P; St.StackBlk[K] = Blk; St.StackSlot[K] = Slot;
    for (int Lv = 0; Lv < Levels && K > 0; ++Lv)
    {
        const int32_t Half = int32_t(1) << K;
        uint32_t Oct = 0;
        for (int A = 0; A < 3; ++A)
            if (Q[A] >= double(L[A] + Half)) Oct |= 1u << A;
        if (!(P >> SBR_NODE_OCCUPIED_SHIFT >> Oct & 1u) || (P >> Oct & 1u)) break;
        P = sbr_tr_child(Buf, P, Oct, Blk, Slot);
        for (int A = 0; A < 3; ++A) L[A] += (Oct >> A & 1u) ? Half : 0;
        K -= 1;
        St.StackNode[K] = P; St.StackBlk[K] = Blk; St.StackSlot[K] = Slot;
    }
    St.Scale = K;
    St.LX = L[0]; St.LY = L[1]; St.LZ = L[2];
    return St;
}

bool SameHit(const sbr_tr_hit& A, const sbr_tr_hit& B)
{
    return A.Hit == B.Hit && std::memcmp(&A.T, &B.T, sizeof A.T) == 0 && A.Scale == B.Scale && A.CX == B.CX && A.CY == B.CY &&
           A.CZ == B.CZ && A.ParentBlk == B.ParentBlk && A.ParentSlot == B.ParentSlot && A.Oct == B.Oct &&
           A.EntryMask == B.EntryMask;
}

// Random rays with a start t (below the first hit, beyond it, or exactly on a voxel plane), each
// traced from the start nodes on its own descent path at every depth and from start nodes off it
// (toward a nearby point, or somewhere else): the same hit as without a start node, bit for bit;
// and start nodes on the path do save the start descent's steps.
TEST(RenderBeam, SharedStartNode)
{
    const Scenes& Scs = GetScenes();
    const sbr_svo* List[] = {Scs.Shell.S, Scs.Noise.S, Scs.Terrain.S, Scs.Deep.S};
    std::mt19937_64 Rng(11);
    std::uniform_real_distribution<double> U(0, 1);
    for (const sbr_svo* S : List)
    {
        const sbr_tr_buf Buf = sbr_tr_make_buf(S);
        const sbr_tr_scene Sc = sbr::TraversalScene(*S);
        const double N = double(int64_t(1) << Sc.MaxDepth);
        const bool Deep = Sc.MaxDepth > 10;
        uint64_t DescentPlain = 0, DescentShared = 0, Bad = 0;
        for (int I = 0; I < 3000; ++I)
        {
            double O[3], D[3];
            for (int K = 0; K < 3; ++K)
            {
                O[K] = (I % 3 == 0 ? U(Rng) * 1.6 - 0.3 : U(Rng)) * N;
                if (I % 7 == 1) O[K] = std::floor(O[K]); // on voxel planes
                D[K] = U(Rng) * 2 - 1;
                if (I % 11 == 2 && K == I % 3) D[K] = 0; // axis-parallel
            }
            if (Deep)
                for (int K = 0; K < 3; ++K) // near the sphere
                    O[K] = (K == 0 ? Scs.DeepP.Centre.X : K == 1 ? Scs.DeepP.Centre.Y : Scs.DeepP.Centre.Z) + (U(Rng) * 2 - 1) * 90;
            const double L = std::sqrt(D[0] * D[0] + D[1] * D[1] + D[2] * D[2]);
            sbr_tr_ray R = sbr_tr_setup(Sc.MaxDepth, O[0], O[1], O[2], D[0] / L, D[1] / L, D[2] / L, SBR_TR_BIG, 0.0);
            sbr_tr_hit Full;
            sbr_tr_cast(Buf, Sc, R, Full);
            const double TEnd = Full.Hit ? Full.T : 2 * N;
            double TS = U(Rng) * TEnd;
            if (I % 5 == 3) TS = TEnd * (1 + U(Rng)); // no bound: beyond the hit
            if (I % 5 == 4)
            {
                // Exactly on a plane of the x axis, as the traversal computes its t.
                const double E = std::floor(R.OX + TS * R.DX + 0.5);
                if (R.DX != 0) TS = std::max(0.0, (E - R.OX) * R.IX);
            }
            R.TStart = TS;
            sbr_tr_hit Ref;
            gTrSteps[3] = 0;
            sbr_tr_cast(Buf, Sc, R, Ref);
            DescentPlain += gTrSteps[3];
            if (Full.Hit && TS < Full.T)
            {
                EXPECT_TRUE(SameHit(Full, Ref)) << "TStart below the hit changed it";
            }
            const double Q[3] = {R.OX + TS * R.DX, R.OY + TS * R.DY, R.OZ + TS * R.DZ};
            for (int Lv = 0; Lv <= Sc.MaxDepth; ++Lv)
            {
                sbr_tr_start St = StartToward(S, Q, Lv);
                sbr_tr_hit H;
                gTrSteps[3] = 0;
                sbr_tr_cast_from(Buf, Sc, R, St, H);
                if (Lv == Sc.MaxDepth) DescentShared += gTrSteps[3];
                if (!SameHit(H, Ref) && Bad++ < 5) ADD_FAILURE() << "ray " << I << ": start node " << Lv << " levels down";
            }
            // Off the path: toward a point a little or far away.
            for (int J = 0; J < 4; ++J)
            {
                const double Off = J < 2 ? 1e-9 * N : (J == 2 ? 1.0 : N * U(Rng));
                const double Q2[3] = {Q[0] + Off * (U(Rng) * 2 - 1), Q[1] + Off * (U(Rng) * 2 - 1), Q[2] + Off * (U(Rng) * 2 - 1)};
                sbr_tr_start St = StartToward(S, Q2, Sc.MaxDepth);
                sbr_tr_hit H;
                sbr_tr_cast_from(Buf, Sc, R, St, H);
                if (!SameHit(H, Ref) && Bad++ < 5) ADD_FAILURE() << "ray " << I << ": start node off the path (" << J << ")";
            }
        }
        EXPECT_EQ(Bad, 0u);
        // Start nodes on the path cut the start descent (most rays start in their node's cell).
        EXPECT_LT(DescentShared * 2, DescentPlain) << "plain " << DescentPlain << ", shared " << DescentShared;
    }
}

} // namespace
