// Mesh import: glTF loading into a flat triangle list, and the voxeliser.
// Internal to the library; the C entry point is SBR_ImportGLBFile (import.cpp).
#pragma once

#include "sabre/sabre.h"
#include "core/scene.h"

#include <cstdint>
#include <string>
#include <vector>

namespace sbr {
namespace import {

// One vertex of one primitive instance, in world space (node transforms applied).
struct Vertex
{
    double P[3];
    float N[3];  // unit world normal (when the primitive has normals)
    float UV[2]; // the base colour texture's coordinate set (when it has one)
    float C[4];  // linear RGBA vertex colour (1 when the primitive has none)
};

// What a primitive instance provides beyond positions.
struct Prim
{
    uint32_t Material = 0;  // index into Mesh::Materials (the last one is the default material)
    bool HasNormal = false;
    bool HasColour = false;
    bool HasUV = false;
    bool Flip = false; // the node's world transform mirrors (determinant < 0): reverse the winding
};

struct Tri
{
    uint32_t V[3];
    uint32_t Prim;
};

struct Texture
{
    int W = 0, H = 0;
    std::vector<uint8_t> RGBA; // 8-bit sRGB, W * H * 4
    int WrapS = 10497, WrapT = 10497; // GL enums: REPEAT, CLAMP_TO_EDGE 33071, MIRRORED_REPEAT 33648
    bool Nearest = false;             // magFilter NEAREST
};

struct Material
{
    float Factor[4] = {1, 1, 1, 1}; // baseColorFactor (linear)
    int Texture = -1;               // index into Mesh::Textures
    int Source = -1;                // the glTF material's index (-1: the default material)
};

struct Mesh
{
    std::vector<Vertex> Verts;
    std::vector<Tri> Tris;
    std::vector<Prim> Prims;
    std::vector<Material> Materials;
    std::vector<Texture> Textures;
    uint64_t SkippedPrimitives = 0; // points and lines
    // With LoadLimits::WantMaterial: the glTF file's material count, and the palette its materials
    // give (MaterialPalette).
    uint32_t FileMaterials = 0;
    std::vector<sbr_palette_entry> Palette;
};

// The "material" channel's value of Mesh::Materials entry M: its glTF index, the default material
// taking the index after the file's materials (so a file without materials gives 0).
inline uint32_t MaterialValue(const Mesh& Me, uint32_t M)
{
    const int S = Me.Materials[M].Source;
    return S >= 0 ? uint32_t(S) : Me.FileMaterials;
}

struct LoadLimits
{
    uint64_t MaxTriangles = uint64_t(1) << 26;
    uint32_t MaxImageSide = 16384;
    uint64_t MaxImagePixels = uint64_t(1) << 26;
    bool WantColour = true; // decode textures and read COLOR_0 / TEXCOORD
    bool WantNormal = true;
    bool WantMaterial = false; // the palette from the materials (base colour textures decoded for their means)
    bool AllowOutsideURIs = false; // external files outside the asset's folder may be read
};

// Reads a .glb or .gltf (external .bin and images, data URIs). On failure returns the code and
// leaves a message naming Path and the cause (sbr::Fail); Function prefixes it.
sbr_result LoadGLTF(const char* Function, const char* Path, const LoadLimits& Limits, Mesh& Out);

// The same from bytes in memory (a .glb, or .gltf text); external files are looked up in Dir and,
// unless Limits.AllowOutsideURIs, must lie inside it. Bytes may be modified.
sbr_result LoadGLTFMemory(const char* Function, const char* Path, std::vector<unsigned char>& Bytes,
                          const std::string& Dir, const LoadLimits& Limits, Mesh& Out);

// Decodes a PNG or JPEG through stb_image into 8-bit RGBA, refusing images larger than the limits
// before anything is allocated. On failure Err holds the cause.
bool DecodeImage(const uint8_t* Bytes, size_t Size, uint32_t MaxSide, uint64_t MaxPixels, Texture& Out,
                 std::string& Err);

// The voxel grid: World = Origin + Voxel * VoxelSize, 2^Depth voxels along each axis.
struct Grid
{
    double Origin[3];
    double VoxelSize;
    uint32_t Depth;
};
// The bounding cube of a box: side = the largest extent, centred on the box.
Grid BoundingCubeGrid(const double Min[3], const double Max[3], uint32_t Depth);

// A buffer of trivially copyable elements through a scene-style Memory (large ones get
// transparent huge pages), not zero-initialised.
template <typename T>
struct RawBuf
{
    sbr::Memory* Mem = nullptr;
    T* P = nullptr;
    size_t N = 0;
    RawBuf() = default;
    RawBuf(const RawBuf&) = delete;
    RawBuf& operator=(const RawBuf&) = delete;
    void Allocate(sbr::Memory& M, size_t Count)
    {
        Reset();
        if (Count > SIZE_MAX / sizeof(T)) throw std::bad_alloc();
        Mem = &M;
        P = static_cast<T*>(M.Allocate(Count * sizeof(T), alignof(T)));
        N = Count;
    }
    void Reset()
    {
        if (P) Mem->Release(P, N * sizeof(T));
        P = nullptr;
        N = 0;
    }
    ~RawBuf() { Reset(); }
};

struct VoxelList
{
    sbr::Memory Mem;         // malloc/free (huge pages for large arrays)
    RawBuf<uint64_t> Codes;   // strictly increasing Morton codes
    RawBuf<uint32_t> Colours; // RGBA8 (SBR_PackColour), when requested
    RawBuf<uint32_t> Normals; // SBR_PackNormal, when requested
    RawBuf<uint8_t> Materials; // the "material" channel (MaterialValue), when requested
    RawBuf<uint8_t> Levels;   // solid only: the level of each entry's cell (MaxDepth: a voxel)
    size_t Count = 0;
    uint64_t Represented = 0; // voxels the entries stand for (solid: cells count all their voxels)
    uint64_t OpenColumns = 0; // solid: voxel columns crossed an odd number of times (left hollow)
    uint64_t Pairs = 0;       // voxel-triangle overlaps
    uint64_t Degenerate = 0;  // zero-area triangles (skipped)
};

struct VoxeliseParams
{
    Grid G{};
    bool Colour = true;
    bool Normal = true;
    bool Material = false; // the "material" channel: per voxel the material of the largest area
    bool Solid = false;    // also fill the inside (see Voxelise)
    uint32_t Threads = 0;
    uint64_t MaxVoxels = uint64_t(1) << 28;
    sbr_progress_fn Progress = nullptr;
    void* ProgressUserData = nullptr;
    double ProgressBase = 0, ProgressSpan = 1; // reported fraction = Base + Span * done
    // Streamed build (depth >= 6): with OutScene set, the bricks go straight into a scene built
    // with Build's depth, transform, allocator and threads, and Out receives only the counts.
    const sbr_voxel_list_desc* Build = nullptr;
    sbr_svo** OutScene = nullptr;
    // The import's byte budget: the voxel lists and the scene count against it (null: none).
    sbr::Budget* Budget = nullptr;
};

// Every voxel whose closed box the triangle touches (exact separating-axis test), with
// area-weighted attributes; with Material, the material value (MaterialValue, at most 255) whose
// triangles touching the voxel have the largest summed area, ties to the smaller value. Sets a
// message (sbr::Fail) on failure.
// Solid: also every voxel whose centre is inside the mesh by the parity of the crossings of the
// vertical line through it below the centre (exact integer predicates on the xy projection, so
// shared edges and vertices count once), as runs per voxel column; a column the mesh crosses an
// odd number of times (a hole: the mesh is not closed there) is left hollow. Interior voxels take
// the base colour factor of the material of the triangle that opens their run (the crossing
// below them), its material and the normal +Y; 32^3 bricks wholly inside become coarse cells (Levels).
sbr_result Voxelise(const char* Function, const char* Path, const Mesh& M, const VoxeliseParams& P,
                    VoxelList& Out);

// The triangle-box test used by the voxeliser, on a box [Min, Min + Side] (for tests).
bool TriangleBoxOverlap(const double V0[3], const double V1[3], const double V2[3], const double BoxMin[3],
                        double Side);

} // namespace import
} // namespace sbr
