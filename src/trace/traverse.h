/*
 * SVO ray traversal after Laine & Karras, "Efficient Sparse Voxel Octrees" (I3D 2010): push (enter
 * a child), advance (flip the octant bits of the axes the ray leaves through), pop (the highest
 * differing bit of the integer cell coordinates names the level to resume at; its node comes back
 * from the stack).
 *
 * One source for C++ and GLSL (as PNanoVDB.h serves C and GLSL): the shared part below uses only
 * #defines, structs and functions over scalar components, no templates, pointers or references.
 * Each side supplies, before the shared part:
 *   sbr_real, sbr_uint, sbr_int            the scalar types (C++: double, uint32_t, int32_t)
 *   SBR_TR_FN, SBR_INOUT(T), SBR_OUT(T)    function qualifier and parameter modes
 *   sbr_bitcount, sbr_findmsb, sbr_floor, sbr_min, sbr_max
 *   SBR_TR_BIG                             a finite "never" for t (must exceed any real t twice over)
 *   sbr_tr_buf                             the node storage handle (C++: the scene's block table;
 *                                          GLSL: a dummy, the fetches read SSBOs)
 *   sbr_uint sbr_tr_fetch_node(sbr_tr_buf, sbr_uint Blk, sbr_uint Slot)
 *   sbr_uint sbr_tr_fetch_far_block(sbr_tr_buf, sbr_uint Blk, sbr_uint Index)
 *   sbr_uint sbr_tr_fetch_far_offset(sbr_tr_buf, sbr_uint Blk, sbr_uint Index)
 * The C++ side is in this file; a shader defines the same names and then pastes svo_layout.h and
 * this file (the C++ part is hidden behind __cplusplus).
 *
 * Method. Work in voxel units (the root is [0, N)^3, N = 2^MaxDepth). The ray is mirrored so that
 * every direction component is >= 0: a mirrored axis maps coordinate x to N - x, which flips that
 * axis' octant bit (MirrorMask). The current cell is integer (mirrored) coordinates of its min
 * corner plus its scale s (side 2^s), so the path through the tree is exact at any depth and every
 * step moves to an adjacent cell, which bounds the loop. The crossing time of a cell plane is
 * computed directly from the plane's original-space coordinate B (an exact integer):
 * t = (B - o) * invD, never accumulated; because one formula serves every plane, the push
 * (which half of a cell the ray is in) and the advance (which face it leaves through) always agree.
 * Ties step every tied axis at once (a ray through an edge enters the diagonal cell). The ray
 * enters the cell that holds o + eps * d for an infinitesimal eps > 0; a zero direction component
 * is replaced by the centre of the voxel holding o on that axis (the floor rule) and never steps.
 */
#ifndef SBR_SVO_TRAVERSE_H
#define SBR_SVO_TRAVERSE_H

#ifdef __cplusplus
#include "core/bits.h"
#include "core/scene.h"
#include "core/svo_layout.h"

#include <cstring>

#include <cmath>
#include <cstdint>

typedef double sbr_real;
typedef uint32_t sbr_uint;
typedef int32_t sbr_int;
#define SBR_TR_FN static inline
#define SBR_INOUT(T) T&
#define SBR_OUT(T) T&
#define SBR_TR_BIG 1e300
/* The traversal only counts 8-bit masks: the core's table (no POPCNT instruction needed). */
static inline sbr_int sbr_bitcount(sbr_uint X) { return sbr_int(sbr::PopCount(X)); }
/* findMSB; X is never 0 in the traversal (clz(0) is undefined, hence the | 1). */
static inline sbr_int sbr_findmsb(sbr_uint X) { return sbr_int(sbr::HighBit32(X | 1u)); }
static inline sbr_real sbr_floor(sbr_real X) { return std::floor(X); }
static inline sbr_real sbr_min(sbr_real A, sbr_real B) { return A < B ? A : B; }
static inline sbr_real sbr_max(sbr_real A, sbr_real B) { return A > B ? A : B; }

// Node storage: the scene's block table. Entries live inline in each block.
struct sbr_tr_buf
{
    sbr::Block* const* Blocks;
};
static inline sbr_tr_buf sbr_tr_make_buf(const sbr_svo* Scene) { return sbr_tr_buf{Scene->Blocks.data()}; }
static inline sbr_uint sbr_tr_fetch_node(sbr_tr_buf B, sbr_uint Blk, sbr_uint Slot) { return B.Blocks[Blk]->Entries[Slot]; }
static inline sbr_uint sbr_tr_fetch_far_block(sbr_tr_buf B, sbr_uint Blk, sbr_uint Index)
{
    return B.Blocks[Blk]->FarPtrs.data()[Index].BlkIndex;
}
static inline sbr_uint sbr_tr_fetch_far_offset(sbr_tr_buf B, sbr_uint Blk, sbr_uint Index)
{
    return B.Blocks[Blk]->FarPtrs.data()[Index].NodeOffset;
}
/* The shared start node (sbr_tr_start, sbr_tr_cast_from); a shader may define it too. */
#define SBR_TR_SHARED_START 1
#endif /* __cplusplus */

/* ---- shared part (C++ and GLSL) ------------------------------------------------------------ */

/* Instrumentation hook: SBR_TR_STEP(K) runs once per loop step (K: 0 push, 1 advance, 2 pop,
 * 3 start descent). Empty unless the includer defines it (step-count measurements). */
#ifndef SBR_TR_STEP
#define SBR_TR_STEP(K)
#endif

/* The stored child of node P (in block Blk) in octant Oct, which P holds as a non-leaf: follows
 * P's far pointer (it lives in P's block) and counts the non-leaf children before Oct (siblings are
 * contiguous). Blk becomes the child's block and Slot its slot; returns its node word. */
SBR_TR_FN sbr_uint sbr_tr_child(sbr_tr_buf Buf, sbr_uint P, sbr_uint Oct, SBR_INOUT(sbr_uint) Blk, SBR_OUT(sbr_uint) Slot)
{
    sbr_uint NonLeaf = (P >> SBR_NODE_OCCUPIED_SHIFT) & ~P & 0xFFu;
    sbr_uint Ptr = (P & SBR_NODE_CHILD_PTR_MASK) >> SBR_NODE_CHILD_PTR_SHIFT;
    if ((P & SBR_NODE_FAR_BIT) != 0u)
    {
        sbr_uint FarBlk = sbr_tr_fetch_far_block(Buf, Blk, Ptr);
        Ptr = sbr_tr_fetch_far_offset(Buf, Blk, Ptr);
        Blk = FarBlk;
    }
    Slot = Ptr + sbr_uint(sbr_bitcount(NonLeaf & ((1u << Oct) - 1u)));
    return sbr_tr_fetch_node(Buf, Blk, Slot);
}

/* Deepest tree plus one: the fixed stack size. */
#define SBR_TR_STACK 21

/* The scene as the traversal needs it. */
struct sbr_tr_scene
{
    sbr_int MaxDepth;
    sbr_uint RootBlk;
    sbr_uint RootSlot;
};

/* A prepared ray (sbr_tr_setup). Voxel units; D is the unit direction. */
struct sbr_tr_ray
{
    sbr_real OX, OY, OZ; /* origin; a zero-direction axis holds the centre of the origin's voxel */
    sbr_real DX, DY, DZ; /* direction */
    sbr_real IX, IY, IZ; /* 1 / direction, SBR_TR_BIG for zero components */
    sbr_int BX, BY, BZ;  /* original plane of mirrored coordinate e: B = BX + SX * e */
    sbr_int SX, SY, SZ;  /* +1, or -1 for a mirrored axis */
    sbr_uint Mirror;     /* bit k set: axis k is mirrored (direction < 0) */
    sbr_real TMax;       /* last t at which a cell may be entered (negative: the ray misses) */
    sbr_real Lod;        /* stop at an occupied cell of side < Lod * t (0: off) */
    sbr_real TStart;     /* a t below the first hit's (0: none; see sbr_tr_cast) */
};

/* The first occupied cell the ray enters. */
struct sbr_tr_hit
{
    bool Hit;
    sbr_real T;          /* entry t, voxel units */
    sbr_int Scale;       /* cell side 2^Scale; Scale == MaxDepth: the whole root (LOD) */
    sbr_int CX, CY, CZ;  /* cell min corner, original voxel coordinates */
    sbr_uint ParentBlk;  /* the cell is octant Oct of this node (attribute record) */
    sbr_uint ParentSlot;
    sbr_uint Oct;
    sbr_uint EntryMask;  /* axes crossed to enter the cell; 0 when the origin lies in it */
};

/* A node on the way of a ray's start descent, found by the caller for many rays at once (e.g. a
 * tile of a beam, sbr_tr_cast_from): the rays start their descent from it instead of the root.
 * Only where SBR_TR_SHARED_START is defined (C++; a shader that wants it defines it), so that a
 * kernel without it compiles to the plain sbr_tr_cast.
 * Stack entry k is the node whose children have side 2^k, as the traversal pushes them: entries
 * Scale .. MaxDepth - 1 (the node itself, then its ancestors up to the root) must be filled, and
 * each must be an occupied non-leaf child of the next. Scale >= MaxDepth - 1: none. */
#if defined(SBR_TR_SHARED_START)
struct sbr_tr_start
{
    sbr_int Scale;       /* the node's children have side 2^Scale */
    sbr_int LX, LY, LZ;  /* the node's cell min corner, original voxel coordinates (side 2^(Scale + 1)) */
    sbr_uint StackNode[SBR_TR_STACK];
    sbr_uint StackBlk[SBR_TR_STACK];
    sbr_uint StackSlot[SBR_TR_STACK];
};
#endif

/* Crossing t of the plane whose mirrored coordinate is E on one axis. */
#define SBR_TR_PLANE_T(E, B, S, O, I) ((sbr_real((B) + (S) * (E)) - (O)) * (I))

/* sbr_tr_setup with the inverse direction given (IX = 1 / DX etc., computed by the caller in the
 * same precision; read only for nonzero components). */
SBR_TR_FN sbr_tr_ray sbr_tr_setup_inv(sbr_int MaxDepth, sbr_real OX, sbr_real OY, sbr_real OZ, sbr_real DX, sbr_real DY,
                                      sbr_real DZ, sbr_real IX, sbr_real IY, sbr_real IZ, sbr_real TMax, sbr_real Lod)
{
    sbr_tr_ray R;
    sbr_int N = 1 << MaxDepth;
    sbr_real RN = sbr_real(N);
    R.DX = DX; R.DY = DY; R.DZ = DZ;
    R.TMax = TMax;
    R.Lod = Lod;
    R.TStart = sbr_real(0);
    R.Mirror = 0u;
    R.OX = OX; R.IX = SBR_TR_BIG; R.BX = 0; R.SX = 1;
    if (DX != sbr_real(0)) R.IX = IX;
    else { R.OX = sbr_floor(OX) + sbr_real(0.5); if (!(OX >= sbr_real(0) && OX < RN)) R.TMax = sbr_real(-1); }
    if (DX < sbr_real(0)) { R.Mirror |= 1u; R.BX = N; R.SX = -1; }
    R.OY = OY; R.IY = SBR_TR_BIG; R.BY = 0; R.SY = 1;
    if (DY != sbr_real(0)) R.IY = IY;
    else { R.OY = sbr_floor(OY) + sbr_real(0.5); if (!(OY >= sbr_real(0) && OY < RN)) R.TMax = sbr_real(-1); }
    if (DY < sbr_real(0)) { R.Mirror |= 2u; R.BY = N; R.SY = -1; }
    R.OZ = OZ; R.IZ = SBR_TR_BIG; R.BZ = 0; R.SZ = 1;
    if (DZ != sbr_real(0)) R.IZ = IZ;
    else { R.OZ = sbr_floor(OZ) + sbr_real(0.5); if (!(OZ >= sbr_real(0) && OZ < RN)) R.TMax = sbr_real(-1); }
    if (DZ < sbr_real(0)) { R.Mirror |= 4u; R.BZ = N; R.SZ = -1; }
    return R;
}

SBR_TR_FN sbr_tr_ray sbr_tr_setup(sbr_int MaxDepth, sbr_real OX, sbr_real OY, sbr_real OZ, sbr_real DX, sbr_real DY,
                                  sbr_real DZ, sbr_real TMax, sbr_real Lod)
{
    sbr_real IX = SBR_TR_BIG, IY = SBR_TR_BIG, IZ = SBR_TR_BIG;
    if (DX != sbr_real(0)) IX = sbr_real(1) / DX;
    if (DY != sbr_real(0)) IY = sbr_real(1) / DY;
    if (DZ != sbr_real(0)) IZ = sbr_real(1) / DZ;
    return sbr_tr_setup_inv(MaxDepth, OX, OY, OZ, DX, DY, DZ, IX, IY, IZ, TMax, Lod);
}

/* Original min corner of the cell whose mirrored min corner is C, side Size, on one axis. */
#define SBR_TR_UNMIRROR(C, B, S, Size) ((B) + (S) * (C) - ((S) < 0 ? (Size) : 0))

#if defined(SBR_TR_SHARED_START)
SBR_TR_FN void sbr_tr_cast_from(sbr_tr_buf Buf, sbr_tr_scene Sc, sbr_tr_ray R, SBR_INOUT(sbr_tr_start) St,
                                SBR_OUT(sbr_tr_hit) H)
#else
SBR_TR_FN void sbr_tr_cast(sbr_tr_buf Buf, sbr_tr_scene Sc, sbr_tr_ray R, SBR_OUT(sbr_tr_hit) H)
#endif
{
    H.Hit = false;
    H.T = sbr_real(0);
    H.Scale = 0;
    H.CX = 0; H.CY = 0; H.CZ = 0;
    H.ParentBlk = 0u; H.ParentSlot = 0u; H.Oct = 0u;
    H.EntryMask = 0u;

    sbr_int N = 1 << Sc.MaxDepth;
    /* Clip to the root box. */
    sbr_real T0X = SBR_TR_PLANE_T(0, R.BX, R.SX, R.OX, R.IX);
    sbr_real T0Y = SBR_TR_PLANE_T(0, R.BY, R.SY, R.OY, R.IY);
    sbr_real T0Z = SBR_TR_PLANE_T(0, R.BZ, R.SZ, R.OZ, R.IZ);
    sbr_real TX = SBR_TR_PLANE_T(N, R.BX, R.SX, R.OX, R.IX);
    sbr_real TY = SBR_TR_PLANE_T(N, R.BY, R.SY, R.OY, R.IY);
    sbr_real TZ = SBR_TR_PLANE_T(N, R.BZ, R.SZ, R.OZ, R.IZ);
    sbr_real TEnter = sbr_max(sbr_max(T0X, T0Y), T0Z);
    sbr_real TExit = sbr_min(sbr_min(TX, TY), TZ);
    sbr_uint Entry = 0u;
    if (TEnter >= sbr_real(0))
        Entry = (T0X == TEnter ? 1u : 0u) | (T0Y == TEnter ? 2u : 0u) | (T0Z == TEnter ? 4u : 0u);
    sbr_real T0 = sbr_max(TEnter, sbr_real(0));
    sbr_real T = T0;
    if (T >= TExit || T > R.TMax) return;

    sbr_uint P = sbr_tr_fetch_node(Buf, Sc.RootBlk, Sc.RootSlot);
    if ((P & SBR_NODE_OCCUPIED_MASK) == 0u) return;
    if (R.Lod > sbr_real(0) && sbr_real(N) < R.Lod * T)
    {
        H.Hit = true; H.T = T; H.Scale = Sc.MaxDepth; H.EntryMask = Entry;
        H.ParentBlk = Sc.RootBlk; H.ParentSlot = Sc.RootSlot;
        return;
    }

    sbr_uint StackNode[SBR_TR_STACK];
    sbr_uint StackBlk[SBR_TR_STACK];
    sbr_uint StackSlot[SBR_TR_STACK];
    sbr_uint PBlk = Sc.RootBlk;
    sbr_uint PSlot = Sc.RootSlot;
    /* Plane of mirrored coordinate E on an axis: B + S * E = (E ^ M) + K with M = 0 or -1 and
     * K = B - M (two's complement negation without a multiply). */
    sbr_int MX = R.SX < 0 ? -1 : 0, MY = R.SY < 0 ? -1 : 0, MZ = R.SZ < 0 ? -1 : 0;
    sbr_int KX = R.BX - MX, KY = R.BY - MY, KZ = R.BZ - MZ;
#define SBR_TR_T(E, M, K, O, I) ((sbr_real(((E) ^ (M)) + (K)) - (O)) * (I))

    /* Current cell: mirrored min corner C, scale S (side Size = 2^S), child octant Oct of the
     * node P; TX, TY, TZ are its exit planes' t and T its entry t. Start by entering the root.
     *
     * Start t (R.TStart > T0, from a caller that knows every occupied cell the ray may stop at lies
     * beyond it, e.g. a beam bound): the ray starts at T = TStart instead, in the cell that holds
     * o + (TStart + eps) * d, found by descending from the root with the same plane t and the same
     * half rule as the pushes. The full traversal passes through exactly that cell, empty, with
     * the same exit planes and the same ancestors on its stack, so everything after the first
     * advance is identical to it. The one difference during the descent is LOD: the full traversal
     * tests a cell at the t it entered it, which is max(T0, t of the cell's near planes), so the
     * descent tests that. Should the descent end in an occupied cell (TStart was no bound), the ray
     * starts again from the root entry.
     *
     * Shared start node (St, with TStart and without LOD): the descent begins at St's node when the
     * start point lies in its cell by the plane t on every axis (the near plane crossed at T, the
     * far one not). Plane t is monotone in the plane coordinate, so every mid plane above the node
     * is then decided as the descent from the root would decide it (those below the node's near
     * plane crossed, those above its far plane not), and that descent passes through exactly the
     * stack entries St holds. Otherwise the ray descends from the root. */
    sbr_real RX = TX, RY = TY, RZ = TZ;
    sbr_int S = Sc.MaxDepth - 1;
    sbr_int Size = 1 << S;
    sbr_int CX = 0, CY = 0, CZ = 0;
    sbr_uint Oct = 0u;
    sbr_uint PRoot = P;
    for (sbr_int Pass = 0; Pass < 2; ++Pass)
    {
        T = (Pass == 0 && R.TStart > T0) ? R.TStart : T0;
        if (T >= TExit || T > R.TMax) return;
        P = PRoot; PBlk = Sc.RootBlk; PSlot = Sc.RootSlot;
        S = Sc.MaxDepth - 1;
        sbr_int AX = 0, AY = 0, AZ = 0; /* mirrored min corner of P's cell */
        sbr_real EX = RX, EY = RY, EZ = RZ; /* and its exit planes' t */
#if defined(SBR_TR_SHARED_START)
        if (Pass == 0 && T != T0 && St.Scale >= 0 && St.Scale < Sc.MaxDepth - 1 && !(R.Lod > sbr_real(0)))
        {
            sbr_int Z = 2 << St.Scale;
            sbr_int QX = R.SX < 0 ? N - (St.LX + Z) : St.LX;
            sbr_int QY = R.SY < 0 ? N - (St.LY + Z) : St.LY;
            sbr_int QZ = R.SZ < 0 ? N - (St.LZ + Z) : St.LZ;
            sbr_real FX = SBR_TR_T(QX + Z, MX, KX, R.OX, R.IX);
            sbr_real FY = SBR_TR_T(QY + Z, MY, KY, R.OY, R.IY);
            sbr_real FZ = SBR_TR_T(QZ + Z, MZ, KZ, R.OZ, R.IZ);
            if (SBR_TR_T(QX, MX, KX, R.OX, R.IX) <= T && SBR_TR_T(QY, MY, KY, R.OY, R.IY) <= T &&
                SBR_TR_T(QZ, MZ, KZ, R.OZ, R.IZ) <= T && FX > T && FY > T && FZ > T)
            {
                for (sbr_int K = St.Scale; K < Sc.MaxDepth; ++K)
                {
                    StackNode[K] = St.StackNode[K]; StackBlk[K] = St.StackBlk[K]; StackSlot[K] = St.StackSlot[K];
                }
                S = St.Scale;
                P = St.StackNode[S]; PBlk = St.StackBlk[S]; PSlot = St.StackSlot[S];
                AX = QX; AY = QY; AZ = QZ;
                EX = FX; EY = FY; EZ = FZ;
            }
        }
#endif
        Size = 1 << S;
        StackNode[S] = P; StackBlk[S] = PBlk; StackSlot[S] = PSlot;
        sbr_real HX = SBR_TR_T(AX + Size, MX, KX, R.OX, R.IX);
        sbr_real HY = SBR_TR_T(AY + Size, MY, KY, R.OY, R.IY);
        sbr_real HZ = SBR_TR_T(AZ + Size, MZ, KZ, R.OZ, R.IZ);
        bool UX = HX <= T, UY = HY <= T, UZ = HZ <= T;
        CX = AX + (UX ? Size : 0); TX = UX ? EX : HX;
        CY = AY + (UY ? Size : 0); TY = UY ? EY : HY;
        CZ = AZ + (UZ ? Size : 0); TZ = UZ ? EZ : HZ;
        Oct = ((UX ? 1u : 0u) | (UY ? 2u : 0u) | (UZ ? 4u : 0u)) ^ R.Mirror;
        if (T == T0) break;
        /* Descend to the start cell (the push below, with the LOD test at the cell's entry t). */
        while ((P & (0x100u << Oct)) != 0u && (P & (1u << Oct)) == 0u)
        {
            if (R.Lod > sbr_real(0))
            {
                sbr_real TL = sbr_max(sbr_max(T0, SBR_TR_T(CX, MX, KX, R.OX, R.IX)),
                                      sbr_max(SBR_TR_T(CY, MY, KY, R.OY, R.IY), SBR_TR_T(CZ, MZ, KZ, R.OZ, R.IZ)));
                if (sbr_real(Size) < R.Lod * TL) break;
            }
            SBR_TR_STEP(3)
            P = sbr_tr_child(Buf, P, Oct, PBlk, PSlot);
            S -= 1;
            Size = 1 << S;
            StackNode[S] = P; StackBlk[S] = PBlk; StackSlot[S] = PSlot;
            HX = SBR_TR_T(CX + Size, MX, KX, R.OX, R.IX);
            HY = SBR_TR_T(CY + Size, MY, KY, R.OY, R.IY);
            HZ = SBR_TR_T(CZ + Size, MZ, KZ, R.OZ, R.IZ);
            sbr_int VX = HX <= T ? -1 : 0, VY = HY <= T ? -1 : 0, VZ = HZ <= T ? -1 : 0;
            CX += Size & VX; TX = VX != 0 ? TX : HX;
            CY += Size & VY; TY = VY != 0 ? TY : HY;
            CZ += Size & VZ; TZ = VZ != 0 ? TZ : HZ;
            Oct = sbr_uint((VX & 1) | (VY & 2) | (VZ & 4)) ^ R.Mirror;
        }
        if ((P & (0x100u << Oct)) == 0u) break; /* an empty cell: trace on from here */
    }
    while (true)
    {
        if ((P & (0x100u << Oct)) != 0u)
        {
            if ((P & (1u << Oct)) != 0u || sbr_real(Size) < R.Lod * T)
            {
                H.Hit = true; H.T = T; H.Scale = S; H.EntryMask = Entry;
                H.CX = SBR_TR_UNMIRROR(CX, R.BX, R.SX, Size);
                H.CY = SBR_TR_UNMIRROR(CY, R.BY, R.SY, Size);
                H.CZ = SBR_TR_UNMIRROR(CZ, R.BZ, R.SZ, Size);
                H.ParentBlk = PBlk; H.ParentSlot = PSlot; H.Oct = Oct;
                return;
            }
            /* Push: fetch the stored child (siblings are contiguous; a far pointer lives in P's
             * block), then pick the child's half the ray is in on each axis. The child's exit on
             * an axis is the mid plane (lower half) or the cell's own exit (upper half). */
            SBR_TR_STEP(0)
            P = sbr_tr_child(Buf, P, Oct, PBlk, PSlot);
            S -= 1;
            Size = 1 << S;
            StackNode[S] = P; StackBlk[S] = PBlk; StackSlot[S] = PSlot;
            sbr_real HX = SBR_TR_T(CX + Size, MX, KX, R.OX, R.IX);
            sbr_real HY = SBR_TR_T(CY + Size, MY, KY, R.OY, R.IY);
            sbr_real HZ = SBR_TR_T(CZ + Size, MZ, KZ, R.OZ, R.IZ);
            /* Selects, not branches: the halves are random. */
            sbr_int UX = HX <= T ? -1 : 0, UY = HY <= T ? -1 : 0, UZ = HZ <= T ? -1 : 0;
            CX += Size & UX; TX = UX != 0 ? TX : HX;
            CY += Size & UY; TY = UY != 0 ? TY : HY;
            CZ += Size & UZ; TZ = UZ != 0 ? TZ : HZ;
            Oct = sbr_uint((UX & 1) | (UY & 2) | (UZ & 4)) ^ R.Mirror;
            continue;
        }

        /* Advance: leave through the nearest exit plane(s), every tied axis at once. */
        SBR_TR_STEP(1)
        sbr_real TC = sbr_min(sbr_min(TX, TY), TZ);
        if (TC > R.TMax) return;
        sbr_int AX = TX == TC ? -1 : 0, AY = TY == TC ? -1 : 0, AZ = TZ == TC ? -1 : 0;
        Entry = sbr_uint((AX & 1) | (AY & 2) | (AZ & 4));
        sbr_int NX = CX + (Size & AX);
        sbr_int NY = CY + (Size & AY);
        sbr_int NZ = CZ + (Size & AZ);
        /* Pop: the highest differing bit is the scale of the cell the ray enters. It is S itself
         * when no coordinate carried out of the parent, and StackNode[S] is then the parent. */
        S = sbr_findmsb(sbr_uint((CX ^ NX) | (CY ^ NY) | (CZ ^ NZ)));
        if (S >= Sc.MaxDepth) return; /* left the root */
        if (sbr_uint(CX ^ NX) >= sbr_uint(Size) * 2u || sbr_uint(CY ^ NY) >= sbr_uint(Size) * 2u ||
            sbr_uint(CZ ^ NZ) >= sbr_uint(Size) * 2u) { SBR_TR_STEP(2) }
        T = TC;
        P = StackNode[S]; PBlk = StackBlk[S]; PSlot = StackSlot[S];
        Size = 1 << S;
        sbr_int Mask = -Size;
        CX = NX & Mask; CY = NY & Mask; CZ = NZ & Mask;
        Oct = (sbr_uint((CX >> S) & 1) | (sbr_uint((CY >> S) & 1) << 1u) | (sbr_uint((CZ >> S) & 1) << 2u)) ^ R.Mirror;
        /* Unconditionally: an axis that did not step gets the same value back (same plane). */
        TX = SBR_TR_T(CX + Size, MX, KX, R.OX, R.IX);
        TY = SBR_TR_T(CY + Size, MY, KY, R.OY, R.IY);
        TZ = SBR_TR_T(CZ + Size, MZ, KZ, R.OZ, R.IZ);
    }
#undef SBR_TR_T
}

#if defined(SBR_TR_SHARED_START)
/* The first occupied cell the ray enters (sbr_tr_cast_from without a shared start node). */
SBR_TR_FN void sbr_tr_cast(sbr_tr_buf Buf, sbr_tr_scene Sc, sbr_tr_ray R, SBR_OUT(sbr_tr_hit) H)
{
    sbr_tr_start St;
    St.Scale = Sc.MaxDepth;
    St.LX = 0; St.LY = 0; St.LZ = 0;
    sbr_tr_cast_from(Buf, Sc, R, St, H);
}
#endif

/* The finest voxel at a hit's entry point on one axis (original coordinates), found with the
 * traversal's own plane formula so that it agrees with the traversal at ties: the voxel whose near
 * plane the ray has crossed at T and whose far plane it has not. Crossed is set when the near plane
 * is crossed exactly at T (the ray enters the voxel through it). For a hit with EntryMask 0 the
 * origin lies in the cell and Crossed means nothing. */
SBR_TR_FN sbr_int sbr_tr_entry_voxel(sbr_int MaxDepth, sbr_real O, sbr_real D, sbr_real I, sbr_int B, sbr_int S, sbr_real T,
                                     sbr_int C, sbr_int Size, SBR_OUT(bool) Crossed)
{
    Crossed = false;
    sbr_int V;
    if (D == sbr_real(0)) V = sbr_int(sbr_floor(O));
    else
    {
        sbr_real P = O + T * D;
        sbr_real F = sbr_floor(P);
        V = sbr_int(F) - ((D < sbr_real(0) && F == P) ? 1 : 0);
    }
    V = V < C ? C : (V > C + Size - 1 ? C + Size - 1 : V);
    if (D == sbr_real(0)) return V;
    /* Mirrored coordinates, where t grows with the coordinate. */
    sbr_int N = 1 << MaxDepth;
    sbr_int E = S < 0 ? N - 1 - V : V;
    sbr_int Lo = S < 0 ? N - (C + Size) : C;
    while (E < Lo + Size - 1 && SBR_TR_PLANE_T(E + 1, B, S, O, I) <= T) E += 1;
    while (E > Lo && SBR_TR_PLANE_T(E, B, S, O, I) > T) E -= 1;
    Crossed = SBR_TR_PLANE_T(E, B, S, O, I) == T;
    return S < 0 ? N - 1 - E : E;
}

/* A hit's entry point on one axis, put exactly on the voxel plane the ray crosses there when
 * Crossed (sbr_tr_entry_voxel's; V is its entry voxel, Mirrored says the axis is mirrored): a ray
 * started from this point (a shadow ray) cannot see the cell it leaves. */
SBR_TR_FN sbr_real sbr_tr_entry_coord(sbr_real O, sbr_real D, sbr_real T, bool Crossed, bool Mirrored, sbr_int V)
{
    if (Crossed) return sbr_real(Mirrored ? V + 1 : V);
    return O + T * D;
}

#ifdef __cplusplus
/* ---- C++ helpers over the shared part --------------------------------------------------------- */
namespace sbr {

// Dir / |Dir| (false for a zero direction). Used by every caller so that equal inputs give
// bit-equal rays.
inline bool UnitDir(const sbr_dvec3& D, sbr_dvec3& Unit)
{
    double L = std::sqrt(D.X * D.X + D.Y * D.Y + D.Z * D.Z);
    if (!(L > 1e-150 && L < 1e150))
    {
        // Rescale first so that tiny or huge components neither underflow nor overflow.
        double M = std::fmax(std::fabs(D.X), std::fmax(std::fabs(D.Y), std::fabs(D.Z)));
        if (!(M > 0) || !std::isfinite(M)) return false;
        sbr_dvec3 S{D.X / M, D.Y / M, D.Z / M};
        L = std::sqrt(S.X * S.X + S.Y * S.Y + S.Z * S.Z);
        Unit = sbr_dvec3{S.X / L, S.Y / L, S.Z / L};
        return true;
    }
    Unit = sbr_dvec3{D.X / L, D.Y / L, D.Z / L};
    return true;
}

// A world-space ray prepared for sbr_tr_cast. Dir must be unit length and finite.
inline sbr_tr_ray PrepareRay(const sbr_svo& Scene, const sbr_dvec3& Origin, const sbr_dvec3& Dir, double MaxDistance,
                             double LodFactor)
{
    // Divide (as SBR_WorldToVoxel does) rather than multiply by a rounded inverse: the voxel-space
    // origin is then the correctly rounded one.
    const double VS = Scene.VoxelSize;
    return sbr_tr_setup(int32_t(Scene.MaxDepth), (Origin.X - Scene.Origin.X) / VS, (Origin.Y - Scene.Origin.Y) / VS,
                        (Origin.Z - Scene.Origin.Z) / VS, Dir.X, Dir.Y, Dir.Z, MaxDistance > 0 ? MaxDistance / VS : SBR_TR_BIG,
                        LodFactor);
}

inline sbr_tr_scene TraversalScene(const sbr_svo& Scene)
{
    sbr_tr_scene S;
    S.MaxDepth = int32_t(Scene.MaxDepth);
    S.RootBlk = Scene.Root.Blk;
    S.RootSlot = Scene.Root.Slot;
    return S;
}

// Colour and packed normal of a hit cell (zero where the scene has no such attribute).
inline void HitAttributes(const sbr_svo& Scene, const sbr_tr_hit& H, uint32_t& Colour, uint32_t& Normal)
{
    Colour = 0;
    Normal = 0;
    if (!Scene.AttrStride) return;
    if (H.Scale >= int32_t(Scene.MaxDepth))
    {
        if (Scene.HasColour) Colour = Scene.RootAttr[0];
        if (Scene.HasNormal) Normal = Scene.RootAttr[1];
        return;
    }
    const uint8_t* A = Scene.Attr(NodeRef{H.ParentBlk, H.ParentSlot}, H.Oct);
    if (Scene.HasColour) std::memcpy(&Colour, A + Scene.ColourOffset, 4);
    if (Scene.HasNormal) std::memcpy(&Normal, A + Scene.NormalOffset, 4);
}

// The public record handle of a hit's cell (sbr_ray_hit.Record): 0 without records; the root
// cell's values when the ray stopped at the root.
inline uint64_t HitRecord(const sbr_svo& Scene, const sbr_tr_hit& H)
{
    if (!Scene.HasRecords()) return 0;
    if (H.Scale >= int32_t(Scene.MaxDepth)) return PackRecord(kNoRecordBlock, 0);
    return PackRecord(H.ParentBlk, Scene.RecordIndex(NodeRef{H.ParentBlk, H.ParentSlot}, H.Oct));
}

// Where a hit enters its cell: the finest voxel at the entry point, the axes whose voxel plane the
// ray crosses exactly there (several at an edge or corner), and the entered face of the cell (its
// outward normal, the lowest such axis; zero when the origin lies in the cell).
struct HitEntry
{
    sbr_ivec3 Voxel;
    uint32_t Crossed;   // bit k: the voxel is entered across axis k
    sbr_ivec3 Face;
    sbr_ivec3 Previous; // the voxel just before the entry point (valid when Crossed != 0)
};

inline HitEntry EntryOf(const sbr_svo& Scene, const sbr_tr_ray& R, const sbr_tr_hit& H)
{
    HitEntry Out{};
    const int32_t D = int32_t(Scene.MaxDepth);
    const int32_t Size = int32_t(1) << H.Scale;
    bool C[3];
    int32_t V[3] = {sbr_tr_entry_voxel(D, R.OX, R.DX, R.IX, R.BX, R.SX, H.T, H.CX, Size, C[0]),
                    sbr_tr_entry_voxel(D, R.OY, R.DY, R.IY, R.BY, R.SY, H.T, H.CY, Size, C[1]),
                    sbr_tr_entry_voxel(D, R.OZ, R.DZ, R.IZ, R.BZ, R.SZ, H.T, H.CZ, Size, C[2])};
    const int32_t Cell[3] = {H.CX, H.CY, H.CZ};
    int32_t F[3] = {0, 0, 0}, P[3] = {V[0], V[1], V[2]};
    bool FaceSet = false;
    for (uint32_t K = 0; K < 3 && H.EntryMask; ++K)
    {
        if (!C[K]) continue;
        const bool Mirrored = (R.Mirror >> K & 1u) != 0;
        Out.Crossed |= 1u << K;
        P[K] += Mirrored ? 1 : -1;
        const bool OnFace = V[K] == (Mirrored ? Cell[K] + Size - 1 : Cell[K]);
        if (OnFace && !FaceSet)
        {
            F[K] = Mirrored ? 1 : -1;
            FaceSet = true;
        }
    }
    Out.Voxel = sbr_ivec3{V[0], V[1], V[2]};
    Out.Face = sbr_ivec3{F[0], F[1], F[2]};
    Out.Previous = sbr_ivec3{P[0], P[1], P[2]};
    return Out;
}

// The face entered by the lowest axis of a traversal entry mask (no voxel-level search): cheap,
// for shading.
inline sbr_ivec3 HitFaceNormal(const sbr_tr_ray& R, uint32_t EntryMask)
{
    sbr_ivec3 F{0, 0, 0};
    if (EntryMask & 1u) F.X = (R.Mirror & 1u) ? 1 : -1;
    else if (EntryMask & 2u) F.Y = (R.Mirror & 2u) ? 1 : -1;
    else if (EntryMask & 4u) F.Z = (R.Mirror & 4u) ? 1 : -1;
    return F;
}

} // namespace sbr
#endif /* __cplusplus */

#endif /* SBR_SVO_TRAVERSE_H */
