// Edits of scenes with user channels (docs/design/attributes.md, step 3) against the dense
// reference of every channel (edit_reference.h, ChannelGrid): random single inserts with subsets
// of the channels, paints of one channel, plain inserts, deletes and brushes, with the validator
// and every voxel and every interior record (each channel's reduction recomputed from the voxels)
// checked after each batch; uniform streams that expand on the first differing write and stay
// uniform on equal ones; allocation failures at every step of a channel edit, each rolled back
// exactly; batches with channel arrays and the query's; compaction; channels added and removed;
// copy and paste between channel sets; and the refusals of bad values.
#include "edit_reference.h"
#include "test_scenes.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

namespace {

using namespace edit_test;

constexpr uint32_t kDepth = 5;
constexpr int kN = 1 << kDepth;

struct Spec
{
    const char* Name;
    sbr_channel_type Type;
    uint32_t Components;
    sbr_reduction Reduce;
    bool Sampled;
};
const Spec kSpecs[] = {
    {"material", SBR_CHANNEL_U8, 1, SBR_REDUCE_MODE, true}, {"u8_mean", SBR_CHANNEL_U8, 3, SBR_REDUCE_MEAN, true},
    {"u16_min", SBR_CHANNEL_U16, 2, SBR_REDUCE_MIN, true},  {"u32_max", SBR_CHANNEL_U32, 1, SBR_REDUCE_MAX, true},
    {"u8_any", SBR_CHANNEL_U8, 1, SBR_REDUCE_ANY, true},    {"f16_mean", SBR_CHANNEL_F16, 2, SBR_REDUCE_MEAN, true},
    {"f32_min", SBR_CHANNEL_F32, 1, SBR_REDUCE_MIN, true},  {"f32_max", SBR_CHANNEL_F32, 3, SBR_REDUCE_MAX, true},
    {"u16_mode", SBR_CHANNEL_U16, 1, SBR_REDUCE_MODE, true}, {"f32_mean", SBR_CHANNEL_F32, 2, SBR_REDUCE_MEAN, true},
    {"u32_any", SBR_CHANNEL_U32, 2, SBR_REDUCE_ANY, true},  {"flag", SBR_CHANNEL_U8, 1, SBR_REDUCE_ANY, false},
};
constexpr uint32_t kUsers = sizeof(kSpecs) / sizeof(kSpecs[0]);

// A value of user channel K from the number H: few distinct values for mode and any (ties and
// overlaps), finite floats.
sbr_value ValueFor(sbr_channel_type Type, uint32_t Components, sbr_reduction Reduce, uint32_t K, uint32_t H)
{
    sbr_value V{};
    for (uint32_t C = 0; C < Components; ++C)
    {
        const uint32_t X = sbr_test::Hash(int(H), int(C), int(K));
        const uint32_t I = Reduce == SBR_REDUCE_MODE ? X % 3 : Reduce == SBR_REDUCE_ANY ? 1u << (X % 5) : X;
        switch (Type)
        {
        case SBR_CHANNEL_U8: V.U8[C] = uint8_t(I); break;
        case SBR_CHANNEL_U16: V.U16[C] = uint16_t(I); break;
        case SBR_CHANNEL_U32: V.U32[C] = I; break;
        case SBR_CHANNEL_F16: V.U16[C] = sbr::FloatToHalf(float(int32_t(X % 2001) - 1000) / 37.0f); break;
        case SBR_CHANNEL_F32: V.F32[C] = float(int32_t(X % 200001) - 100000) / 7.0f; break;
        }
    }
    return V;
}
sbr_value ValueOf(uint32_t K, uint32_t H) { return ValueFor(kSpecs[K].Type, kSpecs[K].Components, kSpecs[K].Reduce, K, H); }
// A value for channel Ch of a scene's table.
sbr_value ValueOf(const sbr::Channel& Ch, uint32_t H)
{
    return ValueFor(sbr_channel_type(Ch.Type), Ch.Components, sbr_reduction(Ch.Reduce), uint32_t(Ch.Name[0]) + Ch.Components, H);
}
sbr_value DefaultOf(uint32_t K)
{
    sbr_value V{};
    if (kSpecs[K].Type == SBR_CHANNEL_F32) V.F32[0] = -1.5f;
    else if (kSpecs[K].Type == SBR_CHANNEL_F16) V.U16[0] = sbr::FloatToHalf(0.25f);
    else V.U8[0] = 2;
    return V;
}

struct Ball
{
    double C[3], R;
};
const Ball kBall{{15.5, 16.25, 15.75}, 9.0};
sbr_shape_class BallClass(sbr_box B, const sbr_svo*, const void* U)
{
    const Ball& P = *static_cast<const Ball*>(U);
    double Near = 0, Far = 0;
    for (int A = 0; A < 3; ++A)
    {
        const double Lo = (&B.Min.X)[A], Hi = Lo + B.Size, C = P.C[A];
        const double DN = C < Lo ? Lo - C : C > Hi ? C - Hi : 0.0, DF = std::max(std::fabs(C - Lo), std::fabs(C - Hi));
        Near += DN * DN;
        Far += DF * DF;
    }
    return Near >= P.R * P.R ? SBR_SHAPE_EMPTY : Far <= P.R * P.R ? SBR_SHAPE_FULL : SBR_SHAPE_PARTIAL;
}
struct Tag
{
    uint32_t K;
};
const Tag kTags[kUsers] = {{0}, {1}, {2}, {3}, {4}, {5}, {6}, {7}, {8}, {9}, {10}, {11}};
void SampleFn(sbr_box B, const sbr_svo*, const void* U, sbr_value* Out)
{
    const uint32_t K = static_cast<const Tag*>(U)->K;
    *Out = ValueOf(K, sbr_test::Hash(B.Min.X, B.Min.Y, B.Min.Z, B.Size));
}
sbrv3 ColourFn(sbr_box B, const sbr_svo*, const void*) { return sbrv3{float(B.Min.X) / kN, float(B.Min.Y) / kN, 0.5f}; }

ScenePtr Build(bool Colour, sbr_allocator A = {})
{
    static std::vector<sbr_channel_desc> D;
    static std::vector<sbr_value_sampler> Sm;
    if (D.empty())
        for (uint32_t K = 0; K < kUsers; ++K)
        {
            D.push_back(sbr_channel_desc{kSpecs[K].Name, kSpecs[K].Type, kSpecs[K].Components, kSpecs[K].Reduce, DefaultOf(K)});
            Sm.push_back(kSpecs[K].Sampled ? sbr_value_sampler{SampleFn, &kTags[K]} : sbr_value_sampler{nullptr, nullptr});
        }
    sbr_scene_desc Desc{};
    Desc.MaxDepth = kDepth;
    Desc.Shape = sbr_shape_sampler{BallClass, nullptr, &kBall};
    if (Colour) Desc.Colour = sbr_data_sampler{ColourFn, nullptr};
    Desc.Channels = D.data();
    Desc.ChannelCount = kUsers;
    Desc.ChannelSamplers = Sm.data();
    Desc.Threads = 2;
    Desc.Allocator = A;
    sbr_svo* S = nullptr;
    EXPECT_EQ(SBR_CreateScene(&Desc, &S), SBR_OK) << SBR_GetLastError();
    return ScenePtr(S);
}

constexpr uint32_t kNone32() { return 0xFFFFFFFFu; }

uint64_t sbr_scene_stats_blocks(const sbr_svo* S)
{
    sbr_scene_stats St{};
    EXPECT_EQ(SBR_GetSceneStats(S, &St), SBR_OK);
    return St.Blocks;
}

uint64_t UniformBlocks(const sbr_svo* S, uint32_t Channel)
{
    sbr_channel_info I{};
    EXPECT_EQ(SBR_GetChannelInfo(S, Channel, &I), SBR_OK);
    return I.UniformBlocks;
}

// Random values for a random subset of the scene's channels (user ones, and colour where the
// scene has it), Count of them.
struct RandomValues
{
    std::mt19937& R;
    const ChannelGrid& G;
    bool Colour;
    std::vector<sbr_channel_value> V;
    void Subset(uint32_t Max)
    {
        V.clear();
        std::vector<uint32_t> Order;
        const uint32_t Builtins = G.Builtins;
        for (uint32_t C = 0; C < G.Count; ++C)
            if (C >= Builtins || (Colour && C == 0)) Order.push_back(C);
        std::shuffle(Order.begin(), Order.end(), R);
        const uint32_t K = uint32_t(R() % (std::min<size_t>(Max, Order.size()) + 1));
        for (uint32_t I = 0; I < K; ++I) V.push_back(One(Order[I]));
    }
    sbr_channel_value One(uint32_t C)
    {
        sbr_channel_value E{};
        E.Channel = C;
        if (C < G.Builtins) E.Value.U32[0] = uint32_t(R()) | 0xFFu << 24;
        else E.Value = ValueOf(G.Table[C], uint32_t(R() % 7)); // few values: merges and equal writes happen
        return E;
    }
};

void RandomEdits(bool Colour, uint32_t Seed, int Ops, int CheckEvery)
{
    ScenePtr S = Build(Colour);
    ASSERT_TRUE(S);
    ChannelGrid G;
    G.Load(S.get());
    ASSERT_EQ(G.Check(S.get()), "");
    std::mt19937 R(Seed);
    RandomValues RV{R, G, Colour, {}};
    for (int Op = 1; Op <= Ops; ++Op)
    {
        const int Kind = int(R() % 100);
        const int X = int(6 + R() % 20), Y = int(6 + R() % 20), Z = int(6 + R() % 20);
        if (Kind < 35)
        {
            RV.Subset(5);
            ASSERT_EQ(SBR_InsertVoxelValues(S.get(), sbr_ivec3{X, Y, Z}, RV.V.data(), uint32_t(RV.V.size())), SBR_OK) << SBR_GetLastError();
            G.Insert(X, Y, Z, RV.V.data(), uint32_t(RV.V.size()));
        }
        else if (Kind < 55)
        {
            RV.V.assign(1, RV.One(G.Builtins + uint32_t(R() % (G.Count - G.Builtins))));
            ASSERT_EQ(SBR_PaintVoxelValues(S.get(), sbr_ivec3{X, Y, Z}, RV.V.data(), 1), SBR_OK) << SBR_GetLastError();
            G.Paint(X, Y, Z, RV.V.data(), 1);
        }
        else if (Kind < 62)
        {
            sbr_voxel_attr A{};
            ASSERT_EQ(SBR_InsertVoxel(S.get(), sbr_ivec3{X, Y, Z}, &A), SBR_OK) << SBR_GetLastError();
            G.Insert(X, Y, Z, nullptr, 0);
        }
        else if (Kind < 72)
        {
            ASSERT_EQ(SBR_DeleteVoxel(S.get(), sbr_ivec3{X, Y, Z}), SBR_OK) << SBR_GetLastError();
            G.Delete(X, Y, Z);
        }
        else if (Kind < 80)
        {
            // A batch: insert with some channels given, paint one channel, or delete.
            const int K = int(1 + R() % 40), Mode = int(R() % 3);
            std::vector<sbr_ivec3> Vox(static_cast<size_t>(K));
            for (sbr_ivec3& V : Vox) V = sbr_ivec3{int(4 + R() % 24), int(4 + R() % 24), int(4 + R() % 24)};
            std::vector<std::vector<uint8_t>> Arrays(G.Count);
            std::vector<const void*> Ptrs(G.Count, nullptr);
            for (uint32_t C = G.Builtins; C < G.Count; ++C)
                if (Mode == 0 ? R() % 2 == 0 : C == G.Builtins + uint32_t(R() % (G.Count - G.Builtins)) && !Ptrs[C] && Arrays[C].empty())
                {
                    const uint32_t B = sbr::ValueBytes(G.Table[C]);
                    Arrays[C].resize(size_t(K) * B);
                    for (int I = 0; I < K; ++I)
                    {
                        const sbr_value V = ValueOf(G.Table[C], uint32_t(R() % 7));
                        std::memcpy(Arrays[C].data() + size_t(I) * B, &V, B);
                    }
                    Ptrs[C] = Arrays[C].data();
                }
            sbr_voxel_values Vals{};
            Vals.Channels = Ptrs.data();
            Vals.ChannelCount = G.Count;
            if (Mode == 0) ASSERT_EQ(SBR_InsertVoxels(S.get(), Vox.data(), Vox.size(), &Vals, nullptr, nullptr), SBR_OK) << SBR_GetLastError();
            else if (Mode == 1) ASSERT_EQ(SBR_PaintVoxels(S.get(), Vox.data(), Vox.size(), &Vals, nullptr, nullptr), SBR_OK) << SBR_GetLastError();
            else ASSERT_EQ(SBR_DeleteVoxels(S.get(), Vox.data(), Vox.size(), nullptr, nullptr), SBR_OK) << SBR_GetLastError();
            for (int I = 0; I < K; ++I)
            {
                std::vector<sbr_channel_value> E;
                for (uint32_t C = G.Builtins; C < G.Count; ++C)
                    if (Ptrs[C])
                    {
                        sbr_channel_value Cv{C, {}};
                        std::memcpy(&Cv.Value, Arrays[C].data() + size_t(I) * sbr::ValueBytes(G.Table[C]), sbr::ValueBytes(G.Table[C]));
                        E.push_back(Cv);
                    }
                const sbr_ivec3 V = Vox[size_t(I)];
                if (Mode == 0) G.Insert(V.X, V.Y, V.Z, E.data(), uint32_t(E.size()));
                else if (Mode == 1) G.Paint(V.X, V.Y, V.Z, E.data(), uint32_t(E.size()));
                else G.Delete(V.X, V.Y, V.Z);
            }
        }
        else
        {
            sbr_brush B{};
            B.Shape = R() % 2 ? SBR_BRUSH_SPHERE : SBR_BRUSH_BOX;
            B.Op = Kind < 88 ? SBR_BRUSH_ADD : Kind < 94 ? SBR_BRUSH_REMOVE : SBR_BRUSH_PAINT;
            B.Centre = sbr_dvec3{X + 0.25 * double(R() % 4), Y + 0.25 * double(R() % 4), Z + 0.5 * double(R() % 2)};
            B.Radius = 0.5 + double(R() % 5);
            B.HalfExtent = sbr_dvec3{B.Radius, 0.5 + double(R() % 4), 1.5};
            B.Colour = uint32_t(R()) | 0xFFu << 24;
            if (B.Op == SBR_BRUSH_PAINT && R() % 3 == 0) RV.V.clear(); // today's recolour
            else if (B.Op == SBR_BRUSH_PAINT) RV.V.assign(1, RV.One(G.Builtins + uint32_t(R() % (G.Count - G.Builtins))));
            else RV.Subset(4);
            B.Values = RV.V.data();
            B.ValueCount = uint32_t(RV.V.size());
            ASSERT_EQ(SBR_ApplyBrush(S.get(), &B, nullptr), SBR_OK) << SBR_GetLastError();
            G.Brush(B);
        }
        if (Op % 97 == 0)
        {
            ASSERT_EQ(SBR_CompactScene(S.get()), SBR_OK) << SBR_GetLastError();
        }
        if (Op % 61 == 0) // a channel added (uniform at its default) or one removed
        {
            if (R() % 2 && G.Count > G.Builtins + 1)
            {
                const uint32_t C = G.Builtins + uint32_t(R() % (G.Count - G.Builtins));
                ASSERT_EQ(SBR_RemoveChannel(S.get(), C), SBR_OK) << SBR_GetLastError();
                G.Remove(C);
            }
            else
            {
                static int Added = 0;
                const std::string Name = "added" + std::to_string(Added++);
                sbr_channel_desc D{Name.c_str(), R() % 2 ? SBR_CHANNEL_U16 : SBR_CHANNEL_F32, 1 + uint32_t(R() % 3),
                                   sbr_reduction(R() % 4), {}};
                if (D.Type == SBR_CHANNEL_F32 && D.Reduction == SBR_REDUCE_MODE) D.Reduction = SBR_REDUCE_MAX;
                D.Default.U32[0] = D.Type == SBR_CHANNEL_F32 ? 0x3F800000u : 9u;
                uint32_t C = 0;
                ASSERT_EQ(SBR_AddChannel(S.get(), &D, &C), SBR_OK) << SBR_GetLastError();
                ASSERT_EQ(C, G.Count);
                G.Add(S.get());
                ASSERT_EQ(UniformBlocks(S.get(), C), sbr_scene_stats_blocks(S.get()));
            }
        }
        if (Op % CheckEvery == 0 || Op == Ops)
        {
            ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << "op " << Op << ": " << SBR_GetLastError();
            ASSERT_EQ(G.Check(S.get()), "") << "op " << Op << " kind " << Kind;
        }
    }
}

TEST(ChannelEdit, RandomEditsWithColourMatchTheReference) { RandomEdits(true, 1, 400, 20); }
TEST(ChannelEdit, RandomEditsWithoutBuiltinsMatchTheReference) { RandomEdits(false, 2, 400, 20); }

TEST(ChannelEdit, UniformStreamsExpandOnADifferentValueAndStayOnAnEqualOne)
{
    ScenePtr S = Build(false);
    ASSERT_TRUE(S);
    ChannelGrid G;
    G.Load(S.get());
    const uint32_t Flag = kUsers - 1; // no sampler: every block uniform at the default
    sbr_scene_stats St{};
    ASSERT_EQ(SBR_GetSceneStats(S.get(), &St), SBR_OK);
    const uint64_t Blocks = St.Blocks;
    ASSERT_EQ(UniformBlocks(S.get(), Flag), Blocks);
    // Equal writes: inserts and paints with the default keep every block uniform.
    sbr_channel_value V{Flag, DefaultOf(kUsers - 1)};
    for (int I = 0; I < 10; ++I)
    {
        ASSERT_EQ(SBR_InsertVoxelValues(S.get(), sbr_ivec3{14 + I, 16, 3}, &V, 1), SBR_OK) << SBR_GetLastError();
        G.Insert(14 + I, 16, 3, &V, 1);
        ASSERT_EQ(SBR_PaintVoxelValues(S.get(), sbr_ivec3{15, 16, 16 + I}, &V, 1), SBR_OK) << SBR_GetLastError();
        G.Paint(15, 16, 16 + I, &V, 1);
    }
    // (blocks the edits made hold a value per record from the start: the old ones stay uniform)
    EXPECT_EQ(UniformBlocks(S.get(), Flag), Blocks);
    EXPECT_EQ(G.Check(S.get()), "");
    // The first different value expands the streams it lands in (the leaf's block and those of
    // the interior records above it whose value changes); the others stay uniform.
    const uint64_t Before = UniformBlocks(S.get(), Flag);
    V.Value.U8[0] = 16;
    ASSERT_EQ(SBR_PaintVoxelValues(S.get(), sbr_ivec3{15, 16, 16}, &V, 1), SBR_OK) << SBR_GetLastError();
    G.Paint(15, 16, 16, &V, 1);
    const uint64_t After = UniformBlocks(S.get(), Flag);
    EXPECT_LT(After, Before);
    if (Before > kDepth)
    {
        EXPECT_GT(After, 0u) << "blocks off the path stay uniform";
    }
    EXPECT_EQ(G.Check(S.get()), "");
    ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << SBR_GetLastError();
    // Painting it back leaves the expanded streams expanded (edits never collapse a stream).
    V.Value = DefaultOf(kUsers - 1);
    ASSERT_EQ(SBR_PaintVoxelValues(S.get(), sbr_ivec3{15, 16, 16}, &V, 1), SBR_OK) << SBR_GetLastError();
    G.Paint(15, 16, 16, &V, 1);
    EXPECT_EQ(UniformBlocks(S.get(), Flag), After);
    EXPECT_EQ(G.Check(S.get()), "");
}

// An allocation failure at every k-th allocation of a channel edit (each kind: insert, paint,
// brush) rolls the scene back exactly: the reference still matches, the validator passes.
TEST(ChannelEdit, AllocationFailuresRollBackExactly)
{
    for (int Colour = 0; Colour < 2; ++Colour)
    {
        FailingAllocator FA;
        sbr_allocator A{FailingAllocator::Alloc, FailingAllocator::Free, &FA};
        ScenePtr S = Build(Colour != 0, A);
        ASSERT_TRUE(S);
        ChannelGrid G;
        G.Load(S.get());
        std::mt19937 R(7 + Colour);
        RandomValues RV{R, G, Colour != 0, {}};
        int Total = 0; // failures injected (a step whose storage is there already allocates nothing)
        for (int Op = 0; Op < 12; ++Op)
        {
            const int X = int(8 + R() % 16), Y = int(8 + R() % 16), Z = int(8 + R() % 16);
            sbr_brush B{};
            B.Shape = SBR_BRUSH_SPHERE;
            B.Op = Op % 3 == 2 ? SBR_BRUSH_PAINT : SBR_BRUSH_ADD;
            B.Centre = sbr_dvec3{X + 0.5, Y + 0.5, Z + 0.5};
            B.Radius = 2.5;
            RV.Subset(4);
            if (RV.V.empty()) RV.V.push_back(RV.One(G.Builtins));
            B.Values = RV.V.data();
            B.ValueCount = uint32_t(RV.V.size());
            int Failures = 0;
            for (long K = 0;; ++K)
            {
                FA.Countdown = K;
                sbr_result Res;
                if (Op % 3 == 0) Res = SBR_InsertVoxelValues(S.get(), sbr_ivec3{X, Y, Z}, RV.V.data(), uint32_t(RV.V.size()));
                else Res = SBR_ApplyBrush(S.get(), &B, nullptr);
                FA.Countdown = -1;
                if (Res == SBR_OK) break;
                ASSERT_EQ(Res, SBR_ERROR_OUT_OF_MEMORY) << SBR_GetLastError();
                ++Failures;
                ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << "op " << Op << " failure " << K << ": " << SBR_GetLastError();
                ASSERT_EQ(G.Check(S.get()), "") << "op " << Op << " after a failure at allocation " << K;
            }
            Total += Failures;
            if (Op % 3 == 0) G.Insert(X, Y, Z, RV.V.data(), uint32_t(RV.V.size()));
            else G.Brush(B);
            ASSERT_EQ(G.Check(S.get()), "") << "op " << Op;
        }
        EXPECT_GT(Total, 12);
    }
}

TEST(ChannelEdit, BadValuesAreRefusedAndChangeNothing)
{
    ScenePtr S = Build(true);
    ASSERT_TRUE(S);
    ChannelGrid G;
    G.Load(S.get());
    const sbr_ivec3 V{16, 16, 16};
    sbr_channel_value E[2]{};
    E[0].Channel = 40;
    EXPECT_EQ(SBR_InsertVoxelValues(S.get(), V, E, 1), SBR_ERROR_OUT_OF_RANGE);
    EXPECT_NE(std::string(SBR_GetLastError()).find("Values[0]"), std::string::npos) << SBR_GetLastError();
    E[0].Channel = 3;
    E[1].Channel = 3;
    EXPECT_EQ(SBR_PaintVoxelValues(S.get(), V, E, 2), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_NE(std::string(SBR_GetLastError()).find("again"), std::string::npos) << SBR_GetLastError();
    E[0].Channel = 1 + 6; // f32_min
    E[0].Value.F32[0] = std::nanf("");
    EXPECT_EQ(SBR_InsertVoxelValues(S.get(), V, E, 1), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_NE(std::string(SBR_GetLastError()).find("f32_min"), std::string::npos) << SBR_GetLastError();
    E[0].Value.F32[0] = INFINITY;
    sbr_brush B{};
    B.Shape = SBR_BRUSH_SPHERE;
    B.Op = SBR_BRUSH_ADD;
    B.Centre = {16, 16, 16};
    B.Radius = 3;
    B.Values = E;
    B.ValueCount = 1;
    EXPECT_EQ(SBR_ApplyBrush(S.get(), &B, nullptr), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(SBR_InsertVoxelValues(S.get(), V, nullptr, 2), SBR_ERROR_NULL_POINTER);
    EXPECT_EQ(SBR_InsertVoxelValues(nullptr, V, E, 1), SBR_ERROR_NULL_POINTER);
    EXPECT_EQ(SBR_PaintVoxelValues(S.get(), sbr_ivec3{-1, 0, 0}, E, 0), SBR_ERROR_OUT_OF_RANGE);
    EXPECT_EQ(G.Check(S.get()), "");
}

} // namespace

namespace {

// Compaction keeps every channel (every voxel and record as the reference says) and stores a
// stream uniform again where all its records of a block are equal.
TEST(ChannelEdit, CompactionKeepsEveryChannelAndFindsUniformStreams)
{
    ScenePtr S = Build(false);
    ASSERT_TRUE(S);
    ChannelGrid G;
    G.Load(S.get());
    const uint32_t Flag = kUsers - 1;
    // Expand "flag" everywhere it is written, then write the default back: uniform again only
    // after a compaction.
    sbr_channel_value V{Flag, {}};
    V.Value.U8[0] = 16;
    for (int I = 0; I < 20; ++I)
    {
        ASSERT_EQ(SBR_PaintVoxelValues(S.get(), sbr_ivec3{8 + I % 16, 16, 8 + I / 2}, &V, 1), SBR_OK) << SBR_GetLastError();
        G.Paint(8 + I % 16, 16, 8 + I / 2, &V, 1);
    }
    const uint64_t Expanded = UniformBlocks(S.get(), Flag);
    V.Value = DefaultOf(Flag);
    for (int I = 0; I < 20; ++I)
    {
        ASSERT_EQ(SBR_PaintVoxelValues(S.get(), sbr_ivec3{8 + I % 16, 16, 8 + I / 2}, &V, 1), SBR_OK) << SBR_GetLastError();
        G.Paint(8 + I % 16, 16, 8 + I / 2, &V, 1);
    }
    EXPECT_EQ(UniformBlocks(S.get(), Flag), Expanded);
    ASSERT_EQ(G.Check(S.get()), "");
    ASSERT_EQ(SBR_CompactScene(S.get()), SBR_OK) << SBR_GetLastError();
    ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(G.Check(S.get()), "");
    EXPECT_EQ(UniformBlocks(S.get(), Flag), sbr_scene_stats_blocks(S.get()));
    EXPECT_LT(Expanded, sbr_scene_stats_blocks(S.get()));
    // And the compacted scene edits on.
    V.Value.U8[0] = 4;
    ASSERT_EQ(SBR_InsertVoxelValues(S.get(), sbr_ivec3{1, 1, 1}, &V, 1), SBR_OK) << SBR_GetLastError();
    G.Insert(1, 1, 1, &V, 1);
    EXPECT_EQ(G.Check(S.get()), "");
}

// SBR_QueryVoxels fills every channel array asked for, as SBR_QueryVoxelValues reads them; the
// batch calls refuse bad channel arrays and change nothing.
TEST(ChannelEdit, BatchQueryArraysAndBadChannelArrays)
{
    ScenePtr S = Build(true);
    ASSERT_TRUE(S);
    ChannelGrid G;
    G.Load(S.get());
    std::vector<sbr_ivec3> Vox;
    for (int I = 0; I < 500; ++I) Vox.push_back(sbr_ivec3{I % kN, (I * 7) % kN, (I * 13) % kN});
    std::vector<std::vector<uint8_t>> Out(G.Count);
    std::vector<void*> Ptrs(G.Count, nullptr);
    for (uint32_t C = G.Builtins; C < G.Count; C += 2)
    {
        Out[C].resize(Vox.size() * sbr::ValueBytes(G.Table[C]));
        Ptrs[C] = Out[C].data();
    }
    sbr_voxel_query_arrays Q{};
    Q.Channels = Ptrs.data();
    Q.ChannelCount = G.Count;
    ASSERT_EQ(SBR_QueryVoxels(S.get(), Vox.data(), Vox.size(), &Q, nullptr, nullptr), SBR_OK) << SBR_GetLastError();
    for (size_t I = 0; I < Vox.size(); ++I)
        for (uint32_t C = G.Builtins; C < G.Count; C += 2)
        {
            const uint32_t B = sbr::ValueBytes(G.Table[C]);
            ASSERT_EQ(std::memcmp(Out[C].data() + I * B, &G.Val[C][G.At(Vox[I].X, Vox[I].Y, Vox[I].Z)], B), 0) << "entry " << I << " channel " << C;
        }
    Q.ChannelCount = G.Count + 1;
    EXPECT_EQ(SBR_QueryVoxels(S.get(), Vox.data(), Vox.size(), &Q, nullptr, nullptr), SBR_ERROR_INVALID_ARGUMENT);
    // Bad arrays: a built-in, a NaN, too many channels.
    std::vector<float> F(Vox.size() * 4, 1.0f);
    std::vector<const void*> In(G.Count, nullptr);
    sbr_voxel_values Vals{};
    Vals.Channels = In.data();
    Vals.ChannelCount = G.Count;
    In[0] = F.data();
    EXPECT_EQ(SBR_InsertVoxels(S.get(), Vox.data(), Vox.size(), &Vals, nullptr, nullptr), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_NE(std::string(SBR_GetLastError()).find("Colours"), std::string::npos) << SBR_GetLastError();
    In[0] = nullptr;
    const uint32_t F32Min = G.Builtins + 6;
    F[17] = std::nanf("");
    In[F32Min] = F.data();
    EXPECT_EQ(SBR_PaintVoxels(S.get(), Vox.data(), Vox.size(), &Vals, nullptr, nullptr), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_NE(std::string(SBR_GetLastError()).find("entry 17"), std::string::npos) << SBR_GetLastError();
    Vals.ChannelCount = G.Count + 1;
    EXPECT_EQ(SBR_InsertVoxels(S.get(), Vox.data(), Vox.size(), &Vals, nullptr, nullptr), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(G.Check(S.get()), "");
}

// A channel added to a scene without records (a geometry-only one, edited first) and to one with
// colour: uniform at its default in every block, written, removed again.
TEST(ChannelEdit, AddAndRemoveChannels)
{
    for (int Colour = 0; Colour < 2; ++Colour)
    {
        ScenePtr S = Empty(kDepth, Colour != 0, false);
        for (int I = 0; I < 300; ++I) ASSERT_EQ(SBR_InsertVoxel(S.get(), sbr_ivec3{I % 17, I / 17, (I * 5) % 23}, nullptr), SBR_OK);
        ASSERT_EQ(SBR_DeleteVoxel(S.get(), sbr_ivec3{3, 0, 15}), SBR_OK);
        sbr_channel_desc D{"heat", SBR_CHANNEL_F32, 2, SBR_REDUCE_MAX, {}};
        D.Default.F32[0] = 2.5f;
        uint32_t C = 99;
        ASSERT_EQ(SBR_AddChannel(S.get(), &D, &C), SBR_OK) << SBR_GetLastError();
        EXPECT_EQ(C, uint32_t(Colour));
        EXPECT_EQ(SBR_AddChannel(S.get(), &D, &C), SBR_ERROR_INVALID_ARGUMENT); // a duplicate name
        ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << SBR_GetLastError();
        EXPECT_EQ(UniformBlocks(S.get(), uint32_t(Colour)), sbr_scene_stats_blocks(S.get()));
        ChannelGrid G;
        G.Load(S.get());
        EXPECT_EQ(G.Val[Colour][G.At(0, 0, 0)].F32[0], 2.5f);
        EXPECT_EQ(G.Check(S.get()), "");
        sbr_channel_desc M{"material", SBR_CHANNEL_U8, 1, SBR_REDUCE_MODE, {}};
        ASSERT_EQ(SBR_AddChannel(S.get(), &M, &C), SBR_OK) << SBR_GetLastError();
        G.Add(S.get());
        std::mt19937 R(3);
        RandomValues RV{R, G, Colour != 0, {}};
        for (int I = 0; I < 60; ++I)
        {
            const int X = int(R() % 20), Y = int(R() % 20), Z = int(R() % 20);
            RV.Subset(3);
            ASSERT_EQ(SBR_InsertVoxelValues(S.get(), sbr_ivec3{X, Y, Z}, RV.V.data(), uint32_t(RV.V.size())), SBR_OK) << SBR_GetLastError();
            G.Insert(X, Y, Z, RV.V.data(), uint32_t(RV.V.size()));
        }
        ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << SBR_GetLastError();
        ASSERT_EQ(G.Check(S.get()), "");
        EXPECT_EQ(SBR_RemoveChannel(S.get(), G.Count), SBR_ERROR_OUT_OF_RANGE);
        if (Colour)
        {
            EXPECT_EQ(SBR_RemoveChannel(S.get(), 0), SBR_ERROR_INVALID_ARGUMENT);
        }
        ASSERT_EQ(SBR_RemoveChannel(S.get(), G.Builtins), SBR_OK) << SBR_GetLastError();
        G.Remove(G.Builtins);
        uint32_t Found = 0;
        EXPECT_EQ(SBR_FindChannel(S.get(), "material", &Found), SBR_OK);
        EXPECT_EQ(Found, G.Builtins);
        ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << SBR_GetLastError();
        ASSERT_EQ(G.Check(S.get()), "");
        ASSERT_EQ(SBR_RemoveChannel(S.get(), G.Builtins), SBR_OK) << SBR_GetLastError();
        G.Remove(G.Builtins);
        for (int I = 0; I < 30; ++I)
        {
            ASSERT_EQ(SBR_InsertVoxel(S.get(), sbr_ivec3{I, 31, 2}, nullptr), SBR_OK) << SBR_GetLastError();
            G.Insert(I, 31, 2, nullptr, 0);
            ASSERT_EQ(SBR_DeleteVoxel(S.get(), sbr_ivec3{I % 17, 0, 0}), SBR_OK) << SBR_GetLastError();
            G.Delete(I % 17, 0, 0);
        }
        ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << SBR_GetLastError();
        ASSERT_EQ(G.Check(S.get()), "");
    }
}

} // namespace

namespace {

// Copy then paste: the copy holds the box in every channel (its table is the source's), a
// replace-paste into a scene of the same channels reproduces it, and one into a scene of another
// channel set matches channels by name (the destination's defaults where the source lacks one,
// the source's others dropped); same-named channels of another type are refused.
TEST(ChannelEdit, CopyThenPasteReproducesTheBoxInEveryChannel)
{
    for (int Colour = 0; Colour < 2; ++Colour)
    {
        ScenePtr S = Build(Colour != 0);
        ASSERT_TRUE(S);
        ChannelGrid G;
        G.Load(S.get());
        std::mt19937 R(11 + Colour);
        RandomValues RV{R, G, Colour != 0, {}};
        for (int I = 0; I < 80; ++I)
        {
            const int X = int(R() % kN), Y = int(R() % kN), Z = int(R() % kN);
            RV.Subset(4);
            ASSERT_EQ(SBR_InsertVoxelValues(S.get(), sbr_ivec3{X, Y, Z}, RV.V.data(), uint32_t(RV.V.size())), SBR_OK) << SBR_GetLastError();
            G.Insert(X, Y, Z, RV.V.data(), uint32_t(RV.V.size()));
        }
        const sbr_ivec3 Lo{5, 9, 3}, Hi{22, 26, 29};
        sbr_svo* Copy = nullptr;
        ASSERT_EQ(SBR_CopyRegion(S.get(), Lo, Hi, &Copy), SBR_OK) << SBR_GetLastError();
        ScenePtr C(Copy);
        ASSERT_EQ(SBR_ValidateScene(C.get()), SBR_OK) << SBR_GetLastError();
        // The copy: the box at its origin, every channel.
        ChannelGrid GC;
        GC.Load(C.get());
        ASSERT_EQ(GC.Count, G.Count);
        for (int Z = 0; Z < GC.N; ++Z)
            for (int Y = 0; Y < GC.N; ++Y)
                for (int X = 0; X < GC.N; ++X)
                {
                    const bool In = X <= Hi.X - Lo.X && Y <= Hi.Y - Lo.Y && Z <= Hi.Z - Lo.Z;
                    const size_t K = GC.At(X, Y, Z), KS = In ? G.At(X + Lo.X, Y + Lo.Y, Z + Lo.Z) : 0;
                    ASSERT_EQ(GC.Occ[K], In ? G.Occ[KS] : 0) << X << "," << Y << "," << Z;
                    if (!GC.Occ[K]) continue;
                    for (uint32_t Ch = GC.Builtins; Ch < GC.Count; ++Ch)
                        ASSERT_EQ(std::memcmp(&GC.Val[Ch][K], &G.Val[Ch][KS], sizeof(sbr_value)), 0) << "channel " << Ch;
                }
        ASSERT_EQ(GC.Check(C.get()), "");
        // Pasted back elsewhere into a scene of the same channels (replace): the box there.
        ScenePtr D = Build(Colour != 0);
        ChannelGrid GD;
        GD.Load(D.get());
        const sbr_ivec3 At{2, 1, 0};
        ASSERT_EQ(SBR_PasteRegion(D.get(), C.get(), At, SBR_PASTE_REPLACE, nullptr), SBR_OK) << SBR_GetLastError();
        for (int Z = 0; Z <= Hi.Z - Lo.Z; ++Z)
            for (int Y = 0; Y <= Hi.Y - Lo.Y; ++Y)
                for (int X = 0; X <= Hi.X - Lo.X; ++X)
                {
                    const size_t K = GD.At(X + At.X, Y + At.Y, Z + At.Z), KS = G.At(X + Lo.X, Y + Lo.Y, Z + Lo.Z);
                    GD.Occ[K] = G.Occ[KS];
                    GD.Col[K] = G.Col[KS];
                    for (uint32_t Ch = GD.Builtins; Ch < GD.Count; ++Ch) GD.Val[Ch][K] = G.Val[Ch][KS];
                }
        ASSERT_EQ(SBR_ValidateScene(D.get()), SBR_OK) << SBR_GetLastError();
        ASSERT_EQ(GD.Check(D.get()), "");
        // Another channel set: "material" and "f32_max" of the source, and "extra" it lacks.
        ScenePtr E = Empty(kDepth, Colour != 0, false);
        sbr_channel_desc Ds[3] = {{"extra", SBR_CHANNEL_U16, 2, SBR_REDUCE_MIN, {}},
                                  {"material", SBR_CHANNEL_U8, 1, SBR_REDUCE_MODE, {}},
                                  {"f32_max", SBR_CHANNEL_F32, 3, SBR_REDUCE_MAX, {}}};
        Ds[0].Default.U16[0] = 77;
        for (const sbr_channel_desc& Dd : Ds) ASSERT_EQ(SBR_AddChannel(E.get(), &Dd, nullptr), SBR_OK) << SBR_GetLastError();
        ChannelGrid GE;
        GE.Load(E.get());
        ASSERT_EQ(SBR_PasteRegion(E.get(), C.get(), sbr_ivec3{0, 0, 0}, SBR_PASTE_UNION, nullptr), SBR_OK) << SBR_GetLastError();
        const uint32_t SrcOf[3] = {kNone32(), G.Builtins + 0, G.Builtins + 7};
        for (int Z = 0; Z <= Hi.Z - Lo.Z; ++Z)
            for (int Y = 0; Y <= Hi.Y - Lo.Y; ++Y)
                for (int X = 0; X <= Hi.X - Lo.X; ++X)
                {
                    const size_t K = GE.At(X, Y, Z), KS = G.At(X + Lo.X, Y + Lo.Y, Z + Lo.Z);
                    if (!G.Occ[KS]) continue;
                    GE.Occ[K] = 1;
                    GE.Col[K] = G.Col[KS];
                    for (uint32_t Ch = 0; Ch < 3; ++Ch)
                        GE.Val[GE.Builtins + Ch][K] = SrcOf[Ch] == kNone32() ? GE.Default(GE.Builtins + Ch) : G.Val[SrcOf[Ch]][KS];
                }
        ASSERT_EQ(SBR_ValidateScene(E.get()), SBR_OK) << SBR_GetLastError();
        ASSERT_EQ(GE.Check(E.get()), "");
        // Same name, another type: refused, nothing changed.
        ScenePtr F = Empty(kDepth, false, false);
        sbr_channel_desc Bad{"u8_mean", SBR_CHANNEL_U16, 3, SBR_REDUCE_MEAN, {}};
        ASSERT_EQ(SBR_AddChannel(F.get(), &Bad, nullptr), SBR_OK);
        EXPECT_EQ(SBR_PasteRegion(F.get(), C.get(), sbr_ivec3{0, 0, 0}, SBR_PASTE_UNION, nullptr), SBR_ERROR_INVALID_ARGUMENT);
        EXPECT_NE(std::string(SBR_GetLastError()).find("u8_mean"), std::string::npos) << SBR_GetLastError();
    }
}

} // namespace
