// The general edit engine (engine.h says what it does): Engine<Shape>::Visit, one recursive pass
// over the octants a shape touches, writing through a transaction (transaction.h). The pass is a
// template over the shape so that the shape's per-node questions and the transaction's setters
// compile into the recursion; RunShape and RunBrush are its only entry points, instantiated here
// for each shape.
// size-limit: one class template, the engine's recursive pass; its steps (covered, cut and
// copied octants, collapse, storage) share the pass's state and inline into the recursion.
#include "edit/region.h"
#include "edit/shapes.h"
#include "edit/transaction.h"

namespace sbr {

void AttrSum::Add(const sbr_svo& S, double Weight, VoxelAttrs V)
{
    W += Weight;
    if (V.U)
    {
        U[K] = V.U;
        UW[K++] = float(Weight);
    }
    if (S.HasColour)
    {
        sbrv3 Q = SBR_UnpackColour(V.C);
        C[0] += Weight * Q.X; C[1] += Weight * Q.Y; C[2] += Weight * Q.Z;
    }
    if (S.HasNormal)
    {
        sbrv3 Q = SBR_UnpackNormal(V.N);
        N[0] += Weight * Q.X; N[1] += Weight * Q.Y; N[2] += Weight * Q.Z;
    }
}

namespace {

// Summarise, inline in the engine's pass.
SBR_EDIT_INLINE VoxelAttrs SummaryOf(const sbr_svo& S, const AttrSum& A)
{
    VoxelAttrs V;
    SummariseAttributes(A.W, A.C, A.N, S.HasColour, S.HasNormal, V.C, V.N);
    if (A.K) V.U = S.Edit->Values.Reduce(A.U, A.UW, A.K);
    return V;
}

} // namespace

VoxelAttrs Summarise(const sbr_svo& S, const AttrSum& A) { return SummaryOf(S, A); }

namespace {

// What became of a node once Visit edited it: what its parent does with the octant.
enum Outcome : uint8_t
{
    kEmpty,   // nothing is left: the parent clears the octant
    kLeaf,    // eight equal leaves: the parent stores a leaf (NodeOutcome::V)
    kSame,    // nothing changed
    kInPlace, // the stored node was updated where it is
    kCreated, // a node the edit made, not stored yet: the parent stores it in its new child array
};

struct NodeOutcome
{
    Outcome K;
    VoxelAttrs V;              // kLeaf: the leaf's value; kInPlace / kCreated: the summary for the parent
    float Weight;       // kInPlace / kCreated: voxels below
    uint32_t Leaf, Occ; // kCreated
    NodeRef Kids;       // kCreated with stored children
    VoxelAttrs Recs[8];        // kCreated: by rank
};

// A node being edited: a stored one (Exists) or one being created (below an empty octant or from
// a split leaf).
struct EditedNode
{
    bool Exists;
    NodeRef Self;
    uint32_t Word;
    uint32_t Leaf, Occ;
    NodeRef First; // first stored child (Exists and NonLeaf)
    VoxelAttrs Rec[8];    // by octant (attribute scenes)
};

// The new state of the node Visit edits, gathered octant by octant.
struct NewState
{
    uint32_t Leaf, Occ;
    uint32_t Touched; // octants whose value or state changed
    uint32_t Created; // octants now holding a created node (its NodeOutcome says what it is)
    VoxelAttrs Rec[8];       // by octant (attribute scenes)
    float KidW[8];    // weights of the octants whose nodes Visit edited
};

template <typename Shape>
struct Engine
{
    Transaction& T;
    const Shape& Sh;
    const Painter& P;
    const uint32_t MaxDepth;
    uint64_t Changed = 0; // voxels whose state or attributes changed
    int64_t Delta = 0;    // occupied voxels gained (less those lost)
    Vec<int32_t>* RemovedBoxes = nullptr; // removed leaf boxes (X, Y, Z, side), when wanted

    Engine(Transaction& Tx, const Shape& S, const Painter& Pa) : T(Tx), Sh(S), P(Pa), MaxDepth(Tx.S.MaxDepth) {}

    // W: the stored node R as Visit edits it (its masks, first child and records by octant).
    SBR_EDIT_INLINE void Load(NodeRef R, EditedNode& W)
    {
        W.Exists = true;
        W.Self = R;
        W.Word = T.S.Node(R);
        W.Leaf = LeafMask(W.Word);
        W.Occ = OccupiedMask(W.Word);
        W.First = NonLeafMask(W.Word) ? T.S.FirstChildOf(R, W.Word) : NodeRef{0, 0};
        if (T.User)
            for (uint32_t M = W.Occ; M; M &= M - 1) W.Rec[LowBit32(M)] = T.GetRow(R, LowBit32(M));
        else if (T.Attrs)
            T.E.Groups.EachRecord(T.S, R, W.Word, [&](uint32_t I, const uint8_t* P) {
                VoxelAttrs V;
                if (T.S.HasColour) std::memcpy(&V.C, P + T.S.ColourOffset, 4);
                if (T.S.HasNormal) std::memcpy(&V.N, P + T.S.NormalOffset, 4);
                W.Rec[I] = V;
            });
    }
    NodeRef ChildOf(const EditedNode& W, uint32_t I) const
    {
        return NodeRef{W.First.Blk, W.First.Slot + PopCount(NonLeafMask(W.Word) & ((1u << I) - 1u))};
    }
    float WeightOf(NodeRef R) const { return T.E.Weights ? T.S.Blocks[R.Blk]->Weight[R.Slot] : 0.f; }

    // Records a removed leaf box (for the normals of the neighbours it exposes).
    // (Four appends: their growth is the only out-of-line part.)
    void Removed(int32_t X, int32_t Y, int32_t Z, int32_t H)
    {
        if (!RemovedBoxes) return;
        Vec<int32_t>& B = *RemovedBoxes;
        B.push_back(X);
        B.push_back(Y);
        B.push_back(Z);
        B.push_back(H);
    }
    // Frees everything below the stored node R (not R's own slot) and counts its voxels; Remove:
    // the node's box at (X, Y, Z) is being emptied (its leaves are recorded).
    uint64_t FreeSubtree(NodeRef R, uint32_t Level, bool Remove = false, int32_t X = 0, int32_t Y = 0, int32_t Z = 0)
    {
        uint32_t W = T.S.Node(R);
        uint32_t H = MaxDepth - Level - 1;
        uint64_t Count = uint64_t(PopCount(LeafMask(W))) << (3 * H);
        const int32_t Side = int32_t(1) << H;
        if (Remove && RemovedBoxes)
            for (uint32_t M = LeafMask(W); M; M &= M - 1)
            {
                const uint32_t I = LowBit32(M);
                Removed(X + int32_t(I & 1) * Side, Y + int32_t(I >> 1 & 1) * Side, Z + int32_t(I >> 2) * Side, Side);
            }
        uint32_t NL = NonLeafMask(W);
        if (NL)
        {
            NodeRef C = T.S.FirstChildOf(R, W);
            uint32_t K = PopCount(NL);
            for (uint32_t I = 0, M = NL; I < K; ++I, M &= M - 1)
            {
                const uint32_t O = LowBit32(M);
                Count += FreeSubtree(NodeRef{C.Blk, C.Slot + I}, Level + 1, Remove, X + int32_t(O & 1) * Side,
                                     Y + int32_t(O >> 1 & 1) * Side, Z + int32_t(O >> 2) * Side);
            }
            T.FreeLater(kFreeNodes, C.Blk, C.Slot, K);
            if (IsFar(W)) T.FreeLater(kFreeFar, R.Blk, ChildPtr(W), 1);
        }
        return Count; // (R's records go with its slot, which its parent's new array leaves out)
    }
    // Frees an existing node's own storage (its child array must already be empty or freed).
    void FreeOwn(const EditedNode& W, bool ArrayToo)
    {
        if (ArrayToo && NonLeafMask(W.Word)) T.FreeLater(kFreeNodes, W.First.Blk, W.First.Slot, PopCount(NonLeafMask(W.Word)));
        if (IsFar(W.Word) && NonLeafMask(W.Word)) T.FreeLater(kFreeFar, W.Self.Blk, ChildPtr(W.Word), 1);
    }

    uint32_t MovedWord(NodeRef From, uint32_t ToBlk) { return T.MovedWord(From, ToBlk); }
    // The word of a created node placed in block Blk (Kids: its run, when it has stored children).
    uint32_t CreatedWord(uint32_t Blk, uint32_t Leaf, uint32_t Occ, NodeRef Kids)
    {
        return Occ & ~Leaf & 0xFFu ? T.Encode(Blk, Leaf, Occ, Kids, kNone) : MakeNode(Leaf, Occ, 0, false);
    }
    uint32_t PlacedWord(const NodeOutcome& R, uint32_t Blk) { return CreatedWord(Blk, R.Leaf, R.Occ, R.Kids); }
    // Moves the stored node at From (its word and records already current) to the new slot To,
    // with its attribute records (into To's group, group_records.h) and weight.
    void Move(NodeRef From, NodeRef To)
    {
        const uint32_t W = T.S.Blocks[From.Blk]->Entries[From.Slot];
        VoxelAttrs Rec[8];
        if (T.Attrs)
            for (uint32_t M = OccupiedMask(W); M; M &= M - 1) Rec[LowBit32(M)] = T.GetRec(From, LowBit32(M));
        T.SetNode(To, MovedWord(From, To.Blk));
        if (T.Attrs)
        {
            for (uint32_t M = OccupiedMask(W); M; M &= M - 1) T.SetRec(To, LowBit32(M), Rec[LowBit32(M)]);
            T.SetWeight(To, WeightOf(From));
        }
    }
    // Stores the created node R at the new slot To, with its attribute records and weight.
    void Place(const NodeOutcome& R, NodeRef To)
    {
        T.SetNode(To, PlacedWord(R, To.Blk));
        if (T.Attrs)
        {
            uint32_t Rank = 0;
            for (uint32_t M = R.Occ; M; M &= M - 1) T.SetRec(To, LowBit32(M), R.Recs[Rank++]);
            T.SetWeight(To, R.Weight);
        }
    }

    // A node the edit creates in a geometry scene, covering [X, X + 2H)^3 at depth Level: below an
    // empty octant an Add cuts (Full false), or a leaf a Remove cuts (Full true). Nothing is
    // stored below it, so the shape alone decides it: what Visit would make of a created node,
    // without the per-octant bookkeeping of an existing one (covered octants are set or cleared
    // as masks; only cut ones recurse). Out: kSame, kEmpty, kLeaf or kCreated (Leaf, Occ, Kids).
    struct FreshNode
    {
        Outcome K;
        uint32_t Leaf, Occ;
        NodeRef Kids;
    };
    // Fresh for a node whose octants are voxels, [X, X + 2)^3: each is covered or outside, and
    // nothing below it is stored.
    SBR_EDIT_INLINE void FreshVoxels(int32_t X, int32_t Y, int32_t Z, bool Full, FreshNode& Out)
    {
        const uint32_t Cover = Sh.Split(X, Y, Z, 1, Sh.Octants(X, Y, Z, 1)).Cover;
        Changed += PopCount(Cover);
        Delta += Full ? -int64_t(PopCount(Cover)) : int64_t(PopCount(Cover));
        if (Full && RemovedBoxes)
            for (uint32_t M = Cover; M; M &= M - 1)
            {
                const uint32_t I = LowBit32(M);
                Removed(X + int32_t(I & 1), Y + int32_t(I >> 1 & 1), Z + int32_t(I >> 2), 1);
            }
        Out.Leaf = Out.Occ = Full ? 0xFFu & ~Cover : Cover;
        Out.Kids = NodeRef{0, 0};
        Out.K = !Cover ? kSame : !Out.Occ ? kEmpty : Out.Leaf == 0xFFu ? kLeaf : kCreated;
    }
    void Fresh(uint32_t Level, int32_t X, int32_t Y, int32_t Z, int32_t H, uint32_t Hint, bool Full, FreshNode& Out)
    {
        const uint32_t HLog = MaxDepth - Level - 1; // octant side 2^HLog == H
        const Masks Cl = Sh.Split(X, Y, Z, H, Sh.Octants(X, Y, Z, H));
        const uint64_t Voxels = uint64_t(PopCount(Cl.Cover)) << (3 * HLog);
        Changed += Voxels;
        uint32_t Leaf, Occ, Touched = Cl.Cover;
        if (Full)
        {
            Delta -= int64_t(Voxels);
            Leaf = Occ = 0xFFu & ~Cl.Cover;
            if (RemovedBoxes)
                for (uint32_t M = Cl.Cover; M; M &= M - 1)
                {
                    const uint32_t I = LowBit32(M);
                    Removed(X + int32_t(I & 1) * H, Y + int32_t(I >> 1 & 1) * H, Z + int32_t(I >> 2) * H, H);
                }
        }
        else
        {
            Delta += int64_t(Voxels);
            Leaf = Occ = Cl.Cover;
        }
        FreshNode Kid[8];
        if (Cl.Part)
        {
            const uint32_t Need = std::min<uint32_t>(8 * HLog, kEntriesPerBlock / 2);
            for (uint32_t M = Cl.Part; M; M &= M - 1)
            {
                const uint32_t I = LowBit32(M), Bit = 1u << I;
                const int32_t CX = X + int32_t(I & 1) * H, CY = Y + int32_t(I >> 1 & 1) * H, CZ = Z + int32_t(I >> 2) * H;
                FreshNode& K = Kid[I];
                if (HLog == 1) FreshVoxels(CX, CY, CZ, Full, K); // most created nodes: no call, no block
                else Fresh(Level + 1, CX, CY, CZ, H / 2, T.BranchBlock(Hint, Need), Full, K);
                switch (K.K)
                {
                case kSame: continue;
                case kEmpty: Leaf &= ~Bit; Occ &= ~Bit; break;
                case kLeaf: Leaf |= Bit; Occ |= Bit; break;
                default: Leaf &= ~Bit; Occ |= Bit; break;
                }
                Touched |= Bit;
            }
        }
        Out.K = !Touched ? kSame : !Occ ? kEmpty : Leaf == 0xFFu ? kLeaf : kCreated;
        Out.Leaf = Leaf;
        Out.Occ = Occ;
        Out.Kids = NodeRef{0, 0};
        const uint32_t NL = Occ & ~Leaf & 0xFFu;
        if (Out.K != kCreated || !NL) return;
        const uint32_t K = PopCount(NL);
        const NodeRef Arr = T.AllocNodes(Hint, K);
        uint32_t Words[8], Rank = 0;
        for (uint32_t M = NL; M; M &= M - 1)
        {
            const FreshNode& C = Kid[LowBit32(M)];
            Words[Rank++] = CreatedWord(Arr.Blk, C.Leaf, C.Occ, C.Kids);
        }
        T.SetNodes(Arr, Words, K);
        Out.Kids = Arr;
    }

    // Edits the node W covering [X, X + 2H)^3 at depth Level; Hint: the block to place new runs in.
    void Visit(EditedNode& W, uint32_t Level, int32_t X, int32_t Y, int32_t Z, int32_t H, uint32_t Hint, bool Root, NodeOutcome& Out)
    {
        // A pass that captured a scratch's worth of groups lays them out here, where no capture
        // is being read or written (the pass keeps records by value): the scratch is reused
        // instead of growing with the pass, and a group written again is captured again, from
        // its new run (group_records.h).
        if (T.Attrs && T.E.Groups.Full()) T.Relay();
        const uint32_t HLog = MaxDepth - Level - 1; // octant side 2^HLog == H
        NewState N;
        N.Leaf = W.Leaf;
        N.Occ = W.Occ;
        N.Touched = N.Created = 0;
        if (T.Attrs)
            for (uint32_t I = 0; I < 8; ++I) N.Rec[I] = W.Rec[I];
        // Left unset (Visit fills each one it uses): most of the eight are never read, and their
        // attribute records never in a geometry scene.
        union Kids
        {
            NodeOutcome R[8];
            Kids() {}
        } KidStore;
        NodeOutcome* const Kid = KidStore.R;
        const uint32_t ChildHint = W.Exists ? W.Self.Blk : Hint;
        const uint32_t Candidates = Sh.Octants(X, Y, Z, H);
        Cls Class[8];
        Sh.Children(X, Y, Z, H, Candidates, Class);
        for (uint32_t M = Candidates; M; M &= M - 1)
        {
            const uint32_t I = LowBit32(M);
            const int32_t CX = X + int32_t(I & 1) * H, CY = Y + int32_t(I >> 1 & 1) * H, CZ = Z + int32_t(I >> 2) * H;
            const Cls C = Class[I];
            if (C == kOutside) continue;
            if constexpr (CopiesSubtrees<Shape>)
                if (C == kCopy && (Sh.CopyOver || !(W.Occ >> I & 1u)))
                {
                    EditCopied(W, N, Kid[I], I, Level, CX, CY, CZ, H, ChildHint);
                    continue;
                } // else cut: descended into below
            if (C == kCovered && (P.Operation != kPaint || (W.Leaf >> I & 1u) || !(W.Occ >> I & 1u)))
                EditCovered(W, N, I, Level, CX, CY, CZ, H);
            else // cut, or a stored node a paint covers
                EditBelow(W, N, Kid[I], I, Level, CX, CY, CZ, H, ChildHint);
        }
        if (!N.Touched)
        {
            Out.K = kSame;
            return;
        }
        if (!Root && Collapses(W, N, Out)) return;
        const uint32_t OldNL = W.Exists ? NonLeafMask(W.Word) : 0u;
        const uint32_t NL = N.Occ & ~N.Leaf & 0xFFu;
        const bool Realloc = NL != OldNL || N.Created != 0;
        NodeRef Arr = W.Exists ? W.First : NodeRef{0, 0};
        if (Realloc && NL) Arr = StoreChildren(W, N, Kid, NL, ChildHint);
        if (Realloc && OldNL) T.FreeLater(kFreeNodes, W.First.Blk, W.First.Slot, PopCount(OldNL));
        Out.V = VoxelAttrs{};
        Out.Weight = T.Attrs ? Summary(W, N, HLog, Out.V) : 0.f;
        if (!W.Exists)
        {
            Out.K = kCreated;
            Out.Leaf = N.Leaf;
            Out.Occ = N.Occ;
            Out.Kids = Arr;
            if (T.Attrs)
            {
                uint32_t Rank = 0;
                for (uint32_t I = 0; I < 8; ++I)
                    if (N.Occ >> I & 1u) Out.Recs[Rank++] = N.Rec[I];
            }
            return;
        }
        UpdateInPlace(W, N, Arr, NL, OldNL, Realloc, Out.Weight);
        Out.K = kInPlace;
    }

    // Octant I (at CX, CY, CZ, side H) of W, which the shape covers: an add or a remove sets or
    // clears it whole (what was stored below is freed), a paint repaints it when it is a leaf.
    SBR_EDIT_INLINE void EditCovered(const EditedNode& W, NewState& N, uint32_t I, uint32_t Level, int32_t CX, int32_t CY, int32_t CZ,
                                     int32_t H)
    {
        const uint32_t Bit = 1u << I;
        const bool Occ = W.Occ & Bit, Leaf = W.Leaf & Bit;
        const uint64_t V = uint64_t(1) << (3 * (MaxDepth - Level - 1));
        const VoxelAttrs Old = T.Attrs && Occ ? W.Rec[I] : VoxelAttrs{};
        if (P.Operation == kAdd)
        {
            const VoxelAttrs NV = T.Attrs ? P.Apply(Old, CX, CY, CZ, H) : VoxelAttrs{};
            if (Occ && Leaf && NV == Old) return;
            if (P.ExactCount && Occ && T.Attrs) Changed += Leaf ? V : Differing(ChildOf(W, I), Level + 1, NV);
            const uint64_t Had = !Occ ? 0 : Leaf ? V : FreeSubtree(ChildOf(W, I), Level + 1);
            Changed += V - Had;
            Delta += int64_t(V - Had);
            N.Leaf |= Bit;
            N.Occ |= Bit;
            N.Rec[I] = NV;
        }
        else if (P.Operation == kRemove)
        {
            if (!Occ) return;
            if (Leaf) Removed(CX, CY, CZ, H);
            const uint64_t Had = Leaf ? V : FreeSubtree(ChildOf(W, I), Level + 1, true, CX, CY, CZ);
            Changed += Had;
            Delta -= int64_t(Had);
            N.Leaf &= ~Bit;
            N.Occ &= ~Bit;
        }
        else // paint: a leaf (or nothing)
        {
            if (!Occ || !T.Attrs) return;
            const VoxelAttrs NV = P.Apply(Old, CX, CY, CZ, H);
            if (NV == Old) return;
            N.Rec[I] = NV;
            Changed += V;
        }
        N.Touched |= Bit;
    }

    // Octant I (at CX, CY, CZ, side H) of W, which the shape cuts (or a stored node a paint
    // covers): its node, stored or created, is edited by Visit; R receives what became of it. In a
    // geometry scene, a node created below an empty octant (add) or a leaf (remove) comes from
    // Fresh instead.
    SBR_EDIT_INLINE void EditBelow(const EditedNode& W, NewState& N, NodeOutcome& R, uint32_t I, uint32_t Level, int32_t CX, int32_t CY,
                                   int32_t CZ, int32_t H, uint32_t ChildHint)
    {
        const uint32_t Bit = 1u << I, HLog = MaxDepth - Level - 1;
        const bool Occ = W.Occ & Bit, Leaf = W.Leaf & Bit;
        const VoxelAttrs Old = T.Attrs && Occ ? W.Rec[I] : VoxelAttrs{};
        const uint32_t Need = std::min<uint32_t>(8 * HLog, kEntriesPerBlock / 2);
        union CWork
        {
            EditedNode W;
            CWork() {}
        } CWStore; // (as Kid in Visit: Load or the branch below sets what is read)
        EditedNode& CW = CWStore.W;
        if (Occ && !Leaf)
        {
            Load(ChildOf(W, I), CW);
        }
        else
        {
            if (!Occ && P.Operation != kAdd) return;
            if (Occ && P.Operation != kRemove && P.Uniform && (!T.Attrs || P.Apply(Old, CX, CY, CZ, H) == Old)) return;
            if (!CopiesSubtrees<Shape> && !T.Attrs && P.Operation == (Occ ? kRemove : kAdd)) // geometry: the builder makes the created node
            {
                FreshNode B;
                Fresh(Level + 1, CX, CY, CZ, H / 2, T.BranchBlock(ChildHint, Need), Occ, B);
                R.K = B.K;
                R.V = VoxelAttrs{};
                R.Weight = 0;
                R.Leaf = B.Leaf;
                R.Occ = B.Occ;
                R.Kids = B.Kids;
                if (B.K == kSame) return;
                N.Touched |= Bit;
                N.Leaf = B.K == kLeaf ? N.Leaf | Bit : N.Leaf & ~Bit;
                N.Occ = B.K == kEmpty ? N.Occ & ~Bit : N.Occ | Bit;
                if (B.K == kCreated) N.Created |= Bit;
                return;
            }
            CW.Exists = false;
            CW.Self = CW.First = NodeRef{0, 0};
            CW.Word = 0;
            CW.Leaf = CW.Occ = Occ ? 0xFFu : 0u;
            if (T.Attrs)
                for (uint32_t K = 0; K < 8; ++K) CW.Rec[K] = Old;
        }
        Visit(CW, Level + 1, CX, CY, CZ, H / 2, CW.Exists ? ChildHint : T.BranchBlock(ChildHint, Need), false, R);
        switch (R.K)
        {
        case kSame: break;
        case kEmpty:
            N.Leaf &= ~Bit;
            N.Occ &= ~Bit;
            N.Touched |= Bit;
            break;
        case kLeaf:
            N.Leaf |= Bit;
            N.Occ |= Bit;
            N.Rec[I] = R.V;
            N.Touched |= Bit;
            break;
        case kInPlace:
            N.Rec[I] = R.V;
            N.KidW[I] = R.Weight;
            N.Touched |= Bit;
            break;
        case kCreated:
            N.Leaf &= ~Bit;
            N.Occ |= Bit;
            N.Rec[I] = R.V;
            N.KidW[I] = R.Weight;
            N.Created |= Bit;
            N.Touched |= Bit;
            break;
        }
    }

    // The voxels below the stored node R (of depth Level) whose attributes differ from V.
    uint64_t Differing(NodeRef R, uint32_t Level, VoxelAttrs V)
    {
        const uint32_t Wd = T.S.Node(R), H = MaxDepth - Level - 1;
        uint64_t Count = 0;
        for (uint32_t I = 0; I < 8; ++I)
        {
            if (!(OccupiedMask(Wd) >> I & 1u)) continue;
            if (LeafMask(Wd) >> I & 1u)
            {
                if (T.GetRec(R, I) != V) Count += uint64_t(1) << (3 * H);
            }
            else
                Count += Differing(T.S.Child(R, I), Level + 1, V);
        }
        return Count;
    }

    // Octant I (at CX, CY, CZ, side H) of W lines up with a stored node of the pasted scene: when
    // they differ, what W held there is freed and the node's subtree is copied (R says what it is).
    void EditCopied(const EditedNode& W, NewState& N, NodeOutcome& R, uint32_t I, uint32_t Level, int32_t CX, int32_t CY, int32_t CZ,
                    int32_t H, uint32_t ChildHint)
    {
        if constexpr (CopiesSubtrees<Shape>)
        {
            const uint32_t Bit = 1u << I;
            const bool Occ = W.Occ & Bit, Leaf = W.Leaf & Bit;
            const NodeRef From = Sh.SourceNode(CX, CY, CZ, H);
            RegionSide Old;
            Old.K = !Occ ? RegionSide::kEmpty : Leaf ? RegionSide::kLeaf : RegionSide::kNode;
            if (T.Attrs && Occ) Old.V = W.Rec[I];
            if (Occ && !Leaf) Old.R = ChildOf(W, I);
            const uint64_t D = DiffRegion(T.S, Old, *Sh.R, From, CX, CY, CZ, H, T.Attrs, RemovedBoxes);
            if (!D) return;
            Changed += D;
            if (Occ && !Leaf) FreeSubtree(Old.R, Level + 1);
            CopyNode(From, MaxDepth - Level - 2, ChildHint, R);
            N.Touched |= Bit;
            N.Occ |= Bit;
            N.Rec[I] = R.V;
            if (R.K == kLeaf)
            {
                N.Leaf |= Bit;
                return;
            }
            N.Leaf &= ~Bit;
            N.KidW[I] = R.Weight;
            N.Created |= Bit;
        }
    }

    // A created copy of the pasted scene's stored node From, whose octants have side 2^HLog: its
    // children's subtrees are copied first (their runs taken near Hint), then its own run; Out is
    // kCreated, or kLeaf where the destination's attributes make eight equal leaves.
    void CopyNode(NodeRef From, uint32_t HLog, uint32_t Hint, NodeOutcome& Out)
    {
        const RegionSource& Rs = *Sh.R;
        const sbr_svo& Src = *Rs.Src;
        const uint32_t Wd = Src.Node(From);
        uint32_t Leaf = LeafMask(Wd);
        const uint32_t Occ = OccupiedMask(Wd);
        union Kids
        {
            NodeOutcome R[8];
            Kids() {}
        } KidStore;
        NodeOutcome* const Kid = KidStore.R;
        VoxelAttrs Rec[8];
        const NodeRef First = NonLeafMask(Wd) ? Src.FirstChildOf(From, Wd) : NodeRef{0, 0};
        uint32_t Rank = 0;
        for (uint32_t M = Occ; M; M &= M - 1)
        {
            const uint32_t I = LowBit32(M);
            if (Leaf >> I & 1u)
            {
                if (T.Attrs) Rec[I] = Rs.Map(From, I);
                continue;
            }
            CopyNode(NodeRef{First.Blk, First.Slot + Rank++}, HLog - 1, Hint, Kid[I]);
            Rec[I] = Kid[I].V;
            if (Kid[I].K == kLeaf) Leaf |= 1u << I;
        }
        bool Same = Leaf == 0xFFu;
        for (uint32_t I = 1; Same && T.Attrs && I < 8; ++I) Same = Rec[I] == Rec[0];
        if (Same)
        {
            Out.K = kLeaf;
            Out.V = Rec[0];
            return;
        }
        const uint32_t NL = Occ & ~Leaf & 0xFFu;
        Out.K = kCreated;
        Out.Leaf = Leaf;
        Out.Occ = Occ;
        Out.Kids = NodeRef{0, 0};
        uint32_t J = 0;
        if (NL)
        {
            const uint32_t K = PopCount(NL);
            const NodeRef Arr = T.AllocNodes(Hint, K);
            uint32_t Words[8];
            for (uint32_t M = NL; M; M &= M - 1, ++J)
            {
                const uint32_t I = LowBit32(M);
                if (T.Attrs) Place(Kid[I], NodeRef{Arr.Blk, Arr.Slot + J});
                else Words[J] = PlacedWord(Kid[I], Arr.Blk);
            }
            if (!T.Attrs) T.SetNodes(Arr, Words, K);
            Out.Kids = Arr;
        }
        Out.V = VoxelAttrs{};
        Out.Weight = 0;
        if (!T.Attrs) return;
        AttrSum A;
        J = 0;
        for (uint32_t M = Occ; M; M &= M - 1)
        {
            const uint32_t I = LowBit32(M);
            const float Wi = Leaf >> I & 1u ? OctantVoxels(HLog) : Kid[I].Weight;
            Out.Weight += Wi;
            A.Add(T.S, Wi, Rec[I]);
            Out.Recs[J++] = Rec[I];
        }
        Out.V = SummaryOf(T.S, A);
    }

    // A node (not the root) left empty, or with eight leaves of equal attributes, becomes its
    // parent's empty octant or leaf: its storage is freed and Out says so (true).
    SBR_EDIT_INLINE bool Collapses(const EditedNode& W, const NewState& N, NodeOutcome& Out)
    {
        if (!N.Occ)
        {
            if (W.Exists) FreeOwn(W, true);
            Out.K = kEmpty;
            return true;
        }
        if (N.Leaf != 0xFFu) return false;
        if (T.Attrs)
            for (uint32_t I = 1; I < 8; ++I)
                if (N.Rec[I] != N.Rec[0]) return false;
        if (W.Exists) FreeOwn(W, true);
        Out.K = kLeaf;
        Out.V = N.Rec[0];
        return true;
    }

    // A new child array for the octants NL (stored children): moved children re-encoded for it,
    // created ones placed (attributes and weights go with them); returns it.
    SBR_EDIT_INLINE NodeRef StoreChildren(const EditedNode& W, const NewState& N, const NodeOutcome* Kid, uint32_t NL, uint32_t ChildHint)
    {
        const uint32_t K = PopCount(NL);
        const NodeRef Arr = T.AllocNodes(ChildHint, K);
        uint32_t Rank = 0;
        if (!T.Attrs) // geometry: the run's words, then one write of the run
        {
            uint32_t Words[8];
            for (uint32_t M = NL; M; M &= M - 1)
            {
                const uint32_t I = LowBit32(M);
                Words[Rank++] = N.Created >> I & 1u ? PlacedWord(Kid[I], Arr.Blk) : MovedWord(ChildOf(W, I), Arr.Blk);
            }
            T.SetNodes(Arr, Words, K);
        }
        else
            for (uint32_t M = NL; M; M &= M - 1)
            {
                const uint32_t I = LowBit32(M);
                const NodeRef To{Arr.Blk, Arr.Slot + Rank++};
                if (N.Created >> I & 1u) Place(Kid[I], To);
                else Move(ChildOf(W, I), To);
            }
        return Arr;
    }

    // Attribute scenes: the node's weight (voxels below it), returned, and its summary V for the
    // parent's record.
    SBR_EDIT_INLINE float Summary(const EditedNode& W, const NewState& N, uint32_t HLog, VoxelAttrs& V)
    {
        float Weight = 0;
        AttrSum A;
        for (uint32_t I = 0; I < 8; ++I)
        {
            if (!(N.Occ >> I & 1u)) continue;
            float Wi;
            if (N.Leaf >> I & 1u) Wi = OctantVoxels(HLog);
            else if (N.Touched >> I & 1u) Wi = N.KidW[I];
            else Wi = WeightOf(ChildOf(W, I));
            Weight += Wi;
            A.Add(T.S, Wi, N.Rec[I]);
        }
        V = SummaryOf(T.S, A);
        return Weight;
    }

    // The stored node W takes its new state where it is: its word (child array Arr for the
    // octants NL; Realloc: a new one), its attribute records (a new run when its set of occupied
    // octants changed) and its weight.
    SBR_EDIT_INLINE void UpdateInPlace(const EditedNode& W, const NewState& N, NodeRef Arr, uint32_t NL, uint32_t OldNL, bool Realloc,
                                       float Weight)
    {
        uint32_t Word;
        const uint32_t OldFar = IsFar(W.Word) && OldNL ? ChildPtr(W.Word) : kNone;
        if (!NL)
        {
            if (OldFar != kNone) T.FreeLater(kFreeFar, W.Self.Blk, OldFar, 1);
            Word = MakeNode(N.Leaf, N.Occ, 0, false);
        }
        else if (Realloc || !OldNL)
            Word = T.Encode(W.Self.Blk, N.Leaf, N.Occ, Arr, OldFar);
        else
            Word = (W.Word & ~(SBR_NODE_LEAF_MASK | SBR_NODE_OCCUPIED_MASK)) | MakeNode(N.Leaf, N.Occ, 0, false);
        if (Word != W.Word) T.SetNode(W.Self, Word); // a new occupancy captures the node's group first
        if (!T.Attrs) return;
        for (uint32_t M = N.Occ; M; M &= M - 1)
        {
            const uint32_t I = LowBit32(M);
            if (N.Occ != W.Occ || N.Rec[I] != W.Rec[I]) T.SetRec(W.Self, I, N.Rec[I]);
        }
        T.SetWeight(W.Self, Weight);
    }

    // One pass from the root; the root's own attributes follow its summary.
    void Run()
    {
        EditedNode W;
        Load(T.S.Root, W);
        NodeOutcome R;
        int32_t Half = int32_t(1) << (MaxDepth - 1);
        Visit(W, 0, 0, 0, 0, Half, T.S.Root.Blk, true, R);
        if (T.Attrs) T.Relay(); // every group in one run again before anything else reads the records
        if (R.K == kInPlace && T.Attrs)
        {
            if (T.S.HasColour) T.S.RootAttr[0] = R.V.C;
            if (T.S.HasNormal) T.S.RootAttr[1] = R.V.N;
            if (T.User) // (a scene left empty shows the defaults)
            {
                const ValueRows& Vr = T.E.Values;
                for (uint32_t C = 0; C < Vr.Channels(); ++C)
                {
                    ChannelValue& Root = T.S.Channels->Root[T.S.Channels->Builtins + C];
                    if (R.V.U) std::memcpy(Root.Bytes, Vr.Bytes(R.V.U) + Vr.Offset(C), ValueBytes(Vr.ChannelOf(C)));
                    else Root = Vr.ChannelOf(C).Default;
                }
            }
            T.E.RootChanged = 1;
        }
    }
};

} // namespace

template <typename Shape>
void RunShape(Transaction& T, const Shape& Sh, const Painter& P, uint64_t* Changed, Vec<int32_t>* RemovedBoxes)
{
    Engine<Shape> En(T, Sh, P);
    En.RemovedBoxes = RemovedBoxes;
    En.Run();
    if (Changed) *Changed += En.Changed;
}

template <typename Shape>
void RunBrush(Transaction& T, const Shape& Sh, const Painter& P, uint64_t* Changed)
{
    const bool Normals = P.Operation == kRemove && T.S.HasNormal && T.E.NeighbourNormals;
    T.E.RemovedBoxes.clear();
    uint64_t K = 0;
    RunShape(T, Sh, P, &K, Normals ? &T.E.RemovedBoxes : nullptr);
    *Changed += K;
    if (Normals && K) RefreshExposed(T);
}

template void RunShape(Transaction&, const PointShape&, const Painter&, uint64_t*, Vec<int32_t>*);
template void RunShape(Transaction&, const VoxelSetShape&, const Painter&, uint64_t*, Vec<int32_t>*);
template void RunShape(Transaction&, const SphereShape&, const Painter&, uint64_t*, Vec<int32_t>*);
template void RunShape(Transaction&, const BoxShape&, const Painter&, uint64_t*, Vec<int32_t>*);
template void RunShape(Transaction&, const SourceShape&, const Painter&, uint64_t*, Vec<int32_t>*);
template void RunBrush(Transaction&, const PointShape&, const Painter&, uint64_t*);
template void RunBrush(Transaction&, const VoxelSetShape&, const Painter&, uint64_t*);
template void RunBrush(Transaction&, const SphereShape&, const Painter&, uint64_t*);
template void RunBrush(Transaction&, const BoxShape&, const Painter&, uint64_t*);

} // namespace sbr
