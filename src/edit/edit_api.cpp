// The C API of dynamic edits: single voxels (SBR_InsertVoxel, SBR_DeleteVoxel and their world
// position forms) and brushes (SBR_ApplyBrush). Arguments are checked here; nothing changes when
// a check fails.
//
// The paths an edit takes, in order:
//  - a single voxel: the fast path (fast_path.cpp: FastInsert / FastDelete) when it applies (it
//    changes nothing when it declines; it declines deletes that expose normals), else the general
//    engine (engine.cpp) in a transaction, as a one-voxel shape; a delete there refreshes the
//    normals it exposes as a remove brush does;
//  - a brush: the general engine in a transaction (RunBrush), then, for a remove in a scene with
//    normals, the exposed-normal refresh (exposed_normals.cpp) in the same transaction;
//  - after either, an automatic compaction when the waste is over the scene's limit (compact.cpp).
// Every path is all or nothing: a failure (out of memory) leaves the scene as it was.
#include "edit/shapes.h"
#include "edit/transaction.h"

#include <cstring>

namespace sbr {

namespace {

VoxelAttrs DefaultVal(const sbr_svo& S, const sbr_voxel_attr* A)
{
    VoxelAttrs V;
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

// Channel values a call gives (sbr_channel_value): the built-ins' packed values where listed, and
// the user channels' row (value_rows.h layout: each user channel's value in table order), each
// channel's default where not listed; Mask has bit C for user channel C listed.
struct GivenValues
{
    uint8_t Row[kMaxChannels * kMaxValueBytes];
    uint32_t Mask = 0, C = 0, N = 0;
    bool Colour = false, Normal = false;
    uint32_t Count = 0; // entries given
};

// Checks Values[0, Count) against S's table and fills G (a Fail naming Fn and the first bad entry).
sbr_result ReadValues(const char* Fn, const sbr_svo& S, const sbr_channel_value* Values, uint32_t Count, GivenValues& G)
{
    if (Count && !Values) return Fail(SBR_ERROR_NULL_POINTER, "%s: Values is NULL with %u entries", Fn, Count);
    const ChannelTable T = ChannelsOf(S);
    const uint32_t Builtins = S.Channels ? S.Channels->Builtins : uint32_t(S.HasColour) + uint32_t(S.HasNormal);
    uint32_t Off = 0;
    for (uint32_t C = Builtins; C < T.Count; ++C)
    {
        std::memcpy(G.Row + Off, T.Entries[C].Default.Bytes, ValueBytes(T.Entries[C]));
        Off += ValueBytes(T.Entries[C]);
    }
    G.Count = Count;
    uint32_t Seen = 0;
    for (uint32_t I = 0; I < Count; ++I)
    {
        const uint32_t C = Values[I].Channel;
        if (C >= T.Count)
            return Fail(SBR_ERROR_OUT_OF_RANGE, "%s: Values[%u] names channel %u, outside the scene's %u channels", Fn, I, C, T.Count);
        if (Seen >> C & 1u) return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: Values[%u] names channel %u again", Fn, I, C);
        Seen |= 1u << C;
        const Channel& Ch = T.Entries[C];
        if (!FiniteValue(Ch, &Values[I].Value))
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: Values[%u] (channel \"%s\") is not finite", Fn, I, Ch.Name);
        if (C < Builtins)
        {
            const bool IsColour = S.HasColour && C == 0;
            (IsColour ? G.Colour : G.Normal) = true;
            std::memcpy(IsColour ? &G.C : &G.N, &Values[I].Value, 4);
            continue;
        }
        uint32_t At = 0;
        for (uint32_t K = Builtins; K < C; ++K) At += ValueBytes(T.Entries[K]);
        std::memcpy(G.Row + At, &Values[I].Value, ValueBytes(Ch));
        G.Mask |= 1u << (C - Builtins);
    }
    return SBR_OK;
}

// A single-voxel insert: the fast path, else the general engine; then the automatic compaction.
// G (optional): the channel values given (the others take their defaults; colour and normal
// unlisted follow A's rules).
sbr_result Insert(const char* Fn, sbr_svo* S, sbr_ivec3 V, const sbr_voxel_attr* A, const GivenValues* G = nullptr)
{
    if (sbr_result R = CheckVoxel(Fn, S, V)) return R;
    if (A && BadNormal(A->Normal)) return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: the normal is not finite", Fn);
    GivenValues Defaults;
    if (!G && S->UserChannels())
    {
        if (sbr_result R = ReadValues(Fn, *S, nullptr, 0, Defaults)) return R;
        G = &Defaults;
    }
    Painter P{};
    P.Operation = kAdd;
    P.V = DefaultVal(*S, A);
    P.HasNormal = S->HasNormal;
    if (G && G->Colour && S->HasColour) P.V.C = G->C;
    if (S->HasNormal)
    {
        if (G && G->Normal)
            P.V.N = G->N;
        else if (A && !ZeroNormal(A->Normal))
            P.V.N = SBR_PackNormal(A->Normal);
        else if (!DeriveNormal(*S, V.X, V.Y, V.Z, P.V.N))
            P.V.N = SBR_PackNormal(sbrv3{0, 1, 0});
    }
    EditState& E = GetEditState(*S);
    NeedWeights(*S, E);
    if (S->UserChannels())
    {
        P.Rows = &E.Values;
        P.AddRow = G->Row;
    }
    // The fast path first (fast_path.cpp); where it declines, nothing changed and the engine does it.
    if (FastInsert(*S, E, V.X, V.Y, V.Z, P.V))
    {
        MaybeAutoCompact(*S);
        return SBR_OK;
    }
    EngineInsert(S, V, P);
    return SBR_OK;
}

// A single-voxel delete: the fast path, else the general engine; then the automatic compaction
// (when a voxel went: otherwise nothing changed).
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

// The general engine's single-voxel edits, where the fast paths decline. Out of line, so that
// Insert and Delete keep a small frame: inlined, the engine call adds register saves and
// restores to every single-voxel edit.
SBR_NOINLINE void EngineInsert(sbr_svo* S, sbr_ivec3 V, const Painter& P)
{
    PointShape Sh{V.X, V.Y, V.Z};
    Transact(*S, [&](Transaction& T) { RunShape(T, Sh, P, nullptr); }, &V);
}

// A single-voxel paint of the channels G lists (an empty voxel stays empty): the engine's paint
// as a one-voxel shape.
sbr_result Paint(const char* Fn, sbr_svo* S, sbr_ivec3 V, const GivenValues& G)
{
    if (sbr_result R = CheckVoxel(Fn, S, V)) return R;
    if (!G.Count) return SBR_OK;
    Painter P{};
    P.Operation = kPaint;
    P.SetC = G.Colour;
    P.SetN = G.Normal;
    P.V.C = G.C;
    P.V.N = G.N;
    P.HasNormal = S->HasNormal;
    EditState& E = GetEditState(*S);
    if (S->UserChannels())
    {
        P.Rows = &E.Values;
        P.PaintRow = G.Row;
        P.PaintMask = G.Mask;
    }
    PointShape Sh{V.X, V.Y, V.Z};
    Transact(*S, [&](Transaction& T) { RunShape(T, Sh, P, nullptr); }, &V);
    return SBR_OK;
}

SBR_NOINLINE void EngineDelete(sbr_svo* S, sbr_ivec3 V)
{
    Painter P{};
    P.Operation = kRemove;
    PointShape Sh{V.X, V.Y, V.Z};
    // A one-voxel remove brush: the face neighbours it exposes get derived normals as a brush's do.
    Transact(*S, [&](Transaction& T) {
        uint64_t Changed = 0;
        RunBrush(T, Sh, P, &Changed);
    }, &V);
}

// A brush in voxel units: its centre, its half extent on each axis, and the voxels [Lo, Hi]
// (inclusive, clamped to the scene) whose centres may lie inside it.
struct BrushVoxels
{
    double C[3], Ext[3];
    int32_t Lo[3], Hi[3];
};

// Checks the brush's fields (a Fail for the first bad one) and gives it in voxel units; Empty:
// it meets no voxel of the scene.
sbr_result ToBrushVoxels(const sbr_svo& S, const sbr_brush& B, BrushVoxels& Out, bool& Empty)
{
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
    const double Scale = B.World ? 1.0 / S.VoxelSize : 1.0;
    double* C = Out.C;
    C[0] = B.Centre.X;
    C[1] = B.Centre.Y;
    C[2] = B.Centre.Z;
    if (B.World)
    {
        C[0] = (C[0] - S.Origin.X) * Scale;
        C[1] = (C[1] - S.Origin.Y) * Scale;
        C[2] = (C[2] - S.Origin.Z) * Scale;
    }
    double* Ext = Out.Ext;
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
    const double N = std::ldexp(1.0, int(S.MaxDepth));
    for (int A = 0; A < 3; ++A)
    {
        double L = std::ceil(C[A] - Ext[A] - 0.5), U = std::floor(C[A] + Ext[A] - 0.5);
        if (!(U >= 0) || !(L < N) || L > U)
        {
            Empty = true;
            return SBR_OK;
        }
        Out.Lo[A] = int32_t(std::max(0.0, L));
        Out.Hi[A] = int32_t(std::min(N - 1, U));
    }
    return SBR_OK;
}

// Runs the checked brush B (V: in voxel units) as one transaction; returns the voxels it changed.
uint64_t ApplyBrush(sbr_svo& S, const sbr_brush& B, const BrushVoxels& V, const GivenValues& G)
{
    const double *C = V.C, *Ext = V.Ext;
    Painter P{};
    P.Operation = B.Op == SBR_BRUSH_ADD ? kAdd : B.Op == SBR_BRUSH_REMOVE ? kRemove : kPaint;
    sbr_voxel_attr A{B.Colour, B.Normal};
    P.V = DefaultVal(S, &A);
    P.HasNormal = S.HasNormal;
    if (G.Colour && S.HasColour) P.V.C = G.C;
    if (G.Normal && S.HasNormal) P.V.N = G.N;
    if (P.Operation == kPaint)
    {
        P.SetN = G.Count ? G.Normal : false;
        P.SetC = G.Count ? G.Colour : true;
    }
    EditState& E = GetEditState(S);
    if (S.UserChannels())
    {
        P.Rows = &E.Values;
        P.AddRow = P.PaintRow = G.Row;
        P.PaintMask = G.Mask;
    }
    if (S.HasNormal && P.Operation == kAdd && !G.Normal)
    {
        if (!ZeroNormal(B.Normal))
            P.V.N = SBR_PackNormal(B.Normal);
        else // radial (sphere) or the nearest face's (box)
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
        const SphereShape Sh(C[0], C[1], C[2], Ext[0] * Ext[0], V.Lo, V.Hi);
        Transact(S, [&](Transaction& T) { RunBrush(T, Sh, P, &Changed); });
    }
    else
    {
        BoxShape Sh{{C[0] - Ext[0], C[1] - Ext[1], C[2] - Ext[2]}, {C[0] + Ext[0], C[1] + Ext[1], C[2] + Ext[2]},
                    {V.Lo[0], V.Lo[1], V.Lo[2]}, {V.Hi[0], V.Hi[1], V.Hi[2]}};
        Transact(S, [&](Transaction& T) { RunBrush(T, Sh, P, &Changed); });
    }
    return Changed;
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
        BrushVoxels V;
        bool Empty = false;
        if (sbr_result R = ToBrushVoxels(*Scene, *Brush, V, Empty)) return R;
        GivenValues G;
        if (sbr_result R = ReadValues("SBR_ApplyBrush", *Scene, Brush->Values, Brush->ValueCount, G)) return R;
        if (Empty) return SBR_OK;
        if (Brush->Op == SBR_BRUSH_PAINT && (G.Count ? false : !Scene->AttrStride)) return SBR_OK; // nothing to paint
        const uint64_t Changed = ApplyBrush(*Scene, *Brush, V, G);
        if (OutVoxelsChanged) *OutVoxelsChanged = Changed;
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_InsertVoxelValues(sbr_svo* Scene, sbr_ivec3 Voxel, const sbr_channel_value* Values, uint32_t Count)
{
    return Guard("SBR_InsertVoxelValues", [&]() -> sbr_result {
        if (!Scene) return Fail(SBR_ERROR_NULL_POINTER, "SBR_InsertVoxelValues: Scene is NULL");
        GivenValues G;
        if (sbr_result R = ReadValues("SBR_InsertVoxelValues", *Scene, Values, Count, G)) return R;
        return Insert("SBR_InsertVoxelValues", Scene, Voxel, nullptr, &G);
    });
}

SBR_API sbr_result SBR_PaintVoxelValues(sbr_svo* Scene, sbr_ivec3 Voxel, const sbr_channel_value* Values, uint32_t Count)
{
    return Guard("SBR_PaintVoxelValues", [&]() -> sbr_result {
        if (!Scene) return Fail(SBR_ERROR_NULL_POINTER, "SBR_PaintVoxelValues: Scene is NULL");
        GivenValues G;
        if (sbr_result R = ReadValues("SBR_PaintVoxelValues", *Scene, Values, Count, G)) return R;
        return Paint("SBR_PaintVoxelValues", Scene, Voxel, G);
    });
}

} // extern "C"
