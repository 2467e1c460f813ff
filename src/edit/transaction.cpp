// The transaction's out-of-line parts: its start, the block snapshot, commit and rollback
// (transaction.h describes the undo log).
#include "edit/transaction.h"

namespace sbr {

namespace {

// The scene-level fields an edit may change, each with its saved copy in E: Fn(Saved, Live) for
// every pair (one list for the snapshot and the rollback).
template <typename F>
void SceneFields(sbr_svo& S, EditState& E, F&& Fn)
{
    Fn(E.SnapRoot, S.Root);
    Fn(E.SnapRootAttr[0], S.RootAttr[0]);
    Fn(E.SnapRootAttr[1], S.RootAttr[1]);
    Fn(E.SnapAllocBlock, E.AllocBlock);
    Fn(E.SnapRootChanged, E.RootChanged);
    Fn(E.SnapUsed, E.Used);
    Fn(E.SnapWaste, E.Waste);
    if (S.Channels)
        for (uint32_t C = S.Channels->Builtins; C < S.Channels->Table.Count; ++C) Fn(E.SnapChannelRoot[C], S.Channels->Root[C]);
}

} // namespace

Transaction::Transaction(sbr_svo& Scene, EditState& State)
    : S(Scene), E(State), Attrs(Scene.HasRecords()), User(Scene.UserChannels() != 0), RecWords(Scene.AttrStride / 4)
{
    ++E.Epoch;
    if (E.Epoch == 0) // wrapped: no block may look touched
    {
        for (Block* B : S.Blocks) B->Edit.Epoch = 0;
        E.Epoch = 1;
    }
    E.Log.clear();
    E.Snaps.clear();
    E.StreamSnaps.clear();
    E.Frees.clear();
    E.SnapBlocks = S.Blocks.size();
    E.SnapChanged = E.Changed.size();
    if (Attrs) E.Groups.Begin(S);
    if (User) E.Values.Begin(S);
    SceneFields(S, E, [](auto& Saved, auto& Live) { Saved = Live; });
}

void Transaction::Snapshot(uint32_t Blk)
{
    Block* B = S.Blocks[Blk];
    // Room for the user streams' entries first, so that a snapshot is listed whole or not at all.
    if (E.StreamSnaps.capacity() < E.StreamSnaps.size() + B->Streams.Count() - 1)
        E.StreamSnaps.reserve(std::max(E.StreamSnaps.size() + B->Streams.Count() - 1, 2 * E.StreamSnaps.capacity()));
    E.Snaps.push_back(EditState::Snap{Blk, B->NextFreeSlot, B->Edit, B->FarPtrs.size(), B->GroupBase.size(),
                                      B->Weight.size(), B->Records().size(), B->FreeRecs.size(), E.StreamSnaps.size()});
    for (size_t St = 1; St < B->Streams.Count(); ++St)
    {
        const RecordStream& Sm = B->Streams[St];
        EditState::StreamSnap Sn{Sm.Bytes.size(), Sm.Uniform, {}};
        if (Sm.Uniform) std::memcpy(Sn.Value.Bytes, Sm.Bytes.data(), std::min(Sm.Bytes.size(), sizeof Sn.Value.Bytes));
        E.StreamSnaps.push_back(Sn);
    }
    // A block as built knows its record count from its last node (BuiltRecordCount), which the
    // edit's new nodes would change before their records exist: kept from now on.
    if (B->Edit.Records == kNone && Attrs) B->Edit.Records = E.Groups.L.Count(*B);
    B->Edit.Epoch = E.Epoch;
    B->Edit.SnapSlots = B->NextFreeSlot;
    B->Edit.SnapFar = uint32_t(B->FarPtrs.size());
    B->Edit.SnapRecs = uint32_t(B->Records().size());
    B->Edit.SnapFreeRecs = uint32_t(B->FreeRecs.size());
}

VoxelAttrs Transaction::FromRow(const uint8_t* Row) const
{
    VoxelAttrs V;
    if (S.HasColour) std::memcpy(&V.C, Row + S.ColourOffset, 4);
    if (S.HasNormal) std::memcpy(&V.N, Row + S.NormalOffset, 4);
    V.U = E.Values.Intern(Row + E.Groups.L.Offset[1]);
    return V;
}

VoxelAttrs Transaction::GetRow(NodeRef R, uint32_t Oct) const
{
    uint8_t Row[kMaxChannels * kMaxValueBytes + 8];
    E.Groups.FullRow(S, R, Oct, Row);
    return FromRow(Row);
}

void Transaction::SetRow(NodeRef R, uint32_t Oct, VoxelAttrs V)
{
    Touch(R.Blk);
    const RecordLayout& L = E.Groups.L;
    const uint32_t G = E.Groups.Ensure(S, R.Blk, R.Slot);
    uint8_t* P = E.Groups.Row(G, R.Slot, Oct);
    if (S.HasColour) std::memcpy(P + S.ColourOffset, &V.C, 4);
    if (S.HasNormal) std::memcpy(P + S.NormalOffset, &V.N, 4);
    std::memcpy(P + L.Offset[1], E.Values.Bytes(V.U), E.Values.Width());
    Block& B = *S.Blocks[R.Blk];
    for (uint32_t St = 1; St < L.Streams; ++St)
        if (B.Streams[St].Uniform && std::memcmp(B.Streams[St].Bytes.data(), P + L.Offset[St], L.Stride[St]))
            L.Expand(B, St);
}

namespace {

// The engine's hook of the group re-lay (group_records.h): every captured group in a new run,
// the old one queued for the commit (with room in the free table for it, so the commit cannot
// fail), the directory entry logged.
struct EngineLay
{
    Transaction& T;
    static constexpr bool kInPlace = false;
    uint32_t Take(Block& B, uint32_t Blk, uint32_t K, uint32_t Records)
    {
        const RecordLayout& L = T.E.Groups.L;
        return TakeRecords(B, Blk, K, Records, Transaction::UndoWrites{T}, [&](uint32_t N) { L.Grow(B, N); });
    }
    void Free(Block& B, uint32_t Blk, uint32_t First, uint32_t K)
    {
        T.Touch(Blk);
        const size_t Need = B.FreeRecs.size() + B.Edit.RecFreesQueued + 1;
        if (B.FreeRecs.capacity() < Need) B.FreeRecs.reserve(std::max(Need, B.FreeRecs.capacity() * 2));
        T.FreeLater(kFreeRecs, Blk, First, K);
        B.Edit.RecFreesQueued += 1;
    }
    void SetBase(Block&, uint32_t Blk, uint32_t G, uint32_t V) { T.SetGroupBase(Blk, G, V); }
    void Dirty(uint32_t Blk, uint32_t G, uint32_t First, uint32_t K)
    {
        const uint32_t End = std::min(8 * G + 8, T.S.Blocks[Blk]->NextFreeSlot);
        T.Mark(Blk, &BlockEdit::DirtyNodes, 8 * G, End);
        const uint32_t Unit = DirtyRecordUnit(T.S);
        if (K) T.Mark(Blk, &BlockEdit::DirtyAttr, First * Unit, (First + K) * Unit);
    }
};

} // namespace

void Transaction::Relay()
{
    if (E.Groups.Count()) LayOut(S, E.Groups, EngineLay{*this});
}

void Transaction::Commit()
{
    auto Return = [&](const Vec<EditState::Pending>& Frees) {
        for (const EditState::Pending& P : Frees)
        {
            Block* B = S.Blocks[P.Blk];
            if (P.Kind == kFreeNodes) PushFreeNodes(*B, E, P.Index, P.Size, Attrs);
            else if (P.Kind == kFreeFar) PushFreeFar(*B, P.Index);
            else
            {
                PushFreeRecs(*B, P.Blk, P.Index, P.Size, DirectWrites{}); // room reserved (EngineLay::Free)
                B->Edit.RecFreesQueued = 0;
            }
        }
    };
    Return(E.Frees);
    for (size_t I = 0; I < PartCount; ++I) Return(Parts[I]->Frees);
    Clear();
}

uint64_t Transaction::QueuedSlots() const
{
    uint64_t Queued = 0;
    auto Count = [&Queued](const Vec<EditState::Pending>& Frees) {
        for (const EditState::Pending& P : Frees) Queued += P.Kind == kFreeNodes ? P.Size : 0u;
    };
    Count(E.Frees);
    for (size_t I = 0; I < PartCount; ++I) Count(Parts[I]->Frees);
    return Queued;
}

void Transaction::CommitAndCompact() noexcept
{
    const uint64_t Queued = QueuedSlots(); // node slots the queued runs give back
    if (OverWaste(E, E.Waste + Queued))
    {
        E.Log.clear();
        E.Snaps.clear();
        E.Waste += Queued; // the compaction sizes its copy by the live slots (used less wasted)
        try
        {
            CompactScene(S);
            Clear();
            return;
        }
        catch (...)
        {
            E.Waste -= Queued; // Commit counts them as they join the lists
        }
    }
    Commit(); // never throws: the lists are linked through the freed slots
    MaybeAutoCompact(S);
}

void Transaction::Clear() { ClearLogs(S, E); }

void ClearLogs(sbr_svo& S, EditState& E)
{
    E.Groups.Trim();
    E.Log.clear();
    E.Snaps.clear();
    E.Frees.clear();
    if (E.Log.capacity() > (size_t(1) << 12)) Vec<EditState::LogEntry>(HookAllocator<EditState::LogEntry>(&S.Mem)).swap(E.Log);
    if (E.Frees.capacity() > (size_t(1) << 12)) Vec<EditState::Pending>(HookAllocator<EditState::Pending>(&S.Mem)).swap(E.Frees);
    if (E.Snaps.capacity() > (size_t(1) << 8)) Vec<EditState::Snap>(HookAllocator<EditState::Snap>(&S.Mem)).swap(E.Snaps);
    if (E.RemovedBoxes.capacity() > (size_t(1) << 12)) // (a large remove's boxes: read before the commit only)
        Vec<int32_t>(HookAllocator<int32_t>(&S.Mem)).swap(E.RemovedBoxes);
}

void Transaction::Rollback() noexcept
{
    // The edit's own log is the later one (a parallel edit's own writes follow its workers'); the
    // workers' logs name disjoint words, so their order does not matter.
    auto Undo = [&](const Vec<EditState::LogEntry>& Log) {
        for (size_t I = Log.size(); I-- > 0;)
        {
            const EditState::LogEntry& L = Log[I];
            Block* B = S.Blocks[L.Blk];
            switch (L.Kind)
            {
            case kLogNode: B->Entries[L.Index] = L.Old; break;
            case kLogFarBlk: B->FarPtrs[L.Index].BlkIndex = L.Old; break;
            case kLogFarOff: B->FarPtrs[L.Index].NodeOffset = L.Old; break;
            case kLogBase: B->GroupBase[L.Index] = L.Old; break;
            case kLogFreeFirst: B->FreeRecs[L.Index].First = L.Old; break;
            case kLogFreeNext: B->FreeRecs[L.Index].Next = L.Old; break;
            case kLogRec: *RecWord(L.Blk, L.Index) = L.Old; break;
            case kLogWeight: std::memcpy(&B->Weight[L.Index], &L.Old, 4); break;
            }
        }
    };
    Undo(E.Log);
    for (size_t I = PartCount; I-- > 0;) Undo(Parts[I]->Log);
    for (size_t I = E.Snaps.size(); I-- > 0;)
    {
        const EditState::Snap& Sn = E.Snaps[I];
        Block* B = S.Blocks[Sn.Blk];
        B->NextFreeSlot = Sn.NextFreeSlot;
        B->Edit = Sn.Edit;
        B->FarPtrs.resize(Sn.Far);
        B->GroupBase.resize(Sn.Base);
        B->FreeRecs.resize(Sn.FreeRecs);
        B->Weight.resize(Sn.Weight);
        B->Records().resize(Sn.Recs);
        for (size_t St = 1; St < B->Streams.Count(); ++St)
        {
            const EditState::StreamSnap& Ss = E.StreamSnaps[Sn.Streams + St - 1];
            RecordStream& Sm = B->Streams[St];
            Sm.Bytes.resize(Ss.Bytes); // never grows: an expanded stream was longer
            if (Ss.Uniform) std::memcpy(Sm.Bytes.data(), Ss.Value.Bytes, Ss.Bytes);
            Sm.Uniform = Ss.Uniform;
        }
    }
    while (S.Blocks.size() > E.SnapBlocks)
    {
        Block* B = S.Blocks.back();
        S.Blocks.pop_back();
        B->~Block();
        S.Mem.Release(B, sizeof(Block));
    }
    E.Changed.resize(E.SnapChanged);
    E.Groups.Clear();
    SceneFields(S, E, [](auto& Saved, auto& Live) { Live = Saved; });
    E.Log.clear();
    E.Snaps.clear();
    E.StreamSnaps.clear();
    E.Frees.clear();
}

} // namespace sbr
