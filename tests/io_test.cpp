// Scene files: round trips (every voxel, attribute and rendered pixel), compaction of orphaned
// storage, and bad input: every truncated prefix, random bit flips, forged sizes and counts (with
// valid checksums), wrong magic, newer versions, empty files, directories, unwritable paths.
// MagicaVoxel .vox round trips, and the `sabre` command line run as a real process.
#include "sabre/sabre.h"
#include "core/scene.h"

#define XXH_INLINE_ALL
#include <xxhash.h>

#include <gtest/gtest.h>

#include "scene_compare.h"
#include "test_scenes.h"

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <set>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace {

using Scene = sbr_test::SceneHandle;

std::string OutDir()
{
    std::string D = std::string(SABRE_TEST_OUTPUT_DIR) + "/io_" + std::to_string(SVO_ENTRIES_PER_BLOCK);
    ::mkdir(D.c_str(), 0777);
    return D;
}

// A sphere shell with colours and normals (far pointers with 64 nodes per block).
sbr_svo* Shell(uint32_t Depth, bool Colour = true, bool Normal = true)
{
    static sbr_sphere_params P;
    double N = std::ldexp(1.0, int(Depth));
    P = sbr_sphere_params{};
    P.Centre = {N / 2, N / 2, N / 2};
    P.Radius = 0.45 * N;
    sbr_scene_desc D{};
    D.MaxDepth = Depth;
    D.ScaleExponent = 2;
    D.Origin = {-1.5, 0.25, 3};
    D.Shape = SBR_SphereShellSampler(&P);
    if (Colour) D.Colour = SBR_SphereColourSampler(&P);
    if (Normal) D.Normal = SBR_SphereNormalSampler(&P);
    D.Threads = 2;
    sbr_svo* S = nullptr;
    EXPECT_EQ(SBR_CreateScene(&D, &S), SBR_OK) << SBR_GetLastError();
    return S;
}

// A solid box with coarse leaves, colours only.
sbr_svo* BoxScene(uint32_t Depth)
{
    static sbr_box_params P;
    int32_t N = 1 << Depth;
    P = sbr_box_params{{N / 8, N / 4, 1}, {N - 3, N / 2 + 3, N / 2}, {0.2f, 0.6f, 0.9f}};
    sbr_scene_desc D{};
    D.MaxDepth = Depth;
    D.Shape = SBR_BoxSampler(&P);
    D.Colour = SBR_BoxColourSampler(&P);
    sbr_svo* S = nullptr;
    EXPECT_EQ(SBR_CreateScene(&D, &S), SBR_OK) << SBR_GetLastError();
    return S;
}

std::vector<uint8_t> Image(const sbr_svo* S)
{
    size_t Size = 0;
    EXPECT_EQ(SBR_SaveSceneToMemory(S, nullptr, 0, &Size), SBR_OK) << SBR_GetLastError();
    std::vector<uint8_t> Buf(Size);
    size_t Size2 = 0;
    EXPECT_EQ(SBR_SaveSceneToMemory(S, Buf.data(), Buf.size(), &Size2), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(Size, Size2);
    return Buf;
}

std::vector<uint8_t> ReadFile(const std::string& Path)
{
    std::ifstream F(Path, std::ios::binary);
    return std::vector<uint8_t>((std::istreambuf_iterator<char>(F)), std::istreambuf_iterator<char>());
}

void WriteFile(const std::string& Path, const std::vector<uint8_t>& Data)
{
    std::ofstream F(Path, std::ios::binary | std::ios::trunc);
    F.write(reinterpret_cast<const char*>(Data.data()), std::streamsize(Data.size()));
}

using sbr_test::ExpectSameVoxels;

std::vector<uint8_t> Render(const sbr_svo* S, sbr_shading Shading)
{
    sbr_scene_info I;
    EXPECT_EQ(SBR_GetSceneInfo(S, &I), SBR_OK);
    double Side = I.VoxelSize * std::ldexp(1.0, int(I.MaxDepth));
    sbr_dvec3 C{I.Origin.X + Side / 2, I.Origin.Y + Side / 2, I.Origin.Z + Side / 2};
    sbr_view_data V{};
    V.Width = 96;
    V.Height = 64;
    EXPECT_EQ(SBR_LookAt(&V, {C.X + 1.3 * Side, C.Y + 0.9 * Side, C.Z - 1.1 * Side}, C, {0, 1, 0}), SBR_OK);
    sbr_render_options O{};
    O.Shading = Shading;
    O.Threads = 2;
    std::vector<uint8_t> Px(size_t(V.Width) * V.Height * 4);
    EXPECT_EQ(SBR_RenderImageCPU(S, &V, &O, Px.data(), nullptr, nullptr), SBR_OK) << SBR_GetLastError();
    return Px;
}

// What a round trip must keep: every voxel with its attributes, and the pixels of shaded and
// normal renders (interior averages included).
void ExpectSameScene(const sbr_svo* A, const sbr_svo* B)
{
    ExpectSameVoxels(A, B);
    EXPECT_EQ(Render(A, SBR_SHADING_FULL), Render(B, SBR_SHADING_FULL));
    EXPECT_EQ(Render(A, SBR_SHADING_NORMALS), Render(B, SBR_SHADING_NORMALS));
}

// Recomputes the header checksum after a forged field (the header's last 8 bytes over the rest:
// 248..255 in version 1, 504..511 in version 2).
void Reseal(std::vector<uint8_t>& F)
{
    const size_t At = F[8] == 1 ? 248 : 504;
    uint64_t H = XXH3_64bits(F.data(), At);
    for (int I = 0; I < 8; ++I) F[At + I] = uint8_t(H >> (8 * I));
}
uint32_t Get32(const std::vector<uint8_t>& F, size_t At)
{
    return uint32_t(F[At]) | uint32_t(F[At + 1]) << 8 | uint32_t(F[At + 2]) << 16 | uint32_t(F[At + 3]) << 24;
}
void Put32(std::vector<uint8_t>& F, size_t At, uint32_t V)
{
    for (int I = 0; I < 4; ++I) F[At + I] = uint8_t(V >> (8 * I));
}
void Put64(std::vector<uint8_t>& F, size_t At, uint64_t V)
{
    for (int I = 0; I < 8; ++I) F[At + I] = uint8_t(V >> (8 * I));
}
// Recomputes section I's checksum (after forging its content) and the header's.
void ResealSection(std::vector<uint8_t>& F, int I)
{
    uint64_t Off = uint64_t(Get32(F, 128 + 24 * I)) | uint64_t(Get32(F, 132 + 24 * I)) << 32;
    uint64_t Len = uint64_t(Get32(F, 136 + 24 * I)) | uint64_t(Get32(F, 140 + 24 * I)) << 32;
    Put64(F, 144 + 24 * I, XXH3_64bits(F.data() + Off, Len));
    Reseal(F);
}

sbr_result Load(const std::vector<uint8_t>& F, Scene& Out)
{
    return SBR_LoadSceneFromMemory(F.data(), F.size(), nullptr, &Out.S);
}

// ---- round trips --------------------------------------------------------------------------
TEST(SceneFile, RoundTripEveryVoxelAttributeAndPixel)
{
    for (int Kind = 0; Kind < 3; ++Kind)
    {
        SCOPED_TRACE("scene kind " + std::to_string(Kind));
        Scene A(Kind == 0 ? Shell(6) : Kind == 1 ? BoxScene(6) : Shell(5, false, false));
        ASSERT_NE(A.S, nullptr);
        std::string Path = OutDir() + "/roundtrip" + std::to_string(Kind) + ".svo";
        ASSERT_EQ(SBR_SaveScene(A.S, Path.c_str(), nullptr), SBR_OK) << SBR_GetLastError();
        Scene B;
        ASSERT_EQ(SBR_LoadScene(Path.c_str(), nullptr, &B.S), SBR_OK) << SBR_GetLastError();
        ASSERT_EQ(SBR_ValidateScene(B.S), SBR_OK);
        ExpectSameScene(A.S, B.S);
        // The file packs sibling arrays in post-order into full blocks, as the builder does (its
        // parallel build orders the top levels last, so the layouts may differ slightly).
        sbr_scene_stats SA, SB;
        ASSERT_EQ(SBR_GetSceneStats(A.S, &SA), SBR_OK);
        ASSERT_EQ(SBR_GetSceneStats(B.S, &SB), SBR_OK);
        EXPECT_LE(SB.Blocks, SA.Blocks + 1);
        EXPECT_LE(SB.FarPtrs, SA.FarPtrs + SA.Blocks);
        EXPECT_LE(SB.TotalBytes, SA.TotalBytes + sizeof(sbr::Block));
        EXPECT_EQ(A.S->RootAttr[0], B.S->RootAttr[0]);
        EXPECT_EQ(A.S->RootAttr[1], B.S->RootAttr[1]);
        for (const sbr::Block* Blk : B.S->Blocks) // exact sizes: nothing but what the tree uses
        {
            EXPECT_EQ(Blk->FarPtrs.size(), Blk->FarPtrs.capacity());
            EXPECT_EQ(Blk->GroupBase.size(), B.S->AttrStride ? (Blk->NextFreeSlot + 7) / 8 : 0u);
            EXPECT_EQ(Blk->GroupBase.size(), Blk->GroupBase.capacity());
        }
        // Saving is deterministic, the file is the memory image, and a loaded scene saves to the
        // same bytes (the layout is canonical).
        EXPECT_EQ(ReadFile(Path), Image(A.S));
        EXPECT_EQ(Image(B.S), Image(A.S));
        sbr_scene_file_info FI;
        ASSERT_EQ(SBR_ReadSceneFileInfo(Path.c_str(), &FI), SBR_OK) << SBR_GetLastError();
        EXPECT_EQ(FI.FormatVersion, uint32_t(SBR_SCENE_FILE_VERSION));
        EXPECT_EQ(FI.EntriesPerBlock, uint32_t(SVO_ENTRIES_PER_BLOCK));
        EXPECT_EQ(FI.Blocks, A.S->Blocks.size());
        EXPECT_EQ(FI.FileBytes, ReadFile(Path).size());
        sbr_scene_stats St;
        ASSERT_EQ(SBR_GetSceneStats(A.S, &St), SBR_OK);
        EXPECT_EQ(FI.Nodes, St.Nodes);
        EXPECT_LE(FI.FileBytes, St.TotalBytes) << "file larger than the scene in memory";
    }
}

TEST(SceneFile, EmptySceneRoundTrip)
{
    sbr_voxel_list_desc D{};
    D.MaxDepth = 4;
    Scene A;
    ASSERT_EQ(SBR_CreateSceneFromVoxels(&D, &A.S), SBR_OK) << SBR_GetLastError();
    std::vector<uint8_t> F = Image(A.S);
    Scene B;
    ASSERT_EQ(Load(F, B), SBR_OK) << SBR_GetLastError();
    ExpectSameVoxels(A.S, B.S);
}

// Simulates what edits leave behind: a sibling array moved to a new block (its old slots and
// records orphaned, a far pointer added). The file holds only the live tree, in the layout of a
// fresh build.
TEST(SceneFile, SaveCompactsOrphanedStorage)
{
    Scene A(Shell(6));
    sbr_svo& S = *A.S;
    Scene Fresh(Shell(6));
    const std::vector<uint8_t> Canonical = Image(Fresh.S);
    uint32_t Moved = 0;
    // Move the child arrays of the root's children: each to a block of its own.
    sbr::NodeRef Root = S.Root;
    uint32_t RootNode = S.Node(Root);
    for (uint32_t K = 0; K < sbr::PopCount(sbr::NonLeafMask(RootNode)); ++K)
    {
        sbr::NodeRef P = S.FirstChild(Root);
        P.Slot += K;
        uint32_t N = S.Node(P);
        if (!sbr::NonLeafMask(N)) continue;
        sbr::NodeRef C = S.FirstChild(P);
        uint32_t Count = sbr::PopCount(sbr::NonLeafMask(N));
        uint32_t NB = S.NewBlock();
        sbr::Block& Dst = *S.Blocks[NB];
        const sbr::Block& Src = *S.Blocks[C.Blk];
        for (uint32_t I = 0; I < Count; ++I)
        {
            uint32_t W = Src.Entries[C.Slot + I];
            // Children of the moved nodes stay where they are: through far pointers.
            if (sbr::NonLeafMask(W))
            {
                sbr::NodeRef G = S.FirstChild(sbr::NodeRef{C.Blk, C.Slot + I});
                Dst.FarPtrs.push_back(sbr::FarPtr{G.Blk, G.Slot});
                W = sbr::MakeNode(sbr::LeafMask(W), sbr::OccupiedMask(W), uint32_t(Dst.FarPtrs.size() - 1), true);
            }
            Dst.Entries[I] = W;
            if (S.AttrStride)
            {
                uint32_t Recs = sbr::PopCount(sbr::OccupiedMask(W));
                const uint8_t* R = Src.Records().data() + size_t(sbr::FirstRecord(Src, C.Slot + I)) * S.AttrStride;
                Dst.Records().insert(Dst.Records().end(), R, R + Recs * S.AttrStride);
            }
        }
        Dst.NextFreeSlot = Count;
        if (S.AttrStride) sbr::BuildDirectory(Dst); // its records were appended in slot order
        sbr::Block& PB = *S.Blocks[P.Blk];
        PB.FarPtrs.push_back(sbr::FarPtr{NB, 0});
        PB.Entries[P.Slot] = sbr::MakeNode(sbr::LeafMask(N), sbr::OccupiedMask(N), uint32_t(PB.FarPtrs.size() - 1), true);
        ++Moved;
    }
    ASSERT_GT(Moved, 0u);
    ASSERT_EQ(SBR_ValidateScene(&S), SBR_OK) << SBR_GetLastError();
    std::vector<uint8_t> F = Image(&S);
    // Re-packed: the size of a fresh build's file (the builder orders the top levels last, so
    // far pointers may differ by a few), nothing orphaned kept.
    EXPECT_LE(F.size(), Canonical.size() + 8 * Fresh.S->Blocks.size()) << "orphaned storage was saved";
    EXPECT_GE(F.size() + 8 * Fresh.S->Blocks.size(), Canonical.size());
    Scene B;
    ASSERT_EQ(Load(F, B), SBR_OK) << SBR_GetLastError();
    ExpectSameVoxels(&S, B.S);
    EXPECT_LE(B.S->Blocks.size(), Fresh.S->Blocks.size() + 1);
    EXPECT_EQ(Image(B.S), F) << "the re-packed layout is canonical: it saves as it is";
}

// Real edits (brushes) orphan slots and records; the file holds only the live tree, and the
// loaded scene has the same voxels, attributes and pixels.
TEST(SceneFile, EditedSceneRoundTrip)
{
    Scene A(Shell(6));
    sbr_edit_options EO{};
    EO.CompactWaste = -1; // keep the waste, so that saving must drop it
    ASSERT_EQ(SBR_SetEditOptions(A.S, &EO), SBR_OK);
    for (int I = 0; I < 6; ++I)
    {
        sbr_brush B{};
        B.Shape = I % 2 ? SBR_BRUSH_BOX : SBR_BRUSH_SPHERE;
        B.Op = I % 3 == 0 ? SBR_BRUSH_ADD : I % 3 == 1 ? SBR_BRUSH_REMOVE : SBR_BRUSH_PAINT;
        B.Centre = {10.0 + 8 * I, 20.0 + 3 * I, 32.0};
        B.Radius = 7;
        B.HalfExtent = {5, 6, 7};
        B.Colour = 0xFF00FF00u + uint32_t(I);
        ASSERT_EQ(SBR_ApplyBrush(A.S, &B, nullptr), SBR_OK) << SBR_GetLastError();
    }
    ASSERT_EQ(SBR_InsertVoxel(A.S, {1, 2, 3}, nullptr), SBR_OK);
    ASSERT_EQ(SBR_DeleteVoxel(A.S, {32, 32, 61}), SBR_OK);
    sbr_edit_stats ES{};
    ASSERT_EQ(SBR_GetEditStats(A.S, &ES), SBR_OK);
    std::string Path = OutDir() + "/edited.svo";
    ASSERT_EQ(SBR_SaveScene(A.S, Path.c_str(), nullptr), SBR_OK) << SBR_GetLastError();
    Scene B;
    sbr_load_options LO{};
    LO.FullValidation = 1;
    ASSERT_EQ(SBR_LoadScene(Path.c_str(), &LO, &B.S), SBR_OK) << SBR_GetLastError();
    ExpectSameScene(A.S, B.S);
    sbr_scene_stats SA, SB;
    ASSERT_EQ(SBR_GetSceneStats(A.S, &SA), SBR_OK);
    ASSERT_EQ(SBR_GetSceneStats(B.S, &SB), SBR_OK);
    EXPECT_LE(ReadFile(Path).size(), SA.TotalBytes);
    // Compaction in memory and the file agree on the size (within the far pointers' layout).
    ASSERT_EQ(SBR_CompactScene(A.S), SBR_OK) << SBR_GetLastError();
    sbr_scene_stats SC;
    ASSERT_EQ(SBR_GetSceneStats(A.S, &SC), SBR_OK);
    EXPECT_LE(SB.Blocks, SC.Blocks + 1);
    ExpectSameVoxels(A.S, B.S);
    // The loaded scene can be edited further.
    sbr_brush Br{};
    Br.Centre = {40, 40, 40};
    Br.Radius = 4;
    ASSERT_EQ(SBR_ApplyBrush(B.S, &Br, nullptr), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_ValidateScene(B.S), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_ApplyBrush(A.S, &Br, nullptr), SBR_OK);
    ExpectSameVoxels(A.S, B.S);
}

// ---- bad input ----------------------------------------------------------------------------
TEST(SceneFile, EveryTruncatedPrefixIsRefused)
{
    Scene A(Shell(3));
    std::vector<uint8_t> F = Image(A.S);
    ASSERT_LE(F.size(), 8192u);
    for (size_t Len = 0; Len < F.size(); ++Len)
    {
        Scene B;
        ASSERT_NE(SBR_LoadSceneFromMemory(F.data(), Len, nullptr, &B.S), SBR_OK) << "prefix " << Len;
        ASSERT_EQ(B.S, nullptr);
        ASSERT_NE(std::string(SBR_GetLastError()), "");
    }
    // A larger file: sampled prefixes, through the file loader.
    Scene Big(Shell(7));
    std::vector<uint8_t> G = Image(Big.S);
    ASSERT_GT(G.size(), 8192u);
    std::string Path = OutDir() + "/truncated.svo";
    std::mt19937 Rng(7);
    for (int I = 0; I < 120; ++I)
    {
        size_t Len = I < 20 ? G.size() - 1 - size_t(I) : Rng() % G.size();
        WriteFile(Path, std::vector<uint8_t>(G.begin(), G.begin() + std::ptrdiff_t(Len)));
        Scene B;
        ASSERT_EQ(SBR_LoadScene(Path.c_str(), nullptr, &B.S), SBR_ERROR_CORRUPT) << "prefix " << Len;
    }
    // And trailing garbage.
    G.push_back(0);
    Scene B;
    EXPECT_EQ(Load(G, B), SBR_ERROR_CORRUPT);
    EXPECT_NE(std::string(SBR_GetLastError()).find("trailing"), std::string::npos) << SBR_GetLastError();
}

TEST(SceneFile, RandomBitFlipsAreRefusedOrValid)
{
    for (int Kind = 0; Kind < 2; ++Kind)
    {
        Scene A(Kind == 0 ? Shell(5) : BoxScene(5));
        const std::vector<uint8_t> F = Image(A.S);
        std::mt19937_64 Rng(1234 + Kind);
        int Refused = 0;
        const int Flips = 2500;
        for (int I = 0; I < Flips; ++I)
        {
            std::vector<uint8_t> G = F;
            size_t Bit = Rng() % (G.size() * 8);
            G[Bit / 8] ^= uint8_t(1u << (Bit % 8));
            Scene B;
            sbr_result R = Load(G, B);
            if (R != SBR_OK)
            {
                ++Refused;
                ASSERT_EQ(B.S, nullptr);
                continue;
            }
            ASSERT_EQ(SBR_ValidateScene(B.S), SBR_OK) << "bit " << Bit;
        }
        // Checksums cover every byte: nothing flipped gets through.
        EXPECT_EQ(Refused, Flips);
    }
}

TEST(SceneFile, ForgedFieldsWithValidChecksumsAreRefused)
{
    Scene A(Shell(5));
    const std::vector<uint8_t> F = Image(A.S);
    struct Forge
    {
        size_t At;
        uint32_t Value;
    };
    // Header fields (offsets in docs/FORMAT.md), each forged and resealed.
    const Forge Forges[] = {
        {16, 128},        {20, 0},           {20, 21},       {24, 1000},     {28, 8},         {64, 12},
        {68, 0},          {68, 1000000},     {68, 0xFFFFFFFF}, {72, 1000},   {76, 0xFFFF},    {88, 0xFFFFFFFF},
        {92, 0xFFFFFFFF}, {96, 3},           {104, 1},       {112, 1 << 30}, {116, 1},        {120, 4},
        {128, 0},         {136, 32},         {152, 260},     {160, 1 << 20},
    };
    for (const Forge& Fg : Forges)
    {
        std::vector<uint8_t> G = F;
        Put32(G, Fg.At, Fg.Value);
        Reseal(G);
        Scene B;
        EXPECT_NE(Load(G, B), SBR_OK) << "field at " << Fg.At;
        EXPECT_EQ(B.S, nullptr);
    }
    // Non-finite origin and voxel size.
    for (size_t At : {32u, 56u})
    {
        std::vector<uint8_t> G = F;
        Put64(G, At, 0x7FF8000000000000ull);
        Reseal(G);
        Scene B;
        EXPECT_EQ(Load(G, B), SBR_ERROR_CORRUPT);
    }
    // Forged block table counts and forged nodes, their checksums recomputed.
    std::mt19937 Rng(99);
    const uint64_t BlocksOff = Get32(F, 128), NodesOff = Get32(F, 152), NodesLen = Get32(F, 160);
    for (int I = 0; I < 300; ++I)
    {
        std::vector<uint8_t> G = F;
        int Sec;
        if (I < 60)
        {
            Sec = 0;
            size_t At = BlocksOff + 4 * (Rng() % (A.S->Blocks.size() * 4));
            Put32(G, At, I % 3 == 0 ? Get32(G, At) + 1 : I % 3 == 1 ? Get32(G, At) - 1 : Rng());
        }
        else
        {
            Sec = I % 4 == 0 ? 2 : 1;
            size_t At = Sec == 1 ? NodesOff + 4 * (Rng() % (NodesLen / 4)) : size_t(Get32(F, 176) + 4 * (Rng() % std::max<uint32_t>(1, Get32(F, 184) / 4)));
            if (At + 4 > G.size()) continue;
            Put32(G, At, Get32(G, At) ^ (1u << (Rng() % 32)));
        }
        ResealSection(G, Sec);
        Scene B;
        if (Load(G, B) == SBR_OK)
        {
            ASSERT_EQ(SBR_ValidateScene(B.S), SBR_OK);
            // A consistent forgery (e.g. a flipped leaf bit) is a different, valid scene.
        }
    }
}

// The loader's structure check (per-block passes, no tree walk: docs/FORMAT.md) against the tree
// walk of SBR_ValidateScene: every node's child pointer forged to every slot of its range, every
// leaf bit flipped, every far pointer aimed at every block and slot, checksums recomputed. Each
// forgery is refused, or loads a scene the validator accepts (shared children, cycles, unreachable
// nodes and too-deep trees must all be caught by the loader itself).
TEST(SceneFile, ForgedPointersAgainstTheValidator)
{
    Scene A(Shell(4));
    const std::vector<uint8_t> F = Image(A.S);
    const uint64_t NodesOff = Get32(F, 152), NodesLen = Get32(F, 160);
    const uint64_t FarOff = Get32(F, 176), FarLen = Get32(F, 184);
    const uint32_t Blocks = uint32_t(A.S->Blocks.size());
    const uint32_t Slots = std::min<uint32_t>(SVO_ENTRIES_PER_BLOCK, 64);
    uint64_t Tried = 0, Loaded = 0;
    auto Try = [&](std::vector<uint8_t>& G, int Sec) {
        ResealSection(G, Sec);
        Scene B;
        ++Tried;
        if (Load(G, B) != SBR_OK) return;
        ++Loaded;
        ASSERT_EQ(SBR_ValidateScene(B.S), SBR_OK) << SBR_GetLastError();
    };
    for (uint64_t At = NodesOff; At + 4 <= NodesOff + NodesLen; At += 4)
    {
        const uint32_t N = Get32(F, size_t(At));
        // A node with non-leaf children and a near pointer: any other pointer breaks the tree.
        const bool Inner = (((N & SBR_NODE_OCCUPIED_MASK) >> SBR_NODE_OCCUPIED_SHIFT) & ~N & 0xFFu) != 0 &&
                           !(N & SBR_NODE_FAR_BIT);
        for (uint32_t P = 0; P < Slots; ++P)
        {
            std::vector<uint8_t> G = F;
            Put32(G, size_t(At), (N & ~SBR_NODE_CHILD_PTR_MASK) | (P << SBR_NODE_CHILD_PTR_SHIFT));
            const uint64_t Before = Loaded;
            Try(G, 1);
            if (::testing::Test::HasFatalFailure()) return;
            if (Inner && P != (N & SBR_NODE_CHILD_PTR_MASK) >> SBR_NODE_CHILD_PTR_SHIFT)
            {
                ASSERT_EQ(Loaded, Before) << "node word at " << At << " with child pointer " << P << " was accepted";
            }
        }
        for (uint32_t Bit = 0; Bit < 8; ++Bit)
        {
            std::vector<uint8_t> G = F;
            Put32(G, size_t(At), N ^ (1u << Bit));
            Try(G, 1);
            if (::testing::Test::HasFatalFailure()) return;
        }
    }
    for (uint64_t At = FarOff; At + 8 <= FarOff + FarLen; At += 8)
        for (uint32_t B = 0; B < Blocks; ++B)
            for (uint32_t P = 0; P < Slots; ++P)
            {
                std::vector<uint8_t> G = F;
                Put32(G, size_t(At), B);
                Put32(G, size_t(At + 4), P);
                Try(G, 2);
                if (::testing::Test::HasFatalFailure()) return;
            }
    EXPECT_GT(Loaded, 0u); // the unforged values, and pointers of nodes without non-leaf children
    std::printf("[ forged ] %llu pointer forgeries, %llu loaded (each valid)\n", (unsigned long long)Tried,
                (unsigned long long)Loaded);
}

TEST(SceneFile, WrongMagicNewerVersionEmptyDirectoryMissing)
{
    Scene A(Shell(4));
    std::vector<uint8_t> F = Image(A.S);
    std::string Dir = OutDir();
    Scene B;
    std::vector<uint8_t> G = F;
    G[1] = 'X';
    EXPECT_EQ(Load(G, B), SBR_ERROR_CORRUPT);
    EXPECT_NE(std::string(SBR_GetLastError()).find("magic"), std::string::npos) << SBR_GetLastError();

    G = F;
    Put32(G, 8, SBR_SCENE_FILE_VERSION + 1);
    Reseal(G);
    EXPECT_EQ(Load(G, B), SBR_ERROR_UNSUPPORTED);
    EXPECT_NE(std::string(SBR_GetLastError()).find("newer"), std::string::npos) << SBR_GetLastError();
    WriteFile(Dir + "/newer.svo", G);
    sbr_scene_file_info FI;
    EXPECT_EQ(SBR_ReadSceneFileInfo((Dir + "/newer.svo").c_str(), &FI), SBR_ERROR_UNSUPPORTED);

    WriteFile(Dir + "/empty.svo", {});
    EXPECT_EQ(SBR_LoadScene((Dir + "/empty.svo").c_str(), nullptr, &B.S), SBR_ERROR_CORRUPT);
    EXPECT_NE(std::string(SBR_GetLastError()).find("empty"), std::string::npos) << SBR_GetLastError();
    EXPECT_EQ(SBR_LoadScene(Dir.c_str(), nullptr, &B.S), SBR_ERROR_IO);
    EXPECT_NE(std::string(SBR_GetLastError()).find("directory"), std::string::npos) << SBR_GetLastError();
    EXPECT_EQ(SBR_LoadScene((Dir + "/missing.svo").c_str(), nullptr, &B.S), SBR_ERROR_IO);
    EXPECT_EQ(B.S, nullptr);
    EXPECT_EQ(SBR_LoadScene(nullptr, nullptr, &B.S), SBR_ERROR_NULL_POINTER);
    EXPECT_EQ(SBR_SaveScene(nullptr, "x.svo", nullptr), SBR_ERROR_NULL_POINTER);
    // Another block size is refused by name.
    G = F;
    Put32(G, 16, SVO_ENTRIES_PER_BLOCK == 64 ? 32768 : 64);
    Reseal(G);
    EXPECT_EQ(Load(G, B), SBR_ERROR_UNSUPPORTED);
    EXPECT_NE(std::string(SBR_GetLastError()).find("per block"), std::string::npos) << SBR_GetLastError();
}

size_t CountEntries(const std::string& Dir)
{
    size_t N = 0;
    std::string Cmd = "ls -A '" + Dir + "'";
    FILE* P = ::popen(Cmd.c_str(), "r");
    char Line[512];
    while (P && std::fgets(Line, sizeof Line, P)) ++N;
    if (P) ::pclose(P);
    return N;
}

TEST(SceneFile, FailedSavesLeaveTheOldFileAndNoTemporaries)
{
    std::string Dir = OutDir() + "/atomic";
    ::mkdir(Dir.c_str(), 0777);
    std::system(("rm -f '" + Dir + "'/* '" + Dir + "'/.??*").c_str());
    std::string Path = Dir + "/scene.svo";
    Scene A(Shell(5));
    ASSERT_EQ(SBR_SaveScene(A.S, Path.c_str(), nullptr), SBR_OK) << SBR_GetLastError();
    const std::vector<uint8_t> Old = ReadFile(Path);
    // An invalid scene is never written.
    Scene Bad(Shell(5));
    sbr::Block& B0 = *Bad.S->Blocks[Bad.S->Root.Blk];
    B0.Entries[Bad.S->Root.Slot] |= 0xFFu; // leaf bits everywhere: leaf outside occupied or lost children
    B0.Entries[Bad.S->Root.Slot] &= ~0xFF00u;
    EXPECT_EQ(SBR_SaveScene(Bad.S, Path.c_str(), nullptr), SBR_ERROR_CORRUPT);
    EXPECT_EQ(ReadFile(Path), Old);
    // Unwritable destinations: a directory, a path below a regular file, a missing folder.
    EXPECT_EQ(SBR_SaveScene(A.S, Dir.c_str(), nullptr), SBR_ERROR_IO);
    EXPECT_NE(std::string(SBR_GetLastError()).find("directory"), std::string::npos) << SBR_GetLastError();
    EXPECT_EQ(SBR_SaveScene(A.S, (Path + "/x.svo").c_str(), nullptr), SBR_ERROR_IO);
    EXPECT_EQ(SBR_SaveScene(A.S, (Dir + "/missing/x.svo").c_str(), nullptr), SBR_ERROR_IO);
    EXPECT_NE(std::string(SBR_GetLastError()).find("missing"), std::string::npos) << SBR_GetLastError();
    EXPECT_EQ(ReadFile(Path), Old);
    EXPECT_EQ(CountEntries(Dir), 1u) << "a temporary file was left behind";
    // A successful save replaces the file (no sync: same result).
    Scene C(BoxScene(5));
    sbr_save_options O{};
    O.NoSync = 1;
    ASSERT_EQ(SBR_SaveScene(C.S, Path.c_str(), &O), SBR_OK);
    EXPECT_EQ(ReadFile(Path), Image(C.S));
    EXPECT_EQ(CountEntries(Dir), 1u);
    size_t Need = 0;
    std::vector<uint8_t> Small(10);
    EXPECT_EQ(SBR_SaveSceneToMemory(C.S, Small.data(), Small.size(), &Need), SBR_ERROR_INVALID_ARGUMENT);
}

// All scene memory goes through the allocator hooks; a failing allocation leaks nothing.
struct Counting
{
    int64_t Live = 0, Calls = 0, FailAt = -1;
};
void* CAlloc(size_t Size, size_t Align, void* U)
{
    Counting& C = *static_cast<Counting*>(U);
    if (C.FailAt >= 0 && C.Calls++ == C.FailAt) return nullptr;
    void* P = nullptr;
    if (posix_memalign(&P, std::max(Align, sizeof(void*)), Size ? Size : 1) != 0) return nullptr;
    C.Live += int64_t(Size);
    return P;
}
void CFree(void* P, size_t Size, void* U)
{
    static_cast<Counting*>(U)->Live -= int64_t(Size);
    std::free(P);
}

TEST(SceneFile, LoadUsesTheAllocatorAndSurvivesAllocationFailures)
{
    Scene A(Shell(5));
    std::vector<uint8_t> F = Image(A.S);
    Counting C;
    sbr_load_options O{};
    O.Allocator = {CAlloc, CFree, &C};
    sbr_svo* S = nullptr;
    ASSERT_EQ(SBR_LoadSceneFromMemory(F.data(), F.size(), &O, &S), SBR_OK);
    EXPECT_GT(C.Live, 0);
    SBR_DestroyScene(S);
    EXPECT_EQ(C.Live, 0);
    for (int64_t K = 0; K < 200; ++K)
    {
        Counting D;
        D.FailAt = K;
        O.Allocator = {CAlloc, CFree, &D};
        sbr_result R = SBR_LoadSceneFromMemory(F.data(), F.size(), &O, &S);
        if (R == SBR_OK)
        {
            SBR_DestroyScene(S);
            EXPECT_EQ(D.Live, 0);
            break;
        }
        EXPECT_EQ(R, SBR_ERROR_OUT_OF_MEMORY);
        EXPECT_EQ(S, nullptr);
        EXPECT_EQ(D.Live, 0) << "leak after failing allocation " << K;
    }
}

// The header gives the exact size of the scene a load makes: a budget of exactly that loads (and
// the scene validates); one byte less is refused before anything is allocated, naming the budget.
TEST(SceneFile, LoadOverTheBudgetIsRefusedFromTheHeader)
{
    Scene A(Shell(7));
    const std::string Path = OutDir() + "/budget.svo";
    ASSERT_EQ(SBR_SaveScene(A.S, Path.c_str(), nullptr), SBR_OK) << SBR_GetLastError();
    Counting Free;
    sbr_load_options O{};
    O.Allocator = {CAlloc, CFree, &Free};
    sbr_svo* S = nullptr;
    ASSERT_EQ(SBR_LoadScene(Path.c_str(), &O, &S), SBR_OK) << SBR_GetLastError();
    const uint64_t Holds = uint64_t(Free.Live);
    SBR_DestroyScene(S);
    for (const bool FromFile : {true, false})
    {
        SCOPED_TRACE(FromFile ? "file" : "memory");
        const std::vector<uint8_t> F = Image(A.S);
        auto Load = [&](uint64_t Limit, Counting& C) {
            sbr_load_options L{};
            L.Allocator = {CAlloc, CFree, &C};
            L.MaxMemoryBytes = Limit;
            L.FullValidation = 1;
            sbr_svo* Out = nullptr;
            const sbr_result R = FromFile ? SBR_LoadScene(Path.c_str(), &L, &Out)
                                          : SBR_LoadSceneFromMemory(F.data(), F.size(), &L, &Out);
            if (Out) SBR_DestroyScene(Out);
            return R;
        };
        Counting Fits;
        Fits.FailAt = int64_t(1) << 40; // counts the calls
        EXPECT_EQ(Load(Holds, Fits), SBR_OK) << SBR_GetLastError();
        EXPECT_GT(Fits.Calls, 0);
        Counting Over;
        Over.FailAt = int64_t(1) << 40;
        EXPECT_EQ(Load(Holds - 1, Over), SBR_ERROR_OUT_OF_MEMORY);
        const std::string Msg = SBR_GetLastError();
        for (const char* Says : {FromFile ? "SBR_LoadScene: " : "SBR_LoadSceneFromMemory: ", "more than the memory budget",
                                 "sbr_load_options.MaxMemoryBytes", "nothing was built"})
            EXPECT_NE(Msg.find(Says), std::string::npos) << Says << " in: " << Msg;
        EXPECT_EQ(Over.Calls, 0) << "allocated before refusing";
        EXPECT_EQ(Over.Live, 0);
        EXPECT_EQ(Fits.Live, 0);
    }
}

// ---- MagicaVoxel .vox ---------------------------------------------------------------------
// The linear byte of sRGB byte S by the transfer function of IEC 61966-2-1, in double.
uint32_t SrgbToLinearByte(uint32_t S)
{
    const double V = S / 255.0;
    const double L = V <= 0.04045 ? V / 12.92 : std::pow((V + 0.055) / 1.055, 2.4);
    return uint32_t(std::lround(L * 255.0));
}

TEST(Vox, ExportImportKeepsVoxelsAndColours)
{
    for (uint32_t Depth : {5u, 9u})
    {
        SCOPED_TRACE("depth " + std::to_string(Depth));
        // Up to 255 distinct colours survive exactly: a box (one colour) and a voxel list.
        std::vector<uint64_t> Codes;
        std::vector<uint32_t> Cols;
        std::mt19937 Rng(5 + Depth);
        const int32_t N = 1 << Depth;
        for (int I = 0; I < 3000; ++I)
        {
            sbr_ivec3 V{int32_t(Rng() % N), int32_t(Rng() % N), int32_t(Rng() % N)};
            Codes.push_back(SBR_MortonEncode(V));
            Cols.push_back(0xFF000000u | (Rng() % 200) * 0x010305u);
        }
        Codes.push_back(SBR_MortonEncode({N - 1, N - 1, N - 1})); // far corner
        Cols.push_back(0xFF0000FFu);
        sbr_voxel_list_desc D{};
        D.MaxDepth = Depth;
        D.Codes = Codes.data();
        D.Count = Codes.size();
        D.Colours = Cols.data();
        Scene A;
        ASSERT_EQ(SBR_CreateSceneFromVoxels(&D, &A.S), SBR_OK) << SBR_GetLastError();
        std::string Path = OutDir() + "/export" + std::to_string(Depth) + ".vox";
        ASSERT_EQ(SBR_ExportVoxFile(A.S, Path.c_str(), nullptr), SBR_OK) << SBR_GetLastError();
        Scene B;
        ASSERT_EQ(SBR_ImportVoxFile(Path.c_str(), nullptr, &B.S), SBR_OK) << SBR_GetLastError();
        ASSERT_EQ(SBR_ValidateScene(B.S), SBR_OK);
        sbr_scene_info I;
        ASSERT_EQ(SBR_GetSceneInfo(B.S, &I), SBR_OK);
        sbr_scene_info IA;
        ASSERT_EQ(SBR_GetSceneInfo(A.S, &IA), SBR_OK);
        EXPECT_EQ(I.MaxDepth, Depth);
        EXPECT_EQ(I.VoxelSize, IA.VoxelSize); // kept by the SBRG chunk
        EXPECT_EQ(I.HasColour, 1u);
        EXPECT_EQ(I.HasNormal, 0u);
        for (size_t K = 0; K < Codes.size(); ++K)
        {
            sbr_voxel_info VA, VB;
            sbr_ivec3 V = SBR_MortonDecode(Codes[K]);
            ASSERT_EQ(SBR_QueryVoxel(A.S, V, &VA), SBR_OK);
            ASSERT_EQ(SBR_QueryVoxel(B.S, V, &VB), SBR_OK);
            ASSERT_EQ(VB.Occupied, 1u);
            // Through the sRGB palette: an 8-bit linear channel comes back within 1.
            EXPECT_EQ(VB.Colour >> 24, VA.Colour >> 24);
            for (int C = 0; C < 3; ++C)
                EXPECT_LE(std::abs(int(VA.Colour >> (8 * C) & 0xFF) - int(VB.Colour >> (8 * C) & 0xFF)), 1);
        }
        sbr_scene_stats SA, SB;
        ASSERT_EQ(SBR_GetSceneStats(A.S, &SA), SBR_OK);
        ASSERT_EQ(SBR_GetSceneStats(B.S, &SB), SBR_OK);
        EXPECT_EQ(SA.Voxels, SB.Voxels);
        // And back: the second export is byte for byte the first.
        std::string Path2 = OutDir() + "/export" + std::to_string(Depth) + "b.vox";
        ASSERT_EQ(SBR_ExportVoxFile(B.S, Path2.c_str(), nullptr), SBR_OK) << SBR_GetLastError();
        EXPECT_EQ(ReadFile(Path), ReadFile(Path2));
    }
    // Many colours: mapped to at most 255, close to the originals; coarse leaves expand.
    Scene S(Shell(6));
    std::string Path = OutDir() + "/shell.vox";
    ASSERT_EQ(SBR_ExportVoxFile(S.S, Path.c_str(), nullptr), SBR_OK) << SBR_GetLastError();
    Scene B;
    ASSERT_EQ(SBR_ImportVoxFile(Path.c_str(), nullptr, &B.S), SBR_OK) << SBR_GetLastError();
    const int32_t N = 64;
    for (int32_t Z = 0; Z < N; ++Z)
        for (int32_t Y = 0; Y < N; ++Y)
            for (int32_t X = 0; X < N; ++X)
            {
                sbr_voxel_info VA, VB;
                ASSERT_EQ(SBR_QueryVoxel(S.S, {X, Y, Z}, &VA), SBR_OK);
                ASSERT_EQ(SBR_QueryVoxel(B.S, {X, Y, Z}, &VB), SBR_OK);
                ASSERT_EQ(VA.Occupied, VB.Occupied);
                if (!VA.Occupied) continue;
                for (int C = 0; C < 3; ++C)
                    ASSERT_LE(std::abs(int(VA.Colour >> (8 * C) & 0xFF) - int(VB.Colour >> (8 * C) & 0xFF)), 40);
            }
    Scene Deep(Shell(12, false, false));
    EXPECT_EQ(SBR_ExportVoxFile(Deep.S, Path.c_str(), nullptr), SBR_ERROR_UNSUPPORTED);
}

// The offset of the first child chunk of MAIN with id Id in a .vox image, or the size when none.
size_t FindVoxChunk(const std::vector<uint8_t>& F, const char* Id)
{
    size_t Pos = 20;
    while (Pos + 12 <= F.size())
    {
        if (std::memcmp(F.data() + Pos, Id, 4) == 0) return Pos;
        uint32_t Content, Children;
        std::memcpy(&Content, F.data() + Pos + 4, 4);
        std::memcpy(&Children, F.data() + Pos + 8, 4);
        Pos += 12 + size_t(Content) + Children;
    }
    return F.size();
}

// The world origin and voxel size travel in an SBRG chunk; a file without it imports as before
// (MagicaVoxel's coordinates, voxel size 1); a malformed one is refused.
// A .vox of a flat slab whose top is a plane sloped at a few angles, imported with DeriveNormals:
// every top voxel away from the slab's sides has a normal within a few degrees of the plane's, and
// a render looking down at the slope shows no stripes (the lit surface varies by at most a few
// levels). Without DeriveNormals the scene has no normals, and the same render shows the steps.
TEST(Vox, DerivedNormalsOfASlopedPlaneAreFlat)
{
    const int32_t N = 64;
    const struct
    {
        double A, B; // the top is y = 32 + A (x - 32) + B (z - 32)
    } kSlopes[] = {{0.25, 0.0}, {0.5, 0.2}, {-0.3, 0.6}, {0.8, 0.0}};
    for (const auto& Sl : kSlopes)
    {
        SCOPED_TRACE("slope " + std::to_string(Sl.A) + ", " + std::to_string(Sl.B));
        auto Height = [&](int X, int Z) { return 32 + Sl.A * (X + 0.5 - 32) + Sl.B * (Z + 0.5 - 32); };
        std::vector<uint64_t> Codes;
        for (int Z = 0; Z < N; ++Z)
            for (int X = 0; X < N; ++X)
                for (int Y = 0; Y < N && Y + 0.5 < Height(X, Z); ++Y) Codes.push_back(SBR_MortonEncode({X, Y, Z}));
        std::vector<uint32_t> Cols(Codes.size(), 0xFF808080u);
        sbr_voxel_list_desc D{};
        D.MaxDepth = 6;
        D.Codes = Codes.data();
        D.Colours = Cols.data();
        D.Count = Codes.size();
        Scene Slab;
        ASSERT_EQ(SBR_CreateSceneFromVoxels(&D, &Slab.S), SBR_OK) << SBR_GetLastError();
        const std::string Path = OutDir() + "/slope.vox";
        ASSERT_EQ(SBR_ExportVoxFile(Slab.S, Path.c_str(), nullptr), SBR_OK) << SBR_GetLastError();
        sbr_vox_options O{};
        O.DeriveNormals = 1;
        Scene S, Flat;
        ASSERT_EQ(SBR_ImportVoxFile(Path.c_str(), &O, &S.S), SBR_OK) << SBR_GetLastError();
        ASSERT_EQ(SBR_ImportVoxFile(Path.c_str(), nullptr, &Flat.S), SBR_OK) << SBR_GetLastError();
        ASSERT_EQ(SBR_ValidateScene(S.S), SBR_OK) << SBR_GetLastError();
        const double L = std::sqrt(Sl.A * Sl.A + 1 + Sl.B * Sl.B);
        const double Nx = -Sl.A / L, Ny = 1 / L, Nz = -Sl.B / L;
        double Worst = 0;
        int Checked = 0;
        // Voxels whose neighbourhood (a radius of 6) holds only the plane, not the slab's sides.
        for (int Z = 7; Z < N - 7; ++Z)
            for (int X = 7; X < N - 7; ++X)
            {
                const int Top = int(std::ceil(Height(X, Z) - 0.5)) - 1; // the column's top voxel
                if (Top < 7 || Top >= N - 7) continue;
                sbr_voxel_info I{};
                ASSERT_EQ(SBR_QueryVoxel(S.S, {X, Top, Z}, &I), SBR_OK);
                ASSERT_EQ(I.Occupied, 1u) << X << " " << Top << " " << Z;
                const double Dot = I.Normal.X * Nx + I.Normal.Y * Ny + I.Normal.Z * Nz;
                Worst = std::max(Worst, std::acos(std::min(1.0, Dot)) * 180 / 3.14159265358979323846);
                ++Checked;
            }
        EXPECT_GT(Checked, 1000);
        EXPECT_LE(Worst, 3.0) << "degrees off the plane's normal";
        // Look down at the middle of the slope along its normal, from a little to the side.
        sbr_scene_info Info{};
        ASSERT_EQ(SBR_GetSceneInfo(S.S, &Info), SBR_OK);
        const double H = Info.VoxelSize;
        const sbr_dvec3 Mid{Info.Origin.X + 32 * H, Info.Origin.Y + 32 * H, Info.Origin.Z + 32 * H};
        const sbr_dvec3 Eye{Mid.X + 40 * H * (Nx + 0.2), Mid.Y + 40 * H * Ny, Mid.Z + 40 * H * (Nz + 0.1)};
        sbr_view_data V{};
        V.Width = V.Height = 96;
        V.FovY = 0.5;
        ASSERT_EQ(SBR_LookAt(&V, Eye, Mid, {0, 1, 0}), SBR_OK);
        auto Range = [&](const sbr_svo* Sc) {
            std::vector<uint8_t> Px(size_t(V.Width) * V.Height * 4);
            EXPECT_EQ(SBR_RenderImageCPU(Sc, &V, nullptr, Px.data(), nullptr, nullptr), SBR_OK) << SBR_GetLastError();
            int Lo = 255, Hi = 0;
            for (uint32_t Y = 24; Y < 72; ++Y)
                for (uint32_t X = 24; X < 72; ++X)
                {
                    const uint8_t* P = &Px[(size_t(Y) * V.Width + X) * 4];
                    const int G = (P[0] * 299 + P[1] * 587 + P[2] * 114) / 1000;
                    Lo = std::min(Lo, G), Hi = std::max(Hi, G);
                }
            return Hi - Lo;
        };
        const int Smooth = Range(S.S), Steps = Range(Flat.S);
        EXPECT_LE(Smooth, 3) << "stripes on the flat slope";
        EXPECT_GT(Steps, 3) << "the face normals show no steps: the render does not see the slope";
    }
}

TEST(Vox, ExportImportKeepsOriginAndVoxelSize)
{
    const uint32_t Depth = 5;
    const int32_t N = 1 << Depth;
    std::vector<uint64_t> Codes;
    std::mt19937 Rng(11);
    for (int I = 0; I < 500; ++I)
        Codes.push_back(SBR_MortonEncode({int32_t(Rng() % N), int32_t(Rng() % N), int32_t(Rng() % N)}));
    sbr_voxel_list_desc D{};
    D.MaxDepth = Depth;
    D.Origin = sbr_dvec3{-3.5, 10.25, 7.0};
    D.VoxelSize = 0.125;
    D.Codes = Codes.data();
    D.Count = Codes.size();
    Scene A;
    ASSERT_EQ(SBR_CreateSceneFromVoxels(&D, &A.S), SBR_OK) << SBR_GetLastError();
    const std::string Path = OutDir() + "/grid.vox";
    ASSERT_EQ(SBR_ExportVoxFile(A.S, Path.c_str(), nullptr), SBR_OK) << SBR_GetLastError();
    auto ExpectSameVoxelsAt = [&](const sbr_svo* B) {
        for (uint64_t C : Codes)
        {
            sbr_voxel_info VB;
            ASSERT_EQ(SBR_QueryVoxel(B, SBR_MortonDecode(C), &VB), SBR_OK);
            ASSERT_EQ(VB.Occupied, 1u);
        }
        sbr_scene_stats SA, SB;
        ASSERT_EQ(SBR_GetSceneStats(A.S, &SA), SBR_OK);
        ASSERT_EQ(SBR_GetSceneStats(B, &SB), SBR_OK);
        EXPECT_EQ(SA.Voxels, SB.Voxels);
    };
    {
        Scene B;
        ASSERT_EQ(SBR_ImportVoxFile(Path.c_str(), nullptr, &B.S), SBR_OK) << SBR_GetLastError();
        sbr_scene_info I;
        ASSERT_EQ(SBR_GetSceneInfo(B.S, &I), SBR_OK);
        EXPECT_EQ(I.MaxDepth, Depth);
        EXPECT_EQ(I.Origin.X, -3.5);
        EXPECT_EQ(I.Origin.Y, 10.25);
        EXPECT_EQ(I.Origin.Z, 7.0);
        EXPECT_EQ(I.VoxelSize, 0.125);
        ExpectSameVoxelsAt(B.S);
    }
    // The chunk as docs/FORMAT.md gives it: "SBRG", 32 content bytes, no children, four f64.
    const std::vector<uint8_t> F = ReadFile(Path);
    const size_t At = FindVoxChunk(F, "SBRG");
    ASSERT_LE(At + 44, F.size());
    std::vector<uint8_t> Want(44, 0);
    std::memcpy(Want.data(), "SBRG", 4);
    Want[4] = 32;
    const double Fields[4] = {-3.5, 10.25, 7.0, 0.125};
    std::memcpy(Want.data() + 12, Fields, sizeof Fields); // little-endian host, as the file
    EXPECT_EQ(std::vector<uint8_t>(F.begin() + std::ptrdiff_t(At), F.begin() + std::ptrdiff_t(At + 44)), Want);
    // Without the chunk (as MagicaVoxel saves the file): origin 0, voxel size 1, the same voxels.
    {
        std::vector<uint8_t> G = F;
        G.erase(G.begin() + std::ptrdiff_t(At), G.begin() + std::ptrdiff_t(At + 44));
        uint32_t MainChildren;
        std::memcpy(&MainChildren, G.data() + 16, 4);
        MainChildren -= 44;
        std::memcpy(G.data() + 16, &MainChildren, 4);
        WriteFile(Path, G);
        Scene B;
        ASSERT_EQ(SBR_ImportVoxFile(Path.c_str(), nullptr, &B.S), SBR_OK) << SBR_GetLastError();
        sbr_scene_info I;
        ASSERT_EQ(SBR_GetSceneInfo(B.S, &I), SBR_OK);
        EXPECT_EQ(I.Origin.X, 0.0);
        EXPECT_EQ(I.Origin.Y, 0.0);
        EXPECT_EQ(I.Origin.Z, 0.0);
        EXPECT_EQ(I.VoxelSize, 1.0);
        ExpectSameVoxelsAt(B.S);
    }
    // Malformed: a zero or NaN voxel size, an infinite origin: SBR_ERROR_CORRUPT naming the chunk.
    for (int Field : {3, 0})
        for (double Bad : {0.0, std::nan(""), -1.0, HUGE_VAL})
        {
            if (Field == 0 && Bad != HUGE_VAL) continue;
            std::vector<uint8_t> G = F;
            std::memcpy(G.data() + At + 12 + 8 * size_t(Field), &Bad, 8);
            WriteFile(Path, G);
            Scene B;
            EXPECT_EQ(SBR_ImportVoxFile(Path.c_str(), nullptr, &B.S), SBR_ERROR_CORRUPT) << Field << " " << Bad;
            EXPECT_NE(std::string(SBR_GetLastError()).find("SBRG"), std::string::npos) << SBR_GetLastError();
        }
}

// A hand-written file: two models, one rotated and translated by the scene graph, palette colours.
TEST(Vox, SceneGraphTransformsAndBadFiles)
{
    std::vector<uint8_t> F;
    auto U32 = [&](uint32_t V) { for (int I = 0; I < 4; ++I) F.push_back(uint8_t(V >> (8 * I))); };
    auto Id = [&](const char* S) { F.insert(F.end(), S, S + 4); };
    auto Str = [&](const std::string& S) { U32(uint32_t(S.size())); F.insert(F.end(), S.begin(), S.end()); };
    std::vector<size_t> Open;
    auto Begin = [&](const char* S) { Id(S); Open.push_back(F.size()); U32(0); U32(0); };
    auto End = [&]() { size_t At = Open.back(); Open.pop_back(); Put32(F, At, uint32_t(F.size() - At - 8)); };
    Id("VOX ");
    U32(150);
    Id("MAIN");
    U32(0);
    size_t MainKids = F.size();
    U32(0);
    // Model 0: 2x1x1 (x = 0: colour 1, x = 1: colour 2). Model 1: a single voxel of colour 3.
    Begin("SIZE"); U32(2); U32(1); U32(1); End();
    Begin("XYZI"); U32(2); F.insert(F.end(), {0, 0, 0, 1, 1, 0, 0, 2}); End();
    Begin("SIZE"); U32(1); U32(1); U32(1); End();
    Begin("XYZI"); U32(1); F.insert(F.end(), {0, 0, 0, 3}); End();
    // 0: transform -> 1: group {2, 4}; 2: transform (rotate x -> y, t = 10 0 0) -> 3: shape model 0;
    // 4: transform (t = 0 0 5) -> 5: shape model 1.
    Begin("nTRN"); U32(0); U32(0); U32(1); U32(0xFFFFFFFF); U32(0xFFFFFFFF); U32(1); U32(0); End();
    Begin("nGRP"); U32(1); U32(0); U32(2); U32(2); U32(4); End();
    // _r: row 0 non-zero in column 1, row 1 in column 0 (bits 2-3 = 0), row 2 in column 2: 1.
    Begin("nTRN"); U32(2); U32(0); U32(3); U32(0xFFFFFFFF); U32(0); U32(1); U32(2); Str("_r"); Str("1"); Str("_t"); Str("10 0 0"); End();
    Begin("nSHP"); U32(3); U32(0); U32(1); U32(0); U32(0); End();
    Begin("nTRN"); U32(4); U32(0); U32(5); U32(0xFFFFFFFF); U32(0); U32(1); U32(1); Str("_t"); Str("0 0 5"); End();
    Begin("nSHP"); U32(5); U32(0); U32(1); U32(1); U32(0); End();
    Begin("RGBA");
    for (uint32_t I = 0; I < 256; ++I) U32(0xFF000000u | ((I + 1) * 64 & 0xFF) * 0x010101u); // index i: grey 64 i
    End();
    Put32(F, MainKids, uint32_t(F.size() - MainKids - 4));
    const std::string Path = OutDir() + "/graph.vox";
    WriteFile(Path, F);
    Scene S;
    ASSERT_EQ(SBR_ImportVoxFile(Path.c_str(), nullptr, &S.S), SBR_OK) << SBR_GetLastError();
    sbr_scene_stats St;
    ASSERT_EQ(SBR_GetSceneStats(S.S, &St), SBR_OK);
    EXPECT_EQ(St.Voxels, 3u);
    // Model 0 (even x side 2, pivot at x = 1) rotated so x runs along y: MagicaVoxel voxels
    // (10, -1, 0) [colour 1] and (10, 0, 0) [colour 2]; model 1 at (0, 0, 5) [colour 3].
    // Sabre (x, z, -1 - y): (10, 0, 0), (10, 0, -1), (0, 5, -1); the grid starts at (0, 0, -1).
    sbr_scene_info I;
    ASSERT_EQ(SBR_GetSceneInfo(S.S, &I), SBR_OK);
    EXPECT_EQ(I.Origin.X, 0.0);
    EXPECT_EQ(I.Origin.Y, 0.0);
    EXPECT_EQ(I.Origin.Z, -1.0);
    struct Want { sbr_dvec3 W; uint32_t Grey; } Wants[] = {{{10.5, 0.5, 0.5}, 64}, {{10.5, 0.5, -0.5}, 128}, {{0.5, 5.5, -0.5}, 192}};
    for (const Want& W : Wants)
    {
        sbr_ivec3 V;
        ASSERT_EQ(SBR_WorldToVoxel(S.S, W.W, &V), SBR_OK);
        sbr_voxel_info VI;
        ASSERT_EQ(SBR_QueryVoxel(S.S, V, &VI), SBR_OK);
        EXPECT_EQ(VI.Occupied, 1u) << W.W.X << "," << W.W.Y << "," << W.W.Z;
        // The palette is sRGB: grey level g is stored as the linear byte of g (IEC 61966-2-1).
        EXPECT_EQ(VI.Colour, 0xFF000000u | SrgbToLinearByte(W.Grey) * 0x010101u) << W.Grey;
    }
    // Truncations, flips and garbage: refused or a valid scene, never a crash.
    std::mt19937 Rng(3);
    for (size_t Len = 0; Len < F.size(); ++Len)
    {
        WriteFile(Path, std::vector<uint8_t>(F.begin(), F.begin() + std::ptrdiff_t(Len)));
        Scene B;
        if (SBR_ImportVoxFile(Path.c_str(), nullptr, &B.S) == SBR_OK)
        {
            EXPECT_EQ(SBR_ValidateScene(B.S), SBR_OK);
        }
    }
    for (int K = 0; K < 1500; ++K)
    {
        std::vector<uint8_t> G = F;
        size_t Bit = Rng() % (G.size() * 8);
        G[Bit / 8] ^= uint8_t(1u << (Bit % 8));
        WriteFile(Path, G);
        Scene B;
        if (SBR_ImportVoxFile(Path.c_str(), nullptr, &B.S) == SBR_OK)
        {
            ASSERT_EQ(SBR_ValidateScene(B.S), SBR_OK);
        }
    }
    Scene B;
    EXPECT_EQ(SBR_ImportVoxFile(OutDir().c_str(), nullptr, &B.S), SBR_ERROR_IO);
    WriteFile(Path, {});
    EXPECT_EQ(SBR_ImportVoxFile(Path.c_str(), nullptr, &B.S), SBR_ERROR_CORRUPT);
}

// ---- the sabre command line ---------------------------------------------------------------
// Whether the build runs under a sanitizer that reserves far more address space than a ulimit -v
// of a few hundred MiB allows.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define SABRE_TEST_BIG_SHADOW 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || __has_feature(memory_sanitizer)
#define SABRE_TEST_BIG_SHADOW 1
#endif
#endif
#if defined(SABRE_CLI)
struct CliRun
{
    int Code;
    std::string Out, Err;
};

// Runs `sabre Args` through the shell, after the shell commands Before (e.g. a ulimit).
CliRun Sabre(const std::string& Args, const std::string& Before = "")
{
    // Per test: ctest runs the Cli tests of one executable as parallel processes.
    const std::string Base = OutDir() + "/cli_" + ::testing::UnitTest::GetInstance()->current_test_info()->name();
    const std::string Cmd = Before + "'" + SABRE_CLI + "' " + Args + " >'" + Base + ".out' 2>'" + Base + ".err'";
    int Status = std::system(Cmd.c_str());
    CliRun R;
    R.Code = WIFEXITED(Status) ? WEXITSTATUS(Status) : -1;
    std::vector<uint8_t> O = ReadFile(Base + ".out"), E = ReadFile(Base + ".err");
    R.Out.assign(O.begin(), O.end());
    R.Err.assign(E.begin(), E.end());
    return R;
}

size_t Lines(const std::string& S) { return size_t(std::count(S.begin(), S.end(), '\n')); }
#endif


TEST(Cli, SaveInfoRenderConvertAndFailures)
{
#if !defined(SABRE_CLI)
    GTEST_SKIP() << "the command-line tests run in the default build only";
#else
    const std::string D = OutDir() + "/cli_save"; // per test: the Cli tests run in parallel
    std::system(("rm -rf '" + D + "' && mkdir -p '" + D + "'").c_str());
    Scene A(Shell(7));
    const std::string Svo = D + "/shell.svo";
    ASSERT_EQ(SBR_SaveScene(A.S, Svo.c_str(), nullptr), SBR_OK);

    CliRun R = Sabre("info '" + Svo + "'");
    EXPECT_EQ(R.Code, 0) << R.Err;
    EXPECT_NE(R.Out.find("format version   " + std::to_string(SBR_SCENE_FILE_VERSION)), std::string::npos) << R.Out;
    EXPECT_NE(R.Out.find("channels         2"), std::string::npos) << R.Out;
    EXPECT_NE(R.Out.find("channel 1      normal"), std::string::npos) << R.Out;
    {
        // A user channel, listed from the file's table.
        const uint64_t Codes[2] = {SBR_MortonEncode({1, 2, 3}), SBR_MortonEncode({5, 5, 5})};
        const uint16_t Depth[2] = {7, 9};
        const void* Values[1] = {Depth};
        const sbr_channel_desc Desc{"depth_mm", SBR_CHANNEL_U16, 1, SBR_REDUCE_MAX, {}};
        sbr_voxel_list_desc L{};
        L.MaxDepth = 3;
        L.Codes = Codes;
        L.Count = 2;
        L.Channels = &Desc;
        L.ChannelCount = 1;
        L.ChannelValues = Values;
        Scene U;
        ASSERT_EQ(SBR_CreateSceneFromVoxels(&L, &U.S), SBR_OK) << SBR_GetLastError();
        ASSERT_EQ(SBR_SaveScene(U.S, (D + "/user.svo").c_str(), nullptr), SBR_OK) << SBR_GetLastError();
        const CliRun UR = Sabre("info '" + D + "/user.svo'");
        EXPECT_EQ(UR.Code, 0) << UR.Err;
        EXPECT_NE(UR.Out.find("channels         1"), std::string::npos) << UR.Out;
        EXPECT_NE(UR.Out.find("depth_mm"), std::string::npos) << UR.Out;
        EXPECT_NE(UR.Out.find("u16 x 1  max"), std::string::npos) << UR.Out;
    }
    EXPECT_NE(R.Out.find("validation       ok"), std::string::npos) << R.Out;
    sbr_scene_stats St;
    ASSERT_EQ(SBR_GetSceneStats(A.S, &St), SBR_OK);
    EXPECT_NE(R.Out.find("voxels           " + std::to_string(St.Voxels)), std::string::npos) << R.Out;

    // Render the file; the PNG matches an in-process render of the loaded scene byte for byte
    // is not required (PNG encoding), but it must exist and the hit count must match.
    R = Sabre("render '" + Svo + "' '" + D + "/shell.png' --size 64x48");
    EXPECT_EQ(R.Code, 0) << R.Err;
    EXPECT_GT(ReadFile(D + "/shell.png").size(), 100u);
    EXPECT_NE(R.Out.find("render: 3072 rays"), std::string::npos) << R.Out;

    // Convert to .vox and back; the voxel count survives.
    R = Sabre("voxelize '" + Svo + "' '" + D + "/shell.vox'");
    EXPECT_EQ(R.Code, 0) << R.Err;
    R = Sabre("voxelize '" + D + "/shell.vox' '" + D + "/back.svo'");
    EXPECT_EQ(R.Code, 0) << R.Err;
    R = Sabre("info '" + D + "/back.svo'");
    EXPECT_EQ(R.Code, 0) << R.Err;
    EXPECT_NE(R.Out.find("voxels           " + std::to_string(St.Voxels)), std::string::npos) << R.Out;

    // Every command has --help.
    for (const char* Cmd : {"", "render", "info", "voxelize", "edit", "bench"})
    {
        R = Sabre(std::string(Cmd) + " --help");
        EXPECT_EQ(R.Code, 0) << Cmd;
        EXPECT_NE(R.Out.find("Usage"), std::string::npos) << Cmd;
    }

    // Failures: non-zero, one line on stderr, the old output intact.
    const std::vector<uint8_t> Old = ReadFile(Svo);
    std::vector<uint8_t> Bad = Old;
    Bad[Bad.size() / 2] ^= 4;
    WriteFile(D + "/flipped.svo", Bad);
    WriteFile(D + "/short.svo", std::vector<uint8_t>(Old.begin(), Old.begin() + 100));
    WriteFile(D + "/empty.svo", {});
    WriteFile(D + "/text.svo", {'h', 'e', 'l', 'l', 'o'});
    WriteFile(D + "/file", {'x'});
    const std::string Fails[] = {
        "info '" + D + "/flipped.svo'",
        "info '" + D + "/short.svo'",
        "info '" + D + "/empty.svo'",
        "info '" + D + "/text.svo'",
        "info '" + D + "'",
        "info '" + D + "/missing.svo'",
        "render '" + D + "/flipped.svo' '" + D + "/x.png'",
        "render '" + Svo + "' '" + D + "/x.png' --size 0x5",
        "voxelize '" + D + "/short.svo' '" + Svo + "'",
        "voxelize '" + Svo + "' '" + D + "/file/out.svo'",
        "voxelize '" + Svo + "' '" + D + "'",
        "voxelize '" + Svo + "' '" + D + "/out.txt'",
        "voxelize '" + D + "/missing.glb' '" + Svo + "' --depth 6",
        "render",
        "nosuchcommand",
    };
    for (const std::string& F : Fails)
    {
        R = Sabre(F);
        EXPECT_NE(R.Code, 0) << F;
        EXPECT_EQ(Lines(R.Err), 1u) << F << ": " << R.Err;
        EXPECT_EQ(ReadFile(Svo), Old) << F;
    }
#endif
}

TEST(Cli, VoxelizeSharedMesh)
{
#if !defined(SABRE_CLI)
    GTEST_SKIP() << "the command-line tests run in the default build only";
#else
    const std::string Mesh = std::string(SABRE_MESH_DIR) + "/bunny_lowres.glb";
    if (!std::ifstream(Mesh)) GTEST_SKIP() << Mesh << " is not there";
    const std::string D = OutDir() + "/cli_mesh";
    ::mkdir(D.c_str(), 0777);
    CliRun R = Sabre("voxelize '" + Mesh + "' '" + D + "/bunny.svo' --depth 7");
    if (R.Code != 0 && R.Err.find("not available") != std::string::npos) GTEST_SKIP() << R.Err;
    ASSERT_EQ(R.Code, 0) << R.Err;
    EXPECT_NE(R.Out.find("voxels"), std::string::npos);
    Scene S;
    ASSERT_EQ(SBR_LoadScene((D + "/bunny.svo").c_str(), nullptr, &S.S), SBR_OK) << SBR_GetLastError();
    sbr_scene_stats St;
    ASSERT_EQ(SBR_GetSceneStats(S.S, &St), SBR_OK);
    EXPECT_GT(St.Voxels, 1000u);
    R = Sabre("render '" + Mesh + "' '" + D + "/bunny.png' --depth 7 --size 64x48");
    EXPECT_EQ(R.Code, 0) << R.Err;
    R = Sabre("render '" + Mesh + "' '" + D + "/bunny.png'");
    EXPECT_NE(R.Code, 0) << "a mesh needs --depth";
#endif
}

// `sabre voxelize --material`: the written file's material channel and palette equal the library's
// import with SBR_IMPORT_MATERIAL voxel by voxel, and `sabre info` lists its channels with what
// SBR_GetChannelInfo says of the file.
// `sabre edit --set`: a paint brush writes exactly the channels given, by their types, and leaves
// every other channel and voxel as it was (the input scene queried voxel by voxel is the
// reference); bad values are refused and write nothing.
TEST(Cli, EditSetsUserChannels)
{
#if !defined(SABRE_CLI)
    GTEST_SKIP() << "the command-line tests run in the default build only";
#else
    const std::string D = OutDir() + "/cli_set";
    std::system(("rm -rf '" + D + "' && mkdir -p '" + D + "'").c_str());
    Scene A(Shell(5, true, false));
    const sbr_channel_desc Material{"material", SBR_CHANNEL_U8, 1, SBR_REDUCE_MODE, {}};
    const sbr_channel_desc Tint{"tint", SBR_CHANNEL_U16, 2, SBR_REDUCE_MAX, {}};
    const sbr_channel_desc Heat{"heat", SBR_CHANNEL_F16, 1, SBR_REDUCE_MEAN, {}};
    uint32_t CM = 0, CT = 0, CH = 0;
    ASSERT_EQ(SBR_AddChannel(A.S, &Material, &CM), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_AddChannel(A.S, &Tint, &CT), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_AddChannel(A.S, &Heat, &CH), SBR_OK) << SBR_GetLastError();
    const std::string In = D + "/in.svo", Out = D + "/out.svo";
    ASSERT_EQ(SBR_SaveScene(A.S, In.c_str(), nullptr), SBR_OK) << SBR_GetLastError();
    const std::string Box = " --brush box --op paint --min 0,0,0 --max 15,31,31";
    CliRun R = Sabre("edit '" + In + "' '" + Out + "'" + Box + " --set material=7 --set tint=3,65535 --set heat=0.3");
    ASSERT_EQ(R.Code, 0) << R.Err;
    Scene B;
    ASSERT_EQ(SBR_LoadScene(Out.c_str(), nullptr, &B.S), SBR_OK) << SBR_GetLastError();
    sbr_scene_info Info{};
    ASSERT_EQ(SBR_GetSceneInfo(A.S, &Info), SBR_OK);
    std::vector<sbr_value> VA(Info.ChannelCount), VB(Info.ChannelCount);
    uint64_t Painted = 0;
    for (int Z = 0; Z < 32; ++Z)
        for (int Y = 0; Y < 32; ++Y)
            for (int X = 0; X < 32; ++X)
            {
                sbr_voxel_info IA{}, IB{};
                ASSERT_EQ(SBR_QueryVoxelValues(A.S, {X, Y, Z}, &IA, VA.data(), Info.ChannelCount), SBR_OK);
                ASSERT_EQ(SBR_QueryVoxelValues(B.S, {X, Y, Z}, &IB, VB.data(), Info.ChannelCount), SBR_OK);
                ASSERT_EQ(IA.Occupied, IB.Occupied) << X << " " << Y << " " << Z;
                if (!IA.Occupied) continue;
                EXPECT_EQ(IA.Colour, IB.Colour) << X << " " << Y << " " << Z; // paint with --set only: colour kept
                if (X <= 15)
                {
                    ++Painted;
                    EXPECT_EQ(VB[CM].U8[0], 7u);
                    EXPECT_EQ(VB[CT].U16[0], 3u);
                    EXPECT_EQ(VB[CT].U16[1], 65535u);
                    EXPECT_EQ(VB[CH].U16[0], SBR_HalfFromFloat(0.3f));
                }
                else
                    for (uint32_t C = 0; C < Info.ChannelCount; ++C)
                        EXPECT_EQ(std::memcmp(&VA[C], &VB[C], sizeof(sbr_value)), 0) << C << ": " << X << " " << Y << " " << Z;
            }
    EXPECT_GT(Painted, 100u);
    EXPECT_EQ(SBR_FloatFromHalf(SBR_HalfFromFloat(0.3f)), SBR_FloatFromHalf(0x34CDu)); // 0.3 rounds to 0x34CD
    // Refusals name the problem, exit non-zero and write nothing.
    const std::string Bad = D + "/bad.svo";
    const std::pair<std::string, std::string> Cases[] = {
        {Box + " --set material=256", "0..255"},
        {Box + " --set material=1.5", "whole numbers"},
        {Box + " --set tint=3", "tint"},
        {Box + " --set nope=1", "no channel 'nope'"},
        {Box + " --set colour=1", "built-in"},
        {Box + " --set material", "NAME=V"},
        {" --brush box --op remove --min 0,0,0 --max 3,3,3 --set material=1", "add or paint"},
    };
    for (const auto& K : Cases)
    {
        R = Sabre("edit '" + In + "' '" + Bad + "'" + K.first);
        EXPECT_NE(R.Code, 0) << K.first;
        EXPECT_NE(R.Err.find(K.second), std::string::npos) << K.first << ": " << R.Err;
        EXPECT_FALSE(std::ifstream(Bad)) << K.first;
    }
#endif
}

TEST(Cli, VoxelizeMaterialAndInfoChannels)
{
#if !defined(SABRE_CLI)
    GTEST_SKIP() << "the command-line tests run in the default build only";
#else
    const std::string Mesh = std::string(SABRE_MESH_DIR) + "/2CylinderEngine.glb";
    if (!std::ifstream(Mesh)) GTEST_SKIP() << Mesh << " is not there";
    const std::string D = OutDir() + "/cli_material";
    ::mkdir(D.c_str(), 0777);
    const std::string Svo = D + "/engine.svo";
    CliRun R = Sabre("voxelize '" + Mesh + "' '" + Svo + "' --depth 6 --material");
    if (R.Code != 0 && R.Err.find("not available") != std::string::npos) GTEST_SKIP() << R.Err;
    ASSERT_EQ(R.Code, 0) << R.Err;
    Scene F, L;
    ASSERT_EQ(SBR_LoadScene(Svo.c_str(), nullptr, &F.S), SBR_OK) << SBR_GetLastError();
    sbr_import_options O{};
    O.Flags = SBR_IMPORT_MATERIAL;
    ASSERT_EQ(SBR_ImportGLBFile(Mesh.c_str(), 6, &O, &L.S), SBR_OK) << SBR_GetLastError();
    uint32_t CF = 0, CL = 0;
    ASSERT_EQ(SBR_FindChannel(F.S, "material", &CF), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_FindChannel(L.S, "material", &CL), SBR_OK) << SBR_GetLastError();
    sbr_scene_info IF{};
    ASSERT_EQ(SBR_GetSceneInfo(F.S, &IF), SBR_OK);
    std::vector<sbr_value> VF(IF.ChannelCount), VL(IF.ChannelCount);
    std::set<int> Seen;
    for (int Z = 0; Z < 64; ++Z)
        for (int Y = 0; Y < 64; ++Y)
            for (int X = 0; X < 64; ++X)
            {
                sbr_voxel_info A{}, B{};
                ASSERT_EQ(SBR_QueryVoxelValues(F.S, sbr_ivec3{X, Y, Z}, &A, VF.data(), uint32_t(VF.size())), SBR_OK);
                ASSERT_EQ(SBR_QueryVoxelValues(L.S, sbr_ivec3{X, Y, Z}, &B, VL.data(), uint32_t(VL.size())), SBR_OK);
                ASSERT_EQ(A.Occupied, B.Occupied) << X << " " << Y << " " << Z;
                if (!A.Occupied) continue;
                ASSERT_EQ(VF[CF].U8[0], VL[CL].U8[0]) << X << " " << Y << " " << Z;
                Seen.insert(VF[CF].U8[0]);
            }
    EXPECT_GT(Seen.size(), 10u) << "the engine's materials reach the voxels";
    std::vector<sbr_palette_entry> PF(SBR_PALETTE_SIZE), PL(SBR_PALETTE_SIZE);
    ASSERT_EQ(SBR_GetPalette(F.S, 0, SBR_PALETTE_SIZE, PF.data()), SBR_OK);
    ASSERT_EQ(SBR_GetPalette(L.S, 0, SBR_PALETTE_SIZE, PL.data()), SBR_OK);
    EXPECT_EQ(std::memcmp(PF.data(), PL.data(), PF.size() * sizeof(sbr_palette_entry)), 0);

    R = Sabre("info '" + Svo + "'");
    ASSERT_EQ(R.Code, 0) << R.Err;
    EXPECT_NE(R.Out.find("channels         " + std::to_string(IF.ChannelCount) + "\n"), std::string::npos) << R.Out;
    for (uint32_t I = 0; I < IF.ChannelCount; ++I)
    {
        sbr_channel_info C{};
        ASSERT_EQ(SBR_GetChannelInfo(F.S, I, &C), SBR_OK);
        const size_t At = R.Out.find("  channel " + std::to_string(I) + " ");
        ASSERT_NE(At, std::string::npos) << R.Out;
        const std::string Line = R.Out.substr(At, R.Out.find('\n', At) - At);
        EXPECT_NE(Line.find(C.Name), std::string::npos) << Line;
        EXPECT_NE(Line.find("bytes " + std::to_string(C.Bytes) + "  uniform blocks " + std::to_string(C.UniformBlocks)),
                  std::string::npos)
            << Line;
        if (std::string(C.Name) == "material")
        {
            EXPECT_NE(Line.find("u8 x 1  mode"), std::string::npos) << Line;
            EXPECT_NE(Line.find("default 0 "), std::string::npos) << Line;
            EXPECT_GT(C.Bytes, 0u);
        }
        if (std::string(C.Name) == "colour")
        {
            EXPECT_NE(Line.find("built-in default 255,255,255,255"), std::string::npos) << Line;
        }
    }
    // Without --material there is no channel.
    R = Sabre("voxelize '" + Mesh + "' '" + D + "/plain.svo' --depth 5");
    ASSERT_EQ(R.Code, 0) << R.Err;
    R = Sabre("info '" + D + "/plain.svo'");
    EXPECT_NE(R.Out.find("channels         2\n"), std::string::npos) << R.Out;
    EXPECT_EQ(R.Out.find("  channel 2 "), std::string::npos) << R.Out;
#endif
}

// `sabre info MESH --depth D` voxelises the mesh at D: the same voxel count as the library's import.
TEST(Cli, InfoOfAMeshUsesItsDepth)
{
#if !defined(SABRE_CLI)
    GTEST_SKIP() << "the command-line tests run in the default build only";
#else
    const std::string Mesh = std::string(SABRE_MESH_DIR) + "/bunny_lowres.glb";
    if (!std::ifstream(Mesh)) GTEST_SKIP() << Mesh << " is not there";
    Scene Ref;
    if (SBR_ImportGLBFile(Mesh.c_str(), 6, nullptr, &Ref.S) == SBR_ERROR_UNSUPPORTED) GTEST_SKIP() << SBR_GetLastError();
    ASSERT_NE(Ref.S, nullptr) << SBR_GetLastError();
    sbr_scene_stats St;
    ASSERT_EQ(SBR_GetSceneStats(Ref.S, &St), SBR_OK);
    CliRun R = Sabre("info '" + Mesh + "' --depth 6");
    EXPECT_EQ(R.Code, 0) << R.Err;
    EXPECT_NE(R.Out.find("voxels           " + std::to_string(St.Voxels) + "\n"), std::string::npos) << R.Out;
    EXPECT_NE(R.Out.find("validation       ok"), std::string::npos) << R.Out;
    R = Sabre("info '" + Mesh + "'");
    EXPECT_NE(R.Code, 0);
    EXPECT_NE(R.Err.find("--depth"), std::string::npos) << R.Err;

    // --max-voxels reaches sbr_import_options.MaxVoxels, and the refusal names the flag.
    const std::string D = OutDir() + "/cli_max_voxels";
    std::system(("rm -rf '" + D + "' && mkdir -p '" + D + "'").c_str());
    R = Sabre("voxelize '" + Mesh + "' '" + D + "/a.svo' --depth 6 --max-voxels 100");
    EXPECT_NE(R.Code, 0);
    EXPECT_EQ(Lines(R.Err), 1u) << R.Err;
    EXPECT_NE(R.Err.find("MaxVoxels"), std::string::npos) << R.Err;
    EXPECT_NE(R.Err.find("--max-voxels"), std::string::npos) << R.Err;
    EXPECT_FALSE(std::ifstream(D + "/a.svo"));
    R = Sabre("info '" + Mesh + "' --depth 6 --max-voxels 100");
    EXPECT_NE(R.Code, 0);
    EXPECT_NE(R.Err.find("--max-voxels"), std::string::npos) << R.Err;
    R = Sabre("voxelize '" + Mesh + "' '" + D + "/a.svo' --depth 6 --max-voxels " + std::to_string(St.Voxels * 4));
    EXPECT_EQ(R.Code, 0) << R.Err;
    R = Sabre("voxelize '" + Mesh + "' '" + D + "/b.svo' --depth 6 --max-voxels 1e6");
    EXPECT_NE(R.Code, 0);
    EXPECT_NE(R.Err.find("'1e6' is not a whole number"), std::string::npos) << R.Err;
#endif
}

// Errors that say what is wrong: the unknown command, the bad number, the missing folder.
TEST(Cli, ErrorsNameTheProblem)
{
#if !defined(SABRE_CLI)
    GTEST_SKIP() << "the command-line tests run in the default build only";
#else
    const std::string D = OutDir() + "/cli_errors";
    std::system(("rm -rf '" + D + "' && mkdir -p '" + D + "'").c_str());
    Scene A(Shell(5));
    const std::string Svo = D + "/in.svo";
    ASSERT_EQ(SBR_SaveScene(A.S, Svo.c_str(), nullptr), SBR_OK);
    struct Case
    {
        std::string Args, Says, MustNotSay;
    };
    const Case Cases[] = {
        {"nosuchcommand", "unknown command 'nosuchcommand'", ""},
        {"nosuchcommand --depth 3", "unknown command 'nosuchcommand'", ""},
        {"info --scene box --depth abc", "'abc' is not a whole number", "range"},
        {"render " + D + "/x.png --depth 4.5", "'4.5' is not a whole number", "range"},
        {"voxelize '" + Svo + "' " + D + "/x.svo --depth abc", "'abc' is not a whole number", "range"},
        {"info --scene box --depth 21", "21 is not in 1..20", ""},
        {"info --scene box --depth 0", "0 is not in 1..20", ""},
        {"voxelize '" + Svo + "' '" + D + "/missing/sub/out.svo'", D + "/missing/sub does not exist", ""},
        {"voxelize '" + Svo + "' '" + D + "/missing/out.vox'", D + "/missing does not exist", ""},
        {"edit '" + Svo + "' '" + D + "/missing/out.svo' --center 8,8,8 --radius 3", D + "/missing does not exist", ""},
        {"render --scene box --depth 4 '" + D + "/missing/x.png' --cpu", D + "/missing does not exist", ""},
        {"voxelize '" + Svo + "' '" + Svo + "/out.svo'", Svo + " is not a folder", ""},
    };
    for (const Case& C : Cases)
    {
        CliRun R = Sabre(C.Args);
        EXPECT_NE(R.Code, 0) << C.Args;
        EXPECT_EQ(Lines(R.Err), 1u) << C.Args << ": " << R.Err;
        EXPECT_NE(R.Err.find(C.Says), std::string::npos) << C.Args << ": " << R.Err;
        if (!C.MustNotSay.empty())
        {
            EXPECT_EQ(R.Err.find(C.MustNotSay), std::string::npos) << C.Args << ": " << R.Err;
        }
    }
    // No folder was created, as the library's own SBR_SaveScene refuses a missing folder.
    struct stat St;
    EXPECT_NE(::stat((D + "/missing").c_str(), &St), 0) << "the CLI created " << D << "/missing";
    EXPECT_EQ(SBR_SaveScene(A.S, (D + "/missing/out.svo").c_str(), nullptr), SBR_ERROR_IO);
    EXPECT_NE(std::strstr(SBR_GetLastError(), (D + "/missing").c_str()), nullptr) << SBR_GetLastError();
    EXPECT_NE(::stat((D + "/missing").c_str(), &St), 0) << "SBR_SaveScene created " << D << "/missing";
#endif
}

// Built-in scenes too large for the memory are refused before the build, with the estimate, the
// limit and a depth that fits: by the library's estimate against the machine's available memory,
// or by the tool's against --max-memory. The tool's estimate lies between the finished scene's size
// (from the library's statistics) and eight times that plus a base of 64 MiB.
TEST(Cli, BuiltInScenesThatCannotFitAreRefused)
{
#if !defined(SABRE_CLI)
    GTEST_SKIP() << "the command-line tests run in the default build only";
#else
    // An address-space limit, so that a build that is not refused fails fast instead of filling
    // the machine (not under the sanitizers, which reserve more than that).
#if defined(SABRE_TEST_BIG_SHADOW)
    const std::string Guard;
#else
    const std::string Guard = "ulimit -v 2000000; ";
#endif
    for (const char* Name : {"sphere", "shell", "terrain"})
    {
        CliRun R = Sabre(std::string("info --scene ") + Name + " --depth 20", Guard);
        EXPECT_EQ(R.Code, 1) << Name;
        EXPECT_EQ(Lines(R.Err), 1u) << Name << ": " << R.Err;
        for (const char* Says : {"a depth-20 scene needs at least about", "TiB", "(an estimate)", "available memory",
                                 "--max-memory", "use --depth "})
            EXPECT_NE(R.Err.find(Says), std::string::npos) << Name << ": " << R.Err;
        R = Sabre(std::string("render x.png --scene ") + Name + " --depth 20", Guard);
        EXPECT_EQ(R.Code, 1) << Name;
        EXPECT_NE(R.Err.find("--max-memory"), std::string::npos) << Name << ": " << R.Err;
    }
    const std::string Names[] = {"sphere", "shell", "terrain"};
    for (const std::string& Name : Names)
        for (uint32_t D : {7u, 9u})
        {
            Scene S(Name == "shell" ? Shell(D) : nullptr);
            if (!S.S)
            {
                sbr_sphere_params P{};
                sbr_terrain_params T{};
                const double N = std::ldexp(1.0, int(D));
                P.Centre = {N / 2, N / 2, N / 2};
                P.Radius = 0.45 * N;
                T.Seed = 1;
                T.SceneSize = uint32_t(N);
                sbr_scene_desc Desc{};
                Desc.MaxDepth = D;
                Desc.Shape = Name == "sphere" ? SBR_SolidSphereSampler(&P) : SBR_TerrainSampler(&T);
                Desc.Colour = Name == "sphere" ? SBR_SphereColourSampler(&P) : SBR_TerrainColourSampler(&T);
                Desc.Normal = Name == "sphere" ? SBR_SphereNormalSampler(&P) : SBR_TerrainNormalSampler(&T);
                ASSERT_EQ(SBR_CreateScene(&Desc, &S.S), SBR_OK) << SBR_GetLastError();
            }
            sbr_scene_stats St;
            ASSERT_EQ(SBR_GetSceneStats(S.S, &St), SBR_OK);
            const std::string Args = "info --scene " + Name + " --depth " + std::to_string(D) + " --max-memory ";
            CliRun R = Sabre(Args + std::to_string(St.TotalBytes));
            EXPECT_EQ(R.Code, 1) << Args << St.TotalBytes << ": the estimate is below the scene's size";
            EXPECT_NE(R.Err.find("allowed by --max-memory"), std::string::npos) << R.Err;
            R = Sabre(Args + std::to_string(8 * St.TotalBytes + (uint64_t(64) << 20)));
            EXPECT_EQ(R.Code, 0) << Args << ": " << R.Err;
            EXPECT_NE(R.Out.find("total bytes      " + std::to_string(St.TotalBytes) + " "), std::string::npos)
                << R.Out;
        }
    // The box's faces merge: any depth fits.
    CliRun R = Sabre("info --scene box --depth 20 --max-memory 100000000", Guard);
    EXPECT_EQ(R.Code, 0) << R.Err;
    R = Sabre("info --scene box --depth 5 --max-memory abc");
    EXPECT_NE(R.Err.find("'abc' is not a whole number"), std::string::npos) << R.Err;
#endif
}

// A library failure is reported with the function's name once ("SBR_CreateScene: out of memory"):
// the build runs out of memory under an address-space limit far below what a depth-12 sphere needs.
TEST(Cli, LibraryErrorsNameTheFunctionOnce)
{
#if !defined(SABRE_CLI)
    GTEST_SKIP() << "the command-line tests run in the default build only";
#elif defined(SABRE_TEST_BIG_SHADOW)
    GTEST_SKIP() << "sanitizers reserve more address space than the limit allows";
#else
    CliRun R = Sabre("info --scene sphere --depth 12 --threads 1 --max-memory 1000000000000", "ulimit -v 200000; ");
    EXPECT_EQ(R.Code, 1) << R.Out;
    EXPECT_EQ(R.Err, "sabre: SBR_CreateScene: out of memory\n");
#endif
}

#if defined(SABRE_CLI)
// A 20 x 20 grid of quads over [0,1]^2 at z = 0.5 (and, with Far, one triangle out to x = 1e6) as a
// .gltf whose buffer is the file Bin (written too), given to the .gltf as the URI BinUri.
void WriteGridGltf(const std::string& Gltf, const std::string& Bin, const std::string& BinUri, bool Far)
{
    std::vector<float> Pos;
    std::vector<uint16_t> Idx;
    sbr_test::OutlierGrid(Far, Pos, Idx);
    std::string B(reinterpret_cast<const char*>(Pos.data()), Pos.size() * 4);
    const size_t PosBytes = B.size();
    B.append(reinterpret_cast<const char*>(Idx.data()), Idx.size() * 2);
    while (B.size() % 4) B.push_back('\0');
    std::ofstream(Bin, std::ios::binary) << B;
    std::ofstream(Gltf) << "{\"asset\":{\"version\":\"2.0\"},\"scene\":0,\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0}],"
                           "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0},\"indices\":1}]}],"
                           "\"buffers\":[{\"byteLength\":"
                        << B.size() << ",\"uri\":\"" << BinUri
                        << "\"}],\"bufferViews\":[{\"buffer\":0,\"byteOffset\":0,\"byteLength\":" << PosBytes
                        << "},{\"buffer\":0,\"byteOffset\":" << PosBytes << ",\"byteLength\":" << Idx.size() * 2
                        << "}],\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"type\":\"VEC3\",\"count\":"
                        << Pos.size() / 3 << "},{\"bufferView\":1,\"componentType\":5123,\"type\":\"SCALAR\",\"count\":"
                        << Idx.size() << "}]}";
}

// The number after Label ("voxels           N") in `sabre info`'s output, or -1.
long long InfoNumber(const std::string& Out, const std::string& Label)
{
    const size_t At = Out.find("\n" + Label + " ");
    if (At == std::string::npos) return -1;
    return std::atoll(Out.c_str() + Out.find_first_not_of(' ', At + 1 + Label.size()));
}

#endif

// The mesh import options of the tool: a .gltf whose buffer lies outside its folder is refused,
// naming --allow-outside-uris, and loads with it; a far outlier vertex is warned about with a
// --bounds box, and that box clips it, giving the grid's voxels back (as the library imports the
// grid alone); a malformed --bounds is named.
TEST(Cli, MeshImportOptionsOutsideUrisAndBounds)
{
#if !defined(SABRE_CLI)
    GTEST_SKIP() << "the command-line tests run in the default build only";
#else
    const std::string D = OutDir() + "/cli_mesh_options";
    std::system(("rm -rf '" + D + "' && mkdir -p '" + D + "/asset'").c_str());
    WriteGridGltf(D + "/asset/grid.gltf", D + "/grid.bin", "../grid.bin", false);
    WriteGridGltf(D + "/asset/far.gltf", D + "/asset/far.bin", "far.bin", true);
    WriteGridGltf(D + "/asset/inside.gltf", D + "/asset/inside.bin", "inside.bin", false);

    CliRun R = Sabre("info '" + D + "/asset/grid.gltf' --depth 6");
    EXPECT_EQ(R.Code, 1) << R.Out;
    for (const char* Says : {"../grid.bin", "lies outside the asset's folder", "--allow-outside-uris"})
        EXPECT_NE(R.Err.find(Says), std::string::npos) << Says << " in: " << R.Err;
    R = Sabre("info '" + D + "/asset/grid.gltf' --depth 6 --allow-outside-uris");
    EXPECT_EQ(R.Code, 0) << R.Err;
    // The reference: the library's import of the same grid from inside its folder.
    sbr_svo* Ref = nullptr;
    ASSERT_EQ(SBR_ImportGLBFile((D + "/asset/inside.gltf").c_str(), 6, nullptr, &Ref), SBR_OK) << SBR_GetLastError();
    sbr_scene_stats RefStats{};
    ASSERT_EQ(SBR_GetSceneStats(Ref, &RefStats), SBR_OK);
    SBR_DestroyScene(Ref);
    EXPECT_EQ(InfoNumber(R.Out, "voxels"), (long long)RefStats.Voxels) << R.Out;

    R = Sabre("info '" + D + "/asset/far.gltf' --depth 6");
    EXPECT_EQ(R.Code, 0) << R.Err;
    EXPECT_LT(InfoNumber(R.Out, "voxels"), (long long)RefStats.Voxels / 100) << R.Out;
    const size_t At = R.Err.find("--bounds ");
    ASSERT_NE(At, std::string::npos) << R.Err;
    EXPECT_NE(R.Err.find("warning: "), std::string::npos) << R.Err;
    const std::string Box = R.Err.substr(At + 9, R.Err.find(' ', At + 9) - (At + 9));
    EXPECT_EQ(Box, "0,0,0.5,1,1,0.5") << R.Err;
    const std::string Out = D + "/clipped.svo";
    R = Sabre("voxelize '" + D + "/asset/far.gltf' '" + Out + "' --depth 6 --bounds " + Box);
    EXPECT_EQ(R.Code, 0) << R.Err;
    EXPECT_EQ(R.Err.find("warning"), std::string::npos) << R.Err;
    R = Sabre("info '" + Out + "'");
    EXPECT_EQ(R.Code, 0) << R.Err;
    EXPECT_EQ(InfoNumber(R.Out, "voxels"), (long long)RefStats.Voxels) << R.Out;

    R = Sabre("info '" + D + "/asset/far.gltf' --depth 6 --bounds 1,2,3");
    EXPECT_EQ(R.Code, 1);
    EXPECT_NE(R.Err.find("--bounds: expected 6 values"), std::string::npos) << R.Err;
#endif
}

// The tool imports .vox files with re-derived normals (sbr_vox_options.DeriveNormals).
TEST(Cli, VoxImportsDeriveNormals)
{
#if !defined(SABRE_CLI)
    GTEST_SKIP() << "the command-line tests run in the default build only";
#else
    Scene A(Shell(5, true, false));
    const std::string Path = OutDir() + "/cli_normals.vox";
    ASSERT_EQ(SBR_ExportVoxFile(A.S, Path.c_str(), nullptr), SBR_OK) << SBR_GetLastError();
    const CliRun R = Sabre("info '" + Path + "'");
    EXPECT_EQ(R.Code, 0) << R.Err;
    EXPECT_NE(R.Out.find("attributes       colour normal\n"), std::string::npos) << R.Out;
#endif
}

// `sabre edit`: each brush through the real binary, the result loaded and compared voxel by voxel
// with a dense reference of the input with the brush applied by the rule of sbr_brush_shape.
TEST(Cli, EditBrushesAgainstDenseReference)
{
#if !defined(SABRE_CLI)
    GTEST_SKIP() << "the command-line tests run in the default build only";
#else
    const std::string D = OutDir() + "/cli_edit";
    std::system(("rm -rf '" + D + "' && mkdir -p '" + D + "'").c_str());
    const uint32_t Depth = 6;
    const int N = 1 << Depth;
    Scene A(Shell(Depth, true, false));
    const std::string In = D + "/in.svo";
    ASSERT_EQ(SBR_SaveScene(A.S, In.c_str(), nullptr), SBR_OK);
    // Dense reference: occupancy and colour per voxel.
    std::vector<uint8_t> Occ(size_t(N) * N * N);
    std::vector<uint32_t> Col(Occ.size());
    auto Idx = [N](int X, int Y, int Z) { return (size_t(Z) * N + Y) * N + X; };
    for (int Z = 0; Z < N; ++Z)
        for (int Y = 0; Y < N; ++Y)
            for (int X = 0; X < N; ++X)
            {
                sbr_voxel_info I;
                ASSERT_EQ(SBR_QueryVoxel(A.S, {X, Y, Z}, &I), SBR_OK);
                Occ[Idx(X, Y, Z)] = uint8_t(I.Occupied);
                Col[Idx(X, Y, Z)] = I.Colour;
            }
    struct Case
    {
        std::string Args;
        bool Sphere;
        double C[3], R, H[3];
        int Op; // 0 add, 1 remove, 2 paint
        uint32_t Colour;
    };
    // Hex colours are sRGB, stored linear: ff8000 is RGBA8 0xff00XXff (R in the low byte, XX the
    // linear byte of 0x80); 20a0c0 likewise channel by channel.
    auto Linear = [](uint32_t R, uint32_t G, uint32_t B) {
        return 0xff000000u | SrgbToLinearByte(B) << 16 | SrgbToLinearByte(G) << 8 | SrgbToLinearByte(R);
    };
    const Case Cases[] = {
        {"--brush sphere --op add --center 20.5,30,32 --radius 9.5 --colour ff8000", true, {20.5, 30, 32}, 9.5, {}, 0, Linear(0xff, 0x80, 0)},
        {"--brush sphere --op remove --center 32,32,10 --radius 12", true, {32, 32, 10}, 12, {}, 1, 0},
        {"--brush box --op paint --min 0,20,0 --max 63,40,63 --colour 20a0c0", false, {32, 30.5, 32}, 0, {32, 10.5, 32}, 2, Linear(0x20, 0xa0, 0xc0)},
        {"--brush box --op remove --min 5,6,7 --max 40,41,42", false, {23, 24, 25}, 0, {18, 18, 18}, 1, 0},
        {"--brush box --op add --min 60,0,0 --max 63,3,1", false, {62, 2, 1}, 0, {2, 2, 1}, 0, 0xffffffffu},
    };
    std::string Cur = In;
    int Step = 0;
    for (const Case& K : Cases)
    {
        const std::string Out = D + "/step" + std::to_string(Step++) + ".svo";
        CliRun R = Sabre("edit '" + Cur + "' '" + Out + "' " + K.Args);
        ASSERT_EQ(R.Code, 0) << K.Args << ": " << R.Err;
        EXPECT_TRUE(R.Err.empty()) << R.Err;
        uint64_t Changed = 0;
        for (int Z = 0; Z < N; ++Z)
            for (int Y = 0; Y < N; ++Y)
                for (int X = 0; X < N; ++X)
                {
                    const double P[3] = {X + 0.5, Y + 0.5, Z + 0.5};
                    bool In = true;
                    double D2 = 0;
                    for (int A = 0; A < 3; ++A)
                    {
                        D2 += (P[A] - K.C[A]) * (P[A] - K.C[A]);
                        if (!K.Sphere && std::fabs(P[A] - K.C[A]) > K.H[A]) In = false;
                    }
                    if (K.Sphere) In = D2 <= K.R * K.R;
                    if (!In) continue;
                    const size_t I = Idx(X, Y, Z);
                    if (K.Op == 0) { Changed += !Occ[I]; Occ[I] = 1; Col[I] = K.Colour; }
                    else if (K.Op == 1) { Changed += Occ[I]; Occ[I] = 0; Col[I] = 0; }
                    else if (Occ[I]) { ++Changed; Col[I] = K.Colour; }
                }
        EXPECT_NE(R.Out.find(std::to_string(Changed) + " voxels changed"), std::string::npos) << K.Args << ": " << R.Out;
        Scene B;
        ASSERT_EQ(SBR_LoadScene(Out.c_str(), nullptr, &B.S), SBR_OK) << SBR_GetLastError();
        ASSERT_EQ(SBR_ValidateScene(B.S), SBR_OK);
        size_t Wrong = 0;
        for (int Z = 0; Z < N; ++Z)
            for (int Y = 0; Y < N; ++Y)
                for (int X = 0; X < N; ++X)
                {
                    sbr_voxel_info I;
                    ASSERT_EQ(SBR_QueryVoxel(B.S, {X, Y, Z}, &I), SBR_OK);
                    const size_t J = Idx(X, Y, Z);
                    if ((I.Occupied != Occ[J] || (Occ[J] && I.Colour != Col[J])) && Wrong++ < 5)
                    {
                        ADD_FAILURE() << K.Args << ": voxel " << X << "," << Y << "," << Z << " occupied "
                                      << I.Occupied << " colour " << std::hex << I.Colour << ", expected "
                                      << int(Occ[J]) << " " << Col[J] << std::dec;
                    }
                }
        EXPECT_EQ(Wrong, 0u) << K.Args;
        Cur = Out;
    }
    // In place: OUT == IN is replaced atomically.
    const std::string Same = D + "/same.svo";
    ASSERT_EQ(SBR_SaveScene(A.S, Same.c_str(), nullptr), SBR_OK);
    CliRun R = Sabre("edit '" + Same + "' '" + Same + "' --op remove --center 32,32,32 --radius 100");
    ASSERT_EQ(R.Code, 0) << R.Err;
    Scene E;
    ASSERT_EQ(SBR_LoadScene(Same.c_str(), nullptr, &E.S), SBR_OK) << SBR_GetLastError();
    sbr_scene_stats St;
    ASSERT_EQ(SBR_GetSceneStats(E.S, &St), SBR_OK);
    EXPECT_EQ(St.Voxels, 0u);
#endif
}

// Every bad input of `sabre edit` (issue: truncated, flipped bits, wrong magic, an empty file, a
// directory, an unwritable output, bad options): a non-zero exit, one line on stderr, and the
// existing output file untouched.
TEST(Cli, EditFailuresKeepTheOldOutput)
{
#if !defined(SABRE_CLI)
    GTEST_SKIP() << "the command-line tests run in the default build only";
#else
    const std::string D = OutDir() + "/cli_edit_bad";
    std::system(("rm -rf '" + D + "' && mkdir -p '" + D + "/dir'").c_str());
    Scene A(Shell(5));
    const std::string In = D + "/in.svo", Out = D + "/out.svo";
    ASSERT_EQ(SBR_SaveScene(A.S, In.c_str(), nullptr), SBR_OK);
    ASSERT_EQ(SBR_SaveScene(A.S, Out.c_str(), nullptr), SBR_OK);
    const std::vector<uint8_t> Good = ReadFile(In), Old = ReadFile(Out);
    std::vector<uint8_t> Flip = Good;
    Flip[Flip.size() / 3] ^= 0x10;
    WriteFile(D + "/flipped.svo", Flip);
    WriteFile(D + "/short.svo", std::vector<uint8_t>(Good.begin(), Good.begin() + long(Good.size() / 2)));
    WriteFile(D + "/header.svo", std::vector<uint8_t>(Good.begin(), Good.begin() + 40));
    std::vector<uint8_t> Magic = Good;
    Magic[1] = 'X';
    WriteFile(D + "/magic.svo", Magic);
    WriteFile(D + "/empty.svo", {});
    WriteFile(D + "/file", {'x'});
    const std::string Brush = " --center 8,8,8 --radius 3";
    const std::string Fails[] = {
        "edit '" + D + "/flipped.svo' '" + Out + "'" + Brush,
        "edit '" + D + "/short.svo' '" + Out + "'" + Brush,
        "edit '" + D + "/header.svo' '" + Out + "'" + Brush,
        "edit '" + D + "/magic.svo' '" + Out + "'" + Brush,
        "edit '" + D + "/empty.svo' '" + Out + "'" + Brush,
        "edit '" + D + "/dir' '" + Out + "'" + Brush,
        "edit '" + D + "/dir.svo' '" + Out + "'" + Brush, // missing
        "edit '" + In + "' '" + D + "/dir'" + Brush,      // output is a directory
        "edit '" + In + "' '" + D + "/file/out.svo'" + Brush, // output folder is a file
        "edit '" + In + "' /proc/sabre_edit_test.svo" + Brush, // unwritable folder (even for root)
        "edit '" + In + "' '" + D + "/out.png'" + Brush,
        "edit '" + In + "' '" + Out + "' --center 8,8,8",              // no radius
        "edit '" + In + "' '" + Out + "' --center 8,8 --radius 3",     // two coordinates
        "edit '" + In + "' '" + Out + "' --center 8,x,8 --radius 3",
        "edit '" + In + "' '" + Out + "' --radius 3",
        "edit '" + In + "' '" + Out + "' --brush box --min 0,0,0",
        "edit '" + In + "' '" + Out + "' --brush box --min 4,0,0 --max 3,5,5",
        "edit '" + In + "' '" + Out + "' --brush box --min 0.5,0,0 --max 3,5,5",
        "edit '" + In + "' '" + Out + "' --brush cone --center 8,8,8 --radius 3",
        "edit '" + In + "' '" + Out + "' --op paint" + Brush,        // paint needs a colour
        "edit '" + In + "' '" + Out + "' --colour 12345" + Brush,
        "edit '" + In + "' '" + Out + "' --colour gg0000" + Brush,
        "edit '" + In + "' '" + Out + "' --op remove --colour ff0000" + Brush,
        "edit '" + In + "' '" + Out + "' --center nan,8,8 --radius 3",
        "edit '" + In + "'" + Brush,
    };
    for (const std::string& F : Fails)
    {
        CliRun R = Sabre(F);
        EXPECT_NE(R.Code, 0) << F;
        EXPECT_EQ(Lines(R.Err), 1u) << F << ": " << R.Err;
        EXPECT_EQ(ReadFile(Out), Old) << F;
        EXPECT_EQ(ReadFile(In), Good) << F;
    }
    // No temporary files left behind by the failed writes.
    CliRun R = Sabre("edit --help");
    EXPECT_EQ(R.Code, 0);
    EXPECT_NE(R.Out.find("--brush"), std::string::npos) << R.Out;
    R = Sabre("edit '" + In + "' '" + Out + "'" + Brush);
    EXPECT_EQ(R.Code, 0) << R.Err;
    EXPECT_NE(ReadFile(Out), Old);
    std::string Listing;
    {
        FILE* P = ::popen(("ls -A '" + D + "'").c_str(), "r");
        char Buf[256];
        while (P && std::fgets(Buf, sizeof Buf, P)) Listing += Buf;
        if (P) ::pclose(P);
    }
    EXPECT_EQ(Listing.find(".tmp-"), std::string::npos) << Listing;
#endif
}

} // namespace
