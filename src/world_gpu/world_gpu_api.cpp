// The world GPU API (sabre.h, "Worlds on the GPU"): create (the context through render's, the
// pool, the change sink), update, stats, draw, destroy and the one-shot SBR_RenderWorldGPU.
#include "world_gpu/world_gpu.h"

#include "core/error.h"

#include <cstring>
#include <string>

using namespace sbr;
using namespace sbr::wgpu;

sbr_world_render_data::~sbr_world_render_data()
{
    if (Sink && !Sink->WorldGone && World) world::DetachChangeSink(*World, Sink.get());
    if (Rd && Rd->G)
    {
        gl::CurrentScope Scope(*Rd->G, Rd->Egl);
        if (Rd->G->glGetString(GL_VERSION))
            for (GLuint P : Kernels)
                if (P) Rd->G->glDeleteProgram(P);
    }
}

namespace {

sbr_result Enter(const char* F, sbr_world_render_data* D, const sbr_world* World)
{
    if (!D || !World) return Fail(SBR_ERROR_NULL_POINTER, "%s: %s is NULL", F, !D ? "RenderData" : "World");
    if (D->World != World || D->Sink->WorldGone)
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: World is not the world the render data was created for", F);
    return SBR_OK;
}

// SBR_CreateWorldRenderData after its guard; Exact: the pool just holds the tiles resident now
// (a one-shot frame), whatever Options->PoolBytes says.
sbr_result Create(const char* F, const sbr_world* World, const sbr_world_render_options* Options, bool Exact,
                  sbr_world_render_data** OutRenderData)
{
    if (!OutRenderData) return Fail(SBR_ERROR_NULL_POINTER, "%s: OutRenderData is NULL", F);
    *OutRenderData = nullptr;
    if (!World) return Fail(SBR_ERROR_NULL_POINTER, "%s: World is NULL", F);
    sbr_world_render_options O{};
    if (Options) O = *Options;
    // Buffers of 64 MiB by default: a heap's last buffer is cut to the heap's share of the
    // pool, so the capacity stays close to the pool's bytes.
    if (!O.Render.MaxBufferBytes) O.Render.MaxBufferBytes = uint64_t(64) << 20;
    // The enums read as integers (an out-of-range value from C is refused without undefined behaviour).
    int Context, Precision;
    std::memcpy(&Context, &O.Render.Context, sizeof Context);
    std::memcpy(&Precision, &O.Render.Precision, sizeof Precision);
    if (Context != SBR_GL_CONTEXT_CURRENT && Context != SBR_GL_CONTEXT_HEADLESS)
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: unknown Options->Render.Context %d", F, Context);
    if (Precision < SBR_GPU_PRECISION_AUTO || Precision > SBR_GPU_PRECISION_DOUBLE)
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: unknown Options->Render.Precision %d", F, Precision);
    if (O.Render.EglPlatform > 2)
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: Options->Render.EglPlatform %u is not 0, 1 or 2", F,
                    O.Render.EglPlatform);
    const char* Why = nullptr;
    const gl::Api* G = gl::Load(&Why);
    if (!G) return Fail(SBR_ERROR_UNSUPPORTED, "%s: %s", F, Why ? Why : "OpenGL is not available");
    std::unique_ptr<sbr_world_render_data> D(new sbr_world_render_data());
    D->Rd.reset(new sbr_render_data());
    sbr_render_data* Rd = D->Rd.get();
    Rd->Debug = O.Render.Debug != 0;
    if (O.Render.Context == SBR_GL_CONTEXT_HEADLESS)
    {
        if (sbr_result E = gl::CreateHeadless(F, *G, int(O.Render.EglPlatform), 4, 5, Rd->Debug, Rd->Egl)) return E;
        Rd->Platform = "EGL " + Rd->Egl.Platform;
    }
    else Rd->Platform = "current context";
    Rd->G = G; // from here on the destructor releases what was made
    gl::CurrentScope Scope(*G, Rd->Egl);
    if (!Scope.Ok()) return Fail(SBR_ERROR_INTERNAL, "%s: cannot make the headless context current", F);
    if (sbr_result E = gl::InitContext(*Rd, F, O.Render)) return E;
    if (sbr_result E = gl::CreateObjects(*Rd, F, O.Render.StagingBytes)) return E;
    Rd->HasColour = World->HasColour;
    Rd->HasNormal = World->HasNormal;
    Rd->AttrStride = 4u * ((World->HasColour ? 1u : 0u) + (World->HasNormal ? 1u : 0u));
    // Stream 0 holds the built-ins; a world with user channels has a stream for each (every
    // tile has the world's table) and the kernel reads them through its channel layout.
    const uint32_t Users = World->Table.Count - (uint32_t(World->HasColour) + uint32_t(World->HasNormal));
    Rd->HasRecords = Rd->AttrStride != 0 || Users != 0;
    Rd->Streams = 1 + Users;
    Rd->StreamStride.assign(Rd->Streams, 0);
    Rd->StreamStride[0] = Rd->AttrStride;
    if (Users)
    {
        Rd->Layout = gl::ChannelLayoutOf(World->Table, World->HasColour, World->HasNormal);
        for (const gl::ChannelSlot& C : Rd->Layout.Slots)
            if (C.Stream) Rd->StreamStride[C.Stream] = C.Bytes;
    }
    D->World = World;
    D->Budget = O.UploadBudgetBytes ? O.UploadBudgetBytes : (uint64_t(8) << 20);
    D->Fp64 = Precision == SBR_GPU_PRECISION_DOUBLE;
    if (sbr_result E2 = InitPool(*D, F, O.PoolBytes, Exact)) return E2;
    D->Sink = world::AttachChangeSink(*World);
    // Everything resident now is pending.
    sbr_world_gpu_stats St{};
    if (sbr_result E2 = wgpu::Update(*D, F, false, St)) return E2;
    D->Last = St;
    *OutRenderData = D.release();
    return SBR_OK;
}

} // namespace

extern "C" {

SBR_API sbr_result SBR_CreateWorldRenderData(const sbr_world* World, const sbr_world_render_options* Options,
                                             sbr_world_render_data** OutRenderData)
{
    static const char* const F = "SBR_CreateWorldRenderData";
    return Guard(F, [&]() -> sbr_result { return Create(F, World, Options, false, OutRenderData); });
}

SBR_API sbr_result SBR_SetWorldRenderShader(sbr_world_render_data* D, const char* Source)
{
    static const char* const F = "SBR_SetWorldRenderShader";
    return Guard(F, [&]() -> sbr_result {
        if (!D) return Fail(SBR_ERROR_NULL_POINTER, "%s: RenderData is NULL", F);
        gl::CurrentScope Scope(*D->Rd->G, D->Rd->Egl);
        if (!Scope.Ok()) return Fail(SBR_ERROR_INTERNAL, "%s: cannot make the headless context current", F);
        return SetUserShader(*D, F, Source);
    });
}

SBR_API void SBR_DestroyWorldRenderData(sbr_world_render_data* RenderData)
{
    try
    {
        delete RenderData;
    }
    catch (...)
    {
    }
}

SBR_API sbr_result SBR_UpdateWorldRenderData(sbr_world_render_data* D, const sbr_world* World, uint32_t Flags,
                                             sbr_world_gpu_stats* OutStats)
{
    static const char* const F = "SBR_UpdateWorldRenderData";
    return Guard(F, [&]() -> sbr_result {
        if (OutStats) *OutStats = sbr_world_gpu_stats{};
        if (sbr_result E = Enter(F, D, World)) return E;
        if (Flags & ~uint32_t(SBR_WORLD_GPU_UPLOAD_ALL)) return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: unknown Flags 0x%x", F, Flags);
        gl::CurrentScope Scope(*D->Rd->G, D->Rd->Egl);
        if (!Scope.Ok()) return Fail(SBR_ERROR_INTERNAL, "%s: cannot make the headless context current", F);
        if (!D->Rd->G->glGetString(GL_VERSION)) return Fail(SBR_ERROR_UNSUPPORTED, "%s: no current OpenGL context", F);
        sbr_world_gpu_stats St{};
        if (sbr_result E = wgpu::Update(*D, F, (Flags & SBR_WORLD_GPU_UPLOAD_ALL) != 0, St)) return E;
        D->Last = St;
        if (OutStats) *OutStats = St;
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_GetWorldRenderDataStats(const sbr_world_render_data* D, sbr_world_gpu_stats* OutStats)
{
    return Guard("SBR_GetWorldRenderDataStats", [&]() -> sbr_result {
        if (!D || !OutStats)
            return Fail(SBR_ERROR_NULL_POINTER, "SBR_GetWorldRenderDataStats: %s is NULL", !D ? "RenderData" : "OutStats");
        *OutStats = D->Last;
        PoolStats(*D, *OutStats);
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_DrawWorld(sbr_world_render_data* D, const sbr_world* World, const sbr_world_camera* Camera,
                                 const sbr_render_options* Options, const sbr_gpu_target* Target,
                                 sbr_world_frame_stats* OutStats)
{
    static const char* const F = "SBR_DrawWorld";
    return Guard(F, [&]() -> sbr_result {
        if (OutStats) *OutStats = sbr_world_frame_stats{};
        if (sbr_result E = Enter(F, D, World)) return E;
        if (!Camera) return Fail(SBR_ERROR_NULL_POINTER, "%s: Camera is NULL", F);
        sbr_render_options Opt{};
        if (Options) Opt = *Options;
        sbr_gpu_target T{};
        if (Target) T = *Target;
        gl::CurrentScope Scope(*D->Rd->G, D->Rd->Egl);
        if (!Scope.Ok()) return Fail(SBR_ERROR_INTERNAL, "%s: cannot make the headless context current", F);
        if (!D->Rd->G->glGetString(GL_VERSION)) return Fail(SBR_ERROR_UNSUPPORTED, "%s: no current OpenGL context", F);
        sbr_world_frame_stats St{};
        if (sbr_result E = wgpu::Update(*D, F, false, St.Gpu)) return E;
        D->Last = St.Gpu;
        if (sbr_result E = DrawFrame(*D, F, *Camera, Opt, T, St.Frame)) return E;
        if (OutStats) *OutStats = St;
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_RenderWorldGPU(const sbr_world* World, const sbr_world_camera* Camera,
                                      const sbr_render_options* Options, uint8_t* OutRGBA, float* OutDepth,
                                      sbr_gpu_frame_stats* OutStats)
{
    static const char* const F = "SBR_RenderWorldGPU";
    return Guard(F, [&]() -> sbr_result {
        if (OutStats) *OutStats = sbr_gpu_frame_stats{};
        if (!World || !Camera || !OutRGBA)
            return Fail(SBR_ERROR_NULL_POINTER, "%s: %s is NULL", F, !World ? "World" : !Camera ? "Camera" : "OutRGBA");
        const char* Why = nullptr;
        const gl::Api* G = gl::Load(&Why);
        if (!G) return Fail(SBR_ERROR_UNSUPPORTED, "%s: %s", F, Why ? Why : "OpenGL is not available");
        sbr_world_render_options O{};
        O.Render.Context = G->glGetString(GL_VERSION) ? SBR_GL_CONTEXT_CURRENT : SBR_GL_CONTEXT_HEADLESS;
        sbr_world_render_data* D = nullptr;
        if (sbr_result E = Create(F, World, &O, true, &D)) return E;
        sbr_gpu_target T{};
        T.RGBA = OutRGBA;
        T.Depth = OutDepth;
        sbr_world_frame_stats St{};
        sbr_result E = SBR_UpdateWorldRenderData(D, World, SBR_WORLD_GPU_UPLOAD_ALL, nullptr);
        if (!E) E = SBR_DrawWorld(D, World, Camera, Options, &T, &St);
        std::string Msg = E ? SBR_GetLastError() : "";
        SBR_DestroyWorldRenderData(D);
        if (E) return Fail(E, "%s", Msg.c_str());
        if (OutStats) *OutStats = St.Frame;
        return SBR_OK;
    });
}

} // extern "C"
