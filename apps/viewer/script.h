// The viewer's scripted mode: one command per line (docs in README.md, "Viewer").
#pragma once

#include <cstdint>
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

// Parses a world voxel coordinate ("-12", "1099511627776.25") as a whole voxel and a fraction in
// [0, 1); false when it is not a decimal number with at most 2^62 whole voxels.
bool ParseVoxelCoordinate(const std::string& Text, int64_t& Whole, double& Frac);

} // namespace viewer
