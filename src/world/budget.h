// The hard memory budget of a world: one counting allocator that every byte the world's tiles and
// builds hold goes through. An allocation that would take the total past the limit fails (the
// caller sees an ordinary allocation failure), so the world can never hold more than its budget.
#pragma once

#include "sabre/sabre.h"

#include <atomic>
#include <cstddef>
#include <cstdint>

namespace sbr {
namespace world {

class Budget
{
public:
    Budget(const sbr_allocator& Base, uint64_t Limit) : Base_(Base), Limit_(Limit) {}
    Budget(const Budget&) = delete;
    Budget& operator=(const Budget&) = delete;

    // Hooks for sbr_scene_desc.Allocator and friends (UserData is this budget).
    sbr_allocator Hooks() const;
    uint64_t Used() const { return Used_.load(std::memory_order_relaxed); }
    uint64_t Peak() const { return Peak_.load(std::memory_order_relaxed); }
    uint64_t Limit() const { return Limit_; }
    // Charges or releases bytes held outside the hooks (false: would pass the limit, not charged).
    bool Charge(uint64_t Bytes);
    void Release(uint64_t Bytes);

private:
    static void* Alloc(size_t Size, size_t Align, void* User);
    static void Free(void* Ptr, size_t Size, void* User);

    sbr_allocator Base_;
    uint64_t Limit_;
    std::atomic<uint64_t> Used_{0};
    std::atomic<uint64_t> Peak_{0};
};

} // namespace world
} // namespace sbr
