// The scene's allocator: every byte a scene owns goes through the user's sbr_allocator hooks, and
// while a build runs, through its byte budget.
#pragma once

#include "sabre/sabre.h"

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <new>
#include <vector>

namespace sbr {

// The byte budget of one build (the MaxMemoryBytes fields of sbr_scene_desc, sbr_voxel_list_desc,
// sbr_import_options and sbr_load_options). Every Memory that points to it counts the bytes it hands
// out and takes back in Held, and refuses (OverBudget) an allocation that would take Held past
// Limit. The Memory objects of one build share it (the scene's, an importer's voxel lists), so it
// bounds what the build holds in all.
struct Budget
{
    uint64_t Limit = 0;          // bytes (0: no limit, when the available memory is unknown)
    bool MachineDefault = false; // the field was 0: Limit is the machine's available memory
    std::atomic<int64_t> Held{0};
    explicit Budget(uint64_t MaxMemoryBytes);
    Budget(const Budget&) = delete;
    Budget& operator=(const Budget&) = delete;
};

// What Memory::Allocate throws over a budget, and what an estimate made before the work throws
// (Estimate set). A std::bad_alloc, so that every path that undoes work on a failed allocation
// undoes this one too; the entry point that owns the budget reports it (BudgetFail).
struct OverBudget : std::bad_alloc
{
    uint64_t Limit = 0;  // the budget
    uint64_t Held = 0;   // bytes held when it was crossed (0 for an estimate)
    double Asked = 0;    // the allocation refused, or the estimate
    bool Estimate = false, Exact = false, MachineDefault = false;
    const char* what() const noexcept override { return "over the memory budget"; }
};

// The machine's available memory in bytes (MemAvailable, and at most what a cgroup limit leaves),
// or 0 when it is unknown.
uint64_t AvailableMemoryBytes();

// Throws OverBudget when Bytes, an estimate of what the work will hold made before it starts
// (Exact: the size itself, as a file header gives it), exceed the budget.
void CheckEstimate(const Budget& B, double Bytes, bool Exact = false);

// The failure of Function over the budget (SBR_ERROR_OUT_OF_MEMORY): the budget and where it comes
// from (Field, or the machine's available memory), What it was building (e.g. "a depth-12 scene")
// and Smaller (how to go smaller, e.g. "use a smaller MaxDepth").
sbr_result BudgetFail(const char* Function, const OverBudget& E, const char* Field, const char* What,
                      const char* Smaller);

// The scene's allocator hooks (malloc/free when the user gave none), counted against Limit when
// one is set. Throws std::bad_alloc (OverBudget over the budget).
struct Memory
{
    sbr_allocator Hooks{};
    Budget* Limit = nullptr; // the build's budget while it runs (null: none)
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
