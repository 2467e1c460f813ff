#include "script.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

namespace viewer {
namespace {

// Argument counts: {min, max} words after the command name.
const std::map<std::string, std::pair<int, int>> kCommands = {
    {"scene", {1, 2}},      // scene NAME|PATH [DEPTH]
    {"depth", {1, 1}},      // depth D: rebuild the current scene
    {"camera", {6, 6}},     // camera EX EY EZ TX TY TZ (world mode: world voxels, 64-bit)
    {"frame", {0, 1}},      // frame [front|back|left|right|top|iso]
    {"move", {3, 3}},       // move DX DY DZ (world)
    {"turn", {2, 2}},       // turn DYAW DPITCH (degrees)
    {"place", {2, 4}},      // place X Y (screen pixel) | place voxel X Y Z
    {"destroy", {2, 4}},    // destroy X Y | destroy voxel X Y Z
    {"brush", {2, 4}},      // brush X Y | brush voxel X Y Z (the current brush)
    {"mode", {1, 1}},       // mode add|remove|paint
    {"shape", {1, 1}},      // shape sphere|box
    {"size", {1, 1}},       // size R (voxels)
    {"colour", {3, 3}},     // colour R G B (0..255, sRGB)
    {"material", {1, 1}},   // material N: the brush's palette entry (a scene with a material channel)
    {"palette", {4, 9}},    // palette N R G B [ROUGHNESS METALNESS [ER EG EB]]: entry N (sRGB 0..255; 0..1; linear emission)
    {"undo", {0, 1}},       // undo [N]
    {"redo", {0, 1}},       // redo [N]
    {"select", {6, 6}},     // select X0 Y0 Z0 X1 Y1 Z1 (voxels, the box's corners)
    {"copy", {0, 0}},       // copy: the selected box to the clipboard
    {"paste", {3, 4}},      // paste X Y Z [replace|union|subtract] (the clipboard's low corner at voxel X Y Z)
    {"wait", {1, 1}},       // wait N (frames)
    {"screenshot", {1, 1}}, // screenshot PATH.png
    {"save", {1, 1}},       // save PATH.svo
    {"ui", {1, 1}},         // ui on|off
    {"lod", {1, 1}},        // lod PIXELS
    {"bench", {1, 2}},      // bench FRAMES [WARMUP]
    {"settle", {0, 0}},     // settle: world mode, wait until the view's tiles are resident (SBR_SettleWorld)
    {"fly", {4, 4}},        // fly DX DY DZ FRAMES: world mode, move the eye by D over FRAMES frames
    {"quit", {0, 0}},
};

} // namespace

bool ParseNumber(const std::string& Text, double& Out)
{
    if (Text.empty()) return false;
    char* End = nullptr;
    Out = std::strtod(Text.c_str(), &End);
    return End && *End == '\0' && std::isfinite(Out);
}

bool ParseVoxelCoordinate(const std::string& Text, int64_t& Whole, double& Frac)
{
    // The whole part as a 64-bit integer, the digits after the point as a fraction, so that a
    // coordinate past 2^53 keeps both.
    const size_t Dot = Text.find('.');
    const std::string Int = Text.substr(0, Dot), Fraction = Dot == std::string::npos ? "" : Text.substr(Dot + 1);
    const bool Negative = !Int.empty() && Int[0] == '-';
    const size_t Digits = !Int.empty() && (Int[0] == '-' || Int[0] == '+') ? 1 : 0; // where the digits start
    if (Int.size() - Digits == 0 && Fraction.empty()) return false;
    if (Int.find_first_not_of("0123456789", Digits) != std::string::npos ||
        Fraction.find_first_not_of("0123456789") != std::string::npos)
        return false;
    errno = 0;
    const long long W = Int.size() > Digits ? std::strtoll(Int.c_str() + Digits, nullptr, 10) : 0;
    if (errno == ERANGE || W > (1ll << 62)) return false;
    double F = Fraction.empty() ? 0.0 : std::strtod(("0." + Fraction).c_str(), nullptr);
    Whole = Negative ? -W : W;
    if (Negative && F > 0)
    {
        Whole -= 1;
        F = 1 - F;
    }
    if (F >= 1)
    {
        Whole += 1;
        F -= 1;
    }
    Frac = F;
    return true;
}

bool ReadScript(const std::string& Path, std::vector<ScriptCommand>& Out, std::string& Error)
{
    std::ifstream In(Path);
    if (!In)
    {
        Error = Path + ": cannot read the script";
        return false;
    }
    std::string Text;
    int Line = 0;
    while (std::getline(In, Text))
    {
        ++Line;
        const size_t Hash = Text.find('#');
        if (Hash != std::string::npos) Text.resize(Hash);
        std::istringstream Words(Text);
        ScriptCommand C;
        C.Line = Line;
        for (std::string W; Words >> W;) C.Words.push_back(W);
        if (C.Words.empty()) continue;
        const auto It = kCommands.find(C.Words[0]);
        const std::string Where = Path + ":" + std::to_string(Line) + ": ";
        if (It == kCommands.end())
        {
            Error = Where + "unknown command '" + C.Words[0] + "'";
            return false;
        }
        const int Args = int(C.Words.size()) - 1;
        if (Args < It->second.first || Args > It->second.second)
        {
            Error = Where + "'" + C.Words[0] + "' takes " + std::to_string(It->second.first) +
                    (It->second.second != It->second.first ? ".." + std::to_string(It->second.second) : "") +
                    " arguments, got " + std::to_string(Args);
            return false;
        }
        Out.push_back(std::move(C));
    }
    return true;
}

} // namespace viewer
