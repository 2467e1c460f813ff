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
#include <sabre/sabre.h>

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point T0) { return std::chrono::duration<double, std::milli>(Clock::now() - T0).count(); }

struct BenchError : std::runtime_error
{
    using std::runtime_error::runtime_error;
};

void Check(sbr_result R, const char* Call)
{
    if (R == SBR_OK) return;
    std::string M = SBR_GetLastError();
    if (M.empty()) M = SBR_ResultString(R);
    throw BenchError(std::string(Call) + ": " + M);
}

// ---- one JSON object per line --------------------------------------------------------------
class JsonLine
{
public:
    JsonLine& Add(const char* K, const std::string& V)
    {
        Key(K);
        S_ += '"';
        for (char C : V)
        {
            if (C == '"' || C == '\\') { S_ += '\\'; S_ += C; }
            else if (static_cast<unsigned char>(C) < 0x20) { char B[8]; std::snprintf(B, sizeof B, "\\u%04x", C); S_ += B; }
            else S_ += C;
        }
        S_ += '"';
        return *this;
    }
    JsonLine& Add(const char* K, const char* V) { return Add(K, std::string(V)); }
    JsonLine& Add(const char* K, bool V) { Key(K); S_ += V ? "true" : "false"; return *this; }
    JsonLine& Add(const char* K, int V) { return Add(K, int64_t(V)); }
    JsonLine& Add(const char* K, uint32_t V) { return Add(K, uint64_t(V)); }
    JsonLine& Add(const char* K, int64_t V) { Key(K); S_ += std::to_string(V); return *this; }
    JsonLine& Add(const char* K, uint64_t V) { Key(K); S_ += std::to_string(V); return *this; }
    JsonLine& Add(const char* K, double V) { Key(K); Num(V); return *this; }
    JsonLine& Add(const char* K, const std::vector<double>& V)
    {
        Key(K);
        S_ += '[';
        for (size_t I = 0; I < V.size(); ++I) { if (I) S_ += ','; Num(V[I]); }
        S_ += ']';
        return *this;
    }
    JsonLine& Null(const char* K) { Key(K); S_ += "null"; return *this; }
    void Print()
    {
        std::printf("{%s}\n", S_.c_str());
        std::fflush(stdout);
    }

private:
    void Key(const char* K)
    {
        if (!S_.empty()) S_ += ',';
        S_ += '"';
        S_ += K;
        S_ += "\":";
    }
    void Num(double V)
    {
        if (!std::isfinite(V)) { S_ += "null"; return; }
        char B[32];
        std::snprintf(B, sizeof B, "%.7g", V);
        S_ += B;
    }
    std::string S_;
};

double Median(std::vector<double> V)
{
    if (V.empty()) return 0;
    std::sort(V.begin(), V.end());
    size_t H = V.size() / 2;
    return V.size() % 2 ? V[H] : 0.5 * (V[H - 1] + V[H]);
}

// ---- exact integer counts --------------------------------------------------------------------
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

// ---- options --------------------------------------------------------------------------------
struct Options
{
    std::set<std::string> Only; // empty: all
    std::vector<uint32_t> D;    // empty: per-workload defaults
    std::vector<uint32_t> W1D = {8, 9, 10, 11, 12};
    std::vector<uint32_t> W2D = {8, 9, 10, 11, 12, 13};
    std::vector<uint32_t> W4D = {10, 12};
    std::vector<uint32_t> W5D = {10, 11};
    std::vector<uint32_t> W6D = {10, 12};
    int W6Warmup = 10, W6Frames = 30;
    double W6BudgetS = 120;
    std::string W6Shading = "depth,full";
    std::string W6Sizes = "1280x720,1920x1080";
    std::string W6Cameras = "far,close";
    bool W6NoBeam = false;
    uint32_t W6Egl = 0; // sbr_render_data_options.EglPlatform
    std::vector<uint32_t> Threads = {1, 2};
    int Reps = 3;
    double W2BudgetS = 60;
    std::string Mesh = "../shared/data/meshes/bunny.glb";
    std::string OutDir; // empty: no images
    std::vector<uint32_t> IOD = {12}; // IO: W2 depths saved and loaded
    uint32_t IOMeshD = 11;            // IO: the mesh imported at this depth (0: none)
    std::string IODir = "/tmp";       // IO: where the files go (removed after)
    bool Has(const char* W) const { return Only.empty() || Only.count(W) != 0; }
};

std::vector<std::string> Split(const std::string& S)
{
    std::vector<std::string> Out;
    std::stringstream In(S);
    std::string Item;
    while (std::getline(In, Item, ','))
        if (!Item.empty()) Out.push_back(Item);
    return Out;
}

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
                 "Runs the workloads of bench/WORKLOADS.md and prints one JSON object per line.\n"
                 "  --only       workloads to run (W1..W7, IO; default: all; unimplemented ones print \"skipped\")\n"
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
                 "               headless EGL platform (auto: surfaceless, then device; device: a GPU's EGL device)\n");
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
                if (W == "IO") { O.Only.insert(W); continue; }
                if (W.size() < 2 || W[0] != 'W' || W[1] < '1' || W[1] > '7') throw BenchError("unknown workload '" + W + "'");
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
        else
        {
            Usage(stderr);
            throw BenchError("unknown option '" + S + "'");
        }
    }
    if (!O.D.empty()) O.W1D = O.W2D = O.W4D = O.W5D = O.W6D = O.IOD = O.D;
    for (uint32_t T : O.Threads)
        if (T == 0) throw BenchError("--threads: 0 is not a thread count");
    if (O.IOMeshD > SBR_MAX_DEPTH) throw BenchError("--io-mesh-d: depth outside 0.." + std::to_string(SBR_MAX_DEPTH));
    for (const auto* L : {&O.W1D, &O.W2D, &O.W4D, &O.W5D, &O.W6D, &O.IOD})
        for (uint32_t D : *L)
            if (D < 1 || D > SBR_MAX_DEPTH) throw BenchError("depth " + std::to_string(D) + " outside 1.." + std::to_string(SBR_MAX_DEPTH));
    return O;
}

// ---- machine -----------------------------------------------------------------------------------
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

// CPU seconds (user + system) this process has used, all threads.
double CpuSeconds()
{
    struct rusage U;
    getrusage(RUSAGE_SELF, &U);
    return double(U.ru_utime.tv_sec + U.ru_stime.tv_sec) + 1e-6 * double(U.ru_utime.tv_usec + U.ru_stime.tv_usec);
}

// Available memory in bytes (MemAvailable), 0 if unknown.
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

// ---- scenes -------------------------------------------------------------------------------------
enum class Shape { Solid, Shell };

struct SceneHolder
{
    sbr_svo* S = nullptr;
    SceneHolder() = default;
    SceneHolder(const SceneHolder&) = delete;
    SceneHolder& operator=(const SceneHolder&) = delete;
    ~SceneHolder() { Reset(); }
    void Reset()
    {
        SBR_DestroyScene(S);
        S = nullptr;
    }
};

sbr_sphere_params SphereParams(uint32_t D)
{
    const double N = double(uint64_t(1) << D);
    sbr_sphere_params P{};
    P.Centre = sbr_dvec3{N / 2, N / 2, N / 2};
    P.Radius = 0.45 * N;
    return P;
}

// Builds the W1/W2 scene (Attrs: with the sphere's colours and normals); returns the build time
// in ms (SBR_CreateScene only).
double Build(Shape K, uint32_t D, uint32_t Threads, const sbr_sphere_params& P, SceneHolder& Out, bool Attrs = false)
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
            // Memory grows about 4x per depth, and the build's peak is about 3x the final scene
            // (measured: 1.0 GiB RSS for the 342 MB W2 d=13 scene).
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

// ---- W4 -------------------------------------------------------------------------------------------
struct Camera
{
    const char* Name;
    sbr_dvec3 Eye;
};
const Camera kCameras[] = {{"far", {1.6, 1.2, -0.9}}, {"close", {0.5, 0.62, -0.25}}};

// The peer's published results (shared/peers/openvdb/RESULTS.md, NodeLevel=2, identical at 1 and
// 2 threads): hits and depth statistics.
struct Ref
{
    const char* Camera;
    uint32_t D;
    uint64_t Hits;
    double DMin, DMean, DMax;
};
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

// ---- W6 ---------------------------------------------------------------------------------------
// W2 with attributes for full shading: colour = the voxel's position in the unit cube as RGB, normal
// = the sphere's radial direction.
sbrv3 PositionColour(sbr_box B, const sbr_svo* Scene, const void*)
{
    sbr_scene_info I{};
    SBR_GetSceneInfo(Scene, &I);
    const float N = float(uint64_t(1) << I.MaxDepth), H = 0.5f * float(B.Size);
    return sbrv3{(float(B.Min.X) + H) / N, (float(B.Min.Y) + H) / N, (float(B.Min.Z) + H) / N};
}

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
    for (const auto& Tg : Targets)
    {
        const uint32_t D = Tg.first;
        const bool Bunny = Tg.second;
        const uint64_t N = uint64_t(1) << D;
        const sbr_sphere_params P = SphereParams(D);
        for (const std::string& Mode : Split(O.W6Shading))
        {
            const bool Full = Mode == "full";
            if (!Full && Mode != "depth") throw BenchError("bad --w6-shading '" + O.W6Shading + "'");
            if (Bunny && !Full) continue;
            SceneHolder S;
            const auto TB = Clock::now();
            if (Bunny)
            {
                if (SBR_ImportGLBFile(O.Mesh.c_str(), D, nullptr, &S.S) != SBR_OK)
                {
                    JsonLine().Add("workload", "W6_gpu_frame").Add("target", "W5_bunny").Add("skipped", true)
                        .Add("reason", SBR_GetLastError()).Print();
                    continue;
                }
            }
            else
            {
                sbr_scene_desc Desc{};
                Desc.MaxDepth = D;
                Desc.Shape = SBR_SphereShellSampler(&P);
                if (Full)
                {
                    Desc.Colour = sbr_data_sampler{PositionColour, nullptr};
                    Desc.Normal = SBR_SphereNormalSampler(&P);
                }
                Check(SBR_CreateScene(&Desc, &S.S), "SBR_CreateScene");
            }
            const double BuildMs = MsSince(TB);
            sbr_scene_info SI{};
            Check(SBR_GetSceneInfo(S.S, &SI), "SBR_GetSceneInfo");
            const double Side = SI.VoxelSize * double(uint64_t(1) << SI.MaxDepth);
            auto World = [&](sbr_dvec3 U) {
                return sbr_dvec3{SI.Origin.X + Side * U.X, SI.Origin.Y + Side * U.Y, SI.Origin.Z + Side * U.Z};
            };
            sbr_render_data_options RO{};
            RO.Context = SBR_GL_CONTEXT_HEADLESS;
            RO.NoBeam = O.W6NoBeam ? 1 : 0;
            RO.EglPlatform = O.W6Egl;
            sbr_render_data* Rd = nullptr;
            const auto TU = Clock::now();
            sbr_result Res = SBR_CreateRenderData(S.S, &RO, &Rd);
            const double UploadMs = MsSince(TU);
            if (Res != SBR_OK)
            {
                JsonLine().Add("workload", "W6_gpu_frame").Add("d", D).Add("shading", Mode).Add("skipped", true)
                    .Add("reason", SBR_GetLastError()).Print();
                continue;
            }
            sbr_render_data_info Info{};
            Check(SBR_GetRenderDataInfo(Rd, &Info), "SBR_GetRenderDataInfo");
            for (const auto& Sz : Sizes)
                for (const Camera& C : kCameras)
                {
                    if (std::find(W6Cams.begin(), W6Cams.end(), C.Name) == W6Cams.end()) continue;
                    const uint32_t W = Sz.first, H = Sz.second;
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
            SBR_DestroyRenderData(Rd);
        }
    }
}

[[maybe_unused]] void Skip(const char* Name, const char* Reason) // for workloads a build cannot run
{
    JsonLine().Add("workload", Name).Add("skipped", true).Add("reason", Reason).Print();
}

} // namespace

// ---- W3 / W7 (edits) -------------------------------------------------------------------------
// WORKLOADS.md's xorshift64 coordinate generator: x, then y, then z, each (s >> 11) % N.
struct EditGen
{
    uint64_t S;
    uint32_t N;
    int32_t Next()
    {
        S ^= S << 13;
        S ^= S >> 7;
        S ^= S << 17;
        return int32_t((S >> 11) % N);
    }
    sbr_ivec3 Voxel()
    {
        sbr_ivec3 V;
        V.X = Next();
        V.Y = Next();
        V.Z = Next();
        return V;
    }
};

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

void RunW3(const Options& O)
{
    const uint32_t D = 10, N = 1u << D, Count = 1000000;
    const sbr_sphere_params P = SphereParams(D);
    EditGen G{42, N};
    std::vector<sbr_ivec3> V(Count);
    for (sbr_ivec3& C : V) C = G.Voxel();
    std::vector<double> InsNs, DelNs, CompactMs, InsCpuNs, DelCpuNs, QueryNs;
    uint64_t Before = 0, AfterIns = 0, AfterDel = 0, MemBefore = 0, MemIns = 0, MemDel = 0, MemCompact = 0;
    uint64_t Compactions = 0;
    for (int Rep = 0; Rep < O.Reps; ++Rep)
    {
        SceneHolder S;
        Build(Shape::Shell, D, 0, P, S);
        Before = ActiveVoxels(S.S);
        MemBefore = TotalBytes(S.S);
        auto T0 = Clock::now();
        double C0 = CpuSeconds();
        for (const sbr_ivec3& C : V) Check(SBR_InsertVoxel(S.S, C, nullptr), "SBR_InsertVoxel");
        InsNs.push_back(MsSince(T0) * 1e6 / Count);
        InsCpuNs.push_back((CpuSeconds() - C0) * 1e9 / Count);
        AfterIns = ActiveVoxels(S.S);
        MemIns = TotalBytes(S.S);
        // The descent alone, for comparison: a point query at each coordinate the deletes visit.
        T0 = Clock::now();
        uint64_t Found = 0;
        for (const sbr_ivec3& C : V)
        {
            sbr_voxel_info I{};
            Check(SBR_QueryVoxel(S.S, C, &I), "SBR_QueryVoxel");
            Found += I.Occupied;
        }
        QueryNs.push_back(MsSince(T0) * 1e6 / Count);
        if (Found != Count) throw BenchError("W3: a query after the inserts found an empty voxel");
        T0 = Clock::now();
        C0 = CpuSeconds();
        for (const sbr_ivec3& C : V) Check(SBR_DeleteVoxel(S.S, C), "SBR_DeleteVoxel");
        DelNs.push_back(MsSince(T0) * 1e6 / Count);
        DelCpuNs.push_back((CpuSeconds() - C0) * 1e9 / Count);
        AfterDel = ActiveVoxels(S.S);
        MemDel = TotalBytes(S.S);
        sbr_edit_stats E{};
        Check(SBR_GetEditStats(S.S, &E), "SBR_GetEditStats");
        Compactions = E.Compactions;
        T0 = Clock::now();
        Check(SBR_CompactScene(S.S), "SBR_CompactScene");
        CompactMs.push_back(MsSince(T0));
        MemCompact = TotalBytes(S.S);
        Check(SBR_ValidateScene(S.S), "SBR_ValidateScene");
    }
    JsonLine J;
    J.Add("workload", "W3_edits").Add("d", D).Add("N", N).Add("start", "W2_sphere_shell").Add("variant", "SBR_InsertVoxel/SBR_DeleteVoxel")
        .Add("threads", 1).Add("inserts", uint64_t(Count)).Add("insert_seed", 42).Add("deletes", uint64_t(Count))
        .Add("delete_order", "insert coordinates, same order").Add("reps", O.Reps)
        .Add("ns_per_insert", Median(InsNs)).Add("ns_per_insert_all", InsNs)
        .Add("ns_per_delete", Median(DelNs)).Add("ns_per_delete_all", DelNs).Add("ns_per_query", Median(QueryNs))
        .Add("cpu_ns_per_insert", Median(InsCpuNs)).Add("cpu_ns_per_delete", Median(DelCpuNs))
        .Add("active_before", Before).Add("active_after_insert", AfterIns).Add("active_after_delete", AfterDel)
        .Add("expected_after_insert", uint64_t(4997846)).Add("expected_after_delete", uint64_t(3998763))
        .Add("count_ok", AfterIns == 4997846 && AfterDel == 3998763)
        .Add("mem_bytes_before", MemBefore).Add("mem_bytes_after_insert", MemIns).Add("mem_bytes_after_delete", MemDel)
        .Add("auto_compactions", Compactions).Add("compact_ms", Median(CompactMs)).Add("mem_bytes_after_compact", MemCompact)
        .Add("first_insert", "(" + std::to_string(V[0].X) + "," + std::to_string(V[0].Y) + "," + std::to_string(V[0].Z) + ")");
    J.Print();
}

// Voxels a sphere brush (centre c, radius r, voxel centres) would change, from point queries.
uint64_t PredictSphere(const sbr_svo* S, double Cx, double Cy, double Cz, double R, bool Add, int32_t N)
{
    uint64_t K = 0;
    for (int32_t Z = int32_t(std::ceil(Cz - R - 0.5)); Z <= int32_t(std::floor(Cz + R - 0.5)); ++Z)
        for (int32_t Y = int32_t(std::ceil(Cy - R - 0.5)); Y <= int32_t(std::floor(Cy + R - 0.5)); ++Y)
            for (int32_t X = int32_t(std::ceil(Cx - R - 0.5)); X <= int32_t(std::floor(Cx + R - 0.5)); ++X)
            {
                if (X < 0 || Y < 0 || Z < 0 || X >= N || Y >= N || Z >= N) continue;
                double Dx = X + 0.5 - Cx, Dy = Y + 0.5 - Cy, Dz = Z + 0.5 - Cz;
                if (Dx * Dx + Dy * Dy + Dz * Dz > R * R) continue;
                sbr_voxel_info I{};
                Check(SBR_QueryVoxel(S, sbr_ivec3{X, Y, Z}, &I), "SBR_QueryVoxel");
                K += Add ? !I.Occupied : I.Occupied;
            }
    return K;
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
                auto T0 = std::chrono::steady_clock::now();
                Check(SBR_ImportGLBFile(O.Mesh.c_str(), D, &Opt, &S.S), "SBR_ImportGLBFile");
                Ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - T0).count());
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

// W7's brush B: an add of radius 8 (even B) or a remove of radius 5 (odd B) at centre V.
sbr_brush W7Brush(const sbr_ivec3& V, uint32_t B)
{
    sbr_brush Br{};
    Br.Shape = SBR_BRUSH_SPHERE;
    Br.Op = B % 2 ? SBR_BRUSH_REMOVE : SBR_BRUSH_ADD;
    Br.Centre = sbr_dvec3{V.X + 0.5, V.Y + 0.5, V.Z + 0.5};
    Br.Radius = B % 2 ? 5 : 8;
    return Br;
}

// W7's brushes on the shell with colours and normals (not a workload of WORKLOADS.md: the same
// brushes where every changed leaf carries attributes and every remove re-derives the normals
// it exposes). The add and remove brushes are timed apart; the counts are checked as W7's.
void RunW7Attributes(const Options& O, const std::vector<sbr_ivec3>& C, uint32_t D)
{
    const uint32_t N = 1u << D, Brushes = uint32_t(C.size() * 2);
    const sbr_sphere_params P = SphereParams(D);
    std::vector<double> Rates, AddMs, RemoveMs;
    uint64_t Changed = 0, Expected = 0;
    for (int Rep = 0; Rep < O.Reps; ++Rep)
    {
        SceneHolder S;
        Build(Shape::Shell, D, 0, P, S, true);
        // The first edit of an attribute scene fills the per-node weights (once): not a brush's cost.
        sbr_brush Warm{};
        Warm.Shape = SBR_BRUSH_BOX;
        Warm.Op = SBR_BRUSH_PAINT;
        Warm.Centre = sbr_dvec3{0.5, 0.5, 0.5};
        Warm.HalfExtent = sbr_dvec3{0.5, 0.5, 0.5};
        Check(SBR_ApplyBrush(S.S, &Warm, nullptr), "SBR_ApplyBrush");
        double TA = 0, TR = 0;
        Changed = 0;
        for (uint32_t B = 0; B < Brushes; ++B)
        {
            sbr_brush Br = W7Brush(C[B / 2], B);
            Br.Colour = 0xFF3080C0u;
            if (Rep == 0) Expected += PredictSphere(S.S, Br.Centre.X, Br.Centre.Y, Br.Centre.Z, Br.Radius, !(B % 2), int32_t(N));
            uint64_t K = 0;
            auto T0 = Clock::now();
            Check(SBR_ApplyBrush(S.S, &Br, &K), "SBR_ApplyBrush");
            (B % 2 ? TR : TA) += MsSince(T0);
            Changed += K;
        }
        AddMs.push_back(TA / (Brushes / 2));
        RemoveMs.push_back(TR / (Brushes / 2));
        Rates.push_back(double(Changed) / ((TA + TR) / 1000.0));
        Check(SBR_ValidateScene(S.S), "SBR_ValidateScene");
    }
    JsonLine J;
    J.Add("workload", "W7_brush_edits").Add("variant", "colour+normal").Add("d", D).Add("N", N)
        .Add("start", "W2_sphere_shell with SBR_SphereColourSampler and SBR_SphereNormalSampler").Add("brushes", Brushes)
        .Add("seed", 44).Add("reps", O.Reps).Add("voxels_changed", Changed).Add("expected_voxels_changed", Expected)
        .Add("count_ok", Changed == Expected).Add("voxels_changed_per_s", Median(Rates))
        .Add("add_ms_per_brush", Median(AddMs)).Add("remove_ms_per_brush", Median(RemoveMs));
    J.Print();
}

void RunW7(const Options& O)
{
    const uint32_t D = 10, N = 1u << D, Brushes = 1000;
    const sbr_sphere_params P = SphereParams(D);
    EditGen G{44, N};
    std::vector<sbr_ivec3> C(Brushes / 2);
    for (sbr_ivec3& V : C) V = G.Voxel();
    std::vector<double> Rates, Ms, CpuRates;
    uint64_t Changed = 0, Expected = 0;
    for (int Rep = 0; Rep < O.Reps; ++Rep)
    {
        SceneHolder S;
        Build(Shape::Shell, D, 0, P, S);
        double T = 0, Cpu = 0;
        Changed = 0;
        for (uint32_t B = 0; B < Brushes; ++B)
        {
            const sbr_brush Br = W7Brush(C[B / 2], B);
            if (Rep == 0) Expected += PredictSphere(S.S, Br.Centre.X, Br.Centre.Y, Br.Centre.Z, Br.Radius, !(B % 2), int32_t(N));
            uint64_t K = 0;
            auto T0 = Clock::now();
            const double C0 = CpuSeconds();
            Check(SBR_ApplyBrush(S.S, &Br, &K), "SBR_ApplyBrush");
            T += MsSince(T0);
            Cpu += CpuSeconds() - C0;
            Changed += K;
        }
        Ms.push_back(T);
        Rates.push_back(double(Changed) / (T / 1000.0));
        CpuRates.push_back(Cpu > 0 ? double(Changed) / Cpu : 0.0);
        Check(SBR_ValidateScene(S.S), "SBR_ValidateScene");
    }
    // One radius-8 brush until the GPU copy of the scene is current: the edit on the CPU
    // (edit_ms), then the change list and the range upload through the staging ring, waiting for
    // the GPU copy to finish (upload_ms). Without a GPU context, a host mirror of the ranges.
    SceneHolder S;
    Build(Shape::Shell, D, 0, P, S);
    sbr_change_info Info{};
    std::vector<sbr_block_change> Ch(4096);
    Check(SBR_TakeChanges(S.S, Ch.data(), Ch.size(), &Info), "SBR_TakeChanges");
    sbr_render_data_options RO{};
    RO.Context = SBR_GL_CONTEXT_HEADLESS;
    sbr_render_data* Rd = nullptr;
    std::string Target;
    if (SBR_CreateRenderData(S.S, &RO, &Rd) == SBR_OK)
    {
        sbr_render_data_info RI{};
        Check(SBR_GetRenderDataInfo(Rd, &RI), "SBR_GetRenderDataInfo");
        Target = std::string("GPU copy (SBR_UpdateRenderDataRanges, waited for) on ") + RI.Renderer;
    }
    else Target = std::string("host mirror of the changed ranges (no GPU context: ") + SBR_GetLastError() + ")";
    std::vector<std::vector<uint8_t>> Mirror;
    if (!Rd) Mirror.assign(Info.Blocks + 8, std::vector<uint8_t>(size_t(1) << 20));
    const sbr_brush Br = W7Brush(C[0], 0);
    auto T0 = Clock::now();
    Check(SBR_ApplyBrush(S.S, &Br, nullptr), "SBR_ApplyBrush");
    const double EditMs = MsSince(T0);
    T0 = Clock::now();
    Check(SBR_TakeChanges(S.S, Ch.data(), Ch.size(), &Info), "SBR_TakeChanges");
    uint64_t Bytes = 0;
    uint32_t Moved = 0;
    if (Rd)
    {
        sbr_gpu_update_stats U{};
        Check(SBR_UpdateRenderDataRanges(Rd, S.S, Ch.data(), size_t(Info.ChangedBlocks), SBR_GPU_UPDATE_WAIT, &U),
              "SBR_UpdateRenderDataRanges");
        Bytes = U.BytesUploaded;
        Moved = U.BlocksMoved;
    }
    else
    {
        if (Mirror.size() < Info.Blocks) Mirror.resize(Info.Blocks, std::vector<uint8_t>(size_t(1) << 20));
        for (uint64_t I = 0; I < Info.ChangedBlocks; ++I)
        {
            sbr_block_data B{};
            Check(SBR_GetBlockData(S.S, Ch[I].Block, &B), "SBR_GetBlockData");
            std::vector<uint8_t>& M = Mirror[Ch[I].Block];
            size_t Lo = size_t(Ch[I].NodeBegin) * 4, Hi = size_t(Ch[I].NodeEnd) * 4;
            std::memcpy(M.data() + Lo, reinterpret_cast<const uint8_t*>(B.Nodes) + Lo, Hi - Lo);
            Bytes += Hi - Lo;
            size_t FLo = size_t(Ch[I].FarPtrBegin) * 8, FHi = size_t(Ch[I].FarPtrEnd) * 8;
            if (FHi > FLo && FHi <= M.size() / 2)
                std::memcpy(M.data() + M.size() / 2 + FLo, reinterpret_cast<const uint8_t*>(B.FarPtrs) + FLo, FHi - FLo);
            Bytes += FHi - FLo;
        }
    }
    const double UploadMs = MsSince(T0);
    SBR_DestroyRenderData(Rd);
    JsonLine J;
    J.Add("workload", "W7_brush_edits").Add("d", D).Add("N", N).Add("start", "W2_sphere_shell").Add("brushes", Brushes)
        .Add("seed", 44).Add("reps", O.Reps).Add("voxels_changed", Changed).Add("expected_voxels_changed", Expected)
        .Add("count_ok", Changed == Expected).Add("brush_ms", Median(Ms)).Add("brush_ms_all", Ms)
        .Add("voxels_changed_per_s", Median(Rates)).Add("voxels_changed_per_cpu_s", Median(CpuRates)).Add("edit_ms", EditMs).Add("upload_ms", UploadMs)
        .Add("upload_bytes", Bytes).Add("upload_target", Target).Add("blocks_moved", Moved)
        .Add("edit_plus_upload_ms", EditMs + UploadMs).Add("target_ms", 2.0)
        .Add("changed_blocks", Info.ChangedBlocks);
    J.Print();
    RunW7Attributes(O, C, D);
}

// ---- IO: scene files ----------------------------------------------------------------------------
// SBR_SaveScene (with and without fsync) and SBR_LoadScene of the file just written, so from the
// page cache (the first load warms it further and is not counted). Wall time plus the CPU time of
// the whole process (getrusage: the load checks the structure on several threads). The issue's
// targets: load >= 1 GB/s from the page cache, file size <= in-memory size.
double ProcessCpuMs()
{
    rusage U{};
    getrusage(RUSAGE_SELF, &U);
    return (U.ru_utime.tv_sec + U.ru_stime.tv_sec) * 1e3 + (U.ru_utime.tv_usec + U.ru_stime.tv_usec) / 1e3;
}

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
        const double C0 = ProcessCpuMs();
        auto T0 = Clock::now();
        Check(SBR_LoadScene(Path.c_str(), nullptr, &L.S), "SBR_LoadScene");
        const double Ms = MsSince(T0), Cpu = ProcessCpuMs() - C0;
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
        if (O.Has("W4")) RunW4(O);
        if (O.Has("W5")) RunW5(O);
        if (O.Has("W6")) RunW6(O);
        if (O.Has("W7")) RunW7(O);
        if (O.Has("IO")) RunIO(O);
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
