// PNG output through stb_image_write (Debian libstb-dev).
#include "core/error.h"
#include "core/scene.h"

#include <cstdio>

#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wsign-compare"
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wunused-function"
#endif
#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STB_IMAGE_WRITE_STATIC
#define STBI_WRITE_NO_STDIO_SEEK
#include <stb/stb_image_write.h>
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

namespace {

void WriteToFile(void* Context, void* Data, int Size)
{
    auto* F = static_cast<std::FILE**>(Context);
    if (*F && std::fwrite(Data, 1, size_t(Size), *F) != size_t(Size))
    {
        std::fclose(*F);
        *F = nullptr; // remember the failure
    }
}

} // namespace

extern "C" {

SBR_API sbr_result SBR_WritePNG(const char* Path, const uint8_t* RGBA, uint32_t Width, uint32_t Height)
{
    return sbr::Guard("SBR_WritePNG", [&]() -> sbr_result {
        if (!Path || !RGBA) return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_WritePNG: %s is NULL", !Path ? "Path" : "RGBA");
        if (!*Path) return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_WritePNG: Path is empty");
        if (Width == 0 || Height == 0)
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_WritePNG: image size %ux%u is empty", Width, Height);
        // stb works in int: the row stride and the whole image must fit.
        if (uint64_t(Width) * 4 > 0x7FFFFFFFu || uint64_t(Width) * Height * 4 > 0x7FFFFFFFu)
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_WritePNG: image size %ux%u is too large", Width, Height);
        std::FILE* F = std::fopen(Path, "wb");
        if (!F) return sbr::Fail(SBR_ERROR_IO, "SBR_WritePNG: cannot open '%s' for writing", Path);
        int Ok = stbi_write_png_to_func(WriteToFile, &F, int(Width), int(Height), 4, RGBA, int(Width * 4));
        if (!F) return sbr::Fail(SBR_ERROR_IO, "SBR_WritePNG: writing '%s' failed", Path);
        if (std::fclose(F) != 0 || !Ok) return sbr::Fail(SBR_ERROR_IO, "SBR_WritePNG: writing '%s' failed", Path);
        return SBR_OK;
    });
}

} // extern "C"
