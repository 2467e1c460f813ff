// Error paths of the public API: every function with null handles, null out-pointers and values
// outside their documented ranges returns the documented code and leaves a message naming the
// function; successful calls clear the message. Also: the validator finds corrupted trees.
#include "sabre/sabre.h"
#include "core/error.h"
#include "core/scene.h"
#include "test_scenes.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <thread>
#include <vector>

namespace {

const double kNaN = std::numeric_limits<double>::quiet_NaN();
const double kInf = std::numeric_limits<double>::infinity();

struct SceneDeleter
{
    void operator()(sbr_svo* S) const { SBR_DestroyScene(S); }
};
using ScenePtr = std::unique_ptr<sbr_svo, SceneDeleter>;

// The call failed with Want and left a message naming Function.
#define EXPECT_FAILS(Call, Want, Function)                                                                        \
    do                                                                                                            \
    {                                                                                                             \
        sbr_result R_ = (Call);                                                                                   \
        EXPECT_EQ(R_, Want) << #Call << ": " << SBR_ResultString(R_) << " (" << SBR_GetLastError() << ")";        \
        EXPECT_STRNE(SBR_GetLastError(), "") << #Call;                                                            \
        EXPECT_NE(std::strstr(SBR_GetLastError(), Function), nullptr)                                             \
            << #Call << ": the message does not name " << Function << ": " << SBR_GetLastError();                 \
    } while (0)

// The call succeeded and the message is empty again.
#define EXPECT_SUCCEEDS(Call)                                                                                     \
    do                                                                                                            \
    {                                                                                                             \
        sbr_result R_ = (Call);                                                                                   \
        EXPECT_EQ(R_, SBR_OK) << #Call << ": " << SBR_GetLastError();                                             \
        EXPECT_STREQ(SBR_GetLastError(), "") << #Call << " succeeded but did not clear the error";                \
    } while (0)

sbr_scene_desc BoxDesc(const sbr_box_params* B, uint32_t Depth)
{
    sbr_scene_desc D{};
    D.MaxDepth = Depth;
    D.Shape = SBR_BoxSampler(B);
    D.Threads = 1;
    return D;
}

ScenePtr MakeScene(uint32_t Depth = 4)
{
    static sbr_box_params B{{1, 1, 1}, {3, 5, 2}, {0, 0, 0}};
    sbr_scene_desc D = BoxDesc(&B, Depth);
    sbr_svo* S = nullptr;
    EXPECT_EQ(SBR_CreateScene(&D, &S), SBR_OK) << SBR_GetLastError();
    return ScenePtr(S);
}

// A failure first, so that clearing is observable.
void SetSomeError()
{
    EXPECT_NE(SBR_ValidateScene(nullptr), SBR_OK);
    ASSERT_STRNE(SBR_GetLastError(), "");
}

// ---- results, version ---------------------------------------------------------------------

TEST(Errors, ResultStrings)
{
    const struct
    {
        sbr_result R;
        const char* Name;
    } Codes[] = {
        {SBR_OK, "SBR_OK"},
        {SBR_ERROR_INVALID_ARGUMENT, "SBR_ERROR_INVALID_ARGUMENT"},
        {SBR_ERROR_NULL_POINTER, "SBR_ERROR_NULL_POINTER"},
        {SBR_ERROR_OUT_OF_MEMORY, "SBR_ERROR_OUT_OF_MEMORY"},
        {SBR_ERROR_OUT_OF_RANGE, "SBR_ERROR_OUT_OF_RANGE"},
        {SBR_ERROR_IO, "SBR_ERROR_IO"},
        {SBR_ERROR_CORRUPT, "SBR_ERROR_CORRUPT"},
        {SBR_ERROR_UNSUPPORTED, "SBR_ERROR_UNSUPPORTED"},
        {SBR_ERROR_CANCELLED, "SBR_ERROR_CANCELLED"},
        {SBR_ERROR_INTERNAL, "SBR_ERROR_INTERNAL"},
    };
    for (const auto& C : Codes)
    {
        ASSERT_NE(SBR_ResultString(C.R), nullptr);
        EXPECT_STREQ(SBR_ResultString(C.R), C.Name);
    }
    // Codes outside the enum still get a constant, non-empty string.
    for (int V : {-1, 10, 99, 1 << 30})
    {
        const char* S = SBR_ResultString(sbr_result(V));
        ASSERT_NE(S, nullptr);
        EXPECT_STRNE(S, "");
        for (const auto& C : Codes) EXPECT_STRNE(S, C.Name) << V;
    }
    EXPECT_EQ(SBR_GetVersion(), uint32_t(SABRE_VERSION));
}

// A message wrapped by a caller that names the same function keeps the name once.
TEST(Errors, WrappedMessagesNameTheFunctionOnce)
{
    EXPECT_STREQ(sbr::WithoutPrefix("SBR_CreateScene: out of memory", "SBR_CreateScene"), "out of memory");
    EXPECT_STREQ(sbr::WithoutPrefix("SBR_CreateSceneFromVoxels: x", "SBR_CreateScene"), "SBR_CreateSceneFromVoxels: x");
    EXPECT_STREQ(sbr::WithoutPrefix("SBR_CreateScene", "SBR_CreateScene"), "SBR_CreateScene");
    EXPECT_STREQ(sbr::WithoutPrefix("SBR_CreateScene:x", "SBR_CreateScene"), "SBR_CreateScene:x");
    EXPECT_STREQ(sbr::WithoutPrefix("", "SBR_CreateScene"), "");
    sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: cell 3 overlaps cell 2", "SBR_ImportGLBFile");
    const std::string Inner = sbr::WithoutPrefix(SBR_GetLastError(), "SBR_ImportGLBFile");
    sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: %s: %s", "SBR_ImportGLBFile", "a.glb", Inner.c_str());
    EXPECT_STREQ(SBR_GetLastError(), "SBR_ImportGLBFile: a.glb: cell 3 overlaps cell 2");
    // Wrapping the last message itself, without a copy: the new message holds the old one whole.
    sbr::Fail(SBR_ERROR_OUT_OF_MEMORY, "SBR_LoadScene: out of memory");
    sbr::Fail(SBR_ERROR_OUT_OF_MEMORY, "SBR_WorldQueryVoxel: %s", SBR_GetLastError());
    EXPECT_STREQ(SBR_GetLastError(), "SBR_WorldQueryVoxel: SBR_LoadScene: out of memory");
    sbr::ClearError();
}

TEST(Errors, LastErrorIsPerThread)
{
    EXPECT_SUCCEEDS(SBR_GetSceneInfo(MakeScene().get(), std::make_unique<sbr_scene_info>().get()));
    std::string Other;
    std::thread T([&] {
        SBR_ValidateScene(nullptr);
        Other = SBR_GetLastError();
    });
    T.join();
    EXPECT_NE(Other.find("SBR_ValidateScene"), std::string::npos);
    EXPECT_STREQ(SBR_GetLastError(), "") << "another thread's failure is visible here";
}

// ---- construction --------------------------------------------------------------------------

void ExpectCreateFails(const sbr_scene_desc& D, sbr_result Want, const char* What)
{
    SCOPED_TRACE(What);
    sbr_svo* S = reinterpret_cast<sbr_svo*>(uintptr_t(0x10));
    EXPECT_FAILS(SBR_CreateScene(&D, &S), Want, "SBR_CreateScene");
    EXPECT_EQ(S, nullptr) << "on failure *OutScene must be NULL";
}

void* DummyAlloc(size_t Size, size_t, void*) { return std::malloc(Size); }
void DummyFree(void* P, size_t, void*) { std::free(P); }

TEST(Errors, CreateScene)
{
    sbr_box_params B{{0, 0, 0}, {2, 2, 2}, {0, 0, 0}};
    const sbr_scene_desc Good = BoxDesc(&B, 4);
    sbr_svo* S = reinterpret_cast<sbr_svo*>(uintptr_t(0x10));
    EXPECT_FAILS(SBR_CreateScene(nullptr, &S), SBR_ERROR_NULL_POINTER, "SBR_CreateScene");
    EXPECT_EQ(S, nullptr);
    EXPECT_FAILS(SBR_CreateScene(&Good, nullptr), SBR_ERROR_NULL_POINTER, "SBR_CreateScene");

    sbr_scene_desc D = Good;
    D.MaxDepth = 0;
    ExpectCreateFails(D, SBR_ERROR_INVALID_ARGUMENT, "MaxDepth 0");
    D.MaxDepth = SBR_MAX_DEPTH + 1;
    ExpectCreateFails(D, SBR_ERROR_INVALID_ARGUMENT, "MaxDepth 21");
    D.MaxDepth = 0xFFFFFFFFu;
    ExpectCreateFails(D, SBR_ERROR_INVALID_ARGUMENT, "MaxDepth 2^32-1");

    D = Good;
    D.ScaleExponent = SBR_MIN_SCALE_EXPONENT - 1;
    ExpectCreateFails(D, SBR_ERROR_INVALID_ARGUMENT, "ScaleExponent -65");
    D.ScaleExponent = SBR_MAX_SCALE_EXPONENT + 1;
    ExpectCreateFails(D, SBR_ERROR_INVALID_ARGUMENT, "ScaleExponent 65");
    D.ScaleExponent = INT32_MIN;
    ExpectCreateFails(D, SBR_ERROR_INVALID_ARGUMENT, "ScaleExponent INT32_MIN");

    D = Good;
    D.Shape.SamplerFn = nullptr;
    ExpectCreateFails(D, SBR_ERROR_NULL_POINTER, "null SamplerFn");
    D.Shape = sbr_shape_sampler{};
    ExpectCreateFails(D, SBR_ERROR_NULL_POINTER, "zero shape sampler");

    for (int A = 0; A < 3; ++A)
        for (double Bad : {kNaN, kInf, -kInf})
        {
            D = Good;
            (A == 0 ? D.Origin.X : A == 1 ? D.Origin.Y : D.Origin.Z) = Bad;
            ExpectCreateFails(D, SBR_ERROR_INVALID_ARGUMENT, "non-finite origin");
        }

    for (double Bad : {-1.0, -1e-300, kNaN, kInf, -kInf})
    {
        D = Good;
        D.VoxelSize = Bad;
        ExpectCreateFails(D, SBR_ERROR_INVALID_ARGUMENT, "bad VoxelSize");
    }

    D = Good;
    D.Allocator.Alloc = DummyAlloc;
    ExpectCreateFails(D, SBR_ERROR_INVALID_ARGUMENT, "Alloc without Free");
    D = Good;
    D.Allocator.Free = DummyFree;
    ExpectCreateFails(D, SBR_ERROR_INVALID_ARGUMENT, "Free without Alloc");

    // The documented ranges' ends are accepted, and success clears the error.
    for (uint32_t Depth : {1u, uint32_t(SBR_MAX_DEPTH)})
        for (int32_t E : {SBR_MIN_SCALE_EXPONENT, 0, SBR_MAX_SCALE_EXPONENT})
        {
            D = Good;
            D.MaxDepth = Depth;
            D.ScaleExponent = E;
            D.Allocator = sbr_allocator{DummyAlloc, DummyFree, nullptr};
            SetSomeError();
            sbr_svo* Ok = nullptr;
            EXPECT_SUCCEEDS(SBR_CreateScene(&D, &Ok));
            ASSERT_NE(Ok, nullptr);
            sbr_scene_info I{};
            EXPECT_SUCCEEDS(SBR_GetSceneInfo(Ok, &I));
            EXPECT_EQ(I.MaxDepth, Depth);
            EXPECT_EQ(I.ScaleExponent, E);
            EXPECT_EQ(I.VoxelSize, std::ldexp(1.0, E - int32_t(Depth))) << "zero VoxelSize: the scale bias";
            SBR_DestroyScene(Ok);
        }
}

void ExpectVoxelsFail(const sbr_voxel_list_desc& D, sbr_result Want, const char* What)
{
    SCOPED_TRACE(What);
    sbr_svo* S = reinterpret_cast<sbr_svo*>(uintptr_t(0x10));
    EXPECT_FAILS(SBR_CreateSceneFromVoxels(&D, &S), Want, "SBR_CreateSceneFromVoxels");
    EXPECT_EQ(S, nullptr) << "on failure *OutScene must be NULL";
}

TEST(Errors, CreateSceneFromVoxels)
{
    const uint64_t Codes[3] = {SBR_MortonEncode(sbr_ivec3{1, 2, 3}), SBR_MortonEncode(sbr_ivec3{4, 0, 0}),
                               SBR_MortonEncode(sbr_ivec3{7, 7, 7})};
    sbr_voxel_list_desc Good{};
    Good.MaxDepth = 3;
    Good.Codes = Codes;
    Good.Count = 3;
    Good.Threads = 1;
    const char* F = "SBR_CreateSceneFromVoxels";
    sbr_svo* S = reinterpret_cast<sbr_svo*>(uintptr_t(0x10));
    EXPECT_FAILS(SBR_CreateSceneFromVoxels(nullptr, &S), SBR_ERROR_NULL_POINTER, F);
    EXPECT_EQ(S, nullptr);
    EXPECT_FAILS(SBR_CreateSceneFromVoxels(&Good, nullptr), SBR_ERROR_NULL_POINTER, F);

    sbr_voxel_list_desc D = Good;
    D.MaxDepth = 0;
    ExpectVoxelsFail(D, SBR_ERROR_INVALID_ARGUMENT, "MaxDepth 0");
    D.MaxDepth = SBR_MAX_DEPTH + 1;
    ExpectVoxelsFail(D, SBR_ERROR_INVALID_ARGUMENT, "MaxDepth 21");
    D = Good;
    D.ScaleExponent = SBR_MAX_SCALE_EXPONENT + 1;
    ExpectVoxelsFail(D, SBR_ERROR_INVALID_ARGUMENT, "ScaleExponent 65");
    D.ScaleExponent = SBR_MIN_SCALE_EXPONENT - 1;
    ExpectVoxelsFail(D, SBR_ERROR_INVALID_ARGUMENT, "ScaleExponent -65");
    D = Good;
    D.Origin.Z = kNaN;
    ExpectVoxelsFail(D, SBR_ERROR_INVALID_ARGUMENT, "NaN origin");
    D = Good;
    D.VoxelSize = -2;
    ExpectVoxelsFail(D, SBR_ERROR_INVALID_ARGUMENT, "negative VoxelSize");
    D = Good;
    D.Allocator.Free = DummyFree;
    ExpectVoxelsFail(D, SBR_ERROR_INVALID_ARGUMENT, "Free without Alloc");
    D = Good;
    D.Codes = nullptr;
    ExpectVoxelsFail(D, SBR_ERROR_NULL_POINTER, "Codes NULL with Count > 0");

    // A code outside the scene: 8^MaxDepth and beyond.
    const uint64_t Outside[2] = {Codes[0], uint64_t(1) << (3 * 3)};
    D = Good;
    D.Codes = Outside;
    D.Count = 2;
    ExpectVoxelsFail(D, SBR_ERROR_OUT_OF_RANGE, "code 8^MaxDepth");
    D.Sorted = 1;
    ExpectVoxelsFail(D, SBR_ERROR_OUT_OF_RANGE, "code 8^MaxDepth, sorted");
    const uint64_t Huge[1] = {~uint64_t(0)};
    D = Good;
    D.MaxDepth = SBR_MAX_DEPTH;
    D.Codes = Huge;
    D.Count = 1;
    ExpectVoxelsFail(D, SBR_ERROR_OUT_OF_RANGE, "code 2^64-1 at depth 20");

    // Sorted promised but not kept: a duplicate, and a decrease.
    const uint64_t Dup[3] = {Codes[0], Codes[1], Codes[1]};
    const uint64_t Down[3] = {Codes[0], Codes[2], Codes[1]};
    D = Good;
    D.Sorted = 1;
    D.Codes = Dup;
    ExpectVoxelsFail(D, SBR_ERROR_INVALID_ARGUMENT, "Sorted with a duplicate");
    D.Codes = Down;
    ExpectVoxelsFail(D, SBR_ERROR_INVALID_ARGUMENT, "Sorted but decreasing");

    // Valid: unsorted with duplicates, sorted, and empty (Codes may be NULL when Count is 0).
    for (int Case = 0; Case < 3; ++Case)
    {
        D = Good;
        if (Case == 0) D.Codes = Down;
        if (Case == 1) D.Sorted = 1;
        if (Case == 2)
        {
            D.Codes = nullptr;
            D.Count = 0;
        }
        SetSomeError();
        sbr_svo* Ok = nullptr;
        EXPECT_SUCCEEDS(SBR_CreateSceneFromVoxels(&D, &Ok));
        ASSERT_NE(Ok, nullptr);
        sbr_scene_stats St{};
        EXPECT_SUCCEEDS(SBR_GetSceneStats(Ok, &St));
        EXPECT_EQ(St.Voxels, Case == 2 ? 0u : 3u) << "case " << Case;
        EXPECT_SUCCEEDS(SBR_ValidateScene(Ok));
        SBR_DestroyScene(Ok);
    }
}

TEST(Errors, DestroyNullIsHarmless)
{
    SetSomeError();
    SBR_DestroyScene(nullptr);
    SBR_DestroyScene(nullptr);
    ScenePtr S = MakeScene();
    EXPECT_TRUE(S);
}

// ---- scene information ----------------------------------------------------------------------

TEST(Errors, InfoStatsValidate)
{
    ScenePtr S = MakeScene();
    ASSERT_TRUE(S);
    sbr_scene_info I{};
    sbr_scene_stats St{};
    EXPECT_FAILS(SBR_GetSceneInfo(nullptr, &I), SBR_ERROR_NULL_POINTER, "SBR_GetSceneInfo");
    EXPECT_FAILS(SBR_GetSceneInfo(S.get(), nullptr), SBR_ERROR_NULL_POINTER, "SBR_GetSceneInfo");
    EXPECT_FAILS(SBR_GetSceneStats(nullptr, &St), SBR_ERROR_NULL_POINTER, "SBR_GetSceneStats");
    EXPECT_FAILS(SBR_GetSceneStats(S.get(), nullptr), SBR_ERROR_NULL_POINTER, "SBR_GetSceneStats");
    EXPECT_FAILS(SBR_ValidateScene(nullptr), SBR_ERROR_NULL_POINTER, "SBR_ValidateScene");

    SetSomeError();
    EXPECT_SUCCEEDS(SBR_GetSceneInfo(S.get(), &I));
    SetSomeError();
    EXPECT_SUCCEEDS(SBR_GetSceneStats(S.get(), &St));
    SetSomeError();
    EXPECT_SUCCEEDS(SBR_ValidateScene(S.get()));
    EXPECT_EQ(St.Voxels, 2u * 4u * 1u);
    EXPECT_EQ(I.EntriesPerBlock, uint32_t(SVO_ENTRIES_PER_BLOCK));
}

TEST(Errors, SceneInfoReportsTheDescription)
{
    sbr_sphere_params P{};
    P.Centre = sbr_dvec3{8, 8, 8};
    P.Radius = 5;
    sbr_scene_desc D{};
    D.MaxDepth = 4;
    D.ScaleExponent = 3;
    D.Shape = SBR_SolidSphereSampler(&P);
    D.Colour = SBR_SphereColourSampler(&P);
    D.Origin = sbr_dvec3{-1.5, 2.25, 1e6};
    D.VoxelSize = 0.125;
    sbr_svo* S = nullptr;
    ASSERT_EQ(SBR_CreateScene(&D, &S), SBR_OK) << SBR_GetLastError();
    ScenePtr Own(S);
    sbr_scene_info I{};
    ASSERT_EQ(SBR_GetSceneInfo(S, &I), SBR_OK);
    EXPECT_EQ(I.MaxDepth, 4u);
    EXPECT_EQ(I.ScaleExponent, 3);
    EXPECT_EQ(I.Origin.X, -1.5);
    EXPECT_EQ(I.Origin.Y, 2.25);
    EXPECT_EQ(I.Origin.Z, 1e6);
    EXPECT_EQ(I.VoxelSize, 0.125);
    EXPECT_EQ(I.HasColour, 1u);
    EXPECT_EQ(I.HasNormal, 0u);
}

// ---- point queries ----------------------------------------------------------------------------

TEST(Errors, QueryVoxel)
{
    for (uint32_t Depth : {1u, 4u, 20u})
    {
        ScenePtr S = MakeScene(Depth);
        ASSERT_TRUE(S);
        const int32_t N = int32_t(1) << Depth;
        sbr_voxel_info I{};
        EXPECT_FAILS(SBR_QueryVoxel(nullptr, sbr_ivec3{0, 0, 0}, &I), SBR_ERROR_NULL_POINTER, "SBR_QueryVoxel");
        EXPECT_FAILS(SBR_QueryVoxel(S.get(), sbr_ivec3{0, 0, 0}, nullptr), SBR_ERROR_NULL_POINTER, "SBR_QueryVoxel");
        for (int A = 0; A < 3; ++A)
            for (int32_t Bad : {-1, N, N + 1, INT32_MIN, INT32_MAX})
            {
                sbr_ivec3 V{0, 0, 0};
                (A == 0 ? V.X : A == 1 ? V.Y : V.Z) = Bad;
                EXPECT_FAILS(SBR_QueryVoxel(S.get(), V, &I), SBR_ERROR_OUT_OF_RANGE, "SBR_QueryVoxel");
            }
        SetSomeError();
        EXPECT_SUCCEEDS(SBR_QueryVoxel(S.get(), sbr_ivec3{N - 1, N - 1, N - 1}, &I));
        EXPECT_SUCCEEDS(SBR_QueryVoxel(S.get(), sbr_ivec3{0, 0, 0}, &I));
        EXPECT_EQ(I.Occupied, 0u);
    }
}

TEST(Errors, WorldToVoxel)
{
    sbr_box_params B{{0, 0, 0}, {1, 1, 1}, {0, 0, 0}};
    sbr_scene_desc D = BoxDesc(&B, 5);
    D.Origin = sbr_dvec3{-2, 10, 0.5};
    D.VoxelSize = 0.25;
    sbr_svo* Raw = nullptr;
    ASSERT_EQ(SBR_CreateScene(&D, &Raw), SBR_OK) << SBR_GetLastError();
    ScenePtr S(Raw);
    const double Side = 32 * 0.25;
    sbr_ivec3 V{};
    EXPECT_FAILS(SBR_WorldToVoxel(nullptr, sbr_dvec3{0, 0, 0}, &V), SBR_ERROR_NULL_POINTER, "SBR_WorldToVoxel");
    EXPECT_FAILS(SBR_WorldToVoxel(S.get(), sbr_dvec3{0, 10, 1}, nullptr), SBR_ERROR_NULL_POINTER, "SBR_WorldToVoxel");
    for (int A = 0; A < 3; ++A)
        for (double Bad : {kNaN, kInf, -kInf})
        {
            sbr_dvec3 P{-1, 11, 1};
            (A == 0 ? P.X : A == 1 ? P.Y : P.Z) = Bad;
            EXPECT_FAILS(SBR_WorldToVoxel(S.get(), P, &V), SBR_ERROR_INVALID_ARGUMENT, "SBR_WorldToVoxel");
        }
    const double Lo[3] = {-2, 10, 0.5};
    for (int A = 0; A < 3; ++A)
        for (double Off : {-1e-9, -0.25, Side, Side + 1, 1e300, -1e300})
        {
            double P[3] = {-1, 11, 1};
            P[A] = Lo[A] + Off;
            EXPECT_FAILS(SBR_WorldToVoxel(S.get(), sbr_dvec3{P[0], P[1], P[2]}, &V), SBR_ERROR_OUT_OF_RANGE,
                         "SBR_WorldToVoxel");
        }
    SetSomeError();
    EXPECT_SUCCEEDS(SBR_WorldToVoxel(S.get(), sbr_dvec3{-2, 10, 0.5}, &V));
    EXPECT_EQ(V.X, 0);
    EXPECT_EQ(V.Y, 0);
    EXPECT_EQ(V.Z, 0);
    EXPECT_SUCCEEDS(SBR_WorldToVoxel(S.get(), sbr_dvec3{-2 + Side - 1e-9, 10 + 0.3, 0.5 + 7.9}, &V));
    EXPECT_EQ(V.X, 31);
    EXPECT_EQ(V.Y, 1);
    EXPECT_EQ(V.Z, 31);
}

// ---- rays ------------------------------------------------------------------------------------

TEST(Errors, CastRay)
{
    ScenePtr S = MakeScene(4);
    ASSERT_TRUE(S);
    const sbr_ray Good{{-0.5, 0.125, 0.09}, {1, 0, 0}, 0, 0};
    sbr_ray_hit H{};
    EXPECT_FAILS(SBR_CastRay(nullptr, &Good, &H), SBR_ERROR_NULL_POINTER, "SBR_CastRay");
    EXPECT_FAILS(SBR_CastRay(S.get(), nullptr, &H), SBR_ERROR_NULL_POINTER, "SBR_CastRay");
    EXPECT_FAILS(SBR_CastRay(S.get(), &Good, nullptr), SBR_ERROR_NULL_POINTER, "SBR_CastRay");

    sbr_ray R = Good;
    R.Dir = sbr_dvec3{0, 0, 0};
    EXPECT_FAILS(SBR_CastRay(S.get(), &R, &H), SBR_ERROR_INVALID_ARGUMENT, "SBR_CastRay");
    for (int A = 0; A < 3; ++A)
        for (double Bad : {kNaN, kInf})
        {
            R = Good;
            (A == 0 ? R.Dir.X : A == 1 ? R.Dir.Y : R.Dir.Z) = Bad;
            EXPECT_FAILS(SBR_CastRay(S.get(), &R, &H), SBR_ERROR_INVALID_ARGUMENT, "SBR_CastRay");
            R = Good;
            (A == 0 ? R.Origin.X : A == 1 ? R.Origin.Y : R.Origin.Z) = Bad;
            EXPECT_FAILS(SBR_CastRay(S.get(), &R, &H), SBR_ERROR_INVALID_ARGUMENT, "SBR_CastRay");
        }
    for (double Bad : {-1.0, kNaN, kInf})
    {
        R = Good;
        R.MaxDistance = Bad;
        EXPECT_FAILS(SBR_CastRay(S.get(), &R, &H), SBR_ERROR_INVALID_ARGUMENT, "SBR_CastRay");
        R = Good;
        R.LodFactor = Bad;
        EXPECT_FAILS(SBR_CastRay(S.get(), &R, &H), SBR_ERROR_INVALID_ARGUMENT, "SBR_CastRay");
    }
    SetSomeError();
    EXPECT_SUCCEEDS(SBR_CastRay(S.get(), &Good, &H));
    // A denormal but non-zero direction is a direction.
    R = Good;
    R.Dir = sbr_dvec3{1e-300, 0, 0};
    EXPECT_SUCCEEDS(SBR_CastRay(S.get(), &R, &H));
}

TEST(Errors, NearestSlots)
{
    ScenePtr S = MakeScene(4);
    ASSERT_TRUE(S);
    using Fn = sbr_result (*)(const sbr_svo*, sbr_dvec3, sbr_dvec3, uint32_t*, sbr_ivec3*);
    const struct
    {
        Fn F;
        const char* Name;
    } Fns[] = {{SBR_GetNearestLeafSlot, "SBR_GetNearestLeafSlot"}, {SBR_GetNearestFreeSlot, "SBR_GetNearestFreeSlot"}};
    const sbr_dvec3 O{-0.5, 0.125, 0.09}, Dir{1, 0, 0};
    for (const auto& F : Fns)
    {
        SCOPED_TRACE(F.Name);
        uint32_t Found = 7;
        sbr_ivec3 V{};
        EXPECT_FAILS(F.F(nullptr, O, Dir, &Found, &V), SBR_ERROR_NULL_POINTER, F.Name);
        EXPECT_FAILS(F.F(S.get(), O, Dir, nullptr, &V), SBR_ERROR_NULL_POINTER, F.Name);
        EXPECT_FAILS(F.F(S.get(), O, Dir, &Found, nullptr), SBR_ERROR_NULL_POINTER, F.Name);
        EXPECT_FAILS(F.F(S.get(), O, sbr_dvec3{0, 0, 0}, &Found, &V), SBR_ERROR_INVALID_ARGUMENT, F.Name);
        EXPECT_FAILS(F.F(S.get(), O, sbr_dvec3{kNaN, 1, 0}, &Found, &V), SBR_ERROR_INVALID_ARGUMENT, F.Name);
        EXPECT_FAILS(F.F(S.get(), O, sbr_dvec3{0, -kInf, 0}, &Found, &V), SBR_ERROR_INVALID_ARGUMENT, F.Name);
        EXPECT_FAILS(F.F(S.get(), sbr_dvec3{kNaN, 0, 0}, Dir, &Found, &V), SBR_ERROR_INVALID_ARGUMENT, F.Name);
        SetSomeError();
        EXPECT_SUCCEEDS(F.F(S.get(), O, Dir, &Found, &V));
    }
}

// ---- views, images ------------------------------------------------------------------------------

TEST(Errors, LookAt)
{
    sbr_view_data V{};
    const sbr_dvec3 Eye{2, 1, -1}, Target{0.5, 0.5, 0.5}, Up{0, 1, 0};
    EXPECT_FAILS(SBR_LookAt(nullptr, Eye, Target, Up), SBR_ERROR_NULL_POINTER, "SBR_LookAt");
    EXPECT_FAILS(SBR_LookAt(&V, Eye, Eye, Up), SBR_ERROR_INVALID_ARGUMENT, "SBR_LookAt");
    EXPECT_FAILS(SBR_LookAt(&V, Eye, Target, sbr_dvec3{0, 0, 0}), SBR_ERROR_INVALID_ARGUMENT, "SBR_LookAt");
    EXPECT_FAILS(SBR_LookAt(&V, sbr_dvec3{0, 0, 0}, sbr_dvec3{0, 5, 0}, Up), SBR_ERROR_INVALID_ARGUMENT, "SBR_LookAt");
    EXPECT_FAILS(SBR_LookAt(&V, sbr_dvec3{kNaN, 0, 0}, Target, Up), SBR_ERROR_INVALID_ARGUMENT, "SBR_LookAt");
    EXPECT_FAILS(SBR_LookAt(&V, Eye, sbr_dvec3{0, kInf, 0}, Up), SBR_ERROR_INVALID_ARGUMENT, "SBR_LookAt");
    EXPECT_FAILS(SBR_LookAt(&V, Eye, Target, sbr_dvec3{0, 0, kNaN}), SBR_ERROR_INVALID_ARGUMENT, "SBR_LookAt");
    SetSomeError();
    EXPECT_SUCCEEDS(SBR_LookAt(&V, Eye, Target, Up));
}

TEST(Errors, RenderImageCPU)
{
    ScenePtr S = MakeScene(4);
    ASSERT_TRUE(S);
    sbr_view_data Good{};
    ASSERT_EQ(SBR_LookAt(&Good, sbr_dvec3{2, 1.5, -1}, sbr_dvec3{0.5, 0.5, 0.5}, sbr_dvec3{0, 1, 0}), SBR_OK);
    Good.Width = 8;
    Good.Height = 6;
    std::vector<uint8_t> Px(4 * 8 * 6);
    sbr_render_options O{};
    O.Threads = 1;
    const char* F = "SBR_RenderImageCPU";
    EXPECT_FAILS(SBR_RenderImageCPU(nullptr, &Good, &O, Px.data(), nullptr, nullptr), SBR_ERROR_NULL_POINTER, F);
    EXPECT_FAILS(SBR_RenderImageCPU(S.get(), nullptr, &O, Px.data(), nullptr, nullptr), SBR_ERROR_NULL_POINTER, F);
    EXPECT_FAILS(SBR_RenderImageCPU(S.get(), &Good, &O, nullptr, nullptr, nullptr), SBR_ERROR_NULL_POINTER, F);

    sbr_view_data V = Good;
    V.Width = 0;
    EXPECT_FAILS(SBR_RenderImageCPU(S.get(), &V, &O, Px.data(), nullptr, nullptr), SBR_ERROR_INVALID_ARGUMENT, F);
    V = Good;
    V.Height = 0;
    EXPECT_FAILS(SBR_RenderImageCPU(S.get(), &V, &O, Px.data(), nullptr, nullptr), SBR_ERROR_INVALID_ARGUMENT, F);
    V = Good;
    V.Width = V.Height = 0x10000u * 2; // 2^34 pixels
    EXPECT_FAILS(SBR_RenderImageCPU(S.get(), &V, &O, Px.data(), nullptr, nullptr), SBR_ERROR_INVALID_ARGUMENT, F);
    V = Good;
    V.Position.Y = kNaN;
    EXPECT_FAILS(SBR_RenderImageCPU(S.get(), &V, &O, Px.data(), nullptr, nullptr), SBR_ERROR_INVALID_ARGUMENT, F);
    V = Good;
    V.Forward = sbr_dvec3{0, 0, 0};
    EXPECT_FAILS(SBR_RenderImageCPU(S.get(), &V, &O, Px.data(), nullptr, nullptr), SBR_ERROR_INVALID_ARGUMENT, F);
    V = Good;
    V.Right = sbr_dvec3{kNaN, 0, 0};
    EXPECT_FAILS(SBR_RenderImageCPU(S.get(), &V, &O, Px.data(), nullptr, nullptr), SBR_ERROR_INVALID_ARGUMENT, F);
    for (double Fov : {-0.5, 3.2, kNaN})
    {
        V = Good;
        V.FovY = Fov;
        EXPECT_FAILS(SBR_RenderImageCPU(S.get(), &V, &O, Px.data(), nullptr, nullptr), SBR_ERROR_INVALID_ARGUMENT, F);
    }
    sbr_render_options Bad = O;
    Bad.Shading = sbr_shading(7);
    EXPECT_FAILS(SBR_RenderImageCPU(S.get(), &Good, &Bad, Px.data(), nullptr, nullptr), SBR_ERROR_INVALID_ARGUMENT, F);
    Bad = O;
    Bad.LodPixels = -1;
    EXPECT_FAILS(SBR_RenderImageCPU(S.get(), &Good, &Bad, Px.data(), nullptr, nullptr), SBR_ERROR_INVALID_ARGUMENT, F);
    Bad = O;
    Bad.LightDir = sbrv3{0, NAN, 0};
    EXPECT_FAILS(SBR_RenderImageCPU(S.get(), &Good, &Bad, Px.data(), nullptr, nullptr), SBR_ERROR_INVALID_ARGUMENT, F);

    SetSomeError();
    sbr_render_stats St{};
    EXPECT_SUCCEEDS(SBR_RenderImageCPU(S.get(), &Good, &O, Px.data(), nullptr, &St));
    EXPECT_EQ(St.Rays, 48u);
    EXPECT_SUCCEEDS(SBR_RenderImageCPU(S.get(), &Good, nullptr, Px.data(), nullptr, nullptr)); // Options is optional
}

TEST(Errors, WritePNG)
{
    const uint8_t Px[4 * 2 * 2] = {255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255, 255, 255, 255, 255, 255};
    const char* F = "SBR_WritePNG";
    const std::string Good = sbr_test::OutputFile("errors_test_2x2.png");
    EXPECT_FAILS(SBR_WritePNG(nullptr, Px, 2, 2), SBR_ERROR_NULL_POINTER, F);
    EXPECT_FAILS(SBR_WritePNG(Good.c_str(), nullptr, 2, 2), SBR_ERROR_NULL_POINTER, F);
    EXPECT_FAILS(SBR_WritePNG("", Px, 2, 2), SBR_ERROR_INVALID_ARGUMENT, F);
    EXPECT_FAILS(SBR_WritePNG(Good.c_str(), Px, 0, 2), SBR_ERROR_INVALID_ARGUMENT, F);
    EXPECT_FAILS(SBR_WritePNG(Good.c_str(), Px, 2, 0), SBR_ERROR_INVALID_ARGUMENT, F);
    EXPECT_FAILS(SBR_WritePNG("/nonexistent-sabre-dir/x/y.png", Px, 2, 2), SBR_ERROR_IO, F);
    SetSomeError();
    EXPECT_SUCCEEDS(SBR_WritePNG(Good.c_str(), Px, 2, 2));
}

// ---- the validator finds corrupted trees -------------------------------------------------------

struct Located
{
    sbr::NodeRef Ref;
    uint32_t Level;
};

void Collect(const sbr_svo& S, sbr::NodeRef R, uint32_t Level, std::vector<Located>& Out)
{
    Out.push_back(Located{R, Level});
    uint32_t N = S.Node(R);
    for (uint32_t I = 0; I < 8; ++I)
        if (sbr::NonLeafMask(N) >> I & 1u) Collect(S, S.Child(R, I), Level + 1, Out);
}

uint32_t& Word(sbr_svo& S, sbr::NodeRef R) { return S.Blocks[R.Blk]->Entries[R.Slot]; }

void ExpectCorrupt(sbr_svo& S, const char* What)
{
    SCOPED_TRACE(What);
    EXPECT_FAILS(SBR_ValidateScene(&S), SBR_ERROR_CORRUPT, "SBR_ValidateScene");
    sbr_scene_stats St{};
    EXPECT_FAILS(SBR_GetSceneStats(&S, &St), SBR_ERROR_CORRUPT, "SBR_GetSceneStats");
}

TEST(Errors, ValidatorFindsCorruption)
{
    const uint32_t D = 5;
    sbr_sphere_params P{};
    P.Centre = sbr_dvec3{16, 16, 16};
    P.Radius = 13;
    sbr_scene_desc Dc{};
    Dc.MaxDepth = D;
    Dc.Shape = SBR_SphereShellSampler(&P);
    Dc.Colour = SBR_SphereColourSampler(&P);
    Dc.Threads = 1;
    sbr_svo* Raw = nullptr;
    ASSERT_EQ(SBR_CreateScene(&Dc, &Raw), SBR_OK) << SBR_GetLastError();
    ScenePtr Own(Raw);
    sbr_svo& S = *Raw;
    ASSERT_EQ(SBR_ValidateScene(&S), SBR_OK);
    std::vector<Located> Nodes;
    Collect(S, S.Root, 0, Nodes);

    // A leaf bit outside the occupied mask.
    for (const Located& L : Nodes)
    {
        uint32_t& W = Word(S, L.Ref);
        uint32_t Free = ~sbr::OccupiedMask(W) & 0xFFu;
        if (!Free) continue;
        uint32_t Saved = W;
        W |= Free & (0u - Free); // lowest free octant as a leaf
        ExpectCorrupt(S, "leaf bit outside the occupied mask");
        W = Saved;
        break;
    }
    EXPECT_EQ(SBR_ValidateScene(&S), SBR_OK) << SBR_GetLastError();

    // A stored node that is empty.
    for (const Located& L : Nodes)
    {
        if (L.Level == 0) continue;
        uint32_t& W = Word(S, L.Ref);
        if (sbr::NonLeafMask(W)) continue;
        uint32_t Saved = W;
        W = 0;
        ExpectCorrupt(S, "empty stored node");
        W = Saved;
        break;
    }
    EXPECT_EQ(SBR_ValidateScene(&S), SBR_OK) << SBR_GetLastError();

    // Non-leaf children at the deepest level.
    for (const Located& L : Nodes)
    {
        if (L.Level + 1 != D) continue;
        uint32_t& W = Word(S, L.Ref);
        uint32_t Saved = W;
        W &= ~(W & SBR_NODE_LEAF_MASK & (0u - (W & SBR_NODE_LEAF_MASK))); // drop the lowest leaf bit
        ExpectCorrupt(S, "non-leaf child at the deepest level");
        W = Saved;
        break;
    }
    EXPECT_EQ(SBR_ValidateScene(&S), SBR_OK) << SBR_GetLastError();

    // Child pointers: past the used slots, to a far pointer that does not exist, through a far
    // pointer to a block that does not exist, and back to the node itself (a cycle).
    const Located* Inner = nullptr;
    for (const Located& L : Nodes)
        if (L.Level >= 1 && sbr::NonLeafMask(Word(S, L.Ref)) && !sbr::IsFar(Word(S, L.Ref))) Inner = &L;
    ASSERT_NE(Inner, nullptr);
    {
        uint32_t& W = Word(S, Inner->Ref);
        const uint32_t Saved = W;
        const uint32_t Used = S.Blocks[Inner->Ref.Blk]->NextFreeSlot;
        W = sbr::MakeNode(sbr::LeafMask(Saved), sbr::OccupiedMask(Saved), Used, false);
        ExpectCorrupt(S, "children past the used slots");
        W = sbr::MakeNode(sbr::LeafMask(Saved), sbr::OccupiedMask(Saved),
                          uint32_t(S.Blocks[Inner->Ref.Blk]->FarPtrs.size()), true);
        ExpectCorrupt(S, "far pointer index out of range");
        auto& Far = S.Blocks[Inner->Ref.Blk]->FarPtrs;
        Far.push_back(sbr::FarPtr{uint32_t(S.Blocks.size()), 0});
        ExpectCorrupt(S, "far pointer to a missing block");
        Far.back() = sbr::FarPtr{Inner->Ref.Blk, S.Blocks[Inner->Ref.Blk]->NextFreeSlot};
        ExpectCorrupt(S, "far pointer past the used slots");
        Far.pop_back();
        if (Inner->Ref.Slot + uint32_t(sbr::PopCount(sbr::NonLeafMask(Saved))) <= Used)
        {
            W = sbr::MakeNode(sbr::LeafMask(Saved), sbr::OccupiedMask(Saved), Inner->Ref.Slot, false);
            ExpectCorrupt(S, "a node that is its own child");
        }
        W = Saved;
    }
    EXPECT_EQ(SBR_ValidateScene(&S), SBR_OK) << SBR_GetLastError();

    // The root outside the blocks.
    const sbr::NodeRef Root = S.Root;
    S.Root.Slot = S.Blocks[Root.Blk]->NextFreeSlot;
    ExpectCorrupt(S, "root past the used slots");
    S.Root = sbr::NodeRef{uint32_t(S.Blocks.size()), 0};
    ExpectCorrupt(S, "root in a missing block");
    S.Root = Root;

    // An attribute run past the block's records.
    {
        auto& Base = S.Blocks[Root.Blk]->GroupBase;
        ASSERT_GT(Base.size(), Root.Slot / 8);
        const uint32_t Saved = Base[Root.Slot / 8];
        Base[Root.Slot / 8] = uint32_t(S.Blocks[Root.Blk]->Records().size());
        ExpectCorrupt(S, "attribute run out of range");
        Base[Root.Slot / 8] = Saved;
    }
    SetSomeError();
    EXPECT_SUCCEEDS(SBR_ValidateScene(&S));
}

} // namespace
