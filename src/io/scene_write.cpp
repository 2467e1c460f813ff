// Saving scenes (docs/FORMAT.md): the tree in the canonical block layout of a fresh build, written
// in one sequential pass with a checksum per section, as version 2 (or version 1 on request). A
// scene already in that layout is written block by block; an edited one is re-packed on the way
// out (Plan), leaving out what edits orphaned. Either way a user stream whose records in a file
// block all hold one value is written as that value.
#include "core/error.h"
#include "io/scene_format.h"

#define XXH_INLINE_ALL
#include <xxhash.h>

#include <algorithm>
#include <memory>
#include <vector>

namespace sbr {
namespace io {
namespace {

struct Sink
{
    virtual ~Sink() = default;
    virtual sbr_result Write(const void* Data, size_t Bytes) = 0;
    virtual sbr_result WriteAt(uint64_t Offset, const void* Data, size_t Bytes) = 0;
};

struct FileSink final : Sink
{
    AtomicFile F;
    sbr_result Write(const void* D, size_t B) override { return F.Write(D, B); }
    sbr_result WriteAt(uint64_t O, const void* D, size_t B) override { return F.WriteAt(O, D, B); }
};

struct MemorySink final : Sink
{
    uint8_t* Buf;
    size_t Cap, Pos = 0;
    MemorySink(void* B, size_t C) : Buf(static_cast<uint8_t*>(B)), Cap(C) {}
    sbr_result Write(const void* D, size_t B) override
    {
        sbr_result R = WriteAt(Pos, D, B);
        Pos += B;
        return R;
    }
    sbr_result WriteAt(uint64_t O, const void* D, size_t B) override
    {
        if (O > Cap || B > Cap - O) return Fail(SBR_ERROR_INTERNAL, "scene image larger than planned");
        std::memcpy(Buf + O, D, B);
        return SBR_OK;
    }
};

// Stages 32-bit little-endian words of one section, hashing them on the way to the sink; byte
// fields (the channel table, user records) go through PutBytes and PutNumbers.
class SectionWriter
{
public:
    explicit SectionWriter(Sink& S) : S_(S) { XXH3_64bits_reset(&State_); }
    sbr_result Put(uint32_t W)
    {
        Buf_[N_++] = W;
        return N_ == kWords ? Flush() : SBR_OK;
    }
    sbr_result PutWords(const uint32_t* W, size_t Count)
    {
        while (Count)
        {
            size_t K = std::min(Count, kWords - N_);
            std::memcpy(Buf_ + N_, W, K * 4);
            N_ += K;
            W += K;
            Count -= K;
            if (N_ == kWords)
                if (sbr_result R = Flush()) return R;
        }
        return SBR_OK;
    }
    // Bytes as they are (after the staged words).
    sbr_result PutBytes(const void* Data, size_t Bytes)
    {
        if (sbr_result R = Flush()) return R;
        if (!Bytes) return SBR_OK;
        XXH3_64bits_update(&State_, Data, Bytes);
        return S_.Write(Data, Bytes);
    }
    // Numbers of Size bytes each (channel values), little-endian.
    sbr_result PutNumbers(const uint8_t* Data, size_t Bytes, uint32_t Size)
    {
        if constexpr (!kBigEndian) return PutBytes(Data, Bytes);
        uint8_t Tmp[4096];
        for (size_t Done = 0; Done < Bytes;)
        {
            const size_t K = std::min(Bytes - Done, sizeof Tmp);
            std::memcpy(Tmp, Data + Done, K);
            SwapNumbers(Tmp, K, Size);
            if (sbr_result R = PutBytes(Tmp, K)) return R;
            Done += K;
        }
        return SBR_OK;
    }
    sbr_result Finish(uint64_t& Hash)
    {
        if (sbr_result R = Flush()) return R;
        Hash = XXH3_64bits_digest(&State_);
        return SBR_OK;
    }

private:
    sbr_result Flush()
    {
        if (!N_) return SBR_OK;
        SwapWords(Buf_, N_);
        XXH3_64bits_update(&State_, Buf_, N_ * 4);
        sbr_result R = S_.Write(Buf_, N_ * 4);
        N_ = 0;
        return R;
    }
    static constexpr size_t kWords = 16384;
    Sink& S_;
    XXH3_state_t State_;
    uint32_t Buf_[kWords];
    size_t N_ = 0;
};

// The canonical layout of a scene: sibling arrays in post-order (children's subtrees first, the
// root last), packed greedily into blocks, a sibling array never straddling two blocks: what a
// fresh build of the same tree produces, without the slots, far pointers and records that edits
// orphaned.
struct Plan
{
    struct Node
    {
        NodeRef Old;        // where it lives in the scene
        uint32_t ChildBlk;  // new place of its first stored child (kNoChild: no stored children)
        uint32_t ChildSlot;
    };
    struct BlockCounts
    {
        uint32_t Nodes = 0, Far = 0, Records = 0;
    };
    const sbr_svo& S;
    std::vector<Node> Order;
    std::vector<BlockCounts> Blocks;
    std::vector<size_t> Start; // per new block: its first node in Order
    uint32_t Fill = kEntriesPerBlock;

    explicit Plan(const sbr_svo& Scene) : S(Scene) {}

    // Emits the sibling array of Count nodes at First (after their subtrees); returns its new place.
    NodeRef Emit(NodeRef First, uint32_t Count)
    {
        NodeRef Child[8];
        for (uint32_t K = 0; K < Count; ++K)
        {
            NodeRef R{First.Blk, First.Slot + K};
            uint32_t N = S.Node(R);
            Child[K] = NonLeafMask(N) ? Emit(S.FirstChild(R), PopCount(NonLeafMask(N))) : NodeRef{kNoChild, 0};
        }
        if (Fill + Count > kEntriesPerBlock)
        {
            Blocks.emplace_back();
            Start.push_back(Order.size());
            Fill = 0;
        }
        uint32_t Blk = uint32_t(Blocks.size() - 1);
        NodeRef Start{Blk, Fill};
        BlockCounts& C = Blocks.back();
        for (uint32_t K = 0; K < Count; ++K)
        {
            NodeRef R{First.Blk, First.Slot + K};
            Order.push_back(Node{R, Child[K].Blk, Child[K].Slot});
            C.Far += Child[K].Blk != kNoChild && Child[K].Blk != Blk;
            C.Records += PopCount(OccupiedMask(S.Node(R)));
        }
        C.Nodes += Count;
        Fill += Count;
        return Start;
    }
};

// What one save writes: the scene, its plan (null: the scene is canonical and its blocks are the
// file's), the header, and per file block its record count, its uniform user streams' mask and
// their values (in block, then stream order).
struct Job
{
    const sbr_svo& S;
    const Plan* P = nullptr;
    SceneHeader H;
    uint32_t Users = 0, Builtins = 0;
    uint32_t Stride[kMaxChannels] = {}; // value bytes per user stream
    uint32_t Size[kMaxChannels] = {};   // bytes per number per user stream
    std::vector<uint32_t> Records, Mask;
    std::vector<ChannelValue> Uniform;

    explicit Job(const sbr_svo& Scene) : S(Scene) {}
    uint32_t Blocks() const { return uint32_t(P ? P->Blocks.size() : S.Blocks.size()); }

    // Fn(Word) for the node words of file block B, in order (their occupancy is what counts).
    template <typename F> void ForEachNode(uint32_t B, F&& Fn) const
    {
        if (!P)
        {
            const Block& Blk = *S.Blocks[B];
            for (uint32_t K = 0; K < Blk.NextFreeSlot; ++K) Fn(Blk.Entries[K]);
            return;
        }
        for (size_t G = P->Start[B], E = G + P->Blocks[B].Nodes; G < E; ++G) Fn(S.Node(P->Order[G].Old));
    }
    // Fn(SourceBlock, FirstRecord, Count) for the records of file block B, in order, in maximal
    // runs of consecutive records of one source block.
    template <typename F> void ForEachRun(uint32_t B, F&& Fn) const
    {
        if (!P)
        {
            if (Records[B]) Fn(B, 0u, Records[B]);
            return;
        }
        uint32_t RunBlk = 0, RunFirst = 0, RunCount = 0;
        for (size_t G = P->Start[B], E = G + P->Blocks[B].Nodes; G < E; ++G)
        {
            const NodeRef R = P->Order[G].Old;
            const Block& Src = *S.Blocks[R.Blk];
            const uint32_t Cnt = PopCount(OccupiedMask(Src.Entries[R.Slot]));
            if (!Cnt) continue;
            const uint32_t First = FirstRecord(Src, R.Slot);
            if (RunCount && R.Blk == RunBlk && First == RunFirst + RunCount)
            {
                RunCount += Cnt;
                continue;
            }
            if (RunCount) Fn(RunBlk, RunFirst, RunCount);
            RunBlk = R.Blk, RunFirst = First, RunCount = Cnt;
        }
        if (RunCount) Fn(RunBlk, RunFirst, RunCount);
    }
    // Whether user stream K (0-based) holds one value in every record of file block B; Out is it.
    bool UniformStream(uint32_t B, uint32_t K, ChannelValue& Out) const
    {
        if (!Records[B]) return false;
        const uint32_t VB = Stride[K];
        const uint8_t* First = nullptr;
        bool Same = true;
        ForEachRun(B, [&](uint32_t Blk, uint32_t F, uint32_t C) {
            const RecordStream& St = S.Blocks[Blk]->Streams[K + 1];
            const uint32_t Step = St.Uniform ? 0 : VB, N = St.Uniform ? 1 : C;
            const uint8_t* V = St.Uniform ? St.Bytes.data() : St.Bytes.data() + size_t(F) * VB;
            if (!First) First = V;
            for (uint32_t I = 0; I < N && Same; ++I) Same = std::memcmp(First, V + size_t(I) * Step, VB) == 0;
        });
        std::memset(Out.Bytes, 0, sizeof Out.Bytes);
        if (Same) std::memcpy(Out.Bytes, First, VB);
        return Same;
    }
};

sbr_result Write(const Job& J, Sink& Out)
{
    const sbr_svo& S = J.S;
    const Plan* P = J.P;
    SceneHeader H = J.H;
    const bool V1 = H.Version == 1;
    uint8_t Head[kMaxHeaderBytes];
    EncodeHeader(H, Head); // placeholder; rewritten with the section checksums at the end
    if (sbr_result R = Out.Write(Head, H.HeaderBytes)) return R;
    // Block table.
    {
        SectionWriter W(Out);
        for (uint32_t B = 0; B < J.Blocks(); ++B)
        {
            const uint32_t Nodes = P ? P->Blocks[B].Nodes : S.Blocks[B]->NextFreeSlot;
            const uint32_t Far = P ? P->Blocks[B].Far : uint32_t(S.Blocks[B]->FarPtrs.size());
            for (uint32_t V : {Nodes, Far, J.Records[B], V1 ? 0u : J.Mask[B]})
                if (sbr_result R = W.Put(V)) return R;
        }
        if (sbr_result R = W.Finish(H.Secs[kSecBlocks].Hash)) return R;
    }
    // Nodes, then far pointers: near pointers where the children share the block.
    for (int Pass = 0; Pass < 2; ++Pass)
    {
        SectionWriter W(Out);
        if (!P)
        {
            for (const Block* B : S.Blocks)
            {
                sbr_result R = Pass == 0 ? W.PutWords(B->Entries, B->NextFreeSlot)
                                         : W.PutWords(reinterpret_cast<const uint32_t*>(B->FarPtrs.data()), 2 * B->FarPtrs.size());
                if (R) return R;
            }
        }
        size_t G = 0;
        for (uint32_t B = 0; P && B < P->Blocks.size(); ++B)
        {
            uint32_t Far = 0;
            for (uint32_t K = 0; K < P->Blocks[B].Nodes; ++K, ++G)
            {
                const Plan::Node& N = P->Order[G];
                uint32_t Word = S.Node(N.Old);
                uint32_t Out32;
                if (N.ChildBlk == kNoChild) Out32 = MakeNode(LeafMask(Word), OccupiedMask(Word), 0, false);
                else if (N.ChildBlk == B) Out32 = MakeNode(LeafMask(Word), OccupiedMask(Word), N.ChildSlot, false);
                else
                {
                    if (Pass == 1)
                    {
                        if (sbr_result R = W.Put(N.ChildBlk)) return R;
                        if (sbr_result R = W.Put(N.ChildSlot)) return R;
                    }
                    Out32 = MakeNode(LeafMask(Word), OccupiedMask(Word), Far++, true);
                }
                if (Pass == 0)
                    if (sbr_result R = W.Put(Out32)) return R;
            }
        }
        if (sbr_result R = W.Finish(H.Secs[Pass == 0 ? kSecNodes : kSecFar].Hash)) return R;
    }
    // Version 1's per-node record offsets: the prefix sums of the occupied counts.
    {
        SectionWriter W(Out);
        for (uint32_t B = 0; V1 && S.AttrStride && B < J.Blocks(); ++B)
        {
            uint32_t Base = 0;
            sbr_result R = SBR_OK;
            J.ForEachNode(B, [&](uint32_t Word) {
                if (!R) R = W.Put(Base);
                Base += PopCount(OccupiedMask(Word));
            });
            if (R) return R;
        }
        if (sbr_result R = W.Finish(H.Secs[kSecAttrBase].Hash)) return R;
    }
    // Stream 0: the built-in records, words.
    {
        SectionWriter W(Out);
        for (uint32_t B = 0; S.AttrStride && B < J.Blocks(); ++B)
        {
            sbr_result R = SBR_OK;
            J.ForEachRun(B, [&](uint32_t Blk, uint32_t F, uint32_t C) {
                const uint8_t* Rec = S.Blocks[Blk]->Records().data() + size_t(F) * S.AttrStride;
                if (!R) R = W.PutWords(reinterpret_cast<const uint32_t*>(Rec), size_t(C) * S.AttrStride / 4);
            });
            if (R) return R;
        }
        if (sbr_result R = W.Finish(H.Secs[kSecRecords].Hash)) return R;
    }
    if (!V1)
    {
        {
            SectionWriter W(Out);
            std::vector<uint8_t> Table;
            EncodeChannelTable(S, Table);
            if (sbr_result R = W.PutBytes(Table.data(), Table.size())) return R;
            if (sbr_result R = W.Finish(H.Secs[kSecChannels].Hash)) return R;
        }
        {
            SectionWriter W(Out);
            size_t V = 0;
            for (uint32_t B = 0; B < J.Blocks(); ++B)
                for (uint32_t K = 0; K < J.Users; ++K)
                    if (J.Mask[B] >> K & 1u)
                    {
                        uint8_t Tmp[kUniformValueBytes] = {};
                        std::memcpy(Tmp, J.Uniform[V++].Bytes, J.Stride[K]);
                        SwapNumbers(Tmp, J.Stride[K], J.Size[K]);
                        if (sbr_result R = W.PutBytes(Tmp, sizeof Tmp)) return R;
                    }
            if (sbr_result R = W.Finish(H.Secs[kSecUniform].Hash)) return R;
        }
        {
            SectionWriter W(Out);
            for (uint32_t K = 0; K < J.Users; ++K)
                for (uint32_t B = 0; B < J.Blocks(); ++B)
                {
                    if (J.Mask[B] >> K & 1u) continue;
                    const uint32_t VB = J.Stride[K];
                    sbr_result R = SBR_OK;
                    J.ForEachRun(B, [&](uint32_t Blk, uint32_t F, uint32_t C) {
                        const RecordStream& St = S.Blocks[Blk]->Streams[K + 1];
                        if (!St.Uniform)
                        {
                            if (!R) R = W.PutNumbers(St.Bytes.data() + size_t(F) * VB, size_t(C) * VB, J.Size[K]);
                            return;
                        }
                        for (uint32_t I = 0; I < C && !R; ++I) R = W.PutNumbers(St.Bytes.data(), VB, J.Size[K]);
                    });
                    const uint8_t Zero[4] = {};
                    const size_t Pad = (4 - size_t(J.Records[B]) * VB % 4) % 4;
                    if (!R) R = W.PutBytes(Zero, Pad);
                    if (R) return R;
                }
            if (sbr_result R = W.Finish(H.Secs[kSecUser].Hash)) return R;
        }
        {
            // The palette: nine words per entry, where it is not the default one.
            SectionWriter W(Out);
            const sbr_palette_entry* E = PaletteOf(S);
            for (uint32_t I = 0; (H.Flags & kFlagPalette) && I < SBR_PALETTE_SIZE; ++I)
            {
                uint32_t Words[kPaletteEntryWords];
                std::memcpy(Words, &E[I], sizeof Words);
                if (sbr_result R = W.PutWords(Words, kPaletteEntryWords)) return R;
            }
            if (sbr_result R = W.Finish(H.Secs[kSecPalette].Hash)) return R;
        }
    }
    EncodeHeader(H, Head);
    return Out.WriteAt(0, Head, H.HeaderBytes);
}

// Validates the scene and the options, plans its canonical layout and fills the job: the header's
// counts and sizes, each file block's records and uniform user streams.
sbr_result Prepare(const char* Fn, const sbr_svo* Scene, const sbr_save_options* Options, std::unique_ptr<Plan>& P,
                   std::unique_ptr<Job>& J)
{
    if (!Scene) return Fail(SBR_ERROR_NULL_POINTER, "%s: Scene is NULL", Fn);
    const uint32_t Version = Options && Options->Version ? Options->Version : kSceneVersion;
    if (Version > kSceneVersion)
        return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: sbr_save_options.Version %u: this library writes versions 1 and 2",
                    Fn, Version);
    if (Version == 1 && Scene->UserChannels())
        return Fail(SBR_ERROR_UNSUPPORTED,
                    "%s: sbr_save_options.Version 1: version 1 files hold no user channels (the scene has %u); save "
                    "version 2",
                    Fn, Scene->UserChannels());
    const bool Palette = !PaletteIsDefault(*Scene);
    if (Version == 1 && Palette)
        return Fail(SBR_ERROR_UNSUPPORTED,
                    "%s: sbr_save_options.Version 1: version 1 files hold no palette (the scene's differs from the "
                    "default); save version 2",
                    Fn);
    J.reset(new Job(*Scene));
    SceneHeader& H = J->H;
    H = SceneHeader{};
    H.Version = Version;
    H.MaxDepth = Scene->MaxDepth;
    H.ScaleExponent = Scene->ScaleExponent;
    H.Flags = (Scene->HasColour ? kFlagColour : 0) | (Scene->HasNormal ? kFlagNormal : 0) |
              (Scene->UserChannels() ? kFlagUser : 0) | (Version != 1 && Palette ? kFlagPalette : 0);
    H.Origin[0] = Scene->Origin.X;
    H.Origin[1] = Scene->Origin.Y;
    H.Origin[2] = Scene->Origin.Z;
    H.VoxelSize = Scene->VoxelSize;
    H.AttrStride = Scene->AttrStride;
    H.RootAttr[0] = Scene->RootAttr[0];
    H.RootAttr[1] = Scene->RootAttr[1];
    H.ChannelCount = Version == 1 ? 0 : ChannelsOf(*Scene).Count;
    // Record counts are written for a scene whose records some stream holds.
    const bool HasRecords = Scene->AttrStride != 0 || Scene->UserChannels() != 0;
    char Why[256];
    P.reset();
    if (CheckCanonical(*Scene, Why, sizeof Why, 0))
    {
        // Already compact: nothing orphaned, nothing to re-pack.
        H.BlockCount = uint32_t(Scene->Blocks.size());
        H.RootBlock = Scene->Root.Blk;
        H.RootSlot = Scene->Root.Slot;
        for (const Block* B : Scene->Blocks)
        {
            H.Nodes += B->NextFreeSlot;
            H.FarPtrs += B->FarPtrs.size();
            J->Records.push_back(HasRecords ? BlockRecordCount(*Scene, *B) : 0u);
        }
    }
    else
    {
        if (sbr_result R = CheckSceneValid(Fn, Scene, "the scene is invalid, nothing written")) return R;
        P.reset(new Plan(*Scene));
        size_t Slots = 0;
        for (const Block* B : Scene->Blocks) Slots += B->NextFreeSlot;
        P->Order.reserve(Slots); // the live nodes are at most the used slots
        P->Emit(Scene->Root, 1);
        H.BlockCount = uint32_t(P->Blocks.size());
        H.RootBlock = H.BlockCount - 1; // the root is the last sibling array
        H.RootSlot = P->Blocks.back().Nodes - 1;
        H.Nodes = P->Order.size();
        for (const Plan::BlockCounts& C : P->Blocks)
        {
            H.FarPtrs += C.Far;
            J->Records.push_back(HasRecords ? C.Records : 0u);
        }
        J->P = P.get();
    }
    for (uint32_t R : J->Records) H.Records += R;
    // The user streams: uniform in a file block where every record holds one value.
    J->Users = Scene->UserChannels();
    J->Builtins = Scene->Channels ? Scene->Channels->Builtins : 0;
    for (uint32_t K = 0; K < J->Users; ++K)
    {
        const Channel& C = Scene->Channels->Table.Entries[J->Builtins + K];
        J->Stride[K] = ValueBytes(C);
        J->Size[K] = TypeBytes(C.Type);
    }
    uint64_t UserBytes = 0;
    J->Mask.assign(J->Blocks(), 0);
    for (uint32_t B = 0; B < J->Blocks(); ++B)
        for (uint32_t K = 0; K < J->Users; ++K)
        {
            ChannelValue V;
            if (J->UniformStream(B, K, V))
            {
                J->Mask[B] |= 1u << K;
                J->Uniform.push_back(V);
            }
            else UserBytes += (uint64_t(J->Records[B]) * J->Stride[K] + 3) / 4 * 4;
        }
    H.Layout(H.Records * H.AttrStride, uint64_t(J->Uniform.size()) * kUniformValueBytes, UserBytes);
    return SBR_OK;
}

// SBR_SaveSceneToMemory(WithOptions) as Fn.
sbr_result SaveToMemory(const char* Fn, const sbr_svo* Scene, const sbr_save_options* Options, void* Buffer,
                        size_t Capacity, size_t* OutSize)
{
    return Guard(Fn, [&]() -> sbr_result {
        if (!OutSize) return Fail(SBR_ERROR_NULL_POINTER, "%s: OutSize is NULL", Fn);
        std::unique_ptr<Plan> P;
        std::unique_ptr<Job> J;
        if (sbr_result R = Prepare(Fn, Scene, Options, P, J)) return R;
        const uint64_t Bytes = J->H.FileBytes;
        if (Bytes > SIZE_MAX) return Fail(SBR_ERROR_OUT_OF_MEMORY, "%s: the image is too large", Fn);
        *OutSize = size_t(Bytes);
        if (!Buffer) return SBR_OK;
        if (Capacity < Bytes)
            return Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: Capacity %zu is below the %zu bytes needed", Fn, Capacity,
                        size_t(Bytes));
        MemorySink Out(Buffer, Capacity);
        return Write(*J, Out);
    });
}

} // namespace
} // namespace io
} // namespace sbr

extern "C" {

SBR_API sbr_result SBR_SaveScene(const sbr_svo* Scene, const char* Path, const sbr_save_options* Options)
{
    const char* Fn = "SBR_SaveScene";
    return sbr::Guard(Fn, [&]() -> sbr_result {
        if (!Path) return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: Path is NULL", Fn);
        std::unique_ptr<sbr::io::Plan> P;
        std::unique_ptr<sbr::io::Job> J;
        if (sbr_result R = sbr::io::Prepare(Fn, Scene, Options, P, J)) return R;
        sbr::io::FileSink Out;
        if (sbr_result R = Out.F.Open(Fn, Path)) return R;
        if (sbr_result R = sbr::io::Write(*J, Out)) return R;
        return Out.F.Commit(!(Options && Options->NoSync));
    });
}

SBR_API sbr_result SBR_SaveSceneToMemoryWithOptions(const sbr_svo* Scene, const sbr_save_options* Options,
                                                    void* Buffer, size_t Capacity, size_t* OutSize)
{
    return sbr::io::SaveToMemory("SBR_SaveSceneToMemoryWithOptions", Scene, Options, Buffer, Capacity, OutSize);
}

SBR_API sbr_result SBR_SaveSceneToMemory(const sbr_svo* Scene, void* Buffer, size_t Capacity, size_t* OutSize)
{
    return sbr::io::SaveToMemory("SBR_SaveSceneToMemory", Scene, nullptr, Buffer, Capacity, OutSize);
}

} // extern "C"
