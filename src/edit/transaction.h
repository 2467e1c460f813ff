// The transaction every engine edit runs in (private to src/edit), with its undo log.
//
// Writes to storage that existed before the edit are logged (kind, block, index, old word) and
// each touched block's header is snapshotted once (Touch), so that an exception (an allocation
// failure) rolls the scene back exactly (Rollback). Runs the edit orphans are only queued
// (FreeLater) and join the free lists when it commits, so an edit never reuses storage it may have
// to restore. The setters and allocators are inline: the engine calls them for every node it
// writes. Commit, Rollback and the block snapshot are in transaction.cpp.
#pragma once

#include "edit/allocator.h"
#include "edit/engine.h"

#include <cstring>
#include <stdexcept>

namespace sbr {

// What an undo log entry restores, and what a queued free returns.
enum : uint32_t { kLogNode, kLogFarBlk, kLogFarOff, kLogBase, kLogRec, kLogWeight, kLogFreeFirst, kLogFreeNext };
enum : uint32_t { kFreeNodes, kFreeFar, kFreeRecs };

struct Transaction
{
    sbr_svo& S;
    EditState& E;
    const bool Attrs;        // the scene has records (built-ins or user channels)
    const bool User;         // it has user channels: every record write goes through its group's capture
    const uint32_t RecWords; // 32-bit words per attribute record
    // A worker of a parallel edit (null: the edit's own transaction): the blocks it shares with
    // the other workers (allocator.h) and its number there.
    BlockClaims* const Claims = nullptr;
    const uint32_t Worker = 0;
    // The workers' states of a parallel edit this transaction owns: their logs are undone after
    // its own by Rollback, their queued frees returned after its own by Commit.
    EditState* const* Parts = nullptr;
    size_t PartCount = 0;

    // Starts the edit: a fresh epoch (no block looks touched), empty logs, the scene-level snapshot.
    Transaction(sbr_svo& Scene, EditState& State);
    // Worker W's part of the running edit of Scene, with its own state Part (empty logs, the
    // edit's epoch): every block the workers can reach was snapshotted by the edit beforehand.
    Transaction(sbr_svo& Scene, EditState& Part, BlockClaims& Shared, uint32_t W)
        : S(Scene), E(Part), Attrs(Scene.HasRecords()), User(Scene.UserChannels() != 0), RecWords(Scene.AttrStride / 4),
          Claims(&Shared), Worker(W)
    {
    }

    // Snapshots a block the first time the edit touches it (the check inline: it precedes every write).
    SBR_EDIT_INLINE void Touch(uint32_t Blk)
    {
        if (S.Blocks[Blk]->Edit.Epoch != E.Epoch) Snapshot(Blk);
    }
    void Snapshot(uint32_t Blk);
    void List(uint32_t Blk) { ListChanged(S, E, Blk); }
    // Block Blk joins the change list with [Lo, Hi) of its dirty ranges R (under the block's lock
    // in a worker: the marks are the block's, shared).
    void Mark(uint32_t Blk, DirtyRanges BlockEdit::*R, uint32_t Lo, uint32_t Hi)
    {
        if (Claims)
            return Claims->Locked(Blk, [&]() {
                List(Blk);
                Widen(S.Blocks[Blk]->Edit.*R, Lo, Hi);
            });
        List(Blk);
        Widen(S.Blocks[Blk]->Edit.*R, Lo, Hi);
    }
    // The first child of node R (word W): a far pointer is read under its block's lock in a
    // worker (another worker may be growing that table).
    NodeRef FirstChild(NodeRef R, uint32_t W)
    {
        if (Claims && IsFar(W)) return Claims->Locked(R.Blk, [&]() { return S.FirstChildOf(R, W); });
        return S.FirstChildOf(R, W);
    }
    // Whether this transaction may allocate node storage in block Blk (a worker: its claim).
    bool Mine(uint32_t Blk) { return !Claims || Claims->Claim(Blk, Worker); }
    static void Widen(DirtyRanges& R, uint32_t Lo, uint32_t Hi) { WidenRange(R, Lo, Hi); }
    void Log(uint32_t Kind, uint32_t Blk, uint32_t Index, uint32_t Old) { E.Log.push_back(EditState::LogEntry{Kind, Blk, Index, Old}); }

    // -- writes: each touches its block, logs the old word when it existed before the edit, and
    // (Dirty) marks the change for the GPU upload (a free list's link is not uploaded). In a scene
    // with records, a node word whose occupancy changes first captures its group (group_records.h) --
    void SetNode(NodeRef R, uint32_t V, bool Dirty = true)
    {
        Touch(R.Blk);
        Block* B = S.Blocks[R.Blk];
        if (Attrs && OccupiedMask(V) != OccupiedMask(B->Entries[R.Slot])) E.Groups.Ensure(S, R.Blk, R.Slot);
        if (Dirty) Mark(R.Blk, &BlockEdit::DirtyNodes, R.Slot, R.Slot + 1);
        if (R.Slot < B->Edit.SnapSlots) Log(kLogNode, R.Blk, R.Slot, B->Entries[R.Slot]);
        B->Entries[R.Slot] = V;
    }
    // K consecutive node words at R (a run just taken): one snapshot, change-list and range
    // update for the run, undo entries only for the slots that existed before the edit.
    void SetNodes(NodeRef R, const uint32_t* V, uint32_t K)
    {
        Touch(R.Blk);
        Block* B = S.Blocks[R.Blk];
        if (Attrs)
            for (uint32_t I = 0; I < K; ++I)
                if (OccupiedMask(V[I]) != OccupiedMask(B->Entries[R.Slot + I])) E.Groups.Ensure(S, R.Blk, R.Slot + I);
        Mark(R.Blk, &BlockEdit::DirtyNodes, R.Slot, R.Slot + K);
        for (uint32_t I = 0; I < K; ++I)
        {
            if (R.Slot + I < B->Edit.SnapSlots) Log(kLogNode, R.Blk, R.Slot + I, B->Entries[R.Slot + I]);
            B->Entries[R.Slot + I] = V[I];
        }
    }
    void SetFar(uint32_t Blk, uint32_t I, FarPtr F, bool Dirty = true)
    {
        if (Claims) return Claims->Locked(Blk, [&]() { WriteFar(Blk, I, F, Dirty); });
        WriteFar(Blk, I, F, Dirty);
    }
    void WriteFar(uint32_t Blk, uint32_t I, FarPtr F, bool Dirty)
    {
        Touch(Blk);
        Block* B = S.Blocks[Blk];
        if (Dirty)
        {
            List(Blk);
            Widen(B->Edit.DirtyFar, I, I + 1);
        }
        if (I < B->Edit.SnapFar) // existed before the edit
        {
            Log(kLogFarBlk, Blk, I, B->FarPtrs[I].BlkIndex);
            Log(kLogFarOff, Blk, I, B->FarPtrs[I].NodeOffset);
        }
        B->FarPtrs[I] = F;
    }
    // Directory entry G of block Blk (a group laid out anew).
    void SetGroupBase(uint32_t Blk, uint32_t G, uint32_t V)
    {
        Touch(Blk);
        Block* B = S.Blocks[Blk];
        if (G < (B->Edit.SnapSlots + 7) / 8) Log(kLogBase, Blk, G, B->GroupBase[G]);
        B->GroupBase[G] = V;
    }
    // Entry I of block Blk's free record table (allocator.h).
    void SetFreeEntry(uint32_t Blk, uint32_t I, FreeRecordRun V)
    {
        Block* B = S.Blocks[Blk];
        if (I < B->Edit.SnapFreeRecs)
        {
            Log(kLogFreeFirst, Blk, I, B->FreeRecs[I].First);
            Log(kLogFreeNext, Blk, I, B->FreeRecs[I].Next);
        }
        B->FreeRecs[I] = V;
    }
    void SetWeight(NodeRef R, float W)
    {
        if (!E.Weights) return;
        Block* B = S.Blocks[R.Blk];
        Touch(R.Blk);
        uint32_t Old;
        std::memcpy(&Old, &B->Weight[R.Slot], 4);
        if (R.Slot < B->Edit.SnapSlots) Log(kLogWeight, R.Blk, R.Slot, Old);
        B->Weight[R.Slot] = W;
    }
    uint32_t* RecWord(uint32_t Blk, uint32_t Word) { return reinterpret_cast<uint32_t*>(S.Blocks[Blk]->Records().data()) + Word; }
    SBR_EDIT_INLINE void SetRecWord(uint32_t Blk, uint32_t Word, uint32_t V, bool Dirty = true)
    {
        Touch(Blk);
        Block* B = S.Blocks[Blk];
        if (Dirty)
        {
            List(Blk);
            Widen(B->Edit.DirtyAttr, Word * 4, Word * 4 + 4);
        }
        if (size_t(Word) * 4 < B->Edit.SnapRecs) Log(kLogRec, Blk, Word, *RecWord(Blk, Word));
        *RecWord(Blk, Word) = V;
    }
    // The attributes of octant Oct (occupied) of the node at R, as they are now: from its group's
    // capture, else from its record.
    SBR_EDIT_INLINE VoxelAttrs GetRec(NodeRef R, uint32_t Oct) const
    {
        if (User) return GetRow(R, Oct);
        const uint8_t* P = E.Groups.Live(S, R, Oct);
        VoxelAttrs V;
        if (S.HasColour) std::memcpy(&V.C, P + S.ColourOffset, 4);
        if (S.HasNormal) std::memcpy(&V.N, P + S.NormalOffset, 4);
        return V;
    }
    // Sets them: into its group's capture, else into its record in place (logged).
    SBR_EDIT_INLINE void SetRec(NodeRef R, uint32_t Oct, VoxelAttrs V)
    {
        if (User) return SetRow(R, Oct, V);
        const uint32_t G = E.Groups.Find(R.Blk, R.Slot >> 3);
        if (G != kNone)
        {
            uint8_t* P = E.Groups.Row(G, R.Slot, Oct);
            if (S.HasColour) std::memcpy(P + S.ColourOffset, &V.C, 4);
            if (S.HasNormal) std::memcpy(P + S.NormalOffset, &V.N, 4);
            return;
        }
        const uint32_t W0 = S.RecordIndex(R, Oct) * RecWords;
        if (S.HasColour) SetRecWord(R.Blk, W0 + S.ColourOffset / 4, V.C);
        if (S.HasNormal) SetRecWord(R.Blk, W0 + S.NormalOffset / 4, V.N);
    }
    // The same in a scene with user channels (value rows, value_rows.h): a write captures the
    // node's group (so the old run stays as it was until the commit, and a rollback needs no log
    // of record bytes), and expands a uniform stream of the block that the value differs from.
    VoxelAttrs GetRow(NodeRef R, uint32_t Oct) const;
    void SetRow(NodeRef R, uint32_t Oct, VoxelAttrs V);
    // The row's bytes in a capture row laid out as RecordLayout says.
    VoxelAttrs FromRow(const uint8_t* Row) const;
    // Lays out every captured group again (group_records.h): each in a new run, its directory
    // entry logged, the old run freed at the commit (may throw: the edit then rolls back).
    void Relay();

    // -- allocation (runs freed by this edit are not reused until it commits) --
    // A new block, touched from the start (a rollback drops it whole); new runs go there next.
    uint32_t NewBlock()
    {
        const uint32_t B = Claims ? Claims->NewBlock(S, Worker) : S.NewBlock();
        if (B == kNone) throw BlocksFull{};
        if (User) E.Groups.L.NewStreams(S, *S.Blocks[B]); // (a rollback drops the block whole)
        S.Blocks[B]->Edit.Epoch = E.Epoch;
        S.Blocks[B]->Edit.SnapSlots = 0;
        S.Blocks[B]->Edit.SnapFar = 0;
        S.Blocks[B]->Edit.SnapRecs = 0;
        S.Blocks[B]->Edit.SnapFreeRecs = 0;
        E.AllocBlock = B;
        return B;
    }
    // What a worker's NewBlock throws when the reserved block list is full (BlockClaims).
    struct BlocksFull
    {
    };
    // The allocator's hook (allocator.h): blocks are snapshotted before their first change and
    // the free-run links it overwrites are logged; limits are checked (full: kNone or a throw).
    struct UndoWrites
    {
        Transaction& T;
        static constexpr bool kChecked = true;
        void Touch(uint32_t Blk) { T.Touch(Blk); }
        void NodeLink(Block&, uint32_t Blk, uint32_t Slot, uint32_t Word) { T.SetNode(NodeRef{Blk, Slot}, Word, false); }
        void RecordEntry(Block&, uint32_t Blk, uint32_t I, FreeRecordRun V) { T.SetFreeEntry(Blk, I, V); }
    };
    // K consecutive node slots in block Blk (allocator.h's TakeNodes); false when it has no room.
    bool TryNodes(uint32_t Blk, uint32_t K, NodeRef& Out)
    {
        if (!Mine(Blk)) return false;
        const uint32_t Slot = TakeNodes(*S.Blocks[Blk], Blk, E, K, Attrs, E.Weights, UndoWrites{*this});
        Out = NodeRef{Blk, Slot};
        return Slot != kNone;
    }
    // The block for a new branch of about Need slots: one that can take all of it, so that its
    // sibling arrays point to each other with near pointers.
    SBR_EDIT_INLINE uint32_t BranchBlock(uint32_t Hint, uint32_t Need)
    {
        if (Hint != kNone && Mine(Hint) && S.Blocks[Hint]->NextFreeSlot + Need <= kEntriesPerBlock) return Hint;
        if (E.AllocBlock != kNone && Mine(E.AllocBlock) && S.Blocks[E.AllocBlock]->NextFreeSlot + Need <= kEntriesPerBlock)
            return E.AllocBlock;
        return NewBlock();
    }
    // K consecutive node slots: in block Hint if it has room, else in the block new runs go to,
    // else in a new block.
    NodeRef AllocNodes(uint32_t Hint, uint32_t K)
    {
        NodeRef R;
        if (Hint != kNone && TryNodes(Hint, K, R)) return R;
        if (E.AllocBlock != kNone && E.AllocBlock != Hint && TryNodes(E.AllocBlock, K, R)) return R;
        uint32_t B = NewBlock();
        TryNodes(B, K, R);
        return R;
    }
    // A region of K node slots (a small part of a block) at the end of one block, for a new subtree
    // the caller lays out itself: in block Hint if its tail has room, else in the block new runs
    // go to, else in a new block. Its slots are new to the edit (past the block's snapshot), so
    // the caller writes them directly, without undo entries; EndRegion gives back the unused end
    // and marks the Used slots written.
    NodeRef TakeRegion(uint32_t Hint, uint32_t K)
    {
        const uint32_t B = BranchBlock(Hint, K);
        return NodeRef{B, TakeTail(*S.Blocks[B], B, E, K, Attrs, E.Weights, UndoWrites{*this})};
    }
    void EndRegion(NodeRef R, uint32_t Taken, uint32_t Used)
    {
        Block* B = S.Blocks[R.Blk];
        GiveBackTail(*B, E, Taken - Used, Attrs, E.Weights);
        if (Used) Mark(R.Blk, &BlockEdit::DirtyNodes, R.Slot, R.Slot + Used);
    }
    // A far pointer slot of block Blk (throws when its 15-bit table is full).
    uint32_t AllocFar(uint32_t Blk)
    {
        if (Claims) return Claims->Locked(Blk, [&]() { return TakeFarSlot(*S.Blocks[Blk], Blk, UndoWrites{*this}); });
        return TakeFarSlot(*S.Blocks[Blk], Blk, UndoWrites{*this});
    }
    // Queues a run the edit orphans (kFreeNodes, kFreeFar or kFreeRecs) for the commit.
    // A node run that ends where the last queued one starts (a chain of one-child nodes freed from
    // the bottom up) joins it, up to the longest run a free list holds (8 slots). In a scene with
    // records the run's words become 0 at once (logged; their groups captured first), so that the
    // group re-lay sees the slots empty; nothing reads a queued node run again.
    void FreeLater(uint32_t Kind, uint32_t Blk, uint32_t Index, uint32_t Size)
    {
        if (!Size) return;
        if (Attrs && Kind == kFreeNodes)
            for (uint32_t I = 0; I < Size; ++I) SetNode(NodeRef{Blk, Index + I}, 0);
        if (Kind == kFreeNodes && !E.Frees.empty())
        {
            EditState::Pending& P = E.Frees.back();
            if (P.Kind == kFreeNodes && P.Blk == Blk && Index + Size == P.Index && P.Size + Size <= 8)
            {
                P.Index = Index;
                P.Size += Size;
                return;
            }
        }
        E.Frees.push_back(EditState::Pending{Kind, Blk, Index, Size});
    }

    // -- node words --
    // The word for a node in block Blk with children at C (OldFar: a far slot of Blk it may reuse).
    uint32_t Encode(uint32_t Blk, uint32_t Leaf, uint32_t Occ, NodeRef C, uint32_t OldFar)
    {
        if (C.Blk == Blk)
        {
            if (OldFar != kNone) FreeLater(kFreeFar, Blk, OldFar, 1);
            return MakeNode(Leaf, Occ, C.Slot, false);
        }
        uint32_t I = OldFar != kNone ? OldFar : AllocFar(Blk);
        SetFar(Blk, I, FarPtr{C.Blk, C.Slot});
        return MakeNode(Leaf, Occ, I, true);
    }

    // The word of the stored node at From once it moves to block ToBlk (re-encoded for a new
    // block: its far slot, if any, is queued for freeing and the word points anew from ToBlk).
    uint32_t MovedWord(NodeRef From, uint32_t ToBlk)
    {
        const uint32_t W = S.Blocks[From.Blk]->Entries[From.Slot];
        if (!NonLeafMask(W) || ToBlk == From.Blk) return W;
        const NodeRef C = FirstChild(From, W);
        if (IsFar(W)) FreeLater(kFreeFar, From.Blk, ChildPtr(W), 1);
        return Encode(ToBlk, LeafMask(W), OccupiedMask(W), C, kNone);
    }

    // The node slots the queued runs (the edit's and its workers') give back.
    uint64_t QueuedSlots() const;
    // Returns the queued runs to the free lists and empties the logs.
    void Commit();
    // Commit, then the automatic compaction when the waste is over the limit (MaybeAutoCompact).
    // When the queued runs alone take the waste over it, the compaction comes first: it drops
    // the free lists, so the runs join them only where it fails (no memory for the copy).
    void CommitAndCompact() noexcept;
    // Empties the logs, giving back their memory when an edit made them large.
    void Clear();
    // Restores every logged word and snapshotted block, drops the blocks the edit made.
    void Rollback() noexcept;
};

// Empties E's logs and queued frees, giving back their memory when an edit made them large
// (Transaction::Clear; after a rollback, where no commit follows).
void ClearLogs(sbr_svo& S, EditState& E);

// Runs Fn(Transaction&) as one transaction: committed on success, rolled back on any exception.
// Voxel: the single voxel a single-voxel edit changes (the cell table is refreshed around it);
// null for a brush (the engine may move nodes of any level: the cell table is dropped). An
// automatic compaction may follow.
template <typename F>
void Transact(sbr_svo& S, F&& Fn, const sbr_ivec3* Voxel = nullptr)
{
    EditState& E = GetEditState(S);
    NeedWeights(S, E);
    if (!Voxel) DropCells(E);
    Transaction T(S, E);
    try
    {
        Fn(T);
    }
    catch (...)
    {
        T.Rollback();
        throw;
    }
    if (!Voxel) return T.CommitAndCompact();
    T.Commit();
    RefreshCells(S, E, Voxel->X, Voxel->Y, Voxel->Z);
    MaybeAutoCompact(S);
}

} // namespace sbr
