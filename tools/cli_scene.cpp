// The built-in scenes, reading and writing scene files, and the small parsers the commands share.
#include "cli.h"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <sstream>

#include <unistd.h>

namespace cli {
namespace {

enum class SceneKind { Terrain, Sphere, Shell, Box };

const std::map<std::string, SceneKind> kScenes = {
    {"terrain", SceneKind::Terrain}, {"sphere", SceneKind::Sphere}, {"shell", SceneKind::Shell}, {"box", SceneKind::Box}};

} // namespace

std::string Prefixed(const char* Call, const std::string& Message)
{
    const std::string Prefix = std::string(Call) + ": ";
    if (Message.compare(0, Prefix.size(), Prefix) == 0) return Message;
    return Prefix + Message;
}

void Check(sbr_result Result, const char* Call)
{
    if (Result == SBR_OK) return;
    std::string Message = SBR_GetLastError();
    if (Message.empty()) Message = SBR_ResultString(Result);
    // The library's memory budget is the tool's --max-memory, and its MaxDepth the tool's --depth.
    if (Message.find(".MaxMemoryBytes") != std::string::npos)
    {
        const std::string Depth = "use a MaxDepth of ";
        if (const size_t At = Message.find(Depth); At != std::string::npos) Message.replace(At, Depth.size(), "use --depth ");
        Message += " (sabre: --max-memory BYTES)";
    }
    throw CliError(Prefixed(Call, Message));
}

// Peak bytes a build of a built-in scene takes: the surface scenes hold about K * 4^D bytes at their
// peak (the build's working set and the finished scene), measured at depths 8 to 11 (sphere 113,
// shell 163, terrain 217 bytes per 4^D at depth 11) and rounded up by about a tenth; the box's faces
// merge into coarse leaves, so its size does not grow with the depth. Plus the process's own base.
double EstimateBuildBytes(const std::string& Name, uint32_t Depth)
{
    double K = 0;
    switch (kScenes.at(Name))
    {
    case SceneKind::Sphere: K = 125; break;
    case SceneKind::Shell: K = 180; break;
    case SceneKind::Terrain: K = 240; break;
    case SceneKind::Box: K = 0; break;
    }
    return K * std::ldexp(1.0, 2 * int(Depth)) + 32.0 * 1024 * 1024;
}

void BuildScene(const SceneOptions& O, BuiltScene& Out)
{
    // With --max-memory, the tool's own estimate of the peak names a depth that fits; without it the
    // library holds the build to the machine's available memory (its estimate refuses what cannot
    // fit before the build).
    const uint64_t Limit = O.MaxMemory;
    const double Need = EstimateBuildBytes(O.Name, O.Depth);
    if (Limit && Need > double(Limit))
    {
        uint32_t Fits = O.Depth;
        while (Fits > 1 && EstimateBuildBytes(O.Name, Fits) > double(Limit)) --Fits;
        const std::string Smaller = EstimateBuildBytes(O.Name, Fits) <= double(Limit)
                                        ? "use --depth " + std::to_string(Fits) + " or less"
                                        : "even --depth 1 needs about " +
                                              FormatBytes(uint64_t(EstimateBuildBytes(O.Name, 1)));
        throw CliError("--scene " + O.Name + " --depth " + std::to_string(O.Depth) + " needs about " +
                       FormatBytes(uint64_t(std::min(Need, 1.8e19))) + " (an estimate), more than the " +
                       FormatBytes(Limit) + " allowed by --max-memory: " + Smaller +
                       ", or raise the limit with --max-memory BYTES");
    }
    const double N = std::ldexp(1.0, static_cast<int>(O.Depth));
    sbr_scene_desc Desc{};
    Desc.MaxDepth = O.Depth;
    Desc.Threads = O.Threads;
    Desc.MaxMemoryBytes = O.MaxMemory; // the library holds the build to it (0: the memory available)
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
        Out.Box.Colour = SBR_ColourFromSRGB(sbrv3{0.85f, 0.55f, 0.3f}); // orange, as it shows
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
    else if (Bytes < (uint64_t(10) << 30)) std::snprintf(Buf, sizeof Buf, "%.1f MiB", Bytes / (1024.0 * 1024.0));
    else if (Bytes < (uint64_t(10) << 40)) std::snprintf(Buf, sizeof Buf, "%.1f GiB", Bytes / 1073741824.0);
    else std::snprintf(Buf, sizeof Buf, "%.1f TiB", Bytes / 1099511627776.0);
    return Buf;
}

sbr_scene_stats Stats(const sbr_svo* Scene)
{
    sbr_scene_stats S{};
    Check(SBR_GetSceneStats(Scene, &S), "SBR_GetSceneStats");
    return S;
}

std::string Extension(const std::string& Path)
{
    std::string E = std::filesystem::path(Path).extension().string();
    for (char& C : E) C = char(std::tolower(static_cast<unsigned char>(C)));
    return E;
}

namespace {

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

} // namespace

void LoadScene(const std::string& Path, uint32_t Depth, bool Solid, uint32_t Threads, bool ShowProgress, OwnedScene& Out,
               uint64_t MaxVoxels, uint64_t MaxMemory)
{
    const std::string E = Extension(Path);
    std::error_code Ec;
    if (std::filesystem::is_directory(Path, Ec)) throw CliError(Path + ": is a directory, not a scene file");
    auto Start = std::chrono::steady_clock::now();
    if (E == ".svo")
    {
        sbr_load_options L{};
        L.MaxMemoryBytes = MaxMemory;
        Check(SBR_LoadScene(Path.c_str(), &L, &Out.Scene), "load");
    }
    else if (E == ".vox")
    {
        sbr_vox_options O{};
        O.Threads = Threads;
        O.DeriveNormals = 1; // flat slopes shade flat, not as stripes
        O.Material = MeshImport().Material ? 1u : 0u;
        Check(SBR_ImportVoxFile(Path.c_str(), &O, &Out.Scene), "import");
    }
    else if (E == ".glb" || E == ".gltf")
    {
#if defined(SABRE_HAVE_GLB_IMPORT)
        if (!Depth) throw CliError(Path + ": meshes need --depth D (2^D voxels along the longest side)");
        sbr_import_options O{};
        O.Flags = (Solid ? uint32_t(SBR_IMPORT_SOLID) : 0u) | (MeshImport().Material ? uint32_t(SBR_IMPORT_MATERIAL) : 0u);
        O.Threads = Threads;
        O.MaxVoxels = MaxVoxels;
        O.MaxMemoryBytes = MaxMemory;
        O.AllowOutsideURIs = MeshImport().AllowOutsideURIs ? 1u : 0u;
        if (!MeshImport().Bounds.empty())
        {
            const std::vector<double> B = ParseList(MeshImport().Bounds, ',', 6, "--bounds");
            O.Flags |= uint32_t(SBR_IMPORT_BOUNDS);
            O.BoundsMin = sbr_dvec3{B[0], B[1], B[2]};
            O.BoundsMax = sbr_dvec3{B[3], B[4], B[5]};
        }
        sbr_import_stats Stats{};
        O.OutStats = &Stats;
        int Last = -1;
        if (ShowProgress && ::isatty(2))
        {
            O.Progress = Progress;
            O.ProgressUserData = &Last;
        }
        const sbr_result R = SBR_ImportGLBFile(Path.c_str(), Depth, &O, &Out.Scene);
        if (R != SBR_OK && std::strstr(SBR_GetLastError(), "sbr_import_options.MaxVoxels"))
            throw CliError(Prefixed("import", SBR_GetLastError()) + "; raise the limit with --max-voxels N");
        Check(R, "import");
        if (Stats.Warnings)
        {
            std::string W = Stats.WarningText;
            const std::string Api = "SBR_IMPORT_BOUNDS and BoundsMin/BoundsMax around the part wanted (sabre: --bounds)";
            if (size_t At = W.find(Api); At != std::string::npos)
            {
                char Box[200];
                std::snprintf(Box, sizeof Box, "--bounds %g,%g,%g,%g,%g,%g", Stats.CoreMin.X, Stats.CoreMin.Y,
                              Stats.CoreMin.Z, Stats.CoreMax.X, Stats.CoreMax.Y, Stats.CoreMax.Z);
                W.replace(At, Api.size(), std::string(Box) + " (or another box around the part wanted)");
            }
            std::fprintf(stderr, "warning: %s: %s\n", Path.c_str(), W.c_str());
        }
#else
        (void)Depth;
        (void)MaxVoxels;
        (void)MaxMemory;
        (void)Solid;
        (void)ShowProgress;
        throw CliError(Path + ": mesh import (.glb, .gltf) is not available in this build of Sabre");
#endif
    }
    else
        throw CliError(Path + ": unknown input type '" + E + "' (expected .svo, .vox, .glb or .gltf)");
    Out.Ms = MsSince(Start);
}

ImportSettings& MeshImport()
{
    static ImportSettings S;
    return S;
}

void AddImportOptions(CLI::App* Cmd)
{
    Cmd->add_flag("--allow-outside-uris", MeshImport().AllowOutsideURIs,
                  "Meshes: let a .gltf read buffers and images outside its own folder (absolute paths, '..', links)");
    Cmd->add_option("--bounds", MeshImport().Bounds,
                    "Meshes: voxelise only the box x0,y0,z0,x1,y1,z1 (world units; clips far outlier vertices)");
}

void EnsureParent(const std::string& Out)
{
    std::filesystem::path Path(Out);
    if (!Path.has_parent_path()) return;
    const std::filesystem::path Dir = Path.parent_path();
    std::error_code Ec;
    const std::filesystem::file_status St = std::filesystem::status(Dir, Ec);
    if (St.type() == std::filesystem::file_type::not_found)
        throw CliError(Out + ": the folder " + Dir.string() + " does not exist (create it first)");
    if (Ec) throw CliError(Out + ": cannot use the folder " + Dir.string() + ": " + Ec.message());
    if (!std::filesystem::is_directory(St)) throw CliError(Out + ": " + Dir.string() + " is not a folder");
}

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

bool ParseWhole(const std::string& Text, unsigned long long& Out)
{
    if (Text.empty() || Text.size() > 19) return false; // 19 digits always fit in 64 bits
    unsigned long long V = 0;
    for (char C : Text)
    {
        if (C < '0' || C > '9') return false;
        V = V * 10 + unsigned(C - '0');
    }
    Out = V;
    return true;
}

CLI::Validator WholeNumber(unsigned long long Min, unsigned long long Max)
{
    const std::string Range = Max == ~0ull ? std::to_string(Min) + " or more" : std::to_string(Min) + ".." + std::to_string(Max);
    return CLI::Validator(
        [Min, Max, Range](std::string& Text) -> std::string {
            unsigned long long V = 0;
            if (!ParseWhole(Text, V)) return "'" + Text + "' is not a whole number (expected " + Range + ")";
            if (V < Min || V > Max) return Text + " is not in " + Range;
            return std::string();
        },
        Range);
}

void AddMaxVoxelsOption(CLI::App* Cmd, uint64_t& MaxVoxels)
{
    Cmd->add_option("--max-voxels", MaxVoxels,
                    "Meshes: refuse an import of more voxels than this (sbr_import_options.MaxVoxels; default 2^28)")
        ->check(WholeNumber(1, UINT64_MAX));
}

void AddSceneOptions(CLI::App* Cmd, SceneOptions& O)
{
    std::vector<std::string> Names;
    for (const auto& Kv : kScenes) Names.push_back(Kv.first);
    Cmd->add_option("--scene", O.Name, "Built-in scene")->check(CLI::IsMember(Names))->capture_default_str();
    Cmd->add_option_function<uint32_t>(
           "--depth", [&O](const uint32_t& D) { O.Depth = D; O.DepthGiven = true; },
           "Tree depth: 2^D voxels per axis (built-in scenes, default 9; meshes: required)")
        ->check(WholeNumber(1, SBR_MAX_DEPTH));
    AddMaxVoxelsOption(Cmd, O.MaxVoxels);
    Cmd->add_option("--max-memory", O.MaxMemory,
                    "The byte budget of building, importing or loading the scene (default: the memory available); "
                    "built-in scenes estimated to need more are refused before the build")
        ->check(WholeNumber(1, UINT64_MAX));
    Cmd->add_option("--seed", O.Seed, "Terrain seed")->capture_default_str();
    Cmd->add_option("--threads", O.Threads, "Worker threads for building and rendering (0: all)")
        ->capture_default_str();
}

} // namespace cli
