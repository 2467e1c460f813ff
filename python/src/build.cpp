// Scene constructors: empty scenes, the built-in samplers, Python callables, voxel lists, dense
// numpy volumes, glTF and .vox imports, scene files. The GIL is released while the library builds;
// Python callbacks take it back for each call.
#include "binding.h"

#include <cmath>

namespace sabre_py {
namespace {

// Placement of a new scene in the world (the common keyword arguments of every constructor).
struct Placement
{
    int32_t ScaleExponent = 0;
    sbr_dvec3 Origin{0, 0, 0};
    double VoxelSize = 0;
};

Placement Place(const py::object& Origin, double VoxelSize, int ScaleExponent)
{
    Placement P;
    P.ScaleExponent = ScaleExponent;
    if (!Origin.is_none()) P.Origin = Vec3Arg(Origin, "origin");
    if (!std::isfinite(VoxelSize) || VoxelSize < 0) throw py::value_error("sabre: voxel_size must be finite and >= 0");
    P.VoxelSize = VoxelSize;
    return P;
}

uint32_t Depth(int D)
{
    if (D < 1 || D > SBR_MAX_DEPTH)
        throw py::value_error("sabre: depth must be 1.." + std::to_string(SBR_MAX_DEPTH) + ", not " + std::to_string(D));
    return uint32_t(D);
}

sbrv3 LinearColour(uint32_t Packed)
{
    return sbrv3{float(Packed & 255u) / 255.0f, float(Packed >> 8 & 255u) / 255.0f, float(Packed >> 16 & 255u) / 255.0f};
}

// Runs SBR_CreateScene with the GIL released and wraps the result.
ScenePtr CreateScene(sbr_scene_desc& D, Callbacks& CB)
{
    D.Progress = &Callbacks::ProgressThunk;
    D.ProgressUserData = &CB;
    return Creating(&CB, [&](sbr_svo** Out) { return SBR_CreateScene(&D, Out); });
}

sbr_scene_desc Desc(uint32_t D, const Placement& P, unsigned Threads)
{
    sbr_scene_desc Desc{};
    Desc.MaxDepth = D;
    Desc.ScaleExponent = P.ScaleExponent;
    Desc.Origin = P.Origin;
    Desc.VoxelSize = P.VoxelSize;
    Desc.Threads = Threads;
    return Desc;
}

// A colour argument of the sampler constructors: True (the sampler's own colours), False or None
// (no colour channel), or an RGB(A) of 0..255 (one linear colour).
bool WantColour(const py::object& C, sbrv3& Fixed)
{
    Fixed = sbrv3{0, 0, 0};
    if (C.is_none()) return false;
    if (py::isinstance<py::bool_>(C)) return C.cast<bool>();
    Fixed = LinearColour(ColourArg(C, "colour"));
    // Zero means "the sampler's default" to the library: black is the nearest non-zero colour.
    if (Fixed.X == 0 && Fixed.Y == 0 && Fixed.Z == 0) Fixed.X = 1e-6f;
    return true;
}

// ---- Python callables as samplers ---------------------------------------------------------------
struct PySampler
{
    py::object Shape, Colour, Normal;
    Callbacks* CB;
};

sbr_shape_class ShapeThunk(sbr_box B, const sbr_svo*, const void* U)
{
    auto* P = static_cast<const PySampler*>(U);
    return CallShape(P->Shape, B.Min.X, B.Min.Y, B.Min.Z, B.Size, P->CB);
}

sbrv3 DataThunk(const py::object& Fn, bool IsColour, sbr_box B, Callbacks* CB)
{
    return CallData(Fn, IsColour, B.Min.X, B.Min.Y, B.Min.Z, B.Size, CB);
}

sbrv3 ColourThunk(sbr_box B, const sbr_svo*, const void* U)
{
    auto* P = static_cast<const PySampler*>(U);
    return DataThunk(P->Colour, true, B, P->CB);
}

sbrv3 NormalThunk(sbr_box B, const sbr_svo*, const void* U)
{
    auto* P = static_cast<const PySampler*>(U);
    return DataThunk(P->Normal, false, B, P->CB);
}

// ---- voxel lists ---------------------------------------------------------------------------------
ScenePtr FromCodes(uint32_t D, const Placement& P, std::vector<uint64_t>& Codes, const uint32_t* Colours,
                   const uint32_t* Normals, unsigned Threads, Callbacks& CB, const UserChannelArgs* User = nullptr)
{
    sbr_voxel_list_desc L{};
    L.MaxDepth = D;
    L.ScaleExponent = P.ScaleExponent;
    L.Origin = P.Origin;
    L.VoxelSize = P.VoxelSize;
    L.Threads = Threads;
    L.Codes = Codes.data();
    L.Count = Codes.size();
    L.Colours = Colours;
    L.Normals = Normals;
    L.Progress = &Callbacks::ProgressThunk;
    L.ProgressUserData = &CB;
    if (User && !User->Descs.empty())
    {
        L.Channels = User->Descs.data();
        L.ChannelCount = uint32_t(User->Descs.size());
        L.ChannelValues = User->Values.data();
    }
    return Creating(&CB, [&](sbr_svo** Out) { return SBR_CreateSceneFromVoxels(&L, Out); });
}

ScenePtr FromVoxels(const py::handle& CoordsArg, int DepthArg, const py::object& Colour, const py::object& Normal,
                    unsigned Threads, const py::object& Progress, const py::object& Origin, double VoxelSize,
                    int ScaleExponent, const py::object& Channels, const py::object& Reductions)
{
    const uint32_t D = Depth(DepthArg);
    const Placement P = Place(Origin, VoxelSize, ScaleExponent);
    auto C = Coords(CoordsArg, "coords");
    const size_t N = size_t(C.shape(0));
    const ChannelArgs Ch(Colour, Normal, N);
    const UserChannelArgs User(Channels, Reductions, N);
    std::vector<uint64_t> Codes(N);
    std::vector<uint32_t> Packed(Ch.Normals ? N : 0);
    {
        const int32_t* V = C.data();
        const float* F = Ch.NormalData();
        const int64_t Side = int64_t(1) << D;
        py::gil_scoped_release NoGil;
        for (size_t I = 0; I < N; ++I)
        {
            const int32_t* E = V + 3 * I;
            if (E[0] < 0 || E[1] < 0 || E[2] < 0 || E[0] >= Side || E[1] >= Side || E[2] >= Side)
                throw py::value_error("sabre: coords entry " + std::to_string(I) + " (" + std::to_string(E[0]) + ", " +
                                      std::to_string(E[1]) + ", " + std::to_string(E[2]) + ") is outside the scene [0, " +
                                      std::to_string(Side) + ")");
            Codes[I] = SBR_MortonEncode(sbr_ivec3{E[0], E[1], E[2]});
            if (F) Packed[I] = SBR_PackNormal(sbrv3{F[3 * I], F[3 * I + 1], F[3 * I + 2]});
        }
    }
    Callbacks CB;
    CB.Progress = Progress;
    return FromCodes(D, P, Codes, Ch.ColourData(), Ch.Normals ? Packed.data() : nullptr, Threads, CB, &User);
}

ScenePtr FromDense(const py::handle& VolumeArg, const py::object& DepthArg, const py::object& Colour,
                   const py::object& Normal, unsigned Threads, const py::object& Progress, const py::object& Origin,
                   double VoxelSize, int ScaleExponent)
{
    if (!py::isinstance<py::array>(VolumeArg)) throw py::type_error("sabre: volume must be a numpy array");
    py::array V = py::reinterpret_borrow<py::array>(VolumeArg);
    if (!V.dtype().is(py::dtype::of<bool>()) && !V.dtype().is(py::dtype::of<uint8_t>()))
        throw py::type_error("sabre: volume must be bool or uint8 (nonzero: occupied), not " + std::string(py::str(V.dtype())));
    if (V.ndim() != 3) throw py::value_error("sabre: volume must have 3 dimensions, indexed [x, y, z]");
    const size_t X = size_t(V.shape(0)), Y = size_t(V.shape(1)), Z = size_t(V.shape(2));
    size_t Largest = std::max({X, Y, Z, size_t(1)});
    uint32_t D = 1;
    while ((size_t(1) << D) < Largest && D < SBR_MAX_DEPTH + 1) ++D;
    if (!DepthArg.is_none())
    {
        const uint32_t Want = Depth(DepthArg.cast<int>());
        if ((size_t(1) << Want) < Largest)
            throw py::value_error("sabre: depth " + std::to_string(Want) + " holds " + std::to_string(size_t(1) << Want) +
                                  " voxels a side, the volume has " + std::to_string(Largest));
        D = Want;
    }
    Depth(int(D));
    const Placement P = Place(Origin, VoxelSize, ScaleExponent);
    // A contiguous byte view (a copy only when the array is strided).
    py::array_t<uint8_t, py::array::c_style> B = V.dtype().is(py::dtype::of<bool>())
        ? py::array_t<uint8_t, py::array::c_style | py::array::forcecast>(
              py::array(V).attr("view")(py::dtype::of<uint8_t>()))
        : py::array_t<uint8_t, py::array::c_style | py::array::forcecast>(V);
    std::optional<py::array_t<uint8_t, py::array::c_style>> Col;
    std::optional<py::array_t<float, py::array::c_style>> Nrm;
    if (!Colour.is_none())
    {
        py::array A = py::array::ensure(Colour);
        if (!A || !A.dtype().is(py::dtype::of<uint8_t>()) || A.ndim() != 4 || size_t(A.shape(0)) != X ||
            size_t(A.shape(1)) != Y || size_t(A.shape(2)) != Z || A.shape(3) != 4)
            throw py::value_error("sabre: colour must be a uint8 array of shape (X, Y, Z, 4) matching the volume");
        Col = py::array_t<uint8_t, py::array::c_style | py::array::forcecast>(A);
    }
    if (!Normal.is_none())
    {
        py::array A = py::array::ensure(Normal);
        if (!A || A.dtype().kind() != 'f' || A.ndim() != 4 || size_t(A.shape(0)) != X || size_t(A.shape(1)) != Y ||
            size_t(A.shape(2)) != Z || A.shape(3) != 3)
            throw py::value_error("sabre: normal must be a float array of shape (X, Y, Z, 3) matching the volume");
        Nrm = py::array_t<float, py::array::c_style | py::array::forcecast>(A);
    }
    std::vector<uint64_t> Codes;
    std::vector<uint32_t> Cs, Ns;
    {
        const uint8_t* Occ = B.data();
        const uint8_t* Cp = Col ? Col->data() : nullptr;
        const float* Np = Nrm ? Nrm->data() : nullptr;
        py::gil_scoped_release NoGil;
        for (size_t I = 0; I < X; ++I)
            for (size_t J = 0; J < Y; ++J)
                for (size_t K = 0; K < Z; ++K)
                {
                    const size_t At = (I * Y + J) * Z + K;
                    if (!Occ[At]) continue;
                    Codes.push_back(SBR_MortonEncode(sbr_ivec3{int32_t(I), int32_t(J), int32_t(K)}));
                    if (Cp)
                    {
                        const uint8_t* C = Cp + 4 * At;
                        Cs.push_back(uint32_t(C[0]) | uint32_t(C[1]) << 8 | uint32_t(C[2]) << 16 | uint32_t(C[3]) << 24);
                    }
                    if (Np) Ns.push_back(SBR_PackNormal(sbrv3{Np[3 * At], Np[3 * At + 1], Np[3 * At + 2]}));
                }
    }
    Callbacks CB;
    CB.Progress = Progress;
    return FromCodes(D, P, Codes, Col ? Cs.data() : nullptr, Nrm ? Ns.data() : nullptr, Threads, CB);
}

} // namespace

sbr_shape_class CallShape(const py::object& Fn, int64_t X, int64_t Y, int64_t Z, int64_t Size, Callbacks* CB)
{
    if (CB->Failed.load()) return SBR_SHAPE_EMPTY;
    py::gil_scoped_acquire Gil;
    try
    {
        const int C = Fn(X, Y, Z, Size).cast<int>();
        if (C < 0 || C > 2)
        {
            PyErr_SetString(PyExc_ValueError, "sabre: a shape function must return EMPTY (0), PARTIAL (1) or FULL (2)");
            throw py::error_already_set();
        }
        return sbr_shape_class(C);
    }
    catch (py::error_already_set& E)
    {
        CB->Fail(std::move(E));
    }
    catch (py::cast_error&)
    {
        PyErr_SetString(PyExc_TypeError, "sabre: a shape function must return an int (EMPTY, PARTIAL or FULL)");
        CB->Fail(py::error_already_set());
    }
    return SBR_SHAPE_EMPTY;
}

sbrv3 CallData(const py::object& Fn, bool IsColour, int64_t X, int64_t Y, int64_t Z, int64_t Size, Callbacks* CB)
{
    if (CB->Failed.load()) return sbrv3{0, 0, 0};
    py::gil_scoped_acquire Gil;
    try
    {
        py::object R = Fn(X, Y, Z, Size);
        if (IsColour) return LinearColour(ColourArg(R, "the colour function's result"));
        const sbr_dvec3 V = Vec3Arg(R, "the normal function's result");
        return sbrv3{float(V.X), float(V.Y), float(V.Z)};
    }
    catch (py::error_already_set& E)
    {
        CB->Fail(std::move(E));
    }
    catch (py::builtin_exception& E)
    {
        E.set_error();
        CB->Fail(py::error_already_set());
    }
    return sbrv3{0, 0, 0};
}

void BindBuild(py::module_& M, py::class_<Scene, ScenePtr>& C)
{
    M.attr("EMPTY") = int(SBR_SHAPE_EMPTY);
    M.attr("PARTIAL") = int(SBR_SHAPE_PARTIAL);
    M.attr("FULL") = int(SBR_SHAPE_FULL);
    using namespace py::literals;

    C.def_static(
        "empty",
        [](int DepthArg, bool Colour, bool Normal, const py::object& Origin, double VoxelSize, int ScaleExponent) {
            sbr_empty_scene_desc D{};
            D.MaxDepth = Depth(DepthArg);
            const Placement P = Place(Origin, VoxelSize, ScaleExponent);
            D.ScaleExponent = P.ScaleExponent;
            D.Origin = P.Origin;
            D.VoxelSize = P.VoxelSize;
            D.HasColour = Colour;
            D.HasNormal = Normal;
            sbr_svo* S = nullptr;
            Check(SBR_CreateEmptyScene(&D, &S));
            return Wrap(S);
        },
        "depth"_a, "colour"_a = false, "normal"_a = false, py::kw_only(), "origin"_a = py::none(), "voxel_size"_a = 0.0,
        "scale_exponent"_a = 0,
        "A scene of 2**depth voxels a side holding no voxels, to be filled by edits; colour and normal choose the "
        "attribute channels it stores.");

    C.def_static(
        "sphere",
        [](int DepthArg, const py::object& Centre, const py::object& Radius, bool Shell, double Thickness,
           const py::object& Colour, bool Normals, unsigned Threads, const py::object& Progress, const py::object& Origin,
           double VoxelSize, int ScaleExponent) {
            const uint32_t D = Depth(DepthArg);
            const double Half = std::ldexp(1.0, int(D) - 1);
            sbr_sphere_params Sp{};
            Sp.Centre = Centre.is_none() ? sbr_dvec3{Half, Half, Half} : Vec3Arg(Centre, "centre");
            Sp.Radius = Radius.is_none() ? Half * 0.9 : Radius.cast<double>();
            if (!(Sp.Radius > 0) || !std::isfinite(Sp.Radius)) throw py::value_error("sabre: radius must be finite and > 0");
            Sp.Thickness = Thickness;
            sbr_scene_desc Ds = Desc(D, Place(Origin, VoxelSize, ScaleExponent), Threads);
            Ds.Shape = Shell ? SBR_SphereShellSampler(&Sp) : SBR_SolidSphereSampler(&Sp);
            if (WantColour(Colour, Sp.Colour)) Ds.Colour = SBR_SphereColourSampler(&Sp);
            if (Normals) Ds.Normal = SBR_SphereNormalSampler(&Sp);
            Callbacks CB;
            CB.Progress = Progress;
            return CreateScene(Ds, CB);
        },
        "depth"_a, "centre"_a = py::none(), "radius"_a = py::none(), "shell"_a = false, "thickness"_a = 0.0,
        "colour"_a = true, "normals"_a = true, py::kw_only(), "threads"_a = 0, "progress"_a = py::none(),
        "origin"_a = py::none(), "voxel_size"_a = 0.0, "scale_exponent"_a = 0,
        "A solid sphere (or, with shell=True, a shell) from the built-in sampler. centre and radius are in voxels "
        "(default: the middle of the scene, 0.9 of half its side). colour: True colours by position, an RGB of "
        "0..255 gives one colour, False stores none.");

    C.def_static(
        "box",
        [](int DepthArg, const py::object& Min, const py::object& Max, const py::object& Colour, bool Normals,
           unsigned Threads, const py::object& Progress, const py::object& Origin, double VoxelSize, int ScaleExponent) {
            const uint32_t D = Depth(DepthArg);
            sbr_box_params Bp{};
            const sbr_dvec3 A = Vec3Arg(Min, "min"), B = Vec3Arg(Max, "max");
            Bp.Min = sbr_ivec3{int32_t(A.X), int32_t(A.Y), int32_t(A.Z)};
            Bp.Max = sbr_ivec3{int32_t(B.X), int32_t(B.Y), int32_t(B.Z)};
            sbr_scene_desc Ds = Desc(D, Place(Origin, VoxelSize, ScaleExponent), Threads);
            Ds.Shape = SBR_BoxSampler(&Bp);
            if (WantColour(Colour, Bp.Colour)) Ds.Colour = SBR_BoxColourSampler(&Bp);
            if (Normals) Ds.Normal = SBR_BoxNormalSampler(&Bp);
            Callbacks CB;
            CB.Progress = Progress;
            return CreateScene(Ds, CB);
        },
        "depth"_a, "min"_a, "max"_a, "colour"_a = true, "normals"_a = true, py::kw_only(), "threads"_a = 0,
        "progress"_a = py::none(), "origin"_a = py::none(), "voxel_size"_a = 0.0, "scale_exponent"_a = 0,
        "The voxels [min, max) (integer voxel coordinates) from the built-in box sampler; colour as for sphere() "
        "(True: white).");

    C.def_static(
        "terrain",
        [](int DepthArg, uint32_t Seed, double Base, double Amplitude, double Wavelength, uint32_t Octaves, bool Colour,
           bool Normals, unsigned Threads, const py::object& Progress, const py::object& Origin, double VoxelSize,
           int ScaleExponent) {
            const uint32_t D = Depth(DepthArg);
            sbr_terrain_params Tp{};
            Tp.Seed = Seed;
            Tp.BaseHeight = Base;
            Tp.Amplitude = Amplitude;
            Tp.Wavelength = Wavelength;
            Tp.Octaves = Octaves;
            Tp.SceneSize = 1u << D;
            sbr_scene_desc Ds = Desc(D, Place(Origin, VoxelSize, ScaleExponent), Threads);
            Ds.Shape = SBR_TerrainSampler(&Tp);
            if (Colour) Ds.Colour = SBR_TerrainColourSampler(&Tp);
            if (Normals) Ds.Normal = SBR_TerrainNormalSampler(&Tp);
            Callbacks CB;
            CB.Progress = Progress;
            return CreateScene(Ds, CB);
        },
        "depth"_a, "seed"_a = 0, "base_height"_a = 0.0, "amplitude"_a = 0.0, "wavelength"_a = 0.0, "octaves"_a = 0,
        "colour"_a = true, "normals"_a = true, py::kw_only(), "threads"_a = 0, "progress"_a = py::none(),
        "origin"_a = py::none(), "voxel_size"_a = 0.0, "scale_exponent"_a = 0,
        "A fractal height-field terrain (y up) from the built-in sampler; lengths in voxels, 0 for the defaults.");

    C.def_static(
        "from_function",
        [](int DepthArg, const py::object& Shape, const py::object& Colour, const py::object& Normal, unsigned Threads,
           const py::object& Progress, const py::object& Origin, double VoxelSize, int ScaleExponent) {
            if (!PyCallable_Check(Shape.ptr())) throw py::type_error("sabre: shape must be callable");
            if (!Colour.is_none() && !PyCallable_Check(Colour.ptr())) throw py::type_error("sabre: colour must be callable");
            if (!Normal.is_none() && !PyCallable_Check(Normal.ptr())) throw py::type_error("sabre: normal must be callable");
            Callbacks CB;
            CB.Progress = Progress;
            PySampler Ps{Shape, Colour, Normal, &CB};
            sbr_scene_desc Ds = Desc(Depth(DepthArg), Place(Origin, VoxelSize, ScaleExponent), Threads);
            Ds.Shape = sbr_shape_sampler{&ShapeThunk, nullptr, &Ps};
            if (!Colour.is_none()) Ds.Colour = sbr_data_sampler{&ColourThunk, &Ps};
            if (!Normal.is_none()) Ds.Normal = sbr_data_sampler{&NormalThunk, &Ps};
            return CreateScene(Ds, CB);
        },
        "depth"_a, "shape"_a, "colour"_a = py::none(), "normal"_a = py::none(), py::kw_only(), "threads"_a = 0,
        "progress"_a = py::none(), "origin"_a = py::none(), "voxel_size"_a = 0.0, "scale_exponent"_a = 0,
        "Build by calling Python: shape(x, y, z, size) classifies the box [x, x+size) x [y, y+size) x [z, z+size) "
        "(voxels) as sabre.EMPTY, PARTIAL (subdivide; for size 1: occupied) or FULL; colour(x, y, z, size) returns "
        "RGB 0..255 and normal(x, y, z, size) a vector for a leaf box. The slow path: one Python call per box, "
        "from the library's worker threads, each taking the GIL. An exception in a callable stops the build and "
        "is raised.");

    C.def_static("from_voxels", &FromVoxels, "coords"_a, "depth"_a, "colour"_a = py::none(), "normal"_a = py::none(),
                 py::kw_only(), "threads"_a = 0, "progress"_a = py::none(), "origin"_a = py::none(),
                 "voxel_size"_a = 0.0, "scale_exponent"_a = 0, "channels"_a = py::none(), "reductions"_a = py::none(),
                 "A scene holding exactly the voxels of coords ((N, 3) integers, x, y, z in [0, 2**depth)), with "
                 "optional colour ((N, 4) uint8 RGBA or (N,) uint32 packed, linear) and normal ((N, 3) float). Of "
                 "repeated coordinates the first is kept. channels: user channels {name: (N,) or (N, C) array of "
                 "uint8, uint16, uint32, float16 or float32, C <= 4}; reductions: {name: 'mean' (default), 'mode', "
                 "'min', 'max' or 'any'}, how interior records are computed (Scene.values reads them back).");

    C.def_static("from_dense", &FromDense, "volume"_a, "depth"_a = py::none(), "colour"_a = py::none(),
                 "normal"_a = py::none(), py::kw_only(), "threads"_a = 0, "progress"_a = py::none(),
                 "origin"_a = py::none(), "voxel_size"_a = 0.0, "scale_exponent"_a = 0,
                 "A scene from a dense volume: volume[x, y, z] (bool or uint8, nonzero: occupied) is voxel (x, y, z). "
                 "depth defaults to the least that holds the largest side. colour: (X, Y, Z, 4) uint8, normal: "
                 "(X, Y, Z, 3) float, both optional.");

    C.def_static(
        "import_gltf",
        [](const std::string& Path, int DepthArg, bool Solid, bool Colour, bool Normals, const py::object& Bounds,
           unsigned Threads, uint64_t MaxVoxels, bool AllowOutside, const py::object& Progress, bool Material) {
            sbr_import_options O{};
            O.Flags = (Solid ? uint32_t(SBR_IMPORT_SOLID) : 0u) | (Colour ? 0u : uint32_t(SBR_IMPORT_NO_COLOUR)) |
                      (Normals ? 0u : uint32_t(SBR_IMPORT_NO_NORMAL)) | (Material ? uint32_t(SBR_IMPORT_MATERIAL) : 0u);
            if (!Bounds.is_none())
            {
                py::sequence B = Bounds.cast<py::sequence>();
                if (py::len(B) != 2) throw py::value_error("sabre: bounds must be (min, max), two world positions");
                O.Flags |= SBR_IMPORT_BOUNDS;
                O.BoundsMin = Vec3Arg(B[0], "bounds[0]");
                O.BoundsMax = Vec3Arg(B[1], "bounds[1]");
            }
            O.Threads = Threads;
            O.MaxVoxels = MaxVoxels;
            O.AllowOutsideURIs = AllowOutside;
            Callbacks CB;
            CB.Progress = Progress;
            O.Progress = &Callbacks::ProgressThunk;
            O.ProgressUserData = &CB;
            const uint32_t D = Depth(DepthArg);
            return Creating(&CB, [&](sbr_svo** Out) { return SBR_ImportGLBFile(Path.c_str(), D, &O, Out); });
        },
        "path"_a, "depth"_a, "solid"_a = false, "colour"_a = true, "normals"_a = true, py::kw_only(),
        "bounds"_a = py::none(), "threads"_a = 0, "max_voxels"_a = 0, "allow_outside_uris"_a = false,
        "progress"_a = py::none(), "material"_a = false,
        "Voxelise a glTF 2.0 file (.glb or .gltf) into 2**depth voxels along the mesh's bounding cube; solid=True "
        "fills closed meshes; bounds=(min, max) picks the world box instead; material=True adds a u8 'material' "
        "channel (the glTF material index of the largest area per voxel) and the palette from the materials.");

    C.def_static(
        "import_vox",
        [](const std::string& Path, unsigned Threads, bool Material) {
            sbr_vox_options O{};
            O.Threads = Threads;
            O.Material = Material ? 1u : 0u;
            return Creating(nullptr, [&](sbr_svo** Out) { return SBR_ImportVoxFile(Path.c_str(), &O, Out); });
        },
        "path"_a, py::kw_only(), "threads"_a = 0, "material"_a = false,
        "Import a MagicaVoxel .vox file (z up there: its (x, y, z) becomes (x, z, -y)); material=True adds a u8 "
        "'material' channel (each voxel's colour index) and the palette from the file's.");

    C.def_static(
        "load",
        [](const std::string& Path, bool Full, unsigned Threads) {
            sbr_load_options O{};
            O.FullValidation = Full;
            O.Threads = Threads;
            return Creating(nullptr, [&](sbr_svo** Out) { return SBR_LoadScene(Path.c_str(), &O, Out); });
        },
        "path"_a, py::kw_only(), "full_validation"_a = false, "threads"_a = 0,
        "Read a scene file (docs/FORMAT.md); every check fails with SabreError.");

    C.def_static(
        "from_bytes",
        [](const py::buffer& Data, bool Full, unsigned Threads) {
            py::buffer_info B = Data.request();
            if (B.ndim != 1 || B.itemsize != 1) throw py::type_error("sabre: data must be bytes (a 1-D byte buffer)");
            sbr_load_options O{};
            O.FullValidation = Full;
            O.Threads = Threads;
            return Creating(nullptr, [&](sbr_svo** Out) { return SBR_LoadSceneFromMemory(B.ptr, size_t(B.size), &O, Out); });
        },
        "data"_a, py::kw_only(), "full_validation"_a = false, "threads"_a = 0,
        "A scene from the bytes of a scene file (Scene.to_bytes()).");
}

} // namespace sabre_py
