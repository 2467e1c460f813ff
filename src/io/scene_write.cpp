// Saving scenes (docs/FORMAT.md): the tree in the canonical block layout of a fresh build, written
// in one sequential pass with a checksum per section. A scene already in that layout is written
// block by block; an edited one is re-packed on the way out (Plan), leaving out what edits orphaned.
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

// Stages 32-bit little-endian words of one section, hashing them on the way to the sink.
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
    sbr_result Finish(uint64_t& Hash)
    {
        if (sbr_result R = Flush()) return R;
        Hash = XXH3_64bits_digest(&State_);
        return SBR_OK;
    }

private:
    sbr_result Flush()
    {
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

sbr_result WriteScene(const sbr_svo& S, const Plan& P, const SceneHeader& H0, Sink& Out)
{
    SceneHeader H = H0;
    uint8_t Head[kHeaderBytes];
    EncodeHeader(H, Head); // placeholder; rewritten with the section checksums at the end
    if (sbr_result R = Out.Write(Head, kHeaderBytes)) return R;
    // Block table.
    {
        SectionWriter W(Out);
        for (const Plan::BlockCounts& C : P.Blocks)
        {
            for (uint32_t V : {C.Nodes, C.Far, S.AttrStride ? C.Records : 0u, 0u})
                if (sbr_result R = W.Put(V)) return R;
        }
        if (sbr_result R = W.Finish(H.Secs[kSecBlocks].Hash)) return R;
    }
    // Nodes, then far pointers: near pointers where the children share the block.
    for (int Pass = 0; Pass < 2; ++Pass)
    {
        SectionWriter W(Out);
        size_t G = 0;
        for (uint32_t B = 0; B < P.Blocks.size(); ++B)
        {
            uint32_t Far = 0;
            for (uint32_t K = 0; K < P.Blocks[B].Nodes; ++K, ++G)
            {
                const Plan::Node& N = P.Order[G];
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
    // Attribute offsets and records.
    if (S.AttrStride)
    {
        SectionWriter W(Out);
        size_t G = 0;
        for (const Plan::BlockCounts& C : P.Blocks)
        {
            uint32_t Base = 0;
            for (uint32_t K = 0; K < C.Nodes; ++K, ++G)
            {
                if (sbr_result R = W.Put(Base)) return R;
                Base += PopCount(OccupiedMask(S.Node(P.Order[G].Old)));
            }
        }
        if (sbr_result R = W.Finish(H.Secs[kSecAttrBase].Hash)) return R;
        SectionWriter RW(Out);
        const uint32_t Words = S.AttrStride / 4;
        for (const Plan::Node& N : P.Order)
        {
            const Block* B = S.Blocks[N.Old.Blk];
            uint32_t Cnt = PopCount(OccupiedMask(B->Entries[N.Old.Slot]));
            if (!Cnt) continue;
            const uint8_t* Rec = B->Records().data() + size_t(FirstRecord(*B, N.Old.Slot)) * S.AttrStride;
            uint32_t Tmp[8 * 2];
            std::memcpy(Tmp, Rec, size_t(Cnt) * S.AttrStride);
            if (sbr_result R = RW.PutWords(Tmp, size_t(Cnt) * Words)) return R;
        }
        if (sbr_result R = RW.Finish(H.Secs[kSecRecords].Hash)) return R;
    }
    else
    {
        H.Secs[kSecAttrBase].Hash = XXH3_64bits(nullptr, 0);
        H.Secs[kSecRecords].Hash = XXH3_64bits(nullptr, 0);
    }
    EncodeHeader(H, Head);
    return Out.WriteAt(0, Head, kHeaderBytes);
}


// A scene already in the canonical layout (a fresh build, a loaded file) is written block by block.
sbr_result WriteDirect(const sbr_svo& S, const SceneHeader& H0, Sink& Out)
{
    SceneHeader H = H0;
    uint8_t Head[kHeaderBytes];
    EncodeHeader(H, Head);
    if (sbr_result R = Out.Write(Head, kHeaderBytes)) return R;
    {
        SectionWriter W(Out);
        for (const Block* B : S.Blocks)
            for (uint32_t V : {B->NextFreeSlot, uint32_t(B->FarPtrs.size()),
                               S.AttrStride ? uint32_t(B->Records().size() / S.AttrStride) : 0u, 0u})
                if (sbr_result R = W.Put(V)) return R;
        if (sbr_result R = W.Finish(H.Secs[kSecBlocks].Hash)) return R;
    }
    for (int Sec : {kSecNodes, kSecFar, kSecAttrBase, kSecRecords})
    {
        SectionWriter W(Out);
        for (const Block* B : S.Blocks)
        {
            sbr_result R = SBR_OK;
            if (Sec == kSecNodes) R = W.PutWords(B->Entries, B->NextFreeSlot);
            else if (Sec == kSecFar) R = W.PutWords(reinterpret_cast<const uint32_t*>(B->FarPtrs.data()), 2 * B->FarPtrs.size());
            else if (Sec == kSecAttrBase) // the per-node offsets: the prefix sums (canonical), from either form
            {
                if (!S.AttrStride) continue;
                for (uint32_t K = 0; K < B->NextFreeSlot && !R; ++K) R = W.Put(FirstRecord(*B, K));
            }
            else R = W.PutWords(reinterpret_cast<const uint32_t*>(B->Records().data()), B->Records().size() / 4);
            if (R) return R;
        }
        if (sbr_result R = W.Finish(H.Secs[Sec].Hash)) return R;
    }
    EncodeHeader(H, Head);
    return Out.WriteAt(0, Head, kHeaderBytes);
}

// Validates the scene, plans its canonical layout and fills the header's counts and sizes.
sbr_result Prepare(const char* Fn, const sbr_svo* Scene, std::unique_ptr<Plan>& P, SceneHeader& H)
{
    if (!Scene) return Fail(SBR_ERROR_NULL_POINTER, "%s: Scene is NULL", Fn);
    if (sbr_result R = RefuseUserChannels(Fn, *Scene, "files")) return R;
    H = SceneHeader{};
    H.MaxDepth = Scene->MaxDepth;
    H.ScaleExponent = Scene->ScaleExponent;
    H.Flags = (Scene->HasColour ? kFlagColour : 0) | (Scene->HasNormal ? kFlagNormal : 0);
    H.Origin[0] = Scene->Origin.X;
    H.Origin[1] = Scene->Origin.Y;
    H.Origin[2] = Scene->Origin.Z;
    H.VoxelSize = Scene->VoxelSize;
    H.AttrStride = Scene->AttrStride;
    H.RootAttr[0] = Scene->RootAttr[0];
    H.RootAttr[1] = Scene->RootAttr[1];
    char Why[256];
    if (CheckCanonical(*Scene, Why, sizeof Why, 0))
    {
        // Already compact: nothing orphaned, nothing to re-pack.
        P.reset();
        H.BlockCount = uint32_t(Scene->Blocks.size());
        H.RootBlock = Scene->Root.Blk;
        H.RootSlot = Scene->Root.Slot;
        for (const Block* B : Scene->Blocks)
        {
            H.Nodes += B->NextFreeSlot;
            H.FarPtrs += B->FarPtrs.size();
            H.Records += Scene->AttrStride ? B->Records().size() / Scene->AttrStride : 0;
        }
        H.Layout();
        return SBR_OK;
    }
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
        H.Records += Scene->AttrStride ? C.Records : 0;
    }
    H.Layout();
    return SBR_OK;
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
        sbr::io::SceneHeader H;
        if (sbr_result R = sbr::io::Prepare(Fn, Scene, P, H)) return R;
        sbr::io::FileSink Out;
        if (sbr_result R = Out.F.Open(Fn, Path)) return R;
        if (sbr_result R = P ? sbr::io::WriteScene(*Scene, *P, H, Out) : sbr::io::WriteDirect(*Scene, H, Out)) return R;
        return Out.F.Commit(!(Options && Options->NoSync));
    });
}

SBR_API sbr_result SBR_SaveSceneToMemory(const sbr_svo* Scene, void* Buffer, size_t Capacity, size_t* OutSize)
{
    const char* Fn = "SBR_SaveSceneToMemory";
    return sbr::Guard(Fn, [&]() -> sbr_result {
        if (!OutSize) return sbr::Fail(SBR_ERROR_NULL_POINTER, "%s: OutSize is NULL", Fn);
        std::unique_ptr<sbr::io::Plan> P;
        sbr::io::SceneHeader H;
        if (sbr_result R = sbr::io::Prepare(Fn, Scene, P, H)) return R;
        if (H.FileBytes > SIZE_MAX) return sbr::Fail(SBR_ERROR_OUT_OF_MEMORY, "%s: the image is too large", Fn);
        *OutSize = size_t(H.FileBytes);
        if (!Buffer) return SBR_OK;
        if (Capacity < H.FileBytes)
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: Capacity %zu is below the %zu bytes needed", Fn, Capacity,
                             size_t(H.FileBytes));
        sbr::io::MemorySink Out(Buffer, Capacity);
        return P ? sbr::io::WriteScene(*Scene, *P, H, Out) : sbr::io::WriteDirect(*Scene, H, Out);
    });
}

} // extern "C"
