// Readers: scene information, voxels(), query(), raycast(), world and voxel coordinates, and the
// writers of files (save, to_bytes, export_vox), which only read the scene. Readers share the
// scene's lock, so several Python threads may run them on one scene at once.
#include "binding.h"

#include <cmath>
#include <cstring>
#include <limits>

namespace sabre_py {
namespace {

sbr_scene_info Info(const Scene& S)
{
    sbr_scene_info I{};
    Reading(S, [&](const sbr_svo* H) { return SBR_GetSceneInfo(H, &I); });
    return I;
}

py::tuple Tuple3(const sbr_dvec3& V)
{
    return py::make_tuple(V.X, V.Y, V.Z);
}

py::tuple Tuple3(const sbr_ivec3& V)
{
    return py::make_tuple(V.X, V.Y, V.Z);
}

// The (N, 4) uint8 view of packed RGBA8 colours (R in the low byte, as they lie in memory).
py::array ColourView(py::array_t<uint32_t, py::array::c_style>& Packed)
{
    return Packed.attr("view")(py::dtype::of<uint8_t>()).attr("reshape")(-1, 4);
}

py::tuple Voxels(const Scene& S)
{
    size_t Count = 0;
    sbr_scene_info I{};
    {
        py::gil_scoped_release NoGil;
        auto L = S.Read();
        Check(SBR_GetSceneInfo(S.Handle(), &I));
        Check(SBR_GetVoxels(S.Handle(), nullptr, 0, &Count));
    }
    // Arrays allocated here and written by the library in place. The lock is taken again: a writer
    // between the two calls is caught by the count check of SBR_GetVoxels (Capacity).
    auto Coords = NewArray<int32_t>({py::ssize_t(Count), 3});
    py::array_t<uint32_t, py::array::c_style> Col = NewArray<uint32_t>({py::ssize_t(I.HasColour ? Count : 0)});
    auto Nrm = NewArray<float>({py::ssize_t(I.HasNormal ? Count : 0), 3});
    sbr_voxel_list_out Out{};
    Out.Voxels = reinterpret_cast<sbr_ivec3*>(Coords.mutable_data());
    Out.Colours = I.HasColour ? Col.mutable_data() : nullptr;
    Out.Normals = I.HasNormal ? reinterpret_cast<sbrv3*>(Nrm.mutable_data()) : nullptr;
    {
        py::gil_scoped_release NoGil;
        auto L = S.Read();
        size_t Now = 0;
        Check(SBR_GetVoxels(S.Handle(), &Out, Count, &Now));
        if (Now != Count) throw std::runtime_error("sabre: the scene changed during voxels()");
    }
    py::dict Channels;
    if (I.HasColour) Channels["colour"] = ColourView(Col);
    if (I.HasNormal) Channels["normal"] = Nrm;
    return py::make_tuple(Coords, Channels);
}

py::dict Query(const Scene& S, const py::handle& CoordsArg, bool Skip, unsigned Threads)
{
    auto C = Coords(CoordsArg, "coords");
    const size_t N = size_t(C.shape(0));
    auto Occ = NewArray<bool>({py::ssize_t(N)});
    auto Col = NewArray<uint32_t>({py::ssize_t(N)});
    auto Nrm = NewArray<float>({py::ssize_t(N), 3});
    auto Dep = NewArray<uint8_t>({py::ssize_t(N)});
    sbr_voxel_query_arrays Out{};
    Out.Occupied = reinterpret_cast<uint8_t*>(Occ.mutable_data());
    Out.Colours = Col.mutable_data();
    Out.Normals = reinterpret_cast<sbrv3*>(Nrm.mutable_data());
    Out.Depths = Dep.mutable_data();
    // Every user channel, as {name: (N,) or (N, C) array of its type}.
    const ChannelTableArg Table = SceneChannelTable(S);
    QueryChannels User(Table, N);
    User.Into(Out);
    sbr_batch_options O{};
    O.Threads = Threads;
    O.SkipOutOfRange = Skip;
    sbr_batch_result R{};
    Reading(S, [&](const sbr_svo* H) { return SBR_QueryVoxels(H, reinterpret_cast<const sbr_ivec3*>(C.data()), N, &Out, &O, &R); });
    py::dict D;
    D["channels"] = User.Dict(Table);
    D["occupied"] = Occ;
    D["colour"] = ColourView(Col);
    D["normal"] = Nrm;
    D["depth"] = Dep;
    D["skipped"] = R.EntriesSkipped;
    return D;
}

py::dict Raycast(const Scene& S, const py::handle& OriginsArg, const py::handle& DirsArg, double MaxDistance,
                 double Lod)
{
    auto O = Vec3d(OriginsArg, "origins", true);
    auto Dv = Vec3d(DirsArg, "dirs", true);
    const size_t N = size_t(O.shape(0));
    if (size_t(Dv.shape(0)) != N)
        throw py::value_error("sabre: origins and dirs have " + std::to_string(N) + " and " + std::to_string(Dv.shape(0)) +
                              " rows");
    if (!std::isfinite(MaxDistance) || MaxDistance < 0) throw py::value_error("sabre: max_distance must be finite and >= 0");
    if (!std::isfinite(Lod) || Lod < 0) throw py::value_error("sabre: lod must be finite and >= 0");
    {
        const double* P = Dv.data();
        for (size_t I = 0; I < N; ++I)
            if (P[3 * I] == 0 && P[3 * I + 1] == 0 && P[3 * I + 2] == 0)
                throw py::value_error("sabre: dirs entry " + std::to_string(I) + " is zero");
    }
    auto Hit = NewArray<bool>({py::ssize_t(N)});
    auto Dist = NewArray<double>({py::ssize_t(N)});
    auto Vox = NewArray<int32_t>({py::ssize_t(N), 3});
    auto Face = NewArray<int8_t>({py::ssize_t(N), 3});
    auto CellMin = NewArray<int32_t>({py::ssize_t(N), 3});
    auto CellSize = NewArray<int32_t>({py::ssize_t(N)});
    auto Col = NewArray<uint32_t>({py::ssize_t(N)});
    auto Nrm = NewArray<float>({py::ssize_t(N), 3});
    auto Dep = NewArray<uint8_t>({py::ssize_t(N)});
    {
        const double* Op = O.data();
        const double* Dp = Dv.data();
        bool* H = Hit.mutable_data();
        double* Ds = Dist.mutable_data();
        int32_t* V = Vox.mutable_data();
        int8_t* F = Face.mutable_data();
        int32_t* Cm = CellMin.mutable_data();
        int32_t* Cs = CellSize.mutable_data();
        uint32_t* C = Col.mutable_data();
        float* Nm = Nrm.mutable_data();
        uint8_t* Dd = Dep.mutable_data();
        py::gil_scoped_release NoGil;
        auto L = S.Read();
        for (size_t I = 0; I < N; ++I)
        {
            sbr_ray Ray{};
            Ray.Origin = sbr_dvec3{Op[3 * I], Op[3 * I + 1], Op[3 * I + 2]};
            Ray.Dir = sbr_dvec3{Dp[3 * I], Dp[3 * I + 1], Dp[3 * I + 2]};
            Ray.MaxDistance = MaxDistance;
            Ray.LodFactor = Lod;
            sbr_ray_hit Rh{};
            Check(SBR_CastRay(S.Handle(), &Ray, &Rh));
            H[I] = Rh.Hit != 0;
            Ds[I] = Rh.Hit ? Rh.Distance : std::numeric_limits<double>::infinity();
            const int32_t Miss = Rh.Hit ? 0 : -1;
            V[3 * I] = Rh.Hit ? Rh.Voxel.X : Miss;
            V[3 * I + 1] = Rh.Hit ? Rh.Voxel.Y : Miss;
            V[3 * I + 2] = Rh.Hit ? Rh.Voxel.Z : Miss;
            F[3 * I] = int8_t(Rh.FaceNormal.X);
            F[3 * I + 1] = int8_t(Rh.FaceNormal.Y);
            F[3 * I + 2] = int8_t(Rh.FaceNormal.Z);
            Cm[3 * I] = Rh.Hit ? Rh.Cell.Min.X : Miss;
            Cm[3 * I + 1] = Rh.Hit ? Rh.Cell.Min.Y : Miss;
            Cm[3 * I + 2] = Rh.Hit ? Rh.Cell.Min.Z : Miss;
            Cs[I] = Rh.Hit ? Rh.Cell.Size : 0;
            C[I] = Rh.Colour;
            Nm[3 * I] = Rh.Normal.X;
            Nm[3 * I + 1] = Rh.Normal.Y;
            Nm[3 * I + 2] = Rh.Normal.Z;
            Dd[I] = uint8_t(Rh.Hit ? Rh.Depth : 0);
        }
    }
    py::dict D;
    D["hit"] = Hit;
    D["distance"] = Dist;
    D["voxel"] = Vox;
    D["face_normal"] = Face;
    D["cell_min"] = CellMin;
    D["cell_size"] = CellSize;
    D["colour"] = ColourView(Col);
    D["normal"] = Nrm;
    D["depth"] = Dep;
    return D;
}

py::array_t<int32_t> WorldToVoxel(const Scene& S, const py::handle& PosArg)
{
    auto P = Vec3d(PosArg, "positions", true);
    const size_t N = size_t(P.shape(0));
    auto Out = NewArray<int32_t>({py::ssize_t(N), 3});
    {
        const double* Pp = P.data();
        int32_t* O = Out.mutable_data();
        py::gil_scoped_release NoGil;
        auto L = S.Read();
        for (size_t I = 0; I < N; ++I)
        {
            sbr_ivec3 V{};
            const sbr_result R = SBR_WorldToVoxel(S.Handle(), sbr_dvec3{Pp[3 * I], Pp[3 * I + 1], Pp[3 * I + 2]}, &V);
            if (R != SBR_OK)
                throw LibraryError{R, "positions entry " + std::to_string(I) + ": " + SBR_GetLastError()};
            O[3 * I] = V.X;
            O[3 * I + 1] = V.Y;
            O[3 * I + 2] = V.Z;
        }
    }
    return Out;
}

} // namespace

void BindRead(py::class_<Scene, ScenePtr>& C)
{
    using namespace py::literals;
    C.def("__enter__", [](ScenePtr S) { return S; });
    C.def("__exit__", [](Scene& S, py::args) { S.Close(); });
    C.def_property_readonly("depth", [](const Scene& S) { return Info(S).MaxDepth; },
                            "Tree depth: the scene is 2**depth voxels along each axis.");
    C.def_property_readonly("size", [](const Scene& S) { return uint64_t(1) << Info(S).MaxDepth; },
                            "Voxels along each axis (2**depth).");
    C.def_property_readonly("origin", [](const Scene& S) { return Tuple3(Info(S).Origin); },
                            "World position of the corner of voxel (0, 0, 0).");
    C.def_property_readonly("voxel_size", [](const Scene& S) { return Info(S).VoxelSize; },
                            "World size of one voxel: world = origin + voxel * voxel_size.");
    C.def_property_readonly("scale_exponent", [](const Scene& S) { return Info(S).ScaleExponent; });
    C.def_property_readonly("has_colour", [](const Scene& S) { return Info(S).HasColour != 0; });
    C.def_property_readonly("has_normal", [](const Scene& S) { return Info(S).HasNormal != 0; });
    C.def(
        "stats",
        [](const Scene& S) {
            sbr_scene_stats St{};
            Reading(S, [&](const sbr_svo* H) { return SBR_GetSceneStats(H, &St); });
            py::dict D;
            D["nodes"] = St.Nodes;
            D["blocks"] = St.Blocks;
            D["far_ptrs"] = St.FarPtrs;
            D["leaves"] = St.Leaves;
            D["voxels"] = St.Voxels;
            D["geometry_bytes"] = St.GeometryBytes;
            D["attribute_bytes"] = St.AttributeBytes;
            D["total_bytes"] = St.TotalBytes;
            return D;
        },
        "sbr_scene_stats as a dict (nodes, blocks, far_ptrs, leaves, voxels, ..._bytes).");
    C.def(
        "validate",
        [](const Scene& S) {
            Reading(S, [&](const sbr_svo* H) { return SBR_ValidateScene(H); });
        },
        "Check every structural invariant; raises SabreError naming the first problem.");
    C.def(
        "bounds",
        [](const Scene& S) -> py::object {
            sbr_occupied_bounds B{};
            Reading(S, [&](const sbr_svo* H) { return SBR_GetOccupiedBounds(H, &B); });
            if (B.Empty) return py::none();
            return py::make_tuple(Tuple3(B.VoxelMin), Tuple3(B.VoxelMax), Tuple3(B.Min), Tuple3(B.Max));
        },
        "The occupied voxels' tight box: (voxel_min, voxel_max inclusive, world_min, world_max), or None when "
        "empty.");
    C.def("voxels", &Voxels,
          "Every occupied voxel: (coords, channels). coords is (N, 3) int32 (x, y, z), in Morton order; channels "
          "maps 'colour' to (N, 4) uint8 RGBA (linear) and 'normal' to (N, 3) float32, for the channels the scene "
          "has. A coarse leaf gives all its voxels. Scene.empty(...).insert(coords, **channels) rebuilds the same "
          "voxels.");
    C.def("query", &Query, "coords"_a, py::kw_only(), "skip_out_of_range"_a = false, "threads"_a = 0,
          "Look up (N, 3) voxel coordinates (SBR_QueryVoxels): {'occupied': (N,) bool, 'colour': (N, 4) uint8, "
          "'normal': (N, 3) float32, 'depth': (N,) uint8 (depth of the leaf), 'channels': {name: (N,) or (N, C) "
          "array of each user channel's type (zeros for empty voxels)}, 'skipped': int}. The arrays are "
          "written by the library in place.");
    C.def("raycast", &Raycast, "origins"_a, "dirs"_a, py::kw_only(), "max_distance"_a = 0.0, "lod"_a = 0.0,
          "Cast (N, 3) world rays (SBR_CastRay each): {'hit': bool, 'distance': float64 (inf on a miss), 'voxel': "
          "int32 (N, 3) (-1 on a miss), 'face_normal': int8 (N, 3), 'cell_min': int32 (N, 3), 'cell_size': int32, "
          "'colour': (N, 4) uint8, 'normal': (N, 3) float32, 'depth': uint8}. Non-finite or zero rows raise "
          "ValueError.");
    C.def("world_to_voxel", &WorldToVoxel, "positions"_a,
          "The voxels holding (N, 3) world positions, as (N, 3) int32; NaN raises ValueError, a position outside "
          "the scene SabreError.");
    C.def(
        "save",
        [](const Scene& S, const std::string& Path, bool Sync) {
            sbr_save_options O{};
            O.NoSync = !Sync;
            Reading(S, [&](const sbr_svo* H) { return SBR_SaveScene(H, Path.c_str(), &O); });
        },
        "path"_a, py::kw_only(), "sync"_a = true,
        "Write a scene file atomically (the previous file survives any failure); sync=False skips fsync.");
    C.def(
        "to_bytes",
        [](const Scene& S) {
            std::string Buf;
            sbr_result R;
            {
                py::gil_scoped_release NoGil;
                auto L = S.Read();
                size_t Size = 0;
                R = SBR_SaveSceneToMemory(S.Handle(), nullptr, 0, &Size);
                if (R == SBR_OK)
                {
                    Buf.resize(Size);
                    R = SBR_SaveSceneToMemory(S.Handle(), &Buf[0], Size, &Size);
                }
            }
            Check(R);
            return py::bytes(Buf);
        },
        "The scene file's bytes (Scene.from_bytes reads them).");
    C.def(
        "export_vox",
        [](const Scene& S, const std::string& Path) {
            Reading(S, [&](const sbr_svo* H) { return SBR_ExportVoxFile(H, Path.c_str(), nullptr); });
        },
        "path"_a, "Export as MagicaVoxel .vox (depth <= 11).");
}

} // namespace sabre_py
