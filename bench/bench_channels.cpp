// W9 (attributes, user-defined channels): the W2 shell with one u8 "material" channel and no
// colour or normal, and 2CylinderEngine.glb imported at 1024 with its glTF material indices and
// colours. Reports what the channels cost (geometry, the shared record offsets, each channel's
// stream, everything attributes cost), the build time and the blocks stored as one value.
#include "bench.h"

#include <algorithm>
#include <fstream>
#include <string>
#include <vector>

namespace bench {
namespace {

// WORKLOADS.md's material of voxel (i, j, k): 1 + ((7i + 3j + k) mod 255).
void MaterialOfVoxel(sbr_box Box, const sbr_svo*, const void*, sbr_value* Out)
{
    const int64_t I = Box.Min.X, J = Box.Min.Y, K = Box.Min.Z;
    Out->U8[0] = uint8_t(1 + (7 * I + 3 * J + K) % 255);
}

// The W9 keys of scene S: sizes, each channel's stream, uniform blocks, and pixels_equal_cpu
// (skipped: the GPU renderer does not shade from the palette yet).
void AddChannelStats(JsonLine& J, const sbr_svo* S)
{
    sbr_scene_stats St{};
    Check(SBR_GetSceneStats(S, &St), "SBR_GetSceneStats");
    sbr_scene_info Info{};
    Check(SBR_GetSceneInfo(S, &Info), "SBR_GetSceneInfo");
    JsonLine Bytes, PerVoxel, Uniform;
    for (uint32_t C = 0; C < Info.ChannelCount; ++C)
    {
        sbr_channel_info CI{};
        Check(SBR_GetChannelInfo(S, C, &CI), "SBR_GetChannelInfo");
        Bytes.Add(CI.Name, CI.Bytes);
        PerVoxel.Add(CI.Name, St.Voxels ? double(CI.Bytes) / double(St.Voxels) : 0.0);
        Uniform.Add(CI.Name, CI.UniformBlocks);
    }
    const double V = St.Voxels ? double(St.Voxels) : 1.0;
    J.Add("active_voxels", St.Voxels).Add("mem_bytes", St.TotalBytes).Add("bytes_per_voxel", double(St.TotalBytes) / V)
        .Add("geometry_bytes", St.GeometryBytes).Add("offset_bytes", St.DirectoryBytes)
        .Add("offset_bytes_per_voxel", double(St.DirectoryBytes) / V).Add("channel_bytes", Bytes)
        .Add("channel_bytes_per_voxel", PerVoxel).Add("attribute_bytes", St.AttributeBytes)
        .Add("attribute_bytes_per_voxel", double(St.AttributeBytes) / V).Add("uniform_blocks", St.UniformBlocks)
        .Add("uniform_blocks_by_channel", Uniform).Add("blocks", St.Blocks)
        .Add("pixels_equal_cpu", "skipped")
        .Add("pixels_equal_cpu_reason", "the GPU renderer does not shade from the palette yet (design step 6, GPU part)");
}

// Reps builds of S by Make (each after the previous scene is destroyed, outside the timer); the
// times in ms.
template <typename F>
std::vector<double> TimedBuilds(int Reps, SceneHolder& S, F&& Make)
{
    std::vector<double> Ms;
    for (int R = 0; R < Reps; ++R)
    {
        S.Reset();
        const auto T0 = Clock::now();
        Make(&S.S);
        Ms.push_back(MsSince(T0));
    }
    return Ms;
}

// The folder of the W5 mesh option, where 2CylinderEngine.glb lies beside bunny.glb.
std::string MeshFolder(const std::string& Mesh)
{
    const size_t Slash = Mesh.find_last_of('/');
    return Slash == std::string::npos ? std::string(".") : Mesh.substr(0, Slash);
}

} // namespace

void RunW9(const Options& O)
{
    for (uint32_t D : O.W9D)
    {
        const uint64_t N = uint64_t(1) << D;
        const sbr_sphere_params P = SphereParams(D);
        sbr_channel_desc Material{};
        Material.Name = "material";
        Material.Type = SBR_CHANNEL_U8;
        Material.Components = 1;
        Material.Reduction = SBR_REDUCE_MODE;
        const sbr_value_sampler Sampler{MaterialOfVoxel, nullptr};
        for (uint32_t T : O.Threads)
        {
            sbr_scene_desc Desc{};
            Desc.MaxDepth = D;
            Desc.Shape = SBR_SphereShellSampler(&P);
            Desc.Threads = T;
            Desc.Channels = &Material;
            Desc.ChannelCount = 1;
            Desc.ChannelSamplers = &Sampler;
            SceneHolder S;
            const std::vector<double> Ms =
                TimedBuilds(O.Reps, S, [&](sbr_svo** Out) { Check(SBR_CreateScene(&Desc, Out), "SBR_CreateScene"); });
            JsonLine J;
            J.Add("workload", "W9_material_shell").Add("d", D).Add("N", N)
                .Add("method", "SBR_CreateScene(SBR_SphereShellSampler, u8 material 1 + ((7i+3j+k) mod 255), MODE)")
                .Add("threads", T).Add("reps", O.Reps).Add("build_ms", Median(Ms)).Add("build_ms_all", Ms)
                .Add("expected_voxels", ShellExpected(D));
            AddChannelStats(J, S.S);
            sbr_scene_stats St{};
            Check(SBR_GetSceneStats(S.S, &St), "SBR_GetSceneStats");
            J.Add("count_ok", St.Voxels == ShellExpected(D));
            J.Print();
        }
    }
    const std::string Mesh = MeshFolder(O.Mesh) + "/2CylinderEngine.glb";
    if (!std::ifstream(Mesh))
    {
        JsonLine().Add("workload", "W9_engine_material").Add("skipped", true).Add("reason", Mesh + " is not there").Print();
        return;
    }
    const uint32_t D = 10;
    for (uint32_t T : O.Threads)
    {
        sbr_import_options Opt{};
        Opt.Flags = SBR_IMPORT_MATERIAL | SBR_IMPORT_NO_NORMAL;
        Opt.Threads = T;
        SceneHolder S;
        const std::vector<double> Ms = TimedBuilds(
            O.Reps, S, [&](sbr_svo** Out) { Check(SBR_ImportGLBFile(Mesh.c_str(), D, &Opt, Out), "SBR_ImportGLBFile"); });
        JsonLine J;
        J.Add("workload", "W9_engine_material").Add("d", D).Add("N", uint64_t(1) << D).Add("mesh", Mesh)
            .Add("method", "SBR_ImportGLBFile(SBR_IMPORT_MATERIAL: u8 glTF material index of the largest area, MODE; colours)")
            .Add("threads", T).Add("reps", O.Reps).Add("build_ms", Median(Ms)).Add("build_ms_all", Ms);
        AddChannelStats(J, S.S);
        J.Print();
    }
}

} // namespace bench
