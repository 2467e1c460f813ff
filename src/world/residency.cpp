// Residency, acting on the policy's wanted levels (residency_policy.cpp): the job queue the workers
// take from (nearest and in view first), installing what they finish, evicting beyond the view distance and
// coarsening the least useful tiles near the budget, and the guarantee that every tile within the
// view distance is resident at least at the coarsest level (built before the call returns where a
// camera jump left one absent).
#include "world/residency_policy.h"

#include "core/error.h"
#include "core/scene.h"

#include <algorithm>
#include <chrono>
#include <cmath>

namespace sbr {
namespace world {

bool Normalise(sbr_world_pos& P)
{
    double* O[3] = {&P.Offset.X, &P.Offset.Y, &P.Offset.Z};
    int64_t* V[3] = {&P.Voxel.X, &P.Voxel.Y, &P.Voxel.Z};
    for (int K = 0; K < 3; ++K)
    {
        if (!std::isfinite(*O[K]) || std::fabs(*O[K]) > 4.0e18) return false;
        const double F = std::floor(*O[K]);
        *V[K] += int64_t(F);
        *O[K] -= F;
        if (*O[K] >= 1.0) // rounding of a tiny negative offset
        {
            *O[K] = 0;
            *V[K] += 1;
        }
    }
    return true;
}

LocalPos Localise(const sbr_world_pos& P, uint32_t TileLog2)
{
    const int64_t Side = int64_t(1) << TileLog2;
    LocalPos L;
    L.Tile = TileCoord{FloorDiv(P.Voxel.X, Side), FloorDiv(P.Voxel.Y, Side), FloorDiv(P.Voxel.Z, Side)};
    L.L[0] = double(P.Voxel.X - L.Tile.X * Side) + P.Offset.X;
    L.L[1] = double(P.Voxel.Y - L.Tile.Y * Side) + P.Offset.Y;
    L.L[2] = double(P.Voxel.Z - L.Tile.Z * Side) + P.Offset.Z;
    return L;
}

void ReportError(sbr_world& W, sbr_result Code, const std::string& Message, TileCoord Tile)
{
    {
        std::lock_guard<std::mutex> G(W.StatsLock);
        if (Code == SBR_ERROR_IO) ++W.Stats.StoreErrors;
    }
    if (W.Desc.ErrorFn) W.Desc.ErrorFn(Code, Message.c_str(), sbr_lvec3{Tile.X, Tile.Y, Tile.Z}, W.Desc.ErrorUserData);
}

void PushChange(sbr_world& W, sbr_world_change_kind Kind, TileCoord Tile, uint32_t Level, uint32_t Block)
{
    // A consumer that never takes its changes must not grow this without bound: past a cap the
    // oldest entries go (the consumer then sees a gap and should reload the resident set).
    if (W.Changes.size() >= (size_t(1) << 20)) W.Changes.pop_front();
    const sbr_world_change C{Kind, sbr_lvec3{Tile.X, Tile.Y, Tile.Z}, Level, Block};
    W.Changes.push_back(C);
    for (const std::shared_ptr<ChangeSink>& S : W.Sinks)
    {
        if (S->Changes.size() >= (size_t(1) << 20))
        {
            S->Changes.clear();
            S->Overflow = true;
        }
        if (!S->Overflow) S->Changes.push_back(C);
    }
}

std::shared_ptr<ChangeSink> AttachChangeSink(const sbr_world& W)
{
    W.Sinks.push_back(std::make_shared<ChangeSink>());
    return W.Sinks.back();
}

void DetachChangeSink(const sbr_world& W, const ChangeSink* Sink)
{
    for (size_t I = 0; I < W.Sinks.size(); ++I)
        if (W.Sinks[I].get() == Sink)
        {
            W.Sinks.erase(W.Sinks.begin() + std::ptrdiff_t(I));
            return;
        }
}

TileState& Entry(sbr_world& W, TileCoord Key)
{
    auto It = W.Tiles.find(Key);
    if (It != W.Tiles.end()) return *It->second;
    auto S = std::make_unique<TileState>();
    S->Key = Key;
    S->Epoch = ++W.EpochCounter;
    TileState& R = *S;
    W.Tiles.emplace(Key, std::move(S));
    return R;
}

namespace {

uint64_t SceneBytes(const sbr_svo* S)
{
    sbr_scene_stats St{};
    if (S) sbr::SceneBytes(*S, St);
    return St.TotalBytes;
}

uint64_t& LevelCount(sbr_world& W, int32_t Level) { return W.LevelTiles[std::min(std::max(Level, 0), 20)]; }

void DropScene(sbr_world& W, TileState& S)
{
    if (!S.Scene) return;
    --LevelCount(W, S.Level);
    Retire(W, S.Scene);
    S.Scene = nullptr;
    S.Level = -1;
    S.Bytes = 0;
    std::lock_guard<std::mutex> G(W.StatsLock);
    ++W.Stats.TilesEvicted;
}

void SetScene(sbr_world& W, TileState& S, sbr_svo* Scene, int32_t Level)
{
    if (S.Scene)
    {
        --LevelCount(W, S.Level);
        Retire(W, S.Scene);
        std::lock_guard<std::mutex> G(W.StatsLock);
        if (Level > S.Level) ++W.Stats.TilesEvicted; // a finer level dropped
    }
    S.Scene = Scene;
    S.Level = Level;
    ++LevelCount(W, Level);
    S.Bytes = SceneBytes(Scene);
    PushChange(W, SBR_WORLD_TILE_ADDED, S.Key, uint32_t(Level), UINT32_MAX);
}

// Takes the workers' finished results (all, or until the time budget is spent when Deadline > 0).
void TakeResults(sbr_world& W, double DeadlineMs)
{
    std::vector<JobResult> Done;
    {
        std::lock_guard<std::mutex> G(W.Lock);
        Done.swap(W.Done);
    }
    size_t I = 0;
    for (; I < Done.size(); ++I)
    {
        if (DeadlineMs > 0 && I > 0 && ThreadMs() > DeadlineMs) break;
        Install(W, Done[I]);
    }
    if (I < Done.size())
    {
        std::lock_guard<std::mutex> G(W.Lock);
        W.Done.insert(W.Done.begin(), std::make_move_iterator(Done.begin() + ptrdiff_t(I)),
                      std::make_move_iterator(Done.end()));
    }
}

// Takes the best pending job that Pick accepts off the queue (false: none).
template <typename F>
bool Steal(sbr_world& W, Job& Out, F&& Pick)
{
    std::lock_guard<std::mutex> G(W.Lock);
    for (size_t I = W.Pending.size(); I-- > 0;)
    {
        if (!Pick(W.Pending[I])) continue;
        Out = W.Pending[I];
        W.Pending.erase(W.Pending.begin() + ptrdiff_t(I));
        return true;
    }
    return false;
}

// Runs a job on the calling thread and installs it.
sbr_result RunHere(sbr_world& W, const Job& J)
{
    JobResult R = RunJob(W, J);
    const sbr_result Code = R.Code;
    Install(W, R);
    return Code;
}

void WaitForWork(sbr_world& W)
{
    std::unique_lock<std::mutex> G(W.Lock);
    if (W.Running == 0 || !W.Done.empty()) return;
    W.WorkDone.wait_for(G, std::chrono::milliseconds(20));
}

// Coarsens, on this thread, the least useful tile that is finer than the coarsest level (or
// drops one out of range): frees memory for a build that must succeed. False: nothing to free.
bool FreeSomething(sbr_world& W, double ViewReach)
{
    if (DestroyRetired(W)) return true;
    TileState* Best = nullptr;
    double BestScore = -1;
    for (auto& KV : W.Tiles)
    {
        TileState& S = *KV.second;
        if (!S.Scene || S.Dirty || S.SourceBusy || S.Pinned) continue;
        const bool OutOfRange = S.Wanted < 0 || S.Distance > ViewReach;
        if (!OutOfRange && S.Level >= W.Coarsest) continue;
        const double Score = (OutOfRange ? 4e18 : 0) + (S.Level < S.Wanted ? 2e18 : 0) + (S.InView ? 0 : 1e18) + S.Distance;
        if (Score > BestScore)
        {
            BestScore = Score;
            Best = &S;
        }
    }
    if (!Best) return false;
    if (Best->Wanted < 0 || Best->Distance > ViewReach)
    {
        DropScene(W, *Best);
        PushChange(W, SBR_WORLD_TILE_REMOVED, Best->Key, 0, UINT32_MAX);
        return true;
    }
    sbr_svo* Coarse = nullptr;
    const int32_t Target = std::max(Best->Wanted, Best->Level + 1);
    if (CutTile(W, *Best->Scene, Target - Best->Level, &Coarse)) return false;
    SetScene(W, *Best, Coarse, Target);
    return true;
}

// Evicts tiles beyond the view distance plus twice the prefetch margin (edited ones once written).
void Evict(sbr_world& W, const Scan& S, double DeadlineMs)
{
    const double Far = W.Desc.ViewDistance + 2 * W.Prefetch;
    for (auto It = W.Tiles.begin(); It != W.Tiles.end();)
    {
        TileState& T = *It->second;
        if (T.Seen == W.Serial) { ++It; continue; }
        T.Wanted = -1;
        T.Distance = TileDistance(W, S.Eye, T.Key);
        if (T.Distance <= Far || T.SourceBusy || (DeadlineMs > 0 && ThreadMs() > DeadlineMs)) { ++It; continue; }
        if (T.Dirty && (!W.Store || WriteTile(W, T) != SBR_OK)) { ++It; continue; }
        if (T.Queued && !T.Scene) { ++It; continue; } // its job's result is dropped when it comes
        if (T.Scene)
        {
            DropScene(W, T);
            PushChange(W, SBR_WORLD_TILE_REMOVED, T.Key, 0, UINT32_MAX);
        }
        if (T.Queued) { ++It; continue; }
        It = W.Tiles.erase(It);
    }
}

// Rebuilds the queue: missing tiles first, then refinements (in view first, largest voxels on
// screen first, one level a job, as many as the refinement limit leaves room for), then
// downgrades of tiles finer than wanted; near the budget, downgrades first and no refinements.
void Queue(sbr_world& W, const Scan& S)
{
    {
        std::lock_guard<std::mutex> G(W.Lock);
        for (const Job& J : W.Pending)
        {
            auto It = W.Tiles.find(J.Key);
            if (It != W.Tiles.end())
            {
                It->second->Queued = false;
                It->second->SourceBusy = false;
            }
        }
        W.Pending.clear();
    }
    const double Limit = double(W.Mem.Limit());
    W.RefineLimit = std::min(0.8 * Limit, W.RefineLimit + 0.01 * Limit);
    const double Used = double(W.Mem.Used());
    const bool Refine = Used < W.RefineLimit;
    const bool Pressure = Used > 0.9 * Limit;
    std::vector<Job> Jobs, Refines;
    for (TileState* T : S.InRange)
    {
        if (T->Queued || T->Failures >= 3) continue;
        if (!T->Scene) // at most the distance's level: the view's refinements share the budget
            Jobs.push_back(Job{T->Key, std::max(T->Wanted, LevelFor(W, T->Distance)), T->Epoch, T->Distance});
        else if (T->Level > T->Wanted && Refine && !T->Dirty)
            Refines.push_back(Job{T->Key, T->Level - 1, T->Epoch, (T->InView ? 1e15 : 2e15) + RefineOrder(*T)});
        else if (T->Level < T->Wanted && !T->Dirty)
        {
            Job J{T->Key, T->Wanted, T->Epoch, (Pressure ? -1e15 : 3e15) - T->Distance};
            J.Source = T->Scene;
            J.SourceLevel = T->Level;
            Jobs.push_back(J);
        }
        else if (Pressure && !T->Dirty && T->Level < W.Coarsest && !T->InView)
        {
            Job J{T->Key, T->Level + 1, T->Epoch, -1e15 + 1e12 - T->Distance};
            J.Source = T->Scene;
            J.SourceLevel = T->Level;
            Jobs.push_back(J);
        }
    }
    // Refinements in their order while what they are expected to add (a level finer holds about
    // four times the bytes) keeps the world below the refinement limit.
    std::sort(Refines.begin(), Refines.end(), [](const Job& A, const Job& B) { return A.Priority < B.Priority; });
    double Expected = Used;
    for (const Job& J : Refines)
    {
        Expected += 3.0 * double(W.Tiles[J.Key]->Bytes);
        if (Expected > W.RefineLimit) break;
        Jobs.push_back(J);
    }
    std::sort(Jobs.begin(), Jobs.end(), [](const Job& A, const Job& B) { return A.Priority > B.Priority; });
    for (const Job& J : Jobs)
    {
        TileState& T = *W.Tiles[J.Key];
        T.Queued = true;
        T.SourceBusy = J.Source != nullptr;
    }
    std::lock_guard<std::mutex> G(W.Lock);
    W.Pending = std::move(Jobs);
    W.WorkReady.notify_all();
}

// Every tile within Reach resident at least at the coarsest level, before returning.
sbr_result EnsureRing(sbr_world& W, const Scan& S, double Reach, const char* Function)
{
    for (;;)
    {
        TakeResults(W, 0);
        std::vector<TileState*> Missing;
        for (TileState* T : S.InRange)
            if (!T->Scene && T->Distance <= Reach) Missing.push_back(T);
        if (Missing.empty()) return SBR_OK;
        TileState* Here = nullptr;
        for (TileState* T : Missing)
            if (!T->Queued) { Here = T; break; }
        Job J{};
        bool Have = false;
        if (Here)
        {
            J = Job{Here->Key, W.Coarsest, Here->Epoch, 0};
            Have = true;
        }
        else
        {
            Have = Steal(W, J, [&](const Job& P) {
                auto It = W.Tiles.find(P.Key);
                return It != W.Tiles.end() && !It->second->Scene && !P.Source;
            });
            if (Have) W.Tiles[J.Key]->Queued = false;
        }
        if (!Have)
        {
            WaitForWork(W);
            continue;
        }
        const sbr_result R = RunHere(W, J);
        if (R == SBR_ERROR_OUT_OF_MEMORY && !FreeSomething(W, W.Desc.ViewDistance + W.Prefetch))
        {
            size_t Resident = 0;
            for (TileState* T : S.InRange) Resident += T->Scene ? 1 : 0;
            return Fail(SBR_ERROR_OUT_OF_MEMORY,
                        "%s: the coarsest level of the %zu tiles within the view distance does not fit the budget of "
                        "%llu bytes (%zu built, %llu bytes held; raise BudgetBytes, shorten ViewDistance or coarsen "
                        "Lod.CoarsestLevel)",
                        Function, Missing.size() + Resident, (unsigned long long)W.Mem.Limit(), Resident,
                        (unsigned long long)W.Mem.Used());
        }
        if (R && R != SBR_ERROR_OUT_OF_MEMORY)
        {
            TileState& T = *W.Tiles[J.Key];
            if (T.Failures >= 3)
                return Fail(R, "%s: tile (%lld, %lld, %lld) cannot be built: %s", Function, (long long)J.Key.X,
                            (long long)J.Key.Y, (long long)J.Key.Z, SBR_GetLastError());
        }
    }
}

} // namespace

void Install(sbr_world& W, JobResult& R)
{
    auto It = W.Tiles.find(R.J.Key);
    TileState* S = It == W.Tiles.end() ? nullptr : It->second.get();
    // A tile has at most one job in flight (Queued): this was it.
    if (S)
    {
        S->Queued = false;
        if (R.J.Source) S->SourceBusy = false;
    }
    if (R.Corrupt)
    {
        if (S) S->Corrupt = true;
        {
            std::lock_guard<std::mutex> G(W.StatsLock);
            ++W.Stats.CorruptTiles;
        }
        ReportError(W, SBR_ERROR_CORRUPT, R.Message, R.J.Key);
    }
    if (R.Code)
    {
        if (R.Code == SBR_ERROR_OUT_OF_MEMORY)
        {
            std::lock_guard<std::mutex> G(W.StatsLock);
            ++W.Stats.BuildRetries;
            W.RefineLimit = std::min(W.RefineLimit, 0.9 * double(W.Mem.Used()));
        }
        else
        {
            if (S) ++S->Failures;
            ReportError(W, R.Code, R.Message, R.J.Key);
        }
        return;
    }
    if (!R.J.Source)
    {
        std::lock_guard<std::mutex> G(W.StatsLock);
        if (R.Loaded) ++W.Stats.TilesLoaded;
        else
        {
            ++W.Stats.TilesGenerated;
            W.Stats.VoxelsGenerated += R.Voxels;
            W.Stats.GenerateMsTotal += R.Ms;
        }
    }
    const bool Accept = S && S->Epoch == R.J.Epoch && !S->SourceBusy &&
                        (!S->Scene || R.J.Level < S->Level || (R.J.Source && R.J.Source == S->Scene && !S->Dirty));
    if (!Accept)
    {
        Retire(W, R.Scene);
        R.Scene = nullptr;
        return;
    }
    SetScene(W, *S, R.Scene, R.J.Level);
    R.Scene = nullptr;
}

sbr_result WriteTile(sbr_world& W, TileState& S)
{
    if (!S.Dirty || !S.Scene) return SBR_OK;
    if (!W.Store) return Fail(SBR_ERROR_UNSUPPORTED, "world: no store to write tile to");
    const sbr_result R = W.Store->Write(S.Key, S.Scene);
    if (R)
    {
        ReportError(W, R, SBR_GetLastError(), S.Key);
        return R;
    }
    MarkDirty(W, S, false);
    return SBR_OK;
}

void MarkDirty(sbr_world& W, TileState& S, bool Dirty)
{
    if (S.Dirty == Dirty) return;
    S.Dirty = Dirty;
    if (Dirty) ++W.DirtyCount;
    else --W.DirtyCount;
}

sbr_result RequireFull(sbr_world& W, TileCoord Key, TileState** Out)
{
    TileState* S = &Entry(W, Key);
    *Out = S;
    // A downgrade in flight reads the scene: take it off the queue, or let it finish, first.
    while (S->SourceBusy)
    {
        bool Pending = false;
        {
            std::lock_guard<std::mutex> G(W.Lock);
            for (size_t I = 0; I < W.Pending.size(); ++I)
                if (SameTile(W.Pending[I].Key, Key))
                {
                    W.Pending.erase(W.Pending.begin() + ptrdiff_t(I));
                    Pending = true;
                    break;
                }
        }
        if (Pending)
        {
            S->SourceBusy = false;
            S->Queued = false;
            break;
        }
        WaitForWork(W);
        TakeResults(W, 0);
    }
    if (S->Scene && S->Level == 0) return SBR_OK;
    // Out of memory frees the least useful tile and tries again, for as long as there is one to
    // free: each FreeSomething drops a tile or coarsens one a level, so the loop ends (a coarse
    // tile frees little, and a full tile may need hundreds of them).
    for (;;)
    {
        JobResult R = RunJob(W, Job{Key, 0, S->Epoch, 0});
        if (R.Code == SBR_ERROR_OUT_OF_MEMORY && FreeSomething(W, W.Desc.ViewDistance + W.Prefetch)) continue;
        const sbr_result Code = R.Code;
        const std::string Message = R.Message;
        Install(W, R);
        if (Code) return Fail(Code, "%s", Message.c_str());
        if (!(S->Scene && S->Level == 0))
            return Fail(SBR_ERROR_INTERNAL, "world: tile (%lld, %lld, %lld) did not reach full resolution",
                        (long long)Key.X, (long long)Key.Y, (long long)Key.Z);
        return SBR_OK;
    }
}

void RefreshStats(sbr_world& W)
{
    sbr_world_stats N{};
    for (int L = 0; L <= 20; ++L)
    {
        N.TilesPerLevel[L] = W.LevelTiles[L];
        N.TilesResident += W.LevelTiles[L];
    }
    N.DirtyTiles = W.DirtyCount;
    {
        std::lock_guard<std::mutex> G(W.Lock);
        N.TilesQueued = W.Pending.size();
        N.TilesBuilding = W.Running;
    }
    std::lock_guard<std::mutex> G(W.StatsLock);
    sbr_world_stats& S = W.Stats;
    S.TilesResident = N.TilesResident;
    std::copy(std::begin(N.TilesPerLevel), std::end(N.TilesPerLevel), std::begin(S.TilesPerLevel));
    S.DirtyTiles = N.DirtyTiles;
    S.TilesQueued = N.TilesQueued;
    S.TilesBuilding = N.TilesBuilding;
    S.ResidentBytes = W.Mem.Used();
    S.ResidentBytesMax = W.Mem.Peak();
    S.BudgetBytes = W.Mem.Limit();
    if (W.Store)
    {
        S.StoreBytes = W.Store->StoreBytes();
        S.CorruptTiles = std::max<uint64_t>(S.CorruptTiles, W.Store->CorruptTiles());
    }
}

sbr_result Update(sbr_world& W, const sbr_world_camera& Camera, bool Settle, const char* Function)
{
    const double Start = ThreadMs();
    // A settle holds the workers and runs every job here, one after another, once the one in
    // flight is installed: the refinements the budget admits then depend only on the world's
    // state and the camera, never on timing, so that equal worlds settle to equal tiles.
    struct Hold
    {
        sbr_world& W;
        bool On;
        Hold(sbr_world& World, bool Settle) : W(World), On(Settle)
        {
            if (!On) return;
            std::unique_lock<std::mutex> G(W.Lock);
            W.Hold = true;
            while (W.Running || W.Reaping) W.WorkDone.wait(G);
            G.unlock();
            DestroyRetired(W);
        }
        ~Hold()
        {
            if (!On) return;
            std::lock_guard<std::mutex> G(W.Lock);
            W.Hold = false;
            W.WorkReady.notify_all();
        }
    } Held(W, Settle);
    // A settle starts from the full refinement limit: what an earlier update's failed build
    // lowered it to (timing) never decides what the camera settles to.
    if (Settle) W.RefineLimit = 0.8 * double(W.Mem.Limit());
    // The work that can wait for the next update (installing results, evicting) stops at half
    // the time budget, leaving the rest to the survey, the queue and the statistics.
    const double Deadline = Settle ? 0 : Start + 0.5 * W.UpdateBudgetMs;
    sbr_world_camera Cam = Camera;
    if (!Normalise(Cam.Eye)) return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: the camera's eye offset is not finite", Function);
    TakeResults(W, Deadline);
    // Creation and a jump farther than the view distance build the ring out to the prefetch
    // margin, so that the frames after it find the tiles they move towards already there.
    bool Jump = !W.HaveCamera;
    if (W.HaveCamera)
    {
        const LocalPos A = Localise(W.Camera.Eye, W.T), B = Localise(Cam.Eye, W.T);
        double D2 = 0;
        const int64_t DT[3] = {B.Tile.X - A.Tile.X, B.Tile.Y - A.Tile.Y, B.Tile.Z - A.Tile.Z};
        for (int K = 0; K < 3; ++K)
        {
            const double D = double(DT[K]) * double(W.Side) + (B.L[K] - A.L[K]);
            D2 += D * D;
        }
        Jump = !(std::sqrt(D2) <= W.Desc.ViewDistance);
    }
    Scan S = Survey(W, Cam);
    W.Camera = Cam;
    W.HaveCamera = true;
    Evict(W, S, Deadline);
    Queue(W, S);
    // Tiles within the view distance that are absent (a camera jump, creation, or a camera that
    // outran the prefetch margin) are built now: a frame never shows a hole.
    if (sbr_result R = EnsureRing(W, S, W.Desc.ViewDistance + (Jump ? W.Prefetch : 0), Function)) return R;
    if (Settle)
    {
        for (;;)
        {
            TakeResults(W, 0);
            S = Survey(W, Cam);
            Evict(W, S, 0);
            Queue(W, S);
            if (sbr_result R = EnsureRing(W, S, W.Desc.ViewDistance, Function)) return R;
            Job J{};
            if (Steal(W, J, [](const Job&) { return true; }))
            {
                TileState& T = *W.Tiles[J.Key];
                T.Queued = false;
                T.SourceBusy = false;
                RunHere(W, J);
                continue;
            }
            bool Idle;
            {
                std::lock_guard<std::mutex> G(W.Lock);
                Idle = W.Running == 0 && W.Pending.empty() && W.Done.empty();
            }
            if (Idle) break;
            WaitForWork(W);
        }
    }
    RefreshStats(W);
    std::lock_guard<std::mutex> G(W.StatsLock);
    ++W.Stats.Updates;
    W.Stats.LastUpdateMs = ThreadMs() - Start;
    return SBR_OK;
}

} // namespace world
} // namespace sbr
