// The GLSL sources, embedded at build time (cmake/EmbedShaders.cmake writes the definitions into
// the build folder), and the assembly of the ray-casting kernel from its pieces.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace sbr {
namespace gl {

extern const char* const kSvoLayoutH;   // src/core/svo_layout.h
extern const char* const kTraverseH;    // src/trace/traverse.h
extern const char* const kShadingH;     // src/trace/shading.h
extern const char* const kSvoGpuGlsl;   // shaders/svo_gpu.glsl
extern const char* const kPixelCommonGlsl; // shaders/pixel_common.glsl
extern const char* const kRaycastComp;  // shaders/raycast.comp
extern const char* const kWorldRaycastComp; // shaders/world_raycast.comp
extern const char* const kBeamComp;     // shaders/beam.comp
extern const char* const kDepthGreyComp;// shaders/depth_grey.comp
extern const char* const kPresentVert;  // shaders/present.vert
extern const char* const kPresentFrag;  // shaders/present.frag

// One channel as the kernel reads it: its stream, its byte offset in the stream's record, its
// value size, type (sbr_channel_type) and components.
struct ChannelSlot
{
    std::string Name;
    uint32_t Stream = 0, Offset = 0, Bytes = 0, Type = 0, Components = 0;
    bool operator==(const ChannelSlot& O) const
    {
        return Name == O.Name && Stream == O.Stream && Offset == O.Offset && Bytes == O.Bytes && Type == O.Type &&
               Components == O.Components;
    }
};
struct ChannelLayout
{
    std::vector<ChannelSlot> Slots; // in channel table order
    bool operator==(const ChannelLayout& O) const { return Slots == O.Slots; }
    // Index of the channel called Name, -1 when there is none.
    int Find(const char* Name) const
    {
        for (size_t K = 0; K < Slots.size(); ++K)
            if (Slots[K].Name == Name) return int(K);
        return -1;
    }
    bool operator!=(const ChannelLayout& O) const { return !(*this == O); }
};

// What the kernel is compiled for (the #defines documented in shaders/svo_gpu.glsl).
struct KernelConfig
{
    bool Fp64 = false;
    uint32_t EntriesPerBlock = 0;
    uint32_t BlockWords = 0;
    uint32_t BlocksPerChunk = 0;
    uint32_t BlockChunks = 1;
    uint32_t RecWords = 0; // 0: no attributes
    uint32_t RecChunkLog2 = 0;
    uint32_t RecChunks = 0;
    int32_t ColourWord = -1, NormalWord = -1;
    uint32_t Streams = 1;   // stream 0 plus one per user channel
    ChannelLayout Channels; // SBR_CHANNEL_COUNT, the per-channel tables, SBR_CHANNEL_<name>
    int MaterialChannel() const { return Channels.Find("material"); }
    bool NodeRuns = false;     // the world pool's node runs (SBR_NODE_RUNS)
    uint32_t NodeChunkLog2 = 0;

    // Bindings: block heap 0..BlockChunks-1, then meta, then records, then the tiles' beam starts.
    uint32_t BindMeta() const { return BlockChunks; }
    uint32_t BindRec() const { return BlockChunks + 1; }
    uint32_t BindTiles() const { return BlockChunks + 1 + RecChunks; }
    uint32_t StorageBlocks() const { return BlockChunks + RecChunks + 2; }
    bool operator==(const KernelConfig& O) const;
    bool operator!=(const KernelConfig& O) const { return !(*this == O); }
};

// Which ray-casting kernel (raycast.comp's compile-time variants).
struct KernelVariant
{
    int Shading = 0;     // sbr_shading
    bool Shadows = false;
    bool Cells = false;  // writes the hit cells
    bool Beam = false;   // starts rays at the beam pass's tile bounds
    int Key() const
    {
        return (Shading & 3) | (Shadows ? 4 : 0) | (Cells ? 8 : 0) | (Beam ? 16 : 0) | (Shading == 4 ? 32 : 0);
    }
};
constexpr int kKernelVariants = 64; // Key() < kKernelVariants

// Work group of the ray-casting kernel (pixels). On llvmpipe a work group runs on one thread in
// SIMD batches of its lanes.
constexpr uint32_t kWorkGroupX = 8, kWorkGroupY = 8;

// Source strings of RaycastSource and BeamSource (#line numbers 0 to kKernelSourceStrings - 1;
// kUserShaderString: the user's shading function, SBR_SHADING_USER only).
constexpr int kKernelSourceStrings = 8;
constexpr int kUserShaderString = 7;

// The ray-casting kernel's full source: #version, the configuration, svo_layout.h, svo_gpu.glsl,
// traverse.h, shading.h and raycast.comp, each after a #line directive naming its source-string
// number (1 to 5 in that order; 0 is the configuration).
// User shading (V.Shading 4) appends UserShader after its own #line directive.
std::string RaycastSource(const KernelConfig& C, const KernelVariant& V, const std::string& UserShader = std::string());
// A white-box test kernel: Body in place of raycast.comp (same numbering), with SBR_BIND_TEST the
// binding of its output buffer (after every scene binding).
std::string TestKernelSource(const KernelConfig& C, const char* Body);
// The beam pre-pass (beam.comp in place of raycast.comp, same numbering).
std::string BeamSource(const KernelConfig& C);
// The world's ray caster (world_raycast.comp in place of raycast.comp, same numbering).
std::string WorldRaycastSource(const KernelConfig& C, const KernelVariant& V, const std::string& UserShader = std::string());
// Which file a source-string number of RaycastSource stands for (5: the kernel's body).
const char* RaycastSourceName(int Number);
// The depth shading pass: "#version 450", shading.h (source string 1), depth_grey.comp (2).
std::string DepthGreySource();
// The other programs: "#version 450" plus the file.
std::string SimpleSource(const char* Body);

} // namespace gl
} // namespace sbr
