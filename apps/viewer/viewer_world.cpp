// World mode (--world [GENERATOR|STORE]): an unbounded streamed world (sabre.h, "Worlds") instead
// of a scene. The fly camera moves in voxels relative to an anchor voxel; each frame the world's
// residency is updated for the camera and the resident tiles are drawn from the world's GPU copy
// (SBR_DrawWorld); edits go through the world edit calls and reach the store (written on eviction, on `save` and when the viewer closes, so a
// restart on the same store shows them).
#include "viewer.h"

#include <imgui.h>

#include <algorithm>
#include <chrono>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iterator>
#include <sys/stat.h>

namespace viewer {
namespace {

bool IsGenerator(const std::string& Name) { return Name == "w8_terrain" || Name == "terrain"; }

bool IsFolder(const std::string& Path)
{
    struct stat St{};
    return ::stat(Path.c_str(), &St) == 0 && S_ISDIR(St.st_mode);
}

// The store a generator's world uses when none is named: $XDG_DATA_HOME/sabre/worlds/NAME, else
// ~/.local/share/sabre/worlds/NAME, else ./sabre_world/NAME.
std::string DefaultStore(const std::string& Generator)
{
    const char* Xdg = std::getenv("XDG_DATA_HOME");
    const char* Home = std::getenv("HOME");
    if (Xdg && *Xdg) return std::string(Xdg) + "/sabre/worlds/" + Generator;
    if (Home && *Home) return std::string(Home) + "/.local/share/sabre/worlds/" + Generator;
    return "sabre_world/" + Generator;
}

void OnWorldError(sbr_result Result, const char* Message, sbr_lvec3 Tile, void*)
{
    std::fprintf(stderr, "sabre_viewer: world: tile %" PRId64 " %" PRId64 " %" PRId64 ": %s (%s)\n", Tile.X, Tile.Y,
                 Tile.Z, Message ? Message : "", SBR_ResultString(Result));
}

int64_t FloorToInt(double V) { return int64_t(std::floor(V)); }

std::string Bytes(uint64_t B)
{
    char Buf[32];
    std::snprintf(Buf, sizeof Buf, "%.1f MiB", double(B) / (1 << 20));
    return Buf;
}

} // namespace

bool Viewer::OpenWorld()
{
    // --world NAME picks a generator; anything else names a store folder (created, with
    // w8_terrain, when absent; an existing store brings its own generator).
    WorldState& M = World_;
    M.Generator = "w8_terrain";
    if (!Opt_.World.empty() && IsGenerator(Opt_.World)) M.Generator = Opt_.World;
    else if (!Opt_.World.empty()) M.Store = Opt_.World;
    if (!Opt_.Store.empty())
    {
        if (!M.Store.empty() && M.Store != Opt_.Store)
        {
            std::fprintf(stderr, "sabre_viewer: --world %s names a store and --store another (%s)\n", Opt_.World.c_str(),
                         Opt_.Store.c_str());
            return false;
        }
        M.Store = Opt_.Store;
    }
    if (M.Store.empty()) M.Store = DefaultStore(M.Generator);
    sbr_world_store_info Info{};
    const bool Existing = IsFolder(M.Store) && SBR_GetWorldStoreInfo(M.Store.c_str(), 0, 1, &Info) == SBR_OK;
    if (Existing && IsGenerator(Info.Generator)) M.Generator = Info.Generator;
    else if (Existing)
    {
        std::fprintf(stderr, "sabre_viewer: %s: a store of generator '%s', which the viewer does not have "
                             "(built in: w8_terrain, terrain)\n", M.Store.c_str(), Info.Generator);
        return false;
    }
    sbr_world_desc D{};
    if (M.Generator == "terrain")
    {
        M.Terrain = sbr_terrain_params{};
        M.Terrain.Seed = 1; // the seed `sabre world bake --generator terrain` uses by default
        D.Generator = SBR_TerrainWorldGenerator(&M.Terrain);
    }
    else D.Generator = SBR_W8TerrainGenerator();
    D.TileLog2 = Existing ? Info.TileLog2 : 0;
    D.VoxelSize = Existing ? Info.VoxelSize : 0;
    // Tile layers for ground from y = 0 up to 256 (both built-in terrains stay below it), as `sabre world`.
    const uint32_t T = D.TileLog2 ? D.TileLog2 : 9;
    D.TileLayers = uint32_t(std::max<int64_t>(1, (int64_t(256) + (int64_t(1) << T) - 1) >> T));
    D.BudgetBytes = Opt_.BudgetMiB << 20;
    D.ViewDistance = Opt_.ViewDistance;
    D.StoreFolder = M.Store.c_str();
    D.CreateStore = 1;
    D.ErrorFn = OnWorldError;
    // The start: above the ground near the origin, looking ahead and down.
    Cam_.ZUp = false;
    Cam_.Eye = {0.5, 200, 0.5};
    Cam_.Target = {100.5, 165, 20.5};
    M.Anchor = {0, 0, 0};
    D.Camera = WorldCamera();
    Note("opening the world: generator " + M.Generator + ", store " + M.Store);
    const auto Start = std::chrono::steady_clock::now();
    if (SBR_CreateWorld(&D, &M.W) != SBR_OK)
    {
        M.W = nullptr;
        std::fprintf(stderr, "sabre_viewer: world: %s\n", SBR_GetLastError());
        return false;
    }
    SBR_GetWorldStats(M.W, &M.Stats);
    // The GPU copy of the resident tiles, on the window's context.
    sbr_world_render_options Ro{};
    Ro.Render.Context = SBR_GL_CONTEXT_CURRENT;
    if (sbr_result E = SBR_CreateWorldRenderData(M.W, &Ro, &M.Rd))
    {
        M.Rd = nullptr;
        std::fprintf(stderr, "sabre_viewer: world: %s\n", SBR_GetLastError());
        if (E == SBR_ERROR_UNSUPPORTED) ExitCode_ = kExitNoGl; // no usable OpenGL 4.5 with compute shaders
        return false;
    }
    char Buf[160];
    std::snprintf(Buf, sizeof Buf, "world ready in %.0f ms: %" PRIu64 " tiles resident, %" PRIu64 " from the store",
                  std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - Start).count(),
                  M.Stats.TilesResident, M.Stats.TilesLoaded);
    Note(Buf);
    return true;
}

void Viewer::CloseWorld()
{
    WorldState& M = World_;
    if (M.W)
    {
        SBR_GetWorldStats(M.W, &M.Stats);
        const uint64_t Dirty = M.Stats.DirtyTiles;
        if (SBR_SaveWorld(M.W) != SBR_OK) Fail(std::string("world: saving the edits: ") + SBR_GetLastError());
        else if (Dirty) Note("saved " + std::to_string(Dirty) + " edited tiles to " + M.Store);
        SBR_DestroyWorldRenderData(M.Rd); // before its world
        M.Rd = nullptr;
        SBR_DestroyWorld(M.W);
        M.W = nullptr;
    }
}

// Keeps the camera within a few thousand voxels of the anchor, whole voxels moved to the anchor,
// so that its doubles keep their fractions exactly.
void Viewer::Rebase()
{
    const double Limit = 1024;
    if (std::fabs(Cam_.Eye.X) < Limit && std::fabs(Cam_.Eye.Y) < Limit && std::fabs(Cam_.Eye.Z) < Limit) return;
    const int64_t X = FloorToInt(Cam_.Eye.X), Y = FloorToInt(Cam_.Eye.Y), Z = FloorToInt(Cam_.Eye.Z);
    World_.Anchor = {World_.Anchor.X + X, World_.Anchor.Y + Y, World_.Anchor.Z + Z};
    Cam_.Move({-double(X), -double(Y), -double(Z)});
}

sbr_world_pos Viewer::WorldPos(sbr_dvec3 P) const
{
    sbr_world_pos W{};
    const int64_t X = FloorToInt(P.X), Y = FloorToInt(P.Y), Z = FloorToInt(P.Z);
    W.Voxel = {World_.Anchor.X + X, World_.Anchor.Y + Y, World_.Anchor.Z + Z};
    W.Offset = {P.X - double(X), P.Y - double(Y), P.Z - double(Z)};
    return W;
}

sbr_world_camera Viewer::WorldCamera() const
{
    sbr_world_camera C{};
    C.Eye = WorldPos(Cam_.Eye);
    Cam_.View(uint32_t(std::max(Fbw_, 1)), uint32_t(std::max(Fbh_, 1)), C.View);
    return C;
}

void Viewer::UpdateWorld()
{
    WorldState& M = World_;
    if (M.FlyFrames > 0)
    {
        Cam_.Move(M.FlyStep);
        --M.FlyFrames;
    }
    Rebase();
    const sbr_world_camera C = WorldCamera();
    if (SBR_UpdateWorld(M.W, &C) != SBR_OK) Fail(std::string("world update: ") + SBR_GetLastError());
    SBR_GetWorldStats(M.W, &M.Stats);
}

// The world's GPU copy brought towards the resident set (within the per-frame upload budget) and
// ray cast into the window (SBR_DrawWorld, presenting).
void Viewer::DrawWorld()
{
    WorldState& M = World_;
    UpdateWorld();
    const sbr_world_camera C = WorldCamera();
    View_ = C.View;
    View_.Position = Cam_.Eye;
    Render_.Shading = sbr_shading(Shading_);
    sbr_gpu_target T{};
    T.Present = 1;
    if (SBR_DrawWorld(M.Rd, M.W, &C, &Render_, &T, &M.Frame) != SBR_OK) Fail(std::string("draw: ") + SBR_GetLastError());
    Frame_ = M.Frame.Frame;
}

void Viewer::DrawWorldUi()
{
    const WorldState& M = World_;
    const sbr_world_stats& S = M.Stats;
    if (!ImGui::CollapsingHeader("World", ImGuiTreeNodeFlags_DefaultOpen)) return;
    ImGui::TextWrapped("%s, store %s", M.Generator.c_str(), M.Store.c_str());
    ImGui::Text("resident %s of %s", Bytes(S.ResidentBytes).c_str(), Bytes(S.BudgetBytes).c_str());
    std::string Levels;
    for (size_t L = 0; L < std::size(S.TilesPerLevel); ++L)
        if (S.TilesPerLevel[L]) Levels += (Levels.empty() ? "" : ", ") + ("L" + std::to_string(L)) + " " + std::to_string(S.TilesPerLevel[L]);
    ImGui::TextWrapped("tiles %" PRIu64 ": %s", S.TilesResident, Levels.empty() ? "-" : Levels.c_str());
    ImGui::Text("queue %" PRIu64 ", building %" PRIu64 ", evicted %" PRIu64, S.TilesQueued, S.TilesBuilding, S.TilesEvicted);
    ImGui::Text("generated %" PRIu64 ", loaded %" PRIu64 ", dirty %" PRIu64, S.TilesGenerated, S.TilesLoaded, S.DirtyTiles);
    ImGui::Text("update %.2f ms (thread CPU)", S.LastUpdateMs);
    const sbr_world_gpu_stats& G = M.Frame.Gpu;
    ImGui::Text("upload %s, %" PRIu64 " blocks a frame", Bytes(G.BytesUploaded).c_str(), G.BlocksUploaded);
    ImGui::Text("GPU %s, pool %s of %s", Bytes(G.GpuBytes).c_str(), Bytes(G.PoolUsedBytes).c_str(), Bytes(G.PoolBytes).c_str());
    ImGui::Text("tiles shown %" PRIu64 ", pending %" PRIu64 ", waiting %" PRIu64, G.TilesShown, G.TilesPending, G.TilesWaiting);
    const sbr_world_pos E = WorldPos(Cam_.Eye);
    ImGui::Text("eye voxel %" PRId64 " %" PRId64 " %" PRId64, E.Voxel.X, E.Voxel.Y, E.Voxel.Z);
}

bool Viewer::WorldPick(double X, double Y, bool Free, sbr_lvec3& Out)
{
    if (!InWorld()) return false;
    uint32_t Found = 0;
    const sbr_dvec3 D = RayThrough(View_, X, Y);
    const sbr_world_pos O = WorldPos(View_.Position);
    const sbr_result R = Free ? SBR_WorldNearestFreeSlot(World_.W, O, D, &Found, &Out)
                              : SBR_WorldNearestLeafSlot(World_.W, O, D, &Found, &Out);
    return R == SBR_OK && Found;
}

bool Viewer::WorldEditVoxel(sbr_lvec3 V, bool Place)
{
    sbr_voxel_attr A{};
    A.Colour = SBR_PackColour(SBR_ColourFromSRGB({Colour_[0], Colour_[1], Colour_[2]}));
    const sbr_result R = Place ? SBR_WorldInsertVoxel(World_.W, V, &A) : SBR_WorldDeleteVoxel(World_.W, V);
    if (R != SBR_OK) return Fail(std::string(Place ? "place: " : "destroy: ") + SBR_GetLastError()), false;
    ++Edits_;
    char Buf[128];
    std::snprintf(Buf, sizeof Buf, "%s voxel %" PRId64 " %" PRId64 " %" PRId64, Place ? "placed" : "destroyed", V.X, V.Y, V.Z);
    Note(Buf);
    return true;
}

bool Viewer::WorldBrushAt(sbr_lvec3 V)
{
    if (!(BrushRadius_ > 0) || BrushRadius_ > float(viewer::EditHistory::kMaxBrushRadius))
        return Fail("brush: the size must be in (0, " + std::to_string(viewer::EditHistory::kMaxBrushRadius) + "] voxels"), false;
    sbr_world_brush B{};
    B.Anchor = V;
    B.Brush.Shape = sbr_brush_shape(BrushShape_);
    B.Brush.Op = sbr_brush_op(BrushOp_);
    B.Brush.Centre = {0.5, 0.5, 0.5};
    B.Brush.Radius = BrushRadius_;
    B.Brush.HalfExtent = {BrushRadius_, BrushRadius_, BrushRadius_};
    B.Brush.Colour = SBR_PackColour(SBR_ColourFromSRGB({Colour_[0], Colour_[1], Colour_[2]}));
    uint64_t Changed = 0;
    if (SBR_WorldApplyBrush(World_.W, &B, &Changed) != SBR_OK) return Fail(std::string("brush: ") + SBR_GetLastError()), false;
    ++Edits_;
    static const char* kOps[] = {"add", "remove", "paint"};
    char Buf[160];
    std::snprintf(Buf, sizeof Buf, "brush %s at voxel %" PRId64 " %" PRId64 " %" PRId64 " radius %g: %llu voxels changed",
                  kOps[BrushOp_ % 3], V.X, V.Y, V.Z, double(BrushRadius_), static_cast<unsigned long long>(Changed));
    Note(Buf);
    return true;
}

bool Viewer::WorldEditAt(double X, double Y, bool Place)
{
    // As EditAt: the voxel tool places at the free slot and destroys the leaf; the brush adds at
    // the free slot and removes or paints around the leaf.
    const bool Free = Tool_ == Tool::Voxel ? Place : BrushOp_ == SBR_BRUSH_ADD;
    sbr_lvec3 V{};
    if (!WorldPick(X, Y, Free, V)) return Note("nothing under the cursor to edit"), false;
    return Tool_ == Tool::Voxel ? WorldEditVoxel(V, Place) : WorldBrushAt(V);
}

// The script's commands that act differently on a world: camera positions and voxels are world
// voxels (64-bit, with fractions for the camera); settle, fly and save; scene loads are refused.
bool Viewer::RunWorldCommand(const viewer::ScriptCommand& C, bool& Yield)
{
    const std::vector<std::string>& W = C.Words;
    const std::string& Cmd = W[0];
    const std::string Where = Opt_.Script + ":" + std::to_string(C.Line) + ": ";
    auto Coordinates = [&](size_t From, size_t Count, int64_t* Whole, double* Frac) {
        for (size_t I = 0; I < Count; ++I)
            if (!viewer::ParseVoxelCoordinate(W[From + I], Whole[I], Frac[I]))
                return Fail(Where + "'" + W[From + I] + "' is not a number"), false;
        return true;
    };
    if (Cmd == "scene" || Cmd == "depth") return Fail(Where + Cmd + ": not in world mode"), false;
    if (Cmd == "camera")
    {
        int64_t Whole[6];
        double Frac[6];
        if (!Coordinates(1, 6, Whole, Frac)) return false;
        World_.Anchor = {Whole[0], Whole[1], Whole[2]};
        Cam_.Eye = {Frac[0], Frac[1], Frac[2]};
        Cam_.Target = {double(Whole[3] - Whole[0]) + Frac[3], double(Whole[4] - Whole[1]) + Frac[4],
                       double(Whole[5] - Whole[2]) + Frac[5]};
        return true;
    }
    if (Cmd == "settle")
    {
        Rebase();
        const sbr_world_camera Cam = WorldCamera();
        if (SBR_SettleWorld(World_.W, &Cam) != SBR_OK) return Fail(Where + "settle: " + SBR_GetLastError()), false;
        // The GPU copy too: everything resident uploaded before the next frame.
        if (World_.Rd && SBR_UpdateWorldRenderData(World_.Rd, World_.W, SBR_WORLD_GPU_UPLOAD_ALL, &World_.Frame.Gpu) != SBR_OK)
            return Fail(Where + "settle: " + SBR_GetLastError()), false;
        SBR_GetWorldStats(World_.W, &World_.Stats);
        return true;
    }
    if (Cmd == "fly")
    {
        std::vector<double> N;
        if (!ScriptNumbers(C, 1, N)) return false;
        if (!(N[3] >= 1)) return Fail(Where + "fly: FRAMES must be at least 1"), false;
        World_.FlyFrames = uint64_t(N[3]);
        World_.FlyStep = Mul(sbr_dvec3{N[0], N[1], N[2]}, 1.0 / double(World_.FlyFrames));
        WaitFrames_ = World_.FlyFrames;
        Yield = true;
        return true;
    }
    if (Cmd == "save")
    {
        if (SBR_SaveWorld(World_.W) != SBR_OK) return Fail(Where + "save: " + SBR_GetLastError()), false;
        Note("saved the world's edits to " + World_.Store);
        return true;
    }
    // place, destroy, brush: at a pixel or a world voxel; an edit that fails (or a pixel that
    // shows nothing) fails the script.
    Cam_.View(uint32_t(Fbw_), uint32_t(Fbh_), View_);
    const Tool Saved = Tool_;
    Tool_ = Cmd == "brush" ? Tool::Brush : Tool::Voxel;
    bool Done = false;
    if (W[1] == "voxel")
    {
        int64_t Whole[3];
        double Frac[3];
        if (W.size() != 5) Fail(Where + Cmd + " voxel X Y Z");
        else if (!Coordinates(2, 3, Whole, Frac)) {}
        else if (Frac[0] != 0 || Frac[1] != 0 || Frac[2] != 0) Fail(Where + Cmd + ": voxels are whole numbers");
        else
        {
            const sbr_lvec3 V = {Whole[0], Whole[1], Whole[2]};
            Done = Cmd == "brush" ? WorldBrushAt(V) : WorldEditVoxel(V, Cmd == "place");
        }
    }
    else
    {
        std::vector<double> N;
        if (W.size() != 3 || !ScriptNumbers(C, 1, N)) Fail(Where + Cmd + " X Y (a pixel of the window)");
        else if (!(Done = WorldEditAt(N[0] + 0.5, N[1] + 0.5, Cmd == "place"))) Fail(Where + Cmd + ": no edit made");
    }
    Tool_ = Saved;
    return Done;
}

} // namespace viewer
