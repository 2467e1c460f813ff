// A world's persistence through its tile store (src/world, src/world/tile_store.h), against the
// dense edit reference of world_reference.h: edits survive eviction (written when evicted),
// SBR_SaveWorld, SBR_DestroyWorld and reopening; failed writes (injected into the store) keep the
// edited tiles resident and dirty, are reported, never exceed the budget and lose nothing once
// writes work again; a corrupt stored tile is reported (stats and the error callback), set aside
// with its bytes and shown from the generator; a store bound to another world is refused;
// SBR_BakeWorldTiles writes generated tiles and never replaces edited ones.
#include "world_reference.h"
#include "world/world.h"

#include <gtest/gtest.h>

#include "test_scenes.h"

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

using namespace world_test;

namespace {

constexpr uint32_t kT = 6; // tiles of 64 voxels
constexpr int64_t kSide = int64_t(1) << kT;

struct Errors
{
    std::vector<sbr_result> Codes;
    std::vector<sbr_lvec3> Tiles;
    static void Fn(sbr_result R, const char*, sbr_lvec3 Tile, void* U)
    {
        Errors* E = static_cast<Errors*>(U);
        E->Codes.push_back(R);
        E->Tiles.push_back(Tile);
    }
    size_t Count(sbr_result R) const { return size_t(std::count(Codes.begin(), Codes.end(), R)); }
};

std::string FreshStore(const std::string& Name)
{
    const std::string D = sbr_test::OutputFile("world_store_" + Name);
    std::error_code Ec;
    std::filesystem::remove_all(D, Ec);
    return D;
}

std::string TilePath(const std::string& Store, sbr_lvec3 T)
{
    return Store + "/" + sbr::TileStore::TileFileName(sbr::TileCoord{T.X, T.Y, T.Z});
}

std::vector<uint8_t> Bytes(const std::string& Path)
{
    std::ifstream F(Path, std::ios::binary);
    return std::vector<uint8_t>(std::istreambuf_iterator<char>(F), std::istreambuf_iterator<char>());
}

sbr_world_camera CamAt(int64_t X, int64_t Y, int64_t Z)
{
    return Camera(sbr_lvec3{X, Y, Z}, sbr_dvec3{0.25, 0.5, 0.75}, sbr_dvec3{1, -0.35, 0.2}, 96, 64);
}

sbr_world_desc StoreDesc(const sbr_world_camera& Cam, const std::string& Store, Errors* E)
{
    sbr_world_desc D{};
    D.TileLog2 = kT;
    D.TileLayers = 3; // y in [0, 192): the terrain lies in [34, 159)
    D.Generator = SBR_W8TerrainGenerator();
    D.Workers = 1;
    D.BudgetBytes = uint64_t(256) << 20;
    D.ViewDistance = 160;
    D.Lod.FullDetailDistance = 48;
    D.Camera = Cam;
    D.StoreFolder = Store.c_str();
    D.CreateStore = 1;
    D.ErrorFn = Errors::Fn;
    D.ErrorUserData = E;
    return D;
}

// A world on a fresh store at home, its errors collected.
struct StoreWorld
{
    std::string Store;
    Errors E;
    sbr_world_desc D;
    sbr_world* W = nullptr;
    explicit StoreWorld(const std::string& Name, const sbr_world_camera& Home)
        : Store(FreshStore(Name)), D(StoreDesc(Home, Store, &E))
    {
        EXPECT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    }
    // Destroys the world and opens it again from the store (which must exist now).
    void Reopen()
    {
        SBR_DestroyWorld(W);
        W = nullptr;
        D.CreateStore = 0;
        EXPECT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    }
    ~StoreWorld() { SBR_DestroyWorld(W); }
};

sbr_world_stats Stats(const sbr_world* W)
{
    sbr_world_stats S{};
    EXPECT_EQ(SBR_GetWorldStats(W, &S), SBR_OK);
    return S;
}

// Edits across the four tiles meeting at column (64, 64): a surface crater, a red box above it,
// single voxels either side of the x border.
void EditAcrossBorders(sbr_world* W, EditReference& Ref)
{
    const uint32_t Red = SBR_PackColour(sbrv3{1, 0, 0}), Blue = SBR_PackColour(sbrv3{0, 0, 1});
    sbr_world_brush B{};
    B.Anchor = sbr_lvec3{64, 112, 64};
    B.Brush.Shape = SBR_BRUSH_SPHERE;
    B.Brush.Op = SBR_BRUSH_REMOVE;
    B.Brush.Centre = sbr_dvec3{0.5, 0, -0.25};
    B.Brush.Radius = 9;
    ASSERT_EQ(SBR_WorldApplyBrush(W, &B, nullptr), SBR_OK) << SBR_GetLastError();
    Ref.Sphere(64.5, 112, 63.75, 9, false, 0);
    // Box [61, 67] x [138, 142] x [61, 67]: the voxels whose centres lie inside.
    B.Anchor = sbr_lvec3{64, 140, 64};
    B.Brush.Shape = SBR_BRUSH_BOX;
    B.Brush.Op = SBR_BRUSH_ADD;
    B.Brush.Centre = sbr_dvec3{0, 0, 0};
    B.Brush.HalfExtent = sbr_dvec3{3, 2, 3};
    B.Brush.Colour = Red;
    ASSERT_EQ(SBR_WorldApplyBrush(W, &B, nullptr), SBR_OK) << SBR_GetLastError();
    for (int64_t Z = 61; Z <= 66; ++Z)
        for (int64_t Y = 138; Y <= 141; ++Y)
            for (int64_t X = 61; X <= 66; ++X) Ref.Set(X, Y, Z, true, Red);
    sbr_voxel_attr A{Blue, {0, 0, 0}};
    for (int64_t X : {63, 64})
    {
        ASSERT_EQ(SBR_WorldInsertVoxel(W, sbr_lvec3{X, 150, 70}, &A), SBR_OK);
        Ref.Set(X, 150, 70, true, Blue);
    }
}

// The tiles those edits touch (x, z in {0, 1}, layers 1 and 2).
const sbr_lvec3 kEdited[] = {{0, 1, 0}, {1, 1, 0}, {0, 1, 1}, {1, 1, 1}, {0, 2, 0}, {1, 2, 0}, {0, 2, 1}, {1, 2, 1}};

} // namespace

TEST(WorldStore, EditsSurviveEvictionSaveDestroyAndReopening)
{
    const sbr_world_camera Home = CamAt(64, 150, 64), Far = CamAt(6000, 150, 6000);
    StoreWorld SW("edits", Home);
    ASSERT_TRUE(SW.W);
    EditReference Ref(40, 100, 40, 56); // x, z in [40, 96), y in [100, 156)
    EditAcrossBorders(SW.W, Ref);
    EXPECT_EQ(Ref.Mismatches(SW.W), 0u);
    EXPECT_GE(Stats(SW.W).DirtyTiles, 4u);
    for (const sbr_lvec3& T : kEdited) EXPECT_FALSE(std::filesystem::exists(TilePath(SW.Store, T)));

    // Flying away evicts the edited tiles: each is written first, and none stays resident.
    ASSERT_EQ(SBR_SettleWorld(SW.W, &Far), SBR_OK) << SBR_GetLastError();
    sbr_world_stats S = Stats(SW.W);
    EXPECT_EQ(S.DirtyTiles, 0u);
    EXPECT_GT(S.TilesEvicted, 0u);
    EXPECT_GT(S.StoreBytes, 0u);
    size_t Written = 0;
    for (const sbr_lvec3& T : kEdited) Written += std::filesystem::exists(TilePath(SW.Store, T));
    EXPECT_GE(Written, 4u);
    size_t N = 0;
    ASSERT_EQ(SBR_GetWorldTiles(SW.W, nullptr, 0, &N), SBR_OK);
    std::vector<sbr_world_tile> Resident(N);
    ASSERT_EQ(SBR_GetWorldTiles(SW.W, Resident.data(), N, &N), SBR_OK);
    for (const sbr_world_tile& T : Resident)
        for (const sbr_lvec3& K : kEdited) EXPECT_FALSE(T.Tile.X == K.X && T.Tile.Y == K.Y && T.Tile.Z == K.Z);

    // Back home: the edited tiles come from the store.
    ASSERT_EQ(SBR_SettleWorld(SW.W, &Home), SBR_OK);
    EXPECT_EQ(Ref.Mismatches(SW.W), 0u);
    EXPECT_GT(Stats(SW.W).TilesLoaded, S.TilesLoaded);

    // One more edit, saved explicitly; and more left for SBR_DestroyWorld to write.
    const uint32_t Green = SBR_PackColour(sbrv3{0, 1, 0});
    sbr_voxel_attr A{Green, {0, 0, 0}};
    ASSERT_EQ(SBR_WorldInsertVoxel(SW.W, sbr_lvec3{70, 145, 60}, &A), SBR_OK);
    Ref.Set(70, 145, 60, true, Green);
    ASSERT_EQ(SBR_SaveWorld(SW.W), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(Stats(SW.W).DirtyTiles, 0u);
    ASSERT_EQ(SBR_WorldDeleteVoxel(SW.W, sbr_lvec3{70, 145, 60}), SBR_OK);
    Ref.Set(70, 145, 60, false, 0);
    ASSERT_EQ(SBR_WorldInsertVoxel(SW.W, sbr_lvec3{50, 146, 50}, &A), SBR_OK);
    Ref.Set(50, 146, 50, true, Green);
    EXPECT_GT(Stats(SW.W).DirtyTiles, 0u);
    SW.Reopen();
    ASSERT_TRUE(SW.W);
    EXPECT_EQ(Ref.Mismatches(SW.W), 0u);
    EXPECT_GT(Stats(SW.W).TilesLoaded, 0u);
    EXPECT_TRUE(SW.E.Codes.empty());
}

TEST(WorldStore, FailedWritesKeepEditedTilesResidentAndLoseNothing)
{
    const sbr_world_camera Home = CamAt(64, 150, 64), Far = CamAt(6000, 150, 6000);
    StoreWorld SW("failed_writes", Home);
    ASSERT_TRUE(SW.W);
    std::atomic<uint64_t> Faults{0};
    SW.W->Store->SetWriteFault([&](sbr::TileCoord) {
        ++Faults;
        return SBR_ERROR_IO;
    });
    EditReference Ref(40, 100, 40, 56);
    EditAcrossBorders(SW.W, Ref);
    const uint64_t Dirty = Stats(SW.W).DirtyTiles;
    ASSERT_GE(Dirty, 4u);

    // Away and back: nothing could be written, so the edited tiles stayed, dirty, and were reported.
    ASSERT_EQ(SBR_SettleWorld(SW.W, &Far), SBR_OK) << SBR_GetLastError();
    sbr_world_stats S = Stats(SW.W);
    EXPECT_EQ(S.DirtyTiles, Dirty);
    EXPECT_GT(S.StoreErrors, 0u);
    EXPECT_GT(Faults.load(), 0u);
    EXPECT_GT(SW.E.Count(SBR_ERROR_IO), 0u);
    EXPECT_LE(S.ResidentBytesMax, S.BudgetBytes);
    for (const sbr_lvec3& T : kEdited) EXPECT_FALSE(std::filesystem::exists(TilePath(SW.Store, T)));
    EXPECT_EQ(Ref.Mismatches(SW.W), 0u); // the edits are there, far away
    EXPECT_EQ(SBR_SaveWorld(SW.W), SBR_ERROR_IO);
    EXPECT_EQ(Stats(SW.W).DirtyTiles, Dirty);
    ASSERT_EQ(SBR_SettleWorld(SW.W, &Home), SBR_OK);
    EXPECT_EQ(Ref.Mismatches(SW.W), 0u);

    // Writes work again: saving writes every edited tile; reopened, the edits are all there.
    SW.W->Store->SetWriteFault(nullptr);
    ASSERT_EQ(SBR_SaveWorld(SW.W), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(Stats(SW.W).DirtyTiles, 0u);
    SW.Reopen();
    ASSERT_TRUE(SW.W);
    EXPECT_EQ(Ref.Mismatches(SW.W), 0u);
}

TEST(WorldStore, CorruptStoredTileIsReportedSetAsideAndShownFromTheGenerator)
{
    const sbr_world_camera Home = CamAt(64, 150, 64);
    StoreWorld SW("corrupt", Home);
    ASSERT_TRUE(SW.W);
    // Bake the tiles around home (through the public call), then damage one of them.
    std::vector<sbr_lvec3> Tiles;
    for (int64_t Z = -1; Z <= 2; ++Z)
        for (int64_t X = -1; X <= 2; ++X)
            for (int64_t Y = 0; Y < 3; ++Y) Tiles.push_back(sbr_lvec3{X, Y, Z});
    sbr_world_bake_result B{};
    ASSERT_EQ(SBR_BakeWorldTiles(SW.W, Tiles.data(), Tiles.size(), 0, &B), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(B.Written, Tiles.size());
    EXPECT_EQ(B.Skipped, 0u);
    EXPECT_GT(B.Voxels, 0u);
    ASSERT_EQ(SBR_BakeWorldTiles(SW.W, Tiles.data(), Tiles.size(), 0, &B), SBR_OK);
    EXPECT_EQ(B.Written, 0u);
    EXPECT_EQ(B.Skipped, Tiles.size());

    const sbr_lvec3 Victim{1, 1, 0};
    const std::string Path = TilePath(SW.Store, Victim);
    std::vector<uint8_t> Damaged = Bytes(Path);
    ASSERT_GT(Damaged.size(), 1000u);
    Damaged[Damaged.size() / 3] ^= 0x08;
    std::ofstream(Path, std::ios::binary | std::ios::trunc)
        .write(reinterpret_cast<const char*>(Damaged.data()), std::streamsize(Damaged.size()));

    SW.Reopen();
    ASSERT_TRUE(SW.W);
    ASSERT_EQ(SBR_SettleWorld(SW.W, &Home), SBR_OK);
    // Shown from the generator: every voxel of the tile is the terrain.
    EditReference Ref(Victim.X * kSide, Victim.Y * kSide, Victim.Z * kSide, kSide);
    EXPECT_EQ(Ref.Mismatches(SW.W), 0u);
    const sbr_world_stats S = Stats(SW.W);
    EXPECT_EQ(S.CorruptTiles, 1u);
    EXPECT_GT(S.TilesLoaded, 0u);
    ASSERT_EQ(SW.E.Count(SBR_ERROR_CORRUPT), 1u);
    for (size_t I = 0; I < SW.E.Codes.size(); ++I)
        if (SW.E.Codes[I] == SBR_ERROR_CORRUPT)
        {
            EXPECT_EQ(SW.E.Tiles[I].X, Victim.X);
            EXPECT_EQ(SW.E.Tiles[I].Y, Victim.Y);
            EXPECT_EQ(SW.E.Tiles[I].Z, Victim.Z);
        }
    EXPECT_FALSE(std::filesystem::exists(Path));
    EXPECT_EQ(Bytes(Path + ".corrupt-1"), Damaged); // set aside whole, never overwritten
    SBR_DestroyWorld(SW.W);
    SW.W = nullptr;
    EXPECT_EQ(Bytes(Path + ".corrupt-1"), Damaged);
}

TEST(WorldStore, MismatchedStoresAreRefusedAndBakesNeverReplaceEdits)
{
    const sbr_world_camera Home = CamAt(64, 150, 64);
    StoreWorld SW("mismatch", Home);
    ASSERT_TRUE(SW.W);
    // Baking: bad arguments, and an edited tile is skipped even with Overwrite.
    sbr_lvec3 Out{0, 3, 0};
    EXPECT_EQ(SBR_BakeWorldTiles(SW.W, &Out, 1, 0, nullptr), SBR_ERROR_OUT_OF_RANGE);
    EXPECT_EQ(SBR_BakeWorldTiles(SW.W, nullptr, 1, 0, nullptr), SBR_ERROR_NULL_POINTER);
    EXPECT_EQ(SBR_BakeWorldTiles(nullptr, &Out, 1, 0, nullptr), SBR_ERROR_NULL_POINTER);
    EditReference Ref(40, 100, 40, 56);
    EditAcrossBorders(SW.W, Ref);
    sbr_world_bake_result B{};
    ASSERT_EQ(SBR_BakeWorldTiles(SW.W, kEdited, std::size(kEdited), 1, &B), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(B.Written + B.Skipped, std::size(kEdited));
    EXPECT_GE(B.Skipped, 4u);
    ASSERT_EQ(SBR_SaveWorld(SW.W), SBR_OK);
    SW.Reopen();
    ASSERT_TRUE(SW.W);
    EXPECT_EQ(Ref.Mismatches(SW.W), 0u);

    // Another tile size, another generator, a missing store.
    sbr_world* W = nullptr;
    sbr_world_desc O = SW.D;
    O.TileLog2 = kT + 1;
    EXPECT_EQ(SBR_CreateWorld(&O, &W), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(W, nullptr);
    EXPECT_NE(std::string(SBR_GetLastError()).find("tile_log2"), std::string::npos) << SBR_GetLastError();
    sbr_terrain_params P{};
    O = SW.D;
    O.Generator = SBR_TerrainWorldGenerator(&P);
    EXPECT_EQ(SBR_CreateWorld(&O, &W), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_NE(std::string(SBR_GetLastError()).find("generator"), std::string::npos) << SBR_GetLastError();
    const std::string Absent = SW.Store + "_absent";
    O = SW.D;
    O.StoreFolder = Absent.c_str();
    EXPECT_EQ(SBR_CreateWorld(&O, &W), SBR_ERROR_IO);
    EXPECT_FALSE(std::filesystem::exists(Absent));
    // Without a store there is nothing to bake into.
    O = SW.D;
    O.StoreFolder = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&O, &W), SBR_OK);
    EXPECT_EQ(SBR_BakeWorldTiles(W, kEdited, 1, 0, nullptr), SBR_ERROR_UNSUPPORTED);
    SBR_DestroyWorld(W);
}
