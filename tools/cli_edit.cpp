// `sabre edit`: one brush applied to a scene file, with colour and any user channel's value.
#include "cli.h"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace cli {
sbrv3 ParseHexColour(const std::string& Text, const char* What)
{
    std::string H = !Text.empty() && Text[0] == '#' ? Text.substr(1) : Text;
    if (H.size() != 6 || !std::all_of(H.begin(), H.end(), [](char C) { return std::isxdigit(static_cast<unsigned char>(C)) != 0; }))
        throw CliError(std::string(What) + ": expected RRGGBB in hexadecimal, got '" + Text + "'");
    const uint32_t V = static_cast<uint32_t>(std::stoul(H, nullptr, 16));
    // Hex codes are sRGB, as in every colour picker; the scene stores linear colours.
    return SBR_ColourFromSRGB(sbrv3{float((V >> 16) & 0xFFu) / 255.0f, float((V >> 8) & 0xFFu) / 255.0f,
                                    float(V & 0xFFu) / 255.0f});
}

namespace {

// One --set NAME=V[,V...] as the channel's value: the channel found by name in S, one number per
// component, each checked against the channel's type.
sbr_channel_value ParseSet(const sbr_svo* S, const std::string& Text)
{
    const size_t Eq = Text.find('=');
    if (Eq == std::string::npos || Eq == 0) throw CliError("--set: expected NAME=V[,V...], got '" + Text + "'");
    const std::string Name = Text.substr(0, Eq);
    sbr_channel_value Out{};
    if (SBR_FindChannel(S, Name.c_str(), &Out.Channel) != SBR_OK)
        throw CliError("--set: the scene has no channel '" + Name + "' (sabre info lists its channels)");
    sbr_channel_info CI{};
    Check(SBR_GetChannelInfo(S, Out.Channel, &CI), "SBR_GetChannelInfo");
    if (CI.Builtin) throw CliError("--set: '" + Name + "' is a built-in channel: use --colour");
    const std::string What = "--set " + Name;
    const std::vector<double> V = ParseList(Text.substr(Eq + 1), ',', CI.Components, What.c_str());
    static const double kMax[] = {0, 255.0, 65535.0, 4294967295.0};
    for (uint32_t K = 0; K < CI.Components; ++K)
    {
        const double X = V[K];
        if (CI.Type == SBR_CHANNEL_F16 || CI.Type == SBR_CHANNEL_F32)
        {
            if (!std::isfinite(X)) throw CliError("--set " + Name + ": values must be finite");
            if (CI.Type == SBR_CHANNEL_F32)
                Out.Value.F32[K] = float(X);
            else
                Out.Value.U16[K] = SBR_HalfFromFloat(float(X));
            continue;
        }
        if (X != std::floor(X) || X < 0 || X > kMax[CI.Type])
            throw CliError("--set " + Name + ": expected whole numbers 0.." + std::to_string(uint64_t(kMax[CI.Type])) +
                           " for its type, got '" + Text.substr(Eq + 1) + "'");
        if (CI.Type == SBR_CHANNEL_U8) Out.Value.U8[K] = uint8_t(X);
        else if (CI.Type == SBR_CHANNEL_U16) Out.Value.U16[K] = uint16_t(X);
        else Out.Value.U32[K] = uint32_t(X);
    }
    return Out;
}

} // namespace

CLI::App* AddEditCommand(CLI::App& App, EditOptions& EO)
{
    CLI::App* EditCmd = App.add_subcommand(
        "edit", "Apply a brush to a scene file (voxel coordinates; voxel (i,j,k) spans [i,i+1) x [j,j+1) x [k,k+1)):\n"
                "  sabre edit IN.svo OUT.svo --brush sphere --op add --center 64,64,64 --radius 10 --colour ff8000\n"
                "  sabre edit IN.svo OUT.svo --brush box --op remove --min 0,0,0 --max 31,31,31\n"
                "  sabre edit IN.svo OUT.svo --brush box --op paint --min 0,0,0 --max 9,9,9 --set material=7\n"
                "OUT (.svo or .vox) is written atomically; it may be IN.");
    EditCmd->add_option("in", EO.In, "Input scene: .svo or .vox")->required();
    EditCmd->add_option("out", EO.Out, "Output scene: .svo or .vox")->required();
    EditCmd->add_option("--brush", EO.Brush, "Brush shape")->check(CLI::IsMember({"sphere", "box"}))->capture_default_str();
    EditCmd->add_option("--op", EO.Op, "add: fill, remove: carve, paint: recolour occupied voxels")
        ->check(CLI::IsMember({"add", "remove", "paint"}))
        ->capture_default_str();
    EditCmd->add_option("--center,--centre", EO.Centre, "Sphere: centre x,y,z in voxel units (a voxel's centre is i+0.5)");
    EditCmd->add_option("--radius", EO.Radius, "Sphere: radius in voxels (voxels whose centre lies within it)");
    EditCmd->add_option("--min", EO.Min, "Box: first voxel x,y,z (inclusive)");
    EditCmd->add_option("--max", EO.Max, "Box: last voxel x,y,z (inclusive)");
    EditCmd->add_option("--colour,--color", EO.Colour, "Add or paint: colour RRGGBB (sRGB hex, as colour pickers give it; add default: white)");
    EditCmd->add_option("--set", EO.Set,
                        "Add or paint: a user channel's value NAME=V[,V...] (one number per component, as the "
                        "channel's type: integers for u8/u16/u32, decimals for f16/f32); repeat for several. "
                        "Paint writes only the channels given")
        ->expected(1)
        ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
    EditCmd->add_option("--threads", EO.Threads, "Worker threads for loading (0: all)")->capture_default_str();
    return EditCmd;
}

int Edit(const EditOptions& EO)
{
    sbr_brush B{};
    B.Op = EO.Op == "add" ? SBR_BRUSH_ADD : EO.Op == "remove" ? SBR_BRUSH_REMOVE : SBR_BRUSH_PAINT;
    if (EO.Brush == "sphere")
    {
        if (EO.Centre.empty() || !(EO.Radius > 0)) throw CliError("--brush sphere needs --center x,y,z and --radius R > 0");
        if (!EO.Min.empty() || !EO.Max.empty()) throw CliError("--min/--max are for --brush box");
        const std::vector<double> C = ParseList(EO.Centre, ',', 3, "--center");
        B.Shape = SBR_BRUSH_SPHERE;
        B.Centre = {C[0], C[1], C[2]};
        B.Radius = EO.Radius;
    }
    else
    {
        if (EO.Min.empty() || EO.Max.empty()) throw CliError("--brush box needs --min x,y,z and --max x,y,z");
        if (!EO.Centre.empty() || EO.Radius != 0) throw CliError("--center/--radius are for --brush sphere");
        const std::vector<double> Lo = ParseList(EO.Min, ',', 3, "--min"), Hi = ParseList(EO.Max, ',', 3, "--max");
        double C[3], H[3];
        for (int K = 0; K < 3; ++K)
        {
            if (Lo[K] != std::floor(Lo[K]) || Hi[K] != std::floor(Hi[K]) || Hi[K] < Lo[K])
                throw CliError("--min/--max: whole voxel coordinates with min <= max on every axis, got '" + EO.Min +
                               "' and '" + EO.Max + "'");
            // Voxels Lo..Hi inclusive: their centres lie within Hi - Lo + 1 over 2 of the box centre.
            C[K] = (Lo[K] + Hi[K] + 1) / 2;
            H[K] = (Hi[K] - Lo[K] + 1) / 2;
        }
        B.Shape = SBR_BRUSH_BOX;
        B.Centre = {C[0], C[1], C[2]};
        B.HalfExtent = {H[0], H[1], H[2]};
    }
    if (!EO.Colour.empty())
    {
        if (B.Op == SBR_BRUSH_REMOVE) throw CliError("--colour is for --op add or paint");
        B.Colour = SBR_PackColour(ParseHexColour(EO.Colour, "--colour"));
    }
    else if (B.Op == SBR_BRUSH_PAINT && EO.Set.empty())
        throw CliError("--op paint needs --colour RRGGBB or --set NAME=V");
    if (!EO.Set.empty() && B.Op == SBR_BRUSH_REMOVE) throw CliError("--set is for --op add or paint");
    const std::string E = Extension(EO.In);
    if (E != ".svo" && E != ".vox") throw CliError(EO.In + ": edit reads .svo or .vox scenes");
    OwnedScene S;
    LoadScene(EO.In, 0, false, EO.Threads, false, S);
    std::vector<sbr_channel_value> Values;
    for (const std::string& T : EO.Set) Values.push_back(ParseSet(S.Scene, T));
    B.Values = Values.data();
    B.ValueCount = uint32_t(Values.size());
    uint64_t Changed = 0;
    auto Start = std::chrono::steady_clock::now();
    Check(SBR_ApplyBrush(S.Scene, &B, &Changed), "SBR_ApplyBrush");
    const double EditMs = MsSince(Start);
    Start = std::chrono::steady_clock::now();
    SaveScene(S.Scene, EO.Out);
    const double SaveMs = MsSince(Start);
    const sbr_scene_stats St = Stats(S.Scene);
    std::printf("%s %s: %llu voxels changed; wrote %s: %llu voxels\n", EO.Brush.c_str(), EO.Op.c_str(),
                static_cast<unsigned long long>(Changed), EO.Out.c_str(), static_cast<unsigned long long>(St.Voxels));
    std::printf("time: load %.1f ms, edit %.1f ms, save %.1f ms\n", S.Ms, EditMs, SaveMs);
    return 0;
}

} // namespace cli
