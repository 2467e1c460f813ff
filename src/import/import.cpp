// SBR_ImportGLBFile: load (gltf_load.cpp), voxelise (voxelise.cpp) and build bottom-up: from
// depth 6 the voxeliser streams its bricks into the builder, below that the sorted list goes to
// CreateSceneFromCells.
#include "core/error.h"
#include "build/cell_source.h"
#include "import/import.h"
#include "core/scene.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

namespace {
double MsSince(std::chrono::steady_clock::time_point T0)
{
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - T0).count();
}

const char* const Fn = "SBR_ImportGLBFile";

// The arguments and options, checked; Opt receives the options (defaults without them).
sbr_result CheckArguments(const char* Path, uint32_t MaxDepth, const sbr_import_options* Options, sbr_svo** OutScene,
                          sbr_import_options& Opt)
{
    if (!OutScene) return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: OutScene is NULL", Fn);
    *OutScene = nullptr;
    if (!Path) return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: Path is NULL", Fn);
    if (MaxDepth < 1 || MaxDepth > SBR_MAX_DEPTH)
        return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: MaxDepth %u outside 1..%d", Fn, MaxDepth, SBR_MAX_DEPTH);
    if (Options) Opt = *Options;
    if (Opt.Flags & ~uint32_t(SBR_IMPORT_SOLID | SBR_IMPORT_NO_COLOUR | SBR_IMPORT_NO_NORMAL | SBR_IMPORT_BOUNDS |
                              SBR_IMPORT_MATERIAL))
        return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: unknown flags 0x%x", Fn, Opt.Flags);
    if (Opt.Flags & SBR_IMPORT_BOUNDS)
    {
        const double B[6] = {Opt.BoundsMin.X, Opt.BoundsMin.Y, Opt.BoundsMin.Z,
                             Opt.BoundsMax.X, Opt.BoundsMax.Y, Opt.BoundsMax.Z};
        for (double V : B)
            if (!std::isfinite(V)) return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: non-finite bounds", Fn);
        if (!(Opt.BoundsMax.X >= Opt.BoundsMin.X && Opt.BoundsMax.Y >= Opt.BoundsMin.Y &&
              Opt.BoundsMax.Z >= Opt.BoundsMin.Z) ||
            std::max({Opt.BoundsMax.X - Opt.BoundsMin.X, Opt.BoundsMax.Y - Opt.BoundsMin.Y,
                      Opt.BoundsMax.Z - Opt.BoundsMin.Z}) <= 0)
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: BoundsMax must exceed BoundsMin", Fn);
    }
    return SBR_OK;
}

// Bounds of the triangles (vertices that no triangle uses do not count).
void TriangleBounds(const sbr::import::Mesh& Mesh, double Mn[3], double Mx[3])
{
    for (int K = 0; K < 3; ++K) Mn[K] = HUGE_VAL, Mx[K] = -HUGE_VAL;
    for (const auto& T : Mesh.Tris)
        for (uint32_t V : T.V)
            for (int K = 0; K < 3; ++K)
            {
                Mn[K] = std::min(Mn[K], Mesh.Verts[V].P[K]);
                Mx[K] = std::max(Mx[K], Mesh.Verts[V].P[K]);
            }
}

// The box of the central 99% of the triangle corners along each axis (a sample of at most about
// a million corners; with fewer than 200 the bounds themselves), and the outlier warning when the
// bounds are over 16 times its largest side.
void CoreBounds(const sbr::import::Mesh& Mesh, const double Mn[3], const double Mx[3], uint32_t MaxDepth,
                sbr_import_stats& S)
{
    double CMn[3] = {Mn[0], Mn[1], Mn[2]}, CMx[3] = {Mx[0], Mx[1], Mx[2]};
    const size_t Corners = Mesh.Tris.size() * 3, Step = std::max<size_t>(1, Corners / (size_t(1) << 20));
    std::vector<double> A;
    A.reserve(Corners / Step + 1);
    const size_t Keep = (Corners / Step) / 200;
    if (Keep > 0)
        for (int K = 0; K < 3; ++K)
        {
            A.clear();
            for (size_t C = 0; C < Corners; C += Step) A.push_back(Mesh.Verts[Mesh.Tris[C / 3].V[C % 3]].P[K]);
            std::nth_element(A.begin(), A.begin() + ptrdiff_t(Keep), A.end());
            CMn[K] = A[Keep];
            std::nth_element(A.begin(), A.end() - 1 - ptrdiff_t(Keep), A.end());
            CMx[K] = A[A.size() - 1 - Keep];
        }
    S.CoreMin = sbr_dvec3{CMn[0], CMn[1], CMn[2]};
    S.CoreMax = sbr_dvec3{CMx[0], CMx[1], CMx[2]};
    const double Side = std::max({Mx[0] - Mn[0], Mx[1] - Mn[1], Mx[2] - Mn[2]});
    const double Core = std::max({CMx[0] - CMn[0], CMx[1] - CMn[1], CMx[2] - CMn[2]});
    if (!(Core > 0) || !(Side > 16 * Core)) return;
    S.Warnings |= SBR_IMPORT_OUTLIERS;
    const double Across = std::ldexp(Core / Side, int(MaxDepth));
    char Size[64];
    if (Across < 1) std::snprintf(Size, sizeof Size, "less than one voxel");
    else std::snprintf(Size, sizeof Size, "about %.0f voxels", Across);
    std::snprintf(S.WarningText, sizeof S.WarningText,
                  "the mesh's bounds (%g, %g, %g)..(%g, %g, %g) are %.0f times the size of the box of 99%% of its "
                  "vertices, (%g, %g, %g)..(%g, %g, %g): a few far vertices shrink the model to %s "
                  "across; to clip them, import with SBR_IMPORT_BOUNDS and BoundsMin/BoundsMax around the part "
                  "wanted (sabre: --bounds)",
                  Mn[0], Mn[1], Mn[2], Mx[0], Mx[1], Mx[2], Side / Core, CMn[0], CMn[1], CMn[2], CMx[0], CMx[1], CMx[2], Size);
}

// The voxeliser's grid and options: the bounding cube of the bounds option, or of the triangles.
sbr_result VoxeliseParamsFor(const char* Path, uint32_t MaxDepth, const sbr_import_options& Opt, const double Mn[3],
                             const double Mx[3], sbr::import::VoxeliseParams& VP)
{
    if (Opt.Flags & SBR_IMPORT_BOUNDS)
    {
        const double BMn[3] = {Opt.BoundsMin.X, Opt.BoundsMin.Y, Opt.BoundsMin.Z};
        const double BMx[3] = {Opt.BoundsMax.X, Opt.BoundsMax.Y, Opt.BoundsMax.Z};
        VP.G = sbr::import::BoundingCubeGrid(BMn, BMx, MaxDepth);
    }
    else
        VP.G = sbr::import::BoundingCubeGrid(Mn, Mx, MaxDepth);
    if (!std::isfinite(VP.G.VoxelSize) || !(VP.G.VoxelSize > 0) || !std::isfinite(VP.G.Origin[0]) ||
        !std::isfinite(VP.G.Origin[1]) || !std::isfinite(VP.G.Origin[2]))
        return sbr::Fail(SBR_ERROR_CORRUPT, "%s: %s: the mesh's extent is not representable", Fn, Path);
    VP.Colour = !(Opt.Flags & SBR_IMPORT_NO_COLOUR);
    VP.Normal = !(Opt.Flags & SBR_IMPORT_NO_NORMAL);
    VP.Material = (Opt.Flags & SBR_IMPORT_MATERIAL) != 0;
    VP.Solid = (Opt.Flags & SBR_IMPORT_SOLID) != 0;
    VP.Threads = Opt.Threads;
    if (Opt.MaxVoxels) VP.MaxVoxels = Opt.MaxVoxels;
    VP.Progress = Opt.Progress;
    VP.ProgressUserData = Opt.ProgressUserData;
    VP.ProgressBase = 0.1;
    VP.ProgressSpan = 0.8;
    return SBR_OK;
}

// A lower bound on what the scene of an import holds, before the voxelisation: a surface of area A
// (in voxels) meets at least A / sqrt(3) voxels, each a leaf record and an eighth of a node word.
// Triangles a bounds box clips may lie outside the grid, so there is none with SBR_IMPORT_BOUNDS.
double EstimateImportBytes(const sbr::import::Mesh& Mesh, const sbr_import_options& Opt, double VoxelSize,
                           uint32_t AttrStride)
{
    if ((Opt.Flags & SBR_IMPORT_BOUNDS) || !(VoxelSize > 0)) return 0;
    double Area = 0;
    for (const sbr::import::Tri& T : Mesh.Tris)
    {
        const double* A = Mesh.Verts[T.V[0]].P;
        const double* B = Mesh.Verts[T.V[1]].P;
        const double* C = Mesh.Verts[T.V[2]].P;
        const double U[3] = {B[0] - A[0], B[1] - A[1], B[2] - A[2]};
        const double V[3] = {C[0] - A[0], C[1] - A[1], C[2] - A[2]};
        const double X = U[1] * V[2] - U[2] * V[1], Y = U[2] * V[0] - U[0] * V[2], Z = U[0] * V[1] - U[1] * V[0];
        Area += 0.5 * std::sqrt(X * X + Y * Y + Z * Z);
    }
    return Area / (VoxelSize * VoxelSize) / 1.7320508075688772 * (double(AttrStride) + 0.5);
}

// The scene the voxel list builds: the grid's exact transform, the options' threads and allocator.
sbr_voxel_list_desc SceneDesc(uint32_t MaxDepth, const sbr_import_options& Opt, const sbr::import::Grid& G)
{
    sbr_voxel_list_desc D{};
    D.MaxDepth = MaxDepth;
    // Root side = the next power of two above the cube, for information; Origin and VoxelSize
    // carry the exact transform.
    const double Side = G.VoxelSize * std::ldexp(1.0, int(MaxDepth));
    D.ScaleExponent = std::min(SBR_MAX_SCALE_EXPONENT, std::max(SBR_MIN_SCALE_EXPONENT, int(std::ceil(std::log2(Side)))));
    D.Origin = sbr_dvec3{G.Origin[0], G.Origin[1], G.Origin[2]};
    D.VoxelSize = G.VoxelSize;
    D.Threads = Opt.Threads;
    D.Allocator = Opt.Allocator;
    D.Sorted = 1;
    return D;
}

sbr_result Import(const char* Path, uint32_t MaxDepth, const sbr_import_options* Options, sbr_svo** OutScene,
                  sbr::Budget& Bud)
{
    sbr_import_options Opt{};
    if (sbr_result R = CheckArguments(Path, MaxDepth, Options, OutScene, Opt)) return R;
    const bool WantC = !(Opt.Flags & SBR_IMPORT_NO_COLOUR), WantN = !(Opt.Flags & SBR_IMPORT_NO_NORMAL);
    const bool WantM = (Opt.Flags & SBR_IMPORT_MATERIAL) != 0;

    auto T0 = std::chrono::steady_clock::now();
    if (Opt.Progress && Opt.Progress(0.0, Opt.ProgressUserData))
        return sbr::Fail(SBR_ERROR_CANCELLED, "%s: %s: cancelled by the progress callback", Fn, Path);
    sbr::import::LoadLimits Lim;
    if (Opt.MaxTriangles) Lim.MaxTriangles = Opt.MaxTriangles;
    if (Opt.MaxImageSide) Lim.MaxImageSide = Opt.MaxImageSide;
    Lim.WantColour = WantC;
    Lim.WantNormal = WantN;
    Lim.WantMaterial = WantM;
    Lim.AllowOutsideURIs = Opt.AllowOutsideURIs != 0;
    sbr::import::Mesh Mesh;
    sbr_result R = sbr::import::LoadGLTF(Fn, Path, Lim, Mesh);
    if (R != SBR_OK) return R;
    const double LoadMs = MsSince(T0);
    std::vector<sbr_palette_entry> Palette; // kept past the mesh, which a listed build frees first
    Palette.swap(Mesh.Palette);
    if (Opt.Progress && Opt.Progress(0.1, Opt.ProgressUserData))
        return sbr::Fail(SBR_ERROR_CANCELLED, "%s: %s: cancelled by the progress callback", Fn, Path);

    double Mn[3], Mx[3];
    TriangleBounds(Mesh, Mn, Mx);
    sbr::import::VoxeliseParams VP;
    if ((R = VoxeliseParamsFor(Path, MaxDepth, Opt, Mn, Mx, VP))) return R;
    sbr_voxel_list_desc D = SceneDesc(MaxDepth, Opt, VP.G);
    sbr::CheckEstimate(Bud, EstimateImportBytes(Mesh, Opt, VP.G.VoxelSize,
                                                4 * (uint32_t(WantC) + uint32_t(WantN)) + uint32_t(WantM)));
    VP.Budget = &Bud;
    // From depth 6 (bricks below the root) the voxeliser streams bricks into the builder.
    sbr_svo* Scene = nullptr;
    sbr::SceneOwner Own(nullptr);
    const bool Streamed = MaxDepth >= 6;
    if (Streamed)
    {
        VP.Build = &D;
        VP.OutScene = &Scene;
    }
    auto T1 = std::chrono::steady_clock::now();
    sbr::import::VoxelList List;
    R = sbr::import::Voxelise(Fn, Path, Mesh, VP, List);
    Own.S = Scene;
    if (R != SBR_OK) return R;
    const double VoxMs = MsSince(T1);
    sbr_import_stats Warn{};
    if (Opt.OutStats && !(Opt.Flags & SBR_IMPORT_BOUNDS)) CoreBounds(Mesh, Mn, Mx, MaxDepth, Warn);
    if (List.Count == 0) return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: %s: no surface inside the bounds", Fn, Path);
    const size_t NTris = Mesh.Tris.size(), NVerts = Mesh.Verts.size();
    auto T2 = std::chrono::steady_clock::now();
    if (!Streamed)
    {
        { sbr::import::Mesh Drop; std::swap(Drop, Mesh); } // free the mesh before the build
        D.Codes = List.Codes.P;
        D.Count = List.Count;
        D.Colours = WantC ? List.Colours.P : nullptr;
        D.Normals = WantN ? List.Normals.P : nullptr;
        const sbr_channel_desc Material = sbr::MaterialChannelDesc();
        const void* Values[1] = {List.Materials.P};
        if (WantM)
        {
            D.Channels = &Material;
            D.ChannelCount = 1;
            D.ChannelValues = Values;
        }
        R = sbr::CreateSceneFromCells(Fn, &D, VP.Solid ? List.Levels.P : nullptr, &Scene, &Bud);
        if (R != SBR_OK)
        {
            // Keep the builder's message (which names Fn too), naming the file.
            std::string Msg = sbr::WithoutPrefix(SBR_GetLastError(), Fn);
            return sbr::Fail(R, "%s: %s: %s", Fn, Path, Msg.c_str());
        }
        Own.S = Scene;
    }
    // The materials' palette (checked entries: the loader clamps them), set as a load sets one.
    if (WantM) sbr::WritePalette(*Scene, 0, uint32_t(Palette.size()), Palette.data());
    if (Opt.Progress) Opt.Progress(1.0, Opt.ProgressUserData); // done: too late to cancel
    if (Opt.OutStats)
    {
        sbr_import_stats& S = *Opt.OutStats;
        S = sbr_import_stats{};
        S.Triangles = NTris;
        S.DegenerateTriangles = List.Degenerate;
        S.Vertices = NVerts;
        S.Pairs = List.Pairs;
        S.Voxels = List.Represented;
        S.Entries = List.Count;
        S.OpenColumns = List.OpenColumns;
        S.Warnings = Warn.Warnings;
        S.CoreMin = Warn.CoreMin;
        S.CoreMax = Warn.CoreMax;
        std::memcpy(S.WarningText, Warn.WarningText, sizeof S.WarningText);
        S.BoundsMin = sbr_dvec3{Mn[0], Mn[1], Mn[2]};
        S.BoundsMax = sbr_dvec3{Mx[0], Mx[1], Mx[2]};
        S.LoadMs = LoadMs;
        S.VoxeliseMs = VoxMs; // streamed: voxelisation and SVO build together
        S.BuildMs = MsSince(T2);
    }
    *OutScene = Own.Release();
    return SBR_OK;
}
} // namespace

extern "C" SBR_API sbr_result SBR_ImportGLBFile(const char* Path, uint32_t MaxDepth, const sbr_import_options* Options,
                                                sbr_svo** OutScene)
{
    return sbr::Guard(Fn, [&]() -> sbr_result {
        sbr::Budget Bud(Options ? Options->MaxMemoryBytes : 0);
        try
        {
            return Import(Path, MaxDepth, Options, OutScene, Bud);
        }
        catch (const sbr::OverBudget& E)
        {
            char What[600];
            std::snprintf(What, sizeof What, "a depth-%u scene from %s", MaxDepth, Path ? Path : "(null)");
            return sbr::BudgetFail(Fn, E, "sbr_import_options.MaxMemoryBytes", What, "use a smaller MaxDepth");
        }
        catch (const std::bad_alloc&)
        {
            // Anywhere in the parse (tinygltf, nlohmann::json), the voxeliser or the build.
            return sbr::Fail(SBR_ERROR_OUT_OF_MEMORY, "%s: %s: out of memory", Fn, Path ? Path : "(null)");
        }
    });
}
