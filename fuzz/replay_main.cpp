// Replays fuzz inputs without libFuzzer: every file in the folders (or the files) named on the
// command line goes through the target's LLVMFuzzerTestOneInput once. Linked with each fuzz target
// as fuzz_replay_<target>, a ctest (label unit) over fuzz/regressions/<target>/, so every crash a
// fuzzer ever found stays fixed in the ordinary and the sanitizer builds (docs/RELIABILITY.md).
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* Data, size_t Size);

namespace fs = std::filesystem;

int main(int Argc, char** Argv)
{
    std::vector<fs::path> Files;
    for (int I = 1; I < Argc; ++I)
    {
        std::error_code Ec;
        fs::path P(Argv[I]);
        if (fs::is_directory(P, Ec))
        {
            for (const auto& E : fs::directory_iterator(P, Ec))
                if (E.is_regular_file() && E.path().filename().string()[0] != '.') Files.push_back(E.path());
        }
        else if (fs::is_regular_file(P, Ec))
            Files.push_back(P);
        // A folder that does not exist holds no regressions yet: nothing to replay.
    }
    std::sort(Files.begin(), Files.end());
    for (const auto& F : Files)
    {
        std::ifstream In(F, std::ios::binary);
        std::vector<uint8_t> Bytes((std::istreambuf_iterator<char>(In)), std::istreambuf_iterator<char>());
        std::printf("replay %s (%zu bytes)\n", F.string().c_str(), Bytes.size());
        std::fflush(stdout);
        LLVMFuzzerTestOneInput(Bytes.empty() ? nullptr : Bytes.data(), Bytes.size());
    }
    std::printf("replayed %zu inputs\n", Files.size());
    return 0;
}
