// The cell table (cell_table.h): its fill from the tree, whole or below one node, and its refresh
// after a single-voxel edit of the engine.
#include "edit/edit.h"

namespace sbr {

bool FillCells(const sbr_svo& S, uint32_t* Out, NodeRef R, uint32_t L, uint32_t X, uint32_t Y, uint32_t Z)
{
    constexpr uint32_t Level = CellTable::kLevel, Side = CellTable::kSide;
    struct Item
    {
        NodeRef R;
        uint32_t L, X, Y, Z; // level, cell of that level
    };
    Item Stack[8 * Level + 1];
    uint32_t N = 0;
    Stack[N++] = Item{R, L, X, Y, Z};
    while (N)
    {
        const Item It = Stack[--N];
        if (It.L == Level)
        {
            if (It.R.Blk >= CellTable::kMaxBlocks) return false;
            Out[It.X + Side * (It.Y + Side * It.Z)] = CellTable::Pack(It.R);
            continue;
        }
        const uint32_t W = S.Node(It.R);
        for (uint32_t O = 0; O < 8; ++O)
            if (NonLeafMask(W) >> O & 1u)
                Stack[N++] = Item{S.Child(It.R, O), It.L + 1, It.X * 2 + (O & 1u), It.Y * 2 + (O >> 1 & 1u), It.Z * 2 + (O >> 2)};
    }
    return true;
}

void RefreshCells(sbr_svo& S, EditState& E, int32_t X, int32_t Y, int32_t Z)
{
    constexpr uint32_t Level = CellTable::kLevel, Side = CellTable::kSide;
    if (!E.Cells.Valid) return;
    // From the root to the voxel's node of level Level - 1, or to the first level whose octant
    // holds no stored node (a leaf or empty: no cells below it after the edit).
    const uint32_t Sh = S.MaxDepth - Level;
    const uint32_t Cx = uint32_t(X) >> Sh, Cy = uint32_t(Y) >> Sh, Cz = uint32_t(Z) >> Sh; // the voxel's cell
    NodeRef R = S.Root;
    uint32_t L = 0;
    for (; L + 1 < Level; ++L)
    {
        const uint32_t B = Level - 1 - L, O = (Cx >> B & 1u) | (Cy >> B & 1u) << 1 | (Cz >> B & 1u) << 2;
        if (!(NonLeafMask(S.Node(R)) >> O & 1u)) break;
        R = S.Child(R, O);
    }
    // Level L's node R stands: its cells (side 2^(Level - L) of them per axis) are written again.
    const uint32_t B = Level - L, X0 = Cx >> B << B, Y0 = Cy >> B << B, Z0 = Cz >> B << B, N = 1u << B;
    for (uint32_t Z1 = Z0; Z1 < Z0 + N; ++Z1)
        for (uint32_t Y1 = Y0; Y1 < Y0 + N; ++Y1)
            for (uint32_t X1 = X0; X1 < X0 + N; ++X1) E.Cells.Ref[X1 + Side * (Y1 + Side * Z1)] = kNone;
    if (!FillCells(S, E.Cells.Ref.data(), R, L, Cx >> B, Cy >> B, Cz >> B)) DropCells(E);
}

void BuildCells(const sbr_svo& S, Vec<uint32_t>& Out)
{
    constexpr uint32_t Side = CellTable::kSide;
    Out.assign(size_t(Side) * Side * Side, kNone);
    if (!FillCells(S, Out.data(), S.Root, 0, 0, 0, 0)) throw std::bad_alloc(); // callers check the block count first
}

} // namespace sbr
