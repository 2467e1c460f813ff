// The viewer (apps/viewer, sabre_viewer) driven by scripts in a real window under Xvfb, on Mesa's
// llvmpipe: its screenshots against the CPU ray caster rendering the same scene, camera and edits
// (built here independently through the public API), and its saved scene against the same edits
// applied here voxel by voxel. Also the failure paths: files that do not load, no display, an
// OpenGL below 4.5, a bad script. Each test starts its own Xvfb (-displayfd picks a free display).
#include <sabre/sabre.h>

#include <gtest/gtest.h>
#include <stb_image.h>

#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <fcntl.h>
#include <poll.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#ifndef SABRE_VIEWER
#error "SABRE_VIEWER (the sabre_viewer executable) must be defined"
#endif

namespace {

const std::string kOut = std::string(SABRE_VIEWER_TEST_OUT) + "/";
constexpr uint32_t kW = 320, kH = 240;

// An Xvfb server for one test.
struct Xvfb
{
    pid_t Pid = -1;
    std::string Display;
    ~Xvfb() { Stop(); }
    void Stop()
    {
        if (Pid > 0)
        {
            ::kill(Pid, SIGTERM);
            ::waitpid(Pid, nullptr, 0);
            Pid = -1;
        }
    }
    bool Start(std::string& Why)
    {
        int Fd[2];
        if (::pipe(Fd) != 0) return Why = "pipe failed", false;
        Pid = ::fork();
        if (Pid == 0)
        {
            ::close(Fd[0]);
            const std::string FdText = std::to_string(Fd[1]);
            const int Null = ::open("/dev/null", O_WRONLY);
            if (Null >= 0)
            {
                ::dup2(Null, 1);
                ::dup2(Null, 2);
            }
            ::execlp("Xvfb", "Xvfb", "-displayfd", FdText.c_str(), "-screen", "0", "640x480x24", "-nolisten", "tcp",
                     static_cast<char*>(nullptr));
            ::_exit(127);
        }
        ::close(Fd[1]);
        std::string Number;
        pollfd P{Fd[0], POLLIN, 0};
        while (::poll(&P, 1, 20000) > 0)
        {
            char C = 0;
            if (::read(Fd[0], &C, 1) != 1 || C == '\n') break;
            Number += C;
        }
        ::close(Fd[0]);
        if (Number.empty())
        {
            Stop();
            return Why = "Xvfb did not start (install xvfb: ./scripts/deps.sh)", false;
        }
        Display = ":" + Number;
        return true;
    }
};

struct RunResult
{
    int Code = -1;
    std::string Output; // stdout and stderr
};

// Runs sabre_viewer with Args and the environment changes Env ("NAME=value", or "NAME" to unset).
RunResult RunViewer(const std::vector<std::string>& Args, const std::vector<std::string>& Env, const std::string& Log)
{
    RunResult R;
    const pid_t Pid = ::fork();
    if (Pid == 0)
    {
        for (const std::string& E : Env)
        {
            const size_t Eq = E.find('=');
            if (Eq == std::string::npos) ::unsetenv(E.c_str());
            else ::setenv(E.substr(0, Eq).c_str(), E.substr(Eq + 1).c_str(), 1);
        }
        const int Fd = ::open(Log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (Fd >= 0)
        {
            ::dup2(Fd, 1);
            ::dup2(Fd, 2);
        }
        std::vector<char*> Argv{const_cast<char*>(SABRE_VIEWER)};
        for (const std::string& A : Args) Argv.push_back(const_cast<char*>(A.c_str()));
        Argv.push_back(nullptr);
        ::execv(SABRE_VIEWER, Argv.data());
        ::_exit(127);
    }
    // At most two minutes (llvmpipe compiles the kernel on the first frame).
    int Status = 0;
    for (int I = 0; I < 1200; ++I)
    {
        const pid_t W = ::waitpid(Pid, &Status, WNOHANG);
        if (W == Pid) break;
        ::usleep(100000);
        if (I == 1199)
        {
            ::kill(Pid, SIGKILL);
            ::waitpid(Pid, &Status, 0);
        }
    }
    R.Code = WIFEXITED(Status) ? WEXITSTATUS(Status) : 128 + (WIFSIGNALED(Status) ? WTERMSIG(Status) : 0);
    std::ifstream In(Log);
    std::stringstream S;
    S << In.rdbuf();
    R.Output = S.str();
    return R;
}

// Runs Script at kW x kH under a fresh Xvfb; Args go before the script's options.
RunResult RunScript(const std::string& Name, const std::string& Script, std::vector<std::string> Env = {},
                    std::vector<std::string> Args = {})
{
    const std::string Path = kOut + Name + ".txt";
    std::ofstream(Path) << Script;
    Xvfb X;
    std::string Why;
    if (!X.Start(Why))
    {
        ADD_FAILURE() << Why;
        return {};
    }
    Env.push_back("DISPLAY=" + X.Display);
    Env.push_back("LIBGL_ALWAYS_SOFTWARE=1");
    Env.push_back("WAYLAND_DISPLAY");
    for (const std::string& A : {std::string("--size"), std::to_string(kW) + "x" + std::to_string(kH),
                                 std::string("--script"), Path})
        Args.push_back(A);
    return RunViewer(Args, Env, kOut + Name + ".log");
}

// ---- the reference: the same scene and edits through the public API --------------------------

struct SceneFree
{
    void operator()(sbr_svo* S) const { SBR_DestroyScene(S); }
};
using Scene = std::unique_ptr<sbr_svo, SceneFree>;
// The out-parameter of a creating call, owned by a Scene once the call's expression ends:
// SBR_LoadScene(Path, nullptr, Into(S)).
struct Into
{
    Scene& To;
    sbr_svo* Raw = nullptr;
    explicit Into(Scene& S) : To(S) {}
    ~Into() { To.reset(Raw); }
    operator sbr_svo**() { return &Raw; }
};

// The viewer's sphere (README, Viewer): solid, radius 0.45 of the unit cube, coloured by position;
// with Channel, that user channel too, sampled by Sampler.
void BuildSphere(uint32_t Depth, Scene& Out, const sbr_channel_desc* Channel = nullptr,
                 const sbr_value_sampler* Sampler = nullptr)
{
    const double N = std::ldexp(1.0, int(Depth));
    sbr_sphere_params P{};
    P.Centre = {N / 2, N / 2, N / 2};
    P.Radius = 0.45 * N;
    sbr_scene_desc D{};
    D.MaxDepth = Depth;
    D.Shape = SBR_SolidSphereSampler(&P);
    D.Colour = SBR_SphereColourSampler(&P);
    D.Normal = SBR_SphereNormalSampler(&P);
    D.Channels = Channel;
    D.ChannelCount = Channel ? 1 : 0;
    D.ChannelSamplers = Sampler;
    ASSERT_EQ(SBR_CreateScene(&D, Into(Out)), SBR_OK) << SBR_GetLastError();
}

void Copy(const sbr_svo* From, Scene& To)
{
    size_t Size = 0;
    ASSERT_EQ(SBR_SaveSceneToMemory(From, nullptr, 0, &Size), SBR_OK);
    std::vector<uint8_t> Bytes(Size);
    ASSERT_EQ(SBR_SaveSceneToMemory(From, Bytes.data(), Size, &Size), SBR_OK);
    ASSERT_EQ(SBR_LoadSceneFromMemory(Bytes.data(), Size, nullptr, Into(To)), SBR_OK) << SBR_GetLastError();
}

struct Cam
{
    sbr_dvec3 Eye, Target;
    sbr_view_data View() const
    {
        sbr_view_data V{};
        V.Width = kW;
        V.Height = kH;
        V.FovY = 60 * 3.14159265358979323846 / 180;
        EXPECT_EQ(SBR_LookAt(&V, Eye, Target, {0, 1, 0}), SBR_OK);
        return V;
    }
};

// The ray through the centre of pixel (X, Y): SBR_LookAt's documented formula.
sbr_dvec3 PixelRay(const sbr_view_data& V, int X, int Y)
{
    const double T = std::tan(V.FovY / 2);
    const double Sx = (2.0 * (X + 0.5) / V.Width - 1.0) * T * V.Width / V.Height;
    const double Sy = (1.0 - 2.0 * (Y + 0.5) / V.Height) * T;
    return {V.Forward.X + Sx * V.Right.X + Sy * V.Up.X, V.Forward.Y + Sx * V.Right.Y + Sy * V.Up.Y,
            V.Forward.Z + Sx * V.Right.Z + Sy * V.Up.Z};
}

sbr_ivec3 Pick(const sbr_svo* S, const sbr_view_data& V, int X, int Y, bool Free)
{
    uint32_t Found = 0;
    sbr_ivec3 Out{-1, -1, -1};
    const sbr_dvec3 D = PixelRay(V, X, Y);
    EXPECT_EQ(Free ? SBR_GetNearestFreeSlot(S, V.Position, D, &Found, &Out)
                   : SBR_GetNearestLeafSlot(S, V.Position, D, &Found, &Out),
              SBR_OK);
    EXPECT_EQ(Found, 1u) << "pixel " << X << "," << Y << " hits nothing";
    return Out;
}

std::vector<uint8_t> RenderCpu(const sbr_svo* S, const sbr_view_data& V)
{
    std::vector<uint8_t> Px(size_t(kW) * kH * 4);
    sbr_render_options O{};
    EXPECT_EQ(SBR_RenderImageCPU(S, &V, &O, Px.data(), nullptr, nullptr), SBR_OK) << SBR_GetLastError();
    return Px;
}

std::vector<uint8_t> ReadPng(const std::string& Path)
{
    int W = 0, H = 0, C = 0;
    stbi_uc* P = stbi_load(Path.c_str(), &W, &H, &C, 4);
    if (!P)
    {
        ADD_FAILURE() << Path << ": cannot read the screenshot";
        return {};
    }
    EXPECT_EQ(uint32_t(W), kW);
    EXPECT_EQ(uint32_t(H), kH);
    std::vector<uint8_t> Out(P, P + size_t(W) * H * 4);
    stbi_image_free(P);
    return Out;
}

// Pixels whose colour differs by more than Threshold in some channel.
size_t Differing(const std::vector<uint8_t>& A, const std::vector<uint8_t>& B, int Threshold = 24)
{
    if (A.size() != B.size()) return SIZE_MAX;
    size_t N = 0;
    for (size_t I = 0; I < A.size(); I += 4)
        for (int C = 0; C < 3; ++C)
            if (std::abs(int(A[I + C]) - int(B[I + C])) > Threshold)
            {
                ++N;
                break;
            }
    return N;
}

// The screenshot agrees with the CPU reference on all but 0.5% of the pixels (the GPU traverses in
// float: rays through voxel edges may go the other way), and the reference has the edits in it.
void ExpectScreenshot(const std::string& Name, const sbr_svo* Reference, const sbr_view_data& V)
{
    const std::vector<uint8_t> Shot = ReadPng(kOut + Name), Ref = RenderCpu(Reference, V);
    if (Shot.empty()) return;
    const size_t Bad = Differing(Shot, Ref);
    EXPECT_LE(Bad, size_t(kW) * kH / 200) << Name << ": " << Bad << " pixels differ from the CPU ray caster";
    if (Bad > size_t(kW) * kH / 200) SBR_WritePNG((kOut + "ref_" + Name).c_str(), Ref.data(), kW, kH);
}

void ExpectSameVoxels(const sbr_svo* A, const sbr_svo* B)
{
    sbr_scene_info Ia{}, Ib{};
    ASSERT_EQ(SBR_GetSceneInfo(A, &Ia), SBR_OK);
    ASSERT_EQ(SBR_GetSceneInfo(B, &Ib), SBR_OK);
    ASSERT_EQ(Ia.MaxDepth, Ib.MaxDepth);
    const int32_t N = int32_t(1) << Ia.MaxDepth;
    uint64_t Wrong = 0;
    for (int32_t Z = 0; Z < N; ++Z)
        for (int32_t Y = 0; Y < N; ++Y)
            for (int32_t X = 0; X < N; ++X)
            {
                sbr_voxel_info Va{}, Vb{};
                ASSERT_EQ(SBR_QueryVoxel(A, {X, Y, Z}, &Va), SBR_OK);
                ASSERT_EQ(SBR_QueryVoxel(B, {X, Y, Z}, &Vb), SBR_OK);
                const bool Same = Va.Occupied == Vb.Occupied &&
                                  (!Va.Occupied || (Va.Colour == Vb.Colour && std::fabs(Va.Normal.X - Vb.Normal.X) < 1e-3f &&
                                                    std::fabs(Va.Normal.Y - Vb.Normal.Y) < 1e-3f &&
                                                    std::fabs(Va.Normal.Z - Vb.Normal.Z) < 1e-3f));
                if (!Same && Wrong++ < 5)
                    ADD_FAILURE() << "voxel " << X << "," << Y << "," << Z << ": occupied " << Va.Occupied << " vs "
                                  << Vb.Occupied << ", colour " << std::hex << Va.Colour << " vs " << Vb.Colour << std::dec;
            }
    EXPECT_EQ(Wrong, 0u);
}

sbr_voxel_info Query(const sbr_svo* S, sbr_ivec3 V)
{
    sbr_voxel_info I{};
    EXPECT_EQ(SBR_QueryVoxel(S, V, &I), SBR_OK);
    return I;
}

sbr_brush Brush(sbr_brush_op Op, sbr_ivec3 At, double Radius, uint32_t Colour)
{
    sbr_brush B{};
    B.Shape = SBR_BRUSH_SPHERE;
    B.Op = Op;
    B.Centre = {At.X + 0.5, At.Y + 0.5, At.Z + 0.5};
    B.Radius = Radius;
    B.Colour = Colour;
    return B;
}

TEST(Viewer, ScriptedEditsMatchCpuReferenceAndScene)
{
    const RunResult R = RunScript("edits", R"(# the sphere, a camera move, edits at screen positions and voxels, undo
scene sphere 7
camera 1.25 0.95 -0.45 0.5 0.5 0.5
ui off
screenshot )" + kOut + R"(edits_0.png
move 0.05 -0.1 0.1
wait 1
screenshot )" + kOut + R"(edits_1.png
colour 255 128 0
mode remove
size 9
brush 160 120
place 110 90
place voxel 5 60 5
destroy 215 150
screenshot )" + kOut + R"(edits_2.png
mode paint
colour 0 0 255
size 7
brush 130 160
screenshot )" + kOut + R"(edits_3.png
undo
screenshot )" + kOut + R"(edits_4.png
save )" + kOut + R"(edits_final.svo
)");
    ASSERT_EQ(R.Code, 0) << R.Output;

    Scene Ref;
    BuildSphere(7, Ref);
    Cam C{{1.25, 0.95, -0.45}, {0.5, 0.5, 0.5}};
    ExpectScreenshot("edits_0.png", Ref.get(), C.View());
    C.Eye = {C.Eye.X + 0.05, C.Eye.Y - 0.1, C.Eye.Z + 0.1};
    C.Target = {C.Target.X + 0.05, C.Target.Y - 0.1, C.Target.Z + 0.1};
    const sbr_view_data V = C.View();
    const std::vector<uint8_t> Before = RenderCpu(Ref.get(), V);
    ExpectScreenshot("edits_1.png", Ref.get(), V);

    // The same edits: picks by the documented pixel rays, then the public edit calls.
    // The script's colours are sRGB; the scene stores them linear (IEC 61966-2-1: sRGB 128 is
    // linear 0.2159).
    const float Half = float(std::pow((128 / 255.0 + 0.055) / 1.055, 2.4));
    const uint32_t Red = SBR_PackColour({1, Half, 0}), Blue = SBR_PackColour({0, 0, 1});
    const sbr_ivec3 Carve = Pick(Ref.get(), V, 160, 120, false);
    sbr_brush B = Brush(SBR_BRUSH_REMOVE, Carve, 9, Red);
    ASSERT_EQ(SBR_ApplyBrush(Ref.get(), &B, nullptr), SBR_OK) << SBR_GetLastError();
    const sbr_ivec3 Placed = Pick(Ref.get(), V, 110, 90, true);
    sbr_voxel_attr A{};
    A.Colour = Red;
    ASSERT_EQ(SBR_InsertVoxel(Ref.get(), Placed, &A), SBR_OK);
    ASSERT_EQ(SBR_InsertVoxel(Ref.get(), {5, 60, 5}, &A), SBR_OK);
    const sbr_ivec3 Destroyed = Pick(Ref.get(), V, 215, 150, false);
    ASSERT_EQ(SBR_DeleteVoxel(Ref.get(), Destroyed), SBR_OK);
    ExpectScreenshot("edits_2.png", Ref.get(), V);
    const std::vector<uint8_t> Carved = RenderCpu(Ref.get(), V);
    EXPECT_GT(Differing(Before, Carved, 4), 200u) << "the edits should be visible";

    Scene Edited; // before the paint, which the script undoes
    Copy(Ref.get(), Edited);
    const sbr_ivec3 Painted = Pick(Ref.get(), V, 130, 160, false);
    B = Brush(SBR_BRUSH_PAINT, Painted, 7, Blue);
    ASSERT_EQ(SBR_ApplyBrush(Ref.get(), &B, nullptr), SBR_OK);
    ExpectScreenshot("edits_3.png", Ref.get(), V);
    EXPECT_GT(Differing(Carved, RenderCpu(Ref.get(), V)), 150u) << "the blue paint should be visible";
    ExpectScreenshot("edits_4.png", Edited.get(), V);

    // The saved scene: the edits where the script put them, the paint undone, nothing else changed.
    Scene Saved;
    ASSERT_EQ(SBR_LoadScene((kOut + "edits_final.svo").c_str(), nullptr, Into(Saved)), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(Query(Saved.get(), Placed).Occupied, 1u);
    EXPECT_EQ(Query(Saved.get(), Placed).Colour, Red);
    EXPECT_EQ(Query(Saved.get(), {5, 60, 5}).Occupied, 1u);
    EXPECT_EQ(Query(Saved.get(), Destroyed).Occupied, 0u);
    EXPECT_EQ(Query(Saved.get(), Carve).Occupied, 0u);
    EXPECT_NE(Query(Saved.get(), Painted).Colour, Blue);
    ExpectSameVoxels(Saved.get(), Edited.get());
}

TEST(Viewer, UndoRestoresTheSceneExactly)
{
    // Every kind of edit, then as many undos: the scene is the sphere again, voxel for voxel.
    const RunResult R = RunScript("undo", R"(scene sphere 6
camera 1.25 0.95 -0.45 0.5 0.5 0.5
ui off
place 150 110
destroy 170 120
mode add
shape box
size 3
brush 140 100
mode remove
shape sphere
size 5
brush 175 125
mode paint
brush 160 140
undo 5
save )" + kOut + R"(undo_final.svo
)");
    ASSERT_EQ(R.Code, 0) << R.Output;
    EXPECT_NE(R.Output.find("undid place"), std::string::npos) << R.Output;
    Scene Ref, Saved;
    BuildSphere(6, Ref);
    ASSERT_EQ(SBR_LoadScene((kOut + "undo_final.svo").c_str(), nullptr, Into(Saved)), SBR_OK) << SBR_GetLastError();
    ExpectSameVoxels(Saved.get(), Ref.get());
}

TEST(Viewer, UndoAndRedoOfLargeBrushes)
{
    // Brushes up to the largest radius, undone (the sphere again, voxel for voxel) and redone
    // (the brushed scene again); a new edit then drops what could be redone.
    const RunResult R = RunScript("redo", R"(scene sphere 7
ui off
colour 20 200 90
mode add
size 32
brush voxel 30 90 64
mode remove
shape box
size 20
brush voxel 64 64 110
mode paint
shape sphere
size 27
brush voxel 80 40 40
save )" + kOut + R"(redo_brushed.svo
undo 3
save )" + kOut + R"(redo_undone.svo
redo 3
save )" + kOut + R"(redo_redone.svo
undo
place voxel 1 1 1
redo
)");
    ASSERT_EQ(R.Code, 0) << R.Output;
    EXPECT_NE(R.Output.find("redid brush paint"), std::string::npos) << R.Output;
    EXPECT_NE(R.Output.find("nothing to redo"), std::string::npos) << R.Output;
    Scene Ref, Brushed, Undone, Redone;
    BuildSphere(7, Ref);
    ASSERT_EQ(SBR_LoadScene((kOut + "redo_brushed.svo").c_str(), nullptr, Into(Brushed)), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_LoadScene((kOut + "redo_undone.svo").c_str(), nullptr, Into(Undone)), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_LoadScene((kOut + "redo_redone.svo").c_str(), nullptr, Into(Redone)), SBR_OK) << SBR_GetLastError();
    EXPECT_FALSE(Query(Brushed.get(), {64, 64, 110}).Occupied) << "the remove brush took effect";
    ExpectSameVoxels(Undone.get(), Ref.get());
    ExpectSameVoxels(Redone.get(), Brushed.get());
}

TEST(Viewer, CopyAndPasteABox)
{
    // A box of the sphere copied, pasted (union, then replace hanging over the scene's edge),
    // then both pastes undone. Expected from voxel queries of the sphere itself.
    const RunResult R = RunScript("paste", R"(scene sphere 6
ui off
select 10 12 14 40 35 30
copy
paste 25 3 20 union
save )" + kOut + R"(paste_union.svo
paste 40 44 2 replace
save )" + kOut + R"(paste_replace.svo
undo 2
save )" + kOut + R"(paste_undone.svo
)");
    ASSERT_EQ(R.Code, 0) << R.Output;
    EXPECT_NE(R.Output.find("copied 31 x 24 x 17 voxels"), std::string::npos) << R.Output;
    EXPECT_NE(R.Output.find(", clipped"), std::string::npos) << R.Output;
    Scene Ref, Union, Replace, Undone;
    BuildSphere(6, Ref);
    ASSERT_EQ(SBR_LoadScene((kOut + "paste_union.svo").c_str(), nullptr, Into(Union)), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_LoadScene((kOut + "paste_replace.svo").c_str(), nullptr, Into(Replace)), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_LoadScene((kOut + "paste_undone.svo").c_str(), nullptr, Into(Undone)), SBR_OK) << SBR_GetLastError();
    const sbr_ivec3 Lo{10, 12, 14}, Size{31, 24, 17}, AtU{25, 3, 20}, AtR{40, 44, 2};
    auto InBox = [&](sbr_ivec3 V, sbr_ivec3 At) {
        return V.X >= At.X && V.Y >= At.Y && V.Z >= At.Z && V.X < At.X + Size.X && V.Y < At.Y + Size.Y && V.Z < At.Z + Size.Z;
    };
    auto Source = [&](sbr_ivec3 V, sbr_ivec3 At) { return Query(Ref.get(), {Lo.X + V.X - At.X, Lo.Y + V.Y - At.Y, Lo.Z + V.Z - At.Z}); };
    auto Same = [](const sbr_voxel_info& A, const sbr_voxel_info& B, bool Normals) {
        return A.Occupied == B.Occupied &&
               (!A.Occupied || (A.Colour == B.Colour && (!Normals || (std::fabs(A.Normal.X - B.Normal.X) < 1e-3f &&
                                                                      std::fabs(A.Normal.Y - B.Normal.Y) < 1e-3f &&
                                                                      std::fabs(A.Normal.Z - B.Normal.Z) < 1e-3f))));
    };
    uint64_t Wrong = 0;
    for (int32_t Z = 0; Z < 64; ++Z)
        for (int32_t Y = 0; Y < 64; ++Y)
            for (int32_t X = 0; X < 64; ++X)
            {
                const sbr_ivec3 V{X, Y, Z};
                // Union: the source's occupied voxels, the scene elsewhere.
                sbr_voxel_info WantU = Query(Ref.get(), V);
                if (InBox(V, AtU) && Source(V, AtU).Occupied) WantU = Source(V, AtU);
                const bool OkU = Same(Query(Union.get(), V), WantU, true);
                // Replace: the source's box exactly (normals too); outside it the union's scene,
                // whose normals next to removed voxels are derived again.
                const bool Inside = InBox(V, AtR);
                const sbr_voxel_info WantR = Inside ? Source(V, AtR) : Query(Union.get(), V);
                const bool OkR = Same(Query(Replace.get(), V), WantR, Inside);
                if ((!OkU || !OkR) && Wrong++ < 5) ADD_FAILURE() << "voxel " << X << "," << Y << "," << Z << (OkU ? " (replace)" : " (union)");
            }
    EXPECT_EQ(Wrong, 0u);
    ExpectSameVoxels(Undone.get(), Ref.get());
}

// ---- the palette panel's script commands on a scene with a "material" channel ------------------

// A material per 8-voxel cube of the sphere, entries 1..4.
void SampleMaterial(sbr_box B, const sbr_svo*, const void*, sbr_value* Out)
{
    Out->U8[0] = uint8_t(1 + (int(B.Min.X) / 8 + int(B.Min.Y) / 8 + int(B.Min.Z) / 8) % 4);
}

// The viewer's sphere with a "material" channel (u8, mode) and palette entries 1..4 set.
void BuildMaterialSphere(uint32_t Depth, Scene& Out)
{
    const sbr_channel_desc Material{"material", SBR_CHANNEL_U8, 1, SBR_REDUCE_MODE, {}};
    const sbr_value_sampler Sampler{SampleMaterial, nullptr};
    BuildSphere(Depth, Out, &Material, &Sampler);
    ASSERT_TRUE(Out);
    const sbr_palette_entry E[4] = {{{0.8f, 0.1f, 0.1f}, 1, 0, {0, 0, 0}, 0},
                                    {{0.1f, 0.7f, 0.2f}, 1, 0, {0, 0, 0}, 0},
                                    {{0.15f, 0.2f, 0.9f}, 1, 0, {0, 0, 0}, 0},
                                    {{0.9f, 0.8f, 0.3f}, 1, 0, {0.1f, 0.05f, 0.0f}, 0}};
    ASSERT_EQ(SBR_SetPalette(Out.get(), 1, 4, E), SBR_OK) << SBR_GetLastError();
}

// The share of pixels whose RGB bytes are equal.
double EqualShare(const std::vector<uint8_t>& A, const std::vector<uint8_t>& B)
{
    if (A.size() != B.size() || A.empty()) return 0;
    size_t N = 0;
    for (size_t I = 0; I < A.size(); I += 4) N += A[I] == B[I] && A[I + 1] == B[I + 1] && A[I + 2] == B[I + 2];
    return double(N) / double(A.size() / 4);
}

// The viewer's screenshot equals the CPU renderer's image on >= 99.9% of pixels.
void ExpectSameImage(const std::string& Name, const sbr_svo* Reference, const sbr_view_data& V)
{
    const std::vector<uint8_t> Shot = ReadPng(kOut + Name), Ref = RenderCpu(Reference, V);
    const double Share = EqualShare(Shot, Ref);
    std::printf("%s: %.6f of the pixels equal the CPU renderer's\n", Name.c_str(), Share);
    EXPECT_GE(Share, 0.999) << Name << ": " << Share << " of the pixels equal the CPU renderer's";
    if (Share < 0.999) SBR_WritePNG((kOut + "ref_" + Name).c_str(), Ref.data(), kW, kH);
}

sbr_palette_entry Entry(const sbr_svo* S, uint32_t I)
{
    sbr_palette_entry E{};
    EXPECT_EQ(SBR_GetPalette(S, I, 1, &E), SBR_OK);
    return E;
}

TEST(Viewer, PaletteCommandsPaintWithAMaterialAndReShade)
{
    // A material scene saved here; the script paints with material 7, sets entry 7's colour, adds
    // and places with material 9, then edits entry 9 (all its fields) and entry 2, which the build
    // used. Each screenshot equals the CPU renderer's image of the same scene and palette, the
    // palette updates send only the palette, and the saved scene holds the materials.
    Scene Start;
    BuildMaterialSphere(7, Start);
    const std::string In = kOut + "palette_in.svo";
    ASSERT_EQ(SBR_SaveScene(Start.get(), In.c_str(), nullptr), SBR_OK) << SBR_GetLastError();
    const RunResult R = RunScript("palette", "scene " + In + R"(
camera 1.25 0.95 -0.45 0.5 0.5 0.5
ui off
screenshot )" + kOut + R"(palette_0.png
colour 200 100 50
material 7
mode paint
size 10
brush 160 120
palette 7 255 40 200
screenshot )" + kOut + R"(palette_1.png
material 9
mode add
size 4
brush 110 90
place 215 150
palette 9 30 220 60 0.5 0.25 0.4 0.2 0
palette 2 250 250 250
screenshot )" + kOut + R"(palette_2.png
save )" + kOut + R"(palette_final.svo
)");
    ASSERT_EQ(R.Code, 0) << R.Output;
    for (const char* Want : {"palette entry 7 set: GPU upload 12288 bytes, 0 blocks",
                             "palette entry 9 set: GPU upload 12288 bytes, 0 blocks",
                             "palette entry 2 set: GPU upload 12288 bytes, 0 blocks"})
        EXPECT_NE(R.Output.find(Want), std::string::npos) << Want << "\n" << R.Output;

    // The same edits here: picks by the documented pixel rays, the brush values, the palette.
    Scene Ref;
    ASSERT_EQ(SBR_LoadScene(In.c_str(), nullptr, Into(Ref)), SBR_OK) << SBR_GetLastError();
    const Cam C{{1.25, 0.95, -0.45}, {0.5, 0.5, 0.5}};
    const sbr_view_data V = C.View();
    ExpectSameImage("palette_0.png", Ref.get(), V);
    const std::vector<uint8_t> Before = RenderCpu(Ref.get(), V);
    uint32_t Material = 0, Colour = 0;
    ASSERT_EQ(SBR_FindChannel(Ref.get(), "material", &Material), SBR_OK);
    ASSERT_EQ(SBR_FindChannel(Ref.get(), "colour", &Colour), SBR_OK);
    const uint32_t Paint = SBR_PackColour(SBR_ColourFromSRGB({float(200 / 255.0), float(100 / 255.0), float(50 / 255.0)}));
    auto Values = [&](uint8_t M, sbr_channel_value Out[2]) {
        Out[0] = sbr_channel_value{};
        Out[0].Channel = Material;
        Out[0].Value.U8[0] = M;
        Out[1] = sbr_channel_value{};
        Out[1].Channel = Colour;
        Out[1].Value.U32[0] = Paint;
    };
    auto SetAlbedo = [&](uint32_t I, float R8, float G8, float B8) {
        sbr_palette_entry E = Entry(Ref.get(), I);
        E.Albedo = SBR_ColourFromSRGB({float(R8 / 255.0), float(G8 / 255.0), float(B8 / 255.0)});
        return E;
    };
    sbr_channel_value Vals[2];
    Values(7, Vals);
    const sbr_ivec3 Painted = Pick(Ref.get(), V, 160, 120, false);
    sbr_brush B = Brush(SBR_BRUSH_PAINT, Painted, 10, Paint);
    B.Values = Vals;
    B.ValueCount = 2;
    ASSERT_EQ(SBR_ApplyBrush(Ref.get(), &B, nullptr), SBR_OK) << SBR_GetLastError();
    sbr_palette_entry E7 = SetAlbedo(7, 255, 40, 200);
    ASSERT_EQ(SBR_SetPalette(Ref.get(), 7, 1, &E7), SBR_OK);
    ExpectSameImage("palette_1.png", Ref.get(), V);
    const std::vector<uint8_t> AfterPaint = RenderCpu(Ref.get(), V);
    EXPECT_GT(Differing(Before, AfterPaint), 500u) << "the paint with material 7 should be visible";

    Values(9, Vals);
    const sbr_ivec3 Added = Pick(Ref.get(), V, 110, 90, true);
    B = Brush(SBR_BRUSH_ADD, Added, 4, Paint);
    B.Values = Vals;
    B.ValueCount = 2;
    ASSERT_EQ(SBR_ApplyBrush(Ref.get(), &B, nullptr), SBR_OK) << SBR_GetLastError();
    const sbr_ivec3 Placed = Pick(Ref.get(), V, 215, 150, true);
    ASSERT_EQ(SBR_InsertVoxelValues(Ref.get(), Placed, Vals, 2), SBR_OK) << SBR_GetLastError();
    sbr_palette_entry E9 = SetAlbedo(9, 30, 220, 60);
    E9.Roughness = 0.5f;
    E9.Metalness = 0.25f;
    E9.Emission = {0.4f, 0.2f, 0.0f};
    ASSERT_EQ(SBR_SetPalette(Ref.get(), 9, 1, &E9), SBR_OK);
    const sbr_palette_entry E2 = SetAlbedo(2, 250, 250, 250);
    ASSERT_EQ(SBR_SetPalette(Ref.get(), 2, 1, &E2), SBR_OK);
    ExpectSameImage("palette_2.png", Ref.get(), V);
    EXPECT_GT(Differing(AfterPaint, RenderCpu(Ref.get(), V)), 500u) << "entry 2's new colour should be visible";

    // The saved scene: the same voxels and materials, and the same palette.
    Scene Saved;
    ASSERT_EQ(SBR_LoadScene((kOut + "palette_final.svo").c_str(), nullptr, Into(Saved)), SBR_OK) << SBR_GetLastError();
    ExpectSameVoxels(Saved.get(), Ref.get());
    sbr_value Va[4], Vb[4];
    sbr_voxel_info Ia{}, Ib{};
    uint64_t Wrong = 0, Sevens = 0, Nines = 0;
    for (int32_t Z = 0; Z < 128; ++Z)
        for (int32_t Y = 0; Y < 128; ++Y)
            for (int32_t X = 0; X < 128; ++X)
            {
                ASSERT_EQ(SBR_QueryVoxelValues(Saved.get(), {X, Y, Z}, &Ia, Va, 4), SBR_OK);
                ASSERT_EQ(SBR_QueryVoxelValues(Ref.get(), {X, Y, Z}, &Ib, Vb, 4), SBR_OK);
                Wrong += Va[Material].U8[0] != Vb[Material].U8[0];
                Sevens += Ia.Occupied && Va[Material].U8[0] == 7;
                Nines += Ia.Occupied && Va[Material].U8[0] == 9;
            }
    EXPECT_EQ(Wrong, 0u);
    EXPECT_GT(Sevens, 100u);
    EXPECT_GT(Nines, 10u);
    EXPECT_EQ(SBR_QueryVoxelValues(Saved.get(), Placed, &Ia, Va, 4), SBR_OK);
    EXPECT_EQ(Va[Material].U8[0], 9);
    for (uint32_t I = 0; I < SBR_PALETTE_SIZE; ++I)
    {
        const sbr_palette_entry A = Entry(Saved.get(), I), Bp = Entry(Ref.get(), I);
        EXPECT_EQ(std::memcmp(&A, &Bp, sizeof A), 0) << "palette entry " << I;
    }

    // Refusals: a scene without a material channel, an entry out of range, a bad field.
    const RunResult NoMat = RunScript("palette_nomat", "scene sphere 4\nmaterial 3\n");
    EXPECT_EQ(NoMat.Code, 1) << NoMat.Output;
    EXPECT_NE(NoMat.Output.find("material: the scene has no material channel"), std::string::npos) << NoMat.Output;
    const RunResult Range = RunScript("palette_range", "scene " + In + "\npalette 256 1 2 3\n");
    EXPECT_EQ(Range.Code, 1) << Range.Output;
    EXPECT_NE(Range.Output.find("the entry must be a whole number in [0, 255]"), std::string::npos) << Range.Output;
    const RunResult Field = RunScript("palette_field", "scene " + In + "\npalette 3 1 2 3 1.5 0\n");
    EXPECT_EQ(Field.Code, 1) << Field.Output;
    EXPECT_NE(Field.Output.find("Roughness"), std::string::npos) << Field.Output;
}

// The viewer frames a loaded scene from the three-quarter view, `frame VIEW` from a side and
// `frame` (the F key) along the current direction: the screenshots match the CPU ray caster with
// SBR_FrameView's camera, and the sphere fills at least 60% of the window's width or height; with
// --up z the views and the camera's up follow the z axis.
TEST(Viewer, FramesTheScene)
{
    const RunResult R = RunScript("frame", "scene sphere 6\nui off\nwait 2\nscreenshot " + kOut +
                                               "frame_iso.png\nframe front\nwait 2\nscreenshot " + kOut +
                                               "frame_front.png\ncamera 3 0.5 0.5 2 0.5 0.5\nframe\nwait 2\nscreenshot " +
                                               kOut + "frame_along.png\n");
    ASSERT_EQ(R.Code, 0) << R.Output;
    // With --up z the model's up axis is +z and its front faces -y: the same views turn with it.
    const RunResult Z = RunScript("frame_zup", "scene sphere 6\nui off\nwait 2\nscreenshot " + kOut +
                                                   "frame_zup_iso.png\nframe front\nwait 2\nscreenshot " + kOut +
                                                   "frame_zup_front.png\n",
                                  {}, {"--up", "z"});
    ASSERT_EQ(Z.Code, 0) << Z.Output;
    Scene Ref;
    BuildSphere(6, Ref);
    sbr_occupied_bounds B{};
    ASSERT_EQ(SBR_GetOccupiedBounds(Ref.get(), &B), SBR_OK);
    const struct
    {
        const char* Shot;
        sbr_dvec3 Dir, Up;
    } kCases[] = {{"frame_iso.png", {-0.5, -0.5, -0.71}, {0, 1, 0}},
                  {"frame_front.png", {0, 0, -1}, {0, 1, 0}},
                  {"frame_along.png", {-1, 0, 0}, {0, 1, 0}},
                  {"frame_zup_iso.png", {-0.5, 0.71, -0.5}, {0, 0, 1}},
                  {"frame_zup_front.png", {0, 1, 0}, {0, 0, 1}}};
    for (const auto& C : kCases)
    {
        SCOPED_TRACE(C.Shot);
        sbr_view_data V{};
        V.Width = kW;
        V.Height = kH;
        V.FovY = 60 * 3.14159265358979323846 / 180;
        ASSERT_EQ(SBR_FrameView(&V, B.Min, B.Max, C.Dir, C.Up, 0), SBR_OK) << SBR_GetLastError();
        ExpectScreenshot(C.Shot, Ref.get(), V);
        std::vector<uint8_t> Px(size_t(kW) * kH * 4);
        std::vector<float> Depth(size_t(kW) * kH);
        ASSERT_EQ(SBR_RenderImageCPU(Ref.get(), &V, nullptr, Px.data(), Depth.data(), nullptr), SBR_OK);
        uint32_t X0 = kW, X1 = 0, Y0 = kH, Y1 = 0;
        for (uint32_t Y = 0; Y < kH; ++Y)
            for (uint32_t X = 0; X < kW; ++X)
                if (std::isfinite(Depth[size_t(Y) * kW + X]))
                {
                    X0 = std::min(X0, X), X1 = std::max(X1, X);
                    Y0 = std::min(Y0, Y), Y1 = std::max(Y1, Y);
                }
        ASSERT_LE(X0, X1);
        EXPECT_GE(std::max(double(X1 - X0 + 1) / kW, double(Y1 - Y0 + 1) / kH), 0.6);
    }
    const RunResult Bad = RunScript("frame_bad", "scene sphere 4\nframe sideways\n");
    EXPECT_EQ(Bad.Code, 1) << Bad.Output;
    EXPECT_NE(Bad.Output.find("frame: expected front"), std::string::npos) << Bad.Output;
}

TEST(Viewer, OpensTheBundledBunnyByDefault)
{
    const RunResult R = RunScript("bunny", "wait 1\nsave " + kOut + "bunny.svo\n");
    ASSERT_EQ(R.Code, 0) << R.Output;
    Scene Saved, Ref;
    ASSERT_EQ(SBR_LoadScene((kOut + "bunny.svo").c_str(), nullptr, Into(Saved)), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_ImportGLBFile(SABRE_VIEWER_BUNNY, 10, nullptr, Into(Ref)), SBR_OK) << SBR_GetLastError();
    sbr_scene_stats A{}, B{};
    SBR_GetSceneStats(Saved.get(), &A);
    SBR_GetSceneStats(Ref.get(), &B);
    EXPECT_EQ(A.Voxels, B.Voxels);
    EXPECT_EQ(A.Nodes, B.Nodes);
    EXPECT_GT(A.Voxels, 10000u);
}

TEST(Viewer, AScriptLineThatFailsToLoadFailsTheScript)
{
    const std::string Corrupt = kOut + "corrupt.glb", Svo = kOut + "corrupt.svo";
    std::ofstream(Corrupt) << "glTF this is not a binary glTF file";
    std::ofstream(Svo) << "not a scene";
    // Each bad file fails the script at its line (status 1, README) and nothing after it runs.
    int Run = 0;
    for (const std::string& Bad : {std::string("/no/such.glb"), kOut + "missing.glb", Corrupt, Svo, kOut + "notes.txt"})
    {
        const std::string Name = "badfile" + std::to_string(Run++), After = kOut + Name + ".svo";
        std::remove(After.c_str());
        const RunResult R = RunScript(Name, "scene sphere 4\n# a comment\nscene " + Bad + "\nsave " + After + "\n");
        EXPECT_EQ(R.Code, 1) << Bad << ":\n" << R.Output;
        EXPECT_NE(R.Output.find(Name + ".txt:3: scene " + Bad + ": "), std::string::npos) << R.Output;
        EXPECT_NE(R.Output.find(Bad), std::string::npos) << R.Output;
        EXPECT_FALSE(std::ifstream(After).good()) << "the script went on after " << Bad;
    }
    // depth fails the same way when the rebuild does.
    RunResult R = RunScript("baddepth", "scene sphere 4\ndepth 99\n");
    EXPECT_EQ(R.Code, 1) << R.Output;
    EXPECT_NE(R.Output.find("baddepth.txt:2: depth 99: "), std::string::npos) << R.Output;
    // A script whose lines all load exits 0 and saves the scene it loaded.
    Scene Good;
    BuildSphere(4, Good);
    ASSERT_EQ(SBR_SaveScene(Good.get(), (kOut + "good.svo").c_str(), nullptr), SBR_OK) << SBR_GetLastError();
    R = RunScript("goodfile", "scene sphere 5\nscene " + kOut + "good.svo\nsave " + kOut + "reloaded.svo\n");
    ASSERT_EQ(R.Code, 0) << R.Output;
    Scene Reloaded;
    ASSERT_EQ(SBR_LoadScene((kOut + "reloaded.svo").c_str(), nullptr, Into(Reloaded)), SBR_OK) << SBR_GetLastError();
    ExpectSameVoxels(Reloaded.get(), Good.get());
}

// The pixel at (X, Y) of an RGBA image kW wide.
const uint8_t* Px(const std::vector<uint8_t>& I, uint32_t X, uint32_t Y) { return &I[(size_t(Y) * kW + X) * 4]; }

TEST(Viewer, AMissingStartFileShowsItsErrorAndTheControlsStayInView)
{
    // The command-line scene is not a script line: the script runs on, without a scene.
    const std::string Shot = kOut + "missingstart.png";
    const RunResult R = RunScript("missingstart", "ui on\nwait 3\nscreenshot " + Shot + "\n", {}, {"/no/such.glb"});
    ASSERT_EQ(R.Code, 0) << R.Output;
    EXPECT_NE(R.Output.find("/no/such.glb"), std::string::npos) << R.Output;
    // The status line (printed as the overlay shows it) is no longer "loading ...".
    const size_t Last = R.Output.rfind("sabre_viewer: ");
    const size_t Loading = R.Output.rfind("sabre_viewer: loading");
    const size_t NoScene = R.Output.rfind("sabre_viewer: no scene loaded");
    ASSERT_NE(NoScene, std::string::npos) << R.Output;
    EXPECT_TRUE(Loading == std::string::npos || Loading < NoScene) << R.Output;
    EXPECT_LE(NoScene, Last);
    const std::vector<uint8_t> I = ReadPng(Shot);
    ASSERT_EQ(I.size(), size_t(kW) * kH * 4);
    // The overlay shows the error in its red (255, 110, 110).
    size_t Red = 0;
    for (size_t K = 0; K < I.size(); K += 4)
        Red += I[K] > 200 && I[K + 1] > 70 && I[K + 1] < 150 && I[K + 2] > 70 && I[K + 2] < 150;
    EXPECT_GT(Red, 20u);
    // With no scene the window is the clear colour wherever the overlay is not. The overlay,
    // however long its content, keeps within the window (10 pixels of margin on the right
    // and at the bottom), so its controls scroll inside it rather than leave the screen.
    const uint8_t* Clear = Px(I, kW - 1, kH - 1);
    size_t Covered = 0;
    for (uint32_t Y = 0; Y < kH; ++Y)
        for (uint32_t X = 0; X < kW; ++X)
            if ((X >= kW - 8 || Y >= kH - 8) && std::memcmp(Px(I, X, Y), Clear, 3) != 0) ++Covered;
    EXPECT_EQ(Covered, 0u);
    // And the overlay is there: its window's background covers the top left.
    EXPECT_NE(std::memcmp(Px(I, 20, 20), Clear, 3), 0);
}

// A .gltf in Dir/asset whose buffer lies in Dir, one level up: a triangle.
std::string GltfWithBufferOutside(const std::string& Dir)
{
    ::mkdir(Dir.c_str(), 0755);
    ::mkdir((Dir + "/asset").c_str(), 0755);
    const float P[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    std::ofstream(Dir + "/tri.bin", std::ios::binary).write(reinterpret_cast<const char*>(P), sizeof P);
    const std::string Gltf = Dir + "/asset/tri.gltf";
    std::ofstream(Gltf) << R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],)"
                           R"("meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],)"
                           R"("accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",)"
                           R"("min":[0,0,0],"max":[1,1,0]}],"bufferViews":[{"buffer":0,"byteLength":36}],)"
                           R"("buffers":[{"uri":"../tri.bin","byteLength":36}]})";
    return Gltf;
}

TEST(Viewer, AllowOutsideUrisReachesTheImport)
{
    const std::string Gltf = GltfWithBufferOutside(kOut + "outside");
    const std::string Saved = kOut + "outside.svo";
    std::remove(Saved.c_str());
    // Refused by default (the import's rule), the script fails at the line.
    RunResult R = RunScript("outside_refused", "scene " + Gltf + " 4\nsave " + Saved + "\n");
    EXPECT_EQ(R.Code, 1) << R.Output;
    EXPECT_NE(R.Output.find("outside"), std::string::npos) << R.Output;
    EXPECT_FALSE(std::ifstream(Saved).good());
    // Allowed, the viewer's scene is the one the API imports with AllowOutsideURIs.
    R = RunScript("outside_allowed", "scene " + Gltf + " 4\nsave " + Saved + "\n", {}, {"--allow-outside-uris"});
    ASSERT_EQ(R.Code, 0) << R.Output;
    sbr_import_options O{};
    O.AllowOutsideURIs = 1;
    Scene Ref, Got;
    ASSERT_EQ(SBR_ImportGLBFile(Gltf.c_str(), 4, &O, Into(Ref)), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_LoadScene(Saved.c_str(), nullptr, Into(Got)), SBR_OK) << SBR_GetLastError();
    sbr_scene_stats A{};
    SBR_GetSceneStats(Ref.get(), &A);
    EXPECT_GT(A.Voxels, 0u);
    ExpectSameVoxels(Got.get(), Ref.get());
}

TEST(Viewer, ExitAfterClosesTheWindow)
{
    Xvfb X;
    std::string Why;
    ASSERT_TRUE(X.Start(Why)) << Why;
    const RunResult R = RunViewer({"sphere", "--depth", "5", "--size", "320x240", "--exit-after", "5"},
                                  {"DISPLAY=" + X.Display, "LIBGL_ALWAYS_SOFTWARE=1", "WAYLAND_DISPLAY"},
                                  kOut + "exitafter.log");
    EXPECT_EQ(R.Code, 0) << R.Output;
    EXPECT_NE(R.Output.find("loading sphere at depth 5"), std::string::npos) << R.Output;
}

TEST(Viewer, NoDisplayIsAClearFailure)
{
    const RunResult R = RunViewer({"--exit-after", "1"}, {"DISPLAY", "WAYLAND_DISPLAY"}, kOut + "nodisplay.log");
    EXPECT_EQ(R.Code, 3) << R.Output;
    EXPECT_NE(R.Output.find("no display"), std::string::npos) << R.Output;
}

TEST(Viewer, OpenGLBelow45IsAClearFailure)
{
    // Mesa caps the context version it offers at the override.
    const RunResult R = RunScript("oldgl", "quit\n", {"MESA_GL_VERSION_OVERRIDE=3.3"});
    EXPECT_EQ(R.Code, 3) << R.Output;
    EXPECT_NE(R.Output.find("OpenGL 4.5"), std::string::npos) << R.Output;
}

TEST(Viewer, BadScriptsAreRefused)
{
    RunResult R = RunScript("badscript", "scene sphere 4\nteleport 1 2 3\n");
    EXPECT_EQ(R.Code, 1) << R.Output;
    EXPECT_NE(R.Output.find(":2: unknown command 'teleport'"), std::string::npos) << R.Output;
    R = RunScript("badfly", "scene sphere 4\nfly 1 2 3 4\n");
    EXPECT_EQ(R.Code, 1) << R.Output;
    EXPECT_NE(R.Output.find(":2: fly needs world mode (--world)"), std::string::npos) << R.Output;
    R = RunScript("badargs", "scene sphere 4\nmove 1 x 3\n");
    EXPECT_EQ(R.Code, 1) << R.Output;
    EXPECT_NE(R.Output.find("'x' is not a number"), std::string::npos) << R.Output;
}

// ---- world mode (--world): the streamed world, its edits kept in the store -----------------

struct WorldFree
{
    void operator()(sbr_world* W) const { SBR_DestroyWorld(W); }
};
using World = std::unique_ptr<sbr_world, WorldFree>;

// The camera the viewer gives a world: eye Eye (voxels), looking at Target, up +y, kW x kH, 60 degrees.
sbr_world_camera WorldCam(sbr_lvec3 Eye, sbr_dvec3 Offset, sbr_dvec3 ToTarget)
{
    sbr_world_camera C{};
    C.Eye.Voxel = Eye;
    C.Eye.Offset = Offset;
    EXPECT_EQ(SBR_LookAt(&C.View, {0, 0, 0}, ToTarget, {0, 1, 0}), SBR_OK);
    C.View.Width = kW;
    C.View.Height = kH;
    C.View.FovY = 60 * 3.14159265358979323846 / 180;
    return C;
}

// The viewer's world on Store as the viewer opens it (w8_terrain, 512-voxel tiles, one layer, its
// start camera), settled for Camera.
void OpenStore(const std::string& Store, double ViewDistance, const sbr_world_camera& Camera, World& Out)
{
    sbr_world_desc D{};
    D.Generator = SBR_W8TerrainGenerator();
    D.TileLayers = 1;
    D.ViewDistance = ViewDistance;
    D.StoreFolder = Store.c_str();
    D.Camera = WorldCam({0, 200, 0}, {0.5, 0, 0.5}, {100, -35, 20});
    sbr_world* W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    Out.reset(W);
    ASSERT_EQ(SBR_SettleWorld(W, &Camera), SBR_OK) << SBR_GetLastError();
}

// The last "destroyed voxel X Y Z" the viewer printed.
bool LastDestroyed(const std::string& Output, sbr_lvec3& V)
{
    const size_t At = Output.rfind("destroyed voxel ");
    long long X = 0, Y = 0, Z = 0;
    if (At == std::string::npos || std::sscanf(Output.c_str() + At, "destroyed voxel %lld %lld %lld", &X, &Y, &Z) != 3)
        return false;
    V = {X, Y, Z};
    return true;
}

TEST(Viewer, WorldEditsSurviveARestart)
{
    // Run 1 flies, carves with a brush, destroys and places voxels (by voxel and at a pixel) and
    // quits; run 2 opens the same store. The store, opened here through the API, holds the
    // terrain (SBR_W8TerrainHeight) with exactly those edits.
    const std::string Store = kOut + "world_store";
    std::error_code Ec;
    std::filesystem::remove_all(Store, Ec);
    const int64_t Bx = 300, Bz = 70, By = SBR_W8TerrainHeight(Bx, Bz) - 1; // the brush: a surface voxel
    const int64_t Dx = 320, Dz = 40, Dy = SBR_W8TerrainHeight(Dx, Dz) - 1; // destroyed: a surface voxel
    const int64_t Px = 280, Pz = 90, Py = SBR_W8TerrainHeight(Px, Pz);     // placed: on the surface
    auto Line = [](const char* Cmd, int64_t X, int64_t Y, int64_t Z) {
        return std::string(Cmd) + " " + std::to_string(X) + " " + std::to_string(Y) + " " + std::to_string(Z) + "\n";
    };
    const std::string Look = "camera 256.5 200 64.5 306.5 100 74.5\n"; // down onto the edits
    const RunResult R1 = RunScript("world_run1", "ui off\ncamera 0.5 200 0.5 100.5 165 20.5\nsettle\nfly 256 0 64 8\n" + Look +
                                                     "settle\nmode remove\nshape sphere\nsize 4.5\n" +
                                                     Line("brush voxel", Bx, By, Bz) + Line("destroy voxel", Dx, Dy, Dz) +
                                                     "colour 255 0 0\n" + Line("place voxel", Px, Py, Pz) +
                                                     "destroy 160 120\nscreenshot " + kOut + "world_run1.png\nquit\n",
                                   {}, {"--world", Store, "--view-distance", "384"});
    ASSERT_EQ(R1.Code, 0) << R1.Output;
    sbr_lvec3 Picked{};
    ASSERT_TRUE(LastDestroyed(R1.Output, Picked)) << R1.Output;
    EXPECT_NE(R1.Output.find("saved 1 edited tiles"), std::string::npos) << R1.Output;
    const RunResult R2 = RunScript("world_run2", "ui off\n" + Look + "settle\nscreenshot " + kOut + "world_run2.png\nquit\n", {},
                                   {"--world", Store, "--view-distance", "384"});
    ASSERT_EQ(R2.Code, 0) << R2.Output;

    const sbr_world_camera Cam = WorldCam({256, 200, 64}, {0.5, 0, 0.5}, {50, -100, 10});
    World W;
    OpenStore(Store, 384, Cam, W);
    auto Occupied = [&](int64_t X, int64_t Y, int64_t Z) {
        sbr_voxel_info I{};
        EXPECT_EQ(SBR_WorldQueryVoxel(W.get(), {X, Y, Z}, &I), SBR_OK) << SBR_GetLastError();
        return I;
    };
    // The pixel's voxel was ground and is gone.
    EXPECT_LT(Picked.Y, SBR_W8TerrainHeight(Picked.X, Picked.Z)) << "the pick at the centre pixel missed the ground";
    EXPECT_EQ(Occupied(Picked.X, Picked.Y, Picked.Z).Occupied, 0u);
    EXPECT_EQ(Occupied(Dx, Dy, Dz).Occupied, 0u);
    const sbr_voxel_info Placed = Occupied(Px, Py, Pz);
    EXPECT_EQ(Placed.Occupied, 1u);
    EXPECT_EQ(Placed.Colour, SBR_PackColour({1, 0, 0}));
    // Around the brush: the terrain less the voxels whose centres lie within 4.5 voxels of its
    // centre (and the picked voxel, which may lie there too).
    uint64_t Wrong = 0, Carved = 0;
    for (int64_t Z = Bz - 8; Z <= Bz + 8; ++Z)
        for (int64_t X = Bx - 8; X <= Bx + 8; ++X)
            for (int64_t Y = By - 8; Y <= By + 8; ++Y)
            {
                const int64_t Ex = X - Bx, Ey = Y - By, Ez = Z - Bz;
                const bool InBrush = Ex * Ex + Ey * Ey + Ez * Ez <= 20; // (4.5)^2 = 20.25
                const bool IsPicked = X == Picked.X && Y == Picked.Y && Z == Picked.Z;
                const bool Want = Y >= 0 && Y < SBR_W8TerrainHeight(X, Z) && !InBrush && !IsPicked;
                Carved += InBrush && Y < SBR_W8TerrainHeight(X, Z);
                const bool Got = Occupied(X, Y, Z).Occupied != 0;
                if (Got != Want && Wrong++ < 5)
                    ADD_FAILURE() << "voxel " << X << " " << Y << " " << Z << ": occupied " << Got << ", expected " << Want;
            }
    EXPECT_EQ(Wrong, 0u);
    EXPECT_GT(Carved, 100u);

    // Run 2's frame is the reopened world's frame for the same camera (both settled), and shows
    // the carve: it differs from the uncarved terrain's frame.
    std::vector<uint8_t> Ref(size_t(kW) * kH * 4), Plain(Ref.size());
    sbr_render_options O{};
    ASSERT_EQ(SBR_RenderWorldCPU(W.get(), &Cam, &O, Ref.data(), nullptr, nullptr), SBR_OK) << SBR_GetLastError();
    const std::vector<uint8_t> Shot = ReadPng(kOut + "world_run2.png");
    const size_t Bad = Differing(Shot, Ref);
    EXPECT_LE(Bad, size_t(kW) * kH / 100) << Bad << " pixels differ from the world's CPU frame";
    if (Bad > size_t(kW) * kH / 100) SBR_WritePNG((kOut + "ref_world_run2.png").c_str(), Ref.data(), kW, kH);
    W.reset();
    {
        sbr_world_desc D{};
        D.Generator = SBR_W8TerrainGenerator();
        D.TileLayers = 1;
        D.ViewDistance = 384;
        D.Camera = Cam;
        sbr_world* P = nullptr;
        ASSERT_EQ(SBR_CreateWorld(&D, &P), SBR_OK) << SBR_GetLastError();
        World Pw(P);
        ASSERT_EQ(SBR_SettleWorld(P, &Cam), SBR_OK);
        ASSERT_EQ(SBR_RenderWorldCPU(P, &Cam, &O, Plain.data(), nullptr, nullptr), SBR_OK);
    }
    EXPECT_GT(Differing(Shot, Plain, 4), 20u) << "the carve should be visible in run 2's frame";
}

TEST(Viewer, WorldFlightFarOutEqualsTheFlightAtTheOrigin)
{
    // The W8 terrain repeats every 65536 voxels along x and z, so the same flight started at
    // x = 2^40 (a multiple of the period and of the tile size) must show the same frames as the
    // one from the origin: the camera's 64-bit anchor carries the whole voxels, its doubles only
    // the flight's last few hundred (the 1500-voxel flight moves whole voxels into the anchor).
    const std::string Store = kOut + "world_far_store";
    std::error_code Ec;
    std::filesystem::remove_all(Store, Ec);
    const RunResult R = RunScript("world_far", "ui off\ncamera 0.5 200 0.5 100.5 165 20.5\nfly 1500 0 0 6\nsettle\nscreenshot " +
                                                   kOut + "world_near.png\n"
                                                   "camera 1099511627776.5 200 0.5 1099511627876.5 165 20.5\n"
                                                   "fly 1500 0 0 6\nsettle\nscreenshot " + kOut + "world_far.png\nquit\n",
                                  {}, {"--world", Store, "--view-distance", "384"});
    ASSERT_EQ(R.Code, 0) << R.Output;
    const std::vector<uint8_t> Near = ReadPng(kOut + "world_near.png"), Far = ReadPng(kOut + "world_far.png");
    ASSERT_FALSE(Near.empty());
    const size_t Bad = Differing(Near, Far);
    EXPECT_LE(Bad, size_t(kW) * kH / 200) << Bad << " pixels differ between the flights at 0 and at 2^40";
    // And the frame is the terrain, not the sky: the sky's colour fills less than half of it.
    size_t Sky = 0;
    for (size_t I = 0; I < Far.size(); I += 4) Sky += Far[I] == Far[0] && Far[I + 1] == Far[1] && Far[I + 2] == Far[2];
    EXPECT_LT(Sky, size_t(kW) * kH / 2);
}

} // namespace
