// The general edit engine's shared vocabulary (private to src/edit): what an edit does to the
// voxels it reaches (Painter), and the entry points of the engine (engine.cpp) and of the
// exposed-normal refresh (exposed_normals.cpp). The shapes are in shapes.h, the transaction every
// engine edit runs in is in transaction.h.
//
// The engine: one recursive pass serves every edit. It visits only the octants a shape touches;
// an octant the shape covers becomes a (coarse) leaf or empty at once, one it cuts is descended
// into, splitting a coarse leaf into eight when needed. On the way back up, a node whose eight
// children are leaves with the same attributes merges into a leaf of its parent, and an empty node
// disappears. A node whose set of stored children changes gets a new sibling array: in its own
// block when a run is free there, else in another block behind a far pointer; every moved child is
// re-encoded for its new place (near only when its own children share the new block) and its
// attribute run moves with it. Orphaned runs go to per-block free lists when the edit commits.
#pragma once

#include "core/bits.h"
#include "edit/edit.h"

#include <algorithm>
#include <cmath>

// The engine's small per-node helpers, which the compiler would leave out of line: forced inline
// so that the recursive pass keeps them in its body.
#if defined(__GNUC__)
#define SBR_EDIT_INLINE SBR_ALWAYS_INLINE
#else
#define SBR_EDIT_INLINE inline
#endif

namespace sbr {

struct Transaction;
struct RegionSource;

enum Op : uint32_t { kAdd = 0, kRemove = 1, kPaint = 2 };

// The attributes of each voxel of a set, by Morton code (sorted, one entry per voxel): packed
// colour and normal (Painter::SetC and SetN say which of them an edit stores).
struct KeyedAttrs
{
    uint64_t Key;
    uint32_t C, N;
    uint32_t U = 0; // 0, or 1 + the index of the voxel's row of user channels (Painter::KeyRows)
    bool operator<(uint64_t K) const { return Key < K; }
};

// The first entry of [Begin, End) whose key is not below K, by galloping from From (entries
// before From are all below K): cheap when K lies a few entries on, as in a walk in key order.
inline const KeyedAttrs* GallopTo(const KeyedAttrs* From, const KeyedAttrs* End, uint64_t K)
{
    size_t Step = 1;
    const KeyedAttrs* Lo = From;
    while (size_t(End - Lo) > Step && Lo[Step].Key < K)
    {
        Lo += Step;
        Step *= 2;
    }
    const KeyedAttrs* Hi = size_t(End - Lo) > Step ? Lo + Step + 1 : End;
    return std::lower_bound(Lo, Hi, K);
}

// Searches of sorted keys that mostly come in increasing order (the engine visits octants in
// Morton order): each search gallops on from the previous answer, or starts over when its key
// is below the previous one, so any order gives the right answer.
struct KeyCursor
{
    const KeyedAttrs *Begin = nullptr, *End = nullptr;
    mutable const KeyedAttrs* At = nullptr;
    mutable uint64_t Last = 0;
    KeyCursor() = default;
    KeyCursor(const KeyedAttrs* B, const KeyedAttrs* E) : Begin(B), End(E), At(B) {}
    const KeyedAttrs* Seek(uint64_t K) const
    {
        At = K < Last ? std::lower_bound(Begin, End, K) : GallopTo(At, End, K);
        Last = K;
        return At;
    }
};
// The destination attributes of the box [X, X + H)^3 of a paste, which the pasted scene fills
// with one value: the value the shape's classification of that octant found (region.h).
VoxelAttrs SourceValue(const RegionSource& R, int32_t X, int32_t Y, int32_t Z, int32_t H);

// What a shape does to a leaf box: the value it stores (Add) or paints over Old (Paint).
struct Painter
{
    Op Operation;
    VoxelAttrs V;
    bool SetC = true, SetN = true;
    bool Uniform = true;       // value independent of the box
    uint32_t NormalKind = 0;   // 0: V.N; 1: radial from Centre; 2: box face
    double Cx = 0, Cy = 0, Cz = 0, Hx = 0, Hy = 0, Hz = 0;
    bool HasNormal = false;
    KeyCursor Keyed; // per voxel (VoxelSetShape's voxels), when Keyed.Begin is set
    const RegionSource* Source = nullptr; // a paste: the value comes from the pasted scene
    // User channels (value_rows.h): an add stores the row AddRow (every user channel); a paint
    // takes the channels of PaintMask (bit C: user channel C) from the row PaintRow and keeps the
    // others. Rows are interned on first use, inside the edit's transaction.
    ValueRows* Rows = nullptr;
    const uint8_t* AddRow = nullptr;
    const uint8_t* PaintRow = nullptr;
    const uint8_t* KeyRows = nullptr; // per voxel (Keyed): KeyedAttrs::U - 1 indexes these rows
    uint32_t PaintMask = 0;
    mutable uint32_t AddU = 0, LastOld = 0, LastNew = 0; // the last paint's rows (most octants repeat them)
    // Changed counts voxels whose attributes alone changed too (a paste; a brush counts only
    // the voxels it adds or removes, and the ones it paints).
    bool ExactCount = false;
    VoxelAttrs Apply(VoxelAttrs Old, int32_t X, int32_t Y, int32_t Z, int32_t H) const
    {
        if (Source) return SourceValue(*Source, X, Y, Z, H);
        VoxelAttrs R = Old;
        if (Keyed.Begin) // H is 1: the set's shape covers single voxels only
        {
            const uint64_t K = Morton(X, Y, Z);
            const KeyedAttrs* It = Keyed.Seek(K);
            if (It != Keyed.End && It->Key == K)
            {
                if (SetC) R.C = It->C;
                if (SetN) R.N = It->N;
                if (Rows && It->U) // the entry's row of KeyRows
                {
                    const uint8_t* Row = KeyRows + size_t(It->U - 1) * Rows->Width();
                    R.U = Operation == kAdd ? Rows->Intern(Row) : Rows->Merge(Old.U, PaintMask, Row);
                }
            }
            return R;
        }
        if (Rows) R.U = Operation == kAdd ? AddValues() : PaintMask ? PaintValues(Old.U) : Old.U;
        if (SetC) R.C = V.C;
        if (SetN)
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
    uint32_t AddValues() const
    {
        if (!AddU) AddU = Rows->Intern(AddRow);
        return AddU;
    }
    uint32_t PaintValues(uint32_t Old) const
    {
        if (Old != LastOld || !LastNew)
        {
            LastOld = Old;
            LastNew = Rows->Merge(Old, PaintMask, PaintRow);
        }
        return LastNew;
    }
};

// One pass of the engine over the octants Sh touches, inside transaction T; Changed (optional)
// grows by the voxels it changed; RemovedBoxes (optional) receives every leaf box (x, y, z, side)
// a remove emptied. Instantiated in engine.cpp for PointShape, VoxelSetShape, SphereShape and
// BoxShape (shapes.h).
template <typename Shape>
void RunShape(Transaction& T, const Shape& Sh, const Painter& P, uint64_t* Changed, Vec<int32_t>* RemovedBoxes = nullptr);
// A brush: RunShape, then, for a remove in a scene with normals (unless the options keep them),
// RefreshExposed for the voxels it exposed. Instantiated for PointShape, VoxelSetShape, SphereShape and BoxShape.
template <typename Shape>
void RunBrush(Transaction& T, const Shape& Sh, const Painter& P, uint64_t* Changed);
// Every occupied voxel with a face neighbour in a box of T.E.RemovedBoxes gets a normal derived
// from its neighbours, as after a single delete (exposed_normals.cpp); with Keep (inclusive
// voxel bounds Keep[0..2], Keep[3..5]), the voxels inside that box keep theirs (a replace-paste
// sets them from the pasted scene).
void RefreshExposed(Transaction& T, const int32_t* Keep = nullptr);

// The packed normal (Sx, Sy, Sz) normalised: the sum of the offsets away from the occupied
// neighbours. False when it is zero (they cancel). One rule for DeriveNormal and the refresh.
inline bool PackDerived(int32_t Sx, int32_t Sy, int32_t Sz, uint32_t& Packed)
{
    if (!(Sx | Sy | Sz)) return false;
    double L = std::sqrt(double(Sx * Sx + Sy * Sy + Sz * Sz));
    Packed = SBR_PackNormal(sbrv3{float(Sx / L), float(Sy / L), float(Sz / L)});
    return true;
}

} // namespace sbr
