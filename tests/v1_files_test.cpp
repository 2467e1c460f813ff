// Old files load: the version 1 scene files in tests/data (tests/v1_fixtures.h) load to the scene
// today's library builds from the same description, voxel for voxel and pixel for pixel (CPU
// renders with and without level of detail, so interior records are compared too).
#include "v1_fixtures.h"

#include "core/node.h"

#include <gtest/gtest.h>

#include <cstring>
#include <memory>
#include <string>
#include <vector>

namespace {

struct SceneDeleter
{
    void operator()(sbr_svo* S) const { SBR_DestroyScene(S); }
};
using ScenePtr = std::unique_ptr<sbr_svo, SceneDeleter>;

std::string FixturePath(int K)
{
    const char* Suffix = sbr::kEntriesPerBlock == 64 ? "_tiny" : "";
    return std::string(SABRE_SOURCE_DIR) + "/tests/data/" + v1fixture::Stem(K) + Suffix + ".svo";
}

std::vector<uint8_t> Render(const sbr_svo* S, sbr_shading Shading, double LodPixels)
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

class V1Files : public ::testing::TestWithParam<int> {};

TEST_P(V1Files, LoadsToTheSceneTodaysLibraryBuilds)
{
    const int K = GetParam();
    const std::string Path = FixturePath(K);
    sbr_scene_file_info FI{};
    ASSERT_EQ(SBR_ReadSceneFileInfo(Path.c_str(), &FI), SBR_OK) << SBR_GetLastError();
    if (FI.EntriesPerBlock != sbr::kEntriesPerBlock)
        GTEST_SKIP() << Path << " holds " << FI.EntriesPerBlock << " nodes per block, this build "
                     << sbr::kEntriesPerBlock;
    EXPECT_EQ(FI.FormatVersion, 1u); // stays a version 1 file whatever the writer writes now
    EXPECT_EQ(FI.MaxDepth, v1fixture::kDepth);
    EXPECT_EQ(FI.HasColour, K == v1fixture::ColourNormal ? 1u : 0u);
    EXPECT_EQ(FI.HasNormal, K == v1fixture::ColourNormal ? 1u : 0u);

    sbr_svo* Raw = nullptr;
    sbr_load_options LO{};
    LO.FullValidation = 1;
    ASSERT_EQ(SBR_LoadScene(Path.c_str(), &LO, &Raw), SBR_OK) << SBR_GetLastError();
    ScenePtr Loaded(Raw);
    ASSERT_EQ(v1fixture::Build(K, &Raw), SBR_OK) << SBR_GetLastError();
    ScenePtr Fresh(Raw);
    ASSERT_EQ(SBR_ValidateScene(Loaded.get()), SBR_OK) << SBR_GetLastError();

    sbr_scene_info A{}, B{};
    ASSERT_EQ(SBR_GetSceneInfo(Loaded.get(), &A), SBR_OK);
    ASSERT_EQ(SBR_GetSceneInfo(Fresh.get(), &B), SBR_OK);
    EXPECT_EQ(A.MaxDepth, B.MaxDepth);
    EXPECT_EQ(A.ScaleExponent, B.ScaleExponent);
    EXPECT_EQ(A.Origin.X, B.Origin.X);
    EXPECT_EQ(A.Origin.Y, B.Origin.Y);
    EXPECT_EQ(A.Origin.Z, B.Origin.Z);
    EXPECT_EQ(A.VoxelSize, B.VoxelSize);
    EXPECT_EQ(A.HasColour, B.HasColour);
    EXPECT_EQ(A.HasNormal, B.HasNormal);

    // Every voxel: occupancy, leaf, colour and normal, exactly.
    const int32_t N = 1 << v1fixture::kDepth;
    uint64_t Occupied = 0, Mismatches = 0;
    for (int32_t Z = 0; Z < N; ++Z)
        for (int32_t Y = 0; Y < N; ++Y)
            for (int32_t X = 0; X < N; ++X)
            {
                sbr_voxel_info P{}, Q{};
                ASSERT_EQ(SBR_QueryVoxel(Loaded.get(), {X, Y, Z}, &P), SBR_OK);
                ASSERT_EQ(SBR_QueryVoxel(Fresh.get(), {X, Y, Z}, &Q), SBR_OK);
                Occupied += P.Occupied;
                const bool Same = P.Occupied == Q.Occupied && P.Depth == Q.Depth &&
                                  std::memcmp(&P.Leaf, &Q.Leaf, sizeof(P.Leaf)) == 0 && P.Colour == Q.Colour &&
                                  std::memcmp(&P.Normal, &Q.Normal, sizeof(P.Normal)) == 0;
                if (!Same && Mismatches++ < 5) ADD_FAILURE() << "voxel (" << X << ", " << Y << ", " << Z << ") differs";
            }
    EXPECT_EQ(Mismatches, 0u);
    EXPECT_GT(Occupied, 1000u);

    // Renders through the interior records (level of detail) and to the leaves.
    for (double Lod : {0.0, 3.0})
        for (sbr_shading Sh : {SBR_SHADING_ALBEDO, SBR_SHADING_NORMALS, SBR_SHADING_FULL})
            EXPECT_TRUE(Render(Loaded.get(), Sh, Lod) == Render(Fresh.get(), Sh, Lod))
                << "shading " << int(Sh) << ", lod " << Lod;
}

INSTANTIATE_TEST_SUITE_P(Fixtures, V1Files, ::testing::Values(int(v1fixture::ColourNormal), int(v1fixture::Geometry)),
                         [](const ::testing::TestParamInfo<int>& I) {
                             return std::string(I.param == v1fixture::ColourNormal ? "ColourNormal" : "Geometry");
                         });

} // namespace
