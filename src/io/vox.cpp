// MagicaVoxel .vox import and export (the chunk format of MagicaVoxel 0.99: SIZE/XYZI models, an
// RGBA palette, and the nTRN/nGRP/nSHP scene graph placing the models). Import goes through
// SBR_CreateSceneFromVoxels; export walks the tree and writes 256^3 tiles.
#include "core/error.h"
#include "io/io_internal.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <string>
#include <vector>

namespace sbr {
namespace {

using namespace io;

constexpr int32_t kMaxModelSide = 256;

// The default palette of MagicaVoxel, used when a file has no RGBA chunk: a 6x6x6 colour cube
// (each channel ff, cc, 99, 66, 33, 00; blue fastest), black left out, then ten-step ramps of
// red, green, blue and grey (ee, dd, bb, aa, 88, 77, 55, 44, 22, 11). Entry i is colour index i+1.
std::array<uint32_t, 256> DefaultPalette()
{
    std::array<uint32_t, 256> P{};
    const uint32_t Cube[6] = {0xff, 0xcc, 0x99, 0x66, 0x33, 0x00};
    const uint32_t Ramp[10] = {0xee, 0xdd, 0xbb, 0xaa, 0x88, 0x77, 0x55, 0x44, 0x22, 0x11};
    size_t I = 0;
    for (uint32_t R : Cube)
        for (uint32_t G : Cube)
            for (uint32_t B : Cube)
                if (R | G | B) P[I++] = R | G << 8 | B << 16 | 0xFF000000u;
    for (int C = 0; C < 3; ++C)
        for (uint32_t V : Ramp) P[I++] = V << (8 * C) | 0xFF000000u;
    for (uint32_t V : Ramp)
        if (I < 255) P[I++] = V | V << 8 | V << 16 | 0xFF000000u;
    return P;
}

// ---- reading --------------------------------------------------------------------------------
struct Reader
{
    const uint8_t* P;
    size_t End, Pos;
    bool Ok = true;
    uint32_t U32()
    {
        if (End - Pos < 4) { Ok = false; Pos = End; return 0; }
        uint32_t V = Get32(P + Pos);
        Pos += 4;
        return V;
    }
    int32_t I32() { return int32_t(U32()); }
    std::string Str()
    {
        uint32_t N = U32();
        if (!Ok || N > End - Pos) { Ok = false; Pos = End; return {}; }
        std::string S(reinterpret_cast<const char*>(P + Pos), N);
        Pos += N;
        return S;
    }
    std::map<std::string, std::string> Dict()
    {
        std::map<std::string, std::string> D;
        uint32_t N = U32();
        for (uint32_t I = 0; I < N && Ok; ++I)
        {
            std::string K = Str();
            D[K] = Str();
        }
        return D;
    }
};

struct Model
{
    int32_t Size[3] = {0, 0, 0};
    const uint8_t* Voxels = nullptr; // 4 bytes each: x, y, z, colour index
    uint32_t Count = 0;
};

struct Xform
{
    int32_t R[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    int64_t T[3] = {0, 0, 0};
};

Xform Compose(const Xform& Parent, const Xform& Child)
{
    Xform X;
    for (int I = 0; I < 3; ++I)
    {
        X.T[I] = Parent.T[I];
        for (int J = 0; J < 3; ++J)
        {
            X.R[I][J] = 0;
            for (int K = 0; K < 3; ++K) X.R[I][J] += Parent.R[I][K] * Child.R[K][J];
            X.T[I] += int64_t(Parent.R[I][J]) * Child.T[J];
        }
    }
    return X;
}

struct Node
{
    enum Kind { None, Transform, Group, Shape } K = None;
    Xform X;                       // Transform
    std::vector<int32_t> Children; // Transform: one; Group: many
    std::vector<int32_t> Models;   // Shape
};

struct Placed
{
    uint32_t Model;
    Xform X;
};

// Decodes "_r" (a packed rotation: row 0's and row 1's non-zero column in bits 0-1 and 2-3, the
// signs of rows 0..2 in bits 4..6) and "_t" ("x y z").
bool FrameTransform(const std::map<std::string, std::string>& D, Xform& X)
{
    auto R = D.find("_r");
    if (R != D.end())
    {
        char* End = nullptr;
        long V = std::strtol(R->second.c_str(), &End, 10);
        if (End == R->second.c_str() || V < 0 || V > 127) return false;
        uint32_t C0 = uint32_t(V) & 3, C1 = uint32_t(V) >> 2 & 3;
        if (C0 > 2 || C1 > 2 || C0 == C1) return false;
        uint32_t C2 = 3 - C0 - C1;
        uint32_t Cols[3] = {C0, C1, C2};
        for (int I = 0; I < 3; ++I)
        {
            for (int J = 0; J < 3; ++J) X.R[I][J] = 0;
            X.R[I][Cols[I]] = (V >> (4 + I) & 1) ? -1 : 1;
        }
    }
    auto T = D.find("_t");
    if (T != D.end())
    {
        long long V[3];
        const char* S = T->second.c_str();
        for (int I = 0; I < 3; ++I)
        {
            char* End = nullptr;
            V[I] = std::strtoll(S, &End, 10);
            if (End == S || V[I] < -(1LL << 24) || V[I] > (1LL << 24)) return false;
            S = End;
        }
        for (int I = 0; I < 3; ++I) X.T[I] = V[I];
    }
    return true;
}

} // namespace

namespace io {
sbr_result ImportVoxData(const char* Fn, const char* Path, const std::vector<uint8_t>& Data, const sbr_vox_options* Opt,
                         sbr_svo** Out)
{
    auto Corrupt = [&](const char* Why) { return Fail(SBR_ERROR_CORRUPT, "%s: %s: %s", Fn, Path, Why); };
    if (Data.empty()) return Corrupt("the file is empty");
    if (Data.size() < 8 || std::memcmp(Data.data(), "VOX ", 4) != 0) return Corrupt("not a MagicaVoxel file (wrong magic)");
    Reader Top{Data.data(), Data.size(), 8};
    // MAIN, whose children are the other chunks.
    if (Data.size() < 20 || std::memcmp(Data.data() + 8, "MAIN", 4) != 0) return Corrupt("no MAIN chunk");
    uint32_t MainContent = Get32(Data.data() + 12), MainChildren = Get32(Data.data() + 16);
    size_t Pos = 20;
    if (MainContent > Data.size() - Pos) return Corrupt("MAIN chunk runs past the end");
    Pos += MainContent;
    size_t End = Pos + std::min<size_t>(MainChildren, Data.size() - Pos);
    if (uint64_t(Pos) + MainChildren > Data.size()) return Corrupt("truncated (MAIN children run past the end)");
    (void)Top;

    std::vector<Model> Models;
    std::array<uint32_t, 256> Palette = DefaultPalette();
    std::map<int32_t, Node> Nodes;
    int32_t PendingSize[3] = {0, 0, 0};
    bool HaveSize = false;
    while (Pos < End)
    {
        if (End - Pos < 12) return Corrupt("truncated chunk header");
        const uint8_t* H = Data.data() + Pos;
        uint32_t Content = Get32(H + 4), Children = Get32(H + 8);
        Pos += 12;
        if (Content > End - Pos || Children > End - Pos - Content) return Corrupt("chunk runs past the end");
        Reader R{Data.data(), Pos + Content, Pos};
        std::string Id(reinterpret_cast<const char*>(H), 4);
        if (Id == "SIZE")
        {
            for (int I = 0; I < 3; ++I) PendingSize[I] = R.I32();
            if (!R.Ok) return Corrupt("short SIZE chunk");
            for (int I = 0; I < 3; ++I)
                if (PendingSize[I] < 1 || PendingSize[I] > kMaxModelSide) return Corrupt("model size outside 1..256");
            HaveSize = true;
        }
        else if (Id == "XYZI")
        {
            if (!HaveSize) return Corrupt("XYZI chunk without SIZE");
            HaveSize = false;
            Model M;
            std::memcpy(M.Size, PendingSize, sizeof M.Size);
            M.Count = R.U32();
            if (!R.Ok || M.Count > (Content - 4) / 4) return Corrupt("voxel count exceeds the XYZI chunk");
            M.Voxels = Data.data() + R.Pos;
            for (uint32_t I = 0; I < M.Count; ++I)
                for (int A = 0; A < 3; ++A)
                    if (M.Voxels[4 * I + A] >= M.Size[A]) return Corrupt("voxel outside its model");
            Models.push_back(M);
        }
        else if (Id == "RGBA")
        {
            if (Content < 1024) return Corrupt("short RGBA chunk");
            for (int I = 0; I < 256; ++I) Palette[I] = Get32(Data.data() + Pos + 4 * I);
        }
        else if (Id == "nTRN" || Id == "nGRP" || Id == "nSHP")
        {
            int32_t IdN = R.I32();
            R.Dict();
            Node N;
            if (Id == "nTRN")
            {
                N.K = Node::Transform;
                N.Children.push_back(R.I32());
                R.I32(); // reserved
                R.I32(); // layer
                uint32_t Frames = R.U32();
                if (R.Ok && Frames > 0)
                {
                    std::map<std::string, std::string> D = R.Dict();
                    if (R.Ok && !FrameTransform(D, N.X)) return Corrupt("bad transform in nTRN");
                }
            }
            else if (Id == "nGRP")
            {
                N.K = Node::Group;
                uint32_t C = R.U32();
                if (R.Ok && C > Content / 4) return Corrupt("nGRP child count exceeds its chunk");
                for (uint32_t I = 0; I < C && R.Ok; ++I) N.Children.push_back(R.I32());
            }
            else
            {
                N.K = Node::Shape;
                uint32_t C = R.U32();
                if (R.Ok && C > Content / 4) return Corrupt("nSHP model count exceeds its chunk");
                for (uint32_t I = 0; I < C && R.Ok; ++I)
                {
                    N.Models.push_back(R.I32());
                    R.Dict();
                }
            }
            if (!R.Ok) return Corrupt("truncated scene graph chunk");
            if (Nodes.count(IdN)) return Corrupt("duplicate scene graph node id");
            Nodes[IdN] = std::move(N);
        }
        Pos += Content + Children; // unknown chunks (MATL, LAYR, rOBJ, ...) are skipped
    }
    if (Models.empty()) return Corrupt("no models");

    // Place the models: the scene graph from node 0, or every model untransformed.
    std::vector<Placed> Place;
    if (Nodes.count(0))
    {
        struct Item
        {
            int32_t Id;
            Xform X;
            uint32_t Depth;
        };
        std::vector<Item> Stack{{0, Xform{}, 0}};
        size_t Visits = 0;
        while (!Stack.empty())
        {
            Item It = Stack.back();
            Stack.pop_back();
            if (++Visits > 4 * Nodes.size() + 16 || It.Depth > 64) return Corrupt("scene graph has a cycle");
            auto NI = Nodes.find(It.Id);
            if (NI == Nodes.end()) return Corrupt("scene graph refers to a missing node");
            const Node& N = NI->second;
            if (N.K == Node::Transform)
                Stack.push_back({N.Children[0], Compose(It.X, N.X), It.Depth + 1});
            else if (N.K == Node::Group)
                for (auto C = N.Children.rbegin(); C != N.Children.rend(); ++C) Stack.push_back({*C, It.X, It.Depth + 1});
            else
                for (int32_t M : N.Models)
                {
                    if (M < 0 || size_t(M) >= Models.size()) return Corrupt("shape refers to a missing model");
                    Place.push_back({uint32_t(M), It.X});
                }
        }
    }
    else
    {
        for (uint32_t M = 0; M < Models.size(); ++M)
        {
            Xform X;
            for (int A = 0; A < 3; ++A) X.T[A] = Models[M].Size[A] / 2; // voxel coordinates as stored
            Place.push_back({M, X});
        }
    }

    // World voxel of model voxel v: T + (R q - 1) / 2 on even sides, T + R q / 2 on odd ones, with
    // q = 2v + 1 - size (centred, doubled). MagicaVoxel (x, y, z) is Sabre (x, z, -1 - y).
    auto ToSabre = [](const int64_t M[3], int64_t S[3]) {
        S[0] = M[0];
        S[1] = M[2];
        S[2] = -1 - M[1];
    };
    int64_t Lo[3] = {INT64_MAX, INT64_MAX, INT64_MAX}, Hi[3] = {INT64_MIN, INT64_MIN, INT64_MIN};
    auto WorldSize = [&](const Placed& P, int32_t Out[3]) {
        for (int I = 0; I < 3; ++I)
            for (int J = 0; J < 3; ++J)
                if (P.X.R[I][J]) Out[I] = Models[P.Model].Size[J];
    };
    uint64_t Total = 0;
    for (const Placed& P : Place)
    {
        int32_t WS[3] = {0, 0, 0}; // set by WorldSize (R is a signed permutation)
        WorldSize(P, WS);
        for (int Corner = 0; Corner < 2; ++Corner)
        {
            int64_t M[3], S[3];
            for (int A = 0; A < 3; ++A) M[A] = P.X.T[A] - WS[A] / 2 + (Corner ? WS[A] - 1 : 0);
            ToSabre(M, S);
            for (int A = 0; A < 3; ++A)
            {
                Lo[A] = std::min(Lo[A], S[A]);
                Hi[A] = std::max(Hi[A], S[A]);
            }
        }
        Total += Models[P.Model].Count;
    }
    if (Place.empty()) return Corrupt("the scene graph places no model");
    int64_t Extent = std::max({Hi[0] - Lo[0], Hi[1] - Lo[1], Hi[2] - Lo[2]}) + 1;
    uint32_t Depth = 1;
    while ((int64_t(1) << Depth) < Extent) ++Depth;
    if (Depth > SBR_MAX_DEPTH) return Fail(SBR_ERROR_UNSUPPORTED, "%s: %s: the models span more than 2^%d voxels", Fn, Path, SBR_MAX_DEPTH);

    std::vector<uint64_t> Codes;
    std::vector<uint32_t> Cols;
    Codes.reserve(Total);
    Cols.reserve(Total);
    for (const Placed& P : Place)
    {
        const Model& M = Models[P.Model];
        int32_t WS[3] = {0, 0, 0}; // set by WorldSize (R is a signed permutation)
        WorldSize(P, WS);
        for (uint32_t I = 0; I < M.Count; ++I)
        {
            const uint8_t* V = M.Voxels + 4 * I;
            int64_t Q[3], W[3], S[3];
            for (int A = 0; A < 3; ++A) Q[A] = 2 * int64_t(V[A]) + 1 - M.Size[A];
            for (int A = 0; A < 3; ++A)
            {
                int64_t RQ = 0;
                for (int B = 0; B < 3; ++B) RQ += P.X.R[A][B] * Q[B];
                W[A] = P.X.T[A] + ((WS[A] % 2 == 0) ? (RQ - 1) / 2 : RQ / 2); // exact: RQ - 1 or RQ even
            }
            ToSabre(W, S);
            sbr_ivec3 C{int32_t(S[0] - Lo[0]), int32_t(S[1] - Lo[1]), int32_t(S[2] - Lo[2])};
            Codes.push_back(SBR_MortonEncode(C));
            uint32_t Idx = V[3];
            Cols.push_back(Idx ? Palette[Idx - 1] : 0xFFFFFFFFu);
        }
    }
    sbr_voxel_list_desc D{};
    D.MaxDepth = Depth;
    D.Origin = sbr_dvec3{double(Lo[0]), double(Lo[1]), double(Lo[2])};
    D.VoxelSize = 1;
    D.ScaleExponent = int32_t(Depth);
    D.Threads = Opt ? Opt->Threads : 0;
    if (Opt) D.Allocator = Opt->Allocator;
    D.Codes = Codes.data();
    D.Count = Codes.size();
    D.Colours = Cols.data();
    D.Sorted = 0;
    sbr_result R = SBR_CreateSceneFromVoxels(&D, Out);
    if (R != SBR_OK)
    {
        std::string Why = SBR_GetLastError();
        return Fail(R, "%s: %s: %s", Fn, Path, Why.c_str());
    }
    return SBR_OK;
}
} // namespace io

namespace {

sbr_result ImportVox(const char* Fn, const char* Path, const sbr_vox_options* Opt, sbr_svo** Out)
{
    InputFile F;
    if (sbr_result R = F.Open(Fn, Path)) return R;
    if (F.Size() > (uint64_t(1) << 32)) return Fail(SBR_ERROR_UNSUPPORTED, "%s: %s: larger than 4 GiB", Fn, Path);
    std::vector<uint8_t> Data(size_t(F.Size()));
    if (sbr_result R = F.Read(Data.data(), Data.size())) return R;
    return ImportVoxData(Fn, Path, Data, Opt, Out);
}


// ---- writing --------------------------------------------------------------------------------
struct VoxOut
{
    std::vector<uint8_t> B;
    void U32(uint32_t V)
    {
        uint8_t T[4];
        Put32(T, V);
        B.insert(B.end(), T, T + 4);
    }
    void Str(const std::string& S)
    {
        U32(uint32_t(S.size()));
        B.insert(B.end(), S.begin(), S.end());
    }
    size_t Begin(const char* Id)
    {
        B.insert(B.end(), Id, Id + 4);
        size_t At = B.size();
        U32(0);
        U32(0);
        return At;
    }
    void End(size_t At) { Put32(B.data() + At, uint32_t(B.size() - At - 8)); }
};

sbr_result ExportVox(const char* Fn, const sbr_svo& S, const char* Path)
{
    if (S.MaxDepth > 11)
        return Fail(SBR_ERROR_UNSUPPORTED, "%s: depth %u is above 11 (MagicaVoxel scenes span at most 2048 voxels)", Fn,
                    S.MaxDepth);
    if (sbr_result R = CheckSceneValid(Fn, &S, "the scene is invalid, nothing written")) return R;
    const int32_t N = 1 << S.MaxDepth;
    const int32_t Side = std::min(N, kMaxModelSide);
    const int32_t Tiles = N / Side;
    // Every finest voxel, by tile: packed local x, y, z (MagicaVoxel axes) and its colour.
    struct Vox
    {
        uint32_t Local, Colour;
    };
    std::vector<std::vector<Vox>> ByTile(size_t(Tiles) * Tiles * Tiles);
    struct Item
    {
        NodeRef R;
        int32_t X, Y, Z, Size;
    };
    std::vector<Item> Stack{{S.Root, 0, 0, 0, N}};
    while (!Stack.empty())
    {
        Item It = Stack.back();
        Stack.pop_back();
        uint32_t Word = S.Node(It.R);
        int32_t H = It.Size / 2;
        for (uint32_t Oct = 0; Oct < 8; ++Oct)
        {
            if (!(OccupiedMask(Word) >> Oct & 1)) continue;
            int32_t X = It.X + int32_t(Oct & 1) * H, Y = It.Y + int32_t(Oct >> 1 & 1) * H, Z = It.Z + int32_t(Oct >> 2) * H;
            if (!(LeafMask(Word) >> Oct & 1))
            {
                Stack.push_back({S.Child(It.R, Oct), X, Y, Z, H});
                continue;
            }
            uint32_t Colour = 0xFFFFFFFFu;
            sbrv3 Nrm;
            if (S.HasColour) ReadAttr(S, It.R, Oct, Colour, Nrm);
            for (int32_t K = Z; K < Z + H; ++K)
                for (int32_t J = Y; J < Y + H; ++J)
                    for (int32_t I = X; I < X + H; ++I)
                    {
                        // Sabre (x, y, z) is MagicaVoxel (x, N - 1 - z, y) over the whole grid.
                        int32_t Mx = I, My = N - 1 - K, Mz = J;
                        size_t T = (size_t(Mz / Side) * Tiles + size_t(My / Side)) * Tiles + size_t(Mx / Side);
                        uint32_t L = uint32_t(Mx % Side) | uint32_t(My % Side) << 8 | uint32_t(Mz % Side) << 16;
                        ByTile[T].push_back({L, Colour | 0xFF000000u});
                    }
        }
    }
    // Palette: exact for up to 255 colours, else the mean of buckets of ever coarser colours.
    std::map<uint32_t, uint32_t> Index; // colour (or bucket) -> palette index 1..255
    std::array<uint32_t, 256> Palette{};
    uint32_t Shift = 0;
    for (;; ++Shift)
    {
        Index.clear();
        uint32_t Mask = (0xFFu << Shift) & 0xFFu;
        uint32_t M = Mask | Mask << 8 | Mask << 16;
        bool Fits = true;
        for (const auto& T : ByTile)
        {
            for (const Vox& V : T)
                if (Index.emplace(V.Colour & M, 0).second && Index.size() > 255) { Fits = false; break; }
            if (!Fits) break;
        }
        if (Fits) break;
    }
    {
        uint32_t Mask = (0xFFu << Shift) & 0xFFu;
        uint32_t M = Mask | Mask << 8 | Mask << 16;
        std::vector<std::array<uint64_t, 4>> Sum(Index.size() + 1, std::array<uint64_t, 4>{0, 0, 0, 0});
        uint32_t Next = 1;
        for (auto& KV : Index) KV.second = Next++;
        for (auto& T : ByTile)
            for (Vox& V : T)
            {
                uint32_t I = Index[V.Colour & M];
                for (int C = 0; C < 3; ++C) Sum[I][C] += V.Colour >> (8 * C) & 0xFF;
                ++Sum[I][3];
                V.Colour = I;
            }
        for (size_t I = 1; I < Sum.size(); ++I)
        {
            uint32_t C = 0xFF000000u;
            for (int K = 0; K < 3; ++K) C |= uint32_t((Sum[I][K] + Sum[I][3] / 2) / Sum[I][3]) << (8 * K);
            Palette[I - 1] = C;
        }
    }

    VoxOut O;
    O.B.insert(O.B.end(), {'V', 'O', 'X', ' '});
    O.U32(200);
    size_t Main = O.Begin("MAIN");
    size_t MainStart = O.B.size();
    for (const auto& T : ByTile)
    {
        size_t C = O.Begin("SIZE");
        for (int A = 0; A < 3; ++A) O.U32(uint32_t(Side));
        O.End(C);
        C = O.Begin("XYZI");
        O.U32(uint32_t(T.size()));
        for (const Vox& V : T)
        {
            O.B.push_back(uint8_t(V.Local));
            O.B.push_back(uint8_t(V.Local >> 8));
            O.B.push_back(uint8_t(V.Local >> 16));
            O.B.push_back(uint8_t(V.Colour));
        }
        O.End(C);
    }
    // Scene graph: node 0 (transform) -> 1 (group) -> per tile a transform and a shape.
    const uint32_t Count = uint32_t(ByTile.size());
    size_t C = O.Begin("nTRN");
    for (uint32_t V : {0u, 0u, 1u, 0xFFFFFFFFu, 0xFFFFFFFFu, 1u, 0u}) O.U32(V);
    O.End(C);
    C = O.Begin("nGRP");
    O.U32(1);
    O.U32(0);
    O.U32(Count);
    for (uint32_t I = 0; I < Count; ++I) O.U32(2 + 2 * I);
    O.End(C);
    for (uint32_t I = 0; I < Count; ++I)
    {
        int32_t Tx = int32_t(I % uint32_t(Tiles)), Ty = int32_t(I / uint32_t(Tiles) % uint32_t(Tiles)),
                Tz = int32_t(I / uint32_t(Tiles * Tiles));
        // Tile origin in MagicaVoxel coordinates: the grid spans x, z in [0, N), y in [-N, 0).
        int32_t T[3] = {Tx * Side + Side / 2, Ty * Side - N + Side / 2, Tz * Side + Side / 2};
        C = O.Begin("nTRN");
        O.U32(2 + 2 * I);
        O.U32(0);
        O.U32(3 + 2 * I);
        O.U32(0xFFFFFFFFu);
        O.U32(0);
        O.U32(1);
        O.U32(1);
        O.Str("_t");
        O.Str(std::to_string(T[0]) + " " + std::to_string(T[1]) + " " + std::to_string(T[2]));
        O.End(C);
        C = O.Begin("nSHP");
        O.U32(3 + 2 * I);
        O.U32(0);
        O.U32(1);
        O.U32(I);
        O.U32(0);
        O.End(C);
    }
    C = O.Begin("RGBA");
    for (uint32_t V : Palette) O.U32(V);
    O.End(C);
    Put32(O.B.data() + Main + 4, uint32_t(O.B.size() - MainStart)); // MAIN: no content, children
    AtomicFile F;
    if (sbr_result R = F.Open(Fn, Path)) return R;
    if (sbr_result R = F.Write(O.B.data(), O.B.size())) return R;
    return F.Commit(true);
}

} // namespace
} // namespace sbr

extern "C" {

SBR_API sbr_result SBR_ImportVoxFile(const char* Path, const sbr_vox_options* Options, sbr_svo** OutScene)
{
    const char* Fn = "SBR_ImportVoxFile";
    if (OutScene) *OutScene = nullptr;
    return sbr::Guard(Fn, [&]() -> sbr_result {
        if (!Path || !OutScene) return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: %s is NULL", Fn, !Path ? "Path" : "OutScene");
        return sbr::ImportVox(Fn, Path, Options, OutScene);
    });
}

SBR_API sbr_result SBR_ExportVoxFile(const sbr_svo* Scene, const char* Path, const sbr_vox_options* Options)
{
    const char* Fn = "SBR_ExportVoxFile";
    (void)Options;
    return sbr::Guard(Fn, [&]() -> sbr_result {
        if (!Scene || !Path) return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: %s is NULL", Fn, !Scene ? "Scene" : "Path");
        return sbr::ExportVox(Fn, *Scene, Path);
    });
}

} // extern "C"
