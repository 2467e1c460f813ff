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
           NormalWord == O.NormalWord;
}

namespace {

std::string KernelSource(const KernelConfig& C, const KernelVariant& V, const char* Body)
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
                  "#define SBR_BEAM %d\n",
                  C.Fp64 ? 1 : 0, C.EntriesPerBlock, C.BlockWords, C.BlocksPerChunk, C.BlockChunks, C.RecWords,
                  C.RecChunkLog2, C.RecChunks, C.ColourWord, C.NormalWord, C.BindMeta(), C.BindRec(), C.BindTiles(),
                  kWorkGroupX, kWorkGroupY, V.Shading, V.Shadows ? 1 : 0, V.Cells ? 1 : 0, V.Beam ? 1 : 0);
    std::string S = Defs;
    const char* Parts[] = {kSvoLayoutH, kSvoGpuGlsl, kTraverseH, kShadingH, Body};
    for (int I = 0; I < 5; ++I)
    {
        S += "#line 1 " + std::to_string(I + 1) + "\n";
        S += Parts[I];
        S += "\n";
    }
    return S;
}

} // namespace

std::string RaycastSource(const KernelConfig& C, const KernelVariant& V) { return KernelSource(C, V, kRaycastComp); }
std::string BeamSource(const KernelConfig& C) { return KernelSource(C, KernelVariant(), kBeamComp); }
std::string WorldRaycastSource(const KernelConfig& C, const KernelVariant& V) { return KernelSource(C, V, kWorldRaycastComp); }

const char* RaycastSourceName(int Number)
{
    static const char* const kNames[] = {"(configuration)",      "src/core/svo_layout.h", "shaders/svo_gpu.glsl",
                                         "src/trace/traverse.h", "src/trace/shading.h",   "shaders/raycast.comp, beam.comp or world_raycast.comp"};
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
