// Internal definition of a streamed world (sbr_world): the tile table the main thread owns, the
// job queue it shares with the generation workers, the budget allocator every tile goes through,
// and the declarations of the module's parts (tile builds, residency, rays, edits).
#pragma once

#include "sabre/sabre.h"
#include "build/height_field.h"
#include "core/channels.h"
#include "core/parallel.h"
#include "world/budget.h"
#include "world/tile_store.h"

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <map>
#include <tuple>
#include <unordered_map>
#include <utility>
#include <vector>

namespace sbr {
namespace world {

inline bool SameTile(const TileCoord& A, const TileCoord& B) { return A.X == B.X && A.Y == B.Y && A.Z == B.Z; }
struct TileEq
{
    bool operator()(const TileCoord& A, const TileCoord& B) const { return SameTile(A, B); }
};
struct CoordLess
{
    bool operator()(const TileCoord& A, const TileCoord& B) const
    {
        return std::tie(A.X, A.Y, A.Z) < std::tie(B.X, B.Y, B.Z);
    }
};
struct TileHash
{
    size_t operator()(const TileCoord& T) const
    {
        uint64_t H = uint64_t(T.X) * 0x9E3779B97F4A7C15ull ^ uint64_t(T.Y) * 0xC2B2AE3D27D4EB4Full ^
                     uint64_t(T.Z) * 0x165667B19E3779F9ull;
        return size_t(H ^ (H >> 29));
    }
};

// Floor division and the matching non-negative remainder (for negative coordinates).
inline int64_t FloorDiv(int64_t A, int64_t B) { return A / B - ((A % B != 0) && ((A < 0) != (B < 0))); }

// A world position's parts relative to a tile: the tile holding it and the offset in voxels from
// that tile's corner, in [0, 2^T) (exact up to the double's resolution of the fraction).
struct LocalPos
{
    TileCoord Tile;
    double L[3];
};
LocalPos Localise(const sbr_world_pos& P, uint32_t TileLog2);
// Folds the offset into the voxel (offset in [0, 1)); false for a non-finite offset.
bool Normalise(sbr_world_pos& P);

// One tile's resident state (main thread only).
struct TileState
{
    TileCoord Key{0, 0, 0};
    sbr_svo* Scene = nullptr; // the finest resident level; null: absent
    int32_t Level = -1;
    bool Dirty = false;       // edited, not written to the store
    bool Corrupt = false;     // its stored file was corrupt: shown from the generator
    bool Queued = false;      // a job for it is pending or running
    int32_t Wanted = -1;      // level the policy wants now (-1: out of range)
    double Distance = 0;      // voxels from the eye to the nearest point of the tile
    bool InView = false;
    uint64_t Epoch = 0;       // new on creation and on every edit (a stale build is never installed)
    bool SourceBusy = false;  // a worker is cutting Scene (it must not be freed or edited meanwhile)
    uint64_t Seen = 0;        // the update that last found it in range
    uint64_t Bytes = 0;       // of Scene
    uint32_t Failures = 0;    // builds that failed for a reason other than memory
    bool Pinned = false;      // an edit is bringing it and its neighbours to full resolution
};

// Work for a worker: bring Key to Level (build the full tile, or load it, then cut).
struct Job
{
    TileCoord Key;
    int32_t Level;
    uint64_t Epoch;
    double Priority;                 // lower first
    const sbr_svo* Source = nullptr; // a downgrade: cut this resident scene (read-only meanwhile)
    int32_t SourceLevel = 0;
};

struct JobResult
{
    Job J;
    sbr_svo* Scene = nullptr; // at J.Level; null on failure
    sbr_result Code = SBR_OK;
    std::string Message;
    bool Loaded = false;  // read from the store
    bool Corrupt = false; // the stored file was corrupt and set aside (Scene is generated)
    double Ms = 0;        // worker time
    uint64_t Voxels = 0;  // voxels of a generated tile
};

// A second reader of the change events (the world's GPU copy, src/world_gpu): PushChange appends
// every event to each attached sink as well, so SBR_TakeWorldChanges and the sink each see all of
// them. Overflow: events were dropped (the reader reloads the resident set); WorldGone: the world
// was destroyed.
struct ChangeSink
{
    std::deque<sbr_world_change> Changes;
    // The attached readers (attaching one changes nothing a world call sees: mutable).
    mutable std::vector<std::shared_ptr<sbr::world::ChangeSink>> Sinks;
    bool Overflow = false;
    bool WorldGone = false;
};

} // namespace world
} // namespace sbr

struct sbr_world
{
    sbr_world_desc Desc{};            // as given, defaults resolved
    std::string GenName, GenParams;   // copies of the generator's names
    uint32_t T = 9;                   // TileLog2
    int64_t Side = 512;               // 2^T
    double FullDistance = 0;          // level 0 reach, voxels
    int32_t Coarsest = 0;             // coarsest level kept
    double Prefetch = 0;              // the coarse ring reaches this much past the view distance
    double UpdateBudgetMs = 1.5;
    bool HasColour = false, HasNormal = false;
    // The tiles' channel table (the generator's built-ins, then Desc.Channels), and the user
    // channels' declarations and samplers as the build takes them (the names owned here).
    sbr::ChannelTable Table;
    std::vector<std::string> ChannelNames;
    std::vector<sbr_channel_desc> ChannelDescs;
    std::vector<sbr_world_value_fn> ChannelValues;
    // The material palette (SBR_SetWorldPalette; main thread); PaletteSerial counts its changes,
    // PaletteStored is the count the store's palette file holds (loaded at creation, written by
    // SavePalette).
    std::vector<sbr_palette_entry> Palette;
    uint64_t PaletteSerial = 0, PaletteStored = 0;

    sbr::world::Budget Mem;           // the counting allocator (the hard budget)
    std::unique_ptr<sbr::TileStore> Store;

    // Main thread.
    std::unordered_map<sbr::TileCoord, std::unique_ptr<sbr::world::TileState>, sbr::world::TileHash,
                       sbr::world::TileEq>
        Tiles;
        sbr_world_camera Camera{};
    bool HaveCamera = false;
    std::deque<sbr_world_change> Changes;
    // The attached readers (attaching one changes nothing a world call sees: mutable).
    mutable std::vector<std::shared_ptr<sbr::world::ChangeSink>> Sinks;
    // Resident tiles by their finest resident level (levels past 20 counted as 20) and dirty
    // tiles, kept by SetScene, DropScene and MarkDirty so that the statistics walk no tiles.
    uint64_t LevelTiles[21] = {};
    uint64_t DirtyCount = 0;
    uint64_t Serial = 0;              // updates so far
    uint64_t EpochCounter = 0;
    double RefineLimit = 0;           // refinements are queued only while the budget's use is below

    // Shared with the workers (under Lock).
    std::mutex Lock;
    std::condition_variable WorkReady; // workers wait for jobs
    std::condition_variable WorkDone;  // the main thread waits for results
    std::vector<sbr::world::Job> Pending; // sorted: the next job at the back
    std::vector<sbr::world::JobResult> Done;
    uint64_t Running = 0;
    std::vector<sbr::TileCoord> RunningKeys;
    bool Stop = false;
    bool Hold = false;                 // a settle runs the jobs itself: workers take none
    // Scenes the main thread has let go of (replaced, coarsened, evicted, or a result it refused),
    // for a worker to destroy between jobs: freeing a tile's blocks is no part of a frame's
    // update. Their bytes stay charged to the budget until then.
    std::vector<sbr_svo*> Retired;
    uint32_t Reaping = 0;              // workers destroying retired scenes now
    sbr::WorkerThreads Workers;

    // Statistics (any thread reads them).
    mutable std::mutex StatsLock;
    sbr_world_stats Stats{};

    explicit sbr_world(const sbr_allocator& A, uint64_t Budget) : Mem(A, Budget) {}
};

namespace sbr {
namespace world {

// Tile builds (tile_build.cpp), on any thread; the scene's memory comes from W.Mem.
// The tile at Level from the generator (*Voxels: the full-resolution voxels it was reduced from,
// or, without attributes, its voxels times 8^Level); a coarse level equals CutTile of the full
// tile at that level, node for node and record for record.
sbr_result GenerateTile(sbr_world& W, TileCoord Tile, int32_t Level, sbr_svo** Out, uint64_t* Voxels);
// The tile cut at Level (its tree truncated at depth T - Level, the interior records kept): a new
// scene whose voxels are 2^Level world voxels. Level 0 copies the tree (into W's budget).
sbr_result CutTile(sbr_world& W, const sbr_svo& Full, int32_t Level, sbr_svo** Out);
// Runs a job: loads or generates the full tile, then cuts it to the job's level.
JobResult RunJob(sbr_world& W, const Job& J);

// Generators that know their height field (the W8 terrain's): the tile's columns as a
// build::HeightField, from the user data the generator's BeginTile returned for the tile, so that
// the tile is built from its columns (the same tree as the sampler build). False for any other
// generator (the sampler build).
bool TileHeightField(const sbr_world_generator& G, const void* TileData, build::HeightField* Out);

// Thread CPU time of the calling thread, milliseconds.
double ThreadMs();

// Residency (residency.cpp), main thread.
// One update for Camera (Settle: then finish everything it asks for). Function names the caller
// in messages.
sbr_result Update(sbr_world& W, const sbr_world_camera& Camera, bool Settle, const char* Function);
// Brings the tile to full resolution on the calling thread (edits, queries).
sbr_result RequireFull(sbr_world& W, TileCoord Tile, TileState** Out);
// Installs a finished result (main thread).
void Install(sbr_world& W, JobResult& R);
// Marks a tile edited (Dirty) or written (main thread).
void MarkDirty(sbr_world& W, TileState& S, bool Dirty);
// Writes a dirty tile to the store (main thread); SBR_OK when written or nothing to do.
sbr_result WriteTile(sbr_world& W, TileState& S);
// Hands a scene the world no longer shows to the workers to destroy (destroys it here when no
// worker may: during a settle, or once the workers stop).
void Retire(sbr_world& W, sbr_svo* Scene);
// Destroys the retired scenes no worker has taken yet, on the calling thread; false: none.
bool DestroyRetired(sbr_world& W);
// Starts and stops the workers.
void StartWorkers(sbr_world& W);
void StopWorkers(sbr_world& W);
// Reports an error through the callback and the statistics.
void ReportError(sbr_world& W, sbr_result Code, const std::string& Message, TileCoord Tile);
void PushChange(sbr_world& W, sbr_world_change_kind Kind, TileCoord Tile, uint32_t Level, uint32_t Block);
// Attaches a change sink (main thread) and detaches it again.
std::shared_ptr<ChangeSink> AttachChangeSink(const sbr_world& W);
void DetachChangeSink(const sbr_world& W, const ChangeSink* Sink);
// Refreshes the statistics' resident counts.
void RefreshStats(sbr_world& W);

// Writes the palette to the store when it changed since it was loaded or written (main thread);
// SBR_OK when written or nothing to do (no store, no change).
sbr_result SavePalette(sbr_world& W);
// The store manifest a world expects.
StoreManifest ManifestOf(const sbr_world& W);
// Checks Desc's channels and generator value samplers and keeps them in W (W.HasColour and
// W.HasNormal set); SBR_ERROR_INVALID_ARGUMENT / SBR_ERROR_NULL_POINTER naming the field.
sbr_result ResolveChannels(const sbr_world_desc& Desc, sbr_world& W);

// The normals a remove exposes on tiles' border layers, re-derived from their neighbours in the
// world (border_normals.cpp; main thread, with the tiles involved at full resolution): add the
// boxes the edit may empty, bring Tiles() to full resolution with the edit's own, Snapshot()
// before the edit and Apply() after it (it paints the tiles' scenes; undo with the edit's).
class BorderNormals
{
public:
    explicit BorderNormals(const sbr_world& W);
    // World voxels [Lo, Hi] (inclusive) where the edit may remove voxels.
    void AddRemoval(const int64_t Lo[3], const int64_t Hi[3]);
    // The tiles the border slabs read.
    std::vector<TileCoord> Tiles() const;
    sbr_result Snapshot();
    sbr_result Apply();

private:
    // The voxels [Lo, Hi] around border P (the first voxel of a tile along axis K), P - 2 to P + 1
    // along K; what they held before the edit.
    struct Slab
    {
        int K = 0;
        int64_t P = 0;
        int64_t Lo[3] = {0, 0, 0}, Hi[3] = {0, 0, 0};
        bool Used = false;
        std::vector<uint8_t> Occ;
        std::vector<sbrv3> Nrm;
        uint64_t Voxels() const;
    };
    sbr_result Read(Slab& B, std::vector<uint8_t>& Occ, std::vector<sbrv3>& Nrm) const;

    const sbr_world& W_;
    int64_t LayerLo_ = 0, LayerHi_ = 0; // the world's voxel rows along y
    std::map<std::pair<int, int64_t>, Slab> Slabs_;
};

} // namespace world
} // namespace sbr
