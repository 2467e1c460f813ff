// The one allocator of a block's storage for edits: node runs (1 to 8 slots), attribute record
// runs (1 to 64 records) and far pointer slots, with their per-block free lists (core/block_edit.h).
//
// Each free list holds places of one size. Node runs link through the first word of each free
// run; far pointer slots through the slot; record runs through entries of the block's side table
// (Block::FreeRecs), since a record can be one byte. In a scene with records a free node slot
// holds occupied mask 0 (the rank directory sums the masks of a group's slots, core/scene.h): the
// link sits in the child pointer field, the far bit marks the end of the list, and the other
// words of a free run are 0. Geometry-only scenes keep the plain link word.
// Taking a run pops the smallest free run that fits and returns the rest of it to the list of its
// length, else grows the block's tail. Both users call the same functions and differ only in the
// Writes hook they pass:
//   DirectWrites  the single-voxel fast path (fast_path.cpp): it reserves every capacity and
//                 checks every limit before its first write, so the allocator writes straight
//                 into the block and checks nothing;
//   the engine's  (transaction.h): snapshots a block before its first change, logs
//   undo hook     each link word it overwrites so that a failing edit rolls back exactly, and
//                 asks for checked limits (kChecked).
// Every block it takes places in holds kEntriesPerBlock slots: a scene's sized blocks (core/scene.h,
// the right-sized last block of a world tile's build) get their full storage when its edit state
// is made (CreateEditState), before any edit reads a block's room.
// Returning places to the lists needs no hook: the fast path returns them at once (after its
// last possible failure), the engine only when its edit commits.
#pragma once

#include "core/bits.h"
#include "edit/edit.h"

#include <atomic>
#include <cstring>
#include <mutex>
#include <thread>
#include <stdexcept>
#include <type_traits>

namespace sbr {

// The hook of an edit whose changes cannot fail once they start.
struct DirectWrites
{
    // Whether the allocator checks the block's limits: a full tail makes TakeNodes return kNone,
    // a full far pointer table or record count throws std::length_error.
    static constexpr bool kChecked = false;
    // Called before the first change to block Blk's storage or free lists.
    static void Touch(uint32_t) {}
    // Writes the link word of a free run that a split returns to a list.
    static void NodeLink(Block& B, uint32_t, uint32_t Slot, uint32_t Word) { B.Entries[Slot] = Word; }
    // Writes entry I of block B's free record table.
    static void RecordEntry(Block& B, uint32_t, uint32_t I, FreeRecordRun V) { B.FreeRecs[I] = V; }
};

// ---- node runs ----
// The link word of a free node run whose next run is Next (kNone: the last): with Attrs (a scene
// with records) occupied mask 0, the link in the child pointer field and the far bit at the end.
inline uint32_t FreeLinkWord(uint32_t Next, bool Attrs)
{
    if (!Attrs) return Next;
    return Next == kNone ? SBR_NODE_FAR_BIT : Next << SBR_NODE_CHILD_PTR_SHIFT;
}
inline uint32_t FreeLinkNext(uint32_t Word, bool Attrs)
{
    if (!Attrs) return Word;
    return IsFar(Word) ? kNone : ChildPtr(Word);
}
// Puts the K slots at Slot on block B's free list of that length (Attrs: a scene with records,
// whose free slots hold occupied mask 0; the caller marks them changed).
inline void PushFreeNodes(Block& B, EditState& E, uint32_t Slot, uint32_t K, bool Attrs = false)
{
    B.Entries[Slot] = FreeLinkWord(B.Edit.FreeNodes[K], Attrs);
    if (Attrs)
        for (uint32_t I = 1; I < K; ++I) B.Entries[Slot + I] = 0;
    B.Edit.FreeNodes[K] = Slot;
    B.Edit.FreeMask |= 1u << K;
    B.Edit.FreeRuns[K] += 1;
    B.Edit.WasteSlots += K;
    E.Waste += K;
}
// Pops the first run of block B's free list of length M (not empty): its first slot. The caller
// accounts the waste and returns what it does not use.
inline uint32_t PopFreeNodes(Block& B, uint32_t M, bool Attrs = false)
{
    const uint32_t Head = B.Edit.FreeNodes[M];
    B.Edit.FreeNodes[M] = FreeLinkNext(B.Entries[Head], Attrs);
    if (B.Edit.FreeNodes[M] == kNone) B.Edit.FreeMask &= ~(1u << M);
    B.Edit.FreeRuns[M] -= 1;
    return Head;
}
// The free lists of block B holding a run of at least K slots (bit M: length M), 0 when none does.
inline uint32_t FreeFits(const Block& B, uint32_t K) { return B.Edit.FreeMask >> K << K & 0x1FEu; }
// K slots at the end of block B (the caller made sure they fit), with directory entries and
// weights where the scene keeps them (their capacity reserved, unless the caller may throw); with
// Attrs the new slots are 0 (empty), so a group's capture and rank read no stale word.
inline uint32_t ExtendTail(Block& B, EditState& E, uint32_t K, bool Attrs, bool Weights)
{
    const uint32_t Slot = B.NextFreeSlot;
    if (Attrs)
    {
        B.GroupBase.resize((size_t(Slot) + K + 7) / 8);
        for (uint32_t I = 0; I < K; ++I) B.Entries[Slot + I] = 0;
    }
    if (Weights) B.Weight.resize(size_t(Slot) + K);
    B.NextFreeSlot = Slot + K;
    E.Used += K;
    return Slot;
}
// A run of K node slots (1..8) in block B (number Blk): the smallest free run that fits (the rest
// of it stays free), else the tail. kNone when neither has room (only with Writes::kChecked: the
// unchecked caller made sure that one does).
template <typename Writes>
inline uint32_t TakeNodes(Block& B, uint32_t Blk, EditState& E, uint32_t K, bool Attrs, bool Weights, Writes&& W)
{
    if (const uint32_t Fit = FreeFits(B, K))
    {
        W.Touch(Blk);
        const uint32_t M = LowBit32(Fit), Head = PopFreeNodes(B, M, Attrs);
        B.Edit.WasteSlots -= K;
        E.Waste -= K;
        if (M > K)
        {
            const uint32_t Rest = Head + K, R = M - K;
            W.NodeLink(B, Blk, Rest, FreeLinkWord(B.Edit.FreeNodes[R], Attrs));
            B.Edit.FreeNodes[R] = Rest;
            B.Edit.FreeMask |= 1u << R;
            B.Edit.FreeRuns[R] += 1;
        }
        return Head;
    }
    if (std::decay_t<Writes>::kChecked && B.NextFreeSlot + K > kEntriesPerBlock) return kNone;
    W.Touch(Blk);
    return ExtendTail(B, E, K, Attrs, Weights);
}

// A region of K consecutive slots at the end of block B (any K that fits: a new subtree whose
// sibling arrays the caller lays out itself), or kNone when the tail has no room for it.
// GiveBackTail returns the unused end of the last region taken (nothing taken after it).
template <typename Writes>
inline uint32_t TakeTail(Block& B, uint32_t Blk, EditState& E, uint32_t K, bool Attrs, bool Weights, Writes&& W)
{
    if (B.NextFreeSlot + K > kEntriesPerBlock) return kNone;
    W.Touch(Blk);
    return ExtendTail(B, E, K, Attrs, Weights);
}
inline void GiveBackTail(Block& B, EditState& E, uint32_t K, bool Attrs, bool Weights)
{
    B.NextFreeSlot -= K;
    E.Used -= K;
    if (Attrs) B.GroupBase.resize((size_t(B.NextFreeSlot) + 7) / 8);
    if (Weights) B.Weight.resize(B.NextFreeSlot);
}

// The tail slots that runs of the lengths Seq[0..N), taken in that order by TakeNodes, take in
// block B: the same choices, made on the counts of free runs alone (nothing changes), so that a
// caller knows beforehand whether the block has room.
inline uint32_t TailUse(const Block& B, const uint8_t* Seq, size_t N)
{
    uint32_t Cnt[9], T = 0, Has = B.Edit.FreeMask & 0x1FEu; // Has: bit M set while runs of length M are left
    std::memcpy(Cnt, B.Edit.FreeRuns, sizeof(Cnt));
    for (size_t I = 0; I < N; ++I)
    {
        const uint32_t K = Seq[I], Fit = Has >> K << K;
        if (!Fit)
        {
            T += K;
            continue;
        }
        const uint32_t M = LowBit32(Fit);
        if (!--Cnt[M]) Has &= ~(1u << M);
        if (M > K)
        {
            const uint32_t R = M - K;
            Cnt[R] += 1;
            Has |= 1u << R;
        }
    }
    return T;
}

// ---- attribute record runs (1..64 records, every stream of the block; group_records.h lays them out) ----
// An entry of block B's free record table for a new list member: an unused one, else a new one at
// the end (its capacity reserved, unless the caller may throw).
template <typename Writes>
inline uint32_t RecordEntry(Block& B, uint32_t Blk, Writes&& W)
{
    const uint32_t I = B.Edit.RecSpare;
    if (I == kNone)
    {
        B.FreeRecs.push_back(FreeRecordRun{kNone, kNone});
        return uint32_t(B.FreeRecs.size() - 1);
    }
    B.Edit.RecSpare = B.FreeRecs[I].Next;
    (void)W;
    (void)Blk;
    return I;
}
// Puts the K records (1..64) at First on block B's free list of that length.
template <typename Writes>
inline void PushFreeRecs(Block& B, uint32_t Blk, uint32_t First, uint32_t K, Writes&& W)
{
    const uint32_t I = RecordEntry(B, Blk, W);
    W.RecordEntry(B, Blk, I, FreeRecordRun{First, B.Edit.RecHead[K]});
    B.Edit.RecHead[K] = I;
    B.Edit.RecMask |= uint64_t(1) << (K - 1);
    B.Edit.WasteRecords += K;
}
// A run of K records (1..64) in block B: the smallest free run that fits (the rest of it stays
// free), else Records more at the end, where Grow(Count) gives every stream Count records
// (their capacity reserved, unless the caller may throw). Returns its first record.
template <typename Writes, typename GrowFn>
inline uint32_t TakeRecords(Block& B, uint32_t Blk, uint32_t K, uint32_t Records, Writes&& W, GrowFn&& Grow)
{
    W.Touch(Blk);
    const uint64_t Fit = B.Edit.RecMask >> (K - 1) << (K - 1);
    if (Fit)
    {
        const uint32_t M = LowBit64(Fit) + 1, I = B.Edit.RecHead[M];
        const FreeRecordRun Run = B.FreeRecs[I];
        B.Edit.RecHead[M] = Run.Next;
        if (Run.Next == kNone) B.Edit.RecMask &= ~(uint64_t(1) << (M - 1));
        W.RecordEntry(B, Blk, I, FreeRecordRun{kNone, B.Edit.RecSpare}); // the entry becomes unused
        B.Edit.RecSpare = I;
        B.Edit.WasteRecords -= M;
        if (M > K) PushFreeRecs(B, Blk, Run.First + K, M - K, W);
        return Run.First;
    }
    if (std::decay_t<Writes>::kChecked && uint64_t(Records) + K > 0xFFFFFFF0u) throw std::length_error("attribute records of a block are full");
    Grow(Records + K);
    return Records;
}

// ---- far pointer slots ----
inline void PushFreeFar(Block& B, uint32_t I)
{
    B.FarPtrs[I] = FarPtr{kNone, B.Edit.FreeFar};
    B.Edit.FreeFar = I;
    B.Edit.WasteFarPtrs += 1;
}
// A far pointer slot of block B: the head of the free list, else a new entry at the end of the
// table (15-bit indices: the unchecked caller made sure the table may grow, and has capacity).
template <typename Writes>
inline uint32_t TakeFarSlot(Block& B, uint32_t Blk, Writes&& W)
{
    W.Touch(Blk);
    const uint32_t I = B.Edit.FreeFar;
    if (I != kNone)
    {
        B.Edit.FreeFar = B.FarPtrs[I].NodeOffset;
        B.Edit.WasteFarPtrs -= 1;
        return I;
    }
    if (std::decay_t<Writes>::kChecked && B.FarPtrs.size() > SBR_NODE_MAX_CHILD_PTR)
        throw std::length_error("far pointer table of a block is full");
    B.FarPtrs.push_back(FarPtr{kNone, kNone});
    return uint32_t(B.FarPtrs.size() - 1);
}

// ---- the workers of one parallel edit ----
// Parts of one edit that run at the same time on disjoint subtrees share the blocks. Each block's
// allocator state (node free lists, tail) belongs to the first worker that claims it (Claim), and
// only that worker takes node runs or regions there; a worker's new blocks are its own from the
// start. A block's far pointer table and change marks are shared by every worker with a node in
// the block: they are read and written under the block's lock (Locked). New blocks join the
// scene's list under one mutex, within the capacity reserved before the workers start, so that
// the list never moves while they read it (when it is full, NewBlock says so and the edit goes
// on with one worker).
class BlockClaims
{
public:
    // Claims for the blocks [0, Capacity) of a scene (Capacity: its reserved block list).
    BlockClaims(Memory* M, size_t Capacity) : Slots_(Capacity, Slot{}, HookAllocator<Slot>(M)) {}
    // Whether worker W may allocate node storage in block Blk: it owns it, or claims it now.
    bool Claim(uint32_t Blk, uint32_t W)
    {
        std::atomic<uint32_t>& O = Slots_[Blk].Owner;
        uint32_t Cur = O.load(std::memory_order_relaxed);
        if (Cur == W + 1) return true;
        if (Cur) return false;
        return O.compare_exchange_strong(Cur, W + 1, std::memory_order_relaxed) || Cur == W + 1;
    }
    // Runs Fn() holding block Blk's lock (far pointer table, change marks).
    template <typename F>
    decltype(auto) Locked(uint32_t Blk, F&& Fn)
    {
        std::atomic<uint32_t>& L = Slots_[Blk].Lock;
        while (L.exchange(1, std::memory_order_acquire))
            while (L.load(std::memory_order_relaxed)) std::this_thread::yield();
        struct Release
        {
            std::atomic<uint32_t>& L;
            ~Release() { L.store(0, std::memory_order_release); }
        } R{L};
        return Fn();
    }
    // A new block for worker W (owned by it), or kNone when the reserved list is full.
    uint32_t NewBlock(sbr_svo& S, uint32_t W)
    {
        std::lock_guard<std::mutex> G(NewLock_);
        if (S.Blocks.size() >= Slots_.size()) return kNone;
        const uint32_t B = S.NewBlock();
        Slots_[B].Owner.store(W + 1, std::memory_order_relaxed);
        return B;
    }

private:
    struct Slot
    {
        std::atomic<uint32_t> Owner{0}, Lock{0};
        Slot() = default;
        Slot(const Slot&) {}
    };
    Vec<Slot> Slots_;
    std::mutex NewLock_;
};

} // namespace sbr
