// Allocation-failure injection (docs/RELIABILITY.md): every allocation a call makes, through the
// scene's sbr_allocator hooks or through the global operator new (anything that bypasses the
// hooks: std::vector, std::thread, tinygltf, ...), is refused in turn, k = 0, 1, 2, ... until the
// call succeeds without a refusal. For every k the call must return SBR_OK or
// SBR_ERROR_OUT_OF_MEMORY (never crash, never another code), leave scenes that existed before the
// call valid and unchanged, and free everything it allocated: the hook allocator counts its bytes,
// the global operator new counts the blocks allocated during the call that are still live, and the
// sanitizer stage (scripts/ci_sanitize.sh) runs this under LeakSanitizer as well.
//
// Covered: SBR_CreateScene (sphere, box and terrain samplers, 1 and 2 threads),
// SBR_CreateSceneFromVoxels (sorted, unsorted with duplicates, attributes), SBR_RenderImageCPU,
// SBR_ImportGLBFile (a small mesh from ../shared/data/meshes, skipped without it) and, once the
// edit module is in the tree (src/edit/edit.h), SBR_CreateEmptyScene, SBR_InsertVoxel,
// SBR_DeleteVoxel, SBR_ApplyBrush (add, remove, paint), the batch edits (insert, delete, paint),
// SBR_CompactScene, SBR_CopyRegion and SBR_PasteRegion (every mode), and once scene files are in
// (src/io) SBR_LoadScene, SBR_LoadSceneFromMemory and SBR_SaveScene.
#include "sabre/sabre.h"
#include "test_scenes.h"

#include <gtest/gtest.h>

#include <dlfcn.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <new>
#include <random>
#include <string>
#include <vector>

#if __has_include("edit/edit.h")
#define SABRE_FAULTS_HAVE_EDITS 1
#else
#define SABRE_FAULTS_HAVE_EDITS 0
#endif

// ---- the injector: one allocation counter shared by the hooks and the global operator new ------
namespace {

struct Injector
{
    std::atomic<bool> Armed{false};
    std::atomic<bool> CountNew{true}; // false: refuse through the hooks only
    std::atomic<int64_t> Count{0};   // allocations seen while armed (hooks and operator new)
    std::atomic<int64_t> FailAt{-1}; // the index to refuse
    std::atomic<int64_t> Failed{0};  // refusals made
    std::atomic<int64_t> NewLive{0}; // operator new blocks allocated while armed, not yet deleted
    std::atomic<int64_t> NewSeen{0}; // operator new calls while armed (figures)
    // true: operator new counts (and refuses) only calls from this executable (the library is
    // linked statically), not from other modules: the GPU driver (Mesa, LLVM) allocates through
    // operator new too, and refusing those would test the driver, not Sabre.
    std::atomic<bool> OwnOnly{false};
};
Injector gInj;

bool Refuse()
{
    if (!gInj.Armed.load(std::memory_order_relaxed)) return false;
    int64_t I = gInj.Count.fetch_add(1, std::memory_order_relaxed);
    if (I == gInj.FailAt.load(std::memory_order_relaxed))
    {
        gInj.Failed.fetch_add(1, std::memory_order_relaxed);
        return true;
    }
    return false;
}

// Every global block carries a 16-byte header just below the pointer: where the malloc'd block
// starts and whether it was allocated while armed.
struct alignas(16) NewHeader
{
    uint32_t Magic;
    uint32_t Armed;
    uint64_t Offset; // user pointer - malloc'd pointer
};
static_assert(sizeof(NewHeader) == 16, "header is 16 bytes");
constexpr uint32_t kMagic = 0x5AB4EAD1u;

// Whether the code at Caller lies in this executable (not in a shared library).
bool OwnCode(void* Caller)
{
    static void* const Self = [] {
        Dl_info I{};
        return dladdr(reinterpret_cast<void*>(&OwnCode), &I) ? I.dli_fbase : nullptr;
    }();
    Dl_info I{};
    return dladdr(Caller, &I) && I.dli_fbase == Self;
}

void* RawNew(size_t Size, size_t Align, bool Throw, void* Caller)
{
    bool Armed = gInj.Armed.load(std::memory_order_relaxed);
    if (Armed && gInj.OwnOnly.load(std::memory_order_relaxed) && !OwnCode(Caller)) Armed = false;
    if (Armed && gInj.CountNew.load(std::memory_order_relaxed))
    {
        gInj.NewSeen.fetch_add(1, std::memory_order_relaxed);
        if (Refuse())
        {
            if (Throw) throw std::bad_alloc();
            return nullptr;
        }
    }
    if (Align < 16) Align = 16;
    size_t Total = Size + Align; // the header fits in the first Align bytes
    void* Base = Align == 16 ? std::malloc(Total) : std::aligned_alloc(Align, (Total + Align - 1) / Align * Align);
    if (!Base)
    {
        if (Throw) throw std::bad_alloc();
        return nullptr;
    }
    char* User = static_cast<char*>(Base) + Align;
    NewHeader* H = reinterpret_cast<NewHeader*>(User) - 1;
    H->Magic = kMagic;
    H->Armed = Armed ? 1u : 0u;
    H->Offset = uint64_t(Align);
    if (Armed) gInj.NewLive.fetch_add(1, std::memory_order_relaxed);
    return User;
}

void RawDelete(void* P) noexcept
{
    if (!P) return;
    NewHeader* H = static_cast<NewHeader*>(P) - 1;
    if (H->Magic != kMagic) std::abort(); // not from RawNew: a mismatched delete
    if (H->Armed) gInj.NewLive.fetch_sub(1, std::memory_order_relaxed);
    H->Magic = 0;
    std::free(static_cast<char*>(P) - H->Offset);
}

} // namespace

// Every replaceable form, so that no sanitizer runtime's own operator new is linked beside these.
void* operator new(size_t N) { return RawNew(N, 16, true, __builtin_return_address(0)); }
void* operator new[](size_t N) { return RawNew(N, 16, true, __builtin_return_address(0)); }
void* operator new(size_t N, const std::nothrow_t&) noexcept { return RawNew(N, 16, false, __builtin_return_address(0)); }
void* operator new[](size_t N, const std::nothrow_t&) noexcept { return RawNew(N, 16, false, __builtin_return_address(0)); }
void* operator new(size_t N, std::align_val_t A) { return RawNew(N, size_t(A), true, __builtin_return_address(0)); }
void* operator new[](size_t N, std::align_val_t A) { return RawNew(N, size_t(A), true, __builtin_return_address(0)); }
void* operator new(size_t N, std::align_val_t A, const std::nothrow_t&) noexcept { return RawNew(N, size_t(A), false, __builtin_return_address(0)); }
void* operator new[](size_t N, std::align_val_t A, const std::nothrow_t&) noexcept { return RawNew(N, size_t(A), false, __builtin_return_address(0)); }
void operator delete(void* P) noexcept { RawDelete(P); }
void operator delete[](void* P) noexcept { RawDelete(P); }
void operator delete(void* P, size_t) noexcept { RawDelete(P); }
void operator delete[](void* P, size_t) noexcept { RawDelete(P); }
void operator delete(void* P, const std::nothrow_t&) noexcept { RawDelete(P); }
void operator delete[](void* P, const std::nothrow_t&) noexcept { RawDelete(P); }
void operator delete(void* P, std::align_val_t) noexcept { RawDelete(P); }
void operator delete[](void* P, std::align_val_t) noexcept { RawDelete(P); }
void operator delete(void* P, size_t, std::align_val_t) noexcept { RawDelete(P); }
void operator delete[](void* P, size_t, std::align_val_t) noexcept { RawDelete(P); }
void operator delete(void* P, std::align_val_t, const std::nothrow_t&) noexcept { RawDelete(P); }
void operator delete[](void* P, std::align_val_t, const std::nothrow_t&) noexcept { RawDelete(P); }

namespace {

// ---- the hook allocator: counts bytes and blocks, refuses through the injector; no bookkeeping
// allocations of its own (the size sits in a header) ----------------------------------------------
struct HookAlloc
{
    std::atomic<int64_t> Live{0}, Bytes{0}, Allocs{0};
    std::atomic<bool> Bad{false};
    std::string Problem; // set once, when Bad first turns true (single-threaded checks only)

    static void* Alloc(size_t Size, size_t Align, void* U)
    {
        auto* A = static_cast<HookAlloc*>(U);
        if (Align == 0 || (Align & (Align - 1))) A->Bad = true;
        if (Refuse()) return nullptr;
        size_t Al = Align < 16 ? 16 : Align;
        size_t Total = (Size + Al + Al - 1) / Al * Al;
        char* Base = static_cast<char*>(std::aligned_alloc(Al, Total));
        if (!Base) return nullptr;
        char* User = Base + Al;
        uint64_t* H = reinterpret_cast<uint64_t*>(User) - 2;
        H[0] = Size;
        H[1] = Al;
        A->Live.fetch_add(1);
        A->Bytes.fetch_add(int64_t(Size));
        A->Allocs.fetch_add(1);
        return User;
    }
    static void Free(void* P, size_t Size, void* U)
    {
        auto* A = static_cast<HookAlloc*>(U);
        if (!P) return;
        uint64_t* H = static_cast<uint64_t*>(P) - 2;
        if (H[0] != Size) A->Bad = true; // Free must be told the size Alloc was asked for
        A->Live.fetch_sub(1);
        A->Bytes.fetch_sub(int64_t(H[0]));
        std::free(static_cast<char*>(P) - H[1]);
    }
    sbr_allocator Hooks() { return sbr_allocator{Alloc, Free, this}; }
};

// Runs Call with allocation K refused (K < 0: none); returns its result.
template <typename F> sbr_result WithFailure(int64_t K, F&& Call)
{
    gInj.Count = 0;
    gInj.Failed = 0;
    gInj.FailAt = K;
    gInj.NewLive = 0;
    gInj.Armed = true;
    sbr_result R = Call();
    gInj.Armed = false;
    return R;
}

// A fingerprint of everything a scene represents: every voxel's occupancy, leaf and attributes,
// plus the statistics (d <= 6 only: it queries every voxel).
uint64_t Fingerprint(const sbr_svo* S)
{
    sbr_scene_info Info{};
    if (SBR_GetSceneInfo(S, &Info) != SBR_OK) return 0;
    uint64_t H = 1469598103934665603ull;
    auto Mix = [&H](uint64_t V) {
        H ^= V;
        H *= 1099511628211ull;
    };
    const int32_t N = int32_t(1) << Info.MaxDepth;
    for (int32_t Z = 0; Z < N; ++Z)
        for (int32_t Y = 0; Y < N; ++Y)
            for (int32_t X = 0; X < N; ++X)
            {
                sbr_voxel_info V{};
                if (SBR_QueryVoxel(S, sbr_ivec3{X, Y, Z}, &V) != SBR_OK) return 0;
                if (!V.Occupied) continue;
                Mix(uint64_t(X) | uint64_t(Y) << 21 | uint64_t(Z) << 42);
                Mix(V.Colour);
                Mix(SBR_PackNormal(V.Normal));
            }
    sbr_scene_stats St{};
    SBR_GetSceneStats(S, &St);
    Mix(St.Voxels);
    Mix(St.Leaves);
    return H;
}

// A scene that exists while the failures happen: it must stay valid and unchanged.
struct Bystander
{
    sbr_svo* S = nullptr;
    uint64_t Print = 0;
    Bystander()
    {
        sbr_sphere_params P{};
        P.Centre = sbr_dvec3{8, 8, 8};
        P.Radius = 6.5;
        sbr_scene_desc D{};
        D.MaxDepth = 4;
        D.Shape = SBR_SphereShellSampler(&P);
        D.Colour = SBR_SphereColourSampler(&P);
        D.Normal = SBR_SphereNormalSampler(&P);
        D.Threads = 1;
        EXPECT_EQ(SBR_CreateScene(&D, &S), SBR_OK) << SBR_GetLastError();
        Print = Fingerprint(S);
    }
    ~Bystander() { SBR_DestroyScene(S); }
    void Check(int64_t K)
    {
        ASSERT_EQ(SBR_ValidateScene(S), SBR_OK) << "bystander scene after refusing allocation " << K << ": "
                                                << SBR_GetLastError();
        ASSERT_EQ(Fingerprint(S), Print) << "bystander scene changed after refusing allocation " << K;
    }
};

struct Figures
{
    int64_t Points = 0;   // values of k tried
    int64_t Refused = 0;  // calls that returned SBR_ERROR_OUT_OF_MEMORY
    int64_t Absorbed = 0; // refusals the call absorbed and still succeeded
    int64_t Misreported = 0; // known issue: reported as another error code
};
int64_t gTotalPoints = 0;

void Report(const std::string& Name, const Figures& F)
{
    gTotalPoints += F.Points;
    std::printf("[ faults ] %-52s %6lld allocation points, %6lld out-of-memory, %4lld absorbed\n", Name.c_str(),
                (long long)F.Points, (long long)F.Refused, (long long)F.Absorbed);
    if (F.Misreported)
        std::printf("[ faults ] KNOWN ISSUE %s: %lld refusals reported as SBR_ERROR_CORRUPT, not out of memory\n",
                    Name.c_str(), (long long)F.Misreported);
    ::testing::Test::RecordProperty(Name + "_points", std::to_string(F.Points));
}

constexpr int64_t kMaxPoints = 20000;

// Scene-creating calls: Make(Hooks, Out) with allocation k refused, every k.
[[maybe_unused]] void EveryK_Create(const std::string& Name, const std::function<sbr_result(const sbr_allocator&, sbr_svo**)>& Make,
                   const char* KnownIssue = nullptr)
{
    SCOPED_TRACE(Name);
    Bystander B;
    ASSERT_TRUE(B.S);
    Figures F;
    bool Done = false;
    for (int64_t K = 0; K < kMaxPoints && !Done; ++K)
    {
        HookAlloc A;
        sbr_svo* S = reinterpret_cast<sbr_svo*>(uintptr_t(0x1234));
        sbr_result R = WithFailure(K, [&] { return Make(A.Hooks(), &S); });
        int64_t Failed = gInj.Failed;
        ++F.Points;
        if (R == SBR_OK)
        {
            ASSERT_NE(S, nullptr);
            ASSERT_EQ(SBR_ValidateScene(S), SBR_OK) << "k=" << K << ": " << SBR_GetLastError();
            if (Failed == 0)
                Done = true;
            else
                ++F.Absorbed;
            SBR_DestroyScene(S);
        }
        else
        {
            if (R == SBR_ERROR_CORRUPT && KnownIssue && std::strstr(SBR_GetLastError(), KnownIssue))
            {
                // A known misreport (see the caller): counted and printed, not failed.
                ++F.Misreported;
                R = SBR_ERROR_OUT_OF_MEMORY;
            }
            ASSERT_EQ(R, SBR_ERROR_OUT_OF_MEMORY) << "k=" << K << ": " << SBR_ResultString(R) << ": "
                                                  << SBR_GetLastError();
            ASSERT_EQ(Failed, 1) << "k=" << K << ": out of memory without a refusal";
            ASSERT_EQ(S, nullptr) << "k=" << K << ": *OutScene not cleared on failure";
            ASSERT_NE(SBR_GetLastError()[0], '\0') << "k=" << K << ": no message";
            ++F.Refused;
        }
        ASSERT_EQ(A.Live.load(), 0) << "k=" << K << ": hook blocks leaked (" << A.Bytes.load() << " bytes)";
        ASSERT_FALSE(A.Bad.load()) << "k=" << K << ": bad alignment or Free size";
        ASSERT_EQ(gInj.NewLive.load(), 0) << "k=" << K << ": operator new blocks leaked";
        B.Check(K);
        if (::testing::Test::HasFatalFailure()) return;
    }
    EXPECT_TRUE(Done) << "never succeeded within " << kMaxPoints << " allocations";
    Report(Name, F);
}

// Calls on an existing scene (edits, renders): Setup builds a fresh scene (not armed), Call runs
// on it with allocation k refused. On SBR_ERROR_OUT_OF_MEMORY the scene must be valid and exactly
// as before (edits are all or nothing); on success it must be valid and equal to the unrefused
// result (ExpectSame) or just valid.
[[maybe_unused]] void EveryK_OnScene(const std::string& Name, const std::function<sbr_svo*(HookAlloc&)>& Setup,
                    const std::function<sbr_result(sbr_svo*)>& Call, bool ExpectSame)
{
    SCOPED_TRACE(Name);
    Bystander B;
    ASSERT_TRUE(B.S);
    // The reference: the call with nothing refused.
    uint64_t Before = 0, After = 0;
    {
        HookAlloc A;
        sbr_svo* S = Setup(A);
        ASSERT_TRUE(S);
        Before = Fingerprint(S);
        ASSERT_EQ(Call(S), SBR_OK) << SBR_GetLastError();
        After = Fingerprint(S);
        SBR_DestroyScene(S);
        ASSERT_EQ(A.Live.load(), 0);
    }
    Figures F;
    bool Done = false;
    for (int64_t K = 0; K < kMaxPoints && !Done; ++K)
    {
        HookAlloc A;
        sbr_svo* S = Setup(A);
        ASSERT_TRUE(S);
        ASSERT_EQ(Fingerprint(S), Before);
        sbr_result R = WithFailure(K, [&] { return Call(S); });
        int64_t Failed = gInj.Failed;
        ++F.Points;
        ASSERT_EQ(SBR_ValidateScene(S), SBR_OK) << "k=" << K << " (" << SBR_ResultString(R) << "): " << SBR_GetLastError();
        uint64_t Now = Fingerprint(S);
        if (R == SBR_OK)
        {
            if (ExpectSame) { ASSERT_EQ(Now, After) << "k=" << K << ": succeeded with a different result"; }
            if (Failed == 0)
                Done = true;
            else
                ++F.Absorbed;
        }
        else
        {
            ASSERT_EQ(R, SBR_ERROR_OUT_OF_MEMORY) << "k=" << K << ": " << SBR_ResultString(R) << ": "
                                                  << SBR_GetLastError();
            ASSERT_EQ(Failed, 1) << "k=" << K << ": out of memory without a refusal";
            ASSERT_EQ(Now, Before) << "k=" << K << ": failed call changed the scene";
            ++F.Refused;
            // The scene is still usable: the same call now succeeds.
            ASSERT_EQ(Call(S), SBR_OK) << "k=" << K << ": retry failed: " << SBR_GetLastError();
            ASSERT_EQ(SBR_ValidateScene(S), SBR_OK) << SBR_GetLastError();
            if (ExpectSame) { ASSERT_EQ(Fingerprint(S), After) << "k=" << K << ": retry gave a different result"; }
        }
        ASSERT_EQ(gInj.NewLive.load(), 0) << "k=" << K << ": operator new blocks leaked";
        SBR_DestroyScene(S);
        ASSERT_EQ(A.Live.load(), 0) << "k=" << K << ": hook blocks leaked (" << A.Bytes.load() << " bytes)";
        ASSERT_FALSE(A.Bad.load()) << "k=" << K << ": bad alignment or Free size";
        B.Check(K);
        if (::testing::Test::HasFatalFailure()) return;
    }
    EXPECT_TRUE(Done) << "never succeeded within " << kMaxPoints << " allocations";
    Report(Name, F);
}

#if !defined(SABRE_FAULTS_GPU) // faults_gpu (label gpu) runs only the render data tests below
// ---- scene building ----------------------------------------------------------------------------
TEST(Faults, SphereSampler)
{
    for (uint32_t Threads : {1u, 2u})
    {
        sbr_sphere_params P{};
        P.Centre = sbr_dvec3{16, 16, 16};
        P.Radius = 13.3;
        EveryK_Create("sphere shell d=5 attrs, threads=" + std::to_string(Threads),
                      [&](const sbr_allocator& Hooks, sbr_svo** Out) {
                          sbr_scene_desc D{};
                          D.MaxDepth = 5;
                          D.Shape = SBR_SphereShellSampler(&P);
                          D.Colour = SBR_SphereColourSampler(&P);
                          D.Normal = SBR_SphereNormalSampler(&P);
                          D.Threads = Threads;
                          D.Allocator = Hooks;
                          return SBR_CreateScene(&D, Out);
                      });
    }
}

TEST(Faults, BoxAndTerrainSamplers)
{
    sbr_box_params Bx{};
    std::memset(&Bx, 0, sizeof Bx);
    Bx.Min = sbr_ivec3{3, 2, 5};
    Bx.Max = sbr_ivec3{27, 20, 30};
    EveryK_Create("box d=5 attrs", [&](const sbr_allocator& Hooks, sbr_svo** Out) {
        sbr_scene_desc D{};
        D.MaxDepth = 5;
        D.Shape = SBR_BoxSampler(&Bx);
        D.Colour = SBR_BoxColourSampler(&Bx);
        D.Normal = SBR_BoxNormalSampler(&Bx);
        D.Threads = 1;
        D.Allocator = Hooks;
        return SBR_CreateScene(&D, Out);
    });
    sbr_terrain_params T{};
    T.SceneSize = 32;
    EveryK_Create("terrain d=5 attrs", [&](const sbr_allocator& Hooks, sbr_svo** Out) {
        sbr_scene_desc D{};
        D.MaxDepth = 5;
        D.Shape = SBR_TerrainSampler(&T);
        D.Colour = SBR_TerrainColourSampler(&T);
        D.Normal = SBR_TerrainNormalSampler(&T);
        D.Threads = 1;
        D.Allocator = Hooks;
        return SBR_CreateScene(&D, Out);
    });
}

TEST(Faults, FromVoxels)
{
    std::mt19937 Rng(8);
    const uint32_t Depth = 6;
    std::vector<uint64_t> Codes;
    std::vector<uint32_t> Cols, Nrms;
    for (int I = 0; I < 400; ++I)
    {
        Codes.push_back(Rng() % (uint64_t(1) << (3 * Depth)));
        Cols.push_back(Rng() | 0xFF000000u);
        Nrms.push_back(SBR_PackNormal(sbrv3{0.f, 1.f, 0.f}));
    }
    for (int I = 0; I < 8; ++I) Codes.push_back(8 * 77 + I); // eight full siblings merge
    Cols.resize(Codes.size(), 0xFF00FF00u);
    Nrms.resize(Codes.size(), SBR_PackNormal(sbrv3{1.f, 0.f, 0.f}));
    for (int I = 0; I < 20; ++I) // duplicates
    {
        Codes.push_back(Codes[size_t(I) * 3]);
        Cols.push_back(0xFFFFFFFFu);
        Nrms.push_back(Nrms[0]);
    }
    EveryK_Create("voxel list d=6 unsorted attrs", [&](const sbr_allocator& Hooks, sbr_svo** Out) {
        sbr_voxel_list_desc D{};
        D.MaxDepth = Depth;
        D.Codes = Codes.data();
        D.Count = Codes.size();
        D.Colours = Cols.data();
        D.Normals = Nrms.data();
        D.Threads = 1;
        D.Allocator = Hooks;
        return SBR_CreateSceneFromVoxels(&D, Out);
    });
    std::vector<uint64_t> Sorted = Codes;
    std::sort(Sorted.begin(), Sorted.end());
    Sorted.erase(std::unique(Sorted.begin(), Sorted.end()), Sorted.end());
    for (uint32_t Threads : {1u, 2u})
        EveryK_Create("voxel list d=6 sorted, threads=" + std::to_string(Threads),
                      [&](const sbr_allocator& Hooks, sbr_svo** Out) {
                          sbr_voxel_list_desc D{};
                          D.MaxDepth = Depth;
                          D.Codes = Sorted.data();
                          D.Count = Sorted.size();
                          D.Sorted = 1;
                          D.Threads = Threads;
                          D.Allocator = Hooks;
                          return SBR_CreateSceneFromVoxels(&D, Out);
                      });
}

// ---- rendering: a read-only call; refusals (threads, buffers) must not break anything ----------
TEST(Faults, RenderCPU)
{
    sbr_sphere_params P{};
    P.Centre = sbr_dvec3{8, 8, 8};
    P.Radius = 6.5;
    auto Setup = [&](HookAlloc& A) {
        sbr_scene_desc D{};
        D.MaxDepth = 4;
        D.Shape = SBR_SolidSphereSampler(&P);
        D.Colour = SBR_SphereColourSampler(&P);
        D.Normal = SBR_SphereNormalSampler(&P);
        D.Threads = 1;
        D.Allocator = A.Hooks();
        sbr_svo* S = nullptr;
        EXPECT_EQ(SBR_CreateScene(&D, &S), SBR_OK) << SBR_GetLastError();
        return S;
    };
    for (uint32_t Threads : {1u, 2u})
    {
        std::vector<uint8_t> Rgba(4 * 24 * 16);
        std::vector<float> Depth(24 * 16);
        EveryK_OnScene("render 24x16 shadows, threads=" + std::to_string(Threads), Setup,
                       [&](sbr_svo* S) {
                           sbr_view_data V{};
                           V.Width = 24;
                           V.Height = 16;
                           SBR_LookAt(&V, sbr_dvec3{-0.5, 1.2, -0.7}, sbr_dvec3{0.5, 0.5, 0.5}, sbr_dvec3{0, 1, 0});
                           sbr_render_options O{};
                           O.Threads = Threads;
                           O.Shadows = 1;
                           return SBR_RenderImageCPU(S, &V, &O, Rgba.data(), Depth.data(), nullptr);
                       },
                       true);
    }
}

// ---- import --------------------------------------------------------------------------------------
#ifdef SABRE_FAULTS_MESH_DIR
TEST(Faults, ImportGLB)
{
    for (const char* File : {"Box.glb", "BoxVertexColors.glb", "TriangleWithoutIndices.gltf"})
    {
        std::string Path = std::string(SABRE_FAULTS_MESH_DIR) + "/" + File;
        if (FILE* F = std::fopen(Path.c_str(), "rb"))
            std::fclose(F);
        else
            GTEST_SKIP() << "no shared meshes at " << SABRE_FAULTS_MESH_DIR;
        // A std::bad_alloc inside tinygltf's JSON parse (which tinygltf catches and returns as
        // its error text) and anywhere else in the import is SBR_ERROR_OUT_OF_MEMORY naming the
        // file (gltf_load.cpp, import.cpp).
        // KNOWN LIMITATION (nlohmann-json 3.11.2, Debian 12): its ~basic_json() is noexcept but
        // allocates (json_value::destroy flattens nested values into a std::vector), so refusing
        // exactly that operator new ends in std::terminate; nothing the importer can catch. So by
        // default the import runs with refusals through the scene's allocator hooks only;
        // SABRE_FAULTS_IMPORT_NEW=1 refuses operator new too (reproduces it).
        const char* Env = std::getenv("SABRE_FAULTS_IMPORT_NEW");
        gInj.CountNew = Env && Env[0] == '1';
        // d=4: voxel list then build; d=6: bricks streamed into the build; solid: cells too.
        for (uint32_t Depth : {4u, 6u})
            for (uint32_t Flags : {0u, uint32_t(SBR_IMPORT_SOLID)})
                EveryK_Create(std::string("import ") + File + " d=" + std::to_string(Depth) + (Flags ? " solid" : "") +
                                  (gInj.CountNew ? "" : " (hooks only)"),
                              [&](const sbr_allocator& Hooks, sbr_svo** Out) {
                                  sbr_import_options O{};
                                  O.Flags = Flags;
                                  O.Threads = Depth == 6 ? 2 : 1;
                                  O.Allocator = Hooks;
                                  return SBR_ImportGLBFile(Path.c_str(), Depth, &O, Out);
                              });
        gInj.CountNew = true;
    }
}
#endif

// ---- scene files ----------------------------------------------------------------------------------
#if __has_include("io/io_internal.h")
TEST(Faults, LoadScene)
{
    // A small saved scene (a sphere shell with attributes, d=5), loaded from memory and from a
    // file with every allocation refused in turn.
    sbr_sphere_params P{};
    P.Centre = sbr_dvec3{16, 16, 16};
    P.Radius = 12.4;
    sbr_scene_desc D{};
    D.MaxDepth = 5;
    D.Shape = SBR_SphereShellSampler(&P);
    D.Colour = SBR_SphereColourSampler(&P);
    D.Normal = SBR_SphereNormalSampler(&P);
    D.Threads = 1;
    sbr_svo* Src = nullptr;
    ASSERT_EQ(SBR_CreateScene(&D, &Src), SBR_OK) << SBR_GetLastError();
    size_t Size = 0;
    ASSERT_EQ(SBR_SaveSceneToMemory(Src, nullptr, 0, &Size), SBR_OK) << SBR_GetLastError();
    std::vector<uint8_t> File(Size);
    ASSERT_EQ(SBR_SaveSceneToMemory(Src, File.data(), File.size(), &Size), SBR_OK) << SBR_GetLastError();
    const std::string Path = sbr_test::OutputFile("faults_load.svo");
    ASSERT_EQ(SBR_SaveScene(Src, Path.c_str(), nullptr), SBR_OK) << SBR_GetLastError();
    const uint64_t Want = Fingerprint(Src);
    SBR_DestroyScene(Src);
    for (uint32_t Full : {0u, 1u})
    {
        EveryK_Create("load from memory d=5 attrs" + std::string(Full ? " full validation" : ""),
                      [&](const sbr_allocator& Hooks, sbr_svo** Out) {
                          sbr_load_options O{};
                          O.Allocator = Hooks;
                          O.FullValidation = Full;
                          sbr_result R = SBR_LoadSceneFromMemory(File.data(), File.size(), &O, Out);
                          if (R == SBR_OK && Fingerprint(*Out) != Want) return SBR_ERROR_INTERNAL;
                          return R;
                      });
    }
    EveryK_Create("load file d=5 attrs", [&](const sbr_allocator& Hooks, sbr_svo** Out) {
        sbr_load_options O{};
        O.Allocator = Hooks;
        return SBR_LoadScene(Path.c_str(), &O, Out);
    });
}

// A box of one colour (d = 4) and Edits voxels of other colours inserted after the build (an
// edited scene: validating it before a write allocates, for the free lists).
sbr_svo* BoxBase(HookAlloc& A, int Edits)
{
    sbr_box_params Bx{};
    Bx.Min = sbr_ivec3{1, 2, 3};
    Bx.Max = sbr_ivec3{12, 9, 15};
    sbr_scene_desc D{};
    D.MaxDepth = 4;
    D.Shape = SBR_BoxSampler(&Bx);
    D.Colour = SBR_BoxColourSampler(&Bx);
    D.Threads = 1;
    D.Allocator = A.Hooks();
    sbr_svo* S = nullptr;
    EXPECT_EQ(SBR_CreateScene(&D, &S), SBR_OK) << SBR_GetLastError();
    for (int32_t I = 0; S && I < Edits; ++I)
    {
        sbr_voxel_attr At{};
        At.Colour = 0xFF000000u | (0x40u << (8 * (I % 3)));
        EXPECT_EQ(SBR_InsertVoxel(S, sbr_ivec3{14, I, 2 * I}, &At), SBR_OK) << SBR_GetLastError();
    }
    return S;
}

TEST(Faults, SaveScene)
{
    // Saving with allocations refused: SBR_OK or out of memory, and the file on disk is then
    // either the new scene or still the previous one, never a broken file.
    const std::string Path = sbr_test::OutputFile("faults_save.svo");
    for (int Edits : {0, 1})
    {
        EveryK_OnScene(Edits ? "save file d=4 edited" : "save file d=4", [&](HookAlloc& A) { return BoxBase(A, Edits); },
                       [&](sbr_svo* S) {
                           sbr_save_options O{};
                           O.NoSync = 1;
                           sbr_result R = SBR_SaveScene(S, Path.c_str(), &O);
                           // Whatever happened, the file loads (the previous or the new scene).
                           sbr_svo* L = nullptr;
                           gInj.Armed = false;
                           if (SBR_LoadScene(Path.c_str(), nullptr, &L) != SBR_OK) R = SBR_ERROR_INTERNAL;
                           SBR_DestroyScene(L);
                           return R;
                       },
                       true);
    }
}

TEST(Faults, VoxFiles)
{
    // A MagicaVoxel file written from a scene with colours (exported unrefused), imported with
    // every allocation refused in turn; then exports refused in turn: the file on disk is the
    // previous one or the new one, never a broken file. (One box colour and three others: the
    // export's palette stays small, so every k runs quickly.)
    auto Setup = [](HookAlloc& A) { return BoxBase(A, 3); };
    const std::string Path = sbr_test::OutputFile("faults.vox");
    uint64_t Voxels = 0;
    {
        HookAlloc A;
        sbr_svo* S = Setup(A);
        ASSERT_TRUE(S);
        ASSERT_EQ(SBR_ExportVoxFile(S, Path.c_str(), nullptr), SBR_OK) << SBR_GetLastError();
        sbr_scene_stats St{};
        ASSERT_EQ(SBR_GetSceneStats(S, &St), SBR_OK);
        Voxels = St.Voxels;
        SBR_DestroyScene(S);
    }
    EveryK_Create("import .vox d=4", [&](const sbr_allocator& Hooks, sbr_svo** Out) {
        sbr_vox_options O{};
        O.Allocator = Hooks;
        O.Threads = 1;
        sbr_result R = SBR_ImportVoxFile(Path.c_str(), &O, Out);
        sbr_scene_stats St{};
        if (R == SBR_OK && (SBR_GetSceneStats(*Out, &St) != SBR_OK || St.Voxels != Voxels)) return SBR_ERROR_INTERNAL;
        return R;
    });
    EveryK_OnScene("export .vox d=4", Setup, [&](sbr_svo* S) {
        sbr_result R = SBR_ExportVoxFile(S, Path.c_str(), nullptr);
        gInj.Armed = false;
        sbr_svo* L = nullptr;
        sbr_scene_stats St{};
        if (SBR_ImportVoxFile(Path.c_str(), nullptr, &L) != SBR_OK || SBR_GetSceneStats(L, &St) != SBR_OK ||
            St.Voxels != Voxels)
            R = SBR_ERROR_INTERNAL;
        SBR_DestroyScene(L);
        return R;
    }, true);
}
#endif

#endif // !SABRE_FAULTS_GPU

// ---- edits ----------------------------------------------------------------------------------------
#if SABRE_FAULTS_HAVE_EDITS
// A scene built from a voxel list and never edited: the first edit allocates the edit state.
// A sphere brush that adds voxels of one colour.
sbr_brush AddSphere(sbr_dvec3 Centre, double Radius, uint32_t Colour)
{
    sbr_brush B{};
    B.Shape = SBR_BRUSH_SPHERE;
    B.Op = SBR_BRUSH_ADD;
    B.Centre = Centre;
    B.Radius = Radius;
    B.Colour = Colour;
    return B;
}

[[maybe_unused]] sbr_svo* FreshBase(HookAlloc& A, bool Attrs)
{
    std::vector<uint64_t> Codes;
    std::vector<uint32_t> Cols;
    for (uint64_t C = 0; C < 4096; C += 3)
    {
        Codes.push_back(C);
        Cols.push_back(0xFF000000u | uint32_t(C * 977));
    }
    for (uint64_t C = 8 * 40; C < 8 * 48; ++C) // full octants: coarse leaves to split
        if (C % 3) Codes.push_back(C);
    std::sort(Codes.begin(), Codes.end());
    Cols.resize(Codes.size(), 0xFF00FF00u);
    sbr_voxel_list_desc D{};
    D.MaxDepth = 4;
    D.Codes = Codes.data();
    D.Count = Codes.size();
    D.Colours = Attrs ? Cols.data() : nullptr;
    D.Threads = 1;
    D.Allocator = A.Hooks();
    sbr_svo* S = nullptr;
    return SBR_CreateSceneFromVoxels(&D, &S) == SBR_OK ? S : nullptr;
}

sbr_svo* EditBase(HookAlloc& A, bool Attrs)
{
    sbr_empty_scene_desc D{};
    D.MaxDepth = 4;
    D.HasColour = Attrs;
    D.HasNormal = Attrs;
    D.Allocator = A.Hooks();
    sbr_svo* S = nullptr;
    if (SBR_CreateEmptyScene(&D, &S) != SBR_OK) return nullptr;
    // A few voxels and a block, so edits split, merge and reallocate.
    std::mt19937 Rng(3);
    for (int I = 0; I < 40; ++I)
    {
        sbr_voxel_attr At{};
        At.Colour = Rng() | 0xFF000000u;
        if (SBR_InsertVoxel(S, sbr_ivec3{int32_t(Rng() % 16), int32_t(Rng() % 16), int32_t(Rng() % 16)}, &At) != SBR_OK)
            return nullptr;
    }
    sbr_brush B{};
    B.Shape = SBR_BRUSH_BOX;
    B.Op = SBR_BRUSH_ADD;
    B.Centre = sbr_dvec3{4, 4, 4};
    B.HalfExtent = sbr_dvec3{2, 2, 2};
    B.Colour = 0xFF2040E0u;
    if (SBR_ApplyBrush(S, &B, nullptr) != SBR_OK) return nullptr;
    // Seven of the eight voxels of one octant, same attributes: inserting the eighth merges them.
    sbr_voxel_attr Same{};
    Same.Colour = 0xFF123456u;
    for (int I = 0; I < 7; ++I)
        if (SBR_InsertVoxel(S, sbr_ivec3{8 + (I & 1), 10 + (I >> 1 & 1), 12 + (I >> 2)}, &Same) != SBR_OK) return nullptr;
    return S;
}

#if !defined(SABRE_FAULTS_GPU)
TEST(Faults, CreateEmptyScene)
{
    EveryK_Create("empty scene d=4 attrs", [&](const sbr_allocator& Hooks, sbr_svo** Out) {
        sbr_empty_scene_desc D{};
        D.MaxDepth = 4;
        D.HasColour = 1;
        D.HasNormal = 1;
        D.Allocator = Hooks;
        return SBR_CreateEmptyScene(&D, Out);
    });
}

TEST(Faults, Edits)
{
    for (int Variant = 0; Variant < 4; ++Variant)
    {
        const bool Attrs = Variant & 1, Fresh = Variant & 2;
        const std::string Tag = std::string(Attrs ? " attrs" : "") + (Fresh ? " (first edit)" : "");
        auto Setup = [&](HookAlloc& A) { return Fresh ? FreshBase(A, Attrs) : EditBase(A, Attrs); };
        sbr_voxel_attr At{};
        At.Colour = 0xFF123456u;
        EveryK_OnScene("insert voxel (new path)" + Tag, Setup,
                       [&](sbr_svo* S) { return SBR_InsertVoxel(S, sbr_ivec3{14, 1, 9}, &At); }, true);
        EveryK_OnScene("insert voxel (completes 8 siblings: merge)" + Tag, Setup,
                       [&](sbr_svo* S) { return SBR_InsertVoxel(S, sbr_ivec3{9, 11, 13}, &At); }, true);
        EveryK_OnScene("delete voxel (splits a coarse leaf)" + Tag, Setup,
                       [&](sbr_svo* S) { return SBR_DeleteVoxel(S, sbr_ivec3{3, 3, 3}); }, true);
        const sbr_brush Add = AddSphere(sbr_dvec3{10, 9, 8}, 4.2, 0xFF00FFFFu);
        EveryK_OnScene("brush add sphere r=4.2" + Tag, Setup, [&](sbr_svo* S) { return SBR_ApplyBrush(S, &Add, nullptr); },
                       true);
        sbr_brush Rem{};
        Rem.Shape = SBR_BRUSH_BOX;
        Rem.Op = SBR_BRUSH_REMOVE;
        Rem.Centre = sbr_dvec3{5, 4.5, 4};
        Rem.HalfExtent = sbr_dvec3{1.5, 2, 6};
        EveryK_OnScene("brush remove box" + Tag, Setup, [&](sbr_svo* S) { return SBR_ApplyBrush(S, &Rem, nullptr); }, true);
        // A box across most of the scene: with records, every group it reaches is re-laid (new
        // runs, free-table entries, the captures), and a failure in any of them rolls back.
        sbr_brush Big{};
        Big.Shape = SBR_BRUSH_BOX;
        Big.Op = SBR_BRUSH_ADD;
        Big.Centre = sbr_dvec3{7.5, 8, 8.5};
        Big.HalfExtent = sbr_dvec3{5.5, 3, 6};
        Big.Colour = 0xFF8040C0u;
        EveryK_OnScene("brush add box (group re-lay)" + Tag, Setup, [&](sbr_svo* S) { return SBR_ApplyBrush(S, &Big, nullptr); },
                       true);
        sbr_brush Paint = Add;
        Paint.Op = SBR_BRUSH_PAINT;
        Paint.Centre = sbr_dvec3{4, 4, 4};
        Paint.Colour = 0xFF0000FFu;
        EveryK_OnScene("brush paint sphere" + Tag, Setup, [&](sbr_svo* S) { return SBR_ApplyBrush(S, &Paint, nullptr); },
                       true);
        EveryK_OnScene("compact" + Tag, Setup, [&](sbr_svo* S) { return SBR_CompactScene(S); }, true);
        // Batches: new voxels, duplicates, a merge and a split, exposed normals.
        std::vector<sbr_ivec3> Vs{{14, 1, 9}, {9, 11, 13}, {3, 3, 3}, {14, 1, 9}, {0, 15, 2}, {5, 6, 7}, {6, 6, 7}, {12, 2, 2}};
        std::vector<uint32_t> Cs(Vs.size(), 0xFF123456u);
        Cs[3] = 0xFF654321u;
        sbr_voxel_values Vals{};
        Vals.Colours = Cs.data();
        EveryK_OnScene("batch insert" + Tag, Setup,
                       [&](sbr_svo* S) { return SBR_InsertVoxels(S, Vs.data(), Vs.size(), &Vals, nullptr, nullptr); }, true);
        EveryK_OnScene("batch delete" + Tag, Setup,
                       [&](sbr_svo* S) { return SBR_DeleteVoxels(S, Vs.data(), Vs.size(), nullptr, nullptr); }, true);
        EveryK_OnScene("batch paint" + Tag, Setup,
                       [&](sbr_svo* S) { return SBR_PaintVoxels(S, Vs.data(), Vs.size(), &Vals, nullptr, nullptr); }, true);
        // Options first (on a fresh scene this allocates the edit state), then a delete inside the
        // box whose exposed neighbours keep their normals: the result must show both took effect.
        EveryK_OnScene("set edit options, then delete" + Tag, Setup, [&](sbr_svo* S) {
            sbr_edit_options O{};
            O.CompactWaste = -1;
            O.KeepNeighbourNormals = 1;
            const sbr_result R = SBR_SetEditOptions(S, &O);
            return R != SBR_OK ? R : SBR_DeleteVoxel(S, sbr_ivec3{3, 3, 3});
        }, true);
    }
}

// Region copy and paste: a copy leaves its scene unchanged and frees all it made on failure; a
// paste (every mode, aligned offsets that copy whole subtrees and unaligned ones, a source with
// another attribute set) is all or nothing.
void ValidateUnarmed(sbr_result R, sbr_svo* Copy) // the copy is checked, then destroyed, with nothing refused
{
    const bool Armed = gInj.Armed.exchange(false);
    if (R == SBR_OK && SBR_ValidateScene(Copy) != SBR_OK) ADD_FAILURE() << SBR_GetLastError();
    gInj.Armed = Armed;
    SBR_DestroyScene(Copy);
}

TEST(Faults, Regions)
{
    HookAlloc SrcAlloc;
    sbr_svo* Src[2] = {EditBase(SrcAlloc, true), EditBase(SrcAlloc, false)};
    ASSERT_TRUE(Src[0] && Src[1]);
    sbr_svo* Parts[3] = {nullptr, nullptr, nullptr};
    ASSERT_EQ(SBR_CopyRegion(Src[0], sbr_ivec3{0, 0, 8}, sbr_ivec3{7, 7, 15}, &Parts[0]), SBR_OK); // aligned
    ASSERT_EQ(SBR_CopyRegion(Src[0], sbr_ivec3{3, 2, 5}, sbr_ivec3{12, 9, 14}, &Parts[1]), SBR_OK); // unaligned
    ASSERT_EQ(SBR_CopyRegion(Src[1], sbr_ivec3{1, 2, 3}, sbr_ivec3{9, 9, 9}, &Parts[2]), SBR_OK);  // no attributes
    for (int Variant = 0; Variant < 2; ++Variant)
    {
        const bool Attrs = Variant == 0;
        const std::string Tag = Attrs ? " attrs" : "";
        auto Setup = [&](HookAlloc& A) { return EditBase(A, Attrs); };
        const sbr_ivec3 Boxes[2][2] = {{{8, 8, 8}, {15, 15, 15}}, {{1, 3, 2}, {14, 9, 12}}};
        for (int K = 0; K < 2; ++K)
            EveryK_OnScene(std::string(K ? "copy region unaligned" : "copy region aligned") + Tag, Setup, [&](sbr_svo* S) {
                sbr_svo* Out = nullptr;
                const sbr_result R = SBR_CopyRegion(S, Boxes[K][0], Boxes[K][1], &Out);
                ValidateUnarmed(R, Out);
                return R;
            }, true);
        struct Case
        {
            const char* Name;
            int Part;
            sbr_ivec3 Offset;
            sbr_paste_mode Mode;
        };
        const Case Cases[] = {{"paste replace aligned", 0, {8, 8, 0}, SBR_PASTE_REPLACE},
                              {"paste replace unaligned", 1, {5, -2, 7}, SBR_PASTE_REPLACE},
                              {"paste union aligned", 0, {0, 8, 8}, SBR_PASTE_UNION},
                              {"paste union unaligned", 1, {2, 3, 1}, SBR_PASTE_UNION},
                              {"paste subtract", 1, {3, 2, 4}, SBR_PASTE_SUBTRACT},
                              {"paste replace, other attributes", 2, {4, 5, 6}, SBR_PASTE_REPLACE}};
        for (const Case& C : Cases)
        {
            HookAlloc A; // each case changes voxels (it is a real test of all or nothing)
            sbr_svo* S = Setup(A);
            sbr_paste_result PR{};
            ASSERT_EQ(SBR_PasteRegion(S, Parts[C.Part], C.Offset, C.Mode, &PR), SBR_OK) << SBR_GetLastError();
            EXPECT_GT(PR.VoxelsChanged, 0u) << C.Name;
            SBR_DestroyScene(S);
            EveryK_OnScene(C.Name + Tag, Setup,
                           [&](sbr_svo* S) { return SBR_PasteRegion(S, Parts[C.Part], C.Offset, C.Mode, nullptr); }, true);
        }
    }
    for (sbr_svo* P : Parts) SBR_DestroyScene(P);
    for (sbr_svo* S : Src) SBR_DestroyScene(S);
}

TEST(Faults, TakeChanges)
{
    // The change list of edited scenes (EditBase leaves changes pending; the fresh variant has one
    // edit): on success it is emptied and every listed entry was written, on out of memory it is
    // kept whole (the helper retries the call, which must then list the same blocks).
    std::vector<sbr_block_change> Buf(4096);
    for (int Variant = 0; Variant < 2; ++Variant)
    {
        auto Setup = [&](HookAlloc& A) {
            sbr_svo* S = Variant ? FreshBase(A, true) : EditBase(A, true);
            if (S && Variant && SBR_DeleteVoxel(S, sbr_ivec3{3, 3, 3}) != SBR_OK) return static_cast<sbr_svo*>(nullptr);
            return S;
        };
        EveryK_OnScene(std::string("take changes") + (Variant ? " (one edit)" : " (edited scene)"), Setup,
                       [&](sbr_svo* S) {
                           sbr_edit_stats E0{}, E1{};
                           if (SBR_GetEditStats(S, &E0) != SBR_OK || E0.ChangedBlocks == 0) return SBR_ERROR_INTERNAL;
                           sbr_change_info I{};
                           sbr_result R = SBR_TakeChanges(S, Buf.data(), Buf.size(), &I);
                           if (SBR_GetEditStats(S, &E1) != SBR_OK) return SBR_ERROR_INTERNAL;
                           if (R != SBR_OK) return E1.ChangedBlocks != E0.ChangedBlocks ? SBR_ERROR_INTERNAL : R;
                           // A block is listed once per changed range, its entries together.
                           uint64_t Blocks = 0;
                           for (uint64_t K = 0; K < I.ChangedBlocks; ++K)
                           {
                               if (Buf[K].Block >= I.Blocks || Buf[K].NodeBegin > Buf[K].NodeEnd) return SBR_ERROR_INTERNAL;
                               Blocks += K == 0 || Buf[K].Block != Buf[K - 1].Block;
                           }
                           if (E1.ChangedBlocks != 0 || Blocks != E0.ChangedBlocks) return SBR_ERROR_INTERNAL;
                           return R;
                       },
                       true);
    }
}
#endif // !SABRE_FAULTS_GPU
#endif

// ---- the GPU copy (faults_gpu, label gpu: headless EGL, Mesa llvmpipe in CI) -------------------
#if defined(SABRE_FAULTS_GPU) && SABRE_FAULTS_HAVE_EDITS
// Hits of a small depth frame of Rd, or -1 on failure.
int64_t GpuHits(sbr_render_data* Rd)
{
    sbr_view_data V{};
    V.Width = 48;
    V.Height = 32;
    V.FovY = 1.0;
    if (SBR_LookAt(&V, sbr_dvec3{1.6, 1.2, -0.9}, sbr_dvec3{0.5, 0.5, 0.5}, sbr_dvec3{0, 1, 0}) != SBR_OK) return -1;
    sbr_render_options O{};
    O.Shading = SBR_SHADING_DEPTH;
    std::vector<float> Depth(size_t(V.Width) * V.Height);
    sbr_gpu_target T{};
    T.Depth = Depth.data();
    sbr_gpu_frame_stats St{};
    if (SBR_DrawRenderData(Rd, &V, &O, &T, &St) != SBR_OK || !St.ReadBack) return -1;
    // The reference: the CPU ray caster on the same view (the GPU kernel runs its traversal).
    return int64_t(St.Hits);
}

int64_t CpuHits(const sbr_svo* S)
{
    sbr_view_data V{};
    V.Width = 48;
    V.Height = 32;
    V.FovY = 1.0;
    SBR_LookAt(&V, sbr_dvec3{1.6, 1.2, -0.9}, sbr_dvec3{0.5, 0.5, 0.5}, sbr_dvec3{0, 1, 0});
    sbr_render_options O{};
    O.Shading = SBR_SHADING_DEPTH;
    O.Threads = 1;
    std::vector<uint8_t> Px(size_t(V.Width) * V.Height * 4);
    sbr_render_stats St{};
    if (SBR_RenderImageCPU(S, &V, &O, Px.data(), nullptr, &St) != SBR_OK) return -1;
    return int64_t(St.Hits);
}

// Every allocation of Sabre's own code in SBR_CreateRenderData, then in SBR_UpdateRenderData after
// an edit that grows the scene, refused in turn (the driver's allocations are left alone: OwnOnly).
// Each call returns SBR_OK or SBR_ERROR_OUT_OF_MEMORY; after a refused create nothing is left
// (*Out NULL, no live blocks), after a refused update the render data is still usable: a retry
// succeeds and its frame has the CPU ray caster's hit count for the edited scene.
TEST(FaultsGpu, CreateAndUpdateRenderData)
{
    HookAlloc A;
    sbr_svo* S = EditBase(A, true);
    ASSERT_TRUE(S);
    sbr_render_data_options O{};
    O.Context = SBR_GL_CONTEXT_HEADLESS;
    sbr_render_data* Probe = nullptr;
    if (SBR_CreateRenderData(S, &O, &Probe) != SBR_OK)
    {
        std::string Why = SBR_GetLastError();
        SBR_DestroyScene(S);
        GTEST_SKIP() << "no OpenGL 4.5 through EGL here: " << Why;
    }
    const int64_t Before = CpuHits(S);
    ASSERT_GT(Before, 0);
    ASSERT_EQ(GpuHits(Probe), Before);
    SBR_DestroyRenderData(Probe);
    const uint64_t Print = Fingerprint(S);
    gInj.OwnOnly = true;
    Figures F;
    bool Done = false;
    for (int64_t K = 0; K < kMaxPoints && !Done; ++K)
    {
        sbr_render_data* Rd = reinterpret_cast<sbr_render_data*>(uintptr_t(0x1234));
        sbr_result R = WithFailure(K, [&] { return SBR_CreateRenderData(S, &O, &Rd); });
        const int64_t Failed = gInj.Failed;
        ++F.Points;
        if (R == SBR_OK)
        {
            ASSERT_NE(Rd, nullptr);
            ASSERT_EQ(GpuHits(Rd), Before) << "k=" << K;
            Done = Failed == 0;
            F.Absorbed += Failed != 0;
            SBR_DestroyRenderData(Rd);
        }
        else
        {
            ASSERT_EQ(R, SBR_ERROR_OUT_OF_MEMORY) << "k=" << K << ": " << SBR_ResultString(R) << ": " << SBR_GetLastError();
            ASSERT_EQ(Failed, 1) << "k=" << K;
            ASSERT_EQ(Rd, nullptr) << "k=" << K << ": *OutRenderData not cleared";
            ++F.Refused;
        }
        ASSERT_EQ(gInj.NewLive.load(), 0) << "k=" << K << ": operator new blocks leaked";
        ASSERT_EQ(SBR_ValidateScene(S), SBR_OK);
        ASSERT_EQ(Fingerprint(S), Print) << "k=" << K;
    }
    EXPECT_TRUE(Done);
    Report("create render data d=4 attrs", F);

    // Updates: a fresh render data per k (unarmed), then the scene grows by a brush and the
    // changed blocks are uploaded with allocation k refused.
    const sbr_brush B = AddSphere(sbr_dvec3{11, 10, 9}, 4.5, 0xFF00A0FFu);
    Figures U;
    Done = false;
    for (int64_t K = 0; K < kMaxPoints && !Done; ++K)
    {
        HookAlloc A2;
        sbr_svo* E = EditBase(A2, true);
        ASSERT_TRUE(E);
        sbr_change_info CI{};
        std::vector<sbr_block_change> Ch(4096);
        ASSERT_EQ(SBR_TakeChanges(E, Ch.data(), Ch.size(), &CI), SBR_OK);
        sbr_render_data* Rd = nullptr;
        ASSERT_EQ(SBR_CreateRenderData(E, &O, &Rd), SBR_OK) << SBR_GetLastError();
        ASSERT_EQ(SBR_ApplyBrush(E, &B, nullptr), SBR_OK);
        ASSERT_EQ(SBR_TakeChanges(E, Ch.data(), Ch.size(), &CI), SBR_OK);
        std::vector<uint32_t> Blocks;
        for (uint64_t I = 0; I < CI.ChangedBlocks; ++I) Blocks.push_back(Ch[I].Block);
        const int64_t After = CpuHits(E);
        sbr_result R = WithFailure(K, [&] { return SBR_UpdateRenderData(Rd, E, Blocks.data(), Blocks.size(), nullptr); });
        const int64_t Failed = gInj.Failed;
        ++U.Points;
        if (R == SBR_OK)
        {
            Done = Failed == 0;
            U.Absorbed += Failed != 0;
        }
        else
        {
            ASSERT_EQ(R, SBR_ERROR_OUT_OF_MEMORY) << "k=" << K << ": " << SBR_ResultString(R) << ": " << SBR_GetLastError();
            ASSERT_EQ(Failed, 1) << "k=" << K;
            ++U.Refused;
            ASSERT_EQ(SBR_UpdateRenderData(Rd, E, Blocks.data(), Blocks.size(), nullptr), SBR_OK)
                << "k=" << K << ": retry failed: " << SBR_GetLastError();
        }
        ASSERT_EQ(GpuHits(Rd), After) << "k=" << K;
        SBR_DestroyRenderData(Rd);
        ASSERT_EQ(gInj.NewLive.load(), 0) << "k=" << K << ": operator new blocks leaked";
        SBR_DestroyScene(E);
        ASSERT_EQ(A2.Live.load(), 0);
    }
    EXPECT_TRUE(Done);
    Report("update render data after a brush, d=4 attrs", U);
    gInj.OwnOnly = false;
    SBR_DestroyScene(S);
    ASSERT_EQ(A.Live.load(), 0);
}
#endif

} // namespace

// The total, for docs/RELIABILITY.md.
class FaultsFigures : public ::testing::Environment
{
public:
    void TearDown() override
    {
        std::printf("[ faults ] total: %lld allocation-failure points tried\n", (long long)gTotalPoints);
    }
};
const ::testing::Environment* const gFiguresEnv = ::testing::AddGlobalTestEnvironment(new FaultsFigures);
