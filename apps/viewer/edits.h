// The viewer's edits with undo: single voxels (SBR_InsertVoxel / SBR_DeleteVoxel) and brushes
// (SBR_ApplyBrush). Before each edit the state of every voxel it can change is recorded (its box
// grown by one voxel: deletes re-derive the normals of the neighbours they expose), and undo
// restores exactly that state. Public API only.
#pragma once

#include <sabre/sabre.h>

#include <cstdint>
#include <deque>
#include <string>
#include <vector>

namespace viewer {

struct EditBox
{
    sbr_ivec3 Min{0, 0, 0}, Max{0, 0, 0}; // voxels [Min, Max)
};

// One edit's record: the occupied voxels of its box before the edit (all others were empty).
struct UndoRecord
{
    std::string What;
    EditBox Box;
    std::vector<sbr_ivec3> Voxels;
    std::vector<sbr_voxel_info> Infos;
};

class EditHistory
{
public:
    // Most records kept, and the largest box recorded (brushes are limited so undo stays cheap).
    static constexpr size_t kMaxRecords = 64;
    static constexpr int32_t kMaxBrushRadius = 32;

    void Clear() { Records_.clear(); }
    size_t Size() const { return Records_.size(); }
    const std::deque<UndoRecord>& Records() const { return Records_; }

    // Each edit: records, then edits. On failure nothing is recorded; Error is set.
    sbr_result Insert(sbr_svo* Scene, sbr_ivec3 Voxel, uint32_t Colour, std::string& Error);
    sbr_result Delete(sbr_svo* Scene, sbr_ivec3 Voxel, std::string& Error);
    // Brush in voxel units (Brush.World must be 0); radius/half extents at most kMaxBrushRadius.
    sbr_result Brush(sbr_svo* Scene, const sbr_brush& Brush, uint64_t* OutChanged, std::string& Error);
    // Undo the last edit (false when there is none; Error set on failure).
    bool Undo(sbr_svo* Scene, std::string& Error);

private:
    bool Record(const sbr_svo* Scene, EditBox Box, const std::string& What, UndoRecord& Out, std::string& Error);
    void Push(UndoRecord&& R);

    std::deque<UndoRecord> Records_;
};

} // namespace viewer
