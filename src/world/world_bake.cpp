// SBR_BakeWorldTiles (sabre.h, "World stores"): full-resolution tiles generated from a world's
// generator and written to its store without becoming resident, on the calling thread and as many
// more as the world has workers. A tile whose build does not fit the budget next to the others is
// retried alone once the rest are done.
#include "core/error.h"
#include "core/parallel.h"
#include "world/tile_store.h"
#include "world/world.h"

#include <chrono>
#include <cinttypes>
#include <mutex>
#include <string>
#include <vector>

namespace sbr {
namespace world {
namespace {

double MsSince(std::chrono::steady_clock::time_point T)
{
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - T).count();
}

struct BakeState
{
    std::mutex Lock;
    sbr_world_bake_result Result{};
    sbr_result Code = SBR_OK;
    std::string Message;
    std::vector<TileCoord> Retry; // out of memory next to the others
};

// Generates and writes one tile. Out of memory with Retry set queues it for later; any other
// failure (and out of memory without Retry) is recorded as the bake's first failure.
void BakeOne(sbr_world& W, TileCoord T, bool Retry, BakeState& B)
{
    {
        std::lock_guard<std::mutex> L(B.Lock);
        if (B.Code != SBR_OK) return;
    }
    auto Start = std::chrono::steady_clock::now();
    sbr_svo* Scene = nullptr;
    uint64_t Voxels = 0;
    sbr_result R = GenerateTile(W, T, 0, &Scene, &Voxels);
    const double GenMs = MsSince(Start);
    double WriteMs = 0;
    if (R == SBR_OK)
    {
        Start = std::chrono::steady_clock::now();
        R = W.Store->Write(T, Scene);
        WriteMs = MsSince(Start);
        SBR_DestroyScene(Scene);
    }
    const std::string Msg = R == SBR_OK ? std::string() : std::string(SBR_GetLastError());
    std::lock_guard<std::mutex> L(B.Lock);
    B.Result.GenerateMs += GenMs;
    B.Result.WriteMs += WriteMs;
    if (R == SBR_OK)
    {
        ++B.Result.Written;
        B.Result.Voxels += Voxels;
    }
    else if (R == SBR_ERROR_OUT_OF_MEMORY && Retry)
        B.Retry.push_back(T);
    else if (B.Code == SBR_OK)
    {
        B.Code = R;
        B.Message = Msg;
    }
}

} // namespace
} // namespace world
} // namespace sbr

extern "C" SBR_API sbr_result SBR_BakeWorldTiles(sbr_world* World, const sbr_lvec3* Tiles, size_t Count,
                                                 uint32_t Overwrite, sbr_world_bake_result* OutResult)
{
    const char* Fn = "SBR_BakeWorldTiles";
    if (OutResult) *OutResult = sbr_world_bake_result{};
    return sbr::Guard(Fn, [&]() -> sbr_result {
        if (!World) return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: World is NULL", Fn);
        if (!Tiles && Count) return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: Tiles is NULL", Fn);
        if (!World->Store) return sbr::Fail(SBR_ERROR_UNSUPPORTED, "%s: the world has no store folder", Fn);
        const int64_t Y0 = World->Desc.MinTileY, Y1 = Y0 + int64_t(World->Desc.TileLayers);
        for (size_t I = 0; I < Count; ++I)
            if (Tiles[I].Y < Y0 || Tiles[I].Y >= Y1)
                return sbr::Fail(SBR_ERROR_OUT_OF_RANGE,
                                 "%s: Tiles[%zu] = (%" PRId64 ", %" PRId64 ", %" PRId64
                                 ") is outside the world's tile layers %" PRId64 "..%" PRId64,
                                 Fn, I, Tiles[I].X, Tiles[I].Y, Tiles[I].Z, Y0, Y1 - 1);
        sbr::world::BakeState B;
        std::vector<sbr::TileCoord> Todo;
        for (size_t I = 0; I < Count; ++I)
        {
            const sbr::TileCoord T{Tiles[I].X, Tiles[I].Y, Tiles[I].Z};
            auto It = World->Tiles.find(T);
            const bool Edited = It != World->Tiles.end() && It->second && It->second->Dirty;
            if (Edited || (!Overwrite && World->Store->Contains(T)))
                ++B.Result.Skipped;
            else
                Todo.push_back(T);
        }
        const uint32_t Threads = sbr::ThreadCount(World->Desc.Workers + 1);
        sbr::ParallelFor(Todo.size(), Threads, [&](size_t I, uint32_t) { sbr::world::BakeOne(*World, Todo[I], true, B); });
        for (const sbr::TileCoord& T : std::vector<sbr::TileCoord>(B.Retry)) sbr::world::BakeOne(*World, T, false, B);
        if (OutResult) *OutResult = B.Result;
        sbr::world::RefreshStats(*World);
        if (B.Code != SBR_OK) return sbr::Fail(B.Code, "%s: %s", Fn, sbr::WithoutPrefix(B.Message.c_str(), Fn));
        return SBR_OK;
    });
}
