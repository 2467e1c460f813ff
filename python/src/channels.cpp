// User channels in Python (sabre.h section "Channels"): the {name: array} arguments of a voxel-list
// build, and Scene.values, every channel's value of each listed voxel as numpy arrays.
#include "binding.h"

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

} // namespace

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
