// The canonical-layout check of scene_format.h, run on every loaded file and before every save
// (a scene that passes is written block by block, without re-packing).
//
// The canonical layout, checked without a tree walk: blocks full but the last, the root the last
// node, far pointers used once each in order, attribute runs back to back with no record left
// over (in every user stream too: one value per record, or one value where the stream is uniform),
// and every sibling array stored before its parent (in block order) with exactly one parent.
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
#include "core/parallel.h"
#include "io/scene_format.h"

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

namespace sbr {
namespace io {
namespace {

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

// Per worker: each slot's entry (index into the block's Entries) and level below it, and each
// entry's deepest level with non-leaf children; as long as the fullest block.
struct Scratch
{
    std::vector<uint32_t> EntOf;
    std::vector<uint8_t> DepthOf;
    std::vector<int32_t> MaxOf;
};

// The state of one check: the scene, each block's first global node index and result, and the
// claims of step (1).
struct Check
{
    const sbr_svo& S;
    uint32_t Count;
    std::vector<uint64_t> Off;
    std::vector<BlockOut> Out;
    std::vector<uint8_t> Claim;

    void Note(uint32_t Bi, const char* Fmt, uint32_t A, uint32_t B)
    {
        char M[160];
        std::snprintf(M, sizeof M, Fmt, A, B);
        Out[Bi].Problem = M;
    }
    bool FirstProblem(char* Why, size_t WhySize) const
    {
        for (const BlockOut& O : Out)
            if (!O.Problem.empty()) return std::snprintf(Why, WhySize, "%s", O.Problem.c_str()), true;
        return false;
    }
    void CheckBlock(uint32_t Bi, Scratch& W);
    void CheckTiling(uint32_t Bi);
};

// Step (1) for block Bi.
void Check::CheckBlock(uint32_t Bi, Scratch& W)
{
    const Block& B = *S.Blocks[Bi];
    BlockOut& O = Out[Bi];
    const uint64_t G0 = Off[Bi];
    const uint32_t Used = B.NextFreeSlot, RootSlot = Bi + 1 == Count ? Used - 1 : kNoChild;
    uint32_t* Ent = W.EntOf.data();
    uint8_t* Dep = W.DepthOf.data();
    int32_t* Max = W.MaxOf.data(); // per entry: Entry::MaxNonLeaf
    std::fill(Ent, Ent + Used, kNoChild);
    uint32_t Far = uint32_t(B.FarPtrs.size());
    if (S.AttrStride ? B.Records().size() % S.AttrStride != 0 : !B.Records().empty())
        return Note(Bi, "block %u: unused attribute records%c", Bi, ' ');
    const bool HasRecords = S.HasRecords();
    uint64_t Base = HasRecords ? BlockRecordCount(S, B) : 0; // records before node K, plus its own
    // Every user stream holds one value per record, or one value for all (and then records exist).
    if (B.Streams.Count() != 1 + S.UserChannels()) return Note(Bi, "block %u: %u record streams", Bi, uint32_t(B.Streams.Count()));
    for (uint32_t St = 1; St < B.Streams.Count(); ++St)
    {
        const RecordStream& R = B.Streams[St];
        const uint64_t Stride = ValueBytes(S.Channels->Table.Entries[S.Channels->Builtins + St - 1]);
        if (R.Uniform ? R.Bytes.size() != Stride || Base == 0 : R.Bytes.size() != Base * Stride)
            return Note(Bi, "block %u: user stream %u does not hold its records", Bi, St);
    }
    uint64_t Kids = 0; // (not O.Kids: other threads write the neighbouring BlockOut)
    for (uint32_t K = Used; K-- > 0;)
    {
        const uint32_t N = B.Entries[K], Occ = OccupiedMask(N), Leaf = LeafMask(N), NonLeaf = Occ & ~Leaf & 0xFFu;
        if (Leaf & ~Occ) return Note(Bi, "node %u:%u has leaf bits outside its occupied mask", Bi, K);
        if (Occ == 0 && K != RootSlot) return Note(Bi, "stored node %u:%u is empty", Bi, K);
        if (HasRecords)
        {
            const uint32_t P = PopCount(Occ);
            if (Base < P || FirstRecord(B, K) != Base - P)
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
}

// Step (2) for block Bi.
void Check::CheckTiling(uint32_t Bi)
{
    const uint32_t End = S.Blocks[Bi]->NextFreeSlot - (Bi + 1 == Count ? 1 : 0);
    const uint8_t* C = Claim.data() + Off[Bi];
    for (uint32_t K = 0; K < End; K += C[K])
        if (!C[K]) return Note(Bi, "node %u:%u is not reachable from the root (or shares a parent's children)", Bi, K);
}

} // namespace

bool CheckCanonical(const sbr_svo& S, char* Why, size_t WhySize, uint32_t Threads)
{
    auto Bad = [&](const char* Fmt, uint32_t A, uint32_t B) {
        std::snprintf(Why, WhySize, Fmt, A, B);
        return false;
    };
    const uint32_t Count = uint32_t(S.Blocks.size());
    if (!Count) return Bad("no blocks%c%c", ' ', ' ');
    Check C{S, Count, std::vector<uint64_t>(Count + 1, 0), {}, {}};
    std::vector<uint64_t>& Off = C.Off;
    for (uint32_t Bi = 0; Bi < Count; ++Bi)
    {
        const Block& B = *S.Blocks[Bi];
        if (B.NextFreeSlot == 0 || B.NextFreeSlot > kEntriesPerBlock) return Bad("block %u: node count out of range%c", Bi, ' ');
        if (Bi + 1 < Count && B.NextFreeSlot + 8 <= kEntriesPerBlock) return Bad("block %u is not full%c", Bi, ' ');
        if (S.HasRecords() && B.GroupBase.size() != (B.NextFreeSlot + 7) / 8)
            return Bad("block %u: attribute offsets missing%c", Bi, ' ');
        Off[Bi + 1] = Off[Bi] + B.NextFreeSlot;
    }
    const uint64_t Nodes = Off[Count];
    if (S.Root.Blk != Count - 1 || S.Root.Slot + 1 != S.Blocks[Count - 1]->NextFreeSlot)
        return Bad("the root %u:%u is not the last node", S.Root.Blk, S.Root.Slot);

    std::vector<BlockOut>& Out = C.Out;
    Out.resize(Count);
    C.Claim.assign(size_t(Nodes), 0);
    if (!Threads) Threads = ThreadCount(0);
    // A thread per 256 Ki nodes at most (about a millisecond of work): one for small scenes.
    Threads = uint32_t(std::min<uint64_t>({Threads, Count, std::max<uint64_t>(1, Nodes >> 18)}));
    uint32_t MaxUsed = 0;
    for (const Block* B : S.Blocks) MaxUsed = std::max(MaxUsed, B->NextFreeSlot);
    std::vector<Scratch> Workers(Threads);
    for (Scratch& W : Workers)
    {
        W.EntOf.resize(MaxUsed);
        W.DepthOf.resize(MaxUsed);
        W.MaxOf.resize(MaxUsed);
    }
    ParallelFor(Count, Threads, [&](size_t Index, uint32_t W) { C.CheckBlock(uint32_t(Index), Workers[W]); });
    if (C.FirstProblem(Why, WhySize)) return false;
    uint64_t SumKids = 0;
    for (const BlockOut& O : Out) SumKids += O.Kids;
    if (SumKids != Nodes - 1)
        return Bad("the child counts add up to %u for %u nodes below the root (shared or missing children)",
                   uint32_t(std::min<uint64_t>(SumKids, UINT32_MAX)), uint32_t(Nodes - 1));
    ParallelFor(Count, Threads, [&](size_t Index, uint32_t) { C.CheckTiling(uint32_t(Index)); });
    if (C.FirstProblem(Why, WhySize)) return false;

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

} // namespace io
} // namespace sbr
