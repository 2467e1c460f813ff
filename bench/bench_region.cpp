// Region copy and paste (not a workload of WORKLOADS.md; issue 19's figures): SBR_CopyRegion and
// SBR_PasteRegion of a 256^3 box of the W5 bunny at d = 10, and the viewer's undo of a radius-32
// brush on the coloured W2 shell at d = 10 (copy of the brush's box, the brush, paste-replace of
// the copy), against the undo it replaces (every voxel of the box recorded with SBR_QueryVoxel and
// restored with single-voxel calls). Counts are checked: an undone scene holds the voxels it held.
// Every call also reports its CPU time (one thread): on a loaded machine its wall time includes
// the waits for a core.
#include "bench.h"

#include <algorithm>
#include <cstdint>

namespace bench {

namespace {

struct Region
{
    sbr_svo* S = nullptr;
    Region() = default;
    Region(const Region&) = delete;
    Region& operator=(const Region&) = delete;
    ~Region() { SBR_DestroyScene(S); }
};

uint64_t Checksum(const sbr_svo* S)
{
    sbr_scene_stats St{};
    Check(SBR_GetSceneStats(S, &St), "SBR_GetSceneStats");
    return St.Voxels * 1000003u + St.Leaves;
}

// Copies and pastes of the box [Min, Min + 256) of the bunny, each timed O.Reps times; a paste
// is undone (untimed) by pasting back a copy of the box it overwrote.
void RegionCopyPaste(const Options& O, sbr_svo* S, const char* Variant, sbr_ivec3 Min, sbr_ivec3 To)
{
    const int32_t Side = 256;
    const sbr_ivec3 Max = {Min.X + Side - 1, Min.Y + Side - 1, Min.Z + Side - 1};
    std::vector<double> CopyMs, BackMs, ReplaceMs, UnionMs, CopyCpu, BackCpu, ReplaceCpu, UnionCpu;
    uint64_t CopyBytes = 0, CopyVoxels = 0, Changed = 0, BackChanged = 0;
    const uint64_t Before = Checksum(S);
    for (int R = 0; R < O.Reps; ++R)
    {
        Region C;
        double C0 = CpuSeconds();
        auto T0 = Clock::now();
        Check(SBR_CopyRegion(S, Min, Max, &C.S), "SBR_CopyRegion");
        CopyMs.push_back(MsSince(T0));
        CopyCpu.push_back((CpuSeconds() - C0) * 1000);
        CopyBytes = TotalBytes(C.S);
        CopyVoxels = ActiveVoxels(C.S);
        sbr_paste_result PR{};
        C0 = CpuSeconds();
        T0 = Clock::now();
        Check(SBR_PasteRegion(S, C.S, Min, SBR_PASTE_REPLACE, &PR), "SBR_PasteRegion"); // where it came from
        BackMs.push_back(MsSince(T0));
        BackCpu.push_back((CpuSeconds() - C0) * 1000);
        BackChanged = PR.VoxelsChanged;
        for (const sbr_paste_mode M : {SBR_PASTE_REPLACE, SBR_PASTE_UNION})
        {
            Region Keep;
            Check(SBR_CopyRegion(S, To, {To.X + Side - 1, To.Y + Side - 1, To.Z + Side - 1}, &Keep.S), "SBR_CopyRegion");
            C0 = CpuSeconds();
            T0 = Clock::now();
            Check(SBR_PasteRegion(S, C.S, To, M, &PR), "SBR_PasteRegion");
            (M == SBR_PASTE_REPLACE ? ReplaceMs : UnionMs).push_back(MsSince(T0));
            (M == SBR_PASTE_REPLACE ? ReplaceCpu : UnionCpu).push_back((CpuSeconds() - C0) * 1000);
            if (M == SBR_PASTE_REPLACE) Changed = PR.VoxelsChanged;
            Check(SBR_PasteRegion(S, Keep.S, To, SBR_PASTE_REPLACE, nullptr), "SBR_PasteRegion");
        }
        if (Checksum(S) != Before) throw BenchError("region: the bunny differs after pasting the overwritten boxes back");
    }
    sbr_edit_stats Es{};
    Check(SBR_GetEditStats(S, &Es), "SBR_GetEditStats");
    JsonLine().Add("workload", "region_copy_paste").Add("target", "W5_bunny").Add("d", 10).Add("box", Side)
        .Add("variant", Variant).Add("min", std::to_string(Min.X) + "," + std::to_string(Min.Y) + "," + std::to_string(Min.Z))
        .Add("to", std::to_string(To.X) + "," + std::to_string(To.Y) + "," + std::to_string(To.Z)).Add("reps", O.Reps)
        .Add("copy_ms", Median(CopyMs)).Add("copy_ms_min", *std::min_element(CopyMs.begin(), CopyMs.end()))
        .Add("copy_cpu_ms", Median(CopyCpu)).Add("paste_back_cpu_ms", Median(BackCpu)).Add("paste_replace_cpu_ms", Median(ReplaceCpu))
        .Add("paste_union_cpu_ms", Median(UnionCpu))
        .Add("copy_bytes", CopyBytes).Add("copy_voxels", CopyVoxels)
        .Add("paste_back_ms", Median(BackMs)).Add("paste_back_changed", BackChanged)
        .Add("paste_replace_ms", Median(ReplaceMs)).Add("paste_replace_changed", Changed)
        .Add("paste_union_ms", Median(UnionMs)).Add("counts_ok", true).Print();
}

// The viewer's box for a brush of radius R at C: grown by one voxel, corners on multiples of 16.
void UndoBox(sbr_ivec3 C, int32_t R, int32_t N, sbr_ivec3& Lo, sbr_ivec3& Hi)
{
    auto Down = [](int32_t V) { return std::max(V & ~15, 0); };
    auto Up = [N](int32_t V) { return std::min((V + 15) & ~15, N) - 1; };
    Lo = {Down(C.X - R - 1), Down(C.Y - R - 1), Down(C.Z - R - 1)};
    Hi = {Up(C.X + R + 2), Up(C.Y + R + 2), Up(C.Z + R + 2)};
}

// The undo the viewer used before regions: every voxel of the box queried, then restored.
double QueryUndo(sbr_svo* S, const sbr_brush& B, sbr_ivec3 Lo, sbr_ivec3 Hi, uint64_t& Bytes, double& RecordMs)
{
    std::vector<sbr_ivec3> Vox;
    std::vector<sbr_voxel_info> Info;
    auto T0 = Clock::now();
    for (int32_t Z = Lo.Z; Z <= Hi.Z; ++Z)
        for (int32_t Y = Lo.Y; Y <= Hi.Y; ++Y)
            for (int32_t X = Lo.X; X <= Hi.X; ++X)
            {
                sbr_voxel_info V{};
                Check(SBR_QueryVoxel(S, {X, Y, Z}, &V), "SBR_QueryVoxel");
                if (!V.Occupied) continue;
                Vox.push_back({X, Y, Z});
                Info.push_back(V);
            }
    RecordMs = MsSince(T0);
    Bytes = Vox.size() * (sizeof(sbr_ivec3) + sizeof(sbr_voxel_info));
    Check(SBR_ApplyBrush(S, &B, nullptr), "SBR_ApplyBrush");
    T0 = Clock::now();
    size_t K = 0;
    for (int32_t Z = Lo.Z; Z <= Hi.Z; ++Z)
        for (int32_t Y = Lo.Y; Y <= Hi.Y; ++Y)
            for (int32_t X = Lo.X; X <= Hi.X; ++X)
            {
                if (K < Vox.size() && Vox[K].X == X && Vox[K].Y == Y && Vox[K].Z == Z)
                {
                    ++K;
                    continue;
                }
                sbr_voxel_info Now{};
                Check(SBR_QueryVoxel(S, {X, Y, Z}, &Now), "SBR_QueryVoxel");
                if (Now.Occupied) Check(SBR_DeleteVoxel(S, {X, Y, Z}), "SBR_DeleteVoxel");
            }
    for (size_t I = 0; I < Vox.size(); ++I)
    {
        sbr_voxel_info Now{};
        Check(SBR_QueryVoxel(S, Vox[I], &Now), "SBR_QueryVoxel");
        if (Now.Occupied && Now.Colour == Info[I].Colour && Now.Normal.X == Info[I].Normal.X && Now.Normal.Y == Info[I].Normal.Y &&
            Now.Normal.Z == Info[I].Normal.Z)
            continue;
        sbr_voxel_attr A{Info[I].Colour, Info[I].Normal};
        Check(SBR_InsertVoxel(S, Vox[I], &A), "SBR_InsertVoxel");
    }
    return MsSince(T0);
}

// Brush I of the undo figures: radius R at a point of the shell (radius 0.45 N), alternately
// an add and a remove; C is its centre voxel.
sbr_brush ShellBrush(int I, int32_t N, int32_t R, sbr_ivec3& C)
{
    const double A = 0.7 * I, Bt = 0.3 + 0.17 * I;
    C = {int32_t(N / 2 + 0.45 * N * std::cos(A) * std::cos(Bt)), int32_t(N / 2 + 0.45 * N * std::sin(Bt)),
         int32_t(N / 2 + 0.45 * N * std::sin(A) * std::cos(Bt))};
    sbr_brush B{};
    B.Shape = SBR_BRUSH_SPHERE;
    B.Op = I % 2 ? SBR_BRUSH_REMOVE : SBR_BRUSH_ADD;
    B.Centre = {C.X + 0.5, C.Y + 0.5, C.Z + 0.5};
    B.Radius = R;
    B.Colour = 0xFF20C040u;
    return B;
}

void RegionUndo()
{
    const uint32_t D = 10;
    const int32_t N = 1 << D, Radius = 32;
    const sbr_sphere_params P = SphereParams(D);
    SceneHolder S;
    Build(Shape::Shell, D, 0, P, S, true);
    const uint64_t Before = Checksum(S.S);
    // Brush centres on the shell (radius 0.45 N), alternately add and remove.
    const int Brushes = 16;
    std::vector<double> RecordMs, BrushMs, UndoMs, UndoCpuMs, Bytes;
    for (int I = 0; I < Brushes; ++I)
    {
        sbr_ivec3 C;
        const sbr_brush B = ShellBrush(I, N, Radius, C);
        sbr_ivec3 Lo, Hi;
        UndoBox(C, Radius, N, Lo, Hi);
        Region Copy;
        auto T0 = Clock::now();
        Check(SBR_CopyRegion(S.S, Lo, Hi, &Copy.S), "SBR_CopyRegion");
        RecordMs.push_back(MsSince(T0));
        Bytes.push_back(double(TotalBytes(Copy.S)));
        T0 = Clock::now();
        Check(SBR_ApplyBrush(S.S, &B, nullptr), "SBR_ApplyBrush");
        BrushMs.push_back(MsSince(T0));
        const double C0 = CpuSeconds();
        T0 = Clock::now();
        Check(SBR_PasteRegion(S.S, Copy.S, Lo, SBR_PASTE_REPLACE, nullptr), "SBR_PasteRegion");
        UndoMs.push_back(MsSince(T0));
        UndoCpuMs.push_back((CpuSeconds() - C0) * 1000);
        if (Checksum(S.S) != Before) throw BenchError("region undo: the shell differs after an undo");
    }
    JsonLine().Add("workload", "region_undo").Add("target", "W2_sphere_shell colour+normal").Add("d", D).Add("radius", Radius)
        .Add("variant", "copy_paste").Add("brushes", Brushes).Add("record_ms", Median(RecordMs)).Add("brush_ms", Median(BrushMs))
        .Add("undo_ms", Median(UndoMs)).Add("undo_ms_max", *std::max_element(UndoMs.begin(), UndoMs.end()))
        .Add("undo_cpu_ms", Median(UndoCpuMs)).Add("undo_cpu_ms_max", *std::max_element(UndoCpuMs.begin(), UndoCpuMs.end()))
        .Add("step_bytes", Median(Bytes)).Add("step_bytes_max", *std::max_element(Bytes.begin(), Bytes.end()))
        .Add("counts_ok", true).Print();
    // The voxel-by-voxel undo, on two of the same brushes (it takes about a second each).
    std::vector<double> QRecord, QUndo, QBytes;
    for (int I = 0; I < 2; ++I)
    {
        sbr_ivec3 C;
        const sbr_brush B = ShellBrush(I, N, Radius, C);
        const sbr_ivec3 Lo = {C.X - Radius - 1, C.Y - Radius - 1, C.Z - Radius - 1}, Hi = {C.X + Radius + 1, C.Y + Radius + 1, C.Z + Radius + 1};
        uint64_t Bt64 = 0;
        double Rec = 0;
        QUndo.push_back(QueryUndo(S.S, B, Lo, Hi, Bt64, Rec));
        QRecord.push_back(Rec);
        QBytes.push_back(double(Bt64));
        if (Checksum(S.S) != Before) throw BenchError("region undo: the shell differs after a voxel-by-voxel undo");
    }
    JsonLine().Add("workload", "region_undo").Add("target", "W2_sphere_shell colour+normal").Add("d", D).Add("radius", Radius)
        .Add("variant", "query_voxels").Add("brushes", 2).Add("record_ms", Median(QRecord)).Add("undo_ms", Median(QUndo))
        .Add("step_bytes", Median(QBytes)).Add("counts_ok", true).Print();
}

} // namespace

void RunRegion(const Options& O)
{
    RegionUndo();
    SceneHolder S;
    if (SBR_ImportGLBFile(O.Mesh.c_str(), 10, nullptr, &S.S) != SBR_OK)
    {
        JsonLine().Add("workload", "region_copy_paste").Add("skipped", true).Add("reason", SBR_GetLastError()).Print();
        return;
    }
    // A box on octants of the scene (whole subtrees copied) and one off them, each pasted at an
    // offset off them.
    RegionCopyPaste(O, S.S, "aligned", {256, 256, 256}, {389, 301, 263});
    RegionCopyPaste(O, S.S, "unaligned", {301, 277, 263}, {389, 301, 263});
}

} // namespace bench
