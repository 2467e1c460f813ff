// libFuzzer target for the scene file loader (SBR_LoadSceneFromMemory): any input must be refused
// with a message or load a scene that passes SBR_ValidateScene, saves again and loads again; nothing may crash,
// leak or read out of bounds. Built with clang only (-DSABRE_BUILD_FUZZERS=ON); see docs/FORMAT.md.
#include <sabre/sabre.h>

#include <cstdint>
#include <cstdlib>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* Data, size_t Size)
{
    sbr_svo* S = nullptr;
    sbr_result R = SBR_LoadSceneFromMemory(Data, Size, nullptr, &S);
    if (R != SBR_OK)
    {
        if (S || !SBR_GetLastError()[0]) std::abort(); // refused: no scene, and a message
        return 0;
    }
    if (SBR_ValidateScene(S) != SBR_OK) std::abort();
    size_t Bytes = 0;
    if (SBR_SaveSceneToMemory(S, nullptr, 0, &Bytes) != SBR_OK) std::abort();
    std::vector<uint8_t> Again(Bytes);
    if (SBR_SaveSceneToMemory(S, Again.data(), Again.size(), &Bytes) != SBR_OK) std::abort();
    SBR_DestroyScene(S);
    // What it saved loads again.
    S = nullptr;
    if (SBR_LoadSceneFromMemory(Again.data(), Again.size(), nullptr, &S) != SBR_OK) std::abort();
    SBR_DestroyScene(S);
    return 0;
}
