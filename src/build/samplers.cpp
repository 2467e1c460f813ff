// Built-in samplers (sphere, sphere shell, box, terrain) and attribute packing.
// All arithmetic is in voxel units with doubles: box corners and voxel centres are exact there,
// so a sphere or box with integer parameters is classified exactly. The sphere distance kernels
// are shared with the builder (sampler_kernels.h).
#include "core/scene.h"
#include "build/sampler_kernels.h"
#include "build/terrain.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace {

// An sRGB colour (the colour as it shows) as the linear colour a scene stores: the library's
// transfer function (SBR_ColourFromSRGB) tabulated at 4096 steps and interpolated, since the
// colour samplers convert once per leaf; the error stays far below an 8-bit step.
sbrv3 FromSRGB(sbrv3 C)
{
    constexpr int kSteps = 4096;
    static const std::array<float, kSteps + 1> Table = [] {
        std::array<float, kSteps + 1> T{};
        for (int I = 0; I <= kSteps; ++I) T[size_t(I)] = SBR_ColourFromSRGB(sbrv3{float(I) / kSteps, 0, 0}).X;
        return T;
    }();
    auto F = [](float V) {
        const float X = std::min(1.0f, std::max(0.0f, V)) * kSteps;
        const int I = std::min(int(X), kSteps - 1);
        return Table[size_t(I)] + (Table[size_t(I) + 1] - Table[size_t(I)]) * (X - float(I));
    };
    return sbrv3{F(C.X), F(C.Y), F(C.Z)};
}

// Squared distance from C to the nearest and farthest point of box B; Inset 0.5 measures voxel
// centres, 0 corners.
void BoxRange(const sbr_box& B, const sbr_dvec3& C, double Inset, double& MinD, double& MaxD)
{
    double Mn[3], Mx[3];
    const int32_t M[3] = {B.Min.X, B.Min.Y, B.Min.Z};
    const double Cc[3] = {C.X, C.Y, C.Z};
    for (int A = 0; A < 3; ++A) sbr::kernels::AxisHalf(M[A] + Inset, M[A] + B.Size - Inset, Cc[A], Mn[A], Mx[A]);
    MinD = Mn[0] + Mn[1] + Mn[2];
    MaxD = Mx[0] + Mx[1] + Mx[2];
}

// ---- solid sphere: voxel centres within the radius ----------------------------------------
sbr_shape_class SolidClass(double MinD, double MaxD, double R2)
{
    if (MinD > R2) return SBR_SHAPE_EMPTY;
    return MaxD <= R2 ? SBR_SHAPE_FULL : SBR_SHAPE_PARTIAL;
}

sbr_shape_class SolidSphereFn(sbr_box B, const sbr_svo*, const void* U)
{
    const auto* P = static_cast<const sbr_sphere_params*>(U);
    double MinD, MaxD;
    BoxRange(B, P->Centre, 0.5, MinD, MaxD);
    return SolidClass(MinD, MaxD, P->Radius * P->Radius);
}

// ---- sphere shell: boxes holding points both inside and outside ----------------------------
sbr_shape_class ShellClass(double MinD, double MaxD, const sbr_sphere_params* P)
{
    double R2 = P->Radius * P->Radius;
    if (P->Thickness > 0)
    {
        double In = std::max(0.0, P->Radius - P->Thickness);
        double In2 = In * In;
        if (MinD > R2 || MaxD < In2) return SBR_SHAPE_EMPTY;
        return (MinD >= In2 && MaxD <= R2) ? SBR_SHAPE_FULL : SBR_SHAPE_PARTIAL;
    }
    return (MinD <= R2 && R2 < MaxD) ? SBR_SHAPE_PARTIAL : SBR_SHAPE_EMPTY;
}

sbr_shape_class ShellFn(sbr_box B, const sbr_svo*, const void* U)
{
    const auto* P = static_cast<const sbr_sphere_params*>(U);
    double MinD, MaxD;
    BoxRange(B, P->Centre, 0.0, MinD, MaxD);
    return ShellClass(MinD, MaxD, P);
}

sbr_dvec3 BoxCentre(const sbr_box& B)
{
    double H = B.Size * 0.5;
    return sbr_dvec3{B.Min.X + H, B.Min.Y + H, B.Min.Z + H};
}

sbrv3 SphereNormalFn(sbr_box B, const sbr_svo*, const void* U)
{
    const auto* P = static_cast<const sbr_sphere_params*>(U);
    sbr_dvec3 C = BoxCentre(B);
    double D[3] = {C.X - P->Centre.X, C.Y - P->Centre.Y, C.Z - P->Centre.Z};
    double L = std::sqrt(D[0] * D[0] + D[1] * D[1] + D[2] * D[2]);
    if (L <= 0) return sbrv3{0, 1, 0};
    return sbrv3{float(D[0] / L), float(D[1] / L), float(D[2] / L)};
}

sbrv3 SphereColourFn(sbr_box B, const sbr_svo*, const void* U)
{
    const auto* P = static_cast<const sbr_sphere_params*>(U);
    if (P->Colour.X != 0 || P->Colour.Y != 0 || P->Colour.Z != 0) return P->Colour;
    sbr_dvec3 C = BoxCentre(B);
    double S = P->Radius > 0 ? 0.5 / P->Radius : 0.0;
    auto F = [&](double V, double Cc) { return float(std::min(1.0, std::max(0.0, (V - Cc) * S + 0.5))); };
    // The position is the colour as it shows (sRGB); the scene stores it linear.
    return FromSRGB(sbrv3{F(C.X, P->Centre.X), F(C.Y, P->Centre.Y), F(C.Z, P->Centre.Z)});
}

// ---- box --------------------------------------------------------------------------------
sbr_shape_class BoxFn(sbr_box B, const sbr_svo*, const void* U)
{
    const auto* P = static_cast<const sbr_box_params*>(U);
    const int64_t M[3] = {B.Min.X, B.Min.Y, B.Min.Z};
    const int64_t Lo[3] = {P->Min.X, P->Min.Y, P->Min.Z};
    const int64_t Hi[3] = {P->Max.X, P->Max.Y, P->Max.Z};
    bool Full = true;
    for (int A = 0; A < 3; ++A)
    {
        if (M[A] >= Hi[A] || M[A] + B.Size <= Lo[A]) return SBR_SHAPE_EMPTY;
        Full = Full && M[A] >= Lo[A] && M[A] + B.Size <= Hi[A];
    }
    return Full ? SBR_SHAPE_FULL : SBR_SHAPE_PARTIAL;
}

sbrv3 BoxColourFn(sbr_box, const sbr_svo*, const void* U)
{
    const auto* P = static_cast<const sbr_box_params*>(U);
    if (P->Colour.X != 0 || P->Colour.Y != 0 || P->Colour.Z != 0) return P->Colour;
    return sbrv3{1, 1, 1};
}

sbrv3 BoxNormalFn(sbr_box B, const sbr_svo*, const void* U)
{
    const auto* P = static_cast<const sbr_box_params*>(U);
    sbr_dvec3 C = BoxCentre(B);
    const double Cc[3] = {C.X, C.Y, C.Z};
    const double Lo[3] = {double(P->Min.X), double(P->Min.Y), double(P->Min.Z)};
    const double Hi[3] = {double(P->Max.X), double(P->Max.Y), double(P->Max.Z)};
    int BestAxis = 1;
    double BestDist = INFINITY, Sign = 1;
    for (int A = 0; A < 3; ++A)
    {
        double DLo = Cc[A] - Lo[A], DHi = Hi[A] - Cc[A];
        if (DLo < BestDist) { BestDist = DLo; BestAxis = A; Sign = -1; }
        if (DHi < BestDist) { BestDist = DHi; BestAxis = A; Sign = 1; }
    }
    float N[3] = {0, 0, 0};
    N[BestAxis] = float(Sign);
    return sbrv3{N[0], N[1], N[2]};
}

// ---- terrain: fractal value noise --------------------------------------------------------
struct TerrainCfg
{
    double Base, Amp, Wave;
    uint32_t Octaves, Seed;
    double Lipschitz; // bound on |dh/dx| and |dh/dz|
};

TerrainCfg Config(const sbr_terrain_params* P)
{
    double N = P->SceneSize ? double(P->SceneSize) : 256.0;
    TerrainCfg C;
    C.Base = P->BaseHeight != 0 ? P->BaseHeight : N * 0.25;
    C.Amp = P->Amplitude != 0 ? P->Amplitude : N * 0.25;
    C.Wave = P->Wavelength > 0 ? P->Wavelength : N * 0.5;
    C.Octaves = P->Octaves ? std::min(P->Octaves, 16u) : 6u;
    C.Seed = P->Seed;
    double AmpSum = 0, Slope = 0, A = 1, W = C.Wave;
    for (uint32_t K = 0; K < C.Octaves; ++K, A *= 0.5, W *= 0.5)
    {
        AmpSum += A;
        Slope += A * 3.0 / W; // bilinear value noise with smoothstep: |d/du| <= 1.5 * 2
    }
    C.Lipschitz = std::fabs(C.Amp) * Slope / AmpSum;
    return C;
}

inline uint32_t Hash(int64_t X, int64_t Z, uint32_t K, uint32_t Seed)
{
    uint64_t H = uint64_t(X) * 0x9E3779B97F4A7C15ull ^ uint64_t(Z) * 0xC2B2AE3D27D4EB4Full ^
                 (uint64_t(K) << 32 | Seed) * 0x165667B19E3779F9ull;
    H ^= H >> 31;
    H *= 0xBF58476D1CE4E5B9ull;
    H ^= H >> 29;
    return uint32_t(H >> 32);
}

inline double Lattice(int64_t X, int64_t Z, uint32_t K, uint32_t Seed)
{
    return Hash(X, Z, K, Seed) * (2.0 / 4294967295.0) - 1.0;
}

// Height of the noise field at (X, Z) and, when asked, its gradient. Below the water level the
// surface is flat water.
double Height(const TerrainCfg& C, double X, double Z, double* DhDx = nullptr, double* DhDz = nullptr)
{
    double Sum = 0, AmpSum = 0, A = 1, W = C.Wave, Gx = 0, Gz = 0;
    for (uint32_t K = 0; K < C.Octaves; ++K, A *= 0.5, W *= 0.5)
    {
        double U = X / W, V = Z / W;
        double Fu = std::floor(U), Fv = std::floor(V);
        int64_t I = int64_t(Fu), J = int64_t(Fv);
        double Tu = U - Fu, Tv = V - Fv;
        double Su = Tu * Tu * (3 - 2 * Tu), Sv = Tv * Tv * (3 - 2 * Tv);
        double A00 = Lattice(I, J, K, C.Seed), A10 = Lattice(I + 1, J, K, C.Seed);
        double A01 = Lattice(I, J + 1, K, C.Seed), A11 = Lattice(I + 1, J + 1, K, C.Seed);
        double Bot = A00 + (A10 - A00) * Su, TopRow = A01 + (A11 - A01) * Su;
        Sum += A * (Bot * (1 - Sv) + TopRow * Sv);
        if (DhDx)
        {
            double DSu = 6 * Tu * (1 - Tu) / W, DSv = 6 * Tv * (1 - Tv) / W;
            Gx += A * ((A10 - A00) * (1 - Sv) + (A11 - A01) * Sv) * DSu;
            Gz += A * (TopRow - Bot) * DSv;
        }
        AmpSum += A;
    }
    double H = C.Base + C.Amp * Sum / AmpSum;
    double Water = C.Base - 0.4 * C.Amp;
    if (DhDx)
    {
        bool Flat = H < Water;
        *DhDx = Flat ? 0 : C.Amp * Gx / AmpSum;
        *DhDz = Flat ? 0 : C.Amp * Gz / AmpSum;
    }
    return std::max(H, Water);
}

// Bounds of h over the column centres of [X0, X0 + S) x [Z0, Z0 + S).
void HeightRange(const TerrainCfg& C, double X0, double Z0, double S, double& Lo, double& Hi)
{
    if (S <= 1)
    {
        Lo = Hi = Height(C, X0 + 0.5, Z0 + 0.5);
        return;
    }
    double H = Height(C, X0 + S * 0.5, Z0 + S * 0.5);
    double Reach = C.Lipschitz * 2.0 * (S * 0.5 - 0.5);
    double Margin = 1e-9 * (std::fabs(H) + 1.0);
    Lo = H - Reach - Margin;
    Hi = H + Reach + Margin;
}

sbr_shape_class TerrainClass(double Y0, double S, double Lo, double Hi)
{
    if (Y0 + 0.5 >= Hi) return SBR_SHAPE_EMPTY;
    if (Y0 + S - 0.5 < Lo) return SBR_SHAPE_FULL;
    return SBR_SHAPE_PARTIAL;
}

// The terrain over a box of voxel coordinates given as 64-bit integers (scenes pass their int32
// boxes; worlds pass world voxels, so the same field continues without bound).
sbr_shape_class TerrainBoxClass(const sbr_terrain_params& P, int64_t X0, int64_t Y0, int64_t Z0, int64_t S)
{
    TerrainCfg C = Config(&P);
    double Lo, Hi;
    HeightRange(C, double(X0), double(Z0), double(S), Lo, Hi);
    return TerrainClass(double(Y0), double(S), Lo, Hi);
}

void TerrainBoxChildren(const sbr_terrain_params& P, int64_t X0, int64_t Y0, int64_t Z0, int64_t S, uint8_t* Occ,
                        uint8_t* Full)
{
    TerrainCfg C = Config(&P);
    double H = double(S / 2);
    double Lo[4], Hi[4];
    for (uint32_t Q = 0; Q < 4; ++Q) HeightRange(C, double(X0) + (Q & 1) * H, double(Z0) + (Q >> 1) * H, H, Lo[Q], Hi[Q]);
    uint32_t O = 0, F = 0;
    for (uint32_t I = 0; I < 8; ++I)
    {
        uint32_t Q = (I & 1) | (I >> 2) << 1;
        sbr_shape_class Cl = TerrainClass(double(Y0) + (I >> 1 & 1) * H, H, Lo[Q], Hi[Q]);
        O |= uint32_t(Cl != SBR_SHAPE_EMPTY) << I;
        F |= uint32_t(Cl == SBR_SHAPE_FULL) << I;
    }
    *Occ = uint8_t(O);
    *Full = uint8_t(F);
}

sbrv3 TerrainBoxColour(const sbr_terrain_params& P, int64_t X0, int64_t Y0, int64_t Z0, int64_t S)
{
    TerrainCfg C = Config(&P);
    double Y = double(Y0) + double(S) * 0.5;
    double Surface = Height(C, double(X0) + double(S) * 0.5, double(Z0) + double(S) * 0.5);
    double T = C.Amp != 0 ? (Surface - (C.Base - C.Amp)) / (2 * C.Amp) : 0.5;
    double Below = Surface - Y; // depth of the box centre under the surface, voxels
    // The palette is the colours as they show (sRGB), converted to the linear colours the scene
    // stores. A little per-voxel variation keeps flat colours from banding.
    double J = (Hash(X0, Z0, 99, C.Seed ^ uint32_t(Y0)) & 0xFF) / 255.0 * 0.06 - 0.03;
    sbrv3 Col;
    if (Below > 3 + 0.01 * C.Amp) Col = Below > 0.2 * C.Amp ? sbrv3{0.36f, 0.34f, 0.33f}  // stone
                                                            : sbrv3{0.45f, 0.32f, 0.20f}; // soil
    else if (T < 0.301) Col = sbrv3{0.16f, 0.32f, 0.62f}; // water
    else if (T < 0.36) Col = sbrv3{0.82f, 0.76f, 0.52f}; // sand
    else if (T < 0.60) Col = sbrv3{0.30f, 0.58f, 0.22f}; // grass
    else if (T < 0.80) Col = sbrv3{0.48f, 0.44f, 0.40f}; // rock
    else Col = sbrv3{0.95f, 0.95f, 0.97f};               // snow
    auto Cl = [&](float V) { return float(std::min(1.0, std::max(0.0, V + J))); };
    return FromSRGB(sbrv3{Cl(Col.X), Cl(Col.Y), Cl(Col.Z)});
}

sbrv3 TerrainBoxNormal(const sbr_terrain_params& P, int64_t X0, int64_t Z0, int64_t S)
{
    TerrainCfg C = Config(&P);
    double Dx, Dz;
    Height(C, double(X0) + double(S) * 0.5, double(Z0) + double(S) * 0.5, &Dx, &Dz);
    double L = std::sqrt(Dx * Dx + 1 + Dz * Dz);
    return sbrv3{float(-Dx / L), float(1 / L), float(-Dz / L)};
}

sbr_shape_class TerrainFn(sbr_box B, const sbr_svo*, const void* U)
{
    return TerrainBoxClass(*static_cast<const sbr_terrain_params*>(U), B.Min.X, B.Min.Y, B.Min.Z, B.Size);
}

void Terrain8(sbr_box B, const sbr_svo*, const void* U, uint8_t* Occ, uint8_t* Full)
{
    TerrainBoxChildren(*static_cast<const sbr_terrain_params*>(U), B.Min.X, B.Min.Y, B.Min.Z, B.Size, Occ, Full);
}

sbrv3 TerrainColourFn(sbr_box B, const sbr_svo*, const void* U)
{
    return TerrainBoxColour(*static_cast<const sbr_terrain_params*>(U), B.Min.X, B.Min.Y, B.Min.Z, B.Size);
}

sbrv3 TerrainNormalFn(sbr_box B, const sbr_svo*, const void* U)
{
    return TerrainBoxNormal(*static_cast<const sbr_terrain_params*>(U), B.Min.X, B.Min.Z, B.Size);
}

inline float Clamp01(float V) { return V < 0 ? 0 : (V > 1 ? 1 : V); }

} // namespace

namespace sbr {

// build/terrain.h: the terrain over 64-bit voxel boxes, for unbounded worlds.
sbr_shape_class TerrainClassOf(const sbr_terrain_params& P, int64_t X0, int64_t Y0, int64_t Z0, int64_t S)
{
    return TerrainBoxClass(P, X0, Y0, Z0, S);
}
void TerrainChildrenOf(const sbr_terrain_params& P, int64_t X0, int64_t Y0, int64_t Z0, int64_t S, uint8_t* Occ,
                       uint8_t* Full)
{
    TerrainBoxChildren(P, X0, Y0, Z0, S, Occ, Full);
}
sbrv3 TerrainColourOf(const sbr_terrain_params& P, int64_t X0, int64_t Y0, int64_t Z0, int64_t S)
{
    return TerrainBoxColour(P, X0, Y0, Z0, S);
}
sbrv3 TerrainNormalOf(const sbr_terrain_params& P, int64_t X0, int64_t Z0, int64_t S)
{
    return TerrainBoxNormal(P, X0, Z0, S);
}


void SolidSphereChildrenFn(sbr_box B, const sbr_svo*, const void* U, uint8_t* Occ, uint8_t* Full)
{
    kernels::SolidSphereChildren(*static_cast<const sbr_sphere_params*>(U), B, *Occ, *Full);
}

void ShellChildrenFn(sbr_box B, const sbr_svo*, const void* U, uint8_t* Occ, uint8_t* Full)
{
    const auto* P = static_cast<const sbr_sphere_params*>(U);
    if (P->Thickness <= 0)
    {
        kernels::ThinShellChildren(*P, B, *Occ, *Full);
        return;
    }
    double MinD[8], MaxD[8];
    kernels::ChildDistances(B, P->Centre, 0.0, MinD, MaxD);
    uint32_t O = 0, F = 0;
    for (uint32_t I = 0; I < 8; ++I)
    {
        sbr_shape_class C = ShellClass(MinD[I], MaxD[I], P);
        O |= uint32_t(C != SBR_SHAPE_EMPTY) << I;
        F |= uint32_t(C == SBR_SHAPE_FULL) << I;
    }
    *Occ = uint8_t(O);
    *Full = uint8_t(F);
}

bool IsBuiltInShape(const sbr_shape_sampler& Shape)
{
    return Shape.UserData && (Shape.SamplerFn == SolidSphereFn || Shape.SamplerFn == ShellFn ||
                              Shape.SamplerFn == BoxFn || Shape.SamplerFn == TerrainFn);
}

} // namespace sbr

extern "C" {

SBR_API sbr_shape_sampler SBR_SolidSphereSampler(const sbr_sphere_params* P)
{
    return P ? sbr_shape_sampler{SolidSphereFn, sbr::SolidSphereChildrenFn, P} : sbr_shape_sampler{};
}
SBR_API sbr_shape_sampler SBR_SphereShellSampler(const sbr_sphere_params* P)
{
    return P ? sbr_shape_sampler{ShellFn, sbr::ShellChildrenFn, P} : sbr_shape_sampler{};
}
SBR_API sbr_data_sampler SBR_SphereNormalSampler(const sbr_sphere_params* P) { return P ? sbr_data_sampler{SphereNormalFn, P} : sbr_data_sampler{}; }
SBR_API sbr_data_sampler SBR_SphereColourSampler(const sbr_sphere_params* P) { return P ? sbr_data_sampler{SphereColourFn, P} : sbr_data_sampler{}; }
SBR_API sbr_shape_sampler SBR_BoxSampler(const sbr_box_params* P) { return P ? sbr_shape_sampler{BoxFn, nullptr, P} : sbr_shape_sampler{}; }
SBR_API sbr_data_sampler SBR_BoxColourSampler(const sbr_box_params* P) { return P ? sbr_data_sampler{BoxColourFn, P} : sbr_data_sampler{}; }
SBR_API sbr_data_sampler SBR_BoxNormalSampler(const sbr_box_params* P) { return P ? sbr_data_sampler{BoxNormalFn, P} : sbr_data_sampler{}; }
SBR_API sbr_shape_sampler SBR_TerrainSampler(const sbr_terrain_params* P) { return P ? sbr_shape_sampler{TerrainFn, Terrain8, P} : sbr_shape_sampler{}; }
SBR_API sbr_data_sampler SBR_TerrainColourSampler(const sbr_terrain_params* P) { return P ? sbr_data_sampler{TerrainColourFn, P} : sbr_data_sampler{}; }
SBR_API sbr_data_sampler SBR_TerrainNormalSampler(const sbr_terrain_params* P) { return P ? sbr_data_sampler{TerrainNormalFn, P} : sbr_data_sampler{}; }

SBR_API double SBR_TerrainHeight(const sbr_terrain_params* P, double X, double Z)
{
    if (!P) return 0;
    return Height(Config(P), X, Z);
}

// std::lround (halves away from zero) without the libm call: exact, for |V| < 2^62.
static inline int64_t RoundHalfAway(double V)
{
    const int64_t T = int64_t(V); // towards zero
    const double F = V - double(T); // exact
    return T + int64_t(F >= 0.5) - int64_t(F <= -0.5); // no branch: the fraction is unpredictable
}

SBR_API uint32_t SBR_PackColour(sbrv3 C)
{
    auto Q = [](float V) { return uint32_t(RoundHalfAway(double(Clamp01(std::isnan(V) ? 0.f : V) * 255.0f))); };
    return Q(C.X) | Q(C.Y) << 8 | Q(C.Z) << 16 | 0xFFu << 24;
}

SBR_API sbrv3 SBR_UnpackColour(uint32_t C)
{
    return sbrv3{float(C & 0xFF) / 255.f, float(C >> 8 & 0xFF) / 255.f, float(C >> 16 & 0xFF) / 255.f};
}

static inline uint32_t PackNormalOf(sbrv3 N)
{
    double X = N.X, Y = N.Y, Z = N.Z;
    if (!std::isfinite(X) || !std::isfinite(Y) || !std::isfinite(Z)) X = Y = Z = 0;
    double L1 = std::fabs(X) + std::fabs(Y) + std::fabs(Z);
    if (L1 <= 0) return 0; // decodes to +Z
    X /= L1;
    Y /= L1;
    // The lower hemisphere folded, without a branch (the sign of Z is unpredictable).
    const double Ox = (1 - std::fabs(Y)) * sbr::SelectDouble(X >= 0, 1.0, -1.0);
    const double Oy = (1 - std::fabs(X)) * sbr::SelectDouble(Y >= 0, 1.0, -1.0);
    X = sbr::SelectDouble(Z < 0, Ox, X);
    Y = sbr::SelectDouble(Z < 0, Oy, Y);
    auto Q = [](double V) { return uint32_t(uint16_t(int16_t(RoundHalfAway(std::max(-1.0, std::min(1.0, V)) * 32767.0)))); };
    return Q(X) | Q(Y) << 16;
}

static inline sbrv3 UnpackNormalOf(uint32_t P)
{
    // Each code over 32767, the code -32768 clamped to -1 (as -32767: the same double).
    const int32_t IX = int16_t(P & 0xFFFF), IY = int16_t(P >> 16);
    const double X = (IX + int32_t(IX == -32768)) / 32767.0, Y = (IY + int32_t(IY == -32768)) / 32767.0;
    const double AX = std::fabs(X), AY = std::fabs(Y), Z = 1 - AX - AY;
    // The lower hemisphere (Z < 0) unfolded: there |X| becomes 1 - |Y| and |Y| 1 - |X|, each
    // then the smaller of the two, and elsewhere each is the smaller already, so a minimum of
    // non-negative values (without a branch: the sign of Z is unpredictable) with the sign kept.
    // (X is never -0, so its sign is that of X >= 0 ? 1 : -1.)
    const double FX = std::copysign(sbr::MinNonNegative(AX, 1 - AY), X), FY = std::copysign(sbr::MinNonNegative(AY, 1 - AX), Y);
    const double L = std::sqrt(FX * FX + FY * FY + Z * Z);
    return sbrv3{float(FX / L), float(FY / L), float(Z / L)};
}

SBR_API uint32_t SBR_PackNormal(sbrv3 N) { return PackNormalOf(N); }
SBR_API sbrv3 SBR_UnpackNormal(uint32_t P) { return UnpackNormalOf(P); }

} // extern "C"
