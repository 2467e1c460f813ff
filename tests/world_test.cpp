// Streamed worlds (src/world): tiles against a dense evaluation of the generator's definition,
// coarse levels against their full tile's tree, height-field tiles against the sampler build, a random camera walk against the budget and the
// no-hole rule, edits across tile borders against a dense reference (before and after eviction),
// renders 2^40 voxels out against renders at the origin, and allocation failures in the workers.
#include "world_reference.h"
#include "world/world.h"
#include "core/scene.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <map>
#include <mutex>
#include <random>
#include <set>
#include <string>
#include <vector>

using namespace world_test;

namespace {

// Tiles whose nearest point lies within D voxels of the eye.
std::vector<sbr_lvec3> TilesWithin(const sbr_world_camera& C, double D, int64_t Layers)
{
    std::vector<sbr_lvec3> Out;
    const double E[3] = {double(C.Eye.Voxel.X) + C.Eye.Offset.X, double(C.Eye.Voxel.Y) + C.Eye.Offset.Y,
                         double(C.Eye.Voxel.Z) + C.Eye.Offset.Z};
    const int64_t R = int64_t(D / kSide) + 2;
    const int64_t TX = int64_t(std::floor(E[0] / kSide)), TZ = int64_t(std::floor(E[2] / kSide));
    for (int64_t Y = 0; Y < Layers; ++Y)
        for (int64_t Z = TZ - R; Z <= TZ + R; ++Z)
            for (int64_t X = TX - R; X <= TX + R; ++X)
            {
                const int64_t T[3] = {X, Y, Z};
                double S = 0;
                for (int K = 0; K < 3; ++K)
                {
                    const double Lo = double(T[K] * kSide) - E[K], Hi = Lo + kSide;
                    const double G = Lo > 0 ? Lo : (Hi < 0 ? -Hi : 0);
                    S += G * G;
                }
                if (std::sqrt(S) <= D) Out.push_back(sbr_lvec3{X, Y, Z});
            }
    return Out;
}

// Every voxel of a full-resolution tile scene against the terrain's definition.
void ExpectTileMatchesDefinition(const sbr_svo* S, sbr_lvec3 Tile)
{
    const int64_t X0 = Tile.X * kSide, Y0 = Tile.Y * kSide, Z0 = Tile.Z * kSide;
    std::vector<int64_t> H(size_t(kSide + 2) * size_t(kSide + 2));
    for (int64_t J = -1; J <= kSide; ++J)
        for (int64_t I = -1; I <= kSide; ++I) H[size_t(J + 1) * size_t(kSide + 2) + size_t(I + 1)] = Height(X0 + I, Z0 + J);
    auto HAt = [&](int64_t I, int64_t J) { return H[size_t(J + 1) * size_t(kSide + 2) + size_t(I + 1)]; };
    uint64_t Bad = 0;
    for (int64_t K = 0; K < kSide; ++K)
        for (int64_t J = 0; J < kSide; ++J)
            for (int64_t I = 0; I < kSide; ++I)
            {
                const int64_t Y = Y0 + J;
                sbr_voxel_info V{};
                ASSERT_EQ(SBR_QueryVoxel(S, sbr_ivec3{int32_t(I), int32_t(J), int32_t(K)}, &V), SBR_OK);
                const int64_t Hc = HAt(I, K);
                const bool Occ = Y >= 0 && Y < Hc;
                if (bool(V.Occupied) != Occ) { ++Bad; continue; }
                if (!Occ) continue;
                if (V.Colour != BandColour(Y)) ++Bad;
                auto O = [&](int64_t A, int64_t B, int64_t C) { return B >= 0 && B < HAt(A, C); };
                const bool Exp = !O(I, Y + 1, K) || !O(I - 1, Y, K) || !O(I + 1, Y, K) || !O(I, Y, K - 1) || !O(I, Y, K + 1);
                const sbrv3 N = Exp ? SBR_UnpackNormal(SBR_PackNormal(Gradient(X0 + I, Z0 + K))) : sbrv3{0, 1, 0};
                if (std::fabs(N.X - V.Normal.X) > 1e-3f || std::fabs(N.Y - V.Normal.Y) > 1e-3f ||
                    std::fabs(N.Z - V.Normal.Z) > 1e-3f)
                    ++Bad;
            }
    EXPECT_EQ(Bad, 0u) << "tile " << Tile.X << "," << Tile.Y << "," << Tile.Z;
}

// The depth (voxels from the eye) of the first voxel Occupied(X, Y, Z) holds along pixel (Px, Py)'s
// ray of camera C (the pinhole model SBR_LookAt documents), up to MaxT (INFINITY: none): a DDA
// that visits every voxel the ray crosses.
template <typename F>
double MarchPixel(const sbr_world_camera& C, uint32_t Px, uint32_t Py, double MaxT, F&& Occupied)
{
    const double E[3] = {double(C.Eye.Voxel.X) + C.Eye.Offset.X, double(C.Eye.Voxel.Y) + C.Eye.Offset.Y,
                         double(C.Eye.Voxel.Z) + C.Eye.Offset.Z};
    const double Tan = std::tan(C.View.FovY / 2), Wd = C.View.Width, Ht = C.View.Height;
    const double Sx = (2.0 * (Px + 0.5) / Wd - 1.0) * Tan * Wd / Ht, Sy = (1.0 - 2.0 * (Py + 0.5) / Ht) * Tan;
    double Dir[3] = {C.View.Forward.X + Sx * C.View.Right.X + Sy * C.View.Up.X,
                     C.View.Forward.Y + Sx * C.View.Right.Y + Sy * C.View.Up.Y,
                     C.View.Forward.Z + Sx * C.View.Right.Z + Sy * C.View.Up.Z};
    const double L = std::sqrt(Dir[0] * Dir[0] + Dir[1] * Dir[1] + Dir[2] * Dir[2]);
    for (double& V : Dir) V /= L;
    int64_t Cell[3];
    double Next[3], Delta[3];
    int Step[3];
    for (int K = 0; K < 3; ++K)
    {
        Cell[K] = int64_t(std::floor(E[K]));
        Step[K] = Dir[K] > 0 ? 1 : -1;
        Delta[K] = Dir[K] != 0 ? std::fabs(1 / Dir[K]) : INFINITY;
        Next[K] = Dir[K] > 0 ? (double(Cell[K] + 1) - E[K]) / Dir[K] : Dir[K] < 0 ? (double(Cell[K]) - E[K]) / Dir[K] : INFINITY;
    }
    double T = 0;
    while (T <= MaxT)
    {
        if (Occupied(Cell[0], Cell[1], Cell[2])) return T;
        const int K = Next[0] < Next[1] ? (Next[0] < Next[2] ? 0 : 2) : (Next[1] < Next[2] ? 1 : 2);
        T = Next[K];
        Next[K] += Delta[K];
        Cell[K] += Step[K];
    }
    return INFINITY;
}

} // namespace

TEST(World, FullTilesEqualTheTerrainDefinition)
{
    const sbr_world_camera C = CamAt(40, 120, 20);
    sbr_world_desc D = SmallDesc(C);
    sbr_world* W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK) << SBR_GetLastError();
    int Checked = 0;
    for (const sbr_world_tile& T : Tiles(W))
        if (T.Level == 0 && Checked < 6)
        {
            ExpectTileMatchesDefinition(T.Scene, T.Tile);
            ++Checked;
        }
    EXPECT_GE(Checked, 3);
    // The public query brings a coarse tile to full resolution and answers by the definition.
    for (int64_t X : {-300, 5, 700})
    {
        const int64_t Z = 2 * X + 3;
        const int64_t H = Height(X, Z);
        sbr_voxel_info V{};
        ASSERT_EQ(SBR_WorldQueryVoxel(W, sbr_lvec3{X, H - 1, Z}, &V), SBR_OK) << SBR_GetLastError();
        EXPECT_EQ(V.Occupied, 1u);
        EXPECT_EQ(V.Colour, BandColour(H - 1));
        ASSERT_EQ(SBR_WorldQueryVoxel(W, sbr_lvec3{X, H, Z}, &V), SBR_OK);
        EXPECT_EQ(V.Occupied, 0u);
    }
    sbr_voxel_info V{};
    EXPECT_EQ(SBR_WorldQueryVoxel(W, sbr_lvec3{0, 192, 0}, &V), SBR_ERROR_OUT_OF_RANGE);
    EXPECT_EQ(SBR_WorldQueryVoxel(W, sbr_lvec3{0, -1, 0}, &V), SBR_ERROR_OUT_OF_RANGE);
    SBR_DestroyWorld(W);
}

namespace {

// Every coarse tile the world holds (generated at its level directly) against its full tile from
// the generator, truncated at the coarse depth by an independent walk: node for node, record for
// record.
void ExpectCoarseTilesAreReductions(sbr_world_desc D, const sbr_world_camera& C, size_t MinLevels)
{
    sbr_world* W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK) << SBR_GetLastError();
    std::set<uint32_t> Levels;
    int Compared = 0;
    for (const sbr_world_tile& T : Tiles(W))
    {
        if (T.Level == 0) continue;
        Levels.insert(T.Level);
        sbr_svo* Full = nullptr;
        ASSERT_EQ(sbr::world::GenerateTile(*W, sbr::TileCoord{T.Tile.X, T.Tile.Y, T.Tile.Z}, 0, &Full, nullptr), SBR_OK);
        const uint32_t Depth = kT - T.Level;
        ASSERT_EQ(T.Scene->MaxDepth, Depth);
        EXPECT_EQ(T.Scene->VoxelSize, std::ldexp(1.0, int(T.Level)));
        const Octants A = OctantsOf(*T.Scene, Depth), B = OctantsOf(*Full, Depth);
        EXPECT_EQ(A.size(), B.size());
        EXPECT_TRUE(A == B) << "tile " << T.Tile.X << "," << T.Tile.Y << "," << T.Tile.Z << " level " << T.Level;
        EXPECT_EQ(T.Scene->RootAttr[0], Full->RootAttr[0]);
        EXPECT_EQ(T.Scene->RootAttr[1], Full->RootAttr[1]);
        EXPECT_EQ(SBR_ValidateScene(T.Scene), SBR_OK) << SBR_GetLastError();
        SBR_DestroyScene(Full);
        ++Compared;
    }
    EXPECT_GE(Levels.size(), MinLevels);
    EXPECT_GT(Compared, 10);
    SBR_DestroyWorld(W);
}

} // namespace

TEST(World, CoarseLevelsAreTheReductionOfTheirFullTile)
{
    const sbr_world_camera C = CamAt(0, 150, 0);
    sbr_world_desc D = SmallDesc(C);
    D.Lod.FullDetailDistance = 20; // coarse levels 1..3 within the view distance
    ExpectCoarseTilesAreReductions(D, C, 2);
}

namespace {

// A user generator with only a per-box shape sampler (no Children, no BeginTile): a wavy floor
// whose colour and normal vary voxel to voxel, so the coarse records are real means.
int64_t WavyHeight(int64_t X, int64_t Z) { return 60 + (X * 7 + Z * 3) % 23 + ((X / 5 + Z / 7) % 9); }
sbr_shape_class WavyShape(sbr_world_box B, const void*)
{
    int64_t Lo = INT64_MAX, Hi = INT64_MIN;
    for (int64_t Z = B.Min.Z; Z < B.Min.Z + B.Size; ++Z)
        for (int64_t X = B.Min.X; X < B.Min.X + B.Size; ++X)
        {
            const int64_t H = WavyHeight(X < 0 ? -X : X, Z < 0 ? -Z : Z);
            Lo = std::min(Lo, H);
            Hi = std::max(Hi, H);
        }
    if (B.Min.Y >= Hi || B.Min.Y + B.Size <= 0) return SBR_SHAPE_EMPTY;
    if (B.Min.Y >= 0 && B.Min.Y + B.Size <= Lo) return SBR_SHAPE_FULL;
    return SBR_SHAPE_PARTIAL;
}
sbrv3 WavyColour(sbr_world_box B, const void*)
{
    return sbrv3{float((B.Min.X & 15) / 15.0), float((B.Min.Y & 31) / 31.0), float((B.Min.Z & 7) / 7.0)};
}
sbrv3 WavyNormal(sbr_world_box B, const void*)
{
    return sbrv3{float(std::sin(0.3 * double(B.Min.X))), 1.0f, float(std::cos(0.2 * double(B.Min.Z + B.Min.Y)))};
}

} // namespace

TEST(World, DirectCoarseLevelsOfUserAndTerrainGeneratorsAreReductions)
{
    const sbr_world_camera C = CamAt(0, 150, 0);
    sbr_world_desc D = SmallDesc(C);
    D.Lod.FullDetailDistance = 20;
    D.Generator = sbr_world_generator{};
    D.Generator.Shape = WavyShape;
    D.Generator.Colour = WavyColour;
    D.Generator.Normal = WavyNormal;
    D.Generator.Name = "wavy";
    ExpectCoarseTilesAreReductions(D, C, 2);

    sbr_terrain_params P{};
    P.Seed = 5;
    P.BaseHeight = 90;
    P.Amplitude = 50;
    P.Wavelength = 200;
    D.Generator = SBR_TerrainWorldGenerator(&P);
    ExpectCoarseTilesAreReductions(D, C, 2);
}

namespace {

// The W8 terrain's samplers behind other function pointers: the world cannot tell it is the W8
// terrain, so its tiles come from the sampler build (the reference of the height-field build).
const sbr_world_generator& W8() { static const sbr_world_generator G = SBR_W8TerrainGenerator(); return G; }
sbr_shape_class HiddenW8Shape(sbr_world_box B, const void* U) { return W8().Shape(B, U); }

} // namespace

TEST(World, HeightFieldTilesEqualTheSamplerBuild)
{
    // Tiles of every layer (the floor, the band boundaries at 70 and 120, the tops), both signs of
    // x and z, at full resolution and at every coarse level, built from the W8 terrain's columns
    // and by the sampler build of the same samplers: node for node, record for record.
    for (uint32_t T : {kT, 8u})
    {
        const sbr_world_camera C = CamAt(0, 150, 0);
        sbr_world_desc D = SmallDesc(C);
        D.TileLog2 = T;
        D.TileLayers = T == kT ? 3 : 1;
        D.ViewDistance = 16;
        sbr_world* Columns = nullptr;
        ASSERT_EQ(SBR_CreateWorld(&D, &Columns), SBR_OK) << SBR_GetLastError();
        D.Generator.Shape = HiddenW8Shape;
        sbr_world* Sampled = nullptr;
        ASSERT_EQ(SBR_CreateWorld(&D, &Sampled), SBR_OK) << SBR_GetLastError();
        const int64_t Range = T == kT ? 2 : 0;
        int Compared = 0;
        for (int64_t Y = 0; Y < int64_t(D.TileLayers); ++Y)
            for (int64_t Z = -Range; Z <= Range; ++Z)
                for (int64_t X = -Range; X <= Range; X += 2)
                    for (int32_t Level = 0; Level < int32_t(T) - 1; Level += (T == kT ? 1 : 3))
                    {
                        const sbr::TileCoord Tile{X * 37, Y, Z * 101};
                        sbr_svo* A = nullptr;
                        sbr_svo* B = nullptr;
                        uint64_t VA = 0, VB = 0;
                        ASSERT_EQ(sbr::world::GenerateTile(*Columns, Tile, Level, &A, &VA), SBR_OK) << SBR_GetLastError();
                        ASSERT_EQ(sbr::world::GenerateTile(*Sampled, Tile, Level, &B, &VB), SBR_OK) << SBR_GetLastError();
                        const uint32_t Depth = T - uint32_t(Level);
                        const Octants OA = OctantsOf(*A, Depth), OB = OctantsOf(*B, Depth);
                        EXPECT_EQ(OA.size(), OB.size());
                        EXPECT_TRUE(OA == OB) << "tile " << Tile.X << "," << Tile.Y << "," << Tile.Z << " level " << Level;
                        EXPECT_EQ(A->RootAttr[0], B->RootAttr[0]);
                        EXPECT_EQ(A->RootAttr[1], B->RootAttr[1]);
                        EXPECT_EQ(VA, VB);
                        sbr_scene_stats SA{}, SB{};
                        SBR_GetSceneStats(A, &SA);
                        SBR_GetSceneStats(B, &SB);
                        EXPECT_EQ(SA.Voxels, SB.Voxels);
                        EXPECT_EQ(SA.Nodes, SB.Nodes);
                        EXPECT_EQ(SA.TotalBytes, SB.TotalBytes);
                        EXPECT_EQ(SBR_ValidateScene(A), SBR_OK) << SBR_GetLastError();
                        Compared += OA.empty() ? 0 : 1;
                        SBR_DestroyScene(A);
                        SBR_DestroyScene(B);
                    }
        EXPECT_GT(Compared, T == kT ? 40 : 2);
        SBR_DestroyWorld(Columns);
        SBR_DestroyWorld(Sampled);
    }
}

TEST(World, HeightFieldWorldsRenderAsSamplerWorlds)
{
    // The same settled world from the W8 terrain's columns and from its samplers: every pixel
    // and depth of the CPU render equal (full and coarse tiles in view).
    const sbr_world_camera C = CamAt(30, 150, -20);
    std::vector<uint8_t> Img[2];
    std::vector<float> Dep[2];
    for (int Run = 0; Run < 2; ++Run)
    {
        sbr_world_desc D = SmallDesc(C);
        if (Run) D.Generator.Shape = HiddenW8Shape;
        sbr_world* W = nullptr;
        ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
        ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK) << SBR_GetLastError();
        Img[Run].resize(96 * 64 * 4);
        Dep[Run].resize(96 * 64);
        sbr_render_options O{};
        O.LodPixels = 1;
        ASSERT_EQ(SBR_RenderWorldCPU(W, &C, &O, Img[Run].data(), Dep[Run].data(), nullptr), SBR_OK) << SBR_GetLastError();
        SBR_DestroyWorld(W);
    }
    size_t Ground = 0;
    for (float V : Dep[0]) Ground += std::isfinite(V) ? 1 : 0;
    EXPECT_GT(Ground, Dep[0].size() / 4);
    EXPECT_TRUE(Img[0] == Img[1]);
    EXPECT_EQ(std::memcmp(Dep[0].data(), Dep[1].data(), Dep[0].size() * sizeof(float)), 0);
}

TEST(World, ColumnNormalsAreTheScalarFormulas)
{
    // The height-field tables' packing (two at a time) against the public scalar calls, bit for
    // bit: random directions of every octant, axes, signed zeros, tiny and non-finite values.
    std::mt19937 Rng(7);
    std::uniform_real_distribution<float> U(-1.f, 1.f);
    std::vector<sbrv3> N;
    for (int I = 0; I < 20000; ++I) N.push_back(sbrv3{U(Rng), U(Rng), U(Rng)});
    const float Inf = INFINITY, Nan = NAN;
    for (sbrv3 V : {sbrv3{0, 0, 0}, sbrv3{-0.f, -0.f, -0.f}, sbrv3{1, 0, 0}, sbrv3{-1, 0, 0}, sbrv3{0, 0, -1},
                    sbrv3{-0.f, 0, -1}, sbrv3{0, -0.f, -1}, sbrv3{1e-30f, -1e-30f, -1e-30f}, sbrv3{Inf, 0, 0},
                    sbrv3{Nan, 1, 0}, sbrv3{0.5f, 0.5f, -0.f}, sbrv3{3, -4, 5}})
        N.push_back(V);
    N.push_back(sbrv3{0, 1, 0}); // an odd count: the last one alone
    std::vector<sbr::build::ColumnLeaf> C(N.size());
    sbr::build::PackColumnNormals(N.data(), N.size(), C.data());
    size_t Bad = 0;
    for (size_t I = 0; I < N.size(); ++I)
    {
        const uint32_t P = SBR_PackNormal(N[I]);
        const sbrv3 V = SBR_UnpackNormal(P);
        if (C[I].Packed != P || std::memcmp(&C[I].Value, &V, sizeof V) != 0) ++Bad;
    }
    EXPECT_EQ(Bad, 0u);

    // The gradient normals (two at a time) against the formula (-dx, 1, -dz) / sqrt(dx^2 + 1 + dz^2).
    std::uniform_real_distribution<double> G(-3.0, 3.0);
    std::vector<double> Dx, Dz;
    for (int I = 0; I < 10001; ++I)
    {
        Dx.push_back(I % 97 == 0 ? 0.0 : G(Rng));
        Dz.push_back(I % 89 == 0 ? -0.0 : G(Rng));
    }
    std::vector<sbrv3> Out(Dx.size());
    sbr::build::GradientNormals(Dx.data(), Dz.data(), Dx.size(), Out.data());
    Bad = 0;
    for (size_t I = 0; I < Dx.size(); ++I)
    {
        const double L = std::sqrt(Dx[I] * Dx[I] + 1.0 + Dz[I] * Dz[I]);
        const sbrv3 V{float(-Dx[I] / L), float(1.0 / L), float(-Dz[I] / L)};
        if (std::memcmp(&Out[I], &V, sizeof V) != 0) ++Bad;
    }
    EXPECT_EQ(Bad, 0u);
}

namespace {

// An allocator that keeps every live allocation's size: each free must give back the size its
// allocation asked for (a block's storage is sized by its capacity), and nothing may be left.
struct TrackingAllocator
{
    std::mutex Lock;
    std::map<void*, size_t> Live;
    uint64_t LiveBytes = 0, Mismatches = 0;
    static void* Alloc(size_t Size, size_t Align, void* U)
    {
        auto& T = *static_cast<TrackingAllocator*>(U);
        // aligned_alloc wants a power-of-two alignment of at least a pointer and a size that is a
        // multiple of it.
        const size_t A = std::max<size_t>(Align, sizeof(void*));
        void* P = std::aligned_alloc(A, (std::max<size_t>(Size, 1) + A - 1) / A * A);
        if (!P) return nullptr;
        std::lock_guard<std::mutex> G(T.Lock);
        T.Live[P] = Size;
        T.LiveBytes += Size;
        return P;
    }
    static void Free(void* P, size_t Size, void* U)
    {
        if (!P) return;
        auto& T = *static_cast<TrackingAllocator*>(U);
        {
            std::lock_guard<std::mutex> G(T.Lock);
            auto It = T.Live.find(P);
            if (It == T.Live.end() || It->second != Size) ++T.Mismatches;
            if (It != T.Live.end())
            {
                T.LiveBytes -= It->second;
                T.Live.erase(It);
            }
        }
        std::free(P);
    }
    sbr_allocator Hooks() { return sbr_allocator{Alloc, Free, this}; }
};

} // namespace

TEST(World, RandomCameraWalkKeepsBudgetAndLeavesNoHole)
{
    sbr_world_camera C = CamAt(0, 150, 0);
    sbr_world_desc D = SmallDesc(C);
    D.BudgetBytes = uint64_t(48) << 20;
    TrackingAllocator Track;
    D.Allocator = Track.Hooks();
    sbr_world* W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    std::mt19937_64 Rng(21);
    // Tiles whose nodes fill a part of a block hold a block sized to them (the allocator then sees
    // every one freed with its own size), and the world's count of its bytes covers every tile's.
    uint64_t SizedTiles = 0;
    for (int Step = 0; Step < 60; ++Step)
    {
        const bool Jump = Rng() % 10 == 0;
        const int64_t R = Jump ? 2000 : 40;
        C.Eye.Voxel.X += int64_t(Rng() % uint64_t(2 * R + 1)) - R;
        C.Eye.Voxel.Z += int64_t(Rng() % uint64_t(2 * R + 1)) - R;
        C.Eye.Voxel.Y = 100 + int64_t(Rng() % 100);
        C.Eye.Offset = sbr_dvec3{double(Rng() % 1000) / 1000, 0.5, double(Rng() % 1000) / 1000};
        ASSERT_EQ(SBR_UpdateWorld(W, &C), SBR_OK) << SBR_GetLastError();
        sbr_world_stats St{};
        ASSERT_EQ(SBR_GetWorldStats(W, &St), SBR_OK);
        ASSERT_LE(St.ResidentBytesMax, D.BudgetBytes);
        std::set<std::tuple<int64_t, int64_t, int64_t>> Present;
        uint64_t TileBytes = 0;
        // The statistics' resident counts against the listing of the resident tiles.
        uint64_t PerLevel[21] = {}, Listed = 0;
        for (const sbr_world_tile& T : Tiles(W))
        {
            ++PerLevel[std::min<uint32_t>(T.Level, 20)];
            ++Listed;
            Present.insert({T.Tile.X, T.Tile.Y, T.Tile.Z});
            sbr_scene_stats SS{};
            ASSERT_EQ(SBR_GetSceneStats(T.Scene, &SS), SBR_OK);
            TileBytes += SS.TotalBytes;
            const sbr::Block& Last = *T.Scene->Blocks.back();
            ASSERT_GE(Last.Capacity, Last.NextFreeSlot);
            ASSERT_EQ(Last.Capacity % 8, 0u);
            SizedTiles += Last.Capacity <= sbr::kEntriesPerBlock / 2;
        }
        EXPECT_LE(TileBytes, St.ResidentBytes) << "step " << Step;
        ASSERT_EQ(St.TilesResident, Listed) << "step " << Step;
        for (int L = 0; L <= 20; ++L) ASSERT_EQ(St.TilesPerLevel[L], PerLevel[L]) << "step " << Step << ", level " << L;
        for (const sbr_lvec3& T : TilesWithin(C, D.ViewDistance, 3))
            ASSERT_TRUE(Present.count({T.X, T.Y, T.Z})) << "step " << Step << ": tile " << T.X << "," << T.Y << "," << T.Z
                                                        << " within the view distance is absent";
    }
    sbr_world_stats St{};
    SBR_GetWorldStats(W, &St);
    EXPECT_GT(St.TilesEvicted, 0u);
    EXPECT_LE(St.ResidentBytesMax, D.BudgetBytes);
    EXPECT_GT(SizedTiles, 0u);
    SBR_DestroyWorld(W);
    EXPECT_EQ(Track.Mismatches, 0u) << "frees that gave back another size than their allocation's";
    EXPECT_EQ(Track.LiveBytes, 0u);
}

TEST(World, CreationFailsClearlyWhenTheCoarsestRingDoesNotFit)
{
    const sbr_world_camera C = CamAt(0, 150, 0);
    sbr_world_desc D = SmallDesc(C);
    D.BudgetBytes = 1 << 20;
    sbr_world* W = nullptr;
    EXPECT_EQ(SBR_CreateWorld(&D, &W), SBR_ERROR_OUT_OF_MEMORY);
    EXPECT_EQ(W, nullptr);
    EXPECT_NE(std::string(SBR_GetLastError()).find("budget"), std::string::npos) << SBR_GetLastError();
}

TEST(World, BadDescriptionsAreRefused)
{
    const sbr_world_camera C = CamAt(0, 150, 0);
    sbr_world* W = nullptr;
    EXPECT_EQ(SBR_CreateWorld(nullptr, &W), SBR_ERROR_NULL_POINTER);
    sbr_world_desc D = SmallDesc(C);
    EXPECT_EQ(SBR_CreateWorld(&D, nullptr), SBR_ERROR_NULL_POINTER);
    D.TileLog2 = 3;
    EXPECT_EQ(SBR_CreateWorld(&D, &W), SBR_ERROR_INVALID_ARGUMENT);
    D = SmallDesc(C);
    D.Generator.Shape = nullptr;
    EXPECT_EQ(SBR_CreateWorld(&D, &W), SBR_ERROR_NULL_POINTER);
    D = SmallDesc(C);
    D.ViewDistance = -1;
    EXPECT_EQ(SBR_CreateWorld(&D, &W), SBR_ERROR_INVALID_ARGUMENT);
    D = SmallDesc(C);
    D.Lod.CoarsestLevel = kT;
    EXPECT_EQ(SBR_CreateWorld(&D, &W), SBR_ERROR_INVALID_ARGUMENT);
    D = SmallDesc(C);
    D.Lod.ViewLevels = 17;
    EXPECT_EQ(SBR_CreateWorld(&D, &W), SBR_ERROR_INVALID_ARGUMENT);
    D = SmallDesc(C);
    D.Camera.Eye.Offset.X = NAN;
    EXPECT_EQ(SBR_CreateWorld(&D, &W), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(W, nullptr);
    EXPECT_EQ(SBR_UpdateWorld(nullptr, &C), SBR_ERROR_NULL_POINTER);
}

TEST(World, EditsAcrossTileBordersMatchADenseReferenceBeforeAndAfterEviction)
{
    sbr_world_camera C = CamAt(64, 150, 64);
    sbr_world_desc D = SmallDesc(C);
    sbr_world* W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    // A box around the corner where four tiles (and two layers) meet; the ground there is at
    // about y = 115.
    EditReference Ref(30, 50, 30, 96);
    const uint32_t Red = SBR_PackColour(sbrv3{1, 0, 0});
    // Remove a sphere centred on the tile corner (64, 64, 64), under ground: eight tiles.
    sbr_world_brush B{};
    B.Anchor = sbr_lvec3{64, 64, 64};
    B.Brush.Shape = SBR_BRUSH_SPHERE;
    B.Brush.Op = SBR_BRUSH_REMOVE;
    B.Brush.Centre = sbr_dvec3{0.25, 0, -0.5};
    B.Brush.Radius = 12;
    uint64_t Changed = 0;
    ASSERT_EQ(SBR_WorldApplyBrush(W, &B, &Changed), SBR_OK) << SBR_GetLastError();
    Ref.Sphere(64.25, 64, 63.5, 12, false, 0);
    EXPECT_GT(Changed, 7000u);
    // And one at the surface, across four tiles.
    B.Anchor = sbr_lvec3{64, 115, 64};
    B.Brush.Centre = sbr_dvec3{0, 0, 0};
    B.Brush.Radius = 10;
    ASSERT_EQ(SBR_WorldApplyBrush(W, &B, &Changed), SBR_OK) << SBR_GetLastError();
    Ref.Sphere(64, 115, 64, 10, false, 0);
    EXPECT_GT(Changed, 1000u);
    // Add a red sphere across the same borders, higher up.
    B.Anchor = sbr_lvec3{60, 140, 62};
    B.Brush.Op = SBR_BRUSH_ADD;
    B.Brush.Centre = sbr_dvec3{4.5, 0, 2};
    B.Brush.Radius = 6;
    B.Brush.Colour = Red;
    ASSERT_EQ(SBR_WorldApplyBrush(W, &B, nullptr), SBR_OK) << SBR_GetLastError();
    Ref.Sphere(64.5, 140, 64, 6, true, Red);
    // Single voxels on both sides of a border, and a batch across four tiles.
    const uint32_t Blue = SBR_PackColour(sbrv3{0, 0, 1});
    sbr_voxel_attr A{Blue, {0, 0, 0}};
    ASSERT_EQ(SBR_WorldInsertVoxel(W, sbr_lvec3{63, 145, 70}, &A), SBR_OK);
    ASSERT_EQ(SBR_WorldInsertVoxel(W, sbr_lvec3{64, 145, 70}, &A), SBR_OK);
    Ref.Set(63, 145, 70, true, Blue);
    Ref.Set(64, 145, 70, true, Blue);
    const int64_t HD = Height(66, 50);
    ASSERT_EQ(SBR_WorldDeleteVoxel(W, sbr_lvec3{66, HD - 1, 50}), SBR_OK);
    Ref.Set(66, HD - 1, 50, false, 0);
    std::vector<sbr_lvec3> Batch = {{62, 130, 62}, {65, 130, 62}, {62, 130, 66}, {65, 130, 66}, {62, 130, 62}};
    std::vector<uint32_t> BatchCol = {Blue, Red, Blue, Red, Red};
    sbr_voxel_values Val{};
    Val.Colours = BatchCol.data();
    sbr_batch_result BR{};
    ASSERT_EQ(SBR_WorldInsertVoxels(W, Batch.data(), Batch.size(), &Val, nullptr, &BR), SBR_OK) << SBR_GetLastError();
    for (size_t I = 0; I < Batch.size(); ++I) Ref.Set(Batch[I].X, Batch[I].Y, Batch[I].Z, true, BatchCol[I]);
    EXPECT_EQ(BR.VoxelsChanged, 4u);
    // A batch with one bad entry changes nothing.
    std::vector<sbr_lvec3> Bad = {{50, 130, 50}, {50, 9999, 50}};
    EXPECT_EQ(SBR_WorldDeleteVoxels(W, Bad.data(), Bad.size(), nullptr, nullptr), SBR_ERROR_OUT_OF_RANGE);
    EXPECT_EQ(Ref.Mismatches(W), 0u);
    // The edited tiles were built with a sized last block; their edits gave them full ones.
    for (const sbr_world_tile& T : Tiles(W))
    {
        if (!T.Dirty) continue;
        for (const sbr::Block* Blk : T.Scene->Blocks) EXPECT_EQ(Blk->Capacity, sbr::kEntriesPerBlock);
    }

    sbr_world_stats St{};
    SBR_GetWorldStats(W, &St);
    EXPECT_GE(St.DirtyTiles, 8u);
    size_t NC = 0;
    ASSERT_EQ(SBR_TakeWorldChanges(W, nullptr, 0, &NC), SBR_OK);
    std::vector<sbr_world_change> Ch(NC);
    ASSERT_EQ(SBR_TakeWorldChanges(W, Ch.data(), Ch.size(), &NC), SBR_OK);
    size_t Edited = 0;
    for (const sbr_world_change& E : Ch) Edited += E.Kind == SBR_WORLD_TILE_EDITED;
    EXPECT_GT(Edited, 0u);

    // Fly far away (the clean tiles go; the edited ones stay, there is no store) and back.
    sbr_world_camera Far = CamAt(5000, 150, 5000);
    ASSERT_EQ(SBR_SettleWorld(W, &Far), SBR_OK);
    SBR_GetWorldStats(W, &St);
    EXPECT_GT(St.TilesEvicted, 0u);
    EXPECT_EQ(Ref.Mismatches(W), 0u);
    ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK);
    EXPECT_EQ(Ref.Mismatches(W), 0u);
    EXPECT_EQ(SBR_SaveWorld(W), SBR_ERROR_UNSUPPORTED);
    SBR_DestroyWorld(W);
}

// The renderer's stop rule against a march of the terrain's definition: a tile at the level the
// policy wants is drawn down to its leaves, so each pixel's depth is where its ray enters the first
// occupied cell of its tile's level (a cell of 2^L voxels is occupied when some column under it
// rises above its floor), found by a unit-voxel DDA over the height field.
TEST(World, RenderedTilesAtTheirLevelStopAtTheirLeaves)
{
    const sbr_world_camera C = Camera(sbr_lvec3{5, 175, -9}, sbr_dvec3{0.3, 0.6, 0.2}, sbr_dvec3{1, -0.3, 0.25}, 96, 64);
    sbr_world_desc D = SmallDesc(C);
    // The default distance policy: voxels of half a pixel at the reach of level 0 (110.9 voxels
    // here), where a traversal cut at one pixel would stop on cells above them; by distance
    // alone, so that tiles in view are coarse too.
    D.Lod.FullDetailDistance = 0;
    D.Lod.ViewLevels = SBR_WORLD_VIEW_LEVELS_NONE;
    sbr_world* W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK);
    std::map<std::tuple<int64_t, int64_t, int64_t>, uint32_t> Level;
    std::set<uint32_t> Levels;
    for (const sbr_world_tile& T : Tiles(W))
    {
        Level[{T.Tile.X, T.Tile.Y, T.Tile.Z}] = T.Level;
        Levels.insert(T.Level);
    }
    ASSERT_GE(Levels.size(), 2u);
    std::vector<uint8_t> Img(96 * 64 * 4);
    std::vector<float> Dep(96 * 64);
    sbr_render_options O{};
    O.LodPixels = 1;
    ASSERT_EQ(SBR_RenderWorldCPU(W, &C, &O, Img.data(), Dep.data(), nullptr), SBR_OK) << SBR_GetLastError();

    std::map<std::tuple<uint32_t, int64_t, int64_t>, int64_t> MaxH; // (level, cell x, cell z)
    auto FloorDiv = [](int64_t A, int64_t B) { return A / B - ((A % B != 0) && ((A < 0) != (B < 0))); };
    auto Occupied = [&](int64_t X, int64_t Y, int64_t Z) {
        if (Y < 0 || Y >= 3 * kSide) return false;
        auto It = Level.find({FloorDiv(X, kSide), FloorDiv(Y, kSide), FloorDiv(Z, kSide)});
        if (It == Level.end()) return false;
        const int64_t S = int64_t(1) << It->second;
        const int64_t CX = FloorDiv(X, S), CZ = FloorDiv(Z, S), Y0 = FloorDiv(Y, S) * S;
        auto M = MaxH.find({It->second, CX, CZ});
        if (M == MaxH.end())
        {
            int64_t H = INT64_MIN;
            for (int64_t J = 0; J < S; ++J)
                for (int64_t I = 0; I < S; ++I) H = std::max(H, Height(CX * S + I, CZ * S + J));
            M = MaxH.emplace(std::make_tuple(It->second, CX, CZ), H).first;
        }
        return M->second > Y0;
    };
    uint64_t Compared = 0, Equal = 0, SubPixel = 0;
    for (uint32_t Py = 0; Py < 64; ++Py)
        for (uint32_t Px = 0; Px < 96; ++Px)
        {
            const double Ref = MarchPixel(C, Px, Py, D.ViewDistance, Occupied);
            if (Ref > D.ViewDistance - 8) continue; // the far cut: either side may end there
            ++Compared;
            const double Got = Dep[size_t(Py) * 96 + Px];
            if (std::fabs(Got - Ref) <= 1e-3 * (1 + Ref)) ++Equal;
            if (Ref > 60) ++SubPixel; // where a voxel covers less than a pixel
        }
    EXPECT_GT(Compared, 96u * 64u / 3);
    EXPECT_GT(SubPixel, Compared / 4);
    EXPECT_GE(double(Equal), 0.995 * double(Compared)) << Equal << " of " << Compared << " pixels";
    SBR_DestroyWorld(W);
}

// The view-dependent policy against the formula's height field (a voxel DDA of h(x, z), not the
// world's tiles): with the default ViewLevels, tiles in view are finer than their distance asks
// and tiles out of view coarser, and the frame's depths come closer to the height field's
// (W8's detail: within max(2, 3 x footprint) voxels) than by distance alone, within the budget.
TEST(World, TilesInViewAreFinerAndShowTheHeightFieldCloser)
{
    const sbr_world_camera C = Camera(sbr_lvec3{5, 175, -9}, sbr_dvec3{0.3, 0.6, 0.2}, sbr_dvec3{1, -0.3, 0.25}, 96, 64);
    const auto Occupied = [](int64_t X, int64_t Y, int64_t Z) { return Y >= 0 && Y < Height(X, Z); };
    const double Tan = std::tan(C.View.FovY / 2), PixelAngle = 2 * Tan / 64;
    double Detail[2] = {0, 0};
    uint64_t Exact[2] = {0, 0}, Compared[2] = {0, 0};
    for (int Run = 0; Run < 2; ++Run)
    {
        sbr_world_desc D = SmallDesc(C);
        D.Lod.ViewLevels = Run ? SBR_WORLD_VIEW_LEVELS_NONE : 0;
        sbr_world* W = nullptr;
        ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
        ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK);
        sbr_world_stats St{};
        ASSERT_EQ(SBR_GetWorldStats(W, &St), SBR_OK);
        EXPECT_LE(St.ResidentBytesMax, D.BudgetBytes);
        // Levels against the distance rule (the finest k whose reach 48 x 2^k covers the tile's
        // nearest point): by distance alone every tile in range equals it; with ViewLevels some
        // are finer (in view) and some coarser (behind the eye).
        uint64_t Finer = 0, Coarser = 0;
        const double E[3] = {double(C.Eye.Voxel.X) + C.Eye.Offset.X, double(C.Eye.Voxel.Y) + C.Eye.Offset.Y,
                             double(C.Eye.Voxel.Z) + C.Eye.Offset.Z};
        for (const sbr_world_tile& T : Tiles(W))
        {
            const int64_t K3[3] = {T.Tile.X, T.Tile.Y, T.Tile.Z};
            double S = 0;
            for (int K = 0; K < 3; ++K)
            {
                const double Lo = double(K3[K] * kSide) - E[K], Hi = Lo + kSide;
                const double G = Lo > 0 ? Lo : (Hi < 0 ? -Hi : 0);
                S += G * G;
            }
            if (std::sqrt(S) > D.ViewDistance) continue;
            uint32_t ByDistance = 0;
            while (ByDistance < St.CoarsestLevel && std::sqrt(S) > 48.0 * std::ldexp(1.0, int(ByDistance))) ++ByDistance;
            Finer += T.Level < ByDistance;
            Coarser += T.Level > ByDistance;
        }
        if (Run)
            EXPECT_EQ(Finer + Coarser, 0u);
        else
        {
            EXPECT_GT(Finer, 0u);
            EXPECT_GT(Coarser, 0u);
        }
        std::vector<uint8_t> Img(96 * 64 * 4);
        std::vector<float> Dep(96 * 64);
        sbr_render_options O{};
        O.LodPixels = 1;
        ASSERT_EQ(SBR_RenderWorldCPU(W, &C, &O, Img.data(), Dep.data(), nullptr), SBR_OK) << SBR_GetLastError();
        uint64_t Close = 0;
        for (uint32_t Py = 0; Py < 64; ++Py)
            for (uint32_t Px = 0; Px < 96; ++Px)
            {
                const double Ref = MarchPixel(C, Px, Py, D.ViewDistance, Occupied);
                if (Ref > D.ViewDistance - 8) continue; // the far cut: either side may end there
                ++Compared[Run];
                const double Got = Dep[size_t(Py) * 96 + Px];
                Close += std::fabs(Got - Ref) <= std::max(2.0, 3 * PixelAngle * Ref);
                Exact[Run] += std::fabs(Got - Ref) <= 1e-3 * (1 + Ref);
            }
        ASSERT_GT(Compared[Run], 96u * 64u / 3);
        Detail[Run] = double(Close) / double(Compared[Run]);
        SBR_DestroyWorld(W);
    }
    // Everything this camera sees lies within level 0's reach once two levels finer: the frame
    // is the height field's, pixel for pixel.
    EXPECT_GE(double(Exact[0]), 0.995 * double(Compared[0])) << Exact[0] << " of " << Compared[0];
    EXPECT_GE(Detail[0], 0.99);
    EXPECT_GT(Detail[0], Detail[1]);
    EXPECT_LT(Exact[1], Exact[0]);
}

TEST(World, RendersFarOutEqualRendersAtTheOrigin)
{
    const int64_t Far = int64_t(1) << 40; // a multiple of the terrain's period
    std::vector<uint8_t> Img[2];
    std::vector<float> Dep[2];
    for (int Run = 0; Run < 2; ++Run)
    {
        const int64_t X0 = Run ? Far : 0;
        sbr_world_camera C = Camera(sbr_lvec3{X0 + 10, 170, X0 - 7}, sbr_dvec3{0.3, 0.25, 0.5}, sbr_dvec3{1, -0.35, 0.2}, 96, 64);
        sbr_world_desc D = SmallDesc(C);
        sbr_world* W = nullptr;
        ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
        ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK);
        Img[Run].resize(96 * 64 * 4);
        Dep[Run].resize(96 * 64);
        sbr_render_options O{};
        O.LodPixels = 1;
        sbr_render_stats RS{};
        ASSERT_EQ(SBR_RenderWorldCPU(W, &C, &O, Img[Run].data(), Dep[Run].data(), &RS), SBR_OK) << SBR_GetLastError();
        EXPECT_GT(RS.Hits, 96u * 64u / 4);
        // The world's ray agrees with the frame's centre pixel.
        sbr_world_ray R{};
        R.Origin = C.Eye;
        R.Dir = C.View.Forward;
        sbr_world_hit H{};
        ASSERT_EQ(SBR_WorldCastRay(W, &R, &H), SBR_OK);
        EXPECT_EQ(H.Hit, 1u);
        EXPECT_GE(H.Voxel.Y, 0);
        EXPECT_LT(H.Voxel.Y, Height(H.Voxel.X, H.Voxel.Z) + 1);
        uint32_t Found = 0;
        sbr_lvec3 Leaf{}, Free{};
        ASSERT_EQ(SBR_WorldNearestLeafSlot(W, C.Eye, C.View.Forward, &Found, &Leaf), SBR_OK);
        EXPECT_EQ(Found, 1u);
        ASSERT_EQ(SBR_WorldNearestFreeSlot(W, C.Eye, C.View.Forward, &Found, &Free), SBR_OK);
        EXPECT_EQ(Found, 1u);
        EXPECT_EQ(std::llabs(Free.X - Leaf.X) + std::llabs(Free.Y - Leaf.Y) + std::llabs(Free.Z - Leaf.Z) > 0, true);
        SBR_DestroyWorld(W);
    }
    EXPECT_TRUE(Img[0] == Img[1]);
    EXPECT_EQ(std::memcmp(Dep[0].data(), Dep[1].data(), Dep[0].size() * sizeof(float)), 0);
}

namespace {

// An allocator that fails a fraction of allocations while armed (any thread).
struct Flaky
{
    std::atomic<bool> Armed{false};
    std::atomic<uint64_t> Count{0}, Failed{0};
    static void* Alloc(size_t Size, size_t Align, void* U)
    {
        auto* F = static_cast<Flaky*>(U);
        const uint64_t N = F->Count.fetch_add(1);
        if (F->Armed && (N * 0x9E3779B97F4A7C15ull >> 58) == 0) // about one in 64
        {
            F->Failed.fetch_add(1);
            return nullptr;
        }
        return Align <= alignof(std::max_align_t) ? std::malloc(Size) : std::aligned_alloc(Align, (Size + Align - 1) / Align * Align);
    }
    static void Free(void* P, size_t, void*) { std::free(P); }
};

} // namespace

TEST(World, AllocationFailuresInWorkersAreRetried)
{
    Flaky F;
    sbr_world_camera C = CamAt(0, 150, 0);
    sbr_world_desc D = SmallDesc(C);
    D.Allocator = sbr_allocator{&Flaky::Alloc, &Flaky::Free, &F};
    sbr_world* W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    F.Armed = true;
    for (int Step = 0; Step < 30; ++Step)
    {
        C.Eye.Voxel.X += 37;
        C.Eye.Voxel.Z -= 11;
        const sbr_result R = SBR_UpdateWorld(W, &C);
        EXPECT_TRUE(R == SBR_OK || R == SBR_ERROR_OUT_OF_MEMORY) << SBR_ResultString(R);
    }
    F.Armed = false;
    ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK) << SBR_GetLastError();
    EXPECT_GT(F.Failed.load(), 0u);
    sbr_world_stats St{};
    SBR_GetWorldStats(W, &St);
    EXPECT_GT(St.BuildRetries, 0u);
    std::set<std::tuple<int64_t, int64_t, int64_t>> Present;
    const auto All = Tiles(W);
    for (const sbr_world_tile& T : All) Present.insert({T.Tile.X, T.Tile.Y, T.Tile.Z});
    for (const sbr_lvec3& T : TilesWithin(C, D.ViewDistance, 3)) EXPECT_TRUE(Present.count({T.X, T.Y, T.Z}));
    for (const sbr_world_tile& T : All)
        if (T.Level == 0)
        {
            ExpectTileMatchesDefinition(T.Scene, T.Tile);
            break;
        }
    SBR_DestroyWorld(W);
}
