// SVO construction from a Morton-ordered list of voxels (mesh voxelisers, importers, point
// clouds). Sorted codes put every subtree in one contiguous range, so the tree is built by
// splitting ranges on their octant digits, the same post-order emission as the sampler build,
// with subtrees three levels down built in parallel. Out-of-core SVO builders sort voxels in
// Morton order for the same reason (Baert, Lagae and Dutre 2013).
#include "core/bits.h"
#include "core/error.h"
#include "core/progress.h"
#include "build/cell_source.h"
#include "build/build_internal.h"
#include "build/channel_fill.h"

#include <atomic>
#include <cstdio>
#include <cstring>
#include <memory>
#include <mutex>

namespace sbr {
namespace {
using namespace build;

template <bool Attrs>
struct VoxelBuilder
{
    const uint64_t* Codes;
    const uint32_t* Cols; // may be null
    const uint32_t* Nrms; // may be null
    const uint8_t* Levels; // may be null (every entry a voxel); else the level of each entry's cell
    uint32_t MaxDepth;
    Emitter E;
    const LeafValues* User = nullptr; // the entries' user channels, if the scene has any

    // First index in [Lo, Hi) whose code is >= Key.
    size_t LowerBound(size_t Lo, size_t Hi, uint64_t Key) const
    {
        return size_t(std::lower_bound(Codes + Lo, Codes + Hi, Key) - Codes);
    }

    void VoxelAttr(size_t I, uint32_t& Col, uint32_t& Nrm, Aggregate& A) const
    {
        A = Aggregate::Zero();
        A.W = 1;
        if (Cols)
        {
            Col = Cols[I];
            sbrv3 Q = SBR_UnpackColour(Col);
            A.C[0] = Q.X; A.C[1] = Q.Y; A.C[2] = Q.Z;
        }
        if (Nrms)
        {
            Nrm = Nrms[I];
            sbrv3 Q = SBR_UnpackNormal(Nrm);
            A.N[0] = Q.X; A.N[1] = Q.Y; A.N[2] = Q.Z;
        }
    }

    // Entry I is a whole cell at Level (a coarse leaf), not a voxel below it.
    bool IsCell(size_t I, uint32_t Level) const { return Levels && Levels[I] == Level; }

    // The leaf record of a coarse cell: its attributes, weighted by the voxels it stands for.
    void CellAttr(size_t I, uint32_t Level, uint32_t& Col, uint32_t& Nrm, Aggregate& A) const
    {
        VoxelAttr(I, Col, Nrm, A);
        const double W = std::ldexp(1.0, int(3 * (MaxDepth - Level)));
        A.W = W;
        for (int K = 0; K < 3; ++K) A.C[K] *= W, A.N[K] *= W;
    }

    // Children of one node while it is being built; a child whose 8 children are all leaves
    // with the same attributes is merged into one coarse leaf.
    struct Kids
    {
        NodeOut<Attrs> K[8];
        uint32_t Oct[8];
        uint32_t N = 0;
        uint32_t Leaf = 0, Occ = 0;
        NodeOut<Attrs> Merged[8]; // by octant: the merged child's record (attributes in slot 0)
    };

    static bool Uniform(const NodeOut<Attrs>& C)
    {
        if ((C.Masks & 0xFFFFu) != 0xFFFFu) return false;
        if constexpr (Attrs)
        {
            for (int R = 1; R < 8; ++R)
                if (C.Col[R] != C.Col[0] || C.Nrm[R] != C.Nrm[0]) return false;
        }
        return true;
    }

    // Takes entry Index, a coarse cell at the children's level Level, as the leaf child I.
    void AddCell(Kids& Ks, uint32_t I, size_t Index, uint32_t Level) const
    {
        Ks.Occ |= 1u << I;
        Ks.Leaf |= 1u << I;
        if constexpr (Attrs)
        {
            NodeOut<Attrs>& C = Ks.Merged[I];
            CellAttr(Index, Level, C.Col[0], C.Nrm[0], C.A);
        }
    }

    // Takes the child just built into Ks.K[Ks.N], for octant I, which holds the codes
    // [CodeLo, CodeHi).
    void Add(Kids& Ks, uint32_t I, uint64_t CodeLo, uint64_t CodeHi) const
    {
        const NodeOut<Attrs>& C = Ks.K[Ks.N];
        Ks.Occ |= 1u << I;
        if (Uniform(C) && (!User || User->Same(CodeLo, CodeHi)))
        {
            Ks.Leaf |= 1u << I;
            Ks.Merged[I] = C;
            return;
        }
        Ks.Oct[Ks.N++] = I;
    }

    void Finish(Stream& St, Kids& Ks, NodeOut<Attrs>& Out) const
    {
        E.template Finish<Attrs>(St, Ks.Leaf, Ks.Occ, Ks.K, Ks.Oct, Ks.N, Out,
                                 [&](uint32_t I, uint32_t& Col, uint32_t& Nrm, Aggregate& A) {
                                     if constexpr (Attrs)
                                     {
                                         Col = Ks.Merged[I].Col[0];
                                         Nrm = Ks.Merged[I].Nrm[0];
                                         A = Ks.Merged[I].A;
                                     }
                                 });
    }

    // The node at Level holding codes [Lo, Hi) (non-empty, all with the same prefix).
    void Build(Stream& St, size_t Lo, size_t Hi, uint32_t Level, NodeOut<Attrs>& Out) const
    {
        uint32_t Shift = 3 * (MaxDepth - Level - 1); // position of the child octant digit
        if (Level + 1 == MaxDepth)
        {
            // Children are voxels.
            size_t Index[8];
            uint32_t Occ = 0;
            for (size_t I = Lo; I < Hi; ++I)
            {
                uint32_t Oct = uint32_t(Codes[I] & 7u);
                Occ |= 1u << Oct;
                Index[Oct] = I;
            }
            E.template Finish<Attrs>(St, Occ, Occ, static_cast<NodeOut<Attrs>*>(nullptr), nullptr, 0, Out,
                                     [&](uint32_t I, uint32_t& Col, uint32_t& Nrm, Aggregate& A) {
                                         VoxelAttr(Index[I], Col, Nrm, A);
                                     });
            return;
        }
        Kids Ks;
        uint64_t Base = Codes[Lo] >> (Shift + 3) << (Shift + 3);
        size_t Start = Lo;
        while (Start < Hi)
        {
            uint32_t Oct = uint32_t(Codes[Start] >> Shift & 7u);
            size_t End = (Hi - Start <= 16) ? Start : LowerBound(Start, Hi, Base + (uint64_t(Oct + 1) << Shift));
            if (Hi - Start <= 16)
                while (End < Hi && (Codes[End] >> Shift & 7u) == Oct) ++End;
            if (End == Start + 1 && IsCell(Start, Level + 1))
                AddCell(Ks, Oct, Start, Level + 1);
            else
            {
                Build(St, Start, End, Level + 1, Ks.K[Ks.N]);
                const uint64_t ChildLo = Base + (uint64_t(Oct) << Shift);
                Add(Ks, Oct, ChildLo, ChildLo + (uint64_t(1) << Shift));
            }
            Start = End;
        }
        Finish(St, Ks, Out);
    }
};

// Progress (sbr_voxel_list_desc.Progress): checking and sorting the list take the fraction up to
// kListDone, the parallel tasks up to kTasksDone, packing the blocks the rest.
constexpr double kListDone = 0.1, kTasksDone = 0.9;

// Tasks (boxes at one level, in code order) are produced and built in parallel into the
// workers' streams; the levels above them are assembled on this thread. The calling thread
// reports the fraction of tasks finished, from Prog's last fraction up to kTasksDone.
// User: the entries' user channels (a whole list's, or Kept, which keeps each span's values as
// it comes); a span with values of its own is read through them within its task. Bad: a
// non-finite float among Kept's values (the first found: its task, entry and channel).
struct BadValue
{
    std::atomic<bool> Found{false};
    std::mutex Lock;
    size_t Task = 0, Entry = 0;
    uint32_t Channel = 0;
};
template <bool Attrs>
void BuildFromSource(sbr_svo& Scene, const CellSource& Src, uint32_t MaxDepth, const Emitter& E, uint32_t Threads,
                     ProgressReporter& Prog, const LeafValues* User = nullptr, TaskValues* Kept = nullptr,
                     BadValue* Bad = nullptr)
{
    Memory* M = &Scene.Mem;
    using B = VoxelBuilder<Attrs>;
    const B Top{nullptr, nullptr, nullptr, nullptr, MaxDepth, E, Kept ? Kept : User};
    NodeOut<Attrs> Root{};
    StreamSet Set(M);
    Vec<Region> Regions{HookAllocator<Region>(M)};
    const uint32_t TaskLevel = Src.TaskLevel;
    struct VoxelTask
    {
        NodeOut<Attrs> Out;
        NodeOut<Attrs> Cell; // a task that is one coarse cell: its record (slot 0)
        TaskSpan Span;
        uint64_t Code;
        bool Empty, IsCell;
    };
    Vec<VoxelTask> Tasks{HookAllocator<VoxelTask>(M)};
    Tasks.resize(Src.Tasks);
    uint32_t Workers = uint32_t(std::max<size_t>(1, std::min<size_t>(Threads, Src.Tasks)));
    for (uint32_t I = 0; I < Workers; ++I) Set.New();
    TaskProgress Done(Prog, std::max(0.0, Prog.Last), kTasksDone, Src.Tasks);
    ParallelFor(Src.Tasks, Workers, [&](size_t I, uint32_t W) {
        VoxelTask& T = Tasks[I];
        Stream& St = *Set.Streams[W];
        CellSpan Sp{};
        Src.Produce(I, W, Sp);
        T.Code = Src.TaskCodes[I];
        T.Span.Open(St, W);
        T.Empty = Sp.Count == 0;
        T.IsCell = Sp.Count == 1 && Sp.Levels && Sp.Levels[0] == TaskLevel;
        const ListValues SpanValues(&Scene, Sp.Codes, Sp.Count, Sp.Values);
        if (Kept)
        {
            size_t Entry = 0;
            uint32_t Channel = 0;
            if (!Kept->Keep(I, Sp, Entry, Channel))
            {
                std::lock_guard<std::mutex> L(Bad->Lock);
                if (!Bad->Found.load() || I < Bad->Task) Bad->Task = I, Bad->Entry = Entry, Bad->Channel = Channel;
                Bad->Found.store(true);
            }
        }
        const B Bd{Sp.Codes, Sp.Colours, Sp.Normals, Sp.Levels, MaxDepth, E, Kept ? &SpanValues : User};
        if (T.IsCell)
        {
            if constexpr (Attrs) Bd.CellAttr(0, TaskLevel, T.Cell.Col[0], T.Cell.Nrm[0], T.Cell.A);
        }
        else if (!T.Empty)
        {
            Bd.Build(St, 0, Sp.Count, TaskLevel, T.Out);
            T.Span.Close(St);
        }
        Done.TaskDone(W);
    });
    Prog.Report(kTasksDone);
    // Drop the empty tasks.
    size_t NT = 0;
    for (size_t I = 0; I < Tasks.size(); ++I)
        if (!Tasks[I].Empty) Tasks[NT++] = Tasks[I];
    Tasks.resize(NT);
    const bool RootNonEmpty = NT > 0;
    const uint64_t Placed = PlaceTasks(Tasks, Set.Streams, Regions);
    Stream* TopSt = Set.New();
    TopSt->Bias = Placed;
    if (RootNonEmpty)
    {
        // Levels 0 .. TaskLevel - 1 over the task results, in the same order.
        size_t Next = 0;
        struct Assembler
        {
            const B& Bd;
            Vec<VoxelTask>& Tasks;
            size_t& Next;
            Stream& St;
            uint32_t TaskLevel;
            void Run(uint32_t Level, NodeOut<Attrs>& Out)
            {
                typename B::Kids Ks;
                const uint32_t Shift = 3 * (Bd.MaxDepth - Level - 1);
                const uint64_t Parent = Tasks[Next].Code >> (Shift + 3);
                while (Next < Tasks.size() && (Tasks[Next].Code >> (Shift + 3)) == Parent)
                {
                    const uint32_t Oct = uint32_t(Tasks[Next].Code >> Shift & 7u);
                    NodeOut<Attrs>& C = Ks.K[Ks.N];
                    if (Level + 1 == TaskLevel)
                    {
                        VoxelTask& T = Tasks[Next++];
                        if (T.IsCell)
                        {
                            Ks.Occ |= 1u << Oct;
                            Ks.Leaf |= 1u << Oct;
                            Ks.Merged[Oct] = T.Cell;
                            continue;
                        }
                        C = T.Out;
                        C.Child = T.Span.GlobalChild(T.Out.Child);
                    }
                    else
                    {
                        Run(Level + 1, C);
                    }
                    const uint64_t ChildLo = (Parent << (Shift + 3)) | (uint64_t(Oct) << Shift);
                    Bd.Add(Ks, Oct, ChildLo, ChildLo + (uint64_t(1) << Shift));
                }
                Bd.Finish(St, Ks, Out);
            }
        } A{Top, Tasks, Next, *TopSt, TaskLevel};
        A.Run(0, Root);
    }
    PackScene<Attrs>(Scene, Set.Streams, Regions, Root, RootNonEmpty, E, Scene.AttrStride / 4, Threads);
}

template <bool Attrs>
void BuildFromVoxels(sbr_svo& Scene, const VoxelBuilder<Attrs>& B, size_t Count, uint32_t Threads, ProgressReporter& Prog)
{
    Memory* M = &Scene.Mem;
    const uint32_t D = Scene.MaxDepth;
    if (Count > 0 && D >= 5)
    {
        // Tasks: the non-empty boxes three levels down, in code order.
        const uint32_t TaskLevel = 3;
        const uint32_t TaskShift = 3 * (D - TaskLevel);
        Vec<size_t> Starts{HookAllocator<size_t>(M)};
        Vec<uint64_t> Codes{HookAllocator<uint64_t>(M)};
        for (size_t Lo = 0; Lo < Count;)
        {
            const uint64_t Prefix = B.Codes[Lo] >> TaskShift;
            Starts.push_back(Lo);
            Codes.push_back(Prefix << TaskShift);
            Lo = B.LowerBound(Lo, Count, (Prefix + 1) << TaskShift);
        }
        Starts.push_back(Count);
        CellSource Src;
        Src.Tasks = Codes.size();
        Src.TaskLevel = TaskLevel;
        Src.TaskCodes = Codes.data();
        Src.Produce = [&](size_t I, uint32_t, CellSpan& Sp) {
            const size_t Lo = Starts[I];
            Sp.Codes = B.Codes + Lo;
            Sp.Colours = B.Cols ? B.Cols + Lo : nullptr;
            Sp.Normals = B.Nrms ? B.Nrms + Lo : nullptr;
            Sp.Levels = B.Levels ? B.Levels + Lo : nullptr;
            Sp.Count = Starts[I + 1] - Lo;
        };
        BuildFromSource<Attrs>(Scene, Src, D, B.E, Threads, Prog, B.User);
        return;
    }
    NodeOut<Attrs> Root{};
    StreamSet Set(M);
    Vec<Region> Regions{HookAllocator<Region>(M)};
    if (Count > 0) B.Build(*Set.New(), 0, Count, 0, Root);
    Prog.Report(kTasksDone);
    PackScene<Attrs>(Scene, Set.Streams, Regions, Root, Count > 0, B.E, Scene.AttrStride / 4, Threads);
}

} // namespace
} // namespace sbr

extern "C" {

SBR_API uint64_t SBR_MortonEncode(sbr_ivec3 V)
{
    return sbr::SpreadBits3(uint32_t(V.X)) | sbr::SpreadBits3(uint32_t(V.Y)) << 1 | sbr::SpreadBits3(uint32_t(V.Z)) << 2;
}

SBR_API sbr_ivec3 SBR_MortonDecode(uint64_t C)
{
    return sbr_ivec3{int32_t(sbr::CompactBits3(C)), int32_t(sbr::CompactBits3(C >> 1)), int32_t(sbr::CompactBits3(C >> 2))};
}

SBR_API sbr_result SBR_CreateSceneFromVoxels(const sbr_voxel_list_desc* Desc, sbr_svo** OutScene)
{
    return sbr::Guard("SBR_CreateSceneFromVoxels",
                      [&]() { return sbr::CreateSceneFromCells("SBR_CreateSceneFromVoxels", Desc, nullptr, OutScene); });
}

} // extern "C"

namespace sbr {

namespace {

// Checks the entries of Desc: codes inside the scene; cells (Levels non-null) sorted, aligned,
// disjoint and at levels the parallel build takes whole; voxels increasing when Sorted is set.
sbr_result CheckEntries(const char* Fn, const sbr_voxel_list_desc* Desc, const uint8_t* Levels)
{
    const uint64_t Limit = uint64_t(1) << (3 * Desc->MaxDepth);
    const uint64_t* Codes = Desc->Codes;
    const size_t Count = Desc->Count;
    for (size_t I = 0; I < Count; ++I)
        if (Codes[I] >= Limit)
            return Fail(SBR_ERROR_OUT_OF_RANGE, "%s: code %zu (%llu) is outside a depth-%u scene", Fn, I,
                        (unsigned long long)Codes[I], Desc->MaxDepth);
    if (Levels)
    {
        const uint32_t MinLevel = std::min<uint32_t>(Desc->MaxDepth, 4);
        if (!Desc->Sorted) return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: cells must be sorted", Fn);
        uint64_t End = 0;
        for (size_t I = 0; I < Count; ++I)
        {
            if (Levels[I] < MinLevel || Levels[I] > Desc->MaxDepth)
                return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: cell %zu has level %u outside %u..%u", Fn, I,
                            unsigned(Levels[I]), MinLevel, Desc->MaxDepth);
            const uint64_t Size = uint64_t(1) << (3 * (Desc->MaxDepth - Levels[I]));
            if ((Codes[I] & (Size - 1)) || (I && Codes[I] < End))
                return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: cell %zu is unaligned or overlaps cell %zu", Fn, I, I - 1);
            End = Codes[I] + Size;
        }
    }
    else if (Desc->Sorted)
    {
        for (size_t I = 1; I < Count; ++I)
            if (Codes[I] <= Codes[I - 1])
                return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: Sorted is set but code %zu is not greater than code %zu", Fn,
                            I, I - 1);
    }
    return SBR_OK;
}

// An unsorted voxel list in code order, in storage of its own: a stable sort keeps the first of
// each duplicate code.
struct SortedVoxels
{
    Vec<uint64_t> Codes;
    Vec<uint32_t> Cols, Nrms;
    Vec<size_t> Kept; // with KeepOrder: the input index of each entry kept
    explicit SortedVoxels(Memory* M)
        : Codes(HookAllocator<uint64_t>(M)), Cols(HookAllocator<uint32_t>(M)), Nrms(HookAllocator<uint32_t>(M)),
          Kept(HookAllocator<size_t>(M))
    {
    }

    void Sort(Memory* M, const uint64_t* InCodes, const uint32_t* InCols, const uint32_t* InNrms, size_t Count,
              bool KeepOrder)
    {
        Vec<size_t> Order{HookAllocator<size_t>(M)};
        Order.resize(Count);
        for (size_t I = 0; I < Count; ++I) Order[I] = I;
        std::stable_sort(Order.begin(), Order.end(), [&](size_t A, size_t B) { return InCodes[A] < InCodes[B]; });
        Codes.reserve(Count);
        if (InCols) Cols.reserve(Count);
        if (InNrms) Nrms.reserve(Count);
        for (size_t K = 0; K < Count; ++K)
        {
            size_t I = Order[K];
            if (K && InCodes[I] == Codes.back()) continue; // keep the first of duplicates
            Codes.push_back(InCodes[I]);
            if (InCols) Cols.push_back(InCols[I]);
            if (InNrms) Nrms.push_back(InNrms[I]);
            if (KeepOrder) Kept.push_back(I);
        }
    }
};

// Values[K] (the list's user channel K, in input order) reordered by Kept into Out, one run per
// channel given; Values[K] then points at its run.
void SortUserValues(const sbr_svo& S, const Vec<size_t>& Kept, Vec<uint8_t>& Out, const void** Values)
{
    size_t Total = 0;
    for (uint32_t K = 0; K < S.UserChannels(); ++K)
        if (Values[K]) Total += Kept.size() * ValueBytes(S.Channels->Table.Entries[S.Channels->Builtins + K]);
    Out.resize(Total);
    size_t At = 0;
    for (uint32_t K = 0; K < S.UserChannels(); ++K)
    {
        if (!Values[K]) continue;
        const size_t Bytes = ValueBytes(S.Channels->Table.Entries[S.Channels->Builtins + K]);
        const uint8_t* In = static_cast<const uint8_t*>(Values[K]);
        uint8_t* Dst = Out.data() + At;
        for (size_t I = 0; I < Kept.size(); ++I) std::memcpy(Dst + I * Bytes, In + Kept[I] * Bytes, Bytes);
        Values[K] = Dst;
        At += Kept.size() * Bytes;
    }
}

// A lower bound on what a build of Count entries holds: the sorted copy (codes, attributes and the
// sort's order) when the list is unsorted, and a leaf record and an eighth of a node word per entry.
double EstimateListBytes(const sbr_voxel_list_desc& Desc, bool Copy, uint32_t AttrStride)
{
    const double N = double(Desc.Count);
    const double AttrWords = double(Desc.Colours != nullptr) + double(Desc.Normals != nullptr);
    const double Sorting = Copy ? N * (8.0 + sizeof(size_t) + 4.0 * AttrWords) : 0.0;
    return Sorting + N * (double(AttrStride) + 0.5);
}

sbr_result BuildFromCells(const char* Fn, const sbr_voxel_list_desc* Desc, const uint8_t* Levels, sbr_svo** OutScene,
                          Budget& Bud);

} // namespace

sbr_result CreateSceneFromCells(const char* Fn, const sbr_voxel_list_desc* Desc, const uint8_t* Levels, sbr_svo** OutScene,
                                Budget* Shared)
{
    if (!OutScene) return Fail(SBR_ERROR_NULL_POINTER, "%s: OutScene is NULL", Fn);
    *OutScene = nullptr;
    if (!Desc) return Fail(SBR_ERROR_NULL_POINTER, "%s: Desc is NULL", Fn);
    if (Shared) return BuildFromCells(Fn, Desc, Levels, OutScene, *Shared);
    Budget Bud(Desc->MaxMemoryBytes);
    try
    {
        return BuildFromCells(Fn, Desc, Levels, OutScene, Bud);
    }
    catch (const OverBudget& E)
    {
        char What[96];
        std::snprintf(What, sizeof What, "a depth-%u scene of %zu voxels", Desc->MaxDepth, Desc->Count);
        return BudgetFail(Fn, E, "sbr_voxel_list_desc.MaxMemoryBytes", What,
                          "build fewer voxels at a time (a smaller region, or a smaller MaxDepth)");
    }
}

namespace {

sbr_result BuildFromCells(const char* Fn, const sbr_voxel_list_desc* Desc, const uint8_t* Levels, sbr_svo** OutScene,
                          Budget& Bud)
{
    SceneParams P{Desc->MaxDepth, Desc->ScaleExponent, Desc->Origin, Desc->VoxelSize, Desc->Allocator,
                  Desc->Colours != nullptr, Desc->Normals != nullptr};
    if (Desc->ChannelCount && !Desc->Channels)
        return Fail(SBR_ERROR_NULL_POINTER, "%s: Channels is NULL with ChannelCount %u", Fn, Desc->ChannelCount);
    const PublicChannels Channels(Desc->Channels, Desc->ChannelCount);
    Channels.Into(P);
    if (sbr_result R = CheckSceneParams(Fn, P)) return R;
    if (Desc->Count && !Desc->Codes) return Fail(SBR_ERROR_NULL_POINTER, "%s: Codes is NULL", Fn);
    if (sbr_result R = CheckEntries(Fn, Desc, Levels)) return R;
    CheckEstimate(Bud, EstimateListBytes(*Desc, !Levels && !Desc->Sorted, 4 * (uint32_t(P.HasColour) + uint32_t(P.HasNormal))));

    SceneOwner Own(NewScene(P));
    sbr_svo* Scene = Own.S;
    AttachBudget(*Scene, Bud);
    Memory* M = &Scene->Mem;
    const uint64_t* Codes = Desc->Codes;
    const uint32_t* Cols = Desc->Colours;
    const uint32_t* Nrms = Desc->Normals;
    size_t Count = Desc->Count;
    if (sbr_result R = CheckListValues(Fn, *Scene, Count, Desc->ChannelValues)) return R;
    SortedVoxels Sorted(M);
    // The user channels' values in the order of the sorted codes (when the list is sorted here).
    Vec<uint8_t> SortedUser{HookAllocator<uint8_t>(M)};
    const void* UserValues[kMaxChannels] = {};
    ProgressReporter Prog{Desc->Progress, Desc->ProgressUserData};
    sbr_result Filled = SBR_OK;
    sbr_result R = RunCancellable(Fn, Prog, [&]() {
        Prog.Report(0.0);
        const uint32_t Users = Scene->UserChannels();
        for (uint32_t K = 0; K < Users && Desc->ChannelValues; ++K) UserValues[K] = Desc->ChannelValues[K];
        if (!Levels && !Desc->Sorted && Count)
        {
            Sorted.Sort(M, Codes, Cols, Nrms, Count, Users && Desc->ChannelValues);
            Codes = Sorted.Codes.data();
            Count = Sorted.Codes.size();
            if (Cols) Cols = Sorted.Cols.data();
            if (Nrms) Nrms = Sorted.Nrms.data();
            if (!Sorted.Kept.empty()) SortUserValues(*Scene, Sorted.Kept, SortedUser, UserValues);
        }
        Prog.Report(kListDone);
        uint32_t Threads = ThreadCount(Desc->Threads);
        build::Emitter E{Scene->HasColour, Scene->HasNormal};
        const ListValues List(Scene, Codes, Count, Users ? UserValues : nullptr);
        const ListValues* User = Users ? &List : nullptr;
        if (Scene->AttrStride)
            BuildFromVoxels<true>(*Scene, VoxelBuilder<true>{Codes, Cols, Nrms, Levels, Desc->MaxDepth, E, User}, Count,
                                  Threads, Prog);
        else
            BuildFromVoxels<false>(*Scene, VoxelBuilder<false>{Codes, Cols, Nrms, Levels, Desc->MaxDepth, E, User}, Count,
                                   Threads, Prog);
        if (User) Filled = FillChannels(Fn, *Scene, List, Threads);
    });
    if (R) return R;
    if (Filled) return Filled;
    DetachBudget(*Scene);
    *OutScene = Own.Release();
    return SBR_OK;
}

} // namespace

sbr_result CreateSceneFromCellSource(const char* Fn, const sbr_voxel_list_desc* Desc, const CellSource& Src,
                                     sbr_svo** OutScene, Budget* Shared)
{
    if (!OutScene) return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: OutScene is NULL", Fn);
    *OutScene = nullptr;
    sbr::SceneParams P{Desc->MaxDepth, Desc->ScaleExponent, Desc->Origin, Desc->VoxelSize, Desc->Allocator,
                       Src.Colours, Src.Normals};
    if (Src.ChannelCount && !Src.Channels)
        return Fail(SBR_ERROR_NULL_POINTER, "%s: Channels is NULL with ChannelCount %u", Fn, Src.ChannelCount);
    const PublicChannels Channels(Src.Channels, Src.ChannelCount);
    Channels.Into(P);
    if (sbr_result R = sbr::CheckSceneParams(Fn, P)) return R;
    if (Src.TaskLevel < 1 || Src.TaskLevel > Desc->MaxDepth)
        return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: task level %u outside 1..%u", Fn, Src.TaskLevel, Desc->MaxDepth);
    if (Src.ChannelCount && !TaskValues::Fits(Desc->MaxDepth, Src.TaskLevel))
        return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: tasks at level %u of a depth-%u scene hold more than 2^32 voxels, "
                         "too many for user channel values", Fn, Src.TaskLevel, Desc->MaxDepth);
    sbr::SceneOwner Own(sbr::NewScene(P));
    sbr_svo* Scene = Own.S;
    if (Shared) AttachBudget(*Scene, *Shared);
    const uint32_t Threads = sbr::ThreadCount(Desc->Threads);
    sbr::build::Emitter E{Scene->HasColour, Scene->HasNormal};
    sbr::ProgressReporter Prog{Desc->Progress, Desc->ProgressUserData};
    std::unique_ptr<TaskValues> Kept;
    BadValue Bad;
    sbr_result Filled = SBR_OK;
    sbr_result R = sbr::RunCancellable(Fn, Prog, [&]() {
        Prog.Report(0.0);
        if (Scene->UserChannels()) Kept.reset(new TaskValues(*Scene, Src));
        if (Scene->AttrStride)
            sbr::BuildFromSource<true>(*Scene, Src, Desc->MaxDepth, E, Threads, Prog, nullptr, Kept.get(), &Bad);
        else
            sbr::BuildFromSource<false>(*Scene, Src, Desc->MaxDepth, E, Threads, Prog, nullptr, Kept.get(), &Bad);
        if (Kept && !Bad.Found.load()) Filled = FillChannels(Fn, *Scene, *Kept, Threads);
        Kept.reset(); // before the budget lets go of the scene
    });
    Kept.reset();
    if (R) return R;
    if (Bad.Found.load())
    {
        const Channel& C = Scene->Channels->Table.Entries[Scene->Channels->Builtins + Bad.Channel];
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: task %zu entry %zu: channel \"%s\" is not finite", Fn, Bad.Task,
                    Bad.Entry, C.Name);
    }
    if (Filled) return Filled;
    DetachBudget(*Scene);
    *OutScene = Own.Release();
    return SBR_OK;
}

} // namespace sbr
