// The batch insert walk (batch_walk.h): the sorted codes split by octant at each stored node,
// an entry alone below a node descending without the split (InsertOne).
#include "edit/batch_walk.h"
#include "edit/fast_path.h"

namespace sbr {
namespace batchwalk {

bool GeometryWalk::Insert(NodeRef R, uint32_t L, size_t B, size_t E, bool Root)
{
    Visit V;
    Open(R, L, B, E, V);
    for (uint32_t M = V.Sp.Mask & ~V.Leaf; M; M &= M - 1)
    {
        const uint32_t I = LowBit32(M), Bit = 1u << I;
        const size_t Lo = V.Sp.Lo[I], Hi = V.Sp.Hi[I];
        if (V.Occ & Bit)
        {
            if (Hi - Lo == 1 ? InsertOne(V.ChildAt(Bit), L + 1, Lo) : Insert(V.ChildAt(Bit), L + 1, Lo, Hi, false)) V.NLeaf |= Bit;
            continue;
        }
        Changed += Hi - Lo;
        V.NOcc |= Bit;
        if (V.H == 1 || !Build(L + 1, Lo, Hi, V.OldNL ? V.First.Blk : R.Blk, false, V.Kid[I])) V.NLeaf |= Bit;
        else V.Created |= Bit;
    }
    return Close(V, V.NLeaf == 0xFFu, Root);
}

bool GeometryWalk::InsertOne(NodeRef R, uint32_t L, size_t B)
{
    const uint64_t Code = K[B];
    const uint32_t Top = L;
    for (NodeRef Cur = R;; ++L)
    {
        const uint32_t W = T.S.Node(Cur), H = D - L, Bit = 1u << (uint32_t(Code >> (3 * (H - 1))) & 7u);
        if (LeafMask(W) & Bit) return false; // a leaf holds the voxel already
        const uint32_t NL = NonLeafMask(W);
        const NodeRef First = NL ? T.FirstChild(Cur, W) : NodeRef{0, 0};
        if (OccupiedMask(W) & Bit)
        {
            Cur = NodeRef{First.Blk, First.Slot + PopCount(NL & (Bit - 1u))};
            continue;
        }
        if (H == 1 && (LeafMask(W) | Bit) == 0xFFu) return Insert(R, Top, B, B + 1, false);
        if (H > 1)
        {
            // Cur grows: its old array, read by Update, and the heads of the free runs its new
            // array and the voxel's chain pop are fetched together, so that their misses overlap.
            // A worker of a parallel walk reads no free lists here: another worker may be taking
            // runs from that block (its allocations go through the claims, allocator.h).
            const Block* BA = T.S.Blocks[NL ? First.Blk : Cur.Blk];
            if (NL) SBR_PREFETCH(&BA->Entries[First.Slot]);
            if (!T.Claims)
            {
                FastPath<false>::PrefetchFree(BA, PopCount(NL) + 1);
                if (H > 2 && H - 2 <= 8) FastPath<false>::PrefetchFree(BA, H - 2); // the chain's one run (Build)
            }
        }
        Changed += 1;
        Made Kid[8];
        uint32_t Created = 0;
        if (H > 1 && Build(L + 1, B, B + 1, NL ? First.Blk : Cur.Blk, false, Kid[LowBit32(Bit)])) Created = Bit;
        Update(Cur, W, First, LeafMask(W) | (Created ? 0u : Bit), OccupiedMask(W) | Bit, Created, Kid);
        return false;
    }
}

} // namespace batchwalk
} // namespace sbr

namespace sbr {

using namespace batchwalk;

uint64_t BatchInsertGeometry(Transaction& T, const uint64_t* Keys, size_t N)
{
    if (!N) return 0;
    GeometryWalk Wk{T, Keys, T.S.MaxDepth};
    Wk.Insert(T.S.Root, 0, 0, N, true);
    return Wk.Changed;
}

} // namespace sbr
