// The fuzz targets' view of their input: values taken from the front of the bytes, zero-filled
// once the input runs out (so every input, however short, is a complete one).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

namespace fuzz {

struct Reader
{
    const uint8_t* P;
    size_t N;
    template <typename T> T Get()
    {
        T V{};
        size_t K = N < sizeof(T) ? N : sizeof(T);
        if (K) std::memcpy(&V, P, K);
        P += K;
        N -= K;
        return V;
    }
};

} // namespace fuzz
