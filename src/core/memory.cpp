// Allocation through the user's hooks (malloc/free by default).
#include "core/scene.h"

#include <cstdlib>
#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace sbr {

namespace {
constexpr size_t kHugePage = size_t(2) << 20;
constexpr size_t kHugeThreshold = size_t(1) << 20;
} // namespace

void* Memory::Allocate(size_t Size, size_t Align)
{
    if (Size == 0) Size = 1;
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
    if (!P) throw std::bad_alloc();
    return P;
}

void Memory::Release(void* Ptr, size_t Size) noexcept
{
    if (!Ptr) return;
    if (Hooks.Free)
        Hooks.Free(Ptr, Size, Hooks.UserData);
    else
        std::free(Ptr);
}

} // namespace sbr
