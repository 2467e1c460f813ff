// SBR_CreateSceneFromVoxels: the scene holds exactly the listed voxels (checked against a dense
// reference set), with their attributes, and matches the sampler build of the same shape.
#include "sabre/sabre.h"
#include "core/scene.h"

#include <gtest/gtest.h>

#include "test_scenes.h"

#include <algorithm>
#include <cstdint>
#include <random>
#include <vector>

namespace {

using Scene = sbr_test::SceneHandle;

struct Voxel
{
    int32_t X, Y, Z;
    uint32_t Colour, Normal;
};

// Dense reference: index -> voxel number + 1 (0 = empty).
struct Dense
{
    int32_t N;
    std::vector<uint32_t> Slot;
    explicit Dense(int32_t Side) : N(Side), Slot(size_t(Side) * Side * Side, 0) {}
    uint32_t& At(int32_t X, int32_t Y, int32_t Z) { return Slot[(size_t(Z) * N + Y) * N + X]; }
};

sbr_voxel_list_desc ListDesc(uint32_t Depth, const std::vector<uint64_t>& Codes, const std::vector<uint32_t>* Cols,
                             const std::vector<uint32_t>* Nrms, uint32_t Sorted)
{
    sbr_voxel_list_desc D{};
    D.MaxDepth = Depth;
    D.Codes = Codes.data();
    D.Count = Codes.size();
    D.Colours = Cols ? Cols->data() : nullptr;
    D.Normals = Nrms ? Nrms->data() : nullptr;
    D.Sorted = Sorted;
    return D;
}

// Every voxel of the scene against the dense reference, colours and normals included.
void ExpectMatches(const sbr_svo* S, Dense& Ref, const std::vector<Voxel>& Vox, bool Attrs)
{
    ASSERT_EQ(SBR_ValidateScene(S), SBR_OK) << SBR_GetLastError();
    uint64_t Count = 0;
    for (int32_t Z = 0; Z < Ref.N; ++Z)
        for (int32_t Y = 0; Y < Ref.N; ++Y)
            for (int32_t X = 0; X < Ref.N; ++X)
            {
                sbr_voxel_info I;
                ASSERT_EQ(SBR_QueryVoxel(S, sbr_ivec3{X, Y, Z}, &I), SBR_OK);
                uint32_t Want = Ref.At(X, Y, Z);
                ASSERT_EQ(I.Occupied != 0, Want != 0) << X << "," << Y << "," << Z;
                if (!Want) continue;
                ++Count;
                if (Attrs)
                {
                    const Voxel& V = Vox[Want - 1];
                    EXPECT_EQ(I.Colour, V.Colour);
                    sbrv3 N = SBR_UnpackNormal(V.Normal);
                    EXPECT_NEAR(I.Normal.X, N.X, 1e-6);
                    EXPECT_NEAR(I.Normal.Y, N.Y, 1e-6);
                    EXPECT_NEAR(I.Normal.Z, N.Z, 1e-6);
                }
            }
    sbr_scene_stats St;
    ASSERT_EQ(SBR_GetSceneStats(S, &St), SBR_OK);
    EXPECT_EQ(St.Voxels, Count);
}

TEST(Morton, RoundTripAndOrder)
{
    std::mt19937 G(7);
    for (int I = 0; I < 10000; ++I)
    {
        sbr_ivec3 V{int32_t(G() & 0x1FFFFF), int32_t(G() & 0x1FFFFF), int32_t(G() & 0x1FFFFF)};
        sbr_ivec3 B = SBR_MortonDecode(SBR_MortonEncode(V));
        EXPECT_EQ(B.X, V.X);
        EXPECT_EQ(B.Y, V.Y);
        EXPECT_EQ(B.Z, V.Z);
    }
    // Bit 3k is x, 3k+1 y, 3k+2 z: the octant digits of the tree.
    EXPECT_EQ(SBR_MortonEncode(sbr_ivec3{1, 0, 0}), 1u);
    EXPECT_EQ(SBR_MortonEncode(sbr_ivec3{0, 1, 0}), 2u);
    EXPECT_EQ(SBR_MortonEncode(sbr_ivec3{0, 0, 1}), 4u);
    EXPECT_EQ(SBR_MortonEncode(sbr_ivec3{2, 0, 0}), 8u);
}

// Random voxel sets at every depth 1..7, sorted and unsorted (with duplicates), with and
// without attributes, against the dense reference.
TEST(Voxels, RandomSetsEveryDepth)
{
    std::mt19937 G(1234);
    for (uint32_t Depth = 1; Depth <= 7; ++Depth)
        for (int Variant = 0; Variant < 4; ++Variant)
        {
            if (Depth == 7 && (Variant == 1 || Variant == 2)) continue; // keep the test quick
            const int32_t N = 1 << Depth;
            const bool Attrs = Variant & 1, Sorted = Variant & 2;
            Dense Ref(N);
            std::vector<Voxel> Vox;
            // Clusters and solid blocks as well as scattered voxels, so merging happens.
            size_t Want = size_t(N) * N * N / 5 + 1;
            while (Vox.size() < Want)
            {
                int32_t X = int32_t(G() % N), Y = int32_t(G() % N), Z = int32_t(G() % N);
                int32_t Ext = (G() % 4 == 0) ? int32_t(1 << (G() % Depth)) : 1;
                for (int32_t Dz = 0; Dz < Ext; ++Dz)
                    for (int32_t Dy = 0; Dy < Ext; ++Dy)
                        for (int32_t Dx = 0; Dx < Ext; ++Dx)
                        {
                            int32_t A = (X & ~(Ext - 1)) + Dx, B = (Y & ~(Ext - 1)) + Dy, C = (Z & ~(Ext - 1)) + Dz;
                            if (A >= N || B >= N || C >= N) continue;
                            if (Ref.At(A, B, C) && Sorted) continue;
                            // Uniform colours inside blocks (mergeable); random elsewhere.
                            uint32_t Col = Ext > 1 ? 0xFF336699u : (0xFF000000u | (G() & 0xFFFFFF));
                            uint32_t Nrm = SBR_PackNormal(sbrv3{0, 1, 0});
                            if (!Ref.At(A, B, C))
                            {
                                Vox.push_back(Voxel{A, B, C, Col, Nrm});
                                Ref.At(A, B, C) = uint32_t(Vox.size());
                            }
                            else
                            {
                                // A duplicate later in the list: the first one must win.
                                Vox.push_back(Voxel{A, B, C, 0xFF0000FFu, Nrm});
                            }
                        }
            }
            std::vector<size_t> Order(Vox.size());
            for (size_t I = 0; I < Order.size(); ++I) Order[I] = I;
            if (Sorted)
                std::sort(Order.begin(), Order.end(), [&](size_t A, size_t B) {
                    return SBR_MortonEncode(sbr_ivec3{Vox[A].X, Vox[A].Y, Vox[A].Z}) <
                           SBR_MortonEncode(sbr_ivec3{Vox[B].X, Vox[B].Y, Vox[B].Z});
                });
            std::vector<uint64_t> Codes;
            std::vector<uint32_t> Cols, Nrms;
            for (size_t I : Order)
            {
                Codes.push_back(SBR_MortonEncode(sbr_ivec3{Vox[I].X, Vox[I].Y, Vox[I].Z}));
                Cols.push_back(Vox[I].Colour);
                Nrms.push_back(Vox[I].Normal);
            }
            sbr_voxel_list_desc D = ListDesc(Depth, Codes, Attrs ? &Cols : nullptr, Attrs ? &Nrms : nullptr, Sorted);
            Scene S;
            ASSERT_EQ(SBR_CreateSceneFromVoxels(&D, &S.S), SBR_OK) << SBR_GetLastError();
            SCOPED_TRACE(::testing::Message() << "depth " << Depth << " variant " << Variant);
            ExpectMatches(S.S, Ref, Vox, Attrs);
        }
}

// The same voxels as a sampler-built shell give the same node words, block by block.
TEST(Voxels, SameTreeAsSamplerBuild)
{
    for (uint32_t Depth : {6u, 8u})
    {
        const int32_t N = 1 << Depth;
        sbr_sphere_params P{};
        P.Centre = sbr_dvec3{N / 2.0, N / 2.0, N / 2.0};
        P.Radius = 0.45 * N;
        sbr_scene_desc D{};
        D.MaxDepth = Depth;
        D.Shape = SBR_SphereShellSampler(&P);
        Scene A;
        ASSERT_EQ(SBR_CreateScene(&D, &A.S), SBR_OK);
        // The shell definition of WORKLOADS.md W2, evaluated here in integers.
        const int64_t R2 = int64_t(81) * N * N / 400, C = N / 2;
        std::vector<uint64_t> Codes;
        for (int32_t Z = 0; Z < N; ++Z)
            for (int32_t Y = 0; Y < N; ++Y)
                for (int32_t X = 0; X < N; ++X)
                {
                    auto Near = [&](int64_t V) { int64_t D = V < C ? C - (V + 1) : V - C; return D < 0 ? 0 : D; };
                    auto Far = [&](int64_t V) { return std::max(std::abs(V - C), std::abs(V + 1 - C)); };
                    int64_t Mn = Near(X) * Near(X) + Near(Y) * Near(Y) + Near(Z) * Near(Z);
                    int64_t Mx = Far(X) * Far(X) + Far(Y) * Far(Y) + Far(Z) * Far(Z);
                    if (Mn <= R2 && R2 < Mx) Codes.push_back(SBR_MortonEncode(sbr_ivec3{X, Y, Z}));
                }
        std::sort(Codes.begin(), Codes.end());
        sbr_voxel_list_desc L = ListDesc(Depth, Codes, nullptr, nullptr, 1);
        Scene B;
        ASSERT_EQ(SBR_CreateSceneFromVoxels(&L, &B.S), SBR_OK) << SBR_GetLastError();
        ASSERT_EQ(A.S->Blocks.size(), B.S->Blocks.size());
        for (size_t I = 0; I < A.S->Blocks.size(); ++I)
        {
            ASSERT_EQ(A.S->Blocks[I]->NextFreeSlot, B.S->Blocks[I]->NextFreeSlot);
            for (uint32_t K = 0; K < A.S->Blocks[I]->NextFreeSlot; ++K)
                ASSERT_EQ(A.S->Blocks[I]->Entries[K], B.S->Blocks[I]->Entries[K]) << "block " << I << " slot " << K;
        }
        EXPECT_EQ(A.S->Root.Blk, B.S->Root.Blk);
        EXPECT_EQ(A.S->Root.Slot, B.S->Root.Slot);
    }
}

// A full aligned block of identical voxels becomes one coarse leaf; a differing colour keeps
// it split.
TEST(Voxels, UniformBlocksMergeIntoCoarseLeaves)
{
    const uint32_t Depth = 5;
    std::vector<uint64_t> Codes;
    for (int32_t Z = 8; Z < 16; ++Z)
        for (int32_t Y = 8; Y < 16; ++Y)
            for (int32_t X = 8; X < 16; ++X) Codes.push_back(SBR_MortonEncode(sbr_ivec3{X, Y, Z}));
    std::sort(Codes.begin(), Codes.end());
    std::vector<uint32_t> Cols(Codes.size(), 0xFF808080u), Nrms(Codes.size(), SBR_PackNormal(sbrv3{1, 0, 0}));
    {
        sbr_voxel_list_desc L = ListDesc(Depth, Codes, &Cols, &Nrms, 1);
        Scene S;
        ASSERT_EQ(SBR_CreateSceneFromVoxels(&L, &S.S), SBR_OK);
        sbr_voxel_info I;
        ASSERT_EQ(SBR_QueryVoxel(S.S, sbr_ivec3{9, 10, 11}, &I), SBR_OK);
        EXPECT_TRUE(I.Occupied);
        EXPECT_EQ(I.Depth, 2u); // the 8^3 block is one octant at depth 2
        EXPECT_EQ(I.Leaf.Size, 8);
        EXPECT_EQ(I.Colour, 0xFF808080u);
        sbr_scene_stats St;
        ASSERT_EQ(SBR_GetSceneStats(S.S, &St), SBR_OK);
        EXPECT_EQ(St.Nodes, 2u); // the root and the depth-1 node
        EXPECT_EQ(St.Voxels, 512u);
    }
    Cols[100] = 0xFF0000FFu;
    {
        sbr_voxel_list_desc L = ListDesc(Depth, Codes, &Cols, &Nrms, 1);
        Scene S;
        ASSERT_EQ(SBR_CreateSceneFromVoxels(&L, &S.S), SBR_OK);
        sbr_ivec3 V = SBR_MortonDecode(Codes[100]);
        sbr_voxel_info I;
        ASSERT_EQ(SBR_QueryVoxel(S.S, V, &I), SBR_OK);
        EXPECT_EQ(I.Depth, Depth);
        EXPECT_EQ(I.Colour, 0xFF0000FFu);
        ASSERT_EQ(SBR_QueryVoxel(S.S, sbr_ivec3{15, 15, 15}, &I), SBR_OK);
        EXPECT_EQ(I.Colour, 0xFF808080u);
    }
}

TEST(Voxels, EmptyListAndDeepScene)
{
    std::vector<uint64_t> None;
    sbr_voxel_list_desc L = ListDesc(20, None, nullptr, nullptr, 1);
    Scene E;
    ASSERT_EQ(SBR_CreateSceneFromVoxels(&L, &E.S), SBR_OK);
    sbr_scene_stats St;
    ASSERT_EQ(SBR_GetSceneStats(E.S, &St), SBR_OK);
    EXPECT_EQ(St.Voxels, 0u);
    // Three voxels at the far corners of a depth-20 scene.
    const int32_t M = (1 << 20) - 1;
    std::vector<uint64_t> Codes = {SBR_MortonEncode(sbr_ivec3{0, 0, 0}), SBR_MortonEncode(sbr_ivec3{M, 0, 7}),
                                   SBR_MortonEncode(sbr_ivec3{M, M, M})};
    std::sort(Codes.begin(), Codes.end());
    L = ListDesc(20, Codes, nullptr, nullptr, 1);
    Scene D;
    ASSERT_EQ(SBR_CreateSceneFromVoxels(&L, &D.S), SBR_OK);
    ASSERT_EQ(SBR_ValidateScene(D.S), SBR_OK);
    ASSERT_EQ(SBR_GetSceneStats(D.S, &St), SBR_OK);
    EXPECT_EQ(St.Voxels, 3u);
    sbr_voxel_info I;
    for (sbr_ivec3 V : {sbr_ivec3{0, 0, 0}, sbr_ivec3{M, 0, 7}, sbr_ivec3{M, M, M}})
    {
        ASSERT_EQ(SBR_QueryVoxel(D.S, V, &I), SBR_OK);
        EXPECT_TRUE(I.Occupied);
        EXPECT_EQ(I.Depth, 20u);
    }
    for (sbr_ivec3 V : {sbr_ivec3{1, 0, 0}, sbr_ivec3{M - 1, 0, 7}, sbr_ivec3{M, M, M - 1}})
    {
        ASSERT_EQ(SBR_QueryVoxel(D.S, V, &I), SBR_OK);
        EXPECT_FALSE(I.Occupied);
    }
}

TEST(Voxels, BadInput)
{
    sbr_svo* S = reinterpret_cast<sbr_svo*>(1);
    EXPECT_EQ(SBR_CreateSceneFromVoxels(nullptr, &S), SBR_ERROR_NULL_POINTER);
    EXPECT_EQ(S, nullptr);
    std::vector<uint64_t> Codes = {5, 3};
    sbr_voxel_list_desc L = ListDesc(4, Codes, nullptr, nullptr, 1);
    EXPECT_EQ(SBR_CreateSceneFromVoxels(&L, nullptr), SBR_ERROR_NULL_POINTER);
    EXPECT_EQ(SBR_CreateSceneFromVoxels(&L, &S), SBR_ERROR_INVALID_ARGUMENT); // not increasing
    EXPECT_NE(std::string(SBR_GetLastError()).find("SBR_CreateSceneFromVoxels"), std::string::npos);
    Codes = {3, 4096}; // 8^4 = 4096 is outside a depth-4 scene
    L = ListDesc(4, Codes, nullptr, nullptr, 1);
    EXPECT_EQ(SBR_CreateSceneFromVoxels(&L, &S), SBR_ERROR_OUT_OF_RANGE);
    L = ListDesc(0, Codes, nullptr, nullptr, 1);
    EXPECT_EQ(SBR_CreateSceneFromVoxels(&L, &S), SBR_ERROR_INVALID_ARGUMENT);
    L = ListDesc(4, Codes, nullptr, nullptr, 1);
    L.Codes = nullptr;
    EXPECT_EQ(SBR_CreateSceneFromVoxels(&L, &S), SBR_ERROR_NULL_POINTER);
    EXPECT_EQ(S, nullptr);
}

// SBR_GetVoxels lists exactly the occupied voxels of a dense walk of SBR_QueryVoxel, in increasing
// Morton code, with the attributes the queries give; coarse leaves (a solid box) expand to all
// their voxels; bad arguments fail without writing.
TEST(Voxels, GetVoxelsListsEveryOccupiedVoxel)
{
    for (int Kind = 0; Kind < 2; ++Kind)
    {
        const uint32_t D = 5;
        const int32_t N = 1 << D;
        sbr_sphere_params P{};
        sbr_box_params B{};
        B.Min = sbr_ivec3{3, 8, 0};
        B.Max = sbr_ivec3{27, 24, 16}; // aligned 8^3 and 4^3 octants inside: coarse leaves
        sbr_scene_desc Sd{};
        Sd.MaxDepth = D;
        Scene S;
        if (Kind == 0)
        {
            ASSERT_EQ(sbr_test::CreateShell(D, true, P, &S.S), SBR_OK);
        }
        else
        {
            Sd.Shape = SBR_BoxSampler(&B);
            Sd.Colour = SBR_BoxColourSampler(&B);
            ASSERT_EQ(SBR_CreateScene(&Sd, &S.S), SBR_OK);
        }
        std::vector<std::pair<uint64_t, sbr_voxel_info>> Ref;
        for (int32_t Z = 0; Z < N; ++Z)
            for (int32_t Y = 0; Y < N; ++Y)
                for (int32_t X = 0; X < N; ++X)
                {
                    sbr_voxel_info I{};
                    ASSERT_EQ(SBR_QueryVoxel(S.S, sbr_ivec3{X, Y, Z}, &I), SBR_OK);
                    if (I.Occupied) Ref.push_back({SBR_MortonEncode(sbr_ivec3{X, Y, Z}), I});
                }
        std::sort(Ref.begin(), Ref.end(), [](const auto& A, const auto& C) { return A.first < C.first; });
        size_t Count = 0;
        ASSERT_EQ(SBR_GetVoxels(S.S, nullptr, 0, &Count), SBR_OK);
        ASSERT_EQ(Count, Ref.size());
        std::vector<sbr_ivec3> V(Count);
        std::vector<uint32_t> C(Count);
        std::vector<sbrv3> Nm(Count);
        sbr_voxel_list_out Out{V.data(), C.data(), Nm.data()};
        EXPECT_EQ(SBR_GetVoxels(S.S, &Out, Count - 1, &Count), SBR_ERROR_INVALID_ARGUMENT);
        ASSERT_EQ(SBR_GetVoxels(S.S, &Out, Count, &Count), SBR_OK);
        for (size_t I = 0; I < Count; ++I)
        {
            ASSERT_EQ(SBR_MortonEncode(V[I]), Ref[I].first) << I;
            EXPECT_EQ(C[I], Ref[I].second.Colour) << I;
            EXPECT_EQ(Nm[I].X, Ref[I].second.Normal.X) << I;
            EXPECT_EQ(Nm[I].Y, Ref[I].second.Normal.Y) << I;
            EXPECT_EQ(Nm[I].Z, Ref[I].second.Normal.Z) << I;
        }
    }
    size_t Count = 7;
    EXPECT_EQ(SBR_GetVoxels(nullptr, nullptr, 0, &Count), SBR_ERROR_NULL_POINTER);
}

} // namespace
