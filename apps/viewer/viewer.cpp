// The viewer's scenes (requests to the loader, the upload of a loaded scene, its framing)
// and the frame loop.
#include "viewer.h"

#include <imgui.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iterator>

namespace viewer {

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

uint32_t Viewer::MaxDepth() const
{
    // Surface voxels grow 4x a level: at depth 12 a mesh such as the bunny fills llvmpipe's
    // storage buffers. GPUs with storage buffers of 4 GiB and more go two levels deeper.
    const bool Big = RdInfo_.MaxStorageBlockBytes >= (uint64_t(4) << 30);
    return Big ? 14 : 12;
}

void Viewer::Request(const std::string& Name, uint32_t Depth)
{
    viewer::SceneRequest R;
    R.Name = Name;
    R.Depth = Depth ? Depth : 10;
    R.AllowOutsideURIs = Opt_.AllowOutsideUris;
    Loader_.Start(R);
    Note("loading " + Name + (viewer::HasDepth(Name) ? " at depth " + std::to_string(R.Depth) : ""));
}

void Viewer::DefaultCamera()
{
    std::string Why;
    FrameScene("iso", Why);
}

bool Viewer::FrameScene(const std::string& View, std::string& Why)
{
    // The sides of the model, in its frame (x right, y up, z front; Camera::FromModel turns them to
    // world directions for --up), as directions to look along; top is tilted by a degree, as far as
    // the camera's pitch goes.
    static const struct
    {
        const char* Name;
        sbr_dvec3 Dir;
    } kViews[] = {{"front", {0, 0, -1}}, {"back", {0, 0, 1}},          {"left", {1, 0, 0}},
                  {"right", {-1, 0, 0}}, {"top", {0, -57.29, -1}}, {"iso", {-0.5, -0.5, -0.71}}};
    sbr_dvec3 Dir = Cam_.Forward();
    if (!View.empty())
    {
        const auto* It = std::find_if(std::begin(kViews), std::end(kViews), [&](const auto& V) { return View == V.Name; });
        if (It == std::end(kViews))
        {
            Why = "expected front, back, left, right, top or iso, got " + View;
            return false;
        }
        Dir = Cam_.FromModel(It->Dir);
    }
    if (!Scene_) return true;
    // The occupied voxels, or the scene's cube when there are none.
    sbr_occupied_bounds B{};
    SBR_GetOccupiedBounds(Scene_->Scene, &B);
    if (B.Empty)
    {
        sbr_scene_info I{};
        SBR_GetSceneInfo(Scene_->Scene, &I);
        const double Side = I.VoxelSize * std::ldexp(1.0, int(I.MaxDepth));
        B.Min = I.Origin;
        B.Max = Add(I.Origin, sbr_dvec3{Side, Side, Side});
    }
    sbr_view_data V{};
    V.Width = uint32_t(std::max(Fbw_, 1));
    V.Height = uint32_t(std::max(Fbh_, 1));
    V.FovY = Cam_.FovDeg * kPi / 180;
    if (SBR_FrameView(&V, B.Min, B.Max, Dir, Cam_.Up(), 0) != SBR_OK)
    {
        Why = SBR_GetLastError();
        return false;
    }
    // The target: the point of the view axis level with the box's centre.
    const sbr_dvec3 Mid = Mul(Add(B.Min, B.Max), 0.5);
    Cam_.Eye = V.Position;
    Cam_.Target = Add(V.Position, Mul(V.Forward, std::max(Dot(Sub(Mid, V.Position), V.Forward), 1e-6)));
    return true;
}

void Viewer::LoadFailed(const std::string& Error)
{
    if (ScriptLoadLine_)
    {
        // A script's line that does not load fails the script: what follows expects its scene.
        std::string Line;
        if (ScriptAt_ > 0)
            for (const std::string& W : Script_[ScriptAt_ - 1].Words) Line += (Line.empty() ? "" : " ") + W;
        Fail(Opt_.Script + ":" + std::to_string(ScriptLoadLine_) + ": " + Line + ": " + Error);
        ScriptFailed_ = true;
        ScriptLoadLine_ = 0;
    }
    else Fail(Error + (Scene_ ? " (the current scene is kept)" : ""));
    // The status line says what is shown now, not the load that failed.
    Note(Scene_ ? "showing " + Scene_->Request.Name : "no scene loaded");
}

void Viewer::PollLoader()
{
    std::unique_ptr<viewer::LoadedScene> S;
    std::string Error;
    if (!Loader_.Take(S, Error)) return;
    WaitLoad_ = false;
    if (!S)
    {
        LoadFailed(Error);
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
        LoadFailed(std::string("upload of ") + S->Request.Name + ": " + SBR_GetLastError());
        return;
    }
    const bool SameScene = Scene_ && Scene_->Request.Name == S->Request.Name;
    SBR_DestroyRenderData(Rd_);
    Rd_ = Rd;
    SBR_GetRenderDataInfo(Rd_, &RdInfo_);
    Scene_ = std::move(S);
    ScriptLoadLine_ = 0;
    // The upload took the scene as it is; changes recorded until now are already on the GPU.
    sbr_change_info Ci{};
    if (SBR_TakeBlockRanges(Scene_->Scene, nullptr, 0, &Ci) == SBR_OK && Ci.ChangedBlocks)
    {
        std::vector<sbr_block_range> All(Ci.ChangedBlocks);
        SBR_TakeBlockRanges(Scene_->Scene, All.data(), All.size(), &Ci);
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

// Counts a frame of a running bench (after the warm-up), and at the end prints the report.
bool Viewer::BenchStep(double FrameMs)
{
    if (!Benching_ || WaitLoad_ || (!Scene_ && !InWorld()) || Loader_.Busy()) return false;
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
        if (InWorld()) std::printf("bench world %s %dx%d\n", World_.Generator.c_str(), Fbw_, Fbh_);
        else
            std::printf("bench %s depth %u %dx%d, %s\n", Scene_->Request.Name.c_str(), Scene_->Request.Depth, Fbw_,
                        Fbh_, RdInfo_.Renderer);
        Report(BenchWall_, "frame");
        Report(BenchGpu_, "gpu");
        Report(BenchDraw_, "draw call");
        std::printf("gpu timer %s: elapsed %.3f ms, timestamps %.3f ms (last frame)\n",
                    Frame_.GpuTimer ? Frame_.GpuTimer : "-", Frame_.ElapsedMs, Frame_.TimestampMs);
        std::fflush(stdout);
        Benching_ = false;
        if (Opt_.BenchFrames && Script_.empty()) return true;
    }
    return false;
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
    // World mode: the world instead of a scene. Otherwise the first scene, unless the script
    // starts with one of its own.
    if (Opt_.WorldMode)
    {
        glfwGetFramebufferSize(Window_, &Fbw_, &Fbh_);
        if (!OpenWorld()) return ExitCode_ ? ExitCode_ : kExitFailure;
    }
    else if (Script_.empty() || Script_[0].Words[0] != "scene")
    {
        Request(Opt_.Scene, Opt_.Depth);
        WaitLoad_ = true; // the script runs on the loaded scene
    }
    if (Opt_.BenchFrames)
    {
        BenchFrames_ = Opt_.BenchFrames;
        BenchWarmup_ = Opt_.BenchWarmup;
        Benching_ = true;
        WaitLoad_ = !InWorld();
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
        if (BenchStep(FrameMs)) break;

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

} // namespace viewer
