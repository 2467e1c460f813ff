// Batch edits (private to src/edit): the checked, sorted entries of a batch call (batch.cpp) and
// the walk that applies a batch to a scene without attributes (batch_walk.h).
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
// The channel arrays of Values (sbr_voxel_values.Channels; CheckBatch calls it): at most the
// scene's channels, none of them a built-in, finite floats (a Fail naming Fn and the entry).
sbr_result CheckChannels(const char* Fn, const sbr_svo& S, size_t Count, const sbr_voxel_values* Values);
// The checked entries inside the scene, sorted by Morton code, one per voxel: the last entry the
// array gives for it (array order, as the single-voxel calls would leave it). May throw.
void SortBatch(const sbr_svo& S, const sbr_ivec3* Voxels, size_t Count, Vec<BatchEntry>& Out);
// The distinct Morton codes of the checked entries inside the scene, sorted (the scenes without
// attributes: which entry of a voxel comes last changes nothing there). May throw.
void SortKeys(const sbr_svo& S, const sbr_ivec3* Voxels, size_t Count, Vec<uint64_t>& Out);
// SortBatch and SortKeys on Workers threads, when no entry lies outside the scene (may throw).
void SortBatchParallel(const sbr_svo& S, const sbr_ivec3* Voxels, size_t Count, Vec<BatchEntry>& Out, uint32_t Workers);
void SortKeysParallel(const sbr_svo& S, const sbr_ivec3* Voxels, size_t Count, Vec<uint64_t>& Out, uint32_t Workers);

struct Transaction;
// Scenes without attributes: inserts (deletes) the voxels of the sorted, distinct Morton codes
// Keys[0, N) in transaction T, in one walk of the tree; returns the voxels that were empty
// (occupied). May throw (T rolls back).
//
// A delete with Drop queues what it orphans for the free lists only until that storage takes the
// scene's waste over the automatic compaction's limit; from then on it drops it, and ends with
// the compaction, inside T (the compaction needs no free lists). Where the compaction finds no
// memory it throws CompactFailed: T rolls back, and the caller walks again without Drop (the
// runs then join the free lists, as the compaction's own fallback does).
//
// Before the walk is halfway through the codes, a decision to drop (the projection of what it
// orphans) throws RepackInstead instead: T rolls back, and the caller makes the scene the delete
// and the compaction would leave in one re-pack of the tree (CompactWithout, edit.h).
uint64_t BatchInsertGeometry(Transaction& T, const uint64_t* Keys, size_t N);
uint64_t BatchDeleteGeometry(Transaction& T, const uint64_t* Keys, size_t N, bool Drop);
// Whether the delete of the sorted, distinct codes Keys[0, N) (a large batch, in a scene without
// records) is sure to end with the automatic compaction, before any walk: the chains a sample of
// the codes frees (about 1,024 of them, at least 256 and one in 64 at most, each descended from
// the root), projected on the batch, are 5% over what the limit lets it queue (a bound from
// below: the walk also frees the arrays of the nodes it empties). Such a delete re-packs without
// the batch at once (CompactWithout).
bool DeleteCompacts(sbr_svo& S, const uint64_t* Keys, size_t N);
struct CompactFailed
{
};
struct RepackInstead
{
};

// The workers of a parallel batch walk, made by the caller before the transaction and kept until
// it ends (the transaction undoes their logs and returns their frees): their edit states, the
// block claims they share (allocator.h), and the level the work splits at (the nodes above it
// are edited on the calling thread, each subtree below by one worker).
class BlockClaims;
struct BatchWorkers
{
    EditState* const* States;
    size_t Count;
    BlockClaims* Claims;
    uint32_t Split;
};
// BatchInsertGeometry (Insert) or BatchDeleteGeometry with the subtrees below level P.Split on
// P.Count workers: the same voxels, the same validity; the storage layout depends on which
// worker took which block. Throws Transaction::BlocksFull when the workers need more blocks than
// the scene's list had room for (the caller rolls back and walks on one thread).
// Drop as for BatchDeleteGeometry (a delete's workers each drop past their share of the limit).
uint64_t BatchGeometryParallel(Transaction& T, BatchWorkers& P, bool Insert, const uint64_t* Keys, size_t N, bool Drop);

} // namespace sbr
