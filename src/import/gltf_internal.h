// glTF loading, internal to src/import: the failures of the loader, the checked accessor
// decoding (gltf_accessor.cpp) and the material table with its base colour textures
// (gltf_material.cpp), which the scene walk (gltf_load.cpp) uses.
#pragma once

#include "import/import.h"
#include "import/tinygltf.h"

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace sbr {
namespace import {
namespace gltf {

// A failure inside the loader: code and cause (the file name is added by LoadGLTF).
struct LoadError
{
    sbr_result Code;
    std::string Why;
};
[[noreturn]] inline void Throw(sbr_result Code, std::string Why) { throw LoadError{Code, std::move(Why)}; }

// A byte range of a buffer view, checked: View's bytes [Offset, Offset + Stride*(Count-1) + Elem).
// Stride 0 takes the view's stride (or Elem) and returns it.
const uint8_t* ViewBytes(const tinygltf::Model& M, int ViewIndex, uint64_t Offset, uint64_t Count, uint64_t Elem,
                         uint64_t& Stride, const std::string& What);

// A decoded accessor: Count x Comps doubles, sparse substitution applied.
struct Decoded
{
    uint64_t Count = 0;
    int Comps = 0;
    std::vector<double> V;
};

// Decodes accessor Index (every component type the specification and KHR_mesh_quantization
// allow, normalised where it says so), bounds checked, with its sparse substitution. What names
// the accessor's use in the messages.
void DecodeAccessor(const tinygltf::Model& M, int Index, Decoded& Out, const std::string& What);

// The mesh's materials, made on first use from the glTF materials: base colour factor, and with
// colour the base colour texture (decoded once per glTF texture), its coordinate set and its
// KHR_texture_transform.
class MaterialTable
{
public:
    MaterialTable(const tinygltf::Model& G, const LoadLimits& Lim, Mesh& Out) : G(G), Lim(Lim), Out(Out) {}

    // The Out.Materials entry of glTF material Mat (-1: the default material).
    uint32_t Index(int Mat);
    // The TEXCOORD set of entry I's base colour texture (-1: none).
    int TexCoord(uint32_t I) const { return MaterialTexCoord[I]; }
    // Entry I's texture transform as the affine map uv' = (M[0] u + M[1] v + M[2], M[3] u + M[4] v +
    // M[5]) (identity without one).
    const std::array<double, 6>& UVMap(uint32_t I) const { return MaterialUVMap[I]; }

    // The palette of the file's materials (LoadLimits::WantMaterial): entry i from glTF material i
    // for the first SBR_PALETTE_SIZE of them, then the default material (base colour 1, metallic
    // 1, roughness 1, no emission) when it fits. Albedo = base colour factor times the mean of the
    // base colour texture (linear) where a primitive used the material (its texture is decoded);
    // roughness and metalness the factors; emission the emissive factor times
    // KHR_materials_emissive_strength. Values are clamped to the palette's ranges.
    void Palette(std::vector<sbr_palette_entry>& Entries) const;

    // Why an external image has no bytes (glTF image index -> "cannot open the file ..."): a
    // texture that uses it fails with SBR_ERROR_IO and this cause.
    std::map<int, std::string> ImageFailures;

private:
    const tinygltf::Model& G;
    const LoadLimits& Lim;
    Mesh& Out;
    std::map<int, uint32_t> MaterialOf; // glTF material -> Out.Materials
    std::map<int, int> TextureOf;       // glTF texture -> Out.Textures
    std::vector<int> MaterialTexCoord;
    std::vector<std::array<double, 6>> MaterialUVMap;

    int ImageTexture(int TexIndex, const std::string& What);
};

} // namespace gltf
} // namespace import
} // namespace sbr
