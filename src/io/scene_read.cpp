// Loading scenes (docs/FORMAT.md): a file or an image in memory read in one pass straight into the
// blocks (one arena, no per-node allocation), every section's checksum and the canonical layout
// checked before the scene is trusted.
#include "core/error.h"
#include "io/scene_format.h"

#define XXH_INLINE_ALL
#include <xxhash.h>

#include <algorithm>
#include <cstdio>
#include <string>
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
    // 32-bit words, to the host's order.
    sbr_result Read(void* Dst, size_t Bytes)
    {
        if (sbr_result R = ReadBytes(Dst, Bytes)) return R;
        SwapWords(Dst, Bytes / 4);
        return SBR_OK;
    }
    // Bytes as they are.
    sbr_result ReadBytes(void* Dst, size_t Bytes)
    {
        if (!Bytes) return SBR_OK;
        if (sbr_result R = Src_.Read(Dst, Bytes)) return R;
        XXH3_64bits_update(&State_, Dst, Bytes);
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

// Version 2's sections 5 to 8 into S: the channel table, the uniform user streams' values, the user
// streams stored in full (each number finite; a stream stored in full holds two values at least,
// as the writer stores one value otherwise) and the palette. Table is the block table.
sbr_result ReadChannels(const char* Fn, const char* Name, Source& Src, const SceneHeader& H,
                        const std::vector<uint32_t>& Table, sbr_svo& S)
{
    ChannelTable T;
    ChannelValue Roots[kMaxChannels];
    {
        uint8_t Bytes[4 + kMaxChannels * kChannelEntryBytes];
        SectionReader R(Fn, Name, Src, H.Secs[kSecChannels], kSecChannels);
        const size_t N = size_t(H.Secs[kSecChannels].Bytes);
        if (sbr_result E = R.ReadBytes(Bytes, N)) return E;
        if (sbr_result E = R.Finish()) return E;
        if (sbr_result E = DecodeChannelTable(Fn, Name, H, Bytes, N, T, Roots)) return E;
    }
    const uint32_t Builtins = H.AttrStride / 4, Users = T.Count - Builtins;
    uint64_t UserBytes = 0;
    for (uint32_t B = 0; B < H.BlockCount; ++B)
        for (uint32_t K = 0; K < Users; ++K)
            if (!(Table[4 * B + 3] >> K & 1u)) UserBytes += (uint64_t(Table[4 * B + 2]) * ValueBytes(T.Entries[Builtins + K]) + 3) / 4 * 4;
    if (UserBytes != H.Secs[kSecUser].Bytes)
        return Fail(SBR_ERROR_CORRUPT, "%s: %s: user records section size does not match the block and channel tables", Fn, Name);
    if (Users)
    {
        AttachChannels(S, T);
        for (uint32_t C = Builtins; C < T.Count; ++C) S.Channels->Root[C] = Roots[C];
        for (Block* B : S.Blocks)
        {
            B->Streams.User.reserve(Users);
            for (uint32_t K = 0; K < Users; ++K) B->Streams.User.emplace_back(&S.Mem);
        }
    }
    auto Bad = [&](const char* Section, uint32_t B, uint32_t C, const char* Why) {
        return Fail(SBR_ERROR_CORRUPT, "%s: %s: %s: block %u channel %u \"%s\": %s", Fn, Name, Section, B, C,
                    T.Entries[C].Name, Why);
    };
    {
        SectionReader R(Fn, Name, Src, H.Secs[kSecUniform], kSecUniform);
        for (uint32_t B = 0; B < H.BlockCount; ++B)
            for (uint32_t K = 0; K < Users; ++K)
            {
                if (!(Table[4 * B + 3] >> K & 1u)) continue;
                const Channel& C = T.Entries[Builtins + K];
                const uint32_t VB = ValueBytes(C);
                uint8_t V[kUniformValueBytes];
                if (sbr_result E = R.ReadBytes(V, sizeof V)) return E;
                SwapNumbers(V, VB, TypeBytes(C.Type));
                for (uint32_t I = VB; I < kUniformValueBytes; ++I)
                    if (V[I]) return Bad("uniform values", B, Builtins + K, "value padding is not zero");
                if (!FiniteValue(C, V)) return Bad("uniform values", B, Builtins + K, "value is not a finite number");
                RecordStream& St = S.Blocks[B]->Streams[K + 1];
                St.Bytes.assign(V, V + VB);
                St.Uniform = true;
            }
        if (sbr_result E = R.Finish()) return E;
    }
    {
        SectionReader R(Fn, Name, Src, H.Secs[kSecUser], kSecUser);
        for (uint32_t K = 0; K < Users; ++K)
            for (uint32_t B = 0; B < H.BlockCount; ++B)
            {
                if (Table[4 * B + 3] >> K & 1u) continue;
                const Channel& C = T.Entries[Builtins + K];
                const uint32_t VB = ValueBytes(C), Rc = Table[4 * B + 2];
                RecordStream& St = S.Blocks[B]->Streams[K + 1];
                St.Bytes.resize(size_t(Rc) * VB);
                if (sbr_result E = R.ReadBytes(St.Bytes.data(), St.Bytes.size())) return E;
                uint8_t Pad[4] = {};
                const size_t PadBytes = (4 - St.Bytes.size() % 4) % 4;
                if (sbr_result E = R.ReadBytes(Pad, PadBytes)) return E;
                if (Pad[0] | Pad[1] | Pad[2] | Pad[3]) return Bad("user records", B, Builtins + K, "padding is not zero");
                SwapNumbers(St.Bytes.data(), St.Bytes.size(), TypeBytes(C.Type));
                bool Same = Rc > 0;
                for (uint32_t I = 0; I < Rc; ++I)
                {
                    const uint8_t* V = St.Bytes.data() + size_t(I) * VB;
                    if (!FiniteValue(C, V)) return Bad("user records", B, Builtins + K, "a record is not a finite number");
                    Same = Same && std::memcmp(V, St.Bytes.data(), VB) == 0;
                }
                if (Same) return Bad("user records", B, Builtins + K, "every record holds one value (stored in full, not uniform)");
            }
        if (sbr_result E = R.Finish()) return E;
    }
    // The palette: every entry as SBR_SetPalette checks it; a file holds one only where it is not
    // the default.
    SectionReader R(Fn, Name, Src, H.Secs[kSecPalette], kSecPalette);
    if (!(H.Flags & kFlagPalette)) return R.Finish();
    std::vector<sbr_palette_entry> E(SBR_PALETTE_SIZE);
    if (sbr_result Er = R.Read(E.data(), kPaletteBytes)) return Er;
    if (sbr_result Er = R.Finish()) return Er;
    for (uint32_t I = 0; I < SBR_PALETTE_SIZE; ++I)
        if (CheckPaletteEntry("palette", 0, I, E[I]) != SBR_OK)
        {
            const std::string Why = SBR_GetLastError(); // (Fail writes the buffer it points at)
            return Fail(SBR_ERROR_CORRUPT, "%s: %s: %s", Fn, Name, Why.c_str());
        }
    WritePalette(S, 0, SBR_PALETTE_SIZE, E.data());
    if (PaletteIsDefault(S))
        return Fail(SBR_ERROR_CORRUPT, "%s: %s: palette: the flag is set but every entry is the default (no palette is stored then)",
                    Fn, Name);
    return SBR_OK;
}

// Reads and checks the header: its first 16 bytes give the version, and so the header's size.
sbr_result ReadHeader(const char* Fn, const char* Name, Source& Src, uint64_t FileSize, uint8_t* Head, SceneHeader& H)
{
    size_t Avail = size_t(std::min<uint64_t>(FileSize, 16));
    if (sbr_result R = Src.Read(Head, Avail)) return R;
    if (Avail == 16 && std::memcmp(Head, kSceneMagic, 8) == 0)
    {
        const uint32_t Version = Get32(Head + 8);
        const size_t Want = Version >= 1 && Version <= kSceneVersion
                                ? size_t(std::min<uint64_t>(FileSize, HeaderBytesOf(Version)))
                                : Avail;
        if (sbr_result R = Src.Read(Head + Avail, Want - Avail)) return R;
        Avail = Want;
    }
    return CheckSceneHeader(Fn, Name, Head, Avail, FileSize, H);
}

sbr_result LoadFrom(const char* Fn, const char* Name, Source& Src, uint64_t FileSize, const sbr_load_options* Opt,
                    sbr_svo** Out, Budget& Bud)
{
    uint8_t Head[kMaxHeaderBytes];
    SceneHeader H;
    if (sbr_result R = ReadHeader(Fn, Name, Src, FileSize, Head, H)) return R;
    auto Corrupt = [&](const char* Why, uint32_t Blk) {
        return Fail(SBR_ERROR_CORRUPT, "%s: %s: block %u: %s", Fn, Name, Blk, Why);
    };
    const bool V1 = H.Version == 1;
    const bool HasRecords = H.AttrStride != 0 || (H.Flags & kFlagUser) != 0;
    const uint32_t Builtins = H.AttrStride / 4, Users = V1 ? 0 : H.ChannelCount - Builtins;

    // The block table: per block, its node, far pointer and record counts and (version 2) its
    // uniform user streams.
    std::vector<uint32_t> Table(size_t(H.BlockCount) * 4);
    {
        SectionReader R(Fn, Name, Src, H.Secs[kSecBlocks], kSecBlocks);
        if (sbr_result E = R.Read(Table.data(), Table.size() * 4)) return E;
        if (sbr_result E = R.Finish()) return E;
    }
    uint64_t SumNodes = 0, SumFar = 0, SumRec = 0, UniformCount = 0;
    for (uint32_t B = 0; B < H.BlockCount; ++B)
    {
        uint32_t N = Table[4 * B], F = Table[4 * B + 1], Rc = Table[4 * B + 2], Mask = Table[4 * B + 3];
        if (N == 0 || N > kEntriesPerBlock) return Corrupt("node count out of range", B);
        // Canonical packing: a block was closed only when the next sibling array (<= 8) did not fit.
        if (B + 1 < H.BlockCount && N + 8 <= kEntriesPerBlock) return Corrupt("block is not full", B);
        if (F > N || Rc > 8 * uint64_t(N) || (V1 && Mask != 0)) return Corrupt("bad counts", B);
        if (Users < 32 && (Mask >> Users) != 0)
            return Fail(SBR_ERROR_CORRUPT, "%s: %s: block table: block %u: uniform mask %08x has bits past the %u user streams",
                        Fn, Name, B, Mask, Users);
        if (Mask && Rc == 0)
            return Fail(SBR_ERROR_CORRUPT, "%s: %s: block table: block %u: uniform mask set on a block without records", Fn,
                        Name, B);
        SumNodes += N;
        SumFar += F;
        SumRec += Rc;
        UniformCount += BitCount64(Mask);
    }
    if (SumNodes != H.Nodes || SumFar != H.FarPtrs || (HasRecords ? SumRec : 0) != H.Records || (!HasRecords && SumRec != 0))
        return Fail(SBR_ERROR_CORRUPT, "%s: %s: block table totals do not match the header", Fn, Name);
    if (H.RootSlot >= Table[4 * H.RootBlock]) return Fail(SBR_ERROR_CORRUPT, "%s: %s: root slot out of range", Fn, Name);
    if (!V1 && H.Secs[kSecRecords].Bytes != SumRec * H.AttrStride)
        return Fail(SBR_ERROR_CORRUPT, "%s: %s: attribute records section size does not match the block table", Fn, Name);
    if (!V1 && H.Secs[kSecUniform].Bytes != UniformCount * kUniformValueBytes)
        return Fail(SBR_ERROR_CORRUPT, "%s: %s: uniform values section size does not match the block table's masks", Fn,
                    Name);
    // What the scene will hold, exactly (as LoadFrom allocates it below: a rank directory entry per
    // 8 nodes of a block; user streams at most their sections' bytes), before anything of it is
    // allocated.
    uint64_t Groups = 0;
    for (uint32_t B = 0; B < H.BlockCount; ++B) Groups += (uint64_t(Table[4 * B]) + 7) / 8;
    const double Holds = double(sizeof(sbr_svo)) + double(sizeof(sbr_svo::Arena)) +
                         double(H.BlockCount) * double(sizeof(Block) + sizeof(Block*)) +
                         double(H.FarPtrs) * double(sizeof(FarPtr)) +
                         (HasRecords ? double(Groups) * 4.0 + double(H.Records) * double(H.AttrStride) : 0.0) +
                         ((H.Flags & kFlagPalette) ? double(sizeof(ScenePalette)) : 0.0) +
                         (Users ? double(sizeof(SceneChannels)) +
                                      double(H.BlockCount) * double(Users) * double(sizeof(RecordStream)) +
                                      double(H.Secs[kSecUniform].Bytes) + double(H.Secs[kSecUser].Bytes)
                                : 0.0);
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
            if (V1) Blk.GroupBase.resize((size_t(Table[4 * B]) + 7) / 8);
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
            if (!V1 && HasRecords) BuildDirectory(*B); // the records of a file's block follow one another in slot order
        }
        if (sbr_result E = R.Finish()) return E;
    }
    {
        SectionReader R(Fn, Name, Src, H.Secs[kSecFar], kSecFar);
        for (Block* B : S.Blocks)
            if (sbr_result E = R.Read(B->FarPtrs.data(), B->FarPtrs.size() * sizeof(FarPtr))) return E;
        if (sbr_result E = R.Finish()) return E;
    }
    {
        // Version 1's per-node offsets must be the prefix sums of the occupied counts (canonical
        // rule 5): checked as they are read, they leave only the rank directory (one entry per 8
        // nodes). Version 2 stores none.
        SectionReader R(Fn, Name, Src, H.Secs[kSecAttrBase], kSecAttrBase);
        uint32_t Piece[1024];
        for (uint32_t Bi = 0; V1 && S.AttrStride && Bi < S.Blocks.size(); ++Bi)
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
    }
    {
        SectionReader RR(Fn, Name, Src, H.Secs[kSecRecords], kSecRecords);
        for (Block* B : S.Blocks)
            if (sbr_result E = RR.Read(B->Records().data(), B->Records().size())) return E;
        if (sbr_result E = RR.Finish()) return E;
    }
    if (!V1)
        if (sbr_result E = ReadChannels(Fn, Name, Src, H, Table, S)) return E;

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
        sbr::io::FileSource Src;
        if (sbr_result R = Src.F.Open(Fn, Path)) return R;
        uint8_t Head[sbr::io::kMaxHeaderBytes];
        sbr::io::SceneHeader H;
        // A file from a build with another block size is still described (it cannot be loaded).
        if (sbr_result R = sbr::io::ReadHeader(Fn, Path, Src, Src.F.Size(), Head, H))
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
        Info->FileBytes = Src.F.Size();
        Info->ChannelCount = H.Version == 1 ? Info->HasColour + Info->HasNormal : H.ChannelCount;
        return SBR_OK;
    });
}

SBR_API sbr_result SBR_ReadSceneFileChannels(const char* Path, sbr_channel_info* Out, uint32_t Capacity,
                                             uint32_t* OutCount)
{
    const char* Fn = "SBR_ReadSceneFileChannels";
    return sbr::Guard(Fn, [&]() -> sbr_result {
        if (!Path || !OutCount || (!Out && Capacity))
            return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: %s is NULL", Fn, !Path ? "Path" : !OutCount ? "OutCount" : "Out");
        sbr::io::FileSource Src;
        if (sbr_result R = Src.F.Open(Fn, Path)) return R;
        uint8_t Head[sbr::io::kMaxHeaderBytes];
        sbr::io::SceneHeader H;
        if (sbr_result R = sbr::io::ReadHeader(Fn, Path, Src, Src.F.Size(), Head, H)) return R;
        sbr::ChannelTable T = sbr::BuiltinChannels((H.Flags & sbr::io::kFlagColour) != 0, (H.Flags & sbr::io::kFlagNormal) != 0);
        if (H.Version != 1)
        {
            const sbr::io::SceneHeader::Sec& Sec = H.Secs[sbr::io::kSecChannels];
            uint8_t Bytes[4 + sbr::kMaxChannels * sbr::io::kChannelEntryBytes];
            if (sbr_result R = Src.F.Seek(Sec.Offset)) return R;
            sbr::io::SectionReader Rd(Fn, Path, Src, Sec, sbr::io::kSecChannels);
            if (sbr_result R = Rd.ReadBytes(Bytes, size_t(Sec.Bytes))) return R;
            if (sbr_result R = Rd.Finish()) return R;
            sbr::ChannelValue Roots[sbr::kMaxChannels];
            if (sbr_result R = sbr::io::DecodeChannelTable(Fn, Path, H, Bytes, size_t(Sec.Bytes), T, Roots)) return R;
        }
        *OutCount = T.Count;
        for (uint32_t I = 0; I < T.Count && I < Capacity; ++I) Out[I] = sbr::ChannelInfoOf(T.Entries[I]);
        return SBR_OK;
    });
}

} // extern "C"
