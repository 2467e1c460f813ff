// Independent references for the world tests: the streamed-world terrain evaluated from its
// definition in sabre.h (not from the library's code), an octree walk that lists every occupied
// octant with its record down to a depth (to compare a coarse level with its full tile), and
// small world descriptions.
#pragma once

#include "sabre/sabre.h"
#include "core/scene.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <tuple>
#include <vector>

namespace world_test {

constexpr double kTau = 6.283185307179586476925286766559;

inline int64_t Mod(int64_t V) { return ((V % 65536) + 65536) % 65536; }

// h(x, z) as sabre.h defines it, evaluated left to right in double.
inline int64_t Height(int64_t X, int64_t Z)
{
    const double P = double(Mod(X)), Q = double(Mod(Z));
    return int64_t(std::floor(96.0 + 40.0 * std::sin(kTau * P / 4096.0) * std::cos(kTau * Q / 2048.0) +
                              16.0 * std::sin(kTau * (P + Q) / 512.0) +
                              6.0 * std::sin(kTau * P / 64.0) * std::sin(kTau * Q / 128.0)));
}

inline uint32_t BandColour(int64_t Y)
{
    if (Y < 70) return SBR_PackColour(sbrv3{0.76f, 0.70f, 0.50f});
    if (Y < 120) return SBR_PackColour(sbrv3{0.30f, 0.55f, 0.25f});
    return SBR_PackColour(sbrv3{0.50f, 0.48f, 0.45f});
}

// Exposed: some face neighbour is empty (the floor y = 0 has no neighbour below).
inline bool Exposed(int64_t X, int64_t Y, int64_t Z)
{
    auto Occ = [](int64_t A, int64_t B, int64_t C) { return B >= 0 && B < Height(A, C); };
    return !Occ(X, Y + 1, Z) || !Occ(X - 1, Y, Z) || !Occ(X + 1, Y, Z) || !Occ(X, Y, Z - 1) || !Occ(X, Y, Z + 1);
}

inline sbrv3 Gradient(int64_t X, int64_t Z)
{
    const double P = double(Mod(X)), Q = double(Mod(Z));
    const double A = kTau * P / 4096.0, B = kTau * Q / 2048.0, E = kTau * (P + Q) / 512.0, C = kTau * P / 64.0,
                 D = kTau * Q / 128.0;
    const double Dx = 40 * kTau / 4096 * std::cos(A) * std::cos(B) + 16 * kTau / 512 * std::cos(E) +
                      6 * kTau / 64 * std::cos(C) * std::sin(D);
    const double Dz = -40 * kTau / 2048 * std::sin(A) * std::sin(B) + 16 * kTau / 512 * std::cos(E) +
                      6 * kTau / 128 * std::sin(C) * std::cos(D);
    const double L = std::sqrt(Dx * Dx + 1 + Dz * Dz);
    return sbrv3{float(-Dx / L), float(1 / L), float(-Dz / L)};
}

// Every occupied octant of Scene down to depth MaxDepth (root children have depth 1), keyed by
// (depth, x, y, z of the cell in units of its size), with (is a leaf here, colour, normal words).
using Octants = std::map<std::tuple<uint32_t, int64_t, int64_t, int64_t>, std::tuple<bool, uint32_t, uint32_t>>;

inline void Walk(const sbr_svo& S, sbr::NodeRef R, uint32_t Depth, int64_t X, int64_t Y, int64_t Z, uint32_t MaxDepth,
                 Octants& Out)
{
    const uint32_t Word = S.Node(R);
    const uint32_t Occ = sbr::OccupiedMask(Word), Leaf = sbr::LeafMask(Word);
    for (uint32_t Oct = 0; Oct < 8; ++Oct)
    {
        if (!(Occ >> Oct & 1u)) continue;
        const int64_t CX = 2 * X + (Oct & 1), CY = 2 * Y + (Oct >> 1 & 1), CZ = 2 * Z + (Oct >> 2 & 1);
        uint32_t C = 0, N = 0;
        if (S.AttrStride)
        {
            const uint8_t* A = S.Attr(R, Oct);
            if (S.HasColour) std::memcpy(&C, A + S.ColourOffset, 4);
            if (S.HasNormal) std::memcpy(&N, A + S.NormalOffset, 4);
        }
        const bool IsLeaf = (Leaf >> Oct & 1u) || Depth + 1 == MaxDepth;
        Out[{Depth + 1, CX, CY, CZ}] = {IsLeaf, C, N};
        if (!(Leaf >> Oct & 1u) && Depth + 1 < MaxDepth) Walk(S, S.Child(R, Oct), Depth + 1, CX, CY, CZ, MaxDepth, Out);
    }
}

inline Octants OctantsOf(const sbr_svo& S, uint32_t MaxDepth)
{
    Octants O;
    if (sbr::OccupiedMask(S.Node(S.Root))) Walk(S, S.Root, 0, 0, 0, 0, MaxDepth, O);
    return O;
}

// A camera at Eye looking along Dir (need not be normalised), W x H, 60 degrees.
inline sbr_world_camera Camera(sbr_lvec3 Eye, sbr_dvec3 Offset, sbr_dvec3 Dir, uint32_t W, uint32_t H)
{
    sbr_world_camera C{};
    C.Eye.Voxel = Eye;
    C.Eye.Offset = Offset;
    C.View.Width = W;
    C.View.Height = H;
    C.View.FovY = 3.14159265358979323846 / 3;
    SBR_LookAt(&C.View, sbr_dvec3{0, 0, 0}, Dir, sbr_dvec3{0, 1, 0});
    return C;
}

// Small worlds of 64-voxel tiles over three layers (y in [0, 192)).
constexpr uint32_t kT = 6;             // tiles of 64 voxels
constexpr int64_t kSide = int64_t(1) << kT;

inline sbr_world_desc SmallDesc(const sbr_world_camera& Cam)
{
    sbr_world_desc D{};
    D.TileLog2 = kT;
    D.TileLayers = 3; // y in [0, 192): the terrain's heights lie in [34, 159)
    D.Generator = SBR_W8TerrainGenerator();
    D.Workers = 2;
    D.BudgetBytes = uint64_t(256) << 20;
    D.ViewDistance = 160;
    D.Lod.FullDetailDistance = 48;
    D.Camera = Cam;
    return D;
}

inline sbr_world_camera CamAt(int64_t X, int64_t Y, int64_t Z)
{
    return Camera(sbr_lvec3{X, Y, Z}, sbr_dvec3{0.25, 0.5, 0.75}, sbr_dvec3{1, -0.35, 0.2}, 96, 64);
}

inline std::vector<sbr_world_tile> Tiles(const sbr_world* W)
{
    size_t N = 0;
    SBR_GetWorldTiles(W, nullptr, 0, &N);
    std::vector<sbr_world_tile> T(N);
    SBR_GetWorldTiles(W, T.data(), T.size(), &N);
    T.resize(N);
    return T;
}

// The dense reference of the edit tests: the terrain plus the edits, over a cube of voxels.
struct EditReference
{
    int64_t X0, Y0, Z0, N;
    std::vector<uint8_t> Occ;
    std::vector<uint32_t> Col;
    EditReference(int64_t X, int64_t Y, int64_t Z, int64_t Size) : X0(X), Y0(Y), Z0(Z), N(Size)
    {
        Occ.resize(size_t(N * N * N));
        Col.resize(Occ.size());
        for (int64_t K = 0; K < N; ++K)
            for (int64_t I = 0; I < N; ++I)
            {
                const int64_t H = Height(X0 + I, Z0 + K);
                for (int64_t J = 0; J < N; ++J)
                {
                    const int64_t Y = Y0 + J;
                    const size_t A = At(I, J, K);
                    Occ[A] = Y >= 0 && Y < H;
                    Col[A] = Occ[A] ? BandColour(Y) : 0;
                }
            }
    }
    size_t At(int64_t I, int64_t J, int64_t K) const { return size_t((K * N + J) * N + I); }
    void Sphere(double CX, double CY, double CZ, double R, bool Add, uint32_t Colour)
    {
        for (int64_t K = 0; K < N; ++K)
            for (int64_t J = 0; J < N; ++J)
                for (int64_t I = 0; I < N; ++I)
                {
                    const double DX = double(X0 + I) + 0.5 - CX, DY = double(Y0 + J) + 0.5 - CY, DZ = double(Z0 + K) + 0.5 - CZ;
                    if (DX * DX + DY * DY + DZ * DZ > R * R) continue;
                    Occ[At(I, J, K)] = Add;
                    Col[At(I, J, K)] = Add ? Colour : 0;
                }
    }
    void Set(int64_t X, int64_t Y, int64_t Z, bool Add, uint32_t Colour)
    {
        Occ[At(X - X0, Y - Y0, Z - Z0)] = Add;
        Col[At(X - X0, Y - Y0, Z - Z0)] = Add ? Colour : 0;
    }
    // Voxels of the box where the world disagrees (all ones when the query fails).
    uint64_t Mismatches(sbr_world* W) const
    {
        std::vector<sbr_lvec3> V;
        for (int64_t K = 0; K < N; ++K)
            for (int64_t J = 0; J < N; ++J)
                for (int64_t I = 0; I < N; ++I) V.push_back(sbr_lvec3{X0 + I, Y0 + J, Z0 + K});
        std::vector<uint8_t> O(V.size());
        std::vector<uint32_t> C(V.size());
        sbr_voxel_query_arrays Q{};
        Q.Occupied = O.data();
        Q.Colours = C.data();
        if (SBR_WorldQueryVoxels(W, V.data(), V.size(), &Q, nullptr, nullptr) != SBR_OK) return ~uint64_t(0);
        uint64_t Bad = 0;
        for (size_t I = 0; I < V.size(); ++I)
            if (O[I] != Occ[I] || (Occ[I] && C[I] != Col[I])) ++Bad;
        return Bad;
    }
};


} // namespace world_test
