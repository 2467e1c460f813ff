// Region copy and paste (SBR_CopyRegion, SBR_PasteRegion) against the dense reference grid:
// copies hold the box voxel for voxel; pastes in every mode, at unaligned offsets, clipped, with
// differing attribute sets, equal the grid after the same paste as sabre.h defines it; a paste
// of what is already there changes nothing and lists no block; bad arguments are refused.
#include "edit_reference.h"
#include "test_scenes.h"

#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <vector>

using namespace edit_test;

namespace {

// A scene of depth D with random voxels, brushes and colours (an edited scene: far pointers,
// free runs, coarse leaves), mirrored in G.
ScenePtr RandomScene(uint32_t D, bool Colour, bool Normal, uint64_t Seed, Grid& G, int Ops = 60)
{
    ScenePtr S = Empty(D, Colour, Normal);
    const int N = 1 << D;
    uint64_t R = Seed;
    auto Rand = [&](uint64_t M) { return Xorshift(R) % M; };
    for (int Op = 0; Op < Ops; ++Op)
    {
        const uint32_t Col = SBR_PackColour(sbrv3{float(Rand(3)) / 2.f, float(Rand(3)) / 2.f, 0.25f}) | 0xFF000000u;
        if (Rand(3))
        {
            sbr_brush B{};
            B.Shape = Rand(2) ? SBR_BRUSH_SPHERE : SBR_BRUSH_BOX;
            B.Op = Rand(4) ? SBR_BRUSH_ADD : SBR_BRUSH_REMOVE;
            B.Centre = sbr_dvec3{double(Rand(N)), double(Rand(N)), double(Rand(N))};
            B.Radius = 1.5 + double(Rand(N / 4 + 1));
            B.HalfExtent = sbr_dvec3{B.Radius, 1.0 + double(Rand(4)), B.Radius * 0.5 + 0.5};
            B.Colour = Col;
            B.Normal = sbrv3{0, 0, 1};
            EXPECT_EQ(SBR_ApplyBrush(S.get(), &B, nullptr), SBR_OK) << SBR_GetLastError();
        }
        else
        {
            sbr_voxel_attr A{Col, sbrv3{1, 0, 0}};
            EXPECT_EQ(SBR_InsertVoxel(S.get(), sbr_ivec3{int(Rand(N)), int(Rand(N)), int(Rand(N))}, &A), SBR_OK);
        }
    }
    G = Expand(S.get());
    return S;
}

// The grid after pasting Src (its voxels [0, Ext)) into Dst at Off in Mode, as sabre.h defines
// it; returns the voxels whose state changed (before the exposed normals are refreshed).
uint64_t PasteReference(Grid& Dst, const Grid& Src, const int* Ext, const int* Off, sbr_paste_mode Mode, bool& Clipped)
{
    const Grid Before = Dst;
    const uint32_t DefColour = 0xFFFFFFFFu, DefNormal = SBR_PackNormal(sbrv3{0, 1, 0});
    Clipped = false;
    for (int Z = 0; Z < Ext[2]; ++Z)
        for (int Y = 0; Y < Ext[1]; ++Y)
            for (int X = 0; X < Ext[0]; ++X)
            {
                const int DX = X + Off[0], DY = Y + Off[1], DZ = Z + Off[2];
                if (!Dst.In(DX, DY, DZ))
                {
                    Clipped = true;
                    continue;
                }
                const size_t S = Src.At(X, Y, Z);
                const bool Occ = Src.Occ[S] != 0;
                const uint32_t C = Src.Colour ? Src.C[S] : DefColour, Nm = Src.Normal ? Src.Nrm[S] : DefNormal;
                if (Mode == SBR_PASTE_REPLACE)
                {
                    if (Occ) Dst.Set(DX, DY, DZ, C, Nm);
                    else Dst.Clear(DX, DY, DZ);
                }
                else if (Mode == SBR_PASTE_UNION)
                {
                    if (Occ) Dst.Set(DX, DY, DZ, C, Nm);
                }
                else if (Occ)
                    Dst.Clear(DX, DY, DZ);
            }
    uint64_t Changed = 0;
    std::vector<std::array<int, 3>> Gone;
    for (int Z = 0; Z < Dst.N; ++Z)
        for (int Y = 0; Y < Dst.N; ++Y)
            for (int X = 0; X < Dst.N; ++X)
            {
                const size_t I = Dst.At(X, Y, Z);
                const bool Diff = Before.Occ[I] != Dst.Occ[I] || (Dst.Colour && Before.C[I] != Dst.C[I]) ||
                                  (Dst.Normal && Before.Nrm[I] != Dst.Nrm[I]);
                Changed += Diff;
                if (Before.Occ[I] && !Dst.Occ[I]) Gone.push_back({X, Y, Z});
            }
    // sabre.h: the occupied face neighbours of removed voxels get derived normals (from the final
    // occupancy), except, for a replace, those inside the pasted extent (they are the source's).
    if (Dst.Normal)
    {
        static const int D[6][3] = {{-1, 0, 0}, {1, 0, 0}, {0, -1, 0}, {0, 1, 0}, {0, 0, -1}, {0, 0, 1}};
        for (const auto& V : Gone)
            for (const auto& d : D)
            {
                const int Q[3] = {V[0] + d[0], V[1] + d[1], V[2] + d[2]};
                bool Inside = true;
                for (int A = 0; A < 3; ++A) Inside = Inside && Q[A] >= Off[A] && Q[A] < Off[A] + Ext[A];
                if (Mode == SBR_PASTE_REPLACE && Inside) continue;
                uint32_t P;
                if (Dst.Get(Q[0], Q[1], Q[2]) && Dst.Derive(Q[0], Q[1], Q[2], P)) Dst.Nrm[Dst.At(Q[0], Q[1], Q[2])] = P;
            }
    }
    return Changed;
}

// The part [Lo, Lo + Size) of G, as a grid of side N (the rest empty).
Grid SubGrid(const Grid& G, const int* Lo, const int* Size, int N)
{
    Grid Out(N, G.Colour, G.Normal);
    for (int Z = 0; Z < Size[2]; ++Z)
        for (int Y = 0; Y < Size[1]; ++Y)
            for (int X = 0; X < Size[0]; ++X)
            {
                const size_t I = G.At(Lo[0] + X, Lo[1] + Y, Lo[2] + Z);
                if (G.Occ[I]) Out.Set(X, Y, Z, G.Colour ? G.C[I] : 0, G.Normal ? G.Nrm[I] : 0);
            }
    return Out;
}

void ExpectScene(const sbr_svo* S, const Grid& G, const std::string& What)
{
    ASSERT_EQ(SBR_ValidateScene(S), SBR_OK) << What << ": " << SBR_GetLastError();
    ASSERT_EQ(Diff(Expand(S), G), "") << What;
    ASSERT_EQ(CheckSummaries(S), "") << What;
}

ScenePtr Copy(const sbr_svo* S, sbr_ivec3 Min, sbr_ivec3 Max)
{
    sbr_svo* Out = nullptr;
    EXPECT_EQ(SBR_CopyRegion(S, Min, Max, &Out), SBR_OK) << SBR_GetLastError();
    return ScenePtr(Out);
}

struct AttrSet
{
    bool Colour, Normal;
};

} // namespace

TEST(Region, CopyHoldsTheBoxAndPastesBackExactly)
{
    for (const AttrSet A : {AttrSet{true, true}, AttrSet{true, false}, AttrSet{false, false}})
        for (uint64_t Seed = 1; Seed <= 6; ++Seed)
        {
            SCOPED_TRACE("colour " + std::to_string(A.Colour) + " normal " + std::to_string(A.Normal) + " seed " + std::to_string(Seed));
            Grid G(1, false, false);
            ScenePtr S = RandomScene(6, A.Colour, A.Normal, Seed * 7919, G);
            uint64_t R = Seed;
            auto Rand = [&](uint64_t M) { return int(Xorshift(R) % M); };
            for (int K = 0; K < 6; ++K)
            {
                // Aligned boxes (whole subtrees) and unaligned ones of any size.
                int Lo[3], Size[3];
                for (int Ax = 0; Ax < 3; ++Ax)
                {
                    Lo[Ax] = K < 2 ? 16 * Rand(3) : Rand(60);
                    Size[Ax] = K < 2 ? 16 << Rand(2) : 1 + Rand(40);
                    Size[Ax] = std::min(Size[Ax], 64 - Lo[Ax]);
                }
                ScenePtr C = Copy(S.get(), {Lo[0], Lo[1], Lo[2]}, {Lo[0] + Size[0] - 1, Lo[1] + Size[1] - 1, Lo[2] + Size[2] - 1});
                ASSERT_TRUE(C);
                sbr_scene_info I{};
                ASSERT_EQ(SBR_GetSceneInfo(C.get(), &I), SBR_OK);
                const int Big = std::max({Size[0], Size[1], Size[2]});
                ASSERT_LT(1 << (I.MaxDepth - 1), std::max(Big, 2)) << "the least depth holding the box";
                ASSERT_GE(1 << I.MaxDepth, Big);
                ExpectScene(C.get(), SubGrid(G, Lo, Size, 1 << I.MaxDepth), "the copy");
                // Change the box, then paste the copy back over it: the original, exactly.
                sbr_brush B{};
                B.Shape = SBR_BRUSH_SPHERE;
                B.Op = K % 2 ? SBR_BRUSH_REMOVE : SBR_BRUSH_ADD;
                B.Centre = sbr_dvec3{Lo[0] + Size[0] / 2.0, Lo[1] + Size[1] / 2.0, Lo[2] + Size[2] / 2.0};
                B.Radius = std::max(1.0, Big / 3.0);
                B.Colour = 0xFF10E020u;
                ASSERT_EQ(SBR_ApplyBrush(S.get(), &B, nullptr), SBR_OK);
                Grid Brushed = Expand(S.get());
                int Ext[3] = {Size[0], Size[1], Size[2]};
                bool Clipped = false;
                Grid Ref = Brushed;
                const uint64_t WantChanged = PasteReference(Ref, SubGrid(G, Lo, Size, 1 << I.MaxDepth), Ext, Lo, SBR_PASTE_REPLACE, Clipped);
                sbr_paste_result PR{};
                ASSERT_EQ(SBR_PasteRegion(S.get(), C.get(), {Lo[0], Lo[1], Lo[2]}, SBR_PASTE_REPLACE, &PR), SBR_OK) << SBR_GetLastError();
                EXPECT_EQ(PR.Clipped, 0u);
                EXPECT_EQ(PR.VoxelsChanged, WantChanged);
                ExpectScene(S.get(), Ref, "pasted back");
                G = Ref;
            }
        }
}

TEST(Region, PasteInEveryModeAtAnyOffset)
{
    const sbr_paste_mode Modes[3] = {SBR_PASTE_REPLACE, SBR_PASTE_UNION, SBR_PASTE_SUBTRACT};
    // Destination and source attribute sets: equal, and each kind of mismatch.
    const AttrSet Sets[][2] = {{{true, true}, {true, true}},   {{true, true}, {true, false}}, {{true, false}, {true, true}},
                               {{false, false}, {true, true}}, {{true, true}, {false, false}}, {{false, false}, {false, false}},
                               {{true, false}, {false, false}}};
    int Case = 0;
    for (const auto& Set : Sets)
        for (int M = 0; M < 3; ++M)
            for (int K = 0; K < 4; ++K, ++Case)
            {
                SCOPED_TRACE("case " + std::to_string(Case));
                uint64_t R = 1000 + Case;
                auto Rand = [&](uint64_t Mx) { return int(Xorshift(R) % Mx); };
                Grid G(1, false, false), SG(1, false, false);
                ScenePtr Dst = RandomScene(5, Set[0].Colour, Set[0].Normal, 77 + Case, G, 30);
                ScenePtr Whole = RandomScene(4 + Rand(2), Set[1].Colour, Set[1].Normal, 991 + Case, SG, 25);
                // The source: a whole scene, or a box copied out of one (its extent).
                ScenePtr Part;
                const sbr_svo* Src = Whole.get();
                Grid SrcGrid = SG;
                int Ext[3] = {SG.N, SG.N, SG.N};
                if (K >= 2)
                {
                    int Lo[3];
                    for (int A = 0; A < 3; ++A)
                    {
                        Lo[A] = Rand(SG.N / 2);
                        Ext[A] = 1 + Rand(SG.N - Lo[A]);
                    }
                    Part = Copy(Whole.get(), {Lo[0], Lo[1], Lo[2]}, {Lo[0] + Ext[0] - 1, Lo[1] + Ext[1] - 1, Lo[2] + Ext[2] - 1});
                    ASSERT_TRUE(Part);
                    Src = Part.get();
                    SrcGrid = SubGrid(SG, Lo, Ext, 1 << Part->MaxDepth);
                    if (K == 3) // a copy is a scene like any other: edited and compacted, it keeps its extent
                    {
                        sbr_voxel_attr At{0xFF3060F0u, sbrv3{0, 0, 1}};
                        ASSERT_EQ(SBR_InsertVoxel(Part.get(), {0, 0, 0}, &At), SBR_OK) << SBR_GetLastError();
                        ASSERT_EQ(SBR_CompactScene(Part.get()), SBR_OK) << SBR_GetLastError();
                        SrcGrid.Insert(0, 0, 0, At.Colour, At.Normal);
                        ExpectScene(Part.get(), SrcGrid, "the edited copy");
                    }
                }
                // Offsets: aligned, unaligned, and hanging over every side.
                int Off[3];
                for (int A = 0; A < 3; ++A) Off[A] = K == 0 ? 8 * Rand(4) : Rand(G.N + Ext[A]) - Ext[A] / 2 - 2;
                bool Clipped = false;
                const uint64_t WantChanged = PasteReference(G, SrcGrid, Ext, Off, Modes[M], Clipped);
                sbr_paste_result PR{};
                ASSERT_EQ(SBR_PasteRegion(Dst.get(), Src, {Off[0], Off[1], Off[2]}, Modes[M], &PR), SBR_OK) << SBR_GetLastError();
                EXPECT_EQ(PR.Clipped, Clipped ? 1u : 0u);
                EXPECT_EQ(PR.VoxelsChanged, WantChanged);
                ExpectScene(Dst.get(), G, "after the paste");
                // Coarse leaves merge as after single calls: the same voxels inserted one by one
                // into an empty scene give the same numbers of nodes and leaves (scenes without
                // normals, whose records the inserts take exactly as stored).
                if (!Set[0].Normal)
                {
                    ScenePtr One = Empty(5, Set[0].Colour, false);
                    for (int Z = 0; Z < G.N; ++Z)
                        for (int Y = 0; Y < G.N; ++Y)
                            for (int X = 0; X < G.N; ++X)
                                if (G.Get(X, Y, Z))
                                {
                                    sbr_voxel_attr At{G.Colour ? G.C[G.At(X, Y, Z)] : 0u, sbrv3{0, 0, 0}};
                                    ASSERT_EQ(SBR_InsertVoxel(One.get(), {X, Y, Z}, &At), SBR_OK);
                                }
                    sbr_scene_stats A{}, B{};
                    ASSERT_EQ(SBR_GetSceneStats(Dst.get(), &A), SBR_OK);
                    ASSERT_EQ(SBR_GetSceneStats(One.get(), &B), SBR_OK);
                    EXPECT_EQ(A.Nodes, B.Nodes) << "nodes";
                    EXPECT_EQ(A.Leaves, B.Leaves) << "leaves";
                }
            }
}

TEST(Region, PasteOfWhatIsThereChangesNothing)
{
    for (const AttrSet A : {AttrSet{true, true}, AttrSet{false, false}})
    {
        Grid G(1, false, false);
        ScenePtr S = RandomScene(6, A.Colour, A.Normal, 4242, G);
        for (const sbr_ivec3 Lo : {sbr_ivec3{16, 0, 32}, sbr_ivec3{5, 9, 13}})
        {
            ScenePtr C = Copy(S.get(), Lo, {Lo.X + 30, Lo.Y + 40, Lo.Z + 20});
            ASSERT_TRUE(C);
            sbr_change_info Info{};
            ASSERT_EQ(SBR_TakeChanges(S.get(), nullptr, 0, &Info), SBR_OK);
            std::vector<sbr_block_change> Ch(Info.Blocks + 16);
            ASSERT_EQ(SBR_TakeChanges(S.get(), Ch.data(), Ch.size(), &Info), SBR_OK);
            for (const sbr_paste_mode M : {SBR_PASTE_REPLACE, SBR_PASTE_UNION})
            {
                sbr_paste_result PR{};
                ASSERT_EQ(SBR_PasteRegion(S.get(), C.get(), Lo, M, &PR), SBR_OK) << SBR_GetLastError();
                EXPECT_EQ(PR.VoxelsChanged, 0u);
                sbr_edit_stats St{};
                ASSERT_EQ(SBR_GetEditStats(S.get(), &St), SBR_OK);
                EXPECT_EQ(St.ChangedBlocks, 0u) << "a paste that changes nothing lists no block";
            }
            ExpectScene(S.get(), G, "unchanged");
        }
    }
}

TEST(Region, ChangeListNamesOnlyChangedBlocks)
{
    Grid G(1, false, false);
    ScenePtr S = RandomScene(6, true, true, 99, G, 80);
    ScenePtr C = Copy(S.get(), {3, 7, 11}, {40, 44, 50});
    ASSERT_TRUE(C);
    sbr_change_info Info{};
    std::vector<sbr_block_change> Ch(4096);
    ASSERT_EQ(SBR_TakeChanges(S.get(), Ch.data(), Ch.size(), &Info), SBR_OK);
    // A mirror of every block's words before the paste.
    struct Mirror
    {
        std::vector<uint32_t> Nodes, Far;
        std::vector<uint8_t> Attr;
    };
    auto Take = [&](uint32_t B) {
        sbr_block_data D{};
        EXPECT_EQ(SBR_GetBlockData(S.get(), B, &D), SBR_OK);
        Mirror M;
        M.Nodes.assign(D.Nodes, D.Nodes + D.NodeCount);
        if (D.AttrBase) M.Nodes.insert(M.Nodes.end(), D.AttrBase, D.AttrBase + D.NodeCount);
        M.Far.assign(D.FarPtrs, D.FarPtrs + 2 * size_t(D.FarPtrCount));
        M.Attr.assign(D.AttrRecords, D.AttrRecords + D.AttrBytes);
        return M;
    };
    std::vector<Mirror> Before;
    for (uint32_t B = 0; B < Info.Blocks; ++B) Before.push_back(Take(B));
    sbr_paste_result PR{};
    ASSERT_EQ(SBR_PasteRegion(S.get(), C.get(), {20, 17, 9}, SBR_PASTE_REPLACE, &PR), SBR_OK) << SBR_GetLastError();
    ASSERT_GT(PR.VoxelsChanged, 0u);
    ASSERT_EQ(SBR_TakeChanges(S.get(), Ch.data(), Ch.size(), &Info), SBR_OK);
    std::vector<uint8_t> Listed(Info.Blocks, 0);
    for (size_t I = 0; I < size_t(Info.Blocks) + 4096 && I < Ch.size(); ++I)
        if (I < Ch.size() && Ch[I].Block < Info.Blocks) Listed[Ch[I].Block] = 1;
    // A listed block changed (or is new)...
    for (uint32_t B = 0; B < Info.Blocks; ++B)
    {
        if (!Listed[B] || B >= Before.size()) continue;
        const Mirror Now = Take(B);
        EXPECT_FALSE(Now.Nodes == Before[B].Nodes && Now.Far == Before[B].Far && Now.Attr == Before[B].Attr)
            << "block " << B << " is listed but its words did not change";
    }
    // ... and every word the tree reaches in a block not listed is as it was.
    const sbr_svo& Sc = *S;
    std::function<void(sbr::NodeRef)> Walk = [&](sbr::NodeRef R) {
        const uint32_t W = Sc.Node(R);
        if (!Listed[R.Blk])
        {
            const Mirror& M = Before[R.Blk];
            const uint32_t Count = uint32_t(M.Nodes.size() / (Sc.AttrStride ? 2 : 1));
            ASSERT_LT(R.Slot, Count) << "block " << R.Blk;
            EXPECT_EQ(W, M.Nodes[R.Slot]) << "node " << R.Blk << ":" << R.Slot << " changed, its block is not listed";
            if (sbr::IsFar(W) && sbr::NonLeafMask(W))
            {
                const sbr::FarPtr& F = Sc.Blocks[R.Blk]->FarPtrs[sbr::ChildPtr(W)];
                EXPECT_EQ(F.BlkIndex, M.Far[2 * sbr::ChildPtr(W)]);
                EXPECT_EQ(F.NodeOffset, M.Far[2 * sbr::ChildPtr(W) + 1]);
            }
            if (Sc.AttrStride)
            {
                const uint32_t Base = sbr::FirstRecord(*Sc.Blocks[R.Blk], R.Slot);
                EXPECT_EQ(Base, M.Nodes[Count + R.Slot]);
                const size_t Lo = size_t(Base) * Sc.AttrStride, Hi = Lo + sbr::PopCount(sbr::OccupiedMask(W)) * Sc.AttrStride;
                ASSERT_LE(Hi, M.Attr.size());
                EXPECT_EQ(std::memcmp(Sc.Blocks[R.Blk]->Records().data() + Lo, M.Attr.data() + Lo, Hi - Lo), 0);
            }
        }
        for (uint32_t M = sbr::NonLeafMask(W); M; M &= M - 1) Walk(Sc.Child(R, sbr::LowBit32(M)));
    };
    Walk(Sc.Root);
}

TEST(Region, BadArguments)
{
    Grid G(1, false, false);
    ScenePtr S = RandomScene(5, true, true, 5, G, 10);
    sbr_svo* Out = reinterpret_cast<sbr_svo*>(uintptr_t(1));
    EXPECT_EQ(SBR_CopyRegion(nullptr, {0, 0, 0}, {1, 1, 1}, &Out), SBR_ERROR_NULL_POINTER);
    EXPECT_EQ(Out, nullptr);
    EXPECT_EQ(SBR_CopyRegion(S.get(), {0, 0, 0}, {1, 1, 1}, nullptr), SBR_ERROR_NULL_POINTER);
    EXPECT_EQ(SBR_CopyRegion(S.get(), {4, 0, 0}, {3, 1, 1}, &Out), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_NE(std::string(SBR_GetLastError()).find("axis 0"), std::string::npos) << SBR_GetLastError();
    EXPECT_EQ(SBR_CopyRegion(S.get(), {32, 0, 0}, {40, 1, 1}, &Out), SBR_ERROR_OUT_OF_RANGE);
    EXPECT_EQ(SBR_CopyRegion(S.get(), {-9, 0, 0}, {-1, 1, 1}, &Out), SBR_ERROR_OUT_OF_RANGE);
    EXPECT_EQ(Out, nullptr);
    // A box hanging out of the scene is clipped to it.
    ScenePtr C = Copy(S.get(), {-100, 30, -5}, {2, 1000, 3});
    ASSERT_TRUE(C);
    int Lo[3] = {0, 30, 0}, Size[3] = {3, 2, 4};
    ExpectScene(C.get(), SubGrid(G, Lo, Size, 4), "clipped copy");
    EXPECT_EQ(SBR_PasteRegion(nullptr, C.get(), {0, 0, 0}, SBR_PASTE_UNION, nullptr), SBR_ERROR_NULL_POINTER);
    EXPECT_EQ(SBR_PasteRegion(S.get(), nullptr, {0, 0, 0}, SBR_PASTE_UNION, nullptr), SBR_ERROR_NULL_POINTER);
    EXPECT_EQ(SBR_PasteRegion(S.get(), S.get(), {0, 0, 0}, SBR_PASTE_UNION, nullptr), SBR_ERROR_INVALID_ARGUMENT);
    const sbr_paste_mode Bad = sbr_paste_mode(3); // no mode (inside the enum's range of values)
    EXPECT_EQ(SBR_PasteRegion(S.get(), C.get(), {0, 0, 0}, Bad, nullptr), SBR_ERROR_INVALID_ARGUMENT);
    // Entirely outside: nothing changes, and the result says it was clipped.
    sbr_paste_result PR{};
    EXPECT_EQ(SBR_PasteRegion(S.get(), C.get(), {INT32_MAX, INT32_MIN, 0}, SBR_PASTE_REPLACE, &PR), SBR_OK);
    EXPECT_EQ(PR.Clipped, 1u);
    EXPECT_EQ(PR.VoxelsChanged, 0u);
    ExpectScene(S.get(), G, "unchanged");
}
