// World edits and renders against one scene holding the same region: the world's voxels (64-voxel
// tiles) copied voxel by voxel, with their colours and normals, into a single scene, then the same
// edits (removes across tile borders and tile layers, deletes on both sides of a border) and the
// same shadowed render in both. The normals a remove exposes, on both sides of every border, and
// the shadows, which cross tiles, must come out as the one scene gives them.
#include "world_reference.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

using namespace world_test;

namespace {

// The region [0, 128) x [32, 160) x [0, 128) of world voxels: the terrain's heights near the
// origin lie inside it, and it holds four tile columns and two tile layer borders (y = 64, 128).
constexpr int64_t kY0 = 32, kN = 128;

struct Pair
{
    sbr_world* W = nullptr;
    sbr_svo* S = nullptr;
    ~Pair()
    {
        SBR_DestroyWorld(W);
        SBR_DestroyScene(S);
    }
};

sbr_world_camera Above()
{
    return Camera(sbr_lvec3{64, 175, 64}, sbr_dvec3{0.25, 0.5, 0.75}, sbr_dvec3{0.12, -1, 0.07}, 96, 96);
}

// A world around the region's centre, and the scene holding the region with the world's voxels.
void Make(Pair& P)
{
    sbr_world_camera C = Above();
    sbr_world_desc D = SmallDesc(C);
    D.Lod.FullDetailDistance = 1e6; // every tile at full resolution
    ASSERT_EQ(SBR_CreateWorld(&D, &P.W), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_SettleWorld(P.W, &C), SBR_OK) << SBR_GetLastError();
    std::vector<sbr_lvec3> V;
    for (int64_t Z = 0; Z < kN; ++Z)
        for (int64_t Y = 0; Y < kN; ++Y)
            for (int64_t X = 0; X < kN; ++X) V.push_back(sbr_lvec3{X, kY0 + Y, Z});
    std::vector<uint8_t> O(V.size());
    std::vector<uint32_t> Col(V.size());
    std::vector<sbrv3> Nrm(V.size());
    sbr_voxel_query_arrays Q{};
    Q.Occupied = O.data();
    Q.Colours = Col.data();
    Q.Normals = Nrm.data();
    ASSERT_EQ(SBR_WorldQueryVoxels(P.W, V.data(), V.size(), &Q, nullptr, nullptr), SBR_OK) << SBR_GetLastError();
    std::vector<sbr_ivec3> In;
    std::vector<uint32_t> InC;
    std::vector<sbrv3> InN;
    for (size_t I = 0; I < V.size(); ++I)
        if (O[I])
        {
            In.push_back(sbr_ivec3{int32_t(V[I].X), int32_t(V[I].Y - kY0), int32_t(V[I].Z)});
            InC.push_back(Col[I]);
            InN.push_back(Nrm[I]);
        }
    sbr_empty_scene_desc E{};
    E.MaxDepth = 7;
    E.Origin = sbr_dvec3{0, double(kY0), 0};
    E.VoxelSize = 1;
    E.HasColour = 1;
    E.HasNormal = 1;
    ASSERT_EQ(SBR_CreateEmptyScene(&E, &P.S), SBR_OK) << SBR_GetLastError();
    sbr_voxel_values Val{};
    Val.Colours = InC.data();
    Val.Normals = InN.data();
    ASSERT_EQ(SBR_InsertVoxels(P.S, In.data(), In.size(), &Val, nullptr, nullptr), SBR_OK) << SBR_GetLastError();
}

// Voxels of [Lo, Hi) (world) where the world and the scene differ in occupancy or normal.
uint64_t Differences(const Pair& P, const int64_t Lo[3], const int64_t Hi[3], uint64_t* Compared = nullptr)
{
    std::vector<sbr_lvec3> V;
    std::vector<sbr_ivec3> L;
    for (int64_t Z = Lo[2]; Z < Hi[2]; ++Z)
        for (int64_t Y = Lo[1]; Y < Hi[1]; ++Y)
            for (int64_t X = Lo[0]; X < Hi[0]; ++X)
            {
                V.push_back(sbr_lvec3{X, Y, Z});
                L.push_back(sbr_ivec3{int32_t(X), int32_t(Y - kY0), int32_t(Z)});
            }
    std::vector<uint8_t> O1(V.size()), O2(V.size());
    std::vector<sbrv3> N1(V.size()), N2(V.size());
    sbr_voxel_query_arrays Q1{}, Q2{};
    Q1.Occupied = O1.data();
    Q1.Normals = N1.data();
    Q2.Occupied = O2.data();
    Q2.Normals = N2.data();
    if (SBR_WorldQueryVoxels(P.W, V.data(), V.size(), &Q1, nullptr, nullptr) != SBR_OK) return ~uint64_t(0);
    if (SBR_QueryVoxels(P.S, L.data(), L.size(), &Q2, nullptr, nullptr) != SBR_OK) return ~uint64_t(0);
    uint64_t Bad = 0, Occupied = 0;
    for (size_t I = 0; I < V.size(); ++I)
    {
        Occupied += O1[I];
        if (O1[I] != O2[I] || (O1[I] && (N1[I].X != N2[I].X || N1[I].Y != N2[I].Y || N1[I].Z != N2[I].Z))) ++Bad;
    }
    if (Compared) *Compared = Occupied;
    return Bad;
}

// The same remove sphere in both (centre in world voxels).
void RemoveSphere(Pair& P, sbr_lvec3 Anchor, sbr_dvec3 Centre, double Radius)
{
    sbr_world_brush B{};
    B.Anchor = Anchor;
    B.Brush.Shape = SBR_BRUSH_SPHERE;
    B.Brush.Op = SBR_BRUSH_REMOVE;
    B.Brush.Centre = Centre;
    B.Brush.Radius = Radius;
    uint64_t A = 0, S = 0;
    ASSERT_EQ(SBR_WorldApplyBrush(P.W, &B, &A), SBR_OK) << SBR_GetLastError();
    sbr_brush Sb = B.Brush;
    Sb.Centre = sbr_dvec3{double(Anchor.X) + Centre.X, double(Anchor.Y - kY0) + Centre.Y, double(Anchor.Z) + Centre.Z};
    ASSERT_EQ(SBR_ApplyBrush(P.S, &Sb, &S), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(A, S);
    EXPECT_GT(A, 0u);
}

} // namespace

TEST(WorldEdit, ExposedNormalsAcrossTileBordersMatchOneScene)
{
    Pair P;
    Make(P);
    ASSERT_FALSE(HasFailure());
    const int64_t Lo[3] = {8, kY0 + 8, 8}, Hi[3] = {120, kY0 + kN - 8, 120};
    uint64_t Occupied = 0;
    ASSERT_EQ(Differences(P, Lo, Hi, &Occupied), 0u); // the copy is exact
    ASSERT_GT(Occupied, 100000u);
    // At the surface, centred on the corner where four tile columns meet.
    const int64_t H = Height(64, 64);
    RemoveSphere(P, sbr_lvec3{64, H, 64}, sbr_dvec3{0, 0, 0}, 9);
    // Ending just before the border x = 64 (the tile holding it removes nothing past it, the
    // next one nothing at all), and one starting just after it.
    RemoveSphere(P, sbr_lvec3{60, Height(60, 30) - 2, 30}, sbr_dvec3{0.5, 0.5, 0.5}, 3.2);
    RemoveSphere(P, sbr_lvec3{67, Height(67, 96) - 2, 96}, sbr_dvec3{0.5, 0.5, 0.5}, 3.2);
    // Underground, across the tile layer border y = 64 and the border z = 64.
    RemoveSphere(P, sbr_lvec3{90, 64, 64}, sbr_dvec3{0.3, -0.2, 0.6}, 7);
    // Single deletes on both sides of a border, and a batch along a row across one.
    const int64_t H1 = Height(63, 20), H2 = Height(64, 21);
    ASSERT_EQ(SBR_WorldDeleteVoxel(P.W, sbr_lvec3{63, H1 - 1, 20}), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_DeleteVoxel(P.S, sbr_ivec3{63, int32_t(H1 - 1 - kY0), 20}), SBR_OK);
    ASSERT_EQ(SBR_WorldDeleteVoxel(P.W, sbr_lvec3{64, H2 - 1, 21}), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_DeleteVoxel(P.S, sbr_ivec3{64, int32_t(H2 - 1 - kY0), 21}), SBR_OK);
    std::vector<sbr_lvec3> Row;
    std::vector<sbr_ivec3> RowS;
    for (int64_t X = 58; X < 70; ++X)
    {
        const int64_t Y = std::min(Height(X, 110), Height(X, 111)) - 3;
        Row.push_back(sbr_lvec3{X, Y, 110});
        Row.push_back(sbr_lvec3{X, Y, 111});
        RowS.push_back(sbr_ivec3{int32_t(X), int32_t(Y - kY0), 110});
        RowS.push_back(sbr_ivec3{int32_t(X), int32_t(Y - kY0), 111});
    }
    sbr_batch_result R1{}, R2{};
    ASSERT_EQ(SBR_WorldDeleteVoxels(P.W, Row.data(), Row.size(), nullptr, &R1), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_DeleteVoxels(P.S, RowS.data(), RowS.size(), nullptr, &R2), SBR_OK);
    EXPECT_EQ(R1.VoxelsChanged, R2.VoxelsChanged);
    EXPECT_EQ(R1.VoxelsChanged, Row.size());
    EXPECT_EQ(Differences(P, Lo, Hi), 0u);
    // The repaired normals are the world's to keep: after eviction (no store: the edited tiles
    // stay) and a camera far away and back, they are the same.
    sbr_world_camera Far = CamAt(6000, 150, 6000);
    ASSERT_EQ(SBR_SettleWorld(P.W, &Far), SBR_OK);
    sbr_world_camera Back = Above();
    ASSERT_EQ(SBR_SettleWorld(P.W, &Back), SBR_OK);
    EXPECT_EQ(Differences(P, Lo, Hi), 0u);
}

TEST(WorldEdit, ShadowsInWorldRendersMatchOneScenesRender)
{
    Pair P;
    Make(P);
    ASSERT_FALSE(HasFailure());
    // A crater at the tile corner, whose rim shadows its floor across the tile borders.
    const int64_t H = Height(64, 64);
    RemoveSphere(P, sbr_lvec3{64, H + 4, 64}, sbr_dvec3{0, 0, 0}, 14);
    const sbr_world_camera C = Above();
    ASSERT_EQ(SBR_SettleWorld(P.W, &C), SBR_OK);
    sbr_view_data V = C.View;
    V.Position = sbr_dvec3{double(C.Eye.Voxel.X) + C.Eye.Offset.X, double(C.Eye.Voxel.Y) + C.Eye.Offset.Y,
                           double(C.Eye.Voxel.Z) + C.Eye.Offset.Z};
    const size_t N = size_t(V.Width) * V.Height;
    uint64_t ShadowedPixels = 0;
    for (const sbrv3 Light : {sbrv3{0, 0, 0}, sbrv3{-0.8f, 0.5f, 0.3f}})
    {
        std::vector<uint8_t> Wi(4 * N), Si(4 * N), Wn(4 * N);
        std::vector<float> Wd(N), Sd(N);
        sbr_render_options O{};
        O.Shading = SBR_SHADING_FULL;
        O.Shadows = 1;
        O.LightDir = Light;
        O.Threads = 2;
        sbr_render_stats St{};
        ASSERT_EQ(SBR_RenderWorldCPU(P.W, &C, &O, Wi.data(), Wd.data(), &St), SBR_OK) << SBR_GetLastError();
        EXPECT_EQ(St.Hits, N); // all ground, inside the region
        ASSERT_EQ(SBR_RenderImageCPU(P.S, &V, &O, Si.data(), Sd.data(), nullptr), SBR_OK) << SBR_GetLastError();
        O.Shadows = 0;
        ASSERT_EQ(SBR_RenderWorldCPU(P.W, &C, &O, Wn.data(), nullptr, nullptr), SBR_OK);
        uint64_t Equal = 0, Shadowed = 0;
        for (size_t I = 0; I < N; ++I)
        {
            Equal += std::memcmp(&Wi[4 * I], &Si[4 * I], 4) == 0;
            Shadowed += std::memcmp(&Wi[4 * I], &Wn[4 * I], 4) != 0;
            EXPECT_NEAR(Wd[I], Sd[I], 1e-3f * Sd[I]) << I;
        }
        EXPECT_GE(double(Equal), 0.999 * double(N)) << Equal << " of " << N;
        ShadowedPixels += Shadowed;
        EXPECT_GT(Shadowed, N / 50); // the shadows are there (and cross the tile borders)
    }
    EXPECT_GT(ShadowedPixels, 0u);
}
