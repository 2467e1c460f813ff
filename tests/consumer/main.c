/* A downstream C program: builds a sphere with the built-in samplers and prints its stats. */
#include <sabre/sabre.h>

#include <stdio.h>

#ifndef EXPECTED_ENTRIES_PER_BLOCK
#define EXPECTED_ENTRIES_PER_BLOCK 0
#endif

static int fail(const char* what)
{
    fprintf(stderr, "consumer: %s failed: %s\n", what, SBR_GetLastError());
    return 1;
}

int main(void)
{
    const uint32_t depth = 6, n = 1u << depth;
    sbr_sphere_params sphere = {{n / 2.0, n / 2.0, n / 2.0}, 0.45 * n, 0.0, {0, 0, 0}};
    sbr_scene_desc desc = {0};
    sbr_svo* scene = NULL;
    sbr_scene_info info;
    sbr_scene_stats stats;
    sbr_voxel_info voxel;
    sbr_ivec3 centre = {(int32_t)(n / 2), (int32_t)(n / 2), (int32_t)(n / 2)};
    unsigned long long expected = 0;
    int64_t i, j, k, N = n, r2 = 81 * (int64_t)n * n / 100;

    /* Exact count (WORKLOADS.md W1, half-voxel units): centre within 0.45 N of the middle. */
    for (i = 0; i < N; ++i)
        for (j = 0; j < N; ++j)
            for (k = 0; k < N; ++k)
            {
                int64_t u = 2 * i + 1 - N, v = 2 * j + 1 - N, w = 2 * k + 1 - N;
                expected += (u * u + v * v + w * w <= r2);
            }

    if (SBR_GetVersion() != SABRE_VERSION)
    {
        fprintf(stderr, "consumer: header version %d, library %u\n", SABRE_VERSION, SBR_GetVersion());
        return 1;
    }
    desc.MaxDepth = depth;
    desc.Shape = SBR_SolidSphereSampler(&sphere);
    desc.Colour = SBR_SphereColourSampler(&sphere);
    desc.Normal = SBR_SphereNormalSampler(&sphere);
    if (SBR_CreateScene(&desc, &scene) != SBR_OK) return fail("SBR_CreateScene");
    if (SBR_GetSceneInfo(scene, &info) != SBR_OK) return fail("SBR_GetSceneInfo");
    if (SBR_GetSceneStats(scene, &stats) != SBR_OK) return fail("SBR_GetSceneStats");
    if (SBR_QueryVoxel(scene, centre, &voxel) != SBR_OK) return fail("SBR_QueryVoxel");

    printf("sabre %u: depth %u, %u entries per block, %llu voxels, %llu nodes, %llu bytes\n",
           SBR_GetVersion(), info.MaxDepth, info.EntriesPerBlock, (unsigned long long)stats.Voxels,
           (unsigned long long)stats.Nodes, (unsigned long long)stats.TotalBytes);
    SBR_DestroyScene(scene);

    if (stats.Voxels != expected || !voxel.Occupied)
    {
        fprintf(stderr, "consumer: %llu voxels (expected %llu), centre occupied %u\n",
                (unsigned long long)stats.Voxels, expected, voxel.Occupied);
        return 1;
    }
    if (EXPECTED_ENTRIES_PER_BLOCK != 0 && info.EntriesPerBlock != EXPECTED_ENTRIES_PER_BLOCK)
    {
        fprintf(stderr, "consumer: library has %u entries per block, expected %d\n", info.EntriesPerBlock,
                EXPECTED_ENTRIES_PER_BLOCK);
        return 1;
    }
    return 0;
}
