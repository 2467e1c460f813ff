// Writes seed inputs into the folder given as the first argument: for fuzz_load small saved
// scenes (sphere shell with attributes, a box, a solid sphere; version 2 files with user channels of
// every type, some of their streams uniform, one with a palette, and a version 1 file: *.svo), and for fuzz_vox the
// first three exported by SBR_ExportVoxFile (*.vox). Usage: make_corpus DIR [svo|vox] (default both).
#include <sabre/sabre.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

namespace {

// Channel values of a box for the seeds with user channels: every type, varied per box except the
// last channel (one value everywhere, so its streams are stored uniform).
const sbr_channel_desc kChannels[] = {
    {"material", SBR_CHANNEL_U8, 1, SBR_REDUCE_MODE, {}}, {"flags", SBR_CHANNEL_U32, 4, SBR_REDUCE_ANY, {}},
    {"depth", SBR_CHANNEL_U16, 2, SBR_REDUCE_MIN, {}},    {"wet", SBR_CHANNEL_F16, 3, SBR_REDUCE_MEAN, {}},
    {"heat", SBR_CHANNEL_F32, 1, SBR_REDUCE_MAX, {}},     {"constant", SBR_CHANNEL_F32, 2, SBR_REDUCE_MEAN, {}},
};
constexpr uint32_t kChannelCount = sizeof(kChannels) / sizeof(kChannels[0]);
const uint32_t kIndex[kChannelCount] = {0, 1, 2, 3, 4, 5};

void ChannelValue(sbr_box B, const sbr_svo*, const void* U, sbr_value* Out)
{
    const uint32_t K = *static_cast<const uint32_t*>(U);
    const uint32_t H = uint32_t(B.Min.X * 73856093) ^ uint32_t(B.Min.Y * 19349663) ^ uint32_t(B.Min.Z * 83492791) ^ uint32_t(B.Size);
    *Out = sbr_value{};
    for (uint32_t C = 0; C < 4; ++C)
    {
        const uint32_t V = (H >> (3 * C)) & 7u;
        switch (K)
        {
        case 0: Out->U8[0] = uint8_t(V); break;
        case 1: Out->U32[C] = 1u << V; break;
        case 2: Out->U16[C & 1] = uint16_t(V * 1000); break;
        case 3: if (C < 3) Out->U16[C] = uint16_t(0x3C00u + V * 64u); break; // binary16 1.0 and up
        case 4: Out->F32[0] = float(V) * 0.5f; break;
        default: Out->F32[0] = 2.5f, Out->F32[1] = -1.0f; break;
        }
    }
}

} // namespace

int main(int Argc, char** Argv)
{
    if (Argc != 2 && Argc != 3)
    {
        std::fprintf(stderr, "usage: make_corpus DIR [svo|vox]\n");
        return 2;
    }
    const std::string Dir = Argv[1], Kinds = Argc == 3 ? Argv[2] : "svo,vox";
    const bool Svo = Kinds.find("svo") != std::string::npos, Vox = Kinds.find("vox") != std::string::npos;
    int Written = 0;
    for (uint32_t Depth : {2u, 3u, 4u})
    {
        double N = std::ldexp(1.0, int(Depth));
        sbr_sphere_params P{};
        P.Centre = {N / 2, N / 2, N / 2};
        P.Radius = 0.45 * N;
        sbr_box_params B{{0, 0, 0}, {int32_t(N) / 2, int32_t(N), 1}, {0.5f, 0.2f, 0.1f}};
        for (int Kind = 0; Kind < 3; ++Kind)
        {
            sbr_scene_desc D{};
            D.MaxDepth = Depth;
            if (Kind == 0) { D.Shape = SBR_SphereShellSampler(&P); D.Colour = SBR_SphereColourSampler(&P); D.Normal = SBR_SphereNormalSampler(&P); }
            else if (Kind == 1) { D.Shape = SBR_BoxSampler(&B); D.Colour = SBR_BoxColourSampler(&B); }
            else D.Shape = SBR_SolidSphereSampler(&P);
            sbr_svo* S = nullptr;
            if (SBR_CreateScene(&D, &S) != SBR_OK) return 1;
            const std::string Stem = Dir + "/seed_d" + std::to_string(Depth) + "_" + std::to_string(Kind);
            sbr_save_options O{};
            O.NoSync = 1;
            if (Svo && SBR_SaveScene(S, (Stem + ".svo").c_str(), &O) != SBR_OK) { std::fprintf(stderr, "%s\n", SBR_GetLastError()); return 1; }
            if (Vox && SBR_ExportVoxFile(S, (Stem + ".vox").c_str(), nullptr) != SBR_OK) { std::fprintf(stderr, "%s\n", SBR_GetLastError()); return 1; }
            SBR_DestroyScene(S);
            Written += int(Svo) + int(Vox);
        }
    }
    // Version 2 with user channels of every type (beside colour and normal with a palette, beside
    // colour, alone), and a version 1 file.
    for (uint32_t Depth : {3u, 4u})
        for (int Kind = 0; Kind < 4 && Svo; ++Kind)
        {
            const double N = std::ldexp(1.0, int(Depth));
            sbr_sphere_params P{};
            P.Centre = {N / 2, N / 2, N / 2};
            P.Radius = 0.45 * N;
            sbr_value_sampler Samplers[kChannelCount];
            for (uint32_t K = 0; K < kChannelCount; ++K) Samplers[K] = sbr_value_sampler{ChannelValue, &kIndex[K]};
            sbr_scene_desc D{};
            D.MaxDepth = Depth;
            D.Shape = Kind == 2 ? SBR_SolidSphereSampler(&P) : SBR_SphereShellSampler(&P);
            if (Kind == 0 || Kind == 1 || Kind == 3) D.Colour = SBR_SphereColourSampler(&P);
            if (Kind == 0 || Kind == 3) D.Normal = SBR_SphereNormalSampler(&P);
            if (Kind < 3)
            {
                D.Channels = kChannels;
                D.ChannelCount = kChannelCount;
                D.ChannelSamplers = Samplers;
            }
            sbr_svo* S = nullptr;
            if (SBR_CreateScene(&D, &S) != SBR_OK) { std::fprintf(stderr, "%s\n", SBR_GetLastError()); return 1; }
            if (Kind == 0) // a palette too (section 8)
            {
                const sbr_palette_entry E{{0.2f, 0.4f, 0.8f}, 0.5f, 0.25f, {1.5f, 0.0f, 0.0f}, 7u};
                if (SBR_SetPalette(S, 3, 1, &E) != SBR_OK) { std::fprintf(stderr, "%s\n", SBR_GetLastError()); return 1; }
            }
            sbr_save_options O{};
            O.NoSync = 1;
            O.Version = Kind == 3 ? 1 : 0;
            const std::string Path = Dir + "/seed_v" + std::to_string(Kind == 3 ? 1 : 2) + "_d" + std::to_string(Depth) + "_" +
                                     std::to_string(Kind) + ".svo";
            if (SBR_SaveScene(S, Path.c_str(), &O) != SBR_OK) { std::fprintf(stderr, "%s\n", SBR_GetLastError()); return 1; }
            SBR_DestroyScene(S);
            ++Written;
        }
    std::printf("wrote %d seeds to %s\n", Written, Dir.c_str());
    return 0;
}
