// Normals packed and decoded in batches, two at a time (core/bits.h's Double2): the columns of a
// height-field tile (their gradient normals, packed and decoded once per column) and the mean
// normals of interior records. Each lane performs SBR_PackNormal's and SBR_UnpackNormal's
// operations in their order (samplers.cpp), and every one of them is correctly rounded, so the
// results are those functions' bits; the rare inputs they special-case (non-finite components, a
// zero vector) go to them directly.
#include "build/build_internal.h"
#include "build/height_field.h"
#include "core/bits.h"

namespace sbr {
namespace build {
namespace {

// The octahedral fold of the lower hemisphere (Z < 0) of X, Y: there X becomes (1 - |Y|) times
// (X >= 0 ? 1 : -1), Y likewise (the product by -1 is the sign flip).
inline void Fold2(Double2 Z, Double2& X, Double2& Y)
{
    const Double2 One = D2Splat(1.0), Zero = D2Splat(0.0);
    const Double2 Ox = D2NegUnless(X >= Zero, One - D2Abs(Y));
    const Double2 Oy = D2NegUnless(Y >= Zero, One - D2Abs(X));
    const Mask2 Low = Z < D2Splat(0.0);
    X = D2Select(Low, Ox, X);
    Y = D2Select(Low, Oy, Y);
}

// The 16-bit code of each lane of V: clamped to [-1, 1], times 32767, rounded half away from zero
// (the truncation plus the fraction's carry, exact in doubles).
inline void Quantise2(Double2 V, uint32_t Out[2])
{
    V = D2Max(D2Splat(-1.0), D2Min(D2Splat(1.0), V)) * D2Splat(32767.0);
    const Double2 T = D2Trunc(V), F = V - T;
    const Double2 R = T + D2Keep(F >= D2Splat(0.5), D2Splat(1.0)) - D2Keep(F <= D2Splat(-0.5), D2Splat(1.0));
    int32_t I[2];
    D2StoreInt32(I, R);
    Out[0] = uint32_t(uint16_t(int16_t(I[0])));
    Out[1] = uint32_t(uint16_t(int16_t(I[1])));
}

// Lanes whose components are all finite (V - V is +0 exactly for those, NaN otherwise).
inline uint32_t Finite2(Double2 X, Double2 Y, Double2 Z)
{
    const Double2 Zero = D2Splat(0.0);
    return MaskBits((X - X == Zero) & (Y - Y == Zero) & (Z - Z == Zero));
}

// SBR_PackNormal of (X, Y, Z) lane by lane.
SBR_ALWAYS_INLINE void PackNormals2(Double2 X, Double2 Y, Double2 Z, const sbrv3& A, const sbrv3& B, uint32_t Out[2])
{
    const Double2 L1 = D2Abs(X) + D2Abs(Y) + D2Abs(Z);
    if (Finite2(X, Y, Z) != 3u || MaskBits(L1 <= D2Splat(0.0)))
    {
        Out[0] = SBR_PackNormal(A);
        Out[1] = SBR_PackNormal(B);
        return;
    }
    X = X / L1;
    Y = Y / L1;
    Fold2(Z, X, Y);
    uint32_t QX[2], QY[2];
    Quantise2(X, QX);
    Quantise2(Y, QY);
    Out[0] = QX[0] | QY[0] << 16;
    Out[1] = QX[1] | QY[1] << 16;
}

SBR_ALWAYS_INLINE void PackNormals2(const sbrv3& A, const sbrv3& B, uint32_t Out[2])
{
    PackNormals2(D2Set(A.X, B.X), D2Set(A.Y, B.Y), D2Set(A.Z, B.Z), A, B, Out);
}

// SBR_UnpackNormal of P and Q.
void UnpackNormals2(uint32_t P, uint32_t Q, sbrv3& A, sbrv3& B)
{
    const Double2 K = D2Splat(32767.0), M1 = D2Splat(-1.0), One = D2Splat(1.0);
    Double2 X = D2Max(M1, D2Set(int16_t(P & 0xFFFF), int16_t(Q & 0xFFFF)) / K);
    Double2 Y = D2Max(M1, D2Set(int16_t(P >> 16), int16_t(Q >> 16)) / K);
    const Double2 Z = One - D2Abs(X) - D2Abs(Y);
    Fold2(Z, X, Y);
    const Double2 L = D2Sqrt(X * X + Y * Y + Z * Z);
    float FX[2], FY[2], FZ[2];
    D2StoreFloats(FX, X / L);
    D2StoreFloats(FY, Y / L);
    D2StoreFloats(FZ, Z / L);
    A = sbrv3{FX[0], FY[0], FZ[0]};
    B = sbrv3{FX[1], FY[1], FZ[1]};
}

} // namespace

void GradientNormals(const double* Dx, const double* Dz, size_t Count, sbrv3* Out)
{
    size_t I = 0;
    for (; I + 2 <= Count; I += 2)
    {
        const Double2 X = D2Load(Dx + I), Z = D2Load(Dz + I), One = D2Splat(1.0);
        const Double2 L = D2Sqrt(X * X + One + Z * Z);
        float FX[2], FY[2], FZ[2];
        D2StoreFloats(FX, D2Neg(X) / L);
        D2StoreFloats(FY, One / L);
        D2StoreFloats(FZ, D2Neg(Z) / L);
        Out[I] = sbrv3{FX[0], FY[0], FZ[0]};
        Out[I + 1] = sbrv3{FX[1], FY[1], FZ[1]};
    }
    for (; I < Count; ++I)
    {
        const double L = std::sqrt(Dx[I] * Dx[I] + 1.0 + Dz[I] * Dz[I]);
        Out[I] = sbrv3{float(-Dx[I] / L), float(1.0 / L), float(-Dz[I] / L)};
    }
}

// Two passes, each of short independent iterations, so that the divisions and square roots of
// consecutive columns overlap.
void PackColumnNormals(const sbrv3* Normals, size_t Count, ColumnLeaf* Columns)
{
    size_t I = 0;
    for (; I + 2 <= Count; I += 2)
    {
        uint32_t P[2];
        PackNormals2(Normals[I], Normals[I + 1], P);
        Columns[I].Packed = P[0];
        Columns[I + 1].Packed = P[1];
    }
    for (; I < Count; ++I) Columns[I].Packed = SBR_PackNormal(Normals[I]);
    I = 0;
    for (; I + 2 <= Count; I += 2) UnpackNormals2(Columns[I].Packed, Columns[I + 1].Packed, Columns[I].Value, Columns[I + 1].Value);
    for (; I < Count; ++I) Columns[I].Value = SBR_UnpackNormal(Columns[I].Packed);
}

void PackNormals(const sbrv3* In, size_t Count, uint32_t* Out)
{
    size_t I = 0;
    for (; I + 2 <= Count; I += 2) PackNormals2(In[I], In[I + 1], Out + I);
    if (I < Count)
    {
        uint32_t Pair[2]; // a lone last normal in both lanes
        PackNormals2(In[I], In[I], Pair);
        Out[I] = Pair[0];
    }
}

} // namespace build
} // namespace sbr
