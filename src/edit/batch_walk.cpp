// The batch walk's shared node edits (batch_walk.h): the builds of new subtrees from the codes
// (Build, Lay, LayOne), the updates of stored nodes (Update, Close) and the queued frees.
#include "edit/batch_walk.h"

namespace sbr {
namespace batchwalk {

bool GeometryWalk::Build(uint32_t L, size_t B, size_t E, uint32_t Hint, bool Minus, Made& Out)
{
    const uint32_t H = D - L;
    if (E - B == Volume(H)) return false;
    const uint64_t Bound = uint64_t(E - B) * (H - 1); // stored nodes below: at most one a code a level
    if (E - B == 1 && Bound && Bound <= 8)
    {
        // One code: its chain is one run from the allocator (a free run of its length first),
        // written through the transaction (the run may be storage that existed before).
        const NodeRef Run = T.AllocNodes(Hint, uint32_t(Bound));
        uint32_t Words[8], Cursor = Run.Slot;
        LayOne(H, K[B], Minus, Run.Blk, Words, Run.Slot, Cursor, Out);
        T.SetNodes(Run, Words, uint32_t(Bound));
        return true;
    }
    if (Bound <= kRegionMax)
    {
        const NodeRef Reg = T.TakeRegion(Hint, uint32_t(Bound));
        uint32_t Cursor = Reg.Slot;
        Lay(L, B, E, Minus, Reg.Blk, T.S.Blocks[Reg.Blk]->Entries, Cursor, Out);
        T.EndRegion(Reg, uint32_t(Bound), Cursor - Reg.Slot);
        return true;
    }
    const uint32_t Blk = T.BranchBlock(Hint, Need(E - B, H));
    Octants8 Sp;
    SplitByOctant(K, B, E, 3 * (H - 1), Sp);
    Made Kid[8];
    uint32_t Done = Sp.Mask; // octants the codes fill
    for (uint32_t M = Sp.Mask; M; M &= M - 1)
    {
        const uint32_t I = LowBit32(M);
        if (Build(L + 1, Sp.Lo[I], Sp.Hi[I], Blk, Minus, Kid[I])) Done &= ~(1u << I);
    }
    Masks(Sp.Mask, Done, Minus, Out);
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

SBR_EDIT_INLINE void GeometryWalk::LayOne(uint32_t H, uint64_t Code, bool Minus, uint32_t Blk, uint32_t* Words, uint32_t Base, uint32_t& Cursor, Made& Out)
{
    // A chain node's masks, given the octant that continues the chain (or holds the voxel).
    auto MasksOf = [Minus](uint32_t Bit, bool Last, uint32_t& Leaf, uint32_t& Occ) {
        Occ = Minus && Last ? 0xFFu & ~Bit : Minus ? 0xFFu : Bit;
        Leaf = Minus ? 0xFFu & ~Bit : Last ? Bit : 0u;
    };
    MasksOf(1u << (uint32_t(Code >> (3 * (H - 1))) & 7u), H == 1, Out.Leaf, Out.Occ);
    Out.Kids = NodeRef{Blk, Cursor};
    for (uint32_t Level = H - 1; Level >= 1; --Level) // the node below, of side 2^Level, at slot Cursor
    {
        uint32_t Leaf, Occ;
        MasksOf(1u << (uint32_t(Code >> (3 * (Level - 1))) & 7u), Level == 1, Leaf, Occ);
        const uint32_t Slot = Cursor++;
        Words[Slot - Base] = MakeNode(Leaf, Occ, Level > 1 ? Cursor : 0u, false);
    }
}

void GeometryWalk::Lay(uint32_t L, size_t B, size_t E, bool Minus, uint32_t Blk, uint32_t* Words, uint32_t& Cursor, Made& Out)
{
    const uint32_t H = D - L;
    if (E - B == 1) return LayOne(H, K[B], Minus, Blk, Words, 0, Cursor, Out);
    Octants8 Sp;
    SplitByOctant(K, B, E, 3 * (H - 1), Sp);
    uint32_t Done = Sp.Mask;
    if (H > 1)
        for (uint32_t M = Sp.Mask; M; M &= M - 1)
        {
            const uint32_t I = LowBit32(M);
            if (Sp.Hi[I] - Sp.Lo[I] != Volume(H - 1)) Done &= ~(1u << I);
        }
    Masks(Sp.Mask, Done, Minus, Out);
    const uint32_t NL = Sp.Mask & ~Done;
    if (!NL) return;
    const uint32_t Arr = Cursor;
    Cursor += PopCount(NL);
    Out.Kids = NodeRef{Blk, Arr};
    uint32_t Rank = 0;
    for (uint32_t M = NL; M; M &= M - 1)
    {
        const uint32_t I = LowBit32(M);
        Made C;
        Lay(L + 1, Sp.Lo[I], Sp.Hi[I], Minus, Blk, Words, Cursor, C);
        Words[Arr + Rank++] = MakeNode(C.Leaf, C.Occ, C.Occ & ~C.Leaf & 0xFFu ? C.Kids.Slot : 0u, false);
    }
}

void GeometryWalk::Update(NodeRef R, uint32_t W, NodeRef First, uint32_t NLeaf, uint32_t NOcc, uint32_t Created, const Made* Kid)
{
    const uint32_t OldNL = NonLeafMask(W), NL = NOcc & ~NLeaf & 0xFFu;
    const uint32_t Masks = uint32_t(SBR_NODE_LEAF_MASK | SBR_NODE_OCCUPIED_MASK);
    uint32_t Word;
    if (NL == OldNL) // same stored children, same run
        Word = (W & ~Masks) | MakeNode(NLeaf, NOcc, 0, false);
    else if (NL && !(NL & ~OldNL)) // fewer stored children: the run shrinks in place
    {
        const uint32_t* Old = T.S.Blocks[First.Blk]->Entries;
        uint32_t Rank = 0;
        for (uint32_t M = NL; M; M &= M - 1, ++Rank)
        {
            const uint32_t From = First.Slot + PopCount(OldNL & ((1u << LowBit32(M)) - 1u)), To = First.Slot + Rank;
            if (Old[From] != Old[To]) T.SetNode(NodeRef{First.Blk, To}, Old[From]); // To <= From: read before overwritten
        }
        Free(kFreeNodes, First.Blk, First.Slot + Rank, PopCount(OldNL) - Rank);
        Word = (W & ~Masks) | MakeNode(NLeaf, NOcc, 0, false);
    }
    else
    {
        const uint32_t OldFar = IsFar(W) && OldNL ? ChildPtr(W) : kNone;
        NodeRef Arr{0, 0};
        if (NL)
        {
            const uint32_t N = PopCount(NL);
            Arr = T.AllocNodes(OldNL ? First.Blk : R.Blk, N); // where the kept children are: their pointers stay near
            uint32_t Words[8], Rank = 0;
            for (uint32_t M = NL; M; M &= M - 1)
            {
                const uint32_t I = LowBit32(M);
                Words[Rank++] = Created >> I & 1u ? WordOf(Arr.Blk, Kid[I])
                                                  : T.MovedWord(NodeRef{First.Blk, First.Slot + PopCount(OldNL & ((1u << I) - 1u))}, Arr.Blk);
            }
            T.SetNodes(Arr, Words, N);
        }
        if (OldNL) Free(kFreeNodes, First.Blk, First.Slot, PopCount(OldNL));
        if (NL) Word = T.Encode(R.Blk, NLeaf, NOcc, Arr, OldFar);
        else
        {
            if (OldFar != kNone) Free(kFreeFar, R.Blk, OldFar, 1);
            Word = MakeNode(NLeaf, NOcc, 0, false);
        }
    }
    if (Word != W) T.SetNode(R, Word);
}

bool GeometryWalk::Close(const Visit& V, bool Gone, bool Root)
{
    if (V.NLeaf == V.Leaf && V.NOcc == V.Occ) return false;
    if (Gone && !Root)
    {
        FreeBelow(V.R, V.W, V.First);
        return true;
    }
    Update(V.R, V.W, V.First, V.NLeaf, V.NOcc, V.Created, V.Kid);
    return false;
}

} // namespace batchwalk
} // namespace sbr
