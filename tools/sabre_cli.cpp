// The `sabre` command line: scene files (.svo, MagicaVoxel .vox), mesh voxelisation (.glb), CPU
// rendering of files and built-in scenes (on the GPU, OpenGL compute headless through EGL, when one
// works; else the CPU ray caster), file inspection. Uses only the public C API
// (include/sabre/sabre.h). Every failure is one line on stderr and a non-zero exit code.
#include "cli.h"

#include <CLI/CLI.hpp>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <new>
#include <string>
#include <system_error>
#include <vector>

#include <unistd.h>

using namespace cli;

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
    CLI::App* RenderCmd = AddRenderCommand(App, RenderScene, RO);
    std::string InfoIn;
    AddInfoCommand(App, InfoScene, InfoIn);
    VoxelizeOptions VO;
    CLI::App* VoxCmd = AddVoxelizeCommand(App, VO);
    EditOptions EO;
    CLI::App* EditCmd = AddEditCommand(App, EO);
    WorldOptions WO;
    CLI::App* WorldCmd = AddWorldCommand(App, WO);

    std::vector<std::string> BenchArgs;
    CLI::App* BenchCmd = App.add_subcommand("bench", "Run sabre_bench (bench/WORKLOADS.md) with the given arguments");
    BenchCmd->add_option("args", BenchArgs, "Arguments for sabre_bench (after --)");
    BenchCmd->allow_extras();

    // A first word that is no option and no command: name it (CLI11 would only say that a command
    // is required).
    if (Argc > 1 && Argv[1][0] != '-')
    {
        std::string Names;
        bool Known = false;
        for (const CLI::App* Sub : App.get_subcommands([](CLI::App*) { return true; }))
        {
            Known = Known || Sub->get_name() == Argv[1];
            Names += (Names.empty() ? "" : ", ") + Sub->get_name();
        }
        if (!Known)
        {
            std::fprintf(stderr, "sabre: unknown command '%s' (commands: %s; see sabre --help)\n", Argv[1], Names.c_str());
            return 2;
        }
    }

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
        if (WorldCmd->parsed()) return World(WO, Argc, Argv);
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
        if (!InfoIn.empty()) return InfoFile(InfoIn, InfoScene);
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
