// The colour convention end to end (sabre.h: colours are stored linear; sRGB at every edge),
// tested against the data rather than the renderer: an sRGB texel, hex code or .vox palette entry
// of 0xC0 renders as 192 in albedo shading, and a lit grey plane keeps at least two thirds of
// its albedo in the default shading. The expected values come from the sRGB transfer function
// of IEC 61966-2-1 computed here in double, not from the library.
#include <sabre/sabre.h>

#include "import/import.h"
#include "test_scenes.h"

#include <gtest/gtest.h>

#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace {

double SrgbToLinear(double S) { return S <= 0.04045 ? S / 12.92 : std::pow((S + 0.055) / 1.055, 2.4); }

std::string Dir()
{
    const std::string D = sbr_test::OutputFile(std::string("colour_") +
                                               ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::system(("rm -rf '" + D + "' && mkdir -p '" + D + "'").c_str());
    return D;
}

std::vector<uint8_t> ReadBytes(const std::string& Path)
{
    std::ifstream F(Path, std::ios::binary);
    return std::vector<uint8_t>(std::istreambuf_iterator<char>(F), std::istreambuf_iterator<char>());
}

void WriteBytes(const std::string& Path, const std::string& S) { std::ofstream(Path, std::ios::binary) << S; }


struct Scene
{
    sbr_svo* S = nullptr;
    ~Scene() { SBR_DestroyScene(S); }
};

// A unit quad in the plane z = 0 (facing +z), texture coordinates over [0, 1]^2, whose base
// colour texture is a 4x4 PNG of sRGB texels Texel (a data URI).
std::string TexturedQuad(const std::string& D, uint8_t Texel)
{
    std::vector<uint8_t> Px(4 * 4 * 4, Texel);
    for (size_t I = 3; I < Px.size(); I += 4) Px[I] = 255;
    const std::string PngPath = D + "/texel.png";
    EXPECT_EQ(SBR_WritePNG(PngPath.c_str(), Px.data(), 4, 4), SBR_OK) << SBR_GetLastError();
    const float Pos[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
    const float Uv[8] = {0, 1, 1, 1, 1, 0, 0, 0};
    const uint16_t Idx[6] = {0, 1, 2, 0, 2, 3};
    std::vector<uint8_t> Buf(sizeof Pos + sizeof Uv + sizeof Idx);
    std::memcpy(Buf.data(), Pos, sizeof Pos);
    std::memcpy(Buf.data() + sizeof Pos, Uv, sizeof Uv);
    std::memcpy(Buf.data() + sizeof Pos + sizeof Uv, Idx, sizeof Idx);
    const std::string J =
        "{\"asset\":{\"version\":\"2.0\"},\"scene\":0,\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0}],"
        "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0,\"TEXCOORD_0\":1},\"indices\":2,\"material\":0}]}],"
        "\"materials\":[{\"pbrMetallicRoughness\":{\"baseColorTexture\":{\"index\":0}}}],"
        "\"textures\":[{\"source\":0}],\"images\":[{\"uri\":\"data:image/png;base64," +
        sbr_test::Base64(ReadBytes(PngPath)) +
        "\"}],"
        "\"buffers\":[{\"byteLength\":" + std::to_string(Buf.size()) + ",\"uri\":\"data:application/octet-stream;base64," +
        sbr_test::Base64(Buf) +
        "\"}],"
        "\"bufferViews\":[{\"buffer\":0,\"byteOffset\":0,\"byteLength\":48},{\"buffer\":0,\"byteOffset\":48,\"byteLength\":32},"
        "{\"buffer\":0,\"byteOffset\":80,\"byteLength\":12}],"
        "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"type\":\"VEC3\",\"count\":4,\"min\":[0,0,0],\"max\":[1,1,0]},"
        "{\"bufferView\":1,\"componentType\":5126,\"type\":\"VEC2\",\"count\":4},"
        "{\"bufferView\":2,\"componentType\":5123,\"type\":\"SCALAR\",\"count\":6}]}";
    const std::string Path = D + "/quad.gltf";
    WriteBytes(Path, J);
    return Path;
}

// A .vox file of one voxel of palette index 1, whose palette entry is the sRGB grey Grey.
std::string OneVoxelVox(const std::string& D, uint8_t Grey)
{
    std::string F;
    auto U32 = [&](uint32_t V) { for (int I = 0; I < 4; ++I) F += char(V >> (8 * I)); };
    F += "VOX ";
    U32(150);
    F += "MAIN";
    U32(0);
    U32(12 + 12 + 12 + 8 + 12 + 1024);
    F += "SIZE";
    U32(12), U32(0), U32(1), U32(1), U32(1);
    F += "XYZI";
    U32(8), U32(0), U32(1), U32(0x01000000u); // x = y = z = 0, colour index 1
    F += "RGBA";
    U32(1024), U32(0);
    U32(0xFF000000u | Grey * 0x010101u);
    for (int I = 1; I < 256; ++I) U32(0xFF000000u);
    const std::string Path = D + "/one.vox";
    WriteBytes(Path, F);
    return Path;
}

sbr_view_data Camera(sbr_dvec3 Eye, sbr_dvec3 Target, uint32_t W = 32, uint32_t H = 32)
{
    sbr_view_data V{};
    V.Width = W;
    V.Height = H;
    EXPECT_EQ(SBR_LookAt(&V, Eye, Target, {0, 1, 0}), SBR_OK);
    return V;
}

// The centre pixel's RGB of a CPU render.
std::vector<uint8_t> RenderCpu(const sbr_svo* S, const sbr_view_data& V, const sbr_render_options& O)
{
    std::vector<uint8_t> Px(size_t(V.Width) * V.Height * 4);
    EXPECT_EQ(SBR_RenderImageCPU(S, &V, &O, Px.data(), nullptr, nullptr), SBR_OK) << SBR_GetLastError();
    return Px;
}

const uint8_t* Centre(const std::vector<uint8_t>& Px, uint32_t W, uint32_t H)
{
    return &Px[4 * (size_t(H / 2) * W + W / 2)];
}

void ExpectGrey(const uint8_t* P, int Want, int Tol, const char* What)
{
    for (int K = 0; K < 3; ++K) EXPECT_NEAR(int(P[K]), Want, Tol) << What << ", channel " << K;
}

sbr_render_options Albedo()
{
    sbr_render_options O{};
    O.Shading = SBR_SHADING_ALBEDO;
    return O;
}

} // namespace

TEST(Colour, TransferFunctionMatchesTheStandard)
{
    for (int S = 0; S <= 255; ++S)
    {
        const float V = float(S) / 255.0f;
        const sbrv3 L = SBR_ColourFromSRGB({V, V, V});
        EXPECT_NEAR(L.X, SrgbToLinear(V), 1e-6) << S;
        const sbrv3 B = SBR_ColourToSRGB(L);
        EXPECT_NEAR(B.Y, V, 1e-5) << S;
    }
    EXPECT_EQ(SBR_ColourToSRGB({-1, 2, 0}).X, 0.0f);
    EXPECT_FLOAT_EQ(SBR_ColourToSRGB({-1, 2, 0}).Y, 1.0f);
}

TEST(Colour, TextureTexelRendersAsItsValueInAlbedoShading)
{
    const std::string D = Dir();
    Scene S;
    ASSERT_EQ(SBR_ImportGLBFile(TexturedQuad(D, 0xC0).c_str(), 6, nullptr, &S.S), SBR_OK) << SBR_GetLastError();
    sbr_voxel_info I{};
    sbr_ivec3 V{};
    ASSERT_EQ(SBR_WorldToVoxel(S.S, {0.5, 0.5, 0.0}, &V), SBR_OK);
    ASSERT_EQ(SBR_QueryVoxel(S.S, V, &I), SBR_OK);
    ASSERT_EQ(I.Occupied, 1u);
    // Stored linear.
    EXPECT_NEAR(int(I.Colour & 0xFF), std::lround(255 * SrgbToLinear(192 / 255.0)), 1);
    const sbr_view_data Cam = Camera({0.5, 0.5, 2.0}, {0.5, 0.5, 0.0});
    const std::vector<uint8_t> Px = RenderCpu(S.S, Cam, Albedo());
    ExpectGrey(Centre(Px, 32, 32), 192, 2, "textured quad, albedo");
}

TEST(Colour, VoxPaletteEntryRendersAsItsValue)
{
    const std::string D = Dir();
    Scene S;
    ASSERT_EQ(SBR_ImportVoxFile(OneVoxelVox(D, 0xC0).c_str(), nullptr, &S.S), SBR_OK) << SBR_GetLastError();
    sbr_voxel_info I{};
    ASSERT_EQ(SBR_QueryVoxel(S.S, {0, 0, 0}, &I), SBR_OK);
    ASSERT_EQ(I.Occupied, 1u);
    EXPECT_EQ(I.Colour, 0xFF000000u | uint32_t(std::lround(255 * SrgbToLinear(192 / 255.0))) * 0x010101u);
    const sbr_view_data Cam = Camera({0.5, 0.5, 4.0}, {0.5, 0.5, 0.5});
    ExpectGrey(Centre(RenderCpu(S.S, Cam, Albedo()), 32, 32), 192, 2, ".vox palette, albedo");
    // Export writes the palette back in sRGB.
    const std::string Out = D + "/back.vox";
    ASSERT_EQ(SBR_ExportVoxFile(S.S, Out.c_str(), nullptr), SBR_OK) << SBR_GetLastError();
    const std::vector<uint8_t> F = ReadBytes(Out);
    const uint8_t Rgba[4] = {'R', 'G', 'B', 'A'};
    auto At = std::search(F.begin(), F.end(), Rgba, Rgba + 4);
    ASSERT_NE(At, F.end());
    const size_t P = size_t(At - F.begin()) + 12;
    ASSERT_LE(P + 4, F.size());
    for (int K = 0; K < 3; ++K) EXPECT_EQ(int(F[P + size_t(K)]), 0xC0) << K;
}

// The built-in samplers' colours are the sRGB colours meant to show (the sphere's position in its
// bounding cube, the terrain's palette), stored linear: the stored 8-bit value is the linear form of
// the intended sRGB colour, which the renders then encode back.
TEST(Colour, BuiltInSamplerColoursShowAsIntended)
{
    const uint32_t D = 6, N = 1u << D;
    auto Channel = [](uint32_t C, int K) { return int(C >> (8 * K) & 0xFFu); };
    {
        sbr_sphere_params P{};
        P.Centre = {N / 2.0, N / 2.0, N / 2.0};
        P.Radius = 0.45 * N;
        sbr_scene_desc Desc{};
        Desc.MaxDepth = D;
        Desc.Shape = SBR_SolidSphereSampler(&P);
        Desc.Colour = SBR_SphereColourSampler(&P);
        Scene S;
        ASSERT_EQ(SBR_CreateScene(&Desc, &S.S), SBR_OK) << SBR_GetLastError();
        int Checked = 0;
        for (uint32_t Z = 0; Z < N; Z += 3)
            for (uint32_t Y = 0; Y < N; Y += 3)
                for (uint32_t X = 0; X < N; X += 3)
                {
                    sbr_voxel_info I{};
                    ASSERT_EQ(SBR_QueryVoxel(S.S, {int32_t(X), int32_t(Y), int32_t(Z)}, &I), SBR_OK);
                    if (!I.Occupied) continue;
                    const double H = I.Leaf.Size / 2.0;
                    const double C[3] = {I.Leaf.Min.X + H, I.Leaf.Min.Y + H, I.Leaf.Min.Z + H};
                    const double Cc[3] = {P.Centre.X, P.Centre.Y, P.Centre.Z};
                    for (int K = 0; K < 3; ++K)
                    {
                        const double Shown = std::clamp((C[K] - Cc[K]) / (2 * P.Radius) + 0.5, 0.0, 1.0);
                        EXPECT_NEAR(Channel(I.Colour, K), 255 * SrgbToLinear(Shown), 1.0) << X << " " << Y << " " << Z;
                    }
                    ++Checked;
                }
        EXPECT_GT(Checked, 1000);
    }
    {
        // Every column's top voxel is one of the palette's colours (as shown, sRGB), give or take
        // the sampler's per-voxel variation of 0.03.
        const double kPalette[][3] = {{0.16, 0.32, 0.62}, {0.82, 0.76, 0.52}, {0.30, 0.58, 0.22}, {0.48, 0.44, 0.40},
                                      {0.95, 0.95, 0.97}, {0.36, 0.34, 0.33}, {0.45, 0.32, 0.20}};
        sbr_terrain_params T{};
        T.Seed = 3;
        T.SceneSize = N;
        sbr_scene_desc Desc{};
        Desc.MaxDepth = D;
        Desc.Shape = SBR_TerrainSampler(&T);
        Desc.Colour = SBR_TerrainColourSampler(&T);
        Scene S;
        ASSERT_EQ(SBR_CreateScene(&Desc, &S.S), SBR_OK) << SBR_GetLastError();
        int Columns = 0;
        for (uint32_t Z = 0; Z < N; ++Z)
            for (uint32_t X = 0; X < N; ++X)
                for (int32_t Y = int32_t(N) - 1; Y >= 0; --Y)
                {
                    sbr_voxel_info I{};
                    ASSERT_EQ(SBR_QueryVoxel(S.S, {int32_t(X), Y, int32_t(Z)}, &I), SBR_OK);
                    if (!I.Occupied) continue;
                    double Best = 1e9;
                    for (const auto& Pal : kPalette)
                    {
                        double Worst = 0;
                        for (int K = 0; K < 3; ++K)
                            Worst = std::max(Worst, std::fabs(Channel(I.Colour, K) - 255 * SrgbToLinear(Pal[K])) /
                                                        (255 * (SrgbToLinear(std::min(1.0, Pal[K] + 0.03)) -
                                                                SrgbToLinear(std::max(0.0, Pal[K] - 0.03))) / 2 + 1));
                        Best = std::min(Best, Worst);
                    }
                    EXPECT_LE(Best, 1.0) << "column " << X << " " << Z << ": colour " << std::hex << I.Colour;
                    ++Columns;
                    break;
                }
        EXPECT_EQ(Columns, int(N * N));
    }
}

// Background and light direction options, on the CPU (render_gl_test compares the GPU).
TEST(Colour, BackgroundAndLightOptions)
{
    sbr_box_params B{{0, 0, 0}, {64, 8, 64}, {0.5f, 0.5f, 0.5f}};
    sbr_scene_desc Desc{};
    Desc.MaxDepth = 6;
    Desc.VoxelSize = 1;
    Desc.Shape = SBR_BoxSampler(&B);
    Desc.Colour = SBR_BoxColourSampler(&B);
    Scene S;
    ASSERT_EQ(SBR_CreateScene(&Desc, &S.S), SBR_OK) << SBR_GetLastError();
    // Looking down at the slab's top face; the top rows see the sky.
    const sbr_view_data Cam = Camera({32, 40, -40}, {32, 8, 32}, 40, 30);
    for (sbr_shading Mode : {SBR_SHADING_FULL, SBR_SHADING_ALBEDO, SBR_SHADING_DEPTH, SBR_SHADING_NORMALS})
    {
        sbr_render_options O{};
        O.Shading = Mode;
        O.HasBackground = 1;
        O.Background = {float(SrgbToLinear(0x33 / 255.0)), float(SrgbToLinear(0x66 / 255.0)), float(SrgbToLinear(0x99 / 255.0))};
        const std::vector<uint8_t> Px = RenderCpu(S.S, Cam, O);
        EXPECT_EQ(int(Px[0]), 0x33) << Mode;
        EXPECT_EQ(int(Px[1]), 0x66) << Mode;
        EXPECT_EQ(int(Px[2]), 0x99) << Mode;
        O.Background.X = NAN;
        std::vector<uint8_t> Bad(Px.size());
        EXPECT_EQ(SBR_RenderImageCPU(S.S, &Cam, &O, Bad.data(), nullptr, nullptr), SBR_ERROR_INVALID_ARGUMENT);
    }
    // The default sky, as before the convention: sRGB (0.53, 0.72, 0.92).
    sbr_render_options Full{};
    const std::vector<uint8_t> Sky = RenderCpu(S.S, Cam, Full);
    EXPECT_NEAR(int(Sky[0]), 135, 1);
    EXPECT_NEAR(int(Sky[1]), 184, 1);
    EXPECT_NEAR(int(Sky[2]), 235, 1);
    // The key light: from above the top face is brighter than lit from below (ambient only), by
    // the key's share of the linear colour.
    sbr_render_options Below{};
    Below.LightDir = {0, -1, 0};
    sbr_render_options Above{};
    Above.LightDir = {0, 1, 0};
    const std::vector<uint8_t> PLo = RenderCpu(S.S, Cam, Below), PHi = RenderCpu(S.S, Cam, Above);
    const double Base = 128 / 255.0; // stored linear byte of 0.5
    auto Srgb = [](double L) { return L <= 0.0031308 ? 12.92 * L : 1.055 * std::pow(L, 1 / 2.4) - 0.055; };
    // Ambient on a face up is the sky level 0.55; the key adds 0.45 at normal incidence.
    EXPECT_NEAR(int(Centre(PLo, 40, 30)[0]), 255 * Srgb(Base * 0.55), 1.5);
    EXPECT_NEAR(int(Centre(PHi, 40, 30)[0]), 255 * Srgb(Base * 1.0), 1.5);
}

#if defined(SABRE_CLI)
namespace {
struct CliRun
{
    int Code;
    std::string Out;
};

CliRun Sabre(const std::string& D, const std::string& Args)
{
    const std::string Log = D + "/cli.log";
    const int Status = std::system((std::string("'") + SABRE_CLI + "' " + Args + " >'" + Log + "' 2>&1").c_str());
    const std::vector<uint8_t> O = ReadBytes(Log);
    return CliRun{WIFEXITED(Status) ? WEXITSTATUS(Status) : -1, std::string(O.begin(), O.end())};
}

// A PNG as RGBA (through the importer's decoder).
std::vector<uint8_t> ReadPng(const std::string& Path, int& W, int& H)
{
    const std::vector<uint8_t> B = ReadBytes(Path);
    sbr::import::Texture T;
    std::string Err;
    EXPECT_TRUE(sbr::import::DecodeImage(B.data(), B.size(), 16384, uint64_t(1) << 26, T, Err)) << Path << ": " << Err;
    W = T.W;
    H = T.H;
    return T.RGBA;
}
} // namespace

TEST(Colour, CliPaintedHexRendersAsItsValue)
{
    const std::string D = Dir();
    Scene S;
    ASSERT_EQ(SBR_ImportGLBFile(TexturedQuad(D, 0x40).c_str(), 6, nullptr, &S.S), SBR_OK) << SBR_GetLastError();
    const std::string In = D + "/quad.svo", Painted = D + "/painted.svo", Png = D + "/painted.png";
    ASSERT_EQ(SBR_SaveScene(S.S, In.c_str(), nullptr), SBR_OK) << SBR_GetLastError();
    CliRun R = Sabre(D, "edit '" + In + "' '" + Painted + "' --brush box --op paint --min 0,0,0 --max 63,63,63 --colour c0c0c0");
    ASSERT_EQ(R.Code, 0) << R.Out;
    R = Sabre(D, "render '" + Painted + "' '" + Png + "' --cpu --shading albedo --size 32x32 --camera 0.5,0.5,2,0.5,0.5,0");
    ASSERT_EQ(R.Code, 0) << R.Out;
    int W = 0, H = 0;
    const std::vector<uint8_t> Px = ReadPng(Png, W, H);
    ASSERT_EQ(W, 32);
    ASSERT_EQ(H, 32);
    ExpectGrey(Centre(Px, 32, 32), 192, 2, "painted c0c0c0, albedo");
    // --background: the corner misses the quad.
    R = Sabre(D, "render '" + Painted + "' '" + Png + "' --cpu --shading albedo --size 32x32 --camera 0.5,0.5,2,0.5,0.5,0"
                 " --background 336699");
    ASSERT_EQ(R.Code, 0) << R.Out;
    const std::vector<uint8_t> Bg = ReadPng(Png, W, H);
    ASSERT_EQ(Bg.size(), size_t(32 * 32 * 4));
    EXPECT_EQ(int(Bg[0]), 0x33);
    EXPECT_EQ(int(Bg[1]), 0x66);
    EXPECT_EQ(int(Bg[2]), 0x99);
    for (const char* Bad : {"--background 3366", "--background gg0000", "--light 0,0,0", "--light 1,2", "--shading lit"})
    {
        R = Sabre(D, "render '" + Painted + "' '" + Png + "' --cpu " + Bad);
        EXPECT_NE(R.Code, 0) << Bad;
        EXPECT_NE(R.Out.find(std::string(Bad).substr(0, std::string(Bad).find(' '))), std::string::npos) << Bad << ": " << R.Out;
    }
}

// A lit grey plane from the default camera: every pixel of it keeps at least two thirds of its
// albedo in sRGB (128 for 0xC0).
TEST(Colour, CliLitGreyPlaneIsNotCrushed)
{
    const std::string D = Dir();
    const float G = float(SrgbToLinear(192 / 255.0));
    sbr_box_params B{{0, 28, 0}, {64, 36, 64}, {G, G, G}};
    sbr_scene_desc Desc{};
    Desc.MaxDepth = 6;
    Desc.Shape = SBR_BoxSampler(&B);
    Desc.Colour = SBR_BoxColourSampler(&B);
    Scene S;
    ASSERT_EQ(SBR_CreateScene(&Desc, &S.S), SBR_OK) << SBR_GetLastError();
    const std::string In = D + "/plane.svo", Png = D + "/plane.png";
    ASSERT_EQ(SBR_SaveScene(S.S, In.c_str(), nullptr), SBR_OK) << SBR_GetLastError();
    // A magenta background tells the plane's pixels apart.
    const CliRun R = Sabre(D, "render '" + In + "' '" + Png + "' --cpu --size 96x64 --background ff00ff");
    ASSERT_EQ(R.Code, 0) << R.Out;
    int W = 0, H = 0;
    const std::vector<uint8_t> Px = ReadPng(Png, W, H);
    ASSERT_EQ(Px.size(), size_t(96 * 64 * 4));
    size_t Plane = 0;
    int Darkest = 255;
    for (size_t I = 0; I < Px.size(); I += 4)
    {
        if (Px[I] == 255 && Px[I + 1] == 0 && Px[I + 2] == 255) continue;
        ++Plane;
        for (int K = 0; K < 3; ++K) Darkest = std::min(Darkest, int(Px[I + size_t(K)]));
    }
    EXPECT_GT(Plane, size_t(96 * 64 / 10)) << "the plane is in view";
    EXPECT_GE(Darkest, 128);
}
#endif
