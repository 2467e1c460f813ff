// A world with user channels on the GPU (src/world_gpu) against the CPU world renderer of the same
// resident set: the tiles' channel streams in the pool, a "material" channel shaded from the
// world's palette (full and albedo shading, emission included, tiles at several levels), a palette
// change re-shading the next frame, edits of the material reaching the GPU copy, and a user GLSL
// shader reading a u8 and an f16 channel and the palette against a CPU callback of the same formula.
#include "world_channel_reference.h"

#include <gtest/gtest.h>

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

} // namespace
