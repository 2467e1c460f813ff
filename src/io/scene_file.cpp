// Scene files (docs/FORMAT.md): the tree re-packed in the canonical block layout of a fresh
// build, written in one sequential pass with a checksum per section, and read back in one pass
// straight into the blocks (one arena, no per-node allocation), checked before it is trusted.
#include "core/error.h"
#include "io/io_internal.h"
#include "core/parallel.h"

#define XXH_INLINE_ALL
#include <xxhash.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

namespace sbr {
namespace {

using namespace io;

constexpr uint8_t kMagic[8] = {0x89, 'S', 'B', 'R', '\r', '\n', 0x1A, '\n'};
constexpr uint32_t kVersion = SBR_SCENE_FILE_VERSION;
constexpr uint32_t kHeaderBytes = 256;
constexpr uint32_t kSectionCount = 5;
enum Section { kSecBlocks, kSecNodes, kSecFar, kSecAttrBase, kSecRecords };
const char* const kSectionNames[kSectionCount] = {"block table", "nodes", "far pointers", "attribute offsets",
                                                  "attribute records"};
constexpr uint32_t kBlockEntryBytes = 16;
constexpr uint32_t kFlagColour = 1, kFlagNormal = 2;
constexpr uint32_t kNoChild = 0xFFFFFFFFu;

struct Header
{
    uint32_t Version = kVersion, HeaderBytes = kHeaderBytes, EntriesPerBlock = kEntriesPerBlock, MaxDepth = 0;
    int32_t ScaleExponent = 0;
    uint32_t Flags = 0;
    double Origin[3] = {0, 0, 0};
    double VoxelSize = 0;
    uint32_t AttrStride = 0, BlockCount = 0, RootBlock = 0, RootSlot = 0, RootAttr[2] = {0, 0};
    uint64_t Nodes = 0, FarPtrs = 0, Records = 0, FileBytes = 0;
    uint32_t SectionCount = kSectionCount;
    struct Sec
    {
        uint64_t Offset, Bytes, Hash;
    } Secs[kSectionCount] = {};

    // Section offsets and sizes implied by the counts (sections follow the header, in order).
    void Layout()
    {
        uint64_t Bytes[kSectionCount] = {uint64_t(BlockCount) * kBlockEntryBytes, Nodes * 4, FarPtrs * 8,
                                         AttrStride ? Nodes * 4 : 0, Records * AttrStride};
        uint64_t Off = kHeaderBytes;
        for (uint32_t I = 0; I < kSectionCount; ++I)
        {
            Secs[I].Offset = Off;
            Secs[I].Bytes = Bytes[I];
            Off += Bytes[I];
        }
        FileBytes = Off;
    }
};

void Encode(const Header& H, uint8_t* P)
{
    std::memset(P, 0, kHeaderBytes);
    std::memcpy(P, kMagic, 8);
    Put32(P + 8, H.Version);
    Put32(P + 12, H.HeaderBytes);
    Put32(P + 16, H.EntriesPerBlock);
    Put32(P + 20, H.MaxDepth);
    Put32(P + 24, uint32_t(H.ScaleExponent));
    Put32(P + 28, H.Flags);
    for (int I = 0; I < 3; ++I) PutF64(P + 32 + 8 * I, H.Origin[I]);
    PutF64(P + 56, H.VoxelSize);
    Put32(P + 64, H.AttrStride);
    Put32(P + 68, H.BlockCount);
    Put32(P + 72, H.RootBlock);
    Put32(P + 76, H.RootSlot);
    Put32(P + 80, H.RootAttr[0]);
    Put32(P + 84, H.RootAttr[1]);
    Put64(P + 88, H.Nodes);
    Put64(P + 96, H.FarPtrs);
    Put64(P + 104, H.Records);
    Put64(P + 112, H.FileBytes);
    Put32(P + 120, H.SectionCount);
    for (uint32_t I = 0; I < kSectionCount; ++I)
    {
        Put64(P + 128 + 24 * I, H.Secs[I].Offset);
        Put64(P + 136 + 24 * I, H.Secs[I].Bytes);
        Put64(P + 144 + 24 * I, H.Secs[I].Hash);
    }
    Put64(P + 248, XXH3_64bits(P, 248));
}

void Decode(const uint8_t* P, Header& H)
{
    H.Version = Get32(P + 8);
    H.HeaderBytes = Get32(P + 12);
    H.EntriesPerBlock = Get32(P + 16);
    H.MaxDepth = Get32(P + 20);
    H.ScaleExponent = int32_t(Get32(P + 24));
    H.Flags = Get32(P + 28);
    for (int I = 0; I < 3; ++I) H.Origin[I] = GetF64(P + 32 + 8 * I);
    H.VoxelSize = GetF64(P + 56);
    H.AttrStride = Get32(P + 64);
    H.BlockCount = Get32(P + 68);
    H.RootBlock = Get32(P + 72);
    H.RootSlot = Get32(P + 76);
    H.RootAttr[0] = Get32(P + 80);
    H.RootAttr[1] = Get32(P + 84);
    H.Nodes = Get64(P + 88);
    H.FarPtrs = Get64(P + 96);
    H.Records = Get64(P + 104);
    H.FileBytes = Get64(P + 112);
    H.SectionCount = Get32(P + 120);
    for (uint32_t I = 0; I < kSectionCount; ++I)
    {
        H.Secs[I].Offset = Get64(P + 128 + 24 * I);
        H.Secs[I].Bytes = Get64(P + 136 + 24 * I);
        H.Secs[I].Hash = Get64(P + 144 + 24 * I);
    }
}

// Checks a header (magic, version, checksum, every field and the sizes against the file size).
// Bytes is what the source holds: at least kHeaderBytes or the whole (shorter) file.
sbr_result CheckHeader(const char* Fn, const char* Name, const uint8_t* P, size_t Avail, uint64_t FileSize, Header& H)
{
    auto Corrupt = [&](const char* Why) { return Fail(SBR_ERROR_CORRUPT, "%s: %s: %s", Fn, Name, Why); };
    if (FileSize == 0) return Corrupt("the file is empty");
    if (Avail < 8 || std::memcmp(P, kMagic, 8) != 0) return Corrupt("not a Sabre scene file (wrong magic number)");
    if (Avail < 16) return Corrupt("truncated header");
    uint32_t Version = Get32(P + 8);
    if (Version == 0) return Corrupt("format version 0 is invalid");
    if (Version > kVersion)
        return Fail(SBR_ERROR_UNSUPPORTED,
                    "%s: %s: format version %u is newer than this library reads (%u): use a newer Sabre", Fn, Name,
                    Version, kVersion);
    if (Get32(P + 12) != kHeaderBytes) return Corrupt("wrong header size");
    if (Avail < kHeaderBytes) return Corrupt("truncated header");
    if (Get64(P + 248) != XXH3_64bits(P, 248)) return Corrupt("header checksum mismatch");
    Decode(P, H);
    if (H.EntriesPerBlock != kEntriesPerBlock)
        return Fail(SBR_ERROR_UNSUPPORTED,
                    "%s: %s: written with %u nodes per block; this library was built with %u (SABRE_ENTRIES_PER_BLOCK)",
                    Fn, Name, H.EntriesPerBlock, kEntriesPerBlock);
    if (H.MaxDepth < 1 || H.MaxDepth > SBR_MAX_DEPTH) return Corrupt("depth out of range");
    if (H.ScaleExponent < SBR_MIN_SCALE_EXPONENT || H.ScaleExponent > SBR_MAX_SCALE_EXPONENT)
        return Corrupt("scale exponent out of range");
    if (H.Flags & ~(kFlagColour | kFlagNormal)) return Corrupt("unknown flags");
    for (double O : H.Origin)
        if (!std::isfinite(O)) return Corrupt("origin is not finite");
    if (!(H.VoxelSize > 0) || !std::isfinite(H.VoxelSize)) return Corrupt("voxel size is not finite and positive");
    uint32_t Stride = 4 * (uint32_t((H.Flags & kFlagColour) != 0) + uint32_t((H.Flags & kFlagNormal) != 0));
    if (H.AttrStride != Stride) return Corrupt("attribute record size does not match the attributes");
    if (H.SectionCount != kSectionCount) return Corrupt("wrong section count");
    if (H.BlockCount == 0) return Corrupt("no blocks");
    if (H.RootBlock >= H.BlockCount) return Corrupt("root block out of range");
    // Every count is bounded by the file size before any arithmetic can overflow.
    if (H.Nodes > FileSize || H.FarPtrs > FileSize || H.Records > FileSize) return Corrupt("counts exceed the file size");
    if (H.Nodes < H.BlockCount || H.Nodes > uint64_t(H.BlockCount) * kEntriesPerBlock)
        return Corrupt("node count does not fit the blocks");
    if (H.FarPtrs > H.Nodes) return Corrupt("more far pointers than nodes");
    if (H.Records > 8 * H.Nodes || (H.AttrStride == 0 && H.Records != 0)) return Corrupt("wrong attribute record count");
    Header L = H;
    L.Layout();
    for (uint32_t I = 0; I < kSectionCount; ++I)
        if (L.Secs[I].Offset != H.Secs[I].Offset || L.Secs[I].Bytes != H.Secs[I].Bytes)
            return Fail(SBR_ERROR_CORRUPT, "%s: %s: %s section has the wrong offset or size", Fn, Name,
                        kSectionNames[I]);
    if (L.FileBytes != H.FileBytes) return Corrupt("recorded file size does not match the sections");
    if (H.FileBytes != FileSize)
    {
        char Why[128];
        std::snprintf(Why, sizeof Why, "file is %llu bytes, its header says %llu (%s)", (unsigned long long)FileSize,
                      (unsigned long long)H.FileBytes, FileSize < H.FileBytes ? "truncated" : "trailing data");
        return Corrupt(Why);
    }
    return SBR_OK;
}


// The canonical layout, checked without a tree walk: blocks full but the last, the root the last
// node, far pointers used once each in order, attribute runs back to back with no record left
// over, and every sibling array stored before its parent (in block order) with exactly one parent.
// Then the parent chains strictly increase, so the stored nodes form one tree under the root.
//
// (1) Per block, on Threads threads, from the block's last node down: the local rules, every
// child pointer in range and below its parent, and each parent writes its child count at its
// children's first node (Claim: relaxed atomic byte stores, as two parents may name one node).
// Levels are followed inside the block: a node with no parent in its block is an entry (its
// parent, if any, is in a later block), and each entry records the deepest local level of a node
// with non-leaf children below it and the child arrays it reaches in earlier blocks. (2) Per
// block, in parallel: the claims tile the block's nodes (the root excepted) from its first slot.
// As the child counts sum to Nodes - 1, this proves every non-root node has exactly one parent:
// the tiling's starts are distinct and each holds one parent's count, so their sum reaches the
// total only if every parent owns a start of its own. (3) Sequentially over the entries only
// (the far pointers, a few per block): their levels from the root down, and the depth rule (no
// node at the deepest level has non-leaf children).
bool CheckCanonical(const sbr_svo& S, char* Why, size_t WhySize, uint32_t Threads)
{
    auto Bad = [&](const char* Fmt, uint32_t A, uint32_t B) {
        std::snprintf(Why, WhySize, Fmt, A, B);
        return false;
    };
    const uint32_t Count = uint32_t(S.Blocks.size());
    if (!Count) return Bad("no blocks%c%c", ' ', ' ');
    std::vector<uint64_t> Off(Count + 1, 0);
    for (uint32_t Bi = 0; Bi < Count; ++Bi)
    {
        const Block& B = *S.Blocks[Bi];
        if (B.NextFreeSlot == 0 || B.NextFreeSlot > kEntriesPerBlock) return Bad("block %u: node count out of range%c", Bi, ' ');
        if (Bi + 1 < Count && B.NextFreeSlot + 8 <= kEntriesPerBlock) return Bad("block %u is not full%c", Bi, ' ');
        if (S.AttrStride && B.AttrBase.size() != B.NextFreeSlot) return Bad("block %u: attribute offsets missing%c", Bi, ' ');
        Off[Bi + 1] = Off[Bi] + B.NextFreeSlot;
    }
    const uint64_t Nodes = Off[Count];
    if (S.Root.Blk != Count - 1 || S.Root.Slot + 1 != S.Blocks[Count - 1]->NextFreeSlot)
        return Bad("the root %u:%u is not the last node", S.Root.Blk, S.Root.Slot);

    struct Entry
    {
        uint64_t G;          // global node index
        int32_t MaxNonLeaf;  // deepest level, relative to the entry, of a node with non-leaf children (-1: none)
        int32_t Level;       // in the tree (-1: not yet known)
    };
    struct Edge
    {
        uint32_t Entry, Depth; // the parent: its entry in this block and its level below that entry
        uint32_t Blk, Count;   // the children: their block and number
        uint64_t Child;        // global index of the first
    };
    struct BlockOut
    {
        std::string Problem;  // the block's first problem (empty: none): messages do not depend on threads
        uint64_t Kids = 0;    // children claimed by the block's nodes
        std::vector<Entry> Entries; // in decreasing node order
        std::vector<Edge> Edges;
    };
    std::vector<BlockOut> Out(Count);
    std::vector<uint8_t> Claim(size_t(Nodes), 0);
    if (!Threads) Threads = ThreadCount(0);
    // A thread per 256 Ki nodes at most (about a millisecond of work): one for small scenes.
    Threads = uint32_t(std::min<uint64_t>({Threads, Count, std::max<uint64_t>(1, Nodes >> 18)}));
    // Per worker: each slot's entry (index into the block's Entries) and level below it, and each
    // entry's deepest level with non-leaf children; as long as the fullest block.
    uint32_t MaxUsed = 0;
    for (const Block* B : S.Blocks) MaxUsed = std::max(MaxUsed, B->NextFreeSlot);
    std::vector<std::vector<uint32_t>> EntOf(Threads, std::vector<uint32_t>(MaxUsed));
    std::vector<std::vector<uint8_t>> DepthOf(Threads, std::vector<uint8_t>(MaxUsed));
    std::vector<std::vector<int32_t>> MaxOf(Threads, std::vector<int32_t>(MaxUsed));
    auto Note = [&](uint32_t Bi, const char* Fmt, uint32_t A, uint32_t B) {
        char M[160];
        std::snprintf(M, sizeof M, Fmt, A, B);
        Out[Bi].Problem = M;
    };
    ParallelFor(Count, Threads, [&](size_t Index, uint32_t W) {
        const uint32_t Bi = uint32_t(Index);
        const Block& B = *S.Blocks[Bi];
        BlockOut& O = Out[Bi];
        const uint64_t G0 = Off[Bi];
        const uint32_t Used = B.NextFreeSlot, RootSlot = Bi + 1 == Count ? Used - 1 : kNoChild;
        uint32_t* Ent = EntOf[W].data();
        uint8_t* Dep = DepthOf[W].data();
        int32_t* Max = MaxOf[W].data(); // per entry: Entry::MaxNonLeaf
        std::fill(Ent, Ent + Used, kNoChild);
        uint32_t Far = uint32_t(B.FarPtrs.size());
        if (S.AttrStride ? B.AttrRecords.size() % S.AttrStride != 0 : !B.AttrRecords.empty())
            return Note(Bi, "block %u: unused attribute records%c", Bi, ' ');
        uint64_t Base = S.AttrStride ? B.AttrRecords.size() / S.AttrStride : 0; // records before node K, plus its own
        uint64_t Kids = 0; // (not O.Kids: other threads write the neighbouring BlockOut)
        for (uint32_t K = Used; K-- > 0;)
        {
            const uint32_t N = B.Entries[K], Occ = OccupiedMask(N), Leaf = LeafMask(N), NonLeaf = Occ & ~Leaf & 0xFFu;
            if (Leaf & ~Occ) return Note(Bi, "node %u:%u has leaf bits outside its occupied mask", Bi, K);
            if (Occ == 0 && K != RootSlot) return Note(Bi, "stored node %u:%u is empty", Bi, K);
            if (S.AttrStride)
            {
                const uint32_t P = PopCount(Occ);
                if (Base < P || B.AttrBase[K] != Base - P)
                    return Note(Bi, "block %u slot %u: attribute offsets out of order", Bi, K);
                Base -= P;
            }
            uint32_t MyEnt = Ent[K], MyDep = Dep[K];
            if (MyEnt == kNoChild) // no parent in this block
            {
                MyEnt = uint32_t(O.Entries.size());
                MyDep = 0;
                O.Entries.push_back(Entry{G0 + K, -1, K == RootSlot ? 0 : -1});
                Max[MyEnt] = -1;
            }
            if (!NonLeaf) continue;
            Max[MyEnt] = std::max<int32_t>(Max[MyEnt], int32_t(MyDep));
            NodeRef C{Bi, ChildPtr(N)};
            if (IsFar(N))
            {
                if (Far == 0 || C.Slot != Far - 1) return Note(Bi, "block %u slot %u: far pointers out of order", Bi, K);
                const FarPtr& F = B.FarPtrs[--Far];
                C = NodeRef{F.BlkIndex, F.NodeOffset};
            }
            const uint32_t Cnt = PopCount(NonLeaf);
            if (C.Blk >= Count || uint64_t(C.Slot) + Cnt > S.Blocks[C.Blk]->NextFreeSlot)
                return Note(Bi, "node %u:%u points outside the blocks", Bi, K);
            const uint64_t CG = Off[C.Blk] + C.Slot;
            if (CG + Cnt > G0 + K) return Note(Bi, "node %u:%u is stored before its children", Bi, K);
            __atomic_store_n(&Claim[size_t(CG)], uint8_t(Cnt), __ATOMIC_RELAXED);
            Kids += Cnt;
            if (C.Blk == Bi) // below K, so visited later in this loop
            {
                const uint8_t D = uint8_t(std::min<uint32_t>(MyDep + 1u, 255u));
                for (uint32_t I = 0; I < Cnt; ++I)
                {
                    Ent[C.Slot + I] = MyEnt;
                    Dep[C.Slot + I] = D;
                }
            }
            else
                O.Edges.push_back(Edge{MyEnt, MyDep, C.Blk, Cnt, CG});
        }
        if (Far != 0) return Note(Bi, "block %u: unused far pointers%c", Bi, ' ');
        if (Base != 0) return Note(Bi, "block %u: unused attribute records%c", Bi, ' ');
        for (size_t I = 0; I < O.Entries.size(); ++I) O.Entries[I].MaxNonLeaf = Max[I];
        O.Kids = Kids;
    });
    auto FirstProblem = [&]() {
        for (const BlockOut& O : Out)
            if (!O.Problem.empty()) return std::snprintf(Why, WhySize, "%s", O.Problem.c_str()), true;
        return false;
    };
    if (FirstProblem()) return false;
    uint64_t SumKids = 0;
    for (const BlockOut& O : Out) SumKids += O.Kids;
    if (SumKids != Nodes - 1)
        return Bad("the child counts add up to %u for %u nodes below the root (shared or missing children)",
                   uint32_t(std::min<uint64_t>(SumKids, UINT32_MAX)), uint32_t(Nodes - 1));
    ParallelFor(Count, Threads, [&](size_t Index, uint32_t) {
        const uint32_t Bi = uint32_t(Index);
        const uint32_t End = S.Blocks[Bi]->NextFreeSlot - (Bi + 1 == Count ? 1 : 0);
        const uint8_t* C = Claim.data() + Off[Bi];
        for (uint32_t K = 0; K < End; K += C[K])
            if (!C[K]) return Note(Bi, "node %u:%u is not reachable from the root (or shares a parent's children)", Bi, K);
    });
    if (FirstProblem()) return false;

    // Levels of the entries, from the root down (every edge leads to an earlier block).
    const int32_t Deepest = int32_t(S.MaxDepth) - 1; // nodes at this level hold only leaves
    for (uint32_t Bi = Count; Bi-- > 0;)
    {
        BlockOut& O = Out[Bi];
        for (const Entry& E : O.Entries)
        {
            const uint32_t Slot = uint32_t(E.G - Off[Bi]);
            if (E.Level < 0) return Bad("node %u:%u is not reachable from the root", Bi, Slot);
            if (E.MaxNonLeaf >= 0 && E.Level + E.MaxNonLeaf >= Deepest)
                return Bad("a node at the deepest level has non-leaf children (below node %u:%u)", Bi, Slot);
        }
        for (const Edge& D : O.Edges)
        {
            const int32_t Level = O.Entries[D.Entry].Level + int32_t(D.Depth) + 1;
            std::vector<Entry>& T = Out[D.Blk].Entries;
            for (uint64_t G = D.Child; G < D.Child + D.Count; ++G)
            {
                auto It = std::lower_bound(T.begin(), T.end(), G, [](const Entry& E, uint64_t V) { return E.G > V; });
                if (It == T.end() || It->G != G) return Bad("node %u:%u has two parents", D.Blk, uint32_t(G - Off[D.Blk]));
                It->Level = Level;
            }
        }
    }
    return true;
}

// ---- saving -------------------------------------------------------------------------------
struct Sink
{
    virtual ~Sink() = default;
    virtual sbr_result Write(const void* Data, size_t Bytes) = 0;
    virtual sbr_result WriteAt(uint64_t Offset, const void* Data, size_t Bytes) = 0;
};

struct FileSink final : Sink
{
    AtomicFile F;
    sbr_result Write(const void* D, size_t B) override { return F.Write(D, B); }
    sbr_result WriteAt(uint64_t O, const void* D, size_t B) override { return F.WriteAt(O, D, B); }
};

struct MemorySink final : Sink
{
    uint8_t* Buf;
    size_t Cap, Pos = 0;
    MemorySink(void* B, size_t C) : Buf(static_cast<uint8_t*>(B)), Cap(C) {}
    sbr_result Write(const void* D, size_t B) override
    {
        sbr_result R = WriteAt(Pos, D, B);
        Pos += B;
        return R;
    }
    sbr_result WriteAt(uint64_t O, const void* D, size_t B) override
    {
        if (O > Cap || B > Cap - O) return Fail(SBR_ERROR_INTERNAL, "scene image larger than planned");
        std::memcpy(Buf + O, D, B);
        return SBR_OK;
    }
};

// Stages 32-bit little-endian words of one section, hashing them on the way to the sink.
class SectionWriter
{
public:
    explicit SectionWriter(Sink& S) : S_(S) { XXH3_64bits_reset(&State_); }
    sbr_result Put(uint32_t W)
    {
        Buf_[N_++] = W;
        return N_ == kWords ? Flush() : SBR_OK;
    }
    sbr_result PutWords(const uint32_t* W, size_t Count)
    {
        while (Count)
        {
            size_t K = std::min(Count, kWords - N_);
            std::memcpy(Buf_ + N_, W, K * 4);
            N_ += K;
            W += K;
            Count -= K;
            if (N_ == kWords)
                if (sbr_result R = Flush()) return R;
        }
        return SBR_OK;
    }
    sbr_result Finish(uint64_t& Hash)
    {
        if (sbr_result R = Flush()) return R;
        Hash = XXH3_64bits_digest(&State_);
        return SBR_OK;
    }

private:
    sbr_result Flush()
    {
        SwapWords(Buf_, N_);
        XXH3_64bits_update(&State_, Buf_, N_ * 4);
        sbr_result R = S_.Write(Buf_, N_ * 4);
        N_ = 0;
        return R;
    }
    static constexpr size_t kWords = 16384;
    Sink& S_;
    XXH3_state_t State_;
    uint32_t Buf_[kWords];
    size_t N_ = 0;
};

// The canonical layout of a scene: sibling arrays in post-order (children's subtrees first, the
// root last), packed greedily into blocks, a sibling array never straddling two blocks: what a
// fresh build of the same tree produces, without the slots, far pointers and records that edits
// orphaned.
struct Plan
{
    struct Node
    {
        NodeRef Old;        // where it lives in the scene
        uint32_t ChildBlk;  // new place of its first stored child (kNoChild: no stored children)
        uint32_t ChildSlot;
    };
    struct BlockCounts
    {
        uint32_t Nodes = 0, Far = 0, Records = 0;
    };
    const sbr_svo& S;
    std::vector<Node> Order;
    std::vector<BlockCounts> Blocks;
    uint32_t Fill = kEntriesPerBlock;

    explicit Plan(const sbr_svo& Scene) : S(Scene) {}

    // Emits the sibling array of Count nodes at First (after their subtrees); returns its new place.
    NodeRef Emit(NodeRef First, uint32_t Count)
    {
        NodeRef Child[8];
        for (uint32_t K = 0; K < Count; ++K)
        {
            NodeRef R{First.Blk, First.Slot + K};
            uint32_t N = S.Node(R);
            Child[K] = NonLeafMask(N) ? Emit(S.FirstChild(R), PopCount(NonLeafMask(N))) : NodeRef{kNoChild, 0};
        }
        if (Fill + Count > kEntriesPerBlock)
        {
            Blocks.emplace_back();
            Fill = 0;
        }
        uint32_t Blk = uint32_t(Blocks.size() - 1);
        NodeRef Start{Blk, Fill};
        BlockCounts& C = Blocks.back();
        for (uint32_t K = 0; K < Count; ++K)
        {
            NodeRef R{First.Blk, First.Slot + K};
            Order.push_back(Node{R, Child[K].Blk, Child[K].Slot});
            C.Far += Child[K].Blk != kNoChild && Child[K].Blk != Blk;
            C.Records += PopCount(OccupiedMask(S.Node(R)));
        }
        C.Nodes += Count;
        Fill += Count;
        return Start;
    }
};

sbr_result WriteScene(const char* Fn, const sbr_svo& S, const Plan& P, const Header& H0, Sink& Out)
{
    Header H = H0;
    uint8_t Head[kHeaderBytes];
    Encode(H, Head); // placeholder; rewritten with the section checksums at the end
    if (sbr_result R = Out.Write(Head, kHeaderBytes)) return R;
    (void)Fn;
    // Block table.
    {
        SectionWriter W(Out);
        for (const Plan::BlockCounts& C : P.Blocks)
        {
            for (uint32_t V : {C.Nodes, C.Far, S.AttrStride ? C.Records : 0u, 0u})
                if (sbr_result R = W.Put(V)) return R;
        }
        if (sbr_result R = W.Finish(H.Secs[kSecBlocks].Hash)) return R;
    }
    // Nodes, then far pointers: near pointers where the children share the block.
    for (int Pass = 0; Pass < 2; ++Pass)
    {
        SectionWriter W(Out);
        size_t G = 0;
        for (uint32_t B = 0; B < P.Blocks.size(); ++B)
        {
            uint32_t Far = 0;
            for (uint32_t K = 0; K < P.Blocks[B].Nodes; ++K, ++G)
            {
                const Plan::Node& N = P.Order[G];
                uint32_t Word = S.Node(N.Old);
                uint32_t Out32;
                if (N.ChildBlk == kNoChild) Out32 = MakeNode(LeafMask(Word), OccupiedMask(Word), 0, false);
                else if (N.ChildBlk == B) Out32 = MakeNode(LeafMask(Word), OccupiedMask(Word), N.ChildSlot, false);
                else
                {
                    if (Pass == 1)
                    {
                        if (sbr_result R = W.Put(N.ChildBlk)) return R;
                        if (sbr_result R = W.Put(N.ChildSlot)) return R;
                    }
                    Out32 = MakeNode(LeafMask(Word), OccupiedMask(Word), Far++, true);
                }
                if (Pass == 0)
                    if (sbr_result R = W.Put(Out32)) return R;
            }
        }
        if (sbr_result R = W.Finish(H.Secs[Pass == 0 ? kSecNodes : kSecFar].Hash)) return R;
    }
    // Attribute offsets and records.
    if (S.AttrStride)
    {
        SectionWriter W(Out);
        size_t G = 0;
        for (const Plan::BlockCounts& C : P.Blocks)
        {
            uint32_t Base = 0;
            for (uint32_t K = 0; K < C.Nodes; ++K, ++G)
            {
                if (sbr_result R = W.Put(Base)) return R;
                Base += PopCount(OccupiedMask(S.Node(P.Order[G].Old)));
            }
        }
        if (sbr_result R = W.Finish(H.Secs[kSecAttrBase].Hash)) return R;
        SectionWriter RW(Out);
        const uint32_t Words = S.AttrStride / 4;
        for (const Plan::Node& N : P.Order)
        {
            const Block* B = S.Blocks[N.Old.Blk];
            uint32_t Cnt = PopCount(OccupiedMask(B->Entries[N.Old.Slot]));
            if (!Cnt) continue;
            const uint8_t* Rec = B->AttrRecords.data() + size_t(B->AttrBase[N.Old.Slot]) * S.AttrStride;
            uint32_t Tmp[8 * 2];
            std::memcpy(Tmp, Rec, size_t(Cnt) * S.AttrStride);
            if (sbr_result R = RW.PutWords(Tmp, size_t(Cnt) * Words)) return R;
        }
        if (sbr_result R = RW.Finish(H.Secs[kSecRecords].Hash)) return R;
    }
    else
    {
        H.Secs[kSecAttrBase].Hash = XXH3_64bits(nullptr, 0);
        H.Secs[kSecRecords].Hash = XXH3_64bits(nullptr, 0);
    }
    Encode(H, Head);
    return Out.WriteAt(0, Head, kHeaderBytes);
}


// A scene already in the canonical layout (a fresh build, a loaded file) is written block by block.
sbr_result WriteDirect(const sbr_svo& S, const Header& H0, Sink& Out)
{
    Header H = H0;
    uint8_t Head[kHeaderBytes];
    Encode(H, Head);
    if (sbr_result R = Out.Write(Head, kHeaderBytes)) return R;
    {
        SectionWriter W(Out);
        for (const Block* B : S.Blocks)
            for (uint32_t V : {B->NextFreeSlot, uint32_t(B->FarPtrs.size()),
                               S.AttrStride ? uint32_t(B->AttrRecords.size() / S.AttrStride) : 0u, 0u})
                if (sbr_result R = W.Put(V)) return R;
        if (sbr_result R = W.Finish(H.Secs[kSecBlocks].Hash)) return R;
    }
    for (int Sec : {kSecNodes, kSecFar, kSecAttrBase, kSecRecords})
    {
        SectionWriter W(Out);
        for (const Block* B : S.Blocks)
        {
            sbr_result R = SBR_OK;
            if (Sec == kSecNodes) R = W.PutWords(B->Entries, B->NextFreeSlot);
            else if (Sec == kSecFar) R = W.PutWords(reinterpret_cast<const uint32_t*>(B->FarPtrs.data()), 2 * B->FarPtrs.size());
            else if (Sec == kSecAttrBase) R = W.PutWords(B->AttrBase.data(), B->AttrBase.size());
            else R = W.PutWords(reinterpret_cast<const uint32_t*>(B->AttrRecords.data()), B->AttrRecords.size() / 4);
            if (R) return R;
        }
        if (sbr_result R = W.Finish(H.Secs[Sec].Hash)) return R;
    }
    Encode(H, Head);
    return Out.WriteAt(0, Head, kHeaderBytes);
}

// Validates the scene, plans its canonical layout and fills the header's counts and sizes.
sbr_result Prepare(const char* Fn, const sbr_svo* Scene, std::unique_ptr<Plan>& P, Header& H)
{
    if (!Scene) return Fail(SBR_ERROR_NULL_POINTER, "%s: Scene is NULL", Fn);
    H = Header{};
    H.MaxDepth = Scene->MaxDepth;
    H.ScaleExponent = Scene->ScaleExponent;
    H.Flags = (Scene->HasColour ? kFlagColour : 0) | (Scene->HasNormal ? kFlagNormal : 0);
    H.Origin[0] = Scene->Origin.X;
    H.Origin[1] = Scene->Origin.Y;
    H.Origin[2] = Scene->Origin.Z;
    H.VoxelSize = Scene->VoxelSize;
    H.AttrStride = Scene->AttrStride;
    H.RootAttr[0] = Scene->RootAttr[0];
    H.RootAttr[1] = Scene->RootAttr[1];
    char Why[256];
    if (CheckCanonical(*Scene, Why, sizeof Why, 0))
    {
        // Already compact: nothing orphaned, nothing to re-pack.
        P.reset();
        H.BlockCount = uint32_t(Scene->Blocks.size());
        H.RootBlock = Scene->Root.Blk;
        H.RootSlot = Scene->Root.Slot;
        for (const Block* B : Scene->Blocks)
        {
            H.Nodes += B->NextFreeSlot;
            H.FarPtrs += B->FarPtrs.size();
            H.Records += Scene->AttrStride ? B->AttrRecords.size() / Scene->AttrStride : 0;
        }
        H.Layout();
        return SBR_OK;
    }
    if (sbr_result R = CheckSceneValid(Fn, Scene, "the scene is invalid, nothing written")) return R;
    P.reset(new Plan(*Scene));
    size_t Slots = 0;
    for (const Block* B : Scene->Blocks) Slots += B->NextFreeSlot;
    P->Order.reserve(Slots); // the live nodes are at most the used slots
    P->Emit(Scene->Root, 1);
    H.BlockCount = uint32_t(P->Blocks.size());
    H.RootBlock = H.BlockCount - 1; // the root is the last sibling array
    H.RootSlot = P->Blocks.back().Nodes - 1;
    H.Nodes = P->Order.size();
    for (const Plan::BlockCounts& C : P->Blocks)
    {
        H.FarPtrs += C.Far;
        H.Records += Scene->AttrStride ? C.Records : 0;
    }
    H.Layout();
    return SBR_OK;
}

// ---- loading ------------------------------------------------------------------------------
struct Source
{
    virtual ~Source() = default;
    virtual sbr_result Read(void* Dst, size_t Bytes) = 0;
};

struct FileSource final : Source
{
    InputFile F;
    sbr_result Read(void* D, size_t B) override { return F.Read(D, B); }
};

struct MemorySource final : Source
{
    const uint8_t* P;
    size_t Size, Pos = 0;
    MemorySource(const void* D, size_t S) : P(static_cast<const uint8_t*>(D)), Size(S) {}
    sbr_result Read(void* D, size_t B) override
    {
        if (B > Size - Pos) return Fail(SBR_ERROR_CORRUPT, "SBR_LoadSceneFromMemory: the data ends early");
        if (B) std::memcpy(D, P + Pos, B);
        Pos += B;
        return SBR_OK;
    }
};

// Reads one section into consecutive destinations, hashing it, and checks its checksum.
class SectionReader
{
public:
    SectionReader(const char* Fn, const char* Name, Source& Src, const Header::Sec& Sec, uint32_t Index)
        : Fn_(Fn), Name_(Name), Src_(Src), Sec_(Sec), Index_(Index)
    {
        XXH3_64bits_reset(&State_);
    }
    sbr_result Read(void* Dst, size_t Bytes)
    {
        if (!Bytes) return SBR_OK;
        if (sbr_result R = Src_.Read(Dst, Bytes)) return R;
        XXH3_64bits_update(&State_, Dst, Bytes);
        SwapWords(Dst, Bytes / 4);
        return SBR_OK;
    }
    sbr_result Finish()
    {
        if (XXH3_64bits_digest(&State_) != Sec_.Hash)
            return Fail(SBR_ERROR_CORRUPT, "%s: %s: %s section checksum mismatch", Fn_, Name_, kSectionNames[Index_]);
        return SBR_OK;
    }

private:
    const char *Fn_, *Name_;
    Source& Src_;
    const Header::Sec& Sec_;
    uint32_t Index_;
    XXH3_state_t State_;
};

sbr_result LoadFrom(const char* Fn, const char* Name, Source& Src, uint64_t FileSize, const sbr_load_options* Opt,
                    sbr_svo** Out)
{
    uint8_t Head[kHeaderBytes];
    size_t Avail = size_t(std::min<uint64_t>(FileSize, kHeaderBytes));
    if (sbr_result R = Src.Read(Head, Avail)) return R;
    Header H;
    if (sbr_result R = CheckHeader(Fn, Name, Head, Avail, FileSize, H)) return R;
    auto Corrupt = [&](const char* Why, uint32_t Blk) {
        return Fail(SBR_ERROR_CORRUPT, "%s: %s: block %u: %s", Fn, Name, Blk, Why);
    };

    // The block table: per block, its node, far pointer and record counts.
    std::vector<uint32_t> Table(size_t(H.BlockCount) * 4);
    {
        SectionReader R(Fn, Name, Src, H.Secs[kSecBlocks], kSecBlocks);
        if (sbr_result E = R.Read(Table.data(), Table.size() * 4)) return E;
        if (sbr_result E = R.Finish()) return E;
    }
    uint64_t SumNodes = 0, SumFar = 0, SumRec = 0;
    for (uint32_t B = 0; B < H.BlockCount; ++B)
    {
        uint32_t N = Table[4 * B], F = Table[4 * B + 1], Rc = Table[4 * B + 2];
        if (N == 0 || N > kEntriesPerBlock) return Corrupt("node count out of range", B);
        // Canonical packing: a block was closed only when the next sibling array (<= 8) did not fit.
        if (B + 1 < H.BlockCount && N + 8 <= kEntriesPerBlock) return Corrupt("block is not full", B);
        if (F > N || Rc > 8 * uint64_t(N) || Table[4 * B + 3] != 0) return Corrupt("bad counts", B);
        SumNodes += N;
        SumFar += F;
        SumRec += Rc;
    }
    if (SumNodes != H.Nodes || SumFar != H.FarPtrs || (H.AttrStride ? SumRec : 0) != H.Records ||
        (!H.AttrStride && SumRec != 0))
        return Fail(SBR_ERROR_CORRUPT, "%s: %s: block table totals do not match the header", Fn, Name);
    if (H.RootSlot >= Table[4 * H.RootBlock]) return Fail(SBR_ERROR_CORRUPT, "%s: %s: root slot out of range", Fn, Name);

    SceneParams SP{};
    SP.MaxDepth = H.MaxDepth;
    SP.ScaleExponent = H.ScaleExponent;
    SP.Origin = sbr_dvec3{H.Origin[0], H.Origin[1], H.Origin[2]};
    SP.VoxelSize = H.VoxelSize;
    SP.Allocator = Opt ? Opt->Allocator : sbr_allocator{};
    SP.HasColour = (H.Flags & kFlagColour) != 0;
    SP.HasNormal = (H.Flags & kFlagNormal) != 0;
    if (sbr_result R = CheckSceneParams(Fn, SP)) return R;
    SceneOwner Own(NewScene(SP));
    sbr_svo& S = *Own.S;
    S.Root = NodeRef{H.RootBlock, H.RootSlot};
    S.RootAttr[0] = H.RootAttr[0];
    S.RootAttr[1] = H.RootAttr[1];
    S.NewBlocks(H.BlockCount);
    for (uint32_t B = 0; B < H.BlockCount; ++B)
    {
        Block& Blk = *S.Blocks[B];
        Blk.NextFreeSlot = Table[4 * B];
        Blk.FarPtrs.resize(Table[4 * B + 1]);
        if (S.AttrStride)
        {
            Blk.AttrBase.resize(Table[4 * B]);
            Blk.AttrRecords.resize(size_t(Table[4 * B + 2]) * S.AttrStride);
        }
    }
    // The sections, in file order, straight into the blocks.
    {
        SectionReader R(Fn, Name, Src, H.Secs[kSecNodes], kSecNodes);
        for (Block* B : S.Blocks)
            if (sbr_result E = R.Read(B->Entries, size_t(B->NextFreeSlot) * 4)) return E;
        if (sbr_result E = R.Finish()) return E;
    }
    {
        SectionReader R(Fn, Name, Src, H.Secs[kSecFar], kSecFar);
        for (Block* B : S.Blocks)
            if (sbr_result E = R.Read(B->FarPtrs.data(), B->FarPtrs.size() * sizeof(FarPtr))) return E;
        if (sbr_result E = R.Finish()) return E;
    }
    if (S.AttrStride)
    {
        SectionReader R(Fn, Name, Src, H.Secs[kSecAttrBase], kSecAttrBase);
        for (Block* B : S.Blocks)
            if (sbr_result E = R.Read(B->AttrBase.data(), B->AttrBase.size() * 4)) return E;
        if (sbr_result E = R.Finish()) return E;
        SectionReader RR(Fn, Name, Src, H.Secs[kSecRecords], kSecRecords);
        for (Block* B : S.Blocks)
            if (sbr_result E = RR.Read(B->AttrRecords.data(), B->AttrRecords.size())) return E;
        if (sbr_result E = RR.Finish()) return E;
    }

    char Why[256];
    if (!CheckCanonical(S, Why, sizeof Why, Opt ? Opt->Threads : 0)) return Fail(SBR_ERROR_CORRUPT, "%s: %s: %s", Fn, Name, Why);
    if (Opt && Opt->FullValidation)
        if (sbr_result R = CheckSceneValid(Fn, &S, Name)) return R;
    *Out = Own.Release();
    return SBR_OK;
}

} // namespace
} // namespace sbr

extern "C" {

SBR_API sbr_result SBR_SaveScene(const sbr_svo* Scene, const char* Path, const sbr_save_options* Options)
{
    const char* Fn = "SBR_SaveScene";
    return sbr::Guard(Fn, [&]() -> sbr_result {
        if (!Path) return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: Path is NULL", Fn);
        std::unique_ptr<sbr::Plan> P;
        sbr::Header H;
        if (sbr_result R = sbr::Prepare(Fn, Scene, P, H)) return R;
        sbr::FileSink Out;
        if (sbr_result R = Out.F.Open(Fn, Path)) return R;
        if (sbr_result R = P ? sbr::WriteScene(Fn, *Scene, *P, H, Out) : sbr::WriteDirect(*Scene, H, Out)) return R;
        return Out.F.Commit(!(Options && Options->NoSync));
    });
}

SBR_API sbr_result SBR_SaveSceneToMemory(const sbr_svo* Scene, void* Buffer, size_t Capacity, size_t* OutSize)
{
    const char* Fn = "SBR_SaveSceneToMemory";
    return sbr::Guard(Fn, [&]() -> sbr_result {
        if (!OutSize) return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: OutSize is NULL", Fn);
        std::unique_ptr<sbr::Plan> P;
        sbr::Header H;
        if (sbr_result R = sbr::Prepare(Fn, Scene, P, H)) return R;
        if (H.FileBytes > SIZE_MAX) return sbr::Fail(SBR_ERROR_OUT_OF_MEMORY, "%s: the image is too large", Fn);
        *OutSize = size_t(H.FileBytes);
        if (!Buffer) return SBR_OK;
        if (Capacity < H.FileBytes)
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: Capacity %zu is below the %zu bytes needed", Fn, Capacity,
                             size_t(H.FileBytes));
        sbr::MemorySink Out(Buffer, Capacity);
        return P ? sbr::WriteScene(Fn, *Scene, *P, H, Out) : sbr::WriteDirect(*Scene, H, Out);
    });
}

SBR_API sbr_result SBR_LoadScene(const char* Path, const sbr_load_options* Options, sbr_svo** OutScene)
{
    const char* Fn = "SBR_LoadScene";
    if (OutScene) *OutScene = nullptr;
    return sbr::Guard(Fn, [&]() -> sbr_result {
        if (!Path || !OutScene) return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: %s is NULL", Fn, !Path ? "Path" : "OutScene");
        sbr::FileSource Src;
        if (sbr_result R = Src.F.Open(Fn, Path)) return R;
        return sbr::LoadFrom(Fn, Path, Src, Src.F.Size(), Options, OutScene);
    });
}

SBR_API sbr_result SBR_LoadSceneFromMemory(const void* Data, size_t Size, const sbr_load_options* Options,
                                           sbr_svo** OutScene)
{
    const char* Fn = "SBR_LoadSceneFromMemory";
    if (OutScene) *OutScene = nullptr;
    return sbr::Guard(Fn, [&]() -> sbr_result {
        if ((!Data && Size) || !OutScene) return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: %s is NULL", Fn, !OutScene ? "OutScene" : "Data");
        sbr::MemorySource Src(Data, Size);
        return sbr::LoadFrom(Fn, "scene image", Src, Size, Options, OutScene);
    });
}

SBR_API sbr_result SBR_ReadSceneFileInfo(const char* Path, sbr_scene_file_info* Info)
{
    const char* Fn = "SBR_ReadSceneFileInfo";
    return sbr::Guard(Fn, [&]() -> sbr_result {
        if (!Path || !Info) return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: %s is NULL", Fn, !Path ? "Path" : "OutInfo");
        sbr::io::InputFile F;
        if (sbr_result R = F.Open(Fn, Path)) return R;
        uint8_t Head[sbr::kHeaderBytes];
        size_t Avail = size_t(std::min<uint64_t>(F.Size(), sbr::kHeaderBytes));
        if (sbr_result R = F.Read(Head, Avail)) return R;
        sbr::Header H;
        // A file from a build with another block size is still described (it cannot be loaded).
        if (sbr_result R = sbr::CheckHeader(Fn, Path, Head, Avail, F.Size(), H))
            if (R != SBR_ERROR_UNSUPPORTED || H.EntriesPerBlock == sbr::kEntriesPerBlock) return R;
        *Info = sbr_scene_file_info{};
        Info->FormatVersion = H.Version;
        Info->EntriesPerBlock = H.EntriesPerBlock;
        Info->MaxDepth = H.MaxDepth;
        Info->ScaleExponent = H.ScaleExponent;
        Info->Origin = sbr_dvec3{H.Origin[0], H.Origin[1], H.Origin[2]};
        Info->VoxelSize = H.VoxelSize;
        Info->HasColour = (H.Flags & sbr::kFlagColour) != 0;
        Info->HasNormal = (H.Flags & sbr::kFlagNormal) != 0;
        Info->Blocks = H.BlockCount;
        Info->Nodes = H.Nodes;
        Info->FarPtrs = H.FarPtrs;
        Info->AttrRecords = H.Records;
        Info->FileBytes = F.Size();
        return SBR_OK;
    });
}

} // extern "C"
