// Edits: the batch calls for (N, 3) coordinate arrays, brushes, compaction and the edit options.
// Every edit holds the scene alone, with the GIL released.
#include "binding.h"

#include <cmath>

namespace sabre_py {
namespace {

sbr_batch_options BatchOptions(unsigned Threads, bool Skip)
{
    sbr_batch_options O{};
    O.Threads = Threads;
    O.SkipOutOfRange = Skip;
    return O;
}

py::dict BatchResult(const sbr_batch_result& R)
{
    py::dict D;
    D["changed"] = R.VoxelsChanged;
    D["skipped"] = R.EntriesSkipped;
    return D;
}

enum class Batch
{
    Insert,
    Delete,
    Paint
};

py::dict RunBatch(Scene& Sc, Batch Kind, const py::handle& CoordsArg, const py::object& Colour,
                  const py::object& Normal, unsigned Threads, bool Skip, const py::object& Channels = py::none())
{
    auto C = Coords(CoordsArg, "coords");
    const size_t N = size_t(C.shape(0));
    const ChannelArgs Ch(Colour, Normal, N);
    const BatchChannels User(Channels.is_none() ? ChannelTableArg{} : SceneChannelTable(Sc), Channels, N);
    sbr_voxel_values V = Ch.Values();
    User.Into(V);
    const sbr_batch_options O = BatchOptions(Threads, Skip);
    const sbr_ivec3* P = reinterpret_cast<const sbr_ivec3*>(C.data());
    sbr_batch_result R{};
    const sbr_result Res = Writing(Sc, [&](sbr_svo* H) {
        switch (Kind)
        {
        case Batch::Insert: return SBR_InsertVoxels(H, P, N, &V, &O, &R);
        case Batch::Delete: return SBR_DeleteVoxels(H, P, N, &O, &R);
        default: return SBR_PaintVoxels(H, P, N, &V, &O, &R);
        }
    });
    Check(Res);
    return BatchResult(R);
}

uint64_t Brush(Scene& Sc, const std::string& Shape, const std::string& Op, const py::object& Centre,
               const py::object& Radius, const py::object& HalfExtent, const py::object& Colour, const py::object& Normal,
               bool World)
{
    sbr_brush B{};
    if (Shape == "sphere")
    {
        B.Shape = SBR_BRUSH_SPHERE;
        if (Radius.is_none()) throw py::value_error("sabre: a sphere brush needs radius");
        B.Radius = Radius.cast<double>();
        if (!std::isfinite(B.Radius) || !(B.Radius > 0)) throw py::value_error("sabre: radius must be finite and > 0");
    }
    else if (Shape == "box")
    {
        B.Shape = SBR_BRUSH_BOX;
        if (HalfExtent.is_none()) throw py::value_error("sabre: a box brush needs half_extent");
        B.HalfExtent = Vec3Arg(HalfExtent, "half_extent");
    }
    else
        throw py::value_error("sabre: brush shape must be 'sphere' or 'box', not '" + Shape + "'");
    if (Op == "add") B.Op = SBR_BRUSH_ADD;
    else if (Op == "remove") B.Op = SBR_BRUSH_REMOVE;
    else if (Op == "paint") B.Op = SBR_BRUSH_PAINT;
    else throw py::value_error("sabre: brush op must be 'add', 'remove' or 'paint', not '" + Op + "'");
    B.Centre = Vec3Arg(Centre, "centre");
    if (!Colour.is_none()) B.Colour = ColourArg(Colour, "colour");
    if (!Normal.is_none())
    {
        const sbr_dvec3 N = Vec3Arg(Normal, "normal");
        B.Normal = sbrv3{float(N.X), float(N.Y), float(N.Z)};
    }
    B.World = World;
    uint64_t Changed = 0;
    const sbr_result R = Writing(Sc, [&](sbr_svo* H) { return SBR_ApplyBrush(H, &B, &Changed); });
    Check(R);
    return Changed;
}

} // namespace

void BindEdit(py::class_<Scene, ScenePtr>& C)
{
    using namespace py::literals;
    C.def(
        "insert",
        [](Scene& S, const py::handle& Coords, const py::object& Colour, const py::object& Normal, const py::object& Channels,
           unsigned Threads, bool Skip) { return RunBatch(S, Batch::Insert, Coords, Colour, Normal, Threads, Skip, Channels); },
        "coords"_a, "colour"_a = py::none(), "normal"_a = py::none(), py::kw_only(), "channels"_a = py::none(), "threads"_a = 0,
        "skip_out_of_range"_a = false,
        "Insert the voxels of coords ((N, 3) integers; int32 C-contiguous is used in place), or overwrite their "
        "attributes, in one batch call (SBR_InsertVoxels): the result is that of inserting them one by one in "
        "order (the last of repeated coordinates wins). colour: (N, 4) uint8 or (N,) uint32 (default opaque "
        "white); normal: (N, 3) float (default, or a zero row: derived from the neighbours); channels: {name: (N,) or "
        "(N, C) array of a user channel's type} (channels not given take their defaults). All or nothing. "
        "Returns {'changed': voxels changed, 'skipped': entries skipped with skip_out_of_range}.");
    C.def(
        "delete",
        [](Scene& S, const py::handle& Coords, unsigned Threads, bool Skip) {
            return RunBatch(S, Batch::Delete, Coords, py::none(), py::none(), Threads, Skip);
        },
        "coords"_a, py::kw_only(), "threads"_a = 0, "skip_out_of_range"_a = false,
        "Delete the voxels of coords ((N, 3) integers; empty ones are no error) in one batch call "
        "(SBR_DeleteVoxels). Returns {'changed', 'skipped'} as insert().");
    C.def(
        "paint",
        [](Scene& S, const py::handle& Coords, const py::object& Colour, const py::object& Normal, const py::object& Channels,
           unsigned Threads, bool Skip) { return RunBatch(S, Batch::Paint, Coords, Colour, Normal, Threads, Skip, Channels); },
        "coords"_a, "colour"_a = py::none(), "normal"_a = py::none(), py::kw_only(), "channels"_a = py::none(), "threads"_a = 0,
        "skip_out_of_range"_a = false,
        "Rewrite the given attributes of the occupied voxels among coords (SBR_PaintVoxels); empty ones stay "
        "empty; channels as for insert() (the channels not given are kept). Returns {'changed', 'skipped'} as insert().");
    C.def("brush", &Brush, "shape"_a, "op"_a, "centre"_a, py::kw_only(), "radius"_a = py::none(),
          "half_extent"_a = py::none(), "colour"_a = py::none(), "normal"_a = py::none(), "world"_a = false,
          "Apply a brush (SBR_ApplyBrush): shape 'sphere' (radius) or 'box' (half_extent, per axis), op 'add', "
          "'remove' or 'paint'. centre, radius and half_extent are in voxels (voxel (i, j, k) has its centre at "
          "i + 0.5, j + 0.5, k + 0.5), or world units with world=True. colour: RGB(A) 0..255. Returns the voxels "
          "changed.");
    C.def(
        "compact",
        [](Scene& S, const py::object& Progress) {
            Callbacks CB;
            CB.Progress = Progress;
            sbr_compact_options O{};
            O.Progress = &Callbacks::ProgressThunk;
            O.ProgressUserData = &CB;
            const sbr_result R = Writing(S, [&](sbr_svo* H) { return SBR_CompactSceneWithOptions(H, &O); });
            CB.Finish(R);
        },
        py::kw_only(), "progress"_a = py::none(),
        "Re-pack the tree, dropping orphaned storage (SBR_CompactSceneWithOptions). progress(fraction) may return "
        "True to cancel (sabre.Cancelled; the scene is then unchanged). The callback must not use this scene.");
    C.def(
        "set_edit_options",
        [](Scene& S, double CompactWaste, bool KeepNeighbourNormals) {
            sbr_edit_options O{};
            O.CompactWaste = CompactWaste;
            O.KeepNeighbourNormals = KeepNeighbourNormals;
            Check(Writing(S, [&](sbr_svo* H) { return SBR_SetEditOptions(H, &O); }));
        },
        py::kw_only(), "compact_waste"_a = 0.0, "keep_neighbour_normals"_a = false,
        "sbr_edit_options: the automatic compaction threshold (0: 0.5; negative: never) and whether deletes "
        "re-derive the normals they expose.");
}

} // namespace sabre_py
