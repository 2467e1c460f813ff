// The streamed-world benchmark's terrain as a world generator (SBR_W8TerrainGenerator): the exact
// height field, its colour bands and exposed-voxel normals. BeginTile evaluates the tile's height
// field once (with a one-column apron for the exposure test) and a min/max pyramid over it, so
// every box classification is exact and costs a lookup. It also packs each column's normal once
// (and the colour bands): the tile is a height field (build/height_field.h, TileHeightField),
// built from these tables by the height-field builder. The samplers give the same classes and
// values, for the sampler build and for the world's other queries.
#include "core/error.h"
#include "world/world.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <new>
#include <vector>

namespace {

constexpr double kTau = 6.283185307179586476925286766559;
constexpr int64_t kPeriod = 65536;

inline int64_t Wrap(int64_t V) { return ((V % kPeriod) + kPeriod) % kPeriod; }

// The formula, term by term in the documented order; the tables below cache the same terms.
inline double SinA(int64_t P) { return std::sin(kTau * double(P) / 4096.0); }
inline double CosB(int64_t Q) { return std::cos(kTau * double(Q) / 2048.0); }
inline double SinE(int64_t PQ) { return std::sin(kTau * double(PQ) / 512.0); }
inline double SinC(int64_t P) { return std::sin(kTau * double(P) / 64.0); }
inline double SinD(int64_t Q) { return std::sin(kTau * double(Q) / 128.0); }
inline int64_t HeightOf(double A, double B, double E, double C, double D)
{
    return int64_t(std::floor(96.0 + 40.0 * A * B + 16.0 * E + 6.0 * C * D));
}
inline int64_t DirectHeight(int64_t X, int64_t Z)
{
    const int64_t P = Wrap(X), Q = Wrap(Z);
    return HeightOf(SinA(P), CosB(Q), SinE(P + Q), SinC(P), SinD(Q));
}

// The gradient (dh/dx, dh/dz) of the continuous field at a column, from the sines and cosines of
// its terms: A = 2 pi p/4096, B = 2 pi q/2048, E = 2 pi (p+q)/512, C = 2 pi p/64, D = 2 pi q/128.
// Its normal (-dh/dx, 1, -dh/dz), normalised, is sbr::build::GradientNormals'.
inline void Gradient(double SA, double CA, double SB, double CB, double CE, double SC, double CC, double SD, double CD,
                     double& Dx, double& Dz)
{
    Dx = 40.0 * (kTau / 4096.0) * CA * CB + 16.0 * (kTau / 512.0) * CE + 6.0 * (kTau / 64.0) * CC * SD;
    Dz = -40.0 * (kTau / 2048.0) * SA * SB + 16.0 * (kTau / 512.0) * CE + 6.0 * (kTau / 128.0) * SC * CD;
}

inline int Band(int64_t Y) { return Y < 70 ? 0 : (Y < 120 ? 1 : 2); }
const sbrv3 kBand[3] = {{0.76f, 0.70f, 0.50f}, {0.30f, 0.55f, 0.25f}, {0.50f, 0.48f, 0.45f}};

// One tile's precomputed field: heights and exposure starts per column, and the pyramid of
// max height / min exposure start over aligned squares of columns.
struct TileField
{
    int64_t X0, Y0, Z0;
    int32_t N, Levels;
    int32_t* MaxH;   // pyramid: level l has (N >> l)^2 entries, level 0 first
    int32_t* MinE;
    sbrv3* Normal;   // per column: the exposed voxels' normal
    // Per column, together (one cache line per leaf): where its exposed voxels start, their packed
    // normal and the value it decodes to.
    using ColumnLeaf = sbr::build::ColumnLeaf;
    ColumnLeaf* Column;
    // The enclosed voxels' normal and the colour bands, packed and decoded.
    uint32_t UpPacked, BandPacked[3];
    sbrv3 UpValue, BandValue[3];
    size_t* LevelAt; // offset of level l
    size_t Bytes;    // of the one allocation holding everything
    void* Block;

    int32_t H(int32_t I, int32_t J) const { return MaxH[size_t(J) * N + I]; }
    int32_t E(int32_t I, int32_t J) const { return MinE[size_t(J) * N + I]; }
    // Max height and min exposure start over the aligned square of side 2^L at column (I, J).
    void Square(int32_t I, int32_t J, int32_t L, int32_t& Hi, int32_t& Lo) const
    {
        const int32_t Side = N >> L;
        const size_t K = LevelAt[L] + size_t(J >> L) * Side + size_t(I >> L);
        Hi = MaxH[K];
        Lo = MinE[K];
    }
};

int32_t Log2(int64_t V)
{
    int32_t L = 0;
    while ((int64_t(1) << L) < V) ++L;
    return L;
}

void* BeginTile(sbr_world_box Tile, const void*, const sbr_allocator* Alloc)
{
    if (Tile.Size < 1 || Tile.Size > (int64_t(1) << 14)) return nullptr;
    const int32_t N = int32_t(Tile.Size), Levels = Log2(Tile.Size) + 1;
    size_t Pyramid = 0;
    for (int32_t L = 0; L < Levels; ++L) Pyramid += size_t(N >> L) * size_t(N >> L);
    const size_t A = size_t(N) + 2;
    const size_t Bytes = sizeof(TileField) + sizeof(size_t) * size_t(Levels) + 2 * sizeof(int32_t) * Pyramid +
                         3 * sizeof(float) * size_t(N) * size_t(N) + sizeof(int32_t) * A * A +
                         sizeof(TileField::ColumnLeaf) * size_t(N) * size_t(N) + 16;
    void* Mem = Alloc->Alloc ? Alloc->Alloc(Bytes, alignof(std::max_align_t), Alloc->UserData) : std::malloc(Bytes);
    if (!Mem) return nullptr;
    auto* F = new (Mem) TileField{};
    F->X0 = Tile.Min.X;
    F->Y0 = Tile.Min.Y;
    F->Z0 = Tile.Min.Z;
    F->N = N;
    F->Levels = Levels;
    F->Bytes = Bytes;
    F->Block = Mem;
    char* Cur = static_cast<char*>(Mem) + sizeof(TileField);
    F->LevelAt = reinterpret_cast<size_t*>(Cur);
    Cur += sizeof(size_t) * size_t(Levels);
    F->MaxH = reinterpret_cast<int32_t*>(Cur);
    Cur += sizeof(int32_t) * Pyramid;
    F->MinE = reinterpret_cast<int32_t*>(Cur);
    Cur += sizeof(int32_t) * Pyramid;
    F->Normal = reinterpret_cast<sbrv3*>(Cur);
    Cur += 3 * sizeof(float) * size_t(N) * size_t(N);
    F->Column = reinterpret_cast<TileField::ColumnLeaf*>(Cur);
    Cur += sizeof(TileField::ColumnLeaf) * size_t(N) * size_t(N);
    int32_t* Apron = reinterpret_cast<int32_t*>(Cur); // (N + 2)^2 heights, column (-1, -1) first

    // Per-axis terms for the interior columns (the same expressions as DirectHeight), and the
    // diagonal term by p + q, which is contiguous over the interior of one tile.
    const int64_t P0 = Wrap(Tile.Min.X), Q0 = Wrap(Tile.Min.Z);
    const bool Contiguous = P0 + N <= kPeriod && Q0 + N <= kPeriod;
    std::vector<double> TA(N), TC(N), TB(N), TD(N), TE(2 * size_t(N));
    for (int32_t I = 0; I < N; ++I)
    {
        TA[I] = SinA(Wrap(P0 + I));
        TC[I] = SinC(Wrap(P0 + I));
        TB[I] = CosB(Wrap(Q0 + I));
        TD[I] = SinD(Wrap(Q0 + I));
    }
    if (Contiguous)
        for (int32_t K = 0; K < 2 * N - 1; ++K) TE[K] = SinE(P0 + Q0 + K);
    // The gradient's terms per axis (and by p + q), then the normal per column.
    {
        std::vector<double> CA(N), CC(N), SB(N), CD(N), CE(2 * size_t(N));
        for (int32_t I = 0; I < N; ++I)
        {
            CA[I] = std::cos(kTau * double(Wrap(P0 + I)) / 4096.0);
            CC[I] = std::cos(kTau * double(Wrap(P0 + I)) / 64.0);
            SB[I] = std::sin(kTau * double(Wrap(Q0 + I)) / 2048.0);
            CD[I] = std::cos(kTau * double(Wrap(Q0 + I)) / 128.0);
        }
        if (Contiguous)
            for (int32_t K = 0; K < 2 * N - 1; ++K) CE[K] = std::cos(kTau * double(P0 + Q0 + K) / 512.0);
        std::vector<double> Dx(N), Dz(N);
        for (int32_t J = 0; J < N; ++J)
        {
            for (int32_t I = 0; I < N; ++I)
            {
                const double Ce = Contiguous ? CE[I + J] : std::cos(kTau * double(Wrap(P0 + I) + Wrap(Q0 + J)) / 512.0);
                Gradient(TA[I], CA[I], SB[J], TB[J], Ce, TC[I], CC[I], TD[J], CD[J], Dx[I], Dz[I]);
            }
            sbr::build::GradientNormals(Dx.data(), Dz.data(), size_t(N), F->Normal + size_t(J) * N);
        }
        sbr::build::PackColumnNormals(F->Normal, size_t(N) * size_t(N), F->Column);
    }
    F->UpPacked = SBR_PackNormal(sbrv3{0, 1, 0});
    F->UpValue = SBR_UnpackNormal(F->UpPacked);
    for (int K = 0; K < 3; ++K)
    {
        F->BandPacked[K] = SBR_PackColour(kBand[K]);
        F->BandValue[K] = SBR_UnpackColour(F->BandPacked[K]);
    }
    // The apron's columns (I or J at -1 or N) are DirectHeight's: the per-axis terms of the rows
    // and columns just outside the tile once each, the diagonal term per column.
    const int32_t Edge[2] = {-1, N};
    double EA[2], EC[2], EB[2], ED[2];
    for (int K = 0; K < 2; ++K)
    {
        EA[K] = SinA(Wrap(P0 + Edge[K]));
        EC[K] = SinC(Wrap(P0 + Edge[K]));
        EB[K] = CosB(Wrap(Q0 + Edge[K]));
        ED[K] = SinD(Wrap(Q0 + Edge[K]));
    }
    for (int32_t J = -1; J <= N; ++J)
        for (int32_t I = -1; I <= N; ++I)
        {
            int64_t H;
            const bool InI = I >= 0 && I < N, InJ = J >= 0 && J < N;
            if (InI && InJ)
                H = HeightOf(TA[I], TB[J], Contiguous ? TE[I + J] : SinE(Wrap(P0 + I) + Wrap(Q0 + J)), TC[I], TD[J]);
            else
                H = HeightOf(InI ? TA[I] : EA[I >= 0], InJ ? TB[J] : EB[J >= 0], SinE(Wrap(P0 + I) + Wrap(Q0 + J)),
                             InI ? TC[I] : EC[I >= 0], InJ ? TD[J] : ED[J >= 0]);
            Apron[size_t(J + 1) * A + size_t(I + 1)] = int32_t(H);
        }
    for (int32_t L = 0, Off = 0; L < Levels; ++L)
    {
        F->LevelAt[L] = size_t(Off);
        Off += (N >> L) * (N >> L);
    }
    for (int32_t J = 0; J < N; ++J)
        for (int32_t I = 0; I < N; ++I)
        {
            const int32_t* C = Apron + size_t(J + 1) * A + size_t(I + 1);
            const int32_t H = C[0];
            int32_t E = std::min({H - 1, C[-1], C[1], C[-int64_t(A)], C[int64_t(A)]});
            F->MaxH[size_t(J) * N + I] = H;
            F->MinE[size_t(J) * N + I] = std::max(E, 0);
            F->Column[size_t(J) * N + I].ExposedFrom = std::max(E, 0);
        }
    for (int32_t L = 1; L < Levels; ++L)
    {
        const int32_t S = N >> L, PS = N >> (L - 1);
        const size_t Lo = F->LevelAt[L], Pl = F->LevelAt[L - 1];
        for (int32_t J = 0; J < S; ++J)
            for (int32_t I = 0; I < S; ++I)
            {
                const size_t C0 = Pl + size_t(2 * J) * PS + size_t(2 * I), C1 = C0 + size_t(PS);
                F->MaxH[Lo + size_t(J) * S + I] =
                    std::max({F->MaxH[C0], F->MaxH[C0 + 1], F->MaxH[C1], F->MaxH[C1 + 1]});
                F->MinE[Lo + size_t(J) * S + I] =
                    std::min({F->MinE[C0], F->MinE[C0 + 1], F->MinE[C1], F->MinE[C1 + 1]});
            }
    }
    return F;
}

void EndTile(void* Data, const void*, const sbr_allocator* Alloc)
{
    if (!Data) return;
    auto* F = static_cast<TileField*>(Data);
    void* Mem = F->Block;
    const size_t Bytes = F->Bytes;
    F->~TileField();
    if (Alloc->Free) Alloc->Free(Mem, Bytes, Alloc->UserData);
    else std::free(Mem);
}

// Classification of a box whose columns' max height is Hi and min exposure start Lo.
inline sbr_shape_class Classify(int64_t Y0, int64_t S, int32_t Hi, int32_t Lo)
{
    if (Y0 + S <= 0 || Y0 >= Hi) return SBR_SHAPE_EMPTY;
    if (Y0 >= 0 && Y0 + S <= Lo && Band(Y0) == Band(Y0 + S - 1)) return SBR_SHAPE_FULL;
    return SBR_SHAPE_PARTIAL;
}

sbr_shape_class Shape(sbr_world_box B, const void* U)
{
    const auto* F = static_cast<const TileField*>(U);
    if (!F) return SBR_SHAPE_EMPTY;
    const int32_t I = int32_t(B.Min.X - F->X0), J = int32_t(B.Min.Z - F->Z0);
    if (B.Size == 1) return (B.Min.Y >= 0 && B.Min.Y < F->H(I, J)) ? SBR_SHAPE_PARTIAL : SBR_SHAPE_EMPTY;
    int32_t Hi, Lo;
    F->Square(I, J, Log2(B.Size), Hi, Lo);
    return Classify(B.Min.Y, B.Size, Hi, Lo);
}

void Children(sbr_world_box B, const void* U, uint8_t* Occ, uint8_t* Full)
{
    const auto* F = static_cast<const TileField*>(U);
    *Occ = *Full = 0;
    if (!F) return;
    const int64_t H = B.Size / 2;
    const int32_t I = int32_t(B.Min.X - F->X0), J = int32_t(B.Min.Z - F->Z0), L = Log2(H);
    uint32_t O = 0, Fl = 0;
    for (uint32_t Q = 0; Q < 4; ++Q)
    {
        const int32_t CI = I + int32_t((Q & 1) * H), CJ = J + int32_t((Q >> 1) * H);
        int32_t Hi, Lo;
        if (H == 1)
        {
            Hi = F->H(CI, CJ);
            Lo = -1; // single voxels are never FULL here: PARTIAL means occupied
        }
        else
            F->Square(CI, CJ, L, Hi, Lo);
        for (uint32_t Y = 0; Y < 2; ++Y)
        {
            const uint32_t Oct = (Q & 1) | Y << 1 | (Q >> 1) << 2;
            const sbr_shape_class C = Classify(B.Min.Y + int64_t(Y) * H, H, Hi, Lo);
            O |= uint32_t(C != SBR_SHAPE_EMPTY) << Oct;
            Fl |= uint32_t(C == SBR_SHAPE_FULL) << Oct;
        }
    }
    *Occ = uint8_t(O);
    *Full = uint8_t(Fl);
}

sbrv3 Colour(sbr_world_box B, const void*) { return kBand[Band(B.Min.Y)]; }

sbrv3 Normal(sbr_world_box B, const void* U)
{
    const auto* F = static_cast<const TileField*>(U);
    if (!F || B.Size != 1) return sbrv3{0, 1, 0}; // coarse leaves hold enclosed voxels only
    const int32_t I = int32_t(B.Min.X - F->X0), J = int32_t(B.Min.Z - F->Z0);
    if (B.Min.Y < F->E(I, J)) return sbrv3{0, 1, 0};
    return F->Normal[size_t(J) * F->N + I];
}

} // namespace

namespace sbr {
namespace world {
bool TileHeightField(const sbr_world_generator& G, const void* TileData, build::HeightField* Out)
{
    if (G.Shape != Shape || !TileData) return false;
    const auto* F = static_cast<const TileField*>(TileData);
    build::HeightField H;
    H.Log2 = uint32_t(F->Levels - 1);
    H.Y0 = F->Y0;
    H.Floor = 0;
    H.LevelAt = F->LevelAt;
    H.MaxHeight = F->MaxH;
    H.MinExposed = F->MinE;
    H.Columns = F->Column;
    H.Layers = 3; // the bands of Band()
    H.LayerTop[0] = 70;
    H.LayerTop[1] = 120;
    for (int K = 0; K < 3; ++K)
    {
        H.LayerColour[K] = F->BandPacked[K];
        H.LayerColourValue[K] = F->BandValue[K];
    }
    H.Enclosed = F->UpPacked;
    H.EnclosedValue = F->UpValue;
    *Out = H;
    return true;
}
} // namespace world
} // namespace sbr

extern "C" {

SBR_API sbr_world_generator SBR_W8TerrainGenerator(void)
{
    sbr_world_generator G{};
    G.Shape = Shape;
    G.Children = Children;
    G.Colour = Colour;
    G.Normal = Normal;
    G.UserData = nullptr;
    G.Name = "w8_terrain";
    G.Parameters = "";
    G.BeginTile = BeginTile;
    G.EndTile = EndTile;
    return G;
}

SBR_API int64_t SBR_W8TerrainHeight(int64_t X, int64_t Z) { return DirectHeight(X, Z); }

} // extern "C"
