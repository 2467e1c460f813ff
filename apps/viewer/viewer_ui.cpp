// What a frame draws: the scene (the library's GPU renderer into the window's framebuffer), the
// crosshair overlay, the settings window, and screenshots of the result.
#include "viewer.h"

#include <imgui.h>
#include <imgui_stdlib.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace viewer {
namespace {

std::string FormatBytes(uint64_t B)
{
    char Buf[64];
    if (B < 10 * 1024) std::snprintf(Buf, sizeof Buf, "%llu B", static_cast<unsigned long long>(B));
    else if (B < 10ull * 1024 * 1024) std::snprintf(Buf, sizeof Buf, "%.1f KiB", B / 1024.0);
    else std::snprintf(Buf, sizeof Buf, "%.1f MiB", B / (1024.0 * 1024.0));
    return Buf;
}

// Text cut from the left to at most Max characters, with "..." in front: a path keeps its file name.
std::string ShortenLeft(const std::string& Text, size_t Max)
{
    return Text.size() <= Max || Max < 4 ? Text : "..." + Text.substr(Text.size() - (Max - 3));
}

} // namespace

void Viewer::DrawScene()
{
    G_.Viewport(0, 0, Fbw_, Fbh_);
    G_.ClearColor(0.08f, 0.08f, 0.1f, 1.0f);
    G_.Clear(GL_COLOR_BUFFER_BIT);
    if (InWorld()) return DrawWorld();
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
    // The voxel's lowest corner and side in the camera's coordinates (world mode: voxels from the anchor).
    sbr_dvec3 Corner{};
    double Side = 1;
    if (InWorld())
    {
        sbr_lvec3 V{};
        if (!WorldPick(Cx, Cy, false, V)) return;
        Corner = {double(V.X - World_.Anchor.X), double(V.Y - World_.Anchor.Y), double(V.Z - World_.Anchor.Z)};
    }
    else
    {
        sbr_ivec3 V{};
        if (!Rd_ || !PickAt(Cx, Cy, false, V)) return;
        sbr_scene_info I{};
        SBR_GetSceneInfo(Scene_->Scene, &I);
        Corner = {I.Origin.X + V.X * I.VoxelSize, I.Origin.Y + V.Y * I.VoxelSize, I.Origin.Z + V.Z * I.VoxelSize};
        Side = I.VoxelSize;
    }
    ImVec2 P[8];
    for (int K = 0; K < 8; ++K)
    {
        const sbr_dvec3 W = Add(Corner, Mul(sbr_dvec3{double(K & 1), double((K >> 1) & 1), double((K >> 2) & 1)}, Side));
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
    // The window fits its content, 330 pixels wide, but never grows past the display: what does
    // not fit scrolls inside it.
    const ImVec2 Display = ImGui::GetIO().DisplaySize;
    const float Width = std::max(std::min(330.0f, Display.x - 20), 1.0f);
    ImGui::SetNextWindowSizeConstraints({Width, 0}, {Width, std::max(Display.y - 20, 1.0f)});
    ImGui::SetNextWindowBgAlpha(0.8f);
    ImGui::Begin("Sabre", nullptr, ImGuiWindowFlags_AlwaysAutoResize);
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
    if (!InWorld()) ImGui::TextWrapped("%s", RdInfo_.Renderer[0] ? RdInfo_.Renderer : "(no renderer yet)");
    if (Scene_)
    {
        ImGui::TextWrapped("%s, depth %u", Scene_->Request.Name.c_str(), Scene_->Request.Depth);
        ImGui::Text("%llu voxels, %llu nodes", static_cast<unsigned long long>(Stats_.Voxels),
                    static_cast<unsigned long long>(Stats_.Nodes));
        ImGui::Text("memory %s, GPU %s", FormatBytes(Stats_.TotalBytes).c_str(), FormatBytes(RdInfo_.GpuBytes).c_str());
        ImGui::Text("last upload: %llu blocks, %s", static_cast<unsigned long long>(LastUpdate_.BlocksUploaded),
                    FormatBytes(LastUpdate_.BytesUploaded).c_str());
    }
    if (!Error_.empty())
    {
        // At most five lines high (a long message scrolls), so the controls below stay in view.
        const ImGuiStyle& St = ImGui::GetStyle();
        const float Wrap = ImGui::GetContentRegionAvail().x - 2 * St.WindowPadding.x - St.ScrollbarSize;
        const float TextH = ImGui::CalcTextSize(Error_.c_str(), nullptr, false, std::max(Wrap, 1.0f)).y;
        ImGui::BeginChild("##error", {0, std::min(TextH, 5 * ImGui::GetTextLineHeight()) + 2 * St.WindowPadding.y}, true);
        ImGui::PushStyleColor(ImGuiCol_Text, IM_COL32(255, 110, 110, 255));
        ImGui::TextWrapped("%s", Error_.c_str());
        ImGui::PopStyleColor();
        ImGui::EndChild();
        if (ImGui::SmallButton("dismiss")) Error_.clear();
    }
    if (InWorld()) DrawWorldUi();
    else if (ImGui::CollapsingHeader("Scene", ImGuiTreeNodeFlags_DefaultOpen))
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
        ImGui::SliderInt("detail", &UiDepth_, 1, int(MaxDepth()));
        if (ImGui::IsItemDeactivatedAfterEdit() && viewer::HasDepth(Current)) Request(Current, uint32_t(UiDepth_));
        if (Loader_.Busy())
        {
            const double P = Loader_.Progress();
            const viewer::SceneRequest R = Loader_.Pending();
            char Label[128];
            std::snprintf(Label, sizeof Label, "building %s (depth %u)", ShortenLeft(R.Name, 40).c_str(), R.Depth);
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
        if (InWorld()) ImGui::TextWrapped("Edits go to the world's store (no undo, copy or paste).");
        else
        {
            std::snprintf(Label, sizeof Label, "Undo (%zu)", History_.Size());
            if (ImGui::Button(Label)) Undo();
            ImGui::SameLine();
            std::snprintf(Label, sizeof Label, "Redo (%zu)", History_.RedoSize());
            if (ImGui::Button(Label)) Redo();
            ImGui::SameLine();
            ImGui::Text("%.1f MiB", double(History_.Bytes()) / (1 << 20));
            if (SelCorners_ == 2)
                ImGui::Text("selection %d %d %d .. %d %d %d", Sel_[0].X, Sel_[0].Y, Sel_[0].Z, Sel_[1].X, Sel_[1].Y, Sel_[1].Z);
            if (Clipboard_) ImGui::Text("clipboard %d x %d x %d voxels", ClipSize_.X, ClipSize_.Y, ClipSize_.Z);
        }
    }
    if (!InWorld()) DrawPaletteUi();
    if (ImGui::CollapsingHeader("Render"))
    {
        ImGui::Combo("shading", &Shading_, "full\0depth\0normals\0albedo\0"); // sbr_shading order
        float Lod = float(Render_.LodPixels);
        if (ImGui::SliderFloat("lod pixels", &Lod, 0, 8)) Render_.LodPixels = Lod;
        bool Shadows = Render_.Shadows != 0;
        if (ImGui::Checkbox("shadows", &Shadows)) Render_.Shadows = Shadows;
    }
    if (ImGui::CollapsingHeader("Controls", ImGuiTreeNodeFlags_DefaultOpen))
        ImGui::TextWrapped("W A S D move, Space up, Left Shift down, Ctrl faster. Tab: mouse look (or hold the "
                           "middle button). Right mouse: place (brush: apply), left mouse: destroy. B: voxel/brush, "
                           "1 2 3: add/remove/paint, [ ]: size. Ctrl+Z or U: undo; Ctrl+Y or R: redo. X: a "
                           "selection corner, C: copy it, V: paste at the cursor. F: frame the scene. P or F12: "
                           "screenshot. H: hide UI.");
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

} // namespace viewer
