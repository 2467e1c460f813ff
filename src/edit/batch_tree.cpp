// Batch inserts and deletes in scenes without attributes: one walk of the tree over the batch's
// sorted Morton codes, inside the caller's transaction (batch.h).
// size-limit: one walk; the insert, the delete and the parallel driver share its node visit, builds,
// updates and frees (GeometryWalk), which a split would have to export from one file to another.
//
// An insert splits the sorted codes by their octant digit at each stored node; a delete passes
// over them once, with one open node a level (Delete); either way every stored node on the way
// is read once however many entries pass through it. An octant the batch reaches where
// nothing is stored (an insert) or where a coarse leaf is (a delete: the leaf minus the batch's
// voxels) gets its whole new subtree made from the codes, as the voxel-list build does: a box the
// codes fill is a leaf at once (insert) or nothing (delete), and a small subtree is laid out in
// one region at a block's end, in pre-order (its slots are new to the edit:
// written directly, no undo entries needed); a larger one takes a sibling array per node from the
// allocator (allocator.h, through the transaction). On the way back up a node whose eight octants
// are leaves becomes a leaf of its parent and an emptied node disappears, as after the
// single-voxel calls; a node whose set of stored children changes gets a new sibling array (moved
// children re-encoded for its block) and the old one is queued for freeing. Every write to storage
// that existed before goes through the transaction, so a failure anywhere rolls the whole batch
// back.
//
// size-limit: one walker (GeometryWalk) whose insert, delete and subtree builds share its node
// edits (Update, Free, Build), and the parallel split that runs it on workers; apart, they would
// need its internals in a header.
#include "edit/batch.h"
#include "core/parallel.h"
#include "edit/transaction.h"

#include <algorithm>
#include <atomic>
#include <functional>

namespace sbr {

namespace {

// The octant ranges of the sorted codes [B, E) of one node: octant I holds [Lo[I], Hi[I]) (set
// for the octants of Mask only), its digit being bits [Shift, Shift + 3). Small ranges by a scan
// (one code, the common case deep in the tree, at once), large ones by binary search per digit.
struct Octants8
{
    size_t Lo[8], Hi[8];
    uint32_t Mask;
};

SBR_EDIT_INLINE void SplitByOctant(const uint64_t* K, size_t B, size_t E, uint32_t Shift, Octants8& Out)
{
    if (E - B <= 32)
    {
        uint32_t Mask = 0;
        for (size_t I = B; I < E; ++I)
        {
            const uint32_t D = uint32_t(K[I] >> Shift) & 7u;
            if (!(Mask >> D & 1u)) Out.Lo[D] = I;
            Mask |= 1u << D;
            Out.Hi[D] = I + 1;
        }
        Out.Mask = Mask;
        return;
    }
    const uint64_t Base = K[B] >> Shift >> 3 << 3 << Shift; // the node's corner (codes share the bits above)
    size_t Start = B;
    Out.Mask = 0;
    for (uint32_t D = 0; D < 8; ++D)
    {
        const size_t End = D == 7 ? E : size_t(std::lower_bound(K + Start, K + E, Base | uint64_t(D + 1) << Shift) - K);
        Out.Lo[D] = Start;
        Out.Hi[D] = End;
        Out.Mask |= uint32_t(End > Start) << D;
        Start = End;
    }
}

// What the workers of a parallel delete share for the decision to drop (GeometryWalk): the node
// slots they queued and the codes of the tasks they finished, summed, and whether one drops.
struct DropShare
{
    std::atomic<uint64_t> Queued{0}, Seen{0};
    std::atomic<bool> Any{false};
};

// A node the batch makes, not stored yet: its masks and, when it has stored children, their run.
struct Made
{
    uint32_t Leaf, Occ;
    NodeRef Kids;
};

struct GeometryWalk
{
    Transaction& T;
    const uint64_t* K;
    const uint32_t D; // MaxDepth
    uint64_t Changed = 0;
    // The storage a delete orphans is queued for the free lists (Free) until the node slots queued
    // reach DropAt, the count that takes the scene's waste over the automatic compaction's limit,
    // or until they are on course to pass it by a quarter (Project: the slots queued per code
    // seen, times the Expect codes of the batch, once a sixteenth is seen); from then on (Drop)
    // it is only counted (Dropped: node slots), and the edit ends with the compaction
    // (CompactForDelete), which needs no free lists. A worker of a parallel delete (Share) adds
    // its counts to the workers' sums (Flushed: the slots added so far; at least every 4,096) and
    // decides on those, and drops once any worker does.
    uint64_t DropAt = ~uint64_t(0), Queued = 0, Dropped = 0, Seen = 0, Expect = 0;
    uint64_t NextCheck = ~uint64_t(0), Flushed = 0;
    DropShare* Share = nullptr;
    bool Drop = false;
    void StartDrop()
    {
        Drop = true;
        if (Share) Share->Any.store(true, std::memory_order_relaxed);
    }
    // The slots queued so far, of every worker (after adding this walk's).
    uint64_t QueuedSum()
    {
        if (!Share) return Queued;
        const uint64_t Sum = Share->Queued.fetch_add(Queued - Flushed, std::memory_order_relaxed) + (Queued - Flushed);
        Flushed = Queued;
        return Sum;
    }
    void Check()
    {
        NextCheck = Share ? Queued + 4096 : DropAt;
        if (QueuedSum() >= DropAt) StartDrop();
    }
    // Done: the codes this walk has seen (Seen of them in finished tasks).
    void Project(uint64_t Done)
    {
        const uint64_t Q = QueuedSum();
        if (Share && Share->Any.load(std::memory_order_relaxed)) return StartDrop();
        const uint64_t All = Share ? Share->Seen.load(std::memory_order_relaxed) + (Done - Seen) : Done;
        if (All * 16 >= Expect && double(Q) * double(Expect) >= 1.25 * double(DropAt) * double(All)) StartDrop();
    }

    // Voxels in a box of side 2^H.
    static uint64_t Volume(uint32_t H) { return uint64_t(1) << (3 * H); }
    // The largest region a new subtree is laid out in, and the room asked of a block for a larger
    // subtree's first arrays: small against a block, because a block whose tail cannot take it is
    // left for a new one (its tail unused until a later edit frees and reuses storage there).
    static constexpr uint32_t kRegionMax = kEntriesPerBlock / 32 > 16 ? kEntriesPerBlock / 32 : 16;
    // Slots a new subtree of N codes below side 2^H may take, at most kRegionMax (a block with
    // that much room keeps its first sibling arrays on near pointers).
    static uint32_t Need(size_t N, uint32_t H) { return uint32_t(std::min<uint64_t>(uint64_t(N) * H, kRegionMax)); }

    // The word of a made node placed in block Blk.
    uint32_t WordOf(uint32_t Blk, const Made& M)
    {
        return M.Occ & ~M.Leaf & 0xFFu ? T.Encode(Blk, M.Leaf, M.Occ, M.Kids, kNone) : MakeNode(M.Leaf, M.Occ, 0, false);
    }

    // The node at level L (box side 2^(D - L)) that holds exactly the codes [B, E) (Minus false:
    // below an empty octant an insert reaches) or exactly its box less them (Minus true: a coarse
    // leaf a delete cuts). False when the codes fill the box: the parent stores a leaf (insert)
    // or nothing (delete). A subtree of at most kRegionMax slots is laid out in one region of a
    // block (Lay); a larger one takes a sibling array per node, near Hint.
    bool Build(uint32_t L, size_t B, size_t E, uint32_t Hint, bool Minus, Made& Out)
    {
        const uint32_t H = D - L;
        if (E - B == Volume(H)) return false;
        const uint64_t Bound = uint64_t(E - B) * (H - 1); // stored nodes below: at most one a code a level
        if (E - B == 1 && Bound && Bound <= 8)
        {
            // One code: its chain is one run from the allocator (a free run of its length first),
            // written through the transaction (the run may be storage that existed before).
            const NodeRef Run = T.AllocNodes(Hint, uint32_t(Bound));
            uint32_t Words[8], Cursor = Run.Slot;
            LayOne(H, K[B], Minus, Run.Blk, Words, Run.Slot, Cursor, Out);
            T.SetNodes(Run, Words, uint32_t(Bound));
            return true;
        }
        if (Bound <= kRegionMax)
        {
            const NodeRef Reg = T.TakeRegion(Hint, uint32_t(Bound));
            uint32_t Cursor = Reg.Slot;
            Lay(L, B, E, Minus, Reg.Blk, T.S.Blocks[Reg.Blk]->Entries, Cursor, Out);
            T.EndRegion(Reg, uint32_t(Bound), Cursor - Reg.Slot);
            return true;
        }
        const uint32_t Blk = T.BranchBlock(Hint, Need(E - B, H));
        Octants8 Sp;
        SplitByOctant(K, B, E, 3 * (H - 1), Sp);
        Made Kid[8];
        uint32_t Done = Sp.Mask; // octants the codes fill
        for (uint32_t M = Sp.Mask; M; M &= M - 1)
        {
            const uint32_t I = LowBit32(M);
            if (Build(L + 1, Sp.Lo[I], Sp.Hi[I], Blk, Minus, Kid[I])) Done &= ~(1u << I);
        }
        Masks(Sp.Mask, Done, Minus, Out);
        const uint32_t NL = Sp.Mask & ~Done; // made children
        if (!NL) return true;
        const uint32_t N = PopCount(NL);
        const NodeRef Arr = T.AllocNodes(Blk, N);
        uint32_t Words[8], Rank = 0;
        for (uint32_t M = NL; M; M &= M - 1) Words[Rank++] = WordOf(Arr.Blk, Kid[LowBit32(M)]);
        T.SetNodes(Arr, Words, N);
        Out.Kids = Arr;
        return true;
    }
    // A made node's masks: Mask, the octants with codes; Done, those the codes fill.
    static void Masks(uint32_t Mask, uint32_t Done, bool Minus, Made& Out)
    {
        Out.Occ = Minus ? 0xFFu & ~Done : Mask;
        Out.Leaf = Minus ? 0xFFu & ~Mask : Done;
        Out.Kids = NodeRef{0, 0};
    }
    // Lay for one code below a node of side 2^H: a chain of nodes with one stored child each,
    // the voxel a leaf of the last (Minus: the box less that voxel, seven leaves a level). The
    // word of slot J goes to Words[J - Base].
    void LayOne(uint32_t H, uint64_t Code, bool Minus, uint32_t Blk, uint32_t* Words, uint32_t Base, uint32_t& Cursor, Made& Out)
    {
        // A chain node's masks, given the octant that continues the chain (or holds the voxel).
        auto MasksOf = [Minus](uint32_t Bit, bool Last, uint32_t& Leaf, uint32_t& Occ) {
            Occ = Minus && Last ? 0xFFu & ~Bit : Minus ? 0xFFu : Bit;
            Leaf = Minus ? 0xFFu & ~Bit : Last ? Bit : 0u;
        };
        MasksOf(1u << (uint32_t(Code >> (3 * (H - 1))) & 7u), H == 1, Out.Leaf, Out.Occ);
        Out.Kids = NodeRef{Blk, Cursor};
        for (uint32_t Level = H - 1; Level >= 1; --Level) // the node below, of side 2^Level, at slot Cursor
        {
            uint32_t Leaf, Occ;
            MasksOf(1u << (uint32_t(Code >> (3 * (Level - 1))) & 7u), Level == 1, Leaf, Occ);
            const uint32_t Slot = Cursor++;
            Words[Slot - Base] = MakeNode(Leaf, Occ, Level > 1 ? Cursor : 0u, false);
        }
    }

    // Build's node (whose box the codes do not fill) with its subtree laid out in block Blk from
    // slot Cursor on, in pre-order: each node's sibling array, then its children's subtrees in
    // octant order (so a later walk down the subtree reads forward). Cursor ends past the last.
    void Lay(uint32_t L, size_t B, size_t E, bool Minus, uint32_t Blk, uint32_t* Words, uint32_t& Cursor, Made& Out)
    {
        const uint32_t H = D - L;
        if (E - B == 1) return LayOne(H, K[B], Minus, Blk, Words, 0, Cursor, Out);
        Octants8 Sp;
        SplitByOctant(K, B, E, 3 * (H - 1), Sp);
        uint32_t Done = Sp.Mask;
        if (H > 1)
            for (uint32_t M = Sp.Mask; M; M &= M - 1)
            {
                const uint32_t I = LowBit32(M);
                if (Sp.Hi[I] - Sp.Lo[I] != Volume(H - 1)) Done &= ~(1u << I);
            }
        Masks(Sp.Mask, Done, Minus, Out);
        const uint32_t NL = Sp.Mask & ~Done;
        if (!NL) return;
        const uint32_t Arr = Cursor;
        Cursor += PopCount(NL);
        Out.Kids = NodeRef{Blk, Arr};
        uint32_t Rank = 0;
        for (uint32_t M = NL; M; M &= M - 1)
        {
            const uint32_t I = LowBit32(M);
            Made C;
            Lay(L + 1, Sp.Lo[I], Sp.Hi[I], Minus, Blk, Words, Cursor, C);
            Words[Arr + Rank++] = MakeNode(C.Leaf, C.Occ, C.Occ & ~C.Leaf & 0xFFu ? C.Kids.Slot : 0u, false);
        }
    }

    // The stored children of octants Visit (a sibling array at First, stored octants NL) are about
    // to be walked one after the other: their own sibling arrays are fetched now, so that their
    // cache misses overlap instead of following one another.
    void PrefetchBelow(NodeRef First, uint32_t NL, uint32_t Visit) const
    {
        if (!(Visit & (Visit - 1))) return; // one child: nothing to overlap
        const Block* B = T.S.Blocks[First.Blk];
        for (uint32_t M = Visit; M; M &= M - 1)
        {
            const uint32_t I = LowBit32(M), W = B->Entries[First.Slot + PopCount(NL & ((1u << I) - 1u))];
            if (NonLeafMask(W) && !IsFar(W)) SBR_PREFETCH(&B->Entries[ChildPtr(W)]);
        }
    }

    // Queues a run the edit orphans (Transaction::FreeLater), or counts it once Drop is set.
    void Free(uint32_t Kind, uint32_t Blk, uint32_t Index, uint32_t Size)
    {
        if (Drop)
        {
            Dropped += Kind == kFreeNodes ? Size : 0u;
            return;
        }
        T.FreeLater(Kind, Blk, Index, Size);
        if (Kind == kFreeNodes && (Queued += Size) >= NextCheck) Check();
    }
    // Queues the storage of the stored node R (word W) below its own slot: its sibling array
    // (whose nodes' storage the walk freed already) and its far pointer.
    void FreeBelow(NodeRef R, uint32_t W, NodeRef First)
    {
        const uint32_t NL = NonLeafMask(W);
        if (!NL) return;
        Free(kFreeNodes, First.Blk, First.Slot, PopCount(NL));
        if (IsFar(W)) Free(kFreeFar, R.Blk, ChildPtr(W), 1);
    }

    // The stored node R (word W, first child First) takes its new masks; NL's children are its
    // stored ones kept (moved when the array moves) and the made ones (Created, Kid). A node that
    // only loses stored children keeps its run: the kept ones close up at its start (within one
    // block, so their near pointers stay valid) and the run's end is queued for freeing.
    void Update(NodeRef R, uint32_t W, NodeRef First, uint32_t NLeaf, uint32_t NOcc, uint32_t Created, const Made* Kid)
    {
        const uint32_t OldNL = NonLeafMask(W), NL = NOcc & ~NLeaf & 0xFFu;
        const uint32_t Masks = uint32_t(SBR_NODE_LEAF_MASK | SBR_NODE_OCCUPIED_MASK);
        uint32_t Word;
        if (NL == OldNL) // same stored children, same run
            Word = (W & ~Masks) | MakeNode(NLeaf, NOcc, 0, false);
        else if (NL && !(NL & ~OldNL)) // fewer stored children: the run shrinks in place
        {
            const uint32_t* Old = T.S.Blocks[First.Blk]->Entries;
            uint32_t Rank = 0;
            for (uint32_t M = NL; M; M &= M - 1, ++Rank)
            {
                const uint32_t From = First.Slot + PopCount(OldNL & ((1u << LowBit32(M)) - 1u)), To = First.Slot + Rank;
                if (Old[From] != Old[To]) T.SetNode(NodeRef{First.Blk, To}, Old[From]); // To <= From: read before overwritten
            }
            Free(kFreeNodes, First.Blk, First.Slot + Rank, PopCount(OldNL) - Rank);
            Word = (W & ~Masks) | MakeNode(NLeaf, NOcc, 0, false);
        }
        else
        {
            const uint32_t OldFar = IsFar(W) && OldNL ? ChildPtr(W) : kNone;
            NodeRef Arr{0, 0};
            if (NL)
            {
                const uint32_t N = PopCount(NL);
                Arr = T.AllocNodes(OldNL ? First.Blk : R.Blk, N); // where the kept children are: their pointers stay near
                uint32_t Words[8], Rank = 0;
                for (uint32_t M = NL; M; M &= M - 1)
                {
                    const uint32_t I = LowBit32(M);
                    Words[Rank++] = Created >> I & 1u ? WordOf(Arr.Blk, Kid[I])
                                                      : T.MovedWord(NodeRef{First.Blk, First.Slot + PopCount(OldNL & ((1u << I) - 1u))}, Arr.Blk);
                }
                T.SetNodes(Arr, Words, N);
            }
            if (OldNL) Free(kFreeNodes, First.Blk, First.Slot, PopCount(OldNL));
            if (NL) Word = T.Encode(R.Blk, NLeaf, NOcc, Arr, OldFar);
            else
            {
                if (OldFar != kNone) Free(kFreeFar, R.Blk, OldFar, 1);
                Word = MakeNode(NLeaf, NOcc, 0, false);
            }
        }
        if (Word != W) T.SetNode(R, Word);
    }

    // A stored node being edited: its word and masks as they were, its codes split by octant,
    // and the masks and made children it ends with.
    struct Visit
    {
        NodeRef R;
        uint32_t W, H, Leaf, Occ, OldNL;
        NodeRef First;
        Octants8 Sp;
        uint32_t NLeaf, NOcc, Created;
        Made Kid[8];
        NodeRef ChildAt(uint32_t Bit) const { return NodeRef{First.Blk, First.Slot + PopCount(OldNL & (Bit - 1u))}; }
    };
    // Starts editing the stored node R at level L with the codes [B, E).
    SBR_EDIT_INLINE void Open(NodeRef R, uint32_t L, size_t B, size_t E, Visit& V)
    {
        V.R = R;
        V.W = T.S.Node(R);
        V.H = D - L;
        V.Leaf = V.NLeaf = LeafMask(V.W);
        V.Occ = V.NOcc = OccupiedMask(V.W);
        V.OldNL = NonLeafMask(V.W);
        V.First = V.OldNL ? T.FirstChild(R, V.W) : NodeRef{0, 0};
        V.Created = 0;
        SplitByOctant(K, B, E, 3 * (V.H - 1), V.Sp);
        if (V.OldNL) PrefetchBelow(V.First, V.OldNL, V.Sp.Mask & V.OldNL);
    }
    // Ends the edit of V: Gone (all leaves after an insert, empty after a delete) and not the
    // root, its storage is queued for freeing and the parent takes it over (true); else it takes
    // its new state where it is.
    bool Close(const Visit& V, bool Gone, bool Root)
    {
        if (V.NLeaf == V.Leaf && V.NOcc == V.Occ) return false;
        if (Gone && !Root)
        {
            FreeBelow(V.R, V.W, V.First);
            return true;
        }
        Update(V.R, V.W, V.First, V.NLeaf, V.NOcc, V.Created, V.Kid);
        return false;
    }

    // Inserts the codes [B, E) below the stored node R at level L; true when R's eight octants are
    // now leaves (not the root): the parent stores a leaf and R's storage is queued for freeing.
    bool Insert(NodeRef R, uint32_t L, size_t B, size_t E, bool Root)
    {
        Visit V;
        Open(R, L, B, E, V);
        for (uint32_t M = V.Sp.Mask & ~V.Leaf; M; M &= M - 1)
        {
            const uint32_t I = LowBit32(M), Bit = 1u << I;
            const size_t Lo = V.Sp.Lo[I], Hi = V.Sp.Hi[I];
            if (V.Occ & Bit)
            {
                if (Hi - Lo == 1 ? InsertOne(V.ChildAt(Bit), L + 1, Lo) : Insert(V.ChildAt(Bit), L + 1, Lo, Hi, false)) V.NLeaf |= Bit;
                continue;
            }
            Changed += Hi - Lo;
            V.NOcc |= Bit;
            if (V.H == 1 || !Build(L + 1, Lo, Hi, V.OldNL ? V.First.Blk : R.Blk, false, V.Kid[I])) V.NLeaf |= Bit;
            else V.Created |= Bit;
        }
        return Close(V, V.NLeaf == 0xFFu, Root);
    }

    // Insert for the one code K[B] below the stored node R (not the root) at level L, without the
    // split per node: down the stored nodes to the one whose octant holding the voxel is empty,
    // which alone changes (a leaf bit, or a new chain below it: Build, Update). Where that would
    // fill a node with eight leaves (it merges into its parent), Insert does it, before any change.
    bool InsertOne(NodeRef R, uint32_t L, size_t B)
    {
        const uint64_t Code = K[B];
        const uint32_t Top = L;
        for (NodeRef Cur = R;; ++L)
        {
            const uint32_t W = T.S.Node(Cur), H = D - L, Bit = 1u << (uint32_t(Code >> (3 * (H - 1))) & 7u);
            if (LeafMask(W) & Bit) return false; // a leaf holds the voxel already
            const uint32_t NL = NonLeafMask(W);
            const NodeRef First = NL ? T.FirstChild(Cur, W) : NodeRef{0, 0};
            if (OccupiedMask(W) & Bit)
            {
                Cur = NodeRef{First.Blk, First.Slot + PopCount(NL & (Bit - 1u))};
                continue;
            }
            if (H == 1 && (LeafMask(W) | Bit) == 0xFFu) return Insert(R, Top, B, B + 1, false);
            Changed += 1;
            Made Kid[8];
            uint32_t Created = 0;
            if (H > 1 && Build(L + 1, B, B + 1, NL ? First.Blk : Cur.Blk, false, Kid[LowBit32(Bit)])) Created = Bit;
            Update(Cur, W, First, LeafMask(W) | (Created ? 0u : Bit), OccupiedMask(W) | Bit, Created, Kid);
            return false;
        }
    }

    // When the stored node C (side 2^H) holds exactly the voxel of Code, as a chain of nodes with
    // one occupied octant each (the one on the voxel's path) down to it: frees the chain's storage
    // below C (Free: the one-slot sibling arrays of the nodes below C, bottom up, joined into runs
    // where they follow one another, as a chain laid out in one region does; the far pointers)
    // and returns true (the parent clears C's octant). Otherwise changes nothing.
    bool FreeChain(NodeRef C, uint32_t H, uint64_t Code)
    {
        struct Link
        {
            NodeRef At;
            uint32_t W;
        } Chain[SBR_MAX_DEPTH + 1];
        Block* const* Blocks = T.S.Blocks.data();
        uint32_t N = 0; // Chain[0, N): C and the nodes below it with a stored child
        for (NodeRef Cur = C;; --H)
        {
            const uint32_t W = Blocks[Cur.Blk]->Entries[Cur.Slot], Bit = 1u << (uint32_t(Code >> (3 * (H - 1))) & 7u);
            if (OccupiedMask(W) != Bit) return false;
            Chain[N] = Link{Cur, W};
            if (H == 1) break; // the voxel, alone in the chain's last node
            if (LeafMask(W) & Bit) return false; // a coarse leaf
            ++N;
            if (IsFar(W)) Cur = T.FirstChild(Cur, W);
            else Cur.Slot = ChildPtr(W);
        }
        if (Drop)
        {
            Dropped += N;
            return true;
        }
        // Chain[K] for K in [1, N] is the one-slot array of Chain[K - 1].
        NodeRef Run = Chain[N].At;
        uint32_t Size = 1;
        for (uint32_t K = N; K-- > 1;)
        {
            const NodeRef At = Chain[K].At;
            if (At.Blk == Run.Blk && At.Slot + 1 == Run.Slot && Size < 8)
            {
                Run.Slot = At.Slot;
                ++Size;
                continue;
            }
            Free(kFreeNodes, Run.Blk, Run.Slot, Size);
            Run = At;
            Size = 1;
        }
        if (N) Free(kFreeNodes, Run.Blk, Run.Slot, Size);
        for (uint32_t K = 0; K < N; ++K)
            if (IsFar(Chain[K].W)) Free(kFreeFar, Chain[K].At.Blk, ChildPtr(Chain[K].W), 1);
        return true;
    }

    // Deletes the codes [B, E) below the stored node R0 at level L0; true when R0 is now empty (not
    // the root): the parent clears the octant and R0's storage is queued for freeing.
    //
    // One pass over the codes in order, with one open node a level (Frames, R0 first): each code
    // closes the open nodes below the level where its path leaves the previous code's (the
    // highest bit in which the two codes differ names it), then descends from the deepest one
    // still open to the leaf that holds its voxel, opening the stored nodes on the way. A sorted
    // batch enters every octant of every node in one run of consecutive codes, so each stored
    // node is opened and closed once, and a code pays only for the part of its path that it
    // does not share with the previous one. A node closes as in the single-voxel calls: emptied
    // (not R0 the root), its storage is queued for freeing and its parent's octant cleared; else
    // it takes its new masks (Update). A coarse leaf on the way takes all the codes in its box at
    // once: its new subtree is the box less them (Build).
    bool Delete(NodeRef R0, uint32_t L0, size_t B, size_t E, bool Root)
    {
        struct Frame
        {
            NodeRef R, First; // the node, its first stored child
            uint32_t W;       // its word as it was
            uint32_t Bit;     // its octant in the open node above
            uint32_t NLeaf, NOcc, Created;
            Made Kid[8];
        } Frames[SBR_MAX_DEPTH + 1];
        auto OpenAt = [&](Frame& F, NodeRef R, uint32_t Bit) {
            const uint32_t W = T.S.Node(R);
            F.R = R;
            F.W = W;
            F.Bit = Bit;
            F.NLeaf = LeafMask(W);
            F.NOcc = OccupiedMask(W);
            F.Created = 0;
            F.First = NonLeafMask(W) ? T.FirstChild(R, W) : NodeRef{0, 0};
        };
        // Closes the open node F (Top: R0): true when it ends empty and is gone (R0: not the root).
        auto CloseAt = [&](const Frame& F, bool Top) {
            if (F.NLeaf == LeafMask(F.W) && F.NOcc == OccupiedMask(F.W)) return false;
            if (!F.NOcc && !(Top && Root))
            {
                FreeBelow(F.R, F.W, F.First);
                return true;
            }
            Update(F.R, F.W, F.First, F.NLeaf, F.NOcc, F.Created, F.Kid);
            return false;
        };
        uint32_t Top = 0; // Frames[0, Top] are open; Frames[I] is at level L0 + I
        OpenAt(Frames[0], R0, 0);
        for (size_t I = B; I < E;)
        {
            const uint64_t Code = K[I];
            if (!Drop && ((I - B) & 1023u) == 1023u) Project(Seen + (I - B));
            if (I > B) // close the open nodes below the one where the paths of K[I - 1] and Code part
            {
                const uint32_t Part = D - 1 - HighBit64(K[I - 1] ^ Code) / 3; // that node's level
                while (L0 + Top > Part)
                {
                    const Frame& F = Frames[Top--];
                    if (CloseAt(F, false)) Frames[Top].NOcc &= ~F.Bit;
                }
            }
            for (;;) // down from the deepest open node
            {
                Frame& F = Frames[Top];
                const uint32_t H = D - L0 - Top, Oct = uint32_t(Code >> (3 * (H - 1))) & 7u, Bit = 1u << Oct;
                if (!(F.NOcc & Bit)) // empty already (or emptied by FreeChain)
                {
                    ++I;
                    break;
                }
                if (LeafMask(F.W) & Bit)
                {
                    F.NLeaf &= ~Bit;
                    if (H == 1) // the voxel
                    {
                        F.NOcc &= ~Bit;
                        ++Changed;
                        ++I;
                        break;
                    }
                    // A coarse leaf: the codes in its box, [I, J), all of whose voxels it holds.
                    const uint32_t Below = 3 * (H - 1);
                    size_t J = I + 1;
                    while (J < E && K[J] >> Below == Code >> Below) ++J;
                    Changed += J - I;
                    if (!Build(L0 + Top + 1, I, J, F.R.Blk, true, F.Kid[Oct])) F.NOcc &= ~Bit;
                    else F.Created |= Bit;
                    I = J;
                    break;
                }
                const NodeRef C{F.First.Blk, F.First.Slot + PopCount(NonLeafMask(F.W) & (Bit - 1u))};
                if (FreeChain(C, H - 1, Code)) // the octant held the voxel alone
                {
                    F.NOcc &= ~Bit;
                    ++Changed;
                    ++I;
                    break;
                }
                OpenAt(Frames[++Top], C, Bit);
            }
        }
        for (; Top > 0; --Top)
            if (CloseAt(Frames[Top], false)) Frames[Top - 1].NOcc &= ~Frames[Top].Bit;
        Seen += E - B;
        if (Share) Share->Seen.fetch_add(E - B, std::memory_order_relaxed);
        return CloseAt(Frames[0], true);
    }
};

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

// The node slots a delete may queue before the scene's waste is over the automatic compaction's
// limit (OverWaste) when it commits; never, where the scene does not compact.
uint64_t DropLimit(const EditState& E)
{
    if (!(E.CompactWaste >= 0)) return ~uint64_t(0);
    const double Limit = std::max(4096.0, E.CompactWaste * double(int64_t(E.Used)));
    if (!(Limit < 1e18)) return ~uint64_t(0);
    uint64_t Q = uint64_t(Limit) > E.Waste ? uint64_t(Limit) - E.Waste : 0u;
    while (!OverWaste(E, E.Waste + Q)) ++Q; // the first count over the limit (a step or two)
    return Q;
}

// The end of a delete whose walks dropped storage (Dropped: the node slots they did not queue):
// the compaction, inside the transaction. The scene's waste counts the dropped and the queued
// node slots (the compaction sizes its copy by the live ones); once it has re-packed the tree,
// the queued runs, logs and snapshots, which name the old blocks, are dropped. Throws
// CompactFailed, the old tree untouched, where the copy finds no memory.
void CompactForDelete(Transaction& T, uint64_t Dropped)
{
    T.E.Waste += Dropped + T.QueuedSlots();
    try
    {
        CompactScene(T.S);
    }
    catch (...)
    {
        throw CompactFailed{};
    }
    auto Drop = [](EditState& E) {
        E.Frees.clear();
        E.Log.clear();
        E.Snaps.clear();
    };
    Drop(T.E);
    for (size_t I = 0; I < T.PartCount; ++I) Drop(*T.Parts[I]);
}

} // namespace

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
    if (Wk.Drop) CompactForDelete(T, Gone + Wk.Dropped);
    else FoldLastBlock(T);
    return Wk.Changed;
}

uint64_t BatchInsertGeometry(Transaction& T, const uint64_t* Keys, size_t N)
{
    if (!N) return 0;
    GeometryWalk Wk{T, Keys, T.S.MaxDepth};
    Wk.Insert(T.S.Root, 0, 0, N, true);
    return Wk.Changed;
}

uint64_t BatchDeleteGeometry(Transaction& T, const uint64_t* Keys, size_t N, bool Drop)
{
    if (!N) return 0;
    // A delete queues about three runs an entry (the voxel's chain, its array, a far slot): one
    // reservation instead of a doubling that copies (and first touches) the queue again and again.
    // (A walk that drops touches only the start of it; one that walks again after a failed
    // compaction finds the capacity there.)
    T.E.Frees.reserve(T.E.Frees.size() + 3 * N);
    GeometryWalk Wk{T, Keys, T.S.MaxDepth};
    if (Drop) Wk.DropAt = Wk.NextCheck = DropLimit(T.E);
    Wk.Expect = N;
    Wk.Delete(T.S.Root, 0, 0, N, true);
    if (Wk.Drop) CompactForDelete(T, Wk.Dropped);
    return Wk.Changed;
}

} // namespace sbr
