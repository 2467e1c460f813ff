// The user channels' records of a freshly packed scene (design 2.2, 2.5): the leaves' values from
// the caller (samplers or a voxel list), every interior octant by its channel's reduction over the
// records below, the root's values, then one value per (block, stream) where a stream is uniform.
#pragma once

#include "core/scene.h"

#include <cstddef>
#include <cstdint>

namespace sbr {
namespace build {

// Gives the value of user channel K (0-based among the user channels) on a leaf box: writes the
// channel's ValueBytes to Out. Returns false for a non-finite float (the fill stops and reports it).
struct LeafValues
{
    virtual ~LeafValues() = default;
    virtual bool Value(const sbr_box& Box, uint32_t K, uint8_t* Out) const = 0;
};

// Fills the user streams of S (which has user channels and its record offsets), on Threads
// workers. Returns SBR_OK, or SBR_ERROR_INVALID_ARGUMENT naming Function, the channel and the box
// of the first non-finite value. Throws std::bad_alloc (and OverBudget) as allocation does.
sbr_result FillChannels(const char* Function, sbr_svo& S, const LeafValues& Leaf, uint32_t Threads);

// Samplers of sbr_scene_desc.ChannelSamplers (Samplers null, or one per user channel; a null
// SamplerFn gives the default).
struct SampledValues final : LeafValues
{
    const sbr_svo* Scene;
    const sbr_value_sampler* Samplers;
    SampledValues(const sbr_svo* S, const sbr_value_sampler* Sm) : Scene(S), Samplers(Sm) {}
    bool Value(const sbr_box& Box, uint32_t K, uint8_t* Out) const override;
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
