// bench/w8_check, W8's independent checker, run as a process on synthetic dumps written here from
// the formula by a different method (a voxel-by-voxel 3D DDA with the formula evaluated directly,
// not the checker's column walk): a perfect dump passes with 0 holes and detail 1, at the origin
// and 2^40 voxels out; a punched hole, depths off by more than the tolerance and malformed files
// are caught; depths within the tolerance pass; terrain_checksum equals a direct count.
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <sys/wait.h>

#include <cinttypes>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <dirent.h>
#include <string>
#include <unordered_map>
#include <vector>

namespace {

constexpr double kTau = 2 * 3.14159265358979323846;

int64_t Mod(int64_t V) { return ((V % 65536) + 65536) % 65536; }

int Height(int64_t X, int64_t Z)
{
    const double P = double(Mod(X)), Q = double(Mod(Z));
    return int(std::floor(96 + 40 * std::sin(kTau * P / 4096) * std::cos(kTau * Q / 2048) +
                          16 * std::sin(kTau * (P + Q) / 512) + 6 * std::sin(kTau * P / 64) * std::sin(kTau * Q / 128)));
}

struct Dump
{
    int W = 96, H = 54;
    int64_t Eye[3];
    double Offset[3];
    double Dir[3] = {1, -0.35, 0.2};
    std::vector<float> Depth;
};

// The W8 camera at frame T of the flight starting at X0 = Z0, depths by a 3D DDA over voxels.
Dump Perfect(int64_t X0, int T)
{
    Dump D;
    D.Eye[0] = X0 + 32 * T;
    D.Eye[1] = 200;
    D.Eye[2] = X0;
    D.Offset[0] = 0;
    D.Offset[1] = 0;
    D.Offset[2] = 0.5;
    const double L = std::sqrt(1 + 0.35 * 0.35 + 0.2 * 0.2);
    const double F[3] = {1 / L, -0.35 / L, 0.2 / L};
    double R[3] = {F[1] * 0 - F[2] * 1, F[2] * 0 - F[0] * 0, F[0] * 1 - F[1] * 0}; // F x (0,1,0)
    const double RL = std::sqrt(R[0] * R[0] + R[1] * R[1] + R[2] * R[2]);
    for (double& C : R) C /= RL;
    const double U[3] = {R[1] * F[2] - R[2] * F[1], R[2] * F[0] - R[0] * F[2], R[0] * F[1] - R[1] * F[0]};
    const double Tan = std::tan(kTau / 12); // half of the 60-degree field of view
    std::unordered_map<uint64_t, int> Cache;
    const auto H = [&](int64_t X, int64_t Z) {
        const uint64_t K = uint64_t(Mod(X)) << 16 | uint64_t(Mod(Z));
        auto It = Cache.find(K);
        if (It != Cache.end()) return It->second;
        return Cache[K] = Height(X, Z);
    };
    D.Depth.resize(size_t(D.W) * D.H);
    for (int Py = 0; Py < D.H; ++Py)
        for (int Px = 0; Px < D.W; ++Px)
        {
            const double Sx = (2 * (Px + 0.5) / D.W - 1) * Tan * D.W / D.H, Sy = (1 - 2 * (Py + 0.5) / D.H) * Tan;
            double Dv[3];
            for (int I = 0; I < 3; ++I) Dv[I] = F[I] + Sx * R[I] + Sy * U[I];
            const double DL = std::sqrt(Dv[0] * Dv[0] + Dv[1] * Dv[1] + Dv[2] * Dv[2]);
            for (double& C : Dv) C /= DL;
            // Amanatides-Woo over voxels, relative to the eye's voxel.
            int64_t V[3] = {0, 0, 0};
            double TMax[3], TDelta[3];
            int Step[3];
            for (int I = 0; I < 3; ++I)
            {
                Step[I] = Dv[I] > 0 ? 1 : -1;
                TDelta[I] = Dv[I] != 0 ? 1 / std::fabs(Dv[I]) : INFINITY;
                TMax[I] = Dv[I] > 0 ? (1 - D.Offset[I]) / Dv[I] : Dv[I] < 0 ? -D.Offset[I] / Dv[I] : INFINITY;
            }
            double T = 0, Hit = INFINITY;
            while (T < 9000)
            {
                const int64_t Y = D.Eye[1] + V[1];
                // h < 96 + 40 + 16 + 6 everywhere, so higher voxels need no look-up.
                if (Y >= 0 && Y < 158 && Y < H(D.Eye[0] + V[0], D.Eye[2] + V[2]))
                {
                    Hit = T;
                    break;
                }
                if (Y > 400 && Dv[1] >= 0) break;
                const int A = TMax[0] < TMax[1] ? (TMax[0] < TMax[2] ? 0 : 2) : (TMax[1] < TMax[2] ? 1 : 2);
                T = TMax[A];
                TMax[A] += TDelta[A];
                V[A] += Step[A];
            }
            D.Depth[size_t(Py) * D.W + Px] = float(Hit);
        }
    return D;
}

std::string Folder(const std::string& Name)
{
    const std::string D = std::string(SABRE_TEST_OUTPUT_DIR) + "/w8_checker_" + Name;
    ::mkdir(D.c_str(), 0777);
    if (DIR* Dir = ::opendir(D.c_str()))
    {
        while (const dirent* E = ::readdir(Dir))
            if (E->d_name[0] != '.') ::unlink((D + "/" + E->d_name).c_str());
        ::closedir(Dir);
    }
    return D;
}

void Write(const std::string& Dir, const std::string& Run, int64_t X0, int T, const Dump& D, bool Json = true)
{
    const std::string Base = Dir + "/" + Run + "_" + std::to_string(X0) + "_" + std::to_string(T);
    std::FILE* F = std::fopen((Base + ".depth").c_str(), "wb");
    ASSERT_TRUE(F);
    for (float V : D.Depth)
    {
        uint32_t U;
        std::memcpy(&U, &V, 4);
        const uint8_t B[4] = {uint8_t(U), uint8_t(U >> 8), uint8_t(U >> 16), uint8_t(U >> 24)};
        std::fwrite(B, 1, 4, F);
    }
    std::fclose(F);
    if (!Json) return;
    F = std::fopen((Base + ".json").c_str(), "w");
    ASSERT_TRUE(F);
    std::fprintf(F,
                 "{\"run\":\"%s\",\"x0\":%" PRId64 ",\"t\":%d,\"eye_voxel\":[%" PRId64 ",%" PRId64 ",%" PRId64
                 "],\"eye_offset\":[%.17g,%.17g,%.17g],\"dir\":[%.17g,%.17g,%.17g],\"up\":[0,1,0],"
                 "\"fov_y_deg\":60,\"width\":%d,\"height\":%d}\n",
                 Run.c_str(), X0, T, D.Eye[0], D.Eye[1], D.Eye[2], D.Offset[0], D.Offset[1], D.Offset[2], D.Dir[0],
                 D.Dir[1], D.Dir[2], D.W, D.H);
    std::fclose(F);
}

struct CheckRun
{
    int Status = -1;
    std::string Out;
};

CheckRun Check(const std::string& Dir, const std::string& Extra = "")
{
    CheckRun R;
    const std::string Cmd = std::string(SABRE_W8_CHECK) + " --threads 2 --dir '" + Dir + "' " + Extra + " 2>&1";
    std::FILE* P = ::popen(Cmd.c_str(), "r");
    if (!P) return R;
    char Buf[4096];
    size_t N;
    while ((N = std::fread(Buf, 1, sizeof Buf, P)) > 0) R.Out.append(Buf, N);
    const int S = ::pclose(P);
    R.Status = WIFEXITED(S) ? WEXITSTATUS(S) : -1;
    return R;
}

// The value of an integer or decimal key in the first line holding Frame (or the summary line).
double Key(const std::string& Out, const std::string& Line, const std::string& K)
{
    size_t At = Out.find(Line);
    if (At == std::string::npos) return NAN;
    const size_t End = Out.find('\n', At);
    const std::string L = Out.substr(At, End - At);
    const size_t P = L.find("\"" + K + "\":");
    if (P == std::string::npos) return NAN;
    return std::strtod(L.c_str() + P + K.size() + 3, nullptr);
}

} // namespace

TEST(W8Checker, PerfectDumpsPassAtTheOriginAndFarOut)
{
    const std::string D = Folder("perfect");
    const int64_t Far = int64_t(1) << 40;
    Write(D, "settled", 0, 0, Perfect(0, 0));
    Write(D, "settled", 0, 600, Perfect(0, 600));
    Write(D, "settled", Far, 600, Perfect(Far, 600));
    const CheckRun R = Check(D);
    EXPECT_EQ(R.Status, 0) << R.Out;
    for (const char* F : {"\"frame\":\"settled_0_0\"", "\"frame\":\"settled_0_600\"", "\"frame\":\"settled_1099511627776_600\""})
    {
        EXPECT_EQ(Key(R.Out, F, "holes"), 0) << F << "\n" << R.Out;
        EXPECT_EQ(Key(R.Out, F, "detail"), 1) << F << "\n" << R.Out;
        EXPECT_GT(Key(R.Out, F, "ground_pixels"), 0.4 * 96 * 54) << F;
    }
    EXPECT_EQ(Key(R.Out, "\"check\":\"w8\"", "frames"), 3);
}

TEST(W8Checker, HolesAndLostDetailAreCaught)
{
    // A 10 x 10 hole punched into the ground in the lower middle of the frame.
    const std::string D = Folder("hole");
    Dump P = Perfect(0, 100);
    Dump Holed = P;
    int Punched = 0;
    for (int Y = 40; Y < 50; ++Y)
        for (int X = 40; X < 50; ++X)
        {
            ASSERT_TRUE(std::isfinite(Holed.Depth[size_t(Y) * P.W + X]));
            Holed.Depth[size_t(Y) * P.W + X] = INFINITY;
            ++Punched;
        }
    Write(D, "streamed", 0, 100, Holed);
    CheckRun R = Check(D);
    EXPECT_EQ(R.Status, 1) << R.Out;
    const double Holes = Key(R.Out, "streamed_0_100", "holes");
    EXPECT_GT(Holes, 0.5 * Punched) << R.Out; // all but the pixels near a silhouette
    EXPECT_LE(Holes, Punched) << R.Out;
    EXPECT_LT(Key(R.Out, "streamed_0_100", "detail"), 1) << R.Out;

    // Depths off by 1 voxel are within the tolerance (max(2, 3 footprints)); off by 60 they are not.
    const std::string E = Folder("detail");
    Dump Near = P, Off = P;
    uint64_t Ground = 0, Moved = 0;
    for (size_t I = 0; I < P.Depth.size(); ++I)
        if (std::isfinite(P.Depth[I]))
        {
            ++Ground;
            Near.Depth[I] += 1;
            if (I >= P.Depth.size() / 2)
            {
                Off.Depth[I] += 60;
                ++Moved;
            }
        }
    Write(E, "settled", 0, 100, Near);
    R = Check(E);
    EXPECT_EQ(R.Status, 0) << R.Out;
    EXPECT_EQ(Key(R.Out, "settled_0_100", "detail"), 1) << R.Out;
    Write(E, "settled", 0, 100, Off);
    R = Check(E);
    EXPECT_EQ(R.Status, 1) << R.Out;
    EXPECT_EQ(Key(R.Out, "settled_0_100", "holes"), 0) << R.Out;
    // The lower half is near ground: 60 voxels is past every pixel's tolerance there.
    EXPECT_NEAR(Key(R.Out, "settled_0_100", "detail"), double(Ground - Moved) / double(Ground), 2e-6) << R.Out;
    EXPECT_EQ(Check(E, "--min-detail 0.1").Status, 0);
}

TEST(W8Checker, MalformedDumpsAreRefused)
{
    const std::string D = Folder("malformed");
    Dump P = Perfect(0, 0);
    Dump Short = P;
    Short.Depth.pop_back();
    Write(D, "settled", 0, 0, Short);
    EXPECT_EQ(Check(D).Status, 2);
    Folder("malformed");
    Write(D, "settled", 0, 0, P, false); // a depth file without its .json: no frames
    EXPECT_EQ(Check(D).Status, 2);
    std::FILE* F = std::fopen((D + "/settled_0_0.json").c_str(), "w");
    std::fprintf(F, "{\"run\":\"settled\",\"x0\":0,\"t\":0}\n"); // keys missing
    std::fclose(F);
    const CheckRun R = Check(D);
    EXPECT_EQ(R.Status, 2);
    EXPECT_NE(R.Out.find("eye_voxel"), std::string::npos) << R.Out;
    EXPECT_EQ(Check(D + "/absent").Status, 2);
}

TEST(W8Checker, TerrainChecksumIsTheDirectCount)
{
    uint64_t Sum = 0;
    for (int64_t Z = 0; Z < 4096; ++Z)
        for (int64_t X = 0; X < 4096; ++X) Sum += uint64_t(std::min(std::max(Height(X, Z), 0), 256));
    const std::string D = Folder("checksum");
    const CheckRun R = Check(D, "--checksum-only");
    EXPECT_EQ(R.Status, 0) << R.Out;
    char Want[64];
    std::snprintf(Want, sizeof Want, "\"terrain_checksum\":%" PRIu64 ",", Sum);
    EXPECT_NE(R.Out.find(Want), std::string::npos) << Want << "\n" << R.Out;
}
