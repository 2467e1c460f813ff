// The one allocator of a block's storage for edits: node runs (1 to 8 slots), attribute record
// runs and far pointer slots, with their per-block free lists (core/block_edit.h).
//
// Each free list holds places of one size, linked through the first word of each free place.
// Taking a run pops the smallest free run that fits and returns the rest of it to the list of its
// length, else grows the block's tail. Both users call the same functions and differ only in the
// Writes hook they pass:
//   DirectWrites  the single-voxel fast path (fast_path.cpp): it reserves every capacity and
//                 checks every limit before its first write, so the allocator writes straight
//                 into the block and checks nothing;
//   the engine's  (transaction.h): snapshots a block before its first change, logs
//   undo hook     each link word it overwrites so that a failing edit rolls back exactly, and
//                 asks for checked limits (kChecked).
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
    static void RecordLink(Block& B, uint32_t, uint32_t Word, uint32_t V) { reinterpret_cast<uint32_t*>(B.Records().data())[Word] = V; }
};

// ---- node runs ----
inline void PushFreeNodes(Block& B, EditState& E, uint32_t Slot, uint32_t K)
{
    B.Entries[Slot] = B.Edit.FreeNodes[K];
    B.Edit.FreeNodes[K] = Slot;
    B.Edit.FreeMask |= 1u << K;
    B.Edit.FreeRuns[K] += 1;
    B.Edit.WasteSlots += K;
    E.Waste += K;
}
// Pops the first run of block B's free list of length M (not empty): its first slot. The caller
// accounts the waste and returns what it does not use.
inline uint32_t PopFreeNodes(Block& B, uint32_t M)
{
    const uint32_t Head = B.Edit.FreeNodes[M];
    B.Edit.FreeNodes[M] = B.Entries[Head];
    if (B.Edit.FreeNodes[M] == kNone) B.Edit.FreeMask &= ~(1u << M);
    B.Edit.FreeRuns[M] -= 1;
    return Head;
}
// The free lists of block B holding a run of at least K slots (bit M: length M), 0 when none does.
inline uint32_t FreeFits(const Block& B, uint32_t K) { return B.Edit.FreeMask >> K << K & 0x1FEu; }
// K slots at the end of block B (the caller made sure they fit), with attribute offsets and
// weights where the scene keeps them (their capacity reserved, unless the caller may throw).
inline uint32_t ExtendTail(Block& B, EditState& E, uint32_t K, bool Attrs, bool Weights)
{
    const uint32_t Slot = B.NextFreeSlot;
    if (Attrs) B.AttrBase.resize(size_t(Slot) + K);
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
        const uint32_t M = LowBit32(Fit), Head = PopFreeNodes(B, M);
        B.Edit.WasteSlots -= K;
        E.Waste -= K;
        if (M > K)
        {
            const uint32_t Rest = Head + K, R = M - K;
            W.NodeLink(B, Blk, Rest, B.Edit.FreeNodes[R]);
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
    if (Attrs) B.AttrBase.resize(B.NextFreeSlot);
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

// ---- attribute record runs (RecWords 32-bit words each) ----
inline void PushFreeRecs(Block& B, uint32_t RecWords, uint32_t First, uint32_t K)
{
    reinterpret_cast<uint32_t*>(B.Records().data())[size_t(First) * RecWords] = B.Edit.FreeRecs[K];
    B.Edit.FreeRecs[K] = First;
    B.Edit.WasteRecords += K;
}
// A run of K records (1..8) in block B: the smallest free run that fits, else the end of the
// records (their capacity reserved, unless the caller may throw).
template <typename Writes>
inline uint32_t TakeRecords(Block& B, uint32_t Blk, uint32_t RecWords, uint32_t K, Writes&& W)
{
    W.Touch(Blk);
    uint32_t* Words = reinterpret_cast<uint32_t*>(B.Records().data());
    for (uint32_t M = K; M <= 8; ++M)
    {
        const uint32_t Head = B.Edit.FreeRecs[M];
        if (Head == kNone) continue;
        B.Edit.FreeRecs[M] = Words[size_t(Head) * RecWords];
        B.Edit.WasteRecords -= K;
        if (M > K)
        {
            const uint32_t Rest = Head + K, R = M - K;
            W.RecordLink(B, Blk, Rest * RecWords, B.Edit.FreeRecs[R]);
            B.Edit.FreeRecs[R] = Rest;
        }
        return Head;
    }
    const size_t Stride = size_t(RecWords) * 4, Recs = B.Records().size() / Stride;
    if (std::decay_t<Writes>::kChecked && Recs + K > 0xFFFFFFF0u) throw std::length_error("attribute records of a block are full");
    B.Records().resize((Recs + K) * Stride);
    return uint32_t(Recs);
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
