// GPU renderer (src/render) against the CPU ray caster, headless through EGL (Mesa llvmpipe in CI).
// Each golden comparison renders the same camera on both sides: the hit cell of every pixel (GPU
// picking output vs SBR_CastRay with the renderer's exact ray), colours (vs SBR_RenderImageCPU) and
// depths. On failure a side-by-side diff image is written to the test output folder. Every render
// data is created with Debug = 1 (KHR_debug): any GL error fails the call, and the tests also check
// the error count. Images are small: llvmpipe is a CPU.
#include "render/render_internal.h"
#include "sabre/sabre.h"
#include "core/channels.h"
#include "core/scene.h"
#include "../bench/palette_fixture.h"
#include "test_scenes.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <thread>
#include <vector>

namespace {

// Every change the scene logged since the last take: the count, then the list.
// The whole change list of S through Take (SBR_TakeChanges or SBR_TakeBlockRanges): counted, then taken.
template <class Entry>
std::vector<Entry> TakeAll(sbr_svo* S, sbr_change_info& CI, sbr_result (*Take)(sbr_svo*, Entry*, size_t, sbr_change_info*))
{
    std::vector<Entry> Ch;
    EXPECT_EQ(Take(S, nullptr, 0, &CI), SBR_OK) << SBR_GetLastError();
    Ch.resize(size_t(CI.ChangedBlocks));
    EXPECT_EQ(Take(S, Ch.data(), Ch.size(), &CI), SBR_OK) << SBR_GetLastError();
    return Ch;
}
std::vector<sbr_block_change> TakeAllChanges(sbr_svo* S, sbr_change_info& CI) { return TakeAll(S, CI, SBR_TakeChanges); }
std::vector<sbr_block_range> TakeAllRanges(sbr_svo* S, sbr_change_info& CI) { return TakeAll(S, CI, SBR_TakeBlockRanges); }

constexpr double kPi = 3.14159265358979323846;

struct Scene
{
    sbr_sphere_params Sphere{};
    sbr_box_params Box{};
    sbr_terrain_params Terrain{};
    sbr_svo* S = nullptr;
    Scene() = default;
    Scene(const Scene&) = delete;
    Scene& operator=(const Scene&) = delete;
    ~Scene() { SBR_DestroyScene(S); }
};

enum class Kind { SolidSphere, Shell, ShellNoAttr, Box, Terrain, TerrainNoAttr };

// Radius: of the spheres, in voxels (0: 0.45 N).
void Build(Scene& Out, Kind K, uint32_t Depth, double Radius = 0)
{
    const double N = std::ldexp(1.0, int(Depth));
    sbr_scene_desc D{};
    D.MaxDepth = Depth;
    switch (K)
    {
    case Kind::SolidSphere:
    case Kind::Shell:
    case Kind::ShellNoAttr:
        Out.Sphere.Centre = {N / 2, N / 2, N / 2};
        Out.Sphere.Radius = Radius > 0 ? Radius : 0.45 * N;
        D.Shape = K == Kind::SolidSphere ? SBR_SolidSphereSampler(&Out.Sphere) : SBR_SphereShellSampler(&Out.Sphere);
        if (K != Kind::ShellNoAttr)
        {
            D.Colour = SBR_SphereColourSampler(&Out.Sphere);
            D.Normal = SBR_SphereNormalSampler(&Out.Sphere);
        }
        break;
    case Kind::Box:
        Out.Box.Min = {int32_t(N / 4), int32_t(N / 8), int32_t(N / 4)};
        Out.Box.Max = {int32_t(3 * N / 4), int32_t(5 * N / 8), int32_t(N / 2)};
        Out.Box.Colour = {0.85f, 0.55f, 0.3f};
        D.Shape = SBR_BoxSampler(&Out.Box);
        D.Colour = SBR_BoxColourSampler(&Out.Box);
        break;
    case Kind::Terrain:
    case Kind::TerrainNoAttr:
        Out.Terrain.Seed = 7;
        Out.Terrain.SceneSize = uint32_t(N);
        D.Shape = SBR_TerrainSampler(&Out.Terrain);
        if (K == Kind::Terrain)
        {
            D.Colour = SBR_TerrainColourSampler(&Out.Terrain);
            D.Normal = SBR_TerrainNormalSampler(&Out.Terrain);
        }
        break;
    }
    ASSERT_EQ(SBR_CreateScene(&D, &Out.S), SBR_OK) << SBR_GetLastError();
}

struct RenderData
{
    sbr_render_data* Rd = nullptr;
    RenderData() = default;
    RenderData(const RenderData&) = delete;
    RenderData& operator=(const RenderData&) = delete;
    ~RenderData() { SBR_DestroyRenderData(Rd); }
    uint64_t GLErrors() const
    {
        sbr_render_data_info I{};
        EXPECT_EQ(SBR_GetRenderDataInfo(Rd, &I), SBR_OK);
        return I.GLErrors;
    }
};

void Create(RenderData& Out, const sbr_svo* S, sbr_gpu_precision Precision = SBR_GPU_PRECISION_AUTO, uint64_t MaxBufferBytes = 0)
{
    sbr_render_data_options O{};
    O.Context = SBR_GL_CONTEXT_HEADLESS;
    O.Debug = 1;
    O.Precision = Precision;
    O.MaxBufferBytes = MaxBufferBytes;
    ASSERT_EQ(SBR_CreateRenderData(S, &O, &Out.Rd), SBR_OK) << SBR_GetLastError();
}

sbr_view_data Camera(uint32_t W, uint32_t H, sbr_dvec3 Eye, sbr_dvec3 Target, sbr_dvec3 Up = {0, 1, 0}, double FovDeg = 60)
{
    sbr_view_data V{};
    V.Width = W;
    V.Height = H;
    V.FovY = FovDeg * kPi / 180;
    EXPECT_EQ(SBR_LookAt(&V, Eye, Target, Up), SBR_OK) << SBR_GetLastError();
    return V;
}

struct Tolerance
{
    double MinCellAgreement = 0.999; // share of pixels whose hit cell (or miss) agrees
    int MaxChannel = 3;              // colour difference allowed on a pixel whose cell agrees...
    double MaxColourOff = 0.001;     // ...except on this share of them (shadow rays at ties)
    double DepthRel = 1e-4;          // depth difference on agreeing pixels, relative
};

struct Compared
{
    double CellAgreement = 0;
    double ColourOff = 0;
    double WorstDepthRel = 0;
    uint64_t GpuHits = 0, CpuHits = 0;
};

// Renders View both ways and compares; writes <Name>_diff.png (CPU | GPU | differences) when a
// tolerance is exceeded.
Compared Compare(const sbr_svo* S, sbr_render_data* Rd, const sbr_view_data& V, const sbr_render_options& O,
                 const char* Name, const Tolerance& Tol = Tolerance())
{
    Compared C;
    const uint32_t W = V.Width, H = V.Height;
    const size_t Px = size_t(W) * H;
    std::vector<uint8_t> Gpu(Px * 4), Cpu(Px * 4);
    std::vector<float> GpuDepth(Px), CpuDepth(Px);
    std::vector<int32_t> Cells(Px * 4);
    sbr_gpu_target T{};
    T.RGBA = Gpu.data();
    T.Depth = GpuDepth.data();
    T.Cells = Cells.data();
    sbr_gpu_frame_stats GS{};
    EXPECT_EQ(SBR_DrawRenderData(Rd, &V, &O, &T, &GS), SBR_OK) << SBR_GetLastError();
    sbr_render_stats CS{};
    EXPECT_EQ(SBR_RenderImageCPU(S, &V, &O, Cpu.data(), CpuDepth.data(), &CS), SBR_OK) << SBR_GetLastError();
    C.GpuHits = GS.Hits;
    C.CpuHits = CS.Hits;

    sbr_scene_info Info{};
    SBR_GetSceneInfo(S, &Info);
    const double Fov = V.FovY == 0 ? kPi / 3 : V.FovY, TanHalf = std::tan(Fov / 2);
    const double Lod = O.LodPixels * 2 * TanHalf / H;
    uint64_t Agree = 0, ColourOff = 0;
    std::vector<uint8_t> Bad(Px, 0);
    for (uint32_t Y = 0; Y < H; ++Y)
        for (uint32_t X = 0; X < W; ++X)
        {
            const size_t I = size_t(Y) * W + X;
            // The renderer's ray (SBR_LookAt's formula, not yet normalised: SBR_CastRay normalises
            // it exactly as the renderers do).
            const double Sx = (2.0 * (X + 0.5) / W - 1.0) * TanHalf * W / H;
            const double Sy = (1.0 - 2.0 * (Y + 0.5) / H) * TanHalf;
            sbr_ray R{};
            R.Origin = V.Position;
            R.Dir = {V.Forward.X + Sx * V.Right.X + Sy * V.Up.X, V.Forward.Y + Sx * V.Right.Y + Sy * V.Up.Y,
                     V.Forward.Z + Sx * V.Right.Z + Sy * V.Up.Z};
            R.LodFactor = Lod;
            sbr_ray_hit Hit{};
            EXPECT_EQ(SBR_CastRay(S, &R, &Hit), SBR_OK);
            const int32_t* G = &Cells[4 * I];
            bool Same;
            if (!Hit.Hit) Same = G[3] == -1;
            else
            {
                const int32_t Scale = int32_t(Info.MaxDepth - Hit.Depth);
                Same = G[3] == Scale && G[0] == Hit.Cell.Min.X && G[1] == Hit.Cell.Min.Y && G[2] == Hit.Cell.Min.Z;
            }
            if (!Same)
            {
                Bad[I] = 1;
                continue;
            }
            ++Agree;
            int Worst = 0;
            for (int K = 0; K < 3; ++K) Worst = std::max(Worst, std::abs(int(Gpu[4 * I + K]) - int(Cpu[4 * I + K])));
            if (Worst > Tol.MaxChannel)
            {
                ++ColourOff;
                Bad[I] = 2;
            }
            if (Hit.Hit && std::isfinite(CpuDepth[I]))
                C.WorstDepthRel = std::max(C.WorstDepthRel, std::fabs(double(GpuDepth[I]) - CpuDepth[I]) / CpuDepth[I]);
        }
    C.CellAgreement = double(Agree) / double(Px);
    C.ColourOff = Agree ? double(ColourOff) / double(Agree) : 0;
    const bool Ok = C.CellAgreement >= Tol.MinCellAgreement && C.ColourOff <= Tol.MaxColourOff && C.WorstDepthRel <= Tol.DepthRel;
    EXPECT_GE(C.CellAgreement, Tol.MinCellAgreement) << Name;
    EXPECT_LE(C.ColourOff, Tol.MaxColourOff) << Name;
    EXPECT_LE(C.WorstDepthRel, Tol.DepthRel) << Name;
    if (!Ok)
    {
        // CPU | GPU | differences (red: hit cell differs, yellow: colour differs).
        std::vector<uint8_t> Diff(Px * 4 * 3);
        for (uint32_t Y = 0; Y < H; ++Y)
            for (uint32_t X = 0; X < W; ++X)
            {
                const size_t I = size_t(Y) * W + X, Row = size_t(Y) * W * 3;
                std::memcpy(&Diff[4 * (Row + X)], &Cpu[4 * I], 4);
                std::memcpy(&Diff[4 * (Row + W + X)], &Gpu[4 * I], 4);
                uint8_t* D = &Diff[4 * (Row + 2 * W + X)];
                D[0] = Bad[I] ? 255 : Cpu[4 * I] / 4;
                D[1] = Bad[I] == 2 ? 255 : Cpu[4 * I + 1] / 4;
                D[2] = Cpu[4 * I + 2] / 4;
                D[3] = 255;
            }
        const std::string Path = sbr_test::OutputFile(std::string("gpu_") + Name + "_diff.png");
        SBR_WritePNG(Path.c_str(), Diff.data(), W * 3, H);
        ADD_FAILURE() << Name << ": cells agree on " << C.CellAgreement * 100 << "% of pixels, colours off on "
                      << C.ColourOff * 100 << "%, worst depth " << C.WorstDepthRel << "; diff image " << Path;
    }
    return C;
}

sbr_render_options Shading(sbr_shading S, uint32_t Shadows = 0, double Lod = 0)
{
    sbr_render_options O{};
    O.Shading = S;
    O.Shadows = Shadows;
    O.LodPixels = Lod;
    return O;
}

// ---- golden comparisons ------------------------------------------------------------------------

TEST(RenderGL, HeadlessContextAndInfo)
{
    Scene S;
    Build(S, Kind::Box, 5);
    RenderData R;
    Create(R, S.S);
    sbr_render_data_info I{};
    ASSERT_EQ(SBR_GetRenderDataInfo(R.Rd, &I), SBR_OK);
    EXPECT_NE(std::string(I.Renderer), "");
    EXPECT_EQ(std::string(I.Platform).rfind("EGL ", 0), 0u) << I.Platform;
    EXPECT_GE(I.MaxStorageBlockBytes, uint64_t(1) << 24);
    EXPECT_EQ(I.BlockBuffers, 1u);
    std::printf("renderer: %s, %s, %s, max storage block %llu bytes\n", I.Renderer, I.Version, I.Platform,
                (unsigned long long)I.MaxStorageBlockBytes);
    EXPECT_EQ(R.GLErrors(), 0u);
}

TEST(RenderGL, BuiltInShapesMatchCpu)
{
    const sbr_view_data V = Camera(160, 120, {1.25, 0.95, -0.45}, {0.5, 0.5, 0.5});
    for (Kind K : {Kind::SolidSphere, Kind::Shell, Kind::Box})
    {
        Scene S;
        Build(S, K, 7);
        RenderData R;
        Create(R, S.S);
        const std::string Name = "shape" + std::to_string(int(K));
        Compare(S.S, R.Rd, V, Shading(SBR_SHADING_FULL, 1), (Name + "_full").c_str());
        Compare(S.S, R.Rd, V, Shading(SBR_SHADING_NORMALS), (Name + "_normals").c_str());
        Compare(S.S, R.Rd, V, Shading(SBR_SHADING_DEPTH), (Name + "_depth").c_str());
        Compare(S.S, R.Rd, V, Shading(SBR_SHADING_ALBEDO), (Name + "_albedo").c_str());
        // A flat background in every mode, and a light from the side.
        for (sbr_shading Mode : {SBR_SHADING_FULL, SBR_SHADING_ALBEDO, SBR_SHADING_DEPTH, SBR_SHADING_NORMALS})
        {
            sbr_render_options O = Shading(Mode, Mode == SBR_SHADING_FULL);
            O.HasBackground = 1;
            O.Background = sbrv3{0.1f, 0.6f, 0.3f};
            O.LightDir = sbrv3{-1.0f, 0.2f, -0.5f};
            Compare(S.S, R.Rd, V, O, (Name + "_background" + std::to_string(int(Mode))).c_str());
            O.Background.Y = NAN;
            std::vector<uint8_t> Px(size_t(V.Width) * V.Height * 4);
            sbr_gpu_target T{};
            T.RGBA = Px.data();
            EXPECT_EQ(SBR_DrawRenderData(R.Rd, &V, &O, &T, nullptr), SBR_ERROR_INVALID_ARGUMENT);
        }
        EXPECT_EQ(R.GLErrors(), 0u);
    }
}

TEST(RenderGL, TerrainWithShadowsAndWithoutAttributesMatchesCpu)
{
    const sbr_view_data V = Camera(200, 120, {-0.38, 0.82, -0.48}, {0.5, 0.14, 0.5});
    for (Kind K : {Kind::Terrain, Kind::TerrainNoAttr})
    {
        Scene S;
        Build(S, K, 8);
        RenderData R;
        Create(R, S.S);
        Compare(S.S, R.Rd, V, Shading(SBR_SHADING_FULL, 1), K == Kind::Terrain ? "terrain" : "terrain_face_normals");
        EXPECT_EQ(R.GLErrors(), 0u);
    }
}

TEST(RenderGL, DoublePrecisionIsExact)
{
    // In double the GPU runs the CPU's arithmetic: every hit cell agrees.
    Scene S;
    Build(S, Kind::Shell, 8);
    RenderData R;
    Create(R, S.S, SBR_GPU_PRECISION_DOUBLE);
    sbr_render_data_info I{};
    SBR_GetRenderDataInfo(R.Rd, &I);
    EXPECT_EQ(I.Double, 1u);
    Tolerance T;
    T.MinCellAgreement = 1.0;
    T.DepthRel = 1e-6;
    Compare(S.S, R.Rd, Camera(160, 120, {0.5, 0.62, -0.25}, {0.5, 0.5, 0.5}), Shading(SBR_SHADING_FULL, 1), "double", T);
    EXPECT_EQ(R.GLErrors(), 0u);
}

TEST(RenderGL, CamerasInsideAndAxisAligned)
{
    Scene S;
    Build(S, Kind::Terrain, 8);
    RenderData R;
    Create(R, S.S);
    // Inside the scene, under the terrain surface and above it, looking along each axis (odd sizes:
    // the centre row and column have exactly zero direction components).
    Compare(S.S, R.Rd, Camera(161, 121, {0.5, 0.3, 0.5}, {0.9, 0.1, 0.7}), Shading(SBR_SHADING_FULL), "inside");
    Compare(S.S, R.Rd, Camera(161, 121, {0.5, 0.05, 0.5}, {0.5, 0.05, 1.5}), Shading(SBR_SHADING_NORMALS), "inside_ground");
    Compare(S.S, R.Rd, Camera(161, 121, {0.5, 2.0, 0.5}, {0.5, -1.0, 0.5}, {0, 0, 1}), Shading(SBR_SHADING_FULL, 1), "down");
    Compare(S.S, R.Rd, Camera(161, 121, {-0.5, 0.3, 0.5}, {1.5, 0.3, 0.5}), Shading(SBR_SHADING_DEPTH), "along_x");
    Compare(S.S, R.Rd, Camera(161, 121, {0.5, 0.3, 1.7}, {0.5, 0.3, -1.0}), Shading(SBR_SHADING_FULL), "along_minus_z");
    EXPECT_EQ(R.GLErrors(), 0u);
}

TEST(RenderGL, LevelOfDetailMatchesCpu)
{
    Scene S;
    Build(S, Kind::Shell, 9);
    RenderData R;
    Create(R, S.S);
    const sbr_view_data V = Camera(160, 120, {1.6, 1.2, -0.9}, {0.5, 0.5, 0.5});
    Compare(S.S, R.Rd, V, Shading(SBR_SHADING_FULL, 0, 1.0), "lod1");
    Compare(S.S, R.Rd, V, Shading(SBR_SHADING_FULL, 0, 8.0), "lod8");
    // Far enough away for the whole scene to be one cell (the root's attributes).
    Compare(S.S, R.Rd, Camera(64, 48, {40, 30, -30}, {0.5, 0.5, 0.5}), Shading(SBR_SHADING_FULL, 0, 200.0), "lod_root");
    EXPECT_EQ(R.GLErrors(), 0u);
}

TEST(RenderGL, DeepScenesNearTheSurface)
{
    // MaxDepth 16 and 20 (auto precision: double): a sphere shell of radius 48 voxels at the centre
    // of the scene, the camera a few voxels above its top.
    for (uint32_t D : {16u, 20u})
    {
        Scene S;
        Build(S, Kind::Shell, D, 48);
        RenderData R;
        Create(R, S.S);
        sbr_render_data_info I{};
        SBR_GetRenderDataInfo(R.Rd, &I);
        EXPECT_EQ(I.Double, 1u);
        const double Vox = std::ldexp(1.0, -int(D));
        const double Top = 0.5 + 48 * Vox;
        const sbr_dvec3 Eye{0.5 + 3 * Vox, Top + 6 * Vox, 0.5 - 2 * Vox};
        const std::string Name = "deep" + std::to_string(D);
        Compare(S.S, R.Rd, Camera(160, 120, Eye, {0.5 + 20 * Vox, Top - 10 * Vox, 0.5 + 15 * Vox}),
                Shading(SBR_SHADING_FULL, 1), Name.c_str());
        Compare(S.S, R.Rd, Camera(160, 120, Eye, {0.5 + 3 * Vox, 0.0, 0.5 - 2 * Vox}, {0, 0, 1}),
                Shading(SBR_SHADING_NORMALS), (Name + "_down").c_str());
        // And from outside, the whole sphere in view.
        Compare(S.S, R.Rd, Camera(160, 120, {0.5 + 150 * Vox, 0.5 + 90 * Vox, 0.5 - 120 * Vox}, {0.5, 0.5, 0.5}),
                Shading(SBR_SHADING_FULL), (Name + "_outside").c_str());
        EXPECT_EQ(R.GLErrors(), 0u);
    }
}

TEST(RenderGL, SplitStorageBuffersMatchCpu)
{
    // Buffers limited to about a sixth of the larger heap: nodes or records (or both) span several
    // buffers, chosen in the kernel by a switch.
    Scene S;
    Build(S, Kind::Shell, 9);
    sbr_scene_info Info{};
    SBR_GetSceneInfo(S.S, &Info);
    sbr_scene_stats St{};
    SBR_GetSceneStats(S.S, &St);
    const uint64_t BlockHeap = St.Blocks * uint64_t(Info.EntriesPerBlock) * 8;
    uint64_t Limit = 1;
    while (Limit * 6 < std::max(BlockHeap, St.AttributeBytes)) Limit *= 2;
    Limit = std::max(Limit, uint64_t(Info.EntriesPerBlock) * 8);
    RenderData R;
    Create(R, S.S, SBR_GPU_PRECISION_AUTO, Limit);
    sbr_render_data_info I{};
    SBR_GetRenderDataInfo(R.Rd, &I);
    EXPECT_GT(I.BlockBuffers + I.RecordBuffers, 2u) << "limit " << Limit;
    EXPECT_LE(I.BlockBuffers, 8u);
    EXPECT_LE(I.RecordBuffers, 8u);
    Compare(S.S, R.Rd, Camera(160, 120, {1.25, 0.95, -0.45}, {0.5, 0.5, 0.5}), Shading(SBR_SHADING_FULL, 1), "split");
    // The attribute copy costs at most 1.5x the records' own bytes.
    EXPECT_LE(double(I.AttributeBytes), 1.5 * double(I.RawAttributeBytes));
    EXPECT_EQ(R.GLErrors(), 0u);
}

TEST(RenderGL, W4CameraOnW2MatchesCpuPath)
{
    // W4 of WORKLOADS.md on W2 d = 10 (sphere shell, no attributes): same hits and depth statistics
    // as the CPU path, both cameras, 1280x720.
    Scene S;
    Build(S, Kind::ShellNoAttr, 10);
    RenderData R;
    Create(R, S.S);
    for (sbr_dvec3 Eye : {sbr_dvec3{1.6, 1.2, -0.9}, sbr_dvec3{0.5, 0.62, -0.25}})
    {
        const sbr_view_data V = Camera(1280, 720, Eye, {0.5, 0.5, 0.5});
        const sbr_render_options O = Shading(SBR_SHADING_DEPTH);
        std::vector<float> Depth(size_t(1280) * 720);
        sbr_gpu_target T{};
        T.Depth = Depth.data();
        sbr_gpu_frame_stats G{};
        ASSERT_EQ(SBR_DrawRenderData(R.Rd, &V, &O, &T, &G), SBR_OK) << SBR_GetLastError();
        std::vector<uint8_t> Rgba(size_t(1280) * 720 * 4);
        sbr_render_stats C{};
        ASSERT_EQ(SBR_RenderImageCPU(S.S, &V, &O, Rgba.data(), nullptr, &C), SBR_OK);
        EXPECT_EQ(G.ReadBack, 1u);
        EXPECT_LE(std::fabs(double(G.Hits) - double(C.Hits)), 1e-4 * double(C.Hits));
        EXPECT_NEAR(G.DepthMin, C.DepthMin, 1e-5 * C.DepthMin);
        EXPECT_NEAR(G.DepthMean, C.DepthMean, 1e-5 * C.DepthMean);
        EXPECT_NEAR(G.DepthMax, C.DepthMax, 1e-5 * C.DepthMax);
        EXPECT_GT(G.GpuMs, 0.0);
        EXPECT_TRUE(G.GpuTimer != nullptr);
        std::printf("W4 eye (%g, %g, %g): GPU %llu hits, mean %.7f, %.1f ms (%s); CPU %llu hits, mean %.7f\n", Eye.X, Eye.Y,
                    Eye.Z, (unsigned long long)G.Hits, G.DepthMean, G.GpuMs, G.GpuTimer, (unsigned long long)C.Hits,
                    C.DepthMean);
    }
    EXPECT_EQ(R.GLErrors(), 0u);
}

TEST(RenderGL, BeamStartGivesTheSameHits)
{
    // The beam pre-pass only moves each ray's start forward to just before its tile's nearest
    // occupied cell: every pixel's hit cell and depth equal those of rays traced from the eye
    // (NoBeam), bit for bit, in float and in double, on scenes with far pointers (tiny blocks),
    // from outside, near the surface and inside the scene, with shadows and normals shading, and
    // with the scene partly or wholly out of view.
    struct Case
    {
        Kind K;
        uint32_t Depth;
        sbr_dvec3 Eye, Target;
        sbr_shading Shade;
        uint32_t Shadows;
        bool InView = true;
    };
    const Case Cases[] = {
        {Kind::ShellNoAttr, 10, {1.6, 1.2, -0.9}, {0.5, 0.5, 0.5}, SBR_SHADING_DEPTH, 0},
        {Kind::ShellNoAttr, 10, {0.5, 0.62, -0.25}, {0.5, 0.5, 0.5}, SBR_SHADING_DEPTH, 0},
        {Kind::Terrain, 9, {0.1, 0.45, 0.1}, {0.8, 0.1, 0.9}, SBR_SHADING_FULL, 1},
        {Kind::Shell, 8, {0.5, 0.5, 0.5}, {0.9, 0.6, 0.2}, SBR_SHADING_NORMALS, 0},
        {Kind::Box, 7, {0.5, 1.5, -0.6}, {0.5, 0.2, 0.5}, SBR_SHADING_FULL, 0},
        // The root cube partly off the image (the beam searches only the tiles of its projection;
        // the rest are cleared to the sky), and not in view at all (no tile listed).
        {Kind::Shell, 8, {1.2, 0.7, -0.8}, {1.3, 0.55, 0.5}, SBR_SHADING_FULL, 0},
        {Kind::Shell, 8, {0.5, 0.5, -0.6}, {0.5, 0.5, -2.0}, SBR_SHADING_FULL, 0, false},
    };
    for (const Case& C : Cases)
    {
        Scene S;
        Build(S, C.K, C.Depth);
        for (sbr_gpu_precision Pr : {SBR_GPU_PRECISION_FLOAT, SBR_GPU_PRECISION_DOUBLE})
        {
            const sbr_view_data V = Camera(203, 117, C.Eye, C.Target);
            const size_t Px = size_t(V.Width) * V.Height;
            std::vector<int32_t> Cells[2];
            std::vector<float> Depth[2];
            std::vector<uint8_t> Rgba[2];
            for (int NoBeam = 0; NoBeam < 2; ++NoBeam)
            {
                sbr_render_data_options O{};
                O.Context = SBR_GL_CONTEXT_HEADLESS;
                O.Debug = 1;
                O.Precision = Pr;
                O.NoBeam = uint32_t(NoBeam);
                RenderData R;
                ASSERT_EQ(SBR_CreateRenderData(S.S, &O, &R.Rd), SBR_OK) << SBR_GetLastError();
                Cells[NoBeam].resize(Px * 4);
                Depth[NoBeam].resize(Px);
                Rgba[NoBeam].resize(Px * 4);
                sbr_gpu_target T{};
                T.Cells = Cells[NoBeam].data();
                T.Depth = Depth[NoBeam].data();
                T.RGBA = Rgba[NoBeam].data();
                const sbr_render_options Opt = Shading(C.Shade, C.Shadows);
                sbr_gpu_frame_stats St{};
                ASSERT_EQ(SBR_DrawRenderData(R.Rd, &V, &Opt, &T, &St), SBR_OK) << SBR_GetLastError();
                if (NoBeam)
                {
                    EXPECT_EQ(St.BeamMs, 0.0);
                }
                EXPECT_EQ(R.GLErrors(), 0u);
            }
            size_t CellsDiffer = 0, DepthDiffer = 0, RgbaDiffer = 0;
            for (size_t I = 0; I < Px; ++I)
            {
                CellsDiffer += std::memcmp(&Cells[0][4 * I], &Cells[1][4 * I], 16) != 0;
                DepthDiffer += std::memcmp(&Depth[0][I], &Depth[1][I], 4) != 0;
                RgbaDiffer += std::memcmp(&Rgba[0][4 * I], &Rgba[1][4 * I], 4) != 0;
            }
            const size_t Hits = size_t(std::count_if(Depth[1].begin(), Depth[1].end(), [](float D) { return std::isfinite(D); }));
            if (C.InView) EXPECT_GT(Hits, Px / 20) << "depth " << C.Depth << ": the camera should see the scene";
            else EXPECT_EQ(Hits, 0u) << "depth " << C.Depth << ": the scene is behind the camera";
            EXPECT_EQ(CellsDiffer, 0u) << "depth " << C.Depth << " precision " << int(Pr);
            EXPECT_EQ(DepthDiffer, 0u) << "depth " << C.Depth << " precision " << int(Pr);
            EXPECT_EQ(RgbaDiffer, 0u) << "depth " << C.Depth << " precision " << int(Pr);
        }
    }
}

// ---- incremental updates -----------------------------------------------------------------------

// An edit done by hand on the node words (the edits module's change tracking lists such blocks):
// the nodes in slots [Begin, End) of block B lose a leaf octant (no sibling array or record moves,
// so the scene stays valid without attributes), or, with attributes, their colours are repainted.
void EditBlock(sbr_svo* S, uint32_t B, uint32_t Begin, uint32_t End, bool Paint)
{
    sbr::Block& Blk = *S->Blocks[B];
    for (uint32_t Slot = Begin; Slot < End && Slot < Blk.NextFreeSlot; ++Slot)
    {
        uint32_t& N = Blk.Entries[Slot];
        if (Paint)
        {
            const uint32_t Occ = sbr::OccupiedMask(N);
            for (uint32_t Oct = 0; Oct < 8; ++Oct)
                if (Occ >> Oct & 1u)
                {
                    uint8_t* A = Blk.Records().data() +
                                 size_t(sbr::FirstRecord(Blk, Slot) + sbr::PopCount(Occ & ((1u << Oct) - 1u))) * S->AttrStride;
                    const uint32_t Red = 0xFF2020E0u;
                    std::memcpy(A + S->ColourOffset, &Red, 4);
                }
        }
        else
        {
            // The lowest leaf octant, where the node keeps another child (no node may be empty).
            const uint32_t Leaf = sbr::LeafMask(N) & (0u - sbr::LeafMask(N));
            if (Leaf && sbr::PopCount(sbr::OccupiedMask(N)) > 1) N &= ~(Leaf | Leaf << SBR_NODE_OCCUPIED_SHIFT);
        }
    }
}

TEST(RenderGL, IncrementalUpdateUploadsOnlyTheEditedBlock)
{
    for (bool Paint : {false, true})
    {
        Scene S;
        Build(S, Paint ? Kind::Shell : Kind::ShellNoAttr, 9);
        RenderData R;
        Create(R, S.S);
        sbr_scene_stats St{};
        SBR_GetSceneStats(S.S, &St);
        const sbr_view_data V = Camera(160, 120, {1.25, 0.95, -0.45}, {0.5, 0.5, 0.5});
        Compare(S.S, R.Rd, V, Shading(SBR_SHADING_FULL), Paint ? "before_paint" : "before_edit");
        // Edit a stretch of the block holding the most leaves in view: the last one, and the one
        // in the middle.
        const uint32_t NB = uint32_t(St.Blocks);
        std::vector<uint32_t> Edited = {NB - 1};
        if (NB > 2) Edited.push_back(NB / 2);
        for (uint32_t B : Edited) EditBlock(S.S, B, 0, 4000, Paint);
        ASSERT_EQ(SBR_ValidateScene(S.S), SBR_OK) << SBR_GetLastError();
        sbr_gpu_update_stats U{};
        ASSERT_EQ(SBR_UpdateRenderData(R.Rd, S.S, Edited.data(), Edited.size(), &U), SBR_OK) << SBR_GetLastError();
        EXPECT_EQ(U.BlocksUploaded, Edited.size());
        sbr_scene_info Info{};
        SBR_GetSceneInfo(S.S, &Info);
        // Bytes proportional to the edited blocks (nodes, offsets, records, far pointers), not the scene.
        uint64_t Expected = 0;
        for (uint32_t B : Edited)
        {
            const sbr::Block& Blk = *S.S->Blocks[B];
            // The block's directory entry: its far table, then stream 0's {first word, stride}.
            Expected += uint64_t(Blk.NextFreeSlot) * 4 + Blk.GroupBase.size() * 4 + Blk.Records().size() +
                        Blk.FarPtrs.size() * 8 + 12;
        }
        EXPECT_LE(U.BytesUploaded, Expected);
        EXPECT_LT(U.BytesUploaded, St.TotalBytes / 2 + 1) << "scene " << St.TotalBytes << " bytes";
        const Compared C = Compare(S.S, R.Rd, V, Shading(SBR_SHADING_FULL), Paint ? "after_paint" : "after_edit");
        // And a full re-upload gives the same image.
        ASSERT_EQ(SBR_UpdateRenderData(R.Rd, S.S, nullptr, 0, &U), SBR_OK) << SBR_GetLastError();
        EXPECT_EQ(U.BlocksUploaded, NB);
        const Compared Full = Compare(S.S, R.Rd, V, Shading(SBR_SHADING_FULL), Paint ? "full_paint" : "full_edit");
        EXPECT_EQ(C.GpuHits, Full.GpuHits);
        EXPECT_EQ(R.GLErrors(), 0u);
    }
}

TEST(RenderGL, BrushEditsAndIncrementalUpdateMatchCpu)
{
    // Edits through the public API, their change tracking (SBR_TakeChanges) listing the blocks to
    // upload: after each batch the GPU image equals a CPU render of the edited scene, and the bytes
    // uploaded follow the edit, not the scene.
    Scene S;
    Build(S, Kind::Shell, 9);
    RenderData R;
    Create(R, S.S);
    auto Take = [&](std::vector<uint32_t>& Blocks, sbr_change_info& CI) {
        ASSERT_EQ(SBR_TakeChanges(S.S, nullptr, 0, &CI), SBR_OK) << SBR_GetLastError();
        std::vector<sbr_block_change> Ch(size_t(CI.ChangedBlocks));
        ASSERT_EQ(SBR_TakeChanges(S.S, Ch.data(), Ch.size(), &CI), SBR_OK) << SBR_GetLastError();
        Blocks.clear();
        for (const sbr_block_change& C : Ch) Blocks.push_back(C.Block);
    };
    std::vector<uint32_t> Blocks;
    sbr_change_info CI{};
    Take(Blocks, CI); // whatever the build left listed: already uploaded
    const sbr_view_data V = Camera(160, 120, {1.25, 0.95, -0.45}, {0.5, 0.5, 0.5});
    // The shell's surface point facing the camera, in voxels.
    const sbr_dvec3 P{389.7, 336.0, 86.8};
    const sbr_brush_op Ops[] = {SBR_BRUSH_REMOVE, SBR_BRUSH_ADD, SBR_BRUSH_PAINT, SBR_BRUSH_REMOVE};
    for (int Step = 0; Step < 4; ++Step)
    {
        sbr_brush B{};
        B.Shape = Step == 1 ? SBR_BRUSH_BOX : SBR_BRUSH_SPHERE;
        B.Op = Ops[Step];
        B.Centre = Step == 3 ? P : sbr_dvec3{P.X + 10.0 * Step, P.Y - 6.0 * Step, P.Z};
        B.Radius = Step == 3 ? 12 : 8;
        B.HalfExtent = {6, 6, 6};
        B.Colour = 0xFF3050F0u;
        uint64_t Changed = 0;
        ASSERT_EQ(SBR_ApplyBrush(S.S, &B, &Changed), SBR_OK) << SBR_GetLastError();
        EXPECT_GT(Changed, 0u) << "step " << Step;
        Take(Blocks, CI);
        sbr_gpu_update_stats U{};
        ASSERT_EQ(SBR_UpdateRenderData(R.Rd, S.S, CI.Relaid ? nullptr : Blocks.data(), CI.Relaid ? 0 : Blocks.size(), &U),
                  SBR_OK)
            << SBR_GetLastError();
        sbr_scene_stats St{};
        SBR_GetSceneStats(S.S, &St);
        if (!CI.Relaid)
        {
            EXPECT_LT(U.BytesUploaded, St.TotalBytes / 4) << "step " << Step;
        }
        std::printf("brush step %d: %llu voxels changed, %zu blocks, %llu bytes uploaded (changes %llu bytes, scene %llu), %.2f ms\n",
                    Step, (unsigned long long)Changed, Blocks.size(), (unsigned long long)U.BytesUploaded,
                    (unsigned long long)CI.Bytes, (unsigned long long)St.TotalBytes, U.WallMs);
        const std::string Name = "brush" + std::to_string(Step);
        Compare(S.S, R.Rd, V, Shading(SBR_SHADING_FULL, 1), Name.c_str());
    }
    EXPECT_EQ(R.GLErrors(), 0u);
}

TEST(RenderGL, RangeUploadsAreExactAndTheStagingRingIsFenced)
{
    // SBR_UpdateRenderDataRanges sends exactly the changed ranges (SBR_TakeChanges), or whole the
    // blocks it reports as moved; the bytes follow the edit's tracked ranges, not the scene. The staging ring is
    // tiny (4 slots of 4 KiB), so the first upload and the larger edits wrap it many times within
    // one call: each slot is fenced and waited for before it is written again, and the images stay
    // those of the CPU renderer.
    Scene S;
    Build(S, Kind::Shell, 9);
    sbr_render_data_options O{};
    O.Context = SBR_GL_CONTEXT_HEADLESS;
    O.Debug = 1;
    O.StagingBytes = 16384;
    RenderData R;
    ASSERT_EQ(SBR_CreateRenderData(S.S, &O, &R.Rd), SBR_OK) << SBR_GetLastError();
    sbr_change_info CI{};
    ASSERT_EQ(SBR_TakeChanges(S.S, nullptr, 0, &CI), SBR_OK);
    std::vector<sbr_block_change> Ch(size_t(CI.ChangedBlocks) + 1);
    ASSERT_EQ(SBR_TakeChanges(S.S, Ch.data(), Ch.size(), &CI), SBR_OK); // the build's: already uploaded
    uint32_t Blocks = CI.Blocks;
    const sbr_view_data V = Camera(160, 120, {1.25, 0.95, -0.45}, {0.5, 0.5, 0.5});
    const sbr_dvec3 P{389.7, 336.0, 86.8}; // the surface facing the camera, voxels
    sbr_scene_stats Scn{};
    SBR_GetSceneStats(S.S, &Scn);
    const sbr_brush_op Ops[] = {SBR_BRUSH_PAINT, SBR_BRUSH_REMOVE, SBR_BRUSH_ADD, SBR_BRUSH_PAINT, SBR_BRUSH_ADD};
    const double Radii[] = {3, 8, 8, 20, 2};
    uint64_t Exact = 0;
    for (int Step = 0; Step < 5; ++Step)
    {
        sbr_brush B{};
        B.Shape = SBR_BRUSH_SPHERE;
        B.Op = Ops[Step];
        B.Centre = sbr_dvec3{P.X + 7.0 * Step, P.Y - 5.0 * Step, P.Z};
        B.Radius = Radii[Step];
        B.Colour = 0xFF20C0F0u + uint32_t(Step);
        uint64_t Changed = 0;
        ASSERT_EQ(SBR_ApplyBrush(S.S, &B, &Changed), SBR_OK) << SBR_GetLastError();
        ASSERT_GT(Changed, 0u);
        ASSERT_EQ(SBR_TakeChanges(S.S, nullptr, 0, &CI), SBR_OK);
        Ch.resize(size_t(CI.ChangedBlocks));
        ASSERT_EQ(SBR_TakeChanges(S.S, Ch.data(), Ch.size(), &CI), SBR_OK);
        ASSERT_EQ(CI.Relaid, 0u);
        // The bytes of the listed ranges, record bytes widened to whole words, counted here; a block
        // the scene gained also gets its directory entry (12 bytes: far table, stream 0's place and stride).
        uint64_t Expected = 0, Whole = 0, Tracked = 0;
        for (const sbr_block_change& C : Ch)
        {
            if (C.Block >= Blocks) Expected += 12;
            // What the change tracking counts: 8 bytes a node (its word and its first-record offset).
            Tracked += uint64_t(C.NodeEnd - C.NodeBegin) * 8 + uint64_t(C.FarPtrEnd - C.FarPtrBegin) * 8;
            if (C.AttrEnd > C.AttrBegin) Tracked += uint64_t((C.AttrEnd + 3) / 4 - C.AttrBegin / 4) * 4;
            const sbr::Block& Blk = *S.S->Blocks[C.Block];
            // The node words, the rank directory words of the groups they touch, the far pointers.
            const uint32_t Groups = uint32_t(Blk.GroupBase.size());
            const uint32_t G0 = std::min(C.NodeBegin / 8, Groups), G1 = std::min((C.NodeEnd + 7) / 8, Groups);
            Expected += uint64_t(C.NodeEnd - C.NodeBegin) * 4 + uint64_t(G1 - G0) * 4 + uint64_t(C.FarPtrEnd - C.FarPtrBegin) * 8;
            if (C.AttrEnd > C.AttrBegin) Expected += uint64_t((C.AttrEnd + 3) / 4 - C.AttrBegin / 4) * 4;
            Whole = std::max<uint64_t>(Whole, uint64_t(Blk.NextFreeSlot) * 4 + uint64_t(Groups) * 4 + Blk.Records().size() +
                                                  Blk.FarPtrs.size() * 8 + 12);
        }
        sbr_gpu_update_stats U{};
        ASSERT_EQ(SBR_UpdateRenderDataRanges(R.Rd, S.S, Ch.data(), Ch.size(), SBR_GPU_UPDATE_WAIT, &U), SBR_OK)
            << SBR_GetLastError();
        std::vector<uint32_t> Distinct;
        for (const sbr_block_change& C : Ch) Distinct.push_back(C.Block);
        std::sort(Distinct.begin(), Distinct.end());
        Distinct.erase(std::unique(Distinct.begin(), Distinct.end()), Distinct.end());
        EXPECT_EQ(U.BlocksUploaded, Distinct.size()); // a block with several ranges is listed once per range
        if (U.BlocksMoved == 0)
        {
            EXPECT_EQ(U.BytesUploaded, Expected) << "step " << Step;
            ++Exact;
        }
        else
        {
            EXPECT_LE(U.BytesUploaded, Expected + U.BlocksMoved * Whole) << "step " << Step;
        }
        // The ranges are what the change tracking reports (its bytes, widened to words), a share of the scene.
        EXPECT_GE(Tracked, CI.Bytes);
        EXPECT_LE(Tracked, CI.Bytes + 16 * Ch.size());
        EXPECT_LE(Expected, Tracked + 8 * Ch.size()); // the GPU sends 4 bytes a node, 4 a group
        Blocks = CI.Blocks;
        EXPECT_LT(U.BytesUploaded, Scn.TotalBytes / 4) << "step " << Step;
        std::printf("range step %d (r %g): %zu blocks, %llu bytes (ranges %llu), %u moved, %u fence waits, %.2f ms\n", Step,
                    Radii[Step], Ch.size(), (unsigned long long)U.BytesUploaded, (unsigned long long)Expected, U.BlocksMoved,
                    U.FenceWaits, U.WallMs);
        const std::string Name = "ranges" + std::to_string(Step);
        Compare(S.S, R.Rd, V, Shading(SBR_SHADING_FULL), Name.c_str());
    }
    EXPECT_GE(Exact, 2u); // the paints at least
    // An empty list uploads nothing; a bad block index is refused.
    sbr_gpu_update_stats U{};
    ASSERT_EQ(SBR_UpdateRenderDataRanges(R.Rd, S.S, nullptr, 0, 0, &U), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(U.BytesUploaded, 0u);
    sbr_block_change Bad{};
    Bad.Block = 1u << 30;
    EXPECT_EQ(SBR_UpdateRenderDataRanges(R.Rd, S.S, &Bad, 1, 0, &U), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(SBR_UpdateRenderDataRanges(R.Rd, S.S, nullptr, 1, 0, &U), SBR_ERROR_NULL_POINTER);
    EXPECT_EQ(SBR_UpdateRenderDataRanges(R.Rd, S.S, &Bad, 0, 8, &U), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(R.GLErrors(), 0u);
}

// Every block's arrays, as an upload copies them (node words, first-record offsets, far pointers,
// record bytes), to diff against after an edit.
struct BlockImage
{
    std::vector<uint32_t> Nodes, Bases, Far;
    std::vector<uint8_t> Recs;
};
std::vector<BlockImage> Snapshot(const sbr_svo* S)
{
    std::vector<BlockImage> Out;
    for (uint32_t B = 0;; ++B)
    {
        sbr_block_data D{};
        if (SBR_GetBlockData(S, B, &D) != SBR_OK) break;
        BlockImage I;
        I.Nodes.assign(D.Nodes, D.Nodes + D.NodeCount);
        if (D.AttrBase) I.Bases.assign(D.AttrBase, D.AttrBase + D.NodeCount);
        I.Far.assign(D.FarPtrs, D.FarPtrs + 2 * size_t(D.FarPtrCount));
        I.Recs.assign(D.AttrRecords, D.AttrRecords + D.AttrBytes);
        Out.push_back(std::move(I));
    }
    return Out;
}
// Bytes the GPU copy must receive to go from Before to After: the 4-byte words that differ (a
// word past the old end counts as different), whole blocks for blocks the scene gained.
uint64_t ChangedBytes(const std::vector<BlockImage>& Before, const std::vector<BlockImage>& After)
{
    auto Words = [](const auto& A, const auto& B, size_t Unit) {
        uint64_t N = 0;
        for (size_t I = 0; I < B.size(); I += Unit)
            if (I >= A.size() || std::memcmp(&A[I], &B[I], std::min(Unit, B.size() - I) * sizeof(B[0])) != 0) N += 4;
        return N;
    };
    uint64_t Bytes = 0;
    for (size_t B = 0; B < After.size(); ++B)
    {
        static const BlockImage kEmpty{};
        const BlockImage& O = B < Before.size() ? Before[B] : kEmpty;
        const BlockImage& N = After[B];
        Bytes += Words(O.Nodes, N.Nodes, 1) + Words(O.Bases, N.Bases, 1) + Words(O.Far, N.Far, 1) + Words(O.Recs, N.Recs, 4);
    }
    return Bytes;
}

TEST(RenderGL, SmallBrushUploadsFollowWhatTheEditWrote)
{
    // The change tracking keeps several ranges per block, so a small brush sends about what it
    // wrote (diffed here, block by block, before and after the edit), not everything between its
    // first and last write in each block; the GPU image after the range update is the CPU one.
    // With and without attributes (W7 is geometry only).
    for (const Kind K : {Kind::ShellNoAttr, Kind::Shell})
    {
        Scene S;
        Build(S, K, 9);
        RenderData R;
        Create(R, S.S);
        sbr_change_info CI{};
        std::vector<sbr_block_change> Ch;
        auto Take = [&] { Ch = TakeAllChanges(S.S, CI); };
        Take(); // the build's: already uploaded
        const sbr_view_data V = Camera(160, 120, {1.25, 0.95, -0.45}, {0.5, 0.5, 0.5});
        const sbr_dvec3 P{389.7, 336.0, 86.8}; // the surface facing the camera, voxels
        const double Radii[] = {2, 3, 8, 2, 5};
        for (int Step = 0; Step < 5; ++Step)
        {
            const std::vector<BlockImage> Before = Snapshot(S.S);
            sbr_brush B{};
            B.Shape = SBR_BRUSH_SPHERE;
            B.Op = Step % 2 ? SBR_BRUSH_REMOVE : SBR_BRUSH_ADD;
            const double Shift = Step < 2 ? 0.0 : Step < 4 ? 9.0 : -6.0; // removes hit what the add before made
            B.Centre = sbr_dvec3{P.X + Shift, P.Y - 0.5 * Shift, P.Z - 0.3 * Shift};
            B.Radius = Radii[Step];
            B.Colour = 0xFF40A0E0u;
            uint64_t Changed = 0;
            ASSERT_EQ(SBR_ApplyBrush(S.S, &B, &Changed), SBR_OK) << SBR_GetLastError();
            ASSERT_GT(Changed, 0u);
            const uint64_t Written = ChangedBytes(Before, Snapshot(S.S));
            Take();
            ASSERT_EQ(CI.Relaid, 0u);
            sbr_gpu_update_stats U{};
            ASSERT_EQ(SBR_UpdateRenderDataRanges(R.Rd, S.S, Ch.data(), Ch.size(), SBR_GPU_UPDATE_WAIT, &U), SBR_OK)
                << SBR_GetLastError();
            std::printf("%s step %d (r %g): %llu voxels, %llu bytes differ, %llu uploaded in %zu ranges, %u moved\n",
                        K == Kind::Shell ? "attributes" : "geometry", Step, Radii[Step], (unsigned long long)Changed,
                        (unsigned long long)Written, (unsigned long long)U.BytesUploaded, Ch.size(), U.BlocksMoved);
            ASSERT_GT(Written, 0u);
            // A range also covers the unchanged words between writes it merged, and a written word
            // may keep its value (a node rewritten in place): a small multiple plus a little per
            // range. A block whose far table or records outgrew their GPU place sends that table.
            uint64_t Moved = 0;
            if (U.BlocksMoved)
                for (const sbr_block_change& C : Ch)
                    Moved += S.S->Blocks[C.Block]->FarPtrs.size() * 8 + S.S->Blocks[C.Block]->Records().size();
            EXPECT_LE(U.BytesUploaded, 3 * Written + 64 * Ch.size() + Moved) << "step " << Step;
            const std::string Name = std::string(K == Kind::Shell ? "small_attr" : "small_geom") + std::to_string(Step);
            Compare(S.S, R.Rd, V, Shading(SBR_SHADING_FULL), Name.c_str());
        }
        EXPECT_EQ(R.GLErrors(), 0u);
    }
}

// The GPU copy of every used slot read back through the kernel's own lookups (svo_gpu.glsl), one
// invocation per (block, slot): the node word, its group's rank directory word and, for each
// occupied octant, the words of the record sbr_attr_record finds. Compared with the CPU scene:
// the node words and GroupBase as stored, the records as sbr_svo::RecordIndex finds them.
constexpr uint32_t kReadWords = 2 + 8 * 2;
const char* const kReadBackBody = R"(
layout(local_size_x = 64) in;
layout(std430, binding = SBR_BIND_TEST) restrict buffer SbrTestOut { uint Out[]; };
void main()
{
    uint I = gl_GlobalInvocationID.x;
    if (I >= uint(SBR_TEST_SLOTS)) return;
    uint Blk = I / uint(SVO_ENTRIES_PER_BLOCK), Slot = I % uint(SVO_ENTRIES_PER_BLOCK);
    uint Node = sbr_block_word(Blk, Slot);
    Out[I * 18u] = Node;
#if SBR_REC_CHUNKS > 0
    Out[I * 18u + 1u] = sbr_block_word(Blk, uint(SVO_ENTRIES_PER_BLOCK) + (Slot >> 3u));
    uint Occ = (Node & SBR_NODE_OCCUPIED_MASK) >> SBR_NODE_OCCUPIED_SHIFT;
    for (uint Oct = 0u; Oct < 8u; ++Oct)
    {
        if ((Occ & (1u << Oct)) == 0u) continue;
        uint A = sbr_attr_record(Blk, Slot, Oct);
        for (uint W = 0u; W < uint(SBR_REC_WORDS); ++W) Out[I * 18u + 2u + 2u * Oct + W] = sbr_rec_word(A + W);
    }
#endif
}
)";

// Checks the GPU copy of S (see kReadBackBody) against S; What names the step.
void ExpectGpuCopyEqualsScene(const sbr_svo* S, sbr_render_data* Rd, const std::string& What)
{
    const uint32_t E = sbr::kEntriesPerBlock, NB = uint32_t(S->Blocks.size());
    const std::string Body = "#define SBR_TEST_SLOTS " + std::to_string(uint64_t(NB) * E) + "u\n" + kReadBackBody;
    std::vector<uint32_t> Out(size_t(NB) * E * kReadWords);
    ASSERT_EQ(sbr::gl::RunKernelForTest(Rd, Body.c_str(), NB * E, uint32_t(Out.size()), Out.data()), SBR_OK)
        << SBR_GetLastError();
    uint64_t BadNodes = 0, BadDir = 0, BadRecs = 0, Records = 0;
    for (uint32_t B = 0; B < NB; ++B)
    {
        const sbr::Block& Blk = *S->Blocks[B];
        for (uint32_t K = 0; K < Blk.NextFreeSlot; ++K)
        {
            const uint32_t* G = &Out[(size_t(B) * E + K) * kReadWords];
            const uint32_t N = Blk.Entries[K];
            // A free slot (occupied mask 0) holds its free-list link, which no reader follows and
            // the change list need not send: only its masks must be 0 on the GPU too.
            const bool Free = sbr::OccupiedMask(N) == 0;
            if ((Free ? (G[0] & 0xFFFFu) != 0 : G[0] != N) && BadNodes++ < 4)
                std::printf("%s: block %u slot %u (of %u): GPU node word %08x, CPU %08x\n", What.c_str(), B, K,
                            Blk.NextFreeSlot, G[0], N);
            if (!S->AttrStride) continue;
            BadDir += G[1] != Blk.GroupBase[K >> 3];
            for (uint32_t Oct = 0; Oct < 8; ++Oct)
            {
                if (!(sbr::OccupiedMask(N) >> Oct & 1u)) continue;
                ++Records;
                uint32_t Rec[2] = {0, 0};
                std::memcpy(Rec, S->Attr(sbr::NodeRef{B, K}, Oct), S->AttrStride);
                BadRecs += std::memcmp(Rec, G + 2 + 2 * Oct, S->AttrStride) != 0;
            }
        }
    }
    EXPECT_EQ(BadNodes, 0u) << What;
    EXPECT_EQ(BadDir, 0u) << What;
    EXPECT_EQ(BadRecs, 0u) << What << " (" << Records << " records)";
    if (S->AttrStride)
    {
        EXPECT_GT(Records, 0u) << What;
    }
}

TEST(RenderGL, RandomEditsKeepTheGpuDirectoryAndRecordsEqualToTheCpu)
{
    // Random brushes (add, remove, paint) near the shell's surface, each followed by a range
    // update: the GPU copy read back (node words, rank directory words, and every record found by
    // the kernel's lookup) equals the CPU scene, and so do the frames.
    Scene S;
    Build(S, Kind::Shell, 8);
    RenderData R;
    Create(R, S.S);
    ExpectGpuCopyEqualsScene(S.S, R.Rd, "built");
    sbr_change_info CI{};
    std::vector<sbr_block_change> Ch;
    auto Take = [&] { Ch = TakeAllChanges(S.S, CI); };
    Take(); // the build's: already uploaded
    uint64_t Seed = 0x9E3779B97F4A7C15ull;
    auto Next = [&] {
        Seed ^= Seed << 13;
        Seed ^= Seed >> 7;
        Seed ^= Seed << 17;
        return double(Seed >> 11) / double(1ull << 53);
    };
    const sbr_brush_op Ops[] = {SBR_BRUSH_ADD, SBR_BRUSH_REMOVE, SBR_BRUSH_PAINT};
    for (int Step = 0; Step < 12; ++Step)
    {
        // A point on the shell (radius 0.45 N about the centre), a brush of radius 1 to 9.
        const double Th = 2 * kPi * Next(), Z = 2 * Next() - 1, Rr = std::sqrt(1 - Z * Z), N = 256;
        sbr_brush B{};
        B.Shape = Step % 4 == 3 ? SBR_BRUSH_BOX : SBR_BRUSH_SPHERE;
        B.Op = Ops[Step % 3];
        B.Centre = {N / 2 + 0.45 * N * Rr * std::cos(Th), N / 2 + 0.45 * N * Rr * std::sin(Th), N / 2 + 0.45 * N * Z};
        B.Radius = 1 + 8 * Next();
        B.HalfExtent = {B.Radius, B.Radius * 0.5, B.Radius};
        B.Colour = 0xFF000000u | uint32_t(Next() * 0xFFFFFF);
        uint64_t Changed = 0;
        ASSERT_EQ(SBR_ApplyBrush(S.S, &B, &Changed), SBR_OK) << SBR_GetLastError();
        Take();
        sbr_gpu_update_stats U{};
        ASSERT_EQ(SBR_UpdateRenderDataRanges(R.Rd, S.S, CI.Relaid ? nullptr : Ch.data(), CI.Relaid ? 0 : Ch.size(),
                                             SBR_GPU_UPDATE_WAIT, &U),
                  SBR_OK)
            << SBR_GetLastError();
        if (CI.Relaid)
        {
            ASSERT_EQ(SBR_UpdateRenderData(R.Rd, S.S, nullptr, 0, &U), SBR_OK) << SBR_GetLastError();
        }
        ExpectGpuCopyEqualsScene(S.S, R.Rd, "step " + std::to_string(Step));
    }
    ASSERT_EQ(SBR_ValidateScene(S.S), SBR_OK) << SBR_GetLastError();
    const sbr_view_data V = Camera(96, 72, {1.25, 0.95, -0.45}, {0.5, 0.5, 0.5});
    Compare(S.S, R.Rd, V, Shading(SBR_SHADING_FULL), "random_edits");
    EXPECT_EQ(R.GLErrors(), 0u);
}

// ---- channels (the channel heap) -----------------------------------------------------------------

// A user channel set with every type and component count, sampled from a hash of the leaf box
// and a seed; "steady" is uniform in every block (one value each), "unsampled" keeps its default.
struct ChannelSpec
{
    const char* Name;
    sbr_channel_type Type;
    uint32_t Components;
    sbr_reduction Reduce;
};
const ChannelSpec kChannelSpecs[] = {
    {"id8", SBR_CHANNEL_U8, 1, SBR_REDUCE_MODE},     {"rgb8", SBR_CHANNEL_U8, 3, SBR_REDUCE_MEAN},
    {"pair8", SBR_CHANNEL_U8, 2, SBR_REDUCE_MIN},    {"quad8", SBR_CHANNEL_U8, 4, SBR_REDUCE_MAX},
    {"w16", SBR_CHANNEL_U16, 1, SBR_REDUCE_MEAN},    {"v16", SBR_CHANNEL_U16, 3, SBR_REDUCE_MAX},
    {"q16", SBR_CHANNEL_U16, 4, SBR_REDUCE_ANY},     {"w32", SBR_CHANNEL_U32, 1, SBR_REDUCE_MODE},
    {"v32", SBR_CHANNEL_U32, 3, SBR_REDUCE_MIN},     {"q32", SBR_CHANNEL_U32, 4, SBR_REDUCE_MEAN},
    {"h1", SBR_CHANNEL_F16, 1, SBR_REDUCE_MEAN},     {"h3", SBR_CHANNEL_F16, 3, SBR_REDUCE_MIN},
    {"f1", SBR_CHANNEL_F32, 1, SBR_REDUCE_MAX},      {"f2", SBR_CHANNEL_F32, 2, SBR_REDUCE_MEAN},
    {"f4", SBR_CHANNEL_F32, 4, SBR_REDUCE_MIN},      {"steady", SBR_CHANNEL_U16, 2, SBR_REDUCE_MEAN},
    {"unsampled", SBR_CHANNEL_U8, 3, SBR_REDUCE_MEAN},
};
constexpr uint32_t kChannelSpecCount = sizeof(kChannelSpecs) / sizeof(kChannelSpecs[0]);

struct ChannelSampling
{
    uint32_t K, Seed;
};
void SampleChannel(sbr_box B, const sbr_svo*, const void* U, sbr_value* Out)
{
    const ChannelSampling& P = *static_cast<const ChannelSampling*>(U);
    const ChannelSpec& S = kChannelSpecs[P.K];
    for (uint32_t C = 0; C < S.Components; ++C)
    {
        uint32_t H = sbr_test::Hash(B.Min.X, B.Min.Y, B.Min.Z, int(B.Size * 977 + P.K * 31 + C * 7 + P.Seed));
        if (std::strcmp(S.Name, "steady") == 0) H = 1000 + C + P.Seed; // one value in the whole scene
        switch (S.Type)
        {
        case SBR_CHANNEL_U8: Out->U8[C] = uint8_t(S.Reduce == SBR_REDUCE_MODE ? H % 5 : H); break;
        case SBR_CHANNEL_U16: Out->U16[C] = uint16_t(S.Reduce == SBR_REDUCE_ANY ? 1u << (H % 16) : H); break;
        case SBR_CHANNEL_U32: Out->U32[C] = S.Reduce == SBR_REDUCE_MODE ? H % 7 : H; break;
        case SBR_CHANNEL_F16: Out->U16[C] = sbr::FloatToHalf(float(int32_t(H % 4001) - 2000) / 64.0f); break;
        case SBR_CHANNEL_F32: Out->F32[C] = float(int32_t(H % 200001) - 100000) / 7.0f; break;
        }
    }
}

// A shell of depth Depth with the channel set sampled with Seed, with or without colour and normal.
struct ChannelScene
{
    Scene Base;
    ChannelSampling Tags[kChannelSpecCount];
    sbr_channel_desc Descs[kChannelSpecCount];
    sbr_value_sampler Samplers[kChannelSpecCount];
};
void BuildChannels(ChannelScene& Out, uint32_t Depth, bool Builtins, uint32_t Seed)
{
    const double N = std::ldexp(1.0, int(Depth));
    Out.Base.Sphere.Centre = {N / 2 + 0.3, N / 2 - 0.2, N / 2 + 0.1};
    Out.Base.Sphere.Radius = 0.42 * N;
    sbr_scene_desc D{};
    D.MaxDepth = Depth;
    D.Shape = SBR_SphereShellSampler(&Out.Base.Sphere);
    if (Builtins)
    {
        D.Colour = SBR_SphereColourSampler(&Out.Base.Sphere);
        D.Normal = SBR_SphereNormalSampler(&Out.Base.Sphere);
    }
    for (uint32_t K = 0; K < kChannelSpecCount; ++K)
    {
        const ChannelSpec& S = kChannelSpecs[K];
        Out.Tags[K] = {K, Seed};
        Out.Descs[K] = sbr_channel_desc{};
        Out.Descs[K].Name = S.Name;
        Out.Descs[K].Type = S.Type;
        Out.Descs[K].Components = S.Components;
        Out.Descs[K].Reduction = S.Reduce;
        Out.Descs[K].Default.U8[0] = 9;
        const bool Sampled = std::strcmp(S.Name, "unsampled") != 0;
        Out.Samplers[K] = sbr_value_sampler{Sampled ? SampleChannel : nullptr, &Out.Tags[K]};
    }
    D.Channels = Out.Descs;
    D.ChannelCount = kChannelSpecCount;
    D.ChannelSamplers = Out.Samplers;
    ASSERT_EQ(SBR_CreateScene(&D, &Out.Base.S), SBR_OK) << SBR_GetLastError();
}

// Every record of every channel read on the GPU through sbr_channel_value (sbr_heap_read over the
// channel heap), one invocation per used slot of every block plus one for the root cell, against
// SBR_ReadRecord. Returns the records compared.
uint64_t ExpectGpuChannelsEqualReadRecord(const sbr_svo* S, sbr_render_data* Rd, const std::string& What)
{
    sbr_scene_info Info{};
    EXPECT_EQ(SBR_GetSceneInfo(S, &Info), SBR_OK);
    const uint32_t NC = Info.ChannelCount, NB = uint32_t(S->Blocks.size());
    // The invocations: the used slots of block B are [First[B], First[B + 1]); the last is the root.
    std::string Starts = "const uint SbrTestFirst[" + std::to_string(NB + 1) + "] = uint[](";
    std::vector<uint32_t> First(NB + 1, 0);
    for (uint32_t B = 0; B < NB; ++B) First[B + 1] = First[B] + S->Blocks[B]->NextFreeSlot;
    for (uint32_t B = 0; B <= NB; ++B) Starts += (B ? ", " : "") + std::to_string(First[B]) + "u";
    Starts += ");\n";
    const uint32_t Slots = First[NB], Invocations = Slots + 1;
    const std::string Body = "#define SBR_TEST_BLOCKS " + std::to_string(NB) + "u\n#define SBR_TEST_SLOTS " +
                             std::to_string(Slots) + "u\n" + Starts + R"(
layout(local_size_x = 64) in;
layout(std430, binding = SBR_BIND_TEST) restrict buffer SbrTestOut { uint Out[]; };
void main()
{
    uint I = gl_GlobalInvocationID.x;
    if (I > SBR_TEST_SLOTS) return;
    if (I == SBR_TEST_SLOTS)
    {
        for (uint C = 0u; C < uint(SBR_CHANNEL_COUNT); ++C)
        {
            uvec4 V = sbr_channel_value(0xFFFFFFFFu, 0u, C);
            for (uint W = 0u; W < 4u; ++W) Out[((I * 8u) * uint(SBR_CHANNEL_COUNT) + C) * 4u + W] = V[W];
        }
        return;
    }
    uint Blk = 0u;
    while (Blk + 1u < SBR_TEST_BLOCKS && SbrTestFirst[Blk + 1u] <= I) ++Blk;
    uint Slot = I - SbrTestFirst[Blk];
    uint Occ = (sbr_block_word(Blk, Slot) & SBR_NODE_OCCUPIED_MASK) >> SBR_NODE_OCCUPIED_SHIFT;
    for (uint Oct = 0u; Oct < 8u; ++Oct)
    {
        if ((Occ & (1u << Oct)) == 0u) continue;
        uint Rec = sbr_record_index(Blk, Slot, Oct);
        for (uint C = 0u; C < uint(SBR_CHANNEL_COUNT); ++C)
        {
            uvec4 V = sbr_channel_value(Blk, Rec, C);
            for (uint W = 0u; W < 4u; ++W) Out[((I * 8u + Oct) * uint(SBR_CHANNEL_COUNT) + C) * 4u + W] = V[W];
        }
    }
}
)";
    std::vector<uint32_t> Out(size_t(Invocations) * 8 * NC * 4);
    EXPECT_EQ(sbr::gl::RunKernelForTest(Rd, Body.c_str(), Invocations, uint32_t(Out.size()), Out.data()), SBR_OK)
        << SBR_GetLastError();
    uint64_t Records = 0, Bad = 0;
    auto Check = [&](uint64_t Record, const uint32_t* G, uint32_t C, const char* Where) {
        sbr_value Want{};
        EXPECT_EQ(SBR_ReadRecord(S, Record, C, &Want), SBR_OK) << SBR_GetLastError();
        if (std::memcmp(&Want, G, 16) != 0 && Bad++ < 5)
        {
            sbr_channel_info CI{};
            SBR_GetChannelInfo(S, C, &CI);
            ADD_FAILURE() << What << ": channel " << CI.Name << " at " << Where << " record " << Record << ": GPU " << std::hex
                          << G[0] << " " << G[1] << " " << G[2] << " " << G[3] << ", CPU " << Want.U32[0] << " "
                          << Want.U32[1] << " " << Want.U32[2] << " " << Want.U32[3];
        }
    };
    for (uint32_t B = 0; B < NB; ++B)
    {
        const sbr::Block& Blk = *S->Blocks[B];
        for (uint32_t K = 0; K < Blk.NextFreeSlot; ++K)
            for (uint32_t Oct = 0; Oct < 8; ++Oct)
            {
                if (!(sbr::OccupiedMask(Blk.Entries[K]) >> Oct & 1u)) continue;
                ++Records;
                const uint64_t Record = sbr::PackRecord(B, S->RecordIndex(sbr::NodeRef{B, K}, Oct));
                for (uint32_t C = 0; C < NC; ++C)
                    Check(Record, &Out[((size_t(First[B] + K) * 8 + Oct) * NC + C) * 4], C, "a node");
            }
    }
    for (uint32_t C = 0; C < NC; ++C) Check(sbr::PackRecord(sbr::kNoRecordBlock, 0), &Out[(size_t(Slots) * 8 * NC + C) * 4], C, "the root");
    EXPECT_EQ(Bad, 0u) << What << ": " << Records << " records of " << NC << " channels";
    EXPECT_GT(Records, 0u) << What;
    return Records;
}

TEST(RenderGL, EveryChannelOfEveryRecordReadsBackAsTheCpu)
{
    // Scenes with a channel of every type and component count (with and without colour and
    // normal): every record of every channel read on the GPU equals SBR_ReadRecord, uniform
    // streams (stride 0) included; then another sampling of the same shape is uploaded over it,
    // block by block (in place where a stream fits, moved where it outgrew its place, the
    // uniform streams' places among them) and through range entries, and the read-back follows.
    for (bool Builtins : {true, false})
    {
        ChannelScene A, B;
        BuildChannels(A, 6, Builtins, 0);
        BuildChannels(B, 6, Builtins, 5);
        uint32_t Steady = 0;
        ASSERT_EQ(SBR_FindChannel(A.Base.S, "steady", &Steady), SBR_OK);
        sbr_channel_info CI{};
        ASSERT_EQ(SBR_GetChannelInfo(A.Base.S, Steady, &CI), SBR_OK);
        EXPECT_EQ(CI.UniformBlocks, A.Base.S->Blocks.size()); // stride 0 in every block
        RenderData R;
        Create(R, A.Base.S);
        const std::string Name = Builtins ? "with colour and normal" : "user channels only";
        ExpectGpuChannelsEqualReadRecord(A.Base.S, R.Rd, Name + ", built");
        std::vector<uint32_t> All(A.Base.S->Blocks.size());
        for (uint32_t K = 0; K < All.size(); ++K) All[K] = K;
        ASSERT_EQ(B.Base.S->Blocks.size(), All.size());
        sbr_gpu_update_stats U{};
        ASSERT_EQ(SBR_UpdateRenderData(R.Rd, B.Base.S, All.data(), All.size(), &U), SBR_OK) << SBR_GetLastError();
        EXPECT_EQ(U.BlocksUploaded, All.size());
        ExpectGpuChannelsEqualReadRecord(B.Base.S, R.Rd, Name + ", blocks re-uploaded");
        std::vector<sbr_block_change> Ch;
        for (uint32_t K = 0; K < All.size(); ++K)
        {
            const sbr::Block& Blk = *A.Base.S->Blocks[K];
            sbr_block_change C{};
            C.Block = K;
            C.NodeEnd = Blk.NextFreeSlot;
            C.AttrEnd = uint32_t(Blk.Records().size());
            C.FarPtrEnd = uint32_t(Blk.FarPtrs.size());
            Ch.push_back(C);
        }
        ASSERT_EQ(SBR_UpdateRenderDataRanges(R.Rd, A.Base.S, Ch.data(), Ch.size(), SBR_GPU_UPDATE_WAIT, &U), SBR_OK)
            << SBR_GetLastError();
        ExpectGpuChannelsEqualReadRecord(A.Base.S, R.Rd, Name + ", ranges");
        // The kernel shades these scenes by the built-ins as the CPU does.
        const sbr_view_data V = Camera(64, 48, {1.25, 0.95, -0.45}, {0.5, 0.5, 0.5});
        Compare(A.Base.S, R.Rd, V, Shading(SBR_SHADING_FULL, 0, 1.0), Builtins ? "channels_builtins" : "channels_only");
        sbr_render_data_info I{};
        ASSERT_EQ(SBR_GetRenderDataInfo(R.Rd, &I), SBR_OK);
        sbr_scene_stats St{};
        ASSERT_EQ(SBR_GetSceneStats(A.Base.S, &St), SBR_OK);
        EXPECT_GT(I.RawAttributeBytes, 0u);
        EXPECT_LE(I.RawAttributeBytes, St.AttributeBytes);
        EXPECT_EQ(R.GLErrors(), 0u);
    }
}

TEST(RenderGL, ADifferentChannelSetIsRefused)
{
    ChannelScene A;
    BuildChannels(A, 5, true, 0);
    Scene Plain;
    Build(Plain, Kind::Shell, 5);
    RenderData R;
    Create(R, A.Base.S);
    EXPECT_EQ(SBR_UpdateRenderData(R.Rd, Plain.S, nullptr, 0, nullptr), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_NE(std::string(SBR_GetLastError()).find("channels"), std::string::npos) << SBR_GetLastError();
}

// ---- block ranges (SBR_TakeBlockRanges / SBR_UpdateRenderDataBlockRanges) ---------------------

// A random value of channel spec K: any bytes for the integer types, finite numbers for floats.
sbr_value RandomValue(uint32_t K, uint64_t R)
{
    const ChannelSpec& S = kChannelSpecs[K];
    sbr_value V{};
    for (uint32_t C = 0; C < S.Components; ++C)
    {
        const uint32_t H = uint32_t(R >> (C * 13)) ^ uint32_t(R >> 40);
        switch (S.Type)
        {
        case SBR_CHANNEL_U8: V.U8[C] = uint8_t(H); break;
        case SBR_CHANNEL_U16: V.U16[C] = uint16_t(H); break;
        case SBR_CHANNEL_U32: V.U32[C] = H * 2654435761u; break;
        case SBR_CHANNEL_F16: V.U16[C] = sbr::FloatToHalf(float(int32_t(H % 4001) - 2000) / 32.0f); break;
        case SBR_CHANNEL_F32: V.F32[C] = float(int32_t(H % 200001) - 100000) / 3.0f; break;
        }
    }
    return V;
}

TEST(RenderGL, BlockRangesAfterRandomChannelEditsKeepTheGpuCopyEqualToAFreshUpload)
{
    // Random edits of random channel sets (brushes that add, remove and paint a random subset of
    // the channels, single-voxel inserts and paints), each followed by SBR_TakeBlockRanges and
    // SBR_UpdateRenderDataBlockRanges: every record of every channel read back on the GPU equals
    // SBR_ReadRecord and the node and directory words equal the scene's; at the end the GPU copy
    // draws what a fresh upload of the scene draws, byte for byte. A single-voxel paint sends
    // fewer bytes than the whole blocks it changed (SBR_UpdateRenderData of the same blocks on a
    // twin; both sizes of blocks), and painting a uniform stream with a new value flags the block.
    for (bool Builtins : {true, false})
    {
        const std::string Name = Builtins ? "with colour and normal" : "user channels only";
        ChannelScene A;
        BuildChannels(A, 6, Builtins, 0);
        sbr_svo* S = A.Base.S;
        uint32_t Index[kChannelSpecCount];
        for (uint32_t K = 0; K < kChannelSpecCount; ++K) ASSERT_EQ(SBR_FindChannel(S, kChannelSpecs[K].Name, &Index[K]), SBR_OK);
        RenderData R;
        Create(R, S);
        sbr_change_info CI{};
        TakeAllRanges(S, CI); // the build's: already uploaded
        uint64_t Seed = 0xD1B54A32D192ED03ull + (Builtins ? 1 : 0);
        auto Next = [&] {
            Seed ^= Seed << 13;
            Seed ^= Seed >> 7;
            Seed ^= Seed << 17;
            return Seed;
        };
        auto Unit = [&] { return double(Next() >> 11) / double(1ull << 53); };
        // A random subset of the channels (at least one), colour among them where the scene has it.
        auto Values = [&](std::vector<sbr_channel_value>& V) {
            V.clear();
            for (uint32_t K = 0; K < kChannelSpecCount; ++K)
                if (Next() % 3 == 0) V.push_back(sbr_channel_value{Index[K], RandomValue(K, Next())});
            if (Builtins && Next() % 2)
            {
                sbr_channel_value C{};
                C.Channel = 0;
                C.Value.U32[0] = 0xFF000000u | uint32_t(Next() & 0xFFFFFF);
                V.push_back(C);
            }
            if (V.empty()) V.push_back(sbr_channel_value{Index[0], RandomValue(0, Next())});
        };
        const double N = 64;
        auto OnShell = [&] {
            const double Th = 2 * kPi * Unit(), Z = 2 * Unit() - 1, Rr = std::sqrt(1 - Z * Z);
            return sbr_dvec3{N / 2 + 0.42 * N * Rr * std::cos(Th), N / 2 + 0.42 * N * Rr * std::sin(Th), N / 2 + 0.42 * N * Z};
        };
        auto Upload = [&](const std::string& What) {
            const std::vector<sbr_block_range> Ranges = TakeAllRanges(S, CI);
            for (const sbr_block_range& Rg : Ranges)
            {
                EXPECT_LE(Rg.RecordBegin, Rg.RecordEnd) << What;
                EXPECT_EQ(Rg.ChannelMask == 0, Rg.RecordBegin == Rg.RecordEnd) << What;
            }
            sbr_gpu_update_stats U{};
            if (CI.Relaid)
            {
                EXPECT_EQ(SBR_UpdateRenderData(R.Rd, S, nullptr, 0, &U), SBR_OK) << SBR_GetLastError();
            }
            else
            {
                EXPECT_EQ(SBR_UpdateRenderDataBlockRanges(R.Rd, S, Ranges.data(), Ranges.size(), SBR_GPU_UPDATE_WAIT, &U), SBR_OK)
                    << SBR_GetLastError();
            }
            ExpectGpuChannelsEqualReadRecord(S, R.Rd, Name + ", " + What);
            ExpectGpuCopyEqualsScene(S, R.Rd, Name + ", " + What);
            return Ranges;
        };

        // A paint of the uniform "steady" channel with a new value: the stream becomes a value per
        // record, the block is flagged, and the GPU copy follows.
        {
            uint32_t Steady = 0;
            ASSERT_EQ(SBR_FindChannel(S, "steady", &Steady), SBR_OK);
            sbr_channel_value V{};
            V.Channel = Steady;
            V.Value.U16[0] = 4321;
            V.Value.U16[1] = 1234;
            sbr_brush B{};
            B.Op = SBR_BRUSH_PAINT;
            B.Centre = OnShell();
            B.Radius = 3;
            B.Values = &V;
            B.ValueCount = 1;
            ASSERT_EQ(SBR_ApplyBrush(S, &B, nullptr), SBR_OK) << SBR_GetLastError();
            const std::vector<sbr_block_range> Ranges = Upload("steady painted");
            bool Flagged = false;
            for (const sbr_block_range& Rg : Ranges)
            {
                Flagged |= (Rg.Flags & SBR_RANGE_STREAMS_CHANGED) != 0;
                if (Rg.RecordEnd > Rg.RecordBegin)
                {
                    EXPECT_TRUE(Rg.ChannelMask >> Steady & 1u);
                }
            }
            EXPECT_TRUE(Flagged) << Name;
        }
        std::vector<sbr_channel_value> V;
        const sbr_brush_op Ops[] = {SBR_BRUSH_ADD, SBR_BRUSH_REMOVE, SBR_BRUSH_PAINT};
        for (int Step = 0; Step < 10; ++Step)
        {
            const std::string What = "step " + std::to_string(Step);
            Values(V);
            if (Step % 4 == 3)
            {
                // A single voxel: an insert at the shell's surface (or a paint where it is occupied).
                const sbr_dvec3 P = OnShell();
                const sbr_ivec3 Vx{int32_t(P.X), int32_t(P.Y), int32_t(P.Z)};
                sbr_voxel_info I{};
                ASSERT_EQ(SBR_QueryVoxel(S, Vx, &I), SBR_OK);
                ASSERT_EQ(I.Occupied ? SBR_PaintVoxelValues(S, Vx, V.data(), uint32_t(V.size()))
                                     : SBR_InsertVoxelValues(S, Vx, V.data(), uint32_t(V.size())),
                          SBR_OK)
                    << SBR_GetLastError();
            }
            else
            {
                sbr_brush B{};
                B.Shape = Step % 5 == 4 ? SBR_BRUSH_BOX : SBR_BRUSH_SPHERE;
                B.Op = Ops[Step % 3];
                B.Centre = OnShell();
                B.Radius = 1 + 5 * Unit();
                B.HalfExtent = {B.Radius, B.Radius * 0.5, B.Radius};
                B.Colour = 0xFF000000u | uint32_t(Next() & 0xFFFFFF);
                B.Values = V.data();
                B.ValueCount = uint32_t(V.size());
                ASSERT_EQ(SBR_ApplyBrush(S, &B, nullptr), SBR_OK) << SBR_GetLastError();
            }
            Upload(What);
        }
        ASSERT_EQ(SBR_ValidateScene(S), SBR_OK) << SBR_GetLastError();

        // A single-voxel paint: its ranges against the whole blocks, on a twin uploaded just before.
        {
            RenderData Twin;
            Create(Twin, S);
            sbr_ivec3 Vx{};
            uint32_t Found = 0;
            ASSERT_EQ(SBR_GetNearestLeafSlot(S, {0.5, 0.5, -1}, {0, 0, 1}, &Found, &Vx), SBR_OK);
            ASSERT_EQ(Found, 1u);
            Values(V);
            ASSERT_EQ(SBR_PaintVoxelValues(S, Vx, V.data(), uint32_t(V.size())), SBR_OK) << SBR_GetLastError();
            const std::vector<sbr_block_range> Ranges = TakeAllRanges(S, CI);
            ASSERT_FALSE(Ranges.empty());
            ASSERT_EQ(CI.Relaid, 0u);
            std::vector<uint32_t> Blocks;
            for (const sbr_block_range& Rg : Ranges)
                if (Blocks.empty() || Blocks.back() != Rg.Block) Blocks.push_back(Rg.Block);
            sbr_gpu_update_stats Part{}, Whole{};
            ASSERT_EQ(SBR_UpdateRenderDataBlockRanges(R.Rd, S, Ranges.data(), Ranges.size(), SBR_GPU_UPDATE_WAIT, &Part), SBR_OK)
                << SBR_GetLastError();
            ASSERT_EQ(SBR_UpdateRenderData(Twin.Rd, S, Blocks.data(), Blocks.size(), &Whole), SBR_OK) << SBR_GetLastError();
            std::printf("%s: a single-voxel paint of %zu channels sends %llu bytes by range, %llu by whole blocks (%zu)\n",
                        Name.c_str(), V.size(), (unsigned long long)Part.BytesUploaded, (unsigned long long)Whole.BytesUploaded,
                        Blocks.size());
            EXPECT_GT(Part.BytesUploaded, 0u);
            EXPECT_LT(Part.BytesUploaded, Whole.BytesUploaded) << Name;
            ExpectGpuChannelsEqualReadRecord(S, R.Rd, Name + ", single paint");
            ExpectGpuChannelsEqualReadRecord(S, Twin.Rd, Name + ", single paint, whole blocks");
        }

        // The incremental copy draws what a fresh upload draws.
        RenderData Fresh;
        Create(Fresh, S);
        const sbr_view_data View = Camera(96, 72, {1.25, 0.95, -0.45}, {0.5, 0.5, 0.5});
        const sbr_render_options O = Shading(SBR_SHADING_FULL);
        const size_t Px = size_t(View.Width) * View.Height * 4;
        std::vector<uint8_t> Inc(Px), New(Px);
        sbr_gpu_target T{};
        T.RGBA = Inc.data();
        ASSERT_EQ(SBR_DrawRenderData(R.Rd, &View, &O, &T, nullptr), SBR_OK) << SBR_GetLastError();
        T.RGBA = New.data();
        ASSERT_EQ(SBR_DrawRenderData(Fresh.Rd, &View, &O, &T, nullptr), SBR_OK) << SBR_GetLastError();
        EXPECT_EQ(std::memcmp(Inc.data(), New.data(), Px), 0) << Name;
        EXPECT_EQ(R.GLErrors(), 0u);
    }
}

TEST(RenderGL, TakeBlockRangesRefusesASmallListAndTakesNothing)
{
    ChannelScene A;
    BuildChannels(A, 5, true, 0);
    sbr_change_info CI{};
    TakeAllRanges(A.Base.S, CI);
    sbr_brush B{};
    B.Op = SBR_BRUSH_ADD;
    B.Centre = {16, 16, 3};
    B.Radius = 6;
    ASSERT_EQ(SBR_ApplyBrush(A.Base.S, &B, nullptr), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_TakeBlockRanges(A.Base.S, nullptr, 0, &CI), SBR_OK);
    ASSERT_GT(CI.ChangedBlocks, 0u);
    EXPECT_EQ(CI.UserRanges, 1u);
    const uint64_t Count = CI.ChangedBlocks;
    std::vector<sbr_block_range> Few(size_t(Count - 1) + 1);
    EXPECT_EQ(SBR_TakeBlockRanges(A.Base.S, Few.data(), size_t(Count - 1), &CI), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_NE(std::string(SBR_GetLastError()).find("SBR_TakeBlockRanges"), std::string::npos) << SBR_GetLastError();
    ASSERT_EQ(SBR_TakeBlockRanges(A.Base.S, nullptr, 0, &CI), SBR_OK);
    EXPECT_EQ(CI.ChangedBlocks, Count); // nothing taken
    EXPECT_EQ(SBR_TakeBlockRanges(nullptr, nullptr, 0, &CI), SBR_ERROR_NULL_POINTER);
    EXPECT_EQ(SBR_TakeBlockRanges(A.Base.S, nullptr, 0, nullptr), SBR_ERROR_NULL_POINTER);
}

// ---- palette shading ---------------------------------------------------------------------------

void SampleMaterial(sbr_box B, const sbr_svo*, const void*, sbr_value* Out)
{
    Out->U8[0] = uint8_t(sbr_test::Hash(B.Min.X / 4, B.Min.Y / 4, B.Min.Z / 4, 17));
}

// A shell of depth Depth (radius 0.45 of the cube) with normals, colours where Colour, and one
// user channel Channel sampled by Sampler.
void BuildShellWithChannel(Scene& Out, uint32_t Depth, bool Colour, const sbr_channel_desc& Channel,
                           const sbr_value_sampler& Sampler)
{
    const double N = std::ldexp(1.0, int(Depth));
    Out.Sphere.Centre = {N / 2, N / 2, N / 2};
    Out.Sphere.Radius = 0.45 * N;
    sbr_scene_desc D{};
    D.MaxDepth = Depth;
    D.Shape = SBR_SphereShellSampler(&Out.Sphere);
    if (Colour) D.Colour = SBR_SphereColourSampler(&Out.Sphere);
    D.Normal = SBR_SphereNormalSampler(&Out.Sphere);
    D.Channels = &Channel;
    D.ChannelCount = 1;
    D.ChannelSamplers = &Sampler;
    ASSERT_EQ(SBR_CreateScene(&D, &Out.S), SBR_OK) << SBR_GetLastError();
}

// A shell of depth Depth with colour, normal and a "material" channel (u8, mode) that changes
// every 4 voxels.
void BuildMaterialScene(Scene& Out, uint32_t Depth)
{
    static const sbr_channel_desc Material{"material", SBR_CHANNEL_U8, 1, SBR_REDUCE_MODE, {}};
    static const sbr_value_sampler Sampler{SampleMaterial, nullptr};
    BuildShellWithChannel(Out, Depth, true, Material, Sampler);
}

// The share of pixels whose RGBA bytes are equal in the GPU frame and the CPU frame of View.
double PixelsEqualCpu(const sbr_svo* S, sbr_render_data* Rd, const sbr_view_data& V, const sbr_render_options& O)
{
    const size_t Px = size_t(V.Width) * V.Height;
    std::vector<uint8_t> Gpu(Px * 4), Cpu(Px * 4);
    sbr_gpu_target T{};
    T.RGBA = Gpu.data();
    EXPECT_EQ(SBR_DrawRenderData(Rd, &V, &O, &T, nullptr), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(SBR_RenderImageCPU(S, &V, &O, Cpu.data(), nullptr, nullptr), SBR_OK) << SBR_GetLastError();
    size_t Equal = 0;
    for (size_t I = 0; I < Px; ++I) Equal += std::memcmp(&Gpu[4 * I], &Cpu[4 * I], 4) == 0;
    return double(Equal) / double(Px);
}

TEST(RenderGL, PaletteShadingOfTheW4CloseCameraEqualsTheCpu)
{
    // W2 d = 10 with a material channel and a 256-entry palette, the W4 close camera: the GPU frame
    // (full shading with shadows, and albedo) equals the CPU frame on >= 99.9% of pixels. Then a
    // palette change uploads only the palette (no block) and the frames follow it.
    Scene S;
    BuildMaterialScene(S, 10);
    const std::vector<sbr_palette_entry> P1 = fixture::SpreadPalette(1, true), P2 = fixture::SpreadPalette(2, true);
    ASSERT_EQ(SBR_SetPalette(S.S, 0, SBR_PALETTE_SIZE, P1.data()), SBR_OK) << SBR_GetLastError();
    RenderData R;
    Create(R, S.S);
    const sbr_view_data V = Camera(1280, 720, {0.5, 0.62, -0.25}, {0.5, 0.5, 0.5});
    const double Full = PixelsEqualCpu(S.S, R.Rd, V, Shading(SBR_SHADING_FULL, 1));
    const double Albedo = PixelsEqualCpu(S.S, R.Rd, V, Shading(SBR_SHADING_ALBEDO));
    std::printf("W4 close, material scene: pixels_equal_cpu full %.6f, albedo %.6f\n", Full, Albedo);
    std::vector<uint8_t> First(size_t(V.Width) * V.Height * 4);
    {
        sbr_gpu_target T{};
        T.RGBA = First.data();
        const sbr_render_options O = Shading(SBR_SHADING_ALBEDO);
        ASSERT_EQ(SBR_DrawRenderData(R.Rd, &V, &O, &T, nullptr), SBR_OK) << SBR_GetLastError();
    }
    EXPECT_GE(Full, 0.999);
    EXPECT_GE(Albedo, 0.999);
    sbr_change_info CI{};
    ASSERT_EQ(SBR_TakeChanges(S.S, nullptr, 0, &CI), SBR_OK);
    std::vector<sbr_block_change> Ch(size_t(CI.ChangedBlocks));
    ASSERT_EQ(SBR_TakeChanges(S.S, Ch.data(), Ch.size(), &CI), SBR_OK); // the build's: uploaded
    ASSERT_EQ(SBR_SetPalette(S.S, 0, SBR_PALETTE_SIZE, P2.data()), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_TakeChanges(S.S, nullptr, 0, &CI), SBR_OK);
    EXPECT_EQ(CI.ChangedBlocks, 0u);
    EXPECT_EQ(CI.PaletteChanged, 1u);
    sbr_gpu_update_stats U{};
    ASSERT_EQ(SBR_UpdateRenderDataRanges(R.Rd, S.S, nullptr, 0, 0, &U), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(U.BlocksUploaded, 0u);
    EXPECT_EQ(U.BytesUploaded, uint64_t(SBR_PALETTE_SIZE) * 48); // the palette buffer alone
    const double After = PixelsEqualCpu(S.S, R.Rd, V, Shading(SBR_SHADING_FULL));
    EXPECT_GE(After, 0.999);
    // An update that changes nothing sends nothing.
    ASSERT_EQ(SBR_UpdateRenderDataRanges(R.Rd, S.S, nullptr, 0, 0, &U), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(U.BytesUploaded, 0u);
    // And the GPU frame is not the first palette's: most pixels changed.
    const size_t Px = size_t(V.Width) * V.Height;
    std::vector<uint8_t> Now(Px * 4);
    sbr_gpu_target T{};
    T.RGBA = Now.data();
    const sbr_render_options O = Shading(SBR_SHADING_ALBEDO);
    ASSERT_EQ(SBR_DrawRenderData(R.Rd, &V, &O, &T, nullptr), SBR_OK) << SBR_GetLastError();
    size_t Changed = 0;
    for (size_t I = 0; I < Px; ++I) Changed += std::memcmp(&Now[4 * I], &First[4 * I], 4) != 0;
    EXPECT_GT(Changed, Px / 4);
    EXPECT_EQ(R.GLErrors(), 0u);
}

// ---- user shading (SBR_SetRenderShader) ---------------------------------------------------------

void SampleHeat(sbr_box B, const sbr_svo*, const void*, sbr_value* Out)
{
    Out->U16[0] = uint16_t(sbr_test::Hash(B.Min.X / 2, B.Min.Y / 2, B.Min.Z / 2, 5));
}

// The CPU side of the user shader below: the same formula on the hit's "heat" value.
sbrv3 HeatShade(const sbr_shade_input* In, void* UserData)
{
    const uint32_t Heat = *static_cast<const uint32_t*>(UserData);
    sbr_value V{};
    if (SBR_ReadRecord(In->Scene, In->Record, Heat, &V) != SBR_OK) return sbrv3{1, 0, 1};
    const float H = float(V.U16[0]) / 65535.0f;
    return sbrv3{H, 0.25f + 0.5f * H, 1.0f - H};
}
const char* const kHeatShader = R"(vec3 sbr_user_shade(SbrHit H)
{
    float V = float(sbr_channel_uint(H, SBR_CHANNEL_heat, 0u)) / 65535.0;
    return vec3(V, 0.25 + 0.5 * V, 1.0 - V);
}
)";

TEST(RenderGL, UserShaderReadingAU16ChannelEqualsTheCpuCallback)
{
    // A user GLSL shader reading a u16 channel against a CPU ShadeFn with the same formula: >= 99.9%
    // of pixels equal, every channel byte within 1. A shader with a syntax error on line 3 is
    // refused naming line 3, and the previous shader still draws.
    Scene S;
    static const sbr_channel_desc Heat{"heat", SBR_CHANNEL_U16, 1, SBR_REDUCE_MEAN, {}};
    static const sbr_value_sampler Sampler{SampleHeat, nullptr};
    BuildShellWithChannel(S, 8, false, Heat, Sampler);
    uint32_t HeatIndex = 0;
    ASSERT_EQ(SBR_FindChannel(S.S, "heat", &HeatIndex), SBR_OK);
    RenderData R;
    Create(R, S.S);
    sbr_render_options O = Shading(SBR_SHADING_USER);
    O.ShadeFn = HeatShade;
    O.ShadeUserData = &HeatIndex;
    const sbr_view_data V = Camera(320, 240, {1.25, 0.95, -0.45}, {0.5, 0.5, 0.5});
    EXPECT_EQ(SBR_DrawRenderData(R.Rd, &V, &O, nullptr, nullptr), SBR_ERROR_INVALID_ARGUMENT); // no shader yet
    ASSERT_EQ(SBR_SetRenderShader(R.Rd, kHeatShader), SBR_OK) << SBR_GetLastError();
    auto Check = [&](const char* What) {
        const size_t Px = size_t(V.Width) * V.Height;
        std::vector<uint8_t> Gpu(Px * 4), Cpu(Px * 4);
        sbr_gpu_target T{};
        T.RGBA = Gpu.data();
        ASSERT_EQ(SBR_DrawRenderData(R.Rd, &V, &O, &T, nullptr), SBR_OK) << SBR_GetLastError();
        ASSERT_EQ(SBR_RenderImageCPU(S.S, &V, &O, Cpu.data(), nullptr, nullptr), SBR_OK) << SBR_GetLastError();
        size_t Equal = 0, Within1 = 0, Hits = 0;
        for (size_t I = 0; I < Px; ++I)
        {
            Equal += std::memcmp(&Gpu[4 * I], &Cpu[4 * I], 4) == 0;
            int Worst = 0;
            for (int K = 0; K < 4; ++K) Worst = std::max(Worst, std::abs(int(Gpu[4 * I + K]) - int(Cpu[4 * I + K])));
            Within1 += Worst <= 1;
            Hits += std::memcmp(&Cpu[4 * I], &Cpu[0], 4) != 0; // not the corner's miss colour
        }
        std::printf("%s: pixels equal %.6f, within 1 %.6f\n", What, double(Equal) / double(Px), double(Within1) / double(Px));
        EXPECT_GE(double(Equal), 0.999 * double(Px)) << What;
        EXPECT_GE(double(Within1), 0.999 * double(Px)) << What;
        EXPECT_GT(Hits, Px / 10) << What;
    };
    Check("user shader");
    // A syntax error on line 3: refused, naming line 3; the previous shader still draws.
    const char* Broken = "vec3 sbr_user_shade(SbrHit H)\n{\n    return vec3(1.0) +;\n}\n";
    EXPECT_EQ(SBR_SetRenderShader(R.Rd, Broken), SBR_ERROR_INVALID_ARGUMENT);
    const std::string Msg = SBR_GetLastError();
    EXPECT_NE(Msg.find("user shader line 3:"), std::string::npos) << Msg;
    EXPECT_NE(Msg.find("SBR_SetRenderShader"), std::string::npos) << Msg;
    std::printf("refused: %s\n", Msg.c_str());
    Check("after a refused shader");
    // NULL removes the shader.
    ASSERT_EQ(SBR_SetRenderShader(R.Rd, nullptr), SBR_OK);
    EXPECT_EQ(SBR_DrawRenderData(R.Rd, &V, &O, nullptr, nullptr), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(SBR_SetRenderShader(nullptr, kHeatShader), SBR_ERROR_NULL_POINTER);
    EXPECT_EQ(R.GLErrors(), 0u);
}

// ---- bad input -------------------------------------------------------------------------------

TEST(RenderGL, NoCurrentContextIsReported)
{
    Scene S;
    Build(S, Kind::Box, 4);
    // A fresh thread has no current context.
    std::thread([&] {
        sbr_render_data* Rd = nullptr;
        EXPECT_EQ(SBR_CreateRenderData(S.S, nullptr, &Rd), SBR_ERROR_UNSUPPORTED);
        EXPECT_NE(std::string(SBR_GetLastError()).find("no current OpenGL context"), std::string::npos) << SBR_GetLastError();
        EXPECT_EQ(Rd, nullptr);
    }).join();
}

TEST(RenderGL, BadArgumentsAndShaderErrors)
{
    Scene S;
    Build(S, Kind::Box, 5);
    sbr_render_data* Null = nullptr;
    EXPECT_EQ(SBR_CreateRenderData(nullptr, nullptr, &Null), SBR_ERROR_NULL_POINTER);
    sbr_render_data_options O{};
    O.Context = sbr_gl_context(7);
    EXPECT_EQ(SBR_CreateRenderData(S.S, &O, &Null), SBR_ERROR_INVALID_ARGUMENT);
    RenderData R;
    Create(R, S.S);
    sbr_view_data V = Camera(32, 32, {2, 2, 2}, {0.5, 0.5, 0.5});
    V.Width = 0;
    EXPECT_EQ(SBR_DrawRenderData(R.Rd, &V, nullptr, nullptr, nullptr), SBR_ERROR_INVALID_ARGUMENT);
    V = Camera(32, 32, {2, 2, 2}, {0.5, 0.5, 0.5});
    V.Forward = {0, 0, 0};
    EXPECT_EQ(SBR_DrawRenderData(R.Rd, &V, nullptr, nullptr, nullptr), SBR_ERROR_INVALID_ARGUMENT);
    const uint32_t Bad = 1000;
    EXPECT_EQ(SBR_UpdateRenderData(R.Rd, S.S, &Bad, 1, nullptr), SBR_ERROR_INVALID_ARGUMENT);
    // A shader that does not compile: the result names the cause and carries the driver's log.
    EXPECT_EQ(sbr::gl::CompileComputeForTest(R.Rd, "#version 450\nlayout(local_size_x = 1) in;\nvoid main() { undefined_name = 1; }\n"),
              SBR_ERROR_UNSUPPORTED);
    const std::string Msg = SBR_GetLastError();
    EXPECT_NE(Msg.find("does not compile"), std::string::npos) << Msg;
    EXPECT_NE(Msg.find("undefined_name"), std::string::npos) << Msg;
    // A different scene cannot update this render data.
    Scene Other;
    Build(Other, Kind::Box, 6);
    EXPECT_EQ(SBR_UpdateRenderData(R.Rd, Other.S, nullptr, 0, nullptr), SBR_ERROR_INVALID_ARGUMENT);
    // The failures above are argument checks and a test shader: no GL error was raised.
    V = Camera(32, 32, {2, 2, 2}, {0.5, 0.5, 0.5});
    EXPECT_EQ(SBR_DrawRenderData(R.Rd, &V, nullptr, nullptr, nullptr), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(R.GLErrors(), 0u);
}

TEST(RenderGL, SceneTooLargeForTheBuffersIsReported)
{
    // Buffers that hold one block each: a scene of more than 8 blocks cannot be split further.
    Scene S;
    Build(S, Kind::Terrain, 9);
    sbr_scene_stats St{};
    SBR_GetSceneStats(S.S, &St);
    sbr_scene_info Info{};
    SBR_GetSceneInfo(S.S, &Info);
    if (St.Blocks <= 8) GTEST_SKIP() << "only " << St.Blocks << " blocks";
    sbr_render_data_options O{};
    O.Context = SBR_GL_CONTEXT_HEADLESS;
    O.Debug = 1;
    O.MaxBufferBytes = uint64_t(Info.EntriesPerBlock) * 8;
    sbr_render_data* Rd = nullptr;
    EXPECT_EQ(SBR_CreateRenderData(S.S, &O, &Rd), SBR_ERROR_UNSUPPORTED);
    EXPECT_NE(std::string(SBR_GetLastError()).find("too large for the GPU"), std::string::npos) << SBR_GetLastError();
    EXPECT_EQ(Rd, nullptr);
}

TEST(RenderGL, OneShotRenderImageGPU)
{
    Scene S;
    Build(S, Kind::SolidSphere, 6);
    const sbr_view_data V = Camera(64, 48, {1.25, 0.95, -0.45}, {0.5, 0.5, 0.5});
    std::vector<uint8_t> Gpu(64 * 48 * 4), Cpu(64 * 48 * 4);
    sbr_gpu_frame_stats G{};
    // Run it on a fresh thread: no context is current there, so a headless one is made.
    sbr_result Res = SBR_ERROR_INTERNAL;
    std::thread([&] { Res = SBR_RenderImageGPU(S.S, &V, nullptr, Gpu.data(), nullptr, &G); }).join();
    ASSERT_EQ(Res, SBR_OK);
    ASSERT_EQ(SBR_RenderImageCPU(S.S, &V, nullptr, Cpu.data(), nullptr, nullptr), SBR_OK);
    size_t Off = 0;
    for (size_t I = 0; I < Gpu.size(); ++I) Off += std::abs(int(Gpu[I]) - int(Cpu[I])) > 3;
    EXPECT_LE(Off, Gpu.size() / 1000 + 4);
    EXPECT_EQ(G.ReadBack, 1u);
}

} // namespace
