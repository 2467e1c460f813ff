// The scene's allocator: every byte a scene owns goes through the user's sbr_allocator hooks.
#pragma once

#include "sabre/sabre.h"

#include <cstddef>
#include <cstdint>
#include <new>
#include <vector>

namespace sbr {

// The scene's allocator hooks (malloc/free when the user gave none). Throws std::bad_alloc.
struct Memory
{
    sbr_allocator Hooks{};
    void* Allocate(size_t Size, size_t Align = alignof(std::max_align_t));
    void Release(void* Ptr, size_t Size) noexcept;
};

// std::allocator that routes through a Memory (stateful; containers keep a pointer to it).
template <typename T>
struct HookAllocator
{
    using value_type = T;
    Memory* Mem = nullptr;
    HookAllocator() = default;
    explicit HookAllocator(Memory* M) : Mem(M) {}
    template <typename U>
    HookAllocator(const HookAllocator<U>& O) : Mem(O.Mem) {}
    T* allocate(size_t N)
    {
        if (N > SIZE_MAX / sizeof(T)) throw std::bad_alloc();
        return static_cast<T*>(Mem->Allocate(N * sizeof(T), alignof(T)));
    }
    void deallocate(T* P, size_t N) noexcept { Mem->Release(P, N * sizeof(T)); }
    template <typename U>
    bool operator==(const HookAllocator<U>& O) const { return Mem == O.Mem; }
    template <typename U>
    bool operator!=(const HookAllocator<U>& O) const { return Mem != O.Mem; }
};

template <typename T>
using Vec = std::vector<T, HookAllocator<T>>;

} // namespace sbr
