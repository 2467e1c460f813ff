// `sabre world` run as a real process: bake (one process, --jobs N processes, and the --job K form
// a job runner uses) writes exactly the region's tiles, each equal voxel for voxel to the W8
// formula evaluated here; a rebake skips them; a store bound to another generator is refused;
// `world info` reports the store and --verify finds a damaged tile; `world render` from a baked
// store equals a render from an empty one pixel for pixel, its depth frame passes bench/w8_check
// (no holes, full detail), and a corrupt stored tile is reported, set aside and shown from the
// generator.
#include "sabre/sabre.h"

#include <gtest/gtest.h>

#include "test_scenes.h"

#include <sys/stat.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <dirent.h>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#if defined(SABRE_CLI)
namespace {

struct CliRun
{
    int Code = -1;
    std::string Out, Err;
};

std::string Folder(const std::string& Name)
{
    const std::string D = sbr_test::OutputFile("world_cli_" + Name);
    std::error_code Ec;
    std::filesystem::remove_all(D, Ec);
    return D;
}

std::vector<uint8_t> ReadBytes(const std::string& Path)
{
    std::ifstream F(Path, std::ios::binary);
    return std::vector<uint8_t>(std::istreambuf_iterator<char>(F), std::istreambuf_iterator<char>());
}

std::string ReadText(const std::string& Path)
{
    const std::vector<uint8_t> B = ReadBytes(Path);
    return std::string(B.begin(), B.end());
}

CliRun Shell(const std::string& Cmd)
{
    const std::string Base = sbr_test::OutputFile(std::string("world_cli_") +
                                                  ::testing::UnitTest::GetInstance()->current_test_info()->name());
    const int Status = std::system((Cmd + " >'" + Base + ".out' 2>'" + Base + ".err'").c_str());
    CliRun R;
    R.Code = WIFEXITED(Status) ? WEXITSTATUS(Status) : -1;
    R.Out = ReadText(Base + ".out");
    R.Err = ReadText(Base + ".err");
    return R;
}

CliRun Sabre(const std::string& Args) { return Shell(std::string("'") + SABRE_CLI + "' " + Args); }

std::vector<std::string> TileFiles(const std::string& D)
{
    std::vector<std::string> Names;
    if (DIR* Dir = ::opendir(D.c_str()))
    {
        while (const dirent* E = ::readdir(Dir))
        {
            const std::string N = E->d_name;
            if (N.rfind("tile_", 0) == 0 && N.size() > 4 && N.compare(N.size() - 4, 4, ".sbr") == 0) Names.push_back(N);
        }
        ::closedir(Dir);
    }
    std::sort(Names.begin(), Names.end());
    return Names;
}

// The W8 formula (shared/bench/WORKLOADS.md), evaluated directly.
int64_t Height(int64_t X, int64_t Z)
{
    const double Tau = 2 * 3.14159265358979323846;
    const double P = double(((X % 65536) + 65536) % 65536), Q = double(((Z % 65536) + 65536) % 65536);
    return int64_t(std::floor(96 + 40 * std::sin(Tau * P / 4096) * std::cos(Tau * Q / 2048) +
                              16 * std::sin(Tau * (P + Q) / 512) + 6 * std::sin(Tau * P / 64) * std::sin(Tau * Q / 128)));
}

constexpr int kT = 5, kSide = 1 << kT; // 32-voxel tiles: 8 layers cover y in [0, 256)

// Every voxel of the stored tile (x, y, z) against the formula: occupancy everywhere, and the
// colour by height of every single-voxel leaf.
void ExpectTileIsTheFormula(const std::string& Path, int64_t Tx, int64_t Ty, int64_t Tz)
{
    sbr_svo* S = nullptr;
    ASSERT_EQ(SBR_LoadScene(Path.c_str(), nullptr, &S), SBR_OK) << Path << ": " << SBR_GetLastError();
    sbr_test::SceneHandle H(S);
    const uint32_t Sand = SBR_PackColour(sbrv3{0.76f, 0.70f, 0.50f}), Grass = SBR_PackColour(sbrv3{0.30f, 0.55f, 0.25f}),
                   Rock = SBR_PackColour(sbrv3{0.50f, 0.48f, 0.45f});
    uint64_t Bad = 0;
    for (int Z = 0; Z < kSide; ++Z)
        for (int X = 0; X < kSide; ++X)
        {
            const int64_t Hc = Height(Tx * kSide + X, Tz * kSide + Z);
            for (int Y = 0; Y < kSide; ++Y)
            {
                const int64_t Wy = Ty * kSide + Y;
                sbr_voxel_info I{};
                ASSERT_EQ(SBR_QueryVoxel(S, sbr_ivec3{X, Y, Z}, &I), SBR_OK);
                const bool Want = Wy >= 0 && Wy < Hc;
                bool Ok = I.Occupied == uint32_t(Want);
                if (Ok && Want && I.Depth == uint32_t(kT))
                    Ok = (I.Colour & 0xFFFFFFu) == ((Wy < 70 ? Sand : Wy < 120 ? Grass : Rock) & 0xFFFFFFu);
                if (!Ok && Bad++ < 3)
                    ADD_FAILURE() << Path << " voxel " << X << "," << Y << "," << Z << " occupied " << I.Occupied
                                  << " want " << Want;
            }
        }
    EXPECT_EQ(Bad, 0u) << Path;
}

} // namespace
#endif

TEST(WorldCli, BakeWritesTheRegionsTilesAsTheFormula)
{
#if !defined(SABRE_CLI)
    GTEST_SKIP() << "the sabre command is not built";
#else
    const std::string A = Folder("bake_a"), B = Folder("bake_b");
    const std::string Common = " --generator w8_terrain --region 0,-32,64,32 --tile-log2 5 --threads 1";
    CliRun R = Sabre("world bake '" + A + "'" + Common + " --jobs 2");
    ASSERT_EQ(R.Code, 0) << R.Out << R.Err;
    // 2 x 2 columns of tiles (x 0..1, z -1..0) by 8 layers.
    const std::vector<std::string> Names = TileFiles(A);
    ASSERT_EQ(Names.size(), 32u) << R.Out;
    for (int64_t Tz = -1; Tz <= 0; ++Tz)
        for (int64_t Tx = 0; Tx <= 1; ++Tx)
            for (int64_t Ty = 0; Ty < 8; ++Ty)
            {
                const std::string N = "tile_" + std::to_string(Tx) + "_" + std::to_string(Ty) + "_" + std::to_string(Tz) + ".sbr";
                ASSERT_TRUE(std::binary_search(Names.begin(), Names.end(), N)) << N;
                ExpectTileIsTheFormula(A + "/" + N, Tx, Ty, Tz);
            }

    // The job runner's form: job 0 and job 1 of 2 run separately write the same files.
    for (int K = 0; K < 2; ++K)
    {
        R = Sabre("world bake '" + B + "'" + Common + " --jobs 2 --job " + std::to_string(K));
        ASSERT_EQ(R.Code, 0) << R.Out << R.Err;
        EXPECT_NE(R.Out.find("16 tiles: 16 written"), std::string::npos) << R.Out;
    }
    EXPECT_EQ(TileFiles(B), Names);
    for (const std::string& N : Names) EXPECT_EQ(ReadBytes(B + "/" + N), ReadBytes(A + "/" + N)) << N;
    EXPECT_EQ(ReadBytes(B + "/manifest.txt"), ReadBytes(A + "/manifest.txt"));

    // A rebake writes nothing; a larger region adds only the new tiles.
    R = Sabre("world bake '" + A + "'" + Common);
    ASSERT_EQ(R.Code, 0) << R.Err;
    EXPECT_NE(R.Out.find("32 tiles: 0 written, 32 already stored"), std::string::npos) << R.Out;
    R = Sabre("world bake '" + A + "' --generator w8_terrain --region 0,-32,96,32 --tile-log2 5");
    ASSERT_EQ(R.Code, 0) << R.Err;
    EXPECT_NE(R.Out.find("48 tiles: 16 written, 32 already stored"), std::string::npos) << R.Out;
    EXPECT_EQ(TileFiles(A).size(), 48u);

    // Another generator or tile size is refused, naming the field; nothing is written.
    R = Sabre("world bake '" + A + "' --generator terrain --region 0,0,32,32 --tile-log2 5");
    EXPECT_NE(R.Code, 0);
    EXPECT_NE(R.Err.find("generator"), std::string::npos) << R.Err;
    R = Sabre("world bake '" + A + "' --generator w8_terrain --region 0,0,32,32 --tile-log2 6");
    EXPECT_NE(R.Code, 0);
    EXPECT_NE(R.Err.find("tile_log2"), std::string::npos) << R.Err;
    EXPECT_EQ(TileFiles(A).size(), 48u);

    // Bad arguments.
    EXPECT_EQ(Sabre("world bake '" + A + "' --generator nope --region 0,0,32,32").Code, 1);
    EXPECT_NE(Sabre("world bake '" + A + "' --generator w8_terrain --region 0,0,0,32").Code, 0);
    EXPECT_NE(Sabre("world bake '" + A + "' --generator w8_terrain --region 0,0,32").Code, 0);
    EXPECT_NE(Sabre("world bake '" + A + "' --generator w8_terrain --region 0,0,32,32 --jobs 2 --job 2").Code, 0);

    // info reports it; --verify finds a damaged tile without moving it.
    R = Sabre("world info '" + A + "'");
    ASSERT_EQ(R.Code, 0) << R.Err;
    EXPECT_NE(R.Out.find("generator: w8_terrain"), std::string::npos) << R.Out;
    EXPECT_NE(R.Out.find("tiles: 48"), std::string::npos) << R.Out;
    EXPECT_NE(R.Out.find("tile size: 32 voxels"), std::string::npos) << R.Out;
    EXPECT_NE(R.Out.find("tile bounds: x 0..2, y 0..7, z -1..0"), std::string::npos) << R.Out;
    std::vector<uint8_t> Tile = ReadBytes(A + "/" + Names[5]);
    Tile[Tile.size() / 2] ^= 0x01;
    std::ofstream(A + "/" + Names[5], std::ios::binary | std::ios::trunc)
        .write(reinterpret_cast<const char*>(Tile.data()), std::streamsize(Tile.size()));
    R = Sabre("world info '" + A + "' --verify");
    EXPECT_EQ(R.Code, 1) << R.Out;
    EXPECT_NE(R.Out.find("verified: 1 bad tiles"), std::string::npos) << R.Out;
    EXPECT_EQ(ReadBytes(A + "/" + Names[5]), Tile);
    EXPECT_NE(Sabre("world info '" + A + "/absent'").Code, 0);
#endif
}

TEST(WorldCli, RenderFromAStoreEqualsTheGeneratedWorld)
{
#if !defined(SABRE_CLI)
    GTEST_SKIP() << "the sabre command is not built";
#else
    const std::string Baked = Folder("render_baked"), Empty = Folder("render_empty"), Dump = Folder("render_dump");
    ASSERT_EQ(::mkdir(Dump.c_str(), 0777), 0);
    // W8's camera at frame 0 (eye (0, 200, 0.5) looking along (1, -0.35, 0.2)), small.
    // Full resolution throughout (no level-of-detail cut), so that the depths are exact.
    const std::string Camera = " --camera 0,200,0.5,100,165,20.5 --size 96x54 --view-distance 300 --threads 1"
                               " --lod 0 --full-detail-distance 400 --budget 2048";
    CliRun R = Sabre("world bake '" + Baked + "' --generator w8_terrain --region 0,-128,256,128 --tile-log2 6");
    ASSERT_EQ(R.Code, 0) << R.Out << R.Err;
    R = Sabre("world bake '" + Empty + "' --generator w8_terrain --region 0,0,1,1 --tile-log2 6");
    ASSERT_EQ(R.Code, 0) << R.Out << R.Err;
    R = Sabre("world render '" + Baked + "' '" + Baked + ".png'" + Camera + " --depth-dump '" + Dump + "'");
    ASSERT_EQ(R.Code, 0) << R.Out << R.Err;
    EXPECT_EQ(R.Out.find(" 0 loaded from the store"), std::string::npos) << R.Out; // it did load tiles
    const CliRun G = Sabre("world render '" + Empty + "' '" + Empty + ".png'" + Camera);
    ASSERT_EQ(G.Code, 0) << G.Out << G.Err;
    const std::vector<uint8_t> Png = ReadBytes(Baked + ".png");
    ASSERT_GT(Png.size(), 100u);
    EXPECT_EQ(Png, ReadBytes(Empty + ".png"));
#if defined(SABRE_W8_CHECK)
    // The depth frame against the formula's height field (bench/w8_check, independent of Sabre).
    const CliRun C = Shell(std::string("'") + SABRE_W8_CHECK + "' --threads 1 --hole-distance 280 --dir '" + Dump + "'");
    EXPECT_EQ(C.Code, 0) << C.Out << C.Err;
    EXPECT_NE(C.Out.find("\"holes\":0,\"detail\":1.000000,"), std::string::npos) << C.Out;
#endif

    // A corrupt stored tile: reported, set aside, and the frame is the same (from the generator).
    const std::vector<std::string> Names = TileFiles(Baked);
    ASSERT_FALSE(Names.empty());
    const std::string Victim = Baked + "/tile_1_1_0.sbr";
    std::vector<uint8_t> Bytes = ReadBytes(Victim);
    ASSERT_GT(Bytes.size(), 300u);
    Bytes.resize(Bytes.size() / 2); // truncated
    std::ofstream(Victim, std::ios::binary | std::ios::trunc).write(reinterpret_cast<const char*>(Bytes.data()), std::streamsize(Bytes.size()));
    R = Sabre("world render '" + Baked + "' '" + Baked + "_2.png'" + Camera);
    ASSERT_EQ(R.Code, 0) << R.Out << R.Err;
    EXPECT_NE(R.Err.find("tile (1, 1, 0)"), std::string::npos) << R.Err;
    EXPECT_NE(R.Out.find("1 corrupt"), std::string::npos) << R.Out;
    EXPECT_EQ(ReadBytes(Victim + ".corrupt-1"), Bytes);
    EXPECT_EQ(ReadBytes(Baked + "_2.png"), Png);
    EXPECT_NE(Sabre("world render '" + Baked + "' '" + Baked + ".jpg'" + Camera).Code, 0);
    EXPECT_NE(Sabre("world render '" + Baked + "' '" + Baked + "_3.png' --camera 0,200").Code, 0);
#endif
}
