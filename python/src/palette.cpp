// The material palette (SBR_GetPalette / SBR_SetPalette) as numpy arrays: a structured array of
// sbr_palette_entry records (the C layout, 36 bytes a record), or a float (N, 9) array of albedo
// RGB, roughness, metalness and emission RGB; the conversions World.palette shares.
#include "binding.h"

#include <cstring>
#include <string>
#include <vector>

namespace sabre_py {
namespace {

// The structured dtype of sbr_palette_entry, field for field.
py::dtype EntryDtype()
{
    static_assert(sizeof(sbr_palette_entry) == 36, "sbr_palette_entry is 9 packed 4-byte fields");
    py::list Fields;
    Fields.append(py::make_tuple("albedo", "<f4", py::make_tuple(3)));
    Fields.append(py::make_tuple("roughness", "<f4"));
    Fields.append(py::make_tuple("metalness", "<f4"));
    Fields.append(py::make_tuple("emission", "<f4", py::make_tuple(3)));
    Fields.append(py::make_tuple("user", "<u4"));
    return py::dtype::from_args(Fields);
}

std::vector<sbr_palette_entry> Read(const Scene& S, uint32_t First, uint32_t Count)
{
    std::vector<sbr_palette_entry> E(Count);
    Reading(S, [&](const sbr_svo* H) { return SBR_GetPalette(H, First, Count, E.data()); });
    return E;
}

py::array GetPalette(const Scene& S) { return PaletteArray(Read(S, 0, SBR_PALETTE_SIZE).data()); }

void SetPalette(Scene& S, const py::handle& Value, uint32_t First, bool Whole)
{
    const std::vector<sbr_palette_entry> E =
        PaletteArg(Value, First, Whole, [&](uint32_t F, uint32_t N) { return Read(S, F, N); });
    Check(Writing(S, [&](sbr_svo* H) { return SBR_SetPalette(H, First, uint32_t(E.size()), E.data()); }));
}

} // namespace

py::array PaletteArray(const sbr_palette_entry* Entries)
{
    py::array Out(EntryDtype(), std::vector<py::ssize_t>{SBR_PALETTE_SIZE});
    std::memcpy(Out.mutable_data(), Entries, SBR_PALETTE_SIZE * sizeof(sbr_palette_entry));
    return Out;
}

std::vector<sbr_palette_entry> PaletteArg(const py::handle& Value, uint32_t First, bool Whole,
                                          const std::function<std::vector<sbr_palette_entry>(uint32_t, uint32_t)>& Current)
{
    const py::array A = py::array::ensure(Value);
    if (!A) throw py::type_error("palette: expected a numpy array");
    std::vector<sbr_palette_entry> E;
    const py::dtype Want = EntryDtype();
    if (A.dtype().kind() == 'V')
    {
        if (!A.dtype().equal(Want))
            throw py::type_error("palette: a structured array must have the dtype of Scene.palette (albedo, roughness, "
                                 "metalness, emission, user)");
        if (A.ndim() != 1) throw py::value_error("palette: a structured array must be one-dimensional");
        const py::array C = py::array::ensure(A, py::array::c_style);
        E.resize(size_t(C.shape(0)));
        std::memcpy(E.data(), C.data(), E.size() * sizeof(sbr_palette_entry));
    }
    else
    {
        if (A.dtype().kind() != 'f' && A.dtype().kind() != 'i' && A.dtype().kind() != 'u')
            throw py::type_error("palette: expected the structured dtype of Scene.palette or a real (N, 9) array");
        if (A.ndim() != 2 || A.shape(1) != 9)
            throw py::value_error("palette: a real array must have shape (N, 9): albedo RGB, roughness, metalness, "
                                  "emission RGB");
        const auto F = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(A);
        const size_t N = size_t(F.shape(0));
        E.assign(N, sbr_palette_entry{});
        if (First + N <= SBR_PALETTE_SIZE) E = Current(First, uint32_t(N)); // the user words kept (else refused below)
        for (size_t I = 0; I < N; ++I)
        {
            const float* R = F.data() + 9 * I;
            E[I].Albedo = sbrv3{R[0], R[1], R[2]};
            E[I].Roughness = R[3];
            E[I].Metalness = R[4];
            E[I].Emission = sbrv3{R[5], R[6], R[7]};
        }
    }
    if (Whole && E.size() != SBR_PALETTE_SIZE)
        throw py::value_error("palette: expected " + std::to_string(SBR_PALETTE_SIZE) + " entries, got " +
                              std::to_string(E.size()) + " (set_palette(entries, first) sets part of it)");
    if (E.size() > SBR_PALETTE_SIZE)
        throw py::value_error("palette: " + std::to_string(E.size()) + " entries do not fit the palette's " +
                              std::to_string(SBR_PALETTE_SIZE));
    return E;
}

void BindPalette(py::class_<Scene, ScenePtr>& C)
{
    using namespace py::literals;
    C.def_property(
        "palette", &GetPalette, [](Scene& S, const py::handle& V) { SetPalette(S, V, 0, true); },
        "The material palette: a (256,) numpy structured array with the fields albedo (3,) float32 (linear RGB "
        "0..1), roughness, metalness (float32 0..1), emission (3,) float32 (linear RGB >= 0) and user (uint32); "
        "palette['albedo'] is then a (256, 3) array. Getting returns a copy: change it and assign it back. "
        "Assigning takes that structured array or a real (256, 9) array (albedo RGB, roughness, metalness, "
        "emission RGB), which keeps the user words. Full and albedo shading of a scene with a 'material' channel "
        "take their base colour from palette[material]; entries out of range raise SabreError naming the field.");
    C.def(
        "set_palette", [](Scene& S, const py::handle& V, uint32_t First) { SetPalette(S, V, First, false); }, "entries"_a,
        "first"_a = 0,
        "Set palette entries first .. first + N - 1 from N entries, in either form Scene.palette takes.");
}

} // namespace sabre_py
