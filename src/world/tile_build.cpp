// Building one tile: a level of the tile from the generator (the sampler build with the generator
// shifted to the tile, so every coordinate the build sees is tile-relative, or, for a generator
// that knows its height field, the height-field build from the tile's columns, which gives the
// same tree; a coarse level by the reduced build, which stores nothing below its leaves but sums
// them exactly as the full build does, so it equals the full tile cut at that depth for every
// generator; with user channels a coarse level is the full build cut, since its leaves' values are
// the reduction of the full tree below them), a coarse level of a
// resident or stored tile as its tree cut at a depth (nodes and interior records copied, so a
// level of an edited tile comes from the edited tile), and a worker's job (store, then generator).
#include "world/world.h"

#include "build/build_internal.h"
#include "build/channel_fill.h"
#include "core/error.h"
#include "core/scene.h"

#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <vector>

namespace sbr {
namespace world {

namespace {

// The generator seen from one tile: boxes of the tile's scene shifted to world voxels.
struct TileSampler
{
    const sbr_world_generator* G;
    const void* Data;
    int64_t O[3];
    sbr_world_box Shift(sbr_box B) const
    {
        return sbr_world_box{{O[0] + B.Min.X, O[1] + B.Min.Y, O[2] + B.Min.Z}, int64_t(B.Size)};
    }
};

sbr_shape_class ShapeFn(sbr_box B, const sbr_svo*, const void* U)
{
    const auto* S = static_cast<const TileSampler*>(U);
    return S->G->Shape(S->Shift(B), S->Data);
}
void ChildrenFn(sbr_box B, const sbr_svo*, const void* U, uint8_t* Occ, uint8_t* Full)
{
    const auto* S = static_cast<const TileSampler*>(U);
    S->G->Children(S->Shift(B), S->Data, Occ, Full);
}
sbrv3 ColourFn(sbr_box B, const sbr_svo*, const void* U)
{
    const auto* S = static_cast<const TileSampler*>(U);
    return S->G->Colour(S->Shift(B), S->Data);
}
sbrv3 NormalFn(sbr_box B, const sbr_svo*, const void* U)
{
    const auto* S = static_cast<const TileSampler*>(U);
    return S->G->Normal(S->Shift(B), S->Data);
}
// One user channel's sampler seen from the tile.
struct TileValues
{
    const TileSampler* S;
    sbr_world_value_fn Fn;
};
void ValueFn(sbr_box B, const sbr_svo*, const void* U, sbr_value* Out)
{
    const auto* V = static_cast<const TileValues*>(U);
    V->Fn(V->S->Shift(B), V->S->Data, Out);
}

// The cut: a post-order walk of the source tree down to the cut depth, emitting the same sibling
// arrays (masks and records copied; below the cut every occupied octant becomes a leaf) into one
// build stream, which the build's packer lays out in blocks.
template <bool Attrs>
struct Cutter
{
    const sbr_svo& Src;
    uint32_t Cut; // depth of the new leaves
    build::Stream& St;
    const build::Emitter& E;

    void Records(NodeRef R, uint32_t Occ, build::NodeOut<Attrs>& Out) const
    {
        if constexpr (Attrs)
        {
            uint32_t Rank = 0;
            for (uint32_t Oct = 0; Oct < 8; ++Oct)
            {
                if (!(Occ >> Oct & 1u)) continue;
                uint32_t C = 0, N = 0;
                const uint8_t* A = Src.Attr(R, Oct);
                if (Src.HasColour) std::memcpy(&C, A + Src.ColourOffset, 4);
                if (Src.HasNormal) std::memcpy(&N, A + Src.NormalOffset, 4);
                Out.Col[Rank] = C;
                Out.Nrm[Rank] = N;
                ++Rank;
            }
        }
        else
        {
            (void)R;
            (void)Occ;
            (void)Out;
        }
    }

    void Node(NodeRef R, uint32_t Depth, build::NodeOut<Attrs>& Out) const
    {
        const uint32_t Word = Src.Node(R);
        const uint32_t Occ = OccupiedMask(Word);
        uint32_t Leaf = LeafMask(Word);
        if (Depth + 1 >= Cut) Leaf = Occ;
        const uint32_t NonLeaf = Occ & ~Leaf & 0xFFu;
        build::NodeOut<Attrs> Kids[8];
        uint32_t NK = 0;
        if (NonLeaf)
        {
            NodeRef First = Src.FirstChildOf(R, Word);
            for (uint32_t Oct = 0; Oct < 8; ++Oct)
            {
                if (!(NonLeaf >> Oct & 1u)) continue;
                NodeRef C{First.Blk, First.Slot + PopCount(NonLeaf & ((1u << Oct) - 1u))};
                Node(C, Depth + 1, Kids[NK++]);
            }
        }
        Out.Masks = (Leaf & 0xFFu) | (Occ << 8);
        Out.Child = 0;
        Records(R, Occ, Out);
        if (NK) Out.Child = E.PushSiblings<Attrs>(St, Kids, NK);
    }
};

template <bool Attrs>
void CutInto(const sbr_svo& Src, uint32_t Cut, sbr_svo& Dst)
{
    Memory* M = &Dst.Mem;
    build::StreamSet Set(M);
    Vec<build::Region> Regions{HookAllocator<build::Region>(M)};
    build::Stream& St = *Set.New();
    build::NodeOut<Attrs> Root{};
    const bool NonEmpty = OccupiedMask(Src.Node(Src.Root)) != 0;
    build::Emitter E{Src.HasColour, Src.HasNormal};
    if (NonEmpty) Cutter<Attrs>{Src, Cut, St, E}.Node(Src.Root, 0, Root);
    build::PackScene<Attrs>(Dst, Set.Streams, Regions, Root, NonEmpty, E, Dst.AttrStride / 4, 1);
    Dst.RootAttr[0] = Src.RootAttr[0];
    Dst.RootAttr[1] = Src.RootAttr[1];
    if (Dst.Channels) build::CopyChannels(Dst, Src);
}

} // namespace

double ThreadMs()
{
    timespec T{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &T);
    return double(T.tv_sec) * 1e3 + double(T.tv_nsec) * 1e-6;
}

sbr_result GenerateTile(sbr_world& W, TileCoord Tile, int32_t Level, sbr_svo** Out, uint64_t* Voxels)
{
    *Out = nullptr;
    const sbr_world_generator& G = W.Desc.Generator;
    const sbr_world_box Box{{Tile.X * W.Side, Tile.Y * W.Side, Tile.Z * W.Side}, W.Side};
    const sbr_allocator Hooks = W.Mem.Hooks();
    const void* Data = G.UserData;
    void* TileData = nullptr;
    if (G.BeginTile)
    {
        TileData = G.BeginTile(Box, G.UserData, &Hooks);
        if (!TileData)
            return Fail(SBR_ERROR_OUT_OF_MEMORY, "world: the generator could not prepare tile (%lld, %lld, %lld)",
                        (long long)Tile.X, (long long)Tile.Y, (long long)Tile.Z);
        Data = TileData;
    }
    TileSampler S{&G, Data, {Box.Min.X, Box.Min.Y, Box.Min.Z}};
    sbr_scene_desc D{};
    D.ScaleExponent = int32_t(W.T);
    D.MaxDepth = W.T;
    D.Shape = sbr_shape_sampler{ShapeFn, G.Children ? ChildrenFn : nullptr, &S};
    if (G.Colour) D.Colour = sbr_data_sampler{ColourFn, &S};
    if (G.Normal) D.Normal = sbr_data_sampler{NormalFn, &S};
    // User channels: sampled at full resolution; a coarse level is cut from that build below.
    const uint32_t Users = uint32_t(W.ChannelDescs.size());
    std::vector<TileValues> Values(Users);
    std::vector<sbr_value_sampler> Samplers(Users);
    for (uint32_t K = 0; K < Users; ++K)
    {
        Values[K] = TileValues{&S, G.Values ? G.Values[K] : nullptr};
        Samplers[K] = sbr_value_sampler{Values[K].Fn ? ValueFn : nullptr, &Values[K]};
    }
    D.Channels = Users ? W.ChannelDescs.data() : nullptr;
    D.ChannelCount = Users;
    D.ChannelSamplers = Users ? Samplers.data() : nullptr;
    const uint32_t BuildLevel = Users ? 0u : uint32_t(Level);
    D.VoxelSize = 1.0;
    D.Threads = 1;
    D.Allocator = Hooks;
    build::HeightField Field;
    const bool Columns = TileData && TileHeightField(G, TileData, &Field);
    double Represented = 0;
    sbr_result R = CreateReducedScene(D, BuildLevel, Out, Columns ? &Field : nullptr, &Represented);
    if (G.EndTile && TileData) G.EndTile(TileData, G.UserData, &Hooks);
    if (R) return R;
    if (Voxels)
    {
        *Voxels = uint64_t(Represented);
        if (!(*Out)->AttrStride)
        {
            sbr_scene_stats St{};
            SBR_GetSceneStats(*Out, &St);
            *Voxels = St.Voxels << (3 * BuildLevel); // a coarse voxel stands for 8^Level
        }
    }
    if (BuildLevel != uint32_t(Level))
    {
        sbr_svo* Full = *Out;
        *Out = nullptr;
        R = CutTile(W, *Full, Level, Out);
        SBR_DestroyScene(Full);
        if (R) return R;
    }
    return SBR_OK;
}

sbr_result CutTile(sbr_world& W, const sbr_svo& Full, int32_t Level, sbr_svo** Out)
{
    *Out = nullptr;
    if (Level < 0 || uint32_t(Level) >= Full.MaxDepth)
        return Fail(SBR_ERROR_INTERNAL, "world: cut level %d outside 0..%u", Level, Full.MaxDepth - 1);
    return Guard("world: cutting a tile", [&]() -> sbr_result {
        SceneParams P{Full.MaxDepth - uint32_t(Level), int32_t(Full.MaxDepth), sbr_dvec3{0, 0, 0},
                      Full.VoxelSize * std::ldexp(1.0, Level), W.Mem.Hooks(), Full.HasColour, Full.HasNormal};
        P.SizedBlocks = true;
        SceneOwner Own(NewScene(P));
        if (Full.Channels) AttachChannels(*Own.S, Full.Channels->Table);
        if (Own.S->AttrStride) CutInto<true>(Full, P.MaxDepth, *Own.S);
        else CutInto<false>(Full, P.MaxDepth, *Own.S);
        *Out = Own.Release();
        return SBR_OK;
    });
}

JobResult RunJob(sbr_world& W, const Job& J)
{
    JobResult R;
    R.J = J;
    const double T0 = ThreadMs();
    sbr_svo* Full = nullptr;
    bool Owned = true;
    uint64_t Charged = 0;
    if (J.Source)
    {
        Full = const_cast<sbr_svo*>(J.Source);
        Owned = false;
    }
    else if (W.Store)
    {
        std::string Error;
        sbr_svo* Loaded = nullptr;
        switch (W.Store->Read(J.Key, &Loaded, &Error))
        {
        case TileReadStatus::kLoaded:
        {
            // The store's scene lives outside the budget's hooks: charge it while it is held.
            sbr_scene_stats St{};
            SceneBytes(*Loaded, St);
            if (!W.Mem.Charge(St.TotalBytes))
            {
                SBR_DestroyScene(Loaded);
                R.Code = SBR_ERROR_OUT_OF_MEMORY;
                R.Message = "world: a stored tile does not fit the budget now";
                return R;
            }
            Charged = St.TotalBytes;
            Full = Loaded;
            R.Loaded = true;
            break;
        }
        case TileReadStatus::kCorrupt:
            R.Corrupt = true;
            R.Message = Error;
            break;
        case TileReadStatus::kFailed:
            R.Code = SBR_ERROR_IO;
            R.Message = Error;
            return R;
        case TileReadStatus::kMissing:
            break;
        }
    }
    if (!Full)
    {
        // Generated at the job's level directly (the reduction of the full tile, exactly).
        R.Code = GenerateTile(W, J.Key, J.Level, &R.Scene, &R.Voxels);
        if (R.Code) R.Message = SBR_GetLastError();
        R.Ms = ThreadMs() - T0;
        return R;
    }
    // Level 0 from the store is copied into the budget; a generated full tile is kept as is.
    const int32_t Rel = J.Level - (J.Source ? J.SourceLevel : 0);
    if (Rel > 0 || R.Loaded)
    {
        R.Code = CutTile(W, *Full, Rel, &R.Scene);
        if (R.Code) R.Message = SBR_GetLastError();
        if (Owned) SBR_DestroyScene(Full);
    }
    else
    {
        R.Scene = Full;
    }
    if (Charged) W.Mem.Release(Charged);
    R.Ms = ThreadMs() - T0;
    return R;
}

} // namespace world
} // namespace sbr
