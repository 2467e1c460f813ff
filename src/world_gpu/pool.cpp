// The world's tile pool (world_gpu.h): three first-fit allocators over the render data's heaps
// (pool block indices, records, far pointers after the meta directory), the places of a tile
// level's blocks, and the buffers grown to hold them.
//
// A level's blocks take one run of pool blocks (the kernel adds the run's start to the tile's own
// block indices); each block's records and far pointers take runs of their own, with room to grow
// in place (an eighth, plus four), so that an edit rewrites the block where it is. A run that an
// edit outgrows is replaced by one twice its size.
#include "world_gpu/world_gpu.h"

#include "core/error.h"

#include <algorithm>
#include <iterator>

namespace sbr {
namespace wgpu {

void RangeAlloc::Reset(uint64_t Capacity)
{
    Capacity_ = Capacity;
    Used_ = 0;
    Free_.clear();
    if (Capacity) Free_[0] = Capacity;
}

bool RangeAlloc::Alloc(uint64_t N, uint64_t& Out)
{
    Out = 0;
    if (N == 0) return true;
    for (auto It = Free_.begin(); It != Free_.end(); ++It)
    {
        if (It->second < N) continue;
        Out = It->first;
        const uint64_t Rest = It->second - N;
        Free_.erase(It);
        if (Rest) Free_[Out + N] = Rest;
        Used_ += N;
        return true;
    }
    return false;
}

void RangeAlloc::Release(uint64_t At, uint64_t N)
{
    if (N == 0) return;
    Used_ -= N;
    auto Next = Free_.lower_bound(At);
    if (Next != Free_.end() && At + N == Next->first)
    {
        N += Next->second;
        Next = Free_.erase(Next);
    }
    if (Next != Free_.begin())
    {
        auto Prev = std::prev(Next);
        if (Prev->first + Prev->second == At)
        {
            Prev->second += N;
            return;
        }
    }
    Free_[At] = N;
}

bool RangeAlloc::Consistent() const
{
    uint64_t End = 0, Sum = 0;
    bool First = true;
    for (const auto& KV : Free_)
    {
        if (KV.second == 0 || (!First && KV.first <= End) || KV.first + KV.second > Capacity_) return false;
        End = KV.first + KV.second;
        Sum += KV.second;
        First = false;
    }
    return Sum + Used_ == Capacity_;
}

namespace {

uint64_t WithRoom(uint64_t N) { return N + N / 8 + (N ? 4 : 0); }

uint32_t BlockBytes(const sbr_render_data& Rd) { return gl::BlockWords(Rd) * 4; }
uint32_t PerChunk(const sbr_render_data& Rd) { return uint32_t(Rd.Limit / BlockBytes(Rd)); }
uint64_t RecChunkWords(const sbr_render_data& Rd) { return Rd.Limit / 4; }

void SetRoot(GpuLevel& L, const sbr_svo& S)
{
    L.MaxDepth = S.MaxDepth;
    L.RootBlk = S.Root.Blk;
    L.RootSlot = S.Root.Slot;
    L.RootAttr[0] = S.HasColour ? S.RootAttr[0] : 0;
    L.RootAttr[1] = S.HasNormal ? S.RootAttr[1] : 0;
}

} // namespace

sbr_result InitPool(sbr_world_render_data& D, const char* Function, uint64_t PoolBytes)
{
    sbr_render_data& Rd = *D.Rd;
    Pool& P = D.P;
    const uint64_t MaxBlocks = uint64_t(PerChunk(Rd)) * gl::kMaxChunks;
    const uint64_t Blocks = PoolBytes ? std::min(MaxBlocks, std::max<uint64_t>(1, PoolBytes / BlockBytes(Rd))) : MaxBlocks;
    P.Blocks.Reset(Blocks);
    P.BlockChunksMax = uint32_t((Blocks + PerChunk(Rd) - 1) / PerChunk(Rd));
    const uint64_t MaxRecs = Rd.AttrStride ? RecChunkWords(Rd) * gl::kMaxChunks * 4 / Rd.AttrStride : 0;
    P.Records.Reset(PoolBytes && Rd.AttrStride ? std::min(MaxRecs, PoolBytes / Rd.AttrStride) : MaxRecs);
    P.RecChunksMax = Rd.AttrStride ? uint32_t((P.Records.Capacity() * Rd.AttrStride / 4 + RecChunkWords(Rd) - 1) /
                                              RecChunkWords(Rd))
                                   : 0;
    P.DirWords = 2 * Blocks;
    const uint64_t MetaWords = Rd.Limit / 4;
    if (P.DirWords + 16 > MetaWords)
        return Fail(SBR_ERROR_UNSUPPORTED, "%s: the pool's block directory (%llu words) does not fit a storage buffer",
                    Function, (unsigned long long)P.DirWords);
    const uint64_t MaxFar = (MetaWords - P.DirWords) / 2;
    P.Far.Reset(PoolBytes ? std::min(MaxFar, std::max<uint64_t>(16, PoolBytes / 8)) : MaxFar);
    uint32_t Grown = 0;
    return gl::Reserve(Rd, Function, Rd.Meta, (P.DirWords + 16) * 4, Rd.Limit, 0, Grown);
}

bool FitBlock(sbr_world_render_data& D, const sbr::Block& Blk, GpuLevel& L, uint32_t B)
{
    const sbr_render_data& Rd = *D.Rd;
    Pool& P = D.P;
    if (L.Places.size() <= B) L.Places.resize(B + 1);
    gl::BlockPlace& Pl = L.Places[B];
    if (Rd.AttrStride)
    {
        const uint64_t Recs = Blk.Records().size() / Rd.AttrStride;
        if (Recs > Pl.RecCap)
        {
            const uint64_t Cap = std::max(WithRoom(Recs), uint64_t(Pl.RecCap) * 2);
            uint64_t At = 0;
            if (!P.Records.Alloc(Cap, At)) return false;
            P.Records.Release(Pl.RecBase, Pl.RecCap);
            Pl.RecBase = uint32_t(At);
            Pl.RecCap = uint32_t(Cap);
        }
    }
    const uint64_t Far = Blk.FarPtrs.size();
    if (Far > Pl.FarCap || Pl.FarBase == 0)
    {
        const uint64_t Cap = Far > Pl.FarCap ? std::max(WithRoom(Far), uint64_t(Pl.FarCap) * 2) : Pl.FarCap;
        uint64_t At = 0;
        if (!P.Far.Alloc(Cap, At)) return false;
        if (Pl.FarBase) P.Far.Release((Pl.FarBase - P.DirWords) / 2, Pl.FarCap);
        Pl.FarBase = uint32_t(P.DirWords + 2 * At);
        Pl.FarCap = uint32_t(Cap);
    }
    return true;
}

void ReleaseLevel(sbr_world_render_data& D, GpuLevel& L)
{
    Pool& P = D.P;
    for (const gl::BlockPlace& Pl : L.Places)
    {
        P.Records.Release(Pl.RecBase, Pl.RecCap);
        if (Pl.FarBase) P.Far.Release((Pl.FarBase - P.DirWords) / 2, Pl.FarCap);
    }
    if (L.Cap) P.Blocks.Release(L.Base, L.Cap);
    L = GpuLevel{};
}

bool PlaceLevel(sbr_world_render_data& D, const sbr_svo& Scene, uint32_t Cap, GpuLevel& L)
{
    L = GpuLevel{};
    uint64_t At = 0;
    if (!D.P.Blocks.Alloc(Cap, At)) return false;
    L.Base = uint32_t(At);
    L.Cap = Cap;
    for (uint32_t B = 0; B < uint32_t(Scene.Blocks.size()); ++B)
        if (!FitBlock(D, *Scene.Blocks[B], L, B))
        {
            ReleaseLevel(D, L);
            return false;
        }
    SetRoot(L, Scene);
    return true;
}

void RefreshRoot(GpuLevel& L, const sbr_svo& Scene) { SetRoot(L, Scene); }

sbr_result ReserveBlock(sbr_world_render_data& D, const char* Function, const GpuLevel& L, uint32_t B)
{
    sbr_render_data& Rd = *D.Rd;
    uint32_t Grown = 0;
    // The block heap: the chunk of pool block Base + B, as far as that block.
    const uint32_t G = L.Base + B, PC = PerChunk(Rd), C = G / PC;
    if (Rd.BlockChunks.size() <= C) Rd.BlockChunks.resize(C + 1);
    const uint64_t ChunkBytes = uint64_t(PC) * BlockBytes(Rd);
    for (uint32_t K = 0; K <= C; ++K)
    {
        const uint64_t Need = K < C ? std::max<uint64_t>(Rd.BlockChunks[K].Bytes, 1) : uint64_t(G - C * PC + 1) * BlockBytes(Rd);
        if (sbr_result E = gl::Reserve(Rd, Function, Rd.BlockChunks[K], Need, ChunkBytes, Rd.BlockChunks[K].Bytes, Grown))
            return E;
    }
    const gl::BlockPlace& Pl = L.Places[B];
    if (Rd.AttrStride && Pl.RecCap)
    {
        const uint64_t EndWord = uint64_t(Pl.RecBase + Pl.RecCap) * (Rd.AttrStride / 4), CW = RecChunkWords(Rd);
        const uint32_t Chunks = uint32_t((EndWord + CW - 1) / CW);
        if (Rd.RecChunks.size() < Chunks) Rd.RecChunks.resize(Chunks);
        for (uint32_t K = 0; K < Chunks; ++K)
        {
            const uint64_t Need = K + 1 < Chunks ? CW : EndWord - uint64_t(K) * CW;
            if (sbr_result E = gl::Reserve(Rd, Function, Rd.RecChunks[K], std::max(Need * 4, Rd.RecChunks[K].Bytes), CW * 4,
                                           Rd.RecChunks[K].Bytes, Grown))
                return E;
        }
    }
    const uint64_t FarEnd = uint64_t(Pl.FarBase) + 2 * uint64_t(Pl.FarCap);
    return gl::Reserve(Rd, Function, Rd.Meta, std::max(FarEnd * 4, Rd.Meta.Bytes), Rd.Limit, Rd.Meta.Bytes, Grown);
}

void PoolStats(const sbr_world_render_data& D, sbr_world_gpu_stats& St)
{
    const sbr_render_data& Rd = *D.Rd;
    const Pool& P = D.P;
    St.PoolBytes = P.Blocks.Capacity() * BlockBytes(Rd) + P.Records.Capacity() * Rd.AttrStride + P.Far.Capacity() * 8;
    St.PoolUsedBytes = P.Blocks.Used() * BlockBytes(Rd) + P.Records.Used() * Rd.AttrStride + P.Far.Used() * 8;
    St.PoolFreeBytes = St.PoolBytes - St.PoolUsedBytes;
    St.GpuBytes = GpuBytes(D);
    St.TilesShown = St.TilesPending = St.TilesWaiting = 0;
    for (const auto& KV : D.Tiles)
    {
        const GpuTile& G = KV.second;
        if (G.Shown.Level >= 0) ++St.TilesShown;
        if (G.NeedNext || G.Next.Level >= 0) ++St.TilesPending;
        if (G.Waiting) ++St.TilesWaiting;
    }
}

} // namespace wgpu
} // namespace sbr
