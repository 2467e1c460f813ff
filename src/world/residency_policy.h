// The residency policy (residency_policy.cpp): what level of detail each tile within reach of a
// camera wants (by distance, finer in the view cone, coarser out of it), and the order in which
// refinements go. The queue, the installs and the evictions (residency.cpp) act on its answers.
#pragma once

#include "world/world.h"

#include <vector>

namespace sbr {
namespace world {

// One survey of the tiles within reach of a camera.
struct Scan
{
    LocalPos Eye;
    std::vector<TileState*> InRange; // within the view distance plus the prefetch margin
};

// Distance in voxels from the eye to the nearest point of tile Key (eye-relative arithmetic).
double TileDistance(const sbr_world& W, const LocalPos& Eye, TileCoord Key);
// The level the policy wants at a distance.
int32_t LevelFor(const sbr_world& W, double D);
// The level the policy wants at distance D: ViewLevels finer than by distance in view (at least
// 0), ViewLevels coarser out of view (at most the coarsest); past the view distance, the coarsest.
int32_t WantedLevel(const sbr_world& W, double D, bool Visible);
// Marks every tile within reach with its wanted level, distance and visibility (creating the
// table's entries of the tiles it finds absent).
Scan Survey(sbr_world& W, const sbr_world_camera& Cam);
// A refinement's place in the order, lower first.
double RefineOrder(const TileState& T);

// The tile table's entry for Key, created absent where there is none (residency.cpp).
TileState& Entry(sbr_world& W, TileCoord Key);

} // namespace world
} // namespace sbr
