// The `sabre` command line: scene files (.svo, MagicaVoxel .vox), mesh voxelisation (.glb), CPU
// rendering of files and built-in scenes (on the GPU, OpenGL compute headless through EGL, when one
// works; else the CPU ray caster), file inspection. Uses only the public C API
// (include/sabre/sabre.h). Every failure is one line on stderr and a non-zero exit code.
#include <sabre/sabre.h>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <unistd.h>

namespace {

// Thrown for any failure; main prints it as one line on stderr.
struct CliError : std::runtime_error
{
    using std::runtime_error::runtime_error;
};

void Check(sbr_result Result, const char* Call)
{
    if (Result == SBR_OK) return;
    std::string Message = SBR_GetLastError();
    if (Message.empty()) Message = SBR_ResultString(Result);
    throw CliError(std::string(Call) + ": " + Message);
}

double MsSince(std::chrono::steady_clock::time_point Start)
{
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - Start).count();
}

enum class SceneKind { Terrain, Sphere, Shell, Box };

const std::map<std::string, SceneKind> kScenes = {
    {"terrain", SceneKind::Terrain}, {"sphere", SceneKind::Sphere}, {"shell", SceneKind::Shell}, {"box", SceneKind::Box}};
const std::map<std::string, sbr_shading> kShadings = {
    {"full", SBR_SHADING_FULL}, {"depth", SBR_SHADING_DEPTH}, {"normals", SBR_SHADING_NORMALS}};

struct SceneOptions
{
    std::string Name = "terrain";
    uint32_t Depth = 9;
    uint32_t Seed = 1;
    uint32_t Threads = 0;
    bool DepthGiven = false;
};

// Owns a scene (built, read or imported) and how long making it took.
struct OwnedScene
{
    sbr_svo* Scene = nullptr;
    double Ms = 0;
    OwnedScene() = default;
    OwnedScene(const OwnedScene&) = delete;
    OwnedScene& operator=(const OwnedScene&) = delete;
    ~OwnedScene() { SBR_DestroyScene(Scene); }
};

// A built-in scene over the unit cube. The sampler parameters must outlive the build.
struct BuiltScene : OwnedScene
{
    sbr_sphere_params Sphere{};
    sbr_box_params Box{};
    sbr_terrain_params Terrain{};
};

void BuildScene(const SceneOptions& O, BuiltScene& Out)
{
    const double N = std::ldexp(1.0, static_cast<int>(O.Depth));
    sbr_scene_desc Desc{};
    Desc.MaxDepth = O.Depth;
    Desc.Threads = O.Threads;
    switch (kScenes.at(O.Name))
    {
    case SceneKind::Terrain:
        Out.Terrain.Seed = O.Seed;
        Out.Terrain.SceneSize = static_cast<uint32_t>(N);
        Desc.Shape = SBR_TerrainSampler(&Out.Terrain);
        Desc.Colour = SBR_TerrainColourSampler(&Out.Terrain);
        Desc.Normal = SBR_TerrainNormalSampler(&Out.Terrain);
        break;
    case SceneKind::Sphere:
    case SceneKind::Shell:
        Out.Sphere.Centre = {N / 2, N / 2, N / 2};
        Out.Sphere.Radius = 0.45 * N;
        Desc.Shape = O.Name == "sphere" ? SBR_SolidSphereSampler(&Out.Sphere) : SBR_SphereShellSampler(&Out.Sphere);
        Desc.Colour = SBR_SphereColourSampler(&Out.Sphere);
        Desc.Normal = SBR_SphereNormalSampler(&Out.Sphere);
        break;
    case SceneKind::Box:
    {
        const int32_t Q = static_cast<int32_t>(N / 4);
        Out.Box.Min = {Q, Q, Q};
        Out.Box.Max = {3 * Q, 3 * Q, 3 * Q};
        if (Q == 0) Out.Box.Max = {1, 1, 1}; // depth 1: a single voxel
        Out.Box.Colour = {0.85f, 0.55f, 0.3f};
        Desc.Shape = SBR_BoxSampler(&Out.Box);
        Desc.Colour = SBR_BoxColourSampler(&Out.Box);
        Desc.Normal = SBR_BoxNormalSampler(&Out.Box);
        break;
    }
    }
    auto Start = std::chrono::steady_clock::now();
    Check(SBR_CreateScene(&Desc, &Out.Scene), "SBR_CreateScene");
    Out.Ms = MsSince(Start);
}

// Parses exactly Count numbers separated by Sep ("1.5,2,3" or "640x360").
std::vector<double> ParseList(const std::string& Text, char Sep, size_t Count, const char* What)
{
    std::vector<double> Values;
    std::stringstream In(Text);
    std::string Item;
    while (std::getline(In, Item, Sep))
    {
        size_t Used = 0;
        double V = 0;
        try
        {
            V = std::stod(Item, &Used);
        }
        catch (const std::exception&)
        {
            Used = 0;
        }
        if (Used == 0 || Used != Item.size() || !std::isfinite(V))
            throw CliError(std::string(What) + ": '" + Item + "' is not a number");
        Values.push_back(V);
    }
    if (Values.size() != Count || (!Text.empty() && Text.back() == Sep))
        throw CliError(std::string(What) + ": expected " + std::to_string(Count) + " values separated by '" + Sep +
                       "', got '" + Text + "'");
    return Values;
}

std::string FormatBytes(uint64_t Bytes)
{
    char Buf[64];
    if (Bytes < 10 * 1024) std::snprintf(Buf, sizeof Buf, "%llu B", static_cast<unsigned long long>(Bytes));
    else if (Bytes < 10 * 1024 * 1024) std::snprintf(Buf, sizeof Buf, "%.1f KiB", Bytes / 1024.0);
    else std::snprintf(Buf, sizeof Buf, "%.1f MiB", Bytes / (1024.0 * 1024.0));
    return Buf;
}

sbr_scene_stats Stats(const sbr_svo* Scene)
{
    sbr_scene_stats S{};
    Check(SBR_GetSceneStats(Scene, &S), "SBR_GetSceneStats");
    return S;
}

// A camera that frames each built-in scene well (world units: the scene is the unit cube).
void DefaultCamera(const std::string& Scene, double Out[6])
{
    static const double kTerrain[6] = {-0.38, 0.82, -0.48, 0.5, 0.14, 0.5};
    static const double kObject[6] = {1.25, 0.95, -0.45, 0.5, 0.5, 0.5};
    const double* C = Scene == "terrain" ? kTerrain : kObject;
    for (int I = 0; I < 6; ++I) Out[I] = C[I];
}


std::string Extension(const std::string& Path)
{
    std::string E = std::filesystem::path(Path).extension().string();
    for (char& C : E) C = char(std::tolower(static_cast<unsigned char>(C)));
    return E;
}

#if defined(SABRE_HAVE_GLB_IMPORT)
// A progress bar on stderr when it is a terminal.
int Progress(double Fraction, void* UserData)
{
    int& Last = *static_cast<int*>(UserData);
    int Pct = static_cast<int>(Fraction * 100.0);
    if (Pct == Last) return 0;
    Last = Pct;
    const int Width = 40, Fill = Pct * Width / 100;
    std::fprintf(stderr, "\r[%s%s] %3d%%", std::string(size_t(Fill), '#').c_str(), std::string(size_t(Width - Fill), ' ').c_str(), Pct);
    if (Pct >= 100) std::fprintf(stderr, "\n");
    std::fflush(stderr);
    return 0;
}
#endif

// Reads a scene: .svo (SBR_LoadScene), .vox (MagicaVoxel) or .glb/.gltf (voxelised at Depth).
void LoadScene(const std::string& Path, uint32_t Depth, bool Solid, uint32_t Threads, bool ShowProgress, OwnedScene& Out)
{
    const std::string E = Extension(Path);
    std::error_code Ec;
    if (std::filesystem::is_directory(Path, Ec)) throw CliError(Path + ": is a directory, not a scene file");
    auto Start = std::chrono::steady_clock::now();
    if (E == ".svo")
        Check(SBR_LoadScene(Path.c_str(), nullptr, &Out.Scene), "load");
    else if (E == ".vox")
    {
        sbr_vox_options O{};
        O.Threads = Threads;
        Check(SBR_ImportVoxFile(Path.c_str(), &O, &Out.Scene), "import");
    }
    else if (E == ".glb" || E == ".gltf")
    {
#if defined(SABRE_HAVE_GLB_IMPORT)
        if (!Depth) throw CliError(Path + ": meshes need --depth D (2^D voxels along the longest side)");
        sbr_import_options O{};
        O.Flags = Solid ? uint32_t(SBR_IMPORT_SOLID) : 0u;
        O.Threads = Threads;
        int Last = -1;
        if (ShowProgress && ::isatty(2))
        {
            O.Progress = Progress;
            O.ProgressUserData = &Last;
        }
        Check(SBR_ImportGLBFile(Path.c_str(), Depth, &O, &Out.Scene), "import");
#else
        (void)Depth;
        (void)Solid;
        (void)ShowProgress;
        throw CliError(Path + ": mesh import (.glb, .gltf) is not available in this build of Sabre");
#endif
    }
    else
        throw CliError(Path + ": unknown input type '" + E + "' (expected .svo, .vox, .glb or .gltf)");
    Out.Ms = MsSince(Start);
}

void EnsureParent(const std::string& Out)
{
    std::filesystem::path Path(Out);
    if (!Path.has_parent_path()) return;
    std::error_code Ec;
    std::filesystem::create_directories(Path.parent_path(), Ec);
    if (Ec) throw CliError("cannot create " + Path.parent_path().string() + ": " + Ec.message());
}

// Writes a scene: .svo (SBR_SaveScene, atomic) or .vox (MagicaVoxel).
void SaveScene(const sbr_svo* Scene, const std::string& Path)
{
    const std::string E = Extension(Path);
    if (E != ".svo" && E != ".vox")
        throw CliError(Path + ": unknown output type '" + E + "' (expected .svo or .vox)");
    EnsureParent(Path);
    if (E == ".svo") Check(SBR_SaveScene(Scene, Path.c_str(), nullptr), "save");
    else Check(SBR_ExportVoxFile(Scene, Path.c_str(), nullptr), "export");
}

uint64_t FileBytes(const std::string& Path)
{
    std::error_code Ec;
    uint64_t N = std::filesystem::file_size(Path, Ec);
    return Ec ? 0 : N;
}

struct VoxelizeOptions
{
    std::string In, Out;
    uint32_t Depth = 0;
    bool Solid = false;
    uint32_t Threads = 0;
};

int Voxelize(const VoxelizeOptions& VO)
{
    OwnedScene S;
    LoadScene(VO.In, VO.Depth, VO.Solid, VO.Threads, true, S);
    auto Start = std::chrono::steady_clock::now();
    SaveScene(S.Scene, VO.Out);
    const double SaveMs = MsSince(Start);
    const sbr_scene_stats St = Stats(S.Scene);
    sbr_scene_info I{};
    Check(SBR_GetSceneInfo(S.Scene, &I), "SBR_GetSceneInfo");
    std::printf("wrote %s: depth %u, %llu voxels, %llu nodes, %s in memory, %s on disk\n", VO.Out.c_str(), I.MaxDepth,
                static_cast<unsigned long long>(St.Voxels), static_cast<unsigned long long>(St.Nodes),
                FormatBytes(St.TotalBytes).c_str(), FormatBytes(FileBytes(VO.Out)).c_str());
    std::printf("time: read and voxelise %.1f ms, save %.1f ms\n", S.Ms, SaveMs);
    return 0;
}

struct RenderOptions
{
    std::vector<std::string> Files; // [IN] OUT.png
    std::string Out;
    bool Solid = false;
    std::string Size = "640x360";
    std::string Camera; // empty: the scene's default
    double FovDeg = 60;
    std::string Shading = "full";
    double LodPixels = 0;
    bool Gpu = false, Cpu = false; // neither: the GPU when it works, else the CPU
};

// Renders on the GPU through a headless EGL context. False (and Why set) when there is no usable
// OpenGL 4.5 driver; any other failure throws.
bool RenderGpu(const sbr_svo* Scene, const sbr_view_data& View, const sbr_render_options& Options, uint8_t* Pixels,
               std::string& Why)
{
    sbr_render_data_options O{};
    O.Context = SBR_GL_CONTEXT_HEADLESS;
    sbr_render_data* Rd = nullptr;
    auto Start = std::chrono::steady_clock::now();
    if (SBR_CreateRenderData(Scene, &O, &Rd) != SBR_OK)
    {
        Why = SBR_GetLastError();
        return false;
    }
    const double SetupMs = MsSince(Start); // the headless context, the kernels' compilation and the upload
    sbr_render_data_info Info{};
    SBR_GetRenderDataInfo(Rd, &Info);
    sbr_gpu_target T{};
    T.RGBA = Pixels;
    sbr_gpu_frame_stats St{};
    const sbr_result R = SBR_DrawRenderData(Rd, &View, &Options, &T, &St);
    const std::string Error = R == SBR_OK ? "" : SBR_GetLastError();
    // A second frame: the first includes the driver's compilation of the kernel.
    sbr_gpu_frame_stats St2{};
    if (R == SBR_OK) SBR_DrawRenderData(Rd, &View, &Options, nullptr, &St2);
    SBR_DestroyRenderData(Rd);
    if (R != SBR_OK) throw CliError("SBR_DrawRenderData: " + Error);
    std::printf("gpu: %s, %s, %s (%s)\n", Info.Renderer, Info.Version, Info.Platform, Info.Double ? "fp64" : "fp32");
    std::printf("gpu time per frame: %.2f ms (first frame %.2f ms; %s), %.2f Mrays/s\n", St2.GpuMs, St.GpuMs,
                St2.GpuTimer ? St2.GpuTimer : St.GpuTimer,
                St2.GpuMs > 0 ? double(View.Width) * View.Height / (St2.GpuMs * 1000.0) : 0.0);
    std::printf("gpu set-up: %.1f ms (context, kernel compilation, %s of buffers)\n", SetupMs,
                FormatBytes(Info.GpuBytes).c_str());
    std::printf("render: %llu rays, %llu hits, %.1f ms wall\n", static_cast<unsigned long long>(St.Rays),
                static_cast<unsigned long long>(St.Hits), St.WallMs);
    return true;
}

int Render(const SceneOptions& SO, const RenderOptions& RO)
{
    std::vector<double> Size = ParseList(RO.Size, 'x', 2, "--size");
    for (double V : Size)
        if (V < 1 || V > 16384 || V != std::floor(V))
            throw CliError("--size: width and height must be whole numbers in 1..16384, got '" + RO.Size + "'");
    const uint32_t W = static_cast<uint32_t>(Size[0]), H = static_cast<uint32_t>(Size[1]);
    const bool FromFile = RO.Files.size() == 2;
    const std::string Out = RO.Files.back();
    if (Extension(Out) != ".png") throw CliError(Out + ": the output must be a .png file");
    double Cam[9] = {0, 0, 0, 0, 0, 0, 0, 1, 0};
    BuiltScene Built;
    OwnedScene Loaded;
    const sbr_svo* Scene = nullptr;
    double SceneMs = 0;
    if (FromFile)
    {
        LoadScene(RO.Files[0], SO.DepthGiven ? SO.Depth : 0, RO.Solid, SO.Threads, true, Loaded);
        Scene = Loaded.Scene;
        SceneMs = Loaded.Ms;
    }
    else
    {
        BuildScene(SO, Built);
        Scene = Built.Scene;
        SceneMs = Built.Ms;
    }
    if (RO.Camera.empty())
    {
        if (FromFile)
        {
            // Look at the scene's cube from above, front left (as the built-in objects).
            sbr_scene_info I{};
            Check(SBR_GetSceneInfo(Scene, &I), "SBR_GetSceneInfo");
            const double Side = I.VoxelSize * std::ldexp(1.0, static_cast<int>(I.MaxDepth));
            const double C[3] = {I.Origin.X + Side / 2, I.Origin.Y + Side / 2, I.Origin.Z + Side / 2};
            const double D[3] = {0.75, 0.45, -0.95};
            for (int K = 0; K < 3; ++K)
            {
                Cam[K] = C[K] + D[K] * Side;
                Cam[3 + K] = C[K];
            }
        }
        else DefaultCamera(SO.Name, Cam);
    }
    else
    {
        const size_t Count = std::count(RO.Camera.begin(), RO.Camera.end(), ',') == 8 ? 9 : 6;
        std::vector<double> C = ParseList(RO.Camera, ',', Count, "--camera");
        for (size_t I = 0; I < Count; ++I) Cam[I] = C[I];
    }

    sbr_view_data View{};
    View.Width = W;
    View.Height = H;
    View.FovY = RO.FovDeg * 3.14159265358979323846 / 180.0;
    Check(SBR_LookAt(&View, {Cam[0], Cam[1], Cam[2]}, {Cam[3], Cam[4], Cam[5]}, {Cam[6], Cam[7], Cam[8]}), "--camera");

    sbr_render_options Options{};
    Options.Shading = kShadings.at(RO.Shading);
    Options.LodPixels = RO.LodPixels;
    Options.Threads = SO.Threads;
    std::vector<uint8_t> Pixels(size_t(W) * H * 4);
    bool OnGpu = false;
    if (!RO.Cpu)
    {
        std::string Why;
        OnGpu = RenderGpu(Scene, View, Options, Pixels.data(), Why);
        if (!OnGpu && RO.Gpu) throw CliError("--gpu: " + Why);
        if (!OnGpu) std::printf("gpu: not available (%s); rendering on the CPU\n", Why.c_str());
    }
    sbr_render_stats RS{};
    double RenderMs = 0;
    if (!OnGpu)
    {
        auto Start = std::chrono::steady_clock::now();
        Check(SBR_RenderImageCPU(Scene, &View, &Options, Pixels.data(), nullptr, &RS), "SBR_RenderImageCPU");
        RenderMs = MsSince(Start);
    }

    EnsureParent(Out);
    Check(SBR_WritePNG(Out.c_str(), Pixels.data(), W, H), "SBR_WritePNG");

    const sbr_scene_stats S = Stats(Scene);
    sbr_scene_info SI{};
    Check(SBR_GetSceneInfo(Scene, &SI), "SBR_GetSceneInfo");
    std::printf("wrote %s (%ux%u, %s shading, %s)\n", Out.c_str(), W, H, RO.Shading.c_str(), OnGpu ? "GPU" : "CPU");
    std::printf("scene %s depth %u: %llu voxels, %llu nodes, %s, %s %.1f ms\n",
                FromFile ? RO.Files[0].c_str() : SO.Name.c_str(), SI.MaxDepth,
                static_cast<unsigned long long>(S.Voxels), static_cast<unsigned long long>(S.Nodes),
                FormatBytes(S.TotalBytes).c_str(), FromFile ? "load" : "build", SceneMs);
    if (!OnGpu)
        std::printf("render (cpu): %llu rays, %llu hits, %.1f ms\n", static_cast<unsigned long long>(RS.Rays),
                    static_cast<unsigned long long>(RS.Hits), RenderMs);
    return 0;
}

struct EditOptions
{
    std::string In, Out;
    std::string Brush = "sphere", Op = "add";
    std::string Centre, Min, Max, Colour;
    double Radius = 0;
    uint32_t Threads = 0;
};

// "RRGGBB" (hex, an optional leading '#') to RGBA8 with R in the low byte and alpha 255.
uint32_t ParseColour(const std::string& Text)
{
    std::string H = !Text.empty() && Text[0] == '#' ? Text.substr(1) : Text;
    if (H.size() != 6 || !std::all_of(H.begin(), H.end(), [](char C) { return std::isxdigit(static_cast<unsigned char>(C)) != 0; }))
        throw CliError("--colour: expected RRGGBB in hexadecimal, got '" + Text + "'");
    const uint32_t V = static_cast<uint32_t>(std::stoul(H, nullptr, 16));
    return ((V >> 16) & 0xFFu) | (V & 0xFF00u) | ((V & 0xFFu) << 16) | 0xFF000000u;
}

// Applies one brush (SBR_ApplyBrush, voxel coordinates) to a scene file and saves the result
// atomically (OUT may be IN: it is replaced only once the new file is complete).
int Edit(const EditOptions& EO)
{
    sbr_brush B{};
    B.Op = EO.Op == "add" ? SBR_BRUSH_ADD : EO.Op == "remove" ? SBR_BRUSH_REMOVE : SBR_BRUSH_PAINT;
    if (EO.Brush == "sphere")
    {
        if (EO.Centre.empty() || !(EO.Radius > 0)) throw CliError("--brush sphere needs --center x,y,z and --radius R > 0");
        if (!EO.Min.empty() || !EO.Max.empty()) throw CliError("--min/--max are for --brush box");
        const std::vector<double> C = ParseList(EO.Centre, ',', 3, "--center");
        B.Shape = SBR_BRUSH_SPHERE;
        B.Centre = {C[0], C[1], C[2]};
        B.Radius = EO.Radius;
    }
    else
    {
        if (EO.Min.empty() || EO.Max.empty()) throw CliError("--brush box needs --min x,y,z and --max x,y,z");
        if (!EO.Centre.empty() || EO.Radius != 0) throw CliError("--center/--radius are for --brush sphere");
        const std::vector<double> Lo = ParseList(EO.Min, ',', 3, "--min"), Hi = ParseList(EO.Max, ',', 3, "--max");
        double C[3], H[3];
        for (int K = 0; K < 3; ++K)
        {
            if (Lo[K] != std::floor(Lo[K]) || Hi[K] != std::floor(Hi[K]) || Hi[K] < Lo[K])
                throw CliError("--min/--max: whole voxel coordinates with min <= max on every axis, got '" + EO.Min +
                               "' and '" + EO.Max + "'");
            // Voxels Lo..Hi inclusive: their centres lie within Hi - Lo + 1 over 2 of the box centre.
            C[K] = (Lo[K] + Hi[K] + 1) / 2;
            H[K] = (Hi[K] - Lo[K] + 1) / 2;
        }
        B.Shape = SBR_BRUSH_BOX;
        B.Centre = {C[0], C[1], C[2]};
        B.HalfExtent = {H[0], H[1], H[2]};
    }
    if (!EO.Colour.empty())
    {
        if (B.Op == SBR_BRUSH_REMOVE) throw CliError("--colour is for --op add or paint");
        B.Colour = ParseColour(EO.Colour);
    }
    else if (B.Op == SBR_BRUSH_PAINT)
        throw CliError("--op paint needs --colour RRGGBB");
    const std::string E = Extension(EO.In);
    if (E != ".svo" && E != ".vox") throw CliError(EO.In + ": edit reads .svo or .vox scenes");
    OwnedScene S;
    LoadScene(EO.In, 0, false, EO.Threads, false, S);
    uint64_t Changed = 0;
    auto Start = std::chrono::steady_clock::now();
    Check(SBR_ApplyBrush(S.Scene, &B, &Changed), "SBR_ApplyBrush");
    const double EditMs = MsSince(Start);
    Start = std::chrono::steady_clock::now();
    SaveScene(S.Scene, EO.Out);
    const double SaveMs = MsSince(Start);
    const sbr_scene_stats St = Stats(S.Scene);
    std::printf("%s %s: %llu voxels changed; wrote %s: %llu voxels\n", EO.Brush.c_str(), EO.Op.c_str(),
                static_cast<unsigned long long>(Changed), EO.Out.c_str(), static_cast<unsigned long long>(St.Voxels));
    std::printf("time: load %.1f ms, edit %.1f ms, save %.1f ms\n", S.Ms, EditMs, SaveMs);
    return 0;
}

// Header, statistics and validation of a scene file (or any readable scene).
int InfoFile(const std::string& Path, uint32_t Threads)
{
    const auto U = [](uint64_t V) { return static_cast<unsigned long long>(V); };
    std::printf("file             %s\n", Path.c_str());
    if (Extension(Path) == ".svo")
    {
        sbr_scene_file_info F{};
        Check(SBR_ReadSceneFileInfo(Path.c_str(), &F), "header");
        std::printf("format version   %u\n", F.FormatVersion);
        std::printf("file bytes       %llu (%s)\n", U(F.FileBytes), FormatBytes(F.FileBytes).c_str());
        std::printf("entries/block    %u\n", F.EntriesPerBlock);
        std::printf("depth            %u (%u voxels per axis)\n", F.MaxDepth, 1u << F.MaxDepth);
        std::printf("scale exponent   %d\n", F.ScaleExponent);
        std::printf("origin           %g, %g, %g\n", F.Origin.X, F.Origin.Y, F.Origin.Z);
        std::printf("voxel size       %g\n", F.VoxelSize);
        std::printf("attributes       %s%s\n", F.HasColour ? "colour " : "", F.HasNormal ? "normal" : "");
        std::printf("blocks           %u\n", F.Blocks);
        std::printf("nodes            %llu\n", U(F.Nodes));
        std::printf("far pointers     %llu\n", U(F.FarPtrs));
        std::printf("attr records     %llu\n", U(F.AttrRecords));
    }
    OwnedScene S;
    try
    {
        LoadScene(Path, 0, false, Threads, false, S);
    }
    catch (const CliError&)
    {
        std::printf("validation       FAILED\n");
        throw;
    }
    const sbr_scene_stats St = Stats(S.Scene);
    std::printf("voxels           %llu\n", U(St.Voxels));
    std::printf("leaves           %llu\n", U(St.Leaves));
    std::printf("memory bytes     %llu (%s)\n", U(St.TotalBytes), FormatBytes(St.TotalBytes).c_str());
    if (St.Voxels) std::printf("bytes per voxel  %.3f (in memory)\n", double(St.TotalBytes) / double(St.Voxels));
    std::printf("load ms          %.1f\n", S.Ms);
    Check(SBR_ValidateScene(S.Scene), "validation");
    std::printf("validation       ok (checksums, sizes, structure)\n");
    return 0;
}

int Info(const SceneOptions& SO)
{
    BuiltScene Scene;
    BuildScene(SO, Scene);
    sbr_scene_info I{};
    Check(SBR_GetSceneInfo(Scene.Scene, &I), "SBR_GetSceneInfo");
    const sbr_scene_stats S = Stats(Scene.Scene);
    const auto U = [](uint64_t V) { return static_cast<unsigned long long>(V); };
    std::printf("scene            %s\n", SO.Name.c_str());
    std::printf("depth            %u (%u voxels per axis)\n", I.MaxDepth, 1u << I.MaxDepth);
    std::printf("voxel size       %g\n", I.VoxelSize);
    std::printf("attributes       %s%s\n", I.HasColour ? "colour " : "", I.HasNormal ? "normal" : "");
    std::printf("entries/block    %u\n", I.EntriesPerBlock);
    std::printf("voxels           %llu\n", U(S.Voxels));
    std::printf("leaves           %llu\n", U(S.Leaves));
    std::printf("nodes            %llu\n", U(S.Nodes));
    std::printf("blocks           %llu\n", U(S.Blocks));
    std::printf("far pointers     %llu\n", U(S.FarPtrs));
    std::printf("geometry bytes   %llu (%s)\n", U(S.GeometryBytes), FormatBytes(S.GeometryBytes).c_str());
    std::printf("attribute bytes  %llu (%s)\n", U(S.AttributeBytes), FormatBytes(S.AttributeBytes).c_str());
    std::printf("total bytes      %llu (%s)\n", U(S.TotalBytes), FormatBytes(S.TotalBytes).c_str());
    if (S.Voxels) std::printf("bytes per voxel  %.3f\n", double(S.TotalBytes) / double(S.Voxels));
    std::printf("build ms         %.1f\n", Scene.Ms);
    return 0;
}

void AddSceneOptions(CLI::App* Cmd, SceneOptions& O)
{
    std::vector<std::string> Names;
    for (const auto& Kv : kScenes) Names.push_back(Kv.first);
    Cmd->add_option("--scene", O.Name, "Built-in scene")->check(CLI::IsMember(Names))->capture_default_str();
    Cmd->add_option_function<uint32_t>(
           "--depth", [&O](const uint32_t& D) { O.Depth = D; O.DepthGiven = true; },
           "Tree depth: 2^D voxels per axis (built-in scenes, default 9; meshes: required)")
        ->check(CLI::Range(1u, static_cast<unsigned>(SBR_MAX_DEPTH)));
    Cmd->add_option("--seed", O.Seed, "Terrain seed")->capture_default_str();
    Cmd->add_option("--threads", O.Threads, "Worker threads for building and rendering (0: all)")
        ->capture_default_str();
}

} // namespace

int main(int Argc, char** Argv)
{
    CLI::App App{"Sabre: sparse voxel octree scenes", "sabre"};
    App.require_subcommand(1);
    App.set_version_flag("--version", [] {
        const uint32_t V = SBR_GetVersion();
        return "sabre " + std::to_string(V / 10000) + "." + std::to_string(V / 100 % 100) + "." +
               std::to_string(V % 100);
    });

    SceneOptions RenderScene, InfoScene;
    RenderOptions RO;
    CLI::App* RenderCmd = App.add_subcommand(
        "render", "Ray cast a scene file (.svo, .vox, .glb) or a built-in scene into a PNG:\n"
                  "  sabre render IN.svo OUT.png   or   sabre render OUT.png --scene terrain");
    RenderCmd->add_option("files", RO.Files, "[IN.(svo|vox|glb)] OUT.png")->required()->expected(1, 2);
    RenderCmd->add_flag("--solid", RO.Solid, "Meshes: fill closed meshes");
    AddSceneOptions(RenderCmd, RenderScene);
    RenderCmd->add_option("--size", RO.Size, "Image size WxH")->capture_default_str();
    RenderCmd->add_option("--camera", RO.Camera,
                          "Eye, target and optional up: ex,ey,ez,tx,ty,tz[,ux,uy,uz] (default: per scene)");
    RenderCmd->add_option("--fov", RO.FovDeg, "Vertical field of view in degrees")
        ->check(CLI::Range(1.0, 179.0))
        ->capture_default_str();
    RenderCmd->add_option("--shading", RO.Shading, "Shading mode")
        ->check(CLI::IsMember({"full", "depth", "normals"}))
        ->capture_default_str();
    CLI::Option* GpuFlag = RenderCmd->add_flag("--gpu", RO.Gpu, "Render on the GPU (OpenGL 4.5 compute, headless EGL); fail if unavailable");
    RenderCmd->add_flag("--cpu", RO.Cpu, "Render with the CPU ray caster")->excludes(GpuFlag);
    RenderCmd->add_option("--lod", RO.LodPixels, "Level of detail: stop at cells below this many pixels (0: off)")
        ->check(CLI::Range(0.0, 1e6))
        ->capture_default_str();

    std::string InfoIn;
    CLI::App* InfoCmd = App.add_subcommand(
        "info", "Print a scene file's header, statistics and validation result (sabre info IN.svo),\n"
                "or a built-in scene's statistics (sabre info --scene sphere)");
    InfoCmd->add_option("in", InfoIn, "Scene file (.svo, .vox)");
    AddSceneOptions(InfoCmd, InfoScene);

    VoxelizeOptions VO;
    CLI::App* VoxCmd = App.add_subcommand(
        "voxelize", "Voxelise a mesh (.glb, .gltf) or convert a scene (.vox, .svo) into OUT.svo or OUT.vox");
    VoxCmd->add_option("in", VO.In, "Input: .glb, .gltf, .vox or .svo")->required();
    VoxCmd->add_option("out", VO.Out, "Output: .svo or .vox")->required();
    VoxCmd->add_option("--depth", VO.Depth, "Meshes: 2^D voxels along the longest side")
        ->check(CLI::Range(1u, static_cast<unsigned>(SBR_MAX_DEPTH)));
    VoxCmd->add_flag("--solid", VO.Solid, "Meshes: also fill the inside of closed meshes");
    VoxCmd->add_option("--threads", VO.Threads, "Worker threads (0: all)")->capture_default_str();

    EditOptions EO;
    CLI::App* EditCmd = App.add_subcommand(
        "edit", "Apply a brush to a scene file (voxel coordinates; voxel (i,j,k) spans [i,i+1) x [j,j+1) x [k,k+1)):\n"
                "  sabre edit IN.svo OUT.svo --brush sphere --op add --center 64,64,64 --radius 10 --colour ff8000\n"
                "  sabre edit IN.svo OUT.svo --brush box --op remove --min 0,0,0 --max 31,31,31\n"
                "OUT (.svo or .vox) is written atomically; it may be IN.");
    EditCmd->add_option("in", EO.In, "Input scene: .svo or .vox")->required();
    EditCmd->add_option("out", EO.Out, "Output scene: .svo or .vox")->required();
    EditCmd->add_option("--brush", EO.Brush, "Brush shape")->check(CLI::IsMember({"sphere", "box"}))->capture_default_str();
    EditCmd->add_option("--op", EO.Op, "add: fill, remove: carve, paint: recolour occupied voxels")
        ->check(CLI::IsMember({"add", "remove", "paint"}))
        ->capture_default_str();
    EditCmd->add_option("--center,--centre", EO.Centre, "Sphere: centre x,y,z in voxel units (a voxel's centre is i+0.5)");
    EditCmd->add_option("--radius", EO.Radius, "Sphere: radius in voxels (voxels whose centre lies within it)");
    EditCmd->add_option("--min", EO.Min, "Box: first voxel x,y,z (inclusive)");
    EditCmd->add_option("--max", EO.Max, "Box: last voxel x,y,z (inclusive)");
    EditCmd->add_option("--colour,--color", EO.Colour, "Add or paint: colour RRGGBB (hex; add default: white)");
    EditCmd->add_option("--threads", EO.Threads, "Worker threads for loading (0: all)")->capture_default_str();

    std::vector<std::string> BenchArgs;
    CLI::App* BenchCmd = App.add_subcommand("bench", "Run sabre_bench (bench/WORKLOADS.md) with the given arguments");
    BenchCmd->add_option("args", BenchArgs, "Arguments for sabre_bench (after --)");
    BenchCmd->allow_extras();

    try
    {
        App.parse(Argc, Argv);
    }
    catch (const CLI::Success& E)
    {
        return App.exit(E); // --help, --version
    }
    catch (const CLI::ParseError& E)
    {
        std::fprintf(stderr, "sabre: %s (see sabre --help)\n", E.what());
        return 2;
    }

    try
    {
        if (RenderCmd->parsed()) return Render(RenderScene, RO);
        if (VoxCmd->parsed()) return Voxelize(VO);
        if (EditCmd->parsed()) return Edit(EO);
        if (BenchCmd->parsed())
        {
            // sabre_bench sits next to this executable.
            std::error_code Ec;
            std::filesystem::path Self = std::filesystem::read_symlink("/proc/self/exe", Ec);
            std::string Bench = (Self.parent_path() / "sabre_bench").string();
            std::vector<std::string> All = BenchArgs;
            for (const std::string& E : BenchCmd->remaining()) All.push_back(E);
            std::vector<char*> Args{const_cast<char*>(Bench.c_str())};
            for (std::string& A : All) Args.push_back(const_cast<char*>(A.c_str()));
            Args.push_back(nullptr);
            ::execv(Bench.c_str(), Args.data());
            throw CliError("cannot run " + Bench + ": " + std::strerror(errno));
        }
        if (!InfoIn.empty()) return InfoFile(InfoIn, InfoScene.Threads);
        return Info(InfoScene);
    }
    catch (const std::bad_alloc&)
    {
        std::fprintf(stderr, "sabre: out of memory\n");
    }
    catch (const std::exception& E)
    {
        std::fprintf(stderr, "sabre: %s\n", E.what());
    }
    return 1;
}
