// The GPU copy following the world: its change events (a tile added at a new level, removed, a
// block edited), the pending levels and the per-update budget.
//
// The budget is of bytes (UploadBudgetBytes) and of thread CPU time, the world's own mechanism:
// the sends that can wait stop at half the world's UpdateBudgetMs, as the world's own work that
// can wait does (on a software renderer every copy is work of the calling thread, so bytes alone
// do not bound the time). A block is never split, so an update may go one block past either.
//
// A tile the world holds a new scene for gets a Next level: its places in the pool, then its
// blocks sent in order, as many as the budget lets each update, while the kernel keeps drawing the
// Shown level; once every block is sent (and those an edit changed meanwhile are sent again) Next
// becomes Shown and the old level's space is freed. Tiles within the view distance that have no
// Shown level go first and regardless of the budget, so a frame never has a hole; the others go
// nearest first, a tile with no level (the world's prefetch past the view distance) counted as
// near as its distance past the view distance's edge, so that it is there before the view reaches it. An edit of
// a tile whose scene is the one shown rewrites its changed blocks in place, all in the same update
// (so no frame sees half an edit); one that outgrew the tile's run of blocks uploads the tile
// anew as a Next. An eviction frees the tile's space; nothing else is sent again. A tile that must
// go (every pending one, with no budget) and finds no room, while the pool would hold every
// resident tile's scene, has the pool laid out anew: every tile's scene placed and sent again, so
// that pieces of free space never keep a resident tile off the GPU.
#include "world_gpu/world_gpu.h"

#include "core/error.h"

#include <algorithm>

namespace sbr {
namespace wgpu {
namespace {

using world::TileState;

const TileState* Resident(const sbr_world& W, const TileCoord& K)
{
    const auto It = W.Tiles.find(K);
    return It != W.Tiles.end() && It->second->Scene ? It->second.get() : nullptr;
}

// Starts over with the tile's current scene: the Next in progress is dropped.
void Restart(sbr_world_render_data& D, GpuTile& G)
{
    ReleaseLevel(D, G.Next);
    G.NeedNext = true;
    G.NextSent = 0;
    G.Resend.clear();
    G.Edited.clear();
}

void Apply(sbr_world_render_data& D, const sbr_world_change& C)
{
    const TileCoord K{C.Tile.X, C.Tile.Y, C.Tile.Z};
    auto It = D.Tiles.find(K);
    switch (C.Kind)
    {
    case SBR_WORLD_TILE_ADDED:
    {
        if (It == D.Tiles.end()) It = D.Tiles.emplace(K, GpuTile{}).first;
        It->second.Key = K;
        Restart(D, It->second);
        break;
    }
    case SBR_WORLD_TILE_REMOVED:
        if (It == D.Tiles.end()) break;
        ReleaseLevel(D, It->second.Shown);
        ReleaseLevel(D, It->second.Next);
        D.Tiles.erase(It);
        break;
    case SBR_WORLD_TILE_EDITED:
    {
        if (It == D.Tiles.end()) break;
        GpuTile& G = It->second;
        if (G.NeedNext) break; // the upload to come reads the edited scene
        if (G.Next.Level >= 0)
        {
            if (C.Block != UINT32_MAX && C.Block < G.NextSent) G.Resend.insert(C.Block);
        }
        else G.Edited.insert(C.Block); // UINT32_MAX: the root
        break;
    }
    }
}

// The world's resident set against the copy's tiles, when the events do not say it all: at
// creation (the tiles resident before the sink was attached) and after the sink overflowed.
void Reconcile(sbr_world_render_data& D, const sbr_world& W)
{
    for (const auto& KV : W.Tiles)
    {
        if (!KV.second->Scene || D.Tiles.count(KV.first)) continue;
        GpuTile& G = D.Tiles[KV.first];
        G.Key = KV.first;
        G.NeedNext = true;
    }
    for (auto It = D.Tiles.begin(); It != D.Tiles.end();)
    {
        if (Resident(W, It->first))
        {
            ++It;
            continue;
        }
        ReleaseLevel(D, It->second.Shown);
        ReleaseLevel(D, It->second.Next);
        It = D.Tiles.erase(It);
    }
}

struct Sender
{
    sbr_world_render_data& D;
    const char* Function;
    sbr_world_gpu_stats& St;
    double Deadline; // thread CPU ms past which the sends that can wait stop (0: none)
    uint32_t FenceWaits = 0;

    // Whether the budget (bytes and time) is spent.
    bool Spent() const { return St.BytesUploaded >= D.Budget || (Deadline > 0 && world::ThreadMs() > Deadline); }

    // Block B of Scene into level L (its places made to fit first); false: no room in the pool.
    sbr_result Send(const sbr_svo& Scene, GpuLevel& L, uint32_t B, bool& Room)
    {
        // Every tile has the world's channel table, which the pool's streams were laid out for.
        if (Scene.HasColour != D.Rd->HasColour || Scene.HasNormal != D.Rd->HasNormal ||
            1 + Scene.UserChannels() != D.Rd->Streams || (Scene.UserChannels() && gl::ChannelLayoutOf(Scene) != D.Rd->Layout))
            return Fail(SBR_ERROR_INTERNAL,
                        "%s: a tile's scene has other channels than the world's GPU copy holds (%u user channels; "
                        "colour %d, normal %d)",
                        Function, Scene.UserChannels(), int(Scene.HasColour), int(Scene.HasNormal));
        Room = FitBlock(D, *Scene.Blocks[B], L, B);
        if (!Room) return SBR_OK;
        ++St.BlocksUploaded;
        return gl::PutBlock(*D.Rd, Function, *Scene.Blocks[B], DestOf(D, L, B), L.Places[B], St.BytesUploaded, FenceWaits);
    }
};

// An edit of the shown scene: its changed blocks (and any it gained) rewritten in place.
sbr_result SendEdits(Sender& S, GpuTile& G, const sbr_svo& Scene)
{
    const uint32_t NB = uint32_t(Scene.Blocks.size());
    if (NB > G.Shown.Cap)
    {
        Restart(S.D, G);
        return SBR_OK;
    }
    std::set<uint32_t> Blocks;
    for (uint32_t B : G.Edited)
        if (B < NB) Blocks.insert(B);
    for (uint32_t B = uint32_t(G.Shown.Places.size()); B < NB; ++B) Blocks.insert(B);
    G.Edited.clear();
    for (uint32_t B : Blocks)
    {
        bool Room = true;
        if (sbr_result E = S.Send(Scene, G.Shown, B, Room)) return E;
        if (!Room)
        {
            // No room for a grown block: the tile is uploaded anew once there is.
            Restart(S.D, G);
            return SBR_OK;
        }
    }
    RefreshRoot(G.Shown, Scene);
    return SBR_OK;
}

// Sends what Next still lacks, within the budget unless Must; completes it when all is sent.
sbr_result Advance(Sender& S, GpuTile& G, const TileState& T, bool Must)
{
    const sbr_svo& Scene = *T.Scene;
    const uint32_t NB = uint32_t(Scene.Blocks.size());
    if (G.Next.Level >= 0 && NB > G.Next.Cap) Restart(S.D, G);
    if (G.NeedNext)
    {
        // An edited tile gets spare blocks in its run, for edits that add blocks.
        const uint32_t Cap = LevelCap(NB, T.Dirty);
        if (!PlaceLevel(S.D, Scene, Cap, T.Dirty, G.Next))
        {
            G.Waiting = true;
            return SBR_OK;
        }
        G.Next.Level = T.Level;
        G.NeedNext = false;
        G.NextSent = 0;
        G.Resend.clear();
    }
    G.Waiting = false;
    while (G.NextSent < NB && (Must || !S.Spent()))
    {
        bool Room = true;
        if (sbr_result E = S.Send(Scene, G.Next, G.NextSent, Room)) return E;
        if (!Room)
        {
            G.Waiting = true;
            return SBR_OK;
        }
        ++G.NextSent;
    }
    if (G.NextSent < NB) return SBR_OK;
    for (uint32_t B : G.Resend)
    {
        bool Room = true;
        if (sbr_result E = S.Send(Scene, G.Next, B, Room)) return E;
        if (!Room)
        {
            G.Waiting = true;
            return SBR_OK;
        }
    }
    G.Resend.clear();
    RefreshRoot(G.Next, Scene);
    ReleaseLevel(S.D, G.Shown);
    G.Shown = std::move(G.Next);
    G.Next = GpuLevel{};
    ++S.St.TilesCompleted;
    return SBR_OK;
}

// Every tile's levels freed and its current scene placed again and sent, nearest first, into the
// emptied pool: the pool's free space in one piece again, for a tile that must go and found none.
sbr_result Repack(Sender& S)
{
    sbr_world_render_data& D = S.D;
    const sbr_world& W = *D.World;
    std::vector<std::pair<double, GpuTile*>> All;
    for (auto& KV : D.Tiles)
    {
        ReleaseLevel(D, KV.second.Shown);
        Restart(D, KV.second);
        All.emplace_back(Resident(W, KV.first)->Distance, &KV.second);
    }
    std::sort(All.begin(), All.end(), [](const std::pair<double, GpuTile*>& A, const std::pair<double, GpuTile*>& B) {
        return A.first < B.first;
    });
    for (const auto& P : All)
        if (sbr_result E = Advance(S, *P.second, *Resident(W, P.second->Key), true)) return E;
    return SBR_OK;
}

} // namespace

sbr_result Update(sbr_world_render_data& D, const char* Function, bool All, sbr_world_gpu_stats& St)
{
    const double T0 = world::ThreadMs();
    const sbr_world& W = *D.World;
    world::ChangeSink& Sink = *D.Sink;
    if (Sink.Overflow)
    {
        Sink.Overflow = false;
        Sink.Changes.clear();
        for (auto& KV : D.Tiles) Restart(D, KV.second);
        D.Reconciled = false;
    }
    while (!Sink.Changes.empty())
    {
        Apply(D, Sink.Changes.front());
        Sink.Changes.pop_front();
        ++St.ChangesTaken;
    }
    if (!D.Reconciled) Reconcile(D, W);
    D.Reconciled = true;

    Sender S{D, Function, St, All ? 0.0 : T0 + 0.5 * W.UpdateBudgetMs};
    std::vector<std::pair<double, GpuTile*>> Pending;
    for (auto It = D.Tiles.begin(); It != D.Tiles.end();)
    {
        GpuTile& G = It->second;
        const TileState* T = Resident(W, It->first);
        if (!T)
        {
            // Gone from the world without an event (none is missed, but a copy never draws a
            // tile the world lacks).
            ReleaseLevel(D, G.Shown);
            ReleaseLevel(D, G.Next);
            It = D.Tiles.erase(It);
            continue;
        }
        ++It;
        if (!G.Edited.empty() && !G.NeedNext && G.Next.Level < 0)
            if (sbr_result E = SendEdits(S, G, *T->Scene)) return E;
        if (G.NeedNext || G.Next.Level >= 0)
        {
            const double Past = T->Distance - W.Desc.ViewDistance;
            Pending.emplace_back(G.Shown.Level >= 0 ? T->Distance : Past <= 0 ? -1.0 : Past, &G);
        }
    }
    std::sort(Pending.begin(), Pending.end(), [](const std::pair<double, GpuTile*>& A, const std::pair<double, GpuTile*>& B) {
        return A.first < B.first;
    });
    for (const auto& P : Pending)
    {
        GpuTile& G = *P.second;
        const bool Must = All || P.first < 0;
        if (!Must && S.Spent()) break; // the tiles a frame may not miss came first
        if (sbr_result E = Advance(S, G, *Resident(W, G.Key), Must)) return E;
    }
    // A tile that had to go (all of them, for All) and found no room although the pool holds the
    // whole resident set: the free space is in pieces (or held by the levels it replaces), so the
    // pool is laid out anew.
    bool Stuck = false;
    for (const auto& P : Pending) Stuck = Stuck || (P.second->Waiting && (All || P.first < 0));
    if (Stuck && EmptyPoolHolds(D))
        if (sbr_result E = Repack(S)) return E;
    gl::FlushStaging(*D.Rd);
    if (sbr_result E = gl::CheckGl(*D.Rd, Function, "uploading the world's tiles")) return E;
    PoolStats(D, St);
    St.UpdateMs = world::ThreadMs() - T0;
    return SBR_OK;
}

} // namespace wgpu
} // namespace sbr
