// Texture decoding through stb_image (Debian libstb-dev), PNG and JPEG only (the image types of
// core glTF 2.0). The header's dimensions are checked against the caller's limits before any
// pixel memory is allocated, so a forged 60000 x 60000 PNG costs nothing; STBI_MAX_DIMENSIONS is a
// second fence inside stb_image itself.
#include "import/import.h"

#include <climits>
#include <cstring>

#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wsign-compare"
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wimplicit-fallthrough"
#endif
#define STB_IMAGE_IMPLEMENTATION
#define STB_IMAGE_STATIC
#define STBI_ONLY_PNG
#define STBI_ONLY_JPEG
#define STBI_NO_STDIO
#define STBI_MAX_DIMENSIONS 16384
#include <stb/stb_image.h>
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

namespace sbr {
namespace import {

bool DecodeImage(const uint8_t* Bytes, size_t Size, uint32_t MaxSide, uint64_t MaxPixels, Texture& Out,
                 std::string& Err)
{
    if (!Bytes || Size == 0)
    {
        Err = "empty image";
        return false;
    }
    if (Size > size_t(INT_MAX))
    {
        Err = "image data over 2 GiB";
        return false;
    }
    // PNG: the header's size, read here, so that the refusal can say it (stb_image's own
    // STBI_MAX_DIMENSIONS check only says "unknown image type").
    static const uint8_t kPng[8] = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};
    if (Size >= 24 && std::memcmp(Bytes, kPng, 8) == 0 && std::memcmp(Bytes + 12, "IHDR", 4) == 0)
    {
        auto Be = [&](size_t At) {
            return uint64_t(Bytes[At]) << 24 | uint64_t(Bytes[At + 1]) << 16 | uint64_t(Bytes[At + 2]) << 8 | Bytes[At + 3];
        };
        const uint64_t PW = Be(16), PH = Be(20);
        if (PW > MaxSide || PH > MaxSide || PW * PH > MaxPixels)
        {
            Err = "PNG of " + std::to_string(PW) + " x " + std::to_string(PH) + " pixels is over the limit (" +
                  std::to_string(MaxSide) + " per side, " + std::to_string(MaxPixels) + " in all)";
            return false;
        }
    }
    int W = 0, H = 0, Comp = 0;
    if (!stbi_info_from_memory(Bytes, int(Size), &W, &H, &Comp))
    {
        const char* Why = stbi_failure_reason();
        Err = std::string("not a decodable PNG or JPEG image (") + (Why ? Why : "unknown") + ")";
        return false;
    }
    if (W <= 0 || H <= 0 || uint32_t(W) > MaxSide || uint32_t(H) > MaxSide ||
        uint64_t(W) * uint64_t(H) > MaxPixels)
    {
        Err = "image of " + std::to_string(W) + " x " + std::to_string(H) + " pixels is over the limit (" +
              std::to_string(MaxSide) + " per side, " + std::to_string(MaxPixels) + " in all)";
        return false;
    }
    int W2 = 0, H2 = 0, C2 = 0;
    stbi_uc* Px = stbi_load_from_memory(Bytes, int(Size), &W2, &H2, &C2, 4);
    if (!Px)
    {
        const char* Why = stbi_failure_reason();
        Err = std::string("image decoding failed (") + (Why ? Why : "unknown") + ")";
        return false;
    }
    if (W2 != W || H2 != H)
    {
        stbi_image_free(Px);
        Err = "image size changed while decoding";
        return false;
    }
    try
    {
        Out.W = W;
        Out.H = H;
        Out.RGBA.assign(Px, Px + size_t(W) * size_t(H) * 4);
    }
    catch (...)
    {
        stbi_image_free(Px);
        throw;
    }
    stbi_image_free(Px);
    return true;
}

} // namespace import
} // namespace sbr
