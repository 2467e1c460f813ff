// The materials of a glTF file as the voxeliser uses them: the base colour factor and, with
// colour, the base colour texture (PNG or JPEG, decoded with the size limits), its sampler's wrap
// modes and magnification filter, its coordinate set and its KHR_texture_transform.
#include "import/gltf_internal.h"

#include <algorithm>
#include <cmath>

namespace sbr {
namespace import {
namespace gltf {
namespace {

// KHR_texture_transform: uv' = T(offset) R(rotation) S(scale) uv, and texCoord overriding
// the set. Malformed members are ignored (the identity, as without the extension).
void TextureTransform(const tinygltf::Value& V, int& TexCoord, std::array<double, 6>& M)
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

} // namespace

// The decoded base colour texture of glTF texture TexIndex, as an index into Out.Textures (decoded
// once, however many materials use it).
int MaterialTable::ImageTexture(int TexIndex, const std::string& What)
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
    {
        auto F = ImageFailures.find(T.source);
        if (Img.image.empty() && F != ImageFailures.end())
            Throw(SBR_ERROR_IO, IName + " (" + Img.uri.substr(0, 200) + "): " + F->second);
        Ok = DecodeImage(Img.image.data(), Img.image.size(), Lim.MaxImageSide, Lim.MaxImagePixels, Tx, Err);
    }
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

uint32_t MaterialTable::Index(int Mat)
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
        if ((Lim.WantColour || Lim.WantMaterial) && PBR.baseColorTexture.index >= 0)
        {
            Mt.Texture = ImageTexture(PBR.baseColorTexture.index, "material " + std::to_string(Mat));
            TexCoord = PBR.baseColorTexture.texCoord;
            auto X = PBR.baseColorTexture.extensions.find("KHR_texture_transform");
            if (X != PBR.baseColorTexture.extensions.end()) TextureTransform(X->second, TexCoord, UVMap);
        }
    }
    Mt.Source = Mat;
    Out.Materials.push_back(Mt);
    MaterialTexCoord.push_back(TexCoord);
    MaterialUVMap.push_back(UVMap);
    uint32_t R = uint32_t(Out.Materials.size() - 1);
    MaterialOf.emplace(Mat, R);
    return R;
}

namespace {

// The linear mean of a texture's RGB (8-bit sRGB texels).
void TextureMean(const Texture& T, double Out[3])
{
    double Lin[256];
    for (int I = 0; I < 256; ++I)
    {
        const double C = I / 255.0;
        Lin[I] = C <= 0.04045 ? C / 12.92 : std::pow((C + 0.055) / 1.055, 2.4);
    }
    double Sum[3] = {0, 0, 0};
    const size_t N = size_t(T.W) * size_t(T.H);
    for (size_t P = 0; P < N; ++P)
        for (int K = 0; K < 3; ++K) Sum[K] += Lin[T.RGBA[P * 4 + size_t(K)]];
    for (int K = 0; K < 3; ++K) Out[K] = N ? Sum[K] / double(N) : 1.0;
}

float Clamp01(double V) { return std::isfinite(V) ? float(std::min(std::max(V, 0.0), 1.0)) : 1.0f; }
float NonNegative(double V) { return std::isfinite(V) && V > 0 ? float(std::min(V, 3.0e38)) : 0.0f; }

} // namespace

void MaterialTable::Palette(std::vector<sbr_palette_entry>& Entries) const
{
    const size_t N = std::min<size_t>(G.materials.size(), SBR_PALETTE_SIZE);
    Entries.assign(N + (N < SBR_PALETTE_SIZE ? 1 : 0), sbr_palette_entry{});
    for (size_t I = 0; I < Entries.size(); ++I)
    {
        sbr_palette_entry& E = Entries[I];
        E.Albedo = sbrv3{1, 1, 1};
        E.Roughness = 1;
        E.Metalness = 1;
        if (I == N) continue; // the default material
        const tinygltf::Material& GM = G.materials[I];
        const auto& PBR = GM.pbrMetallicRoughness;
        double Base[3] = {1, 1, 1};
        if (PBR.baseColorFactor.size() == 4)
            for (int K = 0; K < 3; ++K) Base[K] = Clamp01(PBR.baseColorFactor[size_t(K)]);
        auto It = MaterialOf.find(int(I));
        if (It != MaterialOf.end() && Out.Materials[It->second].Texture >= 0)
        {
            double Mean[3];
            TextureMean(Out.Textures[size_t(Out.Materials[It->second].Texture)], Mean);
            for (int K = 0; K < 3; ++K) Base[K] *= Mean[K];
        }
        E.Albedo = sbrv3{Clamp01(Base[0]), Clamp01(Base[1]), Clamp01(Base[2])};
        E.Roughness = Clamp01(PBR.roughnessFactor);
        E.Metalness = Clamp01(PBR.metallicFactor);
        double Strength = 1;
        auto X = GM.extensions.find("KHR_materials_emissive_strength");
        if (X != GM.extensions.end() && X->second.IsObject() && X->second.Has("emissiveStrength"))
        {
            const tinygltf::Value& V = X->second.Get("emissiveStrength");
            if (V.IsNumber() || V.IsInt()) Strength = V.GetNumberAsDouble();
        }
        double Em[3] = {0, 0, 0};
        if (GM.emissiveFactor.size() == 3)
            for (int K = 0; K < 3; ++K) Em[K] = GM.emissiveFactor[size_t(K)] * Strength;
        E.Emission = sbrv3{NonNegative(Em[0]), NonNegative(Em[1]), NonNegative(Em[2])};
    }
}

} // namespace gltf
} // namespace import
} // namespace sbr
