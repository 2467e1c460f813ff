// libFuzzer target for the mesh importer: the bytes are a .glb or .gltf (external files resolve
// against a directory that does not exist); what loads is voxelised at depth 5 with a small voxel
// cap. Build with clang: cmake -DSABRE_BUILD_FUZZERS=ON -DCMAKE_CXX_COMPILER=clang++ ...
// Run: ./fuzz_import -max_total_time=60 -rss_limit_mb=2048 corpus/ (see docs/FUZZING.md).
#include "import/import.h"

#include <cstddef>
#include <cstdint>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* Data, size_t Size)
{
    std::vector<unsigned char> Bytes(Data, Data + Size);
    sbr::import::Mesh M;
    sbr::import::LoadLimits L;
    L.MaxTriangles = 1 << 20;
    L.MaxImageSide = 4096;
    L.MaxImagePixels = 1 << 22;
    if (sbr::import::LoadGLTFMemory("fuzz", "input", Bytes, "/nonexistent/", L, M) != SBR_OK) return 0;
    double Mn[3] = {1e300, 1e300, 1e300}, Mx[3] = {-1e300, -1e300, -1e300};
    for (const auto& T : M.Tris)
        for (uint32_t V : T.V)
            for (int K = 0; K < 3; ++K)
            {
                Mn[K] = Mn[K] < M.Verts[V].P[K] ? Mn[K] : M.Verts[V].P[K];
                Mx[K] = Mx[K] > M.Verts[V].P[K] ? Mx[K] : M.Verts[V].P[K];
            }
    sbr::import::VoxeliseParams P;
    P.G = sbr::import::BoundingCubeGrid(Mn, Mx, 5);
    if (!(P.G.VoxelSize > 0) || !(P.G.VoxelSize < 1e300)) return 0;
    P.Threads = 1;
    P.MaxVoxels = 1 << 16;
    sbr::import::VoxelList Out;
    sbr::import::Voxelise("fuzz", "input", M, P, Out);
    // The solid fill too (column crossings, inside runs, coarse cells), on whatever the mesh is.
    P.Solid = true;
    sbr::import::VoxelList Solid;
    sbr::import::Voxelise("fuzz", "input", M, P, Solid);
    return 0;
}
