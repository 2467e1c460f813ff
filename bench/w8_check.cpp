// w8_check: the W8 checks that do not trust the library (shared/bench/WORKLOADS.md, W8). It reads
// the frames `sabre_bench --only W8 --w8-dump DIR` wrote (DIR/<run>_<x0>_<t>.depth: float32
// little-endian, width x height, row 0 at the top, +inf for sky; DIR/<run>_<x0>_<t>.json: run, x0,
// t, eye_voxel, eye_offset, dir, up, fov_y_deg, width, height), marches the W8 formula's height
// field along the same pinhole rays and prints one JSON line per frame and a summary line:
//   holes   pixels that show sky where the height field has ground nearer than 7,680 voxels,
//           more than 2 pixels (Chebyshev) from a silhouette of the height field;
//   detail  the fraction of ground pixels (ground in the dump, or in the height field nearer than
//           7,680) whose dumped depth is within max(2, 3 x footprint) voxels of the height
//           field's, footprint = the pixel's width at that distance;
// and terrain_checksum, the occupied voxels of the formula for x, z in [0, 4096), y in [0, 256).
// It links nothing of the library: the formula, the camera model and the march are written here.
//
// The reference depth is exact for the voxel model: the distance from the eye to where the ray
// enters the first occupied voxel. The ray walks the (x, z) columns it crosses (a 2D DDA) inside
// the band of heights the formula can reach; in each column it hits either the column's side
// below the surface or its top face.
//
// Usage: w8_check [--dir DIR] [--min-detail F] [--threads N] [--checksum-only] [--write-reference DIR] [--hole-distance D]
// --hole-distance D replaces 7,680 (for frames of a world with a shorter view distance).
// --write-reference DIR writes each frame's reference depths as DIR/<frame>.ref (the .depth layout).
// Exit status: 0 when every frame has 0 holes and detail >= F (default 0.99), 1 otherwise,
// 2 on bad input (unreadable or malformed files; the message names them).
#include <algorithm>
#include <cerrno>
#include <cinttypes>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <dirent.h>
#include <map>
#include <string>
#include <thread>
#include <vector>

namespace {

constexpr double kTau = 2 * 3.14159265358979323846;
constexpr int64_t kPeriod = 65536;
constexpr double kHoleDistance = 7680; // W8's (--hole-distance replaces it)
constexpr double kMaxDistance = 16384; // the reference march stops here (sky beyond)
constexpr int kHMax = 96 + 40 + 16 + 6; // h < kHMax everywhere: a ray above it meets nothing
constexpr int kHMin = 96 - 40 - 16 - 6; // h >= kHMin everywhere: a ray below it is in the ground

// The formula's terms, tabulated over one period with exactly the formula's expressions (the
// arguments computed as written), so that h from the tables equals h computed directly.
struct Terrain
{
    std::vector<double> A, B, C, D, E;
    Terrain() : A(kPeriod), B(kPeriod), C(2 * kPeriod), D(kPeriod), E(kPeriod)
    {
        for (int64_t I = 0; I < kPeriod; ++I)
        {
            const double V = double(I);
            A[I] = std::sin(kTau * V / 4096);
            B[I] = std::cos(kTau * V / 2048);
            D[I] = std::sin(kTau * V / 64);
            E[I] = std::sin(kTau * V / 128);
        }
        for (int64_t I = 0; I < 2 * kPeriod; ++I) C[I] = std::sin(kTau * double(I) / 512);
    }
    static int64_t Mod(int64_t V) { return ((V % kPeriod) + kPeriod) % kPeriod; }
    double Value(int64_t X, int64_t Z) const
    {
        const int64_t P = Mod(X), Q = Mod(Z);
        return 96 + 40 * A[P] * B[Q] + 16 * C[P + Q] + 6 * D[P] * E[Q];
    }
    int H(int64_t X, int64_t Z) const { return int(std::floor(Value(X, Z))); }
};

// The same h straight from the formula (no tables): the checksum's reference for the tables.
double DirectValue(int64_t X, int64_t Z)
{
    const double P = double(Terrain::Mod(X)), Q = double(Terrain::Mod(Z));
    return 96 + 40 * std::sin(kTau * P / 4096) * std::cos(kTau * Q / 2048) + 16 * std::sin(kTau * (P + Q) / 512) +
           6 * std::sin(kTau * P / 64) * std::sin(kTau * Q / 128);
}

// ---- a small JSON reader (objects, arrays, strings, numbers kept as text, true/false/null) ----
struct Json
{
    enum Kind { kNull, kBool, kNumber, kString, kArray, kObject } K = kNull;
    std::string Text; // number or string
    std::vector<Json> Items;
    std::map<std::string, Json> Fields;
};

struct Parser
{
    const char* P;
    const char* End;
    std::string Error;
    void Ws()
    {
        while (P < End && (*P == ' ' || *P == '\n' || *P == '\r' || *P == '\t')) ++P;
    }
    bool Fail(const char* Why)
    {
        if (Error.empty()) Error = Why;
        return false;
    }
    bool String(std::string* Out)
    {
        if (P >= End || *P != '"') return Fail("expected a string");
        ++P;
        while (P < End && *P != '"')
        {
            if (*P == '\\')
            {
                if (++P >= End) return Fail("bad escape");
                const char C = *P;
                *Out += C == 'n' ? '\n' : C == 't' ? '\t' : C == 'r' ? '\r' : C;
                if (C == 'u') return Fail("\\u escapes are not expected here");
            }
            else
                *Out += *P;
            ++P;
        }
        if (P >= End) return Fail("unterminated string");
        ++P;
        return true;
    }
    bool Value(Json* V, int Depth)
    {
        if (Depth > 16) return Fail("nested too deeply");
        Ws();
        if (P >= End) return Fail("unexpected end");
        if (*P == '{')
        {
            V->K = Json::kObject;
            ++P;
            Ws();
            if (P < End && *P == '}') return ++P, true;
            for (;;)
            {
                Ws();
                std::string Key;
                if (!String(&Key)) return false;
                Ws();
                if (P >= End || *P != ':') return Fail("expected ':'");
                ++P;
                Json Item;
                if (!Value(&Item, Depth + 1)) return false;
                if (V->Fields.count(Key)) return Fail("duplicate key");
                V->Fields[Key] = std::move(Item);
                Ws();
                if (P < End && *P == ',') { ++P; continue; }
                if (P < End && *P == '}') return ++P, true;
                return Fail("expected ',' or '}'");
            }
        }
        if (*P == '[')
        {
            V->K = Json::kArray;
            ++P;
            Ws();
            if (P < End && *P == ']') return ++P, true;
            for (;;)
            {
                Json Item;
                if (!Value(&Item, Depth + 1)) return false;
                V->Items.push_back(std::move(Item));
                Ws();
                if (P < End && *P == ',') { ++P; continue; }
                if (P < End && *P == ']') return ++P, true;
                return Fail("expected ',' or ']'");
            }
        }
        if (*P == '"')
        {
            V->K = Json::kString;
            return String(&V->Text);
        }
        const char* S = P;
        while (P < End && (std::strchr("+-.eE", *P) || (*P >= '0' && *P <= '9') || (*P >= 'a' && *P <= 'z'))) ++P;
        V->Text.assign(S, P);
        if (V->Text == "true" || V->Text == "false") return V->K = Json::kBool, true;
        if (V->Text == "null") return V->K = Json::kNull, true;
        if (V->Text.empty()) return Fail("unexpected character");
        V->K = Json::kNumber;
        return true;
    }
};

// ---- one dumped frame ----
struct Frame
{
    std::string Name, Run, X0;
    int64_t T = 0;
    int64_t EyeVoxel[3] = {0, 0, 0};
    double EyeOffset[3] = {0, 0, 0}, Dir[3] = {0, 0, 0}, Up[3] = {0, 0, 0};
    double FovYDeg = 0;
    int W = 0, H = 0;
    std::vector<float> Depth;
};

bool Number(const Json& J, double* Out)
{
    if (J.K != Json::kNumber) return false;
    char* E = nullptr;
    errno = 0;
    *Out = std::strtod(J.Text.c_str(), &E);
    return E == J.Text.c_str() + J.Text.size() && errno == 0 && std::isfinite(*Out);
}

bool Integer(const Json& J, int64_t* Out)
{
    if (J.K != Json::kNumber) return false;
    char* E = nullptr;
    errno = 0;
    const long long V = std::strtoll(J.Text.c_str(), &E, 10);
    if (E == J.Text.c_str() + J.Text.size() && errno == 0)
    {
        *Out = int64_t(V);
        return true;
    }
    double D; // an integer written as a double (1099511627776.0, 1.099511627776e12)
    if (!Number(J, &D) || D != std::floor(D) || std::fabs(D) > 9.0e18) return false;
    *Out = int64_t(D);
    return true;
}

bool ReadFile(const std::string& Path, std::string* Out)
{
    std::FILE* F = std::fopen(Path.c_str(), "rb");
    if (!F) return false;
    char Buf[65536];
    size_t N;
    while ((N = std::fread(Buf, 1, sizeof Buf, F)) > 0) Out->append(Buf, N);
    const bool Ok = !std::ferror(F);
    std::fclose(F);
    return Ok;
}

// Loads DIR/Name.json and DIR/Name.depth; false with Error naming the file and the problem.
bool LoadFrame(const std::string& Dir, const std::string& Name, Frame* F, std::string* Error)
{
    const std::string JPath = Dir + "/" + Name + ".json", DPath = Dir + "/" + Name + ".depth";
    std::string Text;
    if (!ReadFile(JPath, &Text)) return *Error = JPath + ": cannot read: " + std::strerror(errno), false;
    Parser Ps{Text.data(), Text.data() + Text.size(), ""};
    Json J;
    if (!Ps.Value(&J, 0) || J.K != Json::kObject) return *Error = JPath + ": not a JSON object: " + Ps.Error, false;
    const auto Need = [&](const char* Key) -> const Json* {
        auto It = J.Fields.find(Key);
        if (It == J.Fields.end()) { *Error = JPath + ": no key \"" + Key + "\""; return nullptr; }
        return &It->second;
    };
    const auto Bad = [&](const char* Key) { return *Error = JPath + ": bad \"" + Key + "\"", false; };
    const char* Keys[] = {"run", "x0", "t", "eye_voxel", "eye_offset", "dir", "up", "fov_y_deg", "width", "height"};
    for (const char* K : Keys)
        if (!Need(K)) return false;
    F->Name = Name;
    if (J.Fields["run"].K != Json::kString) return Bad("run");
    F->Run = J.Fields["run"].Text;
    F->X0 = J.Fields["x0"].Text;
    if (!Integer(J.Fields["t"], &F->T)) return Bad("t");
    const auto Vec3 = [&](const char* Key, double* Out) {
        const Json& V = J.Fields[Key];
        if (V.K != Json::kArray || V.Items.size() != 3) return false;
        for (int I = 0; I < 3; ++I)
            if (!Number(V.Items[size_t(I)], &Out[I])) return false;
        return true;
    };
    const Json& EV = J.Fields["eye_voxel"];
    if (EV.K != Json::kArray || EV.Items.size() != 3) return Bad("eye_voxel");
    for (int I = 0; I < 3; ++I)
        if (!Integer(EV.Items[size_t(I)], &F->EyeVoxel[I])) return Bad("eye_voxel");
    if (!Vec3("eye_offset", F->EyeOffset)) return Bad("eye_offset");
    for (double O : F->EyeOffset)
        if (!(O >= 0 && O < 1)) return Bad("eye_offset");
    if (!Vec3("dir", F->Dir)) return Bad("dir");
    if (!Vec3("up", F->Up)) return Bad("up");
    if (!Number(J.Fields["fov_y_deg"], &F->FovYDeg) || !(F->FovYDeg > 0 && F->FovYDeg < 180)) return Bad("fov_y_deg");
    int64_t W = 0, H = 0;
    if (!Integer(J.Fields["width"], &W) || W < 1 || W > 16384) return Bad("width");
    if (!Integer(J.Fields["height"], &H) || H < 1 || H > 16384) return Bad("height");
    F->W = int(W);
    F->H = int(H);
    std::string Bytes;
    if (!ReadFile(DPath, &Bytes)) return *Error = DPath + ": cannot read: " + std::strerror(errno), false;
    if (Bytes.size() != size_t(W) * size_t(H) * 4)
        return *Error = DPath + ": " + std::to_string(Bytes.size()) + " bytes, not width x height x 4 = " +
                        std::to_string(size_t(W) * size_t(H) * 4), false;
    F->Depth.resize(size_t(W) * size_t(H));
    for (size_t I = 0; I < F->Depth.size(); ++I)
    {
        const uint8_t* P = reinterpret_cast<const uint8_t*>(Bytes.data()) + 4 * I;
        const uint32_t U = uint32_t(P[0]) | uint32_t(P[1]) << 8 | uint32_t(P[2]) << 16 | uint32_t(P[3]) << 24;
        float V;
        std::memcpy(&V, &U, 4);
        if (std::isnan(V) || V < 0 || (std::isinf(V) && V < 0))
            return *Error = DPath + ": pixel " + std::to_string(I) + " is not a distance or +inf", false;
        F->Depth[I] = V;
    }
    return true;
}

// ---- the camera and the reference march ----
struct V3
{
    double X, Y, Z;
};
V3 Add(V3 A, V3 B) { return {A.X + B.X, A.Y + B.Y, A.Z + B.Z}; }
V3 Mul(V3 A, double S) { return {A.X * S, A.Y * S, A.Z * S}; }
V3 Cross(V3 A, V3 B) { return {A.Y * B.Z - A.Z * B.Y, A.Z * B.X - A.X * B.Z, A.X * B.Y - A.Y * B.X}; }
V3 Norm(V3 A)
{
    const double L = std::sqrt(A.X * A.X + A.Y * A.Y + A.Z * A.Z);
    return {A.X / L, A.Y / L, A.Z / L};
}

// The distance from O (x and z relative to the column Base[0], Base[2]; y absolute) along the unit direction D to where
// the ray enters the first occupied voxel, or +inf when there is none before kMaxDistance.
double March(const Terrain& Tr, const int64_t Base[3], V3 O, V3 D)
{
    double T0 = 0, T1 = kMaxDistance;
    if (O.Y >= kHMax)
    {
        if (D.Y >= 0) return INFINITY;
        T0 = (kHMax - O.Y) / D.Y;
    }
    if (D.Y < 0) T1 = std::min(T1, (kHMin - O.Y) / D.Y + 1e-9);
    if (T0 >= T1) return INFINITY;
    // Column walk from T0: column (Cx, Cz) relative to Base.
    const double Px = O.X + T0 * D.X, Pz = O.Z + T0 * D.Z;
    int64_t Cx = int64_t(std::floor(Px)), Cz = int64_t(std::floor(Pz));
    const int Sx = D.X > 0 ? 1 : -1, Sz = D.Z > 0 ? 1 : -1;
    const double Ix = D.X != 0 ? 1 / std::fabs(D.X) : INFINITY, Iz = D.Z != 0 ? 1 / std::fabs(D.Z) : INFINITY;
    double Tx = D.X != 0 ? (double(D.X > 0 ? Cx + 1 : Cx) - O.X) / D.X : INFINITY;
    double Tz = D.Z != 0 ? (double(D.Z > 0 ? Cz + 1 : Cz) - O.Z) / D.Z : INFINITY;
    double T = T0;
    while (T < T1)
    {
        const double TExit = std::min(Tx, Tz);
        const int H = Tr.H(Base[0] + Cx, Base[2] + Cz);
        const double YIn = O.Y + T * D.Y;
        if (YIn < H && YIn >= 0) return T; // through the column's side (or starting inside it)
        if (D.Y < 0)
        {
            const double TTop = (double(H) - O.Y) / D.Y; // where the ray crosses the top face
            if (TTop >= T && TTop < TExit && TTop < T1 + 1) return TTop;
        }
        T = TExit;
        if (Tx < Tz)
        {
            Cx += Sx;
            Tx += Ix;
        }
        else
        {
            Cz += Sz;
            Tz += Iz;
        }
    }
    return INFINITY;
}

struct Result
{
    uint64_t Holes = 0, Ground = 0, Close = 0, GroundOff = 0, CloseOff = 0, Silhouette = 0;
};

Result CheckFrame(const Terrain& Tr, const Frame& F, unsigned Threads, double HoleDistance, const std::string& RefPath)
{
    const V3 Fw = Norm({F.Dir[0], F.Dir[1], F.Dir[2]});
    const V3 R = Norm(Cross(Fw, {F.Up[0], F.Up[1], F.Up[2]}));
    const V3 U = Cross(R, Fw);
    const double Tan = std::tan(F.FovYDeg * 3.14159265358979323846 / 360);
    const double Aspect = double(F.W) / double(F.H);
    // The eye relative to the column (x, z) of its voxel; y absolute (heights are small numbers).
    const V3 O{F.EyeOffset[0], double(F.EyeVoxel[1]) + F.EyeOffset[1], F.EyeOffset[2]};
    std::vector<double> Ref(F.Depth.size());
    std::vector<std::thread> Pool;
    for (unsigned K = 0; K < Threads; ++K)
        Pool.emplace_back([&, K] {
            for (int Py = int(K); Py < F.H; Py += int(Threads))
                for (int Px = 0; Px < F.W; ++Px)
                {
                    const double Sx = (2 * (Px + 0.5) / F.W - 1) * Tan * Aspect;
                    const double Sy = (1 - 2 * (Py + 0.5) / F.H) * Tan;
                    const V3 D = Norm(Add(Add(Fw, Mul(R, Sx)), Mul(U, Sy)));
                    Ref[size_t(Py) * size_t(F.W) + size_t(Px)] = March(Tr, F.EyeVoxel, O, D);
                }
        });
    for (std::thread& T : Pool) T.join();
    if (!RefPath.empty())
        if (std::FILE* Out = std::fopen(RefPath.c_str(), "wb"))
        {
            for (double V : Ref)
            {
                const float Fv = float(V);
                uint32_t U;
                std::memcpy(&U, &Fv, 4);
                const uint8_t B[4] = {uint8_t(U), uint8_t(U >> 8), uint8_t(U >> 16), uint8_t(U >> 24)};
                std::fwrite(B, 1, 4, Out);
            }
            std::fclose(Out);
        }

    const double PixelAngle = 2 * Tan / F.H; // a pixel's width per unit distance
    const auto Tolerance = [&](double Depth) { return std::max(2.0, 3 * PixelAngle * Depth); };
    // Silhouettes of the height field: a pixel whose 4-neighbour is sky while it is ground, or
    // whose neighbour's depth jumps by more than the neighbour distance allows for one surface.
    std::vector<uint8_t> Sil(Ref.size(), 0);
    const auto At = [&](int X, int Y) { return size_t(Y) * size_t(F.W) + size_t(X); };
    for (int Y = 0; Y < F.H; ++Y)
        for (int X = 0; X < F.W; ++X)
        {
            const double A = Ref[At(X, Y)];
            const int N[2][2] = {{X + 1, Y}, {X, Y + 1}};
            for (const auto& Q : N)
            {
                if (Q[0] >= F.W || Q[1] >= F.H) continue;
                const double B = Ref[At(Q[0], Q[1])];
                bool Edge;
                if (std::isinf(A) || std::isinf(B))
                    Edge = std::isinf(A) != std::isinf(B);
                else
                    Edge = std::fabs(A - B) > 0.1 * std::min(A, B) + 2 * Tolerance(std::min(A, B));
                if (Edge) Sil[At(X, Y)] = Sil[At(Q[0], Q[1])] = 1;
            }
        }
    std::vector<uint8_t> Near(Ref.size(), 0);
    for (int Y = 0; Y < F.H; ++Y)
        for (int X = 0; X < F.W; ++X)
            if (Sil[At(X, Y)])
                for (int Dy = -2; Dy <= 2; ++Dy)
                    for (int Dx = -2; Dx <= 2; ++Dx)
                        if (X + Dx >= 0 && X + Dx < F.W && Y + Dy >= 0 && Y + Dy < F.H) Near[At(X + Dx, Y + Dy)] = 1;
    Result Res;
    for (size_t I = 0; I < Ref.size(); ++I)
    {
        const double G = F.Depth[I], H = Ref[I];
        const bool RefGround = H < HoleDistance;
        Res.Silhouette += Near[I];
        if (std::isinf(G) && RefGround && !Near[I]) ++Res.Holes;
        if (!std::isinf(G) || RefGround)
        {
            const bool Ok = !std::isinf(G) && !std::isinf(H) && std::fabs(G - H) <= Tolerance(H);
            ++Res.Ground;
            Res.Close += Ok;
            if (!Near[I])
            {
                ++Res.GroundOff;
                Res.CloseOff += Ok;
            }
        }
    }
    return Res;
}

// Occupied voxels of the formula for x, z in [0, 4096), y in [0, 256); *Mismatch counts sampled
// columns where the tables and the direct formula disagree, *Close those within 1e-9 of an integer
// (where another evaluation order could round h the other way).
uint64_t TerrainChecksum(const Terrain& Tr, uint64_t* Mismatch, uint64_t* Close)
{
    uint64_t Sum = 0;
    *Mismatch = *Close = 0;
    for (int64_t Z = 0; Z < 4096; ++Z)
        for (int64_t X = 0; X < 4096; ++X)
        {
            const double V = Tr.Value(X, Z);
            if ((X * 7 + Z * 3) % 61 == 0 && V != DirectValue(X, Z)) ++*Mismatch; // a sample of the tables
            const int64_t H = int64_t(std::floor(V));
            *Close += std::fabs(V - std::round(V)) < 1e-9;
            Sum += uint64_t(std::min<int64_t>(std::max<int64_t>(H, 0), 256));
        }
    return Sum;
}

} // namespace

int main(int Argc, char** Argv)
{
    std::string Dir, RefDir;
    double MinDetail = 0.99, HoleDistance = kHoleDistance;
    unsigned Threads = std::max(1u, std::min(16u, std::thread::hardware_concurrency()));
    bool ChecksumOnly = false;
    for (int I = 1; I < Argc; ++I)
    {
        const std::string A = Argv[I];
        if (A == "--dir" && I + 1 < Argc)
            Dir = Argv[++I];
        else if (A == "--min-detail" && I + 1 < Argc)
            MinDetail = std::atof(Argv[++I]);
        else if (A == "--threads" && I + 1 < Argc)
            Threads = unsigned(std::max(1, std::atoi(Argv[++I])));
        else if (A == "--write-reference" && I + 1 < Argc)
            RefDir = Argv[++I];
        else if (A == "--hole-distance" && I + 1 < Argc)
            HoleDistance = std::atof(Argv[++I]);
        else if (A == "--checksum-only")
            ChecksumOnly = true;
        else
        {
            std::fprintf(stderr, "usage: w8_check [--dir DIR] [--min-detail F] [--threads N] [--checksum-only] [--write-reference DIR] [--hole-distance D]\n");
            return 2;
        }
    }
    if (Dir.empty() && !ChecksumOnly)
    {
        std::fprintf(stderr, "w8_check: --dir DIR (the --w8-dump folder) is required\n");
        return 2;
    }
    const Terrain Tr;
    uint64_t Mismatch = 0, Close = 0;
    const uint64_t Checksum = TerrainChecksum(Tr, &Mismatch, &Close);
    if (Mismatch)
    {
        std::fprintf(stderr, "w8_check: internal error: %" PRIu64 " columns differ between the tables and the formula\n",
                     Mismatch);
        return 2;
    }
    std::vector<std::string> Names;
    if (!ChecksumOnly)
    {
        DIR* D = ::opendir(Dir.c_str());
        if (!D)
        {
            std::fprintf(stderr, "w8_check: cannot open %s: %s\n", Dir.c_str(), std::strerror(errno));
            return 2;
        }
        while (const dirent* E = ::readdir(D))
        {
            const std::string N = E->d_name;
            if (N.size() > 5 && N.compare(N.size() - 5, 5, ".json") == 0 && N[0] != '.') Names.push_back(N.substr(0, N.size() - 5));
        }
        ::closedir(D);
        std::sort(Names.begin(), Names.end());
        if (Names.empty())
        {
            std::fprintf(stderr, "w8_check: no frames (*.json) in %s\n", Dir.c_str());
            return 2;
        }
    }
    uint64_t HolesTotal = 0, Failed = 0;
    double DetailMin = 1;
    for (const std::string& N : Names)
    {
        Frame F;
        std::string Error;
        if (!LoadFrame(Dir, N, &F, &Error))
        {
            std::fprintf(stderr, "w8_check: %s\n", Error.c_str());
            return 2;
        }
        const Result R = CheckFrame(Tr, F, Threads, HoleDistance, RefDir.empty() ? std::string() : RefDir + "/" + N + ".ref");
        const double Detail = R.Ground ? double(R.Close) / double(R.Ground) : 1.0;
        const double DetailOff = R.GroundOff ? double(R.CloseOff) / double(R.GroundOff) : 1.0;
        const bool Pass = R.Holes == 0 && Detail >= MinDetail;
        HolesTotal += R.Holes;
        DetailMin = std::min(DetailMin, Detail);
        Failed += !Pass;
        std::printf("{\"check\":\"w8_frame\",\"frame\":\"%s\",\"run\":\"%s\",\"x0\":%s,\"t\":%" PRId64
                    ",\"holes\":%" PRIu64 ",\"detail\":%.6f,\"ground_pixels\":%" PRIu64
                    ",\"silhouette_pixels\":%" PRIu64 ",\"detail_off_silhouette\":%.6f,\"pass\":%d}\n",
                    N.c_str(), F.Run.c_str(), F.X0.empty() ? "null" : F.X0.c_str(), F.T, R.Holes, Detail, R.Ground,
                    R.Silhouette, DetailOff, Pass ? 1 : 0);
        std::fflush(stdout);
    }
    std::printf("{\"check\":\"w8\",\"frames\":%zu,\"frames_failed\":%" PRIu64 ",\"holes_total\":%" PRIu64
                ",\"detail_min\":%.6f,\"min_detail\":%.4f,\"terrain_checksum\":%" PRIu64
                ",\"terrain_columns_within_1e-9_of_an_integer\":%" PRIu64 "}\n",
                Names.size(), Failed, HolesTotal, DetailMin, MinDetail, Checksum, Close);
    return Failed ? 1 : 0;
}
