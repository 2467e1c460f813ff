// Worlds with a store (src/world with world/tile_store.h): edits that survive eviction and
// reopening (against a dense reference), the coarse level of an edited tile cut from the edited
// tile, failed writes that lose nothing and keep the budget, a corrupt stored tile set aside and
// shown from the generator, a store of another world refused, a store of an older file format
// version kept in it, and baking; saving and destroying
// write edited tiles; a corrupt tile is reported once with its tile, kept whole under its aside
// name and shown exactly as the generator's; bakes never replace edited tiles.
#include "world_reference.h"
#include "world/world.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <dirent.h>
#include <string>
#include <sys/stat.h>
#include <unistd.h>
#include <vector>

using namespace world_test;

namespace {

// SmallDesc with a new store in Folder (which must outlive the description).
sbr_world_desc StoreDesc(const sbr_world_camera& C, const std::string& Folder)
{
    sbr_world_desc D = SmallDesc(C);
    D.StoreFolder = Folder.c_str();
    D.CreateStore = 1;
    return D;
}

// Creates the store D names (its manifest written) and closes the world again.
void MakeStore(const sbr_world_desc& D)
{
    sbr_world* W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    SBR_DestroyWorld(W);
}

std::string FreshFolder(const char* Name)
{
    std::string F = std::string("/tmp/sabre_world_store_") + Name + "_" + std::to_string(getpid());
    std::string Cmd = "rm -rf '" + F + "'";
    if (std::system(Cmd.c_str()) != 0) ADD_FAILURE() << "cannot clear " << F;
    return F;
}

std::vector<std::string> Files(const std::string& Folder)
{
    std::vector<std::string> Out;
    if (DIR* D = opendir(Folder.c_str()))
    {
        while (dirent* E = readdir(D))
            if (E->d_name[0] != '.') Out.push_back(E->d_name);
        closedir(D);
    }
    return Out;
}

struct Errors
{
    int Count = 0;
    sbr_result Last = SBR_OK;
    static void Fn(sbr_result R, const char*, sbr_lvec3, void* U)
    {
        auto* E = static_cast<Errors*>(U);
        ++E->Count;
        E->Last = R;
    }
};

// The W8E-like edits around the tile corner (64, *, 64), applied to the world and the reference.
void Edit(sbr_world* W, EditReference& Ref)
{
    sbr_world_brush B{};
    B.Anchor = sbr_lvec3{64, 115, 64};
    B.Brush.Shape = SBR_BRUSH_SPHERE;
    B.Brush.Op = SBR_BRUSH_REMOVE;
    B.Brush.Radius = 12;
    ASSERT_EQ(SBR_WorldApplyBrush(W, &B, nullptr), SBR_OK) << SBR_GetLastError();
    Ref.Sphere(64, 115, 64, 12, false, 0);
    const uint32_t Red = SBR_PackColour(sbrv3{1, 0, 0});
    B.Anchor = sbr_lvec3{64, 155, 64};
    B.Brush.Op = SBR_BRUSH_ADD;
    B.Brush.Radius = 6;
    B.Brush.Colour = Red;
    ASSERT_EQ(SBR_WorldApplyBrush(W, &B, nullptr), SBR_OK) << SBR_GetLastError();
    Ref.Sphere(64, 155, 64, 6, true, Red);
}

bool Resident(const sbr_world* W, sbr_lvec3 T, uint32_t* Level = nullptr)
{
    for (const sbr_world_tile& X : Tiles(W))
        if (X.Tile.X == T.X && X.Tile.Y == T.Y && X.Tile.Z == T.Z)
        {
            if (Level) *Level = X.Level;
            return true;
        }
    return false;
}

} // namespace

TEST(WorldStore, EditsSurviveEvictionAndReopening)
{
    const std::string Folder = FreshFolder("edits");
    sbr_world_camera C = CamAt(64, 170, 64);
    sbr_world_desc D = StoreDesc(C, Folder);
    sbr_world* W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    EditReference Ref(40, 100, 40, 48);
    Edit(W, Ref);
    ASSERT_EQ(Ref.Mismatches(W), 0u);
    sbr_world_stats St{};
    SBR_GetWorldStats(W, &St);
    EXPECT_GE(St.DirtyTiles, 4u);

    // Far enough that the edited tiles are evicted (written first).
    sbr_world_camera Far = CamAt(64 + 4000, 170, 64);
    ASSERT_EQ(SBR_SettleWorld(W, &Far), SBR_OK) << SBR_GetLastError();
    SBR_GetWorldStats(W, &St);
    EXPECT_EQ(St.DirtyTiles, 0u);
    EXPECT_FALSE(Resident(W, sbr_lvec3{1, 1, 1}));
    EXPECT_GT(St.StoreBytes, 0u);

    // At a middle distance the edited tile is resident at a coarse level: the cut of the edited tile.
    sbr_world_camera Mid = CamAt(64 + 120, 170, 64);
    ASSERT_EQ(SBR_SettleWorld(W, &Mid), SBR_OK);
    uint32_t Level = 0;
    ASSERT_TRUE(Resident(W, sbr_lvec3{1, 1, 1}, &Level));
    if (Level > 0)
    {
        sbr_svo* Stored = nullptr;
        std::string Why;
        ASSERT_EQ(W->Store->Read(sbr::TileCoord{1, 1, 1}, &Stored, &Why), sbr::TileReadStatus::kLoaded) << Why;
        for (const sbr_world_tile& T : Tiles(W))
            if (T.Tile.X == 1 && T.Tile.Y == 1 && T.Tile.Z == 1)
            {
                EXPECT_TRUE(OctantsOf(*T.Scene, kT - T.Level) == OctantsOf(*Stored, kT - T.Level));
            }
        SBR_DestroyScene(Stored);
    }
    else
        ADD_FAILURE() << "the edited tile was expected at a coarse level from 120 voxels";

    // Back: the tiles come from the store.
    ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK);
    EXPECT_EQ(Ref.Mismatches(W), 0u);
    SBR_GetWorldStats(W, &St);
    EXPECT_GT(St.TilesLoaded, 0u);
    SBR_DestroyWorld(W);

    // Reopened from the store.
    D.CreateStore = 0;
    W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(Ref.Mismatches(W), 0u);
    SBR_DestroyWorld(W);
}

TEST(WorldStore, FailedWritesLoseNothingAndKeepTheBudget)
{
    const std::string Folder = FreshFolder("faults");
    sbr_world_camera C = CamAt(64, 170, 64);
    sbr_world_desc D = StoreDesc(C, Folder);
    D.BudgetBytes = uint64_t(64) << 20;
    Errors E;
    D.ErrorFn = &Errors::Fn;
    D.ErrorUserData = &E;
    sbr_world* W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    W->Store->SetWriteFault([](sbr::TileCoord) { return SBR_ERROR_IO; });
    EditReference Ref(40, 100, 40, 48);
    Edit(W, Ref);
    sbr_world_camera Far = CamAt(64 + 4000, 170, 64);
    ASSERT_EQ(SBR_SettleWorld(W, &Far), SBR_OK) << SBR_GetLastError();
    sbr_world_stats St{};
    SBR_GetWorldStats(W, &St);
    EXPECT_GE(St.DirtyTiles, 4u);
    EXPECT_GT(St.StoreErrors, 0u);
    EXPECT_GT(E.Count, 0);
    EXPECT_EQ(E.Last, SBR_ERROR_IO);
    EXPECT_LE(St.ResidentBytesMax, D.BudgetBytes);
    EXPECT_TRUE(Resident(W, sbr_lvec3{1, 1, 1}));
    EXPECT_EQ(SBR_SaveWorld(W), SBR_ERROR_IO);
    EXPECT_EQ(Ref.Mismatches(W), 0u);
    W->Store->SetWriteFault(nullptr);
    ASSERT_EQ(SBR_SaveWorld(W), SBR_OK) << SBR_GetLastError();
    SBR_GetWorldStats(W, &St);
    EXPECT_EQ(St.DirtyTiles, 0u);
    SBR_DestroyWorld(W);
    D.CreateStore = 0;
    D.ErrorFn = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(Ref.Mismatches(W), 0u);
    SBR_DestroyWorld(W);
}

TEST(WorldStore, CorruptTilesAreSetAsideAndShownFromTheGenerator)
{
    const std::string Folder = FreshFolder("corrupt");
    sbr_world_camera C = CamAt(64, 170, 64);
    sbr_world_desc D = StoreDesc(C, Folder);
    sbr_world* W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    const sbr_lvec3 T{1, 1, 1};
    sbr_world_bake_result BR{};
    ASSERT_EQ(SBR_BakeWorldTiles(W, &T, 1, 1, &BR), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(BR.Written, 1u);
    ASSERT_EQ(SBR_BakeWorldTiles(W, &T, 1, 0, &BR), SBR_OK);
    EXPECT_EQ(BR.Skipped, 1u);
    SBR_DestroyWorld(W);
    // Truncate the tile's file.
    const std::string Path = Folder + "/" + sbr::TileStore::TileFileName(sbr::TileCoord{1, 1, 1});
    struct stat S{};
    ASSERT_EQ(stat(Path.c_str(), &S), 0);
    ASSERT_EQ(truncate(Path.c_str(), S.st_size / 2), 0);
    Errors E;
    D.ErrorFn = &Errors::Fn;
    D.ErrorUserData = &E;
    D.CreateStore = 0;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK);
    sbr_world_stats St{};
    SBR_GetWorldStats(W, &St);
    EXPECT_GE(St.CorruptTiles, 1u);
    EXPECT_EQ(E.Last == SBR_ERROR_CORRUPT || E.Count > 0, true);
    bool Aside = false;
    for (const std::string& F : Files(Folder)) Aside |= F.find(".corrupt-") != std::string::npos;
    EXPECT_TRUE(Aside);
    // The tile shows the generator's ground.
    const int64_t H = Height(70, 70);
    sbr_voxel_info V{};
    ASSERT_EQ(SBR_WorldQueryVoxel(W, sbr_lvec3{70, H - 1, 70}, &V), SBR_OK);
    EXPECT_EQ(V.Occupied, 1u);
    ASSERT_EQ(SBR_WorldQueryVoxel(W, sbr_lvec3{70, H, 70}, &V), SBR_OK);
    EXPECT_EQ(V.Occupied, 0u);
    SBR_DestroyWorld(W);
}

TEST(WorldStore, AStoreOfAnotherWorldIsRefused)
{
    const std::string Folder = FreshFolder("manifest");
    sbr_world_camera C = CamAt(64, 170, 64);
    sbr_world_desc D = StoreDesc(C, Folder);
    ASSERT_NO_FATAL_FAILURE(MakeStore(D));
    sbr_world* W = nullptr;
    sbr_world_desc Other = D;
    Other.TileLog2 = kT + 1;
    EXPECT_EQ(SBR_CreateWorld(&Other, &W), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_NE(std::string(SBR_GetLastError()).find("tile_log2"), std::string::npos) << SBR_GetLastError();
    sbr_terrain_params P{};
    P.Seed = 3;
    Other = D;
    Other.Generator = SBR_TerrainWorldGenerator(&P);
    EXPECT_EQ(SBR_CreateWorld(&Other, &W), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(W, nullptr);
    Other = D;
    Other.StoreFolder = "/nonexistent_folder_for_sabre/store";
    Other.CreateStore = 0;
    EXPECT_EQ(SBR_CreateWorld(&Other, &W), SBR_ERROR_IO);
}

// A store made in an older file format version (its manifest says format_version 1) opens, keeps
// its version for the tiles it writes (so an older library still reads it) and keeps its edits.
TEST(WorldStore, AStoreOfAnOlderFormatVersionStaysInIt)
{
    const std::string Folder = FreshFolder("version1");
    sbr_world_camera C = CamAt(64, 170, 64);
    sbr_world_desc D = StoreDesc(C, Folder);
    ASSERT_NO_FATAL_FAILURE(MakeStore(D));
    sbr::StoreManifest M;
    ASSERT_EQ(sbr::TileStore::ReadManifest("test", Folder, &M), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(M.FormatVersion, uint32_t(SBR_SCENE_FILE_VERSION));
    ASSERT_GT(SBR_SCENE_FILE_VERSION, 1);
    M.FormatVersion = 1;
    const std::string Manifest = Folder + "/" + sbr::TileStore::kManifestName, Text = sbr::EncodeManifest(M);
    ASSERT_EQ(::unlink(Manifest.c_str()), 0);
    FILE* F = std::fopen(Manifest.c_str(), "wb");
    ASSERT_NE(F, nullptr);
    EXPECT_EQ(std::fwrite(Text.data(), 1, Text.size(), F), Text.size());
    std::fclose(F);

    D.CreateStore = 0;
    sbr_world* W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    EditReference Ref(40, 100, 40, 48);
    Edit(W, Ref);
    SBR_DestroyWorld(W); // writes the edited tiles
    uint32_t Tiles = 0;
    for (const std::string& Name : Files(Folder))
    {
        sbr::TileCoord T;
        if (!sbr::TileStore::ParseTileFileName(Name.c_str(), &T)) continue;
        sbr_scene_file_info I{};
        ASSERT_EQ(SBR_ReadSceneFileInfo((Folder + "/" + Name).c_str(), &I), SBR_OK) << SBR_GetLastError();
        EXPECT_EQ(I.FormatVersion, 1u) << Name;
        ++Tiles;
    }
    EXPECT_GE(Tiles, 4u);
    W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(Ref.Mismatches(W), 0u);
    SBR_DestroyWorld(W);
}

TEST(WorldStore, TheUnboundedTerrainStreamsFarOut)
{
    sbr_terrain_params P{};
    P.Seed = 7;
    P.BaseHeight = 90;
    P.Amplitude = 50;
    P.Wavelength = 700;
    const int64_t Far = int64_t(1) << 40;
    sbr_world_camera C = CamAt(Far, 170, -Far);
    sbr_world_desc D = SmallDesc(C);
    D.Generator = SBR_TerrainWorldGenerator(&P);
    sbr_world* W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK);
    // Against the scene sampler's height field, shifted: the world continues it without bound.
    sbr_terrain_params Q = P;
    Q.SceneSize = 4096;
    int Checked = 0;
    for (int64_t X = Far - 50; X < Far + 50; X += 7)
        for (int64_t Z = -Far - 40; Z < -Far + 40; Z += 11)
        {
            const double H = SBR_TerrainHeight(&Q, double(X) + 0.5, double(Z) + 0.5);
            const int64_t Top = int64_t(std::ceil(H - 0.5)) - 1; // the highest y with y + 0.5 < h
            if (Top < 1 || Top + 1 >= 192) continue;
            sbr_voxel_info V{};
            ASSERT_EQ(SBR_WorldQueryVoxel(W, sbr_lvec3{X, Top, Z}, &V), SBR_OK);
            EXPECT_EQ(V.Occupied, 1u) << X << "," << Top << "," << Z;
            ASSERT_EQ(SBR_WorldQueryVoxel(W, sbr_lvec3{X, Top + 1, Z}, &V), SBR_OK);
            EXPECT_EQ(V.Occupied, 0u);
            ++Checked;
        }
    EXPECT_GT(Checked, 50);
    SBR_DestroyWorld(W);
}

namespace {

// Errors with the tile each was about.
struct TileErrors
{
    std::vector<sbr_result> Codes;
    std::vector<sbr_lvec3> Tiles;
    static void Fn(sbr_result R, const char*, sbr_lvec3 Tile, void* U)
    {
        auto* E = static_cast<TileErrors*>(U);
        E->Codes.push_back(R);
        E->Tiles.push_back(Tile);
    }
};

std::vector<uint8_t> FileBytes(const std::string& Path)
{
    std::vector<uint8_t> B;
    if (std::FILE* F = std::fopen(Path.c_str(), "rb"))
    {
        uint8_t Buf[65536];
        size_t N;
        while ((N = std::fread(Buf, 1, sizeof Buf, F)) > 0) B.insert(B.end(), Buf, Buf + N);
        std::fclose(F);
    }
    return B;
}

} // namespace

TEST(WorldStore, SaveAndDestroyWriteTheEditedTiles)
{
    const std::string Folder = FreshFolder("save_destroy");
    sbr_world_camera C = CamAt(64, 170, 64);
    sbr_world_desc D = StoreDesc(C, Folder);
    sbr_world* W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    EditReference Ref(40, 100, 40, 48);
    Edit(W, Ref);
    ASSERT_EQ(SBR_SaveWorld(W), SBR_OK) << SBR_GetLastError();
    sbr_world_stats St{};
    SBR_GetWorldStats(W, &St);
    EXPECT_EQ(St.DirtyTiles, 0u);
    EXPECT_GT(St.StoreBytes, 0u);
    // Edits after the save: SBR_DestroyWorld writes them.
    const uint32_t Green = SBR_PackColour(sbrv3{0, 1, 0});
    sbr_voxel_attr A{Green, {0, 0, 0}};
    for (int64_t X : {63, 64}) // either side of the x border
    {
        ASSERT_EQ(SBR_WorldInsertVoxel(W, sbr_lvec3{X, 140, 70}, &A), SBR_OK);
        Ref.Set(X, 140, 70, true, Green);
    }
    const int64_t H = Height(50, 50);
    ASSERT_EQ(SBR_WorldDeleteVoxel(W, sbr_lvec3{50, H - 1, 50}), SBR_OK);
    Ref.Set(50, H - 1, 50, false, 0);
    SBR_GetWorldStats(W, &St);
    EXPECT_GT(St.DirtyTiles, 0u);
    SBR_DestroyWorld(W);
    D.CreateStore = 0;
    W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(Ref.Mismatches(W), 0u);
    SBR_GetWorldStats(W, &St);
    EXPECT_GT(St.TilesLoaded, 0u);
    SBR_DestroyWorld(W);
}

TEST(WorldStore, ACorruptTileIsReportedOnceWithItsTileKeptWholeAndShownExactly)
{
    const std::string Folder = FreshFolder("corrupt_exact");
    sbr_world_camera C = CamAt(64, 170, 64);
    sbr_world_desc D = StoreDesc(C, Folder);
    sbr_world* W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    std::vector<sbr_lvec3> Around;
    for (int64_t Z = -1; Z <= 2; ++Z)
        for (int64_t X = -1; X <= 2; ++X)
            for (int64_t Y = 0; Y < 3; ++Y) Around.push_back(sbr_lvec3{X, Y, Z});
    sbr_world_bake_result BR{};
    ASSERT_EQ(SBR_BakeWorldTiles(W, Around.data(), Around.size(), 0, &BR), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(BR.Written, Around.size());
    EXPECT_GT(BR.Voxels, 0u);
    SBR_DestroyWorld(W);
    // A flipped bit (a section checksum) in one tile.
    const sbr_lvec3 Victim{1, 1, 0};
    const std::string Path = Folder + "/" + sbr::TileStore::TileFileName(sbr::TileCoord{Victim.X, Victim.Y, Victim.Z});
    std::vector<uint8_t> Damaged = FileBytes(Path);
    ASSERT_GT(Damaged.size(), 1000u);
    Damaged[Damaged.size() / 3] ^= 0x08;
    std::FILE* F = std::fopen(Path.c_str(), "wb");
    ASSERT_TRUE(F);
    std::fwrite(Damaged.data(), 1, Damaged.size(), F);
    std::fclose(F);

    TileErrors E;
    D.ErrorFn = &TileErrors::Fn;
    D.ErrorUserData = &E;
    D.CreateStore = 0;
    W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_SettleWorld(W, &C), SBR_OK);
    // Every voxel of the tile is the generator's.
    EditReference Ref(Victim.X * kSide, Victim.Y * kSide, Victim.Z * kSide, kSide);
    EXPECT_EQ(Ref.Mismatches(W), 0u);
    sbr_world_stats St{};
    SBR_GetWorldStats(W, &St);
    EXPECT_EQ(St.CorruptTiles, 1u);
    EXPECT_GT(St.TilesLoaded, 0u);
    size_t Corrupt = 0;
    for (size_t I = 0; I < E.Codes.size(); ++I)
        if (E.Codes[I] == SBR_ERROR_CORRUPT)
        {
            ++Corrupt;
            EXPECT_TRUE(E.Tiles[I].X == Victim.X && E.Tiles[I].Y == Victim.Y && E.Tiles[I].Z == Victim.Z);
        }
    EXPECT_EQ(Corrupt, 1u);
    EXPECT_EQ(FileBytes(Path), std::vector<uint8_t>()); // gone from its name...
    EXPECT_EQ(FileBytes(Path + ".corrupt-1"), Damaged); // ...kept whole under the aside name
    SBR_DestroyWorld(W);
    EXPECT_EQ(FileBytes(Path + ".corrupt-1"), Damaged);
}

TEST(WorldStore, BakesNeverReplaceEditsAndRefuseBadTiles)
{
    const std::string Folder = FreshFolder("bake_edits");
    sbr_world_camera C = CamAt(64, 170, 64);
    sbr_world_desc D = StoreDesc(C, Folder);
    sbr_world* W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    const sbr_lvec3 Outside{0, 3, 0}; // the world has layers 0..2
    EXPECT_EQ(SBR_BakeWorldTiles(W, &Outside, 1, 0, nullptr), SBR_ERROR_OUT_OF_RANGE);
    EXPECT_EQ(SBR_BakeWorldTiles(W, nullptr, 1, 0, nullptr), SBR_ERROR_NULL_POINTER);
    EXPECT_EQ(SBR_BakeWorldTiles(nullptr, &Outside, 1, 0, nullptr), SBR_ERROR_NULL_POINTER);
    EXPECT_TRUE(Files(Folder).size() == 1u); // the manifest only
    EditReference Ref(40, 100, 40, 48);
    Edit(W, Ref);
    // The edited tiles (x, z in {0, 1}, layer 1) are skipped even when overwriting.
    const sbr_lvec3 Edited[] = {{0, 1, 0}, {1, 1, 0}, {0, 1, 1}, {1, 1, 1}};
    sbr_world_bake_result BR{};
    ASSERT_EQ(SBR_BakeWorldTiles(W, Edited, 4, 1, &BR), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(BR.Skipped, 4u);
    EXPECT_EQ(BR.Written, 0u);
    ASSERT_EQ(SBR_SaveWorld(W), SBR_OK);
    SBR_DestroyWorld(W);
    D.CreateStore = 0;
    W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(Ref.Mismatches(W), 0u);
    SBR_DestroyWorld(W);
    // Without a store there is nothing to bake into.
    D.StoreFolder = nullptr;
    W = nullptr;
    ASSERT_EQ(SBR_CreateWorld(&D, &W), SBR_OK);
    EXPECT_EQ(SBR_BakeWorldTiles(W, Edited, 1, 0, nullptr), SBR_ERROR_UNSUPPORTED);
    SBR_DestroyWorld(W);
}
