// libFuzzer target for the MagicaVoxel .vox importer (sbr::io::ImportVoxData, what
// SBR_ImportVoxFile runs on the file's bytes): any input must be refused with a message or give a
// scene that passes SBR_ValidateScene; nothing may crash, leak or read out of bounds. Seeds:
// .vox files written by SBR_ExportVoxFile (fuzz/make_corpus.cpp). Run by scripts/ci_fuzz.sh.
#include "core/error.h"
#include "io/io_internal.h"

#include <cstdint>
#include <cstdlib>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* Data, size_t Size)
{
    const std::vector<uint8_t> Bytes(Data, Data + Size);
    sbr_vox_options O{};
    O.Threads = 1;
    sbr_svo* S = nullptr;
    const sbr_result R = sbr::Guard("fuzz_vox", [&] { return sbr::io::ImportVoxData("fuzz_vox", "input", Bytes, &O, &S); });
    if (R != SBR_OK)
    {
        if (S || !SBR_GetLastError()[0]) std::abort(); // refused: no scene, and a message
        return 0;
    }
    if (!S || SBR_ValidateScene(S) != SBR_OK) std::abort();
    SBR_DestroyScene(S);
    return 0;
}
