// The fractal terrain of SBR_TerrainSampler over boxes of 64-bit voxel coordinates (value noise on
// an unbounded integer lattice), for the unbounded world generator. The scene samplers are these
// same functions over their int32 boxes.
#pragma once

#include "sabre/sabre.h"

#include <cstdint>

namespace sbr {

sbr_shape_class TerrainClassOf(const sbr_terrain_params& P, int64_t X0, int64_t Y0, int64_t Z0, int64_t S);
void TerrainChildrenOf(const sbr_terrain_params& P, int64_t X0, int64_t Y0, int64_t Z0, int64_t S, uint8_t* Occ,
                       uint8_t* Full);
sbrv3 TerrainColourOf(const sbr_terrain_params& P, int64_t X0, int64_t Y0, int64_t Z0, int64_t S);
sbrv3 TerrainNormalOf(const sbr_terrain_params& P, int64_t X0, int64_t Z0, int64_t S);

} // namespace sbr
