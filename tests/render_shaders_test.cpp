// The GLSL sources, checked offline with glslangValidator (no GPU needed): the ray-casting kernel
// as the library assembles it (svo_layout.h + svo_gpu.glsl + traverse.h + shading.h + raycast.comp)
// for each kind of configuration, and the small programs.
#include "render/shaders.h"
#include "test_scenes.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

namespace {

void Validate(const std::string& Source, const std::string& Name)
{
    const std::string Path = sbr_test::OutputFile(Name); // the tiny-block build runs beside this one
    {
        std::ofstream Out(Path);
        Out << Source;
    }
    const std::string Log = Path + ".log";
    const std::string Cmd = "glslangValidator " + Path + " > " + Log + " 2>&1";
    const int Rc = std::system(Cmd.c_str());
    std::ifstream In(Log);
    const std::string Text((std::istreambuf_iterator<char>(In)), std::istreambuf_iterator<char>());
    EXPECT_EQ(Rc, 0) << Name << ":\n" << Text;
}

TEST(Shaders, ValidatorIsInstalled)
{
    ASSERT_EQ(std::system("glslangValidator --version > /dev/null 2>&1"), 0)
        << "glslangValidator not found: install glslang-tools (./scripts/deps.sh)";
}

TEST(Shaders, KernelConfigurationsValidate)
{
    struct Case
    {
        const char* Name;
        bool Fp64;
        uint32_t BlockChunks, RecWords, RecChunks;
        int32_t Colour, Normal;
    };
    const Case Cases[] = {
        {"raycast_f32_plain.comp", false, 1, 0, 0, -1, -1},
        {"raycast_f64_plain.comp", true, 1, 0, 0, -1, -1},
        {"raycast_f32_attr.comp", false, 1, 2, 1, 0, 1},
        {"raycast_f32_split.comp", false, 8, 2, 8, 0, 1},
        {"raycast_f64_split_colour.comp", true, 3, 1, 5, 0, -1},
        {"raycast_f32_normal.comp", false, 2, 1, 1, -1, 0},
    };
    for (const Case& C : Cases)
    {
        sbr::gl::KernelConfig K;
        K.Fp64 = C.Fp64;
        K.EntriesPerBlock = 32768;
        K.BlockWords = C.RecWords ? 65536 : 32768;
        K.BlocksPerChunk = 512;
        K.BlockChunks = C.BlockChunks;
        K.RecWords = C.RecWords;
        K.RecChunkLog2 = 25;
        K.RecChunks = C.RecChunks;
        K.ColourWord = C.Colour;
        K.NormalWord = C.Normal;
        // Every variant of the kernel (shading modes, shadows, picking, beam start).
        for (int Key = 0; Key < sbr::gl::kKernelVariants; ++Key)
        {
            sbr::gl::KernelVariant V;
            V.Shading = Key & 3;
            V.Shadows = (Key & 4) != 0;
            V.Cells = (Key & 8) != 0;
            V.Beam = (Key & 16) != 0;
            if (V.Key() != Key) continue;
            Validate(sbr::gl::RaycastSource(K, V), std::to_string(Key) + "_" + C.Name);
        }
        Validate(sbr::gl::BeamSource(K), (std::string("beam_") + C.Name).c_str());
        // The world kernel over node runs (no beam variant).
        K.NodeRuns = true;
        K.NodeChunkLog2 = 24;
        for (int Key = 0; Key < 16; ++Key)
        {
            sbr::gl::KernelVariant V;
            V.Shading = Key & 3;
            V.Shadows = (Key & 4) != 0;
            V.Cells = (Key & 8) != 0;
            Validate(sbr::gl::WorldRaycastSource(K, V), std::to_string(Key) + "_world_" + C.Name);
        }
    }
}

TEST(Shaders, SmallProgramsValidate)
{
    Validate(sbr::gl::DepthGreySource(), "depth_grey.comp");
    Validate(sbr::gl::SimpleSource(sbr::gl::kPresentVert), "present.vert");
    Validate(sbr::gl::SimpleSource(sbr::gl::kPresentFrag), "present.frag");
}

} // namespace
