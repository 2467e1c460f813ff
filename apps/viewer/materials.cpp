#include "materials.h"

namespace viewer {

MaterialUse CountMaterials(const sbr_svo* Scene)
{
    MaterialUse U;
    uint32_t C = 0;
    if (SBR_FindChannel(Scene, "material", &C) != SBR_OK) return U;
    U.Channel = int32_t(C);
    if (SBR_FindChannel(Scene, "colour", &C) == SBR_OK) U.ColourChannel = int32_t(C);
    sbr_scene_stats St{};
    if (SBR_GetSceneStats(Scene, &St) != SBR_OK) return U;
    sbr_value V{};
    // Record (block << 32 | index) + 1 (sbr_ray_hit.Record); the root cell is block 0xFFFFFFFF.
    if (SBR_ReadRecord(Scene, (uint64_t(0xFFFFFFFFu) << 32) + 1, uint32_t(U.Channel), &V) == SBR_OK) ++U.Records[V.U8[0]];
    for (uint64_t B = 0; B < St.Blocks; ++B)
        for (uint64_t I = 0; SBR_ReadRecord(Scene, (B << 32 | I) + 1, uint32_t(U.Channel), &V) == SBR_OK; ++I)
            ++U.Records[V.U8[0]];
    return U;
}

uint32_t MaterialValues(const MaterialUse& Use, uint32_t Material, uint32_t Colour, sbr_channel_value Out[2])
{
    if (Use.Channel < 0) return 0;
    uint32_t N = 0;
    Out[N] = sbr_channel_value{};
    Out[N].Channel = uint32_t(Use.Channel);
    Out[N++].Value.U8[0] = uint8_t(Material);
    if (Use.ColourChannel >= 0)
    {
        Out[N] = sbr_channel_value{};
        Out[N].Channel = uint32_t(Use.ColourChannel);
        Out[N++].Value.U32[0] = Colour;
    }
    return N;
}

} // namespace viewer
