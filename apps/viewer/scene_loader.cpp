#include "scene_loader.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <system_error>
#include <vector>

namespace viewer {
namespace {

std::string Lower(std::string S)
{
    for (char& C : S) C = char(std::tolower(static_cast<unsigned char>(C)));
    return S;
}

std::string Extension(const std::string& Path) { return Lower(std::filesystem::path(Path).extension().string()); }

std::string LastError(const char* What, sbr_result R)
{
    std::string M = SBR_GetLastError();
    return std::string(What) + ": " + (M.empty() ? SBR_ResultString(R) : M);
}

// The built-in scenes over the unit cube. The sampler parameters must outlive SBR_CreateScene.
std::unique_ptr<LoadedScene> BuildProcedural(const SceneRequest& R, sbr_progress_fn Progress, void* ProgressUserData,
                                             std::string& Error)
{
    const double N = std::ldexp(1.0, int(R.Depth));
    sbr_sphere_params Sphere{};
    sbr_terrain_params Terrain{};
    sbr_scene_desc Desc{};
    Desc.MaxDepth = R.Depth;
    Desc.Progress = Progress;
    Desc.ProgressUserData = ProgressUserData;
    if (R.Name == "sphere")
    {
        // A solid sphere of radius 0.45 filling the unit cube, coloured by position.
        Sphere.Centre = {N / 2, N / 2, N / 2};
        Sphere.Radius = 0.45 * N;
        Desc.Shape = SBR_SolidSphereSampler(&Sphere);
        Desc.Colour = SBR_SphereColourSampler(&Sphere);
        Desc.Normal = SBR_SphereNormalSampler(&Sphere);
    }
    else
    {
        Terrain.Seed = 1;
        Terrain.SceneSize = uint32_t(N);
        Desc.Shape = SBR_TerrainSampler(&Terrain);
        Desc.Colour = SBR_TerrainColourSampler(&Terrain);
        Desc.Normal = SBR_TerrainNormalSampler(&Terrain);
    }
    auto Out = std::make_unique<LoadedScene>();
    if (sbr_result E = SBR_CreateScene(&Desc, &Out->Scene))
    {
        Error = LastError(R.Name.c_str(), E);
        return nullptr;
    }
    return Out;
}

} // namespace

bool IsBuiltIn(const std::string& Name) { return Name == "bunny" || Name == "sphere" || Name == "terrain"; }

bool IsMesh(const std::string& Name)
{
    if (Name == "bunny") return true;
    if (IsBuiltIn(Name)) return false;
    const std::string E = Extension(Name);
    return E == ".glb" || E == ".gltf";
}

bool HasDepth(const std::string& Name) { return IsBuiltIn(Name) || IsMesh(Name); }

std::string BunnyPath()
{
    std::error_code Ec;
    std::vector<std::filesystem::path> Candidates;
    const std::filesystem::path Self = std::filesystem::read_symlink("/proc/self/exe", Ec);
    if (!Ec)
    {
        Candidates.push_back(Self.parent_path() / ".." / "share" / "sabre" / "bunny.glb"); // installed
        Candidates.push_back(Self.parent_path() / "assets" / "bunny.glb");                 // build tree
    }
#ifdef SABRE_VIEWER_SOURCE_ASSETS
    Candidates.push_back(std::filesystem::path(SABRE_VIEWER_SOURCE_ASSETS) / "bunny.glb"); // source tree
#endif
    for (const auto& P : Candidates)
        if (std::filesystem::is_regular_file(P, Ec)) return P.lexically_normal().string();
    return "";
}

std::unique_ptr<LoadedScene> BuildScene(const SceneRequest& R, sbr_progress_fn Progress, void* ProgressUserData,
                                        std::string& Error)
{
    const auto Start = std::chrono::steady_clock::now();
    std::unique_ptr<LoadedScene> Out;
    if (HasDepth(R.Name) && (R.Depth < 1 || R.Depth > SBR_MAX_DEPTH))
    {
        Error = R.Name + ": depth " + std::to_string(R.Depth) + " is outside 1.." + std::to_string(SBR_MAX_DEPTH);
        return nullptr;
    }
    if (R.Name == "sphere" || R.Name == "terrain") Out = BuildProcedural(R, Progress, ProgressUserData, Error);
    else
    {
        std::string Path = R.Name;
        if (R.Name == "bunny")
        {
            Path = BunnyPath();
            if (Path.empty())
            {
                Error = "bunny: the bundled assets/bunny.glb was not found (next to the executable, "
                        "in ../share/sabre, or in the source tree)";
                return nullptr;
            }
        }
        std::error_code Ec;
        if (std::filesystem::is_directory(Path, Ec))
        {
            Error = Path + ": is a directory, not a scene file";
            return nullptr;
        }
        const std::string E = Extension(Path);
        auto S = std::make_unique<LoadedScene>();
        sbr_result Result = SBR_OK;
        const char* What = "load";
        if (E == ".svo") Result = SBR_LoadScene(Path.c_str(), nullptr, &S->Scene);
        else if (E == ".vox")
        {
            What = "import";
            sbr_vox_options O{};
            O.DeriveNormals = 1; // flat slopes shade flat, not as stripes
            Result = SBR_ImportVoxFile(Path.c_str(), &O, &S->Scene);
        }
        else if (E == ".glb" || E == ".gltf")
        {
            What = "import";
            sbr_import_options O{};
            O.Progress = Progress;
            O.ProgressUserData = ProgressUserData;
            O.AllowOutsideURIs = R.AllowOutsideURIs ? 1u : 0u;
            Result = SBR_ImportGLBFile(Path.c_str(), R.Depth, &O, &S->Scene);
        }
        else
        {
            Error = Path + ": unknown scene type '" + E + "' (expected .glb, .gltf, .svo or .vox)";
            return nullptr;
        }
        if (Result != SBR_OK)
        {
            Error = LastError(What, Result);
            return nullptr;
        }
        Out = std::move(S);
    }
    if (!Out) return nullptr;
    Out->Request = R;
    sbr_scene_info Info{};
    if (SBR_GetSceneInfo(Out->Scene, &Info) == SBR_OK) Out->Request.Depth = Info.MaxDepth;
    Out->Materials = CountMaterials(Out->Scene);
    Out->BuildMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - Start).count();
    return Out;
}

// ---- the worker -------------------------------------------------------------------------

SceneLoader::~SceneLoader()
{
    Cancel_ = true;
    if (Worker_.joinable()) Worker_.join();
}

int SceneLoader::OnProgress(double Fraction, void* UserData)
{
    auto* L = static_cast<SceneLoader*>(UserData);
    L->Progress_ = Fraction;
    return L->Cancel_.load() ? 1 : 0;
}

void SceneLoader::Launch(const SceneRequest& Request)
{
    if (Worker_.joinable()) Worker_.join();
    Current_ = Request;
    Running_ = true;
    Done_ = false;
    Cancel_ = false;
    Progress_ = IsMesh(Request.Name) || Request.Name == "sphere" || Request.Name == "terrain" ? 0.0 : -1.0;
    Result_.reset();
    Error_.clear();
    Worker_ = std::thread([this, Request] {
        std::string Error;
        std::unique_ptr<LoadedScene> S = BuildScene(Request, OnProgress, this, Error);
        std::lock_guard<std::mutex> Lock(Mutex_);
        Result_ = std::move(S);
        Error_ = Error;
        Done_ = true;
    });
}

void SceneLoader::Start(const SceneRequest& Request)
{
    std::lock_guard<std::mutex> Lock(Mutex_);
    if (Running_)
    {
        Cancel_ = true;
        Queued_ = Request;
        HasQueued_ = true;
        return;
    }
    Launch(Request);
}

bool SceneLoader::Busy() const
{
    std::lock_guard<std::mutex> Lock(Mutex_);
    return Running_;
}

SceneRequest SceneLoader::Pending() const
{
    std::lock_guard<std::mutex> Lock(Mutex_);
    return HasQueued_ ? Queued_ : Current_;
}

bool SceneLoader::Take(std::unique_ptr<LoadedScene>& Out, std::string& Error)
{
    if (!Done_.load()) return false;
    if (Worker_.joinable()) Worker_.join();
    std::lock_guard<std::mutex> Lock(Mutex_);
    Running_ = false;
    Done_ = false;
    if (HasQueued_) // the finished build was superseded: drop it and start the newest request
    {
        HasQueued_ = false;
        Launch(Queued_);
        return false;
    }
    Out = std::move(Result_);
    Error = Error_;
    return true;
}

} // namespace viewer
