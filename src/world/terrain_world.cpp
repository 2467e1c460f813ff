// The fractal terrain as an unbounded world generator (SBR_TerrainWorldGenerator): the scene
// sampler's field (build/terrain.h) over world voxels, its scale from the parameters.
#include "build/terrain.h"

#include <cstdio>
#include <string>

namespace {

// The parameters with the world's default scale.
sbr_terrain_params Scaled(const void* U)
{
    sbr_terrain_params P = *static_cast<const sbr_terrain_params*>(U);
    if (!P.SceneSize) P.SceneSize = 4096;
    return P;
}

sbr_shape_class Shape(sbr_world_box B, const void* U)
{
    return sbr::TerrainClassOf(Scaled(U), B.Min.X, B.Min.Y, B.Min.Z, B.Size);
}
void Children(sbr_world_box B, const void* U, uint8_t* Occ, uint8_t* Full)
{
    sbr::TerrainChildrenOf(Scaled(U), B.Min.X, B.Min.Y, B.Min.Z, B.Size, Occ, Full);
}
sbrv3 Colour(sbr_world_box B, const void* U) { return sbr::TerrainColourOf(Scaled(U), B.Min.X, B.Min.Y, B.Min.Z, B.Size); }
sbrv3 Normal(sbr_world_box B, const void* U) { return sbr::TerrainNormalOf(Scaled(U), B.Min.X, B.Min.Z, B.Size); }

} // namespace

extern "C" SBR_API sbr_world_generator SBR_TerrainWorldGenerator(const sbr_terrain_params* Params)
{
    sbr_world_generator G{};
    if (!Params) return G;
    G.Shape = Shape;
    G.Children = Children;
    G.Colour = Colour;
    G.Normal = Normal;
    G.UserData = Params;
    G.Name = "terrain";
    // Canonical text of the parameters for a store's manifest, in a per-thread buffer that lives
    // until this thread's next call (SBR_CreateWorld copies it).
    static thread_local std::string Text;
    char Buf[256];
    std::snprintf(Buf, sizeof Buf, "seed=%u base=%.17g amplitude=%.17g wavelength=%.17g octaves=%u scale=%u", Params->Seed,
                  Params->BaseHeight, Params->Amplitude, Params->Wavelength, Params->Octaves,
                  Params->SceneSize ? Params->SceneSize : 4096u);
    Text = Buf;
    G.Parameters = Text.c_str();
    return G;
}
