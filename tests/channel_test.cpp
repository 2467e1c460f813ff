// Channel tables (src/core/channels.h): every bad declaration gets its message; every reduction x
// type against a brute-force reference that expands each weight into that many copies of its value;
// binary16 decoding and rounding against references written from the IEEE 754 definition.
#include "core/channels.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <random>
#include <string>
#include <vector>

namespace {

using sbr::Channel;
using sbr::ChannelDesc;
using sbr::ChannelTable;
using sbr::ChannelType;
using sbr::Reduction;

// ---- binary16 references (IEEE 754-2008, 3.4 and 4.3.1) -------------------------------------

// The value of a binary16 pattern: (-1)^s 2^(e-15) (1 + m/1024), or (-1)^s 2^-14 (m/1024) when e = 0.
double RefHalfValue(uint16_t H)
{
    const int S = H >> 15, E = (H >> 10) & 31, M = H & 1023;
    double V;
    if (E == 31) V = M ? std::numeric_limits<double>::quiet_NaN() : std::numeric_limits<double>::infinity();
    else if (E == 0) V = std::ldexp(double(M), -24);
    else V = std::ldexp(1024.0 + M, E - 25);
    return S ? -V : V;
}

// Round to nearest, ties to even, as if the exponent range were unbounded, then overflow to
// infinity: among the non-negative finite patterns (increasing in value with the pattern) and the
// next one past the largest (0x7C00, standing for 2^16), the nearest to |X|; on a tie the even one.
uint16_t RefRoundToHalf(double X)
{
    const uint16_t Sign = std::signbit(X) ? 0x8000 : 0;
    const double A = std::fabs(X);
    if (A == std::numeric_limits<double>::infinity()) return Sign | 0x7C00;
    const auto Val = [](uint32_t P) { return P == 0x7C00 ? 65536.0 : RefHalfValue(uint16_t(P)); };
    uint32_t Lo = 0, Hi = 0x7C00; // Val(Lo) <= A, find the last such pattern below 0x7C00
    if (A >= Val(0x7BFF)) Lo = 0x7BFF;
    else
    {
        Hi = 0x7BFF;
        while (Hi - Lo > 1)
        {
            const uint32_t Mid = (Lo + Hi) / 2;
            (Val(Mid) <= A ? Lo : Hi) = Mid;
        }
    }
    if (A >= 65536.0) return Sign | 0x7C00;
    if (Val(Lo) == A) return uint16_t(Sign | Lo);
    const uint32_t Up = Lo + 1;
    const double Midpoint = (Val(Lo) + Val(Up)) / 2; // exact: both have at most 12 significant bits
    const uint32_t P = A < Midpoint ? Lo : A > Midpoint ? Up : (Lo % 2 == 0 ? Lo : Up);
    return uint16_t(Sign | P);
}

uint32_t FloatBits(float F)
{
    uint32_t B;
    std::memcpy(&B, &F, 4);
    return B;
}

float BitsFloat(uint32_t B)
{
    float F;
    std::memcpy(&F, &B, 4);
    return F;
}

TEST(Half, EveryPatternDecodesExactlyAndRoundTrips)
{
    for (uint32_t H = 0; H < 65536; ++H)
    {
        const float F = sbr::HalfToFloat(uint16_t(H));
        const double Ref = RefHalfValue(uint16_t(H));
        if (std::isnan(Ref))
        {
            ASSERT_TRUE(std::isnan(F)) << H;
            ASSERT_EQ(FloatBits(F) >> 31, H >> 15) << H;
            ASSERT_EQ((FloatBits(F) >> 13) & 1023u, H & 1023u) << H; // payload kept
        }
        else
        {
            ASSERT_EQ(double(F), Ref) << H;
            ASSERT_EQ(std::signbit(F), std::signbit(Ref)) << H;
        }
        ASSERT_EQ(sbr::FloatToHalf(F), H) << H;
    }
}

void ExpectRounds(double X)
{
    const uint16_t Ref = RefRoundToHalf(X);
    ASSERT_EQ(sbr::DoubleToHalf(X), Ref) << "double " << X;
    const float F = float(X);
    if (double(F) == X)
    {
        ASSERT_EQ(sbr::FloatToHalf(F), Ref) << "float " << X;
    }
}

TEST(Half, RoundsToNearestEvenAtEveryMidpoint)
{
    for (uint32_t P = 0; P < 0x7C00; ++P)
    {
        const double Lo = RefHalfValue(uint16_t(P)), Hi = P == 0x7BFF ? 65536.0 : RefHalfValue(uint16_t(P + 1));
        const double Mid = (Lo + Hi) / 2;
        for (double S : {1.0, -1.0})
        {
            for (double X : {Lo, Mid, Hi, (Lo + Mid) / 2, (Mid + Hi) / 2}) ExpectRounds(S * X);
            // Just either side of the midpoint, in double and in float precision.
            ExpectRounds(S * std::nextafter(Mid, 0.0));
            ExpectRounds(S * std::nextafter(Mid, 1e9));
            ExpectRounds(S * double(std::nextafter(float(Mid), 0.0f)));
            ExpectRounds(S * double(std::nextafter(float(Mid), 1e9f)));
        }
    }
    // Below half of the smallest subnormal, overflow, and the extremes.
    for (double X : {0.0, std::ldexp(1.0, -26), std::ldexp(1.0, -25), std::ldexp(1.0, -1074), 65519.99, 65520.0,
                     1e300, std::numeric_limits<double>::infinity(), double(std::numeric_limits<float>::max()),
                     double(std::numeric_limits<float>::denorm_min())})
    {
        ExpectRounds(X);
        ExpectRounds(-X);
    }
}

TEST(Half, RoundsRandomFloatsAndDoubles)
{
    std::mt19937_64 Rng(20);
    for (int I = 0; I < 1 << 18; ++I)
    {
        const uint32_t FB = uint32_t(Rng());
        const float F = BitsFloat(FB);
        const uint64_t DB = Rng();
        double D;
        std::memcpy(&D, &DB, 8);
        if (std::isnan(F))
        {
            const uint16_t H = sbr::FloatToHalf(F);
            ASSERT_TRUE(std::isnan(sbr::HalfToFloat(H)));
            ASSERT_EQ(H >> 15, FB >> 31);
            const uint32_t Top = (FB >> 13) & 1023u;
            ASSERT_EQ(H & 1023u, Top ? Top : 0x200u);
        }
        else
        {
            ASSERT_EQ(sbr::FloatToHalf(F), RefRoundToHalf(double(F))) << FB;
        }
        if (std::isnan(D))
        {
            ASSERT_TRUE(std::isnan(sbr::HalfToFloat(sbr::DoubleToHalf(D))));
        }
        else
        {
            ASSERT_EQ(sbr::DoubleToHalf(D), RefRoundToHalf(D)) << DB;
        }
        // Values in the binary16 range, where the rounding is not just to zero or infinity.
        const double R = std::ldexp(double(Rng() >> 11) / double(1ull << 53), int(Rng() % 44) - 27);
        ExpectRounds(R);
        ExpectRounds(double(float(R)));
    }
}

// ---- declarations ------------------------------------------------------------------------------

ChannelDesc Desc(const char* Name, uint32_t Type, uint32_t Components = 1, uint32_t R = 0)
{
    ChannelDesc D{};
    D.Name = Name, D.Type = Type, D.Components = Components, D.Reduction = R;
    return D;
}

struct BadCase
{
    const char* What;
    std::vector<ChannelDesc> Descs;
    const char* Message;
};

std::string LongName(size_t N) { return std::string(N, 'a'); }

TEST(ChannelDeclarations, EveryBadDeclarationIsRefusedWithItsMessage)
{
    static const std::string Name31 = LongName(31), Name32 = LongName(32);
    ChannelDesc NanDefault = Desc("rough", 5);
    const float Nan = std::numeric_limits<float>::quiet_NaN(), Inf = std::numeric_limits<float>::infinity();
    std::memcpy(NanDefault.Default.Bytes, &Nan, 4);
    ChannelDesc InfHalf = Desc("density", 4, 2);
    const uint16_t HalfOne = 0x3C00, HalfInf = 0x7C00;
    std::memcpy(NanDefault.Default.Bytes + 4, &Inf, 4); // past the value: not checked, not kept
    std::memcpy(InfHalf.Default.Bytes, &HalfOne, 2);
    std::memcpy(InfHalf.Default.Bytes + 2, &HalfInf, 2);
    const std::vector<BadCase> Cases = {
        {"NULL name", {Desc(nullptr, 1)}, "T: Channels[0]: Name is NULL"},
        {"empty name", {Desc("", 1)}, "T: Channels[0]: empty name"},
        {"name of 32 bytes", {Desc(Name32.c_str(), 1)}, "T: Channels[0]: name longer than 31 bytes"},
        {"leading digit", {Desc("ok", 1), Desc("2nd", 1)}, "T: Channels[1] \"2nd\": bad name"},
        {"bad character", {Desc("a-b", 1)}, "T: Channels[0] \"a-b\": bad name"},
        {"space", {Desc("a b", 1)}, "T: Channels[0] \"a b\": bad name"},
        {"reserved colour", {Desc("colour", 1, 4)}, "T: Channels[0] \"colour\": the name is reserved"},
        {"reserved normal", {Desc("normal", 3)}, "T: Channels[0] \"normal\": the name is reserved"},
        {"duplicate", {Desc("id", 1), Desc("x", 2), Desc("id", 1)},
         "T: Channels[2] \"id\": duplicate name (Channels[0] has it)"},
        {"type 0", {Desc("t", 0)}, "T: Channels[0] \"t\": unknown type 0"},
        {"type 6", {Desc("t", 6)}, "T: Channels[0] \"t\": unknown type 6"},
        {"5 components", {Desc("v", 5, 5)}, "T: Channels[0] \"v\": 5 components (at most 4)"},
        {"unknown reduction", {Desc("r", 1, 1, 5)}, "T: Channels[0] \"r\": unknown reduction 5"},
        {"mode on f32", {Desc("m", 5, 1, 1)}, "T: Channels[0] \"m\": reduction mode needs an integer type, not f32"},
        {"mode on f16", {Desc("m", 4, 3, 1)}, "T: Channels[0] \"m\": reduction mode needs an integer type, not f16"},
        {"any on f16", {Desc("a", 4, 1, 4)}, "T: Channels[0] \"a\": reduction any needs an integer type, not f16"},
        {"material u16", {Desc("material", 2, 1, 1)},
         "T: Channels[0] \"material\": must be u8 x 1 (the palette index), not u16 x 1"},
        {"material u8 x 2", {Desc("material", 1, 2, 1)},
         "T: Channels[0] \"material\": must be u8 x 1 (the palette index), not u8 x 2"},
        {"NaN default", {NanDefault}, "T: Channels[0] \"rough\": the default is not a finite number"},
        {"infinite f16 default", {InfHalf}, "T: Channels[0] \"density\": the default is not a finite number"},
    };
    for (const BadCase& C : Cases)
    {
        for (int Builtins = 0; Builtins < 2; ++Builtins)
        {
            ChannelTable T = sbr::BuiltinChannels(Builtins, Builtins);
            const uint32_t Before = T.Count;
            EXPECT_EQ(sbr::AddChannels("T", T, C.Descs.data(), uint32_t(C.Descs.size())), SBR_ERROR_INVALID_ARGUMENT)
                << C.What;
            EXPECT_EQ(std::string(SBR_GetLastError()).rfind(C.Message, 0), 0u)
                << C.What << ": " << SBR_GetLastError();
            EXPECT_EQ(T.Count, Before) << C.What << ": nothing added";
        }
    }
    // A file's table reports the same rules as corruption.
    ChannelTable T;
    const ChannelDesc Bad = Desc("t", 9);
    EXPECT_EQ(sbr::AddChannels("F", T, &Bad, 1, SBR_ERROR_CORRUPT), SBR_ERROR_CORRUPT);
    EXPECT_STREQ(SBR_GetLastError(), "F: Channels[0] \"t\": unknown type 9 (u8 1, u16 2, u32 3, f16 4, f32 5)");
    EXPECT_EQ(sbr::AddChannels("F", T, nullptr, 2), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_STREQ(SBR_GetLastError(), "F: Channels is NULL with ChannelCount 2");
    // Names are case-sensitive and the limit is 31 bytes: these are fine.
    const ChannelDesc Good[] = {Desc(Name31.c_str(), 1), Desc("Colour", 1, 4), Desc("_x9", 3, 4, 4),
                                Desc("material", 1, 0, 1)};
    EXPECT_EQ(sbr::AddChannels("F", T, Good, 4), SBR_OK) << SBR_GetLastError();
    EXPECT_EQ(T.Count, 4u);
    EXPECT_EQ(T.Entries[3].Components, 1u); // 0 means 1
    EXPECT_EQ(sbr::FindChannel(T, "material"), 3);
    EXPECT_EQ(sbr::FindChannel(T, "colour"), -1);
    // Against the existing table as well as earlier entries of the same call.
    const ChannelDesc Again = Desc("_x9", 1);
    EXPECT_EQ(sbr::AddChannels("F", T, &Again, 1), SBR_ERROR_INVALID_ARGUMENT);
    EXPECT_STREQ(SBR_GetLastError(), "F: Channels[0] \"_x9\": duplicate name (channel 2 of the scene has it)");
}

TEST(ChannelDeclarations, AtMost32ChannelsBuiltInsIncluded)
{
    std::vector<std::string> Names;
    for (int I = 0; I < 33; ++I) Names.push_back("c" + std::to_string(I));
    std::vector<ChannelDesc> Descs;
    for (const std::string& N : Names) Descs.push_back(Desc(N.c_str(), 1));
    for (int Builtins = 0; Builtins <= 2; ++Builtins)
    {
        const uint32_t Fit = 32 - Builtins;
        ChannelTable T = sbr::BuiltinChannels(Builtins >= 1, Builtins >= 2);
        ASSERT_EQ(T.Count, uint32_t(Builtins));
        ChannelTable Full = T;
        EXPECT_EQ(sbr::AddChannels("T", Full, Descs.data(), Fit), SBR_OK) << SBR_GetLastError();
        EXPECT_EQ(Full.Count, 32u);
        EXPECT_EQ(sbr::AddChannels("T", T, Descs.data(), Fit + 1), SBR_ERROR_INVALID_ARGUMENT);
        EXPECT_EQ(std::string(SBR_GetLastError()),
                  "T: " + std::to_string(Fit + 1) + " channels with " + std::to_string(Builtins) +
                      " built-in exceed the limit of 32");
        EXPECT_EQ(T.Count, uint32_t(Builtins));
        // One more on a full table.
        const ChannelDesc One = Desc("extra", 1);
        EXPECT_EQ(sbr::AddChannels("T", Full, &One, 1), SBR_ERROR_INVALID_ARGUMENT);
    }
}

TEST(ChannelDeclarations, TableEntriesAndSizes)
{
    const ChannelTable B = sbr::BuiltinChannels(true, true);
    ASSERT_EQ(B.Count, 2u);
    EXPECT_STREQ(B.Entries[0].Name, "colour");
    EXPECT_EQ(sbr::ValueBytes(B.Entries[0]), 4u);
    EXPECT_EQ(B.Entries[0].Reduce, Reduction::BuiltinColour);
    uint32_t White;
    std::memcpy(&White, B.Entries[0].Default.Bytes, 4);
    EXPECT_EQ(White, 0xFFFFFFFFu);
    EXPECT_STREQ(B.Entries[1].Name, "normal");
    EXPECT_EQ(sbr::ValueBytes(B.Entries[1]), 4u);
    EXPECT_EQ(sbr::BuiltinChannels(false, true).Entries[0].Reduce, Reduction::BuiltinNormal);
    EXPECT_EQ(sbr::BuiltinChannels(false, false).Count, 0u);

    const uint32_t Bytes[] = {0, 1, 2, 4, 2, 4};
    for (uint32_t Type = 1; Type <= 5; ++Type)
        for (uint32_t K = 0; K <= 4; ++K)
        {
            ChannelTable T;
            ChannelDesc D = Desc("v", Type, K, 2);
            std::memset(D.Default.Bytes, 0x3C, 16); // finite in f16 and f32
            ASSERT_EQ(sbr::AddChannels("T", T, &D, 1), SBR_OK) << SBR_GetLastError();
            const Channel& C = T.Entries[0];
            EXPECT_EQ(sbr::ValueBytes(C), Bytes[Type] * (K ? K : 1));
            for (uint32_t I = 0; I < 16; ++I)
                EXPECT_EQ(C.Default.Bytes[I], I < sbr::ValueBytes(C) ? 0x3C : 0) << "bytes past the value are zero";
        }
}

// ---- reductions against expanded copies ---------------------------------------------------------

// One component of a value as a comparable number: integers as they are, floats by value.
struct Number
{
    uint64_t Raw;
    double Value;
};

Number Component(ChannelType T, const uint8_t* V, uint32_t K)
{
    switch (T)
    {
    case ChannelType::U8: return {V[K], double(V[K])};
    case ChannelType::U16:
    case ChannelType::F16:
    {
        uint16_t X;
        std::memcpy(&X, V + 2 * K, 2);
        return {X, T == ChannelType::F16 ? RefHalfValue(X) : double(X)};
    }
    case ChannelType::U32:
    case ChannelType::F32:
    {
        uint32_t X;
        std::memcpy(&X, V + 4 * K, 4);
        return {X, T == ChannelType::F32 ? double(BitsFloat(X)) : double(X)};
    }
    }
    return {0, 0};
}

void PutComponent(ChannelType T, uint8_t* V, uint32_t K, uint64_t Raw)
{
    const uint32_t B = sbr::TypeBytes(T);
    std::memcpy(V + B * K, &Raw, B); // little-endian host
}

// The reference: the multiset holding Weight[i] copies of value i, reduced by the rule's
// definition (design 2.1), with exact integer arithmetic where the rule is exact.
std::vector<uint8_t> Reference(const Channel& C, const std::vector<std::vector<uint8_t>>& Values,
                               const std::vector<uint32_t>& Weights)
{
    std::vector<std::vector<uint8_t>> Copies;
    for (size_t I = 0; I < Values.size(); ++I)
        for (uint32_t W = 0; W < Weights[I]; ++W) Copies.push_back(Values[I]);
    const uint32_t Bytes = sbr::ValueBytes(C);
    std::vector<uint8_t> Out(Bytes, 0);
    if (std::all_of(Copies.begin(), Copies.end(), [&](const std::vector<uint8_t>& V) { return V == Copies[0]; }))
        return Copies[0];
    const ChannelType T = C.Type;
    if (C.Reduce == Reduction::Mode)
    {
        // Components as unsigned numbers: the map's order is "smaller value first".
        std::map<std::vector<uint64_t>, uint64_t> Count;
        for (const auto& V : Copies)
        {
            std::vector<uint64_t> Key;
            for (uint32_t K = 0; K < C.Components; ++K) Key.push_back(Component(T, V.data(), K).Raw);
            ++Count[Key];
        }
        auto Best = Count.begin();
        for (auto It = Count.begin(); It != Count.end(); ++It)
            if (It->second > Best->second) Best = It;
        for (uint32_t K = 0; K < C.Components; ++K) PutComponent(T, Out.data(), K, Best->first[K]);
        return Out;
    }
    for (uint32_t K = 0; K < C.Components; ++K)
    {
        uint64_t R = 0;
        if (C.Reduce == Reduction::Any)
            for (const auto& V : Copies) R |= Component(T, V.data(), K).Raw;
        else if (C.Reduce == Reduction::Min || C.Reduce == Reduction::Max)
        {
            // By value; of two equal values (floats: -0 and +0) min takes the negative one.
            const auto Less = [&](const std::vector<uint8_t>& A, const std::vector<uint8_t>& B) {
                const Number X = Component(T, A.data(), K), Y = Component(T, B.data(), K);
                if (X.Value != Y.Value) return X.Value < Y.Value;
                return std::signbit(X.Value) && !std::signbit(Y.Value);
            };
            const auto It = C.Reduce == Reduction::Min ? std::min_element(Copies.begin(), Copies.end(), Less)
                                                       : std::max_element(Copies.begin(), Copies.end(), Less);
            R = Component(T, It->data(), K).Raw;
        }
        else if (!sbr::IsFloat(T))
        {
            // Mean, half up: floor(S / n + 1/2) = floor((2S + n) / 2n), exactly.
            uint64_t S = 0; // at most 512 copies of 32-bit numbers
            for (const auto& V : Copies) S += Component(T, V.data(), K).Raw;
            const uint64_t N = Copies.size();
            R = uint64_t((2 * S + N) / (2 * N));
        }
        else
        {
            // Mean: the copies' sum (exact in double for the test's values) over their count,
            // then rounded to the type, to nearest even.
            double S = 0;
            for (const auto& V : Copies) S += Component(T, V.data(), K).Value;
            const double M = S / double(Copies.size());
            R = T == ChannelType::F16 ? RefRoundToHalf(M) : FloatBits(float(M));
        }
        PutComponent(T, Out.data(), K, R);
    }
    return Out;
}

// A random component of type T. Floats are k 2^e with |k| < 2^11 (f16: any finite pattern), so
// that every sum of the test's copies is exact in double; some are -0 and +0.
uint64_t RandomComponent(ChannelType T, std::mt19937_64& Rng)
{
    const uint64_t X = Rng();
    switch (T)
    {
    case ChannelType::U8: return X & 0xFF;
    case ChannelType::U16: return X & 0xFFFF;
    case ChannelType::U32: return (X & 3) == 0 ? 0xFFFFFFFFu - (X >> 32 & 15) : uint32_t(X >> 16); // near the top too
    case ChannelType::F16:
    {
        if ((X & 15) == 0) return (X >> 4 & 1) << 15; // +-0
        uint16_t H;
        do H = uint16_t(Rng()); while ((H & 0x7C00) == 0x7C00);
        return H;
    }
    case ChannelType::F32:
    {
        if ((X & 15) == 0) return (X >> 4 & 1) << 31;
        const double K = double(int64_t(X >> 8 & 0xFFF) - 2048), E = double(int(X >> 20 & 31) - 16);
        return FloatBits(float(std::ldexp(K, int(E))));
    }
    }
    return 0;
}

TEST(ChannelReductions, EveryReductionAndTypeMatchesExpandedCopies)
{
    std::mt19937_64 Rng(2020);
    const ChannelType Types[] = {ChannelType::U8, ChannelType::U16, ChannelType::U32, ChannelType::F16,
                                 ChannelType::F32};
    const Reduction Rules[] = {Reduction::Mean, Reduction::Mode, Reduction::Min, Reduction::Max, Reduction::Any};
    for (ChannelType T : Types)
        for (Reduction R : Rules)
        {
            if (sbr::IsFloat(T) && (R == Reduction::Mode || R == Reduction::Any)) continue;
            for (uint32_t Components = 1; Components <= 4; ++Components)
            {
                ChannelTable Table;
                const ChannelDesc D = Desc("v", uint32_t(T), Components, uint32_t(R));
                ASSERT_EQ(sbr::AddChannels("T", Table, &D, 1), SBR_OK);
                const Channel& C = Table.Entries[0];
                const uint32_t Bytes = sbr::ValueBytes(C);
                for (int Trial = 0; Trial < 800; ++Trial)
                {
                    // A few distinct values, so that modes and equal sets come up.
                    const uint32_t Count = 1 + uint32_t(Rng() % 8), Pool = 1 + uint32_t(Rng() % 4);
                    std::vector<std::vector<uint8_t>> Distinct(Pool, std::vector<uint8_t>(Bytes));
                    for (auto& V : Distinct)
                        for (uint32_t K = 0; K < Components; ++K) PutComponent(T, V.data(), K, RandomComponent(T, Rng));
                    std::vector<std::vector<uint8_t>> Values;
                    std::vector<uint32_t> Weights;
                    std::vector<uint8_t> Packed;
                    std::vector<float> FloatWeights;
                    for (uint32_t I = 0; I < Count; ++I)
                    {
                        Values.push_back(Distinct[Rng() % Pool]);
                        // Voxel counts of tree octants (powers of 8) and arbitrary ones (edited trees).
                        const uint32_t W = (Rng() & 1) ? 1u << (3 * (Rng() % 3)) : 1 + uint32_t(Rng() % 64);
                        Weights.push_back(W);
                        FloatWeights.push_back(float(W));
                        Packed.insert(Packed.end(), Values.back().begin(), Values.back().end());
                    }
                    std::vector<uint8_t> Got(Bytes, 0xEE);
                    sbr::ReduceValues(C, Packed.data(), FloatWeights.data(), Count, Got.data());
                    const std::vector<uint8_t> Want = Reference(C, Values, Weights);
                    ASSERT_EQ(Got, Want) << sbr::TypeName(T) << " x " << Components << " " << sbr::ReductionName(R)
                                         << ", trial " << Trial << ", " << Count << " values";
                }
            }
        }
}

TEST(ChannelReductions, IntegerMeanRoundsHalfUpAndModeTiesGoToTheSmallerValue)
{
    // Cases whose answer follows from the rule by hand, as a reading aid for the random test.
    ChannelTable T;
    const ChannelDesc D[] = {Desc("m", 1, 1, 0), Desc("id", 2, 2, 1), Desc("f", 5, 1, 2)};
    ASSERT_EQ(sbr::AddChannels("T", T, D, 3), SBR_OK);
    const float W11[] = {1, 1}, W13[] = {1, 3};
    uint8_t Out[16];
    const uint8_t Mean[] = {2, 3};
    sbr::ReduceValues(T.Entries[0], Mean, W11, 2, Out);
    EXPECT_EQ(Out[0], 3); // 2.5 rounds up
    sbr::ReduceValues(T.Entries[0], Mean, W13, 2, Out);
    EXPECT_EQ(Out[0], 3); // 2.75
    const uint16_t Ids[] = {7, 1, 5, 9}; // (7, 1) and (5, 9), equal weights: (5, 9) is smaller
    sbr::ReduceValues(T.Entries[1], Ids, W11, 2, Out);
    uint16_t Id[2];
    std::memcpy(Id, Out, 4);
    EXPECT_EQ(Id[0], 5);
    EXPECT_EQ(Id[1], 9);
    sbr::ReduceValues(T.Entries[1], Ids, W13, 2, Out); // (5, 9) covers more voxels
    std::memcpy(Id, Out, 4);
    EXPECT_EQ(Id[0], 5);
    const float Zeros[] = {0.0f, -0.0f};
    sbr::ReduceValues(T.Entries[2], Zeros, W11, 2, Out);
    float Min;
    std::memcpy(&Min, Out, 4);
    EXPECT_TRUE(Min == 0.0f && std::signbit(Min)); // min of +0 and -0 is -0
}

} // namespace
