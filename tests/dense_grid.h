// The dense reference grid of the edit tests and of fuzz_edits: occupancy and attributes per
// voxel, updated from the definitions in sabre.h (not from the library's code). No test framework
// here, so that the fuzz targets can use it too.
#pragma once

#include "sabre/sabre.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace edit_test {

struct Grid
{
    int N;
    bool Colour, Normal;
    std::vector<uint8_t> Occ;
    std::vector<uint32_t> C, Nrm;
    Grid(int n, bool c, bool nm)
        : N(n), Colour(c), Normal(nm), Occ(size_t(n) * n * n), C(c ? Occ.size() : 0), Nrm(nm ? Occ.size() : 0) {}
    void Reset()
    {
        std::fill(Occ.begin(), Occ.end(), 0);
        std::fill(C.begin(), C.end(), 0);
        std::fill(Nrm.begin(), Nrm.end(), 0);
    }
    size_t At(int X, int Y, int Z) const { return (size_t(Z) * N + Y) * N + X; }
    bool In(int X, int Y, int Z) const { return X >= 0 && Y >= 0 && Z >= 0 && X < N && Y < N && Z < N; }
    bool Get(int X, int Y, int Z) const { return In(X, Y, Z) && Occ[At(X, Y, Z)]; }
    uint64_t Count() const
    {
        uint64_t K = 0;
        for (uint8_t O : Occ) K += O;
        return K;
    }
    // sabre.h: away from the occupied ones of the 26 neighbours; false when they cancel.
    bool Derive(int X, int Y, int Z, uint32_t& Out) const
    {
        int Sx = 0, Sy = 0, Sz = 0;
        for (int Dz = -1; Dz <= 1; ++Dz)
            for (int Dy = -1; Dy <= 1; ++Dy)
                for (int Dx = -1; Dx <= 1; ++Dx)
                    if ((Dx || Dy || Dz) && Get(X + Dx, Y + Dy, Z + Dz)) { Sx -= Dx; Sy -= Dy; Sz -= Dz; }
        if (!Sx && !Sy && !Sz) return false;
        double L = std::sqrt(double(Sx * Sx + Sy * Sy + Sz * Sz));
        Out = SBR_PackNormal(sbrv3{float(Sx / L), float(Sy / L), float(Sz / L)});
        return true;
    }
    void Set(int X, int Y, int Z, uint32_t Col, uint32_t Nm)
    {
        size_t I = At(X, Y, Z);
        Occ[I] = 1;
        if (Colour) C[I] = Col;
        if (Normal) Nrm[I] = Nm;
    }
    void Clear(int X, int Y, int Z)
    {
        size_t I = At(X, Y, Z);
        Occ[I] = 0;
        if (Colour) C[I] = 0;
        if (Normal) Nrm[I] = 0;
    }
    void Insert(int X, int Y, int Z, uint32_t Col, sbrv3 Nm)
    {
        uint32_t P = 0;
        if (Nm.X != 0 || Nm.Y != 0 || Nm.Z != 0) P = SBR_PackNormal(Nm);
        else if (!Derive(X, Y, Z, P)) P = SBR_PackNormal(sbrv3{0, 1, 0});
        Set(X, Y, Z, Col ? Col : 0xFFFFFFFFu, P);
    }
    void Delete(int X, int Y, int Z)
    {
        if (!Get(X, Y, Z)) return;
        Clear(X, Y, Z);
        if (!Normal) return;
        static const int D[6][3] = {{-1, 0, 0}, {1, 0, 0}, {0, -1, 0}, {0, 1, 0}, {0, 0, -1}, {0, 0, 1}};
        for (const auto& d : D)
        {
            int Qx = X + d[0], Qy = Y + d[1], Qz = Z + d[2];
            uint32_t P;
            if (Get(Qx, Qy, Qz) && Derive(Qx, Qy, Qz, P)) Nrm[At(Qx, Qy, Qz)] = P;
        }
    }
    // Brush with an explicit normal (or a scene without normals): one value for every voxel.
    uint64_t Brush(const sbr_brush& B)
    {
        uint64_t Changed = 0;
        double Ext = B.Shape == SBR_BRUSH_SPHERE ? B.Radius : std::max(B.HalfExtent.X, std::max(B.HalfExtent.Y, B.HalfExtent.Z));
        int Lo[3], Hi[3];
        const double Cc[3] = {B.Centre.X, B.Centre.Y, B.Centre.Z};
        for (int A = 0; A < 3; ++A)
        {
            Lo[A] = std::max(0, int(std::floor(Cc[A] - Ext)) - 1);
            Hi[A] = std::min(N - 1, int(std::ceil(Cc[A] + Ext)) + 1);
        }
        uint32_t Col = B.Colour ? B.Colour : 0xFFFFFFFFu;
        uint32_t Nm = SBR_PackNormal(B.Normal);
        std::vector<int> Gone; // removed voxels (x, y, z)
        for (int Z = Lo[2]; Z <= Hi[2]; ++Z)
            for (int Y = Lo[1]; Y <= Hi[1]; ++Y)
                for (int X = Lo[0]; X <= Hi[0]; ++X)
                {
                    double Dx = X + 0.5 - B.Centre.X, Dy = Y + 0.5 - B.Centre.Y, Dz = Z + 0.5 - B.Centre.Z;
                    bool Inside = B.Shape == SBR_BRUSH_SPHERE
                                      ? Dx * Dx + Dy * Dy + Dz * Dz <= B.Radius * B.Radius
                                      : std::fabs(Dx) <= B.HalfExtent.X && std::fabs(Dy) <= B.HalfExtent.Y && std::fabs(Dz) <= B.HalfExtent.Z;
                    if (!Inside) continue;
                    size_t I = At(X, Y, Z);
                    if (B.Op == SBR_BRUSH_ADD)
                    {
                        if (!Occ[I]) ++Changed;
                        Set(X, Y, Z, Col, Nm);
                    }
                    else if (B.Op == SBR_BRUSH_REMOVE)
                    {
                        if (Occ[I])
                        {
                            ++Changed;
                            Gone.insert(Gone.end(), {X, Y, Z});
                        }
                        Clear(X, Y, Z);
                    }
                    else if (Occ[I] && Colour && C[I] != Col)
                    {
                        ++Changed;
                        C[I] = Col;
                    }
                }
        // sabre.h: the occupied face neighbours of removed voxels get derived normals, as after a
        // single delete (from the occupancy after the whole brush).
        static const int D[6][3] = {{-1, 0, 0}, {1, 0, 0}, {0, -1, 0}, {0, 1, 0}, {0, 0, -1}, {0, 0, 1}};
        if (Normal)
            for (size_t K = 0; K < Gone.size(); K += 3)
                for (const auto& d : D)
                {
                    int Qx = Gone[K] + d[0], Qy = Gone[K + 1] + d[1], Qz = Gone[K + 2] + d[2];
                    uint32_t P;
                    if (Get(Qx, Qy, Qz) && Derive(Qx, Qy, Qz, P)) Nrm[At(Qx, Qy, Qz)] = P;
                }
        return Changed;
    }
};

} // namespace edit_test
