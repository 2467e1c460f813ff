// A tile given as a height field (a generator that knows its columns): what the height-field
// builder (height_field.cpp) needs to emit the tile's octree from the columns directly, and the
// rule that makes that tree the sampler build's. The generator's samplers must classify and
// colour exactly as this describes (see HeightField); the build then equals the sampler build of
// the same tile node for node and record for record.
#pragma once

#include "sabre/sabre.h"
#include "core/progress.h"
#include "core/scene.h"

#include <cstddef>
#include <cstdint>

namespace sbr {
namespace build {

// One column's leaf data: where its exposed voxels start (world y; the voxels below are enclosed)
// and the exposed voxels' normal, packed (SBR_PackNormal) and decoded (SBR_UnpackNormal of it).
struct ColumnLeaf
{
    int32_t ExposedFrom;
    uint32_t Packed;
    sbrv3 Value;
};

// Columns[i].Packed = SBR_PackNormal(Normals[i]) and Columns[i].Value = SBR_UnpackNormal of it, for
// i < Count (samplers.cpp).
void PackColumnNormals(const sbrv3* Normals, size_t Count, ColumnLeaf* Columns);

// Out[i] = the normalised gradient normal (-Dx[i], 1, -Dz[i]) as floats, for i < Count: the
// division by sqrt(Dx^2 + 1 + Dz^2) in that order (samplers.cpp).
void GradientNormals(const double* Dx, const double* Dz, size_t Count, sbrv3* Out);

// A tile of 2^Log2 columns per side and 2^Log2 voxel rows from world y Y0. Column (i, j) (x, z
// from the tile's corner) holds the voxels Floor <= y < its height. Heights are given as a
// pyramid over aligned squares of 2^l columns (l = 0..Log2; level l has (N >> l)^2 entries in rows
// of z, from LevelAt[l]): the squares' max height and min exposure start, level 0 being the
// columns themselves (ExposedFrom <= height - 1 there).
//
// Records: a voxel's colour is its layer's (layers split y at LayerTop[0] < LayerTop[1] < ...;
// layer k holds LayerTop[k-1] <= y < LayerTop[k], the last one unbounded); its normal is its
// column's when exposed (y >= ExposedFrom), Enclosed otherwise. The samplers it stands for
// classify a box as the build does here: empty when it lies below Floor or at or above the max
// height of its columns; full (one leaf, its layer's colour and the Enclosed normal) when it lies
// at or above Floor, below every column's exposure start, and within one layer; partial otherwise.
struct HeightField
{
    static constexpr uint32_t kMaxLayers = 4;
    uint32_t Log2 = 0;
    int64_t Y0 = 0;
    int64_t Floor = 0;
    const size_t* LevelAt = nullptr;
    const int32_t* MaxHeight = nullptr;
    const int32_t* MinExposed = nullptr;
    const ColumnLeaf* Columns = nullptr; // level 0: N * N, rows of z
    uint32_t Layers = 1;
    int64_t LayerTop[kMaxLayers - 1] = {};
    uint32_t LayerColour[kMaxLayers] = {};
    sbrv3 LayerColourValue[kMaxLayers] = {};
    uint32_t Enclosed = 0;
    sbrv3 EnclosedValue{0, 0, 0};
};

// Builds Field's tile into Scene (a new scene of depth Field.Log2 - LeafLog2): leaves of 2^LeafLog2
// rows, each above one row the reduction of its full-resolution subtree (as the sampler build's
// reduced mode). Returns the voxels the tree represents at full resolution (0 without attributes).
double BuildHeightField(sbr_svo& Scene, const HeightField& Field, uint32_t LeafLog2, uint32_t Threads,
                        ProgressReporter& Prog);

} // namespace build
} // namespace sbr
