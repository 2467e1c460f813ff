// What the commands of the `sabre` command line share: errors, the built-in scenes, reading and
// writing scene files, option parsing, and each command's options and entry points (one file per
// command group: cli_render.cpp, cli_edit.cpp, cli_convert.cpp). Public C API only.
#pragma once

#include <sabre/sabre.h>

#include <chrono>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace CLI {
class App;
class Validator;
}

namespace cli {

// Thrown for any failure; main prints it as one line on stderr.
struct CliError : std::runtime_error
{
    using std::runtime_error::runtime_error;
};

// "Call: Message", or Message as it is when it already starts with "Call: " (the library's
// messages start with the name of the function that failed).
std::string Prefixed(const char* Call, const std::string& Message);

// Throws CliError(Prefixed(Call, <the library's message>)) unless Result is SBR_OK.
void Check(sbr_result Result, const char* Call);

inline double MsSince(std::chrono::steady_clock::time_point Start)
{
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - Start).count();
}

// ---- scenes ---------------------------------------------------------------------------------
struct SceneOptions
{
    std::string Name = "terrain";
    uint32_t Depth = 9;
    uint32_t Seed = 1;
    uint32_t Threads = 0;
    bool DepthGiven = false;
    uint64_t MaxVoxels = 0; // meshes: sbr_import_options.MaxVoxels (0: the library's default)
    uint64_t MaxMemory = 0; // the byte budget of the build, import or load (0: the memory available)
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

// The peak bytes the build of the built-in scene Name at Depth takes (a conservative estimate).
double EstimateBuildBytes(const std::string& Name, uint32_t Depth);

// Builds the built-in scene O.Name at O.Depth (timed: Out.Ms) within O.MaxMemory bytes (0: the memory
// available, as the library holds it). With O.MaxMemory, first refuses, with the estimate, the limit
// and a depth that fits, a build estimated to need more.
void BuildScene(const SceneOptions& O, BuiltScene& Out);

// Reads a scene: .svo (SBR_LoadScene), .vox (MagicaVoxel) or .glb/.gltf (voxelised at Depth, at
// most MaxVoxels voxels; 0: the library's default), within MaxMemory bytes (0: the memory available).
void LoadScene(const std::string& Path, uint32_t Depth, bool Solid, uint32_t Threads, bool ShowProgress, OwnedScene& Out,
               uint64_t MaxVoxels = 0, uint64_t MaxMemory = 0);

// How this run imports meshes (.glb, .gltf), set by the options AddImportOptions adds to a
// command; LoadScene applies them to every mesh it imports.
struct ImportSettings
{
    bool AllowOutsideURIs = false; // --allow-outside-uris
    std::string Bounds;            // --bounds x0,y0,z0,x1,y1,z1 (empty: the mesh's own bounds)
    bool Material = false;         // --material (sabre voxelize): a "material" channel and palette,
                                   // from the glTF materials or the .vox colour indices
};
ImportSettings& MeshImport();
// --allow-outside-uris and --bounds on a command that imports meshes.
void AddImportOptions(CLI::App* Cmd);

// Writes a scene: .svo (SBR_SaveScene, atomic) or .vox (MagicaVoxel) into an existing folder.
void SaveScene(const sbr_svo* Scene, const std::string& Path);

// Throws CliError naming the folder unless the folder of the output path Out exists (folders are
// never created: a mistyped path is an error, not a new directory tree).
void EnsureParent(const std::string& Out);

// ---- small helpers --------------------------------------------------------------------------
// Parses exactly Count numbers separated by Sep ("1.5,2,3" or "640x360").
std::vector<double> ParseList(const std::string& Text, char Sep, size_t Count, const char* What);
// "RRGGBB" (hexadecimal sRGB, an optional leading '#') as the linear colour the library stores;
// What names the option in the error.
sbrv3 ParseHexColour(const std::string& Text, const char* What);
std::string FormatBytes(uint64_t Bytes);
sbr_scene_stats Stats(const sbr_svo* Scene);
// The path's extension in lower case, with its dot (".svo").
std::string Extension(const std::string& Path);
// The file's size in bytes, 0 when it cannot be read.
uint64_t FileBytes(const std::string& Path);

// Text of decimal digits only, at most 19 of them, into Out.
bool ParseWhole(const std::string& Text, unsigned long long& Out);
// An option check: a whole number in Min..Max ("'abc' is not a whole number", "25 is not in 1..20").
CLI::Validator WholeNumber(unsigned long long Min, unsigned long long Max);
// --max-voxels N (mesh imports).
void AddMaxVoxelsOption(CLI::App* Cmd, uint64_t& MaxVoxels);

// --scene, --depth, --seed, --threads, --max-voxels and --max-memory on a command.
void AddSceneOptions(CLI::App* Cmd, SceneOptions& O);

// ---- commands -------------------------------------------------------------------------------
struct RenderOptions
{
    std::vector<std::string> Files; // [IN] OUT.png
    std::string Out;
    bool Solid = false;
    std::string Size = "640x360";
    std::string Camera; // empty: the occupied bounds framed from View
    std::string View = "iso";
    std::string UpAxis = "y";
    double FovDeg = 60;
    std::string Shading = "full";
    std::string Background; // RRGGBB (sRGB); empty: the shading's default
    std::string Light;      // x,y,z towards the key light; empty: the default
    double LodPixels = 0;
    bool Gpu = false, Cpu = false; // neither: the GPU when it works, else the CPU
};

CLI::App* AddRenderCommand(CLI::App& App, SceneOptions& SO, RenderOptions& RO);
int Render(const SceneOptions& SO, const RenderOptions& RO);

struct EditOptions
{
    std::string In, Out;
    std::string Brush = "sphere", Op = "add";
    std::string Centre, Min, Max, Colour;
    std::vector<std::string> Set; // NAME=V[,V...] per user channel
    double Radius = 0;
    uint32_t Threads = 0;
};

CLI::App* AddEditCommand(CLI::App& App, EditOptions& EO);
// Applies one brush (SBR_ApplyBrush, voxel coordinates) to a scene file and saves the result
// atomically (OUT may be IN: it is replaced only once the new file is complete).
int Edit(const EditOptions& EO);

struct VoxelizeOptions
{
    std::string In, Out;
    uint32_t Depth = 0;
    bool Solid = false;
    uint32_t Threads = 0;
    uint64_t MaxVoxels = 0; // meshes: sbr_import_options.MaxVoxels (0: the library's default)
};

CLI::App* AddVoxelizeCommand(CLI::App& App, VoxelizeOptions& VO);
int Voxelize(const VoxelizeOptions& VO);

CLI::App* AddInfoCommand(CLI::App& App, SceneOptions& SO, std::string& In);
// Header, statistics and validation of a scene file (or any readable scene; meshes are voxelised
// at SO.Depth, which they need).
int InfoFile(const std::string& Path, const SceneOptions& SO);
// Statistics of a built-in scene.
int Info(const SceneOptions& SO);

struct WorldOptions
{
    std::string Store, Generator, Region, Out, Camera, DepthDump;
    std::string Size = "640x360", Shading = "full";
    uint32_t Jobs = 1, TileLog2 = 0, Layers = 0, Threads = 0, Seed = 1, SceneSize = 0;
    int32_t Job = -1; // -1: all jobs (this process starts them when Jobs > 1)
    int64_t MinTileY = 0;
    uint64_t BudgetMiB = 512;
    double VoxelSize = 1, FovDeg = 60, ViewDistance = 4096, LodPixels = 1, FullDetailDistance = 0;
    bool Overwrite = false, Verify = false;
    CLI::App *BakeCmd = nullptr, *RenderCmd = nullptr, *InfoCmd = nullptr;
};

// `sabre world bake|render|info` (cli_world.cpp). Argc/Argv: the command line, which bake runs
// again for each of its jobs.
CLI::App* AddWorldCommand(CLI::App& App, WorldOptions& O);
int World(const WorldOptions& O, int Argc, char** Argv);

} // namespace cli
