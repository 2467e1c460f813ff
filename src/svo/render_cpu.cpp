// CPU image rendering: one primary ray per pixel through svo/traverse.h, rows handed out to
// std::threads, simple shading (colour x (ambient + Lambert), optional shadow rays).
#include "svo/traverse.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <system_error>
#include <thread>
#include <vector>

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr float kAmbient = 0.25f;

bool Finite(const sbr_dvec3& V) { return std::isfinite(V.X) && std::isfinite(V.Y) && std::isfinite(V.Z); }
double Dot(const sbr_dvec3& A, const sbr_dvec3& B) { return A.X * B.X + A.Y * B.Y + A.Z * B.Z; }
sbr_dvec3 Cross(const sbr_dvec3& A, const sbr_dvec3& B)
{
    return sbr_dvec3{A.Y * B.Z - A.Z * B.Y, A.Z * B.X - A.X * B.Z, A.X * B.Y - A.Y * B.X};
}
uint8_t ToByte(float V) { return uint8_t(std::min(1.0f, std::max(0.0f, V)) * 255.0f + 0.5f); }

struct RowStats
{
    uint64_t Hits = 0, Rays = 0;
    double Sum = 0;
    double Min = std::numeric_limits<double>::infinity();
    double Max = -std::numeric_limits<double>::infinity();
};

struct Renderer
{
    const sbr_svo* Scene;
    sbr_tr_buf Buf;
    sbr_tr_scene Sc;
    sbr_dvec3 Eye, F, R, U;
    double TanHalf;
    uint32_t W, H;
    double Lod;
    sbr_shading Shading;
    bool Shadows;
    float Light[3];
    float Sky[3];
    uint8_t* RGBA;
    float* Depth;
    RowStats* Rows;
    std::atomic<uint32_t> NextRow{0};

    // Camera ray of pixel (Px, Py) exactly as SBR_LookAt documents (not yet normalised).
    sbr_dvec3 PixelDir(uint32_t Px, uint32_t Py) const
    {
        double Sx = (2.0 * (Px + 0.5) / W - 1.0) * TanHalf * W / H;
        double Sy = (1.0 - 2.0 * (Py + 0.5) / H) * TanHalf;
        return sbr_dvec3{F.X + Sx * R.X + Sy * U.X, F.Y + Sx * R.Y + Sy * U.Y, F.Z + Sx * R.Z + Sy * U.Z};
    }

    // True when the light is blocked from the entry point of hit H of ray Ray.
    bool InShadow(const sbr_tr_ray& Ray, const sbr_tr_hit& Hit) const
    {
        // Start exactly on the voxel planes crossed at the entry point, so that the shadow ray
        // cannot see the cell it leaves.
        const sbr::HitEntry E = sbr::EntryOf(*Scene, Ray, Hit);
        double P[3] = {Ray.OX + Hit.T * Ray.DX, Ray.OY + Hit.T * Ray.DY, Ray.OZ + Hit.T * Ray.DZ};
        const int32_t V[3] = {E.Voxel.X, E.Voxel.Y, E.Voxel.Z};
        for (uint32_t K = 0; K < 3; ++K)
            if (E.Crossed >> K & 1u) P[K] = double((Ray.Mirror >> K & 1u) ? V[K] + 1 : V[K]);
        sbr_tr_ray S = sbr_tr_setup(Sc.MaxDepth, P[0], P[1], P[2], Light[0], Light[1], Light[2], SBR_TR_BIG, 0.0);
        sbr_tr_hit SH;
        sbr_tr_cast(Buf, Sc, S, SH);
        return SH.Hit;
    }

    void RenderRow(uint32_t Py)
    {
        RowStats St;
        uint8_t* Out = RGBA + size_t(Py) * W * 4;
        float* DOut = Depth + size_t(Py) * W;
        for (uint32_t Px = 0; Px < W; ++Px)
        {
            sbr_dvec3 Dir = F;
            sbr::UnitDir(PixelDir(Px, Py), Dir);
            sbr_tr_ray Ray = sbr::PrepareRay(*Scene, Eye, Dir, 0.0, Lod);
            sbr_tr_hit Hit;
            sbr_tr_cast(Buf, Sc, Ray, Hit);
            ++St.Rays;
            float Rgb[3] = {0, 0, 0};
            if (!Hit.Hit)
            {
                DOut[Px] = std::numeric_limits<float>::infinity();
                if (Shading == SBR_SHADING_FULL) { Rgb[0] = Sky[0]; Rgb[1] = Sky[1]; Rgb[2] = Sky[2]; }
            }
            else
            {
                double Dist = Hit.T * Scene->VoxelSize;
                DOut[Px] = float(Dist);
                ++St.Hits;
                St.Sum += Dist;
                St.Min = std::min(St.Min, Dist);
                St.Max = std::max(St.Max, Dist);
                if (Shading != SBR_SHADING_DEPTH)
                {
                    uint32_t Colour, Packed;
                    sbr::HitAttributes(*Scene, Hit, Colour, Packed);
                    float N[3];
                    if (Scene->HasNormal)
                    {
                        sbrv3 V = SBR_UnpackNormal(Packed);
                        N[0] = V.X; N[1] = V.Y; N[2] = V.Z;
                    }
                    else
                    {
                        sbr_ivec3 Face = sbr::EntryOf(*Scene, Ray, Hit).Face;
                        N[0] = float(Face.X); N[1] = float(Face.Y); N[2] = float(Face.Z);
                        if (!Hit.EntryMask) { N[0] = -float(Dir.X); N[1] = -float(Dir.Y); N[2] = -float(Dir.Z); }
                    }
                    if (Shading == SBR_SHADING_NORMALS)
                    {
                        for (int K = 0; K < 3; ++K) Rgb[K] = N[K] * 0.5f + 0.5f;
                    }
                    else
                    {
                        float Base[3] = {0.8f, 0.8f, 0.8f};
                        if (Scene->HasColour)
                        {
                            sbrv3 C = SBR_UnpackColour(Colour);
                            Base[0] = C.X; Base[1] = C.Y; Base[2] = C.Z;
                        }
                        float Lambert = std::max(0.0f, N[0] * Light[0] + N[1] * Light[1] + N[2] * Light[2]);
                        if (Shadows && Lambert > 0 && Hit.EntryMask)
                        {
                            ++St.Rays;
                            if (InShadow(Ray, Hit)) Lambert = 0;
                        }
                        float Shade = kAmbient + (1.0f - kAmbient) * Lambert;
                        for (int K = 0; K < 3; ++K) Rgb[K] = Base[K] * Shade;
                    }
                }
            }
            Out[4 * Px + 0] = ToByte(Rgb[0]);
            Out[4 * Px + 1] = ToByte(Rgb[1]);
            Out[4 * Px + 2] = ToByte(Rgb[2]);
            Out[4 * Px + 3] = 255;
        }
        Rows[Py] = St;
    }

    void Work()
    {
        for (;;)
        {
            uint32_t Py = NextRow.fetch_add(1, std::memory_order_relaxed);
            if (Py >= H) return;
            RenderRow(Py);
        }
    }
};

sbr_result CheckUnit(const char* Name, const sbr_dvec3& V)
{
    double L = std::sqrt(Dot(V, V));
    if (!Finite(V) || !(L > 0.5 && L < 2.0))
        return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_RenderImageCPU: View->%s (%g, %g, %g) is not a unit vector", Name,
                         V.X, V.Y, V.Z);
    return SBR_OK;
}

} // namespace

extern "C" {

SBR_API sbr_result SBR_LookAt(sbr_view_data* View, sbr_dvec3 Eye, sbr_dvec3 Target, sbr_dvec3 Up)
{
    return sbr::Guard("SBR_LookAt", [&]() -> sbr_result {
        if (!View) return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_LookAt: View is NULL");
        if (!Finite(Eye) || !Finite(Target) || !Finite(Up))
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_LookAt: eye, target and up must be finite");
        sbr_dvec3 D{Target.X - Eye.X, Target.Y - Eye.Y, Target.Z - Eye.Z};
        double L = std::sqrt(Dot(D, D));
        if (!(L > 0)) return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_LookAt: eye and target are the same point");
        sbr_dvec3 F{D.X / L, D.Y / L, D.Z / L};
        sbr_dvec3 R = Cross(F, Up);
        double RL = std::sqrt(Dot(R, R));
        double UL = std::sqrt(Dot(Up, Up));
        if (!(RL > 1e-12 * UL) || !(UL > 0))
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_LookAt: up (%g, %g, %g) is zero or parallel to the view direction",
                             Up.X, Up.Y, Up.Z);
        R = sbr_dvec3{R.X / RL, R.Y / RL, R.Z / RL};
        View->Position = Eye;
        View->Forward = F;
        View->Right = R;
        View->Up = Cross(R, F);
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_RenderImageCPU(const sbr_svo* Scene, const sbr_view_data* View, const sbr_render_options* Options,
                                      uint8_t* OutRGBA, float* OutDepth, sbr_render_stats* OutStats)
{
    return sbr::Guard("SBR_RenderImageCPU", [&]() -> sbr_result {
        auto Start = std::chrono::steady_clock::now();
        if (!Scene || !View || !OutRGBA)
            return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_RenderImageCPU: %s is NULL",
                             !Scene ? "Scene" : !View ? "View" : "OutRGBA");
        if (OutStats) *OutStats = sbr_render_stats{};
        sbr_render_options Opt{};
        if (Options) Opt = *Options;
        if (View->Width == 0 || View->Height == 0)
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_RenderImageCPU: image size %ux%u is empty", View->Width,
                             View->Height);
        if (uint64_t(View->Width) * View->Height > (uint64_t(1) << 31))
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_RenderImageCPU: image size %ux%u is too large", View->Width,
                             View->Height);
        if (!Finite(View->Position))
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_RenderImageCPU: View->Position is not finite");
        if (sbr_result E = CheckUnit("Forward", View->Forward)) return E;
        if (sbr_result E = CheckUnit("Right", View->Right)) return E;
        if (sbr_result E = CheckUnit("Up", View->Up)) return E;
        double Fov = View->FovY == 0 ? kPi / 3 : View->FovY;
        if (!(Fov > 0 && Fov < kPi))
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_RenderImageCPU: FovY %g must be in (0, pi) radians", View->FovY);
        if (Opt.Shading != SBR_SHADING_FULL && Opt.Shading != SBR_SHADING_DEPTH && Opt.Shading != SBR_SHADING_NORMALS)
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_RenderImageCPU: unknown shading mode %d", int(Opt.Shading));
        if (!(Opt.LodPixels >= 0) || std::isinf(Opt.LodPixels))
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_RenderImageCPU: LodPixels %g must be finite and >= 0",
                             Opt.LodPixels);
        if (!std::isfinite(Opt.LightDir.X) || !std::isfinite(Opt.LightDir.Y) || !std::isfinite(Opt.LightDir.Z))
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_RenderImageCPU: LightDir is not finite");

        Renderer Rd;
        Rd.Scene = Scene;
        Rd.Buf = sbr_tr_make_buf(Scene);
        Rd.Sc = sbr::TraversalScene(*Scene);
        Rd.Eye = View->Position;
        Rd.F = View->Forward;
        Rd.R = View->Right;
        Rd.U = View->Up;
        Rd.TanHalf = std::tan(Fov / 2);
        Rd.W = View->Width;
        Rd.H = View->Height;
        Rd.Lod = Opt.LodPixels * 2 * Rd.TanHalf / View->Height; // the angle of LodPixels pixels
        Rd.Shading = Opt.Shading;
        Rd.Shadows = Opt.Shadows != 0;
        sbrv3 L = Opt.LightDir;
        if (L.X == 0 && L.Y == 0 && L.Z == 0) L = sbrv3{0.35f, 1.0f, 0.25f};
        float LL = std::sqrt(L.X * L.X + L.Y * L.Y + L.Z * L.Z);
        Rd.Light[0] = L.X / LL; Rd.Light[1] = L.Y / LL; Rd.Light[2] = L.Z / LL;
        sbrv3 Sky = Opt.SkyColour;
        if (Sky.X == 0 && Sky.Y == 0 && Sky.Z == 0) Sky = sbrv3{0.53f, 0.72f, 0.92f};
        Rd.Sky[0] = Sky.X; Rd.Sky[1] = Sky.Y; Rd.Sky[2] = Sky.Z;
        Rd.RGBA = OutRGBA;
        std::vector<float> DepthTmp;
        if (!OutDepth) DepthTmp.resize(size_t(Rd.W) * Rd.H);
        Rd.Depth = OutDepth ? OutDepth : DepthTmp.data();
        std::vector<RowStats> Rows(Rd.H);
        Rd.Rows = Rows.data();

        uint32_t Threads = Opt.Threads ? Opt.Threads : std::max(1u, std::thread::hardware_concurrency());
        Threads = std::min(Threads, Rd.H);
        std::vector<std::thread> Pool;
        Pool.reserve(Threads - 1);
        for (uint32_t I = 1; I < Threads; ++I)
        {
            try { Pool.emplace_back([&Rd] { Rd.Work(); }); }
            catch (const std::system_error&) { break; } // fewer threads still render the image
        }
        Rd.Work();
        for (std::thread& T : Pool) T.join();

        // Statistics in row order, so they do not depend on the thread count.
        sbr_render_stats St{};
        St.DepthMin = std::numeric_limits<double>::infinity();
        St.DepthMax = -std::numeric_limits<double>::infinity();
        double Sum = 0;
        for (const RowStats& R : Rows)
        {
            St.Rays += R.Rays;
            St.Hits += R.Hits;
            Sum += R.Sum;
            St.DepthMin = std::min(St.DepthMin, R.Min);
            St.DepthMax = std::max(St.DepthMax, R.Max);
        }
        if (St.Hits) St.DepthMean = Sum / double(St.Hits);
        else St.DepthMin = St.DepthMax = 0;

        if (Opt.Shading == SBR_SHADING_DEPTH)
        {
            // Near bright (255), far dark (51), misses black, over this image's depth range.
            const double Range = St.DepthMax - St.DepthMin;
            const size_t Count = size_t(Rd.W) * Rd.H;
            for (size_t I = 0; I < Count; ++I)
            {
                float D = Rd.Depth[I];
                uint8_t V = 0;
                if (std::isfinite(D))
                {
                    double X = Range > 0 ? (double(D) - St.DepthMin) / Range : 0.0;
                    V = ToByte(float(1.0 - 0.8 * std::min(1.0, std::max(0.0, X))));
                }
                OutRGBA[4 * I + 0] = OutRGBA[4 * I + 1] = OutRGBA[4 * I + 2] = V;
                OutRGBA[4 * I + 3] = 255;
            }
        }
        St.WallMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - Start).count();
        if (OutStats) *OutStats = St;
        return SBR_OK;
    });
}

} // extern "C"
