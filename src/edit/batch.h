// Batch edits (private to src/edit): the checked, sorted entries of a batch call (batch.cpp).
#pragma once

#include "edit/edit.h"

namespace sbr {

// One entry of a batch: the voxel's Morton code and its index in the caller's array.
struct BatchEntry
{
    uint64_t Key;
    uint64_t Index;
};

// Checks a batch call's arguments before anything changes: the options, a NULL array with a
// nonzero Count, every entry (outside the scene, a normal that is not finite); the message names
// the first bad entry. Under SkipOutOfRange the entries outside the scene are counted (Skipped).
sbr_result CheckBatch(const char* Fn, const sbr_svo& S, const sbr_ivec3* Voxels, size_t Count, const sbr_voxel_values* Values,
                      const sbr_batch_options* Options, uint64_t& Skipped);
// The checked entries inside the scene, sorted by Morton code, one per voxel: the last entry the
// array gives for it (array order, as the single-voxel calls would leave it). May throw.
void SortBatch(const sbr_svo& S, const sbr_ivec3* Voxels, size_t Count, Vec<BatchEntry>& Out);

} // namespace sbr
