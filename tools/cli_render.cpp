// `sabre render`: a scene file or a built-in scene ray cast into a PNG, on the GPU (OpenGL
// compute, headless through EGL) when one works, else with the CPU ray caster.
#include "cli.h"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

namespace cli {
namespace {

const std::map<std::string, sbr_shading> kShadings = {
    {"full", SBR_SHADING_FULL}, {"depth", SBR_SHADING_DEPTH}, {"normals", SBR_SHADING_NORMALS},
    {"albedo", SBR_SHADING_ALBEDO}};


// A named view as a direction to look along and an up vector, for a model whose up axis is +y
// (glTF's convention: the front faces +z) or +z (the front faces -y).
void NamedView(const std::string& Name, bool ZUp, sbr_dvec3& Direction, sbr_dvec3& Up)
{
    const sbr_dvec3 R = {1, 0, 0}, U = ZUp ? sbr_dvec3{0, 0, 1} : sbr_dvec3{0, 1, 0},
                    F = ZUp ? sbr_dvec3{0, -1, 0} : sbr_dvec3{0, 0, 1}; // right, up, front
    auto Comb = [&](double A, double B, double C) {
        return sbr_dvec3{A * R.X + B * U.X + C * F.X, A * R.Y + B * U.Y + C * F.Y, A * R.Z + B * U.Z + C * F.Z};
    };
    Up = U;
    if (Name == "front") Direction = Comb(0, 0, -1);
    else if (Name == "back") Direction = Comb(0, 0, 1);
    else if (Name == "left") Direction = Comb(1, 0, 0);
    else if (Name == "right") Direction = Comb(-1, 0, 0);
    else if (Name == "top")
    {
        Direction = Comb(0, -1, 0);
        Up = Comb(0, 0, -1); // the model's front at the bottom of the image
    }
    else Direction = Comb(-0.5, -0.5, -0.71); // iso: from the front right, 30 degrees above
}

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
    if (R != SBR_OK) throw CliError(Prefixed("SBR_DrawRenderData", Error));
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

} // namespace

CLI::App* AddRenderCommand(CLI::App& App, SceneOptions& SO, RenderOptions& RO)
{
    CLI::App* RenderCmd = App.add_subcommand(
        "render", "Ray cast a scene file (.svo, .vox, .glb) or a built-in scene into a PNG:\n"
                  "  sabre render IN.svo OUT.png   or   sabre render OUT.png --scene terrain");
    RenderCmd->add_option("files", RO.Files, "[IN.(svo|vox|glb)] OUT.png")->required()->expected(1, 2);
    RenderCmd->add_flag("--solid", RO.Solid, "Meshes: fill closed meshes");
    AddImportOptions(RenderCmd);
    AddSceneOptions(RenderCmd, SO);
    RenderCmd->add_option("--size", RO.Size, "Image size WxH")->capture_default_str();
    RenderCmd->add_option("--camera", RO.Camera,
                          "Eye, target and optional up: ex,ey,ez,tx,ty,tz[,ux,uy,uz] (default: the scene framed "
                          "from --view; the camera used is printed in this form)");
    RenderCmd->add_option("--view", RO.View, "The side the default camera frames the scene from (iso: three-quarter)")
        ->check(CLI::IsMember({"front", "back", "left", "right", "top", "iso"}))
        ->capture_default_str();
    RenderCmd->add_option("--up", RO.UpAxis, "The model's up axis (glTF: y; z for z-up assets)")
        ->check(CLI::IsMember({"y", "z"}))
        ->capture_default_str();
    RenderCmd->add_option("--fov", RO.FovDeg, "Vertical field of view in degrees")
        ->check(CLI::Range(1.0, 179.0))
        ->capture_default_str();
    RenderCmd->add_option("--shading", RO.Shading,
                          "Shading mode: full (lit), albedo (the stored colour, unlit), depth or normals")
        ->check(CLI::IsMember({"full", "albedo", "depth", "normals"}))
        ->capture_default_str();
    RenderCmd->add_option("--background", RO.Background,
                          "Flat background colour RRGGBB (sRGB hex; default: sky blue, black for depth and normals)");
    RenderCmd->add_option("--light", RO.Light, "Direction towards the key light x,y,z (world axes; default 0.35,1,0.25)");
    CLI::Option* GpuFlag = RenderCmd->add_flag("--gpu", RO.Gpu, "Render on the GPU (OpenGL 4.5 compute, headless EGL); fail if unavailable");
    RenderCmd->add_flag("--cpu", RO.Cpu, "Render with the CPU ray caster")->excludes(GpuFlag);
    RenderCmd->add_option("--lod", RO.LodPixels, "Level of detail: stop at cells below this many pixels (0: off)")
        ->check(CLI::Range(0.0, 1e6))
        ->capture_default_str();
    return RenderCmd;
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
    EnsureParent(Out);
    double Cam[9] = {0, 0, 0, 0, 0, 0, 0, 1, 0};
    BuiltScene Built;
    OwnedScene Loaded;
    const sbr_svo* Scene = nullptr;
    double SceneMs = 0;
    if (FromFile)
    {
        LoadScene(RO.Files[0], SO.DepthGiven ? SO.Depth : 0, RO.Solid, SO.Threads, true, Loaded, SO.MaxVoxels, SO.MaxMemory);
        Scene = Loaded.Scene;
        SceneMs = Loaded.Ms;
    }
    else
    {
        BuildScene(SO, Built);
        Scene = Built.Scene;
        SceneMs = Built.Ms;
    }
    sbr_view_data View{};
    View.Width = W;
    View.Height = H;
    View.FovY = RO.FovDeg * 3.14159265358979323846 / 180.0;
    if (RO.Camera.empty())
    {
        // Frame the occupied voxels (the whole scene cube when there are none).
        sbr_occupied_bounds B{};
        Check(SBR_GetOccupiedBounds(Scene, &B), "SBR_GetOccupiedBounds");
        if (B.Empty)
        {
            sbr_scene_info I{};
            Check(SBR_GetSceneInfo(Scene, &I), "SBR_GetSceneInfo");
            const double Side = I.VoxelSize * std::ldexp(1.0, static_cast<int>(I.MaxDepth));
            B.Min = I.Origin;
            B.Max = {I.Origin.X + Side, I.Origin.Y + Side, I.Origin.Z + Side};
        }
        sbr_dvec3 Dir{}, Up{};
        NamedView(RO.View, RO.UpAxis == "z", Dir, Up);
        Check(SBR_FrameView(&View, B.Min, B.Max, Dir, Up, 0), "SBR_FrameView");
    }
    else
    {
        const size_t Count = std::count(RO.Camera.begin(), RO.Camera.end(), ',') == 8 ? 9 : 6;
        std::vector<double> C = ParseList(RO.Camera, ',', Count, "--camera");
        for (size_t I = 0; I < Count; ++I) Cam[I] = C[I];
        Check(SBR_LookAt(&View, {Cam[0], Cam[1], Cam[2]}, {Cam[3], Cam[4], Cam[5]}, {Cam[6], Cam[7], Cam[8]}),
              "--camera");
    }
    {
        // The camera in --camera's form: the eye, a target one unit ahead, and the up vector.
        const sbr_dvec3 E = View.Position, F = View.Forward, U = View.Up;
        std::printf("camera: %.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", E.X, E.Y, E.Z, E.X + F.X,
                    E.Y + F.Y, E.Z + F.Z, U.X, U.Y, U.Z);
    }

    sbr_render_options Options{};
    Options.Shading = kShadings.at(RO.Shading);
    Options.LodPixels = RO.LodPixels;
    Options.Threads = SO.Threads;
    if (!RO.Background.empty())
    {
        Options.HasBackground = 1;
        Options.Background = ParseHexColour(RO.Background, "--background");
    }
    if (!RO.Light.empty())
    {
        const std::vector<double> L = ParseList(RO.Light, ',', 3, "--light");
        if (L[0] == 0 && L[1] == 0 && L[2] == 0) throw CliError("--light: the direction must not be zero, got '" + RO.Light + "'");
        Options.LightDir = sbrv3{float(L[0]), float(L[1]), float(L[2])};
    }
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

} // namespace cli
