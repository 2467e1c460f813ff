// The files a .gltf may read (gltf_files.cpp): tinygltf's file callbacks resolve buffer and image
// URIs against the asset's folder and, unless allowed, refuse those that leave it: absolute paths,
// ".." escapes and symbolic links that resolve outside. data: URIs never reach them.
#pragma once

#include "import/tinygltf.h"

#include <map>
#include <string>
#include <vector>

namespace sbr {
namespace import {
namespace gltf {

class FileAccess
{
public:
    // Folder: the asset's folder.
    void Init(const std::string& Folder, bool AllowOutside);
    // The canonical folder with a trailing '/': the base folder to give tinygltf.
    const std::string& Folder() const { return Dir; }
    // Callbacks reading through this object (which must outlive the parse).
    tinygltf::FsCallbacks Callbacks();
    // The first refusal ("URI ... lies outside the asset's folder ..."), empty without one.
    const std::string& Refused() const { return Refusal; }
    // Why the external image Uri (as written in the file) has no bytes: "cannot open the file ...".
    std::string ImageFailure(const std::string& Uri) const;

    void Refuse(const std::string& Uri, const std::string& Why);

    std::string Dir;
    bool AllowOutside = false;
    std::string Refusal;
    std::map<std::string, std::string> Unreadable; // path -> cause
};

} // namespace gltf
} // namespace import
} // namespace sbr
