// Dynamic edits: single voxels and brushes (report sections 4.2 to 4.4).
//
// One recursive engine serves every edit. It visits only the octants a shape touches; an octant
// the shape covers becomes a (coarse) leaf or empty at once, one it cuts is descended into,
// splitting a coarse leaf into eight when needed. On the way back up, a node whose eight children
// are leaves with the same attributes merges into a leaf of its parent, and an empty node
// disappears. A node whose set of stored children changes gets a new sibling array (report
// 4.4): in its own block when a run is free there, else in another block behind a far pointer;
// every moved child is re-encoded for its new place (near only when its own children share the
// new block) and its attribute run moves with it. Orphaned runs go to per-block free lists.
#include "core/bits.h"
#include "edit/allocator.h"
#include "edit/edit.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

// The engine's small per-node helpers, which the compiler leaves out of line in this file.
#if defined(__GNUC__)
#define SBR_EDIT_INLINE SBR_ALWAYS_INLINE
#else
#define SBR_EDIT_INLINE inline
#endif

namespace sbr {

void Sum::Add(const sbr_svo& S, double Weight, Val V)
{
    W += Weight;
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

Val Summarise(const sbr_svo& S, const Sum& A)
{
    Val V;
    SummariseAttributes(A.W, A.C, A.N, S.HasColour, S.HasNormal, V.C, V.N);
    return V;
}

EditState& GetEditState(sbr_svo& S)
{
    if (!S.Edit)
    {
        void* P = S.Mem.Allocate(sizeof(EditState), alignof(EditState));
        S.Edit = new (P) EditState(&S.Mem);
        S.Edit->AllocBlock = S.Blocks.empty() ? kNone : uint32_t(S.Blocks.size() - 1);
        S.Edit->Used = UsedSlots(S);
        S.Edit->Waste = WastedSlots(S);
    }
    return *S.Edit;
}

void DestroyEditState(sbr_svo& S) noexcept
{
    if (!S.Edit) return;
    S.Edit->~EditState();
    S.Mem.Release(S.Edit, sizeof(EditState));
    S.Edit = nullptr;
}

size_t EditStateBytes(const sbr_svo& S) noexcept
{
    if (!S.Edit) return 0;
    const EditState& E = *S.Edit;
    return sizeof(EditState) + E.Log.capacity() * sizeof(EditState::LogEntry) + E.Snaps.capacity() * sizeof(EditState::Snap) +
           E.Frees.capacity() * sizeof(EditState::Pending) + E.Changed.capacity() * sizeof(uint32_t) +
           E.RemovedBoxes.capacity() * sizeof(int32_t) +
           E.Cells.Ref.capacity() * sizeof(uint32_t);
}

namespace {

enum : uint32_t { kLogNode, kLogFarBlk, kLogFarOff, kLogBase, kLogRec, kLogWeight };
enum : uint32_t { kFreeNodes, kFreeFar, kFreeRecs };

// ---- the transaction ----------------------------------------------------------------------
struct Txn
{
    sbr_svo& S;
    EditState& E;
    const bool Attrs;
    const uint32_t RecWords; // 32-bit words per attribute record

    Txn(sbr_svo& Scene, EditState& State)
        : S(Scene), E(State), Attrs(Scene.AttrStride != 0), RecWords(Scene.AttrStride / 4)
    {
        ++E.Epoch;
        if (E.Epoch == 0) // wrapped: no block may look touched
        {
            for (Block* B : S.Blocks) B->Edit.Epoch = 0;
            E.Epoch = 1;
        }
        E.Log.clear();
        E.Snaps.clear();
        E.Frees.clear();
        E.SnapBlocks = S.Blocks.size();
        E.SnapChanged = E.Changed.size();
        E.SnapRoot = S.Root;
        E.SnapRootAttr[0] = S.RootAttr[0];
        E.SnapRootAttr[1] = S.RootAttr[1];
        E.SnapAllocBlock = E.AllocBlock;
        E.SnapRootChanged = E.RootChanged;
        E.SnapUsed = E.Used;
        E.SnapWaste = E.Waste;
    }

    // Snapshots a block the first time the edit touches it (the check inline: it precedes every write).
    SBR_EDIT_INLINE void Touch(uint32_t Blk)
    {
        if (S.Blocks[Blk]->Edit.Epoch != E.Epoch) Snapshot(Blk);
    }
    void Snapshot(uint32_t Blk)
    {
        Block* B = S.Blocks[Blk];
        E.Snaps.push_back(EditState::Snap{Blk, B->NextFreeSlot, B->Edit, B->FarPtrs.size(), B->AttrBase.size(),
                                          B->Weight.size(), B->AttrRecords.size()});
        B->Edit.Epoch = E.Epoch;
        B->Edit.SnapSlots = B->NextFreeSlot;
        B->Edit.SnapFar = uint32_t(B->FarPtrs.size());
        B->Edit.SnapRecs = uint32_t(B->AttrRecords.size());
    }
    void List(uint32_t Blk) { ListChanged(S, E, Blk); }
    static void Widen(DirtyRanges& R, uint32_t Lo, uint32_t Hi) { WidenRange(R, Lo, Hi); }
    void Log(uint32_t Kind, uint32_t Blk, uint32_t Index, uint32_t Old) { E.Log.push_back(EditState::LogEntry{Kind, Blk, Index, Old}); }

    void SetNode(NodeRef R, uint32_t V, bool Dirty = true)
    {
        Touch(R.Blk);
        Block* B = S.Blocks[R.Blk];
        if (Dirty)
        {
            List(R.Blk);
            Widen(B->Edit.DirtyNodes, R.Slot, R.Slot + 1);
        }
        if (R.Slot < B->Edit.SnapSlots) Log(kLogNode, R.Blk, R.Slot, B->Entries[R.Slot]);
        B->Entries[R.Slot] = V;
    }
    // K consecutive node words at R (a run just taken): one snapshot, change-list and range
    // update for the run, undo entries only for the slots that existed before the edit.
    void SetNodes(NodeRef R, const uint32_t* V, uint32_t K)
    {
        Touch(R.Blk);
        Block* B = S.Blocks[R.Blk];
        List(R.Blk);
        Widen(B->Edit.DirtyNodes, R.Slot, R.Slot + K);
        for (uint32_t I = 0; I < K; ++I)
        {
            if (R.Slot + I < B->Edit.SnapSlots) Log(kLogNode, R.Blk, R.Slot + I, B->Entries[R.Slot + I]);
            B->Entries[R.Slot + I] = V[I];
        }
    }
    void SetFar(uint32_t Blk, uint32_t I, FarPtr F, bool Dirty = true)
    {
        Touch(Blk);
        Block* B = S.Blocks[Blk];
        if (Dirty)
        {
            List(Blk);
            Widen(B->Edit.DirtyFar, I, I + 1);
        }
        if (I < B->Edit.SnapFar) // existed before the edit
        {
            Log(kLogFarBlk, Blk, I, B->FarPtrs[I].BlkIndex);
            Log(kLogFarOff, Blk, I, B->FarPtrs[I].NodeOffset);
        }
        B->FarPtrs[I] = F;
    }
    void SetBase(NodeRef R, uint32_t V)
    {
        Touch(R.Blk);
        Block* B = S.Blocks[R.Blk];
        List(R.Blk);
        Widen(B->Edit.DirtyNodes, R.Slot, R.Slot + 1);
        if (R.Slot < B->Edit.SnapSlots) Log(kLogBase, R.Blk, R.Slot, B->AttrBase[R.Slot]);
        B->AttrBase[R.Slot] = V;
    }
    void SetWeight(NodeRef R, float W)
    {
        if (!E.Weights) return;
        Block* B = S.Blocks[R.Blk];
        Touch(R.Blk);
        uint32_t Old;
        std::memcpy(&Old, &B->Weight[R.Slot], 4);
        if (R.Slot < B->Edit.SnapSlots) Log(kLogWeight, R.Blk, R.Slot, Old);
        B->Weight[R.Slot] = W;
    }
    uint32_t* RecWord(uint32_t Blk, uint32_t Word) { return reinterpret_cast<uint32_t*>(S.Blocks[Blk]->AttrRecords.data()) + Word; }
    void SetRecWord(uint32_t Blk, uint32_t Word, uint32_t V, bool Dirty = true)
    {
        Touch(Blk);
        Block* B = S.Blocks[Blk];
        if (Dirty)
        {
            List(Blk);
            Widen(B->Edit.DirtyAttr, Word * 4, Word * 4 + 4);
        }
        if (size_t(Word) * 4 < B->Edit.SnapRecs) Log(kLogRec, Blk, Word, *RecWord(Blk, Word));
        *RecWord(Blk, Word) = V;
    }
    void SetRec(uint32_t Blk, uint32_t Rec, Val V)
    {
        uint32_t W0 = Rec * RecWords;
        if (S.HasColour) SetRecWord(Blk, W0 + S.ColourOffset / 4, V.C);
        if (S.HasNormal) SetRecWord(Blk, W0 + S.NormalOffset / 4, V.N);
    }
    Val GetRec(uint32_t Blk, uint32_t Rec)
    {
        Val V;
        const uint32_t* W = RecWord(Blk, Rec * RecWords);
        if (S.HasColour) V.C = W[S.ColourOffset / 4];
        if (S.HasNormal) V.N = W[S.NormalOffset / 4];
        return V;
    }

    // -- allocation (runs freed by this edit are not reused until it commits) --
    uint32_t NewBlock()
    {
        uint32_t B = S.NewBlock();
        S.Blocks[B]->Edit.Epoch = E.Epoch;
        S.Blocks[B]->Edit.SnapSlots = 0;
        S.Blocks[B]->Edit.SnapFar = 0;
        S.Blocks[B]->Edit.SnapRecs = 0;
        E.AllocBlock = B;
        return B;
    }
    // The allocator's hook (allocator.h): blocks are snapshotted before their first change and
    // the free-run links it overwrites are logged; limits are checked (full: kNone or a throw).
    struct UndoWrites
    {
        Txn& T;
        static constexpr bool kChecked = true;
        void Touch(uint32_t Blk) { T.Touch(Blk); }
        void NodeLink(Block&, uint32_t Blk, uint32_t Slot, uint32_t Word) { T.SetNode(NodeRef{Blk, Slot}, Word, false); }
        void RecordLink(Block&, uint32_t Blk, uint32_t Word, uint32_t V) { T.SetRecWord(Blk, Word, V, false); }
    };
    bool TryNodes(uint32_t Blk, uint32_t K, NodeRef& Out)
    {
        const uint32_t Slot = TakeNodes(*S.Blocks[Blk], Blk, E, K, Attrs, E.Weights, UndoWrites{*this});
        Out = NodeRef{Blk, Slot};
        return Slot != kNone;
    }
    // The block for a new branch of about Need slots: one that can take all of it, so that its
    // sibling arrays point to each other with near pointers.
    SBR_EDIT_INLINE uint32_t BranchBlock(uint32_t Hint, uint32_t Need)
    {
        if (Hint != kNone && S.Blocks[Hint]->NextFreeSlot + Need <= kEntriesPerBlock) return Hint;
        if (E.AllocBlock != kNone && S.Blocks[E.AllocBlock]->NextFreeSlot + Need <= kEntriesPerBlock) return E.AllocBlock;
        return NewBlock();
    }
    NodeRef AllocNodes(uint32_t Hint, uint32_t K)
    {
        NodeRef R;
        if (Hint != kNone && TryNodes(Hint, K, R)) return R;
        if (E.AllocBlock != kNone && E.AllocBlock != Hint && TryNodes(E.AllocBlock, K, R)) return R;
        uint32_t B = NewBlock();
        TryNodes(B, K, R);
        return R;
    }
    uint32_t AllocFar(uint32_t Blk) { return TakeFarSlot(*S.Blocks[Blk], Blk, UndoWrites{*this}); }
    uint32_t AllocRecs(uint32_t Blk, uint32_t K) { return TakeRecords(*S.Blocks[Blk], Blk, RecWords, K, UndoWrites{*this}); }
    void FreeLater(uint32_t Kind, uint32_t Blk, uint32_t Index, uint32_t Size)
    {
        if (Size) E.Frees.push_back(EditState::Pending{Kind, Blk, Index, Size});
    }

    // -- node words --
    // The word for a node in block Blk with children at C (OldFar: a far slot of Blk it may reuse).
    uint32_t Encode(uint32_t Blk, uint32_t Leaf, uint32_t Occ, NodeRef C, uint32_t OldFar)
    {
        if (C.Blk == Blk)
        {
            if (OldFar != kNone) FreeLater(kFreeFar, Blk, OldFar, 1);
            return MakeNode(Leaf, Occ, C.Slot, false);
        }
        uint32_t I = OldFar != kNone ? OldFar : AllocFar(Blk);
        SetFar(Blk, I, FarPtr{C.Blk, C.Slot});
        return MakeNode(Leaf, Occ, I, true);
    }

    void Commit()
    {
        for (const EditState::Pending& P : E.Frees)
        {
            Block* B = S.Blocks[P.Blk];
            if (P.Kind == kFreeNodes) PushFreeNodes(*B, E, P.Index, P.Size);
            else if (P.Kind == kFreeFar) PushFreeFar(*B, P.Index);
            else PushFreeRecs(*B, RecWords, P.Index, P.Size);
        }
        Clear();
    }
    void Clear()
    {
        E.Log.clear();
        E.Snaps.clear();
        E.Frees.clear();
        if (E.Log.capacity() > (size_t(1) << 16)) Vec<EditState::LogEntry>(HookAllocator<EditState::LogEntry>(&S.Mem)).swap(E.Log);
        if (E.Frees.capacity() > (size_t(1) << 16)) Vec<EditState::Pending>(HookAllocator<EditState::Pending>(&S.Mem)).swap(E.Frees);
    }
    void Rollback() noexcept
    {
        for (size_t I = E.Log.size(); I-- > 0;)
        {
            const EditState::LogEntry& L = E.Log[I];
            Block* B = S.Blocks[L.Blk];
            switch (L.Kind)
            {
            case kLogNode: B->Entries[L.Index] = L.Old; break;
            case kLogFarBlk: B->FarPtrs[L.Index].BlkIndex = L.Old; break;
            case kLogFarOff: B->FarPtrs[L.Index].NodeOffset = L.Old; break;
            case kLogBase: B->AttrBase[L.Index] = L.Old; break;
            case kLogRec: *RecWord(L.Blk, L.Index) = L.Old; break;
            case kLogWeight: std::memcpy(&B->Weight[L.Index], &L.Old, 4); break;
            }
        }
        for (size_t I = E.Snaps.size(); I-- > 0;)
        {
            const EditState::Snap& Sn = E.Snaps[I];
            Block* B = S.Blocks[Sn.Blk];
            B->NextFreeSlot = Sn.NextFreeSlot;
            B->Edit = Sn.Edit;
            B->FarPtrs.resize(Sn.Far);
            B->AttrBase.resize(Sn.Base);
            B->Weight.resize(Sn.Weight);
            B->AttrRecords.resize(Sn.Recs);
        }
        while (S.Blocks.size() > E.SnapBlocks)
        {
            Block* B = S.Blocks.back();
            S.Blocks.pop_back();
            B->~Block();
            S.Mem.Release(B, sizeof(Block));
        }
        E.Changed.resize(E.SnapChanged);
        S.Root = E.SnapRoot;
        S.RootAttr[0] = E.SnapRootAttr[0];
        S.RootAttr[1] = E.SnapRootAttr[1];
        E.AllocBlock = E.SnapAllocBlock;
        E.RootChanged = E.SnapRootChanged;
        E.Used = E.SnapUsed;
        E.Waste = E.SnapWaste;
        E.Log.clear();
        E.Snaps.clear();
        E.Frees.clear();
    }
};

// ---- shapes -------------------------------------------------------------------------------
enum Cls : uint32_t { kOutside = 0, kPartial = 1, kCovered = 2 };
enum Op : uint32_t { kAdd = 0, kRemove = 1, kPaint = 2 };

// A normal for each voxel of a set, by Morton code (sorted, one entry per voxel).
struct KeyedNormal
{
    uint64_t Key;
    uint32_t N;
    bool operator<(uint64_t K) const { return Key < K; }
};

// What a shape does to a leaf box: the value it stores (Add) or paints over Old (Paint).
struct Painter
{
    Op Operation;
    Val V;
    bool SetC = true, SetN = true;
    bool Uniform = true;       // value independent of the box
    uint32_t NormalKind = 0;   // 0: V.N; 1: radial from Centre; 2: box face
    double Cx = 0, Cy = 0, Cz = 0, Hx = 0, Hy = 0, Hz = 0;
    bool HasNormal = false;
    const KeyedNormal *Normals = nullptr, *NormalsEnd = nullptr; // per voxel (VoxelSetShape's voxels)
    Val Apply(Val Old, int32_t X, int32_t Y, int32_t Z, int32_t H) const
    {
        Val R = Old;
        if (SetC) R.C = V.C;
        if (Normals) // H is 1: the set's shape covers single voxels only
        {
            const uint64_t K = Morton(X, Y, Z);
            const KeyedNormal* It = std::lower_bound(Normals, NormalsEnd, K);
            if (It != NormalsEnd && It->Key == K) R.N = It->N;
        }
        else if (SetN)
        {
            R.N = V.N;
            if (NormalKind && HasNormal)
            {
                double Px = X + H * 0.5 - Cx, Py = Y + H * 0.5 - Cy, Pz = Z + H * 0.5 - Cz;
                sbrv3 N{0, 1, 0};
                if (NormalKind == 1)
                {
                    double L = std::sqrt(Px * Px + Py * Py + Pz * Pz);
                    if (L > 0) N = sbrv3{float(Px / L), float(Py / L), float(Pz / L)};
                }
                else
                {
                    double Dx = Hx - std::fabs(Px), Dy = Hy - std::fabs(Py), Dz = Hz - std::fabs(Pz);
                    if (Dx <= Dy && Dx <= Dz) N = sbrv3{Px >= 0 ? 1.f : -1.f, 0, 0};
                    else if (Dy <= Dz) N = sbrv3{0, Py >= 0 ? 1.f : -1.f, 0};
                    else N = sbrv3{0, 0, Pz >= 0 ? 1.f : -1.f};
                }
                R.N = SBR_PackNormal(N);
            }
        }
        return R;
    }
};

// The class of each octant in M of the node at (X, Y, Z) whose octants have side H (one Classify
// per octant; the sphere shares its per-axis work between the octants).
template <typename Shape>
void ClassifyEach(const Shape& Sh, int32_t X, int32_t Y, int32_t Z, int32_t H, uint32_t M, Cls* Out)
{
    for (; M; M &= M - 1)
    {
        const uint32_t I = LowBit32(M);
        Out[I] = Sh.Classify(X + int32_t(I & 1) * H, Y + int32_t(I >> 1 & 1) * H, Z + int32_t(I >> 2) * H, H);
    }
}

// The same as two masks: the octants of M the shape covers and those it cuts.
struct Masks
{
    uint32_t Cover = 0, Part = 0;
};
template <typename Shape>
Masks MasksOf(const Shape& Sh, int32_t X, int32_t Y, int32_t Z, int32_t H, uint32_t M)
{
    Cls C[8];
    Sh.Children(X, Y, Z, H, M, C);
    Masks R;
    for (; M; M &= M - 1)
    {
        const uint32_t I = LowBit32(M);
        R.Cover |= uint32_t(C[I] == kCovered) << I;
        R.Part |= uint32_t(C[I] == kPartial) << I;
    }
    return R;
}

struct PointShape
{
    int32_t X, Y, Z;
    uint32_t Octants(int32_t NX, int32_t NY, int32_t NZ, int32_t H) const
    {
        return 1u << (uint32_t(X - NX >= H) | uint32_t(Y - NY >= H) << 1 | uint32_t(Z - NZ >= H) << 2);
    }
    Cls Classify(int32_t, int32_t, int32_t, int32_t H) const { return H == 1 ? kCovered : kPartial; }
    void Children(int32_t X, int32_t Y, int32_t Z, int32_t H, uint32_t M, Cls* Out) const { ClassifyEach(*this, X, Y, Z, H, M, Out); }
    Masks Split(int32_t X, int32_t Y, int32_t Z, int32_t H, uint32_t M) const { return MasksOf(*this, X, Y, Z, H, M); }
};

// The voxels of a set (Morton codes, sorted): an aligned box of side H holds the codes
// [Morton(corner), Morton(corner) + H^3), so each octant is one search in the sorted codes.
struct VoxelSetShape
{
    const KeyedNormal *Begin, *End;
    uint32_t Octants(int32_t NX, int32_t NY, int32_t NZ, int32_t H) const
    {
        const uint64_t Lo = Morton(NX, NY, NZ), Span = uint64_t(H) * uint64_t(H) * uint64_t(H);
        uint32_t M = 0;
        for (const KeyedNormal* It = std::lower_bound(Begin, End, Lo); It != End && It->Key - Lo < 8 * Span;)
        {
            const uint64_t I = (It->Key - Lo) / Span; // the octant of the next voxel of the set
            M |= 1u << I;
            It = std::lower_bound(It, End, Lo + (I + 1) * Span);
        }
        return M;
    }
    // Only for octants Octants returned (each holds a voxel of the set).
    void Children(int32_t, int32_t, int32_t, int32_t H, uint32_t M, Cls* Out) const
    {
        for (; M; M &= M - 1) Out[LowBit32(M)] = H == 1 ? kCovered : kPartial;
    }
    Masks Split(int32_t X, int32_t Y, int32_t Z, int32_t H, uint32_t M) const { return MasksOf(*this, X, Y, Z, H, M); }
};

// Voxels whose centres lie in the sphere (|c - Centre| <= R) or in the box (|c - Centre| <= Half per axis).
struct SphereShape
{
    double Cx, Cy, Cz, R2;
    int32_t Lo[3], Hi[3]; // voxel bounds of the shape (inclusive)
    // In doubled coordinates (a voxel centre at 2i + 1) a centre on a multiple of half a voxel is
    // an integer, and so is every squared distance: the classification (Children), in doubles
    // most of a brush's time, is then exact integer arithmetic (Exact; Q4 = floor(4 R2)).
    bool Exact = false;
    int64_t C2[3] = {0, 0, 0}, Q4 = 0;

    SphereShape(double X, double Y, double Z, double RR, const int32_t* L, const int32_t* H) : Cx(X), Cy(Y), Cz(Z), R2(RR)
    {
        const double C[3] = {X, Y, Z};
        Exact = 4 * RR < 4e18;
        for (int A = 0; A < 3; ++A)
        {
            Lo[A] = L[A];
            Hi[A] = H[A];
            const double D = 2 * C[A];
            Exact = Exact && D == std::floor(D) && std::fabs(D) < 1e9;
            C2[A] = Exact ? int64_t(D) : 0;
        }
        if (Exact) Q4 = int64_t(std::floor(4 * RR));
    }
    uint32_t Octants(int32_t NX, int32_t NY, int32_t NZ, int32_t H) const { return OctMask(Lo, Hi, NX, NY, NZ, H); }
    SBR_EDIT_INLINE static uint32_t OctMask(const int32_t* Lo, const int32_t* Hi, int32_t NX, int32_t NY, int32_t NZ, int32_t H)
    {
        // Per axis, the octants on its low half (bit I of the mask: octant I) and on its high half
        // that the bounds reach; an octant is a candidate when all three axes reach it (no
        // branches: every brush asks this at every node it visits).
        static constexpr uint32_t kHalf[3][2] = {{0x55u, 0xAAu}, {0x33u, 0xCCu}, {0x0Fu, 0xF0u}};
        const int32_t N[3] = {NX, NY, NZ};
        uint32_t R = 0xFFu;
        for (int A = 0; A < 3; ++A)
        {
            const uint32_t LoHalf = uint32_t(Lo[A] < N[A] + H) & uint32_t(Hi[A] >= N[A]);          // [N, N+H)
            const uint32_t HiHalf = uint32_t(Lo[A] < N[A] + 2 * H) & uint32_t(Hi[A] >= N[A] + H); // [N+H, N+2H)
            R &= (kHalf[A][0] & (0u - LoHalf)) | (kHalf[A][1] & (0u - HiHalf));
        }
        return R;
    }
    Cls Classify(int32_t X, int32_t Y, int32_t Z, int32_t H) const
    {
        const double B[3][2] = {{X + 0.5, X + H - 0.5}, {Y + 0.5, Y + H - 0.5}, {Z + 0.5, Z + H - 0.5}};
        const double C[3] = {Cx, Cy, Cz};
        double Min = 0, Max = 0;
        for (int A = 0; A < 3; ++A)
        {
            double Lo = B[A][0] - C[A], Hi = B[A][1] - C[A];
            double Near = Lo > 0 ? Lo : (Hi < 0 ? Hi : 0);
            Min += Near * Near;
            double Far = std::fabs(Lo) > std::fabs(Hi) ? Lo : Hi;
            Max += Far * Far;
        }
        if (Min > R2) return kOutside;
        if (Max <= R2) return kCovered;
        return kPartial;
    }
    // Exact: the near and far squared distances (in doubled units) from the centre along each axis
    // to the voxel centres of the low and high half of the cell (X, Y, Z) of side 2H.
    void HalfDistances(int32_t X, int32_t Y, int32_t Z, int32_t H, int64_t Near[3][2], int64_t Far[3][2]) const
    {
        const int32_t P[3] = {X, Y, Z};
        for (int A = 0; A < 3; ++A)
            for (int Half = 0; Half < 2; ++Half)
            {
                const int64_t L = 2 * (int64_t(P[A]) + Half * int64_t(H)) + 1 - C2[A], U = L + 2 * int64_t(H) - 2;
                const int64_t N = L > 0 ? L : (U < 0 ? U : 0), F = -L > U ? L : U;
                Near[A][Half] = N * N;
                Far[A][Half] = F * F;
            }
    }
    // Exact: HalfDistances added per octant.
    void Children(int32_t X, int32_t Y, int32_t Z, int32_t H, uint32_t M, Cls* Out) const
    {
        if (!Exact) return ClassifyEach(*this, X, Y, Z, H, M, Out);
        int64_t Near[3][2], Far[3][2];
        HalfDistances(X, Y, Z, H, Near, Far);
        for (; M; M &= M - 1)
        {
            const uint32_t I = LowBit32(M), I0 = I & 1, I1 = I >> 1 & 1, I2 = I >> 2;
            const int64_t Min = Near[0][I0] + Near[1][I1] + Near[2][I2], Max = Far[0][I0] + Far[1][I1] + Far[2][I2];
            Out[I] = Min > Q4 ? kOutside : Max <= Q4 ? kCovered : kPartial;
        }
    }
    // Children as masks, without branches on the classes (the fresh-node builder's test: which
    // octants it covers and which it cuts, hard to predict on a sphere's surface).
    Masks Split(int32_t X, int32_t Y, int32_t Z, int32_t H, uint32_t M) const
    {
        if (!Exact) return MasksOf(*this, X, Y, Z, H, M);
        int64_t Near[3][2], Far[3][2];
        HalfDistances(X, Y, Z, H, Near, Far);
        uint32_t In = 0, Cut = 0;
        for (uint32_t I = 0; I < 8; ++I)
        {
            const uint32_t I0 = I & 1, I1 = I >> 1 & 1, I2 = I >> 2;
            const int64_t Min = Near[0][I0] + Near[1][I1] + Near[2][I2], Max = Far[0][I0] + Far[1][I1] + Far[2][I2];
            In |= uint32_t(Max <= Q4) << I;
            Cut |= uint32_t(Min <= Q4) << I;
        }
        Masks R;
        R.Cover = In & M;
        R.Part = Cut & ~In & M;
        return R;
    }
};

struct BoxShape
{
    double Lo[3], Hi[3]; // voxel centres c with Lo <= c <= Hi
    int32_t ILo[3], IHi[3];
    uint32_t Octants(int32_t NX, int32_t NY, int32_t NZ, int32_t H) const { return SphereShape::OctMask(ILo, IHi, NX, NY, NZ, H); }
    Cls Classify(int32_t X, int32_t Y, int32_t Z, int32_t H) const
    {
        const int32_t P[3] = {X, Y, Z};
        bool Cover = true;
        for (int A = 0; A < 3; ++A)
        {
            double L = P[A] + 0.5, U = P[A] + H - 0.5;
            if (U < Lo[A] || L > Hi[A]) return kOutside;
            if (L < Lo[A] || U > Hi[A]) Cover = false;
        }
        return Cover ? kCovered : kPartial;
    }
    void Children(int32_t X, int32_t Y, int32_t Z, int32_t H, uint32_t M, Cls* Out) const { ClassifyEach(*this, X, Y, Z, H, M, Out); }
    Masks Split(int32_t X, int32_t Y, int32_t Z, int32_t H, uint32_t M) const { return MasksOf(*this, X, Y, Z, H, M); }
};

// ---- the engine ---------------------------------------------------------------------------
enum Kind : uint8_t { kEmpty, kLeaf, kSame, kInPlace, kVirtual };

struct Result
{
    Kind K;
    Val V;           // kLeaf: the leaf's value; kInPlace / kVirtual: the summary for the parent
    float Weight;    // kInPlace / kVirtual: voxels below
    uint32_t Leaf, Occ; // kVirtual
    NodeRef Kids;    // kVirtual with stored children
    Val Recs[8];     // kVirtual: by rank
};

// A node being edited: an existing one (Exists) or one being created (from empty or a split leaf).
struct Work
{
    bool Exists;
    NodeRef Self;
    uint32_t Word;
    uint32_t Leaf, Occ;
    NodeRef First;  // first stored child (Exists and NonLeaf)
    Val Rec[8];     // by octant (attribute scenes)
};

template <typename Shape>
struct Engine
{
    Txn& T;
    const Shape& Sh;
    const Painter& P;
    const uint32_t MaxDepth;
    uint64_t Changed = 0;
    int64_t Delta = 0;
    Vec<int32_t>* RemovedBoxes = nullptr; // removed leaf boxes (X, Y, Z, side), when wanted

    Engine(Txn& Tx, const Shape& S, const Painter& Pa) : T(Tx), Sh(S), P(Pa), MaxDepth(Tx.S.MaxDepth) {}

    void Load(NodeRef R, Work& W)
    {
        W.Exists = true;
        W.Self = R;
        W.Word = T.S.Node(R);
        W.Leaf = LeafMask(W.Word);
        W.Occ = OccupiedMask(W.Word);
        W.First = NonLeafMask(W.Word) ? T.S.FirstChildOf(R, W.Word) : NodeRef{0, 0};
        if (T.Attrs)
        {
            uint32_t Base = T.S.Blocks[R.Blk]->AttrBase[R.Slot], Rank = 0;
            for (uint32_t I = 0; I < 8; ++I)
                if (W.Occ >> I & 1u) W.Rec[I] = T.GetRec(R.Blk, Base + Rank++);
        }
    }
    NodeRef ChildOf(const Work& W, uint32_t I) const
    {
        return NodeRef{W.First.Blk, W.First.Slot + PopCount(NonLeafMask(W.Word) & ((1u << I) - 1u))};
    }
    float WeightOf(NodeRef R) const { return T.E.Weights ? T.S.Blocks[R.Blk]->Weight[R.Slot] : 0.f; }

    // Records a removed leaf box (for the normals of the neighbours it exposes).
    void Removed(int32_t X, int32_t Y, int32_t Z, int32_t H)
    {
        if (!RemovedBoxes) return;
        const int32_t B[4] = {X, Y, Z, H};
        RemovedBoxes->insert(RemovedBoxes->end(), B, B + 4);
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
        if (T.Attrs) T.FreeLater(kFreeRecs, R.Blk, T.S.Blocks[R.Blk]->AttrBase[R.Slot], PopCount(OccupiedMask(W)));
        return Count;
    }
    // Frees an existing node's own storage (its child array must already be empty or freed).
    void FreeOwn(const Work& W, bool ArrayToo)
    {
        if (ArrayToo && NonLeafMask(W.Word)) T.FreeLater(kFreeNodes, W.First.Blk, W.First.Slot, PopCount(NonLeafMask(W.Word)));
        if (IsFar(W.Word) && NonLeafMask(W.Word)) T.FreeLater(kFreeFar, W.Self.Blk, ChildPtr(W.Word), 1);
        if (T.Attrs) T.FreeLater(kFreeRecs, W.Self.Blk, T.S.Blocks[W.Self.Blk]->AttrBase[W.Self.Slot], PopCount(W.Occ));
    }

    // Moves the stored node at From (its word and run already current) to To.
    // The word of the stored node at From once it moves to block ToBlk (re-encoded for a new block).
    uint32_t MovedWord(NodeRef From, uint32_t ToBlk)
    {
        const uint32_t W = T.S.Blocks[From.Blk]->Entries[From.Slot];
        if (!NonLeafMask(W) || ToBlk == From.Blk) return W;
        NodeRef C = T.S.FirstChildOf(From, W);
        if (IsFar(W)) T.FreeLater(kFreeFar, From.Blk, ChildPtr(W), 1);
        return T.Encode(ToBlk, LeafMask(W), OccupiedMask(W), C, kNone);
    }
    // The word of a created node placed in block Blk (Kids: its run, when it has stored children).
    uint32_t CreatedWord(uint32_t Blk, uint32_t Leaf, uint32_t Occ, NodeRef Kids)
    {
        return Occ & ~Leaf & 0xFFu ? T.Encode(Blk, Leaf, Occ, Kids, kNone) : MakeNode(Leaf, Occ, 0, false);
    }
    uint32_t PlacedWord(const Result& R, uint32_t Blk) { return CreatedWord(Blk, R.Leaf, R.Occ, R.Kids); }
    void Move(NodeRef From, NodeRef To)
    {
        Block* FB = T.S.Blocks[From.Blk];
        uint32_t W = FB->Entries[From.Slot];
        T.SetNode(To, MovedWord(From, To.Blk));
        if (T.Attrs)
        {
            uint32_t Base = FB->AttrBase[From.Slot];
            if (To.Blk == From.Blk)
                T.SetBase(To, Base);
            else
            {
                uint32_t K = PopCount(OccupiedMask(W));
                uint32_t NB = T.AllocRecs(To.Blk, K);
                for (uint32_t I = 0; I < K; ++I) T.SetRec(To.Blk, NB + I, T.GetRec(From.Blk, Base + I));
                T.SetBase(To, NB);
                T.FreeLater(kFreeRecs, From.Blk, Base, K);
            }
            T.SetWeight(To, WeightOf(From));
        }
    }
    void Place(const Result& R, NodeRef To)
    {
        T.SetNode(To, PlacedWord(R, To.Blk));
        if (T.Attrs)
        {
            uint32_t K = PopCount(R.Occ);
            uint32_t NB = T.AllocRecs(To.Blk, K);
            for (uint32_t I = 0; I < K; ++I) T.SetRec(To.Blk, NB + I, R.Recs[I]);
            T.SetBase(To, NB);
            T.SetWeight(To, R.Weight);
        }
    }

    // A node the edit creates in a geometry scene, covering [X, X + 2H)^3 at depth Level: below an
    // empty octant an Add cuts (Full false), or a leaf a Remove cuts (Full true). Nothing is
    // stored below it, so the shape alone decides it: what Visit would make of a created node,
    // without the per-octant bookkeeping of an existing one (covered octants are set or cleared
    // as masks; only cut ones recurse). Out: kSame, kEmpty, kLeaf or kVirtual (Leaf, Occ, Kids).
    struct Built
    {
        Kind K;
        uint32_t Leaf, Occ;
        NodeRef Kids;
    };
    // Fresh for a node whose octants are voxels, [X, X + 2)^3: each is covered or outside, and
    // nothing below it is stored.
    SBR_EDIT_INLINE void FreshVoxels(int32_t X, int32_t Y, int32_t Z, bool Full, Built& Out)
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
        Out.K = !Cover ? kSame : !Out.Occ ? kEmpty : Out.Leaf == 0xFFu ? kLeaf : kVirtual;
    }
    void Fresh(uint32_t Level, int32_t X, int32_t Y, int32_t Z, int32_t H, uint32_t Hint, bool Full, Built& Out)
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
        Built Kid[8];
        if (Cl.Part)
        {
            const uint32_t Need = std::min<uint32_t>(8 * HLog, kEntriesPerBlock / 2);
            for (uint32_t M = Cl.Part; M; M &= M - 1)
            {
                const uint32_t I = LowBit32(M), Bit = 1u << I;
                const int32_t CX = X + int32_t(I & 1) * H, CY = Y + int32_t(I >> 1 & 1) * H, CZ = Z + int32_t(I >> 2) * H;
                Built& K = Kid[I];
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
        Out.K = !Touched ? kSame : !Occ ? kEmpty : Leaf == 0xFFu ? kLeaf : kVirtual;
        Out.Leaf = Leaf;
        Out.Occ = Occ;
        Out.Kids = NodeRef{0, 0};
        const uint32_t NL = Occ & ~Leaf & 0xFFu;
        if (Out.K != kVirtual || !NL) return;
        const uint32_t K = PopCount(NL);
        const NodeRef Arr = T.AllocNodes(Hint, K);
        uint32_t Words[8], Rank = 0;
        for (uint32_t M = NL; M; M &= M - 1)
        {
            const Built& C = Kid[LowBit32(M)];
            Words[Rank++] = CreatedWord(Arr.Blk, C.Leaf, C.Occ, C.Kids);
        }
        T.SetNodes(Arr, Words, K);
        Out.Kids = Arr;
    }

    // Edits the node W covering [X, X + 2H)^3 at depth Level; Hint: the block to place new runs in.
    void Visit(Work& W, uint32_t Level, int32_t X, int32_t Y, int32_t Z, int32_t H, uint32_t Hint, bool Root, Result& Out)
    {
        const uint32_t HLog = MaxDepth - Level - 1; // octant side 2^HLog == H
        uint32_t NewLeaf = W.Leaf, NewOcc = W.Occ;
        Val NewRec[8];
        if (T.Attrs)
            for (uint32_t I = 0; I < 8; ++I) NewRec[I] = W.Rec[I];
        uint32_t Touched = 0;  // octants whose value or state changed
        uint32_t Virt = 0;     // octants now holding a created node (in Kid[])
        float KidW[8];
        // Left unset (Visit fills each one it uses): zeroing eight results per node, most of
        // them attribute records a geometry scene never reads, cost about a fifth of a brush.
        union Kids
        {
            Result R[8];
            Kids() {}
        } KidStore;
        Result* const Kid = KidStore.R;
        const uint32_t ChildHint = W.Exists ? W.Self.Blk : Hint;
        const uint32_t Candidates = Sh.Octants(X, Y, Z, H);
        Cls Class[8];
        Sh.Children(X, Y, Z, H, Candidates, Class);
        for (uint32_t M = Candidates; M; M &= M - 1)
        {
            const uint32_t I = LowBit32(M), Bit = 1u << I;
            const int32_t CX = X + int32_t(I & 1) * H, CY = Y + int32_t(I >> 1 & 1) * H, CZ = Z + int32_t(I >> 2) * H;
            const Cls C = Class[I];
            if (C == kOutside) continue;
            const bool Occ = W.Occ & Bit, Leaf = W.Leaf & Bit;
            const uint64_t V = uint64_t(1) << (3 * HLog);
            Val Old = T.Attrs && Occ ? W.Rec[I] : Val{};
            if (C == kCovered && P.Operation != kPaint)
            {
                if (P.Operation == kAdd)
                {
                    Val NV = T.Attrs ? P.Apply(Old, CX, CY, CZ, H) : Val{};
                    if (Occ && Leaf && NV == Old) continue;
                    uint64_t Had = !Occ ? 0 : Leaf ? V : FreeSubtree(ChildOf(W, I), Level + 1);
                    Changed += V - Had;
                    Delta += int64_t(V - Had);
                    NewLeaf |= Bit;
                    NewOcc |= Bit;
                    NewRec[I] = NV;
                }
                else
                {
                    if (!Occ) continue;
                    if (Leaf) Removed(CX, CY, CZ, H);
                    uint64_t Had = Leaf ? V : FreeSubtree(ChildOf(W, I), Level + 1, true, CX, CY, CZ);
                    Changed += Had;
                    Delta -= int64_t(Had);
                    NewLeaf &= ~Bit;
                    NewOcc &= ~Bit;
                }
                Touched |= Bit;
                continue;
            }
            if (C == kCovered && (Leaf || !Occ)) // paint a leaf
            {
                if (!Occ || !T.Attrs) continue;
                Val NV = P.Apply(Old, CX, CY, CZ, H);
                if (NV == Old) continue;
                NewRec[I] = NV;
                Changed += V;
                Touched |= Bit;
                continue;
            }
            // Partial (or painting a stored node): descend.
            union CWork
            {
                Work W;
                CWork() {}
            } CWStore; // (as Kid: Load or the branch below sets what is read)
            Work& CW = CWStore.W;
            if (Occ && !Leaf)
            {
                Load(ChildOf(W, I), CW);
            }
            else
            {
                if (!Occ && P.Operation != kAdd) continue;
                if (Occ && P.Operation != kRemove && P.Uniform && (!T.Attrs || P.Apply(Old, CX, CY, CZ, H) == Old)) continue;
                if (!T.Attrs && P.Operation == (Occ ? kRemove : kAdd)) // geometry: the builder makes the created node
                {
                    Built B;
                    const uint32_t Need = std::min<uint32_t>(8 * HLog, kEntriesPerBlock / 2);
                    Fresh(Level + 1, CX, CY, CZ, H / 2, T.BranchBlock(ChildHint, Need), Occ, B);
                    Result& R = Kid[I];
                    R.K = B.K;
                    R.V = Val{};
                    R.Weight = 0;
                    R.Leaf = B.Leaf;
                    R.Occ = B.Occ;
                    R.Kids = B.Kids;
                    if (B.K == kSame) continue;
                    Touched |= Bit;
                    NewLeaf = B.K == kLeaf ? NewLeaf | Bit : NewLeaf & ~Bit;
                    NewOcc = B.K == kEmpty ? NewOcc & ~Bit : NewOcc | Bit;
                    if (B.K == kVirtual) Virt |= Bit;
                    continue;
                }
                CW.Exists = false;
                CW.Self = CW.First = NodeRef{0, 0};
                CW.Word = 0;
                CW.Leaf = CW.Occ = Occ ? 0xFFu : 0u;
                if (T.Attrs)
                    for (uint32_t K = 0; K < 8; ++K) CW.Rec[K] = Old;
            }
            Result& R = Kid[I];
            const uint32_t Need = std::min<uint32_t>(8 * HLog, kEntriesPerBlock / 2);
            Visit(CW, Level + 1, CX, CY, CZ, H / 2, CW.Exists ? ChildHint : T.BranchBlock(ChildHint, Need), false, R);
            switch (R.K)
            {
            case kSame: break;
            case kEmpty:
                NewLeaf &= ~Bit;
                NewOcc &= ~Bit;
                Touched |= Bit;
                break;
            case kLeaf:
                NewLeaf |= Bit;
                NewOcc |= Bit;
                NewRec[I] = R.V;
                Touched |= Bit;
                break;
            case kInPlace:
                NewRec[I] = R.V;
                KidW[I] = R.Weight;
                Touched |= Bit;
                break;
            case kVirtual:
                NewLeaf &= ~Bit;
                NewOcc |= Bit;
                NewRec[I] = R.V;
                KidW[I] = R.Weight;
                Virt |= Bit;
                Touched |= Bit;
                break;
            }
        }
        if (!Touched)
        {
            Out.K = kSame;
            return;
        }
        if (!Root && !NewOcc)
        {
            if (W.Exists) FreeOwn(W, true);
            Out.K = kEmpty;
            return;
        }
        if (!Root && NewLeaf == 0xFFu)
        {
            bool Same = true;
            if (T.Attrs)
                for (uint32_t I = 1; I < 8; ++I) Same = Same && NewRec[I] == NewRec[0];
            if (Same)
            {
                if (W.Exists) FreeOwn(W, true);
                Out.K = kLeaf;
                Out.V = NewRec[0];
                return;
            }
        }
        const uint32_t OldNL = W.Exists ? NonLeafMask(W.Word) : 0u;
        const uint32_t NL = NewOcc & ~NewLeaf & 0xFFu;
        NodeRef Arr = W.Exists ? W.First : NodeRef{0, 0};
        const bool Realloc = NL != OldNL || Virt != 0;
        if (Realloc && NL)
        {
            uint32_t K = PopCount(NL);
            Arr = T.AllocNodes(ChildHint, K);
            uint32_t Rank = 0;
            if (!T.Attrs) // geometry: the run's words, then one write of the run
            {
                uint32_t Words[8];
                for (uint32_t M = NL; M; M &= M - 1)
                {
                    const uint32_t I = LowBit32(M);
                    Words[Rank++] = Virt >> I & 1u ? PlacedWord(Kid[I], Arr.Blk) : MovedWord(ChildOf(W, I), Arr.Blk);
                }
                T.SetNodes(Arr, Words, K);
            }
            else
                for (uint32_t M = NL; M; M &= M - 1)
                {
                    uint32_t I = LowBit32(M);
                    NodeRef To{Arr.Blk, Arr.Slot + Rank++};
                    if (Virt >> I & 1u) Place(Kid[I], To);
                    else Move(ChildOf(W, I), To);
                }
        }
        if (Realloc && OldNL) T.FreeLater(kFreeNodes, W.First.Blk, W.First.Slot, PopCount(OldNL));
        // Weight and summary.
        float Weight = 0;
        Out.V = Val{};
        if (T.Attrs)
        {
            Sum A;
            for (uint32_t I = 0; I < 8; ++I)
            {
                if (!(NewOcc >> I & 1u)) continue;
                float Wi;
                if (NewLeaf >> I & 1u) Wi = OctantVoxels(HLog);
                else if (Touched >> I & 1u) Wi = KidW[I];
                else Wi = WeightOf(ChildOf(W, I));
                Weight += Wi;
                A.Add(T.S, Wi, NewRec[I]);
            }
            Out.V = Summarise(T.S, A);
        }
        Out.Weight = Weight;
        if (!W.Exists)
        {
            Out.K = kVirtual;
            Out.Leaf = NewLeaf;
            Out.Occ = NewOcc;
            Out.Kids = Arr;
            if (T.Attrs)
            {
                uint32_t Rank = 0;
                for (uint32_t I = 0; I < 8; ++I)
                    if (NewOcc >> I & 1u) Out.Recs[Rank++] = NewRec[I];
            }
            return;
        }
        // Update the existing node in place.
        uint32_t Word;
        const uint32_t OldFar = IsFar(W.Word) && OldNL ? ChildPtr(W.Word) : kNone;
        if (!NL)
        {
            if (OldFar != kNone) T.FreeLater(kFreeFar, W.Self.Blk, OldFar, 1);
            Word = MakeNode(NewLeaf, NewOcc, 0, false);
        }
        else if (Realloc || !OldNL)
            Word = T.Encode(W.Self.Blk, NewLeaf, NewOcc, Arr, OldFar);
        else
            Word = (W.Word & ~(SBR_NODE_LEAF_MASK | SBR_NODE_OCCUPIED_MASK)) | MakeNode(NewLeaf, NewOcc, 0, false);
        if (Word != W.Word) T.SetNode(W.Self, Word);
        if (T.Attrs)
        {
            Block* B = T.S.Blocks[W.Self.Blk];
            uint32_t Base = B->AttrBase[W.Self.Slot];
            if (NewOcc == W.Occ)
            {
                uint32_t Rank = 0;
                for (uint32_t I = 0; I < 8; ++I)
                {
                    if (!(NewOcc >> I & 1u)) continue;
                    if (NewRec[I] != W.Rec[I]) T.SetRec(W.Self.Blk, Base + Rank, NewRec[I]);
                    ++Rank;
                }
            }
            else
            {
                uint32_t K = PopCount(NewOcc);
                uint32_t NB = K ? T.AllocRecs(W.Self.Blk, K) : 0;
                uint32_t Rank = 0;
                for (uint32_t I = 0; I < 8; ++I)
                    if (NewOcc >> I & 1u) T.SetRec(W.Self.Blk, NB + Rank++, NewRec[I]);
                T.SetBase(W.Self, NB);
                T.FreeLater(kFreeRecs, W.Self.Blk, Base, PopCount(W.Occ));
            }
            T.SetWeight(W.Self, Weight);
        }
        Out.K = kInPlace;
    }

    void Run()
    {
        Work W;
        Load(T.S.Root, W);
        Result R;
        int32_t Half = int32_t(1) << (MaxDepth - 1);
        Visit(W, 0, 0, 0, 0, Half, T.S.Root.Blk, true, R);
        if (R.K == kInPlace && T.Attrs)
        {
            if (T.S.HasColour) T.S.RootAttr[0] = R.V.C;
            if (T.S.HasNormal) T.S.RootAttr[1] = R.V.N;
            T.E.RootChanged = 1;
        }
    }
};

} // namespace

// ---- point queries used by edits -----------------------------------------------------------
bool Lookup(const sbr_svo& S, int32_t X, int32_t Y, int32_t Z, Val* V)
{
    const int32_t N = int32_t(1) << S.MaxDepth;
    if (X < 0 || Y < 0 || Z < 0 || X >= N || Y >= N || Z >= N) return false;
    NodeRef R = S.Root;
    for (uint32_t Level = 0; Level < S.MaxDepth; ++Level)
    {
        uint32_t Bit = S.MaxDepth - Level - 1;
        uint32_t Oct = (uint32_t(X) >> Bit & 1u) | (uint32_t(Y) >> Bit & 1u) << 1 | (uint32_t(Z) >> Bit & 1u) << 2;
        uint32_t W = S.Node(R);
        if (!(OccupiedMask(W) >> Oct & 1u)) return false;
        if (LeafMask(W) >> Oct & 1u)
        {
            if (V && S.AttrStride)
            {
                const uint8_t* A = S.Attr(R, Oct);
                if (S.HasColour) std::memcpy(&V->C, A + S.ColourOffset, 4);
                if (S.HasNormal) std::memcpy(&V->N, A + S.NormalOffset, 4);
            }
            return true;
        }
        R = S.Child(R, Oct);
    }
    return false;
}

// The packed normal (Sx, Sy, Sz) normalised: the sum of the offsets away from the occupied
// neighbours. False when it is zero (they cancel).
bool PackDerived(int32_t Sx, int32_t Sy, int32_t Sz, uint32_t& Packed)
{
    if (!(Sx | Sy | Sz)) return false;
    double L = std::sqrt(double(Sx * Sx + Sy * Sy + Sz * Sz));
    Packed = SBR_PackNormal(sbrv3{float(Sx / L), float(Sy / L), float(Sz / L)});
    return true;
}

// The normal of a voxel from its 26 neighbours: away from the occupied ones. False when they cancel.
bool DeriveNormal(const sbr_svo& S, int32_t X, int32_t Y, int32_t Z, uint32_t& Packed)
{
    int32_t Sx = 0, Sy = 0, Sz = 0;
    for (int32_t Dz = -1; Dz <= 1; ++Dz)
        for (int32_t Dy = -1; Dy <= 1; ++Dy)
            for (int32_t Dx = -1; Dx <= 1; ++Dx)
                if ((Dx | Dy | Dz) && Lookup(S, X + Dx, Y + Dy, Z + Dz, nullptr))
                {
                    Sx -= Dx;
                    Sy -= Dy;
                    Sz -= Dz;
                }
    return PackDerived(Sx, Sy, Sz, Packed);
}

namespace {

template <typename Shape>
void RunShape(Txn& T, const Shape& Sh, const Painter& P, uint64_t* Changed, Vec<int32_t>* RemovedBoxes = nullptr)
{
    Engine<Shape> En(T, Sh, P);
    En.RemovedBoxes = RemovedBoxes;
    En.Run();
    if (Changed) *Changed += En.Changed;
}

// Voxels [X0, X0 + kRim)^3, a tile of kSide^3 and the one-voxel rim around it, as one 64-bit
// row of X bits for each Y and Z: bit X of Row[Y + kRim * Z] is voxel (X0 + X, Y0 + Y, Z0 + Z).
struct TileRows
{
    static constexpr int32_t kSide = 32, kRim = kSide + 2;
    uint64_t Row[kRim * kRim];
    uint64_t& At(int32_t Y, int32_t Z) { return Row[Y + kRim * Z]; }
    uint64_t At(int32_t Y, int32_t Z) const { return Row[Y + kRim * Z]; }
    // Sets the voxels of [A, B) (tile coordinates, inside [0, kRim) on every axis).
    void SetBox(const int32_t* A, const int32_t* B)
    {
        const uint64_t Bits = ((uint64_t(1) << (B[0] - A[0])) - 1) << A[0];
        for (int32_t Z = A[2]; Z < B[2]; ++Z)
            for (int32_t Y = A[1]; Y < B[1]; ++Y) At(Y, Z) |= Bits;
    }
};

// The part [A, B) of the box [C, C + H)^3 inside the window [Lo + WA, Lo + WB) of the tile rows
// at Lo, in tile coordinates; false when they do not meet.
inline bool ClipToTile(const int32_t* C, int32_t H, const int32_t* Lo, const int32_t* WA, const int32_t* WB, int32_t* A, int32_t* B)
{
    bool Meets = true;
    for (int K = 0; K < 3; ++K)
    {
        A[K] = std::max(C[K] - Lo[K], WA[K]);
        B[K] = std::min(C[K] + H - Lo[K], WB[K]);
        Meets = Meets && A[K] < B[K];
    }
    return Meets;
}

// The occupied voxels of the window [WA, WB) of the tile rows at Lo (its rows cleared first),
// from one walk of the nodes that meet it.
void FillOccupancy(const sbr_svo& S, const int32_t* Lo, const int32_t* WA, const int32_t* WB, TileRows& Out)
{
    for (int32_t Z = WA[2]; Z < WB[2]; ++Z)
        for (int32_t Y = WA[1]; Y < WB[1]; ++Y) Out.At(Y, Z) = 0;
    struct Item
    {
        NodeRef R;
        int32_t X, Y, Z;
        uint32_t Level;
    };
    Item St[7 * SBR_MAX_DEPTH + 1]; // depth first: at most seven siblings wait per level
    uint32_t N = 0;
    St[N++] = Item{S.Root, 0, 0, 0, 0};
    while (N)
    {
        const Item It = St[--N];
        const uint32_t W = S.Node(It.R);
        const int32_t H = int32_t(1) << (S.MaxDepth - It.Level - 1);
        for (uint32_t M = OccupiedMask(W); M; M &= M - 1)
        {
            const uint32_t O = LowBit32(M);
            const int32_t C[3] = {It.X + int32_t(O & 1) * H, It.Y + int32_t(O >> 1 & 1) * H, It.Z + int32_t(O >> 2) * H};
            int32_t A[3], B[3];
            if (!ClipToTile(C, H, Lo, WA, WB, A, B)) continue;
            if (LeafMask(W) >> O & 1u) Out.SetBox(A, B);
            else St[N++] = Item{S.Child(It.R, O), C[0], C[1], C[2], It.Level + 1};
        }
    }
}

// The normal of the occupied voxel at tile coordinates (X, Y, Z) (not on the rim) from its 26
// neighbours, as DeriveNormal computes it: false when they cancel.
bool TileNormal(const TileRows& Occ, int32_t X, int32_t Y, int32_t Z, uint32_t& Packed)
{
    int32_t Sx = 0, Sy = 0, Sz = 0;
    for (int32_t Dz = -1; Dz <= 1; ++Dz)
        for (int32_t Dy = -1; Dy <= 1; ++Dy)
        {
            const uint64_t R = Occ.At(Y + Dy, Z + Dz) >> (X - 1) & 7u; // Dx = -1, 0, 1
            const int32_t K = PopCount(uint32_t(R)); // the voxel itself adds nothing (Dx = Dy = Dz = 0)
            Sx += int32_t(R & 1u) - int32_t(R >> 2 & 1u);
            Sy -= Dy * K;
            Sz -= Dz * K;
        }
    return PackDerived(Sx, Sy, Sz, Packed);
}

// After a remove brush: every occupied voxel with a face neighbour in a removed leaf box
// (E.RemovedBoxes) gets a normal derived from its neighbours, as after a single delete. Tile by
// tile (32^3 voxels, those holding a face neighbour of some removed box): one walk gives the
// tile's occupancy, the boxes its removed voxels, and the exposed ones are whole rows of bits
// (occupied and next to a removed voxel); one paint pass of the engine then sets every normal.
// Before, each face neighbour of each box took 27 point lookups and an engine pass of its own: a
// radius-20 remove brush on a coloured d = 10 scene with normals took 16 ms.
void RefreshExposed(Txn& T)
{
    constexpr int32_t kSide = TileRows::kSide;
    const int32_t N = int32_t(1) << T.S.MaxDepth;
    const Vec<int32_t>& B = T.E.RemovedBoxes;
    struct TileBox
    {
        uint64_t Tile; // tile X | Y << 15 | Z << 30 (below 2^15 each: coordinates below 2^20)
        uint32_t Box;  // index into B / 4
        bool operator<(const TileBox& O) const { return Tile < O.Tile; }
    };
    Vec<TileBox> Pairs(HookAllocator<TileBox>(&T.S.Mem));
    for (size_t I = 0; I + 3 < B.size(); I += 4)
    {
        const int32_t H = B[I + 3];
        // The tiles meeting the box grown by one voxel (its face neighbours), [Lo, Hi], less those
        // inside the box, [In, InHi] (they hold none of them): a shell one tile thick, visited
        // row by row, so that a large box costs its surface, not its volume.
        int32_t Lo[3], Hi[3], In[3], InHi[3];
        for (int K = 0; K < 3; ++K)
        {
            Lo[K] = std::max(B[I + K] - 1, 0) / kSide;
            Hi[K] = std::min(B[I + K] + H, N - 1) / kSide;
            In[K] = (B[I + K] + kSide - 1) / kSide;
            InHi[K] = (B[I + K] + H) / kSide - 1;
        }
        const uint32_t Box = uint32_t(I / 4);
        auto Add = [&](int32_t X, int32_t Y, int32_t Z) {
            Pairs.push_back(TileBox{uint64_t(X) | uint64_t(Y) << 15 | uint64_t(Z) << 30, Box});
        };
        for (int32_t Z = Lo[2]; Z <= Hi[2]; ++Z)
            for (int32_t Y = Lo[1]; Y <= Hi[1]; ++Y)
            {
                if (Y < In[1] || Y > InHi[1] || Z < In[2] || Z > InHi[2] || In[0] > InHi[0])
                    for (int32_t X = Lo[0]; X <= Hi[0]; ++X) Add(X, Y, Z);
                else // the row crosses the box's inside: only its ends
                {
                    for (int32_t X = Lo[0]; X < In[0]; ++X) Add(X, Y, Z);
                    for (int32_t X = InHi[0] + 1; X <= Hi[0]; ++X) Add(X, Y, Z);
                }
            }
    }
    std::sort(Pairs.begin(), Pairs.end());
    Vec<KeyedNormal> Set(HookAllocator<KeyedNormal>(&T.S.Mem));
    TileRows Occ, Rem;
    const int32_t Full[2][3] = {{0, 0, 0}, {TileRows::kRim, TileRows::kRim, TileRows::kRim}};
    for (size_t I = 0; I < Pairs.size();)
    {
        const uint64_t Tk = Pairs[I].Tile;
        const int32_t Org[3] = {int32_t(Tk & 0x7FFF) * kSide, int32_t(Tk >> 15 & 0x7FFF) * kSide, int32_t(Tk >> 30) * kSide};
        const int32_t Lo[3] = {Org[0] - 1, Org[1] - 1, Org[2] - 1};
        // The tile's removed voxels, and their extent [RA, RB): the exposed ones lie within one
        // voxel of it, and their normals read one voxel further.
        int32_t RA[3] = {TileRows::kRim, TileRows::kRim, TileRows::kRim}, RB[3] = {0, 0, 0};
        size_t J = I;
        for (; J < Pairs.size() && Pairs[J].Tile == Tk; ++J)
        {
            const int32_t* Bx = &B[size_t(Pairs[J].Box) * 4];
            int32_t A[3], Bd[3];
            if (!ClipToTile(Bx, Bx[3], Lo, Full[0], Full[1], A, Bd)) continue;
            for (int K = 0; K < 3; ++K)
            {
                RA[K] = std::min(RA[K], A[K]);
                RB[K] = std::max(RB[K], Bd[K]);
            }
        }
        int32_t EA[3], EB[3], WA[3], WB[3]; // exposed candidates (inside the tile), window read
        bool Any = true;
        for (int K = 0; K < 3; ++K)
        {
            EA[K] = std::max(RA[K] - 1, 1);
            EB[K] = std::min(RB[K] + 1, kSide + 1);
            WA[K] = std::max(RA[K] - 2, 0);
            WB[K] = std::min(RB[K] + 2, TileRows::kRim);
            Any = Any && EA[K] < EB[K];
        }
        if (!Any)
        {
            I = J;
            continue;
        }
        FillOccupancy(T.S, Lo, WA, WB, Occ);
        for (int32_t Z = WA[2]; Z < WB[2]; ++Z)
            for (int32_t Y = WA[1]; Y < WB[1]; ++Y) Rem.At(Y, Z) = 0;
        for (; I < J; ++I)
        {
            const int32_t* Bx = &B[size_t(Pairs[I].Box) * 4];
            int32_t A[3], Bd[3];
            if (ClipToTile(Bx, Bx[3], Lo, WA, WB, A, Bd)) Rem.SetBox(A, Bd);
        }
        const uint64_t Inner = ((uint64_t(1) << (EB[0] - EA[0])) - 1) << EA[0]; // candidates' X bits
        for (int32_t Z = EA[2]; Z < EB[2]; ++Z)
            for (int32_t Y = EA[1]; Y < EB[1]; ++Y)
            {
                const uint64_t R = Rem.At(Y, Z);
                uint64_t E = Occ.At(Y, Z) & Inner &
                             (R << 1 | R >> 1 | Rem.At(Y - 1, Z) | Rem.At(Y + 1, Z) | Rem.At(Y, Z - 1) | Rem.At(Y, Z + 1));
                for (; E; E &= E - 1)
                {
                    const int32_t X = int32_t(LowBit64(E));
                    uint32_t Nm;
                    if (TileNormal(Occ, X, Y, Z, Nm))
                        Set.push_back(KeyedNormal{Morton(Lo[0] + X, Lo[1] + Y, Lo[2] + Z), Nm});
                }
            }
    }
    if (Set.empty()) return;
    std::sort(Set.begin(), Set.end(), [](const KeyedNormal& A, const KeyedNormal& C) { return A.Key < C.Key; });
    Painter P{};
    P.Operation = kPaint;
    P.SetC = false;
    P.HasNormal = true;
    P.Uniform = false;
    P.Normals = Set.data();
    P.NormalsEnd = Set.data() + Set.size();
    RunShape(T, VoxelSetShape{P.Normals, P.NormalsEnd}, P, nullptr);
}

// A brush; a remove brush then refreshes the normals of the neighbours it exposed.
template <typename Shape>
void RunBrush(Txn& T, const Shape& Sh, const Painter& P, uint64_t* Changed)
{
    const bool Normals = P.Operation == kRemove && T.S.HasNormal && T.E.NeighbourNormals;
    T.E.RemovedBoxes.clear();
    uint64_t K = 0;
    RunShape(T, Sh, P, &K, Normals ? &T.E.RemovedBoxes : nullptr);
    *Changed += K;
    if (Normals && K) RefreshExposed(T);
}

// Runs Fn(Txn&) as one transaction: committed on success, rolled back on any exception.
// Point: the single voxel a point edit changes (the cell table is refreshed around it), else null.
template <typename F>
void Transact(sbr_svo& S, F&& Fn, const sbr_ivec3* Point = nullptr)
{
    EditState& E = GetEditState(S);
    NeedWeights(S, E);
    if (!Point) DropCells(E); // the engine moves nodes of any level
    Txn T(S, E);
    try
    {
        Fn(T);
    }
    catch (...)
    {
        T.Rollback();
        throw;
    }
    T.Commit();
    if (Point) RefreshCells(S, E, Point->X, Point->Y, Point->Z);
    MaybeAutoCompact(S);
}

Val DefaultVal(const sbr_svo& S, const sbr_voxel_attr* A)
{
    Val V;
    uint32_t C = A ? A->Colour : 0u;
    if (S.HasColour) V.C = C ? C : 0xFFFFFFFFu;
    return V;
}

bool BadNormal(const sbrv3& N) { return !std::isfinite(N.X) || !std::isfinite(N.Y) || !std::isfinite(N.Z); }
bool ZeroNormal(const sbrv3& N) { return N.X == 0 && N.Y == 0 && N.Z == 0; }

SBR_COLD sbr_result VoxelOutside(const char* Fn, const sbr_svo* S, sbr_ivec3 V)
{
    return Fail(SBR_ERROR_OUT_OF_RANGE, "%s: voxel (%d, %d, %d) is outside the scene [0, %lld)", Fn, V.X, V.Y, V.Z,
                (long long)(int64_t(1) << S->MaxDepth));
}
// Inside [0, 2^MaxDepth) on every axis: no bit at or above MaxDepth (a negative one has the sign bit).
inline sbr_result CheckVoxel(const char* Fn, const sbr_svo* S, sbr_ivec3 V)
{
    if (((uint32_t(V.X) | uint32_t(V.Y) | uint32_t(V.Z)) >> S->MaxDepth) == 0) return SBR_OK;
    return VoxelOutside(Fn, S, V);
}

sbr_result ToVoxel(const char* Fn, const sbr_svo* S, sbr_dvec3 P, sbr_ivec3& Out)
{
    if (!std::isfinite(P.X) || !std::isfinite(P.Y) || !std::isfinite(P.Z))
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: position (%g, %g, %g) is not finite", Fn, P.X, P.Y, P.Z);
    const double N = std::ldexp(1.0, int(S->MaxDepth));
    double C[3] = {(P.X - S->Origin.X) / S->VoxelSize, (P.Y - S->Origin.Y) / S->VoxelSize, (P.Z - S->Origin.Z) / S->VoxelSize};
    for (double& X : C)
    {
        X = std::floor(X);
        if (!(X >= 0 && X < N))
            return Fail(SBR_ERROR_OUT_OF_RANGE, "%s: position (%g, %g, %g) is outside the scene", Fn, P.X, P.Y, P.Z);
    }
    Out = sbr_ivec3{int32_t(C[0]), int32_t(C[1]), int32_t(C[2])};
    return SBR_OK;
}

void EngineInsert(sbr_svo* S, sbr_ivec3 V, const Painter& P);
void EngineDelete(sbr_svo* S, sbr_ivec3 V);

sbr_result Insert(const char* Fn, sbr_svo* S, sbr_ivec3 V, const sbr_voxel_attr* A)
{
    if (sbr_result R = CheckVoxel(Fn, S, V)) return R;
    if (A && BadNormal(A->Normal)) return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: the normal is not finite", Fn);
    Painter P{};
    P.Operation = kAdd;
    P.V = DefaultVal(*S, A);
    P.HasNormal = S->HasNormal;
    if (S->HasNormal)
    {
        if (A && !ZeroNormal(A->Normal))
            P.V.N = SBR_PackNormal(A->Normal);
        else if (!DeriveNormal(*S, V.X, V.Y, V.Z, P.V.N))
            P.V.N = SBR_PackNormal(sbrv3{0, 1, 0});
    }
    EditState& E = GetEditState(*S);
    NeedWeights(*S, E);
    // The fast path first (fast_path.cpp); where it declines, nothing changed and the engine does it.
    if (FastInsert(*S, E, V.X, V.Y, V.Z, P.V))
    {
        MaybeAutoCompact(*S);
        return SBR_OK;
    }
    EngineInsert(S, V, P);
    return SBR_OK;
}

sbr_result Delete(const char* Fn, sbr_svo* S, sbr_ivec3 V)
{
    if (sbr_result R = CheckVoxel(Fn, S, V)) return R;
    EditState& E = GetEditState(*S);
    NeedWeights(*S, E);
    bool Removed = false;
    // The fast path first (fast_path.cpp); where it declines, nothing changed and the engine does it.
    if (FastDelete(*S, E, V.X, V.Y, V.Z, Removed))
    {
        if (Removed) MaybeAutoCompact(*S);
        return SBR_OK;
    }
    EngineDelete(S, V);
    return SBR_OK;
}

// The general engine's single-voxel edits, where the fast paths decline. Out of line, so that the
// fast paths above keep a small frame (W3: the inlined engine call cost about 25 instructions
// of register saves and restores per delete).
SBR_NOINLINE void EngineInsert(sbr_svo* S, sbr_ivec3 V, const Painter& P)
{
    PointShape Sh{V.X, V.Y, V.Z};
    Transact(*S, [&](Txn& T) { RunShape(T, Sh, P, nullptr); }, &V);
}

SBR_NOINLINE void EngineDelete(sbr_svo* S, sbr_ivec3 V)
{
    Painter P{};
    P.Operation = kRemove;
    PointShape Sh{V.X, V.Y, V.Z};
    // A one-voxel remove brush: the face neighbours it exposes get derived normals as a brush's do.
    Transact(*S, [&](Txn& T) {
        uint64_t Changed = 0;
        RunBrush(T, Sh, P, &Changed);
    }, &V);
}

} // namespace

} // namespace sbr

using namespace sbr;

extern "C" {

SBR_API sbr_result SBR_InsertVoxel(sbr_svo* Scene, sbr_ivec3 Voxel, const sbr_voxel_attr* Attr)
{
    return Guard("SBR_InsertVoxel", [&]() -> sbr_result {
        if (!Scene) return Fail(SBR_ERROR_NULL_POINTER, "SBR_InsertVoxel: Scene is NULL");
        return Insert("SBR_InsertVoxel", Scene, Voxel, Attr);
    });
}

SBR_API sbr_result SBR_DeleteVoxel(sbr_svo* Scene, sbr_ivec3 Voxel)
{
    return Guard("SBR_DeleteVoxel", [&]() -> sbr_result {
        if (!Scene) return Fail(SBR_ERROR_NULL_POINTER, "SBR_DeleteVoxel: Scene is NULL");
        return Delete("SBR_DeleteVoxel", Scene, Voxel);
    });
}

SBR_API sbr_result SBR_InsertVoxelAt(sbr_svo* Scene, sbr_dvec3 Position, const sbr_voxel_attr* Attr)
{
    return Guard("SBR_InsertVoxelAt", [&]() -> sbr_result {
        if (!Scene) return Fail(SBR_ERROR_NULL_POINTER, "SBR_InsertVoxelAt: Scene is NULL");
        sbr_ivec3 V{}; // set by ToVoxel when it succeeds (initialised: g++ cannot tell once Insert and Delete inline)
        if (sbr_result R = ToVoxel("SBR_InsertVoxelAt", Scene, Position, V)) return R;
        return Insert("SBR_InsertVoxelAt", Scene, V, Attr);
    });
}

SBR_API sbr_result SBR_DeleteVoxelAt(sbr_svo* Scene, sbr_dvec3 Position)
{
    return Guard("SBR_DeleteVoxelAt", [&]() -> sbr_result {
        if (!Scene) return Fail(SBR_ERROR_NULL_POINTER, "SBR_DeleteVoxelAt: Scene is NULL");
        sbr_ivec3 V{}; // set by ToVoxel when it succeeds (initialised: g++ cannot tell once Insert and Delete inline)
        if (sbr_result R = ToVoxel("SBR_DeleteVoxelAt", Scene, Position, V)) return R;
        return Delete("SBR_DeleteVoxelAt", Scene, V);
    });
}

SBR_API sbr_result SBR_ApplyBrush(sbr_svo* Scene, const sbr_brush* Brush, uint64_t* OutVoxelsChanged)
{
    return Guard("SBR_ApplyBrush", [&]() -> sbr_result {
        if (OutVoxelsChanged) *OutVoxelsChanged = 0;
        if (!Scene || !Brush) return Fail(SBR_ERROR_NULL_POINTER, "SBR_ApplyBrush: %s is NULL", !Scene ? "Scene" : "Brush");
        const sbr_brush& B = *Brush;
        // Shape and Op read as integers: a C caller may pass any value, and loading an
        // out-of-range value through the enum type is undefined in C++ (UBSan's enum check).
        static_assert(sizeof(sbr_brush_shape) == sizeof(int) && sizeof(sbr_brush_op) == sizeof(int), "int-sized enums");
        int ShapeValue, OpValue;
        std::memcpy(&ShapeValue, &B.Shape, sizeof ShapeValue);
        std::memcpy(&OpValue, &B.Op, sizeof OpValue);
        if (ShapeValue != SBR_BRUSH_SPHERE && ShapeValue != SBR_BRUSH_BOX)
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_ApplyBrush: unknown shape %d", ShapeValue);
        if (OpValue != SBR_BRUSH_ADD && OpValue != SBR_BRUSH_REMOVE && OpValue != SBR_BRUSH_PAINT)
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_ApplyBrush: unknown operation %d", OpValue);
        if (!std::isfinite(B.Centre.X) || !std::isfinite(B.Centre.Y) || !std::isfinite(B.Centre.Z))
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_ApplyBrush: centre is not finite");
        if (BadNormal(B.Normal)) return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_ApplyBrush: the normal is not finite");
        // Voxel units.
        const double Scale = B.World ? 1.0 / Scene->VoxelSize : 1.0;
        double C[3] = {B.Centre.X, B.Centre.Y, B.Centre.Z};
        if (B.World)
        {
            C[0] = (C[0] - Scene->Origin.X) * Scale;
            C[1] = (C[1] - Scene->Origin.Y) * Scale;
            C[2] = (C[2] - Scene->Origin.Z) * Scale;
        }
        double Ext[3];
        if (B.Shape == SBR_BRUSH_SPHERE)
        {
            if (!(B.Radius > 0) || !std::isfinite(B.Radius))
                return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_ApplyBrush: sphere radius %g must be finite and > 0", B.Radius);
            Ext[0] = Ext[1] = Ext[2] = B.Radius * Scale;
        }
        else
        {
            const double H[3] = {B.HalfExtent.X, B.HalfExtent.Y, B.HalfExtent.Z};
            for (int A = 0; A < 3; ++A)
            {
                if (!(H[A] > 0) || !std::isfinite(H[A]))
                    return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_ApplyBrush: box half extents must be finite and > 0");
                Ext[A] = H[A] * Scale;
            }
        }
        // Voxels whose centre may be inside, clamped to the scene (none: nothing to do).
        const double N = std::ldexp(1.0, int(Scene->MaxDepth));
        int32_t Lo[3], Hi[3];
        for (int A = 0; A < 3; ++A)
        {
            double L = std::ceil(C[A] - Ext[A] - 0.5), U = std::floor(C[A] + Ext[A] - 0.5);
            if (!(U >= 0) || !(L < N) || L > U) return SBR_OK;
            Lo[A] = int32_t(std::max(0.0, L));
            Hi[A] = int32_t(std::min(N - 1, U));
        }
        if (B.Op == SBR_BRUSH_PAINT && !Scene->AttrStride) return SBR_OK; // nothing to paint
        Painter P{};
        P.Operation = B.Op == SBR_BRUSH_ADD ? kAdd : B.Op == SBR_BRUSH_REMOVE ? kRemove : kPaint;
        sbr_voxel_attr A{B.Colour, B.Normal};
        P.V = DefaultVal(*Scene, &A);
        P.HasNormal = Scene->HasNormal;
        if (P.Operation == kPaint) P.SetN = false;
        if (Scene->HasNormal && P.Operation == kAdd)
        {
            if (!ZeroNormal(B.Normal))
                P.V.N = SBR_PackNormal(B.Normal);
            else
            {
                P.Uniform = false;
                P.NormalKind = B.Shape == SBR_BRUSH_SPHERE ? 1 : 2;
                P.Cx = C[0]; P.Cy = C[1]; P.Cz = C[2];
                P.Hx = Ext[0]; P.Hy = Ext[1]; P.Hz = Ext[2];
            }
        }
        uint64_t Changed = 0;
        if (B.Shape == SBR_BRUSH_SPHERE)
        {
            const SphereShape Sh(C[0], C[1], C[2], Ext[0] * Ext[0], Lo, Hi);
            Transact(*Scene, [&](Txn& T) { RunBrush(T, Sh, P, &Changed); });
        }
        else
        {
            BoxShape Sh{{C[0] - Ext[0], C[1] - Ext[1], C[2] - Ext[2]}, {C[0] + Ext[0], C[1] + Ext[1], C[2] + Ext[2]},
                        {Lo[0], Lo[1], Lo[2]}, {Hi[0], Hi[1], Hi[2]}};
            Transact(*Scene, [&](Txn& T) { RunBrush(T, Sh, P, &Changed); });
        }
        if (OutVoxelsChanged) *OutVoxelsChanged = Changed;
        return SBR_OK;
    });
}

} // extern "C"
