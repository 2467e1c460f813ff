// The surface pass of the voxeliser: which triangles meet which bricks (pass 1, on the brick grid),
// then every voxel of a brick whose closed box a triangle touches, with area-weighted attributes
// (pass 2, VoxeliseBrick). In a brick each triangle visits only the voxel columns its projection
// crosses (Enumerate), a few candidate voxels per column from its plane, each decided by the exact
// test; attributes accumulate in the worker's 32^3 scratch brick, whose bit mask yields the voxels
// already sorted.
#include "core/bits.h"
#include "core/parallel.h"
#include "import/voxelise_passes.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>

namespace sbr {
namespace import {
namespace {

// sRGB 8-bit to linear.
struct SrgbTable
{
    float V[256];
    SrgbTable()
    {
        for (int I = 0; I < 256; ++I)
        {
            double C = I / 255.0;
            V[I] = float(C <= 0.04045 ? C / 12.92 : std::pow((C + 0.055) / 1.055, 2.4));
        }
    }
};
const SrgbTable& Srgb()
{
    static const SrgbTable T;
    return T;
}

int Wrap(int I, int N, int Mode)
{
    if (Mode == 33071) return std::min(std::max(I, 0), N - 1); // CLAMP_TO_EDGE
    if (Mode == 33648)                                          // MIRRORED_REPEAT
    {
        int P = 2 * N;
        int M = ((I % P) + P) % P;
        return M < N ? M : P - 1 - M;
    }
    return ((I % N) + N) % N; // REPEAT
}

// Linear RGB of a texture at (U, V) (bilinear unless the sampler says NEAREST).
void SampleTexture(const Texture& T, double U, double V, float Out[3])
{
    const float* L = Srgb().V;
    if (!std::isfinite(U)) U = 0;
    if (!std::isfinite(V)) V = 0;
    U = std::fmod(U, 1 << 20), V = std::fmod(V, 1 << 20); // keep the texel index in int range
    const double X = U * T.W - 0.5, Y = V * T.H - 0.5;
    if (T.Nearest)
    {
        int Ix = Wrap(int(std::floor(X + 0.5)), T.W, T.WrapS), Iy = Wrap(int(std::floor(Y + 0.5)), T.H, T.WrapT);
        const uint8_t* P = &T.RGBA[(size_t(Iy) * size_t(T.W) + size_t(Ix)) * 4];
        for (int C = 0; C < 3; ++C) Out[C] = L[P[C]];
        return;
    }
    const double Fx = Floor(X), Fy = Floor(Y);
    const float Tx = float(X - Fx), Ty = float(Y - Fy);
    const int X0 = Wrap(int(Fx), T.W, T.WrapS), X1 = Wrap(int(Fx) + 1, T.W, T.WrapS);
    const int Y0 = Wrap(int(Fy), T.H, T.WrapT), Y1 = Wrap(int(Fy) + 1, T.H, T.WrapT);
    auto Px = [&](int Ix, int Iy) { return &T.RGBA[(size_t(Iy) * size_t(T.W) + size_t(Ix)) * 4]; };
    const uint8_t *A = Px(X0, Y0), *B = Px(X1, Y0), *C = Px(X0, Y1), *D = Px(X1, Y1);
    for (int K = 0; K < 3; ++K)
        Out[K] = (L[A[K]] * (1 - Tx) + L[B[K]] * Tx) * (1 - Ty) + (L[C[K]] * (1 - Tx) + L[D[K]] * Tx) * Ty;
}

// Adds weight W to material value Id in voxel L's votes (V).
void Vote(MaterialVotes& V, uint32_t L, uint32_t Id, float W, std::vector<ExtraVote>& Extra)
{
    const uint32_t Inline = std::min<uint32_t>(V.N, 4);
    for (uint32_t K = 0; K < Inline; ++K)
        if (V.Id[K] == Id)
        {
            V.W[K] += W;
            return;
        }
    if (V.N < 4)
    {
        V.Id[V.N] = uint8_t(Id);
        V.W[V.N++] = W;
        return;
    }
    V.N = 5;
    Extra.push_back(ExtraVote{L, Id, W});
}

// Whether (W, Id) beats (BestW, BestId): the larger area, ties to the smaller value.
inline bool Beats(float W, uint32_t Id, float BestW, uint32_t BestId) { return W > BestW || (W == BestW && Id < BestId); }

// The winning material of voxel L; Next walks Extra (sorted by voxel, then value, in triangle
// order within a value) in step with the voxels, which come in increasing L.
uint32_t Winner(const MaterialVotes& V, uint32_t L, const std::vector<ExtraVote>& Extra, size_t& Next)
{
    uint32_t Best = V.Id[0];
    float BestW = V.W[0];
    for (uint32_t K = 1; K < std::min<uint32_t>(V.N, 4); ++K)
        if (Beats(V.W[K], V.Id[K], BestW, Best)) Best = V.Id[K], BestW = V.W[K];
    if (V.N <= 4) return Best;
    while (Next < Extra.size() && Extra[Next].Voxel < L) ++Next;
    while (Next < Extra.size() && Extra[Next].Voxel == L)
    {
        const uint32_t Id = Extra[Next].Id;
        float Sum = 0;
        for (; Next < Extra.size() && Extra[Next].Voxel == L && Extra[Next].Id == Id; ++Next) Sum += Extra[Next].W;
        if (Beats(Sum, Id, BestW, Best)) Best = Id, BestW = Sum;
    }
    return Best;
}

// Adds triangle TI to the voxels of the brick [Lo, Hi] it touches: weight its area, colour the
// material factor times the interpolated vertex colour and texture, normal the interpolated
// vertex normal (or the face normal), and (WantM) its area to its material's votes.
void AccumulateTriangle(const BrickContext& C, uint32_t TI, const int64_t Lo[3], const int64_t Hi[3],
                        BrickScratch& Ws)
{
    const Mesh& M = *C.M;
    const bool WantC = C.WantC, WantN = C.WantN;
    const uint32_t* Spread5 = C.Spread5;
    const Tri& Tr = M.Tris[TI];
    if (!MakeSetup(&C.GP[size_t(Tr.V[0]) * 3], &C.GP[size_t(Tr.V[1]) * 3], &C.GP[size_t(Tr.V[2]) * 3], Ws.S))
        return;
    const Prim& Pr = M.Prims[Tr.Prim];
    const Material& Mt = M.Materials[Pr.Material];
    const Texture* Tex = (WantC && Pr.HasUV && Mt.Texture >= 0) ? &M.Textures[size_t(Mt.Texture)] : nullptr;
    const bool Interp = (WantC && (Pr.HasColour || Tex)) || (WantN && Pr.HasNormal);
    const float Wt = float(std::max(Ws.S.Area, 1e-20));
    const double NL = 2 * Ws.S.Area;
    const float FN[3] = {float(Ws.S.N[0] / NL), float(Ws.S.N[1] / NL), float(Ws.S.N[2] / NL)};
    // Constant attributes (no per-vertex data): the material factor, the face normal.
    float CC[3] = {Mt.Factor[0], Mt.Factor[1], Mt.Factor[2]};
    // Barycentric set-up: least-squares (projection onto the plane).
    double E0[3], E1[3], D00 = 0, D01 = 0, D11 = 0;
    for (int K = 0; K < 3; ++K)
    {
        E0[K] = Ws.S.V[1][K] - Ws.S.V[0][K];
        E1[K] = Ws.S.V[2][K] - Ws.S.V[0][K];
        D00 += E0[K] * E0[K], D01 += E0[K] * E1[K], D11 += E1[K] * E1[K];
    }
    const double Den = D00 * D11 - D01 * D01;
    const Vertex* VX[3] = {&M.Verts[Tr.V[0]], &M.Verts[Tr.V[1]], &M.Verts[Tr.V[2]]};
    const bool WantM = C.WantM;
    const uint32_t MatId = WantM ? C.MaterialOf[Pr.Material] : 0;
    Enumerate(Ws.S, Lo, Hi, 0.0, [&](int64_t X, int64_t Y, int64_t Z) {
        ++Ws.Pairs;
        const uint32_t L = Spread5[X - Lo[0]] | Spread5[Y - Lo[1]] << 1 | Spread5[Z - Lo[2]] << 2;
        VoxelAccumulator& A = Ws.Scratch[L];
        float Col[3] = {CC[0], CC[1], CC[2]}, Nr[3] = {FN[0], FN[1], FN[2]};
        if (Interp)
        {
            const double Pc[3] = {double(X) + 0.5 - Ws.S.V[0][0], double(Y) + 0.5 - Ws.S.V[0][1],
                                  double(Z) + 0.5 - Ws.S.V[0][2]};
            const double D20 = Pc[0] * E0[0] + Pc[1] * E0[1] + Pc[2] * E0[2];
            const double D21 = Pc[0] * E1[0] + Pc[1] * E1[1] + Pc[2] * E1[2];
            double Bv = (D11 * D20 - D01 * D21) / Den, Bw = (D00 * D21 - D01 * D20) / Den;
            double Bu = 1 - Bv - Bw;
            if (!(Bu >= 0 && Bv >= 0 && Bw >= 0))
            {
                Bu = std::max(Bu, 0.0), Bv = std::max(Bv, 0.0), Bw = std::max(Bw, 0.0);
                double Total = Bu + Bv + Bw;
                if (!(Total > 0)) Bu = 1, Bv = Bw = 0, Total = 1;
                Bu /= Total, Bv /= Total, Bw /= Total;
            }
            const float Bf[3] = {float(Bu), float(Bv), float(Bw)};
            if (WantC && Pr.HasColour)
                for (int K = 0; K < 3; ++K) Col[K] *= Bf[0] * VX[0]->C[K] + Bf[1] * VX[1]->C[K] + Bf[2] * VX[2]->C[K];
            if (Tex)
            {
                const double Tu = Bu * VX[0]->UV[0] + Bv * VX[1]->UV[0] + Bw * VX[2]->UV[0];
                const double Tv = Bu * VX[0]->UV[1] + Bv * VX[1]->UV[1] + Bw * VX[2]->UV[1];
                float Tc[3];
                SampleTexture(*Tex, Tu, Tv, Tc);
                for (int K = 0; K < 3; ++K) Col[K] *= Tc[K];
            }
            if (WantN && Pr.HasNormal)
            {
                float Sq = 0;
                float In[3];
                for (int K = 0; K < 3; ++K)
                {
                    In[K] = Bf[0] * VX[0]->N[K] + Bf[1] * VX[1]->N[K] + Bf[2] * VX[2]->N[K];
                    Sq += In[K] * In[K];
                }
                if (Sq > 1e-12f)
                {
                    const float Inv = 1.0f / std::sqrt(Sq);
                    for (int K = 0; K < 3; ++K) Nr[K] = In[K] * Inv;
                }
            }
        }
        uint64_t& Wd = Ws.Mask[L >> 6];
        const uint64_t Bit = uint64_t(1) << (L & 63);
        if (!(Wd & Bit))
        {
            Wd |= Bit;
            A.W = 0;
            for (int K = 0; K < 3; ++K) A.C[K] = 0, A.N[K] = 0, A.N0[K] = Nr[K];
            if (WantM) Ws.Votes[L].N = 0;
        }
        if (WantM) Vote(Ws.Votes[L], L, MatId, Wt, Ws.Extra);
        A.W += Wt;
        for (int K = 0; K < 3; ++K) A.C[K] += Wt * Col[K], A.N[K] += Wt * Nr[K];
    });
}

// Writes the scratch brick's voxels in Morton order and clears its mask (and the extra votes);
// returns the record count. Solid, from depth 6: an aligned 4^3 block (one mask word) wholly
// inside with one colour and material goes out as one cell two levels up.
size_t EmitBrick(const BrickContext& C, uint64_t Prefix, BrickScratch& Ws, BrickOutput& Out)
{
    const bool WantC = C.WantC, WantN = C.WantN, Solid = C.Solid;
    const uint32_t D = C.D;
    const bool Merge4 = Solid && D >= 6 && C.LocalN >= 64;
    size_t InBrick = 0, Voxels = 0;
    for (size_t Wi = 0; Wi < Ws.Mask.size(); ++Wi)
    {
        const uint64_t Wd = Ws.Mask[Wi];
        const size_t Pc = size_t(BitCount64(Wd));
        Voxels += Pc;
        bool Cell = false;
        if (Merge4 && Wd == ~uint64_t(0))
        {
            const VoxelAccumulator* A = &Ws.Scratch[Wi * 64];
            Cell = A[0].W == 0;
            for (int K = 1; K < 64 && Cell; ++K) Cell = A[K].W == 0 && std::memcmp(&A[K].C[0], &A[0].C[0], 8) == 0;
        }
        Ws.Cell4[Wi] = Cell;
        InBrick += Cell ? 1 : Pc;
    }
    Ws.Represented += Voxels;
    const BrickDest Dst = Out.Reserve(InBrick);
    uint64_t* OC = Dst.Codes;
    uint32_t* OCol = Dst.Colours;
    uint32_t* ONrm = Dst.Normals;
    uint8_t* OLv = Dst.Levels;
    uint8_t* OMat = Dst.Materials;
    const bool WantM = C.WantM;
    if (WantM && !Ws.Extra.empty())
        std::stable_sort(Ws.Extra.begin(), Ws.Extra.end(), [](const ExtraVote& A, const ExtraVote& B) {
            return A.Voxel != B.Voxel ? A.Voxel < B.Voxel : A.Id < B.Id;
        });
    size_t NextExtra = 0;
    // The material value an interior voxel holds in C[1].
    auto InteriorMaterial = [](const VoxelAccumulator& A) {
        uint32_t M;
        std::memcpy(&M, &A.C[1], 4);
        return uint8_t(M);
    };
    for (size_t Wi = 0; Wi < Ws.Mask.size(); ++Wi)
    {
        uint64_t Bits = Ws.Mask[Wi];
        Ws.Mask[Wi] = 0;
        if (Ws.Cell4[Wi])
        {
            *OC++ = Prefix | uint64_t(Wi * 64);
            *OLv++ = uint8_t(D - 2);
            if (WantC) std::memcpy(OCol++, &Ws.Scratch[Wi * 64].C[0], 4);
            if (WantN) *ONrm++ = C.InteriorNormal;
            if (WantM) *OMat++ = InteriorMaterial(Ws.Scratch[Wi * 64]);
            continue;
        }
        while (Bits)
        {
            const uint32_t L = uint32_t(Wi * 64) + LowBit64(Bits);
            Bits &= Bits - 1;
            const VoxelAccumulator& A = Ws.Scratch[L];
            *OC++ = Prefix | L;
            if (Solid) *OLv++ = uint8_t(D);
            if (A.W == 0) // interior (solid)
            {
                if (WantC) std::memcpy(OCol++, &A.C[0], 4);
                if (WantN) *ONrm++ = C.InteriorNormal;
                if (WantM) *OMat++ = InteriorMaterial(A);
                continue;
            }
            if (WantM) *OMat++ = uint8_t(Winner(Ws.Votes[L], L, Ws.Extra, NextExtra));
            if (WantC)
            {
                const float Inv = 1.0f / A.W;
                *OCol++ = SBR_PackColour(sbrv3{A.C[0] * Inv, A.C[1] * Inv, A.C[2] * Inv});
            }
            if (WantN)
            {
                float Sq = A.N[0] * A.N[0] + A.N[1] * A.N[1] + A.N[2] * A.N[2];
                sbrv3 Nv = Sq > 1e-20f * A.W * A.W ? sbrv3{A.N[0], A.N[1], A.N[2]} : sbrv3{A.N0[0], A.N0[1], A.N0[2]};
                *ONrm++ = SBR_PackNormal(Nv); // octahedral: the length does not matter
            }
        }
    }
    Ws.Extra.clear();
    return InBrick;
}

} // namespace

bool TriangleBoxOverlap(const double V0[3], const double V1[3], const double V2[3], const double BoxMin[3], double Side)
{
    // Scale to a unit box at the origin's lattice: (V - BoxMin) / Side.
    double P[3][3];
    const double* In[3] = {V0, V1, V2};
    for (int I = 0; I < 3; ++I)
        for (int K = 0; K < 3; ++K) P[I][K] = (In[I][K] - BoxMin[K]) / Side;
    TriangleSetup S;
    if (!MakeSetup(P[0], P[1], P[2], S)) return false;
    const double Zero[3] = {0, 0, 0};
    return Overlaps(S, Zero, 0);
}

int FindBrickPairs(const Mesh& M, const std::vector<double>& BP, int SBits, int CBits, uint64_t MaxVoxels,
                   uint32_t Threads, PairChunks& Out)
{
    const size_t NT = M.Tris.size();
    const int64_t Bricks1 = int64_t(1) << CBits, BrickSide = int64_t(1) << SBits;
    const double AreaCap = double(MaxVoxels) * 1.7320508075688772; // a surface of area A meets >= A/sqrt(3) voxels
    const uint64_t PairCap = std::max<uint64_t>(uint64_t(1) << 22, MaxVoxels);
    Out.Pairs.assign(Threads, {});
    Out.Degenerate.assign(Threads, 0);
    std::atomic<uint64_t> PairCount{0};
    std::atomic<int> Error{0};
    // One fixed range of triangles per task: the area cap applies per range.
    ParallelFor(Threads, Threads, [&](size_t Chunk, uint32_t) {
        try
        {
            const size_t Begin = NT * Chunk / Threads, End = NT * (Chunk + 1) / Threads;
            const int64_t Lo[3] = {0, 0, 0}, Hi[3] = {Bricks1 - 1, Bricks1 - 1, Bricks1 - 1};
            TriangleSetup S;
            auto& Pairs = Out.Pairs[Chunk];
            double Area = 0;
            for (size_t I = Begin; I < End; ++I)
            {
                if ((I & 1023) == 0 && Error.load()) return;
                const Tri& Tr = M.Tris[I];
                if (!MakeSetup(&BP[size_t(Tr.V[0]) * 3], &BP[size_t(Tr.V[1]) * 3], &BP[size_t(Tr.V[2]) * 3], S))
                {
                    ++Out.Degenerate[Chunk];
                    continue;
                }
                Area += S.Area * double(BrickSide) * double(BrickSide);
                if (Area > AreaCap)
                {
                    Error = SBR_ERROR_OUT_OF_MEMORY;
                    return;
                }
                size_t Before = Pairs.size();
                Enumerate(S, Lo, Hi, 1e-9, [&](int64_t X, int64_t Y, int64_t Z) {
                    Pairs.push_back(BrickPair{Morton(uint64_t(X), uint64_t(Y), uint64_t(Z)), uint32_t(I)});
                });
                if (PairCount.fetch_add(Pairs.size() - Before) > PairCap)
                {
                    Error = SBR_ERROR_OUT_OF_MEMORY;
                    return;
                }
            }
        }
        catch (const std::bad_alloc&)
        {
            Error = SBR_ERROR_OUT_OF_MEMORY;
        }
    });
    return Error.load();
}

void SortBrickPairs(PairChunks& Chunks, BrickPairList& Out)
{
    std::vector<BrickPair>& Pairs = Out.Pairs;
    size_t Total = 0;
    for (auto& V : Chunks.Pairs) Total += V.size();
    Pairs.reserve(Total);
    for (auto& V : Chunks.Pairs)
    {
        Pairs.insert(Pairs.end(), V.begin(), V.end());
        std::vector<BrickPair>().swap(V);
    }
    // By brick, then triangle (the ranges are in triangle order, so stable keeps it).
    std::stable_sort(Pairs.begin(), Pairs.end(), [](const BrickPair& A, const BrickPair& B) { return A.Brick < B.Brick; });
    for (size_t I = 0; I < Pairs.size(); ++I)
        if (I == 0 || Pairs[I].Brick != Pairs[I - 1].Brick) Out.Start.push_back(I);
    Out.Start.push_back(Pairs.size());
}

size_t VoxeliseBrick(const BrickContext& C, size_t Task, BrickScratch& Ws, BrickOutput& Out)
{
    const BrickTask& It = C.Tasks[Task];
    const uint64_t Code = It.Code;
    const uint64_t Prefix = Code << C.LocalBits;
    const int SBits = C.SBits;
    size_t CB = 0, CE = 0; // the brick column's crossings
    const uint64_t Bx = CompactBits3(Code), By = CompactBits3(Code >> 1), Bz = CompactBits3(Code >> 2);
    if (C.Solid) C.Cols->Range(By * C.Bricks1 + Bx, CB, CE);
    if (It.Full) return FillFullBrick(C, Prefix, Bz, CB, CE, Ws, Out);
    const int64_t BrickSide = int64_t(1) << SBits;
    const int64_t Lo[3] = {int64_t(Bx) << SBits, int64_t(By) << SBits, int64_t(Bz) << SBits};
    const int64_t Hi[3] = {Lo[0] + BrickSide - 1, Lo[1] + BrickSide - 1, Lo[2] + BrickSide - 1};
    for (size_t Pi = It.PairBegin; Pi < It.PairEnd; ++Pi) AccumulateTriangle(C, C.Pairs[Pi].Tri, Lo, Hi, Ws);
    if (C.Solid) FillInteriorRuns(C, Bz, CB, CE, Ws);
    return EmitBrick(C, Prefix, Ws, Out);
}

} // namespace import
} // namespace sbr
