// Worlds with user channels (a u8 "material", MODE, and an f16 "rough", MEAN) against dense
// references evaluated from the test generator's own functions, never from the library's code:
// every streamed tile, at every level, voxel for voxel and record for record (a coarse level
// against the reduction of the dense full tile by edit_reference.h's ChannelGrid rules); the
// store's channel table (mismatches refused, stored tiles round-trip every channel); edits of
// values across tile borders against a dense region, before and after eviction and reopening,
// all or nothing; the CPU render shaded from the world's palette and by a user callback, pixel by
// pixel against the voxel each pixel's ray hits; the palette kept in the store.
#include "world_channel_reference.h"
#include "edit_reference.h"
#include "world/tile_store.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <unistd.h>
#include <vector>

using namespace world_channel_test;

namespace {

// The dense full-resolution tile from the generator's functions, as a ChannelGrid (colour left
// out of the comparison: its quantisation is the built-in build's, tested elsewhere).
edit_test::ChannelGrid Dense(const sbr_lvec3& Tile, const sbr_svo* TileScene)
{
    edit_test::ChannelGrid G;
    G.N = int(kS);
    const sbr::ChannelTable T = sbr::ChannelsOf(*TileScene);
    G.Count = T.Count;
    G.Builtins = 1;
    G.Colour = false;
    G.Table.assign(T.Entries, T.Entries + T.Count);
    const size_t V = size_t(kS * kS * kS);
    G.Occ.assign(V, 0);
    G.Col.assign(V, 0);
    G.Val.assign(G.Count, std::vector<sbr_value>(V, sbr_value{}));
    for (int Z = 0; Z < G.N; ++Z)
        for (int Y = 0; Y < G.N; ++Y)
            for (int X = 0; X < G.N; ++X)
            {
                const int64_t WX = Tile.X * kS + X, WY = Tile.Y * kS + Y, WZ = Tile.Z * kS + Z;
                if (!Occupied(WX, WY, WZ)) continue;
                const size_t K = G.At(X, Y, Z);
                G.Occ[K] = 1;
                G.Val[kMat][K].U8[0] = Material(WX, WY, WZ);
                G.Val[kRough][K].U16[0] = Rough(WX, WY, WZ);
            }
    return G;
}

// "" when the level-L scene S equals the reduction of the dense tile G: every occupied cell (and
// no other) with every channel's record the pyramid's value of its box, and the root's values.
std::string CheckLevel(const edit_test::ChannelGrid& G, const sbr_svo* S, uint32_t L)
{
    G.BuildPyramid();
    std::string Problem;
    uint64_t Cells = 0;
    std::function<void(sbr::NodeRef, int, int, int, int)> Walk = [&](sbr::NodeRef R, int X, int Y, int Z, int Size) {
        const uint32_t Wd = S->Node(R);
        const int Hf = Size / 2;
        for (uint32_t I = 0; I < 8 && Problem.empty(); ++I)
        {
            const int CX = X + int(I & 1) * Hf, CY = Y + int(I >> 1 & 1) * Hf, CZ = Z + int(I >> 2) * Hf;
            const bool Occ = sbr::OccupiedMask(Wd) >> I & 1u;
            if (Occ != (G.Occupied(CX, CY, CZ, Hf) > 0))
            {
                Problem = "occupancy of box (" + std::to_string(CX) + "," + std::to_string(CY) + "," + std::to_string(CZ) +
                          ") size " + std::to_string(Hf);
                return;
            }
            if (!Occ) continue;
            ++Cells;
            const uint32_t Index = S->RecordIndex(R, I);
            for (uint32_t C = G.Builtins; C < G.Count; ++C)
            {
                sbr::ChannelValue Got;
                sbr::ReadChannelValue(*S, C, R.Blk, Index, Got);
                const sbr_value Want = G.Reduced(C, CX, CY, CZ, Hf);
                if (std::memcmp(Got.Bytes, &Want, sbr::ValueBytes(G.Table[C])) != 0)
                {
                    Problem = std::string("channel ") + G.Table[C].Name + " of box (" + std::to_string(CX) + "," +
                              std::to_string(CY) + "," + std::to_string(CZ) + ") size " + std::to_string(Hf);
                    return;
                }
            }
            if (sbr::NonLeafMask(Wd) >> I & 1u)
                Walk(S->Child(R, I), CX, CY, CZ, Hf);
            else if (Hf > (1 << L))
            {
                // A leaf above the level's voxel size: the dense box must be full.
                if (G.Occupied(CX, CY, CZ, Hf) != uint64_t(Hf) * Hf * Hf) Problem = "a coarse leaf over a partial box";
            }
        }
    };
    if (sbr::OccupiedMask(S->Node(S->Root))) Walk(S->Root, 0, 0, 0, G.N);
    if (!Problem.empty()) return Problem;
    if (S->MaxDepth != kTL - L) return "depth";
    if (G.Occupied(0, 0, 0, G.N))
        for (uint32_t C = G.Builtins; C < G.Count; ++C)
        {
            const sbr_value Want = G.Reduced(C, 0, 0, 0, G.N);
            if (std::memcmp(S->Channels->Root[C].Bytes, &Want, sbr::ValueBytes(G.Table[C])) != 0)
                return std::string("root value of ") + G.Table[C].Name;
        }
    return Cells ? "" : (G.Occupied(0, 0, 0, G.N) ? "no cells" : "");
}

std::string TempDir(const char* Tag)
{
    std::string P = std::string("/tmp/sabre_world_channel_") + Tag + "_" + std::to_string(::getpid());
    std::filesystem::remove_all(P);
    return P;
}

TEST(WorldChannels, EveryTileAndLevelEqualsTheDenseReduction)
{
    const sbr_world_camera C = Cam(16, 16);
    sbr_world_desc D = Desc(C);
    sbr_world* W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK) << SBR_GetLastError();
    uint32_t N = 0;
    ASSERT_EQ(SBR_GetWorldChannels(W, nullptr, 0, &N), SBR_OK);
    EXPECT_EQ(N, 3u);
    uint32_t Idx = 0;
    ASSERT_EQ(SBR_FindWorldChannel(W, "rough", &Idx), SBR_OK);
    EXPECT_EQ(Idx, kRough);
    std::map<uint32_t, int> Levels;
    for (const sbr_world_tile& T : world_test::Tiles(W))
    {
        ++Levels[T.Level];
        const edit_test::ChannelGrid G = Dense(T.Tile, T.Scene);
        if (T.Level == 0)
        {
            EXPECT_EQ(G.Check(T.Scene), "") << "tile " << T.Tile.X << "," << T.Tile.Z;
        }
        EXPECT_EQ(CheckLevel(G, T.Scene, T.Level), "") << "tile " << T.Tile.X << "," << T.Tile.Z << " level " << T.Level;
    }
    EXPECT_GE(Levels[0], 1);
    EXPECT_GE(Levels.size(), 3u) << "the test wants several levels";
    SBR_DestroyWorld(W);
}

TEST(WorldChannels, ManifestNamesTheTableAndRefusesAnother)
{
    const std::string Dir = TempDir("manifest");
    const sbr_world_camera C = Cam(16, 16);
    const sbr_world_desc D = Desc(C, 40, Dir.c_str());
    sbr_world* W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    // A tile brought to full resolution and edited is stored with every channel.
    sbr_channel_value V[2] = {};
    V[0].Channel = kMat;
    V[0].Value.U8[0] = 200;
    V[1].Channel = kRough;
    V[1].Value.U16[0] = SBR_HalfFromFloat(3.5f);
    ASSERT_EQ(SBR_WorldPaintVoxelValues(W, sbr_lvec3{5, 2, 6}, V, 2), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_SaveWorld(W), SBR_OK) << SBR_GetLastError();
    SBR_DestroyWorld(W);
    sbr_world_store_info Info{};
    ASSERT_EQ(SBR_GetWorldStoreInfo(Dir.c_str(), 1, 1, &Info), SBR_OK) << SBR_GetLastError();
    EXPECT_STREQ(Info.Channels, "colour,material:u8:1:mode:00,rough:f16:1:mean:0000");
    EXPECT_EQ(Info.BadTiles, 0u);
    EXPECT_GE(Info.Tiles, 1u);
    // The stored tile loads with both channels as written.
    const std::string File = Dir + "/tile_0_0_0.sbr";
    sbr_svo* S = nullptr;
    ASSERT_EQ(SBR_LoadScene(File.c_str(), nullptr, &S), SBR_OK) << SBR_GetLastError();
    {
        edit_test::ChannelGrid G = Dense(sbr_lvec3{0, 0, 0}, S);
        G.Val[kMat][G.At(5, 2, 6)].U8[0] = 200;
        G.Val[kRough][G.At(5, 2, 6)].U16[0] = SBR_HalfFromFloat(3.5f);
        EXPECT_EQ(G.Check(S), "");
    }
    SBR_DestroyScene(S);
    // Another default, another type, a missing channel: each refused, naming the channels.
    sbr_channel_desc Other[2] = {kChannels[0], kChannels[1]};
    Other[0].Default.U8[0] = 1;
    for (int Case = 0; Case < 3; ++Case)
    {
        sbr_channel_desc O[2] = {Other[0], Other[1]};
        if (Case == 1)
        {
            O[0] = kChannels[0];
            O[1].Type = SBR_CHANNEL_F32;
        }
        sbr_world_desc E = D;
        E.CreateStore = 0;
        E.Channels = O;
        E.ChannelCount = Case == 2 ? 1 : 2;
        if (Case == 2) O[0] = kChannels[0];
        sbr_world* W2 = nullptr;
        EXPECT_EQ(SBR_CreateWorld(&E, &W2), SBR_ERROR_INVALID_ARGUMENT) << Case;
        EXPECT_NE(std::string(SBR_GetLastError()).find("channels"), std::string::npos) << SBR_GetLastError();
        EXPECT_EQ(W2, nullptr);
    }
    // The same table opens it, and the edit is there (loaded, not generated).
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    sbr_value Out[3] = {};
    sbr_voxel_info VI{};
    ASSERT_EQ(SBR_WorldQueryVoxelValues(W, sbr_lvec3{5, 2, 6}, &VI, Out, 3), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(VI.Occupied, 1u);
    EXPECT_EQ(Out[kMat].U8[0], 200);
    EXPECT_EQ(Out[kRough].U16[0], SBR_HalfFromFloat(3.5f));
    SBR_DestroyWorld(W);
    std::filesystem::remove_all(Dir);
}

TEST(WorldChannels, ChannelTextIsCanonicalAndForgedTablesAreRefused)
{
    sbr::ChannelTable T;
    std::string Why;
    ASSERT_TRUE(sbr::ParseChannelsText("colour,normal,material:u8:1:mode:07,v:f32:3:max:0000803f000000000000c0bf", &T, &Why))
        << Why;
    EXPECT_EQ(T.Count, 4u);
    EXPECT_EQ(sbr::ChannelsText(T), "colour,normal,material:u8:1:mode:07,v:f32:3:max:0000803f000000000000c0bf");
    for (const char* Bad : {"normal,colour", "colour,colour", "m:u8:1:mode:0", "m:u8:1:mode:0G", "m:u9:1:mode:00",
                            "m:u8:5:mode:00000000000", "m:f16:1:mode:0000", "m:u8:1:median:00", "m:u8:01:mode:00",
                            "a:u8:1:mean:00,a:u8:1:mean:00", "material:u16:1:mode:0000", "m:u8:1:mode:AB", ",", "m",
                            "m:f32:1:mean:0000807f", "colour,"})
        EXPECT_FALSE(sbr::ParseChannelsText(Bad, nullptr, &Why)) << Bad;
    // A manifest holding a forged table reads as corrupt.
    sbr::StoreManifest M;
    M.Generator = "g";
    M.TileLog2 = 5;
    M.Channels = "colour,material:u8:2:mode:0000";
    sbr::StoreManifest Got;
    EXPECT_EQ(sbr::ParseManifest(sbr::EncodeManifest(M), &Got, &Why), SBR_ERROR_CORRUPT);
    EXPECT_NE(Why.find("material"), std::string::npos) << Why;
    M.Channels = "colour,material:u8:1:mode:00";
    EXPECT_EQ(sbr::ParseManifest(sbr::EncodeManifest(M), &Got, &Why), SBR_OK) << Why;
    EXPECT_EQ(Got.Channels, M.Channels);
}

// A dense region of world voxels [X0, X0 + 48) x [0, 32) x [Z0, Z0 + 48), across four tiles.
struct Region
{
    static constexpr int64_t X0 = 8, Z0 = 8, NX = 48, NY = 32;
    std::vector<uint8_t> Occ, Mat;
    std::vector<uint16_t> Rgh;
    Region() : Occ(size_t(NX * NY * NX)), Mat(Occ.size()), Rgh(Occ.size())
    {
        for (int64_t Z = 0; Z < NX; ++Z)
            for (int64_t Y = 0; Y < NY; ++Y)
                for (int64_t X = 0; X < NX; ++X)
                {
                    const size_t I = At(X0 + X, Y, Z0 + Z);
                    Occ[I] = Occupied(X0 + X, Y, Z0 + Z);
                    Mat[I] = Occ[I] ? Material(X0 + X, Y, Z0 + Z) : 0;
                    Rgh[I] = Occ[I] ? Rough(X0 + X, Y, Z0 + Z) : 0;
                }
    }
    static size_t At(int64_t X, int64_t Y, int64_t Z) { return size_t(((Z - Z0) * NY + Y) * NX + (X - X0)); }
    std::vector<sbr_lvec3> Voxels() const
    {
        std::vector<sbr_lvec3> V;
        for (int64_t Z = 0; Z < NX; ++Z)
            for (int64_t Y = 0; Y < NY; ++Y)
                for (int64_t X = 0; X < NX; ++X) V.push_back(sbr_lvec3{X0 + X, Y, Z0 + Z});
        return V;
    }
    // Voxels where the world differs (SIZE_MAX when the query fails).
    size_t Mismatches(sbr_world* W) const
    {
        const std::vector<sbr_lvec3> V = Voxels();
        std::vector<uint8_t> O(V.size()), M(V.size());
        std::vector<uint16_t> R(V.size());
        void* Ch[3] = {nullptr, M.data(), R.data()};
        sbr_voxel_query_arrays Q{};
        Q.Occupied = O.data();
        Q.Channels = Ch;
        Q.ChannelCount = 3;
        if (SBR_WorldQueryVoxels(W, V.data(), V.size(), &Q, nullptr, nullptr) != SBR_OK) return SIZE_MAX;
        size_t Bad = 0;
        for (size_t I = 0; I < V.size(); ++I)
        {
            const size_t J = At(V[I].X, V[I].Y, V[I].Z);
            if (O[I] != Occ[J] || M[I] != Mat[J] || R[I] != Rgh[J]) ++Bad;
        }
        return Bad;
    }
};

TEST(WorldChannels, EditsOfValuesAcrossTilesAgainstADenseRegion)
{
    const std::string Dir = TempDir("edits");
    const sbr_world_camera C = Cam(32, 32);
    const sbr_world_desc D = Desc(C, 48, Dir.c_str());
    sbr_world* W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    Region Ref;
    ASSERT_EQ(Ref.Mismatches(W), 0u) << SBR_GetLastError();

    // A batch insert across the border x = 32 and z = 32, with both channels.
    std::vector<sbr_lvec3> Vox;
    std::vector<uint8_t> M;
    std::vector<uint16_t> R;
    for (int64_t X = 28; X < 36; ++X)
        for (int64_t Z = 30; Z < 34; ++Z)
        {
            Vox.push_back(sbr_lvec3{X, 27, Z});
            M.push_back(uint8_t(100 + X));
            R.push_back(SBR_HalfFromFloat(float(X - Z) * 0.5f));
        }
    const void* Ch[3] = {nullptr, M.data(), R.data()};
    sbr_voxel_values Val{};
    Val.Channels = Ch;
    Val.ChannelCount = 3;
    ASSERT_EQ(SBR_WorldInsertVoxels(W, Vox.data(), Vox.size(), &Val, nullptr, nullptr), SBR_OK) << SBR_GetLastError();
    for (size_t I = 0; I < Vox.size(); ++I)
    {
        const size_t J = Region::At(Vox[I].X, Vox[I].Y, Vox[I].Z);
        Ref.Occ[J] = 1;
        Ref.Mat[J] = M[I];
        Ref.Rgh[J] = R[I];
    }
    // A paint of the material alone (rough kept), across the same borders.
    std::vector<sbr_lvec3> PV;
    std::vector<uint8_t> PM;
    for (int64_t X = 20; X < 44; X += 3)
        for (int64_t Z = 20; Z < 44; Z += 5)
            for (int64_t Y = 0; Y < 6; ++Y)
            {
                PV.push_back(sbr_lvec3{X, Y, Z});
                PM.push_back(uint8_t(X + Y));
            }
    const void* PCh[2] = {nullptr, PM.data()};
    sbr_voxel_values PVal{};
    PVal.Channels = PCh;
    PVal.ChannelCount = 2;
    ASSERT_EQ(SBR_WorldPaintVoxels(W, PV.data(), PV.size(), &PVal, nullptr, nullptr), SBR_OK) << SBR_GetLastError();
    for (size_t I = 0; I < PV.size(); ++I)
    {
        const size_t J = Region::At(PV[I].X, PV[I].Y, PV[I].Z);
        if (Ref.Occ[J]) Ref.Mat[J] = PM[I];
    }
    // A box brush adding both channels, over the corner where four tiles meet.
    sbr_world_brush B{};
    B.Anchor = sbr_lvec3{32, 0, 32};
    B.Brush.Shape = SBR_BRUSH_BOX;
    B.Brush.Op = SBR_BRUSH_ADD;
    B.Brush.Centre = sbr_dvec3{0, 29, 0};
    B.Brush.HalfExtent = sbr_dvec3{3, 1.5, 2};
    sbr_channel_value BV[2] = {};
    BV[0].Channel = kMat;
    BV[0].Value.U8[0] = 77;
    BV[1].Channel = kRough;
    BV[1].Value.U16[0] = SBR_HalfFromFloat(-2.25f);
    B.Brush.Values = BV;
    B.Brush.ValueCount = 2;
    ASSERT_EQ(SBR_WorldApplyBrush(W, &B, nullptr), SBR_OK) << SBR_GetLastError();
    for (int64_t X = 29; X < 35; ++X)
        for (int64_t Y = 27; Y < 31; ++Y)
            for (int64_t Z = 30; Z < 34; ++Z)
            {
                const size_t J = Region::At(X, Y, Z);
                Ref.Occ[J] = 1;
                Ref.Mat[J] = 77;
                Ref.Rgh[J] = BV[1].Value.U16[0];
            }
    // Single-voxel calls: an insert with values (rough takes its default), a paint of rough.
    sbr_channel_value One[1] = {};
    One[0].Channel = kMat;
    One[0].Value.U8[0] = 9;
    ASSERT_EQ(SBR_WorldInsertVoxelValues(W, sbr_lvec3{31, 30, 31}, One, 1), SBR_OK) << SBR_GetLastError();
    Ref.Occ[Region::At(31, 30, 31)] = 1;
    Ref.Mat[Region::At(31, 30, 31)] = 9;
    Ref.Rgh[Region::At(31, 30, 31)] = 0;
    One[0].Channel = kRough;
    One[0].Value.U16[0] = SBR_HalfFromFloat(0.75f);
    ASSERT_EQ(SBR_WorldPaintVoxelValues(W, sbr_lvec3{32, 2, 33}, One, 1), SBR_OK) << SBR_GetLastError();
    Ref.Rgh[Region::At(32, 2, 33)] = One[0].Value.U16[0];
    EXPECT_EQ(Ref.Mismatches(W), 0u);

    // All or nothing: a batch whose entry in the last tile holds an infinite f16 changes nothing.
    std::vector<sbr_lvec3> Bad = {sbr_lvec3{10, 25, 10}, sbr_lvec3{40, 25, 40}};
    std::vector<uint8_t> BM = {1, 2};
    std::vector<uint16_t> BR = {0, 0x7C00};
    const void* BCh[3] = {nullptr, BM.data(), BR.data()};
    sbr_voxel_values BVal{};
    BVal.Channels = BCh;
    BVal.ChannelCount = 3;
    EXPECT_EQ(SBR_WorldInsertVoxels(W, Bad.data(), Bad.size(), &BVal, nullptr, nullptr), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(Ref.Mismatches(W), 0u);
    // Too many channels is refused up front.
    BVal.ChannelCount = 4;
    EXPECT_EQ(SBR_WorldInsertVoxels(W, Bad.data(), Bad.size(), &BVal, nullptr, nullptr), SBR_ERROR_INVALID_ARGUMENT);

    // The edited tiles' coarse levels are their reductions: fly far away (the tiles are written
    // and evicted), come back at a distance, and compare each resident level with the dense
    // reduction of the edited region.
    const sbr_world_camera Far = Cam(4000, 4000);
    ASSERT_EQ(SBR_SettleWorld(W, &Far), SBR_OK) << SBR_GetLastError();
    for (const sbr_world_tile& T : world_test::Tiles(W)) EXPECT_TRUE(T.Tile.X > 10 || T.Tile.Z > 10);
    const sbr_world_camera Away = Cam(32, 100);
    ASSERT_EQ(SBR_SettleWorld(W, &Away), SBR_OK) << SBR_GetLastError();
    int Coarse = 0;
    for (const sbr_world_tile& T : world_test::Tiles(W))
    {
        if (T.Level == 0 || T.Tile.X < 0 || T.Tile.X > 1 || T.Tile.Z < 0 || T.Tile.Z > 1) continue;
        edit_test::ChannelGrid G = Dense(T.Tile, T.Scene);
        for (int Z = 0; Z < G.N; ++Z)
            for (int Y = 0; Y < G.N; ++Y)
                for (int X = 0; X < G.N; ++X)
                {
                    const int64_t WX = T.Tile.X * kS + X, WZ = T.Tile.Z * kS + Z;
                    if (WX < Region::X0 || WX >= Region::X0 + Region::NX || WZ < Region::Z0 || WZ >= Region::Z0 + Region::NX)
                        continue;
                    const size_t J = Region::At(WX, Y, WZ), K = G.At(X, Y, Z);
                    G.Occ[K] = Ref.Occ[J];
                    G.Val[kMat][K] = sbr_value{};
                    G.Val[kRough][K] = sbr_value{};
                    G.Val[kMat][K].U8[0] = Ref.Mat[J];
                    G.Val[kRough][K].U16[0] = Ref.Rgh[J];
                }
        EXPECT_EQ(CheckLevel(G, T.Scene, T.Level), "") << "edited tile " << T.Tile.X << "," << T.Tile.Z << " level " << T.Level;
        ++Coarse;
    }
    EXPECT_GE(Coarse, 2);
    EXPECT_EQ(Ref.Mismatches(W), 0u);
    SBR_DestroyWorld(W);
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(Ref.Mismatches(W), 0u);
    SBR_DestroyWorld(W);
    std::filesystem::remove_all(Dir);
}

// Per pixel: the world voxel its ray hits first (a brute-force step along the ray through the
// dense terrain, up to MaxDistance voxels), or none.
bool PixelVoxel(const sbr_world_camera& C, uint32_t Px, uint32_t Py, double MaxDistance, sbr_lvec3* Out)
{
    const sbr_view_data& V = C.View;
    const double T = std::tan(V.FovY / 2);
    const double Sx = (2.0 * (Px + 0.5) / V.Width - 1.0) * T * V.Width / V.Height, Sy = (1.0 - 2.0 * (Py + 0.5) / V.Height) * T;
    double D[3] = {V.Forward.X + Sx * V.Right.X + Sy * V.Up.X, V.Forward.Y + Sx * V.Right.Y + Sy * V.Up.Y,
                   V.Forward.Z + Sx * V.Right.Z + Sy * V.Up.Z};
    const double L = std::sqrt(D[0] * D[0] + D[1] * D[1] + D[2] * D[2]);
    for (double& X : D) X /= L;
    const double O[3] = {double(C.Eye.Voxel.X) + C.Eye.Offset.X, double(C.Eye.Voxel.Y) + C.Eye.Offset.Y,
                         double(C.Eye.Voxel.Z) + C.Eye.Offset.Z};
    for (double S = 0; S < MaxDistance; S += 0.01)
    {
        const int64_t X = int64_t(std::floor(O[0] + D[0] * S)), Y = int64_t(std::floor(O[1] + D[1] * S)),
                      Z = int64_t(std::floor(O[2] + D[2] * S));
        if (Y < 0) return false;
        if (Occupied(X, Y, Z))
        {
            *Out = sbr_lvec3{X, Y, Z};
            return true;
        }
    }
    return false;
}

TEST(WorldChannels, CpuRenderShadesFromTheWorldPaletteAndTheUserCallback)
{
    const sbr_world_camera C = Cam(20, 20, 48, 32);
    sbr_world_desc D = Desc(C, 64);
    D.Lod.FullDetailDistance = 1e6; // every tile at full resolution: pixels hit single voxels
    sbr_world* W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK) << SBR_GetLastError();
    UserShade U = TestPalette(0.5f);
    ASSERT_EQ(SBR_SetWorldPalette(W, 0, 5, U.Palette), SBR_OK) << SBR_GetLastError();
    sbr_palette_entry Back[5];
    ASSERT_EQ(SBR_GetWorldPalette(W, 0, 5, Back), SBR_OK);
    EXPECT_EQ(std::memcmp(Back, U.Palette, sizeof Back), 0);
    sbr_palette_entry Bad = U.Palette[0];
    Bad.Albedo.X = 2;
    EXPECT_EQ(SBR_SetWorldPalette(W, 7, 1, &Bad), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(SBR_SetWorldPalette(W, 255, 2, U.Palette), SBR_ERROR_OUT_OF_RANGE);

    const uint32_t Np = C.View.Width * C.View.Height;
    std::vector<uint8_t> Albedo(4 * Np), User(4 * Np);
    sbr_render_options O{};
    O.Shading = SBR_SHADING_ALBEDO;
    O.Threads = 2;
    ASSERT_EQ(SBR_RenderWorldCPU(W, &C, &O, Albedo.data(), nullptr, nullptr), SBR_OK) << SBR_GetLastError();
    O.Shading = SBR_SHADING_USER;
    EXPECT_EQ(SBR_RenderWorldCPU(W, &C, &O, User.data(), nullptr, nullptr), SBR_ERROR_INVALID_ARGUMENT);
    O.ShadeFn = UserShadeFn;
    O.ShadeUserData = &U;
    ASSERT_EQ(SBR_RenderWorldCPU(W, &C, &O, User.data(), nullptr, nullptr), SBR_OK) << SBR_GetLastError();
    auto Near = [](const uint8_t* P, sbrv3 Linear) {
        const sbrv3 S = SBR_ColourToSRGB(Linear);
        const float Want[3] = {S.X * 255, S.Y * 255, S.Z * 255};
        for (int K = 0; K < 3; ++K)
            if (std::fabs(float(P[K]) - Want[K]) > 1.01f) return false;
        return true;
    };
    uint32_t Hits = 0, AlbedoOk = 0, UserOk = 0;
    for (uint32_t Py = 0; Py < C.View.Height; ++Py)
        for (uint32_t Px = 0; Px < C.View.Width; ++Px)
        {
            sbr_lvec3 V{};
            if (!PixelVoxel(C, Px, Py, 60, &V)) continue; // the view distance is 64
            ++Hits;
            const size_t I = 4 * (size_t(Py) * C.View.Width + Px);
            const uint8_t Mat = Material(V.X, V.Y, V.Z);
            AlbedoOk += Near(&Albedo[I], kAlbedos[Mat]);
            UserOk += Near(&User[I], UserShadeOf(kAlbedos[Mat], Rough(V.X, V.Y, V.Z)));
        }
    ASSERT_GT(Hits, Np / 2);
    // The brute-force step may pick the neighbour where a ray grazes an edge: allow 1%.
    EXPECT_GE(AlbedoOk, Hits * 99 / 100) << AlbedoOk << " of " << Hits;
    EXPECT_GE(UserOk, Hits * 99 / 100) << UserOk << " of " << Hits;
    SBR_DestroyWorld(W);
}

TEST(WorldChannels, BadDeclarationsAreRefused)
{
    const sbr_world_camera C = Cam(16, 16);
    sbr_world_desc D = Desc(C);
    sbr_channel_desc Dup[2] = {kChannels[0], kChannels[0]};
    D.Channels = Dup;
    sbr_world* W = nullptr;
    EXPECT_EQ(SBR_CreateWorld(&D, &W), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_NE(std::string(SBR_GetLastError()).find("duplicate"), std::string::npos) << SBR_GetLastError();
    D.Channels = nullptr;
    EXPECT_EQ(SBR_CreateWorld(&D, &W), SBR_ERROR_NULL_POINTER);
    EXPECT_EQ(W, nullptr);
}

std::vector<uint8_t> Bytes(const std::string& Path)
{
    std::ifstream F(Path, std::ios::binary);
    return std::vector<uint8_t>(std::istreambuf_iterator<char>(F), std::istreambuf_iterator<char>());
}

void PutBytes(const std::string& Path, const std::vector<uint8_t>& B)
{
    std::ofstream F(Path, std::ios::binary | std::ios::trunc);
    F.write(reinterpret_cast<const char*>(B.data()), std::streamsize(B.size()));
}

// The world's palette in its store: written by SBR_SaveWorld and by SBR_DestroyWorld, loaded on
// reopening (the same entries, the same CPU render); a store without one gives the default
// palette; a truncated, forged or foreign palette file is refused with a message naming it and
// left as it was.
TEST(WorldChannels, ThePaletteIsKeptInTheStore)
{
    const std::string Dir = TempDir("palette");
    const std::string File = Dir + "/" + sbr::TileStore::kPaletteName;
    const sbr_world_camera C = Cam(20, 20, 48, 32);
    sbr_world_desc D = Desc(C);
    D.ViewDistance = 48;
    D.StoreFolder = Dir.c_str();
    D.CreateStore = 1;
    sbr_palette_entry Default[SBR_PALETTE_SIZE], Got[SBR_PALETTE_SIZE];
    {
        sbr_svo* Empty = nullptr;
        sbr_empty_scene_desc E{};
        E.MaxDepth = 1;
        ASSERT_EQ(SBR_CreateEmptyScene(&E, &Empty), SBR_OK);
        ASSERT_EQ(SBR_GetPalette(Empty, 0, SBR_PALETTE_SIZE, Default), SBR_OK);
        SBR_DestroyScene(Empty);
    }
    sbr_render_options O{};
    O.Shading = SBR_SHADING_FULL;
    O.Threads = 2;
    const size_t Np = size_t(C.View.Width) * C.View.Height;
    std::vector<uint8_t> Before(4 * Np), After(4 * Np), Plain(4 * Np);
    sbr_palette_entry P[5] = {};
    const sbrv3 Colours[5] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 0}, {0.2f, 0.9f, 0.7f}};
    for (int I = 0; I < 5; ++I)
    {
        P[I].Albedo = Colours[I];
        P[I].Roughness = 0.25f * float(I);
        P[I].User = 100u + uint32_t(I);
    }
    P[2].Emission = sbrv3{0.5f, 0.25f, 2.0f};

    sbr_world* W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_GetWorldPalette(W, 0, SBR_PALETTE_SIZE, Got), SBR_OK);
    EXPECT_EQ(std::memcmp(Got, Default, sizeof Got), 0) << "a new store: the default palette";
    ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_RenderWorldCPU(W, &C, &O, Plain.data(), nullptr, nullptr), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_SaveWorld(W), SBR_OK) << SBR_GetLastError();
    EXPECT_FALSE(std::filesystem::exists(File)) << "an unchanged palette is not written";
    ASSERT_EQ(SBR_SetWorldPalette(W, 0, 5, P), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_SaveWorld(W), SBR_OK) << SBR_GetLastError();
    EXPECT_TRUE(std::filesystem::exists(File));
    ASSERT_EQ(SBR_RenderWorldCPU(W, &C, &O, Before.data(), nullptr, nullptr), SBR_OK) << SBR_GetLastError();
    EXPECT_NE(Before, Plain) << "the palette shows";
    // Changed again after the save: destroy writes it.
    P[4].Albedo = sbrv3{0.5f, 0.5f, 0.1f};
    ASSERT_EQ(SBR_SetWorldPalette(W, 4, 1, &P[4]), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_RenderWorldCPU(W, &C, &O, Before.data(), nullptr, nullptr), SBR_OK) << SBR_GetLastError();
    SBR_DestroyWorld(W);

    D.CreateStore = 0;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_GetWorldPalette(W, 0, SBR_PALETTE_SIZE, Got), SBR_OK);
    EXPECT_EQ(std::memcmp(Got, P, sizeof P), 0);
    EXPECT_EQ(std::memcmp(Got + 5, Default + 5, sizeof(sbr_palette_entry) * (SBR_PALETTE_SIZE - 5)), 0);
    ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_RenderWorldCPU(W, &C, &O, After.data(), nullptr, nullptr), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(After, Before) << "the reopened world renders as before";
    SBR_DestroyWorld(W);

    // Damaged palette files: each refused as corrupt, naming the file, and left unchanged.
    const std::vector<uint8_t> Good = Bytes(File);
    ASSERT_GT(Good.size(), 1000u);
    std::vector<std::vector<uint8_t>> Bad;
    Bad.emplace_back(Good.begin(), Good.begin() + Good.size() / 2); // truncated
    Bad.push_back(Good);
    Bad.back()[Good.size() - 40] ^= 0x5A; // a flipped byte (the checksum)
    Bad.emplace_back(std::vector<uint8_t>{'n', 'o', 't', ' ', 'a', ' ', 'p', 'a', 'l', 'e', 't', 't', 'e'});
    {
        // A scene file holding voxels is not a palette.
        sbr_svo* Full = nullptr;
        sbr_scene_desc S{};
        S.MaxDepth = 3;
        S.Shape = sbr_shape_sampler{[](sbr_box, const sbr_svo*, const void*) { return SBR_SHAPE_FULL; }, nullptr, nullptr};
        ASSERT_EQ(SBR_CreateScene(&S, &Full), SBR_OK) << SBR_GetLastError();
        const std::string Tmp = Dir + "/full.sbr";
        ASSERT_EQ(SBR_SaveScene(Full, Tmp.c_str(), nullptr), SBR_OK) << SBR_GetLastError();
        SBR_DestroyScene(Full);
        Bad.push_back(Bytes(Tmp));
        std::filesystem::remove(Tmp);
    }
    for (size_t K = 0; K < Bad.size(); ++K)
    {
        PutBytes(File, Bad[K]);
        EXPECT_EQ(SBR_CreateWorld(&D, &W), SBR_ERROR_CORRUPT) << K;
        EXPECT_EQ(W, nullptr);
        EXPECT_NE(std::string(SBR_GetLastError()).find("palette.sbr"), std::string::npos) << SBR_GetLastError();
        EXPECT_EQ(Bytes(File), Bad[K]) << "left as it was";
    }
    // Removed: the default palette again.
    std::filesystem::remove(File);
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_GetWorldPalette(W, 0, SBR_PALETTE_SIZE, Got), SBR_OK);
    EXPECT_EQ(std::memcmp(Got, Default, sizeof Got), 0);
    SBR_DestroyWorld(W);
    std::filesystem::remove_all(Dir);
}

} // namespace
