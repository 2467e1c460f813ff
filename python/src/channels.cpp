// User channels in Python (sabre.h section "Channels"): the {name: array} arguments of a voxel-list
// build and of batch edits, the per-channel arrays of queries, single values and channel
// declarations (shared by scenes and worlds), and Scene.values, every channel's value of each
// listed voxel as numpy arrays.
#include "binding.h"

#include <cmath>
#include <cstring>

namespace sabre_py {

namespace {

struct TypeOf
{
    sbr_channel_type Type;
    const char* Dtype;
};
constexpr TypeOf kTypes[] = {{SBR_CHANNEL_U8, "uint8"},
                             {SBR_CHANNEL_U16, "uint16"},
                             {SBR_CHANNEL_U32, "uint32"},
                             {SBR_CHANNEL_F16, "float16"},
                             {SBR_CHANNEL_F32, "float32"}};

sbr_reduction ReductionArg(const std::string& Name, const std::string& Channel)
{
    static const char* const Names[] = {"mean", "mode", "min", "max", "any"};
    for (int R = 0; R < 5; ++R)
        if (Name == Names[R]) return sbr_reduction(R);
    throw py::value_error("sabre: reductions[\"" + Channel + "\"] must be mean, mode, min, max or any, not \"" + Name + "\"");
}

const char* DtypeOf(sbr_channel_type T) { return DtypeOfChannel(T); }

// Scene.values: every channel's value of each voxel of coords, as {name: (N,) or (N, C) array of
// the channel's type}; empty voxels give zeros.
py::dict Values(const Scene& S, const py::handle& CoordsArg)
{
    auto C = Coords(CoordsArg, "coords");
    const size_t N = size_t(C.shape(0));
    sbr_scene_info Info{};
    Reading(S, [&](const sbr_svo* H) { return SBR_GetSceneInfo(H, &Info); });
    std::vector<sbr_channel_info> Ch(Info.ChannelCount);
    std::vector<py::array> Out;
    std::vector<uint8_t*> Dst;
    for (uint32_t K = 0; K < Info.ChannelCount; ++K)
    {
        Reading(S, [&](const sbr_svo* H) { return SBR_GetChannelInfo(H, K, &Ch[K]); });
        std::vector<py::ssize_t> Shape{py::ssize_t(N)};
        if (Ch[K].Components > 1) Shape.push_back(py::ssize_t(Ch[K].Components));
        Out.emplace_back(py::dtype(DtypeOf(Ch[K].Type)), Shape);
        Dst.push_back(static_cast<uint8_t*>(Out.back().mutable_data()));
    }
    const int32_t* V = C.data();
    Reading(S, [&](const sbr_svo* H) {
        std::vector<sbr_value> Row(Info.ChannelCount);
        for (size_t I = 0; I < N; ++I)
        {
            const sbr_result R = SBR_QueryVoxelValues(H, sbr_ivec3{V[3 * I], V[3 * I + 1], V[3 * I + 2]}, nullptr,
                                                      Row.data(), uint32_t(Row.size()));
            if (R != SBR_OK) return R;
            for (uint32_t K = 0; K < Info.ChannelCount; ++K)
                std::memcpy(Dst[K] + I * Ch[K].ValueBytes, &Row[K], Ch[K].ValueBytes);
        }
        return SBR_OK;
    });
    py::dict D;
    for (uint32_t K = 0; K < Info.ChannelCount; ++K) D[py::str(Ch[K].Name)] = Out[K];
    return D;
}

// The channel type of dtype Dt (TypeError naming What for any other).
sbr_channel_type TypeOfDtype(const py::dtype& Dt, const std::string& What)
{
    for (const TypeOf& E : kTypes)
        if (Dt.equal(py::dtype(E.Dtype))) return E.Type;
    throw py::type_error("sabre: " + What + " must be uint8, uint16, uint32, float16 or float32, not " +
                         std::string(py::str(py::object(Dt))));
}

} // namespace

ChannelTableArg SceneChannelTable(const Scene& S)
{
    ChannelTableArg T;
    sbr_scene_info Info{};
    Reading(S, [&](const sbr_svo* H) { return SBR_GetSceneInfo(H, &Info); });
    T.Info.resize(Info.ChannelCount);
    for (uint32_t K = 0; K < Info.ChannelCount; ++K)
        Reading(S, [&](const sbr_svo* H) { return SBR_GetChannelInfo(H, K, &T.Info[K]); });
    T.Find = [&S](const std::string& Name) {
        uint32_t K = 0;
        Reading(S, [&](const sbr_svo* H) { return SBR_FindChannel(H, Name.c_str(), &K); });
        return K;
    };
    return T;
}

BatchChannels::BatchChannels(const ChannelTableArg& T, const py::object& Channels, size_t N)
{
    if (Channels.is_none()) return;
    if (!py::isinstance<py::dict>(Channels)) throw py::type_error("sabre: channels must be a dict {name: array}");
    Ptrs.assign(T.Info.size(), nullptr);
    for (auto Item : Channels.cast<py::dict>())
    {
        const std::string Name = py::str(Item.first);
        const uint32_t K = T.Find(Name);
        const sbr_channel_info& CI = T.Info[K];
        if (CI.Builtin) throw py::value_error("sabre: channels[\"" + Name + "\"] is a built-in: give it as colour= or normal=");
        if (!py::isinstance<py::array>(Item.second)) throw py::type_error("sabre: channels[\"" + Name + "\"] must be a numpy array");
        py::array A = py::reinterpret_borrow<py::array>(Item.second);
        const py::dtype Want(DtypeOfChannel(CI.Type));
        if (!A.dtype().is(Want))
            throw py::type_error("sabre: channels[\"" + Name + "\"] must be " + std::string(DtypeOfChannel(CI.Type)) + ", not " +
                                 std::string(py::str(A.dtype())));
        const bool Shape = CI.Components == 1 ? (A.ndim() == 1 || (A.ndim() == 2 && A.shape(1) == 1))
                                              : A.ndim() == 2 && uint32_t(A.shape(1)) == CI.Components;
        if (!Shape || size_t(A.shape(0)) != N)
            throw py::value_error("sabre: channels[\"" + Name + "\"] must have shape (" + std::to_string(N) +
                                  (CI.Components == 1 ? ",)" : ", " + std::to_string(CI.Components) + ")"));
        Arrays.push_back(py::array::ensure(A, py::array::c_style));
        Ptrs[K] = Arrays.back().data();
    }
}

void BatchChannels::Into(sbr_voxel_values& V) const
{
    if (Ptrs.empty()) return;
    V.Channels = Ptrs.data();
    V.ChannelCount = uint32_t(Ptrs.size());
}

QueryChannels::QueryChannels(const ChannelTableArg& T, size_t N)
{
    Arrays.resize(T.Info.size());
    Ptrs.assign(T.Info.size(), nullptr);
    for (size_t K = 0; K < T.Info.size(); ++K)
    {
        const sbr_channel_info& CI = T.Info[K];
        if (CI.Builtin) continue;
        std::vector<py::ssize_t> Shape{py::ssize_t(N)};
        if (CI.Components > 1) Shape.push_back(py::ssize_t(CI.Components));
        Arrays[K] = py::array(py::dtype(DtypeOfChannel(CI.Type)), Shape);
        Ptrs[K] = Arrays[K].mutable_data();
    }
}

void QueryChannels::Into(sbr_voxel_query_arrays& Q)
{
    Q.Channels = Ptrs.data();
    Q.ChannelCount = uint32_t(Ptrs.size());
}

py::dict QueryChannels::Dict(const ChannelTableArg& T) const
{
    py::dict D;
    for (size_t K = 0; K < T.Info.size(); ++K)
        if (Ptrs[K]) D[py::str(T.Info[K].Name)] = Arrays[K];
    return D;
}

sbr_value ValueArg(sbr_channel_type Type, uint32_t Components, const py::handle& V, const std::string& What)
{
    const bool Seq = py::isinstance<py::sequence>(V) && !py::isinstance<py::str>(V);
    const bool Arr = py::isinstance<py::array>(V) && py::reinterpret_borrow<py::array>(V).ndim() > 0;
    std::vector<py::object> Items;
    if (Seq || Arr)
        for (auto X : py::reinterpret_borrow<py::iterable>(V)) Items.push_back(py::reinterpret_borrow<py::object>(X));
    else Items.push_back(py::reinterpret_borrow<py::object>(V));
    if (Items.size() != Components)
        throw py::value_error("sabre: " + What + " must be " +
                              (Components == 1 ? std::string("one number") : std::to_string(Components) + " numbers") +
                              ", got " + std::to_string(Items.size()));
    sbr_value Out{};
    const bool Float = Type == SBR_CHANNEL_F16 || Type == SBR_CHANNEL_F32;
    for (uint32_t C = 0; C < Components; ++C)
    {
        const py::object& X = Items[C];
        if (py::isinstance<py::bool_>(X) || py::isinstance<py::str>(X))
            throw py::type_error("sabre: " + What + " must be numbers");
        if (Float)
        {
            double D;
            try
            {
                D = py::float_(X).cast<double>();
            }
            catch (py::error_already_set&)
            {
                throw py::type_error("sabre: " + What + " must be numbers");
            }
            if (!std::isfinite(D)) throw py::value_error("sabre: " + What + " must be finite");
            if (Type == SBR_CHANNEL_F16) Out.U16[C] = SBR_HalfFromFloat(float(D));
            else Out.F32[C] = float(D);
            continue;
        }
        const py::object I = py::module_::import("operator").attr("index")(X);
        const long long Max = Type == SBR_CHANNEL_U8 ? 0xFF : Type == SBR_CHANNEL_U16 ? 0xFFFF : 0xFFFFFFFFll;
        long long N;
        try
        {
            N = I.cast<long long>();
        }
        catch (py::cast_error&)
        {
            throw py::value_error("sabre: " + What + " is outside 0.." + std::to_string(Max));
        }
        if (N < 0 || N > Max) throw py::value_error("sabre: " + What + " is outside 0.." + std::to_string(Max));
        if (Type == SBR_CHANNEL_U8) Out.U8[C] = uint8_t(N);
        else if (Type == SBR_CHANNEL_U16) Out.U16[C] = uint16_t(N);
        else Out.U32[C] = uint32_t(N);
    }
    return Out;
}

ChannelDecls::ChannelDecls(const py::object& Channels, const py::object& Reductions, const py::object& Defaults)
{
    if (Channels.is_none()) return;
    if (!py::isinstance<py::dict>(Channels))
        throw py::type_error("sabre: channels must be a dict {name: dtype or (dtype, components)}");
    const py::dict Red = Reductions.is_none() ? py::dict() : Reductions.cast<py::dict>();
    const py::dict Def = Defaults.is_none() ? py::dict() : Defaults.cast<py::dict>();
    for (auto Item : Red)
        if (!Channels.cast<py::dict>().contains(Item.first))
            throw py::value_error("sabre: reductions names \"" + std::string(py::str(Item.first)) + "\", which channels lacks");
    for (auto Item : Def)
        if (!Channels.cast<py::dict>().contains(Item.first))
            throw py::value_error("sabre: defaults names \"" + std::string(py::str(Item.first)) + "\", which channels lacks");
    for (auto Item : Channels.cast<py::dict>())
    {
        Names.push_back(py::str(Item.first));
        const std::string& Name = Names.back();
        py::object Dt = py::reinterpret_borrow<py::object>(Item.second);
        uint32_t Components = 1;
        if (py::isinstance<py::tuple>(Dt))
        {
            const py::tuple T = Dt.cast<py::tuple>();
            if (T.size() != 2) throw py::value_error("sabre: channels[\"" + Name + "\"] must be a dtype or (dtype, components)");
            Dt = T[0];
            Components = T[1].cast<uint32_t>();
            if (Components < 1 || Components > 4)
                throw py::value_error("sabre: channels[\"" + Name + "\"] has " + std::to_string(Components) +
                                      " components; 1..4 are allowed");
        }
        sbr_channel_desc D{};
        D.Type = TypeOfDtype(py::dtype::from_args(Dt), "channels[\"" + Name + "\"]");
        D.Components = Components;
        if (Red.contains(Item.first)) D.Reduction = ReductionArg(py::str(Red[Item.first]), Name);
        if (Def.contains(Item.first)) D.Default = ValueArg(D.Type, Components, Def[Item.first], "defaults[\"" + Name + "\"]");
        Descs.push_back(D);
    }
    for (size_t K = 0; K < Descs.size(); ++K) Descs[K].Name = Names[K].c_str();
}

const char* DtypeOfChannel(sbr_channel_type T)
{
    for (const TypeOf& E : kTypes)
        if (E.Type == T) return E.Dtype;
    return "uint8";
}

UserChannelArgs::UserChannelArgs(const py::object& Channels, const py::object& Reductions, size_t N)
{
    if (Channels.is_none()) return;
    if (!py::isinstance<py::dict>(Channels)) throw py::type_error("sabre: channels must be a dict {name: array}");
    const py::dict Red = Reductions.is_none() ? py::dict() : Reductions.cast<py::dict>();
    for (auto Item : Channels.cast<py::dict>())
    {
        Names.push_back(py::str(Item.first));
        const std::string& Name = Names.back();
        if (!py::isinstance<py::array>(Item.second)) throw py::type_error("sabre: channels[\"" + Name + "\"] must be a numpy array");
        py::array A = py::reinterpret_borrow<py::array>(Item.second);
        sbr_channel_desc D{};
        bool Known = false;
        for (const TypeOf& E : kTypes)
            if (A.dtype().is(py::dtype(E.Dtype))) D.Type = E.Type, Known = true;
        if (!Known)
            throw py::type_error("sabre: channels[\"" + Name + "\"] must be uint8, uint16, uint32, float16 or float32, not " +
                                 std::string(py::str(A.dtype())));
        if ((A.ndim() != 1 && A.ndim() != 2) || size_t(A.shape(0)) != N || (A.ndim() == 2 && (A.shape(1) < 1 || A.shape(1) > 4)))
            throw py::value_error("sabre: channels[\"" + Name + "\"] must have shape (" + std::to_string(N) + ",) or (" +
                                  std::to_string(N) + ", C) with C in 1..4");
        D.Components = A.ndim() == 2 ? uint32_t(A.shape(1)) : 1u;
        if (Red.contains(Item.first)) D.Reduction = ReductionArg(py::str(Red[Item.first]), Name);
        Descs.push_back(D);
        Arrays.push_back(py::array::ensure(A, py::array::c_style | py::array::forcecast));
    }
    for (size_t K = 0; K < Descs.size(); ++K)
    {
        Descs[K].Name = Names[K].c_str();
        Values.push_back(Arrays[K].data());
    }
}

void BindChannels(py::class_<Scene, ScenePtr>& C)
{
    using namespace py::literals;
    C.def("values", &Values, "coords"_a,
          "Every channel's value of each voxel of coords ((N, 3) integers) (SBR_QueryVoxelValues): {name: (N,) or "
          "(N, C) array of the channel's type (uint8, uint16, uint32, float16 or float32)}; the built-ins as "
          "'colour' (N, 4) uint8 and 'normal' (N,) uint32 packed. Empty voxels give zeros.");
}

} // namespace sabre_py
