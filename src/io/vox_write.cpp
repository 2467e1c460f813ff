// MagicaVoxel .vox export: the tree's finest voxels in 256^3 tiles, one model per tile placed by
// the nTRN/nGRP/nSHP scene graph, a palette of at most 255 colours, and the scene's world origin
// and voxel size in an SBRG chunk (which MagicaVoxel skips as an unknown chunk).
#include "core/error.h"
#include "io/io_internal.h"

#include <algorithm>
#include <array>
#include <map>
#include <string>
#include <vector>

namespace sbr {
namespace io {
namespace {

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

// A finest voxel of one tile: packed local x, y, z (MagicaVoxel axes) and its colour (after
// BuildPalette: its palette index).
struct Vox
{
    uint32_t Local, Colour;
};

// The tiling of the scene's grid: N voxels a side, Tiles tiles of Side voxels a side.
struct Tiling
{
    int32_t N, Side, Tiles;
};

// Every finest voxel of the scene, by tile: its colour, or with Material >= 0 the value of that
// channel (a palette index).
std::vector<std::vector<Vox>> CollectTiles(const sbr_svo& S, const Tiling& G, int Material)
{
    const int32_t N = G.N, Side = G.Side, Tiles = G.Tiles;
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
            if (Material >= 0)
            {
                ChannelValue V;
                ReadChannelValue(S, uint32_t(Material), It.R.Blk, S.RecordIndex(It.R, Oct), V);
                Colour = V.Bytes[0];
            }
            else if (S.HasColour)
                ReadAttr(S, It.R, Oct, Colour, Nrm);
            for (int32_t K = Z; K < Z + H; ++K)
                for (int32_t J = Y; J < Y + H; ++J)
                    for (int32_t I = X; I < X + H; ++I)
                    {
                        // Sabre (x, y, z) is MagicaVoxel (x, N - 1 - z, y) over the whole grid.
                        int32_t Mx = I, My = N - 1 - K, Mz = J;
                        size_t T = (size_t(Mz / Side) * Tiles + size_t(My / Side)) * Tiles + size_t(Mx / Side);
                        uint32_t L = uint32_t(Mx % Side) | uint32_t(My % Side) << 8 | uint32_t(Mz % Side) << 16;
                        ByTile[T].push_back({L, Material >= 0 ? Colour : Colour | 0xFF000000u});
                    }
        }
    }
    return ByTile;
}

// Palette: exact for up to 255 colours, else the mean of buckets of ever coarser colours, taken
// over the linear colours and then encoded to sRGB, as MagicaVoxel shows palettes. Replaces each
// voxel's colour by its palette index.
std::array<uint32_t, 256> BuildPalette(std::vector<std::vector<Vox>>& ByTile)
{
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
            Palette[I - 1] = LinearToPalette(C);
        }
    }
    return Palette;
}

// The palette of a scene's "material" channel: colour index k is palette entry k's albedo,
// encoded to sRGB (the file's last entry, which no colour index names, is left 0).
std::array<uint32_t, 256> MaterialPalette(const sbr_svo& S)
{
    std::array<uint32_t, 256> Palette{};
    const sbr_palette_entry* P = PaletteOf(S);
    for (uint32_t K = 1; K < SBR_PALETTE_SIZE; ++K) Palette[K - 1] = SBR_PackColour(SBR_ColourToSRGB(P[K].Albedo));
    return Palette;
}

// The file image: a SIZE and XYZI model per tile, the scene graph placing them, the palette.
std::vector<uint8_t> EncodeVox(const std::vector<std::vector<Vox>>& ByTile, const std::array<uint32_t, 256>& Palette,
                               const Tiling& G, const sbr_svo& S)
{
    const int32_t N = G.N, Side = G.Side, Tiles = G.Tiles;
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
    // SBRG: world = Origin + v * VoxelSize for the Sabre voxel v that MagicaVoxel voxel space maps
    // to (import's axis mapping), which for this file is the scene's own voxel coordinate.
    C = O.Begin(kVoxGridChunk);
    for (double V : {S.Origin.X, S.Origin.Y, S.Origin.Z, S.VoxelSize})
    {
        uint8_t T[8];
        PutF64(T, V);
        O.B.insert(O.B.end(), T, T + 8);
    }
    O.End(C);
    Put32(O.B.data() + Main + 4, uint32_t(O.B.size() - MainStart)); // MAIN: no content, children
    return std::move(O.B);
}

sbr_result ExportVox(const char* Fn, const sbr_svo& S, const char* Path)
{
    if (S.MaxDepth > 11)
        return Fail(SBR_ERROR_UNSUPPORTED, "%s: depth %u is above 11 (MagicaVoxel scenes span at most 2048 voxels)", Fn,
                    S.MaxDepth);
    if (sbr_result R = CheckSceneValid(Fn, &S, "the scene is invalid, nothing written")) return R;
    Tiling G;
    G.N = 1 << S.MaxDepth;
    G.Side = std::min(G.N, kVoxMaxModelSide);
    G.Tiles = G.N / G.Side;
    // A "material" channel (u8 x 1 by its declaration rules) is written as the colour indices.
    const int Material = S.Channels ? FindChannel(S.Channels->Table, "material") : -1;
    std::vector<std::vector<Vox>> ByTile = CollectTiles(S, G, Material);
    const std::array<uint32_t, 256> Palette = Material >= 0 ? MaterialPalette(S) : BuildPalette(ByTile);
    const std::vector<uint8_t> Image = EncodeVox(ByTile, Palette, G, S);
    AtomicFile F;
    if (sbr_result R = F.Open(Fn, Path)) return R;
    if (sbr_result R = F.Write(Image.data(), Image.size())) return R;
    return F.Commit(true);
}

} // namespace
} // namespace io
} // namespace sbr

extern "C" {

SBR_API sbr_result SBR_ExportVoxFile(const sbr_svo* Scene, const char* Path, const sbr_vox_options* Options)
{
    const char* Fn = "SBR_ExportVoxFile";
    (void)Options;
    return sbr::Guard(Fn, [&]() -> sbr_result {
        if (!Scene || !Path) return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: %s is NULL", Fn, !Scene ? "Scene" : "Path");
        return sbr::io::ExportVox(Fn, *Scene, Path);
    });
}

} // extern "C"
