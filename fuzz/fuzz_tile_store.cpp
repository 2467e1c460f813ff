// libFuzzer target for the world's tile store (src/world/tile_store.h) and its palette file. The first input byte picks
// what the rest is:
//   0: manifest text (sbr::ParseManifest): refused as corrupt with a reason, or parsed, and then
//      the text is exactly what EncodeManifest writes for what it parsed (the encoding is canonical;
//      its channel table too, ParseChannelsText: forged tables are refused, the seed
//      manifest_channels holds user channels);
//   1: a stored tile file, read by TileStore::Read: loaded as a valid scene of the store's depth,
//      or refused as corrupt and set aside with its bytes intact (never left in place, never
//      altered); nothing else;
//   2: a manifest file in a store folder, opened by TileStore::Open: opens only when it parses to
//      the expected manifest, otherwise refused with a message and left unchanged;
//   3: a palette file in a store folder, read by TileStore::ReadPalette: entries that all pass
//      SBR_SetPalette's checks and come back unchanged through WritePalette and ReadPalette, or
//      refused as corrupt with a message; the file is never changed by the read.
// Nothing may crash, leak or read out of bounds.
#include <sabre/sabre.h>

#include "world/tile_store.h"

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include <sys/stat.h>
#include <unistd.h>

namespace {

sbr::StoreManifest Expected()
{
    sbr::StoreManifest M;
    M.Generator = "fuzz";
    M.Parameters = "p=1";
    M.TileLog2 = 4;
    M.VoxelSize = 1.0;
    M.Channels = "colour,normal";
    M.FormatVersion = SBR_SCENE_FILE_VERSION;
    return M;
}

std::string& FolderName()
{
    static std::string F;
    return F;
}

void RemoveFolder() { std::filesystem::remove_all(FolderName()); }

// One private folder per process, made once and removed at exit.
const std::string& Folder()
{
    if (FolderName().empty())
    {
        char T[] = "/tmp/sabre_fuzz_tile_store_XXXXXX";
        if (!::mkdtemp(T)) std::abort();
        FolderName() = T;
        std::atexit(RemoveFolder);
    }
    return FolderName();
}

void PutFile(const std::string& Path, const uint8_t* Data, size_t Size)
{
    std::FILE* F = std::fopen(Path.c_str(), "wb");
    if (!F) std::abort();
    if (Size && std::fwrite(Data, 1, Size, F) != Size) std::abort();
    std::fclose(F);
}

std::vector<uint8_t> FileBytes(const std::string& Path)
{
    std::ifstream F(Path, std::ios::binary);
    return std::vector<uint8_t>(std::istreambuf_iterator<char>(F), std::istreambuf_iterator<char>());
}

void Manifest(const uint8_t* Data, size_t Size)
{
    const std::string Text(reinterpret_cast<const char*>(Data), Size);
    sbr::StoreManifest M;
    std::string Why;
    const sbr_result R = sbr::ParseManifest(Text, &M, &Why);
    if (R != SBR_OK)
    {
        if (R != SBR_ERROR_CORRUPT || Why.empty()) std::abort();
        return;
    }
    if (sbr::EncodeManifest(M) != Text) std::abort();
}

void Tile(const uint8_t* Data, size_t Size)
{
    static std::unique_ptr<sbr::TileStore> S;
    if (!S && sbr::TileStore::Open(Folder() + "/tiles", Expected(), true, &S) != SBR_OK) std::abort();
    const sbr::TileCoord T{-2, 0, 3};
    const std::string Path = Folder() + "/tiles/" + sbr::TileStore::TileFileName(T);
    PutFile(Path, Data, Size);
    sbr_svo* Scene = nullptr;
    std::string Why;
    const uint64_t CorruptBefore = S->CorruptTiles();
    switch (S->Read(T, &Scene, &Why))
    {
    case sbr::TileReadStatus::kLoaded:
    {
        sbr_scene_info Info{};
        if (!Scene || SBR_GetSceneInfo(Scene, &Info) != SBR_OK || Info.MaxDepth != 4 || Info.VoxelSize != 1.0 ||
            SBR_ValidateScene(Scene) != SBR_OK)
            std::abort();
        SBR_DestroyScene(Scene);
        if (FileBytes(Path) != std::vector<uint8_t>(Data, Data + Size)) std::abort(); // read, not changed
        ::unlink(Path.c_str());
        return;
    }
    case sbr::TileReadStatus::kCorrupt:
    {
        if (Scene || Why.empty() || S->CorruptTiles() != CorruptBefore + 1) std::abort();
        struct stat St;
        if (::stat(Path.c_str(), &St) == 0) std::abort(); // set aside, not left in place
        const std::string Aside = Path + ".corrupt-1";
        if (FileBytes(Aside) != std::vector<uint8_t>(Data, Data + Size)) std::abort(); // bytes intact
        ::unlink(Aside.c_str());
        return;
    }
    default:
        std::abort(); // the file is there and readable: missing or failed is wrong
    }
}

void OpenManifest(const uint8_t* Data, size_t Size)
{
    const std::string Store = Folder() + "/store";
    ::mkdir(Store.c_str(), 0777);
    const std::string Path = Store + "/" + sbr::TileStore::kManifestName;
    PutFile(Path, Data, Size);
    std::unique_ptr<sbr::TileStore> S;
    const sbr_result R = sbr::TileStore::Open(Store, Expected(), true, &S);
    sbr::StoreManifest M;
    std::string Why;
    const std::string Text(reinterpret_cast<const char*>(Data), Size);
    const sbr::StoreManifest E = Expected();
    // The expected world's manifest, in this version or an older one (a store stays in its version).
    bool Same = sbr::ParseManifest(Text, &M, &Why) == SBR_OK && M.FormatVersion >= 1 && M.FormatVersion <= E.FormatVersion;
    if (Same)
    {
        sbr::StoreManifest AsNow = M;
        AsNow.FormatVersion = E.FormatVersion;
        Same = sbr::EncodeManifest(AsNow) == sbr::EncodeManifest(E);
    }
    if ((R == SBR_OK) != Same || (R == SBR_OK) != bool(S)) std::abort();
    if (R != SBR_OK && !SBR_GetLastError()[0]) std::abort();
    if (FileBytes(Path) != std::vector<uint8_t>(Data, Data + Size)) std::abort(); // never rewritten
}

void Palette(const uint8_t* Data, size_t Size)
{
    static std::unique_ptr<sbr::TileStore> S;
    if (!S && sbr::TileStore::Open(Folder() + "/palette", Expected(), true, &S) != SBR_OK) std::abort();
    const std::string Path = Folder() + "/palette/" + sbr::TileStore::kPaletteName;
    PutFile(Path, Data, Size);
    std::vector<sbr_palette_entry> E(SBR_PALETTE_SIZE);
    const sbr_result R = S->ReadPalette(E.data());
    if (FileBytes(Path) != std::vector<uint8_t>(Data, Data + Size)) std::abort(); // read, not changed
    if (R != SBR_OK)
    {
        if (R != SBR_ERROR_CORRUPT || !SBR_GetLastError()[0]) std::abort();
        return;
    }
    sbr_empty_scene_desc D{};
    D.MaxDepth = 1;
    sbr_svo* Empty = nullptr;
    if (SBR_CreateEmptyScene(&D, &Empty) != SBR_OK) std::abort();
    const sbr_result Set = SBR_SetPalette(Empty, 0, SBR_PALETTE_SIZE, E.data());
    SBR_DestroyScene(Empty);
    if (Set != SBR_OK) std::abort(); // every entry as SBR_SetPalette checks it
    std::vector<sbr_palette_entry> Back(SBR_PALETTE_SIZE);
    if (S->WritePalette(E.data()) != SBR_OK || S->ReadPalette(Back.data()) != SBR_OK ||
        std::memcmp(Back.data(), E.data(), sizeof(sbr_palette_entry) * SBR_PALETTE_SIZE) != 0)
        std::abort();
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* Data, size_t Size)
{
    if (Size == 0) return 0;
    const uint8_t Mode = Data[0] % 4;
    if (Mode == 0) Manifest(Data + 1, Size - 1);
    if (Mode == 1) Tile(Data + 1, Size - 1);
    if (Mode == 2) OpenManifest(Data + 1, Size - 1);
    if (Mode == 3) Palette(Data + 1, Size - 1);
    return 0;
}
