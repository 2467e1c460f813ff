// The exposed-normal refresh: after a remove (a brush, or a single delete the engine does),
// every occupied voxel with a face neighbour in a removed leaf box gets a normal derived from its
// 26 neighbours (as DeriveNormal gives it), so that the surface a remove opens is shaded.
#include "edit/shapes.h"
#include "edit/transaction.h"

namespace sbr {

namespace {

// Voxels [X0, X0 + kRim)^3, a tile of kSide^3 and the one-voxel rim around it, as one 64-bit
// row of X bits for each Y and Z: bit X of Row[Y + kRim * Z] is voxel (X0 + X, Y0 + Y, Z0 + Z).
struct TileRows
{
    static constexpr int32_t kSide = 32, kRim = kSide + 2;
    uint64_t Row[kRim * kRim];
    uint64_t& At(int32_t Y, int32_t Z) { return Row[Y + kRim * Z]; }
    uint64_t At(int32_t Y, int32_t Z) const { return Row[Y + kRim * Z]; }
    // Sets the voxels of [A, B) (tile coordinates, inside [0, kRim) on every axis).
    void SetBox(const int32_t* A, const int32_t* B)
    {
        const uint64_t Bits = ((uint64_t(1) << (B[0] - A[0])) - 1) << A[0];
        for (int32_t Z = A[2]; Z < B[2]; ++Z)
            for (int32_t Y = A[1]; Y < B[1]; ++Y) At(Y, Z) |= Bits;
    }
};

// The part [A, B) of the box [C, C + H)^3 inside the window [Lo + WA, Lo + WB) of the tile rows
// at Lo, in tile coordinates; false when they do not meet.
inline bool ClipToTile(const int32_t* C, int32_t H, const int32_t* Lo, const int32_t* WA, const int32_t* WB, int32_t* A, int32_t* B)
{
    bool Meets = true;
    for (int K = 0; K < 3; ++K)
    {
        A[K] = std::max(C[K] - Lo[K], WA[K]);
        B[K] = std::min(C[K] + H - Lo[K], WB[K]);
        Meets = Meets && A[K] < B[K];
    }
    return Meets;
}

// The occupied voxels of the window [WA, WB) of the tile rows at Lo (its rows cleared first),
// from one walk of the nodes that meet it.
void FillOccupancy(const sbr_svo& S, const int32_t* Lo, const int32_t* WA, const int32_t* WB, TileRows& Out)
{
    for (int32_t Z = WA[2]; Z < WB[2]; ++Z)
        for (int32_t Y = WA[1]; Y < WB[1]; ++Y) Out.At(Y, Z) = 0;
    struct Item
    {
        NodeRef R;
        int32_t X, Y, Z;
        uint32_t Level;
    };
    Item St[7 * SBR_MAX_DEPTH + 1]; // depth first: at most seven siblings wait per level
    uint32_t N = 0;
    St[N++] = Item{S.Root, 0, 0, 0, 0};
    while (N)
    {
        const Item It = St[--N];
        const uint32_t W = S.Node(It.R);
        const int32_t H = int32_t(1) << (S.MaxDepth - It.Level - 1);
        for (uint32_t M = OccupiedMask(W); M; M &= M - 1)
        {
            const uint32_t O = LowBit32(M);
            const int32_t C[3] = {It.X + int32_t(O & 1) * H, It.Y + int32_t(O >> 1 & 1) * H, It.Z + int32_t(O >> 2) * H};
            int32_t A[3], B[3];
            if (!ClipToTile(C, H, Lo, WA, WB, A, B)) continue;
            if (LeafMask(W) >> O & 1u) Out.SetBox(A, B);
            else St[N++] = Item{S.Child(It.R, O), C[0], C[1], C[2], It.Level + 1};
        }
    }
}

// The normal of the occupied voxel at tile coordinates (X, Y, Z) (not on the rim) from its 26
// neighbours, as DeriveNormal computes it: false when they cancel.
bool TileNormal(const TileRows& Occ, int32_t X, int32_t Y, int32_t Z, uint32_t& Packed)
{
    int32_t Sx = 0, Sy = 0, Sz = 0;
    for (int32_t Dz = -1; Dz <= 1; ++Dz)
        for (int32_t Dy = -1; Dy <= 1; ++Dy)
        {
            const uint64_t R = Occ.At(Y + Dy, Z + Dz) >> (X - 1) & 7u; // Dx = -1, 0, 1
            const int32_t K = PopCount(uint32_t(R)); // the voxel itself adds nothing (Dx = Dy = Dz = 0)
            Sx += int32_t(R & 1u) - int32_t(R >> 2 & 1u);
            Sy -= Dy * K;
            Sz -= Dz * K;
        }
    return PackDerived(Sx, Sy, Sz, Packed);
}

} // namespace

// Tile by tile (32^3 voxels, those holding a face neighbour of some removed box): one walk gives
// the tile's occupancy, the boxes its removed voxels, and the exposed ones are whole rows of bits
// (occupied and next to a removed voxel); one paint pass of the engine then sets every normal.
// A large box costs its surface, not its volume.
void RefreshExposed(Transaction& T)
{
    constexpr int32_t kSide = TileRows::kSide;
    const int32_t N = int32_t(1) << T.S.MaxDepth;
    const Vec<int32_t>& B = T.E.RemovedBoxes;
    struct TileBox
    {
        uint64_t Tile; // tile X | Y << 15 | Z << 30 (below 2^15 each: coordinates below 2^20)
        uint32_t Box;  // index into B / 4
        bool operator<(const TileBox& O) const { return Tile < O.Tile; }
    };
    Vec<TileBox> Pairs(HookAllocator<TileBox>(&T.S.Mem));
    for (size_t I = 0; I + 3 < B.size(); I += 4)
    {
        const int32_t H = B[I + 3];
        // The tiles meeting the box grown by one voxel (its face neighbours), [Lo, Hi], less those
        // inside the box, [In, InHi] (they hold none of them): a shell one tile thick, visited
        // row by row, so that a large box costs its surface, not its volume.
        int32_t Lo[3], Hi[3], In[3], InHi[3];
        for (int K = 0; K < 3; ++K)
        {
            Lo[K] = std::max(B[I + K] - 1, 0) / kSide;
            Hi[K] = std::min(B[I + K] + H, N - 1) / kSide;
            In[K] = (B[I + K] + kSide - 1) / kSide;
            InHi[K] = (B[I + K] + H) / kSide - 1;
        }
        const uint32_t Box = uint32_t(I / 4);
        auto Add = [&](int32_t X, int32_t Y, int32_t Z) {
            Pairs.push_back(TileBox{uint64_t(X) | uint64_t(Y) << 15 | uint64_t(Z) << 30, Box});
        };
        for (int32_t Z = Lo[2]; Z <= Hi[2]; ++Z)
            for (int32_t Y = Lo[1]; Y <= Hi[1]; ++Y)
            {
                if (Y < In[1] || Y > InHi[1] || Z < In[2] || Z > InHi[2] || In[0] > InHi[0])
                    for (int32_t X = Lo[0]; X <= Hi[0]; ++X) Add(X, Y, Z);
                else // the row crosses the box's inside: only its ends
                {
                    for (int32_t X = Lo[0]; X < In[0]; ++X) Add(X, Y, Z);
                    for (int32_t X = InHi[0] + 1; X <= Hi[0]; ++X) Add(X, Y, Z);
                }
            }
    }
    std::sort(Pairs.begin(), Pairs.end());
    Vec<KeyedAttrs> Set(HookAllocator<KeyedAttrs>(&T.S.Mem));
    TileRows Occ, Rem;
    const int32_t Full[2][3] = {{0, 0, 0}, {TileRows::kRim, TileRows::kRim, TileRows::kRim}};
    for (size_t I = 0; I < Pairs.size();)
    {
        const uint64_t Tk = Pairs[I].Tile;
        const int32_t Org[3] = {int32_t(Tk & 0x7FFF) * kSide, int32_t(Tk >> 15 & 0x7FFF) * kSide, int32_t(Tk >> 30) * kSide};
        const int32_t Lo[3] = {Org[0] - 1, Org[1] - 1, Org[2] - 1};
        // The tile's removed voxels, and their extent [RA, RB): the exposed ones lie within one
        // voxel of it, and their normals read one voxel further.
        int32_t RA[3] = {TileRows::kRim, TileRows::kRim, TileRows::kRim}, RB[3] = {0, 0, 0};
        size_t J = I;
        for (; J < Pairs.size() && Pairs[J].Tile == Tk; ++J)
        {
            const int32_t* Bx = &B[size_t(Pairs[J].Box) * 4];
            int32_t A[3], Bd[3];
            if (!ClipToTile(Bx, Bx[3], Lo, Full[0], Full[1], A, Bd)) continue;
            for (int K = 0; K < 3; ++K)
            {
                RA[K] = std::min(RA[K], A[K]);
                RB[K] = std::max(RB[K], Bd[K]);
            }
        }
        int32_t EA[3], EB[3], WA[3], WB[3]; // exposed candidates (inside the tile), window read
        bool Any = true;
        for (int K = 0; K < 3; ++K)
        {
            EA[K] = std::max(RA[K] - 1, 1);
            EB[K] = std::min(RB[K] + 1, kSide + 1);
            WA[K] = std::max(RA[K] - 2, 0);
            WB[K] = std::min(RB[K] + 2, TileRows::kRim);
            Any = Any && EA[K] < EB[K];
        }
        if (!Any)
        {
            I = J;
            continue;
        }
        FillOccupancy(T.S, Lo, WA, WB, Occ);
        for (int32_t Z = WA[2]; Z < WB[2]; ++Z)
            for (int32_t Y = WA[1]; Y < WB[1]; ++Y) Rem.At(Y, Z) = 0;
        for (; I < J; ++I)
        {
            const int32_t* Bx = &B[size_t(Pairs[I].Box) * 4];
            int32_t A[3], Bd[3];
            if (ClipToTile(Bx, Bx[3], Lo, WA, WB, A, Bd)) Rem.SetBox(A, Bd);
        }
        const uint64_t Inner = ((uint64_t(1) << (EB[0] - EA[0])) - 1) << EA[0]; // candidates' X bits
        for (int32_t Z = EA[2]; Z < EB[2]; ++Z)
            for (int32_t Y = EA[1]; Y < EB[1]; ++Y)
            {
                const uint64_t R = Rem.At(Y, Z);
                uint64_t E = Occ.At(Y, Z) & Inner &
                             (R << 1 | R >> 1 | Rem.At(Y - 1, Z) | Rem.At(Y + 1, Z) | Rem.At(Y, Z - 1) | Rem.At(Y, Z + 1));
                for (; E; E &= E - 1)
                {
                    const int32_t X = int32_t(LowBit64(E));
                    uint32_t Nm;
                    if (TileNormal(Occ, X, Y, Z, Nm))
                        Set.push_back(KeyedAttrs{Morton(Lo[0] + X, Lo[1] + Y, Lo[2] + Z), 0, Nm});
                }
            }
    }
    if (Set.empty()) return;
    std::sort(Set.begin(), Set.end(), [](const KeyedAttrs& A, const KeyedAttrs& C) { return A.Key < C.Key; });
    Painter P{};
    P.Operation = kPaint;
    P.SetC = false;
    P.HasNormal = true;
    P.Uniform = false;
    P.Keyed = KeyCursor(Set.data(), Set.data() + Set.size());
    RunShape(T, VoxelSetShape(Set.data(), Set.data() + Set.size()), P, nullptr);
}


} // namespace sbr
