// A frame of the world on the GPU: the kernel variant (shaders/world_raycast.comp, compiled for
// the pool's buffers), the tile table around the eye's tile, the uniforms in camera-relative
// coordinates, then render's frame parts (images, timed dispatch, depth grey levels, read back).
#include "world_gpu/world_gpu.h"

#include "core/error.h"
#include "trace/shading.h"

#include <algorithm>
#include <cmath>

namespace sbr {
namespace wgpu {
namespace {

constexpr double kPi = 3.14159265358979323846;

// The kernel configuration the pool's buffers need now.
gl::KernelConfig ConfigOf(const sbr_world_render_data& D)
{
    const sbr_render_data& Rd = *D.Rd;
    gl::KernelConfig C;
    C.Fp64 = D.Fp64;
    C.EntriesPerBlock = sbr::kEntriesPerBlock;
    C.BlockWords = gl::BlockWords(Rd);
    C.BlocksPerChunk = uint32_t(Rd.Limit / (uint64_t(C.BlockWords) * 4));
    C.BlockChunks = uint32_t(std::max<size_t>(1, Rd.BlockChunks.size()));
    C.RecWords = Rd.AttrStride / 4;
    C.RecChunkLog2 = gl::Log2Floor(Rd.Limit / 4);
    C.RecChunks = Rd.HasRecords ? uint32_t(std::max<size_t>(1, Rd.RecChunks.size())) : 0;
    C.Streams = Rd.Streams;
    C.Channels = Rd.Layout;
    C.ColourWord = Rd.HasColour ? int32_t(0) : -1;
    C.NormalWord = Rd.HasNormal ? int32_t(Rd.HasColour ? 1 : 0) : -1;
    C.NodeRuns = true;
    C.NodeChunkLog2 = gl::Log2Floor(D.P.NodeChunkWords);
    return C;
}

sbr_result Kernel(sbr_world_render_data& D, const char* Function, const gl::KernelVariant& V, GLuint& Out)
{
    sbr_render_data& Rd = *D.Rd;
    const gl::KernelConfig C = ConfigOf(D);
    if (C != Rd.Config)
    {
        if (GLint(C.StorageBlocks()) > Rd.MaxComputeBlocks)
            return Fail(SBR_ERROR_UNSUPPORTED,
                        "%s: the world's pool needs %u storage buffers in the kernel, but %s allows %d "
                        "(GL_MAX_COMPUTE_SHADER_STORAGE_BLOCKS)",
                        Function, C.StorageBlocks(), Rd.Renderer.c_str(), Rd.MaxComputeBlocks);
        for (GLuint& P : D.Kernels)
        {
            if (P) Rd.G->glDeleteProgram(P);
            P = 0;
        }
        Rd.Config = C;
    }
    GLuint& P = D.Kernels[V.Key()];
    if (!P)
        if (sbr_result E = gl::CompileProgram(Rd, Function, "world ray-casting compute",
                                              {{GL_COMPUTE_SHADER, gl::WorldRaycastSource(C, V, D.UserShader)}}, true, P))
            return E;
    Out = P;
    return SBR_OK;
}

// The table around the eye's tile (the layout is in world_raycast.comp); Grid gets R, N, the
// layers and the eye tile's layer.
void BuildTable(sbr_world_render_data& D, const world::LocalPos& Eye, int32_t Grid[4])
{
    const sbr_world& W = *D.World;
    const int64_t R = int64_t(std::ceil(W.Desc.ViewDistance / double(W.Side))) + 1, N = 2 * R + 1;
    const int64_t Layers = int64_t(W.Desc.TileLayers), MinY = W.Desc.MinTileY;
    Grid[0] = int32_t(R);
    Grid[1] = int32_t(N);
    Grid[2] = int32_t(Layers);
    Grid[3] = int32_t(Eye.Tile.Y - MinY);
    // The 8-word entries, then each entry's root-cell channel values (4 words a channel).
    const size_t Entries = size_t(N * N * Layers), Channels = D.Rd->Layout.Slots.size();
    D.Table.assign(Entries * (8 + 4 * Channels), 0u);
    for (const auto& KV : D.Tiles)
    {
        const GpuTile& G = KV.second;
        if (G.Shown.Level < 0) continue;
        const int64_t X = G.Key.X - Eye.Tile.X + R, Z = G.Key.Z - Eye.Tile.Z + R, Y = G.Key.Y - MinY;
        if (X < 0 || Z < 0 || Y < 0 || X >= N || Z >= N || Y >= Layers) continue;
        const auto It = W.Tiles.find(G.Key);
        const int32_t Wanted = It != W.Tiles.end() ? It->second->Wanted : -1;
        const bool Leaves = Wanted >= 0 && G.Shown.Level >= Wanted;
        const size_t At = size_t((Y * N + Z) * N + X);
        uint32_t* E = &D.Table[At * 8];
        E[0] = G.Shown.Base;
        E[1] = G.Shown.RootBlk;
        E[2] = G.Shown.RootSlot;
        E[3] = 0x80000000u | uint32_t(G.Shown.Level) | (G.Shown.MaxDepth << 8) | (Leaves ? 0x10000u : 0u);
        E[4] = G.Shown.RootAttr[0];
        E[5] = G.Shown.RootAttr[1];
        if (Channels && G.Shown.RootValues.size() == 4 * Channels)
            std::copy(G.Shown.RootValues.begin(), G.Shown.RootValues.end(), &D.Table[Entries * 8 + At * 4 * Channels]);
    }
}

} // namespace

sbr_result SetUserShader(sbr_world_render_data& D, const char* Function, const char* Source)
{
    sbr_render_data& Rd = *D.Rd;
    gl::KernelVariant U;
    U.Shading = 4;
    auto DropUserVariants = [&] {
        for (int K = 0; K < gl::kKernelVariants; ++K)
            if ((K & U.Key()) == U.Key() && D.Kernels[K])
            {
                Rd.G->glDeleteProgram(D.Kernels[K]);
                D.Kernels[K] = 0;
            }
    };
    if (!Source)
    {
        DropUserVariants();
        D.UserShader.clear();
        return SBR_OK;
    }
    const gl::KernelConfig C = ConfigOf(D);
    GLuint P = 0;
    if (gl::CompileProgram(Rd, Function, "world user shading compute", {{GL_COMPUTE_SHADER, gl::WorldRaycastSource(C, U, Source)}},
                           false, P) != SBR_OK)
    {
        const std::string Why = gl::UserShaderError(SBR_GetLastError());
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: %s", Function, Why.c_str());
    }
    DropUserVariants();
    D.UserShader = Source;
    // Kept where the kernels are compiled for this configuration (else Kernel() compiles afresh).
    if (C == Rd.Config) D.Kernels[U.Key()] = P;
    else Rd.G->glDeleteProgram(P);
    return SBR_OK;
}

uint64_t GpuBytes(const sbr_world_render_data& D)
{
    const sbr_render_data& Rd = *D.Rd;
    uint64_t Bytes = Rd.Meta.Bytes + Rd.Stats.Bytes + Rd.Tiles.Bytes + Rd.SlotBytes * gl::kRingSlots;
    for (const gl::GpuBuffer& B : Rd.BlockChunks) Bytes += B.Bytes;
    for (const gl::GpuBuffer& B : Rd.RecChunks) Bytes += B.Bytes;
    Bytes += uint64_t(Rd.TexW) * Rd.TexH * 8 + uint64_t(Rd.CellW) * Rd.CellH * 16;
    return Bytes;
}

sbr_result DrawFrame(sbr_world_render_data& D, const char* Function, const sbr_world_camera& Camera,
                     const sbr_render_options& Opt, const sbr_gpu_target& T, sbr_gpu_frame_stats& St)
{
    sbr_render_data& Rd = *D.Rd;
    const gl::Api& G = *Rd.G;
    const sbr_world& W = *D.World;
    const auto T0 = gl::Clock::now();
    sbr_view_data View = Camera.View;
    View.Position = sbr_dvec3{0, 0, 0};
    if (sbr_result E = gl::CheckView(Function, &View, Opt)) return E;
    if (Opt.Shading == SBR_SHADING_USER && D.UserShader.empty())
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: SBR_SHADING_USER needs a shader (SBR_SetWorldRenderShader)", Function);
    // The world's palette, where the kernel shades a "material" channel with it.
    if (Rd.Layout.Find("material") >= 0)
    {
        uint64_t PaletteBytes = 0;
        if (sbr_result E = gl::UploadPalette(Rd, Function, W.Palette.data(), PaletteBytes)) return E;
    }
    sbr_world_pos EyeP = Camera.Eye;
    if (!world::Normalise(EyeP)) return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: the eye's offset is not finite", Function);
    const world::LocalPos Eye = world::Localise(EyeP, W.T);
    const uint32_t Wd = View.Width, Ht = View.Height;
    if (sbr_result E = gl::EnsureFrameImages(Rd, Function, Wd, Ht, T.Cells != nullptr)) return E;
    while (G.glGetError() != GL_NO_ERROR) {} // the caller's, not ours
    Rd.DebugErrors.clear();

    gl::KernelVariant V;
    V.Shading = int(Opt.Shading);
    V.Shadows = Opt.Shadows != 0 && Opt.Shading == SBR_SHADING_FULL;
    V.Cells = T.Cells != nullptr;
    GLuint K = 0;
    if (sbr_result E = Kernel(D, Function, V, K)) return E;

    int32_t Grid[4];
    BuildTable(D, Eye, Grid);
    uint32_t Grown = 0;
    const uint64_t TableBytes = std::max<uint64_t>(D.Table.size() * 4, 16);
    if (sbr_result E = gl::Reserve(Rd, Function, Rd.Tiles, TableBytes, std::max(TableBytes, Rd.Limit), 0, Grown)) return E;
    G.glNamedBufferSubData(Rd.Tiles.Id, 0, GLsizeiptr(D.Table.size() * 4), D.Table.data());

    const double Fov = View.FovY == 0 ? kPi / 3 : View.FovY;
    const double TanHalf = std::tan(Fov / 2);
    float Light[3];
    uint32_t Miss;
    sbr::ShadingSetup(Opt, Light, Miss);
    const gl::Uniforms U{G, K, D.Fp64};
    G.glProgramUniform2i(K, U.Loc("uSize"), GLint(Wd), GLint(Ht));
    U.Vec3("uEye", Eye.L[0], Eye.L[1], Eye.L[2]);
    U.Vec3("uForward", View.Forward.X, View.Forward.Y, View.Forward.Z);
    U.Vec3("uRight", View.Right.X, View.Right.Y, View.Right.Z);
    U.Vec3("uUp", View.Up.X, View.Up.Y, View.Up.Z);
    U.Real("uTanHalf", TanHalf);
    U.Real("uLod", Opt.LodPixels * 2 * TanHalf / Ht);
    U.Real("uVoxelSize", W.Desc.VoxelSize);
    U.Real("uSide", double(W.Side));
    U.Real("uMaxT", W.Desc.ViewDistance);
    G.glProgramUniform4i(K, U.Loc("uGrid"), Grid[0], Grid[1], Grid[2], Grid[3]);
    G.glProgramUniform3f(K, U.Loc("uLight"), Light[0], Light[1], Light[2]);
    G.glProgramUniform1ui(K, U.Loc("uMiss"), Miss);

    const bool DepthMode = Opt.Shading == SBR_SHADING_DEPTH && (T.RGBA || T.PNGPath || T.Present);
    gl::BindFrameOutputs(Rd, Wd, Ht, Miss, DepthMode, T.Cells != nullptr);
    gl::BindScene(Rd);
    G.glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT | GL_BUFFER_UPDATE_BARRIER_BIT);
    gl::TimedDispatch(Rd, Wd, Ht, DepthMode, K, (Wd + gl::kWorkGroupX - 1) / gl::kWorkGroupX,
                      (Ht + gl::kWorkGroupY - 1) / gl::kWorkGroupY);
    if (sbr_result E = gl::CheckGl(Rd, Function, "dispatching the world ray-casting kernel")) return E;
    if (sbr_result E = gl::FinishFrame(Rd, Function, T, Wd, Ht, St)) return E;
    St.WallMs = gl::MsSince(T0);
    return SBR_OK;
}

} // namespace wgpu
} // namespace sbr
