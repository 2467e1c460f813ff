// The passes of the voxeliser (internal to src/import): the driver (voxelise.cpp) lists the
// (brick, triangle) pairs (surface_pass.cpp), with Solid the inside runs of the voxel columns
// (solid_pass.cpp), and then voxelises every brick on its own (VoxeliseBrick) into sorted records.
// The grid is cut into bricks of 32^3 voxels; a brick's Morton code is the prefix of its voxels'.
#pragma once

#include "core/bits.h"
#include "import/import.h"
#include "import/triangle_box.h"

#include <algorithm>
#include <cstdint>
#include <utility>
#include <vector>

namespace sbr {
namespace import {

constexpr int kBrickBits = 5; // 32 voxels per brick side

inline uint64_t Morton(uint64_t X, uint64_t Y, uint64_t Z)
{
    return SpreadBits3(X) | SpreadBits3(Y) << 1 | SpreadBits3(Z) << 2;
}

// ---- surface pass 1: which triangles meet which bricks -------------------------------------------
struct BrickPair
{
    uint64_t Brick; // Morton code on the brick grid
    uint32_t Tri;
};

// The pairs of one fixed range of triangles (one range per worker), in triangle order.
struct PairChunks
{
    std::vector<std::vector<BrickPair>> Pairs;
    std::vector<uint64_t> Degenerate; // zero-area triangles per range
};

// All pairs, by brick and then triangle; Start[i] is the first pair of surface brick i, and
// Start.back() == Pairs.size().
struct BrickPairList
{
    std::vector<BrickPair> Pairs;
    std::vector<size_t> Start;
    size_t Bricks() const { return Start.size() - 1; }
};

// Runs the exact test on the brick grid (BP: vertex coordinates in brick units, a hair of slack so
// that rounding can only add bricks) over Threads fixed ranges of triangles. Returns 0, or
// SBR_ERROR_OUT_OF_MEMORY when a range's area or the pair count passes what MaxVoxels allows.
int FindBrickPairs(const Mesh& M, const std::vector<double>& BP, int SBits, int CBits, uint64_t MaxVoxels,
                   uint32_t Threads, PairChunks& Out);

// Concatenates the ranges (releasing them) and sorts by brick, stable, so that the triangles of a
// brick stay in triangle order.
void SortBrickPairs(PairChunks& Chunks, BrickPairList& Out);

// ---- solid pass: crossings of the voxel columns ----------------------------------------------------
// A crossing: the vertical line through the centre of voxel column (x, y) meets triangle Tri at
// height z; voxels k with centre k + 0.5 > z, i.e. k >= T = floor(z - 0.5) + 1, toggle parity.
// Key = column key << 22 | T (T in 0..N <= 2^21); column key = brick column << 2*SBits | local
// y << SBits | local x, brick column = by * Bricks + bx.
struct Crossing
{
    uint64_t Key;
    uint32_t Tri;
};
constexpr int kTBits = 22;

struct SolidColumns
{
    std::vector<Crossing> X;                          // sorted by Key, then Tri
    std::vector<std::pair<uint64_t, size_t>> Columns; // brick column -> first crossing (sorted)
    uint64_t OpenColumns = 0;

    // Crossings [Begin, End) of a brick column (empty when it has none).
    void Range(uint64_t BrickColumn, size_t& Begin, size_t& End) const
    {
        auto It = std::lower_bound(Columns.begin(), Columns.end(), std::make_pair(BrickColumn, size_t(0)));
        if (It == Columns.end() || It->first != BrickColumn)
        {
            Begin = End = 0;
            return;
        }
        Begin = It->second;
        End = (It + 1 == Columns.end()) ? X.size() : (It + 1)->second;
    }

    // Calls Run(local column, A, B, Tri) for every inside run [A, B) (voxel z, A < B) of the
    // valid columns in [Begin, End); Tri opens the run.
    template <typename F>
    void Runs(size_t Begin, size_t End, int SBits, F&& Run) const
    {
        const uint64_t TMask = (uint64_t(1) << kTBits) - 1, LMask = (uint64_t(1) << (2 * SBits)) - 1;
        for (size_t C0 = Begin; C0 < End;)
        {
            const uint64_t Col = X[C0].Key >> kTBits;
            size_t C1 = C0 + 1;
            while (C1 < End && (X[C1].Key >> kTBits) == Col) ++C1;
            if (((C1 - C0) & 1) == 0)
                for (size_t I = C0; I < C1; I += 2)
                {
                    const uint64_t A = X[I].Key & TMask, B = X[I + 1].Key & TMask;
                    if (A < B) Run(uint32_t(Col & LMask), A, B, X[I].Tri);
                }
            C0 = C1;
        }
    }
};

// Rasterises every triangle's xy projection over the voxel column centres (exact fixed-point
// predicates) into sorted crossings, over Threads fixed ranges of triangles. GP: grid coordinates
// of the vertices. Returns 0, or SBR_ERROR_OUT_OF_MEMORY past WorkCap (rows and columns visited,
// or crossings), or SBR_ERROR_INVALID_ARGUMENT when the vertices lie too far outside the grid for
// fixed point.
int BuildColumns(const Mesh& M, const std::vector<double>& GP, uint32_t D, int SBits, uint32_t Threads,
                 uint64_t WorkCap, SolidColumns& Out);

// The bricks the inside runs reach, sorted, as Morton code << 1 | full (wholly inside: every
// column of the brick covers it and no run ends in it). False when they would pass MaxCells.
bool InsideBricks(const SolidColumns& Cols, int SBits, uint64_t Bricks1, uint64_t MaxCells,
                  std::vector<uint64_t>& Inside);

// ---- surface pass 2: one brick at a time -----------------------------------------------------------
// A brick to build, in Morton order: a surface brick (its pairs) or, with Solid, a brick the inside
// runs reach (Full: wholly inside and without surface, built as coarse cells).
struct BrickTask
{
    uint64_t Code;
    size_t PairBegin, PairEnd;
    bool Full;
};

// Attributes of one voxel of the scratch brick. W == 0 marks an interior voxel (solid), whose
// packed colour is held in C[0] as bits and its material value in C[1].
struct VoxelAccumulator
{
    float W;
    float C[3];
    float N[3];
    float N0[3]; // first triangle's normal (when the weighted sum cancels)
};

// The summed triangle areas per material value in one surface voxel of the scratch brick (with
// Material): the first four values inline, in the order their triangles came; a voxel that meets
// more (N == 5) has the others in BrickScratch::Extra. Each sum adds its triangles in triangle
// order, so the result does not depend on the worker.
struct MaterialVotes
{
    uint8_t Id[4];
    uint8_t N;
    float W[4];
};
struct ExtraVote
{
    uint32_t Voxel; // local index in the brick
    uint32_t Id;
    float W;
};

// Where a brick's records go (Morton order); the arrays not requested are null.
struct BrickDest
{
    uint64_t* Codes;
    uint32_t* Colours;
    uint32_t* Normals;
    uint8_t* Levels;
    uint8_t* Materials;
};

// Storage for a brick's records, asked for once the brick knows its count.
class BrickOutput
{
public:
    virtual BrickDest Reserve(size_t Count) = 0;

protected:
    ~BrickOutput() = default;
};

// A worker's scratch brick, reused brick after brick: the attributes, the occupancy bit mask (read
// in order, it yields the voxels sorted; cleared as it is read) and per mask word whether it goes
// out as one 4^3 cell. Pairs and Represented count over the worker's bricks.
struct BrickScratch
{
    std::vector<VoxelAccumulator> Scratch;
    std::vector<uint64_t> Mask;
    std::vector<uint8_t> Cell4;
    std::vector<MaterialVotes> Votes; // with Material: per voxel, beside Scratch
    std::vector<ExtraVote> Extra;     // the votes past a voxel's fourth material, in triangle order
    TriangleSetup S;
    uint64_t Pairs = 0, Represented = 0;
    BrickScratch(size_t N, bool Material)
        : Scratch(N), Mask(std::max<size_t>(1, N / 64), 0), Cell4(Mask.size(), 0), Votes(Material ? N : 0)
    {
    }
};

// What every brick reads: the mesh, the grid, the tasks and (Solid) the columns.
struct BrickContext
{
    const Mesh* M = nullptr;
    const double* GP = nullptr; // grid coordinates of the vertices
    uint32_t D = 0;             // grid depth
    int SBits = 0;              // brick side bits
    int LocalBits = 0;          // 3 * SBits: voxel bits inside a brick
    size_t LocalN = 0;          // voxels per brick
    uint64_t Bricks1 = 0;       // bricks along an axis
    bool WantC = false, WantN = false, WantM = false, Solid = false;
    const uint8_t* MaterialOf = nullptr; // with WantM: the channel value of each Mesh::Materials entry
    uint32_t CellLevel = 0;     // level of the coarse cells of a full brick
    uint32_t CellsPerBrick = 0; // coarse cells in a full brick
    uint32_t InteriorNormal = 0;
    uint32_t Spread5[32] = {};  // SpreadBits3 of a local coordinate
    const BrickPair* Pairs = nullptr;
    const BrickTask* Tasks = nullptr;
    const SolidColumns* Cols = nullptr;

    // The colour of an interior voxel: the base colour factor of the opening triangle's material.
    uint32_t InteriorColour(uint32_t Tri) const
    {
        const Material& Mt = M->Materials[M->Prims[M->Tris[Tri].Prim].Material];
        return SBR_PackColour(sbrv3{Mt.Factor[0], Mt.Factor[1], Mt.Factor[2]});
    }
    // The material value of triangle Tri (0 without WantM).
    uint32_t TriangleMaterial(uint32_t Tri) const { return WantM ? MaterialOf[M->Prims[M->Tris[Tri].Prim].Material] : 0; }
};

// Voxelises task Task into Out (Morton order) and returns its record count. Triangles of a brick
// are visited in triangle order, so the float sums (and so the result) do not depend on which
// worker builds the brick.
size_t VoxeliseBrick(const BrickContext& C, size_t Task, BrickScratch& Ws, BrickOutput& Out);

// Solid: a brick wholly inside, as coarse cells with the attributes of the run holding its first
// voxel. Returns the record count.
size_t FillFullBrick(const BrickContext& C, uint64_t Prefix, uint64_t Bz, size_t CB, size_t CE, BrickScratch& Ws,
                     BrickOutput& Out);

// Solid: marks the voxels of the inside runs through the brick (crossings [CB, CE) of its brick
// column) that the surface did not reach as interior.
void FillInteriorRuns(const BrickContext& C, uint64_t Bz, size_t CB, size_t CE, BrickScratch& Ws);

} // namespace import
} // namespace sbr
