// Pieces the tests share: a scene owner, a progress callback recorder, and the hashed cell
// attributes the ray-casting and rendering noise scenes store (colour and normal from the cell's
// corner and size, so a test can recompute what any hit cell must hold).
#pragma once

#include "sabre/sabre.h"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <thread>
#include <vector>

namespace sbr_test {

// Standard base64 (RFC 4648, padded) of B: the data: URIs of the glTF files tests write.
inline std::string Base64(const std::vector<uint8_t>& B)
{
    static const char* T = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string O;
    for (size_t I = 0; I < B.size(); I += 3)
    {
        uint32_t V = uint32_t(B[I]) << 16 | (I + 1 < B.size() ? uint32_t(B[I + 1]) << 8 : 0) | (I + 2 < B.size() ? B[I + 2] : 0);
        O += T[V >> 18 & 63];
        O += T[V >> 12 & 63];
        O += I + 1 < B.size() ? T[V >> 6 & 63] : '=';
        O += I + 2 < B.size() ? T[V & 63] : '=';
    }
    return O;
}

// A 20 x 20 grid of quads over [0,1]^2 at z = 0.5 as positions and uint16 triangle indices, and
// with Far one more triangle reaching out to x = 1e6 (an outlier vertex).
inline void OutlierGrid(bool Far, std::vector<float>& Pos, std::vector<uint16_t>& Idx)
{
    Pos.clear();
    Idx.clear();
    const int N = 20;
    for (int Y = 0; Y <= N; ++Y)
        for (int X = 0; X <= N; ++X) Pos.insert(Pos.end(), {float(X) / N, float(Y) / N, 0.5f});
    for (int Y = 0; Y < N; ++Y)
        for (int X = 0; X < N; ++X)
        {
            const uint16_t A = uint16_t(Y * (N + 1) + X), B = uint16_t(A + 1), C = uint16_t(A + N + 1), D = uint16_t(C + 1);
            Idx.insert(Idx.end(), {A, B, D, A, D, C});
        }
    if (!Far) return;
    Pos.insert(Pos.end(), {1e6f, 0.5f, 0.5f});
    Idx.insert(Idx.end(), {0, 1, uint16_t(Pos.size() / 3 - 1)});
}

// A file in the tests' output folder. The default and the tiny-block build of a test run side by
// side under ctest -j: each gets its own name.
inline std::string OutputFile(const std::string& Name)
{
#ifdef SVO_ENTRIES_PER_BLOCK
    return std::string(SABRE_TEST_OUTPUT_DIR) + "/" + std::to_string(SVO_ENTRIES_PER_BLOCK) + "_" + Name;
#else
    return std::string(SABRE_TEST_OUTPUT_DIR) + "/" + Name;
#endif
}

struct SceneHandle
{
    sbr_svo* S = nullptr;
    SceneHandle() = default;
    explicit SceneHandle(sbr_svo* P) : S(P) {}
    SceneHandle(const SceneHandle&) = delete;
    SceneHandle& operator=(const SceneHandle&) = delete;
    ~SceneHandle() { SBR_DestroyScene(S); }
};

// The workloads' sphere shell at depth D (centre N/2, radius 0.45 N, N = 2^D), with the sphere's
// colours and normals when Attrs. P holds the sampler parameters (the caller keeps it).
inline sbr_result CreateShell(uint32_t D, bool Attrs, sbr_sphere_params& P, sbr_svo** Out)
{
    const double N = std::ldexp(1.0, int(D));
    P = sbr_sphere_params{};
    P.Centre = sbr_dvec3{N / 2, N / 2, N / 2};
    P.Radius = 0.45 * N;
    sbr_scene_desc Desc{};
    Desc.MaxDepth = D;
    Desc.Shape = SBR_SphereShellSampler(&P);
    if (Attrs)
    {
        Desc.Colour = SBR_SphereColourSampler(&P);
        Desc.Normal = SBR_SphereNormalSampler(&P);
    }
    return SBR_CreateScene(&Desc, Out);
}

// Records every call of a progress callback (sbr_progress_fn); asks to cancel at call number
// CancelAt (1-based; 0: never).
struct ProgressLog
{
    std::vector<double> Fractions;
    std::thread::id Caller = std::this_thread::get_id();
    bool OtherThread = false;
    size_t CancelAt = 0;
    bool CancelAtOne = false; // also ask to cancel at 1.0

    static int Fn(double F, void* U)
    {
        auto* L = static_cast<ProgressLog*>(U);
        if (std::this_thread::get_id() != L->Caller) L->OtherThread = true;
        L->Fractions.push_back(F);
        return L->Fractions.size() == L->CancelAt || (L->CancelAtOne && F == 1.0) ? 1 : 0;
    }
};

inline uint32_t Hash(int X, int Y, int Z, int W = 0)
{
    uint32_t H = uint32_t(X) * 73856093u ^ uint32_t(Y) * 19349663u ^ uint32_t(Z) * 83492791u ^ uint32_t(W) * 2654435761u;
    H ^= H >> 13;
    H *= 0x5bd1e995u;
    H ^= H >> 15;
    H *= 0x27d4eb2du;
    H ^= H >> 16;
    return H;
}

// Colour and normal samplers: a function of the cell alone.
inline sbrv3 HashColour(sbr_box B, const sbr_svo*, const void*)
{
    const uint32_t H = Hash(B.Min.X, B.Min.Y, B.Min.Z, B.Size);
    return sbrv3{float(H & 255u) / 255.f, float(H >> 8 & 255u) / 255.f, float(H >> 16 & 255u) / 255.f};
}

inline sbrv3 HashNormal(sbr_box B, const sbr_svo*, const void*)
{
    const uint32_t H = Hash(B.Min.X, B.Min.Y, B.Min.Z, B.Size + 7);
    const float V[3] = {float(H & 1023u) / 1023.f - 0.5f, float(H >> 10 & 1023u) / 1023.f - 0.5f,
                        float(H >> 20 & 1023u) / 1023.f - 0.45f};
    const float L = std::sqrt(V[0] * V[0] + V[1] * V[1] + V[2] * V[2]);
    return sbrv3{V[0] / L, V[1] / L, V[2] / L};
}

} // namespace sbr_test
