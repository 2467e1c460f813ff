// Point queries: occupancy, leaf depth and attributes of one voxel.
#include "core/error.h"
#include <cstring>
#include "core/scene.h"

#include <cmath>

namespace sbr {

void ReadAttr(const sbr_svo& S, NodeRef R, uint32_t Oct, uint32_t& Colour, sbrv3& Normal)
{
    Colour = 0;
    Normal = sbrv3{0, 0, 0};
    const uint8_t* A = S.Attr(R, Oct);
    if (!A) return;
    uint32_t W;
    if (S.HasColour)
    {
        std::memcpy(&W, A + S.ColourOffset, 4);
        Colour = W;
    }
    if (S.HasNormal)
    {
        std::memcpy(&W, A + S.NormalOffset, 4);
        Normal = SBR_UnpackNormal(W);
    }
}

} // namespace sbr

extern "C" {

SBR_API sbr_result SBR_QueryVoxel(const sbr_svo* Scene, sbr_ivec3 V, sbr_voxel_info* Out)
{
    return sbr::Guard("SBR_QueryVoxel", [&]() -> sbr_result {
        if (!Scene || !Out) return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_QueryVoxel: %s is NULL", !Scene ? "Scene" : "OutInfo");
        const int64_t N = int64_t(1) << Scene->MaxDepth;
        if (V.X < 0 || V.Y < 0 || V.Z < 0 || V.X >= N || V.Y >= N || V.Z >= N)
            return sbr::Fail(SBR_ERROR_OUT_OF_RANGE, "SBR_QueryVoxel: voxel (%d, %d, %d) is outside the scene [0, %lld)",
                             V.X, V.Y, V.Z, (long long)N);
        *Out = sbr_voxel_info{};
        sbr::NodeRef R = Scene->Root;
        for (uint32_t Level = 0; Level < Scene->MaxDepth; ++Level)
        {
            const uint32_t Bit = Scene->MaxDepth - Level - 1;
            const uint32_t Oct = (uint32_t(V.X) >> Bit & 1u) | (uint32_t(V.Y) >> Bit & 1u) << 1 | (uint32_t(V.Z) >> Bit & 1u) << 2;
            const uint32_t Node = Scene->Node(R);
            if (sbr::NonLeafMask(Node) >> Oct & 1u)
            {
                R = Scene->Child(R, Oct);
                continue;
            }
            // Empty, or a leaf: the cell of this level holding the voxel.
            const int32_t Size = int32_t(1) << Bit;
            Out->Depth = Level + 1;
            Out->Leaf = sbr_box{{V.X & ~(Size - 1), V.Y & ~(Size - 1), V.Z & ~(Size - 1)}, Size};
            if (sbr::OccupiedMask(Node) >> Oct & 1u)
            {
                Out->Occupied = 1;
                sbr::ReadAttr(*Scene, R, Oct, Out->Colour, Out->Normal);
            }
            return SBR_OK;
        }
        return sbr::Fail(SBR_ERROR_INTERNAL, "SBR_QueryVoxel: tree deeper than MaxDepth");
    });
}

SBR_API sbr_result SBR_WorldToVoxel(const sbr_svo* Scene, sbr_dvec3 P, sbr_ivec3* Out)
{
    return sbr::Guard("SBR_WorldToVoxel", [&]() -> sbr_result {
        if (!Scene || !Out) return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_WorldToVoxel: %s is NULL", !Scene ? "Scene" : "OutVoxel");
        if (!std::isfinite(P.X) || !std::isfinite(P.Y) || !std::isfinite(P.Z))
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_WorldToVoxel: position is not finite");
        const double N = std::ldexp(1.0, int(Scene->MaxDepth));
        double C[3] = {(P.X - Scene->Origin.X) / Scene->VoxelSize, (P.Y - Scene->Origin.Y) / Scene->VoxelSize,
                       (P.Z - Scene->Origin.Z) / Scene->VoxelSize};
        for (double& X : C)
        {
            X = std::floor(X);
            if (X < 0 || X >= N)
                return sbr::Fail(SBR_ERROR_OUT_OF_RANGE, "SBR_WorldToVoxel: (%g, %g, %g) is outside the scene", P.X, P.Y, P.Z);
        }
        *Out = sbr_ivec3{int32_t(C[0]), int32_t(C[1]), int32_t(C[2])};
        return SBR_OK;
    });
}

} // extern "C"
