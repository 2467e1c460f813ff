// A palette with every field in use, for the benchmarks (W9) and the tests that shade from one:
// albedo, roughness and metalness spread over [0, 1] by a hash of (entry, field, seed), an
// emission on every fifth entry, and optionally a user word per entry. Public API only, so that
// the tests can include it too (bench/ includes only its own files).
#pragma once

#include <sabre/sabre.h>

#include <cstdint>
#include <vector>

namespace fixture {

inline std::vector<sbr_palette_entry> SpreadPalette(uint32_t Seed, bool UserWords = false)
{
    std::vector<sbr_palette_entry> P(SBR_PALETTE_SIZE);
    for (uint32_t I = 0; I < SBR_PALETTE_SIZE; ++I)
    {
        auto U = [&](uint32_t K) {
            uint32_t H = (I * 0x9E3779B1u) ^ (K * 0x85EBCA77u) ^ (Seed * 0xC2B2AE3Du);
            H ^= H >> 15;
            H *= 0x2C1B3C6Du;
            H ^= H >> 12;
            return float(H % 1001u) / 1000.0f;
        };
        P[I].Albedo = {U(0), U(1), U(2)};
        P[I].Roughness = U(3);
        P[I].Metalness = U(4);
        if (I % 5 == 0) P[I].Emission = {0.3f * U(5), 0.2f * U(6), 0.25f * U(7)};
        if (UserWords) P[I].User = I * 977u;
    }
    return P;
}

} // namespace fixture
