// The GL context as the renderer needs it: its limits and debug output checked, GL errors turned
// into results, and the programs built (the kernel per configuration and variant, the beam pass,
// depth shading and presentation).
#include "core/error.h"
#include "render/render_data.h"

#include <algorithm>
#include <cstring>
#include <string>
#include <vector>

namespace sbr {
namespace gl {

namespace {

void APIENTRY DebugCallback(GLenum Source, GLenum Type, GLuint Id, GLenum Severity, GLsizei Length,
                            const GLchar* Message, const void* User)
{
    (void)Source;
    (void)Id;
    (void)Length;
    if (Type != GL_DEBUG_TYPE_ERROR && Severity != GL_DEBUG_SEVERITY_HIGH) return;
    auto* Rd = static_cast<sbr_render_data*>(const_cast<void*>(User));
    if (Rd->DebugErrors.size() < 16) Rd->DebugErrors.push_back(Message ? Message : "(no message)");
}

const char* GlErrorName(GLenum E)
{
    switch (E)
    {
    case GL_INVALID_ENUM: return "GL_INVALID_ENUM";
    case GL_INVALID_VALUE: return "GL_INVALID_VALUE";
    case GL_INVALID_OPERATION: return "GL_INVALID_OPERATION";
    case GL_OUT_OF_MEMORY: return "GL_OUT_OF_MEMORY";
    case GL_INVALID_FRAMEBUFFER_OPERATION: return "GL_INVALID_FRAMEBUFFER_OPERATION";
    default: return "GL error";
    }
}

// A driver log with the names of the kernel's source strings appended (its messages name them by
// number).
std::string ExplainLog(const std::string& Log)
{
    std::string Out = Log;
    Out += "\n(source strings: ";
    for (int I = 0; I < kKernelSourceStrings; ++I)
    {
        Out += std::to_string(I) + " = " + RaycastSourceName(I);
        Out += I + 1 < kKernelSourceStrings ? ", " : ")";
    }
    return Out;
}

// The info log of a shader, or of a program.
std::string InfoLog(const Api& G, GLuint Object, bool Program)
{
    GLint Len = 0;
    if (Program) G.glGetProgramiv(Object, GL_INFO_LOG_LENGTH, &Len);
    else G.glGetShaderiv(Object, GL_INFO_LOG_LENGTH, &Len);
    std::string Log(size_t(std::max(Len, 1)), '\0');
    if (Program) G.glGetProgramInfoLog(Object, Len, nullptr, &Log[0]);
    else G.glGetShaderInfoLog(Object, Len, nullptr, &Log[0]);
    Log.resize(std::strlen(Log.c_str()));
    return Log;
}

// Forgets the GL errors a failed compile or link raised: the failure itself is the error reported.
void DropErrors(sbr_render_data& Rd)
{
    Rd.DebugErrors.clear();
    while (Rd.G->glGetError() != GL_NO_ERROR) {}
}

} // namespace

sbr_result CheckGl(sbr_render_data& Rd, const char* Function, const char* What)
{
    const Api& G = *Rd.G;
    GLenum First = GL_NO_ERROR;
    for (int I = 0; I < 16; ++I)
    {
        GLenum E = G.glGetError();
        if (E == GL_NO_ERROR) break;
        if (First == GL_NO_ERROR) First = E;
        ++Rd.GLErrors;
    }
    if (First == GL_NO_ERROR && Rd.DebugErrors.empty()) return SBR_OK;
    std::string Msg = Rd.DebugErrors.empty() ? std::string() : Rd.DebugErrors.front();
    if (First == GL_NO_ERROR) ++Rd.GLErrors;
    Rd.DebugErrors.clear();
    if (First == GL_OUT_OF_MEMORY)
        return sbr::Fail(SBR_ERROR_OUT_OF_MEMORY, "%s: the GPU is out of memory (%s)%s%s", Function, What,
                         Msg.empty() ? "" : ": ", Msg.c_str());
    return sbr::Fail(SBR_ERROR_INTERNAL, "%s: %s while %s%s%s", Function, First != GL_NO_ERROR ? GlErrorName(First) : "GL error",
                     What, Msg.empty() ? "" : ": ", Msg.c_str());
}

sbr_result CompileProgram(sbr_render_data& Rd, const char* Function, const char* Name,
                          const std::vector<std::pair<GLenum, std::string>>& Stages, bool Explain, GLuint& Out)
{
    const Api& G = *Rd.G;
    Out = 0;
    GLuint P = G.glCreateProgram();
    std::vector<GLuint> Shaders;
    auto Cleanup = [&] {
        for (GLuint S : Shaders) G.glDeleteShader(S);
    };
    for (const auto& St : Stages)
    {
        GLuint S = G.glCreateShader(St.first);
        Shaders.push_back(S);
        const GLchar* Src = St.second.c_str();
        G.glShaderSource(S, 1, &Src, nullptr);
        G.glCompileShader(S);
        GLint Ok = 0;
        G.glGetShaderiv(S, GL_COMPILE_STATUS, &Ok);
        if (!Ok)
        {
            const std::string Log = InfoLog(G, S, false);
            Cleanup();
            G.glDeleteProgram(P);
            DropErrors(Rd);
            return sbr::Fail(SBR_ERROR_UNSUPPORTED, "%s: the %s shader does not compile on %s: %s", Function, Name,
                             Rd.Renderer.c_str(), (Explain ? ExplainLog(Log) : Log).c_str());
        }
        G.glAttachShader(P, S);
    }
    G.glLinkProgram(P);
    GLint Ok = 0;
    G.glGetProgramiv(P, GL_LINK_STATUS, &Ok);
    Cleanup();
    if (!Ok)
    {
        const std::string Log = InfoLog(G, P, true);
        G.glDeleteProgram(P);
        DropErrors(Rd);
        return sbr::Fail(SBR_ERROR_UNSUPPORTED, "%s: the %s program does not link on %s: %s", Function, Name,
                         Rd.Renderer.c_str(), Log.c_str());
    }
    Out = P;
    return CheckGl(Rd, Function, "building a shader program");
}

sbr_result EnsureKernel(sbr_render_data& Rd, const char* Function, bool Fp64, uint32_t& Recompiled)
{
    KernelConfig C;
    C.Fp64 = Fp64;
    C.EntriesPerBlock = sbr::kEntriesPerBlock;
    C.BlockWords = BlockWords(Rd);
    C.BlocksPerChunk = uint32_t(Rd.Limit / (uint64_t(C.BlockWords) * 4));
    C.BlockChunks = uint32_t(std::max<size_t>(1, Rd.BlockChunks.size()));
    C.RecWords = Rd.AttrStride / 4;
    C.RecChunkLog2 = Log2Floor(Rd.Limit / 4);
    C.RecChunks = Rd.HasRecords ? uint32_t(std::max<size_t>(1, Rd.RecChunks.size())) : 0;
    C.Streams = Rd.Streams;
    C.Channels = Rd.Layout;
    C.ColourWord = Rd.HasColour ? int32_t(0) : -1;
    C.NormalWord = Rd.HasNormal ? int32_t(Rd.HasColour ? 1 : 0) : -1;
    if (Rd.Raycast && C == Rd.Config) return SBR_OK;
    if (GLint(C.StorageBlocks()) > Rd.MaxComputeBlocks)
        return sbr::Fail(SBR_ERROR_UNSUPPORTED,
                         "%s: the scene needs %u storage buffers in the kernel, but %s allows %d "
                         "(GL_MAX_COMPUTE_SHADER_STORAGE_BLOCKS)",
                         Function, C.StorageBlocks(), Rd.Renderer.c_str(), Rd.MaxComputeBlocks);
    GLuint P = 0, B = 0;
    KernelVariant V;
    V.Beam = true;
    if (sbr_result E = CompileProgram(Rd, Function, "ray-casting compute", {{GL_COMPUTE_SHADER, RaycastSource(C, V)}}, true, P))
        return E;
    if (sbr_result E = CompileProgram(Rd, Function, "beam compute", {{GL_COMPUTE_SHADER, BeamSource(C)}}, true, B))
    {
        Rd.G->glDeleteProgram(P);
        return E;
    }
    for (GLuint& Prog : Rd.Variants)
    {
        if (Prog) Rd.G->glDeleteProgram(Prog);
        Prog = 0;
    }
    if (Rd.Beam) Rd.G->glDeleteProgram(Rd.Beam);
    Rd.Raycast = P;
    Rd.Variants[V.Key()] = P;
    Rd.Beam = B;
    Rd.Config = C;
    Recompiled = 1;
    return SBR_OK;
}

sbr_result VariantProgram(sbr_render_data& Rd, const char* Function, const KernelVariant& V, GLuint& Out)
{
    GLuint& P = Rd.Variants[V.Key()];
    if (!P)
        if (sbr_result E = CompileProgram(Rd, Function, "ray-casting compute",
                                          {{GL_COMPUTE_SHADER, RaycastSource(Rd.Config, V, Rd.UserShader)}}, true, P))
            return E;
    Out = P;
    return SBR_OK;
}


bool WantDouble(const sbr_render_data_options& O, uint32_t MaxDepth)
{
    if (O.Precision == SBR_GPU_PRECISION_DOUBLE) return true;
    if (O.Precision == SBR_GPU_PRECISION_FLOAT) return false;
    return MaxDepth > 14;
}

sbr_result InitContext(sbr_render_data& Rd, const char* Function, const sbr_render_data_options& O)
{
    const Api& G = *Rd.G;
    const GLubyte* V = G.glGetString(GL_VERSION);
    if (!V)
        return sbr::Fail(SBR_ERROR_UNSUPPORTED,
                         "%s: no current OpenGL context on this thread (make one current, or set "
                         "Options->Context = SBR_GL_CONTEXT_HEADLESS)",
                         Function);
    Rd.Version = reinterpret_cast<const char*>(V);
    const GLubyte* R = G.glGetString(GL_RENDERER);
    Rd.Renderer = R ? reinterpret_cast<const char*>(R) : "unknown renderer";
    GLint Major = 0, Minor = 0, Flags = 0, Profile = 0;
    G.glGetIntegerv(GL_MAJOR_VERSION, &Major);
    G.glGetIntegerv(GL_MINOR_VERSION, &Minor);
    (void)Flags;
    (void)Profile;
    if (Major * 10 + Minor < 45)
        return sbr::Fail(SBR_ERROR_UNSUPPORTED,
                         "%s: OpenGL %d.%d (%s, %s) is below 4.5, which the renderer needs%s", Function, Major, Minor,
                         Rd.Version.c_str(), Rd.Renderer.c_str(),
                         Major * 10 + Minor < 43 ? " (and it has no compute shaders before 4.3)" : "");
    while (G.glGetError() != GL_NO_ERROR) {} // not ours
    GLint MaxCompute = 0;
    G.glGetIntegerv(GL_MAX_COMPUTE_SHADER_STORAGE_BLOCKS, &MaxCompute);
    GLint MaxInvocations = 0;
    G.glGetIntegerv(GL_MAX_COMPUTE_WORK_GROUP_INVOCATIONS, &MaxInvocations);
    if (MaxCompute < 3 || MaxInvocations < 64)
        return sbr::Fail(SBR_ERROR_UNSUPPORTED,
                         "%s: %s has no usable compute shaders (%d storage blocks, %d invocations per work group)",
                         Function, Rd.Renderer.c_str(), MaxCompute, MaxInvocations);
    Rd.MaxComputeBlocks = MaxCompute;
    GLint64 MaxSsbo = 0;
    G.glGetInteger64v(GL_MAX_SHADER_STORAGE_BLOCK_SIZE, &MaxSsbo);
    Rd.MaxSsbo = uint64_t(std::max<GLint64>(MaxSsbo, 0));
    // Whole blocks must fit one buffer; keep a power of two so record chunks are 2^k words.
    uint64_t Limit = Rd.MaxSsbo;
    if (O.MaxBufferBytes && O.MaxBufferBytes < Limit) Limit = O.MaxBufferBytes;
    Limit = std::min<uint64_t>(Limit, uint64_t(1) << 31); // 32-bit word indices within a buffer
    Limit = uint64_t(1) << Log2Floor(std::max<uint64_t>(Limit, 1));
    const uint64_t BlockBytes = uint64_t(sbr::kEntriesPerBlock) * 4 * 2;
    if (Limit < BlockBytes)
        return sbr::Fail(SBR_ERROR_UNSUPPORTED,
                         "%s: storage buffers of at most %llu bytes cannot hold one block of %llu bytes "
                         "(GL_MAX_SHADER_STORAGE_BLOCK_SIZE %llu, MaxBufferBytes %llu)",
                         Function, (unsigned long long)Limit, (unsigned long long)BlockBytes,
                         (unsigned long long)Rd.MaxSsbo, (unsigned long long)O.MaxBufferBytes);
    Rd.Limit = Limit;
    if (Rd.Debug)
    {
        G.glEnable(GL_DEBUG_OUTPUT);
        G.glEnable(GL_DEBUG_OUTPUT_SYNCHRONOUS);
        G.glDebugMessageCallback(DebugCallback, &Rd);
        G.glDebugMessageControl(GL_DONT_CARE, GL_DONT_CARE, GL_DONT_CARE, 0, nullptr, GL_TRUE);
    }
    return CheckGl(Rd, Function, "reading the context's limits");
}

sbr_result CreateObjects(sbr_render_data& Rd, const char* Function, uint64_t StagingBytes)
{
    const Api& G = *Rd.G;
    if (sbr_result E = CompileProgram(Rd, Function, "depth shading compute",
                                      {{GL_COMPUTE_SHADER, DepthGreySource()}}, false, Rd.DepthGrey))
        return E;
    if (sbr_result E = CompileProgram(Rd, Function, "present",
                                      {{GL_VERTEX_SHADER, SimpleSource(kPresentVert)},
                                       {GL_FRAGMENT_SHADER, SimpleSource(kPresentFrag)}},
                                      false, Rd.Present))
        return E;
    G.glCreateVertexArrays(1, &Rd.Vao);
    G.glCreateQueries(GL_TIMESTAMP, 1, &Rd.Queries[0]);
    G.glCreateQueries(GL_TIME_ELAPSED, 1, &Rd.Queries[1]);
    G.glCreateQueries(GL_TIMESTAMP, 1, &Rd.Queries[2]);
    G.glCreateQueries(GL_TIMESTAMP, 2, &Rd.Queries[3]);
    uint32_t Grown = 0;
    if (sbr_result E = Reserve(Rd, Function, Rd.Stats, 256, 256, 0, Grown)) return E;
    if (sbr_result E = Reserve(Rd, Function, Rd.Tiles, 256, Rd.Limit, 0, Grown)) return E;
    if (sbr_result E = CreateStagingRing(Rd, Function, StagingBytes)) return E;
    return CheckGl(Rd, Function, "creating the renderer's objects");
}

} // namespace gl
} // namespace sbr
