// Compaction: re-packing the tree into fresh blocks in the build's order, which gives back the
// slots, far pointers and records the edits left on free lists. SBR_CompactScene does it on
// request; AutoCompact after an edit when the waste is over the scene's limit (edit.h).
#include "edit/edit.h"
#include "edit/group_records.h"

#include <algorithm>
#include <cstring>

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

void CompactScene(sbr_svo& S, ProgressReporter* Prog)
{
    EditState& E = GetEditState(S);
    Repacker P(S, E.Weights, Prog, E.Used - E.Waste);
    NodeRef Kids{0, 0};
    if (NonLeafMask(S.Node(S.Root))) Kids = S.HasRecords() ? P.Walk<true>(S.Root) : P.Walk<false>(S.Root);
    const uint32_t RootAt = P.Alloc(1);
    P.CurB->Entries[RootAt] = P.Word(S.Node(S.Root), Kids, P.Cur);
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
