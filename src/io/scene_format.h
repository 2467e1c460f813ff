// The scene file layout (docs/FORMAT.md) shared by the writer (scene_write.cpp), the reader
// (scene_read.cpp) and the canonical-layout check both rely on (scene_canonical.cpp): a 256-byte
// header followed by five sections, each a run of 32-bit little-endian words with its own checksum.
#pragma once

#include "io/io_internal.h"

#include <cstdint>

namespace sbr {
namespace io {

constexpr uint8_t kSceneMagic[8] = {0x89, 'S', 'B', 'R', '\r', '\n', 0x1A, '\n'};
constexpr uint32_t kSceneVersion = SBR_SCENE_FILE_VERSION;
constexpr uint32_t kHeaderBytes = 256;
constexpr uint32_t kSectionCount = 5;
enum Section { kSecBlocks, kSecNodes, kSecFar, kSecAttrBase, kSecRecords };
inline constexpr const char* kSectionNames[kSectionCount] = {"block table", "nodes", "far pointers",
                                                             "attribute offsets", "attribute records"};
constexpr uint32_t kBlockEntryBytes = 16; // per block: node, far pointer and record counts, a zero word
constexpr uint32_t kFlagColour = 1, kFlagNormal = 2;
constexpr uint32_t kNoChild = 0xFFFFFFFFu;

struct SceneHeader
{
    uint32_t Version = kSceneVersion, HeaderBytes = kHeaderBytes, EntriesPerBlock = kEntriesPerBlock, MaxDepth = 0;
    int32_t ScaleExponent = 0;
    uint32_t Flags = 0;
    double Origin[3] = {0, 0, 0};
    double VoxelSize = 0;
    uint32_t AttrStride = 0, BlockCount = 0, RootBlock = 0, RootSlot = 0, RootAttr[2] = {0, 0};
    uint64_t Nodes = 0, FarPtrs = 0, Records = 0, FileBytes = 0;
    uint32_t SectionCount = kSectionCount;
    struct Sec
    {
        uint64_t Offset, Bytes, Hash;
    } Secs[kSectionCount] = {};

    // Section offsets and sizes implied by the counts (sections follow the header, in order).
    void Layout()
    {
        uint64_t Bytes[kSectionCount] = {uint64_t(BlockCount) * kBlockEntryBytes, Nodes * 4, FarPtrs * 8,
                                         AttrStride ? Nodes * 4 : 0, Records * AttrStride};
        uint64_t Off = kHeaderBytes;
        for (uint32_t I = 0; I < kSectionCount; ++I)
        {
            Secs[I].Offset = Off;
            Secs[I].Bytes = Bytes[I];
            Off += Bytes[I];
        }
        FileBytes = Off;
    }
};

// Writes the header's kHeaderBytes bytes, its checksum last.
void EncodeHeader(const SceneHeader& H, uint8_t* P);

// Checks a header (magic, version, checksum, every field and the sizes against the file size) and
// decodes it into H. Avail is what the source holds: at least kHeaderBytes or the whole (shorter)
// file. SBR_ERROR_UNSUPPORTED for a newer version or another block size (H.EntriesPerBlock is then
// decoded), SBR_ERROR_CORRUPT otherwise.
sbr_result CheckSceneHeader(const char* Fn, const char* Name, const uint8_t* P, size_t Avail, uint64_t FileSize,
                            SceneHeader& H);

// True when the scene's blocks are in the canonical layout a fresh build produces (and a file
// holds); otherwise false with the first problem in Why. Threads: 0 for ThreadCount's default.
bool CheckCanonical(const sbr_svo& S, char* Why, size_t WhySize, uint32_t Threads);

} // namespace io
} // namespace sbr
