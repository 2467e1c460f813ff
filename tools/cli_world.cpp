// `sabre world`: tile stores of unbounded worlds (sabre.h, "Worlds" and "World stores").
//   sabre world bake STORE --generator NAME --region x0,z0,x1,z1 [--jobs N] [--job K]
//     pre-generates the full-resolution tiles over the region into STORE. With --jobs N and no
//     --job, N independent processes (this program again, each with --job K) bake disjoint sets
//     of tiles (tile i of the region, in row order, belongs to job i mod N); any job runner may
//     run the --job K form itself, on any machine that sees the folder.
//   sabre world render STORE OUT.png --camera ex,ey,ez,tx,ty,tz[,ux,uy,uz]
//     opens a world on the store (its generator and tile size come from the manifest), settles it
//     for the camera and renders it on the CPU (tiles missing from the store are generated).
//   sabre world info STORE [--verify]
//     prints the manifest and what the folder holds.
// Public C API only.
#include "cli.h"

#include <CLI/CLI.hpp>

#include <cerrno>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

extern char** environ;

namespace cli {
namespace {

int64_t FloorDiv(int64_t A, int64_t B) { return A / B - ((A % B != 0) && ((A < 0) != (B < 0))); }

// A decimal coordinate ("-12", "1099511627776.25") as a whole part and a fraction in [0, 1), so that
// coordinates far from the origin keep their fraction exactly.
void ParseCoordinate(const std::string& Text, const char* What, int64_t* Whole, double* Frac)
{
    size_t I = 0;
    const bool Neg = I < Text.size() && (Text[I] == '-' || Text[I] == '+') ? Text[I++] == '-' : false;
    const size_t DigitsAt = I;
    unsigned long long W = 0;
    while (I < Text.size() && Text[I] >= '0' && Text[I] <= '9')
    {
        if (W > (9000000000000000000ull - 9) / 10)
            throw CliError(std::string(What) + ": '" + Text + "' is too large");
        W = W * 10 + unsigned(Text[I++] - '0');
    }
    double F = 0;
    bool FracDigits = false;
    if (I < Text.size() && Text[I] == '.')
    {
        double Scale = 0.1;
        for (++I; I < Text.size() && Text[I] >= '0' && Text[I] <= '9'; ++I, Scale /= 10)
        {
            F += Scale * (Text[I] - '0');
            FracDigits = true;
        }
    }
    if (I != Text.size() || (I == DigitsAt) || (I == DigitsAt + 1 && Text[DigitsAt] == '.' && !FracDigits))
        throw CliError(std::string(What) + ": '" + Text + "' is not a number");
    int64_t Wv = int64_t(W);
    if (Neg)
    {
        Wv = -Wv;
        if (F > 0)
        {
            Wv -= 1;
            F = 1 - F;
        }
    }
    if (F >= 1) { Wv += 1; F -= 1; }
    *Whole = Wv;
    *Frac = F;
}

std::vector<std::string> Split(const std::string& Text, char Sep)
{
    std::vector<std::string> Parts;
    size_t Start = 0;
    for (;;)
    {
        const size_t At = Text.find(Sep, Start);
        Parts.push_back(Text.substr(Start, At == std::string::npos ? std::string::npos : At - Start));
        if (At == std::string::npos) return Parts;
        Start = At + 1;
    }
}

int64_t ParseInt64(const std::string& Text, const char* What)
{
    int64_t W;
    double F;
    ParseCoordinate(Text, What, &W, &F);
    if (F != 0 || Text.find('.') != std::string::npos)
        throw CliError(std::string(What) + ": '" + Text + "' is not a whole number");
    return W;
}

struct Generator
{
    sbr_terrain_params Terrain{};
    sbr_world_generator G{};
};

void MakeGenerator(const WorldOptions& O, const std::string& Name, Generator& Out)
{
    if (Name == "w8_terrain")
        Out.G = SBR_W8TerrainGenerator();
    else if (Name == "terrain")
    {
        Out.Terrain.Seed = O.Seed;
        Out.Terrain.SceneSize = O.SceneSize;
        Out.G = SBR_TerrainWorldGenerator(&Out.Terrain);
    }
    else
        throw CliError("--generator: unknown generator '" + Name + "' (built in: w8_terrain, terrain)");
}

// The world description both commands share (the store, the generator, the tile layers).
sbr_world_desc BaseDesc(const WorldOptions& O, const Generator& Gen, uint32_t TileLog2, double VoxelSize)
{
    sbr_world_desc D{};
    D.TileLog2 = TileLog2;
    D.VoxelSize = VoxelSize;
    D.Generator = Gen.G;
    D.StoreFolder = O.Store.c_str();
    D.BudgetBytes = O.BudgetMiB << 20;
    D.Workers = O.Threads;
    D.MinTileY = O.MinTileY;
    const uint32_t T = TileLog2 ? TileLog2 : 9;
    // Default layers: ground from y = 0 up to 256 (both built-in terrains stay below it).
    D.TileLayers = O.Layers ? O.Layers : uint32_t(std::max<int64_t>(1, (int64_t(256) + (int64_t(1) << T) - 1) >> T));
    return D;
}

struct WorldHandle
{
    sbr_world* W = nullptr;
    ~WorldHandle() { SBR_DestroyWorld(W); }
};

void PrintError(sbr_result Result, const char* Message, sbr_lvec3 Tile, void*)
{
    std::fprintf(stderr, "sabre world: tile (%" PRId64 ", %" PRId64 ", %" PRId64 "): %s (%s)\n", Tile.X, Tile.Y, Tile.Z,
                 Message, SBR_ResultString(Result));
}

// The region's tiles in row order (z, then x, then y), and the share of job K of N.
std::vector<sbr_lvec3> RegionTiles(const WorldOptions& O, const sbr_world_desc& D, uint32_t TileLog2)
{
    const std::vector<std::string> R = Split(O.Region, ',');
    if (R.size() != 4) throw CliError("--region: expected x0,z0,x1,z1 (voxels), got '" + O.Region + "'");
    const int64_t X0 = ParseInt64(R[0], "--region"), Z0 = ParseInt64(R[1], "--region"),
                  X1 = ParseInt64(R[2], "--region"), Z1 = ParseInt64(R[3], "--region");
    if (X1 <= X0 || Z1 <= Z0) throw CliError("--region: x1 must exceed x0 and z1 must exceed z0, got '" + O.Region + "'");
    const int64_t Side = int64_t(1) << TileLog2;
    const int64_t Tx0 = FloorDiv(X0, Side), Tx1 = FloorDiv(X1 - 1, Side), Tz0 = FloorDiv(Z0, Side), Tz1 = FloorDiv(Z1 - 1, Side);
    const double Count = double(Tx1 - Tx0 + 1) * double(Tz1 - Tz0 + 1) * double(D.TileLayers);
    if (Count > 1e8) throw CliError("--region: " + std::to_string(uint64_t(Count)) + " tiles is more than 100,000,000 for one bake");
    std::vector<sbr_lvec3> Tiles;
    uint64_t I = 0;
    for (int64_t Z = Tz0; Z <= Tz1; ++Z)
        for (int64_t X = Tx0; X <= Tx1; ++X)
            for (int64_t Y = D.MinTileY; Y < D.MinTileY + int64_t(D.TileLayers); ++Y, ++I)
                if (O.Job < 0 || I % O.Jobs == uint64_t(O.Job)) Tiles.push_back(sbr_lvec3{X, Y, Z});
    return Tiles;
}

// Runs this program again once per job (the same arguments plus --job K); the number that failed.
int RunJobs(const WorldOptions& O, int Argc, char** Argv)
{
    std::error_code Ec;
    const std::string Self = std::filesystem::read_symlink("/proc/self/exe", Ec).string();
    if (Self.empty()) throw CliError("cannot find this program (/proc/self/exe) to start the jobs");
    std::vector<pid_t> Pids;
    for (uint32_t K = 0; K < O.Jobs; ++K)
    {
        std::vector<std::string> Args(Argv, Argv + Argc);
        Args.push_back("--job");
        Args.push_back(std::to_string(K));
        std::vector<char*> P;
        for (std::string& A : Args) P.push_back(&A[0]);
        P.push_back(nullptr);
        pid_t Pid = 0;
        const int E = posix_spawn(&Pid, Self.c_str(), nullptr, nullptr, P.data(), environ);
        if (E != 0)
        {
            std::fprintf(stderr, "sabre world bake: cannot start job %u: %s\n", K, std::strerror(E));
            break;
        }
        Pids.push_back(Pid);
    }
    int Failed = int(O.Jobs - Pids.size());
    for (size_t K = 0; K < Pids.size(); ++K)
    {
        int Status = 0;
        if (::waitpid(Pids[K], &Status, 0) != Pids[K] || !WIFEXITED(Status) || WEXITSTATUS(Status) != 0)
        {
            std::fprintf(stderr, "sabre world bake: job %zu of %u failed\n", K, O.Jobs);
            ++Failed;
        }
    }
    return Failed;
}

int Bake(const WorldOptions& O, int Argc, char** Argv)
{
    if (O.Generator.empty()) throw CliError("world bake: --generator NAME is required (w8_terrain, terrain)");
    if (O.Region.empty()) throw CliError("world bake: --region x0,z0,x1,z1 is required");
    if (O.Job >= 0 && uint32_t(O.Job) >= O.Jobs)
        throw CliError("--job " + std::to_string(O.Job) + " is not below --jobs " + std::to_string(O.Jobs));
    if (O.Job < 0 && O.Jobs > 1)
    {
        const int Failed = RunJobs(O, Argc, Argv);
        if (Failed) throw CliError(std::to_string(Failed) + " of " + std::to_string(O.Jobs) + " jobs failed");
        sbr_world_store_info Info{};
        Check(SBR_GetWorldStoreInfo(O.Store.c_str(), 0, 1, &Info), "SBR_GetWorldStoreInfo");
        std::printf("bake: %u jobs done; the store holds %" PRIu64 " tiles, %s\n", O.Jobs, Info.Tiles,
                    FormatBytes(Info.TileBytes).c_str());
        return 0;
    }
    Generator Gen;
    MakeGenerator(O, O.Generator, Gen);
    sbr_world_desc D = BaseDesc(O, Gen, O.TileLog2, O.VoxelSize);
    D.CreateStore = 1;
    D.ErrorFn = PrintError;
    const uint32_t T = O.TileLog2 ? O.TileLog2 : 9;
    const std::vector<sbr_lvec3> Tiles = RegionTiles(O, D, T);
    // The world starts over the first tile of this job, with the smallest view, so that creating it
    // builds as little as it can besides the bake.
    const sbr_lvec3 First = Tiles.empty() ? sbr_lvec3{0, D.MinTileY, 0} : Tiles.front();
    D.ViewDistance = 1;
    D.Camera.Eye.Voxel = sbr_lvec3{First.X << T, First.Y << T, First.Z << T};
    D.Camera.View.Width = D.Camera.View.Height = 1;
    D.Camera.View.Forward = sbr_dvec3{1, 0, 0};
    D.Camera.View.Right = sbr_dvec3{0, 0, 1};
    D.Camera.View.Up = sbr_dvec3{0, 1, 0};
    auto Start = std::chrono::steady_clock::now();
    WorldHandle W;
    Check(SBR_CreateWorld(&D, &W.W), "SBR_CreateWorld");
    sbr_world_bake_result Total{};
    const size_t Chunk = 64;
    for (size_t I = 0; I < Tiles.size(); I += Chunk)
    {
        sbr_world_bake_result R{};
        const sbr_result Code = SBR_BakeWorldTiles(W.W, Tiles.data() + I, std::min(Chunk, Tiles.size() - I), O.Overwrite, &R);
        Total.Written += R.Written;
        Total.Skipped += R.Skipped;
        Total.Voxels += R.Voxels;
        Total.GenerateMs += R.GenerateMs;
        Total.WriteMs += R.WriteMs;
        Check(Code, "SBR_BakeWorldTiles");
    }
    std::printf("bake%s: %zu tiles: %" PRIu64 " written, %" PRIu64 " already stored; %" PRIu64
                " voxels; generate %.0f ms, write %.0f ms, %.0f ms wall\n",
                O.Job >= 0 ? (" job " + std::to_string(O.Job) + " of " + std::to_string(O.Jobs)).c_str() : "",
                Tiles.size(), Total.Written, Total.Skipped, Total.Voxels, Total.GenerateMs, Total.WriteMs, MsSince(Start));
    return 0;
}

// Writes a depth frame in the --w8-dump layout (DIR/NAME.depth and DIR/NAME.json).
void WriteDepthDump(const std::string& Dir, const std::string& Name, const sbr_world_camera& C, const sbr_dvec3& Dir3,
                    const sbr_dvec3& Up, double FovDeg, const std::vector<float>& Depth)
{
    const std::string Base = Dir + "/" + Name;
    std::FILE* F = std::fopen((Base + ".depth").c_str(), "wb");
    if (!F) throw CliError("--depth-dump: cannot write " + Base + ".depth: " + std::strerror(errno));
    for (float V : Depth)
    {
        uint32_t U;
        std::memcpy(&U, &V, 4);
        const uint8_t B[4] = {uint8_t(U), uint8_t(U >> 8), uint8_t(U >> 16), uint8_t(U >> 24)};
        std::fwrite(B, 1, 4, F);
    }
    if (std::fclose(F) != 0) throw CliError("--depth-dump: cannot write " + Base + ".depth");
    F = std::fopen((Base + ".json").c_str(), "w");
    if (!F) throw CliError("--depth-dump: cannot write " + Base + ".json: " + std::strerror(errno));
    std::fprintf(F,
                 "{\"run\":\"render\",\"x0\":%" PRId64 ",\"t\":0,\"eye_voxel\":[%" PRId64 ",%" PRId64 ",%" PRId64
                 "],\"eye_offset\":[%.17g,%.17g,%.17g],\"dir\":[%.17g,%.17g,%.17g],\"up\":[%.17g,%.17g,%.17g],"
                 "\"fov_y_deg\":%.17g,\"width\":%u,\"height\":%u}\n",
                 C.Eye.Voxel.X, C.Eye.Voxel.X, C.Eye.Voxel.Y, C.Eye.Voxel.Z, C.Eye.Offset.X, C.Eye.Offset.Y,
                 C.Eye.Offset.Z, Dir3.X, Dir3.Y, Dir3.Z, Up.X, Up.Y, Up.Z, FovDeg, C.View.Width, C.View.Height);
    std::fclose(F);
}

int Render(const WorldOptions& O)
{
    if (Extension(O.Out) != ".png") throw CliError(O.Out + ": the output must be a .png file");
    EnsureParent(O.Out);
    if (O.Camera.empty()) throw CliError("world render: --camera ex,ey,ez,tx,ty,tz[,ux,uy,uz] is required");
    const std::vector<std::string> Cam = Split(O.Camera, ',');
    if (Cam.size() != 6 && Cam.size() != 9)
        throw CliError("--camera: expected ex,ey,ez,tx,ty,tz[,ux,uy,uz], got '" + O.Camera + "'");
    const std::vector<double> Size = ParseList(O.Size, 'x', 2, "--size");
    for (double V : Size)
        if (V < 1 || V > 16384 || V != std::floor(V))
            throw CliError("--size: width and height must be whole numbers in 1..16384, got '" + O.Size + "'");
    sbr_world_store_info Info{};
    Check(SBR_GetWorldStoreInfo(O.Store.c_str(), 0, 1, &Info), "SBR_GetWorldStoreInfo");
    Generator Gen;
    MakeGenerator(O, O.Generator.empty() ? std::string(Info.Generator) : O.Generator, Gen);

    // The eye and the target as 64-bit voxels plus fractions; the direction from their difference.
    int64_t Ew[3], Tw[3];
    double Ef[3], Tf[3];
    for (int I = 0; I < 3; ++I)
    {
        ParseCoordinate(Cam[size_t(I)], "--camera", &Ew[I], &Ef[I]);
        ParseCoordinate(Cam[size_t(I) + 3], "--camera", &Tw[I], &Tf[I]);
    }
    const sbr_dvec3 Dir{double(Tw[0] - Ew[0]) + (Tf[0] - Ef[0]), double(Tw[1] - Ew[1]) + (Tf[1] - Ef[1]),
                        double(Tw[2] - Ew[2]) + (Tf[2] - Ef[2])};
    sbr_dvec3 Up{0, 1, 0};
    if (Cam.size() == 9)
    {
        const std::vector<double> U = ParseList(Cam[6] + "," + Cam[7] + "," + Cam[8], ',', 3, "--camera");
        Up = sbr_dvec3{U[0], U[1], U[2]};
    }
    sbr_world_camera C{};
    C.Eye.Voxel = sbr_lvec3{Ew[0], Ew[1], Ew[2]};
    C.Eye.Offset = sbr_dvec3{Ef[0], Ef[1], Ef[2]};
    Check(SBR_LookAt(&C.View, sbr_dvec3{0, 0, 0}, Dir, Up), "SBR_LookAt");
    C.View.FovY = O.FovDeg * 3.14159265358979323846 / 180;
    C.View.Width = uint32_t(Size[0]);
    C.View.Height = uint32_t(Size[1]);

    sbr_world_desc D = BaseDesc(O, Gen, Info.TileLog2, Info.VoxelSize);
    D.ViewDistance = O.ViewDistance;
    D.Camera = C;
    D.ErrorFn = PrintError;
    D.Lod.LodPixels = O.LodPixels;
    D.Lod.FullDetailDistance = O.FullDetailDistance;
    auto Start = std::chrono::steady_clock::now();
    WorldHandle W;
    Check(SBR_CreateWorld(&D, &W.W), "SBR_CreateWorld");
    Check(SBR_SettleWorld(W.W, &C), "SBR_SettleWorld");
    const double SettleMs = MsSince(Start);
    sbr_render_options R{};
    R.Shading = O.Shading == "depth" ? SBR_SHADING_DEPTH : O.Shading == "normals" ? SBR_SHADING_NORMALS
                : O.Shading == "albedo"                  ? SBR_SHADING_ALBEDO
                                                         : SBR_SHADING_FULL;
    R.LodPixels = O.LodPixels;
    R.Threads = O.Threads;
    std::vector<uint8_t> Pixels(size_t(C.View.Width) * C.View.Height * 4);
    std::vector<float> Depth(size_t(C.View.Width) * C.View.Height);
    sbr_render_stats St{};
    Check(SBR_RenderWorldCPU(W.W, &C, &R, Pixels.data(), Depth.data(), &St), "SBR_RenderWorldCPU");
    Check(SBR_WritePNG(O.Out.c_str(), Pixels.data(), C.View.Width, C.View.Height), "SBR_WritePNG");
    if (!O.DepthDump.empty()) WriteDepthDump(O.DepthDump, "render", C, Dir, Up, O.FovDeg, Depth);
    sbr_world_stats S{};
    Check(SBR_GetWorldStats(W.W, &S), "SBR_GetWorldStats");
    std::printf("world: %" PRIu64 " tiles resident (%" PRIu64 " loaded from the store, %" PRIu64
                " generated, %" PRIu64 " corrupt), %s of %s budget; settled in %.0f ms\n",
                S.TilesResident, S.TilesLoaded, S.TilesGenerated, S.CorruptTiles, FormatBytes(S.ResidentBytesMax).c_str(),
                FormatBytes(S.BudgetBytes).c_str(), SettleMs);
    std::printf("render: %ux%u, %" PRIu64 " hits of %" PRIu64 " rays, %.1f ms; wrote %s\n", C.View.Width, C.View.Height,
                St.Hits, St.Rays, St.WallMs, O.Out.c_str());
    return 0;
}

int Info(const WorldOptions& O)
{
    sbr_world_store_info I{};
    Check(SBR_GetWorldStoreInfo(O.Store.c_str(), O.Verify ? 1 : 0, O.Threads, &I), "SBR_GetWorldStoreInfo");
    const int64_t Side = int64_t(1) << I.TileLog2;
    std::printf("store: %s\n", O.Store.c_str());
    std::printf("generator: %s\n", I.Generator);
    std::printf("parameters: %s%s\n", I.Parameters, I.Truncated ? " (cut)" : "");
    std::printf("tile size: %" PRId64 " voxels (tile_log2 %u)\n", Side, I.TileLog2);
    std::printf("voxel size: %.17g\n", I.VoxelSize);
    std::printf("channels: %s\n", I.Channels[0] ? I.Channels : "(none)");
    std::printf("format version: %u\n", I.FormatVersion);
    std::printf("tiles: %" PRIu64 " (%s)\n", I.Tiles, FormatBytes(I.TileBytes).c_str());
    if (I.Tiles)
        std::printf("tile bounds: x %" PRId64 "..%" PRId64 ", y %" PRId64 "..%" PRId64 ", z %" PRId64 "..%" PRId64
                    " (voxels x [%" PRId64 ", %" PRId64 "), z [%" PRId64 ", %" PRId64 "))\n",
                    I.TileMin.X, I.TileMax.X, I.TileMin.Y, I.TileMax.Y, I.TileMin.Z, I.TileMax.Z, I.TileMin.X * Side,
                    (I.TileMax.X + 1) * Side, I.TileMin.Z * Side, (I.TileMax.Z + 1) * Side);
    std::printf("set aside as corrupt: %" PRIu64 "\n", I.CorruptFiles);
    std::printf("other files: %" PRIu64 "\n", I.OtherFiles);
    if (O.Verify)
    {
        std::printf("verified: %" PRIu64 " bad tiles\n", I.BadTiles);
        if (I.BadTiles) throw CliError(std::to_string(I.BadTiles) + " tiles of " + O.Store + " fail to load");
    }
    return 0;
}

} // namespace

CLI::App* AddWorldCommand(CLI::App& App, WorldOptions& O)
{
    CLI::App* World = App.add_subcommand("world", "Tile stores of unbounded, generated worlds: bake, render, info");
    World->require_subcommand(1);
    CLI::App* Bake = World->add_subcommand(
        "bake", "Pre-generate the tiles over a region into a store:\n"
                "  sabre world bake STORE --generator w8_terrain --region 0,0,4096,4096 --jobs 2\n"
                "--jobs N runs N processes on disjoint tiles; --job K runs only job K of N (for a job runner).");
    Bake->add_option("store", O.Store, "Store folder (created with its manifest when absent)")->required();
    Bake->add_option("--generator", O.Generator, "Generator: w8_terrain or terrain")->required();
    Bake->add_option("--region", O.Region, "Columns x0,z0,x1,z1 (voxels, x1 and z1 exclusive)")->required();
    Bake->add_option("--jobs", O.Jobs, "Independent processes (each bakes tile i of the region when i mod N = its job)")
        ->check(WholeNumber(1, 1024))
        ->capture_default_str();
    Bake->add_option("--job", O.Job, "Run only this job (0..N-1) of --jobs N, in this process");
    Bake->add_option("--tile-log2", O.TileLog2, "Tile side 2^T voxels (0: the world's default)")->check(WholeNumber(0, 20));
    Bake->add_option("--voxel-size", O.VoxelSize, "World units per voxel")->capture_default_str();
    Bake->add_flag("--overwrite", O.Overwrite, "Regenerate tiles the store holds already");
    O.BakeCmd = Bake;

    CLI::App* Render = World->add_subcommand(
        "render", "Render a store's world on the CPU into a PNG (tiles missing from the store are generated):\n"
                  "  sabre world render STORE OUT.png --camera 0,200,0.5,100,165,20.5");
    Render->add_option("store", O.Store, "Store folder")->required();
    Render->add_option("out", O.Out, "Output .png")->required();
    Render->add_option("--camera", O.Camera, "Eye and target in voxels, optional up: ex,ey,ez,tx,ty,tz[,ux,uy,uz]")->required();
    Render->add_option("--size", O.Size, "Image size WxH")->capture_default_str();
    Render->add_option("--fov", O.FovDeg, "Vertical field of view in degrees")->check(CLI::Range(1.0, 179.0))->capture_default_str();
    Render->add_option("--view-distance", O.ViewDistance, "Voxels")->check(CLI::Range(1.0, 1e9))->capture_default_str();
    Render->add_option("--shading", O.Shading, "full, albedo, depth or normals")
        ->check(CLI::IsMember({"full", "albedo", "depth", "normals"}))
        ->capture_default_str();
    Render->add_option("--lod", O.LodPixels, "Level-of-detail cut in pixels")->check(CLI::Range(0.0, 1e6))->capture_default_str();
    Render->add_option("--full-detail-distance", O.FullDetailDistance,
                       "Voxels of full resolution around the eye (0: where a voxel covers --lod pixels)")
        ->check(CLI::Range(0.0, 1e9));
    Render->add_option("--generator", O.Generator, "Generator (default: the store's)");
    Render->add_option("--depth-dump", O.DepthDump, "Also write the depth frame (W8 dump layout: render.depth, render.json) into this folder");
    O.RenderCmd = Render;

    CLI::App* Info = World->add_subcommand("info", "Print a store's manifest and what it holds");
    Info->add_option("store", O.Store, "Store folder")->required();
    Info->add_flag("--verify", O.Verify, "Load every tile to check it (read-only)");
    O.InfoCmd = Info;

    for (CLI::App* C : {Bake, Render})
    {
        C->add_option("--seed", O.Seed, "terrain: noise seed")->capture_default_str();
        C->add_option("--scene-size", O.SceneSize, "terrain: the scale in voxels (0: 4096)")->capture_default_str();
        C->add_option("--layers", O.Layers, "Tile layers along y (0: enough for y in [0, 256))")->check(WholeNumber(0, 1u << 20));
        C->add_option("--min-tile-y", O.MinTileY, "The lowest tile layer");
        C->add_option("--budget", O.BudgetMiB, "Memory budget in MiB")->check(WholeNumber(1, 1u << 24))->capture_default_str();
    }
    for (CLI::App* C : {Bake, Render, Info})
        C->add_option("--threads", O.Threads, "Worker threads (0: the default)")->capture_default_str();
    return World;
}

int World(const WorldOptions& O, int Argc, char** Argv)
{
    if (O.BakeCmd->parsed()) return Bake(O, Argc, Argv);
    if (O.RenderCmd->parsed()) return Render(O);
    return Info(O);
}

} // namespace cli
