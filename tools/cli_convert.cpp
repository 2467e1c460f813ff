// `sabre voxelize` (a mesh voxelised or a scene converted into .svo or .vox) and `sabre info` (a
// scene file's header, statistics and validation, or a built-in scene's statistics).
#include "cli.h"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

namespace cli {

CLI::App* AddVoxelizeCommand(CLI::App& App, VoxelizeOptions& VO)
{
    CLI::App* VoxCmd = App.add_subcommand(
        "voxelize", "Voxelise a mesh (.glb, .gltf) or convert a scene (.vox, .svo) into OUT.svo or OUT.vox");
    VoxCmd->add_option("in", VO.In, "Input: .glb, .gltf, .vox or .svo")->required();
    VoxCmd->add_option("out", VO.Out, "Output: .svo or .vox")->required();
    VoxCmd->add_option("--depth", VO.Depth, "Meshes: 2^D voxels along the longest side")
        ->check(WholeNumber(1, SBR_MAX_DEPTH));
    VoxCmd->add_flag("--solid", VO.Solid, "Meshes: also fill the inside of closed meshes");
    VoxCmd->add_flag("--material", MeshImport().Material,
                     "Also a \"material\" channel (u8) and the palette: the glTF material index of the largest "
                     "area per voxel, or the .vox colour index");
    AddImportOptions(VoxCmd);
    VoxCmd->add_option("--threads", VO.Threads, "Worker threads (0: all)")->capture_default_str();
    AddMaxVoxelsOption(VoxCmd, VO.MaxVoxels);
    return VoxCmd;
}

int Voxelize(const VoxelizeOptions& VO)
{
    EnsureParent(VO.Out); // before the import: a missing folder fails at once
    OwnedScene S;
    LoadScene(VO.In, VO.Depth, VO.Solid, VO.Threads, true, S, VO.MaxVoxels);
    auto Start = std::chrono::steady_clock::now();
    SaveScene(S.Scene, VO.Out);
    const double SaveMs = MsSince(Start);
    const sbr_scene_stats St = Stats(S.Scene);
    sbr_scene_info I{};
    Check(SBR_GetSceneInfo(S.Scene, &I), "SBR_GetSceneInfo");
    std::printf("wrote %s: depth %u, %llu voxels, %llu nodes, %s in memory, %s on disk\n", VO.Out.c_str(), I.MaxDepth,
                static_cast<unsigned long long>(St.Voxels), static_cast<unsigned long long>(St.Nodes),
                FormatBytes(St.TotalBytes).c_str(), FormatBytes(FileBytes(VO.Out)).c_str());
    std::printf("time: read and voxelise %.1f ms, save %.1f ms\n", S.Ms, SaveMs);
    return 0;
}

CLI::App* AddInfoCommand(CLI::App& App, SceneOptions& SO, std::string& In)
{
    CLI::App* InfoCmd = App.add_subcommand(
        "info", "Print a scene file's header, statistics and validation result (sabre info IN.svo),\n"
                "or a built-in scene's statistics (sabre info --scene sphere)");
    InfoCmd->add_option("in", In, "Scene file (.svo, .vox; .glb, .gltf with --depth D)");
    AddSceneOptions(InfoCmd, SO);
    AddImportOptions(InfoCmd);
    return InfoCmd;
}

namespace {

// A channel value as its components: integers in decimal, f32 as %g, f16 as its bit pattern.
std::string FormatValue(const sbr_channel_info& C)
{
    std::string Out;
    for (uint32_t K = 0; K < C.Components && K < 4; ++K)
    {
        char B[32];
        switch (C.Type)
        {
        case SBR_CHANNEL_U8: std::snprintf(B, sizeof B, "%u", unsigned(C.Default.U8[K])); break;
        case SBR_CHANNEL_U16: std::snprintf(B, sizeof B, "%u", unsigned(C.Default.U16[K])); break;
        case SBR_CHANNEL_U32: std::snprintf(B, sizeof B, "%u", unsigned(C.Default.U32[K])); break;
        case SBR_CHANNEL_F16: std::snprintf(B, sizeof B, "0x%04x", unsigned(C.Default.U16[K])); break;
        case SBR_CHANNEL_F32: std::snprintf(B, sizeof B, "%g", double(C.Default.F32[K])); break;
        default: std::snprintf(B, sizeof B, "?"); break;
        }
        Out += (K ? "," : "") + std::string(B);
    }
    return Out;
}

// One line per channel: index, name, type x components, reduction, default and, for a loaded
// scene (Loaded), its stream bytes and the blocks where it is stored as one value.
void PrintChannels(const std::vector<sbr_channel_info>& Channels, bool Loaded)
{
    static const char* const Types[] = {"?", "u8", "u16", "u32", "f16", "f32"};
    static const char* const Reductions[] = {"mean", "mode", "min", "max", "any"};
    if (Channels.empty()) return;
    std::printf("channels         %zu\n", Channels.size());
    for (size_t I = 0; I < Channels.size(); ++I)
    {
        const sbr_channel_info& C = Channels[I];
        const uint32_t T = uint32_t(C.Type) <= 5 ? uint32_t(C.Type) : 0, R = uint32_t(C.Reduction);
        std::printf("  channel %-2zu     %-16s %s x %u  %-8s default %s", I, C.Name, Types[T], C.Components,
                    C.Builtin ? "built-in" : R <= 4 ? Reductions[R] : "?", FormatValue(C).c_str());
        if (Loaded)
            std::printf("  bytes %llu  uniform blocks %llu", static_cast<unsigned long long>(C.Bytes),
                        static_cast<unsigned long long>(C.UniformBlocks));
        std::printf("\n");
    }
}

} // namespace

int InfoFile(const std::string& Path, const SceneOptions& SO)
{
    const auto U = [](uint64_t V) { return static_cast<unsigned long long>(V); };
    std::printf("file             %s\n", Path.c_str());
    if (Extension(Path) == ".svo")
    {
        sbr_scene_file_info F{};
        Check(SBR_ReadSceneFileInfo(Path.c_str(), &F), "header");
        std::printf("format version   %u\n", F.FormatVersion);
        std::printf("file bytes       %llu (%s)\n", U(F.FileBytes), FormatBytes(F.FileBytes).c_str());
        std::printf("entries/block    %u\n", F.EntriesPerBlock);
        std::printf("depth            %u (%u voxels per axis)\n", F.MaxDepth, 1u << F.MaxDepth);
        std::printf("scale exponent   %d\n", F.ScaleExponent);
        std::printf("origin           %g, %g, %g\n", F.Origin.X, F.Origin.Y, F.Origin.Z);
        std::printf("voxel size       %g\n", F.VoxelSize);
        std::printf("attributes       %s%s\n", F.HasColour ? "colour " : "", F.HasNormal ? "normal" : "");
        std::printf("blocks           %u\n", F.Blocks);
        std::printf("nodes            %llu\n", U(F.Nodes));
        std::printf("far pointers     %llu\n", U(F.FarPtrs));
        std::printf("attr records     %llu\n", U(F.AttrRecords));
    }
    // The channel table: a .svo's from the file without its blocks (printed at once only when the
    // scene does not load, e.g. of another block size), then every scene's with its bytes.
    std::vector<sbr_channel_info> FileChannels;
    if (Extension(Path) == ".svo")
    {
        sbr_scene_file_info F{};
        Check(SBR_ReadSceneFileInfo(Path.c_str(), &F), "header");
        FileChannels.resize(F.ChannelCount);
        uint32_t Count = 0;
        if (SBR_ReadSceneFileChannels(Path.c_str(), FileChannels.data(), uint32_t(FileChannels.size()), &Count) != SBR_OK)
        {
            std::printf("channels         %u (table not read: %s)\n", F.ChannelCount, SBR_GetLastError());
            FileChannels.clear();
        }
        FileChannels.resize(std::min<size_t>(Count, FileChannels.size()));
    }
    OwnedScene S;
    try
    {
        LoadScene(Path, SO.DepthGiven ? SO.Depth : 0, false, SO.Threads, false, S, SO.MaxVoxels, SO.MaxMemory);
    }
    catch (const CliError&)
    {
        PrintChannels(FileChannels, false);
        std::printf("validation       FAILED\n");
        throw;
    }
    sbr_scene_info SI{};
    Check(SBR_GetSceneInfo(S.Scene, &SI), "SBR_GetSceneInfo");
    std::vector<sbr_channel_info> Channels(SI.ChannelCount);
    for (uint32_t I = 0; I < SI.ChannelCount; ++I) Check(SBR_GetChannelInfo(S.Scene, I, &Channels[I]), "SBR_GetChannelInfo");
    PrintChannels(Channels, true);
    if (Extension(Path) != ".svo")
    {
        // A mesh or .vox: the scene as imported (a .svo's header said all this above).
        sbr_scene_info I{};
        Check(SBR_GetSceneInfo(S.Scene, &I), "SBR_GetSceneInfo");
        std::printf("depth            %u (%u voxels per axis)\n", I.MaxDepth, 1u << I.MaxDepth);
        std::printf("attributes       %s%s\n", I.HasColour ? "colour " : "", I.HasNormal ? "normal" : "");
    }
    const sbr_scene_stats St = Stats(S.Scene);
    std::printf("voxels           %llu\n", U(St.Voxels));
    std::printf("leaves           %llu\n", U(St.Leaves));
    std::printf("memory bytes     %llu (%s)\n", U(St.TotalBytes), FormatBytes(St.TotalBytes).c_str());
    if (St.Voxels) std::printf("bytes per voxel  %.3f (in memory)\n", double(St.TotalBytes) / double(St.Voxels));
    std::printf("load ms          %.1f\n", S.Ms);
    Check(SBR_ValidateScene(S.Scene), "validation");
    std::printf("validation       ok (checksums, sizes, structure)\n");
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
    std::printf("build ms         %.1f\n", Scene.Ms);
    return 0;
}

} // namespace cli
