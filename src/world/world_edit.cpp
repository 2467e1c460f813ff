// Edits and full-resolution queries across tiles: every touched tile is brought to full
// resolution first (RequireFull), then the edit runs tile by tile on the tiles' scenes (the edit
// module's all-or-nothing calls); where an edit spans several tiles or several calls, each touched
// tile is copied first (into the budget) and every tile is restored from its copy on a failure,
// so the whole call is all or nothing. Successful edits mark the tiles dirty and list the changed
// blocks as change events.
#include "world/world.h"

#include "core/error.h"
#include "core/scene.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <map>
#include <vector>

namespace sbr {
namespace world {
namespace {

bool Less(const TileCoord& A, const TileCoord& B) { return CoordLess()(A, B); }

bool InLayers(const sbr_world& W, int64_t Y)
{
    const int64_t T = FloorDiv(Y, W.Side);
    return T >= W.Desc.MinTileY && T < W.Desc.MinTileY + int64_t(W.Desc.TileLayers);
}

TileCoord TileOf(const sbr_world& W, const sbr_lvec3& V)
{
    return TileCoord{FloorDiv(V.X, W.Side), FloorDiv(V.Y, W.Side), FloorDiv(V.Z, W.Side)};
}

sbr_ivec3 LocalOf(const sbr_world& W, const TileCoord& T, const sbr_lvec3& V)
{
    return sbr_ivec3{int32_t(V.X - T.X * W.Side), int32_t(V.Y - T.Y * W.Side), int32_t(V.Z - T.Z * W.Side)};
}

// The edited tiles' change events (their scenes' change lists, taken).
void Publish(sbr_world& W, TileState& S)
{
    sbr_change_info Info{};
    if (SBR_TakeChanges(S.Scene, nullptr, 0, &Info) != SBR_OK) return;
    std::vector<sbr_block_change> Ch(size_t(Info.ChangedBlocks));
    if (SBR_TakeChanges(S.Scene, Ch.data(), Ch.size(), &Info) != SBR_OK) return;
    if (Info.Relaid)
    {
        PushChange(W, SBR_WORLD_TILE_ADDED, S.Key, 0, UINT32_MAX);
        return;
    }
    uint32_t Last = UINT32_MAX;
    for (const sbr_block_change& C : Ch)
        if (C.Block != Last) PushChange(W, SBR_WORLD_TILE_EDITED, S.Key, 0, Last = C.Block);
    if (Info.RootChanged) PushChange(W, SBR_WORLD_TILE_EDITED, S.Key, 0, UINT32_MAX);
}

// Runs Edit(Scene, Tile) on every tile in Keys at full resolution, all or nothing; with Border, a
// remove's exposed normals at tile borders are re-derived across them (its tiles join Keys).
sbr_result EditTiles(sbr_world& W, const char* Fn, std::vector<TileCoord> Keys,
                     const std::function<sbr_result(sbr_svo*, const TileCoord&)>& Edit, bool ManyCalls,
                     BorderNormals* Border = nullptr)
{
    if (Border)
    {
        const std::vector<TileCoord> More = Border->Tiles();
        Keys.insert(Keys.end(), More.begin(), More.end());
        ManyCalls = true; // the repair paints tiles after their edit
    }
    std::sort(Keys.begin(), Keys.end(), Less);
    Keys.erase(std::unique(Keys.begin(), Keys.end(), SameTile),
               Keys.end());
    std::vector<TileState*> Tiles;
    struct Unpin
    {
        std::vector<TileState*>& T;
        ~Unpin()
        {
            for (TileState* S : T) S->Pinned = false;
        }
    } U{Tiles};
    for (const TileCoord& K : Keys)
    {
        TileState* S = nullptr;
        if (sbr_result R = RequireFull(W, K, &S)) return Fail(R, "%s: %s", Fn, WithoutPrefix(SBR_GetLastError(), Fn));
        S->Pinned = true;
        Tiles.push_back(S);
    }
    if (Border)
        if (sbr_result R = Border->Snapshot()) return Fail(R, "%s: %s", Fn, SBR_GetLastError());
    // Copies for the rollback: every tile when one tile takes several calls, else all but the
    // last (a single call on one scene is all or nothing by itself).
    const size_t Copies = ManyCalls ? Tiles.size() : Tiles.size() - (Tiles.empty() ? 0 : 1);
    std::vector<sbr_svo*> Saved(Tiles.size(), nullptr);
    auto FreeSaved = [&]() {
        for (sbr_svo*& P : Saved)
        {
            SBR_DestroyScene(P);
            P = nullptr;
        }
    };
    for (size_t I = 0; I < Copies; ++I)
        if (sbr_result R = CutTile(W, *Tiles[I]->Scene, 0, &Saved[I]))
        {
            FreeSaved();
            return Fail(R, "%s: no memory to make the edit undoable: %s", Fn, SBR_GetLastError());
        }
    // Restores the tiles [0, Upto) from their copies and fails with R.
    auto Undo = [&](size_t Upto, sbr_result R) {
        const std::string Message = SBR_GetLastError();
        for (size_t J = 0; J < Upto && J < Copies; ++J)
        {
            SBR_DestroyScene(Tiles[J]->Scene);
            Tiles[J]->Scene = Saved[J];
            Saved[J] = nullptr;
            PushChange(W, SBR_WORLD_TILE_ADDED, Tiles[J]->Key, 0, UINT32_MAX);
        }
        FreeSaved();
        return Fail(R, "%s: %s", Fn, Message.c_str());
    };
    for (size_t I = 0; I < Tiles.size(); ++I)
    {
        const sbr_result R = Edit(Tiles[I]->Scene, Tiles[I]->Key);
        // Restore every tile edited so far (and this one, when it took several calls).
        if (R != SBR_OK) return Undo(ManyCalls ? I + 1 : I, R);
    }
    if (Border)
        if (sbr_result R = Border->Apply()) return Undo(Tiles.size(), R);
    FreeSaved();
    for (TileState* S : Tiles)
    {
        MarkDirty(W, *S, true);
        S->Epoch = ++W.EpochCounter;
        Publish(W, *S);
    }
    RefreshStats(W);
    return SBR_OK;
}

sbr_result CheckVoxel(const sbr_world& W, const char* Fn, const sbr_lvec3& V)
{
    if (!InLayers(W, V.Y))
        return Fail(SBR_ERROR_OUT_OF_RANGE, "%s: voxel y %lld is outside the world's tile layers", Fn, (long long)V.Y);
    return SBR_OK;
}

// A single-voxel edit (Edit: the scene call on the tile's scene and the voxel in it) that removes
// nothing.
sbr_result OneVoxel(sbr_world* W, const char* Fn, const sbr_lvec3& Voxel,
                    const std::function<sbr_result(sbr_svo*, sbr_ivec3)>& Edit)
{
    if (!W) return Fail(SBR_ERROR_NULL_POINTER, "%s: World is NULL", Fn);
    if (sbr_result R = CheckVoxel(*W, Fn, Voxel)) return R;
    const TileCoord T = TileOf(*W, Voxel);
    return EditTiles(*W, Fn, {T}, [&](sbr_svo* S, const TileCoord&) { return Edit(S, LocalOf(*W, T, Voxel)); }, false);
}

enum class Op { Insert, Delete, Paint };

sbr_result Batch(sbr_world* W, const char* Fn, Op Kind, const sbr_lvec3* Voxels, size_t Count,
                 const sbr_voxel_values* Values, const sbr_batch_options* Options, sbr_batch_result* OutResult)
{
    if (!W) return Fail(SBR_ERROR_NULL_POINTER, "%s: World is NULL", Fn);
    if (OutResult) *OutResult = sbr_batch_result{};
    if (Count && !Voxels) return Fail(SBR_ERROR_NULL_POINTER, "%s: Voxels is NULL with Count %zu", Fn, Count);
    const bool Skip = Options && Options->SkipOutOfRange;
    sbr_voxel_values Val{};
    if (Values) Val = *Values;
    if (Val.ChannelCount > W->Table.Count)
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: Values->ChannelCount %u is over the world's %u channels", Fn,
                    Val.ChannelCount, W->Table.Count);
    if (Val.ChannelCount && !Val.Channels)
        return Fail(SBR_ERROR_NULL_POINTER, "%s: Values->Channels is NULL with ChannelCount %u", Fn, Val.ChannelCount);
    std::map<TileCoord, std::vector<size_t>, CoordLess> ByTile;
    uint64_t Skipped = 0;
    for (size_t I = 0; I < Count; ++I)
    {
        if (!InLayers(*W, Voxels[I].Y))
        {
            if (Skip) { ++Skipped; continue; }
            return Fail(SBR_ERROR_OUT_OF_RANGE, "%s: entry %zu (y %lld) is outside the world's tile layers", Fn, I,
                        (long long)Voxels[I].Y);
        }
        ByTile[TileOf(*W, Voxels[I])].push_back(I);
    }
    std::vector<TileCoord> Keys;
    for (auto& KV : ByTile) Keys.push_back(KV.first);
    // Each tile's entries in one batch call of its scene, in their order (so that the last of
    // repeated coordinates wins, and a delete refreshes the normals it exposes once).
    BorderNormals Border(*W);
    if (Kind == Op::Delete)
        for (const auto& KV : ByTile)
            for (size_t I : KV.second)
            {
                const int64_t P[3] = {Voxels[I].X, Voxels[I].Y, Voxels[I].Z};
                Border.AddRemoval(P, P);
            }
    uint64_t Changed = 0;
    auto Edit = [&](sbr_svo* Scene, const TileCoord& T) -> sbr_result {
        auto It = ByTile.find(T);
        if (It == ByTile.end()) return SBR_OK; // a tile the border repair reads
        const std::vector<size_t>& Ix = It->second;
        std::vector<sbr_ivec3> L(Ix.size());
        std::vector<uint32_t> Col(Val.Colours ? Ix.size() : 0);
        std::vector<sbrv3> Nrm(Val.Normals ? Ix.size() : 0);
        for (size_t J = 0; J < Ix.size(); ++J)
        {
            L[J] = LocalOf(*W, T, Voxels[Ix[J]]);
            if (Val.Colours) Col[J] = Val.Colours[Ix[J]];
            if (Val.Normals) Nrm[J] = Val.Normals[Ix[J]];
        }
        // Each given channel's values of the tile's entries, packed in their order.
        std::vector<std::vector<uint8_t>> Ch(Val.ChannelCount);
        std::vector<const void*> ChPtr(Val.ChannelCount, nullptr);
        for (uint32_t C = 0; C < Val.ChannelCount; ++C)
        {
            if (!Val.Channels[C]) continue;
            const size_t Bytes = ValueBytes(W->Table.Entries[C]);
            Ch[C].resize(Ix.size() * Bytes);
            for (size_t J = 0; J < Ix.size(); ++J)
                std::memcpy(Ch[C].data() + J * Bytes, static_cast<const uint8_t*>(Val.Channels[C]) + Ix[J] * Bytes, Bytes);
            ChPtr[C] = Ch[C].data();
        }
        sbr_voxel_values V{};
        V.Colours = Val.Colours ? Col.data() : nullptr;
        V.Normals = Val.Normals ? Nrm.data() : nullptr;
        V.Channels = Val.ChannelCount ? ChPtr.data() : nullptr;
        V.ChannelCount = Val.ChannelCount;
        sbr_batch_result R{};
        sbr_result Res;
        if (Kind == Op::Insert) Res = SBR_InsertVoxels(Scene, L.data(), L.size(), &V, nullptr, &R);
        else if (Kind == Op::Delete) Res = SBR_DeleteVoxels(Scene, L.data(), L.size(), nullptr, &R);
        else Res = SBR_PaintVoxels(Scene, L.data(), L.size(), &V, nullptr, &R);
        Changed += R.VoxelsChanged;
        return Res;
    };
    if (sbr_result R = EditTiles(*W, Fn, Keys, Edit, true, Kind == Op::Delete ? &Border : nullptr)) return R;
    if (OutResult)
    {
        OutResult->VoxelsChanged = Changed;
        OutResult->EntriesSkipped = Skipped;
    }
    return SBR_OK;
}

} // namespace
} // namespace world
} // namespace sbr

using namespace sbr;
using namespace sbr::world;

extern "C" {

SBR_API sbr_result SBR_WorldInsertVoxel(sbr_world* World, sbr_lvec3 Voxel, const sbr_voxel_attr* Attr)
{
    return Guard("SBR_WorldInsertVoxel", [&]() -> sbr_result {
        return OneVoxel(World, "SBR_WorldInsertVoxel", Voxel,
                        [&](sbr_svo* S, sbr_ivec3 L) { return SBR_InsertVoxel(S, L, Attr); });
    });
}

SBR_API sbr_result SBR_WorldInsertVoxelValues(sbr_world* World, sbr_lvec3 Voxel, const sbr_channel_value* Values,
                                              uint32_t Count)
{
    return Guard("SBR_WorldInsertVoxelValues", [&]() -> sbr_result {
        return OneVoxel(World, "SBR_WorldInsertVoxelValues", Voxel, [&](sbr_svo* S, sbr_ivec3 L) {
            return SBR_InsertVoxelValues(S, L, Values, Count);
        });
    });
}

SBR_API sbr_result SBR_WorldPaintVoxelValues(sbr_world* World, sbr_lvec3 Voxel, const sbr_channel_value* Values,
                                             uint32_t Count)
{
    return Guard("SBR_WorldPaintVoxelValues", [&]() -> sbr_result {
        return OneVoxel(World, "SBR_WorldPaintVoxelValues", Voxel, [&](sbr_svo* S, sbr_ivec3 L) {
            return SBR_PaintVoxelValues(S, L, Values, Count);
        });
    });
}

SBR_API sbr_result SBR_WorldDeleteVoxel(sbr_world* World, sbr_lvec3 Voxel)
{
    return Guard("SBR_WorldDeleteVoxel", [&]() -> sbr_result {
        if (!World) return Fail(SBR_ERROR_NULL_POINTER, "SBR_WorldDeleteVoxel: World is NULL");
        if (sbr_result R = CheckVoxel(*World, "SBR_WorldDeleteVoxel", Voxel)) return R;
        const TileCoord T = TileOf(*World, Voxel);
        BorderNormals Border(*World);
        const int64_t P[3] = {Voxel.X, Voxel.Y, Voxel.Z};
        Border.AddRemoval(P, P);
        return EditTiles(*World, "SBR_WorldDeleteVoxel", {T},
                         [&](sbr_svo* S, const TileCoord& K) {
                             return SameTile(K, T) ? SBR_DeleteVoxel(S, LocalOf(*World, T, Voxel)) : SBR_OK;
                         },
                         false, &Border);
    });
}

SBR_API sbr_result SBR_WorldApplyBrush(sbr_world* World, const sbr_world_brush* Brush, uint64_t* OutVoxelsChanged)
{
    return Guard("SBR_WorldApplyBrush", [&]() -> sbr_result {
        const char* Fn = "SBR_WorldApplyBrush";
        if (!World || !Brush) return Fail(SBR_ERROR_NULL_POINTER, "%s: %s is NULL", Fn, !World ? "World" : "Brush");
        if (OutVoxelsChanged) *OutVoxelsChanged = 0;
        sbr_brush B = Brush->Brush;
        const double VS = World->Desc.VoxelSize;
        if (B.World)
        {
            B.Centre = sbr_dvec3{B.Centre.X / VS, B.Centre.Y / VS, B.Centre.Z / VS};
            B.Radius /= VS;
            B.HalfExtent = sbr_dvec3{B.HalfExtent.X / VS, B.HalfExtent.Y / VS, B.HalfExtent.Z / VS};
            B.World = 0;
        }
        const double C[3] = {B.Centre.X, B.Centre.Y, B.Centre.Z};
        double Ext[3];
        if (B.Shape == SBR_BRUSH_SPHERE) Ext[0] = Ext[1] = Ext[2] = B.Radius;
        else
        {
            Ext[0] = B.HalfExtent.X;
            Ext[1] = B.HalfExtent.Y;
            Ext[2] = B.HalfExtent.Z;
        }
        for (int K = 0; K < 3; ++K)
            if (!std::isfinite(C[K]) || !std::isfinite(Ext[K]) || !(Ext[K] > 0) || Ext[K] > 1e6 || std::fabs(C[K]) > 1e12)
                return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: the brush's centre or size is not finite, positive or small enough", Fn);
        // The tiles the brush's box (with a voxel of margin for exposed neighbours) touches.
        const int64_t A[3] = {Brush->Anchor.X, Brush->Anchor.Y, Brush->Anchor.Z};
        int64_t Lo[3], Hi[3];
        for (int K = 0; K < 3; ++K)
        {
            Lo[K] = FloorDiv(A[K] + int64_t(std::floor(C[K] - Ext[K])) - 1, World->Side);
            Hi[K] = FloorDiv(A[K] + int64_t(std::ceil(C[K] + Ext[K])) + 1, World->Side);
        }
        Lo[1] = std::max(Lo[1], World->Desc.MinTileY);
        Hi[1] = std::min(Hi[1], World->Desc.MinTileY + int64_t(World->Desc.TileLayers) - 1);
        std::vector<TileCoord> Keys;
        for (int64_t Y = Lo[1]; Y <= Hi[1]; ++Y)
            for (int64_t Z = Lo[2]; Z <= Hi[2]; ++Z)
                for (int64_t X = Lo[0]; X <= Hi[0]; ++X) Keys.push_back(TileCoord{X, Y, Z});
        if (Keys.empty()) return SBR_OK;
        if (Keys.size() > 4096) return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: the brush spans %zu tiles (at most 4096)", Fn, Keys.size());
        uint64_t Changed = 0;
        auto Edit = [&](sbr_svo* S, const TileCoord& T) -> sbr_result {
            sbr_brush Local = B;
            Local.Centre = sbr_dvec3{double(A[0] - T.X * World->Side) + C[0], double(A[1] - T.Y * World->Side) + C[1],
                                     double(A[2] - T.Z * World->Side) + C[2]};
            uint64_t N = 0;
            const sbr_result R = SBR_ApplyBrush(S, &Local, &N);
            Changed += N;
            return R;
        };
        BorderNormals Border(*World);
        if (B.Op == SBR_BRUSH_REMOVE)
        {
            int64_t BLo[3], BHi[3];
            for (int K = 0; K < 3; ++K)
            {
                BLo[K] = A[K] + int64_t(std::floor(C[K] - Ext[K])) - 1;
                BHi[K] = A[K] + int64_t(std::ceil(C[K] + Ext[K])) + 1;
            }
            Border.AddRemoval(BLo, BHi);
        }
        if (sbr_result R = EditTiles(*World, Fn, Keys, Edit, false, B.Op == SBR_BRUSH_REMOVE ? &Border : nullptr))
            return R;
        if (OutVoxelsChanged) *OutVoxelsChanged = Changed;
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_WorldInsertVoxels(sbr_world* World, const sbr_lvec3* Voxels, size_t Count,
                                         const sbr_voxel_values* Values, const sbr_batch_options* Options,
                                         sbr_batch_result* OutResult)
{
    return Guard("SBR_WorldInsertVoxels", [&]() {
        return Batch(World, "SBR_WorldInsertVoxels", Op::Insert, Voxels, Count, Values, Options, OutResult);
    });
}

SBR_API sbr_result SBR_WorldDeleteVoxels(sbr_world* World, const sbr_lvec3* Voxels, size_t Count,
                                         const sbr_batch_options* Options, sbr_batch_result* OutResult)
{
    return Guard("SBR_WorldDeleteVoxels", [&]() {
        return Batch(World, "SBR_WorldDeleteVoxels", Op::Delete, Voxels, Count, nullptr, Options, OutResult);
    });
}

SBR_API sbr_result SBR_WorldPaintVoxels(sbr_world* World, const sbr_lvec3* Voxels, size_t Count,
                                        const sbr_voxel_values* Values, const sbr_batch_options* Options,
                                        sbr_batch_result* OutResult)
{
    return Guard("SBR_WorldPaintVoxels", [&]() {
        return Batch(World, "SBR_WorldPaintVoxels", Op::Paint, Voxels, Count, Values, Options, OutResult);
    });
}

SBR_API sbr_result SBR_WorldQueryVoxel(sbr_world* World, sbr_lvec3 Voxel, sbr_voxel_info* OutInfo)
{
    return Guard("SBR_WorldQueryVoxel", [&]() -> sbr_result {
        if (!World || !OutInfo) return Fail(SBR_ERROR_NULL_POINTER, "SBR_WorldQueryVoxel: %s is NULL", !World ? "World" : "OutInfo");
        *OutInfo = sbr_voxel_info{};
        if (sbr_result R = CheckVoxel(*World, "SBR_WorldQueryVoxel", Voxel)) return R;
        const TileCoord T = TileOf(*World, Voxel);
        TileState* S = nullptr;
        if (sbr_result R = RequireFull(*World, T, &S))
            return Fail(R, "SBR_WorldQueryVoxel: %s", WithoutPrefix(SBR_GetLastError(), "SBR_WorldQueryVoxel"));
        return SBR_QueryVoxel(S->Scene, LocalOf(*World, T, Voxel), OutInfo);
    });
}

SBR_API sbr_result SBR_WorldQueryVoxelValues(sbr_world* World, sbr_lvec3 Voxel, sbr_voxel_info* OutInfo,
                                             sbr_value* OutValues, uint32_t Capacity)
{
    return Guard("SBR_WorldQueryVoxelValues", [&]() -> sbr_result {
        const char* Fn = "SBR_WorldQueryVoxelValues";
        if (!World) return Fail(SBR_ERROR_NULL_POINTER, "%s: World is NULL", Fn);
        if (OutInfo) *OutInfo = sbr_voxel_info{};
        if (Capacity && !OutValues) return Fail(SBR_ERROR_NULL_POINTER, "%s: OutValues is NULL with Capacity %u", Fn, Capacity);
        if (Capacity < World->Table.Count)
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: Capacity %u is below the world's %u channels", Fn, Capacity,
                        World->Table.Count);
        if (sbr_result R = CheckVoxel(*World, Fn, Voxel)) return R;
        const TileCoord T = TileOf(*World, Voxel);
        TileState* S = nullptr;
        if (sbr_result R = RequireFull(*World, T, &S)) return Fail(R, "%s: %s", Fn, WithoutPrefix(SBR_GetLastError(), Fn));
        return SBR_QueryVoxelValues(S->Scene, LocalOf(*World, T, Voxel), OutInfo, OutValues, Capacity);
    });
}

SBR_API sbr_result SBR_WorldQueryVoxels(sbr_world* World, const sbr_lvec3* Voxels, size_t Count,
                                        const sbr_voxel_query_arrays* Out, const sbr_batch_options* Options,
                                        sbr_batch_result* OutResult)
{
    return Guard("SBR_WorldQueryVoxels", [&]() -> sbr_result {
        const char* Fn = "SBR_WorldQueryVoxels";
        if (!World || !Out) return Fail(SBR_ERROR_NULL_POINTER, "%s: %s is NULL", Fn, !World ? "World" : "Out");
        if (OutResult) *OutResult = sbr_batch_result{};
        if (Count && !Voxels) return Fail(SBR_ERROR_NULL_POINTER, "%s: Voxels is NULL with Count %zu", Fn, Count);
        const bool Skip = Options && Options->SkipOutOfRange;
        if (Out->ChannelCount > World->Table.Count)
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: Out->ChannelCount %u is over the world's %u channels", Fn,
                        Out->ChannelCount, World->Table.Count);
        if (Out->ChannelCount && !Out->Channels)
            return Fail(SBR_ERROR_NULL_POINTER, "%s: Out->Channels is NULL with ChannelCount %u", Fn, Out->ChannelCount);
        for (size_t I = 0; I < Count; ++I)
            if (!InLayers(*World, Voxels[I].Y) && !Skip)
                return Fail(SBR_ERROR_OUT_OF_RANGE, "%s: entry %zu (y %lld) is outside the world's tile layers", Fn, I,
                            (long long)Voxels[I].Y);
        uint64_t Skipped = 0;
        for (size_t I = 0; I < Count; ++I)
        {
            sbr_voxel_info V{};
            sbr_value Values[kMaxChannels] = {};
            if (InLayers(*World, Voxels[I].Y))
            {
                const TileCoord T = TileOf(*World, Voxels[I]);
                TileState* S = nullptr;
                if (sbr_result R = RequireFull(*World, T, &S)) return Fail(R, "%s: %s", Fn, WithoutPrefix(SBR_GetLastError(), Fn));
                if (sbr_result R = SBR_QueryVoxelValues(S->Scene, LocalOf(*World, T, Voxels[I]), &V, Values, kMaxChannels))
                    return R;
            }
            else ++Skipped;
            // An empty voxel reads as zero bytes in every channel.
            for (uint32_t C = 0; C < Out->ChannelCount; ++C)
                if (Out->Channels[C])
                {
                    const size_t Bytes = ValueBytes(World->Table.Entries[C]);
                    std::memcpy(static_cast<uint8_t*>(Out->Channels[C]) + I * Bytes, &Values[C], Bytes);
                }
            if (Out->Occupied) Out->Occupied[I] = uint8_t(V.Occupied);
            if (Out->Colours) Out->Colours[I] = V.Colour;
            if (Out->Normals) Out->Normals[I] = V.Normal;
            if (Out->Depths) Out->Depths[I] = uint8_t(V.Occupied ? V.Depth : 0);
        }
        if (OutResult) OutResult->EntriesSkipped = Skipped;
        return SBR_OK;
    });
}

} // extern "C"
