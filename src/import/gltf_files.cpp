// The files a .gltf may read: tinygltf's file callbacks, with the buffer and image URIs resolved
// against the asset's folder and, by default, kept inside it.
#include "import/gltf_files.h"

#include <sys/stat.h>

#include <cerrno>
#include <climits>
#include <cstdlib>
#include <cstring>
#include <fstream>

namespace sbr {
namespace import {
namespace gltf {
namespace {

// The canonical absolute path (symbolic links, "." and ".." resolved); empty when it does not
// exist.
std::string RealPath(const std::string& P)
{
    char* R = ::realpath(P.c_str(), nullptr);
    if (!R) return std::string();
    std::string S(R);
    std::free(R);
    return S;
}

// tinygltf joins each URI to the base folder it was given (the canonical asset folder with a
// trailing '/', so always absolute) and then to ".": a path without the folder in front is the
// current-directory fallback, which glTF does not have (URIs are relative to the asset).
std::string Expand(const std::string& Joined, void* User)
{
    FileAccess& A = *static_cast<FileAccess*>(User);
    if (Joined.compare(0, A.Dir.size(), A.Dir) != 0) return std::string();
    const std::string Uri = Joined.substr(A.Dir.size());
    const bool Absolute = !Uri.empty() && Uri[0] == '/';
    const std::string Target = Absolute ? Uri : Joined;
    if (A.AllowOutside) return Target;
    if (Absolute)
    {
        A.Refuse(Uri, "is an absolute path");
        return std::string();
    }
    const std::string Real = RealPath(Target);
    if (Real.empty())
    {
        // Missing: outside when its name already climbs out ("../x"), else simply not found.
        int Depth = 0;
        size_t I = 0;
        while (I <= Uri.size())
        {
            size_t E = Uri.find('/', I);
            if (E == std::string::npos) E = Uri.size();
            const std::string Part = Uri.substr(I, E - I);
            if (Part == "..") --Depth;
            else if (!Part.empty() && Part != ".") ++Depth;
            if (Depth < 0)
            {
                A.Refuse(Uri, "climbs out with \"..\"");
                return std::string();
            }
            I = E + 1;
        }
        return Target;
    }
    if (Real.compare(0, A.Dir.size(), A.Dir) != 0)
    {
        A.Refuse(Uri, Uri.find("..") != std::string::npos ? "climbs out with \"..\""
                                                          : "resolves through a symbolic link to " + Real);
        return std::string();
    }
    return Real;
}

bool Exists(const std::string& Path, void* User)
{
    FileAccess& A = *static_cast<FileAccess*>(User);
    if (Path.empty()) return false;
    struct stat St;
    if (::stat(Path.c_str(), &St) != 0)
    {
        A.Unreadable[Path] = std::strerror(errno);
        return false;
    }
    if (!S_ISREG(St.st_mode))
    {
        A.Unreadable[Path] = "not a regular file";
        return false;
    }
    return true;
}

bool ReadAll(std::vector<unsigned char>* Out, std::string* Err, const std::string& Path, void* User)
{
    FileAccess& A = *static_cast<FileAccess*>(User);
    std::ifstream F(Path, std::ios::binary | std::ios::ate);
    if (!F)
    {
        A.Unreadable[Path] = std::strerror(errno);
        if (Err) *Err += "cannot open " + Path;
        return false;
    }
    const std::streamoff N = F.tellg();
    if (N < 0 || uint64_t(N) > uint64_t(INT32_MAX))
    {
        A.Unreadable[Path] = "over the 2 GiB limit";
        if (Err) *Err += Path + " is over the 2 GiB limit";
        return false;
    }
    Out->resize(size_t(N));
    F.seekg(0);
    if (N > 0 && !F.read(reinterpret_cast<char*>(Out->data()), N))
    {
        A.Unreadable[Path] = "read error";
        if (Err) *Err += "read error in " + Path;
        return false;
    }
    return true;
}

bool NoWrite(std::string* Err, const std::string&, const std::vector<unsigned char>&, void*)
{
    if (Err) *Err += "writing is not supported";
    return false;
}

// tinygltf's decoding of a URI before it becomes a file name ('+' is a space, %XX a byte).
std::string UrlDecode(const std::string& S)
{
    auto Hex = [](char C) -> int {
        if (C >= '0' && C <= '9') return C - '0';
        if (C >= 'a' && C <= 'f') return C - 'a' + 10;
        if (C >= 'A' && C <= 'F') return C - 'A' + 10;
        return 0;
    };
    std::string R;
    for (size_t I = 0; I < S.size(); ++I)
    {
        if (S[I] == '+') R += ' ';
        else if (S[I] == '%' && S.size() > I + 2)
        {
            R += char(Hex(S[I + 1]) << 4 | Hex(S[I + 2]));
            I += 2;
        }
        else R += S[I];
    }
    return R;
}

} // namespace

void FileAccess::Refuse(const std::string& Uri, const std::string& Why)
{
    if (!Refusal.empty()) return;
    Refusal = "URI \"" + Uri.substr(0, 200) + "\" lies outside the asset's folder " + Dir + " (it " + Why +
              "); sbr_import_options.AllowOutsideURIs (sabre --allow-outside-uris) allows it";
}

void FileAccess::Init(const std::string& Folder, bool Allow)
{
    AllowOutside = Allow;
    Dir = RealPath(Folder);
    if (Dir.empty()) Dir = Folder; // a folder that does not exist: every external file is missing
    if (Dir.empty() || Dir.back() != '/') Dir += '/';
}

tinygltf::FsCallbacks FileAccess::Callbacks()
{
    tinygltf::FsCallbacks C{};
    C.FileExists = Exists;
    C.ExpandFilePath = Expand;
    C.ReadWholeFile = ReadAll;
    C.WriteWholeFile = NoWrite;
    C.user_data = this;
    return C;
}

std::string FileAccess::ImageFailure(const std::string& Uri) const
{
    const std::string Name = UrlDecode(Uri);
    const std::string Path = !Name.empty() && Name[0] == '/' ? Name : Dir + Name;
    std::string Why = "not found";
    auto It = Unreadable.find(Path);
    if (It == Unreadable.end()) It = Unreadable.find(RealPath(Path));
    if (It != Unreadable.end()) Why = It->second;
    return "cannot open the file " + Path + " (" + Why + ")";
}

} // namespace gltf
} // namespace import
} // namespace sbr
