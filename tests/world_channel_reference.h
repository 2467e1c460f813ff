// The generator of the world channel tests (tests/world_channel_test.cpp, world_gpu_channel_test.cpp):
// a small terrain of 32-voxel tiles whose voxels carry a u8 "material" (MODE) and an f16 "rough"
// (MEAN) given by closed formulas, which the tests evaluate densely as their reference; the world
// they make of it, and the palette and user shading their renders use.
#pragma once

#include "world_reference.h"

#include <algorithm>
#include <cstdint>

namespace world_channel_test {

constexpr uint32_t kTL = 5; // tiles of 32 voxels
constexpr int64_t kS = int64_t(1) << kTL;

// The test terrain: occupied iff 0 <= y < H(x, z).
inline int64_t H(int64_t X, int64_t Z) { return 6 + ((X * 7 + Z * 13) % 17 + 17) % 17 + ((X / 9 + Z / 5) % 4 + 4) % 4; }
inline uint8_t Material(int64_t X, int64_t Y, int64_t Z) { return uint8_t(((X + 2 * Y + 3 * Z) % 5 + 5) % 5); }
inline uint16_t Rough(int64_t X, int64_t Y, int64_t Z)
{
    return SBR_HalfFromFloat(float(((X % 4) + 4) % 4) * 0.25f + float(Y) * 0.01f + float(((Z % 3) + 3) % 3) * 0.125f);
}
inline bool Occupied(int64_t X, int64_t Y, int64_t Z) { return Y >= 0 && Y < H(X, Z); }

// Boxes are FULL only at one voxel, so every leaf is one voxel and its sampled value is the voxel's.
inline sbr_shape_class Shape(sbr_world_box B, const void*)
{
    int64_t Hi = INT64_MIN;
    for (int64_t Z = B.Min.Z; Z < B.Min.Z + B.Size; ++Z)
        for (int64_t X = B.Min.X; X < B.Min.X + B.Size; ++X) Hi = std::max(Hi, H(X, Z));
    const int64_t Y0 = std::max<int64_t>(B.Min.Y, 0), Y1 = B.Min.Y + B.Size;
    if (Y1 <= 0 || Y0 >= Hi) return SBR_SHAPE_EMPTY;
    if (B.Size == 1) return SBR_SHAPE_FULL;
    return SBR_SHAPE_PARTIAL;
}
inline sbrv3 Colour(sbr_world_box B, const void*)
{
    return sbrv3{float(B.Min.Y % 7) / 7.0f, 0.5f, float(((B.Min.X % 3) + 3) % 3) / 3.0f};
}
inline void MaterialFn(sbr_world_box B, const void*, sbr_value* Out) { Out->U8[0] = Material(B.Min.X, B.Min.Y, B.Min.Z); }
inline void RoughFn(sbr_world_box B, const void*, sbr_value* Out) { Out->U16[0] = Rough(B.Min.X, B.Min.Y, B.Min.Z); }

inline const sbr_world_value_fn kValues[2] = {MaterialFn, RoughFn};

inline sbr_channel_desc Decl(const char* Name, sbr_channel_type T, sbr_reduction R)
{
    sbr_channel_desc D{};
    D.Name = Name;
    D.Type = T;
    D.Components = 1;
    D.Reduction = R;
    return D;
}
inline const sbr_channel_desc kChannels[2] = {Decl("material", SBR_CHANNEL_U8, SBR_REDUCE_MODE),
                                       Decl("rough", SBR_CHANNEL_F16, SBR_REDUCE_MEAN)};
// Table indices: colour is channel 0, then material 1, rough 2.
constexpr uint32_t kMat = 1, kRough = 2;

inline sbr_world_generator Generator()
{
    sbr_world_generator G{};
    G.Shape = Shape;
    G.Colour = Colour;
    G.Values = kValues;
    G.Name = "channel_test";
    return G;
}

inline sbr_world_camera Cam(int64_t X, int64_t Z, uint32_t W = 64, uint32_t Hh = 48)
{
    return world_test::Camera(sbr_lvec3{X, 40, Z}, sbr_dvec3{0.5, 0.25, 0.5}, sbr_dvec3{0.8, -0.6, 0.3}, W, Hh);
}

// The test world seen from C, stored in StoreFolder (created when absent) when one is given.
inline sbr_world_desc Desc(const sbr_world_camera& C, double ViewDistance = 96, const char* StoreFolder = nullptr)
{
    sbr_world_desc D{};
    D.TileLog2 = kTL;
    D.TileLayers = 1;
    D.Generator = Generator();
    D.Workers = 1;
    D.BudgetBytes = uint64_t(256) << 20;
    D.ViewDistance = ViewDistance;
    D.StoreFolder = StoreFolder;
    D.CreateStore = StoreFolder ? 1 : 0;
    D.Lod.FullDetailDistance = 12;
    D.Lod.ViewLevels = SBR_WORLD_VIEW_LEVELS_NONE;
    D.Camera = C;
    D.Channels = kChannels;
    D.ChannelCount = 2;
    return D;
}

// The render tests' palette: materials 0..4 shaded in five albedos, all of one roughness.
inline const sbrv3 kAlbedos[5] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 0}, {0.2f, 0.9f, 0.7f}};
struct UserShade
{
    sbr_palette_entry Palette[5];
};
inline UserShade TestPalette(float Roughness)
{
    UserShade U{};
    for (int I = 0; I < 5; ++I)
    {
        U.Palette[I].Albedo = kAlbedos[I];
        U.Palette[I].Roughness = Roughness;
    }
    return U;
}

// The render tests' user shading of a voxel of albedo A and rough value Rough (f16), and its CPU
// callback (UserData a UserShade; world_gpu_channel_test.cpp has the GLSL form).
inline sbrv3 UserShadeOf(sbrv3 A, uint16_t Rough)
{
    const float F = std::min(1.0f, std::max(0.0f, SBR_FloatFromHalf(Rough)));
    return sbrv3{A.X * F, A.Y, A.Z * (1 - F)};
}
inline sbrv3 UserShadeFn(const sbr_shade_input* In, void* U)
{
    sbr_value M{}, R{};
    SBR_ReadRecord(In->Scene, In->Record, kMat, &M);
    SBR_ReadRecord(In->Scene, In->Record, kRough, &R);
    return UserShadeOf(static_cast<const UserShade*>(U)->Palette[M.U8[0] % 5].Albedo, R.U16[0]);
}

} // namespace world_channel_test
