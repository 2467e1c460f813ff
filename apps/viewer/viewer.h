// The viewer application: its state (the scene, its GPU copy, the camera, the edit history, the
// UI's settings, a running script or bench) and the jobs of a frame. The methods live by job:
// viewer.cpp (scenes and the frame loop), viewer_input.cpp (keys, mouse and edits),
// viewer_ui.cpp (the image, the overlay and the settings window), viewer_palette.cpp (the palette
// panel of scenes with a material channel), viewer_script.cpp (--script),
// viewer_world.cpp (world mode, --world: a streamed world instead of a scene).
#pragma once

#include <sabre/sabre.h>

#include "camera.h"
#include "edits.h"
#include "scene_loader.h"
#include "script.h"

#define GLFW_INCLUDE_NONE
#include <GL/glcorearb.h>
#include <GLFW/glfw3.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace viewer {

// Exit codes.
constexpr int kExitFailure = 1; // a script that cannot be read or run, a failed call
constexpr int kExitUsage = 2;   // bad command line
constexpr int kExitNoGl = 3;    // no display, no OpenGL 4.5 core context, no compute shaders

// ---- the few GL calls the viewer makes itself (the library loads its own) ---------------------
struct Gl
{
    PFNGLVIEWPORTPROC Viewport = nullptr;
    PFNGLCLEARCOLORPROC ClearColor = nullptr;
    PFNGLCLEARPROC Clear = nullptr;
    PFNGLREADPIXELSPROC ReadPixels = nullptr;
    PFNGLPIXELSTOREIPROC PixelStorei = nullptr;
    PFNGLREADBUFFERPROC ReadBuffer = nullptr;
    PFNGLGETSTRINGPROC GetString = nullptr;
    bool Load()
    {
        Viewport = reinterpret_cast<PFNGLVIEWPORTPROC>(glfwGetProcAddress("glViewport"));
        ClearColor = reinterpret_cast<PFNGLCLEARCOLORPROC>(glfwGetProcAddress("glClearColor"));
        Clear = reinterpret_cast<PFNGLCLEARPROC>(glfwGetProcAddress("glClear"));
        ReadPixels = reinterpret_cast<PFNGLREADPIXELSPROC>(glfwGetProcAddress("glReadPixels"));
        PixelStorei = reinterpret_cast<PFNGLPIXELSTOREIPROC>(glfwGetProcAddress("glPixelStorei"));
        ReadBuffer = reinterpret_cast<PFNGLREADBUFFERPROC>(glfwGetProcAddress("glReadBuffer"));
        GetString = reinterpret_cast<PFNGLGETSTRINGPROC>(glfwGetProcAddress("glGetString"));
        return Viewport && ClearColor && Clear && ReadPixels && PixelStorei && ReadBuffer && GetString;
    }
};

struct Options
{
    std::string Scene = "bunny";
    uint32_t Depth = 0; // 0: the scene's default
    std::string Size = "1280x720";
    std::string Script;
    uint64_t ExitAfter = 0;
    bool NoUi = false;
    uint64_t BenchFrames = 0, BenchWarmup = 30;
    bool Vsync = false;
    bool AllowOutsideUris = false; // sbr_import_options.AllowOutsideURIs for .gltf files
    std::string Up = "y";          // the model's up axis: y (glTF's convention) or z
    // World mode (--world [GENERATOR|STORE]): viewer_world.cpp.
    bool WorldMode = false;
    std::string World;         // a built-in generator name or a store folder ("": w8_terrain)
    std::string Store;         // --store: the store folder ("": the default for the generator)
    double ViewDistance = 2048; // voxels
    uint64_t BudgetMiB = 512;
};

enum class Tool { Voxel = 0, Brush = 1 };

class Viewer
{
public:
    Viewer(GLFWwindow* W, const Gl& G, const Options& O) : Window_(W), G_(G), Opt_(O)
    {
        UiVisible_ = !O.NoUi;
        Cam_.ZUp = O.Up == "z";
    }
    ~Viewer()
    {
        CloseWorld();
        SBR_DestroyRenderData(Rd_);
        Rd_ = nullptr;
    }

    int Run();
    void OnKey(int Key, int Action, int Mods);
    void OnMouseButton(int Button, int Action);

private:
    // Scenes
    void Request(const std::string& Name, uint32_t Depth);
    void PollLoader();
    // A load that failed: the error in the overlay (and, for a script's line, the script fails).
    void LoadFailed(const std::string& Error);
    void DefaultCamera();
    // Frames the scene's occupied voxels: along the current view direction (View empty) or from
    // a named side (front, back, left, right, top, iso). False (and Why set) for another name.
    bool FrameScene(const std::string& View, std::string& Why);
    uint32_t MaxDepth() const; // the deepest detail level the UI offers
    // Edits
    bool PickAt(double X, double Y, bool Free, sbr_ivec3& Out);
    void EditAt(double X, double Y, bool Place);
    void EditVoxel(sbr_ivec3 V, bool Place);
    void BrushAt(sbr_ivec3 V);
    void Undo();
    void Redo();
    void Restore(bool Redo); // Undo (false) or Redo (true), its note and the GPU update
    // Copy and paste of a box: Select takes a corner (Which 0 or 1; -1: the next one), Copy copies
    // the box between the two corners to the clipboard, Paste puts it with its low corner at V.
    void Select(sbr_ivec3 V, int Which);
    bool CopySelection();                        // false: failed (the error shown)
    bool PasteAt(sbr_ivec3 V, sbr_paste_mode Mode); // false: failed (the error shown)
    bool CursorPixel(double& X, double& Y); // the pixel clicks and keys act at (false: no scene)
    void SyncGpu();
    void RefreshStats();
    // Frame
    void Input(double Dt);
    void DrawScene();
    void DrawUi();
    void DrawOverlay();
    // The palette panel (viewer_palette.cpp): swatches, the brush material, the entry editor.
    void DrawPaletteUi();
    bool SetPaletteEntry(uint32_t Index, const sbr_palette_entry& E); // false: refused (the error shown)
    bool RunPaletteCommand(const viewer::ScriptCommand& C);          // material, palette
    bool Screenshot(const std::string& Path);
    // Script
    bool StepScript(); // false: the script failed
    bool RunCommand(const viewer::ScriptCommand& C, bool& Yield);
    bool RunEditCommand(const viewer::ScriptCommand& C);
    bool RunSettingCommand(const viewer::ScriptCommand& C, bool& Yield);
    // The numbers of C's words from From on; false (the script fails) when one is not a number.
    bool ScriptNumbers(const viewer::ScriptCommand& C, size_t From, std::vector<double>& N);
    bool ScriptNeedsScene(const viewer::ScriptCommand& C); // false (the script fails) without one
    // Counts a frame of a running bench; true once its report is printed and the viewer should exit.
    bool BenchStep(double FrameMs);
    // World mode (viewer_world.cpp). The camera's eye and target are voxels relative to
    // World_.Anchor, a 64-bit voxel moved with the eye (Rebase), so the fly camera's doubles stay
    // small however far it flies.
    bool InWorld() const { return World_.W != nullptr; }
    bool OpenWorld();  // false: the error printed (the viewer exits: kExitNoGl without a usable GL, else kExitFailure)
    void CloseWorld(); // writes the edits to the store and frees the world
    void Rebase();
    sbr_world_camera WorldCamera() const;
    sbr_world_pos WorldPos(sbr_dvec3 Relative) const; // a camera-relative position as a world position
    void UpdateWorld();
    void DrawWorld();
    void DrawWorldUi();
    bool WorldPick(double X, double Y, bool Free, sbr_lvec3& Out);
    // The edits (false: none made; the reason shown).
    bool WorldEditAt(double X, double Y, bool Place);
    bool WorldEditVoxel(sbr_lvec3 V, bool Place);
    bool WorldBrushAt(sbr_lvec3 V);
    bool RunWorldCommand(const viewer::ScriptCommand& C, bool& Yield); // camera, settle, fly, edits, save
    void Fail(const std::string& Message);
    void Note(const std::string& Message);

    GLFWwindow* Window_;
    Gl G_;
    Options Opt_;
    viewer::SceneLoader Loader_;
    std::unique_ptr<viewer::LoadedScene> Scene_;
    sbr_render_data* Rd_ = nullptr;
    sbr_render_data_info RdInfo_{};
    sbr_scene_stats Stats_{};
    viewer::EditHistory History_;
    viewer::RegionPtr Clipboard_; // the last copied box (SBR_CopyRegion)
    sbr_ivec3 ClipSize_{0, 0, 0};
    sbr_ivec3 Sel_[2]{};          // the selection's corners (inclusive)
    int SelCorners_ = 0;          // corners set (0..2); the next one set
    int SelNext_ = 0;
    Camera Cam_;
    sbr_view_data View_{};
    sbr_render_options Render_{};
    sbr_gpu_frame_stats Frame_{};
    sbr_gpu_update_stats LastUpdate_{};
    uint64_t Edits_ = 0;
    std::string Error_, Status_;
    bool UiVisible_ = true;
    bool Captured_ = false;
    double LastX_ = 0, LastY_ = 0;
    int Fbw_ = 0, Fbh_ = 0;
    // UI state
    int UiDepth_ = 10;
    std::string UiPath_;
    Tool Tool_ = Tool::Voxel;
    int BrushOp_ = SBR_BRUSH_ADD, BrushShape_ = SBR_BRUSH_SPHERE;
    float BrushRadius_ = 4;
    float Colour_[3] = {0.9f, 0.3f, 0.2f};
    int BrushMaterial_ = 1; // the palette entry brushes and placed voxels write (scenes with a material channel)
    int Shading_ = 0;
    std::vector<float> FrameMs_ = std::vector<float>(240, 0.0f);
    size_t FrameAt_ = 0;
    uint64_t Frames_ = 0;
    std::string PendingShot_;
    // Script
    std::vector<viewer::ScriptCommand> Script_;
    size_t ScriptAt_ = 0;
    uint64_t WaitFrames_ = 0;
    bool WaitLoad_ = false;
    size_t ScriptLoadLine_ = 0; // the script line whose load runs (0: none)
    bool ScriptFailed_ = false;
    bool Quit_ = false;
    int ExitCode_ = 0;
    // World mode
    struct WorldState
    {
        sbr_world* W = nullptr;
        std::string Generator, Store;
        sbr_terrain_params Terrain{}; // the terrain generator's parameters (outlive the world)
        sbr_lvec3 Anchor{0, 0, 0};
        sbr_world_stats Stats{};
        // A path being flown: the move left per frame and the frames left.
        sbr_dvec3 FlyStep{0, 0, 0};
        uint64_t FlyFrames = 0;
        // The GPU copy (SBR_DrawWorld presents into the window) and its last frame.
        sbr_world_render_data* Rd = nullptr;
        sbr_world_frame_stats Frame{};
    } World_;
    // Bench
    uint64_t BenchFrames_ = 0, BenchWarmup_ = 0, BenchSkipped_ = 0;
    std::vector<double> BenchWall_, BenchGpu_, BenchDraw_;
    bool Benching_ = false;
};

} // namespace viewer
