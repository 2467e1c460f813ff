// The scene's edit state (edit.h): its creation on a scene's first edit, its size and
// destruction, and the public options and statistics it serves.
#include "core/bits.h"
#include "edit/edit.h"

#include <cmath>

namespace sbr {

uint64_t UsedSlots(const sbr_svo& S)
{
    uint64_t N = 0;
    for (const Block* B : S.Blocks) N += B->NextFreeSlot;
    return N;
}

uint64_t WastedSlots(const sbr_svo& S)
{
    uint64_t N = 0;
    for (const Block* B : S.Blocks) N += B->Edit.WasteSlots;
    return N;
}

SBR_COLD EditState& CreateEditState(sbr_svo& S)
{
    S.FullBlocks(); // a sized block takes no runs: every block an edit sees is a full one
    void* P = S.Mem.Allocate(sizeof(EditState), alignof(EditState));
    S.Edit = new (P) EditState(&S.Mem);
    S.Edit->AllocBlock = S.Blocks.empty() ? kNone : uint32_t(S.Blocks.size() - 1);
    S.Edit->Used = UsedSlots(S);
    S.Edit->Waste = WastedSlots(S);
    return *S.Edit;
}

void DestroyEditState(sbr_svo& S) noexcept
{
    if (!S.Edit) return;
    S.Edit->~EditState();
    S.Mem.Release(S.Edit, sizeof(EditState));
    S.Edit = nullptr;
}

size_t EditStateBytes(const sbr_svo& S) noexcept
{
    if (!S.Edit) return 0;
    const EditState& E = *S.Edit;
    return sizeof(EditState) + E.Log.capacity() * sizeof(EditState::LogEntry) + E.Snaps.capacity() * sizeof(EditState::Snap) +
           E.Frees.capacity() * sizeof(EditState::Pending) + E.Changed.capacity() * sizeof(uint32_t) +
           E.RemovedBoxes.capacity() * sizeof(int32_t) +
           E.Cells.Ref.capacity() * sizeof(uint32_t) + E.Groups.Bytes() + E.Values.MemoryBytes() +
           E.StreamSnaps.capacity() * sizeof(EditState::StreamSnap);
}

} // namespace sbr

using namespace sbr;

extern "C" {

SBR_API sbr_result SBR_SetEditOptions(sbr_svo* Scene, const sbr_edit_options* Options)
{
    return Guard("SBR_SetEditOptions", [&]() -> sbr_result {
        if (!Scene || !Options) return Fail(SBR_ERROR_NULL_POINTER, "SBR_SetEditOptions: %s is NULL", !Scene ? "Scene" : "Options");
        if (std::isnan(Options->CompactWaste)) return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_SetEditOptions: CompactWaste is NaN");
        EditState& E = GetEditState(*Scene);
        E.CompactWaste = Options->CompactWaste == 0 ? 0.5 : Options->CompactWaste;
        E.NeighbourNormals = Options->KeepNeighbourNormals == 0;
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_GetEditStats(const sbr_svo* Scene, sbr_edit_stats* Out)
{
    return Guard("SBR_GetEditStats", [&]() -> sbr_result {
        if (!Scene || !Out) return Fail(SBR_ERROR_NULL_POINTER, "SBR_GetEditStats: %s is NULL", !Scene ? "Scene" : "OutStats");
        *Out = sbr_edit_stats{};
        for (const Block* B : Scene->Blocks)
        {
            Out->UsedSlots += B->NextFreeSlot;
            Out->WastedSlots += B->Edit.WasteSlots;
            Out->WastedFarPtrs += B->Edit.WasteFarPtrs;
            Out->WastedRecords += B->Edit.WasteRecords;
        }
        if (Scene->Edit)
        {
            Out->Compactions = Scene->Edit->Compactions;
            Out->ChangedBlocks = Scene->Edit->Changed.size();
        }
        return SBR_OK;
    });
}

} // extern "C"
