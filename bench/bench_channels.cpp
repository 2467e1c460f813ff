// W9 (attributes, user-defined channels): the W2 shell with one u8 "material" channel and no
// colour or normal, and 2CylinderEngine.glb imported at 1024 with its glTF material indices and
// colours. Reports what the channels cost (geometry, the shared record offsets, each channel's
// stream, everything attributes cost), the build time and the blocks stored as one value, and for
// the shell the share of pixels of a GPU frame of the W4 close camera, shaded from a 256-entry
// palette, that equal the CPU renderer's frame.
#include "bench.h"
#include "palette_fixture.h"

#include <algorithm>
#include <cstring>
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

// The W9 keys of scene S: sizes, each channel's stream, uniform blocks.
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
        .Add("uniform_blocks_by_channel", Uniform).Add("blocks", St.Blocks);
}

// pixels_equal_cpu of scene S (palette set): the W4 close camera at 1280 x 720, full shading with
// shadows, level of detail off, the GPU frame's RGBA bytes against the CPU frame's. Without an
// OpenGL 4.5 context the key says "skipped" and why.
void AddPixelsEqualCpu(JsonLine& J, const sbr_svo* S)
{
    sbr_render_data_options RO{};
    RO.Context = SBR_GL_CONTEXT_HEADLESS;
    sbr_render_data* Rd = nullptr;
    if (SBR_CreateRenderData(S, &RO, &Rd) != SBR_OK)
    {
        J.Add("pixels_equal_cpu", "skipped").Add("pixels_equal_cpu_reason", SBR_GetLastError());
        return;
    }
    sbr_view_data View{};
    View.FovY = 60.0 * 3.14159265358979323846 / 180.0;
    View.Width = 1280;
    View.Height = 720;
    Check(SBR_LookAt(&View, kCameras[1].Eye, sbr_dvec3{0.5, 0.5, 0.5}, sbr_dvec3{0, 1, 0}), "SBR_LookAt");
    sbr_render_options Opt{};
    Opt.Shading = SBR_SHADING_FULL;
    Opt.Shadows = 1;
    const size_t Px = size_t(View.Width) * View.Height;
    std::vector<uint8_t> Gpu(Px * 4), Cpu(Px * 4);
    sbr_gpu_target T{};
    T.RGBA = Gpu.data();
    const sbr_result R = SBR_DrawRenderData(Rd, &View, &Opt, &T, nullptr);
    SBR_DestroyRenderData(Rd);
    Check(R, "SBR_DrawRenderData");
    Check(SBR_RenderImageCPU(S, &View, &Opt, Cpu.data(), nullptr, nullptr), "SBR_RenderImageCPU");
    size_t Equal = 0;
    for (size_t I = 0; I < Px; ++I) Equal += std::memcmp(&Gpu[4 * I], &Cpu[4 * I], 4) == 0;
    J.Add("pixels_equal_cpu", double(Equal) / double(Px)).Add("pixels_equal_cpu_camera", kCameras[1].Name);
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
            const std::vector<sbr_palette_entry> Palette = fixture::SpreadPalette(0);
            Check(SBR_SetPalette(S.S, 0, SBR_PALETTE_SIZE, Palette.data()), "SBR_SetPalette");
            AddPixelsEqualCpu(J, S.S);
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
