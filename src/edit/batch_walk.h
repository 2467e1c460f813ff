// The walk of a batch over the tree in scenes without attributes (batch_insert.cpp,
// batch_delete.cpp, batch_parallel.cpp): its node visit, its builds of new subtrees, its node
// updates and frees (batch_walk.cpp). Private to the batch files of src/edit.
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
#pragma once

#include "edit/batch.h"
#include "edit/transaction.h"

#include <algorithm>
#include <atomic>

namespace sbr {
namespace batchwalk {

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
    // decides on those, and drops once any worker does. A projection to drop made before half
    // the codes are seen throws RepackInstead (batch.h) instead.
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
        if (All * 16 >= Expect && double(Q) * double(Expect) >= 1.25 * double(DropAt) * double(All))
        {
            if (All * 2 <= Expect) throw RepackInstead{};
            StartDrop();
        }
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
    bool Build(uint32_t L, size_t B, size_t E, uint32_t Hint, bool Minus, Made& Out);
    // A made node's masks: Mask, the octants with codes; Done, those the codes fill.
    static void Masks(uint32_t Mask, uint32_t Done, bool Minus, Made& Out)
    {
        Out.Occ = Minus ? 0xFFu & ~Done : Mask;
        Out.Leaf = Minus ? 0xFFu & ~Mask : Done;
        Out.Kids = NodeRef{0, 0};
    }
    // Lay for one code below a node of side 2^H: a chain of nodes with one stored child each,
    // the voxel a leaf of the last (Minus: the box less that voxel, seven leaves a level). The
    // word of slot J goes to Words[J - Base]. (Inline: used in batch_walk.cpp only.)
    SBR_EDIT_INLINE void LayOne(uint32_t H, uint64_t Code, bool Minus, uint32_t Blk, uint32_t* Words, uint32_t Base, uint32_t& Cursor, Made& Out);

    // Build's node (whose box the codes do not fill) with its subtree laid out in block Blk from
    // slot Cursor on, in pre-order: each node's sibling array, then its children's subtrees in
    // octant order (so a later walk down the subtree reads forward). Cursor ends past the last.
    void Lay(uint32_t L, size_t B, size_t E, bool Minus, uint32_t Blk, uint32_t* Words, uint32_t& Cursor, Made& Out);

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
    SBR_EDIT_INLINE void Free(uint32_t Kind, uint32_t Blk, uint32_t Index, uint32_t Size)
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
    SBR_EDIT_INLINE void FreeBelow(NodeRef R, uint32_t W, NodeRef First)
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
    void Update(NodeRef R, uint32_t W, NodeRef First, uint32_t NLeaf, uint32_t NOcc, uint32_t Created, const Made* Kid);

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
    bool Close(const Visit& V, bool Gone, bool Root);

    // Inserts the codes [B, E) below the stored node R at level L; true when R's eight octants are
    // now leaves (not the root): the parent stores a leaf and R's storage is queued for freeing.
    bool Insert(NodeRef R, uint32_t L, size_t B, size_t E, bool Root);

    // Insert for the one code K[B] below the stored node R (not the root) at level L, without the
    // split per node: down the stored nodes to the one whose octant holding the voxel is empty,
    // which alone changes (a leaf bit, or a new chain below it: Build, Update). Where that would
    // fill a node with eight leaves (it merges into its parent), Insert does it, before any change.
    bool InsertOne(NodeRef R, uint32_t L, size_t B);

    // When the stored node C (side 2^H) holds exactly the voxel of Code, as a chain of nodes with
    // one occupied octant each (the one on the voxel's path) down to it: frees the chain's storage
    // below C (Free: the one-slot sibling arrays of the nodes below C, bottom up, joined into runs
    // where they follow one another, as a chain laid out in one region does; the far pointers)
    // and returns true (the parent clears C's octant). Otherwise changes nothing. (Inline: used
    // in batch_delete.cpp only.)
    SBR_EDIT_INLINE bool FreeChain(NodeRef C, uint32_t H, uint64_t Code);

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
    bool Delete(NodeRef R0, uint32_t L0, size_t B, size_t E, bool Root);
};

// The node slots a delete may queue before the scene's waste is over the automatic compaction's
// limit (OverWaste) when it commits; never, where the scene does not compact.
uint64_t DropLimit(const EditState& E);

// The end of a delete whose walks dropped storage (Dropped: the node slots they did not queue):
// the compaction on up to Workers threads (CompactScene), inside the transaction. The scene's waste counts the dropped and the queued
// node slots (the compaction sizes its copy by the live ones); once it has re-packed the tree,
// the queued runs, logs and snapshots, which name the old blocks, are dropped. Throws
// CompactFailed, the old tree untouched, where the copy finds no memory.
void CompactForDelete(Transaction& T, uint64_t Dropped, uint32_t Workers);

} // namespace batchwalk
} // namespace sbr
