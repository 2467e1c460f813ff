// sabre_bench: the fixed benchmark workloads of bench/WORKLOADS.md (shared/bench/WORKLOADS.md),
// run with Sabre through its public C API only. Prints one JSON object per line on stdout, with
// the same keys as the OpenVDB peer (shared/peers/openvdb/vdb_bench), so that the two can be
// compared line by line (scripts/bench_compare.sh, scripts/bench_tables.py).
//
//   sabre_bench                         every implemented workload (W1..W7, IO), medians of 3
//   sabre_bench --only W1,W4 --d 10,12 --reps 5 --threads 1,2
//
// Timings use std::chrono::steady_clock and cover the measured call only: SBR_CreateScene for
// W1/W2, SBR_RenderImageCPU for W4. Scene destruction and statistics are outside the timer. W6
// reports the GPU timer queries of SBR_DrawRenderData (medians over the timed frames).
// Expected voxel counts are computed here, independently of the library, with the exact integer
// forms of WORKLOADS.md (a closed form per column, never a loop over voxels).

#include "bench.h"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

using namespace bench;

namespace {

// "10,12" or "8:12" (inclusive range) or a mix: "8:10,12".
std::vector<uint32_t> ParseUInts(const std::string& S, const char* Opt)
{
    std::vector<uint32_t> Out;
    for (const std::string& Item : Split(S))
    {
        char* End = nullptr;
        unsigned long Lo = std::strtoul(Item.c_str(), &End, 10), Hi = Lo;
        if (End && *End == ':') Hi = std::strtoul(End + 1, &End, 10);
        if (!End || *End || End == Item.c_str() || Hi < Lo || Hi > 1000)
            throw BenchError(std::string("bad value for ") + Opt + ": '" + S + "'");
        for (unsigned long V = Lo; V <= Hi; ++V) Out.push_back(uint32_t(V));
    }
    if (Out.empty()) throw BenchError(std::string("empty value for ") + Opt);
    return Out;
}

void Usage(FILE* F)
{
    std::fprintf(F,
                 "usage: sabre_bench [--only W1,W2,W4] [--d 8:12 | --d 10,12] [--reps N] [--threads 1,2]\n"
                 "                   [--w1-d LIST] [--w2-d LIST] [--w4-d LIST] [--w2-budget-s S]\n"
                 "                   [--mesh PATH] [--out DIR] [--w6-d LIST] [--w6-warmup N] [--w6-frames N]\n"
                 "                   [--w6-budget-s S] [--w6-shading depth,full] [--w6-sizes 1280x720,1920x1080]\n"
                 "                   [--w6-cameras far,close]\n"
                 "                   [--io-d LIST] [--io-mesh-d D] [--io-dir DIR]\n"
                 "                   [--w6-nobeam] [--w6-egl auto|surfaceless|device]\n"
                 "                   [--w8-dump DIR] [--w8-frames N] [--w8-tile-log2 T] [--w8-no-checksum] [--w8-store DIR]\n"
                 "                   [--w8-size WxH] [--w8-view-distance V] [--gpu]\n"
                 "Runs the workloads of bench/WORKLOADS.md and prints one JSON object per line.\n"
                 "  --only       workloads to run (W1..W9, W3B, W3BL, IO, REGION; default: all; unimplemented ones print \"skipped\")\n"
                 "  --d          depths for every workload (default W1 8:12, W2 8:13, W4 10,12)\n"
                 "  --reps       repetitions per configuration; the median is reported, plus *_all (3)\n"
                 "  --threads    CPU thread counts (1,2)\n"
                 "  --w2-budget-s  skip a W2 depth when 4 x (previous d's 1-thread median) x reps exceeds it (60)\n"
                 "  --mesh       the W5 mesh (default ../shared/data/meshes/bunny.glb; W5 depths 10,11)\n"
                 "  --out        write the W4 depth images (PNG) of the first thread count there\n"

                 "  --io-d       IO (scene files): W2 depths saved and loaded (12); --io-mesh-d: the mesh at this\n"
                 "               depth too (11 = 2048^3; 0: none); --io-dir: the folder for the files (/tmp)\n"
                 "  --w6-*       W6 (GPU frames): depths (10,12), warm-up (10) and timed (30) frames, a per-line\n"
                 "               budget that cuts the frame counts (120 s), shading modes, image sizes and cameras;\n"
                 "               --w6-nobeam traces every ray from the eye (no beam pre-pass); --w6-egl picks the\n"
                 "               headless EGL platform (auto: surfaceless, then device; device: a GPU's EGL device)\n"
                 "  --w8-*       W8 (streamed world): dump every 50th frame of runs 1 and 2 to DIR (for w8_check),\n"
                 "               frames per flight (1200), the tile size, no terrain checksum, W8E's store folder,\n"
                 "               the runs (--w8-runs 123: 1 streamed, 2 settled at 0 and 2^40, or o and f for one of\n"
                 "               them, 3 W8E; c compares the settled flights' --w8-hashes DIR of other processes),\n"
                 "               the frame size (640x360) and the view distance in voxels (8192)\n"
                 "  --gpu        W8: frames drawn by the GPU world renderer (SBR_DrawWorld, the 8 MiB upload budget),\n"
                 "               compared with SBR_RenderWorldCPU of the same resident set every 50th frame;\n"
                 "               --w6-egl picks its EGL platform too\n");
}

Options ParseArgs(int Argc, char** Argv)
{
    Options O;
    for (int A = 1; A < Argc; ++A)
    {
        std::string S = Argv[A];
        auto Next = [&]() -> std::string {
            if (A + 1 >= Argc) throw BenchError("missing value after " + S);
            return Argv[++A];
        };
        if (S == "--help" || S == "-h") { Usage(stdout); std::exit(0); }
        else if (S == "--only")
        {
            for (std::string W : Split(Next()))
            {
                for (char& C : W) C = char(std::toupper(static_cast<unsigned char>(C)));
                if (W == "IO" || W == "W3B" || W == "W3BL") { O.Only.insert(W); continue; }
                if (W == "REGION") { O.Only.insert(W); continue; } // region copy, paste and undo (bench_region.cpp)
                if (W.size() < 2 || W[0] != 'W' || W[1] < '1' || W[1] > '9') throw BenchError("unknown workload '" + W + "'");
                O.Only.insert(W.substr(0, 2));
            }
        }
        else if (S == "--d") O.D = ParseUInts(Next(), "--d");
        else if (S == "--w1-d") O.W1D = ParseUInts(Next(), "--w1-d");
        else if (S == "--w2-d") O.W2D = ParseUInts(Next(), "--w2-d");
        else if (S == "--w4-d") O.W4D = ParseUInts(Next(), "--w4-d");
        else if (S == "--w6-d") O.W6D = ParseUInts(Next(), "--w6-d");
        else if (S == "--w6-warmup") O.W6Warmup = std::max(0, std::atoi(Next().c_str()));
        else if (S == "--w6-frames") O.W6Frames = std::max(1, std::atoi(Next().c_str()));
        else if (S == "--w6-budget-s") O.W6BudgetS = std::atof(Next().c_str());
        else if (S == "--w6-shading") O.W6Shading = Next();
        else if (S == "--w6-sizes") O.W6Sizes = Next();
        else if (S == "--w6-cameras") O.W6Cameras = Next();
        else if (S == "--w6-nobeam") O.W6NoBeam = true;
        else if (S == "--w6-egl")
        {
            const std::string E = Next();
            if (E == "auto") O.W6Egl = 0;
            else if (E == "surfaceless") O.W6Egl = 1;
            else if (E == "device") O.W6Egl = 2;
            else throw BenchError("bad --w6-egl '" + E + "' (auto, surfaceless or device)");
        }
        else if (S == "--threads") O.Threads = ParseUInts(Next(), "--threads");
        else if (S == "--reps") O.Reps = std::max(1, std::atoi(Next().c_str()));
        else if (S == "--w2-budget-s") O.W2BudgetS = std::atof(Next().c_str());
        else if (S == "--mesh") O.Mesh = Next();
        else if (S == "--out") O.OutDir = Next();
        else if (S == "--io-d") O.IOD = ParseUInts(Next(), "--io-d");
        else if (S == "--io-mesh-d") O.IOMeshD = uint32_t(std::atoi(Next().c_str()));
        else if (S == "--io-dir") O.IODir = Next();
        else if (S == "--w8-dump") O.W8Dump = Next();
        else if (S == "--w8-frames") O.W8Frames = std::max(1, std::atoi(Next().c_str()));
        else if (S == "--w8-tile-log2") O.W8TileLog2 = uint32_t(std::atoi(Next().c_str()));
        else if (S == "--w8-no-checksum") O.W8Checksum = false;
        else if (S == "--w8-store") O.W8Store = Next();
        else if (S == "--w8-runs") O.W8Runs = Next();
        else if (S == "--w8-hashes") O.W8Hashes = Next();
        else if (S == "--gpu") O.W8Gpu = true;
        else if (S == "--w8-size")
        {
            const std::string V = Next();
            unsigned W = 0, H = 0;
            char Tail = 0;
            if (std::sscanf(V.c_str(), "%ux%u%c", &W, &H, &Tail) != 2 || W == 0 || H == 0 || W > 16384 || H > 16384)
                throw BenchError("bad --w8-size '" + V + "' (WIDTHxHEIGHT, 1..16384)");
            O.W8Width = W;
            O.W8Height = H;
        }
        else if (S == "--w8-view-distance")
        {
            const std::string V = Next();
            char* End = nullptr;
            O.W8ViewDistance = std::strtod(V.c_str(), &End);
            if (!End || *End || !(O.W8ViewDistance > 0) || O.W8ViewDistance > 1e7)
                throw BenchError("bad --w8-view-distance '" + V + "' (voxels, > 0)");
        }
        else
        {
            Usage(stderr);
            throw BenchError("unknown option '" + S + "'");
        }
    }
    if (!O.D.empty()) O.W1D = O.W2D = O.W4D = O.W5D = O.W6D = O.W9D = O.IOD = O.D;
    for (uint32_t T : O.Threads)
        if (T == 0) throw BenchError("--threads: 0 is not a thread count");
    if (O.IOMeshD > SBR_MAX_DEPTH) throw BenchError("--io-mesh-d: depth outside 0.." + std::to_string(SBR_MAX_DEPTH));
    for (const auto* L : {&O.W1D, &O.W2D, &O.W4D, &O.W5D, &O.W6D, &O.W9D, &O.IOD})
        for (uint32_t D : *L)
            if (D < 1 || D > SBR_MAX_DEPTH) throw BenchError("depth " + std::to_string(D) + " outside 1.." + std::to_string(SBR_MAX_DEPTH));
    return O;
}

std::string CpuModel()
{
    std::ifstream In("/proc/cpuinfo");
    std::string Line;
    while (std::getline(In, Line))
        if (Line.rfind("model name", 0) == 0)
        {
            size_t C = Line.find(':');
            if (C == std::string::npos) break;
            size_t B = Line.find_first_not_of(" \t", C + 1);
            return B == std::string::npos ? std::string() : Line.substr(B);
        }
    return "unknown";
}

double MaxRssMiB()
{
    struct rusage U;
    getrusage(RUSAGE_SELF, &U);
    return double(U.ru_maxrss) / 1024.0; // Linux: KiB
}

std::string Compiler()
{
#if defined(__clang__)
    return std::string("clang ") + __clang_version__;
#elif defined(__GNUC__)
    return std::string("gcc ") + __VERSION__;
#else
    return "unknown";
#endif
}

} // namespace

int main(int Argc, char** Argv)
{
    try
    {
        const Options O = ParseArgs(Argc, Argv);
        const auto TStart = Clock::now();
        {
            const uint32_t V = SBR_GetVersion();
            char Ver[32];
            std::snprintf(Ver, sizeof Ver, "%u.%u.%u", V / 10000, V / 100 % 100, V % 100);
            // Entries per block of the linked library, from a one-voxel scene.
            sbr_box_params BP{};
            BP.Min = sbr_ivec3{0, 0, 0};
            BP.Max = sbr_ivec3{1, 1, 1};
            sbr_scene_desc Desc{};
            Desc.MaxDepth = 1;
            Desc.Shape = SBR_BoxSampler(&BP);
            Desc.Threads = 1;
            sbr_svo* S = nullptr;
            sbr_scene_info Info{};
            if (SBR_CreateScene(&Desc, &S) == SBR_OK) SBR_GetSceneInfo(S, &Info);
            SBR_DestroyScene(S);
            std::string Threads;
            for (uint32_t T : O.Threads) Threads += (Threads.empty() ? "" : ",") + std::to_string(T);
            JsonLine().Add("workload", "info").Add("library", "Sabre").Add("sabre_version", Ver)
                .Add("header_version", SABRE_VERSION_MAJOR * 10000 + SABRE_VERSION_MINOR * 100 + SABRE_VERSION_PATCH)
                .Add("entries_per_block", Info.EntriesPerBlock).Add("compiler", Compiler())
#ifdef SABRE_BENCH_BUILD_TYPE
                .Add("build_type", SABRE_BENCH_BUILD_TYPE)
#endif
                .Add("nproc", int64_t(sysconf(_SC_NPROCESSORS_ONLN))).Add("cpu", CpuModel()).Add("reps", O.Reps)
                .Add("threads", Threads).Print();
        }
        if (O.Has("W1")) RunBuildWorkload(O, Shape::Solid);
        if (O.Has("W2")) RunBuildWorkload(O, Shape::Shell);
        if (O.Has("W3")) RunW3(O);
        if (O.Has("W3B")) RunW3B(O);
        if (O.Has("W3BL")) RunW3BL(O);
        if (O.Has("W4")) RunW4(O);
        if (O.Has("W5")) RunW5(O);
        if (O.Has("W6")) RunW6(O);
        if (O.Has("W7")) RunW7(O);
        if (O.Has("W8")) RunW8(O);
        if (O.Has("W9")) RunW9(O);
        if (O.Has("IO")) RunIO(O);
        if (O.Has("REGION")) RunRegion(O);
        JsonLine().Add("workload", "done").Add("total_s", MsSince(TStart) / 1000.0).Add("max_rss_mib", MaxRssMiB()).Print();
        return 0;
    }
    catch (const std::exception& E)
    {
        std::fflush(stdout);
        std::fprintf(stderr, "sabre_bench: %s\n", E.what());
        return 1;
    }
}
