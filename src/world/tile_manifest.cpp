// The tile store's manifest as text (tile_store.h): EncodeManifest and ParseManifest.
//
// Layout, one field per line in this order, each "key: value", then a checksum of everything
// before it (XXH3-64 as 16 hex digits), so that a damaged manifest reads as corrupt rather than
// as a store bound to something else:
//     sabre tile store
//     generator: <text>
//     parameters: <text>
//     tile_log2: <decimal>
//     voxel_size: <%.17g>
//     channels: <text> (the channel table, ChannelsText)
//     format_version: <decimal>
//     checksum: <hex>
// Text values escape '\' as "\\" and every byte below 0x20 or equal to 0x7F as "\xHH", so each
// value is one line and any byte string round-trips.
#include "world/tile_store.h"

#include "core/error.h"

#define XXH_INLINE_ALL
#include <xxhash.h>

#include <cerrno>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <algorithm>
#include <cstring>
#include <string>
#include <vector>

namespace sbr {

namespace {

constexpr const char* kTitle = "sabre tile store";
constexpr const char* kKeys[] = {"generator", "parameters", "tile_log2", "voxel_size", "channels", "format_version"};
constexpr size_t kKeyCount = sizeof(kKeys) / sizeof(kKeys[0]);
constexpr size_t kMaxManifestBytes = size_t(1) << 20;

std::string Escape(const std::string& S)
{
    std::string Out;
    Out.reserve(S.size());
    for (unsigned char C : S)
    {
        if (C == '\\')
            Out += "\\\\";
        else if (C < 0x20 || C == 0x7F)
        {
            char B[5];
            std::snprintf(B, sizeof B, "\\x%02X", unsigned(C));
            Out += B;
        }
        else
            Out += char(C);
    }
    return Out;
}

int HexDigit(char C)
{
    if (C >= '0' && C <= '9') return C - '0';
    if (C >= 'A' && C <= 'F') return C - 'A' + 10;
    return -1; // lower case is refused: the encoding is canonical
}

bool Unescape(const std::string& S, std::string* Out)
{
    Out->clear();
    for (size_t I = 0; I < S.size(); ++I)
    {
        const unsigned char C = static_cast<unsigned char>(S[I]);
        if (C < 0x20 || C == 0x7F) return false;
        if (C != '\\')
        {
            *Out += char(C);
            continue;
        }
        if (I + 1 < S.size() && S[I + 1] == '\\')
        {
            *Out += '\\';
            ++I;
            continue;
        }
        if (I + 3 >= S.size() || S[I + 1] != 'x') return false;
        const int H = HexDigit(S[I + 2]), L = HexDigit(S[I + 3]);
        if (H < 0 || L < 0) return false;
        const unsigned char V = static_cast<unsigned char>(H * 16 + L);
        if (V >= 0x20 && V != 0x7F) return false; // only what Escape writes
        *Out += char(V);
        I += 3;
    }
    return true;
}

// A decimal unsigned 32-bit number, canonical (no sign, no leading zero, no spaces).
bool ParseU32(const std::string& S, uint32_t* Out)
{
    if (S.empty() || S.size() > 10 || (S.size() > 1 && S[0] == '0')) return false;
    uint64_t V = 0;
    for (char C : S)
    {
        if (C < '0' || C > '9') return false;
        V = V * 10 + uint64_t(C - '0');
    }
    if (V > UINT32_MAX) return false;
    *Out = uint32_t(V);
    return true;
}

std::string FormatDouble(double V)
{
    char B[40];
    std::snprintf(B, sizeof B, "%.17g", V);
    return B;
}

// A double exactly as FormatDouble writes it.
bool ParseDouble(const std::string& S, double* Out)
{
    if (S.empty() || S.size() > 32) return false;
    errno = 0;
    char* End = nullptr;
    const double V = std::strtod(S.c_str(), &End);
    if (End != S.c_str() + S.size() || errno != 0 || !std::isfinite(V)) return false;
    if (FormatDouble(V) != S) return false;
    *Out = V;
    return true;
}

std::string ChecksumHex(const std::string& Body)
{
    char B[24];
    std::snprintf(B, sizeof B, "%016" PRIx64, uint64_t(XXH3_64bits(Body.data(), Body.size())));
    return B;
}

bool Refuse(std::string* Error, const std::string& Why)
{
    if (Error) *Error = "the manifest is corrupt: " + Why;
    return false;
}

} // namespace

std::string ChannelsText(const ChannelTable& T)
{
    std::string Out;
    for (uint32_t I = 0; I < T.Count; ++I)
    {
        const Channel& C = T.Entries[I];
        if (I) Out += ',';
        Out += C.Name;
        if (C.Builtin) continue;
        char Head[64];
        std::snprintf(Head, sizeof Head, ":%s:%u:%s:", TypeName(C.Type), unsigned(C.Components), ReductionName(C.Reduce));
        Out += Head;
        for (uint32_t B = 0; B < ValueBytes(C); ++B)
        {
            char H[3];
            std::snprintf(H, sizeof H, "%02x", unsigned(C.Default.Bytes[B]));
            Out += H;
        }
    }
    return Out;
}

bool ParseChannelsText(const std::string& Text, ChannelTable* Out, std::string* Error)
{
    const auto No = [&](const std::string& Why) {
        if (Error) *Error = Why;
        return false;
    };
    std::vector<std::string> Parts;
    for (size_t Start = 0; Start <= Text.size() && !Text.empty();)
    {
        const size_t End = std::min(Text.find(',', Start), Text.size());
        Parts.push_back(Text.substr(Start, End - Start));
        Start = End + 1;
    }
    if (Parts.size() > kMaxChannels) return No("channels: more than " + std::to_string(kMaxChannels) + " channels");
    size_t P = 0;
    const bool Colour = P < Parts.size() && Parts[P] == "colour";
    if (Colour) ++P;
    const bool Normal = P < Parts.size() && Parts[P] == "normal";
    if (Normal) ++P;
    ChannelTable T = BuiltinChannels(Colour, Normal);
    std::vector<std::string> Names(Parts.size());
    std::vector<ChannelDesc> Descs;
    for (; P < Parts.size(); ++P)
    {
        // name:type:components:reduction:default
        std::vector<std::string> F;
        for (size_t Start = 0;;)
        {
            const size_t End = Parts[P].find(':', Start);
            F.push_back(Parts[P].substr(Start, End == std::string::npos ? std::string::npos : End - Start));
            if (End == std::string::npos) break;
            Start = End + 1;
        }
        const std::string Which = "channels: entry " + std::to_string(P) + " \"" + Parts[P] + "\"";
        if (F.size() != 5) return No(Which + " is not name:type:components:reduction:default");
        ChannelDesc D{};
        Names[P] = F[0];
        D.Name = Names[P].c_str();
        for (uint32_t Ty = 1; Ty <= 5; ++Ty)
            if (F[1] == TypeName(ChannelType(Ty))) D.Type = Ty;
        for (uint32_t R = 0; R <= 4; ++R)
            if (F[3] == ReductionName(Reduction(R))) D.Reduction = R + 1;
        if (!D.Type) return No(Which + ": unknown type");
        if (!D.Reduction) return No(Which + ": unknown reduction");
        --D.Reduction;
        if (F[2].size() != 1 || F[2][0] < '1' || F[2][0] > '4') return No(Which + ": components is not 1..4");
        D.Components = uint32_t(F[2][0] - '0');
        const size_t Bytes = size_t(TypeBytes(ChannelType(D.Type))) * D.Components;
        if (F[4].size() != 2 * Bytes) return No(Which + ": the default is not " + std::to_string(Bytes) + " hex bytes");
        for (size_t B = 0; B < Bytes; ++B)
        {
            unsigned V = 0;
            for (size_t K = 0; K < 2; ++K)
            {
                const char Ch = F[4][2 * B + K];
                const int Digit = Ch >= '0' && Ch <= '9' ? Ch - '0' : Ch >= 'a' && Ch <= 'f' ? Ch - 'a' + 10 : -1;
                if (Digit < 0) return No(Which + ": the default is not lowercase hex");
                V = V * 16 + unsigned(Digit);
            }
            D.Default.Bytes[B] = uint8_t(V);
        }
        Descs.push_back(D);
    }
    if (!Descs.empty() && AddChannels("channels", T, Descs.data(), uint32_t(Descs.size()), SBR_ERROR_CORRUPT) != SBR_OK)
        return No(SBR_GetLastError());
    if (ChannelsText(T) != Text) return No("channels: \"" + Text + "\" is not a channel table in canonical form");
    if (Out) *Out = T;
    return true;
}

std::string EncodeManifest(const StoreManifest& M)
{
    const std::string Values[kKeyCount] = {Escape(M.Generator),        Escape(M.Parameters),
                                           std::to_string(M.TileLog2), FormatDouble(M.VoxelSize),
                                           Escape(M.Channels),         std::to_string(M.FormatVersion)};
    std::string Body = std::string(kTitle) + "\n";
    for (size_t I = 0; I < kKeyCount; ++I) Body += std::string(kKeys[I]) + ": " + Values[I] + "\n";
    return Body + "checksum: " + ChecksumHex(Body) + "\n";
}

sbr_result ParseManifest(const std::string& Text, StoreManifest* Out, std::string* Error)
{
    const auto Corrupt = [&](const std::string& Why) {
        Refuse(Error, Why);
        return SBR_ERROR_CORRUPT;
    };
    if (!Out) return SBR_ERROR_NULL_POINTER;
    if (Text.size() > kMaxManifestBytes) return Corrupt("it is larger than 1 MiB");
    // Split into lines; every line, the last included, ends with '\n'.
    std::vector<std::string> Lines;
    size_t Start = 0;
    while (Start < Text.size())
    {
        const size_t End = Text.find('\n', Start);
        if (End == std::string::npos) return Corrupt("the last line is not terminated (truncated?)");
        Lines.push_back(Text.substr(Start, End - Start));
        Start = End + 1;
    }
    if (Lines.size() != kKeyCount + 2)
        return Corrupt("it has " + std::to_string(Lines.size()) + " lines, not " + std::to_string(kKeyCount + 2));
    if (Lines[0] != kTitle) return Corrupt("the first line is not \"" + std::string(kTitle) + "\"");
    std::string Values[kKeyCount + 1];
    for (size_t I = 0; I <= kKeyCount; ++I)
    {
        const std::string Key = std::string(I < kKeyCount ? kKeys[I] : "checksum") + ": ";
        const std::string& L = Lines[I + 1];
        if (L.compare(0, Key.size(), Key) != 0) return Corrupt("line " + std::to_string(I + 2) + " is not \"" + Key + "...\"");
        Values[I] = L.substr(Key.size());
    }
    const size_t BodyBytes = Text.size() - (Lines.back().size() + 1);
    if (Values[kKeyCount] != ChecksumHex(Text.substr(0, BodyBytes))) return Corrupt("checksum mismatch");
    StoreManifest M;
    if (!Unescape(Values[0], &M.Generator)) return Corrupt("bad escape in generator");
    if (!Unescape(Values[1], &M.Parameters)) return Corrupt("bad escape in parameters");
    if (!ParseU32(Values[2], &M.TileLog2)) return Corrupt("tile_log2 is not a number");
    if (!ParseDouble(Values[3], &M.VoxelSize)) return Corrupt("voxel_size is not a number");
    if (!Unescape(Values[4], &M.Channels)) return Corrupt("bad escape in channels");
    std::string Why;
    if (!ParseChannelsText(M.Channels, nullptr, &Why)) return Corrupt(Why);
    if (!ParseU32(Values[5], &M.FormatVersion)) return Corrupt("format_version is not a number");
    *Out = M;
    if (Error) Error->clear();
    return SBR_OK;
}

} // namespace sbr
