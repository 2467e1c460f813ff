// Portable bit operations, code-placement hints and two-lane doubles. GCC and Clang use their
// builtins, SSE2 targets their intrinsics; other compilers and targets get plain C++ with the same
// results, so no other file names a compiler builtin or an intrinsic.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#if defined(__GNUC__) || defined(__clang__)
#define SBR_NOINLINE __attribute__((noinline))
#define SBR_COLD __attribute__((noinline, cold))
#define SBR_ALWAYS_INLINE inline __attribute__((always_inline))
#define SBR_PREFETCH(P) __builtin_prefetch(P)
#elif defined(_MSC_VER)
#define SBR_NOINLINE __declspec(noinline)
#define SBR_COLD __declspec(noinline)
#define SBR_ALWAYS_INLINE __forceinline
#define SBR_PREFETCH(P) ((void)(P))
#else
#define SBR_NOINLINE
#define SBR_COLD
#define SBR_ALWAYS_INLINE inline
#define SBR_PREFETCH(P) ((void)(P))
#endif

namespace sbr {

// Index of the lowest set bit; X must not be 0.
inline uint32_t LowBit32(uint32_t X)
{
#if defined(__GNUC__) || defined(__clang__)
    return uint32_t(__builtin_ctz(X));
#else
    uint32_t N = 0;
    while (!(X & 1u)) X >>= 1, ++N;
    return N;
#endif
}

// Index of the lowest set bit; X must not be 0.
inline uint32_t LowBit64(uint64_t X)
{
#if defined(__GNUC__) || defined(__clang__)
    return uint32_t(__builtin_ctzll(X));
#else
    uint32_t N = 0;
    while (!(X & 1u)) X >>= 1, ++N;
    return N;
#endif
}

// Index of the highest set bit; X must not be 0.
inline uint32_t HighBit32(uint32_t X)
{
#if defined(__GNUC__) || defined(__clang__)
    return 31u - uint32_t(__builtin_clz(X));
#else
    uint32_t N = 0;
    while (X >>= 1) ++N;
    return N;
#endif
}

// Index of the highest set bit; X must not be 0.
inline uint32_t HighBit64(uint64_t X)
{
#if defined(__GNUC__) || defined(__clang__)
    return 63u - uint32_t(__builtin_clzll(X));
#else
    uint32_t N = 0;
    while (X >>= 1) ++N;
    return N;
#endif
}

// Number of set bits. With the POPCNT instruction enabled (-mpopcnt, or an -march that has it)
// the builtin is that one instruction; without it the builtin is a library call, so the bits
// are summed in the word instead (pairs, nibbles, bytes, then one multiply: a dozen instructions,
// no branch, no table).
inline uint32_t BitCount64(uint64_t X)
{
#if (defined(__GNUC__) || defined(__clang__)) && defined(__POPCNT__)
    return uint32_t(__builtin_popcountll(X));
#else
    X = X - (X >> 1 & 0x5555555555555555ull);
    X = (X & 0x3333333333333333ull) + (X >> 2 & 0x3333333333333333ull);
    X = (X + (X >> 4)) & 0x0F0F0F0F0F0F0F0Full;
    return uint32_t((X * 0x0101010101010101ull) >> 56);
#endif
}

// The four bytes of X in the opposite order.
inline uint32_t ByteSwap32(uint32_t X)
{
#if defined(__GNUC__) || defined(__clang__)
    return __builtin_bswap32(X);
#else
    return (X >> 24) | (X >> 8 & 0xFF00u) | (X << 8 & 0xFF0000u) | (X << 24);
#endif
}

// Morton codes interleave the bits of X, Y and Z (X in bit 0, 21 bits each). SpreadBits3 puts the
// low 21 bits of V three apart; CompactBits3 is its inverse (it reads bits 0, 3, 6, ... of C).
inline uint64_t SpreadBits3(uint64_t V)
{
    V &= 0x1FFFFFull;
    V = (V | V << 32) & 0x1F00000000FFFFull;
    V = (V | V << 16) & 0x1F0000FF0000FFull;
    V = (V | V << 8) & 0x100F00F00F00F00Full;
    V = (V | V << 4) & 0x10C30C30C30C30C3ull;
    V = (V | V << 2) & 0x1249249249249249ull;
    return V;
}
inline uint32_t CompactBits3(uint64_t C)
{
    C &= 0x1249249249249249ull;
    C = (C ^ (C >> 2)) & 0x10C30C30C30C30C3ull;
    C = (C ^ (C >> 4)) & 0x100F00F00F00F00Full;
    C = (C ^ (C >> 8)) & 0x1F0000FF0000FFull;
    C = (C ^ (C >> 16)) & 0x1F00000000FFFFull;
    C = (C ^ (C >> 32)) & 0x1FFFFFull;
    return uint32_t(C);
}

// C ? A : B for doubles by their bits, without a branch (for unpredictable conditions).
inline double SelectDouble(bool C, double A, double B)
{
    uint64_t BA, BB;
    std::memcpy(&BA, &A, sizeof BA);
    std::memcpy(&BB, &B, sizeof BB);
    const uint64_t M = uint64_t(0) - uint64_t(C);
    const uint64_t R = (BA & M) | (BB & ~M);
    double Out;
    std::memcpy(&Out, &R, sizeof Out);
    return Out;
}

// Two doubles processed lane by lane (SSE2 where the target has it, two plain doubles otherwise).
// Every operation is the IEEE operation of each lane, correctly rounded, so a lane holds exactly
// the bits the same scalar expression gives: code written on Double2 is bit-identical to its
// scalar reference, only faster. Masks are whole lanes (all ones or zero).
struct Double2
{
#if defined(__SSE2__)
    __m128d V;
#else
    double V[2];
#endif
};
struct Mask2
{
#if defined(__SSE2__)
    __m128d V;
#else
    bool V[2];
#endif
};

#if defined(__SSE2__)
inline Double2 D2Set(double Lo, double Hi) { return Double2{_mm_set_pd(Hi, Lo)}; }
inline Double2 D2Splat(double A) { return Double2{_mm_set1_pd(A)}; }
inline Double2 D2Load(const double* P) { return Double2{_mm_loadu_pd(P)}; }
inline void D2Store(double* P, Double2 A) { _mm_storeu_pd(P, A.V); }
inline Double2 operator+(Double2 A, Double2 B) { return Double2{_mm_add_pd(A.V, B.V)}; }
inline Double2 operator-(Double2 A, Double2 B) { return Double2{_mm_sub_pd(A.V, B.V)}; }
inline Double2 operator*(Double2 A, Double2 B) { return Double2{_mm_mul_pd(A.V, B.V)}; }
inline Double2 operator/(Double2 A, Double2 B) { return Double2{_mm_div_pd(A.V, B.V)}; }
inline Double2 D2Sqrt(Double2 A) { return Double2{_mm_sqrt_pd(A.V)}; }
inline Double2 D2Neg(Double2 A) { return Double2{_mm_xor_pd(A.V, _mm_set1_pd(-0.0))}; }  // -A
inline Double2 D2Abs(Double2 A) { return Double2{_mm_andnot_pd(_mm_set1_pd(-0.0), A.V)}; } // std::fabs
// std::min(A, B) and std::max(A, B) (B < A ? B : A; A < B ? B : A), NaN and signed zeros included.
inline Double2 D2Min(Double2 A, Double2 B) { return Double2{_mm_min_pd(B.V, A.V)}; }
inline Double2 D2Max(Double2 A, Double2 B) { return Double2{_mm_max_pd(B.V, A.V)}; }
inline Mask2 operator<(Double2 A, Double2 B) { return Mask2{_mm_cmplt_pd(A.V, B.V)}; }
inline Mask2 operator<=(Double2 A, Double2 B) { return Mask2{_mm_cmple_pd(A.V, B.V)}; }
inline Mask2 operator>=(Double2 A, Double2 B) { return Mask2{_mm_cmpge_pd(A.V, B.V)}; }
inline Mask2 operator>(Double2 A, Double2 B) { return Mask2{_mm_cmpgt_pd(A.V, B.V)}; }
inline Mask2 operator==(Double2 A, Double2 B) { return Mask2{_mm_cmpeq_pd(A.V, B.V)}; }
inline Mask2 operator&(Mask2 A, Mask2 B) { return Mask2{_mm_and_pd(A.V, B.V)}; }
// Bit K: lane K's mask.
inline uint32_t MaskBits(Mask2 M) { return uint32_t(_mm_movemask_pd(M.V)); }
// M ? A : B per lane.
inline Double2 D2Select(Mask2 M, Double2 A, Double2 B) { return Double2{_mm_or_pd(_mm_and_pd(M.V, A.V), _mm_andnot_pd(M.V, B.V))}; }
// M ? A : +0 per lane (D2Select(M, A, D2Splat(0.0)), one operation).
inline Double2 D2Keep(Mask2 M, Double2 A) { return Double2{_mm_and_pd(M.V, A.V)}; }
// M ? A : -A per lane (A times M ? 1 : -1, exactly: the sign bit flipped).
inline Double2 D2NegUnless(Mask2 M, Double2 A) { return Double2{_mm_xor_pd(A.V, _mm_andnot_pd(M.V, _mm_set1_pd(-0.0)))}; }
// Each lane rounded to float (the conversion double -> float).
inline void D2StoreFloats(float* Out, Double2 A)
{
    float F[4];
    _mm_storeu_ps(F, _mm_cvtpd_ps(A.V));
    Out[0] = F[0];
    Out[1] = F[1];
}
// Each lane truncated towards zero to an integer (|lane| < 2^31), as a double and as an int32.
inline Double2 D2Trunc(Double2 A) { return Double2{_mm_cvtepi32_pd(_mm_cvttpd_epi32(A.V))}; }
inline void D2StoreInt32(int32_t* Out, Double2 A)
{
    int32_t T[4];
    _mm_storeu_si128(reinterpret_cast<__m128i*>(T), _mm_cvttpd_epi32(A.V));
    Out[0] = T[0];
    Out[1] = T[1];
}
#else
inline Double2 D2Set(double Lo, double Hi) { return Double2{{Lo, Hi}}; }
inline Double2 D2Splat(double A) { return Double2{{A, A}}; }
inline Double2 D2Load(const double* P) { return Double2{{P[0], P[1]}}; }
inline void D2Store(double* P, Double2 A) { P[0] = A.V[0]; P[1] = A.V[1]; }
inline Double2 operator+(Double2 A, Double2 B) { return Double2{{A.V[0] + B.V[0], A.V[1] + B.V[1]}}; }
inline Double2 operator-(Double2 A, Double2 B) { return Double2{{A.V[0] - B.V[0], A.V[1] - B.V[1]}}; }
inline Double2 operator*(Double2 A, Double2 B) { return Double2{{A.V[0] * B.V[0], A.V[1] * B.V[1]}}; }
inline Double2 operator/(Double2 A, Double2 B) { return Double2{{A.V[0] / B.V[0], A.V[1] / B.V[1]}}; }
inline Double2 D2Sqrt(Double2 A) { return Double2{{std::sqrt(A.V[0]), std::sqrt(A.V[1])}}; }
inline Double2 D2Neg(Double2 A) { return Double2{{-A.V[0], -A.V[1]}}; }
inline Double2 D2Abs(Double2 A) { return Double2{{std::fabs(A.V[0]), std::fabs(A.V[1])}}; }
inline Double2 D2Min(Double2 A, Double2 B) { return Double2{{B.V[0] < A.V[0] ? B.V[0] : A.V[0], B.V[1] < A.V[1] ? B.V[1] : A.V[1]}}; }
inline Double2 D2Max(Double2 A, Double2 B) { return Double2{{A.V[0] < B.V[0] ? B.V[0] : A.V[0], A.V[1] < B.V[1] ? B.V[1] : A.V[1]}}; }
inline Mask2 operator<(Double2 A, Double2 B) { return Mask2{{A.V[0] < B.V[0], A.V[1] < B.V[1]}}; }
inline Mask2 operator<=(Double2 A, Double2 B) { return Mask2{{A.V[0] <= B.V[0], A.V[1] <= B.V[1]}}; }
inline Mask2 operator>=(Double2 A, Double2 B) { return Mask2{{A.V[0] >= B.V[0], A.V[1] >= B.V[1]}}; }
inline Mask2 operator>(Double2 A, Double2 B) { return Mask2{{A.V[0] > B.V[0], A.V[1] > B.V[1]}}; }
inline Mask2 operator==(Double2 A, Double2 B) { return Mask2{{A.V[0] == B.V[0], A.V[1] == B.V[1]}}; }
inline Mask2 operator&(Mask2 A, Mask2 B) { return Mask2{{A.V[0] && B.V[0], A.V[1] && B.V[1]}}; }
inline uint32_t MaskBits(Mask2 M) { return uint32_t(M.V[0]) | uint32_t(M.V[1]) << 1; }
inline Double2 D2Select(Mask2 M, Double2 A, Double2 B) { return Double2{{M.V[0] ? A.V[0] : B.V[0], M.V[1] ? A.V[1] : B.V[1]}}; }
inline Double2 D2Keep(Mask2 M, Double2 A) { return Double2{{M.V[0] ? A.V[0] : 0.0, M.V[1] ? A.V[1] : 0.0}}; }
inline Double2 D2NegUnless(Mask2 M, Double2 A) { return Double2{{M.V[0] ? A.V[0] : -A.V[0], M.V[1] ? A.V[1] : -A.V[1]}}; }
inline void D2StoreFloats(float* Out, Double2 A) { Out[0] = float(A.V[0]); Out[1] = float(A.V[1]); }
inline Double2 D2Trunc(Double2 A) { return Double2{{double(int32_t(A.V[0])), double(int32_t(A.V[1]))}}; }
inline void D2StoreInt32(int32_t* Out, Double2 A) { Out[0] = int32_t(A.V[0]); Out[1] = int32_t(A.V[1]); }
#endif

// The smaller of two doubles that are both +0 or more (neither NaN nor -0), without a branch:
// such doubles order as their bits do.
inline double MinNonNegative(double A, double B)
{
    uint64_t BA, BB;
    std::memcpy(&BA, &A, sizeof BA);
    std::memcpy(&BB, &B, sizeof BB);
    const uint64_t R = BA < BB ? BA : BB;
    double Out;
    std::memcpy(&Out, &R, sizeof Out);
    return Out;
}

} // namespace sbr
