// Batch inserts and deletes in scenes without attributes: one walk of the tree over the batch's
// sorted Morton codes, inside the caller's transaction (batch.h).
//
// At each stored node the sorted codes split by their octant digit, so every stored node on the
// way is read once however many entries pass through it. An octant the batch reaches where
// nothing is stored (an insert) or where a coarse leaf is (a delete: the leaf minus the batch's
// voxels) gets its whole new subtree built bottom-up from the codes, as the voxel-list build
// does: the sibling arrays are taken from the allocator (allocator.h, through the transaction)
// after the children below them are made, and a box the codes fill is a leaf at once (insert) or
// nothing (delete). On the way back up a node whose eight octants are leaves becomes a leaf of its
// parent and an emptied node disappears, as after the single-voxel calls; a node whose set of
// stored children changes gets a new sibling array (moved children re-encoded for its block) and
// the old one is queued for freeing. Every write goes through the transaction, so a failure
// anywhere rolls the whole batch back.
#include "edit/batch.h"
#include "edit/transaction.h"

#include <algorithm>

namespace sbr {

namespace {

// The octant ranges of the sorted codes [B, E) of one node: octant I holds [Start[I], Start[I + 1]),
// its digit being bits [Shift, Shift + 3); Mask: the octants with codes. Small ranges by a scan,
// large ones by binary search for each digit.
struct Octants8
{
    size_t Start[9];
    uint32_t Mask;
};

SBR_EDIT_INLINE void SplitByOctant(const uint64_t* K, size_t B, size_t E, uint32_t Shift, Octants8& Out)
{
    Out.Mask = 0;
    if (E - B <= 24)
    {
        size_t I = B;
        for (uint32_t D = 0; D < 8; ++D)
        {
            Out.Start[D] = I;
            while (I < E && (uint32_t(K[I] >> Shift) & 7u) == D) ++I;
            Out.Mask |= uint32_t(I > Out.Start[D]) << D;
        }
        Out.Start[8] = E;
        return;
    }
    const uint64_t Base = K[B] >> Shift >> 3 << 3 << Shift; // the node's corner (codes share the bits above)
    Out.Start[0] = B;
    for (uint32_t D = 1; D < 8; ++D)
        Out.Start[D] = size_t(std::lower_bound(K + Out.Start[D - 1], K + E, Base | uint64_t(D) << Shift) - K);
    Out.Start[8] = E;
    for (uint32_t D = 0; D < 8; ++D) Out.Mask |= uint32_t(Out.Start[D + 1] > Out.Start[D]) << D;
}

// A node the batch makes, not stored yet: its masks and, when it has stored children, their run.
struct Made
{
    uint32_t Leaf, Occ;
    NodeRef Kids;
};

struct GeometryWalk
{
    Transaction& T;
    const uint64_t* K;
    const uint32_t D; // MaxDepth
    uint64_t Changed = 0;

    // Voxels in a box of side 2^H.
    static uint64_t Volume(uint32_t H) { return uint64_t(1) << (3 * H); }
    // Slots a new subtree of N codes below side 2^H may take (a block with that much room keeps
    // its sibling arrays on near pointers).
    static uint32_t Need(size_t N, uint32_t H) { return uint32_t(std::min<uint64_t>(uint64_t(N) * H, kEntriesPerBlock / 2)); }

    // The word of a made node placed in block Blk.
    uint32_t WordOf(uint32_t Blk, const Made& M)
    {
        return M.Occ & ~M.Leaf & 0xFFu ? T.Encode(Blk, M.Leaf, M.Occ, M.Kids, kNone) : MakeNode(M.Leaf, M.Occ, 0, false);
    }

    // The node at level L (box side 2^(D - L)) that holds exactly the codes [B, E) (Minus false:
    // below an empty octant an insert reaches) or exactly its box less them (Minus true: a coarse
    // leaf a delete cuts). False when the codes fill the box: the parent stores a leaf (insert)
    // or nothing (delete). Its sibling arrays go to block Blk where they fit.
    bool Build(uint32_t L, size_t B, size_t E, uint32_t Blk, bool Minus, Made& Out)
    {
        const uint32_t H = D - L;
        if (E - B == Volume(H)) return false;
        Octants8 Sp;
        SplitByOctant(K, B, E, 3 * (H - 1), Sp);
        Made Kid[8];
        uint32_t Done = Sp.Mask; // octants the codes fill (every one at the voxel level)
        if (H > 1)
            for (uint32_t M = Sp.Mask; M; M &= M - 1)
            {
                const uint32_t I = LowBit32(M);
                if (Build(L + 1, Sp.Start[I], Sp.Start[I + 1], Blk, Minus, Kid[I])) Done &= ~(1u << I);
            }
        Out.Occ = Minus ? 0xFFu & ~Done : Sp.Mask;
        Out.Leaf = Minus ? 0xFFu & ~Sp.Mask : Done;
        Out.Kids = NodeRef{0, 0};
        const uint32_t NL = Sp.Mask & ~Done; // made children
        if (!NL) return true;
        const uint32_t N = PopCount(NL);
        const NodeRef Arr = T.AllocNodes(Blk, N);
        uint32_t Words[8], Rank = 0;
        for (uint32_t M = NL; M; M &= M - 1) Words[Rank++] = WordOf(Arr.Blk, Kid[LowBit32(M)]);
        T.SetNodes(Arr, Words, N);
        Out.Kids = Arr;
        return true;
    }

    // Queues the storage of the stored node R (word W) below its own slot: its sibling array
    // (whose nodes' storage the walk freed already) and its far pointer.
    void FreeBelow(NodeRef R, uint32_t W, NodeRef First)
    {
        const uint32_t NL = NonLeafMask(W);
        if (!NL) return;
        T.FreeLater(kFreeNodes, First.Blk, First.Slot, PopCount(NL));
        if (IsFar(W)) T.FreeLater(kFreeFar, R.Blk, ChildPtr(W), 1);
    }

    // The stored node R (word W, first child First) takes its new masks; NL's children are its
    // stored ones kept (moved when the array moves) and the made ones (Created, Kid).
    void Update(NodeRef R, uint32_t W, NodeRef First, uint32_t NLeaf, uint32_t NOcc, uint32_t Created, const Made* Kid)
    {
        const uint32_t OldNL = NonLeafMask(W), NL = NOcc & ~NLeaf & 0xFFu;
        uint32_t Word;
        if (NL == OldNL) // same stored children, same run
            Word = (W & ~uint32_t(SBR_NODE_LEAF_MASK | SBR_NODE_OCCUPIED_MASK)) | MakeNode(NLeaf, NOcc, 0, false);
        else
        {
            const uint32_t OldFar = IsFar(W) && OldNL ? ChildPtr(W) : kNone;
            NodeRef Arr{0, 0};
            if (NL)
            {
                const uint32_t N = PopCount(NL);
                Arr = T.AllocNodes(R.Blk, N);
                uint32_t Words[8], Rank = 0;
                for (uint32_t M = NL; M; M &= M - 1)
                {
                    const uint32_t I = LowBit32(M);
                    Words[Rank++] = Created >> I & 1u ? WordOf(Arr.Blk, Kid[I])
                                                      : T.MovedWord(NodeRef{First.Blk, First.Slot + PopCount(OldNL & ((1u << I) - 1u))}, Arr.Blk);
                }
                T.SetNodes(Arr, Words, N);
            }
            if (OldNL) T.FreeLater(kFreeNodes, First.Blk, First.Slot, PopCount(OldNL));
            if (NL) Word = T.Encode(R.Blk, NLeaf, NOcc, Arr, OldFar);
            else
            {
                if (OldFar != kNone) T.FreeLater(kFreeFar, R.Blk, OldFar, 1);
                Word = MakeNode(NLeaf, NOcc, 0, false);
            }
        }
        if (Word != W) T.SetNode(R, Word);
    }

    // Inserts the codes [B, E) below the stored node R at level L; true when R's eight octants are
    // now leaves (not the root): the parent stores a leaf and R's storage is queued for freeing.
    bool Insert(NodeRef R, uint32_t L, size_t B, size_t E, bool Root)
    {
        const uint32_t W = T.S.Node(R), H = D - L;
        const uint32_t Leaf = LeafMask(W), Occ = OccupiedMask(W), OldNL = NonLeafMask(W);
        const NodeRef First = OldNL ? T.S.FirstChildOf(R, W) : NodeRef{0, 0};
        Octants8 Sp;
        SplitByOctant(K, B, E, 3 * (H - 1), Sp);
        uint32_t NLeaf = Leaf, NOcc = Occ, Created = 0;
        Made Kid[8];
        for (uint32_t M = Sp.Mask & ~Leaf; M; M &= M - 1)
        {
            const uint32_t I = LowBit32(M), Bit = 1u << I;
            const size_t Lo = Sp.Start[I], Hi = Sp.Start[I + 1];
            if (Occ & Bit)
            {
                if (Insert(NodeRef{First.Blk, First.Slot + PopCount(OldNL & (Bit - 1u))}, L + 1, Lo, Hi, false)) NLeaf |= Bit;
                continue;
            }
            Changed += Hi - Lo;
            NOcc |= Bit;
            if (H == 1 || !Build(L + 1, Lo, Hi, T.BranchBlock(R.Blk, Need(Hi - Lo, H - 1)), false, Kid[I])) NLeaf |= Bit;
            else Created |= Bit;
        }
        if (NLeaf == Leaf && NOcc == Occ) return false;
        if (!Root && NLeaf == 0xFFu)
        {
            FreeBelow(R, W, First);
            return true;
        }
        Update(R, W, First, NLeaf, NOcc, Created, Kid);
        return false;
    }

    // Deletes the codes [B, E) below the stored node R at level L; true when R is now empty (not
    // the root): the parent clears the octant and R's storage is queued for freeing.
    bool Delete(NodeRef R, uint32_t L, size_t B, size_t E, bool Root)
    {
        const uint32_t W = T.S.Node(R), H = D - L;
        const uint32_t Leaf = LeafMask(W), Occ = OccupiedMask(W), OldNL = NonLeafMask(W);
        const NodeRef First = OldNL ? T.S.FirstChildOf(R, W) : NodeRef{0, 0};
        Octants8 Sp;
        SplitByOctant(K, B, E, 3 * (H - 1), Sp);
        uint32_t NLeaf = Leaf, NOcc = Occ, Created = 0;
        Made Kid[8];
        for (uint32_t M = Sp.Mask & Occ; M; M &= M - 1)
        {
            const uint32_t I = LowBit32(M), Bit = 1u << I;
            const size_t Lo = Sp.Start[I], Hi = Sp.Start[I + 1];
            if (!(Leaf & Bit))
            {
                if (Delete(NodeRef{First.Blk, First.Slot + PopCount(OldNL & (Bit - 1u))}, L + 1, Lo, Hi, false)) NOcc &= ~Bit;
                continue;
            }
            Changed += Hi - Lo; // a leaf holds every voxel of its box
            NLeaf &= ~Bit;
            if (H == 1 || !Build(L + 1, Lo, Hi, T.BranchBlock(R.Blk, Need(Hi - Lo, H - 1)), true, Kid[I])) NOcc &= ~Bit;
            else Created |= Bit;
        }
        if (NLeaf == Leaf && NOcc == Occ) return false;
        if (!Root && !NOcc)
        {
            FreeBelow(R, W, First);
            return true;
        }
        Update(R, W, First, NLeaf, NOcc, Created, Kid);
        return false;
    }
};

} // namespace

uint64_t BatchInsertGeometry(Transaction& T, const uint64_t* Keys, size_t N)
{
    if (!N) return 0;
    GeometryWalk Wk{T, Keys, T.S.MaxDepth};
    Wk.Insert(T.S.Root, 0, 0, N, true);
    return Wk.Changed;
}

uint64_t BatchDeleteGeometry(Transaction& T, const uint64_t* Keys, size_t N)
{
    if (!N) return 0;
    GeometryWalk Wk{T, Keys, T.S.MaxDepth};
    Wk.Delete(T.S.Root, 0, 0, N, true);
    return Wk.Changed;
}

} // namespace sbr
