// The GPU renderer's C API (sabre.h): SBR_CreateRenderData checks the options, makes or adopts
// the context and uploads the scene; SBR_UpdateRenderData / SBR_UpdateRenderDataRanges send what
// edits changed; SBR_DrawRenderData renders a frame; SBR_RenderImageGPU does all three once. The
// work is in render_context.cpp, render_residency.cpp and render_frame.cpp (render_data.h).
#include "core/error.h"
#include "render/render_data.h"
#include "render/render_internal.h"

#include <cctype>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

using namespace sbr::gl;

namespace {

sbr_result LoadApi(const char* Function, const Api*& G)
{
    const char* Why = nullptr;
    G = Load(&Why);
    if (!G) return sbr::Fail(SBR_ERROR_UNSUPPORTED, "%s: %s", Function, Why ? Why : "OpenGL is not available");
    return SBR_OK;
}

} // namespace

// Releases every GL object, on the render data's own context.
sbr_render_data::~sbr_render_data()
{
    if (!G) return;
    CurrentScope Scope(*G, Egl);
    if (G->glGetString(GL_VERSION))
    {
        for (GpuBuffer& B : BlockChunks)
            if (B.Id) G->glDeleteBuffers(1, &B.Id);
        for (GpuBuffer& B : RecChunks)
            if (B.Id) G->glDeleteBuffers(1, &B.Id);
        for (GLsync& Fence : Fences)
            if (Fence) G->glDeleteSync(Fence);
        if (Ring)
        {
            if (RingMap) G->glUnmapNamedBuffer(Ring);
            G->glDeleteBuffers(1, &Ring);
        }
        for (GpuBuffer* B : {&Meta, &Stats, &Tiles, &Palette})
            if (B->Id) G->glDeleteBuffers(1, &B->Id);
        for (GLuint Prog : Variants)
            if (Prog) G->glDeleteProgram(Prog);
        for (GLuint Prog : {Beam, DepthGrey, Present})
            if (Prog) G->glDeleteProgram(Prog);
        if (Vao) G->glDeleteVertexArrays(1, &Vao);
        if (ColourTex) G->glDeleteTextures(1, &ColourTex);
        for (GLuint Tex : {DepthTex, CellTex, NoCellTex})
            if (Tex) G->glDeleteTextures(1, &Tex);
        if (Queries[0]) G->glDeleteQueries(5, Queries);
        if (Debug) G->glDebugMessageCallback(nullptr, nullptr);
    }
    if (Egl.Ctx != EGL_NO_CONTEXT) DestroyHeadless(*G, Egl);
}

extern "C" {

SBR_API sbr_result SBR_CreateRenderData(const sbr_svo* Scene, const sbr_render_data_options* Options,
                                        sbr_render_data** OutRenderData)
{
    static const char* const F = "SBR_CreateRenderData";
    return sbr::Guard(F, [&]() -> sbr_result {
        if (!OutRenderData) return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: OutRenderData is NULL", F);
        *OutRenderData = nullptr;
        if (!Scene) return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: Scene is NULL", F);
        sbr_render_data_options O{};
        if (Options) O = *Options;
        // The enums read as integers: an out-of-range value from C is refused without undefined
        // behaviour (UBSan's enum check, GPU tests under the sanitizer stage).
        static_assert(sizeof(sbr_gl_context) == sizeof(int) && sizeof(sbr_gpu_precision) == sizeof(int),
                      "int-sized enums");
        int Context, Precision;
        std::memcpy(&Context, &O.Context, sizeof Context);
        std::memcpy(&Precision, &O.Precision, sizeof Precision);
        if (Context != SBR_GL_CONTEXT_CURRENT && Context != SBR_GL_CONTEXT_HEADLESS)
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: unknown Options->Context %d", F, int(Context));
        if (Precision < SBR_GPU_PRECISION_AUTO || Precision > SBR_GPU_PRECISION_DOUBLE)
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: unknown Options->Precision %d", F, int(Precision));
        if (O.EglPlatform > 2)
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: Options->EglPlatform %u is not 0, 1 or 2", F, O.EglPlatform);
        const Api* G = nullptr;
        if (sbr_result E = LoadApi(F, G)) return E;
        std::unique_ptr<sbr_render_data> Rd(new sbr_render_data());
        Rd->Debug = O.Debug != 0;
        Rd->BeamOn = O.NoBeam == 0;
        if (O.Context == SBR_GL_CONTEXT_HEADLESS)
        {
            if (sbr_result E = CreateHeadless(F, *G, int(O.EglPlatform), 4, 5, Rd->Debug, Rd->Egl)) return E;
            Rd->Platform = "EGL " + Rd->Egl.Platform;
        }
        else Rd->Platform = "current context";
        Rd->G = G; // from here on the destructor releases what was made
        CurrentScope Scope(*G, Rd->Egl);
        if (!Scope.Ok()) return sbr::Fail(SBR_ERROR_INTERNAL, "%s: cannot make the headless context current", F);
        if (sbr_result E = InitContext(*Rd, F, O)) return E;
        if (sbr_result E = CreateObjects(*Rd, F, O.StagingBytes)) return E;
        CopySceneParams(*Rd, *Scene);
        sbr_gpu_update_stats St{};
        if (sbr_result E = Upload(*Rd, F, *Scene, nullptr, nullptr, 0, St)) return E;
        uint32_t Recompiled = 0;
        if (sbr_result E = EnsureKernel(*Rd, F, WantDouble(O, Scene->MaxDepth), Recompiled)) return E;
        if (sbr_result E = CheckGl(*Rd, F, "creating the render data")) return E;
        *OutRenderData = Rd.release();
        return SBR_OK;
    });
}

SBR_API void SBR_DestroyRenderData(sbr_render_data* RenderData)
{
    try
    {
        delete RenderData;
    }
    catch (...)
    {
    }
}

} // extern "C"

std::string sbr::gl::UserShaderError(const std::string& Msg)
{
    const std::string Tag = std::to_string(kUserShaderString) + ":";
    for (size_t At = Msg.find(Tag); At != std::string::npos; At = Msg.find(Tag, At + 1))
    {
        if (At > 0 && std::isdigit(static_cast<unsigned char>(Msg[At - 1]))) continue;
        size_t P = At + Tag.size(), Q = P;
        while (Q < Msg.size() && std::isdigit(static_cast<unsigned char>(Msg[Q]))) ++Q;
        if (Q == P) continue;
        const std::string Line = Msg.substr(P, Q - P);
        size_t Text = Msg.find(':', Q);
        size_t End = Msg.find('\n', Q);
        if (Text == std::string::npos || (End != std::string::npos && Text > End)) Text = Q;
        return "user shader line " + Line + ":" + Msg.substr(Text + 1, (End == std::string::npos ? Msg.size() : End) - Text - 1);
    }
    return "the user shader does not compile: " + Msg;
}

extern "C" {

SBR_API sbr_result SBR_SetRenderShader(sbr_render_data* Rd, const char* Source)
{
    static const char* const F = "SBR_SetRenderShader";
    return sbr::Guard(F, [&]() -> sbr_result {
        if (!Rd) return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: RenderData is NULL", F);
        CurrentScope Scope(*Rd->G, Rd->Egl);
        if (!Scope.Ok()) return sbr::Fail(SBR_ERROR_INTERNAL, "%s: cannot make the headless context current", F);
        auto DropUserVariants = [&] {
            KernelVariant U;
            U.Shading = 4;
            for (int K = 0; K < kKernelVariants; ++K)
                if ((K & U.Key()) == U.Key() && Rd->Variants[K])
                {
                    Rd->G->glDeleteProgram(Rd->Variants[K]);
                    Rd->Variants[K] = 0;
                }
        };
        if (!Source)
        {
            DropUserVariants();
            Rd->UserShader.clear();
            return SBR_OK;
        }
        KernelVariant V;
        V.Shading = 4;
        V.Beam = Rd->BeamOn;
        GLuint P = 0;
        if (CompileProgram(*Rd, F, "user shading compute", {{GL_COMPUTE_SHADER, RaycastSource(Rd->Config, V, Source)}}, false,
                           P) != SBR_OK)
        {
            const std::string Why = UserShaderError(SBR_GetLastError());
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: %s", F, Why.c_str());
        }
        DropUserVariants();
        Rd->UserShader = Source;
        Rd->Variants[V.Key()] = P;
        return SBR_OK;
    });
}

} // extern "C"

namespace {

// Changes (the old list, records as stream 0's bytes) or BlockRanges (record indices) as the
// uploader's ranges.
std::vector<ChangeRange> ToRanges(const sbr_block_change* Changes, const sbr_block_range* BlockRanges, size_t Count)
{
    std::vector<ChangeRange> Out(Count);
    for (size_t I = 0; I < Count; ++I)
    {
        ChangeRange& R = Out[I];
        if (Changes)
        {
            const sbr_block_change& C = Changes[I];
            R = {C.Block, C.NodeBegin, C.NodeEnd, C.FarPtrBegin, C.FarPtrEnd, C.AttrBegin, C.AttrEnd, 0, true};
        }
        else
        {
            const sbr_block_range& C = BlockRanges[I];
            R = {C.Block, C.NodeBegin, C.NodeEnd, C.FarPtrBegin, C.FarPtrEnd, C.RecordBegin, C.RecordEnd, C.ChannelMask, false};
        }
    }
    return Out;
}

sbr_result Update(const char* F, sbr_render_data* Rd, const sbr_svo* Scene, const uint32_t* Blocks,
                  const sbr_block_change* Changes, const sbr_block_range* BlockRanges, bool Ranges, size_t Count,
                  uint32_t Flags, sbr_gpu_update_stats* OutStats)
{
    return sbr::Guard(F, [&]() -> sbr_result {
        if (OutStats) *OutStats = sbr_gpu_update_stats{};
        if (!Rd || !Scene) return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: %s is NULL", F, !Rd ? "RenderData" : "Scene");
        if (!Blocks && !Changes && !BlockRanges && Count)
            return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: %s is NULL but the count is %zu", F,
                             Ranges ? (BlockRanges || !Changes ? "Ranges" : "Changes") : "Blocks", Count);
        // Nothing listed in a range list is not a full upload: the list passed is never NULL.
        const std::vector<ChangeRange> List = Ranges ? ToRanges(Changes, BlockRanges, Count) : std::vector<ChangeRange>{};
        static const ChangeRange kNothing{};
        const ChangeRange* Listed = Ranges ? (List.empty() ? &kNothing : List.data()) : nullptr;
        if (Flags & ~uint32_t(SBR_GPU_UPDATE_WAIT))
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: unknown Flags 0x%x", F, Flags);
        if (Scene->MaxDepth != Rd->MaxDepth || Scene->AttrStride != Rd->AttrStride || Scene->HasColour != Rd->HasColour ||
            Scene->HasNormal != Rd->HasNormal)
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT,
                             "%s: Scene (depth %u) is not the scene the render data was created from (depth %u, same "
                             "attributes required)",
                             F, Scene->MaxDepth, Rd->MaxDepth);
        if (ChannelLayoutOf(*Scene) != Rd->Layout)
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT,
                             "%s: Scene's channels differ from those the render data was created with (%zu channels); "
                             "create a new render data for it",
                             F, Rd->Layout.Slots.size());
        CurrentScope Scope(*Rd->G, Rd->Egl);
        if (!Scope.Ok()) return sbr::Fail(SBR_ERROR_INTERNAL, "%s: cannot make the headless context current", F);
        if (!Rd->G->glGetString(GL_VERSION)) return sbr::Fail(SBR_ERROR_UNSUPPORTED, "%s: no current OpenGL context", F);
        while (Rd->G->glGetError() != GL_NO_ERROR) {}
        const auto T0 = Clock::now();
        sbr_gpu_update_stats St{};
        if (sbr_result E = Upload(*Rd, F, *Scene, Blocks, Listed, Count, St))
            return E;
        uint32_t Recompiled = 0;
        if (sbr_result E = EnsureKernel(*Rd, F, Rd->Config.Fp64, Recompiled)) return E;
        St.Recompiled = Recompiled;
        if (Flags & SBR_GPU_UPDATE_WAIT)
            if (sbr_result E = WaitForUploads(*Rd, F)) return E;
        St.WallMs = MsSince(T0);
        if (OutStats) *OutStats = St;
        return SBR_OK;
    });
}

} // namespace

extern "C" {

SBR_API sbr_result SBR_UpdateRenderData(sbr_render_data* Rd, const sbr_svo* Scene, const uint32_t* Blocks, size_t BlockCount,
                                        sbr_gpu_update_stats* OutStats)
{
    return Update("SBR_UpdateRenderData", Rd, Scene, Blocks, nullptr, nullptr, false, BlockCount, 0, OutStats);
}

SBR_API sbr_result SBR_UpdateRenderDataRanges(sbr_render_data* Rd, const sbr_svo* Scene, const sbr_block_change* Changes,
                                              size_t Count, uint32_t Flags, sbr_gpu_update_stats* OutStats)
{
    return Update("SBR_UpdateRenderDataRanges", Rd, Scene, nullptr, Changes, nullptr, true, Count, Flags, OutStats);
}

SBR_API sbr_result SBR_UpdateRenderDataBlockRanges(sbr_render_data* Rd, const sbr_svo* Scene, const sbr_block_range* Ranges,
                                                   size_t Count, uint32_t Flags, sbr_gpu_update_stats* OutStats)
{
    return Update("SBR_UpdateRenderDataBlockRanges", Rd, Scene, nullptr, nullptr, Ranges, true, Count, Flags, OutStats);
}

SBR_API sbr_result SBR_DrawRenderData(sbr_render_data* Rd, const sbr_view_data* View, const sbr_render_options* Options,
                                      const sbr_gpu_target* Target, sbr_gpu_frame_stats* OutStats)
{
    static const char* const F = "SBR_DrawRenderData";
    return sbr::Guard(F, [&]() -> sbr_result {
        if (OutStats) *OutStats = sbr_gpu_frame_stats{};
        if (!Rd || !View) return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: %s is NULL", F, !Rd ? "RenderData" : "View");
        sbr_render_options Opt{};
        if (Options) Opt = *Options;
        sbr_gpu_target T{};
        if (Target) T = *Target;
        CurrentScope Scope(*Rd->G, Rd->Egl);
        if (!Scope.Ok()) return sbr::Fail(SBR_ERROR_INTERNAL, "%s: cannot make the headless context current", F);
        if (!Rd->G->glGetString(GL_VERSION)) return sbr::Fail(SBR_ERROR_UNSUPPORTED, "%s: no current OpenGL context", F);
        sbr_gpu_frame_stats St{};
        if (sbr_result E = Draw(*Rd, F, View, Opt, T, St)) return E;
        if (OutStats) *OutStats = St;
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_GetRenderDataInfo(const sbr_render_data* Rd, sbr_render_data_info* Out)
{
    return sbr::Guard("SBR_GetRenderDataInfo", [&]() -> sbr_result {
        if (!Rd || !Out)
            return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_GetRenderDataInfo: %s is NULL", !Rd ? "RenderData" : "OutInfo");
        *Out = sbr_render_data_info{};
        std::snprintf(Out->Renderer, sizeof Out->Renderer, "%s", Rd->Renderer.c_str());
        std::snprintf(Out->Version, sizeof Out->Version, "%s", Rd->Version.c_str());
        std::snprintf(Out->Platform, sizeof Out->Platform, "%s", Rd->Platform.c_str());
        Out->MaxStorageBlockBytes = Rd->MaxSsbo;
        Out->BufferLimitBytes = Rd->Limit;
        Out->BlockBuffers = uint32_t(Rd->BlockChunks.size());
        Out->RecordBuffers = uint32_t(Rd->RecChunks.size());
        Out->Double = Rd->Config.Fp64 ? 1 : 0;
        uint64_t Bytes = Rd->Meta.Bytes + Rd->Stats.Bytes;
        for (const GpuBuffer& B : Rd->BlockChunks) Bytes += B.Bytes;
        for (const GpuBuffer& B : Rd->RecChunks) Bytes += B.Bytes;
        Out->GpuBytes = Bytes;
        Out->AttributeBytes = Rd->HasRecords ? Rd->RecUsed * 4 + Rd->BaseBytes : 0;
        Out->RawAttributeBytes = Rd->RawRecordBytes;
        Out->GLErrors = Rd->GLErrors;
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_RenderImageGPU(const sbr_svo* Scene, const sbr_view_data* View, const sbr_render_options* Options,
                                      uint8_t* OutRGBA, float* OutDepth, sbr_gpu_frame_stats* OutStats)
{
    static const char* const F = "SBR_RenderImageGPU";
    return sbr::Guard(F, [&]() -> sbr_result {
        if (OutStats) *OutStats = sbr_gpu_frame_stats{};
        if (!Scene || !View || !OutRGBA)
            return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: %s is NULL", F, !Scene ? "Scene" : !View ? "View" : "OutRGBA");
        const Api* G = nullptr;
        if (sbr_result E = LoadApi(F, G)) return E;
        sbr_render_data_options O{};
        O.Context = G->glGetString(GL_VERSION) ? SBR_GL_CONTEXT_CURRENT : SBR_GL_CONTEXT_HEADLESS;
        sbr_render_data* Rd = nullptr;
        if (sbr_result E = SBR_CreateRenderData(Scene, &O, &Rd)) return E;
        sbr_gpu_target T{};
        T.RGBA = OutRGBA;
        T.Depth = OutDepth;
        sbr_result E = SBR_DrawRenderData(Rd, View, Options, &T, OutStats);
        std::string Msg = E ? SBR_GetLastError() : "";
        SBR_DestroyRenderData(Rd);
        if (E) return sbr::Fail(E, "%s", Msg.c_str());
        return SBR_OK;
    });
}

} // extern "C"

namespace sbr {
namespace gl {

// For the tests (render/render_internal.h): compile a compute shader on the render data's context
// through the same path as the kernel, and delete it again.
sbr_result CompileComputeForTest(sbr_render_data* Rd, const char* Source)
{
    return sbr::Guard("CompileComputeForTest", [&]() -> sbr_result {
        CurrentScope Scope(*Rd->G, Rd->Egl);
        GLuint P = 0;
        if (sbr_result E = CompileProgram(*Rd, "CompileComputeForTest", "test compute", {{GL_COMPUTE_SHADER, Source}}, false, P))
            return E;
        Rd->G->glDeleteProgram(P);
        return SBR_OK;
    });
}

sbr_result RunKernelForTest(sbr_render_data* Rd, const char* Body, uint32_t Invocations, uint32_t OutWords, uint32_t* Out)
{
    static const char* const F = "RunKernelForTest";
    return sbr::Guard(F, [&]() -> sbr_result {
        CurrentScope Scope(*Rd->G, Rd->Egl);
        const Api& G = *Rd->G;
        GLuint P = 0;
        if (sbr_result E = CompileProgram(*Rd, F, "test compute", {{GL_COMPUTE_SHADER, TestKernelSource(Rd->Config, Body)}},
                                          true, P))
            return E;
        GLuint Buf = 0;
        G.glCreateBuffers(1, &Buf);
        std::vector<uint32_t> Zero(std::max<uint32_t>(OutWords, 1), 0);
        G.glNamedBufferStorage(Buf, GLsizeiptr(Zero.size() * 4), Zero.data(), GL_DYNAMIC_STORAGE_BIT);
        BindScene(*Rd);
        SetRootValues(*Rd, P);
        G.glBindBufferBase(GL_SHADER_STORAGE_BUFFER, Rd->Config.StorageBlocks(), Buf);
        G.glUseProgram(P);
        if (Invocations) G.glDispatchCompute((Invocations + 63) / 64, 1, 1);
        G.glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
        G.glGetNamedBufferSubData(Buf, 0, GLsizeiptr(uint64_t(OutWords) * 4), Out);
        G.glUseProgram(0);
        G.glDeleteBuffers(1, &Buf);
        G.glDeleteProgram(P);
        return CheckGl(*Rd, F, "running a test kernel");
    });
}

} // namespace gl
} // namespace sbr
