// The viewer's input: keys, mouse buttons and movement, and the edits they make (a voxel or a
// brush at the picked slot, copy and paste of a box, undo and redo), each followed by the
// incremental GPU update.
#include "viewer.h"

#include <imgui.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>

namespace viewer {
namespace {

// The brush colour is sRGB, as the colour picker and the script's `colour R G B` give it; the
// scene stores linear colours.
uint32_t PackColour(const float C[3]) { return SBR_PackColour(SBR_ColourFromSRGB({C[0], C[1], C[2]})); }

} // namespace

bool Viewer::PickAt(double X, double Y, bool Free, sbr_ivec3& Out)
{
    if (!Scene_) return false;
    uint32_t Found = 0;
    const sbr_dvec3 D = RayThrough(View_, X, Y);
    const sbr_result R = Free ? SBR_GetNearestFreeSlot(Scene_->Scene, View_.Position, D, &Found, &Out)
                              : SBR_GetNearestLeafSlot(Scene_->Scene, View_.Position, D, &Found, &Out);
    return R == SBR_OK && Found;
}

void Viewer::EditVoxel(sbr_ivec3 V, bool Place)
{
    std::string Error;
    sbr_channel_value Values[2];
    const uint32_t Count = viewer::MaterialValues(Scene_->Materials, uint32_t(BrushMaterial_), PackColour(Colour_), Values);
    const sbr_result R = Place ? History_.Insert(Scene_->Scene, V, PackColour(Colour_), Values, Count, Error)
                               : History_.Delete(Scene_->Scene, V, Error);
    if (R != SBR_OK) return Fail(Error);
    if (Place && Count) ++Scene_->Materials.Records[BrushMaterial_];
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
    // With a material channel the brush writes the brush material (and the colour) as values.
    sbr_channel_value Values[2];
    B.ValueCount = viewer::MaterialValues(Scene_->Materials, uint32_t(BrushMaterial_), B.Colour, Values);
    B.Values = B.ValueCount ? Values : nullptr;
    uint64_t Changed = 0;
    std::string Error;
    if (History_.Brush(Scene_->Scene, B, &Changed, Error) != SBR_OK) return Fail(Error);
    if (B.ValueCount && B.Op != SBR_BRUSH_REMOVE) Scene_->Materials.Records[BrushMaterial_] += Changed;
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
    if (InWorld())
    {
        WorldEditAt(X, Y, Place);
        return;
    }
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

void Viewer::Undo() { Restore(false); }
void Viewer::Redo() { Restore(true); }

void Viewer::Restore(bool Redo)
{
    if (InWorld()) return Note("undo and redo: not in world mode (edits go straight to the world's store)");
    if (!Scene_) return;
    std::string Error;
    const auto& Records = Redo ? History_.RedoRecords() : History_.Records();
    const std::string What = Records.empty() ? "" : Records.back().What;
    if (!(Redo ? History_.Redo(Scene_->Scene, Error) : History_.Undo(Scene_->Scene, Error)))
        return Note(Redo ? "nothing to redo" : "nothing to undo");
    if (!Error.empty()) Fail(Error);
    else Note((Redo ? "redid " : "undid ") + What);
    SyncGpu();
}

void Viewer::Select(sbr_ivec3 V, int Which)
{
    const int I = Which >= 0 ? Which : SelNext_;
    Sel_[I] = V;
    SelNext_ = 1 - I;
    SelCorners_ = std::max(SelCorners_, I + 1);
    char Buf[96];
    std::snprintf(Buf, sizeof Buf, "selection corner %d at voxel %d %d %d", I + 1, V.X, V.Y, V.Z);
    Note(Buf);
}

bool Viewer::CopySelection()
{
    if (!Scene_ || SelCorners_ < 2)
    {
        Note("copy: select a box first (X at two corners)");
        return false;
    }
    const sbr_ivec3 Lo = {std::min(Sel_[0].X, Sel_[1].X), std::min(Sel_[0].Y, Sel_[1].Y), std::min(Sel_[0].Z, Sel_[1].Z)};
    const sbr_ivec3 Hi = {std::max(Sel_[0].X, Sel_[1].X), std::max(Sel_[0].Y, Sel_[1].Y), std::max(Sel_[0].Z, Sel_[1].Z)};
    const sbr_ivec3 Size = {Hi.X - Lo.X + 1, Hi.Y - Lo.Y + 1, Hi.Z - Lo.Z + 1};
    if (Size.X > viewer::EditHistory::kMaxPaste || Size.Y > viewer::EditHistory::kMaxPaste || Size.Z > viewer::EditHistory::kMaxPaste)
    {
        Fail("copy: the box is over " + std::to_string(viewer::EditHistory::kMaxPaste) + " voxels on a side");
        return false;
    }
    sbr_svo* Copy = nullptr;
    if (SBR_CopyRegion(Scene_->Scene, Lo, Hi, &Copy) != SBR_OK)
    {
        Fail(std::string("copy: ") + SBR_GetLastError());
        return false;
    }
    Clipboard_.reset(Copy);
    ClipSize_ = Size;
    char Buf[128];
    std::snprintf(Buf, sizeof Buf, "copied %d x %d x %d voxels at %d %d %d", Size.X, Size.Y, Size.Z, Lo.X, Lo.Y, Lo.Z);
    Note(Buf);
    return true;
}

bool Viewer::PasteAt(sbr_ivec3 V, sbr_paste_mode Mode)
{
    if (!Scene_) return false;
    if (!Clipboard_)
    {
        Note("paste: nothing copied (C copies the selection)");
        return false;
    }
    std::string Error;
    sbr_paste_result R{};
    if (History_.Paste(Scene_->Scene, Clipboard_.get(), ClipSize_, V, Mode, &R, Error) != SBR_OK)
    {
        Fail(Error);
        return false;
    }
    ++Edits_;
    static const char* kModes[] = {"replace", "union", "subtract"};
    char Buf[128];
    std::snprintf(Buf, sizeof Buf, "pasted (%s) at voxel %d %d %d: %llu voxels changed%s", kModes[int(Mode) % 3], V.X, V.Y, V.Z,
                  static_cast<unsigned long long>(R.VoxelsChanged), R.Clipped ? ", clipped" : "");
    Note(Buf);
    SyncGpu();
    return true;
}

bool Viewer::CursorPixel(double& X, double& Y)
{
    if (!Scene_ && !InWorld()) return false;
    X = Fbw_ / 2.0, Y = Fbh_ / 2.0; // the crosshair while looking around
    if (!Captured_)
    {
        int Ww = 1, Wh = 1;
        glfwGetCursorPos(Window_, &X, &Y);
        glfwGetWindowSize(Window_, &Ww, &Wh);
        X *= double(Fbw_) / std::max(Ww, 1);
        Y *= double(Fbh_) / std::max(Wh, 1);
    }
    return true;
}

// Edits reach the GPU incrementally: only the ranges the edits wrote are uploaded, of every
// channel (SBR_TakeBlockRanges; a compaction re-lays every block: all are sent), and a palette
// change alone sends only the palette.
void Viewer::SyncGpu()
{
    if (!Scene_ || !Rd_) return;
    sbr_change_info Ci{};
    if (SBR_TakeBlockRanges(Scene_->Scene, nullptr, 0, &Ci) != SBR_OK) return Fail(SBR_GetLastError());
    std::vector<sbr_block_range> Ranges(Ci.ChangedBlocks);
    if (SBR_TakeBlockRanges(Scene_->Scene, Ranges.data(), Ranges.size(), &Ci) != SBR_OK) return Fail(SBR_GetLastError());
    if (!Ci.Relaid && Ranges.empty() && !Ci.RootChanged && !Ci.PaletteChanged) return;
    const sbr_result R = Ci.Relaid ? SBR_UpdateRenderData(Rd_, Scene_->Scene, nullptr, 0, &LastUpdate_)
                                   : SBR_UpdateRenderDataBlockRanges(Rd_, Scene_->Scene, Ranges.data(), Ranges.size(), 0,
                                                                     &LastUpdate_);
    if (R != SBR_OK) return Fail(std::string("GPU update: ") + SBR_GetLastError());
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
    else if ((Key == GLFW_KEY_Z && (Mods & GLFW_MOD_CONTROL) && (Mods & GLFW_MOD_SHIFT)) || (Key == GLFW_KEY_Y && (Mods & GLFW_MOD_CONTROL)) ||
             Key == GLFW_KEY_R)
        Redo();
    else if ((Key == GLFW_KEY_Z && (Mods & GLFW_MOD_CONTROL)) || Key == GLFW_KEY_U) Undo();
    else if ((Key == GLFW_KEY_X || Key == GLFW_KEY_V || Key == GLFW_KEY_C) && InWorld())
        Note("copy and paste: not in world mode (the world API has no region copy)");
    else if (Key == GLFW_KEY_X || Key == GLFW_KEY_V) // a selection corner at the leaf, a paste at the free slot
    {
        double X = 0, Y = 0;
        sbr_ivec3 V{};
        if (!CursorPixel(X, Y) || !PickAt(X, Y, Key == GLFW_KEY_V, V)) return Note("nothing under the cursor");
        if (Key == GLFW_KEY_X) Select(V, -1);
        else PasteAt(V, SBR_PASTE_UNION);
    }
    else if (Key == GLFW_KEY_C) CopySelection();
    else if (Key == GLFW_KEY_F12 || Key == GLFW_KEY_P)
    {
        char Name[64];
        const std::time_t T = std::time(nullptr);
        std::strftime(Name, sizeof Name, "sabre_%Y%m%d_%H%M%S.png", std::localtime(&T));
        PendingShot_ = Name;
    }
    else if (Key == GLFW_KEY_H) UiVisible_ = !UiVisible_;
    else if (Key == GLFW_KEY_F)
    {
        std::string Why;
        if (!FrameScene("", Why)) Fail("frame: " + Why);
    }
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
    if (Action != GLFW_PRESS || (!Scene_ && !InWorld())) return;
    if (!Captured_ && ImGui::GetIO().WantCaptureMouse) return;
    if (Button != GLFW_MOUSE_BUTTON_LEFT && Button != GLFW_MOUSE_BUTTON_RIGHT) return;
    double X = 0, Y = 0;
    if (CursorPixel(X, Y)) EditAt(X, Y, Button == GLFW_MOUSE_BUTTON_RIGHT);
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
    // W A S D along the view (flattened), Space up (the model's up axis), Left Shift down; speed by the scene's size.
    double Side = InWorld() ? 256 : 1; // a world: voxels
    if (Scene_ && !InWorld())
    {
        sbr_scene_info I{};
        SBR_GetSceneInfo(Scene_->Scene, &I);
        Side = I.VoxelSize * std::ldexp(1.0, int(I.MaxDepth));
    }
    double Speed = 0.35 * Side * Dt;
    if (glfwGetKey(Window_, GLFW_KEY_LEFT_CONTROL) == GLFW_PRESS) Speed *= 4;
    double Yaw = 0, Pitch = 0;
    Cam_.Angles(Yaw, Pitch);
    const sbr_dvec3 F = Cam_.FromModel({std::sin(Yaw), 0, std::cos(Yaw)}),
                    R = Cam_.FromModel({-std::cos(Yaw), 0, std::sin(Yaw)});
    sbr_dvec3 D{0, 0, 0};
    auto Key = [&](int K) { return glfwGetKey(Window_, K) == GLFW_PRESS; };
    if (Key(GLFW_KEY_W)) D = Add(D, F);
    if (Key(GLFW_KEY_S)) D = Sub(D, F);
    if (Key(GLFW_KEY_D)) D = Add(D, R);
    if (Key(GLFW_KEY_A)) D = Sub(D, R);
    if (Key(GLFW_KEY_SPACE)) D = Add(D, Cam_.Up());
    if (Key(GLFW_KEY_LEFT_SHIFT)) D = Sub(D, Cam_.Up());
    if (D.X != 0 || D.Y != 0 || D.Z != 0) Cam_.Move(Mul(D, Speed / std::sqrt(Dot(D, D))));
}

} // namespace viewer
