// The "material" channel of a viewer scene: which palette entries its records use (the palette
// panel lists those first) and the channel values a brush or a placed voxel writes. Public API
// only.
#pragma once

#include <sabre/sabre.h>

#include <cstdint>

namespace viewer {

struct MaterialUse
{
    int32_t Channel = -1;              // the "material" channel's index; -1: the scene has none
    int32_t ColourChannel = -1;        // the built-in colour's index; -1: none
    uint64_t Records[SBR_PALETTE_SIZE] = {}; // records holding each entry (free records included)
};

// Finds Scene's material and colour channels and counts, per palette entry, the records of every
// block (and the root) that hold it. The scan reads each record once (SBR_ReadRecord); records an
// edit freed still count until a compaction drops them.
MaterialUse CountMaterials(const sbr_svo* Scene);

// The values a brush or a placed voxel writes in a scene with a material channel: the material
// Material and, where the scene has colours, the colour Colour (a paint brush that lists values
// writes exactly those). Returns how many of Out's two entries it filled (0 without a material
// channel).
uint32_t MaterialValues(const MaterialUse& Use, uint32_t Material, uint32_t Colour, sbr_channel_value Out[2]);

} // namespace viewer
