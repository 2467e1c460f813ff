// A scene's material palette (design docs/design/attributes.md, 2.10): the default entries, the
// checks of an entry, SBR_SetPalette and SBR_GetPalette. A scene stores its palette only once an
// entry differs from the default, so scenes that never set one (world tiles among them) pay
// nothing for it.
#include "core/error.h"
#include "core/scene.h"

#include <cmath>
#include <cstring>
#include <new>

namespace sbr {

const sbr_palette_entry* DefaultPalette()
{
    static const ScenePalette Default = [] {
        ScenePalette P;
        for (sbr_palette_entry& E : P.Entries)
        {
            E = sbr_palette_entry{};
            E.Albedo = sbrv3{kPaletteAlbedo, kPaletteAlbedo, kPaletteAlbedo};
            E.Roughness = 1.0f;
        }
        return P;
    }();
    return Default.Entries;
}

sbr_result CheckPaletteEntry(const char* Fn, uint32_t First, uint32_t Index, const sbr_palette_entry& E)
{
    struct Field
    {
        const char* Name;
        float Value;
        bool Unit; // in [0, 1]; else >= 0
    };
    const Field Fields[] = {{"Albedo.X", E.Albedo.X, true},     {"Albedo.Y", E.Albedo.Y, true},
                            {"Albedo.Z", E.Albedo.Z, true},     {"Roughness", E.Roughness, true},
                            {"Metalness", E.Metalness, true},   {"Emission.X", E.Emission.X, false},
                            {"Emission.Y", E.Emission.Y, false}, {"Emission.Z", E.Emission.Z, false}};
    for (const Field& F : Fields)
    {
        if (!std::isfinite(F.Value))
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: Entries[%u].%s (palette entry %u) is not finite", Fn, Index, F.Name,
                        First + Index);
        if (F.Value < 0.0f || (F.Unit && F.Value > 1.0f))
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: Entries[%u].%s (palette entry %u) %g is outside %s", Fn, Index, F.Name,
                        First + Index, double(F.Value), F.Unit ? "[0, 1]" : "[0, inf)");
    }
    return SBR_OK;
}

bool WritePalette(sbr_svo& S, uint32_t First, uint32_t Count, const sbr_palette_entry* Entries)
{
    const sbr_palette_entry* Now = PaletteOf(S) + First;
    if (Count == 0 || std::memcmp(Now, Entries, size_t(Count) * sizeof(sbr_palette_entry)) == 0) return false;
    if (!S.Palette)
    {
        void* P = S.Mem.Allocate(sizeof(ScenePalette), alignof(ScenePalette));
        S.Palette = static_cast<ScenePalette*>(P);
        std::memcpy(S.Palette->Entries, DefaultPalette(), sizeof(ScenePalette));
    }
    std::memmove(S.Palette->Entries + First, Entries, size_t(Count) * sizeof(sbr_palette_entry));
    return true;
}

bool PaletteIsDefault(const sbr_svo& S)
{
    return !S.Palette || std::memcmp(S.Palette->Entries, DefaultPalette(), sizeof(ScenePalette)) == 0;
}

void CopyPalette(sbr_svo& To, const sbr_svo& From)
{
    WritePalette(To, 0, SBR_PALETTE_SIZE, PaletteOf(From));
}

namespace {

} // namespace

sbr_result CheckPaletteRange(const char* Fn, const void* Owner, const char* OwnerName, uint32_t First, uint32_t Count,
                             const void* Entries, const char* Name)
{
    if (!Owner) return Fail(SBR_ERROR_NULL_POINTER, "%s: %s is NULL", Fn, OwnerName);
    if (uint64_t(First) + Count > SBR_PALETTE_SIZE)
        return Fail(SBR_ERROR_OUT_OF_RANGE, "%s: entries %u + %u run past the palette's %d", Fn, First, Count, SBR_PALETTE_SIZE);
    if (Count && !Entries) return Fail(SBR_ERROR_NULL_POINTER, "%s: %s is NULL with Count %u", Fn, Name, Count);
    return SBR_OK;
}

sbr_channel_desc MaterialChannelDesc()
{
    sbr_channel_desc D{};
    D.Name = "material";
    D.Type = SBR_CHANNEL_U8;
    D.Components = 1;
    D.Reduction = SBR_REDUCE_MODE;
    return D;
}

} // namespace sbr

extern "C" {

SBR_API sbr_result SBR_SetPalette(sbr_svo* Scene, uint32_t First, uint32_t Count, const sbr_palette_entry* Entries)
{
    return sbr::Guard("SBR_SetPalette", [&]() -> sbr_result {
        if (sbr_result R = sbr::CheckPaletteRange("SBR_SetPalette", Scene, "Scene", First, Count, Entries, "Entries")) return R;
        for (uint32_t I = 0; I < Count; ++I)
            if (sbr_result R = sbr::CheckPaletteEntry("SBR_SetPalette", First, I, Entries[I])) return R;
        if (sbr::WritePalette(*Scene, First, Count, Entries)) Scene->PaletteChanged = true;
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_GetPalette(const sbr_svo* Scene, uint32_t First, uint32_t Count, sbr_palette_entry* Out)
{
    return sbr::Guard("SBR_GetPalette", [&]() -> sbr_result {
        if (sbr_result R = sbr::CheckPaletteRange("SBR_GetPalette", Scene, "Scene", First, Count, Out, "OutEntries")) return R;
        if (Count) std::memcpy(Out, sbr::PaletteOf(*Scene) + First, size_t(Count) * sizeof(sbr_palette_entry));
        return SBR_OK;
    });
}

} // extern "C"
