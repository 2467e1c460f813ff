// Scene construction from sorted cells (voxels or coarse leaves), whole or streamed task by task:
// the entry points that the voxel-list API, mesh import and file loaders share.
#pragma once

#include "core/scene.h"

#include <functional>

namespace sbr {

// SBR_CreateSceneFromVoxels with optional coarse cells (not inside a Guard: the caller's).
// Levels null: Desc lists voxels. Otherwise Levels[i] is the level (min(MaxDepth, 4)..MaxDepth) of
// entry i's cell, whose Morton code is that of its first voxel; the cells are sorted and
// disjoint (Desc->Sorted must be set) and each stands for all its voxels, with entry i's
// attributes (a coarse leaf; uniform siblings merge further up).
// Shared: the budget of a larger build this one is part of (an import), which then reports the
// OverBudget this throws; null: the budget of Desc->MaxMemoryBytes, reported here.
sbr_result CreateSceneFromCells(const char* Function, const sbr_voxel_list_desc* Desc, const uint8_t* Levels,
                                sbr_svo** OutScene, Budget* Shared = nullptr);

// The same, streamed: the entries come task by task (boxes at TaskLevel >= 1, TaskCodes[i] = the
// Morton code of task i's first voxel, increasing), each produced by Produce(i, Worker, Span) on
// one of Desc->Threads workers into storage that stays valid until that worker's next call; a
// span holds task i's entries, sorted (possibly none; one cell at TaskLevel: the whole box).
// Desc gives the scene (depth, transform, allocator, Threads) and Progress (the tasks take the
// fraction to 0.9); its Codes, Count, Colours and Normals are not read (the source's
// Colours/Normals say which attributes the spans carry). Its Channels (ChannelCount of them) are
// the scene's user channels; a span's Values then holds one array per channel (null: the
// channel's default for every entry) of Count packed values, and the build keeps them until the
// user records are filled (TaskValues), so each task may hold at most 2^32 voxels.
// Exceptions from Produce propagate (after the workers stop).
struct CellSpan
{
    const uint64_t* Codes;
    const uint32_t* Colours;
    const uint32_t* Normals;
    const uint8_t* Levels;
    size_t Count;
    const void* const* Values; // per user channel (see above); null: every channel's default
};
struct CellSource
{
    size_t Tasks = 0;
    uint32_t TaskLevel = 0;
    const uint64_t* TaskCodes = nullptr;
    bool Colours = false, Normals = false;
    const sbr_channel_desc* Channels = nullptr; // the user channels (ChannelCount)
    uint32_t ChannelCount = 0;
    std::function<void(size_t Task, uint32_t Worker, CellSpan& Out)> Produce;
};
// Shared: the budget the scene counts against (the caller reports an OverBudget), or null: none.
sbr_result CreateSceneFromCellSource(const char* Function, const sbr_voxel_list_desc* Desc, const CellSource& Src,
                                     sbr_svo** OutScene, Budget* Shared = nullptr);

} // namespace sbr
