// File helpers shared by the scene file and .vox code: atomic output files, checked input files
// and little-endian encoding. POSIX only (open, fsync, rename).
#pragma once

#include "core/bits.h"
#include "core/scene.h"

#include <cstdint>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

namespace sbr {
namespace io {

#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
constexpr bool kBigEndian = true;
#else
constexpr bool kBigEndian = false;
#endif

inline void Put32(uint8_t* P, uint32_t V)
{
    for (int I = 0; I < 4; ++I) P[I] = uint8_t(V >> (8 * I));
}
inline void Put64(uint8_t* P, uint64_t V)
{
    for (int I = 0; I < 8; ++I) P[I] = uint8_t(V >> (8 * I));
}
inline uint32_t Get32(const uint8_t* P)
{
    return uint32_t(P[0]) | uint32_t(P[1]) << 8 | uint32_t(P[2]) << 16 | uint32_t(P[3]) << 24;
}
inline uint64_t Get64(const uint8_t* P) { return uint64_t(Get32(P)) | uint64_t(Get32(P + 4)) << 32; }
inline void PutF64(uint8_t* P, double V)
{
    uint64_t U;
    std::memcpy(&U, &V, 8);
    Put64(P, U);
}
inline double GetF64(const uint8_t* P)
{
    uint64_t U = Get64(P);
    double V;
    std::memcpy(&V, &U, 8);
    return V;
}
// Byte-swaps 32-bit words in place on big-endian hosts (the files are little-endian).
inline void SwapWords(void* Data, size_t Words)
{
    if constexpr (kBigEndian)
    {
        uint32_t* W = static_cast<uint32_t*>(Data);
        for (size_t I = 0; I < Words; ++I) W[I] = ByteSwap32(W[I]);
    }
    else
    {
        (void)Data;
        (void)Words;
    }
}

// Byte-swaps the Bytes / Size numbers of Size bytes each (1, 2 or 4) at Data in place on big-endian
// hosts: channel values are numbers in the host's order in memory and little-endian in files.
inline void SwapNumbers(void* Data, size_t Bytes, uint32_t Size)
{
    if constexpr (kBigEndian)
    {
        uint8_t* P = static_cast<uint8_t*>(Data);
        for (size_t I = 0; I + Size <= Bytes; I += Size)
            for (uint32_t A = 0, B = Size - 1; A < B; ++A, --B) std::swap(P[I + A], P[I + B]);
    }
    else
    {
        (void)Data;
        (void)Bytes;
        (void)Size;
    }
}

// Output written atomically: a temporary file in Path's folder, renamed over Path by Commit.
// Until Commit succeeds Path is untouched; the destructor removes an uncommitted temporary.
class AtomicFile
{
public:
    AtomicFile() = default;
    ~AtomicFile();
    AtomicFile(const AtomicFile&) = delete;
    AtomicFile& operator=(const AtomicFile&) = delete;

    sbr_result Open(const char* Fn, const char* Path);
    sbr_result Write(const void* Data, size_t Bytes); // buffered
    sbr_result WriteAt(uint64_t Offset, const void* Data, size_t Bytes); // unbuffered, after Write's data
    sbr_result Commit(bool Sync); // flush, fsync, rename over Path, fsync the folder

private:
    sbr_result Flush();
    sbr_result Error(const char* What, int Errno);
    const char* Fn_ = "";
    std::string Path_, Temp_, Dir_;
    int Fd_ = -1;
    uint8_t* Buf_ = nullptr;
    size_t Used_ = 0;
};

// A regular file opened for reading, with its size.
class InputFile
{
public:
    InputFile() = default;
    ~InputFile();
    InputFile(const InputFile&) = delete;
    InputFile& operator=(const InputFile&) = delete;

    sbr_result Open(const char* Fn, const char* Path);
    uint64_t Size() const { return Size_; }
    // Reads exactly Bytes at the current position (SBR_ERROR_IO, or SBR_ERROR_CORRUPT at the end).
    sbr_result Read(void* Dst, size_t Bytes);
    // Moves the position to Offset (at most the size).
    sbr_result Seek(uint64_t Offset);

private:
    const char* Fn_ = "";
    std::string Path_;
    int Fd_ = -1;
    uint64_t Size_ = 0;
};

// SBR_ValidateScene before writing (or after reading) a scene: SBR_OK; out of memory as such
// (the check itself allocates on edited scenes); any other failure SBR_ERROR_CORRUPT, its message
// "Fn: What: <the validator's reason>".
sbr_result CheckSceneValid(const char* Fn, const sbr_svo* S, const char* What);

// Imports a MagicaVoxel .vox image (SBR_ImportVoxFile after reading the file; the fuzz target).
// Name is the file's name in messages.
constexpr int32_t kVoxMaxModelSide = 256; // the largest model MagicaVoxel reads, voxels a side
// Sabre's own .vox chunk (docs/FORMAT.md): the world origin and voxel size, four f64.
constexpr const char* kVoxGridChunk = "SBRG";
constexpr uint32_t kVoxGridChunkBytes = 32;

// Normals from the occupancy around each voxel (vox_normals.cpp), one per code (Morton codes of
// the voxels, in any order), for sbr_vox_options.DeriveNormals.
void DeriveVoxNormals(const std::vector<uint64_t>& Codes, uint32_t Threads, std::vector<uint32_t>& Normals);

sbr_result ImportVoxData(const char* Fn, const char* Name, const std::vector<uint8_t>& Data,
                         const sbr_vox_options* Opt, sbr_svo** Out);

// A .vox palette entry (RGBA8, sRGB as MagicaVoxel shows it) as the linear RGBA8 colour a
// scene stores, and back; alpha is kept.
inline uint32_t PaletteToLinear(uint32_t C)
{
    const sbrv3 L = SBR_ColourFromSRGB(SBR_UnpackColour(C));
    return (SBR_PackColour(L) & 0x00FFFFFFu) | (C & 0xFF000000u);
}
inline uint32_t LinearToPalette(uint32_t C)
{
    const sbrv3 S = SBR_ColourToSRGB(SBR_UnpackColour(C));
    return (SBR_PackColour(S) & 0x00FFFFFFu) | (C & 0xFF000000u);
}

} // namespace io
} // namespace sbr
