// The GPU copy of a streamed world (sbr_world_render_data): the resident tiles' blocks in a pool of
// storage buffers, the tile table the kernel walks, and the incremental uploads that follow the
// world's change events. Its files, one job each:
//   pool.cpp           the pool's allocators (block runs, node runs, stream runs, far pointer runs) and heaps
//   tile_uploads.cpp   the change events, the pending levels, the per-update budget (bytes, time), uploads
//   world_frame.cpp    the kernel (shaders/world_raycast.comp), the tile table, a frame
//   world_gpu_api.cpp  the C API
//
// The pool is the heaps of an sbr_render_data (src/render): the block heap, where each block's
// nodes (and rank directory words) take a run of words sized to its used slots, the channel heap
// and the meta buffer (the directory {far table word, {first word, stride} per stream, node run
// word, node room} of every pool block, then the far pointer tables). A tile's blocks take one run of directory
// entries (pool blocks), so the kernel reaches block b of a tile at the tile's first pool block
// + b and its far pointers stay the tile's own. Each block is written by render's one block
// encoding (gl::PutBlock).
#pragma once

#include "render/render_data.h"
#include "world/world.h"

#include <map>
#include <memory>
#include <set>
#include <string>
#include <unordered_map>
#include <vector>

namespace sbr {
namespace wgpu {

// Best-fit allocation of runs of units in [0, Capacity), freed runs merged with their neighbours.
class RangeAlloc
{
public:
    void Reset(uint64_t Capacity);
    bool Alloc(uint64_t N, uint64_t& Out);
    void Release(uint64_t At, uint64_t N);
    uint64_t Capacity() const { return Capacity_; }
    uint64_t Used() const { return Used_; }
    // The free runs are disjoint, merged and inside the capacity, and add up to Capacity - Used.
    bool Consistent() const;

private:
    uint64_t Capacity_ = 0, Used_ = 0;
    std::map<uint64_t, uint64_t> Free_; // start -> length
};

// One level of a tile in the pool: its run of blocks and each block's places.
struct GpuLevel
{
    int32_t Level = -1;                 // -1: none
    bool Room = false;                  // its runs got room to grow in place (an edited tile's)
    uint32_t Base = 0, Cap = 0;         // pool blocks [Base, Base + Cap)
    std::vector<gl::BlockPlace> Places; // per block: its streams (word, capacity), far table (word, capacity)
    std::vector<uint32_t> NodeWord, NodeCap; // per block: its node run (first word, room in slots)
    uint32_t MaxDepth = 0;
    uint32_t RootBlk = 0, RootSlot = 0;
    uint32_t RootAttr[2] = {0, 0};
    std::vector<uint32_t> RootValues; // every channel's value at the root cell, 4 words a channel
};

struct GpuTile
{
    TileCoord Key{0, 0, 0};
    GpuLevel Shown;              // the level the kernel draws
    GpuLevel Next;               // the level being uploaded (Level -1: none)
    bool NeedNext = false;       // the world holds a new scene for the tile: start a Next from it
    uint32_t NextSent = 0;       // blocks of Next sent so far
    std::set<uint32_t> Resend;   // blocks of Next sent already that an edit changed since
    std::set<uint32_t> Edited;   // blocks of Shown an edit changed (sent together, next update)
    bool Waiting = false;        // its Next found no room in the pool
};

struct Pool
{
    RangeAlloc Blocks;  // pool block indices (directory entries)
    std::vector<RangeAlloc> Nodes; // words of each block-heap buffer (node runs never straddle two)
    uint64_t NodeChunkWords = 0, NodeWordsMax = 0;
    RangeAlloc Records; // words of the channel heap
    RangeAlloc Far;     // far pointers of meta, after the directory
    uint64_t DirWords = 0; // the directory's words at the start of meta
};

} // namespace wgpu
} // namespace sbr

struct sbr_world_render_data
{
    std::unique_ptr<sbr_render_data> Rd; // the context, staging ring, images, small programs and the heaps
    const sbr_world* World = nullptr;
    std::shared_ptr<sbr::world::ChangeSink> Sink;
    uint64_t Budget = 8ull << 20;
    bool Fp64 = false;
    sbr::wgpu::Pool P;
    bool Reconciled = false;     // the tiles match the world's (false: at creation, after the sink overflowed)
    std::unordered_map<sbr::TileCoord, sbr::wgpu::GpuTile, sbr::world::TileHash, sbr::world::TileEq> Tiles;
    sbr_world_gpu_stats Last{};  // of the last update
    GLuint Kernels[sbr::gl::kKernelVariants] = {}; // world_raycast.comp's variants for Rd->Config
    std::vector<uint32_t> Table; // the tile table of the last frame (CPU copy)
    std::string UserShader;      // SBR_SetWorldRenderShader's source (empty: none)

    ~sbr_world_render_data();
};

namespace sbr {
namespace wgpu {

// ---- world_frame.cpp (the user shader) ----
// Compiles Source (the user's sbr_user_shade) into the world kernel's user variant, keeps it and
// drops the user variants compiled before; a source that does not compile is
// SBR_ERROR_INVALID_ARGUMENT naming its first error, and the shader in use stays. NULL: none.
sbr_result SetUserShader(sbr_world_render_data& D, const char* Function, const char* Source);

// ---- pool.cpp ----
// Splits PoolBytes (0: 7/8 of the world's memory budget; Exact: what the resident tiles take, and
// a sixteenth) between the heaps as the world's resident tiles need them and makes every buffer of
// the pool whole (nothing grows later).
sbr_result InitPool(sbr_world_render_data& D, const char* Function, uint64_t PoolBytes, bool Exact);
// Places a level of Blocks blocks for Scene (room for Cap >= Blocks blocks; Room: its runs get room
// to grow in place): false when the pool has no room (nothing is kept then).
bool PlaceLevel(sbr_world_render_data& D, const sbr_svo& Scene, uint32_t Cap, bool Room, GpuLevel& L);
// Makes block B of level L fit Blk (its records and far pointers moved to new runs when they outgrew
// theirs); false when the pool has no room.
bool FitBlock(sbr_world_render_data& D, const sbr::Block& Blk, GpuLevel& L, uint32_t B);
// Pool blocks of a level of Blocks blocks (an edited tile's run has a quarter spare, for edits that
// add blocks).
uint32_t LevelCap(uint32_t Blocks, bool Room);
// Whether the pool, emptied, holds a level of every resident tile's current scene.
bool EmptyPoolHolds(const sbr_world_render_data& D);
// Frees everything of L.
void ReleaseLevel(sbr_world_render_data& D, GpuLevel& L);
// Where gl::PutBlock writes block B of level L.
gl::BlockDest DestOf(const sbr_world_render_data& D, const GpuLevel& L, uint32_t B);
// The level's root and the root cell's attributes and channel values, from Scene.
void RefreshRoot(GpuLevel& L, const sbr_svo& Scene);
// The pool's byte counts.
void PoolStats(const sbr_world_render_data& D, sbr_world_gpu_stats& St);

// ---- tile_uploads.cpp ----
// One update: the change events, then uploads within the budget (All: no budget).
sbr_result Update(sbr_world_render_data& D, const char* Function, bool All, sbr_world_gpu_stats& St);

// ---- world_frame.cpp ----
sbr_result DrawFrame(sbr_world_render_data& D, const char* Function, const sbr_world_camera& Camera,
                     const sbr_render_options& Opt, const sbr_gpu_target& T, sbr_gpu_frame_stats& St);
// Bytes of every GPU buffer of the render data.
uint64_t GpuBytes(const sbr_world_render_data& D);

} // namespace wgpu
} // namespace sbr
