// Core SVO storage tests: construction against dense references written from the definitions in
// sabre.h and bench/WORKLOADS.md, white-box structure checks (node layout, blocks, far pointers),
// attributes, deep scenes, thread determinism and the allocator hooks.
//
// Everything expected here is computed by this file's own code (dense grids, mip pyramids, a
// reference octree count); the only literal results are the published W1/W2 voxel counts.
#include "core/error.h"
#include "sabre/sabre.h"
#include "core/scene.h"
#include "test_scenes.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

namespace {

// ---- small utilities ---------------------------------------------------------------------

struct SceneDeleter
{
    void operator()(sbr_svo* S) const { SBR_DestroyScene(S); }
};
using ScenePtr = std::unique_ptr<sbr_svo, SceneDeleter>;

ScenePtr Build(const sbr_scene_desc& D)
{
    sbr_svo* S = nullptr;
    sbr_result R = SBR_CreateScene(&D, &S);
    EXPECT_EQ(R, SBR_OK) << SBR_ResultString(R) << ": " << SBR_GetLastError();
    if (R == SBR_OK) { EXPECT_NE(S, nullptr); }
    return ScenePtr(S);
}

sbr_scene_stats Stats(const sbr_svo* S)
{
    sbr_scene_stats St{};
    EXPECT_EQ(SBR_GetSceneStats(S, &St), SBR_OK) << SBR_GetLastError();
    return St;
}

sbr_voxel_info Query(const sbr_svo* S, int X, int Y, int Z)
{
    sbr_voxel_info I{};
    sbr_result R = SBR_QueryVoxel(S, sbr_ivec3{X, Y, Z}, &I);
    EXPECT_EQ(R, SBR_OK) << "(" << X << "," << Y << "," << Z << "): " << SBR_GetLastError();
    return I;
}

uint64_t Mix64(uint64_t X)
{
    X += 0x9E3779B97F4A7C15ull;
    X = (X ^ (X >> 30)) * 0xBF58476D1CE4E5B9ull;
    X = (X ^ (X >> 27)) * 0x94D049BB133111EBull;
    return X ^ (X >> 31);
}
uint64_t HashBox(int64_t X, int64_t Y, int64_t Z, int64_t S, uint64_t Salt)
{
    uint64_t H = Mix64(Salt);
    H = Mix64(H ^ uint64_t(X));
    H = Mix64(H ^ uint64_t(Y));
    H = Mix64(H ^ uint64_t(Z));
    return Mix64(H ^ uint64_t(S));
}
double Unit01(uint64_t H) { return double(H >> 11) * (1.0 / 9007199254740992.0); }

int Popc(uint32_t M) { return __builtin_popcount(M & 0xFFu); }

// ---- dense reference grids and their mip pyramids ------------------------------------------

struct Dense
{
    int N = 0;
    std::vector<uint8_t> V;
    uint64_t Count = 0;
    int Min[3] = {INT_MAX, INT_MAX, INT_MAX}, Max[3] = {INT_MIN, INT_MIN, INT_MIN}; // inclusive
    size_t Idx(int X, int Y, int Z) const { return (size_t(Z) * size_t(N) + size_t(Y)) * size_t(N) + size_t(X); }
    bool At(int X, int Y, int Z) const { return V[Idx(X, Y, Z)] != 0; }
};

template <typename F>
Dense MakeDense(int N, F&& Def)
{
    Dense D;
    D.N = N;
    D.V.assign(size_t(N) * N * N, 0);
    for (int Z = 0; Z < N; ++Z)
        for (int Y = 0; Y < N; ++Y)
            for (int X = 0; X < N; ++X)
                if (Def(X, Y, Z))
                {
                    D.V[D.Idx(X, Y, Z)] = 1;
                    ++D.Count;
                    const int C[3] = {X, Y, Z};
                    for (int A = 0; A < 3; ++A)
                    {
                        D.Min[A] = std::min(D.Min[A], C[A]);
                        D.Max[A] = std::max(D.Max[A], C[A]);
                    }
                }
    return D;
}

// Level l has (2^l)^3 cells; Any: some voxel occupied, Full: every voxel occupied.
struct Pyramid
{
    int Depth;
    std::vector<std::vector<uint8_t>> Any, Full;
    explicit Pyramid(const Dense& D) : Depth(__builtin_ctz(unsigned(D.N)))
    {
        Any.resize(Depth + 1);
        Full.resize(Depth + 1);
        Any[Depth] = D.V;
        Full[Depth] = D.V;
        for (int L = Depth - 1; L >= 0; --L)
        {
            int M = 1 << L;
            Any[L].assign(size_t(M) * M * M, 0);
            Full[L].assign(size_t(M) * M * M, 0);
            for (int Z = 0; Z < M; ++Z)
                for (int Y = 0; Y < M; ++Y)
                    for (int X = 0; X < M; ++X)
                    {
                        bool A = false, F = true;
                        for (int I = 0; I < 8; ++I)
                        {
                            size_t C = Cell(L + 1, 2 * X + (I & 1), 2 * Y + (I >> 1 & 1), 2 * Z + (I >> 2));
                            A = A || Any[L + 1][C];
                            F = F && Full[L + 1][C];
                        }
                        Any[L][Cell(L, X, Y, Z)] = A;
                        Full[L][Cell(L, X, Y, Z)] = F;
                    }
        }
    }
    static size_t Cell(int L, int X, int Y, int Z)
    {
        size_t M = size_t(1) << L;
        return (size_t(Z) * M + size_t(Y)) * M + size_t(X);
    }
    size_t CellOf(int L, int X, int Y, int Z) const
    {
        int S = Depth - L;
        return Cell(L, X >> S, Y >> S, Z >> S);
    }
    // Depth of the coarsest fully occupied cell (depth >= 1) holding the voxel; 0 if none.
    int CoarsestFull(int X, int Y, int Z) const
    {
        for (int L = 1; L <= Depth; ++L)
            if (Full[L][CellOf(L, X, Y, Z)]) return L;
        return 0;
    }
    int CoarsestEmpty(int X, int Y, int Z) const
    {
        for (int L = 1; L <= Depth; ++L)
            if (!Any[L][CellOf(L, X, Y, Z)]) return L;
        return 0;
    }
    // Node and leaf counts of the minimal octree: stored nodes are the root and every cell of
    // depth 1..Depth-1 that is neither empty nor full; leaves are full cells with a non-full parent.
    void MinimalCounts(uint64_t& Nodes, uint64_t& Leaves) const
    {
        Nodes = 1;
        Leaves = 0;
        for (int L = 1; L <= Depth; ++L)
        {
            int M = 1 << L;
            for (int Z = 0; Z < M; ++Z)
                for (int Y = 0; Y < M; ++Y)
                    for (int X = 0; X < M; ++X)
                    {
                        size_t C = Cell(L, X, Y, Z);
                        if (L < Depth && Any[L][C] && !Full[L][C]) ++Nodes;
                        if (Full[L][C] && (L == 1 || !Full[L - 1][Cell(L - 1, X / 2, Y / 2, Z / 2)])) ++Leaves;
                    }
        }
    }
};

// ---- an independent white-box walk of the stored tree --------------------------------------
// Decodes node words with the svo_layout.h masks directly (not the library's helpers).

struct WalkResult
{
    uint64_t Nodes = 0, Leaves = 0, Voxels = 0, OccupiedOctants = 0, NonLeafOctants = 0, FarNodes = 0, CoarseLeaves = 0;
    uint32_t MinLeafDepth = UINT32_MAX, MaxLeafDepth = 0;
    int64_t Min[3] = {INT64_MAX, INT64_MAX, INT64_MAX}, Max[3] = {INT64_MIN, INT64_MIN, INT64_MIN}; // inclusive
    std::string Error;
};

struct AttrAgg
{
    double W = 0, C[3] = {0, 0, 0}, N[3] = {0, 0, 0};
};

struct Walker
{
    const sbr_svo& S;
    Dense* Raster = nullptr;          // leaves painted here when set
    bool CheckAttrs = false;          // compare the records with the scene's samplers
    sbr_data_sampler Colour{}, Normal{};
    uint64_t AttrChecked = 0, InteriorChecked = 0;
    std::vector<std::vector<uint8_t>> Visited, FarUsed;
    WalkResult R;

    explicit Walker(const sbr_svo& Scene) : S(Scene) {}

    bool Fail(const std::string& M)
    {
        if (R.Error.empty()) R.Error = M;
        return false;
    }

    WalkResult Run()
    {
        Visited.assign(S.Blocks.size(), {});
        FarUsed.assign(S.Blocks.size(), {});
        for (size_t B = 0; B < S.Blocks.size(); ++B)
        {
            Visited[B].assign(sbr::kEntriesPerBlock, 0);
            FarUsed[B].assign(S.Blocks[B]->FarPtrs.size(), 0);
        }
        if (S.Root.Blk >= S.Blocks.size() || S.Root.Slot >= S.Blocks[S.Root.Blk]->NextFreeSlot)
        {
            Fail("root outside the used slots");
            return R;
        }
        const int32_t Size = int32_t(1) << S.MaxDepth;
        AttrAgg Total;
        Visit(S.Root, 0, 0, 0, Size, 0, Total);
        if (!R.Error.empty()) return R;
        // Every used slot reachable exactly once, every far pointer used exactly once.
        uint64_t Used = 0, Far = 0;
        for (size_t B = 0; B < S.Blocks.size(); ++B)
        {
            const sbr::Block& Bk = *S.Blocks[B];
            if (Bk.NextFreeSlot > sbr::kEntriesPerBlock) Fail("NextFreeSlot beyond the block");
            Used += Bk.NextFreeSlot;
            for (uint32_t I = 0; I < Bk.NextFreeSlot && I < sbr::kEntriesPerBlock; ++I)
                if (!Visited[B][I]) Fail("block " + std::to_string(B) + " slot " + std::to_string(I) + " is unreachable");
            for (size_t F = 0; F < FarUsed[B].size(); ++F)
                if (FarUsed[B][F] != 1)
                    Fail("far pointer " + std::to_string(F) + " of block " + std::to_string(B) + " used " +
                         std::to_string(FarUsed[B][F]) + " times");
            Far += FarUsed[B].size();
        }
        if (Used != R.Nodes) Fail("used slots " + std::to_string(Used) + " != reachable nodes " + std::to_string(R.Nodes));
        if (Far != R.FarNodes) Fail("far pointer tables hold more entries than far nodes");
        if (CheckAttrs && S.AttrStride && Total.W > 0)
        {
            // The scene-level attribute (LOD at the root) is the mean of everything.
            CheckInterior(Total, S.RootAttr[0], S.RootAttr[1], "root");
        }
        return R;
    }

    void AddLeaf(int64_t X, int64_t Y, int64_t Z, int64_t Size, uint32_t Depth)
    {
        ++R.Leaves;
        R.Voxels += uint64_t(Size) * uint64_t(Size) * uint64_t(Size);
        if (Depth < S.MaxDepth) ++R.CoarseLeaves;
        R.MinLeafDepth = std::min(R.MinLeafDepth, Depth);
        R.MaxLeafDepth = std::max(R.MaxLeafDepth, Depth);
        const int64_t C[3] = {X, Y, Z};
        for (int A = 0; A < 3; ++A)
        {
            R.Min[A] = std::min(R.Min[A], C[A]);
            R.Max[A] = std::max(R.Max[A], C[A] + Size - 1);
        }
        if (Raster)
            for (int64_t K = Z; K < Z + Size; ++K)
                for (int64_t J = Y; J < Y + Size; ++J)
                    for (int64_t I = X; I < X + Size; ++I)
                    {
                        uint8_t& V = Raster->V[Raster->Idx(int(I), int(J), int(K))];
                        if (V) Fail("voxel painted twice");
                        V = 1;
                    }
    }

    const uint8_t* Record(sbr::NodeRef Ref, uint32_t Node, uint32_t Oct)
    {
        const sbr::Block& B = *S.Blocks[Ref.Blk];
        if (Ref.Slot / 8 >= B.GroupBase.size())
        {
            Fail("no record offset for a node");
            return nullptr;
        }
        uint32_t Occ = (Node & SBR_NODE_OCCUPIED_MASK) >> SBR_NODE_OCCUPIED_SHIFT;
        size_t Rank = size_t(Popc(Occ & ((1u << Oct) - 1u)));
        size_t Off = (size_t(sbr::FirstRecord(B, Ref.Slot)) + Rank) * S.AttrStride;
        if (Off + S.AttrStride > B.Records().size())
        {
            Fail("attribute record out of range");
            return nullptr;
        }
        return B.Records().data() + Off;
    }

    void ReadRecord(const uint8_t* Rec, uint32_t& Col, uint32_t& Nrm) const
    {
        Col = Nrm = 0;
        if (S.HasColour) std::memcpy(&Col, Rec + S.ColourOffset, 4);
        if (S.HasNormal) std::memcpy(&Nrm, Rec + S.NormalOffset, 4);
    }

    void CheckInterior(const AttrAgg& A, uint32_t Col, uint32_t Nrm, const char* What)
    {
        ++InteriorChecked;
        if (S.HasColour)
        {
            sbrv3 Got = SBR_UnpackColour(Col);
            const double G[3] = {Got.X, Got.Y, Got.Z};
            for (int K = 0; K < 3; ++K)
            {
                double Mean = A.C[K] / A.W;
                if (std::fabs(G[K] - Mean) > 0.5 / 255.0 + 1e-5)
                    Fail(std::string(What) + ": interior colour channel " + std::to_string(K) + " is " +
                         std::to_string(G[K]) + ", the weighted mean of the leaves below is " + std::to_string(Mean));
            }
        }
        if (S.HasNormal)
        {
            sbrv3 Got = SBR_UnpackNormal(Nrm);
            const double G[3] = {Got.X, Got.Y, Got.Z};
            double L = std::sqrt(A.N[0] * A.N[0] + A.N[1] * A.N[1] + A.N[2] * A.N[2]);
            double GL = std::sqrt(G[0] * G[0] + G[1] * G[1] + G[2] * G[2]);
            if (std::fabs(GL - 1) > 1e-5) Fail(std::string(What) + ": interior normal is not unit");
            if (L > 2e-3 * A.W) // clearly not a cancelling mix: must be the normalised mean
                for (int K = 0; K < 3; ++K)
                    if (std::fabs(G[K] - A.N[K] / L) > 2e-4)
                        Fail(std::string(What) + ": interior normal component " + std::to_string(K) + " is " +
                             std::to_string(G[K]) + ", the normalised mean is " + std::to_string(A.N[K] / L));
        }
    }

    // Visits the node at Ref, whose box is (X, Y, Z, Size) at depth Level.
    void Visit(sbr::NodeRef Ref, int64_t X, int64_t Y, int64_t Z, int64_t Size, uint32_t Level, AttrAgg& Out)
    {
        if (!R.Error.empty()) return;
        if (Ref.Blk >= S.Blocks.size()) { Fail("node in a block that does not exist"); return; }
        const sbr::Block& B = *S.Blocks[Ref.Blk];
        if (Ref.Slot >= B.NextFreeSlot) { Fail("node beyond its block's used slots"); return; }
        if (Visited[Ref.Blk][Ref.Slot]++) { Fail("node reached twice (shared or cyclic)"); return; }
        ++R.Nodes;
        const uint32_t N = B.Entries[Ref.Slot];
        const uint32_t Leaf = N & SBR_NODE_LEAF_MASK;
        const uint32_t Occ = (N & SBR_NODE_OCCUPIED_MASK) >> SBR_NODE_OCCUPIED_SHIFT;
        const uint32_t NonLeaf = Occ & ~Leaf & 0xFFu;
        if (Leaf & ~Occ) { Fail("leaf bits outside the occupied mask"); return; }
        if (Level > 0 && Occ == 0) { Fail("a stored non-root node is empty"); return; }
        if (Level + 1 == S.MaxDepth && NonLeaf) { Fail("non-leaf children at the deepest level"); return; }
        R.OccupiedOctants += uint64_t(Popc(Occ));
        R.NonLeafOctants += uint64_t(Popc(NonLeaf));
        const int64_t H = Size / 2;

        sbr::NodeRef First{0, 0};
        if (NonLeaf)
        {
            uint32_t Ptr = (N & SBR_NODE_CHILD_PTR_MASK) >> SBR_NODE_CHILD_PTR_SHIFT;
            if (N & SBR_NODE_FAR_BIT)
            {
                ++R.FarNodes;
                if (Ptr >= B.FarPtrs.size()) { Fail("far pointer index out of range"); return; }
                ++FarUsed[Ref.Blk][Ptr];
                First = sbr::NodeRef{B.FarPtrs[Ptr].BlkIndex, B.FarPtrs[Ptr].NodeOffset};
                // Far pointers only where they are needed.
                if (First.Blk == Ref.Blk) { Fail("far pointer to a child in the same block"); return; }
            }
            else
            {
                First = sbr::NodeRef{Ref.Blk, Ptr};
            }
            if (First.Blk >= S.Blocks.size()) { Fail("child block does not exist"); return; }
            // The sibling array lies inside one block's used slots.
            if (uint64_t(First.Slot) + uint64_t(Popc(NonLeaf)) > S.Blocks[First.Blk]->NextFreeSlot)
            {
                Fail("sibling array runs past its block's used slots (straddles a block?)");
                return;
            }
        }

        uint32_t K = 0; // rank among stored children
        for (uint32_t I = 0; I < 8; ++I)
        {
            if (!(Occ >> I & 1u)) continue;
            const int64_t CX = X + int64_t(I & 1) * H, CY = Y + int64_t(I >> 1 & 1) * H, CZ = Z + int64_t(I >> 2) * H;
            AttrAgg A;
            uint32_t Col = 0, Nrm = 0;
            const uint8_t* Rec = (CheckAttrs && S.AttrStride) ? Record(Ref, N, I) : nullptr;
            if (Rec)
            {
                if (S.Attr(Ref, I) != Rec) Fail("sbr_svo::Attr disagrees with the layout's record formula");
                ReadRecord(Rec, Col, Nrm);
            }
            if (Leaf >> I & 1u)
            {
                AddLeaf(CX, CY, CZ, H, Level + 1);
                if (Rec)
                {
                    const sbr_box Box{{int32_t(CX), int32_t(CY), int32_t(CZ)}, int32_t(H)};
                    const double W = double(H) * double(H) * double(H);
                    A.W = W;
                    ++AttrChecked;
                    if (Colour.SamplerFn)
                    {
                        uint32_t Want = SBR_PackColour(Colour.SamplerFn(Box, &S, Colour.UserData));
                        if (Col != Want) Fail("leaf colour differs from SBR_PackColour(sampler(leaf box))");
                        sbrv3 Q = SBR_UnpackColour(Col);
                        A.C[0] = W * Q.X; A.C[1] = W * Q.Y; A.C[2] = W * Q.Z;
                    }
                    if (Normal.SamplerFn)
                    {
                        uint32_t Want = SBR_PackNormal(Normal.SamplerFn(Box, &S, Normal.UserData));
                        if (Nrm != Want) Fail("leaf normal differs from SBR_PackNormal(sampler(leaf box))");
                        sbrv3 Q = SBR_UnpackNormal(Nrm);
                        A.N[0] = W * Q.X; A.N[1] = W * Q.Y; A.N[2] = W * Q.Z;
                    }
                }
            }
            else
            {
                sbr::NodeRef C{First.Blk, First.Slot + K};
                ++K;
                Visit(C, CX, CY, CZ, H, Level + 1, A);
                if (Rec && A.W > 0) CheckInterior(A, Col, Nrm, "interior octant");
            }
            Out.W += A.W;
            for (int J = 0; J < 3; ++J)
            {
                Out.C[J] += A.C[J];
                Out.N[J] += A.N[J];
            }
        }
    }
};

WalkResult WalkScene(const sbr_svo* S, Dense* Raster = nullptr)
{
    Walker W(*S);
    W.Raster = Raster;
    return W.Run();
}

// ---- the full comparison of a scene with a dense definition --------------------------------

struct CaseOptions
{
    bool ExactFull = false; // the sampler answers FULL for every fully occupied box
    bool CheckMinimal = true;
};

// Compares every voxel of S with Ref through SBR_QueryVoxel, then the stored tree with an own walk.
void CheckScene(const sbr_svo* S, const Dense& Ref, const CaseOptions& O, const std::string& Name)
{
    SCOPED_TRACE(Name);
    ASSERT_NE(S, nullptr);
    const int N = Ref.N;
    const Pyramid P(Ref);
    ASSERT_EQ(int(S->MaxDepth), P.Depth);

    uint64_t Wrong = 0, WrongDepth = 0, QueryCount = 0;
    for (int Z = 0; Z < N; ++Z)
        for (int Y = 0; Y < N; ++Y)
            for (int X = 0; X < N; ++X)
            {
                sbr_voxel_info I;
                if (SBR_QueryVoxel(S, sbr_ivec3{X, Y, Z}, &I) != SBR_OK)
                {
                    ADD_FAILURE() << "SBR_QueryVoxel failed: " << SBR_GetLastError();
                    return;
                }
                ++QueryCount;
                bool Want = Ref.At(X, Y, Z);
                if (bool(I.Occupied) != Want)
                {
                    if (++Wrong <= 5)
                        ADD_FAILURE() << "voxel (" << X << "," << Y << "," << Z << "): occupied " << I.Occupied
                                      << ", the definition says " << Want;
                    continue;
                }
                // The reported cell: aligned, holding the voxel, of the reported depth; empty
                // cells are the coarsest empty ones (pruning), leaves are never coarser than the
                // coarsest full cell and equal to it for exact samplers.
                int Size = N >> I.Depth;
                bool CellOk = I.Depth >= 1 && int(I.Depth) <= P.Depth && I.Leaf.Size == Size &&
                              I.Leaf.Min.X == (X & ~(Size - 1)) && I.Leaf.Min.Y == (Y & ~(Size - 1)) &&
                              I.Leaf.Min.Z == (Z & ~(Size - 1));
                int WantDepth = Want ? P.CoarsestFull(X, Y, Z) : P.CoarsestEmpty(X, Y, Z);
                bool DepthOk = Want ? (O.ExactFull ? int(I.Depth) == WantDepth : int(I.Depth) >= WantDepth)
                                    : int(I.Depth) == WantDepth;
                if (!CellOk || !DepthOk)
                {
                    if (++WrongDepth <= 5)
                        ADD_FAILURE() << "voxel (" << X << "," << Y << "," << Z << ") occupied " << Want << ": depth "
                                      << I.Depth << " cell (" << I.Leaf.Min.X << "," << I.Leaf.Min.Y << ","
                                      << I.Leaf.Min.Z << ")+" << I.Leaf.Size << ", expected depth " << WantDepth;
                }
            }
    EXPECT_EQ(Wrong, 0u) << "voxels whose occupancy differs from the definition";
    EXPECT_EQ(WrongDepth, 0u) << "voxels with a wrong leaf or empty cell";
    EXPECT_EQ(QueryCount, uint64_t(N) * N * N);

    EXPECT_EQ(SBR_ValidateScene(S), SBR_OK) << SBR_GetLastError();
    const sbr_scene_stats St = Stats(S);
    EXPECT_EQ(St.Voxels, Ref.Count);

    Dense Raster;
    Raster.N = N;
    Raster.V.assign(Ref.V.size(), 0);
    const WalkResult W = WalkScene(S, &Raster);
    ASSERT_TRUE(W.Error.empty()) << W.Error;
    EXPECT_TRUE(Raster.V == Ref.V) << "the leaves of the stored tree do not paint the reference grid";
    EXPECT_EQ(W.Voxels, Ref.Count);
    EXPECT_EQ(St.Nodes, W.Nodes);
    EXPECT_EQ(St.Nodes, W.NonLeafOctants + 1) << "nodes: the occupied non-leaf octants plus the root";
    EXPECT_EQ(St.Leaves, W.Leaves);
    EXPECT_EQ(St.Blocks, uint64_t(S->Blocks.size()));
    EXPECT_EQ(St.FarPtrs, W.FarNodes);
    if (Ref.Count)
        for (int A = 0; A < 3; ++A)
        {
            EXPECT_EQ(W.Min[A], Ref.Min[A]) << "bounding box min, axis " << A;
            EXPECT_EQ(W.Max[A], Ref.Max[A]) << "bounding box max, axis " << A;
        }
    if (O.ExactFull && O.CheckMinimal)
    {
        uint64_t Nodes, Leaves;
        P.MinimalCounts(Nodes, Leaves);
        EXPECT_EQ(W.Nodes, Nodes) << "not the minimal tree for an exact sampler";
        EXPECT_EQ(W.Leaves, Leaves) << "not the minimal tree for an exact sampler";
    }
}

// ---- the definitions ----------------------------------------------------------------------

// W1 (WORKLOADS.md), half-voxel units: u = 2i+1-N; occupied iff u^2+v^2+w^2 <= floor(81 N^2 / 100).
bool W1(int N, int X, int Y, int Z)
{
    int64_t U = 2 * int64_t(X) + 1 - N, V = 2 * int64_t(Y) + 1 - N, W = 2 * int64_t(Z) + 1 - N;
    return U * U + V * V + W * W <= (81 * int64_t(N) * N) / 100;
}

// W2, voxel units, centre N/2: minDist^2(c, box) <= floor(81 N^2 / 400) < maxDist^2(c, corners).
bool W2(int N, int X, int Y, int Z)
{
    const int64_t C = N / 2, R2 = (81 * int64_t(N) * N) / 400;
    int64_t Mn = 0, Mx = 0;
    for (int64_t V : {int64_t(X), int64_t(Y), int64_t(Z)})
    {
        int64_t D = C < V ? V - C : (C > V + 1 ? C - (V + 1) : 0);
        int64_t F = std::max(std::llabs(V - C), std::llabs(V + 1 - C));
        Mn += D * D;
        Mx += F * F;
    }
    return Mn <= R2 && R2 < Mx;
}

// sabre.h, solid sphere: the voxel centre within Radius of Centre.
bool SolidSphereDef(const sbr_sphere_params& P, int X, int Y, int Z)
{
    double Dx = X + 0.5 - P.Centre.X, Dy = Y + 0.5 - P.Centre.Y, Dz = Z + 0.5 - P.Centre.Z;
    return Dx * Dx + Dy * Dy + Dz * Dz <= P.Radius * P.Radius;
}

// Sphere shell with a thickness: the voxel's closed box meets the closed shell
// {Radius - Thickness <= |p - Centre| <= Radius}.
bool ThickShellDef(const sbr_sphere_params& P, int X, int Y, int Z)
{
    const double C[3] = {P.Centre.X, P.Centre.Y, P.Centre.Z};
    const int V[3] = {X, Y, Z};
    double Mn = 0, Mx = 0;
    for (int A = 0; A < 3; ++A)
    {
        double Lo = V[A], Hi = V[A] + 1.0;
        double D = C[A] < Lo ? Lo - C[A] : (C[A] > Hi ? C[A] - Hi : 0.0);
        double F = std::max(std::fabs(Lo - C[A]), std::fabs(Hi - C[A]));
        Mn += D * D;
        Mx += F * F;
    }
    double In = std::max(0.0, P.Radius - P.Thickness);
    return Mn <= P.Radius * P.Radius && Mx >= In * In;
}

bool BoxDef(const sbr_box_params& B, int X, int Y, int Z)
{
    return X >= B.Min.X && X < B.Max.X && Y >= B.Min.Y && Y < B.Max.Y && Z >= B.Min.Z && Z < B.Max.Z;
}

// sabre.h, terrain: y + 0.5 < h(x + 0.5, z + 0.5). The heights of an N x N scene, per column.
struct TerrainDef
{
    int N;
    std::vector<double> H;
    TerrainDef(const sbr_terrain_params& T, int Size) : N(Size), H(size_t(Size) * Size)
    {
        for (int Z = 0; Z < N; ++Z)
            for (int X = 0; X < N; ++X) H[size_t(Z) * N + X] = SBR_TerrainHeight(&T, X + 0.5, Z + 0.5);
    }
    bool operator()(int X, int Y, int Z) const { return Y + 0.5 < H[size_t(Z) * N + X]; }
};

sbr_scene_desc Desc(uint32_t Depth, sbr_shape_sampler Shape)
{
    sbr_scene_desc D{};
    D.MaxDepth = Depth;
    D.Shape = Shape;
    D.Threads = 2;
    return D;
}

sbr_sphere_params Centred(int N, double RadiusFrac)
{
    sbr_sphere_params P{};
    P.Centre = sbr_dvec3{N / 2.0, N / 2.0, N / 2.0};
    P.Radius = RadiusFrac * N;
    return P;
}

// The shape sampler without its 8-children function, so both classification paths are tested.
sbr_shape_sampler OnlySamplerFn(sbr_shape_sampler S)
{
    S.ChildrenFn = nullptr;
    return S;
}

// ---- a random-noise sampler written here ---------------------------------------------------
// Clumpy noise (occupied when a hash at one of three scales is below its threshold), so that
// fully occupied 2^3 and 4^3 boxes occur. Boxes are classified exactly by a summed-volume table;
// empty boxes are sometimes answered PARTIAL (pruning must remove them) and full boxes sometimes
// PARTIAL instead of FULL (so coarse leaves appear only where the sampler said FULL).
struct Noise
{
    int N = 0;
    uint64_t Seed = 0;
    double P0 = 0, P1 = 0, P2 = 0;
    double PartialIfEmpty = 0.3, FullIfFull = 0.7;
    std::vector<uint32_t> Sat; // (N+1)^3 prefix counts
    std::vector<uint8_t> Grid; // N^3 occupancy, x fastest
    mutable std::atomic<uint64_t> Calls{0}, Calls8{0}, SamplerBelowRoot{0};

    bool Occ(int X, int Y, int Z) const
    {
        return Unit01(HashBox(X >> 2, Y >> 2, Z >> 2, 2, Seed)) < P2 || Unit01(HashBox(X >> 1, Y >> 1, Z >> 1, 1, Seed)) < P1 ||
               Unit01(HashBox(X, Y, Z, 0, Seed)) < P0;
    }
    size_t SI(int X, int Y, int Z) const { return (size_t(Z) * (N + 1) + size_t(Y)) * (N + 1) + size_t(X); }
    bool At(int X, int Y, int Z) const { return Grid[(size_t(Z) * N + size_t(Y)) * N + size_t(X)] != 0; }
    void Prepare()
    {
        Grid.assign(size_t(N) * N * N, 0);
        for (int Z = 0; Z < N; ++Z)
            for (int Y = 0; Y < N; ++Y)
                for (int X = 0; X < N; ++X) Grid[(size_t(Z) * N + size_t(Y)) * N + size_t(X)] = Occ(X, Y, Z);
        Sat.assign(size_t(N + 1) * (N + 1) * (N + 1), 0);
        for (int Z = 1; Z <= N; ++Z)
            for (int Y = 1; Y <= N; ++Y)
                for (int X = 1; X <= N; ++X)
                    Sat[SI(X, Y, Z)] = uint32_t(At(X - 1, Y - 1, Z - 1)) + Sat[SI(X - 1, Y, Z)] + Sat[SI(X, Y - 1, Z)] +
                                       Sat[SI(X, Y, Z - 1)] - Sat[SI(X - 1, Y - 1, Z)] - Sat[SI(X - 1, Y, Z - 1)] -
                                       Sat[SI(X, Y - 1, Z - 1)] + Sat[SI(X - 1, Y - 1, Z - 1)];
    }
    int64_t Count(const sbr_box& B) const
    {
        const int X0 = B.Min.X, Y0 = B.Min.Y, Z0 = B.Min.Z, X1 = X0 + B.Size, Y1 = Y0 + B.Size, Z1 = Z0 + B.Size;
        return int64_t(Sat[SI(X1, Y1, Z1)]) - Sat[SI(X0, Y1, Z1)] - Sat[SI(X1, Y0, Z1)] - Sat[SI(X1, Y1, Z0)] +
               Sat[SI(X0, Y0, Z1)] + Sat[SI(X0, Y1, Z0)] + Sat[SI(X1, Y0, Z0)] - Sat[SI(X0, Y0, Z0)];
    }
    sbr_shape_class Classify(const sbr_box& B) const
    {
        const int64_t C = Count(B), Vol = int64_t(B.Size) * B.Size * B.Size;
        if (C == 0)
            return (B.Size >= 2 && Unit01(HashBox(B.Min.X, B.Min.Y, B.Min.Z, B.Size, Seed ^ 0x1111)) < PartialIfEmpty)
                       ? SBR_SHAPE_PARTIAL
                       : SBR_SHAPE_EMPTY;
        if (C == Vol)
            return Unit01(HashBox(B.Min.X, B.Min.Y, B.Min.Z, B.Size, Seed ^ 0x2222)) < FullIfFull ? SBR_SHAPE_FULL
                                                                                                  : SBR_SHAPE_PARTIAL;
        return SBR_SHAPE_PARTIAL;
    }
    static sbr_shape_class Fn(sbr_box B, const sbr_svo*, const void* U)
    {
        const Noise* P = static_cast<const Noise*>(U);
        ++P->Calls;
        if (B.Size < P->N) ++P->SamplerBelowRoot;
        return P->Classify(B);
    }
    static void Fn8(sbr_box B, const sbr_svo*, const void* U, uint8_t* Occ, uint8_t* Full)
    {
        const Noise* P = static_cast<const Noise*>(U);
        ++P->Calls8;
        const int32_t H = B.Size / 2;
        uint8_t O = 0, F = 0;
        for (uint32_t I = 0; I < 8; ++I)
        {
            sbr_box C{{B.Min.X + int32_t(I & 1) * H, B.Min.Y + int32_t(I >> 1 & 1) * H, B.Min.Z + int32_t(I >> 2) * H}, H};
            sbr_shape_class K = P->Classify(C);
            if (K != SBR_SHAPE_EMPTY) O |= uint8_t(1u << I);
            if (K == SBR_SHAPE_FULL) F |= uint8_t(1u << I);
        }
        *Occ = O;
        *Full = F;
    }
};

// Node and leaf counts of the tree the sampler's answers describe (the builder's contract:
// FULL boxes become leaves, PARTIAL boxes nodes, unless nothing inside is occupied).
template <typename C>
bool RefTree(const C& Classify, int64_t X, int64_t Y, int64_t Z, int64_t S, uint64_t& Nodes, uint64_t& Leaves)
{
    const int64_t H = S / 2;
    uint64_t N = 1, L = 0;
    bool Any = false;
    for (uint32_t I = 0; I < 8; ++I)
    {
        int64_t CX = X + int64_t(I & 1) * H, CY = Y + int64_t(I >> 1 & 1) * H, CZ = Z + int64_t(I >> 2) * H;
        sbr_shape_class K = Classify(sbr_box{{int32_t(CX), int32_t(CY), int32_t(CZ)}, int32_t(H)});
        if (K == SBR_SHAPE_EMPTY) continue;
        if (H == 1 || K == SBR_SHAPE_FULL)
        {
            ++L;
            Any = true;
        }
        else
        {
            uint64_t CN = 0, CL = 0;
            if (RefTree(Classify, CX, CY, CZ, H, CN, CL))
            {
                N += CN;
                L += CL;
                Any = true;
            }
        }
    }
    if (!Any) return false;
    Nodes += N;
    Leaves += L;
    return true;
}

// ---- 1. construction against dense grids ----------------------------------------------------

TEST(Construction, W1SolidSphereEveryDepth)
{
    for (uint32_t D = 1; D <= 8; ++D)
    {
        const int N = 1 << D;
        sbr_sphere_params P = Centred(N, 0.45);
        Dense Ref = MakeDense(N, [&](int X, int Y, int Z) { return W1(N, X, Y, Z); });
        CaseOptions O;
        O.ExactFull = true;
        auto S = Build(Desc(D, SBR_SolidSphereSampler(&P)));
        CheckScene(S.get(), Ref, O, "W1 d=" + std::to_string(D));
        if (D <= 7)
        {
            auto S1 = Build(Desc(D, OnlySamplerFn(SBR_SolidSphereSampler(&P))));
            CheckScene(S1.get(), Ref, O, "W1 SamplerFn only d=" + std::to_string(D));
        }
        if (D >= 3)
        {
            // Solid interiors are coarse leaves; the centre cell of side N/4 is entirely inside.
            EXPECT_EQ(Query(S.get(), N / 2, N / 2, N / 2).Depth, 2u) << "d=" << D;
        }
    }
}

TEST(Construction, SolidSphereOffCentre)
{
    for (uint32_t D = 1; D <= 7; ++D)
    {
        const int N = 1 << D;
        sbr_sphere_params P{};
        P.Centre = sbr_dvec3{0.4 * N + 0.1, 0.55 * N, 0.6 * N - 0.3};
        P.Radius = 0.33 * N + 0.2;
        Dense Ref = MakeDense(N, [&](int X, int Y, int Z) { return SolidSphereDef(P, X, Y, Z); });
        CaseOptions O;
        O.ExactFull = true;
        CheckScene(Build(Desc(D, SBR_SolidSphereSampler(&P))).get(), Ref, O, "off-centre sphere d=" + std::to_string(D));
        CheckScene(Build(Desc(D, OnlySamplerFn(SBR_SolidSphereSampler(&P)))).get(), Ref, O,
                   "off-centre sphere SamplerFn only d=" + std::to_string(D));
    }
}

TEST(Construction, W2SphereShellEveryDepth)
{
    for (uint32_t D = 1; D <= 8; ++D)
    {
        const int N = 1 << D;
        sbr_sphere_params P = Centred(N, 0.45);
        Dense Ref = MakeDense(N, [&](int X, int Y, int Z) { return W2(N, X, Y, Z); });
        CaseOptions O;
        auto S = Build(Desc(D, SBR_SphereShellSampler(&P)));
        CheckScene(S.get(), Ref, O, "W2 d=" + std::to_string(D));
        if (D <= 7)
            CheckScene(Build(Desc(D, OnlySamplerFn(SBR_SphereShellSampler(&P)))).get(), Ref, O,
                       "W2 SamplerFn only d=" + std::to_string(D));
        // Without a thickness the shell has no coarse leaves.
        EXPECT_EQ(WalkScene(S.get()).CoarseLeaves, 0u);
    }
}

TEST(Construction, ThickShellEveryDepth)
{
    for (uint32_t D = 1; D <= 7; ++D)
    {
        const int N = 1 << D;
        sbr_sphere_params P{};
        P.Centre = sbr_dvec3{0.47 * N, 0.52 * N, 0.5 * N + 0.25};
        P.Radius = 0.4 * N;
        P.Thickness = 0.15 * N;
        Dense Ref = MakeDense(N, [&](int X, int Y, int Z) { return ThickShellDef(P, X, Y, Z); });
        CaseOptions O;
        auto S = Build(Desc(D, SBR_SphereShellSampler(&P)));
        CheckScene(S.get(), Ref, O, "thick shell d=" + std::to_string(D));
        CheckScene(Build(Desc(D, OnlySamplerFn(SBR_SphereShellSampler(&P)))).get(), Ref, O,
                   "thick shell SamplerFn only d=" + std::to_string(D));
        if (D == 7) { EXPECT_GT(WalkScene(S.get()).CoarseLeaves, 0u) << "a thick shell has coarse leaves"; }
        // Thicker than the radius: the whole ball (every voxel box meeting it).
        sbr_sphere_params Ball = P;
        Ball.Thickness = 2 * P.Radius;
        Dense RefBall = MakeDense(N, [&](int X, int Y, int Z) { return ThickShellDef(Ball, X, Y, Z); });
        CheckScene(Build(Desc(D, SBR_SphereShellSampler(&Ball))).get(), RefBall, O, "ball shell d=" + std::to_string(D));
    }
}

TEST(Construction, BoxEveryDepth)
{
    for (uint32_t D = 1; D <= 7; ++D)
    {
        const int N = 1 << D;
        // One box inside the scene at odd offsets, one clipped by the scene on several sides.
        const sbr_box_params Boxes[2] = {
            {{N / 5, N / 3, N / 7}, {N - N / 4, N - N / 9, N / 2 + 1}, {0, 0, 0}},
            {{-3, N / 2, -1}, {N / 2 + 1, N + 5, N}, {0, 0, 0}},
        };
        for (const sbr_box_params& B : Boxes)
        {
            Dense Ref = MakeDense(N, [&](int X, int Y, int Z) { return BoxDef(B, X, Y, Z); });
            CaseOptions O;
            O.ExactFull = true;
            CheckScene(Build(Desc(D, SBR_BoxSampler(&B))).get(), Ref, O, "box d=" + std::to_string(D));
        }
    }
}

TEST(Construction, TerrainEveryDepth)
{
    for (uint32_t D = 1; D <= 7; ++D)
    {
        const int N = 1 << D;
        sbr_terrain_params T{};
        T.Seed = 7;
        T.SceneSize = uint32_t(N);
        Dense Ref = MakeDense(N, TerrainDef(T, N));
        CaseOptions O;
        auto S = Build(Desc(D, SBR_TerrainSampler(&T)));
        CheckScene(S.get(), Ref, O, "terrain d=" + std::to_string(D));
        CheckScene(Build(Desc(D, OnlySamplerFn(SBR_TerrainSampler(&T)))).get(), Ref, O,
                   "terrain SamplerFn only d=" + std::to_string(D));
        // Rougher, higher terrain with its own parameters.
        sbr_terrain_params T2{};
        T2.Seed = 12345;
        T2.SceneSize = uint32_t(N);
        T2.BaseHeight = 0.5 * N;
        T2.Amplitude = 0.4 * N;
        T2.Wavelength = 0.3 * N;
        T2.Octaves = 3;
        Dense Ref2 = MakeDense(N, TerrainDef(T2, N));
        CheckScene(Build(Desc(D, SBR_TerrainSampler(&T2))).get(), Ref2, O, "rough terrain d=" + std::to_string(D));
        if (D == 7) { EXPECT_GT(WalkScene(S.get()).CoarseLeaves, 0u) << "the ground below the surface is coarse"; }
    }
}

void NoiseCase(uint32_t D, uint64_t Seed, double P0, double P1, double P2)
{
    const int N = 1 << D;
    Noise Nz;
    Nz.N = N;
    Nz.Seed = Seed;
    Nz.P0 = P0;
    Nz.P1 = P1;
    Nz.P2 = P2;
    Nz.Prepare();
    Dense Ref = MakeDense(N, [&](int X, int Y, int Z) { return Nz.At(X, Y, Z); });
    const bool RootEmpty = Nz.Classify(sbr_box{{0, 0, 0}, N}) == SBR_SHAPE_EMPTY;
    // Exactly the tree the sampler's answers describe: pruned empties, leaves where it said FULL.
    uint64_t Nodes = 1, Leaves = 0;
    if (!RootEmpty)
    {
        uint64_t RN = 0, RL = 0;
        auto Cls = [&](const sbr_box& B) { return Nz.Classify(B); };
        if (RefTree(Cls, 0, 0, 0, N, RN, RL))
        {
            Nodes = RN;
            Leaves = RL;
        }
    }
    for (bool Children : {false, true})
    {
        const std::string Name = "noise d=" + std::to_string(D) + " seed " + std::to_string(Seed) +
                                 (Children ? " ChildrenFn" : " SamplerFn");
        Nz.Calls = 0;
        Nz.Calls8 = 0;
        Nz.SamplerBelowRoot = 0;
        sbr_shape_sampler Sh{Noise::Fn, Children ? Noise::Fn8 : nullptr, &Nz};
        auto S = Build(Desc(D, Sh));
        CaseOptions O;
        CheckScene(S.get(), Ref, O, Name);
        SCOPED_TRACE(Name);
        if (Children)
        {
            if (!RootEmpty) { EXPECT_GT(Nz.Calls8.load(), 0u); }
            EXPECT_EQ(Nz.SamplerBelowRoot.load(), 0u) << "ChildrenFn is set: SamplerFn is for the root only";
        }
        else
        {
            EXPECT_EQ(Nz.Calls8.load(), 0u);
        }
        const WalkResult W = WalkScene(S.get());
        EXPECT_EQ(W.Nodes, Nodes);
        EXPECT_EQ(W.Leaves, Leaves);
        if (D >= 4 && P2 > 0) { EXPECT_GT(W.CoarseLeaves, 0u); }
    }
}

TEST(Construction, NoiseSamplerEveryDepth)
{
    for (uint32_t D = 1; D <= 7; ++D)
    {
        if (D <= 6) NoiseCase(D, 100 + D, 0.08, 0.05, 0.05); // sparse
        if (D <= 6) NoiseCase(D, 200 + D, 0.5, 0.0, 0.0);    // uniform, p = 1/2
        NoiseCase(D, 300 + D, 0.3, 0.4, 0.5);                // dense and clumpy
    }
}

TEST(Construction, EmptyAndFullScenes)
{
    for (uint32_t D : {1u, 3u, 5u, 6u})
    {
        const int N = 1 << D;
        Noise Empty;
        Empty.N = N;
        Empty.PartialIfEmpty = 1.0; // PARTIAL everywhere, nothing occupied: everything is pruned
        Empty.Prepare();
        auto S = Build(Desc(D, sbr_shape_sampler{Noise::Fn, nullptr, &Empty}));
        ASSERT_TRUE(S);
        sbr_scene_stats St = Stats(S.get());
        EXPECT_EQ(St.Nodes, 1u);
        EXPECT_EQ(St.Leaves, 0u);
        EXPECT_EQ(St.Voxels, 0u);
        EXPECT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << SBR_GetLastError();
        EXPECT_EQ(Query(S.get(), N - 1, 0, N / 2).Occupied, 0u);
        EXPECT_EQ(Query(S.get(), N - 1, 0, N / 2).Depth, 1u);

        Noise Full;
        Full.N = N;
        Full.P0 = 2.0; // every voxel
        Full.FullIfFull = 1.0;
        Full.Prepare();
        auto F = Build(Desc(D, sbr_shape_sampler{Noise::Fn, nullptr, &Full}));
        ASSERT_TRUE(F);
        St = Stats(F.get());
        EXPECT_EQ(St.Nodes, 1u) << "a full scene is the root with 8 coarse leaves";
        EXPECT_EQ(St.Leaves, 8u);
        EXPECT_EQ(St.Voxels, uint64_t(N) * N * N);
        EXPECT_EQ(Query(F.get(), N - 1, N - 1, N - 1).Depth, 1u);
    }
}

// Published exact counts (WORKLOADS.md, peers/openvdb/RESULTS.md).
TEST(Construction, PublishedWorkloadCounts)
{
    struct Case
    {
        bool Shell;
        uint32_t D;
        uint64_t Voxels;
    } Cases[] = {{false, 8, 6403448ull}, {false, 10, 409850920ull}, {true, 8, 250136ull}, {true, 10, 4002416ull}};
    for (const Case& C : Cases)
    {
        const int N = 1 << C.D;
        sbr_sphere_params P = Centred(N, 0.45);
        auto S = Build(Desc(C.D, C.Shell ? SBR_SphereShellSampler(&P) : SBR_SolidSphereSampler(&P)));
        ASSERT_TRUE(S);
        EXPECT_EQ(Stats(S.get()).Voxels, C.Voxels) << (C.Shell ? "W2" : "W1") << " d=" << C.D;
        EXPECT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << SBR_GetLastError();
    }
    // And this file's own integer form agrees with the published W1 count at d = 10.
    const int64_t N = 1024, Lim = 81 * N * N / 100;
    uint64_t Count = 0;
    for (int64_t U = 1 - N; U < N; U += 2)
        for (int64_t V = 1 - N; V < N; V += 2)
        {
            int64_t Rest = Lim - U * U - V * V;
            if (Rest < 0) continue;
            int64_t W = int64_t(std::sqrt(double(Rest)));
            while (W * W > Rest) --W;
            while ((W + 1) * (W + 1) <= Rest) ++W;
            // odd w with |w| <= W and |w| <= N - 1
            W = std::min<int64_t>(W, N - 1);
            Count += uint64_t(W >= 1 ? 2 * ((W + 1) / 2) : 0);
        }
    EXPECT_EQ(Count, 409850920ull);
}

// ---- 2. structure ---------------------------------------------------------------------------

// ---- change tracking ranges --------------------------------------------------------------

// DirtyRanges against a brute force: a bitmap of every slot written since the last Clear, and the
// policy scene.h states done the plain way (sort, join what overlaps or touches, then while there
// are too many ranges join the first pair with the smallest gap).
struct ReferenceRanges
{
    std::vector<std::pair<uint32_t, uint32_t>> V;
    void Add(uint32_t Lo, uint32_t Hi)
    {
        if (Lo >= Hi) return;
        V.emplace_back(Lo, Hi);
        std::sort(V.begin(), V.end());
        std::vector<std::pair<uint32_t, uint32_t>> Out;
        for (const auto& R : V)
            if (!Out.empty() && R.first <= Out.back().second) Out.back().second = std::max(Out.back().second, R.second);
            else Out.push_back(R);
        while (Out.size() > sbr::DirtyRanges::kMax)
        {
            size_t Best = 0;
            for (size_t K = 1; K + 1 < Out.size(); ++K)
                if (Out[K + 1].first - Out[K].second < Out[Best + 1].first - Out[Best].second) Best = K;
            Out[Best].second = Out[Best + 1].second;
            Out.erase(Out.begin() + std::ptrdiff_t(Best) + 1);
        }
        V = Out;
    }
};

void CheckRanges(const sbr::DirtyRanges& D, const ReferenceRanges& Ref, const std::vector<uint8_t>& Written, bool Full,
                 const std::string& Where)
{
    ASSERT_LE(D.Count, sbr::DirtyRanges::kMax) << Where;
    ASSERT_EQ(D.Count, Ref.V.size()) << Where;
    for (uint32_t K = 0; K < D.Count; ++K)
    {
        ASSERT_LT(D.R[K].Lo, D.R[K].Hi) << Where << " range " << K;
        if (K)
        {
            ASSERT_LT(D.R[K - 1].Hi, D.R[K].Lo) << Where << " ranges " << K - 1 << ", " << K << " overlap or touch";
        }
        ASSERT_EQ(D.R[K].Lo, Ref.V[K].first) << Where << " range " << K;
        ASSERT_EQ(D.R[K].Hi, Ref.V[K].second) << Where << " range " << K;
        // Joined ranges only take in the gaps between writes: both ends are written slots.
        ASSERT_TRUE(Written[D.R[K].Lo] && Written[D.R[K].Hi - 1]) << Where << " range " << K;
    }
    if (!Full) return;
    uint32_t K = 0;
    for (uint32_t I = 0; I < Written.size(); ++I)
    {
        while (K < D.Count && D.R[K].Hi <= I) ++K;
        if (Written[I])
        {
            ASSERT_TRUE(K < D.Count && D.R[K].Lo <= I) << Where << " slot " << I << " written but not listed";
        }
    }
}

TEST(DirtyRanges, MatchSmallestGapMergeAndCoverEveryWrite)
{
    struct Pattern
    {
        const char* Name;
        uint32_t Universe, MaxLen;
        uint32_t AppendPercent, BigPercent; // runs taken at the end; long ranges that swallow others
    };
    const Pattern Patterns[] = {
        {"single slots, small array (equal gaps)", 64, 1, 0, 0},
        {"single slots", 4096, 1, 0, 0},
        {"short runs", 2048, 40, 0, 0},
        {"in place and appended", 8192, 8, 40, 0},
        {"with long ranges", 4096, 6, 10, 3},
    };
    uint64_t Seed = 0x9E3779B97F4A7C15ull;
    auto Next = [&](uint32_t M) {
        Seed ^= Seed << 13;
        Seed ^= Seed >> 7;
        Seed ^= Seed << 17;
        return uint32_t((Seed >> 11) % M);
    };
    for (const Pattern& P : Patterns)
    {
        sbr::DirtyRanges D;
        ReferenceRanges Ref;
        std::vector<uint8_t> Written(P.Universe, 0);
        uint32_t End = 0; // the end of the "array", where appended runs go
        for (uint32_t Step = 0; Step < 20000; ++Step)
        {
            if (Next(500) == 0) // SBR_TakeChanges
            {
                D.Clear();
                Ref.V.clear();
                std::fill(Written.begin(), Written.end(), 0);
            }
            uint32_t Lo, Len;
            const uint32_t Kind = Next(100);
            if (Kind < P.AppendPercent)
            {
                Len = 1 + Next(P.MaxLen);
                if (End + Len > P.Universe) End = 0;
                Lo = End;
                End += Len;
            }
            else if (Kind < P.AppendPercent + P.BigPercent)
            {
                Len = 1 + Next(P.Universe / 4);
                Lo = Next(P.Universe - Len + 1);
            }
            else
            {
                Len = 1 + Next(P.MaxLen);
                Lo = Next(P.Universe - Len + 1);
            }
            if (Next(50) == 0) Len = 0; // empty ranges are ignored
            D.Add(Lo, Lo + Len);
            Ref.Add(Lo, Lo + Len);
            for (uint32_t I = Lo; I < Lo + Len; ++I) Written[I] = 1;
            const std::string Where = std::string(P.Name) + ", step " + std::to_string(Step);
            CheckRanges(D, Ref, Written, Step % 61 == 0, Where);
            if (HasFatalFailure()) return;
            for (uint32_t I = Lo; I < Lo + Len; ++I)
            {
                bool Listed = false;
                for (uint32_t K = 0; K < D.Count; ++K) Listed |= D.R[K].Lo <= I && I < D.R[K].Hi;
                ASSERT_TRUE(Listed) << Where << ": slot " << I << " just written is not listed";
            }
        }
        CheckRanges(D, Ref, Written, true, std::string(P.Name) + ", end");
        if (HasFatalFailure()) return;
    }
}

TEST(Structure, EntriesPerBlockMatchesLibrary)
{
    sbr_box_params B{{0, 0, 0}, {3, 3, 3}, {0, 0, 0}};
    auto S = Build(Desc(3, SBR_BoxSampler(&B)));
    ASSERT_TRUE(S);
    sbr_scene_info I{};
    ASSERT_EQ(SBR_GetSceneInfo(S.get(), &I), SBR_OK);
    // The white-box view of this file must be the library's layout.
    EXPECT_EQ(I.EntriesPerBlock, uint32_t(SVO_ENTRIES_PER_BLOCK));
    EXPECT_EQ(sbr::kEntriesPerBlock, uint32_t(SVO_ENTRIES_PER_BLOCK));
}

TEST(Structure, BlocksAndFarPointers)
{
    // A scene with many more nodes than a 64-entry block: the walk checks that sibling arrays
    // stay in one block and that far pointers are used exactly for children in other blocks.
    const uint32_t D = 8;
    const int N = 1 << D;
    sbr_sphere_params P = Centred(N, 0.45);
    auto S = Build(Desc(D, SBR_SphereShellSampler(&P)));
    ASSERT_TRUE(S);
    const WalkResult W = WalkScene(S.get());
    ASSERT_TRUE(W.Error.empty()) << W.Error;
    const sbr_scene_stats St = Stats(S.get());
    EXPECT_EQ(St.Nodes, W.Nodes);
    EXPECT_EQ(St.FarPtrs, W.FarNodes);
    // Blocks are filled: no more blocks than needed with arrays of at most 8 nodes.
    const uint64_t Minimum = (W.Nodes + sbr::kEntriesPerBlock - 1) / sbr::kEntriesPerBlock;
    EXPECT_GE(St.Blocks, Minimum);
    EXPECT_LE(St.Blocks, (W.Nodes + (sbr::kEntriesPerBlock - 7) - 1) / (sbr::kEntriesPerBlock - 7));
    if (sbr::kEntriesPerBlock <= 64)
    {
        EXPECT_GT(W.FarNodes, 0u) << "64-entry blocks: far pointers must occur";
        EXPECT_GT(St.Blocks, 100u);
    }
    if (W.Nodes <= sbr::kEntriesPerBlock)
    {
        EXPECT_EQ(St.Blocks, 1u);
        EXPECT_EQ(W.FarNodes, 0u) << "everything in one block: no far pointer is needed";
    }
}

// Leaf and node counts of the minimal octree of a box [Lo, Hi) clipped to [0, 2^D)^3.
void BoxTree(const sbr_box_params& B, int64_t X, int64_t Y, int64_t Z, int64_t S, uint64_t& Nodes, uint64_t& Leaves)
{
    auto Cls = [&](const sbr_box& C) {
        const int64_t M[3] = {C.Min.X, C.Min.Y, C.Min.Z}, Lo[3] = {B.Min.X, B.Min.Y, B.Min.Z},
                      Hi[3] = {B.Max.X, B.Max.Y, B.Max.Z};
        bool Full = true;
        for (int A = 0; A < 3; ++A)
        {
            int64_t A0 = std::max(M[A], Lo[A]), A1 = std::min(M[A] + C.Size, Hi[A]);
            if (A0 >= A1) return SBR_SHAPE_EMPTY;
            Full = Full && A0 == M[A] && A1 == M[A] + C.Size;
        }
        return Full ? SBR_SHAPE_FULL : SBR_SHAPE_PARTIAL;
    };
    uint64_t N = 0, L = 0;
    if (RefTree(Cls, X, Y, Z, S, N, L))
    {
        Nodes = N;
        Leaves = L;
    }
    else
    {
        Nodes = 1;
        Leaves = 0;
    }
}

TEST(Structure, AlignedBoxIsOneLeaf)
{
    const uint32_t D = 7;
    sbr_box_params B{{32, 0, 32}, {64, 32, 64}, {0, 0, 0}}; // the depth-2 cell at (1, 0, 1)
    auto S = Build(Desc(D, SBR_BoxSampler(&B)));
    ASSERT_TRUE(S);
    sbr_scene_stats St = Stats(S.get());
    EXPECT_EQ(St.Leaves, 1u);
    EXPECT_EQ(St.Nodes, 2u); // the root and the depth-1 node holding the leaf
    EXPECT_EQ(St.Voxels, 32u * 32u * 32u);
    sbr_voxel_info I = Query(S.get(), 40, 10, 63);
    EXPECT_EQ(I.Occupied, 1u);
    EXPECT_EQ(I.Depth, 2u);
    EXPECT_EQ(I.Leaf.Size, 32);
    EXPECT_EQ(I.Leaf.Min.X, 32);
    EXPECT_EQ(I.Leaf.Min.Y, 0);
    EXPECT_EQ(I.Leaf.Min.Z, 32);
    EXPECT_EQ(Query(S.get(), 31, 10, 40).Occupied, 0u);
    EXPECT_EQ(Query(S.get(), 40, 32, 40).Occupied, 0u);

    // A box of 8 aligned cells of side 16 not forming one cell: 8 leaves.
    sbr_box_params B2{{16, 16, 16}, {48, 48, 48}, {0, 0, 0}};
    auto S2 = Build(Desc(D, SBR_BoxSampler(&B2)));
    ASSERT_TRUE(S2);
    uint64_t Nodes, Leaves;
    BoxTree(B2, 0, 0, 0, 128, Nodes, Leaves);
    EXPECT_EQ(Leaves, 8u);
    EXPECT_EQ(Stats(S2.get()).Leaves, Leaves);
    EXPECT_EQ(Stats(S2.get()).Nodes, Nodes);
}

TEST(Structure, UnalignedBoxesAreMinimal)
{
    uint64_t Rng = 99;
    for (int T = 0; T < 40; ++T)
    {
        const uint32_t D = 3 + uint32_t(T % 6); // up to depth 8
        const int N = 1 << D;
        sbr_box_params B{};
        int32_t* Lo[3] = {&B.Min.X, &B.Min.Y, &B.Min.Z};
        int32_t* Hi[3] = {&B.Max.X, &B.Max.Y, &B.Max.Z};
        for (int A = 0; A < 3; ++A)
        {
            int64_t U = int64_t(Mix64(Rng++) % uint64_t(N + 4)) - 2, V = int64_t(Mix64(Rng++) % uint64_t(N + 4)) - 2;
            *Lo[A] = int32_t(std::min(U, V));
            *Hi[A] = int32_t(std::max(U, V) + 1);
        }
        auto S = Build(Desc(D, SBR_BoxSampler(&B)));
        ASSERT_TRUE(S);
        uint64_t Nodes, Leaves;
        BoxTree(B, 0, 0, 0, N, Nodes, Leaves);
        sbr_scene_stats St = Stats(S.get());
        EXPECT_EQ(St.Nodes, Nodes) << "case " << T;
        EXPECT_EQ(St.Leaves, Leaves) << "case " << T;
        uint64_t Vol = 1;
        for (int A = 0; A < 3; ++A) Vol *= uint64_t(std::max(0, std::min(*Hi[A], N) - std::max(*Lo[A], 0)));
        EXPECT_EQ(St.Voxels, Vol) << "case " << T;
        const WalkResult W = WalkScene(S.get());
        EXPECT_TRUE(W.Error.empty()) << W.Error;
    }
}

// ---- 3. attributes ---------------------------------------------------------------------------

sbrv3 HashColour(sbr_box B, const sbr_svo*, const void* U)
{
    uint64_t H = HashBox(B.Min.X, B.Min.Y, B.Min.Z, B.Size, uint64_t(reinterpret_cast<uintptr_t>(U)) ^ 77);
    return sbrv3{float((H & 0xFFFF) / 65535.0), float((H >> 16 & 0xFFFF) / 65535.0), float((H >> 32 & 0xFFFF) / 65535.0)};
}

sbrv3 RandomUnit(uint64_t H)
{
    double Z = 2 * Unit01(Mix64(H)) - 1, A = 2 * 3.14159265358979323846 * Unit01(Mix64(H ^ 0xABCDEF));
    double R = std::sqrt(std::max(0.0, 1 - Z * Z));
    return sbrv3{float(R * std::cos(A)), float(R * std::sin(A)), float(Z)};
}

// Mostly a smooth field (so interior means are well defined) with a random perturbation.
sbrv3 HashNormal(sbr_box B, const sbr_svo*, const void*)
{
    sbrv3 R = RandomUnit(HashBox(B.Min.X, B.Min.Y, B.Min.Z, B.Size, 5));
    double X = 0.6 + 0.5 * R.X, Y = -0.3 + 0.5 * R.Y, Z = 0.2 + 0.5 * R.Z;
    double L = std::sqrt(X * X + Y * Y + Z * Z);
    return sbrv3{float(X / L), float(Y / L), float(Z / L)};
}

// Walks with attribute checks; also compares SBR_QueryVoxel's attributes with the leaf records.
void CheckAttributes(const sbr_svo* S, sbr_data_sampler Colour, sbr_data_sampler Normal, const std::string& Name)
{
    SCOPED_TRACE(Name);
    Walker W(*S);
    W.CheckAttrs = true;
    W.Colour = Colour;
    W.Normal = Normal;
    const WalkResult R = W.Run();
    ASSERT_TRUE(R.Error.empty()) << R.Error;
    EXPECT_EQ(W.AttrChecked, R.Leaves);
    EXPECT_GT(W.InteriorChecked, 0u);
    const sbr_scene_stats St = Stats(S);
    const uint64_t Raw = R.OccupiedOctants * S->AttrStride;
    EXPECT_GT(St.AttributeBytes, 0u);
    EXPECT_LE(double(St.AttributeBytes), 1.5 * double(Raw)) << "attribute memory vs raw record bytes";
    EXPECT_EQ(SBR_ValidateScene(S), SBR_OK) << SBR_GetLastError();

    // Point queries return the leaf's record.
    const int N = 1 << S->MaxDepth;
    const int Step = std::max(1, N / 32);
    uint64_t Bad = 0;
    for (int Z = 0; Z < N; Z += Step)
        for (int Y = 0; Y < N; Y += Step)
            for (int X = 0; X < N; X += Step)
            {
                sbr_voxel_info I = Query(S, X, Y, Z);
                if (!I.Occupied)
                {
                    if (I.Colour != 0 || I.Normal.X != 0 || I.Normal.Y != 0 || I.Normal.Z != 0) ++Bad;
                    continue;
                }
                uint32_t WantC = Colour.SamplerFn ? SBR_PackColour(Colour.SamplerFn(I.Leaf, S, Colour.UserData)) : 0u;
                if (I.Colour != WantC) ++Bad;
                if (Normal.SamplerFn)
                {
                    sbrv3 Want = SBR_UnpackNormal(SBR_PackNormal(Normal.SamplerFn(I.Leaf, S, Normal.UserData)));
                    if (std::fabs(Want.X - I.Normal.X) > 1e-6 || std::fabs(Want.Y - I.Normal.Y) > 1e-6 ||
                        std::fabs(Want.Z - I.Normal.Z) > 1e-6)
                        ++Bad;
                }
                else if (I.Normal.X != 0 || I.Normal.Y != 0 || I.Normal.Z != 0)
                    ++Bad;
            }
    EXPECT_EQ(Bad, 0u) << "voxels whose queried attributes differ from their leaf's sampler values";
}

TEST(Attributes, LeavesAndInteriorMeans)
{
    for (uint32_t D : {2u, 4u, 6u})
    {
        const int N = 1 << D;
        sbr_sphere_params P = Centred(N, 0.45);
        sbr_scene_desc Dc = Desc(D, SBR_SolidSphereSampler(&P));
        Dc.Colour = SBR_SphereColourSampler(&P);
        Dc.Normal = SBR_SphereNormalSampler(&P);
        auto S = Build(Dc);
        ASSERT_TRUE(S);
        CheckAttributes(S.get(), Dc.Colour, Dc.Normal, "solid sphere d=" + std::to_string(D));

        Dc.Shape = SBR_SphereShellSampler(&P);
        auto S2 = Build(Dc);
        CheckAttributes(S2.get(), Dc.Colour, Dc.Normal, "shell d=" + std::to_string(D));

        // Own samplers, colour only and normal only (other record strides and offsets).
        sbr_terrain_params T{};
        T.Seed = 3;
        T.SceneSize = uint32_t(N);
        sbr_scene_desc Dt = Desc(D, SBR_TerrainSampler(&T));
        Dt.Colour = sbr_data_sampler{HashColour, reinterpret_cast<const void*>(uintptr_t(D))};
        Dt.Normal = sbr_data_sampler{HashNormal, nullptr};
        CheckAttributes(Build(Dt).get(), Dt.Colour, Dt.Normal, "terrain, hash attributes d=" + std::to_string(D));
        sbr_scene_desc Dc1 = Dt;
        Dc1.Normal = sbr_data_sampler{};
        CheckAttributes(Build(Dc1).get(), Dc1.Colour, Dc1.Normal, "colour only d=" + std::to_string(D));
        sbr_scene_desc Dn1 = Dt;
        Dn1.Colour = sbr_data_sampler{};
        CheckAttributes(Build(Dn1).get(), Dn1.Colour, Dn1.Normal, "normal only d=" + std::to_string(D));

        // Terrain's own attribute samplers.
        sbr_scene_desc Dtt = Desc(D, SBR_TerrainSampler(&T));
        Dtt.Colour = SBR_TerrainColourSampler(&T);
        Dtt.Normal = SBR_TerrainNormalSampler(&T);
        CheckAttributes(Build(Dtt).get(), Dtt.Colour, Dtt.Normal, "terrain samplers d=" + std::to_string(D));

        // Box with colour and face normals (coarse leaves carry attributes too).
        sbr_box_params B{{1, 0, N / 4}, {N - 1, N / 2 + 1, N}, {0.25f, 0.5f, 0.75f}};
        sbr_scene_desc Db = Desc(D, SBR_BoxSampler(&B));
        Db.Colour = SBR_BoxColourSampler(&B);
        Db.Normal = SBR_BoxNormalSampler(&B);
        CheckAttributes(Build(Db).get(), Db.Colour, Db.Normal, "box d=" + std::to_string(D));

        // Own noise shape (coarse leaves where it said FULL, pruned PARTIAL boxes) with own samplers.
        Noise Nz;
        Nz.N = N;
        Nz.Seed = 77 + D;
        Nz.P0 = 0.2;
        Nz.P1 = 0.3;
        Nz.P2 = 0.4;
        Nz.Prepare();
        sbr_scene_desc Dz = Desc(D, sbr_shape_sampler{Noise::Fn, Noise::Fn8, &Nz});
        Dz.Colour = Dt.Colour;
        Dz.Normal = Dt.Normal;
        CheckAttributes(Build(Dz).get(), Dz.Colour, Dz.Normal, "noise, hash attributes d=" + std::to_string(D));
    }
}

// The rank directory (core/scene.h) against an independent reference: a block's records follow
// one another in slot order (the builder's order), so the record of (slot s, octant i) is the
// number of occupied octants of the slots before s plus i's rank in the node. Every reachable
// (node, octant) of built, loaded and compacted scenes of every kind is checked, with the
// directory's size (one 32-bit entry per 8 used slots) and its bytes in the statistics.
void CheckRankDirectory(const sbr_svo* S, const std::string& Name)
{
    SCOPED_TRACE(Name);
    ASSERT_TRUE(S);
    ASSERT_NE(S->AttrStride, 0u);
    uint64_t Dir = 0, Recs = 0, Checked = 0, Wrong = 0;
    std::vector<std::vector<uint32_t>> Prefix(S->Blocks.size());
    for (size_t B = 0; B < S->Blocks.size(); ++B)
    {
        const sbr::Block& Blk = *S->Blocks[B];
        EXPECT_EQ(Blk.GroupBase.size(), (Blk.NextFreeSlot + 7) / 8) << "block " << B;
        Dir += Blk.GroupBase.capacity() * 4;
        Recs += Blk.Records().capacity() + Blk.Weight.capacity() * 4;
        uint32_t Sum = 0;
        for (uint32_t K = 0; K < Blk.NextFreeSlot; ++K)
        {
            Prefix[B].push_back(Sum);
            const uint32_t Occ = (Blk.Entries[K] & SBR_NODE_OCCUPIED_MASK) >> SBR_NODE_OCCUPIED_SHIFT;
            Sum += uint32_t(Popc(Occ));
        }
        EXPECT_EQ(size_t(Sum) * S->AttrStride, Blk.Records().size()) << "block " << B;
    }
    std::vector<sbr::NodeRef> Stack{S->Root};
    while (!Stack.empty())
    {
        const sbr::NodeRef R = Stack.back();
        Stack.pop_back();
        const uint32_t W = S->Node(R);
        const uint32_t Occ = (W & SBR_NODE_OCCUPIED_MASK) >> SBR_NODE_OCCUPIED_SHIFT, Leaf = W & SBR_NODE_LEAF_MASK;
        for (uint32_t O = 0; O < 8; ++O)
        {
            if (!(Occ >> O & 1u)) continue;
            const uint32_t Want = Prefix[R.Blk][R.Slot] + uint32_t(Popc(Occ & ((1u << O) - 1u)));
            Wrong += S->RecordIndex(R, O) != Want;
            ++Checked;
        }
        const uint32_t NonLeaf = Occ & ~Leaf & 0xFFu;
        if (!NonLeaf) continue;
        const sbr::NodeRef C = S->FirstChild(R);
        for (uint32_t I = 0; I < uint32_t(Popc(NonLeaf)); ++I) Stack.push_back(sbr::NodeRef{C.Blk, C.Slot + I});
    }
    EXPECT_GT(Checked, 0u);
    EXPECT_EQ(Wrong, 0u) << "of " << Checked << " (node, octant) records";
    const sbr_scene_stats St = Stats(S);
    EXPECT_EQ(St.AttributeBytes, Dir + Recs) << "attribute bytes: the directory and the records, nothing per node";
}

TEST(Attributes, RankDirectory)
{
    uint64_t Seed = 11;
    for (uint32_t D : {2u, 3u, 5u, 7u})
    {
        const int N = 1 << D;
        sbr_terrain_params T{};
        T.Seed = uint32_t(Seed++);
        T.SceneSize = uint32_t(N);
        Noise Nz;
        Nz.N = N;
        Nz.Seed = Seed++;
        Nz.P0 = 0.3;
        Nz.P1 = 0.35;
        Nz.P2 = 0.5;
        Nz.Prepare();
        sbr_sphere_params P = Centred(N, 0.45);
        sbr_box_params Bx{{1, 0, N / 4}, {N - 1, N / 2 + 1, N}, {0.25f, 0.5f, 0.75f}};
        const sbr_shape_sampler Shapes[] = {SBR_TerrainSampler(&T), sbr_shape_sampler{Noise::Fn, Noise::Fn8, &Nz},
                                            SBR_SphereShellSampler(&P), SBR_BoxSampler(&Bx)};
        for (size_t Sh = 0; Sh < 4; ++Sh)
            for (int Kind = 0; Kind < 3; ++Kind) // colour and normal, colour only, normal only
            {
                sbr_scene_desc Dc = Desc(D, Shapes[Sh]);
                if (Kind != 2) Dc.Colour = sbr_data_sampler{HashColour, reinterpret_cast<const void*>(uintptr_t(D))};
                if (Kind != 1) Dc.Normal = sbr_data_sampler{HashNormal, nullptr};
                const std::string Name = "d=" + std::to_string(D) + " shape " + std::to_string(Sh) + " kind " + std::to_string(Kind);
                auto S = Build(Dc);
                ASSERT_TRUE(S) << Name;
                if (!(S->Node(S->Root) & SBR_NODE_OCCUPIED_MASK)) continue; // empty
                CheckRankDirectory(S.get(), Name + " built");
                CheckAttributes(S.get(), Dc.Colour, Dc.Normal, Name + " built");
                size_t Size = 0;
                ASSERT_EQ(SBR_SaveSceneToMemory(S.get(), nullptr, 0, &Size), SBR_OK) << SBR_GetLastError();
                std::vector<uint8_t> File(Size);
                ASSERT_EQ(SBR_SaveSceneToMemory(S.get(), File.data(), File.size(), &Size), SBR_OK) << SBR_GetLastError();
                sbr_svo* L = nullptr;
                ASSERT_EQ(SBR_LoadSceneFromMemory(File.data(), File.size(), nullptr, &L), SBR_OK) << SBR_GetLastError();
                ScenePtr Loaded(L);
                CheckRankDirectory(Loaded.get(), Name + " loaded");
                CheckAttributes(Loaded.get(), Dc.Colour, Dc.Normal, Name + " loaded");
                ASSERT_EQ(SBR_CompactScene(Loaded.get()), SBR_OK) << SBR_GetLastError();
                CheckRankDirectory(Loaded.get(), Name + " compacted");
                CheckAttributes(Loaded.get(), Dc.Colour, Dc.Normal, Name + " compacted");
            }
    }
}

TEST(Attributes, NoAttributesNoMemory)
{
    sbr_sphere_params P = Centred(64, 0.45);
    auto S = Build(Desc(6, SBR_SphereShellSampler(&P)));
    ASSERT_TRUE(S);
    EXPECT_EQ(Stats(S.get()).AttributeBytes, 0u);
    sbr_scene_info I{};
    ASSERT_EQ(SBR_GetSceneInfo(S.get(), &I), SBR_OK);
    EXPECT_EQ(I.HasColour, 0u);
    EXPECT_EQ(I.HasNormal, 0u);
    ASSERT_TRUE(W2(64, 32, 32, 3)); // a voxel of W2 at d = 6 near the pole
    sbr_voxel_info Q = Query(S.get(), 32, 32, 3);
    EXPECT_EQ(Q.Occupied, 1u);
    EXPECT_EQ(Q.Colour, 0u);
    EXPECT_EQ(Q.Normal.X, 0.f);
}

TEST(Attributes, ColourPackRoundTrip)
{
    for (uint32_t K = 0; K < 256; ++K)
    {
        float V = float(K) / 255.f;
        uint32_t P = SBR_PackColour(sbrv3{V, 0, 1});
        EXPECT_EQ(P & 0xFFu, K);
        EXPECT_EQ(P >> 8 & 0xFFu, 0u);
        EXPECT_EQ(P >> 16 & 0xFFu, 255u);
        EXPECT_EQ(P >> 24, 255u) << "alpha";
        sbrv3 U = SBR_UnpackColour(P);
        EXPECT_NEAR(U.X, V, 1e-7);
        EXPECT_EQ(U.Y, 0.f);
        EXPECT_EQ(U.Z, 1.f);
    }
    for (uint64_t I = 0; I < 20000; ++I)
    {
        uint32_t C = uint32_t(Mix64(I)) | 0xFF000000u;
        EXPECT_EQ(SBR_PackColour(SBR_UnpackColour(C)), C);
        sbrv3 V{float(Unit01(Mix64(I ^ 1))), float(Unit01(Mix64(I ^ 2))), float(Unit01(Mix64(I ^ 3)))};
        sbrv3 U = SBR_UnpackColour(SBR_PackColour(V));
        EXPECT_LE(std::fabs(U.X - V.X), 0.5f / 255.f + 1e-6f);
        EXPECT_LE(std::fabs(U.Y - V.Y), 0.5f / 255.f + 1e-6f);
        EXPECT_LE(std::fabs(U.Z - V.Z), 0.5f / 255.f + 1e-6f);
    }
    // Out of range and NaN are clamped.
    EXPECT_EQ(SBR_PackColour(sbrv3{-1.f, 2.f, NAN}) & 0xFFFFFFu, 0x00FF00u);
}

TEST(Attributes, NormalPackRoundTrip)
{
    double Worst = 0;
    auto Check = [&](sbrv3 N) {
        double L = std::sqrt(double(N.X) * N.X + double(N.Y) * N.Y + double(N.Z) * N.Z);
        sbrv3 U = SBR_UnpackNormal(SBR_PackNormal(N));
        double UL = std::sqrt(double(U.X) * U.X + double(U.Y) * U.Y + double(U.Z) * U.Z);
        EXPECT_NEAR(UL, 1.0, 1e-6);
        double E = std::max({std::fabs(U.X - N.X / L), std::fabs(U.Y - N.Y / L), std::fabs(U.Z - N.Z / L)});
        Worst = std::max(Worst, E);
        EXPECT_LT(E, 1e-4) << N.X << " " << N.Y << " " << N.Z;
    };
    for (uint64_t I = 0; I < 200000; ++I) Check(RandomUnit(I * 7919 + 1));
    // Axes, octahedron edges and the fold (z < 0).
    for (int X = -1; X <= 1; ++X)
        for (int Y = -1; Y <= 1; ++Y)
            for (int Z = -1; Z <= 1; ++Z)
                if (X || Y || Z) Check(sbrv3{float(X), float(Y), float(Z)});
    for (int I = 0; I < 1000; ++I)
    {
        double A = I * 0.00628318;
        Check(sbrv3{float(std::cos(A)), float(std::sin(A)), 0.f});
        Check(sbrv3{float(std::cos(A)), 0.f, float(std::sin(A))});
        Check(sbrv3{float(std::cos(A) * 0.01), float(std::sin(A) * 0.01), -1.f});
    }
    // Not unit: the direction is kept.
    Check(sbrv3{3.f, -4.f, 12.f});
    // Packed values decode and re-encode to themselves, for every packed value tried.
    for (uint64_t I = 0; I < 20000; ++I)
    {
        sbrv3 N = RandomUnit(I + 5);
        uint32_t P = SBR_PackNormal(N);
        EXPECT_EQ(SBR_PackNormal(SBR_UnpackNormal(P)), P);
    }
    RecordProperty("worst_normal_error", std::to_string(Worst));
    // Degenerate input still decodes to a unit vector.
    sbrv3 Z = SBR_UnpackNormal(SBR_PackNormal(sbrv3{0, 0, 0}));
    EXPECT_NEAR(std::sqrt(Z.X * Z.X + Z.Y * Z.Y + Z.Z * Z.Z), 1.0, 1e-6);
    sbrv3 Nn = SBR_UnpackNormal(SBR_PackNormal(sbrv3{NAN, 1, 0}));
    EXPECT_NEAR(std::sqrt(Nn.X * Nn.X + Nn.Y * Nn.Y + Nn.Z * Nn.Z), 1.0, 1e-6);
}

// ---- 4. deep scenes ---------------------------------------------------------------------------

TEST(Deep, Depth20BoxAtFarCorner)
{
    const uint32_t D = 20;
    const int32_t N = 1 << D;
    sbr_box_params B{{N - 3, N - 3, N - 3}, {N, N, N}, {0, 0, 0}};
    auto S = Build(Desc(D, SBR_BoxSampler(&B)));
    ASSERT_TRUE(S);
    for (int32_t Z = N - 5; Z < N; ++Z)
        for (int32_t Y = N - 5; Y < N; ++Y)
            for (int32_t X = N - 5; X < N; ++X)
            {
                sbr_voxel_info I = Query(S.get(), X, Y, Z);
                EXPECT_EQ(I.Occupied, uint32_t(BoxDef(B, X, Y, Z))) << X << " " << Y << " " << Z;
            }
    sbr_voxel_info Corner = Query(S.get(), N - 1, N - 1, N - 1);
    EXPECT_EQ(Corner.Occupied, 1u);
    EXPECT_EQ(Corner.Depth, D - 1) << "the aligned 2^3 cell at the corner is one leaf";
    EXPECT_EQ(Corner.Leaf.Min.X, N - 2);
    EXPECT_EQ(Query(S.get(), N - 3, N - 3, N - 3).Depth, D);
    EXPECT_EQ(Query(S.get(), 0, 0, 0).Occupied, 0u);
    EXPECT_EQ(Query(S.get(), 0, 0, 0).Depth, 1u);
    sbr_scene_stats St = Stats(S.get());
    EXPECT_EQ(St.Voxels, 27u);
    uint64_t Nodes, Leaves;
    BoxTree(B, 0, 0, 0, N, Nodes, Leaves);
    EXPECT_EQ(St.Leaves, Leaves);
    EXPECT_EQ(St.Leaves, 20u); // the corner 2^3 cell and 19 single voxels
    EXPECT_EQ(St.Nodes, Nodes);
    EXPECT_LE(St.TotalBytes, 1024u * 1024u) << "a tiny scene stays small";
    EXPECT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << SBR_GetLastError();
    const WalkResult W = WalkScene(S.get());
    EXPECT_TRUE(W.Error.empty()) << W.Error;
    EXPECT_EQ(W.Min[0], N - 3);
    EXPECT_EQ(W.Max[2], N - 1);

    // World positions at depth 20 (unit cube, voxel 2^-20).
    sbr_ivec3 V{};
    ASSERT_EQ(SBR_WorldToVoxel(S.get(), sbr_dvec3{1 - std::ldexp(1.0, -21), 0.5, std::ldexp(1.0, -20)}, &V), SBR_OK);
    EXPECT_EQ(V.X, N - 1);
    EXPECT_EQ(V.Y, N / 2);
    EXPECT_EQ(V.Z, 1);
}

TEST(Deep, Depth20SphereAtFarCorner)
{
    const uint32_t D = 20;
    const int32_t N = 1 << D;
    sbr_sphere_params P{};
    P.Centre = sbr_dvec3{N - 1.5, N - 2.0, N - 2.5};
    P.Radius = 2.8; // reaches past the scene's far corner: voxel 2^20 - 1 is inside
    for (int Shell = 0; Shell < 2; ++Shell)
    {
        auto S = Build(Desc(D, Shell ? SBR_SphereShellSampler(&P) : SBR_SolidSphereSampler(&P)));
        ASSERT_TRUE(S);
        uint64_t Count = 0;
        for (int32_t Z = N - 10; Z < N; ++Z)
            for (int32_t Y = N - 10; Y < N; ++Y)
                for (int32_t X = N - 10; X < N; ++X)
                {
                    bool Want;
                    if (Shell)
                    {
                        // Thickness 0: the box holds points inside and outside (closed box, open outside).
                        const double C[3] = {P.Centre.X, P.Centre.Y, P.Centre.Z};
                        const int Vv[3] = {X, Y, Z};
                        double Mn = 0, Mx = 0;
                        for (int A = 0; A < 3; ++A)
                        {
                            double Lo = Vv[A], Hi = Vv[A] + 1.0;
                            double Dd = C[A] < Lo ? Lo - C[A] : (C[A] > Hi ? C[A] - Hi : 0.0);
                            double F = std::max(std::fabs(Lo - C[A]), std::fabs(Hi - C[A]));
                            Mn += Dd * Dd;
                            Mx += F * F;
                        }
                        Want = Mn <= P.Radius * P.Radius && P.Radius * P.Radius < Mx;
                    }
                    else
                    {
                        Want = SolidSphereDef(P, X, Y, Z);
                    }
                    Count += Want;
                    sbr_voxel_info I = Query(S.get(), X, Y, Z);
                    EXPECT_EQ(I.Occupied, uint32_t(Want)) << (Shell ? "shell " : "solid ") << X << " " << Y << " " << Z;
                }
        if (!Shell) { EXPECT_EQ(Query(S.get(), N - 1, N - 1, N - 1).Occupied, 1u); }
        EXPECT_EQ(Query(S.get(), N - 12, N - 1, N - 1).Occupied, 0u);
        EXPECT_EQ(Stats(S.get()).Voxels, Count);
        EXPECT_GT(Count, 10u);
        EXPECT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << SBR_GetLastError();
        const WalkResult W = WalkScene(S.get());
        EXPECT_TRUE(W.Error.empty()) << W.Error;
        EXPECT_EQ(W.Voxels, Count);
    }
}

// Terrain on a patch of columns at the far corner of a deep scene (a whole-plane terrain at
// depth 16 would have 2^32 surface voxels).
struct PatchTerrain
{
    sbr_terrain_params T{};
    sbr_shape_sampler Inner{};
    int32_t X0 = 0, Z0 = 0, W = 0;
    bool In(int32_t X, int32_t Z) const { return X >= X0 && X < X0 + W && Z >= Z0 && Z < Z0 + W; }
    static sbr_shape_class Fn(sbr_box B, const sbr_svo* S, const void* U)
    {
        const PatchTerrain* P = static_cast<const PatchTerrain*>(U);
        const int64_t X1 = int64_t(B.Min.X) + B.Size, Z1 = int64_t(B.Min.Z) + B.Size;
        if (B.Min.X >= P->X0 + P->W || X1 <= P->X0 || B.Min.Z >= P->Z0 + P->W || Z1 <= P->Z0) return SBR_SHAPE_EMPTY;
        sbr_shape_class C = P->Inner.SamplerFn(B, S, &P->T);
        bool Inside = B.Min.X >= P->X0 && X1 <= P->X0 + P->W && B.Min.Z >= P->Z0 && Z1 <= P->Z0 + P->W;
        if (!Inside && C == SBR_SHAPE_FULL) C = SBR_SHAPE_PARTIAL;
        return C;
    }
};

TEST(Deep, TerrainPatchDepth16And20)
{
    for (uint32_t D : {16u, 20u})
    {
        const int32_t N = 1 << D;
        PatchTerrain P;
        P.T.Seed = 11;
        P.T.SceneSize = uint32_t(N);
        P.T.BaseHeight = N - 100.0;
        P.T.Amplitude = 40;
        P.T.Wavelength = 48;
        P.T.Octaves = 4;
        P.Inner = SBR_TerrainSampler(&P.T);
        P.W = 96;
        P.X0 = N - P.W;
        P.Z0 = N - P.W;
        auto S = Build(Desc(D, sbr_shape_sampler{PatchTerrain::Fn, nullptr, &P}));
        ASSERT_TRUE(S);
        EXPECT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << SBR_GetLastError();
        uint64_t Expected = 0, Bad = 0;
        for (int32_t Z = P.Z0; Z < P.Z0 + P.W; ++Z)
            for (int32_t X = P.X0; X < P.X0 + P.W; ++X)
            {
                double H = SBR_TerrainHeight(&P.T, X + 0.5, Z + 0.5);
                // Occupied y: y + 0.5 < h, i.e. y < ceil(h - 0.5).
                int64_t Top = std::min<int64_t>(N, std::max<int64_t>(0, int64_t(std::ceil(H - 0.5))));
                Expected += uint64_t(Top);
                if (Top > 0 && !Query(S.get(), X, int32_t(Top - 1), Z).Occupied) ++Bad;
                if (Top < N && Query(S.get(), X, int32_t(Top), Z).Occupied) ++Bad;
                if (Top > 40 && !Query(S.get(), X, int32_t(Top - 40), Z).Occupied) ++Bad;
            }
        EXPECT_EQ(Bad, 0u) << "columns whose top differs from the height field, d=" << D;
        sbr_scene_stats St = Stats(S.get());
        EXPECT_EQ(St.Voxels, Expected) << "d=" << D;
        EXPECT_EQ(Query(S.get(), P.X0 - 1, N - 200, P.Z0).Occupied, 0u);
        EXPECT_EQ(Query(S.get(), 0, 0, 0).Occupied, 0u);
        EXPECT_EQ(Query(S.get(), P.X0, 0, P.Z0).Occupied, 1u);
        EXPECT_GT(Query(S.get(), P.X0 + 5, 1000, P.Z0 + 70).Leaf.Size, 1) << "the ground is coarse";
        const WalkResult W = WalkScene(S.get());
        EXPECT_TRUE(W.Error.empty()) << W.Error;
        EXPECT_EQ(W.MaxLeafDepth, D);
        EXPECT_LT(St.Leaves, uint64_t(P.W) * P.W * 100) << "about the surface, not the volume";
        EXPECT_GT(St.Leaves, uint64_t(P.W) * P.W);
    }
}

// ---- 5. threads ---------------------------------------------------------------------------

void ExpectIdentical(const sbr_svo* A, const sbr_svo* B, const std::string& Name)
{
    SCOPED_TRACE(Name);
    ASSERT_EQ(A->Blocks.size(), B->Blocks.size());
    EXPECT_EQ(A->Root.Blk, B->Root.Blk);
    EXPECT_EQ(A->Root.Slot, B->Root.Slot);
    EXPECT_EQ(A->RootAttr[0], B->RootAttr[0]);
    EXPECT_EQ(A->RootAttr[1], B->RootAttr[1]);
    for (size_t I = 0; I < A->Blocks.size(); ++I)
    {
        const sbr::Block& X = *A->Blocks[I];
        const sbr::Block& Y = *B->Blocks[I];
        ASSERT_EQ(X.NextFreeSlot, Y.NextFreeSlot) << "block " << I;
        EXPECT_EQ(std::memcmp(X.Entries, Y.Entries, X.NextFreeSlot * sizeof(uint32_t)), 0) << "block " << I;
        ASSERT_EQ(X.FarPtrs.size(), Y.FarPtrs.size()) << "block " << I;
        for (size_t F = 0; F < X.FarPtrs.size(); ++F)
        {
            EXPECT_EQ(X.FarPtrs[F].BlkIndex, Y.FarPtrs[F].BlkIndex);
            EXPECT_EQ(X.FarPtrs[F].NodeOffset, Y.FarPtrs[F].NodeOffset);
        }
        EXPECT_TRUE(std::equal(X.GroupBase.begin(), X.GroupBase.end(), Y.GroupBase.begin(), Y.GroupBase.end()));
        EXPECT_TRUE(std::equal(X.Records().begin(), X.Records().end(), Y.Records().begin(), Y.Records().end()));
    }
}

TEST(Threads, OneAndTwoThreadsBuildIdenticalScenes)
{
    for (uint32_t D : {4u, 5u, 7u})
    {
        const int N = 1 << D;
        sbr_sphere_params P = Centred(N, 0.45);
        sbr_scene_desc Dc = Desc(D, SBR_SphereShellSampler(&P));
        Dc.Colour = SBR_SphereColourSampler(&P);
        Dc.Normal = SBR_SphereNormalSampler(&P);
        sbr_scene_desc Dt = Dc;
        sbr_terrain_params T{};
        T.Seed = 5;
        T.SceneSize = uint32_t(N);
        Dt.Shape = SBR_TerrainSampler(&T);
        Dt.Colour = SBR_TerrainColourSampler(&T);
        Dt.Normal = sbr_data_sampler{};
        Noise Nz;
        Nz.N = N;
        Nz.Seed = 9;
        Nz.P0 = 0.2;
        Nz.P1 = 0.2;
        Nz.P2 = 0.3;
        Nz.Prepare();
        sbr_scene_desc Dn = Desc(D, sbr_shape_sampler{Noise::Fn, Noise::Fn8, &Nz});
        for (const sbr_scene_desc* Base : {&Dc, &Dt, &Dn})
        {
            sbr_scene_desc One = *Base, Two = *Base, Three = *Base, All = *Base;
            One.Threads = 1;
            Two.Threads = 2;
            Three.Threads = 3;
            All.Threads = 0;
            auto A = Build(One), B = Build(Two), C = Build(Three), Z = Build(All);
            ASSERT_TRUE(A && B && C && Z);
            ExpectIdentical(A.get(), B.get(), "1 vs 2 threads d=" + std::to_string(D));
            ExpectIdentical(A.get(), C.get(), "1 vs 3 threads d=" + std::to_string(D));
            ExpectIdentical(A.get(), Z.get(), "1 vs all threads d=" + std::to_string(D));
        }
    }
}

// ---- 6. allocator hooks ---------------------------------------------------------------------

struct CountingAllocator
{
    std::mutex M;
    std::unordered_map<void*, size_t> Live;
    uint64_t Allocs = 0, Frees = 0, Outstanding = 0, Failed = 0, Peak = 0;
    int64_t FailAt = -1; // index of the allocation to refuse (-1: none)
    bool Problems = false;
    std::string Problem;

    static void* Alloc(size_t Size, size_t Align, void* U)
    {
        auto* A = static_cast<CountingAllocator*>(U);
        std::lock_guard<std::mutex> L(A->M);
        uint64_t Index = A->Allocs + A->Failed;
        if (int64_t(Index) == A->FailAt)
        {
            ++A->Failed;
            return nullptr;
        }
        if (Align == 0 || (Align & (Align - 1)))
        {
            A->Problems = true;
            A->Problem = "alignment not a power of two";
        }
        size_t Al = std::max(Align, alignof(std::max_align_t));
        size_t Rounded = (Size + Al - 1) / Al * Al;
        void* P = std::aligned_alloc(Al, Rounded ? Rounded : Al);
        if (!P) return nullptr;
        A->Live[P] = Size;
        ++A->Allocs;
        A->Outstanding += Size;
        A->Peak = std::max(A->Peak, A->Outstanding);
        return P;
    }
    static void Free(void* P, size_t Size, void* U)
    {
        auto* A = static_cast<CountingAllocator*>(U);
        std::lock_guard<std::mutex> L(A->M);
        auto It = A->Live.find(P);
        if (It == A->Live.end())
        {
            A->Problems = true;
            A->Problem = "free of a pointer not from Alloc";
            return;
        }
        if (It->second != Size)
        {
            A->Problems = true;
            A->Problem = "Free size " + std::to_string(Size) + " != Alloc size " + std::to_string(It->second);
        }
        A->Outstanding -= It->second;
        A->Live.erase(It);
        ++A->Frees;
        std::free(P);
    }
    sbr_allocator Hooks() { return sbr_allocator{Alloc, Free, this}; }
};

TEST(Allocator, CountingAllocatorSeesEverything)
{
    for (uint32_t D : {3u, 7u})
    {
        const int N = 1 << D;
        CountingAllocator CA;
        sbr_sphere_params P = Centred(N, 0.45);
        sbr_scene_desc Dc = Desc(D, SBR_SphereShellSampler(&P));
        Dc.Colour = SBR_SphereColourSampler(&P);
        Dc.Normal = SBR_SphereNormalSampler(&P);
        Dc.Allocator = CA.Hooks();
        {
            auto S = Build(Dc);
            ASSERT_TRUE(S);
            sbr_scene_stats St = Stats(S.get());
            std::lock_guard<std::mutex> L(CA.M);
            EXPECT_GT(CA.Allocs, 0u);
            EXPECT_GE(CA.Outstanding, St.TotalBytes) << "memory the scene reports but the hooks did not see";
            // TotalBytes is everything the scene holds, and all of it goes through the hooks
            // (build-time buffers are gone after construction).
            EXPECT_EQ(CA.Outstanding, St.TotalBytes) << "memory held but not reported in TotalBytes";
        }
        EXPECT_EQ(CA.Allocs, CA.Frees);
        EXPECT_EQ(CA.Outstanding, 0u);
        EXPECT_FALSE(CA.Problems) << CA.Problem;
    }
}

// A build under byte budgets around its real peak (measured by the counting allocator on a build
// without one; one thread, so that the peak is the same every time): at the peak it succeeds and
// validates; below it, it either fits (the hooks never saw more than the budget) or fails with
// SBR_ERROR_OUT_OF_MEMORY, a message naming the budget's field, what was built and how to go
// smaller, and nothing left allocated. A quarter of the peak never fits.
template <typename BuildFn>
void ExpectBudgetHolds(BuildFn&& Build, const char* Field, const char* What, const char* Smaller)
{
    CountingAllocator Free;
    sbr_svo* S = Build(Free.Hooks(), uint64_t(0));
    ASSERT_NE(S, nullptr) << SBR_GetLastError();
    SBR_DestroyScene(S);
    const uint64_t Peak = Free.Peak;
    ASSERT_GT(Peak, 0u);
    for (uint64_t Limit : {Peak, Peak - 1, Peak - 64, Peak * 3 / 4, Peak / 2, Peak / 4})
    {
        SCOPED_TRACE("budget " + std::to_string(Limit) + " of peak " + std::to_string(Peak));
        CountingAllocator CA;
        sbr_svo* T = Build(CA.Hooks(), Limit);
        if (T)
        {
            EXPECT_EQ(SBR_ValidateScene(T), SBR_OK) << SBR_GetLastError();
            EXPECT_LE(CA.Peak, Limit);
            EXPECT_GT(Limit, Peak / 4) << "a quarter of the peak cannot hold the build";
            SBR_DestroyScene(T);
        }
        else
        {
            EXPECT_NE(Limit, Peak) << "the build fits its own peak: " << SBR_GetLastError();
            const std::string Msg = SBR_GetLastError();
            for (const char* Says : {"memory budget of", Field, What, Smaller, "or raise the budget"})
                EXPECT_NE(Msg.find(Says), std::string::npos) << Says << " in: " << Msg;
            EXPECT_LE(CA.Peak, Limit) << "held more than the budget before failing";
        }
        EXPECT_EQ(CA.Outstanding, 0u) << "leak";
        EXPECT_EQ(CA.Allocs, CA.Frees);
        EXPECT_FALSE(CA.Problems) << CA.Problem;
    }
}

TEST(Allocator, BudgetHoldsDuringTheBuild)
{
    // A sampler build: the thin shell with attributes, below the depth of the estimate.
    sbr_sphere_params P = Centred(128, 0.45);
    ExpectBudgetHolds(
        [&](sbr_allocator A, uint64_t Limit) -> sbr_svo* {
            sbr_scene_desc D = Desc(7, SBR_SphereShellSampler(&P));
            D.Colour = SBR_SphereColourSampler(&P);
            D.Normal = SBR_SphereNormalSampler(&P);
            D.Threads = 1;
            D.Allocator = A;
            D.MaxMemoryBytes = Limit;
            sbr_svo* S = nullptr;
            const sbr_result R = SBR_CreateScene(&D, &S);
            EXPECT_TRUE(R == SBR_OK || R == SBR_ERROR_OUT_OF_MEMORY) << SBR_GetLastError();
            EXPECT_EQ(R == SBR_OK, S != nullptr);
            return S;
        },
        "sbr_scene_desc.MaxMemoryBytes", "a depth-7 scene", "smaller MaxDepth");
    // A voxel list, unsorted (the sorted copy counts too): the voxels of a solid ball.
    std::vector<uint64_t> Codes;
    std::vector<uint32_t> Cols;
    for (int Z = 0; Z < 64; ++Z)
        for (int Y = 0; Y < 64; ++Y)
            for (int X = 0; X < 64; ++X)
                if ((X - 32) * (X - 32) + (Y - 32) * (Y - 32) + (Z - 32) * (Z - 32) < 900)
                {
                    Codes.push_back(SBR_MortonEncode({X, Y, Z}));
                    Cols.push_back(0xFF000000u | uint32_t(X * 4) | uint32_t(Y * 4) << 8);
                }
    std::reverse(Codes.begin(), Codes.end());
    ExpectBudgetHolds(
        [&](sbr_allocator A, uint64_t Limit) -> sbr_svo* {
            sbr_voxel_list_desc D{};
            D.MaxDepth = 6;
            D.Codes = Codes.data();
            D.Colours = Cols.data();
            D.Count = Codes.size();
            D.Threads = 1;
            D.Allocator = A;
            D.MaxMemoryBytes = Limit;
            sbr_svo* S = nullptr;
            const sbr_result R = SBR_CreateSceneFromVoxels(&D, &S);
            EXPECT_TRUE(R == SBR_OK || R == SBR_ERROR_OUT_OF_MEMORY) << SBR_GetLastError();
            return S;
        },
        "sbr_voxel_list_desc.MaxMemoryBytes", "a depth-6 scene of", "fewer voxels");
}

// A built-in scene whose estimate exceeds the budget is refused before anything is allocated, with
// the estimate, the budget (by default the machine's available memory) and a smaller depth.
TEST(Allocator, BuiltInScenesOverTheBudgetAreRefusedBeforeTheBuild)
{
    const uint32_t D = 20;
    const double N = std::ldexp(1.0, int(D));
    sbr_sphere_params P{};
    P.Centre = {N / 2, N / 2, N / 2};
    P.Radius = 0.45 * N;
    sbr_terrain_params T{};
    T.Seed = 1;
    T.SceneSize = uint32_t(N);
    for (sbr_shape_sampler Shape : {SBR_SolidSphereSampler(&P), SBR_SphereShellSampler(&P), SBR_TerrainSampler(&T)})
        for (uint64_t Limit : {uint64_t(0), uint64_t(1) << 30})
        {
            CountingAllocator CA;
            sbr_scene_desc Dc = Desc(D, Shape);
            Dc.Colour = SBR_SphereColourSampler(&P);
            Dc.Allocator = CA.Hooks();
            Dc.MaxMemoryBytes = Limit;
            sbr_svo* S = nullptr;
            ASSERT_EQ(SBR_CreateScene(&Dc, &S), SBR_ERROR_OUT_OF_MEMORY);
            EXPECT_EQ(S, nullptr);
            EXPECT_EQ(CA.Allocs, 0u) << "refused after it started";
            const std::string Msg = SBR_GetLastError();
            for (const char* Says : {"SBR_CreateScene: a depth-20 scene needs at least about", "(an estimate)",
                                     "sbr_scene_desc.MaxMemoryBytes", "nothing was built", "use a MaxDepth of "})
                EXPECT_NE(Msg.find(Says), std::string::npos) << Says << " in: " << Msg;
            EXPECT_EQ(Msg.find("available memory") != std::string::npos, Limit == 0) << Msg;
            const size_t At = Msg.find("use a MaxDepth of ");
            ASSERT_NE(At, std::string::npos);
            const int Fits = std::atoi(Msg.c_str() + At + std::strlen("use a MaxDepth of "));
            EXPECT_GE(Fits, 10) << Msg;
            EXPECT_LT(Fits, int(D)) << Msg;
        }
}

void FailEveryAllocation(const sbr_scene_desc& Base, const std::string& Name)
{
    SCOPED_TRACE(Name);
    // Until a build succeeds with no allocation refused: a refusal the library absorbs (e.g.
    // std::vector::shrink_to_fit keeps the old buffer) may still give a valid scene.
    bool Succeeded = false;
    int64_t K = 0;
    uint64_t Absorbed = 0;
    for (; K < 20000 && !Succeeded; ++K)
    {
        CountingAllocator CA;
        CA.FailAt = K;
        sbr_scene_desc D = Base;
        D.Allocator = CA.Hooks();
        sbr_svo* S = reinterpret_cast<sbr_svo*>(uintptr_t(0x1234));
        sbr_result R = SBR_CreateScene(&D, &S);
        if (R == SBR_OK)
        {
            EXPECT_NE(S, nullptr);
            EXPECT_EQ(SBR_ValidateScene(S), SBR_OK) << SBR_GetLastError();
            if (CA.Failed == 0)
            {
                Succeeded = true;
                EXPECT_GT(K, 0) << "the build made no allocation at all";
            }
            else
            {
                ++Absorbed;
            }
            SBR_DestroyScene(S);
        }
        else
        {
            EXPECT_EQ(R, SBR_ERROR_OUT_OF_MEMORY) << "allocation " << K << ": " << SBR_GetLastError();
            EXPECT_EQ(S, nullptr) << "allocation " << K;
            EXPECT_NE(std::strstr(SBR_GetLastError(), "SBR_CreateScene"), nullptr) << SBR_GetLastError();
            EXPECT_EQ(CA.Failed, 1u);
        }
        EXPECT_EQ(CA.Outstanding, 0u) << "leak after refusing allocation " << K;
        EXPECT_EQ(CA.Allocs, CA.Frees) << "allocation " << K;
        EXPECT_FALSE(CA.Problems) << CA.Problem;
        if (::testing::Test::HasFailure()) break;
    }
    EXPECT_TRUE(Succeeded) << "never succeeded";
    ::testing::Test::RecordProperty(Name + "_absorbed", std::to_string(Absorbed));
    ::testing::Test::RecordProperty(Name + "_allocations", std::to_string(K));
}

TEST(Allocator, FailingAllocatorEveryK)
{
    sbr_sphere_params P4 = Centred(16, 0.45);
    sbr_scene_desc Small = Desc(4, SBR_SphereShellSampler(&P4)); // below the task level
    Small.Threads = 1;
    FailEveryAllocation(Small, "shell d=4, 1 thread");

    sbr_sphere_params P6 = Centred(64, 0.45);
    sbr_scene_desc Tasks = Desc(6, SBR_SphereShellSampler(&P6)); // parallel tasks
    Tasks.Colour = SBR_SphereColourSampler(&P6);
    Tasks.Normal = SBR_SphereNormalSampler(&P6);
    Tasks.Threads = 2;
    FailEveryAllocation(Tasks, "shell d=6 with attributes, 2 threads");

    Noise Empty;
    Empty.N = 32;
    Empty.PartialIfEmpty = 1.0;
    Empty.Prepare();
    FailEveryAllocation(Desc(5, sbr_shape_sampler{Noise::Fn, nullptr, &Empty}), "empty scene d=5");
}

// ---- 7. progress and cancellation -----------------------------------------------------------

using sbr_test::ProgressLog;

// The viewer's scenes at depth D: a solid sphere with colours and normals, and the terrain.
struct ProgressScenes
{
    sbr_sphere_params Sphere;
    sbr_terrain_params Terrain{};
    sbr_scene_desc S, T;
    explicit ProgressScenes(uint32_t D) : Sphere(Centred(1 << D, 0.45))
    {
        S = Desc(D, SBR_SolidSphereSampler(&Sphere));
        S.Colour = SBR_SphereColourSampler(&Sphere);
        S.Normal = SBR_SphereNormalSampler(&Sphere);
        Terrain.Seed = 1;
        Terrain.SceneSize = 1u << D;
        T = Desc(D, SBR_TerrainSampler(&Terrain));
        T.Colour = SBR_TerrainColourSampler(&Terrain);
        T.Normal = SBR_TerrainNormalSampler(&Terrain);
    }
};

TEST(Progress, FractionsIncreaseToOneFromTheCallingThread)
{
    for (uint32_t D : {4u, 8u})
    {
        ProgressScenes Sc(D);
        for (const sbr_scene_desc* Base : {&Sc.S, &Sc.T})
            for (uint32_t Threads : {1u, 2u})
            {
                const std::string Name = std::string(Base == &Sc.S ? "sphere" : "terrain") + " d=" + std::to_string(D) +
                                         " threads=" + std::to_string(Threads);
                SCOPED_TRACE(Name);
                sbr_scene_desc Plain = *Base;
                Plain.Threads = Threads;
                sbr_scene_desc Reported = Plain;
                ProgressLog Log;
                Reported.Progress = ProgressLog::Fn;
                Reported.ProgressUserData = &Log;
                auto A = Build(Plain), B = Build(Reported);
                ASSERT_TRUE(A && B);
                ExpectIdentical(A.get(), B.get(), Name + ": with and without a callback");
                const std::vector<double>& F = Log.Fractions;
                ASSERT_GE(F.size(), 3u);
                EXPECT_EQ(F.front(), 0.0);
                EXPECT_EQ(F.back(), 1.0);
                for (size_t I = 1; I < F.size(); ++I) EXPECT_LT(F[I - 1], F[I]) << "call " << I;
                EXPECT_FALSE(Log.OtherThread) << "a call came from a worker thread";
                // One report per task the calling thread finished: with one thread, every task
                // (all octants of the top three levels that reach the surface: well over 8).
                if (D >= 5 && Threads == 1) { EXPECT_GT(F.size(), 10u); }
            }
    }
}

// How many times Rebuild of Plain with a progress callback calls it (0 if the build fails).
template <typename Desc, typename RebuildFn>
size_t ProgressCalls(const Desc& Plain, RebuildFn Rebuild)
{
    ProgressLog Count;
    Desc Counted = Plain;
    Counted.Progress = ProgressLog::Fn;
    Counted.ProgressUserData = &Count;
    EXPECT_TRUE(Rebuild(Counted));
    return Count.Fractions.size();
}

// Builds Plain (through Create, with counting allocator hooks and a progress log) cancelling at
// each call in Points of Calls: the cancel code and a message naming Fn, no scene, no report after
// the cancel, nothing left allocated. Then a stop asked only at the final 1.0 is too late and
// ignored: Rebuild gives the scene Ref.
template <typename Desc, typename CreateFn, typename RebuildFn>
void ExpectCancelsCleanly(const Desc& Plain, const std::vector<size_t>& Points, const char* Fn, CreateFn Create,
                          RebuildFn Rebuild, const sbr_svo* Ref, size_t Calls)
{
    CountingAllocator CA;
    ProgressLog Log;
    Desc D = Plain;
    D.Allocator = CA.Hooks();
    D.Progress = ProgressLog::Fn;
    D.ProgressUserData = &Log;
    for (size_t At : Points)
    {
        SCOPED_TRACE("cancel at call " + std::to_string(At) + " of " + std::to_string(Calls));
        Log.Fractions.clear();
        Log.CancelAt = At;
        sbr_svo* S = reinterpret_cast<sbr_svo*>(uintptr_t(0x1234));
        EXPECT_EQ(Create(&D, &S), SBR_ERROR_CANCELLED);
        EXPECT_EQ(S, nullptr);
        EXPECT_NE(std::strstr(SBR_GetLastError(), Fn), nullptr) << SBR_GetLastError();
        EXPECT_NE(std::strstr(SBR_GetLastError(), "cancelled"), nullptr) << SBR_GetLastError();
        EXPECT_EQ(Log.Fractions.size(), At) << "progress was reported after the cancel";
        EXPECT_EQ(CA.Outstanding, 0u) << "leak after cancelling";
        EXPECT_EQ(CA.Allocs, CA.Frees);
        EXPECT_FALSE(CA.Problems) << CA.Problem;
    }
    Log.Fractions.clear();
    Log.CancelAt = 0;
    Log.CancelAtOne = true;
    {
        auto Again = Rebuild(D);
        ASSERT_TRUE(Again);
        ExpectIdentical(Ref, Again.get(), std::string(Fn) + ": rebuilt after cancelling");
        EXPECT_EQ(Log.Fractions.back(), 1.0);
    }
    EXPECT_EQ(CA.Outstanding, 0u);
}

TEST(Progress, CancelLeavesNoSceneAndNoLeakThenRebuildMatches)
{
    ProgressScenes Sc(8);
    for (const sbr_scene_desc* Base : {&Sc.S, &Sc.T})
        for (uint32_t Threads : {1u, 2u})
        {
            const std::string Name =
                std::string(Base == &Sc.S ? "sphere" : "terrain") + " d=8 threads=" + std::to_string(Threads);
            SCOPED_TRACE(Name);
            sbr_scene_desc Plain = *Base;
            Plain.Threads = Threads;
            auto Ref = Build(Plain);
            ASSERT_TRUE(Ref);
            const size_t Calls = ProgressCalls(Plain, Build);
            ASSERT_GE(Calls, 3u);
            // The first call (before sampling), the second (after a task, inside the parallel
            // loop), and with one thread (where the calls are the same every time) one in the
            // middle and the one before the final 1.0.
            std::vector<size_t> Points{1, 2};
            if (Threads == 1) Points.insert(Points.end(), {Calls / 2, Calls - 1});
            ExpectCancelsCleanly(Plain, Points, "SBR_CreateScene", SBR_CreateScene, Build, Ref.get(), Calls);
        }
}

// A voxel list at depth D: the voxels a hash picks (about a fifth), in a scrambled order unless
// Sorted, with colours and normals that are functions of the voxel, and the dense grid of them.
struct VoxelListCase
{
    uint32_t Depth;
    Dense Ref;
    std::vector<uint64_t> Codes;
    std::vector<uint32_t> Cols, Nrms;

    static bool Picked(int X, int Y, int Z) { return Unit01(HashBox(X, Y, Z, 1, 77)) < 0.2; }
    static uint32_t Colour(int X, int Y, int Z) { return 0xFF000000u | uint32_t(HashBox(X, Y, Z, 1, 78) & 0xFFFFFFu); }
    static uint32_t Normal(int X, int Y, int Z) { return SBR_PackNormal(sbrv3{float(X % 3) - 1, float(1 + Y % 2), float(Z % 2)}); }

    VoxelListCase(uint32_t D, bool Sorted) : Depth(D), Ref(MakeDense(1 << D, Picked))
    {
        const int N = 1 << D;
        for (int Z = 0; Z < N; ++Z)
            for (int Y = 0; Y < N; ++Y)
                for (int X = 0; X < N; ++X)
                    if (Ref.At(X, Y, Z)) Codes.push_back(SBR_MortonEncode(sbr_ivec3{X, Y, Z}));
        if (Sorted)
            std::sort(Codes.begin(), Codes.end());
        else // a fixed scramble: by a hash of the code
            std::sort(Codes.begin(), Codes.end(), [](uint64_t A, uint64_t B) { return Mix64(A) < Mix64(B); });
        for (uint64_t C : Codes)
        {
            const sbr_ivec3 V = SBR_MortonDecode(C);
            Cols.push_back(Colour(V.X, V.Y, V.Z));
            Nrms.push_back(Normal(V.X, V.Y, V.Z));
        }
    }
    sbr_voxel_list_desc Desc(uint32_t Sorted, uint32_t Threads) const
    {
        sbr_voxel_list_desc D{};
        D.MaxDepth = Depth;
        D.Codes = Codes.data();
        D.Count = Codes.size();
        D.Colours = Cols.data();
        D.Normals = Nrms.data();
        D.Sorted = Sorted;
        D.Threads = Threads;
        return D;
    }
    // Every voxel against the grid, with the listed attributes.
    void ExpectMatches(const sbr_svo* S) const
    {
        ASSERT_EQ(SBR_ValidateScene(S), SBR_OK) << SBR_GetLastError();
        for (int Z = 0; Z < Ref.N; ++Z)
            for (int Y = 0; Y < Ref.N; ++Y)
                for (int X = 0; X < Ref.N; ++X)
                {
                    const sbr_voxel_info I = Query(S, X, Y, Z);
                    ASSERT_EQ(I.Occupied != 0, Ref.At(X, Y, Z)) << X << "," << Y << "," << Z;
                    if (I.Occupied) { ASSERT_EQ(I.Colour, Colour(X, Y, Z)) << X << "," << Y << "," << Z; }
                }
        EXPECT_EQ(Stats(S).Voxels, Ref.Count);
    }
};

ScenePtr BuildList(const sbr_voxel_list_desc& D)
{
    sbr_svo* S = nullptr;
    sbr_result R = SBR_CreateSceneFromVoxels(&D, &S);
    EXPECT_EQ(R, SBR_OK) << SBR_ResultString(R) << ": " << SBR_GetLastError();
    return ScenePtr(S);
}

TEST(Progress, VoxelListFractionsIncreaseToOneFromTheCallingThread)
{
    for (uint32_t D : {4u, 7u})
        for (uint32_t Sorted : {1u, 0u})
        {
            const VoxelListCase Case(D, Sorted != 0);
            for (uint32_t Threads : {1u, 2u})
            {
                const std::string Name = "d=" + std::to_string(D) + (Sorted ? " sorted" : " unsorted") +
                                         " threads=" + std::to_string(Threads);
                SCOPED_TRACE(Name);
                const sbr_voxel_list_desc Plain = Case.Desc(Sorted, Threads);
                sbr_voxel_list_desc Reported = Plain;
                ProgressLog Log;
                Reported.Progress = ProgressLog::Fn;
                Reported.ProgressUserData = &Log;
                auto A = BuildList(Plain), B = BuildList(Reported);
                ASSERT_TRUE(A && B);
                ExpectIdentical(A.get(), B.get(), Name + ": with and without a callback");
                Case.ExpectMatches(B.get());
                const std::vector<double>& F = Log.Fractions;
                ASSERT_GE(F.size(), 4u); // 0, the list done, the tasks done, 1
                EXPECT_EQ(F.front(), 0.0);
                EXPECT_EQ(F.back(), 1.0);
                for (size_t I = 1; I < F.size(); ++I) EXPECT_LT(F[I - 1], F[I]) << "call " << I;
                EXPECT_FALSE(Log.OtherThread) << "a call came from a worker thread";
                // One report per task the calling thread finished: with one thread, all 512 boxes
                // three levels down (a fifth of the voxels leaves none empty).
                if (D >= 5 && Threads == 1) { EXPECT_GT(F.size(), 512u); }
            }
        }
}

TEST(Progress, VoxelListCancelLeavesNoSceneAndNoLeakThenRebuildMatches)
{
    for (uint32_t Sorted : {1u, 0u})
    {
        const VoxelListCase Case(7, Sorted != 0);
        for (uint32_t Threads : {1u, 2u})
        {
            const std::string Name = std::string(Sorted ? "sorted" : "unsorted") + " threads=" + std::to_string(Threads);
            SCOPED_TRACE(Name);
            const sbr_voxel_list_desc Plain = Case.Desc(Sorted, Threads);
            auto Ref = BuildList(Plain);
            ASSERT_TRUE(Ref);
            const size_t Calls = ProgressCalls(Plain, BuildList);
            ASSERT_GE(Calls, 4u);
            // The first call (before any sorting), the second (the list ready), the third (after
            // a task, inside the parallel loop), and with one thread (where the calls are the
            // same every time) one in the middle and the one before the final 1.0 (before packing).
            std::vector<size_t> Points{1, 2, 3};
            if (Threads == 1) Points.insert(Points.end(), {Calls / 2, Calls - 1});
            ExpectCancelsCleanly(Plain, Points, "SBR_CreateSceneFromVoxels", SBR_CreateSceneFromVoxels, BuildList, Ref.get(), Calls);
        }
    }
}

} // namespace

// core/bits.h's population count (the rank directory's GroupRank sums a group's occupied masks
// with it) against a bit-by-bit count: edge words, every single bit, random words.
TEST(Bits, BitCount64CountsEveryBit)
{
    auto Reference = [](uint64_t X) {
        uint32_t N = 0;
        for (uint32_t I = 0; I < 64; ++I) N += uint32_t(X >> I & 1u);
        return N;
    };
    const uint64_t Edge[] = {0, ~uint64_t(0), 0x8000000000000000ull, 0x5555555555555555ull, 0xAAAAAAAAAAAAAAAAull,
                             0xFF00FF00FF00FF00ull, 0x0101010101010101ull};
    for (uint64_t X : Edge) EXPECT_EQ(sbr::BitCount64(X), Reference(X)) << X;
    for (uint32_t I = 0; I < 64; ++I)
    {
        EXPECT_EQ(sbr::BitCount64(uint64_t(1) << I), 1u);
        EXPECT_EQ(sbr::BitCount64(~(uint64_t(1) << I)), 63u);
        EXPECT_EQ(sbr::BitCount64((uint64_t(1) << I) - 1u), I);
    }
    uint64_t S = 0x9E3779B97F4A7C15ull;
    for (int K = 0; K < 100000; ++K)
    {
        S ^= S << 13;
        S ^= S >> 7;
        S ^= S << 17;
        const uint64_t X = S & (S >> (K % 64)); // denser and sparser words too
        ASSERT_EQ(sbr::BitCount64(X), Reference(X)) << X;
    }
}
