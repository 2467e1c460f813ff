// The world's tile store (src/world/tile_store.h): tiles round-trip voxel for voxel against a
// dense reference and the original scene; a store bound to another manifest is refused naming the
// field; corrupt, truncated and misfitting tiles are refused and set aside (renamed, bytes kept,
// never overwritten); a failed write (injected, or a real EFBIG from a file-size limit in a child
// process) leaves the old file intact; several processes (this binary run again) and threads
// create one store and write disjoint tiles into it. The manifest's text survives every byte.
#include "sabre/sabre.h"
#include "world/tile_store.h"

#include <gtest/gtest.h>

#include "test_scenes.h"

#include <dirent.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace {

using sbr::StoreManifest;
using sbr::TileCoord;
using sbr::TileReadStatus;
using sbr::TileStore;
using Scene = sbr_test::SceneHandle;

constexpr uint32_t kT = 5; // tiles of 32^3 voxels
constexpr int kN = 1 << kT;

StoreManifest TestManifest()
{
    StoreManifest M;
    M.Generator = "test_hills";
    M.Parameters = "amplitude=7 seed=3";
    M.TileLog2 = kT;
    M.VoxelSize = 1.0;
    M.Channels = "colour,normal";
    M.FormatVersion = SBR_SCENE_FILE_VERSION;
    return M;
}

// A fresh folder name under the tests' output folder (removed with everything in it first).
std::string FreshFolder(const std::string& Name)
{
    const std::string D = sbr_test::OutputFile("tile_store_" + Name);
    std::error_code Ec;
    std::filesystem::remove_all(D, Ec);
    return D;
}

std::vector<std::string> ListFolder(const std::string& D)
{
    std::vector<std::string> Names;
    if (DIR* Dir = ::opendir(D.c_str()))
    {
        while (const dirent* E = ::readdir(Dir))
            if (std::strcmp(E->d_name, ".") && std::strcmp(E->d_name, "..")) Names.push_back(E->d_name);
        ::closedir(Dir);
    }
    std::sort(Names.begin(), Names.end());
    return Names;
}

std::vector<uint8_t> FileBytes(const std::string& Path)
{
    std::ifstream F(Path, std::ios::binary);
    return std::vector<uint8_t>(std::istreambuf_iterator<char>(F), std::istreambuf_iterator<char>());
}

void PutFile(const std::string& Path, const std::vector<uint8_t>& B)
{
    std::ofstream F(Path, std::ios::binary | std::ios::trunc);
    F.write(reinterpret_cast<const char*>(B.data()), std::streamsize(B.size()));
}

bool Exists(const std::string& Path)
{
    struct stat St;
    return ::stat(Path.c_str(), &St) == 0;
}

// The dense reference of a tile: hills whose shape and colours depend on the tile's coordinate,
// so every tile differs. Occ/Colour/Normal per voxel, x fastest.
struct DenseTile
{
    std::vector<uint8_t> Occ = std::vector<uint8_t>(size_t(kN) * kN * kN);
    std::vector<uint32_t> Colour = std::vector<uint32_t>(Occ.size()), Normal = std::vector<uint32_t>(Occ.size());
    static size_t At(int X, int Y, int Z) { return (size_t(Z) * kN + Y) * kN + X; }
};

DenseTile MakeDense(TileCoord T)
{
    DenseTile D;
    for (int Z = 0; Z < kN; ++Z)
        for (int X = 0; X < kN; ++X)
        {
            const int H = 4 + int((X * 7 + Z * 3 + T.X * 11 + T.Z * 5 + (X * Z) % 9) % 20);
            for (int Y = 0; Y < H && Y < kN; ++Y)
            {
                const size_t I = DenseTile::At(X, Y, Z);
                D.Occ[I] = 1;
                D.Colour[I] = 0xFF000000u | uint32_t((X * 8) & 255) | uint32_t((Y * 8) & 255) << 8 |
                              uint32_t((Z * 8 + int(T.X) * 40) & 255) << 16;
                const float Nx = float((X + int(T.Z)) % 5) - 2.0f, Nz = float(Z % 3) - 1.0f;
                const float L = std::sqrt(Nx * Nx + 1.0f + Nz * Nz);
                D.Normal[I] = SBR_PackNormal(sbrv3{Nx / L, 1.0f / L, Nz / L});
            }
        }
    return D;
}

sbr_svo* SceneOf(const DenseTile& D, uint32_t Depth = kT, double VoxelSize = 1.0)
{
    std::vector<uint64_t> Codes;
    std::vector<uint32_t> C, Nm;
    for (int Z = 0; Z < kN; ++Z)
        for (int Y = 0; Y < kN; ++Y)
            for (int X = 0; X < kN; ++X)
                if (D.Occ[DenseTile::At(X, Y, Z)])
                {
                    Codes.push_back(SBR_MortonEncode(sbr_ivec3{X, Y, Z}));
                    C.push_back(D.Colour[DenseTile::At(X, Y, Z)]);
                    Nm.push_back(D.Normal[DenseTile::At(X, Y, Z)]);
                }
    sbr_voxel_list_desc L{};
    L.MaxDepth = Depth;
    L.ScaleExponent = int32_t(Depth);
    L.VoxelSize = VoxelSize;
    L.Threads = 1;
    L.Codes = Codes.data();
    L.Count = Codes.size();
    L.Colours = C.data();
    L.Normals = Nm.data();
    sbr_svo* S = nullptr;
    EXPECT_EQ(SBR_CreateSceneFromVoxels(&L, &S), SBR_OK) << SBR_GetLastError();
    return S;
}

// Every voxel of Got equals Want's (occupancy, leaf depth, colour, normal) and Ref's occupancy.
void ExpectSameVoxels(const sbr_svo* Got, const sbr_svo* Want, const DenseTile& Ref)
{
    uint64_t Bad = 0;
    for (int Z = 0; Z < kN; ++Z)
        for (int Y = 0; Y < kN; ++Y)
            for (int X = 0; X < kN; ++X)
            {
                sbr_voxel_info A{}, B{};
                ASSERT_EQ(SBR_QueryVoxel(Got, sbr_ivec3{X, Y, Z}, &A), SBR_OK);
                ASSERT_EQ(SBR_QueryVoxel(Want, sbr_ivec3{X, Y, Z}, &B), SBR_OK);
                const bool Ok = A.Occupied == Ref.Occ[DenseTile::At(X, Y, Z)] && A.Occupied == B.Occupied &&
                                A.Depth == B.Depth && A.Colour == B.Colour && A.Normal.X == B.Normal.X &&
                                A.Normal.Y == B.Normal.Y && A.Normal.Z == B.Normal.Z;
                if (!Ok && Bad++ < 5) ADD_FAILURE() << "voxel " << X << "," << Y << "," << Z << " differs";
            }
    EXPECT_EQ(Bad, 0u);
}

uint64_t TileFileBytes(const std::string& Folder)
{
    uint64_t Sum = 0;
    for (const std::string& N : ListFolder(Folder))
        if (N.rfind("tile_", 0) == 0 && N.size() > 4 && N.compare(N.size() - 4, 4, ".sbr") == 0)
        {
            struct stat St;
            if (::stat((Folder + "/" + N).c_str(), &St) == 0) Sum += uint64_t(St.st_size);
        }
    return Sum;
}

// Runs this test binary again as a child process doing Mode (TileStoreChild.Run below); its
// exit status (0: every check passed).
// Starts this test binary again as a child process doing Mode (TileStoreChild.Run below);
// EnvKeep holds its environment entry until it has started.
pid_t StartChild(const std::string& Mode, const std::string& Folder, int Job, std::string* EnvKeep)
{
    *EnvKeep = "SABRE_TILE_STORE_CHILD=" + Mode + ":" + std::to_string(Job) + ":" + Folder;
    std::vector<char*> Envp;
    for (char** E = environ; *E; ++E) Envp.push_back(*E);
    Envp.push_back(const_cast<char*>(EnvKeep->c_str()));
    Envp.push_back(nullptr);
    char Filter[] = "--gtest_filter=TileStoreChild.Run";
    char Self[] = "/proc/self/exe";
    char* Argv[] = {Self, Filter, nullptr};
    pid_t Pid = -1;
    if (posix_spawn(&Pid, "/proc/self/exe", nullptr, nullptr, Argv, Envp.data()) != 0) return -1;
    return Pid;
}

// Runs this test binary again as a child process doing Mode (TileStoreChild.Run below); its
// exit status (0: every check passed).
int RunChild(const std::string& Mode, const std::string& Folder, int Job)
{
    std::string Env;
    const pid_t Pid = StartChild(Mode, Folder, Job, &Env);
    int Status = 0;
    if (Pid <= 0 || ::waitpid(Pid, &Status, 0) != Pid) return -1;
    return WIFEXITED(Status) ? WEXITSTATUS(Status) : 128 + WTERMSIG(Status);
}

constexpr int kJobTiles = 6; // tiles per writer job

TileCoord JobTile(int Job, int I) { return TileCoord{int64_t(I) - 3, int64_t(Job % 2), int64_t(Job) * 1000 - 7}; }

} // namespace

TEST(TileManifest, RoundTripsAnyBytes)
{
    StoreManifest M = TestManifest();
    static const char kBytes[] = "a\\b\nc\r\x01\x7f\xff: \\x41"; // control bytes, 0x7f, 0xff, backslashes
    M.Parameters = std::string(kBytes, sizeof(kBytes) - 1);
    M.Generator = "gen with spaces \t tab";
    M.VoxelSize = 0.1;
    const std::string Text = sbr::EncodeManifest(M);
    StoreManifest P;
    std::string Why;
    ASSERT_EQ(sbr::ParseManifest(Text, &P, &Why), SBR_OK) << Why;
    EXPECT_EQ(P.Generator, M.Generator);
    EXPECT_EQ(P.Parameters, M.Parameters);
    EXPECT_EQ(P.TileLog2, M.TileLog2);
    EXPECT_EQ(P.VoxelSize, M.VoxelSize);
    EXPECT_EQ(P.Channels, M.Channels);
    EXPECT_EQ(P.FormatVersion, M.FormatVersion);
    EXPECT_EQ(sbr::EncodeManifest(P), Text);
    // Every truncation and every single-bit flip is refused as corrupt.
    for (size_t L = 0; L < Text.size(); ++L)
        EXPECT_EQ(sbr::ParseManifest(Text.substr(0, L), &P, &Why), SBR_ERROR_CORRUPT) << L;
    for (size_t I = 0; I < Text.size(); ++I)
        for (int B = 0; B < 8; ++B)
        {
            std::string F = Text;
            F[I] = char(uint8_t(F[I]) ^ (1u << B));
            EXPECT_EQ(sbr::ParseManifest(F, &P, &Why), SBR_ERROR_CORRUPT) << I << " bit " << B;
        }
}

TEST(TileStore, RoundTripVoxelForVoxel)
{
    const std::string D = FreshFolder("roundtrip") + "/nested/store"; // Create makes parents too
    std::unique_ptr<TileStore> S;
    ASSERT_EQ(TileStore::Open(D, TestManifest(), true, &S), SBR_OK) << SBR_GetLastError();
    EXPECT_TRUE(Exists(D + "/" + TileStore::kManifestName));
    const TileCoord Tiles[] = {{0, 0, 0}, {-1, 0, 5}, {int64_t(1) << 40, 2, -(int64_t(1) << 40)}};
    for (const TileCoord& T : Tiles)
    {
        EXPECT_FALSE(S->Contains(T));
        sbr_svo* Missing = reinterpret_cast<sbr_svo*>(1);
        std::string Why;
        EXPECT_EQ(S->Read(T, &Missing, &Why), TileReadStatus::kMissing);
        EXPECT_EQ(Missing, nullptr);
        if (Missing) SBR_DestroyScene(Missing);
        const DenseTile Ref = MakeDense(T);
        Scene Orig(SceneOf(Ref));
        ASSERT_EQ(S->Write(T, Orig.S), SBR_OK) << SBR_GetLastError();
        EXPECT_TRUE(S->Contains(T));
    }
    EXPECT_EQ(S->StoreBytes(), TileFileBytes(D));
    EXPECT_GT(S->StoreBytes(), 0u);
    // A second handle (a reopened world) reads every tile back.
    std::unique_ptr<TileStore> R;
    ASSERT_EQ(TileStore::Open(D, TestManifest(), false, &R), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(R->StoreBytes(), TileFileBytes(D));
    for (const TileCoord& T : Tiles)
    {
        const DenseTile Ref = MakeDense(T);
        Scene Orig(SceneOf(Ref));
        sbr_svo* Got = nullptr;
        std::string Why;
        ASSERT_EQ(R->Read(T, &Got, &Why), TileReadStatus::kLoaded) << Why;
        Scene G(Got);
        ExpectSameVoxels(G.S, Orig.S, Ref);
    }
    EXPECT_EQ(R->CorruptTiles(), 0u);
    // Overwriting a tile replaces it (the newer content reads back) and keeps StoreBytes exact.
    const DenseTile Other = MakeDense(TileCoord{9, 9, 9});
    Scene O(SceneOf(Other));
    ASSERT_EQ(R->Write(Tiles[0], O.S), SBR_OK);
    EXPECT_EQ(R->StoreBytes(), TileFileBytes(D));
    sbr_svo* Got = nullptr;
    std::string Why;
    ASSERT_EQ(R->Read(Tiles[0], &Got, &Why), TileReadStatus::kLoaded) << Why;
    Scene G(Got);
    ExpectSameVoxels(G.S, O.S, Other);
    // Only the manifest and the tiles are in the folder: no temporaries left behind.
    EXPECT_EQ(ListFolder(D).size(), 1u + 3u);
}

TEST(TileStore, MismatchedManifestRefusedNamingTheField)
{
    const std::string D = FreshFolder("mismatch");
    std::unique_ptr<TileStore> S;
    ASSERT_EQ(TileStore::Open(D, TestManifest(), true, &S), SBR_OK) << SBR_GetLastError();
    S.reset();
    const std::vector<uint8_t> Manifest = FileBytes(D + "/" + TileStore::kManifestName);
    struct Change
    {
        const char* Field;
        void (*Apply)(StoreManifest&);
    } Changes[] = {
        {"generator", [](StoreManifest& M) { M.Generator = "w8_terrain"; }},
        {"parameters", [](StoreManifest& M) { M.Parameters = "amplitude=8 seed=3"; }},
        {"tile_log2", [](StoreManifest& M) { M.TileLog2 = kT + 1; }},
        {"voxel_size", [](StoreManifest& M) { M.VoxelSize = 0.5; }},
        {"channels", [](StoreManifest& M) { M.Channels = "colour"; }},
    };
    for (const Change& C : Changes)
        for (bool Create : {false, true})
        {
            StoreManifest M = TestManifest();
            C.Apply(M);
            std::unique_ptr<TileStore> T;
            EXPECT_EQ(TileStore::Open(D, M, Create, &T), SBR_ERROR_INVALID_ARGUMENT) << C.Field;
            EXPECT_EQ(T, nullptr);
            EXPECT_NE(std::strstr(SBR_GetLastError(), C.Field), nullptr) << SBR_GetLastError();
        }
    // The refusals changed nothing; the right manifest still opens.
    EXPECT_EQ(FileBytes(D + "/" + TileStore::kManifestName), Manifest);
    ASSERT_EQ(TileStore::Open(D, TestManifest(), false, &S), SBR_OK) << SBR_GetLastError();
    // FormatVersion 0 means this library's version.
    StoreManifest Zero = TestManifest();
    Zero.FormatVersion = 0;
    EXPECT_EQ(TileStore::Open(D, Zero, false, &S), SBR_OK) << SBR_GetLastError();

    // A damaged manifest is corrupt; a newer format version unsupported; no manifest is not a store.
    std::vector<uint8_t> Bad = Manifest;
    Bad[Bad.size() / 2] ^= 0x20;
    PutFile(D + "/" + TileStore::kManifestName, Bad);
    EXPECT_EQ(TileStore::Open(D, TestManifest(), true, &S), SBR_ERROR_CORRUPT);
    EXPECT_EQ(FileBytes(D + "/" + TileStore::kManifestName), Bad); // never rewritten
    StoreManifest Newer = TestManifest();
    Newer.FormatVersion = SBR_SCENE_FILE_VERSION + 1;
    const std::string NewerText = sbr::EncodeManifest(Newer);
    PutFile(D + "/" + TileStore::kManifestName, std::vector<uint8_t>(NewerText.begin(), NewerText.end()));
    EXPECT_EQ(TileStore::Open(D, TestManifest(), false, &S), SBR_ERROR_UNSUPPORTED);
    ::unlink((D + "/" + TileStore::kManifestName).c_str());
    EXPECT_EQ(TileStore::Open(D, TestManifest(), false, &S), SBR_ERROR_IO);
    EXPECT_EQ(TileStore::Open(D + "_absent", TestManifest(), false, &S), SBR_ERROR_IO);
    EXPECT_FALSE(Exists(D + "_absent"));

    // Invalid expectations.
    StoreManifest M = TestManifest();
    M.Generator.clear();
    EXPECT_EQ(TileStore::Open(D, M, true, &S), SBR_ERROR_INVALID_ARGUMENT);
    M = TestManifest();
    M.TileLog2 = 0;
    EXPECT_EQ(TileStore::Open(D, M, true, &S), SBR_ERROR_INVALID_ARGUMENT);
    M = TestManifest();
    M.VoxelSize = -1;
    EXPECT_EQ(TileStore::Open(D, M, true, &S), SBR_ERROR_INVALID_ARGUMENT);
    M = TestManifest();
    M.FormatVersion = SBR_SCENE_FILE_VERSION + 1;
    EXPECT_EQ(TileStore::Open(D, M, true, &S), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(TileStore::Open(D, TestManifest(), true, nullptr), SBR_ERROR_NULL_POINTER);
    EXPECT_EQ(TileStore::Open("", TestManifest(), true, &S), SBR_ERROR_INVALID_ARGUMENT);
    const std::string File = D + "/not_a_folder";
    PutFile(File, {1, 2, 3});
    EXPECT_EQ(TileStore::Open(File, TestManifest(), true, &S), SBR_ERROR_IO);
}

TEST(TileStore, CorruptAndTruncatedTilesAreSetAsideNeverOverwritten)
{
    const std::string D = FreshFolder("corrupt");
    std::unique_ptr<TileStore> S;
    ASSERT_EQ(TileStore::Open(D, TestManifest(), true, &S), SBR_OK) << SBR_GetLastError();
    const TileCoord T{2, 0, -3};
    const std::string Path = D + "/" + TileStore::TileFileName(T);
    const DenseTile Ref = MakeDense(T);
    Scene Orig(SceneOf(Ref));
    ASSERT_EQ(S->Write(T, Orig.S), SBR_OK);
    const std::vector<uint8_t> Good = FileBytes(Path);
    ASSERT_GT(Good.size(), 300u);

    // Damaged copies: a flipped byte in the middle (a section checksum), a truncation, an empty
    // file, a flipped header byte, and a valid scene of the wrong depth and of the wrong voxel size.
    std::vector<std::vector<uint8_t>> Damaged;
    std::vector<uint8_t> B = Good;
    B[Good.size() / 2] ^= 0x10;
    Damaged.push_back(B);
    Damaged.push_back(std::vector<uint8_t>(Good.begin(), Good.begin() + long(Good.size() / 2)));
    Damaged.push_back({});
    B = Good;
    B[20] ^= 1;
    Damaged.push_back(B);
    {
        Scene Deep(SceneOf(Ref, kT + 1));
        size_t Size = 0;
        ASSERT_EQ(SBR_SaveSceneToMemory(Deep.S, nullptr, 0, &Size), SBR_OK);
        B.assign(Size, 0);
        ASSERT_EQ(SBR_SaveSceneToMemory(Deep.S, B.data(), Size, &Size), SBR_OK);
        Damaged.push_back(B);
        Scene Half(SceneOf(Ref, kT, 0.5));
        ASSERT_EQ(SBR_SaveSceneToMemory(Half.S, nullptr, 0, &Size), SBR_OK);
        B.assign(Size, 0);
        ASSERT_EQ(SBR_SaveSceneToMemory(Half.S, B.data(), Size, &Size), SBR_OK);
        Damaged.push_back(B);
    }
    for (size_t K = 0; K < Damaged.size(); ++K)
    {
        PutFile(Path, Damaged[K]);
        sbr_svo* Got = reinterpret_cast<sbr_svo*>(1);
        std::string Why;
        EXPECT_EQ(S->Read(T, &Got, &Why), TileReadStatus::kCorrupt) << K;
        EXPECT_EQ(Got, nullptr);
        const std::string Aside = Path + ".corrupt-" + std::to_string(K + 1);
        EXPECT_NE(Why.find(Aside), std::string::npos) << Why;
        // Renamed, not deleted: the bytes are all there under the new name; earlier ones kept.
        EXPECT_FALSE(Exists(Path));
        EXPECT_EQ(FileBytes(Aside), Damaged[K]) << K;
        for (size_t J = 0; J < K; ++J) EXPECT_EQ(FileBytes(Path + ".corrupt-" + std::to_string(J + 1)), Damaged[J]);
        EXPECT_EQ(S->CorruptTiles(), K + 1);
        EXPECT_FALSE(S->Contains(T));
        EXPECT_EQ(S->Read(T, &Got, &Why), TileReadStatus::kMissing);
    }
    // The aside files do not count as tiles; a fresh write of the tile works and reads back.
    EXPECT_EQ(S->StoreBytes(), 0u);
    ASSERT_EQ(S->Write(T, Orig.S), SBR_OK);
    EXPECT_EQ(S->StoreBytes(), Good.size());
    sbr_svo* Got = nullptr;
    std::string Why;
    ASSERT_EQ(S->Read(T, &Got, &Why), TileReadStatus::kLoaded) << Why;
    Scene G(Got);
    ExpectSameVoxels(G.S, Orig.S, Ref);
    std::unique_ptr<TileStore> R;
    ASSERT_EQ(TileStore::Open(D, TestManifest(), false, &R), SBR_OK);
    EXPECT_EQ(R->StoreBytes(), Good.size()); // aside files are not tiles
    EXPECT_EQ(R->CorruptTiles(), 0u);        // counted per handle, since Open

    // A folder in a tile's place is not a tile: it fails to read, and is left alone.
    const TileCoord Dir{7, 7, 7};
    ASSERT_EQ(::mkdir((D + "/" + TileStore::TileFileName(Dir)).c_str(), 0777), 0);
    EXPECT_EQ(R->Read(Dir, &Got, &Why), TileReadStatus::kFailed);
    EXPECT_EQ(R->Read(Dir, nullptr, &Why), TileReadStatus::kFailed);
    EXPECT_NE(R->Write(Dir, Orig.S), SBR_OK);
    ::rmdir((D + "/" + TileStore::TileFileName(Dir)).c_str());
}

TEST(TileStore, FailedWriteLeavesTheOldFileIntact)
{
    const std::string D = FreshFolder("failed_write");
    std::unique_ptr<TileStore> S;
    ASSERT_EQ(TileStore::Open(D, TestManifest(), true, &S), SBR_OK) << SBR_GetLastError();
    const TileCoord T{1, 0, 1}, U{1, 0, 2};
    const std::string Path = D + "/" + TileStore::TileFileName(T);
    Scene A(SceneOf(MakeDense(T))), B(SceneOf(MakeDense(TileCoord{5, 0, 5})));
    ASSERT_EQ(S->Write(T, A.S), SBR_OK);
    const std::vector<uint8_t> Old = FileBytes(Path);
    const uint64_t Bytes = S->StoreBytes();

    // Injected faults: nothing written, the error passed through, other tiles unaffected.
    std::atomic<int> Calls{0};
    S->SetWriteFault([&](TileCoord C) {
        ++Calls;
        return C.Z == 1 ? SBR_ERROR_IO : SBR_OK;
    });
    EXPECT_EQ(S->Write(T, B.S), SBR_ERROR_IO);
    EXPECT_NE(std::strstr(SBR_GetLastError(), "injected"), nullptr) << SBR_GetLastError();
    EXPECT_EQ(FileBytes(Path), Old);
    EXPECT_EQ(S->StoreBytes(), Bytes);
    EXPECT_EQ(S->Write(U, B.S), SBR_OK);
    EXPECT_EQ(Calls.load(), 2);
    S->SetWriteFault(nullptr);

    // Bad scenes are refused before anything is written.
    Scene Deep(SceneOf(MakeDense(T), kT + 1)), Half(SceneOf(MakeDense(T), kT, 0.5));
    EXPECT_EQ(S->Write(T, Deep.S), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(S->Write(T, Half.S), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(S->Write(T, nullptr), SBR_ERROR_NULL_POINTER);
    EXPECT_EQ(FileBytes(Path), Old);

    // A real failure: a child process with a file-size limit below the new tile's size (EFBIG,
    // as on a full disk) overwrites the tile with a larger scene and must fail.
    EXPECT_EQ(RunChild("efbig", D, 0), 0);
    EXPECT_EQ(FileBytes(Path), Old);
    sbr_svo* Got = nullptr;
    std::string Why;
    ASSERT_EQ(S->Read(T, &Got, &Why), TileReadStatus::kLoaded) << Why;
    Scene G(Got);
    ExpectSameVoxels(G.S, A.S, MakeDense(T));
    // Nothing but the manifest and the two tiles: the failed writes left no temporaries.
    EXPECT_EQ(ListFolder(D).size(), 3u);
}

TEST(TileStore, ProcessesAndThreadsWriteDisjointTilesIntoOneStore)
{
    // Four processes race to create the store (none exists yet) and each writes its own tiles.
    const std::string D = FreshFolder("processes");
    std::string Envs[4];
    pid_t Pids[4];
    for (int J = 0; J < 4; ++J) Pids[J] = StartChild("write", D, J, &Envs[J]);
    for (int J = 0; J < 4; ++J)
    {
        ASSERT_GT(Pids[J], 0);
        int Status = 0;
        ASSERT_EQ(::waitpid(Pids[J], &Status, 0), Pids[J]);
        EXPECT_TRUE(WIFEXITED(Status) && WEXITSTATUS(Status) == 0) << "job " << J << " status " << Status;
    }
    std::unique_ptr<TileStore> S;
    ASSERT_EQ(TileStore::Open(D, TestManifest(), false, &S), SBR_OK) << SBR_GetLastError();
    for (int J = 0; J < 4; ++J)
        for (int I = 0; I < kJobTiles; ++I)
        {
            const TileCoord T = JobTile(J, I);
            const DenseTile Ref = MakeDense(T);
            Scene Orig(SceneOf(Ref));
            sbr_svo* Got = nullptr;
            std::string Why;
            ASSERT_EQ(S->Read(T, &Got, &Why), TileReadStatus::kLoaded) << Why;
            Scene G(Got);
            ExpectSameVoxels(G.S, Orig.S, Ref);
        }
    EXPECT_EQ(ListFolder(D).size(), 1u + 4u * kJobTiles);
    EXPECT_EQ(S->StoreBytes(), TileFileBytes(D));

    // Threads of one process: distinct tiles written concurrently through one handle.
    std::vector<std::thread> Threads;
    std::atomic<int> Failed{0};
    for (int K = 0; K < 4; ++K)
        Threads.emplace_back([&, K] {
            for (int I = 0; I < 3; ++I)
            {
                const TileCoord T{100 + K, 0, I};
                Scene Sc(SceneOf(MakeDense(T)));
                if (S->Write(T, Sc.S) != SBR_OK) ++Failed;
            }
        });
    for (std::thread& Th : Threads) Th.join();
    EXPECT_EQ(Failed.load(), 0);
    EXPECT_EQ(S->StoreBytes(), TileFileBytes(D));

    // Threads racing to create a store with different manifests: one manifest wins, every
    // handle that opened agrees with it, the rest are refused.
    const std::string E = FreshFolder("race");
    std::vector<std::unique_ptr<TileStore>> Handles(8);
    std::vector<sbr_result> Results(8);
    Threads.clear();
    for (int K = 0; K < 8; ++K)
        Threads.emplace_back([&, K] {
            StoreManifest M = TestManifest();
            M.Parameters = "variant " + std::to_string(K % 2);
            Results[size_t(K)] = TileStore::Open(E, M, true, &Handles[size_t(K)]);
        });
    for (std::thread& Th : Threads) Th.join();
    StoreManifest Won;
    std::string Why;
    const std::vector<uint8_t> Text = FileBytes(E + "/" + TileStore::kManifestName);
    ASSERT_EQ(sbr::ParseManifest(std::string(Text.begin(), Text.end()), &Won, &Why), SBR_OK) << Why;
    for (int K = 0; K < 8; ++K)
    {
        const bool Same = Won.Parameters == "variant " + std::to_string(K % 2);
        EXPECT_EQ(Results[size_t(K)], Same ? SBR_OK : SBR_ERROR_INVALID_ARGUMENT) << K;
    }
    EXPECT_EQ(ListFolder(E).size(), 1u); // the manifest alone: no private files left
}

// The child processes of the tests above (run only when SABRE_TILE_STORE_CHILD is set; the
// exit status, through the test's pass or fail, is what the parent checks).
TEST(TileStoreChild, Run)
{
    const char* Env = std::getenv("SABRE_TILE_STORE_CHILD");
    if (!Env) GTEST_SKIP() << "run by the tests above as a child process";
    std::string Mode, Folder;
    int Job = 0;
    {
        const std::string E = Env;
        const size_t A = E.find(':'), B = E.find(':', A + 1);
        Mode = E.substr(0, A);
        Job = std::atoi(E.substr(A + 1, B - A - 1).c_str());
        Folder = E.substr(B + 1);
    }
    if (Mode == "write")
    {
        std::unique_ptr<TileStore> S;
        ASSERT_EQ(TileStore::Open(Folder, TestManifest(), true, &S), SBR_OK) << SBR_GetLastError();
        for (int I = 0; I < kJobTiles; ++I)
        {
            Scene Sc(SceneOf(MakeDense(JobTile(Job, I))));
            ASSERT_EQ(S->Write(JobTile(Job, I), Sc.S), SBR_OK) << SBR_GetLastError();
        }
    }
    else if (Mode == "efbig")
    {
        std::unique_ptr<TileStore> S;
        ASSERT_EQ(TileStore::Open(Folder, TestManifest(), false, &S), SBR_OK) << SBR_GetLastError();
        // A larger scene (every voxel full of distinct colours) than the tile on disk.
        DenseTile Full;
        for (size_t I = 0; I < Full.Occ.size(); ++I)
        {
            Full.Occ[I] = 1;
            Full.Colour[I] = 0xFF000000u | uint32_t(I * 2654435761u >> 8);
            Full.Normal[I] = SBR_PackNormal(sbrv3{0, 1, 0});
        }
        Scene Big(SceneOf(Full));
        size_t Size = 0;
        ASSERT_EQ(SBR_SaveSceneToMemory(Big.S, nullptr, 0, &Size), SBR_OK);
        ::signal(SIGXFSZ, SIG_IGN);
        struct rlimit L;
        L.rlim_cur = L.rlim_max = rlim_t(Size / 2);
        ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &L), 0);
        EXPECT_EQ(S->Write(TileCoord{1, 0, 1}, Big.S), SBR_ERROR_IO);
        EXPECT_NE(std::strstr(SBR_GetLastError(), "tile (1, 0, 1)"), nullptr) << SBR_GetLastError();
    }
    else
        FAIL() << "unknown child mode " << Mode;
}

TEST(TileStore, StoreInfoCountsWhatTheFolderHolds)
{
    const std::string D = FreshFolder("info");
    sbr_world_store_info Info{};
    EXPECT_EQ(SBR_GetWorldStoreInfo(D.c_str(), 0, 1, &Info), SBR_ERROR_IO); // no folder
    StoreManifest M = TestManifest();
    M.Parameters = std::string(2000, 'p'); // longer than the info's field
    std::unique_ptr<TileStore> S;
    ASSERT_EQ(TileStore::Open(D, M, true, &S), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_GetWorldStoreInfo(D.c_str(), 1, 2, &Info), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(Info.Tiles, 0u);
    EXPECT_STREQ(Info.Generator, "test_hills");
    EXPECT_STREQ(Info.Channels, "colour,normal");
    EXPECT_EQ(Info.Truncated, 1u);
    EXPECT_EQ(std::string(Info.Parameters), std::string(sizeof Info.Parameters - 1, 'p'));
    EXPECT_EQ(Info.TileLog2, kT);
    EXPECT_EQ(Info.VoxelSize, 1.0);
    EXPECT_EQ(Info.FormatVersion, uint32_t(SBR_SCENE_FILE_VERSION));

    const TileCoord Tiles[] = {{-4, 0, 7}, {2, 1, -9}, {0, 0, 0}, {5, 0, 1}};
    for (const TileCoord& T : Tiles)
    {
        Scene Sc(SceneOf(MakeDense(T)));
        ASSERT_EQ(S->Write(T, Sc.S), SBR_OK);
    }
    // One tile damaged in place (not yet read), one set aside by a read, and a foreign file.
    const std::string Damaged = D + "/" + TileStore::TileFileName(Tiles[2]);
    std::vector<uint8_t> B = FileBytes(Damaged);
    B[B.size() / 2] ^= 0x40;
    PutFile(Damaged, B);
    PutFile(D + "/" + TileStore::TileFileName(Tiles[3]), {1, 2, 3});
    sbr_svo* Got = nullptr;
    std::string Why;
    ASSERT_EQ(S->Read(Tiles[3], &Got, &Why), TileReadStatus::kCorrupt);
    PutFile(D + "/notes.txt", {'h', 'i'});
    const std::vector<std::string> Before = ListFolder(D);
    for (uint32_t Verify : {0u, 1u})
    {
        ASSERT_EQ(SBR_GetWorldStoreInfo(D.c_str(), Verify, 0, &Info), SBR_OK) << SBR_GetLastError();
        EXPECT_EQ(Info.Tiles, 3u);
        EXPECT_EQ(Info.TileBytes, TileFileBytes(D));
        EXPECT_EQ(Info.TileMin.X, -4);
        EXPECT_EQ(Info.TileMin.Y, 0);
        EXPECT_EQ(Info.TileMin.Z, -9);
        EXPECT_EQ(Info.TileMax.X, 2);
        EXPECT_EQ(Info.TileMax.Y, 1);
        EXPECT_EQ(Info.TileMax.Z, 7);
        EXPECT_EQ(Info.CorruptFiles, 1u);
        EXPECT_EQ(Info.OtherFiles, 1u);
        EXPECT_EQ(Info.BadTiles, Verify ? 1u : 0u);
    }
    EXPECT_EQ(ListFolder(D), Before); // looking changed nothing
    EXPECT_EQ(FileBytes(Damaged), B);
    ::unlink((D + "/" + TileStore::kManifestName).c_str());
    EXPECT_EQ(SBR_GetWorldStoreInfo(D.c_str(), 0, 1, &Info), SBR_ERROR_IO);
    EXPECT_EQ(SBR_GetWorldStoreInfo(nullptr, 0, 1, &Info), SBR_ERROR_NULL_POINTER);
    EXPECT_EQ(SBR_GetWorldStoreInfo(D.c_str(), 0, 1, nullptr), SBR_ERROR_NULL_POINTER);
}
