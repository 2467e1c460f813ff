// The user channels' records of a freshly packed scene (design 2.2, 2.5): the leaves' values from
// the caller (samplers or a voxel list), every interior octant by its channel's reduction over the
// records below, the root's values, then one value per (block, stream) where a stream is uniform.
#pragma once

#include "build/cell_source.h"
#include "core/scene.h"

#include <cstddef>
#include <cstdint>
#include <vector>

namespace sbr {
namespace build {

// Gives the value of user channel K (0-based among the user channels) on a leaf box: writes the
// channel's ValueBytes to Out. Returns false for a non-finite float (the fill stops and reports it).
struct LeafValues
{
    virtual ~LeafValues() = default;
    virtual bool Value(const sbr_box& Box, uint32_t K, uint8_t* Out) const = 0;
    // Whether every entry with a code in [CodeLo, CodeHi) has the same value in every user channel
    // (the voxel builds merge 8 equal leaves into a coarse leaf only then).
    virtual bool Same(uint64_t CodeLo, uint64_t CodeHi) const = 0;
};

// Fills the user streams of S (which has user channels and its record offsets), on Threads
// workers. Returns SBR_OK, or SBR_ERROR_INVALID_ARGUMENT naming Function, the channel and the box
// of the first non-finite value. Throws std::bad_alloc (and OverBudget) as allocation does.
sbr_result FillChannels(const char* Function, sbr_svo& S, const LeafValues& Leaf, uint32_t Threads);

// Fills the user streams of Dst, which is Src's tree cut at Dst's depth (the same nodes and
// occupied masks above the cut, every occupied octant at the cut a leaf: world tile levels) and
// has Src's channel table: every record, and the root's value, copied from the same octant of
// Src, so a leaf at the cut keeps Src's interior value there (the reduction of the full tree
// below, with its true voxel weights). Throws std::bad_alloc (and OverBudget) as allocation does.
void CopyChannels(sbr_svo& Dst, const sbr_svo& Src);

// Samplers of sbr_scene_desc.ChannelSamplers (Samplers null, or one per user channel; a null
// SamplerFn gives the default).
struct SampledValues final : LeafValues
{
    const sbr_svo* Scene;
    const sbr_value_sampler* Samplers;
    SampledValues(const sbr_svo* S, const sbr_value_sampler* Sm) : Scene(S), Samplers(Sm) {}
    bool Value(const sbr_box& Box, uint32_t K, uint8_t* Out) const override;
    bool Same(uint64_t, uint64_t) const override { return false; } // no entries: never asked
};

// A voxel list in code order (sbr_voxel_list_desc.ChannelValues, Values null or one array per user
// channel, null for the default): a leaf takes the value of the first entry in its box.
struct ListValues final : LeafValues
{
    const sbr_svo* Scene;
    const uint64_t* Codes;
    size_t Count;
    const void* const* Values;
    ListValues(const sbr_svo* S, const uint64_t* C, size_t N, const void* const* V) : Scene(S), Codes(C), Count(N), Values(V) {}
    bool Value(const sbr_box& Box, uint32_t K, uint8_t* Out) const override;
    bool Same(uint64_t CodeLo, uint64_t CodeHi) const override;
};

// The entries of a streamed build (CellSource with channels), kept task by task as the spans come
// (Keep, from any worker, once per task): each entry's code within its task (32 bits: a task holds
// at most 2^32 voxels, which Fits checks) and its user values. A leaf takes the value of the first
// entry in its box, as ListValues does.
struct TaskValues final : LeafValues
{
    const sbr_svo* Scene;
    const uint64_t* TaskCodes; // the source's, increasing
    size_t Tasks;
    uint32_t Bytes[kMaxChannels] = {}; // value bytes of each user channel
    uint32_t RowBytes = 0;              // of all user channels together
    struct Task
    {
        Vec<uint32_t> Local;  // code - the task's code, increasing
        Vec<uint8_t> Values;  // per entry, the user channels' values back to back (RowBytes)
        explicit Task(Memory* M) : Local(HookAllocator<uint32_t>(M)), Values(HookAllocator<uint8_t>(M)) {}
    };
    std::vector<Task> Kept;

    // S has its user channels; Src gives the task codes and the task level.
    TaskValues(sbr_svo& S, const CellSource& Src);
    static bool Fits(uint32_t MaxDepth, uint32_t TaskLevel) { return 3 * (MaxDepth - TaskLevel) <= 32; }
    // Keeps task I's span (its Values per the source's channels; null arrays give the defaults).
    // Returns false for a non-finite float (BadEntry: the span's entry).
    bool Keep(size_t I, const CellSpan& Sp, size_t& BadEntry, uint32_t& BadChannel);
    bool Value(const sbr_box& Box, uint32_t K, uint8_t* Out) const override;
    bool Same(uint64_t CodeLo, uint64_t CodeHi) const override;

private:
    // The entry at or after Code: its task and index (the task's size when past its last entry).
    void Find(uint64_t Code, size_t& T, size_t& I) const;
};

// Whether every entry of the sorted list with a code in [CodeLo, CodeHi) has the same value in
// every user channel (8 leaves merge into a coarse leaf only then).
bool SameValues(const sbr_svo& S, const uint64_t* Codes, size_t Count, const void* const* Values, uint64_t CodeLo,
                uint64_t CodeHi);

// Checks the list's values: every float finite. SBR_OK or SBR_ERROR_INVALID_ARGUMENT naming
// Function, the channel and the entry.
sbr_result CheckListValues(const char* Function, const sbr_svo& S, size_t Count, const void* const* Values);

} // namespace build
} // namespace sbr
