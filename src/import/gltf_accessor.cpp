// The checked decoding of glTF accessors: everything tinygltf does not check is checked here
// before a byte is read (accessor and buffer view bounds, strides, counts), sparse accessors are
// applied here (tinygltf only parses them), and every accessor component type the specification
// (and KHR_mesh_quantization) allows is decoded.
#include "import/gltf_internal.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>

namespace sbr {
namespace import {
namespace gltf {
namespace {

constexpr uint64_t kMaxZeroAccessor = uint64_t(1) << 24; // elements of an accessor with no data

int ComponentBytes(int Type)
{
    switch (Type)
    {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 2;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return 4;
    default: return 0; // INT and DOUBLE are not glTF 2.0 accessor types
    }
}

int TypeComponents(int Type)
{
    switch (Type)
    {
    case TINYGLTF_TYPE_SCALAR: return 1;
    case TINYGLTF_TYPE_VEC2: return 2;
    case TINYGLTF_TYPE_VEC3: return 3;
    case TINYGLTF_TYPE_VEC4: return 4;
    default: return 0; // matrices are not vertex attributes
    }
}

template <typename T>
T Load(const uint8_t* P)
{
    T V;
    std::memcpy(&V, P, sizeof V);
    return V;
}

// An integer component, normalised to [0, 1] (unsigned) or [-1, 1] (signed) when Normalized.
template <typename T>
double Integer(const uint8_t* P, bool Normalized)
{
    const double V = double(Load<T>(P)), Max = double(std::numeric_limits<T>::max());
    if (!Normalized) return V;
    return std::is_signed<T>::value ? std::max(V / Max, -1.0) : V / Max;
}

// One component, normalised as the specification says when Normalized.
double ReadComponent(const uint8_t* P, int Type, bool Normalized)
{
    switch (Type)
    {
    case TINYGLTF_COMPONENT_TYPE_BYTE: return Integer<int8_t>(P, Normalized);
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return Integer<uint8_t>(P, Normalized);
    case TINYGLTF_COMPONENT_TYPE_SHORT: return Integer<int16_t>(P, Normalized);
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return Integer<uint16_t>(P, Normalized);
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: return Integer<uint32_t>(P, Normalized);
    default: return double(Load<float>(P));
    }
}

} // namespace

// A byte range of a buffer view, checked: View's bytes [Offset, Offset + Stride*(Count-1) + Elem).
const uint8_t* ViewBytes(const tinygltf::Model& M, int ViewIndex, uint64_t Offset, uint64_t Count, uint64_t Elem,
                         uint64_t& Stride, const std::string& What)
{
    if (ViewIndex < 0 || size_t(ViewIndex) >= M.bufferViews.size())
        Throw(SBR_ERROR_CORRUPT, What + ": buffer view " + std::to_string(ViewIndex) + " does not exist");
    const tinygltf::BufferView& V = M.bufferViews[size_t(ViewIndex)];
    if (V.buffer < 0 || size_t(V.buffer) >= M.buffers.size())
        Throw(SBR_ERROR_CORRUPT, What + ": buffer " + std::to_string(V.buffer) + " does not exist");
    const tinygltf::Buffer& B = M.buffers[size_t(V.buffer)];
    uint64_t ViewOff = uint64_t(V.byteOffset), ViewLen = uint64_t(V.byteLength);
    if (ViewOff > B.data.size() || ViewLen > B.data.size() - ViewOff)
        Throw(SBR_ERROR_CORRUPT, What + ": buffer view " + std::to_string(ViewIndex) + " (bytes " +
                                     std::to_string(ViewOff) + " + " + std::to_string(ViewLen) +
                                     ") lies outside its buffer of " + std::to_string(B.data.size()) + " bytes");
    if (Stride == 0) Stride = V.byteStride ? uint64_t(V.byteStride) : Elem;
    if (Stride < Elem)
        Throw(SBR_ERROR_CORRUPT, What + ": byte stride " + std::to_string(Stride) + " is smaller than the element (" +
                                     std::to_string(Elem) + " bytes)");
    if (Count > 0)
    {
        // Count <= 2^32 and Stride <= 2^32 (tinygltf ints), so this cannot overflow 64 bits.
        uint64_t End = Offset + Stride * (Count - 1) + Elem;
        if (Offset > ViewLen || End > ViewLen)
            Throw(SBR_ERROR_CORRUPT, What + ": " + std::to_string(Count) + " elements at offset " +
                                         std::to_string(Offset) + " need " + std::to_string(End) +
                                         " bytes, buffer view " + std::to_string(ViewIndex) + " has " +
                                         std::to_string(ViewLen));
    }
    return B.data.data() + ViewOff + Offset;
}


void DecodeAccessor(const tinygltf::Model& M, int Index, Decoded& Out, const std::string& What)
{
    if (Index < 0 || size_t(Index) >= M.accessors.size())
        Throw(SBR_ERROR_CORRUPT, What + ": accessor " + std::to_string(Index) + " does not exist");
    const tinygltf::Accessor& A = M.accessors[size_t(Index)];
    const std::string Name = What + " (accessor " + std::to_string(Index) + ")";
    const int CB = ComponentBytes(A.componentType), NC = TypeComponents(A.type);
    if (!CB) Throw(SBR_ERROR_CORRUPT, Name + ": invalid component type " + std::to_string(A.componentType));
    if (!NC) Throw(SBR_ERROR_CORRUPT, Name + ": invalid or non-vector type " + std::to_string(A.type));
    const uint64_t Count = uint64_t(A.count);
    if (Count > uint64_t(UINT32_MAX)) Throw(SBR_ERROR_CORRUPT, Name + ": count " + std::to_string(Count) + " is too large");
    const uint64_t Elem = uint64_t(CB) * uint64_t(NC);
    Out.Count = Count;
    Out.Comps = NC;
    if (A.bufferView < 0)
    {
        // No data: zeros (then sparse values). Without a view nothing bounds the count: cap it.
        if (Count > kMaxZeroAccessor)
            Throw(SBR_ERROR_CORRUPT, Name + ": " + std::to_string(Count) + " elements without a buffer view");
        Out.V.assign(size_t(Count) * size_t(NC), 0.0);
    }
    else
    {
        uint64_t Stride = 0;
        const uint8_t* P = ViewBytes(M, A.bufferView, uint64_t(A.byteOffset), Count, Elem, Stride, Name);
        Out.V.resize(size_t(Count) * size_t(NC));
        double* D = Out.V.data();
        if (A.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT)
        {
            for (uint64_t I = 0; I < Count; ++I, P += Stride)
                for (int C = 0; C < NC; ++C)
                {
                    float F;
                    std::memcpy(&F, P + 4 * C, 4);
                    *D++ = double(F);
                }
        }
        else
        {
            for (uint64_t I = 0; I < Count; ++I, P += Stride)
                for (int C = 0; C < NC; ++C) *D++ = ReadComponent(P + CB * C, A.componentType, A.normalized);
        }
    }
    if (A.sparse.isSparse)
    {
        const auto& S = A.sparse;
        if (S.count < 1 || uint64_t(S.count) > Count)
            Throw(SBR_ERROR_CORRUPT, Name + ": sparse count " + std::to_string(S.count) + " outside 1.." +
                                         std::to_string(Count));
        const int IT = S.indices.componentType;
        if (IT != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && IT != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
            IT != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
            Throw(SBR_ERROR_CORRUPT, Name + ": invalid sparse index component type " + std::to_string(IT));
        if (S.indices.byteOffset < 0 || S.values.byteOffset < 0)
            Throw(SBR_ERROR_CORRUPT, Name + ": negative sparse byte offset");
        uint64_t IStride = 0, VStride = 0;
        const uint64_t N = uint64_t(S.count);
        const uint8_t* IP = ViewBytes(M, S.indices.bufferView, uint64_t(S.indices.byteOffset), N,
                                      uint64_t(ComponentBytes(IT)), IStride, Name + " sparse indices");
        const uint8_t* VP =
            ViewBytes(M, S.values.bufferView, uint64_t(S.values.byteOffset), N, Elem, VStride, Name + " sparse values");
        // Sparse index and value views are tightly packed (no byteStride allowed there).
        IStride = uint64_t(ComponentBytes(IT));
        VStride = Elem;
        for (uint64_t I = 0; I < N; ++I)
        {
            uint64_t Target = uint64_t(ReadComponent(IP + IStride * I, IT, false));
            if (Target >= Count)
                Throw(SBR_ERROR_CORRUPT, Name + ": sparse index " + std::to_string(Target) + " out of range (count " +
                                             std::to_string(Count) + ")");
            for (int C = 0; C < NC; ++C)
                Out.V[size_t(Target) * size_t(NC) + size_t(C)] =
                    ReadComponent(VP + VStride * I + uint64_t(CB) * uint64_t(C), A.componentType, A.normalized);
        }
    }
}

} // namespace gltf
} // namespace import
} // namespace sbr
