// glTF 2.0 loading: tinygltf parses the JSON and GLB container; the scene walk here checks the
// node graph and the primitives (modes, indices, attribute counts, the triangle limit) and
// flattens every primitive instance into world-space vertices and triangles. Accessors are
// decoded and checked in gltf_accessor.cpp, materials and textures made in gltf_material.cpp.
#include "core/error.h"
#include "import/gltf_files.h"
#include "import/gltf_internal.h"
#include "core/scene.h"

#include <sys/stat.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>

namespace sbr {
namespace import {
namespace {

using gltf::Decoded;
using gltf::LoadError;
using gltf::Throw;

constexpr uint64_t kMaxFileBytes = uint64_t(INT32_MAX); // tinygltf takes sizes as unsigned int
constexpr size_t kMaxNodeDepth = 1024;

bool SupportedExtension(const std::string& E);
std::string ExtensionRefusal(const std::string& E);

using Mat4 = std::array<double, 16>; // column-major, as glTF

Mat4 Identity() { return {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}; }

Mat4 Mul(const Mat4& A, const Mat4& B)
{
    Mat4 R{};
    for (int C = 0; C < 4; ++C)
        for (int Rw = 0; Rw < 4; ++Rw)
        {
            double S = 0;
            for (int K = 0; K < 4; ++K) S += A[size_t(K * 4 + Rw)] * B[size_t(C * 4 + K)];
            R[size_t(C * 4 + Rw)] = S;
        }
    return R;
}

Mat4 NodeMatrix(const tinygltf::Node& N, int Index)
{
    Mat4 R = Identity();
    if (N.matrix.size() == 16)
    {
        for (size_t I = 0; I < 16; ++I) R[I] = N.matrix[I];
    }
    else
    {
        if (!N.matrix.empty())
            Throw(SBR_ERROR_CORRUPT, "node " + std::to_string(Index) + ": matrix has " + std::to_string(N.matrix.size()) +
                                         " numbers, not 16");
        double T[3] = {0, 0, 0}, Q[4] = {0, 0, 0, 1}, S[3] = {1, 1, 1};
        if (N.translation.size() == 3) std::copy(N.translation.begin(), N.translation.end(), T);
        if (N.rotation.size() == 4) std::copy(N.rotation.begin(), N.rotation.end(), Q);
        if (N.scale.size() == 3) std::copy(N.scale.begin(), N.scale.end(), S);
        double L = std::sqrt(Q[0] * Q[0] + Q[1] * Q[1] + Q[2] * Q[2] + Q[3] * Q[3]);
        if (L > 0 && std::isfinite(L))
            for (double& C : Q) C /= L;
        const double X = Q[0], Y = Q[1], Z = Q[2], W = Q[3];
        const double Rot[9] = {1 - 2 * (Y * Y + Z * Z), 2 * (X * Y + Z * W),     2 * (X * Z - Y * W),
                               2 * (X * Y - Z * W),     1 - 2 * (X * X + Z * Z), 2 * (Y * Z + X * W),
                               2 * (X * Z + Y * W),     2 * (Y * Z - X * W),     1 - 2 * (X * X + Y * Y)};
        for (int C = 0; C < 3; ++C)
            for (int Rw = 0; Rw < 3; ++Rw) R[size_t(C * 4 + Rw)] = Rot[C * 3 + Rw] * S[C];
        R[12] = T[0];
        R[13] = T[1];
        R[14] = T[2];
    }
    for (double V : R)
        if (!std::isfinite(V)) Throw(SBR_ERROR_CORRUPT, "node " + std::to_string(Index) + ": non-finite transform");
    return R;
}

// The scene walk: every primitive of every node of the default scene, in world space.
struct Loader
{
    const tinygltf::Model& G;
    const LoadLimits& Lim;
    Mesh& Out;
    gltf::MaterialTable Materials;
    std::map<int, std::shared_ptr<Decoded>> Cache;

    Loader(const tinygltf::Model& G, const LoadLimits& Lim, Mesh& Out) : G(G), Lim(Lim), Out(Out), Materials(G, Lim, Out)
    {
    }

    std::shared_ptr<Decoded> Get(int Index, const std::string& What)
    {
        auto It = Cache.find(Index);
        if (It != Cache.end()) return It->second;
        auto D = std::make_shared<Decoded>();
        gltf::DecodeAccessor(G, Index, *D, What);
        Cache.emplace(Index, D);
        return D;
    }

    // The primitive's vertex indices (checked against its NV vertices); without indices 0..NV-1.
    void Indices(const tinygltf::Primitive& P, uint64_t NV, const std::string& What, std::vector<uint32_t>& Idx)
    {
        if (P.indices < 0)
        {
            Idx.resize(size_t(NV));
            for (size_t I = 0; I < Idx.size(); ++I) Idx[I] = uint32_t(I);
            return;
        }
        if (size_t(P.indices) < G.accessors.size())
        {
            const auto& IA = G.accessors[size_t(P.indices)];
            if (IA.type != TINYGLTF_TYPE_SCALAR ||
                (IA.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
                 IA.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
                 IA.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT))
                Throw(SBR_ERROR_CORRUPT, What + " indices: not an unsigned integer SCALAR accessor");
        }
        auto ID = Get(P.indices, What + " indices");
        Idx.resize(size_t(ID->Count));
        for (size_t I = 0; I < Idx.size(); ++I)
        {
            double V = ID->V[I];
            if (!(V >= 0) || V >= double(NV))
                Throw(SBR_ERROR_CORRUPT, What + " indices (accessor " + std::to_string(P.indices) + "): index " +
                                             std::to_string(uint64_t(V)) + " at " + std::to_string(I) +
                                             " out of range (" + std::to_string(NV) + " vertices)");
            Idx[I] = uint32_t(V);
        }
    }

    // The decoded attributes of one primitive (null: absent or not wanted).
    struct Attributes
    {
        std::shared_ptr<Decoded> Pos, Nrm, Col, UV;
        std::array<double, 6> UVMap;
    };

    // Appends the primitive's vertices transformed by W (normals by its inverse transpose);
    // returns the first one's index.
    uint32_t AppendVertices(const Attributes& A, const Mat4& W, double Det)
    {
        const uint64_t NV = A.Pos->Count;
        // Normal matrix: the inverse transpose of the upper 3x3 = cofactor matrix / determinant
        // (only its direction matters: cofactors times the determinant's sign).
        auto Mc = [&](int R, int C) { return W[size_t(C * 4 + R)]; };
        double NM[9];
        for (int R = 0; R < 3; ++R)
            for (int C = 0; C < 3; ++C)
                NM[R * 3 + C] = (Mc((R + 1) % 3, (C + 1) % 3) * Mc((R + 2) % 3, (C + 2) % 3) -
                                 Mc((R + 1) % 3, (C + 2) % 3) * Mc((R + 2) % 3, (C + 1) % 3)) *
                                (Det < 0 ? -1.0 : 1.0);
        const uint32_t Base = uint32_t(Out.Verts.size());
        Out.Verts.resize(Out.Verts.size() + size_t(NV));
        for (uint64_t I = 0; I < NV; ++I)
        {
            Vertex& V = Out.Verts[Base + size_t(I)];
            const double* S = &A.Pos->V[size_t(I) * 3];
            for (int R = 0; R < 3; ++R) V.P[R] = W[size_t(R)] * S[0] + W[size_t(4 + R)] * S[1] + W[size_t(8 + R)] * S[2] + W[size_t(12 + R)];
            V.N[0] = V.N[1] = V.N[2] = 0;
            if (A.Nrm)
            {
                const double* N = &A.Nrm->V[size_t(I) * 3];
                double T[3];
                for (int R = 0; R < 3; ++R) T[R] = NM[R * 3 + 0] * N[0] + NM[R * 3 + 1] * N[1] + NM[R * 3 + 2] * N[2];
                double L = std::sqrt(T[0] * T[0] + T[1] * T[1] + T[2] * T[2]);
                if (L > 0 && std::isfinite(L))
                    for (int R = 0; R < 3; ++R) V.N[R] = float(T[R] / L);
            }
            V.UV[0] = V.UV[1] = 0;
            if (A.UV)
            {
                double T[2];
                for (int R = 0; R < 2; ++R)
                {
                    const double U = A.UV->V[size_t(I) * 2 + size_t(R)];
                    T[R] = std::isfinite(U) ? U : 0.0;
                }
                for (int R = 0; R < 2; ++R)
                {
                    const double U = A.UVMap[size_t(R) * 3] * T[0] + A.UVMap[size_t(R) * 3 + 1] * T[1] + A.UVMap[size_t(R) * 3 + 2];
                    V.UV[R] = std::isfinite(U) ? float(U) : 0.0f;
                }
            }
            V.C[0] = V.C[1] = V.C[2] = V.C[3] = 1;
            if (A.Col)
                for (int R = 0; R < A.Col->Comps; ++R)
                {
                    double C = A.Col->V[size_t(I) * size_t(A.Col->Comps) + size_t(R)];
                    V.C[R] = std::isfinite(C) ? float(std::min(std::max(C, 0.0), 1.0)) : 1.0f;
                }
        }
        return Base;
    }

    // Appends the NT triangles of a list, strip or fan, reversed where the transform mirrors.
    void AppendTriangles(const std::vector<uint32_t>& Idx, int Mode, uint64_t NT, uint32_t Base, uint32_t PrIdx, bool Flip)
    {
        Out.Tris.reserve(Out.Tris.size() + size_t(NT));
        for (uint64_t T = 0; T < NT; ++T)
        {
            uint32_t A, B, C;
            if (Mode == TINYGLTF_MODE_TRIANGLES)
                A = Idx[size_t(3 * T)], B = Idx[size_t(3 * T + 1)], C = Idx[size_t(3 * T + 2)];
            else if (Mode == TINYGLTF_MODE_TRIANGLE_STRIP)
            {
                // Specification 3.7.2.1: p_i = {v_i, v_{i+(1+i%2)}, v_{i+(2-i%2)}}.
                A = Idx[size_t(T)], B = Idx[size_t(T + 1 + (T % 2))], C = Idx[size_t(T + 2 - (T % 2))];
            }
            else
                A = Idx[size_t(T + 1)], B = Idx[size_t(T + 2)], C = Idx[0];
            if (Flip) std::swap(B, C);
            Out.Tris.push_back(Tri{{Base + A, Base + B, Base + C}, PrIdx});
        }
    }

    void Primitive(const tinygltf::Primitive& P, const Mat4& W, const std::string& What)
    {
        int Mode = P.mode < 0 ? TINYGLTF_MODE_TRIANGLES : P.mode;
        if (Mode != TINYGLTF_MODE_TRIANGLES && Mode != TINYGLTF_MODE_TRIANGLE_STRIP && Mode != TINYGLTF_MODE_TRIANGLE_FAN)
        {
            if (Mode < 0 || Mode > 6) Throw(SBR_ERROR_CORRUPT, What + ": invalid mode " + std::to_string(Mode));
            ++Out.SkippedPrimitives; // points and lines have no surface
            return;
        }
        if (P.extensions.count("KHR_draco_mesh_compression") && !P.attributes.count("POSITION"))
            Throw(SBR_ERROR_UNSUPPORTED, What + ": Draco-compressed primitive (KHR_draco_mesh_compression)");
        auto PosIt = P.attributes.find("POSITION");
        if (PosIt == P.attributes.end()) Throw(SBR_ERROR_CORRUPT, What + ": no POSITION attribute");
        Attributes At;
        At.Pos = Get(PosIt->second, What + " POSITION");
        if (At.Pos->Comps != 3) Throw(SBR_ERROR_CORRUPT, What + " POSITION: not a VEC3 accessor");
        const uint64_t NV = At.Pos->Count;
        for (size_t I = 0; I < At.Pos->V.size(); ++I)
            if (!std::isfinite(At.Pos->V[I]))
                Throw(SBR_ERROR_CORRUPT, What + " POSITION (accessor " + std::to_string(PosIt->second) +
                                             "): non-finite coordinate at vertex " + std::to_string(I / 3));

        const uint32_t MatIdx = Materials.Index(P.material);
        const int TexCoord = Materials.TexCoord(MatIdx);
        At.UVMap = Materials.UVMap(MatIdx);

        auto Attr = [&](const std::string& Key, int MinComps, int MaxComps) -> std::shared_ptr<Decoded> {
            auto It = P.attributes.find(Key);
            if (It == P.attributes.end()) return nullptr;
            auto D = Get(It->second, What + " " + Key);
            if (D->Comps < MinComps || D->Comps > MaxComps)
                Throw(SBR_ERROR_CORRUPT, What + " " + Key + ": wrong accessor type (" + std::to_string(D->Comps) +
                                             " components)");
            if (D->Count < NV)
                Throw(SBR_ERROR_CORRUPT, What + " " + Key + ": " + std::to_string(D->Count) + " elements for " +
                                             std::to_string(NV) + " vertices");
            return D;
        };
        At.Nrm = Lim.WantNormal ? Attr("NORMAL", 3, 3) : nullptr;
        At.Col = Lim.WantColour ? Attr("COLOR_0", 3, 4) : nullptr;
        if (Lim.WantColour && TexCoord >= 0) At.UV = Attr("TEXCOORD_" + std::to_string(TexCoord), 2, 2);

        std::vector<uint32_t> Idx;
        Indices(P, NV, What, Idx);
        const size_t NI = Idx.size();
        const uint64_t NT = Mode == TINYGLTF_MODE_TRIANGLES ? NI / 3 : (NI >= 3 ? NI - 2 : 0);
        if (uint64_t(Out.Tris.size()) + NT > Lim.MaxTriangles || uint64_t(Out.Verts.size()) + NV > Lim.MaxTriangles * 3)
            Throw(SBR_ERROR_OUT_OF_MEMORY, "more than " + std::to_string(Lim.MaxTriangles) +
                                               " triangles in the scene (sbr_import_options.MaxTriangles)");
        if (NT == 0) return;

        const double Det = W[0] * (W[5] * W[10] - W[9] * W[6]) - W[4] * (W[1] * W[10] - W[9] * W[2]) +
                           W[8] * (W[1] * W[6] - W[5] * W[2]);
        const uint32_t Base = AppendVertices(At, W, Det);
        Prim Pr;
        Pr.Material = MatIdx;
        Pr.HasNormal = At.Nrm != nullptr;
        Pr.HasColour = At.Col != nullptr;
        Pr.HasUV = At.UV != nullptr && Out.Materials[MatIdx].Texture >= 0;
        Pr.Flip = Det < 0;
        const uint32_t PrIdx = uint32_t(Out.Prims.size());
        Out.Prims.push_back(Pr);
        AppendTriangles(Idx, Mode, NT, Base, PrIdx, Pr.Flip);
    }

    void Run()
    {
        for (const std::string& E : G.extensionsRequired)
            if (!SupportedExtension(E)) Throw(SBR_ERROR_UNSUPPORTED, ExtensionRefusal(E));
        // The default scene; without one, scene 0; without scenes, every root node.
        std::vector<int> Roots;
        if (!G.scenes.empty())
        {
            int S = G.defaultScene >= 0 ? G.defaultScene : 0;
            if (size_t(S) >= G.scenes.size()) Throw(SBR_ERROR_CORRUPT, "default scene " + std::to_string(S) + " does not exist");
            Roots = G.scenes[size_t(S)].nodes;
        }
        else
        {
            std::vector<char> IsChild(G.nodes.size(), 0);
            for (const auto& N : G.nodes)
                for (int C : N.children)
                    if (C >= 0 && size_t(C) < G.nodes.size()) IsChild[size_t(C)] = 1;
            for (size_t I = 0; I < G.nodes.size(); ++I)
                if (!IsChild[I]) Roots.push_back(int(I));
        }
        // Depth-first, iteratively; a node may appear once (glTF node graphs are forests), which
        // also rules out cycles.
        std::vector<char> Seen(G.nodes.size(), 0);
        struct PendingNode
        {
            int Node;
            Mat4 Parent;
            size_t Depth;
        };
        std::vector<PendingNode> Stack;
        for (auto It = Roots.rbegin(); It != Roots.rend(); ++It) Stack.push_back({*It, Identity(), 0});
        while (!Stack.empty())
        {
            PendingNode I = Stack.back();
            Stack.pop_back();
            if (I.Node < 0 || size_t(I.Node) >= G.nodes.size())
                Throw(SBR_ERROR_CORRUPT, "node " + std::to_string(I.Node) + " does not exist");
            if (Seen[size_t(I.Node)]) Throw(SBR_ERROR_CORRUPT, "node " + std::to_string(I.Node) + " appears twice in the scene graph");
            if (I.Depth > kMaxNodeDepth) Throw(SBR_ERROR_CORRUPT, "node hierarchy deeper than 1024");
            Seen[size_t(I.Node)] = 1;
            const tinygltf::Node& N = G.nodes[size_t(I.Node)];
            Mat4 World = Mul(I.Parent, NodeMatrix(N, I.Node));
            if (N.mesh >= 0)
            {
                if (size_t(N.mesh) >= G.meshes.size())
                    Throw(SBR_ERROR_CORRUPT, "node " + std::to_string(I.Node) + ": mesh " + std::to_string(N.mesh) + " does not exist");
                const tinygltf::Mesh& Me = G.meshes[size_t(N.mesh)];
                for (size_t P = 0; P < Me.primitives.size(); ++P)
                    Primitive(Me.primitives[P], World,
                              "mesh " + std::to_string(N.mesh) + " primitive " + std::to_string(P));
            }
            for (auto C = N.children.rbegin(); C != N.children.rend(); ++C) Stack.push_back({*C, World, I.Depth + 1});
        }
        if (Out.Tris.empty()) Throw(SBR_ERROR_CORRUPT, "the default scene has no triangles");
    }
};

// tinygltf image callback: keep the encoded bytes, decode later (only base colour textures).
// Images in buffer views are read later from the checked view (tinygltf passes their bytes
// before checking the view against its buffer), so their pointer is not touched here.
bool KeepImageBytes(tinygltf::Image* Image, const int, std::string*, std::string*, int, int, const unsigned char* Bytes,
                    int Size, void*)
{
    Image->as_is = true;
    if (Image->bufferView < 0 && Bytes && Size > 0) Image->image.assign(Bytes, Bytes + Size);
    return true;
}

std::string Trim(std::string S)
{
    for (char& C : S)
        if (C == '\n' || C == '\r') C = ' ';
    while (!S.empty() && S.back() == ' ') S.pop_back();
    if (S.size() > 200) S = S.substr(0, 200) + "...";
    return S;
}

// The names in the top-level "extensionsRequired" array, found by a small scan of the JSON text
// before tinygltf parses it: a file that needs Draco or meshopt then fails for that reason, not
// for the accessors tinygltf cannot make sense of without the extension.
std::vector<std::string> RequiredExtensions(const char* J, size_t N)
{
    std::vector<std::string> Out;
    const std::string Key = "\"extensionsRequired\"";
    const std::string Text(J, N);
    size_t At = Text.find(Key);
    if (At == std::string::npos) return Out;
    size_t I = At + Key.size();
    auto Skip = [&]() { while (I < N && (Text[I] == ' ' || Text[I] == '\n' || Text[I] == '\r' || Text[I] == '\t')) ++I; };
    Skip();
    if (I >= N || Text[I] != ':') return Out;
    ++I;
    Skip();
    if (I >= N || Text[I] != '[') return Out;
    ++I;
    while (I < N && Out.size() < 64)
    {
        Skip();
        if (I >= N || Text[I] != '"') break;
        size_t E = Text.find('"', I + 1);
        if (E == std::string::npos || E - I > 200) break;
        Out.push_back(Text.substr(I + 1, E - I - 1));
        I = E + 1;
        Skip();
        if (I < N && Text[I] == ',') ++I;
    }
    return Out;
}

bool SupportedExtension(const std::string& E)
{
    return E == "KHR_mesh_quantization" || E == "KHR_materials_emissive_strength" || E == "KHR_texture_transform";
}

std::string ExtensionRefusal(const std::string& E)
{
    std::string Hint;
    if (E == "KHR_draco_mesh_compression" || E == "EXT_meshopt_compression")
        Hint = " (compressed geometry; decompress it first, e.g. gltf-transform copy)";
    return "requires the unsupported extension " + E + Hint;
}

bool EndsWithGlb(const char* Path)
{
    const size_t N = std::strlen(Path);
    if (N < 4) return false;
    std::string E(Path + N - 4);
    for (char& C : E) C = char(std::tolower(static_cast<unsigned char>(C)));
    return E == ".glb";
}

uint32_t ReadU32(const std::vector<unsigned char>& B, size_t At)
{
    return uint32_t(B[At]) | uint32_t(B[At + 1]) << 8 | uint32_t(B[At + 2]) << 16 | uint32_t(B[At + 3]) << 24;
}

// The container, before tinygltf sees it: a GLB (magic "glTF") with version 2, whose header
// length and JSON chunk fit the bytes there are, or JSON text (a '{' first, after white space and
// a UTF-8 byte order mark). Why receives the refusal.
sbr_result CheckContainer(const char* Path, const std::vector<unsigned char>& B, std::string& Why)
{
    const size_t N = B.size();
    static const char kMagic[4] = {'g', 'l', 'T', 'F'};
    const bool MagicPrefix = std::memcmp(B.data(), kMagic, std::min<size_t>(N, 4)) == 0;
    if (MagicPrefix && N < 12)
    {
        Why = "truncated: expected at least 12 bytes (the GLB header), got " + std::to_string(N);
        return SBR_ERROR_CORRUPT;
    }
    if (!MagicPrefix)
    {
        size_t I = N >= 3 && B[0] == 0xEF && B[1] == 0xBB && B[2] == 0xBF ? 3 : 0;
        while (I < N && (B[I] == ' ' || B[I] == '\t' || B[I] == '\n' || B[I] == '\r')) ++I;
        if (I < N && B[I] == '{') return SBR_OK;
        char Hex[40];
        std::snprintf(Hex, sizeof Hex, "%02x %02x %02x %02x", N > 0 ? B[0] : 0, N > 1 ? B[1] : 0, N > 2 ? B[2] : 0,
                      N > 3 ? B[3] : 0);
        Why = EndsWithGlb(Path) ? std::string("not a GLB file: it starts with ") + Hex + ", not the magic \"glTF\""
                                : std::string("not a glTF file: neither a GLB (magic \"glTF\") nor JSON text (it starts "
                                              "with ") + Hex + ")";
        return SBR_ERROR_CORRUPT;
    }
    const uint32_t Version = ReadU32(B, 4), Length = ReadU32(B, 8);
    if (Version != 2)
    {
        Why = "GLB container version " + std::to_string(Version) + " is not supported (only version 2, glTF 2.0)";
        return SBR_ERROR_UNSUPPORTED;
    }
    if (Length > N)
    {
        Why = "truncated: expected " + std::to_string(Length) + " bytes (the GLB header's length), got " + std::to_string(N);
        return SBR_ERROR_CORRUPT;
    }
    if (Length < 20 || N < 20)
    {
        Why = "GLB of " + std::to_string(Length) + " bytes has no room for its JSON chunk";
        return SBR_ERROR_CORRUPT;
    }
    const uint64_t JsonEnd = 20 + uint64_t(ReadU32(B, 12));
    if (JsonEnd > Length)
    {
        Why = "truncated: the JSON chunk needs " + std::to_string(JsonEnd) + " bytes, the GLB has " + std::to_string(Length);
        return SBR_ERROR_CORRUPT;
    }
    return SBR_OK;
}

} // namespace

sbr_result LoadGLTF(const char* Function, const char* Path, const LoadLimits& Limits, Mesh& Out)
{
    struct stat St;
    if (::stat(Path, &St) != 0)
        return Fail(SBR_ERROR_IO, "%s: %s: cannot open: %s", Function, Path, std::strerror(errno));
    if (!S_ISREG(St.st_mode)) return Fail(SBR_ERROR_IO, "%s: %s: not a regular file", Function, Path);
    if (uint64_t(St.st_size) > kMaxFileBytes)
        return Fail(SBR_ERROR_UNSUPPORTED, "%s: %s: file of %lld bytes is over the 2 GiB limit", Function, Path,
                    (long long)St.st_size);
    std::vector<unsigned char> Bytes;
    {
        std::FILE* F = std::fopen(Path, "rb");
        if (!F) return Fail(SBR_ERROR_IO, "%s: %s: cannot open: %s", Function, Path, std::strerror(errno));
        Bytes.resize(size_t(St.st_size));
        size_t Got = Bytes.empty() ? 0 : std::fread(Bytes.data(), 1, Bytes.size(), F);
        std::fclose(F);
        if (Got != Bytes.size()) return Fail(SBR_ERROR_IO, "%s: %s: read error", Function, Path);
    }
    std::string Dir = Path;
    size_t Slash = Dir.find_last_of('/');
    Dir = Slash == std::string::npos ? std::string(".") : Dir.substr(0, Slash + 1);
    return LoadGLTFMemory(Function, Path, Bytes, Dir, Limits, Out);
}

sbr_result LoadGLTFMemory(const char* Function, const char* Path, std::vector<unsigned char>& Bytes,
                          const std::string& Dir, const LoadLimits& Limits, Mesh& Out)
{
    if (Bytes.empty()) return Fail(SBR_ERROR_CORRUPT, "%s: %s: empty file", Function, Path);
    if (uint64_t(Bytes.size()) > kMaxFileBytes)
        return Fail(SBR_ERROR_UNSUPPORTED, "%s: %s: over the 2 GiB limit", Function, Path);

    std::string Why;
    const sbr_result Kind = CheckContainer(Path, Bytes, Why);
    if (Kind != SBR_OK) return Fail(Kind, "%s: %s: %s", Function, Path, Why.c_str());
    const bool Glb = Bytes.size() >= 4 && std::memcmp(Bytes.data(), "glTF", 4) == 0;

    tinygltf::Model Model;
    tinygltf::TinyGLTF Parser;
    Parser.SetImageLoader(KeepImageBytes, nullptr);
    gltf::FileAccess Files;
    Files.Init(Dir, Limits.AllowOutsideURIs);
    Parser.SetFsCallbacks(Files.Callbacks());
    std::string Err, Warn;
    {
        const char* J = reinterpret_cast<const char*>(Bytes.data());
        size_t JN = Bytes.size();
        if (Glb)
        {
            uint32_t Len = 0;
            if (Bytes.size() >= 20) std::memcpy(&Len, Bytes.data() + 12, 4);
            J += 20;
            JN = Bytes.size() >= 20 ? std::min<size_t>(Len, Bytes.size() - 20) : 0;
        }
        for (const std::string& E : RequiredExtensions(J, JN))
            if (!SupportedExtension(E))
                return Fail(SBR_ERROR_UNSUPPORTED, "%s: %s: %s", Function, Path, ExtensionRefusal(E).c_str());
    }
    bool Ok;
    if (Glb)
        Ok = Parser.LoadBinaryFromMemory(&Model, &Err, &Warn, Bytes.data(), unsigned(Bytes.size()), Files.Folder());
    else
        Ok = Parser.LoadASCIIFromString(&Model, &Err, &Warn, reinterpret_cast<const char*>(Bytes.data()),
                                        unsigned(Bytes.size()), Files.Folder());
    if (!Files.Refused().empty()) return Fail(SBR_ERROR_IO, "%s: %s: %s", Function, Path, Files.Refused().c_str());
    if (!Ok)
    {
        // tinygltf catches every std::exception of its JSON parse and returns what() as the
        // error: an allocation failure there is out of memory, not a malformed file (nlohmann's
        // own parse errors read "[json.exception...]").
        if (Err.find("std::bad_alloc") != std::string::npos)
            return Fail(SBR_ERROR_OUT_OF_MEMORY, "%s: %s: out of memory while parsing the glTF JSON", Function, Path);
        Why = Trim(Err.empty() ? std::string("unknown parse error") : Err);
        bool Missing = Why.find("File not found") != std::string::npos || Why.find("Failed to load external") != std::string::npos;
        return Fail(Missing ? SBR_ERROR_IO : SBR_ERROR_CORRUPT, "%s: %s: %s%s", Function, Path,
                    Glb ? "invalid glTF binary: " : "invalid glTF: ", Why.c_str());
    }
    Bytes.clear();
    Bytes.shrink_to_fit();
    try
    {
        Loader L(Model, Limits, Out);
        for (size_t I = 0; I < Model.images.size(); ++I)
        {
            const tinygltf::Image& Img = Model.images[I];
            if (Img.bufferView < 0 && Img.image.empty() && !Img.uri.empty() && Img.uri.compare(0, 5, "data:") != 0)
                L.Materials.ImageFailures[int(I)] = Files.ImageFailure(Img.uri);
        }
        L.Run();
        if (Limits.WantMaterial)
        {
            Out.FileMaterials = uint32_t(std::min<size_t>(Model.materials.size(), UINT32_MAX));
            L.Materials.Palette(Out.Palette);
        }
    }
    catch (const LoadError& E)
    {
        return Fail(E.Code, "%s: %s: %s", Function, Path, E.Why.c_str());
    }
    return SBR_OK;
}

} // namespace import
} // namespace sbr