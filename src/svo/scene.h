// Internal definition of a scene: blocks of 32-bit nodes, far pointer tables and attributes.
// Only the C++ standard library is used here.
#pragma once

#include "sabre/sabre.h"
#include "svo/svo_layout.h"

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <functional>
#include <new>
#include <string>
#include <vector>

namespace sbr {

// ---- errors -------------------------------------------------------------------------------
// Records Message as this thread's last error and returns Code.
sbr_result Fail(sbr_result Code, const char* Fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
void ClearError();

// Runs Fn (returning sbr_result), mapping exceptions to result codes. Every C entry point uses it.
template <typename F>
sbr_result Guard(const char* Function, F&& Fn) noexcept
{
    try
    {
        ClearError();
        return Fn();
    }
    catch (const std::bad_alloc&)
    {
        return Fail(SBR_ERROR_OUT_OF_MEMORY, "%s: out of memory", Function);
    }
    catch (const std::exception& E)
    {
        return Fail(SBR_ERROR_INTERNAL, "%s: internal error: %s", Function, E.what());
    }
    catch (...)
    {
        return Fail(SBR_ERROR_INTERNAL, "%s: internal error", Function);
    }
}

// ---- progress -----------------------------------------------------------------------------
// A client's progress callback (sbr_progress_fn) for one long call. Only the calling thread
// reports (worker 0 of ParallelFor), so calls are serialised and, with Report skipping anything
// not past the last fraction, never decrease. A request to stop throws Cancelled, which
// ParallelFor hands back to the caller after the other workers finish their current task, and
// RunCancellable turns into SBR_ERROR_CANCELLED.
struct Cancelled
{
};

struct ProgressReporter
{
    sbr_progress_fn Fn = nullptr;
    void* UserData = nullptr;
    double Last = -1;

    // Report Fraction if it is past the last one; throws Cancelled when the client asks to stop.
    void Report(double Fraction)
    {
        if (!Fn || Fraction <= Last) return;
        Last = Fraction;
        if (Fn(Fraction, UserData)) throw Cancelled{};
    }
};

// Runs Body (which reports through P, and must leave nothing behind when Cancelled unwinds it),
// then reports 1.0, whose answer is ignored: the work is done, too late to cancel.
template <typename F>
sbr_result RunCancellable(const char* Function, ProgressReporter& P, F&& Body)
{
    try
    {
        Body();
    }
    catch (const Cancelled&)
    {
        return Fail(SBR_ERROR_CANCELLED, "%s: cancelled by the progress callback at %.3f", Function, P.Last);
    }
    if (P.Fn) P.Fn(1.0, P.UserData);
    return SBR_OK;
}

// ---- memory -------------------------------------------------------------------------------
// The scene's allocator hooks (malloc/free when the user gave none). Throws std::bad_alloc.
struct Memory
{
    sbr_allocator Hooks{};
    void* Allocate(size_t Size, size_t Align = alignof(std::max_align_t));
    void Release(void* Ptr, size_t Size) noexcept;
};

// std::allocator that routes through a Memory (stateful; containers keep a pointer to it).
template <typename T>
struct HookAllocator
{
    using value_type = T;
    Memory* Mem = nullptr;
    HookAllocator() = default;
    explicit HookAllocator(Memory* M) : Mem(M) {}
    template <typename U>
    HookAllocator(const HookAllocator<U>& O) : Mem(O.Mem) {}
    T* allocate(size_t N)
    {
        if (N > SIZE_MAX / sizeof(T)) throw std::bad_alloc();
        return static_cast<T*>(Mem->Allocate(N * sizeof(T), alignof(T)));
    }
    void deallocate(T* P, size_t N) noexcept { Mem->Release(P, N * sizeof(T)); }
    template <typename U>
    bool operator==(const HookAllocator<U>& O) const { return Mem == O.Mem; }
    template <typename U>
    bool operator!=(const HookAllocator<U>& O) const { return Mem != O.Mem; }
};

template <typename T>
using Vec = std::vector<T, HookAllocator<T>>;

// ---- node helpers (layout in svo_layout.h) ------------------------------------------------
inline uint32_t LeafMask(uint32_t N) { return N & SBR_NODE_LEAF_MASK; }
inline uint32_t OccupiedMask(uint32_t N) { return (N & SBR_NODE_OCCUPIED_MASK) >> SBR_NODE_OCCUPIED_SHIFT; }
inline uint32_t ChildPtr(uint32_t N) { return (N & SBR_NODE_CHILD_PTR_MASK) >> SBR_NODE_CHILD_PTR_SHIFT; }
inline bool IsFar(uint32_t N) { return (N & SBR_NODE_FAR_BIT) != 0; }
inline uint32_t NonLeafMask(uint32_t N) { return OccupiedMask(N) & ~LeafMask(N) & 0xFFu; }
inline uint32_t MakeNode(uint32_t Leaf, uint32_t Occupied, uint32_t Ptr, bool Far)
{
    return (Leaf & 0xFFu) | ((Occupied & 0xFFu) << SBR_NODE_OCCUPIED_SHIFT) |
           ((Ptr & SBR_NODE_MAX_CHILD_PTR) << SBR_NODE_CHILD_PTR_SHIFT) | (Far ? SBR_NODE_FAR_BIT : 0u);
}
// Population count of an 8-bit mask (all node masks are 8 bits; a table needs no POPCNT).
struct PopTable
{
    uint8_t V[256];
    constexpr PopTable() : V()
    {
        for (int I = 0; I < 256; ++I) V[I] = uint8_t((I & 1) + (I >> 1 & 1) + (I >> 2 & 1) + (I >> 3 & 1) + (I >> 4 & 1) +
                                                     (I >> 5 & 1) + (I >> 6 & 1) + (I >> 7 & 1));
    }
};
inline constexpr PopTable kPop{};
inline uint32_t PopCount(uint32_t X) { return kPop.V[X & 0xFFu]; }

struct FarPtr
{
    uint32_t BlkIndex;
    uint32_t NodeOffset;
};
static_assert(sizeof(FarPtr) == 4 * SBR_FAR_PTR_WORDS, "far pointer is two words");

constexpr uint32_t kEntriesPerBlock = SVO_ENTRIES_PER_BLOCK;

// Per-block state of dynamic edits (src/edit): runs orphaned by reallocation, kept in free lists
// for reuse (the first word of a free run links to the next run of the same size; a free far
// pointer has BlkIndex == kNone and links through NodeOffset), the waste they amount to, the
// ranges changed since the last SBR_TakeChanges, and undo bookkeeping of the running edit.
constexpr uint32_t kNone = 0xFFFFFFFFu;

// The parts of one array of a block written since the last SBR_TakeChanges: up to kMax disjoint,
// sorted, non-touching ranges [Lo, Hi). One interval per block made a brush upload everything
// between the nodes it rewrote in place and the runs it took at the end of the block (whole
// spans of blocks); a few intervals keep the upload near what the edit wrote. When a new range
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
#if defined(__GNUC__)
    __attribute__((noinline))
#endif
    void Insert(uint32_t I, const Range New)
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

struct BlockEdit
{
    uint32_t FreeNodes[9];    // by run length 1..8: first slot of a free node run
    uint32_t FreeRuns[9];     // by run length 1..8: runs in that list
    uint32_t FreeRecs[9];     // by run length 1..8: first record of a free attribute run
    uint32_t FreeFar = kNone; // first free far pointer
    uint32_t FreeMask = 0;    // bit M set while FreeNodes[M] holds a run
    uint32_t WasteSlots = 0, WasteRecords = 0, WasteFarPtrs = 0;
    DirtyRanges DirtyNodes, DirtyFar, DirtyAttr; // node slots, far pointer entries, record bytes
    uint32_t Listed = 0;      // in the scene's changed-block list
    uint32_t Epoch = 0;       // edit that last snapshotted this block
    uint32_t SnapSlots = 0;   // NextFreeSlot, far pointer and record byte counts when that edit
    uint32_t SnapFar = 0;     // first touched it (what existed before it)
    uint32_t SnapRecs = 0;
    BlockEdit()
    {
        for (uint32_t& F : FreeNodes) F = kNone;
        for (uint32_t& F : FreeRuns) F = 0;
        for (uint32_t& F : FreeRecs) F = kNone;
    }
};

// A fixed-size block of nodes (report listing 1). Blocks refer to each other by index only.
struct Block
{
    uint32_t NextFreeSlot = 0;          // stack pointer of the node slots
    bool InArena = false;               // memory owned by one of the scene's arenas
    uint32_t Entries[kEntriesPerBlock]; // the nodes
    Vec<FarPtr> FarPtrs;                // grows as needed
    Vec<uint32_t> AttrBase;             // per used slot: first attribute record (if attributes)
    Vec<uint8_t> AttrRecords;           // AttrStride bytes per record (if attributes)
    Vec<float> Weight;                  // per used slot once edited (attributes only): voxels below
    BlockEdit Edit;
    explicit Block(Memory* M) : FarPtrs(HookAllocator<FarPtr>(M)), AttrBase(HookAllocator<uint32_t>(M)),
                                AttrRecords(HookAllocator<uint8_t>(M)), Weight(HookAllocator<float>(M)) {}
};
struct EditState; // src/edit: undo log, change list, options (created by the first edit)
void DestroyEditState(sbr_svo& S) noexcept;

// SBR_CreateSceneFromVoxels with optional coarse cells (not inside a Guard: the caller's).
// Levels null: Desc lists voxels. Otherwise Levels[i] is the level (min(MaxDepth, 4)..MaxDepth) of
// entry i's cell, whose Morton code is that of its first voxel; the cells are sorted and
// disjoint (Desc->Sorted must be set) and each stands for all its voxels, with entry i's
// attributes (a coarse leaf; uniform siblings merge further up).
sbr_result CreateSceneFromCells(const char* Function, const sbr_voxel_list_desc* Desc, const uint8_t* Levels,
                                sbr_svo** OutScene);

// The same, streamed: the entries come task by task (boxes at TaskLevel >= 1, TaskCodes[i] = the
// Morton code of task i's first voxel, increasing), each produced by Produce(i, Worker, Span) on
// one of Desc->Threads workers into storage that stays valid until that worker's next call; a
// span holds task i's entries, sorted (possibly none; one cell at TaskLevel: the whole box).
// Desc gives the scene (depth, transform, allocator, Threads) and Progress (the tasks take the
// fraction to 0.9); its Codes, Count, Colours and Normals are not read (the source's
// Colours/Normals say which attributes the spans carry).
// Exceptions from Produce propagate (after the workers stop).
struct CellSpan
{
    const uint64_t* Codes;
    const uint32_t* Colours;
    const uint32_t* Normals;
    const uint8_t* Levels;
    size_t Count;
};
struct CellSource
{
    size_t Tasks = 0;
    uint32_t TaskLevel = 0;
    const uint64_t* TaskCodes = nullptr;
    bool Colours = false, Normals = false;
    std::function<void(size_t Task, uint32_t Worker, CellSpan& Out)> Produce;
};
sbr_result CreateSceneFromCellSource(const char* Function, const sbr_voxel_list_desc* Desc, const CellSource& Src,
                                     sbr_svo** OutScene);
bool ValidateEdits(const sbr_svo& S, char* Problem, size_t ProblemSize);
size_t EditStateBytes(const sbr_svo& S) noexcept;

// Where a node lives.
struct NodeRef
{
    uint32_t Blk;
    uint32_t Slot;
};

} // namespace sbr

// The scene (opaque to users).
struct sbr_svo
{
    sbr::Memory Mem;
    uint32_t MaxDepth = 0;
    int32_t ScaleExponent = 0;
    sbr_dvec3 Origin{0, 0, 0};
    double VoxelSize = 1.0;
    bool HasColour = false;
    bool HasNormal = false;
    uint32_t AttrStride = 0;    // bytes per attribute record (0: no attributes)
    uint32_t ColourOffset = 0;  // byte offset of the colour channel in a record
    uint32_t NormalOffset = 0;  // byte offset of the normal channel in a record
    sbr::NodeRef Root{0, 0};
    uint32_t RootAttr[2] = {0, 0}; // colour and normal of the whole scene (LOD at the root)
    sbr::Vec<sbr::Block*> Blocks;
    struct Arena
    {
        void* Ptr;
        size_t Bytes;
    };
    sbr::Vec<Arena> Arenas; // blocks allocated together (a bulk build), freed with the scene
    sbr::EditState* Edit = nullptr; // dynamic edit state (src/edit), null until the first edit

    explicit sbr_svo(const sbr_allocator& A)
        : Blocks(sbr::HookAllocator<sbr::Block*>(&Mem)), Arenas(sbr::HookAllocator<Arena>(&Mem))
    {
        Mem.Hooks = A;
    }
    ~sbr_svo();
    sbr_svo(const sbr_svo&) = delete;
    sbr_svo& operator=(const sbr_svo&) = delete;

    uint32_t Node(sbr::NodeRef R) const { return Blocks[R.Blk]->Entries[R.Slot]; }
    // Location of the first stored child of the node at R.
    sbr::NodeRef FirstChild(sbr::NodeRef R) const { return FirstChildOf(R, Node(R)); }
    // The same, given the node's word N (read already).
    sbr::NodeRef FirstChildOf(sbr::NodeRef R, uint32_t N) const
    {
        if (!sbr::IsFar(N)) return {R.Blk, sbr::ChildPtr(N)};
        const sbr::FarPtr& F = Blocks[R.Blk]->FarPtrs[sbr::ChildPtr(N)];
        return {F.BlkIndex, F.NodeOffset};
    }
    // Location of the stored child in octant Oct (must be occupied and not a leaf).
    sbr::NodeRef Child(sbr::NodeRef R, uint32_t Oct) const
    {
        sbr::NodeRef C = FirstChild(R);
        C.Slot += sbr::PopCount(sbr::NonLeafMask(Node(R)) & ((1u << Oct) - 1u));
        return C;
    }
    // Attribute record of (node, octant) (octant must be occupied), or null without attributes.
    const uint8_t* Attr(sbr::NodeRef R, uint32_t Oct) const
    {
        if (!AttrStride) return nullptr;
        const sbr::Block* B = Blocks[R.Blk];
        uint32_t Rank = sbr::PopCount(sbr::OccupiedMask(B->Entries[R.Slot]) & ((1u << Oct) - 1u));
        return B->AttrRecords.data() + size_t(B->AttrBase[R.Slot] + Rank) * AttrStride;
    }
    // Allocates a new empty block and returns its index.
    uint32_t NewBlock();
    // Appends Count new empty blocks in one allocation (fewer page faults for bulk builds).
    void NewBlocks(size_t Count);
};

namespace sbr {
// Colour (RGBA8) and normal of (node, octant); zero for channels the scene lacks.
void ReadAttr(const sbr_svo& S, NodeRef R, uint32_t Oct, uint32_t& Colour, sbrv3& Normal);
} // namespace sbr

namespace sbr {
// Parameters every new scene needs, however it is built.
struct SceneParams
{
    uint32_t MaxDepth;
    int32_t ScaleExponent;
    sbr_dvec3 Origin;
    double VoxelSize; // 0: 2^(ScaleExponent - MaxDepth)
    sbr_allocator Allocator;
    bool HasColour, HasNormal;
};
// SBR_OK, or a failure naming Function and the bad parameter.
sbr_result CheckSceneParams(const char* Function, const SceneParams& P);
// A scene with no blocks yet (throws std::bad_alloc).
sbr_svo* NewScene(const SceneParams& P);
// Threads option: 0 means all hardware threads.
uint32_t ThreadCount(uint32_t Requested);

// Destroys a scene under construction unless released.
struct SceneOwner
{
    sbr_svo* S;
    explicit SceneOwner(sbr_svo* Scene) : S(Scene) {}
    ~SceneOwner() { if (S) SBR_DestroyScene(S); }
    SceneOwner(const SceneOwner&) = delete;
    SceneOwner& operator=(const SceneOwner&) = delete;
    sbr_svo* Release() { sbr_svo* R = S; S = nullptr; return R; }
};
} // namespace sbr

namespace sbr {
// The attribute of an interior octant from its children's sums (W voxels; C and N are sums of
// W * colour and W * normal): count-weighted mean colour, normalised mean normal. Opposite normals
// that cancel (a thin wall seen from both sides) fall back to the axis of largest magnitude, or
// +Y, so the record always holds a unit normal. Used by construction and by edits alike.
void SummariseAttributes(double W, const double C[3], const double N[3], bool HasColour, bool HasNormal,
                         uint32_t& Colour, uint32_t& Normal);
} // namespace sbr
