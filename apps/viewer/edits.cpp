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

bool SameNormal(const sbrv3& A, const sbrv3& B)
{
    return std::fabs(A.X - B.X) < 1e-4f && std::fabs(A.Y - B.Y) < 1e-4f && std::fabs(A.Z - B.Z) < 1e-4f;
}

EditBox Around(sbr_ivec3 V, int32_t R)
{
    EditBox B;
    B.Min = {V.X - R, V.Y - R, V.Z - R};
    B.Max = {V.X + R + 1, V.Y + R + 1, V.Z + R + 1};
    return B;
}

} // namespace

bool EditHistory::Record(const sbr_svo* Scene, EditBox Box, const std::string& What, UndoRecord& Out,
                         std::string& Error)
{
    sbr_scene_info I{};
    if (sbr_result E = SBR_GetSceneInfo(Scene, &I))
    {
        Error = Message("scene", E);
        return false;
    }
    const int32_t N = int32_t(1) << I.MaxDepth;
    Box.Min = {std::max(Box.Min.X, 0), std::max(Box.Min.Y, 0), std::max(Box.Min.Z, 0)};
    Box.Max = {std::min(Box.Max.X, N), std::min(Box.Max.Y, N), std::min(Box.Max.Z, N)};
    Out = UndoRecord{};
    Out.What = What;
    Out.Box = Box;
    for (int32_t Z = Box.Min.Z; Z < Box.Max.Z; ++Z)
        for (int32_t Y = Box.Min.Y; Y < Box.Max.Y; ++Y)
            for (int32_t X = Box.Min.X; X < Box.Max.X; ++X)
            {
                sbr_voxel_info V{};
                if (sbr_result E = SBR_QueryVoxel(Scene, {X, Y, Z}, &V))
                {
                    Error = Message("query", E);
                    return false;
                }
                if (!V.Occupied) continue;
                Out.Voxels.push_back({X, Y, Z});
                Out.Infos.push_back(V);
            }
    return true;
}

void EditHistory::Push(UndoRecord&& R)
{
    Records_.push_back(std::move(R));
    while (Records_.size() > kMaxRecords) Records_.pop_front();
}

sbr_result EditHistory::Insert(sbr_svo* Scene, sbr_ivec3 Voxel, uint32_t Colour, std::string& Error)
{
    UndoRecord R;
    if (!Record(Scene, Around(Voxel, 1), "place", R, Error)) return SBR_ERROR_INVALID_ARGUMENT;
    sbr_voxel_attr A{};
    A.Colour = Colour;
    if (sbr_result E = SBR_InsertVoxel(Scene, Voxel, &A))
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

bool EditHistory::Undo(sbr_svo* Scene, std::string& Error)
{
    if (Records_.empty()) return false;
    UndoRecord R = std::move(Records_.back());
    Records_.pop_back();
    // 1. Empty what was empty before (records are sorted by z, y, x as they were gathered).
    size_t K = 0;
    const EditBox& B = R.Box;
    for (int32_t Z = B.Min.Z; Z < B.Max.Z; ++Z)
        for (int32_t Y = B.Min.Y; Y < B.Max.Y; ++Y)
            for (int32_t X = B.Min.X; X < B.Max.X; ++X)
            {
                const bool WasOccupied = K < R.Voxels.size() && R.Voxels[K].X == X && R.Voxels[K].Y == Y &&
                                         R.Voxels[K].Z == Z;
                if (WasOccupied)
                {
                    ++K;
                    continue;
                }
                sbr_voxel_info Now{};
                if (SBR_QueryVoxel(Scene, {X, Y, Z}, &Now) == SBR_OK && Now.Occupied)
                    if (sbr_result E = SBR_DeleteVoxel(Scene, {X, Y, Z}))
                    {
                        Error = Message("undo", E);
                        return true;
                    }
            }
    // 2. Then put back every voxel that was occupied, where it differs (the deletes above may have
    // re-derived the normals of their neighbours).
    for (size_t I = 0; I < R.Voxels.size(); ++I)
    {
        const sbr_voxel_info& Was = R.Infos[I];
        sbr_voxel_info Now{};
        if (SBR_QueryVoxel(Scene, R.Voxels[I], &Now) != SBR_OK) continue;
        if (Now.Occupied && Now.Colour == Was.Colour && SameNormal(Now.Normal, Was.Normal)) continue;
        sbr_voxel_attr A{};
        A.Colour = Was.Colour;
        A.Normal = Was.Normal;
        if (sbr_result E = SBR_InsertVoxel(Scene, R.Voxels[I], &A))
        {
            Error = Message("undo", E);
            return true;
        }
    }
    return true;
}

} // namespace viewer
