// glTF 2.0 loading: tinygltf parses the JSON and GLB container; everything it does not check is
// checked here before a byte is read (accessor and buffer view bounds, strides, indices, node
// graph, counts), sparse accessors are applied here (tinygltf only parses them), and every
// accessor component type the specification (and KHR_mesh_quantization) allows is decoded.
#include "core/error.h"
#include "import/import.h"
#include "core/scene.h"

#include "import/tinygltf.h"

#include <sys/stat.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>

namespace sbr {
namespace import {
namespace {

constexpr uint64_t kMaxFileBytes = uint64_t(INT32_MAX); // tinygltf takes sizes as unsigned int
constexpr uint64_t kMaxZeroAccessor = uint64_t(1) << 24; // elements of an accessor with no data
constexpr size_t kMaxNodeDepth = 1024;

// A failure inside the loader: code and cause (the file name is added by LoadGLTF).
struct LoadError
{
    sbr_result Code;
    std::string Why;
};
[[noreturn]] void Throw(sbr_result Code, std::string Why) { throw LoadError{Code, std::move(Why)}; }
bool SupportedExtension(const std::string& E);
std::string ExtensionRefusal(const std::string& E);

int ComponentBytes(int Type)
{
    switch (Type)
    {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 2;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return 4;
    default: return 0; // INT and DOUBLE are not glTF 2.0 accessor types
    }
}

int TypeComponents(int Type)
{
    switch (Type)
    {
    case TINYGLTF_TYPE_SCALAR: return 1;
    case TINYGLTF_TYPE_VEC2: return 2;
    case TINYGLTF_TYPE_VEC3: return 3;
    case TINYGLTF_TYPE_VEC4: return 4;
    default: return 0; // matrices are not vertex attributes
    }
}

// One component, normalised as the specification says when Normalized.
double ReadComponent(const uint8_t* P, int Type, bool Normalized)
{
    switch (Type)
    {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    {
        int8_t V;
        std::memcpy(&V, P, 1);
        return Normalized ? std::max(double(V) / 127.0, -1.0) : double(V);
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
    {
        uint8_t V;
        std::memcpy(&V, P, 1);
        return Normalized ? double(V) / 255.0 : double(V);
    }
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    {
        int16_t V;
        std::memcpy(&V, P, 2);
        return Normalized ? std::max(double(V) / 32767.0, -1.0) : double(V);
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
    {
        uint16_t V;
        std::memcpy(&V, P, 2);
        return Normalized ? double(V) / 65535.0 : double(V);
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    {
        uint32_t V;
        std::memcpy(&V, P, 4);
        return Normalized ? double(V) / 4294967295.0 : double(V);
    }
    default:
    {
        float V;
        std::memcpy(&V, P, 4);
        return double(V);
    }
    }
}

// A byte range of a buffer view, checked: View's bytes [Offset, Offset + Stride*(Count-1) + Elem).
const uint8_t* ViewBytes(const tinygltf::Model& M, int ViewIndex, uint64_t Offset, uint64_t Count, uint64_t Elem,
                         uint64_t& Stride, const std::string& What)
{
    if (ViewIndex < 0 || size_t(ViewIndex) >= M.bufferViews.size())
        Throw(SBR_ERROR_CORRUPT, What + ": buffer view " + std::to_string(ViewIndex) + " does not exist");
    const tinygltf::BufferView& V = M.bufferViews[size_t(ViewIndex)];
    if (V.buffer < 0 || size_t(V.buffer) >= M.buffers.size())
        Throw(SBR_ERROR_CORRUPT, What + ": buffer " + std::to_string(V.buffer) + " does not exist");
    const tinygltf::Buffer& B = M.buffers[size_t(V.buffer)];
    uint64_t ViewOff = uint64_t(V.byteOffset), ViewLen = uint64_t(V.byteLength);
    if (ViewOff > B.data.size() || ViewLen > B.data.size() - ViewOff)
        Throw(SBR_ERROR_CORRUPT, What + ": buffer view " + std::to_string(ViewIndex) + " (bytes " +
                                     std::to_string(ViewOff) + " + " + std::to_string(ViewLen) +
                                     ") lies outside its buffer of " + std::to_string(B.data.size()) + " bytes");
    if (Stride == 0) Stride = V.byteStride ? uint64_t(V.byteStride) : Elem;
    if (Stride < Elem)
        Throw(SBR_ERROR_CORRUPT, What + ": byte stride " + std::to_string(Stride) + " is smaller than the element (" +
                                     std::to_string(Elem) + " bytes)");
    if (Count > 0)
    {
        // Count <= 2^32 and Stride <= 2^32 (tinygltf ints), so this cannot overflow 64 bits.
        uint64_t End = Offset + Stride * (Count - 1) + Elem;
        if (Offset > ViewLen || End > ViewLen)
            Throw(SBR_ERROR_CORRUPT, What + ": " + std::to_string(Count) + " elements at offset " +
                                         std::to_string(Offset) + " need " + std::to_string(End) +
                                         " bytes, buffer view " + std::to_string(ViewIndex) + " has " +
                                         std::to_string(ViewLen));
    }
    return B.data.data() + ViewOff + Offset;
}

// A decoded accessor: Count x Comps doubles, sparse substitution applied.
struct Decoded
{
    uint64_t Count = 0;
    int Comps = 0;
    std::vector<double> V;
};

void DecodeAccessor(const tinygltf::Model& M, int Index, Decoded& Out, const std::string& What)
{
    if (Index < 0 || size_t(Index) >= M.accessors.size())
        Throw(SBR_ERROR_CORRUPT, What + ": accessor " + std::to_string(Index) + " does not exist");
    const tinygltf::Accessor& A = M.accessors[size_t(Index)];
    const std::string Name = What + " (accessor " + std::to_string(Index) + ")";
    const int CB = ComponentBytes(A.componentType), NC = TypeComponents(A.type);
    if (!CB) Throw(SBR_ERROR_CORRUPT, Name + ": invalid component type " + std::to_string(A.componentType));
    if (!NC) Throw(SBR_ERROR_CORRUPT, Name + ": invalid or non-vector type " + std::to_string(A.type));
    const uint64_t Count = uint64_t(A.count);
    if (Count > uint64_t(UINT32_MAX)) Throw(SBR_ERROR_CORRUPT, Name + ": count " + std::to_string(Count) + " is too large");
    const uint64_t Elem = uint64_t(CB) * uint64_t(NC);
    Out.Count = Count;
    Out.Comps = NC;
    if (A.bufferView < 0)
    {
        // No data: zeros (then sparse values). Without a view nothing bounds the count: cap it.
        if (Count > kMaxZeroAccessor)
            Throw(SBR_ERROR_CORRUPT, Name + ": " + std::to_string(Count) + " elements without a buffer view");
        Out.V.assign(size_t(Count) * size_t(NC), 0.0);
    }
    else
    {
        uint64_t Stride = 0;
        const uint8_t* P = ViewBytes(M, A.bufferView, uint64_t(A.byteOffset), Count, Elem, Stride, Name);
        Out.V.resize(size_t(Count) * size_t(NC));
        double* D = Out.V.data();
        if (A.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT)
        {
            for (uint64_t I = 0; I < Count; ++I, P += Stride)
                for (int C = 0; C < NC; ++C)
                {
                    float F;
                    std::memcpy(&F, P + 4 * C, 4);
                    *D++ = double(F);
                }
        }
        else
        {
            for (uint64_t I = 0; I < Count; ++I, P += Stride)
                for (int C = 0; C < NC; ++C) *D++ = ReadComponent(P + CB * C, A.componentType, A.normalized);
        }
    }
    if (A.sparse.isSparse)
    {
        const auto& S = A.sparse;
        if (S.count < 1 || uint64_t(S.count) > Count)
            Throw(SBR_ERROR_CORRUPT, Name + ": sparse count " + std::to_string(S.count) + " outside 1.." +
                                         std::to_string(Count));
        const int IT = S.indices.componentType;
        if (IT != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && IT != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
            IT != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
            Throw(SBR_ERROR_CORRUPT, Name + ": invalid sparse index component type " + std::to_string(IT));
        if (S.indices.byteOffset < 0 || S.values.byteOffset < 0)
            Throw(SBR_ERROR_CORRUPT, Name + ": negative sparse byte offset");
        uint64_t IStride = 0, VStride = 0;
        const uint64_t N = uint64_t(S.count);
        const uint8_t* IP = ViewBytes(M, S.indices.bufferView, uint64_t(S.indices.byteOffset), N,
                                      uint64_t(ComponentBytes(IT)), IStride, Name + " sparse indices");
        const uint8_t* VP =
            ViewBytes(M, S.values.bufferView, uint64_t(S.values.byteOffset), N, Elem, VStride, Name + " sparse values");
        // Sparse index and value views are tightly packed (no byteStride allowed there).
        IStride = uint64_t(ComponentBytes(IT));
        VStride = Elem;
        for (uint64_t I = 0; I < N; ++I)
        {
            uint64_t Target = uint64_t(ReadComponent(IP + IStride * I, IT, false));
            if (Target >= Count)
                Throw(SBR_ERROR_CORRUPT, Name + ": sparse index " + std::to_string(Target) + " out of range (count " +
                                             std::to_string(Count) + ")");
            for (int C = 0; C < NC; ++C)
                Out.V[size_t(Target) * size_t(NC) + size_t(C)] =
                    ReadComponent(VP + VStride * I + uint64_t(CB) * uint64_t(C), A.componentType, A.normalized);
        }
    }
}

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

struct Loader
{
    const tinygltf::Model& G;
    const LoadLimits& Lim;
    Mesh& Out;
    std::map<int, std::shared_ptr<Decoded>> Cache;
    std::map<int, uint32_t> MaterialOf; // glTF material -> Out.Materials
    std::map<int, int> TextureOf;       // glTF image -> Out.Textures (-1: none)
    std::vector<int> MaterialTexCoord;  // per Out.Materials entry
    // Per Out.Materials entry: the base colour texture's KHR_texture_transform as the affine map
    // uv' = (M[0] u + M[1] v + M[2], M[3] u + M[4] v + M[5]) (identity without one).
    std::vector<std::array<double, 6>> MaterialUVMap;

    std::shared_ptr<Decoded> Get(int Index, const std::string& What)
    {
        auto It = Cache.find(Index);
        if (It != Cache.end()) return It->second;
        auto D = std::make_shared<Decoded>();
        DecodeAccessor(G, Index, *D, What);
        Cache.emplace(Index, D);
        return D;
    }

    int ImageTexture(int TexIndex, const std::string& What)
    {
        if (TexIndex < 0 || size_t(TexIndex) >= G.textures.size())
            Throw(SBR_ERROR_CORRUPT, What + ": texture " + std::to_string(TexIndex) + " does not exist");
        const tinygltf::Texture& T = G.textures[size_t(TexIndex)];
        if (T.source < 0)
        {
            // Only an extension (KTX2, WebP, ...) names the image: nothing core we could decode.
            Throw(SBR_ERROR_UNSUPPORTED, What + ": texture " + std::to_string(TexIndex) + " has no PNG/JPEG source");
        }
        if (size_t(T.source) >= G.images.size())
            Throw(SBR_ERROR_CORRUPT, What + ": image " + std::to_string(T.source) + " does not exist");
        auto Key = TexIndex;
        auto It = TextureOf.find(Key);
        if (It != TextureOf.end()) return It->second;
        const tinygltf::Image& Img = G.images[size_t(T.source)];
        Texture Tx;
        std::string Err;
        const std::string IName = What + ": image " + std::to_string(T.source);
        bool Ok;
        if (Img.bufferView >= 0)
        {
            uint64_t Stride = 0;
            if (size_t(Img.bufferView) >= G.bufferViews.size())
                Throw(SBR_ERROR_CORRUPT, IName + ": buffer view does not exist");
            uint64_t Len = uint64_t(G.bufferViews[size_t(Img.bufferView)].byteLength);
            const uint8_t* P = ViewBytes(G, Img.bufferView, 0, Len ? 1 : 0, Len, Stride, IName);
            Ok = DecodeImage(P, size_t(Len), Lim.MaxImageSide, Lim.MaxImagePixels, Tx, Err);
        }
        else
            Ok = DecodeImage(Img.image.data(), Img.image.size(), Lim.MaxImageSide, Lim.MaxImagePixels, Tx, Err);
        if (!Ok) Throw(SBR_ERROR_UNSUPPORTED, IName + (Img.uri.empty() ? "" : " (" + Img.uri.substr(0, 64) + ")") + ": " + Err);
        if (T.sampler >= 0)
        {
            if (size_t(T.sampler) >= G.samplers.size())
                Throw(SBR_ERROR_CORRUPT, What + ": sampler " + std::to_string(T.sampler) + " does not exist");
            const tinygltf::Sampler& S = G.samplers[size_t(T.sampler)];
            Tx.WrapS = S.wrapS;
            Tx.WrapT = S.wrapT;
            Tx.Nearest = S.magFilter == TINYGLTF_TEXTURE_FILTER_NEAREST;
        }
        Out.Textures.push_back(std::move(Tx));
        int R = int(Out.Textures.size() - 1);
        TextureOf.emplace(Key, R);
        return R;
    }

    // KHR_texture_transform: uv' = T(offset) R(rotation) S(scale) uv, and texCoord overriding
    // the set. Malformed members are ignored (the identity, as without the extension).
    static void TextureTransform(const tinygltf::Value& V, int& TexCoord, std::array<double, 6>& M)
    {
        if (!V.IsObject()) return;
        auto Num = [](const tinygltf::Value& X, double Def) {
            if (!X.IsNumber() && !X.IsInt()) return Def;
            const double D = X.GetNumberAsDouble();
            return std::isfinite(D) ? D : Def;
        };
        auto Pair = [&](const char* Key, double Def, double Out[2]) {
            Out[0] = Out[1] = Def;
            if (!V.Has(Key)) return;
            const tinygltf::Value& A = V.Get(Key);
            if (A.IsArray() && A.ArrayLen() == 2) Out[0] = Num(A.Get(0), Def), Out[1] = Num(A.Get(1), Def);
        };
        double Off[2], Sc[2];
        Pair("offset", 0, Off);
        Pair("scale", 1, Sc);
        const double Rot = V.Has("rotation") ? Num(V.Get("rotation"), 0) : 0;
        const double C = std::cos(Rot), S = std::sin(Rot);
        M = {C * Sc[0], S * Sc[1], Off[0], -S * Sc[0], C * Sc[1], Off[1]};
        if (V.Has("texCoord") && V.Get("texCoord").IsInt())
        {
            const int T = V.Get("texCoord").GetNumberAsInt();
            if (T >= 0 && T < 64) TexCoord = T;
        }
    }

    uint32_t MaterialIndex(int Mat)
    {
        auto It = MaterialOf.find(Mat);
        if (It != MaterialOf.end()) return It->second;
        Material Mt;
        int TexCoord = -1;
        std::array<double, 6> UVMap = {1, 0, 0, 0, 1, 0};
        if (Mat >= 0)
        {
            if (size_t(Mat) >= G.materials.size())
                Throw(SBR_ERROR_CORRUPT, "material " + std::to_string(Mat) + " does not exist");
            const tinygltf::Material& GM = G.materials[size_t(Mat)];
            const auto& PBR = GM.pbrMetallicRoughness;
            if (PBR.baseColorFactor.size() == 4)
                for (int I = 0; I < 4; ++I)
                {
                    double F = PBR.baseColorFactor[size_t(I)];
                    Mt.Factor[I] = std::isfinite(F) ? float(std::min(std::max(F, 0.0), 1.0)) : 1.0f;
                }
            if (Lim.WantColour && PBR.baseColorTexture.index >= 0)
            {
                Mt.Texture = ImageTexture(PBR.baseColorTexture.index, "material " + std::to_string(Mat));
                TexCoord = PBR.baseColorTexture.texCoord;
                auto X = PBR.baseColorTexture.extensions.find("KHR_texture_transform");
                if (X != PBR.baseColorTexture.extensions.end()) TextureTransform(X->second, TexCoord, UVMap);
            }
        }
        Out.Materials.push_back(Mt);
        MaterialTexCoord.push_back(TexCoord);
        MaterialUVMap.push_back(UVMap);
        uint32_t R = uint32_t(Out.Materials.size() - 1);
        MaterialOf.emplace(Mat, R);
        return R;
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
        auto Pos = Get(PosIt->second, What + " POSITION");
        if (Pos->Comps != 3) Throw(SBR_ERROR_CORRUPT, What + " POSITION: not a VEC3 accessor");
        const uint64_t NV = Pos->Count;
        for (size_t I = 0; I < Pos->V.size(); ++I)
            if (!std::isfinite(Pos->V[I]))
                Throw(SBR_ERROR_CORRUPT, What + " POSITION (accessor " + std::to_string(PosIt->second) +
                                             "): non-finite coordinate at vertex " + std::to_string(I / 3));

        const uint32_t MatIdx = MaterialIndex(P.material);
        const int TexCoord = MaterialTexCoord[MatIdx];
        const std::array<double, 6> UVMap = MaterialUVMap[MatIdx];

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
        auto Nrm = Lim.WantNormal ? Attr("NORMAL", 3, 3) : nullptr;
        auto Col = Lim.WantColour ? Attr("COLOR_0", 3, 4) : nullptr;
        std::shared_ptr<Decoded> UV;
        if (Lim.WantColour && TexCoord >= 0) UV = Attr("TEXCOORD_" + std::to_string(TexCoord), 2, 2);

        // Indices, then the triangle list.
        std::vector<uint32_t> Idx;
        if (P.indices >= 0)
        {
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
        else
        {
            Idx.resize(size_t(NV));
            for (size_t I = 0; I < Idx.size(); ++I) Idx[I] = uint32_t(I);
        }
        const size_t NI = Idx.size();
        const uint64_t NT = Mode == TINYGLTF_MODE_TRIANGLES ? NI / 3 : (NI >= 3 ? NI - 2 : 0);
        if (uint64_t(Out.Tris.size()) + NT > Lim.MaxTriangles || uint64_t(Out.Verts.size()) + NV > Lim.MaxTriangles * 3)
            Throw(SBR_ERROR_OUT_OF_MEMORY, "more than " + std::to_string(Lim.MaxTriangles) +
                                               " triangles in the scene (sbr_import_options.MaxTriangles)");
        if (NT == 0) return;

        // Vertices of this instance, in world space.
        const double Det = W[0] * (W[5] * W[10] - W[9] * W[6]) - W[4] * (W[1] * W[10] - W[9] * W[2]) +
                           W[8] * (W[1] * W[6] - W[5] * W[2]);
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
            const double* S = &Pos->V[size_t(I) * 3];
            for (int R = 0; R < 3; ++R) V.P[R] = W[size_t(R)] * S[0] + W[size_t(4 + R)] * S[1] + W[size_t(8 + R)] * S[2] + W[size_t(12 + R)];
            V.N[0] = V.N[1] = V.N[2] = 0;
            if (Nrm)
            {
                const double* N = &Nrm->V[size_t(I) * 3];
                double T[3];
                for (int R = 0; R < 3; ++R) T[R] = NM[R * 3 + 0] * N[0] + NM[R * 3 + 1] * N[1] + NM[R * 3 + 2] * N[2];
                double L = std::sqrt(T[0] * T[0] + T[1] * T[1] + T[2] * T[2]);
                if (L > 0 && std::isfinite(L))
                    for (int R = 0; R < 3; ++R) V.N[R] = float(T[R] / L);
            }
            V.UV[0] = V.UV[1] = 0;
            if (UV)
            {
                double T[2];
                for (int R = 0; R < 2; ++R)
                {
                    const double U = UV->V[size_t(I) * 2 + size_t(R)];
                    T[R] = std::isfinite(U) ? U : 0.0;
                }
                for (int R = 0; R < 2; ++R)
                {
                    const double U = UVMap[size_t(R) * 3] * T[0] + UVMap[size_t(R) * 3 + 1] * T[1] + UVMap[size_t(R) * 3 + 2];
                    V.UV[R] = std::isfinite(U) ? float(U) : 0.0f;
                }
            }
            V.C[0] = V.C[1] = V.C[2] = V.C[3] = 1;
            if (Col)
                for (int R = 0; R < Col->Comps; ++R)
                {
                    double C = Col->V[size_t(I) * size_t(Col->Comps) + size_t(R)];
                    V.C[R] = std::isfinite(C) ? float(std::min(std::max(C, 0.0), 1.0)) : 1.0f;
                }
        }
        Prim Pr;
        Pr.Material = MatIdx;
        Pr.HasNormal = Nrm != nullptr;
        Pr.HasColour = Col != nullptr;
        Pr.HasUV = UV != nullptr && Out.Materials[MatIdx].Texture >= 0;
        Pr.Flip = Det < 0;
        const uint32_t PrIdx = uint32_t(Out.Prims.size());
        Out.Prims.push_back(Pr);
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
            if (Pr.Flip) std::swap(B, C);
            Out.Tris.push_back(Tri{{Base + A, Base + B, Base + C}, PrIdx});
        }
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
        struct Item
        {
            int Node;
            Mat4 Parent;
            size_t Depth;
        };
        std::vector<Item> Stack;
        for (auto It = Roots.rbegin(); It != Roots.rend(); ++It) Stack.push_back({*It, Identity(), 0});
        while (!Stack.empty())
        {
            Item I = Stack.back();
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

    tinygltf::Model Model;
    tinygltf::TinyGLTF Parser;
    Parser.SetImageLoader(KeepImageBytes, nullptr);
    std::string Err, Warn;
    bool Glb = Bytes.size() >= 4 && std::memcmp(Bytes.data(), "glTF", 4) == 0;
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
        Ok = Parser.LoadBinaryFromMemory(&Model, &Err, &Warn, Bytes.data(), unsigned(Bytes.size()), Dir);
    else
        Ok = Parser.LoadASCIIFromString(&Model, &Err, &Warn, reinterpret_cast<const char*>(Bytes.data()),
                                        unsigned(Bytes.size()), Dir);
    if (!Ok)
    {
        // tinygltf catches every std::exception of its JSON parse and returns what() as the
        // error: an allocation failure there is out of memory, not a malformed file (nlohmann's
        // own parse errors read "[json.exception...]").
        if (Err.find("std::bad_alloc") != std::string::npos)
            return Fail(SBR_ERROR_OUT_OF_MEMORY, "%s: %s: out of memory while parsing the glTF JSON", Function, Path);
        std::string Why = Trim(Err.empty() ? std::string("unknown parse error") : Err);
        bool Missing = Why.find("File not found") != std::string::npos || Why.find("Failed to load external") != std::string::npos;
        return Fail(Missing ? SBR_ERROR_IO : SBR_ERROR_CORRUPT, "%s: %s: %s%s", Function, Path,
                    Glb ? "invalid glTF binary: " : "invalid glTF: ", Why.c_str());
    }
    Bytes.clear();
    Bytes.shrink_to_fit();
    try
    {
        Loader L{Model, Limits, Out, {}, {}, {}, {}, {}};
        L.Run();
    }
    catch (const LoadError& E)
    {
        return Fail(E.Code, "%s: %s: %s", Function, Path, E.Why.c_str());
    }
    return SBR_OK;
}

} // namespace import
} // namespace sbr
