// Batch edits: SBR_InsertVoxels, SBR_DeleteVoxels and SBR_PaintVoxels (sabre.h, "Batch edits").
// The sorts (Morton codes, the radix sorts, the parallel sort) are in batch_sort.cpp.
//
// Every call runs in three steps:
//  1. Check: every entry is checked before anything else (the message names the first bad one);
//     under SkipOutOfRange the entries outside the scene are counted and left out.
//  2. Sort: the entries' Morton codes, sorted with their array index as the tie-break, so that
//     the last entry given for a voxel is the one kept (array order: the last single call wins).
//  3. Apply, inside ONE transaction, so that an allocation failure anywhere leaves the scene as it
//     was: in a scene without attributes, one walk of the tree over the sorted codes
//     (batch_walk.h); with attributes, one engine pass over the sorted set (VoxelSetShape,
//     per-voxel values in the Painter). Derived normals come from the final occupancy: an insert
//     derives them before its pass from the scene plus the batch, a delete refreshes the
//     neighbours it exposes after its pass (the remove brush's refresh).
#include "edit/batch.h"
#include "core/parallel.h"
#include "edit/fast_path.h"
#include "edit/group_records.h"
#include "edit/shapes.h"
#include "edit/transaction.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <new>
#include <type_traits>
#include <vector>

namespace sbr {

namespace {

bool ZeroNormal(const sbrv3& N) { return N.X == 0 && N.Y == 0 && N.Z == 0; }

// The colour an insert or paint stores for the given RGBA8 (0 reads as opaque white, as for
// SBR_InsertVoxel).
inline uint32_t StoredColour(uint32_t C) { return C ? C : 0xFFFFFFFFu; }

// The batch's voxels: insert values, then the derived normals from the final occupancy (scene plus
// batch). Set is sorted by key, one entry per voxel.
void InsertValues(const sbr_svo& S, const sbr_ivec3* Voxels, const sbr_voxel_values* Values, const Vec<BatchEntry>& Sorted,
                  Vec<KeyedAttrs>& Set)
{
    const uint32_t* Colours = Values ? Values->Colours : nullptr;
    const sbrv3* Normals = Values ? Values->Normals : nullptr;
    Set.resize(Sorted.size());
    for (size_t I = 0; I < Sorted.size(); ++I)
    {
        const uint64_t Ix = Sorted[I].Index;
        KeyedAttrs& A = Set[I];
        A.Key = Sorted[I].Key;
        A.C = S.HasColour ? StoredColour(Colours ? Colours[Ix] : 0u) : 0u;
        A.N = S.HasNormal && Normals && !ZeroNormal(Normals[Ix]) ? SBR_PackNormal(Normals[Ix]) : 0u;
    }
    if (!S.HasNormal) return;
    const int32_t N = int32_t(1) << S.MaxDepth;
    auto Occupied = [&](int32_t X, int32_t Y, int32_t Z) {
        if (X < 0 || Y < 0 || Z < 0 || X >= N || Y >= N || Z >= N) return false;
        const uint64_t K = Morton(X, Y, Z);
        const KeyedAttrs* It = std::lower_bound(Set.data(), Set.data() + Set.size(), K);
        if (It != Set.data() + Set.size() && It->Key == K) return true;
        return Lookup(S, X, Y, Z, nullptr);
    };
    for (size_t I = 0; I < Sorted.size(); ++I)
    {
        const uint64_t Ix = Sorted[I].Index;
        if (Normals && !ZeroNormal(Normals[Ix])) continue;
        const sbr_ivec3 V = Voxels[Ix];
        int32_t Sx = 0, Sy = 0, Sz = 0;
        for (int32_t Dz = -1; Dz <= 1; ++Dz)
            for (int32_t Dy = -1; Dy <= 1; ++Dy)
                for (int32_t Dx = -1; Dx <= 1; ++Dx)
                    if ((Dx | Dy | Dz) && Occupied(V.X + Dx, V.Y + Dy, V.Z + Dz))
                    {
                        Sx -= Dx;
                        Sy -= Dy;
                        Sz -= Dz;
                    }
        if (!PackDerived(Sx, Sy, Sz, Set[I].N)) Set[I].N = SBR_PackNormal(sbrv3{0, 1, 0});
    }
}

// The paint values of the occupied voxels of the batch (the empty ones are dropped): the given
// attributes, the stored ones where an array is NULL or a normal is zero.
void PaintValues(const sbr_svo& S, const sbr_ivec3* Voxels, const sbr_voxel_values& Values, const Vec<BatchEntry>& Sorted,
                 Vec<KeyedAttrs>& Set)
{
    Set.reserve(Sorted.size());
    for (const BatchEntry& E : Sorted)
    {
        const sbr_ivec3 V = Voxels[E.Index];
        VoxelAttrs Old;
        if (!Lookup(S, V.X, V.Y, V.Z, &Old)) continue;
        KeyedAttrs A{E.Key, Old.C, Old.N, uint32_t(0)};
        A.U = uint32_t(E.Index); // (the entry; UserRows turns it into the entry's row)
        if (S.HasColour && Values.Colours) A.C = StoredColour(Values.Colours[E.Index]);
        if (S.HasNormal && Values.Normals && !ZeroNormal(Values.Normals[E.Index])) A.N = SBR_PackNormal(Values.Normals[E.Index]);
        Set.push_back(A);
    }
}

// The entries per worker of a batch's sort and of its walk, below which fewer workers are asked
// for (starting one costs about as much as sorting or walking that many entries).
constexpr size_t kParallelSort = size_t(1) << 15;
constexpr size_t kParallelEntries = 2048;
inline uint32_t WorkersFor(uint32_t Threads, size_t Entries, size_t PerWorker)
{
    return uint32_t(std::max<size_t>(1, std::min<size_t>(ThreadCount(Threads), Entries / PerWorker)));
}
// The largest insert batch that makes room in the blocks its runs go to before its walk
// (MakeRoomForInserts: one more descent per entry, which a batch that rewrites most of the nodes
// it passes does not need).
constexpr size_t kRoomEntries = size_t(1) << 14;
// The level the walk's work splits at: the subtrees below it (up to 8^Split) are its tasks.
inline uint32_t SplitLevel(uint32_t MaxDepth) { return MaxDepth >= 6 ? 2 : 1; }

// The paths of a small batch's voxels from the root, descended 16 side by side (DescendMany), so
// that the walk after finds them in the cache: a few random voxels share no node below the top
// levels, and one descent's cache misses would follow one another. Only the fetches matter: the
// depths are summed and the sum stored where the compiler must keep it (descents whose results
// go unused may be dropped, prefetches and all, as having no effect).
void FetchPaths(sbr_svo& S, const Vec<uint64_t>& Keys)
{
    FastPath<false> F(S, GetEditState(S));
    constexpr size_t kGroup = 16;
    DescentPath Paths[kGroup];
    uint32_t Depth[kGroup], Sum = 0;
    for (size_t I = 0; I < Keys.size(); I += kGroup)
    {
        const size_t N = std::min(kGroup, Keys.size() - I);
        F.DescendMany(Keys.data() + I, N, Paths, Depth);
        for (size_t J = 0; J < N; ++J) Sum += Depth[J];
    }
    volatile uint32_t Kept = Sum;
    (void)Kept;
}

// The parallel walk on Workers workers in one transaction (BatchGeometryParallel); false, with
// the scene as it was, when the workers need more new blocks than this reserved for them.
bool ApplyGeometryParallel(sbr_svo& S, Op Operation, const Vec<uint64_t>& Keys, uint32_t Workers, bool Drop, uint64_t& Changed)
{
    // New blocks the walk can need: every node it makes or moves takes at most 9 slots, and a
    // block is left for a new one only with less room than the largest region.
    const uint64_t Slots = uint64_t(Keys.size()) * (S.MaxDepth + 1) * 9;
    const uint64_t Room = kEntriesPerBlock > 2048 ? kEntriesPerBlock - kEntriesPerBlock / 32 : 1;
    const uint64_t Cap = S.Blocks.size() + Workers + 2 + Slots / Room;
    if (Cap >= (uint64_t(1) << 30)) return false;
    S.Blocks.reserve(size_t(Cap));
    BlockClaims Claims(&S.Mem, S.Blocks.capacity());
    std::vector<std::unique_ptr<EditState>> Own;
    std::vector<EditState*> States;
    for (uint32_t W = 0; W < Workers; ++W)
    {
        Own.push_back(std::unique_ptr<EditState>(new EditState(&S.Mem)));
        States.push_back(Own.back().get());
    }
    BatchWorkers P{States.data(), States.size(), &Claims, SplitLevel(S.MaxDepth)};
    // The block list gives back the room reserved for the workers (where that fails for want of
    // memory, it keeps it).
    auto GiveBack = [&S]() {
        try
        {
            S.Blocks.shrink_to_fit();
        }
        catch (const std::bad_alloc&)
        {
        }
    };
    try
    {
        Transact(S, [&](Transaction& T) { Changed = BatchGeometryParallel(T, P, Operation == kAdd, Keys.data(), Keys.size(), Drop); });
    }
    catch (const Transaction::BlocksFull&)
    {
        GiveBack();
        return false;
    }
    catch (...)
    {
        GiveBack();
        throw;
    }
    GiveBack();
    return true;
}

// Scenes without attributes: one walk of the tree over the sorted codes (batch_walk.h) in one
// transaction, on up to Threads workers for a large batch; returns the voxels it changed.
uint64_t ApplyGeometry(sbr_svo& S, Op Operation, const Vec<uint64_t>& Keys, uint32_t Threads)
{
    if (Keys.empty()) return 0;
    uint64_t Changed = 0;
    const uint32_t Workers = S.MaxDepth >= 3 ? WorkersFor(Threads, Keys.size(), kParallelEntries) : 1;
    if (Workers < 2 && Keys.size() <= kRoomEntries && S.MaxDepth >= 2)
    {
        if (Operation == kAdd) MakeRoomForInserts(S, GetEditState(S), Keys.data(), Keys.size());
        else FetchPaths(S, Keys);
    }
    // A delete sure to compact re-packs the tree without the batch's voxels (CompactWithout)
    // before any walk. Otherwise it drops the storage past the compaction's limit
    // (BatchDeleteGeometry), or, decided a sixteenth in, leaves the walk for that re-pack; where
    // the compaction fails, the scene is as it was and the delete runs again, queuing it all.
    bool Done = false;
    if (Operation == kRemove && DeleteCompacts(S, Keys.data(), Keys.size()))
        try
        {
            Changed = CompactWithout(S, Keys.data(), Keys.size(), Workers);
            Done = true;
        }
        catch (const std::bad_alloc&)
        {
        }
    for (bool Drop = Operation == kRemove; !Done; Drop = false)
        try
        {
            if (Workers < 2 || !ApplyGeometryParallel(S, Operation, Keys, Workers, Drop, Changed))
                Transact(S, [&](Transaction& T) {
                    Changed = Operation == kAdd ? BatchInsertGeometry(T, Keys.data(), Keys.size())
                                                : BatchDeleteGeometry(T, Keys.data(), Keys.size(), Drop);
                });
            break;
        }
        catch (const CompactFailed&)
        {
            if (!Drop) throw; // not thrown without Drop
        }
        catch (const RepackInstead&)
        {
            if (!Drop) throw; // not thrown without Drop
            try
            {
                Changed = CompactWithout(S, Keys.data(), Keys.size(), Workers);
                ClearLogs(S, *S.Edit); // the walk's, rolled back
                break;
            }
            catch (const std::bad_alloc&)
            {
            }
        }
    // A large batch grows far pointer tables by doubling: the changed blocks' tables give back
    // their spare capacity (where that fails for want of memory, they keep it).
    if (S.Edit && Keys.size() >= 4096)
        for (uint32_t Blk : S.Edit->Changed)
            try
            {
                S.Blocks[Blk]->FarPtrs.shrink_to_fit();
            }
            catch (const std::bad_alloc&)
            {
            }
    return Changed;
}

// Scenes with user channels: each entry of Set gets its row of user channels in Rows (U becomes
// 1 + its index there): the defaults (Insert) and the values the call gives for the entry's array
// index (Sorted[I].Index for an insert; for a paint, the index PaintValues left in U). Returns
// the user channels given (bit C: user channel C).
uint32_t UserRows(const sbr_svo& S, const sbr_voxel_values* Values, Vec<KeyedAttrs>& Set, Vec<uint8_t>& Rows, const BatchEntry* Sorted,
                  bool Insert)
{
    if (!S.UserChannels()) return 0;
    uint32_t Off[kMaxChannels];
    uint8_t Defaults[kMaxChannels * kMaxValueBytes];
    const uint32_t W = ValueRows::Layout(S, Off, Defaults), B0 = S.Channels->Builtins;
    Rows.resize(Set.size() * W);
    uint32_t Mask = 0;
    const uint32_t Given = Values && Values->Channels ? Values->ChannelCount : 0u;
    for (uint32_t C = B0; C < Given; ++C)
        if (Values->Channels[C]) Mask |= 1u << (C - B0);
    for (size_t I = 0; I < Set.size(); ++I)
    {
        uint8_t* Row = Rows.data() + I * W;
        std::memcpy(Row, Defaults, W);
        const uint64_t Ix = Insert ? Sorted[I].Index : Set[I].U;
        for (uint32_t M = Mask; M; M &= M - 1)
        {
            const uint32_t U = LowBit32(M), Bytes = ValueBytes(S.Channels->Table.Entries[B0 + U]);
            std::memcpy(Row + Off[U], static_cast<const uint8_t*>(Values->Channels[B0 + U]) + Ix * Bytes, Bytes);
        }
        Set[I].U = uint32_t(I + 1);
    }
    return Mask;
}

// The entries from which a batch with attributes packs the blocks its pass leaves with spare
// records (PackSpareRecords): a smaller one re-lays too few groups to leave much.
constexpr size_t kPackEntries = 4096;

// After an engine pass over a large set: every group the pass captured took a new run at the end
// of its block's records and its old run joined the free lists at the commit (the engine never
// reuses a run it may have to restore), so a block whose groups were mostly re-laid holds about
// twice its records, in streams grown by doubling. Each changed block with a quarter or more of
// its records free is laid out as a build lays it (PackRecords: the groups back to back, no free
// runs), and every changed block's streams give back their spare capacity; a packed block's
// directory and records are listed as changed whole. Where memory for a copy fails, the block
// stays as the pass left it (valid; later edits reuse its free runs).
template <typename T>
void Trim(Vec<T>& V)
{
    if (V.capacity() - V.size() > V.size() / 8 + 16) Vec<T>(V.begin(), V.end(), V.get_allocator()).swap(V);
}
void PackSpareRecords(sbr_svo& S)
{
    if (!S.Edit || !S.HasRecords()) return;
    EditState& E = *S.Edit;
    RecordLayout L;
    L.Of(S);
    const uint32_t Unit = DirtyRecordUnit(S);
    for (uint32_t Blk : E.Changed)
    {
        Block& B = *S.Blocks[Blk];
        try
        {
            if (uint64_t(B.Edit.WasteRecords) * 4 >= L.Count(B))
            {
                PackRecords(B, L);
                Vec<FreeRecordRun>(B.FreeRecs.get_allocator()).swap(B.FreeRecs);
                WidenRange(B.Edit.DirtyNodes, 0, B.NextFreeSlot); // (the directory words go with the nodes)
                if (const uint32_t N = L.Count(B)) WidenRange(B.Edit.DirtyAttr, 0, N * Unit);
            }
            for (uint32_t St = 0; St < L.Streams; ++St)
                if (L.PerRecord(B, St)) Trim(B.Streams[St].Bytes);
            Trim(B.Weight);
        }
        catch (const std::bad_alloc&)
        {
        }
    }
}

// One engine pass over Set (sorted, one entry per voxel) in one transaction; returns the voxels it
// changed. A remove refreshes the normals it exposes (RunBrush).
// Rows (scenes with user channels): each entry's row of user channels (value_rows.h), which
// KeyedAttrs::U - 1 indexes; Mask: the user channels a paint writes.
uint64_t ApplySet(sbr_svo& S, Op Operation, const Vec<KeyedAttrs>& Set, const uint8_t* Rows = nullptr, uint32_t Mask = 0)
{
    if (Set.empty()) return 0;
    Painter P{};
    P.Operation = Operation;
    P.Uniform = false;
    P.HasNormal = S.HasNormal;
    if (S.UserChannels())
    {
        P.Rows = &GetEditState(S).Values;
        P.KeyRows = Rows;
        P.PaintMask = Mask;
    }
    P.Keyed = KeyCursor(Set.data(), Set.data() + Set.size());
    const VoxelSetShape Sh(Set.data(), Set.data() + Set.size());
    uint64_t Changed = 0;
    Transact(S, [&](Transaction& T) {
        if (Operation == kRemove) RunBrush(T, Sh, P, &Changed);
        else RunShape(T, Sh, P, &Changed);
    });
    if (Set.size() >= kPackEntries) PackSpareRecords(S);
    return Changed;
}

// Scenes with attributes: the per-voxel values, then one engine pass (ApplySet); returns the
// voxels changed (paint: the occupied ones it rewrote).
uint64_t ApplyWithAttributes(sbr_svo& S, Op Operation, const sbr_ivec3* Voxels, const sbr_voxel_values* Values,
                             const Vec<BatchEntry>& Sorted)
{
    Vec<KeyedAttrs> Set(HookAllocator<KeyedAttrs>(&S.Mem));
    Vec<uint8_t> Rows(HookAllocator<uint8_t>(&S.Mem));
    if (Operation == kAdd)
    {
        InsertValues(S, Voxels, Values, Sorted, Set);
        const uint32_t Mask = UserRows(S, Values, Set, Rows, Sorted.data(), true);
        (void)Mask;
        return ApplySet(S, kAdd, Set, Rows.data());
    }
    if (Operation == kRemove)
    {
        Set.resize(Sorted.size());
        for (size_t I = 0; I < Sorted.size(); ++I) Set[I] = KeyedAttrs{Sorted[I].Key, 0, 0};
        return ApplySet(S, kRemove, Set);
    }
    PaintValues(S, Voxels, *Values, Sorted, Set);
    const uint32_t Mask = UserRows(S, Values, Set, Rows, nullptr, false);
    ApplySet(S, kPaint, Set, Rows.data(), Mask);
    return Set.size();
}

sbr_result RunBatch(const char* Fn, sbr_svo* S, Op Operation, const sbr_ivec3* Voxels, size_t Count, const sbr_voxel_values* Values,
                    const sbr_batch_options* Options, sbr_batch_result* Out)
{
    if (Out) *Out = sbr_batch_result{};
    if (!S) return Fail(SBR_ERROR_NULL_POINTER, "%s: Scene is NULL", Fn);
    uint64_t Skipped = 0;
    if (sbr_result R = CheckBatch(Fn, *S, Voxels, Count, Values, Options, Skipped)) return R;
    bool UserGiven = false;
    for (uint32_t C = 0; Values && Values->Channels && C < Values->ChannelCount; ++C) UserGiven |= Values->Channels[C] != nullptr;
    const bool Paints = (S->AttrStride && Values && ((S->HasColour && Values->Colours) || (S->HasNormal && Values->Normals))) || UserGiven;
    uint64_t Changed = 0;
    if (Operation != kPaint || Paints)
    {
        const uint32_t Threads = Options ? Options->Threads : 0;
        const uint32_t Workers = Skipped ? 1 : WorkersFor(Threads, Count, kParallelSort);
        if (S->HasRecords())
        {
            Vec<BatchEntry> Sorted(HookAllocator<BatchEntry>(&S->Mem));
            if (Workers > 1) SortBatchParallel(*S, Voxels, Count, Sorted, Workers);
            else SortBatch(*S, Voxels, Count, Sorted);
            Changed = ApplyWithAttributes(*S, Operation, Voxels, Values, Sorted);
        }
        else
        {
            Vec<uint64_t> Keys(HookAllocator<uint64_t>(&S->Mem));
            if (Workers > 1) SortKeysParallel(*S, Voxels, Count, Keys, Workers);
            else SortKeys(*S, Voxels, Count, Keys);
            Changed = ApplyGeometry(*S, Operation, Keys, Threads);
        }
    }
    if (Out)
    {
        Out->VoxelsChanged = Changed;
        Out->EntriesSkipped = Skipped;
    }
    return SBR_OK;
}

} // namespace

sbr_result CheckBatch(const char* Fn, const sbr_svo& S, const sbr_ivec3* Voxels, size_t Count, const sbr_voxel_values* Values,
                      const sbr_batch_options* Options, uint64_t& Skipped)
{
    Skipped = 0;
    if (Options && Options->Threads > SBR_MAX_THREADS)
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: Threads %u is over SBR_MAX_THREADS (%u)", Fn, Options->Threads, SBR_MAX_THREADS);
    if (!Count) return SBR_OK;
    if (!Voxels) return Fail(SBR_ERROR_NULL_POINTER, "%s: Voxels is NULL with Count %zu", Fn, Count);
    const bool Skip = Options && Options->SkipOutOfRange;
    const sbrv3* Normals = Values ? Values->Normals : nullptr;
    for (size_t I = 0; I < Count; ++I)
    {
        const sbr_ivec3 V = Voxels[I];
        if ((uint32_t(V.X) | uint32_t(V.Y) | uint32_t(V.Z)) >> S.MaxDepth)
        {
            if (Skip)
            {
                ++Skipped;
                continue;
            }
            return Fail(SBR_ERROR_OUT_OF_RANGE, "%s: entry %zu: voxel (%d, %d, %d) is outside the scene [0, %lld)", Fn, I, V.X, V.Y, V.Z,
                        (long long)(int64_t(1) << S.MaxDepth));
        }
        if (Normals && (!std::isfinite(Normals[I].X) || !std::isfinite(Normals[I].Y) || !std::isfinite(Normals[I].Z)))
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: entry %zu: the normal is not finite", Fn, I);
    }
    return CheckChannels(Fn, S, Count, Values);
}

sbr_result CheckChannels(const char* Fn, const sbr_svo& S, size_t Count, const sbr_voxel_values* Values)
{
    if (!Values || !Values->Channels) return SBR_OK;
    const ChannelTable T = ChannelsOf(S);
    if (Values->ChannelCount > T.Count)
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: ChannelCount %u is over the scene's %u channels", Fn, Values->ChannelCount, T.Count);
    const uint32_t B0 = uint32_t(S.HasColour) + uint32_t(S.HasNormal);
    for (uint32_t C = 0; C < Values->ChannelCount; ++C)
    {
        if (!Values->Channels[C]) continue;
        const Channel& Ch = T.Entries[C];
        if (C < B0)
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: Channels[%u] is the built-in \"%s\": give it through %s", Fn, C, Ch.Name,
                        S.HasColour && C == 0 ? "Colours" : "Normals");
        if (!IsFloat(Ch.Type)) continue;
        const uint8_t* P = static_cast<const uint8_t*>(Values->Channels[C]);
        for (size_t I = 0; I < Count; ++I)
            if (!FiniteValue(Ch, P + I * ValueBytes(Ch)))
                return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: entry %zu: the value of channel \"%s\" is not finite", Fn, I, Ch.Name);
    }
    return SBR_OK;
}


} // namespace sbr

using namespace sbr;

extern "C" {

SBR_API sbr_result SBR_InsertVoxels(sbr_svo* Scene, const sbr_ivec3* Voxels, size_t Count, const sbr_voxel_values* Values,
                                    const sbr_batch_options* Options, sbr_batch_result* OutResult)
{
    return Guard("SBR_InsertVoxels", [&]() {
        return RunBatch("SBR_InsertVoxels", Scene, kAdd, Voxels, Count, Values, Options, OutResult);
    });
}

SBR_API sbr_result SBR_DeleteVoxels(sbr_svo* Scene, const sbr_ivec3* Voxels, size_t Count, const sbr_batch_options* Options,
                                    sbr_batch_result* OutResult)
{
    return Guard("SBR_DeleteVoxels", [&]() {
        return RunBatch("SBR_DeleteVoxels", Scene, kRemove, Voxels, Count, nullptr, Options, OutResult);
    });
}

SBR_API sbr_result SBR_PaintVoxels(sbr_svo* Scene, const sbr_ivec3* Voxels, size_t Count, const sbr_voxel_values* Values,
                                   const sbr_batch_options* Options, sbr_batch_result* OutResult)
{
    return Guard("SBR_PaintVoxels", [&]() {
        return RunBatch("SBR_PaintVoxels", Scene, kPaint, Voxels, Count, Values, Options, OutResult);
    });
}

} // extern "C"
