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
    // A destination with user channels: its rows (the running edit's ValueRows), each of its user
    // channels' source channel (matched by name; -1: the source lacks it) and their defaults.
    ValueRows* Rows = nullptr;
    int32_t From[kMaxChannels] = {};
    uint32_t Offset[kMaxChannels] = {};
    uint8_t Defaults[kMaxChannels * kMaxValueBytes] = {};
    // The destination's attributes for the record of octant Oct (occupied) of the source node N.
    VoxelAttrs Map(NodeRef N, uint32_t Oct) const;
    // The destination D's own attributes of octant Oct of its node N (being edited: as they are now).
    VoxelAttrs Own(const sbr_svo& D, NodeRef N, uint32_t Oct) const;
    // The values the last classification of each octant side (log2) found, by octant: the engine
    // asks for a covered octant's value (SourceValue) right after it classified the octants of
    // its node, and its descents in between only classify smaller ones.
    mutable VoxelAttrs Found[SBR_MAX_DEPTH + 1][8];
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
// Where a probe starts: the source node N whose box [O, O + Side)^3 holds the probed box (kNode),
// or the empty octant or leaf of value V that does.
struct ProbeStart
{
    enum Kind : uint8_t { kNode, kEmpty, kLeaf } Stop = kNode;
    NodeRef N{0, 0};
    int32_t O[3] = {0, 0, 0};
    int32_t Side = 0;
    VoxelAttrs V;
};
// The deepest start for every box inside the destination box [X, X + H)^3 (the octants of a node
// the engine visits share one descent).
ProbeStart Locate(const RegionSource& R, int32_t X, int32_t Y, int32_t Z, int32_t H);
// The source's content in the destination box [X, X + H)^3, from From (null: the root); Attrs:
// kFull needs one value (not only full occupancy).
ProbeResult Probe(const RegionSource& R, int32_t X, int32_t Y, int32_t Z, int32_t H, bool Attrs, const ProbeStart* From);

// The engine passes of a paste.
enum RegionPass : uint32_t
{
    kPassAdd,         // the source's occupied voxels are added (replace, union, a copy)
    kPassRemoveEmpty, // the source's empty voxels inside the extent are removed (replace)
    kPassSubtract,    // the source's occupied voxels are removed (subtract)
};

// log2 of a power of two H; the octant of its parent that the box of side H at (X, Y, Z) is.
inline uint32_t Log2(int32_t H) { return LowBit32(uint32_t(H)); }
inline uint32_t Octant(int32_t X, int32_t Y, int32_t Z, int32_t H)
{
    const uint32_t L = Log2(H);
    return (uint32_t(X) >> L & 1u) | (uint32_t(Y) >> L & 1u) << 1 | (uint32_t(Z) >> L & 1u) << 2;
}

struct SourceShape
{
    const RegionSource* R;
    RegionPass Pass;
    bool CopyOver;          // a kCopy octant takes the copy whatever the destination holds there
    int32_t ILo[3], IHi[3]; // destination voxels the extent covers (inclusive, clipped)
    bool Attrs;             // the destination keeps attributes (an add compares values)

    uint32_t Octants(int32_t NX, int32_t NY, int32_t NZ, int32_t H) const { return SphereShape::OctMask(ILo, IHi, NX, NY, NZ, H); }
    Cls Classify(int32_t X, int32_t Y, int32_t Z, int32_t H, const ProbeStart* From = nullptr) const
    {
        const ProbeResult P = Probe(*R, X, Y, Z, H, Attrs && Pass == kPassAdd, From);
        if (!P.Meets) return kOutside;
        if (P.K == ProbeResult::kFull) R->Found[Log2(H)][Octant(X, Y, Z, H)] = P.V;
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
    // The octants M of the node at (X, Y, Z) (octant side H), probed from one descent.
    void Children(int32_t X, int32_t Y, int32_t Z, int32_t H, uint32_t M, Cls* Out) const
    {
        const ProbeStart From = Locate(*R, X, Y, Z, 2 * H);
        for (; M; M &= M - 1)
        {
            const uint32_t I = LowBit32(M);
            Out[I] = Classify(X + int32_t(I & 1) * H, Y + int32_t(I >> 1 & 1) * H, Z + int32_t(I >> 2) * H, H, &From);
        }
    }
    Masks Split(int32_t X, int32_t Y, int32_t Z, int32_t H, uint32_t M) const { return MasksOf(*this, X, Y, Z, H, M); }
    // The source node a kCopy octant lines up with.
    NodeRef SourceNode(int32_t X, int32_t Y, int32_t Z, int32_t H) const { return Probe(*R, X, Y, Z, H, false, nullptr).Node; }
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
