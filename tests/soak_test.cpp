// Soak test (docs/RELIABILITY.md): SABRE_SOAK_EDITS random edits (default 1 million; the
// soak_long target, label slow, does 10 million) on a 512^3 scene with colours: single-voxel
// inserts and deletes, sphere and box brushes that add, remove and paint, against a hashed
// reference (Morton code -> colour). Every edit's result and every brush's changed-voxel count is
// checked; every SABRE_SOAK_CHECK_EVERY edits the scene is validated and every reference voxel
// queried (plus random empty ones), then compacted, and its memory is compared with a fresh build
// of the same voxels: it must stay bounded.
// With scene files in the tree (src/io), every compaction is followed by a save/load round trip
// through memory, checked against the reference, and editing continues on the loaded copy.
#include "sabre/sabre.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <string>
#include <unordered_map>
#include <vector>

#ifndef SABRE_SOAK_EDITS
#define SABRE_SOAK_EDITS 1000000
#endif
#ifndef SABRE_SOAK_CHECK_EVERY
#define SABRE_SOAK_CHECK_EVERY 100000
#endif

#if __has_include("edit/edit.h")
#define SABRE_SOAK_HAVE_EDITS 1
#else
#define SABRE_SOAK_HAVE_EDITS 0
#endif

namespace {

#if SABRE_SOAK_HAVE_EDITS

constexpr uint32_t kDepth = 9;
constexpr int32_t kN = 1 << kDepth;

// Occupied voxels: code -> colour, and a dense list of codes for picking one at random.
struct Reference
{
    struct Entry
    {
        uint32_t Colour;
        uint32_t Index; // in Codes
    };
    std::unordered_map<uint64_t, Entry> Map;
    std::vector<uint64_t> Codes;

    bool Has(uint64_t C) const { return Map.count(C) != 0; }
    // Returns whether occupancy changed.
    bool Set(uint64_t C, uint32_t Colour)
    {
        auto It = Map.find(C);
        if (It != Map.end())
        {
            It->second.Colour = Colour;
            return false;
        }
        Map.emplace(C, Entry{Colour, uint32_t(Codes.size())});
        Codes.push_back(C);
        return true;
    }
    bool Clear(uint64_t C)
    {
        auto It = Map.find(C);
        if (It == Map.end()) return false;
        uint32_t I = It->second.Index;
        Map.erase(It);
        if (I + 1 != Codes.size())
        {
            Codes[I] = Codes.back();
            Map[Codes[I]].Index = I;
        }
        Codes.pop_back();
        return true;
    }
};

uint32_t Opaque(uint32_t C) { return C | 0xFF000000u; } // never 0 (which would mean white)

struct Soak
{
    sbr_svo* S = nullptr;
    Reference Ref;
    std::mt19937_64 Rng{0x5AB4Eull};
    uint64_t Singles = 0, Brushes = 0, BrushVoxels = 0, Compactions = 0, Checks = 0, RoundTrips = 0;
    uint64_t MaxBytes = 0, MaxVoxels = 0;
    double WorstRatio = 0; // scene bytes after compaction / a fresh build's bytes

    ~Soak() { SBR_DestroyScene(S); }

    uint32_t U(uint32_t N) { return uint32_t(Rng() % N); }

    // Where edits go: uniformly over the scene, or in one of a few hot spots where they pile up,
    // merge into coarse leaves and split again.
    sbr_ivec3 Pick()
    {
        static const sbr_ivec3 Hot[4] = {{40, 40, 40}, {300, 20, 480}, {255, 256, 257}, {500, 500, 8}};
        if (U(4) == 0) return sbr_ivec3{int32_t(U(kN)), int32_t(U(kN)), int32_t(U(kN))};
        const sbr_ivec3 H = Hot[U(4)];
        auto Clamp = [](int32_t V) { return V < 0 ? 0 : V >= kN ? kN - 1 : V; };
        return sbr_ivec3{Clamp(H.X + int32_t(U(24)) - 12), Clamp(H.Y + int32_t(U(24)) - 12), Clamp(H.Z + int32_t(U(24)) - 12)};
    }

    void SingleEdit()
    {
        ++Singles;
        // Keep the population bounded: delete an existing voxel more often as it grows.
        const bool Grow = Ref.Codes.size() < 20000 || U(100) < 45;
        if (Grow || Ref.Codes.empty())
        {
            sbr_ivec3 P = Pick();
            sbr_voxel_attr A{};
            A.Colour = Opaque(uint32_t(Rng()) & (U(3) ? 0xFFu : 0xFFFFFFu)); // few colours: merges happen
            ASSERT_EQ(SBR_InsertVoxel(S, P, &A), SBR_OK) << SBR_GetLastError();
            Ref.Set(SBR_MortonEncode(P), A.Colour);
        }
        else
        {
            sbr_ivec3 P = U(8) ? SBR_MortonDecode(Ref.Codes[U(uint32_t(Ref.Codes.size()))]) : Pick();
            ASSERT_EQ(SBR_DeleteVoxel(S, P), SBR_OK) << SBR_GetLastError();
            Ref.Clear(SBR_MortonEncode(P));
        }
    }

    void BrushEdit()
    {
        ++Brushes;
        sbr_brush B{};
        B.Shape = U(2) ? SBR_BRUSH_SPHERE : SBR_BRUSH_BOX;
        uint32_t Op = U(10);
        B.Op = Op < 4 ? SBR_BRUSH_ADD : Op < 8 ? SBR_BRUSH_REMOVE : SBR_BRUSH_PAINT;
        if (B.Op == SBR_BRUSH_ADD && Ref.Codes.size() > 60000) B.Op = SBR_BRUSH_REMOVE;
        sbr_ivec3 C = Pick();
        // Centres at +0.25 and sizes at k + 0.3 / k + 0.5: no voxel centre lies on the boundary.
        B.Centre = sbr_dvec3{C.X + 0.25, C.Y + 0.25, C.Z + 0.25};
        const int32_t K = 1 + int32_t(U(5));
        B.Radius = K + 0.3;
        B.HalfExtent = sbr_dvec3{double(1 + U(4)) + 0.5, double(1 + U(4)) + 0.5, double(1 + U(4)) + 0.5};
        B.Colour = Opaque(uint32_t(Rng()) & 0xFFu);
        uint64_t Changed = ~0ull;
        ASSERT_EQ(SBR_ApplyBrush(S, &B, &Changed), SBR_OK) << SBR_GetLastError();
        // The same on the reference.
        const double Ext[3] = {B.Shape == SBR_BRUSH_SPHERE ? B.Radius : B.HalfExtent.X,
                               B.Shape == SBR_BRUSH_SPHERE ? B.Radius : B.HalfExtent.Y,
                               B.Shape == SBR_BRUSH_SPHERE ? B.Radius : B.HalfExtent.Z};
        const double Ctr[3] = {B.Centre.X, B.Centre.Y, B.Centre.Z};
        int32_t Lo[3], Hi[3];
        for (int A = 0; A < 3; ++A)
        {
            Lo[A] = std::max(0, int32_t(std::floor(Ctr[A] - Ext[A] - 1)));
            Hi[A] = std::min(kN - 1, int32_t(std::ceil(Ctr[A] + Ext[A] + 1)));
        }
        uint64_t Want = 0;
        for (int32_t Z = Lo[2]; Z <= Hi[2]; ++Z)
            for (int32_t Y = Lo[1]; Y <= Hi[1]; ++Y)
                for (int32_t X = Lo[0]; X <= Hi[0]; ++X)
                {
                    const double D[3] = {X + 0.5 - Ctr[0], Y + 0.5 - Ctr[1], Z + 0.5 - Ctr[2]};
                    bool In = B.Shape == SBR_BRUSH_SPHERE
                                  ? D[0] * D[0] + D[1] * D[1] + D[2] * D[2] <= B.Radius * B.Radius
                                  : std::fabs(D[0]) <= Ext[0] && std::fabs(D[1]) <= Ext[1] && std::fabs(D[2]) <= Ext[2];
                    if (!In) continue;
                    ++BrushVoxels;
                    uint64_t Code = SBR_MortonEncode(sbr_ivec3{X, Y, Z});
                    if (B.Op == SBR_BRUSH_ADD)
                        Want += Ref.Set(Code, B.Colour);
                    else if (B.Op == SBR_BRUSH_REMOVE)
                        Want += Ref.Clear(Code);
                    else if (Ref.Has(Code))
                        Ref.Set(Code, B.Colour);
                }
        if (B.Op != SBR_BRUSH_PAINT) { ASSERT_EQ(Changed, Want) << "brush changed-voxel count, op " << int(B.Op); }
    }

    // Every reference voxel is in the scene with its colour, some random others are empty, the
    // counts agree and the validator passes.
    void Check(uint64_t Done)
    {
        ++Checks;
        ASSERT_EQ(SBR_ValidateScene(S), SBR_OK) << "after " << Done << " edits: " << SBR_GetLastError();
        sbr_scene_stats St{};
        ASSERT_EQ(SBR_GetSceneStats(S, &St), SBR_OK);
        ASSERT_EQ(St.Voxels, Ref.Codes.size()) << "after " << Done << " edits";
        for (uint64_t Code : Ref.Codes)
        {
            sbr_voxel_info I{};
            ASSERT_EQ(SBR_QueryVoxel(S, SBR_MortonDecode(Code), &I), SBR_OK);
            ASSERT_TRUE(I.Occupied) << "lost voxel after " << Done << " edits";
            ASSERT_EQ(I.Colour, Ref.Map[Code].Colour) << "wrong colour after " << Done << " edits";
        }
        for (int K = 0; K < 20000; ++K)
        {
            sbr_ivec3 P = K % 2 ? Pick() : sbr_ivec3{int32_t(U(kN)), int32_t(U(kN)), int32_t(U(kN))};
            sbr_voxel_info I{};
            ASSERT_EQ(SBR_QueryVoxel(S, P, &I), SBR_OK);
            ASSERT_EQ(bool(I.Occupied), Ref.Has(SBR_MortonEncode(P))) << "after " << Done << " edits";
        }
        MaxVoxels = std::max<uint64_t>(MaxVoxels, Ref.Codes.size());
    }

    // Compaction brings memory back to what a fresh build of the same voxels needs.
    void CompactAndMeasure(uint64_t Done)
    {
        sbr_scene_stats Before{};
        SBR_GetSceneStats(S, &Before);
        MaxBytes = std::max<uint64_t>(MaxBytes, Before.TotalBytes);
        ASSERT_EQ(SBR_CompactScene(S), SBR_OK) << SBR_GetLastError();
        ++Compactions;
        ASSERT_EQ(SBR_ValidateScene(S), SBR_OK) << SBR_GetLastError();
        sbr_scene_stats After{};
        SBR_GetSceneStats(S, &After);
        ASSERT_EQ(After.Voxels, Ref.Codes.size());

        std::vector<uint64_t> Codes(Ref.Codes);
        std::sort(Codes.begin(), Codes.end());
        std::vector<uint32_t> Cols(Codes.size());
        for (size_t I = 0; I < Codes.size(); ++I) Cols[I] = Ref.Map[Codes[I]].Colour;
        sbr_voxel_list_desc D{};
        D.MaxDepth = kDepth;
        D.Codes = Codes.data();
        D.Count = Codes.size();
        D.Colours = Cols.data();
        D.Sorted = 1;
        sbr_svo* Fresh = nullptr;
        ASSERT_EQ(SBR_CreateSceneFromVoxels(&D, &Fresh), SBR_OK) << SBR_GetLastError();
        sbr_scene_stats F{};
        SBR_GetSceneStats(Fresh, &F);
        SBR_DestroyScene(Fresh);
        ASSERT_EQ(F.Voxels, After.Voxels);
        const double Ratio = double(After.TotalBytes) / double(F.TotalBytes);
        WorstRatio = std::max(WorstRatio, Ratio);
        // Edited scenes keep per-slot weights and edit bookkeeping a fresh build lacks: allow 2x.
        ASSERT_LE(After.TotalBytes, 2 * F.TotalBytes + (1u << 20))
            << "after " << Done << " edits and a compaction the scene holds " << After.TotalBytes
            << " bytes, a fresh build of the same voxels " << F.TotalBytes;
        sbr_edit_stats E{};
        ASSERT_EQ(SBR_GetEditStats(S, &E), SBR_OK);
        ASSERT_EQ(E.WastedSlots, 0u) << "compaction left orphaned slots";
    }

    // Scene files (when src/io is in the tree): save to memory, load, check the loaded copy
    // against the reference, and continue editing the loaded copy.
    void RoundTrip(uint64_t Done)
    {
#if __has_include("io/io_internal.h")
        size_t Size = 0;
        ASSERT_EQ(SBR_SaveSceneToMemory(S, nullptr, 0, &Size), SBR_OK) << SBR_GetLastError();
        std::vector<uint8_t> File(Size);
        ASSERT_EQ(SBR_SaveSceneToMemory(S, File.data(), File.size(), &Size), SBR_OK) << SBR_GetLastError();
        sbr_svo* L = nullptr;
        ASSERT_EQ(SBR_LoadSceneFromMemory(File.data(), File.size(), nullptr, &L), SBR_OK)
            << "after " << Done << " edits: " << SBR_GetLastError();
        SBR_DestroyScene(S);
        S = L;
        ++RoundTrips;
        Check(Done);
#else
        (void)Done;
#endif
    }
};

TEST(Soak, RandomEditsAgainstHashedReference)
{
    const uint64_t Edits = SABRE_SOAK_EDITS;
    Soak K;
    sbr_empty_scene_desc D{};
    D.MaxDepth = kDepth;
    D.HasColour = 1;
    ASSERT_EQ(SBR_CreateEmptyScene(&D, &K.S), SBR_OK) << SBR_GetLastError();
    const auto T0 = std::chrono::steady_clock::now();
    for (uint64_t I = 1; I <= Edits; ++I)
    {
        if (K.U(64) == 0)
            K.BrushEdit();
        else
            K.SingleEdit();
        if (::testing::Test::HasFatalFailure()) return;
        if (I % SABRE_SOAK_CHECK_EVERY == 0 || I == Edits)
        {
            K.Check(I);
            if (::testing::Test::HasFatalFailure()) return;
            if (I % (2 * SABRE_SOAK_CHECK_EVERY) == 0 || I == Edits)
            {
                K.CompactAndMeasure(I);
                if (::testing::Test::HasFatalFailure()) return;
                K.Check(I);
                if (::testing::Test::HasFatalFailure()) return;
                K.RoundTrip(I);
                if (::testing::Test::HasFatalFailure()) return;
            }
        }
    }
    sbr_edit_stats E{};
    ASSERT_EQ(SBR_GetEditStats(K.S, &E), SBR_OK);
    const double Secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - T0).count();
    std::printf("[ soak ] %llu edits (%llu single-voxel, %llu brushes over %llu voxels) in %.1f s; %llu checks, "
                "%llu save/load round trips, %llu explicit + %llu total compactions; peak %llu voxels, peak %llu bytes before a compaction, "
                "worst compacted/fresh bytes %.2f\n",
                (unsigned long long)Edits, (unsigned long long)K.Singles, (unsigned long long)K.Brushes,
                (unsigned long long)K.BrushVoxels, Secs, (unsigned long long)K.Checks,
                (unsigned long long)K.RoundTrips, (unsigned long long)K.Compactions, (unsigned long long)E.Compactions,
                (unsigned long long)K.MaxVoxels, (unsigned long long)K.MaxBytes, K.WorstRatio);
    ::testing::Test::RecordProperty("edits", std::to_string(Edits));
}

#else

TEST(Soak, RandomEditsAgainstHashedReference)
{
    GTEST_SKIP() << "the edit module (src/edit, SBR_InsertVoxel and friends) is not in this tree yet";
}

#endif

} // namespace
