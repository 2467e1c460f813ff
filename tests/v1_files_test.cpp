// Old files load: the version 1 scene files in tests/data (tests/v1_fixtures.h) load to the scene
// today's library builds from the same description, voxel for voxel (info, occupancy, leaf, colour
// and normal bit for bit; tests/scene_compare.h) and pixel for pixel (CPU renders with and without
// level of detail, so interior records are compared too).
#include "v1_fixtures.h"

#include "core/node.h"
#include "scene_compare.h"
#include "test_scenes.h"

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace {

using sbr_test::ExpectSameVoxels;
using Scene = sbr_test::SceneHandle;

std::string FixturePath(int K)
{
    const char* Suffix = sbr::kEntriesPerBlock == 64 ? "_tiny" : "";
    return std::string(SABRE_SOURCE_DIR) + "/tests/data/" + v1fixture::Stem(K) + Suffix + ".svo";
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
    const Scene Loaded(Raw);
    ASSERT_EQ(v1fixture::Build(K, &Raw), SBR_OK) << SBR_GetLastError();
    const Scene Fresh(Raw);
    ASSERT_EQ(SBR_ValidateScene(Loaded.S), SBR_OK) << SBR_GetLastError();

    ExpectSameVoxels(Loaded.S, Fresh.S);
    sbr_scene_stats Stats{};
    ASSERT_EQ(SBR_GetSceneStats(Loaded.S, &Stats), SBR_OK);
    EXPECT_GT(Stats.Voxels, 1000u);

    // The writer still writes exactly these bytes for these scenes when asked for version 1.
    sbr_save_options SO{};
    SO.Version = 1;
    size_t Size = 0;
    ASSERT_EQ(SBR_SaveSceneToMemoryWithOptions(Fresh.S, &SO, nullptr, 0, &Size), SBR_OK);
    std::vector<uint8_t> Written(Size);
    ASSERT_EQ(SBR_SaveSceneToMemoryWithOptions(Fresh.S, &SO, Written.data(), Size, &Size), SBR_OK) << SBR_GetLastError();
    std::ifstream F(Path, std::ios::binary);
    const std::vector<uint8_t> File((std::istreambuf_iterator<char>(F)), std::istreambuf_iterator<char>());
    EXPECT_EQ(File.size(), FI.FileBytes);
    EXPECT_TRUE(Written == File) << "today's writer no longer writes " << Path;

    // Saved again in version 2 (the default), it loads to the same scene; the file drops the
    // per-node offsets (4 bytes a node with attributes) and gains 256 header bytes and the channel
    // table (a count and 80 bytes per channel).
    ASSERT_EQ(SBR_SaveSceneToMemory(Loaded.S, nullptr, 0, &Size), SBR_OK) << SBR_GetLastError();
    std::vector<uint8_t> V2(Size);
    ASSERT_EQ(SBR_SaveSceneToMemory(Loaded.S, V2.data(), Size, &Size), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(V2[8], 2u);
    const uint64_t Channels = FI.HasColour + FI.HasNormal;
    EXPECT_EQ(V2.size(), File.size() - (Channels ? 4 * FI.Nodes : 0) + 256 + 4 + 80 * Channels);
    sbr_svo* Again = nullptr;
    ASSERT_EQ(SBR_LoadSceneFromMemory(V2.data(), V2.size(), &LO, &Again), SBR_OK) << SBR_GetLastError();
    const Scene Reloaded(Again);
    ExpectSameVoxels(Reloaded.S, Fresh.S);

    // Renders through the interior records (level of detail) and to the leaves.
    for (double Lod : {0.0, 3.0})
        for (sbr_shading Sh : {SBR_SHADING_ALBEDO, SBR_SHADING_NORMALS, SBR_SHADING_FULL})
            EXPECT_TRUE(sbr_test::RenderFramed(Loaded.S, Sh, Lod) == sbr_test::RenderFramed(Fresh.S, Sh, Lod))
                << "shading " << int(Sh) << ", lod " << Lod;
}

INSTANTIATE_TEST_SUITE_P(Fixtures, V1Files, ::testing::Values(int(v1fixture::ColourNormal), int(v1fixture::Geometry)),
                         [](const ::testing::TestParamInfo<int>& I) {
                             return std::string(I.param == v1fixture::ColourNormal ? "ColourNormal" : "Geometry");
                         });

} // namespace
