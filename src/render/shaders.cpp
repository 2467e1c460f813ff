// Assembly of the GLSL sources (see shaders.h).
#include "render/shaders.h"

#include <cstdio>

namespace sbr {
namespace gl {

bool KernelConfig::operator==(const KernelConfig& O) const
{
    return Fp64 == O.Fp64 && EntriesPerBlock == O.EntriesPerBlock && BlockWords == O.BlockWords &&
           BlocksPerChunk == O.BlocksPerChunk && BlockChunks == O.BlockChunks && RecWords == O.RecWords &&
           RecChunkLog2 == O.RecChunkLog2 && RecChunks == O.RecChunks && ColourWord == O.ColourWord &&
           NormalWord == O.NormalWord && Streams == O.Streams && Channels == O.Channels && NodeRuns == O.NodeRuns &&
           NodeChunkLog2 == O.NodeChunkLog2;
}

namespace {

// The channel layout as GLSL: SBR_STREAMS, SBR_CHANNEL_COUNT, SBR_CHANNEL_<name> (each channel's
// index) and constant tables indexed by channel (SbrChStream, SbrChOffset, SbrChBytes, SbrChType,
// SbrChComponents), with SBR_COLOUR_CHANNEL, SBR_NORMAL_CHANNEL, SBR_MATERIAL_CHANNEL (-1 when absent).
std::string ChannelDefines(const KernelConfig& C)
{
    const std::vector<ChannelSlot>& Ch = C.Channels.Slots;
    std::string S = "#define SBR_STREAMS " + std::to_string(C.Streams) + "\n#define SBR_CHANNEL_COUNT " +
                    std::to_string(Ch.size()) + "\n";
    for (size_t K = 0; K < Ch.size(); ++K) S += "#define SBR_CHANNEL_" + Ch[K].Name + " " + std::to_string(K) + "u\n";
    S += "#define SBR_COLOUR_CHANNEL " + std::to_string(C.Channels.Find("colour")) + "\n#define SBR_NORMAL_CHANNEL " +
         std::to_string(C.Channels.Find("normal")) + "\n#define SBR_MATERIAL_CHANNEL " +
         std::to_string(C.MaterialChannel()) + "\n";
    if (Ch.empty()) return S;
    auto Table = [&](const char* Name, uint32_t ChannelSlot::*Field) {
        S += std::string("const uint ") + Name + "[" + std::to_string(Ch.size()) + "] = uint[](";
        for (size_t K = 0; K < Ch.size(); ++K) S += (K ? ", " : "") + std::to_string(Ch[K].*Field) + "u";
        S += ");\n";
    };
    Table("SbrChStream", &ChannelSlot::Stream);
    Table("SbrChOffset", &ChannelSlot::Offset);
    Table("SbrChBytes", &ChannelSlot::Bytes);
    Table("SbrChType", &ChannelSlot::Type);
    Table("SbrChComponents", &ChannelSlot::Components);
    return S;
}

// Pixel: the per-pixel helpers of the ray-casting kernels (pixel_common.glsl) go before Body;
// other kernels get an empty string in their place, so the strings' numbers stay the same.
std::string KernelSource(const KernelConfig& C, const KernelVariant& V, const char* Body, bool Pixel = false)
{
    char Defs[1024];
    std::snprintf(Defs, sizeof Defs,
                  "#version 450\n"
                  "#define SBR_FP64 %d\n"
                  "#define SVO_ENTRIES_PER_BLOCK %u\n"
                  "#define SBR_BLOCK_WORDS %u\n"
                  "#define SBR_BLOCKS_PER_CHUNK %u\n"
                  "#define SBR_BLOCK_CHUNKS %u\n"
                  "#define SBR_REC_WORDS %u\n"
                  "#define SBR_REC_CHUNK_LOG2 %u\n"
                  "#define SBR_REC_CHUNKS %u\n"
                  "#define SBR_COLOUR_WORD %d\n"
                  "#define SBR_NORMAL_WORD %d\n"
                  "#define SBR_BIND_META %u\n"
                  "#define SBR_BIND_REC %u\n"
                  "#define SBR_BIND_TILES %u\n"
                  "#define SBR_WG_X %u\n"
                  "#define SBR_WG_Y %u\n"
                  "#define SBR_SHADING %d\n"
                  "#define SBR_SHADOWS %d\n"
                  "#define SBR_CELLS %d\n"
                  "#define SBR_BEAM %d\n"
                  "#define SBR_NODE_RUNS %d\n"
                  "#define SBR_NODE_CHUNK_LOG2 %u\n",
                  C.Fp64 ? 1 : 0, C.EntriesPerBlock, C.BlockWords, C.BlocksPerChunk, C.BlockChunks, C.RecWords,
                  C.RecChunkLog2, C.RecChunks, C.ColourWord, C.NormalWord, C.BindMeta(), C.BindRec(), C.BindTiles(),
                  kWorkGroupX, kWorkGroupY, V.Shading, V.Shadows ? 1 : 0, V.Cells ? 1 : 0, V.Beam ? 1 : 0,
                  C.NodeRuns ? 1 : 0, C.NodeChunkLog2);
    std::string S = Defs;
    S += ChannelDefines(C);
    const char* Parts[] = {kSvoLayoutH, kSvoGpuGlsl, kTraverseH, kShadingH, Pixel ? kPixelCommonGlsl : "", Body};
    for (int I = 0; I < 6; ++I)
    {
        S += "#line 1 " + std::to_string(I + 1) + "\n";
        S += Parts[I];
        S += "\n";
    }
    return S;
}

} // namespace

namespace {
// Kernel Body, with the user's shading function after it for user shading (V.Shading 4).
std::string WithUserShader(const KernelConfig& C, const KernelVariant& V, const char* Body, const std::string& UserShader)
{
    std::string S = KernelSource(C, V, Body, true);
    if (V.Shading == 4) S += "#line 1 " + std::to_string(kUserShaderString) + "\n" + UserShader + "\n";
    return S;
}
} // namespace

std::string RaycastSource(const KernelConfig& C, const KernelVariant& V, const std::string& UserShader)
{
    return WithUserShader(C, V, kRaycastComp, UserShader);
}
std::string TestKernelSource(const KernelConfig& C, const char* Body)
{
    std::string S = KernelSource(C, KernelVariant(), Body);
    const size_t At = S.find('\n') + 1; // after #version
    return S.insert(At, "#define SBR_BIND_TEST " + std::to_string(C.StorageBlocks()) + "\n");
}
std::string BeamSource(const KernelConfig& C) { return KernelSource(C, KernelVariant(), kBeamComp); }
std::string WorldRaycastSource(const KernelConfig& C, const KernelVariant& V, const std::string& UserShader)
{
    std::string S = WithUserShader(C, V, kWorldRaycastComp, UserShader);
    const size_t At = S.find('\n') + 1; // after #version
    return S.insert(At, "#define SBR_WORLD 1\n"); // svo_gpu.glsl: root-cell values per tile
}

const char* RaycastSourceName(int Number)
{
    static const char* const kNames[] = {"(configuration)",      "src/core/svo_layout.h", "shaders/svo_gpu.glsl",
                                         "src/trace/traverse.h", "src/trace/shading.h", "shaders/pixel_common.glsl",
                                         "shaders/raycast.comp, beam.comp or world_raycast.comp", "the user shader"};
    static_assert(sizeof kNames / sizeof kNames[0] == kKernelSourceStrings, "one name per source string");
    return Number >= 0 && Number < kKernelSourceStrings ? kNames[Number] : "(unknown)";
}

std::string DepthGreySource()
{
    return std::string("#version 450\n#line 1 1\n") + kShadingH + "\n#line 1 2\n" + kDepthGreyComp;
}

std::string SimpleSource(const char* Body) { return std::string("#version 450\n#line 1 1\n") + Body; }

} // namespace gl
} // namespace sbr
