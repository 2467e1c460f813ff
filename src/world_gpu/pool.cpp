// The world's tile pool (world_gpu.h): allocators over the render data's heaps (pool block indices,
// node runs of the block-heap buffers, channel-heap words, far pointers after the meta directory),
// the places of a tile level's blocks, and the heaps' buffers, every one made whole when the pool is
// created.
//
// The pool's bytes (PoolBytes, or 7/8 of the world's memory budget) are split between the heaps as
// the tiles resident at creation need them (node runs given an eighth more, for the ends of the
// buffers that no run straddles, far pointers four times as much), so no buffer grows or is made
// while tiles arrive: no frame pays for an
// allocation or a GPU copy of a buffer. A level's blocks take one run of pool blocks (the kernel
// adds the run's start to the tile's own block indices); each block's node run, streams and far
// pointers take runs of their own, exact for a tile never edited and with room to grow in place (an
// eighth, plus four) for an edited one, so that an edit rewrites the block where it is. A run that
// an edit outgrows is replaced by one twice its size.
#include "world_gpu/world_gpu.h"

#include "core/error.h"

#include <algorithm>
#include <cstring>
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
    // Best fit (the lowest of the smallest runs that hold N): the large free runs stay whole for
    // the large runs a full block's records need.
    auto Best = Free_.end();
    for (auto It = Free_.begin(); It != Free_.end(); ++It)
        if (It->second >= N && (Best == Free_.end() || It->second < Best->second))
        {
            Best = It;
            if (It->second == N) break;
        }
    if (Best == Free_.end()) return false;
    Out = Best->first;
    const uint64_t Rest = Best->second - N;
    Free_.erase(Best);
    if (Rest) Free_[Out + N] = Rest;
    Used_ += N;
    return true;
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

uint64_t RecChunkWords(const sbr_render_data& Rd) { return Rd.Limit / 4; }
// Words of a node run with room for Cap slots (a multiple of 8): the nodes, and with records the
// rank directory's word per group of 8.
uint64_t RunWords(const sbr_render_data& Rd, uint32_t Cap) { return uint64_t(Cap) + (Rd.HasRecords ? Cap / 8 : 0); }
// Directory entries the pool has room for.
constexpr uint64_t kMaxPoolBlocks = uint64_t(1) << 16;

void SetRoot(GpuLevel& L, const sbr_svo& S)
{
    L.MaxDepth = S.MaxDepth;
    L.RootBlk = S.Root.Blk;
    L.RootSlot = S.Root.Slot;
    L.RootAttr[0] = S.HasColour ? S.RootAttr[0] : 0;
    L.RootAttr[1] = S.HasNormal ? S.RootAttr[1] : 0;
    // The kernel's channels are the world's table, which every tile has (the built-ins first).
    const uint32_t Channels = ChannelsOf(S).Count;
    L.RootValues.assign(size_t(Channels) * 4, 0u);
    for (uint32_t C = 0; C < Channels; ++C)
    {
        ChannelValue V;
        ReadChannelValue(S, C, kNoRecordBlock, 0, V);
        std::memcpy(&L.RootValues[size_t(C) * 4], V.Bytes, 16);
    }
}

uint64_t NodeWordsUsed(const Pool& P)
{
    uint64_t N = 0;
    for (const RangeAlloc& A : P.Nodes) N += A.Used();
    return N;
}

// A run of Words words of the block heap, in the first buffer with room.
bool AllocNodes(Pool& P, uint64_t Words, uint32_t& Out)
{
    for (size_t C = 0; C < P.Nodes.size(); ++C)
    {
        uint64_t At = 0;
        if (P.Nodes[C].Alloc(Words, At))
        {
            Out = uint32_t(C * P.NodeChunkWords + At);
            return true;
        }
    }
    return false;
}

void ReleaseNodes(Pool& P, uint32_t Word, uint64_t Words)
{
    if (!Words) return;
    P.Nodes[Word / P.NodeChunkWords].Release(Word % P.NodeChunkWords, Words);
}

// Words of a node run with room for Used slots: exact (whole groups of 8) or with room to grow.
uint32_t NodeRunCap(uint32_t Used, bool Room)
{
    const uint64_t Want = Room ? WithRoom(std::max(Used, 1u)) : std::max(Used, 1u);
    return uint32_t(std::min<uint64_t>(sbr::kEntriesPerBlock, (Want + 7) & ~uint64_t(7)));
}

// What a level of every resident tile's scene takes in an empty pool, placed as PlaceLevel places
// it (an edited tile with its room).
struct Need
{
    uint64_t NodeWords = 0, NodeRunMax = 0, RecWords = 0, FarSlots = 0, Blocks = 0;
};

Need NeedOf(const sbr_render_data& Rd, const sbr_world& W)
{
    Need N;
    for (const auto& KV : W.Tiles)
        if (const sbr_svo* S = KV.second->Scene)
        {
            const bool Room = KV.second->Dirty;
            auto Sized = [Room](uint64_t K) { return Room ? WithRoom(K) : K; };
            N.Blocks += LevelCap(uint32_t(S->Blocks.size()), Room);
            for (const sbr::Block* B : S->Blocks)
            {
                const uint64_t Run = RunWords(Rd, NodeRunCap(std::min<uint32_t>(B->NextFreeSlot, sbr::kEntriesPerBlock), Room));
                N.NodeWords += Run;
                N.NodeRunMax = std::max(N.NodeRunMax, Run);
                if (Rd.HasRecords)
                    for (uint32_t St = 0; St < Rd.Streams && St < B->Streams.Count(); ++St)
                        N.RecWords += Sized((B->Streams[St].Bytes.size() + 3) / 4);
                N.FarSlots += Sized(B->FarPtrs.size());
            }
        }
    return N;
}

// Makes buffer B whole at Bytes bytes.
sbr_result MakeBuffer(sbr_render_data& Rd, const char* Function, gl::GpuBuffer& B, uint64_t Bytes)
{
    uint32_t Grown = 0;
    return gl::Reserve(Rd, Function, B, Bytes, Bytes, 0, Grown);
}

} // namespace

sbr_result InitPool(sbr_world_render_data& D, const char* Function, uint64_t PoolBytes, bool Exact)
{
    sbr_render_data& Rd = *D.Rd;
    const sbr_world& W = *D.World;
    Pool& P = D.P;
    const uint64_t LimitWords = Rd.Limit / 4;
    const uint64_t Entry = gl::DirWords(Rd, true);
    const uint64_t Blocks = std::min(kMaxPoolBlocks, (LimitWords / 2) / Entry);
    P.Blocks.Reset(Blocks);
    P.DirWords = Entry * Blocks;
    P.NodeChunkWords = LimitWords;
    // What the resident tiles take (an edited one with its room): the split of the pool's bytes.
    const Need N = NeedOf(Rd, W);
    double NodeBytes = 4.0 * double(N.NodeWords), RecBytes = 4.0 * double(N.RecWords), FarBytes = 8.0 * double(N.FarSlots);
    NodeBytes *= 1.125;
    FarBytes *= 4;
    if (NodeBytes + RecBytes == 0) (Rd.HasRecords ? RecBytes : NodeBytes) = 1;
    if (!Rd.HasRecords) RecBytes = 0;
    const uint64_t Exactly = uint64_t((NodeBytes + RecBytes + FarBytes) * 1.0625);
    const uint64_t Total = std::max<uint64_t>(Exact ? Exactly : PoolBytes ? PoolBytes : W.Mem.Limit() / 8 * 7, 64 << 10);
    // Far pointers: their share, at least 1/256 of the pool and 4 KiB, within meta after the directory.
    const uint64_t MaxFar = (LimitWords - P.DirWords) / 2;
    const uint64_t Far = std::min(MaxFar, std::max<uint64_t>({512, Total / 256 / 8, uint64_t(FarBytes / 8)}));
    const double Rest = double(Total > Far * 8 ? Total - Far * 8 : 0);
    const uint64_t MaxNodes = P.NodeChunkWords * gl::kMaxChunks;
    const uint64_t MaxRecs = Rd.HasRecords ? RecChunkWords(Rd) * gl::kMaxChunks : 0;
    P.NodeWordsMax = std::min(MaxNodes, std::max<uint64_t>(1024, uint64_t(Rest * NodeBytes / (NodeBytes + RecBytes) / 4)));
    P.Records.Reset(Rd.HasRecords ? std::min(MaxRecs, std::max<uint64_t>(1024, uint64_t(Rest * RecBytes / (NodeBytes + RecBytes) / 4))) : 0);
    P.Far.Reset(Far);
    // Every buffer now, whole.
    P.Nodes.clear();
    Rd.BlockChunks.clear();
    for (uint64_t At = 0; At < P.NodeWordsMax; At += P.NodeChunkWords)
    {
        const uint64_t Words = std::min(P.NodeChunkWords, P.NodeWordsMax - At);
        P.Nodes.emplace_back();
        P.Nodes.back().Reset(Words);
        Rd.BlockChunks.emplace_back();
        if (sbr_result E = MakeBuffer(Rd, Function, Rd.BlockChunks.back(), Words * 4)) return E;
    }
    Rd.RecChunks.clear();
    const uint64_t CW = RecChunkWords(Rd);
    for (uint64_t At = 0; At < P.Records.Capacity(); At += CW)
    {
        Rd.RecChunks.emplace_back();
        if (sbr_result E = MakeBuffer(Rd, Function, Rd.RecChunks.back(), std::min(CW, P.Records.Capacity() - At) * 4)) return E;
    }
    return MakeBuffer(Rd, Function, Rd.Meta, (P.DirWords + 2 * Far) * 4);
}

bool FitBlock(sbr_world_render_data& D, const sbr::Block& Blk, GpuLevel& L, uint32_t B)
{
    const sbr_render_data& Rd = *D.Rd;
    Pool& P = D.P;
    if (L.Places.size() <= B)
    {
        L.Places.resize(B + 1);
        L.NodeWord.resize(B + 1, 0);
        L.NodeCap.resize(B + 1, 0);
    }
    const uint32_t Used = std::min<uint32_t>(Blk.NextFreeSlot, sbr::kEntriesPerBlock);
    if (Used > L.NodeCap[B] || (Used == 0 && L.NodeCap[B] == 0))
    {
        // Whole groups of 8: the rank directory's reads of a group stay inside the run. A run an
        // edit outgrew doubles.
        const uint32_t Cap = L.NodeCap[B] ? std::min<uint32_t>(sbr::kEntriesPerBlock, std::max(NodeRunCap(Used, true), 2 * L.NodeCap[B]))
                                          : NodeRunCap(Used, L.Room);
        uint32_t Word = 0;
        if (!AllocNodes(P, RunWords(Rd, Cap), Word)) return false;
        ReleaseNodes(P, L.NodeWord[B], RunWords(Rd, L.NodeCap[B]));
        L.NodeWord[B] = Word;
        L.NodeCap[B] = Cap;
    }
    gl::BlockPlace& Pl = L.Places[B];
    Pl.Streams.resize(Rd.Streams);
    if (Rd.HasRecords)
        for (uint32_t St = 0; St < Rd.Streams; ++St)
        {
            const uint64_t Words = (Blk.Streams[St].Bytes.size() + 3) / 4;
            gl::StreamPlace& SP = Pl.Streams[St];
            if (Words <= SP.CapWords) continue;
            const uint64_t Cap = SP.CapWords ? std::max(WithRoom(Words), uint64_t(SP.CapWords) * 2) : L.Room ? WithRoom(Words) : Words;
            uint64_t At = 0;
            if (!P.Records.Alloc(Cap, At)) return false;
            P.Records.Release(SP.BaseWord, SP.CapWords);
            SP.BaseWord = uint32_t(At);
            SP.CapWords = uint32_t(Cap);
        }
    const uint64_t Far = Blk.FarPtrs.size();
    if (Far > Pl.FarCap || Pl.FarBase == 0)
    {
        const uint64_t Cap = Pl.FarBase == 0 ? (L.Room ? WithRoom(Far) : Far) : std::max(WithRoom(Far), uint64_t(Pl.FarCap) * 2);
        uint64_t At = 0;
        if (!P.Far.Alloc(Cap, At)) return false;
        if (Pl.FarBase) P.Far.Release((Pl.FarBase - P.DirWords) / 2, Pl.FarCap);
        Pl.FarBase = uint32_t(P.DirWords + 2 * At);
        Pl.FarCap = uint32_t(Cap);
    }
    return true;
}

uint32_t LevelCap(uint32_t Blocks, bool Room) { return std::max<uint32_t>(1, Room ? Blocks + Blocks / 4 + 1 : Blocks); }

bool EmptyPoolHolds(const sbr_world_render_data& D)
{
    const Pool& P = D.P;
    const Need N = NeedOf(*D.Rd, *D.World);
    // Node runs never straddle two buffers: each buffer may leave less than one run unused.
    uint64_t NodeRoom = 0;
    for (const RangeAlloc& A : P.Nodes) NodeRoom += A.Capacity() > N.NodeRunMax ? A.Capacity() - N.NodeRunMax : 0;
    return N.NodeWords <= NodeRoom && N.RecWords <= P.Records.Capacity() && N.FarSlots <= P.Far.Capacity() &&
           N.Blocks <= P.Blocks.Capacity();
}

void ReleaseLevel(sbr_world_render_data& D, GpuLevel& L)
{
    Pool& P = D.P;
    for (size_t B = 0; B < L.Places.size(); ++B)
    {
        const gl::BlockPlace& Pl = L.Places[B];
        for (const gl::StreamPlace& SP : Pl.Streams) P.Records.Release(SP.BaseWord, SP.CapWords);
        if (Pl.FarBase) P.Far.Release((Pl.FarBase - P.DirWords) / 2, Pl.FarCap);
        ReleaseNodes(P, L.NodeWord[B], RunWords(*D.Rd, L.NodeCap[B]));
    }
    if (L.Cap) P.Blocks.Release(L.Base, L.Cap);
    L = GpuLevel{};
}

bool PlaceLevel(sbr_world_render_data& D, const sbr_svo& Scene, uint32_t Cap, bool Room, GpuLevel& L)
{
    L = GpuLevel{};
    L.Room = Room;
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

gl::BlockDest DestOf(const sbr_world_render_data& D, const GpuLevel& L, uint32_t B)
{
    const sbr_render_data& Rd = *D.Rd;
    const uint64_t CW = D.P.NodeChunkWords, W = L.NodeWord[B];
    gl::BlockDest Dest;
    Dest.Chunk = &Rd.BlockChunks[W / CW];
    Dest.NodeByte = (W % CW) * 4;
    Dest.DirectoryByte = Dest.NodeByte + uint64_t(L.NodeCap[B]) * 4;
    Dest.DirWord = uint64_t(L.Base + B) * gl::DirWords(Rd, true);
    Dest.Runs = true;
    Dest.NodeWord = uint32_t(W);
    Dest.NodeCap = L.NodeCap[B];
    return Dest;
}

void PoolStats(const sbr_world_render_data& D, sbr_world_gpu_stats& St)
{
    const Pool& P = D.P;
    St.PoolBytes = P.NodeWordsMax * 4 + P.Records.Capacity() * 4 + P.Far.Capacity() * 8;
    St.PoolUsedBytes = NodeWordsUsed(P) * 4 + P.Records.Used() * 4 + P.Far.Used() * 8;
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
