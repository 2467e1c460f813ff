// Framing: the occupied bounds of a scene (a branch-and-bound walk of the tree per axis end) and
// a camera that fits a world box into a view (SBR_FrameView).
#include "core/error.h"
#include "core/node.h"
#include "core/scene.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace {

// The lowest (or, with Max, the highest) voxel coordinate along Axis of any occupied voxel below
// the node at R, whose cell starts at O and whose octants are Half voxels wide. Best holds the
// best coordinate found so far; a half or octant that cannot beat it is skipped, so the walk
// follows the extreme octants and descends elsewhere only while a subtree could still win.
void Extreme(const sbr_svo& S, sbr::NodeRef R, const int64_t O[3], int64_t Half, int Axis, bool Max, int64_t& Best)
{
    const uint32_t N = S.Node(R);
    const uint32_t Occ = sbr::OccupiedMask(N);
    const uint32_t NonLeaf = Half > 1 ? sbr::NonLeafMask(N) : 0u; // octants of one voxel are leaves
    for (uint32_t Side = 0; Side < 2; ++Side)
    {
        const uint32_t Bit = Max ? 1u - Side : Side; // the half nearer the wanted end first
        const int64_t Lo = O[Axis] + int64_t(Bit) * Half, Hi = Lo + Half - 1;
        for (uint32_t Oct = 0; Oct < 8; ++Oct)
        {
            if ((Max ? Hi <= Best : Lo >= Best)) break; // nothing in this half can do better
            if ((Oct >> Axis & 1u) != Bit || !(Occ >> Oct & 1u)) continue;
            if (!(NonLeaf >> Oct & 1u))
            {
                Best = Max ? std::max(Best, Hi) : std::min(Best, Lo);
                continue;
            }
            const int64_t C[3] = {O[0] + int64_t(Oct & 1u) * Half, O[1] + int64_t(Oct >> 1 & 1u) * Half,
                                  O[2] + int64_t(Oct >> 2 & 1u) * Half};
            Extreme(S, S.Child(R, Oct), C, Half / 2, Axis, Max, Best);
        }
    }
}

double Dot(sbr_dvec3 A, sbr_dvec3 B) { return A.X * B.X + A.Y * B.Y + A.Z * B.Z; }
bool Finite(sbr_dvec3 V) { return std::isfinite(V.X) && std::isfinite(V.Y) && std::isfinite(V.Z); }

} // namespace

extern "C" {

SBR_API sbr_result SBR_GetOccupiedBounds(const sbr_svo* Scene, sbr_occupied_bounds* OutBounds)
{
    return sbr::Guard("SBR_GetOccupiedBounds", [&]() -> sbr_result {
        if (!Scene || !OutBounds)
            return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_GetOccupiedBounds: %s is NULL", !Scene ? "Scene" : "OutBounds");
        *OutBounds = sbr_occupied_bounds{};
        if (Scene->MaxDepth == 0 || sbr::OccupiedMask(Scene->Node(Scene->Root)) == 0)
        {
            OutBounds->Empty = 1;
            return SBR_OK;
        }
        const int64_t O[3] = {0, 0, 0};
        const int64_t Half = int64_t(1) << (Scene->MaxDepth - 1);
        int64_t Lo[3], Hi[3];
        for (int Axis = 0; Axis < 3; ++Axis)
        {
            Lo[Axis] = std::numeric_limits<int64_t>::max();
            Hi[Axis] = -1;
            Extreme(*Scene, Scene->Root, O, Half, Axis, false, Lo[Axis]);
            Extreme(*Scene, Scene->Root, O, Half, Axis, true, Hi[Axis]);
        }
        OutBounds->VoxelMin = sbr_ivec3{int32_t(Lo[0]), int32_t(Lo[1]), int32_t(Lo[2])};
        OutBounds->VoxelMax = sbr_ivec3{int32_t(Hi[0]), int32_t(Hi[1]), int32_t(Hi[2])};
        const sbr_dvec3 Or = Scene->Origin;
        const double V = Scene->VoxelSize;
        OutBounds->Min = sbr_dvec3{Or.X + double(Lo[0]) * V, Or.Y + double(Lo[1]) * V, Or.Z + double(Lo[2]) * V};
        OutBounds->Max = sbr_dvec3{Or.X + double(Hi[0] + 1) * V, Or.Y + double(Hi[1] + 1) * V, Or.Z + double(Hi[2] + 1) * V};
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_FrameView(sbr_view_data* View, sbr_dvec3 Min, sbr_dvec3 Max, sbr_dvec3 Direction, sbr_dvec3 Up,
                                 double Fill)
{
    return sbr::Guard("SBR_FrameView", [&]() -> sbr_result {
        if (!View) return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_FrameView: View is NULL");
        if (!Finite(Min) || !Finite(Max) || !(Min.X <= Max.X && Min.Y <= Max.Y && Min.Z <= Max.Z))
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_FrameView: the box must be finite with Min <= Max");
        if (View->Width == 0 || View->Height == 0)
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_FrameView: View's Width and Height must be set");
        const double Fov = View->FovY == 0 ? 3.14159265358979323846 / 3 : View->FovY;
        if (!(Fov > 0 && Fov < 3.14159265358979323846))
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_FrameView: FovY %g is not in (0, pi)", View->FovY);
        if (Fill == 0) Fill = 0.9;
        if (!(Fill > 0 && Fill <= 1))
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_FrameView: Fill %g is not in (0, 1]", Fill);
        // The orientation first (SBR_LookAt checks the direction and the up vector), from the origin.
        sbr_view_data V = *View;
        if (!Finite(Direction))
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_FrameView: the direction must be finite");
        if (SBR_LookAt(&V, sbr_dvec3{0, 0, 0}, Direction, Up) != SBR_OK)
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT,
                             "SBR_FrameView: the direction (%g, %g, %g) is zero, or up (%g, %g, %g) is zero or parallel to it",
                             Direction.X, Direction.Y, Direction.Z, Up.X, Up.Y, Up.Z);
        // A corner p lies inside the view when |(p - E).r| <= Kx (p - E).f and |(p - E).u| <= Ky
        // (p - E).f. In camera coordinates (a, b, c) = (E.r, E.u, E.f) each pair of side planes
        // bounds a - Kx c from below and a + Kx c from above; the eye nearest the box that meets
        // all of them touches both planes of one pair; the other pair leaves it room, in which it
        // is placed so that the box is centred.
        const double Ky = std::tan(Fov / 2) * Fill, Kx = Ky * double(V.Width) / double(V.Height);
        const double Inf = std::numeric_limits<double>::infinity();
        double A1 = -Inf, A2 = Inf, B1 = -Inf, B2 = Inf, NearF = Inf;
        sbr_dvec3 Cam[8]; // the corners in camera coordinates (r, u, f)
        for (int I = 0; I < 8; ++I)
        {
            const sbr_dvec3 P = {I & 1 ? Max.X : Min.X, I & 2 ? Max.Y : Min.Y, I & 4 ? Max.Z : Min.Z};
            Cam[I] = sbr_dvec3{Dot(P, V.Right), Dot(P, V.Up), Dot(P, V.Forward)};
            A1 = std::max(A1, Cam[I].X - Kx * Cam[I].Z);
            A2 = std::min(A2, Cam[I].X + Kx * Cam[I].Z);
            B1 = std::max(B1, Cam[I].Y - Ky * Cam[I].Z);
            B2 = std::min(B2, Cam[I].Y + Ky * Cam[I].Z);
            NearF = std::min(NearF, Cam[I].Z);
        }
        const double Extent = std::max({Max.X - Min.X, Max.Y - Min.Y, Max.Z - Min.Z});
        // The eye stays in front of the box's nearest corner (a box of zero size is seen from one
        // unit away).
        double C = std::min((A2 - A1) / (2 * Kx), (B2 - B1) / (2 * Ky));
        C = std::min(C, NearF - (Extent > 0 ? 1e-6 * Extent : 1.0));
        // Along each image axis, the eye where the box's projection reaches as far to one side as
        // to the other (the extents change monotonically with the eye's position: bisection). On
        // the axis that binds, that is the midpoint of the planes' bounds.
        auto Centre = [&](double Lo, double Hi, bool AlongUp) {
            for (int It = 0; It < 100 && Hi - Lo > 1e-12 * (1 + std::fabs(Lo) + std::fabs(Hi)); ++It)
            {
                const double M = (Lo + Hi) / 2;
                double Plus = -Inf, Minus = -Inf;
                for (const sbr_dvec3& P : Cam)
                {
                    const double S = ((AlongUp ? P.Y : P.X) - M) / (P.Z - C);
                    Plus = std::max(Plus, S);
                    Minus = std::max(Minus, -S);
                }
                (Plus > Minus ? Lo : Hi) = M;
            }
            return (Lo + Hi) / 2;
        };
        const double A = Centre(A1 + Kx * C, A2 - Kx * C, false), B = Centre(B1 + Ky * C, B2 - Ky * C, true);
        const sbr_dvec3 Eye = {A * V.Right.X + B * V.Up.X + C * V.Forward.X, A * V.Right.Y + B * V.Up.Y + C * V.Forward.Y,
                               A * V.Right.Z + B * V.Up.Z + C * V.Forward.Z};
        V.Position = Eye;
        if (!Finite(Eye)) return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_FrameView: the box is too large to frame");
        *View = V;
        return SBR_OK;
    });
}

} // extern "C"
