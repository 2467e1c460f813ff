// One frame: the beam pass (shaders/beam.comp, one invocation per 8x8 tile: a lower bound on the
// first hit of the tile's rays, or "all miss"), then the ray-casting pass (shaders/raycast.comp,
// rays start at their tile's bound, the same hits as from the eye), then in depth shading the grey
// levels (depth_grey.comp); timer queries around the passes, then presentation and read back as
// the target asks. The ray-casting kernel is compiled per variant (shading mode, shadows,
// picking, beam) on first use: llvmpipe executes both sides of a branch, so a uniform switch would
// make every pixel pay for the code of every mode.
#include "core/error.h"
#include "render/render_data.h"
#include "trace/shading.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace sbr {
namespace gl {

namespace {

constexpr double kPi = 3.14159265358979323846;

sbr_result CheckViewOf(const char* Function, const sbr_view_data* View, const sbr_render_options& Opt)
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
    if (Opt.Shading == SBR_SHADING_USER)
        return sbr::Fail(SBR_ERROR_UNSUPPORTED, "%s: SBR_SHADING_USER is not supported by the GPU renderer yet", Function);
    if (Opt.Shading != SBR_SHADING_FULL && Opt.Shading != SBR_SHADING_DEPTH && Opt.Shading != SBR_SHADING_NORMALS &&
        Opt.Shading != SBR_SHADING_ALBEDO)
        return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: unknown shading mode %d", Function, int(Opt.Shading));
    if (!(Opt.LodPixels >= 0) || std::isinf(Opt.LodPixels))
        return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: LodPixels %g must be finite and >= 0", Function, Opt.LodPixels);
    if (!std::isfinite(Opt.LightDir.X) || !std::isfinite(Opt.LightDir.Y) || !std::isfinite(Opt.LightDir.Z))
        return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: LightDir is not finite", Function);
    if (Opt.HasBackground &&
        (!std::isfinite(Opt.Background.X) || !std::isfinite(Opt.Background.Y) || !std::isfinite(Opt.Background.Z)))
        return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: Background is not finite", Function);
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

// beam.comp's cut: the search stops at occupied cells smaller than this fraction of a tile's
// footprint at their distance. Such a cell holds a leaf, so its distance still bounds the tile's
// first hits; the bound is looser by at most about the cut, for a much shorter search.
constexpr double kBeamCut = 0.5;

// What the passes of one frame need, from the view and the options.
struct FramePlan
{
    uint32_t W, H;
    double TanHalf, Lod;
    float Light[3];
    uint32_t Miss;      // packed colour of a miss (sbr::ShadingSetup)
    double Eye[3];      // voxel units
    bool Beam;          // the beam pass runs
    uint32_t TilesX, TilesY;
    TileRect Rect;      // the tiles the beam pass searches
    bool DepthMode;     // depth shading's grey levels are made
    KernelVariant Variant;
};

FramePlan PlanFrame(const sbr_render_data& Rd, const sbr_view_data& View, const sbr_render_options& Opt,
                    const sbr_gpu_target& T)
{
    FramePlan F;
    F.W = View.Width;
    F.H = View.Height;
    const double Fov = View.FovY == 0 ? kPi / 3 : View.FovY;
    F.TanHalf = std::tan(Fov / 2);
    F.Lod = Opt.LodPixels * 2 * F.TanHalf / F.H;
    sbr::ShadingSetup(Opt, F.Light, F.Miss);
    const double VS = Rd.VoxelSize;
    F.Eye[0] = (View.Position.X - Rd.Origin.X) / VS;
    F.Eye[1] = (View.Position.Y - Rd.Origin.Y) / VS;
    F.Eye[2] = (View.Position.Z - Rd.Origin.Z) / VS;
    // The beam pass bounds the first hit of rays that stop at leaves only (no level of detail).
    F.Beam = Rd.BeamOn && F.Lod == 0;
    F.TilesX = (F.W + 7) / 8;
    F.TilesY = (F.H + 7) / 8;
    F.Rect = RootTiles(View, F.Eye, double(uint64_t(1) << Rd.MaxDepth), F.TanHalf, F.W, F.H);
    // Depth shading writes the distances; the grey levels (depth_grey.comp) are made only when the
    // colours are looked at (read back, written out or presented), as a frame's own image is not
    // kept between calls.
    F.DepthMode = Opt.Shading == SBR_SHADING_DEPTH && (T.RGBA || T.PNGPath || T.Present);
    F.Variant.Shading = int(Opt.Shading);
    F.Variant.Shadows = Opt.Shadows != 0 && Opt.Shading == SBR_SHADING_FULL;
    F.Variant.Cells = T.Cells != nullptr;
    F.Variant.Beam = F.Beam;
    return F;
}

// The camera, scene and shading uniforms of the beam pass, the kernel and depth shading.
void SetUniforms(const sbr_render_data& Rd, const FramePlan& F, const sbr_view_data& View, GLuint Kernel)
{
    const Api& G = *Rd.G;
    // The camera and scene, on both programs (beam.comp and raycast.comp declare the same names).
    for (GLuint Prog : {Rd.Beam, Kernel})
    {
        const Uniforms U{G, Prog, Rd.Config.Fp64};
        G.glProgramUniform2i(Prog, U.Loc("uSize"), GLint(F.W), GLint(F.H));
        U.Vec3("uEye", F.Eye[0], F.Eye[1], F.Eye[2]);
        U.Vec3("uForward", View.Forward.X, View.Forward.Y, View.Forward.Z);
        U.Vec3("uRight", View.Right.X, View.Right.Y, View.Right.Z);
        U.Vec3("uUp", View.Up.X, View.Up.Y, View.Up.Z);
        U.Real("uTanHalf", F.TanHalf);
        G.glProgramUniform1i(Prog, U.Loc("uMaxDepth"), GLint(Rd.MaxDepth));
        G.glProgramUniform2ui(Prog, U.Loc("uRoot"), Rd.Root.Blk, Rd.Root.Slot);
    }
    const Uniforms B{G, Rd.Beam, Rd.Config.Fp64};
    G.glProgramUniform2i(Rd.Beam, B.Loc("uTiles"), GLint(F.TilesX), GLint(F.TilesY));
    const double Cut = kBeamCut * 8 * 2 * F.TanHalf / F.H;
    B.Real("uCut2", Cut * Cut);
    G.glProgramUniform4i(Rd.Beam, B.Loc("uTileRect"), GLint(F.Rect.X0), GLint(F.Rect.Y0), GLint(F.Rect.X1 - F.Rect.X0),
                         GLint(F.Rect.Y1 - F.Rect.Y0));
    const Uniforms K{G, Kernel, Rd.Config.Fp64};
    G.glProgramUniform1i(Kernel, K.Loc("uTilesX"), GLint(F.TilesX));
    K.Real("uLod", F.Lod);
    K.Real("uVoxelSize", Rd.VoxelSize);
    G.glProgramUniform2ui(Kernel, K.Loc("uRootAttr"), Rd.RootAttr[0], Rd.RootAttr[1]);
    G.glProgramUniform3f(Kernel, K.Loc("uLight"), F.Light[0], F.Light[1], F.Light[2]);
    G.glProgramUniform1ui(Kernel, K.Loc("uMiss"), F.Miss);
}

// The hit-cell image when the target asks for cells, and the 1x1 stand-in bound otherwise.
void EnsureCellImages(sbr_render_data& Rd, uint32_t W, uint32_t H, bool Cells)
{
    const Api& G = *Rd.G;
    if (Cells && (!Rd.CellTex || Rd.CellW != W || Rd.CellH != H))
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
}

// The beam pass. The kernel then runs only over the tiles it lists: every other pixel keeps the
// miss colour cleared here (sbr::ShadingSetup; depth shading's colours come from depth_grey.comp).
void RunBeamPass(const sbr_render_data& Rd, const FramePlan& F, const sbr_render_options& Opt, bool Cells)
{
    const Api& G = *Rd.G;
    const float Inf = std::numeric_limits<float>::infinity();
    G.glClearTexImage(Rd.DepthTex, 0, GL_RED, GL_FLOAT, &Inf);
    if (Opt.Shading != SBR_SHADING_DEPTH)
    {
        G.glClearTexImage(Rd.ColourTex, 0, GL_RED_INTEGER, GL_UNSIGNED_INT, &F.Miss);
    }
    if (Cells)
    {
        const GLint None[4] = {-1, -1, -1, -1};
        G.glClearTexImage(Rd.CellTex, 0, GL_RGBA_INTEGER, GL_INT, None);
    }
    const uint32_t Groups[4] = {0, 1, 1, 0};
    G.glNamedBufferSubData(Rd.Tiles.Id, 0, 16, Groups);
    // beam.comp's invocations go in 4x2 blocks of tiles, 8 blocks per work group.
    const TileRect& Rect = F.Rect;
    const uint32_t Blocks = ((Rect.X1 - Rect.X0 + 3) / 4) * ((Rect.Y1 - Rect.Y0 + 1) / 2);
    if (Rect.X1 > Rect.X0 && Rect.Y1 > Rect.Y0)
    {
        G.glUseProgram(Rd.Beam);
        G.glDispatchCompute((Blocks + 7) / 8, 1, 1);
    }
    G.glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT | GL_COMMAND_BARRIER_BIT | GL_SHADER_IMAGE_ACCESS_BARRIER_BIT);
}

// Depth shading's grey levels: the image's depth range (pass 0), then the colours (pass 1).
void RunDepthGrey(const sbr_render_data& Rd, uint32_t W, uint32_t H)
{
    const Api& G = *Rd.G;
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

// The passes, between the timer queries (timestamp before, time elapsed, timestamp after; and
// timestamps after the beam pass and after ray casting).
void RunPasses(const sbr_render_data& Rd, const FramePlan& F, const sbr_render_options& Opt, bool Cells, GLuint Kernel)
{
    const Api& G = *Rd.G;
    G.glQueryCounter(Rd.Queries[0], GL_TIMESTAMP);
    G.glBeginQuery(GL_TIME_ELAPSED, Rd.Queries[1]);
    if (F.Beam) RunBeamPass(Rd, F, Opt, Cells);
    G.glQueryCounter(Rd.Queries[3], GL_TIMESTAMP);
    G.glUseProgram(Kernel);
    if (F.Beam)
    {
        G.glBindBuffer(GL_DISPATCH_INDIRECT_BUFFER, Rd.Tiles.Id);
        G.glDispatchComputeIndirect(0);
        G.glBindBuffer(GL_DISPATCH_INDIRECT_BUFFER, 0);
    }
    else G.glDispatchCompute((F.W + kWorkGroupX - 1) / kWorkGroupX, (F.H + kWorkGroupY - 1) / kWorkGroupY, 1);
    G.glQueryCounter(Rd.Queries[4], GL_TIMESTAMP);
    if (F.DepthMode) RunDepthGrey(Rd, F.W, F.H);
    G.glEndQuery(GL_TIME_ELAPSED);
    G.glQueryCounter(Rd.Queries[2], GL_TIMESTAMP);
    G.glUseProgram(0);
    G.glMemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT | GL_TEXTURE_UPDATE_BARRIER_BIT | GL_SHADER_IMAGE_ACCESS_BARRIER_BIT);
}

// The frame's GPU times from the queries (waits for them).
void ReadTimers(sbr_render_data& Rd, bool Beam, sbr_gpu_frame_stats& St)
{
    const Api& G = *Rd.G;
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
    // llvmpipe's GL_TIME_ELAPSED does not cover compute work (it reports next to nothing); the
    // timestamp pair does.
    if (St.ElapsedMs < 0.01 * St.TimestampMs) Rd.TimeElapsedCoversCompute = false;
    St.GpuTimer = Rd.TimeElapsedCoversCompute ? "GL_TIME_ELAPSED" : "GL_TIMESTAMP pair";
    St.GpuMs = Rd.TimeElapsedCoversCompute ? St.ElapsedMs : St.TimestampMs;
}

// Draws the colour image over the current framebuffer, leaving the caller's state as it was.
sbr_result PresentImage(sbr_render_data& Rd, const char* Function)
{
    const Api& G = *Rd.G;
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
    return CheckGl(Rd, Function, "presenting the image");
}

// The images the target asks for, read back (and written out), and the depth statistics.
sbr_result ReadBack(sbr_render_data& Rd, const char* Function, const sbr_gpu_target& T, uint32_t W, uint32_t H,
                    sbr_gpu_frame_stats& St)
{
    const Api& G = *Rd.G;
    const size_t Px = size_t(W) * H;
    const bool WantRgba = T.RGBA || T.PNGPath;
    if (!WantRgba && !T.Depth && !T.Cells) return SBR_OK;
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
    return SBR_OK;
}

} // namespace

sbr_result CheckView(const char* Function, const sbr_view_data* View, const sbr_render_options& Opt)
{
    return CheckViewOf(Function, View, Opt);
}

sbr_result EnsureFrameImages(sbr_render_data& Rd, const char* Function, uint32_t W, uint32_t H, bool Cells)
{
    if (sbr_result E = EnsureImages(Rd, Function, W, H)) return E;
    EnsureCellImages(Rd, W, H, Cells);
    return CheckGl(Rd, Function, "allocating the frame images");
}

void TimedDispatch(sbr_render_data& Rd, uint32_t W, uint32_t H, bool DepthMode, GLuint Kernel, uint32_t GroupsX,
                   uint32_t GroupsY)
{
    const Api& G = *Rd.G;
    G.glQueryCounter(Rd.Queries[0], GL_TIMESTAMP);
    G.glBeginQuery(GL_TIME_ELAPSED, Rd.Queries[1]);
    G.glQueryCounter(Rd.Queries[3], GL_TIMESTAMP);
    G.glUseProgram(Kernel);
    G.glDispatchCompute(GroupsX, GroupsY, 1);
    G.glQueryCounter(Rd.Queries[4], GL_TIMESTAMP);
    if (DepthMode) RunDepthGrey(Rd, W, H);
    G.glEndQuery(GL_TIME_ELAPSED);
    G.glQueryCounter(Rd.Queries[2], GL_TIMESTAMP);
    G.glUseProgram(0);
    G.glMemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT | GL_TEXTURE_UPDATE_BARRIER_BIT | GL_SHADER_IMAGE_ACCESS_BARRIER_BIT);
}

sbr_result FinishFrame(sbr_render_data& Rd, const char* Function, const sbr_gpu_target& T, uint32_t W, uint32_t H,
                       sbr_gpu_frame_stats& St)
{
    ReadTimers(Rd, false, St);
    St.Rays = uint64_t(W) * H;
    if (T.Present)
        if (sbr_result E = PresentImage(Rd, Function)) return E;
    return ReadBack(Rd, Function, T, W, H, St);
}

sbr_result Draw(sbr_render_data& Rd, const char* Function, const sbr_view_data* View, const sbr_render_options& Opt,
                const sbr_gpu_target& T, sbr_gpu_frame_stats& St)
{
    const auto T0 = Clock::now();
    const Api& G = *Rd.G;
    if (sbr_result E = CheckViewOf(Function, View, Opt)) return E;
    if (sbr_result E = EnsureImages(Rd, Function, View->Width, View->Height)) return E;
    while (G.glGetError() != GL_NO_ERROR) {} // the caller's, not ours
    Rd.DebugErrors.clear();

    const FramePlan F = PlanFrame(Rd, *View, Opt, T);
    if (F.Beam)
    {
        uint32_t Grown = 0;
        const uint64_t Need = 16 + uint64_t(F.TilesX) * F.TilesY * (Rd.Config.Fp64 ? 16 : 8);
        if (sbr_result E = Reserve(Rd, Function, Rd.Tiles, Need, std::max(Need, Rd.Limit), 0, Grown)) return E;
    }
    GLuint Kernel = 0;
    if (sbr_result E = VariantProgram(Rd, Function, F.Variant, Kernel)) return E;
    SetUniforms(Rd, F, *View, Kernel);
    EnsureCellImages(Rd, F.W, F.H, T.Cells != nullptr);
    G.glProgramUniform2i(Rd.DepthGrey, G.glGetUniformLocation(Rd.DepthGrey, "uSize"), GLint(F.W), GLint(F.H));
    G.glProgramUniform1ui(Rd.DepthGrey, G.glGetUniformLocation(Rd.DepthGrey, "uMiss"), F.Miss);
    if (F.DepthMode)
    {
        const uint32_t Reset[2] = {0xFFFFFFFFu, 0u};
        G.glNamedBufferSubData(Rd.Stats.Id, 0, 8, Reset);
    }
    BindScene(Rd);
    G.glBindImageTexture(0, Rd.ColourTex, 0, GL_FALSE, 0, GL_READ_WRITE, GL_R32UI);
    G.glBindImageTexture(1, Rd.DepthTex, 0, GL_FALSE, 0, GL_READ_WRITE, GL_R32F);
    G.glBindImageTexture(2, T.Cells ? Rd.CellTex : Rd.NoCellTex, 0, GL_FALSE, 0, GL_WRITE_ONLY, GL_RGBA32I);
    RunPasses(Rd, F, Opt, T.Cells != nullptr, Kernel);
    if (sbr_result E = CheckGl(Rd, Function, "dispatching the ray-casting kernel")) return E;

    ReadTimers(Rd, F.Beam, St);
    St.Rays = uint64_t(F.W) * F.H;
    if (T.Present)
        if (sbr_result E = PresentImage(Rd, Function)) return E;
    if (sbr_result E = ReadBack(Rd, Function, T, F.W, F.H, St)) return E;
    St.WallMs = MsSince(T0);
    return SBR_OK;
}

} // namespace gl
} // namespace sbr
