// W3B and W3B-L (batch edits): W3's coordinates handed to SBR_InsertVoxels and SBR_DeleteVoxels
// as one array (threads 1 and 2), in 1,000-entry calls, and with colours and normals for every
// entry on the shell with attributes (and those entries as single calls, the batch's reference);
// W3B-L the same at d = 12 with 4,000,000 coordinates.
#include "bench.h"

#include <algorithm>
#include <cstring>
#include <set>

namespace bench {
namespace {

// Every block's words (nodes, attribute offsets, far pointers, records), to tell which an edit changed.
struct BlockWords
{
    std::vector<std::vector<uint8_t>> B;
    void Take(const sbr_svo* S)
    {
        sbr_change_info I{};
        Check(SBR_TakeChanges(const_cast<sbr_svo*>(S), nullptr, 0, &I), "SBR_TakeChanges");
        B.assign(I.Blocks, {});
        for (uint32_t K = 0; K < I.Blocks; ++K) B[K] = Words(S, K);
    }
    static std::vector<uint8_t> Words(const sbr_svo* S, uint32_t K)
    {
        sbr_block_data D{};
        Check(SBR_GetBlockData(S, K, &D), "SBR_GetBlockData");
        std::vector<uint8_t> W;
        auto Put = [&W](const void* P, size_t N) {
            if (N) W.insert(W.end(), static_cast<const uint8_t*>(P), static_cast<const uint8_t*>(P) + N);
        };
        Put(D.Nodes, size_t(D.NodeCount) * 4);
        if (D.AttrBase) Put(D.AttrBase, size_t(D.NodeCount) * 4);
        Put(D.FarPtrs, size_t(D.FarPtrCount) * 8);
        Put(D.AttrRecords, size_t(D.AttrBytes));
        return W;
    }
    // Blocks whose words differ from the ones taken (new blocks count).
    uint64_t Touched(const sbr_svo* S) const
    {
        sbr_change_info I{};
        Check(SBR_TakeChanges(const_cast<sbr_svo*>(S), nullptr, 0, &I), "SBR_TakeChanges");
        uint64_t N = 0;
        for (uint32_t K = 0; K < I.Blocks; ++K)
        {
            if (K >= B.size()) { ++N; continue; }
            const std::vector<uint8_t> W = Words(S, K);
            const size_t L = std::min(W.size(), B[K].size());
            N += W.size() > B[K].size() || std::memcmp(W.data(), B[K].data(), L) != 0; // growth or a changed word
        }
        return N;
    }
};

// Distinct blocks the change list names (taken, so that the list is empty after).
uint64_t UploadBlocks(sbr_svo* S)
{
    sbr_change_info I{};
    Check(SBR_TakeChanges(S, nullptr, 0, &I), "SBR_TakeChanges");
    std::vector<sbr_block_change> C(I.ChangedBlocks);
    Check(SBR_TakeChanges(S, C.data(), C.size(), &I), "SBR_TakeChanges");
    std::set<uint32_t> B;
    for (const sbr_block_change& X : C) B.insert(X.Block);
    return B.size();
}

struct Config
{
    const char* Workload;
    const char* Variant;
    uint32_t D;
    uint64_t ExpectIns, ExpectDel;
    uint32_t Threads;
    size_t Chunk;   // entries per call (0: one call)
    bool Attrs;     // the shell with colours and normals, values for every entry
    bool Single = false; // the same entries through SBR_InsertVoxel / SBR_DeleteVoxel, in array order (the batch's reference)
};

void RunBatch(const Options& O, const Config& C, const std::vector<sbr_ivec3>& V)
{
    const sbr_sphere_params P = SphereParams(C.D);
    const size_t Count = V.size();
    std::vector<uint32_t> Colours;
    std::vector<sbrv3> Normals;
    if (C.Attrs)
        for (size_t I = 0; I < Count; ++I)
        {
            Colours.push_back(0xFF000000u | uint32_t(I * 2654435761u) >> 8);
            const float A = float(I % 360) * 0.0174533f;
            Normals.push_back(sbrv3{std::cos(A), 0.6f, std::sin(A)});
        }
    std::vector<double> InsNs, DelNs, InsCpuNs, DelCpuNs;
    uint64_t Before = 0, AfterIns = 0, AfterDel = 0, MemBefore = 0, MemIns = 0, MemDel = 0, Upload = 0, Touched = 0, ChangedIns = 0, ChangedDel = 0;
    for (int Rep = 0; Rep < O.Reps; ++Rep)
    {
        SceneHolder S;
        Build(Shape::Shell, C.D, 0, P, S, C.Attrs);
        MemBefore = TotalBytes(S.S);
        Before = ActiveVoxels(S.S);
        BlockWords Snap;
        if (Rep == 0) Snap.Take(S.S);
        sbr_batch_options Opt{};
        Opt.Threads = C.Threads;
        const size_t Step = C.Chunk ? C.Chunk : Count;
        ChangedIns = ChangedDel = 0;
        auto T0 = Clock::now();
        double C0 = CpuSeconds();
        for (size_t I = 0; I < Count; I += Step)
        {
            sbr_voxel_values Vals{};
            if (C.Attrs)
            {
                Vals.Colours = Colours.data() + I;
                Vals.Normals = Normals.data() + I;
            }
            sbr_batch_result R{};
            if (C.Single)
            {
                const sbr_voxel_attr A{C.Attrs ? Colours[I] : 0u, C.Attrs ? Normals[I] : sbrv3{0, 0, 0}};
                Check(SBR_InsertVoxel(S.S, V[I], &A), "SBR_InsertVoxel");
                continue;
            }
            Check(SBR_InsertVoxels(S.S, V.data() + I, std::min(Step, Count - I), C.Attrs ? &Vals : nullptr, &Opt, &R), "SBR_InsertVoxels");
            ChangedIns += R.VoxelsChanged;
        }
        InsNs.push_back(MsSince(T0) * 1e6 / double(Count));
        InsCpuNs.push_back((CpuSeconds() - C0) * 1e9 / double(Count));
        AfterIns = ActiveVoxels(S.S);
        if (C.Single) ChangedIns = AfterIns - Before;
        MemIns = TotalBytes(S.S);
        if (Rep == 0)
        {
            Touched = Snap.Touched(S.S);
            Upload = UploadBlocks(S.S);
        }
        T0 = Clock::now();
        C0 = CpuSeconds();
        for (size_t I = 0; I < Count; I += Step)
        {
            sbr_batch_result R{};
            if (C.Single)
            {
                Check(SBR_DeleteVoxel(S.S, V[I]), "SBR_DeleteVoxel");
                continue;
            }
            Check(SBR_DeleteVoxels(S.S, V.data() + I, std::min(Step, Count - I), &Opt, &R), "SBR_DeleteVoxels");
            ChangedDel += R.VoxelsChanged;
        }
        if (C.Single) ChangedDel = AfterIns - ActiveVoxels(S.S);
        DelNs.push_back(MsSince(T0) * 1e6 / double(Count));
        DelCpuNs.push_back((CpuSeconds() - C0) * 1e9 / double(Count));
        AfterDel = ActiveVoxels(S.S);
        MemDel = TotalBytes(S.S);
        if (Rep == 0) Check(SBR_ValidateScene(S.S), "SBR_ValidateScene");
    }
    const bool Ok = AfterIns == C.ExpectIns && AfterDel == C.ExpectDel && ChangedIns == AfterIns - Before && ChangedDel == AfterIns - AfterDel;
    JsonLine J;
    J.Add("workload", C.Workload).Add("variant", C.Variant).Add("d", C.D).Add("N", 1u << C.D).Add("start", "W2_sphere_shell")
        .Add("attributes", C.Attrs ? "colour+normal for every entry" : "none").Add("threads", C.Threads)
        .Add("entries", uint64_t(Count)).Add("entries_per_call", uint64_t(C.Single ? 1 : C.Chunk ? C.Chunk : Count)).Add("seed", 42)
        .Add("reps", O.Reps).Add("ns_per_insert", Median(InsNs)).Add("ns_per_insert_all", InsNs)
        .Add("ns_per_delete", Median(DelNs)).Add("ns_per_delete_all", DelNs)
        .Add("cpu_ns_per_insert", Median(InsCpuNs)).Add("cpu_ns_per_delete", Median(DelCpuNs))
        .Add("active_after_insert", AfterIns).Add("active_after_delete", AfterDel)
        .Add("expected_after_insert", C.ExpectIns).Add("expected_after_delete", C.ExpectDel)
        .Add("voxels_changed_insert", ChangedIns).Add("voxels_changed_delete", ChangedDel)
        .Add("count_ok", Ok)
        .Add("mem_bytes_before", MemBefore).Add("mem_bytes_after_insert", MemIns).Add("mem_bytes_after_delete", MemDel)
        .Add("upload_blocks", Upload).Add("blocks_touched", Touched);
    J.Print();
}

std::vector<sbr_ivec3> Coordinates(uint32_t D, size_t Count)
{
    EditGen G{42, 1u << D};
    std::vector<sbr_ivec3> V(Count);
    for (sbr_ivec3& C : V) C = G.Voxel();
    return V;
}

} // namespace

void RunW3B(const Options& O)
{
    const std::vector<sbr_ivec3> V = Coordinates(10, 1000000);
    for (uint32_t T : O.Threads) RunBatch(O, Config{"W3B_batch_edits", "batch", 10, 4997846, 3998763, T, 0, false}, V);
    RunBatch(O, Config{"W3B_batch_edits", "batch_1000", 10, 4997846, 3998763, 1, 1000, false}, V);
    // Not a count of WORKLOADS.md: the shell with attributes has the same voxels.
    for (uint32_t T : O.Threads) RunBatch(O, Config{"W3B_batch_edits", "batch_colour", 10, 4997846, 3998763, T, 0, true}, V);
    // The batch_colour entries as single calls: the reference of its time and bytes.
    RunBatch(O, Config{"W3B_batch_edits", "single_colour", 10, 4997846, 3998763, 1, 1, true, true}, V);
}

void RunW3BL(const Options& O)
{
    const std::vector<sbr_ivec3> V = Coordinates(12, 4000000);
    for (uint32_t T : O.Threads) RunBatch(O, Config{"W3BL_batch_edits", "batch_large", 12, 68035572, 64035784, T, 0, false}, V);
}

} // namespace bench
