// The batch walk on workers (BatchGeometryParallel, batch.h): the top levels opened on the calling
// thread, the subtrees below them walked as tasks, the top nodes closed after; then the fold of
// the last new block into another block's tail.
#include "edit/batch_walk.h"
#include "core/parallel.h"

#include <functional>

namespace sbr {
namespace batchwalk {
namespace {

// The parallel walk (BatchGeometryParallel): the stored nodes of the levels above Split that the
// codes pass through are opened on the calling thread (Top), every octant below them that needs
// work becomes a task (Task: the walk of a stored child, or the build of a new subtree), the
// tasks run on the workers, each in its worker's transaction, and the top nodes close on the
// calling thread, children first, exactly as the single walk closes them.
struct ParallelWalk
{
    struct Top
    {
        GeometryWalk::Visit V;
        size_t Parent;    // index of the parent in Tops (kNoParent: the root)
        uint32_t Octant;  // its octant in the parent
    };
    struct Task
    {
        bool Build;       // a new subtree (else the walk of a stored child)
        NodeRef R;        // the stored child, or the hint block's node (Build)
        uint32_t L;       // its level
        size_t B, E;      // its codes
        size_t Parent;    // the top node it belongs to
        uint32_t Octant;  // its octant there
        bool Result = false; // walk: the child is gone (all leaves, or empty); build: a node was made
        Made Kid{0, 0, NodeRef{0, 0}};
    };
    static constexpr size_t kNoParent = ~size_t(0);

    GeometryWalk& Wk; // the calling thread's walk, in the edit's own transaction
    const bool Insert;
    const uint32_t Split;
    Vec<Top> Tops;
    Vec<Task> Tasks;

    // The top nodes there can be above level Split (the vector never moves while they are planned).
    static size_t MaxTops(uint32_t Split) { return Split <= 1 ? 1 : 1 + 8 * MaxTops(Split - 1); }
    // Opens the stored node R at level L with the codes [B, E) and plans its octants.
    void Plan(NodeRef R, uint32_t L, size_t B, size_t E, size_t Parent, uint32_t Octant)
    {
        const size_t Me = Tops.size();
        Tops.push_back(Top{});
        Tops[Me].Parent = Parent;
        Tops[Me].Octant = Octant;
        Wk.Open(R, L, B, E, Tops[Me].V);
        GeometryWalk::Visit& V = Tops[Me].V;
        for (uint32_t M = Insert ? V.Sp.Mask & ~V.Leaf : V.Sp.Mask & V.Occ; M; M &= M - 1)
        {
            const uint32_t I = LowBit32(M), Bit = 1u << I;
            const size_t Lo = V.Sp.Lo[I], Hi = V.Sp.Hi[I];
            const bool Stored = Insert ? (V.Occ & Bit) != 0 : !(V.Leaf & Bit);
            if (Stored)
            {
                const NodeRef C = V.ChildAt(Bit);
                if (L + 1 < Split) Plan(C, L + 1, Lo, Hi, Me, I);
                else Tasks.push_back(Task{false, C, L + 1, Lo, Hi, Me, I});
                continue;
            }
            Wk.Changed += Hi - Lo; // empty (insert) or a leaf holding every voxel (delete)
            if (Insert) Tops[Me].V.NOcc |= Bit;
            else Tops[Me].V.NLeaf &= ~Bit;
            if (V.H == 1)
            {
                if (Insert) Tops[Me].V.NLeaf |= Bit;
                else Tops[Me].V.NOcc &= ~Bit;
            }
            else Tasks.push_back(Task{true, R, L + 1, Lo, Hi, Me, I});
        }
    }
    // Octant I of top node V ends gone (a walked child, or a build that made nothing) or made.
    void Settle(GeometryWalk::Visit& V, uint32_t I, bool Gone, bool Built, const Made* Kid)
    {
        const uint32_t Bit = 1u << I;
        if (Built)
        {
            V.Created |= Bit;
            V.Kid[I] = *Kid;
        }
        else if (Gone)
        {
            if (Insert) V.NLeaf |= Bit;
            else V.NOcc &= ~Bit;
        }
    }
    // Runs task K in worker W's walk.
    void Run(Task& K, GeometryWalk& W)
    {
        if (K.Build) K.Result = W.Build(K.L, K.B, K.E, K.R.Blk, !Insert, K.Kid);
        else if (Insert) K.Result = W.Insert(K.R, K.L, K.B, K.E, false);
        else K.Result = W.Delete(K.R, K.L, K.B, K.E, false);
    }
    // After the tasks: their results into the top nodes, which close children first.
    void Close()
    {
        for (const Task& K : Tasks) Settle(Tops[K.Parent].V, K.Octant, K.Build != K.Result, K.Build && K.Result, &K.Kid);
        for (size_t I = Tops.size(); I-- > 0;)
        {
            Top& Tp = Tops[I];
            const bool Gone = Insert ? Tp.V.NLeaf == 0xFFu : !Tp.V.NOcc;
            const bool Root = Tp.Parent == kNoParent;
            const bool Out = Wk.Close(Tp.V, Gone, Root);
            if (!Root) Settle(Tops[Tp.Parent].V, Tp.Octant, Out, false, nullptr);
        }
    }
};

// After a parallel walk: every worker ends with a partly used block of its own, where one walk
// leaves one. When the scene's last block is new to the edit and another block's tail can take
// its nodes, they move there and the block goes: its near pointers shift by the new offset, its
// far pointers join the end of that block's table, and every far pointer into it (of any block),
// the root and the queued frees are renamed. Every write to storage that existed before goes
// through T (logged); what can fail (the table's capacity, the log's) comes before the first.
void FoldLastBlock(Transaction& T)
{
    sbr_svo& S = T.S;
    EditState& E = T.E;
    if (S.Blocks.size() < 2 || S.Blocks.size() <= E.SnapBlocks) return;
    const uint32_t Bl = uint32_t(S.Blocks.size() - 1);
    Block* L = S.Blocks[Bl];
    const uint32_t U = L->NextFreeSlot;
    uint32_t Bd = kNone, Best = 0; // the block with the most tail room that takes it all
    for (uint32_t B = 0; B < Bl; ++B)
    {
        const Block* X = S.Blocks[B];
        const uint32_t Room = kEntriesPerBlock - X->NextFreeSlot;
        if (Room >= U && Room > Best && X->FarPtrs.size() + L->FarPtrs.size() <= size_t(SBR_NODE_MAX_CHILD_PTR) + 1u)
        {
            Best = Room;
            Bd = B;
        }
    }
    if (Bd == kNone) return;
    Block* Dst = S.Blocks[Bd];
    const uint32_t O = Dst->NextFreeSlot, FO = uint32_t(Dst->FarPtrs.size());
    for (uint32_t I = 0; I < U; ++I) // the pointers of the moved nodes must fit 15 bits
    {
        const uint32_t W = L->Entries[I];
        if (NonLeafMask(W) && ChildPtr(W) + (IsFar(W) ? FO : O) > SBR_NODE_MAX_CHILD_PTR) return;
    }
    size_t Into = S.Root.Blk == Bl ? 1 : 0; // far pointers into the block, to rename
    for (uint32_t B = 0; B < Bl; ++B)
        for (const FarPtr& F : S.Blocks[B]->FarPtrs) Into += F.BlkIndex == Bl;
    T.Touch(Bd);
    Dst->FarPtrs.reserve(size_t(FO) + L->FarPtrs.size());
    E.Log.reserve(E.Log.size() + 2 * Into);
    E.Changed.reserve(E.Changed.size() + 1); // Bd may join the list
    // Nothing below throws.
    const uint32_t Slot = TakeTail(*Dst, Bd, E, U, false, false, Transaction::UndoWrites{T});
    for (uint32_t I = 0; I < U; ++I)
    {
        const uint32_t W = L->Entries[I];
        Dst->Entries[Slot + I] = NonLeafMask(W) ? MakeNode(LeafMask(W), OccupiedMask(W), ChildPtr(W) + (IsFar(W) ? FO : O), IsFar(W)) : W;
    }
    if (U) T.Mark(Bd, &BlockEdit::DirtyNodes, Slot, Slot + U);
    Dst->FarPtrs.insert(Dst->FarPtrs.end(), L->FarPtrs.begin(), L->FarPtrs.end());
    if (!L->FarPtrs.empty()) T.Mark(Bd, &BlockEdit::DirtyFar, FO, uint32_t(Dst->FarPtrs.size()));
    for (uint32_t B = 0; B < Bl; ++B)
    {
        Vec<FarPtr>& Tb = S.Blocks[B]->FarPtrs;
        for (uint32_t I = 0; I < Tb.size(); ++I)
            if (Tb[I].BlkIndex == Bl) T.SetFar(B, I, FarPtr{Bd, Tb[I].NodeOffset + O});
    }
    if (S.Root.Blk == Bl) S.Root = NodeRef{Bd, S.Root.Slot + O};
    auto Rename = [&](Vec<EditState::Pending>& Frees) {
        for (EditState::Pending& P : Frees)
            if (P.Blk == Bl && P.Kind != kFreeRecs)
            {
                P.Blk = Bd;
                P.Index += P.Kind == kFreeFar ? FO : O;
            }
    };
    Rename(E.Frees);
    for (size_t I = 0; I < T.PartCount; ++I) Rename(T.Parts[I]->Frees);
    E.Changed.erase(std::remove(E.Changed.begin() + E.SnapChanged, E.Changed.end(), Bl), E.Changed.end());
    if (E.AllocBlock == Bl) E.AllocBlock = Bd;
    for (size_t I = 0; I < T.PartCount; ++I)
        if (T.Parts[I]->AllocBlock == Bl) T.Parts[I]->AllocBlock = Bd;
    E.Used -= U;
    S.Blocks.pop_back();
    L->~Block();
    S.Mem.Release(L, sizeof(Block));
}

} // namespace
} // namespace batchwalk
} // namespace sbr

namespace sbr {

using namespace batchwalk;

uint64_t BatchGeometryParallel(Transaction& T, BatchWorkers& P, bool Insert, const uint64_t* Keys, size_t N, bool Drop)
{
    if (!N) return 0;
    sbr_svo& S = T.S;
    // Every block a worker can reach is snapshotted now, so that the workers never snapshot. The
    // blocks with the most room at their end (past the largest region) are where the workers
    // other than the first start allocating (the first goes on in the edit's block), so that
    // each batch does not leave new, partly used blocks behind.
    Vec<std::pair<uint32_t, uint32_t>> Roomy(HookAllocator<std::pair<uint32_t, uint32_t>>(&S.Mem)); // (room, block)
    for (uint32_t B = 0; B < S.Blocks.size(); ++B)
    {
        T.Touch(B);
        const uint32_t Room = kEntriesPerBlock - S.Blocks[B]->NextFreeSlot;
        if (B != T.E.AllocBlock && Room > GeometryWalk::kRegionMax) Roomy.push_back({Room, B});
    }
    const size_t Extra = std::min(Roomy.size(), P.Count - 1);
    std::partial_sort(Roomy.begin(), Roomy.begin() + Extra, Roomy.end(), std::greater<std::pair<uint32_t, uint32_t>>());
    for (size_t W = 0; W < P.Count; ++W)
    {
        EditState& E = *P.States[W];
        E.Epoch = T.E.Epoch;
        E.Weights = T.E.Weights;
        E.AllocBlock = W == 0 ? T.E.AllocBlock : W <= Extra ? Roomy[W - 1].second : kNone;
    }
    // A delete queues about three runs an entry (BatchDeleteGeometry): each worker's queue is
    // reserved for its share at once. With Drop, the workers decide to drop on their summed counts.
    if (!Insert)
        for (size_t W = 0; W < P.Count; ++W) P.States[W]->Frees.reserve(3 * N / P.Count + 1024);
    const uint64_t DropAt = Drop && !Insert ? DropLimit(T.E) : ~uint64_t(0);
    T.Parts = P.States;
    T.PartCount = P.Count;
    GeometryWalk Wk{T, Keys, S.MaxDepth};
    Wk.DropAt = Wk.NextCheck = DropAt;
    Wk.Expect = N;
    ParallelWalk Pw{Wk, Insert, P.Split, Vec<ParallelWalk::Top>(HookAllocator<ParallelWalk::Top>(&S.Mem)),
                    Vec<ParallelWalk::Task>(HookAllocator<ParallelWalk::Task>(&S.Mem))};
    Pw.Tops.reserve(ParallelWalk::MaxTops(P.Split));
    Pw.Plan(S.Root, 0, 0, N, ParallelWalk::kNoParent, 0);
    // Per worker: voxels changed; node slots queued (and of those, added to the sums) and dropped,
    // codes seen, and whether it drops.
    Vec<uint64_t> Changed(P.Count, 0u, HookAllocator<uint64_t>(&S.Mem)), Queued(P.Count, 0u, HookAllocator<uint64_t>(&S.Mem)),
        Flushed(P.Count, 0u, HookAllocator<uint64_t>(&S.Mem)), Dropped(P.Count, 0u, HookAllocator<uint64_t>(&S.Mem)),
        Seen(P.Count, 0u, HookAllocator<uint64_t>(&S.Mem));
    Vec<uint8_t> Drops(P.Count, 0u, HookAllocator<uint8_t>(&S.Mem));
    DropShare Share;
    ParallelFor(Pw.Tasks.size(), uint32_t(P.Count), [&](size_t I, uint32_t W) {
        Transaction Tw(S, *P.States[W], *P.Claims, W);
        GeometryWalk Part{Tw, Keys, S.MaxDepth};
        Part.DropAt = DropAt;
        Part.Expect = N;
        Part.Share = &Share;
        Part.Queued = Queued[W];
        Part.Flushed = Flushed[W];
        Part.NextCheck = DropAt == ~uint64_t(0) ? DropAt : Part.Queued + 4096;
        Part.Seen = Seen[W];
        Part.Drop = Drops[W] != 0 || Share.Any.load(std::memory_order_relaxed);
        Pw.Run(Pw.Tasks[I], Part);
        Changed[W] += Part.Changed;
        Queued[W] = Part.Queued;
        Flushed[W] = Part.Flushed;
        Seen[W] = Part.Seen;
        Dropped[W] += Part.Dropped;
        Drops[W] = Part.Drop;
    });
    // The workers' allocation counts, change lists and last blocks join the edit's.
    size_t Listed = T.E.Changed.size();
    for (size_t W = 0; W < P.Count; ++W)
    {
        const EditState& E = *P.States[W];
        T.E.Used += E.Used;
        T.E.Waste += E.Waste;
        Listed += E.Changed.size();
        Wk.Changed += Changed[W];
    }
    T.E.Changed.reserve(Listed);
    for (size_t W = 0; W < P.Count; ++W) T.E.Changed.insert(T.E.Changed.end(), P.States[W]->Changed.begin(), P.States[W]->Changed.end());
    if (P.States[0]->AllocBlock != kNone) T.E.AllocBlock = P.States[0]->AllocBlock;
    uint64_t Gone = 0; // node slots the workers dropped
    for (size_t W = 0; W < P.Count; ++W)
    {
        Wk.Drop = Wk.Drop || Drops[W];
        Gone += Dropped[W];
    }
    Pw.Close(); // the top nodes drop their storage too where a worker did (the compaction follows)
    if (Wk.Drop) CompactForDelete(T, Gone + Wk.Dropped, uint32_t(P.Count));
    else FoldLastBlock(T);
    return Wk.Changed;
}

} // namespace sbr
