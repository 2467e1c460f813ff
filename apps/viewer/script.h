// The viewer's scripted mode: one command per line (docs in README.md, "Viewer").
#pragma once

#include <string>
#include <vector>

namespace viewer {

struct ScriptCommand
{
    int Line = 0;
    std::vector<std::string> Words; // the command name first
};

// Reads a script: blank lines and '#' comments are skipped. False (Error set) when the file
// cannot be read or a line names an unknown command or has the wrong number of arguments.
bool ReadScript(const std::string& Path, std::vector<ScriptCommand>& Out, std::string& Error);

// Parses a number argument; false when it is not a finite number.
bool ParseNumber(const std::string& Text, double& Out);

} // namespace viewer
