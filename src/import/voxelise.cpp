// The voxeliser's driver: a triangle list into sorted (Morton code, colour, normal[, level])
// records, without a hash map or a dense grid. The grid is cut into bricks of 32^3 voxels (the
// Morton prefix of a voxel is its brick). The surface pass lists (brick, triangle) pairs sorted by
// brick code; with Solid the solid pass adds the bricks the inside runs reach. Bricks are then
// voxelised independently by the workers (sbr::ParallelFor), in Morton order, so bricks in order
// concatenate to the sorted list, or, streamed, go to the bottom-up builder one task each.
#include "build/cell_source.h"
#include "core/error.h"
#include "core/parallel.h"
#include "core/progress.h"
#include "import/voxelise_passes.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <memory>

namespace sbr {
namespace import {
namespace {

// The voxeliser's share of the call's progress: Base + Span * done. Reports throw Cancelled (from
// the calling thread, worker 0 of every pass); Stopped remembers it for the streamed build, whose
// builder turns Cancelled into a result.
struct VoxeliseProgress
{
    ProgressReporter Reporter;
    double Base = 0, Span = 1;
    bool Stopped = false;
    std::chrono::steady_clock::time_point LastReport = std::chrono::steady_clock::now();

    bool Enabled() const { return Reporter.Fn != nullptr; }
    void Report(double Done)
    {
        try
        {
            Reporter.Report(Base + Span * Done);
        }
        catch (const Cancelled&)
        {
            Stopped = true;
            throw;
        }
    }
    // Report, at most every 20 ms.
    void ReportNowAndThen(double Done)
    {
        const auto Now = std::chrono::steady_clock::now();
        if (Now - LastReport <= std::chrono::milliseconds(20)) return;
        LastReport = Now;
        Report(Done);
    }
};

// A limit reached inside the streamed build (the voxel count): stops the builder's workers.
struct LimitReached
{
};

// A worker's output in the listed build: pages of records, never moved once written.
struct WorkerPages
{
    static constexpr size_t kPage = size_t(1) << 20;
    struct Page
    {
        RawBuf<uint64_t> Codes;
        RawBuf<uint32_t> Colours, Normals;
        RawBuf<uint8_t> Levels, Materials;
    };
    std::vector<std::unique_ptr<Page>> Pages;
    size_t Used = kPage; // in the last page
    // Room for Need more records in one page; returns the page index.
    uint32_t Reserve(sbr::Memory& M, size_t Need, bool C, bool N, bool L, bool Mat)
    {
        if (Pages.empty() || Used + Need > kPage)
        {
            auto Pg = std::make_unique<Page>();
            Pg->Codes.Allocate(M, kPage);
            if (C) Pg->Colours.Allocate(M, kPage);
            if (N) Pg->Normals.Allocate(M, kPage);
            if (L) Pg->Levels.Allocate(M, kPage);
            if (Mat) Pg->Materials.Allocate(M, kPage);
            Pages.push_back(std::move(Pg));
            Used = 0;
        }
        return uint32_t(Pages.size() - 1);
    }
};

// Where a brick's records lie in the listed build.
struct BrickPlace
{
    uint32_t Worker = 0, Page = 0;
    uint64_t Offset = 0, Count = 0;
};

// A brick's records into the worker's pages.
class PageOutput final : public BrickOutput
{
public:
    PageOutput(const BrickContext& C, sbr::Memory& Mem, WorkerPages& O, BrickPlace& Place)
        : C(C), Mem(Mem), O(O), Place(Place)
    {
    }
    BrickDest Reserve(size_t Need) override
    {
        Place.Page = O.Reserve(Mem, Need, C.WantC, C.WantN, C.Solid, C.WantM);
        Place.Offset = O.Used;
        WorkerPages::Page& Pg = *O.Pages[Place.Page];
        return BrickDest{Pg.Codes.P + O.Used, C.WantC ? Pg.Colours.P + O.Used : nullptr,
                         C.WantN ? Pg.Normals.P + O.Used : nullptr, C.Solid ? Pg.Levels.P + O.Used : nullptr,
                         C.WantM ? Pg.Materials.P + O.Used : nullptr};
    }

private:
    const BrickContext& C;
    sbr::Memory& Mem;
    WorkerPages& O;
    BrickPlace& Place;
};

// A streamed worker's buffer for one brick at a time (valid until its next brick).
struct WorkerBuffer final : BrickOutput
{
    RawBuf<uint64_t> Codes;
    RawBuf<uint32_t> Colours, Normals;
    RawBuf<uint8_t> Levels, Materials;
    const void* Values[1] = {nullptr}; // the span's user channel: Materials
    std::unique_ptr<BrickScratch> Scratch;
    BrickDest Reserve(size_t) override { return BrickDest{Codes.P, Colours.P, Normals.P, Levels.P, Materials.P}; }
};

const char* const kCancelled = "%s: %s: cancelled by the progress callback";
const char* const kTooManyVoxels = "%s: %s: more than %llu voxels at depth %u (sbr_import_options.MaxVoxels)";

// The tasks in Morton order: the surface bricks merged with the inside bricks (a brick in both is
// a surface brick).
void ListTasks(const BrickPairList& Pairs, const std::vector<uint64_t>& Inside, std::vector<BrickTask>& Tasks)
{
    const size_t NSurf = Pairs.Bricks();
    Tasks.reserve(NSurf + Inside.size());
    size_t J = 0;
    for (size_t I = 0; I < NSurf || J < Inside.size();)
    {
        const uint64_t SC = I < NSurf ? Pairs.Pairs[Pairs.Start[I]].Brick : UINT64_MAX;
        const uint64_t IC = J < Inside.size() ? Inside[J] >> 1 : UINT64_MAX;
        if (SC <= IC)
        {
            Tasks.push_back(BrickTask{SC, Pairs.Start[I], Pairs.Start[I + 1], false});
            ++I;
            if (IC == SC) ++J;
        }
        else
        {
            Tasks.push_back(BrickTask{IC, 0, 0, (Inside[J] & 1) != 0});
            ++J;
        }
    }
}

// Copies the bricks' records, in task order, from the workers' pages into Out.
void Concatenate(const BrickContext& C, const std::vector<BrickPlace>& Places, const std::vector<WorkerPages>& Pages,
                 uint32_t Threads, VoxelList& Out)
{
    const size_t NB = Places.size();
    Out.Codes.Allocate(Out.Mem, std::max<size_t>(1, Out.Count));
    if (C.WantC) Out.Colours.Allocate(Out.Mem, std::max<size_t>(1, Out.Count));
    if (C.WantN) Out.Normals.Allocate(Out.Mem, std::max<size_t>(1, Out.Count));
    if (C.Solid) Out.Levels.Allocate(Out.Mem, std::max<size_t>(1, Out.Count));
    if (C.WantM) Out.Materials.Allocate(Out.Mem, std::max<size_t>(1, Out.Count));
    std::vector<uint64_t> Dst(NB + 1, 0);
    for (size_t B = 0; B < NB; ++B) Dst[B + 1] = Dst[B] + Places[B].Count;
    // Two halves of the bricks, on two workers for a large list.
    const uint32_t Workers = Threads > 1 && Out.Count > (1u << 16) ? 2 : 1;
    ParallelFor(2, Workers, [&](size_t Half, uint32_t) {
        for (size_t B = Half ? NB / 2 : 0, End = Half ? NB : NB / 2; B < End; ++B)
        {
            const BrickPlace& BP = Places[B];
            if (!BP.Count) continue;
            const WorkerPages::Page& Pg = *Pages[BP.Worker].Pages[BP.Page];
            std::memcpy(Out.Codes.P + Dst[B], Pg.Codes.P + BP.Offset, BP.Count * sizeof(uint64_t));
            if (C.WantC) std::memcpy(Out.Colours.P + Dst[B], Pg.Colours.P + BP.Offset, BP.Count * sizeof(uint32_t));
            if (C.WantN) std::memcpy(Out.Normals.P + Dst[B], Pg.Normals.P + BP.Offset, BP.Count * sizeof(uint32_t));
            if (C.Solid) std::memcpy(Out.Levels.P + Dst[B], Pg.Levels.P + BP.Offset, BP.Count);
            if (C.WantM) std::memcpy(Out.Materials.P + Dst[B], Pg.Materials.P + BP.Offset, BP.Count);
        }
    });
}

// The bricks into the workers' pages (eight tasks a hand-out), then concatenated into Out; the
// pairs are released before the list is allocated.
sbr_result BuildListed(const char* Function, const char* Path, const BrickContext& C, size_t NB,
                       const VoxeliseParams& P, uint32_t Threads, VoxeliseProgress& Prog,
                       std::vector<BrickPair>& Pairs, VoxelList& Out)
{
    constexpr size_t kBatch = 8;
    const uint32_t Workers = uint32_t(std::min<size_t>(Threads, std::max<size_t>(1, NB / 4)));
    std::vector<BrickPlace> Places(NB);
    sbr::Memory OutMem; // malloc/free, huge pages for the large pages; outlives Pages (declared first)
    OutMem.Limit = P.Budget;
    Out.Mem.Limit = P.Budget;
    std::vector<WorkerPages> Pages(Workers);
    std::vector<std::unique_ptr<BrickScratch>> Scratch(Workers);
    std::atomic<size_t> BricksDone{0};
    std::atomic<uint64_t> VoxelCount{0};
    std::atomic<int> Error{0};
    Prog.LastReport = std::chrono::steady_clock::now();
    ParallelFor((NB + kBatch - 1) / kBatch, Workers, [&](size_t Batch, uint32_t W) {
        if (Error.load()) return;
        const size_t First = Batch * kBatch, Last = std::min(NB, First + kBatch);
        try
        {
            if (!Scratch[W]) Scratch[W] = std::make_unique<BrickScratch>(C.LocalN, C.WantM);
            for (size_t Bk = First; Bk < Last; ++Bk)
            {
                BrickPlace& Place = Places[Bk];
                Place.Worker = W;
                PageOutput Dest(C, OutMem, Pages[W], Place);
                const size_t Count = VoxeliseBrick(C, Bk, *Scratch[W], Dest);
                Pages[W].Used += Count;
                Place.Count = Count;
                if (VoxelCount.fetch_add(Count) + Count > P.MaxVoxels)
                {
                    Error = SBR_ERROR_OUT_OF_MEMORY;
                    break;
                }
            }
        }
        catch (const OverBudget&)
        {
            Error = SBR_ERROR_OUT_OF_MEMORY;
            throw; // ParallelFor hands it to the import, which reports the budget
        }
        catch (const std::bad_alloc&)
        {
            Error = SBR_ERROR_OUT_OF_MEMORY;
            return;
        }
        const size_t Done = BricksDone.fetch_add(Last - First) + (Last - First);
        if (W == 0 && Prog.Enabled()) Prog.ReportNowAndThen(0.1 + 0.85 * double(Done) / double(NB));
    });
    if (Error)
        return Fail(SBR_ERROR_OUT_OF_MEMORY, kTooManyVoxels, Function, Path, (unsigned long long)P.MaxVoxels, C.D);
    std::vector<BrickPair>().swap(Pairs);
    Out.Pairs = Out.Represented = 0;
    for (auto& S : Scratch)
        if (S) Out.Pairs += S->Pairs, Out.Represented += S->Represented;
    Out.Count = size_t(VoxelCount.load());
    Concatenate(C, Places, Pages, Threads, Out);
    return SBR_OK;
}

// Streamed: each brick is voxelised into its worker's buffer and built into the SVO at once (a
// task of the bottom-up builder), so no list of all voxels is ever held.
sbr_result BuildStreamed(const char* Function, const char* Path, const BrickContext& C, size_t NB,
                         const VoxeliseParams& P, VoxeliseProgress& Prog, VoxelList& Out)
{
    std::vector<uint64_t> TaskCodes(NB);
    for (size_t I = 0; I < NB; ++I) TaskCodes[I] = C.Tasks[I].Code << C.LocalBits;
    sbr::Memory OutMem; // outlives Bufs (declared first)
    OutMem.Limit = P.Budget;
    std::vector<std::unique_ptr<WorkerBuffer>> Bufs(ThreadCount(P.Build->Threads));
    std::atomic<size_t> Done{0};
    std::atomic<uint64_t> VoxelCount{0};
    const size_t Cap = std::max<size_t>(C.LocalN, C.CellsPerBrick);
    Prog.LastReport = std::chrono::steady_clock::now();
    sbr::CellSource Src;
    Src.Tasks = NB;
    Src.TaskLevel = uint32_t(int(C.D) - C.SBits);
    Src.TaskCodes = TaskCodes.data();
    Src.Colours = C.WantC;
    Src.Normals = C.WantN;
    const sbr_channel_desc Material = MaterialChannelDesc();
    if (C.WantM)
    {
        Src.Channels = &Material;
        Src.ChannelCount = 1;
    }
    Src.Produce = [&](size_t Bk, uint32_t W, sbr::CellSpan& Sp) {
        if (!Bufs[W])
        {
            auto B = std::make_unique<WorkerBuffer>();
            B->Codes.Allocate(OutMem, Cap);
            if (C.WantC) B->Colours.Allocate(OutMem, Cap);
            if (C.WantN) B->Normals.Allocate(OutMem, Cap);
            if (C.Solid) B->Levels.Allocate(OutMem, Cap);
            if (C.WantM) B->Materials.Allocate(OutMem, Cap);
            B->Values[0] = B->Materials.P;
            B->Scratch = std::make_unique<BrickScratch>(C.LocalN, C.WantM);
            Bufs[W] = std::move(B);
        }
        WorkerBuffer& B = *Bufs[W];
        const size_t Count = VoxeliseBrick(C, Bk, *B.Scratch, B);
        if (VoxelCount.fetch_add(Count) + Count > P.MaxVoxels) throw LimitReached{};
        Sp = sbr::CellSpan{B.Codes.P, B.Colours.P, B.Normals.P, B.Levels.P, Count, C.WantM ? B.Values : nullptr};
        const size_t Dn = Done.fetch_add(1) + 1;
        if (W == 0 && Prog.Enabled() && (Dn & 15) == 0) Prog.ReportNowAndThen(0.1 + 0.85 * double(Dn) / double(NB));
    };
    sbr_result R = SBR_OK;
    try
    {
        R = sbr::CreateSceneFromCellSource(Function, P.Build, Src, P.OutScene, P.Budget);
    }
    catch (const OverBudget&)
    {
        throw; // the import reports the budget
    }
    catch (const LimitReached&)
    {
        return Fail(SBR_ERROR_OUT_OF_MEMORY, kTooManyVoxels, Function, Path, (unsigned long long)P.MaxVoxels, C.D);
    }
    catch (const std::bad_alloc&)
    {
        return Fail(SBR_ERROR_OUT_OF_MEMORY, "%s: %s: out of memory building the scene", Function, Path);
    }
    if (Prog.Stopped) throw Cancelled{};
    if (R != SBR_OK) return R;
    Out.Count = size_t(VoxelCount.load());
    Out.Pairs = Out.Represented = 0;
    for (auto& B : Bufs)
        if (B) Out.Pairs += B->Scratch->Pairs, Out.Represented += B->Scratch->Represented;
    return SBR_OK;
}

// Solid: the crossings into Cols and the inside bricks into Inside.
sbr_result SolidPass(const char* Function, const char* Path, const Mesh& M, const std::vector<double>& GP,
                     const VoxeliseParams& P, int SBits, uint32_t Threads, SolidColumns& Cols,
                     std::vector<uint64_t>& Inside)
{
    const uint32_t D = P.G.Depth;
    const uint64_t WorkCap = 4 * P.MaxVoxels + (uint64_t(1) << 24);
    const int E = BuildColumns(M, GP, D, SBits, Threads, WorkCap, Cols);
    if (E == SBR_ERROR_INVALID_ARGUMENT)
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: %s: the mesh reaches too far outside the grid for a solid fill",
                    Function, Path);
    if (E)
        return Fail(SBR_ERROR_OUT_OF_MEMORY,
                    "%s: %s: the solid fill at depth %u would exceed %llu column crossings (sbr_import_options.MaxVoxels)",
                    Function, Path, D, (unsigned long long)WorkCap);
    if (!InsideBricks(Cols, SBits, uint64_t(1) << (int(D) - SBits), P.MaxVoxels, Inside))
        return Fail(SBR_ERROR_OUT_OF_MEMORY,
                    "%s: %s: the solid at depth %u would exceed %llu cells (sbr_import_options.MaxVoxels)", Function,
                    Path, D, (unsigned long long)P.MaxVoxels);
    return SBR_OK;
}

sbr_result VoxeliseAll(const char* Function, const char* Path, const Mesh& M, const VoxeliseParams& P,
                       VoxeliseProgress& Prog, VoxelList& Out)
{
    const uint32_t D = P.G.Depth;
    const int SBits = std::min<int>(kBrickBits, int(D));
    const int CBits = int(D) - SBits; // brick grid depth
    const double InvVS = 1.0 / P.G.VoxelSize;

    // Grid coordinates of every vertex (voxel units), and the same on the brick grid (exact: a
    // power-of-two scale).
    const size_t NV = M.Verts.size(), NT = M.Tris.size();
    std::vector<double> GP(NV * 3), BP(NV * 3);
    const double BScale = std::ldexp(1.0, -SBits);
    for (size_t I = 0; I < NV; ++I)
        for (int K = 0; K < 3; ++K)
        {
            double G = (M.Verts[I].P[K] - P.G.Origin[K]) * InvVS;
            GP[I * 3 + size_t(K)] = G;
            BP[I * 3 + size_t(K)] = G * BScale;
        }
    const uint32_t Threads = ThreadCount(P.Threads);
    // The material channel's value of each material (checked: a u8 channel holds 0..255).
    std::vector<uint8_t> MaterialOf;
    if (P.Material)
    {
        MaterialOf.resize(M.Materials.size());
        for (uint32_t I = 0; I < M.Materials.size(); ++I) MaterialOf[I] = uint8_t(std::min<uint32_t>(MaterialValue(M, I), 255));
        for (const Prim& Pr : M.Prims) // the primitives with triangles
        {
            const uint32_t I = Pr.Material, V = MaterialValue(M, I);
            if (V > 255)
                return Fail(SBR_ERROR_UNSUPPORTED,
                            "%s: %s: a primitive uses %s %u; the \"material\" channel (SBR_IMPORT_MATERIAL) holds "
                            "indices 0..255",
                            Function, Path, M.Materials[I].Source >= 0 ? "material" : "the default material, index",
                            V);
        }
    }

    PairChunks Chunks;
    const int E = FindBrickPairs(M, BP, SBits, CBits, P.MaxVoxels, Threads, Chunks);
    Prog.Report(0.1);
    if (E)
        return Fail(SBR_ERROR_OUT_OF_MEMORY,
                    "%s: %s: the surface at depth %u would exceed %llu voxels (sbr_import_options.MaxVoxels)", Function,
                    Path, D, (unsigned long long)P.MaxVoxels);
    Out.Degenerate = 0;
    for (uint64_t X : Chunks.Degenerate) Out.Degenerate += X;
    if (Out.Degenerate == NT)
        return Fail(SBR_ERROR_CORRUPT, "%s: %s: all %zu triangles have zero area", Function, Path, NT);
    BrickPairList Pairs;
    SortBrickPairs(Chunks, Pairs);

    SolidColumns Cols;
    std::vector<uint64_t> Inside;
    if (P.Solid)
    {
        if (sbr_result R = SolidPass(Function, Path, M, GP, P, SBits, Threads, Cols, Inside)) return R;
        Out.OpenColumns = Cols.OpenColumns;
    }
    std::vector<BrickTask> Tasks;
    ListTasks(Pairs, Inside, Tasks);
    std::vector<uint64_t>().swap(Inside);

    BrickContext C;
    C.M = &M;
    C.GP = GP.data();
    C.D = D;
    C.SBits = SBits;
    C.LocalBits = 3 * SBits;
    C.LocalN = size_t(1) << C.LocalBits;
    C.Bricks1 = uint64_t(1) << CBits;
    C.WantC = P.Colour;
    C.WantN = P.Normal;
    C.WantM = P.Material;
    C.MaterialOf = MaterialOf.data();
    C.Solid = P.Solid;
    C.CellLevel = std::max(uint32_t(CBits), std::min<uint32_t>(D, 4));
    C.CellsPerBrick = 1u << (3 * (C.CellLevel - uint32_t(CBits)));
    C.InteriorNormal = SBR_PackNormal(sbrv3{0, 1, 0});
    for (uint32_t I = 0; I < 32; ++I) C.Spread5[I] = uint32_t(SpreadBits3(I));
    C.Pairs = Pairs.Pairs.data();
    C.Tasks = Tasks.data();
    C.Cols = &Cols;
    if (P.OutScene) return BuildStreamed(Function, Path, C, Tasks.size(), P, Prog, Out);
    return BuildListed(Function, Path, C, Tasks.size(), P, Threads, Prog, Pairs.Pairs, Out);
}

} // namespace

Grid BoundingCubeGrid(const double Min[3], const double Max[3], uint32_t Depth)
{
    double Side = 0;
    for (int K = 0; K < 3; ++K) Side = std::max(Side, Max[K] - Min[K]);
    if (!(Side > 0)) Side = 1; // a single point: any cube around it
    Grid G;
    const double N = std::ldexp(1.0, int(Depth));
    G.VoxelSize = Side / N;
    for (int K = 0; K < 3; ++K) G.Origin[K] = 0.5 * (Min[K] + Max[K]) - 0.5 * Side;
    G.Depth = Depth;
    return G;
}

sbr_result Voxelise(const char* Function, const char* Path, const Mesh& M, const VoxeliseParams& P, VoxelList& Out)
{
    VoxeliseProgress Prog;
    Prog.Reporter.Fn = P.Progress;
    Prog.Reporter.UserData = P.ProgressUserData;
    Prog.Base = P.ProgressBase;
    Prog.Span = P.ProgressSpan;
    try
    {
        return VoxeliseAll(Function, Path, M, P, Prog, Out);
    }
    catch (const Cancelled&)
    {
        return Fail(SBR_ERROR_CANCELLED, kCancelled, Function, Path);
    }
}

} // namespace import
} // namespace sbr
