// Streamed worlds from Python: the calls of sabre.World over the C API's world calls (update and
// settle, saving, statistics, vectorised rays, edits and queries with user channels, the channel
// table and the palette, CPU renders, change events and the resident tiles) and
// sabre.WorldCamera's properties. Every call that may generate tiles, wait for the workers or
// trace many rays runs through World::Run, with the GIL released (world_handle.h).
#include "world_handle.h"

#include <cmath>
#include <cstring>

namespace sabre_py {
namespace {

py::dict Stats(const World& W)
{
    sbr_world_stats S{};
    Check(SBR_GetWorldStats(W.Handle(), &S));
    py::dict D;
    D["resident_bytes"] = S.ResidentBytes;
    D["resident_bytes_max"] = S.ResidentBytesMax;
    D["budget_bytes"] = S.BudgetBytes;
    D["tiles_resident"] = S.TilesResident;
    py::list L;
    for (uint64_t N : S.TilesPerLevel) L.append(N);
    D["tiles_per_level"] = L;
    D["tiles_queued"] = S.TilesQueued;
    D["tiles_building"] = S.TilesBuilding;
    D["tiles_generated"] = S.TilesGenerated;
    D["tiles_loaded"] = S.TilesLoaded;
    D["voxels_generated"] = S.VoxelsGenerated;
    D["tiles_evicted"] = S.TilesEvicted;
    D["dirty_tiles"] = S.DirtyTiles;
    D["store_bytes"] = S.StoreBytes;
    D["store_errors"] = S.StoreErrors;
    D["corrupt_tiles"] = S.CorruptTiles;
    D["build_retries"] = S.BuildRetries;
    D["updates"] = S.Updates;
    D["last_update_ms"] = S.LastUpdateMs;
    D["generate_ms_total"] = S.GenerateMsTotal;
    D["tile_log2"] = S.TileLog2;
    D["coarsest_level"] = S.CoarsestLevel;
    D["full_detail_distance"] = S.FullDetailDistance;
    return D;
}

py::dict CastRays(World& W, const py::handle& OriginsArg, const py::handle& DirsArg, const py::object& OffsetsArg,
                  double MaxDistance, double LodFactor)
{
    auto O = LCoords(OriginsArg, "origins");
    const size_t N = size_t(O.shape(0));
    auto Dv = Vec3d(DirsArg, "directions", true);
    if (size_t(Dv.shape(0)) != N) throw py::value_error("sabre: directions must have as many rows as origins");
    std::optional<py::array_t<double, py::array::c_style>> Off;
    if (!OffsetsArg.is_none())
    {
        Off = Vec3d(OffsetsArg, "offsets", true);
        if (size_t(Off->shape(0)) != N) throw py::value_error("sabre: offsets must have as many rows as origins");
    }
    if (!std::isfinite(MaxDistance) || MaxDistance < 0) throw py::value_error("sabre: max_distance must be finite and >= 0");
    if (!std::isfinite(LodFactor) || LodFactor < 0) throw py::value_error("sabre: lod_factor must be finite and >= 0");
    const py::ssize_t Rows = py::ssize_t(N);
    auto Hit = NewArray<bool>({Rows});
    auto Level = NewArray<uint32_t>({Rows});
    auto Dist = NewArray<double>({Rows});
    auto Tile = NewArray<int64_t>({Rows, 3});
    auto Cell = NewArray<int64_t>({Rows, 3});
    auto CellSize = NewArray<int64_t>({Rows});
    auto Voxel = NewArray<int64_t>({Rows, 3});
    auto Face = NewArray<int32_t>({Rows, 3});
    auto Colour = NewArray<uint32_t>({Rows});
    auto Normal = NewArray<float>({Rows, 3});
    const sbr_lvec3* OP = LPtr(O);
    const double* DP = Dv.data();
    const double* FP = Off ? Off->data() : nullptr;
    bool* HP = Hit.mutable_data();
    uint32_t* LP = Level.mutable_data();
    double* TP = Dist.mutable_data();
    int64_t *TiP = Tile.mutable_data(), *CP = Cell.mutable_data(), *SP = CellSize.mutable_data(), *VP = Voxel.mutable_data();
    int32_t* FcP = Face.mutable_data();
    uint32_t* CoP = Colour.mutable_data();
    float* NP = Normal.mutable_data();
    W.Run([&](sbr_world* H) -> sbr_result {
        for (size_t I = 0; I < N; ++I)
        {
            sbr_world_ray R{};
            R.Origin.Voxel = OP[I];
            if (FP) R.Origin.Offset = sbr_dvec3{FP[3 * I], FP[3 * I + 1], FP[3 * I + 2]};
            R.Dir = sbr_dvec3{DP[3 * I], DP[3 * I + 1], DP[3 * I + 2]};
            R.MaxDistance = MaxDistance;
            R.LodFactor = LodFactor;
            sbr_world_hit X{};
            if (sbr_result E = SBR_WorldCastRay(H, &R, &X)) return E;
            HP[I] = X.Hit != 0;
            LP[I] = X.Level;
            TP[I] = X.Hit ? X.Distance : std::numeric_limits<double>::infinity();
            const sbr_lvec3* V3[3] = {&X.Tile, &X.CellMin, &X.Voxel};
            int64_t* Out3[3] = {TiP, CP, VP};
            for (int K = 0; K < 3; ++K)
            {
                Out3[K][3 * I] = V3[K]->X;
                Out3[K][3 * I + 1] = V3[K]->Y;
                Out3[K][3 * I + 2] = V3[K]->Z;
            }
            SP[I] = X.CellSize;
            FcP[3 * I] = X.FaceNormal.X;
            FcP[3 * I + 1] = X.FaceNormal.Y;
            FcP[3 * I + 2] = X.FaceNormal.Z;
            CoP[I] = X.Colour;
            NP[3 * I] = X.Normal.X;
            NP[3 * I + 1] = X.Normal.Y;
            NP[3 * I + 2] = X.Normal.Z;
        }
        return SBR_OK;
    });
    py::dict D;
    D["hit"] = Hit;
    D["level"] = Level;
    D["distance"] = Dist;
    D["tile"] = Tile;
    D["cell_min"] = Cell;
    D["cell_size"] = CellSize;
    D["voxel"] = Voxel;
    D["face_normal"] = Face;
    D["colour"] = Colour.attr("view")("uint8").attr("reshape")(Rows, 4);
    D["normal"] = Normal;
    return D;
}

py::object Slot(World& W, const py::object& Origin, const py::object& Dir, const py::object& Offset, bool Free)
{
    sbr_world_pos P{};
    P.Voxel = LVec3Arg(Origin, "origin");
    if (!Offset.is_none()) P.Offset = Vec3Arg(Offset, "offset");
    const sbr_dvec3 D = Vec3Arg(Dir, "direction");
    uint32_t Found = 0;
    sbr_lvec3 V{};
    W.Run([&](sbr_world* H) {
        return Free ? SBR_WorldNearestFreeSlot(H, P, D, &Found, &V) : SBR_WorldNearestLeafSlot(H, P, D, &Found, &V);
    });
    if (!Found) return py::none();
    return LTuple(V);
}

enum class Batch
{
    Insert,
    Delete,
    Paint
};

py::dict RunBatch(World& W, Batch Kind, const py::handle& VoxelsArg, const py::object& Colour, const py::object& Normal,
                  bool Skip, const py::object& Channels = py::none())
{
    auto V = LCoords(VoxelsArg, "voxels");
    const size_t N = size_t(V.shape(0));
    const ChannelArgs Ch(Colour, Normal, N);
    const BatchChannels User(W.Table(), Channels, N);
    sbr_voxel_values Val = Ch.Values();
    User.Into(Val);
    sbr_batch_options O{};
    O.SkipOutOfRange = Skip;
    sbr_batch_result R{};
    const sbr_lvec3* P = LPtr(V);
    W.Run([&](sbr_world* H) {
        switch (Kind)
        {
        case Batch::Insert: return SBR_WorldInsertVoxels(H, P, N, &Val, &O, &R);
        case Batch::Delete: return SBR_WorldDeleteVoxels(H, P, N, &O, &R);
        default: return SBR_WorldPaintVoxels(H, P, N, &Val, &O, &R);
        }
    });
    py::dict D;
    D["changed"] = R.VoxelsChanged;
    D["skipped"] = R.EntriesSkipped;
    return D;
}

// {name: value} of user channels as sbr_channel_value entries (ValueArg for each channel's type).
std::vector<sbr_channel_value> ChannelValuesArg(World& W, const py::object& Values)
{
    std::vector<sbr_channel_value> Out;
    if (Values.is_none()) return Out;
    if (!py::isinstance<py::dict>(Values)) throw py::type_error("sabre: values must be a dict {name: value}");
    for (auto Item : Values.cast<py::dict>())
    {
        const std::string Name = py::str(Item.first);
        const uint32_t K = W.Table().Find(Name);
        const sbr_channel_info& CI = W.Table().Info[K];
        if (CI.Builtin) throw py::value_error("sabre: values[\"" + Name + "\"] is a built-in: give it as colour= or normal=");
        sbr_channel_value V{};
        V.Channel = K;
        V.Value = ValueArg(CI.Type, CI.Components, Item.second, "values[\"" + Name + "\"]");
        Out.push_back(V);
    }
    return Out;
}

uint64_t Brush(World& W, const py::object& AnchorArg, const std::string& Shape, const std::string& Op,
               const py::object& Centre, const py::object& Radius, const py::object& HalfExtent, const py::object& Colour,
               const py::object& Normal, bool InWorldUnits, const py::object& Values)
{
    const std::vector<sbr_channel_value> ChannelValues = ChannelValuesArg(W, Values);
    sbr_world_brush B{};
    B.Brush.Values = ChannelValues.empty() ? nullptr : ChannelValues.data();
    B.Brush.ValueCount = uint32_t(ChannelValues.size());
    B.Anchor = LVec3Arg(AnchorArg, "anchor");
    if (Shape == "sphere")
    {
        B.Brush.Shape = SBR_BRUSH_SPHERE;
        if (Radius.is_none()) throw py::value_error("sabre: a sphere brush needs radius");
        B.Brush.Radius = Radius.cast<double>();
        if (!std::isfinite(B.Brush.Radius) || !(B.Brush.Radius > 0))
            throw py::value_error("sabre: radius must be finite and > 0");
    }
    else if (Shape == "box")
    {
        B.Brush.Shape = SBR_BRUSH_BOX;
        if (HalfExtent.is_none()) throw py::value_error("sabre: a box brush needs half_extent");
        B.Brush.HalfExtent = Vec3Arg(HalfExtent, "half_extent");
    }
    else throw py::value_error("sabre: brush shape must be 'sphere' or 'box', not '" + Shape + "'");
    if (Op == "add") B.Brush.Op = SBR_BRUSH_ADD;
    else if (Op == "remove") B.Brush.Op = SBR_BRUSH_REMOVE;
    else if (Op == "paint") B.Brush.Op = SBR_BRUSH_PAINT;
    else throw py::value_error("sabre: brush op must be 'add', 'remove' or 'paint', not '" + Op + "'");
    B.Brush.Centre = Vec3Arg(Centre, "centre");
    if (!Colour.is_none()) B.Brush.Colour = ColourArg(Colour, "colour");
    if (!Normal.is_none())
    {
        const sbr_dvec3 N = Vec3Arg(Normal, "normal");
        B.Brush.Normal = sbrv3{float(N.X), float(N.Y), float(N.Z)};
    }
    B.Brush.World = InWorldUnits;
    uint64_t Changed = 0;
    W.Run([&](sbr_world* H) { return SBR_WorldApplyBrush(H, &B, &Changed); });
    return Changed;
}

py::dict Query(World& W, const py::handle& VoxelsArg, bool Skip)
{
    auto V = LCoords(VoxelsArg, "voxels");
    const py::ssize_t N = V.shape(0);
    auto Occ = NewArray<uint8_t>({N});
    auto Col = NewArray<uint32_t>({N});
    auto Nor = NewArray<float>({N, 3});
    auto Dep = NewArray<uint8_t>({N});
    sbr_voxel_query_arrays Q{};
    Q.Occupied = Occ.mutable_data();
    Q.Colours = Col.mutable_data();
    Q.Normals = reinterpret_cast<sbrv3*>(Nor.mutable_data());
    Q.Depths = Dep.mutable_data();
    QueryChannels User(W.Table(), size_t(N));
    User.Into(Q);
    sbr_batch_options O{};
    O.SkipOutOfRange = Skip;
    const sbr_lvec3* P = LPtr(V);
    W.Run([&](sbr_world* H) { return SBR_WorldQueryVoxels(H, P, size_t(N), &Q, &O, nullptr); });
    py::dict D;
    D["channels"] = User.Dict(W.Table());
    D["occupied"] = Occ.attr("astype")("bool");
    D["colour"] = Col.attr("view")("uint8").attr("reshape")(N, 4);
    D["normal"] = Nor;
    D["depth"] = Dep;
    return D;
}

py::object Render(World& W, const WorldCamera& Cam, const std::string& ShadingName, double LodPixels, bool Shadows,
                  const py::object& LightDir, const py::object& Sky, const py::object& Background, unsigned Threads,
                  bool WantDepth, bool Gpu)
{
    const sbr_render_options O = RenderOptionsArg(ShadingName, LodPixels, Shadows, LightDir, Sky, Background, Threads);
    const py::ssize_t Wd = Cam.C.View.Width, Ht = Cam.C.View.Height;
    auto Rgba = NewArray<uint8_t>({Ht, Wd, 4});
    py::array_t<float, py::array::c_style> Depth;
    if (WantDepth) Depth = NewArray<float>({Ht, Wd});
    uint8_t* P = Rgba.mutable_data();
    float* D = WantDepth ? Depth.mutable_data() : nullptr;
    W.Run([&](sbr_world* H) {
        return Gpu ? SBR_RenderWorldGPU(H, &Cam.C, &O, P, D, nullptr) : SBR_RenderWorldCPU(H, &Cam.C, &O, P, D, nullptr);
    });
    if (WantDepth) return py::make_tuple(Rgba, Depth);
    return std::move(Rgba);
}

py::dict TakeChanges(World& W)
{
    std::vector<sbr_world_change> C;
    W.Run([&](sbr_world* H) -> sbr_result {
        size_t N = 0;
        if (sbr_result R = SBR_TakeWorldChanges(H, nullptr, 0, &N)) return R;
        C.resize(N);
        return SBR_TakeWorldChanges(H, C.data(), N, &N);
    });
    const py::ssize_t N = py::ssize_t(C.size());
    auto Kind = NewArray<uint8_t>({N});
    auto Tile = NewArray<int64_t>({N, 3});
    auto Level = NewArray<uint32_t>({N});
    auto Block = NewArray<uint32_t>({N});
    for (py::ssize_t I = 0; I < N; ++I)
    {
        const sbr_world_change& X = C[size_t(I)];
        Kind.mutable_data()[I] = uint8_t(X.Kind);
        Tile.mutable_data()[3 * I] = X.Tile.X;
        Tile.mutable_data()[3 * I + 1] = X.Tile.Y;
        Tile.mutable_data()[3 * I + 2] = X.Tile.Z;
        Level.mutable_data()[I] = X.Level;
        Block.mutable_data()[I] = X.Block;
    }
    py::dict D;
    D["kind"] = Kind;
    D["tile"] = Tile;
    D["level"] = Level;
    D["block"] = Block;
    return D;
}

py::dict Tiles(World& W)
{
    std::vector<sbr_world_tile> T;
    W.Run([&](sbr_world* H) -> sbr_result {
        size_t N = 0;
        if (sbr_result R = SBR_GetWorldTiles(H, nullptr, 0, &N)) return R;
        T.resize(N);
        return SBR_GetWorldTiles(H, T.data(), N, &N);
    });
    const py::ssize_t N = py::ssize_t(T.size());
    auto Tile = NewArray<int64_t>({N, 3});
    auto Level = NewArray<uint32_t>({N});
    auto Dirty = NewArray<bool>({N});
    for (py::ssize_t I = 0; I < N; ++I)
    {
        const sbr_world_tile& X = T[size_t(I)];
        Tile.mutable_data()[3 * I] = X.Tile.X;
        Tile.mutable_data()[3 * I + 1] = X.Tile.Y;
        Tile.mutable_data()[3 * I + 2] = X.Tile.Z;
        Level.mutable_data()[I] = X.Level;
        Dirty.mutable_data()[I] = X.Dirty != 0;
    }
    py::dict D;
    D["tile"] = Tile;
    D["level"] = Level;
    D["dirty"] = Dirty;
    return D;
}

// A copy of a resident tile's scene at its finest resident level (None when it is not resident).
py::object TileScene(World& W, const py::object& TileArg)
{
    const sbr_lvec3 Want = LVec3Arg(TileArg, "tile");
    sbr_svo* Copy = nullptr;
    uint32_t Level = 0;
    W.Run([&](sbr_world* H) -> sbr_result {
        size_t N = 0;
        if (sbr_result R = SBR_GetWorldTiles(H, nullptr, 0, &N)) return R;
        std::vector<sbr_world_tile> T(N);
        if (sbr_result R = SBR_GetWorldTiles(H, T.data(), N, &N)) return R;
        for (const sbr_world_tile& X : T)
            if (X.Tile.X == Want.X && X.Tile.Y == Want.Y && X.Tile.Z == Want.Z)
            {
                sbr_scene_info I{};
                if (sbr_result R = SBR_GetSceneInfo(X.Scene, &I)) return R;
                const int32_t M = int32_t((uint32_t(1) << I.MaxDepth) - 1);
                Level = X.Level;
                return SBR_CopyRegion(X.Scene, sbr_ivec3{0, 0, 0}, sbr_ivec3{M, M, M}, &Copy);
            }
        return SBR_OK;
    });
    if (!Copy) return py::none();
    return py::make_tuple(Wrap(Copy), Level);
}

// The world's channel table as a list of dicts (name, dtype, components, reduction, builtin).
py::list Channels(World& W)
{
    static const char* const Reductions[] = {"mean", "mode", "min", "max", "any"};
    py::list L;
    for (const sbr_channel_info& CI : W.Table().Info)
    {
        py::dict D;
        D["name"] = std::string(CI.Name);
        D["dtype"] = DtypeOfChannel(CI.Type);
        D["components"] = CI.Components;
        D["reduction"] = uint32_t(CI.Reduction) < 5 ? Reductions[CI.Reduction] : "mean";
        D["builtin"] = CI.Builtin != 0;
        L.append(D);
    }
    return L;
}

std::vector<sbr_palette_entry> ReadPalette(World& W, uint32_t First, uint32_t Count)
{
    std::vector<sbr_palette_entry> E(Count);
    W.Run([&](sbr_world* H) { return SBR_GetWorldPalette(H, First, Count, E.data()); });
    return E;
}

void SetPalette(World& W, const py::handle& Value, uint32_t First, bool Whole)
{
    const std::vector<sbr_palette_entry> E =
        PaletteArg(Value, First, Whole, [&](uint32_t F, uint32_t N) { return ReadPalette(W, F, N); });
    W.Run([&](sbr_world* H) { return SBR_SetWorldPalette(H, First, uint32_t(E.size()), E.data()); });
}

} // namespace

void BindWorld(py::module_& M)
{
    using namespace py::literals;
    py::class_<WorldCamera> Cam(M, "WorldCamera",
                                "A camera for a World: the eye as a 64-bit voxel (three Python ints) plus an offset in "
                                "[0, 1) voxels, a view direction, the up vector, the vertical field of view in "
                                "radians (0: 60 degrees) and the image size. Row 0 of its images is at the top.");
    Cam.def(py::init(&MakeCamera), "eye"_a, "direction"_a, "up"_a = py::make_tuple(0, 1, 0), "fov_y"_a = 0.0,
            "width"_a = 640, "height"_a = 360, "eye_offset"_a = py::none());
    Cam.def_property_readonly("eye", [](const WorldCamera& K) { return LTuple(K.C.Eye.Voxel); });
    Cam.def_property_readonly("eye_offset", [](const WorldCamera& K) {
        return py::make_tuple(K.C.Eye.Offset.X, K.C.Eye.Offset.Y, K.C.Eye.Offset.Z);
    });
    Cam.def_property_readonly("forward", [](const WorldCamera& K) {
        return py::make_tuple(K.C.View.Forward.X, K.C.View.Forward.Y, K.C.View.Forward.Z);
    });
    Cam.def_property_readonly("right", [](const WorldCamera& K) {
        return py::make_tuple(K.C.View.Right.X, K.C.View.Right.Y, K.C.View.Right.Z);
    });
    Cam.def_property_readonly("up", [](const WorldCamera& K) {
        return py::make_tuple(K.C.View.Up.X, K.C.View.Up.Y, K.C.View.Up.Z);
    });
    Cam.def_property_readonly("fov_y", [](const WorldCamera& K) { return K.C.View.FovY; });
    Cam.def_property_readonly("width", [](const WorldCamera& K) { return K.C.View.Width; });
    Cam.def_property_readonly("height", [](const WorldCamera& K) { return K.C.View.Height; });

    py::class_<World, WorldPtr> C(
        M, "World",
        "An unbounded world of tiles generated on demand and streamed within a memory budget (SBR_CreateWorld). "
        "Coordinates are 64-bit world voxels: (N, 3) int64 arrays (other integer arrays are converted), single "
        "voxels as three Python ints. The world's calls run one at a time (a lock per world) with the GIL released.");
    C.def(py::init(&CreateWorld), "generator"_a = "w8_terrain", py::kw_only(), "colour"_a = py::none(),
          "normal"_a = py::none(), "name"_a = "", "parameters"_a = "", "terrain"_a = py::dict(), "tile_log2"_a = 0,
          "voxel_size"_a = 0.0, "min_tile_y"_a = 0, "tile_layers"_a = 0, "workers"_a = 0, "budget_bytes"_a = 0,
          "view_distance"_a = 0.0, "full_detail_distance"_a = 0.0, "lod_pixels"_a = 0.0, "coarsest_level"_a = 0,
          "camera"_a = py::none(), "update_budget_ms"_a = 0.0, "store"_a = py::none(), "create_store"_a = false,
          "channels"_a = py::none(), "reductions"_a = py::none(), "defaults"_a = py::none(), "values"_a = py::none(),
          "Create a world and build the coarsest ring of tiles around camera (a WorldCamera; None: at the origin, "
          "looking along +z) before returning. generator: 'w8_terrain' (SBR_W8TerrainGenerator), 'terrain' "
          "(SBR_TerrainWorldGenerator; terrain={'seed', 'base_height', 'amplitude', 'wavelength', 'octaves', "
          "'scene_size'}) or a Python shape function shape(x, y, z, size) -> EMPTY, PARTIAL or FULL for the box "
          "[x, x+size) x [y, y+size) x [z, z+size) of world voxels (Python ints), with optional colour(x, y, z, "
          "size) -> RGB 0..255 and normal(x, y, z, size) -> a vector, and name/parameters for a store's manifest. "
          "The Python functions are called from the world's worker threads (and the calling thread), several "
          "tiles at once, each call taking the GIL (so they run one at a time and slowly: small tiles and view "
          "distances); the first exception one raises is raised by the next call on the world, after which the "
          "world raises RuntimeError until closed. Zero for the other arguments means the C API's defaults "
          "(sbr_world_desc). store: a folder (tiles loaded from and edits written to it; create_store=True "
          "creates it). channels: the world's user channels, {name: dtype or (dtype, components)} of uint8, "
          "uint16, uint32, float16 or float32 and 1..4 components, with reductions {name: 'mean' | 'mode' | 'min' | "
          "'max' | 'any'} (default mean) and defaults {name: value} (default 0), as Scene.from_voxels takes them; "
          "values {name: function(x, y, z, size) -> a number, or a sequence of the channel's components} samples a "
          "channel over a box of world voxels (with a Python shape function; called as it is), the channels "
          "without one holding their defaults.");
    C.def("close", &World::Close, "Write edited tiles to the store, stop the workers and free the world; later "
                                  "calls raise ValueError.");
    C.def_property_readonly("closed", &World::Closed);
    C.def("__enter__", [](WorldPtr W) { return W; });
    C.def("__exit__", [](World& W, py::args) { W.Close(); });
    C.def(
        "update",
        [](World& W, const WorldCamera& K) { W.Run([&](sbr_world* H) { return SBR_UpdateWorld(H, &K.C); }); },
        "camera"_a, "One frame's residency work for camera (SBR_UpdateWorld): never waits for generation.");
    C.def(
        "settle",
        [](World& W, const WorldCamera& K) { W.Run([&](sbr_world* H) { return SBR_SettleWorld(H, &K.C); }); },
        "camera"_a, "Update, then wait until every tile camera asks for is resident at the level it wants "
                    "(SBR_SettleWorld).");
    C.def(
        "save", [](World& W) { W.Run([](sbr_world* H) { return SBR_SaveWorld(H); }); },
        "Write every edited tile to the store now (SBR_SaveWorld).");
    C.def("stats", &Stats, "The world's statistics (SBR_GetWorldStats) as a dict; any thread, any time.");
    C.def("take_errors", &World::TakeErrors,
          "The failures reported through the world's error callback since the last take (failed store writes, "
          "corrupt stored tiles, failed builds): a list of {'code', 'name', 'message', 'tile'}.");
    C.def("cast_rays", &CastRays, "origins"_a, "directions"_a, py::kw_only(), "offsets"_a = py::none(),
          "max_distance"_a = 0.0, "lod_factor"_a = 0.0,
          "Cast rays (SBR_WorldCastRay) from origins ((N, 3) integer voxels) plus offsets ((N, 3) float, voxels; "
          "None: zero) along directions ((N, 3) float). max_distance: world units (0: the view distance). "
          "Returns a dict of arrays: hit (bool), level, distance (inf on a miss), tile, cell_min, cell_size, "
          "voxel (the finest voxel at the entry point), face_normal, colour ((N, 4) uint8 RGBA), normal.");
    for (const bool Free : {false, true})
        C.def(
            Free ? "nearest_free_slot" : "nearest_leaf_slot",
            [Free](World& W, const py::object& O, const py::object& D, const py::object& Off) {
                return Slot(W, O, D, Off, Free);
            },
            "origin"_a, "direction"_a, "offset"_a = py::none(),
            Free ? "The empty voxel a place would fill (SBR_WorldNearestFreeSlot): (x, y, z), or None."
                 : "The voxel a destroy would remove (SBR_WorldNearestLeafSlot): (x, y, z), or None.");
    C.def(
        "insert",
        [](World& W, const py::handle& V, const py::object& Colour, const py::object& Normal, bool Skip,
           const py::object& Channels) { return RunBatch(W, Batch::Insert, V, Colour, Normal, Skip, Channels); },
        "voxels"_a, "colour"_a = py::none(), "normal"_a = py::none(), py::kw_only(), "skip_out_of_range"_a = false,
        "channels"_a = py::none(),
        "Insert voxels ((N, 3) integer world voxels) with optional colour ((N, 4) uint8 or (N,) uint32), "
        "normal ((N, 3) float) and user channels ({name: (N,) or (N, C) array of the channel's dtype}; the "
        "channels not given take their defaults) (SBR_WorldInsertVoxels), all or nothing across tiles. Returns "
        "{'changed', 'skipped'}.");
    C.def(
        "delete",
        [](World& W, const py::handle& V, bool Skip) { return RunBatch(W, Batch::Delete, V, py::none(), py::none(), Skip); },
        "voxels"_a, py::kw_only(), "skip_out_of_range"_a = false,
        "Delete voxels (SBR_WorldDeleteVoxels); returns {'changed', 'skipped'}.");
    C.def(
        "paint",
        [](World& W, const py::handle& V, const py::object& Colour, const py::object& Normal, bool Skip,
           const py::object& Channels) { return RunBatch(W, Batch::Paint, V, Colour, Normal, Skip, Channels); },
        "voxels"_a, "colour"_a = py::none(), "normal"_a = py::none(), py::kw_only(), "skip_out_of_range"_a = false,
        "channels"_a = py::none(),
        "Rewrite the given attributes and user channels (as insert(); the channels not given are kept) of the "
        "occupied voxels among voxels (SBR_WorldPaintVoxels).");
    C.def(
        "insert_voxel",
        [](World& W, const py::object& V, const py::object& Colour, const py::object& Normal) {
            const sbr_lvec3 P = LVec3Arg(V, "voxel");
            sbr_voxel_attr A{};
            if (!Colour.is_none()) A.Colour = ColourArg(Colour, "colour");
            if (!Normal.is_none())
            {
                const sbr_dvec3 N = Vec3Arg(Normal, "normal");
                A.Normal = sbrv3{float(N.X), float(N.Y), float(N.Z)};
            }
            W.Run([&](sbr_world* H) { return SBR_WorldInsertVoxel(H, P, &A); });
        },
        "voxel"_a, "colour"_a = py::none(), "normal"_a = py::none(), "Insert one voxel (SBR_WorldInsertVoxel).");
    C.def(
        "delete_voxel",
        [](World& W, const py::object& V) {
            const sbr_lvec3 P = LVec3Arg(V, "voxel");
            W.Run([&](sbr_world* H) { return SBR_WorldDeleteVoxel(H, P); });
        },
        "voxel"_a, "Delete one voxel (SBR_WorldDeleteVoxel).");
    C.def("brush", &Brush, "anchor"_a, "shape"_a, "op"_a, "centre"_a, py::kw_only(), "radius"_a = py::none(),
          "half_extent"_a = py::none(), "colour"_a = py::none(), "normal"_a = py::none(), "world"_a = false,
          "values"_a = py::none(),
          "Apply a brush (SBR_WorldApplyBrush) whose centre is in voxels relative to the corner of world voxel "
          "anchor (three ints): shape 'sphere' (radius) or 'box' (half_extent), op 'add', 'remove' or 'paint', "
          "values {name: value} of user channels for add and paint. All or nothing across the tiles it touches. "
          "Returns the voxels changed.");
    C.def("query", &Query, "voxels"_a, py::kw_only(), "skip_out_of_range"_a = false,
          "Full-resolution queries (SBR_WorldQueryVoxels; tiles are brought to full resolution): a dict of "
          "occupied (bool), colour ((N, 4) uint8 RGBA, linear), normal ((N, 3) float32), depth (uint8, of the "
          "tile's scene) and channels ({name: (N,) or (N, C) array of each user channel's dtype}, zeros for empty "
          "voxels).");
    C.def("channels", &Channels,
          "The world's channel table (SBR_GetWorldChannels): a list of {'name', 'dtype', 'components', "
          "'reduction', 'builtin'}, the built-ins first.");
    C.def_property(
        "palette", [](World& W) { return PaletteArray(ReadPalette(W, 0, SBR_PALETTE_SIZE).data()); },
        [](World& W, const py::handle& V) { SetPalette(W, V, 0, true); },
        "The world's material palette (SBR_GetWorldPalette / SBR_SetWorldPalette), as Scene.palette: a (256,) "
        "structured array (a copy); assigning takes it or a real (256, 9) array. A store keeps it (save(), "
        "close()).");
    C.def(
        "set_palette", [](World& W, const py::handle& V, uint32_t First) { SetPalette(W, V, First, false); }, "entries"_a,
        "first"_a = 0, "Set palette entries first .. first + N - 1, as Scene.set_palette.");
    C.def("render", &Render, "camera"_a, py::kw_only(), "shading"_a = "full", "lod_pixels"_a = 0.0, "shadows"_a = false,
          "light_dir"_a = py::none(), "sky"_a = py::none(), "background"_a = py::none(), "threads"_a = 0,
          "depth"_a = false, "gpu"_a = false,
          "Render the resident world at the camera's image size, on the CPU (SBR_RenderWorldCPU) or with gpu=True "
          "on the GPU (SBR_RenderWorldGPU: every resident tile uploaded to a temporary headless context; the same "
          "image): an (height, width, 4) uint8 RGBA array, or (rgba, depth) with depth=True (float32 world "
          "distances, inf for sky). Options as Scene.render().");
    C.def("take_changes", &TakeChanges,
          "The change events since the last take (SBR_TakeWorldChanges), oldest first: a dict of arrays kind "
          "(0 added, 1 removed, 2 edited), tile ((N, 3) int64), level and block (0xFFFFFFFF: none or the root).");
    C.def("tiles", &Tiles, "The resident tiles (SBR_GetWorldTiles): a dict of arrays tile, level, dirty.");
    C.def("tile_scene", &TileScene, "tile"_a,
          "A copy of a resident tile's scene at its finest resident level, and that level: (Scene, level), or "
          "None when the tile is not resident. Voxel (0, 0, 0) of the scene is the tile's corner; one scene voxel "
          "is 2**level world voxels.");

    M.def("w8_terrain_height", [](int64_t X, int64_t Z) { return SBR_W8TerrainHeight(X, Z); }, "x"_a, "z"_a,
          "h(x, z) of the 'w8_terrain' generator (SBR_W8TerrainHeight).");
    M.def(
        "_close_worlds",
        []() { CloseOpenWorlds(); },
        "Close every open world (sabre registers it with atexit).");
}

} // namespace sabre_py
