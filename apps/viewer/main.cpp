// sabre_viewer: explore and edit Sabre scenes in a window (GLFW, OpenGL 4.5 core, Dear ImGui),
// drawn by the library's GPU renderer into the window's framebuffer; scriptable for tests and
// demos (--script). Uses only the public C API (include/sabre/sabre.h).
#include <sabre/sabre.h>

#include "edits.h"
#include "scene_loader.h"
#include "script.h"

#define GLFW_INCLUDE_NONE
#include <GL/glcorearb.h>
#include <GLFW/glfw3.h>
#include <CLI/CLI.hpp>
#include <imgui.h>
#include <imgui_stdlib.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <memory>
#include <string>
#include <vector>

namespace {

constexpr double kPi = 3.14159265358979323846;

// Exit codes.
constexpr int kExitFailure = 1; // a script that cannot be read or run, a failed call
constexpr int kExitUsage = 2;   // bad command line
constexpr int kExitNoGl = 3;    // no display, no OpenGL 4.5 core context, no compute shaders

// ---- the few GL calls the viewer makes itself (the library loads its own) ---------------------
struct Gl
{
    PFNGLVIEWPORTPROC Viewport = nullptr;
    PFNGLCLEARCOLORPROC ClearColor = nullptr;
    PFNGLCLEARPROC Clear = nullptr;
    PFNGLREADPIXELSPROC ReadPixels = nullptr;
    PFNGLPIXELSTOREIPROC PixelStorei = nullptr;
    PFNGLREADBUFFERPROC ReadBuffer = nullptr;
    PFNGLGETSTRINGPROC GetString = nullptr;
    bool Load()
    {
        Viewport = reinterpret_cast<PFNGLVIEWPORTPROC>(glfwGetProcAddress("glViewport"));
        ClearColor = reinterpret_cast<PFNGLCLEARCOLORPROC>(glfwGetProcAddress("glClearColor"));
        Clear = reinterpret_cast<PFNGLCLEARPROC>(glfwGetProcAddress("glClear"));
        ReadPixels = reinterpret_cast<PFNGLREADPIXELSPROC>(glfwGetProcAddress("glReadPixels"));
        PixelStorei = reinterpret_cast<PFNGLPIXELSTOREIPROC>(glfwGetProcAddress("glPixelStorei"));
        ReadBuffer = reinterpret_cast<PFNGLREADBUFFERPROC>(glfwGetProcAddress("glReadBuffer"));
        GetString = reinterpret_cast<PFNGLGETSTRINGPROC>(glfwGetProcAddress("glGetString"));
        return Viewport && ClearColor && Clear && ReadPixels && PixelStorei && ReadBuffer && GetString;
    }
};

std::string GlfwErrorText;
void OnGlfwError(int Code, const char* Text)
{
    GlfwErrorText = Text ? Text : "";
    (void)Code;
}

sbr_dvec3 Add(sbr_dvec3 A, sbr_dvec3 B) { return {A.X + B.X, A.Y + B.Y, A.Z + B.Z}; }
sbr_dvec3 Sub(sbr_dvec3 A, sbr_dvec3 B) { return {A.X - B.X, A.Y - B.Y, A.Z - B.Z}; }
sbr_dvec3 Mul(sbr_dvec3 A, double S) { return {A.X * S, A.Y * S, A.Z * S}; }
double Dot(sbr_dvec3 A, sbr_dvec3 B) { return A.X * B.X + A.Y * B.Y + A.Z * B.Z; }

// A first-person camera: an eye and a target (the view is SBR_LookAt of both, up = +y).
struct Camera
{
    sbr_dvec3 Eye{1.25, 0.95, -0.45}, Target{0.5, 0.5, 0.5};
    double FovDeg = 60;

    sbr_dvec3 Forward() const
    {
        sbr_dvec3 D = Sub(Target, Eye);
        const double L = std::sqrt(Dot(D, D));
        return L > 0 ? Mul(D, 1 / L) : sbr_dvec3{0, 0, 1};
    }
    // Yaw and pitch in radians of the forward direction.
    void Angles(double& Yaw, double& Pitch) const
    {
        const sbr_dvec3 F = Forward();
        Yaw = std::atan2(F.X, F.Z);
        Pitch = std::asin(std::clamp(F.Y, -1.0, 1.0));
    }
    void SetAngles(double Yaw, double Pitch)
    {
        Pitch = std::clamp(Pitch, -89.0 * kPi / 180, 89.0 * kPi / 180);
        const double L = std::sqrt(Dot(Sub(Target, Eye), Sub(Target, Eye)));
        const sbr_dvec3 F = {std::cos(Pitch) * std::sin(Yaw), std::sin(Pitch), std::cos(Pitch) * std::cos(Yaw)};
        Target = Add(Eye, Mul(F, L > 0 ? L : 1.0));
    }
    void Move(sbr_dvec3 D)
    {
        Eye = Add(Eye, D);
        Target = Add(Target, D);
    }
    bool View(uint32_t W, uint32_t H, sbr_view_data& Out) const
    {
        Out = sbr_view_data{};
        Out.Width = W;
        Out.Height = H;
        Out.FovY = FovDeg * kPi / 180;
        return SBR_LookAt(&Out, Eye, Target, {0, 1, 0}) == SBR_OK;
    }
};

// The direction of the ray through window point (X, Y) (pixels, top left origin; a pixel's
// centre is at +0.5), as SBR_LookAt documents it.
sbr_dvec3 RayThrough(const sbr_view_data& V, double X, double Y)
{
    const double T = std::tan(V.FovY / 2);
    const double Sx = (2.0 * X / V.Width - 1.0) * T * V.Width / V.Height;
    const double Sy = (1.0 - 2.0 * Y / V.Height) * T;
    return Add(V.Forward, Add(Mul(V.Right, Sx), Mul(V.Up, Sy)));
}

// Window point of a world position; false behind the eye.
bool Project(const sbr_view_data& V, sbr_dvec3 P, double& X, double& Y)
{
    const sbr_dvec3 D = Sub(P, V.Position);
    const double Z = Dot(D, V.Forward);
    if (Z <= 1e-9) return false;
    const double T = std::tan(V.FovY / 2);
    const double Sx = Dot(D, V.Right) / Z, Sy = Dot(D, V.Up) / Z;
    X = (Sx / (T * V.Width / V.Height) + 1.0) * V.Width / 2;
    Y = (1.0 - Sy / T) * V.Height / 2;
    return true;
}

std::string FormatBytes(uint64_t B)
{
    char Buf[64];
    if (B < 10 * 1024) std::snprintf(Buf, sizeof Buf, "%llu B", static_cast<unsigned long long>(B));
    else if (B < 10ull * 1024 * 1024) std::snprintf(Buf, sizeof Buf, "%.1f KiB", B / 1024.0);
    else std::snprintf(Buf, sizeof Buf, "%.1f MiB", B / (1024.0 * 1024.0));
    return Buf;
}

struct Options
{
    std::string Scene = "bunny";
    uint32_t Depth = 0; // 0: the scene's default
    std::string Size = "1280x720";
    std::string Script;
    uint64_t ExitAfter = 0;
    bool NoUi = false;
    uint64_t BenchFrames = 0, BenchWarmup = 30;
    bool Vsync = false;
};

enum class Tool { Voxel = 0, Brush = 1 };

class Viewer
{
public:
    Viewer(GLFWwindow* W, const Gl& G, const Options& O) : Window_(W), G_(G), Opt_(O) { UiVisible_ = !O.NoUi; }
    ~Viewer()
    {
        SBR_DestroyRenderData(Rd_);
        Rd_ = nullptr;
    }

    int Run();
    void OnKey(int Key, int Action, int Mods);
    void OnMouseButton(int Button, int Action);

private:
    // Scenes
    void Request(const std::string& Name, uint32_t Depth);
    void PollLoader();
    void DefaultCamera();
    uint32_t MaxDepth(const std::string& Name) const;
    // Edits
    bool PickAt(double X, double Y, bool Free, sbr_ivec3& Out);
    void EditAt(double X, double Y, bool Place);
    void EditVoxel(sbr_ivec3 V, bool Place);
    void BrushAt(sbr_ivec3 V);
    void Undo();
    void SyncGpu();
    void RefreshStats();
    // Frame
    void Input(double Dt);
    void DrawScene();
    void DrawUi();
    void DrawOverlay();
    bool Screenshot(const std::string& Path);
    // Script
    bool StepScript(); // false: the script failed
    bool RunCommand(const viewer::ScriptCommand& C, bool& Yield);
    void Fail(const std::string& Message);
    void Note(const std::string& Message);

    GLFWwindow* Window_;
    Gl G_;
    Options Opt_;
    viewer::SceneLoader Loader_;
    std::unique_ptr<viewer::LoadedScene> Scene_;
    sbr_render_data* Rd_ = nullptr;
    sbr_render_data_info RdInfo_{};
    sbr_scene_stats Stats_{};
    viewer::EditHistory History_;
    Camera Cam_;
    sbr_view_data View_{};
    sbr_render_options Render_{};
    sbr_gpu_frame_stats Frame_{};
    sbr_gpu_update_stats LastUpdate_{};
    uint64_t Edits_ = 0;
    std::string Error_, Status_;
    bool UiVisible_ = true;
    bool Captured_ = false;
    double LastX_ = 0, LastY_ = 0;
    int Fbw_ = 0, Fbh_ = 0;
    // UI state
    int UiDepth_ = 10;
    std::string UiPath_;
    Tool Tool_ = Tool::Voxel;
    int BrushOp_ = SBR_BRUSH_ADD, BrushShape_ = SBR_BRUSH_SPHERE;
    float BrushRadius_ = 4;
    float Colour_[3] = {0.9f, 0.3f, 0.2f};
    int Shading_ = 0;
    std::vector<float> FrameMs_ = std::vector<float>(240, 0.0f);
    size_t FrameAt_ = 0;
    uint64_t Frames_ = 0;
    std::string PendingShot_;
    // Script
    std::vector<viewer::ScriptCommand> Script_;
    size_t ScriptAt_ = 0;
    uint64_t WaitFrames_ = 0;
    bool WaitLoad_ = false;
    bool Quit_ = false;
    int ExitCode_ = 0;
    // Bench
    uint64_t BenchFrames_ = 0, BenchWarmup_ = 0, BenchSkipped_ = 0;
    std::vector<double> BenchWall_, BenchGpu_, BenchDraw_;
    bool Benching_ = false;
};

void Viewer::Fail(const std::string& Message)
{
    Error_ = Message;
    std::fprintf(stderr, "sabre_viewer: error: %s\n", Message.c_str());
}

void Viewer::Note(const std::string& Message)
{
    Status_ = Message;
    std::printf("sabre_viewer: %s\n", Message.c_str());
    std::fflush(stdout);
}

uint32_t Viewer::MaxDepth(const std::string& Name) const
{
    // Meshes: surface voxels grow 4x a level; at depth 12 the bunny fills llvmpipe's storage
    // buffers. Larger GPUs (8 buffers of 4 GiB and more) go two levels deeper.
    const bool Big = RdInfo_.MaxStorageBlockBytes >= (uint64_t(4) << 30);
    if (viewer::IsMesh(Name)) return Big ? 14 : 12;
    return Big ? 14 : 12;
}

void Viewer::Request(const std::string& Name, uint32_t Depth)
{
    viewer::SceneRequest R;
    R.Name = Name;
    R.Depth = Depth ? Depth : 10;
    Loader_.Start(R);
    Note("loading " + Name + (viewer::HasDepth(Name) ? " at depth " + std::to_string(R.Depth) : ""));
}

void Viewer::DefaultCamera()
{
    const std::string& Name = Scene_->Request.Name;
    if (Name == "sphere")
    {
        Cam_.Eye = {1.25, 0.95, -0.45};
        Cam_.Target = {0.5, 0.5, 0.5};
        return;
    }
    if (Name == "terrain")
    {
        Cam_.Eye = {-0.38, 0.82, -0.48};
        Cam_.Target = {0.5, 0.14, 0.5};
        return;
    }
    // A file: look at the centre of its cube from the front left, above.
    sbr_scene_info I{};
    SBR_GetSceneInfo(Scene_->Scene, &I);
    const double Side = I.VoxelSize * std::ldexp(1.0, int(I.MaxDepth));
    const sbr_dvec3 C = {I.Origin.X + Side / 2, I.Origin.Y + Side / 2, I.Origin.Z + Side / 2};
    Cam_.Target = C;
    Cam_.Eye = Add(C, Mul(sbr_dvec3{0.75, 0.35, -0.95}, Side));
}

void Viewer::PollLoader()
{
    std::unique_ptr<viewer::LoadedScene> S;
    std::string Error;
    if (!Loader_.Take(S, Error)) return;
    WaitLoad_ = false;
    if (!S)
    {
        Fail(Error + (Scene_ ? " (the current scene is kept)" : ""));
        return;
    }
    sbr_render_data* Rd = nullptr;
    sbr_render_data_options O{};
    O.Context = SBR_GL_CONTEXT_CURRENT;
    if (sbr_result E = SBR_CreateRenderData(S->Scene, &O, &Rd))
    {
        if (E == SBR_ERROR_UNSUPPORTED && !Rd_)
        {
            // No usable OpenGL 4.5 with compute shaders: nothing can be shown.
            std::fprintf(stderr, "sabre_viewer: %s\n", SBR_GetLastError());
            ExitCode_ = kExitNoGl;
            Quit_ = true;
            return;
        }
        Fail(std::string("upload of ") + S->Request.Name + ": " + SBR_GetLastError() +
             (Scene_ ? " (the current scene is kept)" : ""));
        return;
    }
    const bool SameScene = Scene_ && Scene_->Request.Name == S->Request.Name;
    SBR_DestroyRenderData(Rd_);
    Rd_ = Rd;
    SBR_GetRenderDataInfo(Rd_, &RdInfo_);
    Scene_ = std::move(S);
    // The upload took the scene as it is; changes recorded until now are already on the GPU.
    sbr_change_info Ci{};
    if (SBR_TakeChanges(Scene_->Scene, nullptr, 0, &Ci) == SBR_OK && Ci.ChangedBlocks)
    {
        std::vector<sbr_block_change> All(Ci.ChangedBlocks);
        SBR_TakeChanges(Scene_->Scene, All.data(), All.size(), &Ci);
    }
    History_.Clear();
    Error_.clear();
    UiDepth_ = int(Scene_->Request.Depth);
    if (!SameScene) DefaultCamera();
    RefreshStats();
    Note("scene " + Scene_->Request.Name + " depth " + std::to_string(Scene_->Request.Depth) + ": " +
         std::to_string(Stats_.Voxels) + " voxels, built in " + std::to_string(int(Scene_->BuildMs)) + " ms");
}

void Viewer::RefreshStats()
{
    if (Scene_) SBR_GetSceneStats(Scene_->Scene, &Stats_);
    if (Rd_) SBR_GetRenderDataInfo(Rd_, &RdInfo_);
}

bool Viewer::PickAt(double X, double Y, bool Free, sbr_ivec3& Out)
{
    if (!Scene_) return false;
    uint32_t Found = 0;
    const sbr_dvec3 D = RayThrough(View_, X, Y);
    const sbr_result R = Free ? SBR_GetNearestFreeSlot(Scene_->Scene, View_.Position, D, &Found, &Out)
                              : SBR_GetNearestLeafSlot(Scene_->Scene, View_.Position, D, &Found, &Out);
    return R == SBR_OK && Found;
}

uint32_t PackColour(const float C[3]) { return SBR_PackColour({C[0], C[1], C[2]}); }

void Viewer::EditVoxel(sbr_ivec3 V, bool Place)
{
    std::string Error;
    const sbr_result R = Place ? History_.Insert(Scene_->Scene, V, PackColour(Colour_), Error)
                               : History_.Delete(Scene_->Scene, V, Error);
    if (R != SBR_OK) return Fail(Error);
    ++Edits_;
    char Buf[96];
    std::snprintf(Buf, sizeof Buf, "%s voxel %d %d %d", Place ? "placed" : "destroyed", V.X, V.Y, V.Z);
    Note(Buf);
    SyncGpu();
}

void Viewer::BrushAt(sbr_ivec3 V)
{
    sbr_brush B{};
    B.Shape = sbr_brush_shape(BrushShape_);
    B.Op = sbr_brush_op(BrushOp_);
    B.Centre = {V.X + 0.5, V.Y + 0.5, V.Z + 0.5};
    B.Radius = BrushRadius_;
    B.HalfExtent = {BrushRadius_, BrushRadius_, BrushRadius_};
    B.Colour = PackColour(Colour_);
    uint64_t Changed = 0;
    std::string Error;
    if (History_.Brush(Scene_->Scene, B, &Changed, Error) != SBR_OK) return Fail(Error);
    ++Edits_;
    static const char* kOps[] = {"add", "remove", "paint"};
    char Buf[128];
    std::snprintf(Buf, sizeof Buf, "brush %s at voxel %d %d %d radius %g: %llu voxels changed", kOps[BrushOp_ % 3],
                  V.X, V.Y, V.Z, double(BrushRadius_), static_cast<unsigned long long>(Changed));
    Note(Buf);
    SyncGpu();
}

void Viewer::EditAt(double X, double Y, bool Place)
{
    if (!Scene_) return;
    // Voxel tool: place at the free slot, destroy the leaf. Brush: add at the free slot, remove
    // and paint around the leaf hit.
    const bool Free = Tool_ == Tool::Voxel ? Place : BrushOp_ == SBR_BRUSH_ADD;
    sbr_ivec3 V{};
    if (!PickAt(X, Y, Free, V))
    {
        Note("nothing under the cursor to edit");
        return;
    }
    if (Tool_ == Tool::Voxel) EditVoxel(V, Place);
    else BrushAt(V);
}

void Viewer::Undo()
{
    if (!Scene_) return;
    std::string Error;
    const std::string What = History_.Size() ? History_.Records().back().What : "";
    if (!History_.Undo(Scene_->Scene, Error)) return Note("nothing to undo");
    if (!Error.empty()) Fail(Error);
    else Note("undid " + What);
    SyncGpu();
}

// Edits reach the GPU incrementally: only the blocks the edits wrote are uploaded.
void Viewer::SyncGpu()
{
    if (!Scene_ || !Rd_) return;
    sbr_change_info Ci{};
    if (SBR_TakeChanges(Scene_->Scene, nullptr, 0, &Ci) != SBR_OK) return Fail(SBR_GetLastError());
    std::vector<sbr_block_change> Changes(Ci.ChangedBlocks);
    if (SBR_TakeChanges(Scene_->Scene, Changes.data(), Changes.size(), &Ci) != SBR_OK) return Fail(SBR_GetLastError());
    std::vector<uint32_t> Blocks;
    for (const auto& C : Changes) Blocks.push_back(C.Block);
    const bool All = Ci.Relaid != 0;
    if (!All && Blocks.empty() && !Ci.RootChanged) return;
    if (SBR_UpdateRenderData(Rd_, Scene_->Scene, All ? nullptr : Blocks.data(), All ? 0 : Blocks.size(),
                             &LastUpdate_) != SBR_OK)
        return Fail(std::string("GPU update: ") + SBR_GetLastError());
    RefreshStats();
}

void Viewer::OnKey(int Key, int Action, int Mods)
{
    if (Action != GLFW_PRESS) return;
    if (ImGui::GetIO().WantCaptureKeyboard && !Captured_) return;
    if (Key == GLFW_KEY_TAB || (Key == GLFW_KEY_ESCAPE && Captured_))
    {
        Captured_ = Key == GLFW_KEY_TAB ? !Captured_ : false;
        glfwSetInputMode(Window_, GLFW_CURSOR, Captured_ ? GLFW_CURSOR_DISABLED : GLFW_CURSOR_NORMAL);
        glfwGetCursorPos(Window_, &LastX_, &LastY_);
    }
    else if ((Key == GLFW_KEY_Z && (Mods & GLFW_MOD_CONTROL)) || Key == GLFW_KEY_U) Undo();
    else if (Key == GLFW_KEY_F12 || Key == GLFW_KEY_P)
    {
        char Name[64];
        const std::time_t T = std::time(nullptr);
        std::strftime(Name, sizeof Name, "sabre_%Y%m%d_%H%M%S.png", std::localtime(&T));
        PendingShot_ = Name;
    }
    else if (Key == GLFW_KEY_H) UiVisible_ = !UiVisible_;
    else if (Key == GLFW_KEY_B) Tool_ = Tool_ == Tool::Voxel ? Tool::Brush : Tool::Voxel;
    else if (Key >= GLFW_KEY_1 && Key <= GLFW_KEY_3)
    {
        Tool_ = Tool::Brush;
        BrushOp_ = Key - GLFW_KEY_1;
    }
    else if (Key == GLFW_KEY_LEFT_BRACKET) BrushRadius_ = std::max(1.0f, BrushRadius_ - 1);
    else if (Key == GLFW_KEY_RIGHT_BRACKET) BrushRadius_ = std::min(float(viewer::EditHistory::kMaxBrushRadius), BrushRadius_ + 1);
}

void Viewer::OnMouseButton(int Button, int Action)
{
    if (Action != GLFW_PRESS || !Scene_) return;
    if (!Captured_ && ImGui::GetIO().WantCaptureMouse) return;
    if (Button != GLFW_MOUSE_BUTTON_LEFT && Button != GLFW_MOUSE_BUTTON_RIGHT) return;
    double X = Fbw_ / 2.0, Y = Fbh_ / 2.0; // the crosshair while looking around
    if (!Captured_)
    {
        int Ww = 1, Wh = 1;
        glfwGetCursorPos(Window_, &X, &Y);
        glfwGetWindowSize(Window_, &Ww, &Wh);
        X *= double(Fbw_) / std::max(Ww, 1);
        Y *= double(Fbh_) / std::max(Wh, 1);
    }
    EditAt(X, Y, Button == GLFW_MOUSE_BUTTON_RIGHT);
}

void Viewer::Input(double Dt)
{
    // Mouse look: while captured (Tab), or while the middle button is held.
    double X = 0, Y = 0;
    glfwGetCursorPos(Window_, &X, &Y);
    const bool Middle = glfwGetMouseButton(Window_, GLFW_MOUSE_BUTTON_MIDDLE) == GLFW_PRESS;
    if (Captured_ || (Middle && !ImGui::GetIO().WantCaptureMouse))
    {
        double Yaw = 0, Pitch = 0;
        Cam_.Angles(Yaw, Pitch);
        const double K = 0.0025;
        Cam_.SetAngles(Yaw - (X - LastX_) * K, Pitch - (Y - LastY_) * K);
    }
    LastX_ = X;
    LastY_ = Y;
    if (ImGui::GetIO().WantCaptureKeyboard && !Captured_) return;
    // W A S D along the view (flattened), Space up, Left Shift down; speed by the scene's size.
    double Side = 1;
    if (Scene_)
    {
        sbr_scene_info I{};
        SBR_GetSceneInfo(Scene_->Scene, &I);
        Side = I.VoxelSize * std::ldexp(1.0, int(I.MaxDepth));
    }
    double Speed = 0.35 * Side * Dt;
    if (glfwGetKey(Window_, GLFW_KEY_LEFT_CONTROL) == GLFW_PRESS) Speed *= 4;
    double Yaw = 0, Pitch = 0;
    Cam_.Angles(Yaw, Pitch);
    const sbr_dvec3 F = {std::sin(Yaw), 0, std::cos(Yaw)}, R = {-std::cos(Yaw), 0, std::sin(Yaw)};
    sbr_dvec3 D{0, 0, 0};
    auto Key = [&](int K) { return glfwGetKey(Window_, K) == GLFW_PRESS; };
    if (Key(GLFW_KEY_W)) D = Add(D, F);
    if (Key(GLFW_KEY_S)) D = Sub(D, F);
    if (Key(GLFW_KEY_D)) D = Add(D, R);
    if (Key(GLFW_KEY_A)) D = Sub(D, R);
    if (Key(GLFW_KEY_SPACE)) D.Y += 1;
    if (Key(GLFW_KEY_LEFT_SHIFT)) D.Y -= 1;
    if (D.X != 0 || D.Y != 0 || D.Z != 0) Cam_.Move(Mul(D, Speed / std::sqrt(Dot(D, D))));
}

void Viewer::DrawScene()
{
    G_.Viewport(0, 0, Fbw_, Fbh_);
    G_.ClearColor(0.08f, 0.08f, 0.1f, 1.0f);
    G_.Clear(GL_COLOR_BUFFER_BIT);
    if (!Rd_ || !Cam_.View(uint32_t(Fbw_), uint32_t(Fbh_), View_)) return;
    sbr_gpu_target T{};
    T.Present = 1;
    Render_.Shading = sbr_shading(Shading_);
    if (SBR_DrawRenderData(Rd_, &View_, &Render_, &T, &Frame_) != SBR_OK)
        Fail(std::string("draw: ") + SBR_GetLastError());
}

// The crosshair and the voxel under it (what the left button destroys), drawn over the image.
void Viewer::DrawOverlay()
{
    ImDrawList* L = ImGui::GetBackgroundDrawList();
    const float Cx = Fbw_ / 2.0f, Cy = Fbh_ / 2.0f;
    ImGuiIO& Io = ImGui::GetIO();
    const float Sx = Io.DisplayFramebufferScale.x > 0 ? 1.0f / Io.DisplayFramebufferScale.x : 1.0f;
    const float Sy = Io.DisplayFramebufferScale.y > 0 ? 1.0f / Io.DisplayFramebufferScale.y : 1.0f;
    L->AddLine({(Cx - 8) * Sx, Cy * Sy}, {(Cx + 8) * Sx, Cy * Sy}, IM_COL32(255, 255, 255, 220), 1.5f);
    L->AddLine({Cx * Sx, (Cy - 8) * Sy}, {Cx * Sx, (Cy + 8) * Sy}, IM_COL32(255, 255, 255, 220), 1.5f);
    sbr_ivec3 V{};
    if (!Rd_ || !PickAt(Cx, Cy, false, V)) return;
    sbr_scene_info I{};
    SBR_GetSceneInfo(Scene_->Scene, &I);
    ImVec2 P[8];
    for (int K = 0; K < 8; ++K)
    {
        const sbr_dvec3 W = {I.Origin.X + (V.X + (K & 1)) * I.VoxelSize, I.Origin.Y + (V.Y + ((K >> 1) & 1)) * I.VoxelSize,
                             I.Origin.Z + (V.Z + ((K >> 2) & 1)) * I.VoxelSize};
        double X = 0, Y = 0;
        if (!Project(View_, W, X, Y)) return;
        P[K] = {float(X) * Sx, float(Y) * Sy};
    }
    static const int kEdges[12][2] = {{0, 1}, {2, 3}, {4, 5}, {6, 7}, {0, 2}, {1, 3},
                                      {4, 6}, {5, 7}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};
    for (const auto& E : kEdges) L->AddLine(P[E[0]], P[E[1]], IM_COL32(255, 230, 40, 255), 2.0f);
    // A voxel a few pixels wide gets a ring around it too, so it can be seen.
    float X0 = P[0].x, X1 = P[0].x, Y0 = P[0].y, Y1 = P[0].y;
    for (const ImVec2& Q : P)
    {
        X0 = std::min(X0, Q.x), X1 = std::max(X1, Q.x);
        Y0 = std::min(Y0, Q.y), Y1 = std::max(Y1, Q.y);
    }
    if (X1 - X0 < 8 && Y1 - Y0 < 8) L->AddCircle({(X0 + X1) / 2, (Y0 + Y1) / 2}, 7.0f, IM_COL32(255, 230, 40, 255), 16, 1.5f);
}

void Viewer::DrawUi()
{
    ImGui::SetNextWindowPos({10, 10}, ImGuiCond_FirstUseEver);
    ImGui::SetNextWindowSize({330, 0}, ImGuiCond_FirstUseEver);
    ImGui::SetNextWindowBgAlpha(0.8f);
    ImGui::Begin("Sabre");
    // Frame time graph and the renderer's figures
    // The graph scales to the median of the last 240 frames (a scene upload's long frame would
    // flatten the rest), so frames up to 3x the median fit.
    const float Ms = FrameMs_[(FrameAt_ + FrameMs_.size() - 1) % FrameMs_.size()];
    std::vector<float> Sorted(FrameMs_.begin(), FrameMs_.begin() + long(std::clamp<uint64_t>(Frames_, 1, FrameMs_.size())));
    std::nth_element(Sorted.begin(), Sorted.begin() + Sorted.size() / 2, Sorted.end());
    const float Median = std::max(Sorted[Sorted.size() / 2], 1.0f);
    ImGui::Text("frame %.1f ms (%.0f fps), median %.1f ms", Ms, Ms > 0 ? 1000.0 / Ms : 0.0, Median);
    ImGui::PlotLines("##frames", FrameMs_.data(), int(FrameMs_.size()), int(FrameAt_), nullptr, 0.0f, 3 * Median,
                     {ImGui::GetContentRegionAvail().x, 50});
    // Some drivers (llvmpipe through GLX) answer the timer queries with zero: then the draw
    // call's host time, which waits for the GPU, is the best figure there is.
    if (Frame_.GpuMs > 0.01) ImGui::Text("GPU %.2f ms (%s)", Frame_.GpuMs, Frame_.GpuTimer ? Frame_.GpuTimer : "-");
    else ImGui::Text("GPU %.2f ms (draw call; timer reads 0)", Frame_.WallMs);
    ImGui::TextWrapped("%s", RdInfo_.Renderer[0] ? RdInfo_.Renderer : "(no renderer yet)");
    if (Scene_)
    {
        ImGui::Text("%s, depth %u", Scene_->Request.Name.c_str(), Scene_->Request.Depth);
        ImGui::Text("%llu voxels, %llu nodes", static_cast<unsigned long long>(Stats_.Voxels),
                    static_cast<unsigned long long>(Stats_.Nodes));
        ImGui::Text("memory %s, GPU %s", FormatBytes(Stats_.TotalBytes).c_str(), FormatBytes(RdInfo_.GpuBytes).c_str());
        ImGui::Text("last upload: %llu blocks, %s", static_cast<unsigned long long>(LastUpdate_.BlocksUploaded),
                    FormatBytes(LastUpdate_.BytesUploaded).c_str());
    }
    if (!Error_.empty())
    {
        ImGui::PushStyleColor(ImGuiCol_Text, IM_COL32(255, 110, 110, 255));
        ImGui::TextWrapped("%s", Error_.c_str());
        ImGui::PopStyleColor();
        if (ImGui::SmallButton("dismiss")) Error_.clear();
    }
    if (ImGui::CollapsingHeader("Scene", ImGuiTreeNodeFlags_DefaultOpen))
    {
        const std::string Current = Scene_ ? Scene_->Request.Name : Opt_.Scene;
        for (const char* Name : {"bunny", "sphere", "terrain"})
        {
            if (ImGui::RadioButton(Name, Current == Name)) Request(Name, uint32_t(UiDepth_));
            ImGui::SameLine();
        }
        ImGui::NewLine();
        ImGui::InputTextWithHint("##path", ".glb .gltf .svo .vox path", &UiPath_);
        ImGui::SameLine();
        if (ImGui::Button("Open") && !UiPath_.empty()) Request(UiPath_, uint32_t(UiDepth_));
        ImGui::SliderInt("detail", &UiDepth_, 1, int(MaxDepth(Current)));
        if (ImGui::IsItemDeactivatedAfterEdit() && viewer::HasDepth(Current)) Request(Current, uint32_t(UiDepth_));
        if (Loader_.Busy())
        {
            const double P = Loader_.Progress();
            const viewer::SceneRequest R = Loader_.Pending();
            char Label[128];
            std::snprintf(Label, sizeof Label, "building %s (depth %u)", R.Name.c_str(), R.Depth);
            // Sampler builds report no progress: an animated bar.
            ImGui::ProgressBar(P >= 0 ? float(P) : float(std::fmod(glfwGetTime() * 0.5, 1.0)), {-1, 0}, Label);
        }
    }
    if (ImGui::CollapsingHeader("Edit", ImGuiTreeNodeFlags_DefaultOpen))
    {
        int T = int(Tool_);
        ImGui::RadioButton("voxel", &T, 0);
        ImGui::SameLine();
        ImGui::RadioButton("brush", &T, 1);
        Tool_ = Tool(T);
        ImGui::RadioButton("add", &BrushOp_, SBR_BRUSH_ADD);
        ImGui::SameLine();
        ImGui::RadioButton("remove", &BrushOp_, SBR_BRUSH_REMOVE);
        ImGui::SameLine();
        ImGui::RadioButton("paint", &BrushOp_, SBR_BRUSH_PAINT);
        ImGui::RadioButton("sphere##shape", &BrushShape_, SBR_BRUSH_SPHERE);
        ImGui::SameLine();
        ImGui::RadioButton("box", &BrushShape_, SBR_BRUSH_BOX);
        ImGui::SliderFloat("size", &BrushRadius_, 1, float(viewer::EditHistory::kMaxBrushRadius), "%.0f voxels");
        ImGui::ColorEdit3("colour", Colour_);
        char Label[48];
        std::snprintf(Label, sizeof Label, "Undo (%zu)", History_.Size());
        if (ImGui::Button(Label)) Undo();
    }
    if (ImGui::CollapsingHeader("Render"))
    {
        ImGui::Combo("shading", &Shading_, "full\0depth\0normals\0");
        float Lod = float(Render_.LodPixels);
        if (ImGui::SliderFloat("lod pixels", &Lod, 0, 8)) Render_.LodPixels = Lod;
        bool Shadows = Render_.Shadows != 0;
        if (ImGui::Checkbox("shadows", &Shadows)) Render_.Shadows = Shadows;
    }
    if (ImGui::CollapsingHeader("Controls"))
        ImGui::TextWrapped("W A S D move, Space up, Left Shift down, Ctrl faster. Tab: mouse look (or hold the "
                           "middle button). Right mouse: place (brush: apply), left mouse: destroy. B: voxel/brush, "
                           "1 2 3: add/remove/paint, [ ]: size. Ctrl+Z or U: undo. P or F12: screenshot. H: hide UI.");
    if (!Status_.empty()) ImGui::TextWrapped("%s", Status_.c_str());
    ImGui::End();
}

bool Viewer::Screenshot(const std::string& Path)
{
    std::vector<uint8_t> Pixels(size_t(Fbw_) * Fbh_ * 4), Flipped(Pixels.size());
    G_.ReadBuffer(GL_BACK);
    G_.PixelStorei(GL_PACK_ALIGNMENT, 1);
    G_.ReadPixels(0, 0, Fbw_, Fbh_, GL_RGBA, GL_UNSIGNED_BYTE, Pixels.data());
    const size_t Row = size_t(Fbw_) * 4;
    for (int Y = 0; Y < Fbh_; ++Y) std::copy_n(&Pixels[size_t(Fbh_ - 1 - Y) * Row], Row, &Flipped[size_t(Y) * Row]);
    for (size_t I = 3; I < Flipped.size(); I += 4) Flipped[I] = 255;
    if (SBR_WritePNG(Path.c_str(), Flipped.data(), uint32_t(Fbw_), uint32_t(Fbh_)) != SBR_OK)
    {
        Fail(std::string("screenshot: ") + SBR_GetLastError());
        return false;
    }
    Note("screenshot " + Path);
    return true;
}

// ---- scripted mode ----------------------------------------------------------------------

bool Viewer::RunCommand(const viewer::ScriptCommand& C, bool& Yield)
{
    const std::vector<std::string>& W = C.Words;
    const std::string& Cmd = W[0];
    std::vector<double> N;
    auto Numbers = [&](size_t From) {
        N.clear();
        for (size_t I = From; I < W.size(); ++I)
        {
            double V = 0;
            if (!viewer::ParseNumber(W[I], V))
            {
                Fail(Opt_.Script + ":" + std::to_string(C.Line) + ": '" + W[I] + "' is not a number");
                return false;
            }
            N.push_back(V);
        }
        return true;
    };
    auto NeedScene = [&] {
        if (Scene_) return true;
        Fail(Opt_.Script + ":" + std::to_string(C.Line) + ": " + Cmd + " needs a scene");
        return false;
    };
    if (Cmd == "scene")
    {
        uint32_t D = uint32_t(UiDepth_);
        if (W.size() == 3)
        {
            if (!Numbers(2)) return false;
            D = uint32_t(N[0]);
        }
        Request(W[1], D);
        WaitLoad_ = Yield = true;
    }
    else if (Cmd == "depth")
    {
        if (!NeedScene() || !Numbers(1)) return false;
        Request(Scene_->Request.Name, uint32_t(N[0]));
        WaitLoad_ = Yield = true;
    }
    else if (Cmd == "camera")
    {
        if (!Numbers(1)) return false;
        Cam_.Eye = {N[0], N[1], N[2]};
        Cam_.Target = {N[3], N[4], N[5]};
    }
    else if (Cmd == "move")
    {
        if (!Numbers(1)) return false;
        Cam_.Move({N[0], N[1], N[2]});
    }
    else if (Cmd == "turn")
    {
        if (!Numbers(1)) return false;
        double Yaw = 0, Pitch = 0;
        Cam_.Angles(Yaw, Pitch);
        Cam_.SetAngles(Yaw + N[0] * kPi / 180, Pitch + N[1] * kPi / 180);
    }
    else if (Cmd == "place" || Cmd == "destroy" || Cmd == "brush")
    {
        if (!NeedScene()) return false;
        // The view of the frame about to be drawn.
        Cam_.View(uint32_t(Fbw_), uint32_t(Fbh_), View_);
        const Tool Saved = Tool_;
        Tool_ = Cmd == "brush" ? Tool::Brush : Tool::Voxel;
        if (W[1] == "voxel")
        {
            if (W.size() != 5 || !Numbers(2)) return Fail(Opt_.Script + ":" + std::to_string(C.Line) + ": " + Cmd +
                                                          " voxel X Y Z"), false;
            const sbr_ivec3 V = {int32_t(N[0]), int32_t(N[1]), int32_t(N[2])};
            if (Cmd == "brush") BrushAt(V);
            else EditVoxel(V, Cmd == "place");
        }
        else
        {
            if (W.size() != 3 || !Numbers(1)) return Fail(Opt_.Script + ":" + std::to_string(C.Line) + ": " + Cmd +
                                                          " X Y (a pixel of the window)"), false;
            EditAt(N[0] + 0.5, N[1] + 0.5, Cmd == "place");
        }
        Tool_ = Saved;
    }
    else if (Cmd == "mode")
    {
        static const char* kOps[] = {"add", "remove", "paint"};
        const auto* It = std::find_if(std::begin(kOps), std::end(kOps), [&](const char* S) { return W[1] == S; });
        if (It == std::end(kOps)) return Fail("mode: expected add, remove or paint, got " + W[1]), false;
        BrushOp_ = int(It - std::begin(kOps));
    }
    else if (Cmd == "shape")
    {
        if (W[1] != "sphere" && W[1] != "box") return Fail("shape: expected sphere or box, got " + W[1]), false;
        BrushShape_ = W[1] == "sphere" ? SBR_BRUSH_SPHERE : SBR_BRUSH_BOX;
    }
    else if (Cmd == "size")
    {
        if (!Numbers(1)) return false;
        BrushRadius_ = float(N[0]);
    }
    else if (Cmd == "colour")
    {
        if (!Numbers(1)) return false;
        for (int I = 0; I < 3; ++I) Colour_[I] = float(std::clamp(N[size_t(I)], 0.0, 255.0) / 255.0);
    }
    else if (Cmd == "undo")
    {
        double Count = 1;
        if (W.size() == 2)
        {
            if (!Numbers(1)) return false;
            Count = N[0];
        }
        for (int I = 0; I < int(Count); ++I) Undo();
    }
    else if (Cmd == "wait")
    {
        if (!Numbers(1)) return false;
        WaitFrames_ = uint64_t(std::max(0.0, N[0]));
        Yield = true;
    }
    else if (Cmd == "screenshot")
    {
        PendingShot_ = W[1]; // after this frame is drawn
        Yield = true;
    }
    else if (Cmd == "save")
    {
        if (!NeedScene()) return false;
        if (SBR_SaveScene(Scene_->Scene, W[1].c_str(), nullptr) != SBR_OK)
            return Fail(std::string("save: ") + SBR_GetLastError()), false;
        Note("saved " + W[1]);
    }
    else if (Cmd == "ui") UiVisible_ = W[1] != "off";
    else if (Cmd == "lod")
    {
        if (!Numbers(1)) return false;
        Render_.LodPixels = N[0];
    }
    else if (Cmd == "bench")
    {
        if (!Numbers(1)) return false;
        BenchFrames_ = uint64_t(N[0]);
        BenchWarmup_ = N.size() > 1 ? uint64_t(N[1]) : 30;
        Benching_ = true;
        BenchSkipped_ = 0;
        BenchWall_.clear();
        BenchGpu_.clear();
        BenchDraw_.clear();
        Yield = true;
    }
    else if (Cmd == "quit") Quit_ = true;
    return true;
}

bool Viewer::StepScript()
{
    if (WaitLoad_ || Benching_) return true;
    if (WaitFrames_ > 0)
    {
        --WaitFrames_;
        return true;
    }
    while (ScriptAt_ < Script_.size() && !Quit_)
    {
        bool Yield = false;
        const viewer::ScriptCommand& C = Script_[ScriptAt_++];
        if (!RunCommand(C, Yield)) return false;
        if (Yield) break;
    }
    return true;
}

int Viewer::Run()
{
    if (!Opt_.Script.empty())
    {
        std::string Error;
        if (!viewer::ReadScript(Opt_.Script, Script_, Error))
        {
            std::fprintf(stderr, "sabre_viewer: %s\n", Error.c_str());
            return kExitFailure;
        }
    }
    // The first scene, unless the script starts with one of its own.
    if (Script_.empty() || Script_[0].Words[0] != "scene")
    {
        Request(Opt_.Scene, Opt_.Depth);
        WaitLoad_ = true; // the script runs on the loaded scene
    }
    if (Opt_.BenchFrames)
    {
        BenchFrames_ = Opt_.BenchFrames;
        BenchWarmup_ = Opt_.BenchWarmup;
        Benching_ = true;
        WaitLoad_ = true;
    }
    UiDepth_ = int(Opt_.Depth ? Opt_.Depth : 10);
    auto Last = std::chrono::steady_clock::now();
    int Code = 0;
    while (!glfwWindowShouldClose(Window_) && !Quit_)
    {
        glfwPollEvents();
        const auto Now = std::chrono::steady_clock::now();
        const double Dt = std::chrono::duration<double>(Now - Last).count();
        const double FrameMs = Dt * 1000.0;
        Last = Now;
        FrameMs_[FrameAt_] = float(FrameMs);
        FrameAt_ = (FrameAt_ + 1) % FrameMs_.size();
        if (Benching_ && !WaitLoad_ && Scene_ && !Loader_.Busy())
        {
            if (BenchSkipped_++ >= BenchWarmup_)
            {
                BenchWall_.push_back(FrameMs);
                BenchGpu_.push_back(Frame_.GpuMs);
                BenchDraw_.push_back(Frame_.WallMs);
            }
            if (BenchWall_.size() >= BenchFrames_)
            {
                auto Report = [](std::vector<double> V, const char* What) {
                    std::sort(V.begin(), V.end());
                    double Sum = 0;
                    for (double X : V) Sum += X;
                    std::printf("bench %s ms: mean %.2f median %.2f min %.2f max %.2f (%zu frames)\n", What,
                                Sum / double(V.size()), V[V.size() / 2], V.front(), V.back(), V.size());
                };
                std::printf("bench %s depth %u %dx%d, %s\n", Scene_->Request.Name.c_str(), Scene_->Request.Depth, Fbw_,
                            Fbh_, RdInfo_.Renderer);
                Report(BenchWall_, "frame");
                Report(BenchGpu_, "gpu");
                Report(BenchDraw_, "draw call");
                std::printf("gpu timer %s: elapsed %.3f ms, timestamps %.3f ms (last frame)\n",
                            Frame_.GpuTimer ? Frame_.GpuTimer : "-", Frame_.ElapsedMs, Frame_.TimestampMs);
                std::fflush(stdout);
                Benching_ = false;
                if (Opt_.BenchFrames && Script_.empty()) break;
            }
        }

        glfwGetFramebufferSize(Window_, &Fbw_, &Fbh_);
        PollLoader();
        if (!Script_.empty())
        {
            if (!StepScript())
            {
                Code = kExitFailure;
                break;
            }
            if (ScriptAt_ >= Script_.size() && !WaitLoad_ && !WaitFrames_ && !Benching_ && PendingShot_.empty()) Quit_ = true;
        }
        Input(Dt);

        ImGui_ImplOpenGL3_NewFrame();
        ImGui_ImplGlfw_NewFrame();
        ImGui::NewFrame();
        if (Fbw_ > 0 && Fbh_ > 0)
        {
            DrawScene();
            if (UiVisible_)
            {
                DrawOverlay();
                DrawUi();
            }
        }
        ImGui::Render();
        ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
        if (!PendingShot_.empty())
        {
            if (!Screenshot(PendingShot_) && !Script_.empty()) Code = kExitFailure;
            PendingShot_.clear();
        }
        glfwSwapBuffers(Window_);
        ++Frames_;
        if (Opt_.ExitAfter && Frames_ >= Opt_.ExitAfter) break;
    }
    return ExitCode_ ? ExitCode_ : Code;
}

Viewer* TheViewer = nullptr;
void KeyCallback(GLFWwindow*, int Key, int, int Action, int Mods)
{
    if (TheViewer) TheViewer->OnKey(Key, Action, Mods);
}
void MouseCallback(GLFWwindow*, int Button, int Action, int)
{
    if (TheViewer) TheViewer->OnMouseButton(Button, Action);
}

} // namespace

int main(int Argc, char** Argv)
{
    Options O;
    CLI::App App{"sabre_viewer: explore and edit Sabre scenes (bunny, sphere, terrain, or a .glb/.gltf/.svo/.vox file)",
                 "sabre_viewer"};
    App.add_option("scene", O.Scene, "bunny, sphere, terrain or a file path")->capture_default_str();
    App.add_option("--depth", O.Depth, "Detail level: MaxDepth of built-in scenes and meshes (default 10)")
        ->check(CLI::Range(1u, unsigned(SBR_MAX_DEPTH)));
    App.add_option("--size", O.Size, "Window size WxH")->capture_default_str();
    App.add_option("--script", O.Script, "Run the commands of FILE (one a line), then exit");
    App.add_option("--exit-after", O.ExitAfter, "Close the window after N frames");
    App.add_flag("--no-ui", O.NoUi, "Start with the overlay hidden (H shows it)");
    App.add_option("--bench", O.BenchFrames, "Print frame and GPU times over N frames after the warm-up, then exit");
    App.add_option("--bench-warmup", O.BenchWarmup, "Frames skipped before --bench measures")->capture_default_str();
    App.add_flag("--vsync", O.Vsync, "Wait for vertical sync");
    try
    {
        App.parse(Argc, Argv);
    }
    catch (const CLI::ParseError& E)
    {
        return App.exit(E) == 0 ? 0 : kExitUsage;
    }
    int W = 0, H = 0;
    char X = 0;
    if (std::sscanf(O.Size.c_str(), "%d%c%d", &W, &X, &H) != 3 || X != 'x' || W < 16 || H < 16 || W > 16384 ||
        H > 16384)
    {
        std::fprintf(stderr, "sabre_viewer: --size: expected WxH (16..16384), got '%s'\n", O.Size.c_str());
        return kExitUsage;
    }

    glfwSetErrorCallback(OnGlfwError);
    if (!glfwInit())
    {
        std::fprintf(stderr, "sabre_viewer: cannot open a window: no display (%s). Set DISPLAY, or use the headless "
                             "`sabre render` instead.\n", GlfwErrorText.c_str());
        return kExitNoGl;
    }
    glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 4);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 5);
    glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
    glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
    glfwWindowHint(GLFW_RESIZABLE, O.Script.empty() && !O.BenchFrames ? GLFW_TRUE : GLFW_FALSE);
    GLFWwindow* Window = glfwCreateWindow(W, H, "Sabre viewer", nullptr, nullptr);
    if (!Window)
    {
        std::fprintf(stderr, "sabre_viewer: cannot create an OpenGL 4.5 core context (%s); the viewer needs OpenGL 4.5 "
                             "with compute shaders\n", GlfwErrorText.c_str());
        glfwTerminate();
        return kExitNoGl;
    }
    glfwMakeContextCurrent(Window);
    glfwSwapInterval(O.Vsync ? 1 : 0);
    Gl G;
    if (!G.Load())
    {
        std::fprintf(stderr, "sabre_viewer: OpenGL functions missing from the context\n");
        glfwDestroyWindow(Window);
        glfwTerminate();
        return kExitNoGl;
    }
    std::printf("sabre_viewer: OpenGL %s, %s\n", reinterpret_cast<const char*>(G.GetString(GL_VERSION)),
                reinterpret_cast<const char*>(G.GetString(GL_RENDERER)));

    IMGUI_CHECKVERSION();
    ImGui::CreateContext();
    ImGui::GetIO().IniFilename = nullptr; // no imgui.ini next to wherever the viewer runs
    ImGui::StyleColorsDark();
    glfwSetKeyCallback(Window, KeyCallback); // ImGui chains to these
    glfwSetMouseButtonCallback(Window, MouseCallback);
    ImGui_ImplGlfw_InitForOpenGL(Window, true);
    ImGui_ImplOpenGL3_Init("#version 450");

    int Code = 0;
    {
        Viewer V(Window, G, O);
        TheViewer = &V;
        Code = V.Run();
        TheViewer = nullptr;
    }
    ImGui_ImplOpenGL3_Shutdown();
    ImGui_ImplGlfw_Shutdown();
    ImGui::DestroyContext();
    glfwDestroyWindow(Window);
    glfwTerminate();
    return Code;
}
