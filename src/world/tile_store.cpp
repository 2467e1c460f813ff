// The tile store (tile_store.h).
#include "world/tile_store.h"

#include "core/error.h"

namespace sbr {

std::string EncodeManifest(const StoreManifest& M)
{
    (void)M;
    return std::string();
}

sbr_result ParseManifest(const std::string& Text, StoreManifest* Out, std::string* Error)
{
    (void)Text;
    (void)Out;
    if (Error) *Error = "ParseManifest: not implemented";
    return Fail(SBR_ERROR_UNSUPPORTED, "ParseManifest: not implemented");
}

sbr_result TileStore::Open(const std::string& Folder, const StoreManifest& Expected, bool Create,
                           std::unique_ptr<TileStore>* Out)
{
    (void)Folder;
    (void)Expected;
    (void)Create;
    if (Out) Out->reset();
    return Fail(SBR_ERROR_UNSUPPORTED, "TileStore::Open: not implemented");
}

TileReadStatus TileStore::Read(TileCoord Tile, sbr_svo** OutScene, std::string* Error)
{
    (void)Tile;
    if (OutScene) *OutScene = nullptr;
    if (Error) *Error = "TileStore::Read: not implemented";
    return TileReadStatus::kFailed;
}

sbr_result TileStore::Write(TileCoord Tile, const sbr_svo* Scene)
{
    (void)Tile;
    (void)Scene;
    return Fail(SBR_ERROR_UNSUPPORTED, "TileStore::Write: not implemented");
}

bool TileStore::Contains(TileCoord Tile) const
{
    (void)Tile;
    return false;
}

uint64_t TileStore::StoreBytes() const { return 0; }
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

std::string TileStore::TilePath(TileCoord Tile) const { return Folder_ + "/" + TileFileName(Tile); }

} // namespace sbr
