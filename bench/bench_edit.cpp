// W3 (single-voxel inserts and deletes) and W7 (sphere brushes, then one brush until the GPU copy
// is current; also the same brushes on a scene with colours and normals).
#include "bench.h"

#include <cstring>

namespace bench {
namespace {

// Voxels a sphere brush (centre c, radius r, voxel centres) would change, from point queries.
uint64_t PredictSphere(const sbr_svo* S, double Cx, double Cy, double Cz, double R, bool Add, int32_t N)
{
    uint64_t K = 0;
    for (int32_t Z = int32_t(std::ceil(Cz - R - 0.5)); Z <= int32_t(std::floor(Cz + R - 0.5)); ++Z)
        for (int32_t Y = int32_t(std::ceil(Cy - R - 0.5)); Y <= int32_t(std::floor(Cy + R - 0.5)); ++Y)
            for (int32_t X = int32_t(std::ceil(Cx - R - 0.5)); X <= int32_t(std::floor(Cx + R - 0.5)); ++X)
            {
                if (X < 0 || Y < 0 || Z < 0 || X >= N || Y >= N || Z >= N) continue;
                double Dx = X + 0.5 - Cx, Dy = Y + 0.5 - Cy, Dz = Z + 0.5 - Cz;
                if (Dx * Dx + Dy * Dy + Dz * Dz > R * R) continue;
                sbr_voxel_info I{};
                Check(SBR_QueryVoxel(S, sbr_ivec3{X, Y, Z}, &I), "SBR_QueryVoxel");
                K += Add ? !I.Occupied : I.Occupied;
            }
    return K;
}

// W7's brush B: an add of radius 8 (even B) or a remove of radius 5 (odd B) at centre V.
sbr_brush W7Brush(const sbr_ivec3& V, uint32_t B)
{
    sbr_brush Br{};
    Br.Shape = SBR_BRUSH_SPHERE;
    Br.Op = B % 2 ? SBR_BRUSH_REMOVE : SBR_BRUSH_ADD;
    Br.Centre = sbr_dvec3{V.X + 0.5, V.Y + 0.5, V.Z + 0.5};
    Br.Radius = B % 2 ? 5 : 8;
    return Br;
}

// W7's brushes on the shell with colours and normals (not a workload of WORKLOADS.md: the same
// brushes where every changed leaf carries attributes and every remove re-derives the normals
// it exposes). The add and remove brushes are timed apart; the counts are checked as W7's.
void RunW7Attributes(const Options& O, const std::vector<sbr_ivec3>& C, uint32_t D)
{
    const uint32_t N = 1u << D, Brushes = uint32_t(C.size() * 2);
    const sbr_sphere_params P = SphereParams(D);
    std::vector<double> Rates, AddMs, RemoveMs;
    uint64_t Changed = 0, Expected = 0;
    for (int Rep = 0; Rep < O.Reps; ++Rep)
    {
        SceneHolder S;
        Build(Shape::Shell, D, 0, P, S, true);
        // The first edit of an attribute scene fills the per-node weights (once): not a brush's cost.
        sbr_brush Warm{};
        Warm.Shape = SBR_BRUSH_BOX;
        Warm.Op = SBR_BRUSH_PAINT;
        Warm.Centre = sbr_dvec3{0.5, 0.5, 0.5};
        Warm.HalfExtent = sbr_dvec3{0.5, 0.5, 0.5};
        Check(SBR_ApplyBrush(S.S, &Warm, nullptr), "SBR_ApplyBrush");
        double TA = 0, TR = 0;
        Changed = 0;
        for (uint32_t B = 0; B < Brushes; ++B)
        {
            sbr_brush Br = W7Brush(C[B / 2], B);
            Br.Colour = 0xFF3080C0u;
            if (Rep == 0) Expected += PredictSphere(S.S, Br.Centre.X, Br.Centre.Y, Br.Centre.Z, Br.Radius, !(B % 2), int32_t(N));
            uint64_t K = 0;
            auto T0 = Clock::now();
            Check(SBR_ApplyBrush(S.S, &Br, &K), "SBR_ApplyBrush");
            (B % 2 ? TR : TA) += MsSince(T0);
            Changed += K;
        }
        AddMs.push_back(TA / (Brushes / 2));
        RemoveMs.push_back(TR / (Brushes / 2));
        Rates.push_back(double(Changed) / ((TA + TR) / 1000.0));
        Check(SBR_ValidateScene(S.S), "SBR_ValidateScene");
    }
    JsonLine J;
    J.Add("workload", "W7_brush_edits").Add("variant", "colour+normal").Add("d", D).Add("N", N)
        .Add("start", "W2_sphere_shell with SBR_SphereColourSampler and SBR_SphereNormalSampler").Add("brushes", Brushes)
        .Add("seed", 44).Add("reps", O.Reps).Add("voxels_changed", Changed).Add("expected_voxels_changed", Expected)
        .Add("count_ok", Changed == Expected).Add("voxels_changed_per_s", Median(Rates))
        .Add("add_ms_per_brush", Median(AddMs)).Add("remove_ms_per_brush", Median(RemoveMs));
    J.Print();
}

} // namespace

void RunW3(const Options& O)
{
    const uint32_t D = 10, N = 1u << D, Count = 1000000;
    const sbr_sphere_params P = SphereParams(D);
    EditGen G{42, N};
    std::vector<sbr_ivec3> V(Count);
    for (sbr_ivec3& C : V) C = G.Voxel();
    std::vector<double> InsNs, DelNs, CompactMs, InsCpuNs, DelCpuNs, QueryNs;
    uint64_t Before = 0, AfterIns = 0, AfterDel = 0, MemBefore = 0, MemIns = 0, MemDel = 0, MemCompact = 0;
    uint64_t Compactions = 0;
    for (int Rep = 0; Rep < O.Reps; ++Rep)
    {
        SceneHolder S;
        Build(Shape::Shell, D, 0, P, S);
        Before = ActiveVoxels(S.S);
        MemBefore = TotalBytes(S.S);
        auto T0 = Clock::now();
        double C0 = CpuSeconds();
        for (const sbr_ivec3& C : V) Check(SBR_InsertVoxel(S.S, C, nullptr), "SBR_InsertVoxel");
        InsNs.push_back(MsSince(T0) * 1e6 / Count);
        InsCpuNs.push_back((CpuSeconds() - C0) * 1e9 / Count);
        AfterIns = ActiveVoxels(S.S);
        MemIns = TotalBytes(S.S);
        // The descent alone, for comparison: a point query at each coordinate the deletes visit.
        T0 = Clock::now();
        uint64_t Found = 0;
        for (const sbr_ivec3& C : V)
        {
            sbr_voxel_info I{};
            Check(SBR_QueryVoxel(S.S, C, &I), "SBR_QueryVoxel");
            Found += I.Occupied;
        }
        QueryNs.push_back(MsSince(T0) * 1e6 / Count);
        if (Found != Count) throw BenchError("W3: a query after the inserts found an empty voxel");
        T0 = Clock::now();
        C0 = CpuSeconds();
        for (const sbr_ivec3& C : V) Check(SBR_DeleteVoxel(S.S, C), "SBR_DeleteVoxel");
        DelNs.push_back(MsSince(T0) * 1e6 / Count);
        DelCpuNs.push_back((CpuSeconds() - C0) * 1e9 / Count);
        AfterDel = ActiveVoxels(S.S);
        MemDel = TotalBytes(S.S);
        sbr_edit_stats E{};
        Check(SBR_GetEditStats(S.S, &E), "SBR_GetEditStats");
        Compactions = E.Compactions;
        T0 = Clock::now();
        Check(SBR_CompactScene(S.S), "SBR_CompactScene");
        CompactMs.push_back(MsSince(T0));
        MemCompact = TotalBytes(S.S);
        Check(SBR_ValidateScene(S.S), "SBR_ValidateScene");
    }
    JsonLine J;
    J.Add("workload", "W3_edits").Add("d", D).Add("N", N).Add("start", "W2_sphere_shell").Add("variant", "SBR_InsertVoxel/SBR_DeleteVoxel")
        .Add("threads", 1).Add("inserts", uint64_t(Count)).Add("insert_seed", 42).Add("deletes", uint64_t(Count))
        .Add("delete_order", "insert coordinates, same order").Add("reps", O.Reps)
        .Add("ns_per_insert", Median(InsNs)).Add("ns_per_insert_all", InsNs)
        .Add("ns_per_delete", Median(DelNs)).Add("ns_per_delete_all", DelNs).Add("ns_per_query", Median(QueryNs))
        .Add("cpu_ns_per_insert", Median(InsCpuNs)).Add("cpu_ns_per_delete", Median(DelCpuNs))
        .Add("active_before", Before).Add("active_after_insert", AfterIns).Add("active_after_delete", AfterDel)
        .Add("expected_after_insert", uint64_t(4997846)).Add("expected_after_delete", uint64_t(3998763))
        .Add("count_ok", AfterIns == 4997846 && AfterDel == 3998763)
        .Add("mem_bytes_before", MemBefore).Add("mem_bytes_after_insert", MemIns).Add("mem_bytes_after_delete", MemDel)
        .Add("auto_compactions", Compactions).Add("compact_ms", Median(CompactMs)).Add("mem_bytes_after_compact", MemCompact)
        .Add("first_insert", "(" + std::to_string(V[0].X) + "," + std::to_string(V[0].Y) + "," + std::to_string(V[0].Z) + ")");
    J.Print();
}

void RunW7(const Options& O)
{
    const uint32_t D = 10, N = 1u << D, Brushes = 1000;
    const sbr_sphere_params P = SphereParams(D);
    EditGen G{44, N};
    std::vector<sbr_ivec3> C(Brushes / 2);
    for (sbr_ivec3& V : C) V = G.Voxel();
    std::vector<double> Rates, Ms, CpuRates;
    uint64_t Changed = 0, Expected = 0;
    for (int Rep = 0; Rep < O.Reps; ++Rep)
    {
        SceneHolder S;
        Build(Shape::Shell, D, 0, P, S);
        double T = 0, Cpu = 0;
        Changed = 0;
        for (uint32_t B = 0; B < Brushes; ++B)
        {
            const sbr_brush Br = W7Brush(C[B / 2], B);
            if (Rep == 0) Expected += PredictSphere(S.S, Br.Centre.X, Br.Centre.Y, Br.Centre.Z, Br.Radius, !(B % 2), int32_t(N));
            uint64_t K = 0;
            auto T0 = Clock::now();
            const double C0 = CpuSeconds();
            Check(SBR_ApplyBrush(S.S, &Br, &K), "SBR_ApplyBrush");
            T += MsSince(T0);
            Cpu += CpuSeconds() - C0;
            Changed += K;
        }
        Ms.push_back(T);
        Rates.push_back(double(Changed) / (T / 1000.0));
        CpuRates.push_back(Cpu > 0 ? double(Changed) / Cpu : 0.0);
        Check(SBR_ValidateScene(S.S), "SBR_ValidateScene");
    }
    // One radius-8 brush until the GPU copy of the scene is current: the edit on the CPU
    // (edit_ms), then the change list and the range upload through the staging ring, waiting for
    // the GPU copy to finish (upload_ms). Without a GPU context, a host mirror of the ranges.
    SceneHolder S;
    Build(Shape::Shell, D, 0, P, S);
    sbr_change_info Info{};
    std::vector<sbr_block_change> Ch(4096);
    Check(SBR_TakeChanges(S.S, Ch.data(), Ch.size(), &Info), "SBR_TakeChanges");
    sbr_render_data_options RO{};
    RO.Context = SBR_GL_CONTEXT_HEADLESS;
    sbr_render_data* Rd = nullptr;
    std::string Target;
    if (SBR_CreateRenderData(S.S, &RO, &Rd) == SBR_OK)
    {
        sbr_render_data_info RI{};
        Check(SBR_GetRenderDataInfo(Rd, &RI), "SBR_GetRenderDataInfo");
        Target = std::string("GPU copy (SBR_UpdateRenderDataRanges, waited for) on ") + RI.Renderer;
    }
    else Target = std::string("host mirror of the changed ranges (no GPU context: ") + SBR_GetLastError() + ")";
    std::vector<std::vector<uint8_t>> Mirror;
    if (!Rd) Mirror.assign(Info.Blocks + 8, std::vector<uint8_t>(size_t(1) << 20));
    const sbr_brush Br = W7Brush(C[0], 0);
    auto T0 = Clock::now();
    Check(SBR_ApplyBrush(S.S, &Br, nullptr), "SBR_ApplyBrush");
    const double EditMs = MsSince(T0);
    T0 = Clock::now();
    Check(SBR_TakeChanges(S.S, Ch.data(), Ch.size(), &Info), "SBR_TakeChanges");
    uint64_t Bytes = 0;
    uint32_t Moved = 0;
    if (Rd)
    {
        sbr_gpu_update_stats U{};
        Check(SBR_UpdateRenderDataRanges(Rd, S.S, Ch.data(), size_t(Info.ChangedBlocks), SBR_GPU_UPDATE_WAIT, &U),
              "SBR_UpdateRenderDataRanges");
        Bytes = U.BytesUploaded;
        Moved = U.BlocksMoved;
    }
    else
    {
        if (Mirror.size() < Info.Blocks) Mirror.resize(Info.Blocks, std::vector<uint8_t>(size_t(1) << 20));
        for (uint64_t I = 0; I < Info.ChangedBlocks; ++I)
        {
            sbr_block_data B{};
            Check(SBR_GetBlockData(S.S, Ch[I].Block, &B), "SBR_GetBlockData");
            std::vector<uint8_t>& M = Mirror[Ch[I].Block];
            size_t Lo = size_t(Ch[I].NodeBegin) * 4, Hi = size_t(Ch[I].NodeEnd) * 4;
            std::memcpy(M.data() + Lo, reinterpret_cast<const uint8_t*>(B.Nodes) + Lo, Hi - Lo);
            Bytes += Hi - Lo;
            size_t FLo = size_t(Ch[I].FarPtrBegin) * 8, FHi = size_t(Ch[I].FarPtrEnd) * 8;
            if (FHi > FLo && FHi <= M.size() / 2)
                std::memcpy(M.data() + M.size() / 2 + FLo, reinterpret_cast<const uint8_t*>(B.FarPtrs) + FLo, FHi - FLo);
            Bytes += FHi - FLo;
        }
    }
    const double UploadMs = MsSince(T0);
    SBR_DestroyRenderData(Rd);
    JsonLine J;
    J.Add("workload", "W7_brush_edits").Add("d", D).Add("N", N).Add("start", "W2_sphere_shell").Add("brushes", Brushes)
        .Add("seed", 44).Add("reps", O.Reps).Add("voxels_changed", Changed).Add("expected_voxels_changed", Expected)
        .Add("count_ok", Changed == Expected).Add("brush_ms", Median(Ms)).Add("brush_ms_all", Ms)
        .Add("voxels_changed_per_s", Median(Rates)).Add("voxels_changed_per_cpu_s", Median(CpuRates)).Add("edit_ms", EditMs).Add("upload_ms", UploadMs)
        .Add("upload_bytes", Bytes).Add("upload_target", Target).Add("blocks_moved", Moved)
        .Add("edit_plus_upload_ms", EditMs + UploadMs).Add("target_ms", 2.0)
        .Add("changed_blocks", Info.ChangedBlocks);
    J.Print();
    RunW7Attributes(O, C, D);
}

} // namespace bench
