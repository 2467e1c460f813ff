// W4 (CPU depth images) and W6 (GPU frames, timer queries of SBR_DrawRenderData) on the W2 shell
// and, with full shading, the W5 bunny.
#include "bench.h"

#include <algorithm>
#include <utility>

namespace bench {

void RunW4(const Options& O)
{
    const uint32_t W = 1280, H = 720;
    const size_t Px = size_t(W) * H;
    std::vector<uint8_t> Rgba(Px * 4);
    std::vector<float> Depth(Px);
    for (uint32_t D : O.W4D)
    {
        const uint64_t N = uint64_t(1) << D;
        const sbr_sphere_params P = SphereParams(D);
        SceneHolder S;
        const double BuildMs = Build(Shape::Shell, D, 0, P, S); // untimed for W4 (setup)
        for (const Camera& C : kCameras)
        {
            sbr_view_data View{};
            View.FovY = 60.0 * 3.14159265358979323846 / 180.0;
            View.Width = W;
            View.Height = H;
            Check(SBR_LookAt(&View, C.Eye, sbr_dvec3{0.5, 0.5, 0.5}, sbr_dvec3{0, 1, 0}), "SBR_LookAt");
            for (size_t TI = 0; TI < O.Threads.size(); ++TI)
            {
                const uint32_t T = O.Threads[TI];
                sbr_render_options Opt{};
                Opt.Shading = SBR_SHADING_DEPTH;
                Opt.LodPixels = 0; // level of detail off
                Opt.Threads = T;
                std::vector<double> Ms;
                sbr_render_stats St{};
                for (int R = 0; R < O.Reps; ++R)
                {
                    const auto T0 = Clock::now();
                    sbr_result Res = SBR_RenderImageCPU(S.S, &View, &Opt, Rgba.data(), Depth.data(), &St);
                    Ms.push_back(MsSince(T0));
                    Check(Res, "SBR_RenderImageCPU");
                }
                // Depth statistics recomputed here from OutDepth (float), as a cross-check of
                // the library's own (double) statistics.
                uint64_t Hits = 0;
                for (float V : Depth) Hits += std::isfinite(V) ? 1 : 0;
                const double Med = Median(Ms);
                JsonLine J;
                J.Add("workload", "W4_raycast").Add("d", D).Add("N", N).Add("target", "W2_sphere_shell")
                    .Add("method", "SBR_RenderImageCPU(depth, LOD off)").Add("camera", C.Name).Add("width", W)
                    .Add("height", H).Add("threads", T).Add("reps", O.Reps).Add("hits", St.Hits)
                    .Add("hits_from_depth_image", Hits).Add("wall_ms", Med).Add("wall_ms_all", Ms)
                    .Add("mrays_per_s", double(Px) / (Med * 1000.0)).Add("scene_build_ms", BuildMs)
                    .Add("depth_min", St.DepthMin).Add("depth_mean", St.DepthMean).Add("depth_max", St.DepthMax);
                if (const Ref* Rf = FindRef(C.Name, D))
                {
                    const double HitTol = 1e-4 * double(Rf->Hits);
                    const bool HitsOk = std::fabs(double(St.Hits) - double(Rf->Hits)) <= HitTol;
                    // The references are printed with 7 significant digits, so 1e-5 relative is
                    // checked against a rounded value: allow the rounding on top.
                    const double DepthTol = 1e-5 + 5e-7;
                    const bool DepthOk = Close(St.DepthMin, Rf->DMin, DepthTol) && Close(St.DepthMean, Rf->DMean, DepthTol) &&
                                         Close(St.DepthMax, Rf->DMax, DepthTol);
                    J.Add("ref_hits", Rf->Hits).Add("hits_ok", HitsOk).Add("ref_depth_mean", Rf->DMean)
                        .Add("depth_ok", DepthOk);
                }
                else
                    J.Null("ref_hits").Null("hits_ok");
                if (TI == 0 && !O.OutDir.empty())
                {
                    std::string Path = O.OutDir + "/w4_" + C.Name + "_d" + std::to_string(D) + ".png";
                    if (SBR_WritePNG(Path.c_str(), Rgba.data(), W, H) == SBR_OK) J.Add("image", Path);
                }
                J.Print();
            }
        }
    }
}

namespace {

// W2 with attributes for full shading: colour = the voxel's position in the unit cube as RGB, normal
// = the sphere's radial direction.
sbrv3 PositionColour(sbr_box B, const sbr_svo* Scene, const void*)
{
    sbr_scene_info I{};
    SBR_GetSceneInfo(Scene, &I);
    const float N = float(uint64_t(1) << I.MaxDepth), H = 0.5f * float(B.Size);
    return sbrv3{(float(B.Min.X) + H) / N, (float(B.Min.Y) + H) / N, (float(B.Min.Z) + H) / N};
}

// One W6 line's scene and renderer: the target, its shading mode and their set-up times.
struct W6Target
{
    uint32_t D;
    bool Bunny, Full;
    const std::string& Mode;
    double BuildMs, UploadMs;
    sbr_scene_info SI;
    sbr_render_data* Rd;
    sbr_render_data_info Info;
};

// The W6 frames of one target at one image size and camera: a first frame that sets the frame
// counts' budget, the warm-up and timed frames, and at 1280x720 the hits and depths read back.
void RunW6View(const Options& O, const W6Target& Tg, uint32_t W, uint32_t H, const Camera& C)
{
    const uint32_t D = Tg.D;
    const uint64_t N = uint64_t(1) << D;
    const bool Bunny = Tg.Bunny, Full = Tg.Full;
    const std::string& Mode = Tg.Mode;
    const double BuildMs = Tg.BuildMs, UploadMs = Tg.UploadMs;
    const sbr_scene_info& SI = Tg.SI;
    sbr_render_data* Rd = Tg.Rd;
    const sbr_render_data_info& Info = Tg.Info;
    const double Side = SI.VoxelSize * double(uint64_t(1) << SI.MaxDepth);
    auto World = [&](sbr_dvec3 U) {
        return sbr_dvec3{SI.Origin.X + Side * U.X, SI.Origin.Y + Side * U.Y, SI.Origin.Z + Side * U.Z};
    };
    sbr_view_data View{};
    View.FovY = 60.0 * 3.14159265358979323846 / 180.0;
    View.Width = W;
    View.Height = H;
    Check(SBR_LookAt(&View, World(C.Eye), World(sbr_dvec3{0.5, 0.5, 0.5}), sbr_dvec3{0, 1, 0}), "SBR_LookAt");
    sbr_render_options Opt{};
    Opt.Shading = Full ? SBR_SHADING_FULL : SBR_SHADING_DEPTH;
    // The first frame (with the kernel's first run) sets the frame counts' budget, as the peer does.
    sbr_gpu_frame_stats St{};
    Check(SBR_DrawRenderData(Rd, &View, &Opt, nullptr, &St), "SBR_DrawRenderData");
    int Warm = O.W6Warmup, Frames = O.W6Frames;
    const double Per = std::max(St.WallMs, 1e-3) / 1000.0;
    while ((Warm + Frames) * Per > O.W6BudgetS && (Warm > 1 || Frames > 3))
    {
        if (Warm > 1) Warm = Warm / 2;
        else Frames = std::max(3, Frames * 2 / 3);
    }
    for (int F = 1; F < Warm; ++F) Check(SBR_DrawRenderData(Rd, &View, &Opt, nullptr, &St), "SBR_DrawRenderData");
    std::vector<double> Gpu, Wall, Elapsed, Stamp, BeamMs, CastMs;
    const char* Timer = "";
    // The process's CPU time (llvmpipe's threads are ours): under load from other
    // processes it changes much less than the clocks do.
    const double Cpu0 = CpuSeconds();
    for (int F = 0; F < Frames; ++F)
    {
        Check(SBR_DrawRenderData(Rd, &View, &Opt, nullptr, &St), "SBR_DrawRenderData");
        Gpu.push_back(St.GpuMs);
        Wall.push_back(St.WallMs);
        Elapsed.push_back(St.ElapsedMs);
        Stamp.push_back(St.TimestampMs);
        BeamMs.push_back(St.BeamMs);
        CastMs.push_back(St.RaycastMs);
        Timer = St.GpuTimer;
    }
    const double CpuMs = (CpuSeconds() - Cpu0) * 1000.0 / Frames;
    const double Med = Median(Gpu);
    JsonLine J;
    J.Add("workload", "W6_gpu_frame").Add("d", D).Add("N", N).Add("target", Bunny ? "W5_bunny" : "W2_sphere_shell")
        .Add("method", O.W6NoBeam ? "SBR_DrawRenderData (OpenGL compute, LOD off, no beam pass)"
                                  : "SBR_DrawRenderData (OpenGL compute, LOD off, beam pass)").Add("camera", C.Name).Add("width", W)
        .Add("height", H).Add("shading", Mode).Add("threads", "gpu").Add("renderer", Info.Renderer)
        .Add("gl_version", Info.Version).Add("egl_platform", Info.Platform).Add("precision", Info.Double ? "fp64" : "fp32")
        .Add("block_buffers", Info.BlockBuffers).Add("record_buffers", Info.RecordBuffers)
        .Add("gpu_bytes", Info.GpuBytes).Add("warmup", Warm).Add("frames", Frames).Add("gpu_ms", Med)
        .Add("gpu_ms_all", Gpu).Add("gpu_timer", Timer).Add("time_elapsed_ms", Median(Elapsed))
        .Add("timestamp_ms", Median(Stamp)).Add("beam_ms", Median(BeamMs))
        .Add("raycast_ms", Median(CastMs)).Add("wall_ms", Median(Wall)).Add("cpu_ms_per_frame", CpuMs)
        .Add("mrays_per_s", double(W) * H / (Med * 1000.0)).Add("scene_build_ms", BuildMs)
        .Add("upload_ms", UploadMs);
    if (W == 1280 && H == 720)
    {
        // Hits and depths read back (outside the timed frames).
        std::vector<float> Depth(size_t(W) * H);
        sbr_gpu_target T{};
        T.Depth = Depth.data();
        if (!O.OutDir.empty())
        {
            static thread_local std::string Path;
            Path = O.OutDir + "/w6_" + (Bunny ? "bunny_" : "") + C.Name + "_d" + std::to_string(D) + "_" + Mode + ".png";
            T.PNGPath = Path.c_str();
        }
        Check(SBR_DrawRenderData(Rd, &View, &Opt, &T, &St), "SBR_DrawRenderData");
        J.Add("hits", St.Hits).Add("depth_min", St.DepthMin).Add("depth_mean", St.DepthMean)
            .Add("depth_max", St.DepthMax);
        if (const Ref* Rf = Bunny ? nullptr : FindRef(C.Name, D))
        {
            const bool HitsOk = std::fabs(double(St.Hits) - double(Rf->Hits)) <= 1e-4 * double(Rf->Hits);
            const double Tol = 1e-5 + 5e-7;
            const bool DepthOk = Close(St.DepthMin, Rf->DMin, Tol) && Close(St.DepthMean, Rf->DMean, Tol) &&
                                 Close(St.DepthMax, Rf->DMax, Tol);
            J.Add("ref_hits", Rf->Hits).Add("hits_ok", HitsOk).Add("ref_depth_mean", Rf->DMean)
                .Add("depth_ok", DepthOk);
        }
        if (T.PNGPath) J.Add("image", T.PNGPath);
    }
    J.Print();
}

// The W6 scene: the W2 shell at depth D (with full shading: position colours and radial normals)
// or the bunny; false (with a "skipped" line) when the bunny does not import.
bool MakeW6Scene(const Options& O, uint32_t D, bool Bunny, bool Full, SceneHolder& S)
{
    if (Bunny)
    {
        if (SBR_ImportGLBFile(O.Mesh.c_str(), D, nullptr, &S.S) != SBR_OK)
        {
            JsonLine().Add("workload", "W6_gpu_frame").Add("target", "W5_bunny").Add("skipped", true)
                .Add("reason", SBR_GetLastError()).Print();
            return false;
        }
        return true;
    }
    const sbr_sphere_params P = SphereParams(D);
    sbr_scene_desc Desc{};
    Desc.MaxDepth = D;
    Desc.Shape = SBR_SphereShellSampler(&P);
    if (Full)
    {
        Desc.Colour = sbr_data_sampler{PositionColour, nullptr};
        Desc.Normal = SBR_SphereNormalSampler(&P);
    }
    Check(SBR_CreateScene(&Desc, &S.S), "SBR_CreateScene");
    return true;
}

} // namespace

void RunW6(const Options& O)
{
    std::vector<std::pair<uint32_t, uint32_t>> Sizes;
    for (const std::string& Sz : Split(O.W6Sizes))
    {
        unsigned W = 0, H = 0;
        if (std::sscanf(Sz.c_str(), "%ux%u", &W, &H) != 2 || !W || !H) throw BenchError("bad --w6-sizes '" + O.W6Sizes + "'");
        Sizes.push_back({W, H});
    }
    const std::vector<std::string> W6Cams = Split(O.W6Cameras);
    for (const std::string& Name : W6Cams)
        if (Name != "far" && Name != "close") throw BenchError("bad --w6-cameras '" + O.W6Cameras + "'");
    // The W2 shell at each depth, then with full shading the W5 bunny at d = 10 (its own colours
    // and normals; the cameras are W4's, mapped from the unit cube onto the bunny's cube).
    std::vector<std::pair<uint32_t, bool>> Targets;
    for (uint32_t D : O.W6D) Targets.push_back({D, false});
    bool AnyFull = false;
    for (const std::string& Mode : Split(O.W6Shading)) AnyFull |= Mode == "full";
    if (AnyFull && !O.Mesh.empty()) Targets.push_back({10, true});
    for (const auto& Target : Targets)
    {
        const uint32_t D = Target.first;
        const bool Bunny = Target.second;
        for (const std::string& Mode : Split(O.W6Shading))
        {
            const bool Full = Mode == "full";
            if (!Full && Mode != "depth") throw BenchError("bad --w6-shading '" + O.W6Shading + "'");
            if (Bunny && !Full) continue;
            SceneHolder S;
            const auto TB = Clock::now();
            if (!MakeW6Scene(O, D, Bunny, Full, S)) continue;
            W6Target Tg{D, Bunny, Full, Mode, MsSince(TB), 0, {}, nullptr, {}};
            Check(SBR_GetSceneInfo(S.S, &Tg.SI), "SBR_GetSceneInfo");
            sbr_render_data_options RO{};
            RO.Context = SBR_GL_CONTEXT_HEADLESS;
            RO.NoBeam = O.W6NoBeam ? 1 : 0;
            RO.EglPlatform = O.W6Egl;
            const auto TU = Clock::now();
            sbr_result Res = SBR_CreateRenderData(S.S, &RO, &Tg.Rd);
            Tg.UploadMs = MsSince(TU);
            if (Res != SBR_OK)
            {
                JsonLine().Add("workload", "W6_gpu_frame").Add("d", D).Add("shading", Mode).Add("skipped", true)
                    .Add("reason", SBR_GetLastError()).Print();
                continue;
            }
            Check(SBR_GetRenderDataInfo(Tg.Rd, &Tg.Info), "SBR_GetRenderDataInfo");
            for (const auto& Sz : Sizes)
                for (const Camera& C : kCameras)
                {
                    if (std::find(W6Cams.begin(), W6Cams.end(), C.Name) == W6Cams.end()) continue;
                    RunW6View(O, Tg, Sz.first, Sz.second, C);
                }
            SBR_DestroyRenderData(Tg.Rd);
        }
    }
}

} // namespace bench
