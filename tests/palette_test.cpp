// The material palette and the shading hooks (docs/design/attributes.md, 2.9 and 2.10): every
// scene's 256 default entries, set and get against a reference array kept by the test, every
// refusal (with the palette unchanged after it), the change list's PaletteChanged with no block
// listed, the palette kept by region copies and compaction; CPU frames of material scenes against
// a per-pixel reference (SBR_CastRay for the hit, the record's material, the palette formula
// written out here), before and after a palette change; and SBR_SHADING_USER's callback against
// the same reference with the callback's formula.
#include "pixel_ray.h"
#include "test_scenes.h"

#include <gtest/gtest.h>

#include <atomic>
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

// ---- shading ---------------------------------------------------------------------------------

constexpr uint32_t kDepth = 6;

// The material sampler: a palette index per leaf box, spread over all 256 entries.
void MaterialFn(sbr_box B, const sbr_svo*, const void*, sbr_value* Out)
{
    Out->U8[0] = uint8_t(sbr_test::Hash(B.Min.X, B.Min.Y, B.Min.Z, B.Size * 3 + 1) & 255u);
}
// A u16 channel for the callback.
void HeightFn(sbr_box B, const sbr_svo*, const void*, sbr_value* Out)
{
    Out->U16[0] = uint16_t(sbr_test::Hash(B.Min.X, B.Min.Y, B.Min.Z, B.Size + 11) & 0xFFFFu);
}

// The depth-6 shell with colours (which the palette overrides), normals where asked, and the user
// channels Descs (sampled by Fns).
sbr_result ChannelShell(bool Normals, const std::vector<sbr_channel_desc>& Descs, const std::vector<sbr_value_sampler>& Fns,
                        sbr_sphere_params& P, sbr_svo** Out)
{
    const double N = std::ldexp(1.0, int(kDepth));
    P = sbr_sphere_params{};
    P.Centre = sbr_dvec3{N / 2, N / 2 + 1.5, N / 2 - 0.5};
    P.Radius = 0.43 * N;
    sbr_scene_desc D{};
    D.MaxDepth = kDepth;
    D.Shape = SBR_SphereShellSampler(&P);
    D.Colour = sbr_data_sampler{sbr_test::HashColour, nullptr};
    if (Normals) D.Normal = SBR_SphereNormalSampler(&P);
    D.Channels = Descs.data();
    D.ChannelCount = uint32_t(Descs.size());
    D.ChannelSamplers = Fns.data();
    return SBR_CreateScene(&D, Out);
}

sbr_view_data View()
{
    sbr_view_data V{};
    V.Width = 96;
    V.Height = 72;
    EXPECT_EQ(SBR_FrameView(&V, {0, 0, 0}, {1, 1, 1}, {0.6, -0.5, 0.7}, {0, 1, 0}, 0.95), SBR_OK);
    return V;
}

// A linear colour as the image holds it: sRGB-encoded, each channel clamped and rounded to a byte.
uint32_t Encode(float R, float G, float B)
{
    const sbrv3 S = SBR_ColourToSRGB(sbrv3{R, G, B});
    auto Byte = [](float V) { return uint32_t(std::min(1.0f, std::max(0.0f, V)) * 255.0f + 0.5f); };
    return Byte(S.X) | Byte(S.Y) << 8 | Byte(S.Z) << 16 | 0xFF000000u;
}

// The default key light, unit length, in float as the header's default.
void DefaultLight(float L[3])
{
    const float X = 0.35f, Y = 1.0f, Z = 0.25f;
    const float Len = std::sqrt(X * X + Y * Y + Z * Z);
    L[0] = X / Len;
    L[1] = Y / Len;
    L[2] = Z / Len;
}

uint32_t Sky() { return Encode(0.2429f, 0.477f, 0.8276f); }

// Renders Scene and compares every pixel with Want(hit) (Sky() on a miss); returns the hits.
template <typename WantFn>
uint64_t ExpectFrame(const sbr_svo* S, const sbr_render_options& O, WantFn&& Want, const char* What)
{
    SCOPED_TRACE(What);
    const sbr_view_data V = View();
    std::vector<uint8_t> Px(size_t(V.Width) * V.Height * 4);
    sbr_render_stats St{};
    EXPECT_EQ(SBR_RenderImageCPU(S, &V, &O, Px.data(), nullptr, &St), SBR_OK) << SBR_GetLastError();
    uint64_t Hits = 0, Bad = 0;
    for (uint32_t Y = 0; Y < V.Height; ++Y)
        for (uint32_t X = 0; X < V.Width; ++X)
        {
            const sbr_ray R = sbr_test::PixelRay(V, X, Y, O.LodPixels);
            sbr_ray_hit H{};
            EXPECT_EQ(SBR_CastRay(S, &R, &H), SBR_OK);
            Hits += H.Hit;
            const uint32_t W = H.Hit ? Want(H) : Sky();
            uint32_t Got;
            std::memcpy(&Got, &Px[(size_t(Y) * V.Width + X) * 4], 4);
            if (Got != W && Bad++ < 5)
                ADD_FAILURE() << "pixel (" << X << ", " << Y << "): " << std::hex << Got << ", reference " << W << std::dec
                              << " (hit " << H.Hit << " depth " << H.Depth << ")";
        }
    EXPECT_EQ(Bad, 0u);
    EXPECT_EQ(Hits, St.Hits);
    EXPECT_GT(Hits, uint64_t(V.Width) * V.Height / 8);
    return Hits;
}

// The material of a hit: its record's value, which for a voxel hit equals the voxel query's.
uint32_t MaterialOf(const sbr_svo* S, uint32_t Channel, const sbr_ray_hit& H)
{
    sbr_value V{};
    EXPECT_EQ(SBR_ReadRecord(S, H.Record, Channel, &V), SBR_OK) << SBR_GetLastError();
    if (H.Depth == kDepth)
    {
        std::vector<sbr_value> All(Channel + 1);
        sbr_voxel_info VI{};
        EXPECT_EQ(SBR_QueryVoxelValues(S, H.Voxel, &VI, All.data(), uint32_t(All.size())), SBR_OK);
        EXPECT_EQ(All[Channel].U8[0], V.U8[0]);
    }
    return V.U8[0];
}

// Full and albedo shading from the palette, written out: base = palette[material].Albedo; full:
// base x (0.3 + 0.25 (N.y / 2 + 1/2) + 0.45 max(0, N . L)) + emission.
uint32_t PaletteShade(const sbr_palette_entry& E, const sbrv3& N, sbr_shading Mode)
{
    if (Mode == SBR_SHADING_ALBEDO) return Encode(E.Albedo.X, E.Albedo.Y, E.Albedo.Z);
    float L[3];
    DefaultLight(L);
    const float Lambert = std::max(0.0f, N.X * L[0] + N.Y * L[1] + N.Z * L[2]);
    const float Level = 0.3f + (0.55f - 0.3f) * (0.5f * N.Y + 0.5f) + 0.45f * Lambert;
    return Encode(E.Albedo.X * Level + E.Emission.X, E.Albedo.Y * Level + E.Emission.Y, E.Albedo.Z * Level + E.Emission.Z);
}

TEST(PaletteShading, MaterialScenesShadeFromThePalette)
{
    const std::vector<sbr_channel_desc> Descs = {
        sbr_channel_desc{"roughness_map", SBR_CHANNEL_U8, 1, SBR_REDUCE_MEAN, sbr_value{}},
        sbr_channel_desc{"material", SBR_CHANNEL_U8, 1, SBR_REDUCE_MODE, sbr_value{}}};
    const std::vector<sbr_value_sampler> Fns = {sbr_value_sampler{HeightFn, nullptr}, sbr_value_sampler{MaterialFn, nullptr}};
    sbr_sphere_params P;
    SceneHandle S;
    ASSERT_EQ(ChannelShell(true, Descs, Fns, P, &S.S), SBR_OK) << SBR_GetLastError();
    uint32_t Material = 0;
    ASSERT_EQ(SBR_FindChannel(S.S, "material", &Material), SBR_OK);
    std::vector<sbr_palette_entry> Pal(SBR_PALETTE_SIZE);
    for (uint32_t I = 0; I < SBR_PALETTE_SIZE; ++I)
    {
        Pal[I] = Entry(I);
        Pal[I].Emission = sbrv3{float(I % 5) * 0.05f, 0.0f, I % 3 == 0 ? 0.2f : 0.0f};
    }
    for (int Step = 0; Step < 3; ++Step)
    {
        // Step 0: the default palette; 1: the test palette; 2: a palette change (half the
        // entries, shifted), which changes no block.
        if (Step == 1) { ASSERT_EQ(SBR_SetPalette(S.S, 0, SBR_PALETTE_SIZE, Pal.data()), SBR_OK); }
        if (Step == 2)
        {
            Take(S.S, false);
            std::vector<sbr_palette_entry> Half(128);
            for (uint32_t I = 0; I < 128; ++I) Half[I] = Pal[64 + I] = Entry(I * 7 + 300);
            ASSERT_EQ(SBR_SetPalette(S.S, 64, 128, Half.data()), SBR_OK);
            const sbr_change_info Ci = Take(S.S, false);
            EXPECT_EQ(Ci.PaletteChanged, 1u);
            EXPECT_EQ(Ci.ChangedBlocks, 0u);
            EXPECT_EQ(Ci.RootChanged, 0u);
        }
        const std::vector<sbr_palette_entry> Now = Step == 0 ? std::vector<sbr_palette_entry>(SBR_PALETTE_SIZE, DefaultEntry()) : Pal;
        for (sbr_shading Mode : {SBR_SHADING_FULL, SBR_SHADING_ALBEDO})
            for (double Lod : {0.0, 6.0})
            {
                sbr_render_options O{};
                O.Shading = Mode;
                O.LodPixels = Lod;
                O.Threads = 2;
                const std::string What = "step " + std::to_string(Step) + " mode " + std::to_string(int(Mode)) + " lod " +
                                         std::to_string(Lod);
                ExpectFrame(S.S, O, [&](const sbr_ray_hit& H) { return PaletteShade(Now[MaterialOf(S.S, Material, H)], H.Normal, Mode); },
                            What.c_str());
            }
    }
}

// A scene without a material channel keeps its colours whatever the palette holds.
TEST(PaletteShading, ScenesWithoutMaterialIgnoreThePalette)
{
    const std::vector<sbr_channel_desc> Descs = {sbr_channel_desc{"materials", SBR_CHANNEL_U8, 1, SBR_REDUCE_MODE, sbr_value{}}};
    const std::vector<sbr_value_sampler> Fns = {sbr_value_sampler{MaterialFn, nullptr}};
    sbr_sphere_params P;
    SceneHandle S;
    ASSERT_EQ(ChannelShell(true, Descs, Fns, P, &S.S), SBR_OK) << SBR_GetLastError();
    std::vector<sbr_palette_entry> Pal(SBR_PALETTE_SIZE);
    for (uint32_t I = 0; I < SBR_PALETTE_SIZE; ++I) Pal[I] = Entry(I);
    ASSERT_EQ(SBR_SetPalette(S.S, 0, SBR_PALETTE_SIZE, Pal.data()), SBR_OK);
    sbr_render_options O{};
    O.Shading = SBR_SHADING_ALBEDO;
    ExpectFrame(S.S, O, [&](const sbr_ray_hit& H) {
        const sbrv3 C = SBR_UnpackColour(H.Colour);
        return Encode(C.X, C.Y, C.Z);
    }, "albedo from the colours");
}

// SBR_SHADING_USER: a callback that maps a u16 channel (read through the record) through a
// formula, lit by the normal and the light it is given and dimmed by the distance, renders what
// the same formula gives on SBR_CastRay's hit and SBR_QueryVoxelValues' value; its other inputs
// are checked against the hit inside the callback.
struct UserShade
{
    uint32_t Channel;
    sbr_dvec3 Eye;
    std::atomic<uint64_t> Calls{0}, BadInputs{0};
};

sbrv3 HeightColour(uint32_t V, const sbrv3& N, double Distance)
{
    float L[3];
    DefaultLight(L);
    const float Lambert = std::max(0.0f, N.X * L[0] + N.Y * L[1] + N.Z * L[2]);
    const float K = (0.4f + 0.6f * Lambert) * float(1.0 / (1.0 + Distance));
    return sbrv3{float(V & 31u) / 31.0f * K, float(V >> 5 & 63u) / 63.0f * K, float(V >> 11) / 31.0f * K};
}

sbrv3 HeightShade(const sbr_shade_input* In, void* U)
{
    UserShade& Us = *static_cast<UserShade*>(U);
    ++Us.Calls;
    sbr_value V{};
    if (SBR_ReadRecord(In->Scene, In->Record, Us.Channel, &V) != SBR_OK) ++Us.BadInputs;
    float L[3];
    DefaultLight(L);
    const double DL = std::sqrt(In->Dir.X * In->Dir.X + In->Dir.Y * In->Dir.Y + In->Dir.Z * In->Dir.Z);
    const double PX = Us.Eye.X + In->Dir.X * In->Distance - In->Position.X, PY = Us.Eye.Y + In->Dir.Y * In->Distance - In->Position.Y,
                 PZ = Us.Eye.Z + In->Dir.Z * In->Distance - In->Position.Z;
    const int F = std::abs(In->FaceNormal.X) + std::abs(In->FaceNormal.Y) + std::abs(In->FaceNormal.Z);
    if (std::fabs(DL - 1) > 1e-12 || std::sqrt(PX * PX + PY * PY + PZ * PZ) > 1e-9 || F != 1 || In->Depth < 1 || In->Depth > kDepth ||
        In->Light.X != L[0] || In->Light.Y != L[1] || In->Light.Z != L[2] || In->Normal.X != float(In->FaceNormal.X) ||
        In->Normal.Y != float(In->FaceNormal.Y) || In->Normal.Z != float(In->FaceNormal.Z))
        ++Us.BadInputs;
    return HeightColour(V.U16[0], In->Normal, In->Distance);
}

TEST(UserShading, CallbackReadsAnyChannel)
{
    const std::vector<sbr_channel_desc> Descs = {sbr_channel_desc{"height", SBR_CHANNEL_U16, 1, SBR_REDUCE_MAX, sbr_value{}}};
    const std::vector<sbr_value_sampler> Fns = {sbr_value_sampler{HeightFn, nullptr}};
    sbr_sphere_params P;
    SceneHandle S;
    ASSERT_EQ(ChannelShell(false, Descs, Fns, P, &S.S), SBR_OK) << SBR_GetLastError();
    UserShade Us;
    ASSERT_EQ(SBR_FindChannel(S.S, "height", &Us.Channel), SBR_OK);
    Us.Eye = View().Position;
    sbr_render_options O{};
    O.Shading = SBR_SHADING_USER;
    O.ShadeFn = HeightShade;
    O.ShadeUserData = &Us;
    O.Threads = 3;
    O.Shadows = 1; // user shading casts none
    const uint64_t Hits = ExpectFrame(S.S, O, [&](const sbr_ray_hit& H) {
        std::vector<sbr_value> All(Us.Channel + 1);
        EXPECT_EQ(SBR_QueryVoxelValues(S.S, H.Voxel, nullptr, All.data(), uint32_t(All.size())), SBR_OK);
        const sbrv3 N{float(H.FaceNormal.X), float(H.FaceNormal.Y), float(H.FaceNormal.Z)};
        const sbrv3 C = HeightColour(All[Us.Channel].U16[0], N, H.Distance);
        return Encode(C.X, C.Y, C.Z);
    }, "user shading");
    EXPECT_EQ(Us.Calls.load(), Hits);
    EXPECT_EQ(Us.BadInputs.load(), 0u);

    // Without a callback: refused, nothing drawn.
    O.ShadeFn = nullptr;
    const sbr_view_data V = View();
    std::vector<uint8_t> Px(size_t(V.Width) * V.Height * 4, 7);
    EXPECT_EQ(SBR_RenderImageCPU(S.S, &V, &O, Px.data(), nullptr, nullptr), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_NE(std::string(SBR_GetLastError()).find("SBR_SHADING_USER needs Options->ShadeFn"), std::string::npos);
    EXPECT_EQ(std::count(Px.begin(), Px.end(), uint8_t(7)), std::ptrdiff_t(Px.size()));
    // A callback with another mode is not called.
    O.ShadeFn = HeightShade;
    O.Shading = SBR_SHADING_FULL;
    const uint64_t Before = Us.Calls.load();
    EXPECT_EQ(SBR_RenderImageCPU(S.S, &V, &O, Px.data(), nullptr, nullptr), SBR_OK);
    EXPECT_EQ(Us.Calls.load(), Before);
}

} // namespace
