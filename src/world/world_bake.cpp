// SBR_BakeWorldTiles: tiles generated at full resolution and written to the world's store without
// becoming resident (for pre-generating regions, possibly from several processes at once).
#include "world/world.h"

#include "core/error.h"
#include "core/parallel.h"

#include <atomic>
#include <mutex>
#include <string>

using namespace sbr;
using namespace sbr::world;

extern "C" SBR_API sbr_result SBR_BakeWorldTiles(sbr_world* World, const sbr_lvec3* Tiles, size_t Count, uint32_t Overwrite,
                                                 sbr_world_bake_result* OutResult)
{
    return Guard("SBR_BakeWorldTiles", [&]() -> sbr_result {
        const char* Fn = "SBR_BakeWorldTiles";
        if (OutResult) *OutResult = sbr_world_bake_result{};
        if (!World) return Fail(SBR_ERROR_NULL_POINTER, "%s: World is NULL", Fn);
        if (Count && !Tiles) return Fail(SBR_ERROR_NULL_POINTER, "%s: Tiles is NULL with Count %zu", Fn, Count);
        if (!World->Store) return Fail(SBR_ERROR_UNSUPPORTED, "%s: the world has no store", Fn);
        sbr_world& W = *World;
        for (size_t I = 0; I < Count; ++I)
            if (Tiles[I].Y < W.Desc.MinTileY || Tiles[I].Y >= W.Desc.MinTileY + int64_t(W.Desc.TileLayers))
                return Fail(SBR_ERROR_OUT_OF_RANGE, "%s: tile %zu (y %lld) is outside the world's tile layers", Fn, I,
                            (long long)Tiles[I].Y);
        // Tiles with unsaved edits are never replaced (read on this thread, before the workers).
        std::vector<uint8_t> Skip(Count, 0);
        for (size_t I = 0; I < Count; ++I)
        {
            const TileCoord K{Tiles[I].X, Tiles[I].Y, Tiles[I].Z};
            auto It = W.Tiles.find(K);
            if (It != W.Tiles.end() && It->second->Dirty) Skip[I] = 1;
            else if (!Overwrite && W.Store->Contains(K)) Skip[I] = 1;
        }
        std::atomic<uint64_t> Written{0}, Skipped{0}, Voxels{0};
        std::atomic<bool> Stop{false};
        std::mutex Lock;
        double GenMs = 0, WriteMs = 0;
        sbr_result First = SBR_OK;
        std::string Message;
        ParallelFor(Count, W.Desc.Workers + 1, [&](size_t I, uint32_t) {
            if (Stop) return;
            if (Skip[I])
            {
                ++Skipped;
                return;
            }
            const TileCoord K{Tiles[I].X, Tiles[I].Y, Tiles[I].Z};
            const double T0 = ThreadMs();
            sbr_svo* S = nullptr;
            uint64_t V = 0;
            sbr_result R = GenerateTile(W, K, &S, &V);
            const double T1 = ThreadMs();
            if (!R) R = W.Store->Write(K, S);
            const double T2 = ThreadMs();
            SBR_DestroyScene(S);
            std::lock_guard<std::mutex> G(Lock);
            GenMs += T1 - T0;
            WriteMs += T2 - T1;
            if (R)
            {
                if (!First)
                {
                    First = R;
                    Message = SBR_GetLastError();
                }
                Stop = true;
                return;
            }
            ++Written;
            Voxels += V;
        });
        if (OutResult)
        {
            OutResult->Written = Written;
            OutResult->Skipped = Skipped;
            OutResult->Voxels = Voxels;
            OutResult->GenerateMs = GenMs;
            OutResult->WriteMs = WriteMs;
        }
        RefreshStats(W);
        if (First) return Fail(First, "%s: %s", Fn, Message.c_str());
        return SBR_OK;
    });
}
