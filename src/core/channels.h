// Channel tables (docs/design/attributes.md, 2.1): the types, the declaration checks, the value
// sizes, the level-of-detail reductions and the IEEE binary16 conversions. The build, the edits,
// io and trace all use these, so a channel's rules have one definition.
//
// A value is Components numbers of one type, packed in native byte order (ValueBytes() bytes,
// at most 16). f16 numbers are IEEE binary16 bit patterns.
#pragma once

#include "sabre/sabre.h"

#include <cstddef>
#include <cstdint>

namespace sbr {

// The numbers mirror the proposed public sbr_channel_type and sbr_reduction (design 2.11), so a
// public value converts by a cast.
enum class ChannelType : uint8_t { U8 = 1, U16 = 2, U32 = 3, F16 = 4, F32 = 5 };
enum class Reduction : uint8_t
{
    Mean = 0,
    Mode = 1,
    Min = 2,
    Max = 3,
    Any = 4,
    // The built-ins' rules (design 2.3), computed by SummariseAttributes and the edits' summaries,
    // never by ReduceValues; a declaration cannot name them.
    BuiltinColour = 0x80,
    BuiltinNormal = 0x81,
};

constexpr uint32_t kMaxChannels = 32;       // built-ins included; a uint32_t mask names any set
constexpr uint32_t kMaxChannelNameBytes = 31;
constexpr uint32_t kMaxComponents = 4;
constexpr uint32_t kMaxValueBytes = 16;
constexpr uint32_t kMaxReduceInputs = 8;    // the occupied octants of one node

struct ChannelValue
{
    alignas(4) uint8_t Bytes[kMaxValueBytes];
};

// One declaration as a caller gives it (the proposed sbr_channel_desc). Type and Reduction are
// plain numbers so that unknown values reach the checks; Components 0 means 1.
struct ChannelDesc
{
    const char* Name;
    uint32_t Type;
    uint32_t Components;
    uint32_t Reduction;
    ChannelValue Default;
};

// One checked entry of a table. Default holds ValueBytes bytes and zeros after them.
struct Channel
{
    char Name[kMaxChannelNameBytes + 1];
    ChannelType Type;
    uint8_t Components;
    Reduction Reduce;
    uint8_t Builtin; // 1 for colour and normal
    ChannelValue Default;
};

// A scene's ordered table: the built-ins first (colour, then normal, where present), then the user
// channels in declaration order.
struct ChannelTable
{
    uint32_t Count = 0;
    Channel Entries[kMaxChannels];
};

uint32_t TypeBytes(ChannelType Type);
inline uint32_t ValueBytes(const Channel& C) { return TypeBytes(C.Type) * C.Components; }
constexpr bool IsFloat(ChannelType Type) { return Type == ChannelType::F16 || Type == ChannelType::F32; }
const char* TypeName(ChannelType Type);      // "u8", ..., "f32"
const char* ReductionName(Reduction R);      // "mean", ..., "any", "colour", "normal"

// The table of a scene with the given built-ins and no user channels. The colour default is opaque
// white (0xFFFFFFFF); the normal default 0 means "derived from the neighbours".
ChannelTable BuiltinChannels(bool Colour, bool Normal);

// Checks Descs[0..Count) and appends them to Table, all or nothing. On a bad declaration returns
// Code (SBR_ERROR_INVALID_ARGUMENT for callers, SBR_ERROR_CORRUPT for a file's table) with a
// message "Function: Channels[i] "name": <rule>" and leaves Table unchanged. Checked: the name
// ([A-Za-z_][A-Za-z0-9_]*, 1..31 bytes, not "colour" or "normal", not already in the table or
// earlier in Descs), the type (1..5), the components (0..4), the reduction (0..4; mode and any only
// on integer types), the total count (<= kMaxChannels), "material" (u8 x 1 only), and the default
// (float numbers finite).
sbr_result AddChannels(const char* Function, ChannelTable& Table, const ChannelDesc* Descs, uint32_t Count,
                       sbr_result Code = SBR_ERROR_INVALID_ARGUMENT);

// Index of the channel called Name, or -1.
int FindChannel(const ChannelTable& Table, const char* Name);

// C as the API describes it (SBR_GetChannelInfo, SBR_GetWorldChannels, SBR_ReadSceneFileChannels):
// the built-ins report SBR_REDUCE_MEAN; Bytes and UniformBlocks are 0 (a scene's call adds them).
sbr_channel_info ChannelInfoOf(const Channel& C);

// True when Value's float numbers are all finite (always true for integer types). Writes and
// samples of non-finite numbers are refused, so the reductions only see finite ones.
bool FiniteValue(const Channel& C, const void* Value);

// The record of an interior octant from the Count (1..8) occupied octants below it: Values holds
// Count packed values (ValueBytes(C) each), Weights the voxels each covers (rounded to float, > 0).
// Writes ValueBytes(C) bytes to Out. Rules (design 2.1):
// - every value equal (raw bytes): that value;
// - mean: sum(w v) / sum(w) per component in double; integers round half up and clamp, floats
//   round to nearest even;
// - mode (integers): the value with the largest summed weight; a tie goes to the smaller value,
//   components compared in order as unsigned integers;
// - min / max: per component; floats by value with -0 below +0;
// - any (integers): bitwise OR per component, weights ignored.
// C must be a user channel (not a built-in).
void ReduceValues(const Channel& C, const void* Values, const float* Weights, uint32_t Count, void* Out);

// IEEE binary16. HalfToFloat is exact. FloatToHalf and DoubleToHalf round to nearest, ties to
// even, overflow to infinity; a NaN keeps its sign and the top 10 bits of its payload (a payload
// that would become 0 becomes 0x200), so FloatToHalf(HalfToFloat(h)) == h for every pattern h.
float HalfToFloat(uint16_t Half);
uint16_t FloatToHalf(float Value);
uint16_t DoubleToHalf(double Value);

} // namespace sbr
