// Scenes with user channels (docs/design/attributes.md, step 2b): sampler and voxel-list builds
// against a dense reference that classifies the same shape and samples the same channels on the
// leaf boxes it finds; every record of every channel (leaves and interior octants, the root's
// value) against a recursive reduction over that reference; the uniform blocks it implies; the
// voxel-list build against the sampler build byte for byte; stream 0 of colour+normal scenes
// against the version 1 fixtures and against the same scene with user channels; the queries, ray
// records, renders, statistics, a save and load, and the refusals of the calls later steps add.
#include "core/channels.h"
#include "core/scene.h"
#include "test_scenes.h"
#include "v1_fixtures.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <map>
#include <set>
#include <string>
#include <unordered_map>
#include <vector>

namespace {

constexpr uint32_t kDepth = 6;
constexpr int32_t kN = 1 << kDepth;

// A ball: boxes wholly inside are FULL (coarse leaves), boxes it misses EMPTY.
struct Ball
{
    double C[3];
    double R;
};
sbr_shape_class BallClass(sbr_box B, const sbr_svo*, const void* U)
{
    const Ball& P = *static_cast<const Ball*>(U);
    double Near = 0, Far = 0;
    for (int A = 0; A < 3; ++A)
    {
        const double Lo = (&B.Min.X)[A], Hi = Lo + B.Size, C = P.C[A];
        const double DN = C < Lo ? Lo - C : C > Hi ? C - Hi : 0.0;
        const double DF = std::max(std::fabs(C - Lo), std::fabs(C - Hi));
        Near += DN * DN;
        Far += DF * DF;
    }
    if (Near >= P.R * P.R) return SBR_SHAPE_EMPTY;
    if (Far <= P.R * P.R) return SBR_SHAPE_FULL;
    return SBR_SHAPE_PARTIAL;
}
const Ball kBall{{30.5, 33.25, 31.75}, 21.0};

// What channel K of the test set holds on a box. Mode and any channels take few distinct values so
// that their reductions have ties and overlaps to decide; "parity" differs between any two sibling
// boxes, so no eight siblings are ever equal in every channel; "constant" and the channels without
// a sampler are uniform everywhere.
struct Spec
{
    const char* Name;
    sbr_channel_type Type;
    uint32_t Components;
    sbr_reduction Reduce;
    int Kind; // 0: varied, 1: parity, 2: constant, 3: no sampler (default)
};
const Spec kSpecs[] = {
    {"material", SBR_CHANNEL_U8, 1, SBR_REDUCE_MODE, 0},  {"u8_mean", SBR_CHANNEL_U8, 3, SBR_REDUCE_MEAN, 0},
    {"u8_min", SBR_CHANNEL_U8, 2, SBR_REDUCE_MIN, 0},      {"u8_max", SBR_CHANNEL_U8, 4, SBR_REDUCE_MAX, 0},
    {"u8_any", SBR_CHANNEL_U8, 1, SBR_REDUCE_ANY, 0},      {"u16_mean", SBR_CHANNEL_U16, 1, SBR_REDUCE_MEAN, 0},
    {"u16_mode", SBR_CHANNEL_U16, 2, SBR_REDUCE_MODE, 0},  {"u16_min", SBR_CHANNEL_U16, 3, SBR_REDUCE_MIN, 0},
    {"u16_max", SBR_CHANNEL_U16, 1, SBR_REDUCE_MAX, 0},    {"u16_any", SBR_CHANNEL_U16, 4, SBR_REDUCE_ANY, 0},
    {"u32_mean", SBR_CHANNEL_U32, 2, SBR_REDUCE_MEAN, 0},  {"u32_mode", SBR_CHANNEL_U32, 1, SBR_REDUCE_MODE, 0},
    {"u32_min", SBR_CHANNEL_U32, 4, SBR_REDUCE_MIN, 0},    {"u32_max", SBR_CHANNEL_U32, 3, SBR_REDUCE_MAX, 0},
    {"u32_any", SBR_CHANNEL_U32, 1, SBR_REDUCE_ANY, 0},    {"f16_mean", SBR_CHANNEL_F16, 3, SBR_REDUCE_MEAN, 0},
    {"f16_min", SBR_CHANNEL_F16, 1, SBR_REDUCE_MIN, 0},    {"f16_max", SBR_CHANNEL_F16, 2, SBR_REDUCE_MAX, 0},
    {"f32_mean", SBR_CHANNEL_F32, 1, SBR_REDUCE_MEAN, 0},  {"f32_min", SBR_CHANNEL_F32, 4, SBR_REDUCE_MIN, 0},
    {"f32_max", SBR_CHANNEL_F32, 2, SBR_REDUCE_MAX, 0},    {"parity", SBR_CHANNEL_U8, 1, SBR_REDUCE_MEAN, 1},
    {"constant", SBR_CHANNEL_U16, 2, SBR_REDUCE_MEAN, 2},  {"unsampled", SBR_CHANNEL_F32, 1, SBR_REDUCE_MIN, 3},
};
constexpr uint32_t kUsers = sizeof(kSpecs) / sizeof(kSpecs[0]);

uint32_t TypeBytes(sbr_channel_type T) { return T == SBR_CHANNEL_U8 ? 1 : T == SBR_CHANNEL_U16 || T == SBR_CHANNEL_F16 ? 2 : 4; }

sbr_value Default(uint32_t K)
{
    sbr_value V{};
    if (kSpecs[K].Type == SBR_CHANNEL_F32) V.F32[0] = -1.5f;
    else if (kSpecs[K].Type == SBR_CHANNEL_F16) V.U16[0] = sbr::FloatToHalf(0.25f);
    else V.U8[0] = 7;
    return V;
}

sbr_value Sample(sbr_box B, uint32_t K)
{
    sbr_value V{};
    const Spec& S = kSpecs[K];
    const uint32_t Seed = sbr_test::Hash(B.Min.X, B.Min.Y, B.Min.Z, B.Size * 64 + int(K));
    for (uint32_t C = 0; C < S.Components; ++C)
    {
        const uint32_t H = sbr_test::Hash(int(Seed), int(C), 0);
        const bool Few = S.Reduce == SBR_REDUCE_MODE || S.Reduce == SBR_REDUCE_ANY;
        uint32_t I = Few ? (S.Reduce == SBR_REDUCE_ANY ? 1u << (H % 5) : H % 3) : H;
        if (S.Kind == 1) I = uint32_t((B.Min.X / B.Size) & 1) | uint32_t((B.Min.Y / B.Size) & 1) << 1 | uint32_t((B.Min.Z / B.Size) & 1) << 2;
        if (S.Kind == 2) I = 40 + C;
        switch (S.Type)
        {
        case SBR_CHANNEL_U8: V.U8[C] = uint8_t(I); break;
        case SBR_CHANNEL_U16: V.U16[C] = uint16_t(I); break;
        case SBR_CHANNEL_U32: V.U32[C] = I; break;
        case SBR_CHANNEL_F16: V.U16[C] = sbr::FloatToHalf(float(int32_t(H % 2001) - 1000) / 37.0f); break;
        case SBR_CHANNEL_F32: V.F32[C] = float(int32_t(H % 200001) - 100000) / 7.0f; break;
        }
    }
    return V;
}

struct SamplerTag
{
    uint32_t K;
};
const SamplerTag kTags[kUsers] = {{0},  {1},  {2},  {3},  {4},  {5},  {6},  {7},  {8},  {9},  {10}, {11},
                                  {12}, {13}, {14}, {15}, {16}, {17}, {18}, {19}, {20}, {21}, {22}, {23}};
void SampleFn(sbr_box B, const sbr_svo*, const void* U, sbr_value* Out) { *Out = Sample(B, static_cast<const SamplerTag*>(U)->K); }

sbrv3 ColourFn(sbr_box B, const sbr_svo*, const void*)
{
    return sbrv3{float(B.Min.X) / kN, float(B.Min.Y) / kN, float(B.Min.Z + B.Size) / kN};
}

std::vector<sbr_channel_desc> Descs()
{
    std::vector<sbr_channel_desc> D(kUsers);
    for (uint32_t K = 0; K < kUsers; ++K) D[K] = sbr_channel_desc{kSpecs[K].Name, kSpecs[K].Type, kSpecs[K].Components, kSpecs[K].Reduce, Default(K)};
    return D;
}

std::vector<sbr_value_sampler> Samplers()
{
    std::vector<sbr_value_sampler> S(kUsers);
    for (uint32_t K = 0; K < kUsers; ++K)
        S[K] = kSpecs[K].Kind == 3 ? sbr_value_sampler{nullptr, nullptr} : sbr_value_sampler{SampleFn, &kTags[K]};
    return S;
}

struct Owned
{
    sbr_svo* S = nullptr;
    ~Owned() { SBR_DestroyScene(S); }
};

sbr_result BuildSampled(bool Colour, bool WithChannels, sbr_svo** Out)
{
    static const std::vector<sbr_channel_desc> D = Descs();
    static const std::vector<sbr_value_sampler> Sm = Samplers();
    sbr_scene_desc Desc{};
    Desc.MaxDepth = kDepth;
    Desc.Shape = sbr_shape_sampler{BallClass, nullptr, &kBall};
    if (Colour) Desc.Colour = sbr_data_sampler{ColourFn, nullptr};
    if (WithChannels)
    {
        Desc.Channels = D.data();
        Desc.ChannelCount = kUsers;
        Desc.ChannelSamplers = Sm.data();
    }
    Desc.Threads = 3;
    return SBR_CreateScene(&Desc, Out);
}

// ---- the dense reference --------------------------------------------------------------------

struct Reference
{
    std::vector<int32_t> LeafOf; // per voxel: index into Leaves, -1 when empty
    std::vector<sbr_box> Leaves;

    Reference()
    {
        LeafOf.assign(size_t(kN) * kN * kN, -1);
        Walk(sbr_box{{0, 0, 0}, kN});
    }
    void Walk(const sbr_box& B)
    {
        const sbr_shape_class C = BallClass(B, nullptr, &kBall);
        if (C == SBR_SHAPE_EMPTY) return;
        if (C == SBR_SHAPE_FULL || B.Size == 1)
        {
            if (B.Size == kN) { ADD_FAILURE() << "the whole scene is one leaf"; return; }
            const int32_t L = int32_t(Leaves.size());
            Leaves.push_back(B);
            for (int32_t Z = 0; Z < B.Size; ++Z)
                for (int32_t Y = 0; Y < B.Size; ++Y)
                    for (int32_t X = 0; X < B.Size; ++X) LeafOf[Index(B.Min.X + X, B.Min.Y + Y, B.Min.Z + Z)] = L;
            return;
        }
        const int32_t H = B.Size / 2;
        for (uint32_t I = 0; I < 8; ++I)
            Walk(sbr_box{{B.Min.X + int32_t(I & 1) * H, B.Min.Y + int32_t(I >> 1 & 1) * H, B.Min.Z + int32_t(I >> 2) * H}, H});
    }
    static size_t Index(int32_t X, int32_t Y, int32_t Z) { return (size_t(Z) * kN + size_t(Y)) * kN + size_t(X); }
    static uint64_t Key(const sbr_box& B) { return uint64_t(B.Min.X) | uint64_t(B.Min.Y) << 16 | uint64_t(B.Min.Z) << 32 | uint64_t(B.Size) << 48; }
    uint64_t Occupied(const sbr_box& B) const
    {
        auto It = Counts.find(Key(B));
        if (It != Counts.end()) return It->second;
        uint64_t N = 0;
        if (B.Size == 1) N = LeafOf[Index(B.Min.X, B.Min.Y, B.Min.Z)] >= 0;
        else
            for (uint32_t I = 0; I < 8; ++I) N += Occupied(Child(B, I));
        Counts.emplace(Key(B), N);
        return N;
    }
    static sbr_box Child(const sbr_box& B, uint32_t I)
    {
        const int32_t H = B.Size / 2;
        return sbr_box{{B.Min.X + int32_t(I & 1) * H, B.Min.Y + int32_t(I >> 1 & 1) * H, B.Min.Z + int32_t(I >> 2) * H}, H};
    }
    // The value channel K must hold for the occupied box B: the leaf's sample, or the reduction of
    // the occupied octants' values weighted by their occupied voxels (as float).
    sbr_value Value(const sbr_box& B, uint32_t K, const sbr::Channel& C) const
    {
        const uint64_t MemoKey = Key(B) ^ uint64_t(K) << 56;
        auto It = Memo.find(MemoKey);
        if (It != Memo.end()) return It->second;
        sbr_value Out{};
        const int32_t L = LeafOf[Index(B.Min.X, B.Min.Y, B.Min.Z)];
        if (L >= 0 && Leaves[size_t(L)].Size >= B.Size)
            Out = kSpecs[K].Kind == 3 ? Default(K) : Sample(Leaves[size_t(L)], K);
        else
        {
            uint8_t In[8 * 16];
            float W[8];
            uint32_t N = 0;
            const uint32_t Bytes = sbr::ValueBytes(C);
            for (uint32_t I = 0; I < 8; ++I)
            {
                const sbr_box CB = Child(B, I);
                const uint64_t Occ = Occupied(CB);
                if (!Occ) continue;
                const sbr_value V = Value(CB, K, C);
                std::memcpy(In + N * Bytes, &V, Bytes);
                W[N++] = float(Occ);
            }
            sbr::ReduceValues(C, In, W, N, &Out);
        }
        Memo.emplace(MemoKey, Out);
        return Out;
    }
    mutable std::unordered_map<uint64_t, uint64_t> Counts;
    mutable std::unordered_map<uint64_t, sbr_value> Memo;
};

const Reference& Ref()
{
    static const Reference R;
    return R;
}

std::string Hex(const void* P, uint32_t Bytes)
{
    std::string S;
    char B[4];
    for (uint32_t I = 0; I < Bytes; ++I)
    {
        std::snprintf(B, sizeof B, "%02x", static_cast<const uint8_t*>(P)[I]);
        S += B;
    }
    return S;
}

// Every record of every user channel of S (walked from the root) against the reference, the root's
// value, and the uniform flags: a (block, channel) is uniform exactly when every record the tree
// puts in that block has the same reference value.
void ExpectRecordsMatch(const sbr_svo& S)
{
    const Reference& R = Ref();
    ASSERT_NE(S.Channels, nullptr);
    const uint32_t B0 = S.Channels->Builtins;
    std::vector<std::vector<std::set<std::string>>> Seen(S.Blocks.size(), std::vector<std::set<std::string>>(kUsers));
    struct Item
    {
        sbr::NodeRef N;
        sbr_box B;
    };
    std::vector<Item> Stack{{S.Root, sbr_box{{0, 0, 0}, kN}}};
    uint64_t Records = 0;
    while (!Stack.empty())
    {
        const Item It = Stack.back();
        Stack.pop_back();
        const uint32_t Node = S.Node(It.N);
        const int32_t H = It.B.Size / 2;
        for (uint32_t I = 0; I < 8; ++I)
        {
            if (!(sbr::OccupiedMask(Node) >> I & 1u)) continue;
            const sbr_box CB{{It.B.Min.X + int32_t(I & 1) * H, It.B.Min.Y + int32_t(I >> 1 & 1) * H, It.B.Min.Z + int32_t(I >> 2) * H}, H};
            const uint32_t Index = S.RecordIndex(It.N, I);
            ++Records;
            for (uint32_t K = 0; K < kUsers; ++K)
            {
                const sbr::Channel& C = S.Channels->Table.Entries[B0 + K];
                sbr::ChannelValue Got;
                sbr::ReadChannelValue(S, B0 + K, It.N.Blk, Index, Got);
                const sbr_value Want = R.Value(CB, K, C);
                const uint32_t Bytes = sbr::ValueBytes(C);
                if (std::memcmp(Got.Bytes, &Want, Bytes) != 0)
                {
                    ASSERT_EQ(Hex(Got.Bytes, Bytes), Hex(&Want, Bytes))
                        << kSpecs[K].Name << " at box (" << CB.Min.X << ", " << CB.Min.Y << ", " << CB.Min.Z << ") size " << CB.Size;
                }
                Seen[It.N.Blk][K].insert(Hex(&Want, Bytes));
            }
            if (sbr::NonLeafMask(Node) >> I & 1u) Stack.push_back(Item{S.Child(It.N, I), CB});
        }
    }
    EXPECT_GT(Records, uint64_t(R.Leaves.size()));
    uint64_t Uniform = 0, NonUniform = 0;
    for (size_t B = 0; B < S.Blocks.size(); ++B)
        for (uint32_t K = 0; K < kUsers; ++K)
        {
            if (Seen[B][K].empty()) continue;
            const bool Want = Seen[B][K].size() == 1;
            EXPECT_EQ(S.Blocks[B]->Streams[K + 1].Uniform, Want) << "block " << B << " channel " << kSpecs[K].Name;
            (Want ? Uniform : NonUniform) += 1;
        }
    EXPECT_GT(Uniform, 0u);
    EXPECT_GT(NonUniform, 0u);
    for (uint32_t K = 0; K < kUsers; ++K)
    {
        const sbr::Channel& C = S.Channels->Table.Entries[B0 + K];
        const sbr_value Want = R.Value(sbr_box{{0, 0, 0}, kN}, K, C);
        EXPECT_EQ(Hex(S.Channels->Root[B0 + K].Bytes, sbr::ValueBytes(C)), Hex(&Want, sbr::ValueBytes(C))) << kSpecs[K].Name;
    }
}

// Every voxel through SBR_QueryVoxelValues against the reference's leaf values (and the built-ins
// against SBR_QueryVoxel).
void ExpectVoxelsMatch(const sbr_svo* S)
{
    const Reference& R = Ref();
    sbr_scene_info Info{};
    ASSERT_EQ(SBR_GetSceneInfo(S, &Info), SBR_OK);
    const uint32_t B0 = Info.ChannelCount - kUsers;
    std::vector<sbr_value> V(Info.ChannelCount);
    for (int32_t Z = 0; Z < kN; ++Z)
        for (int32_t Y = 0; Y < kN; ++Y)
            for (int32_t X = 0; X < kN; ++X)
            {
                sbr_voxel_info VI{}, Old{};
                ASSERT_EQ(SBR_QueryVoxelValues(S, {X, Y, Z}, &VI, V.data(), uint32_t(V.size())), SBR_OK) << SBR_GetLastError();
                ASSERT_EQ(SBR_QueryVoxel(S, {X, Y, Z}, &Old), SBR_OK);
                const int32_t L = R.LeafOf[Reference::Index(X, Y, Z)];
                ASSERT_EQ(VI.Occupied, uint32_t(L >= 0)) << X << " " << Y << " " << Z;
                if (B0) { EXPECT_EQ(V[0].U32[0], Old.Colour); }
                if (L < 0)
                {
                    const sbr_value Zero{};
                    for (const sbr_value& E : V) ASSERT_EQ(std::memcmp(&E, &Zero, 16), 0);
                    continue;
                }
                EXPECT_EQ(VI.Leaf.Size, R.Leaves[size_t(L)].Size);
                for (uint32_t K = 0; K < kUsers; ++K)
                {
                    const sbr_value Want = kSpecs[K].Kind == 3 ? Default(K) : Sample(R.Leaves[size_t(L)], K);
                    if (std::memcmp(&V[B0 + K], &Want, 16) != 0)
                    {
                        ASSERT_EQ(Hex(&V[B0 + K], 16), Hex(&Want, 16)) << kSpecs[K].Name << " voxel " << X << " " << Y << " " << Z;
                    }
                }
            }
}

TEST(ChannelScene, SampledEveryTypeMatchesTheReference)
{
    for (bool Colour : {false, true})
    {
        Owned S;
        ASSERT_EQ(BuildSampled(Colour, true, &S.S), SBR_OK) << SBR_GetLastError();
        EXPECT_EQ(SBR_ValidateScene(S.S), SBR_OK) << SBR_GetLastError();
        ExpectRecordsMatch(*S.S);
        ExpectVoxelsMatch(S.S);
    }
}

// Saved (file format version 2) and loaded, the sampled scene with every type still matches the
// reference in every record, interior octants and uniform blocks included, and in every voxel.
TEST(ChannelScene, SavedAndLoadedMatchesTheReference)
{
    for (bool Colour : {false, true})
    {
        Owned S;
        ASSERT_EQ(BuildSampled(Colour, true, &S.S), SBR_OK) << SBR_GetLastError();
        size_t Size = 0;
        ASSERT_EQ(SBR_SaveSceneToMemory(S.S, nullptr, 0, &Size), SBR_OK) << SBR_GetLastError();
        std::vector<uint8_t> F(Size);
        ASSERT_EQ(SBR_SaveSceneToMemory(S.S, F.data(), F.size(), &Size), SBR_OK) << SBR_GetLastError();
        Owned L;
        sbr_load_options O{};
        O.FullValidation = 1;
        ASSERT_EQ(SBR_LoadSceneFromMemory(F.data(), F.size(), &O, &L.S), SBR_OK) << SBR_GetLastError();
        ExpectRecordsMatch(*L.S);
        ExpectVoxelsMatch(L.S);
    }
}

// The sampled scene's leaves as a voxel list (every occupied voxel with its leaf's values), in
// shuffled order with duplicates, builds the same blocks byte for byte: eight equal siblings merge
// exactly where the sampler found a full box.
TEST(ChannelScene, VoxelListBuildEqualsSamplerBuild)
{
    const Reference& R = Ref();
    std::vector<uint64_t> Codes;
    std::vector<std::vector<uint8_t>> Values(kUsers);
    for (int32_t Z = 0; Z < kN; ++Z)
        for (int32_t Y = 0; Y < kN; ++Y)
            for (int32_t X = 0; X < kN; ++X)
            {
                const int32_t L = R.LeafOf[Reference::Index(X, Y, Z)];
                if (L < 0) continue;
                Codes.push_back(SBR_MortonEncode({X, Y, Z}));
                for (uint32_t K = 0; K < kUsers; ++K)
                {
                    const sbr_value V = Sample(R.Leaves[size_t(L)], K);
                    const uint8_t* P = reinterpret_cast<const uint8_t*>(&V);
                    Values[K].insert(Values[K].end(), P, P + TypeBytes(kSpecs[K].Type) * kSpecs[K].Components);
                }
            }
    // Reverse the list and repeat its first entry with other values at the end (the first of
    // duplicates is kept).
    const size_t N = Codes.size();
    std::vector<uint64_t> Shuffled(Codes.rbegin(), Codes.rend());
    Shuffled.push_back(Codes.back());
    std::vector<std::vector<uint8_t>> ShuffledValues(kUsers);
    std::vector<const void*> Ptrs(kUsers);
    for (uint32_t K = 0; K < kUsers; ++K)
    {
        const size_t B = TypeBytes(kSpecs[K].Type) * kSpecs[K].Components;
        for (size_t I = N; I-- > 0;) ShuffledValues[K].insert(ShuffledValues[K].end(), &Values[K][I * B], &Values[K][I * B] + B);
        for (size_t I = 0; I < B; ++I) ShuffledValues[K].push_back(uint8_t(0x5A));
        Ptrs[K] = kSpecs[K].Kind == 3 ? nullptr : ShuffledValues[K].data();
    }
    const std::vector<sbr_channel_desc> D = Descs();
    sbr_voxel_list_desc L{};
    L.MaxDepth = kDepth;
    L.Codes = Shuffled.data();
    L.Count = Shuffled.size();
    L.Channels = D.data();
    L.ChannelCount = kUsers;
    L.ChannelValues = Ptrs.data();
    L.Threads = 2;
    Owned FromList, Sampled;
    ASSERT_EQ(SBR_CreateSceneFromVoxels(&L, &FromList.S), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(BuildSampled(false, true, &Sampled.S), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(SBR_ValidateScene(FromList.S), SBR_OK) << SBR_GetLastError();
    const sbr_svo& A = *FromList.S;
    const sbr_svo& B = *Sampled.S;
    ASSERT_EQ(A.Blocks.size(), B.Blocks.size());
    EXPECT_EQ(A.Root.Blk, B.Root.Blk);
    EXPECT_EQ(A.Root.Slot, B.Root.Slot);
    for (size_t I = 0; I < A.Blocks.size(); ++I)
    {
        const sbr::Block& X = *A.Blocks[I];
        const sbr::Block& Y = *B.Blocks[I];
        ASSERT_EQ(X.NextFreeSlot, Y.NextFreeSlot) << "block " << I;
        EXPECT_EQ(std::memcmp(X.Entries, Y.Entries, X.NextFreeSlot * 4u), 0) << "block " << I;
        EXPECT_TRUE(X.GroupBase == Y.GroupBase) << "block " << I;
        EXPECT_FALSE(X.GroupBase.empty()) << "block " << I;
        ASSERT_EQ(X.Streams.Count(), Y.Streams.Count());
        for (size_t St = 1; St < X.Streams.Count(); ++St)
        {
            EXPECT_EQ(X.Streams[St].Uniform, Y.Streams[St].Uniform) << "block " << I << " stream " << St;
            EXPECT_TRUE(X.Streams[St].Bytes == Y.Streams[St].Bytes) << "block " << I << " stream " << St;
        }
    }
    for (uint32_t K = 0; K < kUsers; ++K) EXPECT_EQ(std::memcmp(A.Channels->Root[K].Bytes, B.Channels->Root[K].Bytes, 16), 0);
    ExpectRecordsMatch(A);
}

// Stream 0 of a colour+normal scene: the version 1 fixture's records, and the same with user
// channels declared beside the built-ins.
TEST(ChannelScene, StreamZeroIsTheBuiltinRecords)
{
    const char* Suffix = sbr::kEntriesPerBlock == 64 ? "_tiny" : "";
    const std::string Path = std::string(SABRE_SOURCE_DIR) + "/tests/data/" + v1fixture::Stem(v1fixture::ColourNormal) + Suffix + ".svo";
    Owned Loaded, Fresh;
    ASSERT_EQ(SBR_LoadScene(Path.c_str(), nullptr, &Loaded.S), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(v1fixture::Build(v1fixture::ColourNormal, &Fresh.S), SBR_OK);
    // The fixture's description with every user channel added.
    static const sbr_sphere_params Shell{{29.5, 33.0, 31.25}, 7.5, 0.0, {0, 0, 0}};
    const std::vector<sbr_channel_desc> D = Descs();
    const std::vector<sbr_value_sampler> Sm = Samplers();
    sbr_scene_desc Desc{};
    Desc.MaxDepth = v1fixture::kDepth;
    Desc.ScaleExponent = 2;
    Desc.Origin = {1.5, -2.0, 0.25};
    Desc.Threads = 2;
    Desc.Shape = SBR_SphereShellSampler(&Shell);
    Desc.Colour = sbr_data_sampler{v1fixture::PositionColour, &Shell};
    Desc.Normal = SBR_SphereNormalSampler(&Shell);
    Desc.Channels = D.data();
    Desc.ChannelCount = kUsers;
    Desc.ChannelSamplers = Sm.data();
    Owned WithChannels;
    ASSERT_EQ(SBR_CreateScene(&Desc, &WithChannels.S), SBR_OK) << SBR_GetLastError();
    for (const sbr_svo* S : {Fresh.S, WithChannels.S})
    {
        ASSERT_EQ(S->Blocks.size(), Loaded.S->Blocks.size());
        for (size_t I = 0; I < S->Blocks.size(); ++I)
        {
            const sbr::Block& X = *S->Blocks[I];
            const sbr::Block& Y = *Loaded.S->Blocks[I];
            ASSERT_EQ(X.NextFreeSlot, Y.NextFreeSlot);
            EXPECT_EQ(std::memcmp(X.Entries, Y.Entries, X.NextFreeSlot * 4u), 0) << "block " << I;
            EXPECT_FALSE(X.Records().empty());
            EXPECT_TRUE(X.Records() == Y.Records()) << "block " << I;
            EXPECT_FALSE(X.Streams.Builtin.Uniform);
            sbr_block_data BD{};
            ASSERT_EQ(SBR_GetBlockData(S, uint32_t(I), &BD), SBR_OK);
            EXPECT_EQ(BD.AttrRecords, X.Records().data());
            EXPECT_EQ(BD.AttrBytes, X.Records().size());
        }
        EXPECT_EQ(S->RootAttr[0], Loaded.S->RootAttr[0]);
        EXPECT_EQ(S->RootAttr[1], Loaded.S->RootAttr[1]);
    }
    sbr_scene_stats A{}, B{};
    ASSERT_EQ(SBR_GetSceneStats(Fresh.S, &A), SBR_OK);
    ASSERT_EQ(SBR_GetSceneStats(WithChannels.S, &B), SBR_OK);
    EXPECT_EQ(A.UniformBlocks, 0u);
    EXPECT_EQ(A.DirectoryBytes, B.DirectoryBytes);
    EXPECT_GT(B.AttributeBytes, A.AttributeBytes);
}

TEST(ChannelScene, TableInfoAndStatistics)
{
    Owned S;
    ASSERT_EQ(BuildSampled(true, true, &S.S), SBR_OK) << SBR_GetLastError();
    sbr_scene_info Info{};
    ASSERT_EQ(SBR_GetSceneInfo(S.S, &Info), SBR_OK);
    EXPECT_EQ(Info.ChannelCount, kUsers + 1);
    sbr_channel_info CI{};
    ASSERT_EQ(SBR_GetChannelInfo(S.S, 0, &CI), SBR_OK);
    EXPECT_STREQ(CI.Name, "colour");
    EXPECT_EQ(CI.Builtin, 1u);
    EXPECT_EQ(CI.Type, SBR_CHANNEL_U8);
    EXPECT_EQ(CI.Components, 4u);
    EXPECT_EQ(CI.Default.U32[0], 0xFFFFFFFFu);
    sbr_scene_stats St{};
    ASSERT_EQ(SBR_GetSceneStats(S.S, &St), SBR_OK);
    uint64_t Uniform = 0, Bytes = 0;
    for (uint32_t K = 0; K < kUsers; ++K)
    {
        uint32_t Found = 99;
        ASSERT_EQ(SBR_FindChannel(S.S, kSpecs[K].Name, &Found), SBR_OK);
        EXPECT_EQ(Found, K + 1);
        ASSERT_EQ(SBR_GetChannelInfo(S.S, K + 1, &CI), SBR_OK);
        EXPECT_STREQ(CI.Name, kSpecs[K].Name);
        EXPECT_EQ(CI.Type, kSpecs[K].Type);
        EXPECT_EQ(CI.Components, kSpecs[K].Components);
        EXPECT_EQ(CI.Reduction, kSpecs[K].Reduce);
        EXPECT_EQ(CI.Builtin, 0u);
        EXPECT_EQ(CI.ValueBytes, TypeBytes(kSpecs[K].Type) * kSpecs[K].Components);
        const sbr_value Def = Default(K);
        EXPECT_EQ(std::memcmp(&CI.Default, &Def, sizeof Def), 0);
        if (kSpecs[K].Kind >= 2) { EXPECT_EQ(CI.UniformBlocks, St.Blocks) << kSpecs[K].Name; }
        if (kSpecs[K].Kind == 1) { EXPECT_EQ(CI.UniformBlocks, 0u); }
        Uniform += CI.UniformBlocks;
        Bytes += CI.Bytes;
    }
    EXPECT_EQ(St.UniformBlocks, Uniform);
    EXPECT_GT(Bytes, 0u);
    EXPECT_GT(St.DirectoryBytes, 0u);
    EXPECT_GT(St.AttributeBytes, Bytes + St.DirectoryBytes);
    uint32_t Found = 0;
    EXPECT_EQ(SBR_FindChannel(S.S, "nope", &Found), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_NE(std::string(SBR_GetLastError()).find("nope"), std::string::npos);
    EXPECT_EQ(SBR_GetChannelInfo(S.S, kUsers + 1, &CI), SBR_ERROR_OUT_OF_RANGE);
    std::vector<sbr_value> V(kUsers + 1);
    EXPECT_EQ(SBR_QueryVoxelValues(S.S, {0, 0, 0}, nullptr, V.data(), kUsers), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(SBR_QueryVoxelValues(S.S, {kN, 0, 0}, nullptr, V.data(), kUsers + 1), SBR_ERROR_OUT_OF_RANGE);
    EXPECT_EQ(SBR_QueryVoxelValues(S.S, {0, 0, 0}, nullptr, nullptr, 3), SBR_ERROR_NULL_POINTER);
    // A colour-only scene: one built-in channel, no records of user channels.
    Owned Plain;
    ASSERT_EQ(BuildSampled(true, false, &Plain.S), SBR_OK);
    ASSERT_EQ(SBR_GetSceneInfo(Plain.S, &Info), SBR_OK);
    EXPECT_EQ(Info.ChannelCount, 1u);
    EXPECT_EQ(SBR_FindChannel(Plain.S, "colour", &Found), SBR_OK);
    EXPECT_EQ(Found, 0u);
}

// Rays: the hit's record reads (SBR_ReadRecord) what the voxel query gives for the voxel hit, and
// the root's record what the reference reduces over the whole scene.
TEST(ChannelScene, RayRecordsReadTheHitCell)
{
    Owned S;
    ASSERT_EQ(BuildSampled(true, true, &S.S), SBR_OK) << SBR_GetLastError();
    uint32_t Hits = 0;
    for (int I = 0; I < 200; ++I)
    {
        sbr_ray Ray{};
        Ray.Origin = {-0.5, 0.1 + 0.8 * (I % 20) / 20.0, 0.1 + 0.8 * (I / 20) / 10.0};
        Ray.Dir = {1, 0.05, -0.02};
        sbr_ray_hit H{};
        ASSERT_EQ(SBR_CastRay(S.S, &Ray, &H), SBR_OK) << SBR_GetLastError();
        if (!H.Hit)
        {
            EXPECT_EQ(H.Record, 0u);
            continue;
        }
        ++Hits;
        ASSERT_NE(H.Record, 0u);
        std::vector<sbr_value> V(kUsers + 1);
        ASSERT_EQ(SBR_QueryVoxelValues(S.S, H.Voxel, nullptr, V.data(), uint32_t(V.size())), SBR_OK);
        for (uint32_t C = 0; C <= kUsers; ++C)
        {
            sbr_value Got{};
            ASSERT_EQ(SBR_ReadRecord(S.S, H.Record, C, &Got), SBR_OK) << SBR_GetLastError();
            EXPECT_EQ(std::memcmp(&Got, &V[C], sizeof Got), 0) << "channel " << C;
        }
        EXPECT_EQ(H.Colour, V[0].U32[0]);
    }
    EXPECT_GT(Hits, 50u);
    sbr_value Got{};
    const uint64_t RootRecord = sbr::PackRecord(sbr::kNoRecordBlock, 0);
    const sbr::Channel& M = S.S->Channels->Table.Entries[1];
    ASSERT_EQ(SBR_ReadRecord(S.S, RootRecord, 1, &Got), SBR_OK);
    const sbr_value Want = Ref().Value(sbr_box{{0, 0, 0}, kN}, 0, M);
    EXPECT_EQ(std::memcmp(&Got, &Want, sizeof Got), 0);
    EXPECT_EQ(SBR_ReadRecord(S.S, 0, 1, &Got), SBR_ERROR_OUT_OF_RANGE);
    EXPECT_EQ(SBR_ReadRecord(S.S, sbr::PackRecord(uint32_t(S.S->Blocks.size()), 0), 1, &Got), SBR_ERROR_OUT_OF_RANGE);
    EXPECT_EQ(SBR_ReadRecord(S.S, RootRecord, kUsers + 1, &Got), SBR_ERROR_OUT_OF_RANGE);
}

std::vector<uint8_t> Render(const sbr_svo* S, sbr_shading Shading, double Lod)
{
    sbr_view_data V{};
    V.Width = 80, V.Height = 60;
    V.Position = {-40, 70, -50};
    EXPECT_EQ(SBR_FrameView(&V, {0, 0, 0}, {1, 1, 1}, {0.6, -0.5, 0.7}, {0, 1, 0}, 0.9), SBR_OK);
    sbr_render_options O{};
    O.Shading = Shading;
    O.LodPixels = Lod;
    O.Threads = 2;
    std::vector<uint8_t> P(size_t(V.Width) * V.Height * 4);
    EXPECT_EQ(SBR_RenderImageCPU(S, &V, &O, P.data(), nullptr, nullptr), SBR_OK) << SBR_GetLastError();
    return P;
}

// CPU renders: the built-in shading reads no user channel but "material", whose default palette
// (every entry the grey of a scene without colours) replaces the colours in full and albedo
// shading; so a scene renders as the same scene without user channels, and without colours where
// the palette applies (tests/palette_test.cpp checks palettes that are not the default).
TEST(ChannelScene, RendersLikeTheSceneWithoutUserChannels)
{
    for (bool Colour : {false, true})
    {
        Owned A, B, Grey;
        ASSERT_EQ(BuildSampled(Colour, true, &A.S), SBR_OK);
        ASSERT_EQ(BuildSampled(Colour, false, &B.S), SBR_OK);
        ASSERT_EQ(BuildSampled(false, false, &Grey.S), SBR_OK);
        for (sbr_shading Sh : {SBR_SHADING_FULL, SBR_SHADING_ALBEDO, SBR_SHADING_NORMALS})
            for (double Lod : {0.0, 8.0})
            {
                const std::vector<uint8_t> X = Render(A.S, Sh, Lod);
                const std::vector<uint8_t> Y = Render(Sh == SBR_SHADING_NORMALS ? B.S : Grey.S, Sh, Lod);
                EXPECT_TRUE(X == Y) << "colour " << Colour << " shading " << Sh << " lod " << Lod;
                EXPECT_NE(std::count(X.begin(), X.end(), uint8_t(0)), std::ptrdiff_t(X.size()));
            }
    }
}

// The calls later steps of the design add refuse scenes with user channels, saying so.
TEST(ChannelScene, UnsupportedCallsRefuseClearly)
{
    Owned S;
    ASSERT_EQ(BuildSampled(true, true, &S.S), SBR_OK);
    auto Refused = [](sbr_result R, const char* Fn) {
        EXPECT_EQ(R, SBR_ERROR_UNSUPPORTED) << Fn;
        const std::string M = SBR_GetLastError();
        EXPECT_NE(M.find(Fn), std::string::npos) << M;
        EXPECT_NE(M.find("user channels are not supported yet"), std::string::npos) << M;
    };
    sbr_voxel_attr A{};
    Refused(SBR_InsertVoxel(S.S, {1, 1, 1}, &A), "SBR_InsertVoxel");
    Refused(SBR_DeleteVoxel(S.S, {32, 32, 32}), "SBR_DeleteVoxel");
    Refused(SBR_InsertVoxelAt(S.S, {0.5, 0.5, 0.5}, &A), "SBR_InsertVoxelAt");
    Refused(SBR_DeleteVoxelAt(S.S, {0.5, 0.5, 0.5}), "SBR_DeleteVoxelAt");
    sbr_brush Br{};
    Br.Shape = SBR_BRUSH_SPHERE;
    Br.Op = SBR_BRUSH_ADD;
    Br.Centre = {0.5, 0.5, 0.5};
    Br.Radius = 0.05;
    Refused(SBR_ApplyBrush(S.S, &Br, nullptr), "SBR_ApplyBrush");
    const sbr_ivec3 V{2, 2, 2};
    Refused(SBR_InsertVoxels(S.S, &V, 1, nullptr, nullptr, nullptr), "SBR_InsertVoxels");
    Refused(SBR_DeleteVoxels(S.S, &V, 1, nullptr, nullptr), "SBR_DeleteVoxels");
    Refused(SBR_PaintVoxels(S.S, &V, 1, nullptr, nullptr, nullptr), "SBR_PaintVoxels");
    Refused(SBR_CompactScene(S.S), "SBR_CompactScene");
    Refused(SBR_CompactSceneWithOptions(S.S, nullptr), "SBR_CompactSceneWithOptions");
    sbr_svo* Region = nullptr;
    Refused(SBR_CopyRegion(S.S, {0, 0, 0}, {8, 8, 8}, &Region), "SBR_CopyRegion");
    EXPECT_EQ(Region, nullptr);
    Owned Plain;
    ASSERT_EQ(BuildSampled(true, false, &Plain.S), SBR_OK);
    Refused(SBR_PasteRegion(Plain.S, S.S, {0, 0, 0}, SBR_PASTE_UNION, nullptr), "SBR_PasteRegion");
    Refused(SBR_PasteRegion(S.S, Plain.S, {0, 0, 0}, SBR_PASTE_UNION, nullptr), "SBR_PasteRegion");
    // GPU render data takes scenes with user channels (render_gl_test); render data of a scene
    // without them, where this machine has OpenGL, takes no update from a scene with them.
    sbr_render_data* Rd = nullptr;
    sbr_render_data_options RO{};
    RO.Context = SBR_GL_CONTEXT_HEADLESS;
    if (SBR_CreateRenderData(Plain.S, &RO, &Rd) == SBR_OK)
    {
        EXPECT_EQ(SBR_UpdateRenderData(Rd, S.S, nullptr, 0, nullptr), SBR_ERROR_INVALID_ARGUMENT);
        EXPECT_NE(std::string(SBR_GetLastError()).find("channels"), std::string::npos) << SBR_GetLastError();
        SBR_DestroyRenderData(Rd);
    }
    // Nothing changed: the scene still matches the reference, and a scene without user channels
    // still edits.
    ExpectRecordsMatch(*S.S);
    EXPECT_EQ(SBR_InsertVoxel(Plain.S, {1, 1, 1}, &A), SBR_OK) << SBR_GetLastError();
}

TEST(ChannelScene, BadDeclarationsAndValuesAreRefused)
{
    sbr_channel_desc Two[2] = {{"a", SBR_CHANNEL_U8, 1, SBR_REDUCE_MEAN, {}}, {"a", SBR_CHANNEL_U16, 1, SBR_REDUCE_MAX, {}}};
    sbr_scene_desc D{};
    D.MaxDepth = 4;
    D.Shape = sbr_shape_sampler{BallClass, nullptr, &kBall};
    D.Channels = Two;
    D.ChannelCount = 2;
    sbr_svo* S = nullptr;
    EXPECT_EQ(SBR_CreateScene(&D, &S), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_NE(std::string(SBR_GetLastError()).find("duplicate name"), std::string::npos) << SBR_GetLastError();
    EXPECT_EQ(S, nullptr);
    D.Channels = nullptr;
    EXPECT_EQ(SBR_CreateScene(&D, &S), SBR_ERROR_NULL_POINTER);
    std::vector<sbr_channel_desc> Many(33, sbr_channel_desc{"x", SBR_CHANNEL_U8, 1, SBR_REDUCE_MEAN, {}});
    std::vector<std::string> Names(33);
    for (size_t I = 0; I < Many.size(); ++I) Many[I].Name = (Names[I] = "c" + std::to_string(I)).c_str();
    D.Channels = Many.data();
    D.ChannelCount = 40;
    EXPECT_EQ(SBR_CreateScene(&D, &S), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_NE(std::string(SBR_GetLastError()).find("32"), std::string::npos) << SBR_GetLastError();
    // A sampler giving a NaN.
    sbr_channel_desc F{"f", SBR_CHANNEL_F32, 1, SBR_REDUCE_MEAN, {}};
    const sbr_value_sampler NaN{[](sbr_box B, const sbr_svo*, const void*, sbr_value* Out) {
                                    Out->F32[0] = B.Min.X == 31 ? std::nanf("") : 1.0f;
                                },
                                nullptr};
    D.MaxDepth = kDepth;
    D.Channels = &F;
    D.ChannelCount = 1;
    D.ChannelSamplers = &NaN;
    EXPECT_EQ(SBR_CreateScene(&D, &S), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_NE(std::string(SBR_GetLastError()).find("non-finite"), std::string::npos) << SBR_GetLastError();
    EXPECT_EQ(S, nullptr);
    // A voxel list with an infinity.
    const uint64_t Codes[2] = {1, 9};
    const float Values[2] = {1.0f, INFINITY};
    const void* Ptr = Values;
    sbr_voxel_list_desc L{};
    L.MaxDepth = 4;
    L.Codes = Codes;
    L.Count = 2;
    L.Channels = &F;
    L.ChannelCount = 1;
    L.ChannelValues = &Ptr;
    EXPECT_EQ(SBR_CreateSceneFromVoxels(&L, &S), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_NE(std::string(SBR_GetLastError()).find("entry 1"), std::string::npos) << SBR_GetLastError();
    EXPECT_EQ(S, nullptr);
    // An empty list: every channel keeps its default at the root.
    L.Count = 0;
    F.Default.F32[0] = 2.5f;
    ASSERT_EQ(SBR_CreateSceneFromVoxels(&L, &S), SBR_OK) << SBR_GetLastError();
    sbr_value Root{};
    EXPECT_EQ(SBR_ReadRecord(S, sbr::PackRecord(sbr::kNoRecordBlock, 0), 0, &Root), SBR_OK);
    EXPECT_EQ(Root.F32[0], 2.5f);
    EXPECT_EQ(SBR_ValidateScene(S), SBR_OK);
    SBR_DestroyScene(S);
}

} // namespace
