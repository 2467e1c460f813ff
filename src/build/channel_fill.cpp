// User-channel records of a built scene (channel_fill.h). The packed tree is walked depth first:
// a node's leaf octants take the leaf values, its other octants the reduction (ReduceValues) of
// the child node's records, weighted by the voxels each of those covers, rounded to float. The
// subtrees a few levels down are filled in parallel; they write disjoint records.
#include "build/channel_fill.h"
#include "core/bits.h"
#include "core/error.h"
#include "core/parallel.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <mutex>

namespace sbr {
namespace build {
namespace {

struct Filled
{
    float W[8]; // voxels under each occupied octant, in rank order
    double Voxels;
};

struct Filler
{
    sbr_svo& S;
    const LeafValues& Leaf;
    uint32_t Users, Builtins;
    uint32_t Stride[kMaxChannels];
    uint32_t TaskLevel;
    Vec<NodeRef> TaskNodes;
    Vec<sbr_box> TaskBoxes;
    Vec<Filled> TaskDone;
    size_t Next = 0;
    std::atomic<bool> Bad{false};
    std::mutex BadLock;
    uint32_t BadChannel = 0;
    sbr_box BadBox{};

    Filler(sbr_svo& Scene, const LeafValues& L)
        : S(Scene), Leaf(L), Users(Scene.UserChannels()), Builtins(Scene.Channels->Builtins),
          TaskLevel(Scene.MaxDepth >= 5 ? 3u : 0u), TaskNodes(HookAllocator<NodeRef>(&Scene.Mem)),
          TaskBoxes(HookAllocator<sbr_box>(&Scene.Mem)), TaskDone(HookAllocator<Filled>(&Scene.Mem))
    {
        for (uint32_t K = 0; K < Users; ++K) Stride[K] = ValueBytes(S.Channels->Table.Entries[Builtins + K]);
    }

    uint8_t* Dst(uint32_t Blk, uint32_t K, uint32_t Index) const
    {
        return S.Blocks[Blk]->Streams[K + 1].Bytes.data() + size_t(Index) * Stride[K];
    }

    static sbr_box ChildBox(const sbr_box& B, uint32_t I)
    {
        const int32_t H = B.Size / 2;
        return sbr_box{{B.Min.X + int32_t(I & 1) * H, B.Min.Y + int32_t(I >> 1 & 1) * H, B.Min.Z + int32_t(I >> 2) * H}, H};
    }

    // The nodes at TaskLevel, in depth-first order.
    void Collect(NodeRef R, const sbr_box& B, uint32_t Level)
    {
        if (Level == TaskLevel)
        {
            TaskNodes.push_back(R);
            TaskBoxes.push_back(B);
            return;
        }
        const uint32_t N = S.Node(R);
        for (uint32_t M = NonLeafMask(N); M; M &= M - 1)
        {
            const uint32_t I = LowBit32(M);
            Collect(S.Child(R, I), ChildBox(B, I), Level + 1);
        }
    }

    // The reduction of the child node C's records into record Index of block Blk, per channel.
    void Reduce(NodeRef C, const Filled& F, uint32_t Blk, uint32_t Index) const
    {
        const uint32_t Occ = OccupiedMask(S.Node(C));
        const uint32_t Count = PopCount(Occ);
        const uint32_t First = S.RecordIndex(C, LowBit32(Occ)); // a node's records are consecutive
        for (uint32_t K = 0; K < Users; ++K)
        {
            alignas(4) uint8_t In[kMaxReduceInputs * kMaxValueBytes];
            std::memcpy(In, Dst(C.Blk, K, First), size_t(Count) * Stride[K]);
            ReduceValues(S.Channels->Table.Entries[Builtins + K], In, F.W, Count, Dst(Blk, K, Index));
        }
    }

    // Fills the records of node R (box B, at Level) and everything below it. Top: the serial pass
    // over the levels above TaskLevel, which takes the task nodes' results instead of descending.
    Filled Fill(NodeRef R, const sbr_box& B, uint32_t Level, bool Top)
    {
        if (Top && Level == TaskLevel) return TaskDone[Next++];
        Filled Out{};
        const uint32_t N = S.Node(R);
        const uint32_t Occ = OccupiedMask(N), LeafBits = LeafMask(N);
        uint32_t Rank = 0;
        for (uint32_t M = Occ; M; M &= M - 1, ++Rank)
        {
            const uint32_t I = LowBit32(M);
            const sbr_box CB = ChildBox(B, I);
            const uint32_t Index = S.RecordIndex(R, I);
            double W;
            if (LeafBits >> I & 1u)
            {
                W = double(CB.Size) * double(CB.Size) * double(CB.Size);
                if (!Top && Bad.load(std::memory_order_relaxed)) continue;
                for (uint32_t K = 0; K < Users; ++K)
                    if (!Leaf.Value(CB, K, Dst(R.Blk, K, Index))) Report(K, CB);
            }
            else
            {
                const NodeRef C = S.Child(R, I);
                const Filled F = Fill(C, CB, Level + 1, Top);
                W = F.Voxels;
                Reduce(C, F, R.Blk, Index);
            }
            Out.W[Rank] = float(W);
            Out.Voxels += W;
        }
        return Out;
    }

    void Report(uint32_t K, const sbr_box& B)
    {
        std::lock_guard<std::mutex> L(BadLock);
        if (Bad.load()) return;
        BadChannel = K;
        BadBox = B;
        Bad.store(true);
    }
};

// One value per (block, stream) where every record of a user stream is equal.
void CollapseUniform(sbr_svo& S, uint32_t Threads)
{
    const uint32_t Users = S.UserChannels(), Builtins = S.Channels->Builtins;
    ParallelFor(S.Blocks.size(), Threads, [&](size_t Bi, uint32_t) {
        Block& B = *S.Blocks[Bi];
        for (uint32_t K = 0; K < Users; ++K)
        {
            RecordStream& St = B.Streams[K + 1];
            const size_t Stride = ValueBytes(S.Channels->Table.Entries[Builtins + K]);
            if (St.Bytes.size() < Stride) continue;
            bool Same = true;
            for (size_t O = Stride; Same && O < St.Bytes.size(); O += Stride)
                Same = std::memcmp(St.Bytes.data(), St.Bytes.data() + O, Stride) == 0;
            if (!Same) continue;
            St.Bytes.resize(Stride);
            St.Bytes.shrink_to_fit();
            St.Uniform = true;
        }
    });
}

// Gives every block of S a user stream per user channel, a value per record (zeros).
void AllocateUserStreams(sbr_svo& S)
{
    const uint32_t Users = S.UserChannels(), Builtins = S.Channels->Builtins;
    for (Block* B : S.Blocks)
    {
        const uint32_t Records = BlockRecordCount(S, *B);
        B->Streams.User.reserve(Users);
        for (uint32_t K = 0; K < Users; ++K)
        {
            B->Streams.User.emplace_back(&S.Mem);
            B->Streams.User.back().Bytes.resize(size_t(Records) * ValueBytes(S.Channels->Table.Entries[Builtins + K]));
        }
    }
}

// The lock-step walk of CopyChannels: node D of Dst and node R of Src hold the same octants.
struct Copier
{
    sbr_svo& Dst;
    const sbr_svo& Src;
    uint32_t Users, Builtins;
    uint32_t Stride[kMaxChannels];

    void Node(NodeRef D, NodeRef R) const
    {
        const uint32_t N = Dst.Node(D);
        for (uint32_t M = OccupiedMask(N); M; M &= M - 1)
        {
            const uint32_t I = LowBit32(M);
            const uint32_t To = Dst.RecordIndex(D, I), From = Src.RecordIndex(R, I);
            for (uint32_t K = 0; K < Users; ++K)
                std::memcpy(Dst.Blocks[D.Blk]->Streams[K + 1].Bytes.data() + size_t(To) * Stride[K],
                            Src.StreamValue(R.Blk, K + 1, Stride[K], From), Stride[K]);
        }
        for (uint32_t M = NonLeafMask(N); M; M &= M - 1)
        {
            const uint32_t I = LowBit32(M);
            Node(Dst.Child(D, I), Src.Child(R, I));
        }
    }
};

} // namespace

void CopyChannels(sbr_svo& Dst, const sbr_svo& Src)
{
    AllocateUserStreams(Dst);
    Copier C{Dst, Src, Dst.UserChannels(), Dst.Channels->Builtins, {}};
    for (uint32_t K = 0; K < C.Users; ++K) C.Stride[K] = ValueBytes(Dst.Channels->Table.Entries[C.Builtins + K]);
    for (uint32_t Ch = 0; Ch < Dst.Channels->Table.Count; ++Ch) Dst.Channels->Root[Ch] = Src.Channels->Root[Ch];
    if (Dst.Blocks.empty() || OccupiedMask(Dst.Node(Dst.Root)) == 0) return;
    C.Node(Dst.Root, Src.Root);
    CollapseUniform(Dst, 1);
}

sbr_result FillChannels(const char* Fn, sbr_svo& S, const LeafValues& Leaf, uint32_t Threads)
{
    Filler F(S, Leaf);
    AllocateUserStreams(S);
    const sbr_box Whole{{0, 0, 0}, int32_t(1) << S.MaxDepth};
    if (S.Blocks.empty() || OccupiedMask(S.Node(S.Root)) == 0) return SBR_OK; // the defaults stay
    F.Collect(S.Root, Whole, 0);
    F.TaskDone.resize(F.TaskNodes.size());
    ParallelFor(F.TaskNodes.size(), Threads, [&](size_t I, uint32_t) {
        F.TaskDone[I] = F.Fill(F.TaskNodes[I], F.TaskBoxes[I], F.TaskLevel, false);
    });
    const Filled Root = F.TaskLevel ? F.Fill(S.Root, Whole, 0, true) : F.TaskDone[0];
    if (F.Bad)
    {
        const Channel& C = S.Channels->Table.Entries[F.Builtins + F.BadChannel];
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: channel %u \"%s\" has a non-finite value in box (%d, %d, %d) size %d", Fn,
                    F.Builtins + F.BadChannel, C.Name, F.BadBox.Min.X, F.BadBox.Min.Y, F.BadBox.Min.Z, F.BadBox.Size);
    }
    // The root cell's value: the reduction of the root node's records.
    const uint32_t Occ = OccupiedMask(S.Node(S.Root));
    const uint32_t First = S.RecordIndex(S.Root, LowBit32(Occ));
    for (uint32_t K = 0; K < F.Users; ++K)
    {
        alignas(4) uint8_t In[kMaxReduceInputs * kMaxValueBytes];
        std::memcpy(In, F.Dst(S.Root.Blk, K, First), size_t(PopCount(Occ)) * F.Stride[K]);
        ReduceValues(S.Channels->Table.Entries[F.Builtins + K], In, Root.W, PopCount(Occ),
                     S.Channels->Root[F.Builtins + K].Bytes);
    }
    CollapseUniform(S, Threads);
    return SBR_OK;
}

bool SampledValues::Value(const sbr_box& Box, uint32_t K, uint8_t* Out) const
{
    const Channel& C = Scene->Channels->Table.Entries[Scene->Channels->Builtins + K];
    const uint32_t Bytes = ValueBytes(C);
    if (!Samplers || !Samplers[K].SamplerFn)
    {
        std::memcpy(Out, C.Default.Bytes, Bytes);
        return true;
    }
    sbr_value V;
    std::memset(&V, 0, sizeof V);
    Samplers[K].SamplerFn(Box, Scene, Samplers[K].UserData, &V);
    std::memcpy(Out, &V, Bytes);
    return FiniteValue(C, &V);
}

bool ListValues::Value(const sbr_box& Box, uint32_t K, uint8_t* Out) const
{
    const Channel& C = Scene->Channels->Table.Entries[Scene->Channels->Builtins + K];
    const uint32_t Bytes = ValueBytes(C);
    if (!Values || !Values[K])
    {
        std::memcpy(Out, C.Default.Bytes, Bytes);
        return true;
    }
    const uint64_t Code = SBR_MortonEncode(Box.Min);
    const size_t I = size_t(std::lower_bound(Codes, Codes + Count, Code) - Codes);
    std::memcpy(Out, static_cast<const uint8_t*>(Values[K]) + I * Bytes, Bytes);
    return true;
}

bool ListValues::Same(uint64_t CodeLo, uint64_t CodeHi) const
{
    return SameValues(*Scene, Codes, Count, Values, CodeLo, CodeHi);
}

TaskValues::TaskValues(sbr_svo& S, const CellSource& Src) : Scene(&S), TaskCodes(Src.TaskCodes), Tasks(Src.Tasks)
{
    for (uint32_t K = 0; K < S.UserChannels(); ++K)
    {
        Bytes[K] = ValueBytes(S.Channels->Table.Entries[S.Channels->Builtins + K]);
        RowBytes += Bytes[K];
    }
    Kept.reserve(Tasks);
    for (size_t I = 0; I < Tasks; ++I) Kept.emplace_back(&S.Mem);
}

bool TaskValues::Keep(size_t I, const CellSpan& Sp, size_t& BadEntry, uint32_t& BadChannel)
{
    Task& T = Kept[I];
    T.Local.resize(Sp.Count);
    T.Values.resize(Sp.Count * RowBytes);
    for (size_t E = 0; E < Sp.Count; ++E) T.Local[E] = uint32_t(Sp.Codes[E] - TaskCodes[I]);
    uint32_t At = 0;
    for (uint32_t K = 0; K < Scene->UserChannels(); At += Bytes[K], ++K)
    {
        const Channel& C = Scene->Channels->Table.Entries[Scene->Channels->Builtins + K];
        const uint8_t* In = Sp.Values ? static_cast<const uint8_t*>(Sp.Values[K]) : nullptr;
        for (size_t E = 0; E < Sp.Count; ++E)
        {
            uint8_t* Dst = T.Values.data() + E * RowBytes + At;
            std::memcpy(Dst, In ? In + E * Bytes[K] : C.Default.Bytes, Bytes[K]);
            if (In && IsFloat(C.Type) && !FiniteValue(C, Dst))
            {
                BadEntry = E;
                BadChannel = K;
                return false;
            }
        }
    }
    return true;
}

void TaskValues::Find(uint64_t Code, size_t& T, size_t& I) const
{
    T = size_t(std::upper_bound(TaskCodes, TaskCodes + Tasks, Code) - TaskCodes);
    if (T == 0)
    {
        I = 0; // before the first task: its first entry
        return;
    }
    --T;
    const Task& Tk = Kept[T];
    const uint64_t Local = Code - TaskCodes[T];
    I = Local > UINT32_MAX ? Tk.Local.size()
                           : size_t(std::lower_bound(Tk.Local.begin(), Tk.Local.end(), uint32_t(Local)) - Tk.Local.begin());
}

bool TaskValues::Value(const sbr_box& Box, uint32_t K, uint8_t* Out) const
{
    size_t T, I;
    Find(SBR_MortonEncode(Box.Min), T, I);
    // A leaf holds an entry, so the first one at or after its corner lies in it (in a later task
    // only when the leaf spans tasks and its own first tasks are empty).
    while (I == Kept[T].Local.size() && T + 1 < Tasks) ++T, I = 0;
    uint32_t At = 0;
    for (uint32_t J = 0; J < K; ++J) At += Bytes[J];
    std::memcpy(Out, Kept[T].Values.data() + I * RowBytes + At, Bytes[K]);
    return true;
}

bool TaskValues::Same(uint64_t CodeLo, uint64_t CodeHi) const
{
    size_t T, I;
    Find(CodeLo, T, I);
    const uint8_t* First = nullptr;
    for (; T < Tasks && TaskCodes[T] < CodeHi; ++T, I = 0)
    {
        const Task& Tk = Kept[T];
        for (; I < Tk.Local.size() && TaskCodes[T] + Tk.Local[I] < CodeHi; ++I)
        {
            const uint8_t* V = Tk.Values.data() + I * RowBytes;
            if (!First) First = V;
            else if (std::memcmp(First, V, RowBytes) != 0) return false;
        }
    }
    return true;
}

bool SameValues(const sbr_svo& S, const uint64_t* Codes, size_t Count, const void* const* Values, uint64_t CodeLo,
                uint64_t CodeHi)
{
    if (!Values) return true;
    const size_t Lo = size_t(std::lower_bound(Codes, Codes + Count, CodeLo) - Codes);
    const size_t Hi = size_t(std::lower_bound(Codes + Lo, Codes + Count, CodeHi) - Codes);
    for (uint32_t K = 0; K < S.UserChannels(); ++K)
    {
        if (!Values[K]) continue;
        const size_t Bytes = ValueBytes(S.Channels->Table.Entries[S.Channels->Builtins + K]);
        const uint8_t* V = static_cast<const uint8_t*>(Values[K]);
        for (size_t I = Lo + 1; I < Hi; ++I)
            if (std::memcmp(V + Lo * Bytes, V + I * Bytes, Bytes) != 0) return false;
    }
    return true;
}

sbr_result CheckListValues(const char* Fn, const sbr_svo& S, size_t Count, const void* const* Values)
{
    if (!Values) return SBR_OK;
    for (uint32_t K = 0; K < S.UserChannels(); ++K)
    {
        const Channel& C = S.Channels->Table.Entries[S.Channels->Builtins + K];
        if (!Values[K] || !IsFloat(C.Type)) continue;
        const size_t Bytes = ValueBytes(C);
        const uint8_t* V = static_cast<const uint8_t*>(Values[K]);
        for (size_t I = 0; I < Count; ++I)
            if (!FiniteValue(C, V + I * Bytes))
                return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: ChannelValues[%u] (\"%s\") entry %zu is not finite", Fn, K, C.Name, I);
    }
    return SBR_OK;
}

} // namespace build
} // namespace sbr
