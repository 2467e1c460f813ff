// Dynamic edit tests: random edits against a dense reference grid, insert-a-box equals
// build-the-box, delete everything then compact, ray-after-insert, bad input, allocation
// failure in the middle of edits, change tracking replayed onto a mirror, memory after
// compaction against a fresh build. Expected values come from edit_reference.h's own grid.
#include "edit_reference.h"
#include "test_scenes.h"

#include "edit/edit.h" // EditState::Cells: whether the single-voxel paths ran from the cell table

#include <algorithm>
#include <functional>
#include <map>

using namespace edit_test;

namespace {

sbr_scene_stats Stats(const sbr_svo* S)
{
    sbr_scene_stats St{};
    EXPECT_EQ(SBR_GetSceneStats(S, &St), SBR_OK) << SBR_GetLastError();
    return St;
}
sbr_edit_stats EStats(const sbr_svo* S)
{
    sbr_edit_stats St{};
    EXPECT_EQ(SBR_GetEditStats(S, &St), SBR_OK) << SBR_GetLastError();
    return St;
}

// A shape sampler over a grid (3D prefix sums): EMPTY, FULL or PARTIAL per box.
struct GridSampler
{
    int N;
    std::vector<uint32_t> P; // (N+1)^3 prefix counts
    explicit GridSampler(const Grid& G) : N(G.N), P(size_t(N + 1) * (N + 1) * (N + 1))
    {
        auto I = [&](int x, int y, int z) { return (size_t(z) * (N + 1) + y) * (N + 1) + x; };
        for (int z = 1; z <= N; ++z)
            for (int y = 1; y <= N; ++y)
                for (int x = 1; x <= N; ++x)
                    P[I(x, y, z)] = G.Occ[G.At(x - 1, y - 1, z - 1)] + P[I(x - 1, y, z)] + P[I(x, y - 1, z)] + P[I(x, y, z - 1)] -
                                    P[I(x - 1, y - 1, z)] - P[I(x - 1, y, z - 1)] - P[I(x, y - 1, z - 1)] + P[I(x - 1, y - 1, z - 1)];
    }
    uint64_t Count(const sbr_box& B) const
    {
        auto I = [&](int x, int y, int z) { return (size_t(z) * (N + 1) + y) * (N + 1) + x; };
        int x0 = B.Min.X, y0 = B.Min.Y, z0 = B.Min.Z, x1 = x0 + B.Size, y1 = y0 + B.Size, z1 = z0 + B.Size;
        return int64_t(P[I(x1, y1, z1)]) - P[I(x0, y1, z1)] - P[I(x1, y0, z1)] - P[I(x1, y1, z0)] + P[I(x0, y0, z1)] +
               P[I(x0, y1, z0)] + P[I(x1, y0, z0)] - P[I(x0, y0, z0)];
    }
    static sbr_shape_class Fn(sbr_box B, const sbr_svo*, const void* U)
    {
        const GridSampler* G = static_cast<const GridSampler*>(U);
        uint64_t C = G->Count(B);
        if (!C) return SBR_SHAPE_EMPTY;
        return C == uint64_t(B.Size) * B.Size * B.Size ? SBR_SHAPE_FULL : SBR_SHAPE_PARTIAL;
    }
};

ScenePtr BuildFrom(const GridSampler& GS, uint32_t D)
{
    sbr_scene_desc Desc{};
    Desc.MaxDepth = D;
    Desc.Shape.SamplerFn = &GridSampler::Fn;
    Desc.Shape.UserData = &GS;
    Desc.Threads = 1;
    sbr_svo* S = nullptr;
    EXPECT_EQ(SBR_CreateScene(&Desc, &S), SBR_OK) << SBR_GetLastError();
    return ScenePtr(S);
}

TEST(Edit, PropertyGeometry) { PropertyRun(7, false, false, 200000, 1000, 42, 0); }
TEST(Edit, PropertyAttributes) { PropertyRun(7, true, true, 60000, 1000, 7, 0); }
TEST(Edit, PropertyNoAutoCompaction) { PropertyRun(6, true, false, 20000, 500, 9, -1); }

// Single-voxel edits only (no brush, so the fast path's cell table stays in use): a sphere shell,
// then random inserts and deletes, uniform and clustered (so arrays at the table's level grow,
// shrink and empty, and full blocks make the edits move subtrees). The validator compares the
// table with a fresh walk whenever it is in use; the grid checks what the edits did.
// Every edit path on a colour+normal scene built from a voxel list (so the first edit meets the
// built rank directory): single inserts and deletes, brushes, and batch inserts, paints and
// deletes, against the dense grid, with the validator (group runs, the free record table, empty
// free slots) after each batch; then a compaction. In the _tiny build the blocks are small, so
// arrays move between blocks and groups re-lay often.
TEST(Edit, GroupRunsThroughEveryEditPath)
{
    const uint32_t D = 6;
    const int N = 1 << D;
    Grid G(N, true, true), Got(N, true, true);
    uint64_t R = 77;
    auto Rand = [&](uint64_t M) { return Xorshift(R) % M; };
    auto Colour = [&]() { return SBR_PackColour(sbrv3{float(Rand(4)) / 3.f, float(Rand(4)) / 3.f, 0.5f}); };
    const sbrv3 Normals[3] = {{1, 0, 0}, {0, -1, 0}, {0.6f, 0, 0.8f}};
    std::vector<uint64_t> Codes;
    std::vector<uint32_t> Cols, Nrms;
    for (int I = 0; I < 20000; ++I)
    {
        const int X = N / 4 + int(Rand(N / 2)), Y = N / 4 + int(Rand(N / 2)), Z = N / 4 + int(Rand(N / 2));
        if (G.Get(X, Y, Z)) continue;
        const uint32_t C = Colour(), Nm = SBR_PackNormal(Normals[Rand(3)]);
        G.Set(X, Y, Z, C, Nm);
        Codes.push_back(SBR_MortonEncode(sbr_ivec3{X, Y, Z}));
        Cols.push_back(C);
        Nrms.push_back(Nm);
    }
    sbr_voxel_list_desc VD{};
    VD.MaxDepth = D;
    VD.Codes = Codes.data();
    VD.Count = Codes.size();
    VD.Colours = Cols.data();
    VD.Normals = Nrms.data();
    VD.Threads = 1;
    sbr_svo* Raw = nullptr;
    ASSERT_EQ(SBR_CreateSceneFromVoxels(&VD, &Raw), SBR_OK) << SBR_GetLastError();
    ScenePtr S(Raw);
    auto Check = [&](const std::string& What) {
        ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << What << ": " << SBR_GetLastError();
        ExpandInto(S.get(), Got);
        ASSERT_EQ(Diff(Got, G), "") << What;
        // (No CheckSummaries: the build's interior normals come from its leaf sums, not from the
        // child records that rule recomputes, so untouched built nodes differ from it.)
    };
    for (int Round = 0; Round < 60; ++Round)
    {
        const std::string What = "round " + std::to_string(Round);
        for (int Op = 0; Op < 40; ++Op) // single voxels and small brushes
        {
            const int X = N / 4 + int(Rand(N / 2)), Y = N / 4 + int(Rand(N / 2)), Z = N / 4 + int(Rand(N / 2));
            const uint64_t K = Rand(10);
            if (K < 4)
            {
                const sbr_voxel_attr A{Colour(), Normals[Rand(3)]};
                ASSERT_EQ(SBR_InsertVoxel(S.get(), sbr_ivec3{X, Y, Z}, &A), SBR_OK) << SBR_GetLastError();
                G.Insert(X, Y, Z, A.Colour, A.Normal);
            }
            else if (K < 7)
            {
                ASSERT_EQ(SBR_DeleteVoxel(S.get(), sbr_ivec3{X, Y, Z}), SBR_OK) << SBR_GetLastError();
                G.Delete(X, Y, Z);
            }
            else
            {
                sbr_brush B{};
                B.Shape = Rand(2) ? SBR_BRUSH_SPHERE : SBR_BRUSH_BOX;
                B.Op = K == 7 ? SBR_BRUSH_ADD : K == 8 ? SBR_BRUSH_REMOVE : SBR_BRUSH_PAINT;
                B.Centre = sbr_dvec3{X + 0.5, Y + 0.5, Z + 0.5};
                B.Radius = 0.5 + double(Rand(4));
                B.HalfExtent = sbr_dvec3{B.Radius, 0.5 + double(Rand(3)), 1.5};
                B.Colour = Colour();
                B.Normal = sbrv3{0, 0, 1};
                uint64_t Changed = 0;
                ASSERT_EQ(SBR_ApplyBrush(S.get(), &B, &Changed), SBR_OK) << SBR_GetLastError();
                ASSERT_EQ(Changed, G.Brush(B)) << What;
            }
        }
        Check(What + " singles and brushes");
        // A batch: entries with duplicates (the last one wins), explicit colours and normals.
        std::vector<sbr_ivec3> V;
        std::vector<uint32_t> C;
        std::vector<sbrv3> Nv;
        for (size_t I = 0, Count = 1 + Rand(300); I < Count; ++I)
        {
            if (I && Rand(4) == 0) V.push_back(V[Rand(V.size())]);
            else V.push_back(sbr_ivec3{N / 4 + int(Rand(N / 2)), N / 4 + int(Rand(N / 2)), N / 4 + int(Rand(N / 2))});
            C.push_back(Colour());
            Nv.push_back(Normals[Rand(3)]);
        }
        std::map<size_t, size_t> Last; // grid index -> last entry
        for (size_t I = 0; I < V.size(); ++I) Last[G.At(V[I].X, V[I].Y, V[I].Z)] = I;
        sbr_voxel_values Vals{};
        Vals.Colours = C.data();
        Vals.Normals = Nv.data();
        sbr_batch_result Res{};
        const int Kind = Round % 3;
        if (Kind == 0)
        {
            ASSERT_EQ(SBR_InsertVoxels(S.get(), V.data(), V.size(), &Vals, nullptr, &Res), SBR_OK) << SBR_GetLastError();
            for (const auto& KV : Last) G.Set(V[KV.second].X, V[KV.second].Y, V[KV.second].Z, C[KV.second], SBR_PackNormal(Nv[KV.second]));
        }
        else if (Kind == 1)
        {
            Vals.Normals = nullptr; // paint the colours alone
            ASSERT_EQ(SBR_PaintVoxels(S.get(), V.data(), V.size(), &Vals, nullptr, &Res), SBR_OK) << SBR_GetLastError();
            for (const auto& KV : Last)
                if (G.Occ[KV.first]) G.C[KV.first] = C[KV.second];
        }
        else
        {
            ASSERT_EQ(SBR_DeleteVoxels(S.get(), V.data(), V.size(), nullptr, &Res), SBR_OK) << SBR_GetLastError();
            std::vector<sbr_ivec3> Gone;
            for (const auto& KV : Last)
            {
                const sbr_ivec3 P = V[KV.second];
                if (!G.Get(P.X, P.Y, P.Z)) continue;
                G.Clear(P.X, P.Y, P.Z);
                Gone.push_back(P);
            }
            static const int Dn[6][3] = {{-1, 0, 0}, {1, 0, 0}, {0, -1, 0}, {0, 1, 0}, {0, 0, -1}, {0, 0, 1}};
            for (const sbr_ivec3& P : Gone) // the exposed neighbours, from the final occupancy
                for (const auto& d : Dn)
                {
                    uint32_t Nm;
                    if (G.Get(P.X + d[0], P.Y + d[1], P.Z + d[2]) && G.Derive(P.X + d[0], P.Y + d[1], P.Z + d[2], Nm))
                        G.Nrm[G.At(P.X + d[0], P.Y + d[1], P.Z + d[2])] = Nm;
                }
        }
        Check(What + " batch kind " + std::to_string(Kind));
    }
    ASSERT_EQ(SBR_CompactScene(S.get()), SBR_OK) << SBR_GetLastError();
    Check("after compaction");
}

TEST(Edit, PointEditsKeepTheCellTable)
{
    const uint32_t D = 7;
    const int N = 1 << D;
    sbr_sphere_params SP{};
    SP.Centre = sbr_dvec3{N / 2.0, N / 2.0, N / 2.0};
    SP.Radius = 0.45 * N;
    sbr_scene_desc Desc{};
    Desc.MaxDepth = D;
    Desc.Shape = SBR_SphereShellSampler(&SP);
    Desc.Threads = 1;
    sbr_svo* Built = nullptr;
    ASSERT_EQ(SBR_CreateScene(&Desc, &Built), SBR_OK) << SBR_GetLastError();
    ScenePtr S(Built);
    Grid G = Expand(S.get()), Got(N, false, false);
    uint64_t R = 11;
    auto Rand = [&](uint64_t M) { return int(Xorshift(R) % M); };
    std::vector<sbr_ivec3> Done;
    uint32_t Checks = 0, WithTable = 0;
    for (uint32_t Op = 1; Op <= 60000; ++Op)
    {
        sbr_ivec3 V{Rand(N), Rand(N), Rand(N)};
        if (Rand(3) == 0) V = sbr_ivec3{N / 4 + Rand(N / 8), N / 4 + Rand(N / 8), N / 2 + Rand(N / 8)};
        const bool Again = !Done.empty() && Rand(5) < 2; // revisit an earlier insert (a delete that hits)
        if (Again) V = Done[size_t(Rand(int(Done.size())))];
        if (Op > 30000 ? Rand(3) != 0 : Again)
        {
            ASSERT_EQ(SBR_DeleteVoxel(S.get(), V), SBR_OK) << SBR_GetLastError();
            G.Delete(V.X, V.Y, V.Z);
        }
        else
        {
            ASSERT_EQ(SBR_InsertVoxel(S.get(), V, nullptr), SBR_OK) << SBR_GetLastError();
            G.Insert(V.X, V.Y, V.Z, 0, sbrv3{0, 0, 0});
            Done.push_back(V);
        }
        if (Op % 500 == 0)
        {
            ++Checks;
            WithTable += S->Edit->Cells.Valid;
            ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << "op " << Op << ": " << SBR_GetLastError();
        }
        if (Op % 5000 == 0)
        {
            ExpandInto(S.get(), Got);
            ASSERT_EQ(Diff(Got, G), "") << "op " << Op;
        }
    }
    EXPECT_GE(WithTable * 4, Checks) << "the table was in use at " << WithTable << " of " << Checks << " checks";
    ASSERT_EQ(SBR_CompactScene(S.get()), SBR_OK);
    EXPECT_FALSE(S->Edit->Cells.Valid); // a compaction moves every node
    ASSERT_EQ(SBR_InsertVoxel(S.get(), sbr_ivec3{1, 2, 3}, nullptr), SBR_OK);
    G.Insert(1, 2, 3, 0, sbrv3{0, 0, 0});
    ExpandInto(S.get(), Got);
    EXPECT_EQ(Diff(Got, G), "");
    EXPECT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << SBR_GetLastError();
}

// An empty geometry scene of depth 7, its dense grid beside it, and 300 scattered voxels inserted
// one by one (so that the fast path's cell table gets built).
struct TabledScene
{
    static constexpr uint32_t D = 7;
    static constexpr int N = 1 << D;
    ScenePtr S;
    Grid G{N, false, false}, Got{N, false, false}; // the reference, and the scene expanded
    TabledScene()
    {
        sbr_empty_scene_desc Desc{};
        Desc.MaxDepth = D;
        sbr_svo* Made = nullptr;
        EXPECT_EQ(SBR_CreateEmptyScene(&Desc, &Made), SBR_OK) << SBR_GetLastError();
        S.reset(Made);
        for (int I = 0; I < 300 && S; ++I) Insert((I * 37) % N, (I * 11) % N, (I * 5 + 64) % N);
    }
    void Insert(int X, int Y, int Z)
    {
        ASSERT_EQ(SBR_InsertVoxel(S.get(), sbr_ivec3{X, Y, Z}, nullptr), SBR_OK) << SBR_GetLastError();
        G.Insert(X, Y, Z, 0, sbrv3{0, 0, 0});
    }
    bool Tabled() const { return S && S->Edit && S->Edit->Cells.Valid; }
};

// Single-voxel edits the general engine does (eight voxels merging into a coarse leaf, a coarse
// leaf split by a delete) keep the cell table: it is refreshed around the voxel, not dropped.
TEST(Edit, EngineVoxelEditsKeepTheCellTable)
{
    TabledScene T;
    ASSERT_TRUE(T.Tabled());
    // Whole 2x2x2 boxes, the eighth voxel of each merging (the engine), then one voxel of each
    // deleted again (the coarse leaf splits: the engine).
    for (int B = 0; B < 40; ++B)
    {
        const int X0 = (B * 22) % (T.N - 2) & ~1, Y0 = (B * 46 + 8) % (T.N - 2) & ~1, Z0 = (B * 14 + 2) % (T.N - 2) & ~1;
        for (int I = 0; I < 8; ++I) T.Insert(X0 + (I & 1), Y0 + (I >> 1 & 1), Z0 + (I >> 2));
        EXPECT_TRUE(T.S->Edit->Cells.Valid) << "box " << B << ": a merge dropped the table";
        ASSERT_EQ(SBR_ValidateScene(T.S.get()), SBR_OK) << "box " << B << ": " << SBR_GetLastError();
    }
    for (int B = 0; B < 40; ++B)
    {
        const int X0 = (B * 22) % (T.N - 2) & ~1, Y0 = (B * 46 + 8) % (T.N - 2) & ~1, Z0 = (B * 14 + 2) % (T.N - 2) & ~1;
        ASSERT_EQ(SBR_DeleteVoxel(T.S.get(), sbr_ivec3{X0 + 1, Y0, Z0 + 1}), SBR_OK) << SBR_GetLastError();
        T.G.Delete(X0 + 1, Y0, Z0 + 1);
        EXPECT_TRUE(T.S->Edit->Cells.Valid) << "box " << B << ": a split dropped the table";
        ASSERT_EQ(SBR_ValidateScene(T.S.get()), SBR_OK) << "box " << B << ": " << SBR_GetLastError(); // compares the table with a fresh walk
    }
    ExpandInto(T.S.get(), T.Got);
    EXPECT_EQ(Diff(T.Got, T.G), "");
}

// Single-voxel deletes beside coarse leaves: the node that keeps a child then keeps only leaves
// (its last stored child goes, with its pointer: far ones too, in the tiny-block build). Boxes of
// side 2 and 4 merge into coarse leaves (the engine); voxels in the seven other octants hang branches
// beside each (arrays that grow, and with tiny blocks move to other blocks); deleting them empties
// one or two levels below the node (geometry-only scenes: the fast path's delete from the cell table).
TEST(Edit, DeletesBesideCoarseLeaves)
{
    TabledScene T;
    ASSERT_TRUE(T.Tabled());
    struct Box
    {
        int X, Y, Z, Side;
        // the far corner of octant O of the box's cell (side 2 * Side; the box is octant 0)
        sbr_ivec3 Corner(int O) const
        {
            return sbr_ivec3{X + (O & 1) * Side + Side - 1, Y + (O >> 1 & 1) * Side + Side - 1, Z + (O >> 2) * Side + Side - 1};
        }
    };
    std::vector<Box> Boxes;
    // Eight cells side by side in each node of the level above them (their arrays then outgrow a
    // quarter of a tiny block, so that full blocks move the cells' own arrays, far from them).
    for (int B = 0; B < 64; ++B) // side 2: eight regions of eight cells of side 4
        Boxes.push_back(Box{(B & 1) * 4 + B / 8 % 4 * 32, (B >> 1 & 1) * 4 + B / 32 * 32, (B >> 2 & 1) * 4 + 64, 2});
    for (int B = 0; B < 16; ++B) // side 4: two regions of eight cells of side 8
        Boxes.push_back(Box{(B & 1) * 8 + B / 8 * 32, (B >> 1 & 1) * 8 + 96, (B >> 2 & 1) * 8 + 16, 4});
    const int Octants[7] = {1, 2, 3, 4, 5, 6, 7}; // deleted in this order: octant 7's goes last, alone beside the leaf
    for (const Box& B : Boxes)
    {
        for (int Z = 0; Z < B.Side; ++Z)
            for (int Y = 0; Y < B.Side; ++Y)
                for (int X = 0; X < B.Side; ++X) T.Insert(B.X + X, B.Y + Y, B.Z + Z);
        for (int O : Octants)
        {
            const sbr_ivec3 V = B.Corner(O);
            T.Insert(V.X, V.Y, V.Z);
        }
    }
    ExpandInto(T.S.get(), T.Got);
    ASSERT_EQ(Diff(T.Got, T.G), "");
    const uint64_t Nodes = Stats(T.S.get()).Nodes;
    for (int O : Octants)
        for (size_t I = 0; I < Boxes.size(); ++I)
        {
            const sbr_ivec3 V = Boxes[I].Corner(O);
            ASSERT_EQ(SBR_DeleteVoxel(T.S.get(), V), SBR_OK) << SBR_GetLastError();
            T.G.Delete(V.X, V.Y, V.Z);
            EXPECT_TRUE(T.S->Edit->Cells.Valid) << "box " << I << ", octant " << O;
            ASSERT_EQ(SBR_ValidateScene(T.S.get()), SBR_OK) << "box " << I << ", octant " << O << ": " << SBR_GetLastError();
        }
    ExpandInto(T.S.get(), T.Got);
    EXPECT_EQ(Diff(T.Got, T.G), "");
    EXPECT_LT(Stats(T.S.get()).Nodes, Nodes); // the branches went
}

TEST(Edit, InsertBoxEqualsBuildBox)
{
    const uint32_t D = 6;
    sbr_box_params BP{};
    BP.Min = sbr_ivec3{3, 8, 0};
    BP.Max = sbr_ivec3{41, 40, 33};
    sbr_scene_desc Desc{};
    Desc.MaxDepth = D;
    Desc.Shape = SBR_BoxSampler(&BP);
    Desc.Threads = 1;
    sbr_svo* Built = nullptr;
    ASSERT_EQ(SBR_CreateScene(&Desc, &Built), SBR_OK);
    ScenePtr B(Built);
    ScenePtr S = Empty(D, false, false);
    std::vector<sbr_ivec3> V;
    for (int z = BP.Min.Z; z < BP.Max.Z; ++z)
        for (int y = BP.Min.Y; y < BP.Max.Y; ++y)
            for (int x = BP.Min.X; x < BP.Max.X; ++x) V.push_back(sbr_ivec3{x, y, z});
    uint64_t R = 5;
    for (size_t I = V.size(); I > 1; --I) std::swap(V[I - 1], V[Xorshift(R) % I]);
    for (const sbr_ivec3& P : V) ASSERT_EQ(SBR_InsertVoxel(S.get(), P, nullptr), SBR_OK);
    ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << SBR_GetLastError();
    sbr_scene_stats A = Stats(S.get()), Bs = Stats(B.get());
    EXPECT_EQ(A.Voxels, Bs.Voxels);
    EXPECT_EQ(A.Nodes, Bs.Nodes);
    EXPECT_EQ(A.Leaves, Bs.Leaves);
    ASSERT_EQ(SBR_CompactScene(S.get()), SBR_OK);
    A = Stats(S.get());
    EXPECT_EQ(A.Nodes, Bs.Nodes);
    EXPECT_LE(A.Blocks, Bs.Blocks); // packed at least as tightly as the build
    EXPECT_LE(double(A.GeometryBytes), 1.05 * double(Bs.GeometryBytes));
    EXPECT_EQ(Diff(Expand(S.get()), Expand(B.get())), "");
}

TEST(Edit, DeleteEverythingThenCompact)
{
    sbr_sphere_params SP{};
    SP.Centre = sbr_dvec3{32, 32, 32};
    SP.Radius = 27;
    sbr_scene_desc Desc{};
    Desc.MaxDepth = 6;
    Desc.Shape = SBR_SphereShellSampler(&SP);
    Desc.Colour = SBR_SphereColourSampler(&SP);
    Desc.Normal = SBR_SphereNormalSampler(&SP);
    sbr_svo* Raw = nullptr;
    ASSERT_EQ(SBR_CreateScene(&Desc, &Raw), SBR_OK);
    ScenePtr S(Raw);
    sbr_edit_options O{};
    O.CompactWaste = -1;
    ASSERT_EQ(SBR_SetEditOptions(S.get(), &O), SBR_OK);
    Grid G = Expand(S.get());
    ASSERT_GT(G.Count(), 1000u);
    int K = 0;
    for (int z = 0; z < G.N; ++z)
        for (int y = 0; y < G.N; ++y)
            for (int x = 0; x < G.N; ++x)
                if (G.Get(x, y, z))
                {
                    ASSERT_EQ(SBR_DeleteVoxel(S.get(), sbr_ivec3{x, y, z}), SBR_OK) << SBR_GetLastError();
                    if (++K % 997 == 0) { ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << SBR_GetLastError(); }
                }
    ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(Stats(S.get()).Voxels, 0u);
    EXPECT_GT(EStats(S.get()).WastedSlots, 0u);
    ASSERT_EQ(SBR_CompactScene(S.get()), SBR_OK);
    ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << SBR_GetLastError();
    sbr_scene_stats St = Stats(S.get());
    sbr_edit_stats E = EStats(S.get());
    EXPECT_EQ(St.Nodes, 1u);
    EXPECT_EQ(St.Blocks, 1u);
    EXPECT_EQ(St.FarPtrs, 0u);
    EXPECT_EQ(E.UsedSlots, 1u);
    EXPECT_EQ(E.WastedSlots, 0u);
    EXPECT_EQ(E.WastedRecords, 0u);
    EXPECT_EQ(E.WastedFarPtrs, 0u);
}

// A remove brush exposes voxels; like a single delete, their normals are re-derived from their
// neighbours (checked against the grid, which does the same from the voxels the brush removed).
TEST(Edit, RemoveBrushRefreshesExposedNormals)
{
    ScenePtr S = Empty(6, true, true);
    Grid G(64, true, true);
    sbr_brush B{};
    B.Shape = SBR_BRUSH_BOX;
    B.Op = SBR_BRUSH_ADD;
    B.Centre = sbr_dvec3{32, 20, 32};
    B.HalfExtent = sbr_dvec3{20, 8, 20};
    B.Colour = 0xFF336699u;
    B.Normal = sbrv3{0, 1, 0};
    ASSERT_EQ(SBR_ApplyBrush(S.get(), &B, nullptr), SBR_OK) << SBR_GetLastError();
    G.Brush(B);
    const uint32_t Up = SBR_PackNormal(sbrv3{0, 1, 0});
    for (int K = 0; K < 3; ++K)
    {
        sbr_brush R{};
        R.Shape = K == 1 ? SBR_BRUSH_BOX : SBR_BRUSH_SPHERE;
        R.Op = SBR_BRUSH_REMOVE;
        R.Centre = sbr_dvec3{20.0 + 11 * K, 28.5, 25.25 + 6 * K};
        R.Radius = 4.5 + K;
        R.HalfExtent = sbr_dvec3{3, 5, 2.5};
        uint64_t Changed = 0;
        ASSERT_EQ(SBR_ApplyBrush(S.get(), &R, &Changed), SBR_OK) << SBR_GetLastError();
        ASSERT_EQ(Changed, G.Brush(R));
        ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << SBR_GetLastError();
        ASSERT_EQ(Diff(Expand(S.get()), G), "") << "brush " << K;
    }
    size_t Refreshed = 0;
    for (size_t I = 0; I < G.Occ.size(); ++I) Refreshed += G.Occ[I] && G.Nrm[I] != Up;
    EXPECT_GT(Refreshed, 100u); // the check above compared real changes
    // Turned off: the normals stay as they were.
    ScenePtr T = Empty(6, true, true);
    sbr_edit_options O{};
    O.KeepNeighbourNormals = 1;
    ASSERT_EQ(SBR_SetEditOptions(T.get(), &O), SBR_OK);
    ASSERT_EQ(SBR_ApplyBrush(T.get(), &B, nullptr), SBR_OK);
    sbr_brush R{};
    R.Shape = SBR_BRUSH_SPHERE;
    R.Op = SBR_BRUSH_REMOVE;
    R.Centre = sbr_dvec3{20, 28.5, 25.25};
    R.Radius = 4.5;
    ASSERT_EQ(SBR_ApplyBrush(T.get(), &R, nullptr), SBR_OK);
    Grid H = Expand(T.get());
    for (size_t I = 0; I < H.Occ.size(); ++I)
        if (H.Occ[I]) { ASSERT_EQ(H.Nrm[I], Up); }
}

// The first attribute edit of a built scene fills every node's weight (on worker threads when the
// tree is large: a d = 9 shell has about 330,000 nodes); the weights and every interior record
// then agree with the voxels below them, and go on agreeing through single edits and brushes.
TEST(Edit, FirstEditWeighsTheBuiltTree)
{
    sbr_sphere_params P;
    sbr_svo* Raw = nullptr;
    ASSERT_EQ(sbr_test::CreateShell(9, true, P, &Raw), SBR_OK) << SBR_GetLastError();
    ScenePtr S(Raw);
    ASSERT_GT(Stats(S.get()).Nodes, 300000u); // past the size that goes to worker threads
    ASSERT_EQ(SBR_DeleteVoxel(S.get(), sbr_ivec3{256, 256, 26}), SBR_OK) << SBR_GetLastError();
    ASSERT_TRUE(S->Edit && S->Edit->Weights);
    ASSERT_EQ(CheckSummaries(S.get()), "");
    sbr_brush B{};
    B.Shape = SBR_BRUSH_SPHERE;
    B.Op = SBR_BRUSH_REMOVE;
    B.Centre = sbr_dvec3{256, 40, 256};
    B.Radius = 9;
    ASSERT_EQ(SBR_ApplyBrush(S.get(), &B, nullptr), SBR_OK) << SBR_GetLastError();
    const sbr_voxel_attr A{0xFF2040A0u, sbrv3{0, 0, 0}};
    for (int K = 0; K < 50; ++K) ASSERT_EQ(SBR_InsertVoxel(S.get(), sbr_ivec3{250 + K, 45, 250}, &A), SBR_OK);
    ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(CheckSummaries(S.get()), "");
}

TEST(Edit, CoarseBrushes)
{
    ScenePtr S = Empty(9, true, false);
    sbr_brush B{};
    B.Shape = SBR_BRUSH_BOX;
    B.Op = SBR_BRUSH_ADD;
    B.Centre = sbr_dvec3{128, 128, 128};
    B.HalfExtent = sbr_dvec3{128, 128, 128}; // exactly octant 0
    uint64_t Changed = 0;
    ASSERT_EQ(SBR_ApplyBrush(S.get(), &B, &Changed), SBR_OK);
    EXPECT_EQ(Changed, 256u * 256 * 256);
    sbr_scene_stats St = Stats(S.get());
    EXPECT_EQ(St.Nodes, 1u);
    EXPECT_EQ(St.Leaves, 1u);
    // A big sphere: nodes grow with the surface, not the volume.
    B.Shape = SBR_BRUSH_SPHERE;
    B.Centre = sbr_dvec3{300, 300, 300};
    B.Radius = 150;
    ASSERT_EQ(SBR_ApplyBrush(S.get(), &B, &Changed), SBR_OK);
    St = Stats(S.get());
    EXPECT_LT(St.Nodes * 50, Changed);
    ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << SBR_GetLastError();
    // Remove a small sphere inside the coarse box: coarse leaves are split only around it.
    B.Op = SBR_BRUSH_REMOVE;
    B.Centre = sbr_dvec3{60, 60, 60};
    B.Radius = 3;
    ASSERT_EQ(SBR_ApplyBrush(S.get(), &B, &Changed), SBR_OK);
    EXPECT_GT(Changed, 0u);
    ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << SBR_GetLastError();
}

TEST(Edit, RayAfterInsert)
{
    sbr_sphere_params SP{};
    SP.Centre = sbr_dvec3{64, 64, 64};
    SP.Radius = 40;
    sbr_scene_desc Desc{};
    Desc.MaxDepth = 7;
    Desc.Shape = SBR_SphereShellSampler(&SP);
    sbr_svo* Raw = nullptr;
    ASSERT_EQ(SBR_CreateScene(&Desc, &Raw), SBR_OK);
    ScenePtr S(Raw);
    uint64_t R = 3;
    int Placed = 0;
    for (int I = 0; I < 200; ++I)
    {
        sbr_dvec3 O{-0.2 + 1.4 * double(Xorshift(R) % 1000) / 1000, 1.3, -0.2 + 1.4 * double(Xorshift(R) % 1000) / 1000};
        sbr_dvec3 T{0.3 + 0.4 * double(Xorshift(R) % 100) / 100, 0.5, 0.3 + 0.4 * double(Xorshift(R) % 100) / 100};
        sbr_dvec3 D{T.X - O.X, T.Y - O.Y, T.Z - O.Z};
        uint32_t Found = 0;
        sbr_ivec3 Free{};
        ASSERT_EQ(SBR_GetNearestFreeSlot(S.get(), O, D, &Found, &Free), SBR_OK);
        if (!Found) continue;
        ASSERT_EQ(SBR_InsertVoxel(S.get(), Free, nullptr), SBR_OK);
        sbr_ivec3 Hit{};
        ASSERT_EQ(SBR_GetNearestLeafSlot(S.get(), O, D, &Found, &Hit), SBR_OK);
        ASSERT_TRUE(Found);
        EXPECT_EQ(Hit.X, Free.X);
        EXPECT_EQ(Hit.Y, Free.Y);
        EXPECT_EQ(Hit.Z, Free.Z);
        // Destroy it again: the ray hits what it hit before.
        ASSERT_EQ(SBR_DeleteVoxel(S.get(), Hit), SBR_OK);
        sbr_voxel_info Q{};
        ASSERT_EQ(SBR_QueryVoxel(S.get(), Hit, &Q), SBR_OK);
        EXPECT_EQ(Q.Occupied, 0u);
        ++Placed;
    }
    EXPECT_GT(Placed, 50);
    ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << SBR_GetLastError();
}

TEST(Edit, DerivedNormals)
{
    ScenePtr S = Empty(5, false, true);
    for (int z = 4; z < 12; ++z)
        for (int x = 4; x < 12; ++x)
            for (int y = 4; y < 6; ++y) ASSERT_EQ(SBR_InsertVoxel(S.get(), sbr_ivec3{x, y, z}, nullptr), SBR_OK);
    sbr_voxel_info Q{};
    // Re-insert a top voxel in the middle: its neighbours are below and beside it: normal +Y.
    ASSERT_EQ(SBR_InsertVoxel(S.get(), sbr_ivec3{8, 5, 8}, nullptr), SBR_OK);
    ASSERT_EQ(SBR_QueryVoxel(S.get(), sbr_ivec3{8, 5, 8}, &Q), SBR_OK);
    EXPECT_GT(Q.Normal.Y, 0.99f);
    // Deleting (8,5,8) exposes (8,4,8) below: its normal is re-derived (+Y still, from below).
    ASSERT_EQ(SBR_DeleteVoxel(S.get(), sbr_ivec3{9, 5, 8}), SBR_OK);
    ASSERT_EQ(SBR_QueryVoxel(S.get(), sbr_ivec3{8, 5, 8}, &Q), SBR_OK);
    EXPECT_GT(Q.Normal.X, 0.1f); // now open towards +X
    ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << SBR_GetLastError();
}

// A snapshot for "unchanged": the voxels, the stats and the change list.
struct Snapshot
{
    Grid G;
    sbr_scene_stats St;
    sbr_edit_stats E;
    explicit Snapshot(const sbr_svo* S) : G(Expand(S)), St(Stats(S)), E(EStats(S)) {}
    void ExpectSame(const sbr_svo* S, const char* What) const
    {
        EXPECT_EQ(Diff(Expand(S), G), "") << What;
        sbr_scene_stats T = Stats(S);
        EXPECT_EQ(T.Nodes, St.Nodes) << What;
        EXPECT_EQ(T.Blocks, St.Blocks) << What;
        EXPECT_EQ(T.FarPtrs, St.FarPtrs) << What;
        EXPECT_EQ(T.TotalBytes, St.TotalBytes) << What;
        sbr_edit_stats F = EStats(S);
        EXPECT_EQ(F.UsedSlots, E.UsedSlots) << What;
        EXPECT_EQ(F.WastedSlots, E.WastedSlots) << What;
        EXPECT_EQ(F.ChangedBlocks, E.ChangedBlocks) << What;
        EXPECT_EQ(SBR_ValidateScene(S), SBR_OK) << What << ": " << SBR_GetLastError();
    }
};

TEST(Edit, BadInput)
{
    ScenePtr S = Empty(5, true, true);
    sbr_brush B{};
    B.Shape = SBR_BRUSH_SPHERE;
    B.Centre = sbr_dvec3{10, 10, 10};
    B.Radius = 5;
    ASSERT_EQ(SBR_ApplyBrush(S.get(), &B, nullptr), SBR_OK);
    ASSERT_EQ(SBR_InsertVoxel(S.get(), sbr_ivec3{1, 2, 3}, nullptr), SBR_OK);
    Snapshot Before(S.get());
    const double NaN = std::nan(""), Inf = INFINITY;
    struct Case
    {
        const char* What;
        sbr_result Expect;
        sbr_result Got;
    };
    std::vector<Case> Cases;
    auto Add = [&](const char* W, sbr_result E, sbr_result G) { Cases.push_back(Case{W, E, G}); };
    Add("insert null", SBR_ERROR_NULL_POINTER, SBR_InsertVoxel(nullptr, sbr_ivec3{0, 0, 0}, nullptr));
    Add("delete null", SBR_ERROR_NULL_POINTER, SBR_DeleteVoxel(nullptr, sbr_ivec3{0, 0, 0}));
    Add("brush null scene", SBR_ERROR_NULL_POINTER, SBR_ApplyBrush(nullptr, &B, nullptr));
    Add("brush null brush", SBR_ERROR_NULL_POINTER, SBR_ApplyBrush(S.get(), nullptr, nullptr));
    Add("compact null", SBR_ERROR_NULL_POINTER, SBR_CompactScene(nullptr));
    Add("compact with options null", SBR_ERROR_NULL_POINTER, SBR_CompactSceneWithOptions(nullptr, nullptr));
    Add("insert -1", SBR_ERROR_OUT_OF_RANGE, SBR_InsertVoxel(S.get(), sbr_ivec3{-1, 0, 0}, nullptr));
    Add("insert 32", SBR_ERROR_OUT_OF_RANGE, SBR_InsertVoxel(S.get(), sbr_ivec3{0, 32, 0}, nullptr));
    Add("delete 32", SBR_ERROR_OUT_OF_RANGE, SBR_DeleteVoxel(S.get(), sbr_ivec3{0, 0, 32}));
    Add("insert at NaN", SBR_ERROR_INVALID_ARGUMENT, SBR_InsertVoxelAt(S.get(), sbr_dvec3{NaN, 0, 0}, nullptr));
    Add("insert at inf", SBR_ERROR_INVALID_ARGUMENT, SBR_InsertVoxelAt(S.get(), sbr_dvec3{0, Inf, 0}, nullptr));
    Add("delete at NaN", SBR_ERROR_INVALID_ARGUMENT, SBR_DeleteVoxelAt(S.get(), sbr_dvec3{0, 0, NaN}));
    Add("insert at outside", SBR_ERROR_OUT_OF_RANGE, SBR_InsertVoxelAt(S.get(), sbr_dvec3{1.5, 0.5, 0.5}, nullptr));
    Add("delete at outside", SBR_ERROR_OUT_OF_RANGE, SBR_DeleteVoxelAt(S.get(), sbr_dvec3{0.5, -0.01, 0.5}));
    sbr_voxel_attr BadN{0, sbrv3{float(NaN), 0, 0}};
    Add("insert NaN normal", SBR_ERROR_INVALID_ARGUMENT, SBR_InsertVoxel(S.get(), sbr_ivec3{5, 5, 5}, &BadN));
    for (double Radius : {0.0, -1.0, NaN, Inf})
    {
        sbr_brush C = B;
        C.Radius = Radius;
        Add("sphere radius", SBR_ERROR_INVALID_ARGUMENT, SBR_ApplyBrush(S.get(), &C, nullptr));
    }
    for (double H : {0.0, -2.0, NaN})
    {
        sbr_brush C = B;
        C.Shape = SBR_BRUSH_BOX;
        C.HalfExtent = sbr_dvec3{2, H, 2};
        Add("box extent", SBR_ERROR_INVALID_ARGUMENT, SBR_ApplyBrush(S.get(), &C, nullptr));
    }
    {
        sbr_brush C = B;
        C.Centre.Y = NaN;
        Add("brush centre NaN", SBR_ERROR_INVALID_ARGUMENT, SBR_ApplyBrush(S.get(), &C, nullptr));
        C = B;
        C.Shape = sbr_brush_shape(7);
        Add("brush shape", SBR_ERROR_INVALID_ARGUMENT, SBR_ApplyBrush(S.get(), &C, nullptr));
        C = B;
        C.Op = sbr_brush_op(9);
        Add("brush op", SBR_ERROR_INVALID_ARGUMENT, SBR_ApplyBrush(S.get(), &C, nullptr));
    }
    for (const Case& C : Cases)
    {
        EXPECT_EQ(C.Got, C.Expect) << C.What;
        Before.ExpectSame(S.get(), C.What);
    }
    // Each call leaves its own message.
    EXPECT_EQ(SBR_ApplyBrush(S.get(), nullptr, nullptr), SBR_ERROR_NULL_POINTER);
    EXPECT_NE(std::string(SBR_GetLastError()).find("SBR_ApplyBrush"), std::string::npos);
    EXPECT_EQ(SBR_InsertVoxel(S.get(), sbr_ivec3{0, 99, 0}, nullptr), SBR_ERROR_OUT_OF_RANGE);
    EXPECT_NE(std::string(SBR_GetLastError()).find("outside"), std::string::npos);
    // A brush outside the scene is valid and changes nothing.
    sbr_brush Far = B;
    Far.Centre = sbr_dvec3{-100, 10, 10};
    uint64_t Changed = 1;
    EXPECT_EQ(SBR_ApplyBrush(S.get(), &Far, &Changed), SBR_OK);
    EXPECT_EQ(Changed, 0u);
    Before.ExpectSame(S.get(), "brush outside");
}


TEST(Edit, AllocationFailureIsAllOrNothing)
{
    FailingAllocator FA;
    sbr_allocator A{&FailingAllocator::Alloc, &FailingAllocator::Free, &FA};
    for (int Attrs = 0; Attrs < 2; ++Attrs)
    {
        ScenePtr S = Empty(6, Attrs, Attrs, A);
        ASSERT_TRUE(S);
        Grid G(64, Attrs, Attrs), Pre(64, Attrs, Attrs), Got(64, Attrs, Attrs);
        uint64_t R = 11;
        int Failures = 0;
        for (int Op = 0; Op < 150; ++Op)
        {
            int X = 8 + int(Xorshift(R) % 48), Y = 8 + int(Xorshift(R) % 48), Z = 8 + int(Xorshift(R) % 48);
            sbr_brush B{};
            B.Shape = Op % 2 ? SBR_BRUSH_SPHERE : SBR_BRUSH_BOX;
            B.Op = Op % 5 == 4 ? SBR_BRUSH_REMOVE : Op % 7 == 6 ? SBR_BRUSH_PAINT : SBR_BRUSH_ADD;
            B.Centre = sbr_dvec3{double(X), double(Y), double(Z)};
            B.Radius = 1 + double(Xorshift(R) % 7);
            B.HalfExtent = sbr_dvec3{B.Radius, 2, 3};
            B.Colour = SBR_PackColour(sbrv3{0.2f * float(Op % 5), 0.5f, 1});
            B.Normal = sbrv3{1, 0, 0};
            auto Apply = [&]() -> sbr_result {
                switch (Op % 3)
                {
                case 0: return SBR_ApplyBrush(S.get(), &B, nullptr);
                case 1: { sbr_voxel_attr VA{B.Colour, sbrv3{0, 1, 0}}; return SBR_InsertVoxel(S.get(), sbr_ivec3{X, Y, Z}, &VA); }
                default: return SBR_DeleteVoxel(S.get(), sbr_ivec3{X + 1, Y, Z});
                }
            };
            // Fail the k-th allocation of this edit, for growing k, until it succeeds.
            for (long K = 0;; ++K)
            {
                ExpandInto(S.get(), Pre);
                FA.Countdown = K;
                sbr_result Res = Apply();
                FA.Countdown = -1;
                ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << "op " << Op << " fail at " << K << ": " << SBR_GetLastError();
                ASSERT_EQ(CheckSummaries(S.get()), "") << "op " << Op << " fail at " << K; // interior records rolled back too
                if (Res == SBR_OK) break;
                ASSERT_EQ(Res, SBR_ERROR_OUT_OF_MEMORY) << SBR_GetLastError();
                ExpandInto(S.get(), Got);
                ASSERT_EQ(Diff(Got, Pre), "") << "op " << Op << " fail at " << K;
                ++Failures;
            }
            if (Op % 3 == 0) G.Brush(B);
            else if (Op % 3 == 1) G.Insert(X, Y, Z, B.Colour, sbrv3{0, 1, 0});
            else G.Delete(X + 1, Y, Z);
            if (Op % 25 == 0) { ASSERT_EQ(Diff(Expand(S.get()), G), "") << "op " << Op; }
        }
        EXPECT_GT(Failures, 10);
        ASSERT_EQ(Diff(Expand(S.get()), G), "");
        // Compaction under failure: all or nothing too.
        for (long K = 0;; ++K)
        {
            FA.Countdown = K;
            sbr_result Res = SBR_CompactScene(S.get());
            FA.Countdown = -1;
            ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << SBR_GetLastError();
            ASSERT_EQ(Diff(Expand(S.get()), G), "");
            if (Res == SBR_OK) break;
            ASSERT_EQ(Res, SBR_ERROR_OUT_OF_MEMORY);
        }
    }
    EXPECT_EQ(FA.Live, 0);
}

// The changes, replayed onto a copy of the blocks taken at the start, reproduce the scene.
// Change tracking: the ranges SBR_TakeChanges lists, copied onto a mirror of the blocks, give
// the scene again (Attrs: with colours and normals; without, brushes build their new branches
// with the geometry scenes' builder).
void ChangeTrackingRun(bool Attrs)
{
    ScenePtr S = Empty(6, Attrs, Attrs);
    ChangeMirror Mirror(Attrs);
    const sbr_change_info& Info = Mirror.Info;
    auto Sync = [&]() { Mirror.Sync(S.get()); };
    Sync();
    uint64_t R = 77;
    for (int Round = 0; Round < 24; ++Round)
    {
        for (int I = 0; I < 50; ++I)
        {
            int X = 8 + int(Xorshift(R) % 48), Y = 8 + int(Xorshift(R) % 48), Z = 8 + int(Xorshift(R) % 48);
            if (I % 10 == 9)
            {
                sbr_brush B{};
                B.Shape = SBR_BRUSH_SPHERE;
                B.Op = I % 20 == 19 ? SBR_BRUSH_REMOVE : SBR_BRUSH_ADD;
                B.Centre = sbr_dvec3{double(X), double(Y), double(Z)};
                B.Radius = I % 20 == 19 ? 4 : 6;
                B.Colour = SBR_PackColour(sbrv3{0.1f, 0.9f, 0.3f});
                ASSERT_EQ(SBR_ApplyBrush(S.get(), &B, nullptr), SBR_OK);
            }
            else if (I % 3)
            {
                sbr_voxel_attr A{SBR_PackColour(sbrv3{float(I % 4) / 4, 0, 1}), sbrv3{0, 0, 0}};
                ASSERT_EQ(SBR_InsertVoxel(S.get(), sbr_ivec3{X, Y, Z}, &A), SBR_OK);
            }
            else
                ASSERT_EQ(SBR_DeleteVoxel(S.get(), sbr_ivec3{X, Y, Z}), SBR_OK);
        }
        if (Round == 12) { ASSERT_EQ(SBR_CompactScene(S.get()), SBR_OK); }
        Sync();
        ASSERT_EQ(Info.ChangedBlocks > 0, true);
        Grid G(64, Attrs, Attrs);
        Mirror.Expand(G);
        ASSERT_EQ(Diff(G, Expand(S.get())), "") << "round " << Round;
        // Nothing left to take.
        sbr_change_info Left{};
        ASSERT_EQ(SBR_TakeChanges(S.get(), nullptr, 0, &Left), SBR_OK);
        EXPECT_EQ(Left.ChangedBlocks, 0u);
    }
}

TEST(Edit, ChangeTrackingReplaysOntoMirror) { ChangeTrackingRun(true); }
TEST(Edit, ChangeTrackingReplaysOntoMirrorGeometry) { ChangeTrackingRun(false); }

// Brushes that create branches where nothing is stored (W7's adds in empty space, then smaller
// removes at the same centres), boxes that leave coarse leaves and removes that cut those
// leaves open, with centres on and off the half-voxel grid (the sphere's exact and inexact
// classification), against the grid after every brush.
void CreatedBranchesRun(bool Colour, bool Normal, uint64_t Seed)
{
    const uint32_t D = 7;
    const int N = 1 << D;
    ScenePtr S = Empty(D, Colour, Normal);
    ASSERT_TRUE(S);
    Grid G(N, Colour, Normal), Got(N, Colour, Normal);
    uint64_t R = Seed;
    auto Rand = [&](uint64_t M) { return Xorshift(R) % M; };
    for (int Op = 0; Op < 240; ++Op)
    {
        const double Off[4] = {0.5, 0.0, 0.25, 0.5};
        const double Cx = double(Rand(N)) + Off[Rand(4)], Cy = double(Rand(N)) + Off[Rand(4)], Cz = double(Rand(N)) + Off[Rand(4)];
        const double Radius = 2.0 + double(Rand(12)) + (Rand(3) == 0 ? 0.5 : 0.0);
        sbr_brush B{};
        B.Colour = SBR_PackColour(sbrv3{float(Rand(4)) / 3.f, 0.25f, 0.5f});
        B.Normal = sbrv3{0, 0, 1};
        B.Centre = sbr_dvec3{Cx, Cy, Cz};
        const uint32_t Kind = uint32_t(Rand(4));
        // Two brushes at one centre: an add and a smaller remove, a box add and a sphere
        // remove across its corner (a coarse leaf cut open), or a remove of more than was added.
        for (int Step = 0; Step < 2; ++Step)
        {
            B.Shape = Kind == 1 && Step == 0 ? SBR_BRUSH_BOX : SBR_BRUSH_SPHERE;
            B.Op = Step == 0 ? SBR_BRUSH_ADD : SBR_BRUSH_REMOVE;
            B.Radius = Step == 0 ? Radius : Kind == 3 ? Radius + 2 : std::max(1.0, Radius - 3);
            B.HalfExtent = sbr_dvec3{Radius, Radius, Radius};
            if (Kind == 1 && Step == 1) B.Centre = sbr_dvec3{Cx + Radius, Cy + Radius, Cz - Radius};
            uint64_t Changed = 0;
            ASSERT_EQ(SBR_ApplyBrush(S.get(), &B, &Changed), SBR_OK) << SBR_GetLastError();
            ASSERT_EQ(Changed, G.Brush(B)) << "op " << Op << " step " << Step;
            if (Op % 8 != 7 && Op >= 8) continue;
            ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << "op " << Op << ": " << SBR_GetLastError();
            sbr_scene_stats St{};
            ASSERT_EQ(SBR_GetSceneStats(S.get(), &St), SBR_OK);
            ASSERT_EQ(St.Voxels, G.Count()) << "op " << Op;
            ExpandInto(S.get(), Got);
            ASSERT_EQ(Diff(Got, G), "") << "op " << Op << " step " << Step;
        }
    }
}

TEST(Edit, CreatedBranchesGeometry) { CreatedBranchesRun(false, false, 5); }
TEST(Edit, CreatedBranchesAttributes) { CreatedBranchesRun(true, true, 6); }

// Memory after many random edits and a compaction is that of a fresh build of the same voxels.
void MemoryAfterEdits(uint32_t D, uint32_t Edits)
{
    ScenePtr S = Empty(D, false, false);
    const int N = 1 << D;
    uint64_t R = 1234;
    for (uint32_t I = 0; I < Edits; ++I)
    {
        // A shell-like band keeps the scene from filling up or emptying.
        int X = int(Xorshift(R) % N), Y = int(Xorshift(R) % N), Z = int(Xorshift(R) % (N / 2));
        sbr_result Res = (Xorshift(R) % 3) ? SBR_InsertVoxel(S.get(), sbr_ivec3{X, Y, Z}, nullptr)
                                           : SBR_DeleteVoxel(S.get(), sbr_ivec3{X, Y, Z});
        ASSERT_EQ(Res, SBR_OK);
    }
    ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_CompactScene(S.get()), SBR_OK);
    ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << SBR_GetLastError();
    Grid G = Expand(S.get());
    GridSampler GS(G);
    ScenePtr F = BuildFrom(GS, D);
    sbr_scene_stats A = Stats(S.get()), B = Stats(F.get());
    EXPECT_EQ(A.Voxels, B.Voxels);
    EXPECT_EQ(A.Nodes, B.Nodes);
    EXPECT_LE(double(A.TotalBytes), 1.05 * double(B.TotalBytes)) << A.TotalBytes << " vs fresh " << B.TotalBytes;
    EXPECT_EQ(Diff(G, Expand(F.get())), "");
}

TEST(Edit, MemoryAfterEditsAndCompaction) { MemoryAfterEdits(7, 1000000); } // the issue: 10^6 random edits

// ---- compaction with a progress callback ------------------------------------------------------

// A depth-7 scene with colours and normals after random inserts and deletes with automatic
// compaction off (so orphaned slots pile up), and the grid of the same edits. The same seed gives
// the same scene, slot for slot.
ScenePtr Wasteful(uint64_t Seed, Grid& G, sbr_allocator A = {})
{
    ScenePtr S = Empty(7, true, true, A);
    if (!S) return S;
    sbr_edit_options O{};
    O.CompactWaste = -1;
    EXPECT_EQ(SBR_SetEditOptions(S.get(), &O), SBR_OK);
    const int N = 1 << 7;
    uint64_t R = Seed;
    for (int I = 0; I < 60000; ++I)
    {
        const int X = int(Xorshift(R) % N), Y = int(Xorshift(R) % N), Z = int(Xorshift(R) % (N / 2));
        if (Xorshift(R) % 3)
        {
            const sbr_voxel_attr VA{SBR_PackColour(sbrv3{float(I % 4) / 4, 0.5f, 1}), sbrv3{0, 1, 0}};
            EXPECT_EQ(SBR_InsertVoxel(S.get(), sbr_ivec3{X, Y, Z}, &VA), SBR_OK);
            G.Insert(X, Y, Z, VA.Colour, VA.Normal);
        }
        else
        {
            EXPECT_EQ(SBR_DeleteVoxel(S.get(), sbr_ivec3{X, Y, Z}), SBR_OK);
            G.Delete(X, Y, Z);
        }
    }
    return S;
}

// A and B hold the same words in every block (nodes and free slots, far pointers, attribute
// offsets and records), the same root and the same edit statistics.
void ExpectSameBlocks(const sbr_svo* A, const sbr_svo* B, const std::string& What)
{
    SCOPED_TRACE(What);
    ASSERT_EQ(Stats(A).Blocks, Stats(B).Blocks);
    EXPECT_EQ(A->Root.Blk, B->Root.Blk);
    EXPECT_EQ(A->Root.Slot, B->Root.Slot);
    for (uint32_t I = 0; I < Stats(A).Blocks; ++I)
    {
        sbr_block_data X{}, Y{};
        ASSERT_EQ(SBR_GetBlockData(A, I, &X), SBR_OK);
        // A block's offsets may be a per-thread copy (a rank directory's), which the next call replaces.
        const std::vector<uint32_t> XBase(X.AttrBase, X.AttrBase ? X.AttrBase + X.NodeCount : nullptr);
        X.AttrBase = XBase.data();
        ASSERT_EQ(SBR_GetBlockData(B, I, &Y), SBR_OK);
        ASSERT_EQ(X.NodeCount, Y.NodeCount) << "block " << I;
        ASSERT_EQ(X.FarPtrCount, Y.FarPtrCount) << "block " << I;
        ASSERT_EQ(X.AttrBytes, Y.AttrBytes) << "block " << I;
        auto Same = [](const void* P, const void* Q, size_t Bytes) { return Bytes == 0 || std::memcmp(P, Q, Bytes) == 0; };
        EXPECT_TRUE(Same(X.Nodes, Y.Nodes, X.NodeCount * sizeof(uint32_t))) << "block " << I;
        EXPECT_TRUE(Same(X.FarPtrs, Y.FarPtrs, X.FarPtrCount * 2 * sizeof(uint32_t))) << "block " << I;
        EXPECT_TRUE(Same(X.AttrBase, Y.AttrBase, X.NodeCount * sizeof(uint32_t))) << "block " << I;
        EXPECT_TRUE(Same(X.AttrRecords, Y.AttrRecords, X.AttrBytes)) << "block " << I;
    }
    const sbr_edit_stats E = EStats(A), F = EStats(B);
    EXPECT_EQ(E.UsedSlots, F.UsedSlots);
    EXPECT_EQ(E.WastedSlots, F.WastedSlots);
    EXPECT_EQ(E.WastedFarPtrs, F.WastedFarPtrs);
    EXPECT_EQ(E.WastedRecords, F.WastedRecords);
    EXPECT_EQ(E.Compactions, F.Compactions);
    EXPECT_EQ(E.ChangedBlocks, F.ChangedBlocks);
    EXPECT_EQ(Stats(A).TotalBytes, Stats(B).TotalBytes);
}

TEST(Edit, CompactWithProgressMatchesPlainCompaction)
{
    Grid G(128, true, true), G2(128, true, true), G3(128, true, true);
    ScenePtr Plain = Wasteful(5, G), Reported = Wasteful(5, G2), NoOptions = Wasteful(5, G3);
    ASSERT_TRUE(Plain && Reported && NoOptions);
    ASSERT_GT(EStats(Plain.get()).WastedSlots, 1000u) << "nothing for the compaction to drop";
    ASSERT_EQ(SBR_CompactScene(Plain.get()), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_CompactSceneWithOptions(NoOptions.get(), nullptr), SBR_OK) << SBR_GetLastError();
    sbr_test::ProgressLog Log;
    sbr_compact_options O{};
    O.Progress = sbr_test::ProgressLog::Fn;
    O.ProgressUserData = &Log;
    ASSERT_EQ(SBR_CompactSceneWithOptions(Reported.get(), &O), SBR_OK) << SBR_GetLastError();
    ExpectSameBlocks(Plain.get(), Reported.get(), "with and without a callback");
    ExpectSameBlocks(Plain.get(), NoOptions.get(), "SBR_CompactScene and no options");
    EXPECT_EQ(EStats(Reported.get()).WastedSlots, 0u);
    EXPECT_EQ(EStats(Reported.get()).Compactions, 1u);
    ASSERT_EQ(SBR_ValidateScene(Reported.get()), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(Diff(Expand(Reported.get()), G), "");
    const std::vector<double>& F = Log.Fractions;
    // 0, a report about every 1024 slots placed (the live slots are well over 20 * 1024), and 1.
    const uint64_t Live = EStats(Reported.get()).UsedSlots;
    ASSERT_GT(Live, 20u * 1024u);
    EXPECT_GE(F.size(), size_t(Live / 2048));
    EXPECT_EQ(F.front(), 0.0);
    EXPECT_EQ(F.back(), 1.0);
    for (size_t I = 1; I < F.size(); ++I) EXPECT_LT(F[I - 1], F[I]) << "call " << I;
    EXPECT_FALSE(Log.OtherThread);
}

// ---- compaction keeps the tree -----------------------------------------------------------------

// The tree as a sequence, in pre-order: each stored node's leaf and occupied masks and the
// attribute records of its occupied octants (the voxels' and the summaries of the levels above),
// then the root's own attributes. Independent of where the nodes lie.
std::vector<uint32_t> TreeWords(const sbr_svo* S)
{
    std::vector<uint32_t> Out;
    std::function<void(sbr::NodeRef)> Walk = [&](sbr::NodeRef R) {
        const uint32_t W = S->Node(R);
        Out.push_back(sbr::LeafMask(W) | sbr::OccupiedMask(W) << 8);
        for (uint32_t I = 0; I < 8; ++I)
            if (const uint8_t* A = sbr::OccupiedMask(W) >> I & 1u ? S->Attr(R, I) : nullptr)
                for (uint32_t B = 0; B < S->AttrStride; B += 4)
                {
                    uint32_t V;
                    std::memcpy(&V, A + B, 4);
                    Out.push_back(V);
                }
        for (uint32_t I = 0; I < 8; ++I)
            if (sbr::NonLeafMask(W) >> I & 1u) Walk(S->Child(R, I));
    };
    Walk(S->Root);
    Out.push_back(S->RootAttr[0]);
    Out.push_back(S->RootAttr[1]);
    return Out;
}

// Every block's words (nodes, far pointers, attribute offsets and records) and the root: the layout.
std::vector<uint32_t> LayoutWords(const sbr_svo* S)
{
    std::vector<uint32_t> Out{S->Root.Blk, S->Root.Slot};
    sbr_change_info CI{};
    EXPECT_EQ(SBR_TakeChanges(const_cast<sbr_svo*>(S), nullptr, 0, &CI), SBR_OK); // counts only
    for (uint32_t I = 0; I < CI.Blocks; ++I)
    {
        sbr_block_data X{};
        EXPECT_EQ(SBR_GetBlockData(S, I, &X), SBR_OK);
        Out.push_back(X.NodeCount);
        Out.insert(Out.end(), X.Nodes, X.Nodes + X.NodeCount);
        Out.push_back(X.FarPtrCount);
        Out.insert(Out.end(), X.FarPtrs, X.FarPtrs + 2 * size_t(X.FarPtrCount));
        if (X.AttrBase) Out.insert(Out.end(), X.AttrBase, X.AttrBase + X.NodeCount);
        Out.push_back(uint32_t(X.AttrBytes));
        for (size_t B = 0; B + 4 <= X.AttrBytes; B += 4)
        {
            uint32_t V;
            std::memcpy(&V, X.AttrRecords + B, 4);
            Out.push_back(V);
        }
    }
    return Out;
}

// Random single-voxel edits and brushes (automatic compaction off), compacted every Every
// operations: the compacted tree is the uncompacted one node for node (masks, leaf and summary
// attributes), holds the grid's voxels, is valid, takes no more memory, no waste, and a second
// compaction lays it out word for word the same (the layout depends on the tree only). Depths 1
// to 3 reach the shortest paths of the repacking (no frame, one frame); the edits go on after
// each compaction.
void CompactionKeepsTheTree(uint32_t D, bool Attrs, uint32_t Ops, uint32_t Every, uint64_t Seed)
{
    SCOPED_TRACE("depth " + std::to_string(D) + (Attrs ? " with attributes" : ""));
    ScenePtr S = Empty(D, Attrs, Attrs);
    ASSERT_TRUE(S);
    sbr_edit_options O{};
    O.CompactWaste = -1;
    ASSERT_EQ(SBR_SetEditOptions(S.get(), &O), SBR_OK);
    const int N = 1 << D;
    Grid G(N, Attrs, Attrs);
    uint64_t R = Seed;
    uint32_t Compactions = 0;
    for (uint32_t Op = 1; Op <= Ops; ++Op)
    {
        const int X = int(Xorshift(R) % N), Y = int(Xorshift(R) % N), Z = int(Xorshift(R) % N);
        const uint64_t Kind = Xorshift(R) % 10;
        const uint32_t Col = SBR_PackColour(sbrv3{float(Xorshift(R) % 4) / 3.f, 0.25f, 1.f});
        if (Kind < 5)
        {
            const sbr_voxel_attr A{Col, sbrv3{0, 1, 0}};
            ASSERT_EQ(SBR_InsertVoxel(S.get(), sbr_ivec3{X, Y, Z}, Attrs ? &A : nullptr), SBR_OK) << SBR_GetLastError();
            G.Insert(X, Y, Z, Col, A.Normal);
        }
        else if (Kind < 9)
        {
            ASSERT_EQ(SBR_DeleteVoxel(S.get(), sbr_ivec3{X, Y, Z}), SBR_OK) << SBR_GetLastError();
            G.Delete(X, Y, Z);
        }
        else
        {
            sbr_brush B{};
            B.Shape = SBR_BRUSH_SPHERE;
            B.Op = Xorshift(R) % 2 ? SBR_BRUSH_ADD : SBR_BRUSH_REMOVE;
            B.Centre = sbr_dvec3{X + 0.5, Y + 0.5, Z + 0.5};
            B.Radius = 0.5 + double(Xorshift(R) % 4);
            B.Colour = Col;
            B.Normal = sbrv3{0, 0, 1};
            uint64_t Changed = 0;
            ASSERT_EQ(SBR_ApplyBrush(S.get(), &B, &Changed), SBR_OK) << SBR_GetLastError();
            ASSERT_EQ(Changed, G.Brush(B)) << "op " << Op;
        }
        if (Op % Every && Op != Ops) continue;
        SCOPED_TRACE("op " + std::to_string(Op));
        const std::vector<uint32_t> Before = TreeWords(S.get());
        const uint64_t Bytes = Stats(S.get()).TotalBytes;
        ASSERT_EQ(SBR_CompactScene(S.get()), SBR_OK) << SBR_GetLastError();
        ++Compactions;
        ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << SBR_GetLastError();
        EXPECT_TRUE(TreeWords(S.get()) == Before) << "the compaction changed the tree";
        EXPECT_EQ(Diff(Expand(S.get()), G), "");
        EXPECT_LE(Stats(S.get()).TotalBytes, Bytes);
        const sbr_edit_stats E = EStats(S.get());
        EXPECT_EQ(E.WastedSlots, 0u);
        EXPECT_EQ(E.WastedFarPtrs, 0u);
        EXPECT_EQ(E.WastedRecords, 0u);
        EXPECT_EQ(E.Compactions, Compactions);
        const std::vector<uint32_t> Layout = LayoutWords(S.get());
        ASSERT_EQ(SBR_CompactScene(S.get()), SBR_OK) << SBR_GetLastError();
        ++Compactions;
        EXPECT_TRUE(LayoutWords(S.get()) == Layout) << "a second compaction moved nodes";
        if (::testing::Test::HasFailure()) return;
    }
}

TEST(Edit, CompactionKeepsTheTreeShallow)
{
    for (uint32_t D = 1; D <= 3; ++D)
        for (bool Attrs : {false, true}) CompactionKeepsTheTree(D, Attrs, 400, 50, 11 + D);
}
TEST(Edit, CompactionKeepsTheTreeGeometry) { CompactionKeepsTheTree(6, false, 30000, 3000, 3); }
TEST(Edit, CompactionKeepsTheTreeAttributes) { CompactionKeepsTheTree(6, true, 20000, 2500, 4); }

// A cancelled compaction leaves the scene exactly as it was (its twin, never compacted), valid,
// holding the grid's voxels, with every byte of the copy freed; a cancel asked at 1.0 is ignored.
TEST(Edit, CancelledCompactionLeavesTheSceneAsItWas)
{
    FailingAllocator FA;
    const sbr_allocator A{&FailingAllocator::Alloc, &FailingAllocator::Free, &FA};
    Grid G(128, true, true), G2(128, true, true), G3(128, true, true);
    ScenePtr S = Wasteful(9, G, A), Twin = Wasteful(9, G2), Done = Wasteful(9, G3);
    ASSERT_TRUE(S && Twin && Done);
    sbr_test::ProgressLog Count;
    sbr_compact_options O{};
    O.Progress = sbr_test::ProgressLog::Fn;
    O.ProgressUserData = &Count;
    ASSERT_EQ(SBR_CompactSceneWithOptions(Done.get(), &O), SBR_OK) << SBR_GetLastError();
    const size_t Calls = Count.Fractions.size();
    ASSERT_GE(Calls, 10u);
    const long LiveBefore = FA.Live;
    sbr_test::ProgressLog Log;
    O.ProgressUserData = &Log;
    // The first call (before copying), the second (the first block of the copy started), one in
    // the middle and the last before 1.0 (the copy nearly done).
    for (size_t At : {size_t(1), size_t(2), Calls / 2, Calls - 1})
    {
        SCOPED_TRACE("cancel at call " + std::to_string(At) + " of " + std::to_string(Calls));
        Log.Fractions.clear();
        Log.CancelAt = At;
        EXPECT_EQ(SBR_CompactSceneWithOptions(S.get(), &O), SBR_ERROR_CANCELLED);
        EXPECT_NE(std::strstr(SBR_GetLastError(), "SBR_CompactSceneWithOptions"), nullptr) << SBR_GetLastError();
        EXPECT_NE(std::strstr(SBR_GetLastError(), "cancelled"), nullptr) << SBR_GetLastError();
        EXPECT_EQ(Log.Fractions.size(), At) << "progress was reported after the cancel";
        EXPECT_EQ(FA.Live, LiveBefore) << "the copy was not freed";
        ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << SBR_GetLastError();
        ExpectSameBlocks(S.get(), Twin.get(), "after the cancel");
        EXPECT_EQ(Diff(Expand(S.get()), G), "");
    }
    Log.Fractions.clear();
    Log.CancelAt = 0;
    Log.CancelAtOne = true;
    ASSERT_EQ(SBR_CompactSceneWithOptions(S.get(), &O), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(Log.Fractions.back(), 1.0);
    ExpectSameBlocks(S.get(), Done.get(), "compacted after the cancels");
    EXPECT_EQ(Diff(Expand(S.get()), G), "");
    S.reset();
    EXPECT_EQ(FA.Live, 0);

    // A scene never edited: a cancel leaves it as built, its memory included (no edit state).
    sbr_sphere_params P{};
    P.Centre = sbr_dvec3{128, 128, 128};
    P.Radius = 115;
    sbr_scene_desc D{};
    D.MaxDepth = 8;
    D.Shape = SBR_SphereShellSampler(&P);
    D.Colour = SBR_SphereColourSampler(&P);
    sbr_svo *Built = nullptr, *BuiltTwin = nullptr;
    ASSERT_EQ(SBR_CreateScene(&D, &Built), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_CreateScene(&D, &BuiltTwin), SBR_OK) << SBR_GetLastError();
    ScenePtr B1(Built), B2(BuiltTwin);
    for (size_t At : {size_t(1), size_t(2)})
    {
        SCOPED_TRACE("never edited, cancel at call " + std::to_string(At));
        Log.Fractions.clear();
        Log.CancelAt = At;
        Log.CancelAtOne = false;
        EXPECT_EQ(SBR_CompactSceneWithOptions(B1.get(), &O), SBR_ERROR_CANCELLED);
        EXPECT_EQ(Log.Fractions.size(), At);
        ASSERT_EQ(SBR_ValidateScene(B1.get()), SBR_OK) << SBR_GetLastError();
        ExpectSameBlocks(B1.get(), B2.get(), "never edited, after the cancel");
    }
}

} // namespace
