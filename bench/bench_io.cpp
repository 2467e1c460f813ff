// IO: saving and loading scene files.
#include "bench.h"

#include <unistd.h>

#include <algorithm>

namespace bench {
namespace {

// SBR_SaveScene (with and without fsync) and SBR_LoadScene of the file just written, so from the
// page cache (the first load warms it further and is not counted). Wall time plus the CPU time of
// the whole process (getrusage: the load checks the structure on several threads). The targets:
// load >= 1 GB/s from the page cache, file size <= in-memory size.
void RunIOScene(const Options& O, const sbr_svo* S, const char* Scene, uint32_t D)
{
    sbr_scene_stats St{};
    Check(SBR_GetSceneStats(S, &St), "SBR_GetSceneStats");
    const std::string Path = O.IODir + "/sabre_bench_io_" + std::to_string(::getpid()) + ".svo";
    std::vector<double> Save, SaveNoSync, Load, LoadCpu;
    sbr_save_options NoSync{};
    NoSync.NoSync = 1;
    for (int R = 0; R < O.Reps; ++R)
    {
        auto T0 = Clock::now();
        Check(SBR_SaveScene(S, Path.c_str(), nullptr), "SBR_SaveScene");
        Save.push_back(MsSince(T0));
        T0 = Clock::now();
        Check(SBR_SaveScene(S, Path.c_str(), &NoSync), "SBR_SaveScene");
        SaveNoSync.push_back(MsSince(T0));
    }
    sbr_scene_file_info FI{};
    Check(SBR_ReadSceneFileInfo(Path.c_str(), &FI), "SBR_ReadSceneFileInfo");
    sbr_scene_stats LSt{};
    for (int R = 0; R < O.Reps + 1; ++R)
    {
        SceneHolder L;
        const double C0 = CpuSeconds() * 1e3;
        auto T0 = Clock::now();
        Check(SBR_LoadScene(Path.c_str(), nullptr, &L.S), "SBR_LoadScene");
        const double Ms = MsSince(T0), Cpu = CpuSeconds() * 1e3 - C0;
        if (R) Load.push_back(Ms), LoadCpu.push_back(Cpu);
        Check(SBR_GetSceneStats(L.S, &LSt), "SBR_GetSceneStats");
    }
    ::unlink(Path.c_str());
    const double LoadMs = *std::min_element(Load.begin(), Load.end());
    JsonLine J;
    J.Add("workload", "io_scene_file").Add("scene", Scene).Add("d", D).Add("N", uint64_t(1) << D).Add("reps", O.Reps)
        .Add("active_voxels", St.Voxels).Add("nodes", St.Nodes).Add("blocks", St.Blocks).Add("mem_bytes", St.TotalBytes)
        .Add("file_bytes", FI.FileBytes).Add("file_le_mem", FI.FileBytes <= St.TotalBytes)
        .Add("save_ms", Median(Save)).Add("save_ms_all", Save).Add("save_nosync_ms", Median(SaveNoSync))
        .Add("save_nosync_ms_all", SaveNoSync).Add("load_ms", Median(Load)).Add("load_ms_min", LoadMs)
        .Add("load_ms_all", Load).Add("load_gb_per_s", double(FI.FileBytes) / (Median(Load) * 1e6))
        .Add("load_gb_per_s_best", double(FI.FileBytes) / (LoadMs * 1e6)).Add("load_cpu_ms", Median(LoadCpu))
        .Add("load_cpu_ms_all", LoadCpu).Add("voxels_ok", LSt.Voxels == St.Voxels && LSt.TotalBytes == St.TotalBytes);
    J.Print();
}

} // namespace

void RunIO(const Options& O)
{
    for (uint32_t D : O.IOD)
    {
        const sbr_sphere_params P = SphereParams(D);
        SceneHolder S;
        Build(Shape::Shell, D, 0, P, S);
        RunIOScene(O, S.S, "W2_sphere_shell", D);
    }
    if (O.IOMeshD)
    {
        SceneHolder S;
        Check(SBR_ImportGLBFile(O.Mesh.c_str(), O.IOMeshD, nullptr, &S.S), "SBR_ImportGLBFile");
        RunIOScene(O, S.S, "W5_mesh", O.IOMeshD);
    }
}

} // namespace bench
