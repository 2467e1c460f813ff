// libFuzzer target for the edits (docs/RELIABILITY.md): the input bytes choose an empty scene
// (depth 1..7, colours, normals, the compaction threshold, whether exposed normals are kept) and
// then a sequence of edits: single-voxel inserts and deletes (in range or not, by voxel or by
// world position, NaN included), sphere and box brushes of any op and size (zero, negative,
// non-finite, huge, partly outside), compactions, and the nearest leaf / free slot along a ray
// followed by the edit the viewer makes there (at most 48 brushes an input, the rest skipped),
// batch calls (SBR_InsertVoxels, SBR_DeleteVoxels, SBR_PaintVoxels, SBR_QueryVoxels: up to 64
// entries with duplicates, some outside the scene), and (RegionStep) a copy of any box pasted back
// at any offset in any mode, or a bad mode, or the scene into itself, and (ChannelStep) user
// channels added (any declaration) and removed (any index) and voxels inserted or painted with
// values of any channels (bad indices, repeats, non-finite floats). Whatever the input, every
// call must return a
// documented result, the scene must pass the validator after each one (edits are all or
// nothing), and the voxel count must move exactly as the edit reports: +1 / -1 for an insert into
// an empty voxel / a delete of an occupied one (as SBR_QueryVoxel saw it), +changed / -changed
// for an add / remove brush, +empty / -occupied distinct voxels for a batch insert / delete,
// nothing for a paint or a compaction. Scenes of depth 4 or less also
// keep a dense occupancy grid, updated from the definitions in sabre.h, that the tree must equal
// voxel for voxel at the end.
// Build: scripts/ci_fuzz.sh (clang, -fsanitize=fuzzer,address,undefined).
#include "sabre/sabre.h"

#include "../tests/dense_grid.h" // the edit tests' dense reference (occupancy from sabre.h's definitions)
#include "fuzz_reader.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <set>
#include <vector>

namespace {

using fuzz::Reader;

[[noreturn]] void Die(const char* What, int Step)
{
    std::fprintf(stderr, "fuzz_edits: %s at step %d (%s)\n", What, Step, SBR_GetLastError());
    std::abort();
}

bool Documented(sbr_result R)
{
    return R == SBR_OK || R == SBR_ERROR_INVALID_ARGUMENT || R == SBR_ERROR_OUT_OF_RANGE || R == SBR_ERROR_OUT_OF_MEMORY;
}

uint64_t Voxels(const sbr_svo* S, int Step)
{
    sbr_scene_stats St{};
    if (SBR_GetSceneStats(S, &St) != SBR_OK) Die("SBR_GetSceneStats failed", Step);
    return St.Voxels;
}

// A coordinate near the scene: mostly inside [0, N), sometimes just outside or anywhere.
int32_t Coord(Reader& R, int32_t N)
{
    const uint8_t B = R.Get<uint8_t>();
    if (B < 240) return int32_t(B) % (N + 2) - 1;
    return R.Get<int32_t>();
}

// A size for a brush: small mostly, sometimes zero, negative, huge or not finite.
double BrushSize(Reader& R, int32_t N)
{
    const uint8_t B = R.Get<uint8_t>();
    switch (B % 16)
    {
    case 0: return 0;
    case 1: return -1.5;
    case 2: return std::numeric_limits<double>::quiet_NaN();
    case 3: return std::numeric_limits<double>::infinity();
    case 4: return 4.0 * N;
    default: return 0.25 * (1 + B / 16) + double(B % 4) * 0.5;
    }
}

double Centre(Reader& R, int32_t N)
{
    const uint8_t B = R.Get<uint8_t>();
    if (B == 255) return std::numeric_limits<double>::quiet_NaN();
    return double(int32_t(B) % (N + 4) - 2) + 0.25 * double(B % 4);
}

// A batch call (insert with or without values, delete, paint or query) of up to 64 entries with
// duplicates, some outside the scene (skipped or refused), sometimes a normal that is not finite
// or a NULL array. The voxel count must move by the distinct empty (occupied) voxels an insert
// (delete) names, as SBR_QueryVoxel saw them, and the result must say so; a query must agree with
// SBR_QueryVoxel entry by entry. False: nothing for the caller to check (a refused NULL array).
bool Batch(Reader& R, sbr_svo* S, int32_t N, int Step, sbr_result& Res, int64_t& Expect, edit_test::Grid* G)
{
    const uint8_t Op = R.Get<uint8_t>();
    const size_t Count = 1 + R.Get<uint8_t>() % 64;
    std::vector<sbr_ivec3> V(Count);
    std::vector<uint32_t> C(Count);
    std::vector<sbrv3> Nm(Count);
    for (size_t I = 0; I < Count; ++I)
    {
        V[I] = I && R.Get<uint8_t>() < 64 ? V[R.Get<uint8_t>() % I] : sbr_ivec3{Coord(R, N), Coord(R, N), Coord(R, N)};
        C[I] = R.Get<uint32_t>();
        const uint8_t Nb = R.Get<uint8_t>();
        Nm[I] = Nb < 128 ? sbrv3{0, 0, 0} : Nb < 254 ? sbrv3{float(Nb % 3) - 1, 1, 0} : sbrv3{NAN, 0, 0};
    }
    sbr_batch_options O{};
    O.SkipOutOfRange = Op >> 3 & 1u;
    O.Threads = Op >> 4 & 3u;
    sbr_voxel_values Vals{};
    Vals.Colours = Op & 64u ? C.data() : nullptr;
    Vals.Normals = Op & 128u ? Nm.data() : nullptr;
    const bool Values = Op % 8 == 1 || Op % 8 == 4; // the call takes Vals
    sbr_result Refusal = SBR_OK; // sabre.h: the first bad entry decides
    std::set<uint64_t> Empty, Full; // distinct voxels inside, by state before the call
    for (size_t I = 0; I < Count; ++I)
    {
        const sbr_ivec3 P = V[I];
        if (P.X < 0 || P.Y < 0 || P.Z < 0 || P.X >= N || P.Y >= N || P.Z >= N)
        {
            if (!O.SkipOutOfRange && Refusal == SBR_OK) Refusal = SBR_ERROR_OUT_OF_RANGE;
            continue;
        }
        if (Values && Vals.Normals && std::isnan(Nm[I].X) && Refusal == SBR_OK) Refusal = SBR_ERROR_INVALID_ARGUMENT;
        sbr_voxel_info In{};
        if (SBR_QueryVoxel(S, P, &In) != SBR_OK) Die("SBR_QueryVoxel failed inside the scene", Step);
        (In.Occupied ? Full : Empty).insert(uint64_t(P.X) | uint64_t(P.Y) << 21 | uint64_t(P.Z) << 42);
    }
    sbr_batch_result Out{};
    if (Op % 8 == 7) // a NULL array with a nonzero count
    {
        if (SBR_DeleteVoxels(S, nullptr, Count, &O, &Out) != SBR_ERROR_NULL_POINTER) Die("a NULL batch was not refused", Step);
        return false;
    }
    switch (Op % 8)
    {
    case 0:
    case 1: Res = SBR_InsertVoxels(S, V.data(), Count, Op % 8 ? &Vals : nullptr, &O, &Out); break;
    case 2:
    case 3: Res = SBR_DeleteVoxels(S, V.data(), Count, &O, &Out); break;
    case 4: Res = SBR_PaintVoxels(S, V.data(), Count, &Vals, &O, &Out); break;
    default:
    {
        std::vector<uint8_t> Occ(Count), Dep(Count);
        std::vector<uint32_t> Col(Count);
        std::vector<sbrv3> Nrm(Count);
        sbr_voxel_query_arrays Q{};
        Q.Occupied = Occ.data();
        Q.Colours = Col.data();
        Q.Normals = Nrm.data();
        Q.Depths = Dep.data();
        Res = SBR_QueryVoxels(S, V.data(), Count, &Q, &O, &Out);
        if (Res != (Refusal == SBR_ERROR_OUT_OF_RANGE ? Refusal : SBR_OK)) Die("SBR_QueryVoxels: an unexpected result", Step);
        if (Res == SBR_OK)
            for (size_t I = 0; I < Count; ++I)
            {
                sbr_voxel_info In{};
                if (SBR_QueryVoxel(S, V[I], &In) != SBR_OK) In = sbr_voxel_info{};
                if (Occ[I] != In.Occupied || (In.Occupied && (Dep[I] != In.Depth || Col[I] != In.Colour)))
                    Die("SBR_QueryVoxels differs from SBR_QueryVoxel", Step);
            }
        Expect = 0;
        return true;
    }
    }
    if (Res != Refusal && Res != SBR_ERROR_OUT_OF_MEMORY) Die("a batch was refused otherwise than its first bad entry says", Step);
    if (Res != SBR_OK) return true;
    const bool Ins = Op % 8 < 2;
    const bool Del = Op % 8 == 2 || Op % 8 == 3;
    Expect = Ins ? int64_t(Empty.size()) : Del ? -int64_t(Full.size()) : 0;
    if ((Ins || Del) && Out.VoxelsChanged != uint64_t(Ins ? Empty.size() : Full.size()))
        Die("a batch reported another count than it changed", Step);
    if (G && (Ins || Del))
        for (const std::set<uint64_t>* Set : {&Empty, &Full})
            for (uint64_t K : *Set)
            {
                const int32_t X = int32_t(K & 0x1FFFFF), Y = int32_t(K >> 21 & 0x1FFFFF), Z = int32_t(K >> 42);
                Ins ? G->Set(X, Y, Z, 0, 0) : G->Clear(X, Y, Z);
            }
    return true;
}

// A region step (scenes with the dense grid G only, so that the voxel count can be predicted): a
// copy of a box of any corners, checked against G, then pasted into S at any offset in any mode
// (or refused: an unknown mode, S pasted into itself). Sets Expect (the change of the voxel count
// when the paste succeeds) and updates G.
sbr_result RegionStep(Reader& R, sbr_svo* S, int32_t N, edit_test::Grid& G, int64_t& Expect, int Step)
{
    const sbr_ivec3 Min{Coord(R, N), Coord(R, N), Coord(R, N)}, Max{Coord(R, N), Coord(R, N), Coord(R, N)};
    sbr_svo* C = nullptr;
    const sbr_result Cr = SBR_CopyRegion(S, Min, Max, &C);
    if (!Documented(Cr)) Die("SBR_CopyRegion returned an undocumented result", Step);
    const int32_t Lo[3] = {std::max(Min.X, 0), std::max(Min.Y, 0), std::max(Min.Z, 0)};
    const int32_t Hi[3] = {std::min(Max.X, N - 1), std::min(Max.Y, N - 1), std::min(Max.Z, N - 1)};
    const bool Meets = Min.X <= Max.X && Min.Y <= Max.Y && Min.Z <= Max.Z && Lo[0] <= Hi[0] && Lo[1] <= Hi[1] && Lo[2] <= Hi[2];
    if ((Cr == SBR_OK) != Meets) Die("SBR_CopyRegion succeeded on a box outside the scene, or failed on one inside", Step);
    if (Cr != SBR_OK) return SBR_OK;
    if (SBR_ValidateScene(C) != SBR_OK) Die("the copy fails the validator", Step);
    // The copied box, by the grid: it must be what the copy holds.
    const int32_t Ext[3] = {Hi[0] - Lo[0] + 1, Hi[1] - Lo[1] + 1, Hi[2] - Lo[2] + 1};
    edit_test::Grid Box(std::max({Ext[0], Ext[1], Ext[2]}), false, false);
    for (int32_t Z = 0; Z < Ext[2]; ++Z)
        for (int32_t Y = 0; Y < Ext[1]; ++Y)
            for (int32_t X = 0; X < Ext[0]; ++X)
                if (G.Get(Lo[0] + X, Lo[1] + Y, Lo[2] + Z)) Box.Set(X, Y, Z, 0, 0);
    if (Voxels(C, Step) != Box.Count()) Die("the copy holds another number of voxels than its box", Step);
    const uint8_t How = R.Get<uint8_t>();
    const sbr_ivec3 At{Coord(R, N) - N / 2, Coord(R, N), Coord(R, N) + (How & 16u ? 0 : N / 3)};
    // 3 is no mode (and inside the enum's range of values, so a sanitizer may load it).
    const sbr_paste_mode Mode = sbr_paste_mode(How % 16 == 15 ? 3 : How % 3);
    sbr_paste_result PR{};
    const bool Self = How >= 248;
    const sbr_result Res = SBR_PasteRegion(S, Self ? S : C, At, Mode, &PR);
    SBR_DestroyScene(C);
    if ((How % 16 == 15 || Self) && Res != SBR_ERROR_INVALID_ARGUMENT) Die("a bad paste was not refused", Step);
    if (Res != SBR_OK) return Res;
    const uint64_t Before = G.Count();
    bool Clipped = false;
    for (int32_t Z = 0; Z < Ext[2]; ++Z)
        for (int32_t Y = 0; Y < Ext[1]; ++Y)
            for (int32_t X = 0; X < Ext[0]; ++X)
            {
                const int64_t D[3] = {int64_t(At.X) + X, int64_t(At.Y) + Y, int64_t(At.Z) + Z};
                if (D[0] < 0 || D[1] < 0 || D[2] < 0 || D[0] >= N || D[1] >= N || D[2] >= N)
                {
                    Clipped = true;
                    continue;
                }
                const bool On = Box.Get(X, Y, Z);
                if (Mode == SBR_PASTE_REPLACE || On) // replace: every voxel; union, subtract: the occupied ones
                {
                    if (On && Mode != SBR_PASTE_SUBTRACT) G.Set(int(D[0]), int(D[1]), int(D[2]), 0, 0);
                    else G.Clear(int(D[0]), int(D[1]), int(D[2]));
                }
            }
    if (bool(PR.Clipped) != Clipped) Die("SBR_PasteRegion's Clipped is wrong", Step);
    Expect = int64_t(G.Count()) - int64_t(Before);
    return Res;
}

// A channel operation: a user channel added (a random declaration, which may be refused) or
// removed (any index), or one voxel inserted or painted with random values for random channels
// (raw bytes: non-finite floats and bad indices are refused). Expect: the voxel count's change.
sbr_result ChannelStep(Reader& R, sbr_svo* S, int32_t N, int64_t& Expect, int Step, edit_test::Grid* G)
{
    const uint8_t Op = R.Get<uint8_t>();
    sbr_scene_info SI{};
    if (SBR_GetSceneInfo(S, &SI) != SBR_OK) Die("SBR_GetSceneInfo failed", Step);
    if (Op % 4 == 0)
    {
        static const char* const kNames[4] = {"a", "b", "material", "colour"};
        sbr_channel_desc D{};
        D.Name = kNames[Op / 4 % 4];
        D.Type = sbr_channel_type(R.Get<uint8_t>() % 7);
        D.Components = R.Get<uint8_t>() % 6;
        D.Reduction = sbr_reduction(R.Get<uint8_t>() % 6);
        D.Default.U32[0] = R.Get<uint32_t>();
        uint32_t C = 0;
        const sbr_result Res = SBR_AddChannel(S, &D, &C);
        if (Res == SBR_OK && C != SI.ChannelCount) Die("SBR_AddChannel gave another index than the table's end", Step);
        return Res;
    }
    if (Op % 4 == 1) return SBR_RemoveChannel(S, R.Get<uint8_t>() % (SI.ChannelCount + 2));
    const sbr_ivec3 V{Coord(R, N), Coord(R, N), Coord(R, N)};
    sbr_channel_value Values[4]{};
    const uint32_t K = R.Get<uint8_t>() % 5;
    for (uint32_t I = 0; I < K; ++I)
    {
        Values[I].Channel = R.Get<uint8_t>() % (SI.ChannelCount + 1);
        for (uint32_t& W : Values[I].Value.U32) W = R.Get<uint32_t>();
    }
    sbr_voxel_info Info{};
    const bool Inside = V.X >= 0 && V.Y >= 0 && V.Z >= 0 && V.X < N && V.Y < N && V.Z < N;
    if (Inside && SBR_QueryVoxel(S, V, &Info) != SBR_OK) Die("SBR_QueryVoxel failed inside the scene", Step);
    if (Op % 4 == 2)
    {
        const sbr_result Res = SBR_InsertVoxelValues(S, V, Values, K);
        Expect = Info.Occupied ? 0 : 1;
        if (Res == SBR_OK && G && G->In(V.X, V.Y, V.Z)) G->Set(V.X, V.Y, V.Z, 0, 0);
        return Res;
    }
    return SBR_PaintVoxelValues(S, V, Values, K);
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* Data, size_t Size)
{
    Reader R{Data, Size};
    const uint8_t Flags = R.Get<uint8_t>();
    sbr_empty_scene_desc E{};
    E.MaxDepth = 1u + R.Get<uint8_t>() % 7u;
    E.HasColour = Flags & 1u;
    E.HasNormal = (Flags >> 1) & 1u;
    sbr_svo* S = nullptr;
    if (SBR_CreateEmptyScene(&E, &S) != SBR_OK || !S) Die("SBR_CreateEmptyScene failed", -1);
    const int32_t N = int32_t(1) << E.MaxDepth;
    sbr_edit_options O{};
    static const double kWaste[4] = {0, 0.05, -1, 0.5};
    O.CompactWaste = kWaste[(Flags >> 2) & 3u];
    O.KeepNeighbourNormals = (Flags >> 4) & 1u;
    if (SBR_SetEditOptions(S, &O) != SBR_OK) Die("SBR_SetEditOptions failed", -1);

    std::unique_ptr<edit_test::Grid> G; // occupancy only (its attributes are checked by the tests)
    if (E.MaxDepth <= 4) G = std::make_unique<edit_test::Grid>(N, false, false);
    auto Put = [&](sbr_ivec3 V, bool On) {
        if (G && G->In(V.X, V.Y, V.Z)) On ? G->Set(V.X, V.Y, V.Z, 0, 0) : G->Clear(V.X, V.Y, V.Z);
    };
    uint64_t Count = 0;
    int Brushes = 0;
    for (int Step = 0; Step < 256 && R.N > 0; ++Step)
    {
        const uint8_t Kind = R.Get<uint8_t>();
        sbr_result Res = SBR_OK;
        int64_t Expect = 0; // the change of the voxel count when the call succeeds
        sbr_scene_info SI{};
        if (SBR_GetSceneInfo(S, &SI) != SBR_OK) Die("SBR_GetSceneInfo failed", Step);
        const uint32_t Builtins = uint32_t(E.HasColour) + uint32_t(E.HasNormal);
        if (Kind >= 240 && G && SI.ChannelCount == Builtins) Res = RegionStep(R, S, N, *G, Expect, Step); // copy and paste
        else if (Kind >= 224) Res = ChannelStep(R, S, N, Expect, Step, G.get()); // channels: add, remove, insert or paint values
        else switch (Kind % 8)
        {
        case 0:
        case 1:
        case 2: // a single voxel, inserted or deleted
        {
            const sbr_ivec3 V{Coord(R, N), Coord(R, N), Coord(R, N)};
            sbr_voxel_info I{};
            const bool Inside = V.X >= 0 && V.Y >= 0 && V.Z >= 0 && V.X < N && V.Y < N && V.Z < N;
            if (Inside && SBR_QueryVoxel(S, V, &I) != SBR_OK) Die("SBR_QueryVoxel failed inside the scene", Step);
            if (Kind % 8 == 2)
            {
                Res = SBR_DeleteVoxel(S, V);
                Expect = I.Occupied ? -1 : 0;
                if (Res == SBR_OK) Put(V, false);
            }
            else
            {
                sbr_voxel_attr A{};
                A.Colour = R.Get<uint32_t>();
                const uint8_t Nb = R.Get<uint8_t>();
                A.Normal = Nb < 200 ? sbrv3{0, 0, 0} : Nb < 250 ? sbrv3{float(Nb % 3) - 1, 1, 0} : sbrv3{NAN, 0, 0};
                Res = SBR_InsertVoxel(S, V, Kind % 8 == 0 ? &A : nullptr);
                Expect = I.Occupied ? 0 : 1;
                if (Res == SBR_OK) Put(V, true);
            }
            if (!Inside && Res == SBR_OK) Die("an edit outside the scene succeeded", Step);
            break;
        }
        case 3: // a single voxel by world position (the unit cube scene: voxel size 1 / N)
        {
            const sbr_dvec3 P{Centre(R, N) / N, Centre(R, N) / N, Centre(R, N) / N};
            sbr_ivec3 V{};
            const bool Known = SBR_WorldToVoxel(S, P, &V) == SBR_OK;
            sbr_voxel_info I{};
            if (Known && SBR_QueryVoxel(S, V, &I) != SBR_OK) Die("SBR_QueryVoxel failed on SBR_WorldToVoxel's voxel", Step);
            const bool Ins = R.Get<uint8_t>() & 1u;
            if (Ins)
            {
                Res = SBR_InsertVoxelAt(S, P, nullptr);
                Expect = I.Occupied ? 0 : 1;
            }
            else
            {
                Res = SBR_DeleteVoxelAt(S, P);
                Expect = I.Occupied ? -1 : 0;
            }
            if (Res == SBR_OK) Put(V, Ins);
            if (!Known && Res == SBR_OK) Die("an edit at a position SBR_WorldToVoxel refuses succeeded", Step);
            break;
        }
        case 4:
        case 5: // a brush
        {
            sbr_brush B{};
            const uint8_t Bb = R.Get<uint8_t>();
            B.Shape = Bb & 1u ? SBR_BRUSH_BOX : SBR_BRUSH_SPHERE;
            B.Op = sbr_brush_op(Bb / 2 % 3);
            B.Centre = sbr_dvec3{Centre(R, N), Centre(R, N), Centre(R, N)};
            B.Radius = BrushSize(R, N);
            B.HalfExtent = sbr_dvec3{BrushSize(R, N), BrushSize(R, N), BrushSize(R, N)};
            B.Colour = R.Get<uint32_t>();
            if (Bb & 64u) B.Normal = sbrv3{0, 0, 1};
            // At most 48 brushes an input: large removes with normals at depth 7 are slow under the
            // sanitizers, and 48 of them keep an input well inside the fuzzer's 20 s timeout.
            if (++Brushes > 48) continue;
            uint64_t Changed = 0;
            Res = SBR_ApplyBrush(S, &B, &Changed);
            if (Res == SBR_OK)
            {
                Expect = B.Op == SBR_BRUSH_ADD ? int64_t(Changed) : B.Op == SBR_BRUSH_REMOVE ? -int64_t(Changed) : 0;
                if (G) G->Brush(B);
            }
            break;
        }
        case 6: // compaction, or a batch
            if (Kind & 16u)
            {
                if (!Batch(R, S, N, Step, Res, Expect, G.get())) continue;
                break;
            }
            Res = SBR_CompactScene(S);
            break;
        default: // the viewer's place / destroy: the slot a ray picks, then the edit there
        {
            const sbr_dvec3 Org{Centre(R, N) / N, Centre(R, N) / N, -0.5};
            const sbr_dvec3 Dir{double(int8_t(R.Get<uint8_t>())) / 128.0, double(int8_t(R.Get<uint8_t>())) / 128.0, 1.0};
            uint32_t Found = 0;
            sbr_ivec3 V{};
            const bool Place = Kind & 8u;
            Res = Place ? SBR_GetNearestFreeSlot(S, Org, Dir, &Found, &V) : SBR_GetNearestLeafSlot(S, Org, Dir, &Found, &V);
            if (!Documented(Res)) Die("a nearest-slot query returned an undocumented result", Step);
            if (Res != SBR_OK || !Found) continue;
            sbr_voxel_info I{};
            if (SBR_QueryVoxel(S, V, &I) != SBR_OK) Die("the slot a ray found is outside the scene", Step);
            if (Place == bool(I.Occupied)) Die("the nearest free slot is occupied, or the nearest leaf empty", Step);
            Res = Place ? SBR_InsertVoxel(S, V, nullptr) : SBR_DeleteVoxel(S, V);
            Expect = Place ? 1 : -1;
            if (Res == SBR_OK) Put(V, Place);
            break;
        }
        }
        if (!Documented(Res)) Die("an edit returned an undocumented result", Step);
        if (SBR_ValidateScene(S) != SBR_OK) Die("the scene fails the validator", Step);
        const uint64_t Now = Voxels(S, Step);
        if (Res == SBR_OK && int64_t(Now) - int64_t(Count) != Expect) Die("the voxel count moved otherwise than the edit says", Step);
        if (Res != SBR_OK && Now != Count) Die("a failed edit changed the voxel count", Step);
        Count = Now;
    }
    if (G)
        for (int32_t Z = 0; Z < N; ++Z)
            for (int32_t Y = 0; Y < N; ++Y)
                for (int32_t X = 0; X < N; ++X)
                {
                    sbr_voxel_info I{};
                    if (SBR_QueryVoxel(S, sbr_ivec3{X, Y, Z}, &I) != SBR_OK) Die("SBR_QueryVoxel failed inside the scene", -2);
                    if (bool(I.Occupied) != G->Get(X, Y, Z))
                        Die("the tree and the dense reference differ", -2);
                }
    SBR_DestroyScene(S);
    return 0;
}
