// The harness the workloads of sabre_bench share: errors, the JSON line, the options, the sphere
// scenes of W1/W2 and the cameras and reference results of W4/W6. Public C API only.
#pragma once

#include <sabre/sabre.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace bench {

using Clock = std::chrono::steady_clock;

inline double MsSince(Clock::time_point T0) { return std::chrono::duration<double, std::milli>(Clock::now() - T0).count(); }

struct BenchError : std::runtime_error
{
    using std::runtime_error::runtime_error;
};

// Throws BenchError("Call: <the library's message>") unless R is SBR_OK.
void Check(sbr_result R, const char* Call);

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
    // A nested object: Object's keys and values.
    JsonLine& Add(const char* K, const JsonLine& Object) { Key(K); S_ += '{' + Object.S_ + '}'; return *this; }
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

double Median(std::vector<double> V);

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
    std::vector<uint32_t> W9D = {12}; // W9: the material-only shell's depths (the mesh: 10)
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
    std::string W8Dump;        // W8: where every 50th frame goes (empty: none)
    int W8Frames = 1200;       // W8: frames per flight
    uint32_t W8TileLog2 = 0;   // W8: tile size (0: the library's default)
    bool W8Checksum = true;    // W8: count the terrain at full resolution after the settled flight
    std::string W8Store;       // W8E: the store folder (empty: a fresh one under /tmp)
    std::string W8Runs = "123"; // W8: which runs (1 streamed, 2 settled, 3 the W8E edits)
    std::string W8Hashes;      // W8: where the settled frames' block hashes go (empty: none)
    bool W8Gpu = false;        // W8: frames drawn by the GPU world renderer (SBR_DrawWorld)
    uint32_t W8Width = 640, W8Height = 360; // W8: the frame size
    double W8ViewDistance = 8192; // W8: the world's view distance, voxels
    bool Has(const char* W) const { return Only.empty() || Only.count(W) != 0; }
};

// The non-empty items of a comma-separated list.
std::vector<std::string> Split(const std::string& S);

// ---- machine --------------------------------------------------------------------------------
// CPU seconds (user + system) this process has used, all threads.
double CpuSeconds();
// Available memory in bytes (MemAvailable), 0 if unknown.
uint64_t MemAvailable();

// ---- scenes ---------------------------------------------------------------------------------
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

// The sphere of W1/W2 at depth D: centre N/2, radius 0.45 N.
sbr_sphere_params SphereParams(uint32_t D);

// Builds the W1/W2 scene (Attrs: with the sphere's colours and normals); returns the build time
// in ms (SBR_CreateScene only).
double Build(Shape K, uint32_t D, uint32_t Threads, const sbr_sphere_params& P, SceneHolder& Out, bool Attrs = false);

// The scene's statistics and the expected voxel count, as JSON fields.
void AddStats(JsonLine& J, const sbr_svo* S, uint64_t Expected);

// W2's exact voxel count at depth D (bench_build.cpp).
uint64_t ShellExpected(uint32_t D);

uint64_t TotalBytes(const sbr_svo* S);
uint64_t ActiveVoxels(const sbr_svo* S);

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

// ---- cameras and references (W4, W6) ---------------------------------------------------------
struct Camera
{
    const char* Name;
    sbr_dvec3 Eye;
};
extern const Camera kCameras[2];

// The peer's published results (shared/peers/openvdb/RESULTS.md, NodeLevel=2, identical at 1 and
// 2 threads): hits and depth statistics.
struct Ref
{
    const char* Camera;
    uint32_t D;
    uint64_t Hits;
    double DMin, DMean, DMax;
};
const Ref* FindRef(const char* Cam, uint32_t D);

bool Close(double A, double B, double Rel);

// ---- the workloads ----------------------------------------------------------------------------
void RunBuildWorkload(const Options& O, Shape K); // W1 (Shape::Solid), W2 (Shape::Shell)
void RunW3(const Options& O);
void RunW3B(const Options& O);  // W3B (batch edits of W3's coordinates)
void RunW3BL(const Options& O); // W3B-L (the same at d = 12)
void RunW4(const Options& O);
void RunW5(const Options& O);
void RunW6(const Options& O);
void RunW7(const Options& O);
void RunW8(const Options& O); // W8 and W8E (bench_world.cpp)
void RunIO(const Options& O);
void RunRegion(const Options& O); // SBR_CopyRegion / SBR_PasteRegion on the W5 bunny; the viewer's undo
void RunW9(const Options& O);      // attributes: the material-only shell and 2CylinderEngine (bench_channels.cpp)

} // namespace bench
