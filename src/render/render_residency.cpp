// The scene in GPU buffers (the layout is in render_data.h): where each block's nodes, records and
// far pointers go, how the buffers grow, and the uploads.
//
// Buffers grow by doubling with a GPU-side copy (glCopyNamedBufferSubData). Uploads go through a
// staging ring: a persistently mapped buffer in kRingSlots slots; the bytes are written into the
// current slot and copied on the GPU (glCopyNamedBufferSubData, which GL orders after the frames
// already submitted, so no frame in flight sees a half-written block); a full slot gets a fence
// (glFenceSync), and the CPU writes into a slot again only after its fence has signalled
// (glClientWaitSync), so memory the GPU may still be copying from is never overwritten.
//
// A block's records and far pointers get room to grow in place when laid out, so an edit's change
// list (sbr_block_change: the changed node, record and far pointer ranges of each block) becomes
// range-exact copies; a table that outgrew its place moves to the end of its heap and is sent
// whole, and the block's directory entry follows it. Blocks the scene gained are sent whole.
#include "core/error.h"
#include "render/render_data.h"

#include <algorithm>
#include <cstring>
#include <vector>

namespace sbr {
namespace gl {

namespace {

uint64_t NextPow2(uint64_t V)
{
    uint64_t P = 1;
    while (P < V) P <<= 1;
    return P;
}

// Ensures buffer B holds at least Need bytes (capacity NextPow2, at most Max): a new buffer, the

// Ends the slot being filled: a fence after the copies out of it, and on to the next slot.
void CloseSlot(sbr_render_data& Rd)
{
    if (!Rd.SlotUsed) return;
    Rd.Fences[Rd.Slot] = Rd.G->glFenceSync(GL_SYNC_GPU_COMMANDS_COMPLETE, 0);
    Rd.G->glFlush();
    Rd.Slot = (Rd.Slot + 1) % kRingSlots;
    Rd.SlotUsed = 0;
}

// Waits until the GPU has finished copying out of the current slot (its fence from the last round).
// Waits counts the waits that found the fence unsignalled.
sbr_result WaitSlot(sbr_render_data& Rd, const char* Function, uint32_t& Waits)
{
    GLsync& F = Rd.Fences[Rd.Slot];
    if (!F) return SBR_OK;
    GLenum R = Rd.G->glClientWaitSync(F, 0, 0);
    if (R == GL_TIMEOUT_EXPIRED)
    {
        ++Waits;
        R = Rd.G->glClientWaitSync(F, GL_SYNC_FLUSH_COMMANDS_BIT, 10'000'000'000ull);
    }
    Rd.G->glDeleteSync(F);
    F = nullptr;
    if (R != GL_ALREADY_SIGNALED && R != GL_CONDITION_SATISFIED)
        return sbr::Fail(SBR_ERROR_INTERNAL, "%s: the GPU did not release the staging buffer (glClientWaitSync: %s)",
                         Function, R == GL_TIMEOUT_EXPIRED ? "10 s timeout" : "wait failed");
    return SBR_OK;
}

struct Uploader
{
    sbr_render_data& Rd;
    const char* Function;
    uint64_t Bytes = 0;
    uint32_t Grown = 0;
    uint32_t Waits = 0;
    uint32_t Moved = 0;
    sbr_result Error = SBR_OK;

    // Copies Size bytes to B at Offset through the staging ring.
    void Put(const GpuBuffer& B, uint64_t Offset, const void* Data, uint64_t Size)
    {
        const uint8_t* Src = static_cast<const uint8_t*>(Data);
        while (Size && !Error)
        {
            if (Rd.SlotUsed == 0 && (Error = WaitSlot(Rd, Function, Waits))) return;
            const uint64_t N = std::min(Size, Rd.SlotBytes - Rd.SlotUsed);
            const uint64_t At = uint64_t(Rd.Slot) * Rd.SlotBytes + Rd.SlotUsed;
            std::memcpy(Rd.RingMap + At, Src, N);
            Rd.G->glCopyNamedBufferSubData(Rd.Ring, B.Id, GLintptr(At), GLintptr(Offset), GLsizeiptr(N));
            Rd.SlotUsed += N;
            if (Rd.SlotUsed == Rd.SlotBytes) CloseSlot(Rd);
            Src += N;
            Offset += N;
            Size -= N;
            Bytes += N;
        }
    }
};

// Directory words [G0, G1) of block Blk (its rank directory, core/scene.h) to B at Offset.
void PutDirectoryWords(Uploader& Up, const GpuBuffer& B, uint64_t Offset, const sbr::Block& Blk, uint32_t G0, uint32_t G1)
{
    if (G1 > G0) Up.Put(B, Offset + uint64_t(G0) * 4, Blk.GroupBase.data() + G0, uint64_t(G1 - G0) * 4);
}
// Rank directory words block Blk holds (one per group of 8 used slots; none without records).
uint32_t GroupCount(const sbr::Block& Blk)
{
    return std::min<uint32_t>(uint32_t(Blk.GroupBase.size()), sbr::kEntriesPerBlock / 8);
}

uint64_t RecChunkWords(const sbr_render_data& Rd) { return uint64_t(1) << Log2Floor(std::max<uint64_t>(Rd.Limit / 4, 1)); }

// Copies Words words from Src to the channel heap at word W, split where they straddle a
// heap buffer boundary.
void PutHeapWords(sbr_render_data& Rd, uint64_t W, const uint8_t* Src, uint64_t Words, Uploader& Up)
{
    const uint64_t ChunkWords = RecChunkWords(Rd);
    while (Words)
    {
        const uint64_t C = W / ChunkWords, Off = W - C * ChunkWords;
        const uint64_t N = std::min(Words, ChunkWords - Off);
        Up.Put(Rd.RecChunks[C], Off * 4, Src, N * 4);
        Src += N * 4;
        W += N;
        Words -= N;
    }
}

// The bytes of stream St of block Blk as the GPU holds them: every record's value, or the one
// value of a uniform stream.
const sbr::Vec<uint8_t>& StreamBytes(const sbr::Block& Blk, uint32_t St) { return Blk.Streams[St].Bytes; }
uint32_t StreamWords(const sbr::Block& Blk, uint32_t St) { return uint32_t((StreamBytes(Blk, St).size() + 3) / 4); }

// Copies words [W0, W0 + Words) of stream St of block Blk to its place; a last word the stream
// fills only in part is sent zero-padded.
void PutStream(sbr_render_data& Rd, const BlockPlace& Pl, const sbr::Block& Blk, uint32_t St, uint64_t W0, uint64_t Words,
               Uploader& Up)
{
    const sbr::Vec<uint8_t>& Bytes = StreamBytes(Blk, St);
    const uint64_t End = std::min<uint64_t>(W0 + Words, StreamWords(Blk, St)), Full = std::min<uint64_t>(End, Bytes.size() / 4);
    const uint64_t Base = Pl.Streams[St].BaseWord;
    if (Full > W0) PutHeapWords(Rd, Base + W0, Bytes.data() + W0 * 4, Full - W0, Up);
    if (End > Full && End > W0)
    {
        uint8_t Tail[4] = {0, 0, 0, 0};
        std::memcpy(Tail, Bytes.data() + Full * 4, Bytes.size() - Full * 4);
        PutHeapWords(Rd, Base + Full, Tail, 1, Up);
    }
}

// Room for growth given to a block's streams and far pointers when they are laid out afresh, so
// that edits can add to them in place (and uploads stay range-exact) for a while: 1/8 more.
uint32_t WithSlack(uint64_t N) { return uint32_t(N + N / 8 + (N ? 4 : 0)); }

// Places stream St of block Blk in the channel heap (afresh, or at the end of the heap when it
// outgrew its place) and makes the heap hold it (PutBlock or PutStream sends it).
sbr_result PlaceStream(sbr_render_data& Rd, const sbr::Block& Blk, uint32_t St, BlockPlace& Pl, bool Fresh, Uploader& Up)
{
    const uint64_t Words = StreamWords(Blk, St);
    StreamPlace& P = Pl.Streams[St];
    P.Uniform = St < Blk.Streams.Count() && Blk.Streams[St].Uniform;
    if (Fresh || Words > P.CapWords)
    {
        P.BaseWord = uint32_t(Rd.RecUsed);
        P.CapWords = Fresh ? WithSlack(Words) : uint32_t(Words * 2);
        Rd.RecUsed += P.CapWords;
    }
    const uint64_t ChunkWords = RecChunkWords(Rd);
    const uint64_t EndWord = Rd.RecUsed;
    if (EndWord > ChunkWords * kMaxChunks)
        return sbr::Fail(SBR_ERROR_UNSUPPORTED,
                         "%s: the scene is too large for the GPU: %llu bytes of attributes need more than %u "
                         "buffers of %llu bytes (GL_MAX_SHADER_STORAGE_BLOCK_SIZE or MaxBufferBytes)",
                         Up.Function, (unsigned long long)(EndWord * 4), kMaxChunks, (unsigned long long)(ChunkWords * 4));
    // Make room up to EndWord: full chunks before the last, the last by doubling.
    const uint32_t Chunks = uint32_t((EndWord + ChunkWords - 1) / ChunkWords);
    if (Rd.RecChunks.size() < Chunks) Rd.RecChunks.resize(Chunks);
    for (uint32_t C = 0; C < Chunks; ++C)
    {
        const uint64_t Need = C + 1 < Chunks ? ChunkWords : EndWord - uint64_t(C) * ChunkWords;
        if (sbr_result E = Reserve(Rd, Up.Function, Rd.RecChunks[C], Need * 4, ChunkWords * 4, Rd.RecChunks[C].Bytes, Up.Grown))
            return E;
    }
    return SBR_OK;
}

// Places block B's far pointer table in meta (afresh, or at the end when it outgrew its place)
// and makes meta hold it (PutBlock or PutFarTable sends it).
sbr_result PlaceFarTable(sbr_render_data& Rd, const sbr::Block& Blk, BlockPlace& Pl, bool Fresh, Uploader& Up)
{
    const uint32_t Far = uint32_t(Blk.FarPtrs.size());
    if (Fresh || Far > Pl.FarCap)
    {
        Rd.MetaUsed += Rd.MetaUsed & 1u; // an even first word: svo_gpu.glsl reads a pointer as one uvec2
        Pl.FarBase = uint32_t(Rd.MetaUsed);
        Pl.FarCap = Fresh ? WithSlack(Far) : std::max<uint32_t>(Far * 2, 8);
        Rd.MetaUsed += uint64_t(Pl.FarCap) * 2;
    }
    if (Rd.MetaUsed * 4 > Rd.Limit)
        return sbr::Fail(SBR_ERROR_UNSUPPORTED,
                         "%s: the scene is too large for the GPU: its block directory and far pointer tables (%llu bytes) "
                         "exceed the storage buffer limit of %llu bytes",
                         Up.Function, (unsigned long long)(Rd.MetaUsed * 4), (unsigned long long)Rd.Limit);
    if (sbr_result E = Reserve(Rd, Up.Function, Rd.Meta, Rd.MetaUsed * 4, Rd.Limit, Rd.Meta.Bytes, Up.Grown)) return E;
    return SBR_OK;
}

void PutFarTable(sbr_render_data& Rd, const sbr::Block& Blk, const BlockPlace& Pl, Uploader& Up)
{
    Up.Put(Rd.Meta, uint64_t(Pl.FarBase) * 4, Blk.FarPtrs.data(), uint64_t(Blk.FarPtrs.size()) * 8);
}

// Block Blk's directory entry at Dest.DirWord (DirWords words): where its far table is, then per
// stream where its values are ({first word, stride in bytes}, stride 0 for a uniform stream's one
// value), then with Dest.Runs its node run {first word, room}.
void PutDirectory(sbr_render_data& Rd, const sbr::Block& Blk, const BlockDest& Dest, const BlockPlace& Pl, Uploader& Up)
{
    uint32_t Dir[3 + 2 * (1 + sbr::kMaxChannels)];
    uint32_t N = 0;
    Dir[N++] = Pl.FarBase;
    for (uint32_t St = 0; St < Rd.Streams; ++St)
    {
        Dir[N++] = St < Pl.Streams.size() ? Pl.Streams[St].BaseWord : 0;
        Dir[N++] = St < Blk.Streams.Count() && Blk.Streams[St].Uniform ? 0 : Rd.StreamStride[St];
    }
    if (Dest.Runs)
    {
        Dir[N++] = Dest.NodeWord;
        Dir[N++] = Dest.NodeCap;
    }
    Up.Put(Rd.Meta, Dest.DirWord * 4, Dir, uint64_t(N) * 4);
}

// Where block B of a scene goes in the block heap (fixed places: B x BlockWords words).
BlockDest SceneDest(const sbr_render_data& Rd, uint32_t B)
{
    const uint32_t BW = BlockWords(Rd);
    const uint32_t PerChunk = uint32_t(Rd.Limit / (uint64_t(BW) * 4));
    BlockDest D;
    D.Chunk = &Rd.BlockChunks[B / PerChunk];
    D.NodeByte = uint64_t(B % PerChunk) * BW * 4;
    D.DirectoryByte = D.NodeByte + uint64_t(sbr::kEntriesPerBlock) * 4;
    D.DirWord = uint64_t(B) * DirWords(Rd);
    return D;
}

// The GPU form of block Blk at Dest (see PutBlock in render_data.h).
void PutBlockForm(sbr_render_data& Rd, const sbr::Block& Blk, const BlockDest& Dest, const BlockPlace& Pl, Uploader& Up)
{
    const uint32_t Used = std::min<uint32_t>(Blk.NextFreeSlot, sbr::kEntriesPerBlock);
    Up.Put(*Dest.Chunk, Dest.NodeByte, Blk.Entries, uint64_t(Used) * 4);
    if (Rd.HasRecords)
    {
        PutDirectoryWords(Up, *Dest.Chunk, Dest.DirectoryByte, Blk, 0, GroupCount(Blk));
        for (uint32_t St = 0; St < Rd.Streams; ++St) PutStream(Rd, Pl, Blk, St, 0, StreamWords(Blk, St), Up);
    }
    PutFarTable(Rd, Blk, Pl, Up);
    PutDirectory(Rd, Blk, Dest, Pl, Up);
}

// Uploads block B of S (nodes, rank directory, streams, far table), moving its streams or far table to
// the end of their heap when they outgrew their place.
sbr_result UploadBlock(sbr_render_data& Rd, const sbr_svo& S, uint32_t B, bool Fresh, Uploader& Up)
{
    const char* Function = Up.Function;
    const sbr::Block& Blk = *S.Blocks[B];
    const uint32_t BW = BlockWords(Rd);
    const uint32_t PerChunk = uint32_t(Rd.Limit / (uint64_t(BW) * 4));
    const uint32_t Chunk = B / PerChunk, InChunk = B - Chunk * PerChunk;
    if (Chunk >= kMaxChunks)
        return sbr::Fail(SBR_ERROR_UNSUPPORTED,
                         "%s: the scene is too large for the GPU: %u blocks of %u bytes need more than %u buffers of "
                         "%llu bytes (GL_MAX_SHADER_STORAGE_BLOCK_SIZE or MaxBufferBytes)",
                         Function, uint32_t(S.Blocks.size()), BW * 4, kMaxChunks, (unsigned long long)Rd.Limit);
    if (Rd.BlockChunks.size() <= Chunk) Rd.BlockChunks.resize(Chunk + 1);
    GpuBuffer& CB = Rd.BlockChunks[Chunk];
    // A chunk that is not the last holds exactly PerChunk blocks; the last grows by doubling.
    const uint64_t NeedBlocks = InChunk + 1;
    if (sbr_result E = Reserve(Rd, Function, CB, NeedBlocks * BW * 4, uint64_t(PerChunk) * BW * 4, CB.Bytes, Up.Grown))
        return E;
    if (Rd.Places.size() <= B) Rd.Places.resize(B + 1);
    BlockPlace& Pl = Rd.Places[B];
    Pl.Streams.resize(Rd.Streams);
    if (Rd.HasRecords)
        for (uint32_t St = 0; St < Rd.Streams; ++St)
            if (sbr_result E = PlaceStream(Rd, Blk, St, Pl, Fresh, Up)) return E;
    if (sbr_result E = PlaceFarTable(Rd, Blk, Pl, Fresh, Up)) return E;
    PutBlockForm(Rd, Blk, SceneDest(Rd, B), Pl, Up);
    return SBR_OK;
}

// What of a block an update has sent so far (a block may be listed once per changed range).
struct SentState
{
    enum : uint8_t { kRanges = 1, kRecords = 2, kFarTable = 4, kWhole = 8, kUser = 16 };
    uint8_t Flags = 0;
    uint64_t WholeStreams = 0; // record-index ranges: the streams sent whole (bit St)
};

// Streams of block Blk whose GPU copy cannot take a record range: they outgrew their place, or
// became a value per record from one value (or back); a range list sends them whole.
uint64_t StreamsToSendWhole(const sbr_render_data& Rd, const sbr::Block& Blk, const BlockPlace& Pl)
{
    uint64_t M = 0;
    for (uint32_t St = 0; St < Rd.Streams; ++St)
    {
        const bool Uniform = St < Blk.Streams.Count() && Blk.Streams[St].Uniform;
        if (StreamWords(Blk, St) > Pl.Streams[St].CapWords || Uniform != Pl.Streams[St].Uniform) M |= uint64_t(1) << St;
    }
    return M;
}

// Uploads one changed range entry of an already uploaded block (nodes and their directory words, records,
// far pointers). Where the block's records or far pointers outgrew their place, that table alone
// moves and is sent whole (once: Sent remembers), and the directory entry follows it.
sbr_result UploadRanges(sbr_render_data& Rd, const sbr_svo& S, const ChangeRange& C, Uploader& Up, SentState& Sent)
{
    const uint32_t B = C.Block;
    const sbr::Block& Blk = *S.Blocks[B];
    BlockPlace& Pl = Rd.Places[B];
    const bool First = Sent.Flags == 0;
    bool Directory = false, Moved = false; // the directory entry to rewrite; a table moved
    if (C.Bytes)
    {
        const bool MoveRecs = Rd.HasRecords && !(Sent.Flags & SentState::kRecords) && StreamWords(Blk, 0) > Pl.Streams[0].CapWords;
        if (MoveRecs)
        {
            Moved = true;
            if (sbr_result E = PlaceStream(Rd, Blk, 0, Pl, false, Up)) return E;
            PutStream(Rd, Pl, Blk, 0, 0, StreamWords(Blk, 0), Up);
            Sent.Flags |= SentState::kRecords;
            Directory = true;
        }
        // The user streams are sent whole, once per update (in place while they fit): the change
        // list's record ranges are stream 0's bytes.
        if (Rd.Streams > 1 && !(Sent.Flags & SentState::kUser))
        {
            for (uint32_t St = 1; St < Rd.Streams; ++St)
            {
                if (sbr_result E = PlaceStream(Rd, Blk, St, Pl, false, Up)) return E;
                PutStream(Rd, Pl, Blk, St, 0, StreamWords(Blk, St), Up);
            }
            Sent.Flags |= SentState::kUser;
            Directory = true;
        }
    }
    else if (Rd.HasRecords && First)
    {
        // Record ranges: the streams whose place or form changed go whole, once.
        Sent.WholeStreams = StreamsToSendWhole(Rd, Blk, Pl);
        Moved = Sent.WholeStreams != 0;
        for (uint32_t St = 0; St < Rd.Streams; ++St)
            if (Sent.WholeStreams >> St & 1u)
            {
                if (sbr_result E = PlaceStream(Rd, Blk, St, Pl, false, Up)) return E;
                PutStream(Rd, Pl, Blk, St, 0, StreamWords(Blk, St), Up);
                Directory = true;
            }
    }
    const bool MoveFar = !(Sent.Flags & SentState::kFarTable) && Blk.FarPtrs.size() > Pl.FarCap;
    if (MoveFar)
    {
        Moved = true;
        if (sbr_result E = PlaceFarTable(Rd, Blk, Pl, false, Up)) return E;
        PutFarTable(Rd, Blk, Pl, Up);
        Sent.Flags |= SentState::kFarTable;
        Directory = true;
    }
    if (Directory) PutDirectory(Rd, Blk, SceneDest(Rd, B), Pl, Up);
    if (Moved) ++Up.Moved;
    Sent.Flags |= SentState::kRanges;
    const uint32_t BW = BlockWords(Rd);
    const uint32_t PerChunk = uint32_t(Rd.Limit / (uint64_t(BW) * 4));
    GpuBuffer& CB = Rd.BlockChunks[B / PerChunk];
    const uint64_t Base = uint64_t(B % PerChunk) * BW * 4;
    const uint32_t Used = std::min<uint32_t>(Blk.NextFreeSlot, sbr::kEntriesPerBlock);
    const uint32_t N0 = std::min(C.NodeBegin, Used), N1 = std::min(std::max(C.NodeEnd, N0), Used);
    Up.Put(CB, Base + uint64_t(N0) * 4, Blk.Entries + N0, uint64_t(N1 - N0) * 4);
    if (Rd.HasRecords)
    {
        // The directory words of the groups the node range touches: a group's run moves only
        // when a node of the group changes, and the edit marks its used slots changed then.
        const uint32_t Groups = GroupCount(Blk);
        const uint32_t G0 = std::min(N0 / 8, Groups), G1 = std::min((N1 + 7) / 8, Groups);
        PutDirectoryWords(Up, CB, Base + uint64_t(sbr::kEntriesPerBlock) * 4, Blk, G0, G1);
        if (C.Bytes)
        {
            // Record bytes of stream 0, widened to whole words.
            const uint64_t Bytes = Blk.Records().size();
            const uint64_t R0 = std::min<uint64_t>(C.RecordBegin, Bytes) / 4;
            const uint64_t R1 = (std::min<uint64_t>(std::max(C.RecordEnd, C.RecordBegin), Bytes) + 3) / 4;
            if (!(Sent.Flags & SentState::kRecords)) PutStream(Rd, Pl, Blk, 0, R0, R1 - R0, Up);
        }
        else if (C.RecordEnd > C.RecordBegin)
        {
            // Records [RecordBegin, RecordEnd) of each stream of the listed channels, widened to
            // whole words (PutStream clips to the stream's words).
            uint64_t Streams = 0;
            for (uint32_t Ch = 0; Ch < Rd.Layout.Slots.size() && Ch < 32; ++Ch)
                if (C.ChannelMask >> Ch & 1u) Streams |= uint64_t(1) << Rd.Layout.Slots[Ch].Stream;
            Streams &= ~Sent.WholeStreams;
            for (uint32_t St = 0; St < Rd.Streams; ++St)
            {
                if (!(Streams >> St & 1u) || (St < Blk.Streams.Count() && Blk.Streams[St].Uniform)) continue;
                const uint64_t Stride = Rd.StreamStride[St];
                const uint64_t W0 = uint64_t(C.RecordBegin) * Stride / 4, W1 = (uint64_t(C.RecordEnd) * Stride + 3) / 4;
                PutStream(Rd, Pl, Blk, St, W0, W1 - W0, Up);
            }
        }
    }
    const uint32_t Far = uint32_t(Blk.FarPtrs.size());
    const uint32_t F0 = std::min(C.FarBegin, Far), F1 = std::min(std::max(C.FarEnd, F0), Far);
    if (!(Sent.Flags & SentState::kFarTable))
        Up.Put(Rd.Meta, (uint64_t(Pl.FarBase) + uint64_t(F0) * 2) * 4, Blk.FarPtrs.data() + F0, uint64_t(F1 - F0) * 8);
    return SBR_OK;
}

} // namespace

uint32_t Log2Floor(uint64_t V)
{
    uint32_t L = 0;
    while ((V >> (L + 1)) != 0) ++L;
    return L;
}


uint32_t BlockWords(const sbr_render_data& Rd)
{
    return sbr::kEntriesPerBlock + (Rd.HasRecords ? sbr::kEntriesPerBlock / 8 : 0u);
}

uint32_t DirWords(const sbr_render_data& Rd, bool Runs) { return 1 + 2 * Rd.Streams + (Runs ? 2 : 0); }

void CopySceneParams(sbr_render_data& Rd, const sbr_svo& S)
{
    Rd.MaxDepth = S.MaxDepth;
    Rd.VoxelSize = S.VoxelSize;
    Rd.Origin = S.Origin;
    Rd.Root = S.Root;
    Rd.RootAttr[0] = S.HasColour ? S.RootAttr[0] : 0;
    Rd.RootAttr[1] = S.HasNormal ? S.RootAttr[1] : 0;
    Rd.HasColour = S.HasColour;
    Rd.HasNormal = S.HasNormal;
    Rd.AttrStride = S.AttrStride;
    Rd.HasRecords = S.HasRecords();
    Rd.Layout = ChannelLayoutOf(S);
    Rd.Streams = 1 + S.UserChannels();
    Rd.StreamStride.assign(Rd.Streams, 0);
    Rd.StreamStride[0] = S.AttrStride;
    for (const ChannelSlot& C : Rd.Layout.Slots)
        if (C.Stream) Rd.StreamStride[C.Stream] = C.Bytes;
    for (uint32_t C = 0; C < Rd.Layout.Slots.size(); ++C)
    {
        sbr::ChannelValue V;
        sbr::ReadChannelValue(S, C, sbr::kNoRecordBlock, 0, V);
        std::memcpy(Rd.RootValues[C], V.Bytes, 16);
    }
}

ChannelLayout ChannelLayoutOf(const sbr_svo& S)
{
    return ChannelLayoutOf(sbr::ChannelsOf(S), S.HasColour, S.HasNormal);
}

ChannelLayout ChannelLayoutOf(const sbr::ChannelTable& T, bool HasColour, bool HasNormal)
{
    ChannelLayout L;
    const uint32_t Builtins = uint32_t(HasColour) + uint32_t(HasNormal);
    for (uint32_t C = 0; C < T.Count; ++C)
    {
        const sbr::Channel& Ch = T.Entries[C];
        ChannelSlot Sl;
        Sl.Name = Ch.Name;
        Sl.Type = uint32_t(Ch.Type);
        Sl.Components = Ch.Components;
        Sl.Bytes = sbr::ValueBytes(Ch);
        if (C < Builtins)
        {
            // Stream 0 interleaves colour at byte 0 and normal after it (sbr_svo's offsets).
            const bool Colour = HasColour && C == 0;
            Sl.Stream = 0;
            Sl.Offset = Colour || !HasColour ? 0u : 4u;
        }
        else
        {
            Sl.Stream = C - Builtins + 1;
            Sl.Offset = 0;
        }
        L.Slots.push_back(Sl);
    }
    return L;
}

sbr_result Reserve(sbr_render_data& Rd, const char* Function, GpuBuffer& B, uint64_t Need, uint64_t Max, uint64_t Keep,
                   uint32_t& Grown)
{
    if (B.Id && B.Bytes >= Need) return SBR_OK;
    const Api& G = *Rd.G;
    uint64_t Cap = std::min(Max, std::max<uint64_t>(NextPow2(std::max<uint64_t>(Need, 256)), B.Bytes * 2));
    if (Cap < Need) Cap = Need;
    GLuint Id = 0;
    G.glCreateBuffers(1, &Id);
    G.glNamedBufferStorage(Id, GLsizeiptr(Cap), nullptr, GL_DYNAMIC_STORAGE_BIT);
    if (sbr_result E = CheckGl(Rd, Function, "allocating a storage buffer"))
    {
        G.glDeleteBuffers(1, &Id);
        return E;
    }
    if (B.Id)
    {
        if (Keep) G.glCopyNamedBufferSubData(B.Id, Id, 0, 0, GLsizeiptr(std::min(Keep, B.Bytes)));
        G.glDeleteBuffers(1, &B.Id);
        ++Grown;
    }
    B.Id = Id;
    B.Bytes = Cap;
    return CheckGl(Rd, Function, "growing a storage buffer");
}

sbr_result UploadPalette(sbr_render_data& Rd, const char* Function, const sbr_palette_entry* P, uint64_t& Bytes)
{
    if (Rd.PaletteCopy.size() == SBR_PALETTE_SIZE &&
        std::memcmp(Rd.PaletteCopy.data(), P, sizeof(sbr_palette_entry) * SBR_PALETTE_SIZE) == 0)
        return SBR_OK;
    std::vector<float> Data(size_t(SBR_PALETTE_SIZE) * 12, 0.0f);
    for (uint32_t I = 0; I < SBR_PALETTE_SIZE; ++I)
    {
        float* D = &Data[size_t(I) * 12];
        const sbr_palette_entry& E = P[I];
        D[0] = E.Albedo.X; D[1] = E.Albedo.Y; D[2] = E.Albedo.Z; D[3] = E.Roughness;
        D[4] = E.Emission.X; D[5] = E.Emission.Y; D[6] = E.Emission.Z; D[7] = E.Metalness;
        std::memcpy(&D[8], &E.User, 4);
    }
    uint32_t Grown = 0;
    if (sbr_result E = Reserve(Rd, Function, Rd.Palette, Data.size() * 4, Data.size() * 4, 0, Grown)) return E;
    Rd.G->glNamedBufferSubData(Rd.Palette.Id, 0, GLsizeiptr(Data.size() * 4), Data.data());
    Rd.PaletteCopy.assign(P, P + SBR_PALETTE_SIZE);
    Bytes += Data.size() * 4;
    return SBR_OK;
}

sbr_result Upload(sbr_render_data& Rd, const char* Function, const sbr_svo& S, const uint32_t* Blocks,
                  const ChangeRange* Changes, size_t Count, sbr_gpu_update_stats& St)
{
    const auto T0 = Clock::now();
    Uploader Up{Rd, Function};
    const uint32_t NB = uint32_t(S.Blocks.size());
    const bool All = Blocks == nullptr && Changes == nullptr;
    auto BlockOf = [&](size_t I) { return Changes ? Changes[I].Block : Blocks[I]; };
    if (All || NB > Rd.MetaDirCap)
    {
        // A fresh layout: the directory first (room for growth), then everything packed.
        Rd.MetaDirCap = std::max<uint32_t>(64, uint32_t(NextPow2(NB) * (All ? 1 : 2)));
        Rd.MetaUsed = uint64_t(Rd.MetaDirCap) * DirWords(Rd);
        Rd.RecUsed = 0;
        Rd.Places.assign(NB, BlockPlace{});
        for (uint32_t B = 0; B < NB; ++B)
        {
            if (sbr_result E = UploadBlock(Rd, S, B, true, Up)) return E;
            ++St.BlocksUploaded;
        }
    }
    else
    {
        for (size_t I = 0; I < Count; ++I)
            if (BlockOf(I) >= NB)
                return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "%s: %s[%zu] = %u, but the scene has %u blocks", Function,
                                 Changes ? "Changes" : "Blocks", I, BlockOf(I), NB);
        // Blocks the scene gained since the last upload, listed or not, then the listed old ones.
        for (uint32_t B = Rd.BlockCount; B < NB; ++B)
        {
            if (sbr_result E = UploadBlock(Rd, S, B, true, Up)) return E;
            ++St.BlocksUploaded;
        }
        // A block may be listed several times (SBR_TakeChanges lists it once per changed range):
        // each range is sent; a block sent whole is not sent again.
        std::vector<SentState> Sent(Rd.BlockCount);
        for (size_t I = 0; I < Count; ++I)
        {
            const uint32_t B = BlockOf(I);
            if (B >= Rd.BlockCount || (Sent[B].Flags & SentState::kWhole)) continue;
            if (!Sent[B].Flags) ++St.BlocksUploaded;
            if (Changes)
            {
                if (sbr_result E = UploadRanges(Rd, S, Changes[I], Up, Sent[B])) return E;
            }
            else
            {
                if (sbr_result E = UploadBlock(Rd, S, B, false, Up)) return E;
                Sent[B].Flags = SentState::kWhole;
            }
        }
    }
    Rd.BlockCount = All ? NB : std::max(Rd.BlockCount, NB);
    CopySceneParams(Rd, S);
    Rd.RawRecordBytes = 0;
    Rd.BaseBytes = 0;
    for (const sbr::Block* B : S.Blocks)
    {
        for (size_t St = 0; St < B->Streams.Count(); ++St) Rd.RawRecordBytes += B->Streams[St].Bytes.size();
        Rd.BaseBytes += uint64_t(GroupCount(*B)) * 4;
    }
    CloseSlot(Rd);
    if (Up.Error) return Up.Error;
    if (sbr_result E = UploadPalette(Rd, Function, sbr::PaletteOf(S), Up.Bytes)) return E;
    St.BytesUploaded += Up.Bytes;
    St.BuffersGrown += Up.Grown;
    St.FenceWaits += Up.Waits;
    St.BlocksMoved += Up.Moved;
    St.WallMs += MsSince(T0);
    return CheckGl(Rd, Function, "uploading the scene");
}

sbr_result PutBlock(sbr_render_data& Rd, const char* Function, const sbr::Block& Blk, const BlockDest& Dest,
                    const BlockPlace& Pl, uint64_t& Bytes, uint32_t& FenceWaits)
{
    Uploader Up{Rd, Function};
    PutBlockForm(Rd, Blk, Dest, Pl, Up);
    Bytes += Up.Bytes;
    FenceWaits += Up.Waits;
    return Up.Error;
}

void FlushStaging(sbr_render_data& Rd) { CloseSlot(Rd); }

sbr_result CreateStagingRing(sbr_render_data& Rd, const char* Function, uint64_t StagingBytes)
{
    const Api& G = *Rd.G;
    // Persistently mapped, coherent, written by the CPU only.
    Rd.SlotBytes = std::max<uint64_t>(4096, (StagingBytes ? StagingBytes : (uint64_t(16) << 20)) / kRingSlots);
    G.glCreateBuffers(1, &Rd.Ring);
    const GLbitfield Flags = GL_MAP_WRITE_BIT | GL_MAP_PERSISTENT_BIT | GL_MAP_COHERENT_BIT;
    G.glNamedBufferStorage(Rd.Ring, GLsizeiptr(Rd.SlotBytes * kRingSlots), nullptr, Flags);
    Rd.RingMap = static_cast<uint8_t*>(G.glMapNamedBufferRange(Rd.Ring, 0, GLsizeiptr(Rd.SlotBytes * kRingSlots), Flags));
    if (!Rd.RingMap)
    {
        if (sbr_result E = CheckGl(Rd, Function, "mapping the staging buffer")) return E;
        return sbr::Fail(SBR_ERROR_OUT_OF_MEMORY, "%s: the staging buffer (%llu bytes) cannot be mapped", Function,
                         (unsigned long long)(Rd.SlotBytes * kRingSlots));
    }
    return SBR_OK;
}

sbr_result WaitForUploads(sbr_render_data& Rd, const char* Function)
{
    // The slot closed last holds the last copies (GL runs the copies in order).
    Rd.Slot = (Rd.Slot + kRingSlots - 1) % kRingSlots;
    uint32_t Waits = 0;
    sbr_result E = WaitSlot(Rd, Function, Waits);
    Rd.Slot = (Rd.Slot + 1) % kRingSlots;
    if (E) return E;
    Rd.G->glFinish(); // and any buffer growth copies
    return SBR_OK;
}

} // namespace gl
} // namespace sbr
