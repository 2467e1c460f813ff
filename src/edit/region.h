// Region copy and paste (private to src/edit): a scene pasted into another at an integer offset,
// as a shape of the general engine (engine.h). SBR_CopyRegion pastes the box into a new empty
// scene; SBR_PasteRegion pastes into the caller's scene (region.cpp).
//
// The pasted scene is read through Probe: what it holds in the box of the destination a node's
// octant covers (nothing, one uniform value, exactly one of its stored nodes, or a mix). The engine
// visits the destination as for a brush; an octant the pasted scene fills with one value is a
// covered octant, a mix is descended into, and an octant that lines up with a stored node of the
// pasted scene (kCopy) is compared with it (DiffRegion: nothing is written when they hold the same
// voxels) and otherwise receives a copy of that whole subtree: its nodes, far pointers and
// attribute records, allocated through allocator.h inside the edit's transaction.
//
// A paste runs as passes of the engine over one transaction: replace removes what the pasted
// scene leaves empty inside its extent (except octants that are copied whole), then adds what it
// holds; union only adds; subtract only removes what it holds. Removes collect the boxes they
// empty and the exposed normals around them are refreshed once (exposed_normals.cpp), leaving
// alone the voxels a replace set.
#pragma once

#include "edit/shapes.h"

namespace sbr {

// The pasted scene and where it goes: destination voxel = source voxel + Off, for the source
// voxels [Lo, Hi) (its extent, or a copied box).
struct RegionSource
{
    const sbr_svo* Src;
    int64_t Off[3];
    int64_t Lo[3], Hi[3];
    bool DstColour, DstNormal; // the destination's channels
    uint32_t DefColour, DefNormal; // what the destination gets for a channel the source lacks
    // The destination's attributes for a source record (Rec null: a source without attributes).
    VoxelAttrs Map(const uint8_t* Rec) const;
};

// What the source holds in a destination box.
struct ProbeResult
{
    enum Kind : uint8_t { kEmpty, kFull, kNode, kMixed } K = kEmpty;
    bool Meets = false; // the box meets the extent
    bool InExt = false; // the box lies inside the extent
    VoxelAttrs V;       // kFull: the value (mapped)
    NodeRef Node{0, 0}; // kNode: the source node whose box is the destination box
};
// The source's content in the destination box [X, X + H)^3; Attrs: kFull needs one value (not
// only full occupancy).
ProbeResult Probe(const RegionSource& R, int32_t X, int32_t Y, int32_t Z, int32_t H, bool Attrs);

// The engine passes of a paste.
enum RegionPass : uint32_t
{
    kPassAdd,         // the source's occupied voxels are added (replace, union, a copy)
    kPassRemoveEmpty, // the source's empty voxels inside the extent are removed (replace)
    kPassSubtract,    // the source's occupied voxels are removed (subtract)
};

struct SourceShape
{
    const RegionSource* R;
    RegionPass Pass;
    bool CopyOver;          // a kCopy octant takes the copy whatever the destination holds there
    int32_t ILo[3], IHi[3]; // destination voxels the extent covers (inclusive, clipped)
    bool Attrs;             // the destination keeps attributes (an add compares values)

    uint32_t Octants(int32_t NX, int32_t NY, int32_t NZ, int32_t H) const { return SphereShape::OctMask(ILo, IHi, NX, NY, NZ, H); }
    Cls Classify(int32_t X, int32_t Y, int32_t Z, int32_t H) const
    {
        const ProbeResult P = Probe(*R, X, Y, Z, H, Attrs && Pass == kPassAdd);
        if (!P.Meets) return kOutside;
        switch (Pass)
        {
        case kPassAdd:
            if (P.K == ProbeResult::kEmpty) return kOutside;
            if (P.K == ProbeResult::kNode) return kCopy;
            return P.K == ProbeResult::kFull && P.InExt ? kCovered : kPartial;
        case kPassRemoveEmpty:
            if (P.K == ProbeResult::kFull || (P.K == ProbeResult::kNode && CopyOver)) return kOutside;
            return P.K == ProbeResult::kEmpty && P.InExt ? kCovered : kPartial;
        default:
            if (P.K == ProbeResult::kEmpty) return kOutside;
            return P.K == ProbeResult::kFull && P.InExt ? kCovered : kPartial;
        }
    }
    void Children(int32_t X, int32_t Y, int32_t Z, int32_t H, uint32_t M, Cls* Out) const { ClassifyEach(*this, X, Y, Z, H, M, Out); }
    Masks Split(int32_t X, int32_t Y, int32_t Z, int32_t H, uint32_t M) const { return MasksOf(*this, X, Y, Z, H, M); }
    // The source node a kCopy octant lines up with.
    NodeRef SourceNode(int32_t X, int32_t Y, int32_t Z, int32_t H) const { return Probe(*R, X, Y, Z, H, false).Node; }
};
template <>
inline constexpr bool CopiesSubtrees<SourceShape> = true;

// One side of a comparison of two trees over a box: nothing, a leaf of value V, or a stored node.
struct RegionSide
{
    enum Kind : uint8_t { kEmpty, kLeaf, kNode } K = kEmpty;
    VoxelAttrs V;
    NodeRef R{0, 0};
};
// The voxels of the destination box [X, X + H)^3 whose occupancy or attributes (Attrs) differ
// between Dst (a part of scene D) and the source node From (its box is that box); with Removed,
// the boxes (x, y, z, side) of the destination's voxels the source leaves empty are appended.
uint64_t DiffRegion(const sbr_svo& D, const RegionSide& Dst, const RegionSource& R, NodeRef From, int32_t X, int32_t Y, int32_t Z,
                    int32_t H, bool Attrs, Vec<int32_t>* Removed);

} // namespace sbr
