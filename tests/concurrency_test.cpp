// Thread safety (docs/RELIABILITY.md, the thread-safety notes at the top of sabre.h): read-only
// calls on one scene from several threads at once, and several scenes built, queried and destroyed
// concurrently. Every thread's results must equal the single-threaded ones. Run under
// ThreadSanitizer by scripts/ci_tsan.sh (which builds only this test and the library); in the
// ordinary build it checks the results.
#include "sabre/sabre.h"

#include <gtest/gtest.h>

#include "test_scenes.h"

#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <thread>
#include <vector>

namespace {

constexpr int kThreads = 4;

using Scene = sbr_test::SceneHandle;

sbr_terrain_params Terrain(uint32_t Depth)
{
    sbr_terrain_params T{};
    T.SceneSize = 1u << Depth;
    T.Seed = 7;
    return T;
}

// Progress fractions of one build, appended without a lock: the library calls the callback from
// the calling thread only (ThreadSanitizer would report calls from two threads at once here).
int RecordFraction(double Fraction, void* UserData)
{
    static_cast<std::vector<double>*>(UserData)->push_back(Fraction);
    return 0;
}

sbr_result BuildTerrain(const sbr_terrain_params& T, uint32_t Depth, uint32_t Threads, sbr_svo** Out,
                        std::vector<double>* Fractions = nullptr)
{
    sbr_scene_desc D{};
    if (Fractions)
    {
        D.Progress = RecordFraction;
        D.ProgressUserData = Fractions;
    }
    D.MaxDepth = Depth;
    D.Shape = SBR_TerrainSampler(&T);
    D.Colour = SBR_TerrainColourSampler(&T);
    D.Normal = SBR_TerrainNormalSampler(&T);
    D.Threads = Threads;
    return SBR_CreateScene(&D, Out);
}

// What one reader computes: a hash over voxel queries, stats, info, occupied bounds, ray casts,
// slot queries and world-to-voxel conversions. Deterministic, so every thread must get the same value.
uint64_t ReadEverything(const sbr_svo* S, uint32_t Depth, uint32_t Seed)
{
    uint64_t H = 1469598103934665603ull;
    auto Mix = [&H](uint64_t V) {
        H ^= V;
        H *= 1099511628211ull;
    };
    const int32_t N = int32_t(1) << Depth;
    sbr_scene_info Info{};
    Mix(SBR_GetSceneInfo(S, &Info));
    Mix(Info.MaxDepth);
    sbr_scene_stats St{};
    Mix(SBR_GetSceneStats(S, &St));
    Mix(St.Voxels ^ St.Nodes << 1 ^ St.TotalBytes << 2);
    sbr_occupied_bounds B{};
    Mix(SBR_GetOccupiedBounds(S, &B));
    Mix(uint64_t(uint32_t(B.VoxelMin.X)) ^ uint64_t(uint32_t(B.VoxelMax.Y)) << 21 ^ uint64_t(uint32_t(B.VoxelMax.Z)) << 42);
    uint32_t X = Seed * 2654435761u + 1;
    auto Next = [&X] {
        X ^= X << 13;
        X ^= X >> 17;
        X ^= X << 5;
        return X;
    };
    for (int I = 0; I < 4000; ++I)
    {
        sbr_voxel_info V{};
        sbr_ivec3 P{int32_t(Next() % N), int32_t(Next() % N), int32_t(Next() % N)};
        Mix(SBR_QueryVoxel(S, P, &V));
        Mix(V.Occupied | uint64_t(V.Depth) << 1 | uint64_t(V.Colour) << 8);
    }
    for (int I = 0; I < 2000; ++I)
    {
        sbr_ray R{};
        R.Origin = sbr_dvec3{0.5 + 0.8 * std::cos(I * 0.37), 0.9, 0.5 + 0.8 * std::sin(I * 0.37)};
        R.Dir = sbr_dvec3{0.5 - R.Origin.X + 0.1 * std::sin(I * 1.3), -0.7, 0.5 - R.Origin.Z};
        R.LodFactor = (I % 3 == 0) ? 0.002 : 0.0;
        sbr_ray_hit Hit{};
        Mix(SBR_CastRay(S, &R, &Hit));
        Mix(Hit.Hit | uint64_t(Hit.Depth) << 1 | uint64_t(uint32_t(Hit.Voxel.X)) << 8 | uint64_t(Hit.Colour) << 32);
        uint32_t Found = 0;
        sbr_ivec3 Vx{};
        Mix(SBR_GetNearestLeafSlot(S, R.Origin, R.Dir, &Found, &Vx));
        Mix(Found ? uint64_t(uint32_t(Vx.X)) | uint64_t(uint32_t(Vx.Y)) << 21 | uint64_t(uint32_t(Vx.Z)) << 42 : 1);
        Mix(SBR_GetNearestFreeSlot(S, R.Origin, R.Dir, &Found, &Vx));
        Mix(Found ? uint64_t(uint32_t(Vx.X)) | uint64_t(uint32_t(Vx.Y)) << 21 | uint64_t(uint32_t(Vx.Z)) << 42 : 1);
        sbr_ivec3 W{};
        Mix(SBR_WorldToVoxel(S, sbr_dvec3{R.Origin.X * 0.9, 0.3, R.Origin.Z * 0.9}, &W));
        Mix(uint64_t(uint32_t(W.X)) ^ uint64_t(uint32_t(W.Z)) << 20);
    }
    Mix(SBR_ValidateScene(S));
    return H;
}

std::vector<uint8_t> Render(const sbr_svo* S, uint32_t Threads, uint32_t Shadows)
{
    sbr_view_data V{};
    V.Width = 64;
    V.Height = 40;
    SBR_LookAt(&V, sbr_dvec3{-0.38, 0.82, -0.48}, sbr_dvec3{0.5, 0.14, 0.5}, sbr_dvec3{0, 1, 0});
    sbr_render_options O{};
    O.Threads = Threads;
    O.Shadows = Shadows;
    std::vector<uint8_t> Rgba(4u * V.Width * V.Height);
    if (SBR_RenderImageCPU(S, &V, &O, Rgba.data(), nullptr, nullptr) != SBR_OK) Rgba.clear();
    return Rgba;
}

// Starts Fn(i) on kThreads threads at once (a barrier) and joins them.
template <typename F> void OnThreads(int Count, F&& Fn)
{
    std::atomic<int> Ready{0};
    std::vector<std::thread> T;
    for (int I = 0; I < Count; ++I)
        T.emplace_back([&, I] {
            Ready.fetch_add(1);
            while (Ready.load() < Count) std::this_thread::yield();
            Fn(I);
        });
    for (auto& Th : T) Th.join();
}

TEST(Concurrency, ReadOnlyCallsOnOneScene)
{
    const uint32_t Depth = 7;
    sbr_terrain_params T = Terrain(Depth);
    Scene S;
    ASSERT_EQ(BuildTerrain(T, Depth, 2, &S.S), SBR_OK) << SBR_GetLastError();
    std::vector<uint64_t> Want(kThreads);
    for (int I = 0; I < kThreads; ++I) Want[size_t(I)] = ReadEverything(S.S, Depth, uint32_t(I));
    std::vector<uint64_t> Got(kThreads);
    OnThreads(kThreads, [&](int I) {
        // Two rounds each, so readers overlap for a while.
        uint64_t A = ReadEverything(S.S, Depth, uint32_t(I));
        uint64_t B = ReadEverything(S.S, Depth, uint32_t(I));
        Got[size_t(I)] = A == B ? A : 0;
    });
    for (int I = 0; I < kThreads; ++I) EXPECT_EQ(Got[size_t(I)], Want[size_t(I)]) << "thread " << I;
}

TEST(Concurrency, RenderCPUFromSeveralThreads)
{
    const uint32_t Depth = 7;
    sbr_terrain_params T = Terrain(Depth);
    Scene S;
    ASSERT_EQ(BuildTerrain(T, Depth, 2, &S.S), SBR_OK) << SBR_GetLastError();
    const std::vector<uint8_t> Want = Render(S.S, 1, 1);
    ASSERT_FALSE(Want.empty()) << SBR_GetLastError();
    std::vector<std::vector<uint8_t>> Got(kThreads);
    // Each render itself uses 1 or 2 worker threads; mixed with queries on other threads.
    OnThreads(kThreads, [&](int I) {
        if (I == kThreads - 1)
        {
            Got[size_t(I)] = Want;
            ReadEverything(S.S, Depth, 99);
            return;
        }
        Got[size_t(I)] = Render(S.S, 1 + uint32_t(I % 2), 1);
    });
    for (int I = 0; I < kThreads; ++I) EXPECT_TRUE(Got[size_t(I)] == Want) << "thread " << I << " rendered differently";
}

TEST(Concurrency, ScenesBuiltConcurrently)
{
    // Several scenes built at once (each with 1 or 2 worker threads), then read and destroyed on
    // their threads; each must equal the same scene built alone.
    const uint32_t Depth = 6;
    std::vector<uint64_t> Want(kThreads);
    std::vector<sbr_terrain_params> Params(kThreads);
    for (int I = 0; I < kThreads; ++I)
    {
        Params[size_t(I)] = Terrain(Depth);
        Params[size_t(I)].Seed = uint32_t(100 + I);
        Scene S;
        ASSERT_EQ(BuildTerrain(Params[size_t(I)], Depth, 1, &S.S), SBR_OK) << SBR_GetLastError();
        Want[size_t(I)] = ReadEverything(S.S, Depth, 5);
    }
    std::vector<uint64_t> Got(kThreads);
    std::vector<std::vector<double>> Fractions(kThreads); // of the second round (progress reported)
    OnThreads(kThreads, [&](int I) {
        for (int Round = 0; Round < 2; ++Round)
        {
            sbr_svo* S = nullptr;
            if (BuildTerrain(Params[size_t(I)], Depth, 1 + uint32_t((I + Round) % 2), &S,
                             Round == 1 ? &Fractions[size_t(I)] : nullptr) != SBR_OK)
                return;
            Got[size_t(I)] = ReadEverything(S, Depth, 5);
            SBR_DestroyScene(S);
        }
    });
    for (int I = 0; I < kThreads; ++I)
    {
        EXPECT_EQ(Got[size_t(I)], Want[size_t(I)]) << "scene " << I;
        ASSERT_GE(Fractions[size_t(I)].size(), 3u) << "scene " << I;
        EXPECT_EQ(Fractions[size_t(I)].front(), 0.0) << "scene " << I;
        EXPECT_EQ(Fractions[size_t(I)].back(), 1.0) << "scene " << I;
    }

    // The same with voxel lists.
    std::vector<uint64_t> Codes;
    for (uint64_t C = 0; C < (uint64_t(1) << (3 * Depth)); C += 7) Codes.push_back(C);
    OnThreads(kThreads, [&](int I) {
        sbr_voxel_list_desc D{};
        D.MaxDepth = Depth;
        D.Codes = Codes.data();
        D.Count = Codes.size();
        D.Sorted = uint32_t(I % 2);
        D.Threads = 1 + uint32_t(I % 2);
        sbr_svo* S = nullptr;
        ASSERT_EQ(SBR_CreateSceneFromVoxels(&D, &S), SBR_OK) << SBR_GetLastError();
        sbr_scene_stats St{};
        EXPECT_EQ(SBR_GetSceneStats(S, &St), SBR_OK);
        EXPECT_EQ(St.Voxels, Codes.size());
        SBR_DestroyScene(S);
    });
}

#if __has_include("edit/edit.h")
TEST(Concurrency, ReadersOnAnEditedScene)
{
    // Edits are exclusive; once they are done, the edited scene (free lists, edit state) is read
    // concurrently like any other, SBR_GetEditStats and SBR_GetBlockData included.
    const uint32_t Depth = 6;
    sbr_empty_scene_desc E{};
    E.MaxDepth = Depth;
    E.HasColour = 1;
    E.HasNormal = 1;
    Scene S;
    ASSERT_EQ(SBR_CreateEmptyScene(&E, &S.S), SBR_OK) << SBR_GetLastError();
    for (int I = 0; I < 3000; ++I)
    {
        sbr_voxel_attr A{};
        A.Colour = 0xFF000000u | uint32_t(I * 2654435761u);
        sbr_ivec3 P{(I * 7) % 64, (I * 13) % 40, (I * 29) % 64};
        ASSERT_EQ(I % 5 == 4 ? SBR_DeleteVoxel(S.S, P) : SBR_InsertVoxel(S.S, P, &A), SBR_OK) << SBR_GetLastError();
    }
    sbr_brush B{};
    B.Shape = SBR_BRUSH_SPHERE;
    B.Centre = sbr_dvec3{30.25, 20.25, 30.25};
    B.Radius = 9.3;
    ASSERT_EQ(SBR_ApplyBrush(S.S, &B, nullptr), SBR_OK) << SBR_GetLastError();
    const uint64_t Want = ReadEverything(S.S, Depth, 3);
    std::vector<uint64_t> Got(kThreads);
    OnThreads(kThreads, [&](int I) {
        sbr_edit_stats St{};
        uint64_t H = ReadEverything(S.S, Depth, 3);
        if (SBR_GetEditStats(S.S, &St) != SBR_OK) H = 0;
        sbr_block_data Bd{};
        if (SBR_GetBlockData(S.S, 0, &Bd) != SBR_OK || !Bd.Nodes) H = 1;
        Got[size_t(I)] = H;
    });
    for (int I = 0; I < kThreads; ++I) EXPECT_EQ(Got[size_t(I)], Want) << "thread " << I;
}

TEST(Concurrency, FirstAttributeEditWeighsOnWorkerThreads)
{
    // The first edit of a large attribute scene fills the node weights on worker threads (each
    // subtree its own nodes); under ThreadSanitizer any shared write there is reported.
    sbr_sphere_params P;
    Scene S;
    ASSERT_EQ(sbr_test::CreateShell(9, true, P, &S.S), SBR_OK) << SBR_GetLastError();
    const sbr_voxel_attr A{0xFF10E040u, sbrv3{0, 0, 0}};
    ASSERT_EQ(SBR_InsertVoxel(S.S, sbr_ivec3{256, 256, 256}, &A), SBR_OK) << SBR_GetLastError();
    sbr_voxel_info I{};
    ASSERT_EQ(SBR_QueryVoxel(S.S, sbr_ivec3{256, 256, 256}, &I), SBR_OK);
    EXPECT_TRUE(I.Occupied);
    EXPECT_EQ(SBR_ValidateScene(S.S), SBR_OK) << SBR_GetLastError();
}
#endif

TEST(Concurrency, ErrorMessagesArePerThread)
{
    // SBR_GetLastError is thread-local: a failure on one thread never shows on another.
    OnThreads(kThreads, [&](int I) {
        for (int K = 0; K < 200; ++K)
        {
            if (I % 2)
            {
                EXPECT_EQ(SBR_GetSceneStats(nullptr, nullptr), SBR_ERROR_NULL_POINTER);
                EXPECT_NE(SBR_GetLastError()[0], '\0');
            }
            else
            {
                EXPECT_EQ(SBR_MortonDecode(SBR_MortonEncode(sbr_ivec3{K, 2 * K, 3})).Y, 2 * K);
                EXPECT_EQ(std::strlen(SBR_GetLastError()), 0u) << "another thread's message leaked in";
            }
        }
    });
}

} // namespace
