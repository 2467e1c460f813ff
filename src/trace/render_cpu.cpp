// CPU image rendering: one primary ray per pixel through trace/traverse.h, 8x8-pixel tiles handed
// out to the library's workers (core/parallel.h), shaded by trace/shading.h's rules (colour x
// (hemisphere ambient + key light), optional shadow rays, sRGB output), as the GPU kernel shades,
// or by the user's callback (SBR_SHADING_USER), called from the workers.
//
// Beam start (Laine & Karras 2010, section 5.2, made exact): before tracing a tile, a best-first
// search of the octree with the tile's pyramid (the eye and the four corner pixels' rays; every
// pixel ray of the tile lies inside it) finds a lower bound on the distance of any occupied cell
// a tile ray can stop at. Each ray then starts just below that bound (sbr_tr_ray::TStart), which
// skips the steps through the empty space in front of the surface and gives every ray the same
// hit, bit for bit, as tracing it from the eye (traverse.h); a tile the pyramid finds nothing in
// is all misses.
//
// Shared descent: the rays of each quadrant of a tile start their descent to the start cell from
// the deepest node whose cell holds all their start points (sbr_tr_cast_from), with the stack
// above it prefilled, instead of pushing down from the root one by one; the traversal checks
// each ray against that node's cell with its own plane t and descends from the root where it
// falls outside, so every ray still takes exactly the path of SBR_CastRay. The rays' square
// roots and divisions are done two at a time (SSE2; correctly rounded, the same bits).
#include "core/bits.h"
#include "core/error.h"
#include "core/parallel.h"
#include "trace/render_cpu.h"
#include "trace/shading.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

namespace {

constexpr double kPi = 3.14159265358979323846;

bool Finite(const sbr_dvec3& V) { return std::isfinite(V.X) && std::isfinite(V.Y) && std::isfinite(V.Z); }
double Dot(const sbr_dvec3& A, const sbr_dvec3& B) { return A.X * B.X + A.Y * B.Y + A.Z * B.Z; }
sbr_dvec3 Cross(const sbr_dvec3& A, const sbr_dvec3& B)
{
    return sbr_dvec3{A.Y * B.Z - A.Z * B.Y, A.Z * B.X - A.X * B.Z, A.X * B.Y - A.Y * B.X};
}
uint8_t ToByte(float V) { return uint8_t(sbr_shade_byte(V)); }

// One tile's statistics (summed in tile order, so that they do not depend on the thread count).
struct TileStats
{
    uint64_t Hits = 0, Rays = 0;
    double DepthSum = 0;
    double Min = std::numeric_limits<double>::infinity();
    double Max = -std::numeric_limits<double>::infinity();
};

// A side plane of a tile's pyramid, through the eye: inside is N . (p - eye) >= 0.
struct BeamPlane
{
    double NX, NY, NZ, Abs, Slack; // Abs = |NX| + |NY| + |NZ|
};

// Squared distance from E to the box [Lo, Lo + Size)^3, and to its farthest corner.
inline double BoxNear2(const double E[3], const int32_t Lo[3], int32_t Size)
{
    double D2 = 0;
    for (int K = 0; K < 3; ++K)
    {
        const double A = double(Lo[K]) - E[K], B = double(Lo[K]) + double(Size) - E[K];
        const double N = A > 0 ? A : (B < 0 ? -B : 0.0);
        D2 += N * N;
    }
    return D2;
}
inline double BoxFar2(const double E[3], const int32_t Lo[3], int32_t Size)
{
    double D2 = 0;
    for (int K = 0; K < 3; ++K)
    {
        const double F = std::max(std::fabs(double(Lo[K]) - E[K]), std::fabs(double(Lo[K]) + double(Size) - E[K]));
        D2 += F * F;
    }
    return D2;
}

struct BeamNode
{
    double Dist2;
    uint32_t Blk, Slot;
    int32_t Lo[3];
    int32_t Scale; // the node's cell side is 2^Scale
    bool operator<(const BeamNode& O) const { return Dist2 > O.Dist2; } // min-heap by distance
};

struct Renderer
{
    const sbr_svo* Scene;
    sbr_tr_buf Buf;
    sbr_tr_scene Sc;
    sbr_dvec3 Eye, F, R, U;
    double TanHalf;
    uint32_t W, H;
    double Lod;
    sbr_shading Shading;
    bool Shadows;
    float Light[3];
    uint32_t Miss; // packed (sbr::ShadingSetup)
    sbr::ShadeSource Src;
    uint8_t* RGBA;
    float* Depth;
    sbr_tr_hit* HitsOut; // optional, per pixel
    TileStats* Tiles;
    uint32_t TilesX, TilesY;
    bool Beam;
    double EyeV[3]; // the eye in voxel units, as PrepareRay computes the ray origin
    static constexpr uint32_t kTile = 8;

    // Camera ray of pixel (Px, Py) exactly as SBR_LookAt documents (not yet normalised).
    sbr_dvec3 PixelDir(uint32_t Px, uint32_t Py) const
    {
        double Sx = (2.0 * (Px + 0.5) / W - 1.0) * TanHalf * W / H;
        double Sy = (1.0 - 2.0 * (Py + 0.5) / H) * TanHalf;
        return sbr_dvec3{F.X + Sx * R.X + Sy * U.X, F.Y + Sx * R.Y + Sy * U.Y, F.Z + Sx * R.Z + Sy * U.Z};
    }

    // True when the light is blocked from the entry point of hit H of ray Ray.
    bool InShadow(const sbr_tr_ray& Ray, const sbr_tr_hit& Hit) const
    {
        // Start exactly on the voxel planes crossed at the entry point, so that the shadow ray
        // cannot see the cell it leaves.
        const sbr::HitEntry E = sbr::EntryOf(*Scene, Ray, Hit);
        const double PX = sbr_tr_entry_coord(Ray.OX, Ray.DX, Hit.T, (E.Crossed & 1u) != 0, (Ray.Mirror & 1u) != 0, E.Voxel.X);
        const double PY = sbr_tr_entry_coord(Ray.OY, Ray.DY, Hit.T, (E.Crossed & 2u) != 0, (Ray.Mirror & 2u) != 0, E.Voxel.Y);
        const double PZ = sbr_tr_entry_coord(Ray.OZ, Ray.DZ, Hit.T, (E.Crossed & 4u) != 0, (Ray.Mirror & 4u) != 0, E.Voxel.Z);
        sbr_tr_ray S = sbr_tr_setup(Sc.MaxDepth, PX, PY, PZ, Light[0], Light[1], Light[2], SBR_TR_BIG, 0.0);
        sbr_tr_hit SH;
        sbr_tr_cast(Buf, Sc, S, SH);
        return SH.Hit;
    }

    // The ray of pixel (Px, Py): sbr::PrepareRay(*Scene, Eye, Dir, 0.0, Lod) with the eye's voxel
    // coordinates hoisted, starting at TStart.
    sbr_tr_ray PixelRay(uint32_t Px, uint32_t Py, double TStart) const
    {
        sbr_dvec3 Dir = F;
        sbr::UnitDir(PixelDir(Px, Py), Dir);
        sbr_tr_ray Ray = sbr_tr_setup(Sc.MaxDepth, EyeV[0], EyeV[1], EyeV[2], Dir.X, Dir.Y, Dir.Z, SBR_TR_BIG, Lod);
        Ray.TStart = TStart;
        return Ray;
    }

    // The rays of pixels (Px, Py) and (Px + 1, Py), as PixelRay gives them: the square roots and
    // divisions two at a time (correctly rounded in both lanes, so the same bits).
    void PixelRay2(uint32_t Px, uint32_t Py, double TStart, sbr_tr_ray& R0, sbr_tr_ray& R1) const
    {
        const sbr_dvec3 A = PixelDir(Px, Py), B = PixelDir(Px + 1, Py);
        // sbr::UnitDir's length, term for term.
        const double A2 = A.X * A.X + A.Y * A.Y + A.Z * A.Z, B2 = B.X * B.X + B.Y * B.Y + B.Z * B.Z;
        const sbr::Double2 L = sbr::D2Sqrt(sbr::D2Set(A2, B2));
        double Ls[2];
        sbr::D2Store(Ls, L);
        if (Ls[0] > 1e-150 && Ls[0] < 1e150 && Ls[1] > 1e-150 && Ls[1] < 1e150)
        {
            const sbr::Double2 UX = sbr::D2Set(A.X, B.X) / L, UY = sbr::D2Set(A.Y, B.Y) / L, UZ = sbr::D2Set(A.Z, B.Z) / L;
            const sbr::Double2 One = sbr::D2Splat(1.0);
            double U[3][2], I[3][2];
            sbr::D2Store(U[0], UX);
            sbr::D2Store(U[1], UY);
            sbr::D2Store(U[2], UZ);
            sbr::D2Store(I[0], One / UX);
            sbr::D2Store(I[1], One / UY);
            sbr::D2Store(I[2], One / UZ);
            R0 = sbr_tr_setup_inv(Sc.MaxDepth, EyeV[0], EyeV[1], EyeV[2], U[0][0], U[1][0], U[2][0], I[0][0], I[1][0], I[2][0],
                                  SBR_TR_BIG, Lod);
            R1 = sbr_tr_setup_inv(Sc.MaxDepth, EyeV[0], EyeV[1], EyeV[2], U[0][1], U[1][1], U[2][1], I[0][1], I[1][1], I[2][1],
                                  SBR_TR_BIG, Lod);
            R0.TStart = TStart;
            R1.TStart = TStart;
            return;
        }
        R0 = PixelRay(Px, Py, TStart);
        R1 = PixelRay(Px + 1, Py, TStart);
    }

    // Shared descent: the deepest node whose cell holds the start points (at t = TStart) of all
    // Count rays, by their bounding box, with a margin, on the path of nodes a start descent
    // pushes (occupied non-leaf children). The traversal checks each ray against the node's cell
    // with its own plane t, so the box needs no exactness: a ray outside it descends from the root.
    // Rays: the tile's rays in row order, Stride a row; the group is columns [I0, I1] of rows
    // [J0, J1].
    void SharedStart(const sbr_tr_ray* Rays, uint32_t Stride, uint32_t I0, uint32_t I1, uint32_t J0, uint32_t J1,
                     double TStart, sbr_tr_start& St) const
    {
        const double Inf = std::numeric_limits<double>::infinity();
        double Lo[3] = {Inf, Inf, Inf}, Hi[3] = {-Inf, -Inf, -Inf};
        for (uint32_t J = J0; J <= J1; ++J)
        for (uint32_t I = I0; I <= I1; ++I)
        {
            const sbr_tr_ray& R = Rays[J * Stride + I];
            const double P[3] = {R.OX + TStart * R.DX, R.OY + TStart * R.DY, R.OZ + TStart * R.DZ};
            for (int K = 0; K < 3; ++K)
            {
                Lo[K] = std::min(Lo[K], P[K]);
                Hi[K] = std::max(Hi[K], P[K]);
            }
        }
        const double Eps = 1e-6 * (1.0 + TStart);
        int32_t L[3] = {0, 0, 0};
        int32_t S = Sc.MaxDepth - 1;
        uint32_t P = sbr_tr_fetch_node(Buf, Sc.RootBlk, Sc.RootSlot);
        uint32_t Blk = Sc.RootBlk, Slot = Sc.RootSlot;
        St.StackNode[S] = P; St.StackBlk[S] = Blk; St.StackSlot[S] = Slot;
        while (S > 0)
        {
            const int32_t Half = int32_t(1) << S;
            uint32_t Oct = 0;
            bool Split = false;
            for (int K = 0; K < 3 && !Split; ++K)
            {
                const double M = double(L[K] + Half);
                if (Lo[K] >= M + Eps) Oct |= 1u << K;
                else if (!(Hi[K] < M - Eps)) Split = true;
            }
            if (Split || !(P >> SBR_NODE_OCCUPIED_SHIFT >> Oct & 1u) || (P >> Oct & 1u)) break;
            P = sbr_tr_child(Buf, P, Oct, Blk, Slot);
            for (int K = 0; K < 3; ++K) L[K] += (Oct >> K & 1u) ? Half : 0;
            S -= 1;
            St.StackNode[S] = P; St.StackBlk[S] = Blk; St.StackSlot[S] = Slot;
        }
        St.Scale = S;
        St.LX = L[0]; St.LY = L[1]; St.LZ = L[2];
    }

    // The packed colour of hit Hit of ray Ray (sbr::ShadeHit), with its optional shadow ray,
    // which St counts.
    uint32_t ShadeHit(const sbr_tr_ray& Ray, const sbr_tr_hit& Hit, TileStats& St) const
    {
        return sbr::ShadeHit(*Scene, Src, Ray, Hit, Shading, Light, Shadows, [&]() {
            ++St.Rays;
            return InShadow(Ray, Hit);
        });
    }

    // One pixel; Ray.TStart < 0: the tile's beam found nothing, the ray misses.
    void RenderPixel(uint32_t Px, uint32_t Py, const sbr_tr_ray& Ray, sbr_tr_start& Start, TileStats& St)
    {
        uint8_t* Out = RGBA + size_t(Py) * W * 4;
        float* DOut = Depth + size_t(Py) * W;
        sbr_tr_hit Hit{};
        if (Ray.TStart >= 0) sbr_tr_cast_from(Buf, Sc, Ray, Start, Hit);
        ++St.Rays;
        if (HitsOut) HitsOut[size_t(Py) * W + Px] = Hit;
        uint32_t Colour = Miss;
        if (!Hit.Hit) DOut[Px] = std::numeric_limits<float>::infinity();
        else
        {
            double Dist = Hit.T * Scene->VoxelSize;
            DOut[Px] = float(Dist);
            ++St.Hits;
            St.DepthSum += Dist;
            St.Min = std::min(St.Min, Dist);
            St.Max = std::max(St.Max, Dist);
            if (Shading != SBR_SHADING_DEPTH) Colour = ShadeHit(Ray, Hit, St);
        }
        for (int K = 0; K < 4; ++K) Out[4 * Px + K] = uint8_t(Colour >> (8 * K));
    }

    // The beam's lower bound on the distance (voxel units) of any occupied cell a ray of the tile
    // [X0, X1] x [Y0, Y1] (pixel centres, inclusive) can stop at: a best-first search over the
    // occupied cells that touch the pyramid, treating a cell as a leaf wherever some ray might
    // stop in it (a leaf, or, with LOD, a cell smaller than Lod x its farthest distance). +inf:
    // no ray of the tile can hit anything.
    double BeamBound(uint32_t X0, uint32_t Y0, uint32_t X1, uint32_t Y1, std::vector<BeamNode>& Heap) const
    {
        const sbr_dvec3 C[4] = {PixelDir(X0, Y0), PixelDir(X1, Y0), PixelDir(X1, Y1), PixelDir(X0, Y1)};
        const sbr_dvec3 Mid{C[0].X + C[1].X + C[2].X + C[3].X, C[0].Y + C[1].Y + C[2].Y + C[3].Y,
                            C[0].Z + C[1].Z + C[2].Z + C[3].Z};
        const double RootSide = double(int64_t(1) << Sc.MaxDepth);
        const double Reach = std::fabs(EyeV[0]) + std::fabs(EyeV[1]) + std::fabs(EyeV[2]) + 4 * RootSide;
        BeamPlane Pl[4];
        for (int I = 0; I < 4; ++I)
        {
            sbr_dvec3 N = Cross(C[I], C[(I + 1) & 3]);
            if (Dot(N, Mid) < 0) N = sbr_dvec3{-N.X, -N.Y, -N.Z};
            // Outside the pyramid: entirely on the outer side of one plane, by a margin far above
            // the rounding of the pixel directions and of the test (relative 1e-16) so that a box
            // a ray may touch is kept. Every box point is within Reach of the eye.
            Pl[I] = BeamPlane{N.X, N.Y, N.Z, std::fabs(N.X) + std::fabs(N.Y) + std::fabs(N.Z),
                              -1e-9 * Reach * std::sqrt(Dot(N, N))};
        }
        auto Outside = [&](const int32_t Lo[3], int32_t Size) {
            const double H = 0.5 * double(Size);
            const double Cx = double(Lo[0]) + H - EyeV[0], Cy = double(Lo[1]) + H - EyeV[1], Cz = double(Lo[2]) + H - EyeV[2];
            for (const BeamPlane& P : Pl)
                if (P.NX * Cx + P.NY * Cy + P.NZ * Cz + H * P.Abs < P.Slack) return true;
            return false;
        };
        const double Inf = std::numeric_limits<double>::infinity();
        const int32_t D = Sc.MaxDepth;
        const uint32_t Root = sbr_tr_fetch_node(Buf, Sc.RootBlk, Sc.RootSlot);
        if ((Root & SBR_NODE_OCCUPIED_MASK) == 0) return Inf;
        const int32_t Zero[3] = {0, 0, 0};
        double Near2 = BoxNear2(EyeV, Zero, int32_t(1) << D);
        if (Outside(Zero, int32_t(1) << D)) return Inf;
        // LOD: the traversal stops at an occupied cell of side Size entered at t when
        // Size < Lod * t, and t is at most the cell's farthest distance (plus rounding).
        const double LodF = Lod * (1 + 1e-9);
        auto LodLeaf = [&](const int32_t Lo[3], int32_t Size) {
            return Lod > 0 && double(Size) < LodF * (std::sqrt(BoxFar2(EyeV, Lo, Size)) + 1e-6);
        };
        if (LodLeaf(Zero, int32_t(1) << D)) return std::sqrt(Near2);
        double Best2 = Inf;
        Heap.clear();
        Heap.push_back(BeamNode{Near2, Sc.RootBlk, Sc.RootSlot, {0, 0, 0}, D});
        while (!Heap.empty())
        {
            std::pop_heap(Heap.begin(), Heap.end());
            const BeamNode Nd = Heap.back();
            Heap.pop_back();
            if (Nd.Dist2 >= Best2) break;
            SBR_TR_STEP(4)
            const uint32_t P = sbr_tr_fetch_node(Buf, Nd.Blk, Nd.Slot);
            const uint32_t NonLeaf = (P >> SBR_NODE_OCCUPIED_SHIFT) & ~P & 0xFFu;
            uint32_t Ptr = (P & SBR_NODE_CHILD_PTR_MASK) >> SBR_NODE_CHILD_PTR_SHIFT;
            uint32_t Blk = Nd.Blk;
            if (NonLeaf && (P & SBR_NODE_FAR_BIT))
            {
                const uint32_t FarBlk = sbr_tr_fetch_far_block(Buf, Blk, Ptr);
                Ptr = sbr_tr_fetch_far_offset(Buf, Blk, Ptr);
                Blk = FarBlk;
            }
            const int32_t Half = int32_t(1) << (Nd.Scale - 1);
            for (uint32_t Oct = 0; Oct < 8; ++Oct)
            {
                if (!(P >> SBR_NODE_OCCUPIED_SHIFT >> Oct & 1u)) continue;
                const int32_t Lo[3] = {Nd.Lo[0] + ((Oct & 1u) ? Half : 0), Nd.Lo[1] + ((Oct & 2u) ? Half : 0),
                                       Nd.Lo[2] + ((Oct & 4u) ? Half : 0)};
                Near2 = BoxNear2(EyeV, Lo, Half);
                if (Near2 >= Best2 || Outside(Lo, Half)) continue;
                if ((P >> Oct & 1u) || LodLeaf(Lo, Half))
                {
                    Best2 = Near2;
                    continue;
                }
                const uint32_t Slot = Ptr + uint32_t(sbr_bitcount(NonLeaf & ((1u << Oct) - 1u)));
                Heap.push_back(BeamNode{Near2, Blk, Slot, {Lo[0], Lo[1], Lo[2]}, Nd.Scale - 1});
                std::push_heap(Heap.begin(), Heap.end());
            }
        }
        return std::sqrt(Best2);
    }

    // Just below a beam bound: below it by far more than the rounding of any hit's t (-1: none).
    static double StartBelow(double B) { return std::isinf(B) ? -1.0 : std::max(0.0, B * (1 - 1e-7) - 1e-6); }

    // A tile: every ray starts below the tile's beam bound, and each quadrant's rays from the
    // node shared by their start points. Pixels are traced in row order (the statistics'
    // summation order).
    void RenderTile(uint32_t Tile, std::vector<BeamNode>& Heap)
    {
        TileStats St;
        const uint32_t X0 = Tile % TilesX * kTile, Y0 = Tile / TilesX * kTile;
        const uint32_t X1 = std::min(W, X0 + kTile) - 1, Y1 = std::min(H, Y0 + kTile) - 1;
        const uint32_t XS = X0 + (X1 - X0 + 2) / 2, YS = Y0 + (Y1 - Y0 + 2) / 2; // first column / row of the second half
        const double TStart = Beam ? StartBelow(BeamBound(X0, Y0, X1, Y1, Heap)) : 0.0;
        sbr_tr_ray Rays[kTile * kTile];
        uint32_t Count = 0;
        for (uint32_t Py = Y0; Py <= Y1; ++Py)
        {
            uint32_t Px = X0;
            for (; Px + 1 <= X1; Px += 2, Count += 2) PixelRay2(Px, Py, TStart, Rays[Count], Rays[Count + 1]);
            for (; Px <= X1; ++Px) Rays[Count++] = PixelRay(Px, Py, TStart);
        }
        sbr_tr_start Start[4];
        for (uint32_t Q = 0; Q < 4; ++Q)
        {
            Start[Q].Scale = Sc.MaxDepth;
            Start[Q].LX = Start[Q].LY = Start[Q].LZ = 0;
            const uint32_t QX0 = (Q & 1u) ? XS : X0, QX1 = (Q & 1u) ? X1 : XS - 1;
            const uint32_t QY0 = (Q & 2u) ? YS : Y0, QY1 = (Q & 2u) ? Y1 : YS - 1;
            if (TStart > 0 && !(Lod > 0) && QX0 <= QX1 && QY0 <= QY1)
                SharedStart(Rays, X1 - X0 + 1, QX0 - X0, QX1 - X0, QY0 - Y0, QY1 - Y0, TStart, Start[Q]);
        }
        Count = 0;
        for (uint32_t Py = Y0; Py <= Y1; ++Py)
            for (uint32_t Px = X0; Px <= X1; ++Px)
            {
                const uint32_t Q = (Px >= XS ? 1u : 0u) | (Py >= YS ? 2u : 0u);
                RenderPixel(Px, Py, Rays[Count++], Start[Q], St);
            }
        Tiles[Tile] = St;
    }
};

sbr_result CheckUnit(const char* Name, const sbr_dvec3& V)
{
    double L = std::sqrt(Dot(V, V));
    if (!Finite(V) || !(L > 0.5 && L < 2.0))
        return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_RenderImageCPU: View->%s (%g, %g, %g) is not a unit vector", Name,
                         V.X, V.Y, V.Z);
    return SBR_OK;
}

// The view and options SBR_RenderImageCPU accepts.
sbr_result CheckArguments(const sbr_view_data& View, const sbr_render_options& Opt)
{
    if (View.Width == 0 || View.Height == 0)
        return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_RenderImageCPU: image size %ux%u is empty", View.Width, View.Height);
    if (uint64_t(View.Width) * View.Height > (uint64_t(1) << 31))
        return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_RenderImageCPU: image size %ux%u is too large", View.Width,
                         View.Height);
    if (!Finite(View.Position)) return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_RenderImageCPU: View->Position is not finite");
    if (sbr_result E = CheckUnit("Forward", View.Forward)) return E;
    if (sbr_result E = CheckUnit("Right", View.Right)) return E;
    if (sbr_result E = CheckUnit("Up", View.Up)) return E;
    const double Fov = View.FovY == 0 ? kPi / 3 : View.FovY;
    if (!(Fov > 0 && Fov < kPi))
        return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_RenderImageCPU: FovY %g must be in (0, pi) radians", View.FovY);
    // Read the mode as an integer: a C caller may pass any value, and loading an out-of-range
    // value through the enum type is undefined in C++.
    static_assert(sizeof(sbr_shading) == sizeof(int), "sbr_shading is an int-sized enum");
    int ShadingValue;
    std::memcpy(&ShadingValue, &Opt.Shading, sizeof ShadingValue);
    if (ShadingValue != SBR_SHADING_FULL && ShadingValue != SBR_SHADING_DEPTH && ShadingValue != SBR_SHADING_NORMALS &&
        ShadingValue != SBR_SHADING_ALBEDO && ShadingValue != SBR_SHADING_USER)
        return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_RenderImageCPU: unknown shading mode %d", ShadingValue);
    if (ShadingValue == SBR_SHADING_USER && !Opt.ShadeFn)
        return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_RenderImageCPU: SBR_SHADING_USER needs Options->ShadeFn");
    if (!(Opt.LodPixels >= 0) || std::isinf(Opt.LodPixels))
        return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_RenderImageCPU: LodPixels %g must be finite and >= 0", Opt.LodPixels);
    if (!std::isfinite(Opt.LightDir.X) || !std::isfinite(Opt.LightDir.Y) || !std::isfinite(Opt.LightDir.Z))
        return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_RenderImageCPU: LightDir is not finite");
    if (Opt.HasBackground &&
        (!std::isfinite(Opt.Background.X) || !std::isfinite(Opt.Background.Y) || !std::isfinite(Opt.Background.Z)))
        return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_RenderImageCPU: Background is not finite");
    return SBR_OK;
}

// The image's statistics from its tiles', in tile order.
sbr_render_stats SumTiles(const std::vector<TileStats>& Tiles)
{
    sbr_render_stats St{};
    St.DepthMin = std::numeric_limits<double>::infinity();
    St.DepthMax = -std::numeric_limits<double>::infinity();
    double DepthSum = 0;
    for (const TileStats& T : Tiles)
    {
        St.Rays += T.Rays;
        St.Hits += T.Hits;
        DepthSum += T.DepthSum;
        St.DepthMin = std::min(St.DepthMin, T.Min);
        St.DepthMax = std::max(St.DepthMax, T.Max);
    }
    if (St.Hits) St.DepthMean = DepthSum / double(St.Hits);
    else St.DepthMin = St.DepthMax = 0;
    return St;
}

// Depth shading's grey levels over the image's depth range [St.DepthMin, St.DepthMax]
// (shading.h); misses the packed miss colour.
void ShadeDepth(const float* Depth, size_t Count, const sbr_render_stats& St, uint32_t Miss, uint8_t* OutRGBA)
{
    const double Range = St.DepthMax - St.DepthMin;
    for (size_t I = 0; I < Count; ++I)
    {
        const float D = Depth[I];
        uint32_t C = Miss;
        if (std::isfinite(D))
        {
            const double X = Range > 0 ? (double(D) - St.DepthMin) / Range : 0.0;
            const uint32_t V = ToByte(float(SBR_SHADE_GREY(X)));
            C = V | V << 8 | V << 16 | 0xFF000000u;
        }
        for (int K = 0; K < 4; ++K) OutRGBA[4 * I + K] = uint8_t(C >> (8 * K));
    }
}

} // namespace

extern "C" {

SBR_API sbr_result SBR_LookAt(sbr_view_data* View, sbr_dvec3 Eye, sbr_dvec3 Target, sbr_dvec3 Up)
{
    return sbr::Guard("SBR_LookAt", [&]() -> sbr_result {
        if (!View) return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_LookAt: View is NULL");
        if (!Finite(Eye) || !Finite(Target) || !Finite(Up))
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_LookAt: eye, target and up must be finite");
        sbr_dvec3 D{Target.X - Eye.X, Target.Y - Eye.Y, Target.Z - Eye.Z};
        double L = std::sqrt(Dot(D, D));
        if (!(L > 0)) return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_LookAt: eye and target are the same point");
        sbr_dvec3 F{D.X / L, D.Y / L, D.Z / L};
        sbr_dvec3 R = Cross(F, Up);
        double RL = std::sqrt(Dot(R, R));
        double UL = std::sqrt(Dot(Up, Up));
        if (!(RL > 1e-12 * UL) || !(UL > 0))
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_LookAt: up (%g, %g, %g) is zero or parallel to the view direction",
                             Up.X, Up.Y, Up.Z);
        R = sbr_dvec3{R.X / RL, R.Y / RL, R.Z / RL};
        View->Position = Eye;
        View->Forward = F;
        View->Right = R;
        View->Up = Cross(R, F);
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_RenderImageCPU(const sbr_svo* Scene, const sbr_view_data* View, const sbr_render_options* Options,
                                      uint8_t* OutRGBA, float* OutDepth, sbr_render_stats* OutStats)
{
    return sbr::RenderImageCPU(Scene, View, Options, OutRGBA, OutDepth, OutStats, true, nullptr);
}

// The renderers' own transfer function (shading.h), so that a colour converted here shows as
// given in a rendered image.
SBR_API sbrv3 SBR_ColourFromSRGB(sbrv3 C)
{
    return sbrv3{sbr_shade_from_srgb(C.X), sbr_shade_from_srgb(C.Y), sbr_shade_from_srgb(C.Z)};
}

SBR_API sbrv3 SBR_ColourToSRGB(sbrv3 C)
{
    return sbrv3{sbr_shade_to_srgb(C.X), sbr_shade_to_srgb(C.Y), sbr_shade_to_srgb(C.Z)};
}

} // extern "C"

sbr_result sbr::RenderImageCPU(const sbr_svo* Scene, const sbr_view_data* View, const sbr_render_options* Options,
                               uint8_t* OutRGBA, float* OutDepth, sbr_render_stats* OutStats, bool Beam, sbr_tr_hit* OutHits)
{
    return sbr::Guard("SBR_RenderImageCPU", [&]() -> sbr_result {
        auto Start = std::chrono::steady_clock::now();
        if (!Scene || !View || !OutRGBA)
            return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_RenderImageCPU: %s is NULL",
                             !Scene ? "Scene" : !View ? "View" : "OutRGBA");
        if (OutStats) *OutStats = sbr_render_stats{};
        sbr_render_options Opt{};
        if (Options) Opt = *Options;
        if (sbr_result E = CheckArguments(*View, Opt)) return E;
        const double Fov = View->FovY == 0 ? kPi / 3 : View->FovY;

        Renderer Rd;
        Rd.Scene = Scene;
        Rd.Buf = sbr_tr_make_buf(Scene);
        Rd.Sc = sbr::TraversalScene(*Scene);
        Rd.Eye = View->Position;
        Rd.F = View->Forward;
        Rd.R = View->Right;
        Rd.U = View->Up;
        Rd.TanHalf = std::tan(Fov / 2);
        Rd.W = View->Width;
        Rd.H = View->Height;
        Rd.Lod = Opt.LodPixels * 2 * Rd.TanHalf / View->Height; // the angle of LodPixels pixels
        Rd.Shading = Opt.Shading;
        Rd.Shadows = Opt.Shadows != 0 && Opt.Shading != SBR_SHADING_USER;
        Rd.Src = sbr::ShadeSourceOf(*Scene, &Opt);
        sbr::ShadingSetup(Opt, Rd.Light, Rd.Miss);
        Rd.RGBA = OutRGBA;
        std::vector<float> DepthTmp;
        if (!OutDepth) DepthTmp.resize(size_t(Rd.W) * Rd.H);
        Rd.Depth = OutDepth ? OutDepth : DepthTmp.data();
        Rd.TilesX = (Rd.W + Renderer::kTile - 1) / Renderer::kTile;
        Rd.TilesY = (Rd.H + Renderer::kTile - 1) / Renderer::kTile;
        std::vector<TileStats> Tiles(size_t(Rd.TilesX) * Rd.TilesY);
        Rd.Tiles = Tiles.data();
        Rd.EyeV[0] = (Rd.Eye.X - Scene->Origin.X) / Scene->VoxelSize;
        Rd.EyeV[1] = (Rd.Eye.Y - Scene->Origin.Y) / Scene->VoxelSize;
        Rd.EyeV[2] = (Rd.Eye.Z - Scene->Origin.Z) / Scene->VoxelSize;
        Rd.HitsOut = OutHits;
        Rd.Beam = Beam && std::isfinite(Rd.EyeV[0]) && std::isfinite(Rd.EyeV[1]) && std::isfinite(Rd.EyeV[2]);

        // Tiles go to the workers one at a time; each worker keeps its own search heap. A tile's
        // pixels and statistics do not depend on which worker renders it.
        const size_t TileCount = size_t(Rd.TilesX) * Rd.TilesY;
        const uint32_t Threads = uint32_t(std::min<size_t>(sbr::ThreadCount(Opt.Threads), TileCount));
        std::vector<std::vector<BeamNode>> Heaps(Threads);
        sbr::ParallelFor(TileCount, Threads,
                         [&](size_t Tile, uint32_t Worker) { Rd.RenderTile(uint32_t(Tile), Heaps[Worker]); });

        sbr_render_stats St = SumTiles(Tiles);
        if (Opt.Shading == SBR_SHADING_DEPTH) ShadeDepth(Rd.Depth, size_t(Rd.W) * Rd.H, St, Rd.Miss, OutRGBA);
        St.WallMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - Start).count();
        if (OutStats) *OutStats = St;
        return SBR_OK;
    });
}


