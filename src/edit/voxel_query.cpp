// Point queries the edits make: whether a voxel is occupied (and its attributes), and the normal
// a voxel takes from its neighbours (an insert without a normal, a voxel a delete exposes).
#include "edit/engine.h"

#include <cstring>

namespace sbr {

bool Lookup(const sbr_svo& S, int32_t X, int32_t Y, int32_t Z, VoxelAttrs* V)
{
    const int32_t N = int32_t(1) << S.MaxDepth;
    if (X < 0 || Y < 0 || Z < 0 || X >= N || Y >= N || Z >= N) return false;
    NodeRef R = S.Root;
    for (uint32_t Level = 0; Level < S.MaxDepth; ++Level)
    {
        uint32_t Bit = S.MaxDepth - Level - 1;
        uint32_t Oct = (uint32_t(X) >> Bit & 1u) | (uint32_t(Y) >> Bit & 1u) << 1 | (uint32_t(Z) >> Bit & 1u) << 2;
        uint32_t W = S.Node(R);
        if (!(OccupiedMask(W) >> Oct & 1u)) return false;
        if (LeafMask(W) >> Oct & 1u)
        {
            if (V && S.AttrStride)
            {
                const uint8_t* A = S.Attr(R, Oct);
                if (S.HasColour) std::memcpy(&V->C, A + S.ColourOffset, 4);
                if (S.HasNormal) std::memcpy(&V->N, A + S.NormalOffset, 4);
            }
            return true;
        }
        R = S.Child(R, Oct);
    }
    return false;
}

// The normal of a voxel from its 26 neighbours: away from the occupied ones. False when they cancel.
bool DeriveNormal(const sbr_svo& S, int32_t X, int32_t Y, int32_t Z, uint32_t& Packed)
{
    int32_t Sx = 0, Sy = 0, Sz = 0;
    for (int32_t Dz = -1; Dz <= 1; ++Dz)
        for (int32_t Dy = -1; Dy <= 1; ++Dy)
            for (int32_t Dx = -1; Dx <= 1; ++Dx)
                if ((Dx | Dy | Dz) && Lookup(S, X + Dx, Y + Dy, Z + Dz, nullptr))
                {
                    Sx -= Dx;
                    Sy -= Dy;
                    Sz -= Dz;
                }
    return PackDerived(Sx, Sy, Sz, Packed);
}

} // namespace sbr
