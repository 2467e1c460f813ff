// Batch edit tests (SBR_InsertVoxels, SBR_DeleteVoxels, SBR_PaintVoxels, SBR_QueryVoxels): random
// batches with duplicates against a dense grid updated from sabre.h's batch rules (edit_test's
// Grid, plus the batch's own normal rule: derived from the final occupancy) and against the same
// single-voxel calls; bad entries; allocation failure at every k-th allocation; the change list
// replayed onto a mirror of the blocks; queries against SBR_QueryVoxel.
#include "edit_reference.h"

#include <algorithm>
#include <cstring>
#include <functional>
#include <map>
#include <string>
#include <thread>
#include <vector>

using namespace edit_test;

namespace {

struct Batch
{
    std::vector<sbr_ivec3> V;
    std::vector<uint32_t> C;
    std::vector<sbrv3> N;
};

// Count random voxels in [Lo, Lo + Span)^3, with duplicates (every fourth entry repeats an
// earlier voxel); colours and normals per entry (a quarter of the normals zero: derived).
Batch RandomBatch(uint64_t& R, size_t Count, int Lo, int Span)
{
    Batch B;
    for (size_t I = 0; I < Count; ++I)
    {
        if (I >= 4 && Xorshift(R) % 4 == 0)
            B.V.push_back(B.V[Xorshift(R) % B.V.size()]);
        else
            B.V.push_back(sbr_ivec3{Lo + int(Xorshift(R) % Span), Lo + int(Xorshift(R) % Span), Lo + int(Xorshift(R) % Span)});
        B.C.push_back(Xorshift(R) % 5 == 0 ? 0u : uint32_t(Xorshift(R)) | 0xFF000000u);
        const int K = int(Xorshift(R) % 4);
        B.N.push_back(K == 0 ? sbrv3{0, 0, 0} : K == 1 ? sbrv3{1, 0, 0} : K == 2 ? sbrv3{0, -1, 0} : sbrv3{0.6f, 0, 0.8f});
    }
    return B;
}

// The last entry per voxel, in array order of those last entries.
std::vector<size_t> LastEntries(const Batch& B, const Grid& G)
{
    std::map<size_t, size_t> Last;
    for (size_t I = 0; I < B.V.size(); ++I) Last[G.At(B.V[I].X, B.V[I].Y, B.V[I].Z)] = I;
    std::vector<size_t> Out;
    for (const auto& KV : Last) Out.push_back(KV.second);
    return Out;
}

// sabre.h's batch rules on the grid. Returns the expected VoxelsChanged.
uint64_t RefInsert(Grid& G, const Batch& B, bool Colours, bool Normals)
{
    uint64_t Changed = 0;
    std::vector<size_t> Derive;
    for (size_t I : LastEntries(B, G))
    {
        const sbr_ivec3 V = B.V[I];
        if (!G.Get(V.X, V.Y, V.Z)) ++Changed;
        const uint32_t Col = Colours && B.C[I] ? B.C[I] : 0xFFFFFFFFu;
        const sbrv3 N = Normals ? B.N[I] : sbrv3{0, 0, 0};
        G.Set(V.X, V.Y, V.Z, Col, N.X != 0 || N.Y != 0 || N.Z != 0 ? SBR_PackNormal(N) : 0u);
        if (N.X == 0 && N.Y == 0 && N.Z == 0) Derive.push_back(I);
    }
    if (G.Normal) // from the final occupancy
        for (size_t I : Derive)
        {
            const sbr_ivec3 V = B.V[I];
            uint32_t P;
            if (!G.Derive(V.X, V.Y, V.Z, P)) P = SBR_PackNormal(sbrv3{0, 1, 0});
            G.Nrm[G.At(V.X, V.Y, V.Z)] = P;
        }
    return Changed;
}

uint64_t RefDelete(Grid& G, const Batch& B)
{
    std::vector<sbr_ivec3> Gone;
    for (size_t I : LastEntries(B, G))
    {
        const sbr_ivec3 V = B.V[I];
        if (!G.Get(V.X, V.Y, V.Z)) continue;
        G.Clear(V.X, V.Y, V.Z);
        Gone.push_back(V);
    }
    static const int D[6][3] = {{-1, 0, 0}, {1, 0, 0}, {0, -1, 0}, {0, 1, 0}, {0, 0, -1}, {0, 0, 1}};
    if (G.Normal) // the exposed face neighbours, from the final occupancy
        for (const sbr_ivec3& V : Gone)
            for (const auto& d : D)
            {
                const int X = V.X + d[0], Y = V.Y + d[1], Z = V.Z + d[2];
                uint32_t P;
                if (G.Get(X, Y, Z) && G.Derive(X, Y, Z, P)) G.Nrm[G.At(X, Y, Z)] = P;
            }
    return Gone.size();
}

uint64_t RefPaint(Grid& G, const Batch& B, bool Colours, bool Normals)
{
    if ((!Colours || !G.Colour) && (!Normals || !G.Normal)) return 0;
    uint64_t Changed = 0;
    for (size_t I : LastEntries(B, G))
    {
        const sbr_ivec3 V = B.V[I];
        if (!G.Get(V.X, V.Y, V.Z)) continue;
        ++Changed;
        const size_t A = G.At(V.X, V.Y, V.Z);
        if (Colours && G.Colour) G.C[A] = B.C[I] ? B.C[I] : 0xFFFFFFFFu;
        const sbrv3 N = B.N[I];
        if (Normals && G.Normal && (N.X != 0 || N.Y != 0 || N.Z != 0)) G.Nrm[A] = SBR_PackNormal(N);
    }
    return Changed;
}

sbr_voxel_values ValuesOf(const Batch& B, bool Colours, bool Normals)
{
    sbr_voxel_values V{};
    V.Colours = Colours ? B.C.data() : nullptr;
    V.Normals = Normals ? B.N.data() : nullptr;
    return V;
}

void ExpectValid(const sbr_svo* S, const std::string& What)
{
    ASSERT_EQ(SBR_ValidateScene(S), SBR_OK) << What << ": " << SBR_GetLastError();
    ASSERT_EQ(CheckSummaries(S), "") << What;
}

// Random batches of every kind on a scene with the given attributes, against the grid.
void RandomRun(uint32_t D, bool Colour, bool Normal, int Rounds, uint64_t Seed)
{
    ScenePtr S = Empty(D, Colour, Normal);
    ASSERT_TRUE(S);
    const int N = 1 << D;
    Grid G(N, Colour, Normal);
    uint64_t R = Seed;
    // A solid start, so that batches split and merge coarse leaves.
    sbr_brush Box{};
    Box.Shape = SBR_BRUSH_BOX;
    Box.Op = SBR_BRUSH_ADD;
    Box.Centre = sbr_dvec3{N / 2.0, N / 2.0, N / 2.0};
    Box.HalfExtent = sbr_dvec3{N / 4.0, N / 4.0, N / 4.0};
    Box.Colour = 0xFF00FF00u;
    Box.Normal = sbrv3{0, 1, 0};
    ASSERT_EQ(SBR_ApplyBrush(S.get(), &Box, nullptr), SBR_OK);
    G.Brush(Box);
    for (int Round = 0; Round < Rounds; ++Round)
    {
        const size_t Count = 1 + Xorshift(R) % 600;
        const int Span = Round % 3 == 0 ? N : N / 2 + 2;
        const Batch B = RandomBatch(R, Count, Round % 3 == 0 ? 0 : N / 4 - 1, Span);
        const bool WithC = Xorshift(R) % 2, WithN = Xorshift(R) % 2;
        const sbr_voxel_values Vals = ValuesOf(B, WithC, WithN);
        sbr_batch_result Res{};
        uint64_t Expect = 0;
        const int Kind = Round % 4; // insert, delete, paint, insert
        const std::string What = "round " + std::to_string(Round) + " kind " + std::to_string(Kind) + " colours " +
                                 std::to_string(WithC) + " normals " + std::to_string(WithN);
        if (Kind == 1)
        {
            ASSERT_EQ(SBR_DeleteVoxels(S.get(), B.V.data(), B.V.size(), nullptr, &Res), SBR_OK) << SBR_GetLastError();
            Expect = RefDelete(G, B);
        }
        else if (Kind == 2)
        {
            ASSERT_EQ(SBR_PaintVoxels(S.get(), B.V.data(), B.V.size(), &Vals, nullptr, &Res), SBR_OK) << SBR_GetLastError();
            Expect = RefPaint(G, B, WithC, WithN);
        }
        else
        {
            ASSERT_EQ(SBR_InsertVoxels(S.get(), B.V.data(), B.V.size(), Kind == 3 ? nullptr : &Vals, nullptr, &Res), SBR_OK)
                << SBR_GetLastError();
            Expect = Kind == 3 ? RefInsert(G, B, false, false) : RefInsert(G, B, WithC, WithN);
        }
        EXPECT_EQ(Res.VoxelsChanged, Expect) << What;
        EXPECT_EQ(Res.EntriesSkipped, 0u) << What;
        ExpectValid(S.get(), What);
        ASSERT_EQ(Diff(Expand(S.get()), G), "") << What;
    }
}

TEST(Batch, RandomGeometry) { RandomRun(6, false, false, 40, 5); }
TEST(Batch, RandomColours) { RandomRun(6, true, false, 40, 6); }
TEST(Batch, RandomAttributes) { RandomRun(6, true, true, 40, 7); }
TEST(Batch, RandomDeepScene) { RandomRun(7, true, true, 12, 8); }

// Where the batch rules and the single calls agree (no derived normals), the batch leaves what
// the same single-voxel calls in array order leave, structure statistics included.
TEST(Batch, EqualsTheSingleCalls)
{
    for (int Attrs = 0; Attrs < 3; ++Attrs)
    {
        const bool Colour = Attrs >= 1, Normal = Attrs == 2;
        ScenePtr A = Empty(6, Colour, Normal), B = Empty(6, Colour, Normal);
        if (Normal)
            for (sbr_svo* S : {A.get(), B.get()})
            {
                sbr_edit_options O{};
                O.KeepNeighbourNormals = 1; // a delete leaves the neighbours' normals alone
                ASSERT_EQ(SBR_SetEditOptions(S, &O), SBR_OK);
            }
        uint64_t R = 31 + Attrs;
        for (int Round = 0; Round < 16; ++Round)
        {
            Batch Bt = RandomBatch(R, 1 + Xorshift(R) % 2000, Round % 2 ? 8 : 0, Round % 2 ? 24 : 64);
            for (sbrv3& Nm : Bt.N)
                if (Nm.X == 0 && Nm.Y == 0 && Nm.Z == 0) Nm = sbrv3{0, 0, 1};
            const bool Insert = Round % 3 != 2;
            sbr_batch_result Res{};
            const sbr_voxel_values Vals = ValuesOf(Bt, true, true);
            if (Insert)
                ASSERT_EQ(SBR_InsertVoxels(A.get(), Bt.V.data(), Bt.V.size(), &Vals, nullptr, &Res), SBR_OK) << SBR_GetLastError();
            else
                ASSERT_EQ(SBR_DeleteVoxels(A.get(), Bt.V.data(), Bt.V.size(), nullptr, &Res), SBR_OK) << SBR_GetLastError();
            uint64_t Before = 0, After = 0;
            sbr_scene_stats St{};
            ASSERT_EQ(SBR_GetSceneStats(B.get(), &St), SBR_OK);
            Before = St.Voxels;
            for (size_t I = 0; I < Bt.V.size(); ++I)
            {
                sbr_voxel_attr VA{Bt.C[I], Bt.N[I]};
                if (Insert) ASSERT_EQ(SBR_InsertVoxel(B.get(), Bt.V[I], &VA), SBR_OK);
                else ASSERT_EQ(SBR_DeleteVoxel(B.get(), Bt.V[I]), SBR_OK);
            }
            ASSERT_EQ(SBR_GetSceneStats(B.get(), &St), SBR_OK);
            After = St.Voxels;
            EXPECT_EQ(Res.VoxelsChanged, Insert ? After - Before : Before - After) << "round " << Round;
            ExpectValid(A.get(), "batch");
            ASSERT_EQ(Diff(Expand(A.get()), Expand(B.get())), "") << "round " << Round << " attrs " << Attrs;
            sbr_scene_stats SA{}, SB{};
            ASSERT_EQ(SBR_GetSceneStats(A.get(), &SA), SBR_OK);
            ASSERT_EQ(SBR_GetSceneStats(B.get(), &SB), SBR_OK);
            EXPECT_EQ(SA.Leaves, SB.Leaves) << "round " << Round << ": coarse leaves merge as after the single calls";
        }
    }
}

// Eight voxels of one octant in one batch, equal attributes: they merge into a coarse leaf, as
// the eighth single insert merges them; deleting one splits it again.
TEST(Batch, MergesAndSplitsCoarseLeaves)
{
    for (int Attrs = 0; Attrs < 2; ++Attrs)
    {
        ScenePtr S = Empty(4, Attrs, false);
        std::vector<sbr_ivec3> V;
        for (int I = 0; I < 8; ++I) V.push_back(sbr_ivec3{2 + (I & 1), 4 + (I >> 1 & 1), 6 + (I >> 2)});
        sbr_batch_result Res{};
        ASSERT_EQ(SBR_InsertVoxels(S.get(), V.data(), V.size(), nullptr, nullptr, &Res), SBR_OK);
        EXPECT_EQ(Res.VoxelsChanged, 8u);
        sbr_voxel_info Info{};
        ASSERT_EQ(SBR_QueryVoxel(S.get(), V[3], &Info), SBR_OK);
        EXPECT_EQ(Info.Depth, 3u) << "the eight voxels are one coarse leaf";
        ASSERT_EQ(SBR_DeleteVoxels(S.get(), &V[5], 1, nullptr, &Res), SBR_OK);
        EXPECT_EQ(Res.VoxelsChanged, 1u);
        ASSERT_EQ(SBR_QueryVoxel(S.get(), V[3], &Info), SBR_OK);
        EXPECT_EQ(Info.Depth, 4u);
        ExpectValid(S.get(), "split");
    }
}

TEST(Batch, BadEntries)
{
    ScenePtr S = Empty(5, true, true);
    uint64_t R = 3;
    Batch B = RandomBatch(R, 50, 0, 32);
    ASSERT_EQ(SBR_InsertVoxels(S.get(), B.V.data(), B.V.size(), nullptr, nullptr, nullptr), SBR_OK);
    const Grid Before = Expand(S.get());
    std::vector<sbr_block_change> Ch(1 << 12);
    sbr_change_info Ci{};
    ASSERT_EQ(SBR_TakeChanges(S.get(), Ch.data(), Ch.size(), &Ci), SBR_OK);
    Batch Bad = RandomBatch(R, 40, 0, 32);
    Bad.V[17] = sbr_ivec3{32, 0, 0};
    Bad.V[23] = sbr_ivec3{-1, 3, 3};
    Bad.V[30] = sbr_ivec3{0, 0, INT32_MIN};
    const sbr_voxel_values Vals = ValuesOf(Bad, true, true);
    sbr_batch_result Res{};
    auto Unchanged = [&](const char* What) {
        ASSERT_EQ(Diff(Expand(S.get()), Before), "") << What;
        ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << SBR_GetLastError();
        sbr_change_info C{};
        ASSERT_EQ(SBR_TakeChanges(S.get(), Ch.data(), Ch.size(), &C), SBR_OK);
        EXPECT_EQ(C.ChangedBlocks, 0u) << What;
    };
    for (int Op = 0; Op < 3; ++Op)
    {
        sbr_result Rc = Op == 0   ? SBR_InsertVoxels(S.get(), Bad.V.data(), Bad.V.size(), &Vals, nullptr, &Res)
                        : Op == 1 ? SBR_DeleteVoxels(S.get(), Bad.V.data(), Bad.V.size(), nullptr, &Res)
                                  : SBR_PaintVoxels(S.get(), Bad.V.data(), Bad.V.size(), &Vals, nullptr, &Res);
        EXPECT_EQ(Rc, SBR_ERROR_OUT_OF_RANGE);
        EXPECT_NE(std::string(SBR_GetLastError()).find("entry 17"), std::string::npos) << SBR_GetLastError();
        Unchanged("out of range");
    }
    // NULL arrays with a nonzero count; a zero count with NULL is nothing to do.
    EXPECT_EQ(SBR_InsertVoxels(S.get(), nullptr, 3, nullptr, nullptr, &Res), SBR_ERROR_NULL_POINTER);
    EXPECT_EQ(SBR_DeleteVoxels(S.get(), nullptr, 3, nullptr, &Res), SBR_ERROR_NULL_POINTER);
    EXPECT_EQ(SBR_PaintVoxels(S.get(), nullptr, 3, &Vals, nullptr, &Res), SBR_ERROR_NULL_POINTER);
    EXPECT_EQ(SBR_InsertVoxels(nullptr, B.V.data(), 3, nullptr, nullptr, &Res), SBR_ERROR_NULL_POINTER);
    EXPECT_EQ(SBR_InsertVoxels(S.get(), nullptr, 0, nullptr, nullptr, &Res), SBR_OK);
    EXPECT_EQ(Res.VoxelsChanged, 0u);
    Unchanged("null arrays");
    // A normal that is not finite names its entry.
    Batch Nan = RandomBatch(R, 10, 0, 32);
    Nan.N[6] = sbrv3{NAN, 0, 0};
    const sbr_voxel_values NV = ValuesOf(Nan, true, true);
    EXPECT_EQ(SBR_InsertVoxels(S.get(), Nan.V.data(), Nan.V.size(), &NV, nullptr, &Res), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_NE(std::string(SBR_GetLastError()).find("entry 6"), std::string::npos) << SBR_GetLastError();
    sbr_batch_options TooMany{};
    TooMany.Threads = SBR_MAX_THREADS + 1;
    EXPECT_EQ(SBR_DeleteVoxels(S.get(), B.V.data(), 3, &TooMany, &Res), SBR_ERROR_INVALID_ARGUMENT);
    Unchanged("bad normal, threads");
    // SkipOutOfRange: the three are counted, the rest applied.
    sbr_batch_options Skip{};
    Skip.SkipOutOfRange = 1;
    Grid G = Before;
    Batch Good = Bad;
    Good.V.erase(Good.V.begin() + 30);
    Good.C.erase(Good.C.begin() + 30);
    Good.N.erase(Good.N.begin() + 30);
    for (size_t I : {23u, 17u})
    {
        Good.V.erase(Good.V.begin() + I);
        Good.C.erase(Good.C.begin() + I);
        Good.N.erase(Good.N.begin() + I);
    }
    ASSERT_EQ(SBR_InsertVoxels(S.get(), Bad.V.data(), Bad.V.size(), &Vals, &Skip, &Res), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(Res.EntriesSkipped, 3u);
    EXPECT_EQ(Res.VoxelsChanged, RefInsert(G, Good, true, true));
    ASSERT_EQ(Diff(Expand(S.get()), G), "");
    ASSERT_EQ(SBR_DeleteVoxels(S.get(), Bad.V.data(), Bad.V.size(), &Skip, &Res), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(Res.EntriesSkipped, 3u);
    EXPECT_EQ(Res.VoxelsChanged, RefDelete(G, Good));
    ASSERT_EQ(Diff(Expand(S.get()), G), "");
    ExpectValid(S.get(), "skip");
}


// Allocation k of a batch refused, for every k until one succeeds: all or nothing, valid.
TEST(Batch, AllocationFailureIsAllOrNothing)
{
    FailingAllocator FA;
    const sbr_allocator A{&FailingAllocator::Alloc, &FailingAllocator::Free, &FA};
    for (int Attrs = 0; Attrs < 2; ++Attrs)
    {
        ScenePtr S = Empty(6, Attrs, Attrs, A);
        ASSERT_TRUE(S);
        Grid G(64, Attrs, Attrs), Pre(64, Attrs, Attrs), Got(64, Attrs, Attrs);
        uint64_t R = 19;
        int Failures = 0;
        for (int Op = 0; Op < 12; ++Op)
        {
            const Batch B = RandomBatch(R, 300 + Xorshift(R) % 700, Op % 2 ? 0 : 16, Op % 2 ? 64 : 24);
            const sbr_voxel_values Vals = ValuesOf(B, true, true);
            const int Kind = Op % 4 == 3 ? 1 : Op % 4 == 2 ? 2 : 0;
            auto Apply = [&]() -> sbr_result {
                sbr_batch_result Res{};
                if (Kind == 0) return SBR_InsertVoxels(S.get(), B.V.data(), B.V.size(), &Vals, nullptr, &Res);
                if (Kind == 1) return SBR_DeleteVoxels(S.get(), B.V.data(), B.V.size(), nullptr, &Res);
                return SBR_PaintVoxels(S.get(), B.V.data(), B.V.size(), &Vals, nullptr, &Res);
            };
            for (long K = 0;; ++K)
            {
                ExpandInto(S.get(), Pre);
                FA.Countdown = K;
                const sbr_result Res = Apply();
                FA.Countdown = -1;
                ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << "op " << Op << " fail at " << K << ": " << SBR_GetLastError();
                ASSERT_EQ(CheckSummaries(S.get()), "") << "op " << Op << " fail at " << K;
                if (Res == SBR_OK) break;
                ASSERT_EQ(Res, SBR_ERROR_OUT_OF_MEMORY) << SBR_GetLastError();
                ExpandInto(S.get(), Got);
                ASSERT_EQ(Diff(Got, Pre), "") << "op " << Op << " fail at " << K;
                ++Failures;
            }
            if (Kind == 0) RefInsert(G, B, true, true);
            else if (Kind == 1) RefDelete(G, B);
            else RefPaint(G, B, true, true);
            ASSERT_EQ(Diff(Expand(S.get()), G), "") << "op " << Op;
        }
        EXPECT_GT(Failures, 10);
    }
    EXPECT_EQ(FA.Live, 0);
}

// A batch of more than 65,536 entries (the sort's wider digits), with duplicates, in a scene
// without attributes (codes alone) and with colours (the last entry of a voxel wins): against the
// grid, then the delete of half of them.
TEST(Batch, LargeBatchesEqualTheGrid)
{
    for (int Attrs = 0; Attrs < 2; ++Attrs)
    {
        ScenePtr S = Empty(7, Attrs, false);
        ASSERT_TRUE(S);
        Grid G(128, Attrs, false);
        uint64_t R = 91;
        Batch B = RandomBatch(R, 70000, 0, 128);
        const sbr_voxel_values Vals = ValuesOf(B, true, false);
        sbr_batch_result Res{};
        ASSERT_EQ(SBR_InsertVoxels(S.get(), B.V.data(), B.V.size(), &Vals, nullptr, &Res), SBR_OK);
        EXPECT_EQ(Res.VoxelsChanged, RefInsert(G, B, true, false));
        ExpectValid(S.get(), "insert");
        ASSERT_EQ(Diff(Expand(S.get()), G), "") << "insert, attributes " << Attrs;
        B.V.resize(B.V.size() / 2);
        ASSERT_EQ(SBR_DeleteVoxels(S.get(), B.V.data(), B.V.size(), nullptr, &Res), SBR_OK);
        EXPECT_EQ(Res.VoxelsChanged, RefDelete(G, B));
        ExpectValid(S.get(), "delete");
        ASSERT_EQ(Diff(Expand(S.get()), G), "") << "delete, attributes " << Attrs;
    }
}

// A delete that frees most of the scene's storage compacts in the same call, before its freed
// runs join the free lists; where the compaction finds no memory, the runs join the lists
// instead. Allocation k of the delete refused (on a fresh copy of the scene each time), for k
// from 0 up until the compaction succeeds: the delete fails and changes nothing, or succeeds
// without compacting (its runs on the lists), or succeeds and compacts; the scene is valid and
// edits on. (The allocator refuses every allocation from the k-th on. A scene without attributes
// re-packs without the batch's voxels once a sixteenth of its walk projects the compaction
// (CompactWithout): where that re-pack finds no memory, the walk that follows finds none for
// its longer logs either, so there the delete fails as a whole or compacts.)
TEST(Batch, DeleteThatCompactsFallsBackToTheFreeLists)
{
    FailingAllocator FA;
    const sbr_allocator A{&FailingAllocator::Alloc, &FailingAllocator::Free, &FA};
    for (int Attrs = 0; Attrs < 2; ++Attrs)
    {
        uint64_t R = 77;
        const Batch Ins = RandomBatch(R, 4000, 0, 128);
        Batch Del = Ins;
        Del.V.resize(Del.V.size() * 9 / 10); // most of them: the scene keeps some
        const Batch More = RandomBatch(R, 2000, 0, 128);
        const sbr_voxel_values Vals = ValuesOf(Ins, true, true), MVals = ValuesOf(More, true, true);
        Grid Pre(128, Attrs, Attrs);
        RefInsert(Pre, Ins, true, true);
        int Failed = 0, FellBack = 0;
        for (long K = 0;; K += 1 + K / 16) // every k at first, then a sixteenth apart
        {
            ScenePtr S = Empty(7, Attrs, Attrs, A);
            ASSERT_TRUE(S);
            ASSERT_EQ(SBR_InsertVoxels(S.get(), Ins.V.data(), Ins.V.size(), &Vals, nullptr, nullptr), SBR_OK);
            sbr_edit_stats Before{}, After{};
            ASSERT_EQ(SBR_GetEditStats(S.get(), &Before), SBR_OK);
            FA.Countdown = K;
            const sbr_result Res = SBR_DeleteVoxels(S.get(), Del.V.data(), Del.V.size(), nullptr, nullptr);
            FA.Countdown = -1;
            ExpectValid(S.get(), "fail at " + std::to_string(K));
            Grid G = Pre;
            if (Res != SBR_OK)
            {
                ASSERT_EQ(Res, SBR_ERROR_OUT_OF_MEMORY) << SBR_GetLastError();
                ASSERT_EQ(Diff(Expand(S.get()), G), "") << "fail at " << K;
                ++Failed;
                continue;
            }
            RefDelete(G, Del);
            ASSERT_EQ(Diff(Expand(S.get()), G), "") << "fail at " << K;
            ASSERT_EQ(SBR_GetEditStats(S.get(), &After), SBR_OK);
            const bool Compacted = After.Compactions == Before.Compactions + 1;
            if (Compacted) EXPECT_EQ(After.WastedSlots, 0u);
            else
            {
                EXPECT_EQ(After.Compactions, Before.Compactions) << "fail at " << K;
                EXPECT_GT(After.WastedSlots, After.UsedSlots / 2) << "fail at " << K;
                ++FellBack;
            }
            ASSERT_EQ(SBR_InsertVoxels(S.get(), More.V.data(), More.V.size(), &MVals, nullptr, nullptr), SBR_OK);
            RefInsert(G, More, true, true);
            ExpectValid(S.get(), "after, fail at " + std::to_string(K));
            ASSERT_EQ(Diff(Expand(S.get()), G), "") << "after, fail at " << K;
            if (Compacted) break;
        }
        EXPECT_GT(Failed, 0);
        if (Attrs)
        {
            EXPECT_GT(FellBack, 0);
        }
    }
    EXPECT_EQ(FA.Live, 0);
}

// The delete of Del on Threads threads in a scene of depth D that Fill makes: Gone voxels, a
// valid tree equal to Post, compacted (no waste left), with the structure of the single calls
// (Single's stats), and More inserted after it equals the grid.
void DeleteCompactsOnThreads(uint32_t D, const std::function<void(sbr_svo*)>& Fill, const Batch& Del, uint64_t Gone, const Grid& Post,
                             const sbr_scene_stats& Single, const Batch& More, uint32_t Threads)
{
    const std::string What = "threads " + std::to_string(Threads);
    ScenePtr S = Empty(D, false, false);
    Fill(S.get());
    sbr_edit_stats Before{}, After{};
    ASSERT_EQ(SBR_GetEditStats(S.get(), &Before), SBR_OK);
    sbr_batch_options O{};
    O.Threads = Threads;
    sbr_batch_result Res{};
    ASSERT_EQ(SBR_DeleteVoxels(S.get(), Del.V.data(), Del.V.size(), &O, &Res), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(Res.VoxelsChanged, Gone) << What;
    ExpectValid(S.get(), What);
    ASSERT_EQ(Diff(Expand(S.get()), Post), "") << What;
    ASSERT_EQ(SBR_GetEditStats(S.get(), &After), SBR_OK);
    EXPECT_EQ(After.Compactions, Before.Compactions + 1) << What;
    EXPECT_EQ(After.WastedSlots, 0u) << What;
    sbr_scene_stats St{};
    ASSERT_EQ(SBR_GetSceneStats(S.get(), &St), SBR_OK);
    EXPECT_EQ(St.Voxels, Single.Voxels) << What;
    EXPECT_EQ(St.Nodes, Single.Nodes) << What;
    EXPECT_EQ(St.Leaves, Single.Leaves) << What;
    Grid G = Post;
    ASSERT_EQ(SBR_InsertVoxels(S.get(), More.V.data(), More.V.size(), nullptr, &O, nullptr), SBR_OK);
    RefInsert(G, More, false, false);
    ExpectValid(S.get(), What + ", after");
    ASSERT_EQ(Diff(Expand(S.get()), G), "") << What << ", after";
}

// A delete whose freed storage takes the scene over the compaction's limit (most of a scene of
// scattered voxels, each a chain of one-child nodes) compacts in the same call, on 1, 2 and all
// threads: the grid's voxels, a valid tree with no waste left, the same structure as the single
// calls leave, and edits go on. Allocation k of the two-thread delete refused (a fresh copy of
// the scene each time), for k from 0 until the delete succeeds with its compaction: it fails and
// changes nothing, or succeeds (compacted, or with its runs on the free lists).
TEST(Batch, DeleteThatCompactsOnThreads)
{
    const uint32_t D = 7;
    const int N = 1 << D;
    uint64_t R = 57;
    const Batch Ins = RandomBatch(R, 30000, 0, N);
    Batch Del = Ins;
    Del.V.resize(Del.V.size() * 9 / 10);
    const Batch More = RandomBatch(R, 3000, 0, N);
    Grid Pre(N, false, false);
    RefInsert(Pre, Ins, false, false);
    Grid Post = Pre;
    const uint64_t Gone = RefDelete(Post, Del);
    // The same deletes as single calls: the structure the batch must leave.
    ScenePtr Single = Empty(D, false, false);
    ASSERT_EQ(SBR_InsertVoxels(Single.get(), Ins.V.data(), Ins.V.size(), nullptr, nullptr, nullptr), SBR_OK);
    for (const sbr_ivec3& V : Del.V) ASSERT_EQ(SBR_DeleteVoxel(Single.get(), V), SBR_OK);
    sbr_scene_stats SingleSt{};
    ASSERT_EQ(SBR_GetSceneStats(Single.get(), &SingleSt), SBR_OK);
    for (uint32_t Threads : {1u, 2u, 0u})
        DeleteCompactsOnThreads(
            D, [&](sbr_svo* S) { ASSERT_EQ(SBR_InsertVoxels(S, Ins.V.data(), Ins.V.size(), nullptr, nullptr, nullptr), SBR_OK); }, Del, Gone,
            Post, SingleSt, More, Threads);
    FailingAllocator FA;
    const sbr_allocator A{&FailingAllocator::Alloc, &FailingAllocator::Free, &FA};
    int Failed = 0, Succeeded = 0;
    sbr_batch_options Two{};
    Two.Threads = 2;
    for (long K = 0;; K += 1 + K / 8)
    {
        const std::string What = "fail at " + std::to_string(K);
        ScenePtr S = Empty(D, false, false, A);
        ASSERT_TRUE(S);
        ASSERT_EQ(SBR_InsertVoxels(S.get(), Ins.V.data(), Ins.V.size(), nullptr, nullptr, nullptr), SBR_OK);
        sbr_edit_stats Before{}, After{};
        ASSERT_EQ(SBR_GetEditStats(S.get(), &Before), SBR_OK);
        FA.Countdown = K;
        const sbr_result Rc = SBR_DeleteVoxels(S.get(), Del.V.data(), Del.V.size(), &Two, nullptr);
        FA.Countdown = -1;
        ExpectValid(S.get(), What);
        if (Rc != SBR_OK)
        {
            ASSERT_EQ(Rc, SBR_ERROR_OUT_OF_MEMORY) << SBR_GetLastError();
            ASSERT_EQ(Diff(Expand(S.get()), Pre), "") << What;
            ++Failed;
            continue;
        }
        ++Succeeded;
        ASSERT_EQ(Diff(Expand(S.get()), Post), "") << What;
        ASSERT_EQ(SBR_GetEditStats(S.get(), &After), SBR_OK);
        ASSERT_EQ(SBR_InsertVoxels(S.get(), More.V.data(), More.V.size(), nullptr, &Two, nullptr), SBR_OK);
        Grid G = Post;
        RefInsert(G, More, false, false);
        ExpectValid(S.get(), What + ", after");
        ASSERT_EQ(Diff(Expand(S.get()), G), "") << What << ", after";
        if (After.Compactions == Before.Compactions + 1) break;
    }
    EXPECT_GT(Failed, 0);
    EXPECT_GT(Succeeded, 0);
    EXPECT_EQ(FA.Live, 0);
}

// A delete that compacts and cuts coarse leaves: two solid boxes (one a coarse leaf just below
// the root's children, one of smaller leaves inside the subtrees the workers take) and scattered
// voxels, then most of the scattered ones deleted with voxels inside the boxes (each leaving its
// box less the voxel), a whole 8^3 octant of a box (gone at once) and random voxels, some empty:
// on 1 and 2 threads, the grid's voxels, the count, a valid tree with no waste, the single calls'
// structure, and edits after that equal the grid.
TEST(Batch, DeleteThatCompactsCutsCoarseLeaves)
{
    const uint32_t D = 7;
    const int N = 1 << D;
    uint64_t R = 313;
    Batch Boxes;
    auto AddBox = [](Batch& B, int Lo, int Side) {
        for (int Z = Lo; Z < Lo + Side; ++Z)
            for (int Y = Lo; Y < Lo + Side; ++Y)
                for (int X = Lo; X < Lo + Side; ++X) B.V.push_back(sbr_ivec3{X, Y, Z});
    };
    AddBox(Boxes, 64, 32); // an octant of a child of the root
    AddBox(Boxes, 8, 16);  // unaligned: leaves of side 8 below level 2
    const Batch Ins = RandomBatch(R, 30000, 0, N);
    Batch Del = Ins;
    Del.V.resize(Del.V.size() * 9 / 10);
    for (int I = 0; I < 400; ++I)
    {
        const bool Big = I % 2 == 0;
        const int Lo = Big ? 64 : 8, Side = Big ? 32 : 16;
        Del.V.push_back(sbr_ivec3{Lo + int(Xorshift(R) % Side), Lo + int(Xorshift(R) % Side), Lo + int(Xorshift(R) % Side)});
    }
    Batch Octant;
    AddBox(Octant, 72, 8);
    Del.V.insert(Del.V.end(), Octant.V.begin(), Octant.V.end());
    const Batch Extra = RandomBatch(R, 500, 0, N);
    Del.V.insert(Del.V.end(), Extra.V.begin(), Extra.V.end());
    const Batch More = RandomBatch(R, 3000, 0, N);
    Grid Pre(N, false, false);
    RefInsert(Pre, Boxes, false, false);
    RefInsert(Pre, Ins, false, false);
    Grid Post = Pre;
    const uint64_t Gone = RefDelete(Post, Del);
    auto Fill = [&](sbr_svo* S) {
        ASSERT_EQ(SBR_InsertVoxels(S, Boxes.V.data(), Boxes.V.size(), nullptr, nullptr, nullptr), SBR_OK);
        ASSERT_EQ(SBR_InsertVoxels(S, Ins.V.data(), Ins.V.size(), nullptr, nullptr, nullptr), SBR_OK);
    };
    ScenePtr Single = Empty(D, false, false);
    Fill(Single.get());
    for (const sbr_ivec3& V : Del.V) ASSERT_EQ(SBR_DeleteVoxel(Single.get(), V), SBR_OK);
    ASSERT_EQ(Diff(Expand(Single.get()), Post), "");
    sbr_scene_stats SingleSt{};
    ASSERT_EQ(SBR_GetSceneStats(Single.get(), &SingleSt), SBR_OK);
    for (uint32_t Threads : {1u, 2u}) DeleteCompactsOnThreads(D, Fill, Del, Gone, Post, SingleSt, More, Threads);
}

// The compaction on workers (sbr::CompactScene with Workers, as a two-thread delete that compacts
// ends): the same voxels and structure as the one-thread compaction, no waste, a valid tree whose
// far pointers cross the workers' block lists (the _tiny build's small blocks), and edits after it
// that equal the grid; also with more workers than subtrees.
TEST(Batch, CompactionOnWorkersEqualsOneThread)
{
    for (uint32_t D : {6u, 8u})
    {
        const int N = 1 << D;
        uint64_t R = 91 + D;
        const Batch Ins = RandomBatch(R, D == 6 ? 20000 : 60000, 0, N);
        Batch Del = Ins;
        Del.V.resize(Del.V.size() / 3);
        const Batch More = RandomBatch(R, 4000, 0, N);
        Grid G(N, false, false);
        RefInsert(G, Ins, false, false);
        RefDelete(G, Del);
        Grid After = G;
        RefInsert(After, More, false, false);
        sbr_scene_stats One{};
        for (uint32_t Workers : {1u, 2u, 3u, 200u})
        {
            const std::string What = "d " + std::to_string(D) + ", workers " + std::to_string(Workers);
            ScenePtr S = Empty(D, false, false);
            ASSERT_EQ(SBR_InsertVoxels(S.get(), Ins.V.data(), Ins.V.size(), nullptr, nullptr, nullptr), SBR_OK);
            for (const sbr_ivec3& V : Del.V) ASSERT_EQ(SBR_DeleteVoxel(S.get(), V), SBR_OK);
            sbr_edit_stats Before{}, Done{};
            ASSERT_EQ(SBR_GetEditStats(S.get(), &Before), SBR_OK);
            sbr::CompactScene(*S, nullptr, Workers);
            ExpectValid(S.get(), What);
            ASSERT_EQ(Diff(Expand(S.get()), G), "") << What;
            ASSERT_EQ(SBR_GetEditStats(S.get(), &Done), SBR_OK);
            EXPECT_EQ(Done.Compactions, Before.Compactions + 1) << What;
            EXPECT_EQ(Done.WastedSlots, 0u) << What;
            sbr_scene_stats St{};
            ASSERT_EQ(SBR_GetSceneStats(S.get(), &St), SBR_OK);
            if (Workers == 1) One = St;
            EXPECT_EQ(St.Voxels, One.Voxels) << What;
            EXPECT_EQ(St.Nodes, One.Nodes) << What;
            EXPECT_EQ(St.Leaves, One.Leaves) << What;
            EXPECT_LE(St.Blocks, One.Blocks + std::min<uint64_t>(Workers, 64) - 1) << What; // a partly used block a worker
            sbr_batch_options O{};
            O.Threads = 2;
            ASSERT_EQ(SBR_InsertVoxels(S.get(), More.V.data(), More.V.size(), nullptr, &O, nullptr), SBR_OK);
            ExpectValid(S.get(), What + ", after");
            ASSERT_EQ(Diff(Expand(S.get()), After), "") << What << ", after";
        }
    }
}

// Scenes deeper than 16 levels (the Morton codes of all 21 bits a coordinate): batches spread
// over the whole scene and packed into one corner leave what the single calls leave, voxel for
// voxel (queried at every entry and a neighbour of it) and in their structure.
TEST(Batch, DeepScenesEqualTheSingleCalls)
{
    for (uint32_t D : {17u, 20u})
    {
        const int N = 1 << D;
        ScenePtr A = Empty(D, false, false), B = Empty(D, false, false);
        uint64_t R = 13 + D;
        for (int Round = 0; Round < 6; ++Round)
        {
            const std::string What = "depth " + std::to_string(D) + " round " + std::to_string(Round);
            const bool Corner = Round % 3 == 2;
            Batch Bt = RandomBatch(R, 3000 + Xorshift(R) % 3000, Corner ? N - 40 : 0, Corner ? 32 : N);
            const bool Insert = Round % 2 == 0;
            if (!Insert) // the voxels inserted so far, and some never inserted
                for (size_t I = 0; I < Bt.V.size(); I += 2) Bt.V[I] = sbr_ivec3{int(Xorshift(R) % N), int(Xorshift(R) % N), int(Xorshift(R) % N)};
            sbr_batch_options O{};
            O.Threads = Round % 4 == 1 ? 2 : 1;
            sbr_batch_result Res{};
            if (Insert) ASSERT_EQ(SBR_InsertVoxels(A.get(), Bt.V.data(), Bt.V.size(), nullptr, &O, &Res), SBR_OK) << SBR_GetLastError();
            else ASSERT_EQ(SBR_DeleteVoxels(A.get(), Bt.V.data(), Bt.V.size(), &O, &Res), SBR_OK) << SBR_GetLastError();
            sbr_scene_stats SB{}, SA{};
            ASSERT_EQ(SBR_GetSceneStats(B.get(), &SB), SBR_OK);
            const uint64_t Before = SB.Voxels;
            for (const sbr_ivec3& V : Bt.V) ASSERT_EQ(Insert ? SBR_InsertVoxel(B.get(), V, nullptr) : SBR_DeleteVoxel(B.get(), V), SBR_OK);
            ASSERT_EQ(SBR_GetSceneStats(B.get(), &SB), SBR_OK);
            EXPECT_EQ(Res.VoxelsChanged, Insert ? SB.Voxels - Before : Before - SB.Voxels) << What;
            ExpectValid(A.get(), What);
            for (const sbr_ivec3& V : Bt.V)
                for (const sbr_ivec3& Q : {V, sbr_ivec3{V.X ^ 1, V.Y, V.Z}})
                {
                    sbr_voxel_info IA{}, IB{};
                    ASSERT_EQ(SBR_QueryVoxel(A.get(), Q, &IA), SBR_OK);
                    ASSERT_EQ(SBR_QueryVoxel(B.get(), Q, &IB), SBR_OK);
                    ASSERT_EQ(IA.Occupied, IB.Occupied) << What << " at " << Q.X << "," << Q.Y << "," << Q.Z;
                }
            ASSERT_EQ(SBR_GetSceneStats(A.get(), &SA), SBR_OK);
            EXPECT_EQ(SA.Voxels, SB.Voxels) << What;
            EXPECT_EQ(SA.Nodes, SB.Nodes) << What;
            EXPECT_EQ(SA.Leaves, SB.Leaves) << What;
        }
    }
}

// The change list after a batch: each listed block has words that changed (or is new), and the
// listed ranges copied onto a mirror of the blocks give the scene again.
TEST(Batch, ChangeListNamesTheChangedBlocks)
{
    for (int Attrs = 0; Attrs < 2; ++Attrs)
    {
        ScenePtr S = Empty(6, Attrs, Attrs);
        ChangeMirror Mirror(Attrs);
        auto Sync = [&]() { return Mirror.Sync(S.get()); };
        Sync();
        uint64_t R = 41;
        for (int Round = 0; Round < 12; ++Round)
        {
            const Batch B = RandomBatch(R, 50 + Xorshift(R) % 1500, Round % 2 ? 0 : 8, Round % 2 ? 64 : 40);
            const sbr_voxel_values Vals = ValuesOf(B, true, Round % 3 != 0);
            sbr_batch_result Res{};
            if (Round % 3 == 2) ASSERT_EQ(SBR_DeleteVoxels(S.get(), B.V.data(), B.V.size(), nullptr, &Res), SBR_OK);
            else if (Round % 4 == 1) ASSERT_EQ(SBR_PaintVoxels(S.get(), B.V.data(), B.V.size(), &Vals, nullptr, &Res), SBR_OK);
            else ASSERT_EQ(SBR_InsertVoxels(S.get(), B.V.data(), B.V.size(), &Vals, nullptr, &Res), SBR_OK);
            EXPECT_EQ(Sync(), 0) << "round " << Round << ": blocks listed whose words did not change";
            Grid G(64, Attrs, Attrs);
            Mirror.Expand(G);
            ASSERT_EQ(Diff(G, Expand(S.get())), "") << "round " << Round;
        }
    }
}

TEST(Batch, QueryEqualsTheSingleQuery)
{
    ScenePtr S = Empty(6, true, true);
    uint64_t R = 12;
    const Batch B = RandomBatch(R, 3000, 0, 64);
    const sbr_voxel_values Vals = ValuesOf(B, true, true);
    ASSERT_EQ(SBR_InsertVoxels(S.get(), B.V.data(), B.V.size(), &Vals, nullptr, nullptr), SBR_OK);
    sbr_brush Box{};
    Box.Shape = SBR_BRUSH_BOX;
    Box.Op = SBR_BRUSH_ADD;
    Box.Centre = sbr_dvec3{16, 16, 16};
    Box.HalfExtent = sbr_dvec3{8, 8, 8};
    ASSERT_EQ(SBR_ApplyBrush(S.get(), &Box, nullptr), SBR_OK);
    std::vector<sbr_ivec3> Q = RandomBatch(R, 20000, 0, 64).V;
    Q[100] = sbr_ivec3{64, 1, 1};
    std::vector<uint8_t> Occ(Q.size(), 7), Dep(Q.size(), 7);
    std::vector<uint32_t> Col(Q.size(), 7);
    std::vector<sbrv3> Nrm(Q.size(), sbrv3{7, 7, 7});
    sbr_voxel_query_arrays Out{};
    Out.Occupied = Occ.data();
    Out.Colours = Col.data();
    Out.Normals = Nrm.data();
    Out.Depths = Dep.data();
    sbr_batch_result Res{};
    EXPECT_EQ(SBR_QueryVoxels(S.get(), Q.data(), Q.size(), &Out, nullptr, &Res), SBR_ERROR_OUT_OF_RANGE);
    EXPECT_NE(std::string(SBR_GetLastError()).find("entry 100"), std::string::npos) << SBR_GetLastError();
    EXPECT_EQ(Occ[0], 7) << "nothing written";
    EXPECT_EQ(SBR_QueryVoxels(S.get(), nullptr, 5, &Out, nullptr, &Res), SBR_ERROR_NULL_POINTER);
    for (uint32_t Threads : {1u, 2u})
    {
        sbr_batch_options O{};
        O.SkipOutOfRange = 1;
        O.Threads = Threads;
        ASSERT_EQ(SBR_QueryVoxels(S.get(), Q.data(), Q.size(), &Out, &O, &Res), SBR_OK) << SBR_GetLastError();
        EXPECT_EQ(Res.EntriesSkipped, 1u);
        for (size_t I = 0; I < Q.size(); ++I)
        {
            sbr_voxel_info V{};
            if (I == 100)
            {
                EXPECT_EQ(Occ[I], 0);
                EXPECT_EQ(Dep[I], 0);
                continue;
            }
            ASSERT_EQ(SBR_QueryVoxel(S.get(), Q[I], &V), SBR_OK);
            ASSERT_EQ(Occ[I], V.Occupied) << I;
            ASSERT_EQ(Dep[I], V.Occupied ? V.Depth : 0u) << I;
            ASSERT_EQ(Col[I], V.Occupied ? V.Colour : 0u) << I;
            ASSERT_EQ(std::memcmp(&Nrm[I], &V.Normal, sizeof(sbrv3)), 0) << I;
        }
    }
    // Only some outputs wanted.
    std::vector<uint8_t> Occ2(Q.size());
    sbr_voxel_query_arrays Some{};
    Some.Occupied = Occ2.data();
    sbr_batch_options O{};
    O.SkipOutOfRange = 1;
    ASSERT_EQ(SBR_QueryVoxels(S.get(), Q.data(), Q.size(), &Some, &O, &Res), SBR_OK);
    EXPECT_EQ(Occ2, Occ);
}

// The parallel walk (Threads 2 and 0 on batches large enough to be spread over workers) leaves
// what one thread and the single-voxel calls leave: the same voxels as the dense grid, the same structure statistics, a
// valid tree, memory within a few blocks of it, and a change list that names only blocks whose
// words changed and gives the scene again on a mirror.
TEST(Batch, ThreadsEqualOneThread)
{
    const uint32_t D = 7;
    const int N = 1 << D;
    const uint32_t Threads[3] = {1, 2, 0};
    ScenePtr S[3] = {Empty(D, false, false), Empty(D, false, false), Empty(D, false, false)};
    ScenePtr Single = Empty(D, false, false); // the same edits as single-voxel calls in array order
    std::vector<ChangeMirror> Mirror(3, ChangeMirror(false));
    Grid G(N, false, false);
    sbr_brush Box{};
    Box.Shape = SBR_BRUSH_BOX;
    Box.Op = SBR_BRUSH_ADD;
    Box.Centre = sbr_dvec3{N / 2.0, N / 2.0, N / 2.0};
    Box.HalfExtent = sbr_dvec3{N / 4.0, N / 4.0, N / 4.0};
    for (int K = 0; K < 3; ++K)
    {
        ASSERT_EQ(SBR_ApplyBrush(S[K].get(), &Box, nullptr), SBR_OK);
        Mirror[K].Sync(S[K].get());
    }
    ASSERT_EQ(SBR_ApplyBrush(Single.get(), &Box, nullptr), SBR_OK);
    G.Brush(Box);
    uint64_t R = 77;
    for (int Round = 0; Round < 10; ++Round)
    {
        // Spread over the cube, or packed into one corner (a few subtrees hold all the work).
        const int Span = Round % 3 == 2 ? N / 4 : N;
        // Rounds 4 and 5 are large enough to be sorted on several workers too.
        const size_t Count = Round / 2 == 2 ? 70000 + Xorshift(R) % 20000 : 5000 + Xorshift(R) % 30000;
        const Batch B = RandomBatch(R, Count, Round % 3 == 2 ? N / 8 : 0, Span);
        const bool Insert = Round % 2 == 0;
        const uint64_t Expect = Insert ? RefInsert(G, B, false, false) : RefDelete(G, B);
        for (const sbr_ivec3& V : B.V)
            ASSERT_EQ(Insert ? SBR_InsertVoxel(Single.get(), V, nullptr) : SBR_DeleteVoxel(Single.get(), V), SBR_OK);
        const Grid Singles = Expand(Single.get());
        ASSERT_EQ(Diff(Singles, G), "") << "round " << Round << ": the single calls";
        sbr_scene_stats SingleSt{};
        ASSERT_EQ(SBR_GetSceneStats(Single.get(), &SingleSt), SBR_OK);
        sbr_scene_stats St[3]{};
        for (int K = 0; K < 3; ++K)
        {
            const std::string What = "round " + std::to_string(Round) + " threads " + std::to_string(Threads[K]);
            sbr_batch_options O{};
            O.Threads = Threads[K];
            sbr_batch_result Res{};
            sbr_edit_stats Before{}, After{};
            ASSERT_EQ(SBR_GetEditStats(S[K].get(), &Before), SBR_OK);
            if (Insert) ASSERT_EQ(SBR_InsertVoxels(S[K].get(), B.V.data(), B.V.size(), nullptr, &O, &Res), SBR_OK) << SBR_GetLastError();
            else ASSERT_EQ(SBR_DeleteVoxels(S[K].get(), B.V.data(), B.V.size(), &O, &Res), SBR_OK) << SBR_GetLastError();
            ASSERT_EQ(SBR_GetEditStats(S[K].get(), &After), SBR_OK);
            EXPECT_EQ(Res.VoxelsChanged, Expect) << What;
            ExpectValid(S[K].get(), What);
            ASSERT_EQ(Diff(Expand(S[K].get()), G), "") << What;
            // A compaction the call ended with lists every block (the whole scene is re-laid).
            const int Unchanged = Mirror[K].Sync(S[K].get());
            if (After.Compactions == Before.Compactions)
            {
                EXPECT_EQ(Unchanged, 0) << What << ": blocks listed whose words did not change";
            }
            Grid M(N, false, false);
            Mirror[K].Expand(M);
            ASSERT_EQ(Diff(M, G), "") << What << ": the change list";
            ASSERT_EQ(SBR_GetSceneStats(S[K].get(), &St[K]), SBR_OK);
            EXPECT_EQ(St[K].Nodes, St[0].Nodes) << What;
            EXPECT_EQ(St[K].Leaves, SingleSt.Leaves) << What << ": coarse leaves merge as after the single calls";
            EXPECT_EQ(St[K].Voxels, St[0].Voxels) << What;
            // Each further worker may leave one more block partly used (and its far pointers).
            const uint64_t Slack = (std::thread::hardware_concurrency() + 1) * (sizeof(uint32_t) * SVO_ENTRIES_PER_BLOCK + 4096);
            EXPECT_LE(St[K].TotalBytes, St[0].TotalBytes + Slack) << What << " blocks " << St[K].Blocks << " / " << St[0].Blocks << " far " << St[K].FarPtrs << " / " << St[0].FarPtrs << " geo " << St[K].GeometryBytes << " / " << St[0].GeometryBytes;
        }
    }
}

// A batch with attributes large enough to be sorted on several workers: the last entry for a
// voxel wins, as on one thread (insert, paint, delete against the grid).
TEST(Batch, LargeBatchWithAttributesOnThreads)
{
    const uint32_t D = 7;
    const int N = 1 << D;
    ScenePtr S = Empty(D, true, true);
    Grid G(N, true, true);
    uint64_t R = 91;
    sbr_batch_options O{};
    O.Threads = 2;
    for (int Kind = 0; Kind < 3; ++Kind)
    {
        const Batch B = RandomBatch(R, 70000, 0, N);
        const sbr_voxel_values Vals = ValuesOf(B, true, true);
        sbr_batch_result Res{};
        uint64_t Expect = 0;
        if (Kind == 0)
        {
            ASSERT_EQ(SBR_InsertVoxels(S.get(), B.V.data(), B.V.size(), &Vals, &O, &Res), SBR_OK) << SBR_GetLastError();
            Expect = RefInsert(G, B, true, true);
        }
        else if (Kind == 1)
        {
            ASSERT_EQ(SBR_PaintVoxels(S.get(), B.V.data(), B.V.size(), &Vals, &O, &Res), SBR_OK) << SBR_GetLastError();
            Expect = RefPaint(G, B, true, true);
        }
        else
        {
            ASSERT_EQ(SBR_DeleteVoxels(S.get(), B.V.data(), B.V.size(), &O, &Res), SBR_OK) << SBR_GetLastError();
            Expect = RefDelete(G, B);
        }
        EXPECT_EQ(Res.VoxelsChanged, Expect) << "kind " << Kind;
        ExpectValid(S.get(), "kind " + std::to_string(Kind));
        ASSERT_EQ(Diff(Expand(S.get()), G), "") << "kind " << Kind;
    }
}

// Allocation k of a two-thread batch refused, for k = 0, 1, 2, ... (then every 7th): all or
// nothing, valid, whichever worker the failure hits.
TEST(Batch, AllocationFailureWithTwoThreads)
{
    FailingAllocator FA;
    const sbr_allocator A{&FailingAllocator::Alloc, &FailingAllocator::Free, &FA};
    {
        const uint32_t D = 6;
        const int N = 1 << D;
        ScenePtr S = Empty(D, false, false, A);
        ASSERT_TRUE(S);
        Grid G(N, false, false), Pre(N, false, false), Got(N, false, false);
        uint64_t R = 23;
        int Failures = 0;
        sbr_batch_options O{};
        O.Threads = 2;
        for (int Op = 0; Op < 6; ++Op)
        {
            // Ops 4 and 5 are also sorted on both workers.
            const Batch B = RandomBatch(R, Op >= 4 ? 70000 : 6000 + Xorshift(R) % 4000, 0, N);
            const bool Insert = Op % 2 == 0;
            for (long K = 0;; K += K < 64 ? 1 : 7)
            {
                ExpandInto(S.get(), Pre);
                FA.Countdown = K;
                sbr_batch_result Res{};
                const sbr_result Rc = Insert ? SBR_InsertVoxels(S.get(), B.V.data(), B.V.size(), nullptr, &O, &Res)
                                             : SBR_DeleteVoxels(S.get(), B.V.data(), B.V.size(), &O, &Res);
                FA.Countdown = -1;
                ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << "op " << Op << " fail at " << K << ": " << SBR_GetLastError();
                if (Rc == SBR_OK) break;
                ASSERT_EQ(Rc, SBR_ERROR_OUT_OF_MEMORY) << SBR_GetLastError();
                ExpandInto(S.get(), Got);
                ASSERT_EQ(Diff(Got, Pre), "") << "op " << Op << " fail at " << K;
                ++Failures;
            }
            if (Insert) RefInsert(G, B, false, false);
            else RefDelete(G, B);
            ASSERT_EQ(Diff(Expand(S.get()), G), "") << "op " << Op;
        }
        EXPECT_GT(Failures, 10);
    }
    EXPECT_EQ(FA.Live, 0);
}

} // namespace

namespace {

// A sphere shell built by the sampler (its blocks packed full, as every built scene's are),
// with the sphere's colours and normals where Attrs is set.
ScenePtr Shell(uint32_t D, bool Attrs = false)
{
    const double N = double(1u << D);
    sbr_sphere_params P{};
    P.Centre = sbr_dvec3{N / 2, N / 2, N / 2};
    P.Radius = 0.45 * N;
    sbr_scene_desc Desc{};
    Desc.MaxDepth = D;
    Desc.Shape = SBR_SphereShellSampler(&P);
    if (Attrs)
    {
        Desc.Colour = SBR_SphereColourSampler(&P);
        Desc.Normal = SBR_SphereNormalSampler(&P);
    }
    sbr_svo* S = nullptr;
    if (SBR_CreateScene(&Desc, &S) != SBR_OK) return ScenePtr();
    return ScenePtr(S);
}

// Scattered small insert batches (the small calls make room in the blocks their runs go to, as the
// single insert does) on a packed scene: the voxels equal the grid's and the single calls', and
// the storage stays within a few percent of what the same single-voxel calls leave (no far pointer
// and block per moved array); then the deletes of the same batches.
TEST(Batch, SmallInsertsMakeRoomLikeTheSingleCalls)
{
    const uint32_t D = 8;
    const int N = 1 << D;
    ScenePtr S = Shell(D), Single = Shell(D);
    ASSERT_TRUE(S && Single);
    Grid G = Expand(S.get());
    uint64_t R = 5;
    for (int Round = 0; Round < 40; ++Round)
    {
        const Batch B = RandomBatch(R, 200 + Xorshift(R) % 400, 0, N);
        sbr_batch_result Res{};
        ASSERT_EQ(SBR_InsertVoxels(S.get(), B.V.data(), B.V.size(), nullptr, nullptr, &Res), SBR_OK) << SBR_GetLastError();
        EXPECT_EQ(Res.VoxelsChanged, RefInsert(G, B, false, false)) << "round " << Round;
        for (const sbr_ivec3& V : B.V) ASSERT_EQ(SBR_InsertVoxel(Single.get(), V, nullptr), SBR_OK);
        if (Round % 8 == 7)
        {
            ExpectValid(S.get(), "round " + std::to_string(Round));
            ASSERT_EQ(Diff(Expand(S.get()), G), "") << "round " << Round;
        }
    }
    ASSERT_EQ(Diff(Expand(Single.get()), G), "");
    sbr_scene_stats A{}, B{};
    ASSERT_EQ(SBR_GetSceneStats(S.get(), &A), SBR_OK);
    ASSERT_EQ(SBR_GetSceneStats(Single.get(), &B), SBR_OK);
    EXPECT_EQ(A.Nodes, B.Nodes);
    // (Blocks of a few dozen slots, the _tiny builds, hold few arrays each: more far pointers.)
    const uint64_t Margin = SVO_ENTRIES_PER_BLOCK >= 4096 ? B.GeometryBytes / 16 : B.GeometryBytes / 8;
    EXPECT_LE(A.GeometryBytes, B.GeometryBytes + Margin) << "far " << A.FarPtrs << " / " << B.FarPtrs;
    R = 5;
    for (int Round = 0; Round < 40; ++Round)
    {
        const Batch B2 = RandomBatch(R, 200 + Xorshift(R) % 400, 0, N);
        sbr_batch_result Res{};
        ASSERT_EQ(SBR_DeleteVoxels(S.get(), B2.V.data(), B2.V.size(), nullptr, &Res), SBR_OK) << SBR_GetLastError();
        EXPECT_EQ(Res.VoxelsChanged, RefDelete(G, B2)) << "round " << Round;
    }
    ExpectValid(S.get(), "deletes");
    ASSERT_EQ(Diff(Expand(S.get()), G), "");
}

// A two-thread batch on a packed scene: each worker ends with a partly used block, and the last
// one folds into another block's tail, so the batch leaves no more blocks than one thread does
// (the voxels as the grid's, the scene valid, the change list replaying onto a mirror).
TEST(Batch, TwoThreadsLeaveNoMoreBlocksThanOne)
{
    const uint32_t D = 8;
    const int N = 1 << D;
    uint64_t R = 17;
    for (int Round = 0; Round < 4; ++Round)
    {
        ScenePtr One = Shell(D), Two = Shell(D);
        ASSERT_TRUE(One && Two);
        ChangeMirror Mirror(false);
        ASSERT_EQ(SBR_CompactScene(Two.get()), SBR_OK); // packed again, and every block listed: the mirror's start
        Mirror.Sync(Two.get());
        Grid G = Expand(One.get());
        const Batch B = RandomBatch(R, 20000 + Xorshift(R) % 20000, 0, N);
        const uint64_t Expect = RefInsert(G, B, false, false);
        sbr_batch_options O1{}, O2{};
        O1.Threads = 1;
        O2.Threads = 2;
        sbr_batch_result Res{};
        ASSERT_EQ(SBR_InsertVoxels(One.get(), B.V.data(), B.V.size(), nullptr, &O1, &Res), SBR_OK) << SBR_GetLastError();
        ASSERT_EQ(SBR_InsertVoxels(Two.get(), B.V.data(), B.V.size(), nullptr, &O2, &Res), SBR_OK) << SBR_GetLastError();
        EXPECT_EQ(Res.VoxelsChanged, Expect);
        ExpectValid(Two.get(), "round " + std::to_string(Round));
        ASSERT_EQ(Diff(Expand(Two.get()), G), "") << "round " << Round;
        Mirror.Sync(Two.get());
        Grid M(N, false, false);
        Mirror.Expand(M);
        ASSERT_EQ(Diff(M, G), "") << "round " << Round << ": the change list";
        sbr_scene_stats S1{}, S2{};
        ASSERT_EQ(SBR_GetSceneStats(One.get(), &S1), SBR_OK);
        ASSERT_EQ(SBR_GetSceneStats(Two.get(), &S2), SBR_OK);
        // (Blocks of a few dozen slots, the _tiny builds: the walks' regions leave different ends.)
        EXPECT_LE(S2.Blocks, S1.Blocks + (SVO_ENTRIES_PER_BLOCK >= 4096 ? 0u : 4u)) << "round " << Round;
        ASSERT_EQ(SBR_DeleteVoxels(Two.get(), B.V.data(), B.V.size(), &O2, &Res), SBR_OK) << SBR_GetLastError();
        RefDelete(G, B);
        ExpectValid(Two.get(), "delete, round " + std::to_string(Round));
        ASSERT_EQ(Diff(Expand(Two.get()), G), "") << "delete, round " << Round;
    }
}

} // namespace

namespace {

uint64_t TotalBytes(const sbr_svo* S)
{
    sbr_scene_stats St{};
    EXPECT_EQ(SBR_GetSceneStats(S, &St), SBR_OK);
    return St.TotalBytes;
}

// Large batches with colours and normals inserted and deleted again and again on a coloured
// scene: the voxels as the grid's, and the bytes bounded, never more than the same single-voxel
// calls leave (the reference, run beside it), nor growing from round to round.
TEST(Batch, RepeatedColouredBatchesKeepTheBytesOfTheSingleCalls)
{
    const uint32_t D = 7;
    const int N = 1 << D;
    ScenePtr A = Shell(D, true), B = Shell(D, true);
    ASSERT_TRUE(A && B);
    Grid G = Expand(A.get());
    uint64_t R = 23;
    Batch Bt = RandomBatch(R, 20000, 0, N);
    for (sbrv3& Nm : Bt.N)
        if (Nm.X == 0 && Nm.Y == 0 && Nm.Z == 0) Nm = sbrv3{0, 0, 1};
    const sbr_voxel_values Vals = ValuesOf(Bt, true, true);
    uint64_t FirstInsert = 0, FirstDelete = 0;
    for (int Round = 0; Round < 4; ++Round)
    {
        const std::string What = "round " + std::to_string(Round);
        sbr_batch_result Res{};
        ASSERT_EQ(SBR_InsertVoxels(A.get(), Bt.V.data(), Bt.V.size(), &Vals, nullptr, &Res), SBR_OK) << SBR_GetLastError();
        EXPECT_EQ(Res.VoxelsChanged, RefInsert(G, Bt, true, true)) << What;
        for (size_t I = 0; I < Bt.V.size(); ++I)
        {
            const sbr_voxel_attr VA{Bt.C[I], Bt.N[I]};
            ASSERT_EQ(SBR_InsertVoxel(B.get(), Bt.V[I], &VA), SBR_OK);
        }
        ExpectValid(A.get(), "insert, " + What);
        ASSERT_EQ(Diff(Expand(A.get()), G), "") << What;
        const uint64_t Ins = TotalBytes(A.get());
        EXPECT_LE(Ins, TotalBytes(B.get())) << "insert, " << What;
        if (!Round) FirstInsert = Ins;
        EXPECT_LE(Ins, FirstInsert + FirstInsert / 16) << "insert, " << What;
        ASSERT_EQ(SBR_DeleteVoxels(A.get(), Bt.V.data(), Bt.V.size(), nullptr, &Res), SBR_OK) << SBR_GetLastError();
        EXPECT_EQ(Res.VoxelsChanged, RefDelete(G, Bt)) << What;
        for (const sbr_ivec3& V : Bt.V) ASSERT_EQ(SBR_DeleteVoxel(B.get(), V), SBR_OK);
        ExpectValid(A.get(), "delete, " + What);
        ASSERT_EQ(Diff(Expand(A.get()), G), "") << What;
        const uint64_t Del = TotalBytes(A.get());
        EXPECT_LE(Del, TotalBytes(B.get())) << "delete, " << What;
        if (!Round) FirstDelete = Del;
        EXPECT_LE(Del, FirstDelete + FirstDelete / 16) << "delete, " << What;
    }
}

// A batch entry alone below a node (the one-code walk) that gives a node its eighth leaf: the node
// merges into a coarse leaf of its parent, as after the single insert; one that lands in a node
// with fewer leaves sets its bit.
TEST(Batch, OneEntryCompletesACoarseLeaf)
{
    ScenePtr S = Empty(6, false, false), Single = Empty(6, false, false);
    std::vector<sbr_ivec3> Seven;
    for (int I = 0; I < 7; ++I) Seven.push_back(sbr_ivec3{10 + (I & 1), 20 + (I >> 1 & 1), 30 + (I >> 2)});
    Seven.push_back(sbr_ivec3{50, 3, 3}); // elsewhere: the codes split at the root
    ASSERT_EQ(SBR_InsertVoxels(S.get(), Seven.data(), Seven.size(), nullptr, nullptr, nullptr), SBR_OK);
    std::vector<sbr_ivec3> More = {sbr_ivec3{11, 21, 31}, sbr_ivec3{40, 40, 40}, sbr_ivec3{50, 3, 2}};
    sbr_batch_result Res{};
    ASSERT_EQ(SBR_InsertVoxels(S.get(), More.data(), More.size(), nullptr, nullptr, &Res), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(Res.VoxelsChanged, 3u);
    for (std::vector<sbr_ivec3>* V : {&Seven, &More})
        for (const sbr_ivec3& C : *V) ASSERT_EQ(SBR_InsertVoxel(Single.get(), C, nullptr), SBR_OK);
    sbr_voxel_info Info{};
    ASSERT_EQ(SBR_QueryVoxel(S.get(), sbr_ivec3{10, 20, 30}, &Info), SBR_OK);
    EXPECT_TRUE(Info.Occupied);
    EXPECT_EQ(Info.Depth, 5u) << "the eight voxels are one coarse leaf";
    ExpectValid(S.get(), "merge");
    ASSERT_EQ(Diff(Expand(S.get()), Expand(Single.get())), "");
    sbr_scene_stats A{}, B{};
    ASSERT_EQ(SBR_GetSceneStats(S.get(), &A), SBR_OK);
    ASSERT_EQ(SBR_GetSceneStats(Single.get(), &B), SBR_OK);
    EXPECT_EQ(A.Leaves, B.Leaves);
    EXPECT_EQ(A.Nodes, B.Nodes);
}

} // namespace
