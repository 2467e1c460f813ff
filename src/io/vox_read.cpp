// MagicaVoxel .vox import (the chunk format of MagicaVoxel 0.99: SIZE/XYZI models, an RGBA
// palette, and the nTRN/nGRP/nSHP scene graph placing the models; Sabre's SBRG chunk with the
// world origin and voxel size), through SBR_CreateSceneFromVoxels.
#include "core/error.h"
#include "io/io_internal.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

namespace sbr {
namespace io {
namespace {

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


// "Fn: Path: Why" as SBR_ERROR_CORRUPT.
struct CorruptFile
{
    const char *Fn, *Path;
    sbr_result operator()(const char* Why) const { return Fail(SBR_ERROR_CORRUPT, "%s: %s: %s", Fn, Path, Why); }
};

// What the chunks hold: the models, the palette and the scene graph's nodes by id.
struct VoxChunks
{
    std::vector<Model> Models;
    std::array<uint32_t, 256> Palette = DefaultPalette();
    std::map<int32_t, Node> Nodes;
    bool HaveGrid = false;       // an SBRG chunk: world = GridOrigin + v * GridVoxelSize
    double GridOrigin[3] = {0, 0, 0};
    double GridVoxelSize = 1;
};

sbr_result ReadChunks(const std::vector<uint8_t>& Data, const CorruptFile& Corrupt, VoxChunks& F)
{
    if (Data.empty()) return Corrupt("the file is empty");
    if (Data.size() < 8 || std::memcmp(Data.data(), "VOX ", 4) != 0) return Corrupt("not a MagicaVoxel file (wrong magic)");
    // MAIN, whose children are the other chunks.
    if (Data.size() < 20 || std::memcmp(Data.data() + 8, "MAIN", 4) != 0) return Corrupt("no MAIN chunk");
    uint32_t MainContent = Get32(Data.data() + 12), MainChildren = Get32(Data.data() + 16);
    size_t Pos = 20;
    if (MainContent > Data.size() - Pos) return Corrupt("MAIN chunk runs past the end");
    Pos += MainContent;
    size_t End = Pos + std::min<size_t>(MainChildren, Data.size() - Pos);
    if (uint64_t(Pos) + MainChildren > Data.size()) return Corrupt("truncated (MAIN children run past the end)");

    std::vector<Model>& Models = F.Models;
    std::array<uint32_t, 256>& Palette = F.Palette;
    std::map<int32_t, Node>& Nodes = F.Nodes;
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
                if (PendingSize[I] < 1 || PendingSize[I] > kVoxMaxModelSide) return Corrupt("model size outside 1..256");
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
        else if (Id == kVoxGridChunk)
        {
            if (F.HaveGrid) return Corrupt("more than one SBRG chunk");
            if (Content != kVoxGridChunkBytes) return Corrupt("SBRG chunk is not 32 bytes (origin x, y, z and voxel size, f64)");
            for (int A = 0; A < 3; ++A) F.GridOrigin[A] = GetF64(Data.data() + Pos + 8 * A);
            F.GridVoxelSize = GetF64(Data.data() + Pos + 24);
            for (double V : F.GridOrigin)
                if (!std::isfinite(V)) return Corrupt("SBRG chunk: the origin is not finite");
            if (!std::isfinite(F.GridVoxelSize) || !(F.GridVoxelSize > 0))
                return Corrupt("SBRG chunk: the voxel size is not finite and positive");
            F.HaveGrid = true;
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
    return SBR_OK;
}

// Places the models: the scene graph from node 0, or every model untransformed.
sbr_result PlaceModels(const VoxChunks& F, const CorruptFile& Corrupt, std::vector<Placed>& Place)
{
    const std::vector<Model>& Models = F.Models;
    const std::map<int32_t, Node>& Nodes = F.Nodes;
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
    return SBR_OK;
}

} // namespace

sbr_result ImportVoxData(const char* Fn, const char* Path, const std::vector<uint8_t>& Data, const sbr_vox_options* Opt,
                         sbr_svo** Out)
{
    const CorruptFile Corrupt{Fn, Path};
    VoxChunks F;
    if (sbr_result R = ReadChunks(Data, Corrupt, F)) return R;
    std::vector<Placed> Place;
    if (sbr_result R = PlaceModels(F, Corrupt, Place)) return R;
    const std::vector<Model>& Models = F.Models;
    // The palette is sRGB; the scene stores linear colours.
    std::array<uint32_t, 256> Palette;
    for (size_t I = 0; I < Palette.size(); ++I) Palette[I] = PaletteToLinear(F.Palette[I]);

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

    const bool WantM = Opt && Opt->Material;
    std::vector<uint64_t> Codes;
    std::vector<uint32_t> Cols;
    std::vector<uint8_t> Mats; // with Material: each voxel's colour index
    Codes.reserve(Total);
    Cols.reserve(Total);
    if (WantM) Mats.reserve(Total);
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
            if (WantM) Mats.push_back(uint8_t(Idx));
        }
    }
    sbr_voxel_list_desc D{};
    D.MaxDepth = Depth;
    // Without SBRG, world coordinates are MagicaVoxel's; with it, Sabre voxel v (before the shift
    // by Lo) lies at GridOrigin + v * GridVoxelSize.
    double Org[3];
    for (int A = 0; A < 3; ++A) Org[A] = F.GridOrigin[A] + double(Lo[A]) * F.GridVoxelSize;
    for (double V : Org)
        if (!std::isfinite(V)) return Corrupt("SBRG chunk: the origin of the placed models is not finite");
    D.Origin = sbr_dvec3{Org[0], Org[1], Org[2]};
    D.VoxelSize = F.GridVoxelSize;
    D.ScaleExponent = int32_t(Depth);
    D.Threads = Opt ? Opt->Threads : 0;
    if (Opt) D.Allocator = Opt->Allocator;
    D.Codes = Codes.data();
    D.Count = Codes.size();
    D.Colours = Cols.data();
    std::vector<uint32_t> Normals;
    if (Opt && Opt->DeriveNormals)
    {
        DeriveVoxNormals(Codes, D.Threads, Normals);
        D.Normals = Normals.data();
    }
    D.Sorted = 0;
    const sbr_channel_desc Material = MaterialChannelDesc();
    const void* Values[1] = {Mats.data()};
    if (WantM)
    {
        D.Channels = &Material;
        D.ChannelCount = 1;
        D.ChannelValues = Values;
    }
    sbr_result R = SBR_CreateSceneFromVoxels(&D, Out);
    if (R != SBR_OK)
    {
        std::string Why = SBR_GetLastError();
        return Fail(R, "%s: %s: %s", Fn, Path, Why.c_str());
    }
    if (WantM)
    {
        // Palette entry k is colour index k (the file's entry k - 1), decoded from sRGB; entry 0,
        // which no colour index names, keeps the default.
        sbr_palette_entry Entries[SBR_PALETTE_SIZE - 1];
        for (uint32_t K = 1; K < SBR_PALETTE_SIZE; ++K)
        {
            sbr_palette_entry& E = Entries[K - 1];
            E = sbr_palette_entry{};
            E.Albedo = SBR_ColourFromSRGB(SBR_UnpackColour(F.Palette[K - 1]));
            E.Roughness = 1;
        }
        WritePalette(**Out, 1, SBR_PALETTE_SIZE - 1, Entries);
    }
    return SBR_OK;
}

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

} // namespace
} // namespace io
} // namespace sbr

extern "C" {

SBR_API sbr_result SBR_ImportVoxFile(const char* Path, const sbr_vox_options* Options, sbr_svo** OutScene)
{
    const char* Fn = "SBR_ImportVoxFile";
    if (OutScene) *OutScene = nullptr;
    return sbr::Guard(Fn, [&]() -> sbr_result {
        if (!Path || !OutScene) return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: %s is NULL", Fn, !Path ? "Path" : "OutScene");
        return sbr::io::ImportVox(Fn, Path, Options, OutScene);
    });
}

} // extern "C"
