// Surface voxelisation of a triangle list into sorted (Morton code, colour, normal) records.
//
// Triangle-box overlap: the separating axis test of
//   T. Akenine-Moeller, "Fast 3D Triangle-Box Overlap Testing", Journal of Graphics Tools 6(1),
//   2001, pp. 29-33,
// on closed boxes (touching counts): the 3 box normals (the bounding boxes), the triangle normal
// (the plane against the box) and the 9 cross products of an edge with a box axis. As in
// M. Schwarz and H.-P. Seidel, "Fast Parallel Surface and Solid Voxelization on GPUs" (SIGGRAPH
// Asia 2010), the projections of the triangle onto those axes are computed once per triangle, so
// that one box costs a dot product and two comparisons per axis; the test is the same.
//
// Speed without a hash map or a dense grid: the grid is cut into bricks of 32^3 voxels (the
// Morton prefix of a voxel is its brick). A first pass runs the same exact test on the brick grid
// (box side 32, a hair of slack so that rounding can only add bricks) and lists (brick, triangle)
// pairs, sorted by brick code. Bricks are then voxelised independently, by both cores, in Morton
// order: each triangle of a brick visits only the voxel columns its projection crosses (scan
// lines along its dominant axis), a few candidate voxels per column from its plane, each decided
// by the exact test; attributes accumulate in a 32^3 scratch brick (1 MiB per thread, reused)
// whose occupancy bit mask, read in order, yields the brick's voxels already sorted. Bricks in
// Morton order concatenate to the sorted list. Triangles of a brick are visited in triangle order
// by one thread, so the float sums (and so the result) do not depend on the thread count.
#include "core/bits.h"
#include "core/error.h"
#include "build/cell_source.h"
#include "import/import.h"
#include "core/scene.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <memory>
#include <thread>

namespace sbr {
namespace import {
namespace {

constexpr int kBrickBits = 5; // 32 voxels per brick side
constexpr double kEps = 1e-6; // widening of candidate ranges (voxel units); the exact test decides

uint64_t Spread3(uint64_t V)
{
    V &= 0x1FFFFF;
    V = (V | V << 32) & 0x1F00000000FFFFull;
    V = (V | V << 16) & 0x1F0000FF0000FFull;
    V = (V | V << 8) & 0x100F00F00F00F00Full;
    V = (V | V << 4) & 0x10C30C30C30C30C3ull;
    V = (V | V << 2) & 0x1249249249249249ull;
    return V;
}
uint64_t Morton(uint64_t X, uint64_t Y, uint64_t Z) { return Spread3(X) | Spread3(Y) << 1 | Spread3(Z) << 2; }
uint32_t Compact3(uint64_t V)
{
    V &= 0x1249249249249249ull;
    V = (V ^ (V >> 2)) & 0x10C30C30C30C30C3ull;
    V = (V ^ (V >> 4)) & 0x100F00F00F00F00Full;
    V = (V ^ (V >> 8)) & 0x1F0000FF0000FFull;
    V = (V ^ (V >> 16)) & 0x1F00000000FFFFull;
    V = (V ^ (V >> 32)) & 0x1FFFFF;
    return uint32_t(V);
}

// Per-triangle quantities of the separating axis test.
struct Setup
{
    double V[3][3];
    double N[3];
    double PlaneD;  // N . V0
    double NSum;    // |Nx| + |Ny| + |Nz|
    double Bmin[3], Bmax[3];
    double A[9][3]; // edge x axis
    double Pmin[9], Pmax[9], ASum[9];
    int W, U, Vv;   // dominant normal axis and the two others
    double Area;    // in squared box units
};

void Cross(const double* A, const double* B, double* R)
{
    R[0] = A[1] * B[2] - A[2] * B[1];
    R[1] = A[2] * B[0] - A[0] * B[2];
    R[2] = A[0] * B[1] - A[1] * B[0];
}

// False for a zero-area triangle (exactly zero normal).
bool MakeSetup(const double* P0, const double* P1, const double* P2, Setup& S)
{
    const double* P[3] = {P0, P1, P2};
    for (int I = 0; I < 3; ++I)
        for (int K = 0; K < 3; ++K) S.V[I][K] = P[I][K];
    double E[3][3];
    for (int K = 0; K < 3; ++K)
    {
        E[0][K] = P1[K] - P0[K];
        E[1][K] = P2[K] - P1[K];
        E[2][K] = P0[K] - P2[K];
    }
    Cross(E[0], E[1], S.N);
    if (S.N[0] == 0 && S.N[1] == 0 && S.N[2] == 0) return false;
    S.PlaneD = S.N[0] * P0[0] + S.N[1] * P0[1] + S.N[2] * P0[2];
    S.NSum = std::fabs(S.N[0]) + std::fabs(S.N[1]) + std::fabs(S.N[2]);
    S.Area = 0.5 * std::sqrt(S.N[0] * S.N[0] + S.N[1] * S.N[1] + S.N[2] * S.N[2]);
    for (int K = 0; K < 3; ++K)
    {
        S.Bmin[K] = std::min(P0[K], std::min(P1[K], P2[K]));
        S.Bmax[K] = std::max(P0[K], std::max(P1[K], P2[K]));
    }
    for (int K = 0; K < 3; ++K)     // box axis
        for (int J = 0; J < 3; ++J) // edge
        {
            double* A = S.A[K * 3 + J];
            const double* e = E[J];
            if (K == 0) A[0] = 0, A[1] = -e[2], A[2] = e[1];
            else if (K == 1) A[0] = e[2], A[1] = 0, A[2] = -e[0];
            else A[0] = -e[1], A[1] = e[0], A[2] = 0;
            double Mn = 1e300, Mx = -1e300;
            for (int I = 0; I < 3; ++I)
            {
                double Pr = A[0] * P[I][0] + A[1] * P[I][1] + A[2] * P[I][2];
                Mn = std::min(Mn, Pr);
                Mx = std::max(Mx, Pr);
            }
            S.Pmin[K * 3 + J] = Mn;
            S.Pmax[K * 3 + J] = Mx;
            S.ASum[K * 3 + J] = std::fabs(A[0]) + std::fabs(A[1]) + std::fabs(A[2]);
        }
    double AN[3] = {std::fabs(S.N[0]), std::fabs(S.N[1]), std::fabs(S.N[2])};
    S.W = AN[0] >= AN[1] ? (AN[0] >= AN[2] ? 0 : 2) : (AN[1] >= AN[2] ? 1 : 2);
    S.U = (S.W + 1) % 3;
    S.Vv = (S.W + 2) % 3;
    return true;
}

// Does the closed box [B, B + 1] (each axis; grown by Slack on every side) meet the triangle?
inline bool Overlaps(const Setup& S, const double B[3], double Slack)
{
    for (int K = 0; K < 3; ++K)
        if (B[K] - Slack > S.Bmax[K] || B[K] + 1 + Slack < S.Bmin[K]) return false;
    const double H = 0.5 + Slack;
    const double C[3] = {B[0] + 0.5, B[1] + 0.5, B[2] + 0.5};
    const double D = S.N[0] * C[0] + S.N[1] * C[1] + S.N[2] * C[2] - S.PlaneD;
    if (std::fabs(D) > H * S.NSum) return false;
    for (int I = 0; I < 9; ++I)
    {
        const double Pc = S.A[I][0] * C[0] + S.A[I][1] * C[1] + S.A[I][2] * C[2];
        const double R = H * S.ASum[I];
        if (S.Pmin[I] - Pc > R || S.Pmax[I] - Pc < -R) return false;
    }
    return true;
}

// floor and ceil for |V| < 2^62 without a libm call (x86-64 baseline has no rounding instruction).
inline double Floor(double V)
{
    const double T = double(int64_t(V));
    return T > V ? T - 1 : T;
}
inline double Ceil(double V)
{
    const double T = double(int64_t(V));
    return T < V ? T + 1 : T;
}

// floor(V) clamped to [Lo, Hi] without overflowing an int.
inline int64_t ClampFloor(double V, int64_t Lo, int64_t Hi)
{
    if (!(V > double(Lo))) return Lo;
    if (V >= double(Hi)) return Hi;
    return int64_t(Floor(V));
}
// ClampFloor(ceil(V) - 1, ...), with V clamped first so that Ceil stays in range.
inline int64_t ClampCeilM1(double V, int64_t Lo, int64_t Hi)
{
    if (!(V > double(Lo))) return Lo;
    if (V >= double(Hi) + 1) return Hi;
    return std::min(Hi, std::max(Lo, int64_t(Ceil(V)) - 1));
}

// Calls Emit(x, y, z) for every box [x,x+1]x[y,y+1]x[z,z+1] with Lo <= (x,y,z) <= Hi that the
// triangle meets (Overlaps with Slack), each once.
template <typename F>
void Enumerate(const Setup& S, const int64_t Lo[3], const int64_t Hi[3], double Slack, F&& Emit)
{
    const int U = S.U, V = S.Vv, W = S.W;
    const double Wid = kEps + Slack;
    int64_t R0[3], R1[3];
    for (int K = 0; K < 3; ++K)
    {
        // Box i meets [a, b] when i <= b and i + 1 >= a.
        R0[K] = ClampCeilM1(S.Bmin[K] - Wid, Lo[K], Hi[K] + 1);
        R1[K] = ClampFloor(S.Bmax[K] + Wid, Lo[K] - 1, Hi[K]);
        if (R0[K] > R1[K]) return;
    }
    const double GU = -S.N[U] / S.N[W], GV = -S.N[V] / S.N[W], W0 = S.PlaneD / S.N[W];
    const double H = 0.5 + Slack;
    const double GUlo = std::min(0.0, GU), GUhi = std::max(0.0, GU), GVlo = std::min(0.0, GV), GVhi = std::max(0.0, GV);
    for (int64_t Iu = R0[U]; Iu <= R1[U]; ++Iu)
    {
        // The projection's v extent over the strip u in [Iu, Iu + 1] (clipped to the triangle).
        const double S0 = std::max(double(Iu) - Wid, S.Bmin[U]), S1 = std::min(double(Iu) + 1 + Wid, S.Bmax[U]);
        double Vlo = 1e300, Vhi = -1e300;
        for (int I = 0; I < 3; ++I)
        {
            const double* A = S.V[I];
            const double* Bv = S.V[(I + 1) % 3];
            if (A[U] >= S0 && A[U] <= S1) Vlo = std::min(Vlo, A[V]), Vhi = std::max(Vhi, A[V]);
            const double Du = Bv[U] - A[U];
            if (Du == 0) continue;
            const double X[2] = {S0, S1};
            for (double Xs : X)
            {
                const double T = (Xs - A[U]) / Du;
                if (T > 0 && T < 1)
                {
                    const double Vx = A[V] + T * (Bv[V] - A[V]);
                    Vlo = std::min(Vlo, Vx), Vhi = std::max(Vhi, Vx);
                }
            }
        }
        if (Vlo > Vhi) continue;
        const int64_t V0 = std::max(R0[V], ClampCeilM1(Vlo - Wid, Lo[V], Hi[V] + 1));
        const int64_t V1 = std::min(R1[V], ClampFloor(Vhi + Wid, Lo[V] - 1, Hi[V]));
        const double Cu = double(Iu) + 0.5;
        for (int64_t Iv = V0; Iv <= V1; ++Iv)
        {
            // The plane's w range over the column's square.
            const double Wc = W0 + GU * double(Iu) + GV * double(Iv);
            const double Wlo = std::max(Wc + GUlo + GVlo, S.Bmin[W]), Whi = std::min(Wc + GUhi + GVhi, S.Bmax[W]);
            const double Pad = Wid * (1 + std::fabs(GU) + std::fabs(GV));
            if (Wlo > Whi + 2 * Pad) continue;
            const int64_t W0i = std::max(R0[W], ClampCeilM1(Wlo - Pad, Lo[W], Hi[W] + 1));
            const int64_t W1i = std::min(R1[W], ClampFloor(Whi + Pad, Lo[W] - 1, Hi[W]));
            if (W0i > W1i) continue;
            // The separating axis test (Overlaps), split: the box axes U and V and the three edge
            // axes e x W (no W component) are the same for the whole column.
            const double Cv = double(Iv) + 0.5;
            if (double(Iv) - Slack > S.Bmax[V] || double(Iv) + 1 + Slack < S.Bmin[V] ||
                double(Iu) - Slack > S.Bmax[U] || double(Iu) + 1 + Slack < S.Bmin[U])
                continue;
            double Pre[9];
            bool Sep = false;
            for (int I = 0; I < 9; ++I)
            {
                Pre[I] = S.A[I][U] * Cu + S.A[I][V] * Cv;
                if (I / 3 == W)
                {
                    const double R = H * S.ASum[I];
                    Sep = Sep || S.Pmin[I] - Pre[I] > R || S.Pmax[I] - Pre[I] < -R;
                }
            }
            if (Sep) continue;
            const double PreN = S.N[U] * Cu + S.N[V] * Cv - S.PlaneD;
            const double RN = H * S.NSum;
            for (int64_t Iw = W0i; Iw <= W1i; ++Iw)
            {
                const double Cw = double(Iw) + 0.5;
                if (double(Iw) - Slack > S.Bmax[W] || double(Iw) + 1 + Slack < S.Bmin[W]) continue;
                if (std::fabs(PreN + S.N[W] * Cw) > RN) continue;
                bool Out = false;
                for (int I = 0; I < 9; ++I)
                {
                    if (I / 3 == W) continue;
                    const double Pc = Pre[I] + S.A[I][W] * Cw;
                    const double R = H * S.ASum[I];
                    Out = Out || S.Pmin[I] - Pc > R || S.Pmax[I] - Pc < -R;
                }
                if (Out) continue;
                int64_t X[3];
                X[U] = Iu, X[V] = Iv, X[W] = Iw;
                Emit(X[0], X[1], X[2]);
            }
        }
    }
}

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

struct Acc
{
    float W;
    float C[3];
    float N[3];
    float N0[3]; // first triangle's normal (when the weighted sum cancels)
};

struct BrickOut
{
    uint32_t Thread = 0, Page = 0;
    uint64_t Offset = 0, Count = 0;
};

// A thread's output: pages of records, never moved once written.
struct ThreadOut
{
    static constexpr size_t kPage = size_t(1) << 20;
    struct Page
    {
        RawBuf<uint64_t> Codes;
        RawBuf<uint32_t> Colours, Normals;
        RawBuf<uint8_t> Levels;
    };
    std::vector<std::unique_ptr<Page>> Pages;
    size_t Used = kPage; // in the last page
    // Room for Need more records in one page; returns the page index.
    uint32_t Reserve(sbr::Memory& M, size_t Need, bool C, bool N, bool L)
    {
        if (Pages.empty() || Used + Need > kPage)
        {
            auto Pg = std::make_unique<Page>();
            Pg->Codes.Allocate(M, kPage);
            if (C) Pg->Colours.Allocate(M, kPage);
            if (N) Pg->Normals.Allocate(M, kPage);
            if (L) Pg->Levels.Allocate(M, kPage);
            Pages.push_back(std::move(Pg));
            Used = 0;
        }
        return uint32_t(Pages.size() - 1);
    }
};

struct Pair
{
    uint64_t Brick;
    uint32_t Tri;
};

// ---- solid fill: crossings of voxel columns ------------------------------------------------------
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

} // namespace

bool TriangleBoxOverlap(const double V0[3], const double V1[3], const double V2[3], const double BoxMin[3], double Side)
{
    // Scale to a unit box at the origin's lattice: (V - BoxMin) / Side.
    double P[3][3];
    const double* In[3] = {V0, V1, V2};
    for (int I = 0; I < 3; ++I)
        for (int K = 0; K < 3; ++K) P[I][K] = (In[I][K] - BoxMin[K]) / Side;
    Setup S;
    if (!MakeSetup(P[0], P[1], P[2], S)) return false;
    const double Zero[3] = {0, 0, 0};
    return Overlaps(S, Zero, 0);
}

Grid BoundingCubeGrid(const double Min[3], const double Max[3], uint32_t Depth)
{
    double Side = 0;
    for (int K = 0; K < 3; ++K) Side = std::max(Side, Max[K] - Min[K]);
    if (!(Side > 0)) Side = 1; // a single point: any cube around it
    Grid G;
    const double N = std::ldexp(1.0, int(Depth));
    G.VoxelSize = Side / N;
    for (int K = 0; K < 3; ++K) G.Origin[K] = 0.5 * (Min[K] + Max[K]) - 0.5 * Side;
    G.Depth = Depth;
    return G;
}

namespace {

// Rasterises every triangle's xy projection over the voxel column centres (exact fixed-point
// predicates) into sorted crossings. GP: grid coordinates of the vertices. Returns 0, or
// SBR_ERROR_OUT_OF_MEMORY past WorkCap (rows and columns visited, or crossings), or
// SBR_ERROR_INVALID_ARGUMENT when the vertices lie too far outside the grid for fixed point.
int BuildColumns(const Mesh& M, const std::vector<double>& GP, uint32_t D, int SBits, uint32_t Threads,
                 uint64_t WorkCap, const std::atomic<bool>& Cancel, SolidColumns& Out)
{
    const int64_t N = int64_t(1) << D;
    const int64_t Bricks = int64_t(1) << (int(D) - SBits);
    const size_t NV = GP.size() / 3, NT = M.Tris.size();
    // Fixed point with F fractional bits, |coordinate| < 2^61 (so differences and their products
    // fit in 64 and 128 bits).
    double MaxAbs = 0;
    for (size_t I = 0; I < NV; ++I) MaxAbs = std::max({MaxAbs, std::fabs(GP[I * 3]), std::fabs(GP[I * 3 + 1])});
    if (!(MaxAbs < std::ldexp(1.0, 58))) return SBR_ERROR_INVALID_ARGUMENT;
    int F = 20;
    while (F > 1 && MaxAbs * std::ldexp(1.0, F) >= std::ldexp(1.0, 60)) --F;
    const double Scale = std::ldexp(1.0, F);
    std::vector<int64_t> Q(NV * 2);
    for (size_t I = 0; I < NV; ++I)
        for (int K = 0; K < 2; ++K) Q[I * 2 + size_t(K)] = std::llround(GP[I * 3 + size_t(K)] * Scale);
    const int64_t Half = int64_t(1) << (F - 1); // 0.5 in fixed point

    std::atomic<uint64_t> Work{0};
    std::atomic<int> Error{0};
    std::vector<std::vector<Crossing>> Per(Threads);
    auto Job = [&](uint32_t T) {
        try
        {
            auto& Xs = Per[T];
            uint64_t Local = 0;
            for (size_t I = NT * T / Threads, End = NT * (T + 1) / Threads; I < End; ++I)
            {
                if ((I & 255) == 0)
                {
                    if (Cancel.load() || Error.load()) return;
                    if (Work.fetch_add(Local) + Local > WorkCap)
                    {
                        Error = SBR_ERROR_OUT_OF_MEMORY;
                        return;
                    }
                    Local = 0;
                }
                const Tri& Tr = M.Tris[I];
                const int64_t* V[3] = {&Q[size_t(Tr.V[0]) * 2], &Q[size_t(Tr.V[1]) * 2], &Q[size_t(Tr.V[2]) * 2]};
                const I128 Area2 = Orient(V[0], V[1], V[2][0], V[2][1]);
                if (Area2 == 0) continue; // vertical or degenerate: no generic line meets it
                const double Zv[3] = {GP[size_t(Tr.V[0]) * 3 + 2], GP[size_t(Tr.V[1]) * 3 + 2], GP[size_t(Tr.V[2]) * 3 + 2]};
                double Fx[3], Fy[3];
                for (int K = 0; K < 3; ++K) Fx[K] = double(V[K][0]) / Scale, Fy[K] = double(V[K][1]) / Scale;
                const double YMin = std::min({Fy[0], Fy[1], Fy[2]}), YMax = std::max({Fy[0], Fy[1], Fy[2]});
                const double XMin = std::min({Fx[0], Fx[1], Fx[2]}), XMax = std::max({Fx[0], Fx[1], Fx[2]});
                // Columns whose centre c + 0.5 may lie in the projection (one column of margin).
                const int64_t Y0 = std::max<int64_t>(0, int64_t(std::floor(YMin - 0.5)) - 1);
                const int64_t Y1 = std::min<int64_t>(N - 1, int64_t(std::ceil(YMax - 0.5)) + 1);
                if (Y0 > Y1 || XMax < -1 || XMin > double(N) + 1) continue;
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
                    Local += 1 + uint64_t(std::max<int64_t>(0, X1 - X0 + 1));
                    const int64_t Py = (Y << F) + Half;
                    for (int64_t X = X0; X <= X1; ++X)
                    {
                        const int64_t Px = (X << F) + Half;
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
                        ++Local;
                    }
                }
            }
            if (Work.fetch_add(Local) + Local > WorkCap) Error = SBR_ERROR_OUT_OF_MEMORY;
        }
        catch (const std::bad_alloc&)
        {
            Error = SBR_ERROR_OUT_OF_MEMORY;
        }
    };
    {
        std::vector<std::thread> Pool;
        for (uint32_t T = 1; T < Threads; ++T) Pool.emplace_back(Job, T);
        Job(0);
        for (auto& Th : Pool) Th.join();
    }
    if (Error) return Error.load();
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
    return 0;
}

} // namespace

sbr_result Voxelise(const char* Function, const char* Path, const Mesh& M, const VoxeliseParams& P, VoxelList& Out)
{
    const uint32_t D = P.G.Depth;
    const int SBits = std::min<int>(kBrickBits, int(D));
    const int CBits = int(D) - SBits;          // brick grid depth
    const int64_t BrickSide = int64_t(1) << SBits;
    const int64_t Bricks1 = int64_t(1) << CBits; // bricks along an axis
    const double InvVS = 1.0 / P.G.VoxelSize;

    // Grid coordinates of every vertex (voxel units), and the same on the brick grid (exact: a
    // power-of-two scale).
    const size_t NV = M.Verts.size(), NT = M.Tris.size();
    std::vector<double> GP(NV * 3), BP(NV * 3);
    const double BScale = std::ldexp(1.0, -SBits);
    for (size_t I = 0; I < NV; ++I)
        for (int K = 0; K < 3; ++K)
        {
            double G = (M.Verts[I].P[K] - P.G.Origin[K]) * InvVS;
            GP[I * 3 + size_t(K)] = G;
            BP[I * 3 + size_t(K)] = G * BScale;
        }

    uint32_t Threads = P.Threads ? P.Threads : std::max(1u, std::thread::hardware_concurrency());
    Threads = std::max(1u, std::min<uint32_t>(Threads, 64));

    std::atomic<bool> Cancel{false};
    std::atomic<int> Error{0}; // an sbr_result
    auto Report = [&](double Done) {
        if (P.Progress && !Cancel.load() && P.Progress(P.ProgressBase + P.ProgressSpan * Done, P.ProgressUserData))
            Cancel = true;
    };

    // ---- pass 1: (brick, triangle) pairs -------------------------------------------------------
    const double AreaCap = double(P.MaxVoxels) * 1.7320508075688772; // a surface of area A meets >= A/sqrt(3) voxels
    const uint64_t PairCap = std::max<uint64_t>(uint64_t(1) << 22, P.MaxVoxels);
    std::vector<std::vector<Pair>> TPairs(Threads);
    std::vector<uint64_t> TDegenerate(Threads, 0);
    std::vector<double> TArea(Threads, 0);
    std::atomic<uint64_t> PairCount{0};
    auto Pass1 = [&](uint32_t T) {
        try
        {
            const size_t Begin = NT * T / Threads, End = NT * (T + 1) / Threads;
            const int64_t Lo[3] = {0, 0, 0}, Hi[3] = {Bricks1 - 1, Bricks1 - 1, Bricks1 - 1};
            Setup S;
            auto& Pairs = TPairs[T];
            for (size_t I = Begin; I < End; ++I)
            {
                if ((I & 1023) == 0 && (Cancel.load() || Error.load())) return;
                const Tri& Tr = M.Tris[I];
                if (!MakeSetup(&BP[size_t(Tr.V[0]) * 3], &BP[size_t(Tr.V[1]) * 3], &BP[size_t(Tr.V[2]) * 3], S))
                {
                    ++TDegenerate[T];
                    continue;
                }
                TArea[T] += S.Area * double(BrickSide) * double(BrickSide);
                if (TArea[T] > AreaCap)
                {
                    Error = SBR_ERROR_OUT_OF_MEMORY;
                    return;
                }
                size_t Before = Pairs.size();
                Enumerate(S, Lo, Hi, 1e-9, [&](int64_t X, int64_t Y, int64_t Z) {
                    Pairs.push_back(Pair{Morton(uint64_t(X), uint64_t(Y), uint64_t(Z)), uint32_t(I)});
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
    };
    {
        std::vector<std::thread> Pool;
        for (uint32_t T = 1; T < Threads; ++T) Pool.emplace_back(Pass1, T);
        Pass1(0);
        for (auto& Th : Pool) Th.join();
    }
    Report(0.1);
    if (Cancel) return Fail(SBR_ERROR_CANCELLED, "%s: %s: cancelled by the progress callback", Function, Path);
    if (Error)
        return Fail(SBR_ERROR_OUT_OF_MEMORY,
                    "%s: %s: the surface at depth %u would exceed %llu voxels (sbr_import_options.MaxVoxels)", Function,
                    Path, D, (unsigned long long)P.MaxVoxels);
    Out.Degenerate = 0;
    for (uint64_t X : TDegenerate) Out.Degenerate += X;
    if (Out.Degenerate == NT)
        return Fail(SBR_ERROR_CORRUPT, "%s: %s: all %zu triangles have zero area", Function, Path, NT);

    std::vector<Pair> Pairs;
    {
        size_t Total = 0;
        for (auto& V : TPairs) Total += V.size();
        Pairs.reserve(Total);
        for (auto& V : TPairs)
        {
            Pairs.insert(Pairs.end(), V.begin(), V.end());
            std::vector<Pair>().swap(V);
        }
    }
    // By brick, then triangle (thread ranges were in triangle order, so stable keeps it).
    std::stable_sort(Pairs.begin(), Pairs.end(), [](const Pair& A, const Pair& B) { return A.Brick < B.Brick; });
    // Brick boundaries.
    std::vector<size_t> BrickStart;
    for (size_t I = 0; I < Pairs.size(); ++I)
        if (I == 0 || Pairs[I].Brick != Pairs[I - 1].Brick) BrickStart.push_back(I);
    const size_t NSurf = BrickStart.size();
    BrickStart.push_back(Pairs.size());

    // The bricks to build, in Morton order: surface bricks (their pairs), and with Solid the
    // bricks the inside runs reach (Full: wholly inside and without surface: coarse cells).
    struct Item
    {
        uint64_t Code;
        size_t P0, P1; // pairs
        bool Full;
    };
    std::vector<Item> Items;
    SolidColumns Cols;
    const uint64_t Bricks1u = uint64_t(Bricks1);
    if (P.Solid)
    {
        const uint64_t WorkCap = 4 * P.MaxVoxels + (uint64_t(1) << 24);
        int E = BuildColumns(M, GP, D, SBits, Threads, WorkCap, Cancel, Cols);
        if (Cancel) return Fail(SBR_ERROR_CANCELLED, "%s: %s: cancelled by the progress callback", Function, Path);
        if (E == SBR_ERROR_INVALID_ARGUMENT)
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: %s: the mesh reaches too far outside the grid for a solid fill",
                        Function, Path);
        if (E)
            return Fail(SBR_ERROR_OUT_OF_MEMORY, "%s: %s: the solid fill at depth %u would exceed %llu column crossings (sbr_import_options.MaxVoxels)",
                        Function, Path, D, (unsigned long long)WorkCap);
        Out.OpenColumns = Cols.OpenColumns;
        // Per brick column: how many of its S^2 columns cover each brick wholly (a difference
        // list over bz), and which bricks runs reach partly.
        std::vector<uint64_t> Inside; // brick Morton code << 1 | full
        std::vector<std::pair<uint64_t, int64_t>> Events;
        std::vector<uint64_t> Part;
        const uint64_t S2 = uint64_t(1) << (2 * SBits);
        for (size_t C = 0; C < Cols.Columns.size(); ++C)
        {
            const uint64_t BC = Cols.Columns[C].first;
            const uint64_t Bx = BC % Bricks1u, By = BC / Bricks1u;
            const size_t B0 = Cols.Columns[C].second, B1 = C + 1 < Cols.Columns.size() ? Cols.Columns[C + 1].second : Cols.X.size();
            Events.clear();
            Part.clear();
            Cols.Runs(B0, B1, SBits, [&](uint32_t, uint64_t A, uint64_t B, uint32_t) {
                const uint64_t F0 = (A + uint64_t(BrickSide) - 1) >> SBits, F1 = B >> SBits;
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
                if (Inside.size() + (ZEnd - Z) > P.MaxVoxels)
                    return Fail(SBR_ERROR_OUT_OF_MEMORY, "%s: %s: the solid at depth %u would exceed %llu cells (sbr_import_options.MaxVoxels)",
                                Function, Path, D, (unsigned long long)P.MaxVoxels);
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
        Items.reserve(NSurf + Inside.size());
        size_t J = 0;
        for (size_t I = 0; I < NSurf || J < Inside.size();)
        {
            const uint64_t SC = I < NSurf ? Pairs[BrickStart[I]].Brick : UINT64_MAX;
            const uint64_t IC = J < Inside.size() ? Inside[J] >> 1 : UINT64_MAX;
            if (SC <= IC)
            {
                Items.push_back(Item{SC, BrickStart[I], BrickStart[I + 1], false});
                ++I;
                if (IC == SC) ++J;
            }
            else
            {
                Items.push_back(Item{IC, 0, 0, (Inside[J] & 1) != 0});
                ++J;
            }
        }
    }
    else
    {
        Items.reserve(NSurf);
        for (size_t I = 0; I < NSurf; ++I) Items.push_back(Item{Pairs[BrickStart[I]].Brick, BrickStart[I], BrickStart[I + 1], false});
    }
    const size_t NB = Items.size();
    const bool Solid = P.Solid;
    const uint32_t BrickLevel = uint32_t(CBits);
    const uint32_t CellLevel = std::max(BrickLevel, std::min<uint32_t>(D, 4));
    const uint32_t CellsPerBrick = 1u << (3 * (CellLevel - BrickLevel));
    const uint32_t InteriorNormal = SBR_PackNormal(sbrv3{0, 1, 0});
    auto InteriorColour = [&](uint32_t TI) {
        const Material& Mt = M.Materials[M.Prims[M.Tris[TI].Prim].Material];
        return SBR_PackColour(sbrv3{Mt.Factor[0], Mt.Factor[1], Mt.Factor[2]});
    };

    // ---- pass 2: bricks -------------------------------------------------------------------------
    std::vector<BrickOut> BOut(NB);
    sbr::Memory OutMem; // malloc/free, huge pages for the large pages; outlives TOut (declared first)
    std::vector<ThreadOut> TOut(Threads);
    std::atomic<size_t> NextBrick{0};
    std::atomic<size_t> BricksDone{0};
    std::atomic<uint64_t> VoxelCount{0}, PairsFound{0}, Represented{0};
    const int LocalBits = 3 * SBits;
    const size_t LocalN = size_t(1) << LocalBits;
    uint32_t Spread5[32];
    for (uint32_t I = 0; I < 32; ++I) Spread5[I] = uint32_t(Spread3(I));
    const bool WantC = P.Colour, WantN = P.Normal;

    // One brick into Get(count)'s storage (Morton order); returns the count.
    struct Dest
    {
        uint64_t* Codes;
        uint32_t* Colours;
        uint32_t* Normals;
        uint8_t* Levels;
    };
    struct WorkerState
    {
        std::vector<Acc> Scratch;
        std::vector<uint64_t> Mask;
        std::vector<uint8_t> Cell4; // per mask word: emitted as one 4^3 cell
        Setup S;
        uint64_t Pairs = 0, Rep = 0;
        explicit WorkerState(size_t N) : Scratch(N), Mask(std::max<size_t>(1, N / 64), 0), Cell4(Mask.size(), 0) {}
    };
    auto DoBrick = [&](size_t Bk, WorkerState& Ws, auto&& Get) -> size_t {
        const Item& It = Items[Bk];
        const uint64_t Code = It.Code;
        const uint64_t Prefix = Code << LocalBits;
        size_t CB = 0, CE = 0; // the brick column's crossings
        const uint64_t Bx = Compact3(Code), By = Compact3(Code >> 1), Bz = Compact3(Code >> 2);
        if (Solid) Cols.Range(By * Bricks1u + Bx, CB, CE);
        if (It.Full)
        {
            // Wholly inside: coarse cells, attributes of the run holding the brick's
            // first voxel (column 0 is valid: every column covers a full brick).
            uint32_t Opener = 0;
            Cols.Runs(CB, CE, SBits, [&](uint32_t L, uint64_t A, uint64_t B, uint32_t Tri) {
                if (L == 0 && A <= (Bz << SBits) && B > (Bz << SBits)) Opener = Tri;
            });
            const Dest Dst = Get(CellsPerBrick);
            const uint32_t Col = WantC ? InteriorColour(Opener) : 0;
            for (uint32_t Ci = 0; Ci < CellsPerBrick; ++Ci)
            {
                Dst.Codes[Ci] = Prefix | uint64_t(Ci) << (3 * (D - CellLevel));
                Dst.Levels[Ci] = uint8_t(CellLevel);
                if (WantC) Dst.Colours[Ci] = Col;
                if (WantN) Dst.Normals[Ci] = InteriorNormal;
            }
            Ws.Rep += uint64_t(1) << (3 * SBits);
            return size_t(CellsPerBrick);
        }
        const int64_t Lo[3] = {int64_t(Compact3(Code)) << SBits, int64_t(Compact3(Code >> 1)) << SBits,
                               int64_t(Compact3(Code >> 2)) << SBits};
        const int64_t Hi[3] = {Lo[0] + BrickSide - 1, Lo[1] + BrickSide - 1, Lo[2] + BrickSide - 1};
        for (size_t Pi = It.P0; Pi < It.P1; ++Pi)
        {
            const uint32_t TI = Pairs[Pi].Tri;
            const Tri& Tr = M.Tris[TI];
            if (!MakeSetup(&GP[size_t(Tr.V[0]) * 3], &GP[size_t(Tr.V[1]) * 3], &GP[size_t(Tr.V[2]) * 3], Ws.S))
                continue;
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
            Enumerate(Ws.S, Lo, Hi, 0.0, [&](int64_t X, int64_t Y, int64_t Z) {
                ++Ws.Pairs;
                const uint32_t L = Spread5[X - Lo[0]] | Spread5[Y - Lo[1]] << 1 | Spread5[Z - Lo[2]] << 2;
                Acc& A = Ws.Scratch[L];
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
                        double Sum = Bu + Bv + Bw;
                        if (!(Sum > 0)) Bu = 1, Bv = Bw = 0, Sum = 1;
                        Bu /= Sum, Bv /= Sum, Bw /= Sum;
                    }
                    const float Bf[3] = {float(Bu), float(Bv), float(Bw)};
                    if (WantC && Pr.HasColour)
                        for (int K = 0; K < 3; ++K)
                            Col[K] *= Bf[0] * VX[0]->C[K] + Bf[1] * VX[1]->C[K] + Bf[2] * VX[2]->C[K];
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
                }
                A.W += Wt;
                for (int K = 0; K < 3; ++K) A.C[K] += Wt * Col[K], A.N[K] += Wt * Nr[K];
            });
        }
        if (Solid)
        {
            // Inside runs through the brick: voxels the surface did not reach.
            const uint64_t Z0 = Bz << SBits, Z1 = Z0 + uint64_t(BrickSide);
            const uint32_t LM = (1u << SBits) - 1;
            Cols.Runs(CB, CE, SBits, [&](uint32_t L, uint64_t A, uint64_t B, uint32_t Tri) {
                A = std::max(A, Z0), B = std::min(B, Z1);
                if (A >= B) return;
                const uint32_t XY = Spread5[L & LM] | Spread5[(L >> SBits) & LM] << 1;
                const uint32_t Col = WantC ? InteriorColour(Tri) : 0;
                for (uint64_t Z = A; Z < B; ++Z)
                {
                    const uint32_t Li = XY | Spread5[Z - Z0] << 2;
                    uint64_t& Wd = Ws.Mask[Li >> 6];
                    const uint64_t Bit = uint64_t(1) << (Li & 63);
                    if (Wd & Bit) continue;
                    Wd |= Bit;
                    Acc& Ac = Ws.Scratch[Li];
                    Ac.W = 0; // interior: Col in C[0] as bits
                    std::memcpy(&Ac.C[0], &Col, 4);
                }
            });
        }
        // Emit the brick's voxels in Morton order. Solid, from depth 6: an aligned 4^3 block (one
        // mask word) wholly inside with one colour goes out as one cell two levels up.
        const bool Merge4 = Solid && D >= 6 && LocalN >= 64;
        size_t InBrick = 0, Voxels = 0;
        for (size_t Wi = 0; Wi < Ws.Mask.size(); ++Wi)
        {
            const uint64_t Wd = Ws.Mask[Wi];
            const size_t Pc = size_t(BitCount64(Wd));
            Voxels += Pc;
            bool Cell = false;
            if (Merge4 && Wd == ~uint64_t(0))
            {
                const Acc* A = &Ws.Scratch[Wi * 64];
                Cell = A[0].W == 0;
                for (int K = 1; K < 64 && Cell; ++K) Cell = A[K].W == 0 && std::memcmp(&A[K].C[0], &A[0].C[0], 4) == 0;
            }
            Ws.Cell4[Wi] = Cell;
            InBrick += Cell ? 1 : Pc;
        }
        Ws.Rep += Voxels;
        const Dest Dst = Get(InBrick);
        uint64_t* OC = Dst.Codes;
        uint32_t* OCol = Dst.Colours;
        uint32_t* ONrm = Dst.Normals;
        uint8_t* OLv = Dst.Levels;
        for (size_t Wi = 0; Wi < Ws.Mask.size(); ++Wi)
        {
            uint64_t Bits = Ws.Mask[Wi];
            Ws.Mask[Wi] = 0;
            if (Ws.Cell4[Wi])
            {
                *OC++ = Prefix | uint64_t(Wi * 64);
                *OLv++ = uint8_t(D - 2);
                if (WantC) std::memcpy(OCol++, &Ws.Scratch[Wi * 64].C[0], 4);
                if (WantN) *ONrm++ = InteriorNormal;
                continue;
            }
            while (Bits)
            {
                const uint32_t L = uint32_t(Wi * 64) + LowBit64(Bits);
                Bits &= Bits - 1;
                const Acc& A = Ws.Scratch[L];
                *OC++ = Prefix | L;
                if (Solid) *OLv++ = uint8_t(D);
                if (A.W == 0) // interior (solid)
                {
                    if (WantC) std::memcpy(OCol++, &A.C[0], 4);
                    if (WantN) *ONrm++ = InteriorNormal;
                    continue;
                }
                if (WantC)
                {
                    const float Inv = 1.0f / A.W;
                    *OCol++ = SBR_PackColour(sbrv3{A.C[0] * Inv, A.C[1] * Inv, A.C[2] * Inv});
                }
                if (WantN)
                {
                    float Sq = A.N[0] * A.N[0] + A.N[1] * A.N[1] + A.N[2] * A.N[2];
                    sbrv3 Nv = Sq > 1e-20f * A.W * A.W ? sbrv3{A.N[0], A.N[1], A.N[2]}
                                                        : sbrv3{A.N0[0], A.N0[1], A.N0[2]};
                    *ONrm++ = SBR_PackNormal(Nv); // octahedral: the length does not matter
                }
            }
        }
        return InBrick;
    };

    auto Pass2 = [&](uint32_t T) {
        try
        {
            WorkerState Ws(LocalN);
            ThreadOut& O = TOut[T];
            auto LastReport = std::chrono::steady_clock::now();
            for (;;)
            {
                if (Cancel.load() || Error.load()) break;
                const size_t First = NextBrick.fetch_add(8);
                if (First >= NB) break;
                const size_t Last = std::min(NB, First + 8);
                for (size_t Bk = First; Bk < Last; ++Bk)
                {
                    BrickOut& BO = BOut[Bk];
                    BO.Thread = T;
                    const size_t Count = DoBrick(Bk, Ws, [&](size_t Need) {
                        BO.Page = O.Reserve(OutMem, Need, WantC, WantN, Solid);
                        BO.Offset = O.Used;
                        ThreadOut::Page& Pg = *O.Pages[BO.Page];
                        return Dest{Pg.Codes.P + O.Used, WantC ? Pg.Colours.P + O.Used : nullptr,
                                    WantN ? Pg.Normals.P + O.Used : nullptr, Solid ? Pg.Levels.P + O.Used : nullptr};
                    });
                    O.Used += Count;
                    BO.Count = Count;
                    if (VoxelCount.fetch_add(BO.Count) + BO.Count > P.MaxVoxels)
                    {
                        Error = SBR_ERROR_OUT_OF_MEMORY;
                        break;
                    }
                }
                const size_t Done = BricksDone.fetch_add(Last - First) + (Last - First);
                if (T == 0 && P.Progress)
                {
                    auto Now = std::chrono::steady_clock::now();
                    if (Now - LastReport > std::chrono::milliseconds(20))
                    {
                        LastReport = Now;
                        Report(0.1 + 0.85 * double(Done) / double(NB));
                    }
                }
            }
            PairsFound += Ws.Pairs;
            Represented += Ws.Rep;
        }
        catch (const std::bad_alloc&)
        {
            Error = SBR_ERROR_OUT_OF_MEMORY;
        }
    };
    if (P.OutScene)
    {
        // Streamed: each brick is voxelised into its worker's buffer and built into the SVO at
        // once (a task of the bottom-up builder), so no list of all voxels is ever held.
        std::vector<uint64_t> TaskCodes(NB);
        for (size_t I = 0; I < NB; ++I) TaskCodes[I] = Items[I].Code << LocalBits;
        struct Buf
        {
            RawBuf<uint64_t> Codes;
            RawBuf<uint32_t> Colours, Normals;
            RawBuf<uint8_t> Levels;
            std::unique_ptr<WorkerState> Ws;
        };
        std::vector<std::unique_ptr<Buf>> Bufs(Threads);
        std::atomic<size_t> Done{0};
        auto LastReport = std::chrono::steady_clock::now();
        struct Stop
        {
        };
        const size_t Cap = std::max<size_t>(LocalN, CellsPerBrick);
        sbr::CellSource Src;
        Src.Tasks = NB;
        Src.TaskLevel = BrickLevel;
        Src.TaskCodes = TaskCodes.data();
        Src.Colours = WantC;
        Src.Normals = WantN;
        Src.Produce = [&](size_t Bk, uint32_t W, sbr::CellSpan& Sp) {
            if (Cancel.load() || Error.load()) throw Stop{};
            if (!Bufs[W])
            {
                auto B = std::make_unique<Buf>();
                B->Codes.Allocate(OutMem, Cap);
                if (WantC) B->Colours.Allocate(OutMem, Cap);
                if (WantN) B->Normals.Allocate(OutMem, Cap);
                if (Solid) B->Levels.Allocate(OutMem, Cap);
                B->Ws = std::make_unique<WorkerState>(LocalN);
                Bufs[W] = std::move(B);
            }
            Buf& B = *Bufs[W];
            const size_t Count = DoBrick(Bk, *B.Ws, [&](size_t) {
                return Dest{B.Codes.P, B.Colours.P, B.Normals.P, B.Levels.P};
            });
            if (VoxelCount.fetch_add(Count) + Count > P.MaxVoxels)
            {
                Error = SBR_ERROR_OUT_OF_MEMORY;
                throw Stop{};
            }
            Sp = sbr::CellSpan{B.Codes.P, B.Colours.P, B.Normals.P, B.Levels.P, Count};
            const size_t Dn = Done.fetch_add(1) + 1;
            if (W == 0 && P.Progress && (Dn & 15) == 0)
            {
                auto Now = std::chrono::steady_clock::now();
                if (Now - LastReport > std::chrono::milliseconds(20))
                {
                    LastReport = Now;
                    Report(0.1 + 0.85 * double(Dn) / double(NB));
                }
            }
        };
        sbr_result R = SBR_OK;
        try
        {
            R = sbr::CreateSceneFromCellSource(Function, P.Build, Src, P.OutScene);
        }
        catch (const Stop&)
        {
        }
        catch (const std::bad_alloc&)
        {
            return Fail(SBR_ERROR_OUT_OF_MEMORY, "%s: %s: out of memory building the scene", Function, Path);
        }
        if (Cancel) return Fail(SBR_ERROR_CANCELLED, "%s: %s: cancelled by the progress callback", Function, Path);
        if (Error)
            return Fail(SBR_ERROR_OUT_OF_MEMORY, "%s: %s: more than %llu voxels at depth %u (sbr_import_options.MaxVoxels)",
                        Function, Path, (unsigned long long)P.MaxVoxels, D);
        if (R != SBR_OK) return R;
        Out.Count = size_t(VoxelCount.load());
        for (auto& B : Bufs)
            if (B) PairsFound += B->Ws->Pairs, Represented += B->Ws->Rep;
        Out.Pairs = PairsFound.load();
        Out.Represented = Represented.load();
        return SBR_OK;
    }
    {
        std::vector<std::thread> Pool;
        const uint32_t N2 = uint32_t(std::min<size_t>(Threads, std::max<size_t>(1, NB / 4)));
        for (uint32_t T = 1; T < N2; ++T) Pool.emplace_back(Pass2, T);
        Pass2(0);
        for (auto& Th : Pool) Th.join();
    }
    if (Cancel) return Fail(SBR_ERROR_CANCELLED, "%s: %s: cancelled by the progress callback", Function, Path);
    if (Error)
        return Fail(SBR_ERROR_OUT_OF_MEMORY, "%s: %s: more than %llu voxels at depth %u (sbr_import_options.MaxVoxels)",
                    Function, Path, (unsigned long long)P.MaxVoxels, D);
    std::vector<Pair>().swap(Pairs);

    // ---- concatenate the bricks in order --------------------------------------------------------
    const uint64_t Total = VoxelCount.load();
    Out.Pairs = PairsFound.load();
    Out.Represented = Represented.load();
    Out.Count = size_t(Total);
    Out.Codes.Allocate(Out.Mem, std::max<size_t>(1, Out.Count));
    if (WantC) Out.Colours.Allocate(Out.Mem, std::max<size_t>(1, Out.Count));
    if (WantN) Out.Normals.Allocate(Out.Mem, std::max<size_t>(1, Out.Count));
    if (Solid) Out.Levels.Allocate(Out.Mem, std::max<size_t>(1, Out.Count));
    std::vector<uint64_t> Dst(NB + 1, 0);
    for (size_t B = 0; B < NB; ++B) Dst[B + 1] = Dst[B] + BOut[B].Count;
    auto Copy = [&](size_t B0, size_t B1) {
        for (size_t B = B0; B < B1; ++B)
        {
            const BrickOut& BO = BOut[B];
            if (!BO.Count) continue;
            const ThreadOut::Page& Pg = *TOut[BO.Thread].Pages[BO.Page];
            std::memcpy(Out.Codes.P + Dst[B], Pg.Codes.P + BO.Offset, BO.Count * sizeof(uint64_t));
            if (WantC) std::memcpy(Out.Colours.P + Dst[B], Pg.Colours.P + BO.Offset, BO.Count * sizeof(uint32_t));
            if (WantN) std::memcpy(Out.Normals.P + Dst[B], Pg.Normals.P + BO.Offset, BO.Count * sizeof(uint32_t));
            if (Solid) std::memcpy(Out.Levels.P + Dst[B], Pg.Levels.P + BO.Offset, BO.Count);
        }
    };
    if (Threads > 1 && Total > (1u << 16))
    {
        std::thread Th(Copy, NB / 2, NB);
        Copy(0, NB / 2);
        Th.join();
    }
    else
        Copy(0, NB);
    return SBR_OK;
}

} // namespace import
} // namespace sbr
