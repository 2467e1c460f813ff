// Scripted mode (--script): the commands of script.h run one after another, yielding to the frame
// loop where a command needs frames (a scene load, a wait, a screenshot, a bench).
#include "viewer.h"

#include <algorithm>
#include <cstdio>
#include <iterator>

namespace viewer {

bool Viewer::ScriptNumbers(const viewer::ScriptCommand& C, size_t From, std::vector<double>& N)
{
    const std::vector<std::string>& W = C.Words;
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
}

bool Viewer::ScriptNeedsScene(const viewer::ScriptCommand& C)
{
    if (Scene_) return true;
    Fail(Opt_.Script + ":" + std::to_string(C.Line) + ": " + C.Words[0] + " needs a scene");
    return false;
}

// scene, depth, camera, frame, move and turn here; place, destroy and brush in RunEditCommand; the
// settings and the rest in RunSettingCommand.
bool Viewer::RunCommand(const viewer::ScriptCommand& C, bool& Yield)
{
    const std::vector<std::string>& W = C.Words;
    const std::string& Cmd = W[0];
    std::vector<double> N;
    auto Numbers = [&](size_t From) { return ScriptNumbers(C, From, N); };
    auto NeedScene = [&] { return ScriptNeedsScene(C); };
    if (InWorld() && (Cmd == "scene" || Cmd == "depth" || Cmd == "camera" || Cmd == "settle" || Cmd == "fly" ||
                      Cmd == "place" || Cmd == "destroy" || Cmd == "brush" || Cmd == "save"))
        return RunWorldCommand(C, Yield);
    if (Cmd == "settle" || Cmd == "fly")
        return Fail(Opt_.Script + ":" + std::to_string(C.Line) + ": " + Cmd + " needs world mode (--world)"), false;
    if (Cmd == "scene")
    {
        uint32_t D = uint32_t(UiDepth_);
        if (W.size() == 3)
        {
            if (!Numbers(2)) return false;
            D = uint32_t(N[0]);
        }
        Request(W[1], D);
        ScriptLoadLine_ = C.Line;
        WaitLoad_ = Yield = true;
    }
    else if (Cmd == "depth")
    {
        if (!NeedScene() || !Numbers(1)) return false;
        Request(Scene_->Request.Name, uint32_t(N[0]));
        ScriptLoadLine_ = C.Line;
        WaitLoad_ = Yield = true;
    }
    else if (Cmd == "camera")
    {
        if (!Numbers(1)) return false;
        Cam_.Eye = {N[0], N[1], N[2]};
        Cam_.Target = {N[3], N[4], N[5]};
    }
    else if (Cmd == "frame")
    {
        std::string Why;
        if (!FrameScene(W.size() > 1 ? W[1] : "", Why))
            return Fail(Opt_.Script + ":" + std::to_string(C.Line) + ": frame: " + Why), false;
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
    else if (Cmd == "place" || Cmd == "destroy" || Cmd == "brush" || Cmd == "select" || Cmd == "copy" || Cmd == "paste")
        return RunEditCommand(C);
    else return RunSettingCommand(C, Yield);
    return true;
}

bool Viewer::RunEditCommand(const viewer::ScriptCommand& C)
{
    const std::vector<std::string>& W = C.Words;
    const std::string& Cmd = W[0];
    std::vector<double> N;
    auto Numbers = [&](size_t From) { return ScriptNumbers(C, From, N); };
    if (!ScriptNeedsScene(C)) return false;
    const std::string Where = Opt_.Script + ":" + std::to_string(C.Line) + ": ";
    if (Cmd == "select")
    {
        if (!Numbers(1)) return false;
        Select({int32_t(N[0]), int32_t(N[1]), int32_t(N[2])}, 0);
        Select({int32_t(N[3]), int32_t(N[4]), int32_t(N[5])}, 1);
        return true;
    }
    if (Cmd == "copy")
    {
        if (SelCorners_ < 2) return Fail(Where + "copy: select a box first"), false;
        return CopySelection();
    }
    if (Cmd == "paste")
    {
        double P[3];
        for (int I = 0; I < 3; ++I)
            if (!viewer::ParseNumber(W[size_t(I) + 1], P[I])) return Fail(Where + "'" + W[size_t(I) + 1] + "' is not a number"), false;
        static const char* kModes[] = {"replace", "union", "subtract"};
        int Mode = SBR_PASTE_UNION;
        if (W.size() == 5)
        {
            const auto* It = std::find_if(std::begin(kModes), std::end(kModes), [&](const char* S) { return W[4] == S; });
            if (It == std::end(kModes)) return Fail(Where + "paste: expected replace, union or subtract, got " + W[4]), false;
            Mode = int(It - std::begin(kModes));
        }
        if (!Clipboard_) return Fail(Where + "paste: nothing copied"), false;
        return PasteAt({int32_t(P[0]), int32_t(P[1]), int32_t(P[2])}, sbr_paste_mode(Mode));
    }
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
    return true;
}

bool Viewer::RunSettingCommand(const viewer::ScriptCommand& C, bool& Yield)
{
    const std::vector<std::string>& W = C.Words;
    const std::string& Cmd = W[0];
    std::vector<double> N;
    auto Numbers = [&](size_t From) { return ScriptNumbers(C, From, N); };
    auto NeedScene = [&] { return ScriptNeedsScene(C); };
    if (Cmd == "mode")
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
    else if (Cmd == "material" || Cmd == "palette") return RunPaletteCommand(C);
    else if (Cmd == "undo" || Cmd == "redo")
    {
        double Count = 1;
        if (W.size() == 2)
        {
            if (!Numbers(1)) return false;
            Count = N[0];
        }
        for (int I = 0; I < int(Count); ++I) Restore(Cmd == "redo");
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
    if (ScriptFailed_) return false;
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

} // namespace viewer
