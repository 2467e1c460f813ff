// The world's lifetime and frame calls: SBR_CreateWorld (the description checked, defaults
// resolved, the store opened and its palette loaded, the workers started, the coarsest ring
// built), SBR_DestroyWorld, SBR_UpdateWorld, SBR_SettleWorld, SBR_SaveWorld (tiles and palette),
// SBR_GetWorldStats, SBR_GetWorldTiles and SBR_TakeWorldChanges.
#include "world/world.h"

#include "core/error.h"

#include <algorithm>
#include <cmath>
#include <thread>

namespace sbr {
namespace world {

StoreManifest ManifestOf(const sbr_world& W)
{
    StoreManifest M;
    M.Generator = W.GenName;
    M.Parameters = W.GenParams;
    M.TileLog2 = W.T;
    M.VoxelSize = W.Desc.VoxelSize;
    M.Channels = ChannelsText(W.Table);
    M.FormatVersion = SBR_SCENE_FILE_VERSION;
    return M;
}

namespace {

// Checks a description and resolves its defaults into W.
sbr_result Resolve(const sbr_world_desc& In, sbr_world& W)
{
    const char* Fn = "SBR_CreateWorld";
    sbr_world_desc D = In;
    if (!D.Generator.Shape) return Fail(SBR_ERROR_NULL_POINTER, "%s: Generator.Shape is NULL", Fn);
    if ((D.Generator.BeginTile == nullptr) != (D.Generator.EndTile == nullptr))
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: give both Generator.BeginTile and Generator.EndTile, or neither", Fn);
    if ((D.Allocator.Alloc == nullptr) != (D.Allocator.Free == nullptr))
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: give both Allocator.Alloc and Allocator.Free, or neither", Fn);
    if (D.TileLog2 == 0) D.TileLog2 = 9;
    if (D.TileLog2 < 4 || D.TileLog2 > SBR_MAX_DEPTH)
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: TileLog2 %u is outside 4..%d", Fn, D.TileLog2, SBR_MAX_DEPTH);
    if (D.VoxelSize == 0) D.VoxelSize = 1;
    if (!(D.VoxelSize > 0) || std::isinf(D.VoxelSize))
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: VoxelSize %g must be finite and > 0", Fn, D.VoxelSize);
    if (D.TileLayers == 0) D.TileLayers = 1;
    if (D.TileLayers > 1024) return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: TileLayers %u is over 1024", Fn, D.TileLayers);
    const int64_t Side = int64_t(1) << D.TileLog2;
    const int64_t Limit = (int64_t(1) << 62) / Side;
    if (D.MinTileY < -Limit || D.MinTileY + int64_t(D.TileLayers) > Limit)
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: MinTileY %lld puts the layers outside 64-bit voxels", Fn,
                    (long long)D.MinTileY);
    if (D.Workers == 0) D.Workers = std::max(1u, std::thread::hardware_concurrency()) - 1;
    D.Workers = std::max(1u, std::min<uint32_t>(D.Workers, SBR_MAX_THREADS));
    if (D.BudgetBytes == 0) D.BudgetBytes = uint64_t(512) << 20;
    if (D.ViewDistance == 0) D.ViewDistance = 4096;
    if (!(D.ViewDistance > 0) || !std::isfinite(D.ViewDistance) || D.ViewDistance > 1e12)
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: ViewDistance %g must be in (0, 1e12] voxels", Fn, D.ViewDistance);
    if (D.UpdateBudgetMs == 0) D.UpdateBudgetMs = 1.5;
    if (!(D.UpdateBudgetMs > 0) || !std::isfinite(D.UpdateBudgetMs))
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: UpdateBudgetMs %g must be finite and > 0", Fn, D.UpdateBudgetMs);
    if (D.Lod.LodPixels == 0) D.Lod.LodPixels = 1;
    if (!(D.Lod.LodPixels > 0) || !std::isfinite(D.Lod.LodPixels))
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: Lod.LodPixels %g must be finite and > 0", Fn, D.Lod.LodPixels);
    double Full = D.Lod.FullDetailDistance;
    if (Full == 0)
    {
        const sbr_view_data& V = D.Camera.View;
        const double Fov = V.FovY > 0 ? V.FovY : 1.0471975511965976;
        if (V.Height == 0 || !(Fov < 3.14159))
            return Fail(SBR_ERROR_INVALID_ARGUMENT,
                        "%s: Lod.FullDetailDistance is 0 (from the camera) but Camera.View has no Height or FovY", Fn);
        // One voxel covers LodPixels / 2 pixels: a level's cells cover at most LodPixels pixels
        // at the nearest point of every tile given that level.
        Full = double(V.Height) / (D.Lod.LodPixels * std::tan(Fov / 2));
    }
    if (!(Full > 0) || !std::isfinite(Full))
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: Lod.FullDetailDistance %g must be finite and > 0", Fn, Full);
    int32_t Coarsest = int32_t(D.Lod.CoarsestLevel);
    if (Coarsest == 0)
        while (Coarsest < int32_t(D.TileLog2) - 1 && Full * std::ldexp(1.0, Coarsest) < D.ViewDistance) ++Coarsest;
    if (Coarsest > int32_t(D.TileLog2) - 1)
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: Lod.CoarsestLevel %d is over TileLog2 - 1 = %u", Fn, Coarsest,
                    D.TileLog2 - 1);
    if (D.Lod.ViewLevels == 0) D.Lod.ViewLevels = 2;
    else if (D.Lod.ViewLevels == SBR_WORLD_VIEW_LEVELS_NONE) D.Lod.ViewLevels = 0;
    else if (D.Lod.ViewLevels > 16)
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: Lod.ViewLevels %u is over 16 (SBR_WORLD_VIEW_LEVELS_NONE: none)", Fn,
                    D.Lod.ViewLevels);
    for (const double* V : {&D.Camera.Eye.Offset.X, &D.Camera.Eye.Offset.Y, &D.Camera.Eye.Offset.Z})
        if (!std::isfinite(*V)) return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: Camera.Eye.Offset is not finite", Fn);
    W.Desc = D;
    W.GenName = D.Generator.Name ? D.Generator.Name : "";
    W.GenParams = D.Generator.Parameters ? D.Generator.Parameters : "";
    W.Desc.Generator.Name = W.GenName.c_str();
    W.Desc.Generator.Parameters = W.GenParams.c_str();
    W.Desc.StoreFolder = nullptr; // not kept: the store holds its folder
    W.T = D.TileLog2;
    W.Side = Side;
    W.FullDistance = Full;
    W.Coarsest = Coarsest;
    W.Prefetch = std::max(double(Side), D.ViewDistance / 8);
    W.UpdateBudgetMs = D.UpdateBudgetMs;
    if (sbr_result R = ResolveChannels(D, W)) return R;
    W.Desc.Channels = W.ChannelDescs.empty() ? nullptr : W.ChannelDescs.data();
    W.Desc.ChannelCount = uint32_t(W.ChannelDescs.size());
    W.Desc.Generator.Values = W.ChannelValues.empty() ? nullptr : W.ChannelValues.data();
    W.RefineLimit = 0.8 * double(D.BudgetBytes);
    W.Stats.BudgetBytes = D.BudgetBytes;
    W.Stats.TileLog2 = W.T;
    W.Stats.CoarsestLevel = uint32_t(Coarsest);
    W.Stats.FullDetailDistance = Full;
    return SBR_OK;
}

void FreeWorld(sbr_world* W)
{
    StopWorkers(*W);
    for (auto& S : W->Sinks) S->WorldGone = true;
    for (auto& KV : W->Tiles) SBR_DestroyScene(KV.second->Scene);
    W->Tiles.clear();
    delete W;
}

} // namespace

sbr_result SavePalette(sbr_world& W)
{
    if (!W.Store || W.PaletteSerial == W.PaletteStored) return SBR_OK;
    if (sbr_result R = W.Store->WritePalette(W.Palette.data())) return R;
    W.PaletteStored = W.PaletteSerial;
    return SBR_OK;
}

namespace {

sbr_result CheckCamera(const char* Fn, const sbr_world* W, const sbr_world_camera* C)
{
    if (!W || !C) return Fail(SBR_ERROR_NULL_POINTER, "%s: %s is NULL", Fn, !W ? "World" : "Camera");
    return SBR_OK;
}

} // namespace
} // namespace world
} // namespace sbr

using namespace sbr;
using namespace sbr::world;

extern "C" {

SBR_API sbr_result SBR_CreateWorld(const sbr_world_desc* Desc, sbr_world** OutWorld)
{
    return Guard("SBR_CreateWorld", [&]() -> sbr_result {
        if (!OutWorld) return Fail(SBR_ERROR_NULL_POINTER, "SBR_CreateWorld: OutWorld is NULL");
        *OutWorld = nullptr;
        if (!Desc) return Fail(SBR_ERROR_NULL_POINTER, "SBR_CreateWorld: Desc is NULL");
        const uint64_t Budget = Desc->BudgetBytes ? Desc->BudgetBytes : (uint64_t(512) << 20);
        std::unique_ptr<sbr_world> W(new sbr_world(Desc->Allocator, Budget));
        if (sbr_result R = Resolve(*Desc, *W)) return R;
        if (Desc->StoreFolder)
        {
            if (sbr_result R = TileStore::Open(Desc->StoreFolder, ManifestOf(*W), Desc->CreateStore != 0, &W->Store))
                return Fail(R, "SBR_CreateWorld: %s", SBR_GetLastError());
            if (sbr_result R = W->Store->ReadPalette(W->Palette.data()))
                return Fail(R, "SBR_CreateWorld: %s", SBR_GetLastError());
        }
        StartWorkers(*W);
        sbr_world* Raw = W.release();
        // The ring first, with the workers; then the camera's first frame settled, so that it
        // already shows the detail the view asks for within the budget.
        sbr_result R = Update(*Raw, Raw->Desc.Camera, false, "SBR_CreateWorld");
        if (!R) R = Update(*Raw, Raw->Desc.Camera, true, "SBR_CreateWorld");
        if (R)
        {
            FreeWorld(Raw);
            return R;
        }
        *OutWorld = Raw;
        return SBR_OK;
    });
}

SBR_API void SBR_DestroyWorld(sbr_world* World)
{
    if (!World) return;
    Guard("SBR_DestroyWorld", [&]() -> sbr_result {
        StopWorkers(*World);
        if (World->Store)
            for (auto& KV : World->Tiles) WriteTile(*World, *KV.second);
        if (const sbr_result R = SavePalette(*World)) ReportError(*World, R, SBR_GetLastError(), TileCoord{0, 0, 0});
        FreeWorld(World);
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_UpdateWorld(sbr_world* World, const sbr_world_camera* Camera)
{
    return Guard("SBR_UpdateWorld", [&]() -> sbr_result {
        if (sbr_result R = CheckCamera("SBR_UpdateWorld", World, Camera)) return R;
        return Update(*World, *Camera, false, "SBR_UpdateWorld");
    });
}

SBR_API sbr_result SBR_SettleWorld(sbr_world* World, const sbr_world_camera* Camera)
{
    return Guard("SBR_SettleWorld", [&]() -> sbr_result {
        if (sbr_result R = CheckCamera("SBR_SettleWorld", World, Camera)) return R;
        return Update(*World, *Camera, true, "SBR_SettleWorld");
    });
}

SBR_API sbr_result SBR_SaveWorld(sbr_world* World)
{
    return Guard("SBR_SaveWorld", [&]() -> sbr_result {
        if (!World) return Fail(SBR_ERROR_NULL_POINTER, "SBR_SaveWorld: World is NULL");
        if (!World->Store) return Fail(SBR_ERROR_UNSUPPORTED, "SBR_SaveWorld: the world has no store");
        sbr_result First = SBR_OK;
        std::string Message;
        for (auto& KV : World->Tiles)
        {
            const sbr_result R = WriteTile(*World, *KV.second);
            if (R && !First)
            {
                First = R;
                Message = SBR_GetLastError();
            }
        }
        if (const sbr_result R = SavePalette(*World))
            if (!First)
            {
                First = R;
                Message = SBR_GetLastError();
            }
        RefreshStats(*World);
        if (First) return Fail(First, "SBR_SaveWorld: %s", Message.c_str());
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_GetWorldStats(const sbr_world* World, sbr_world_stats* OutStats)
{
    return Guard("SBR_GetWorldStats", [&]() -> sbr_result {
        if (!World || !OutStats) return Fail(SBR_ERROR_NULL_POINTER, "SBR_GetWorldStats: %s is NULL", !World ? "World" : "OutStats");
        {
            std::lock_guard<std::mutex> G(World->StatsLock);
            *OutStats = World->Stats;
        }
        OutStats->ResidentBytes = World->Mem.Used();
        OutStats->ResidentBytesMax = World->Mem.Peak();
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_GetWorldTiles(const sbr_world* World, sbr_world_tile* Out, size_t Capacity, size_t* OutCount)
{
    return Guard("SBR_GetWorldTiles", [&]() -> sbr_result {
        if (!World || !OutCount)
            return Fail(SBR_ERROR_NULL_POINTER, "SBR_GetWorldTiles: %s is NULL", !World ? "World" : "OutCount");
        size_t N = 0;
        for (const auto& KV : World->Tiles)
        {
            const TileState& S = *KV.second;
            if (!S.Scene) continue;
            if (Out && N < Capacity)
                Out[N] = sbr_world_tile{sbr_lvec3{S.Key.X, S.Key.Y, S.Key.Z}, uint32_t(S.Level), S.Dirty ? 1u : 0u, S.Scene};
            ++N;
        }
        *OutCount = Out ? std::min(N, Capacity) : N;
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_TakeWorldChanges(sbr_world* World, sbr_world_change* Out, size_t Capacity, size_t* OutCount)
{
    return Guard("SBR_TakeWorldChanges", [&]() -> sbr_result {
        if (!World || !OutCount)
            return Fail(SBR_ERROR_NULL_POINTER, "SBR_TakeWorldChanges: %s is NULL", !World ? "World" : "OutCount");
        if (!Out)
        {
            *OutCount = World->Changes.size();
            return SBR_OK;
        }
        const size_t N = std::min(Capacity, World->Changes.size());
        for (size_t I = 0; I < N; ++I)
        {
            Out[I] = World->Changes.front();
            World->Changes.pop_front();
        }
        *OutCount = N;
        return SBR_OK;
    });
}

} // extern "C"
