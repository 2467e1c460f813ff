// Channel tables: declaration checks, the public description, reductions and binary16 conversions
// (core/channels.h).
#include "core/channels.h"

#include "core/error.h"

#include <cmath>
#include <cstring>
#include <type_traits>

namespace sbr {

namespace {

// ---- binary16 ----------------------------------------------------------------------------------

// The binary16 pattern nearest to the binary interchange number with the given bits (MantBits
// fraction bits, ExpBits exponent bits), ties to even. Working on the bits keeps a NaN's payload
// (a conversion through the FPU may quiet a signalling NaN).
template <typename U, int MantBits, int ExpBits>
uint16_t ToHalf(U Bits)
{
    constexpr U MantMask = (U(1) << MantBits) - 1;
    constexpr int ExpMax = (1 << ExpBits) - 1;
    constexpr int Bias = (1 << (ExpBits - 1)) - 1;
    const uint16_t Sign = uint16_t(uint32_t(Bits >> (MantBits + ExpBits)) << 15);
    const int Exp = int((Bits >> MantBits) & U(ExpMax));
    const U Mant = Bits & MantMask;
    if (Exp == ExpMax)
    {
        if (Mant == 0) return uint16_t(Sign | 0x7C00u);
        const uint16_t Payload = uint16_t(Mant >> (MantBits - 10));
        return uint16_t(Sign | 0x7C00u | (Payload ? Payload : 0x200u));
    }
    if (Exp == 0) return Sign; // zero, or a subnormal far below half of the smallest binary16 subnormal
    const int E = Exp - Bias + 15; // the binary16 biased exponent
    if (E >= 31) return uint16_t(Sign | 0x7C00u);
    // Significand with its leading bit: the value is Sig * 2^(Exp - Bias - MantBits). A normal
    // result keeps 11 bits of it, a subnormal one (E <= 0) counts units of 2^-24.
    const U Sig = Mant | (U(1) << MantBits);
    const int Shift = MantBits - 10 + (E >= 1 ? 0 : 1 - E);
    if (Shift > MantBits + 1) return Sign; // below half of the smallest subnormal
    U Q = Sig >> Shift;
    const U Rem = Sig & ((U(1) << Shift) - 1), HalfWay = U(1) << (Shift - 1);
    if (Rem > HalfWay || (Rem == HalfWay && (Q & 1))) ++Q;
    // A normal result: (E << 10) + fraction, where a rounding carry (Q == 2048) moves into the
    // exponent and from exponent 30 to infinity. A subnormal one: Q itself (1024: the smallest normal).
    const uint32_t Out = E >= 1 ? (uint32_t(E) << 10) + uint32_t(Q) - 1024u : uint32_t(Q);
    return uint16_t(Sign | Out);
}

// ---- reductions --------------------------------------------------------------------------------

template <ChannelType T> struct Num;
template <> struct Num<ChannelType::U8> { using Raw = uint8_t; };
template <> struct Num<ChannelType::U16> { using Raw = uint16_t; };
template <> struct Num<ChannelType::U32> { using Raw = uint32_t; };
template <> struct Num<ChannelType::F16> { using Raw = uint16_t; };
template <> struct Num<ChannelType::F32> { using Raw = uint32_t; };

template <ChannelType T> using RawOf = typename Num<T>::Raw;

template <ChannelType T> RawOf<T> Load(const uint8_t* Values, uint32_t At)
{
    RawOf<T> V;
    std::memcpy(&V, Values + size_t(At) * sizeof(V), sizeof(V));
    return V;
}

template <ChannelType T> double ToDouble(RawOf<T> V)
{
    if constexpr (T == ChannelType::F16) return double(HalfToFloat(V));
    else if constexpr (T == ChannelType::F32)
    {
        float F;
        std::memcpy(&F, &V, 4);
        return double(F);
    }
    else return double(V);
}

template <ChannelType T> RawOf<T> FromMean(double M)
{
    if constexpr (T == ChannelType::F16) return DoubleToHalf(M);
    else if constexpr (T == ChannelType::F32)
    {
        const float F = float(M); // round to nearest even
        uint32_t V;
        std::memcpy(&V, &F, 4);
        return V;
    }
    else
    {
        constexpr double Max = double(RawOf<T>(~RawOf<T>(0)));
        const double R = std::floor(M + 0.5); // half up
        return !(R > 0) ? RawOf<T>(0) : R >= Max ? RawOf<T>(~RawOf<T>(0)) : RawOf<T>(R);
    }
}

// A key whose unsigned order is the numbers' order: integers as they are, finite floats by value
// with -0 below +0 (sign-magnitude bits to an offset order).
template <ChannelType T> RawOf<T> OrderKey(RawOf<T> V)
{
    if constexpr (IsFloat(T))
    {
        constexpr RawOf<T> SignBit = RawOf<T>(RawOf<T>(1) << (sizeof(RawOf<T>) * 8 - 1));
        return (V & SignBit) ? RawOf<T>(~V) : RawOf<T>(V | SignBit);
    }
    else return V;
}

template <ChannelType T>
void Mean(const uint8_t* Values, const float* Weights, uint32_t Count, uint32_t Components, uint8_t* Out)
{
    double Total = 0;
    for (uint32_t I = 0; I < Count; ++I) Total += double(Weights[I]);
    for (uint32_t K = 0; K < Components; ++K)
    {
        double Sum = 0;
        for (uint32_t I = 0; I < Count; ++I)
            Sum += double(Weights[I]) * ToDouble<T>(Load<T>(Values, I * Components + K));
        const RawOf<T> R = FromMean<T>(Sum / Total);
        std::memcpy(Out + K * sizeof(R), &R, sizeof(R));
    }
}

template <ChannelType T>
void Mode(const uint8_t* Values, const float* Weights, uint32_t Count, uint32_t Components, uint8_t* Out)
{
    const size_t Bytes = size_t(Components) * sizeof(RawOf<T>);
    // Distinct values by their first octant, with their summed weights.
    uint32_t First[kMaxReduceInputs];
    double Sum[kMaxReduceInputs];
    uint32_t Distinct = 0;
    for (uint32_t I = 0; I < Count; ++I)
    {
        uint32_t D = 0;
        while (D < Distinct && std::memcmp(Values + First[D] * Bytes, Values + I * Bytes, Bytes) != 0) ++D;
        if (D == Distinct) First[Distinct] = I, Sum[Distinct++] = 0;
        Sum[D] += double(Weights[I]);
    }
    const auto Smaller = [&](uint32_t A, uint32_t B) {
        for (uint32_t K = 0; K < Components; ++K)
        {
            const RawOf<T> X = Load<T>(Values, A * Components + K), Y = Load<T>(Values, B * Components + K);
            if (X != Y) return X < Y;
        }
        return false;
    };
    uint32_t Best = 0;
    for (uint32_t D = 1; D < Distinct; ++D)
        if (Sum[D] > Sum[Best] || (Sum[D] == Sum[Best] && Smaller(First[D], First[Best]))) Best = D;
    std::memcpy(Out, Values + First[Best] * Bytes, Bytes);
}

template <ChannelType T, bool Max>
void Extreme(const uint8_t* Values, const float*, uint32_t Count, uint32_t Components, uint8_t* Out)
{
    for (uint32_t K = 0; K < Components; ++K)
    {
        RawOf<T> Best = Load<T>(Values, K);
        for (uint32_t I = 1; I < Count; ++I)
        {
            const RawOf<T> V = Load<T>(Values, I * Components + K);
            if (Max ? OrderKey<T>(V) > OrderKey<T>(Best) : OrderKey<T>(V) < OrderKey<T>(Best)) Best = V;
        }
        std::memcpy(Out + K * sizeof(Best), &Best, sizeof(Best));
    }
}

template <ChannelType T>
void AnyOf(const uint8_t* Values, const float*, uint32_t Count, uint32_t Components, uint8_t* Out)
{
    for (uint32_t K = 0; K < Components; ++K)
    {
        RawOf<T> Or = 0;
        for (uint32_t I = 0; I < Count; ++I) Or = RawOf<T>(Or | Load<T>(Values, I * Components + K));
        std::memcpy(Out + K * sizeof(Or), &Or, sizeof(Or));
    }
}

using ReduceFn = void (*)(const uint8_t*, const float*, uint32_t, uint32_t, uint8_t*);

template <ChannelType T> ReduceFn ReducerOf(Reduction R)
{
    switch (R)
    {
    case Reduction::Mean: return &Mean<T>;
    case Reduction::Min: return &Extreme<T, false>;
    case Reduction::Max: return &Extreme<T, true>;
    case Reduction::Mode: if constexpr (!IsFloat(T)) return &Mode<T>; else return nullptr;
    case Reduction::Any: if constexpr (!IsFloat(T)) return &AnyOf<T>; else return nullptr;
    default: return nullptr;
    }
}

ReduceFn Reducer(ChannelType T, Reduction R)
{
    switch (T)
    {
    case ChannelType::U8: return ReducerOf<ChannelType::U8>(R);
    case ChannelType::U16: return ReducerOf<ChannelType::U16>(R);
    case ChannelType::U32: return ReducerOf<ChannelType::U32>(R);
    case ChannelType::F16: return ReducerOf<ChannelType::F16>(R);
    case ChannelType::F32: return ReducerOf<ChannelType::F32>(R);
    }
    return nullptr;
}

// ---- declarations ------------------------------------------------------------------------------

bool NameChar(char C, bool First)
{
    const bool Alpha = (C >= 'A' && C <= 'Z') || (C >= 'a' && C <= 'z') || C == '_';
    return Alpha || (!First && C >= '0' && C <= '9');
}

} // namespace

uint32_t TypeBytes(ChannelType Type)
{
    switch (Type)
    {
    case ChannelType::U8: return 1;
    case ChannelType::U16:
    case ChannelType::F16: return 2;
    case ChannelType::U32:
    case ChannelType::F32: return 4;
    }
    return 0;
}

const char* TypeName(ChannelType Type)
{
    switch (Type)
    {
    case ChannelType::U8: return "u8";
    case ChannelType::U16: return "u16";
    case ChannelType::U32: return "u32";
    case ChannelType::F16: return "f16";
    case ChannelType::F32: return "f32";
    }
    return "unknown";
}

const char* ReductionName(Reduction R)
{
    switch (R)
    {
    case Reduction::Mean: return "mean";
    case Reduction::Mode: return "mode";
    case Reduction::Min: return "min";
    case Reduction::Max: return "max";
    case Reduction::Any: return "any";
    case Reduction::BuiltinColour: return "colour";
    case Reduction::BuiltinNormal: return "normal";
    }
    return "unknown";
}

ChannelTable BuiltinChannels(bool Colour, bool Normal)
{
    ChannelTable T;
    const auto Put = [&](const char* Name, ChannelType Type, uint8_t Components, Reduction R, uint32_t Default) {
        Channel& C = T.Entries[T.Count++];
        C = Channel{};
        std::memcpy(C.Name, Name, std::strlen(Name) + 1);
        C.Type = Type, C.Components = Components, C.Reduce = R, C.Builtin = 1;
        std::memcpy(C.Default.Bytes, &Default, 4);
    };
    if (Colour) Put("colour", ChannelType::U8, 4, Reduction::BuiltinColour, 0xFFFFFFFFu);
    if (Normal) Put("normal", ChannelType::U32, 1, Reduction::BuiltinNormal, 0u);
    return T;
}

int FindChannel(const ChannelTable& Table, const char* Name)
{
    for (uint32_t I = 0; I < Table.Count; ++I)
        if (std::strcmp(Table.Entries[I].Name, Name) == 0) return int(I);
    return -1;
}

sbr_channel_info ChannelInfoOf(const Channel& C)
{
    sbr_channel_info I{};
    std::memcpy(I.Name, C.Name, sizeof I.Name);
    I.Type = sbr_channel_type(C.Type);
    I.Components = C.Components;
    I.Reduction = C.Builtin ? SBR_REDUCE_MEAN : sbr_reduction(C.Reduce);
    std::memcpy(&I.Default, C.Default.Bytes, sizeof I.Default);
    I.Builtin = C.Builtin;
    I.ValueBytes = ValueBytes(C);
    return I;
}

bool FiniteValue(const Channel& C, const void* Value)
{
    const uint8_t* P = static_cast<const uint8_t*>(Value);
    for (uint32_t K = 0; K < C.Components; ++K)
    {
        if (C.Type == ChannelType::F16)
        {
            uint16_t H;
            std::memcpy(&H, P + 2 * K, 2);
            if ((H & 0x7C00u) == 0x7C00u) return false;
        }
        else if (C.Type == ChannelType::F32)
        {
            float F;
            std::memcpy(&F, P + 4 * K, 4);
            if (!std::isfinite(F)) return false;
        }
    }
    return true;
}

sbr_result AddChannels(const char* Function, ChannelTable& Table, const ChannelDesc* Descs, uint32_t Count,
                       sbr_result Code)
{
    if (Count == 0) return SBR_OK;
    if (!Descs) return Fail(Code, "%s: Channels is NULL with ChannelCount %u", Function, Count);
    if (Count > kMaxChannels - Table.Count)
        return Fail(Code, "%s: %u channels with %u built-in exceed the limit of %u", Function, Count, Table.Count,
                    kMaxChannels);
    ChannelTable New = Table;
    for (uint32_t I = 0; I < Count; ++I)
    {
        const ChannelDesc& D = Descs[I];
        if (!D.Name) return Fail(Code, "%s: Channels[%u]: Name is NULL", Function, I);
        const size_t Len = std::strlen(D.Name);
        if (Len == 0) return Fail(Code, "%s: Channels[%u]: empty name", Function, I);
        if (Len > kMaxChannelNameBytes)
            return Fail(Code, "%s: Channels[%u]: name longer than %u bytes", Function, I, kMaxChannelNameBytes);
        for (size_t K = 0; K < Len; ++K)
            if (!NameChar(D.Name[K], K == 0))
                return Fail(Code, "%s: Channels[%u] \"%s\": bad name (letters, digits and '_', not starting with a digit)",
                            Function, I, D.Name);
        if (std::strcmp(D.Name, "colour") == 0 || std::strcmp(D.Name, "normal") == 0)
            return Fail(Code, "%s: Channels[%u] \"%s\": the name is reserved for the built-in channel", Function, I,
                        D.Name);
        const int Same = FindChannel(New, D.Name);
        if (Same >= int(Table.Count))
            return Fail(Code, "%s: Channels[%u] \"%s\": duplicate name (Channels[%u] has it)", Function, I, D.Name,
                        uint32_t(Same) - Table.Count);
        if (Same >= 0)
            return Fail(Code, "%s: Channels[%u] \"%s\": duplicate name (channel %d of the scene has it)", Function, I,
                        D.Name, Same);
        if (D.Type < uint32_t(ChannelType::U8) || D.Type > uint32_t(ChannelType::F32))
            return Fail(Code, "%s: Channels[%u] \"%s\": unknown type %u (u8 1, u16 2, u32 3, f16 4, f32 5)", Function,
                        I, D.Name, D.Type);
        const ChannelType Type = ChannelType(D.Type);
        const uint32_t Components = D.Components ? D.Components : 1;
        if (Components > kMaxComponents)
            return Fail(Code, "%s: Channels[%u] \"%s\": %u components (at most %u)", Function, I, D.Name, Components,
                        kMaxComponents);
        if (D.Reduction > uint32_t(Reduction::Any))
            return Fail(Code, "%s: Channels[%u] \"%s\": unknown reduction %u (mean 0, mode 1, min 2, max 3, any 4)",
                        Function, I, D.Name, D.Reduction);
        const Reduction R = Reduction(D.Reduction);
        if (IsFloat(Type) && (R == Reduction::Mode || R == Reduction::Any))
            return Fail(Code, "%s: Channels[%u] \"%s\": reduction %s needs an integer type, not %s", Function, I,
                        D.Name, ReductionName(R), TypeName(Type));
        if (std::strcmp(D.Name, "material") == 0 && (Type != ChannelType::U8 || Components != 1))
            return Fail(Code, "%s: Channels[%u] \"material\": must be u8 x 1 (the palette index), not %s x %u",
                        Function, I, TypeName(Type), Components);
        Channel& C = New.Entries[New.Count];
        C = Channel{};
        std::memcpy(C.Name, D.Name, Len + 1);
        C.Type = Type, C.Components = uint8_t(Components), C.Reduce = R, C.Builtin = 0;
        std::memcpy(C.Default.Bytes, D.Default.Bytes, ValueBytes(C));
        if (!FiniteValue(C, C.Default.Bytes))
            return Fail(Code, "%s: Channels[%u] \"%s\": the default is not a finite number", Function, I, D.Name);
        ++New.Count;
    }
    Table = New;
    return SBR_OK;
}

void ReduceValues(const Channel& C, const void* Values, const float* Weights, uint32_t Count, void* Out)
{
    const uint8_t* V = static_cast<const uint8_t*>(Values);
    const size_t Bytes = ValueBytes(C);
    bool Equal = true;
    for (uint32_t I = 1; I < Count && Equal; ++I) Equal = std::memcmp(V, V + I * Bytes, Bytes) == 0;
    const ReduceFn Fn = Equal ? nullptr : Reducer(C.Type, C.Reduce);
    if (Fn) Fn(V, Weights, Count, C.Components, static_cast<uint8_t*>(Out));
    else std::memcpy(Out, V, Bytes);
}

float HalfToFloat(uint16_t Half)
{
    const uint32_t Sign = uint32_t(Half >> 15) << 31, Exp = (Half >> 10) & 31u, Mant = Half & 0x3FFu;
    uint32_t Bits;
    if (Exp == 31) Bits = Sign | 0x7F800000u | Mant << 13;
    else if (Exp != 0) Bits = Sign | (Exp + 112u) << 23 | Mant << 13;
    else
    {
        const float F = std::ldexp(float(Mant), -24); // subnormal or zero: exact in float
        std::memcpy(&Bits, &F, 4);
        Bits |= Sign;
    }
    float F;
    std::memcpy(&F, &Bits, 4);
    return F;
}

uint16_t FloatToHalf(float Value)
{
    uint32_t Bits;
    std::memcpy(&Bits, &Value, 4);
    return ToHalf<uint32_t, 23, 8>(Bits);
}

uint16_t DoubleToHalf(double Value)
{
    uint64_t Bits;
    std::memcpy(&Bits, &Value, 8);
    return ToHalf<uint64_t, 52, 11>(Bits);
}

} // namespace sbr
