// The exact triangle-box test of the voxeliser and the enumeration of the boxes a triangle meets,
// shared by the surface pass (brick pairs, voxels) and TriangleBoxOverlap.
//
// Triangle-box overlap: the separating axis test of
//   T. Akenine-Moeller, "Fast 3D Triangle-Box Overlap Testing", Journal of Graphics Tools 6(1),
//   2001, pp. 29-33,
// on closed boxes (touching counts): the 3 box normals (the bounding boxes), the triangle normal
// (the plane against the box) and the 9 cross products of an edge with a box axis. As in
// M. Schwarz and H.-P. Seidel, "Fast Parallel Surface and Solid Voxelization on GPUs" (SIGGRAPH
// Asia 2010), the projections of the triangle onto those axes are computed once per triangle, so
// that one box costs a dot product and two comparisons per axis; the test is the same.
// Everything here is inline: Enumerate's callback runs once per voxel and must inline into it.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace sbr {
namespace import {

constexpr double kEps = 1e-6; // widening of candidate ranges (voxel units); the exact test decides

// Per-triangle quantities of the separating axis test.
struct TriangleSetup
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

inline void Cross(const double* A, const double* B, double* R)
{
    R[0] = A[1] * B[2] - A[2] * B[1];
    R[1] = A[2] * B[0] - A[0] * B[2];
    R[2] = A[0] * B[1] - A[1] * B[0];
}

// False for a zero-area triangle (exactly zero normal).
inline bool MakeSetup(const double* P0, const double* P1, const double* P2, TriangleSetup& S)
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
inline bool Overlaps(const TriangleSetup& S, const double B[3], double Slack)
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
void Enumerate(const TriangleSetup& S, const int64_t Lo[3], const int64_t Hi[3], double Slack, F&& Emit)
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

} // namespace import
} // namespace sbr
