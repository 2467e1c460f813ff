// Listing a scene's voxels: every occupied finest voxel with its attributes, in Morton order.
#include "core/error.h"
#include "core/scene.h"

#include <vector>

namespace sbr {
namespace {

// Calls Emit(x, y, z, node, octant) for every finest voxel of the tree, in increasing Morton code
// (depth-first in octant order; a coarse leaf gives all its voxels, in Morton order inside it).
template <typename F>
void ForEachVoxel(const sbr_svo& S, F&& Emit)
{
    struct Item
    {
        NodeRef R;
        int32_t X, Y, Z, Size;
        int32_t Oct; // -1: the node at R; 0..7: leaf octant Oct of the node at R
    };
    std::vector<Item> Stack{{S.Root, 0, 0, 0, int32_t(1) << S.MaxDepth, -1}};
    while (!Stack.empty())
    {
        const Item It = Stack.back();
        Stack.pop_back();
        const uint32_t Word = S.Node(It.R);
        const int32_t H = It.Size / 2;
        // Children are pushed last octant first, so that they come off the stack in octant order;
        // a leaf octant is an item of its own, emitted when it comes off.
        for (int32_t Oct = 7; Oct >= 0; --Oct)
        {
            if (!(OccupiedMask(Word) >> Oct & 1u)) continue;
            const int32_t X = It.X + (Oct & 1) * H, Y = It.Y + (Oct >> 1 & 1) * H, Z = It.Z + (Oct >> 2) * H;
            if (LeafMask(Word) >> Oct & 1u)
                Stack.push_back({It.R, X, Y, Z, H, Oct});
            else
                Stack.push_back({S.Child(It.R, uint32_t(Oct)), X, Y, Z, H, -1});
        }
        // Leaves sit on the stack above their later siblings: pop them while they are on top.
        while (!Stack.empty() && Stack.back().Oct >= 0)
        {
            const Item L = Stack.back();
            Stack.pop_back();
            const uint64_t Side = uint64_t(L.Size), Cells = Side * Side * Side;
            for (uint64_t M = 0; M < Cells; ++M)
            {
                const sbr_ivec3 V = SBR_MortonDecode(M);
                Emit(L.X + V.X, L.Y + V.Y, L.Z + V.Z, L.R, uint32_t(L.Oct));
            }
        }
    }
}

} // namespace
} // namespace sbr

extern "C" {

SBR_API sbr_result SBR_GetVoxels(const sbr_svo* Scene, const sbr_voxel_list_out* Out, size_t Capacity,
                                 size_t* OutCount)
{
    return sbr::Guard("SBR_GetVoxels", [&]() -> sbr_result {
        if (!Scene || !OutCount)
            return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_GetVoxels: %s is NULL", !Scene ? "Scene" : "OutCount");
        sbr_scene_stats St{};
        if (sbr_result R = SBR_GetSceneStats(Scene, &St)) return R;
        *OutCount = size_t(St.Voxels);
        if (!Out || (!Out->Voxels && !Out->Colours && !Out->Normals)) return SBR_OK;
        if (Capacity < St.Voxels)
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_GetVoxels: Capacity %zu is below the %llu voxels of the scene",
                             Capacity, (unsigned long long)St.Voxels);
        size_t I = 0;
        sbr::ForEachVoxel(*Scene, [&](int32_t X, int32_t Y, int32_t Z, sbr::NodeRef R, uint32_t Oct) {
            if (Out->Voxels) Out->Voxels[I] = sbr_ivec3{X, Y, Z};
            if (Out->Colours || Out->Normals)
            {
                uint32_t C;
                sbrv3 N;
                sbr::ReadAttr(*Scene, R, Oct, C, N);
                if (Out->Colours) Out->Colours[I] = C;
                if (Out->Normals) Out->Normals[I] = N;
            }
            ++I;
        });
        if (I != St.Voxels)
            return sbr::Fail(SBR_ERROR_INTERNAL, "SBR_GetVoxels: listed %zu voxels of %llu", I,
                             (unsigned long long)St.Voxels);
        return SBR_OK;
    });
}

} // extern "C"
