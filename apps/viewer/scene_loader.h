// The viewer's scenes: the bundled bunny, the built-in sphere and terrain, or a file (.glb, .gltf,
// .svo, .vox), built on a worker thread so the window keeps drawing. Public API only.
#pragma once

#include <sabre/sabre.h>

#include "materials.h"

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

namespace viewer {

// What to build. Name is "bunny", "sphere", "terrain" or a file path.
struct SceneRequest
{
    std::string Name = "bunny";
    uint32_t Depth = 10; // MaxDepth (meshes: 2^Depth voxels along the longest side); .svo/.vox ignore it
    bool AllowOutsideURIs = false; // a .gltf may read files outside its folder
};

// True for the built-in names (everything else is a path).
bool IsBuiltIn(const std::string& Name);
// True when Name is a mesh (the bunny, .glb, .gltf), whose depth the detail slider changes.
bool IsMesh(const std::string& Name);
// True when the depth means something for this scene (built-ins and meshes; not .svo/.vox files).
bool HasDepth(const std::string& Name);
// The bundled bunny (assets/bunny.glb): next to the installed executable
// (<prefix>/share/sabre/bunny.glb), else the source tree's copy. Empty when neither exists.
std::string BunnyPath();

// Owns a scene built by the loader.
struct LoadedScene
{
    sbr_svo* Scene = nullptr;
    SceneRequest Request;
    double BuildMs = 0;
    MaterialUse Materials; // the material channel and the palette entries its records use (counted on the worker)
    LoadedScene() = default;
    LoadedScene(const LoadedScene&) = delete;
    LoadedScene& operator=(const LoadedScene&) = delete;
    ~LoadedScene() { SBR_DestroyScene(Scene); }
};

// Builds one request at a time on a worker thread. A new request cancels the running one: meshes
// and the sampler scenes (sphere, terrain) stop at their next progress callback (.svo and .vox
// loads run to the end and are dropped).
class SceneLoader
{
public:
    SceneLoader() = default;
    SceneLoader(const SceneLoader&) = delete;
    SceneLoader& operator=(const SceneLoader&) = delete;
    ~SceneLoader();

    void Start(const SceneRequest& Request);
    // True while a request is being built.
    bool Busy() const;
    // Fraction done (0..1; -1 when the build reports no progress, i.e. .svo and .vox loads).
    double Progress() const { return Progress_.load(); }
    SceneRequest Pending() const; // the request being built (or queued behind a cancelled one)
    // Collect a finished build: a scene (Out set, true) or a failure (Error set, true); false
    // while running or idle.
    bool Take(std::unique_ptr<LoadedScene>& Out, std::string& Error);

private:
    void Launch(const SceneRequest& Request);
    static int OnProgress(double Fraction, void* UserData);

    std::thread Worker_;
    mutable std::mutex Mutex_;
    std::atomic<double> Progress_{0};
    std::atomic<bool> Cancel_{false};
    std::atomic<bool> Done_{false};
    bool Running_ = false;
    SceneRequest Current_, Queued_;
    bool HasQueued_ = false;
    std::unique_ptr<LoadedScene> Result_;
    std::string Error_;
};

// Builds a request on the calling thread (the worker's body). Progress may be null.
std::unique_ptr<LoadedScene> BuildScene(const SceneRequest& Request, sbr_progress_fn Progress, void* ProgressUserData,
                                        std::string& Error);

} // namespace viewer
