// sabre_io_bench: scene file save and load times and sizes, one JSON object per line (the keys
// of sabre_bench). Workload: W2 sphere_shell of bench/WORKLOADS.md (geometry only) at the given
// depths (default 12), saved to DIR (default /tmp) and loaded back from the page cache.
//
//   sabre_io_bench [--d 12] [--reps 5] [--dir /tmp]
//
// save_ms: SBR_SaveScene with fsync of the file and folder; save_nosync_ms: without. load_ms:
// SBR_LoadScene of the file just written (in the page cache): read, checksums and validation.
#include <sabre/sabre.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <time.h>
#include <unistd.h>

namespace {

using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point T0) { return std::chrono::duration<double, std::milli>(Clock::now() - T0).count(); }
// CPU time of this thread (user + system), in ms: on a shared, overloaded machine the wall time
// mostly measures waiting for a core; save and load run on the calling thread only.
double CpuMs()
{
    timespec T;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &T);
    return T.tv_sec * 1e3 + T.tv_nsec / 1e6;
}

void Check(sbr_result R, const char* Call)
{
    if (R == SBR_OK) return;
    std::fprintf(stderr, "sabre_io_bench: %s: %s\n", Call, SBR_GetLastError());
    std::exit(1);
}

double Median(std::vector<double> V)
{
    std::sort(V.begin(), V.end());
    size_t H = V.size() / 2;
    return V.size() % 2 ? V[H] : 0.5 * (V[H - 1] + V[H]);
}

std::string List(const std::vector<double>& V)
{
    std::string S = "[";
    for (size_t I = 0; I < V.size(); ++I)
    {
        char B[32];
        std::snprintf(B, sizeof B, "%s%.4g", I ? "," : "", V[I]);
        S += B;
    }
    return S + "]";
}

} // namespace

int main(int Argc, char** Argv)
{
    std::vector<uint32_t> Depths = {12};
    int Reps = 5;
    std::string Dir = "/tmp";
    for (int A = 1; A < Argc; ++A)
    {
        std::string S = Argv[A];
        if (S == "--help" || S == "-h")
        {
            std::printf("usage: sabre_io_bench [--d 12[,11...]] [--reps 5] [--dir /tmp]\n");
            return 0;
        }
        if (A + 1 >= Argc)
        {
            std::fprintf(stderr, "sabre_io_bench: missing value after %s\n", S.c_str());
            return 2;
        }
        std::string V = Argv[++A];
        if (S == "--d")
        {
            Depths.clear();
            for (size_t P = 0; P < V.size();)
            {
                size_t C = V.find(',', P);
                Depths.push_back(uint32_t(std::atoi(V.substr(P, C - P).c_str())));
                P = C == std::string::npos ? V.size() : C + 1;
            }
        }
        else if (S == "--reps") Reps = std::max(1, std::atoi(V.c_str()));
        else if (S == "--dir") Dir = V;
        else
        {
            std::fprintf(stderr, "sabre_io_bench: unknown option %s\n", S.c_str());
            return 2;
        }
    }
    for (uint32_t D : Depths)
    {
        const double N = std::ldexp(1.0, int(D));
        sbr_sphere_params P{};
        P.Centre = {N / 2, N / 2, N / 2};
        P.Radius = 0.45 * N;
        sbr_scene_desc Desc{};
        Desc.MaxDepth = D;
        Desc.Shape = SBR_SphereShellSampler(&P);
        sbr_svo* S = nullptr;
        Check(SBR_CreateScene(&Desc, &S), "SBR_CreateScene");
        sbr_scene_stats St{};
        Check(SBR_GetSceneStats(S, &St), "SBR_GetSceneStats");
        const std::string Path = Dir + "/sabre_io_bench_" + std::to_string(::getpid()) + ".svo";
        std::vector<double> Save, SaveNoSync, Load, SaveCpu, LoadCpu;
        sbr_save_options NoSync{};
        NoSync.NoSync = 1;
        for (int R = 0; R < Reps; ++R)
        {
            auto T0 = Clock::now();
            Check(SBR_SaveScene(S, Path.c_str(), nullptr), "SBR_SaveScene");
            Save.push_back(MsSince(T0));
            T0 = Clock::now();
            double C0 = CpuMs();
            Check(SBR_SaveScene(S, Path.c_str(), &NoSync), "SBR_SaveScene");
            SaveCpu.push_back(CpuMs() - C0);
            SaveNoSync.push_back(MsSince(T0));
        }
        sbr_scene_file_info FI{};
        Check(SBR_ReadSceneFileInfo(Path.c_str(), &FI), "SBR_ReadSceneFileInfo");
        sbr_scene_stats LSt{};
        for (int R = 0; R < Reps + 1; ++R) // the first load warms the page cache further; not counted
        {
            sbr_svo* L = nullptr;
            auto T0 = Clock::now();
            double C0 = CpuMs();
            Check(SBR_LoadScene(Path.c_str(), nullptr, &L), "SBR_LoadScene");
            double Ms = MsSince(T0), Cpu = CpuMs() - C0;
            if (R) Load.push_back(Ms);
            if (R) LoadCpu.push_back(Cpu);
            Check(SBR_GetSceneStats(L, &LSt), "SBR_GetSceneStats");
            SBR_DestroyScene(L);
        }
        ::unlink(Path.c_str());
        const double LoadMs = Median(Load);
        std::printf("{\"workload\":\"io_scene_file\",\"scene\":\"W2_sphere_shell\",\"d\":%u,\"reps\":%d,"
                    "\"active_voxels\":%llu,\"nodes\":%llu,\"blocks\":%llu,\"mem_bytes\":%llu,\"file_bytes\":%llu,"
                    "\"file_le_mem\":%s,\"loaded_mem_bytes\":%llu,\"save_ms\":%.4g,\"save_ms_all\":%s,"
                    "\"save_nosync_ms\":%.4g,\"save_nosync_ms_all\":%s,\"load_ms\":%.4g,\"load_ms_all\":%s,"
                    "\"load_gb_per_s\":%.4g,\"save_nosync_cpu_ms\":%.4g,\"load_cpu_ms\":%.4g,\"load_cpu_ms_all\":%s,"
                    "\"load_gb_per_cpu_s\":%.4g,\"voxels_ok\":%s}\n",
                    D, Reps, (unsigned long long)St.Voxels, (unsigned long long)St.Nodes, (unsigned long long)St.Blocks,
                    (unsigned long long)St.TotalBytes, (unsigned long long)FI.FileBytes,
                    FI.FileBytes <= St.TotalBytes ? "true" : "false", (unsigned long long)LSt.TotalBytes, Median(Save),
                    List(Save).c_str(), Median(SaveNoSync), List(SaveNoSync).c_str(), LoadMs, List(Load).c_str(),
                    double(FI.FileBytes) / (LoadMs * 1e6), Median(SaveCpu), Median(LoadCpu), List(LoadCpu).c_str(),
                    double(FI.FileBytes) / (Median(LoadCpu) * 1e6), LSt.Voxels == St.Voxels ? "true" : "false");
        std::fflush(stdout);
        SBR_DestroyScene(S);
    }
    return 0;
}
