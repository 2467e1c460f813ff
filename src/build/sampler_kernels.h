// Classification kernels of the built-in sphere samplers, inline so that the builder can call
// them directly (no call through a function pointer per node) when it recognises the sampler.
#pragma once

#include "sabre/sabre.h"

#include <algorithm>
#include <cstdint>

namespace sbr {
namespace kernels {

// Squared distance from C to the nearest and farthest point of [Lo, Hi] (Lo <= Hi), branch-free.
inline void AxisHalf(double Lo, double Hi, double C, double& Min2, double& Max2)
{
    double N = std::max(0.0, std::max(Lo - C, C - Hi));
    double X = std::max(C - Lo, Hi - C);
    Min2 = N * N;
    Max2 = X * X;
}

// The 8 child sums X[i & 1] + Y[i >> 1 & 1] + Z[i >> 2], unrolled.
inline void Sums8(const double X[2], const double Y[2], const double Z[2], double Out[8])
{
    double Xy[4] = {X[0] + Y[0], X[1] + Y[0], X[0] + Y[1], X[1] + Y[1]};
    for (int I = 0; I < 4; ++I)
    {
        Out[I] = Xy[I] + Z[0];
        Out[I + 4] = Xy[I] + Z[1];
    }
}

// Distance ranges of the 8 children of B from C; Inset 0.5 measures voxel centres, 0 corners.
inline void ChildDistances(const sbr_box& B, const sbr_dvec3& C, double Inset, double MinD[8], double MaxD[8])
{
    const double H = B.Size * 0.5;
    const double M[3] = {double(B.Min.X), double(B.Min.Y), double(B.Min.Z)};
    const double Cc[3] = {C.X, C.Y, C.Z};
    double Mn[3][2], Mx[3][2];
    for (int A = 0; A < 3; ++A)
    {
        AxisHalf(M[A] + Inset, M[A] + H - Inset, Cc[A], Mn[A][0], Mx[A][0]);
        AxisHalf(M[A] + H + Inset, M[A] + 2 * H - Inset, Cc[A], Mn[A][1], Mx[A][1]);
    }
    Sums8(Mn[0], Mn[1], Mn[2], MinD);
    Sums8(Mx[0], Mx[1], Mx[2], MaxD);
}

// Sphere shell of zero thickness: occupied iff minDist^2 <= R^2 < maxDist^2; never full.
inline void ThinShellChildren(const sbr_sphere_params& P, const sbr_box& B, uint8_t& Occ, uint8_t& Full)
{
    double MinD[8], MaxD[8];
    ChildDistances(B, P.Centre, 0.0, MinD, MaxD);
    const double R2 = P.Radius * P.Radius;
    uint32_t O = 0;
    for (uint32_t I = 0; I < 8; ++I) O |= uint32_t((MinD[I] <= R2) & (R2 < MaxD[I])) << I;
    Occ = uint8_t(O);
    Full = 0;
}

// Solid sphere: voxel centres within the radius.
inline void SolidSphereChildren(const sbr_sphere_params& P, const sbr_box& B, uint8_t& Occ, uint8_t& Full)
{
    double MinD[8], MaxD[8];
    ChildDistances(B, P.Centre, 0.5, MinD, MaxD);
    const double R2 = P.Radius * P.Radius;
    uint32_t O = 0, F = 0;
    for (uint32_t I = 0; I < 8; ++I)
    {
        O |= uint32_t(MinD[I] <= R2) << I;
        F |= uint32_t(MaxD[I] <= R2) << I;
    }
    Occ = uint8_t(O);
    Full = uint8_t(F);
}

} // namespace kernels

// The ChildrenFn of SBR_SphereShellSampler and SBR_SolidSphereSampler (samplers.cpp).
void ShellChildrenFn(sbr_box B, const sbr_svo* Scene, const void* U, uint8_t* Occ, uint8_t* Full);
void SolidSphereChildrenFn(sbr_box B, const sbr_svo* Scene, const void* U, uint8_t* Occ, uint8_t* Full);
// True for the built-in shape samplers (spheres, box, terrain): pure, cheap, and surfaces, so a
// build may probe them for its memory estimate.
bool IsBuiltInShape(const sbr_shape_sampler& Shape);

} // namespace sbr
