// Worlds on the GPU (src/world_gpu) against the CPU world renderer of the same resident set: settled
// frames in every shading mode, frames 2^40 voxels out against frames at the origin, frames in
// mid-flight while tiles arrive and leave under a small upload budget (never a hole; equal once the
// copy has caught up), a pool far smaller than the resident set and a long random walk (never over
// the pool, no space lost: the walked copy holds exactly what a fresh copy holds), and edits while
// a tile's upload is in flight.
#include "world_reference.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

using namespace world_test;

namespace {

constexpr uint32_t kW = 96, kH = 64;

struct Frame
{
    std::vector<uint8_t> Rgba = std::vector<uint8_t>(size_t(kW) * kH * 4);
    std::vector<float> Depth = std::vector<float>(size_t(kW) * kH);
};

Frame Cpu(const sbr_world* W, const sbr_world_camera& C, const sbr_render_options& O)
{
    Frame F;
    EXPECT_EQ(SBR_RenderWorldCPU(W, &C, &O, F.Rgba.data(), F.Depth.data(), nullptr), SBR_OK) << SBR_GetLastError();
    return F;
}

Frame Gpu(sbr_world_render_data* D, const sbr_world* W, const sbr_world_camera& C, const sbr_render_options& O,
          sbr_world_frame_stats* St = nullptr)
{
    Frame F;
    sbr_gpu_target T{};
    T.RGBA = F.Rgba.data();
    T.Depth = F.Depth.data();
    EXPECT_EQ(SBR_DrawWorld(D, W, &C, &O, &T, St), SBR_OK) << SBR_GetLastError();
    return F;
}

double EqualFraction(const Frame& A, const Frame& B)
{
    size_t Eq = 0;
    for (size_t I = 0; I < size_t(kW) * kH; ++I)
        Eq += std::memcmp(&A.Rgba[4 * I], &B.Rgba[4 * I], 4) == 0 ? 1 : 0;
    return double(Eq) / double(size_t(kW) * kH);
}

// Pixels the CPU frame hits that the GPU frame misses (a hole).
size_t Holes(const Frame& Cpu, const Frame& Gpu)
{
    size_t N = 0;
    for (size_t I = 0; I < Cpu.Depth.size(); ++I) N += std::isfinite(Cpu.Depth[I]) && !std::isfinite(Gpu.Depth[I]) ? 1 : 0;
    return N;
}

sbr_world_render_data* MakeGpu(const sbr_world* W, uint64_t Budget = 0, uint64_t Pool = 0)
{
    sbr_world_render_options O{};
    O.Render.Context = SBR_GL_CONTEXT_HEADLESS;
    O.UploadBudgetBytes = Budget;
    O.PoolBytes = Pool;
    sbr_world_render_data* D = nullptr;
    const sbr_result R = SBR_CreateWorldRenderData(W, &O, &D);
    if (R == SBR_ERROR_UNSUPPORTED) return nullptr;
    EXPECT_EQ(R, SBR_OK) << SBR_GetLastError();
    return D;
}

size_t ResidentTiles(const sbr_world* W)
{
    size_t N = 0;
    EXPECT_EQ(SBR_GetWorldTiles(W, nullptr, 0, &N), SBR_OK);
    return N;
}

sbr_world_camera StartCamera(int64_t X0 = 0)
{
    return Camera(sbr_lvec3{X0 + 10, 170, X0 - 7}, sbr_dvec3{0.3, 0.25, 0.5}, sbr_dvec3{1, -0.35, 0.2}, kW, kH);
}

} // namespace

TEST(WorldGpu, SettledFramesEqualTheCpuFramesInEveryMode)
{
    sbr_world_camera C = StartCamera();
    sbr_world_desc Desc = SmallDesc(C);
    sbr_world* W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&Desc, &W), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK);
    sbr_world_render_data* D = MakeGpu(W);
    if (!D)
    {
        SBR_DestroyWorld(W);
        GTEST_SKIP() << "no OpenGL 4.5: " << SBR_GetLastError();
    }
    sbr_world_gpu_stats St{};
    ASSERT_EQ(SBR_UpdateWorldRenderData(D, W, SBR_WORLD_GPU_UPLOAD_ALL, &St), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(St.TilesPending, 0u);
    EXPECT_EQ(St.TilesShown, ResidentTiles(W));
    EXPECT_GT(St.GpuBytes, St.PoolUsedBytes);
    EXPECT_EQ(St.PoolUsedBytes + St.PoolFreeBytes, St.PoolBytes);
    const sbr_shading Modes[] = {SBR_SHADING_FULL, SBR_SHADING_NORMALS, SBR_SHADING_ALBEDO, SBR_SHADING_DEPTH};
    for (sbr_shading M : Modes)
        for (int Shadows = 0; Shadows < 2; ++Shadows)
            for (double Lod : {0.0, 1.0})
            {
                sbr_render_options O{};
                O.Shading = M;
                O.Shadows = uint32_t(Shadows);
                O.LodPixels = Lod;
                const Frame A = Cpu(W, C, O), B = Gpu(D, W, C, O);
                EXPECT_GE(EqualFraction(A, B), 0.999) << "mode " << int(M) << " shadows " << Shadows << " lod " << Lod;
                EXPECT_EQ(Holes(A, B), 0u);
            }
    // The one-shot form.
    Frame A = Cpu(W, C, sbr_render_options{}), B;
    ASSERT_EQ(SBR_RenderWorldGPU(W, &C, nullptr, B.Rgba.data(), B.Depth.data(), nullptr), SBR_OK) << SBR_GetLastError();
    EXPECT_GE(EqualFraction(A, B), 0.999);
    // Another world is refused.
    sbr_world* Other = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&Desc, &Other), SBR_OK);
    EXPECT_EQ(SBR_UpdateWorldRenderData(D, Other, 0, nullptr), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(SBR_DrawWorld(D, W, nullptr, nullptr, nullptr, nullptr), SBR_ERROR_NULL_POINTER);
    SBR_DestroyWorld(Other);
    SBR_DestroyWorldRenderData(D);
    SBR_DestroyWorld(W);
}

TEST(WorldGpu, FramesFarOutEqualFramesAtTheOrigin)
{
    const int64_t Far = int64_t(1) << 40; // a multiple of the terrain's period
    Frame F[2];
    for (int Run = 0; Run < 2; ++Run)
    {
        sbr_world_camera C = StartCamera(Run ? Far : 0);
        sbr_world_desc Desc = SmallDesc(C);
        sbr_world* W = nullptr;
        ASSERT_EQ(SBR_CreateWorld(&Desc, &W), SBR_OK) << SBR_GetLastError();
        ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK);
        sbr_world_render_data* D = MakeGpu(W);
        if (!D)
        {
            SBR_DestroyWorld(W);
            GTEST_SKIP() << "no OpenGL 4.5";
        }
        ASSERT_EQ(SBR_UpdateWorldRenderData(D, W, SBR_WORLD_GPU_UPLOAD_ALL, nullptr), SBR_OK);
        sbr_render_options O{};
        O.LodPixels = 1;
        O.Shadows = 1;
        F[Run] = Gpu(D, W, C, O);
        EXPECT_GE(EqualFraction(Cpu(W, C, O), F[Run]), 0.999);
        SBR_DestroyWorldRenderData(D);
        SBR_DestroyWorld(W);
    }
    EXPECT_TRUE(F[0].Rgba == F[1].Rgba);
    EXPECT_EQ(std::memcmp(F[0].Depth.data(), F[1].Depth.data(), F[0].Depth.size() * sizeof(float)), 0);
}

TEST(WorldGpu, MidFlightFramesHaveNoHolesAndEqualTheCpuOnceCaughtUp)
{
    sbr_world_camera C = StartCamera();
    sbr_world_desc Desc = SmallDesc(C);
    sbr_world* W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&Desc, &W), SBR_OK) << SBR_GetLastError();
    // A small budget: refinements take several frames each.
    sbr_world_render_data* D = MakeGpu(W, 64 << 10);
    if (!D)
    {
        SBR_DestroyWorld(W);
        GTEST_SKIP() << "no OpenGL 4.5";
    }
    sbr_render_options O{};
    O.LodPixels = 1;
    uint64_t Pending = 0, Compared = 0, Completed = 0;
    for (int Step = 0; Step < 60; ++Step)
    {
        C.Eye.Voxel.X += 9;
        C.Eye.Voxel.Z += 4;
        ASSERT_EQ(SBR_UpdateWorld(W, &C), SBR_OK) << SBR_GetLastError();
        sbr_world_frame_stats St{};
        const Frame B = Gpu(D, W, C, O, &St);
        const Frame A = Cpu(W, C, O);
        EXPECT_EQ(Holes(A, B), 0u) << "step " << Step;
        EXPECT_LE(St.Gpu.PoolUsedBytes, St.Gpu.PoolBytes);
        Pending += St.Gpu.TilesPending;
        Completed += St.Gpu.TilesCompleted;
        if (St.Gpu.TilesPending == 0)
        {
            ++Compared;
            EXPECT_GE(EqualFraction(A, B), 0.999) << "step " << Step;
        }
    }
    EXPECT_GT(Pending, 0u);    // the budget held some levels back
    EXPECT_GT(Completed, 20u); // and they arrived
    ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK);
    sbr_world_gpu_stats St{};
    for (int I = 0; I < 10000; ++I)
    {
        ASSERT_EQ(SBR_UpdateWorldRenderData(D, W, 0, &St), SBR_OK);
        if (St.TilesPending == 0) break;
        EXPECT_LE(St.BytesUploaded, (64u << 10) + 2 * 4 * 32768u * 4 + (1u << 20)); // one block past the budget at most
    }
    EXPECT_EQ(St.TilesPending, 0u);
    EXPECT_GE(EqualFraction(Cpu(W, C, O), Gpu(D, W, C, O)), 0.999);
    (void)Compared;
    SBR_DestroyWorldRenderData(D);
    SBR_DestroyWorld(W);
}

TEST(WorldGpu, PoolNeverOverflowsAndLosesNothingOnALongRandomWalk)
{
    sbr_world_camera C = StartCamera();
    sbr_world_desc Desc = SmallDesc(C);
    sbr_world* W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&Desc, &W), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK);
    sbr_world_render_data* Big = MakeGpu(W, 256 << 10);
    if (!Big)
    {
        SBR_DestroyWorld(W);
        GTEST_SKIP() << "no OpenGL 4.5";
    }
    sbr_world_gpu_stats BigSt{};
    ASSERT_EQ(SBR_UpdateWorldRenderData(Big, W, SBR_WORLD_GPU_UPLOAD_ALL, &BigSt), SBR_OK);
    // A pool of a third of what the resident set needs.
    sbr_world_render_data* Small = MakeGpu(W, 256 << 10, BigSt.PoolUsedBytes / 3);
    ASSERT_NE(Small, nullptr);
    std::mt19937_64 Rng(22);
    uint64_t Waiting = 0;
    for (int Step = 0; Step < 150; ++Step)
    {
        C.Eye.Voxel.X += int64_t(Rng() % 61) - 30;
        C.Eye.Voxel.Z += int64_t(Rng() % 61) - 30;
        ASSERT_EQ(SBR_UpdateWorld(W, &C), SBR_OK);
        for (sbr_world_render_data* D : {Big, Small})
        {
            sbr_world_gpu_stats St{};
            ASSERT_EQ(SBR_UpdateWorldRenderData(D, W, 0, &St), SBR_OK) << SBR_GetLastError();
            ASSERT_LE(St.PoolUsedBytes, St.PoolBytes);
            ASSERT_EQ(St.PoolUsedBytes + St.PoolFreeBytes, St.PoolBytes);
            if (D == Small) Waiting += St.TilesWaiting;
        }
    }
    EXPECT_GT(Waiting, 0u); // the small pool ran out
    ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK);
    sbr_world_gpu_stats St{};
    ASSERT_EQ(SBR_UpdateWorldRenderData(Big, W, SBR_WORLD_GPU_UPLOAD_ALL, &St), SBR_OK);
    EXPECT_EQ(St.TilesShown, ResidentTiles(W));
    EXPECT_EQ(St.TilesPending, 0u);
    // No space lost: the walked copy holds what a fresh copy of the same resident set holds.
    sbr_world_render_data* Fresh = MakeGpu(W);
    sbr_world_gpu_stats FreshSt{};
    ASSERT_EQ(SBR_UpdateWorldRenderData(Fresh, W, SBR_WORLD_GPU_UPLOAD_ALL, &FreshSt), SBR_OK);
    EXPECT_EQ(St.PoolUsedBytes, FreshSt.PoolUsedBytes);
    sbr_render_options O{};
    O.LodPixels = 1;
    const Frame A = Cpu(W, C, O);
    EXPECT_GE(EqualFraction(A, Gpu(Big, W, C, O)), 0.999);
    // The small pool shows what fits and waits for the rest, never over its size.
    ASSERT_EQ(SBR_UpdateWorldRenderData(Small, W, SBR_WORLD_GPU_UPLOAD_ALL, &St), SBR_OK);
    EXPECT_LE(St.PoolUsedBytes, St.PoolBytes);
    EXPECT_GT(St.TilesWaiting, 0u);
    EXPECT_LT(St.TilesShown, ResidentTiles(W));
    SBR_DestroyWorldRenderData(Fresh);
    SBR_DestroyWorldRenderData(Small);
    SBR_DestroyWorldRenderData(Big);
    SBR_DestroyWorld(W);
}

TEST(WorldGpu, EditsWhileATileUploadsAndOnShownTiles)
{
    sbr_world_camera C = StartCamera();
    sbr_world_desc Desc = SmallDesc(C);
    sbr_world* W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&Desc, &W), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK);
    // A budget of one byte: one block per update beyond the tiles that must go.
    sbr_world_render_data* D = MakeGpu(W, 1);
    if (!D)
    {
        SBR_DestroyWorld(W);
        GTEST_SKIP() << "no OpenGL 4.5";
    }
    ASSERT_EQ(SBR_UpdateWorldRenderData(D, W, SBR_WORLD_GPU_UPLOAD_ALL, nullptr), SBR_OK);
    sbr_render_options O{};
    O.LodPixels = 1;
    // Ground held at a coarse level, carved: its tile comes to full resolution (a new level, sent
    // a block per update) and a second edit lands while that upload is in flight.
    sbr_world_ray R{};
    R.Origin = C.Eye;
    sbr_world_hit H{};
    for (int K = 0; K < 64 && !(H.Hit && H.Level > 0); ++K)
    {
        // Around the eye (the tiles out of view are held coarser), downwards.
        const double A = 6.283185307179586 * K / 64;
        R.Dir = sbr_dvec3{std::cos(A), -0.45, std::sin(A)};
        ASSERT_EQ(SBR_WorldCastRay(W, &R, &H), SBR_OK);
    }
    ASSERT_EQ(H.Hit, 1u);
    ASSERT_GT(H.Level, 0u);
    sbr_world_brush B{};
    B.Anchor = H.Voxel;
    B.Brush.Shape = SBR_BRUSH_SPHERE;
    B.Brush.Op = SBR_BRUSH_REMOVE;
    B.Brush.Radius = 6;
    B.Brush.Centre = sbr_dvec3{0.5, 0.5, 0.5};
    uint64_t Changed = 0;
    ASSERT_EQ(SBR_WorldApplyBrush(W, &B, &Changed), SBR_OK) << SBR_GetLastError();
    EXPECT_GT(Changed, 0u);
    // The edited tile's blocks.
    uint64_t Blocks = 0;
    {
        std::vector<sbr_world_tile> T(ResidentTiles(W));
        size_t N = 0;
        ASSERT_EQ(SBR_GetWorldTiles(W, T.data(), T.size(), &N), SBR_OK);
        for (size_t I = 0; I < N; ++I)
            if (T[I].Tile.X == H.Tile.X && T[I].Tile.Y == H.Tile.Y && T[I].Tile.Z == H.Tile.Z)
            {
                sbr_scene_stats SS{};
                ASSERT_EQ(SBR_GetSceneStats(T[I].Scene, &SS), SBR_OK);
                EXPECT_EQ(T[I].Level, 0u);
                Blocks = SS.Blocks;
            }
    }
    ASSERT_GT(Blocks, 0u);
    sbr_world_gpu_stats St{};
    ASSERT_EQ(SBR_UpdateWorldRenderData(D, W, 0, &St), SBR_OK);
    const bool InFlight = St.TilesPending > 0;
    if (Blocks > 1)
    {
        EXPECT_TRUE(InFlight); // one block per update
    }
    // A second edit while the first's new level is still arriving.
    B.Brush.Radius = 3;
    B.Anchor.X += 2;
    ASSERT_EQ(SBR_WorldApplyBrush(W, &B, &Changed), SBR_OK) << SBR_GetLastError();
    uint64_t Completed = St.TilesCompleted;
    for (int I = 0; I < 10000 && St.TilesPending; ++I)
    {
        ASSERT_EQ(SBR_UpdateWorldRenderData(D, W, 0, &St), SBR_OK);
        Completed += St.TilesCompleted;
    }
    EXPECT_GT(Completed, 0u);
    EXPECT_EQ(St.TilesPending, 0u);
    EXPECT_GE(EqualFraction(Cpu(W, C, O), Gpu(D, W, C, O)), 0.999);
    // An edit of a tile already shown at full resolution: its blocks go in the next update, whole.
    B.Brush.Op = SBR_BRUSH_ADD;
    B.Brush.Radius = 4;
    B.Anchor.Y += 3;
    ASSERT_EQ(SBR_WorldApplyBrush(W, &B, &Changed), SBR_OK) << SBR_GetLastError();
    sbr_world_frame_stats FS{};
    const Frame G = Gpu(D, W, C, O, &FS);
    EXPECT_GT(FS.Gpu.BlocksUploaded, 0u);
    EXPECT_GE(EqualFraction(Cpu(W, C, O), G), 0.999);
    SBR_DestroyWorldRenderData(D);
    SBR_DestroyWorld(W);
}
