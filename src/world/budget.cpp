// The world's counting allocator (budget.h).
#include "world/budget.h"

#include <cstdlib>

namespace sbr {
namespace world {

sbr_allocator Budget::Hooks() const
{
    return sbr_allocator{&Budget::Alloc, &Budget::Free, const_cast<Budget*>(this)};
}

bool Budget::Charge(uint64_t Bytes)
{
    uint64_t Cur = Used_.load(std::memory_order_relaxed);
    do
    {
        if (Cur + Bytes > Limit_ || Cur + Bytes < Cur) return false;
    } while (!Used_.compare_exchange_weak(Cur, Cur + Bytes, std::memory_order_relaxed));
    uint64_t New = Cur + Bytes, P = Peak_.load(std::memory_order_relaxed);
    while (New > P && !Peak_.compare_exchange_weak(P, New, std::memory_order_relaxed)) {}
    return true;
}

void Budget::Release(uint64_t Bytes) { Used_.fetch_sub(Bytes, std::memory_order_relaxed); }

void* Budget::Alloc(size_t Size, size_t Align, void* User)
{
    Budget* B = static_cast<Budget*>(User);
    if (!B->Charge(Size)) return nullptr;
    void* P = nullptr;
    if (B->Base_.Alloc) P = B->Base_.Alloc(Size, Align, B->Base_.UserData);
    else if (Align <= alignof(std::max_align_t)) P = std::malloc(Size);
    else P = std::aligned_alloc(Align, (Size + Align - 1) / Align * Align);
    if (!P) B->Release(Size);
    return P;
}

void Budget::Free(void* Ptr, size_t Size, void* User)
{
    Budget* B = static_cast<Budget*>(User);
    if (!Ptr) return;
    if (Size == 0) Size = 1; // the scene allocator asks for one byte where a caller asked for none
    if (B->Base_.Free) B->Base_.Free(Ptr, Size, B->Base_.UserData);
    else std::free(Ptr);
    B->Release(Size);
}

} // namespace world
} // namespace sbr
