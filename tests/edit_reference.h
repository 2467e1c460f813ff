// Dense reference grid for the edit tests: occupancy and attributes per voxel, updated from the
// definitions in sabre.h (not from the library's code), and a tree expander that reads the SVO
// through its layout (svo_layout.h) into the same form.
#pragma once

#include "core/error.h"
#include "sabre/sabre.h"
#include "dense_grid.h"
#include "edit/edit.h" // EditState::Weights (CheckSummaries)
#include "core/scene.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace edit_test {

struct SceneDeleter
{
    void operator()(sbr_svo* S) const { SBR_DestroyScene(S); }
};
using ScenePtr = std::unique_ptr<sbr_svo, SceneDeleter>;

inline ScenePtr Empty(uint32_t D, bool Colour, bool Normal, sbr_allocator A = {})
{
    sbr_empty_scene_desc E{};
    E.MaxDepth = D;
    E.HasColour = Colour;
    E.HasNormal = Normal;
    E.Allocator = A;
    sbr_svo* S = nullptr;
    EXPECT_EQ(SBR_CreateEmptyScene(&E, &S), SBR_OK) << SBR_GetLastError();
    return ScenePtr(S);
}

// Expands the tree into a grid through the node layout (independent of the edit code).
inline void ExpandNode(const sbr_svo& S, sbr::NodeRef R, int X, int Y, int Z, int Size, Grid& G)
{
    uint32_t W = S.Node(R);
    int H = Size / 2;
    for (uint32_t I = 0; I < 8; ++I)
    {
        if (!(sbr::OccupiedMask(W) >> I & 1u)) continue;
        int CX = X + int(I & 1) * H, CY = Y + int(I >> 1 & 1) * H, CZ = Z + int(I >> 2) * H;
        if (sbr::LeafMask(W) >> I & 1u)
        {
            uint32_t Col = 0, Nm = 0;
            if (const uint8_t* A = S.Attr(R, I))
            {
                if (S.HasColour) std::memcpy(&Col, A + S.ColourOffset, 4);
                if (S.HasNormal) std::memcpy(&Nm, A + S.NormalOffset, 4);
            }
            for (int z = CZ; z < CZ + H; ++z)
                for (int y = CY; y < CY + H; ++y)
                    for (int x = CX; x < CX + H; ++x) G.Set(x, y, z, Col, Nm);
        }
        else
        {
            ExpandNode(S, S.Child(R, I), CX, CY, CZ, H, G);
        }
    }
}

inline void ExpandInto(const sbr_svo* S, Grid& G)
{
    G.Reset();
    ExpandNode(*S, S->Root, 0, 0, 0, G.N, G);
}
inline Grid Expand(const sbr_svo* S)
{
    Grid G(1 << S->MaxDepth, S->HasColour, S->HasNormal);
    ExpandNode(*S, S->Root, 0, 0, 0, G.N, G);
    return G;
}

// Compares every voxel; returns a description of the first difference ("" when equal).
inline std::string Diff(const Grid& A, const Grid& B)
{
    if (A.N != B.N) return "size";
    for (int Z = 0; Z < A.N; ++Z)
        for (int Y = 0; Y < A.N; ++Y)
            for (int X = 0; X < A.N; ++X)
            {
                size_t I = A.At(X, Y, Z);
                if (A.Occ[I] != B.Occ[I] || (A.Colour && A.C[I] != B.C[I]) || (A.Normal && A.Nrm[I] != B.Nrm[I]))
                {
                    char Buf[200];
                    std::snprintf(Buf, sizeof(Buf), "voxel (%d,%d,%d): occ %d/%d colour %08x/%08x normal %08x/%08x", X, Y, Z,
                                  A.Occ[I], B.Occ[I], A.Colour ? A.C[I] : 0, A.Colour ? B.C[I] : 0, A.Normal ? A.Nrm[I] : 0,
                                  A.Normal ? B.Nrm[I] : 0);
                    return Buf;
                }
            }
    return "";
}

// An allocator that fails on request (Countdown allocations from now; -1: never) and counts the
// blocks it has out.
struct FailingAllocator
{
    // Atomic: a batch edit allocates from several threads.
    std::atomic<long> Countdown{-1}; // allocations left before failing (-1: never fail)
    std::atomic<long> Live{0};
    static void* Alloc(size_t Size, size_t Align, void* U)
    {
        auto* A = static_cast<FailingAllocator*>(U);
        for (long C = A->Countdown.load(); C >= 0;)
        {
            if (C == 0) return nullptr;
            if (A->Countdown.compare_exchange_weak(C, C - 1)) break;
        }
        ++A->Live;
        size_t Rounded = (Size + Align - 1) / Align * Align;
        return Align <= alignof(std::max_align_t) ? std::malloc(Size) : std::aligned_alloc(Align, Rounded);
    }
    static void Free(void* P, size_t, void* U)
    {
        --static_cast<FailingAllocator*>(U)->Live;
        std::free(P);
    }
};

// A copy of a scene's blocks kept current from the change list alone (SBR_TakeChanges, then
// SBR_GetBlockData for the listed ranges), as a GPU copy is; Expand reads the tree from the copy
// through the node layout.
struct ChangeMirror
{
    struct Block
    {
        std::vector<uint32_t> Nodes, Far, Base;
        std::vector<uint8_t> Recs;
    };
    bool Attrs;
    std::vector<Block> M;
    sbr_change_info Info{};
    std::vector<sbr_block_change> Ch = std::vector<sbr_block_change>(1 << 16);
    explicit ChangeMirror(bool A) : Attrs(A) {}

    // Takes the changes onto the copy; returns the listed blocks none of whose listed words
    // changed (a block new since the last take counts as changed).
    int Sync(sbr_svo* S)
    {
        EXPECT_EQ(SBR_TakeChanges(S, Ch.data(), Ch.size(), &Info), SBR_OK) << SBR_GetLastError();
        const size_t Old = M.size();
        M.resize(Info.Blocks);
        std::vector<uint8_t> Changed(Info.Blocks, 0), Listed(Info.Blocks, 0);
        for (uint64_t I = 0; I < Info.ChangedBlocks; ++I)
        {
            const sbr_block_change& C = Ch[I];
            sbr_block_data D{};
            EXPECT_EQ(SBR_GetBlockData(S, C.Block, &D), SBR_OK);
            Block& B = M[C.Block];
            B.Nodes.resize(std::max<size_t>(B.Nodes.size(), D.NodeCount));
            B.Base.resize(std::max<size_t>(B.Base.size(), D.NodeCount));
            B.Far.resize(std::max<size_t>(B.Far.size(), 2 * size_t(D.FarPtrCount)));
            B.Recs.resize(std::max<size_t>(B.Recs.size(), D.AttrBytes));
            Listed[C.Block] = 1;
            bool Diffs = C.Block >= Old;
            auto Copy = [&Diffs](auto& Dst, size_t K, auto V) {
                Diffs = Diffs || Dst[K] != V;
                Dst[K] = V;
            };
            for (uint32_t K = C.NodeBegin; K < C.NodeEnd; ++K)
            {
                Copy(B.Nodes, K, D.Nodes[K]);
                Copy(B.Base, K, Attrs ? D.AttrBase[K] : 0u);
            }
            for (uint32_t K = 2 * C.FarPtrBegin; K < 2 * C.FarPtrEnd; ++K) Copy(B.Far, K, D.FarPtrs[K]);
            for (uint32_t K = C.AttrBegin; K < C.AttrEnd; ++K) Copy(B.Recs, K, D.AttrRecords[K]);
            Changed[C.Block] = Changed[C.Block] || Diffs;
        }
        int Idle = 0;
        for (uint32_t K = 0; K < Info.Blocks; ++K) Idle += Listed[K] && !Changed[K];
        return Idle;
    }
    // The tree of the copy (from the root the last Sync gave) into G.
    void Expand(Grid& G) const { Walk(Info.RootBlock, Info.RootSlot, 0, 0, 0, G.N, G); }

private:
    void Walk(uint32_t Bk, uint32_t Sl, int X, int Y, int Z, int Size, Grid& G) const
    {
        const Block& B = M[Bk];
        const uint32_t W = B.Nodes[Sl];
        uint32_t CB = Bk, CS = sbr::ChildPtr(W);
        if (sbr::IsFar(W))
        {
            CB = B.Far[2 * CS];
            CS = B.Far[2 * CS + 1];
        }
        int H = Size / 2, Rank = 0, Kid = 0;
        for (uint32_t I = 0; I < 8; ++I)
        {
            if (!(sbr::OccupiedMask(W) >> I & 1u)) continue;
            int CX = X + int(I & 1) * H, CY = Y + int(I >> 1 & 1) * H, CZ = Z + int(I >> 2) * H;
            const uint32_t* Rec = Attrs ? reinterpret_cast<const uint32_t*>(B.Recs.data()) + size_t(B.Base[Sl] + Rank++) * 2 : nullptr;
            if (sbr::LeafMask(W) >> I & 1u)
            {
                for (int z = CZ; z < CZ + H; ++z)
                    for (int y = CY; y < CY + H; ++y)
                        for (int x = CX; x < CX + H; ++x) G.Set(x, y, z, Rec ? Rec[0] : 0u, Rec ? Rec[1] : 0u);
            }
            else
                Walk(CB, CS + Kid++, CX, CY, CZ, H, G);
        }
    }
};

inline uint64_t Xorshift(uint64_t& S)
{
    S ^= S << 13;
    S ^= S >> 7;
    S ^= S << 17;
    return S;
}

// The level of detail the edits keep: every interior octant's record (and the root's attributes)
// summarises the records below it, as the report's LOD does: the voxel-count-weighted mean colour
// and the normalised weighted mean normal of the octants of the node it stands for, within two
// roundings of the packing (a build averages the sampled values before they are rounded, an edit
// the stored records; a cancelling mix of normals only has to be a unit vector). With weights
// kept (after the first attribute edit), each stored node's weight is the voxel count below it.
// Recomputed here from the stored records and masks only. "" or the first mismatch.
inline std::string CheckSummaries(const sbr_svo* S)
{
    struct Agg
    {
        double W = 0, C[3] = {0, 0, 0}, N[3] = {0, 0, 0};
    };
    std::string Err;
    auto Fail = [&](const std::string& M) {
        if (Err.empty()) Err = M;
    };
    auto Compare = [&](const Agg& A, uint32_t Col, uint32_t Nrm, const std::string& What) {
        if (S->HasColour)
        {
            const sbrv3 G = SBR_UnpackColour(Col);
            const double Got[3] = {G.X, G.Y, G.Z};
            for (int K = 0; K < 3; ++K)
                if (std::fabs(Got[K] - A.C[K] / A.W) > 1.0 / 255.0 + 1e-4)
                    Fail(What + ": colour channel " + std::to_string(K) + " is " + std::to_string(Got[K]) +
                         ", the weighted mean below is " + std::to_string(A.C[K] / A.W));
        }
        if (S->HasNormal)
        {
            const sbrv3 G = SBR_UnpackNormal(Nrm);
            const double Got[3] = {G.X, G.Y, G.Z};
            const double L = std::sqrt(A.N[0] * A.N[0] + A.N[1] * A.N[1] + A.N[2] * A.N[2]);
            if (std::fabs(std::sqrt(Got[0] * Got[0] + Got[1] * Got[1] + Got[2] * Got[2]) - 1) > 1e-4)
                Fail(What + ": the normal is not a unit vector");
            if (L > 2e-3 * A.W)
                for (int K = 0; K < 3; ++K)
                    if (std::fabs(Got[K] - A.N[K] / L) > 2e-3)
                        Fail(What + ": normal component " + std::to_string(K) + " is " + std::to_string(Got[K]) +
                             ", the normalised weighted mean below is " + std::to_string(A.N[K] / L));
        }
    };
    auto Read = [&](const uint8_t* Rec, uint32_t& Col, uint32_t& Nrm) {
        Col = Nrm = 0;
        if (S->HasColour) std::memcpy(&Col, Rec + S->ColourOffset, 4);
        if (S->HasNormal) std::memcpy(&Nrm, Rec + S->NormalOffset, 4);
    };
    const bool Weights = S->Edit && S->Edit->Weights;
    std::function<Agg(sbr::NodeRef, uint32_t, int32_t, int32_t, int32_t)> Walk = [&](sbr::NodeRef R, uint32_t Level, int32_t X,
                                                                                      int32_t Y, int32_t Z) -> Agg {
        const uint32_t W = S->Node(R);
        const int32_t H = int32_t(1) << (S->MaxDepth - Level - 1);
        Agg Out;
        for (uint32_t I = 0; I < 8 && Err.empty(); ++I)
        {
            if (!(sbr::OccupiedMask(W) >> I & 1u)) continue;
            const int32_t Cx = X + int32_t(I & 1) * H, Cy = Y + int32_t(I >> 1 & 1) * H, Cz = Z + int32_t(I >> 2) * H;
            uint32_t Col, Nrm;
            Read(S->Attr(R, I), Col, Nrm);
            double Wt = double(H) * H * H;
            if (!(sbr::LeafMask(W) >> I & 1u))
            {
                const Agg Child = Walk(S->Child(R, I), Level + 1, Cx, Cy, Cz);
                Compare(Child, Col, Nrm,
                        "the octant of side " + std::to_string(H) + " at " + std::to_string(Cx) + "," + std::to_string(Cy) + "," +
                            std::to_string(Cz));
                Wt = Child.W;
            }
            const sbrv3 C = SBR_UnpackColour(Col), N = SBR_UnpackNormal(Nrm);
            Out.W += Wt;
            Out.C[0] += Wt * C.X, Out.C[1] += Wt * C.Y, Out.C[2] += Wt * C.Z;
            Out.N[0] += Wt * N.X, Out.N[1] += Wt * N.Y, Out.N[2] += Wt * N.Z;
        }
        if (Weights && Err.empty() && std::fabs(S->Blocks[R.Blk]->Weight[R.Slot] - Out.W) > 1e-6 * Out.W)
            Fail("the node of side " + std::to_string(2 * H) + " at " + std::to_string(X) + "," + std::to_string(Y) + "," +
                 std::to_string(Z) + " weighs " + std::to_string(S->Blocks[R.Blk]->Weight[R.Slot]) + ", its voxels are " +
                 std::to_string(Out.W));
        return Out;
    };
    if (!S->AttrStride) return "";
    const Agg Root = Walk(S->Root, 0, 0, 0, 0);
    if (Err.empty() && Root.W > 0) Compare(Root, S->RootAttr[0], S->RootAttr[1], "the root");
    return Err;
}

// Random inserts, deletes and brushes on a scene and the grid; checks all every CheckEvery ops.
inline void PropertyRun(uint32_t D, bool Colour, bool Normal, uint32_t Ops, uint32_t CheckEvery, uint64_t Seed, double CompactWaste)
{
    ScenePtr S = Empty(D, Colour, Normal);
    ASSERT_TRUE(S);
    sbr_edit_options O{};
    O.CompactWaste = CompactWaste;
    ASSERT_EQ(SBR_SetEditOptions(S.get(), &O), SBR_OK);
    const int N = 1 << D;
    Grid G(N, Colour, Normal), Got(N, Colour, Normal);
    uint64_t R = Seed;
    auto Rand = [&](uint64_t M) { return Xorshift(R) % M; };
    // Edits cluster around a few centres so that deletes and brushes meet earlier edits.
    for (uint32_t Op = 1; Op <= Ops; ++Op)
    {
        int Cx = int(Rand(N)), Cy = int(Rand(N)), Cz = int(Rand(N));
        if (Rand(4) != 0) { Cx = N / 2 + int(Rand(N / 4)) - N / 8; Cy = N / 2 + int(Rand(N / 4)) - N / 8; Cz = N / 2 + int(Rand(N / 4)) - N / 8; }
        uint32_t Col = SBR_PackColour(sbrv3{float(Rand(4)) / 3.f, float(Rand(4)) / 3.f, 0.5f});
        uint64_t Kind = Rand(100);
        if (Kind < 45)
        {
            sbrv3 Nm = Rand(3) == 0 ? sbrv3{0, 0, 0} : sbrv3{0, 1, 0};
            sbr_voxel_attr A{Col, Nm};
            ASSERT_EQ(SBR_InsertVoxel(S.get(), sbr_ivec3{Cx, Cy, Cz}, &A), SBR_OK) << SBR_GetLastError();
            G.Insert(Cx, Cy, Cz, Col, Nm);
        }
        else if (Kind < 80)
        {
            ASSERT_EQ(SBR_DeleteVoxel(S.get(), sbr_ivec3{Cx, Cy, Cz}), SBR_OK) << SBR_GetLastError();
            G.Delete(Cx, Cy, Cz);
        }
        else
        {
            sbr_brush B{};
            B.Shape = Rand(2) ? SBR_BRUSH_SPHERE : SBR_BRUSH_BOX;
            B.Op = Kind < 88 ? SBR_BRUSH_ADD : Kind < 96 ? SBR_BRUSH_REMOVE : SBR_BRUSH_PAINT;
            B.Centre = sbr_dvec3{Cx + 0.25 * double(Rand(4)), Cy + 0.25 * double(Rand(4)), Cz + 0.5 * double(Rand(2))};
            double Size = Rand(200) == 0 ? 4.0 + double(Rand(N / 3)) : 0.5 + double(Rand(6));
            B.Radius = Size;
            B.HalfExtent = sbr_dvec3{Size, 0.5 + double(Rand(6)), Size * 0.5 + 0.5};
            B.Colour = Col;
            B.Normal = sbrv3{0, 0, 1};
            uint64_t Changed = 0;
            ASSERT_EQ(SBR_ApplyBrush(S.get(), &B, &Changed), SBR_OK) << SBR_GetLastError();
            ASSERT_EQ(Changed, G.Brush(B)) << "op " << Op;
        }
        if (Op % CheckEvery == 0 || Op == Ops)
        {
            ASSERT_EQ(SBR_ValidateScene(S.get()), SBR_OK) << "op " << Op << ": " << SBR_GetLastError();
            sbr_scene_stats St{};
            ASSERT_EQ(SBR_GetSceneStats(S.get(), &St), SBR_OK);
            ASSERT_EQ(St.Voxels, G.Count()) << "op " << Op;
            ExpandInto(S.get(), Got);
            std::string Dd = Diff(Got, G);
            ASSERT_EQ(Dd, "") << "op " << Op << " kind " << Kind << " at " << Cx << "," << Cy << "," << Cz;
            ASSERT_EQ(CheckSummaries(S.get()), "") << "op " << Op;
        }
    }
}

// The dense reference extended to every channel of a scene (docs/design/attributes.md, step 3):
// per voxel its occupancy, colour (scenes with colour) and the bytes of every user channel, updated
// from sabre.h's rules for SBR_InsertVoxel(Values), SBR_PaintVoxelValues, SBR_DeleteVoxel and
// brushes; Check compares every voxel (SBR_QueryVoxelValues) and every interior record of every
// user channel with the channel's reduction recomputed recursively from the voxels (the weights:
// occupied voxels as float), and the root's values.
struct ChannelGrid
{
    int N = 0;
    uint32_t Builtins = 0, Count = 0; // table entries: built-ins first
    bool Colour = false;
    std::vector<sbr::Channel> Table;
    std::vector<uint8_t> Occ;
    std::vector<uint32_t> Col;
    std::vector<std::vector<sbr_value>> Val; // per channel (user ones), per voxel

    size_t At(int X, int Y, int Z) const { return (size_t(Z) * N + size_t(Y)) * N + size_t(X); }
    // Reads the scene's table and every voxel (the starting state, which the build tests check).
    void Load(const sbr_svo* S)
    {
        sbr_scene_info Info{};
        ASSERT_EQ(SBR_GetSceneInfo(S, &Info), SBR_OK);
        N = 1 << S->MaxDepth;
        Colour = S->HasColour;
        const sbr::ChannelTable T = sbr::ChannelsOf(*S);
        Count = T.Count;
        Builtins = uint32_t(S->HasColour) + uint32_t(S->HasNormal);
        Table.assign(T.Entries, T.Entries + T.Count);
        const size_t V = size_t(N) * N * N;
        Occ.assign(V, 0);
        Col.assign(V, 0);
        Val.assign(Count, std::vector<sbr_value>(V, sbr_value{}));
        std::vector<sbr_value> Out(Count + 1);
        for (int Z = 0; Z < N; ++Z)
            for (int Y = 0; Y < N; ++Y)
                for (int X = 0; X < N; ++X)
                {
                    sbr_voxel_info I{};
                    ASSERT_EQ(SBR_QueryVoxelValues(S, sbr_ivec3{X, Y, Z}, &I, Out.data(), uint32_t(Out.size())), SBR_OK);
                    const size_t K = At(X, Y, Z);
                    Occ[K] = uint8_t(I.Occupied);
                    Col[K] = I.Colour;
                    for (uint32_t C = Builtins; C < Count; ++C) Val[C][K] = Out[C];
                }
    }
    // The scene's last channel, just added: every occupied voxel holds its default.
    void Add(const sbr_svo* S)
    {
        const sbr::ChannelTable T = sbr::ChannelsOf(*S);
        Table.push_back(T.Entries[Count]);
        ++Count;
        Val.emplace_back(Occ.size(), sbr_value{});
        for (size_t I = 0; I < Occ.size(); ++I)
            if (Occ[I]) Val.back()[I] = Default(Count - 1);
    }
    void Remove(uint32_t C)
    {
        Table.erase(Table.begin() + C);
        Val.erase(Val.begin() + C);
        --Count;
    }
    sbr_value Default(uint32_t C) const
    {
        sbr_value V{};
        std::memcpy(&V, Table[C].Default.Bytes, sizeof V);
        return V;
    }
    // An insert: the listed channels, colour white and the other channels their defaults unlisted.
    void Insert(int X, int Y, int Z, const sbr_channel_value* Values, uint32_t K)
    {
        const size_t I = At(X, Y, Z);
        Occ[I] = 1;
        Col[I] = 0xFFFFFFFFu;
        for (uint32_t C = Builtins; C < Count; ++C) Val[C][I] = Default(C);
        Paint(X, Y, Z, Values, K);
    }
    // A paint of the listed channels (occupied voxels only); true when a value changed.
    bool Paint(int X, int Y, int Z, const sbr_channel_value* Values, uint32_t K)
    {
        const size_t I = At(X, Y, Z);
        if (!Occ[I]) return false;
        bool Changed = false;
        for (uint32_t E = 0; E < K; ++E)
        {
            const uint32_t C = Values[E].Channel;
            if (C < Builtins)
            {
                if (Colour && C == 0) { Changed |= Col[I] != Values[E].Value.U32[0]; Col[I] = Values[E].Value.U32[0]; }
                continue;
            }
            sbr_value V{};
            std::memcpy(&V, &Values[E].Value, sbr::ValueBytes(Table[C]));
            Changed |= std::memcmp(&V, &Val[C][I], sizeof V) != 0;
            Val[C][I] = V;
        }
        return Changed;
    }
    void Delete(int X, int Y, int Z)
    {
        const size_t I = At(X, Y, Z);
        Occ[I] = 0;
        Col[I] = 0;
        for (uint32_t C = Builtins; C < Count; ++C) Val[C][I] = sbr_value{};
    }
    // A brush (sabre.h: a voxel is inside when its centre is), with its Values.
    void Brush(const sbr_brush& B)
    {
        for (int Z = 0; Z < N; ++Z)
            for (int Y = 0; Y < N; ++Y)
                for (int X = 0; X < N; ++X)
                {
                    const double Dx = X + 0.5 - B.Centre.X, Dy = Y + 0.5 - B.Centre.Y, Dz = Z + 0.5 - B.Centre.Z;
                    const bool Inside = B.Shape == SBR_BRUSH_SPHERE ? Dx * Dx + Dy * Dy + Dz * Dz <= B.Radius * B.Radius
                                                                     : std::fabs(Dx) <= B.HalfExtent.X && std::fabs(Dy) <= B.HalfExtent.Y &&
                                                                           std::fabs(Dz) <= B.HalfExtent.Z;
                    if (!Inside) continue;
                    const size_t I = At(X, Y, Z);
                    if (B.Op == SBR_BRUSH_REMOVE) Delete(X, Y, Z);
                    else if (B.Op == SBR_BRUSH_ADD)
                    {
                        Insert(X, Y, Z, B.Values, B.ValueCount);
                        if (!HasColourValue(B.Values, B.ValueCount)) Col[I] = B.Colour ? B.Colour : 0xFFFFFFFFu;
                    }
                    else if (B.ValueCount) Paint(X, Y, Z, B.Values, B.ValueCount);
                    else if (Occ[I] && Colour) Col[I] = B.Colour ? B.Colour : 0xFFFFFFFFu;
                }
    }
    bool HasColourValue(const sbr_channel_value* V, uint32_t K) const
    {
        for (uint32_t E = 0; E < K; ++E)
            if (Colour && V[E].Channel == 0) return true;
        return false;
    }

    // -- the recursive reduction, level by level: Cnt[L] and Pyr[C][L] for the boxes of side 2^L --
    mutable std::vector<std::vector<uint64_t>> Cnt;
    mutable std::vector<std::vector<std::vector<sbr_value>>> Pyr;
    static int Log2i(int V) { int L = 0; while ((1 << L) < V) ++L; return L; }
    size_t BoxAt(int L, int X, int Y, int Z) const
    {
        const int M = N >> L;
        return (size_t(Z >> L) * M + size_t(Y >> L)) * M + size_t(X >> L);
    }
    void BuildPyramid() const
    {
        const int Levels = Log2i(N) + 1;
        Cnt.assign(Levels, {});
        Pyr.assign(Count, std::vector<std::vector<sbr_value>>(Levels));
        Cnt[0].assign(Occ.begin(), Occ.end());
        for (uint32_t C = Builtins; C < Count; ++C) Pyr[C][0] = Val[C];
        for (int L = 1; L < Levels; ++L)
        {
            const int M = N >> L, H = 1 << (L - 1);
            Cnt[L].assign(size_t(M) * M * M, 0);
            for (uint32_t C = Builtins; C < Count; ++C) Pyr[C][L].assign(size_t(M) * M * M, sbr_value{});
            for (int Z = 0; Z < N; Z += 2 * H)
                for (int Y = 0; Y < N; Y += 2 * H)
                    for (int X = 0; X < N; X += 2 * H)
                    {
                        uint64_t Sum = 0;
                        size_t Kids[8];
                        float W[8];
                        uint32_t K = 0;
                        for (uint32_t I = 0; I < 8; ++I)
                        {
                            const size_t J = BoxAt(L - 1, X + int(I & 1) * H, Y + int(I >> 1 & 1) * H, Z + int(I >> 2) * H);
                            if (!Cnt[L - 1][J]) continue;
                            Sum += Cnt[L - 1][J];
                            Kids[K] = J;
                            W[K++] = float(Cnt[L - 1][J]);
                        }
                        const size_t Me = BoxAt(L, X, Y, Z);
                        Cnt[L][Me] = Sum;
                        if (!K) continue;
                        for (uint32_t C = Builtins; C < Count; ++C)
                        {
                            uint8_t In[8 * 16];
                            const uint32_t Bytes = sbr::ValueBytes(Table[C]);
                            for (uint32_t I = 0; I < K; ++I) std::memcpy(In + I * Bytes, &Pyr[C][L - 1][Kids[I]], Bytes);
                            sbr::ReduceValues(Table[C], In, W, K, &Pyr[C][L][Me]);
                        }
                    }
        }
    }
    uint64_t Occupied(int X, int Y, int Z, int Size) const { return Cnt[Log2i(Size)][BoxAt(Log2i(Size), X, Y, Z)]; }
    sbr_value Reduced(uint32_t C, int X, int Y, int Z, int Size) const { return Pyr[C][Log2i(Size)][BoxAt(Log2i(Size), X, Y, Z)]; }
    // "" when S equals the reference in every voxel and every record; else the first difference.
    std::string Check(const sbr_svo* S) const
    {
        std::vector<sbr_value> Out(Count + 1);
        char Buf[256];
        BuildPyramid();
        for (int Z = 0; Z < N; ++Z)
            for (int Y = 0; Y < N; ++Y)
                for (int X = 0; X < N; ++X)
                {
                    sbr_voxel_info I{};
                    if (SBR_QueryVoxelValues(S, sbr_ivec3{X, Y, Z}, &I, Out.data(), uint32_t(Out.size())) != SBR_OK) return SBR_GetLastError();
                    const size_t K = At(X, Y, Z);
                    if (uint8_t(I.Occupied) != Occ[K] || (Colour && Occ[K] && I.Colour != Col[K]))
                    {
                        std::snprintf(Buf, sizeof Buf, "voxel (%d,%d,%d): occupied %u/%u colour %08x/%08x", X, Y, Z, I.Occupied, Occ[K],
                                      I.Colour, Col[K]);
                        return Buf;
                    }
                    for (uint32_t C = Builtins; C < Count; ++C)
                        if (std::memcmp(&Out[C], &Val[C][K], sbr::ValueBytes(Table[C])))
                        {
                            std::snprintf(Buf, sizeof Buf, "voxel (%d,%d,%d) channel %s: %08x, want %08x", X, Y, Z, Table[C].Name,
                                          Out[C].U32[0], Val[C][K].U32[0]);
                            return Buf;
                        }
                }
        // Every record the tree holds, leaves and interior octants, and the root's values.
        std::string Problem;
        std::function<void(sbr::NodeRef, int, int, int, int)> Walk = [&](sbr::NodeRef R, int X, int Y, int Z, int Size) {
            const uint32_t W = S->Node(R);
            const int H = Size / 2;
            for (uint32_t I = 0; I < 8 && Problem.empty(); ++I)
            {
                if (!(sbr::OccupiedMask(W) >> I & 1u)) continue;
                const int CX = X + int(I & 1) * H, CY = Y + int(I >> 1 & 1) * H, CZ = Z + int(I >> 2) * H;
                const uint32_t Index = S->RecordIndex(R, I);
                for (uint32_t C = Builtins; C < Count && Problem.empty(); ++C)
                {
                    sbr::ChannelValue Got;
                    sbr::ReadChannelValue(*S, C, R.Blk, Index, Got);
                    const sbr_value Want = Reduced(C, CX, CY, CZ, H);
                    if (std::memcmp(Got.Bytes, &Want, sbr::ValueBytes(Table[C])))
                    {
                        std::snprintf(Buf, sizeof Buf, "record of box (%d,%d,%d) size %d channel %s (%s): %08x %08x, want %08x %08x", CX, CY, CZ,
                                      H, Table[C].Name, sbr::ReductionName(Table[C].Reduce), Got.Bytes[0] | Got.Bytes[1] << 8 | Got.Bytes[2] << 16 | uint32_t(Got.Bytes[3]) << 24,
                                      Got.Bytes[4] | Got.Bytes[5] << 8 | Got.Bytes[6] << 16 | uint32_t(Got.Bytes[7]) << 24, Want.U32[0], Want.U32[1]);
                        Problem = Buf;
                    }
                }
                if (sbr::NonLeafMask(W) >> I & 1u) Walk(S->Child(R, I), CX, CY, CZ, H);
            }
        };
        Walk(S->Root, 0, 0, 0, N);
        if (!Problem.empty()) return Problem;
        if (Occupied(0, 0, 0, N))
            for (uint32_t C = Builtins; C < Count; ++C)
            {
                const sbr_value Want = Reduced(C, 0, 0, 0, N);
                if (std::memcmp(S->Channels->Root[C].Bytes, &Want, sbr::ValueBytes(Table[C])))
                    return std::string("root value of channel ") + Table[C].Name;
            }
        return "";
    }
};

} // namespace edit_test
