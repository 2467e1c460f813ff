// Compaction: re-packing the tree into fresh blocks in the build's order, which gives back the
// slots, far pointers and records the edits left on free lists. SBR_CompactScene does it on
// request; AutoCompact after an edit when the waste is over the scene's limit (edit.h).
#include "edit/edit.h"
#include "core/parallel.h"
#include "edit/batch_walk.h"
#include "edit/group_records.h"

#include <algorithm>
#include <cstring>
#include <memory>

namespace sbr {

namespace {

// Re-packs the tree into fresh blocks in the build's order: post-order sibling arrays, a new
// block whenever an array does not fit, near pointers within a block, far pointers across.
// Prog (optional) hears the fraction of the live slots placed, every 1/256 of them (at least
// 1024 slots apart); its Cancelled unwinds through here, and the destructor frees the copy.
//
// Walk keeps its own stack (one frame per level: a sibling array whose children arrays are being
// placed), the current frame and the fill state of the current block in locals (node writes
// through a uint32_t pointer would otherwise make every member and frame field be reloaded),
// and places the arrays of level MaxDepth - 1 (no stored children: the validator's invariant;
// the most numerous) without a frame. A block's far pointers, records and weights are gathered in
// scratch arrays (sized once: the smaller of a block and the live slots) and copied into exactly
// sized vectors when the block is sealed, so that no vector grows per node (the scratch: at most
// 12 bytes a slot, 2 MiB more with colours and normals). The records go in slot order, so each
// sealed block gets the built layout: its rank directory is the prefix sum of its nodes' counts.
struct Repacker
{
    static constexpr uint32_t kMasks = SBR_NODE_LEAF_MASK | SBR_NODE_OCCUPIED_MASK; // a node without its pointer

    sbr_svo& S;
    Vec<Block*> NB;
    Block* CurB = nullptr;            // the block being filled (NB.back()), null before the first
    uint32_t Cur = kNone;             // its index in NB
    uint32_t Next = kEntriesPerBlock; // its next free slot (full before the first block)
    const uint32_t Stride;            // stream 0's bytes per record (0: none)
    const bool Records;               // the scene has records (built-ins or user channels)
    RecordLayout L;                   // its streams; user channels: L.Streams > 1
    uint32_t UserRow = 0;             // the user streams' bytes of one record (a row of them)
    const bool Weights;
    ProgressReporter* Prog;
    uint64_t Placed = 0, NextReport = ~uint64_t(0), ReportStep = 0;
    double Live = 1;
    // the current block's far pointers, records and weights
    Vec<FarPtr> Far;
    Vec<uint8_t> Recs;
    Vec<uint8_t> URecs; // the current block's user streams, a row per record
    Vec<float> Wt;
    uint32_t NFar = 0;
    size_t RecBytes = 0, NRecs = 0;

    Repacker(sbr_svo& Scene, bool W, ProgressReporter* P, uint64_t LiveSlots)
        : S(Scene), NB(HookAllocator<Block*>(&Scene.Mem)), Stride(Scene.AttrStride), Records(Scene.HasRecords()), Weights(W && Records),
          Prog(P), ReportStep(std::max<uint64_t>(1024, LiveSlots / 256)), Live(double(std::max<uint64_t>(1, LiveSlots))),
          Far(HookAllocator<FarPtr>(&Scene.Mem)), Recs(HookAllocator<uint8_t>(&Scene.Mem)), URecs(HookAllocator<uint8_t>(&Scene.Mem)),
          Wt(HookAllocator<float>(&Scene.Mem))
    {
        L.Of(Scene);
        UserRow = L.Row - L.Stride[0];
        if (Prog) NextReport = ReportStep;
        // A block holds at most this many of the live slots: one far pointer and weight each at
        // most, and eight records.
        const size_t Slots = size_t(std::min<uint64_t>(kEntriesPerBlock, std::max<uint64_t>(1, LiveSlots)));
        Far.resize(Slots);
        if (Records)
        {
            Recs.resize(Slots * 8 * Stride);
            URecs.resize(Slots * 8 * UserRow);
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
        if (Records)
        {
            B->Records().assign(Recs.data(), Recs.data() + RecBytes);
            if (Weights) B->Weight.assign(Wt.data(), Wt.data() + Next);
            BuildDirectory(*B);
            if (L.Streams > 1) SealUser(*B);
        }
    }
    // The user streams of the sealed block B from the rows gathered: each stored uniform where
    // every record holds the same value (design 2.5: compaction detects uniform streams again).
    void SealUser(Block& B)
    {
        const size_t N = NRecs;
        L.NewStreams(S, B);
        for (uint32_t St = 1; St < L.Streams; ++St)
        {
            const uint32_t K = L.Stride[St], At = L.Offset[St] - L.Stride[0];
            bool Same = true;
            for (size_t R = 1; R < N && Same; ++R) Same = !std::memcmp(URecs.data() + R * UserRow + At, URecs.data() + At, K);
            RecordStream& Sm = B.Streams[St];
            Sm.Uniform = Same && N > 0;
            Sm.Bytes.resize(Sm.Uniform ? K : N * K);
            if (Sm.Uniform) std::memcpy(Sm.Bytes.data(), URecs.data() + At, K);
            else
                for (size_t R = 0; R < N; ++R) std::memcpy(Sm.Bytes.data() + R * K, URecs.data() + R * UserRow + At, K);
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
        NRecs = 0;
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
        (void)At;
        if (Bytes) std::memcpy(Recs.data() + RecBytes, FB->Records().data() + size_t(FirstRecord(*FB, Slot)) * Stride, Bytes);
        RecBytes += Bytes;
        if (L.Streams > 1)
            for (uint32_t I = 0, First = FirstRecord(*FB, Slot), K = PopCount(OccupiedMask(W)); I < K; ++I, ++NRecs)
                for (uint32_t St = 1; St < L.Streams; ++St)
                {
                    const RecordStream& Sm = FB->Streams[St];
                    std::memcpy(URecs.data() + NRecs * UserRow + L.Offset[St] - L.Stride[0],
                                Sm.Uniform ? Sm.Bytes.data() : Sm.Bytes.data() + size_t(First + I) * L.Stride[St], L.Stride[St]);
                }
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
    // Places the children of the stored node R at level LR (which has some), their subtrees
    // first; returns where they went. Frame D holds a sibling array of level LR + D + 1, whose
    // children arrays are of level LR + D + 2.
    template <bool Attrs>
    NodeRef Walk(NodeRef R, uint32_t LR = 0)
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
        if (S.MaxDepth <= LR + 2) // R's children of level LR + 1, MaxDepth - 1 or deeper
        {
            const NodeRef A = Flat(Blocks[C0.Blk], C0.Slot, K0);
            Sync();
            return A;
        }
        Frame St[SBR_MAX_DEPTH];
        const uint32_t FlatFrame = S.MaxDepth - 3 - LR; // the frame whose children arrays are of level MaxDepth - 1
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

// The re-pack of a scene without records less the voxels of sorted, distinct Morton codes
// (CompactWithout): the stored nodes the codes pass through are re-made with their new masks,
// each node's children array placed after its children's, as Walk places them (which re-packs
// the subtrees the codes do not enter); a coarse leaf the codes cut becomes the box less them
// (Minus), an emptied node is gone. Only the new blocks are written: the old tree stays as it was
// until Install.
struct Cutter
{
    using Made = batchwalk::Made;
    Repacker& P;
    const sbr_svo& S;
    const uint64_t* K;
    const uint32_t D;
    uint64_t Removed = 0; // voxels the codes found occupied

    // The N words of a new sibling array, whose children arrays went to Loc: placed now.
    NodeRef Place(const uint32_t* Words, const NodeRef* Loc, uint32_t N)
    {
        const uint32_t At = P.Alloc(N);
        for (uint32_t J = 0; J < N; ++J) P.CurB->Entries[At + J] = P.Word(Words[J], Loc[J], P.Cur);
        return NodeRef{P.Cur, At};
    }
    // Whether the stored node C (side 2^H) holds exactly the voxel of Code: a chain of nodes with
    // one occupied octant each, down to it.
    bool Alone(NodeRef C, uint32_t H, uint64_t Code) const
    {
        for (;; --H)
        {
            const uint32_t W = S.Node(C), Bit = 1u << (uint32_t(Code >> (3 * (H - 1))) & 7u);
            if (OccupiedMask(W) != Bit) return false;
            if (H == 1) return true;
            if (LeafMask(W) & Bit) return false;
            C = S.FirstChildOf(C, W);
        }
    }
    // The node of level L holding its box less the codes [B, E) (a coarse leaf they cut): false
    // when they fill the box.
    bool Minus(uint32_t L, size_t B, size_t E, Made& Out)
    {
        const uint32_t H = D - L;
        if (E - B == batchwalk::GeometryWalk::Volume(H)) return false;
        batchwalk::Octants8 Sp;
        batchwalk::SplitByOctant(K, B, E, 3 * (H - 1), Sp);
        Out.Occ = 0xFFu;
        Out.Leaf = 0xFFu & ~Sp.Mask;
        uint32_t Words[8], N = 0;
        NodeRef Loc[8];
        for (uint32_t M = Sp.Mask; M; M &= M - 1)
        {
            const uint32_t I = LowBit32(M);
            Made C;
            if (H == 1 || !Minus(L + 1, Sp.Lo[I], Sp.Hi[I], C))
            {
                Out.Occ &= ~(1u << I);
                continue;
            }
            Words[N] = MakeNode(C.Leaf, C.Occ, 0, false);
            Loc[N++] = C.Kids;
        }
        Out.Kids = N ? Place(Words, Loc, N) : NodeRef{0, 0};
        return true;
    }
    // The stored node R (word W) of level L less the codes [B, E) (inside its box; none: W as it
    // is): Out gets its masks and where its children array went (Out.Occ 0: nothing is left).
    // Child(node, word, codes, Out): for each stored child of level Split (0: none), its masks
    // and where its children went (the parallel re-pack's tasks), instead of the walk below it;
    // above that level every stored child is cut (so that Child meets them all, in order).
    template <typename ChildFn>
    void Cut(NodeRef R, uint32_t W, uint32_t L, size_t B, size_t E, Made& Out, uint32_t Split, ChildFn&& Child)
    {
        const uint32_t H = D - L, NL = NonLeafMask(W);
        batchwalk::Octants8 Sp;
        Sp.Mask = 0;
        if (E > B) batchwalk::SplitByOctant(K, B, E, 3 * (H - 1), Sp);
        Out.Leaf = LeafMask(W);
        Out.Occ = OccupiedMask(W);
        const NodeRef First = NL ? S.FirstChildOf(R, W) : NodeRef{0, 0};
        uint32_t Words[8], N = 0;
        NodeRef Loc[8];
        for (uint32_t M = Out.Occ; M; M &= M - 1)
        {
            const uint32_t I = LowBit32(M), Bit = 1u << I;
            const bool Hit = (Sp.Mask & Bit) != 0;
            const size_t Lo = Hit ? Sp.Lo[I] : 0, Hi = Hit ? Sp.Hi[I] : 0;
            Made C;
            if (Out.Leaf & Bit)
            {
                if (!Hit) continue;
                Removed += Hi - Lo;
                Out.Leaf &= ~Bit;
                if (H == 1 || !Minus(L + 1, Lo, Hi, C))
                {
                    Out.Occ &= ~Bit;
                    continue;
                }
            }
            else
            {
                const NodeRef At{First.Blk, First.Slot + PopCount(NL & (Bit - 1u))};
                const uint32_t CW = S.Node(At);
                if (L + 1 == Split) Child(At, CW, Lo, Hi, C);
                else if (L + 1 < Split) Cut(At, CW, L + 1, Lo, Hi, C, Split, Child);
                else if (!Hit)
                {
                    Words[N] = CW;
                    Loc[N++] = NonLeafMask(CW) ? P.Walk<false>(At, L + 1) : NodeRef{0, 0};
                    continue;
                }
                else if (Hi - Lo == 1 && Alone(At, H - 1, K[Lo]))
                {
                    ++Removed;
                    C.Occ = 0;
                }
                else Cut(At, CW, L + 1, Lo, Hi, C, Split, Child);
                if (!C.Occ)
                {
                    Out.Occ &= ~Bit;
                    continue;
                }
            }
            Words[N] = MakeNode(C.Leaf, C.Occ, 0, false);
            Loc[N++] = C.Kids;
        }
        Out.Kids = N ? Place(Words, Loc, N) : NodeRef{0, 0};
    }
    void Cut(NodeRef R, uint32_t W, uint32_t L, size_t B, size_t E, Made& Out)
    {
        Cut(R, W, L, B, E, Out, 0, [](NodeRef, uint32_t, size_t, size_t, Made&) {});
    }
};

// The compaction on workers (geometry only): the subtrees below the stored nodes of level
// kSplit are the tasks, each re-packed (less the codes in its box: Cutter) by the worker that
// takes it into that worker's own blocks (tasks in increasing order, so a worker's blocks hold
// its subtrees one after the other, each in the build's order); the worker's block lists then
// join, in worker order, into one, their far pointers renamed for the joined list, and the last
// worker's packer places the nodes above level kSplit (post-order, as the one-thread walk places
// them; Cutter with the tasks' results) and the root after its own last subtree. Every worker but
// the last ends with a partly used block.
struct ParallelRepack
{
    static constexpr uint32_t kSplit = 2;
    struct Task
    {
        NodeRef R;    // a stored node of level kSplit with stored children
        size_t B, E;  // the codes in its box
        batchwalk::Made Out; // its masks and where its children went (a block of its worker's list, then of the joined)
        uint64_t Removed;
        uint32_t Worker;
    };
    const sbr_svo& S;
    const uint64_t* K; // the codes (sorted, distinct), if any
    Vec<Task> Tasks;
    size_t Next = 0; // the next task the top's Cutter takes

    // The tasks below the stored node R of level L (codes [B, E) in its box), in the order the
    // top's Cutter meets them.
    void Collect(NodeRef R, uint32_t L, size_t B, size_t E)
    {
        const uint32_t W = S.Node(R);
        const uint32_t NL = NonLeafMask(W);
        if (!NL) return;
        if (L == kSplit)
        {
            Tasks.push_back(Task{R, B, E, batchwalk::Made{0, 0, NodeRef{0, 0}}, 0, 0});
            return;
        }
        batchwalk::Octants8 Sp;
        Sp.Mask = 0;
        if (E > B) batchwalk::SplitByOctant(K, B, E, 3 * (S.MaxDepth - L - 1), Sp);
        const NodeRef C = S.FirstChildOf(R, W);
        uint32_t J = 0;
        for (uint32_t M = NL; M; M &= M - 1, ++J)
        {
            const uint32_t I = LowBit32(M);
            const bool Hit = (Sp.Mask >> I & 1u) != 0;
            Collect(NodeRef{C.Blk, C.Slot + J}, L + 1, Hit ? Sp.Lo[I] : 0, Hit ? Sp.Hi[I] : 0);
        }
    }
};

// The new tree's root (masks R.Leaf, R.Occ) placed after its children (R.Kids) by P, P's last
// block sealed; then the old blocks go and P's take their place.
void Install(sbr_svo& S, EditState& E, Repacker& P, const batchwalk::Made& R)
{
    const uint32_t RootAt = P.Alloc(1);
    P.CurB->Entries[RootAt] = P.Word(MakeNode(R.Leaf, R.Occ, 0, false), R.Kids, P.Cur);
    if (S.HasRecords()) P.CopyAttrs(S.Blocks[S.Root.Blk], S.Root.Slot, S.Node(S.Root), RootAt);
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
        B->Edit.DirtyAttr.Add(0, BlockRecordCount(S, *B) * DirtyRecordUnit(S));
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

} // namespace

namespace {

// CompactScene less the voxels of the sorted, distinct codes Keys[0, N) (none: all of them kept);
// returns the voxels it removed.
uint64_t Repack(sbr_svo& S, ProgressReporter* Prog, uint32_t Workers, const uint64_t* Keys, size_t N)
{
    using batchwalk::Made;
    EditState& E = GetEditState(S);
    // The live slots, and at most one more a level for each code a coarse leaf takes.
    const uint64_t Live = E.Used - E.Waste + uint64_t(N) * S.MaxDepth;
    const uint32_t RootW = S.Node(S.Root);
    const bool Split = Workers > 1 && !Prog && !S.HasRecords() && S.MaxDepth > ParallelRepack::kSplit + 3 && NonLeafMask(RootW);
    ParallelRepack Top{S, Keys, Vec<ParallelRepack::Task>(HookAllocator<ParallelRepack::Task>(&S.Mem))};
    if (Split) Top.Collect(S.Root, 0, 0, N);
    if (Top.Tasks.size() < 2)
    {
        Repacker P(S, E.Weights, Prog, Live);
        Made Root{LeafMask(RootW), OccupiedMask(RootW), NodeRef{0, 0}};
        Cutter C{P, S, Keys, S.MaxDepth};
        if (N) C.Cut(S.Root, RootW, 0, 0, N, Root);
        else if (NonLeafMask(RootW)) Root.Kids = S.HasRecords() ? P.Walk<true>(S.Root) : P.Walk<false>(S.Root);
        Install(S, E, P, Root);
        return C.Removed;
    }
    Workers = uint32_t(std::min<size_t>(Workers, Top.Tasks.size()));
    std::vector<std::unique_ptr<Repacker>> Parts;
    for (uint32_t W = 0; W < Workers; ++W) Parts.emplace_back(new Repacker(S, false, nullptr, Live));
    ParallelFor(Top.Tasks.size(), Workers, [&](size_t I, uint32_t W) {
        ParallelRepack::Task& K = Top.Tasks[I];
        const uint32_t KW = S.Node(K.R);
        K.Out = Made{LeafMask(KW), OccupiedMask(KW), NodeRef{0, 0}};
        if (K.E > K.B)
        {
            Cutter C{*Parts[W], S, Keys, S.MaxDepth};
            C.Cut(K.R, KW, ParallelRepack::kSplit, K.B, K.E, K.Out);
            K.Removed = C.Removed;
        }
        else K.Out.Kids = Parts[W]->Walk<false>(K.R, ParallelRepack::kSplit);
        K.Worker = W;
    });
    uint32_t Last = 0; // the last worker that placed something: its packer goes on with the top
    size_t Blocks = 0;
    for (uint32_t W = 0; W < Workers; ++W)
        if (!Parts[W]->NB.empty())
        {
            Last = W;
            Blocks += Parts[W]->NB.size();
        }
    Repacker& P = *Parts[Last];
    Vec<Block*> All(HookAllocator<Block*>(&S.Mem));
    All.reserve(Blocks + 2); // may throw: every packer still owns (and frees) its blocks
    Vec<uint32_t> Base(Workers, 0u, HookAllocator<uint32_t>(&S.Mem));
    for (uint32_t W = 0; W < Workers; ++W)
    {
        Repacker& Q = *Parts[W];
        if (Q.NB.empty()) continue;
        if (W != Last) Q.Seal();
        Base[W] = uint32_t(All.size());
        for (Block* B : Q.NB)
            for (FarPtr& F : B->FarPtrs) F.BlkIndex += Base[W];
        All.insert(All.end(), Q.NB.begin(), Q.NB.end());
    }
    for (uint32_t I = 0; I < P.NFar; ++I) P.Far[I].BlkIndex += Base[Last]; // the unsealed block's
    for (ParallelRepack::Task& K : Top.Tasks) K.Out.Kids.Blk += Base[K.Worker];
    for (uint32_t W = 0; W < Workers; ++W)
        if (W != Last) Parts[W]->NB.clear();
    P.NB.swap(All); // P owns every new block now
    P.Cur += Base[Last];
    Made Root;
    Cutter C{P, S, Keys, S.MaxDepth};
    C.Cut(S.Root, RootW, 0, 0, N, Root, ParallelRepack::kSplit, [&](NodeRef At, uint32_t CW, size_t Lo, size_t Hi, Made& Out) {
        if (NonLeafMask(CW)) // a task's
        {
            const ParallelRepack::Task& K = Top.Tasks[Top.Next++];
            Out = K.Out;
            C.Removed += K.Removed;
        }
        else if (Hi > Lo) C.Cut(At, CW, ParallelRepack::kSplit, Lo, Hi, Out); // leaves only: cut here
        else Out = Made{LeafMask(CW), OccupiedMask(CW), NodeRef{0, 0}};
    });
    Install(S, E, P, Root);
    return C.Removed;
}

} // namespace

void CompactScene(sbr_svo& S, ProgressReporter* Prog, uint32_t Workers) { Repack(S, Prog, Workers, nullptr, 0); }

uint64_t CompactWithout(sbr_svo& S, const uint64_t* Keys, size_t N, uint32_t Workers)
{
    return Repack(S, nullptr, Workers, Keys, N);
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

} // namespace sbr

using namespace sbr;

extern "C" {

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

} // extern "C"
