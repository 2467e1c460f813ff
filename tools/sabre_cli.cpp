// The `sabre` command line: builds the built-in scenes and renders them with the CPU ray caster.
// Uses only the public C API (include/sabre/sabre.h).
#include <sabre/sabre.h>

#include <CLI/CLI.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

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
};

// A built-in scene over the unit cube. The sampler parameters must outlive the build.
struct BuiltScene
{
    sbr_sphere_params Sphere{};
    sbr_box_params Box{};
    sbr_terrain_params Terrain{};
    sbr_svo* Scene = nullptr;
    double BuildMs = 0;

    BuiltScene() = default;
    BuiltScene(const BuiltScene&) = delete;
    BuiltScene& operator=(const BuiltScene&) = delete;
    ~BuiltScene() { SBR_DestroyScene(Scene); }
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
    Out.BuildMs = MsSince(Start);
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

struct RenderOptions
{
    std::string Out;
    std::string Size = "640x360";
    std::string Camera; // empty: the scene's default
    double FovDeg = 60;
    std::string Shading = "full";
    double LodPixels = 0;
};

int Render(const SceneOptions& SO, const RenderOptions& RO)
{
    std::vector<double> Size = ParseList(RO.Size, 'x', 2, "--size");
    for (double V : Size)
        if (V < 1 || V > 16384 || V != std::floor(V))
            throw CliError("--size: width and height must be whole numbers in 1..16384, got '" + RO.Size + "'");
    const uint32_t W = static_cast<uint32_t>(Size[0]), H = static_cast<uint32_t>(Size[1]);
    double Cam[6];
    if (RO.Camera.empty()) DefaultCamera(SO.Name, Cam);
    else
    {
        std::vector<double> C = ParseList(RO.Camera, ',', 6, "--camera");
        for (int I = 0; I < 6; ++I) Cam[I] = C[I];
    }

    BuiltScene Scene;
    BuildScene(SO, Scene);

    sbr_view_data View{};
    View.Width = W;
    View.Height = H;
    View.FovY = RO.FovDeg * 3.14159265358979323846 / 180.0;
    Check(SBR_LookAt(&View, {Cam[0], Cam[1], Cam[2]}, {Cam[3], Cam[4], Cam[5]}, {0, 1, 0}), "SBR_LookAt");

    sbr_render_options Options{};
    Options.Shading = kShadings.at(RO.Shading);
    Options.LodPixels = RO.LodPixels;
    Options.Threads = SO.Threads;
    std::vector<uint8_t> Pixels(size_t(W) * H * 4);
    sbr_render_stats RS{};
    auto Start = std::chrono::steady_clock::now();
    Check(SBR_RenderImageCPU(Scene.Scene, &View, &Options, Pixels.data(), nullptr, &RS), "SBR_RenderImageCPU");
    const double RenderMs = MsSince(Start);

    std::filesystem::path Path(RO.Out);
    if (Path.has_parent_path())
    {
        std::error_code Ec;
        std::filesystem::create_directories(Path.parent_path(), Ec);
        if (Ec) throw CliError("cannot create " + Path.parent_path().string() + ": " + Ec.message());
    }
    Check(SBR_WritePNG(RO.Out.c_str(), Pixels.data(), W, H), "SBR_WritePNG");

    const sbr_scene_stats S = Stats(Scene.Scene);
    std::printf("wrote %s (%ux%u, %s shading)\n", RO.Out.c_str(), W, H, RO.Shading.c_str());
    std::printf("scene %s depth %u: %llu voxels, %llu nodes, %s, build %.1f ms\n", SO.Name.c_str(), SO.Depth,
                static_cast<unsigned long long>(S.Voxels), static_cast<unsigned long long>(S.Nodes),
                FormatBytes(S.TotalBytes).c_str(), Scene.BuildMs);
    std::printf("render: %llu rays, %llu hits, %.1f ms\n", static_cast<unsigned long long>(RS.Rays),
                static_cast<unsigned long long>(RS.Hits), RenderMs);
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
    std::printf("build ms         %.1f\n", Scene.BuildMs);
    return 0;
}

void AddSceneOptions(CLI::App* Cmd, SceneOptions& O)
{
    std::vector<std::string> Names;
    for (const auto& Kv : kScenes) Names.push_back(Kv.first);
    Cmd->add_option("--scene", O.Name, "Built-in scene")->check(CLI::IsMember(Names))->capture_default_str();
    Cmd->add_option("--depth", O.Depth, "Tree depth: 2^D voxels per axis")
        ->check(CLI::Range(1u, static_cast<unsigned>(SBR_MAX_DEPTH)))
        ->capture_default_str();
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
    CLI::App* RenderCmd = App.add_subcommand("render", "Build a built-in scene and ray cast it into a PNG");
    RenderCmd->add_option("out", RO.Out, "Output PNG file")->required();
    AddSceneOptions(RenderCmd, RenderScene);
    RenderCmd->add_option("--size", RO.Size, "Image size WxH")->capture_default_str();
    RenderCmd->add_option("--camera", RO.Camera, "Eye and target: ex,ey,ez,tx,ty,tz (default: per scene)");
    RenderCmd->add_option("--fov", RO.FovDeg, "Vertical field of view in degrees")
        ->check(CLI::Range(1.0, 179.0))
        ->capture_default_str();
    RenderCmd->add_option("--shading", RO.Shading, "Shading mode")
        ->check(CLI::IsMember({"full", "depth", "normals"}))
        ->capture_default_str();
    RenderCmd->add_option("--lod", RO.LodPixels, "Level of detail: stop at cells below this many pixels (0: off)")
        ->check(CLI::Range(0.0, 1e6))
        ->capture_default_str();

    CLI::App* InfoCmd = App.add_subcommand("info", "Build a built-in scene and print its statistics");
    AddSceneOptions(InfoCmd, InfoScene);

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
