// Scene lifetime, information, statistics and the structural validator.
#include "core/error.h"
#include "core/scene.h"

#include <cstdio>
#include <cstring>
#include <algorithm>
#include <cmath>

sbr_svo::~sbr_svo()
{
    sbr::DestroyEditState(*this);
    for (sbr::Block* B : Blocks)
    {
        if (!B) continue;
        bool InArena = B->InArena;
        const size_t Bytes = sbr::BlockBytes(*B);
        B->~Block();
        if (!InArena) Mem.Release(B, Bytes);
    }
    for (const Arena& A : Arenas) Mem.Release(A.Ptr, A.Bytes);
    if (Palette) Mem.Release(Palette, sizeof(sbr::ScenePalette));
    if (Channels)
    {
        Channels->~SceneChannels();
        Mem.Release(Channels, sizeof(sbr::SceneChannels));
    }
}

void sbr_svo::NewBlocks(size_t Count, uint32_t LastSlots)
{
    if (Count == 0) return;
    const uint32_t Last = std::min<uint32_t>(sbr::kEntriesPerBlock, std::max<uint32_t>(8, (LastSlots + 7) & ~7u));
    Blocks.reserve(Blocks.size() + Count);
    Arenas.reserve(Arenas.size() + 1);
    size_t Bytes = (Count - 1) * sizeof(sbr::Block) + sbr::BlockBytes(Last);
    char* P = static_cast<char*>(Mem.Allocate(Bytes, alignof(sbr::Block)));
    Arenas.push_back(Arena{P, Bytes});
    for (size_t I = 0; I < Count; ++I)
    {
        sbr::Block* B = new (P + I * sizeof(sbr::Block)) sbr::Block(&Mem);
        B->InArena = true;
        if (I + 1 == Count) B->Capacity = Last;
        Blocks.push_back(B);
    }
}

void sbr_svo::FullBlocks()
{
    for (sbr::Block*& Old : Blocks)
    {
        if (Old->Capacity == sbr::kEntriesPerBlock) continue;
        void* P = Mem.Allocate(sizeof(sbr::Block), alignof(sbr::Block)); // may throw: nothing changed yet
        sbr::Block* B = new (P) sbr::Block(&Mem);
        // The members' allocators are the scene's (equal), so the moves take the buffers over.
        B->NextFreeSlot = Old->NextFreeSlot;
        std::memcpy(B->Entries, Old->Entries, size_t(Old->Capacity) * sizeof(uint32_t));
        B->FarPtrs = std::move(Old->FarPtrs);
        B->GroupBase = std::move(Old->GroupBase);
        B->Streams.Builtin.Bytes = std::move(Old->Streams.Builtin.Bytes);
        B->Streams.Builtin.Uniform = Old->Streams.Builtin.Uniform;
        B->Streams.User = std::move(Old->Streams.User);
        B->Weight = std::move(Old->Weight);
        B->FreeRecs = std::move(Old->FreeRecs);
        B->Edit = Old->Edit;
        const bool InArena = Old->InArena;
        const size_t Bytes = sbr::BlockBytes(*Old);
        Old->~Block();
        if (!InArena) Mem.Release(Old, Bytes);
        Old = B;
    }
}

uint32_t sbr_svo::NewBlock()
{
    if (Blocks.size() == Blocks.capacity()) Blocks.reserve(std::max<size_t>(16, Blocks.capacity() * 2)); // may throw first
    void* P = Mem.Allocate(sizeof(sbr::Block), alignof(sbr::Block));
    Blocks.push_back(new (P) sbr::Block(&Mem));
    return uint32_t(Blocks.size() - 1);
}

namespace sbr {
namespace {

struct Walk
{
    uint64_t Nodes = 0, Leaves = 0, Voxels = 0;
};

// Visits every stored node once from the root, checking the structural invariants on the way
// (see SBR_ValidateScene). Returns false at the first problem, described in Problem.
bool WalkTree(const sbr_svo& S, Walk& W, char* Problem, size_t ProblemSize)
{
    struct Frame
    {
        NodeRef R;
        uint32_t Level;
    };
    Frame Pending[SBR_MAX_DEPTH + 1][8];
    uint32_t PendingCount[SBR_MAX_DEPTH + 1];
    uint32_t PendingNext[SBR_MAX_DEPTH + 1];

    auto Bad = [&](const char* Fmt, uint32_t A, uint32_t B, uint32_t C) {
        std::snprintf(Problem, ProblemSize, Fmt, A, B, C);
        return false;
    };
    const uint64_t TotalSlots = [&] {
        uint64_t T = 0;
        for (const Block* B : S.Blocks) T += B->NextFreeSlot;
        return T;
    }();
    if (S.Root.Blk >= S.Blocks.size() || S.Root.Slot >= S.Blocks[S.Root.Blk]->NextFreeSlot)
        return Bad("root %u:%u is outside the blocks (%u)", S.Root.Blk, S.Root.Slot, uint32_t(S.Blocks.size()));
    // The rank directory: one entry per group of 8 used slots. As built, loaded or compacted (a
    // scene without edit state), the groups' record runs are back to back in slot order from
    // record 0, covering every record; edits keep group runs anywhere (the edit validator checks
    // them, validate_edits.cpp).
    for (uint32_t Bi = 0; S.HasRecords() && Bi < S.Blocks.size(); ++Bi)
    {
        const Block& B = *S.Blocks[Bi];
        const uint32_t N = B.NextFreeSlot;
        if (!N) continue;
        if (B.GroupBase.size() != (size_t(N) + 7) / 8)
            return Bad("block %u has %u directory entries for %u slots", Bi, uint32_t(B.GroupBase.size()), N);
        if (S.Edit) continue;
        uint64_t Sum = 0;
        for (uint32_t K = 0; K < N; ++K)
        {
            if (!(K & 7u) && B.GroupBase[K >> 3] != Sum)
                return Bad("block %u group %u starts at record %u, not after the groups before it", Bi, K >> 3, B.GroupBase[K >> 3]);
            Sum += PopCount(OccupiedMask(B.Entries[K]));
        }
        if (S.AttrStride && Sum * S.AttrStride != B.Records().size())
            return Bad("block %u holds %u records, its groups use %u", Bi, uint32_t(B.Records().size() / S.AttrStride), uint32_t(Sum));
        for (uint32_t St = 1; St < B.Streams.Count() && St <= S.UserChannels(); ++St)
        {
            const uint64_t Stride = ValueBytes(S.Channels->Table.Entries[S.Channels->Builtins + St - 1]);
            if (!B.Streams[St].Uniform && Sum * Stride != B.Streams[St].Bytes.size())
                return Bad("block %u stream %u does not hold one value per record (%u records)", Bi, St, uint32_t(Sum));
        }
    }
    // Iterative depth-first walk; Pending[L] holds the children still to visit at level L.
    PendingCount[0] = 1;
    PendingNext[0] = 0;
    Pending[0][0] = Frame{S.Root, 0};
    int32_t L = 0;
    while (L >= 0)
    {
        if (PendingNext[L] == PendingCount[L])
        {
            --L;
            continue;
        }
        Frame F = Pending[L][PendingNext[L]++];
        ++W.Nodes;
        if (W.Nodes > TotalSlots) return Bad("more nodes reachable than slots used (a cycle?) at %u:%u%c", F.R.Blk, F.R.Slot, ' ');
        uint32_t N = S.Node(F.R);
        uint32_t Leaf = LeafMask(N), Occ = OccupiedMask(N);
        if (Leaf & ~Occ) return Bad("node %u:%u has leaf bits %x outside its occupied mask", F.R.Blk, F.R.Slot, Leaf);
        if (F.Level > 0 && Occ == 0) return Bad("stored node %u:%u is empty%c", F.R.Blk, F.R.Slot, ' ');
        uint32_t ChildLevel = F.Level + 1;
        if (ChildLevel == S.MaxDepth && Leaf != Occ)
            return Bad("node %u:%u at the deepest level has non-leaf children (%x)", F.R.Blk, F.R.Slot, Occ & ~Leaf);
        uint32_t LeafCount = PopCount(Leaf);
        W.Leaves += LeafCount;
        uint32_t Shift = 3 * (S.MaxDepth - ChildLevel);
        W.Voxels += uint64_t(LeafCount) << Shift;
        if (S.HasRecords())
        {
            const Block* B = S.Blocks[F.R.Blk];
            if (F.R.Slot / 8 >= B->GroupBase.size())
                return Bad("node %u:%u has no attribute offset%c", F.R.Blk, F.R.Slot, ' ');
            const uint64_t Records = uint64_t(FirstRecord(*B, F.R.Slot)) + PopCount(Occ);
            if (Records * S.AttrStride > B->Records().size())
                return Bad("node %u:%u attribute run ends past its block's records (%u)", F.R.Blk, F.R.Slot,
                           uint32_t(B->Records().size()));
            if (B->Streams.Count() != 1 + S.UserChannels())
                return Bad("block %u has %u record streams, not %u", F.R.Blk, uint32_t(B->Streams.Count()),
                           1 + S.UserChannels());
            for (uint32_t St = 1; St < B->Streams.Count(); ++St)
            {
                const RecordStream& R = B->Streams[St];
                const uint64_t Stride = ValueBytes(S.Channels->Table.Entries[S.Channels->Builtins + St - 1]);
                if (R.Uniform ? R.Bytes.size() != Stride : Records * Stride > R.Bytes.size())
                    return Bad("node %u:%u records end past stream %u of its block", F.R.Blk, F.R.Slot, St);
            }
        }
        uint32_t NonLeaf = Occ & ~Leaf & 0xFFu;
        if (!NonLeaf) continue;
        NodeRef C;
        if (IsFar(N))
        {
            const Block* B = S.Blocks[F.R.Blk];
            if (ChildPtr(N) >= B->FarPtrs.size())
                return Bad("node %u:%u far pointer index %u out of range", F.R.Blk, F.R.Slot, ChildPtr(N));
            FarPtr P = B->FarPtrs[ChildPtr(N)];
            C = NodeRef{P.BlkIndex, P.NodeOffset};
        }
        else
        {
            C = NodeRef{F.R.Blk, ChildPtr(N)};
        }
        uint32_t Count = PopCount(NonLeaf);
        if (C.Blk >= S.Blocks.size()) return Bad("node %u:%u points to block %u, which does not exist", F.R.Blk, F.R.Slot, C.Blk);
        if (uint64_t(C.Slot) + Count > S.Blocks[C.Blk]->NextFreeSlot)
            return Bad("node %u:%u children run past their block's used slots (slot %u)", F.R.Blk, F.R.Slot, C.Slot);
        L = int32_t(ChildLevel);
        PendingCount[L] = 0;
        PendingNext[L] = 0;
        for (uint32_t K = 0; K < Count; ++K) Pending[L][PendingCount[L]++] = Frame{NodeRef{C.Blk, C.Slot + K}, ChildLevel};
    }
    return true;
}

} // namespace
} // namespace sbr

namespace sbr {

void BuildDirectory(Block& B)
{
    const uint32_t N = B.NextFreeSlot;
    Vec<uint32_t> G(B.GroupBase.get_allocator());
    G.resize((size_t(N) + 7) / 8);
    uint32_t Sum = 0;
    for (uint32_t S = 0; S < N; ++S)
    {
        if (!(S & 7u)) G[S >> 3] = Sum;
        Sum += PopCount(OccupiedMask(B.Entries[S]));
    }
    B.GroupBase.swap(G);
    ClearGroupTail(B);
}

sbr_result CheckSceneParams(const char* Fn, const SceneParams& P)
{
    if (P.MaxDepth < 1 || P.MaxDepth > SBR_MAX_DEPTH)
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: MaxDepth %u is outside 1..%d", Fn, P.MaxDepth, SBR_MAX_DEPTH);
    if (P.ScaleExponent < SBR_MIN_SCALE_EXPONENT || P.ScaleExponent > SBR_MAX_SCALE_EXPONENT)
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: ScaleExponent %d is outside %d..%d", Fn, P.ScaleExponent,
                    SBR_MIN_SCALE_EXPONENT, SBR_MAX_SCALE_EXPONENT);
    if (!(P.VoxelSize >= 0) || std::isinf(P.VoxelSize))
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: VoxelSize must be finite and >= 0", Fn);
    if (!std::isfinite(P.Origin.X) || !std::isfinite(P.Origin.Y) || !std::isfinite(P.Origin.Z))
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: Origin must be finite", Fn);
    if ((P.Allocator.Alloc == nullptr) != (P.Allocator.Free == nullptr))
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: give both Allocator.Alloc and Allocator.Free, or neither", Fn);
    if (P.ChannelCount && !P.Channels)
        return Fail(SBR_ERROR_NULL_POINTER, "%s: Channels is NULL with ChannelCount %u", Fn, P.ChannelCount);
    if (P.ChannelCount)
    {
        ChannelTable T = BuiltinChannels(P.HasColour, P.HasNormal);
        if (sbr_result R = AddChannels(Fn, T, P.Channels, P.ChannelCount)) return R;
    }
    return SBR_OK;
}

void AttachBudget(sbr_svo& S, Budget& B)
{
    B.Held.fetch_add(int64_t(sizeof(sbr_svo)), std::memory_order_relaxed);
    S.Mem.Limit = &B;
}

void DetachBudget(sbr_svo& S) noexcept
{
    if (S.Mem.Limit) S.Mem.Limit->Held.fetch_sub(int64_t(sizeof(sbr_svo)), std::memory_order_relaxed);
    S.Mem.Limit = nullptr;
}

sbr_svo* NewScene(const SceneParams& P)
{
    Memory Mem;
    Mem.Hooks = P.Allocator;
    void* Raw = Mem.Allocate(sizeof(sbr_svo), alignof(sbr_svo));
    sbr_svo* S = new (Raw) sbr_svo(P.Allocator);
    S->MaxDepth = P.MaxDepth;
    S->ScaleExponent = P.ScaleExponent;
    S->Origin = P.Origin;
    S->VoxelSize = P.VoxelSize > 0 ? P.VoxelSize : std::ldexp(1.0, P.ScaleExponent - int32_t(P.MaxDepth));
    S->HasColour = P.HasColour;
    S->HasNormal = P.HasNormal;
    S->SizedBlocks = P.SizedBlocks;
    S->AttrStride = 4 * (uint32_t(P.HasColour) + uint32_t(P.HasNormal));
    S->ColourOffset = 0;
    S->NormalOffset = P.HasColour ? 4 : 0;
    if (P.ChannelCount)
    {
        SceneOwner Own(S);
        ChannelTable T = BuiltinChannels(P.HasColour, P.HasNormal);
        if (AddChannels("NewScene", T, P.Channels, P.ChannelCount) != SBR_OK) throw std::bad_alloc();
        AttachChannels(*S, T);
        Own.Release();
    }
    return S;
}

void AttachChannels(sbr_svo& S, const ChannelTable& T)
{
    void* C = S.Mem.Allocate(sizeof(SceneChannels), alignof(SceneChannels));
    S.Channels = new (C) SceneChannels{};
    S.Channels->Table = T;
    S.Channels->Builtins = uint32_t(S.HasColour) + uint32_t(S.HasNormal);
    for (uint32_t I = 0; I < T.Count; ++I) S.Channels->Root[I] = T.Entries[I].Default;
}

void SummariseAttributes(double Weight, const double C[3], const double N[3], bool HasColour, bool HasNormal,
                         uint32_t& Colour, uint32_t& Normal)
{
    const double W = Weight > 0 ? Weight : 1.0;
    if (HasColour) Colour = SBR_PackColour(sbrv3{float(C[0] / W), float(C[1] / W), float(C[2] / W)});
    if (!HasNormal) return;
    double L = std::sqrt(N[0] * N[0] + N[1] * N[1] + N[2] * N[2]);
    if (L > 1e-3 * W)
    {
        Normal = SBR_PackNormal(sbrv3{float(N[0] / L), float(N[1] / L), float(N[2] / L)});
        return;
    }
    double Ax = std::fabs(N[0]), Ay = std::fabs(N[1]), Az = std::fabs(N[2]);
    sbrv3 F{0, 1, 0};
    if (L > 0)
    {
        if (Ax >= Ay && Ax >= Az) F = sbrv3{N[0] > 0 ? 1.f : -1.f, 0, 0};
        else if (Ay >= Az) F = sbrv3{0, N[1] > 0 ? 1.f : -1.f, 0};
        else F = sbrv3{0, 0, N[2] > 0 ? 1.f : -1.f};
    }
    Normal = SBR_PackNormal(F);
}

} // namespace sbr

namespace sbr {
void SceneBytes(const sbr_svo& S, sbr_scene_stats& Stats)
{
    Stats.Blocks = S.Blocks.size();
    Stats.FarPtrs = 0;
    Stats.DirectoryBytes = 0;
    Stats.UniformBlocks = 0;
    uint64_t Geo = S.Blocks.capacity() * sizeof(Block*) + S.Arenas.capacity() * sizeof(sbr_svo::Arena);
    uint64_t Attr = 0;
    for (const Block* B : S.Blocks)
    {
        Stats.FarPtrs += B->FarPtrs.size();
        Geo += BlockBytes(*B) + B->FarPtrs.capacity() * sizeof(FarPtr);
        const uint64_t Directory = B->GroupBase.capacity() * sizeof(uint32_t);
        Stats.DirectoryBytes += Directory;
        Attr += Directory + B->Records().capacity() + B->Weight.capacity() * sizeof(float);
        Attr += B->FreeRecs.capacity() * sizeof(FreeRecordRun);
        Attr += B->Streams.User.capacity() * sizeof(RecordStream);
        for (const RecordStream& St : B->Streams.User)
        {
            Attr += St.Bytes.capacity();
            Stats.UniformBlocks += St.Uniform;
        }
    }
    if (S.Channels) Attr += sizeof(SceneChannels);
    if (S.Palette) Attr += sizeof(ScenePalette);
    Stats.GeometryBytes = Geo;
    Stats.AttributeBytes = Attr;
    Stats.TotalBytes = Geo + Attr + sizeof(sbr_svo) + EditStateBytes(S);
}
} // namespace sbr

extern "C" {

SBR_API void SBR_DestroyScene(sbr_svo* Scene)
{
    if (!Scene) return;
    sbr::Memory Mem = Scene->Mem;
    Scene->~sbr_svo();
    Mem.Release(Scene, sizeof(sbr_svo));
}

SBR_API sbr_result SBR_GetSceneInfo(const sbr_svo* Scene, sbr_scene_info* Info)
{
    return sbr::Guard("SBR_GetSceneInfo", [&]() -> sbr_result {
        if (!Scene || !Info) return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_GetSceneInfo: %s is NULL", !Scene ? "Scene" : "OutInfo");
        Info->MaxDepth = Scene->MaxDepth;
        Info->ScaleExponent = Scene->ScaleExponent;
        Info->Origin = Scene->Origin;
        Info->VoxelSize = Scene->VoxelSize;
        Info->HasColour = Scene->HasColour;
        Info->HasNormal = Scene->HasNormal;
        Info->EntriesPerBlock = sbr::kEntriesPerBlock;
        Info->ChannelCount = Scene->Channels ? Scene->Channels->Table.Count
                                             : uint32_t(Scene->HasColour) + uint32_t(Scene->HasNormal);
        return SBR_OK;
    });
}


SBR_API sbr_result SBR_GetSceneStats(const sbr_svo* Scene, sbr_scene_stats* Stats)
{
    return sbr::Guard("SBR_GetSceneStats", [&]() -> sbr_result {
        if (!Scene || !Stats) return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_GetSceneStats: %s is NULL", !Scene ? "Scene" : "OutStats");
        sbr::Walk W;
        char Problem[256];
        if (!sbr::WalkTree(*Scene, W, Problem, sizeof(Problem)))
            return sbr::Fail(SBR_ERROR_CORRUPT, "SBR_GetSceneStats: invalid tree: %s", Problem);
        *Stats = sbr_scene_stats{};
        Stats->Nodes = W.Nodes;
        Stats->Leaves = W.Leaves;
        Stats->Voxels = W.Voxels;
        sbr::SceneBytes(*Scene, *Stats);
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_ValidateScene(const sbr_svo* Scene)
{
    return sbr::Guard("SBR_ValidateScene", [&]() -> sbr_result {
        if (!Scene) return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_ValidateScene: Scene is NULL");
        sbr::Walk W;
        char Problem[256];
        if (!sbr::WalkTree(*Scene, W, Problem, sizeof(Problem)))
            return sbr::Fail(SBR_ERROR_CORRUPT, "SBR_ValidateScene: %s", Problem);
        if (!sbr::ValidateEdits(*Scene, Problem, sizeof(Problem))) // waste, free lists, weights
            return sbr::Fail(SBR_ERROR_CORRUPT, "SBR_ValidateScene: %s", Problem);
        return SBR_OK;
    });
}

} // extern "C"
