// The viewer's edits with undo and redo: single voxels (SBR_InsertVoxel / SBR_DeleteVoxel),
// brushes (SBR_ApplyBrush) and pastes of a copied box (SBR_PasteRegion). Before each edit the box
// of every voxel it can change (grown by one voxel: removes re-derive the normals of the
// neighbours they expose) is copied with SBR_CopyRegion, its corners rounded out to multiples of
// kAlign so that the copy and the paste that undoes the edit line up with the scene's octants
// (whole subtrees are copied and compared, not voxels); undo pastes that copy back (replace),
// which restores the box exactly. A step costs the copy's memory (SBR_GetSceneStats of it).
// Public API only.
#pragma once

#include <sabre/sabre.h>

#include <cstdint>
#include <deque>
#include <memory>
#include <string>

namespace viewer {

struct SceneDeleter
{
    void operator()(sbr_svo* S) const { SBR_DestroyScene(S); }
};
using RegionPtr = std::unique_ptr<sbr_svo, SceneDeleter>; // a scene made by SBR_CopyRegion

struct EditBox
{
    sbr_ivec3 Min{0, 0, 0}, Max{0, 0, 0}; // voxels [Min, Max)
};

// One edit's record: the box before the edit (undo) or before its undo (redo).
struct UndoRecord
{
    std::string What;
    EditBox Box;        // clipped to the scene; the copy's voxel (0,0,0) is Box.Min
    RegionPtr Region;
    uint64_t Bytes = 0; // the copy's memory
};

class EditHistory
{
public:
    // Most records kept, the largest brush (edits stay cheap to undo), and the alignment of the
    // copied boxes.
    static constexpr size_t kMaxRecords = 64;
    static constexpr int32_t kMaxBrushRadius = 32;
    static constexpr int32_t kAlign = 16;

    void Clear()
    {
        Records_.clear();
        Redo_.clear();
    }
    size_t Size() const { return Records_.size(); }
    size_t RedoSize() const { return Redo_.size(); }
    const std::deque<UndoRecord>& Records() const { return Records_; }
    const std::deque<UndoRecord>& RedoRecords() const { return Redo_; }
    uint64_t Bytes() const; // memory the undo and redo records hold

    // Each edit: records, then edits (a new edit drops what could be redone). On failure nothing
    // is recorded; Error is set.
    // Insert: with Count > 0, SBR_InsertVoxelValues of the Count values (else the colour alone).
    sbr_result Insert(sbr_svo* Scene, sbr_ivec3 Voxel, uint32_t Colour, const sbr_channel_value* Values, uint32_t Count,
                      std::string& Error);
    sbr_result Delete(sbr_svo* Scene, sbr_ivec3 Voxel, std::string& Error);
    // Brush in voxel units (Brush.World must be 0); radius/half extents at most kMaxBrushRadius.
    sbr_result Brush(sbr_svo* Scene, const sbr_brush& Brush, uint64_t* OutChanged, std::string& Error);
    // Pastes Region (a copy, SBR_CopyRegion) with its voxel (0,0,0) at voxel At; Size: its
    // extent (the box it replaces), at most kMaxPaste voxels on a side.
    static constexpr int32_t kMaxPaste = 256;
    sbr_result Paste(sbr_svo* Scene, const sbr_svo* Region, sbr_ivec3 Size, sbr_ivec3 At, sbr_paste_mode Mode,
                     sbr_paste_result* OutResult, std::string& Error);
    // Undo the last edit / redo the last undo (false when there is none; Error set on failure,
    // the scene then unchanged).
    bool Undo(sbr_svo* Scene, std::string& Error);
    bool Redo(sbr_svo* Scene, std::string& Error);

private:
    bool Record(const sbr_svo* Scene, EditBox Box, const std::string& What, UndoRecord& Out, std::string& Error);
    void Push(UndoRecord&& R);
    // Pastes R back and moves it, replaced by the copy of what it overwrote, from From to To.
    bool Restore(sbr_svo* Scene, std::deque<UndoRecord>& From, std::deque<UndoRecord>& To, std::string& Error);

    std::deque<UndoRecord> Records_, Redo_;
};

} // namespace viewer
