// Normals re-derived from occupancy for imported .vox voxels (sbr_vox_options.DeriveNormals): the
// file stores none, and the face a ray enters turns a flat sloped surface into a staircase of
// stripes. The normal of a voxel is the direction in which the occupancy around it falls fastest:
// minus the gradient of the occupancy smoothed by a Gaussian (sigma 2.5 voxels, cut at a radius of
// 6), summed directly over that ball. On a flat surface the staircase's steps average out over the
// ball, so every voxel of a plane gets the plane's normal to within about 2 degrees (a smaller ball
// leaves the steps' pattern in the normals and the shading: 3 degrees at a radius of 5, 8 at 3).
#include "core/parallel.h"
#include "io/io_internal.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <unordered_map>
#include <vector>

namespace sbr {
namespace io {
namespace {

constexpr int kRadius = 6;
constexpr int kTile = 16;                         // voxels along a side of an occupancy tile
constexpr int kLocal = kTile + 2 * kRadius;       // a tile with the rim the ball reaches
constexpr size_t kTileWords = kTile * kTile * kTile / 64;

struct Tap
{
    int Offset; // into the local grid
    float X, Y, Z; // the offset, times its weight
};

// The ball's offsets and weights, as offsets into a local grid of side kLocal.
std::vector<Tap> Taps()
{
    std::vector<Tap> T;
    const double Sigma = 2.5;
    for (int Z = -kRadius; Z <= kRadius; ++Z)
        for (int Y = -kRadius; Y <= kRadius; ++Y)
            for (int X = -kRadius; X <= kRadius; ++X)
            {
                const int R2 = X * X + Y * Y + Z * Z;
                if (R2 == 0 || R2 > kRadius * kRadius) continue;
                const float W = float(std::exp(-R2 / (2 * Sigma * Sigma)));
                T.push_back(Tap{(Z * kLocal + Y) * kLocal + X, W * float(X), W * float(Y), W * float(Z)});
            }
    return T;
}

uint64_t TileKey(int64_t X, int64_t Y, int64_t Z)
{
    return uint64_t(X) | uint64_t(Y) << 21 | uint64_t(Z) << 42; // tile coordinates < 2^17
}

} // namespace

void DeriveVoxNormals(const std::vector<uint64_t>& Codes, uint32_t Threads, std::vector<uint32_t>& Normals)
{
    const size_t N = Codes.size();
    Normals.assign(N, SBR_PackNormal(sbrv3{0, 1, 0}));
    if (!N) return;
    // Occupancy in tiles of kTile^3 bits; each voxel listed under its tile.
    std::unordered_map<uint64_t, std::array<uint64_t, kTileWords>> Bits;
    std::vector<std::pair<uint64_t, size_t>> ByTile(N);
    for (size_t I = 0; I < N; ++I)
    {
        const sbr_ivec3 V = SBR_MortonDecode(Codes[I]);
        const uint64_t Key = TileKey(V.X / kTile, V.Y / kTile, V.Z / kTile);
        auto It = Bits.find(Key);
        if (It == Bits.end()) It = Bits.emplace(Key, std::array<uint64_t, kTileWords>{}).first;
        const size_t Bit = (size_t(V.Z % kTile) * kTile + size_t(V.Y % kTile)) * kTile + size_t(V.X % kTile);
        It->second[Bit / 64] |= uint64_t(1) << (Bit % 64);
        ByTile[I] = {Key, I};
    }
    std::sort(ByTile.begin(), ByTile.end());
    std::vector<size_t> Starts;
    for (size_t I = 0; I < N; ++I)
        if (I == 0 || ByTile[I].first != ByTile[I - 1].first) Starts.push_back(I);
    Starts.push_back(N);
    const std::vector<Tap> Ball = Taps();
    struct Scratch
    {
        std::vector<uint8_t> L;  // the local occupancy
        std::vector<uint32_t> C; // its summed volume table, (kLocal + 1)^3
    };
    std::vector<Scratch> Local(ThreadCount(Threads));
    ParallelFor(Starts.size() - 1, uint32_t(Local.size()), [&](size_t G, uint32_t W) {
        std::vector<uint8_t>& L = Local[W].L;
        std::vector<uint32_t>& Sum = Local[W].C;
        L.assign(size_t(kLocal) * kLocal * kLocal, 0);
        const sbr_ivec3 First = SBR_MortonDecode(Codes[ByTile[Starts[G]].second]);
        const int64_t T[3] = {First.X / kTile, First.Y / kTile, First.Z / kTile};
        // The tile and the rims of its 26 neighbours, as bytes.
        for (int64_t DZ = -1; DZ <= 1; ++DZ)
            for (int64_t DY = -1; DY <= 1; ++DY)
                for (int64_t DX = -1; DX <= 1; ++DX)
                {
                    const int64_t C[3] = {T[0] + DX, T[1] + DY, T[2] + DZ};
                    if (C[0] < 0 || C[1] < 0 || C[2] < 0) continue;
                    auto It = Bits.find(TileKey(C[0], C[1], C[2]));
                    if (It == Bits.end()) continue;
                    const auto& B = It->second;
                    for (int Z = 0; Z < kTile; ++Z)
                    {
                        const int LZ = int(DZ) * kTile + Z + kRadius;
                        if (LZ < 0 || LZ >= kLocal) continue;
                        for (int Y = 0; Y < kTile; ++Y)
                        {
                            const int LY = int(DY) * kTile + Y + kRadius;
                            if (LY < 0 || LY >= kLocal) continue;
                            for (int X = 0; X < kTile; ++X)
                            {
                                const int LX = int(DX) * kTile + X + kRadius;
                                if (LX < 0 || LX >= kLocal) continue;
                                const size_t Bit = (size_t(Z) * kTile + size_t(Y)) * kTile + size_t(X);
                                L[(size_t(LZ) * kLocal + size_t(LY)) * kLocal + size_t(LX)] =
                                    uint8_t(B[Bit / 64] >> (Bit % 64) & 1u);
                            }
                        }
                    }
                }
        // Occupied cells per box of the local grid, so that a voxel whose whole neighbourhood is
        // occupied (the inside of a solid) is known without summing its ball.
        constexpr size_t S1 = kLocal + 1;
        Sum.assign(S1 * S1 * S1, 0);
        for (size_t Z = 0; Z < kLocal; ++Z)
            for (size_t Y = 0; Y < kLocal; ++Y)
                for (size_t X = 0; X < kLocal; ++X)
                {
                    auto C = [&](size_t A, size_t B, size_t D) -> uint32_t& { return Sum[(A * S1 + B) * S1 + D]; };
                    C(Z + 1, Y + 1, X + 1) = L[(Z * kLocal + Y) * kLocal + X] + C(Z, Y + 1, X + 1) + C(Z + 1, Y, X + 1) +
                                             C(Z + 1, Y + 1, X) - C(Z, Y, X + 1) - C(Z, Y + 1, X) - C(Z + 1, Y, X) +
                                             C(Z, Y, X);
                }
        auto BoxCount = [&](int X0, int Y0, int Z0, int X1, int Y1, int Z1) { // [X0, X1) ...
            auto C = [&](int A, int B, int D) { return int64_t(Sum[(size_t(A) * S1 + size_t(B)) * S1 + size_t(D)]); };
            return C(Z1, Y1, X1) - C(Z0, Y1, X1) - C(Z1, Y0, X1) - C(Z1, Y1, X0) + C(Z0, Y0, X1) + C(Z0, Y1, X0) +
                   C(Z1, Y0, X0) - C(Z0, Y0, X0);
        };
        constexpr int64_t kFull = int64_t(2 * kRadius + 1) * (2 * kRadius + 1) * (2 * kRadius + 1);
        for (size_t K = Starts[G]; K < Starts[G + 1]; ++K)
        {
            const size_t I = ByTile[K].second;
            const sbr_ivec3 V = SBR_MortonDecode(Codes[I]);
            const int LX = V.X % kTile, LY = V.Y % kTile, LZ = V.Z % kTile; // the ball spans [L, L + 2 kRadius]
            if (BoxCount(LX, LY, LZ, LX + 2 * kRadius + 1, LY + 2 * kRadius + 1, LZ + 2 * kRadius + 1) == kFull)
                continue; // inside: +Y
            const int At = ((LZ + kRadius) * kLocal + LY + kRadius) * kLocal + LX + kRadius;
            float G3[3] = {0, 0, 0};
            for (const Tap& P : Ball)
                if (L[size_t(At + P.Offset)])
                {
                    G3[0] += P.X;
                    G3[1] += P.Y;
                    G3[2] += P.Z;
                }
            // Away from the occupied side; a voxel with as much around it on every side (inside,
            // alone, or in a wall one voxel thick) keeps +Y.
            if (G3[0] * G3[0] + G3[1] * G3[1] + G3[2] * G3[2] > 1e-6f)
                Normals[I] = SBR_PackNormal(sbrv3{-G3[0], -G3[1], -G3[2]});
        }
    });
}

} // namespace io
} // namespace sbr
