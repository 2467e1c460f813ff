// The C API's image of a scene file, for the Python binding's byte-for-byte render tests:
//   python_render_ref SCENE W H EYE_X EYE_Y EYE_Z TARGET_X TARGET_Y TARGET_Z FOV_Y SHADING GPU OUT
// renders with SBR_LookAt's camera (up +y), shading 0..3 (sbr_shading), GPU 0 (SBR_RenderImageCPU)
// or 1 (SBR_RenderImageGPU), and writes the W x H x 4 RGBA bytes to OUT.
#include "sabre/sabre.h"

#include <cstdio>
#include <cstdlib>
#include <vector>

int main(int argc, char** argv)
{
    if (argc != 14)
    {
        std::fprintf(stderr, "usage: python_render_ref SCENE W H EX EY EZ TX TY TZ FOV SHADING GPU OUT\n");
        return 2;
    }
    sbr_svo* S = nullptr;
    if (SBR_LoadScene(argv[1], nullptr, &S) != SBR_OK)
    {
        std::fprintf(stderr, "%s\n", SBR_GetLastError());
        return 1;
    }
    sbr_view_data V{};
    V.Width = uint32_t(std::atoi(argv[2]));
    V.Height = uint32_t(std::atoi(argv[3]));
    V.FovY = std::atof(argv[10]);
    const sbr_dvec3 Eye{std::atof(argv[4]), std::atof(argv[5]), std::atof(argv[6])};
    const sbr_dvec3 Target{std::atof(argv[7]), std::atof(argv[8]), std::atof(argv[9])};
    sbr_render_options O{};
    O.Shading = sbr_shading(std::atoi(argv[11]));
    std::vector<uint8_t> Rgba(size_t(V.Width) * V.Height * 4);
    sbr_result R = SBR_LookAt(&V, Eye, Target, sbr_dvec3{0, 1, 0});
    if (R == SBR_OK)
        R = std::atoi(argv[12]) ? SBR_RenderImageGPU(S, &V, &O, Rgba.data(), nullptr, nullptr)
                                : SBR_RenderImageCPU(S, &V, &O, Rgba.data(), nullptr, nullptr);
    if (R != SBR_OK)
    {
        std::fprintf(stderr, "%s\n", SBR_GetLastError());
        SBR_DestroyScene(S);
        return 1;
    }
    SBR_DestroyScene(S);
    FILE* F = std::fopen(argv[13], "wb");
    if (!F || std::fwrite(Rgba.data(), 1, Rgba.size(), F) != Rgba.size() || std::fclose(F) != 0)
    {
        std::fprintf(stderr, "cannot write %s\n", argv[13]);
        return 1;
    }
    return 0;
}
