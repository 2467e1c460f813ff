// The fast path making room for an insert whose block has none (fast_path.h): it packs the block
// in place (Repack), or moves a subtree around the path to a block with room (Evict). Both change
// the layout only, never what the tree represents, and finish before the insert starts; the
// insert then descends again. Also the fast path's group re-lay (Relay, group_records.h), which
// every edit of a scene with records ends with.
#include "edit/fast_path.h"

#include <algorithm>
#include <type_traits>

namespace sbr {

// Called when the runs of the insert below P.R[L] (a path from the root) do not fit their block:
// true when room was made, false when the engine must do the insert (nothing changed).
template <bool kAttrs>
bool FastPath<kAttrs>::MakeRoom(int32_t X, int32_t Y, int32_t Z, const DescentPath& P, uint32_t L, RoomTried& Tried)
{
    const uint32_t W = P.W[L], K = PopCount(NonLeafMask(W)), Chain = MaxDepth - 1 - L;
    const uint32_t Ba = K ? S.FirstChildOf(P.R[L], W).Blk : P.R[L].Blk;
    // A block with much free room in runs too short for this: pack it in place.
    if (!Tried.Repacked && S.Blocks[Ba]->Edit.WasteSlots >= kEntriesPerBlock / 8 && Repack(Ba))
    {
        Tried.Repacked = true;
        return true;
    }
    if (Tried.Evicted || (K == 0 && L == 0)) return false;
    if (!Evict(X, Y, Z, P, K ? L : L - 1, Ba, K + 1, Chain - 1)) return false;
    Tried.Evicted = true;
    return true;
}

// ---- evict: move a subtree out of a full block ----

// Counts the run of K nodes at A and what is below it in the same block (near pointers), all but
// the near descendants of node Skip of the run (counted already); false past Limit slots.
template <bool kAttrs>
bool FastPath<kAttrs>::Measure(NodeRef A, uint32_t K, SubtreeSize& C, uint32_t Limit, uint32_t Skip)
{
    const Block* B = S.Blocks[A.Blk];
    uint32_t Stack[2 * (8 * SBR_MAX_DEPTH + 1)], N = 0; // (slot, length) of arrays to count
    Stack[N++] = A.Slot;
    Stack[N++] = K;
    while (N)
    {
        const uint32_t Len = Stack[--N], First = Stack[--N];
        C.Slots += Len;
        if (C.Slots > Limit) return false;
        for (uint32_t I = 0; I < Len; ++I)
        {
            const uint32_t W = B->Entries[First + I];
            if constexpr (kAttrs) C.Recs += PopCount(OccupiedMask(W));
            if (!NonLeafMask(W) || First + I == Skip) continue;
            if (IsFar(W)) ++C.Far;
            else
            {
                if (N + 2 > sizeof(Stack) / sizeof(Stack[0])) return false; // deeper than a tree can be
                Stack[N++] = ChildPtr(W);
                Stack[N++] = PopCount(NonLeafMask(W));
            }
        }
    }
    return true;
}

// Copies the run of K nodes at A and its near descendants to the tail of block Bn, arrays in
// depth-first pre-order (an array's first child array right after it), and frees their old runs.
// Returns the new place of the run. The tail has room (Evict), nothing throws. With records, the
// old places' groups are captured as the nodes move, and Evict lays them out after; so is the
// group the tail starts in, when the copy fills the rest of it. The groups the copy starts hold
// only copied nodes, written in slot order: their records go straight to the end of the block's
// records, back to back, each group's directory entry set as its first slot is reached.
template <bool kAttrs>
uint32_t FastPath<kAttrs>::CopyOut(NodeRef A, uint32_t K, uint32_t Bn)
{
    return Weights ? CopyOutAs<true>(A, K, Bn) : CopyOutAs<false>(A, K, Bn);
}
template <bool kAttrs>
template <bool kWeights> // one copy of the loop per kind of scene
uint32_t FastPath<kAttrs>::CopyOutAs(NodeRef A, uint32_t K, uint32_t Bn)
{
    constexpr bool kWeighted = kAttrs && kWeights;
    Block* BA = S.Blocks[A.Blk];
    Block* BN = S.Blocks[Bn];
    const uint32_t To = BN->NextFreeSlot;
    uint32_t Next = To, GoneLo = kNone, GoneHi = 0;
    const uint32_t Fresh = (To + 7u) & ~7u; // the first slot of the groups the copy starts
    const uint32_t RecFirst = kAttrs ? E.Groups.L.Count(*BN) : 0;
    uint32_t RecEnd = RecFirst; // the end of the block's records as the copy appends them
    // (source slot, length, slot of the parent's new word or kNone for the top run)
    uint32_t Stack[3 * (8 * SBR_MAX_DEPTH + 1)], N = 0;
    Stack[N++] = A.Slot;
    Stack[N++] = K;
    Stack[N++] = kNone;
    while (N)
    {
        const uint32_t Parent = Stack[--N], Len = Stack[--N], From = Stack[--N], At = Next;
        Next += Len;
        if (Parent != kNone) BN->Entries[Parent] |= At << SBR_NODE_CHILD_PTR_SHIFT;
        if constexpr (kAttrs) BN->GroupBase.resize((size_t(Next) + 7) / 8);
        if constexpr (kWeighted) BN->Weight.resize(Next);
        if constexpr (kAttrs) // the tail's first group is captured before its words change
            for (uint32_t I = 0; I < Len && At + I < Fresh; ++I) Touch(NodeRef{Bn, At + I});
        for (uint32_t I = Len; I-- > 0;) // pushed last first: the first child's array comes next
        {
            const uint32_t W = BA->Entries[From + I];
            uint32_t Word = MakeNode(LeafMask(W), OccupiedMask(W), 0, false);
            if (NonLeafMask(W))
            {
                if (!IsFar(W))
                {
                    Stack[N++] = ChildPtr(W);
                    Stack[N++] = PopCount(NonLeafMask(W));
                    Stack[N++] = At + I;
                }
                else
                {
                    const FarPtr F = BA->FarPtrs[ChildPtr(W)];
                    FreeFar(A.Blk, ChildPtr(W));
                    Word = Encode(NodeRef{Bn, At + I}, LeafMask(W), OccupiedMask(W), NodeRef{F.BlkIndex, F.NodeOffset}, kNone);
                }
            }
            BN->Entries[At + I] = Word;
            if constexpr (kWeighted) BN->Weight[At + I] = BA->Weight[From + I];
        }
        if constexpr (kAttrs) // the records, in slot order (the source words are not freed yet)
        {
            const RecordLayout& L = E.Groups.L;
            uint32_t Recs = 0;
            for (uint32_t I = 0; I < Len; ++I)
                if (At + I >= Fresh) Recs += PopCount(OccupiedMask(BA->Entries[From + I]));
            if (Recs) L.Grow(*BN, RecEnd + Recs); // within the capacity Evict reserved
            for (uint32_t I = 0; I < Len; ++I)
            {
                const uint32_t IF = Touch(NodeRef{A.Blk, From + I}), T = At + I;
                if (T < Fresh)
                {
                    E.Groups.Move(IF, From + I, Touch(NodeRef{Bn, T}), T);
                    continue;
                }
                if (!(T & 7u)) BN->GroupBase[T >> 3] = RecEnd;
                for (uint32_t M = OccupiedMask(BA->Entries[From + I]); M; M &= M - 1) L.Put(*BN, RecEnd++, E.Groups.Row(IF, From + I, LowBit32(M)));
            }
        }
        // The old places: runs that follow each other (a subtree laid out in pre-order) are freed
        // as one stretch, cut into runs of 8, so later arrays of any length fit there.
        if (From == GoneHi && GoneLo != kNone) GoneHi += Len;
        else
        {
            FreeStretch(A.Blk, GoneLo, GoneHi);
            GoneLo = From;
            GoneHi = From + Len;
        }
    }
    FreeStretch(A.Blk, GoneLo, GoneHi);
    BN->NextFreeSlot = Next; // the tail slots the copy took (their offsets and weights resized as it went)
    E.Used += Next - To;
    DirtyNodes(Bn, To, Next);
    if (RecEnd > RecFirst) DirtyRecs(Bn, RecFirst, RecEnd);
    return To;
}

// A new block, given back if reserving its capacity fails.
template <bool kAttrs>
uint32_t FastPath<kAttrs>::FreshBlock(uint32_t Slots, uint32_t Recs, uint32_t Far, uint32_t Groups)
{
    const uint32_t Bn = S.NewBlock();
    try
    {
        Reserve(Bn, Slots, Recs, Far, Groups);
        ReserveChanges();
    }
    catch (...)
    {
        Block* B = S.Blocks.back();
        S.Blocks.pop_back();
        B->~Block();
        S.Mem.Release(B, sizeof(Block));
        throw;
    }
    return Bn;
}

// Moves a subtree holding the array of P.R[Lowest] (in block Ba) to the tail of a block with room
// for it plus the edit's own runs (Array slots and Singles chain nodes). The
// subtree is the largest around the path that fits a quarter block, found from the bottom up
// (each level's count adds to the one below). False when none qualifies (nothing changed).
template <bool kAttrs>
bool FastPath<kAttrs>::Evict(int32_t X, int32_t Y, int32_t Z, const DescentPath& P, uint32_t Lowest, uint32_t Ba,
                             uint32_t Array, uint32_t Singles)
{
    const uint32_t Need = Array + Singles;
    const uint32_t Limit = kEntriesPerBlock / 4;
    if (Need + Limit > kEntriesPerBlock) return false;
    uint32_t Top = Lowest;
    while (Top > 0 && P.R[Top].Blk == Ba && !IsFar(P.W[Top])) --Top;
    // Top..Lowest: nodes whose arrays lie in Ba with a near chain down to Lowest's. The array of
    // P.R[Q] holds P.R[Q + 1], whose near descendants are the subtree of level Q + 1.
    SubtreeSize C, Fit;
    uint32_t Q = kNone;
    for (uint32_t J = Lowest + 1; J-- > Top;)
    {
        const NodeRef A = S.FirstChildOf(P.R[J], P.W[J]);
        if (A.Blk != Ba) break;
        const uint32_t Skip = J < Lowest ? P.R[J + 1].Slot : kNone;
        if (!Measure(A, PopCount(NonLeafMask(P.W[J])), C, Limit, Skip)) break;
        Fit = C;
        Q = J;
    }
    if (Q == kNone) return false;
    C = Fit;
    const uint32_t W = P.W[Q];
    const NodeRef A = S.FirstChildOf(P.R[Q], W), Self = P.R[Q];
    if (!IsFar(W) && !FarRoom(Self.Blk, 1)) return false;
    if (!IsFar(W)) Reserve(Self.Blk, 0, 0, 1);
    // Then the edit's own array and chain (as the retried insert takes them).
    uint8_t Seq[SBR_MAX_DEPTH + 2];
    const size_t NS = InsertRuns(Array, Singles + 1, Seq);
    // The block to move it to: the one with most tail room, if the move leaves it the edit's runs
    // and a little more room; else the allocation block; else a new one.
    uint32_t Bn = kNone;
    {
        uint32_t Best = kNone, BestTail = 0;
        for (uint32_t I = 0; I < S.Blocks.size(); ++I)
        {
            const uint32_t Tail = kEntriesPerBlock - S.Blocks[I]->NextFreeSlot;
            if (I != Ba && Tail > BestTail && FarRoom(I, C.Far + 2))
            {
                BestTail = Tail;
                Best = I;
            }
        }
        const uint32_t Try[2] = {Best, E.AllocBlock};
        for (uint32_t I : Try)
        {
            if (I == kNone || I == Ba || I >= S.Blocks.size() || !FarRoom(I, C.Far + 2)) continue;
            const Block* B = S.Blocks[I];
            const uint32_t Tail = kEntriesPerBlock - B->NextFreeSlot;
            if (Tail < C.Slots + kEntriesPerBlock / 16 || TailUse(*B, Seq, NS) > Tail - C.Slots) continue;
            Bn = I;
            break;
        }
    }
    // With records: the groups of the moved slots there (one per slot at most) and here.
    const uint32_t SrcGroups = std::min(C.Slots, (S.Blocks[Ba]->NextFreeSlot + 7) / 8), DstGroups = C.Slots / 8 + 2;
    if constexpr (kAttrs)
    {
        Reserve(Ba, 0, 0, 0, SrcGroups);
        E.Groups.Reserve(SrcGroups + DstGroups);
    }
    if (Bn == kNone)
        Bn = FreshBlock(C.Slots + Need, C.Recs + kMaxRecordRun, C.Far + 2, DstGroups);
    else
    {
        Reserve(Bn, C.Slots + Need, C.Recs + kMaxRecordRun, C.Far + 2, DstGroups);
        ReserveChanges();
    }
    E.AllocBlock = Bn;
    // Nothing below throws.
    const uint32_t To = CopyOut(A, PopCount(NonLeafMask(W)), Bn);
    Relay();
    E.Groups.Trim();
    const uint32_t Word = Encode(Self, LeafMask(W), OccupiedMask(W), NodeRef{Bn, To}, IsFar(W) ? ChildPtr(W) : kNone);
    SetNode(Self, Word);
    if (Q + 1 <= CellTable::kLevel && Tracking()) // nodes of the table's level moved: find them again
    {
        const uint32_t Sh = MaxDepth - Q;
        if (!FillCells(S, E.Cells.Ref.data(), Self, Q, uint32_t(X) >> Sh, uint32_t(Y) >> Sh, uint32_t(Z) >> Sh)) DropCells(E);
    }
    return true;
}

// ---- repack: pack one block in place ----

namespace {

// An array stored in the block being packed that something outside its arrays points to.
struct RepackRoot
{
    uint32_t Blk, Far, Slot, Len; // the far pointer Far of block Blk (Far == kNone: the scene's root)
};
enum : uint8_t { kFreeSlot = 1, kArrayStart = 2, kSeen = 4 }; // kFreeSlot or kArrayStart: an array ends before this slot

// Marks the Used slots of block B (Mark: Used + 1 entries): free runs, and the first slot of
// every array (from the near pointers of B and the roots); finds the length of each root's array
// (Len 0) from where the next array or free run starts. False when the block's lists or pointers
// are not as the packing needs them (nothing changes then).
bool MarkArrays(const Block* B, uint32_t Used, Vec<RepackRoot>& Roots, uint8_t* Mark, bool Attrs)
{
    std::memset(Mark, 0, size_t(Used) + 1);
    for (uint32_t M = 1; M <= 8; ++M)
        for (uint32_t H = B->Edit.FreeNodes[M]; H != kNone; H = FreeLinkNext(B->Entries[H], Attrs))
        {
            if (H + M > Used || Mark[H]) return false;
            for (uint32_t I = 0; I < M; ++I) Mark[H + I] = kFreeSlot;
        }
    for (uint32_t I = 0; I < Used; ++I)
    {
        const uint32_t W = B->Entries[I];
        if (!NonLeafMask(W) || IsFar(W) || Mark[I] == kFreeSlot) continue;
        if (ChildPtr(W) >= Used) return false;
        Mark[ChildPtr(W)] = kArrayStart;
    }
    for (const RepackRoot& En : Roots)
    {
        if (En.Slot >= Used) return false;
        Mark[En.Slot] = kArrayStart;
    }
    Mark[Used] = kArrayStart;
    for (RepackRoot& En : Roots)
    {
        if (En.Len) continue;
        En.Len = 1;
        while (En.Len < 8 && !Mark[En.Slot + En.Len]) ++En.Len;
        if (!Mark[En.Slot + En.Len]) return false; // longer than an array can be
    }
    return true;
}

// The new places of the arrays below the roots: arrays in depth-first pre-order (each array
// contiguous), so that an array's first child array follows it and a small subtree shares a few
// cache lines: the deep levels of a descent then cost one miss, not one per level. Each new word
// is written to Words as its array is placed (weights to Wt), its child pointer
// once the child array is placed; NewSlot maps old slots to new. Next: the slots placed. One copy
// of the loop per kind of scene (no per-node tests of what the scene stores).
template <bool kWeights>
bool PlaceArrays(const Block* B, uint32_t Used, const Vec<RepackRoot>& Roots, uint8_t* Mark, uint32_t* Words, float* Wt,
                 uint16_t* NewSlot, uint32_t& Next)
{
    // A stack of (slot, length, new place of the parent word): an expanded array pushes at most 8
    // arrays one level down, and arrays within one block span at most MaxDepth levels.
    uint32_t Order[3 * (8 * SBR_MAX_DEPTH + 1)];
    size_t Depth = 0;
    Next = 0;
    for (const RepackRoot& En : Roots)
    {
        Order[Depth++] = En.Slot;
        Order[Depth++] = En.Len;
        Order[Depth++] = kNone;
        while (Depth)
        {
            const uint32_t Parent = Order[--Depth], K = Order[--Depth], A = Order[--Depth], At = Next;
            if (A + K > Used) return false;
            if (Depth + 3 * K > sizeof(Order) / sizeof(Order[0])) return false; // deeper than a tree can be
            if (Parent != kNone) Words[Parent] |= At << SBR_NODE_CHILD_PTR_SHIFT;
            Next += K;
            for (uint32_t I = K; I-- > 0;) // pushed last first: the first child's array comes next
            {
                if (Mark[A + I] & (kSeen | kFreeSlot)) return false; // reached twice, or free: leave it alone
                Mark[A + I] |= kSeen;
                NewSlot[A + I] = uint16_t(At + I);
                uint32_t W = B->Entries[A + I];
                if (NonLeafMask(W) && !IsFar(W))
                {
                    Order[Depth++] = ChildPtr(W);
                    Order[Depth++] = PopCount(NonLeafMask(W));
                    Order[Depth++] = At + I;
                    W &= ~SBR_NODE_CHILD_PTR_MASK;
                }
                Words[At + I] = W;
                if constexpr (kWeights) Wt[At + I] = B->Weight[A + I];
            }
        }
    }
    return true;
}

// Uninitialised scratch memory from the scene's allocator, given back at the end of the scope.
struct Scratch
{
    Memory& M;
    size_t Bytes;
    char* P;
    Scratch(Memory& Mem, size_t N) : M(Mem), Bytes(N), P(static_cast<char*>(Mem.Allocate(N, 4))) {}
    ~Scratch() { M.Release(P, Bytes); }
    Scratch(const Scratch&) = delete;
    Scratch& operator=(const Scratch&) = delete;
};

} // namespace

// The arrays stored in block Ba are found from what points into it (far pointers of any block,
// the root) and their near descendants, then laid out again without the free runs between them.
// Only those pointers change. With records, the block's records are laid out again in the new
// slot order (every group back to back, no free runs: the built layout). False when it cannot be
// done (nothing changed).
template <bool kAttrs>
bool FastPath<kAttrs>::Repack(uint32_t Ba)
{
    Block* B = S.Blocks[Ba];
    const uint32_t Used = B->NextFreeSlot;
    const bool Weighted = kAttrs && Weights;
    Vec<RepackRoot> Roots(HookAllocator<RepackRoot>(&S.Mem));
    if (S.Root.Blk == Ba) Roots.push_back(RepackRoot{Ba, kNone, S.Root.Slot, 1});
    // Far pointers into Ba, from the far pointer tables alone: the length of the array one points
    // to follows from where the next array or free run of Ba starts (every slot below
    // NextFreeSlot is in exactly one of them), so no block is scanned for the owner nodes.
    for (uint32_t Src = 0; Src < S.Blocks.size(); ++Src)
    {
        const Vec<FarPtr>& T = S.Blocks[Src]->FarPtrs;
        for (uint32_t I = 0; I < T.size(); ++I)
            if (T[I].BlkIndex == Ba) Roots.push_back(RepackRoot{Src, I, T[I].NodeOffset, 0});
    }
    // The new words and weights, the first record of each new slot, the new place of each slot,
    // a mark per slot.
    const size_t N = size_t(Used) + 1;
    Scratch Buf(S.Mem, N * (4 + sizeof(uint16_t) + 1) + (kAttrs ? N * 4 : 0) + (Weighted ? N * 4 : 0));
    uint32_t* Words = reinterpret_cast<uint32_t*>(Buf.P);
    uint32_t* First = Words + N;
    float* Wt = reinterpret_cast<float*>(First + (kAttrs ? N : 0));
    uint16_t* NewSlot = reinterpret_cast<uint16_t*>(Wt + (Weighted ? N : 0));
    uint8_t* Mark = reinterpret_cast<uint8_t*>(NewSlot + N);
    if (!MarkArrays(B, Used, Roots, Mark, kAttrs)) return false;
    uint32_t Next = 0;
    const bool Placed = !Weighted ? PlaceArrays<false>(B, Used, Roots, Mark, Words, Wt, NewSlot, Next)
                                  : PlaceArrays<true>(B, Used, Roots, Mark, Words, Wt, NewSlot, Next);
    if (!Placed || Next + B->Edit.WasteSlots != Used) return false; // not every slot accounted for
    // The records in the new slot order, as rows of every stream, read while the old words stand.
    const RecordLayout& L = E.Groups.L;
    Vec<uint8_t> Rows(HookAllocator<uint8_t>(&S.Mem));
    uint32_t Records = 0;
    if constexpr (kAttrs)
    {
        for (uint32_t K = 0; K < Next; ++K)
        {
            First[K] = Records;
            Records += PopCount(OccupiedMask(Words[K]));
        }
        Rows.resize(size_t(Records) * L.Row);
        for (uint32_t K = 0; K < Used; ++K)
        {
            if (!(Mark[K] & kSeen)) continue;
            const uint32_t From = FirstRecord(*B, K), To = First[NewSlot[K]], Count = PopCount(OccupiedMask(B->Entries[K]));
            for (uint32_t I = 0; I < Count; ++I) L.Get(*B, From + I, Rows.data() + size_t(To + I) * L.Row);
        }
    }
    ReserveChanges();
    // Nothing below throws.
    std::memcpy(B->Entries, Words, size_t(Next) * 4);
    if constexpr (kAttrs)
    {
        L.Grow(*B, Records); // (no more than the block held)
        for (uint32_t R = 0; R < Records; ++R) L.Put(*B, R, Rows.data() + size_t(R) * L.Row);
        B->GroupBase.resize((size_t(Next) + 7) / 8);
        for (uint32_t G = 0; G < B->GroupBase.size(); ++G) B->GroupBase[G] = First[8 * G];
        for (uint32_t K = Next; K & 7u; ++K) B->Entries[K] = 0; // the last group's unused words (GroupRank reads them)
        for (uint32_t& H : B->Edit.RecHead) H = kNone;
        B->Edit.RecMask = 0;
        B->Edit.RecSpare = kNone;
        B->Edit.WasteRecords = 0;
        B->FreeRecs.clear();
        if (Records) DirtyRecs(Ba, 0, Records);
    }
    if (Weighted)
    {
        std::memcpy(B->Weight.data(), Wt, size_t(Next) * sizeof(float));
        B->Weight.resize(Next);
    }
    if (Tracking())
        for (uint32_t& V : E.Cells.Ref)
            if (V != kNone && CellTable::Unpack(V).Blk == Ba) V = CellTable::Pack(NodeRef{Ba, NewSlot[V & 0x7FFFu]});
    for (const RepackRoot& En : Roots)
    {
        if (En.Far == kNone)
        {
            S.Root.Slot = NewSlot[En.Slot];
            E.RootChanged = 1;
        }
        else
        {
            S.Blocks[En.Blk]->FarPtrs[En.Far].NodeOffset = NewSlot[En.Slot];
            DirtyFar(En.Blk, En.Far);
        }
    }
    for (uint32_t M = 0; M <= 8; ++M)
    {
        B->Edit.FreeNodes[M] = kNone;
        B->Edit.FreeRuns[M] = 0;
    }
    B->Edit.FreeMask = 0;
    E.Waste -= B->Edit.WasteSlots;
    E.Used -= Used - Next;
    B->Edit.WasteSlots = 0;
    B->NextFreeSlot = Next;
    if (Next) DirtyNodes(Ba, 0, Next);
    return true;
}

// ---- the group re-lay (group_records.h) ----

namespace {

// The fast path's hook of the group re-lay (group_records.h): in place where a run fits, free
// runs returned at once, capacities reserved beforehand.
template <typename F>
struct FastLay
{
    F& P;
    static constexpr bool kInPlace = true;
    uint32_t Take(Block& B, uint32_t Blk, uint32_t K, uint32_t Records)
    {
        const RecordLayout& L = P.E.Groups.L;
        return TakeRecords(B, Blk, K, Records, DirectWrites{}, [&](uint32_t N) { L.Grow(B, N); });
    }
    void Free(Block& B, uint32_t Blk, uint32_t First, uint32_t K) { PushFreeRecs(B, Blk, First, K, DirectWrites{}); }
    void SetBase(Block& B, uint32_t, uint32_t G, uint32_t V) { B.GroupBase[G] = V; }
    void Dirty(uint32_t Blk, uint32_t G, uint32_t First, uint32_t K)
    {
        P.DirtyNodes(Blk, 8 * G, std::min(8 * G + 8, P.S.Blocks[Blk]->NextFreeSlot));
        if (K) P.DirtyRecs(Blk, First, First + K);
    }
};

} // namespace

template <bool kAttrs>
void FastPath<kAttrs>::Relay()
{
    if constexpr (kAttrs)
        if (E.Groups.Count()) LayOut(S, E.Groups, FastLay<FastPath<kAttrs>>{*this});
}

// The members defined here, for both kinds of scene (fast_path.cpp calls them).
template struct FastPath<false>;
template struct FastPath<true>;

// ---- room for a batch of inserts (fast_path.h) ----

void MakeRoomForInserts(sbr_svo& S, EditState& E, const uint64_t* Keys, size_t N)
{
    FastPath<false> F(S, E);
    const uint32_t D = S.MaxDepth;
    Vec<uint32_t> Claimed(S.Blocks.size(), 0u, HookAllocator<uint32_t>(&S.Mem)); // slots earlier entries will take, per block
    NodeRef Last{kNone, kNone};                                                 // the node the previous entry grows
    constexpr size_t kGroup = 16;                                               // descents side by side
    DescentPath Paths[kGroup];
    uint32_t Depth[kGroup];
    bool Moved = false; // room was made since the group's descents: the later ones descend again
    for (size_t I = 0; I < N; ++I)
    {
        if (I % kGroup == 0)
        {
            F.DescendMany(Keys + I, std::min(kGroup, N - I), Paths, Depth);
            Moved = false;
        }
        int32_t X = -1, Y = 0, Z = 0; // the voxel, once a descent or MakeRoom needs it
        auto Voxel = [&]() {
            if (X >= 0) return;
            X = int32_t(CompactBits3(Keys[I]));
            Y = int32_t(CompactBits3(Keys[I] >> 1));
            Z = int32_t(CompactBits3(Keys[I] >> 2));
        };
        RoomTried Tried;
        bool Whole = false; // P holds the whole path (Descend), not only its end (DescendMany)
        for (;;)
        {
            DescentPath& P = Paths[I % kGroup];
            if (Moved) Voxel();
            const uint32_t L = Moved ? F.Descend<false>(X, Y, Z, P) : Depth[I % kGroup];
            Whole |= Moved;
            const uint32_t W = P.W[L];
            if ((OccupiedMask(W) & P.Bit[L]) || L + 1 == D) break; // a leaf already, or one more leaf bit
            const NodeRef Nd = P.R[L];
            const uint32_t K = PopCount(NonLeafMask(W));
            const uint32_t Ba = K ? S.FirstChildOf(Nd, W).Blk : Nd.Blk;
            const bool Same = Nd.Blk == Last.Blk && Nd.Slot == Last.Slot; // its array is counted already
            uint8_t Seq[2];
            size_t NS = 0;
            if (!Same) Seq[NS++] = uint8_t(K + 1); // the array
            if (L + 2 < D) Seq[NS++] = uint8_t(std::min<uint32_t>(D - 2 - L, 8)); // the chain below its new child, one run
            const uint32_t Need = TailUse(*S.Blocks[Ba], Seq, NS);
            if (Claimed.size() < S.Blocks.size()) Claimed.resize(S.Blocks.size(), 0u);
            if (S.Blocks[Ba]->NextFreeSlot + Claimed[Ba] + Need <= kEntriesPerBlock)
            {
                Claimed[Ba] += Need;
                Last = Nd;
                break;
            }
            Voxel();
            if (!Whole) // MakeRoom needs the levels above: the same descent (nothing moved since DescendMany)
            {
                F.Descend<false>(X, Y, Z, P);
                Whole = true;
            }
            if (!F.MakeRoom(X, Y, Z, P, L, Tried)) break; // the walk puts its runs elsewhere
            Moved = true;
            Last = NodeRef{kNone, kNone};
        }
    }
}

} // namespace sbr
