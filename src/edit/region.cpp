// Region copy and paste (region.h says how they run): reading the pasted scene (Probe, the
// comparison of two trees), the engine passes of a paste, and the C API (SBR_CopyRegion,
// SBR_PasteRegion).
#include "edit/region.h"
#include "edit/transaction.h"

#include <cmath>
#include <cstring>

namespace sbr {

namespace {

uint32_t Word32(const uint8_t* P)
{
    uint32_t V;
    std::memcpy(&V, P, 4);
    return V;
}

// The attributes of a record of scene S, packed as the engine keeps them.
VoxelAttrs OwnAttrs(const sbr_svo& S, const uint8_t* Rec)
{
    VoxelAttrs V;
    if (!Rec) return V;
    if (S.HasColour) V.C = Word32(Rec + S.ColourOffset);
    if (S.HasNormal) V.N = Word32(Rec + S.NormalOffset);
    return V;
}

// What the source holds in a region [Lo, Hi) (source voxels) below a node: whether some of it is
// empty, some occupied, and the value of the occupied part while it is one value.
struct RegionScan
{
    const RegionSource& R;
    const bool Attrs;
    int32_t Lo[3], Hi[3];
    bool Occ = false, Hole = false, Mixed = false;
    VoxelAttrs V;

    void Leaf(VoxelAttrs A)
    {
        if (!Occ) V = A;
        else if (Attrs && A != V) Mixed = true;
        Occ = true;
        Mixed = Mixed || Hole;
    }
    void Empty()
    {
        Hole = true;
        Mixed = Mixed || Occ;
    }
    // The node N whose box is [O, O + Side)^3.
    void Node(NodeRef N, const int32_t* O, int32_t Side)
    {
        const sbr_svo& S = *R.Src;
        const uint32_t W = S.Node(N);
        const int32_t H = Side / 2;
        for (uint32_t I = 0; I < 8 && !Mixed; ++I)
        {
            const int32_t C[3] = {O[0] + int32_t(I & 1) * H, O[1] + int32_t(I >> 1 & 1) * H, O[2] + int32_t(I >> 2) * H};
            bool Meets = true, Inside = true;
            for (int A = 0; A < 3; ++A)
            {
                Meets = Meets && C[A] < Hi[A] && C[A] + H > Lo[A];
                Inside = Inside && C[A] >= Lo[A] && C[A] + H <= Hi[A];
            }
            if (!Meets) continue;
            if (!(OccupiedMask(W) >> I & 1u)) Empty();
            else if (LeafMask(W) >> I & 1u) Leaf(R.Map(N, I));
            else if (Inside) Mixed = true; // a stored node never holds one value (builds and edits merge those)
            else Node(S.Child(N, I), C, H);
        }
    }
};

uint64_t Volume(int32_t H) { return uint64_t(H) * uint64_t(H) * uint64_t(H); }

// The occupied voxels below the stored node N of scene S (its box of side Side at X, Y, Z); with
// Removed, the boxes of its leaves are appended.
uint64_t CountBelow(const sbr_svo& S, NodeRef N, int32_t X, int32_t Y, int32_t Z, int32_t Side, Vec<int32_t>* Removed)
{
    const uint32_t W = S.Node(N);
    const int32_t H = Side / 2;
    uint64_t Count = 0;
    for (uint32_t M = OccupiedMask(W); M; M &= M - 1)
    {
        const uint32_t I = LowBit32(M);
        const int32_t CX = X + int32_t(I & 1) * H, CY = Y + int32_t(I >> 1 & 1) * H, CZ = Z + int32_t(I >> 2) * H;
        if (LeafMask(W) >> I & 1u)
        {
            Count += Volume(H);
            if (Removed) Removed->insert(Removed->end(), {CX, CY, CZ, H});
        }
        else
            Count += CountBelow(S, S.Child(N, I), CX, CY, CZ, H, Removed);
    }
    return Count;
}

// The compared trees: the destination D and the source (its records mapped by R).
struct TreeDiff
{
    const sbr_svo& D;
    const RegionSource& R;
    const bool Attrs;
    Vec<int32_t>* Removed;

    // Octant I of the side S (a node of scene Sc): nothing, a leaf or a stored node.
    RegionSide Child(const RegionSide& S, const sbr_svo& Sc, bool Source, uint32_t I) const
    {
        if (S.K != RegionSide::kNode) return S;
        const uint32_t W = Sc.Node(S.R);
        RegionSide C;
        if (!(OccupiedMask(W) >> I & 1u)) return C;
        if (LeafMask(W) >> I & 1u)
        {
            C.K = RegionSide::kLeaf;
            // (the destination is being edited: its records as they are now, group_records.h)
            if (Attrs) C.V = Source ? R.Map(S.R, I) : R.Own(Sc, S.R, I);
            return C;
        }
        C.K = RegionSide::kNode;
        C.R = Sc.Child(S.R, I);
        return C;
    }
    uint64_t Run(const RegionSide& A, const RegionSide& B, int32_t X, int32_t Y, int32_t Z, int32_t H) const
    {
        if (A.K == RegionSide::kEmpty && B.K == RegionSide::kEmpty) return 0;
        if (A.K != RegionSide::kNode && B.K != RegionSide::kNode)
        {
            if (A.K == RegionSide::kLeaf && B.K == RegionSide::kLeaf) return Attrs && A.V != B.V ? Volume(H) : 0;
            if (A.K == RegionSide::kLeaf && Removed) Removed->insert(Removed->end(), {X, Y, Z, H});
            return Volume(H);
        }
        if (A.K == RegionSide::kEmpty) return CountBelow(*R.Src, B.R, X, Y, Z, H, nullptr);
        if (B.K == RegionSide::kEmpty) return CountBelow(D, A.R, X, Y, Z, H, Removed);
        const int32_t Q = H / 2;
        uint64_t Count = 0;
        for (uint32_t I = 0; I < 8; ++I)
            Count += Run(Child(A, D, false, I), Child(B, *R.Src, true, I), X + int32_t(I & 1) * Q, Y + int32_t(I >> 1 & 1) * Q,
                         Z + int32_t(I >> 2) * Q, Q);
        return Count;
    }
};

} // namespace

VoxelAttrs RegionSource::Map(NodeRef N, uint32_t Oct) const
{
    VoxelAttrs V;
    const uint8_t* Rec = Src->Attr(N, Oct);
    if (DstColour) V.C = Rec && Src->HasColour ? Word32(Rec + Src->ColourOffset) : DefColour;
    if (DstNormal) V.N = Rec && Src->HasNormal ? Word32(Rec + Src->NormalOffset) : DefNormal;
    if (!Rows) return V;
    uint8_t Row[kMaxChannels * kMaxValueBytes];
    std::memcpy(Row, Defaults, Rows->Width());
    const uint32_t Index = Src->HasRecords() ? Src->RecordIndex(N, Oct) : 0;
    for (uint32_t C = 0; C < Rows->Channels(); ++C)
        if (From[C] >= 0)
        {
            ChannelValue Value;
            ReadChannelValue(*Src, uint32_t(From[C]), N.Blk, Index, Value);
            std::memcpy(Row + Offset[C], Value.Bytes, ValueBytes(Rows->ChannelOf(C)));
        }
    V.U = Rows->Intern(Row);
    return V;
}

VoxelAttrs RegionSource::Own(const sbr_svo& D, NodeRef N, uint32_t Oct) const
{
    if (!Rows) return OwnAttrs(D, D.Edit ? D.Edit->Groups.Live(D, N, Oct) : D.Attr(N, Oct));
    uint8_t Row[kMaxChannels * kMaxValueBytes + 8];
    D.Edit->Groups.FullRow(D, N, Oct, Row);
    VoxelAttrs V = OwnAttrs(D, Row);
    V.U = Rows->Intern(Row + D.Edit->Groups.L.Offset[1]);
    return V;
}

namespace {

// The destination box [X, X + H)^3 in source voxels, clipped to the pasted ones: Lo, Hi; false
// when nothing is left. InExt: nothing was clipped.
bool ClipBox(const RegionSource& R, int32_t X, int32_t Y, int32_t Z, int32_t H, int32_t* Lo, int32_t* Hi, bool& InExt)
{
    const int32_t P[3] = {X, Y, Z};
    InExt = true;
    for (int A = 0; A < 3; ++A)
    {
        int64_t L = int64_t(P[A]) - R.Off[A], U = L + H;
        if (L < R.Lo[A]) L = R.Lo[A], InExt = false;
        if (U > R.Hi[A]) U = R.Hi[A], InExt = false;
        if (L >= U) return false;
        Lo[A] = int32_t(L);
        Hi[A] = int32_t(U);
    }
    return true;
}

// The octant of node N (box [O, O + Side)^3) holding all of [Lo, Hi), or 8 when none does.
uint32_t OctantHolding(const int32_t* O, int32_t Side, const int32_t* Lo, const int32_t* Hi)
{
    const int32_t Half = Side / 2;
    uint32_t I = 0;
    for (int A = 0; A < 3; ++A)
    {
        const bool Upper = Lo[A] - O[A] >= Half;
        if (!Upper && Hi[A] - O[A] > Half) return 8;
        I |= uint32_t(Upper) << A;
    }
    return I;
}

// One step of a descent: P moves to its octant holding all of [Lo, Hi) (true), or stops (false):
// the region splits there, or the octant is empty or a leaf (P.Stop, P.V say which).
bool Descend(const RegionSource& R, ProbeStart& P, const int32_t* Lo, const int32_t* Hi)
{
    if (P.Stop != ProbeStart::kNode) return false;
    const uint32_t I = OctantHolding(P.O, P.Side, Lo, Hi);
    if (I == 8) return false;
    const sbr_svo& S = *R.Src;
    const uint32_t W = S.Node(P.N);
    if (!(OccupiedMask(W) >> I & 1u))
    {
        P.Stop = ProbeStart::kEmpty;
        return false;
    }
    if (LeafMask(W) >> I & 1u)
    {
        P.Stop = ProbeStart::kLeaf;
        P.V = R.Map(P.N, I);
        return false;
    }
    const int32_t Half = P.Side / 2;
    P.N = S.Child(P.N, I);
    for (int A = 0; A < 3; ++A) P.O[A] += int32_t(I >> A & 1u) * Half;
    P.Side = Half;
    return true;
}

ProbeStart Root(const sbr_svo& S)
{
    ProbeStart P;
    P.N = S.Root;
    P.Side = int32_t(1) << S.MaxDepth;
    return P;
}

} // namespace

ProbeStart Locate(const RegionSource& R, int32_t X, int32_t Y, int32_t Z, int32_t H)
{
    ProbeStart P = Root(*R.Src);
    int32_t Lo[3], Hi[3];
    bool InExt;
    if (ClipBox(R, X, Y, Z, H, Lo, Hi, InExt))
        while (Descend(R, P, Lo, Hi)) {}
    return P;
}

ProbeResult Probe(const RegionSource& R, int32_t X, int32_t Y, int32_t Z, int32_t H, bool Attrs, const ProbeStart* From)
{
    ProbeResult Out;
    RegionScan Sc{R, Attrs, {0, 0, 0}, {0, 0, 0}, false, false, false, VoxelAttrs{}};
    if (!ClipBox(R, X, Y, Z, H, Sc.Lo, Sc.Hi, Out.InExt)) return Out;
    Out.Meets = true;
    ProbeStart P = From ? *From : Root(*R.Src);
    if (P.Stop == ProbeStart::kNode && Out.InExt && H == P.Side) // the start node's own box (the source's whole cube, say)
    {
        Out.K = OccupiedMask(R.Src->Node(P.N)) ? ProbeResult::kNode : ProbeResult::kEmpty;
        Out.Node = P.N;
        return Out;
    }
    // Down the octants that hold the whole region; then a scan of the node where it splits.
    while (Descend(R, P, Sc.Lo, Sc.Hi))
        if (Out.InExt && P.Side == H)
        {
            Out.K = ProbeResult::kNode;
            Out.Node = P.N;
            return Out;
        }
    if (P.Stop != ProbeStart::kNode) // the box lies in an empty octant or a leaf of the source
    {
        Out.K = P.Stop == ProbeStart::kEmpty ? ProbeResult::kEmpty : ProbeResult::kFull;
        Out.V = P.V;
        return Out;
    }
    Sc.Node(P.N, P.O, P.Side);
    Out.K = Sc.Mixed ? ProbeResult::kMixed : !Sc.Occ ? ProbeResult::kEmpty : Sc.Hole ? ProbeResult::kMixed : ProbeResult::kFull;
    Out.V = Sc.V;
    return Out;
}

VoxelAttrs SourceValue(const RegionSource& R, int32_t X, int32_t Y, int32_t Z, int32_t H) { return R.Found[Log2(H)][Octant(X, Y, Z, H)]; }

uint64_t DiffRegion(const sbr_svo& D, const RegionSide& Dst, const RegionSource& R, NodeRef From, int32_t X, int32_t Y, int32_t Z,
                    int32_t H, bool Attrs, Vec<int32_t>* Removed)
{
    RegionSide Src;
    Src.K = RegionSide::kNode;
    Src.R = From;
    return TreeDiff{D, R, Attrs, Removed}.Run(Dst, Src, X, Y, Z, H);
}

namespace {

// The source and the destination voxels [ILo, IHi] (inclusive, clipped) it covers.
struct PastePlan
{
    RegionSource R;
    int32_t ILo[3], IHi[3];
    bool Clipped;
};

// Plans pasting Src's voxels [Lo, Hi) at destination = source + Off into Dst; false when no
// voxel of them falls inside Dst.
bool Plan(const sbr_svo& Dst, const sbr_svo& Src, const int64_t* Off, const int64_t* Lo, const int64_t* Hi, PastePlan& Out)
{
    RegionSource& R = Out.R;
    R.Src = &Src;
    R.DstColour = Dst.HasColour;
    R.DstNormal = Dst.HasNormal;
    R.DefColour = 0xFFFFFFFFu; // SBR_InsertVoxel's colour when none is given
    R.DefNormal = SBR_PackNormal(sbrv3{0, 1, 0});
    if (Dst.UserChannels())
    {
        R.Rows = &Dst.Edit->Values; // (the paste's transaction fills it)
        ValueRows::Layout(Dst, R.Offset, R.Defaults);
        const ChannelTable T = ChannelsOf(Src);
        for (uint32_t C = 0; C < Dst.UserChannels(); ++C)
        {
            const int F = FindChannel(T, Dst.Channels->Table.Entries[Dst.Channels->Builtins + C].Name);
            R.From[C] = F >= 0 && !T.Entries[F].Builtin ? F : -1;
        }
    }
    const int64_t N = int64_t(1) << Dst.MaxDepth;
    Out.Clipped = false;
    bool Any = true;
    for (int A = 0; A < 3; ++A)
    {
        R.Off[A] = Off[A];
        R.Lo[A] = Lo[A];
        R.Hi[A] = Hi[A];
        const int64_t L = Lo[A] + Off[A], U = Hi[A] - 1 + Off[A];
        Out.Clipped = Out.Clipped || L < 0 || U >= N;
        const int64_t CL = std::max<int64_t>(L, 0), CU = std::min<int64_t>(U, N - 1);
        Any = Any && CL <= CU;
        Out.ILo[A] = int32_t(std::max<int64_t>(CL, 0));
        Out.IHi[A] = int32_t(std::max<int64_t>(std::min<int64_t>(CU, N - 1), 0));
    }
    return Any;
}

SourceShape ShapeFor(const PastePlan& Pl, const sbr_svo& Dst, RegionPass Pass, bool CopyOver)
{
    SourceShape Sh{&Pl.R, Pass, CopyOver, {Pl.ILo[0], Pl.ILo[1], Pl.ILo[2]}, {Pl.IHi[0], Pl.IHi[1], Pl.IHi[2]}, Dst.HasRecords()};
    return Sh;
}

// The passes of a paste (region.h) in transaction T; returns the voxels changed.
uint64_t RunPaste(Transaction& T, const PastePlan& Pl, sbr_paste_mode Mode)
{
    Painter Add{};
    Add.Operation = kAdd;
    Add.Source = &Pl.R;
    Add.Uniform = false;
    Add.ExactCount = true;
    Add.HasNormal = T.S.HasNormal;
    Painter Remove{};
    Remove.Operation = kRemove;
    const bool Normals = Mode != SBR_PASTE_UNION && T.S.HasNormal && T.E.NeighbourNormals;
    T.E.RemovedBoxes.clear();
    Vec<int32_t>* Removed = Normals ? &T.E.RemovedBoxes : nullptr;
    uint64_t Changed = 0;
    if (Mode == SBR_PASTE_REPLACE)
    {
        RunShape(T, ShapeFor(Pl, T.S, kPassRemoveEmpty, true), Remove, &Changed, Removed);
        RunShape(T, ShapeFor(Pl, T.S, kPassAdd, true), Add, &Changed, Removed);
    }
    else if (Mode == SBR_PASTE_UNION)
        RunShape(T, ShapeFor(Pl, T.S, kPassAdd, false), Add, &Changed, nullptr);
    else
        RunShape(T, ShapeFor(Pl, T.S, kPassSubtract, false), Remove, &Changed, Removed);
    if (Removed && Mode == SBR_PASTE_REPLACE) // only removed boxes on the extent's faces expose voxels outside it
    {
        Vec<int32_t>& B = *Removed;
        size_t Kept = 0;
        for (size_t I = 0; I + 3 < B.size(); I += 4)
        {
            bool Face = false;
            for (int A = 0; A < 3; ++A) Face = Face || B[I + A] <= Pl.ILo[A] || B[I + A] + B[I + 3] - 1 >= Pl.IHi[A];
            if (!Face) continue;
            for (int K = 0; K < 4; ++K) B[Kept + K] = B[I + K];
            Kept += 4;
        }
        B.resize(Kept);
    }
    if (Removed && !Removed->empty())
    {
        const int32_t Keep[6] = {Pl.ILo[0], Pl.ILo[1], Pl.ILo[2], Pl.IHi[0], Pl.IHi[1], Pl.IHi[2]};
        RefreshExposed(T, Mode == SBR_PASTE_REPLACE ? Keep : nullptr);
    }
    return Changed;
}

// A finished copy becomes a scene as if built: without edit state (undo logs, change list,
// weights; the next edit makes them again), its records in the built layout and with no spare
// capacity in its arrays, so that it costs what it holds. Only when the copy orphaned no node
// slot or far pointer (it never does: it only adds to an empty scene), so that no free list is
// lost; the free record runs the group re-lay left go with the packing.
void Settle(sbr_svo& S) noexcept
{
    if (!S.Edit || S.Edit->Waste) return;
    for (const Block* B : S.Blocks)
        if (B->Edit.WasteFarPtrs || B->Edit.WasteSlots) return;
    if (S.HasRecords())
    {
        RecordLayout L;
        L.Of(S);
        for (Block* B : S.Blocks)
            try
            {
                PackRecords(*B, L);
            }
            catch (...) // out of memory: the scene stays an edited one
            {
                return;
            }
    }
    DestroyEditState(S);
    for (Block* B : S.Blocks)
    {
        B->Edit = BlockEdit();
        Vec<float>(HookAllocator<float>(&S.Mem)).swap(B->Weight);
        Vec<FreeRecordRun>(HookAllocator<FreeRecordRun>(&S.Mem)).swap(B->FreeRecs);
        try
        {
            B->Records().shrink_to_fit();
            B->GroupBase.shrink_to_fit();
            B->FarPtrs.shrink_to_fit();
        }
        catch (...) // out of memory: the spare capacity stays
        {
        }
    }
}

} // namespace

} // namespace sbr

using namespace sbr;

extern "C" {

SBR_API sbr_result SBR_CopyRegion(const sbr_svo* Scene, sbr_ivec3 Min, sbr_ivec3 Max, sbr_svo** OutRegion)
{
    return Guard("SBR_CopyRegion", [&]() -> sbr_result {
        if (!OutRegion) return Fail(SBR_ERROR_NULL_POINTER, "SBR_CopyRegion: OutRegion is NULL");
        *OutRegion = nullptr;
        if (!Scene) return Fail(SBR_ERROR_NULL_POINTER, "SBR_CopyRegion: Scene is NULL");
        const int64_t Mn[3] = {Min.X, Min.Y, Min.Z}, Mx[3] = {Max.X, Max.Y, Max.Z};
        const int64_t N = int64_t(1) << Scene->MaxDepth;
        int64_t Lo[3], Hi[3], Size = 1;
        for (int A = 0; A < 3; ++A)
        {
            if (Mn[A] > Mx[A])
                return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_CopyRegion: Min (%d, %d, %d) is above Max (%d, %d, %d) on axis %d", Min.X,
                            Min.Y, Min.Z, Max.X, Max.Y, Max.Z, A);
            Lo[A] = std::max<int64_t>(Mn[A], 0);
            Hi[A] = std::min<int64_t>(Mx[A], N - 1) + 1;
            if (Lo[A] >= Hi[A])
                return Fail(SBR_ERROR_OUT_OF_RANGE, "SBR_CopyRegion: the box [(%d, %d, %d), (%d, %d, %d)] meets no voxel of the scene [0, %lld)",
                            Min.X, Min.Y, Min.Z, Max.X, Max.Y, Max.Z, (long long)N);
            Size = std::max(Size, Hi[A] - Lo[A]);
        }
        uint32_t Depth = 1;
        while ((int64_t(1) << Depth) < Size) ++Depth;
        sbr_empty_scene_desc D{};
        D.MaxDepth = Depth;
        D.ScaleExponent = std::min(std::max(Scene->ScaleExponent - int32_t(Scene->MaxDepth) + int32_t(Depth), SBR_MIN_SCALE_EXPONENT),
                                   SBR_MAX_SCALE_EXPONENT);
        D.VoxelSize = Scene->VoxelSize;
        D.Origin = sbr_dvec3{Scene->Origin.X + double(Lo[0]) * Scene->VoxelSize, Scene->Origin.Y + double(Lo[1]) * Scene->VoxelSize,
                             Scene->Origin.Z + double(Lo[2]) * Scene->VoxelSize};
        D.HasColour = Scene->HasColour;
        D.HasNormal = Scene->HasNormal;
        D.Allocator = Scene->Mem.Hooks;
        sbr_svo* New = nullptr;
        if (sbr_result R = SBR_CreateEmptyScene(&D, &New)) return R;
        SceneOwner Own(New);
        CopyPalette(*New, *Scene);
        if (Scene->UserChannels()) // the copy has the source's channel table (design 2.12)
        {
            AttachChannels(*New, ChannelsOf(*Scene));
            RecordLayout L;
            L.Of(*New);
            for (Block* B : New->Blocks)
            {
                if (B->GroupBase.empty()) BuildDirectory(*B);
                L.NewStreams(*New, *B);
            }
            GetEditState(*New);
        }
        for (int A = 0; A < 3; ++A) New->Extent[A] = uint32_t(Hi[A] - Lo[A]);
        const int64_t Off[3] = {-Lo[0], -Lo[1], -Lo[2]};
        PastePlan Pl;
        Plan(*New, *Scene, Off, Lo, Hi, Pl);
        Transact(*New, [&](Transaction& T) { RunPaste(T, Pl, SBR_PASTE_UNION); });
        Settle(*New);
        *OutRegion = Own.Release();
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_PasteRegion(sbr_svo* Scene, const sbr_svo* Source, sbr_ivec3 Offset, sbr_paste_mode Mode,
                                   sbr_paste_result* OutResult)
{
    return Guard("SBR_PasteRegion", [&]() -> sbr_result {
        if (OutResult) *OutResult = sbr_paste_result{};
        if (!Scene || !Source) return Fail(SBR_ERROR_NULL_POINTER, "SBR_PasteRegion: %s is NULL", !Scene ? "Scene" : "Source");
        if (Scene == Source) return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_PasteRegion: Source is Scene (copy a region of it first)");
        // Channels match by name; one of the same name must have the same type and reduction.
        const ChannelTable DT = ChannelsOf(*Scene), ST = ChannelsOf(*Source);
        for (uint32_t C = 0; C < DT.Count; ++C)
        {
            const int F = FindChannel(ST, DT.Entries[C].Name);
            if (F < 0 || DT.Entries[C].Builtin) continue;
            const Channel &A = DT.Entries[C], &B = ST.Entries[F];
            if (B.Builtin || A.Type != B.Type || A.Components != B.Components || A.Reduce != B.Reduce)
                return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_PasteRegion: channel \"%s\" is %s x %u (%s) in Scene but %s x %u (%s) in Source",
                            A.Name, TypeName(A.Type), A.Components, ReductionName(A.Reduce), TypeName(B.Type), B.Components,
                            ReductionName(B.Reduce));
        }
        if (Scene->UserChannels()) GetEditState(*Scene); // (the plan points to its value rows)
        // Read as an integer: a C caller may pass any value (loading it through the enum is undefined).
        static_assert(sizeof(sbr_paste_mode) == sizeof(int), "int-sized enum");
        int ModeValue;
        std::memcpy(&ModeValue, &Mode, sizeof ModeValue);
        if (ModeValue != SBR_PASTE_REPLACE && ModeValue != SBR_PASTE_UNION && ModeValue != SBR_PASTE_SUBTRACT)
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_PasteRegion: unknown mode %d", ModeValue);
        const int64_t Cube = int64_t(1) << Source->MaxDepth;
        const int64_t Off[3] = {Offset.X, Offset.Y, Offset.Z}, Lo[3] = {0, 0, 0};
        const int64_t Hi[3] = {Source->Extent[0] ? int64_t(Source->Extent[0]) : Cube, Source->Extent[1] ? int64_t(Source->Extent[1]) : Cube,
                               Source->Extent[2] ? int64_t(Source->Extent[2]) : Cube};
        PastePlan Pl;
        const bool Any = Plan(*Scene, *Source, Off, Lo, Hi, Pl);
        if (OutResult) OutResult->Clipped = Pl.Clipped ? 1u : 0u;
        if (!Any) return SBR_OK;
        uint64_t Changed = 0;
        Transact(*Scene, [&](Transaction& T) { Changed = RunPaste(T, Pl, sbr_paste_mode(ModeValue)); });
        if (OutResult) OutResult->VoxelsChanged = Changed;
        return SBR_OK;
    });
}

} // extern "C"
