// Portable bit operations and code-placement hints. GCC and Clang use their builtins; other
// compilers get plain C++ with the same results, so no other file names a compiler builtin.
#pragma once

#include <cstdint>
#include <cstring>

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
