// Allocation through the user's hooks (malloc/free by default), and the byte budget of a build.
#include "core/error.h"
#include "core/scene.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#if defined(__linux__)
#include <sys/mman.h>
#include <unistd.h>
#endif

namespace sbr {

namespace {
constexpr size_t kHugePage = size_t(2) << 20;
constexpr size_t kHugeThreshold = size_t(1) << 20;
} // namespace

void* Memory::Allocate(size_t Size, size_t Align)
{
    if (Size == 0) Size = 1;
    if (Limit)
    {
        // Count first, so that threads allocating together cannot all pass the check.
        const int64_t Now = Limit->Held.fetch_add(int64_t(Size), std::memory_order_relaxed) + int64_t(Size);
        if (Limit->Limit && uint64_t(std::max<int64_t>(Now, 0)) > Limit->Limit)
        {
            Limit->Held.fetch_sub(int64_t(Size), std::memory_order_relaxed);
            OverBudget E;
            E.Limit = Limit->Limit;
            E.Held = uint64_t(std::max<int64_t>(Now - int64_t(Size), 0));
            E.Asked = double(Size);
            E.MachineDefault = Limit->MachineDefault;
            throw E;
        }
    }
    void* P = nullptr;
    if (Hooks.Alloc)
    {
        P = Hooks.Alloc(Size, Align, Hooks.UserData);
    }
#if defined(__linux__)
    else if (Size >= kHugeThreshold)
    {
        // Large arrays (node blocks, build streams): 2 MiB aligned and marked for transparent
        // huge pages, which saves most page faults when they are first written.
        size_t Rounded = (Size + kHugePage - 1) / kHugePage * kHugePage;
        P = std::aligned_alloc(kHugePage, Rounded);
        if (P) madvise(P, Rounded, MADV_HUGEPAGE);
    }
#endif
    else if (Align <= alignof(std::max_align_t))
    {
        P = std::malloc(Size);
    }
    else
    {
        size_t Rounded = (Size + Align - 1) / Align * Align;
        P = std::aligned_alloc(Align, Rounded);
    }
    if (!P)
    {
        if (Limit) Limit->Held.fetch_sub(int64_t(Size), std::memory_order_relaxed);
        throw std::bad_alloc();
    }
    return P;
}

void Memory::Release(void* Ptr, size_t Size) noexcept
{
    if (!Ptr) return;
    if (Limit) Limit->Held.fetch_sub(int64_t(Size), std::memory_order_relaxed);
    if (Hooks.Free)
        Hooks.Free(Ptr, Size, Hooks.UserData);
    else
        std::free(Ptr);
}

Budget::Budget(uint64_t MaxMemoryBytes)
    : Limit(MaxMemoryBytes ? MaxMemoryBytes : AvailableMemoryBytes()), MachineDefault(MaxMemoryBytes == 0)
{
}

uint64_t AvailableMemoryBytes()
{
    uint64_t Avail = 0;
#if defined(__linux__)
    if (FILE* F = std::fopen("/proc/meminfo", "r"))
    {
        char Line[256];
        unsigned long long Kb = 0;
        while (std::fgets(Line, sizeof Line, F))
            if (std::sscanf(Line, "MemAvailable: %llu kB", &Kb) == 1)
            {
                Avail = uint64_t(Kb) * 1024;
                break;
            }
        std::fclose(F);
    }
    if (!Avail)
    {
        const long Pages = ::sysconf(_SC_AVPHYS_PAGES), Page = ::sysconf(_SC_PAGESIZE);
        if (Pages > 0 && Page > 0) Avail = uint64_t(Pages) * uint64_t(Page);
    }
    // A container's cgroup (v2) limit: what is left below it.
    unsigned long long Max = 0, Cur = 0;
    FILE* M = std::fopen("/sys/fs/cgroup/memory.max", "r");
    FILE* C = std::fopen("/sys/fs/cgroup/memory.current", "r");
    if (M && C && std::fscanf(M, "%llu", &Max) == 1 && std::fscanf(C, "%llu", &Cur) == 1 && Max > Cur)
        Avail = Avail ? std::min<uint64_t>(Avail, Max - Cur) : Max - Cur;
    if (M) std::fclose(M);
    if (C) std::fclose(C);
#endif
    return Avail;
}

void CheckEstimate(const Budget& B, double Bytes, bool Exact)
{
    if (!B.Limit || !(Bytes > double(B.Limit))) return;
    OverBudget E;
    E.Limit = B.Limit;
    E.Asked = Bytes;
    E.Estimate = true;
    E.Exact = Exact;
    E.MachineDefault = B.MachineDefault;
    throw E;
}

namespace {
// Bytes as MiB, GiB or TiB, one decimal.
void Size(char* Out, size_t N, double Bytes)
{
    const double MiB = 1024.0 * 1024.0;
    if (Bytes < 1024 * MiB) std::snprintf(Out, N, "%.1f MiB", Bytes / MiB);
    else if (Bytes < 1024.0 * 1024 * MiB) std::snprintf(Out, N, "%.1f GiB", Bytes / (1024 * MiB));
    else std::snprintf(Out, N, "%.1f TiB", Bytes / (1024 * 1024 * MiB));
}
} // namespace

sbr_result BudgetFail(const char* Function, const OverBudget& E, const char* Field, const char* What, const char* Smaller)
{
    char Limit[32], Amount[32];
    Size(Limit, sizeof Limit, double(E.Limit));
    char Source[160];
    if (E.MachineDefault)
        std::snprintf(Source, sizeof Source, "the machine's available memory; %s sets another", Field);
    else
        std::snprintf(Source, sizeof Source, "%s", Field);
    if (E.Estimate)
    {
        Size(Amount, sizeof Amount, std::min(E.Asked, 1.8e19));
        return Fail(SBR_ERROR_OUT_OF_MEMORY, "%s: %s needs %s%s%s, more than the memory budget of %s (%s); nothing was built: %s, or raise the budget",
                    Function, What, E.Exact ? "" : "at least about ", Amount, E.Exact ? "" : " (an estimate)", Limit,
                    Source, Smaller);
    }
    Size(Amount, sizeof Amount, double(E.Held));
    return Fail(SBR_ERROR_OUT_OF_MEMORY,
                "%s: building %s went past the memory budget of %s (%s) while holding %s; everything it held is "
                "freed: %s, or raise the budget",
                Function, What, Limit, Source, Amount, Smaller);
}

} // namespace sbr
