// The tile store (tile_store.h): one scene file per full-resolution tile in a folder, bound to its
// world by a manifest (tile_manifest.cpp). Tiles are written by SBR_SaveScene (temporary file,
// fsync, rename: the previous file survives any failure) and read back through the scene file's
// checks; a file that fails them is moved aside by a hard link under a new name and the removal
// of the old name, so it is never overwritten, never deleted, and a concurrent writer's fresh
// file is never mistaken for it (the set-aside compares inodes).
#include "world/tile_store.h"

#include "core/error.h"
#include "core/scene.h"
#include "io/io_internal.h"

#include <cerrno>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

#include <dirent.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace sbr {

namespace {

void SyncFolder(const std::string& Folder)
{
    int D = ::open(Folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (D < 0) return;
    ::fsync(D);
    ::close(D);
}

// mkdir -p: every missing folder of Path.
sbr_result MakeFolders(const char* Fn, const std::string& Path)
{
    for (size_t I = 1; I <= Path.size(); ++I)
    {
        if (I < Path.size() && Path[I] != '/') continue;
        const std::string Part = Path.substr(0, I);
        if (::mkdir(Part.c_str(), 0777) != 0 && errno != EEXIST)
            return Fail(SBR_ERROR_IO, "%s: cannot create the folder %s: %s", Fn, Part.c_str(), std::strerror(errno));
    }
    struct stat St;
    if (::stat(Path.c_str(), &St) != 0 || !S_ISDIR(St.st_mode))
        return Fail(SBR_ERROR_IO, "%s: %s is not a folder", Fn, Path.c_str());
    return SBR_OK;
}

// A whole small file (the manifest) into Text.
sbr_result ReadWhole(const char* Fn, const std::string& Path, std::string* Text)
{
    io::InputFile F;
    if (sbr_result R = F.Open(Fn, Path.c_str())) return R;
    if (F.Size() > (uint64_t(1) << 20)) return Fail(SBR_ERROR_CORRUPT, "%s: %s is larger than 1 MiB", Fn, Path.c_str());
    Text->assign(size_t(F.Size()), '\0');
    return F.Read(&(*Text)[0], Text->size());
}

// Writes the manifest unless one exists: the text goes to a private file through the atomic
// writer, which is then hard-linked to the manifest's name (a link never replaces a file, so the
// first process to get there wins and every other one checks against its manifest).
sbr_result CreateManifestOnce(const char* Fn, const std::string& Folder, const std::string& Path,
                              const std::string& Text)
{
    static std::atomic<uint64_t> Counter{0};
    const std::string Private = Folder + "/.manifest-" + std::to_string(uint64_t(::getpid())) + "-" +
                                std::to_string(Counter.fetch_add(1));
    io::AtomicFile F;
    if (sbr_result R = F.Open(Fn, Private.c_str())) return R;
    if (sbr_result R = F.Write(Text.data(), Text.size())) return R;
    if (sbr_result R = F.Commit(true)) return R;
    const int L = ::link(Private.c_str(), Path.c_str());
    const int Err = errno;
    if (L != 0 && Err != EEXIST && ::access(Path.c_str(), F_OK) != 0)
    {
        // No hard links here (some file systems): a rename, unless a manifest appeared meanwhile.
        if (::rename(Private.c_str(), Path.c_str()) != 0)
        {
            const int E2 = errno;
            ::unlink(Private.c_str());
            return Fail(SBR_ERROR_IO, "%s: cannot create %s: %s", Fn, Path.c_str(), std::strerror(E2));
        }
    }
    ::unlink(Private.c_str());
    SyncFolder(Folder);
    return SBR_OK;
}

sbr_result CheckExpected(const char* Fn, const StoreManifest& E)
{
    if (E.Generator.empty()) return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: the manifest names no generator", Fn);
    if (E.TileLog2 < 1 || E.TileLog2 > SBR_MAX_DEPTH)
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: tile_log2 %u is outside 1..%d", Fn, E.TileLog2, SBR_MAX_DEPTH);
    if (!std::isfinite(E.VoxelSize) || !(E.VoxelSize > 0))
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: voxel_size %g is not finite and positive", Fn, E.VoxelSize);
    if (E.FormatVersion != SBR_SCENE_FILE_VERSION)
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: format_version %u: this library writes version %d", Fn,
                    E.FormatVersion, SBR_SCENE_FILE_VERSION);
    return SBR_OK;
}

// The first field where the store's manifest S differs from the expected E, as an error.
sbr_result CompareManifests(const char* Fn, const std::string& Folder, const StoreManifest& S, const StoreManifest& E)
{
    const auto Text = [&](const char* Field, const std::string& A, const std::string& B) {
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: the store %s was made with %s \"%.200s\", the world asks for \"%.200s\"",
                    Fn, Folder.c_str(), Field, A.c_str(), B.c_str());
    };
    if (S.Generator != E.Generator) return Text("generator", S.Generator, E.Generator);
    if (S.Parameters != E.Parameters) return Text("parameters", S.Parameters, E.Parameters);
    if (S.TileLog2 != E.TileLog2)
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: the store %s was made with tile_log2 %u, the world asks for %u", Fn,
                    Folder.c_str(), S.TileLog2, E.TileLog2);
    if (!(S.VoxelSize == E.VoxelSize))
        return Fail(SBR_ERROR_INVALID_ARGUMENT,
                    "%s: the store %s was made with voxel_size %.17g, the world asks for %.17g", Fn, Folder.c_str(),
                    S.VoxelSize, E.VoxelSize);
    if (S.Channels != E.Channels) return Text("channels", S.Channels, E.Channels);
    // An older version's store stays in its version (its tiles are written in it), so the worlds of
    // an older library keep reading it.
    if (S.FormatVersion == 0 || S.FormatVersion > E.FormatVersion)
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: the store %s was made with format_version %u, the world asks for %u",
                    Fn, Folder.c_str(), S.FormatVersion, E.FormatVersion);
    return SBR_OK;
}

void Subtract(std::atomic<uint64_t>& Counter, uint64_t Bytes)
{
    uint64_t Old = Counter.load();
    while (!Counter.compare_exchange_weak(Old, Old > Bytes ? Old - Bytes : 0)) {}
}

} // namespace

sbr_result TileStore::Open(const std::string& Folder, const StoreManifest& Expected, bool Create,
                           std::unique_ptr<TileStore>* Out)
{
    const char* Fn = "TileStore::Open";
    return Guard(Fn, [&]() -> sbr_result {
        if (!Out) return Fail(SBR_ERROR_NULL_POINTER, "%s: Out is NULL", Fn);
        Out->reset();
        StoreManifest E = Expected;
        if (E.FormatVersion == 0) E.FormatVersion = SBR_SCENE_FILE_VERSION;
        if (sbr_result R = CheckExpected(Fn, E)) return R;
        if (Folder.empty()) return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: the store folder is empty", Fn);
        struct stat St;
        if (::stat(Folder.c_str(), &St) != 0)
        {
            if (errno != ENOENT || !Create)
                return Fail(SBR_ERROR_IO, "%s: cannot open the store %s: %s", Fn, Folder.c_str(), std::strerror(errno));
            if (sbr_result R = MakeFolders(Fn, Folder)) return R;
        }
        else if (!S_ISDIR(St.st_mode))
            return Fail(SBR_ERROR_IO, "%s: the store %s is not a folder", Fn, Folder.c_str());

        const std::string ManPath = Folder + "/" + kManifestName;
        if (::stat(ManPath.c_str(), &St) != 0)
        {
            if (errno != ENOENT)
                return Fail(SBR_ERROR_IO, "%s: cannot read %s: %s", Fn, ManPath.c_str(), std::strerror(errno));
            if (!Create) return Fail(SBR_ERROR_IO, "%s: %s is not a tile store (it has no %s)", Fn, Folder.c_str(), kManifestName);
            if (sbr_result R = CreateManifestOnce(Fn, Folder, ManPath, EncodeManifest(E))) return R;
        }
        StoreManifest S;
        if (sbr_result R = ReadManifest(Fn, Folder, &S)) return R;
        if (S.FormatVersion > SBR_SCENE_FILE_VERSION)
            return Fail(SBR_ERROR_UNSUPPORTED, "%s: the store %s holds format version %u; this library reads up to %d", Fn,
                        Folder.c_str(), S.FormatVersion, SBR_SCENE_FILE_VERSION);
        if (sbr_result R = CompareManifests(Fn, Folder, S, E)) return R;

        std::unique_ptr<TileStore> T(new TileStore());
        T->Folder_ = Folder;
        T->Manifest_ = E;
        T->Manifest_.FormatVersion = S.FormatVersion;
        DIR* D = ::opendir(Folder.c_str());
        if (!D) return Fail(SBR_ERROR_IO, "%s: cannot list %s: %s", Fn, Folder.c_str(), std::strerror(errno));
        uint64_t Bytes = 0;
        TileCoord Coord;
        while (const dirent* Ent = ::readdir(D))
            if (ParseTileFileName(Ent->d_name, &Coord) && ::fstatat(::dirfd(D), Ent->d_name, &St, AT_SYMLINK_NOFOLLOW) == 0 &&
                S_ISREG(St.st_mode))
                Bytes += uint64_t(St.st_size);
        ::closedir(D);
        T->Bytes_ = Bytes;
        *Out = std::move(T);
        return SBR_OK;
    });
}

TileStore::AsideResult TileStore::SetAside(const std::string& Path, uint64_t Inode, uint64_t Bytes,
                                           std::string* AsidePath)
{
    struct stat St;
    for (uint32_t N = 1; N <= 100000; ++N)
    {
        const std::string Aside = Path + ".corrupt-" + std::to_string(N);
        if (::link(Path.c_str(), Aside.c_str()) != 0)
        {
            if (errno == EEXIST) continue;
            if (errno == ENOENT) return AsideResult::kGone;
            // No hard links here: a rename, to a name that is free.
            if (::lstat(Aside.c_str(), &St) == 0) continue;
            if (::rename(Path.c_str(), Aside.c_str()) != 0)
                return errno == ENOENT ? AsideResult::kGone : AsideResult::kError;
        }
        else if (::lstat(Aside.c_str(), &St) != 0 || uint64_t(St.st_ino) != Inode)
        {
            // The name now holds another file (a writer replaced the tile): drop the extra link.
            ::unlink(Aside.c_str());
            return AsideResult::kGone;
        }
        else if (::lstat(Path.c_str(), &St) == 0 && uint64_t(St.st_ino) == Inode)
            ::unlink(Path.c_str());
        Subtract(Bytes_, Bytes);
        Corrupt_.fetch_add(1);
        *AsidePath = Aside;
        return AsideResult::kDone;
    }
    return AsideResult::kError;
}

TileReadStatus TileStore::Read(TileCoord Tile, sbr_svo** OutScene, std::string* Error)
{
    std::string Why;
    const TileReadStatus S = ReadFile(Tile, OutScene, &Why);
    if (Error) *Error = Why;
    return S;
}

TileReadStatus TileStore::ReadFile(TileCoord Tile, sbr_svo** OutScene, std::string* Why)
{
    char Name[160];
    std::snprintf(Name, sizeof Name, "TileStore::Read: tile (%" PRId64 ", %" PRId64 ", %" PRId64 ")", Tile.X, Tile.Y,
                  Tile.Z);
    if (!OutScene)
    {
        *Why = std::string(Name) + ": OutScene is NULL";
        return TileReadStatus::kFailed;
    }
    *OutScene = nullptr;
    const std::string Path = TilePath(Tile);
    // A file replaced while it is being set aside is read again (a bounded number of times).
    for (int Attempt = 0; Attempt < 4; ++Attempt)
    {
        std::vector<uint8_t> Data;
        struct stat St;
        const int Fd = ::open(Path.c_str(), O_RDONLY | O_CLOEXEC);
        if (Fd < 0)
        {
            if (errno == ENOENT) return TileReadStatus::kMissing;
            *Why = std::string(Name) + ": cannot open " + Path + ": " + std::strerror(errno);
            return TileReadStatus::kFailed;
        }
        bool ReadOk = ::fstat(Fd, &St) == 0 && S_ISREG(St.st_mode);
        int Err = ReadOk ? 0 : EISDIR;
        try
        {
            if (ReadOk) Data.resize(size_t(St.st_size));
        }
        catch (const std::bad_alloc&)
        {
            ::close(Fd);
            *Why = std::string(Name) + ": out of memory reading " + Path;
            return TileReadStatus::kFailed;
        }
        size_t Got = 0;
        while (ReadOk && Got < Data.size())
        {
            const ssize_t N = ::read(Fd, Data.data() + Got, Data.size() - Got);
            if (N < 0 && errno == EINTR) continue;
            if (N < 0) ReadOk = false, Err = errno;
            if (N <= 0) break;
            Got += size_t(N);
        }
        ::close(Fd);
        if (!ReadOk)
        {
            *Why = std::string(Name) + ": cannot read " + Path + ": " + std::strerror(Err);
            return TileReadStatus::kFailed;
        }
        sbr_load_options Opt{};
        Opt.Threads = 1;
        sbr_svo* Scene = nullptr;
        const sbr_result R = SBR_LoadSceneFromMemory(Data.data(), Got, &Opt, &Scene);
        std::string Corrupt;
        if (R == SBR_OK)
        {
            Corrupt = Misfit(Scene, Manifest_);
            if (Corrupt.empty())
            {
                *OutScene = Scene;
                return TileReadStatus::kLoaded;
            }
            SBR_DestroyScene(Scene);
        }
        else if (R == SBR_ERROR_CORRUPT || R == SBR_ERROR_UNSUPPORTED)
            Corrupt = WithoutPrefix(SBR_GetLastError(), "SBR_LoadSceneFromMemory");
        else
        {
            *Why = std::string(Name) + ": " + WithoutPrefix(SBR_GetLastError(), "SBR_LoadSceneFromMemory");
            return TileReadStatus::kFailed;
        }
        std::string Aside;
        switch (SetAside(Path, uint64_t(St.st_ino), Got, &Aside))
        {
        case AsideResult::kDone:
            *Why = std::string(Name) + ": " + Path + " is corrupt (" + Corrupt + "); set aside as " + Aside;
            return TileReadStatus::kCorrupt;
        case AsideResult::kGone:
            continue; // replaced or removed meanwhile: read what is there now
        case AsideResult::kError:
            *Why = std::string(Name) + ": " + Path + " is corrupt (" + Corrupt + ") and cannot be set aside: " +
                   std::strerror(errno);
            return TileReadStatus::kFailed;
        }
    }
    *Why = std::string(Name) + ": " + Path + " keeps changing while it is read";
    return TileReadStatus::kFailed;
}

sbr_result TileStore::Write(TileCoord Tile, const sbr_svo* Scene)
{
    const char* Fn = "TileStore::Write";
    return Guard(Fn, [&]() -> sbr_result {
        char Name[160];
        std::snprintf(Name, sizeof Name, "%s: tile (%" PRId64 ", %" PRId64 ", %" PRId64 ")", Fn, Tile.X, Tile.Y, Tile.Z);
        std::function<sbr_result(TileCoord)> Fault;
        {
            std::lock_guard<std::mutex> Lock(FaultMutex_);
            Fault = Fault_;
        }
        if (Fault)
            if (const sbr_result R = Fault(Tile))
                return Fail(R, "%s: injected write fault (%s)", Name, SBR_ResultString(R));
        if (!Scene) return Fail(SBR_ERROR_NULL_POINTER, "%s: Scene is NULL", Name);
        sbr_scene_info Info{};
        if (const sbr_result R = SBR_GetSceneInfo(Scene, &Info))
        {
            const std::string Msg = SBR_GetLastError();
            return Fail(R, "%s: %s", Name, Msg.c_str());
        }
        const std::string Why = Misfit(Scene, Manifest_);
        if (!Why.empty()) return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: not written: %s", Name, Why.c_str());
        const std::string Path = TilePath(Tile);
        struct stat St;
        const uint64_t OldBytes = ::stat(Path.c_str(), &St) == 0 && S_ISREG(St.st_mode) ? uint64_t(St.st_size) : 0;
        sbr_save_options Opt{};
        Opt.Version = Manifest_.FormatVersion;
        if (const sbr_result R = SBR_SaveScene(Scene, Path.c_str(), &Opt))
        {
            const std::string Msg = WithoutPrefix(SBR_GetLastError(), "SBR_SaveScene");
            return Fail(R, "%s: %s", Name, Msg.c_str());
        }
        const uint64_t NewBytes = ::stat(Path.c_str(), &St) == 0 ? uint64_t(St.st_size) : 0;
        Subtract(Bytes_, OldBytes);
        Bytes_.fetch_add(NewBytes);
        return SBR_OK;
    });
}

sbr_result TileStore::ReadPalette(sbr_palette_entry* Out) const
{
    const char* Fn = "TileStore::ReadPalette";
    return Guard(Fn, [&]() -> sbr_result {
        if (!Out) return Fail(SBR_ERROR_NULL_POINTER, "%s: Out is NULL", Fn);
        const std::string Path = Folder_ + "/" + kPaletteName;
        struct stat St;
        if (::stat(Path.c_str(), &St) != 0)
        {
            if (errno != ENOENT) return Fail(SBR_ERROR_IO, "%s: cannot read %s: %s", Fn, Path.c_str(), std::strerror(errno));
            std::memcpy(Out, DefaultPalette(), sizeof(sbr_palette_entry) * SBR_PALETTE_SIZE);
            return SBR_OK;
        }
        std::string Data;
        if (sbr_result R = ReadWhole(Fn, Path, &Data))
        {
            if (R != SBR_ERROR_CORRUPT) return R;
            const std::string Why = WithoutPrefix(SBR_GetLastError(), Fn);
            return Fail(R, "%s: the store's palette %s is corrupt (%s); repair or remove it (no file: the default palette)",
                        Fn, Path.c_str(), Why.c_str());
        }
        sbr_load_options Opt{};
        Opt.Threads = 1;
        sbr_svo* Scene = nullptr;
        const sbr_result R = SBR_LoadSceneFromMemory(Data.data(), Data.size(), &Opt, &Scene);
        std::string Why;
        if (R == SBR_ERROR_CORRUPT || R == SBR_ERROR_UNSUPPORTED)
            Why = WithoutPrefix(SBR_GetLastError(), "SBR_LoadSceneFromMemory");
        else if (R)
        {
            const std::string Msg = WithoutPrefix(SBR_GetLastError(), "SBR_LoadSceneFromMemory");
            return Fail(R, "%s: %s: %s", Fn, Path.c_str(), Msg.c_str());
        }
        else if (!Scene->Blocks.empty() && OccupiedMask(Scene->Node(Scene->Root)) != 0)
            Why = "it holds voxels; a palette file holds an empty scene";
        else if (Scene->UserChannels() || Scene->HasColour || Scene->HasNormal)
            Why = "it holds channels; a palette file holds none";
        if (Why.empty()) std::memcpy(Out, PaletteOf(*Scene), sizeof(sbr_palette_entry) * SBR_PALETTE_SIZE);
        SBR_DestroyScene(Scene);
        if (!Why.empty())
            return Fail(SBR_ERROR_CORRUPT, "%s: the store's palette %s is corrupt (%s); repair or remove it (no file: the default palette)",
                        Fn, Path.c_str(), Why.c_str());
        return SBR_OK;
    });
}

sbr_result TileStore::WritePalette(const sbr_palette_entry* Entries)
{
    const char* Fn = "TileStore::WritePalette";
    return Guard(Fn, [&]() -> sbr_result {
        if (!Entries) return Fail(SBR_ERROR_NULL_POINTER, "%s: Entries is NULL", Fn);
        const std::string Path = Folder_ + "/" + kPaletteName;
        sbr_empty_scene_desc D{};
        D.MaxDepth = 1;
        D.VoxelSize = 1.0;
        sbr_svo* Scene = nullptr;
        sbr_result R = SBR_CreateEmptyScene(&D, &Scene);
        if (!R) R = SBR_SetPalette(Scene, 0, SBR_PALETTE_SIZE, Entries);
        if (!R)
        {
            sbr_save_options Opt{};
            Opt.Version = SBR_SCENE_FILE_VERSION;
            R = SBR_SaveScene(Scene, Path.c_str(), &Opt);
        }
        SBR_DestroyScene(Scene);
        if (R)
        {
            const std::string Msg = SBR_GetLastError();
            return Fail(R, "%s: %s: %s", Fn, Path.c_str(), Msg.c_str());
        }
        return SBR_OK;
    });
}

bool TileStore::Contains(TileCoord Tile) const
{
    struct stat St;
    return ::stat(TilePath(Tile).c_str(), &St) == 0 && S_ISREG(St.st_mode);
}

uint64_t TileStore::StoreBytes() const { return Bytes_.load(); }
uint64_t TileStore::CorruptTiles() const { return Corrupt_.load(); }

void TileStore::SetWriteFault(std::function<sbr_result(TileCoord)> Fault)
{
    std::lock_guard<std::mutex> Lock(FaultMutex_);
    Fault_ = std::move(Fault);
}

std::string TileStore::TileFileName(TileCoord Tile)
{
    return "tile_" + std::to_string(Tile.X) + "_" + std::to_string(Tile.Y) + "_" + std::to_string(Tile.Z) + ".sbr";
}

bool TileStore::ParseTileFileName(const char* Name, TileCoord* Out)
{
    long long X, Y, Z;
    int End = 0;
    if (std::sscanf(Name, "tile_%lld_%lld_%lld.sbr%n", &X, &Y, &Z, &End) != 3 || Name[End] != '\0') return false;
    const TileCoord T{X, Y, Z};
    if (TileFileName(T) != Name) return false; // not canonical ("+1", "01", spaces)
    *Out = T;
    return true;
}

sbr_result TileStore::ReadManifest(const char* Fn, const std::string& Folder, StoreManifest* Out)
{
    const std::string Path = Folder + "/" + kManifestName;
    struct stat St;
    if (::stat(Path.c_str(), &St) != 0)
    {
        if (errno == ENOENT)
            return Fail(SBR_ERROR_IO, "%s: %s is not a tile store (it has no %s)", Fn, Folder.c_str(), kManifestName);
        return Fail(SBR_ERROR_IO, "%s: cannot read %s: %s", Fn, Path.c_str(), std::strerror(errno));
    }
    std::string Text, Why;
    if (sbr_result R = ReadWhole(Fn, Path, &Text)) return R;
    if (ParseManifest(Text, Out, &Why) != SBR_OK) return Fail(SBR_ERROR_CORRUPT, "%s: %s: %s", Fn, Path.c_str(), Why.c_str());
    return SBR_OK;
}

std::string TileStore::Misfit(const sbr_svo* Scene, const StoreManifest& M)
{
    sbr_scene_info Info{};
    if (SBR_GetSceneInfo(Scene, &Info) != SBR_OK) return SBR_GetLastError();
    char B[200] = "";
    if (Info.MaxDepth != M.TileLog2)
        std::snprintf(B, sizeof B, "it holds a scene of depth %u, the store's tiles have depth %u", Info.MaxDepth,
                      M.TileLog2);
    else if (!(Info.VoxelSize == M.VoxelSize))
        std::snprintf(B, sizeof B, "it holds a scene of voxel size %.17g, the store's is %.17g", Info.VoxelSize,
                      M.VoxelSize);
    else if (ChannelsText(ChannelsOf(*Scene)) != M.Channels)
        return "it holds the channels \"" + ChannelsText(ChannelsOf(*Scene)) + "\", the store's are \"" + M.Channels + "\"";
    return B;
}

std::string TileStore::TilePath(TileCoord Tile) const { return Folder_ + "/" + TileFileName(Tile); }

} // namespace sbr
