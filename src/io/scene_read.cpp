// Loading scenes (docs/FORMAT.md): a file or an image in memory read in one pass straight into the
// blocks (one arena, no per-node allocation), every section's checksum and the canonical layout
// checked before the scene is trusted.
#include "core/error.h"
#include "io/scene_format.h"

#define XXH_INLINE_ALL
#include <xxhash.h>

#include <algorithm>
#include <cstdio>
#include <vector>

namespace sbr {
namespace io {
namespace {

struct Source
{
    virtual ~Source() = default;
    virtual sbr_result Read(void* Dst, size_t Bytes) = 0;
};

struct FileSource final : Source
{
    InputFile F;
    sbr_result Read(void* D, size_t B) override { return F.Read(D, B); }
};

struct MemorySource final : Source
{
    const uint8_t* P;
    size_t Size, Pos = 0;
    MemorySource(const void* D, size_t S) : P(static_cast<const uint8_t*>(D)), Size(S) {}
    sbr_result Read(void* D, size_t B) override
    {
        if (B > Size - Pos) return Fail(SBR_ERROR_CORRUPT, "SBR_LoadSceneFromMemory: the data ends early");
        if (B) std::memcpy(D, P + Pos, B);
        Pos += B;
        return SBR_OK;
    }
};

// Reads one section into consecutive destinations, hashing it, and checks its checksum.
class SectionReader
{
public:
    SectionReader(const char* Fn, const char* Name, Source& Src, const SceneHeader::Sec& Sec, uint32_t Index)
        : Fn_(Fn), Name_(Name), Src_(Src), Sec_(Sec), Index_(Index)
    {
        XXH3_64bits_reset(&State_);
    }
    sbr_result Read(void* Dst, size_t Bytes)
    {
        if (!Bytes) return SBR_OK;
        if (sbr_result R = Src_.Read(Dst, Bytes)) return R;
        XXH3_64bits_update(&State_, Dst, Bytes);
        SwapWords(Dst, Bytes / 4);
        return SBR_OK;
    }
    sbr_result Finish()
    {
        if (XXH3_64bits_digest(&State_) != Sec_.Hash)
            return Fail(SBR_ERROR_CORRUPT, "%s: %s: %s section checksum mismatch", Fn_, Name_, kSectionNames[Index_]);
        return SBR_OK;
    }

private:
    const char *Fn_, *Name_;
    Source& Src_;
    const SceneHeader::Sec& Sec_;
    uint32_t Index_;
    XXH3_state_t State_;
};

sbr_result LoadFrom(const char* Fn, const char* Name, Source& Src, uint64_t FileSize, const sbr_load_options* Opt,
                    sbr_svo** Out, Budget& Bud)
{
    uint8_t Head[kHeaderBytes];
    size_t Avail = size_t(std::min<uint64_t>(FileSize, kHeaderBytes));
    if (sbr_result R = Src.Read(Head, Avail)) return R;
    SceneHeader H;
    if (sbr_result R = CheckSceneHeader(Fn, Name, Head, Avail, FileSize, H)) return R;
    auto Corrupt = [&](const char* Why, uint32_t Blk) {
        return Fail(SBR_ERROR_CORRUPT, "%s: %s: block %u: %s", Fn, Name, Blk, Why);
    };

    // The block table: per block, its node, far pointer and record counts.
    std::vector<uint32_t> Table(size_t(H.BlockCount) * 4);
    {
        SectionReader R(Fn, Name, Src, H.Secs[kSecBlocks], kSecBlocks);
        if (sbr_result E = R.Read(Table.data(), Table.size() * 4)) return E;
        if (sbr_result E = R.Finish()) return E;
    }
    uint64_t SumNodes = 0, SumFar = 0, SumRec = 0;
    for (uint32_t B = 0; B < H.BlockCount; ++B)
    {
        uint32_t N = Table[4 * B], F = Table[4 * B + 1], Rc = Table[4 * B + 2];
        if (N == 0 || N > kEntriesPerBlock) return Corrupt("node count out of range", B);
        // Canonical packing: a block was closed only when the next sibling array (<= 8) did not fit.
        if (B + 1 < H.BlockCount && N + 8 <= kEntriesPerBlock) return Corrupt("block is not full", B);
        if (F > N || Rc > 8 * uint64_t(N) || Table[4 * B + 3] != 0) return Corrupt("bad counts", B);
        SumNodes += N;
        SumFar += F;
        SumRec += Rc;
    }
    if (SumNodes != H.Nodes || SumFar != H.FarPtrs || (H.AttrStride ? SumRec : 0) != H.Records ||
        (!H.AttrStride && SumRec != 0))
        return Fail(SBR_ERROR_CORRUPT, "%s: %s: block table totals do not match the header", Fn, Name);
    if (H.RootSlot >= Table[4 * H.RootBlock]) return Fail(SBR_ERROR_CORRUPT, "%s: %s: root slot out of range", Fn, Name);
    // What the scene will hold, exactly (as LoadFrom allocates it below: a rank directory entry per
    // 8 nodes of a block), before anything of it is allocated.
    uint64_t Groups = 0;
    for (uint32_t B = 0; B < H.BlockCount; ++B) Groups += (uint64_t(Table[4 * B]) + 7) / 8;
    const double Holds = double(sizeof(sbr_svo)) + double(sizeof(sbr_svo::Arena)) +
                         double(H.BlockCount) * double(sizeof(Block) + sizeof(Block*)) +
                         double(H.FarPtrs) * double(sizeof(FarPtr)) +
                         (H.AttrStride ? double(Groups) * 4.0 + double(H.Records) * double(H.AttrStride) : 0.0);
    CheckEstimate(Bud, Holds, true);

    SceneParams SP{};
    SP.MaxDepth = H.MaxDepth;
    SP.ScaleExponent = H.ScaleExponent;
    SP.Origin = sbr_dvec3{H.Origin[0], H.Origin[1], H.Origin[2]};
    SP.VoxelSize = H.VoxelSize;
    SP.Allocator = Opt ? Opt->Allocator : sbr_allocator{};
    SP.HasColour = (H.Flags & kFlagColour) != 0;
    SP.HasNormal = (H.Flags & kFlagNormal) != 0;
    if (sbr_result R = CheckSceneParams(Fn, SP)) return R;
    SceneOwner Own(NewScene(SP));
    sbr_svo& S = *Own.S;
    AttachBudget(S, Bud);
    S.Root = NodeRef{H.RootBlock, H.RootSlot};
    S.RootAttr[0] = H.RootAttr[0];
    S.RootAttr[1] = H.RootAttr[1];
    S.NewBlocks(H.BlockCount);
    for (uint32_t B = 0; B < H.BlockCount; ++B)
    {
        Block& Blk = *S.Blocks[B];
        Blk.NextFreeSlot = Table[4 * B];
        Blk.FarPtrs.resize(Table[4 * B + 1]);
        if (S.AttrStride)
        {
            Blk.GroupBase.resize((size_t(Table[4 * B]) + 7) / 8);
            Blk.Records().resize(size_t(Table[4 * B + 2]) * S.AttrStride);
        }
    }
    // The sections, in file order, straight into the blocks.
    {
        SectionReader R(Fn, Name, Src, H.Secs[kSecNodes], kSecNodes);
        for (Block* B : S.Blocks)
        {
            if (sbr_result E = R.Read(B->Entries, size_t(B->NextFreeSlot) * 4)) return E;
            ClearGroupTail(*B);
        }
        if (sbr_result E = R.Finish()) return E;
    }
    {
        SectionReader R(Fn, Name, Src, H.Secs[kSecFar], kSecFar);
        for (Block* B : S.Blocks)
            if (sbr_result E = R.Read(B->FarPtrs.data(), B->FarPtrs.size() * sizeof(FarPtr))) return E;
        if (sbr_result E = R.Finish()) return E;
    }
    if (S.AttrStride)
    {
        // The per-node offsets must be the prefix sums of the occupied counts (canonical rule 5):
        // checked as they are read, they leave only the rank directory (one entry per 8 nodes).
        SectionReader R(Fn, Name, Src, H.Secs[kSecAttrBase], kSecAttrBase);
        uint32_t Piece[1024];
        for (uint32_t Bi = 0; Bi < S.Blocks.size(); ++Bi)
        {
            Block* B = S.Blocks[Bi];
            uint32_t Sum = 0;
            for (uint32_t K0 = 0; K0 < B->NextFreeSlot; K0 += 1024)
            {
                const uint32_t N = std::min<uint32_t>(1024, B->NextFreeSlot - K0);
                if (sbr_result E = R.Read(Piece, size_t(N) * 4)) return E;
                for (uint32_t I = 0; I < N; ++I)
                {
                    const uint32_t K = K0 + I;
                    if (Piece[I] != Sum)
                        return Fail(SBR_ERROR_CORRUPT, "%s: %s: block %u slot %u: attribute offsets out of order", Fn, Name, Bi, K);
                    if (!(K & 7u)) B->GroupBase[K >> 3] = Sum;
                    Sum += PopCount(OccupiedMask(B->Entries[K]));
                }
            }
        }
        if (sbr_result E = R.Finish()) return E;
        SectionReader RR(Fn, Name, Src, H.Secs[kSecRecords], kSecRecords);
        for (Block* B : S.Blocks)
            if (sbr_result E = RR.Read(B->Records().data(), B->Records().size())) return E;
        if (sbr_result E = RR.Finish()) return E;
    }

    char Why[256];
    if (!CheckCanonical(S, Why, sizeof Why, Opt ? Opt->Threads : 0)) return Fail(SBR_ERROR_CORRUPT, "%s: %s: %s", Fn, Name, Why);
    if (Opt && Opt->FullValidation)
        if (sbr_result R = CheckSceneValid(Fn, &S, Name)) return R;
    DetachBudget(S);
    *Out = Own.Release();
    return SBR_OK;
}

// LoadFrom within the budget of the options.
sbr_result LoadWithin(const char* Fn, const char* Name, Source& Src, uint64_t FileSize, const sbr_load_options* Opt,
                      sbr_svo** Out)
{
    Budget Bud(Opt ? Opt->MaxMemoryBytes : 0);
    try
    {
        return LoadFrom(Fn, Name, Src, FileSize, Opt, Out, Bud);
    }
    catch (const OverBudget& E)
    {
        char What[600];
        std::snprintf(What, sizeof What, "%s", Name);
        return BudgetFail(Fn, E, "sbr_load_options.MaxMemoryBytes", What, "free memory first or load a smaller scene");
    }
}

} // namespace
} // namespace io
} // namespace sbr

extern "C" {

SBR_API sbr_result SBR_LoadScene(const char* Path, const sbr_load_options* Options, sbr_svo** OutScene)
{
    const char* Fn = "SBR_LoadScene";
    if (OutScene) *OutScene = nullptr;
    return sbr::Guard(Fn, [&]() -> sbr_result {
        if (!Path || !OutScene) return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: %s is NULL", Fn, !Path ? "Path" : "OutScene");
        sbr::io::FileSource Src;
        if (sbr_result R = Src.F.Open(Fn, Path)) return R;
        return sbr::io::LoadWithin(Fn, Path, Src, Src.F.Size(), Options, OutScene);
    });
}

SBR_API sbr_result SBR_LoadSceneFromMemory(const void* Data, size_t Size, const sbr_load_options* Options,
                                           sbr_svo** OutScene)
{
    const char* Fn = "SBR_LoadSceneFromMemory";
    if (OutScene) *OutScene = nullptr;
    return sbr::Guard(Fn, [&]() -> sbr_result {
        if ((!Data && Size) || !OutScene) return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: %s is NULL", Fn, !OutScene ? "OutScene" : "Data");
        sbr::io::MemorySource Src(Data, Size);
        return sbr::io::LoadWithin(Fn, "scene image", Src, Size, Options, OutScene);
    });
}

SBR_API sbr_result SBR_ReadSceneFileInfo(const char* Path, sbr_scene_file_info* Info)
{
    const char* Fn = "SBR_ReadSceneFileInfo";
    return sbr::Guard(Fn, [&]() -> sbr_result {
        if (!Path || !Info) return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: %s is NULL", Fn, !Path ? "Path" : "OutInfo");
        sbr::io::InputFile F;
        if (sbr_result R = F.Open(Fn, Path)) return R;
        uint8_t Head[sbr::io::kHeaderBytes];
        size_t Avail = size_t(std::min<uint64_t>(F.Size(), sbr::io::kHeaderBytes));
        if (sbr_result R = F.Read(Head, Avail)) return R;
        sbr::io::SceneHeader H;
        // A file from a build with another block size is still described (it cannot be loaded).
        if (sbr_result R = sbr::io::CheckSceneHeader(Fn, Path, Head, Avail, F.Size(), H))
            if (R != SBR_ERROR_UNSUPPORTED || H.EntriesPerBlock == sbr::kEntriesPerBlock) return R;
        *Info = sbr_scene_file_info{};
        Info->FormatVersion = H.Version;
        Info->EntriesPerBlock = H.EntriesPerBlock;
        Info->MaxDepth = H.MaxDepth;
        Info->ScaleExponent = H.ScaleExponent;
        Info->Origin = sbr_dvec3{H.Origin[0], H.Origin[1], H.Origin[2]};
        Info->VoxelSize = H.VoxelSize;
        Info->HasColour = (H.Flags & sbr::io::kFlagColour) != 0;
        Info->HasNormal = (H.Flags & sbr::io::kFlagNormal) != 0;
        Info->Blocks = H.BlockCount;
        Info->Nodes = H.Nodes;
        Info->FarPtrs = H.FarPtrs;
        Info->AttrRecords = H.Records;
        Info->FileBytes = F.Size();
        return SBR_OK;
    });
}

} // extern "C"
