// SBR_GetWorldStoreInfo: what a store folder holds (sabre.h, "World stores"), read without a world
// and without changing anything: the manifest, the tile files and their bounds, the files set
// aside, anything else (the palette file is the store's own, not counted), and (Verify) the tiles
// that fail to load.
#include "core/error.h"
#include "core/parallel.h"
#include "world/tile_store.h"

#include <algorithm>
#include <cerrno>
#include <atomic>
#include <cstring>
#include <string>
#include <vector>

#include <dirent.h>
#include <fcntl.h>
#include <sys/stat.h>

namespace sbr {
namespace {

// Copies Text into Out (Size bytes, NUL-terminated); false when it had to be cut.
bool CopyText(const std::string& Text, char* Out, size_t Size)
{
    const size_t N = std::min(Text.size(), Size - 1);
    std::memcpy(Out, Text.data(), N);
    Out[N] = '\0';
    return N == Text.size() && std::memchr(Text.data(), '\0', Text.size()) == nullptr;
}

bool IsAsideName(const std::string& Name)
{
    const size_t At = Name.rfind(".corrupt-");
    TileCoord T;
    if (At == std::string::npos || !TileStore::ParseTileFileName(Name.substr(0, At).c_str(), &T)) return false;
    const std::string N = Name.substr(At + 9);
    return !N.empty() && N.find_first_not_of("0123456789") == std::string::npos;
}

} // namespace
} // namespace sbr

extern "C" SBR_API sbr_result SBR_GetWorldStoreInfo(const char* Folder, uint32_t Verify, uint32_t Threads,
                                                    sbr_world_store_info* OutInfo)
{
    const char* Fn = "SBR_GetWorldStoreInfo";
    return sbr::Guard(Fn, [&]() -> sbr_result {
        if (!Folder) return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: Folder is NULL", Fn);
        if (!OutInfo) return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: OutInfo is NULL", Fn);
        *OutInfo = sbr_world_store_info{};
        const std::string Dir = Folder;
        struct stat St;
        if (::stat(Folder, &St) != 0)
            return sbr::Fail(SBR_ERROR_IO, "%s: cannot open the store %s: %s", Fn, Folder, std::strerror(errno));
        if (!S_ISDIR(St.st_mode)) return sbr::Fail(SBR_ERROR_IO, "%s: the store %s is not a folder", Fn, Folder);
        sbr::StoreManifest M;
        if (sbr_result R = sbr::TileStore::ReadManifest(Fn, Dir, &M)) return R;
        sbr_world_store_info Info{};
        bool Whole = sbr::CopyText(M.Generator, Info.Generator, sizeof Info.Generator);
        Whole = sbr::CopyText(M.Parameters, Info.Parameters, sizeof Info.Parameters) && Whole;
        Whole = sbr::CopyText(M.Channels, Info.Channels, sizeof Info.Channels) && Whole;
        Info.Truncated = Whole ? 0 : 1;
        Info.TileLog2 = M.TileLog2;
        Info.VoxelSize = M.VoxelSize;
        Info.FormatVersion = M.FormatVersion;

        DIR* D = ::opendir(Folder);
        if (!D) return sbr::Fail(SBR_ERROR_IO, "%s: cannot list %s: %s", Fn, Folder, std::strerror(errno));
        std::vector<std::string> TileFiles;
        while (const dirent* E = ::readdir(D))
        {
            const std::string Name = E->d_name;
            if (Name == "." || Name == ".." || Name == sbr::TileStore::kManifestName || Name == sbr::TileStore::kPaletteName)
                continue;
            sbr::TileCoord T;
            const bool Regular = ::fstatat(::dirfd(D), E->d_name, &St, AT_SYMLINK_NOFOLLOW) == 0 && S_ISREG(St.st_mode);
            if (Regular && sbr::TileStore::ParseTileFileName(E->d_name, &T))
            {
                const sbr_lvec3 L{T.X, T.Y, T.Z};
                if (Info.Tiles == 0) Info.TileMin = Info.TileMax = L;
                Info.TileMin = sbr_lvec3{std::min(Info.TileMin.X, L.X), std::min(Info.TileMin.Y, L.Y), std::min(Info.TileMin.Z, L.Z)};
                Info.TileMax = sbr_lvec3{std::max(Info.TileMax.X, L.X), std::max(Info.TileMax.Y, L.Y), std::max(Info.TileMax.Z, L.Z)};
                ++Info.Tiles;
                Info.TileBytes += uint64_t(St.st_size);
                if (Verify) TileFiles.push_back(Dir + "/" + Name);
            }
            else if (Regular && sbr::IsAsideName(Name))
                ++Info.CorruptFiles;
            else
                ++Info.OtherFiles;
        }
        ::closedir(D);

        if (Verify)
        {
            std::atomic<uint64_t> Bad{0};
            sbr::ParallelFor(TileFiles.size(), sbr::ThreadCount(Threads), [&](size_t I, uint32_t) {
                sbr_load_options O{};
                O.Threads = 1;
                sbr_svo* S = nullptr;
                if (SBR_LoadScene(TileFiles[I].c_str(), &O, &S) != SBR_OK || !sbr::TileStore::Misfit(S, M).empty()) ++Bad;
                SBR_DestroyScene(S);
            });
            Info.BadTiles = Bad.load();
        }
        *OutInfo = Info;
        return SBR_OK;
    });
}
