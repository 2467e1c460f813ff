// Writes seed inputs into the folder given as the first argument: for fuzz_load small saved
// scenes (sphere shell with attributes, a box, a solid sphere: *.svo), and for fuzz_vox the same
// scenes exported by SBR_ExportVoxFile (*.vox). Usage: make_corpus DIR [svo|vox] (default both).
#include <sabre/sabre.h>

#include <cmath>
#include <cstdio>
#include <string>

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
    std::printf("wrote %d seeds to %s\n", Written, Dir.c_str());
    return 0;
}
