// The group re-lay of the edit paths (design docs/design/attributes.md, 2.4): every block of a
// scene with records keeps the records of each group of 8 node slots in one run, found through the
// rank directory (core/scene.h: Block::GroupBase). An edit that changes a group (a node's
// occupancy changes, a node is written into a free slot of the group, moves out of it, or its slot
// is freed) first captures the group: the records of its nodes by (slot, octant), every stream of
// the block at once, into a scratch of 64 rows. Until the edit lays the group out again, the
// group's records are read and written there, addressed by (slot, octant), so node words may
// change in any order. LayOut then gives each captured group one run again, in slot order, from
// its nodes' current words: in place when it fits (the fast path, which never rolls back), else in
// a run from the allocator (allocator.h), the old run freed; the engine takes a new run for every
// captured group and frees the old one when the edit commits, so a rollback only restores the
// logged directory entries.
//
// One GroupRecords lives in the edit state (EditState::Groups); both the single-voxel fast path
// and the engine use it, and LayOut is their one layout rule.
#pragma once

#include "core/channels.h"
#include "core/scene.h"

#include <cstring>
#include <type_traits>

namespace sbr {

// The record streams of a scene as edits move them: each stream's stride, where a stream sits in
// a row (one record over every stream), and the row's bytes.
struct RecordLayout
{
    uint32_t Streams = 0;
    uint32_t Stride[kMaxChannels + 1] = {};
    uint32_t Offset[kMaxChannels + 1] = {};
    uint32_t Row = 0;
    void Of(const sbr_svo& S)
    {
        Streams = 1 + S.UserChannels();
        Stride[0] = S.AttrStride;
        for (uint32_t St = 1; St < Streams; ++St) Stride[St] = ValueBytes(S.Channels->Table.Entries[S.Channels->Builtins + St - 1]);
        Row = 0;
        for (uint32_t St = 0; St < Streams; ++St)
        {
            Offset[St] = Row;
            Row += Stride[St];
        }
    }
    // Whether stream St of block B holds a byte range per record (a uniform one holds one value).
    bool PerRecord(const Block& B, uint32_t St) const { return Stride[St] && !B.Streams[St].Uniform; }
    // The records block B holds: the record index space every stream shares.
    uint32_t Count(const Block& B) const
    {
        for (uint32_t St = 0; St < Streams; ++St)
            if (PerRecord(B, St)) return uint32_t(B.Streams[St].Bytes.size() / Stride[St]);
        return B.Edit.Records != kNone ? B.Edit.Records : BuiltRecordCount(B);
    }
    // Every per-record stream of block B sized for N records (may throw).
    void Grow(Block& B, uint32_t N) const
    {
        for (uint32_t St = 0; St < Streams; ++St)
            if (PerRecord(B, St)) B.Streams[St].Bytes.resize(size_t(N) * Stride[St]);
        B.Edit.Records = N;
    }
    // Room in every per-record stream of block B for N records without allocating (may throw).
    void Reserve(Block& B, size_t N) const
    {
        for (uint32_t St = 0; St < Streams; ++St)
            if (PerRecord(B, St) && B.Streams[St].Bytes.capacity() < N * Stride[St])
            {
                Vec<uint8_t>& V = B.Streams[St].Bytes;
                V.reserve(std::max(N * Stride[St], V.capacity() + V.capacity() / 2 + 16));
            }
    }
    // Copies record R of block B (every stream; a uniform one gives its value) to Row / from Row
    // (every per-record stream). The built-ins alone (one stream of 4 or 8 bytes, the common case)
    // copy a word or two without a library call.
    void Get(const Block& B, uint32_t R, uint8_t* To) const
    {
        if (Streams == 1 && Copy(To, B.Streams.Builtin.Bytes.data() + size_t(R) * Stride[0])) return;
        for (uint32_t St = 0; St < Streams; ++St)
            if (PerRecord(B, St)) std::memcpy(To + Offset[St], B.Streams[St].Bytes.data() + size_t(R) * Stride[St], Stride[St]);
            else if (Stride[St]) std::memcpy(To + Offset[St], B.Streams[St].Bytes.data(), Stride[St]);
    }
    void Put(Block& B, uint32_t R, const uint8_t* From) const
    {
        if (Streams == 1 && Copy(B.Streams.Builtin.Bytes.data() + size_t(R) * Stride[0], From)) return;
        for (uint32_t St = 0; St < Streams; ++St)
            if (PerRecord(B, St)) std::memcpy(B.Streams[St].Bytes.data() + size_t(R) * Stride[St], From + Offset[St], Stride[St]);
    }
    // Uniform stream St of block B holds a value per record from now on, each the one value it
    // held (design 2.5: an edit that writes a different value expands it; may throw, leaving it
    // uniform).
    void Expand(Block& B, uint32_t St) const
    {
        RecordStream& Sm = B.Streams[St];
        const size_t N = Count(B), K = Stride[St];
        B.Edit.Records = uint32_t(N);
        B.Edit.StreamsChanged = 1;
        Sm.Uniform = false;
        if (!N) return Sm.Bytes.clear(); // (keeps the value's room: a rollback restores it without allocating)
        Vec<uint8_t> Bytes(Sm.Bytes.get_allocator());
        try
        {
            Bytes.resize(N * K);
        }
        catch (...)
        {
            Sm.Uniform = true;
            throw;
        }
        for (size_t R = 0; R < N; ++R) std::memcpy(Bytes.data() + R * K, Sm.Bytes.data(), K);
        Sm.Bytes.swap(Bytes);
    }
    // Gives a block made by an edit its user streams: empty, a value per record (may throw).
    void NewStreams(sbr_svo& S, Block& B) const
    {
        B.Streams.User.reserve(Streams - 1);
        while (B.Streams.Count() < Streams) B.Streams.User.emplace_back(&S.Mem);
    }
    bool Copy(uint8_t* To, const uint8_t* From) const
    {
        if (Stride[0] == 8) std::memcpy(To, From, 8);
        else if (Stride[0] == 4) std::memcpy(To, From, 4);
        else return false;
        return true;
    }
    // Fn(K) with K a std::integral_constant: the row bytes when a row is stream 0 alone, 4 or 8
    // bytes (its records copy as one word from consecutive places), else 0 (Get / Put per record).
    // The loops over a group's records are compiled once per case.
    template <typename F>
    SBR_ALWAYS_INLINE void Dispatch(F&& Fn) const
    {
        if (Streams == 1 && Stride[0] == 8) Fn(std::integral_constant<uint32_t, 8>{});
        else if (Streams == 1 && Stride[0] == 4) Fn(std::integral_constant<uint32_t, 4>{});
        else Fn(std::integral_constant<uint32_t, 0>{});
    }
};

// Fn(row, n) for the occupied octants of group G's used slots of block B in slot and octant
// order (n = 0, 1, ...: the rank in the group's run), Rows the group's 64 rows of RowBytes each
// (kRow when it is not 0).
template <uint32_t kRow, typename F>
SBR_ALWAYS_INLINE uint32_t EachGroupRow(const Block& B, uint32_t G, uint8_t* Rows, uint32_t RowBytes, F&& Fn)
{
    const uint32_t RB = kRow ? kRow : RowBytes, End = std::min(8 * G + 8, B.NextFreeSlot);
    uint32_t N = 0;
    for (uint32_t T = 8 * G; T < End; ++T)
    {
        uint8_t* P = Rows + size_t(T & 7u) * 8 * RB;
        for (uint32_t M = OccupiedMask(B.Entries[T]); M; M &= M - 1) Fn(P + size_t(LowBit32(M)) * RB, N++);
    }
    return N;
}

// The captured groups of the running edit.
class GroupRecords
{
public:
    struct Group
    {
        uint32_t Blk, G;
        uint32_t OldBase, OldCount; // the group's run when it was captured
        uint32_t Pos;               // its entry of the lookup table
    };
    RecordLayout L;

    explicit GroupRecords(Memory* M)
        : Groups_(HookAllocator<Group>(M)), Rows_(HookAllocator<uint8_t>(M)), Table_(HookAllocator<uint32_t>(M))
    {
    }
    // Starts an edit of scene S with nothing captured.
    void Begin(const sbr_svo& S)
    {
        L.Of(S);
        Clear();
    }
    void Clear()
    {
        if (Groups_.empty()) return;
        for (const Group& Gr : Groups_) Table_[Gr.Pos] = 0; // (by position: a probe past a cleared entry would stop)
        Groups_.clear();
        Rows_.clear();
    }
    // Gives back the memory of a large capture (after an edit that moved many groups, or filled
    // the scratch: Full).
    void Trim()
    {
        if (Rows_.capacity() < (size_t(1) << 20)) return;
        Clear();
        Vec<Group>(Groups_.get_allocator()).swap(Groups_);
        Vec<uint8_t>(Rows_.get_allocator()).swap(Rows_);
        Vec<uint32_t>(Table_.get_allocator()).swap(Table_);
    }
    // Room for N more captured groups without allocating (may throw).
    void Reserve(size_t N)
    {
        const size_t Need = Groups_.size() + N;
        if (Groups_.capacity() < Need) Groups_.reserve(Need);
        if (Rows_.capacity() < Need * 64 * L.Row) Rows_.reserve(Need * 64 * L.Row);
        if (Table_.size() < 2 * Need) Rehash(2 * Need);
    }
    size_t Count() const { return Groups_.size(); }
    // Whether the captured groups' rows fill the scratch an edit lays out before capturing more
    // (the engine's pass, engine.cpp): 1 MiB, which a cache holds.
    bool Full() const { return Groups_.size() * 64 * size_t(L.Row) >= (size_t(1) << 20); }
    const Group& operator[](size_t I) const { return Groups_[I]; }
    size_t Bytes() const
    {
        return Groups_.capacity() * sizeof(Group) + Rows_.capacity() + Table_.capacity() * sizeof(uint32_t);
    }

    // The index of the captured group G of block Blk, or kNone.
    uint32_t Find(uint32_t Blk, uint32_t G) const
    {
        if (Groups_.empty()) return kNone;
        const uint32_t V = Table_[Slot(Blk, G)];
        return V ? V - 1 : kNone;
    }
    // The captured group of slot Slot of block Blk, captured now if it is not yet: its nodes'
    // records are copied out of its run (the group's words are as they were when it was laid out).
    // May throw unless Reserve made room. The group it answered last is checked first: an edit's
    // consecutive node writes mostly stay in one group (the edit's own thread alone calls it).
    uint32_t Ensure(const sbr_svo& S, uint32_t Blk, uint32_t Slot)
    {
        const uint32_t G = Slot >> 3;
        if (Last_ < Groups_.size() && Groups_[Last_].G == G && Groups_[Last_].Blk == Blk) return Last_;
        const uint32_t I = Find(Blk, G);
        Last_ = I != kNone ? I : Capture(S, Blk, G);
        return Last_;
    }
    // Row (every stream of one record) of octant Oct of slot Slot in captured group I.
    uint8_t* Row(uint32_t I, uint32_t Slot, uint32_t Oct) { return Rows_.data() + (size_t(I) * 64 + (Slot & 7u) * 8 + Oct) * L.Row; }
    const uint8_t* Row(uint32_t I, uint32_t Slot, uint32_t Oct) const
    {
        return Rows_.data() + (size_t(I) * 64 + (Slot & 7u) * 8 + Oct) * L.Row;
    }
    // Stream 0's bytes of (node R, octant Oct) as they are now (the octant occupied): the row of a
    // captured group, else the record in the block.
    const uint8_t* Live(const sbr_svo& S, NodeRef R, uint32_t Oct) const
    {
        const uint32_t I = Find(R.Blk, R.Slot >> 3);
        if (I != kNone) return Row(I, R.Slot, Oct);
        return S.Attr(R, Oct);
    }
    // The whole row (every stream) of (node R, octant Oct) as it is now, into To.
    void FullRow(const sbr_svo& S, NodeRef R, uint32_t Oct, uint8_t* To) const
    {
        const uint32_t I = Find(R.Blk, R.Slot >> 3);
        if (I != kNone) std::memcpy(To, Row(I, R.Slot, Oct), L.Row);
        else L.Get(*S.Blocks[R.Blk], S.RecordIndex(R, Oct), To);
    }
    // Fn(Octant, stream 0's bytes) for every occupied octant of the node at R (word W), in octant
    // order, as they are now: one lookup and one directory read for the node, not one per octant.
    template <typename F>
    void EachRecord(const sbr_svo& S, NodeRef R, uint32_t W, F&& Fn) const
    {
        const uint32_t I = Find(R.Blk, R.Slot >> 3);
        if (I != kNone)
        {
            for (uint32_t M = OccupiedMask(W); M; M &= M - 1) Fn(LowBit32(M), Row(I, R.Slot, LowBit32(M)));
            return;
        }
        const Block& B = *S.Blocks[R.Blk];
        const uint8_t* P = B.Records().data() + size_t(FirstRecord(B, R.Slot)) * S.AttrStride;
        for (uint32_t M = OccupiedMask(W); M; M &= M - 1, P += S.AttrStride) Fn(LowBit32(M), P);
    }
    // Copies the 8 rows of slot From (captured group IF) to slot To (captured group IT).
    void Move(uint32_t IF, uint32_t From, uint32_t IT, uint32_t To) { std::memmove(Row(IT, To, 0), Row(IF, From, 0), size_t(8) * L.Row); }

private:
    Vec<Group> Groups_;
    Vec<uint8_t> Rows_;
    Vec<uint32_t> Table_; // open addressing: index + 1 of a group, 0 empty (a power of two)
    uint32_t Last_ = 0; // Ensure's last answer (checked against Groups_ before use)

    uint32_t Slot(uint32_t Blk, uint32_t G) const
    {
        const size_t Mask = Table_.size() - 1;
        size_t H = size_t((uint64_t(Blk) << 16 | G) * 0x9E3779B97F4A7C15ull >> 32) & Mask;
        for (;;)
        {
            const uint32_t V = Table_[H];
            if (!V || (Groups_[V - 1].Blk == Blk && Groups_[V - 1].G == G)) return uint32_t(H);
            H = (H + 1) & Mask;
        }
    }
    void Rehash(size_t Min)
    {
        size_t N = 16;
        while (N < Min) N *= 2;
        Vec<uint32_t> T(N, 0u, Table_.get_allocator());
        Table_.swap(T);
        for (uint32_t I = 0; I < Groups_.size(); ++I)
        {
            Groups_[I].Pos = Slot(Groups_[I].Blk, Groups_[I].G);
            Table_[Groups_[I].Pos] = I + 1;
        }
    }
    uint32_t Capture(const sbr_svo& S, uint32_t Blk, uint32_t G)
    {
        if (Table_.size() < 2 * (Groups_.size() + 1)) Rehash(2 * (Groups_.size() + 1));
        const Block& B = *S.Blocks[Blk];
        const uint32_t I = uint32_t(Groups_.size());
        if (Groups_.size() == Groups_.capacity()) Groups_.reserve(2 * Groups_.capacity() + 16); // all allocations before it is listed
        Rows_.resize(Rows_.size() + size_t(64) * L.Row);
        const uint32_t Pos = Slot(Blk, G);
        Groups_.push_back(Group{Blk, G, 0, 0, Pos});
        Table_[Pos] = I + 1; // (the resize wrote the new rows 0)
        if (G >= B.GroupBase.size()) return I;
        const uint32_t Base = B.GroupBase[G];
        uint8_t* Rows = Row(I, 0, 0);
        uint32_t N = 0;
        L.Dispatch([&](auto K) {
            constexpr uint32_t kRow = decltype(K)::value;
            const uint8_t* From = B.Streams.Builtin.Bytes.data() + size_t(Base) * kRow;
            N = EachGroupRow<kRow>(B, G, Rows, L.Row, [&](uint8_t* P, uint32_t R) {
                if constexpr (kRow) std::memcpy(P, From + size_t(R) * kRow, kRow);
                else L.Get(B, Base + R, P);
            });
        });
        Groups_[I].OldBase = Base;
        Groups_[I].OldCount = N;
        return I;
    }
};

// The records of group G of block B as its words say now: the occupied octants of its used slots.
inline uint32_t GroupCount(const Block& B, uint32_t G)
{
    const uint32_t End = std::min(8 * G + 8, B.NextFreeSlot);
    uint32_t N = 0;
    for (uint32_t T = 8 * G; T < End; ++T) N += PopCount(OccupiedMask(B.Entries[T]));
    return N;
}

// Lays every captured group of Gr out again as one run of block records, from its nodes' words
// now, and empties the capture. Lay is the edit's hook:
//   kInPlace               a run that does not grow (or ends the records) stays where it is;
//   Take(B, Blk, K, Count) a run of K records (allocator.h's TakeRecords);
//   Free(B, Blk, First, K) gives back a run it no longer uses;
//   SetBase(B, Blk, G, V)  writes directory entry G;
//   Dirty(Blk, G, First, K) marks the group's slots and its new run changed.
template <typename Lay>
void LayOut(sbr_svo& S, GroupRecords& Gr, Lay&& W)
{
    const RecordLayout& L = Gr.L;
    for (uint32_t I = 0; I < Gr.Count(); ++I)
    {
        const GroupRecords::Group Gp = Gr[I];
        Block& B = *S.Blocks[Gp.Blk];
        if (Gp.G >= B.GroupBase.size()) // the tail gave the group's slots back
        {
            if (Gp.OldCount) W.Free(B, Gp.Blk, Gp.OldBase, Gp.OldCount);
            continue;
        }
        const uint32_t N = GroupCount(B, Gp.G), Records = L.Count(B);
        uint32_t At = 0;
        bool OldDone = !Gp.OldCount; // the old run is kept, or given back already
        if (N)
        {
            if (W.kInPlace && Gp.OldCount && N <= Gp.OldCount) // shrinks or stays: in place
            {
                At = Gp.OldBase;
                if (N < Gp.OldCount) W.Free(B, Gp.Blk, Gp.OldBase + N, Gp.OldCount - N);
                OldDone = true;
            }
            else if (W.kInPlace && Gp.OldCount && Gp.OldBase + Gp.OldCount == Records) // grows at the end of the records
            {
                L.Grow(B, Gp.OldBase + N);
                At = Gp.OldBase;
                OldDone = true;
            }
            else
            {
                if (W.kInPlace && !OldDone) // given back first, so that the new run may come from a longer free one
                {
                    W.Free(B, Gp.Blk, Gp.OldBase, Gp.OldCount);
                    OldDone = true;
                }
                At = W.Take(B, Gp.Blk, N, Records);
            }
            uint8_t* Rows = Gr.Row(I, 0, 0);
            L.Dispatch([&](auto K) {
                constexpr uint32_t kRow = decltype(K)::value;
                uint8_t* To = B.Streams.Builtin.Bytes.data() + size_t(At) * kRow;
                EachGroupRow<kRow>(B, Gp.G, Rows, L.Row, [&](uint8_t* P, uint32_t R) {
                    if constexpr (kRow) std::memcpy(To + size_t(R) * kRow, P, kRow);
                    else L.Put(B, At + R, P);
                });
            });
        }
        if (!OldDone) W.Free(B, Gp.Blk, Gp.OldBase, Gp.OldCount);
        if (B.GroupBase[Gp.G] != At) W.SetBase(B, Gp.Blk, Gp.G, At);
        W.Dirty(Gp.Blk, Gp.G, At, N);
    }
    Gr.Clear();
}

// Lays block B's records out as a build does: every group's run back to back in slot order from
// record 0, no free runs (may throw, leaving B as it was).
inline void PackRecords(Block& B, const RecordLayout& L)
{
    Vec<uint32_t> Dir(B.GroupBase.get_allocator());
    Dir.resize((size_t(B.NextFreeSlot) + 7) / 8);
    uint32_t Count = 0;
    for (uint32_t K = 0; K < B.NextFreeSlot; ++K)
    {
        if (!(K & 7u)) Dir[K >> 3] = Count;
        Count += PopCount(OccupiedMask(B.Entries[K]));
    }
    Vec<uint8_t> Rows(size_t(Count) * L.Row, uint8_t(0), B.Streams.Builtin.Bytes.get_allocator());
    for (uint32_t K = 0, R = 0; K < B.NextFreeSlot; ++K)
        for (uint32_t I = 0, First = FirstRecord(B, K), N = PopCount(OccupiedMask(B.Entries[K])); I < N; ++I)
            L.Get(B, First + I, Rows.data() + size_t(R++) * L.Row);
    // Nothing below throws: the streams only shrink.
    L.Grow(B, Count);
    for (uint32_t R = 0; R < Count; ++R) L.Put(B, R, Rows.data() + size_t(R) * L.Row);
    B.GroupBase.swap(Dir);
    ClearGroupTail(B);
    for (uint32_t& H : B.Edit.RecHead) H = kNone;
    B.Edit.RecMask = 0;
    B.Edit.RecSpare = kNone;
    B.Edit.WasteRecords = 0;
    B.FreeRecs.clear();
}

} // namespace sbr
