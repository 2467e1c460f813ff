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
}

namespace cli {

// Thrown for any failure; main prints it as one line on stderr.
struct CliError : std::runtime_error
{
    using std::runtime_error::runtime_error;
};

// Throws CliError("Call: <the library's message>") unless Result is SBR_OK.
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

// Builds the built-in scene O.Name at O.Depth (timed: Out.Ms).
void BuildScene(const SceneOptions& O, BuiltScene& Out);

// Reads a scene: .svo (SBR_LoadScene), .vox (MagicaVoxel) or .glb/.gltf (voxelised at Depth).
void LoadScene(const std::string& Path, uint32_t Depth, bool Solid, uint32_t Threads, bool ShowProgress, OwnedScene& Out);

// How this run imports meshes (.glb, .gltf), set by the options AddImportOptions adds to a
// command; LoadScene applies them to every mesh it imports.
struct ImportSettings
{
    bool AllowOutsideURIs = false; // --allow-outside-uris
    std::string Bounds;            // --bounds x0,y0,z0,x1,y1,z1 (empty: the mesh's own bounds)
};
ImportSettings& MeshImport();
// --allow-outside-uris and --bounds on a command that imports meshes.
void AddImportOptions(CLI::App* Cmd);

// Writes a scene: .svo (SBR_SaveScene, atomic) or .vox (MagicaVoxel), creating its folder.
void SaveScene(const sbr_svo* Scene, const std::string& Path);

// Creates the folder of the output path Out.
void EnsureParent(const std::string& Out);

// ---- small helpers --------------------------------------------------------------------------
// Parses exactly Count numbers separated by Sep ("1.5,2,3" or "640x360").
std::vector<double> ParseList(const std::string& Text, char Sep, size_t Count, const char* What);
std::string FormatBytes(uint64_t Bytes);
sbr_scene_stats Stats(const sbr_svo* Scene);
// The path's extension in lower case, with its dot (".svo").
std::string Extension(const std::string& Path);
// The file's size in bytes, 0 when it cannot be read.
uint64_t FileBytes(const std::string& Path);

// --scene, --depth, --seed and --threads on a command.
void AddSceneOptions(CLI::App* Cmd, SceneOptions& O);

// ---- commands -------------------------------------------------------------------------------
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

CLI::App* AddRenderCommand(CLI::App& App, SceneOptions& SO, RenderOptions& RO);
int Render(const SceneOptions& SO, const RenderOptions& RO);

struct EditOptions
{
    std::string In, Out;
    std::string Brush = "sphere", Op = "add";
    std::string Centre, Min, Max, Colour;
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
};

CLI::App* AddVoxelizeCommand(CLI::App& App, VoxelizeOptions& VO);
int Voxelize(const VoxelizeOptions& VO);

CLI::App* AddInfoCommand(CLI::App& App, SceneOptions& SO, std::string& In);
// Header, statistics and validation of a scene file (or any readable scene).
int InfoFile(const std::string& Path, uint32_t Threads);
// Statistics of a built-in scene.
int Info(const SceneOptions& SO);

} // namespace cli
