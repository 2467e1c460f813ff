// The GPU renderer's state (sbr_render_data) and the functions its files share. The renderer is
// OpenGL 4.5 compute shaders (Laine & Karras, "Efficient Sparse Voxel Octrees", I3D 2010): the
// scene's blocks live in shader storage buffers and one kernel invocation per pixel runs
// src/trace/traverse.h over them. Its files, one job each:
//   render_gl.cpp         the C API (create, update, draw, info, destroy, one-shot render)
//   render_context.cpp    the context: limits, debug output, GL error checks, the programs
//   render_residency.cpp  the scene in GPU buffers: layout, growth, the staging ring, uploads of
//                         whole blocks or of an edit's changed ranges
//   render_frame.cpp      a frame: beam pass, ray casting, depth grey levels, present, read back
//
// GPU layout (shaders/svo_gpu.glsl reads it):
//   block heap   per block SVO_ENTRIES_PER_BLOCK node words, then (with records)
//                SVO_ENTRIES_PER_BLOCK / 8 rank directory words (the CPU's GroupBase: the first
//                record of each group of 8 slots), at block index x block words, split over up to
//                kMaxChunks buffers of whole blocks, each within the storage buffer limit
//   channel heap every stream of every block (stream 0: the built-in colour and normal records of
//                1 or 2 words; then one stream per user channel, its values packed at the
//                channel's value size, or one value where the block's stream is uniform), each at
//                a word-aligned place, split over up to kMaxChunks buffers of 2^k words
//   palette      a uniform buffer of 256 entries of three vec4 (palette shading, user shaders):
//                {Albedo, Roughness}, {Emission, Metalness}, {User, 0, 0, 0} (the CPU's floats)
//   meta         per block DirWords words (the directory): {far table word, then per stream
//                {first word, stride in bytes, 0 when uniform}}, then the far pointer tables
// A value lookup is constant time: record = the group's directory word + the records of the
// group's nodes before the node (from their 8 node words) + the octant's rank; its bytes are at
// byte record x stride of its stream's place (sbr_heap_read). The GPU copy costs the streams plus
// 4 bytes per 8 nodes, whatever the number of channels, and the bindings stay fixed.
// A world's pool (src/world_gpu) holds the same encoding (PutBlock) with node runs: a block's nodes
// and rank directory words at a run of the block heap of its own, its entry two words longer
// ({run's first word, room}), a tile's blocks at consecutive entries (SBR_NODE_RUNS).
#pragma once

#include "core/scene.h"
#include "render/egl_context.h"
#include "render/gl_api.h"
#include "render/shaders.h"

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

namespace sbr {
namespace gl {

// Buffers of each heap (the kernels' switch over bindings has this many cases).
constexpr uint32_t kMaxChunks = 8;
// Slots of the staging ring.
constexpr uint32_t kRingSlots = 4;

using Clock = std::chrono::steady_clock;
inline double MsSince(Clock::time_point T0) { return std::chrono::duration<double, std::milli>(Clock::now() - T0).count(); }

struct GpuBuffer
{
    GLuint Id = 0;
    uint64_t Bytes = 0; // capacity
};

// Where one stream of a block sits in the channel heap, with room to grow in place.
struct StreamPlace
{
    uint32_t BaseWord = 0, CapWords = 0; // the stride the directory gives is the block's (0: uniform)
    bool Uniform = false;                // what the directory entry says (one value, stride 0)
};
// One changed range of a block, from either change list: sbr_block_change (Bytes: the record
// range is stream 0's bytes, and the user streams are sent whole, once per update) or
// sbr_block_range (the record range is record indices, sent of the streams of ChannelMask's
// channels).
struct ChangeRange
{
    uint32_t Block = 0, NodeBegin = 0, NodeEnd = 0, FarBegin = 0, FarEnd = 0;
    uint32_t RecordBegin = 0, RecordEnd = 0, ChannelMask = 0;
    bool Bytes = false;
};
// Where a block's tables sit in their heaps, with room to grow in place.
struct BlockPlace
{
    std::vector<StreamPlace> Streams;  // stream 0 (colour and normal), then one per user channel
    uint32_t FarBase = 0, FarCap = 0; // far table: first word in meta, capacity in far pointers
};

} // namespace gl
} // namespace sbr

struct sbr_render_data
{
    using GpuBuffer = sbr::gl::GpuBuffer;

    const sbr::gl::Api* G = nullptr;
    sbr::gl::EglContext Egl; // headless only
    bool Debug = false;
    std::vector<std::string> DebugErrors;
    uint64_t GLErrors = 0;
    std::string Renderer, Version, Platform;
    uint64_t MaxSsbo = 0, Limit = 0;
    GLint MaxComputeBlocks = 0;
    bool TimeElapsedCoversCompute = true; // learnt from the first frame

    // Scene parameters.
    uint32_t MaxDepth = 0;
    double VoxelSize = 1;
    sbr_dvec3 Origin{0, 0, 0};
    sbr::NodeRef Root{0, 0};
    uint32_t RootAttr[2] = {0, 0};
    bool HasColour = false, HasNormal = false;
    uint32_t AttrStride = 0;
    bool HasRecords = false;           // built-in attributes or user channels: a rank directory
    sbr::gl::ChannelLayout Layout;     // every channel's stream and place in its record
    uint32_t Streams = 1;              // stream 0 plus one per user channel
    std::vector<uint32_t> StreamStride; // bytes per record of each stream
    uint32_t RootValues[sbr::kMaxChannels][4] = {}; // each channel's value at the root cell

    sbr::gl::KernelConfig Config;
    GLuint Raycast = 0; // the default variant (full shading, beam), compiled with the configuration
    GLuint Variants[sbr::gl::kKernelVariants] = {}; // raycast.comp's variants, compiled on first use (Variants[Key])
    GLuint Beam = 0, DepthGrey = 0, Present = 0;
    bool BeamOn = true;                 // the beam pre-pass (Options.NoBeam = 0)
    std::string UserShader;             // SBR_SetRenderShader's source (empty: none)
    GLuint Vao = 0;
    GLuint ColourTex = 0, DepthTex = 0, CellTex = 0, NoCellTex = 0;
    uint32_t TexW = 0, TexH = 0, CellW = 0, CellH = 0;
    // Timestamp before, time elapsed, timestamp after, timestamps after the beam pass and after
    // the ray-casting pass.
    GLuint Queries[5] = {0, 0, 0, 0, 0};
    GpuBuffer Stats;                    // depth_grey.comp's depth range; also bound to unused bindings
    GpuBuffer Tiles;                    // the beam pass's tile list (beam.comp): group counts, entries
    // The material palette as the kernel reads it (a std140 uniform buffer, binding 0), and the
    // entries it holds, to send it only when an entry changed.
    GpuBuffer Palette;
    std::vector<sbr_palette_entry> PaletteCopy;

    std::vector<GpuBuffer> BlockChunks; // capacity in whole blocks
    std::vector<GpuBuffer> RecChunks;   // capacity in words (a power of two)
    GpuBuffer Meta;
    uint32_t BlockCount = 0;            // blocks uploaded
    uint64_t RecUsed = 0;               // words allocated in the channel heap
    uint32_t MetaDirCap = 0;            // blocks the meta directory has room for
    uint64_t MetaUsed = 0;              // words used in meta
    std::vector<sbr::gl::BlockPlace> Places;
    uint64_t RawRecordBytes = 0, BaseBytes = 0; // BaseBytes: the rank directory words

    // The staging ring (render_residency.cpp).
    GLuint Ring = 0;
    uint8_t* RingMap = nullptr;
    uint64_t SlotBytes = 0;
    uint32_t Slot = 0;          // the slot being filled
    uint64_t SlotUsed = 0;      // bytes written into it
    GLsync Fences[sbr::gl::kRingSlots] = {};

    ~sbr_render_data();
};

namespace sbr {
namespace gl {

// ---- render_context.cpp ----

// SBR_OK, or a failure naming the GL errors raised since the last check (glGetError and the
// KHR_debug messages).
sbr_result CheckGl(sbr_render_data& Rd, const char* Function, const char* What);
// Compiles and links a program from its stages; Explain: the log names the kernel's source strings.
sbr_result CompileProgram(sbr_render_data& Rd, const char* Function, const char* Name,
                          const std::vector<std::pair<GLenum, std::string>>& Stages, bool Explain, GLuint& Out);
// (Re)builds the kernel and the beam pass when the configuration changed (Recompiled = 1).
sbr_result EnsureKernel(sbr_render_data& Rd, const char* Function, bool Fp64, uint32_t& Recompiled);
// The ray-casting program of variant V (compiled on first use).
sbr_result VariantProgram(sbr_render_data& Rd, const char* Function, const KernelVariant& V, GLuint& Out);
// Whether the kernels run in double for these options and this depth.
bool WantDouble(const sbr_render_data_options& O, uint32_t MaxDepth);
// Checks the context and reads the limits.
sbr_result InitContext(sbr_render_data& Rd, const char* Function, const sbr_render_data_options& O);
// The small programs, queries, frame buffers and the staging ring.
sbr_result CreateObjects(sbr_render_data& Rd, const char* Function, uint64_t StagingBytes);

// ---- render_residency.cpp ----

// floor(log2(V)), V > 0.
uint32_t Log2Floor(uint64_t V);
// Words of one block in the block heap.
uint32_t BlockWords(const sbr_render_data& Rd);
// Words of one block's entry in the meta directory: the far table's first word, then a
// {first word, stride} pair per stream, then with Runs (the world pool) {node run word, room}.
uint32_t DirWords(const sbr_render_data& Rd, bool Runs = false);
// The channel layout of S as the kernel reads it.
ChannelLayout ChannelLayoutOf(const sbr_svo& S);
// The layout of scenes with channel table T (its built-ins colour and normal as the flags say).
ChannelLayout ChannelLayoutOf(const sbr::ChannelTable& T, bool HasColour, bool HasNormal);
// A failed compile's message reduced to the user's first error: "user shader line N: ..." where
// the driver's log names the user's source string (kUserShaderString) as "S:N(C): ..." (Mesa) or
// "ERROR: S:N: ..."; else the whole message (SBR_SetRenderShader, SBR_SetWorldRenderShader).
std::string UserShaderError(const std::string& Msg);
// Sends the palette P (SBR_PALETTE_SIZE entries) to the palette buffer (palette shading and user
// shaders read it) when an entry differs from what the GPU holds (std140: three vec4 an entry);
// adds the bytes sent to Bytes.
sbr_result UploadPalette(sbr_render_data& Rd, const char* Function, const sbr_palette_entry* P, uint64_t& Bytes);
// Ensures buffer B holds at least Need bytes (capacity a power of two, at most Max): a new buffer,
// the first Keep bytes copied on the GPU. Grown counts reallocations of an existing buffer.
sbr_result Reserve(sbr_render_data& Rd, const char* Function, GpuBuffer& B, uint64_t Need, uint64_t Max, uint64_t Keep,
                   uint32_t& Grown);
void CopySceneParams(sbr_render_data& Rd, const sbr_svo& S);
// Uploads the listed blocks (all with Blocks and Changes null, laid out afresh): whole, or with
// Changes only their changed ranges.
sbr_result Upload(sbr_render_data& Rd, const char* Function, const sbr_svo& S, const uint32_t* Blocks,
                  const ChangeRange* Changes, size_t Count, sbr_gpu_update_stats& St);
// The staging ring of StagingBytes (0: a default), in kRingSlots slots.
sbr_result CreateStagingRing(sbr_render_data& Rd, const char* Function, uint64_t StagingBytes);
// Waits until the GPU has copied every upload out of the staging ring and finished any growth.
sbr_result WaitForUploads(sbr_render_data& Rd, const char* Function);
// Where PutBlock writes a block's nodes and directory entry: its node words at byte NodeByte of
// Chunk (a block-heap buffer), its rank directory words at DirectoryByte, its directory entry at
// meta word DirWord: {FarBase, then per stream {first word, stride}}, then with Runs (the world
// pool, whose blocks take runs of words) {NodeWord, NodeCap}: the run's first word in the block
// heap and the slots it has room for, a multiple of 8 (the rank directory words follow the nodes
// at NodeWord + NodeCap).
struct BlockDest
{
    const GpuBuffer* Chunk = nullptr;
    uint64_t NodeByte = 0, DirectoryByte = 0, DirWord = 0;
    bool Runs = false;
    uint32_t NodeWord = 0, NodeCap = 0;
};
// The GPU form of one block (the one encoding of a block, shared with the world's tile pool):
// its node words and, with records, its rank directory words, every stream at its place
// Pl.Streams in the channel heap, its far pointer table at meta word Pl.FarBase and its directory
// entry, at Dest, written through the staging ring (the heaps must already hold those places).
// Bytes and FenceWaits add up.
sbr_result PutBlock(sbr_render_data& Rd, const char* Function, const sbr::Block& Blk, const BlockDest& Dest,
                    const BlockPlace& Pl, uint64_t& Bytes, uint32_t& FenceWaits);
// Ends the staging slot being filled (a fence after its copies), so its copies are submitted.
void FlushStaging(sbr_render_data& Rd);

// ---- render_frame.cpp ----

// Sets Program's uRootValues (every channel's value at the root cell), where it reads them.
void SetRootValues(const sbr_render_data& Rd, GLuint Program);
// Binds the heaps (block heap, meta, channel heap, the tiles: the beam pass's list, which the world
// kernel uses as its tile table) at the configuration's bindings, a missing buffer the small stats
// buffer, and the palette where there is one: the one binding of a scene's or a world's kernel.
void BindScene(const sbr_render_data& Rd);
// One frame of View into the target (SBR_DrawRenderData after its argument checks).
sbr_result Draw(sbr_render_data& Rd, const char* Function, const sbr_view_data* View, const sbr_render_options& Opt,
                const sbr_gpu_target& T, sbr_gpu_frame_stats& St);

// The parts of a frame the world renderer (src/world_gpu) shares: the checks of the view and
// options; the frame images at W x H (and the hit-cell image when Cells); the bindings; the timer
// queries around a compute dispatch of Kernel (then depth shading's grey levels when DepthMode);
// and the end of a frame (presentation and read back as T asks).
sbr_result CheckView(const char* Function, const sbr_view_data* View, const sbr_render_options& Opt);
sbr_result EnsureFrameImages(sbr_render_data& Rd, const char* Function, uint32_t W, uint32_t H, bool Cells);
// Depth shading's uniforms (and the depth range reset when DepthMode) and the frame images'
// bindings (units 0 colour, 1 depth, 2 cells or the 1x1 stand-in).
void BindFrameOutputs(sbr_render_data& Rd, uint32_t W, uint32_t H, uint32_t Miss, bool DepthMode, bool Cells);
void TimedDispatch(sbr_render_data& Rd, uint32_t W, uint32_t H, bool DepthMode, GLuint Kernel, uint32_t GroupsX,
                   uint32_t GroupsY);
sbr_result FinishFrame(sbr_render_data& Rd, const char* Function, const sbr_gpu_target& T, uint32_t W, uint32_t H,
                       sbr_gpu_frame_stats& St);

// Uniforms of one program, reals in the kernels' precision (sbr_real).
struct Uniforms
{
    const Api& G;
    GLuint P;
    bool Fp64;
    GLint Loc(const char* Name) const { return G.glGetUniformLocation(P, Name); }
    void Real(const char* Name, double X) const
    {
        if (Fp64) G.glProgramUniform1d(P, Loc(Name), X);
        else G.glProgramUniform1f(P, Loc(Name), float(X));
    }
    void Vec3(const char* Name, double X, double Y, double Z) const
    {
        if (Fp64) G.glProgramUniform3d(P, Loc(Name), X, Y, Z);
        else G.glProgramUniform3f(P, Loc(Name), float(X), float(Y), float(Z));
    }
};

} // namespace gl
} // namespace sbr
