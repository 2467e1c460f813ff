// Per-block state of dynamic edits, kept inside each block: runs orphaned by reallocation, kept in
// free lists for reuse (the first word of a free node run links to the next run of the same size;
// a free far pointer has BlkIndex == kNone and links through NodeOffset; a free record run is an
// entry of the block's side table, Block::FreeRecs, since a record may be as small as one byte),
// the waste they amount to,
// the ranges changed since the last SBR_TakeChanges, and the undo bookkeeping of the running edit.
// The edit module (src/edit) writes it; the core only stores it.
#pragma once

#include "core/bits.h"
#include "core/node.h"

#include <cstdint>

namespace sbr {

// The parts of one array of a block written since the last SBR_TakeChanges: up to kMax disjoint,
// sorted, non-touching ranges [Lo, Hi). A single interval per block would make a brush upload
// everything between the nodes it rewrites in place and the runs it takes at the end of the block
// (whole spans of blocks); a few intervals keep the upload near what the edit wrote. When a new range
// would make one too many, the two ranges with the smallest gap between them merge (the gap is
// uploaded too; the first such pair on a tie), which keeps the waste small with kMax ranges.
// Add runs on every write of an edit (several per single-voxel insert), so it is kept cheap: the
// top range is checked first from a copy (most writes land in or just past it), then a binary
// search finds the place; moves are plain loops over the few entries (no library calls), and
// while the ranges are full the smallest gap is remembered, so a new range next to an old one
// usually just widens it without a scan or a move.
struct DirtyRanges
{
    static constexpr uint32_t kMax = 16;
    struct Range
    {
        uint32_t Lo, Hi;
    };
    uint32_t Count = 0;
    uint32_t MinGap = kNone; // while Count == kMax: the first K whose gap R[K + 1].Lo - R[K].Hi is smallest, or kNone (unknown)
    uint32_t TopLo = kNone, TopHi = kNone; // R[Count - 1], or kNone, kNone (holding no Lo) when empty
    uint32_t Last = 0;                     // the range the last placed write fell in (R[0] is {0, 0} when empty)
    Range R[kMax] = {{0, 0}};

    void Clear()
    {
        Count = Last = 0;
        MinGap = TopLo = TopHi = kNone;
        R[0] = Range{0, 0};
    }
    void Add(uint32_t Lo, uint32_t Hi)
    {
        if (Lo >= Hi) return;
        if (Lo - TopLo <= TopHi - TopLo) // in or just past the top range (runs taken at the end, most calls)
        {
            if (Hi > TopHi) R[Count - 1].Hi = TopHi = Hi; // no gap above the top range
            return;
        }
        Place(Lo, Hi);
        TopLo = R[Count - 1].Lo;
        TopHi = R[Count - 1].Hi;
    }
    // The ranges clipped to [0, Limit) (ranges may reach past the array's end after a rollback).
    uint32_t CountBelow(uint32_t Limit) const
    {
        uint32_t N = 0;
        while (N < Count && R[N].Lo < Limit) ++N;
        return N;
    }

private:
    void Place(uint32_t Lo, uint32_t Hi)
    {
        if (Lo >= R[Last].Lo && Hi <= R[Last].Hi) return; // the nodes of a path often share a range
        // The first range that ends at or past Lo (ends rise with the index).
        uint32_t I = 0;
        for (uint32_t N = Count; N > 1;)
        {
            const uint32_t Half = N / 2;
            I = R[I + Half].Hi < Lo ? I + Half : I;
            N -= Half;
        }
        if (Count && R[I].Hi < Lo) ++I;
        if (I < Count && R[I].Lo <= Hi) // overlaps or touches range I (and maybe the next ones)
        {
            if (Lo < R[I].Lo)
            {
                R[I].Lo = Lo;
                if (I) Shrunk(I - 1);
            }
            Last = I;
            if (Hi <= R[I].Hi) return;
            R[I].Hi = Hi;
            uint32_t J = I + 1;
            while (J < Count && R[J].Lo <= Hi)
            {
                if (R[J].Hi > R[I].Hi) R[I].Hi = R[J].Hi;
                ++J;
            }
            if (J == I + 1)
            {
                if (J < Count) Shrunk(I);
                return;
            }
            for (uint32_t K = J; K < Count; ++K) R[K - (J - I - 1)] = R[K];
            Count -= J - I - 1;
            MinGap = kNone;
            return;
        }
        Insert(I, Range{Lo, Hi});
    }
    // A range apart from the others, at I (rarer: most writes fall in or next to a listed range).
    SBR_NOINLINE void Insert(uint32_t I, const Range New)
    {
        if (Count < kMax)
        {
            for (uint32_t K = Count; K > I; --K) R[K] = R[K - 1];
            R[I] = New;
            ++Count;
            MinGap = kNone;
            return;
        }
        // Full: of the kMax + 1 ranges with the new one at I, the pair with the first smallest gap
        // merges. The old gap I - 1 is split in two smaller ones, so the old smallest gap competes
        // only when it is another one; the candidates are taken in index order (first wins a tie).
        if (MinGap == kNone) ScanMinGap();
        const uint32_t Old = MinGap;
        const bool OldBelow = I > 0 && Old < I - 1, OldAbove = Old >= I;
        uint32_t Pick = kNone, PickGap = kNone; // the lower of the pair, indexed among the kMax + 1
        auto Consider = [&](uint32_t K, uint32_t G) {
            if (G < PickGap)
            {
                Pick = K;
                PickGap = G;
            }
        };
        if (OldBelow) Consider(Old, Gap(Old));
        if (I > 0) Consider(I - 1, New.Lo - R[I - 1].Hi);
        if (I < Count) Consider(I, R[I].Lo - New.Hi);
        if (OldAbove) Consider(Old + 1, Gap(Old));
        if (Pick == I - 1) // into the range below: only the gap above it shrinks
        {
            R[I - 1].Hi = New.Hi;
            if (I < Count) Shrunk(I - 1);
            return;
        }
        if (Pick == I) // into the range above
        {
            R[I].Lo = New.Lo;
            if (I) Shrunk(I - 1);
            return;
        }
        if (Pick < I) // old ranges Old and Old + 1 merge below the new range
        {
            R[Pick].Hi = R[Pick + 1].Hi;
            for (uint32_t K = Pick + 1; K + 1 < I; ++K) R[K] = R[K + 1];
            R[I - 1] = New;
        }
        else // old ranges Old and Old + 1 merge above it
        {
            R[Pick].Lo = R[Pick - 1].Lo;
            for (uint32_t K = Pick - 1; K > I; --K) R[K] = R[K - 1];
            R[I] = New;
        }
        MinGap = kNone; // the smallest gap went; found again on the next overflow
    }
    uint32_t Gap(uint32_t K) const { return R[K + 1].Lo - R[K].Hi; }
    // Gap K got smaller and the others stayed: it may now be the smallest.
    void Shrunk(uint32_t K)
    {
        if (MinGap == kNone || MinGap == K) return;
        const uint32_t G = Gap(K), M = Gap(MinGap);
        if (G < M || (G == M && K < MinGap)) MinGap = K;
    }
    void ScanMinGap()
    {
        uint32_t Best = 0, BestGap = Gap(0);
        for (uint32_t K = 1; K + 1 < Count; ++K)
            if (Gap(K) < BestGap)
            {
                Best = K;
                BestGap = Gap(K);
            }
        MinGap = Best;
    }
};


// A free run of attribute records: its first record and the next entry of its list (kNone ends
// it). The entries live in Block::FreeRecs; unused ones form a list of their own (RecSpare).
struct FreeRecordRun
{
    uint32_t First, Next;
};

// The longest record run: the records of one group of 8 node slots (design docs/design/attributes.md, 2.4).
constexpr uint32_t kMaxRecordRun = 64;

struct BlockEdit
{
    uint32_t FreeNodes[9];    // by run length 1..8: first slot of a free node run
    uint32_t FreeRuns[9];     // by run length 1..8: runs in that list
    uint32_t FreeFar = kNone; // first free far pointer
    uint32_t FreeMask = 0;    // bit M set while FreeNodes[M] holds a run
    uint32_t WasteSlots = 0, WasteRecords = 0, WasteFarPtrs = 0;
    // Node slots, far pointer entries, and records: stream 0's bytes (AttrStride a record), or
    // record indices in a scene whose records have no colour or normal (edit.h, DirtyRecordUnit).
    DirtyRanges DirtyNodes, DirtyFar, DirtyAttr;
    uint32_t StreamsChanged = 0; // a uniform stream became a value per record since the last take
    uint32_t Listed = 0;      // in the scene's changed-block list
    uint32_t Epoch = 0;       // edit that last snapshotted this block
    uint32_t SnapSlots = 0;   // NextFreeSlot, far pointer and record byte counts when that edit
    uint32_t SnapFar = 0;     // first touched it (what existed before it)
    uint32_t SnapRecs = 0;
    uint32_t SnapFreeRecs = 0; // entries of Block::FreeRecs then
    // The free record runs (scenes with records; after the fields the geometry edits use).
    uint64_t RecMask = 0;     // bit L - 1 set while RecHead[L] holds a run
    uint32_t RecHead[kMaxRecordRun + 1]; // by run length 1..64: first entry (Block::FreeRecs) of its list
    uint32_t RecSpare = kNone; // first unused entry of Block::FreeRecs
    uint32_t RecFreesQueued = 0; // record runs the running engine edit frees at its commit
    // The block's record index space [0, Records) once an edit laid records out in it; kNone
    // while the block is as built (its last node's run ends the records). Every stream's size
    // says it too, except in a block whose streams are all uniform (user channels only).
    uint32_t Records = kNone;
    BlockEdit()
    {
        for (uint32_t& F : FreeNodes) F = kNone;
        for (uint32_t& F : FreeRuns) F = 0;
        for (uint32_t& F : RecHead) F = kNone;
    }
};


} // namespace sbr
