// Scene comparison the tests share: two scenes equal in their info, in every voxel (occupancy,
// leaf box, colour and normal, bit for bit) and in their voxel, leaf and node counts; and a CPU
// render framing a scene's occupied bounds, to compare two scenes' pixels.
#pragma once

#include "sabre/sabre.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <vector>

namespace sbr_test {

inline void ExpectSameVoxels(const sbr_svo* A, const sbr_svo* B)
{
    sbr_scene_info IA, IB;
    ASSERT_EQ(SBR_GetSceneInfo(A, &IA), SBR_OK);
    ASSERT_EQ(SBR_GetSceneInfo(B, &IB), SBR_OK);
    ASSERT_EQ(IA.MaxDepth, IB.MaxDepth);
    EXPECT_EQ(IA.ScaleExponent, IB.ScaleExponent);
    EXPECT_EQ(IA.VoxelSize, IB.VoxelSize);
    EXPECT_EQ(IA.Origin.X, IB.Origin.X);
    EXPECT_EQ(IA.Origin.Y, IB.Origin.Y);
    EXPECT_EQ(IA.Origin.Z, IB.Origin.Z);
    EXPECT_EQ(IA.HasColour, IB.HasColour);
    EXPECT_EQ(IA.HasNormal, IB.HasNormal);
    const int32_t N = 1 << IA.MaxDepth;
    uint64_t Diff = 0;
    for (int32_t Z = 0; Z < N; ++Z)
        for (int32_t Y = 0; Y < N; ++Y)
            for (int32_t X = 0; X < N; ++X)
            {
                sbr_voxel_info VA, VB;
                ASSERT_EQ(SBR_QueryVoxel(A, {X, Y, Z}, &VA), SBR_OK);
                ASSERT_EQ(SBR_QueryVoxel(B, {X, Y, Z}, &VB), SBR_OK);
                Diff += VA.Occupied != VB.Occupied || VA.Depth != VB.Depth || VA.Colour != VB.Colour ||
                        std::memcmp(&VA.Normal, &VB.Normal, sizeof(sbrv3)) != 0 ||
                        std::memcmp(&VA.Leaf, &VB.Leaf, sizeof(sbr_box)) != 0;
            }
    EXPECT_EQ(Diff, 0u);
    sbr_scene_stats SA, SB;
    ASSERT_EQ(SBR_GetSceneStats(A, &SA), SBR_OK);
    ASSERT_EQ(SBR_GetSceneStats(B, &SB), SBR_OK);
    EXPECT_EQ(SA.Voxels, SB.Voxels);
    EXPECT_EQ(SA.Leaves, SB.Leaves);
    EXPECT_EQ(SA.Nodes, SB.Nodes);
}

// A 96 x 72 CPU render of S's occupied bounds (through the interior records at LodPixels > 0).
inline std::vector<uint8_t> RenderFramed(const sbr_svo* S, sbr_shading Shading, double LodPixels)
{
    sbr_occupied_bounds B{};
    EXPECT_EQ(SBR_GetOccupiedBounds(S, &B), SBR_OK);
    sbr_view_data V{};
    V.Width = 96, V.Height = 72;
    EXPECT_EQ(SBR_FrameView(&V, B.Min, B.Max, {-0.6, -0.5, -1.0}, {0, 1, 0}, 0.95), SBR_OK);
    sbr_render_options O{};
    O.Shading = Shading;
    O.LodPixels = LodPixels;
    O.Threads = 1;
    std::vector<uint8_t> Pixels(size_t(V.Width) * V.Height * 4);
    sbr_render_stats Stats{};
    EXPECT_EQ(SBR_RenderImageCPU(S, &V, &O, Pixels.data(), nullptr, &Stats), SBR_OK) << SBR_GetLastError();
    EXPECT_GT(Stats.Hits, 0u);
    return Pixels;
}

} // namespace sbr_test
