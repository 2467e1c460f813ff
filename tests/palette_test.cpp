// The material palette (docs/design/attributes.md, 2.10): every scene's 256 default entries, set
// and get against a reference array kept by the test, every refusal (with the palette unchanged
// after it), the change list's PaletteChanged with no block listed, and the palette kept by region
// copies and compaction.
#include "test_scenes.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

namespace {

using sbr_test::SceneHandle;

// The default entry as the header documents it.
sbr_palette_entry DefaultEntry()
{
    sbr_palette_entry E{};
    E.Albedo = sbrv3{0.6f, 0.6f, 0.6f};
    E.Roughness = 1.0f;
    return E;
}

bool Same(const sbr_palette_entry& A, const sbr_palette_entry& B) { return std::memcmp(&A, &B, sizeof A) == 0; }

std::vector<sbr_palette_entry> Palette(const sbr_svo* S)
{
    std::vector<sbr_palette_entry> P(SBR_PALETTE_SIZE);
    EXPECT_EQ(SBR_GetPalette(S, 0, SBR_PALETTE_SIZE, P.data()), SBR_OK) << SBR_GetLastError();
    return P;
}

void ExpectPalette(const sbr_svo* S, const std::vector<sbr_palette_entry>& Want)
{
    const std::vector<sbr_palette_entry> Got = Palette(S);
    for (uint32_t I = 0; I < SBR_PALETTE_SIZE; ++I) ASSERT_TRUE(Same(Got[I], Want[I])) << "entry " << I;
}

// An entry of valid, distinct values derived from I.
sbr_palette_entry Entry(uint32_t I)
{
    const uint32_t H = sbr_test::Hash(int(I), 5, 9);
    sbr_palette_entry E{};
    E.Albedo = sbrv3{float(H & 255u) / 255.f, float(H >> 8 & 255u) / 255.f, float(H >> 16 & 255u) / 255.f};
    E.Roughness = float(I % 7) / 6.f;
    E.Metalness = float(I % 3) / 2.f;
    E.Emission = sbrv3{float(I % 5) * 0.75f, 0.0f, float(H >> 24) / 16.f};
    E.User = H;
    return E;
}

sbr_change_info Take(sbr_svo* S, bool Count)
{
    sbr_change_info Ci{};
    std::vector<sbr_block_change> Ch(64);
    EXPECT_EQ(SBR_TakeChanges(S, Count ? nullptr : Ch.data(), Count ? 0 : Ch.size(), &Ci), SBR_OK) << SBR_GetLastError();
    return Ci;
}

sbr_result Shell(bool Attrs, sbr_sphere_params& P, sbr_svo** Out) { return sbr_test::CreateShell(5, Attrs, P, Out); }

TEST(Palette, EveryScenePaletteStartsAtTheDefault)
{
    sbr_sphere_params P;
    SceneHandle A, B, C;
    ASSERT_EQ(Shell(true, P, &A.S), SBR_OK);
    sbr_empty_scene_desc E{};
    E.MaxDepth = 4;
    ASSERT_EQ(SBR_CreateEmptyScene(&E, &B.S), SBR_OK);
    const uint64_t Codes[2] = {SBR_MortonEncode({1, 2, 3}), SBR_MortonEncode({4, 5, 6})};
    sbr_voxel_list_desc L{};
    L.MaxDepth = 4;
    L.Codes = Codes;
    L.Count = 2;
    ASSERT_EQ(SBR_CreateSceneFromVoxels(&L, &C.S), SBR_OK) << SBR_GetLastError();
    const std::vector<sbr_palette_entry> Want(SBR_PALETTE_SIZE, DefaultEntry());
    for (const sbr_svo* S : {A.S, B.S, C.S}) ExpectPalette(S, Want);
    // A part of it, anywhere in range.
    sbr_palette_entry Two[2];
    ASSERT_EQ(SBR_GetPalette(A.S, 254, 2, Two), SBR_OK);
    EXPECT_TRUE(Same(Two[0], DefaultEntry()) && Same(Two[1], DefaultEntry()));
    EXPECT_EQ(Take(A.S, false).PaletteChanged, 0u);
}

TEST(Palette, SetWritesTheRangeAndKeepsTheRest)
{
    sbr_sphere_params P;
    SceneHandle S;
    ASSERT_EQ(Shell(true, P, &S.S), SBR_OK);
    std::vector<sbr_palette_entry> Want(SBR_PALETTE_SIZE, DefaultEntry());
    sbr_scene_stats Before{}, After{};
    ASSERT_EQ(SBR_GetSceneStats(S.S, &Before), SBR_OK);
    const uint32_t Ranges[][2] = {{0, 1}, {255, 1}, {17, 40}, {0, 256}, {100, 3}, {3, 0}, {256, 0}};
    for (const auto& R : Ranges)
    {
        std::vector<sbr_palette_entry> In(R[1] + 1);
        for (uint32_t I = 0; I < R[1]; ++I) In[I] = Want[R[0] + I] = Entry(R[0] * 3 + I * 11 + R[1]);
        ASSERT_EQ(SBR_SetPalette(S.S, R[0], R[1], In.data()), SBR_OK) << SBR_GetLastError();
        ExpectPalette(S.S, Want);
        std::vector<sbr_palette_entry> Part(R[1] + 1);
        ASSERT_EQ(SBR_GetPalette(S.S, R[0], R[1], Part.data()), SBR_OK);
        for (uint32_t I = 0; I < R[1]; ++I) EXPECT_TRUE(Same(Part[I], Want[R[0] + I]));
    }
    // Count 0 reads and writes nothing, with or without a pointer.
    EXPECT_EQ(SBR_SetPalette(S.S, 5, 0, nullptr), SBR_OK);
    EXPECT_EQ(SBR_GetPalette(S.S, 256, 0, nullptr), SBR_OK);
    ExpectPalette(S.S, Want);
    // The tree is untouched, and the scene counts the palette it stores.
    ASSERT_EQ(SBR_ValidateScene(S.S), SBR_OK);
    ASSERT_EQ(SBR_GetSceneStats(S.S, &After), SBR_OK);
    EXPECT_EQ(After.Nodes, Before.Nodes);
    EXPECT_EQ(After.Voxels, Before.Voxels);
    EXPECT_EQ(After.GeometryBytes, Before.GeometryBytes);
    EXPECT_GE(After.AttributeBytes, Before.AttributeBytes + SBR_PALETTE_SIZE * sizeof(sbr_palette_entry));
    // Back to the default entries: reads as the default again.
    const std::vector<sbr_palette_entry> Default(SBR_PALETTE_SIZE, DefaultEntry());
    ASSERT_EQ(SBR_SetPalette(S.S, 0, SBR_PALETTE_SIZE, Default.data()), SBR_OK);
    ExpectPalette(S.S, Default);
}

TEST(Palette, BadCallsAreRefusedAndChangeNothing)
{
    sbr_sphere_params P;
    SceneHandle S;
    ASSERT_EQ(Shell(false, P, &S.S), SBR_OK);
    std::vector<sbr_palette_entry> Want(SBR_PALETTE_SIZE, DefaultEntry());
    Want[9] = Entry(9);
    ASSERT_EQ(SBR_SetPalette(S.S, 9, 1, &Want[9]), SBR_OK);
    Take(S.S, false);
    auto Refused = [&](sbr_result Got, sbr_result Code, const std::string& Says) {
        EXPECT_EQ(Got, Code) << Says;
        const std::string M = SBR_GetLastError();
        EXPECT_NE(M.find(Says), std::string::npos) << M;
        ExpectPalette(S.S, Want);
        EXPECT_EQ(Take(S.S, true).PaletteChanged, 0u) << Says;
    };
    sbr_palette_entry E = Entry(3), Out[2];
    Refused(SBR_SetPalette(nullptr, 0, 1, &E), SBR_ERROR_NULL_POINTER, "Scene is NULL");
    Refused(SBR_GetPalette(nullptr, 0, 1, Out), SBR_ERROR_NULL_POINTER, "Scene is NULL");
    Refused(SBR_SetPalette(S.S, 0, 1, nullptr), SBR_ERROR_NULL_POINTER, "Entries is NULL");
    Refused(SBR_GetPalette(S.S, 0, 1, nullptr), SBR_ERROR_NULL_POINTER, "OutEntries is NULL");
    Refused(SBR_SetPalette(S.S, 255, 2, Out), SBR_ERROR_OUT_OF_RANGE, "255 + 2 run past");
    Refused(SBR_SetPalette(S.S, 257, 0, Out), SBR_ERROR_OUT_OF_RANGE, "257 + 0 run past");
    Refused(SBR_GetPalette(S.S, 0xFFFFFFFFu, 2, Out), SBR_ERROR_OUT_OF_RANGE, "4294967295 + 2 run past");
    Refused(SBR_GetPalette(S.S, 1, 256, Out), SBR_ERROR_OUT_OF_RANGE, "1 + 256 run past");
    // Every field: non-finite, and out of its range; the message names the entry and the field.
    const float Inf = std::numeric_limits<float>::infinity(), NaN = std::numeric_limits<float>::quiet_NaN();
    struct Field
    {
        const char* Name;
        float sbr_palette_entry::*Scalar;
        sbrv3 sbr_palette_entry::*Vector;
        int Axis;
        bool Unit;
    };
    const Field Fields[] = {{"Albedo.X", nullptr, &sbr_palette_entry::Albedo, 0, true},
                            {"Albedo.Y", nullptr, &sbr_palette_entry::Albedo, 1, true},
                            {"Albedo.Z", nullptr, &sbr_palette_entry::Albedo, 2, true},
                            {"Roughness", &sbr_palette_entry::Roughness, nullptr, 0, true},
                            {"Metalness", &sbr_palette_entry::Metalness, nullptr, 0, true},
                            {"Emission.X", nullptr, &sbr_palette_entry::Emission, 0, false},
                            {"Emission.Y", nullptr, &sbr_palette_entry::Emission, 1, false},
                            {"Emission.Z", nullptr, &sbr_palette_entry::Emission, 2, false}};
    for (const Field& F : Fields)
    {
        std::vector<float> Bad = {NaN, Inf, -Inf, -0.01f};
        if (F.Unit) Bad.push_back(1.001f);
        for (float B : Bad)
        {
            sbr_palette_entry In[3] = {Entry(40), Entry(41), Entry(42)};
            float& V = F.Scalar ? In[2].*F.Scalar : (&(In[2].*F.Vector).X)[F.Axis];
            V = B;
            const std::string Says = std::string("Entries[2].") + F.Name + " (palette entry 42)";
            Refused(SBR_SetPalette(S.S, 40, 3, In), SBR_ERROR_INVALID_ARGUMENT, Says);
        }
    }
    // The edges of the ranges are accepted: 0 and 1, a large emission.
    sbr_palette_entry Edge{};
    Edge.Albedo = sbrv3{1, 0, 1};
    Edge.Roughness = 0;
    Edge.Metalness = 1;
    Edge.Emission = sbrv3{0, 1e6f, 0};
    EXPECT_EQ(SBR_SetPalette(S.S, 0, 1, &Edge), SBR_OK) << SBR_GetLastError();
    Want[0] = Edge;
    ExpectPalette(S.S, Want);
}

// SBR_SetPalette lists no block and sets PaletteChanged, which counting reports and taking clears;
// writing the entries a palette already holds changes nothing.
TEST(Palette, ChangeListReportsThePaletteWithoutBlocks)
{
    sbr_sphere_params P;
    SceneHandle S;
    ASSERT_EQ(Shell(true, P, &S.S), SBR_OK);
    for (bool Edited : {false, true})
    {
        if (Edited)
        {
            sbr_voxel_attr A{};
            ASSERT_EQ(SBR_InsertVoxel(S.S, {1, 1, 1}, &A), SBR_OK) << SBR_GetLastError();
            sbr_change_info Ci = Take(S.S, false);
            EXPECT_GT(Ci.ChangedBlocks, 0u);
            EXPECT_EQ(Ci.PaletteChanged, 0u);
        }
        const sbr_palette_entry E = Entry(Edited ? 77 : 78);
        ASSERT_EQ(SBR_SetPalette(S.S, 200, 1, &E), SBR_OK);
        for (int Pass = 0; Pass < 2; ++Pass)
        {
            const sbr_change_info Ci = Take(S.S, true); // counting only
            EXPECT_EQ(Ci.PaletteChanged, 1u);
            EXPECT_EQ(Ci.ChangedBlocks, 0u);
            EXPECT_EQ(Ci.RootChanged, 0u);
        }
        sbr_change_info Ci{};
        sbr_block_change None;
        ASSERT_EQ(SBR_TakeChanges(S.S, &None, 0, &Ci), SBR_OK) << SBR_GetLastError();
        EXPECT_EQ(Ci.PaletteChanged, 1u);
        EXPECT_EQ(Ci.ChangedBlocks, 0u);
        EXPECT_EQ(Ci.Bytes, 0u);
        EXPECT_EQ(Take(S.S, false).PaletteChanged, 0u);
        // The same entry again: no change.
        ASSERT_EQ(SBR_SetPalette(S.S, 200, 1, &E), SBR_OK);
        EXPECT_EQ(Take(S.S, true).PaletteChanged, 0u);
    }
    // A take that fails (too small an array) takes nothing, the palette flag included.
    sbr_voxel_attr A{};
    ASSERT_EQ(SBR_InsertVoxel(S.S, {2, 1, 1}, &A), SBR_OK);
    const sbr_palette_entry E = Entry(5);
    ASSERT_EQ(SBR_SetPalette(S.S, 0, 1, &E), SBR_OK);
    sbr_change_info Ci{};
    sbr_block_change One;
    ASSERT_GT(Take(S.S, true).ChangedBlocks, 0u);
    ASSERT_EQ(SBR_TakeChanges(S.S, &One, 0, &Ci), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(Take(S.S, false).PaletteChanged, 1u);
}

// A region copy holds its source's palette; compaction and edits keep a scene's.
TEST(Palette, RegionCopiesAndCompactionKeepThePalette)
{
    sbr_sphere_params P;
    SceneHandle S;
    ASSERT_EQ(Shell(true, P, &S.S), SBR_OK);
    std::vector<sbr_palette_entry> Want(SBR_PALETTE_SIZE);
    for (uint32_t I = 0; I < SBR_PALETTE_SIZE; ++I) Want[I] = Entry(I * 5 + 1);
    ASSERT_EQ(SBR_SetPalette(S.S, 0, SBR_PALETTE_SIZE, Want.data()), SBR_OK);
    SceneHandle R;
    ASSERT_EQ(SBR_CopyRegion(S.S, {2, 3, 4}, {20, 22, 24}, &R.S), SBR_OK) << SBR_GetLastError();
    ExpectPalette(R.S, Want);
    // The copy's palette is its own.
    const sbr_palette_entry E = Entry(1000);
    ASSERT_EQ(SBR_SetPalette(R.S, 7, 1, &E), SBR_OK);
    ExpectPalette(S.S, Want);
    // A paste leaves the destination's palette as it was.
    SceneHandle Plain;
    ASSERT_EQ(Shell(true, P, &Plain.S), SBR_OK);
    ASSERT_EQ(SBR_PasteRegion(Plain.S, R.S, {0, 0, 0}, SBR_PASTE_UNION, nullptr), SBR_OK) << SBR_GetLastError();
    ExpectPalette(Plain.S, std::vector<sbr_palette_entry>(SBR_PALETTE_SIZE, DefaultEntry()));
    // Edits, then a compaction.
    sbr_brush B{};
    B.Shape = SBR_BRUSH_SPHERE;
    B.Op = SBR_BRUSH_REMOVE;
    B.Centre = {0.5, 0.5, 0.95};
    B.Radius = 0.2;
    ASSERT_EQ(SBR_ApplyBrush(S.S, &B, nullptr), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_CompactScene(S.S), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_ValidateScene(S.S), SBR_OK);
    ExpectPalette(S.S, Want);
}

} // namespace
