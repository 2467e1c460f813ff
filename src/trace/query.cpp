// Point queries: occupancy, leaf depth and attributes of one voxel (SBR_QueryVoxel) or of an
// array of voxels (SBR_QueryVoxels, the same descent per entry, spread over the workers).
#include "core/error.h"
#include "core/parallel.h"
#include "core/scene.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>

namespace sbr {

void ReadAttr(const sbr_svo& S, NodeRef R, uint32_t Oct, uint32_t& Colour, sbrv3& Normal)
{
    Colour = 0;
    Normal = sbrv3{0, 0, 0};
    const uint8_t* A = S.Attr(R, Oct);
    if (!A) return;
    uint32_t W;
    if (S.HasColour)
    {
        std::memcpy(&W, A + S.ColourOffset, 4);
        Colour = W;
    }
    if (S.HasNormal)
    {
        std::memcpy(&W, A + S.NormalOffset, 4);
        Normal = SBR_UnpackNormal(W);
    }
}

// The voxel V (inside the scene) as SBR_QueryVoxel reports it, and where Cell is given, the
// (node, octant) of its leaf when occupied; false when the tree is deeper than MaxDepth (a corrupt
// scene).
bool QueryOne(const sbr_svo& S, sbr_ivec3 V, sbr_voxel_info& Out, NodeRef* Cell = nullptr, uint32_t* CellOct = nullptr)
{
    Out = sbr_voxel_info{};
    NodeRef R = S.Root;
    for (uint32_t Level = 0; Level < S.MaxDepth; ++Level)
    {
        const uint32_t Bit = S.MaxDepth - Level - 1;
        const uint32_t Oct = (uint32_t(V.X) >> Bit & 1u) | (uint32_t(V.Y) >> Bit & 1u) << 1 | (uint32_t(V.Z) >> Bit & 1u) << 2;
        const uint32_t Node = S.Node(R);
        if (NonLeafMask(Node) >> Oct & 1u)
        {
            R = S.Child(R, Oct);
            continue;
        }
        // Empty, or a leaf: the cell of this level holding the voxel.
        const int32_t Size = int32_t(1) << Bit;
        Out.Depth = Level + 1;
        Out.Leaf = sbr_box{{V.X & ~(Size - 1), V.Y & ~(Size - 1), V.Z & ~(Size - 1)}, Size};
        if (OccupiedMask(Node) >> Oct & 1u)
        {
            Out.Occupied = 1;
            ReadAttr(S, R, Oct, Out.Colour, Out.Normal);
            if (Cell) *Cell = R;
            if (CellOct) *CellOct = Oct;
        }
        return true;
    }
    return false;
}

// Inside [0, 2^MaxDepth) on every axis: no bit at or above MaxDepth (a negative one has the sign bit).
inline bool Inside(const sbr_svo& S, sbr_ivec3 V) { return ((uint32_t(V.X) | uint32_t(V.Y) | uint32_t(V.Z)) >> S.MaxDepth) == 0; }

} // namespace sbr

extern "C" {

SBR_API sbr_result SBR_QueryVoxel(const sbr_svo* Scene, sbr_ivec3 V, sbr_voxel_info* Out)
{
    return sbr::Guard("SBR_QueryVoxel", [&]() -> sbr_result {
        if (!Scene || !Out) return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_QueryVoxel: %s is NULL", !Scene ? "Scene" : "OutInfo");
        const int64_t N = int64_t(1) << Scene->MaxDepth;
        if (V.X < 0 || V.Y < 0 || V.Z < 0 || V.X >= N || V.Y >= N || V.Z >= N)
            return sbr::Fail(SBR_ERROR_OUT_OF_RANGE, "SBR_QueryVoxel: voxel (%d, %d, %d) is outside the scene [0, %lld)",
                             V.X, V.Y, V.Z, (long long)N);
        if (!sbr::QueryOne(*Scene, V, *Out)) return sbr::Fail(SBR_ERROR_INTERNAL, "SBR_QueryVoxel: tree deeper than MaxDepth");
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_QueryVoxelValues(const sbr_svo* Scene, sbr_ivec3 V, sbr_voxel_info* OutInfo, sbr_value* OutValues,
                                        uint32_t Capacity)
{
    return sbr::Guard("SBR_QueryVoxelValues", [&]() -> sbr_result {
        if (!Scene) return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_QueryVoxelValues: Scene is NULL");
        if (Capacity && !OutValues)
            return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_QueryVoxelValues: OutValues is NULL with Capacity %u", Capacity);
        const uint32_t Channels = Scene->Channels ? Scene->Channels->Table.Count
                                                  : uint32_t(Scene->HasColour) + uint32_t(Scene->HasNormal);
        if (OutValues && Capacity < Channels)
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_QueryVoxelValues: Capacity %u is below the scene's %u channels",
                             Capacity, Channels);
        if (!sbr::Inside(*Scene, V))
            return sbr::Fail(SBR_ERROR_OUT_OF_RANGE, "SBR_QueryVoxelValues: voxel (%d, %d, %d) is outside the scene [0, %lld)",
                             V.X, V.Y, V.Z, (long long)(int64_t(1) << Scene->MaxDepth));
        sbr_voxel_info Info;
        sbr::NodeRef Cell{0, 0};
        uint32_t Oct = 0;
        if (!sbr::QueryOne(*Scene, V, Info, &Cell, &Oct))
            return sbr::Fail(SBR_ERROR_INTERNAL, "SBR_QueryVoxelValues: tree deeper than MaxDepth");
        if (OutInfo) *OutInfo = Info;
        if (!OutValues) return SBR_OK;
        const uint32_t Index = Info.Occupied ? Scene->RecordIndex(Cell, Oct) : 0;
        for (uint32_t C = 0; C < Channels; ++C)
        {
            sbr::ChannelValue Value;
            if (Info.Occupied) sbr::ReadChannelValue(*Scene, C, Cell.Blk, Index, Value);
            else std::memset(Value.Bytes, 0, sizeof Value.Bytes);
            std::memcpy(&OutValues[C], Value.Bytes, sizeof(sbr_value));
        }
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_ReadRecord(const sbr_svo* Scene, uint64_t Record, uint32_t Channel, sbr_value* OutValue)
{
    return sbr::Guard("SBR_ReadRecord", [&]() -> sbr_result {
        if (!Scene || !OutValue)
            return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_ReadRecord: %s is NULL", !Scene ? "Scene" : "OutValue");
        const uint32_t Channels = Scene->Channels ? Scene->Channels->Table.Count
                                                  : uint32_t(Scene->HasColour) + uint32_t(Scene->HasNormal);
        if (Channel >= Channels)
            return sbr::Fail(SBR_ERROR_OUT_OF_RANGE, "SBR_ReadRecord: channel %u is outside the scene's %u channels", Channel,
                             Channels);
        const uint32_t Blk = uint32_t((Record - 1) >> 32), Index = uint32_t(Record - 1);
        const bool Root = Record != 0 && Blk == sbr::kNoRecordBlock && Index == 0;
        if (!Root && (Record == 0 || Blk >= Scene->Blocks.size() || Index >= sbr::BlockRecordCount(*Scene, *Scene->Blocks[Blk])))
            return sbr::Fail(SBR_ERROR_OUT_OF_RANGE, "SBR_ReadRecord: record %llu is not one of the scene's",
                             (unsigned long long)Record);
        sbr::ChannelValue Value;
        sbr::ReadChannelValue(*Scene, Channel, Blk, Index, Value);
        std::memcpy(OutValue, Value.Bytes, sizeof(sbr_value));
        return SBR_OK;
    });
}

// Every entry is checked first (nothing is written when one is bad); then the entries are read in
// chunks, on up to Options->Threads workers.
SBR_API sbr_result SBR_QueryVoxels(const sbr_svo* Scene, const sbr_ivec3* Voxels, size_t Count, const sbr_voxel_query_arrays* Out,
                                   const sbr_batch_options* Options, sbr_batch_result* OutResult)
{
    return sbr::Guard("SBR_QueryVoxels", [&]() -> sbr_result {
        if (OutResult) *OutResult = sbr_batch_result{};
        if (!Scene) return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_QueryVoxels: Scene is NULL");
        if (Options && Options->Threads > SBR_MAX_THREADS)
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_QueryVoxels: Threads %u is over SBR_MAX_THREADS (%u)", Options->Threads,
                             SBR_MAX_THREADS);
        if (!Count) return SBR_OK;
        if (!Voxels) return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_QueryVoxels: Voxels is NULL with Count %zu", Count);
        const bool Skip = Options && Options->SkipOutOfRange;
        uint64_t Skipped = 0;
        for (size_t I = 0; I < Count; ++I)
        {
            if (sbr::Inside(*Scene, Voxels[I])) continue;
            if (!Skip)
                return sbr::Fail(SBR_ERROR_OUT_OF_RANGE, "SBR_QueryVoxels: entry %zu: voxel (%d, %d, %d) is outside the scene [0, %lld)", I,
                                 Voxels[I].X, Voxels[I].Y, Voxels[I].Z, (long long)(int64_t(1) << Scene->MaxDepth));
            ++Skipped;
        }
        const sbr_voxel_query_arrays A = Out ? *Out : sbr_voxel_query_arrays{};
        const sbr::ChannelTable Table = sbr::ChannelsOf(*Scene);
        if (A.ChannelCount > Table.Count)
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_QueryVoxels: ChannelCount %u is over the scene's %u channels", A.ChannelCount,
                             Table.Count);
        const uint32_t Wanted = A.Channels ? A.ChannelCount : 0u;
        constexpr size_t kChunk = 4096;
        std::atomic<bool> Corrupt{false};
        sbr::ParallelFor((Count + kChunk - 1) / kChunk, sbr::ThreadCount(Options ? Options->Threads : 0), [&](size_t C, uint32_t) {
            const size_t End = std::min(Count, (C + 1) * kChunk);
            for (size_t I = C * kChunk; I < End; ++I)
            {
                sbr_voxel_info V{};
                sbr::NodeRef Cell{0, 0};
                uint32_t Oct = 0;
                if (sbr::Inside(*Scene, Voxels[I]) && !sbr::QueryOne(*Scene, Voxels[I], V, &Cell, &Oct)) Corrupt = true;
                for (uint32_t Ch = 0; Ch < Wanted; ++Ch)
                    if (A.Channels[Ch])
                    {
                        const uint32_t Bytes = sbr::ValueBytes(Table.Entries[Ch]);
                        sbr::ChannelValue Value;
                        if (V.Occupied) sbr::ReadChannelValue(*Scene, Ch, Cell.Blk, Scene->RecordIndex(Cell, Oct), Value);
                        else std::memset(Value.Bytes, 0, sizeof Value.Bytes);
                        std::memcpy(static_cast<uint8_t*>(A.Channels[Ch]) + I * Bytes, Value.Bytes, Bytes);
                    }
                if (A.Occupied) A.Occupied[I] = uint8_t(V.Occupied);
                if (A.Colours) A.Colours[I] = V.Occupied ? V.Colour : 0u;
                if (A.Normals) A.Normals[I] = V.Occupied ? V.Normal : sbrv3{0, 0, 0};
                if (A.Depths) A.Depths[I] = V.Occupied ? uint8_t(V.Depth) : uint8_t(0);
            }
        });
        if (Corrupt) return sbr::Fail(SBR_ERROR_INTERNAL, "SBR_QueryVoxels: tree deeper than MaxDepth");
        if (OutResult) OutResult->EntriesSkipped = Skipped;
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_WorldToVoxel(const sbr_svo* Scene, sbr_dvec3 P, sbr_ivec3* Out)
{
    return sbr::Guard("SBR_WorldToVoxel", [&]() -> sbr_result {
        if (!Scene || !Out) return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_WorldToVoxel: %s is NULL", !Scene ? "Scene" : "OutVoxel");
        if (!std::isfinite(P.X) || !std::isfinite(P.Y) || !std::isfinite(P.Z))
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_WorldToVoxel: position is not finite");
        const double N = std::ldexp(1.0, int(Scene->MaxDepth));
        double C[3] = {(P.X - Scene->Origin.X) / Scene->VoxelSize, (P.Y - Scene->Origin.Y) / Scene->VoxelSize,
                       (P.Z - Scene->Origin.Z) / Scene->VoxelSize};
        for (double& X : C)
        {
            X = std::floor(X);
            if (X < 0 || X >= N)
                return sbr::Fail(SBR_ERROR_OUT_OF_RANGE, "SBR_WorldToVoxel: (%g, %g, %g) is outside the scene", P.X, P.Y, P.Z);
        }
        *Out = sbr_ivec3{int32_t(C[0]), int32_t(C[1]), int32_t(C[2])};
        return SBR_OK;
    });
}

} // extern "C"
