// GPU rendering with OpenGL 4.5 compute shaders (report chapter 6; Laine & Karras, "Efficient
// Sparse Voxel Octrees", I3D 2010): the scene's blocks in shader storage buffers, one kernel
// invocation per pixel running src/trace/traverse.h, timer queries, read back or presentation.
//
// A frame: the beam pass (shaders/beam.comp, one invocation per 8x8 tile: a lower bound on the
// first hit of the tile's rays, or "all miss"), then the ray-casting pass (shaders/raycast.comp,
// rays start at their tile's bound, the same hits as from the eye), then in depth shading the grey
// levels (depth_grey.comp). The ray-casting kernel is compiled per variant (shading mode, shadows,
// picking, beam) on first use: llvmpipe executes both sides of a branch, so a uniform switch would
// make every pixel pay for the code of every mode.
//
// GPU layout (shaders/svo_gpu.glsl reads it):
//   block heap   per block SVO_ENTRIES_PER_BLOCK node words, then (with attributes) as many
//                first-record offsets (the CPU's AttrBase), at block index x block words, split
//                over up to 8 buffers of whole blocks, each within the storage buffer limit
//   record heap  the attribute records (1 or 2 words), each block's run at its RecBase, split over
//                up to 8 buffers of 2^k words
//   meta         per block {far table word, RecBase}, then the far pointer tables
// A record lookup is constant time, AttrBase + rank within the node, and the GPU copy costs the
// records plus 4 bytes a node (for the W2 shell, about 1.1x the records' own bytes).
// Buffers grow by doubling with a GPU-side copy (glCopyNamedBufferSubData). Uploads go through a
// staging ring: a persistently mapped buffer in kRingSlots slots; the bytes are written into the
// current slot and copied on the GPU (glCopyNamedBufferSubData, which GL orders after the frames
// already submitted, so no frame in flight sees a half-written block); a full slot gets a fence
// (glFenceSync), and the CPU writes into a slot again only after its fence has signalled
// (glClientWaitSync), so memory the GPU may still be copying from is never overwritten.
// SBR_UpdateRenderDataRanges sends only the byte ranges the edits changed (sbr_block_change).
#include "core/error.h"
#include "render/egl_context.h"
#include "render/gl_api.h"
#include "render/shaders.h"
#include "core/scene.h"
#include "trace/shading.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <vector>

using namespace sbr::gl;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr uint32_t kMaxChunks = 8;

using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point T0) { return std::chrono::duration<double, std::milli>(Clock::now() - T0).count(); }

struct GpuBuffer
{
    GLuint Id = 0;
    uint64_t Bytes = 0; // capacity
};

constexpr uint32_t kRingSlots = 4;

struct BlockPlace
{
    uint32_t RecBase = 0, RecCap = 0; // records
    uint32_t FarBase = 0, FarCap = 0; // far table: first word in meta, capacity in far pointers
};

} // namespace

struct sbr_render_data
{
    const Api* G = nullptr;
    EglContext Egl; // headless only
    bool Debug = false;
    std::vector<std::string> DebugErrors;
    uint64_t GLErrors = 0;
    std::string Renderer, Version, Platform;
    uint64_t MaxSsbo = 0, Limit = 0;
    GLint MaxComputeBlocks = 0;
    bool TimeElapsedCoversCompute = true; // learnt from the first frame

    // Scene parameters.
    uint32_t MaxDepth = 0;
    double VoxelSize = 1;
    sbr_dvec3 Origin{0, 0, 0};
    sbr::NodeRef Root{0, 0};
    uint32_t RootAttr[2] = {0, 0};
    bool HasColour = false, HasNormal = false;
    uint32_t AttrStride = 0;

    KernelConfig Config;
    GLuint Raycast = 0; // the default variant (full shading, beam), compiled with the configuration
    GLuint Variants[kKernelVariants] = {}; // raycast.comp's variants, compiled on first use (Variants[Key])
    GLuint Beam = 0, DepthGrey = 0, Present = 0;
    bool BeamOn = true;                 // the beam pre-pass (Options.NoBeam = 0)
    GLuint Vao = 0;
    GLuint ColourTex = 0, DepthTex = 0, CellTex = 0, NoCellTex = 0;
    uint32_t TexW = 0, TexH = 0, CellW = 0, CellH = 0;
    // Timestamp before, time elapsed, timestamp after, timestamps after the beam pass and after
    // the ray-casting pass.
    GLuint Queries[5] = {0, 0, 0, 0, 0};
    GpuBuffer Stats;
    GpuBuffer Tiles;                    // the beam pass's tile list (beam.comp): group counts, entries

    std::vector<GpuBuffer> BlockChunks; // capacity in whole blocks
    std::vector<GpuBuffer> RecChunks;   // capacity in words (a power of two)
    GpuBuffer Meta;
    uint32_t BlockCount = 0;            // blocks uploaded
    uint64_t RecUsed = 0;               // records allocated in the record heap
    uint32_t MetaDirCap = 0;            // blocks the meta directory has room for
    uint64_t MetaUsed = 0;              // words used in meta
    std::vector<BlockPlace> Places;
    uint64_t RawRecordBytes = 0, BaseBytes = 0;

    // The staging ring (see the top of the file).
    GLuint Ring = 0;
    uint8_t* RingMap = nullptr;
    uint64_t SlotBytes = 0;
    uint32_t Slot = 0;          // the slot being filled
    uint64_t SlotUsed = 0;      // bytes written into it
    GLsync Fences[kRingSlots] = {};

    ~sbr_render_data();
};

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

// SBR_OK, or a failure naming the GL errors raised since the last check (glGetError and the
// KHR_debug messages).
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

// Replaces "N:line" source numbers in a driver log with file names where the log uses the
// common "N:L(C)" / "N(L)" forms; the numbers are explained either way.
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
            GLint Len = 0;
            G.glGetShaderiv(S, GL_INFO_LOG_LENGTH, &Len);
            std::string Log(size_t(std::max(Len, 1)), '\0');
            G.glGetShaderInfoLog(S, Len, nullptr, &Log[0]);
            Log.resize(std::strlen(Log.c_str()));
            Cleanup();
            G.glDeleteProgram(P);
            Rd.DebugErrors.clear(); // the compile failure is the error reported
            while (G.glGetError() != GL_NO_ERROR) {}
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
        GLint Len = 0;
        G.glGetProgramiv(P, GL_INFO_LOG_LENGTH, &Len);
        std::string Log(size_t(std::max(Len, 1)), '\0');
        G.glGetProgramInfoLog(P, Len, nullptr, &Log[0]);
        Log.resize(std::strlen(Log.c_str()));
        G.glDeleteProgram(P);
        Rd.DebugErrors.clear();
        while (G.glGetError() != GL_NO_ERROR) {}
        return sbr::Fail(SBR_ERROR_UNSUPPORTED, "%s: the %s program does not link on %s: %s", Function, Name,
                         Rd.Renderer.c_str(), Log.c_str());
    }
    Out = P;
    return CheckGl(Rd, Function, "building a shader program");
}

uint32_t Log2Floor(uint64_t V)
{
    uint32_t L = 0;
    while ((V >> (L + 1)) != 0) ++L;
    return L;
}

uint64_t NextPow2(uint64_t V)
{
    uint64_t P = 1;
    while (P < V) P <<= 1;
    return P;
}

// Ensures buffer B holds at least Need bytes (capacity NextPow2, at most Max): a new buffer, the
// first Keep bytes copied on the GPU. Grown counts reallocations of an existing buffer.
sbr_result Reserve(sbr_render_data& Rd, const char* Function, GpuBuffer& B, uint64_t Need, uint64_t Max, uint64_t Keep,
                   uint32_t& Grown)
{
    if (B.Id && B.Bytes >= Need) return SBR_OK;
    const Api& G = *Rd.G;
    uint64_t Cap = std::min(Max, std::max<uint64_t>(NextPow2(std::max<uint64_t>(Need, 256)), B.Bytes * 2));
    if (Cap < Need) Cap = Need;
    GLuint Id = 0;
    G.glCreateBuffers(1, &Id);
    G.glNamedBufferStorage(Id, GLsizeiptr(Cap), nullptr, GL_DYNAMIC_STORAGE_BIT);
    if (sbr_result E = CheckGl(Rd, Function, "allocating a storage buffer"))
    {
        G.glDeleteBuffers(1, &Id);
        return E;
    }
    if (B.Id)
    {
        if (Keep) G.glCopyNamedBufferSubData(B.Id, Id, 0, 0, GLsizeiptr(std::min(Keep, B.Bytes)));
        G.glDeleteBuffers(1, &B.Id);
        ++Grown;
    }
    B.Id = Id;
    B.Bytes = Cap;
    return CheckGl(Rd, Function, "growing a storage buffer");
}

// Ends the slot being filled: a fence after the copies out of it, and on to the next slot.
void CloseSlot(sbr_render_data& Rd)
{
    if (!Rd.SlotUsed) return;
    Rd.Fences[Rd.Slot] = Rd.G->glFenceSync(GL_SYNC_GPU_COMMANDS_COMPLETE, 0);
    Rd.G->glFlush();
    Rd.Slot = (Rd.Slot + 1) % kRingSlots;
    Rd.SlotUsed = 0;
}

// Waits until the GPU has finished copying out of the current slot (its fence from the last round).
// Waits counts the waits that found the fence unsignalled.
sbr_result WaitSlot(sbr_render_data& Rd, const char* Function, uint32_t& Waits)
{
    GLsync& F = Rd.Fences[Rd.Slot];
    if (!F) return SBR_OK;
    GLenum R = Rd.G->glClientWaitSync(F, 0, 0);
    if (R == GL_TIMEOUT_EXPIRED)
    {
        ++Waits;
        R = Rd.G->glClientWaitSync(F, GL_SYNC_FLUSH_COMMANDS_BIT, 10'000'000'000ull);
    }
    Rd.G->glDeleteSync(F);
    F = nullptr;
    if (R != GL_ALREADY_SIGNALED && R != GL_CONDITION_SATISFIED)
        return sbr::Fail(SBR_ERROR_INTERNAL, "%s: the GPU did not release the staging buffer (glClientWaitSync: %s)",
                         Function, R == GL_TIMEOUT_EXPIRED ? "10 s timeout" : "wait failed");
    return SBR_OK;
}

struct Uploader
{
    sbr_render_data& Rd;
    const char* Function;
    uint64_t Bytes = 0;
    uint32_t Grown = 0;
    uint32_t Waits = 0;
    uint32_t Moved = 0;
    sbr_result Error = SBR_OK;

    // Copies Size bytes to B at Offset through the staging ring.
    void Put(const GpuBuffer& B, uint64_t Offset, const void* Data, uint64_t Size)
    {
        const uint8_t* Src = static_cast<const uint8_t*>(Data);
        while (Size && !Error)
        {
            if (Rd.SlotUsed == 0 && (Error = WaitSlot(Rd, Function, Waits))) return;
            const uint64_t N = std::min(Size, Rd.SlotBytes - Rd.SlotUsed);
            const uint64_t At = uint64_t(Rd.Slot) * Rd.SlotBytes + Rd.SlotUsed;
            std::memcpy(Rd.RingMap + At, Src, N);
            Rd.G->glCopyNamedBufferSubData(Rd.Ring, B.Id, GLintptr(At), GLintptr(Offset), GLsizeiptr(N));
            Rd.SlotUsed += N;
            if (Rd.SlotUsed == Rd.SlotBytes) CloseSlot(Rd);
            Src += N;
            Offset += N;
            Size -= N;
            Bytes += N;
        }
    }
};

// Words of one block in the block heap.
uint32_t BlockWords(const sbr_render_data& Rd) { return sbr::kEntriesPerBlock * (Rd.AttrStride ? 2u : 1u); }

void CopySceneParams(sbr_render_data& Rd, const sbr_svo& S)
{
    Rd.MaxDepth = S.MaxDepth;
    Rd.VoxelSize = S.VoxelSize;
    Rd.Origin = S.Origin;
    Rd.Root = S.Root;
    Rd.RootAttr[0] = S.HasColour ? S.RootAttr[0] : 0;
    Rd.RootAttr[1] = S.HasNormal ? S.RootAttr[1] : 0;
    Rd.HasColour = S.HasColour;
    Rd.HasNormal = S.HasNormal;
    Rd.AttrStride = S.AttrStride;
}

// (Re)builds the kernel when the configuration changed.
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
    C.RecChunks = C.RecWords ? uint32_t(std::max<size_t>(1, Rd.RecChunks.size())) : 0;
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

// The ray-casting program of variant V (compiled on first use).
sbr_result VariantProgram(sbr_render_data& Rd, const char* Function, const KernelVariant& V, GLuint& Out)
{
    GLuint& P = Rd.Variants[V.Key()];
    if (!P)
        if (sbr_result E = CompileProgram(Rd, Function, "ray-casting compute",
                                          {{GL_COMPUTE_SHADER, RaycastSource(Rd.Config, V)}}, true, P))
            return E;
    Out = P;
    return SBR_OK;
}

// Words of the record heap per record-heap buffer.
uint64_t RecChunkWords(const sbr_render_data& Rd) { return uint64_t(1) << Log2Floor(std::max<uint64_t>(Rd.Limit / 4, 1)); }

// Copies words [W0, W0 + Words) of block Blk's records to their place, split where they straddle
// a record-heap buffer boundary.
void PutRecords(sbr_render_data& Rd, const BlockPlace& Pl, const sbr::Block& Blk, uint64_t W0, uint64_t Words, Uploader& Up)
{
    const uint64_t ChunkWords = RecChunkWords(Rd);
    uint64_t W = uint64_t(Pl.RecBase) * (Rd.AttrStride / 4) + W0;
    const uint8_t* Src = Blk.AttrRecords.data() + W0 * 4;
    while (Words)
    {
        const uint64_t C = W / ChunkWords, Off = W - C * ChunkWords;
        const uint64_t N = std::min(Words, ChunkWords - Off);
        Up.Put(Rd.RecChunks[C], Off * 4, Src, N * 4);
        Src += N * 4;
        W += N;
        Words -= N;
    }
}

// Room for growth given to a block's records and far pointers when they are laid out afresh, so
// that edits can add to them in place (and uploads stay range-exact) for a while: 1/8 more.
uint32_t WithSlack(uint64_t N) { return uint32_t(N + N / 8 + (N ? 4 : 0)); }

// Places block B's attribute records (afresh, or at the end of the record heap when they outgrew
// their place) and sends them all.
sbr_result PlaceRecords(sbr_render_data& Rd, const sbr::Block& Blk, BlockPlace& Pl, bool Fresh, Uploader& Up)
{
    const uint64_t Recs = Blk.AttrRecords.size() / Rd.AttrStride;
    if (Fresh || Recs > Pl.RecCap)
    {
        Pl.RecBase = uint32_t(Rd.RecUsed);
        Pl.RecCap = Fresh ? WithSlack(Recs) : uint32_t(Recs * 2);
        Rd.RecUsed += Pl.RecCap;
    }
    const uint32_t RW = Rd.AttrStride / 4;
    const uint64_t ChunkWords = RecChunkWords(Rd);
    const uint64_t EndWord = Rd.RecUsed * RW;
    if (EndWord > ChunkWords * kMaxChunks)
        return sbr::Fail(SBR_ERROR_UNSUPPORTED,
                         "%s: the scene is too large for the GPU: %llu bytes of attributes need more than %u "
                         "buffers of %llu bytes (GL_MAX_SHADER_STORAGE_BLOCK_SIZE or MaxBufferBytes)",
                         Up.Function, (unsigned long long)(EndWord * 4), kMaxChunks, (unsigned long long)(ChunkWords * 4));
    // Make room up to EndWord: full chunks before the last, the last by doubling.
    const uint32_t Chunks = uint32_t((EndWord + ChunkWords - 1) / ChunkWords);
    if (Rd.RecChunks.size() < Chunks) Rd.RecChunks.resize(Chunks);
    for (uint32_t C = 0; C < Chunks; ++C)
    {
        const uint64_t Need = C + 1 < Chunks ? ChunkWords : EndWord - uint64_t(C) * ChunkWords;
        if (sbr_result E = Reserve(Rd, Up.Function, Rd.RecChunks[C], Need * 4, ChunkWords * 4, Rd.RecChunks[C].Bytes, Up.Grown))
            return E;
    }
    PutRecords(Rd, Pl, Blk, 0, Recs * RW, Up);
    return SBR_OK;
}

// Places block B's far pointer table in meta (afresh, or at the end when it outgrew its place)
// and sends it all.
sbr_result PlaceFarTable(sbr_render_data& Rd, const sbr::Block& Blk, BlockPlace& Pl, bool Fresh, Uploader& Up)
{
    const uint32_t Far = uint32_t(Blk.FarPtrs.size());
    if (Fresh || Far > Pl.FarCap)
    {
        Pl.FarBase = uint32_t(Rd.MetaUsed);
        Pl.FarCap = Fresh ? WithSlack(Far) : std::max<uint32_t>(Far * 2, 8);
        Rd.MetaUsed += uint64_t(Pl.FarCap) * 2;
    }
    if (Rd.MetaUsed * 4 > Rd.Limit)
        return sbr::Fail(SBR_ERROR_UNSUPPORTED,
                         "%s: the scene is too large for the GPU: its block directory and far pointer tables (%llu bytes) "
                         "exceed the storage buffer limit of %llu bytes",
                         Up.Function, (unsigned long long)(Rd.MetaUsed * 4), (unsigned long long)Rd.Limit);
    if (sbr_result E = Reserve(Rd, Up.Function, Rd.Meta, Rd.MetaUsed * 4, Rd.Limit, Rd.Meta.Bytes, Up.Grown)) return E;
    Up.Put(Rd.Meta, uint64_t(Pl.FarBase) * 4, Blk.FarPtrs.data(), uint64_t(Far) * 8);
    return SBR_OK;
}

// Block B's directory entry: where its far table and records are.
void PutDirectory(sbr_render_data& Rd, uint32_t B, const BlockPlace& Pl, Uploader& Up)
{
    const uint32_t Dir[2] = {Pl.FarBase, Pl.RecBase};
    Up.Put(Rd.Meta, uint64_t(B) * 8, Dir, 8);
}

// Uploads block B of S (nodes, offsets, records, far table), moving its records or far table to
// the end of their heap when they outgrew their place.
sbr_result UploadBlock(sbr_render_data& Rd, const sbr_svo& S, uint32_t B, bool Fresh, Uploader& Up)
{
    const char* Function = Up.Function;
    const sbr::Block& Blk = *S.Blocks[B];
    const uint32_t BW = BlockWords(Rd);
    const uint32_t PerChunk = uint32_t(Rd.Limit / (uint64_t(BW) * 4));
    const uint32_t Chunk = B / PerChunk, InChunk = B - Chunk * PerChunk;
    if (Chunk >= kMaxChunks)
        return sbr::Fail(SBR_ERROR_UNSUPPORTED,
                         "%s: the scene is too large for the GPU: %u blocks of %u bytes need more than %u buffers of "
                         "%llu bytes (GL_MAX_SHADER_STORAGE_BLOCK_SIZE or MaxBufferBytes)",
                         Function, uint32_t(S.Blocks.size()), BW * 4, kMaxChunks, (unsigned long long)Rd.Limit);
    if (Rd.BlockChunks.size() <= Chunk) Rd.BlockChunks.resize(Chunk + 1);
    GpuBuffer& CB = Rd.BlockChunks[Chunk];
    // A chunk that is not the last holds exactly PerChunk blocks; the last grows by doubling.
    const uint64_t NeedBlocks = InChunk + 1;
    if (sbr_result E = Reserve(Rd, Function, CB, NeedBlocks * BW * 4, uint64_t(PerChunk) * BW * 4, CB.Bytes, Up.Grown))
        return E;
    const uint64_t Base = uint64_t(InChunk) * BW * 4;
    const uint32_t Used = std::min<uint32_t>(Blk.NextFreeSlot, sbr::kEntriesPerBlock);
    Up.Put(CB, Base, Blk.Entries, uint64_t(Used) * 4);

    if (Rd.Places.size() <= B) Rd.Places.resize(B + 1);
    BlockPlace& Pl = Rd.Places[B];
    if (Rd.AttrStride)
    {
        const uint32_t Bases = std::min<uint32_t>(uint32_t(Blk.AttrBase.size()), sbr::kEntriesPerBlock);
        Up.Put(CB, Base + uint64_t(sbr::kEntriesPerBlock) * 4, Blk.AttrBase.data(), uint64_t(Bases) * 4);
        if (sbr_result E = PlaceRecords(Rd, Blk, Pl, Fresh, Up)) return E;
    }
    if (sbr_result E = PlaceFarTable(Rd, Blk, Pl, Fresh, Up)) return E;
    PutDirectory(Rd, B, Pl, Up);
    return SBR_OK;
}

// What of a block an update has sent so far (a block may be listed once per changed range).
enum : uint8_t { kSentRanges = 1, kSentRecords = 2, kSentFarTable = 4, kSentWhole = 8 };

// Uploads one changed range entry of an already uploaded block (nodes and their offsets, records,
// far pointers). Where the block's records or far pointers outgrew their place, that table alone
// moves and is sent whole (once: Sent remembers), and the directory entry follows it.
sbr_result UploadRanges(sbr_render_data& Rd, const sbr_svo& S, const sbr_block_change& C, Uploader& Up, uint8_t& Sent)
{
    const uint32_t B = C.Block;
    const sbr::Block& Blk = *S.Blocks[B];
    BlockPlace& Pl = Rd.Places[B];
    const uint64_t Recs = Rd.AttrStride ? Blk.AttrRecords.size() / Rd.AttrStride : 0;
    const bool MoveRecs = Rd.AttrStride && !(Sent & kSentRecords) && Recs > Pl.RecCap;
    const bool MoveFar = !(Sent & kSentFarTable) && Blk.FarPtrs.size() > Pl.FarCap;
    if (MoveRecs || MoveFar) ++Up.Moved;
    if (MoveRecs)
    {
        if (sbr_result E = PlaceRecords(Rd, Blk, Pl, false, Up)) return E;
        Sent |= kSentRecords;
    }
    if (MoveFar)
    {
        if (sbr_result E = PlaceFarTable(Rd, Blk, Pl, false, Up)) return E;
        Sent |= kSentFarTable;
    }
    if (MoveRecs || MoveFar) PutDirectory(Rd, B, Pl, Up);
    Sent |= kSentRanges;
    const uint32_t BW = BlockWords(Rd);
    const uint32_t PerChunk = uint32_t(Rd.Limit / (uint64_t(BW) * 4));
    GpuBuffer& CB = Rd.BlockChunks[B / PerChunk];
    const uint64_t Base = uint64_t(B % PerChunk) * BW * 4;
    const uint32_t Used = std::min<uint32_t>(Blk.NextFreeSlot, sbr::kEntriesPerBlock);
    const uint32_t N0 = std::min(C.NodeBegin, Used), N1 = std::min(std::max(C.NodeEnd, N0), Used);
    Up.Put(CB, Base + uint64_t(N0) * 4, Blk.Entries + N0, uint64_t(N1 - N0) * 4);
    if (Rd.AttrStride)
    {
        const uint32_t Bases = std::min<uint32_t>(uint32_t(Blk.AttrBase.size()), sbr::kEntriesPerBlock);
        const uint32_t A0 = std::min(N0, Bases), A1 = std::min(N1, Bases);
        Up.Put(CB, Base + uint64_t(sbr::kEntriesPerBlock + A0) * 4, Blk.AttrBase.data() + A0, uint64_t(A1 - A0) * 4);
        // Record bytes, widened to whole words.
        const uint64_t Bytes = Blk.AttrRecords.size();
        const uint64_t R0 = std::min<uint64_t>(C.AttrBegin, Bytes) / 4;
        const uint64_t R1 = (std::min<uint64_t>(std::max(C.AttrEnd, C.AttrBegin), Bytes) + 3) / 4;
        if (!(Sent & kSentRecords)) PutRecords(Rd, Pl, Blk, R0, R1 - R0, Up);
    }
    const uint32_t Far = uint32_t(Blk.FarPtrs.size());
    const uint32_t F0 = std::min(C.FarPtrBegin, Far), F1 = std::min(std::max(C.FarPtrEnd, F0), Far);
    if (!(Sent & kSentFarTable))
        Up.Put(Rd.Meta, (uint64_t(Pl.FarBase) + uint64_t(F0) * 2) * 4, Blk.FarPtrs.data() + F0, uint64_t(F1 - F0) * 8);
    return SBR_OK;
}

// Uploads the listed blocks (all with Blocks and Changes null, laid out afresh): whole, or with
// Changes only their changed ranges.
sbr_result Upload(sbr_render_data& Rd, const char* Function, const sbr_svo& S, const uint32_t* Blocks,
                  const sbr_block_change* Changes, size_t Count, sbr_gpu_update_stats& St)
{
    const auto T0 = Clock::now();
    Uploader Up{Rd, Function};
    const uint32_t NB = uint32_t(S.Blocks.size());
    const bool All = Blocks == nullptr && Changes == nullptr;
    auto BlockOf = [&](size_t I) { return Changes ? Changes[I].Block : Blocks[I]; };
    if (All || NB > Rd.MetaDirCap)
    {
        // A fresh layout: the directory first (room for growth), then everything packed.
        Rd.MetaDirCap = std::max<uint32_t>(64, uint32_t(NextPow2(NB) * (All ? 1 : 2)));
        Rd.MetaUsed = uint64_t(Rd.MetaDirCap) * 2;
        Rd.RecUsed = 0;
        Rd.Places.assign(NB, BlockPlace{});
        for (uint32_t B = 0; B < NB; ++B)
        {
            if (sbr_result E = UploadBlock(Rd, S, B, true, Up)) return E;
            ++St.BlocksUploaded;
        }
    }
    else
    {
        for (size_t I = 0; I < Count; ++I)
            if (BlockOf(I) >= NB)
                return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: %s[%zu] = %u, but the scene has %u blocks", Function,
                                 Changes ? "Changes" : "Blocks", I, BlockOf(I), NB);
        // Blocks the scene gained since the last upload, listed or not, then the listed old ones.
        for (uint32_t B = Rd.BlockCount; B < NB; ++B)
        {
            if (sbr_result E = UploadBlock(Rd, S, B, true, Up)) return E;
            ++St.BlocksUploaded;
        }
        // A block may be listed several times (SBR_TakeChanges lists it once per changed range):
        // each range is sent; a block sent whole is not sent again.
        std::vector<uint8_t> Sent(Rd.BlockCount, 0);
        for (size_t I = 0; I < Count; ++I)
        {
            const uint32_t B = BlockOf(I);
            if (B >= Rd.BlockCount || (Sent[B] & kSentWhole)) continue;
            if (!Sent[B]) ++St.BlocksUploaded;
            if (Changes)
            {
                if (sbr_result E = UploadRanges(Rd, S, Changes[I], Up, Sent[B])) return E;
            }
            else
            {
                if (sbr_result E = UploadBlock(Rd, S, B, false, Up)) return E;
                Sent[B] = kSentWhole;
            }
        }
    }
    Rd.BlockCount = All ? NB : std::max(Rd.BlockCount, NB);
    CopySceneParams(Rd, S);
    Rd.RawRecordBytes = 0;
    Rd.BaseBytes = 0;
    for (const sbr::Block* B : S.Blocks)
    {
        Rd.RawRecordBytes += B->AttrRecords.size();
        Rd.BaseBytes += B->AttrBase.size() * 4;
    }
    CloseSlot(Rd);
    if (Up.Error) return Up.Error;
    St.BytesUploaded += Up.Bytes;
    St.BuffersGrown += Up.Grown;
    St.FenceWaits += Up.Waits;
    St.BlocksMoved += Up.Moved;
    St.WallMs += MsSince(T0);
    return CheckGl(Rd, Function, "uploading the scene");
}

bool WantDouble(const sbr_render_data_options& O, uint32_t MaxDepth)
{
    if (O.Precision == SBR_GPU_PRECISION_DOUBLE) return true;
    if (O.Precision == SBR_GPU_PRECISION_FLOAT) return false;
    return MaxDepth > 14;
}

// Checks the context and reads the limits.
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
    // The staging ring: persistently mapped, coherent, written by the CPU only.
    Rd.SlotBytes = std::max<uint64_t>(4096, (StagingBytes ? StagingBytes : (uint64_t(16) << 20)) / kRingSlots);
    G.glCreateBuffers(1, &Rd.Ring);
    const GLbitfield Flags = GL_MAP_WRITE_BIT | GL_MAP_PERSISTENT_BIT | GL_MAP_COHERENT_BIT;
    G.glNamedBufferStorage(Rd.Ring, GLsizeiptr(Rd.SlotBytes * kRingSlots), nullptr, Flags);
    Rd.RingMap = static_cast<uint8_t*>(G.glMapNamedBufferRange(Rd.Ring, 0, GLsizeiptr(Rd.SlotBytes * kRingSlots), Flags));
    if (!Rd.RingMap)
    {
        if (sbr_result E = CheckGl(Rd, Function, "mapping the staging buffer")) return E;
        return sbr::Fail(SBR_ERROR_OUT_OF_MEMORY, "%s: the staging buffer (%llu bytes) cannot be mapped", Function,
                         (unsigned long long)(Rd.SlotBytes * kRingSlots));
    }
    return CheckGl(Rd, Function, "creating the renderer's objects");
}

sbr_result CheckView(const char* Function, const sbr_view_data* View, const sbr_render_options& Opt)
{
    auto Unit = [&](const char* Name, const sbr_dvec3& V) -> sbr_result {
        const double L = std::sqrt(V.X * V.X + V.Y * V.Y + V.Z * V.Z);
        if (!std::isfinite(L) || !(L > 0.5 && L < 2.0))
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: View->%s (%g, %g, %g) is not a unit vector", Function, Name, V.X,
                             V.Y, V.Z);
        return SBR_OK;
    };
    if (View->Width == 0 || View->Height == 0 || View->Width > 16384 || View->Height > 16384)
        return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: image size %ux%u is outside 1..16384", Function, View->Width,
                         View->Height);
    if (!std::isfinite(View->Position.X) || !std::isfinite(View->Position.Y) || !std::isfinite(View->Position.Z))
        return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: View->Position is not finite", Function);
    if (sbr_result E = Unit("Forward", View->Forward)) return E;
    if (sbr_result E = Unit("Right", View->Right)) return E;
    if (sbr_result E = Unit("Up", View->Up)) return E;
    const double Fov = View->FovY == 0 ? kPi / 3 : View->FovY;
    if (!(Fov > 0 && Fov < kPi))
        return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: FovY %g must be in (0, pi) radians", Function, View->FovY);
    if (Opt.Shading != SBR_SHADING_FULL && Opt.Shading != SBR_SHADING_DEPTH && Opt.Shading != SBR_SHADING_NORMALS)
        return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: unknown shading mode %d", Function, int(Opt.Shading));
    if (!(Opt.LodPixels >= 0) || std::isinf(Opt.LodPixels))
        return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: LodPixels %g must be finite and >= 0", Function, Opt.LodPixels);
    if (!std::isfinite(Opt.LightDir.X) || !std::isfinite(Opt.LightDir.Y) || !std::isfinite(Opt.LightDir.Z))
        return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: LightDir is not finite", Function);
    return SBR_OK;
}

sbr_result EnsureImages(sbr_render_data& Rd, const char* Function, uint32_t W, uint32_t H)
{
    if (Rd.ColourTex && Rd.TexW == W && Rd.TexH == H) return SBR_OK;
    const Api& G = *Rd.G;
    if (Rd.ColourTex) G.glDeleteTextures(1, &Rd.ColourTex);
    if (Rd.DepthTex) G.glDeleteTextures(1, &Rd.DepthTex);
    G.glCreateTextures(GL_TEXTURE_2D, 1, &Rd.ColourTex);
    G.glTextureStorage2D(Rd.ColourTex, 1, GL_R32UI, GLsizei(W), GLsizei(H));
    G.glTextureParameteri(Rd.ColourTex, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    G.glTextureParameteri(Rd.ColourTex, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    G.glCreateTextures(GL_TEXTURE_2D, 1, &Rd.DepthTex);
    G.glTextureStorage2D(Rd.DepthTex, 1, GL_R32F, GLsizei(W), GLsizei(H));
    Rd.TexW = W;
    Rd.TexH = H;
    return CheckGl(Rd, Function, "allocating the frame images");
}

void BindScene(const sbr_render_data& Rd)
{
    const Api& G = *Rd.G;
    const KernelConfig& C = Rd.Config;
    for (uint32_t I = 0; I < C.BlockChunks; ++I)
        G.glBindBufferBase(GL_SHADER_STORAGE_BUFFER, I, I < Rd.BlockChunks.size() ? Rd.BlockChunks[I].Id : Rd.Stats.Id);
    G.glBindBufferBase(GL_SHADER_STORAGE_BUFFER, C.BindMeta(), Rd.Meta.Id);
    G.glBindBufferBase(GL_SHADER_STORAGE_BUFFER, C.BindTiles(), Rd.Tiles.Id);
    for (uint32_t I = 0; I < C.RecChunks; ++I)
        G.glBindBufferBase(GL_SHADER_STORAGE_BUFFER, C.BindRec() + I, I < Rd.RecChunks.size() ? Rd.RecChunks[I].Id : Rd.Stats.Id);
}

// Frame statistics from a depth image, in row order, in double (as the CPU renderer).
void DepthStats(const float* Depth, size_t Count, sbr_gpu_frame_stats& St)
{
    double Sum = 0, Lo = std::numeric_limits<double>::infinity(), Hi = -Lo;
    uint64_t Hits = 0;
    for (size_t I = 0; I < Count; ++I)
    {
        const float D = Depth[I];
        if (!std::isfinite(D)) continue;
        ++Hits;
        Sum += D;
        Lo = std::min(Lo, double(D));
        Hi = std::max(Hi, double(D));
    }
    St.ReadBack = 1;
    St.Hits = Hits;
    St.DepthMin = Hits ? Lo : 0;
    St.DepthMax = Hits ? Hi : 0;
    St.DepthMean = Hits ? Sum / double(Hits) : 0;
}

// The 8x8 tiles some ray of which may enter the root cube [0, N)^3 (eye in voxel units): the
// rectangle [X0, X1) x [Y0, Y1) of tiles around the projections of the cube's corners, widened by
// two pixels for the rounding of the kernels' rays; the whole image when a corner lies behind or
// near the eye plane (the projection is then no bound). A ray that enters the cube passes through
// the convex hull of the corners' projections, so its pixel centre lies in that rectangle.
struct TileRect
{
    uint32_t X0, Y0, X1, Y1;
};

TileRect RootTiles(const sbr_view_data& View, const double Eye[3], double N, double TanHalf, uint32_t W, uint32_t H)
{
    const uint32_t TilesX = (W + 7) / 8, TilesY = (H + 7) / 8;
    const TileRect All{0, 0, TilesX, TilesY};
    // Camera coordinates (a, b, c) of a point p: p - eye = a F + b R + c U (Cramer's rule; the basis
    // need not be orthonormal). The pixel ray is F + Sx R + Sy U, so the point's Sx = b / a.
    const sbr_dvec3 F = View.Forward, R = View.Right, U = View.Up;
    auto Det = [](const sbr_dvec3& A, const sbr_dvec3& B, const sbr_dvec3& C) {
        return A.X * (B.Y * C.Z - B.Z * C.Y) - A.Y * (B.X * C.Z - B.Z * C.X) + A.Z * (B.X * C.Y - B.Y * C.X);
    };
    const double D = Det(F, R, U);
    if (!(std::fabs(D) > 1e-6)) return All;
    const double Aspect = double(W) / double(H);
    double SxLo = 1e300, SxHi = -1e300, SyLo = 1e300, SyHi = -1e300;
    for (int K = 0; K < 8; ++K)
    {
        const sbr_dvec3 P{(K & 1 ? N : 0.0) - Eye[0], (K & 2 ? N : 0.0) - Eye[1], (K & 4 ? N : 0.0) - Eye[2]};
        const double A = Det(P, R, U) / D, B = Det(F, P, U) / D, C = Det(F, R, P) / D;
        // Behind or close to the eye plane (relative to the cube's size and distance).
        if (!(A > 1e-3 * (N + std::fabs(B) + std::fabs(C)))) return All;
        SxLo = std::min(SxLo, B / A);
        SxHi = std::max(SxHi, B / A);
        SyLo = std::min(SyLo, C / A);
        SyHi = std::max(SyHi, C / A);
    }
    // Pixel centre px + 0.5 = (Sx / (TanHalf W / H) + 1) W / 2; py + 0.5 = (1 - Sy / TanHalf) H / 2.
    const double PxLo = (SxLo / (TanHalf * Aspect) + 1) * 0.5 * W - 0.5 - 2, PxHi = (SxHi / (TanHalf * Aspect) + 1) * 0.5 * W - 0.5 + 2;
    const double PyLo = (1 - SyHi / TanHalf) * 0.5 * H - 0.5 - 2, PyHi = (1 - SyLo / TanHalf) * 0.5 * H - 0.5 + 2;
    if (!(PxHi >= 0 && PyHi >= 0 && PxLo < double(W) && PyLo < double(H))) return TileRect{0, 0, 0, 0};
    auto Tile = [](double Px, uint32_t Max) { return uint32_t(std::min(double(Max), std::max(0.0, std::floor(Px / 8)))); };
    TileRect T{Tile(PxLo, TilesX), Tile(PyLo, TilesY), Tile(PxHi, TilesX - 1) + 1, Tile(PyHi, TilesY - 1) + 1};
    return T;
}

// beam.comp's cut: an occupied cell of side below this fraction of a tile's footprint at its
// distance bounds the tile's first hits as a leaf would (see Draw).
constexpr double kBeamCut = 0.5;

sbr_result Draw(sbr_render_data& Rd, const char* Function, const sbr_view_data* View, const sbr_render_options& Opt,
                const sbr_gpu_target& T, sbr_gpu_frame_stats& St)
{
    const auto T0 = Clock::now();
    const Api& G = *Rd.G;
    if (sbr_result E = CheckView(Function, View, Opt)) return E;
    const uint32_t W = View->Width, H = View->Height;
    if (sbr_result E = EnsureImages(Rd, Function, W, H)) return E;
    while (G.glGetError() != GL_NO_ERROR) {} // the caller's, not ours
    Rd.DebugErrors.clear();

    const double Fov = View->FovY == 0 ? kPi / 3 : View->FovY;
    const double TanHalf = std::tan(Fov / 2);
    const double Lod = Opt.LodPixels * 2 * TanHalf / H;
    float Light[3], Sky[3];
    sbr::ShadingLight(Opt, Light, Sky);
    const double VS = Rd.VoxelSize;
    const double Eye[3] = {(View->Position.X - Rd.Origin.X) / VS, (View->Position.Y - Rd.Origin.Y) / VS,
                           (View->Position.Z - Rd.Origin.Z) / VS};

    // The beam pass bounds the first hit of rays that stop at leaves only (no level of detail).
    const bool Beam = Rd.BeamOn && Lod == 0;
    const uint32_t TilesX = (W + 7) / 8, TilesY = (H + 7) / 8;
    const TileRect Rect = RootTiles(*View, Eye, double(uint64_t(1) << Rd.MaxDepth), TanHalf, W, H);
    if (Beam)
    {
        uint32_t Grown = 0;
        const uint64_t Need = 16 + uint64_t(TilesX) * TilesY * (Rd.Config.Fp64 ? 16 : 8);
        if (sbr_result E = Reserve(Rd, Function, Rd.Tiles, Need, std::max(Need, Rd.Limit), 0, Grown)) return E;
    }
    KernelVariant Variant;
    Variant.Shading = int(Opt.Shading);
    Variant.Shadows = Opt.Shadows != 0 && Opt.Shading == SBR_SHADING_FULL;
    Variant.Cells = T.Cells != nullptr;
    Variant.Beam = Beam;
    GLuint Kernel = 0;
    if (sbr_result E = VariantProgram(Rd, Function, Variant, Kernel)) return E;
    GLuint P = Kernel;
    auto Loc = [&](const char* Name) { return G.glGetUniformLocation(P, Name); };
    auto Vec3 = [&](const char* Name, double X, double Y, double Z) {
        if (Rd.Config.Fp64) G.glProgramUniform3d(P, Loc(Name), X, Y, Z);
        else G.glProgramUniform3f(P, Loc(Name), float(X), float(Y), float(Z));
    };
    auto Real = [&](const char* Name, double X) {
        if (Rd.Config.Fp64) G.glProgramUniform1d(P, Loc(Name), X);
        else G.glProgramUniform1f(P, Loc(Name), float(X));
    };
    // The camera and scene, on both programs (beam.comp and raycast.comp declare the same names).
    for (GLuint Prog : {Rd.Beam, Kernel})
    {
        P = Prog;
        G.glProgramUniform2i(P, Loc("uSize"), GLint(W), GLint(H));
        Vec3("uEye", Eye[0], Eye[1], Eye[2]);
        Vec3("uForward", View->Forward.X, View->Forward.Y, View->Forward.Z);
        Vec3("uRight", View->Right.X, View->Right.Y, View->Right.Z);
        Vec3("uUp", View->Up.X, View->Up.Y, View->Up.Z);
        Real("uTanHalf", TanHalf);
        G.glProgramUniform1i(P, Loc("uMaxDepth"), GLint(Rd.MaxDepth));
        G.glProgramUniform2ui(P, Loc("uRoot"), Rd.Root.Blk, Rd.Root.Slot);
    }
    P = Kernel;
    G.glProgramUniform2i(Rd.Beam, G.glGetUniformLocation(Rd.Beam, "uTiles"), GLint(TilesX), GLint(TilesY));
    {
        // The beam search stops at occupied cells smaller than half a tile's footprint at their
        // distance: a bound looser by at most about that, for a much shorter search. (Measured
        // on W6, d = 10: 0 (leaves only) and 1 cost the frame more, far and close.)
        const double Cut = kBeamCut * 8 * 2 * TanHalf / H;
        if (Rd.Config.Fp64) G.glProgramUniform1d(Rd.Beam, G.glGetUniformLocation(Rd.Beam, "uCut2"), Cut * Cut);
        else G.glProgramUniform1f(Rd.Beam, G.glGetUniformLocation(Rd.Beam, "uCut2"), float(Cut * Cut));
    }
    G.glProgramUniform4i(Rd.Beam, G.glGetUniformLocation(Rd.Beam, "uTileRect"), GLint(Rect.X0), GLint(Rect.Y0),
                         GLint(Rect.X1 - Rect.X0), GLint(Rect.Y1 - Rect.Y0));
    G.glProgramUniform1i(P, Loc("uTilesX"), GLint(TilesX));
    Real("uLod", Lod);
    Real("uVoxelSize", VS);
    G.glProgramUniform2ui(P, Loc("uRootAttr"), Rd.RootAttr[0], Rd.RootAttr[1]);
    G.glProgramUniform3f(P, Loc("uLight"), Light[0], Light[1], Light[2]);
    G.glProgramUniform3f(P, Loc("uSky"), Sky[0], Sky[1], Sky[2]);
    if (T.Cells && (!Rd.CellTex || Rd.CellW != W || Rd.CellH != H))
    {
        if (Rd.CellTex) G.glDeleteTextures(1, &Rd.CellTex);
        G.glCreateTextures(GL_TEXTURE_2D, 1, &Rd.CellTex);
        G.glTextureStorage2D(Rd.CellTex, 1, GL_RGBA32I, GLsizei(W), GLsizei(H));
        Rd.CellW = W;
        Rd.CellH = H;
    }
    if (!Rd.NoCellTex)
    {
        G.glCreateTextures(GL_TEXTURE_2D, 1, &Rd.NoCellTex);
        G.glTextureStorage2D(Rd.NoCellTex, 1, GL_RGBA32I, 1, 1);
    }
    G.glProgramUniform2i(Rd.DepthGrey, G.glGetUniformLocation(Rd.DepthGrey, "uSize"), GLint(W), GLint(H));

    // Depth shading writes the distances; the grey levels (depth_grey.comp) are made only when the
    // colours are looked at (read back, written out or presented), as a frame's own image is not
    // kept between calls.
    const bool DepthMode = Opt.Shading == SBR_SHADING_DEPTH && (T.RGBA || T.PNGPath || T.Present);
    if (DepthMode)
    {
        const uint32_t Reset[2] = {0xFFFFFFFFu, 0u};
        G.glNamedBufferSubData(Rd.Stats.Id, 0, 8, Reset);
    }
    BindScene(Rd);
    G.glBindImageTexture(0, Rd.ColourTex, 0, GL_FALSE, 0, GL_READ_WRITE, GL_R32UI);
    G.glBindImageTexture(1, Rd.DepthTex, 0, GL_FALSE, 0, GL_READ_WRITE, GL_R32F);
    G.glBindImageTexture(2, T.Cells ? Rd.CellTex : Rd.NoCellTex, 0, GL_FALSE, 0, GL_WRITE_ONLY, GL_RGBA32I);
    const GLuint GX = (W + kWorkGroupX - 1) / kWorkGroupX, GY = (H + kWorkGroupY - 1) / kWorkGroupY;

    G.glQueryCounter(Rd.Queries[0], GL_TIMESTAMP);
    G.glBeginQuery(GL_TIME_ELAPSED, Rd.Queries[1]);
    if (Beam)
    {
        // The kernel runs only over the tiles the beam pass lists: every other pixel keeps the miss
        // result cleared here (full shading: the sky; normals: black; depth shading's colours
        // come from depth_grey.comp).
        const float Inf = std::numeric_limits<float>::infinity();
        G.glClearTexImage(Rd.DepthTex, 0, GL_RED, GL_FLOAT, &Inf);
        if (Opt.Shading != SBR_SHADING_DEPTH)
        {
            const uint32_t Miss = Opt.Shading == SBR_SHADING_FULL ? sbr_shade_pack(Sky[0], Sky[1], Sky[2]) : sbr_shade_pack(0, 0, 0);
            G.glClearTexImage(Rd.ColourTex, 0, GL_RED_INTEGER, GL_UNSIGNED_INT, &Miss);
        }
        if (T.Cells)
        {
            const GLint None[4] = {-1, -1, -1, -1};
            G.glClearTexImage(Rd.CellTex, 0, GL_RGBA_INTEGER, GL_INT, None);
        }
        const uint32_t Groups[4] = {0, 1, 1, 0};
        G.glNamedBufferSubData(Rd.Tiles.Id, 0, 16, Groups);
        // beam.comp's invocations go in 4x2 blocks of tiles, 8 blocks per work group.
        const uint32_t Blocks = ((Rect.X1 - Rect.X0 + 3) / 4) * ((Rect.Y1 - Rect.Y0 + 1) / 2);
        if (Rect.X1 > Rect.X0 && Rect.Y1 > Rect.Y0)
        {
            G.glUseProgram(Rd.Beam);
            G.glDispatchCompute((Blocks + 7) / 8, 1, 1);
        }
        G.glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT | GL_COMMAND_BARRIER_BIT | GL_SHADER_IMAGE_ACCESS_BARRIER_BIT);
    }
    G.glQueryCounter(Rd.Queries[3], GL_TIMESTAMP);
    G.glUseProgram(P);
    if (Beam)
    {
        G.glBindBuffer(GL_DISPATCH_INDIRECT_BUFFER, Rd.Tiles.Id);
        G.glDispatchComputeIndirect(0);
        G.glBindBuffer(GL_DISPATCH_INDIRECT_BUFFER, 0);
    }
    else G.glDispatchCompute(GX, GY, 1);
    G.glQueryCounter(Rd.Queries[4], GL_TIMESTAMP);
    if (DepthMode)
    {
        G.glMemoryBarrier(GL_SHADER_IMAGE_ACCESS_BARRIER_BIT | GL_SHADER_STORAGE_BARRIER_BIT);
        G.glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, Rd.Stats.Id);
        G.glUseProgram(Rd.DepthGrey);
        const GLint PassLoc = G.glGetUniformLocation(Rd.DepthGrey, "uPass");
        G.glProgramUniform1i(Rd.DepthGrey, PassLoc, 0);
        G.glDispatchCompute((H + 63) / 64, 1, 1);
        G.glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
        G.glProgramUniform1i(Rd.DepthGrey, PassLoc, 1);
        G.glDispatchCompute(GLuint((uint64_t(W) * H + 63) / 64), 1, 1);
    }
    G.glEndQuery(GL_TIME_ELAPSED);
    G.glQueryCounter(Rd.Queries[2], GL_TIMESTAMP);
    G.glUseProgram(0);
    G.glMemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT | GL_TEXTURE_UPDATE_BARRIER_BIT | GL_SHADER_IMAGE_ACCESS_BARRIER_BIT);
    if (sbr_result E = CheckGl(Rd, Function, "dispatching the ray-casting kernel")) return E;

    GLuint64 Ts0 = 0, Elapsed = 0, Ts1 = 0;
    G.glGetQueryObjectui64v(Rd.Queries[0], GL_QUERY_RESULT, &Ts0);
    G.glGetQueryObjectui64v(Rd.Queries[1], GL_QUERY_RESULT, &Elapsed);
    G.glGetQueryObjectui64v(Rd.Queries[2], GL_QUERY_RESULT, &Ts1);
    GLuint64 TsBeam = 0, TsCast = 0;
    G.glGetQueryObjectui64v(Rd.Queries[3], GL_QUERY_RESULT, &TsBeam);
    G.glGetQueryObjectui64v(Rd.Queries[4], GL_QUERY_RESULT, &TsCast);
    St.BeamMs = Beam && TsBeam > Ts0 ? double(TsBeam - Ts0) * 1e-6 : 0.0;
    St.RaycastMs = TsCast > TsBeam ? double(TsCast - TsBeam) * 1e-6 : 0.0;
    St.ElapsedMs = double(Elapsed) * 1e-6;
    St.TimestampMs = Ts1 > Ts0 ? double(Ts1 - Ts0) * 1e-6 : 0.0;
    // llvmpipe's GL_TIME_ELAPSED does not cover compute work (about 1 ns); the timestamp pair does.
    if (St.ElapsedMs < 0.01 * St.TimestampMs) Rd.TimeElapsedCoversCompute = false;
    St.GpuTimer = Rd.TimeElapsedCoversCompute ? "GL_TIME_ELAPSED" : "GL_TIMESTAMP pair";
    St.GpuMs = Rd.TimeElapsedCoversCompute ? St.ElapsedMs : St.TimestampMs;
    St.Rays = uint64_t(W) * H;

    if (T.Present)
    {
        const GLboolean Depth = G.glIsEnabled(GL_DEPTH_TEST), Blend = G.glIsEnabled(GL_BLEND),
                        Scissor = G.glIsEnabled(GL_SCISSOR_TEST);
        G.glDisable(GL_DEPTH_TEST);
        G.glDisable(GL_BLEND);
        G.glDisable(GL_SCISSOR_TEST);
        G.glUseProgram(Rd.Present);
        G.glBindVertexArray(Rd.Vao);
        G.glBindTextureUnit(0, Rd.ColourTex);
        G.glDrawArrays(GL_TRIANGLES, 0, 3);
        G.glBindVertexArray(0);
        G.glUseProgram(0);
        if (Depth) G.glEnable(GL_DEPTH_TEST);
        if (Blend) G.glEnable(GL_BLEND);
        if (Scissor) G.glEnable(GL_SCISSOR_TEST);
        if (sbr_result E = CheckGl(Rd, Function, "presenting the image")) return E;
    }

    const size_t Px = size_t(W) * H;
    const bool WantRgba = T.RGBA || T.PNGPath;
    if (WantRgba || T.Depth || T.Cells)
    {
        std::vector<uint8_t> RgbaTmp;
        uint8_t* Rgba = T.RGBA;
        if (WantRgba && !Rgba)
        {
            RgbaTmp.resize(Px * 4);
            Rgba = RgbaTmp.data();
        }
        if (Rgba) G.glGetTextureImage(Rd.ColourTex, 0, GL_RED_INTEGER, GL_UNSIGNED_INT, GLsizei(Px * 4), Rgba);
        std::vector<float> DepthTmp;
        float* Depth = T.Depth;
        if (!Depth)
        {
            DepthTmp.resize(Px);
            Depth = DepthTmp.data();
        }
        G.glGetTextureImage(Rd.DepthTex, 0, GL_RED, GL_FLOAT, GLsizei(Px * 4), Depth);
        if (T.Cells) G.glGetTextureImage(Rd.CellTex, 0, GL_RGBA_INTEGER, GL_INT, GLsizei(Px * 16), T.Cells);
        if (sbr_result E = CheckGl(Rd, Function, "reading the image back")) return E;
        DepthStats(Depth, Px, St);
        if (T.PNGPath)
            if (sbr_result E = SBR_WritePNG(T.PNGPath, Rgba, W, H)) return E;
    }
    St.WallMs = MsSince(T0);
    return SBR_OK;
}

sbr_result LoadApi(const char* Function, const Api*& G)
{
    const char* Why = nullptr;
    G = Load(&Why);
    if (!G) return sbr::Fail(SBR_ERROR_UNSUPPORTED, "%s: %s", Function, Why ? Why : "OpenGL is not available");
    return SBR_OK;
}

} // namespace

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
        for (GpuBuffer* B : {&Meta, &Stats, &Tiles})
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

namespace {

sbr_result Update(const char* F, sbr_render_data* Rd, const sbr_svo* Scene, const uint32_t* Blocks,
                  const sbr_block_change* Changes, bool Ranges, size_t Count, uint32_t Flags, sbr_gpu_update_stats* OutStats)
{
    return sbr::Guard(F, [&]() -> sbr_result {
        if (OutStats) *OutStats = sbr_gpu_update_stats{};
        if (!Rd || !Scene) return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: %s is NULL", F, !Rd ? "RenderData" : "Scene");
        if (!Blocks && !Changes && Count)
            return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: %s is NULL but the count is %zu", F, Ranges ? "Changes" : "Blocks",
                             Count);
        static const sbr_block_change kNoChange{};
        if (Ranges && !Changes) Changes = &kNoChange; // nothing listed: not a full upload
        if (Flags & ~uint32_t(SBR_GPU_UPDATE_WAIT))
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: unknown Flags 0x%x", F, Flags);
        if (Scene->MaxDepth != Rd->MaxDepth || Scene->AttrStride != Rd->AttrStride || Scene->HasColour != Rd->HasColour ||
            Scene->HasNormal != Rd->HasNormal)
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT,
                             "%s: Scene (depth %u) is not the scene the render data was created from (depth %u, same "
                             "attributes required)",
                             F, Scene->MaxDepth, Rd->MaxDepth);
        CurrentScope Scope(*Rd->G, Rd->Egl);
        if (!Scope.Ok()) return sbr::Fail(SBR_ERROR_INTERNAL, "%s: cannot make the headless context current", F);
        if (!Rd->G->glGetString(GL_VERSION)) return sbr::Fail(SBR_ERROR_UNSUPPORTED, "%s: no current OpenGL context", F);
        while (Rd->G->glGetError() != GL_NO_ERROR) {}
        const auto T0 = Clock::now();
        sbr_gpu_update_stats St{};
        if (sbr_result E = Upload(*Rd, F, *Scene, Blocks, Changes, Count, St)) return E;
        uint32_t Recompiled = 0;
        if (sbr_result E = EnsureKernel(*Rd, F, Rd->Config.Fp64, Recompiled)) return E;
        St.Recompiled = Recompiled;
        if (Flags & SBR_GPU_UPDATE_WAIT)
        {
            // The slot closed last holds the last copies (GL runs the copies in order).
            Rd->Slot = (Rd->Slot + kRingSlots - 1) % kRingSlots;
            uint32_t Waits = 0;
            sbr_result E = WaitSlot(*Rd, F, Waits);
            Rd->Slot = (Rd->Slot + 1) % kRingSlots;
            if (E) return E;
            Rd->G->glFinish(); // and any buffer growth copies
        }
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
    return Update("SBR_UpdateRenderData", Rd, Scene, Blocks, nullptr, false, BlockCount, 0, OutStats);
}

SBR_API sbr_result SBR_UpdateRenderDataRanges(sbr_render_data* Rd, const sbr_svo* Scene, const sbr_block_change* Changes,
                                              size_t Count, uint32_t Flags, sbr_gpu_update_stats* OutStats)
{
    return Update("SBR_UpdateRenderDataRanges", Rd, Scene, nullptr, Changes, true, Count, Flags, OutStats);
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
        Out->AttributeBytes = Rd->AttrStride ? Rd->RecUsed * Rd->AttrStride + Rd->BaseBytes : 0;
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

} // namespace gl
} // namespace sbr
