// Mesh import: voxel sets against a brute-force reference, attributes against known colours and
// textures, every shared mesh against SOURCES.md, and bad input.
#include "import/import.h"
#include "sabre/sabre.h"
#include "test_scenes.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <dirent.h>
#include <fstream>
#include <map>
#include <set>
#include <string>
#include <sys/stat.h>
#include <atomic>
#include <vector>

using namespace sbr::import;

namespace {

std::string MeshDir()
{
    if (const char* E = std::getenv("SABRE_MESH_DIR")) return E;
#ifdef SABRE_MESH_DIR
    return SABRE_MESH_DIR;
#else
    return std::string(SABRE_SOURCE_DIR) + "/../shared/data/meshes";
#endif
}
bool Exists(const std::string& P)
{
    struct stat St;
    return ::stat(P.c_str(), &St) == 0;
}
#define REQUIRE_MESH(Var, Name)                                                                               \
    const std::string Var = MeshDir() + "/" + (Name);                                                         \
    if (!Exists(Var)) GTEST_SKIP() << "shared mesh " << Var << " not found (set SABRE_MESH_DIR); skipped";

std::string TempPath(const std::string& Name) { return sbr_test::OutputFile(Name); }

// ---- an independent reference: every triangle against every voxel box near it ----------------
// Separating axis theorem written out directly: 13 axes, both shapes projected vertex by vertex
// (3 triangle vertices, 8 box corners), closed intervals.
bool RefOverlap(const double T[3][3], const double B[3])
{
    double E[3][3], N[3];
    for (int K = 0; K < 3; ++K)
    {
        E[0][K] = T[1][K] - T[0][K];
        E[1][K] = T[2][K] - T[1][K];
        E[2][K] = T[0][K] - T[2][K];
    }
    N[0] = E[0][1] * E[1][2] - E[0][2] * E[1][1];
    N[1] = E[0][2] * E[1][0] - E[0][0] * E[1][2];
    N[2] = E[0][0] * E[1][1] - E[0][1] * E[1][0];
    std::vector<std::array<double, 3>> Axes = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {N[0], N[1], N[2]}};
    for (int J = 0; J < 3; ++J)
        for (int K = 0; K < 3; ++K)
        {
            double U[3] = {0, 0, 0};
            U[K] = 1;
            Axes.push_back({E[J][1] * U[2] - E[J][2] * U[1], E[J][2] * U[0] - E[J][0] * U[2],
                            E[J][0] * U[1] - E[J][1] * U[0]});
        }
    for (const auto& A : Axes)
    {
        double T0 = 1e300, T1 = -1e300, B0 = 1e300, B1 = -1e300;
        for (int I = 0; I < 3; ++I)
        {
            double P = A[0] * T[I][0] + A[1] * T[I][1] + A[2] * T[I][2];
            T0 = std::min(T0, P), T1 = std::max(T1, P);
        }
        for (int C = 0; C < 8; ++C)
        {
            double P = A[0] * (B[0] + (C & 1)) + A[1] * (B[1] + (C >> 1 & 1)) + A[2] * (B[2] + (C >> 2 & 1));
            B0 = std::min(B0, P), B1 = std::max(B1, P);
        }
        if (T1 < B0 || B1 < T0) return false;
    }
    return true;
}

uint64_t Code(int64_t X, int64_t Y, int64_t Z) { return SBR_MortonEncode(sbr_ivec3{int32_t(X), int32_t(Y), int32_t(Z)}); }

struct RefGrid
{
    double Origin[3], Voxel;
    int64_t N;
};

// Bounds of the triangles, the bounding cube, voxel size: computed here again on purpose.
RefGrid MakeRefGrid(const Mesh& M, uint32_t Depth)
{
    double Mn[3] = {1e300, 1e300, 1e300}, Mx[3] = {-1e300, -1e300, -1e300};
    for (const Tri& T : M.Tris)
        for (uint32_t V : T.V)
            for (int K = 0; K < 3; ++K) Mn[K] = std::min(Mn[K], M.Verts[V].P[K]), Mx[K] = std::max(Mx[K], M.Verts[V].P[K]);
    double Side = std::max({Mx[0] - Mn[0], Mx[1] - Mn[1], Mx[2] - Mn[2]});
    RefGrid G;
    G.N = int64_t(1) << Depth;
    G.Voxel = Side / double(G.N);
    for (int K = 0; K < 3; ++K) G.Origin[K] = (Mn[K] + Mx[K]) / 2 - Side / 2;
    return G;
}

// Reference voxel -> triangles touching it.
std::map<uint64_t, std::vector<uint32_t>> Reference(const Mesh& M, const RefGrid& G)
{
    std::map<uint64_t, std::vector<uint32_t>> Out;
    for (uint32_t I = 0; I < M.Tris.size(); ++I)
    {
        double T[3][3];
        for (int V = 0; V < 3; ++V)
            for (int K = 0; K < 3; ++K) T[V][K] = (M.Verts[M.Tris[I].V[V]].P[K] - G.Origin[K]) / G.Voxel;
        double E0[3], E1[3];
        for (int K = 0; K < 3; ++K) E0[K] = T[1][K] - T[0][K], E1[K] = T[2][K] - T[1][K];
        if (E0[0] * E1[1] - E0[1] * E1[0] == 0 && E0[1] * E1[2] - E0[2] * E1[1] == 0 &&
            E0[2] * E1[0] - E0[0] * E1[2] == 0)
            continue; // zero area: no surface (the importer skips these too)
        int64_t Lo[3], Hi[3];
        for (int K = 0; K < 3; ++K)
        {
            double A = std::min({T[0][K], T[1][K], T[2][K]}), B = std::max({T[0][K], T[1][K], T[2][K]});
            Lo[K] = std::max<int64_t>(0, int64_t(std::floor(A)) - 1);
            Hi[K] = std::min<int64_t>(G.N - 1, int64_t(std::floor(B)) + 1);
        }
        for (int64_t Z = Lo[2]; Z <= Hi[2]; ++Z)
            for (int64_t Y = Lo[1]; Y <= Hi[1]; ++Y)
                for (int64_t X = Lo[0]; X <= Hi[0]; ++X)
                {
                    const double B[3] = {double(X), double(Y), double(Z)};
                    if (RefOverlap(T, B)) Out[Code(X, Y, Z)].push_back(I);
                }
    }
    return Out;
}

Mesh Load(const std::string& Path)
{
    Mesh M;
    LoadLimits L;
    EXPECT_EQ(LoadGLTF("test", Path.c_str(), L, M), SBR_OK) << SBR_GetLastError();
    return M;
}

void ExpectVoxelSetMatches(const std::string& File, uint32_t Depth)
{
    REQUIRE_MESH(Path, File);
    Mesh M = Load(Path);
    ASSERT_FALSE(M.Tris.empty());
    RefGrid RG = MakeRefGrid(M, Depth);
    auto Ref = Reference(M, RG);

    // The importer's list, directly.
    double Mn[3] = {1e300, 1e300, 1e300}, Mx[3] = {-1e300, -1e300, -1e300};
    for (const Tri& T : M.Tris)
        for (uint32_t V : T.V)
            for (int K = 0; K < 3; ++K) Mn[K] = std::min(Mn[K], M.Verts[V].P[K]), Mx[K] = std::max(Mx[K], M.Verts[V].P[K]);
    VoxeliseParams P;
    P.G = BoundingCubeGrid(Mn, Mx, Depth);
    for (int K = 0; K < 3; ++K) EXPECT_DOUBLE_EQ(P.G.Origin[K], RG.Origin[K]);
    EXPECT_DOUBLE_EQ(P.G.VoxelSize, RG.Voxel);
    VoxelList L;
    ASSERT_EQ(Voxelise("test", Path.c_str(), M, P, L), SBR_OK) << SBR_GetLastError();
    std::vector<uint64_t> Got(L.Codes.P, L.Codes.P + L.Count);
    for (size_t I = 1; I < Got.size(); ++I) ASSERT_LT(Got[I - 1], Got[I]) << "not strictly increasing at " << I;
    std::vector<uint64_t> Want;
    for (auto& KV : Ref) Want.push_back(KV.first);
    std::vector<uint64_t> Missing, Extra;
    std::set_difference(Want.begin(), Want.end(), Got.begin(), Got.end(), std::back_inserter(Missing));
    std::set_difference(Got.begin(), Got.end(), Want.begin(), Want.end(), std::back_inserter(Extra));
    EXPECT_EQ(Missing.size(), 0u) << File << " at " << (1 << Depth) << "^3: " << Missing.size() << " voxels missing";
    EXPECT_EQ(Extra.size(), 0u) << File << " at " << (1 << Depth) << "^3: " << Extra.size() << " voxels extra";
    EXPECT_EQ(Got.size(), Want.size());

    // And through the C API: the scene holds exactly these voxels.
    sbr_import_stats St{};
    sbr_import_options O{};
    O.OutStats = &St;
    sbr_svo* S = nullptr;
    ASSERT_EQ(SBR_ImportGLBFile(Path.c_str(), Depth, &O, &S), SBR_OK) << SBR_GetLastError();
    sbr_scene_stats SS{};
    ASSERT_EQ(SBR_GetSceneStats(S, &SS), SBR_OK);
    EXPECT_EQ(SS.Voxels, Want.size());
    EXPECT_EQ(St.Voxels, Want.size());
    EXPECT_EQ(SBR_ValidateScene(S), SBR_OK) << SBR_GetLastError();
    sbr_scene_info Info{};
    ASSERT_EQ(SBR_GetSceneInfo(S, &Info), SBR_OK);
    EXPECT_DOUBLE_EQ(Info.VoxelSize, RG.Voxel);
    EXPECT_DOUBLE_EQ(Info.Origin.X, RG.Origin[0]);
    size_t Step = std::max<size_t>(1, Want.size() / 20000), Bad = 0;
    for (size_t I = 0; I < Want.size(); I += Step)
    {
        sbr_voxel_info VI{};
        ASSERT_EQ(SBR_QueryVoxel(S, SBR_MortonDecode(Want[I]), &VI), SBR_OK);
        Bad += VI.Occupied ? 0 : 1;
    }
    EXPECT_EQ(Bad, 0u);
    SBR_DestroyScene(S);
}

} // namespace

TEST(ImportVoxels, BoxMatchesBruteForce64) { ExpectVoxelSetMatches("Box.glb", 6); }
TEST(ImportVoxels, BoxMatchesBruteForce128) { ExpectVoxelSetMatches("Box.glb", 7); }
TEST(ImportVoxels, BoxVertexColorsMatchesBruteForce) { ExpectVoxelSetMatches("BoxVertexColors.glb", 7); }
TEST(ImportVoxels, DuckMatchesBruteForce64) { ExpectVoxelSetMatches("Duck.glb", 6); }
TEST(ImportVoxels, DuckMatchesBruteForce128) { ExpectVoxelSetMatches("Duck.glb", 7); }
TEST(ImportVoxels, BunnyLowresMatchesBruteForce64) { ExpectVoxelSetMatches("bunny_lowres.glb", 6); }
TEST(ImportVoxels, BunnyLowresMatchesBruteForce128) { ExpectVoxelSetMatches("bunny_lowres.glb", 7); }
TEST(ImportVoxels, SmallDepths) { ExpectVoxelSetMatches("bunny_lowres.glb", 3); }
TEST(ImportVoxels, InterleavedEqualsPlain)
{
    REQUIRE_MESH(A, "Box.glb");
    REQUIRE_MESH(B, "BoxInterleaved.glb");
    Mesh MA = Load(A), MB = Load(B);
    ASSERT_EQ(MA.Tris.size(), MB.Tris.size());
    auto RA = Reference(MA, MakeRefGrid(MA, 6)), RB = Reference(MB, MakeRefGrid(MB, 6));
    EXPECT_EQ(RA.size(), RB.size());
    ExpectVoxelSetMatches("BoxInterleaved.glb", 6);
}

TEST(ImportVoxels, SameResultOnOneAndTwoThreads)
{
    REQUIRE_MESH(Path, "Duck.glb");
    Mesh M = Load(Path);
    double Mn[3] = {1e300, 1e300, 1e300}, Mx[3] = {-1e300, -1e300, -1e300};
    for (const Vertex& V : M.Verts)
        for (int K = 0; K < 3; ++K) Mn[K] = std::min(Mn[K], V.P[K]), Mx[K] = std::max(Mx[K], V.P[K]);
    VoxeliseParams P;
    P.G = BoundingCubeGrid(Mn, Mx, 8);
    P.Threads = 1;
    VoxelList A, B;
    ASSERT_EQ(Voxelise("t", "d", M, P, A), SBR_OK);
    P.Threads = 2;
    ASSERT_EQ(Voxelise("t", "d", M, P, B), SBR_OK);
    ASSERT_EQ(A.Count, B.Count);
    EXPECT_EQ(0, std::memcmp(A.Codes.P, B.Codes.P, A.Count * 8));
    EXPECT_EQ(0, std::memcmp(A.Colours.P, B.Colours.P, A.Count * 4));
    EXPECT_EQ(0, std::memcmp(A.Normals.P, B.Normals.P, A.Count * 4));
    // Solid too (crossings sorted, bricks in order).
    P.Solid = true;
    VoxelList C, E;
    P.Threads = 1;
    ASSERT_EQ(Voxelise("t", "d", M, P, C), SBR_OK);
    P.Threads = 2;
    ASSERT_EQ(Voxelise("t", "d", M, P, E), SBR_OK);
    ASSERT_EQ(C.Count, E.Count);
    EXPECT_GT(C.Represented, A.Count * 3);
    EXPECT_EQ(0, std::memcmp(C.Codes.P, E.Codes.P, C.Count * 8));
    EXPECT_EQ(0, std::memcmp(C.Levels.P, E.Levels.P, C.Count));
    EXPECT_EQ(0, std::memcmp(C.Colours.P, E.Colours.P, C.Count * 4));
    EXPECT_EQ(0, std::memcmp(C.Normals.P, E.Normals.P, C.Count * 4));
}

TEST(ImportVoxels, TriangleBoxOverlapAgreesWithReference)
{
    uint64_t State = 12345;
    auto Rnd = [&]() {
        State ^= State << 13, State ^= State >> 7, State ^= State << 17;
        return double(State >> 11) / double(uint64_t(1) << 53) * 3.0 - 1.0;
    };
    int Hits = 0;
    for (int I = 0; I < 200000; ++I)
    {
        double T[3][3];
        for (auto& V : T)
            for (double& C : V) C = Rnd();
        const double B[3] = {0, 0, 0};
        bool Ref = RefOverlap(T, B), Got = TriangleBoxOverlap(T[0], T[1], T[2], B, 1.0);
        ASSERT_EQ(Ref, Got) << "triangle " << I;
        Hits += Ref;
    }
    EXPECT_GT(Hits, 1000);
    // Touching counts: a triangle lying on the box's face, one touching only a corner.
    const double F[3][3] = {{0, 0, 1}, {1, 0, 1}, {0, 1, 1}}, C[3][3] = {{1, 1, 1}, {2, 1, 1}, {1, 2, 1}};
    const double Z[3] = {0, 0, 0};
    EXPECT_TRUE(TriangleBoxOverlap(F[0], F[1], F[2], Z, 1));
    EXPECT_TRUE(TriangleBoxOverlap(C[0], C[1], C[2], Z, 1));
}

// ---- attributes ------------------------------------------------------------------------------
namespace {
// An imported scene (owned) and its info.
struct Imported : sbr_test::SceneHandle
{
    sbr_scene_info Info{};
};
// Closest point of triangle ABC to P, as barycentric weights (Ericson, Real-Time Collision
// Detection 5.1.5, written out here).
void ClosestBary(const double* P, const double* A, const double* B, const double* C, double W[3])
{
    auto Sub = [](const double* X, const double* Y, double* R) { for (int K = 0; K < 3; ++K) R[K] = X[K] - Y[K]; };
    auto Dot = [](const double* X, const double* Y) { return X[0] * Y[0] + X[1] * Y[1] + X[2] * Y[2]; };
    double AB[3], AC[3], AP[3], BP[3], CP[3];
    Sub(B, A, AB), Sub(C, A, AC), Sub(P, A, AP);
    double D1 = Dot(AB, AP), D2 = Dot(AC, AP);
    if (D1 <= 0 && D2 <= 0) { W[0] = 1, W[1] = W[2] = 0; return; }
    Sub(P, B, BP);
    double D3 = Dot(AB, BP), D4 = Dot(AC, BP);
    if (D3 >= 0 && D4 <= D3) { W[1] = 1, W[0] = W[2] = 0; return; }
    double VC = D1 * D4 - D3 * D2;
    if (VC <= 0 && D1 >= 0 && D3 <= 0) { double V = D1 / (D1 - D3); W[0] = 1 - V, W[1] = V, W[2] = 0; return; }
    Sub(P, C, CP);
    double D5 = Dot(AB, CP), D6 = Dot(AC, CP);
    if (D6 >= 0 && D5 <= D6) { W[2] = 1, W[0] = W[1] = 0; return; }
    double VB = D5 * D2 - D1 * D6;
    if (VB <= 0 && D2 >= 0 && D6 <= 0) { double V = D2 / (D2 - D6); W[0] = 1 - V, W[2] = V, W[1] = 0; return; }
    double VA = D3 * D6 - D5 * D4;
    if (VA <= 0 && (D4 - D3) >= 0 && (D5 - D6) >= 0)
    {
        double V = (D4 - D3) / ((D4 - D3) + (D5 - D6));
        W[1] = 1 - V, W[2] = V, W[0] = 0;
        return;
    }
    double Den = 1 / (VA + VB + VC);
    W[1] = VB * Den, W[2] = VC * Den, W[0] = 1 - W[1] - W[2];
}
double SrgbToLinear(uint8_t V)
{
    double C = V / 255.0;
    return C <= 0.04045 ? C / 12.92 : std::pow((C + 0.055) / 1.055, 2.4);
}
double Percentile(std::vector<double> V, double Q)
{
    if (V.empty()) return 0;
    std::sort(V.begin(), V.end());
    return V[std::min(V.size() - 1, size_t(Q * double(V.size())))];
}
} // namespace

// COLOR_0 = the bbox-normalised position, so every voxel's colour is its position.
void ExpectColourIsPosition(const std::string& File, uint32_t Depth)
{
    REQUIRE_MESH(Path, File);
    Imported I;
    sbr_import_stats St{};
    sbr_import_options O{};
    O.OutStats = &St;
    ASSERT_EQ(SBR_ImportGLBFile(Path.c_str(), Depth, &O, &I.S), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_GetSceneInfo(I.S, &I.Info), SBR_OK);
    EXPECT_EQ(I.Info.HasColour, 1u);
    Mesh M = Load(Path);
    auto Ref = Reference(M, MakeRefGrid(M, Depth));
    const double Mn[3] = {St.BoundsMin.X, St.BoundsMin.Y, St.BoundsMin.Z}, Mx[3] = {St.BoundsMax.X, St.BoundsMax.Y, St.BoundsMax.Z};
    std::vector<double> Err;
    double Worst = 0;
    for (auto& KV : Ref)
    {
        sbr_ivec3 V = SBR_MortonDecode(KV.first);
        sbr_voxel_info VI{};
        ASSERT_EQ(SBR_QueryVoxel(I.S, V, &VI), SBR_OK);
        ASSERT_TRUE(VI.Occupied);
        sbrv3 C = SBR_UnpackColour(VI.Colour);
        const double Got[3] = {C.X, C.Y, C.Z};
        const int32_t VC[3] = {V.X, V.Y, V.Z};
        for (int K = 0; K < 3; ++K)
        {
            double Centre = I.Info.Origin.X * (K == 0) + I.Info.Origin.Y * (K == 1) + I.Info.Origin.Z * (K == 2) +
                            (VC[K] + 0.5) * I.Info.VoxelSize;
            double Want = (Centre - Mn[K]) / (Mx[K] - Mn[K]);
            // The surface point the colour comes from lies within the voxel (half a diagonal).
            double Tol = 0.87 * I.Info.VoxelSize / (Mx[K] - Mn[K]) + 1.0 / 255;
            double E = std::fabs(Got[K] - std::min(1.0, std::max(0.0, Want)));
            Err.push_back(E);
            Worst = std::max(Worst, E / Tol);
        }
    }
    EXPECT_LE(Worst, 1.0) << File << ": worst colour error / tolerance";
    EXPECT_LT(Percentile(Err, 0.5), 0.01);
}

TEST(ImportAttributes, BunnyColourIsPosition) { ExpectColourIsPosition("bunny_color_f32.glb", 6); }
TEST(ImportAttributes, BunnyLowresRgbColourIsPosition) { ExpectColourIsPosition("bunny_lowres_color_rgb_f32.glb", 7); }

// Colour = the area-weighted mean, over the triangles touching the voxel, of the vertex colours
// (and texture) at the triangle's closest point to the voxel centre.
void ExpectColoursMatchReference(const std::string& File, uint32_t Depth, double MedianTol, double P90Tol)
{
    REQUIRE_MESH(Path, File);
    Imported I;
    ASSERT_EQ(SBR_ImportGLBFile(Path.c_str(), Depth, nullptr, &I.S), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_GetSceneInfo(I.S, &I.Info), SBR_OK);
    Mesh M = Load(Path);
    RefGrid G = MakeRefGrid(M, Depth);
    auto Ref = Reference(M, G);
    std::vector<double> Err;
    for (auto& KV : Ref)
    {
        sbr_ivec3 V = SBR_MortonDecode(KV.first);
        const double P[3] = {V.X + 0.5, V.Y + 0.5, V.Z + 0.5};
        double Sum[3] = {0, 0, 0}, WSum = 0;
        for (uint32_t TI : KV.second)
        {
            const Tri& T = M.Tris[TI];
            double Pt[3][3];
            for (int A = 0; A < 3; ++A)
                for (int K = 0; K < 3; ++K) Pt[A][K] = (M.Verts[T.V[A]].P[K] - G.Origin[K]) / G.Voxel;
            double W[3];
            ClosestBary(P, Pt[0], Pt[1], Pt[2], W);
            double E0[3], E1[3];
            for (int K = 0; K < 3; ++K) E0[K] = Pt[1][K] - Pt[0][K], E1[K] = Pt[2][K] - Pt[0][K];
            double Cr[3] = {E0[1] * E1[2] - E0[2] * E1[1], E0[2] * E1[0] - E0[0] * E1[2], E0[0] * E1[1] - E0[1] * E1[0]};
            double Area = 0.5 * std::sqrt(Cr[0] * Cr[0] + Cr[1] * Cr[1] + Cr[2] * Cr[2]);
            const Prim& Pr = M.Prims[T.Prim];
            const Material& Mt = M.Materials[Pr.Material];
            double C[3] = {Mt.Factor[0], Mt.Factor[1], Mt.Factor[2]};
            if (Pr.HasColour)
                for (int K = 0; K < 3; ++K)
                    C[K] *= W[0] * M.Verts[T.V[0]].C[K] + W[1] * M.Verts[T.V[1]].C[K] + W[2] * M.Verts[T.V[2]].C[K];
            if (Pr.HasUV && Mt.Texture >= 0)
            {
                const Texture& Tx = M.Textures[size_t(Mt.Texture)];
                double U = W[0] * M.Verts[T.V[0]].UV[0] + W[1] * M.Verts[T.V[1]].UV[0] + W[2] * M.Verts[T.V[2]].UV[0];
                double Vv = W[0] * M.Verts[T.V[0]].UV[1] + W[1] * M.Verts[T.V[1]].UV[1] + W[2] * M.Verts[T.V[2]].UV[1];
                // Nearest texel, repeat wrapping.
                long X = long(std::floor((U - std::floor(U)) * Tx.W)) % Tx.W, Y = long(std::floor((Vv - std::floor(Vv)) * Tx.H)) % Tx.H;
                const uint8_t* Px = &Tx.RGBA[(size_t(Y) * size_t(Tx.W) + size_t(X)) * 4];
                for (int K = 0; K < 3; ++K) C[K] *= SrgbToLinear(Px[K]);
            }
            for (int K = 0; K < 3; ++K) Sum[K] += Area * C[K];
            WSum += Area;
        }
        sbr_voxel_info VI{};
        ASSERT_EQ(SBR_QueryVoxel(I.S, V, &VI), SBR_OK);
        sbrv3 Got = SBR_UnpackColour(VI.Colour);
        const double G3[3] = {Got.X, Got.Y, Got.Z};
        double E = 0;
        for (int K = 0; K < 3; ++K) E = std::max(E, std::fabs(G3[K] - Sum[K] / WSum));
        Err.push_back(E);
    }
    ASSERT_FALSE(Err.empty());
    EXPECT_LT(Percentile(Err, 0.5), MedianTol) << File;
    EXPECT_LT(Percentile(Err, 0.9), P90Tol) << File;
}

TEST(ImportAttributes, BoxVertexColors) { ExpectColoursMatchReference("BoxVertexColors.glb", 6, 0.01, 0.03); }
TEST(ImportAttributes, BunnyLowresU8Colours) { ExpectColoursMatchReference("bunny_lowres_color_u8.glb", 6, 0.01, 0.04); }
TEST(ImportAttributes, BoxTexturedMatchesTexture) { ExpectColoursMatchReference("BoxTextured.glb", 6, 0.02, 0.15); }
TEST(ImportAttributes, SpotTexturedMatchesTexture) { ExpectColoursMatchReference("spot_textured.glb", 7, 0.02, 0.1); }

TEST(ImportAttributes, FaceNormalsPointOutOfTheBox)
{
    REQUIRE_MESH(Path, "Box.glb");
    Imported I;
    ASSERT_EQ(SBR_ImportGLBFile(Path.c_str(), 5, nullptr, &I.S), SBR_OK) << SBR_GetLastError();
    // The centre of the +X face (Box.glb has vertex normals): normal (1, 0, 0).
    sbr_voxel_info VI{};
    ASSERT_EQ(SBR_QueryVoxel(I.S, sbr_ivec3{31, 16, 16}, &VI), SBR_OK);
    ASSERT_TRUE(VI.Occupied);
    EXPECT_GT(VI.Normal.X, 0.99f);
    ASSERT_EQ(SBR_QueryVoxel(I.S, sbr_ivec3{16, 0, 15}, &VI), SBR_OK);
    ASSERT_TRUE(VI.Occupied);
    EXPECT_LT(VI.Normal.Y, -0.99f);
    // Without normals in the file (bunny_lowres): face normals, unit length.
    REQUIRE_MESH(B, "bunny_lowres.glb");
    Imported J;
    ASSERT_EQ(SBR_ImportGLBFile(B.c_str(), 6, nullptr, &J.S), SBR_OK) << SBR_GetLastError();
    sbr_scene_info Info{};
    SBR_GetSceneInfo(J.S, &Info);
    EXPECT_EQ(Info.HasNormal, 1u);
}

// ---- every shared mesh: imports with SOURCES.md's triangles and bounds, or is refused ----------
namespace {
struct Expect
{
    const char* File;
    uint64_t Triangles; // 0: must be refused
    double Min[3], Max[3];
    const char* Refusal; // a word the message must contain
};
const Expect kMeshes[] = {
    {"bunny.glb", 69451, {-0.09469, 0.032987, -0.061874}, {0.061009, 0.187321, 0.0588}, nullptr},
    {"bunny_color_f32.glb", 69451, {-0.09469, 0.032987, -0.061874}, {0.061009, 0.187321, 0.0588}, nullptr},
    {"bunny_lowres.glb", 3674, {-4.95848, -0.003149, -3.72983}, {4.94885, 9.65475, 3.81064}, nullptr},
    {"bunny_lowres_color_u8.glb", 3674, {-4.95848, -0.003149, -3.72983}, {4.94885, 9.65475, 3.81064}, nullptr},
    {"bunny_lowres_color_rgb_f32.glb", 3674, {-4.95848, -0.003149, -3.72983}, {4.94885, 9.65475, 3.81064}, nullptr},
    {"bunny_draco.glb", 0, {}, {}, "KHR_draco_mesh_compression"},
    {"bunny_meshopt.glb", 0, {}, {}, "EXT_meshopt_compression"},
    {"bunny_quantized.glb", 69451, {-0.09469, 0.032987, -0.061874}, {0.061009, 0.187317, 0.0588039}, nullptr},
    {"spot_textured.glb", 5856, {-0.471552, -0.736784, -0.668909}, {0.471552, 0.953646, 1.049}, nullptr},
    {"suzanne.glb", 3936, {-1.33691, -0.974609, -0.800781}, {1.33691, 0.950195, 0.825684}, nullptr},
    {"suzanne_draco.glb", 0, {}, {}, "KHR_draco_mesh_compression"},
    {"Box.glb", 12, {-0.5, -0.5, -0.5}, {0.5, 0.5, 0.5}, nullptr},
    {"Box-gltf-separate/Box.gltf", 12, {-0.5, -0.5, -0.5}, {0.5, 0.5, 0.5}, nullptr},
    {"BoxVertexColors.glb", 12, {-0.5, -0.5, -0.5}, {0.5, 0.5, 0.5}, nullptr},
    {"BoxTextured.glb", 12, {-0.5, -0.5, -0.5}, {0.5, 0.5, 0.5}, nullptr},
    {"BoxInterleaved.glb", 12, {-0.5, -0.5, -0.5}, {0.5, 0.5, 0.5}, nullptr},
    {"Duck.glb", 4212, {-0.692985, 0.0992937, -0.613282}, {0.961799, 1.6397, 0.539252}, nullptr},
    {"Duck-gltf-separate/Duck.gltf", 4212, {-0.692985, 0.0992937, -0.613282}, {0.961799, 1.6397, 0.539252}, nullptr},
    {"Avocado.glb", 682, {-0.0212809, -4.77386e-05, -0.013809}, {0.0212809, 0.0628481, 0.013809}, nullptr},
    {"DamagedHelmet.glb", 15452, {-0.947459, -0.900974, -1.18716}, {0.942495, 0.900995, 0.812845}, nullptr},
    {"2CylinderEngine.glb", 121496, {-371.692, -180.972, -140}, {371.692, 92.0416, 128}, nullptr},
    {"2CylinderEngine-draco/2CylinderEngine.gltf", 0, {}, {}, "KHR_draco_mesh_compression"},
    {"SimpleSparseAccessor.gltf", 12, {0, 0, 0}, {6, 4, 0}, nullptr},
    {"SimpleMeshes.gltf", 2, {0, 0, 0}, {2, 1, 0}, nullptr},
    {"TriangleWithoutIndices.gltf", 1, {0, 0, 0}, {1, 1, 0}, nullptr},
};
} // namespace

TEST(ImportFiles, EverySharedMeshImportsOrIsRefused)
{
    const std::string Dir = MeshDir();
    if (!Exists(Dir)) GTEST_SKIP() << "shared meshes " << Dir << " not found (set SABRE_MESH_DIR); skipped";
    std::set<std::string> Listed;
    for (const Expect& E : kMeshes)
    {
        Listed.insert(E.File);
        const std::string Path = Dir + "/" + E.File;
        SCOPED_TRACE(E.File);
        if (!Exists(Path)) continue;
        sbr_import_stats St{};
        sbr_import_options O{};
        O.OutStats = &St;
        sbr_svo* S = nullptr;
        sbr_result R = SBR_ImportGLBFile(Path.c_str(), 6, &O, &S);
        if (!E.Triangles)
        {
            EXPECT_EQ(R, SBR_ERROR_UNSUPPORTED);
            EXPECT_EQ(S, nullptr);
            std::string Msg = SBR_GetLastError();
            EXPECT_NE(Msg.find(E.File), std::string::npos) << Msg;
            EXPECT_NE(Msg.find(E.Refusal), std::string::npos) << Msg;
            continue;
        }
        ASSERT_EQ(R, SBR_OK) << SBR_GetLastError();
        EXPECT_EQ(St.Triangles, E.Triangles);
        const double Got[6] = {St.BoundsMin.X, St.BoundsMin.Y, St.BoundsMin.Z, St.BoundsMax.X, St.BoundsMax.Y, St.BoundsMax.Z};
        double Ext = 0;
        for (int K = 0; K < 3; ++K) Ext = std::max(Ext, E.Max[K] - E.Min[K]);
        for (int K = 0; K < 3; ++K)
        {
            // SOURCES.md prints 6 significant digits.
            EXPECT_NEAR(Got[K], E.Min[K], 1e-5 * Ext + 5e-6 * std::fabs(E.Min[K])) << "min axis " << K;
            EXPECT_NEAR(Got[3 + K], E.Max[K], 1e-5 * Ext + 5e-6 * std::fabs(E.Max[K])) << "max axis " << K;
        }
        EXPECT_EQ(SBR_ValidateScene(S), SBR_OK) << SBR_GetLastError();
        SBR_DestroyScene(S);
    }
    // A new mesh in the folder must be added to this table.
    std::vector<std::string> Stack = {""};
    while (!Stack.empty())
    {
        std::string Rel = Stack.back();
        Stack.pop_back();
        DIR* D = opendir((Dir + "/" + Rel).c_str());
        if (!D) continue;
        while (dirent* En = readdir(D))
        {
            std::string N = En->d_name;
            if (N == "." || N == "..") continue;
            std::string R = Rel.empty() ? N : Rel + "/" + N;
            struct stat St;
            if (::stat((Dir + "/" + R).c_str(), &St) == 0 && S_ISDIR(St.st_mode))
            {
                Stack.push_back(R);
            }
            else if ((N.size() > 4 && N.substr(N.size() - 4) == ".glb") || (N.size() > 5 && N.substr(N.size() - 5) == ".gltf"))
            {
                EXPECT_TRUE(Listed.count(R)) << R << " is not in the SOURCES.md table of this test";
            }
        }
        closedir(D);
    }
}

// ---- crafted and broken files ------------------------------------------------------------------
namespace {
template <typename T>
void Append(std::vector<uint8_t>& B, const std::vector<T>& V)
{
    const uint8_t* P = reinterpret_cast<const uint8_t*>(V.data());
    B.insert(B.end(), P, P + V.size() * sizeof(T));
}
void WriteFile(const std::string& Path, const std::string& S) { std::ofstream(Path, std::ios::binary) << S; }

// A .gltf with one primitive: float positions, optional uint16 indices, all in one data URI.
std::string TriangleGltf(const std::vector<float>& Pos, const std::vector<uint16_t>& Idx, int Mode = 4,
                         const std::string& Extra = "", int IndexCount = -1, int PosCount = -1)
{
    std::vector<uint8_t> Buf;
    Append(Buf, Pos);
    size_t PosBytes = Buf.size();
    Append(Buf, Idx);
    while (Buf.size() % 4) Buf.push_back(0);
    std::string J = "{\"asset\":{\"version\":\"2.0\"},\"scene\":0,\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0}],";
    J += "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0}" + std::string(Idx.empty() ? "" : ",\"indices\":1") +
         ",\"mode\":" + std::to_string(Mode) + "}]}],";
    J += "\"buffers\":[{\"byteLength\":" + std::to_string(Buf.size()) + ",\"uri\":\"data:application/octet-stream;base64," +
         sbr_test::Base64(Buf) + "\"}],";
    J += "\"bufferViews\":[{\"buffer\":0,\"byteOffset\":0,\"byteLength\":" + std::to_string(PosBytes) + "}";
    if (!Idx.empty())
        J += ",{\"buffer\":0,\"byteOffset\":" + std::to_string(PosBytes) + ",\"byteLength\":" + std::to_string(Idx.size() * 2) + "}";
    J += "],\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"type\":\"VEC3\",\"count\":" +
         std::to_string(PosCount >= 0 ? PosCount : int(Pos.size() / 3)) + "}";
    if (!Idx.empty())
        J += ",{\"bufferView\":1,\"componentType\":5123,\"type\":\"SCALAR\",\"count\":" +
             std::to_string(IndexCount >= 0 ? IndexCount : int(Idx.size())) + "}";
    J += "]" + Extra + "}";
    return J;
}

sbr_result ImportText(const std::string& Name, const std::string& Text, uint32_t Depth = 5, std::string* Msg = nullptr,
                      sbr_import_stats* St = nullptr)
{
    const std::string P = TempPath(Name);
    WriteFile(P, Text);
    sbr_import_options O{};
    O.OutStats = St;
    sbr_svo* S = nullptr;
    sbr_result R = SBR_ImportGLBFile(P.c_str(), Depth, &O, &S);
    if (Msg) *Msg = SBR_GetLastError();
    if (R == SBR_OK)
    {
        EXPECT_NE(S, nullptr);
    }
    else
    {
        EXPECT_EQ(S, nullptr);
        EXPECT_NE(std::string(SBR_GetLastError()).find(Name), std::string::npos) << SBR_GetLastError();
    }
    SBR_DestroyScene(S);
    return R;
}
const std::vector<float> kQuad = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
} // namespace

TEST(ImportErrors, CraftedQuadImports)
{
    sbr_import_stats St{};
    EXPECT_EQ(ImportText("quad.gltf", TriangleGltf(kQuad, {0, 1, 2, 0, 2, 3}), 5, nullptr, &St), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(St.Triangles, 2u);
    // Strip and fan give the same two triangles (up to order), so the same voxels.
    sbr_import_stats S2{}, S3{};
    EXPECT_EQ(ImportText("strip.gltf", TriangleGltf(kQuad, {0, 1, 3, 2}, 5), 5, nullptr, &S2), SBR_OK);
    EXPECT_EQ(ImportText("fan.gltf", TriangleGltf(kQuad, {0, 1, 2, 3}, 6), 5, nullptr, &S3), SBR_OK);
    EXPECT_EQ(S2.Triangles, 2u);
    EXPECT_EQ(S3.Triangles, 2u);
    EXPECT_EQ(S2.Voxels, St.Voxels);
    EXPECT_EQ(S3.Voxels, St.Voxels);
    EXPECT_EQ(St.Voxels, 32u * 32u * 2u); // the plane z = 0 touches the two layers around it... clipped: z >= 0
}

TEST(ImportErrors, BadInputIsRefusedWithAReason)
{
    std::string M;
    sbr_svo* S = nullptr;
    EXPECT_EQ(SBR_ImportGLBFile(TempPath("does-not-exist.glb").c_str(), 6, nullptr, &S), SBR_ERROR_IO);
    EXPECT_NE(std::string(SBR_GetLastError()).find("does-not-exist.glb"), std::string::npos);
    EXPECT_EQ(SBR_ImportGLBFile(nullptr, 6, nullptr, &S), SBR_ERROR_NULL_POINTER);
    EXPECT_EQ(ImportText("empty.glb", ""), SBR_ERROR_CORRUPT);
    EXPECT_EQ(ImportText("garbage.gltf", "{\"asset\": [1, 2,"), SBR_ERROR_CORRUPT);
    EXPECT_EQ(ImportText("notjson.gltf", std::string(1000, '[')), SBR_ERROR_CORRUPT);
    // Index out of range.
    EXPECT_EQ(ImportText("badindex.gltf", TriangleGltf(kQuad, {0, 1, 7, 0, 2, 3}), 5, &M), SBR_ERROR_CORRUPT);
    EXPECT_NE(M.find("out of range"), std::string::npos) << M;
    // Accessor larger than its buffer view.
    EXPECT_EQ(ImportText("badaccessor.gltf", TriangleGltf(kQuad, {0, 1, 2}, 4, "", 3, 1000000), 5, &M), SBR_ERROR_CORRUPT);
    EXPECT_NE(M.find("accessor 0"), std::string::npos) << M;
    EXPECT_EQ(ImportText("badcount.gltf", TriangleGltf(kQuad, {0, 1, 2}, 4, "", 2000000000), 5, &M), SBR_ERROR_CORRUPT);
    // NaN vertex.
    std::vector<float> Nan = kQuad;
    Nan[4] = std::nanf("");
    EXPECT_EQ(ImportText("nan.gltf", TriangleGltf(Nan, {0, 1, 2}), 5, &M), SBR_ERROR_CORRUPT);
    EXPECT_NE(M.find("non-finite"), std::string::npos) << M;
    // Only zero-area triangles; no triangles (points); no meshes at all.
    EXPECT_EQ(ImportText("degenerate.gltf", TriangleGltf(kQuad, {0, 1, 1, 2, 2, 2}), 5, &M), SBR_ERROR_CORRUPT);
    EXPECT_NE(M.find("zero area"), std::string::npos) << M;
    EXPECT_EQ(ImportText("points.gltf", TriangleGltf(kQuad, {0, 1, 2}, 0), 5, &M), SBR_ERROR_CORRUPT);
    EXPECT_NE(M.find("no triangles"), std::string::npos) << M;
    // Some zero-area triangles among real ones are skipped and counted.
    sbr_import_stats St{};
    EXPECT_EQ(ImportText("somedegenerate.gltf", TriangleGltf(kQuad, {0, 1, 2, 0, 0, 0}), 5, nullptr, &St), SBR_OK);
    EXPECT_EQ(St.DegenerateTriangles, 1u);
    // Unsupported required extension.
    std::string J = TriangleGltf(kQuad, {0, 1, 2});
    J.insert(J.size() - 1, ",\"extensionsRequired\":[\"KHR_draco_mesh_compression\"],\"extensionsUsed\":[\"KHR_draco_mesh_compression\"]");
    EXPECT_EQ(ImportText("draco.gltf", J, 5, &M), SBR_ERROR_UNSUPPORTED);
    // A node cycle.
    std::string C = TriangleGltf(kQuad, {0, 1, 2});
    C.replace(C.find("\"nodes\":[{\"mesh\":0}]"), 20, "\"nodes\":[{\"mesh\":0,\"children\":[1]},{\"children\":[0]}]");
    EXPECT_EQ(ImportText("cycle.gltf", C, 5, &M), SBR_ERROR_CORRUPT);
    // Missing external buffer.
    std::string X = TriangleGltf(kQuad, {0, 1, 2});
    size_t U = X.find("data:application");
    X.replace(U, X.find('"', U) - U, "missing.bin");
    EXPECT_NE(ImportText("external.gltf", X, 5, &M), SBR_OK);
    EXPECT_NE(M.find("missing.bin"), std::string::npos) << M;
    EXPECT_EQ(SBR_ImportGLBFile(TempPath("quad.gltf").c_str(), 0, nullptr, &S), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(SBR_ImportGLBFile(TempPath("quad.gltf").c_str(), 21, nullptr, &S), SBR_ERROR_INVALID_ARGUMENT);
}

TEST(ImportErrors, TruncatedAndCorruptGlb)
{
    REQUIRE_MESH(Path, "Duck.glb");
    std::ifstream F(Path, std::ios::binary);
    std::string All((std::istreambuf_iterator<char>(F)), std::istreambuf_iterator<char>());
    for (size_t Cut : {size_t(3), size_t(12), size_t(20), size_t(100), All.size() / 2, All.size() - 1})
        EXPECT_NE(ImportText("truncated.glb", All.substr(0, Cut)), SBR_OK) << "cut at " << Cut;
    // Flip bytes all over the file: any result but a crash (most are refused).
    uint64_t State = 99;
    for (int I = 0; I < 40; ++I)
    {
        std::string B = All;
        for (int K = 0; K < 8; ++K)
        {
            State ^= State << 13, State ^= State >> 7, State ^= State << 17;
            B[size_t(State % B.size())] ^= char(1 + State % 255);
        }
        ImportText("flipped.glb", B, 4);
    }
}

TEST(ImportErrors, HugeTextureIsRefusedBeforeDecoding)
{
    // A PNG header claiming 60000 x 60000 pixels, as the base colour texture of a textured quad.
    std::vector<uint8_t> Png = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A, 0, 0, 0, 13, 'I', 'H', 'D', 'R',
                                0, 0, 0xEA, 0x60, 0, 0, 0xEA, 0x60, 8, 6, 0, 0, 0, 0, 0, 0, 0};
    std::string J = TriangleGltf(kQuad, {0, 1, 2});
    const std::string Attr = "\"attributes\":{\"POSITION\":0}";
    J.replace(J.find(Attr), Attr.size(), "\"attributes\":{\"POSITION\":0,\"TEXCOORD_0\":2},\"material\":0");
    // TEXCOORD_0: a VEC2 view of the position bytes (any numbers do).
    size_t A = J.find("\"accessors\":[");
    size_t End = J.find(']', A);
    J.insert(End, ",{\"bufferView\":0,\"componentType\":5126,\"type\":\"VEC2\",\"count\":4}");
    J.insert(J.size() - 1, ",\"materials\":[{\"pbrMetallicRoughness\":{\"baseColorTexture\":{\"index\":0}}}],"
                           "\"textures\":[{\"source\":0}],\"images\":[{\"uri\":\"data:image/png;base64," +
                               sbr_test::Base64(Png) + "\"}]");
    std::string M;
    EXPECT_EQ(ImportText("hugepng.gltf", J, 5, &M), SBR_ERROR_UNSUPPORTED);
    EXPECT_NE(M.find("60000"), std::string::npos) << M;
}

TEST(ImportOptions, ProgressCancelAndFlags)
{
    REQUIRE_MESH(Path, "Duck.glb");
    struct Log
    {
        std::vector<double> F;
        int CancelAt = -1;
    } L;
    auto Cb = [](double F, void* U) -> int {
        auto* Lg = static_cast<Log*>(U);
        Lg->F.push_back(F);
        return Lg->CancelAt >= 0 && int(Lg->F.size()) > Lg->CancelAt;
    };
    sbr_import_options O{};
    O.Progress = Cb;
    O.ProgressUserData = &L;
    sbr_svo* S = nullptr;
    ASSERT_EQ(SBR_ImportGLBFile(Path.c_str(), 7, &O, &S), SBR_OK) << SBR_GetLastError();
    SBR_DestroyScene(S);
    ASSERT_GE(L.F.size(), 3u);
    EXPECT_EQ(L.F.front(), 0.0);
    EXPECT_EQ(L.F.back(), 1.0);
    EXPECT_TRUE(std::is_sorted(L.F.begin(), L.F.end()));
    L.F.clear();
    L.CancelAt = 1;
    S = nullptr;
    EXPECT_EQ(SBR_ImportGLBFile(Path.c_str(), 7, &O, &S), SBR_ERROR_CANCELLED);
    EXPECT_EQ(S, nullptr);
    // No attributes; limits.
    sbr_import_options N{};
    N.Flags = SBR_IMPORT_NO_COLOUR | SBR_IMPORT_NO_NORMAL;
    ASSERT_EQ(SBR_ImportGLBFile(Path.c_str(), 6, &N, &S), SBR_OK);
    sbr_scene_info Info{};
    SBR_GetSceneInfo(S, &Info);
    EXPECT_EQ(Info.HasColour, 0u);
    EXPECT_EQ(Info.HasNormal, 0u);
    SBR_DestroyScene(S);
    // Solid without attributes; a solid past MaxVoxels is refused.
    N.Flags = SBR_IMPORT_SOLID | SBR_IMPORT_NO_COLOUR | SBR_IMPORT_NO_NORMAL;
    sbr_import_stats SSt{};
    N.OutStats = &SSt;
    ASSERT_EQ(SBR_ImportGLBFile(Path.c_str(), 6, &N, &S), SBR_OK) << SBR_GetLastError();
    SBR_GetSceneInfo(S, &Info);
    EXPECT_EQ(Info.HasColour, 0u);
    sbr_scene_stats SS{};
    SBR_GetSceneStats(S, &SS);
    EXPECT_EQ(SS.Voxels, SSt.Voxels);
    EXPECT_LT(SS.Leaves, SS.Voxels); // the inside merges into coarse leaves
    EXPECT_EQ(SBR_ValidateScene(S), SBR_OK);
    SBR_DestroyScene(S);
    N.OutStats = nullptr;
    N.MaxVoxels = 1000;
    EXPECT_EQ(SBR_ImportGLBFile(Path.c_str(), 8, &N, &S), SBR_ERROR_OUT_OF_MEMORY);
    EXPECT_EQ(S, nullptr);
    N.MaxVoxels = 0;
    N.Flags = 0;
    N.MaxVoxels = 1000;
    EXPECT_EQ(SBR_ImportGLBFile(Path.c_str(), 8, &N, &S), SBR_ERROR_OUT_OF_MEMORY);
    EXPECT_NE(std::string(SBR_GetLastError()).find("MaxVoxels"), std::string::npos);
    // Depth 20 of a box: refused from the area alone, at once.
    REQUIRE_MESH(Box, "Box.glb");
    EXPECT_EQ(SBR_ImportGLBFile(Box.c_str(), 20, nullptr, &S), SBR_ERROR_OUT_OF_MEMORY);
    // A bounds override: the grid spans a box twice the size.
    N = sbr_import_options{};
    N.Flags = SBR_IMPORT_BOUNDS;
    N.BoundsMin = sbr_dvec3{-1, -1, -1};
    N.BoundsMax = sbr_dvec3{1, 1, 1};
    ASSERT_EQ(SBR_ImportGLBFile(Box.c_str(), 5, &N, &S), SBR_OK) << SBR_GetLastError();
    SBR_GetSceneInfo(S, &Info);
    EXPECT_DOUBLE_EQ(Info.VoxelSize, 2.0 / 32);
    SBR_DestroyScene(S);
}

// ---- solid fill ----------------------------------------------------------------------------------
namespace {
// An independent inside test: a ray from the point in a fixed, generic (tilted) direction, against
// every triangle (Moeller-Trumbore), odd number of hits = inside. Triangles are only pre-filtered
// by the bounding box of their projection along the ray into 2D bins; the 3D test decides.
struct RayRef
{
    static constexpr double kA = 0.0123, kB = 0.0371; // direction (kA, kB, 1)
    std::vector<std::array<double, 9>> T;
    double Lo[2], Hi[2];
    int Bins = 32;
    std::vector<std::vector<uint32_t>> Bin;
    void Shear(const double* P, double& U, double& V) const { U = P[0] - kA * P[2], V = P[1] - kB * P[2]; }
    RayRef(const Mesh& M, const RefGrid& G)
    {
        for (const Tri& Tr : M.Tris)
        {
            std::array<double, 9> A;
            for (int V = 0; V < 3; ++V)
                for (int K = 0; K < 3; ++K) A[size_t(V * 3 + K)] = (M.Verts[Tr.V[V]].P[K] - G.Origin[K]) / G.Voxel;
            T.push_back(A);
        }
        Lo[0] = Lo[1] = 1e300, Hi[0] = Hi[1] = -1e300;
        for (auto& A : T)
            for (int V = 0; V < 3; ++V)
            {
                double U, W;
                Shear(&A[size_t(V * 3)], U, W);
                Lo[0] = std::min(Lo[0], U), Hi[0] = std::max(Hi[0], U), Lo[1] = std::min(Lo[1], W), Hi[1] = std::max(Hi[1], W);
            }
        Bin.resize(size_t(Bins * Bins));
        for (uint32_t I = 0; I < T.size(); ++I)
        {
            double Mn[2] = {1e300, 1e300}, Mx[2] = {-1e300, -1e300};
            for (int V = 0; V < 3; ++V)
            {
                double UV[2];
                Shear(&T[I][size_t(V * 3)], UV[0], UV[1]);
                for (int K = 0; K < 2; ++K) Mn[K] = std::min(Mn[K], UV[K]), Mx[K] = std::max(Mx[K], UV[K]);
            }
            int B0[2], B1[2];
            for (int K = 0; K < 2; ++K) B0[K] = BinOf(Mn[K], K), B1[K] = BinOf(Mx[K], K);
            for (int Y = B0[1]; Y <= B1[1]; ++Y)
                for (int X = B0[0]; X <= B1[0]; ++X) Bin[size_t(Y * Bins + X)].push_back(I);
        }
    }
    int BinOf(double V, int K) const
    {
        double F = (V - Lo[K]) / (Hi[K] - Lo[K] + 1e-9) * Bins;
        return std::min(Bins - 1, std::max(0, int(std::floor(F))));
    }
    bool Inside(const double P[3]) const
    {
        double U, W;
        Shear(P, U, W);
        if (U < Lo[0] || U > Hi[0] || W < Lo[1] || W > Hi[1]) return false;
        const double D[3] = {kA, kB, 1};
        int Hits = 0;
        for (uint32_t I : Bin[size_t(BinOf(W, 1) * Bins + BinOf(U, 0))])
        {
            const double* A = &T[I][0];
            double E1[3], E2[3], S[3], Pv[3], Qv[3];
            for (int K = 0; K < 3; ++K) E1[K] = A[3 + K] - A[K], E2[K] = A[6 + K] - A[K], S[K] = P[K] - A[K];
            Pv[0] = D[1] * E2[2] - D[2] * E2[1], Pv[1] = D[2] * E2[0] - D[0] * E2[2], Pv[2] = D[0] * E2[1] - D[1] * E2[0];
            const double Det = E1[0] * Pv[0] + E1[1] * Pv[1] + E1[2] * Pv[2];
            if (Det == 0) continue;
            const double Bu = (S[0] * Pv[0] + S[1] * Pv[1] + S[2] * Pv[2]) / Det;
            if (Bu < 0 || Bu > 1) continue;
            Qv[0] = S[1] * E1[2] - S[2] * E1[1], Qv[1] = S[2] * E1[0] - S[0] * E1[2], Qv[2] = S[0] * E1[1] - S[1] * E1[0];
            const double Bv = (D[0] * Qv[0] + D[1] * Qv[1] + D[2] * Qv[2]) / Det;
            if (Bv < 0 || Bu + Bv > 1) continue;
            const double Tt = (E2[0] * Qv[0] + E2[1] * Qv[1] + E2[2] * Qv[2]) / Det;
            if (Tt > 0) ++Hits;
        }
        return Hits & 1;
    }
};

// The solid scene holds exactly the surface voxels (brute force) and the voxels whose centre the
// ray reference finds inside; wholly inside regions are coarse leaves.
void ExpectSolidMatches(const std::string& Path, uint32_t Depth, bool Closed)
{
    Mesh M = Load(Path);
    ASSERT_FALSE(M.Tris.empty());
    const RefGrid G = MakeRefGrid(M, Depth);
    const auto Surface = Reference(M, G);
    const RayRef Ray(M, G);
    Imported I;
    sbr_import_stats St{};
    sbr_import_options O{};
    O.Flags = SBR_IMPORT_SOLID;
    O.OutStats = &St;
    ASSERT_EQ(SBR_ImportGLBFile(Path.c_str(), Depth, &O, &I.S), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(SBR_ValidateScene(I.S), SBR_OK) << SBR_GetLastError();
    if (Closed)
    {
        EXPECT_EQ(St.OpenColumns, 0u) << Path;
    }
    uint64_t Want = 0, Missing = 0, Extra = 0, Inside = 0;
    for (int64_t Z = 0; Z < G.N; ++Z)
        for (int64_t Y = 0; Y < G.N; ++Y)
            for (int64_t X = 0; X < G.N; ++X)
            {
                const bool Surf = Surface.count(Code(X, Y, Z)) != 0;
                const double C[3] = {X + 0.5, Y + 0.5, Z + 0.5};
                const bool In = !Surf && Ray.Inside(C);
                Inside += In;
                sbr_voxel_info VI{};
                ASSERT_EQ(SBR_QueryVoxel(I.S, sbr_ivec3{int32_t(X), int32_t(Y), int32_t(Z)}, &VI), SBR_OK);
                const bool Expect = Surf || In;
                Want += Expect;
                if (Closed)
                {
                    Missing += Expect && !VI.Occupied;
                    Extra += !Expect && VI.Occupied;
                }
                else
                {
                    // Holes: the importer may leave columns hollow, never fills outside.
                    Missing += Surf && !VI.Occupied;
                    Extra += !Expect && VI.Occupied;
                }
            }
    EXPECT_EQ(Missing, 0u) << Path << " at " << G.N << "^3";
    EXPECT_EQ(Extra, 0u) << Path << " at " << G.N << "^3";
    EXPECT_GT(Inside, Surface.size() / 4) << "the mesh has an inside";
    sbr_scene_stats SS{};
    ASSERT_EQ(SBR_GetSceneStats(I.S, &SS), SBR_OK);
    if (Closed)
    {
        EXPECT_EQ(SS.Voxels, Want);
        EXPECT_EQ(St.Voxels, Want);
    }
    // Coarse leaves: far fewer leaves than voxels once the inside is large.
    EXPECT_LT(SS.Leaves * (Depth >= 6 ? 2 : 1), SS.Voxels) << "coarse leaves expected";
    std::printf("  %s solid %lld^3: %llu voxels (%llu inside), %llu leaves, %llu nodes, %llu open columns\n",
                Path.c_str(), (long long)G.N, (unsigned long long)SS.Voxels, (unsigned long long)Inside,
                (unsigned long long)SS.Leaves, (unsigned long long)SS.Nodes, (unsigned long long)St.OpenColumns);
}

// A closed icosphere (subdivided icosahedron), radius R around (0.1, -0.2, 0.3), as a .gltf.
std::string Icosphere(int Subdiv, double R)
{
    const double T = (1 + std::sqrt(5.0)) / 2;
    std::vector<std::array<double, 3>> V = {{-1, T, 0}, {1, T, 0}, {-1, -T, 0}, {1, -T, 0}, {0, -1, T}, {0, 1, T},
                                            {0, -1, -T}, {0, 1, -T}, {T, 0, -1}, {T, 0, 1}, {-T, 0, -1}, {-T, 0, 1}};
    std::vector<std::array<int, 3>> F = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                                         {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
                                         {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
    for (int S = 0; S < Subdiv; ++S)
    {
        std::map<std::pair<int, int>, int> Mid;
        auto Get = [&](int A, int B) {
            auto K = std::make_pair(std::min(A, B), std::max(A, B));
            auto It = Mid.find(K);
            if (It != Mid.end()) return It->second;
            V.push_back({(V[size_t(A)][0] + V[size_t(B)][0]) / 2, (V[size_t(A)][1] + V[size_t(B)][1]) / 2,
                         (V[size_t(A)][2] + V[size_t(B)][2]) / 2});
            return Mid[K] = int(V.size() - 1);
        };
        std::vector<std::array<int, 3>> G;
        for (auto& Tr : F)
        {
            int A = Get(Tr[0], Tr[1]), B = Get(Tr[1], Tr[2]), C = Get(Tr[2], Tr[0]);
            G.push_back({Tr[0], A, C}), G.push_back({Tr[1], B, A}), G.push_back({Tr[2], C, B}), G.push_back({A, B, C});
        }
        F = G;
    }
    std::vector<float> Pos;
    for (auto& P : V)
    {
        double L = std::sqrt(P[0] * P[0] + P[1] * P[1] + P[2] * P[2]);
        Pos.push_back(float(0.1 + R * P[0] / L)), Pos.push_back(float(-0.2 + R * P[1] / L)), Pos.push_back(float(0.3 + R * P[2] / L));
    }
    std::vector<uint16_t> Idx;
    for (auto& Tr : F)
        for (int K : Tr) Idx.push_back(uint16_t(K));
    return TriangleGltf(Pos, Idx);
}
} // namespace

TEST(ImportSolid, BoxMatchesRayReference64)
{
    REQUIRE_MESH(Path, "Box.glb");
    ExpectSolidMatches(Path, 6, true);
}
TEST(ImportSolid, BunnyLowresMatchesRayReference64)
{
    REQUIRE_MESH(Path, "bunny_lowres.glb");
    ExpectSolidMatches(Path, 6, true);
}
TEST(ImportSolid, DuckMatchesRayReference64)
{
    REQUIRE_MESH(Path, "Duck.glb");
    ExpectSolidMatches(Path, 6, true);
}
TEST(ImportSolid, IcosphereMatchesRayReference)
{
    const std::string P = TempPath("icosphere.gltf");
    WriteFile(P, Icosphere(3, 0.75));
    ExpectSolidMatches(P, 6, true);
    ExpectSolidMatches(P, 4, true);  // small depths: cells are voxels
    ExpectSolidMatches(P, 7, true);  // bricks wholly inside: coarse cells
}

TEST(ImportSolid, OpenMeshStaysHollow)
{
    // One quad: every column crosses it once (odd: a hole), so the solid is the surface alone.
    sbr_import_stats A{}, B{};
    ASSERT_EQ(ImportText("quad_surface.gltf", TriangleGltf(kQuad, {0, 1, 2, 0, 2, 3}), 5, nullptr, &A), SBR_OK);
    const std::string P = TempPath("quad_solid.gltf");
    WriteFile(P, TriangleGltf(kQuad, {0, 1, 2, 0, 2, 3}));
    sbr_import_options O{};
    O.Flags = SBR_IMPORT_SOLID;
    O.OutStats = &B;
    Imported I;
    ASSERT_EQ(SBR_ImportGLBFile(P.c_str(), 5, &O, &I.S), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(B.Voxels, A.Voxels);
    EXPECT_EQ(B.OpenColumns, 32u * 32u);
}

TEST(ImportSolid, BoundsInsideTheMeshAreAllInside)
{
    // The grid lies wholly inside the sphere: no surface in it, every voxel inside, one colour,
    // so the scene is a handful of coarse leaves.
    const std::string P = TempPath("icosphere_inside.gltf");
    WriteFile(P, Icosphere(2, 0.75));
    sbr_import_options O{};
    O.Flags = SBR_IMPORT_SOLID | SBR_IMPORT_BOUNDS;
    O.BoundsMin = sbr_dvec3{0.0, -0.3, 0.2};
    O.BoundsMax = sbr_dvec3{0.2, -0.1, 0.4};
    Imported I;
    ASSERT_EQ(SBR_ImportGLBFile(P.c_str(), 7, &O, &I.S), SBR_OK) << SBR_GetLastError();
    sbr_scene_stats SS{};
    ASSERT_EQ(SBR_GetSceneStats(I.S, &SS), SBR_OK);
    EXPECT_EQ(SS.Voxels, uint64_t(1) << 21);
    EXPECT_LE(SS.Leaves, 8u);
    EXPECT_EQ(SBR_ValidateScene(I.S), SBR_OK);
    // Without the solid flag there is nothing to import there.
    O.Flags = SBR_IMPORT_BOUNDS;
    sbr_svo* S = nullptr;
    EXPECT_EQ(SBR_ImportGLBFile(P.c_str(), 7, &O, &S), SBR_ERROR_INVALID_ARGUMENT);
}

// KHR_texture_transform: a quad with uv = (x, y), a 2x2 NEAREST texture, and offset, rotation,
// scale and a texCoord override; every voxel's colour is the texel at the transformed uv
// (uv' = (sx cos u + sy sin v + ox, -sx sin u + sy cos v + oy): the extension's example, offset
// (0, 1), rotation 90 degrees, scale 0.5, maps the quad onto the image's lower left quadrant).
TEST(ImportAttributes, TextureTransform)
{
    const uint8_t Texels[16] = {255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255, 255, 255, 255, 255, 255}; // red green / blue white
    const std::string Png = TempPath("tt.png");
    ASSERT_EQ(SBR_WritePNG(Png.c_str(), Texels, 2, 2), SBR_OK);
    std::ifstream In(Png, std::ios::binary);
    const std::vector<uint8_t> PngBytes((std::istreambuf_iterator<char>(In)), std::istreambuf_iterator<char>());
    struct Case
    {
        const char* Ext; // the extension object ("" for none)
        double Ox, Oy, Rot, Sx, Sy;
        bool UseSet1; // texCoord override to TEXCOORD_1 (= (y, 0))
    };
    const Case Cases[] = {{"", 0, 0, 0, 1, 1, false},
                          {"\"offset\":[0.5,0.25]", 0.5, 0.25, 0, 1, 1, false},
                          {"\"offset\":[0,1],\"rotation\":1.5707963267948966,\"scale\":[0.5,0.5]", 0, 1, 1.5707963267948966, 0.5, 0.5, false},
                          {"\"rotation\":0.7,\"scale\":[1.5,-1],\"texCoord\":1", 0, 0, 0.7, 1.5, -1, true}};
    for (const Case& C : Cases)
    {
        std::string J = TriangleGltf(kQuad, {0, 1, 2, 0, 2, 3});
        const std::string Attr = "\"attributes\":{\"POSITION\":0}";
        J.replace(J.find(Attr), Attr.size(), "\"attributes\":{\"POSITION\":0,\"TEXCOORD_0\":2,\"TEXCOORD_1\":3},\"material\":0");
        // TEXCOORD_0 = (x, y): the positions read with a 12-byte stride; TEXCOORD_1 = (y, z) =
        // (y, 0): the same view 4 bytes on.
        size_t BV = J.find("\"bufferViews\":[");
        J.insert(J.find(']', BV), ",{\"buffer\":0,\"byteOffset\":0,\"byteLength\":48,\"byteStride\":12}");
        size_t A = J.find("\"accessors\":[");
        J.insert(J.find(']', A), ",{\"bufferView\":2,\"componentType\":5126,\"type\":\"VEC2\",\"count\":4},"
                                 "{\"bufferView\":2,\"byteOffset\":4,\"componentType\":5126,\"type\":\"VEC2\",\"count\":4}");
        std::string Tex = "{\"index\":0";
        if (*C.Ext) Tex += std::string(",\"extensions\":{\"KHR_texture_transform\":{") + C.Ext + "}}";
        Tex += "}";
        J.insert(J.size() - 1, ",\"extensionsUsed\":[\"KHR_texture_transform\"],\"extensionsRequired\":[\"KHR_texture_transform\"],"
                               "\"materials\":[{\"pbrMetallicRoughness\":{\"baseColorTexture\":" + Tex + "}}],"
                               "\"samplers\":[{\"magFilter\":9728,\"minFilter\":9728}],"
                               "\"textures\":[{\"source\":0,\"sampler\":0}],\"images\":[{\"uri\":\"data:image/png;base64," +
                                   sbr_test::Base64(PngBytes) + "\"}]");
        const std::string P = TempPath("texture_transform.gltf");
        WriteFile(P, J);
        Imported I;
        ASSERT_EQ(SBR_ImportGLBFile(P.c_str(), 5, nullptr, &I.S), SBR_OK) << SBR_GetLastError();
        int Checked = 0, Bad = 0;
        for (int Y = 0; Y < 32; ++Y)
            for (int X = 0; X < 32; ++X)
            {
                // The quad spans the whole grid in x and y; uv = the voxel centre's (x, y).
                const double X0 = (X + 0.5) / 32, Y0 = (Y + 0.5) / 32;
                const double U = C.UseSet1 ? Y0 : X0, V = C.UseSet1 ? 0.0 : Y0;
                const double Cs = std::cos(C.Rot), Sn = std::sin(C.Rot);
                const double Ut = C.Sx * Cs * U + C.Sy * Sn * V + C.Ox, Vt = -C.Sx * Sn * U + C.Sy * Cs * V + C.Oy;
                const double Fu = (Ut - std::floor(Ut)) * 2, Fv = (Vt - std::floor(Vt)) * 2; // texel space, repeat
                // Skip voxels whose uv footprint (a voxel: 1/32, stretched by at most 2) meets a texel edge.
                auto Near = [](double F) { double D = F - std::floor(F); return D < 0.15 || D > 0.85; };
                if (Near(Fu) || Near(Fv)) continue;
                const int Tx = int(Fu) % 2, Ty = int(Fv) % 2;
                const uint8_t* Want = &Texels[(Ty * 2 + Tx) * 4];
                sbr_voxel_info VI{};
                ASSERT_EQ(SBR_QueryVoxel(I.S, sbr_ivec3{X, Y, 16}, &VI), SBR_OK);
                ASSERT_TRUE(VI.Occupied);
                const sbrv3 Got = SBR_UnpackColour(VI.Colour);
                const double G[3] = {Got.X, Got.Y, Got.Z};
                bool Ok = true;
                for (int K = 0; K < 3; ++K) Ok = Ok && std::fabs(G[K] - Want[K] / 255.0) < 0.01;
                Bad += !Ok;
                ++Checked;
            }
        EXPECT_GT(Checked, 200) << C.Ext;
        EXPECT_EQ(Bad, 0) << C.Ext;
    }
}

// ---- which files a .gltf may read, and the import's messages --------------------------------
namespace {

// The buffer TriangleGltf embeds for kQuad and two triangles, as bytes.
std::string QuadBuffer()
{
    std::vector<uint8_t> Buf;
    Append(Buf, kQuad);
    Append(Buf, std::vector<uint16_t>{0, 1, 2, 0, 2, 3});
    return std::string(Buf.begin(), Buf.end());
}

// The two-triangle quad with its buffer at Uri instead of a data URI.
std::string QuadWithBufferUri(const std::string& Uri)
{
    std::string J = TriangleGltf(kQuad, {0, 1, 2, 0, 2, 3});
    const size_t U = J.find("data:application");
    J.replace(U, J.find('"', U) - U, Uri);
    return J;
}

// The quad textured by the image at Uri (TEXCOORD_0 reads the position bytes).
std::string QuadWithImageUri(const std::string& Uri)
{
    std::string J = TriangleGltf(kQuad, {0, 1, 2, 0, 2, 3});
    const std::string Attr = "\"attributes\":{\"POSITION\":0}";
    J.replace(J.find(Attr), Attr.size(), "\"attributes\":{\"POSITION\":0,\"TEXCOORD_0\":2},\"material\":0");
    const size_t A = J.find("\"accessors\":[");
    J.insert(J.find(']', A), ",{\"bufferView\":0,\"componentType\":5126,\"type\":\"VEC2\",\"count\":4}");
    J.insert(J.size() - 1, ",\"materials\":[{\"pbrMetallicRoughness\":{\"baseColorTexture\":{\"index\":0}}}],"
                           "\"textures\":[{\"source\":0}],\"images\":[{\"uri\":\"" + Uri + "\"}]");
    return J;
}

// A 1 x 1 PNG (stored zlib block), made here from the format's definition.
std::string TinyPng()
{
    auto Crc = [](const std::string& S) {
        uint32_t C = 0xFFFFFFFFu;
        for (unsigned char B : S)
        {
            C ^= B;
            for (int K = 0; K < 8; ++K) C = (C >> 1) ^ (0xEDB88320u & (0u - (C & 1u)));
        }
        return ~C;
    };
    auto Be = [](uint32_t V) { return std::string{char(V >> 24), char(V >> 16), char(V >> 8), char(V)}; };
    auto Chunk = [&](const std::string& Type, const std::string& Data) {
        return Be(uint32_t(Data.size())) + Type + Data + Be(Crc(Type + Data));
    };
    const std::string Raw = std::string("\0\xC0\xC0\xC0\xFF", 5); // filter 0, one RGBA pixel
    uint32_t A = 1, B = 0;
    for (unsigned char C : Raw) A = (A + C) % 65521, B = (B + A) % 65521;
    std::string Z = std::string("\x78\x01\x01", 3) + char(Raw.size()) + char(0) + char(~Raw.size()) + char(0xFF) + Raw +
                    Be(B << 16 | A);
    return std::string("\x89PNG\r\n\x1a\n", 8) + Chunk("IHDR", Be(1) + Be(1) + std::string("\x08\x06\0\0\0", 5)) +
           Chunk("IDAT", Z) + Chunk("IEND", "");
}

sbr_result ImportAt(const std::string& Path, uint32_t Allow, std::string& Msg)
{
    sbr_import_options O{};
    O.AllowOutsideURIs = Allow;
    sbr_svo* S = nullptr;
    sbr_result R = SBR_ImportGLBFile(Path.c_str(), 4, &O, &S);
    Msg = R == SBR_OK ? "" : SBR_GetLastError();
    EXPECT_EQ(R == SBR_OK, S != nullptr);
    SBR_DestroyScene(S);
    return R;
}

} // namespace

TEST(ImportFilesAccess, UrisOutsideTheAssetFolderAreRefusedUnlessAllowed)
{
    // root/outside.bin, root/outside.png; root/asset/ holds the .gltf files, inside.bin, inside.png
    // and links to both sides.
    const std::string Root = TempPath("uri_root"), Asset = Root + "/asset";
    ::mkdir(Root.c_str(), 0755);
    ::mkdir(Asset.c_str(), 0755);
    WriteFile(Root + "/outside.bin", QuadBuffer());
    WriteFile(Asset + "/inside.bin", QuadBuffer());
    WriteFile(Root + "/outside.png", TinyPng());
    WriteFile(Asset + "/inside.png", TinyPng());
    for (const char* L : {"/link_out.bin", "/link_in.bin", "/link_out.png"}) ::unlink((Asset + L).c_str());
    ASSERT_EQ(::symlink("../outside.bin", (Asset + "/link_out.bin").c_str()), 0);
    ASSERT_EQ(::symlink("inside.bin", (Asset + "/link_in.bin").c_str()), 0);
    ASSERT_EQ(::symlink((Root + "/outside.png").c_str(), (Asset + "/link_out.png").c_str()), 0);
    char* Real = ::realpath((Root + "/outside.bin").c_str(), nullptr);
    ASSERT_NE(Real, nullptr);
    const std::string AbsOutside = Real;
    std::free(Real);

    struct Case
    {
        const char* Name;
        std::string Json;
        bool Outside;
    };
    const std::vector<Case> Cases = {
        {"inside.gltf", QuadWithBufferUri("inside.bin"), false},
        {"inside_dotdot.gltf", QuadWithBufferUri("../asset/inside.bin"), false},
        {"inside_link.gltf", QuadWithBufferUri("link_in.bin"), false},
        {"inside_png.gltf", QuadWithImageUri("inside.png"), false},
        {"data_uri.gltf", TriangleGltf(kQuad, {0, 1, 2, 0, 2, 3}), false},
        {"absolute.gltf", QuadWithBufferUri(AbsOutside), true},
        {"dotdot.gltf", QuadWithBufferUri("../outside.bin"), true},
        {"dotdot_encoded.gltf", QuadWithBufferUri("%2e%2e/outside.bin"), true},
        {"link_out.gltf", QuadWithBufferUri("link_out.bin"), true},
        {"dotdot_png.gltf", QuadWithImageUri("../outside.png"), true},
        {"link_out_png.gltf", QuadWithImageUri("link_out.png"), true},
    };
    for (const Case& C : Cases)
    {
        const std::string P = Asset + "/" + C.Name;
        WriteFile(P, C.Json);
        std::string M;
        const sbr_result R = ImportAt(P, 0, M);
        if (C.Outside)
        {
            EXPECT_EQ(R, SBR_ERROR_IO) << C.Name << ": " << M;
            EXPECT_NE(M.find("lies outside the asset's folder"), std::string::npos) << C.Name << ": " << M;
            EXPECT_NE(M.find(C.Name), std::string::npos) << M;
            EXPECT_NE(M.find("AllowOutsideURIs"), std::string::npos) << M;
        }
        else
            EXPECT_EQ(R, SBR_OK) << C.Name << ": " << M;
        // Allowed: every case reads its file.
        EXPECT_EQ(ImportAt(P, 1, M), SBR_OK) << C.Name << " (allowed): " << M;
    }
    // A file outside that does not exist is refused for where it points, not as missing.
    WriteFile(Asset + "/dotdot_missing.gltf", QuadWithBufferUri("../../nope.bin"));
    std::string M;
    EXPECT_EQ(ImportAt(Asset + "/dotdot_missing.gltf", 0, M), SBR_ERROR_IO);
    EXPECT_NE(M.find("lies outside the asset's folder"), std::string::npos) << M;
}

TEST(ImportErrors, MissingTextureSaysItCannotOpenTheFile)
{
    std::string M;
    EXPECT_EQ(ImportText("missing_tex.gltf", QuadWithImageUri("no_such_texture.png"), 5, &M), SBR_ERROR_IO);
    EXPECT_NE(M.find("cannot open the file"), std::string::npos) << M;
    EXPECT_NE(M.find("no_such_texture.png"), std::string::npos) << M;
    EXPECT_EQ(M.find("empty image"), std::string::npos) << M;
}

namespace {
// The quad as a GLB: header, JSON chunk (padded with spaces), BIN chunk.
std::string QuadGlb(uint32_t Version = 2)
{
    std::string J = QuadWithBufferUri("x");
    const size_t U = J.find(",\"uri\":\"x\"");
    J.erase(U, std::strlen(",\"uri\":\"x\""));
    while (J.size() % 4) J += ' ';
    const std::string Bin = QuadBuffer();
    auto Le = [](uint32_t V) { return std::string{char(V), char(V >> 8), char(V >> 16), char(V >> 24)}; };
    const uint32_t Total = uint32_t(12 + 8 + J.size() + 8 + Bin.size());
    return "glTF" + Le(Version) + Le(Total) + Le(uint32_t(J.size())) + "JSON" + J + Le(uint32_t(Bin.size())) +
           std::string("BIN\0", 4) + Bin;
}
} // namespace

TEST(ImportErrors, GlbContainerMessages)
{
    const std::string G = QuadGlb();
    std::string M;
    ASSERT_EQ(ImportText("quad.glb", G, 5, &M), SBR_OK) << M;
    // Truncated: the header's length against the bytes there are.
    for (size_t Cut : {size_t(20), size_t(100), G.size() - 1})
    {
        EXPECT_EQ(ImportText("cut.glb", G.substr(0, Cut), 5, &M), SBR_ERROR_CORRUPT);
        EXPECT_NE(M.find("truncated: expected " + std::to_string(G.size()) + " bytes"), std::string::npos) << M;
        EXPECT_NE(M.find("got " + std::to_string(Cut)), std::string::npos) << M;
    }
    EXPECT_EQ(ImportText("cut.glb", G.substr(0, 7), 5, &M), SBR_ERROR_CORRUPT);
    EXPECT_NE(M.find("truncated"), std::string::npos) << M;
    // A flipped magic byte: not a GLB, whatever the JSON parser would say.
    for (size_t At = 0; At < 4; ++At)
    {
        std::string B = G;
        B[At] = char(B[At] ^ 0x20);
        EXPECT_EQ(ImportText("flipped.glb", B, 5, &M), SBR_ERROR_CORRUPT);
        EXPECT_NE(M.find("not a GLB file"), std::string::npos) << M;
        EXPECT_EQ(M.find("json"), std::string::npos) << M;
    }
    // The version field: only 2.
    for (uint32_t V : {0u, 1u, 3u, 0x04000002u})
    {
        EXPECT_EQ(ImportText("version.glb", QuadGlb(V), 5, &M), SBR_ERROR_UNSUPPORTED) << V;
        EXPECT_NE(M.find("version " + std::to_string(V)), std::string::npos) << M;
        EXPECT_NE(M.find("only version 2"), std::string::npos) << M;
    }
}

TEST(ImportOptions, OutlierVertexWarnsAndTheBoundsClipIt)
{
    // A 20 x 20 grid of quads over [0,1]^2 and one triangle reaching out to x = 1e6.
    std::vector<float> Pos, Far;
    std::vector<uint16_t> Idx, FarIdx;
    sbr_test::OutlierGrid(false, Pos, Idx);
    sbr_test::OutlierGrid(true, Far, FarIdx);

    sbr_import_stats St{};
    ASSERT_EQ(ImportText("grid.gltf", TriangleGltf(Pos, Idx), 6, nullptr, &St), SBR_OK);
    EXPECT_EQ(St.Warnings, 0u);
    EXPECT_STREQ(St.WarningText, "");
    const uint64_t GridVoxels = St.Voxels;

    ASSERT_EQ(ImportText("outlier.gltf", TriangleGltf(Far, FarIdx), 6, nullptr, &St), SBR_OK);
    EXPECT_EQ(St.Warnings, uint32_t(SBR_IMPORT_OUTLIERS));
    const std::string W = St.WarningText;
    EXPECT_NE(W.find("1e+06"), std::string::npos) << W;       // the bounds
    EXPECT_NE(W.find("SBR_IMPORT_BOUNDS"), std::string::npos) << W; // the option that clips
    // The core box is the grid's.
    EXPECT_DOUBLE_EQ(St.CoreMin.X, 0.0);
    EXPECT_DOUBLE_EQ(St.CoreMax.X, 1.0);
    EXPECT_DOUBLE_EQ(St.CoreMax.Y, 1.0);
    EXPECT_LT(St.Voxels, GridVoxels / 100);

    // Importing again within the core box gives the grid back (the far triangle clipped).
    const std::string P = TempPath("outlier.gltf");
    sbr_import_options O{};
    O.Flags = SBR_IMPORT_BOUNDS;
    O.BoundsMin = St.CoreMin;
    O.BoundsMax = St.CoreMax;
    sbr_import_stats S2{};
    O.OutStats = &S2;
    sbr_svo* S = nullptr;
    ASSERT_EQ(SBR_ImportGLBFile(P.c_str(), 6, &O, &S), SBR_OK) << SBR_GetLastError();
    SBR_DestroyScene(S);
    EXPECT_EQ(S2.Warnings, 0u);
    EXPECT_GE(S2.Voxels, GridVoxels);
}

namespace {
// Counts what the scene holds through the allocator hooks (the voxeliser's own lists do not use
// them), from any thread.
struct LiveBytes
{
    std::atomic<int64_t> Live{0};
    static void* Alloc(size_t Size, size_t Align, void* U)
    {
        void* P = nullptr;
        if (posix_memalign(&P, std::max(Align, sizeof(void*)), Size ? Size : 1) != 0) return nullptr;
        static_cast<LiveBytes*>(U)->Live += int64_t(Size);
        return P;
    }
    static void Free(void* P, size_t Size, void* U)
    {
        static_cast<LiveBytes*>(U)->Live -= int64_t(Size);
        std::free(P);
    }
};
} // namespace

// An import under ever smaller byte budgets (sbr_import_options.MaxMemoryBytes): each either
// succeeds with a valid scene or fails with SBR_ERROR_OUT_OF_MEMORY, freeing everything, with a
// message naming the budget and the file; small budgets are refused before the voxelisation by the
// mesh's area (an estimate), those between that and the real need while building. Both for the
// streamed build (depth 8) and the listed one (depth 5), surface and solid.
TEST(ImportOptions, MemoryBudgetHoldsAndIsReported)
{
    const std::string P = TempPath("budget_icosphere.gltf");
    WriteFile(P, Icosphere(3, 0.75));
    for (uint32_t Depth : {5u, 8u})
        for (uint32_t Flags : {0u, uint32_t(SBR_IMPORT_SOLID)})
        {
            SCOPED_TRACE("depth " + std::to_string(Depth) + (Flags ? " solid" : " surface"));
            bool Estimated = false, Crossed = false, Fitted = false;
            for (uint64_t Limit = uint64_t(1) << 32; Limit >= 1024; Limit /= 2)
            {
                LiveBytes L;
                sbr_import_options O{};
                O.Flags = Flags;
                O.MaxMemoryBytes = Limit;
                O.Allocator = {LiveBytes::Alloc, LiveBytes::Free, &L};
                sbr_svo* S = nullptr;
                const sbr_result R = SBR_ImportGLBFile(P.c_str(), Depth, &O, &S);
                if (R == SBR_OK)
                {
                    EXPECT_FALSE(Estimated || Crossed) << "fits a budget " << Limit << " below one that failed";
                    EXPECT_EQ(SBR_ValidateScene(S), SBR_OK) << SBR_GetLastError();
                    EXPECT_LE(uint64_t(L.Live.load()), Limit);
                    Fitted = true;
                    SBR_DestroyScene(S);
                }
                else
                {
                    ASSERT_EQ(R, SBR_ERROR_OUT_OF_MEMORY) << SBR_GetLastError();
                    EXPECT_EQ(S, nullptr);
                    const std::string Msg = SBR_GetLastError();
                    for (const char* Says : {"SBR_ImportGLBFile: ", "scene from ", "budget_icosphere.gltf", "memory budget of",
                                             "sbr_import_options.MaxMemoryBytes", "use a smaller MaxDepth"})
                        EXPECT_NE(Msg.find(Says), std::string::npos) << Says << " in: " << Msg;
                    const bool E = Msg.find("needs at least about") != std::string::npos;
                    EXPECT_TRUE(E || Msg.find("went past the memory budget") != std::string::npos) << Msg;
                    EXPECT_FALSE(Crossed && !E && Estimated) << Msg;
                    (E ? Estimated : Crossed) = true;
                }
                EXPECT_EQ(L.Live.load(), 0) << "leak at budget " << Limit;
            }
            EXPECT_TRUE(Fitted);
            EXPECT_TRUE(Estimated) << "no budget was refused by the estimate";
            EXPECT_TRUE(Crossed) << "no budget was crossed while building";
        }
}
