// SBR_CreateEmptyScene: a scene with a root and nothing below it, to be filled by edits.
#include "edit/edit.h"

#include <cmath>

using namespace sbr;

extern "C" {

SBR_API sbr_result SBR_CreateEmptyScene(const sbr_empty_scene_desc* Desc, sbr_svo** OutScene)
{
    return Guard("SBR_CreateEmptyScene", [&]() -> sbr_result {
        if (!OutScene) return Fail(SBR_ERROR_NULL_POINTER, "SBR_CreateEmptyScene: OutScene is NULL");
        *OutScene = nullptr;
        if (!Desc) return Fail(SBR_ERROR_NULL_POINTER, "SBR_CreateEmptyScene: Desc is NULL");
        if (Desc->MaxDepth < 1 || Desc->MaxDepth > SBR_MAX_DEPTH)
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_CreateEmptyScene: MaxDepth %u is outside 1..%d", Desc->MaxDepth, SBR_MAX_DEPTH);
        if (Desc->ScaleExponent < SBR_MIN_SCALE_EXPONENT || Desc->ScaleExponent > SBR_MAX_SCALE_EXPONENT)
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_CreateEmptyScene: ScaleExponent %d is outside %d..%d", Desc->ScaleExponent,
                        SBR_MIN_SCALE_EXPONENT, SBR_MAX_SCALE_EXPONENT);
        if (!(Desc->VoxelSize >= 0) || std::isinf(Desc->VoxelSize))
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_CreateEmptyScene: VoxelSize must be finite and >= 0");
        if (!std::isfinite(Desc->Origin.X) || !std::isfinite(Desc->Origin.Y) || !std::isfinite(Desc->Origin.Z))
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_CreateEmptyScene: Origin must be finite");
        if ((Desc->Allocator.Alloc == nullptr) != (Desc->Allocator.Free == nullptr))
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_CreateEmptyScene: give both Allocator.Alloc and Allocator.Free, or neither");
        Memory Mem;
        Mem.Hooks = Desc->Allocator;
        sbr_svo* S = new (Mem.Allocate(sizeof(sbr_svo), alignof(sbr_svo))) sbr_svo(Desc->Allocator);
        struct Owner
        {
            sbr_svo* S;
            ~Owner() { if (S) SBR_DestroyScene(S); }
        } Own{S};
        S->MaxDepth = Desc->MaxDepth;
        S->ScaleExponent = Desc->ScaleExponent;
        S->Origin = Desc->Origin;
        S->VoxelSize = Desc->VoxelSize > 0 ? Desc->VoxelSize : std::ldexp(1.0, Desc->ScaleExponent - int32_t(Desc->MaxDepth));
        S->HasColour = Desc->HasColour != 0;
        S->HasNormal = Desc->HasNormal != 0;
        S->AttrStride = 4 * (uint32_t(S->HasColour) + uint32_t(S->HasNormal));
        S->ColourOffset = 0;
        S->NormalOffset = S->HasColour ? 4 : 0;
        uint32_t B = S->NewBlock();
        S->Blocks[B]->NextFreeSlot = 1;
        S->Blocks[B]->Entries[0] = 0;
        if (S->AttrStride)
        {
            S->Blocks[B]->GroupBase.push_back(0);
            ClearGroupTail(*S->Blocks[B]);
        }
        S->Root = NodeRef{B, 0};
        *OutScene = S;
        Own.S = nullptr;
        return SBR_OK;
    });
}

} // extern "C"
