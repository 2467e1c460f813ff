// The scene file header: encoding, decoding and the checks a header passes before a reader trusts
// any count in it.
#include "core/error.h"
#include "io/scene_format.h"

#define XXH_INLINE_ALL
#include <xxhash.h>

#include <cmath>
#include <cstdio>

namespace sbr {
namespace io {

void EncodeHeader(const SceneHeader& H, uint8_t* P)
{
    const uint32_t Bytes = HeaderBytesOf(H.Version), Count = SectionCountOf(H.Version);
    std::memset(P, 0, Bytes);
    std::memcpy(P, kSceneMagic, 8);
    Put32(P + 8, H.Version);
    Put32(P + 12, Bytes);
    Put32(P + 16, H.EntriesPerBlock);
    Put32(P + 20, H.MaxDepth);
    Put32(P + 24, uint32_t(H.ScaleExponent));
    Put32(P + 28, H.Flags);
    for (int I = 0; I < 3; ++I) PutF64(P + 32 + 8 * I, H.Origin[I]);
    PutF64(P + 56, H.VoxelSize);
    Put32(P + 64, H.AttrStride);
    Put32(P + 68, H.BlockCount);
    Put32(P + 72, H.RootBlock);
    Put32(P + 76, H.RootSlot);
    Put32(P + 80, H.RootAttr[0]);
    Put32(P + 84, H.RootAttr[1]);
    Put64(P + 88, H.Nodes);
    Put64(P + 96, H.FarPtrs);
    Put64(P + 104, H.Records);
    Put64(P + 112, H.FileBytes);
    Put32(P + 120, Count);
    if (H.Version != 1) Put32(P + 124, H.ChannelCount);
    for (uint32_t I = 0; I < Count; ++I)
    {
        Put64(P + 128 + 24 * I, H.Secs[I].Offset);
        Put64(P + 136 + 24 * I, H.Secs[I].Bytes);
        Put64(P + 144 + 24 * I, H.Secs[I].Hash);
    }
    Put64(P + Bytes - 8, XXH3_64bits(P, Bytes - 8));
}

namespace {

void Decode(const uint8_t* P, SceneHeader& H)
{
    H.Version = Get32(P + 8);
    H.HeaderBytes = Get32(P + 12);
    H.EntriesPerBlock = Get32(P + 16);
    H.MaxDepth = Get32(P + 20);
    H.ScaleExponent = int32_t(Get32(P + 24));
    H.Flags = Get32(P + 28);
    for (int I = 0; I < 3; ++I) H.Origin[I] = GetF64(P + 32 + 8 * I);
    H.VoxelSize = GetF64(P + 56);
    H.AttrStride = Get32(P + 64);
    H.BlockCount = Get32(P + 68);
    H.RootBlock = Get32(P + 72);
    H.RootSlot = Get32(P + 76);
    H.RootAttr[0] = Get32(P + 80);
    H.RootAttr[1] = Get32(P + 84);
    H.Nodes = Get64(P + 88);
    H.FarPtrs = Get64(P + 96);
    H.Records = Get64(P + 104);
    H.FileBytes = Get64(P + 112);
    H.SectionCount = Get32(P + 120);
    H.ChannelCount = H.Version == 1 ? 0 : Get32(P + 124);
    const uint32_t Count = SectionCountOf(H.Version);
    for (uint32_t I = 0; I < kSectionCount; ++I)
    {
        H.Secs[I] = SceneHeader::Sec{0, 0, 0};
        if (I >= Count) continue;
        H.Secs[I].Offset = Get64(P + 128 + 24 * I);
        H.Secs[I].Bytes = Get64(P + 136 + 24 * I);
        H.Secs[I].Hash = Get64(P + 144 + 24 * I);
    }
}

} // namespace

sbr_result CheckSceneHeader(const char* Fn, const char* Name, const uint8_t* P, size_t Avail, uint64_t FileSize,
                            SceneHeader& H)
{
    auto Corrupt = [&](const char* Why) { return Fail(SBR_ERROR_CORRUPT, "%s: %s: %s", Fn, Name, Why); };
    if (FileSize == 0) return Corrupt("the file is empty");
    if (Avail < 8 || std::memcmp(P, kSceneMagic, 8) != 0) return Corrupt("not a Sabre scene file (wrong magic number)");
    if (Avail < 16) return Corrupt("truncated header");
    uint32_t Version = Get32(P + 8);
    if (Version == 0) return Corrupt("format version 0 is invalid");
    if (Version > kSceneVersion)
        return Fail(SBR_ERROR_UNSUPPORTED,
                    "%s: %s: format version %u is newer than this library reads (%u): use a newer Sabre", Fn, Name,
                    Version, kSceneVersion);
    const uint32_t HeadBytes = HeaderBytesOf(Version);
    if (Get32(P + 12) != HeadBytes) return Corrupt("wrong header size");
    if (Avail < HeadBytes) return Corrupt("truncated header");
    if (Get64(P + HeadBytes - 8) != XXH3_64bits(P, HeadBytes - 8)) return Corrupt("header checksum mismatch");
    Decode(P, H);
    if (H.EntriesPerBlock != kEntriesPerBlock)
        return Fail(SBR_ERROR_UNSUPPORTED,
                    "%s: %s: written with %u nodes per block; this library was built with %u (SABRE_ENTRIES_PER_BLOCK)",
                    Fn, Name, H.EntriesPerBlock, kEntriesPerBlock);
    if (H.MaxDepth < 1 || H.MaxDepth > SBR_MAX_DEPTH) return Corrupt("depth out of range");
    if (H.ScaleExponent < SBR_MIN_SCALE_EXPONENT || H.ScaleExponent > SBR_MAX_SCALE_EXPONENT)
        return Corrupt("scale exponent out of range");
    const uint32_t Known =
        Version == 1 ? (kFlagColour | kFlagNormal) : (kFlagColour | kFlagNormal | kFlagUser | kFlagPalette);
    if (H.Flags & ~Known) return Corrupt("unknown flags");
    for (double O : H.Origin)
        if (!std::isfinite(O)) return Corrupt("origin is not finite");
    if (!(H.VoxelSize > 0) || !std::isfinite(H.VoxelSize)) return Corrupt("voxel size is not finite and positive");
    const uint32_t Builtins = uint32_t((H.Flags & kFlagColour) != 0) + uint32_t((H.Flags & kFlagNormal) != 0);
    if (H.AttrStride != 4 * Builtins) return Corrupt("attribute record size does not match the attributes");
    if (H.SectionCount != SectionCountOf(Version)) return Corrupt("wrong section count");
    if (Version != 1)
    {
        if (H.ChannelCount > kMaxChannels) return Corrupt("channel table: the count is above the limit of 32");
        if ((H.ChannelCount > Builtins) != ((H.Flags & kFlagUser) != 0) || H.ChannelCount < Builtins)
            return Corrupt("channel table: the count does not match the flags");
        for (uint32_t At = 128 + 24 * kSectionCount; At < HeadBytes - 8; ++At)
            if (P[At]) return Corrupt("reserved header bytes are not zero");
    }
    if (H.BlockCount == 0) return Corrupt("no blocks");
    if (H.RootBlock >= H.BlockCount) return Corrupt("root block out of range");
    // Every count is bounded by the file size before any arithmetic can overflow.
    if (H.Nodes > FileSize || H.FarPtrs > FileSize || H.Records > FileSize) return Corrupt("counts exceed the file size");
    if (H.Nodes < H.BlockCount || H.Nodes > uint64_t(H.BlockCount) * kEntriesPerBlock)
        return Corrupt("node count does not fit the blocks");
    if (H.FarPtrs > H.Nodes) return Corrupt("more far pointers than nodes");
    const bool HasRecords = H.AttrStride != 0 || (H.Flags & kFlagUser) != 0;
    if (H.Records > 8 * H.Nodes || (!HasRecords && H.Records != 0)) return Corrupt("wrong attribute record count");
    // The sections follow the header in order; the counts fix every size but, in version 2, those
    // of sections 4, 6 and 7 (bounded here, checked exactly against the tables by the reader).
    uint64_t Off = HeadBytes;
    for (uint32_t I = 0; I < H.SectionCount; ++I)
    {
        const bool Free = Version != 1 && (I == kSecRecords || I == kSecUniform || I == kSecUser);
        const uint64_t Bytes = Free ? H.Secs[I].Bytes : H.FixedBytes(I);
        const bool Bad = H.Secs[I].Offset != Off || H.Secs[I].Bytes != Bytes || Bytes > FileSize ||
                         (I == kSecRecords && Bytes > H.Records * H.AttrStride) ||
                         (I == kSecUniform && Bytes % kUniformValueBytes != 0);
        if (Bad)
            return Fail(SBR_ERROR_CORRUPT, "%s: %s: %s section has the wrong offset or size", Fn, Name, kSectionNames[I]);
        Off += Bytes;
    }
    if (Off != H.FileBytes) return Corrupt("recorded file size does not match the sections");
    if (H.FileBytes != FileSize)
    {
        char Why[128];
        std::snprintf(Why, sizeof Why, "file is %llu bytes, its header says %llu (%s)", (unsigned long long)FileSize,
                      (unsigned long long)H.FileBytes, FileSize < H.FileBytes ? "truncated" : "trailing data");
        return Corrupt(Why);
    }
    return SBR_OK;
}

} // namespace io
} // namespace sbr
