// Ray casting, slot queries and CPU rendering, checked against an independent reference: a dense
// voxel grid evaluated straight from each sampler's definition, marched with Amanatides & Woo.
#include "sabre/sabre.h"

#include <gtest/gtest.h>

#include "test_scenes.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <random>
#include <string>
#include <vector>
#include <unistd.h>

namespace {

using sbr_test::Hash;
using sbr_test::HashColour;
using sbr_test::HashNormal;
using sbr_test::SceneHandle;

constexpr double kInf = std::numeric_limits<double>::infinity();

// ---- scenes ------------------------------------------------------------------------------------

// Random noise plus a solid block (its aligned 16-cubes become coarse leaves).
constexpr int kNoiseN = 128;
const int kBlockMin[3] = {64, 32, 16};
const int kBlockMax[3] = {96, 64, 48};

bool InBlock(int X, int Y, int Z)
{
    return X >= kBlockMin[0] && X < kBlockMax[0] && Y >= kBlockMin[1] && Y < kBlockMax[1] && Z >= kBlockMin[2] &&
           Z < kBlockMax[2];
}

// The definition the reference grid is evaluated from.
bool NoiseOccupied(int X, int Y, int Z) { return InBlock(X, Y, Z) || Hash(X, Y, Z) % 1000 < 8; }

sbr_shape_class NoiseShape(sbr_box B, const sbr_svo*, const void*)
{
    bool Inside = true;
    const int Mn[3] = {B.Min.X, B.Min.Y, B.Min.Z};
    for (int K = 0; K < 3; ++K) Inside = Inside && Mn[K] >= kBlockMin[K] && Mn[K] + B.Size <= kBlockMax[K];
    if (Inside) return SBR_SHAPE_FULL;
    if (B.Size == 1) return NoiseOccupied(B.Min.X, B.Min.Y, B.Min.Z) ? SBR_SHAPE_PARTIAL : SBR_SHAPE_EMPTY;
    return SBR_SHAPE_PARTIAL;
}

void BuildNoise(SceneHandle& H, bool Attributes = true)
{
    sbr_scene_desc D{};
    D.MaxDepth = 7; // 128^3, root = unit cube, voxel = 1/128
    D.Shape.SamplerFn = NoiseShape;
    if (Attributes)
    {
        D.Colour.SamplerFn = HashColour;
        D.Normal.SamplerFn = HashNormal;
    }
    ASSERT_EQ(SBR_CreateScene(&D, &H.S), SBR_OK) << SBR_GetLastError();
}

struct Grid
{
    int N;
    std::vector<uint8_t> Occ;
    explicit Grid(int Size) : N(Size), Occ(size_t(Size) * Size * Size, 0) {}
    uint8_t& At(int X, int Y, int Z) { return Occ[(size_t(Z) * N + Y) * N + X]; }
    bool Get(int X, int Y, int Z) const { return Occ[(size_t(Z) * N + Y) * N + X] != 0; }
};

Grid NoiseGrid()
{
    Grid G(kNoiseN);
    for (int Z = 0; Z < kNoiseN; ++Z)
        for (int Y = 0; Y < kNoiseN; ++Y)
            for (int X = 0; X < kNoiseN; ++X) G.At(X, Y, Z) = NoiseOccupied(X, Y, Z);
    return G;
}

// ---- the reference march (voxel units) ----------------------------------------------------------
// The ray enters the cell holding o + eps d (eps -> 0+); a zero component on a boundary takes the
// cell above; planes crossed at the same t are crossed together.
struct RefHit
{
    bool Hit = false;
    double T = 0;
    int V[3] = {0, 0, 0};
    unsigned Crossed = 0; // axes whose voxel plane is crossed exactly at T (0: origin inside)
};

template <typename Occ>
RefHit RefMarch(const double O[3], const double D[3], const int Lo[3], const int Hi[3], Occ&& Occupied, double TMax = kInf)
{
    RefHit R;
    double TEnter = -kInf, TExit = kInf;
    double TA[3];
    for (int K = 0; K < 3; ++K)
    {
        TA[K] = -kInf;
        if (D[K] == 0)
        {
            if (!(O[K] >= Lo[K] && O[K] < Hi[K])) return R;
            continue;
        }
        double A = (Lo[K] - O[K]) / D[K], B = (Hi[K] - O[K]) / D[K];
        if (A > B) std::swap(A, B);
        TA[K] = A;
        TEnter = std::max(TEnter, A);
        TExit = std::min(TExit, B);
    }
    double T = std::max(TEnter, 0.0);
    if (T >= TExit) return R;
    int C[3];
    unsigned Crossed = 0;
    // Crossing time of the near (Far = false) or far plane of cell C on axis K.
    auto PlaneT = [&](int K, bool Far) {
        int P = (D[K] > 0) == Far ? C[K] + 1 : C[K];
        return (P - O[K]) / D[K];
    };
    for (int K = 0; K < 3; ++K)
    {
        if (TEnter >= 0 && TA[K] == TEnter)
        {
            C[K] = D[K] > 0 ? Lo[K] : Hi[K] - 1;
            Crossed |= 1u << K;
            continue;
        }
        if (D[K] == 0) { C[K] = int(std::floor(O[K])); continue; }
        double P = O[K] + T * D[K];
        C[K] = D[K] > 0 ? int(std::floor(P)) : int(std::ceil(P)) - 1;
        C[K] = std::min(std::max(C[K], Lo[K]), Hi[K] - 1);
        // The position is rounded; settle the cell by the planes' crossing times.
        const int Step = D[K] > 0 ? 1 : -1;
        while (PlaneT(K, true) <= T && C[K] + Step >= Lo[K] && C[K] + Step < Hi[K]) C[K] += Step;
        while (PlaneT(K, false) > T && C[K] - Step >= Lo[K] && C[K] - Step < Hi[K]) C[K] -= Step;
        if (TEnter >= 0 && PlaneT(K, false) == T) Crossed |= 1u << K;
    }
    double TN[3];
    for (int K = 0; K < 3; ++K) TN[K] = D[K] == 0 ? kInf : PlaneT(K, true);
    for (;;)
    {
        if (T > TMax) return R;
        if (Occupied(C[0], C[1], C[2]))
        {
            R.Hit = true;
            R.T = T;
            for (int K = 0; K < 3; ++K) R.V[K] = C[K];
            R.Crossed = Crossed;
            return R;
        }
        double TM = std::min(TN[0], std::min(TN[1], TN[2]));
        Crossed = 0;
        for (int K = 0; K < 3; ++K)
        {
            if (TN[K] != TM) continue;
            C[K] += D[K] > 0 ? 1 : -1;
            if (C[K] < Lo[K] || C[K] >= Hi[K]) return R;
            TN[K] = PlaneT(K, true);
            Crossed |= 1u << K;
        }
        T = TM;
    }
}

// The face a hit enters, from the reference's crossed planes: the lowest crossed axis whose plane
// is the near face of the hit cell.
void RefFace(const RefHit& Ref, const double D[3], const sbr_box& Cell, int Face[3])
{
    Face[0] = Face[1] = Face[2] = 0;
    const int Mn[3] = {Cell.Min.X, Cell.Min.Y, Cell.Min.Z};
    for (int K = 0; K < 3; ++K)
    {
        if (!(Ref.Crossed >> K & 1u)) continue;
        if (Ref.V[K] != (D[K] > 0 ? Mn[K] : Mn[K] + Cell.Size - 1)) continue;
        Face[K] = D[K] > 0 ? -1 : 1;
        return;
    }
}

// ---- random rays (voxel units) -------------------------------------------------------------------
struct TestRay
{
    double O[3];
    double D[3]; // not normalised
    double MaxDist = 0; // voxel units, 0: unlimited
};

TestRay RandomRay(std::mt19937_64& Rng, int N)
{
    std::uniform_real_distribution<double> U(0.0, 1.0);
    std::uniform_int_distribution<int> Kind(0, 99), Cell(0, N), Sign(0, 1), Small(-1, 1);
    TestRay R;
    const int Which = Kind(Rng);
    auto RandomDir = [&](double* D) {
        std::normal_distribution<double> G;
        do { D[0] = G(Rng); D[1] = G(Rng); D[2] = G(Rng); } while (D[0] == 0 && D[1] == 0 && D[2] == 0);
    };
    if (Which < 35)
    {
        // From outside the cube towards a point inside it.
        double Dir[3];
        RandomDir(Dir);
        double L = std::sqrt(Dir[0] * Dir[0] + Dir[1] * Dir[1] + Dir[2] * Dir[2]);
        for (int K = 0; K < 3; ++K)
        {
            double Target = U(Rng) * N;
            R.O[K] = N / 2.0 + Dir[K] / L * N * (1.0 + 2 * U(Rng));
            R.D[K] = Target - R.O[K];
        }
    }
    else if (Which < 65)
    {
        // From inside the scene, any direction.
        for (int K = 0; K < 3; ++K) R.O[K] = U(Rng) * N;
        RandomDir(R.D);
    }
    else if (Which < 78)
    {
        // Axis-parallel (one or two zero components), origins often on cell boundaries.
        for (int K = 0; K < 3; ++K) R.O[K] = Sign(Rng) ? double(Cell(Rng)) : U(Rng) * N;
        RandomDir(R.D);
        int Zero = Kind(Rng) % 3;
        R.D[Zero] = 0;
        if (Sign(Rng)) R.D[(Zero + 1) % 3] = 0;
        if (Sign(Rng)) R.O[(Zero + 2) % 3] = -5.0 * (1 + Cell(Rng) % 3); // start outside on the free axis
    }
    else if (Which < 92)
    {
        // Through edges and corners: lattice origins, directions with equal-magnitude components.
        for (int K = 0; K < 3; ++K) R.O[K] = double(Cell(Rng)) - (Sign(Rng) ? 0 : N / 4 * Sign(Rng));
        static const double Dirs[][3] = {{1, 1, 0}, {1, 0, 1}, {0, 1, 1}, {1, 1, 1}, {1, 2, 0}, {2, 1, 1}, {1, 1, 2}};
        const double* P = Dirs[Kind(Rng) % 7];
        for (int K = 0; K < 3; ++K) R.D[K] = P[K] * (Sign(Rng) ? 1 : -1);
    }
    else
    {
        // Grazing: origin on a boundary plane, the direction nearly or exactly inside it.
        for (int K = 0; K < 3; ++K) R.O[K] = U(Rng) * N;
        int Axis = Kind(Rng) % 3;
        R.O[Axis] = double(Cell(Rng));
        RandomDir(R.D);
        R.D[Axis] = Sign(Rng) ? 0.0 : R.D[Axis] * 1e-9;
    }
    if (Kind(Rng) < 10) R.MaxDist = U(Rng) * N;
    return R;
}

double DirLength(const double* D) { return std::sqrt(D[0] * D[0] + D[1] * D[1] + D[2] * D[2]); }

// ---- tests ----------------------------------------------------------------------------------------

TEST(RayCast, RandomRaysMatchDenseReference)
{
    SceneHandle H;
    BuildNoise(H);
    const Grid G = NoiseGrid();
    const double VS = 1.0 / kNoiseN;
    const int Lo[3] = {0, 0, 0}, Hi[3] = {kNoiseN, kNoiseN, kNoiseN};
    std::mt19937_64 Rng(12345);
    int Hits = 0, Inside = 0, Coarse = 0, Mismatches = 0;
    for (int I = 0; I < 100000; ++I)
    {
        TestRay T = RandomRay(Rng, kNoiseN);
        const double L = DirLength(T.D);
        const double Unit[3] = {T.D[0] / L, T.D[1] / L, T.D[2] / L};
        RefHit Ref = RefMarch(T.O, Unit, Lo, Hi, [&](int X, int Y, int Z) { return G.Get(X, Y, Z); },
                              T.MaxDist > 0 ? T.MaxDist : kInf);
        sbr_ray Ray{};
        Ray.Origin = sbr_dvec3{T.O[0] * VS, T.O[1] * VS, T.O[2] * VS};
        Ray.Dir = sbr_dvec3{T.D[0], T.D[1], T.D[2]};
        Ray.MaxDistance = T.MaxDist * VS;
        sbr_ray_hit Hit;
        ASSERT_EQ(SBR_CastRay(H.S, &Ray, &Hit), SBR_OK) << SBR_GetLastError();
        bool Same = Hit.Hit == uint32_t(Ref.Hit);
        int Face[3] = {0, 0, 0};
        if (Same && Ref.Hit)
        {
            RefFace(Ref, Unit, Hit.Cell, Face);
            Same = Hit.Voxel.X == Ref.V[0] && Hit.Voxel.Y == Ref.V[1] && Hit.Voxel.Z == Ref.V[2] &&
                   std::fabs(Hit.Distance - Ref.T * VS) <= 1e-9 * std::max(Ref.T * VS, VS) &&
                   Hit.FaceNormal.X == Face[0] && Hit.FaceNormal.Y == Face[1] && Hit.FaceNormal.Z == Face[2];
        }
        if (!Same && ++Mismatches <= 10)
        {
            ADD_FAILURE() << "ray " << I << " o=(" << T.O[0] << ", " << T.O[1] << ", " << T.O[2] << ") d=(" << T.D[0] << ", "
                          << T.D[1] << ", " << T.D[2] << ") max=" << T.MaxDist << ": ref hit=" << Ref.Hit << " v=(" << Ref.V[0]
                          << ", " << Ref.V[1] << ", " << Ref.V[2] << ") t=" << Ref.T << " face=(" << Face[0] << ", "
                          << Face[1] << ", " << Face[2] << ") crossed=" << Ref.Crossed << "; got hit=" << Hit.Hit << " v=(" << Hit.Voxel.X << ", "
                          << Hit.Voxel.Y << ", " << Hit.Voxel.Z << ") t=" << Hit.Distance / VS << " face=("
                          << Hit.FaceNormal.X << ", " << Hit.FaceNormal.Y << ", " << Hit.FaceNormal.Z << ")";
        }
        if (!Hit.Hit) continue;
        ++Hits;
        if (Hit.Distance == 0) ++Inside;
        // The cell holds the voxel; its attributes are what the samplers returned for it.
        EXPECT_EQ(Hit.Depth, 7u - uint32_t(std::log2(Hit.Cell.Size)));
        EXPECT_TRUE(Hit.Voxel.X >= Hit.Cell.Min.X && Hit.Voxel.X < Hit.Cell.Min.X + Hit.Cell.Size &&
                    Hit.Voxel.Y >= Hit.Cell.Min.Y && Hit.Voxel.Y < Hit.Cell.Min.Y + Hit.Cell.Size &&
                    Hit.Voxel.Z >= Hit.Cell.Min.Z && Hit.Voxel.Z < Hit.Cell.Min.Z + Hit.Cell.Size);
        if (Hit.Cell.Size > 1) ++Coarse;
        EXPECT_EQ(Hit.Colour, SBR_PackColour(HashColour(Hit.Cell, nullptr, nullptr)));
        sbrv3 N = SBR_UnpackNormal(SBR_PackNormal(HashNormal(Hit.Cell, nullptr, nullptr)));
        EXPECT_EQ(std::memcmp(&N, &Hit.Normal, sizeof N), 0);
    }
    EXPECT_EQ(Mismatches, 0);
    // The mix must exercise every case.
    EXPECT_GT(Hits, 30000);
    EXPECT_GT(Inside, 50);
    EXPECT_GT(Coarse, 1000);
}

TEST(RayCast, SolidSphereAndWorldTransform)
{
    // Solid sphere (coarse interior leaves) in a scene with an origin and a non-power-of-two voxel.
    sbr_sphere_params P{};
    P.Centre = sbr_dvec3{32, 32, 32};
    P.Radius = 21.3;
    sbr_scene_desc D{};
    D.MaxDepth = 6;
    D.Shape = SBR_SolidSphereSampler(&P);
    D.Origin = sbr_dvec3{10, -5, 3};
    D.VoxelSize = 0.3;
    SceneHandle H;
    ASSERT_EQ(SBR_CreateScene(&D, &H.S), SBR_OK) << SBR_GetLastError();
    Grid G(64);
    for (int Z = 0; Z < 64; ++Z)
        for (int Y = 0; Y < 64; ++Y)
            for (int X = 0; X < 64; ++X)
            {
                double DX = X + 0.5 - 32, DY = Y + 0.5 - 32, DZ = Z + 0.5 - 32;
                G.At(X, Y, Z) = DX * DX + DY * DY + DZ * DZ <= P.Radius * P.Radius;
            }
    const int Lo[3] = {0, 0, 0}, Hi[3] = {64, 64, 64};
    std::mt19937_64 Rng(777);
    int Hits = 0, Coarse = 0, Ties = 0;
    for (int I = 0; I < 20000; ++I)
    {
        TestRay T = RandomRay(Rng, 64);
        sbr_ray Ray{};
        Ray.Origin = sbr_dvec3{10 + T.O[0] * 0.3, -5 + T.O[1] * 0.3, 3 + T.O[2] * 0.3};
        Ray.Dir = sbr_dvec3{T.D[0], T.D[1], T.D[2]};
        // The reference starts from the origin as the library sees it in voxel units.
        const double O[3] = {(Ray.Origin.X - 10) / 0.3, (Ray.Origin.Y + 5) / 0.3, (Ray.Origin.Z - 3) / 0.3};
        const double L = DirLength(T.D);
        const double Unit[3] = {T.D[0] / L, T.D[1] / L, T.D[2] / L};
        RefHit Ref = RefMarch(O, Unit, Lo, Hi, [&](int X, int Y, int Z) { return G.Get(X, Y, Z); });
        sbr_ray_hit Hit;
        ASSERT_EQ(SBR_CastRay(H.S, &Ray, &Hit), SBR_OK);
        ASSERT_EQ(Hit.Hit, uint32_t(Ref.Hit)) << "ray " << I;
        if (!Ref.Hit) continue;
        ++Hits;
        // The world transform rounds the origin, so lattice rays become near-ties that the two
        // sides may break differently (an edge: "either way"); the distance must still agree.
        if (Hit.Voxel.X != Ref.V[0] || Hit.Voxel.Y != Ref.V[1] || Hit.Voxel.Z != Ref.V[2]) ++Ties;
        EXPECT_NEAR(Hit.Distance, Ref.T * 0.3, 1e-9 * std::max(1.0, Ref.T * 0.3)) << "ray " << I;
        if (Hit.Cell.Size > 1) ++Coarse;
        EXPECT_EQ(Hit.Colour, 0u); // no colour sampler
    }
    EXPECT_GT(Hits, 5000);
    EXPECT_GT(Coarse, 100);
    EXPECT_LT(Ties, 20);
}

TEST(RayCast, LevelOfDetailStopsAtCoarserOccupiedCells)
{
    SceneHandle H;
    BuildNoise(H);
    const Grid G = NoiseGrid();
    const double VS = 1.0 / kNoiseN;
    std::mt19937_64 Rng(99);
    int Cut = 0;
    for (int I = 0; I < 3000; ++I)
    {
        TestRay T = RandomRay(Rng, kNoiseN);
        sbr_ray Ray{};
        Ray.Origin = sbr_dvec3{T.O[0] * VS, T.O[1] * VS, T.O[2] * VS};
        Ray.Dir = sbr_dvec3{T.D[0], T.D[1], T.D[2]};
        sbr_ray_hit Fine, Lod;
        ASSERT_EQ(SBR_CastRay(H.S, &Ray, &Fine), SBR_OK);
        Ray.LodFactor = 0.02;
        ASSERT_EQ(SBR_CastRay(H.S, &Ray, &Lod), SBR_OK);
        if (!Fine.Hit)
        {
            continue; // a LOD cell may still be hit: the ray can pass an occupied cell's empty corner
        }
        ASSERT_TRUE(Lod.Hit) << "ray " << I;
        EXPECT_LE(Lod.Distance, Fine.Distance + 1e-12);
        // An LOD cell is occupied somewhere.
        bool Any = false;
        for (int Z = Lod.Cell.Min.Z; Z < Lod.Cell.Min.Z + Lod.Cell.Size && !Any; ++Z)
            for (int Y = Lod.Cell.Min.Y; Y < Lod.Cell.Min.Y + Lod.Cell.Size && !Any; ++Y)
                for (int X = Lod.Cell.Min.X; X < Lod.Cell.Min.X + Lod.Cell.Size && !Any; ++X) Any = G.Get(X, Y, Z);
        EXPECT_TRUE(Any);
        if (Lod.Depth < Fine.Depth && Lod.Distance > 0)
        {
            ++Cut;
            EXPECT_LT(Lod.Cell.Size * VS, 0.02 * Lod.Distance);
            EXPECT_NE(Lod.Colour, 0u); // interior cells carry an aggregate colour
        }
    }
    EXPECT_GT(Cut, 100);

    // A huge factor stops at the root: the whole scene, its aggregate attributes.
    sbr_ray Far{};
    Far.Origin = sbr_dvec3{-50, 0.5, 0.5};
    Far.Dir = sbr_dvec3{1, 0, 0};
    Far.LodFactor = 1.0;
    sbr_ray_hit Root;
    ASSERT_EQ(SBR_CastRay(H.S, &Far, &Root), SBR_OK);
    EXPECT_EQ(Root.Hit, 1u);
    EXPECT_EQ(Root.Depth, 0u);
    EXPECT_EQ(Root.Cell.Size, kNoiseN);
    EXPECT_NEAR(Root.Distance, 50.0, 1e-12);
    EXPECT_EQ(Root.FaceNormal.X, -1);
}

TEST(RayCast, NearestLeafAndFreeSlots)
{
    SceneHandle H;
    BuildNoise(H, false);
    const Grid G = NoiseGrid();
    const double VS = 1.0 / kNoiseN;
    std::mt19937_64 Rng(4242);
    int Free = 0, NoFree = 0;
    for (int I = 0; I < 20000; ++I)
    {
        TestRay T = RandomRay(Rng, kNoiseN);
        sbr_dvec3 O{T.O[0] * VS, T.O[1] * VS, T.O[2] * VS}, D{T.D[0], T.D[1], T.D[2]};
        sbr_ray Ray{};
        Ray.Origin = O;
        Ray.Dir = D;
        sbr_ray_hit Hit;
        ASSERT_EQ(SBR_CastRay(H.S, &Ray, &Hit), SBR_OK);
        uint32_t LeafFound = 7, FreeFound = 7;
        sbr_ivec3 Leaf, Slot;
        ASSERT_EQ(SBR_GetNearestLeafSlot(H.S, O, D, &LeafFound, &Leaf), SBR_OK);
        ASSERT_EQ(SBR_GetNearestFreeSlot(H.S, O, D, &FreeFound, &Slot), SBR_OK);
        ASSERT_EQ(LeafFound, Hit.Hit);
        if (!Hit.Hit)
        {
            EXPECT_EQ(FreeFound, 0u);
            continue;
        }
        EXPECT_EQ(Leaf.X, Hit.Voxel.X);
        EXPECT_EQ(Leaf.Y, Hit.Voxel.Y);
        EXPECT_EQ(Leaf.Z, Hit.Voxel.Z);
        EXPECT_TRUE(G.Get(Leaf.X, Leaf.Y, Leaf.Z));
        // The reference: one voxel back across every plane crossed at the entry point.
        const int Lo[3] = {0, 0, 0}, Hi[3] = {kNoiseN, kNoiseN, kNoiseN};
        const double L = DirLength(T.D);
        const double Unit[3] = {T.D[0] / L, T.D[1] / L, T.D[2] / L};
        RefHit Ref = RefMarch(T.O, Unit, Lo, Hi, [&](int X, int Y, int Z) { return G.Get(X, Y, Z); });
        ASSERT_TRUE(Ref.Hit);
        int Want[3] = {Ref.V[0], Ref.V[1], Ref.V[2]};
        bool WantFound = Ref.Crossed != 0;
        for (int K = 0; K < 3; ++K)
        {
            if (Ref.Crossed >> K & 1u) Want[K] -= Unit[K] > 0 ? 1 : -1;
            if (Want[K] < 0 || Want[K] >= kNoiseN) WantFound = false;
        }
        ASSERT_EQ(FreeFound, uint32_t(WantFound)) << "ray " << I;
        if (!FreeFound) { ++NoFree; continue; }
        ++Free;
        EXPECT_EQ(Slot.X, Want[0]) << "ray " << I;
        EXPECT_EQ(Slot.Y, Want[1]) << "ray " << I;
        EXPECT_EQ(Slot.Z, Want[2]) << "ray " << I;
        EXPECT_FALSE(G.Get(Slot.X, Slot.Y, Slot.Z)) << "ray " << I;
        int Cheb = std::max(std::abs(Slot.X - Leaf.X), std::max(std::abs(Slot.Y - Leaf.Y), std::abs(Slot.Z - Leaf.Z)));
        EXPECT_EQ(Cheb, 1) << "ray " << I;
        // One of the steps back is across the entered face.
        EXPECT_TRUE((Hit.FaceNormal.X != 0 && Slot.X - Leaf.X == Hit.FaceNormal.X) ||
                    (Hit.FaceNormal.Y != 0 && Slot.Y - Leaf.Y == Hit.FaceNormal.Y) ||
                    (Hit.FaceNormal.Z != 0 && Slot.Z - Leaf.Z == Hit.FaceNormal.Z));
    }
    EXPECT_GT(Free, 8000);
    EXPECT_GT(NoFree, 100);

    // Hitting the scene's own boundary face: the voxel before it is outside, so no free slot.
    uint32_t Found = 7;
    sbr_ivec3 V;
    const double Y = (kBlockMin[1] + 0.5) * VS, Z = (kBlockMin[2] + 0.5) * VS;
    ASSERT_EQ(SBR_GetNearestFreeSlot(H.S, sbr_dvec3{0.5 * VS + 40 * VS, Y, Z}, sbr_dvec3{1, 0, 0}, &Found, &V), SBR_OK);
    // (from x = 40.5 towards the block at x = 64, there may be noise voxels in between)
    if (Found) { EXPECT_FALSE(G.Get(V.X, V.Y, V.Z)); }
}

TEST(RayCast, GrazingRaysAtDepth20)
{
    // A small box deep inside a 2^20 scene; voxel size 2^-20, so world coordinates are exact.
    sbr_box_params B{};
    B.Min = sbr_ivec3{524287, 600001, 700003};
    B.Max = sbr_ivec3{524290, 600003, 700008};
    sbr_scene_desc D{};
    D.MaxDepth = 20;
    D.Shape = SBR_BoxSampler(&B);
    SceneHandle H;
    ASSERT_EQ(SBR_CreateScene(&D, &H.S), SBR_OK) << SBR_GetLastError();
    const double VS = std::ldexp(1.0, -20);
    // The reference walks only a small region around the box, asking the scene voxel by voxel.
    const int Lo[3] = {B.Min.X - 3, B.Min.Y - 3, B.Min.Z - 3}, Hi[3] = {B.Max.X + 3, B.Max.Y + 3, B.Max.Z + 3};
    auto Query = [&](int X, int Y, int Z) {
        sbr_voxel_info Info;
        EXPECT_EQ(SBR_QueryVoxel(H.S, sbr_ivec3{X, Y, Z}, &Info), SBR_OK);
        return Info.Occupied != 0;
    };
    std::mt19937_64 Rng(2020);
    std::uniform_real_distribution<double> U(0.0, 1.0);
    int Hits = 0;
    for (int I = 0; I < 4000; ++I)
    {
        // Start far away on one axis and skim a face of the box: the other components are tiny,
        // so the ray crosses the box's planes at nearly the same t it crosses many voxel planes.
        int Axis = I % 3;
        double O[3], Dir[3];
        const int Mn[3] = {B.Min.X, B.Min.Y, B.Min.Z}, Mx[3] = {B.Max.X, B.Max.Y, B.Max.Z};
        double Along = (U(Rng) < 0.5 ? -1.0 : 1.0);
        for (int K = 0; K < 3; ++K)
        {
            if (K == Axis)
            {
                O[K] = Along < 0 ? Mx[K] + 1000.0 * (1 + U(Rng)) : Mn[K] - 1000.0 * (1 + U(Rng));
                Dir[K] = Along;
            }
            else
            {
                // Near a face plane of the box (inside or outside by a hair), or exactly on it.
                double Plane = U(Rng) < 0.5 ? Mn[K] : Mx[K];
                double Off = (I % 7 == 0) ? 0.0 : (U(Rng) - 0.5) * std::ldexp(1.0, -int(10 + (I % 30)));
                O[K] = Plane + Off;
                Dir[K] = (I % 5 == 0) ? 0.0 : (U(Rng) - 0.5) * 1e-6;
            }
        }
        const double L = DirLength(Dir);
        const double Unit[3] = {Dir[0] / L, Dir[1] / L, Dir[2] / L};
        RefHit Ref = RefMarch(O, Unit, Lo, Hi, Query);
        sbr_ray Ray{};
        Ray.Origin = sbr_dvec3{O[0] * VS, O[1] * VS, O[2] * VS};
        Ray.Dir = sbr_dvec3{Dir[0], Dir[1], Dir[2]};
        sbr_ray_hit Hit;
        ASSERT_EQ(SBR_CastRay(H.S, &Ray, &Hit), SBR_OK);
        ASSERT_EQ(Hit.Hit, uint32_t(Ref.Hit)) << "ray " << I << " o=(" << O[0] << ", " << O[1] << ", " << O[2] << ")";
        if (!Ref.Hit) continue;
        ++Hits;
        EXPECT_EQ(Hit.Voxel.X, Ref.V[0]) << "ray " << I;
        EXPECT_EQ(Hit.Voxel.Y, Ref.V[1]) << "ray " << I;
        EXPECT_EQ(Hit.Voxel.Z, Ref.V[2]) << "ray " << I;
        EXPECT_NEAR(Hit.Distance / VS, Ref.T, 1e-9 * Ref.T) << "ray " << I;
        EXPECT_EQ(Hit.Depth, 20u);
    }
    EXPECT_GT(Hits, 500);
    EXPECT_LT(Hits, 3800);
}

TEST(RayCast, OriginInsideOccupiedVoxel)
{
    SceneHandle H;
    BuildNoise(H);
    const double VS = 1.0 / kNoiseN;
    sbr_ray Ray{};
    Ray.Origin = sbr_dvec3{(kBlockMin[0] + 3.25) * VS, (kBlockMin[1] + 5.5) * VS, (kBlockMin[2] + 1.75) * VS};
    Ray.Dir = sbr_dvec3{0.3, -1, 0.2};
    sbr_ray_hit Hit;
    ASSERT_EQ(SBR_CastRay(H.S, &Ray, &Hit), SBR_OK);
    EXPECT_EQ(Hit.Hit, 1u);
    EXPECT_EQ(Hit.Distance, 0.0);
    EXPECT_EQ(Hit.FaceNormal.X, 0);
    EXPECT_EQ(Hit.FaceNormal.Y, 0);
    EXPECT_EQ(Hit.FaceNormal.Z, 0);
    EXPECT_EQ(Hit.Voxel.X, kBlockMin[0] + 3);
    EXPECT_EQ(Hit.Voxel.Y, kBlockMin[1] + 5);
    EXPECT_EQ(Hit.Voxel.Z, kBlockMin[2] + 1);
    uint32_t Found = 7;
    sbr_ivec3 V;
    ASSERT_EQ(SBR_GetNearestFreeSlot(H.S, Ray.Origin, Ray.Dir, &Found, &V), SBR_OK);
    EXPECT_EQ(Found, 0u);
    // MaxDistance stops a ray short of the block.
    Ray.Origin = sbr_dvec3{(kBlockMin[0] - 10.5) * VS, (kBlockMin[1] + 0.5) * VS, (kBlockMin[2] + 0.5) * VS};
    Ray.Dir = sbr_dvec3{1, 0, 0};
    ASSERT_EQ(SBR_CastRay(H.S, &Ray, &Hit), SBR_OK);
    ASSERT_EQ(Hit.Hit, 1u);
    Ray.MaxDistance = Hit.Distance * 0.999;
    sbr_ray_hit Short;
    ASSERT_EQ(SBR_CastRay(H.S, &Ray, &Short), SBR_OK);
    EXPECT_EQ(Short.Hit, 0u);
    Ray.MaxDistance = Hit.Distance;
    ASSERT_EQ(SBR_CastRay(H.S, &Ray, &Short), SBR_OK);
    EXPECT_EQ(Short.Hit, 1u);
}

// ---- images ---------------------------------------------------------------------------------------

TEST(Render, DepthImageEqualsPerPixelCastRay)
{
    SceneHandle H;
    BuildNoise(H);
    sbr_view_data V{};
    V.Width = 96;
    V.Height = 64;
    V.FovY = 0.9;
    ASSERT_EQ(SBR_LookAt(&V, sbr_dvec3{1.7, 1.3, -0.8}, sbr_dvec3{0.5, 0.45, 0.5}, sbr_dvec3{0, 1, 0}), SBR_OK);
    std::vector<uint8_t> Rgba(size_t(V.Width) * V.Height * 4), Rgba2(Rgba.size());
    std::vector<float> Depth(size_t(V.Width) * V.Height);
    sbr_render_options O{};
    O.Threads = 2;
    sbr_render_stats St{};
    ASSERT_EQ(SBR_RenderImageCPU(H.S, &V, &O, Rgba.data(), Depth.data(), &St), SBR_OK) << SBR_GetLastError();
    const double Tan = std::tan(V.FovY / 2);
    uint64_t Hits = 0;
    double Min = kInf, Max = -kInf;
    for (uint32_t Py = 0; Py < V.Height; ++Py)
        for (uint32_t Px = 0; Px < V.Width; ++Px)
        {
            double Sx = (2.0 * (Px + 0.5) / V.Width - 1.0) * Tan * V.Width / V.Height;
            double Sy = (1.0 - 2.0 * (Py + 0.5) / V.Height) * Tan;
            sbr_ray Ray{};
            Ray.Origin = V.Position;
            Ray.Dir = sbr_dvec3{V.Forward.X + Sx * V.Right.X + Sy * V.Up.X, V.Forward.Y + Sx * V.Right.Y + Sy * V.Up.Y,
                                V.Forward.Z + Sx * V.Right.Z + Sy * V.Up.Z};
            sbr_ray_hit Hit;
            ASSERT_EQ(SBR_CastRay(H.S, &Ray, &Hit), SBR_OK);
            float D = Depth[size_t(Py) * V.Width + Px];
            if (Hit.Hit)
            {
                ++Hits;
                Min = std::min(Min, Hit.Distance);
                Max = std::max(Max, Hit.Distance);
                EXPECT_EQ(D, float(Hit.Distance)) << Px << ", " << Py;
            }
            else
            {
                EXPECT_TRUE(std::isinf(D) && D > 0) << Px << ", " << Py;
            }
        }
    EXPECT_EQ(St.Rays, uint64_t(V.Width) * V.Height);
    EXPECT_EQ(St.Hits, Hits);
    EXPECT_GT(Hits, 1000u);
    EXPECT_EQ(St.DepthMin, Min);
    EXPECT_EQ(St.DepthMax, Max);
    EXPECT_GE(St.WallMs, 0.0);

    // One thread gives the same pixels; every shading mode and shadows run.
    O.Threads = 1;
    ASSERT_EQ(SBR_RenderImageCPU(H.S, &V, &O, Rgba2.data(), nullptr, nullptr), SBR_OK);
    EXPECT_EQ(Rgba, Rgba2);
    for (sbr_shading S : {SBR_SHADING_DEPTH, SBR_SHADING_NORMALS})
    {
        O.Shading = S;
        ASSERT_EQ(SBR_RenderImageCPU(H.S, &V, &O, Rgba2.data(), nullptr, nullptr), SBR_OK);
    }
    O.Shading = SBR_SHADING_FULL;
    O.Shadows = 1;
    O.LodPixels = 1.5;
    ASSERT_EQ(SBR_RenderImageCPU(H.S, &V, &O, Rgba2.data(), nullptr, &St), SBR_OK);
    EXPECT_GT(St.Rays, uint64_t(V.Width) * V.Height); // shadow rays counted
}

TEST(Render, W4FarCameraOnShellD8)
{
    sbr_sphere_params P;
    SceneHandle H;
    ASSERT_EQ(sbr_test::CreateShell(8, false, P, &H.S), SBR_OK) << SBR_GetLastError();
    sbr_view_data V{};
    V.Width = 1280;
    V.Height = 720;
    V.FovY = 60.0 * 3.14159265358979323846 / 180.0;
    ASSERT_EQ(SBR_LookAt(&V, sbr_dvec3{1.6, 1.2, -0.9}, sbr_dvec3{0.5, 0.5, 0.5}, sbr_dvec3{0, 1, 0}), SBR_OK);
    std::vector<uint8_t> Rgba(size_t(V.Width) * V.Height * 4);
    sbr_render_options O{};
    O.Shading = SBR_SHADING_DEPTH;
    sbr_render_stats St{};
    ASSERT_EQ(SBR_RenderImageCPU(H.S, &V, &O, Rgba.data(), nullptr, &St), SBR_OK);
    // The sphere covers the same part of the image at every depth (d = 10: 71,975 hits).
    EXPECT_EQ(St.Rays, 921600u);
    EXPECT_GT(St.Hits, 70000u);
    EXPECT_LT(St.Hits, 74500u);
    EXPECT_NEAR(St.DepthMin, 1.4617, 0.01);
    EXPECT_NEAR(St.DepthMax, 1.88, 0.03); // grazing hits on the coarser shell
    EXPECT_NEAR(St.DepthMean, 1.5893, 0.005);

    const std::string Path = (std::filesystem::temp_directory_path() / ("sabre_raycast_w4_" + std::to_string(::getpid()) + ".png")).string();
    ASSERT_EQ(SBR_WritePNG(Path.c_str(), Rgba.data(), V.Width, V.Height), SBR_OK) << SBR_GetLastError();
    std::FILE* F = std::fopen(Path.c_str(), "rb");
    ASSERT_NE(F, nullptr);
    unsigned char Sig[8] = {0};
    EXPECT_EQ(std::fread(Sig, 1, 8, F), 8u);
    std::fclose(F);
    EXPECT_EQ(std::memcmp(Sig, "\x89PNG\r\n\x1a\n", 8), 0);
    std::filesystem::remove(Path);
}

// ---- errors ---------------------------------------------------------------------------------------

void ExpectError(sbr_result Got, sbr_result Want)
{
    EXPECT_EQ(Got, Want) << SBR_ResultString(Got);
    EXPECT_STRNE(SBR_GetLastError(), "");
}

TEST(RayCastErrors, EveryPathReturnsItsCodeAndAMessage)
{
    SceneHandle H;
    BuildNoise(H, false);
    const double NaN = std::numeric_limits<double>::quiet_NaN();
    sbr_ray Ray{};
    Ray.Origin = sbr_dvec3{0.5, 0.5, -1};
    Ray.Dir = sbr_dvec3{0, 0, 1};
    sbr_ray_hit Hit;
    ExpectError(SBR_CastRay(nullptr, &Ray, &Hit), SBR_ERROR_NULL_POINTER);
    ExpectError(SBR_CastRay(H.S, nullptr, &Hit), SBR_ERROR_NULL_POINTER);
    ExpectError(SBR_CastRay(H.S, &Ray, nullptr), SBR_ERROR_NULL_POINTER);
    sbr_ray Bad = Ray;
    Bad.Dir = sbr_dvec3{0, 0, 0};
    ExpectError(SBR_CastRay(H.S, &Bad, &Hit), SBR_ERROR_INVALID_ARGUMENT);
    Bad.Dir = sbr_dvec3{NaN, 0, 1};
    ExpectError(SBR_CastRay(H.S, &Bad, &Hit), SBR_ERROR_INVALID_ARGUMENT);
    Bad = Ray;
    Bad.Origin.Y = NaN;
    ExpectError(SBR_CastRay(H.S, &Bad, &Hit), SBR_ERROR_INVALID_ARGUMENT);
    Bad = Ray;
    Bad.MaxDistance = -1;
    ExpectError(SBR_CastRay(H.S, &Bad, &Hit), SBR_ERROR_INVALID_ARGUMENT);
    Bad = Ray;
    Bad.LodFactor = NaN;
    ExpectError(SBR_CastRay(H.S, &Bad, &Hit), SBR_ERROR_INVALID_ARGUMENT);
    // Tiny and huge directions are fine.
    Bad = Ray;
    Bad.Dir = sbr_dvec3{0, 0, 1e-300};
    EXPECT_EQ(SBR_CastRay(H.S, &Bad, &Hit), SBR_OK);
    Bad.Dir = sbr_dvec3{0, 1e300, 1e300};
    EXPECT_EQ(SBR_CastRay(H.S, &Bad, &Hit), SBR_OK);

    uint32_t Found;
    sbr_ivec3 V;
    for (auto Fn : {SBR_GetNearestLeafSlot, SBR_GetNearestFreeSlot})
    {
        ExpectError(Fn(nullptr, Ray.Origin, Ray.Dir, &Found, &V), SBR_ERROR_NULL_POINTER);
        ExpectError(Fn(H.S, Ray.Origin, Ray.Dir, nullptr, &V), SBR_ERROR_NULL_POINTER);
        ExpectError(Fn(H.S, Ray.Origin, Ray.Dir, &Found, nullptr), SBR_ERROR_NULL_POINTER);
        ExpectError(Fn(H.S, Ray.Origin, sbr_dvec3{0, 0, 0}, &Found, &V), SBR_ERROR_INVALID_ARGUMENT);
        ExpectError(Fn(H.S, sbr_dvec3{NaN, 0, 0}, Ray.Dir, &Found, &V), SBR_ERROR_INVALID_ARGUMENT);
    }

    sbr_view_data View{};
    ExpectError(SBR_LookAt(nullptr, sbr_dvec3{0, 0, 0}, sbr_dvec3{1, 0, 0}, sbr_dvec3{0, 1, 0}), SBR_ERROR_NULL_POINTER);
    ExpectError(SBR_LookAt(&View, sbr_dvec3{1, 1, 1}, sbr_dvec3{1, 1, 1}, sbr_dvec3{0, 1, 0}), SBR_ERROR_INVALID_ARGUMENT);
    ExpectError(SBR_LookAt(&View, sbr_dvec3{0, 0, 0}, sbr_dvec3{0, 2, 0}, sbr_dvec3{0, 1, 0}), SBR_ERROR_INVALID_ARGUMENT);
    ExpectError(SBR_LookAt(&View, sbr_dvec3{0, 0, 0}, sbr_dvec3{NaN, 2, 0}, sbr_dvec3{0, 1, 0}), SBR_ERROR_INVALID_ARGUMENT);
    ASSERT_EQ(SBR_LookAt(&View, sbr_dvec3{2, 2, 2}, sbr_dvec3{0.5, 0.5, 0.5}, sbr_dvec3{0, 1, 0}), SBR_OK);

    std::vector<uint8_t> Px(16 * 8 * 4);
    sbr_render_options O{};
    ExpectError(SBR_RenderImageCPU(H.S, &View, &O, Px.data(), nullptr, nullptr), SBR_ERROR_INVALID_ARGUMENT); // 0 x 0
    View.Width = 16;
    View.Height = 8;
    EXPECT_EQ(SBR_RenderImageCPU(H.S, &View, nullptr, Px.data(), nullptr, nullptr), SBR_OK); // null options: defaults
    ExpectError(SBR_RenderImageCPU(nullptr, &View, &O, Px.data(), nullptr, nullptr), SBR_ERROR_NULL_POINTER);
    ExpectError(SBR_RenderImageCPU(H.S, nullptr, &O, Px.data(), nullptr, nullptr), SBR_ERROR_NULL_POINTER);
    ExpectError(SBR_RenderImageCPU(H.S, &View, &O, nullptr, nullptr, nullptr), SBR_ERROR_NULL_POINTER);
    sbr_view_data BadView = View;
    BadView.Forward = sbr_dvec3{0, 0, 0};
    ExpectError(SBR_RenderImageCPU(H.S, &BadView, &O, Px.data(), nullptr, nullptr), SBR_ERROR_INVALID_ARGUMENT);
    BadView = View;
    BadView.FovY = 4.0;
    ExpectError(SBR_RenderImageCPU(H.S, &BadView, &O, Px.data(), nullptr, nullptr), SBR_ERROR_INVALID_ARGUMENT);
    sbr_render_options BadO{};
    BadO.Shading = sbr_shading(9);
    ExpectError(SBR_RenderImageCPU(H.S, &View, &BadO, Px.data(), nullptr, nullptr), SBR_ERROR_INVALID_ARGUMENT);
    BadO = O;
    BadO.LodPixels = -1;
    ExpectError(SBR_RenderImageCPU(H.S, &View, &BadO, Px.data(), nullptr, nullptr), SBR_ERROR_INVALID_ARGUMENT);

    const std::string Path = (std::filesystem::temp_directory_path() / ("sabre_raycast_err_" + std::to_string(::getpid()) + ".png")).string();
    ExpectError(SBR_WritePNG(nullptr, Px.data(), 16, 8), SBR_ERROR_NULL_POINTER);
    ExpectError(SBR_WritePNG(Path.c_str(), nullptr, 16, 8), SBR_ERROR_NULL_POINTER);
    ExpectError(SBR_WritePNG(Path.c_str(), Px.data(), 0, 8), SBR_ERROR_INVALID_ARGUMENT);
    ExpectError(SBR_WritePNG(Path.c_str(), Px.data(), 16, 0), SBR_ERROR_INVALID_ARGUMENT);
    ExpectError(SBR_WritePNG("", Px.data(), 16, 8), SBR_ERROR_INVALID_ARGUMENT);
    ExpectError(SBR_WritePNG("/nonexistent-sabre-dir/x.png", Px.data(), 16, 8), SBR_ERROR_IO);
    EXPECT_NE(std::strstr(SBR_GetLastError(), "nonexistent-sabre-dir"), nullptr);
}

} // namespace
