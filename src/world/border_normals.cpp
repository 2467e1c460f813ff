// Normals exposed across tile borders. A remove in one tile's scene re-derives the normals of the
// voxels it exposes from that scene alone (edit/exposed_normals.cpp): on a tile's outer layer a
// voxel's 26 neighbours reach into the next tile, which the scene cannot see, and the voxels a
// remove exposes in the next tile belong to another scene's edit, which removed nothing there.
// BorderNormals repairs exactly those voxels. For every tile border a removal box comes within
// two voxels of, it reads a slab four voxels thick across the border (the two layers on each
// side) before and after the edit, from the tiles' full-resolution scenes; every voxel of the
// two border layers that is occupied after the edit and has a face neighbour the edit emptied
// gets the normal its 26 neighbours in the world give, by the scenes' rule (the sum of the
// offsets away from the occupied neighbours, normalised; where they cancel, the normal it had
// before the edit), painted into its tile. The result is the normals one scene holding the
// same region would have after the same edit.
#include "world/world.h"

#include "core/error.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>

namespace sbr {
namespace world {

namespace {

// A slab's voxels are at most this many (a larger one, a brush crossing a border over more than
// about a thousand voxels each way, keeps the normals its tiles' scenes derived).
constexpr uint64_t kMaxSlabVoxels = uint64_t(1) << 20;

} // namespace

BorderNormals::BorderNormals(const sbr_world& W) : W_(W)
{
    LayerLo_ = W.Desc.MinTileY * W.Side;
    LayerHi_ = (W.Desc.MinTileY + int64_t(W.Desc.TileLayers)) * W.Side - 1;
}

void BorderNormals::AddRemoval(const int64_t Lo[3], const int64_t Hi[3])
{
    const int64_t S = W_.Side;
    for (int K = 0; K < 3; ++K)
    {
        // Borders P (the first voxel of a tile) whose layers P - 1 and P meet [Lo - 1, Hi + 1]:
        // the voxels there may be exposed. Between tile layers only along y.
        int64_t P = FloorDiv(Lo[K] - 1, S) * S;
        if (P < Lo[K] - 1) P += S;
        for (; P <= Hi[K] + 2; P += S)
        {
            if (K == 1 && (P <= LayerLo_ || P > LayerHi_)) continue;
            Slab& B = Slabs_[std::make_pair(K, P)];
            int64_t A[3], Z[3];
            for (int J = 0; J < 3; ++J)
            {
                A[J] = J == K ? P - 2 : Lo[J] - 2;
                Z[J] = J == K ? P + 1 : Hi[J] + 2;
            }
            A[1] = std::max(A[1], LayerLo_);
            Z[1] = std::min(Z[1], LayerHi_);
            if (!B.Used)
            {
                B.K = K;
                B.P = P;
                for (int J = 0; J < 3; ++J)
                {
                    B.Lo[J] = A[J];
                    B.Hi[J] = Z[J];
                }
                B.Used = true;
            }
            else
                for (int J = 0; J < 3; ++J)
                {
                    B.Lo[J] = std::min(B.Lo[J], A[J]);
                    B.Hi[J] = std::max(B.Hi[J], Z[J]);
                }
        }
    }
}

uint64_t BorderNormals::Slab::Voxels() const
{
    uint64_t N = 1;
    for (int J = 0; J < 3; ++J)
    {
        if (Hi[J] < Lo[J]) return 0;
        const uint64_t E = uint64_t(Hi[J] - Lo[J] + 1);
        if (E > kMaxSlabVoxels || N * E > kMaxSlabVoxels) return kMaxSlabVoxels + 1;
        N *= E;
    }
    return N;
}

std::vector<TileCoord> BorderNormals::Tiles() const
{
    std::vector<TileCoord> Out;
    const int64_t S = W_.Side;
    for (const auto& KV : Slabs_)
    {
        const Slab& B = KV.second;
        const uint64_t N = B.Voxels();
        if (N == 0 || N > kMaxSlabVoxels) continue;
        for (int64_t Y = FloorDiv(B.Lo[1], S); Y <= FloorDiv(B.Hi[1], S); ++Y)
            for (int64_t Z = FloorDiv(B.Lo[2], S); Z <= FloorDiv(B.Hi[2], S); ++Z)
                for (int64_t X = FloorDiv(B.Lo[0], S); X <= FloorDiv(B.Hi[0], S); ++X) Out.push_back(TileCoord{X, Y, Z});
    }
    return Out;
}

// Reads the slab's occupancy and normals from the tiles' full-resolution scenes, tile by tile.
sbr_result BorderNormals::Read(Slab& B, std::vector<uint8_t>& Occ, std::vector<sbrv3>& Nrm) const
{
    const int64_t S = W_.Side;
    const int64_t E[3] = {B.Hi[0] - B.Lo[0] + 1, B.Hi[1] - B.Lo[1] + 1, B.Hi[2] - B.Lo[2] + 1};
    const size_t N = size_t(E[0] * E[1] * E[2]);
    Occ.assign(N, 0);
    Nrm.assign(N, sbrv3{0, 0, 0});
    std::vector<sbr_ivec3> Local;
    std::vector<size_t> Where;
    std::vector<uint8_t> O;
    std::vector<sbrv3> R;
    for (int64_t TY = FloorDiv(B.Lo[1], S); TY <= FloorDiv(B.Hi[1], S); ++TY)
        for (int64_t TZ = FloorDiv(B.Lo[2], S); TZ <= FloorDiv(B.Hi[2], S); ++TZ)
            for (int64_t TX = FloorDiv(B.Lo[0], S); TX <= FloorDiv(B.Hi[0], S); ++TX)
            {
                const TileCoord T{TX, TY, TZ};
                auto It = W_.Tiles.find(T);
                if (It == W_.Tiles.end() || !It->second->Scene || It->second->Level != 0)
                    return Fail(SBR_ERROR_INTERNAL, "world: tile (%lld, %lld, %lld) is not at full resolution for an edit",
                                (long long)TX, (long long)TY, (long long)TZ);
                const int64_t C[3] = {TX * S, TY * S, TZ * S};
                int64_t A[3], Z[3];
                for (int J = 0; J < 3; ++J)
                {
                    A[J] = std::max(B.Lo[J], C[J]);
                    Z[J] = std::min(B.Hi[J], C[J] + S - 1);
                }
                Local.clear();
                Where.clear();
                for (int64_t Vz = A[2]; Vz <= Z[2]; ++Vz)
                    for (int64_t Vy = A[1]; Vy <= Z[1]; ++Vy)
                        for (int64_t Vx = A[0]; Vx <= Z[0]; ++Vx)
                        {
                            Local.push_back(sbr_ivec3{int32_t(Vx - C[0]), int32_t(Vy - C[1]), int32_t(Vz - C[2])});
                            Where.push_back(size_t(((Vz - B.Lo[2]) * E[1] + (Vy - B.Lo[1])) * E[0] + (Vx - B.Lo[0])));
                        }
                O.resize(Local.size());
                R.resize(Local.size());
                sbr_voxel_query_arrays Q{};
                Q.Occupied = O.data();
                Q.Normals = R.data();
                if (sbr_result Res = SBR_QueryVoxels(It->second->Scene, Local.data(), Local.size(), &Q, nullptr, nullptr))
                    return Res;
                for (size_t I = 0; I < Local.size(); ++I)
                {
                    Occ[Where[I]] = O[I];
                    Nrm[Where[I]] = R[I];
                }
            }
    return SBR_OK;
}

sbr_result BorderNormals::Snapshot()
{
    if (!W_.HasNormal) return SBR_OK;
    for (auto& KV : Slabs_)
    {
        Slab& B = KV.second;
        const uint64_t N = B.Voxels();
        if (N == 0 || N > kMaxSlabVoxels) continue;
        if (sbr_result R = Read(B, B.Occ, B.Nrm)) return R;
    }
    return SBR_OK;
}

sbr_result BorderNormals::Apply()
{
    if (!W_.HasNormal) return SBR_OK;
    // The repaired normals, by tile (a voxel on two borders is found by both slabs, alike).
    std::map<TileCoord, std::map<std::tuple<int32_t, int32_t, int32_t>, sbrv3>, CoordLess> Paint;
    std::vector<uint8_t> Occ;
    std::vector<sbrv3> Nrm;
    for (auto& KV : Slabs_)
    {
        Slab& B = KV.second;
        if (B.Occ.empty()) continue;
        if (sbr_result R = Read(B, Occ, Nrm)) return R;
        const int64_t E[3] = {B.Hi[0] - B.Lo[0] + 1, B.Hi[1] - B.Lo[1] + 1, B.Hi[2] - B.Lo[2] + 1};
        auto Index = [&](int64_t X, int64_t Y, int64_t Z) -> int64_t {
            if (X < B.Lo[0] || Y < B.Lo[1] || Z < B.Lo[2] || X > B.Hi[0] || Y > B.Hi[1] || Z > B.Hi[2]) return -1;
            return ((Z - B.Lo[2]) * E[1] + (Y - B.Lo[1])) * E[0] + (X - B.Lo[0]);
        };
        auto After = [&](int64_t X, int64_t Y, int64_t Z) {
            const int64_t I = Index(X, Y, Z);
            return I >= 0 && Occ[size_t(I)];
        };
        auto Emptied = [&](int64_t X, int64_t Y, int64_t Z) {
            const int64_t I = Index(X, Y, Z);
            return I >= 0 && B.Occ[size_t(I)] && !Occ[size_t(I)];
        };
        // The two border layers (P - 1 and P along K), every voxel of the slab's extent there.
        int64_t A[3] = {B.Lo[0], B.Lo[1], B.Lo[2]}, Z[3] = {B.Hi[0], B.Hi[1], B.Hi[2]};
        A[B.K] = std::max(A[B.K], B.P - 1);
        Z[B.K] = std::min(Z[B.K], B.P);
        for (int64_t Vz = A[2]; Vz <= Z[2]; ++Vz)
            for (int64_t Vy = A[1]; Vy <= Z[1]; ++Vy)
                for (int64_t Vx = A[0]; Vx <= Z[0]; ++Vx)
                {
                    if (!After(Vx, Vy, Vz)) continue;
                    if (!Emptied(Vx - 1, Vy, Vz) && !Emptied(Vx + 1, Vy, Vz) && !Emptied(Vx, Vy - 1, Vz) &&
                        !Emptied(Vx, Vy + 1, Vz) && !Emptied(Vx, Vy, Vz - 1) && !Emptied(Vx, Vy, Vz + 1))
                        continue;
                    int32_t Sx = 0, Sy = 0, Sz = 0;
                    for (int32_t Dz = -1; Dz <= 1; ++Dz)
                        for (int32_t Dy = -1; Dy <= 1; ++Dy)
                            for (int32_t Dx = -1; Dx <= 1; ++Dx)
                                if ((Dx | Dy | Dz) && After(Vx + Dx, Vy + Dy, Vz + Dz))
                                {
                                    Sx -= Dx;
                                    Sy -= Dy;
                                    Sz -= Dz;
                                }
                    sbrv3 N;
                    if (Sx | Sy | Sz)
                    {
                        const double L = std::sqrt(double(Sx * Sx + Sy * Sy + Sz * Sz));
                        N = sbrv3{float(Sx / L), float(Sy / L), float(Sz / L)};
                    }
                    else N = B.Nrm[size_t(Index(Vx, Vy, Vz))]; // they cancel: the normal it had
                    const TileCoord T{FloorDiv(Vx, W_.Side), FloorDiv(Vy, W_.Side), FloorDiv(Vz, W_.Side)};
                    Paint[T][std::make_tuple(int32_t(Vx - T.X * W_.Side), int32_t(Vy - T.Y * W_.Side),
                                             int32_t(Vz - T.Z * W_.Side))] = N;
                }
    }
    for (auto& KV : Paint)
    {
        std::vector<sbr_ivec3> V;
        std::vector<sbrv3> N;
        for (auto& E : KV.second)
        {
            V.push_back(sbr_ivec3{std::get<0>(E.first), std::get<1>(E.first), std::get<2>(E.first)});
            N.push_back(E.second);
        }
        sbr_voxel_values Val{};
        Val.Normals = N.data();
        auto It = W_.Tiles.find(KV.first);
        if (It == W_.Tiles.end() || !It->second->Scene)
            return Fail(SBR_ERROR_INTERNAL, "world: an edited tile is not resident");
        if (sbr_result R = SBR_PaintVoxels(It->second->Scene, V.data(), V.size(), &Val, nullptr, nullptr)) return R;
    }
    return SBR_OK;
}

} // namespace world
} // namespace sbr
