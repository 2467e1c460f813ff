// W1 and W2 (the sphere builds, with their exact expected voxel counts) and W5 (the mesh import).
#include "bench.h"

#include <algorithm>

namespace bench {
namespace {

// floor(sqrt(X)) for X >= 0, exact for every 64-bit X used here.
int64_t ISqrt(int64_t X)
{
    if (X <= 0) return 0;
    int64_t R = int64_t(std::sqrt(double(X)));
    while (R > 0 && R * R > X) --R;
    while ((R + 1) * (R + 1) <= X) ++R;
    return R;
}

// W1, half-voxel units: u = 2i+1-N (odd, |u| <= N-1); occupied iff u^2+v^2+w^2 <= floor(81 N^2/100).
// Per column (u, v) the occupied w are the odd w with w^2 <= T - u^2 - v^2. By symmetry only
// u, v > 0 are visited (times 4).
uint64_t SolidExpected(uint32_t D)
{
    const int64_t N = int64_t(1) << D;
    const int64_t T = (81 * N * N) / 100;
    uint64_t Total = 0;
    for (int64_t U = 1; U <= N - 1; U += 2)
    {
        const int64_t RU = T - U * U;
        if (RU < 0) break;
        for (int64_t V = 1; V <= N - 1; V += 2)
        {
            const int64_t Rem = RU - V * V;
            if (Rem < 0) break;
            const int64_t S = std::min(ISqrt(Rem), N - 1);
            Total += 2 * uint64_t((S + 1) / 2); // odd w in [-S, S]
        }
    }
    return 4 * Total;
}

} // namespace

// W2, voxel units with integer box corners, centre c = N/2: with R2 = floor(81 N^2/400) the voxel
// is occupied iff minDist2(c, box) <= R2 < maxDist2(c, box corners). Along each axis, voxel
// c + m and voxel c - 1 - m (m >= 0) have min distance m and max distance m + 1, so per column
// (mx, my) the occupied mz form one interval [M0, M1] (times 2 for both caps), and only the
// quadrant mx, my >= 0 is visited (times 4).
uint64_t ShellExpected(uint32_t D)
{
    const int64_t N = int64_t(1) << D;
    if (N < 2) return 0;
    const int64_t R2 = (81 * N * N) / 400;
    const int64_t Half = N / 2;
    uint64_t Total = 0;
    for (int64_t X = 0; X < Half; ++X)
    {
        if (X * X > R2) break;
        for (int64_t Y = 0; Y < Half; ++Y)
        {
            const int64_t AMin = X * X + Y * Y;
            if (AMin > R2) break;
            const int64_t AMax = (X + 1) * (X + 1) + (Y + 1) * (Y + 1);
            const int64_t M1 = std::min(ISqrt(R2 - AMin), Half - 1); // AMin + m^2 <= R2
            const int64_t M0 = R2 - AMax < 0 ? 0 : ISqrt(R2 - AMax);  // AMax + (m+1)^2 > R2
            if (M1 >= M0) Total += 2 * uint64_t(M1 - M0 + 1);
        }
    }
    return 4 * Total;
}

// ---- W1 / W2 ------------------------------------------------------------------------------------
void RunBuildWorkload(const Options& O, Shape K)
{
    const bool Solid = K == Shape::Solid;
    const char* Name = Solid ? "W1_solid_sphere" : "W2_sphere_shell";
    const char* Method = Solid ? "SBR_CreateScene(SBR_SolidSphereSampler)" : "SBR_CreateScene(SBR_SphereShellSampler)";
    double LastMs = 0;      // previous depth's median, first thread count
    uint64_t LastMem = 0;   // previous depth's mem_bytes
    uint32_t LastD = 0;
    for (uint32_t D : Solid ? O.W1D : O.W2D)
    {
        const uint64_t N = uint64_t(1) << D;
        if (!Solid && LastMs > 0 && D == LastD + 1)
        {
            // The peer's rule: the time grows about 4x per depth.
            if (4.0 * LastMs * O.Reps > O.W2BudgetS * 1000.0)
            {
                JsonLine().Add("workload", Name).Add("d", D).Add("N", N).Add("skipped", true)
                    .Add("reason", "predicted build time over budget (--w2-budget-s)").Print();
                continue;
            }
            // Memory grows about 4x per depth, and the build's peak resident memory is about three
            // times the final scene.
            const uint64_t Avail = MemAvailable();
            if (Avail && LastMem * 4 * 3 > Avail)
            {
                JsonLine().Add("workload", Name).Add("d", D).Add("N", N).Add("skipped", true)
                    .Add("reason", "predicted memory over the available memory").Print();
                continue;
            }
        }
        const uint64_t Expected = Solid ? SolidExpected(D) : ShellExpected(D);
        const sbr_sphere_params P = SphereParams(D);
        for (size_t TI = 0; TI < O.Threads.size(); ++TI)
        {
            const uint32_t T = O.Threads[TI];
            std::vector<double> Ms;
            SceneHolder S;
            for (int R = 0; R < O.Reps; ++R)
            {
                S.Reset(); // destruction outside the timer
                Ms.push_back(Build(K, D, T, P, S));
            }
            const double Med = Median(Ms);
            if (TI == 0) LastMs = Med;
            JsonLine J;
            J.Add("workload", Name).Add("d", D).Add("N", N).Add("method", Method).Add("threads", T)
                .Add("reps", O.Reps).Add("build_ms", Med).Add("build_ms_all", Ms);
            AddStats(J, S.S, Expected);
            sbr_scene_stats St{};
            Check(SBR_GetSceneStats(S.S, &St), "SBR_GetSceneStats");
            LastMem = St.TotalBytes;
            if (!Solid) J.Add("ns_per_voxel", St.Voxels ? Med * 1e6 / double(St.Voxels) : 0.0);
            J.Print();
        }
        LastD = D;
    }
}

// ---- W5 -------------------------------------------------------------------------------------------
// bunny.glb over its bounding cube, colours and normals stored; the timer covers the whole
// SBR_ImportGLBFile call (file read, parse, voxelisation, SVO build).
void RunW5(const Options& O)
{
    const uint64_t Lo = 2480209, Hi = 4285197; // WORKLOADS.md's bracket at d = 10
    for (uint32_t D : O.W5D)
    {
        const uint64_t N = uint64_t(1) << D;
        for (uint32_t T : O.Threads)
        {
            std::vector<double> Ms, Cpu;
            SceneHolder S;
            sbr_import_stats IS{};
            for (int R = 0; R < O.Reps; ++R)
            {
                S.Reset();
                sbr_import_options Opt{};
                Opt.Threads = T;
                Opt.OutStats = &IS;
                const double C0 = CpuSeconds();
                auto T0 = Clock::now();
                Check(SBR_ImportGLBFile(O.Mesh.c_str(), D, &Opt, &S.S), "SBR_ImportGLBFile");
                Ms.push_back(MsSince(T0));
                Cpu.push_back(CpuSeconds() - C0);
            }
            sbr_scene_stats St{};
            Check(SBR_GetSceneStats(S.S, &St), "SBR_GetSceneStats");
            sbr_scene_info Info{};
            Check(SBR_GetSceneInfo(S.S, &Info), "SBR_GetSceneInfo");
            JsonLine J;
            J.Add("workload", "W5_mesh").Add("d", D).Add("N", N).Add("mesh", O.Mesh)
                .Add("method", "SBR_ImportGLBFile(exact triangle-box SAT, 32^3 bricks streamed into the bottom-up SVO build)")
                .Add("threads", T).Add("reps", O.Reps).Add("build_ms", Median(Ms)).Add("build_ms_all", Ms)
                .Add("build_ms_min", *std::min_element(Ms.begin(), Ms.end())).Add("cpu_s", Median(Cpu)).Add("cpu_s_all", Cpu)
                .Add("load_ms", IS.LoadMs).Add("voxelise_and_build_ms", IS.VoxeliseMs).Add("svo_build_ms", IS.BuildMs)
                .Add("triangles", IS.Triangles).Add("voxel_size", Info.VoxelSize)
                .Add("active_voxels", St.Voxels);
            if (D == 10) J.Add("expected_voxels_min", Lo).Add("expected_voxels_max", Hi).Add("count_ok", St.Voxels >= Lo && St.Voxels <= Hi);
            J.Add("mem_bytes", St.TotalBytes).Add("geometry_bytes", St.GeometryBytes)
                .Add("attribute_bytes", St.AttributeBytes)
                .Add("bytes_per_voxel", St.Voxels ? double(St.TotalBytes) / double(St.Voxels) : 0.0);
            J.Print();
        }
    }
}

} // namespace bench
