// The "material" channel of the importers (design step 7): glTF material indices voxel by voxel
// against a reference built from the exact triangle-box test and summed triangle areas, the
// palette from the glTF materials, .vox colour indices and palette through import, export and
// import again, and the refusals.
#include "import/import.h"
#include "sabre/sabre.h"
#include "test_scenes.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <vector>

namespace {

using sbr_test::SceneHandle;

std::string TempPath(const std::string& Name) { return sbr_test::OutputFile(Name); }

// One triangle of the test meshes, with its primitive's material (-1: none).
struct Triangle
{
    float P[3][3];
    int Material;
};

// A .gltf (one data URI) with one primitive per triangle, each with its material, and Materials
// glTF materials: material i has base colour factor (i/M, 1 - i/M, 0.25), roughness (i+1)/(M+2),
// metalness i/M and emission (0, 0, i/M) (M = max(1, Materials - 1)).
std::string MaterialGltf(const std::vector<Triangle>& Tris, int Materials)
{
    std::vector<uint8_t> Buf;
    for (const Triangle& T : Tris)
    {
        const uint8_t* P = reinterpret_cast<const uint8_t*>(T.P);
        Buf.insert(Buf.end(), P, P + sizeof T.P);
    }
    std::string Prims, Views, Accessors;
    for (size_t I = 0; I < Tris.size(); ++I)
    {
        const std::string S = std::to_string(I);
        if (I) Prims += ",", Views += ",", Accessors += ",";
        Prims += "{\"attributes\":{\"POSITION\":" + S + "}" +
                 (Tris[I].Material >= 0 ? ",\"material\":" + std::to_string(Tris[I].Material) : std::string()) + "}";
        Views += "{\"buffer\":0,\"byteOffset\":" + std::to_string(I * 36) + ",\"byteLength\":36}";
        Accessors += "{\"bufferView\":" + S + ",\"componentType\":5126,\"type\":\"VEC3\",\"count\":3}";
    }
    std::string Mats;
    const double M = std::max(1, Materials - 1);
    for (int I = 0; I < Materials; ++I)
    {
        const double F = I / M;
        char B[300];
        std::snprintf(B, sizeof B,
                      "%s{\"pbrMetallicRoughness\":{\"baseColorFactor\":[%.9g,%.9g,0.25,1],\"roughnessFactor\":%.9g,"
                      "\"metallicFactor\":%.9g},\"emissiveFactor\":[0,0,%.9g]}",
                      I ? "," : "", F, 1 - F, (I + 1) / (M + 2), F, F);
        Mats += B;
    }
    std::string J = "{\"asset\":{\"version\":\"2.0\"},\"scene\":0,\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0}],";
    J += "\"meshes\":[{\"primitives\":[" + Prims + "]}],";
    if (Materials) J += "\"materials\":[" + Mats + "],";
    J += "\"buffers\":[{\"byteLength\":" + std::to_string(Buf.size()) +
         ",\"uri\":\"data:application/octet-stream;base64," + sbr_test::Base64(Buf) + "\"}],";
    J += "\"bufferViews\":[" + Views + "],\"accessors\":[" + Accessors + "]}";
    return J;
}

// Axis-aligned right triangles with corners on a half-voxel lattice of [0, 16]^3 (so every area,
// at every power-of-two voxel size, is exact in float and in double), materials from 0..Materials-1,
// plus two triangles that make the bounding box [0, 16]^3 (the grid: voxel size 16 / 2^D, origin 0).
std::vector<Triangle> RandomTriangles(uint32_t Seed, int Count, int Materials, float Lo = 0, float Hi = 16)
{
    std::mt19937 R(Seed);
    auto Half = [&](float A, float B) { return float(std::uniform_int_distribution<int>(int(2 * A), int(2 * B))(R)) / 2; };
    std::vector<Triangle> T;
    T.push_back({{{0, 0, 0}, {3, 0, 0}, {0, 3, 0}}, 0});
    T.push_back({{{16, 16, 16}, {13, 16, 16}, {16, 13, 16}}, Materials - 1});
    while (int(T.size()) < Count + 2)
    {
        const int Axis = std::uniform_int_distribution<int>(0, 2)(R);
        const int U = (Axis + 1) % 3, V = (Axis + 2) % 3;
        Triangle Tr{};
        const float C = Half(Lo, Hi), U0 = Half(Lo, Hi - 1), V0 = Half(Lo, Hi - 1);
        const float A = Half(0.5f, Hi - U0), B = Half(0.5f, Hi - V0);
        for (int K = 0; K < 3; ++K) Tr.P[K][Axis] = C;
        Tr.P[0][U] = U0, Tr.P[0][V] = V0;
        Tr.P[1][U] = U0 + A, Tr.P[1][V] = V0;
        Tr.P[2][U] = U0, Tr.P[2][V] = V0 + B;
        Tr.Material = std::uniform_int_distribution<int>(0, Materials - 1)(R);
        T.push_back(Tr);
        // Now and then the same triangle again with the next material first (a tie in every
        // voxel the pair alone touches, which the smaller index wins).
        if (std::uniform_int_distribution<int>(0, 5)(R) == 0 && Materials > 1)
        {
            const int Other = (Tr.Material + 1) % Materials;
            T.back().Material = std::max(Tr.Material, Other);
            Tr.Material = std::min(Tr.Material, Other);
            T.push_back(Tr);
        }
    }
    return T;
}

// The reference: per voxel of the 2^D grid over [0, 16]^3, the summed areas (in voxel units, in
// double) of the triangles that touch its closed box by TriangleBoxOverlap, per material value
// (the default material takes Materials); -1 where no triangle touches.
std::vector<int> ReferenceMaterials(const std::vector<Triangle>& Tris, int Materials, uint32_t D)
{
    const int N = 1 << D;
    const double Scale = N / 16.0;
    std::vector<std::map<int, double>> Sums(size_t(N) * N * N);
    for (const Triangle& T : Tris)
    {
        double G[3][3];
        int Lo[3], Hi[3];
        for (int K = 0; K < 3; ++K)
        {
            double Mn = 1e30, Mx = -1e30;
            for (int V = 0; V < 3; ++V)
            {
                G[V][K] = double(T.P[V][K]) * Scale;
                Mn = std::min(Mn, G[V][K]), Mx = std::max(Mx, G[V][K]);
            }
            Lo[K] = std::max(0, int(std::floor(Mn)) - 1);
            Hi[K] = std::min(N - 1, int(std::floor(Mx)) + 1);
        }
        const double E0[3] = {G[1][0] - G[0][0], G[1][1] - G[0][1], G[1][2] - G[0][2]};
        const double E1[3] = {G[2][0] - G[0][0], G[2][1] - G[0][1], G[2][2] - G[0][2]};
        const double Cx = E0[1] * E1[2] - E0[2] * E1[1], Cy = E0[2] * E1[0] - E0[0] * E1[2], Cz = E0[0] * E1[1] - E0[1] * E1[0];
        const double Area = 0.5 * std::sqrt(Cx * Cx + Cy * Cy + Cz * Cz);
        const int Value = T.Material >= 0 ? T.Material : Materials;
        for (int Z = Lo[2]; Z <= Hi[2]; ++Z)
            for (int Y = Lo[1]; Y <= Hi[1]; ++Y)
                for (int X = Lo[0]; X <= Hi[0]; ++X)
                {
                    const double Box[3] = {double(X), double(Y), double(Z)};
                    if (sbr::import::TriangleBoxOverlap(G[0], G[1], G[2], Box, 1.0))
                        Sums[(size_t(Z) * N + size_t(Y)) * N + size_t(X)][Value] += Area;
                }
    }
    std::vector<int> Out(Sums.size(), -1);
    for (size_t I = 0; I < Sums.size(); ++I)
    {
        double Best = -1;
        for (const auto& KV : Sums[I]) // increasing value: a tie keeps the smaller
            if (KV.second > Best) Best = KV.second, Out[I] = KV.first;
    }
    return Out;
}

sbr_result Import(const std::string& Name, const std::string& Text, uint32_t D, uint32_t Flags, SceneHandle& S)
{
    const std::string P = TempPath(Name);
    std::ofstream(P, std::ios::binary) << Text;
    sbr_import_options O{};
    O.Flags = Flags;
    return SBR_ImportGLBFile(P.c_str(), D, &O, &S.S);
}

uint32_t MaterialChannel(const sbr_svo* S)
{
    uint32_t C = 0;
    EXPECT_EQ(SBR_FindChannel(S, "material", &C), SBR_OK) << SBR_GetLastError();
    sbr_channel_info I{};
    EXPECT_EQ(SBR_GetChannelInfo(S, C, &I), SBR_OK);
    EXPECT_EQ(I.Type, SBR_CHANNEL_U8);
    EXPECT_EQ(I.Components, 1u);
    EXPECT_EQ(I.Reduction, SBR_REDUCE_MODE);
    return C;
}

// Every voxel of S against the reference: occupied exactly where a triangle touches, with its
// material. Z values listed in Slices only (all when empty).
void ExpectMaterials(const sbr_svo* S, const std::vector<int>& Ref, uint32_t D, const std::vector<int>& Slices = {})
{
    const int N = 1 << D;
    const uint32_t C = MaterialChannel(S);
    sbr_scene_info Info{};
    ASSERT_EQ(SBR_GetSceneInfo(S, &Info), SBR_OK);
    std::vector<sbr_value> V(Info.ChannelCount);
    size_t Bad = 0, Occupied = 0;
    std::vector<int> Zs = Slices;
    if (Zs.empty())
        for (int Z = 0; Z < N; ++Z) Zs.push_back(Z);
    for (int Z : Zs)
        for (int Y = 0; Y < N; ++Y)
            for (int X = 0; X < N; ++X)
            {
                sbr_voxel_info VI{};
                ASSERT_EQ(SBR_QueryVoxelValues(S, sbr_ivec3{X, Y, Z}, &VI, V.data(), Info.ChannelCount), SBR_OK);
                const int Want = Ref[(size_t(Z) * N + size_t(Y)) * N + size_t(X)];
                const int Got = VI.Occupied ? int(V[C].U8[0]) : -1;
                Occupied += VI.Occupied ? 1 : 0;
                if (Got != Want && Bad++ < 10)
                    ADD_FAILURE() << "voxel (" << X << ", " << Y << ", " << Z << "): material " << Got << ", reference " << Want;
            }
    EXPECT_EQ(Bad, 0u);
    EXPECT_GT(Occupied, 0u);
}

} // namespace

// Two materials: the listed build (depth 4) and the streamed one (depth 6), with and without colours.
TEST(MaterialImport, TwoMaterialsMatchTheAreaReference)
{
    const std::vector<Triangle> T = RandomTriangles(7, 60, 2);
    const std::string J = MaterialGltf(T, 2);
    for (uint32_t D : {4u, 6u})
        for (uint32_t Extra : {0u, uint32_t(SBR_IMPORT_NO_COLOUR | SBR_IMPORT_NO_NORMAL)})
        {
            SCOPED_TRACE("depth " + std::to_string(D) + " flags " + std::to_string(Extra));
            SceneHandle S;
            ASSERT_EQ(Import("two_materials.gltf", J, D, SBR_IMPORT_MATERIAL | Extra, S), SBR_OK) << SBR_GetLastError();
            sbr_scene_info I{};
            ASSERT_EQ(SBR_GetSceneInfo(S.S, &I), SBR_OK);
            EXPECT_EQ(I.VoxelSize, 16.0 / (1 << D));
            EXPECT_EQ(I.Origin.X, 0.0);
            EXPECT_EQ(I.ChannelCount, Extra ? 1u : 3u);
            ExpectMaterials(S.S, ReferenceMaterials(T, 2, D), D);
            EXPECT_EQ(SBR_ValidateScene(S.S), SBR_OK) << SBR_GetLastError();
        }
}

// Seven materials crowded into a small region (voxels that meet more than four of them), and
// primitives without a material (the default material: index 7).
TEST(MaterialImport, ManyMaterialsPerVoxelMatchTheAreaReference)
{
    std::vector<Triangle> T = RandomTriangles(11, 150, 7, 5, 9);
    for (size_t I = 2; I < T.size(); I += 9) T[I].Material = -1;
    const std::string J = MaterialGltf(T, 7);
    for (uint32_t D : {5u, 6u})
    {
        SCOPED_TRACE("depth " + std::to_string(D));
        SceneHandle S;
        ASSERT_EQ(Import("many_materials.gltf", J, D, SBR_IMPORT_MATERIAL, S), SBR_OK) << SBR_GetLastError();
        const std::vector<int> Ref = ReferenceMaterials(T, 7, D);
        ExpectMaterials(S.S, Ref, D);
        EXPECT_NE(std::find(Ref.begin(), Ref.end(), 7), Ref.end()) << "the default material wins somewhere";
    }
}

// The palette: entry i from glTF material i (factors as written), then the default material.
TEST(MaterialImport, PaletteFromTheMaterials)
{
    const std::vector<Triangle> T = RandomTriangles(3, 10, 5);
    SceneHandle S;
    ASSERT_EQ(Import("palette_materials.gltf", MaterialGltf(T, 5), 4, SBR_IMPORT_MATERIAL, S), SBR_OK) << SBR_GetLastError();
    sbr_palette_entry P[SBR_PALETTE_SIZE];
    ASSERT_EQ(SBR_GetPalette(S.S, 0, SBR_PALETTE_SIZE, P), SBR_OK);
    for (int I = 0; I < 5; ++I)
    {
        const double F = I / 4.0;
        EXPECT_FLOAT_EQ(P[I].Albedo.X, float(F)) << I;
        EXPECT_FLOAT_EQ(P[I].Albedo.Y, float(1 - F)) << I;
        EXPECT_FLOAT_EQ(P[I].Albedo.Z, 0.25f) << I;
        EXPECT_FLOAT_EQ(P[I].Roughness, float((I + 1) / 6.0)) << I;
        EXPECT_FLOAT_EQ(P[I].Metalness, float(F)) << I;
        EXPECT_FLOAT_EQ(P[I].Emission.Z, float(F)) << I;
        EXPECT_EQ(P[I].Emission.X, 0.0f);
    }
    // The default material (glTF's: white, metallic 1, roughness 1, no emission), then the
    // library's default entries.
    EXPECT_EQ(P[5].Albedo.X, 1.0f);
    EXPECT_EQ(P[5].Metalness, 1.0f);
    EXPECT_EQ(P[5].Roughness, 1.0f);
    sbr_palette_entry Def[SBR_PALETTE_SIZE];
    SceneHandle Plain;
    ASSERT_EQ(Import("palette_plain.gltf", MaterialGltf(T, 5), 4, 0, Plain), SBR_OK);
    ASSERT_EQ(SBR_GetPalette(Plain.S, 0, SBR_PALETTE_SIZE, Def), SBR_OK);
    EXPECT_EQ(std::memcmp(&P[6], &Def[6], sizeof(sbr_palette_entry) * (SBR_PALETTE_SIZE - 6)), 0);
    uint32_t C = 0;
    EXPECT_NE(SBR_FindChannel(Plain.S, "material", &C), SBR_OK) << "no channel without the flag";
    // The material scene's colours are those of the scene without the flag.
    sbr_scene_stats A{}, B{};
    ASSERT_EQ(SBR_GetSceneStats(S.S, &A), SBR_OK);
    ASSERT_EQ(SBR_GetSceneStats(Plain.S, &B), SBR_OK);
    EXPECT_EQ(A.Voxels, B.Voxels);
    for (int Z = 0; Z < 16; Z += 3)
        for (int Y = 0; Y < 16; ++Y)
            for (int X = 0; X < 16; ++X)
            {
                sbr_voxel_info VA{}, VB{};
                ASSERT_EQ(SBR_QueryVoxel(S.S, sbr_ivec3{X, Y, Z}, &VA), SBR_OK);
                ASSERT_EQ(SBR_QueryVoxel(Plain.S, sbr_ivec3{X, Y, Z}, &VB), SBR_OK);
                ASSERT_EQ(VA.Occupied, VB.Occupied);
                ASSERT_EQ(VA.Colour, VB.Colour);
                ASSERT_EQ(std::memcmp(&VA.Normal, &VB.Normal, sizeof VA.Normal), 0);
            }
}

// A closed box, solid: the inside takes the material of the bottom face (the crossing below every
// inside voxel), the surface follows the area reference; depth 7 has bricks wholly inside
// (coarse cells).
TEST(MaterialImport, SolidInsideTakesTheMaterialBelow)
{
    // The faces of [0, 16]^3, two triangles each; face k has material k (the bottom, z = 0, is 4).
    const float L = 0, H = 16;
    const float Q[6][4][3] = {{{L, L, L}, {L, H, L}, {L, H, H}, {L, L, H}}, {{H, L, L}, {H, L, H}, {H, H, H}, {H, H, L}},
                              {{L, L, L}, {L, L, H}, {H, L, H}, {H, L, L}}, {{L, H, L}, {H, H, L}, {H, H, H}, {L, H, H}},
                              {{L, L, L}, {H, L, L}, {H, H, L}, {L, H, L}}, {{L, L, H}, {L, H, H}, {H, H, H}, {H, L, H}}};
    std::vector<Triangle> T;
    for (int F = 0; F < 6; ++F)
        for (int Tri = 0; Tri < 2; ++Tri)
        {
            Triangle Tr{};
            const int Corner[2][3] = {{0, 1, 2}, {0, 2, 3}};
            for (int V = 0; V < 3; ++V)
                for (int K = 0; K < 3; ++K) Tr.P[V][K] = Q[F][Corner[Tri][V]][K];
            Tr.Material = F;
            T.push_back(Tr);
        }
    for (uint32_t D : {4u, 7u})
    {
        SCOPED_TRACE("depth " + std::to_string(D));
        SceneHandle S;
        ASSERT_EQ(Import("solid_box.gltf", MaterialGltf(T, 6), D, SBR_IMPORT_MATERIAL | SBR_IMPORT_SOLID, S), SBR_OK)
            << SBR_GetLastError();
        std::vector<int> Ref = ReferenceMaterials(T, 6, D);
        const int N = 1 << D;
        for (int Z = 0; Z < N; ++Z)
            for (int Y = 0; Y < N; ++Y)
                for (int X = 0; X < N; ++X)
                {
                    int& R = Ref[(size_t(Z) * N + size_t(Y)) * N + size_t(X)];
                    if (R < 0) R = 4;
                }
        const std::vector<int> Slices = D == 4 ? std::vector<int>{} : std::vector<int>{0, 1, 2, 40, 63, 64, 100, 126, 127};
        ExpectMaterials(S.S, Ref, D, Slices);
        EXPECT_EQ(SBR_ValidateScene(S.S), SBR_OK) << SBR_GetLastError();
    }
}

// A material index past 255 (the channel is u8) is refused, naming it; 255 itself is fine.
TEST(MaterialImport, IndexPast255IsRefused)
{
    std::vector<Triangle> T = RandomTriangles(5, 4, 1);
    for (Triangle& Tr : T) Tr.Material = 0;
    T[3].Material = 256;
    SceneHandle S;
    EXPECT_EQ(Import("material256.gltf", MaterialGltf(T, 257), 4, SBR_IMPORT_MATERIAL, S), SBR_ERROR_UNSUPPORTED);
    EXPECT_EQ(S.S, nullptr);
    const std::string M = SBR_GetLastError();
    EXPECT_NE(M.find("material 256"), std::string::npos) << M;
    EXPECT_NE(M.find("0..255"), std::string::npos) << M;
    EXPECT_NE(M.find("material256.gltf"), std::string::npos) << M;
    // The same file without the flag imports (no channel, no limit).
    SceneHandle Plain;
    EXPECT_EQ(Import("material256.gltf", MaterialGltf(T, 257), 4, 0, Plain), SBR_OK) << SBR_GetLastError();
    // A primitive without a material in a file of 256: the default material would be 256.
    T[3].Material = -1;
    SceneHandle S2;
    EXPECT_EQ(Import("material_default256.gltf", MaterialGltf(T, 256), 4, SBR_IMPORT_MATERIAL, S2), SBR_ERROR_UNSUPPORTED);
    EXPECT_NE(std::string(SBR_GetLastError()).find("default material"), std::string::npos) << SBR_GetLastError();
    // Index 255 of 256 materials: accepted, and the palette is the 256 materials' (no default entry).
    T[3].Material = 255;
    SceneHandle S3;
    ASSERT_EQ(Import("material255.gltf", MaterialGltf(T, 256), 4, SBR_IMPORT_MATERIAL, S3), SBR_OK) << SBR_GetLastError();
    const std::vector<int> Ref = ReferenceMaterials(T, 256, 4);
    EXPECT_NE(std::find(Ref.begin(), Ref.end(), 255), Ref.end());
    ExpectMaterials(S3.S, Ref, 4);
    sbr_palette_entry P{};
    ASSERT_EQ(SBR_GetPalette(S3.S, 255, 1, &P), SBR_OK);
    EXPECT_FLOAT_EQ(P.Albedo.X, 1.0f);
    EXPECT_FLOAT_EQ(P.Albedo.Y, 0.0f);
}

// ---- .vox ------------------------------------------------------------------------------------------
namespace {

void Put32(std::vector<uint8_t>& B, uint32_t V)
{
    for (int I = 0; I < 4; ++I) B.push_back(uint8_t(V >> (8 * I)));
}
void Chunk(std::vector<uint8_t>& B, const char* Id, const std::vector<uint8_t>& Content)
{
    B.insert(B.end(), Id, Id + 4);
    Put32(B, uint32_t(Content.size()));
    Put32(B, 0);
    B.insert(B.end(), Content.begin(), Content.end());
}

// A MagicaVoxel file of one Side^3 model (no scene graph): Voxels as (x, y, z, colour index), and
// an RGBA chunk of PaletteBytes bytes (1024 in a good file).
std::vector<uint8_t> VoxFile(int Side, const std::vector<std::array<uint8_t, 4>>& Voxels, const std::vector<uint32_t>& Rgba,
                             size_t PaletteBytes = 1024)
{
    std::vector<uint8_t> Size, Xyzi, Pal, Children;
    for (int I = 0; I < 3; ++I) Put32(Size, uint32_t(Side));
    Put32(Xyzi, uint32_t(Voxels.size()));
    for (const auto& V : Voxels) Xyzi.insert(Xyzi.end(), V.begin(), V.end());
    for (uint32_t C : Rgba) Put32(Pal, C);
    Pal.resize(PaletteBytes);
    Chunk(Children, "SIZE", Size);
    Chunk(Children, "XYZI", Xyzi);
    Chunk(Children, "RGBA", Pal);
    std::vector<uint8_t> F = {'V', 'O', 'X', ' '};
    Put32(F, 150);
    F.insert(F.end(), {'M', 'A', 'I', 'N'});
    Put32(F, 0);
    Put32(F, uint32_t(Children.size()));
    F.insert(F.end(), Children.begin(), Children.end());
    return F;
}

void WriteBytes(const std::string& P, const std::vector<uint8_t>& B)
{
    std::ofstream(P, std::ios::binary).write(reinterpret_cast<const char*>(B.data()), std::streamsize(B.size()));
}

int SrgbByte(float Linear) { return int(std::lround(SBR_ColourToSRGB(sbrv3{Linear, 0, 0}).X * 255.0)); }

} // namespace

// Import with Material, export, import again: every voxel's material equal, and the palette's
// albedo within 1 of each sRGB byte of the file's palette (and of each other).
TEST(MaterialVox, PaletteRoundTrip)
{
    const int Side = 32;
    std::mt19937 R(17);
    std::vector<std::array<uint8_t, 4>> Voxels;
    std::map<std::array<int, 3>, int> Want; // Sabre voxel -> colour index
    for (int I = 0; I < 3000; ++I)
    {
        std::array<uint8_t, 4> V;
        for (int K = 0; K < 3; ++K) V[size_t(K)] = uint8_t(R() % Side);
        V[3] = uint8_t(1 + R() % 255);
        // MagicaVoxel (x, y, z) of a lone model is Sabre (x, z, Side - 1 - y).
        if (!Want.emplace(std::array<int, 3>{V[0], V[2], Side - 1 - V[1]}, V[3]).second) continue;
        Voxels.push_back(V);
    }
    Want[{0, 0, Side - 1}] = 1; // the corners, so that the grid is the model's
    Voxels.push_back({0, 0, 0, 1});
    Want[{Side - 1, Side - 1, 0}] = 255;
    Voxels.push_back({uint8_t(Side - 1), uint8_t(Side - 1), uint8_t(Side - 1), 255});
    std::vector<uint32_t> Rgba(256);
    for (uint32_t& C : Rgba) C = R() | 0xFF000000u;
    const std::string In = TempPath("material_in.vox"), Out = TempPath("material_out.vox");
    WriteBytes(In, VoxFile(Side, Voxels, Rgba));

    sbr_vox_options O{};
    O.Material = 1;
    SceneHandle A;
    ASSERT_EQ(SBR_ImportVoxFile(In.c_str(), &O, &A.S), SBR_OK) << SBR_GetLastError();
    const uint32_t CA = MaterialChannel(A.S);
    sbr_scene_info IA{};
    ASSERT_EQ(SBR_GetSceneInfo(A.S, &IA), SBR_OK);
    ASSERT_EQ(IA.MaxDepth, 5u);
    std::vector<sbr_value> V(IA.ChannelCount);
    size_t Occupied = 0;
    for (int Z = 0; Z < Side; ++Z)
        for (int Y = 0; Y < Side; ++Y)
            for (int X = 0; X < Side; ++X)
            {
                sbr_voxel_info VI{};
                ASSERT_EQ(SBR_QueryVoxelValues(A.S, sbr_ivec3{X, Y, Z}, &VI, V.data(), IA.ChannelCount), SBR_OK);
                auto It = Want.find({X, Y, Z});
                ASSERT_EQ(VI.Occupied != 0, It != Want.end()) << X << " " << Y << " " << Z;
                if (!VI.Occupied) continue;
                ++Occupied;
                ASSERT_EQ(int(V[CA].U8[0]), It->second) << X << " " << Y << " " << Z;
            }
    EXPECT_EQ(Occupied, Want.size());
    sbr_palette_entry PA[SBR_PALETTE_SIZE];
    ASSERT_EQ(SBR_GetPalette(A.S, 0, SBR_PALETTE_SIZE, PA), SBR_OK);
    for (int K = 1; K < 256; ++K)
    {
        const float* Al = &PA[K].Albedo.X;
        for (int C = 0; C < 3; ++C) EXPECT_LE(std::abs(SrgbByte(Al[C]) - int(Rgba[size_t(K - 1)] >> (8 * C) & 0xFF)), 1) << K;
    }

    ASSERT_EQ(SBR_ExportVoxFile(A.S, Out.c_str(), nullptr), SBR_OK) << SBR_GetLastError();
    SceneHandle B;
    ASSERT_EQ(SBR_ImportVoxFile(Out.c_str(), &O, &B.S), SBR_OK) << SBR_GetLastError();
    const uint32_t CB = MaterialChannel(B.S);
    sbr_scene_info IB{};
    ASSERT_EQ(SBR_GetSceneInfo(B.S, &IB), SBR_OK);
    ASSERT_EQ(IB.MaxDepth, IA.MaxDepth);
    std::vector<sbr_value> W(IB.ChannelCount);
    for (int Z = 0; Z < Side; ++Z)
        for (int Y = 0; Y < Side; ++Y)
            for (int X = 0; X < Side; ++X)
            {
                sbr_voxel_info VA{}, VB{};
                ASSERT_EQ(SBR_QueryVoxelValues(A.S, sbr_ivec3{X, Y, Z}, &VA, V.data(), IA.ChannelCount), SBR_OK);
                ASSERT_EQ(SBR_QueryVoxelValues(B.S, sbr_ivec3{X, Y, Z}, &VB, W.data(), IB.ChannelCount), SBR_OK);
                ASSERT_EQ(VA.Occupied, VB.Occupied) << X << " " << Y << " " << Z;
                if (VA.Occupied)
                {
                    ASSERT_EQ(V[CA].U8[0], W[CB].U8[0]) << X << " " << Y << " " << Z;
                }
            }
    sbr_palette_entry PB[SBR_PALETTE_SIZE];
    ASSERT_EQ(SBR_GetPalette(B.S, 0, SBR_PALETTE_SIZE, PB), SBR_OK);
    for (int K = 1; K < 256; ++K)
    {
        const float *Aa = &PA[K].Albedo.X, *Ba = &PB[K].Albedo.X;
        for (int C = 0; C < 3; ++C)
        {
            EXPECT_LE(std::abs(SrgbByte(Aa[C]) - SrgbByte(Ba[C])), 1) << K;
            EXPECT_LE(std::abs(SrgbByte(Ba[C]) - int(Rgba[size_t(K - 1)] >> (8 * C) & 0xFF)), 1) << K;
        }
    }
    // Without Material the import has no channel and the default palette.
    SceneHandle Plain;
    ASSERT_EQ(SBR_ImportVoxFile(Out.c_str(), nullptr, &Plain.S), SBR_OK) << SBR_GetLastError();
    uint32_t C = 0;
    EXPECT_NE(SBR_FindChannel(Plain.S, "material", &C), SBR_OK);
}

// A short palette chunk is refused with its reason, with and without Material.
TEST(MaterialVox, ShortPaletteChunkIsRefused)
{
    const std::string P = TempPath("short_palette.vox");
    WriteBytes(P, VoxFile(4, {{0, 0, 0, 1}, {3, 3, 3, 2}}, std::vector<uint32_t>(256, 0xFF336699u), 1020));
    for (uint32_t M : {0u, 1u})
    {
        sbr_vox_options O{};
        O.Material = M;
        sbr_svo* S = nullptr;
        EXPECT_EQ(SBR_ImportVoxFile(P.c_str(), &O, &S), SBR_ERROR_CORRUPT);
        EXPECT_EQ(S, nullptr);
        const std::string E = SBR_GetLastError();
        EXPECT_NE(E.find("short RGBA chunk"), std::string::npos) << E;
        EXPECT_NE(E.find("short_palette.vox"), std::string::npos) << E;
    }
}
