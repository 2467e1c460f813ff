// sabre.World's handle (world_handle.h): the camera and coordinate arguments, the per-world lock,
// the set of open worlds, a Python generator's callables and first error, and creation from the
// constructor's arguments.
#include "world_handle.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <set>
#include <utility>

namespace sabre_py {

// ---- cameras and coordinates -------------------------------------------------------------------
sbr_lvec3 LVec3Arg(const py::handle& V, const char* Name)
{
    int64_t C[3];
    if (!IntTripleArg(V, Name, C))
        throw py::value_error(std::string("sabre: ") + Name + " is beyond 64-bit voxel coordinates");
    return sbr_lvec3{C[0], C[1], C[2]};
}

py::tuple LTuple(const sbr_lvec3& V)
{
    return py::make_tuple(V.X, V.Y, V.Z);
}

WorldCamera MakeCamera(const py::object& Eye, const py::object& Direction, const py::object& Up, double FovY, int W,
                       int H, const py::object& Offset)
{
    if (W < 1 || H < 1 || W > 16384 || H > 16384) throw py::value_error("sabre: width and height must be 1..16384");
    if (!std::isfinite(FovY) || FovY < 0 || FovY >= 3.14159) throw py::value_error("sabre: fov_y must be in [0, pi)");
    WorldCamera K;
    K.C.Eye.Voxel = LVec3Arg(Eye, "eye");
    K.C.Eye.Offset = Offset.is_none() ? sbr_dvec3{0, 0, 0} : Vec3Arg(Offset, "eye_offset");
    K.C.View.Width = uint32_t(W);
    K.C.View.Height = uint32_t(H);
    K.C.View.FovY = FovY;
    Check(SBR_LookAt(&K.C.View, sbr_dvec3{0, 0, 0}, Vec3Arg(Direction, "direction"), Vec3Arg(Up, "up")));
    return K;
}

py::array_t<int64_t, py::array::c_style> LCoords(const py::handle& H, const char* Name)
{
    py::array A = py::isinstance<py::array>(H) ? py::reinterpret_borrow<py::array>(H) : py::array(py::array::ensure(H));
    if (!A) throw py::type_error(std::string("sabre: ") + Name + " must be a numpy array");
    const char K = A.dtype().kind();
    if (K != 'i' && K != 'u')
        throw py::type_error(std::string("sabre: ") + Name + " must be an integer array (int64 is used in place), not " +
                             std::string(py::str(A.dtype())));
    if (A.ndim() != 2 || A.shape(1) != 3)
        throw py::value_error(std::string("sabre: ") + Name + " must have shape (N, 3) (x, y, z world voxels)");
    if (A.dtype().is(py::dtype::of<int64_t>()) && (A.flags() & py::array::c_style))
        return py::reinterpret_borrow<py::array_t<int64_t, py::array::c_style>>(A);
    if (K == 'u' && A.itemsize() == 8)
    {
        py::array_t<uint64_t, py::array::c_style | py::array::forcecast> U(A);
        for (py::ssize_t I = 0; I < U.size(); ++I)
            if (U.data()[I] > uint64_t(INT64_MAX))
                throw py::value_error(std::string("sabre: ") + Name + " entry " + std::to_string(I / 3) +
                                      " is beyond 64-bit voxel coordinates");
    }
    return py::array_t<int64_t, py::array::c_style | py::array::forcecast>(A);
}

const sbr_lvec3* LPtr(const py::array_t<int64_t, py::array::c_style>& A)
{
    static_assert(sizeof(sbr_lvec3) == 3 * sizeof(int64_t), "sbr_lvec3 is three int64");
    return reinterpret_cast<const sbr_lvec3*>(A.data());
}

// ---- the world --------------------------------------------------------------------------------
namespace {

sbr_shape_class PyShape(sbr_world_box B, const void* U)
{
    auto* G = static_cast<PyGenerator*>(const_cast<void*>(U));
    return CallShape(G->Shape, B.Min.X, B.Min.Y, B.Min.Z, B.Size, &G->CB);
}

sbrv3 PyColour(sbr_world_box B, const void* U)
{
    auto* G = static_cast<PyGenerator*>(const_cast<void*>(U));
    return CallData(G->Colour, true, B.Min.X, B.Min.Y, B.Min.Z, B.Size, &G->CB);
}

sbrv3 PyNormal(sbr_world_box B, const void* U)
{
    auto* G = static_cast<PyGenerator*>(const_cast<void*>(U));
    return CallData(G->Normal, false, B.Min.X, B.Min.Y, B.Min.Z, B.Size, &G->CB);
}

// User channel K's Python value function as the world's sbr_world_value_fn: one C function per
// channel index, since a world's value samplers get only the generator's user data.
void CallValue(PyGenerator& G, size_t K, sbr_world_box B, sbr_value* Out)
{
    if (G.CB.Failed.load() || K >= G.Values.size()) return;
    py::gil_scoped_acquire Gil;
    try
    {
        const py::object R = G.Values[K](B.Min.X, B.Min.Y, B.Min.Z, B.Size);
        *Out = ValueArg(G.Types[K], G.Components[K], R, "the result of values[\"" + G.Names[K] + "\"]");
    }
    catch (py::error_already_set& E)
    {
        G.CB.Fail(std::move(E));
    }
    catch (py::builtin_exception& E)
    {
        E.set_error();
        G.CB.Fail(py::error_already_set());
    }
}

template <size_t K>
void PyValue(sbr_world_box B, const void* U, sbr_value* Out)
{
    CallValue(*static_cast<PyGenerator*>(const_cast<void*>(U)), K, B, Out);
}

template <size_t... K>
constexpr std::array<sbr_world_value_fn, sizeof...(K)> ValueFns(std::index_sequence<K...>)
{
    return {{&PyValue<K>...}};
}
constexpr std::array<sbr_world_value_fn, SBR_MAX_CHANNELS> kPyValues = ValueFns(std::make_index_sequence<SBR_MAX_CHANNELS>());

// The worlds not yet closed, closed by sabre's atexit hook before the interpreter goes (their
// workers may need the GIL while they stop).
std::mutex gWorldsMutex;
std::set<World*> gWorlds;

} // namespace

World::~World()
{
    {
        std::lock_guard<std::mutex> G(gWorldsMutex);
        gWorlds.erase(this);
    }
    if (W_)
    {
        py::gil_scoped_release NoGil;
        SBR_DestroyWorld(W_);
        W_ = nullptr;
    }
}

void World::Create(sbr_world_desc D, const std::string& Store, bool CreateStore)
{
    D.StoreFolder = Store.empty() ? nullptr : Store.c_str();
    D.CreateStore = CreateStore;
    D.ErrorFn = &World::ErrorThunk;
    D.ErrorUserData = this;
    sbr_result R;
    {
        py::gil_scoped_release NoGil;
        R = SBR_CreateWorld(&D, &W_);
    }
    RaiseGenerator();
    Check(R);
    {
        std::lock_guard<std::mutex> G(gWorldsMutex);
        gWorlds.insert(this);
    }
    uint32_t N = 0;
    Check(SBR_GetWorldChannels(W_, nullptr, 0, &N));
    Table_.Info.resize(N);
    Check(SBR_GetWorldChannels(W_, Table_.Info.data(), N, &N));
    Table_.Find = [this](const std::string& Name) {
        uint32_t K = 0;
        Run([&](sbr_world* H) { return SBR_FindWorldChannel(H, Name.c_str(), &K); });
        return K;
    };
}

void World::Close()
{
    {
        std::lock_guard<std::mutex> G(gWorldsMutex);
        gWorlds.erase(this);
    }
    {
        py::gil_scoped_release NoGil;
        std::lock_guard<std::mutex> L(Lock_);
        SBR_DestroyWorld(W_);
        W_ = nullptr;
    }
    RaiseGenerator();
}

void World::CloseQuietly()
{
    {
        py::gil_scoped_release NoGil;
        std::lock_guard<std::mutex> L(Lock_);
        SBR_DestroyWorld(W_);
        W_ = nullptr;
    }
    if (Gen_) Gen_->CB.Error.reset();
}

py::list World::TakeErrors()
{
    std::vector<WorldError> E;
    {
        std::lock_guard<std::mutex> G(ErrorsLock_);
        E.swap(Errors_);
    }
    py::list L;
    for (const WorldError& X : E)
    {
        py::dict D;
        D["code"] = int(X.Code);
        D["name"] = SBR_ResultString(X.Code);
        D["message"] = X.Message;
        D["tile"] = LTuple(X.Tile);
        L.append(D);
    }
    return L;
}

void World::ErrorThunk(sbr_result Result, const char* Message, sbr_lvec3 Tile, void* U)
{
    auto* Self = static_cast<World*>(U);
    std::lock_guard<std::mutex> G(Self->ErrorsLock_);
    Self->Errors_.push_back(WorldError{Result, Message ? Message : "", Tile});
}

void World::RaiseGenerator()
{
    if (!Gen_ || !Gen_->CB.Failed.load()) return;
    std::optional<py::error_already_set> E;
    {
        std::lock_guard<std::mutex> G(Gen_->CB.ErrorMutex);
        E.swap(Gen_->CB.Error);
    }
    if (E) throw *E;
    throw std::runtime_error("sabre: the world's generator raised an exception earlier; its tiles are not "
                             "trustworthy (close the world)");
}

void CloseOpenWorlds()
{
    std::vector<World*> Open;
    {
        std::lock_guard<std::mutex> G(gWorldsMutex);
        Open.assign(gWorlds.begin(), gWorlds.end());
        gWorlds.clear();
    }
    for (World* W : Open) W->CloseQuietly();
}


WorldPtr CreateWorld(const py::object& Generator, const py::object& Colour, const py::object& Normal,
                     const std::string& Name, const std::string& Parameters, const py::dict& Terrain, uint32_t TileLog2,
                     double VoxelSize, int64_t MinTileY, uint32_t TileLayers, uint32_t Workers, uint64_t Budget,
                     double ViewDistance, double FullDetail, double LodPixels, uint32_t Coarsest,
                     const py::object& Camera, double UpdateBudgetMs, const py::object& Store, bool CreateStore,
                     const py::object& Channels, const py::object& Reductions, const py::object& Defaults,
                     const py::object& Values)
{
    auto W = std::make_shared<World>();
    sbr_world_desc D{};
    const ChannelDecls Decls(Channels, Reductions, Defaults);
    std::vector<sbr_world_value_fn> ValueFnsOf(Decls.Descs.size(), nullptr);
    if (!Values.is_none())
    {
        if (!py::isinstance<py::dict>(Values)) throw py::type_error("sabre: values must be a dict {name: function}");
        if (py::isinstance<py::str>(Generator))
            throw py::value_error("sabre: values go with a Python shape function (a built-in generator's channels hold "
                                  "their defaults)");
        for (auto Item : Values.cast<py::dict>())
        {
            const std::string Name = py::str(Item.first);
            if (!PyCallable_Check(Item.second.ptr())) throw py::type_error("sabre: values[\"" + Name + "\"] must be callable");
            if (std::find(Decls.Names.begin(), Decls.Names.end(), Name) == Decls.Names.end())
                throw py::value_error("sabre: values names \"" + Name + "\", which channels lacks");
        }
    }
    if (py::isinstance<py::str>(Generator))
    {
        const std::string G = Generator.cast<std::string>();
        if (!Colour.is_none() || !Normal.is_none())
            throw py::value_error("sabre: colour and normal functions go with a Python shape function, not '" + G + "'");
        if (G == "w8_terrain") D.Generator = SBR_W8TerrainGenerator();
        else if (G == "terrain")
        {
            sbr_terrain_params& T = W->Terrain_;
            for (auto KV : Terrain)
            {
                const std::string K = py::str(KV.first);
                if (K == "seed") T.Seed = KV.second.cast<uint32_t>();
                else if (K == "base_height") T.BaseHeight = KV.second.cast<double>();
                else if (K == "amplitude") T.Amplitude = KV.second.cast<double>();
                else if (K == "wavelength") T.Wavelength = KV.second.cast<double>();
                else if (K == "octaves") T.Octaves = KV.second.cast<uint32_t>();
                else if (K == "scene_size") T.SceneSize = KV.second.cast<uint32_t>();
                else throw py::value_error("sabre: unknown terrain parameter '" + K + "'");
            }
            D.Generator = SBR_TerrainWorldGenerator(&T);
        }
        else throw py::value_error("sabre: generator must be 'w8_terrain', 'terrain' or a shape function, not '" + G + "'");
        if (!Name.empty() || !Parameters.empty())
            throw py::value_error("sabre: name and parameters go with a Python shape function");
    }
    else
    {
        if (!PyCallable_Check(Generator.ptr())) throw py::type_error("sabre: generator must be a name or callable");
        if (!Colour.is_none() && !PyCallable_Check(Colour.ptr())) throw py::type_error("sabre: colour must be callable");
        if (!Normal.is_none() && !PyCallable_Check(Normal.ptr())) throw py::type_error("sabre: normal must be callable");
        W->Gen_ = std::make_unique<PyGenerator>();
        W->Gen_->Shape = Generator;
        W->Gen_->Colour = Colour;
        W->Gen_->Normal = Normal;
        D.Generator.Shape = &PyShape;
        if (!Colour.is_none()) D.Generator.Colour = &PyColour;
        if (!Normal.is_none()) D.Generator.Normal = &PyNormal;
        const py::dict Fns = Values.is_none() ? py::dict() : Values.cast<py::dict>();
        for (size_t K = 0; K < Decls.Descs.size(); ++K)
        {
            const py::str Key(Decls.Names[K]);
            W->Gen_->Values.push_back(Fns.contains(Key) ? py::object(Fns[Key]) : py::object(py::none()));
            W->Gen_->Names.push_back(Decls.Names[K]);
            W->Gen_->Types.push_back(Decls.Descs[K].Type);
            W->Gen_->Components.push_back(Decls.Descs[K].Components ? Decls.Descs[K].Components : 1u);
            if (Fns.contains(Key) && K < kPyValues.size()) ValueFnsOf[K] = kPyValues[K];
        }
        if (!Fns.empty()) D.Generator.Values = ValueFnsOf.data();
        D.Generator.UserData = W->Gen_.get();
        D.Generator.Name = Name.c_str();
        D.Generator.Parameters = Parameters.c_str();
    }
    if (!Terrain.empty() && !(py::isinstance<py::str>(Generator) && Generator.cast<std::string>() == "terrain"))
        throw py::value_error("sabre: terrain parameters go with generator='terrain'");
    D.TileLog2 = TileLog2;
    D.VoxelSize = VoxelSize;
    D.MinTileY = MinTileY;
    D.TileLayers = TileLayers;
    D.Workers = Workers;
    D.BudgetBytes = Budget;
    D.ViewDistance = ViewDistance;
    D.Lod.FullDetailDistance = FullDetail;
    D.Lod.LodPixels = LodPixels;
    D.Lod.CoarsestLevel = Coarsest;
    if (!Camera.is_none()) D.Camera = Camera.cast<const WorldCamera&>().C;
    else
    {
        D.Camera.View.Width = 640;
        D.Camera.View.Height = 360;
        Check(SBR_LookAt(&D.Camera.View, sbr_dvec3{0, 0, 0}, sbr_dvec3{0, 0, 1}, sbr_dvec3{0, 1, 0}));
    }
    D.UpdateBudgetMs = UpdateBudgetMs;
    D.Channels = Decls.Descs.empty() ? nullptr : Decls.Descs.data();
    D.ChannelCount = uint32_t(Decls.Descs.size());
    const std::string StorePath = Store.is_none() ? std::string() : std::string(py::str(Store));
    W->Create(D, StorePath, CreateStore);
    return W;
}

} // namespace sabre_py
