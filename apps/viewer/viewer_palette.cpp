// The palette panel of a scene with a "material" channel: the 256 entries as swatches of their
// albedo (the entries the scene's records use first, by use), picking the brush's material (what
// brushes and placed voxels write, materials.h), and the picked entry's albedo, roughness,
// metalness and emission edited in place: SBR_SetPalette, then an update that sends only the
// palette, so the scene is re-shaded in the next frame. The script's `material` and `palette`
// commands do the same.
#include "viewer.h"

#include <imgui.h>

#include <algorithm>
#include <cstdio>
#include <numeric>

namespace viewer {

bool Viewer::SetPaletteEntry(uint32_t Index, const sbr_palette_entry& E)
{
    if (!Scene_) return false;
    if (SBR_SetPalette(Scene_->Scene, Index, 1, &E) != SBR_OK)
    {
        Fail(std::string("palette: ") + SBR_GetLastError());
        return false;
    }
    LastUpdate_ = sbr_gpu_update_stats{};
    SyncGpu();
    char Buf[160];
    std::snprintf(Buf, sizeof Buf, "palette entry %u set: GPU upload %llu bytes, %llu blocks", Index,
                  static_cast<unsigned long long>(LastUpdate_.BytesUploaded),
                  static_cast<unsigned long long>(LastUpdate_.BlocksUploaded));
    Note(Buf);
    return true;
}

bool Viewer::RunPaletteCommand(const viewer::ScriptCommand& C)
{
    const std::vector<std::string>& W = C.Words;
    const std::string Where = Opt_.Script + ":" + std::to_string(C.Line) + ": " + W[0] + ": ";
    std::vector<double> N;
    if (!ScriptNeedsScene(C) || !ScriptNumbers(C, 1, N)) return false;
    if (Scene_->Materials.Channel < 0) return Fail(Where + "the scene has no material channel"), false;
    if (N[0] < 0 || N[0] > SBR_PALETTE_SIZE - 1 || N[0] != double(uint32_t(N[0])))
        return Fail(Where + "the entry must be a whole number in [0, " + std::to_string(SBR_PALETTE_SIZE - 1) + "]"), false;
    const uint32_t Index = uint32_t(N[0]);
    if (W[0] == "material")
    {
        BrushMaterial_ = int(Index);
        Note("brush material " + std::to_string(Index));
        return true;
    }
    if (N.size() != 4 && N.size() != 6 && N.size() != 9)
        return Fail(Where + "expected N R G B [ROUGHNESS METALNESS [ER EG EB]]"), false;
    sbr_palette_entry E{};
    SBR_GetPalette(Scene_->Scene, Index, 1, &E);
    // The albedo in sRGB 0..255 as `colour` takes it; the palette holds linear RGB.
    E.Albedo = SBR_ColourFromSRGB({float(std::clamp(N[1], 0.0, 255.0) / 255.0), float(std::clamp(N[2], 0.0, 255.0) / 255.0),
                                   float(std::clamp(N[3], 0.0, 255.0) / 255.0)});
    if (N.size() >= 6)
    {
        E.Roughness = float(N[4]);
        E.Metalness = float(N[5]);
    }
    if (N.size() == 9) E.Emission = {float(N[6]), float(N[7]), float(N[8])};
    return SetPaletteEntry(Index, E);
}

void Viewer::DrawPaletteUi()
{
    if (!Scene_ || Scene_->Materials.Channel < 0) return;
    if (!ImGui::CollapsingHeader("Palette", ImGuiTreeNodeFlags_DefaultOpen)) return;
    const viewer::MaterialUse& U = Scene_->Materials;
    sbr_palette_entry P[SBR_PALETTE_SIZE];
    if (SBR_GetPalette(Scene_->Scene, 0, SBR_PALETTE_SIZE, P) != SBR_OK) return;
    // The used entries first, most used first; then the unused ones in index order.
    int Order[SBR_PALETTE_SIZE];
    std::iota(std::begin(Order), std::end(Order), 0);
    std::stable_sort(std::begin(Order), std::end(Order), [&](int A, int B) { return U.Records[A] > U.Records[B]; });
    const int Used = int(std::count_if(std::begin(U.Records), std::end(U.Records), [](uint64_t R) { return R > 0; }));
    ImGui::Text("%d entries used; brush material %d", Used, BrushMaterial_);
    const float Side = 14;
    ImDrawList* L = ImGui::GetWindowDrawList();
    for (int K = 0; K < SBR_PALETTE_SIZE; ++K)
    {
        const int I = Order[K];
        const int Pos = K < Used ? K : K - Used; // rows of 16, the unused ones from a new row
        if (K == Used && Used > 0) ImGui::TextDisabled("unused");
        else if (Pos % 16 != 0) ImGui::SameLine(0, 2);
        const sbrv3 S = SBR_ColourToSRGB(P[I].Albedo);
        ImGui::PushID(I);
        if (ImGui::ColorButton("##entry", ImVec4(S.X, S.Y, S.Z, 1.0f), ImGuiColorEditFlags_NoTooltip, ImVec2(Side, Side)))
            BrushMaterial_ = I;
        if (ImGui::IsItemHovered())
            ImGui::SetTooltip("entry %d: %llu records", I, static_cast<unsigned long long>(U.Records[I]));
        if (I == BrushMaterial_) L->AddRect(ImGui::GetItemRectMin(), ImGui::GetItemRectMax(), IM_COL32(255, 230, 40, 255), 0, 0, 2.0f);
        ImGui::PopID();
    }
    // The brush material's entry, edited in place.
    sbr_palette_entry E = P[BrushMaterial_];
    const sbrv3 S = SBR_ColourToSRGB(E.Albedo);
    float Albedo[3] = {S.X, S.Y, S.Z};
    bool Changed = false;
    if (ImGui::ColorEdit3("albedo", Albedo))
    {
        E.Albedo = SBR_ColourFromSRGB({std::clamp(Albedo[0], 0.0f, 1.0f), std::clamp(Albedo[1], 0.0f, 1.0f),
                                       std::clamp(Albedo[2], 0.0f, 1.0f)});
        Changed = true;
    }
    Changed |= ImGui::SliderFloat("roughness", &E.Roughness, 0, 1);
    Changed |= ImGui::SliderFloat("metalness", &E.Metalness, 0, 1);
    float Emission[3] = {E.Emission.X, E.Emission.Y, E.Emission.Z};
    if (ImGui::ColorEdit3("emission", Emission, ImGuiColorEditFlags_HDR | ImGuiColorEditFlags_Float))
    {
        E.Emission = {std::max(Emission[0], 0.0f), std::max(Emission[1], 0.0f), std::max(Emission[2], 0.0f)};
        Changed = true;
    }
    E.Roughness = std::clamp(E.Roughness, 0.0f, 1.0f);
    E.Metalness = std::clamp(E.Metalness, 0.0f, 1.0f);
    if (Changed) SetPaletteEntry(uint32_t(BrushMaterial_), E);
}

} // namespace viewer
