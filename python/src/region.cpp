// Regions: copying a box of a scene into a scene of its own (SBR_CopyRegion) and pasting one scene
// into another (SBR_PasteRegion). Both run with the GIL released; a paste holds the source for
// reading and the destination alone.
#include "binding.h"

#include <functional>

namespace sabre_py {
namespace {

ScenePtr CopyRegion(const Scene& S, const py::handle& MinArg, const py::handle& MaxArg)
{
    const sbr_ivec3 Min = IVec3Arg(MinArg, "min"), Max = IVec3Arg(MaxArg, "max");
    sbr_svo* Out = nullptr;
    Reading(S, [&](const sbr_svo* H) { return SBR_CopyRegion(H, Min, Max, &Out); });
    return Wrap(Out);
}

sbr_paste_mode PasteMode(const std::string& Mode)
{
    if (Mode == "replace") return SBR_PASTE_REPLACE;
    if (Mode == "union") return SBR_PASTE_UNION;
    if (Mode == "subtract") return SBR_PASTE_SUBTRACT;
    throw py::value_error("sabre: paste mode must be 'replace', 'union' or 'subtract', not '" + Mode + "'");
}

py::tuple Paste(Scene& Dst, const Scene& Src, const py::handle& OffsetArg, const std::string& ModeArg)
{
    const sbr_ivec3 Offset = IVec3Arg(OffsetArg, "offset");
    const sbr_paste_mode Mode = PasteMode(ModeArg);
    if (&Dst == &Src)
        throw py::value_error("sabre: a scene cannot be pasted into itself (paste a copy_region() of it)");
    sbr_paste_result Out{};
    sbr_result R = SBR_OK;
    {
        py::gil_scoped_release NoGil;
        const auto Run = [&] {
            R = SBR_PasteRegion(Dst.Handle(), Src.Handle(), Offset, Mode, &Out);
            if (R == SBR_OK) Dst.Edited();
        };
        // The two locks in address order, so pastes between the same two scenes in opposite
        // directions on two threads cannot each hold one lock and wait for the other.
        if (std::less<const Scene*>()(&Src, &Dst))
        {
            auto SrcLock = Src.Read();
            auto DstLock = Dst.Write();
            Run();
        }
        else
        {
            auto DstLock = Dst.Write();
            auto SrcLock = Src.Read();
            Run();
        }
    }
    Check(R);
    return py::make_tuple(Out.VoxelsChanged, Out.Clipped != 0);
}

} // namespace

void BindRegion(py::class_<Scene, ScenePtr>& C)
{
    using namespace py::literals;
    C.def("copy_region", &CopyRegion, "min"_a, "max"_a,
          "A new scene holding the voxels [min, max] (inclusive integer voxel coordinates, clipped to this scene) "
          "with their attributes (SBR_CopyRegion): voxel min of this scene (once clipped) is voxel (0, 0, 0) of the "
          "copy, whose depth is the least that holds the box, with this scene's voxel size and channels and its "
          "origin where min lies in this scene's world. The copy remembers the box's extent, the part a "
          "replace-paste overwrites (not kept by save(): a loaded copy pastes as its whole cube). min above max on "
          "an axis, or a box that meets no voxel of the scene, raises SabreError.");
    C.def("paste", &Paste, "source"_a, "offset"_a, "mode"_a = "replace",
          "Paste source (another scene, usually from copy_region()) with its voxel (0, 0, 0) at this scene's voxel "
          "offset (any integers; voxel sizes and origins are not consulted) (SBR_PasteRegion). mode 'replace': "
          "every voxel of the source's extent takes the source's state, empty ones included; 'union': the "
          "source's occupied voxels are inserted with their attributes; 'subtract': they are deleted. What falls "
          "outside this scene is dropped. Channels the source lacks get the defaults (white, normal +Y). All or "
          "nothing. Returns (voxels_changed, clipped), clipped True when part of the source was dropped.");
}

} // namespace sabre_py
