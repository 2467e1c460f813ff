// Writes the version 1 fixture files of tests/v1_fixtures.h into the folder given as the only
// argument: v1_colour_normal<S>.svo and v1_geometry<S>.svo, where <S> is SABRE_FIXTURE_SUFFIX (""
// for make_v1_fixtures, built with the default nodes per block; "_tiny" for make_v1_fixtures_tiny,
// 64 nodes per block). The committed files in tests/data were written by this program with the
// version 1 writer; rerunning it after the writer changes writes that writer's format instead, so
// only rerun it to add a fixture, never to refresh one. Usage: make_v1_fixtures DIR
#include "v1_fixtures.h"

#include <cstdio>
#include <string>

#ifndef SABRE_FIXTURE_SUFFIX
#define SABRE_FIXTURE_SUFFIX ""
#endif

int main(int Argc, char** Argv)
{
    if (Argc != 2)
    {
        std::fprintf(stderr, "usage: make_v1_fixtures DIR\n");
        return 2;
    }
    for (int K = 0; K < v1fixture::KindCount; ++K)
    {
        sbr_svo* S = nullptr;
        if (v1fixture::Build(K, &S) != SBR_OK)
        {
            std::fprintf(stderr, "%s\n", SBR_GetLastError());
            return 1;
        }
        const std::string Path = std::string(Argv[1]) + "/" + v1fixture::Stem(K) + SABRE_FIXTURE_SUFFIX + ".svo";
        sbr_save_options O{};
        const sbr_result R = SBR_SaveScene(S, Path.c_str(), &O);
        SBR_DestroyScene(S);
        if (R != SBR_OK)
        {
            std::fprintf(stderr, "%s\n", SBR_GetLastError());
            return 1;
        }
        std::printf("wrote %s\n", Path.c_str());
    }
    return 0;
}
