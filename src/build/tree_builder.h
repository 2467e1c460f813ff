// The tree assembly every top-down builder shares (the samplers' Builder, the height-field
// builder): subtrees three levels below the root built as tasks into the workers' streams, the
// levels above assembled from them on the calling thread in the same depth-first order, then
// packed, and the reduced leaves of a coarse build. A builder gives Classify8 (the occupied and
// full children of a box), SampleLeaf (a leaf's records and aggregate), Reduce, Build (a subtree
// into a stream), Finish (a node from its children), RootClass (the root box's class), its
// Emitter E, AttrWords and LeafSize.
#pragma once

#include "core/bits.h"
#include "build/build_internal.h"

namespace sbr {
namespace build {

// The aggregate of the full-resolution subtree of box (X, Y, Z, S) without storing it: B's
// classification, pruning, leaf records and the summation order of its Build, so that the sums
// (and the record Summarise makes of them) are exactly those of the full tree's node there. False
// when nothing inside is occupied. The children go through B.Reduce (which may answer some boxes
// itself, faster, with the same sums).
template <bool Attrs, typename BuilderT>
bool ReduceBox(const BuilderT& B, PackMemo& Memo, int32_t X, int32_t Y, int32_t Z, int32_t S, Aggregate& Out)
{
    uint8_t Occ, Full;
    B.Classify8(X, Y, Z, S, Occ, Full);
    if (!Occ) return false;
    const int32_t H = S / 2;
    const uint32_t Leaf = (H == 1) ? Occ : Full;
    Aggregate Total = Aggregate::Zero();
    bool Any = false;
    for (uint32_t I = 0; I < 8; ++I)
    {
        if (!(Occ >> I & 1u)) continue;
        const int32_t CX = X + int32_t(I & 1) * H, CY = Y + int32_t(I >> 1 & 1) * H, CZ = Z + int32_t(I >> 2) * H;
        Aggregate A = Aggregate::Zero();
        if (Leaf >> I & 1u)
        {
            if constexpr (Attrs)
            {
                uint32_t Col = 0, Nrm = 0;
                B.SampleLeaf(sbr_box{{CX, CY, CZ}, H}, Col, Nrm, A, Memo);
            }
        }
        else if (!B.template Reduce<Attrs>(Memo, CX, CY, CZ, H, A))
        {
            continue;
        }
        Any = true;
        if constexpr (Attrs)
        {
            Total.W += A.W;
            for (int C = 0; C < 3; ++C) { Total.C[C] += A.C[C]; Total.N[C] += A.N[C]; }
        }
    }
    Out = Total;
    return Any;
}

// A node of box (X, Y, Z, S) whose children are the tree's leaves (side B.LeafSize > 1), Occ and
// NonLeaf its classified children: a partial child's record is the reduction of its
// full-resolution subtree (the interior record the full tree holds there). False when nothing
// inside is occupied.
template <bool Attrs, typename BuilderT>
bool ReducedNode(const BuilderT& B, Stream& St, int32_t X, int32_t Y, int32_t Z, int32_t S, uint32_t Occ, uint32_t NonLeaf,
                 NodeOut<Attrs>& Out)
{
    const int32_t H = S / 2;
    NodeOut<Attrs> Kids[1]{};
    uint32_t KidOct[1] = {0};
    Aggregate Reduced[8];
    for (uint32_t M = NonLeaf; M; M &= M - 1)
    {
        const uint32_t I = LowBit32(M);
        if (!B.template Reduce<Attrs>(St.Memo, X + int32_t(I & 1) * H, Y + int32_t(I >> 1 & 1) * H, Z + int32_t(I >> 2) * H, H,
                                      Reduced[I]))
            Occ &= ~(1u << I);
    }
    if (!Occ) return false;
    B.E.template Finish<Attrs>(St, Occ, Occ, Kids, KidOct, 0, Out, [&](uint32_t I, uint32_t& Col, uint32_t& Nrm, Aggregate& A) {
        if (NonLeaf >> I & 1u)
        {
            A = Reduced[I];
            B.E.Summarise(A, Col, Nrm);
            return;
        }
        B.SampleLeaf(sbr_box{{X + int32_t(I & 1) * H, Y + int32_t(I >> 1 & 1) * H, Z + int32_t(I >> 2) * H}, H}, Col, Nrm, A,
                     St.Memo);
    });
    return true;
}

// Share of the fraction for the sampling tasks; packing the blocks takes the rest.
constexpr double kTaskShare = 0.9;

// A subtree below the task level, built by one worker into its stream.
template <bool Attrs>
struct Task
{
    sbr_box Box;
    bool NonEmpty = false;
    NodeOut<Attrs> Out;
    TaskSpan Span;
};

// Top levels: the same recursion as Builder::Build, but boxes at TaskSize are either collected
// as tasks (Collect) or taken from finished tasks (Assemble), in the same depth-first order.
template <bool Attrs, typename BuilderT>
struct Top
{
    const BuilderT& B;
    int32_t TaskSize;
    Vec<Task<Attrs>>& Tasks;
    size_t Next = 0;

    void Collect(int32_t X, int32_t Y, int32_t Z, int32_t S)
    {
        uint8_t Occ, Full;
        B.Classify8(X, Y, Z, S, Occ, Full);
        int32_t H = S / 2;
        uint32_t Leaf = (H == 1) ? Occ : Full;
        for (uint32_t M = Occ & ~Leaf & 0xFFu; M; M &= M - 1)
        {
            uint32_t I = LowBit32(M);
            int32_t CX = X + int32_t(I & 1) * H, CY = Y + int32_t(I >> 1 & 1) * H, CZ = Z + int32_t(I >> 2) * H;
            if (H == TaskSize)
            {
                Task<Attrs> T;
                T.Box = sbr_box{{CX, CY, CZ}, H};
                Tasks.push_back(T);
            }
            else
            {
                Collect(CX, CY, CZ, H);
            }
        }
    }

    bool Assemble(Stream& St, int32_t X, int32_t Y, int32_t Z, int32_t S, NodeOut<Attrs>& Out)
    {
        uint8_t Occ, Full;
        B.Classify8(X, Y, Z, S, Occ, Full);
        if (!Occ) return false;
        int32_t H = S / 2;
        uint32_t Leaf = (H == 1) ? Occ : Full;
        NodeOut<Attrs> Kids[8];
        uint32_t KidOct[8];
        uint32_t NK = 0;
        for (uint32_t M = Occ & ~Leaf & 0xFFu; M; M &= M - 1)
        {
            uint32_t I = LowBit32(M);
            int32_t CX = X + int32_t(I & 1) * H, CY = Y + int32_t(I >> 1 & 1) * H, CZ = Z + int32_t(I >> 2) * H;
            bool Got;
            if (H == TaskSize)
            {
                Task<Attrs>& T = Tasks[Next++];
                Got = T.NonEmpty;
                if (Got)
                {
                    Kids[NK] = T.Out;
                    Kids[NK].Child = T.Span.GlobalChild(T.Out.Child);
                }
            }
            else
            {
                Got = Assemble(St, CX, CY, CZ, H, Kids[NK]);
            }
            if (Got) KidOct[NK++] = I;
            else Occ &= ~(1u << I);
        }
        if (!Occ) return false;
        B.template Finish<Attrs>(St, X, Y, Z, S, Leaf, Occ, Kids, KidOct, NK, Out);
        return true;
    }
};

// Returns the voxels the tree represents at the samplers' resolution (0 without attributes, whose
// builds keep no aggregate).
template <bool Attrs, typename BuilderT>
double BuildAll(sbr_svo& Scene, const BuilderT& B, uint32_t Threads, ProgressReporter& Prog)
{
    const int32_t RootSize = B.LeafSize << Scene.MaxDepth;
    Memory* M = &Scene.Mem;
    NodeOut<Attrs> Root{};
    bool RootNonEmpty = false;
    StreamSet Set(M); // one stream per worker, plus the top levels' (last)

    // Tasks are the subtrees three levels below the root (at most 512), built in parallel; the
    // levels above them are assembled on this thread from the finished tasks.
    uint32_t TaskLevel = Scene.MaxDepth >= 5 ? 3u : 0u;
    Vec<Task<Attrs>> Tasks{HookAllocator<Task<Attrs>>(M)};
    Vec<Region> Regions{HookAllocator<Region>(M)};
    Top<Attrs, BuilderT> T{B, RootSize >> TaskLevel, Tasks};

    sbr_box RootBox{{0, 0, 0}, RootSize};
    sbr_shape_class RootClass = B.RootClass(RootBox);
    if (RootClass != SBR_SHAPE_EMPTY && TaskLevel > 0)
    {
        T.Collect(0, 0, 0, RootSize);
        uint32_t Workers = uint32_t(std::max<size_t>(1, std::min<size_t>(Threads, Tasks.size())));
        for (uint32_t I = 0; I < Workers; ++I) Set.New();
        TaskProgress Done(Prog, 0.0, kTaskShare, Tasks.size());
        ParallelFor(Tasks.size(), Workers, [&](size_t I, uint32_t W) {
            Task<Attrs>& Tk = Tasks[I];
            Stream& St = *Set.Streams[W];
            Tk.Span.Open(St, W);
            Tk.NonEmpty = B.template Build<Attrs>(St, Tk.Box.Min.X, Tk.Box.Min.Y, Tk.Box.Min.Z, Tk.Box.Size, Tk.Out);
            Tk.Span.Close(St);
            Done.TaskDone(W);
        });
        Prog.Report(kTaskShare);
        const uint64_t Placed = PlaceTasks(Tasks, Set.Streams, Regions);
        Stream* TopSt = Set.New();
        TopSt->Bias = Placed;
        RootNonEmpty = T.Assemble(*TopSt, 0, 0, 0, RootSize, Root);
    }
    else if (RootClass != SBR_SHAPE_EMPTY)
    {
        RootNonEmpty = B.template Build<Attrs>(*Set.New(), 0, 0, 0, RootSize, Root);
    }
    Prog.Report(kTaskShare);
    PackScene<Attrs>(Scene, Set.Streams, Regions, Root, RootNonEmpty, B.E, B.AttrWords, Threads);
    if constexpr (Attrs) return RootNonEmpty ? Root.A.W : 0.0;
    return 0.0;
}

} // namespace build
} // namespace sbr
