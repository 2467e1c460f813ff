// The scene file layout (docs/FORMAT.md) shared by the writer (scene_write.cpp), the reader
// (scene_read.cpp) and the canonical-layout check both rely on (scene_canonical.cpp). Version 2 (the
// one written by default): a 512-byte header followed by nine sections, each with its own
// checksum. Version 1 (read, and written on request for scenes without user channels): a 256-byte
// header followed by the first five.
#pragma once

#include "io/io_internal.h"

#include <cstdint>

namespace sbr {
namespace io {

constexpr uint8_t kSceneMagic[8] = {0x89, 'S', 'B', 'R', '\r', '\n', 0x1A, '\n'};
constexpr uint32_t kSceneVersion = SBR_SCENE_FILE_VERSION;
constexpr uint32_t kHeaderBytesV1 = 256, kHeaderBytesV2 = 512, kMaxHeaderBytes = kHeaderBytesV2;
constexpr uint32_t kSectionCountV1 = 5, kSectionCount = 9;
inline constexpr uint32_t HeaderBytesOf(uint32_t Version) { return Version == 1 ? kHeaderBytesV1 : kHeaderBytesV2; }
inline constexpr uint32_t SectionCountOf(uint32_t Version) { return Version == 1 ? kSectionCountV1 : kSectionCount; }
enum Section
{
    kSecBlocks,
    kSecNodes,
    kSecFar,
    kSecAttrBase, // version 1 only: per-node record offsets (0 bytes in version 2)
    kSecRecords,  // stream 0: the built-in colour and normal records
    kSecChannels, // version 2: the channel table
    kSecUniform,  // version 2: the uniform user streams' values
    kSecUser,     // version 2: the user streams stored in full
    kSecPalette,  // version 2: the material palette (flag bit 3; 0 bytes without it)
};
inline constexpr const char* kSectionNames[kSectionCount] = {
    "block table", "nodes",         "far pointers",   "attribute offsets", "attribute records",
    "channel table", "uniform values", "user records", "palette"};
// Per block: node, far pointer and record counts, then 0 (version 1) or the mask of the block's
// uniform user streams (version 2: bit k = user channel k).
constexpr uint32_t kBlockEntryBytes = 16;
constexpr uint32_t kFlagColour = 1, kFlagNormal = 2, kFlagUser = 4, kFlagPalette = 8;
constexpr uint32_t kChannelEntryBytes = 80; // name[32], type, components, reduction, flags, u32 0, default[16], root[16], 8 zero bytes
constexpr uint32_t kUniformValueBytes = 16; // one uniform stream's value, zero-padded
constexpr uint32_t kPaletteEntryWords = 9;  // albedo xyz, roughness, metalness, emission xyz (f32), user (u32)
constexpr uint32_t kPaletteBytes = SBR_PALETTE_SIZE * kPaletteEntryWords * 4;
static_assert(sizeof(sbr_palette_entry) == kPaletteEntryWords * 4, "a palette entry is nine 32-bit words");
constexpr uint32_t kNoChild = 0xFFFFFFFFu;

struct SceneHeader
{
    uint32_t Version = kSceneVersion, HeaderBytes = kHeaderBytesV2, EntriesPerBlock = kEntriesPerBlock, MaxDepth = 0;
    int32_t ScaleExponent = 0;
    uint32_t Flags = 0;
    double Origin[3] = {0, 0, 0};
    double VoxelSize = 0;
    uint32_t AttrStride = 0, BlockCount = 0, RootBlock = 0, RootSlot = 0, RootAttr[2] = {0, 0};
    uint64_t Nodes = 0, FarPtrs = 0, Records = 0, FileBytes = 0;
    uint32_t SectionCount = kSectionCount;
    uint32_t ChannelCount = 0; // version 2: entries of the channel table, built-ins included
    struct Sec
    {
        uint64_t Offset, Bytes, Hash;
    } Secs[kSectionCount] = {};

    // The sizes of the sections the counts above fix (every one but 4, 6 and 7 in version 2,
    // every one in version 1); 0 for the others and for the sections a version lacks.
    uint64_t FixedBytes(uint32_t I) const
    {
        switch (I)
        {
        case kSecBlocks: return uint64_t(BlockCount) * kBlockEntryBytes;
        case kSecNodes: return Nodes * 4;
        case kSecFar: return FarPtrs * 8;
        case kSecAttrBase: return Version == 1 && AttrStride ? Nodes * 4 : 0;
        case kSecRecords: return Version == 1 ? Records * AttrStride : 0;
        case kSecChannels: return Version == 1 ? 0 : 4 + uint64_t(ChannelCount) * kChannelEntryBytes;
        case kSecPalette: return Version != 1 && (Flags & kFlagPalette) ? kPaletteBytes : 0;
        default: return 0;
        }
    }
    // Fills the section sizes (the fixed ones, then Records, Uniform and User for sections 4, 6
    // and 7 of version 2) and their offsets: the sections follow the header, in order.
    void Layout(uint64_t RecordBytes, uint64_t UniformBytes, uint64_t UserBytes)
    {
        HeaderBytes = HeaderBytesOf(Version);
        SectionCount = SectionCountOf(Version);
        uint64_t Off = HeaderBytes;
        for (uint32_t I = 0; I < kSectionCount; ++I)
        {
            Secs[I].Bytes = FixedBytes(I);
            if (Version != 1 && I == kSecRecords) Secs[I].Bytes = RecordBytes;
            if (Version != 1 && I == kSecUniform) Secs[I].Bytes = UniformBytes;
            if (Version != 1 && I == kSecUser) Secs[I].Bytes = UserBytes;
            Secs[I].Offset = I < SectionCount ? Off : 0;
            Off += Secs[I].Bytes;
        }
        FileBytes = Off;
    }
};

// Writes the header's H.HeaderBytes bytes, its checksum last.
void EncodeHeader(const SceneHeader& H, uint8_t* P);

// Checks a header (magic, version, checksum, every field and the sizes against the file size) and
// decodes it into H. Avail is what the source holds: at least kMaxHeaderBytes or the whole
// (shorter) file. SBR_ERROR_UNSUPPORTED for a newer version or another block size
// (H.EntriesPerBlock is then decoded), SBR_ERROR_CORRUPT otherwise. The version 2 sizes of
// sections 4, 6 and 7 depend on the block and channel tables: they are only bounded here, and the
// reader checks them exactly.
sbr_result CheckSceneHeader(const char* Fn, const char* Name, const uint8_t* P, size_t Avail, uint64_t FileSize,
                            SceneHeader& H);

// One entry of a version 2 channel table, decoded and checked on its own (names, types and
// reductions are checked with the whole table by AddChannels).
struct FileChannel
{
    char Name[32];
    uint8_t Type, Components, Reduction, Flags;
    ChannelValue Default, Root;
};
// Decodes the channel table section (Bytes bytes at P, as the header sized it) into Out[0..Count)
// and the checked table T (built-ins from the header's flags first, then the user channels through
// AddChannels with SBR_ERROR_CORRUPT), and the user channels' root values into Roots (indexed by
// channel). SBR_ERROR_CORRUPT naming the section, the entry and the field.
sbr_result DecodeChannelTable(const char* Fn, const char* Name, const SceneHeader& H, const uint8_t* P, size_t Bytes,
                              ChannelTable& T, ChannelValue* Roots);
// Encodes the scene's channel table (4 + 80 x count bytes) into Out.
void EncodeChannelTable(const sbr_svo& S, std::vector<uint8_t>& Out);

// True when the scene's blocks are in the canonical layout a fresh build produces (and a file
// holds); otherwise false with the first problem in Why. Threads: 0 for ThreadCount's default.
bool CheckCanonical(const sbr_svo& S, char* Why, size_t WhySize, uint32_t Threads);

} // namespace io
} // namespace sbr
