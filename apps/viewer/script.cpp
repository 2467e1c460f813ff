#include "script.h"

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
    {"camera", {6, 6}},     // camera EX EY EZ TX TY TZ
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
