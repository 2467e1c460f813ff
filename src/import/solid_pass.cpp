// The solid pass of the voxeliser: every voxel whose centre is inside the mesh by the parity of the
// crossings of the vertical line through it below the centre. The crossings come from exact
// integer predicates on the xy projection (shared edges and vertices count once), sorted per voxel
// column into inside runs; a column crossed an odd number of times is left hollow. Bricks the
// runs cover wholly become coarse cells; the others take the runs voxel by voxel where the surface
// pass left them empty.
#include "core/parallel.h"
#include "import/voxelise_passes.h"

#include <atomic>
#include <cmath>
#include <cstring>

namespace sbr {
namespace import {
namespace {

using I128 = __int128;

// Orientation of (A, B, P) in fixed point, exact, with P perturbed by (e, e^2) so that it is
// never zero, and antisymmetric in A, B (computed from the lexicographically smaller end): a
// point on an edge shared by two triangles is inside exactly one of them.
inline int Side(const int64_t* A, const int64_t* B, int64_t Px, int64_t Py)
{
    const bool Swap = B[0] < A[0] || (B[0] == A[0] && B[1] < A[1]);
    const int64_t* Lo = Swap ? B : A;
    const int64_t* Hi = Swap ? A : B;
    const I128 E = I128(Hi[0] - Lo[0]) * I128(Py - Lo[1]) - I128(Hi[1] - Lo[1]) * I128(Px - Lo[0]);
    int S = E > 0 ? 1 : E < 0 ? -1 : 0;
    if (S == 0) S = Hi[1] != Lo[1] ? (Hi[1] < Lo[1] ? 1 : -1) : 1; // Hi.x > Lo.x when Hi.y == Lo.y
    return Swap ? -S : S;
}
inline I128 Orient(const int64_t* A, const int64_t* B, int64_t Px, int64_t Py)
{
    return I128(B[0] - A[0]) * I128(Py - A[1]) - I128(B[1] - A[1]) * I128(Px - A[0]);
}

// The vertices' xy in fixed point with F fractional bits.
struct FixedPoint
{
    std::vector<int64_t> Q; // x, y per vertex
    int F = 0;
    double Scale = 0;
    int64_t Half = 0; // 0.5
};

// False when the vertices lie too far outside the grid: |coordinate| < 2^61 keeps differences and
// their products inside 64 and 128 bits.
bool Quantise(const std::vector<double>& GP, FixedPoint& Out)
{
    const size_t NV = GP.size() / 3;
    double MaxAbs = 0;
    for (size_t I = 0; I < NV; ++I) MaxAbs = std::max({MaxAbs, std::fabs(GP[I * 3]), std::fabs(GP[I * 3 + 1])});
    if (!(MaxAbs < std::ldexp(1.0, 58))) return false;
    int F = 20;
    while (F > 1 && MaxAbs * std::ldexp(1.0, F) >= std::ldexp(1.0, 60)) --F;
    Out.F = F;
    Out.Scale = std::ldexp(1.0, F);
    Out.Q.resize(NV * 2);
    for (size_t I = 0; I < NV; ++I)
        for (int K = 0; K < 2; ++K) Out.Q[I * 2 + size_t(K)] = std::llround(GP[I * 3 + size_t(K)] * Out.Scale);
    Out.Half = int64_t(1) << (F - 1);
    return true;
}

// Appends the crossings of triangle I to Xs; returns the work done (rows, columns visited and
// crossings).
uint64_t TriangleCrossings(const Mesh& M, const std::vector<double>& GP, const FixedPoint& FP, uint32_t D, int SBits,
                           size_t I, std::vector<Crossing>& Xs)
{
    const int64_t N = int64_t(1) << D;
    const int64_t Bricks = int64_t(1) << (int(D) - SBits);
    const int F = FP.F;
    const double Scale = FP.Scale;
    uint64_t Work = 0;
    const Tri& Tr = M.Tris[I];
    const int64_t* V[3] = {&FP.Q[size_t(Tr.V[0]) * 2], &FP.Q[size_t(Tr.V[1]) * 2], &FP.Q[size_t(Tr.V[2]) * 2]};
    const I128 Area2 = Orient(V[0], V[1], V[2][0], V[2][1]);
    if (Area2 == 0) return 0; // vertical or degenerate: no generic line meets it
    const double Zv[3] = {GP[size_t(Tr.V[0]) * 3 + 2], GP[size_t(Tr.V[1]) * 3 + 2], GP[size_t(Tr.V[2]) * 3 + 2]};
    double Fx[3], Fy[3];
    for (int K = 0; K < 3; ++K) Fx[K] = double(V[K][0]) / Scale, Fy[K] = double(V[K][1]) / Scale;
    const double YMin = std::min({Fy[0], Fy[1], Fy[2]}), YMax = std::max({Fy[0], Fy[1], Fy[2]});
    const double XMin = std::min({Fx[0], Fx[1], Fx[2]}), XMax = std::max({Fx[0], Fx[1], Fx[2]});
    // Columns whose centre c + 0.5 may lie in the projection (one column of margin).
    const int64_t Y0 = std::max<int64_t>(0, int64_t(std::floor(YMin - 0.5)) - 1);
    const int64_t Y1 = std::min<int64_t>(N - 1, int64_t(std::ceil(YMax - 0.5)) + 1);
    if (Y0 > Y1 || XMax < -1 || XMin > double(N) + 1) return 0;
    for (int64_t Y = Y0; Y <= Y1; ++Y)
    {
        const double Yc = double(Y) + 0.5;
        double Lo = 1e300, Hi = -1e300;
        for (int E = 0; E < 3; ++E)
        {
            const int A = E, B = (E + 1) % 3;
            if ((Fy[A] - Yc) * (Fy[B] - Yc) > 0) continue;
            if (Fy[A] == Fy[B])
            {
                Lo = std::min({Lo, Fx[A], Fx[B]}), Hi = std::max({Hi, Fx[A], Fx[B]});
                continue;
            }
            const double X = Fx[A] + (Yc - Fy[A]) * (Fx[B] - Fx[A]) / (Fy[B] - Fy[A]);
            Lo = std::min(Lo, X), Hi = std::max(Hi, X);
        }
        if (Lo > Hi) continue;
        const int64_t X0 = std::max<int64_t>(0, int64_t(std::floor(std::max(Lo, -2.0) - 0.5)) - 1);
        const int64_t X1 = std::min<int64_t>(N - 1, int64_t(std::ceil(std::min(Hi, double(N) + 2) - 0.5)) + 1);
        Work += 1 + uint64_t(std::max<int64_t>(0, X1 - X0 + 1));
        const int64_t Py = (Y << F) + FP.Half;
        for (int64_t X = X0; X <= X1; ++X)
        {
            const int64_t Px = (X << F) + FP.Half;
            const int S0 = Side(V[0], V[1], Px, Py);
            if (Side(V[1], V[2], Px, Py) != S0 || Side(V[2], V[0], Px, Py) != S0) continue;
            // Height by barycentric weights (exact, then one rounding each).
            const double W0 = double(Orient(V[1], V[2], Px, Py)), W1 = double(Orient(V[2], V[0], Px, Py));
            const double W2 = double(Orient(V[0], V[1], Px, Py)), WS = double(Area2);
            const double Z = (W0 * Zv[0] + W1 * Zv[1] + W2 * Zv[2]) / WS;
            double Tz = std::floor(Z - 0.5) + 1;
            Tz = std::min(double(N), std::max(0.0, Tz));
            const uint64_t Col = uint64_t((Y >> SBits) * Bricks + (X >> SBits)) << (2 * SBits) |
                                 uint64_t(Y & ((1 << SBits) - 1)) << SBits | uint64_t(X & ((1 << SBits) - 1));
            Xs.push_back(Crossing{Col << kTBits | uint64_t(Tz), uint32_t(I)});
            ++Work;
        }
    }
    return Work;
}

// Concatenates the ranges' crossings (releasing them), sorts them and indexes the brick columns;
// counts the open columns.
void SortColumns(std::vector<std::vector<Crossing>>& Per, int SBits, SolidColumns& Out)
{
    size_t Total = 0;
    for (auto& V : Per) Total += V.size();
    Out.X.reserve(Total);
    for (auto& V : Per)
    {
        Out.X.insert(Out.X.end(), V.begin(), V.end());
        std::vector<Crossing>().swap(V);
    }
    std::sort(Out.X.begin(), Out.X.end(),
              [](const Crossing& A, const Crossing& B) { return A.Key < B.Key || (A.Key == B.Key && A.Tri < B.Tri); });
    const int BShift = kTBits + 2 * SBits;
    for (size_t I = 0; I < Out.X.size(); ++I)
    {
        if (I == 0 || (Out.X[I].Key >> BShift) != (Out.X[I - 1].Key >> BShift))
            Out.Columns.emplace_back(Out.X[I].Key >> BShift, I);
        if (I == 0 || (Out.X[I].Key >> kTBits) != (Out.X[I - 1].Key >> kTBits))
        {
            size_t J = I + 1;
            while (J < Out.X.size() && (Out.X[J].Key >> kTBits) == (Out.X[I].Key >> kTBits)) ++J;
            Out.OpenColumns += (J - I) & 1;
        }
    }
}

} // namespace

int BuildColumns(const Mesh& M, const std::vector<double>& GP, uint32_t D, int SBits, uint32_t Threads,
                 uint64_t WorkCap, SolidColumns& Out)
{
    const size_t NT = M.Tris.size();
    FixedPoint FP;
    if (!Quantise(GP, FP)) return SBR_ERROR_INVALID_ARGUMENT;
    std::atomic<uint64_t> Work{0};
    std::atomic<int> Error{0};
    std::vector<std::vector<Crossing>> Per(Threads);
    ParallelFor(Threads, Threads, [&](size_t Chunk, uint32_t) {
        try
        {
            auto& Xs = Per[Chunk];
            uint64_t Local = 0;
            for (size_t I = NT * Chunk / Threads, End = NT * (Chunk + 1) / Threads; I < End; ++I)
            {
                if ((I & 255) == 0)
                {
                    if (Error.load()) return;
                    if (Work.fetch_add(Local) + Local > WorkCap)
                    {
                        Error = SBR_ERROR_OUT_OF_MEMORY;
                        return;
                    }
                    Local = 0;
                }
                Local += TriangleCrossings(M, GP, FP, D, SBits, I, Xs);
            }
            if (Work.fetch_add(Local) + Local > WorkCap) Error = SBR_ERROR_OUT_OF_MEMORY;
        }
        catch (const std::bad_alloc&)
        {
            Error = SBR_ERROR_OUT_OF_MEMORY;
        }
    });
    if (Error) return Error.load();
    SortColumns(Per, SBits, Out);
    return 0;
}

bool InsideBricks(const SolidColumns& Cols, int SBits, uint64_t Bricks1, uint64_t MaxCells,
                  std::vector<uint64_t>& Inside)
{
    // Per brick column: how many of its S^2 columns cover each brick wholly (a difference list
    // over bz), and which bricks runs reach partly.
    const uint64_t BrickSide = uint64_t(1) << SBits;
    std::vector<std::pair<uint64_t, int64_t>> Events;
    std::vector<uint64_t> Part;
    const uint64_t S2 = uint64_t(1) << (2 * SBits);
    for (size_t C = 0; C < Cols.Columns.size(); ++C)
    {
        const uint64_t BC = Cols.Columns[C].first;
        const uint64_t Bx = BC % Bricks1, By = BC / Bricks1;
        const size_t B0 = Cols.Columns[C].second, B1 = C + 1 < Cols.Columns.size() ? Cols.Columns[C + 1].second : Cols.X.size();
        Events.clear();
        Part.clear();
        Cols.Runs(B0, B1, SBits, [&](uint32_t, uint64_t A, uint64_t B, uint32_t) {
            const uint64_t F0 = (A + BrickSide - 1) >> SBits, F1 = B >> SBits;
            if (F0 < F1) Events.emplace_back(F0, 1), Events.emplace_back(F1, -1);
            if ((A >> SBits) < F0 || F0 >= F1) Part.push_back(A >> SBits);
            if (((B - 1) >> SBits) >= F1 && (B - 1) >> SBits != A >> SBits) Part.push_back((B - 1) >> SBits);
        });
        std::sort(Events.begin(), Events.end());
        std::sort(Part.begin(), Part.end());
        Part.erase(std::unique(Part.begin(), Part.end()), Part.end());
        int64_t Cover = 0;
        size_t PI = 0;
        for (size_t I = 0; I < Events.size();)
        {
            const uint64_t Z = Events[I].first;
            while (I < Events.size() && Events[I].first == Z) Cover += Events[I++].second;
            const uint64_t ZEnd = I < Events.size() ? Events[I].first : Z;
            if (Cover <= 0) continue;
            if (Inside.size() + (ZEnd - Z) > MaxCells) return false;
            for (uint64_t Bz = Z; Bz < ZEnd; ++Bz)
            {
                while (PI < Part.size() && Part[PI] < Bz) Inside.push_back(Morton(Bx, By, Part[PI++]) << 1);
                const bool Partly = PI < Part.size() && Part[PI] == Bz;
                if (Partly) ++PI;
                Inside.push_back(Morton(Bx, By, Bz) << 1 | (uint64_t(Cover) == S2 && !Partly ? 1u : 0u));
            }
        }
        while (PI < Part.size()) Inside.push_back(Morton(Bx, By, Part[PI++]) << 1);
    }
    std::sort(Inside.begin(), Inside.end());
    return true;
}

size_t FillFullBrick(const BrickContext& C, uint64_t Prefix, uint64_t Bz, size_t CB, size_t CE, BrickScratch& Ws,
                     BrickOutput& Out)
{
    // Column 0 is valid: every column covers a full brick.
    const int SBits = C.SBits;
    uint32_t Opener = 0;
    C.Cols->Runs(CB, CE, SBits, [&](uint32_t L, uint64_t A, uint64_t B, uint32_t Tri) {
        if (L == 0 && A <= (Bz << SBits) && B > (Bz << SBits)) Opener = Tri;
    });
    const BrickDest Dst = Out.Reserve(C.CellsPerBrick);
    const uint32_t Col = C.WantC ? C.InteriorColour(Opener) : 0;
    const uint8_t Mat = uint8_t(C.TriangleMaterial(Opener));
    for (uint32_t Ci = 0; Ci < C.CellsPerBrick; ++Ci)
    {
        Dst.Codes[Ci] = Prefix | uint64_t(Ci) << (3 * (C.D - C.CellLevel));
        Dst.Levels[Ci] = uint8_t(C.CellLevel);
        if (C.WantC) Dst.Colours[Ci] = Col;
        if (C.WantN) Dst.Normals[Ci] = C.InteriorNormal;
        if (C.WantM) Dst.Materials[Ci] = Mat;
    }
    Ws.Represented += uint64_t(1) << (3 * SBits);
    return size_t(C.CellsPerBrick);
}

void FillInteriorRuns(const BrickContext& C, uint64_t Bz, size_t CB, size_t CE, BrickScratch& Ws)
{
    const int SBits = C.SBits;
    const uint32_t* Spread5 = C.Spread5;
    const uint64_t Z0 = Bz << SBits, Z1 = Z0 + (uint64_t(1) << SBits);
    const uint32_t LM = (1u << SBits) - 1;
    C.Cols->Runs(CB, CE, SBits, [&](uint32_t L, uint64_t A, uint64_t B, uint32_t Tri) {
        A = std::max(A, Z0), B = std::min(B, Z1);
        if (A >= B) return;
        const uint32_t XY = Spread5[L & LM] | Spread5[(L >> SBits) & LM] << 1;
        const uint32_t Col = C.WantC ? C.InteriorColour(Tri) : 0;
        const uint32_t Mat = C.TriangleMaterial(Tri);
        for (uint64_t Z = A; Z < B; ++Z)
        {
            const uint32_t Li = XY | Spread5[Z - Z0] << 2;
            uint64_t& Wd = Ws.Mask[Li >> 6];
            const uint64_t Bit = uint64_t(1) << (Li & 63);
            if (Wd & Bit) continue;
            Wd |= Bit;
            VoxelAccumulator& Ac = Ws.Scratch[Li];
            Ac.W = 0; // interior: Col in C[0] and Mat in C[1] as bits
            std::memcpy(&Ac.C[0], &Col, 4);
            std::memcpy(&Ac.C[1], &Mat, 4);
        }
    });
}

} // namespace import
} // namespace sbr
