// The user channels' part of a value row (design docs/design/attributes.md, 2.12): the engine
// carries one voxel's or octant's values of every user channel (streams 1.., packed as in a
// group capture's row, group_records.h) as a small handle into this pool, so that its per-octant
// state stays a few words wide whatever the channel set. Rows are interned: two handles are equal
// exactly when their bytes are, so the engine's equality tests (eight equal leaves merge, a paint
// that changes nothing is skipped) compare handles. The pool lives in the edit state and is
// emptied when an edit starts; handle 0 means "no row" (scenes without user channels).
#pragma once

#include "core/channels.h"
#include "core/memory.h"
#include "core/scene.h"

#include <cstring>

namespace sbr {

class ValueRows
{
public:
    explicit ValueRows(Memory* M) : Pool_(HookAllocator<uint8_t>(M)), Slots_(HookAllocator<uint32_t>(M)) {}

    // Starts an edit of scene S: rows of its user channels, the pool empty.
    void Begin(const sbr_svo& S)
    {
        N_ = 0;
        Channels_ = S.UserChannels();
        Width_ = Layout(S, Offset_, nullptr);
        Table_ = S.Channels ? &S.Channels->Table : nullptr;
        First_ = S.Channels ? S.Channels->Builtins : 0;
        Pool_.clear();
        if (Slots_.size() > (size_t(1) << 16)) Vec<uint32_t>(Slots_.get_allocator()).swap(Slots_);
        std::fill(Slots_.begin(), Slots_.end(), 0u);
    }
    // The rows of scene S: each user channel's place (Offsets, optional) and the row's bytes;
    // Defaults (optional) receives the row of every channel's default.
    static uint32_t Layout(const sbr_svo& S, uint32_t* Offsets, uint8_t* Defaults)
    {
        uint32_t W = 0;
        for (uint32_t C = 0, N = S.UserChannels(); C < N; ++C)
        {
            const Channel& Ch = S.Channels->Table.Entries[S.Channels->Builtins + C];
            if (Offsets) Offsets[C] = W;
            if (Defaults) std::memcpy(Defaults + W, Ch.Default.Bytes, ValueBytes(Ch));
            W += ValueBytes(Ch);
        }
        return W;
    }
    uint32_t Width() const { return Width_; }
    uint32_t Channels() const { return Channels_; }
    // Where user channel C (0: the first user channel) sits in a row, and its value bytes.
    uint32_t Offset(uint32_t C) const { return Offset_[C]; }
    const Channel& ChannelOf(uint32_t C) const { return Table_->Entries[First_ + C]; }
    // The bytes of row U (valid until the next Intern).
    const uint8_t* Bytes(uint32_t U) const { return Pool_.data() + size_t(U - 1) * Width_; }

    // The handle of the row Row (Width bytes); may throw std::bad_alloc.
    uint32_t Intern(const uint8_t* Row)
    {
        if (!Width_) return 0;
        if (Slots_.size() < 2 * (size_t(N_) + 1)) Rehash(2 * (size_t(N_) + 1));
        const size_t Mask = Slots_.size() - 1;
        for (size_t H = Hash(Row) & Mask;; H = (H + 1) & Mask)
        {
            const uint32_t V = Slots_[H];
            if (!V)
            {
                Pool_.insert(Pool_.end(), Row, Row + Width_);
                Slots_[H] = ++N_;
                return N_;
            }
            if (!std::memcmp(Bytes(V), Row, Width_)) return V;
        }
    }
    // Row Old with the user channels of Mask (bit C: user channel C) taken from Given (a row).
    uint32_t Merge(uint32_t Old, uint32_t Mask, const uint8_t* Given)
    {
        uint8_t Row[kMaxChannels * kMaxValueBytes];
        std::memcpy(Row, Bytes(Old), Width_);
        for (uint32_t M = Mask; M; M &= M - 1)
        {
            const uint32_t C = LowBit32(M);
            std::memcpy(Row + Offset_[C], Given + Offset_[C], ValueBytes(ChannelOf(C)));
        }
        return Intern(Row);
    }
    // The row of an interior octant from its Count (1..8) occupied octants' rows U and weights W:
    // each channel's reduction (core/channels.h ReduceValues); equal rows give that row.
    uint32_t Reduce(const uint32_t* U, const float* W, uint32_t Count)
    {
        bool Same = true;
        for (uint32_t I = 1; I < Count; ++I) Same = Same && U[I] == U[0];
        if (Same) return U[0];
        uint8_t Row[kMaxChannels * kMaxValueBytes], Values[8 * kMaxValueBytes];
        for (uint32_t C = 0; C < Channels_; ++C)
        {
            const Channel& Ch = ChannelOf(C);
            const uint32_t B = ValueBytes(Ch);
            for (uint32_t I = 0; I < Count; ++I) std::memcpy(Values + I * B, Bytes(U[I]) + Offset_[C], B);
            ReduceValues(Ch, Values, W, Count, Row + Offset_[C]);
        }
        return Intern(Row);
    }
    size_t MemoryBytes() const { return Pool_.capacity() + Slots_.capacity() * sizeof(uint32_t); }

private:
    Vec<uint8_t> Pool_;
    Vec<uint32_t> Slots_; // open addressing: handle, 0 empty (a power of two)
    const ChannelTable* Table_ = nullptr;
    uint32_t First_ = 0, Channels_ = 0, Width_ = 0, N_ = 0;
    uint32_t Offset_[kMaxChannels] = {};

    size_t Hash(const uint8_t* Row) const
    {
        uint64_t H = 0xCBF29CE484222325ull;
        for (uint32_t I = 0; I < Width_; ++I) H = (H ^ Row[I]) * 0x100000001B3ull;
        return size_t(H ^ (H >> 29));
    }
    void Rehash(size_t Min)
    {
        size_t N = 64;
        while (N < Min) N *= 2;
        Vec<uint32_t> T(N, 0u, Slots_.get_allocator());
        const size_t Mask = N - 1;
        for (uint32_t V = 1; V <= N_; ++V)
        {
            size_t H = Hash(Bytes(V)) & Mask;
            while (T[H]) H = (H + 1) & Mask;
            T[H] = V;
        }
        Slots_.swap(T);
    }
};

} // namespace sbr
