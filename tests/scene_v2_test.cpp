// Scene files version 2 (docs/FORMAT.md, docs/design/attributes.md 2.7): round trips of scenes with
// user channels of every type x components x reduction, some stored uniform per block and some in
// full, against a dense reference of the values the scenes were built from (every voxel through
// SBR_QueryVoxelValues), against the saved scene (every record of every channel, interior octants
// and the root's value included, by a walk of both trees) and against a second save (the loaded
// blocks are the file's, byte for byte); the file's channel table without the blocks; version 1
// on request; and every forged channel table, block table mask and section size refused with
// SBR_ERROR_CORRUPT and a message naming the section and field.
#include "core/channels.h"
#include "core/scene.h"
#include "scene_compare.h"
#include "test_scenes.h"

#include <gtest/gtest.h>

#define XXH_INLINE_ALL
#include <xxhash.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace {

using Scene = sbr_test::SceneHandle;

constexpr uint32_t kDepth = 5;
constexpr int32_t kN = 1 << kDepth;

struct Combo
{
    sbr_channel_type Type;
    uint32_t Components;
    sbr_reduction Reduce;
};

// Every valid type x components x reduction (84 of them).
std::vector<Combo> AllCombos()
{
    std::vector<Combo> C;
    for (int T = SBR_CHANNEL_U8; T <= SBR_CHANNEL_F32; ++T)
        for (uint32_t N = 1; N <= 4; ++N)
            for (int R = SBR_REDUCE_MEAN; R <= SBR_REDUCE_ANY; ++R)
            {
                const bool Float = T == SBR_CHANNEL_F16 || T == SBR_CHANNEL_F32;
                if (Float && (R == SBR_REDUCE_MODE || R == SBR_REDUCE_ANY)) continue;
                C.push_back(Combo{sbr_channel_type(T), N, sbr_reduction(R)});
            }
    return C;
}

uint32_t TypeBytes(sbr_channel_type T) { return T == SBR_CHANNEL_U8 ? 1 : T == SBR_CHANNEL_U16 || T == SBR_CHANNEL_F16 ? 2 : 4; }

// A scene built from a voxel list, and the dense reference of what it holds: per voxel, occupancy
// and every user channel's value. Channel k's values: k % 3 == 0 random per voxel, 1 one constant
// (uniform in every block), 2 a constant for x < kN / 2 and random beyond (uniform in some blocks
// of the 64-node build, stored in full in others).
struct Case
{
    std::vector<Combo> Combos;
    std::vector<std::string> Names;
    std::vector<sbr_channel_desc> Descs;
    std::vector<uint64_t> Codes;
    std::vector<uint32_t> Colours, Normals;
    std::vector<std::vector<uint8_t>> Values; // per channel, packed per listed voxel
    std::vector<int32_t> Entry;               // per voxel: index in Codes, -1 when empty
    bool Colour, Normal;
    Scene S;

    Case(const std::vector<Combo>& C, bool WithColour, bool WithNormal, uint32_t Seed)
        : Combos(C), Colour(WithColour), Normal(WithNormal)
    {
        std::mt19937 Rng(Seed);
        Names.resize(C.size());
        for (size_t K = 0; K < C.size(); ++K)
        {
            Names[K] = "c" + std::to_string(K) + "_t" + std::to_string(int(C[K].Type)) + "x" +
                       std::to_string(C[K].Components) + "r" + std::to_string(int(C[K].Reduce));
            sbr_channel_desc D{};
            D.Name = Names[K].c_str();
            D.Type = C[K].Type;
            D.Components = C[K].Components;
            D.Reduction = C[K].Reduce;
            D.Default = Random(K, Rng, true);
            Descs.push_back(D);
        }
        Entry.assign(size_t(kN) * kN * kN, -1);
        Values.resize(C.size());
        for (int32_t Z = 0; Z < kN; ++Z)
            for (int32_t Y = 0; Y < kN; ++Y)
                for (int32_t X = 0; X < kN; ++X)
                {
                    const double DX = X - 15.3, DY = Y - 16.1, DZ = Z - 14.7, R = std::sqrt(DX * DX + DY * DY + DZ * DZ);
                    if (R > 14.0 || R < 9.0) continue;
                    Entry[Index(X, Y, Z)] = int32_t(Codes.size());
                    Codes.push_back(SBR_MortonEncode({X, Y, Z}));
                    Colours.push_back(0xFF000000u | Rng() % 0xFFFFFFu);
                    Normals.push_back(SBR_PackNormal(sbrv3{float(DX / R), float(DY / R), float(DZ / R)}));
                    for (size_t K = 0; K < C.size(); ++K)
                    {
                        sbr_value V = Random(K, Rng, false);
                        if (K % 3 == 1 || (K % 3 == 2 && X < kN / 2)) V = Fixed(K);
                        const uint8_t* P = reinterpret_cast<const uint8_t*>(&V);
                        Values[K].insert(Values[K].end(), P, P + Bytes(K));
                    }
                }
        std::vector<const void*> Ptrs(C.size());
        for (size_t K = 0; K < C.size(); ++K) Ptrs[K] = Values[K].data();
        sbr_voxel_list_desc L{};
        L.MaxDepth = kDepth;
        L.Codes = Codes.data();
        L.Count = Codes.size();
        L.Colours = Colour ? Colours.data() : nullptr;
        L.Normals = Normal ? Normals.data() : nullptr;
        L.Channels = Descs.data();
        L.ChannelCount = uint32_t(Descs.size());
        L.ChannelValues = Ptrs.data();
        L.Threads = 2;
        EXPECT_EQ(SBR_CreateSceneFromVoxels(&L, &S.S), SBR_OK) << SBR_GetLastError();
    }
    static size_t Index(int32_t X, int32_t Y, int32_t Z) { return (size_t(Z) * kN + size_t(Y)) * kN + size_t(X); }
    uint32_t Bytes(size_t K) const { return TypeBytes(Combos[K].Type) * Combos[K].Components; }
    sbr_value Random(size_t K, std::mt19937& Rng, bool Small) const
    {
        sbr_value V{};
        const Combo& C = Combos[K];
        const bool Few = C.Reduce == SBR_REDUCE_MODE || C.Reduce == SBR_REDUCE_ANY || Small;
        for (uint32_t I = 0; I < C.Components; ++I)
        {
            const uint32_t H = Rng();
            const uint32_t U = Few ? (C.Reduce == SBR_REDUCE_ANY ? 1u << (H % 7) : H % 4) : H;
            switch (C.Type)
            {
            case SBR_CHANNEL_U8: V.U8[I] = uint8_t(U); break;
            case SBR_CHANNEL_U16: V.U16[I] = uint16_t(U); break;
            case SBR_CHANNEL_U32: V.U32[I] = U; break;
            case SBR_CHANNEL_F16: V.U16[I] = sbr::FloatToHalf(float(int32_t(H % 4001) - 2000) / 16.0f); break;
            case SBR_CHANNEL_F32: V.F32[I] = float(int32_t(H % 2000001) - 1000000) / 9.0f; break;
            }
        }
        return V;
    }
    sbr_value Fixed(size_t K) const
    {
        std::mt19937 Rng(uint32_t(1000 + K));
        return Random(K, Rng, false);
    }
};

std::vector<uint8_t> Image(const sbr_svo* S, uint32_t Version = 0)
{
    sbr_save_options O{};
    O.Version = Version;
    size_t Size = 0;
    EXPECT_EQ(SBR_SaveSceneToMemoryWithOptions(S, &O, nullptr, 0, &Size), SBR_OK) << SBR_GetLastError();
    std::vector<uint8_t> F(Size);
    EXPECT_EQ(SBR_SaveSceneToMemoryWithOptions(S, &O, F.data(), F.size(), &Size), SBR_OK) << SBR_GetLastError();
    return F;
}

sbr_result Load(const std::vector<uint8_t>& F, Scene& Out)
{
    sbr_load_options O{};
    O.FullValidation = 1;
    return SBR_LoadSceneFromMemory(F.data(), F.size(), &O, &Out.S);
}

// Every voxel of S against the case's reference: occupancy, every user channel's value, and the
// built-ins against the listed colour and normal.
void ExpectVoxelsMatch(const Case& C, const sbr_svo* S)
{
    sbr_scene_info Info{};
    ASSERT_EQ(SBR_GetSceneInfo(S, &Info), SBR_OK);
    const uint32_t B0 = uint32_t(C.Colour) + uint32_t(C.Normal);
    ASSERT_EQ(Info.ChannelCount, B0 + C.Combos.size());
    std::vector<sbr_value> V(Info.ChannelCount);
    for (int32_t Z = 0; Z < kN; ++Z)
        for (int32_t Y = 0; Y < kN; ++Y)
            for (int32_t X = 0; X < kN; ++X)
            {
                sbr_voxel_info VI{};
                ASSERT_EQ(SBR_QueryVoxelValues(S, {X, Y, Z}, &VI, V.data(), uint32_t(V.size())), SBR_OK) << SBR_GetLastError();
                const int32_t E = C.Entry[Case::Index(X, Y, Z)];
                ASSERT_EQ(VI.Occupied, uint32_t(E >= 0)) << X << " " << Y << " " << Z;
                if (E < 0) continue;
                if (C.Colour) { ASSERT_EQ(V[0].U32[0], C.Colours[size_t(E)]); }
                if (C.Normal) { ASSERT_EQ(V[B0 - 1].U32[0], C.Normals[size_t(E)]); }
                for (size_t K = 0; K < C.Combos.size(); ++K)
                {
                    sbr_value Want{};
                    std::memcpy(&Want, C.Values[K].data() + size_t(E) * C.Bytes(K), C.Bytes(K));
                    ASSERT_EQ(std::memcmp(&V[B0 + K], &Want, 16), 0) << C.Names[K] << " at " << X << " " << Y << " " << Z;
                }
            }
}

// The records of A and B, walked together from the roots: the same tree, and every (node, octant)
// record of every channel equal, interior octants included; the root values equal.
void ExpectSameRecords(const sbr_svo& A, const sbr_svo& B)
{
    const sbr::ChannelTable T = sbr::ChannelsOf(A);
    ASSERT_EQ(T.Count, sbr::ChannelsOf(B).Count);
    std::vector<std::pair<sbr::NodeRef, sbr::NodeRef>> Stack{{A.Root, B.Root}};
    uint64_t Records = 0;
    while (!Stack.empty())
    {
        const auto [NA, NB] = Stack.back();
        Stack.pop_back();
        const uint32_t WA = A.Node(NA), WB = B.Node(NB);
        ASSERT_EQ(sbr::OccupiedMask(WA), sbr::OccupiedMask(WB));
        ASSERT_EQ(sbr::LeafMask(WA), sbr::LeafMask(WB));
        for (uint32_t I = 0; I < 8; ++I)
        {
            if (!(sbr::OccupiedMask(WA) >> I & 1u)) continue;
            ++Records;
            const uint32_t RA = A.RecordIndex(NA, I), RB = B.RecordIndex(NB, I);
            for (uint32_t C = 0; C < T.Count; ++C)
            {
                sbr::ChannelValue VA, VB;
                sbr::ReadChannelValue(A, C, NA.Blk, RA, VA);
                sbr::ReadChannelValue(B, C, NB.Blk, RB, VB);
                ASSERT_EQ(std::memcmp(VA.Bytes, VB.Bytes, 16), 0) << "channel " << C << " " << T.Entries[C].Name;
            }
            if (sbr::NonLeafMask(WA) >> I & 1u) Stack.push_back({A.Child(NA, I), B.Child(NB, I)});
        }
    }
    EXPECT_GT(Records, 100u);
    for (uint32_t C = 0; C < T.Count; ++C)
    {
        sbr::ChannelValue VA, VB;
        sbr::ReadChannelValue(A, C, sbr::kNoRecordBlock, 0, VA);
        sbr::ReadChannelValue(B, C, sbr::kNoRecordBlock, 0, VB);
        EXPECT_EQ(std::memcmp(VA.Bytes, VB.Bytes, 16), 0) << "root value of channel " << C;
    }
}

// A's blocks equal B's byte for byte: nodes, far pointers, directory, every stream.
void ExpectSameBlocks(const sbr_svo& A, const sbr_svo& B)
{
    ASSERT_EQ(A.Blocks.size(), B.Blocks.size());
    for (size_t I = 0; I < A.Blocks.size(); ++I)
    {
        const sbr::Block &X = *A.Blocks[I], &Y = *B.Blocks[I];
        ASSERT_EQ(X.NextFreeSlot, Y.NextFreeSlot);
        EXPECT_EQ(std::memcmp(X.Entries, Y.Entries, size_t(X.NextFreeSlot) * 4), 0) << "block " << I;
        ASSERT_EQ(X.FarPtrs.size(), Y.FarPtrs.size());
        for (size_t F = 0; F < X.FarPtrs.size(); ++F)
            EXPECT_TRUE(X.FarPtrs[F].BlkIndex == Y.FarPtrs[F].BlkIndex && X.FarPtrs[F].NodeOffset == Y.FarPtrs[F].NodeOffset);
        EXPECT_TRUE(std::equal(X.GroupBase.begin(), X.GroupBase.end(), Y.GroupBase.begin(), Y.GroupBase.end()));
        ASSERT_EQ(X.Streams.Count(), Y.Streams.Count());
        for (size_t St = 0; St < X.Streams.Count(); ++St)
        {
            EXPECT_EQ(X.Streams[St].Uniform, Y.Streams[St].Uniform) << "block " << I << " stream " << St;
            EXPECT_TRUE(std::equal(X.Streams[St].Bytes.begin(), X.Streams[St].Bytes.end(), Y.Streams[St].Bytes.begin(),
                                   Y.Streams[St].Bytes.end()))
                << "block " << I << " stream " << St;
        }
    }
}

// What edits leave behind, by hand: the child arrays of the root's children moved to blocks of their
// own (their records copied back to back under a rank directory, every stream's, the old ones orphaned), so that a
// save must re-pack the scene. Returns the arrays moved.
uint32_t MoveGrandchildArrays(sbr_svo& S)
{
    uint32_t Moved = 0;
    const sbr::NodeRef Root = S.Root;
    const uint32_t RootNode = S.Node(Root);
    for (uint32_t K = 0; K < sbr::PopCount(sbr::NonLeafMask(RootNode)); ++K)
    {
        sbr::NodeRef P = S.FirstChild(Root);
        P.Slot += K;
        const uint32_t N = S.Node(P);
        if (!sbr::NonLeafMask(N)) continue;
        const sbr::NodeRef C = S.FirstChild(P);
        const uint32_t Count = sbr::PopCount(sbr::NonLeafMask(N));
        const uint32_t NB = S.NewBlock();
        sbr::Block& Dst = *S.Blocks[NB];
        const sbr::Block& Src = *S.Blocks[C.Blk];
        for (uint32_t U = 0; U < S.UserChannels(); ++U) Dst.Streams.User.emplace_back(&S.Mem);
        uint32_t Records = 0;
        for (uint32_t I = 0; I < Count; ++I)
        {
            uint32_t W = Src.Entries[C.Slot + I];
            if (sbr::NonLeafMask(W)) // its children stay where they are, through a far pointer
            {
                const sbr::NodeRef G = S.FirstChild(sbr::NodeRef{C.Blk, C.Slot + I});
                Dst.FarPtrs.push_back(sbr::FarPtr{G.Blk, G.Slot});
                W = sbr::MakeNode(sbr::LeafMask(W), sbr::OccupiedMask(W), uint32_t(Dst.FarPtrs.size() - 1), true);
            }
            Dst.Entries[I] = W;
            const uint32_t Recs = sbr::PopCount(sbr::OccupiedMask(W)), First = sbr::FirstRecord(Src, C.Slot + I);
            if (I % 8 == 0) Dst.GroupBase.push_back(Records); // the records back to back in slot order
            Records += Recs;
            const uint8_t* R = Src.Records().data() + size_t(First) * S.AttrStride;
            Dst.Records().insert(Dst.Records().end(), R, R + Recs * S.AttrStride);
            for (uint32_t U = 0; U < S.UserChannels(); ++U)
            {
                const uint32_t VB = sbr::ValueBytes(S.Channels->Table.Entries[S.Channels->Builtins + U]);
                for (uint32_t J = 0; J < Recs; ++J)
                {
                    const uint8_t* V = S.StreamValue(C.Blk, U + 1, VB, First + J);
                    Dst.Streams[U + 1].Bytes.insert(Dst.Streams[U + 1].Bytes.end(), V, V + VB);
                }
            }
        }
        Dst.NextFreeSlot = Count;
        sbr::Block& PB = *S.Blocks[P.Blk];
        PB.FarPtrs.push_back(sbr::FarPtr{NB, 0});
        PB.Entries[P.Slot] = sbr::MakeNode(sbr::LeafMask(N), sbr::OccupiedMask(N), uint32_t(PB.FarPtrs.size() - 1), true);
        ++Moved;
    }
    return Moved;
}

TEST(SceneV2, EveryTypeComponentsAndReductionRoundTrips)
{
    const std::vector<Combo> All = AllCombos();
    ASSERT_EQ(All.size(), 84u);
    uint64_t Uniform = 0, Full = 0;
    for (int Part = 0; Part < 3; ++Part)
    {
        // 28 channels each; colour and normal, colour only, and no built-ins.
        const std::vector<Combo> Some(All.begin() + 28 * Part, All.begin() + 28 * (Part + 1));
        SCOPED_TRACE("part " + std::to_string(Part));
        Case C(Some, Part < 2, Part == 0, 17u + uint32_t(Part));
        ASSERT_NE(C.S.S, nullptr);
        ExpectVoxelsMatch(C, C.S.S);
        const std::vector<uint8_t> F = Image(C.S.S);
        ASSERT_EQ(F[8], 2u);
        Scene L;
        ASSERT_EQ(Load(F, L), SBR_OK) << SBR_GetLastError();
        ExpectVoxelsMatch(C, L.S);
        ExpectSameRecords(*C.S.S, *L.S);
        for (double Lod : {0.0, 3.0})
            for (sbr_shading Sh : {SBR_SHADING_ALBEDO, SBR_SHADING_NORMALS, SBR_SHADING_FULL})
                EXPECT_TRUE(sbr_test::RenderFramed(C.S.S, Sh, Lod) == sbr_test::RenderFramed(L.S, Sh, Lod)) << "shading " << int(Sh) << ", lod " << Lod;
        // The loaded blocks are the file's: saved again they give the same bytes, and loaded again
        // the same blocks.
        EXPECT_TRUE(Image(L.S) == F);
        Scene L2;
        ASSERT_EQ(Load(Image(L.S), L2), SBR_OK) << SBR_GetLastError();
        ExpectSameBlocks(*L.S, *L2.S);
        // A stream is stored uniform exactly where every record of its block holds one value.
        for (const sbr::Block* B : L.S->Blocks)
        {
            const uint32_t Records = sbr::BlockRecordCount(*L.S, *B);
            for (size_t St = 1; St < B->Streams.Count(); ++St)
            {
                const sbr::RecordStream& R = B->Streams[St];
                const size_t VB = sbr::ValueBytes(L.S->Channels->Table.Entries[L.S->Channels->Builtins + St - 1]);
                if (R.Uniform)
                {
                    EXPECT_EQ(R.Bytes.size(), VB);
                    EXPECT_GT(Records, 0u);
                    ++Uniform;
                    continue;
                }
                ASSERT_EQ(R.Bytes.size(), VB * Records);
                bool Same = Records > 0;
                for (uint32_t I = 1; I < Records && Same; ++I) Same = std::memcmp(R.Bytes.data(), R.Bytes.data() + I * VB, VB) == 0;
                EXPECT_FALSE(Same) << "a stream stored in full holds one value";
                ++Full;
            }
        }
        // The table without the blocks.
        const std::string Path = ::testing::TempDir() + "/scene_v2_part" + std::to_string(Part) + ".svo";
        sbr_save_options SO{};
        SO.NoSync = 1;
        ASSERT_EQ(SBR_SaveScene(C.S.S, Path.c_str(), &SO), SBR_OK) << SBR_GetLastError();
        sbr_scene_file_info FI{};
        ASSERT_EQ(SBR_ReadSceneFileInfo(Path.c_str(), &FI), SBR_OK) << SBR_GetLastError();
        sbr_scene_info SI{};
        ASSERT_EQ(SBR_GetSceneInfo(C.S.S, &SI), SBR_OK);
        EXPECT_EQ(FI.FormatVersion, 2u);
        EXPECT_EQ(FI.ChannelCount, SI.ChannelCount);
        std::vector<sbr_channel_info> Got(FI.ChannelCount);
        uint32_t Count = 0;
        ASSERT_EQ(SBR_ReadSceneFileChannels(Path.c_str(), Got.data(), uint32_t(Got.size()), &Count), SBR_OK)
            << SBR_GetLastError();
        ASSERT_EQ(Count, SI.ChannelCount);
        for (uint32_t I = 0; I < Count; ++I)
        {
            sbr_channel_info Want{};
            ASSERT_EQ(SBR_GetChannelInfo(C.S.S, I, &Want), SBR_OK);
            EXPECT_STREQ(Got[I].Name, Want.Name);
            EXPECT_EQ(Got[I].Type, Want.Type);
            EXPECT_EQ(Got[I].Components, Want.Components);
            EXPECT_EQ(Got[I].Reduction, Want.Reduction);
            EXPECT_EQ(Got[I].Builtin, Want.Builtin);
            EXPECT_EQ(Got[I].ValueBytes, Want.ValueBytes);
            EXPECT_EQ(std::memcmp(&Got[I].Default, &Want.Default, sizeof Want.Default), 0);
        }
        Scene FromFile;
        ASSERT_EQ(SBR_LoadScene(Path.c_str(), nullptr, &FromFile.S), SBR_OK) << SBR_GetLastError();
        ExpectSameBlocks(*L.S, *FromFile.S);
        // Re-packed on saving (orphaned records in every stream left out): a canonical file of the
        // same records, no larger than the scene's own file (the builder orders the top levels
        // last, so far pointers may differ by a few).
        if (C.Colour)
        {
            ASSERT_GT(MoveGrandchildArrays(*FromFile.S), 0u);
            ASSERT_EQ(SBR_ValidateScene(FromFile.S), SBR_OK) << SBR_GetLastError();
            const std::vector<uint8_t> Packed = Image(FromFile.S);
            EXPECT_LE(Packed.size(), F.size() + 8 * L.S->Blocks.size());
            Scene R;
            ASSERT_EQ(Load(Packed, R), SBR_OK) << SBR_GetLastError();
            ExpectSameRecords(*L.S, *R.S);
            ExpectVoxelsMatch(C, R.S);
            EXPECT_TRUE(Image(R.S) == Packed) << "the re-packed layout is canonical: it saves as it is";
        }
        // Version 1 cannot hold user channels; no version 3.
        sbr_save_options V{};
        size_t Size = 0;
        V.Version = 1;
        EXPECT_EQ(SBR_SaveSceneToMemoryWithOptions(C.S.S, &V, nullptr, 0, &Size), SBR_ERROR_UNSUPPORTED);
        EXPECT_NE(std::string(SBR_GetLastError()).find("user channels"), std::string::npos) << SBR_GetLastError();
        V.Version = 3;
        EXPECT_EQ(SBR_SaveSceneToMemoryWithOptions(C.S.S, &V, nullptr, 0, &Size), SBR_ERROR_INVALID_ARGUMENT);
    }
    EXPECT_GT(Uniform, 0u);
    EXPECT_GT(Full, 0u);
    std::printf("[ streams  ] %llu (block, stream) pairs stored uniform, %llu in full\n", (unsigned long long)Uniform,
                (unsigned long long)Full);
}

// ---- forged files ---------------------------------------------------------------------------

uint32_t Get32(const std::vector<uint8_t>& F, size_t At)
{
    return uint32_t(F[At]) | uint32_t(F[At + 1]) << 8 | uint32_t(F[At + 2]) << 16 | uint32_t(F[At + 3]) << 24;
}
uint64_t Get64(const std::vector<uint8_t>& F, size_t At) { return uint64_t(Get32(F, At)) | uint64_t(Get32(F, At + 4)) << 32; }
void Put32(std::vector<uint8_t>& F, size_t At, uint32_t V)
{
    for (int I = 0; I < 4; ++I) F[At + I] = uint8_t(V >> (8 * I));
}
void Put64(std::vector<uint8_t>& F, size_t At, uint64_t V)
{
    for (int I = 0; I < 8; ++I) F[At + I] = uint8_t(V >> (8 * I));
}
uint64_t SecOff(const std::vector<uint8_t>& F, int I) { return Get64(F, 128 + 24 * I); }
uint64_t SecLen(const std::vector<uint8_t>& F, int I) { return Get64(F, 136 + 24 * I); }
// Recomputes the checksum of every section inside the file, then the header's.
void Reseal(std::vector<uint8_t>& F)
{
    for (int I = 0; I < 9; ++I)
        if (SecOff(F, I) <= F.size() && SecLen(F, I) <= F.size() - SecOff(F, I))
            Put64(F, 144 + 24 * I, XXH3_64bits(F.data() + SecOff(F, I), size_t(SecLen(F, I))));
    Put64(F, 504, XXH3_64bits(F.data(), 504));
}

// Loads a forged image: SBR_ERROR_CORRUPT, no scene, and a message holding every one of Words.
void ExpectRefused(const std::vector<uint8_t>& G, std::initializer_list<const char*> Words, const char* What)
{
    Scene B;
    EXPECT_EQ(Load(G, B), SBR_ERROR_CORRUPT) << What;
    EXPECT_EQ(B.S, nullptr);
    const std::string M = SBR_GetLastError();
    for (const char* W : Words) EXPECT_NE(M.find(W), std::string::npos) << What << ": " << M;
}

struct Forgery
{
    std::vector<uint8_t> F; // a valid image
    size_t Table = 0;       // offset of the channel table section
    uint32_t Builtins = 2, Users = 3;
    size_t Entry(uint32_t I) const { return Table + 4 + 80 * size_t(I); }
};

Forgery MakeForgery()
{
    // colour, normal and three user channels: a u8 material, an f32 x 2 and an f16 x 1.
    Forgery Fo;
    static const sbr_channel_desc D[3] = {
        {"material", SBR_CHANNEL_U8, 1, SBR_REDUCE_MODE, {}},
        {"heat", SBR_CHANNEL_F32, 2, SBR_REDUCE_MEAN, {}},
        {"wet", SBR_CHANNEL_F16, 1, SBR_REDUCE_MAX, {}},
    };
    std::vector<uint64_t> Codes;
    std::vector<uint32_t> Colours;
    std::vector<uint8_t> Mat;
    std::vector<float> Heat;
    std::vector<uint16_t> Wet;
    for (int32_t Z = 0; Z < 8; ++Z)
        for (int32_t Y = 0; Y < 8; ++Y)
            for (int32_t X = 0; X < 8; ++X)
                if ((X + Y + Z) % 3 == 0)
                {
                    Codes.push_back(SBR_MortonEncode({X, Y, Z}));
                    Colours.push_back(0xFF000000u | uint32_t(X * 30 + Y));
                    Mat.push_back(uint8_t(Z % 4));
                    Heat.push_back(float(X) * 0.5f);
                    Heat.push_back(float(Y) - 2.0f);
                    Wet.push_back(sbr::FloatToHalf(float(Z) / 8.0f));
                }
    const void* V[3] = {Mat.data(), Heat.data(), Wet.data()};
    sbr_voxel_list_desc L{};
    L.MaxDepth = 3;
    L.Codes = Codes.data();
    L.Count = Codes.size();
    L.Colours = Colours.data();
    L.Normals = Colours.data(); // any packed normals
    L.Channels = D;
    L.ChannelCount = 3;
    L.ChannelValues = V;
    Scene S;
    EXPECT_EQ(SBR_CreateSceneFromVoxels(&L, &S.S), SBR_OK) << SBR_GetLastError();
    Fo.F = Image(S.S);
    Fo.Table = size_t(SecOff(Fo.F, 5));
    Scene Check;
    EXPECT_EQ(Load(Fo.F, Check), SBR_OK) << SBR_GetLastError();
    return Fo;
}

TEST(SceneV2, ForgedChannelTablesAreRefused)
{
    const Forgery Fo = MakeForgery();
    const std::vector<uint8_t>& F = Fo.F;
    ASSERT_EQ(Get32(F, 124), 5u);
    ASSERT_EQ(Get32(F, Fo.Table), 5u);
    ASSERT_EQ(SecLen(F, 5), 4u + 80 * 5);
    auto Forge = [&](auto&& Edit, std::initializer_list<const char*> Words, const char* What) {
        std::vector<uint8_t> G = F;
        Edit(G);
        Reseal(G);
        ExpectRefused(G, Words, What);
    };
    // Truncated at every byte of the table: the file itself, and the section resized consistently
    // (every later section moved, the header resealed).
    for (uint64_t Cut = 0; Cut < SecLen(F, 5); ++Cut)
    {
        std::vector<uint8_t> G(F.begin(), F.begin() + ptrdiff_t(Fo.Table + Cut));
        ExpectRefused(G, {"truncated"}, "file cut in the channel table");
        G = F;
        const uint64_t Drop = SecLen(F, 5) - Cut;
        G.erase(G.begin() + ptrdiff_t(Fo.Table + Cut), G.begin() + ptrdiff_t(Fo.Table + SecLen(F, 5)));
        Put64(G, 136 + 24 * 5, Cut);
        for (int I = 6; I < 9; ++I) Put64(G, 128 + 24 * I, SecOff(F, I) - Drop);
        Put64(G, 112, G.size());
        Reseal(G);
        ExpectRefused(G, {"channel table"}, "channel table section cut short");
    }
    const size_t U0 = Fo.Entry(Fo.Builtins), U1 = Fo.Entry(Fo.Builtins + 1), U2 = Fo.Entry(Fo.Builtins + 2);
    Forge([&](std::vector<uint8_t>& G) { std::memcpy(&G[U1], "material", 9); }, {"channel table", "duplicate name"},
          "duplicate name");
    Forge([&](std::vector<uint8_t>& G) { G[U1 + 32] = 9; }, {"channel table", "unknown type 9"}, "unknown type");
    Forge([&](std::vector<uint8_t>& G) { G[U1 + 32] = 0; }, {"channel table", "unknown type 0"}, "type 0");
    Forge([&](std::vector<uint8_t>& G) { G[U1 + 34] = 7; }, {"channel table", "unknown reduction"}, "unknown reduction");
    Forge([&](std::vector<uint8_t>& G) { G[U1 + 34] = SBR_REDUCE_MODE; }, {"channel table", "needs an integer type"},
          "mode on f32");
    Forge([&](std::vector<uint8_t>& G) { G[U1 + 33] = 5; }, {"channel table", "components"}, "5 components");
    Forge([&](std::vector<uint8_t>& G) { G[U0 + 32] = SBR_CHANNEL_U16; }, {"channel table", "material"}, "material not u8");
    Forge([&](std::vector<uint8_t>& G) { G[U1] = '9'; }, {"channel table", "bad name"}, "bad name");
    Forge([&](std::vector<uint8_t>& G) { G[U1] = 0; }, {"channel table", "name"}, "empty name with bytes after it");
    Forge([&](std::vector<uint8_t>& G) { std::memset(&G[U1], 'a', 32); }, {"channel table", "entry 3", "name"},
          "name without its zero byte");
    // Counts: 33, and counts that do not match the flags or the header.
    Forge([&](std::vector<uint8_t>& G) { Put32(G, 124, 33); }, {"channel table", "32"}, "count 33");
    Forge([&](std::vector<uint8_t>& G) { Put32(G, 28, Get32(G, 28) & ~4u); }, {"channel table", "flags"},
          "user flag cleared");
    Forge([&](std::vector<uint8_t>& G) { Put32(G, 124, 2); }, {"channel table", "flags"}, "count 2 with user channels");
    Forge([&](std::vector<uint8_t>& G) { Put32(G, 124, 1); }, {"channel table", "flags"}, "count below the built-ins");
    Forge([&](std::vector<uint8_t>& G) { Put32(G, Fo.Table, 4); }, {"channel table", "count"}, "table count 4");
    Forge([&](std::vector<uint8_t>& G) { Put32(G, Fo.Table, 33); }, {"channel table", "count"}, "table count 33");
    // Reserved bytes, padding and flags.
    Forge([&](std::vector<uint8_t>& G) { G[U1 + 36] = 1; }, {"channel table", "entry 3", "reserved word"}, "reserved word");
    Forge([&](std::vector<uint8_t>& G) { G[U1 + 79] = 1; }, {"channel table", "entry 3", "reserved tail"}, "reserved tail");
    Forge([&](std::vector<uint8_t>& G) { G[U1 + 30] = 'x'; }, {"channel table", "entry 3", "name padding"}, "name padding");
    Forge([&](std::vector<uint8_t>& G) { G[U1 + 35] = 2; }, {"channel table", "entry 3", "flags"}, "unknown flag bits");
    Forge([&](std::vector<uint8_t>& G) { G[U0 + 40 + 1] = 1; }, {"channel table", "entry 2", "default", "padding"},
          "default padding");
    Forge([&](std::vector<uint8_t>& G) { G[U0 + 56 + 15] = 1; }, {"channel table", "entry 2", "root value", "padding"},
          "root padding");
    Forge([&](std::vector<uint8_t>& G) { G[Fo.Entry(0) + 56 + 4] = 1; }, {"channel table", "entry 0", "root value"},
          "built-in root padding");
    // The built-in flag on another name, and missing on a built-in; a built-in's fields.
    Forge([&](std::vector<uint8_t>& G) { G[U0 + 35] = 1; }, {"channel table", "entry 2", "built-in flag", "material"},
          "built-in flag on material");
    Forge([&](std::vector<uint8_t>& G) { G[Fo.Entry(1) + 35] = 0; }, {"channel table", "entry 1", "built-in"},
          "built-in flag missing");
    Forge([&](std::vector<uint8_t>& G) { G[Fo.Entry(0) + 33] = 3; }, {"channel table", "entry 0", "components"},
          "colour with 3 components");
    Forge([&](std::vector<uint8_t>& G) { G[Fo.Entry(0) + 40] ^= 1; }, {"channel table", "entry 0", "default"},
          "colour default");
    Forge([&](std::vector<uint8_t>& G) { G[Fo.Entry(1) + 56] ^= 1; }, {"channel table", "entry 1", "root value"},
          "normal root value not the header's");
    // NaN and infinity in a default or a root value, f32 and f16.
    const uint32_t NaN = 0x7FC00000u, Inf = 0x7F800000u, NegInf = 0xFF800000u;
    for (uint32_t Bits : {NaN, Inf, NegInf})
        for (size_t Field : {size_t(40), size_t(44), size_t(56), size_t(60)})
        {
            const bool Default = Field < 56;
            Forge([&](std::vector<uint8_t>& G) { Put32(G, U1 + Field, Bits); },
                  {"channel table", "entry 3", Default ? "default" : "root value", "finite"}, "non-finite f32");
        }
    for (uint16_t Half : {uint16_t(0x7C00), uint16_t(0xFC00), uint16_t(0x7E00)})
        for (size_t Field : {size_t(40), size_t(56)})
            Forge([&](std::vector<uint8_t>& G) { G[U2 + Field] = uint8_t(Half); G[U2 + Field + 1] = uint8_t(Half >> 8); },
                  {"channel table", Field == 40 ? "default" : "root value", "finite"}, "non-finite f16");
}

TEST(SceneV2, ForgedMasksSizesAndValuesAreRefused)
{
    const Forgery Fo = MakeForgery();
    const std::vector<uint8_t>& F = Fo.F;
    auto Forge = [&](auto&& Edit, std::initializer_list<const char*> Words, const char* What) {
        std::vector<uint8_t> G = F;
        Edit(G);
        Reseal(G);
        ExpectRefused(G, Words, What);
    };
    const size_t Blocks = size_t(SecOff(F, 0));
    const uint32_t BlockCount = Get32(F, 68);
    // Uniform-mask bits past the three user streams, and on stream bits of a block.
    for (uint32_t Bit : {3u, 4u, 31u})
        Forge([&](std::vector<uint8_t>& G) { Put32(G, Blocks + 12, Get32(G, Blocks + 12) | 1u << Bit); },
              {"block table", "uniform mask", "past the 3 user streams"}, "mask past the streams");
    // A mask bit that the uniform values section does not hold: its size no longer matches.
    for (uint32_t B = 0; B < BlockCount; ++B)
        for (uint32_t Bit = 0; Bit < 3; ++Bit)
            if (!(Get32(F, Blocks + 16 * B + 12) >> Bit & 1u))
            {
                Forge([&](std::vector<uint8_t>& G) { Put32(G, Blocks + 16 * B + 12, Get32(G, Blocks + 16 * B + 12) | 1u << Bit); },
                      {"uniform values", "size"}, "mask bit without a value");
                B = BlockCount;
                break;
            }
    // Section sizes that do not match the tables: bytes moved from the user records to the uniform
    // values (the header stays consistent), 4 bytes of user records added at the end, a record
    // size of the built-ins' section moved to the channel table's.
    ASSERT_GE(SecLen(F, 7), 16u);
    Forge([&](std::vector<uint8_t>& G) {
        Put64(G, 136 + 24 * 6, SecLen(G, 6) + 16);
        Put64(G, 128 + 24 * 7, SecOff(G, 7) + 16);
        Put64(G, 136 + 24 * 7, SecLen(G, 7) - 16);
    }, {"uniform values", "size"}, "uniform values section too long");
    Forge([&](std::vector<uint8_t>& G) {
        G.insert(G.begin() + ptrdiff_t(SecOff(G, 7) + SecLen(G, 7)), 4, 0);
        Put64(G, 136 + 24 * 7, SecLen(G, 7) + 4);
        Put64(G, 128 + 24 * 8, SecOff(G, 8) + 4);
        Put64(G, 112, G.size());
    }, {"user records", "size"}, "user records section too long");
    Forge([&](std::vector<uint8_t>& G) {
        Put64(G, 136 + 24 * 4, SecLen(G, 4) - 8);
        for (int I = 5; I < 9; ++I) Put64(G, 128 + 24 * I, SecOff(G, I) - 8);
        G.erase(G.begin() + ptrdiff_t(SecOff(F, 5) - 8), G.begin() + ptrdiff_t(SecOff(F, 5)));
        Put64(G, 112, G.size());
    }, {"attribute records", "size"}, "built-in records section short");
    Forge([&](std::vector<uint8_t>& G) { Put64(G, 136 + 24 * 3, 4); }, {"attribute offsets", "size"},
          "version 2 attribute offsets");
    Forge([&](std::vector<uint8_t>& G) { Put64(G, 136 + 24 * 8, 4); }, {"palette", "size"}, "palette bytes without the flag");
    Forge([&](std::vector<uint8_t>& G) { G[400] = 1; }, {"reserved header bytes"}, "reserved header bytes");
    // Non-finite or padded values in the uniform values and in the user records; a stream stored
    // in full whose records are all equal.
    const size_t Uni = size_t(SecOff(F, 6)), User = size_t(SecOff(F, 7));
    if (SecLen(F, 6) >= 16)
        Forge([&](std::vector<uint8_t>& G) { G[Uni + 15] = 1; }, {"uniform values", "padding"}, "uniform padding");
    // The user records start with the material stream (u8) of the first block stored in full:
    // find the f32 stream's first value through the block table.
    size_t At = User;
    for (uint32_t K = 0; K < 3; ++K)
        for (uint32_t B = 0; B < BlockCount; ++B)
        {
            if (Get32(F, Blocks + 16 * B + 12) >> K & 1u) continue;
            const size_t Bytes = size_t(Get32(F, Blocks + 16 * B + 8)) * (K == 0 ? 1 : K == 1 ? 8 : 2);
            if (K == 1 && Bytes)
            {
                for (uint32_t Bits : {0x7FC00000u, 0x7F800000u})
                    Forge([&](std::vector<uint8_t>& G) { Put32(G, At, Bits); }, {"user records", "heat", "finite"},
                          "non-finite record");
                Forge([&](std::vector<uint8_t>& G) {
                    for (size_t O = 8; O < Bytes; O += 8) std::memcpy(&G[At + O], &G[At], 8);
                }, {"user records", "heat", "one value"}, "stream stored in full but uniform");
                K = 3;
                break;
            }
            At += (Bytes + 3) / 4 * 4;
        }
    EXPECT_GT(At, User);
}

} // namespace

namespace {

// The palette (section 8): stored only where it differs from the default, every entry back after a
// load; version 1 refuses a scene with one; forged entries (non-finite, out of range), a stored
// default palette and a flag without the section are refused.
TEST(SceneV2, PaletteRoundTripsAndForgedPalettesAreRefused)
{
    Forgery Fo = MakeForgery();
    ASSERT_EQ(Get32(Fo.F, 28) & 8u, 0u); // the default palette: no flag, no section
    EXPECT_EQ(SecLen(Fo.F, 8), 0u);
    Scene S;
    ASSERT_EQ(Load(Fo.F, S), SBR_OK) << SBR_GetLastError();
    std::vector<sbr_palette_entry> Want(SBR_PALETTE_SIZE);
    ASSERT_EQ(SBR_GetPalette(S.S, 0, SBR_PALETTE_SIZE, Want.data()), SBR_OK);
    std::mt19937 Rng(5);
    for (uint32_t I : {0u, 1u, 7u, 200u, 255u})
    {
        sbr_palette_entry& E = Want[I];
        const auto U = [&] { return float(Rng() % 1001) / 1000.0f; };
        E = sbr_palette_entry{{U(), U(), U()}, U(), U(), {U() * 5, U(), 0.0f}, uint32_t(Rng())};
        ASSERT_EQ(SBR_SetPalette(S.S, I, 1, &E), SBR_OK) << SBR_GetLastError();
    }
    const std::vector<uint8_t> F = Image(S.S);
    ASSERT_EQ(Get32(F, 28) & 8u, 8u);
    ASSERT_EQ(SecLen(F, 8), uint64_t(SBR_PALETTE_SIZE) * 36);
    Scene L;
    ASSERT_EQ(Load(F, L), SBR_OK) << SBR_GetLastError();
    std::vector<sbr_palette_entry> Got(SBR_PALETTE_SIZE);
    ASSERT_EQ(SBR_GetPalette(L.S, 0, SBR_PALETTE_SIZE, Got.data()), SBR_OK);
    EXPECT_EQ(std::memcmp(Got.data(), Want.data(), sizeof(sbr_palette_entry) * SBR_PALETTE_SIZE), 0);
    EXPECT_TRUE(Image(L.S) == F);
    ExpectSameRecords(*S.S, *L.S);
    {
        // Version 1 holds no palette (a scene without user channels).
        const uint64_t Code = SBR_MortonEncode({1, 1, 1});
        const uint32_t Colour = 0xFF336699u;
        sbr_voxel_list_desc D{};
        D.MaxDepth = 2;
        D.Codes = &Code;
        D.Count = 1;
        D.Colours = &Colour;
        Scene P;
        ASSERT_EQ(SBR_CreateSceneFromVoxels(&D, &P.S), SBR_OK) << SBR_GetLastError();
        sbr_save_options V{};
        V.Version = 1;
        size_t Size = 0;
        EXPECT_EQ(SBR_SaveSceneToMemoryWithOptions(P.S, &V, nullptr, 0, &Size), SBR_OK);
        ASSERT_EQ(SBR_SetPalette(P.S, 2, 1, &Want[0]), SBR_OK) << SBR_GetLastError();
        EXPECT_EQ(SBR_SaveSceneToMemoryWithOptions(P.S, &V, nullptr, 0, &Size), SBR_ERROR_UNSUPPORTED);
        EXPECT_NE(std::string(SBR_GetLastError()).find("palette"), std::string::npos) << SBR_GetLastError();
        Scene Back;
        ASSERT_EQ(Load(Image(P.S), Back), SBR_OK) << SBR_GetLastError();
        sbr_palette_entry E{};
        ASSERT_EQ(SBR_GetPalette(Back.S, 2, 1, &E), SBR_OK);
        EXPECT_EQ(std::memcmp(&E, &Want[0], sizeof E), 0);
    }

    const size_t Pal = size_t(SecOff(F, 8));
    auto Forge = [&](auto&& Edit, std::initializer_list<const char*> Words, const char* What) {
        std::vector<uint8_t> G = F;
        Edit(G);
        Reseal(G);
        ExpectRefused(G, Words, What);
    };
    const uint32_t NaN = 0x7FC00000u, Inf = 0x7F800000u, Two = 0x40000000u, Minus = 0xBF800000u;
    // Entry 7: albedo x (word 0), roughness (3), metalness (4), emission y (6).
    Forge([&](std::vector<uint8_t>& G) { Put32(G, Pal + 36 * 7, NaN); }, {"palette", "Entries[7].Albedo.X", "finite"}, "NaN albedo");
    Forge([&](std::vector<uint8_t>& G) { Put32(G, Pal + 36 * 7 + 24, Inf); }, {"palette", "Entries[7].Emission.Y", "finite"},
          "infinite emission");
    Forge([&](std::vector<uint8_t>& G) { Put32(G, Pal + 36 * 7 + 12, Two); }, {"palette", "Entries[7].Roughness", "outside"},
          "roughness 2");
    Forge([&](std::vector<uint8_t>& G) { Put32(G, Pal + 36 * 9 + 16, Minus); }, {"palette", "Entries[9].Metalness", "outside"},
          "metalness -1");
    Forge([&](std::vector<uint8_t>& G) { Put32(G, Pal + 36 * 9 + 20, Minus); }, {"palette", "Entries[9].Emission.X", "outside"},
          "negative emission");
    // The default palette stored: the flag must then be clear.
    Forge([&](std::vector<uint8_t>& G) {
        const sbr_palette_entry* D = nullptr;
        std::vector<sbr_palette_entry> Def(SBR_PALETTE_SIZE);
        ASSERT_EQ(SBR_GetPalette(S.S, 0, 0, Def.data()), SBR_OK);
        Scene Plain;
        ASSERT_EQ(Load(Fo.F, Plain), SBR_OK);
        ASSERT_EQ(SBR_GetPalette(Plain.S, 0, SBR_PALETTE_SIZE, Def.data()), SBR_OK);
        D = Def.data();
        std::memcpy(&G[Pal], D, size_t(SBR_PALETTE_SIZE) * 36);
    }, {"palette", "default"}, "default palette stored");
    // The flag without the section, and the section without the flag.
    Forge([&](std::vector<uint8_t>& G) { Put32(G, 28, Get32(G, 28) & ~8u); }, {"palette", "size"}, "section without the flag");
    {
        std::vector<uint8_t> G = Fo.F;
        Put32(G, 28, Get32(G, 28) | 8u);
        Reseal(G);
        ExpectRefused(G, {"palette", "size"}, "flag without the section");
    }
}

} // namespace
