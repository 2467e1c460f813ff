// Single rays through the SVO: SBR_CastRay and the nearest leaf / free slot queries
// (SBR_GetNearestLeafSlot, SBR_GetNearestFreeSlot). The traversal itself is trace/traverse.h
// (Laine & Karras 2010).
#include "core/error.h"
#include "trace/traverse.h"

#include <cmath>

namespace {

bool Finite(const sbr_dvec3& V) { return std::isfinite(V.X) && std::isfinite(V.Y) && std::isfinite(V.Z); }

// Checks Origin/Dir and returns the unit direction.
sbr_result CheckRay(const char* Fn, const sbr_dvec3& Origin, const sbr_dvec3& Dir, sbr_dvec3& Unit)
{
    if (!Finite(Origin))
        return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: ray origin (%g, %g, %g) is not finite", Fn, Origin.X, Origin.Y,
                         Origin.Z);
    if (!Finite(Dir))
        return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: ray direction (%g, %g, %g) is not finite", Fn, Dir.X, Dir.Y, Dir.Z);
    if (!sbr::UnitDir(Dir, Unit)) return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: ray direction is zero", Fn);
    return SBR_OK;
}

struct Trace
{
    sbr_tr_ray Ray;
    sbr_tr_hit Hit;
};

Trace Cast(const sbr_svo& Scene, const sbr_dvec3& Origin, const sbr_dvec3& Unit, double MaxDistance, double Lod)
{
    Trace T;
    T.Ray = sbr::PrepareRay(Scene, Origin, Unit, MaxDistance, Lod);
    sbr_tr_cast(sbr_tr_make_buf(&Scene), sbr::TraversalScene(Scene), T.Ray, T.Hit);
    return T;
}

} // namespace

extern "C" {

SBR_API sbr_result SBR_CastRay(const sbr_svo* Scene, const sbr_ray* Ray, sbr_ray_hit* OutHit)
{
    return sbr::Guard("SBR_CastRay", [&]() -> sbr_result {
        if (!Scene || !Ray || !OutHit)
            return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_CastRay: %s is NULL", !Scene ? "Scene" : !Ray ? "Ray" : "OutHit");
        *OutHit = sbr_ray_hit{};
        sbr_dvec3 Unit;
        if (sbr_result R = CheckRay("SBR_CastRay", Ray->Origin, Ray->Dir, Unit)) return R;
        if (!(Ray->MaxDistance >= 0) || std::isinf(Ray->MaxDistance))
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_CastRay: MaxDistance %g must be finite and >= 0 (0: unlimited)",
                             Ray->MaxDistance);
        if (!(Ray->LodFactor >= 0) || std::isinf(Ray->LodFactor))
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_CastRay: LodFactor %g must be finite and >= 0 (0: off)",
                             Ray->LodFactor);
        Trace T = Cast(*Scene, Ray->Origin, Unit, Ray->MaxDistance, Ray->LodFactor);
        if (!T.Hit.Hit) return SBR_OK;
        const sbr_tr_hit& H = T.Hit;
        OutHit->Hit = 1;
        OutHit->Depth = Scene->MaxDepth - uint32_t(H.Scale);
        OutHit->Distance = H.T * Scene->VoxelSize;
        OutHit->Cell = sbr_box{{H.CX, H.CY, H.CZ}, int32_t(1) << H.Scale};
        const sbr::HitEntry E = sbr::EntryOf(*Scene, T.Ray, H);
        OutHit->Voxel = E.Voxel;
        OutHit->FaceNormal = E.Face;
        uint32_t Colour, Normal;
        sbr::HitAttributes(*Scene, H, Colour, Normal);
        OutHit->Colour = Colour;
        OutHit->Normal = Scene->HasNormal ? SBR_UnpackNormal(Normal) : sbrv3{0, 0, 0};
        OutHit->Record = sbr::HitRecord(*Scene, H);
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_GetNearestLeafSlot(const sbr_svo* Scene, sbr_dvec3 Origin, sbr_dvec3 Dir, uint32_t* OutFound,
                                          sbr_ivec3* OutVoxel)
{
    return sbr::Guard("SBR_GetNearestLeafSlot", [&]() -> sbr_result {
        if (!Scene || !OutFound || !OutVoxel)
            return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_GetNearestLeafSlot: %s is NULL",
                             !Scene ? "Scene" : !OutFound ? "OutFound" : "OutVoxel");
        *OutFound = 0;
        *OutVoxel = sbr_ivec3{0, 0, 0};
        sbr_dvec3 Unit;
        if (sbr_result R = CheckRay("SBR_GetNearestLeafSlot", Origin, Dir, Unit)) return R;
        Trace T = Cast(*Scene, Origin, Unit, 0, 0);
        if (!T.Hit.Hit) return SBR_OK;
        *OutFound = 1;
        *OutVoxel = sbr::EntryOf(*Scene, T.Ray, T.Hit).Voxel;
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_GetNearestFreeSlot(const sbr_svo* Scene, sbr_dvec3 Origin, sbr_dvec3 Dir, uint32_t* OutFound,
                                          sbr_ivec3* OutVoxel)
{
    return sbr::Guard("SBR_GetNearestFreeSlot", [&]() -> sbr_result {
        if (!Scene || !OutFound || !OutVoxel)
            return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_GetNearestFreeSlot: %s is NULL",
                             !Scene ? "Scene" : !OutFound ? "OutFound" : "OutVoxel");
        *OutFound = 0;
        *OutVoxel = sbr_ivec3{0, 0, 0};
        sbr_dvec3 Unit;
        if (sbr_result R = CheckRay("SBR_GetNearestFreeSlot", Origin, Dir, Unit)) return R;
        Trace T = Cast(*Scene, Origin, Unit, 0, 0);
        if (!T.Hit.Hit) return SBR_OK;
        // The voxel just before the entry point, one step back across every voxel plane the ray
        // crosses there (several at an edge or corner): it lies in the empty space the ray came
        // through, unless that was outside the scene or the origin lies in the hit cell.
        const sbr::HitEntry E = sbr::EntryOf(*Scene, T.Ray, T.Hit);
        if (!E.Crossed) return SBR_OK;
        const sbr_ivec3 V = E.Previous;
        const int32_t N = int32_t(1) << Scene->MaxDepth;
        if (V.X < 0 || V.Y < 0 || V.Z < 0 || V.X >= N || V.Y >= N || V.Z >= N) return SBR_OK;
        *OutFound = 1;
        *OutVoxel = V;
        return SBR_OK;
    });
}

} // extern "C"
