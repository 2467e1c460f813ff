// Worlds on the GPU (src/world_gpu) against the CPU world renderer of the same resident set: settled
// frames in every shading mode, frames 2^40 voxels out against frames at the origin, frames in
// mid-flight while tiles arrive and leave under a small upload budget (never a hole; equal once the
// copy has caught up), a pool far smaller than the resident set and a long random walk (never over
// the pool, no space lost: the walked copy holds exactly what a fresh copy holds), and edits while
// a tile's upload is in flight. Every copy's buffers are made at creation: none grows or is added
// while tiles arrive and leave.
//
// One fixture makes the world around the start camera and a first GPU copy (the test skips
// without OpenGL 4.5), and owns every world and copy a test makes.
#include "world_reference.h"
#include "world_gpu/world_gpu.h"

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

// The pool of the tests' copies (the small worlds need a few MiB; the default, 7/8 of the world's
// budget, would make hundreds of MiB of buffers per copy).
constexpr uint64_t kPool = uint64_t(48) << 20;

class WorldGpu : public ::testing::Test
{
protected:
    sbr_world_camera C = StartCamera();
    sbr_world* W = nullptr;         // the world around C (not settled)
    sbr_world_render_data* D = nullptr; // its first GPU copy (the default upload budget)

    void SetUp() override
    {
        W = World(C);
        ASSERT_NE(W, nullptr);
        sbr_world_render_options O{};
        O.Render.Context = SBR_GL_CONTEXT_HEADLESS;
        O.PoolBytes = kPool;
        const sbr_result R = SBR_CreateWorldRenderData(W, &O, &D);
        if (R == SBR_ERROR_UNSUPPORTED) GTEST_SKIP() << "no OpenGL 4.5: " << SBR_GetLastError();
        ASSERT_EQ(R, SBR_OK) << SBR_GetLastError();
        Copies.push_back(D);
    }

    void TearDown() override
    {
        for (sbr_world_render_data* Cp : Copies) SBR_DestroyWorldRenderData(Cp);
        for (sbr_world* Wd : Worlds) SBR_DestroyWorld(Wd);
    }

    // A world around Cam (the fixture destroys it).
    sbr_world* World(const sbr_world_camera& Cam)
    {
        sbr_world_desc Desc = SmallDesc(Cam);
        sbr_world* Wd = nullptr;
        EXPECT_EQ(SBR_CreateWorld(&Desc, &Wd), SBR_OK) << SBR_GetLastError();
        if (Wd) Worlds.push_back(Wd);
        return Wd;
    }

    // Another GPU copy of Wd (the fixture destroys it).
    sbr_world_render_data* Copy(const sbr_world* Wd, uint64_t Budget = 0, uint64_t Pool = kPool)
    {
        sbr_world_render_options O{};
        O.Render.Context = SBR_GL_CONTEXT_HEADLESS;
        O.UploadBudgetBytes = Budget;
        O.PoolBytes = Pool;
        sbr_world_render_data* Cp = nullptr;
        EXPECT_EQ(SBR_CreateWorldRenderData(Wd, &O, &Cp), SBR_OK) << SBR_GetLastError();
        if (Cp) Copies.push_back(Cp);
        return Cp;
    }

    // Everything pending sent now.
    static sbr_world_gpu_stats UploadAll(sbr_world_render_data* Cp, const sbr_world* Wd)
    {
        sbr_world_gpu_stats St{};
        EXPECT_EQ(SBR_UpdateWorldRenderData(Cp, Wd, SBR_WORLD_GPU_UPLOAD_ALL, &St), SBR_OK) << SBR_GetLastError();
        return St;
    }

private:
    std::vector<sbr_world*> Worlds;
    std::vector<sbr_world_render_data*> Copies;
};

} // namespace

TEST_F(WorldGpu, SettledFramesEqualTheCpuFramesInEveryMode)
{
    ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK);
    const sbr_world_gpu_stats St = UploadAll(D, W);
    EXPECT_EQ(St.TilesPending, 0u);
    EXPECT_EQ(St.TilesShown, ResidentTiles(W));
    EXPECT_GT(St.GpuBytes, St.PoolUsedBytes);
    EXPECT_GE(St.GpuBytes, St.PoolBytes); // the whole pool is made at creation
    EXPECT_LE(St.PoolBytes, kPool);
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
    sbr_world* Other = World(C);
    ASSERT_NE(Other, nullptr);
    EXPECT_EQ(SBR_UpdateWorldRenderData(D, Other, 0, nullptr), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(SBR_DrawWorld(D, W, nullptr, nullptr, nullptr, nullptr), SBR_ERROR_NULL_POINTER);
}

TEST_F(WorldGpu, FramesFarOutEqualFramesAtTheOrigin)
{
    const int64_t Far = int64_t(1) << 40; // a multiple of the terrain's period
    sbr_render_options O{};
    O.LodPixels = 1;
    O.Shadows = 1;
    Frame F[2];
    for (int Run = 0; Run < 2; ++Run)
    {
        const sbr_world_camera Cam = StartCamera(Run ? Far : 0);
        sbr_world* Wd = Run ? World(Cam) : W;
        ASSERT_NE(Wd, nullptr);
        ASSERT_EQ(SBR_SettleWorld(Wd, &Cam), SBR_OK);
        sbr_world_render_data* Cp = Run ? Copy(Wd) : D;
        ASSERT_NE(Cp, nullptr);
        UploadAll(Cp, Wd);
        F[Run] = Gpu(Cp, Wd, Cam, O);
        EXPECT_GE(EqualFraction(Cpu(Wd, Cam, O), F[Run]), 0.999);
    }
    EXPECT_TRUE(F[0].Rgba == F[1].Rgba);
    EXPECT_EQ(std::memcmp(F[0].Depth.data(), F[1].Depth.data(), F[0].Depth.size() * sizeof(float)), 0);
}

// Frames between uploads: never a hole, equal to the CPU's whenever nothing is pending, the copy's
// buffers never changed. Under a small byte budget (refinements take several frames each) and
// under the default one, which the time budget cuts.
TEST_F(WorldGpu, MidFlightFramesHaveNoHolesAndEqualTheCpuOnceCaughtUp)
{
    sbr_world_render_data* Small = Copy(W, 64 << 10);
    ASSERT_NE(Small, nullptr);
    sbr_render_options O{};
    O.LodPixels = 1;
    uint64_t Pending = 0, Completed = 0, GpuBytes[2] = {0, 0};
    for (int Step = 0; Step < 60; ++Step)
    {
        C.Eye.Voxel.X += 9;
        C.Eye.Voxel.Z += 4;
        ASSERT_EQ(SBR_UpdateWorld(W, &C), SBR_OK) << SBR_GetLastError();
        const Frame A = Cpu(W, C, O);
        for (int K = 0; K < 2; ++K)
        {
            sbr_world_frame_stats St{};
            const Frame B = Gpu(K ? D : Small, W, C, O, &St);
            EXPECT_EQ(Holes(A, B), 0u) << "step " << Step << " copy " << K;
            EXPECT_LE(St.Gpu.PoolUsedBytes, St.Gpu.PoolBytes);
            // From the second frame on (the first made the frame images and the tile table).
            if (Step == 1) GpuBytes[K] = St.Gpu.GpuBytes;
            if (Step >= 1)
            {
                EXPECT_EQ(St.Gpu.GpuBytes, GpuBytes[K]) << "step " << Step << " copy " << K;
            }
            if (St.Gpu.TilesPending == 0)
            {
                EXPECT_GE(EqualFraction(A, B), 0.999) << "step " << Step << " copy " << K;
            }
            if (K == 0)
            {
                Pending += St.Gpu.TilesPending;
                Completed += St.Gpu.TilesCompleted;
            }
        }
    }
    EXPECT_GT(Pending, 0u);    // the budget held some levels back
    EXPECT_GT(Completed, 20u); // and they arrived
    ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK);
    sbr_world_gpu_stats St{};
    for (int I = 0; I < 10000; ++I)
    {
        ASSERT_EQ(SBR_UpdateWorldRenderData(Small, W, 0, &St), SBR_OK);
        if (St.TilesPending == 0) break;
        EXPECT_LE(St.BytesUploaded, (64u << 10) + 2 * 4 * 32768u * 4 + (1u << 20)); // one block past the budget at most
    }
    EXPECT_EQ(St.TilesPending, 0u);
    EXPECT_GE(EqualFraction(Cpu(W, C, O), Gpu(Small, W, C, O)), 0.999);
}

TEST_F(WorldGpu, PoolNeverOverflowsAndLosesNothingOnALongRandomWalk)
{
    ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK);
    sbr_world_render_data* Big = Copy(W, 256 << 10);
    ASSERT_NE(Big, nullptr);
    const sbr_world_gpu_stats BigSt = UploadAll(Big, W);
    EXPECT_EQ(BigSt.TilesWaiting, 0u);
    // A pool of a third of what the resident set needs.
    sbr_world_render_data* Small = Copy(W, 256 << 10, BigSt.PoolUsedBytes / 3);
    ASSERT_NE(Small, nullptr);
    std::mt19937_64 Rng(22);
    uint64_t Waiting = 0, Completed = 0;
    for (int Step = 0; Step < 150; ++Step)
    {
        C.Eye.Voxel.X += int64_t(Rng() % 61) - 30;
        C.Eye.Voxel.Z += int64_t(Rng() % 61) - 30;
        ASSERT_EQ(SBR_UpdateWorld(W, &C), SBR_OK);
        for (sbr_world_render_data* Cp : {Big, Small})
        {
            sbr_world_gpu_stats St{};
            ASSERT_EQ(SBR_UpdateWorldRenderData(Cp, W, 0, &St), SBR_OK) << SBR_GetLastError();
            ASSERT_LE(St.PoolUsedBytes, St.PoolBytes);
            ASSERT_EQ(St.PoolUsedBytes + St.PoolFreeBytes, St.PoolBytes);
            if (Cp == Small) Waiting += St.TilesWaiting;
            else Completed += St.TilesCompleted;
        }
    }
    EXPECT_GT(Waiting, 0u);    // the small pool ran out
    EXPECT_GT(Completed, 50u); // and the big one freed and reused its space many times
    ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK);
    sbr_world_gpu_stats St = UploadAll(Big, W);
    EXPECT_EQ(St.TilesShown, ResidentTiles(W));
    EXPECT_EQ(St.TilesPending, 0u);
    EXPECT_EQ(St.GpuBytes, BigSt.GpuBytes); // nothing grew
    // No space lost: the walked copy holds what a fresh copy of the same resident set holds.
    sbr_world_render_data* Fresh = Copy(W);
    ASSERT_NE(Fresh, nullptr);
    const sbr_world_gpu_stats FreshSt = UploadAll(Fresh, W);
    EXPECT_EQ(St.PoolUsedBytes, FreshSt.PoolUsedBytes);
    sbr_render_options O{};
    O.LodPixels = 1;
    const Frame A = Cpu(W, C, O);
    EXPECT_GE(EqualFraction(A, Gpu(Big, W, C, O)), 0.999);
    // The small pool shows what fits and waits for the rest, never over its size.
    St = UploadAll(Small, W);
    EXPECT_LE(St.PoolUsedBytes, St.PoolBytes);
    EXPECT_GT(St.TilesWaiting, 0u);
    EXPECT_LT(St.TilesShown, ResidentTiles(W));
}

TEST_F(WorldGpu, EditsWhileATileUploadsAndOnShownTiles)
{
    ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK);
    // A budget of one byte: one block per update beyond the tiles that must go.
    sbr_world_render_data* One = Copy(W, 1);
    ASSERT_NE(One, nullptr);
    UploadAll(One, W);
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
    ASSERT_EQ(SBR_UpdateWorldRenderData(One, W, 0, &St), SBR_OK);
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
        ASSERT_EQ(SBR_UpdateWorldRenderData(One, W, 0, &St), SBR_OK);
        Completed += St.TilesCompleted;
    }
    EXPECT_GT(Completed, 0u);
    EXPECT_EQ(St.TilesPending, 0u);
    EXPECT_GE(EqualFraction(Cpu(W, C, O), Gpu(One, W, C, O)), 0.999);
    // An edit of a tile already shown at full resolution: its blocks go in the next update, whole.
    B.Brush.Op = SBR_BRUSH_ADD;
    B.Brush.Radius = 4;
    B.Anchor.Y += 3;
    ASSERT_EQ(SBR_WorldApplyBrush(W, &B, &Changed), SBR_OK) << SBR_GetLastError();
    sbr_world_frame_stats FS{};
    const Frame G = Gpu(One, W, C, O, &FS);
    EXPECT_GT(FS.Gpu.BlocksUploaded, 0u);
    EXPECT_GE(EqualFraction(Cpu(W, C, O), G), 0.999);
    // The one-shot form (a pool just large enough for the resident tiles) holds the edited ones too.
    Frame Shot;
    ASSERT_EQ(SBR_RenderWorldGPU(W, &C, &O, Shot.Rgba.data(), Shot.Depth.data(), nullptr), SBR_OK) << SBR_GetLastError();
    EXPECT_GE(EqualFraction(Cpu(W, C, O), Shot), 0.999);
}

// A pool with room for the resident set but little more, after a walk that leaves its free space
// in pieces and levels to replace: everything sent (SBR_WORLD_GPU_UPLOAD_ALL) still shows every
// resident tile, and the frame equals the CPU's. The walk settles every step, so the resident sets
// do not depend on the workers' timing.
TEST_F(WorldGpu, AFragmentedPoolStillShowsEveryResidentTileAfterUploadAll)
{
    const sbr_world_camera Start = C;
    auto Walk = [&](sbr_world_render_data* Cp) {
        std::mt19937_64 Rng(7);
        C = Start;
        for (int Step = 0; Step < 100; ++Step)
        {
            C.Eye.Voxel.X += int64_t(Rng() % 41) - 20;
            C.Eye.Voxel.Z += int64_t(Rng() % 41) - 20;
            ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK);
            sbr_world_gpu_stats St{};
            ASSERT_EQ(SBR_UpdateWorldRenderData(Cp, W, 0, &St), SBR_OK) << SBR_GetLastError();
            ASSERT_LE(St.PoolUsedBytes, St.PoolBytes);
        }
        C = Start;
        ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK);
    };
    // The walk once, for the resident set it leaves; a copy with an eighth more than that set takes.
    Walk(D);
    const sbr_world_gpu_stats Need = UploadAll(D, W);
    ASSERT_EQ(Need.TilesWaiting, 0u);
    sbr_world_render_data* Tight = Copy(W, 256 << 10, Need.PoolUsedBytes + Need.PoolUsedBytes / 8);
    ASSERT_NE(Tight, nullptr);
    const uint64_t Made = UploadAll(Tight, W).GpuBytes;
    Walk(Tight);
    ASSERT_TRUE(sbr::wgpu::EmptyPoolHolds(*Tight)); // the resident set fits the pool's heaps
    const sbr_world_gpu_stats St = UploadAll(Tight, W);
    EXPECT_EQ(St.TilesWaiting, 0u);
    EXPECT_EQ(St.TilesPending, 0u);
    EXPECT_EQ(St.TilesShown, ResidentTiles(W));
    EXPECT_LE(St.PoolUsedBytes, St.PoolBytes);
    EXPECT_EQ(St.GpuBytes, Made); // laid out anew in its own buffers: nothing grew
    sbr_render_options O{};
    O.LodPixels = 1;
    EXPECT_GE(EqualFraction(Cpu(W, C, O), Gpu(Tight, W, C, O)), 0.999);
    EXPECT_EQ(Holes(Cpu(W, C, O), Gpu(Tight, W, C, O)), 0u);
}
