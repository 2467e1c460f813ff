// A world's channels and palette: the channel table every tile has (the generator's built-ins,
// then sbr_world_desc.Channels, checked by the scenes' declaration rules), the calls that show it
// (SBR_GetWorldChannels, SBR_FindWorldChannel), and the world's material palette
// (SBR_SetWorldPalette, SBR_GetWorldPalette), which the CPU and GPU renders shade with.
#include "world/world.h"

#include "core/error.h"
#include "core/scene.h"

#include <cstring>

namespace sbr {
namespace world {

sbr_result ResolveChannels(const sbr_world_desc& D, sbr_world& W)
{
    const char* Fn = "SBR_CreateWorld";
    W.HasColour = D.Generator.Colour != nullptr;
    W.HasNormal = D.Generator.Normal != nullptr;
    if (D.ChannelCount && !D.Channels)
        return Fail(SBR_ERROR_NULL_POINTER, "%s: Channels is NULL with ChannelCount %u", Fn, D.ChannelCount);
    ChannelTable T = BuiltinChannels(W.HasColour, W.HasNormal);
    const uint32_t Builtins = T.Count;
    const PublicChannels Public(D.Channels, D.ChannelCount);
    if (Public.Count)
        if (sbr_result R = AddChannels(Fn, T, Public.Descs, Public.Count, SBR_ERROR_INVALID_ARGUMENT)) return R;
    W.Table = T;
    const uint32_t Users = T.Count - Builtins;
    W.ChannelNames.assign(Users, std::string());
    W.ChannelDescs.assign(Users, sbr_channel_desc{});
    W.ChannelValues.assign(D.Generator.Values ? Users : 0u, nullptr);
    for (uint32_t K = 0; K < Users; ++K)
    {
        W.ChannelNames[K] = T.Entries[Builtins + K].Name;
        W.ChannelDescs[K] = D.Channels[K];
        if (D.Generator.Values) W.ChannelValues[K] = D.Generator.Values[K];
    }
    for (uint32_t K = 0; K < Users; ++K) W.ChannelDescs[K].Name = W.ChannelNames[K].c_str();
    W.Palette.assign(DefaultPalette(), DefaultPalette() + SBR_PALETTE_SIZE);
    return SBR_OK;
}

} // namespace world
} // namespace sbr

using namespace sbr;

extern "C" {

SBR_API sbr_result SBR_GetWorldChannels(const sbr_world* World, sbr_channel_info* Out, uint32_t Capacity, uint32_t* OutCount)
{
    return Guard("SBR_GetWorldChannels", [&]() -> sbr_result {
        if (!World || !OutCount)
            return Fail(SBR_ERROR_NULL_POINTER, "SBR_GetWorldChannels: %s is NULL", !World ? "World" : "OutCount");
        if (Capacity && !Out) return Fail(SBR_ERROR_NULL_POINTER, "SBR_GetWorldChannels: Out is NULL with Capacity %u", Capacity);
        const ChannelTable& T = World->Table;
        *OutCount = T.Count;
        for (uint32_t I = 0; I < T.Count && I < Capacity && Out; ++I) Out[I] = ChannelInfoOf(T.Entries[I]);
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_FindWorldChannel(const sbr_world* World, const char* Name, uint32_t* OutChannel)
{
    return Guard("SBR_FindWorldChannel", [&]() -> sbr_result {
        if (!World || !Name || !OutChannel)
            return Fail(SBR_ERROR_NULL_POINTER, "SBR_FindWorldChannel: %s is NULL", !World ? "World" : !Name ? "Name" : "OutChannel");
        const int C = FindChannel(World->Table, Name);
        if (C < 0) return Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_FindWorldChannel: the world has no channel \"%s\"", Name);
        *OutChannel = uint32_t(C);
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_SetWorldPalette(sbr_world* World, uint32_t First, uint32_t Count, const sbr_palette_entry* Entries)
{
    return Guard("SBR_SetWorldPalette", [&]() -> sbr_result {
        const char* Fn = "SBR_SetWorldPalette";
        if (sbr_result R = CheckPaletteRange(Fn, World, "World", First, Count, Entries, "Entries")) return R;
        for (uint32_t I = 0; I < Count; ++I)
            if (sbr_result R = CheckPaletteEntry(Fn, First, I, Entries[I])) return R;
        if (Count && std::memcmp(&World->Palette[First], Entries, sizeof(sbr_palette_entry) * Count) != 0)
        {
            std::memcpy(&World->Palette[First], Entries, sizeof(sbr_palette_entry) * Count);
            ++World->PaletteSerial;
        }
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_GetWorldPalette(const sbr_world* World, uint32_t First, uint32_t Count, sbr_palette_entry* OutEntries)
{
    return Guard("SBR_GetWorldPalette", [&]() -> sbr_result {
        if (sbr_result R = CheckPaletteRange("SBR_GetWorldPalette", World, "World", First, Count, OutEntries, "OutEntries"))
            return R;
        if (Count) std::memcpy(OutEntries, &World->Palette[First], sizeof(sbr_palette_entry) * Count);
        return SBR_OK;
    });
}

} // extern "C"
