#include "edits.h"

#include <algorithm>
#include <cmath>

namespace viewer {
namespace {

std::string Message(const char* What, sbr_result R)
{
    std::string M = SBR_GetLastError();
    return std::string(What) + ": " + (M.empty() ? SBR_ResultString(R) : M);
}

EditBox Around(sbr_ivec3 V, int32_t R)
{
    EditBox B;
    B.Min = {V.X - R, V.Y - R, V.Z - R};
    B.Max = {V.X + R + 1, V.Y + R + 1, V.Z + R + 1};
    return B;
}

// V rounded down (Up: up) to a multiple of A (a power of two).
int32_t Align(int32_t V, int32_t A, bool Up) { return Up ? int32_t((int64_t(V) + A - 1) & ~int64_t(A - 1)) : V & ~(A - 1); }

} // namespace

uint64_t EditHistory::Bytes() const
{
    uint64_t N = 0;
    for (const UndoRecord& R : Records_) N += R.Bytes;
    for (const UndoRecord& R : Redo_) N += R.Bytes;
    return N;
}

bool EditHistory::Record(const sbr_svo* Scene, EditBox Box, const std::string& What, UndoRecord& Out, std::string& Error)
{
    sbr_scene_info I{};
    if (sbr_result E = SBR_GetSceneInfo(Scene, &I))
    {
        Error = Message("scene", E);
        return false;
    }
    const int32_t N = int32_t(1) << I.MaxDepth;
    Box.Min = {std::max(Align(Box.Min.X, kAlign, false), 0), std::max(Align(Box.Min.Y, kAlign, false), 0),
               std::max(Align(Box.Min.Z, kAlign, false), 0)};
    Box.Max = {std::min(Align(Box.Max.X, kAlign, true), N), std::min(Align(Box.Max.Y, kAlign, true), N),
               std::min(Align(Box.Max.Z, kAlign, true), N)};
    if (Box.Min.X >= Box.Max.X || Box.Min.Y >= Box.Max.Y || Box.Min.Z >= Box.Max.Z)
    {
        Error = What + ": outside the scene";
        return false;
    }
    Out = UndoRecord{};
    Out.What = What;
    Out.Box = Box;
    sbr_svo* Copy = nullptr;
    if (sbr_result E = SBR_CopyRegion(Scene, Box.Min, {Box.Max.X - 1, Box.Max.Y - 1, Box.Max.Z - 1}, &Copy))
    {
        Error = Message("copy for undo", E);
        return false;
    }
    Out.Region.reset(Copy);
    sbr_scene_stats St{};
    if (SBR_GetSceneStats(Copy, &St) == SBR_OK) Out.Bytes = St.TotalBytes;
    return true;
}

void EditHistory::Push(UndoRecord&& R)
{
    Redo_.clear();
    Records_.push_back(std::move(R));
    while (Records_.size() > kMaxRecords) Records_.pop_front();
}

sbr_result EditHistory::Insert(sbr_svo* Scene, sbr_ivec3 Voxel, uint32_t Colour, const sbr_channel_value* Values,
                               uint32_t Count, std::string& Error)
{
    UndoRecord R;
    if (!Record(Scene, Around(Voxel, 1), "place", R, Error)) return SBR_ERROR_INVALID_ARGUMENT;
    sbr_voxel_attr A{};
    A.Colour = Colour;
    if (sbr_result E = Count ? SBR_InsertVoxelValues(Scene, Voxel, Values, Count) : SBR_InsertVoxel(Scene, Voxel, &A))
    {
        Error = Message("place", E);
        return E;
    }
    Push(std::move(R));
    return SBR_OK;
}

sbr_result EditHistory::Delete(sbr_svo* Scene, sbr_ivec3 Voxel, std::string& Error)
{
    UndoRecord R;
    if (!Record(Scene, Around(Voxel, 1), "destroy", R, Error)) return SBR_ERROR_INVALID_ARGUMENT;
    if (sbr_result E = SBR_DeleteVoxel(Scene, Voxel))
    {
        Error = Message("destroy", E);
        return E;
    }
    Push(std::move(R));
    return SBR_OK;
}

sbr_result EditHistory::Brush(sbr_svo* Scene, const sbr_brush& B, uint64_t* OutChanged, std::string& Error)
{
    const double Reach = B.Shape == SBR_BRUSH_SPHERE ? B.Radius
                                                     : std::max({B.HalfExtent.X, B.HalfExtent.Y, B.HalfExtent.Z});
    if (B.World || !(Reach > 0) || Reach > kMaxBrushRadius || !std::isfinite(B.Centre.X) ||
        !std::isfinite(B.Centre.Y) || !std::isfinite(B.Centre.Z))
    {
        Error = "brush: the size must be in (0, " + std::to_string(kMaxBrushRadius) + "] voxels";
        return SBR_ERROR_INVALID_ARGUMENT;
    }
    // Voxels whose centre can be inside, grown by one for the neighbours whose normals change.
    const int32_t R = int32_t(std::ceil(Reach)) + 1;
    const sbr_ivec3 C = {int32_t(std::floor(B.Centre.X)), int32_t(std::floor(B.Centre.Y)), int32_t(std::floor(B.Centre.Z))};
    static const char* kOps[] = {"brush add", "brush remove", "brush paint"};
    UndoRecord Rec;
    if (!Record(Scene, Around(C, R), kOps[int(B.Op) % 3], Rec, Error)) return SBR_ERROR_INVALID_ARGUMENT;
    if (sbr_result E = SBR_ApplyBrush(Scene, &B, OutChanged))
    {
        Error = Message("brush", E);
        return E;
    }
    Push(std::move(Rec));
    return SBR_OK;
}

sbr_result EditHistory::Paste(sbr_svo* Scene, const sbr_svo* Region, sbr_ivec3 Size, sbr_ivec3 At, sbr_paste_mode Mode,
                              sbr_paste_result* OutResult, std::string& Error)
{
    if (!Region || Size.X <= 0 || Size.Y <= 0 || Size.Z <= 0 || Size.X > kMaxPaste || Size.Y > kMaxPaste || Size.Z > kMaxPaste)
    {
        Error = "paste: nothing copied, or a box over " + std::to_string(kMaxPaste) + " voxels on a side";
        return SBR_ERROR_INVALID_ARGUMENT;
    }
    // A paste near the scene's edge clips; a box outside it changes nothing and records nothing.
    EditBox Box;
    Box.Min = At;
    Box.Max = {At.X + Size.X, At.Y + Size.Y, At.Z + Size.Z};
    UndoRecord Rec;
    if (!Record(Scene, Box, "paste", Rec, Error)) return SBR_ERROR_OUT_OF_RANGE;
    if (sbr_result E = SBR_PasteRegion(Scene, Region, At, Mode, OutResult))
    {
        Error = Message("paste", E);
        return E;
    }
    Push(std::move(Rec));
    return SBR_OK;
}

bool EditHistory::Restore(sbr_svo* Scene, std::deque<UndoRecord>& From, std::deque<UndoRecord>& To, std::string& Error)
{
    UndoRecord& R = From.back();
    UndoRecord Now;
    if (!Record(Scene, R.Box, R.What, Now, Error)) return false;
    if (sbr_result E = SBR_PasteRegion(Scene, R.Region.get(), R.Box.Min, SBR_PASTE_REPLACE, nullptr))
    {
        Error = Message(&From == &Records_ ? "undo" : "redo", E);
        return false;
    }
    From.pop_back();
    To.push_back(std::move(Now));
    while (To.size() > kMaxRecords) To.pop_front();
    return true;
}

bool EditHistory::Undo(sbr_svo* Scene, std::string& Error)
{
    if (Records_.empty()) return false;
    Restore(Scene, Records_, Redo_, Error);
    return true;
}

bool EditHistory::Redo(sbr_svo* Scene, std::string& Error)
{
    if (Redo_.empty()) return false;
    Restore(Scene, Redo_, Records_, Error);
    return true;
}

} // namespace viewer
