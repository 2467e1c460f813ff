// Compaction (report 8.1.3), attribute weights, the edit invariants of the validator, change
// tracking for GPU uploads, edit options and empty scenes.
#include "edit/edit.h"
#include "core/parallel.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace sbr {

uint64_t UsedSlots(const sbr_svo& S)
{
    uint64_t N = 0;
    for (const Block* B : S.Blocks) N += B->NextFreeSlot;
    return N;
}

uint64_t WastedSlots(const sbr_svo& S)
{
    uint64_t N = 0;
    for (const Block* B : S.Blocks) N += B->Edit.WasteSlots;
    return N;
}

namespace {

// Fills the weights of the subtree at R (of level Level); with Split > Level, the nodes of level
// Split already have theirs (only the levels above them are summed).
float FillWeights(sbr_svo& S, NodeRef R, uint32_t Level, uint32_t Split = ~0u)
{
    if (Level == Split) return S.Blocks[R.Blk]->Weight[R.Slot];
    uint32_t W = S.Node(R);
    uint32_t H = S.MaxDepth - Level - 1;
    float Sum = float(PopCount(LeafMask(W))) * OctantVoxels(H);
    if (NonLeafMask(W))
    {
        NodeRef C = S.FirstChild(R);
        for (uint32_t I = 0, K = PopCount(NonLeafMask(W)); I < K; ++I)
            Sum += FillWeights(S, NodeRef{C.Blk, C.Slot + I}, Level + 1, Split);
    }
    S.Blocks[R.Blk]->Weight[R.Slot] = Sum;
    return Sum;
}

// The stored nodes of level L below R (of level Level) into Out (room for 8^(L - Level)).
void NodesAt(const sbr_svo& S, NodeRef R, uint32_t Level, uint32_t L, NodeRef* Out, size_t& N)
{
    if (Level == L)
    {
        Out[N++] = R;
        return;
    }
    const uint32_t W = S.Node(R);
    if (!NonLeafMask(W)) return;
    const NodeRef C = S.FirstChild(R);
    for (uint32_t I = 0, K = PopCount(NonLeafMask(W)); I < K; ++I) NodesAt(S, NodeRef{C.Blk, C.Slot + I}, Level + 1, L, Out, N);
}

// Re-packs the tree into fresh blocks in the build's order: post-order sibling arrays, a new
// block whenever an array does not fit, near pointers within a block, far pointers across.
// Prog (optional) hears the fraction of the live slots placed, every 1/256 of them (at least
// 1024 slots apart); its Cancelled unwinds through here, and the destructor frees the copy.
//
// Walk keeps its own stack (one frame per level: a sibling array whose children arrays are being
// placed), the current frame and the fill state of the current block in locals (node writes
// through a uint32_t pointer would otherwise make every member and frame field be reloaded),
// and places the arrays of level MaxDepth - 1 (no stored children: the validator's invariant;
// the most numerous) without a frame. A block's far pointers, attribute offsets, records and
// weights are gathered in scratch arrays (sized once: the smaller of a block and the live slots)
// and copied into exactly sized vectors when the block is sealed, instead of growing each vector
// per node and shrinking it after (the scratch: at most 12 bytes a slot, 2 MiB more with
// colours and normals). The same layout as the recursive version it replaced; W3 (d = 10
// shell, one automatic compaction of 2.42M live slots during the deletes): 209M -> 126M
// instructions (callgrind), SBR_CompactScene after the deletes 7.1 -> 4.1 ms.
struct Repacker
{
    static constexpr uint32_t kMasks = SBR_NODE_LEAF_MASK | SBR_NODE_OCCUPIED_MASK; // a node without its pointer

    sbr_svo& S;
    Vec<Block*> NB;
    Block* CurB = nullptr;            // the block being filled (NB.back()), null before the first
    uint32_t Cur = kNone;             // its index in NB
    uint32_t Next = kEntriesPerBlock; // its next free slot (full before the first block)
    const uint32_t Stride;            // attribute bytes per record (0: none)
    const bool Weights;
    ProgressReporter* Prog;
    uint64_t Placed = 0, NextReport = ~uint64_t(0), ReportStep = 0;
    double Live = 1;
    // the current block's far pointers, attribute offsets (one per slot), records and weights
    Vec<FarPtr> Far;
    Vec<uint32_t> Base;
    Vec<uint8_t> Recs;
    Vec<float> Wt;
    uint32_t NFar = 0;
    size_t RecBytes = 0;

    Repacker(sbr_svo& Scene, bool W, ProgressReporter* P, uint64_t LiveSlots)
        : S(Scene), NB(HookAllocator<Block*>(&Scene.Mem)), Stride(Scene.AttrStride), Weights(W && Scene.AttrStride != 0),
          Prog(P), ReportStep(std::max<uint64_t>(1024, LiveSlots / 256)), Live(double(std::max<uint64_t>(1, LiveSlots))),
          Far(HookAllocator<FarPtr>(&Scene.Mem)), Base(HookAllocator<uint32_t>(&Scene.Mem)),
          Recs(HookAllocator<uint8_t>(&Scene.Mem)), Wt(HookAllocator<float>(&Scene.Mem))
    {
        if (Prog) NextReport = ReportStep;
        // A block holds at most this many of the live slots: one far pointer, attribute offset and
        // weight each at most, and eight records.
        const size_t Slots = size_t(std::min<uint64_t>(kEntriesPerBlock, std::max<uint64_t>(1, LiveSlots)));
        Far.resize(Slots);
        if (Stride)
        {
            Base.resize(Slots);
            Recs.resize(Slots * 8 * Stride);
            if (Weights) Wt.resize(Slots);
        }
    }
    ~Repacker()
    {
        for (Block* B : NB)
        {
            B->~Block();
            S.Mem.Release(B, sizeof(Block));
        }
    }
    // Gives the current block its slot count and exactly sized copies of the scratch arrays.
    void Seal()
    {
        Block* B = CurB;
        B->NextFreeSlot = Next;
        B->FarPtrs.assign(Far.data(), Far.data() + NFar);
        if (Stride)
        {
            B->AttrBase.assign(Base.data(), Base.data() + Next);
            B->AttrRecords.assign(Recs.data(), Recs.data() + RecBytes);
            if (Weights) B->Weight.assign(Wt.data(), Wt.data() + Next);
        }
    }
    void NewBlock()
    {
        NB.reserve(NB.size() + 1);
        void* P = S.Mem.Allocate(sizeof(Block), alignof(Block));
        Block* B = new (P) Block(&S.Mem);
        NB.push_back(B);
        if (CurB) Seal();
        CurB = B;
        Cur = uint32_t(NB.size() - 1);
        Next = 0;
        NFar = 0;
        RecBytes = 0;
    }
    void Report()
    {
        NextReport = Placed + ReportStep;
        Prog->Report(std::min(0.999, double(Placed) / Live)); // the root comes last: never all placed here
    }
    // The first of K consecutive slots in the current block (a new one when they do not fit).
    uint32_t Alloc(uint32_t K)
    {
        if (Placed >= NextReport) Report();
        Placed += K;
        if (Next + K > kEntriesPerBlock) NewBlock();
        const uint32_t At = Next;
        Next += K;
        return At;
    }
    // The attributes (and weight) of the stored node at FB:Slot (word W) go with the new slot At.
    void CopyAttrs(const Block* FB, uint32_t Slot, uint32_t W, uint32_t At)
    {
        const size_t Bytes = size_t(PopCount(OccupiedMask(W))) * Stride;
        Base[At] = uint32_t(RecBytes / Stride);
        if (Bytes) std::memcpy(Recs.data() + RecBytes, FB->AttrRecords.data() + size_t(FB->AttrBase[Slot]) * Stride, Bytes);
        RecBytes += Bytes;
        if (Weights) Wt[At] = FB->Weight[Slot];
    }
    // The new word, in block Blk (the current one), of the stored node W whose children array (if
    // any) went to Kids.
    uint32_t Word(uint32_t W, const NodeRef& Kids, uint32_t Blk) // Kids is read only for a node with children
    {
        uint32_t N = W & kMasks;
        if (!NonLeafMask(W)) return N;
        if (Kids.Blk == Blk) return N | Kids.Slot << SBR_NODE_CHILD_PTR_SHIFT;
        Far[NFar] = FarPtr{Kids.Blk, Kids.Slot};
        return N | NFar++ << SBR_NODE_CHILD_PTR_SHIFT | SBR_NODE_FAR_BIT;
    }
    // Places the children of the stored node R (which has some), their subtrees first; returns
    // where they went. Frame D holds a sibling array of level D + 1, whose children arrays are of
    // level D + 2.
    template <bool Attrs>
    NodeRef Walk(NodeRef R)
    {
        struct Frame
        {
            const Block* B; // the sibling array: its block and first slot, size
            uint32_t Slot, K;
            uint32_t I;     // the next sibling to look at
            NodeRef Loc[8]; // where the siblings' children arrays went
        };
        Block* const* Blocks = S.Blocks.data();
        uint32_t* Dst = CurB ? CurB->Entries : nullptr;
        uint32_t Nx = Next, Cr = Cur;
        uint64_t Pl = Placed;
        auto Take = [&](uint32_t K) -> uint32_t {
            if (Pl >= NextReport) // never without Prog
            {
                Placed = Pl;
                Report();
            }
            Pl += K;
            if (Nx + K > kEntriesPerBlock)
            {
                Next = Nx;
                NewBlock();
                Dst = CurB->Entries;
                Cr = Cur;
                Nx = 0;
            }
            const uint32_t At = Nx;
            Nx += K;
            return At;
        };
        // The K nodes at FB:Slot, none with stored children: copied without their pointers.
        auto Flat = [&](const Block* FB, uint32_t Slot, uint32_t K) -> NodeRef {
            const uint32_t At = Take(K);
            const uint32_t* Src = FB->Entries + Slot;
            for (uint32_t J = 0; J < K; ++J) Dst[At + J] = Src[J] & kMasks;
            if (Attrs)
                for (uint32_t J = 0; J < K; ++J) CopyAttrs(FB, Slot + J, Src[J], At + J);
            return NodeRef{Cr, At};
        };
        // The K nodes at FB:Slot, whose children arrays went to Loc.
        auto Place = [&](const Block* FB, uint32_t Slot, uint32_t K, const NodeRef* Loc) -> NodeRef {
            const uint32_t At = Take(K);
            const uint32_t* Src = FB->Entries + Slot;
            for (uint32_t J = 0; J < K; ++J)
            {
                Dst[At + J] = Word(Src[J], Loc[J], Cr);
                if (Attrs) CopyAttrs(FB, Slot + J, Src[J], At + J);
            }
            return NodeRef{Cr, At};
        };
        auto Sync = [&]() {
            Next = Nx;
            Placed = Pl;
        };
        // The block and first slot of the children of the node with word W stored in block B.
        auto ChildrenOf = [&](const Block* B, uint32_t W, const Block*& CB, uint32_t& CS) {
            CB = B;
            CS = ChildPtr(W);
            if (!IsFar(W)) return;
            const FarPtr& P = B->FarPtrs[CS];
            CB = Blocks[P.BlkIndex];
            CS = P.NodeOffset;
        };
        const NodeRef C0 = S.FirstChild(R);
        const uint32_t K0 = PopCount(NonLeafMask(S.Node(R)));
        if (S.MaxDepth <= 2) // R is the root, its children of level 1 (MaxDepth - 1 or deeper)
        {
            const NodeRef A = Flat(Blocks[C0.Blk], C0.Slot, K0);
            Sync();
            return A;
        }
        Frame St[SBR_MAX_DEPTH];
        const uint32_t FlatFrame = S.MaxDepth - 3; // the frame whose children arrays are of level MaxDepth - 1
        uint32_t D = 0;
        const Block* FB = Blocks[C0.Blk]; // the current frame
        uint32_t FS = C0.Slot, FK = K0, FI = 0;
        for (;;)
        {
            if (D == FlatFrame)
                for (uint32_t I = 0; I < FK; ++I)
                {
                    const uint32_t W = FB->Entries[FS + I];
                    const uint32_t NL = NonLeafMask(W);
                    if (!NL) continue;
                    const Block* CB;
                    uint32_t CS;
                    ChildrenOf(FB, W, CB, CS);
                    St[D].Loc[I] = Flat(CB, CS, PopCount(NL));
                }
            else
            {
                while (FI < FK && !NonLeafMask(FB->Entries[FS + FI])) ++FI;
                if (FI < FK) // descend into the next sibling with children
                {
                    const uint32_t W = FB->Entries[FS + FI];
                    const Block* CB;
                    uint32_t CS;
                    ChildrenOf(FB, W, CB, CS);
                    Frame& F = St[D++];
                    F.B = FB;
                    F.Slot = FS;
                    F.K = FK;
                    F.I = FI + 1;
                    FB = CB;
                    FS = CS;
                    FK = PopCount(NonLeafMask(W));
                    FI = 0;
                    continue;
                }
            }
            // Every child array below the current frame is placed: now its own array.
            const NodeRef A = Place(FB, FS, FK, St[D].Loc);
            if (D == 0)
            {
                Sync();
                return A;
            }
            const Frame& F = St[--D];
            FB = F.B;
            FS = F.Slot;
            FK = F.K;
            FI = F.I;
            St[D].Loc[FI - 1] = A;
        }
    }
};

} // namespace

void EnsureWeights(sbr_svo& S, EditState& E)
{
    if (!S.AttrStride || E.Weights) return;
    try
    {
        for (Block* B : S.Blocks) B->Weight.resize(B->NextFreeSlot);
    }
    catch (...)
    {
        for (Block* B : S.Blocks) Vec<float>(HookAllocator<float>(&S.Mem)).swap(B->Weight);
        throw;
    }
    // The first attribute edit of a scene waits for this: the subtrees of level 3 (up to 512) go to
    // worker threads when the tree is large (d = 11 shell with colours and normals, 5.3M nodes: a
    // 62 ms first edit on one thread).
    constexpr uint32_t kSplit = 3;
    const uint32_t Threads = ThreadCount(0);
    if (Threads > 1 && S.MaxDepth > kSplit + 1 && E.Used > (uint64_t(1) << 18))
    {
        NodeRef Tasks[1u << (3 * kSplit)];
        size_t N = 0;
        NodesAt(S, S.Root, 0, kSplit, Tasks, N);
        ParallelFor(N, Threads, [&](size_t I, uint32_t) { FillWeights(S, Tasks[I], kSplit); });
        FillWeights(S, S.Root, 0, kSplit);
    }
    else
        FillWeights(S, S.Root, 0);
    E.Weights = true;
}

void CompactScene(sbr_svo& S, ProgressReporter* Prog)
{
    EditState& E = GetEditState(S);
    Repacker P(S, E.Weights, Prog, E.Used - E.Waste);
    NodeRef Kids{0, 0};
    if (NonLeafMask(S.Node(S.Root))) Kids = S.AttrStride ? P.Walk<true>(S.Root) : P.Walk<false>(S.Root);
    const uint32_t RootAt = P.Alloc(1);
    P.CurB->Entries[RootAt] = P.Word(S.Node(S.Root), Kids, P.Cur);
    if (S.AttrStride) P.CopyAttrs(S.Blocks[S.Root.Blk], S.Root.Slot, S.Node(S.Root), RootAt);
    const NodeRef Root{P.Cur, RootAt};
    P.Seal();
    // Everything is in place: nothing below may fail.
    E.Changed.reserve(P.NB.size()); // may throw: the old tree (and its change list) is still intact
    E.Changed.clear();
    Vec<sbr_svo::Arena> NoArenas(HookAllocator<sbr_svo::Arena>(&S.Mem));
    for (Block* B : S.Blocks)
    {
        bool InArena = B->InArena;
        B->~Block();
        if (!InArena) S.Mem.Release(B, sizeof(Block));
    }
    for (const sbr_svo::Arena& A : S.Arenas) S.Mem.Release(A.Ptr, A.Bytes);
    S.Arenas.swap(NoArenas);
    S.Blocks.swap(P.NB);
    P.NB.clear();
    S.Blocks.shrink_to_fit();
    S.Root = Root;
    DropCells(E);
    E.Used = 0;
    for (uint32_t I = 0; I < S.Blocks.size(); ++I)
    {
        Block* B = S.Blocks[I];
        B->Edit.DirtyNodes.Clear();
        B->Edit.DirtyNodes.Add(0, B->NextFreeSlot);
        B->Edit.DirtyFar.Clear();
        B->Edit.DirtyFar.Add(0, uint32_t(B->FarPtrs.size()));
        B->Edit.DirtyAttr.Clear();
        B->Edit.DirtyAttr.Add(0, uint32_t(B->AttrRecords.size()));
        B->Edit.Listed = 1;
        E.Changed.push_back(I);
        E.Used += B->NextFreeSlot;
    }
    E.Waste = 0;
    E.AllocBlock = uint32_t(S.Blocks.size() - 1);
    E.Relaid = 1;
    E.RootChanged = 1;
    ++E.Compactions;
}

void AutoCompact(sbr_svo& S) noexcept
{
    try
    {
        CompactScene(S);
    }
    catch (...)
    {
        // Out of memory for the copy: the tree is unchanged, and still valid.
    }
}

// ---- validator: the invariants edits add ----------------------------------------------------
namespace {

struct Checker
{
    const sbr_svo& S;
    char* Problem;
    size_t Size;
    Vec<uint8_t> SlotMark, FarMark, RecMark;
    Vec<size_t> SlotAt, FarAt, RecAt; // per block: offset of its marks
    bool Weights;
    Checker(const sbr_svo& Sc, char* P, size_t N, Memory* M)
        : S(Sc), Problem(P), Size(N), SlotMark(HookAllocator<uint8_t>(M)), FarMark(HookAllocator<uint8_t>(M)),
          RecMark(HookAllocator<uint8_t>(M)), SlotAt(HookAllocator<size_t>(M)), FarAt(HookAllocator<size_t>(M)),
          RecAt(HookAllocator<size_t>(M)), Weights(Sc.Edit && Sc.Edit->Weights)
    {
    }
    bool Bad(const char* Fmt, uint32_t A, uint32_t B, uint32_t C = 0)
    {
        std::snprintf(Problem, Size, Fmt, A, B, C);
        return false;
    }
    bool Walk(NodeRef R, uint32_t Level, double& Voxels)
    {
        const Block* B = S.Blocks[R.Blk];
        uint8_t& M = SlotMark[SlotAt[R.Blk] + R.Slot];
        if (M) return Bad("node %u:%u is reached twice", R.Blk, R.Slot);
        M = 1;
        uint32_t W = B->Entries[R.Slot];
        uint32_t H = S.MaxDepth - Level - 1;
        Voxels = double(PopCount(LeafMask(W))) * std::ldexp(1.0, int(3 * H));
        if (S.AttrStride)
        {
            uint32_t Base = B->AttrBase[R.Slot];
            for (uint32_t I = 0, K = PopCount(OccupiedMask(W)); I < K; ++I)
            {
                uint8_t& RM = RecMark[RecAt[R.Blk] + Base + I];
                if (RM) return Bad("node %u:%u shares attribute record %u with another node", R.Blk, R.Slot, Base + I);
                RM = 1;
            }
        }
        if (NonLeafMask(W))
        {
            if (IsFar(W))
            {
                uint8_t& FM = FarMark[FarAt[R.Blk] + ChildPtr(W)];
                if (FM) return Bad("far pointer %u of block %u is used twice (node slot %u)", ChildPtr(W), R.Blk, R.Slot);
                FM = 1;
            }
            NodeRef C = S.FirstChild(R);
            for (uint32_t I = 0, K = PopCount(NonLeafMask(W)); I < K; ++I)
            {
                double V;
                if (!Walk(NodeRef{C.Blk, C.Slot + I}, Level + 1, V)) return false;
                Voxels += V;
            }
        }
        if (Weights)
        {
            double Wt = B->Weight[R.Slot];
            if (std::fabs(Wt - Voxels) > 1e-4 * Voxels + 0.5)
                return Bad("node %u:%u weight %u differs from the voxels below it", R.Blk, R.Slot, uint32_t(Wt));
        }
        return true;
    }
    bool Run()
    {
        size_t NS = 0, NF = 0, NR = 0;
        for (const Block* B : S.Blocks)
        {
            SlotAt.push_back(NS);
            FarAt.push_back(NF);
            RecAt.push_back(NR);
            NS += B->NextFreeSlot;
            NF += B->FarPtrs.size();
            NR += S.AttrStride ? B->AttrRecords.size() / S.AttrStride : 0;
        }
        SlotMark.assign(NS, 0);
        FarMark.assign(NF, 0);
        RecMark.assign(NR, 0);
        for (uint32_t Bi = 0; Bi < S.Blocks.size(); ++Bi)
        {
            const Block* B = S.Blocks[Bi];
            if (S.AttrStride && B->AttrBase.size() < B->NextFreeSlot) return Bad("block %u has %u attribute offsets for more slots", Bi, uint32_t(B->AttrBase.size()));
            if (Weights && B->Weight.size() < B->NextFreeSlot) return Bad("block %u has %u weights for more slots", Bi, uint32_t(B->Weight.size()));
        }
        double V;
        if (!Walk(S.Root, 0, V)) return false;
        uint64_t Waste = 0;
        for (uint32_t Bi = 0; Bi < S.Blocks.size(); ++Bi)
        {
            const Block* B = S.Blocks[Bi];
            uint32_t Free = 0;
            for (uint32_t L = 1; L <= 8; ++L)
            {
                uint32_t Steps = 0;
                for (uint32_t P = B->Edit.FreeNodes[L]; P != kNone; P = B->Entries[P])
                {
                    if (++Steps > B->NextFreeSlot || P + L > B->NextFreeSlot) return Bad("block %u free run list %u is broken at %u", Bi, L, P);
                    for (uint32_t K = 0; K < L; ++K)
                    {
                        uint8_t& M = SlotMark[SlotAt[Bi] + P + K];
                        if (M) return Bad("block %u slot %u is both free and in use (or free twice)", Bi, P + K);
                        M = 1;
                    }
                    Free += L;
                }
                if ((B->Edit.FreeMask >> L & 1u) != (Steps != 0)) return Bad("block %u: free run list %u and its bit of the free mask disagree", Bi, L);
                if (Steps != B->Edit.FreeRuns[L]) return Bad("block %u counts %u free runs of length %u, its list holds more or fewer", Bi, B->Edit.FreeRuns[L], L);
            }
            if (Free != B->Edit.WasteSlots) return Bad("block %u counts %u wasted slots, its free runs hold %u", Bi, B->Edit.WasteSlots, Free);
            Waste += Free;
            for (uint32_t K = 0; K < B->NextFreeSlot; ++K)
                if (!SlotMark[SlotAt[Bi] + K]) return Bad("block %u slot %u is neither reachable nor free (leaked)", Bi, K);
            uint32_t FreeFar = 0, Steps = 0;
            for (uint32_t P = B->Edit.FreeFar; P != kNone; P = B->FarPtrs[P].NodeOffset)
            {
                if (++Steps > B->FarPtrs.size() || P >= B->FarPtrs.size() || B->FarPtrs[P].BlkIndex != kNone)
                    return Bad("block %u far pointer free list is broken at %u%c", Bi, P, ' ');
                uint8_t& M = FarMark[FarAt[Bi] + P];
                if (M) return Bad("block %u far pointer %u is both free and in use", Bi, P);
                M = 1;
                ++FreeFar;
            }
            if (FreeFar != B->Edit.WasteFarPtrs) return Bad("block %u counts %u wasted far pointers, its free list holds %u", Bi, B->Edit.WasteFarPtrs, FreeFar);
            for (uint32_t K = 0; K < B->FarPtrs.size(); ++K)
                if (!FarMark[FarAt[Bi] + K]) return Bad("block %u far pointer %u is neither used nor free (leaked)", Bi, K);
            if (S.AttrStride)
            {
                uint32_t Recs = uint32_t(B->AttrRecords.size() / S.AttrStride), FreeRecs = 0;
                for (uint32_t L = 1; L <= 8; ++L)
                {
                    uint32_t St = 0;
                    for (uint32_t P = B->Edit.FreeRecs[L]; P != kNone;
                         P = reinterpret_cast<const uint32_t*>(B->AttrRecords.data())[size_t(P) * (S.AttrStride / 4)])
                    {
                        if (++St > Recs || P + L > Recs) return Bad("block %u free record list %u is broken at %u", Bi, L, P);
                        for (uint32_t K = 0; K < L; ++K)
                        {
                            uint8_t& M = RecMark[RecAt[Bi] + P + K];
                            if (M) return Bad("block %u record %u is both free and in use", Bi, P + K);
                            M = 1;
                        }
                        FreeRecs += L;
                    }
                }
                if (FreeRecs != B->Edit.WasteRecords) return Bad("block %u counts %u wasted records, its free runs hold %u", Bi, B->Edit.WasteRecords, FreeRecs);
                for (uint32_t K = 0; K < Recs; ++K)
                    if (!RecMark[RecAt[Bi] + K]) return Bad("block %u attribute record %u is neither used nor free (leaked)", Bi, K);
            }
        }
        const EditState& E = *S.Edit;
        if (E.Waste != Waste) return Bad("the scene counts %u wasted slots, the blocks %u%c", uint32_t(E.Waste), uint32_t(Waste), ' ');
        if (E.Used != UsedSlots(S)) return Bad("the scene counts %u used slots, the blocks %u%c", uint32_t(E.Used), uint32_t(UsedSlots(S)), ' ');
        uint32_t Listed = 0;
        for (const Block* B : S.Blocks) Listed += B->Edit.Listed;
        if (Listed != E.Changed.size()) return Bad("%u blocks are marked changed, %u listed%c", Listed, uint32_t(E.Changed.size()), ' ');
        for (uint32_t Bi : E.Changed)
            if (Bi >= S.Blocks.size() || !S.Blocks[Bi]->Edit.Listed) return Bad("changed block %u is not marked%c%c", Bi, ' ', ' ');
        if (E.Cells.Valid)
        {
            Vec<uint32_t> Fresh(HookAllocator<uint32_t>(const_cast<Memory*>(&S.Mem)));
            BuildCells(S, Fresh);
            for (uint32_t I = 0; I < Fresh.size(); ++I)
                if (I >= E.Cells.Ref.size() || Fresh[I] != E.Cells.Ref[I])
                    return Bad("cell table entry %u holds %u, the tree %u", I, I < E.Cells.Ref.size() ? E.Cells.Ref[I] : kNone, Fresh[I]);
        }
        return true;
    }
};

} // namespace

bool ValidateEdits(const sbr_svo& S, char* Problem, size_t ProblemSize)
{
    if (!S.Edit) return true; // as built: packed exactly, nothing orphaned
    Checker C(S, Problem, ProblemSize, const_cast<Memory*>(&S.Mem));
    return C.Run();
}

} // namespace sbr

using namespace sbr;

extern "C" {

SBR_API sbr_result SBR_CreateEmptyScene(const sbr_empty_scene_desc* Desc, sbr_svo** OutScene)
{
    return Guard("SBR_CreateEmptyScene", [&]() -> sbr_result {
        if (!OutScene) return Fail(SBR_ERROR_NULL_POINTER, "SBR_CreateEmptyScene: OutScene is NULL");
        *OutScene = nullptr;
        if (!Desc) return Fail(SBR_ERROR_NULL_POINTER, "SBR_CreateEmptyScene: Desc is NULL");
        if (Desc->MaxDepth < 1 || Desc->MaxDepth > SBR_MAX_DEPTH)
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_CreateEmptyScene: MaxDepth %u is outside 1..%d", Desc->MaxDepth, SBR_MAX_DEPTH);
        if (Desc->ScaleExponent < SBR_MIN_SCALE_EXPONENT || Desc->ScaleExponent > SBR_MAX_SCALE_EXPONENT)
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_CreateEmptyScene: ScaleExponent %d is outside %d..%d", Desc->ScaleExponent,
                        SBR_MIN_SCALE_EXPONENT, SBR_MAX_SCALE_EXPONENT);
        if (!(Desc->VoxelSize >= 0) || std::isinf(Desc->VoxelSize))
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_CreateEmptyScene: VoxelSize must be finite and >= 0");
        if (!std::isfinite(Desc->Origin.X) || !std::isfinite(Desc->Origin.Y) || !std::isfinite(Desc->Origin.Z))
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_CreateEmptyScene: Origin must be finite");
        if ((Desc->Allocator.Alloc == nullptr) != (Desc->Allocator.Free == nullptr))
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_CreateEmptyScene: give both Allocator.Alloc and Allocator.Free, or neither");
        Memory Mem;
        Mem.Hooks = Desc->Allocator;
        sbr_svo* S = new (Mem.Allocate(sizeof(sbr_svo), alignof(sbr_svo))) sbr_svo(Desc->Allocator);
        struct Owner
        {
            sbr_svo* S;
            ~Owner() { if (S) SBR_DestroyScene(S); }
        } Own{S};
        S->MaxDepth = Desc->MaxDepth;
        S->ScaleExponent = Desc->ScaleExponent;
        S->Origin = Desc->Origin;
        S->VoxelSize = Desc->VoxelSize > 0 ? Desc->VoxelSize : std::ldexp(1.0, Desc->ScaleExponent - int32_t(Desc->MaxDepth));
        S->HasColour = Desc->HasColour != 0;
        S->HasNormal = Desc->HasNormal != 0;
        S->AttrStride = 4 * (uint32_t(S->HasColour) + uint32_t(S->HasNormal));
        S->ColourOffset = 0;
        S->NormalOffset = S->HasColour ? 4 : 0;
        uint32_t B = S->NewBlock();
        S->Blocks[B]->NextFreeSlot = 1;
        S->Blocks[B]->Entries[0] = 0;
        if (S->AttrStride) S->Blocks[B]->AttrBase.push_back(0);
        S->Root = NodeRef{B, 0};
        *OutScene = S;
        Own.S = nullptr;
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_CompactScene(sbr_svo* Scene)
{
    return Guard("SBR_CompactScene", [&]() -> sbr_result {
        if (!Scene) return Fail(SBR_ERROR_NULL_POINTER, "SBR_CompactScene: Scene is NULL");
        CompactScene(*Scene);
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_CompactSceneWithOptions(sbr_svo* Scene, const sbr_compact_options* Options)
{
    return Guard("SBR_CompactSceneWithOptions", [&]() -> sbr_result {
        if (!Scene) return Fail(SBR_ERROR_NULL_POINTER, "SBR_CompactSceneWithOptions: Scene is NULL");
        const sbr_compact_options Opt = Options ? *Options : sbr_compact_options{};
        ProgressReporter Prog{Opt.Progress, Opt.ProgressUserData};
        const bool NeverEdited = !Scene->Edit;
        sbr_result R = RunCancellable("SBR_CompactSceneWithOptions", Prog, [&]() {
            Prog.Report(0.0);
            CompactScene(*Scene, &Prog);
        });
        // A cancel also drops the edit state this call made, so even TotalBytes is as it was.
        if (R == SBR_ERROR_CANCELLED && NeverEdited) DestroyEditState(*Scene);
        return R;
    });
}

SBR_API sbr_result SBR_SetEditOptions(sbr_svo* Scene, const sbr_edit_options* Options)
{
    return Guard("SBR_SetEditOptions", [&]() -> sbr_result {
        if (!Scene || !Options) return Fail(SBR_ERROR_NULL_POINTER, "SBR_SetEditOptions: %s is NULL", !Scene ? "Scene" : "Options");
        if (std::isnan(Options->CompactWaste)) return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_SetEditOptions: CompactWaste is NaN");
        EditState& E = GetEditState(*Scene);
        E.CompactWaste = Options->CompactWaste == 0 ? 0.5 : Options->CompactWaste;
        E.NeighbourNormals = Options->KeepNeighbourNormals == 0;
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_GetEditStats(const sbr_svo* Scene, sbr_edit_stats* Out)
{
    return Guard("SBR_GetEditStats", [&]() -> sbr_result {
        if (!Scene || !Out) return Fail(SBR_ERROR_NULL_POINTER, "SBR_GetEditStats: %s is NULL", !Scene ? "Scene" : "OutStats");
        *Out = sbr_edit_stats{};
        for (const Block* B : Scene->Blocks)
        {
            Out->UsedSlots += B->NextFreeSlot;
            Out->WastedSlots += B->Edit.WasteSlots;
            Out->WastedFarPtrs += B->Edit.WasteFarPtrs;
            Out->WastedRecords += B->Edit.WasteRecords;
        }
        if (Scene->Edit)
        {
            Out->Compactions = Scene->Edit->Compactions;
            Out->ChangedBlocks = Scene->Edit->Changed.size();
        }
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_TakeChanges(sbr_svo* Scene, sbr_block_change* Out, size_t Capacity, sbr_change_info* Info)
{
    return Guard("SBR_TakeChanges", [&]() -> sbr_result {
        if (!Scene || !Info) return Fail(SBR_ERROR_NULL_POINTER, "SBR_TakeChanges: %s is NULL", !Scene ? "Scene" : "OutInfo");
        *Info = sbr_change_info{};
        Info->Blocks = uint32_t(Scene->Blocks.size());
        Info->RootBlock = Scene->Root.Blk;
        Info->RootSlot = Scene->Root.Slot;
        if (!Scene->Edit) return SBR_OK;
        EditState& E = *Scene->Edit;
        Info->RootChanged = E.RootChanged;
        Info->Relaid = E.Relaid;
        // A block has one entry per dirty range, the i-th entry holding its i-th node, far pointer
        // and record range (empty where that array has fewer); at least one entry per block.
        auto Entries = [&](const Block* B) {
            return std::max<uint32_t>({1u, B->Edit.DirtyNodes.CountBelow(B->NextFreeSlot),
                                       B->Edit.DirtyFar.CountBelow(uint32_t(B->FarPtrs.size())),
                                       B->Edit.DirtyAttr.CountBelow(uint32_t(B->AttrRecords.size()))});
        };
        uint64_t Total = 0;
        for (uint32_t Bi : E.Changed) Total += Entries(Scene->Blocks[Bi]);
        Info->ChangedBlocks = Total;
        if (!Out) return SBR_OK; // count only
        if (Capacity < Total)
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_TakeChanges: %llu change entries do not fit %zu entries",
                        (unsigned long long)Total, Capacity);
        const uint64_t NodeBytes = 4 + (Scene->AttrStride ? 4 : 0);
        size_t N = 0;
        for (uint32_t Bi : E.Changed)
        {
            Block* B = Scene->Blocks[Bi];
            auto Range = [](const DirtyRanges& R, uint32_t I, uint32_t Limit, uint32_t& Lo, uint32_t& Hi) {
                Lo = Hi = 0;
                if (I < R.CountBelow(Limit))
                {
                    Lo = R.R[I].Lo;
                    Hi = std::min(R.R[I].Hi, Limit);
                }
            };
            for (uint32_t I = 0, K = Entries(B); I < K; ++I)
            {
                sbr_block_change C{};
                C.Block = Bi;
                Range(B->Edit.DirtyNodes, I, B->NextFreeSlot, C.NodeBegin, C.NodeEnd);
                Range(B->Edit.DirtyFar, I, uint32_t(B->FarPtrs.size()), C.FarPtrBegin, C.FarPtrEnd);
                Range(B->Edit.DirtyAttr, I, uint32_t(B->AttrRecords.size()), C.AttrBegin, C.AttrEnd);
                Info->Bytes += (C.NodeEnd - C.NodeBegin) * NodeBytes + uint64_t(C.FarPtrEnd - C.FarPtrBegin) * sizeof(FarPtr) +
                               (C.AttrEnd - C.AttrBegin);
                Out[N++] = C;
            }
            B->Edit.DirtyNodes.Clear();
            B->Edit.DirtyFar.Clear();
            B->Edit.DirtyAttr.Clear();
            B->Edit.Listed = 0;
        }
        E.Changed.clear();
        E.RootChanged = 0;
        E.Relaid = 0;
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_GetBlockData(const sbr_svo* Scene, uint32_t Block, sbr_block_data* Out)
{
    return Guard("SBR_GetBlockData", [&]() -> sbr_result {
        if (!Scene || !Out) return Fail(SBR_ERROR_NULL_POINTER, "SBR_GetBlockData: %s is NULL", !Scene ? "Scene" : "OutData");
        if (Block >= Scene->Blocks.size())
            return Fail(SBR_ERROR_OUT_OF_RANGE, "SBR_GetBlockData: block %u of %zu", Block, Scene->Blocks.size());
        const sbr::Block* B = Scene->Blocks[Block];
        *Out = sbr_block_data{};
        Out->Nodes = B->Entries;
        Out->NodeCount = B->NextFreeSlot;
        Out->FarPtrs = reinterpret_cast<const uint32_t*>(B->FarPtrs.data());
        Out->FarPtrCount = uint32_t(B->FarPtrs.size());
        Out->AttrBase = Scene->AttrStride ? B->AttrBase.data() : nullptr;
        Out->AttrRecords = B->AttrRecords.data();
        Out->AttrBytes = B->AttrRecords.size();
        return SBR_OK;
    });
}

} // extern "C"
