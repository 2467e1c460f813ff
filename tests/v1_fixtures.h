// The scenes of the version 1 scene files in tests/data (v1_colour_normal.svo, v1_geometry.svo and
// their _tiny twins for 64 nodes per block). tests/make_v1_fixtures.cpp wrote the files with the
// library of their time; v1_files_test.cpp builds the same scenes with today's library and checks
// that the files still load to them, so "files written before a format change load unchanged"
// stays tested whatever the writer does now. The files are never rewritten by the build.
#pragma once

#include <sabre/sabre.h>

namespace v1fixture {

enum Kind { ColourNormal = 0, Geometry = 1, KindCount = 2 };

constexpr uint32_t kDepth = 6; // 64^3 voxels

inline const char* Stem(int K) { return K == ColourNormal ? "v1_colour_normal" : "v1_geometry"; }

// The fixture's colours: the position within the shell's bounding box as RGB, clamped to 0..1, the
// values stored as they are. Written out here rather than taken from the library's sphere colour
// sampler, so that a change of the built-in samplers cannot change what the fixtures must hold.
inline sbrv3 PositionColour(sbr_box B, const sbr_svo*, const void* U)
{
    const sbr_sphere_params* P = static_cast<const sbr_sphere_params*>(U);
    const double H = B.Size * 0.5, S = P->Radius > 0 ? 0.5 / P->Radius : 0.0;
    auto F = [&](double V, double C) {
        const double T = (V - C) * S + 0.5;
        return float(T < 0 ? 0 : T > 1 ? 1 : T);
    };
    return sbrv3{F(B.Min.X + H, P->Centre.X), F(B.Min.Y + H, P->Centre.Y), F(B.Min.Z + H, P->Centre.Z)};
}

// The scene of fixture K, built by sampling (a sphere shell with colours and normals off the
// centre; a solid sphere without attributes), with a non-default placement so that the header's
// scale, origin and voxel size are checked too.
inline sbr_result Build(int K, sbr_svo** Out)
{
    static const sbr_sphere_params Shell{{29.5, 33.0, 31.25}, 7.5, 0.0, {0, 0, 0}};
    static const sbr_sphere_params Solid{{32.0, 30.0, 34.0}, 19.5, 0.0, {0, 0, 0}};
    sbr_scene_desc D{};
    D.MaxDepth = kDepth;
    D.ScaleExponent = 2;
    D.Origin = {1.5, -2.0, 0.25};
    D.Threads = 1;
    if (K == ColourNormal)
    {
        D.Shape = SBR_SphereShellSampler(&Shell);
        D.Colour = sbr_data_sampler{PositionColour, &Shell};
        D.Normal = SBR_SphereNormalSampler(&Shell);
    }
    else D.Shape = SBR_SolidSphereSampler(&Solid);
    return SBR_CreateScene(&D, Out);
}

} // namespace v1fixture
