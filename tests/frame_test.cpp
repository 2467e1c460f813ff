// Framing: SBR_GetOccupiedBounds against dense references (the voxel list a scene was built
// from, or every voxel queried), and SBR_FrameView checked on CPU renders: the occupied pixels
// lie inside the image and inside the projected box, and fill at least 60% of its width or height.
#include "sabre/sabre.h"
#include "test_scenes.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <string>
#include <vector>

namespace {

using sbr_test::SceneHandle;

struct VoxelBox
{
    int Lo[3], Hi[3]; // inclusive
};

// A scene of the given voxels (depth D, Origin, VoxelSize).
sbr_svo* FromVoxels(uint32_t D, const std::vector<sbr_ivec3>& Voxels, sbr_dvec3 Origin, double VoxelSize)
{
    std::vector<uint64_t> Codes;
    for (const sbr_ivec3& V : Voxels) Codes.push_back(SBR_MortonEncode(V));
    sbr_voxel_list_desc Desc{};
    Desc.MaxDepth = D;
    Desc.Origin = Origin;
    Desc.VoxelSize = VoxelSize;
    Desc.Codes = Codes.data();
    Desc.Count = Codes.size();
    sbr_svo* S = nullptr;
    EXPECT_EQ(SBR_CreateSceneFromVoxels(&Desc, &S), SBR_OK) << SBR_GetLastError();
    return S;
}

std::vector<sbr_ivec3> BoxVoxels(const VoxelBox& B)
{
    std::vector<sbr_ivec3> V;
    for (int Z = B.Lo[2]; Z <= B.Hi[2]; ++Z)
        for (int Y = B.Lo[1]; Y <= B.Hi[1]; ++Y)
            for (int X = B.Lo[0]; X <= B.Hi[0]; ++X) V.push_back({X, Y, Z});
    return V;
}

// The reference: every voxel of the scene queried.
bool DenseBounds(const sbr_svo* S, uint32_t D, VoxelBox& Out)
{
    const int N = 1 << D;
    bool Any = false;
    for (int A = 0; A < 3; ++A)
    {
        Out.Lo[A] = N;
        Out.Hi[A] = -1;
    }
    for (int Z = 0; Z < N; ++Z)
        for (int Y = 0; Y < N; ++Y)
            for (int X = 0; X < N; ++X)
            {
                sbr_voxel_info I{};
                EXPECT_EQ(SBR_QueryVoxel(S, {X, Y, Z}, &I), SBR_OK);
                if (!I.Occupied) continue;
                Any = true;
                const int C[3] = {X, Y, Z};
                for (int A = 0; A < 3; ++A)
                {
                    Out.Lo[A] = std::min(Out.Lo[A], C[A]);
                    Out.Hi[A] = std::max(Out.Hi[A], C[A]);
                }
            }
    return Any;
}

void ExpectBounds(const sbr_svo* S, const VoxelBox& Ref, const char* What)
{
    sbr_scene_info Info{};
    ASSERT_EQ(SBR_GetSceneInfo(S, &Info), SBR_OK);
    sbr_occupied_bounds B{};
    ASSERT_EQ(SBR_GetOccupiedBounds(S, &B), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(B.Empty, 0u) << What;
    const int32_t* Lo = &B.VoxelMin.X; // sbr_ivec3 is three int32_t in a row
    const int32_t* Hi = &B.VoxelMax.X;
    const double* WLo = &B.Min.X;
    const double* WHi = &B.Max.X;
    const double* O = &Info.Origin.X;
    for (int A = 0; A < 3; ++A)
    {
        EXPECT_EQ(Lo[A], Ref.Lo[A]) << What << " axis " << A;
        EXPECT_EQ(Hi[A], Ref.Hi[A]) << What << " axis " << A;
        EXPECT_DOUBLE_EQ(WLo[A], O[A] + Ref.Lo[A] * Info.VoxelSize) << What << " axis " << A;
        EXPECT_DOUBLE_EQ(WHi[A], O[A] + (Ref.Hi[A] + 1) * Info.VoxelSize) << What << " axis " << A;
    }
}

TEST(OccupiedBounds, RandomVoxelListsMatchTheList)
{
    std::mt19937 Rng(18);
    for (int Round = 0; Round < 40; ++Round)
    {
        const uint32_t D = 3 + uint32_t(Round % 5); // 3..7
        const int N = 1 << D;
        std::uniform_int_distribution<int> Coord(0, N - 1), Count(1, 60);
        std::vector<sbr_ivec3> V;
        VoxelBox Ref{{N, N, N}, {-1, -1, -1}};
        const int K = Count(Rng);
        for (int I = 0; I < K; ++I)
        {
            const sbr_ivec3 P = {Coord(Rng), Coord(Rng), Coord(Rng)};
            if (std::find_if(V.begin(), V.end(), [&](sbr_ivec3 Q) { return Q.X == P.X && Q.Y == P.Y && Q.Z == P.Z; }) !=
                V.end())
                continue;
            V.push_back(P);
            const int C[3] = {P.X, P.Y, P.Z};
            for (int A = 0; A < 3; ++A)
            {
                Ref.Lo[A] = std::min(Ref.Lo[A], C[A]);
                Ref.Hi[A] = std::max(Ref.Hi[A], C[A]);
            }
        }
        SceneHandle S(FromVoxels(D, V, {-3.5, 2.0, 10.0}, 0.25));
        ASSERT_NE(S.S, nullptr);
        ExpectBounds(S.S, Ref, ("round " + std::to_string(Round)).c_str());
    }
}

TEST(OccupiedBounds, CoarseLeavesAndSamplerScenesMatchEveryVoxelQueried)
{
    // A box of full octants (coarse leaves) off the origin, and the sphere shell of a sampler.
    const VoxelBox Box{{8, 16, 4}, {23, 31, 27}};
    SceneHandle A(FromVoxels(5, BoxVoxels(Box), {100, -50, 7}, 0.5));
    ASSERT_NE(A.S, nullptr);
    VoxelBox Ref{};
    ASSERT_TRUE(DenseBounds(A.S, 5, Ref));
    ExpectBounds(A.S, Ref, "box");
    for (int Ax = 0; Ax < 3; ++Ax) EXPECT_EQ(Ref.Lo[Ax], Box.Lo[Ax]);

    sbr_sphere_params P{};
    SceneHandle B;
    ASSERT_EQ(sbr_test::CreateShell(6, false, P, &B.S), SBR_OK) << SBR_GetLastError();
    ASSERT_TRUE(DenseBounds(B.S, 6, Ref));
    ExpectBounds(B.S, Ref, "shell");
}

TEST(OccupiedBounds, EmptyScenesAndEdits)
{
    sbr_empty_scene_desc D{};
    D.MaxDepth = 6;
    D.Origin = {1, 2, 3};
    SceneHandle S;
    ASSERT_EQ(SBR_CreateEmptyScene(&D, &S.S), SBR_OK);
    sbr_occupied_bounds B{};
    B.VoxelMax.X = 7;
    ASSERT_EQ(SBR_GetOccupiedBounds(S.S, &B), SBR_OK);
    EXPECT_EQ(B.Empty, 1u);
    EXPECT_EQ(B.VoxelMax.X, 0);
    ASSERT_EQ(SBR_InsertVoxel(S.S, {5, 60, 33}, nullptr), SBR_OK);
    ExpectBounds(S.S, VoxelBox{{5, 60, 33}, {5, 60, 33}}, "one voxel");
    ASSERT_EQ(SBR_InsertVoxel(S.S, {40, 2, 34}, nullptr), SBR_OK);
    ExpectBounds(S.S, VoxelBox{{5, 2, 33}, {40, 60, 34}}, "two voxels");
    ASSERT_EQ(SBR_DeleteVoxel(S.S, {5, 60, 33}), SBR_OK);
    ExpectBounds(S.S, VoxelBox{{40, 2, 34}, {40, 2, 34}}, "one deleted");
    ASSERT_EQ(SBR_DeleteVoxel(S.S, {40, 2, 34}), SBR_OK);
    ASSERT_EQ(SBR_GetOccupiedBounds(S.S, &B), SBR_OK);
    EXPECT_EQ(B.Empty, 1u);

    EXPECT_EQ(SBR_GetOccupiedBounds(nullptr, &B), SBR_ERROR_NULL_POINTER);
    EXPECT_EQ(SBR_GetOccupiedBounds(S.S, nullptr), SBR_ERROR_NULL_POINTER);
    EXPECT_NE(std::string(SBR_GetLastError()).find("SBR_GetOccupiedBounds"), std::string::npos);
}

// Pixel coordinates (pixel centres at integers) of a world point under SBR_LookAt's documented
// camera; false behind the eye.
bool Project(const sbr_view_data& V, sbr_dvec3 P, double& X, double& Y)
{
    const sbr_dvec3 D = {P.X - V.Position.X, P.Y - V.Position.Y, P.Z - V.Position.Z};
    auto Dot = [](sbr_dvec3 A, sbr_dvec3 B) { return A.X * B.X + A.Y * B.Y + A.Z * B.Z; };
    const double Z = Dot(D, V.Forward);
    if (Z <= 0) return false;
    const double T = std::tan((V.FovY == 0 ? 3.14159265358979323846 / 3 : V.FovY) / 2);
    const double Sx = Dot(D, V.Right) / Z, Sy = Dot(D, V.Up) / Z;
    X = (Sx / (T * V.Width / V.Height) + 1) * V.Width / 2 - 0.5;
    Y = (1 - Sy / T) * V.Height / 2 - 0.5;
    return true;
}

struct PixelBox
{
    double X0 = 1e300, Y0 = 1e300, X1 = -1e300, Y1 = -1e300;
    void Add(double X, double Y)
    {
        X0 = std::min(X0, X);
        X1 = std::max(X1, X);
        Y0 = std::min(Y0, Y);
        Y1 = std::max(Y1, Y);
    }
};

// Renders S framed by SBR_FrameView along Dir and checks the occupied pixels.
void CheckFramed(const sbr_svo* S, sbr_dvec3 Dir, sbr_dvec3 Up, uint32_t W, uint32_t H, double FovDeg,
                 const std::string& What)
{
    SCOPED_TRACE(What);
    sbr_occupied_bounds B{};
    ASSERT_EQ(SBR_GetOccupiedBounds(S, &B), SBR_OK);
    sbr_view_data V{};
    V.Width = W;
    V.Height = H;
    V.FovY = FovDeg * 3.14159265358979323846 / 180;
    ASSERT_EQ(SBR_FrameView(&V, B.Min, B.Max, Dir, Up, 0), SBR_OK) << SBR_GetLastError();
    // The view looks along Dir.
    const double L = std::sqrt(Dir.X * Dir.X + Dir.Y * Dir.Y + Dir.Z * Dir.Z);
    EXPECT_NEAR(V.Forward.X, Dir.X / L, 1e-12);
    EXPECT_NEAR(V.Forward.Y, Dir.Y / L, 1e-12);
    EXPECT_NEAR(V.Forward.Z, Dir.Z / L, 1e-12);

    PixelBox Proj;
    for (int I = 0; I < 8; ++I)
    {
        const sbr_dvec3 P = {I & 1 ? B.Max.X : B.Min.X, I & 2 ? B.Max.Y : B.Min.Y, I & 4 ? B.Max.Z : B.Min.Z};
        double X = 0, Y = 0;
        ASSERT_TRUE(Project(V, P, X, Y)) << "corner " << I << " behind the eye";
        Proj.Add(X, Y);
    }
    // The projected box is inside the image.
    EXPECT_GE(Proj.X0, -0.5);
    EXPECT_GE(Proj.Y0, -0.5);
    EXPECT_LE(Proj.X1, W - 0.5);
    EXPECT_LE(Proj.Y1, H - 0.5);
    // Centred on the image's centre ((W - 1) / 2 in pixel centres), spanning Fill (0.9) of the
    // width or the height and no more of the other.
    EXPECT_NEAR(Proj.X0 + Proj.X1, W - 1.0, 1e-6 * W);
    EXPECT_NEAR(Proj.Y0 + Proj.Y1, H - 1.0, 1e-6 * H);
    const double SpanX = (Proj.X1 - Proj.X0) / W, SpanY = (Proj.Y1 - Proj.Y0) / H;
    EXPECT_NEAR(std::max(SpanX, SpanY), 0.9, 1e-6);
    EXPECT_LE(std::min(SpanX, SpanY), 0.9 + 1e-6);

    sbr_render_options O{};
    O.Shading = SBR_SHADING_DEPTH;
    std::vector<uint8_t> Rgba(size_t(W) * H * 4);
    std::vector<float> Depth(size_t(W) * H);
    ASSERT_EQ(SBR_RenderImageCPU(S, &V, &O, Rgba.data(), Depth.data(), nullptr), SBR_OK) << SBR_GetLastError();
    PixelBox Hit;
    for (uint32_t Y = 0; Y < H; ++Y)
        for (uint32_t X = 0; X < W; ++X)
            if (std::isfinite(Depth[size_t(Y) * W + X])) Hit.Add(X, Y);
    ASSERT_LE(Hit.X0, Hit.X1) << "nothing drawn";
    // Every occupied pixel's centre sees the box, so it lies within the projected box (rounded).
    EXPECT_GE(Hit.X0, std::floor(Proj.X0));
    EXPECT_GE(Hit.Y0, std::floor(Proj.Y0));
    EXPECT_LE(Hit.X1, std::ceil(Proj.X1));
    EXPECT_LE(Hit.Y1, std::ceil(Proj.Y1));
    // Nothing touches the image's border, and the model fills 60% of the width or the height.
    EXPECT_GT(Hit.X0, 0);
    EXPECT_GT(Hit.Y0, 0);
    EXPECT_LT(Hit.X1, W - 1);
    EXPECT_LT(Hit.Y1, H - 1);
    const double FillX = (Hit.X1 - Hit.X0 + 1) / W, FillY = (Hit.Y1 - Hit.Y0 + 1) / H;
    EXPECT_GE(std::max(FillX, FillY), 0.6) << "fill " << FillX << " x " << FillY;
}

struct NamedDir
{
    const char* Name;
    sbr_dvec3 Dir, Up;
};
const NamedDir kDirs[] = {
    {"front", {0, 0, -1}, {0, 1, 0}},      {"back", {0, 0, 1}, {0, 1, 0}},
    {"left", {1, 0, 0}, {0, 1, 0}},        {"right", {-1, 0, 0}, {0, 1, 0}},
    {"top", {0, -1, 0}, {0, 0, -1}},       {"iso", {-0.5, -0.5, -0.71}, {0, 1, 0}},
    {"below", {0.3, 0.8, 0.2}, {0, 0, 1}}, {"z-up iso", {-0.5, 0.71, -0.5}, {0, 0, 1}},
};

TEST(FrameView, OffOriginBoxFillsTheImageFromEveryView)
{
    SceneHandle S(FromVoxels(6, BoxVoxels({{40, 3, 20}, {59, 14, 50}}), {100, -50, 7}, 0.5));
    ASSERT_NE(S.S, nullptr);
    for (const NamedDir& D : kDirs)
    {
        CheckFramed(S.S, D.Dir, D.Up, 160, 90, 60, std::string(D.Name) + " 160x90");
        CheckFramed(S.S, D.Dir, D.Up, 72, 128, 40, std::string(D.Name) + " 72x128 fov 40");
    }
}

TEST(FrameView, FlatModelFillsTheImageFromEveryView)
{
    // One voxel thick in z: edge-on from the sides and the top, a square from the front.
    SceneHandle S(FromVoxels(6, BoxVoxels({{4, 10, 31}, {60, 50, 31}}), {-2, -2, -2}, 1.0 / 16));
    ASSERT_NE(S.S, nullptr);
    for (const NamedDir& D : kDirs) CheckFramed(S.S, D.Dir, D.Up, 128, 96, 60, std::string(D.Name) + " flat");
}

TEST(FrameView, SphereShell)
{
    sbr_sphere_params P{};
    SceneHandle S;
    ASSERT_EQ(sbr_test::CreateShell(6, false, P, &S.S), SBR_OK);
    for (const NamedDir& D : kDirs) CheckFramed(S.S, D.Dir, D.Up, 120, 80, 60, std::string(D.Name) + " sphere");
}

TEST(FrameView, BadArguments)
{
    sbr_view_data V{};
    V.Width = 64;
    V.Height = 48;
    const sbr_dvec3 Lo = {0, 0, 0}, Hi = {1, 1, 1}, Dir = {0, 0, -1}, Up = {0, 1, 0};
    EXPECT_EQ(SBR_FrameView(nullptr, Lo, Hi, Dir, Up, 0), SBR_ERROR_NULL_POINTER);
    EXPECT_EQ(SBR_FrameView(&V, Hi, Lo, Dir, Up, 0), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(SBR_FrameView(&V, Lo, {1, NAN, 1}, Dir, Up, 0), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(SBR_FrameView(&V, Lo, Hi, {0, 0, 0}, Up, 0), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(SBR_FrameView(&V, Lo, Hi, {0, 2, 0}, Up, 0), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_NE(std::string(SBR_GetLastError()).find("parallel"), std::string::npos) << SBR_GetLastError();
    EXPECT_EQ(SBR_FrameView(&V, Lo, Hi, Dir, Up, 1.5), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(SBR_FrameView(&V, Lo, Hi, Dir, Up, -1), SBR_ERROR_INVALID_ARGUMENT);
    sbr_view_data Z{};
    EXPECT_EQ(SBR_FrameView(&Z, Lo, Hi, Dir, Up, 0), SBR_ERROR_INVALID_ARGUMENT);
    V.FovY = 4;
    EXPECT_EQ(SBR_FrameView(&V, Lo, Hi, Dir, Up, 0), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(V.Position.X, 0); // unchanged on failure
    V.FovY = 0;
    // A box of zero size is framed from one unit away.
    ASSERT_EQ(SBR_FrameView(&V, Hi, Hi, Dir, Up, 0), SBR_OK);
    EXPECT_NEAR(V.Position.Z, 2, 1e-12);
}

#if defined(SABRE_CLI)
// `sabre render` without --camera frames the scene from --view (and prints the camera it used):
// the printed camera, rendered in process, fills 60% of the image; --camera still wins.
std::string RunCli(const std::string& Args, int& Code)
{
    const std::string Out = sbr_test::OutputFile("frame_cli.out");
    Code = std::system(("'" SABRE_CLI "' " + Args + " >'" + Out + "' 2>&1").c_str());
    std::ifstream In(Out);
    return std::string(std::istreambuf_iterator<char>(In), std::istreambuf_iterator<char>());
}

bool ParseCamera(const std::string& Text, double C[9])
{
    const size_t At = Text.find("camera: ");
    return At != std::string::npos && std::sscanf(Text.c_str() + At, "camera: %lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf",
                                                  &C[0], &C[1], &C[2], &C[3], &C[4], &C[5], &C[6], &C[7], &C[8]) == 9;
}

TEST(FrameCli, DefaultCameraFramesTheScene)
{
    // An off-origin, z-up slab: wide in x and y, thin in z.
    SceneHandle S(FromVoxels(6, BoxVoxels({{10, 20, 40}, {50, 44, 44}}), {30, 40, -5}, 0.25));
    ASSERT_NE(S.S, nullptr);
    const std::string Svo = sbr_test::OutputFile("frame_cli.svo"), Png = sbr_test::OutputFile("frame_cli.png");
    ASSERT_EQ(SBR_SaveScene(S.S, Svo.c_str(), nullptr), SBR_OK) << SBR_GetLastError();
    sbr_occupied_bounds B{};
    ASSERT_EQ(SBR_GetOccupiedBounds(S.S, &B), SBR_OK);
    struct Case
    {
        std::string Args;
        sbr_dvec3 Dir;
    };
    const Case Cases[] = {
        {"", {-0.5, -0.5, -0.71}},          {"--view front", {0, 0, -1}}, {"--view back", {0, 0, 1}},
        {"--view left", {1, 0, 0}},         {"--view right", {-1, 0, 0}}, {"--view top", {0, -1, 0}},
        {"--view top --up z", {0, 0, -1}},  {"--up z", {-0.5, 0.71, -0.5}},
        {"--view front --up z", {0, 1, 0}},
    };
    for (const Case& C : Cases)
    {
        SCOPED_TRACE(C.Args);
        int Code = 0;
        const std::string Text = RunCli("render '" + Svo + "' '" + Png + "' --cpu --size 96x64 " + C.Args, Code);
        ASSERT_EQ(Code, 0) << Text;
        double Cam[9];
        ASSERT_TRUE(ParseCamera(Text, Cam)) << Text;
        sbr_view_data V{};
        V.Width = 96;
        V.Height = 64;
        ASSERT_EQ(SBR_LookAt(&V, {Cam[0], Cam[1], Cam[2]}, {Cam[3], Cam[4], Cam[5]}, {Cam[6], Cam[7], Cam[8]}), SBR_OK);
        const double L = std::sqrt(C.Dir.X * C.Dir.X + C.Dir.Y * C.Dir.Y + C.Dir.Z * C.Dir.Z);
        EXPECT_NEAR(V.Forward.X, C.Dir.X / L, 1e-6);
        EXPECT_NEAR(V.Forward.Y, C.Dir.Y / L, 1e-6);
        EXPECT_NEAR(V.Forward.Z, C.Dir.Z / L, 1e-6);
        sbr_render_options O{};
        O.Shading = SBR_SHADING_DEPTH;
        std::vector<uint8_t> Rgba(96 * 64 * 4);
        std::vector<float> Depth(96 * 64);
        ASSERT_EQ(SBR_RenderImageCPU(S.S, &V, &O, Rgba.data(), Depth.data(), nullptr), SBR_OK);
        PixelBox Hit;
        for (uint32_t Y = 0; Y < 64; ++Y)
            for (uint32_t X = 0; X < 96; ++X)
                if (std::isfinite(Depth[Y * 96 + X])) Hit.Add(X, Y);
        ASSERT_LE(Hit.X0, Hit.X1) << "nothing drawn";
        EXPECT_GT(Hit.X0, 0);
        EXPECT_GT(Hit.Y0, 0);
        EXPECT_LT(Hit.X1, 95);
        EXPECT_LT(Hit.Y1, 63);
        EXPECT_GE(std::max((Hit.X1 - Hit.X0 + 1) / 96, (Hit.Y1 - Hit.Y0 + 1) / 64), 0.6);
    }
    // An explicit camera wins, and is printed back.
    int Code = 0;
    const std::string Text = RunCli("render '" + Svo + "' '" + Png + "' --cpu --size 32x32 --view top --camera 1,2,3,4,5,6", Code);
    ASSERT_EQ(Code, 0) << Text;
    double Cam[9];
    ASSERT_TRUE(ParseCamera(Text, Cam)) << Text;
    EXPECT_DOUBLE_EQ(Cam[0], 1);
    EXPECT_DOUBLE_EQ(Cam[1], 2);
    EXPECT_DOUBLE_EQ(Cam[2], 3);
    const double K = 1 / std::sqrt(27.0);
    EXPECT_NEAR(Cam[3] - Cam[0], 3 * K, 1e-6);
    EXPECT_NEAR(Cam[4] - Cam[1], 3 * K, 1e-6);
    // A bad view is refused.
    RunCli("render '" + Svo + "' '" + Png + "' --view sideways", Code);
    EXPECT_NE(Code, 0);
}
#endif

} // namespace
