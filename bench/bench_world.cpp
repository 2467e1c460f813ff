// W8 (a streamed world generated on demand) and W8E (edits that survive eviction and reopening),
// as shared/bench/WORKLOADS.md defines them: run 1 streamed, run 2 settled at the origin and at
// 2^40, run 3 the edits; --w8-dump DIR writes every 50th frame of runs 1 and 2 for bench/w8_check.
#include "bench.h"

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <malloc.h>
#include <string>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>
#include <vector>

namespace bench {
namespace {

// The frame size (--w8-size; 640 x 360 by default), set once by RunW8 before any flight.
uint32_t kW = 640, kH = 360;
double kViewDistance = 8192; // --w8-view-distance, likewise
constexpr double kFovDeg = 60;

double ThreadMs()
{
    timespec T{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &T);
    return double(T.tv_sec) * 1e3 + double(T.tv_nsec) * 1e-6;
}

// The process's peak resident set so far (getrusage's ru_maxrss, KiB on Linux), bytes.
uint64_t PeakRssBytes()
{
    rusage U{};
    getrusage(RUSAGE_SELF, &U);
    return uint64_t(U.ru_maxrss) * 1024;
}

double Percentile(std::vector<double> V, double P)
{
    if (V.empty()) return 0;
    std::sort(V.begin(), V.end());
    size_t I = size_t(std::ceil(P * double(V.size()))) - (P > 0 ? 1 : 0);
    return V[std::min(I, V.size() - 1)];
}

sbr_world_camera FlightCamera(int64_t X0, int64_t Z0, int T)
{
    sbr_world_camera C{};
    C.Eye.Voxel = sbr_lvec3{X0 + 32 * int64_t(T), 200, Z0};
    C.Eye.Offset = sbr_dvec3{0, 0, 0.5};
    C.View.Width = kW;
    C.View.Height = kH;
    C.View.FovY = kFovDeg * 3.14159265358979323846 / 180;
    Check(SBR_LookAt(&C.View, sbr_dvec3{0, 0, 0}, sbr_dvec3{1, -0.35, 0.2}, sbr_dvec3{0, 1, 0}), "SBR_LookAt");
    return C;
}

sbr_world_desc W8Desc(const Options& O, int64_t X0, int64_t Z0)
{
    sbr_world_desc D{};
    D.TileLog2 = O.W8TileLog2;
    D.Generator = SBR_W8TerrainGenerator();
    D.Workers = 1;
    D.BudgetBytes = 536870912;
    D.ViewDistance = O.W8ViewDistance;
    D.Lod.LodPixels = 1;
    D.Camera = FlightCamera(X0, Z0, 0);
    return D;
}

sbr_render_options RenderOptions()
{
    sbr_render_options R{};
    R.Shading = SBR_SHADING_FULL;
    R.LodPixels = 1;
    R.Threads = 1;
    return R;
}

void Dump(const Options& O, const char* Run, int64_t X0, int T, const sbr_world_camera& C, const std::vector<float>& Depth)
{
    const std::string Base = O.W8Dump + "/" + Run + "_" + std::to_string(X0) + "_" + std::to_string(T);
    {
        std::ofstream F(Base + ".depth", std::ios::binary);
        F.write(reinterpret_cast<const char*>(Depth.data()), std::streamsize(Depth.size() * sizeof(float)));
        if (!F) throw BenchError("cannot write " + Base + ".depth");
    }
    char Buf[1024];
    std::snprintf(Buf, sizeof Buf,
                  "{\"run\":\"%s\",\"x0\":%lld,\"t\":%d,\"eye_voxel\":[%lld,%lld,%lld],\"eye_offset\":[%.17g,%.17g,%.17g],"
                  "\"dir\":[%.17g,%.17g,%.17g],\"up\":[0,1,0],\"fov_y_deg\":%g,\"width\":%u,\"height\":%u}\n",
                  Run, (long long)X0, T, (long long)C.Eye.Voxel.X, (long long)C.Eye.Voxel.Y, (long long)C.Eye.Voxel.Z,
                  C.Eye.Offset.X, C.Eye.Offset.Y, C.Eye.Offset.Z, C.View.Forward.X, C.View.Forward.Y, C.View.Forward.Z,
                  kFovDeg, kW, kH);
    std::ofstream F(Base + ".json");
    F << Buf;
    if (!F) throw BenchError("cannot write " + Base + ".json");
}

struct WorldHolder
{
    sbr_world* W = nullptr;
    ~WorldHolder() { SBR_DestroyWorld(W); }
};

// A frame's 8x8 blocks as hashes (to compare two flights' frames without keeping them).
std::vector<uint64_t> BlockHashes(const std::vector<uint8_t>& RGBA)
{
    const uint32_t BX = (kW + 7) / 8, BY = (kH + 7) / 8;
    std::vector<uint64_t> H(size_t(BX) * BY, 1469598103934665603ull);
    for (uint32_t Y = 0; Y < kH; ++Y)
        for (uint32_t X = 0; X < kW; ++X)
        {
            uint32_t P;
            std::memcpy(&P, &RGBA[(size_t(Y) * kW + X) * 4], 4);
            uint64_t& B = H[size_t(Y / 8) * BX + X / 8];
            B = (B ^ P) * 1099511628211ull;
        }
    return H;
}

struct FlightResult
{
    std::vector<double> FrameMs, UpdateMs;
    sbr_world_stats Stats{};
    std::vector<std::vector<uint64_t>> Hashes;
    uint64_t Checksum = 0;
    // --gpu: bytes uploaded per frame, the most GPU bytes held, and the least fraction of pixels
    // equal to the CPU frame of the same resident set (-1: not compared).
    std::vector<double> UploadBytes;
    uint64_t GpuBytesMax = 0, PoolUsedMax = 0;
    double PixelsEqualCpu = -1;
};

void Report(const char* Run, int64_t X0, const FlightResult& F, double GenMs256, const char* Extra = nullptr,
            int64_t FramesEqual = -1, uint64_t Checksum = 0, uint64_t Expected = 0)
{
    JsonLine J;
    J.Add("workload", "W8").Add("run", Run).Add("x0", X0).Add("frames", uint64_t(F.FrameMs.size()))
        .Add("frame_ms_p50", Percentile(F.FrameMs, 0.5)).Add("frame_ms_p99", Percentile(F.FrameMs, 0.99))
        .Add("frame_ms_max", Percentile(F.FrameMs, 1.0)).Add("update_ms_p99", Percentile(F.UpdateMs, 0.99))
        .Add("resident_bytes_max", F.Stats.ResidentBytesMax).Add("budget_bytes", F.Stats.BudgetBytes)
        .Add("upload_bytes_p99", uint64_t(Percentile(F.UploadBytes, 0.99))).Add("tiles_generated", F.Stats.TilesGenerated)
        .Add("tiles_evicted", F.Stats.TilesEvicted).Add("voxels_generated", F.Stats.VoxelsGenerated)
        .Add("gen_ms_256sq", GenMs256).Add("tile_log2", F.Stats.TileLog2)
        .Add("full_detail_distance", F.Stats.FullDetailDistance).Add("coarsest_level", F.Stats.CoarsestLevel)
        .Add("build_retries", F.Stats.BuildRetries).Add("peak_rss_bytes", PeakRssBytes())
        .Add("width", uint64_t(kW)).Add("height", uint64_t(kH)).Add("view_distance", kViewDistance);
    if (FramesEqual >= 0) J.Add("frames_equal", FramesEqual);
    if (F.PixelsEqualCpu >= 0) J.Add("renderer", "gpu").Add("gpu_bytes_max", F.GpuBytesMax).Add("pool_used_bytes_max", F.PoolUsedMax).Add("pixels_equal_cpu", F.PixelsEqualCpu);
    if (Checksum) J.Add("terrain_checksum", Checksum).Add("terrain_checksum_formula", Expected).Add("checksum_ok", Checksum == Expected);
    if (Extra) J.Add("note", Extra);
    J.Print();
}

// A settled frame's block hashes, DIR/<x0>_<t>.hash (little-endian uint64s), for a flight
// compared with another process's.
void WriteHashes(const Options& O, int64_t X0, int T, const std::vector<uint64_t>& H)
{
    const std::string Path = O.W8Hashes + "/" + std::to_string(X0) + "_" + std::to_string(T) + ".hash";
    std::ofstream F(Path, std::ios::binary);
    F.write(reinterpret_cast<const char*>(H.data()), std::streamsize(H.size() * sizeof(uint64_t)));
    if (!F) throw BenchError("cannot write " + Path);
}

bool ReadHashes(const Options& O, int64_t X0, int T, std::vector<uint64_t>& H)
{
    std::ifstream F(O.W8Hashes + "/" + std::to_string(X0) + "_" + std::to_string(T) + ".hash", std::ios::binary);
    if (!F) return false;
    const uint32_t BX = (kW + 7) / 8, BY = (kH + 7) / 8;
    H.assign(size_t(BX) * BY, 0);
    F.read(reinterpret_cast<char*>(H.data()), std::streamsize(H.size() * sizeof(uint64_t)));
    return bool(F);
}

// Frames of the 2^40 flight whose pixels match the origin flight's in at least 99.9% (a
// differing 8x8 block counts all its pixels as different).
int64_t FramesEqual(const std::vector<std::vector<uint64_t>>& A, const std::vector<std::vector<uint64_t>>& B)
{
    int64_t Equal = 0;
    const size_t Pixels = size_t(kW) * kH;
    for (size_t T = 0; T < A.size() && T < B.size(); ++T)
    {
        size_t Diff = 0;
        for (size_t K = 0; K < A[T].size() && K < B[T].size(); ++K) Diff += A[T][K] != B[T][K] ? 64 : 0;
        if (double(Diff) <= 0.001 * double(Pixels)) ++Equal;
    }
    return Equal;
}

struct GpuHolder
{
    sbr_world_render_data* D = nullptr;
    ~GpuHolder() { SBR_DestroyWorldRenderData(D); }
};

// The fraction of pixels of two RGBA frames that are equal.
double EqualPixels(const std::vector<uint8_t>& A, const std::vector<uint8_t>& B)
{
    size_t Eq = 0;
    for (size_t I = 0; I < size_t(kW) * kH; ++I) Eq += std::memcmp(&A[4 * I], &B[4 * I], 4) == 0 ? 1 : 0;
    return double(Eq) / double(size_t(kW) * kH);
}

// With --gpu: the GPU copy of W brought up to date (no budget) and drawn at C, against the CPU
// frame of the same resident set: the fraction of equal pixels.
double GpuAgainstCpu(sbr_world* W, sbr_world_render_data* D, const sbr_world_camera& C)
{
    const sbr_render_options R = RenderOptions();
    std::vector<uint8_t> RGBA(size_t(kW) * kH * 4), Ref(RGBA.size());
    sbr_gpu_target Target{};
    Target.RGBA = RGBA.data();
    Check(SBR_UpdateWorldRenderData(D, W, SBR_WORLD_GPU_UPLOAD_ALL, nullptr), "SBR_UpdateWorldRenderData");
    Check(SBR_DrawWorld(D, W, &C, &R, &Target, nullptr), "SBR_DrawWorld");
    sbr_render_options RefOpt = R;
    RefOpt.Threads = 0;
    Check(SBR_RenderWorldCPU(W, &C, &RefOpt, Ref.data(), nullptr, nullptr), "SBR_RenderWorldCPU");
    return EqualPixels(RGBA, Ref);
}

sbr_world_render_data* MakeGpuCopy(const Options& O, sbr_world* W)
{
    sbr_world_render_options GO{};
    GO.Render.Context = SBR_GL_CONTEXT_HEADLESS;
    GO.Render.EglPlatform = O.W6Egl;
    sbr_world_render_data* D = nullptr;
    Check(SBR_CreateWorldRenderData(W, &GO, &D), "SBR_CreateWorldRenderData");
    return D;
}

// Flies the W8 path; Settle: the world finishes the camera's work before each frame. With --gpu
// the frames are SBR_DrawWorld's (its uploads, within the 8 MiB and time budget, count in the
// update time);
// every 50th frame the GPU copy is then brought up to date and drawn again, untimed, against the
// CPU frame of the same resident set.
FlightResult Fly(const Options& O, sbr_world* W, const char* Run, int64_t X0, bool Settle, bool KeepHashes, double Gen)
{
    FlightResult F;
    std::vector<uint8_t> RGBA(size_t(kW) * kH * 4), Ref;
    std::vector<float> Depth(size_t(kW) * kH);
    const sbr_render_options R = RenderOptions();
    GpuHolder G;
    if (O.W8Gpu)
    {
        G.D = MakeGpuCopy(O, W);
        F.PixelsEqualCpu = 1;
    }
    sbr_gpu_target Target{};
    Target.RGBA = RGBA.data();
    Target.Depth = Depth.data();
    for (int T = 0; T < O.W8Frames; ++T)
    {
        const sbr_world_camera C = FlightCamera(X0, X0, T);
        if (Settle) Check(SBR_SettleWorld(W, &C), "SBR_SettleWorld");
        // A settled frame is one with all the camera's work done: the GPU copy's uploads too
        // (untimed, as the settle is), so that the frame does not depend on the time budget.
        if (Settle && G.D) Check(SBR_UpdateWorldRenderData(G.D, W, SBR_WORLD_GPU_UPLOAD_ALL, nullptr), "SBR_UpdateWorldRenderData");
        const auto T0 = Clock::now();
        const double C0 = ThreadMs();
        if (!Settle) Check(SBR_UpdateWorld(W, &C), "SBR_UpdateWorld");
        double Upd = ThreadMs() - C0;
        if (G.D)
        {
            sbr_world_frame_stats St{};
            Check(SBR_DrawWorld(G.D, W, &C, &R, &Target, &St), "SBR_DrawWorld");
            Upd += St.Gpu.UpdateMs;
            F.UploadBytes.push_back(double(St.Gpu.BytesUploaded));
            F.GpuBytesMax = std::max(F.GpuBytesMax, St.Gpu.GpuBytes);
            F.PoolUsedMax = std::max(F.PoolUsedMax, St.Gpu.PoolUsedBytes);
        }
        else Check(SBR_RenderWorldCPU(W, &C, &R, RGBA.data(), Depth.data(), nullptr), "SBR_RenderWorldCPU");
        F.FrameMs.push_back(MsSince(T0));
        F.UpdateMs.push_back(Upd);
        if (G.D && T % 50 == 0)
        {
            Check(SBR_UpdateWorldRenderData(G.D, W, SBR_WORLD_GPU_UPLOAD_ALL, nullptr), "SBR_UpdateWorldRenderData");
            Check(SBR_DrawWorld(G.D, W, &C, &R, &Target, nullptr), "SBR_DrawWorld");
            Ref.resize(RGBA.size());
            // Untimed: every hardware thread (the image does not depend on the thread count).
            sbr_render_options RefOpt = R;
            RefOpt.Threads = 0;
            Check(SBR_RenderWorldCPU(W, &C, &RefOpt, Ref.data(), nullptr, nullptr), "SBR_RenderWorldCPU");
            F.PixelsEqualCpu = std::min(F.PixelsEqualCpu, EqualPixels(RGBA, Ref));
        }
        if (KeepHashes)
        {
            F.Hashes.push_back(BlockHashes(RGBA));
            if (!O.W8Hashes.empty()) WriteHashes(O, X0, T, F.Hashes.back());
        }
        if (!O.W8Dump.empty() && T % 50 == 0) Dump(O, Run, X0, T, C, Depth);
        if ((T + 1) % 100 == 0 && T + 1 < O.W8Frames)
        {
            // A line so far, for flights that may not finish.
            Check(SBR_GetWorldStats(W, &F.Stats), "SBR_GetWorldStats");
            Report(Run, X0, F, Gen, "partial");
        }
    }
    Check(SBR_GetWorldStats(W, &F.Stats), "SBR_GetWorldStats");
    return F;
}

// The mean worker time per 256 x 256 columns at full resolution, from a world of 256-voxel tiles
// kept at full detail.
double GenMs256(const Options& O)
{
    sbr_world_desc D = W8Desc(O, 0, 0);
    D.TileLog2 = 8;
    D.ViewDistance = 600;
    D.Lod.FullDetailDistance = 1e6;
    D.Lod.CoarsestLevel = 0; // automatic: level 0, since level 0 reaches past the view distance
    WorldHolder H;
    Check(SBR_CreateWorld(&D, &H.W), "SBR_CreateWorld");
    Check(SBR_SettleWorld(H.W, &D.Camera), "SBR_SettleWorld");
    sbr_world_stats St{};
    Check(SBR_GetWorldStats(H.W, &St), "SBR_GetWorldStats");
    return St.TilesGenerated ? St.GenerateMsTotal / double(St.TilesGenerated) : 0;
}

// Occupied voxels of x, z in [0, 4096), y in [0, 256): the world's full-resolution tiles (each
// brought there by a query), and the formula's count.
void Checksum(sbr_world* W, uint32_t T, uint64_t& World, uint64_t& Formula)
{
    const int64_t Side = int64_t(1) << T;
    World = 0;
    for (int64_t TZ = 0; TZ * Side < 4096; ++TZ)
        for (int64_t TX = 0; TX * Side < 4096; ++TX)
        {
            sbr_voxel_info V{};
            Check(SBR_WorldQueryVoxel(W, sbr_lvec3{TX * Side, 0, TZ * Side}, &V), "SBR_WorldQueryVoxel");
            size_t N = 0;
            Check(SBR_GetWorldTiles(W, nullptr, 0, &N), "SBR_GetWorldTiles");
            std::vector<sbr_world_tile> Tiles(N);
            Check(SBR_GetWorldTiles(W, Tiles.data(), N, &N), "SBR_GetWorldTiles");
            for (const sbr_world_tile& Ti : Tiles)
                if (Ti.Tile.X == TX && Ti.Tile.Z == TZ && Ti.Tile.Y == 0 && Ti.Level == 0)
                {
                    sbr_scene_stats S{};
                    Check(SBR_GetSceneStats(Ti.Scene, &S), "SBR_GetSceneStats");
                    World += S.Voxels;
                }
        }
    Formula = 0;
    const double Tau = 6.283185307179586476925286766559;
    for (int64_t Z = 0; Z < 4096; ++Z)
        for (int64_t X = 0; X < 4096; ++X)
        {
            const double P = double(X), Q = double(Z);
            const int64_t H = int64_t(std::floor(96.0 + 40.0 * std::sin(Tau * P / 4096.0) * std::cos(Tau * Q / 2048.0) +
                                                 16.0 * std::sin(Tau * (P + Q) / 512.0) +
                                                 6.0 * std::sin(Tau * P / 64.0) * std::sin(Tau * Q / 128.0)));
            Formula += uint64_t(std::min<int64_t>(std::max<int64_t>(H, 0), 256));
        }
}

// W8E's edits: a removed sphere (radius 12) where the centre pixel's ray meets the ground, and a
// red sphere (radius 6) 40 voxels above it.
struct SphereEdit
{
    double C[3];
    double R;
    bool Add;
};

// What the edits leave at voxel (X, Y, Z): the formula's ground, then every edit in order.
bool Expected(const std::vector<SphereEdit>& E, int64_t X, int64_t Y, int64_t Z, uint32_t& Colour)
{
    const double Tau = 6.283185307179586476925286766559;
    const double P = double(((X % 65536) + 65536) % 65536), Q = double(((Z % 65536) + 65536) % 65536);
    const int64_t H = int64_t(std::floor(96.0 + 40.0 * std::sin(Tau * P / 4096.0) * std::cos(Tau * Q / 2048.0) +
                                         16.0 * std::sin(Tau * (P + Q) / 512.0) +
                                         6.0 * std::sin(Tau * P / 64.0) * std::sin(Tau * Q / 128.0)));
    bool Occ = Y >= 0 && Y < H;
    Colour = Y < 70 ? SBR_PackColour(sbrv3{0.76f, 0.70f, 0.50f})
                    : Y < 120 ? SBR_PackColour(sbrv3{0.30f, 0.55f, 0.25f}) : SBR_PackColour(sbrv3{0.50f, 0.48f, 0.45f});
    for (const SphereEdit& S : E)
    {
        const double DX = double(X) + 0.5 - S.C[0], DY = double(Y) + 0.5 - S.C[1], DZ = double(Z) + 0.5 - S.C[2];
        if (DX * DX + DY * DY + DZ * DZ > S.R * S.R) continue;
        Occ = S.Add;
        if (S.Add) Colour = SBR_PackColour(sbrv3{1, 0, 0});
    }
    return Occ;
}

// Edits (pairs of spheres) whose bounding boxes hold exactly what the edits should have left.
uint64_t IntactEdits(sbr_world* W, const std::vector<SphereEdit>& E)
{
    uint64_t Intact = 0;
    for (size_t I = 0; I + 1 < E.size(); I += 2)
    {
        bool Ok = true;
        for (size_t K = I; K < I + 2 && Ok; ++K)
        {
            const SphereEdit& S = E[K];
            std::vector<sbr_lvec3> V;
            for (int64_t Z = int64_t(std::floor(S.C[2] - S.R)) - 1; Z <= int64_t(std::ceil(S.C[2] + S.R)); ++Z)
                for (int64_t Y = int64_t(std::floor(S.C[1] - S.R)) - 1; Y <= int64_t(std::ceil(S.C[1] + S.R)); ++Y)
                    for (int64_t X = int64_t(std::floor(S.C[0] - S.R)) - 1; X <= int64_t(std::ceil(S.C[0] + S.R)); ++X)
                        if (Y >= 0 && Y < 512) V.push_back(sbr_lvec3{X, Y, Z});
            std::vector<uint8_t> Occ(V.size());
            std::vector<uint32_t> Col(V.size());
            sbr_voxel_query_arrays Q{};
            Q.Occupied = Occ.data();
            Q.Colours = Col.data();
            Check(SBR_WorldQueryVoxels(W, V.data(), V.size(), &Q, nullptr, nullptr), "SBR_WorldQueryVoxels");
            for (size_t J = 0; J < V.size() && Ok; ++J)
            {
                uint32_t C = 0;
                const bool X = Expected(E, V[J].X, V[J].Y, V[J].Z, C);
                Ok = bool(Occ[J]) == X && (!X || Col[J] == C);
            }
        }
        Intact += Ok ? 1 : 0;
    }
    return Intact;
}

// W8E; with --gpu a GPU copy follows the world through the flight, its edits and evictions (every
// update, drawn every 50th frame), and after the settle back at the start (and in the reopened
// world, a fresh copy) the GPU frame is compared with the CPU frame of the same resident set.
void RunW8E(const Options& O)
{
    const std::string Store = O.W8Store.empty() ? "/tmp/sabre_w8e_store_" + std::to_string(getpid()) : O.W8Store;
    const std::string Clear = "rm -rf '" + Store + "'";
    if (std::system(Clear.c_str()) != 0) throw BenchError("cannot clear " + Store);
    sbr_world_desc D = W8Desc(O, 0, 0);
    D.StoreFolder = Store.c_str();
    D.CreateStore = 1;
    std::vector<SphereEdit> E;
    uint64_t AfterEviction = 0, AfterReopen = 0, StoreBytes = 0, ResidentMax = 0;
    double GpuAfterEviction = -1, GpuAfterReopen = -1;
    std::vector<uint8_t> RGBA(size_t(kW) * kH * 4);
    sbr_gpu_target Target{};
    Target.RGBA = RGBA.data();
    const sbr_render_options R = RenderOptions();
    {
        WorldHolder H;
        Check(SBR_CreateWorld(&D, &H.W), "SBR_CreateWorld");
        GpuHolder G;
        if (O.W8Gpu) G.D = MakeGpuCopy(O, H.W);
        for (int T = 0; T < O.W8Frames; ++T)
        {
            const sbr_world_camera C = FlightCamera(0, 0, T);
            Check(SBR_UpdateWorld(H.W, &C), "SBR_UpdateWorld");
            if (G.D && T % 50 == 0) Check(SBR_DrawWorld(G.D, H.W, &C, &R, &Target, nullptr), "SBR_DrawWorld");
            else if (G.D) Check(SBR_UpdateWorldRenderData(G.D, H.W, 0, nullptr), "SBR_UpdateWorldRenderData");
            if (T == 0 || T % 100 != 0 || T > 1100) continue;
            sbr_world_ray R{};
            R.Origin = C.Eye;
            R.Dir = C.View.Forward;
            sbr_world_hit Hit{};
            Check(SBR_WorldCastRay(H.W, &R, &Hit), "SBR_WorldCastRay");
            if (!Hit.Hit) continue;
            const double P[3] = {double(Hit.Voxel.X) + 0.5, double(Hit.Voxel.Y) + 0.5, double(Hit.Voxel.Z) + 0.5};
            for (int K = 0; K < 2; ++K)
            {
                sbr_world_brush B{};
                B.Anchor = Hit.Voxel;
                B.Brush.Shape = SBR_BRUSH_SPHERE;
                B.Brush.Op = K ? SBR_BRUSH_ADD : SBR_BRUSH_REMOVE;
                B.Brush.Centre = sbr_dvec3{0.5, K ? 40.5 : 0.5, 0.5};
                B.Brush.Radius = K ? 6 : 12;
                B.Brush.Colour = SBR_PackColour(sbrv3{1, 0, 0});
                Check(SBR_WorldApplyBrush(H.W, &B, nullptr), "SBR_WorldApplyBrush");
                E.push_back(SphereEdit{{P[0], P[1] + (K ? 40 : 0), P[2]}, B.Brush.Radius, K != 0});
            }
        }
        const sbr_world_camera Back = FlightCamera(0, 0, 0);
        Check(SBR_SettleWorld(H.W, &Back), "SBR_SettleWorld");
        AfterEviction = IntactEdits(H.W, E);
        if (G.D) GpuAfterEviction = GpuAgainstCpu(H.W, G.D, Back);
        sbr_world_stats St{};
        Check(SBR_GetWorldStats(H.W, &St), "SBR_GetWorldStats");
        ResidentMax = St.ResidentBytesMax;
    }
    {
        D.CreateStore = 0;
        WorldHolder H;
        Check(SBR_CreateWorld(&D, &H.W), "SBR_CreateWorld (reopen)");
        AfterReopen = IntactEdits(H.W, E);
        if (O.W8Gpu)
        {
            GpuHolder G;
            G.D = MakeGpuCopy(O, H.W);
            GpuAfterReopen = GpuAgainstCpu(H.W, G.D, FlightCamera(0, 0, 0));
        }
        sbr_world_stats St{};
        Check(SBR_GetWorldStats(H.W, &St), "SBR_GetWorldStats");
        StoreBytes = St.StoreBytes;
        ResidentMax = std::max(ResidentMax, St.ResidentBytesMax);
    }
    JsonLine J;
    J.Add("workload", "W8E").Add("run", "edits").Add("x0", int64_t(0)).Add("frames", int64_t(O.W8Frames))
        .Add("edits", uint64_t(E.size() / 2)).Add("edits_intact_after_eviction", AfterEviction)
        .Add("edits_intact_after_reopen", AfterReopen).Add("store_bytes", StoreBytes)
        .Add("resident_bytes_max", ResidentMax).Add("peak_rss_bytes", PeakRssBytes());
    if (O.W8Gpu)
        J.Add("renderer", "gpu").Add("pixels_equal_cpu_after_eviction", GpuAfterEviction)
            .Add("pixels_equal_cpu_after_reopen", GpuAfterReopen);
    J.Print();
    if (O.W8Store.empty() && std::system(Clear.c_str()) != 0) throw BenchError("cannot remove " + Store);
}

} // namespace

void RunW8(const Options& O)
{
    // glibc gives each thread that allocates its own arena; a world's worker allocates the tiles
    // that the main thread later frees, which fragments the arenas until the process holds far
    // more than the world does. One arena keeps the process's resident set near the budget.
    mallopt(M_ARENA_MAX, 1);
    kW = O.W8Width;
    kH = O.W8Height;
    kViewDistance = O.W8ViewDistance;
    if (!O.W8Dump.empty()) mkdir(O.W8Dump.c_str(), 0755);
    if (!O.W8Hashes.empty()) mkdir(O.W8Hashes.c_str(), 0755);
    auto Has = [&](char C) { return O.W8Runs.find(C) != std::string::npos; };
    const int64_t Far = int64_t(1) << 40;
    // 'c': only compare two settled flights flown by other processes (--w8-hashes).
    if (Has('c'))
    {
        std::vector<std::vector<uint64_t>> A, B;
        std::vector<uint64_t> HA, HB;
        for (int T = 0; T < O.W8Frames && ReadHashes(O, 0, T, HA) && ReadHashes(O, Far, T, HB); ++T)
        {
            A.push_back(HA);
            B.push_back(HB);
        }
        JsonLine().Add("workload", "W8").Add("run", "settled_compare").Add("x0", Far).Add("frames", uint64_t(A.size()))
            .Add("frames_equal", FramesEqual(A, B)).Print();
        return;
    }
    const double Gen = GenMs256(O);
    // 'g': the generation time alone.
    if (Has('g')) JsonLine().Add("workload", "W8").Add("run", "generation").Add("gen_ms_256sq", Gen).Print();
    // Run 1: streamed.
    if (Has('1'))
    {
        sbr_world_desc D = W8Desc(O, 0, 0);
        WorldHolder H;
        Check(SBR_CreateWorld(&D, &H.W), "SBR_CreateWorld");
        FlightResult F = Fly(O, H.W, "streamed", 0, false, false, Gen);
        Report("streamed", 0, F, Gen);
    }
    // Run 2: settled at the origin ('2' or 'o') and at 2^40 ('2' or 'f'); frames compared block
    // by block, here or (each pass in its own process, --w8-hashes) by a later 'c'.
    std::vector<std::vector<uint64_t>> Origin;
    for (int Pass = 0; Pass < 2; ++Pass)
    {
        if (!Has('2') && !Has(Pass ? 'f' : 'o')) continue;
        const int64_t X0 = Pass ? Far : 0;
        sbr_world_desc D = W8Desc(O, X0, X0);
        WorldHolder H;
        Check(SBR_CreateWorld(&D, &H.W), "SBR_CreateWorld");
        FlightResult F = Fly(O, H.W, "settled", X0, true, true, Gen);
        if (Pass == 0)
        {
            Origin = std::move(F.Hashes);
            uint64_t World = 0, Formula = 0;
            if (O.W8Checksum) Checksum(H.W, D.TileLog2 ? D.TileLog2 : 9, World, Formula);
            Report("settled", X0, F, Gen, nullptr, -1, World, Formula);
        }
        else Report("settled", X0, F, Gen, nullptr, Origin.empty() ? -1 : FramesEqual(F.Hashes, Origin));
    }
    if (Has('3')) RunW8E(O);
}

} // namespace bench
