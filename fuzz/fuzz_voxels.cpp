// libFuzzer target for SBR_CreateSceneFromVoxels (docs/RELIABILITY.md): the input bytes choose
// the depth, scale, origin, voxel size, threads, sorted flag and which attributes are present,
// then arbitrary Morton codes (in range or not, duplicates, any order) with colours and normals.
// Whatever the input, the call must return a documented result; a scene it returns must pass the
// validator, hold no more voxels than listed and contain every listed voxel.
// Build: cmake -DSABRE_BUILD_FUZZERS=ON with clang (scripts/ci_fuzz.sh does it).
#include "sabre/sabre.h"

#include "fuzz_reader.h"

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

namespace {

using fuzz::Reader;

[[noreturn]] void Die(const char* What)
{
    std::fprintf(stderr, "fuzz_voxels: %s (%s)\n", What, SBR_GetLastError());
    std::abort();
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* Data, size_t Size)
{
    Reader R{Data, Size};
    const uint8_t Flags = R.Get<uint8_t>();
    const uint8_t DepthByte = R.Get<uint8_t>();
    sbr_voxel_list_desc D{};
    // Mostly valid depths (1..12), sometimes anything (0, > SBR_MAX_DEPTH).
    D.MaxDepth = (Flags & 0x80) ? DepthByte : 1u + DepthByte % 12u;
    D.Sorted = Flags & 1u;
    D.Threads = 1u + ((Flags >> 1) & 1u);
    const bool Colours = Flags & 4u, Normals = Flags & 8u, RawCodes = Flags & 16u;
    if (Flags & 32u) // an explicit placement, possibly invalid (NaN, negative, huge)
    {
        D.ScaleExponent = R.Get<int8_t>();
        D.Origin = sbr_dvec3{R.Get<double>(), R.Get<double>(), R.Get<double>()};
        D.VoxelSize = R.Get<double>();
    }
    const size_t Count = R.Get<uint16_t>() % 4097u;
    std::vector<uint64_t> Codes;
    std::vector<uint32_t> Cols, Nrms;
    Codes.reserve(Count);
    const uint32_t Bits = D.MaxDepth <= 21 ? 3u * D.MaxDepth : 63u;
    const uint64_t Mask = Bits >= 64 ? ~0ull : (1ull << Bits) - 1;
    for (size_t I = 0; I < Count && R.N > 0; ++I)
    {
        uint64_t C = R.Get<uint32_t>();
        if (RawCodes && (C & 0xF) == 0) C |= uint64_t(R.Get<uint32_t>()) << 32; // out of range too
        else C &= Mask;
        Codes.push_back(C);
        if (Colours) Cols.push_back(R.Get<uint32_t>());
        if (Normals) Nrms.push_back(R.Get<uint32_t>());
    }
    D.Codes = Codes.empty() ? nullptr : Codes.data();
    D.Count = Codes.size();
    D.Colours = Colours && !Cols.empty() ? Cols.data() : nullptr;
    D.Normals = Normals && !Nrms.empty() ? Nrms.data() : nullptr;

    sbr_svo* S = nullptr;
    const sbr_result Res = SBR_CreateSceneFromVoxels(&D, &S);
    if (Res != SBR_OK)
    {
        if (S) Die("failed but returned a scene");
        if (Res != SBR_ERROR_INVALID_ARGUMENT && Res != SBR_ERROR_NULL_POINTER && Res != SBR_ERROR_OUT_OF_RANGE &&
            Res != SBR_ERROR_OUT_OF_MEMORY)
            Die("unexpected result code");
        if (SBR_GetLastError()[0] == '\0') Die("failure without a message");
        return 0;
    }
    if (!S) Die("SBR_OK without a scene");
    if (SBR_ValidateScene(S) != SBR_OK) Die("built scene fails validation");
    sbr_scene_stats St{};
    if (SBR_GetSceneStats(S, &St) != SBR_OK) Die("stats failed");
    if (St.Voxels > Codes.size()) Die("more voxels than listed");
    for (size_t I = 0; I < Codes.size() && I < 256; ++I)
    {
        sbr_voxel_info V{};
        if (SBR_QueryVoxel(S, SBR_MortonDecode(Codes[I]), &V) != SBR_OK) Die("query of a listed voxel failed");
        if (!V.Occupied) Die("a listed voxel is missing");
    }
    sbr_ray Ray{};
    Ray.Origin = sbr_dvec3{-1, 0.3, 0.2};
    Ray.Dir = sbr_dvec3{1, 0.1, 0.2};
    sbr_scene_info Info{};
    SBR_GetSceneInfo(S, &Info);
    sbr_ray_hit Hit{};
    SBR_CastRay(S, &Ray, &Hit);
    SBR_DestroyScene(S);
    return 0;
}
