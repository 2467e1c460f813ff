// A world with user channels on the GPU (src/world_gpu) against the CPU world renderer of the same
// resident set: the tiles' channel streams in the pool, a "material" channel shaded from the
// world's palette (full and albedo shading, emission included, tiles at several levels), a palette
// change re-shading the next frame, edits of the material reaching the GPU copy, and a user GLSL
// shader reading a u8 and an f16 channel and the palette against a CPU callback of the same formula,
// root cells included.
#include "world_channel_reference.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstring>
#include <string>
#include <vector>

using namespace world_channel_test;

namespace {

double EqualFraction(const std::vector<uint8_t>& A, const std::vector<uint8_t>& B)
{
    size_t Eq = 0, N = A.size() / 4;
    for (size_t I = 0; I < N; ++I) Eq += std::memcmp(&A[4 * I], &B[4 * I], 4) == 0 ? 1 : 0;
    return double(Eq) / double(N);
}

// UserShadeFn's formula (world_channel_reference.h) as GLSL (SBR_SetWorldRenderShader).
const char* const kUserGlsl = R"(
vec3 sbr_user_shade(SbrHit H)
{
    uint M = sbr_channel_uint(H, uint(SBR_CHANNEL_material), 0u);
    float F = clamp(sbr_channel_float(H, uint(SBR_CHANNEL_rough), 0u), 0.0, 1.0);
    vec3 A = sbr_palette(M % 5u).Albedo;
    return vec3(A.x * F, A.y, A.z * (1.0 - F));
}
)";

TEST(WorldGpuChannels, PaletteShadingEqualsTheCpuFrame)
{
    const sbr_world_camera C = Cam(20, 20, 96, 64);
    const sbr_world_desc D = Desc(C, 80);
    sbr_world* W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK) << SBR_GetLastError();
    UserShade U = TestPalette(1);
    sbr_palette_entry* P = U.Palette;
    P[3].Emission = sbrv3{0.25f, 0.1f, 0};
    ASSERT_EQ(SBR_SetWorldPalette(W, 0, 5, P), SBR_OK) << SBR_GetLastError();
    sbr_world_render_options RO{};
    RO.Render.Context = SBR_GL_CONTEXT_HEADLESS;
    sbr_world_render_data* G = nullptr;
    const sbr_result R = SBR_CreateWorldRenderData(W, &RO, &G);
    if (R == SBR_ERROR_UNSUPPORTED)
    {
        SBR_DestroyWorld(W);
        GTEST_SKIP() << "no OpenGL 4.5: " << SBR_GetLastError();
    }
    ASSERT_EQ(R, SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_UpdateWorldRenderData(G, W, SBR_WORLD_GPU_UPLOAD_ALL, nullptr), SBR_OK) << SBR_GetLastError();
    const size_t Np = size_t(C.View.Width) * C.View.Height;
    auto Both = [&](sbr_shading S, double Lod, std::vector<uint8_t>& Cpu, std::vector<uint8_t>& Gpu) {
        sbr_render_options O{};
        O.Shading = S;
        O.LodPixels = Lod;
        Cpu.assign(4 * Np, 0);
        Gpu.assign(4 * Np, 0);
        ASSERT_EQ(SBR_RenderWorldCPU(W, &C, &O, Cpu.data(), nullptr, nullptr), SBR_OK) << SBR_GetLastError();
        sbr_gpu_target T{};
        T.RGBA = Gpu.data();
        ASSERT_EQ(SBR_DrawWorld(G, W, &C, &O, &T, nullptr), SBR_OK) << SBR_GetLastError();
    };
    std::vector<uint8_t> Cpu, Gpu;
    for (sbr_shading S : {SBR_SHADING_FULL, SBR_SHADING_ALBEDO})
        for (double Lod : {0.0, 1.0})
        {
            Both(S, Lod, Cpu, Gpu);
            EXPECT_GE(EqualFraction(Cpu, Gpu), 0.999) << "shading " << int(S) << " lod " << Lod;
        }
    // User shading: the GLSL function against the CPU callback of the same formula.
    {
        sbr_render_options O{};
        O.Shading = SBR_SHADING_USER;
        sbr_gpu_target T{};
        Gpu.assign(4 * Np, 0);
        T.RGBA = Gpu.data();
        EXPECT_EQ(SBR_DrawWorld(G, W, &C, &O, &T, nullptr), SBR_ERROR_INVALID_ARGUMENT); // no shader yet
        EXPECT_EQ(SBR_SetWorldRenderShader(G, "vec3 sbr_user_shade(SbrHit H) { return undefined_thing; }"),
                  SBR_ERROR_INVALID_ARGUMENT);
        EXPECT_NE(std::string(SBR_GetLastError()).find("user shader line"), std::string::npos) << SBR_GetLastError();
        ASSERT_EQ(SBR_SetWorldRenderShader(G, kUserGlsl), SBR_OK) << SBR_GetLastError();
        ASSERT_EQ(SBR_DrawWorld(G, W, &C, &O, &T, nullptr), SBR_OK) << SBR_GetLastError();
        O.ShadeFn = UserShadeFn;
        O.ShadeUserData = &U;
        Cpu.assign(4 * Np, 0);
        ASSERT_EQ(SBR_RenderWorldCPU(W, &C, &O, Cpu.data(), nullptr, nullptr), SBR_OK) << SBR_GetLastError();
        EXPECT_GE(EqualFraction(Cpu, Gpu), 0.999);
        std::vector<uint8_t> Albedo, AlbedoGpu;
        Both(SBR_SHADING_ALBEDO, 0.0, Albedo, AlbedoGpu);
        EXPECT_LT(EqualFraction(Albedo, Gpu), 0.9) << "the user shading differs from the built-in";
    }
    // The frame shows the palette: most hit pixels are one of its albedos (albedo shading).
    Both(SBR_SHADING_ALBEDO, 0.0, Cpu, Gpu);
    size_t Palette = 0;
    for (size_t I = 0; I < Np; ++I)
        for (const sbrv3& A : kAlbedos)
        {
            const sbrv3 E = SBR_ColourToSRGB(A);
            if (std::abs(int(Gpu[4 * I]) - int(E.X * 255 + 0.5f)) <= 1 && std::abs(int(Gpu[4 * I + 1]) - int(E.Y * 255 + 0.5f)) <= 1 &&
                std::abs(int(Gpu[4 * I + 2]) - int(E.Z * 255 + 0.5f)) <= 1)
            {
                ++Palette;
                break;
            }
        }
    EXPECT_GE(Palette, Np / 3);
    // A palette change re-shades the next frame on both.
    const std::vector<uint8_t> Before = Gpu;
    P[0].Albedo = sbrv3{0.1f, 0.2f, 0.3f};
    ASSERT_EQ(SBR_SetWorldPalette(W, 0, 1, P), SBR_OK);
    Both(SBR_SHADING_ALBEDO, 0.0, Cpu, Gpu);
    EXPECT_GE(EqualFraction(Cpu, Gpu), 0.999);
    EXPECT_LT(EqualFraction(Before, Gpu), 0.99);
    // An edit of the material (a brush painting material 4 near the eye) reaches the GPU copy.
    Both(SBR_SHADING_FULL, 0.0, Cpu, Gpu);
    const std::vector<uint8_t> Unedited = Gpu;
    sbr_world_brush B{};
    B.Anchor = sbr_lvec3{40, 10, 30};
    B.Brush.Shape = SBR_BRUSH_SPHERE;
    B.Brush.Op = SBR_BRUSH_PAINT;
    B.Brush.Radius = 10;
    sbr_channel_value V{};
    V.Channel = 1;
    V.Value.U8[0] = 4;
    B.Brush.Values = &V;
    B.Brush.ValueCount = 1;
    uint64_t Changed = 0;
    ASSERT_EQ(SBR_WorldApplyBrush(W, &B, &Changed), SBR_OK) << SBR_GetLastError();
    EXPECT_GT(Changed, 0u);
    ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_UpdateWorldRenderData(G, W, SBR_WORLD_GPU_UPLOAD_ALL, nullptr), SBR_OK) << SBR_GetLastError();
    Both(SBR_SHADING_FULL, 0.0, Cpu, Gpu);
    EXPECT_GE(EqualFraction(Cpu, Gpu), 0.999);
    EXPECT_LT(EqualFraction(Unedited, Gpu), 0.995) << "the painted material shows";
    SBR_DestroyWorldRenderData(G);
    SBR_DestroyWorld(W);
}

// The root-cell test's formula, reading both user channels and the cell's depth.
const char* const kRootGlsl = R"(
vec3 sbr_user_shade(SbrHit H)
{
    uint M = sbr_channel_uint(H, uint(SBR_CHANNEL_material), 0u);
    float F = clamp(sbr_channel_float(H, uint(SBR_CHANNEL_rough), 0u), 0.0, 1.0);
    return vec3(float(M) / 4.0, F, H.Depth == 0u ? 1.0 : 0.25);
}
)";
struct RootData
{
    std::atomic<uint64_t> RootHits{0}, RootRoughZero{0};
};
sbrv3 RootFn(const sbr_shade_input* In, void* U)
{
    sbr_value M{}, R{};
    SBR_ReadRecord(In->Scene, In->Record, kMat, &M);
    SBR_ReadRecord(In->Scene, In->Record, kRough, &R);
    const float F = std::min(1.0f, std::max(0.0f, SBR_FloatFromHalf(R.U16[0])));
    if (In->Depth == 0)
    {
        auto* D = static_cast<RootData*>(U);
        D->RootHits.fetch_add(1);
        if (R.U16[0] == 0) D->RootRoughZero.fetch_add(1);
    }
    return sbrv3{float(M.U8[0]) / 4.0f, F, In->Depth == 0 ? 1.0f : 0.25f};
}

// Rays stopped at a tile's root cell (the level-of-detail cut on tiles held finer than the policy
// wants: edited tiles stay at full resolution when the eye moves away) read the root cell's channel
// values, the reduction of the tile's voxels after the edit: the GPU's user shader as the CPU
// callback, which reads the tile scene's root record.
TEST(WorldGpuChannels, UserShaderReadsRootCellValues)
{
    const sbr_world_camera Near = Cam(20, 20, 96, 64);
    sbr_world_desc D = Desc(Near);
    D.ViewDistance = 160;
    sbr_world* W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_SettleWorld(W, &Near), SBR_OK) << SBR_GetLastError();
    // One voxel painted in each of twelve tiles: they are full resolution and dirty from now on.
    for (int64_t TX = 0; TX < 4; ++TX)
        for (int64_t TZ = 0; TZ < 3; ++TZ)
        {
            sbr_channel_value V{};
            V.Channel = kMat;
            V.Value.U8[0] = 4;
            ASSERT_EQ(SBR_WorldPaintVoxelValues(W, sbr_lvec3{TX * kS + 5, 2, TZ * kS + 5}, &V, 1), SBR_OK)
                << SBR_GetLastError();
        }
    const sbr_world_camera Far =
        world_test::Camera(sbr_lvec3{140, 60, 24}, sbr_dvec3{0.5, 0.5, 0.5}, sbr_dvec3{-0.9, -0.42, -0.05}, 96, 64);
    ASSERT_EQ(SBR_SettleWorld(W, &Far), SBR_OK) << SBR_GetLastError();
    sbr_world_render_options RO{};
    RO.Render.Context = SBR_GL_CONTEXT_HEADLESS;
    sbr_world_render_data* G = nullptr;
    const sbr_result R = SBR_CreateWorldRenderData(W, &RO, &G);
    if (R == SBR_ERROR_UNSUPPORTED)
    {
        SBR_DestroyWorld(W);
        GTEST_SKIP() << "no OpenGL 4.5: " << SBR_GetLastError();
    }
    ASSERT_EQ(R, SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_UpdateWorldRenderData(G, W, SBR_WORLD_GPU_UPLOAD_ALL, nullptr), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_SetWorldRenderShader(G, kRootGlsl), SBR_OK) << SBR_GetLastError();
    const size_t Np = size_t(Far.View.Width) * Far.View.Height;
    sbr_render_options O{};
    O.Shading = SBR_SHADING_USER;
    O.LodPixels = 400;
    std::vector<uint8_t> Cpu(4 * Np), Gpu(4 * Np);
    std::vector<int32_t> Cells(4 * Np);
    sbr_gpu_target T{};
    T.RGBA = Gpu.data();
    T.Cells = Cells.data();
    ASSERT_EQ(SBR_DrawWorld(G, W, &Far, &O, &T, nullptr), SBR_OK) << SBR_GetLastError();
    RootData U;
    O.ShadeFn = RootFn;
    O.ShadeUserData = &U;
    ASSERT_EQ(SBR_RenderWorldCPU(W, &Far, &O, Cpu.data(), nullptr, nullptr), SBR_OK) << SBR_GetLastError();
    size_t GpuRoots = 0;
    for (size_t I = 0; I < Np; ++I) GpuRoots += Cells[4 * I + 3] == int32_t(kTL) ? 1 : 0;
    EXPECT_GE(GpuRoots, Np / 20) << "the frame hits root cells";
    EXPECT_GE(U.RootHits.load(), uint64_t(Np / 20));
    EXPECT_EQ(U.RootRoughZero.load(), 0u) << "a root cell's rough is the mean of its tile's";
    EXPECT_GE(EqualFraction(Cpu, Gpu), 0.999);
    SBR_DestroyWorldRenderData(G);
    SBR_DestroyWorld(W);
}

} // namespace
