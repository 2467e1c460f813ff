// The viewer's camera and the little vector arithmetic it needs: a first-person eye and target,
// and the mapping between window points and rays or world positions.
#pragma once

#include <sabre/sabre.h>

#include <algorithm>
#include <cmath>

namespace viewer {

constexpr double kPi = 3.14159265358979323846;

inline sbr_dvec3 Add(sbr_dvec3 A, sbr_dvec3 B) { return {A.X + B.X, A.Y + B.Y, A.Z + B.Z}; }
inline sbr_dvec3 Sub(sbr_dvec3 A, sbr_dvec3 B) { return {A.X - B.X, A.Y - B.Y, A.Z - B.Z}; }
inline sbr_dvec3 Mul(sbr_dvec3 A, double S) { return {A.X * S, A.Y * S, A.Z * S}; }
inline double Dot(sbr_dvec3 A, sbr_dvec3 B) { return A.X * B.X + A.Y * B.Y + A.Z * B.Z; }

// A first-person camera: an eye and a target (the view is SBR_LookAt of both). Up is the model's up
// axis: +y (glTF's convention, the model's front facing +z) or, with ZUp, +z (the front facing -y).
// Yaw turns about Up, from the front axis towards +x; pitch tilts towards Up.
struct Camera
{
    sbr_dvec3 Eye{1.25, 0.95, -0.45}, Target{0.5, 0.5, 0.5};
    double FovDeg = 60;
    bool ZUp = false;

    sbr_dvec3 Up() const { return ZUp ? sbr_dvec3{0, 0, 1} : sbr_dvec3{0, 1, 0}; }
    sbr_dvec3 Front() const { return ZUp ? sbr_dvec3{0, -1, 0} : sbr_dvec3{0, 0, 1}; }
    // A direction given in the model's frame (x right, y up, z front) in world coordinates.
    sbr_dvec3 FromModel(sbr_dvec3 M) const { return Add(Add(sbr_dvec3{M.X, 0, 0}, Mul(Up(), M.Y)), Mul(Front(), M.Z)); }

    sbr_dvec3 Forward() const
    {
        sbr_dvec3 D = Sub(Target, Eye);
        const double L = std::sqrt(Dot(D, D));
        return L > 0 ? Mul(D, 1 / L) : Front();
    }
    // Yaw and pitch in radians of the forward direction.
    void Angles(double& Yaw, double& Pitch) const
    {
        const sbr_dvec3 F = Forward();
        Yaw = std::atan2(F.X, Dot(F, Front()));
        Pitch = std::asin(std::clamp(Dot(F, Up()), -1.0, 1.0));
    }
    void SetAngles(double Yaw, double Pitch)
    {
        Pitch = std::clamp(Pitch, -89.0 * kPi / 180, 89.0 * kPi / 180);
        const double L = std::sqrt(Dot(Sub(Target, Eye), Sub(Target, Eye)));
        const sbr_dvec3 F = FromModel({std::cos(Pitch) * std::sin(Yaw), std::sin(Pitch), std::cos(Pitch) * std::cos(Yaw)});
        Target = Add(Eye, Mul(F, L > 0 ? L : 1.0));
    }
    void Move(sbr_dvec3 D)
    {
        Eye = Add(Eye, D);
        Target = Add(Target, D);
    }
    bool View(uint32_t W, uint32_t H, sbr_view_data& Out) const
    {
        Out = sbr_view_data{};
        Out.Width = W;
        Out.Height = H;
        Out.FovY = FovDeg * kPi / 180;
        return SBR_LookAt(&Out, Eye, Target, Up()) == SBR_OK;
    }
};

// The direction of the ray through window point (X, Y) (pixels, top left origin; a pixel's
// centre is at +0.5), as SBR_LookAt documents it.
inline sbr_dvec3 RayThrough(const sbr_view_data& V, double X, double Y)
{
    const double T = std::tan(V.FovY / 2);
    const double Sx = (2.0 * X / V.Width - 1.0) * T * V.Width / V.Height;
    const double Sy = (1.0 - 2.0 * Y / V.Height) * T;
    return Add(V.Forward, Add(Mul(V.Right, Sx), Mul(V.Up, Sy)));
}

// Window point of a world position; false behind the eye.
inline bool Project(const sbr_view_data& V, sbr_dvec3 P, double& X, double& Y)
{
    const sbr_dvec3 D = Sub(P, V.Position);
    const double Z = Dot(D, V.Forward);
    if (Z <= 1e-9) return false;
    const double T = std::tan(V.FovY / 2);
    const double Sx = Dot(D, V.Right) / Z, Sy = Dot(D, V.Up) / Z;
    X = (Sx / (T * V.Width / V.Height) + 1.0) * V.Width / 2;
    Y = (1.0 - Sy / T) * V.Height / 2;
    return true;
}

} // namespace viewer
