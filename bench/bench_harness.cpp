// The shared harness of bench.h.
#include "bench.h"

#include <sys/resource.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <sstream>

namespace bench {

void Check(sbr_result R, const char* Call)
{
    if (R == SBR_OK) return;
    std::string M = SBR_GetLastError();
    if (M.empty()) M = SBR_ResultString(R);
    const std::string Prefix = std::string(Call) + ": "; // library messages often name Call already
    throw BenchError(M.compare(0, Prefix.size(), Prefix) == 0 ? M : Prefix + M);
}

double Median(std::vector<double> V)
{
    if (V.empty()) return 0;
    std::sort(V.begin(), V.end());
    size_t H = V.size() / 2;
    return V.size() % 2 ? V[H] : 0.5 * (V[H - 1] + V[H]);
}

std::vector<std::string> Split(const std::string& S)
{
    std::vector<std::string> Out;
    std::stringstream In(S);
    std::string Item;
    while (std::getline(In, Item, ','))
        if (!Item.empty()) Out.push_back(Item);
    return Out;
}

double CpuSeconds()
{
    struct rusage U;
    getrusage(RUSAGE_SELF, &U);
    return double(U.ru_utime.tv_sec + U.ru_stime.tv_sec) + 1e-6 * double(U.ru_utime.tv_usec + U.ru_stime.tv_usec);
}

uint64_t MemAvailable()
{
    std::ifstream In("/proc/meminfo");
    std::string Key;
    uint64_t V;
    std::string Unit;
    while (In >> Key >> V >> Unit)
        if (Key == "MemAvailable:") return V * 1024;
    return 0;
}

sbr_sphere_params SphereParams(uint32_t D)
{
    const double N = double(uint64_t(1) << D);
    sbr_sphere_params P{};
    P.Centre = sbr_dvec3{N / 2, N / 2, N / 2};
    P.Radius = 0.45 * N;
    return P;
}

double Build(Shape K, uint32_t D, uint32_t Threads, const sbr_sphere_params& P, SceneHolder& Out, bool Attrs)
{
    sbr_scene_desc Desc{};
    Desc.ScaleExponent = 0; // the unit cube, as the peer's world
    Desc.MaxDepth = D;
    Desc.Shape = K == Shape::Solid ? SBR_SolidSphereSampler(&P) : SBR_SphereShellSampler(&P);
    if (Attrs)
    {
        Desc.Colour = SBR_SphereColourSampler(&P);
        Desc.Normal = SBR_SphereNormalSampler(&P);
    }
    Desc.Threads = Threads;
    Out.Reset();
    sbr_svo* S = nullptr;
    const auto T0 = Clock::now();
    sbr_result R = SBR_CreateScene(&Desc, &S);
    const double Ms = MsSince(T0);
    Check(R, "SBR_CreateScene");
    Out.S = S;
    return Ms;
}

void AddStats(JsonLine& J, const sbr_svo* S, uint64_t Expected)
{
    sbr_scene_stats St{};
    Check(SBR_GetSceneStats(S, &St), "SBR_GetSceneStats");
    J.Add("active_voxels", St.Voxels)
        .Add("expected_voxels", Expected)
        .Add("count_ok", St.Voxels == Expected)
        .Add("count_diff", int64_t(St.Voxels) - int64_t(Expected))
        .Add("mem_bytes", St.TotalBytes)
        .Add("geometry_bytes", St.GeometryBytes)
        .Add("attribute_bytes", St.AttributeBytes)
        .Add("bytes_per_voxel", St.Voxels ? double(St.TotalBytes) / double(St.Voxels) : 0.0)
        .Add("nodes", St.Nodes)
        .Add("blocks", St.Blocks)
        .Add("far_ptrs", St.FarPtrs)
        .Add("leaves", St.Leaves);
}

uint64_t TotalBytes(const sbr_svo* S)
{
    sbr_scene_stats St{};
    Check(SBR_GetSceneStats(S, &St), "SBR_GetSceneStats");
    return St.TotalBytes;
}

uint64_t ActiveVoxels(const sbr_svo* S)
{
    sbr_scene_stats St{};
    Check(SBR_GetSceneStats(S, &St), "SBR_GetSceneStats");
    return St.Voxels;
}

const Camera kCameras[2] = {{"far", {1.6, 1.2, -0.9}}, {"close", {0.5, 0.62, -0.25}}};

const Ref kRefs[] = {
    {"far", 10, 71975, 1.461732, 1.589251, 1.866285},
    {"far", 12, 71659, 1.462813, 1.589343, 1.862818},
    {"close", 10, 587930, 0.3086027, 0.392695, 0.6209943},
    {"close", 12, 585178, 0.3093401, 0.3930193, 0.6173387},
};

const Ref* FindRef(const char* Cam, uint32_t D)
{
    for (const Ref& R : kRefs)
        if (D == R.D && std::strcmp(Cam, R.Camera) == 0) return &R;
    return nullptr;
}

bool Close(double A, double B, double Rel) { return std::fabs(A - B) <= Rel * std::max(std::fabs(A), std::fabs(B)); }

} // namespace bench
