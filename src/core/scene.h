// Internal definition of a scene: blocks of 32-bit nodes, far pointer tables and attributes.
// Only the C++ standard library is used here.
#pragma once

#include "sabre/sabre.h"
#include "core/block_edit.h"
#include "core/memory.h"
#include "core/node.h"
#include "core/svo_layout.h"

#include <cstddef>
#include <cstdint>

namespace sbr {

// A fixed-size block of nodes. Blocks refer to each other by index only.
struct Block
{
    uint32_t NextFreeSlot = 0;          // stack pointer of the node slots
    bool InArena = false;               // memory owned by one of the scene's arenas
    uint32_t Entries[kEntriesPerBlock]; // the nodes
    Vec<FarPtr> FarPtrs;                // grows as needed
    Vec<uint32_t> AttrBase;             // per used slot: first attribute record (if attributes)
    Vec<uint8_t> AttrRecords;           // AttrStride bytes per record (if attributes)
    Vec<float> Weight;                  // per used slot once edited (attributes only): voxels below
    BlockEdit Edit;
    explicit Block(Memory* M) : FarPtrs(HookAllocator<FarPtr>(M)), AttrBase(HookAllocator<uint32_t>(M)),
                                AttrRecords(HookAllocator<uint8_t>(M)), Weight(HookAllocator<float>(M)) {}
};

// Hooks the edit module (src/edit) defines: the core calls them without seeing the edit state.
struct EditState; // src/edit: undo log, change list, options (created by the first edit)
void DestroyEditState(sbr_svo& S) noexcept;
bool ValidateEdits(const sbr_svo& S, char* Problem, size_t ProblemSize);
size_t EditStateBytes(const sbr_svo& S) noexcept;

} // namespace sbr

// The scene (opaque to users).
struct sbr_svo
{
    sbr::Memory Mem;
    uint32_t MaxDepth = 0;
    int32_t ScaleExponent = 0;
    sbr_dvec3 Origin{0, 0, 0};
    double VoxelSize = 1.0;
    bool HasColour = false;
    bool HasNormal = false;
    uint32_t AttrStride = 0;    // bytes per attribute record (0: no attributes)
    uint32_t ColourOffset = 0;  // byte offset of the colour channel in a record
    uint32_t NormalOffset = 0;  // byte offset of the normal channel in a record
    sbr::NodeRef Root{0, 0};
    uint32_t RootAttr[2] = {0, 0}; // colour and normal of the whole scene (LOD at the root)
    // The voxels [0, Extent) a region made by SBR_CopyRegion holds (the part a replace-paste of it
    // overwrites); 0 on every axis: the whole cube. Edits and compaction keep it; files do not.
    uint32_t Extent[3] = {0, 0, 0};
    sbr::Vec<sbr::Block*> Blocks;
    struct Arena
    {
        void* Ptr;
        size_t Bytes;
    };
    sbr::Vec<Arena> Arenas; // blocks allocated together (a bulk build), freed with the scene
    sbr::EditState* Edit = nullptr; // dynamic edit state (src/edit), null until the first edit

    explicit sbr_svo(const sbr_allocator& A)
        : Blocks(sbr::HookAllocator<sbr::Block*>(&Mem)), Arenas(sbr::HookAllocator<Arena>(&Mem))
    {
        Mem.Hooks = A;
    }
    ~sbr_svo();
    sbr_svo(const sbr_svo&) = delete;
    sbr_svo& operator=(const sbr_svo&) = delete;

    uint32_t Node(sbr::NodeRef R) const { return Blocks[R.Blk]->Entries[R.Slot]; }
    // Location of the first stored child of the node at R.
    sbr::NodeRef FirstChild(sbr::NodeRef R) const { return FirstChildOf(R, Node(R)); }
    // The same, given the node's word N (read already).
    sbr::NodeRef FirstChildOf(sbr::NodeRef R, uint32_t N) const
    {
        if (!sbr::IsFar(N)) return {R.Blk, sbr::ChildPtr(N)};
        const sbr::FarPtr& F = Blocks[R.Blk]->FarPtrs[sbr::ChildPtr(N)];
        return {F.BlkIndex, F.NodeOffset};
    }
    // Location of the stored child in octant Oct (must be occupied and not a leaf).
    sbr::NodeRef Child(sbr::NodeRef R, uint32_t Oct) const
    {
        sbr::NodeRef C = FirstChild(R);
        C.Slot += sbr::PopCount(sbr::NonLeafMask(Node(R)) & ((1u << Oct) - 1u));
        return C;
    }
    // Index of the attribute record of (node, octant) in its block's record arrays (octant must be
    // occupied, the scene must have attributes). Every reader finds records through this one
    // function, so how the per-node offsets are stored is its business alone.
    uint32_t RecordIndex(sbr::NodeRef R, uint32_t Oct) const
    {
        const sbr::Block* B = Blocks[R.Blk];
        uint32_t Rank = sbr::PopCount(sbr::OccupiedMask(B->Entries[R.Slot]) & ((1u << Oct) - 1u));
        return B->AttrBase[R.Slot] + Rank;
    }
    // Attribute record of (node, octant) (octant must be occupied), or null without attributes.
    const uint8_t* Attr(sbr::NodeRef R, uint32_t Oct) const
    {
        if (!AttrStride) return nullptr;
        return Blocks[R.Blk]->AttrRecords.data() + size_t(RecordIndex(R, Oct)) * AttrStride;
    }
    // Allocates a new empty block and returns its index.
    uint32_t NewBlock();
    // Appends Count new empty blocks in one allocation (fewer page faults for bulk builds).
    void NewBlocks(size_t Count);
};

namespace sbr {
// Colour (RGBA8) and normal of (node, octant); zero for channels the scene lacks.
void ReadAttr(const sbr_svo& S, NodeRef R, uint32_t Oct, uint32_t& Colour, sbrv3& Normal);
} // namespace sbr

namespace sbr {
// Parameters every new scene needs, however it is built.
struct SceneParams
{
    uint32_t MaxDepth;
    int32_t ScaleExponent;
    sbr_dvec3 Origin;
    double VoxelSize; // 0: 2^(ScaleExponent - MaxDepth)
    sbr_allocator Allocator;
    bool HasColour, HasNormal;
};
// SBR_OK, or a failure naming Function and the bad parameter.
sbr_result CheckSceneParams(const char* Function, const SceneParams& P);
// A scene with no blocks yet (throws std::bad_alloc).
sbr_svo* NewScene(const SceneParams& P);

// Counts a scene under construction (its own object included) against B, which must outlive it
// or the detach; DetachBudget when the build has succeeded (its later edits are not bounded).
void AttachBudget(sbr_svo& S, Budget& B);
void DetachBudget(sbr_svo& S) noexcept;

// Destroys a scene under construction unless released.
struct SceneOwner
{
    sbr_svo* S;
    explicit SceneOwner(sbr_svo* Scene) : S(Scene) {}
    ~SceneOwner() { if (S) SBR_DestroyScene(S); }
    SceneOwner(const SceneOwner&) = delete;
    SceneOwner& operator=(const SceneOwner&) = delete;
    sbr_svo* Release() { sbr_svo* R = S; S = nullptr; return R; }
};
} // namespace sbr

namespace sbr {
// The attribute of an interior octant from its children's sums (W voxels; C and N are sums of
// W * colour and W * normal): count-weighted mean colour, normalised mean normal. Opposite normals
// that cancel (a thin wall seen from both sides) fall back to the axis of largest magnitude, or
// +Y, so the record always holds a unit normal. Used by construction and by edits alike.
// The byte and block counts of sbr_scene_stats (Blocks, FarPtrs, GeometryBytes, AttributeBytes,
// TotalBytes) without walking the tree: what SBR_GetSceneStats reports for them.
void SceneBytes(const sbr_svo& S, sbr_scene_stats& Stats);
void SummariseAttributes(double W, const double C[3], const double N[3], bool HasColour, bool HasNormal,
                         uint32_t& Colour, uint32_t& Normal);
} // namespace sbr
