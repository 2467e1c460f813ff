// sabre_viewer: explore and edit Sabre scenes in a window (GLFW, OpenGL 4.5 core, Dear ImGui),
// drawn by the library's GPU renderer into the window's framebuffer; scriptable for tests and
// demos (--script). Uses only the public C API (include/sabre/sabre.h). This file holds the
// command line and the window's set-up; the application is viewer.h.
#include "viewer.h"

#include <CLI/CLI.hpp>
#include <imgui.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>

#include <cstdio>
#include <string>

using namespace viewer;

namespace {

std::string GlfwErrorText;
void OnGlfwError(int Code, const char* Text)
{
    GlfwErrorText = Text ? Text : "";
    (void)Code;
}

Viewer* TheViewer = nullptr;
void KeyCallback(GLFWwindow*, int Key, int, int Action, int Mods)
{
    if (TheViewer) TheViewer->OnKey(Key, Action, Mods);
}
void MouseCallback(GLFWwindow*, int Button, int Action, int)
{
    if (TheViewer) TheViewer->OnMouseButton(Button, Action);
}

} // namespace

int main(int Argc, char** Argv)
{
    Options O;
    CLI::App App{"sabre_viewer: explore and edit Sabre scenes (bunny, sphere, terrain, or a .glb/.gltf/.svo/.vox file)",
                 "sabre_viewer"};
    App.add_option("scene", O.Scene, "bunny, sphere, terrain or a file path")->capture_default_str();
    App.add_option("--depth", O.Depth, "Detail level: MaxDepth of built-in scenes and meshes (default 10)")
        ->check(CLI::Range(1u, unsigned(SBR_MAX_DEPTH)));
    App.add_option("--size", O.Size, "Window size WxH")->capture_default_str();
    App.add_option("--script", O.Script, "Run the commands of FILE (one a line), then exit");
    App.add_option("--exit-after", O.ExitAfter, "Close the window after N frames");
    App.add_flag("--no-ui", O.NoUi, "Start with the overlay hidden (H shows it)");
    App.add_option("--bench", O.BenchFrames, "Print frame and GPU times over N frames after the warm-up, then exit");
    App.add_option("--bench-warmup", O.BenchWarmup, "Frames skipped before --bench measures")->capture_default_str();
    App.add_flag("--vsync", O.Vsync, "Wait for vertical sync");
    App.add_flag("--allow-outside-uris", O.AllowOutsideUris,
                 "Let a .gltf read files outside its own folder (absolute paths, .. escapes, links)");
    App.add_option("--up", O.Up, "The model's up axis (glTF: y; z for z-up assets): framing, mouse look, Space")
        ->check(CLI::IsMember({"y", "z"}))
        ->capture_default_str();
    App.add_option("--world", O.World,
                   "World mode: fly over an unbounded streamed world; GENERATOR (w8_terrain, terrain) or a STORE folder "
                   "(edits are kept there)")
        ->expected(0, 1);
    App.add_option("--store", O.Store, "World mode: the store folder (default: $XDG_DATA_HOME/sabre/worlds/GENERATOR)");
    App.add_option("--view-distance", O.ViewDistance, "World mode: view distance in voxels")
        ->check(CLI::Range(16.0, 1e7))
        ->capture_default_str();
    App.add_option("--budget", O.BudgetMiB, "World mode: memory budget in MiB")
        ->check(CLI::Range(uint64_t(16), uint64_t(1) << 20))
        ->capture_default_str();
    try
    {
        App.parse(Argc, Argv);
        O.WorldMode = App.count("--world") > 0 || App.count("--store") > 0;
    }
    catch (const CLI::ParseError& E)
    {
        return App.exit(E) == 0 ? 0 : kExitUsage;
    }
    int W = 0, H = 0;
    char X = 0;
    if (std::sscanf(O.Size.c_str(), "%d%c%d", &W, &X, &H) != 3 || X != 'x' || W < 16 || H < 16 || W > 16384 ||
        H > 16384)
    {
        std::fprintf(stderr, "sabre_viewer: --size: expected WxH (16..16384), got '%s'\n", O.Size.c_str());
        return kExitUsage;
    }

    glfwSetErrorCallback(OnGlfwError);
    if (!glfwInit())
    {
        std::fprintf(stderr, "sabre_viewer: cannot open a window: no display (%s). Set DISPLAY, or use the headless "
                             "`sabre render` instead.\n", GlfwErrorText.c_str());
        return kExitNoGl;
    }
    glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 4);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 5);
    glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
    glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
    glfwWindowHint(GLFW_RESIZABLE, O.Script.empty() && !O.BenchFrames ? GLFW_TRUE : GLFW_FALSE);
    GLFWwindow* Window = glfwCreateWindow(W, H, "Sabre viewer", nullptr, nullptr);
    if (!Window)
    {
        std::fprintf(stderr, "sabre_viewer: cannot create an OpenGL 4.5 core context (%s); the viewer needs OpenGL 4.5 "
                             "with compute shaders\n", GlfwErrorText.c_str());
        glfwTerminate();
        return kExitNoGl;
    }
    glfwMakeContextCurrent(Window);
    glfwSwapInterval(O.Vsync ? 1 : 0);
    Gl G;
    if (!G.Load())
    {
        std::fprintf(stderr, "sabre_viewer: OpenGL functions missing from the context\n");
        glfwDestroyWindow(Window);
        glfwTerminate();
        return kExitNoGl;
    }
    std::printf("sabre_viewer: OpenGL %s, %s\n", reinterpret_cast<const char*>(G.GetString(GL_VERSION)),
                reinterpret_cast<const char*>(G.GetString(GL_RENDERER)));

    IMGUI_CHECKVERSION();
    ImGui::CreateContext();
    ImGui::GetIO().IniFilename = nullptr; // no imgui.ini next to wherever the viewer runs
    ImGui::StyleColorsDark();
    glfwSetKeyCallback(Window, KeyCallback); // ImGui chains to these
    glfwSetMouseButtonCallback(Window, MouseCallback);
    ImGui_ImplGlfw_InitForOpenGL(Window, true);
    ImGui_ImplOpenGL3_Init("#version 450");

    int Code = 0;
    {
        Viewer V(Window, G, O);
        TheViewer = &V;
        Code = V.Run();
        TheViewer = nullptr;
    }
    ImGui_ImplOpenGL3_Shutdown();
    ImGui_ImplGlfw_Shutdown();
    ImGui::DestroyContext();
    glfwDestroyWindow(Window);
    glfwTerminate();
    return Code;
}
