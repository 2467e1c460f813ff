// The channel table section of a version 2 scene file (docs/FORMAT.md, section 5): u32 count, then
// 80 bytes per channel. The built-ins are written as the scene's table has them (colour, normal,
// flag bit 0, reduction 0: their rules are implied by their names); the user channels are checked
// on reading by AddChannels, the rules of a caller's declaration, with SBR_ERROR_CORRUPT.
#include "core/error.h"
#include "io/scene_format.h"

#include <cstdio>

namespace sbr {
namespace io {

void EncodeChannelTable(const sbr_svo& S, std::vector<uint8_t>& Out)
{
    const ChannelTable T = ChannelsOf(S);
    Out.assign(4 + size_t(T.Count) * kChannelEntryBytes, 0);
    Put32(Out.data(), T.Count);
    for (uint32_t I = 0; I < T.Count; ++I)
    {
        const Channel& C = T.Entries[I];
        uint8_t* P = Out.data() + 4 + size_t(I) * kChannelEntryBytes;
        std::memcpy(P, C.Name, std::strlen(C.Name));
        P[32] = uint8_t(C.Type);
        P[33] = C.Components;
        P[34] = C.Builtin ? 0 : uint8_t(C.Reduce);
        P[35] = C.Builtin ? 1 : 0;
        ChannelValue Root;
        ReadChannelValue(S, I, kNoRecordBlock, 0, Root);
        std::memcpy(P + 40, C.Default.Bytes, ValueBytes(C));
        std::memcpy(P + 56, Root.Bytes, ValueBytes(C));
        SwapNumbers(P + 40, ValueBytes(C), TypeBytes(C.Type));
        SwapNumbers(P + 56, ValueBytes(C), TypeBytes(C.Type));
    }
}

sbr_result DecodeChannelTable(const char* Fn, const char* Name, const SceneHeader& H, const uint8_t* P, size_t Bytes,
                              ChannelTable& T, ChannelValue* Roots)
{
    char Where[96];
    auto Bad = [&](uint32_t I, const char* Field, const char* Why) {
        return Fail(SBR_ERROR_CORRUPT, "%s: %s: channel table: entry %u: %s %s", Fn, Name, I, Field, Why);
    };
    if (Bytes < 4 || Get32(P) != H.ChannelCount || Bytes != 4 + size_t(H.ChannelCount) * kChannelEntryBytes)
        return Fail(SBR_ERROR_CORRUPT, "%s: %s: channel table: count does not match the header", Fn, Name);
    T = BuiltinChannels((H.Flags & kFlagColour) != 0, (H.Flags & kFlagNormal) != 0);
    const uint32_t Builtins = T.Count;
    FileChannel E[kMaxChannels];
    ChannelDesc D[kMaxChannels];
    for (uint32_t I = 0; I < H.ChannelCount; ++I)
    {
        const uint8_t* Q = P + 4 + size_t(I) * kChannelEntryBytes;
        FileChannel& F = E[I];
        std::memcpy(F.Name, Q, 32);
        const uint8_t* Nul = static_cast<const uint8_t*>(std::memchr(Q, 0, 32));
        if (!Nul) return Bad(I, "name", "has no terminating zero byte in its 32 bytes");
        for (const uint8_t* Z = Nul; Z < Q + 32; ++Z)
            if (*Z) return Bad(I, "name", "padding is not zero");
        F.Type = Q[32], F.Components = Q[33], F.Reduction = Q[34], F.Flags = Q[35];
        if (F.Flags & ~1u) return Bad(I, "flags", "has unknown bits");
        if (Get32(Q + 36) != 0) return Bad(I, "reserved word", "is not zero");
        for (uint32_t K = 72; K < kChannelEntryBytes; ++K)
            if (Q[K]) return Bad(I, "reserved tail", "is not zero");
        if (F.Components < 1 || F.Components > kMaxComponents) return Bad(I, "components", "are not 1 to 4");
        std::memcpy(F.Default.Bytes, Q + 40, kMaxValueBytes);
        std::memcpy(F.Root.Bytes, Q + 56, kMaxValueBytes);
        if (F.Type >= uint8_t(ChannelType::U8) && F.Type <= uint8_t(ChannelType::F32)) // numbers to host order
        {
            Channel C{};
            C.Type = ChannelType(F.Type);
            C.Components = F.Components;
            const uint32_t TB = TypeBytes(C.Type);
            SwapNumbers(F.Default.Bytes, TB * F.Components, TB);
            SwapNumbers(F.Root.Bytes, TB * F.Components, TB);
            if (!FiniteValue(C, F.Default.Bytes)) return Bad(I, "default", "is not a finite number");
            if (!FiniteValue(C, F.Root.Bytes)) return Bad(I, "root value", "is not a finite number");
        }
        if (I < Builtins)
        {
            const Channel& C = T.Entries[I];
            std::snprintf(Where, sizeof Where, "(the built-in \"%s\" the flags name)", C.Name);
            if (!(F.Flags & 1u) || std::strcmp(F.Name, C.Name) != 0) return Bad(I, "name or built-in flag", Where);
            if (F.Type != uint8_t(C.Type) || F.Components != C.Components || F.Reduction != 0)
                return Bad(I, "type, components or reduction", Where);
            if (std::memcmp(F.Default.Bytes, C.Default.Bytes, kMaxValueBytes) != 0) return Bad(I, "default", Where);
            uint32_t Root;
            std::memcpy(&Root, F.Root.Bytes, 4);
            const bool Colour = (H.Flags & kFlagColour) && I == 0;
            if (Root != H.RootAttr[Colour ? 0 : 1]) return Bad(I, "root value", "does not match the header's");
            for (uint32_t K = 4; K < kMaxValueBytes; ++K)
                if (F.Root.Bytes[K]) return Bad(I, "root value", "padding is not zero");
            continue;
        }
        if (F.Flags & 1u)
        {
            std::snprintf(Where, sizeof Where, "is set on \"%.31s\" (only colour and normal are built in)", F.Name);
            return Bad(I, "built-in flag", Where);
        }
        ChannelDesc& Dc = D[I - Builtins];
        Dc = ChannelDesc{};
        Dc.Name = F.Name;
        Dc.Type = F.Type;
        Dc.Components = F.Components;
        Dc.Reduction = F.Reduction;
        Dc.Default = F.Default;
    }
    char Section[400];
    std::snprintf(Section, sizeof Section, "%s: %s: channel table (Channels[i] is entry %u + i)", Fn, Name, Builtins);
    if (sbr_result R = AddChannels(Section, T, D, H.ChannelCount - Builtins, SBR_ERROR_CORRUPT)) return R;
    for (uint32_t I = Builtins; I < T.Count; ++I)
    {
        const Channel& C = T.Entries[I];
        const uint32_t VB = ValueBytes(C);
        for (uint32_t K = VB; K < kMaxValueBytes; ++K)
        {
            if (E[I].Default.Bytes[K]) return Bad(I, "default", "padding is not zero");
            if (E[I].Root.Bytes[K]) return Bad(I, "root value", "padding is not zero");
        }
        Roots[I] = E[I].Root;
    }
    return SBR_OK;
}

} // namespace io
} // namespace sbr
