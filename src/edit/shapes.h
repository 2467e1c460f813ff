// The shapes an edit visits (private to src/edit). Every shape answers, for a node at (X, Y, Z)
// whose octants have side H: Octants, the octants it may touch (a cheap bound); Children, the
// class of each of those (outside, cut or covered: a voxel belongs to a shape when its centre
// does); Split, the same as two masks. The engine (engine.cpp) is a template over the shape, so
// that these per-node questions compile into its recursion.
#pragma once

#include "edit/engine.h"

namespace sbr {

enum Cls : uint32_t { kOutside = 0, kPartial = 1, kCovered = 2 };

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
    SBR_EDIT_INLINE uint32_t Octants(int32_t NX, int32_t NY, int32_t NZ, int32_t H) const
    {
        return 1u << (uint32_t(X - NX >= H) | uint32_t(Y - NY >= H) << 1 | uint32_t(Z - NZ >= H) << 2);
    }
    Cls Classify(int32_t, int32_t, int32_t, int32_t H) const { return H == 1 ? kCovered : kPartial; }
    SBR_EDIT_INLINE void Children(int32_t X, int32_t Y, int32_t Z, int32_t H, uint32_t M, Cls* Out) const { ClassifyEach(*this, X, Y, Z, H, M, Out); }
    SBR_EDIT_INLINE Masks Split(int32_t X, int32_t Y, int32_t Z, int32_t H, uint32_t M) const { return MasksOf(*this, X, Y, Z, H, M); }
};

// The voxels of a set (Morton codes, sorted): an aligned box of side H holds the codes
// [Morton(corner), Morton(corner) + H^3), so each octant is one search in the sorted codes. The
// engine asks about nodes in Morton order of their corners, so the search for a node's first
// code gallops on from the previous node's (KeyCursor) and its octants from there.
struct VoxelSetShape
{
    KeyCursor Cur;
    VoxelSetShape(const KeyedAttrs* Begin, const KeyedAttrs* End) : Cur(Begin, End) {}
    SBR_EDIT_INLINE uint32_t Octants(int32_t NX, int32_t NY, int32_t NZ, int32_t H) const
    {
        const uint64_t Lo = Morton(NX, NY, NZ), Span = uint64_t(H) * uint64_t(H) * uint64_t(H);
        uint32_t M = 0;
        for (const KeyedAttrs* It = Cur.Seek(Lo); It != Cur.End && It->Key - Lo < 8 * Span;)
        {
            const uint64_t I = (It->Key - Lo) / Span; // the octant of the next voxel of the set
            M |= 1u << I;
            if (I == 7) break;
            It = GallopTo(It, Cur.End, Lo + (I + 1) * Span);
        }
        return M;
    }
    // Only for octants Octants returned (each holds a voxel of the set).
    SBR_EDIT_INLINE void Children(int32_t, int32_t, int32_t, int32_t H, uint32_t M, Cls* Out) const
    {
        for (; M; M &= M - 1) Out[LowBit32(M)] = H == 1 ? kCovered : kPartial;
    }
    SBR_EDIT_INLINE Masks Split(int32_t X, int32_t Y, int32_t Z, int32_t H, uint32_t M) const { return MasksOf(*this, X, Y, Z, H, M); }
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
    SBR_EDIT_INLINE uint32_t Octants(int32_t NX, int32_t NY, int32_t NZ, int32_t H) const { return OctMask(Lo, Hi, NX, NY, NZ, H); }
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
    SBR_EDIT_INLINE void HalfDistances(int32_t X, int32_t Y, int32_t Z, int32_t H, int64_t Near[3][2], int64_t Far[3][2]) const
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
    SBR_EDIT_INLINE void Children(int32_t X, int32_t Y, int32_t Z, int32_t H, uint32_t M, Cls* Out) const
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
    SBR_EDIT_INLINE Masks Split(int32_t X, int32_t Y, int32_t Z, int32_t H, uint32_t M) const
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
    SBR_EDIT_INLINE uint32_t Octants(int32_t NX, int32_t NY, int32_t NZ, int32_t H) const { return SphereShape::OctMask(ILo, IHi, NX, NY, NZ, H); }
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
    SBR_EDIT_INLINE void Children(int32_t X, int32_t Y, int32_t Z, int32_t H, uint32_t M, Cls* Out) const { ClassifyEach(*this, X, Y, Z, H, M, Out); }
    SBR_EDIT_INLINE Masks Split(int32_t X, int32_t Y, int32_t Z, int32_t H, uint32_t M) const { return MasksOf(*this, X, Y, Z, H, M); }
};

} // namespace sbr
