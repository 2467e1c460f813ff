// The batch calls' sorts (batch.h): the entries' Morton codes, sorted with their array index as
// the tie-break so that the last entry given for a voxel is the one kept, on one thread (a radix
// sort, std::sort for small batches) or on several (SortBatchParallel, SortKeysParallel).
#include "edit/batch.h"
#include "core/parallel.h"
#include <algorithm>
#include <memory>
#include <type_traits>
#include <vector>

namespace sbr {

namespace {

// The Morton code of a voxel of a scene MaxDepth deep (Morton16 where the coordinates fit).
template <bool Short>
inline uint64_t CodeOf(const sbr_ivec3& V)
{
    return Short ? Morton16(V.X, V.Y, V.Z) : Morton(V.X, V.Y, V.Z);
}

// The Morton codes of the entries inside the scene (the others were skipped: CheckBatch), made
// by Make(code, index) into Out, in array order; Varying: the bits in which the codes differ.
// (Appended to a reserved array, so that its memory is first written with the codes.)
template <bool Short, typename T, typename MakeFn>
uint64_t MortonCodesOf(const sbr_svo& S, const sbr_ivec3* Voxels, size_t Count, Vec<T>& Out, MakeFn Make)
{
    Out.clear();
    Out.reserve(Count);
    uint64_t Or = 0, And = ~uint64_t(0);
    for (size_t I = 0; I < Count; ++I)
    {
        const sbr_ivec3 V = Voxels[I];
        if ((uint32_t(V.X) | uint32_t(V.Y) | uint32_t(V.Z)) >> S.MaxDepth) continue; // skipped (CheckBatch)
        const uint64_t K = CodeOf<Short>(V);
        Or |= K;
        And &= K;
        Out.push_back(Make(K, I));
    }
    return Out.empty() ? 0 : Or & ~And;
}
template <typename T, typename MakeFn>
uint64_t MortonCodes(const sbr_svo& S, const sbr_ivec3* Voxels, size_t Count, Vec<T>& Out, MakeFn Make)
{
    return S.MaxDepth <= 16 ? MortonCodesOf<true>(S, Voxels, Count, Out, Make) : MortonCodesOf<false>(S, Voxels, Count, Out, Make);
}

// How RadixSort splits the bits Varying spans for N elements into passes.
struct RadixPlan
{
    uint32_t Lo, Passes, Bits;
    static RadixPlan Of(size_t N, uint64_t Varying)
    {
        const uint32_t Lo = LowBit64(Varying), Span = HighBit64(Varying) + 1 - Lo;
        const uint32_t Max = N >= (size_t(1) << 16) ? 11 : 8, Passes = (Span + Max - 1) / Max, Bits = (Span + Passes - 1) / Passes;
        return RadixPlan{Lo, Passes, Bits};
    }
    size_t HistWords() const { return size_t(Passes) << Bits; } // the histogram words the sort needs
};

// The sort of A[0, N) (Varying not 0, N > 1), with Tmp[0, N) as the scratch and Hist (zeroed,
// Plan.HistWords() words); returns the array holding the result (A or Tmp).
template <typename T, typename KeyFn>
T* RadixSortRange(T* A, T* Tmp, size_t N, const RadixPlan& Plan, size_t* Hist, KeyFn Key)
{
    const uint32_t Lo = Plan.Lo, Passes = Plan.Passes, Bits = Plan.Bits;
    const uint32_t Buckets = 1u << Bits, Mask = Buckets - 1;
    auto CountDigits = [&](auto Fixed) { // Fixed: the number of passes when known here (unrolled), else 0
        constexpr uint32_t kFixed = decltype(Fixed)::value;
        const uint32_t NP = kFixed ? kFixed : Passes;
        for (size_t I = 0; I < N; ++I)
        {
            const uint64_t K = Key(A[I]) >> Lo;
            for (uint32_t P = 0; P < NP; ++P) ++Hist[(size_t(P) << Bits) + (uint32_t(K >> (P * Bits)) & Mask)];
        }
    };
    if (Passes == 2) CountDigits(std::integral_constant<uint32_t, 2>{});
    else if (Passes == 3) CountDigits(std::integral_constant<uint32_t, 3>{});
    else if (Passes == 4) CountDigits(std::integral_constant<uint32_t, 4>{});
    else CountDigits(std::integral_constant<uint32_t, 0>{});
    for (uint32_t P = 0; P < Passes; ++P)
    {
        size_t* H = &Hist[size_t(P) << Bits];
        const uint32_t Shift = Lo + P * Bits;
        if (H[uint32_t(Key(A[0]) >> Shift) & Mask] == N) continue; // one digit everywhere: in order already
        size_t Sum = 0;
        for (uint32_t B = 0; B < Buckets; ++B)
        {
            const size_t C = H[B];
            H[B] = Sum;
            Sum += C;
        }
        for (size_t I = 0; I < N; ++I) Tmp[H[uint32_t(Key(A[I]) >> Shift) & Mask]++] = A[I];
        std::swap(A, Tmp);
    }
    return A;
}

// An element of a scratch array that a vector leaves unwritten when it grows: the sorts write
// their scratch before they read it, and zeroing it first would be one more pass over its memory.
template <typename T>
struct Unset
{
    T V;
    Unset() {} // V stays unset
};
template <typename T>
T* Elements(Vec<Unset<T>>& A)
{
    static_assert(sizeof(Unset<T>) == sizeof(T) && alignof(Unset<T>) == alignof(T), "an Unset<T> is a T");
    return reinterpret_cast<T*>(A.data());
}

// The Morton codes of the entries inside the scene, made by Make into Out in array order, then
// sorted: stably by Key where they are many (an LSD radix sort by the bits the codes differ in,
// RadixPlan's passes, one read counting every pass's digits, a pass whose digit is the same
// everywhere skipped; Tmp the scratch), else by Less. Returns where the sorted entries are: Out's
// array or Tmp's, Out.size() of them.
template <typename T, typename MakeFn, typename KeyFn, typename LessFn>
const T* SortedCodes(const sbr_svo& S, const sbr_ivec3* Voxels, size_t Count, Vec<T>& Out, Vec<Unset<T>>& Tmp, MakeFn Make,
                     KeyFn Key, LessFn Less)
{
    const uint64_t Varying = MortonCodes(S, Voxels, Count, Out, Make);
    const size_t N = Out.size();
    if (N < 64)
    {
        std::sort(Out.begin(), Out.end(), Less);
        return Out.data();
    }
    if (!Varying) return Out.data();
    const RadixPlan Plan = RadixPlan::Of(N, Varying);
    Vec<size_t> Hist(Plan.HistWords(), 0u, HookAllocator<size_t>(Out.get_allocator()));
    Tmp.resize(N);
    return RadixSortRange(Out.data(), Elements(Tmp), N, Plan, Hist.data(), Key);
}

} // namespace

// The array's order is the tie-break (a stable sort of entries made in array order), so the last
// of each run of equal codes is the last entry given. Small batches use std::sort.
void SortBatch(const sbr_svo& S, const sbr_ivec3* Voxels, size_t Count, Vec<BatchEntry>& Out)
{
    Vec<Unset<BatchEntry>> Tmp(HookAllocator<Unset<BatchEntry>>(Out.get_allocator()));
    const BatchEntry* R = SortedCodes(
        S, Voxels, Count, Out, Tmp, [](uint64_t K, size_t I) { return BatchEntry{K, uint64_t(I)}; },
        [](const BatchEntry& E) { return E.Key; },
        [](const BatchEntry& A, const BatchEntry& B) { return A.Key < B.Key || (A.Key == B.Key && A.Index < B.Index); });
    const size_t N = Out.size();
    size_t K = 0; // the last entry of each run of equal keys, into Out (K <= I: in place where R is Out's)
    for (size_t I = 0; I < N; ++I)
        if (I + 1 == N || R[I + 1].Key != R[I].Key) Out[K++] = R[I];
    Out.resize(K);
}

void SortKeys(const sbr_svo& S, const sbr_ivec3* Voxels, size_t Count, Vec<uint64_t>& Out)
{
    Vec<Unset<uint64_t>> Tmp(HookAllocator<Unset<uint64_t>>(Out.get_allocator()));
    const uint64_t* R = SortedCodes(
        S, Voxels, Count, Out, Tmp, [](uint64_t K, size_t) { return K; }, [](uint64_t K) { return K; },
        [](uint64_t A, uint64_t B) { return A < B; });
    const size_t N = Out.size();
    size_t K = 0; // one of each code, into Out (K <= I: in place where R is Out's)
    for (size_t I = 0; I < N; ++I)
        if (I == 0 || R[I] != R[I - 1]) Out[K++] = R[I];
    Out.resize(K);
}

// The sorts on Workers threads (no entry outside the scene): the codes are made on consecutive
// chunks of the array, one per worker, and split by their top digit (the highest bits they differ
// in) into buckets of about a thousand; per-worker histograms over the chunks make that scatter
// keep array order. Each bucket is then sorted on the bits below in cache (RadixSortRange: stable)
// and keeps the last entry of each run of equal codes, and the buckets are copied together.
// Equal codes share a bucket, so the result is the one-thread sort's.
namespace {

inline uint64_t KeyOf(const BatchEntry& E) { return E.Key; }
inline uint64_t KeyOf(uint64_t K) { return K; }
inline void MakeEntry(uint64_t K, size_t I, BatchEntry& Out) { Out = BatchEntry{K, uint64_t(I)}; }
inline void MakeEntry(uint64_t K, size_t, uint64_t& Out) { Out = K; }

// For entries T: BatchEntry, or the bare codes (uint64_t).
template <typename T>
void SortParallel(const sbr_svo& S, const sbr_ivec3* Voxels, size_t Count, Vec<T>& Out, uint32_t Workers)
{
    HookAllocator<T> A(Out.get_allocator());
    const size_t Chunks = Workers;
    auto ChunkOf = [&](size_t C, size_t& B, size_t& E) {
        B = Count * C / Chunks;
        E = Count * (C + 1) / Chunks;
    };
    Out.assign(Count, T{});
    Vec<uint64_t> Or(Chunks, 0u, HookAllocator<uint64_t>(A)), And(Chunks, ~uint64_t(0), HookAllocator<uint64_t>(A));
    ParallelFor(Chunks, Workers, [&](size_t C, uint32_t) {
        size_t B, E;
        ChunkOf(C, B, E);
        uint64_t O = 0, N = ~uint64_t(0);
        auto Codes = [&](auto Short) {
            for (size_t I = B; I < E; ++I)
            {
                const uint64_t K = CodeOf<decltype(Short)::value>(Voxels[I]);
                MakeEntry(K, I, Out[I]);
                O |= K;
                N &= K;
            }
        };
        if (S.MaxDepth <= 16) Codes(std::true_type{});
        else Codes(std::false_type{});
        Or[C] = O;
        And[C] = N;
    });
    uint64_t O = 0, N = ~uint64_t(0);
    for (size_t C = 0; C < Chunks; ++C)
    {
        O |= Or[C];
        N &= And[C];
    }
    const uint64_t Varying = O & ~N;
    if (!Varying) // one voxel
    {
        Out.erase(Out.begin(), Out.end() - 1);
        return;
    }
    const uint64_t Groups = uint64_t(Count) >> 10; // buckets of about 2^10 entries
    const uint32_t Hi = HighBit64(Varying) + 1, Log = Groups >> 32 ? 31u : Groups ? HighBit32(uint32_t(Groups)) : 0u;
    const uint32_t TopBits = std::min(Hi - LowBit64(Varying), std::min(12u, std::max(3u, Log))), Low = Hi - TopBits;
    const size_t Buckets = size_t(1) << TopBits;
    const uint64_t Top = Buckets - 1;
    Vec<size_t> Hist(Chunks * Buckets, 0u, HookAllocator<size_t>(A));
    ParallelFor(Chunks, Workers, [&](size_t C, uint32_t) {
        size_t B, E, *H = &Hist[C * Buckets];
        ChunkOf(C, B, E);
        for (size_t I = B; I < E; ++I) ++H[KeyOf(Out[I]) >> Low & Top];
    });
    Vec<size_t> Start(Buckets + 1, 0u, HookAllocator<size_t>(A)); // each bucket's first entry
    size_t Sum = 0;
    for (size_t B = 0; B < Buckets; ++B)
    {
        Start[B] = Sum;
        for (size_t C = 0; C < Chunks; ++C)
        {
            const size_t K = Hist[C * Buckets + B];
            Hist[C * Buckets + B] = Sum;
            Sum += K;
        }
    }
    Start[Buckets] = Count;
    Vec<Unset<T>> TmpArr(Count, HookAllocator<Unset<T>>(A)); // unset: the scatter below writes all of it
    T* const Tmp = Elements(TmpArr);
    ParallelFor(Chunks, Workers, [&](size_t C, uint32_t) {
        size_t B, E, *H = &Hist[C * Buckets];
        ChunkOf(C, B, E);
        for (size_t I = B; I < E; ++I) Tmp[H[KeyOf(Out[I]) >> Low & Top]++] = Out[I];
    });
    // Each bucket sorted in Tmp (Out's range of it the scratch), its kept entries back into Tmp.
    const uint64_t Below = Varying & ((uint64_t(1) << Low) - 1u);
    Vec<size_t> Kept(Buckets + 1, 0u, HookAllocator<size_t>(A));
    std::vector<Vec<size_t>> Scratch(Workers, Vec<size_t>(HookAllocator<size_t>(A)));
    ParallelFor(Buckets, Workers, [&](size_t B, uint32_t W) {
        T *P = Tmp + Start[B], *Dst = P;
        const size_t K = Start[B + 1] - Start[B];
        if (K > 1 && Below)
        {
            const RadixPlan Plan = RadixPlan::Of(K, Below);
            Scratch[W].assign(Plan.HistWords(), 0u);
            P = RadixSortRange(P, Out.data() + Start[B], K, Plan, Scratch[W].data(), [](const T& X) { return KeyOf(X); });
        }
        size_t Keep = 0; // the last entry of each run of equal keys
        for (size_t I = 0; I < K; ++I)
            if (I + 1 == K || KeyOf(P[I + 1]) != KeyOf(P[I])) Dst[Keep++] = P[I];
        Kept[B] = Keep;
    });
    size_t Total = 0;
    for (size_t B = 0; B < Buckets; ++B)
    {
        const size_t K = Kept[B];
        Kept[B] = Total;
        Total += K;
    }
    Kept[Buckets] = Total;
    ParallelFor(Buckets, Workers, [&](size_t B, uint32_t) {
        std::copy(Tmp + Start[B], Tmp + Start[B] + (Kept[B + 1] - Kept[B]), Out.data() + Kept[B]);
    });
    Out.resize(Total);
}

} // namespace

void SortBatchParallel(const sbr_svo& S, const sbr_ivec3* Voxels, size_t Count, Vec<BatchEntry>& Out, uint32_t Workers)
{
    SortParallel(S, Voxels, Count, Out, Workers);
}

void SortKeysParallel(const sbr_svo& S, const sbr_ivec3* Voxels, size_t Count, Vec<uint64_t>& Out, uint32_t Workers)
{
    SortParallel(S, Voxels, Count, Out, Workers);
}

} // namespace sbr
