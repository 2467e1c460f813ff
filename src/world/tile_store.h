// The tile store of a world: one scene file per full-resolution tile in a folder, plus a manifest
// that binds the folder to one generator, its parameters, the tile size, the voxel size, the
// attribute channels and the scene file format version, and the world's palette in a file of its
// own. Coarse levels are never stored: they are
// always the reduction of the full tile. Several processes may write disjoint tiles into one store
// (one file per tile; the manifest is written once, atomically, and must match for every process).
// Internal C++, not public API.
#pragma once

#include "sabre/sabre.h"
#include "core/channels.h"

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>

namespace sbr {

struct TileCoord
{
    int64_t X, Y, Z; // tile indices (tile = 2^T voxels per side)
};

struct StoreManifest // what a store is bound to
{
    std::string Generator;  // e.g. "w8_terrain"
    std::string Parameters; // the generator's parameters, canonical text
    uint32_t TileLog2 = 0;  // T
    double VoxelSize = 1.0;
    std::string Channels;       // the channel table as ChannelsText writes it, e.g. "colour,normal"
    uint32_t FormatVersion = 0; // the scene file format version
};

enum class TileReadStatus
{
    kMissing,
    kLoaded,
    kCorrupt,
    // The file could not be read for a reason that is not its content (an I/O error, out of
    // memory): it is left in place untouched and *Error says why; the caller may retry later.
    kFailed
};

// The manifest as text (one "key: value" line per field, values escaped), and back. Parse
// refuses anything but exactly the fields Encode writes (SBR_ERROR_CORRUPT, *Error says why).
std::string EncodeManifest(const StoreManifest& M);
// A channel table as the manifest names it: comma-separated, the built-ins by name ("colour",
// "normal"), each user channel as name:type:components:reduction:default (type "u8".."f32",
// reduction "mean".."any", the default's ValueBytes bytes as lowercase hex), e.g.
// "colour,normal,material:u8:1:mode:00". ParseChannelsText takes exactly that form back (the
// declaration rules of a scene's channels; anything else is refused, *Error says why).
std::string ChannelsText(const ChannelTable& T);
bool ParseChannelsText(const std::string& Text, ChannelTable* Out, std::string* Error);
sbr_result ParseManifest(const std::string& Text, StoreManifest* Out, std::string* Error);

class TileStore
{
public:
    // Opens (Create: makes the folder and manifest when absent) a store folder. A manifest that
    // does not match `Expected` is refused: SBR_ERROR_CORRUPT / SBR_ERROR_INVALID_ARGUMENT with a
    // message naming the first differing field. Sets *Out on success.
    // Expected: Generator non-empty, TileLog2 in 1..SBR_MAX_DEPTH, VoxelSize finite and positive,
    // FormatVersion 0 (this library's SBR_SCENE_FILE_VERSION) or SBR_SCENE_FILE_VERSION; anything
    // else is SBR_ERROR_INVALID_ARGUMENT. A store of an older format version (1 and up) is opened in
    // its version: its tiles are written in it. A mismatch is SBR_ERROR_INVALID_ARGUMENT naming the field
    // (with both values); an unreadable manifest SBR_ERROR_CORRUPT; a manifest of a newer format
    // version SBR_ERROR_UNSUPPORTED; no folder or no manifest without Create SBR_ERROR_IO. Create
    // makes missing parent folders too. Processes racing to create one store agree: the first
    // manifest written wins (hard link, never replaced) and every other process checks against it.
    static sbr_result Open(const std::string& Folder, const StoreManifest& Expected, bool Create,
                           std::unique_ptr<TileStore>* Out);
    // Reads a full-resolution tile. kCorrupt: the file failed its checks; it has been renamed
    // aside (never overwritten, never deleted) and *Error says why. Thread safe.
    // A file is corrupt when it fails the scene file's checks (truncated, a checksum, the
    // structure, a newer format) or holds a scene of another depth (TileLog2) or voxel size than
    // the manifest's. The aside name is the tile's file name plus ".corrupt-N" (the first N free).
    TileReadStatus Read(TileCoord Tile, sbr_svo** OutScene, std::string* Error);
    // Writes a tile atomically (temporary file, fsync, rename) in the scene file format (which
    // is checksummed). Thread safe for distinct tiles. On failure the old file is intact.
    // The scene must have MaxDepth == TileLog2 and the manifest's VoxelSize
    // (SBR_ERROR_INVALID_ARGUMENT otherwise, nothing written).
    sbr_result Write(TileCoord Tile, const sbr_svo* Scene);
    bool Contains(TileCoord Tile) const;
    // The world's material palette, a file of its own beside the tiles (kPaletteName): a scene file
    // of the current format version (checksummed, written atomically as a tile is) holding an empty
    // scene and the palette. ReadPalette: SBR_OK with the default entries when there is no file; a
    // file that fails the scene file's checks (truncated, a checksum, an entry out of range) or
    // holds voxels or channels is refused with SBR_ERROR_CORRUPT naming it and why, and left as it
    // is (never set aside: the next write would otherwise replace the user's palette unseen); a
    // file that cannot be read SBR_ERROR_IO. Out: SBR_PALETTE_SIZE entries, written only on SBR_OK.
    sbr_result ReadPalette(sbr_palette_entry* Out) const;
    // Writes Entries (SBR_PALETTE_SIZE, checked by the caller) as the palette file; on failure the
    // previous file is intact.
    sbr_result WritePalette(const sbr_palette_entry* Entries);
    // Bytes of tile files in the store: counted at Open, then kept up to date by this handle's
    // writes and set-asides (tiles other processes write later are not seen until reopened).
    uint64_t StoreBytes() const;
    uint64_t CorruptTiles() const; // tiles set aside since Open
    // Fault injection for tests: when set, Write calls it first and fails with its result
    // when it is not SBR_OK (nothing written).
    void SetWriteFault(std::function<sbr_result(TileCoord)> Fault);

    // The folder's files: the manifest, and a tile's file (relative to the folder).
    static constexpr const char* kManifestName = "manifest.txt";
    static constexpr const char* kPaletteName = "palette.sbr";
    static std::string TileFileName(TileCoord Tile);
    // The tile a file name names (exactly as TileFileName writes it); false for any other name.
    static bool ParseTileFileName(const char* Name, TileCoord* Out);
    // Reads and parses Folder's manifest: SBR_ERROR_IO when there is none or it cannot be read,
    // SBR_ERROR_CORRUPT when it does not parse (the message says why). Fn names the caller.
    static sbr_result ReadManifest(const char* Fn, const std::string& Folder, StoreManifest* Out);
    // Why a loaded tile scene does not fit manifest M (another depth or voxel size); "" when it fits.
    static std::string Misfit(const sbr_svo* Scene, const StoreManifest& M);
    const std::string& Folder() const { return Folder_; }
    const StoreManifest& Manifest() const { return Manifest_; }

private:
    TileStore() = default;
    std::string TilePath(TileCoord Tile) const;
    enum class AsideResult
    {
        kDone,  // moved to *AsidePath
        kGone,  // the name no longer holds that file (replaced or removed): nothing moved
        kError  // errno says why
    };
    AsideResult SetAside(const std::string& Path, uint64_t Inode, uint64_t Bytes, std::string* AsidePath);
    TileReadStatus ReadFile(TileCoord Tile, sbr_svo** OutScene, std::string* Why);

    std::string Folder_;
    StoreManifest Manifest_;
    std::atomic<uint64_t> Bytes_{0};
    std::atomic<uint64_t> Corrupt_{0};
    mutable std::mutex FaultMutex_;
    std::function<sbr_result(TileCoord)> Fault_;
};

} // namespace sbr
