// Internal definition of a scene: blocks of 32-bit nodes, far pointer tables and attributes.
// Only the C++ standard library is used here.
#pragma once

#include "sabre/sabre.h"
#include "core/bits.h"
#include "core/block_edit.h"
#include "core/channels.h"
#include "core/memory.h"
#include "core/node.h"
#include "core/svo_layout.h"

#include <cstddef>
#include <cstdint>

namespace sbr {

// One array of attribute records of a block (design 2.2): every stream shares the block's record
// index space, so record r is the same octant in each. Non-uniform: Bytes holds one value of the
// stream's stride per record index. Uniform: Bytes holds the one value every record has.
struct RecordStream
{
    Vec<uint8_t> Bytes;
    bool Uniform = false;
    explicit RecordStream(Memory* M) : Bytes(HookAllocator<uint8_t>(M)) {}
};

// A block's streams. Stream 0 holds the built-in colour and normal interleaved (sbr_svo::AttrStride
// bytes a record; empty without them) and is never uniform, so the old views of it
// (sbr_block_data.AttrRecords, the change list) stay real memory. Streams 1.. hold one user channel
// each, in table order; they exist only in scenes that have user channels.
struct BlockStreams
{
    RecordStream Builtin;
    Vec<RecordStream> User;
    explicit BlockStreams(Memory* M) : Builtin(M), User(HookAllocator<RecordStream>(M)) {}
    RecordStream& operator[](size_t S) { return S ? User[S - 1] : Builtin; }
    const RecordStream& operator[](size_t S) const { return S ? User[S - 1] : Builtin; }
    size_t Count() const { return 1 + User.size(); }
};

// A block of nodes. Blocks refer to each other by index only. A block holds kEntriesPerBlock node
// slots, except a sized one (the last block of a build that asked for it, sbr_svo::SizedBlocks),
// whose storage ends after Capacity slots: its allocation is BlockBytes(Capacity), Entries stays
// the last member so that the slots past Capacity are simply not there. Nothing writes a sized
// block's slots: a scene's blocks get their full storage before its first edit (FullBlocks).
struct Block
{
    uint32_t NextFreeSlot = 0;          // stack pointer of the node slots
    uint32_t Capacity = kEntriesPerBlock; // node slots the storage holds (a multiple of 8)
    bool InArena = false;               // memory owned by one of the scene's arenas
    Vec<FarPtr> FarPtrs;                // grows as needed
    // Where each node's attribute records start (scenes with records): the rank directory. Per
    // group g of 8 slots (8g .. 8g+7), GroupBase[g] is the first record of the group's nodes, whose
    // records follow one another in slot order (invariant 1 of docs/design/attributes.md, 2.4);
    // ceil(NextFreeSlot / 8) entries. sbr_svo::RecordIndex reads it, FirstRecord below is its
    // per-node part. Edits keep every group in one run (edit/group_records.h); a free node slot of
    // such a scene has occupied mask 0, so it holds no records.
    Vec<uint32_t> GroupBase;
    BlockStreams Streams;               // the record streams (if the scene has records)
    Vec<float> Weight;                  // per used slot once edited (attributes only): voxels below
    Vec<FreeRecordRun> FreeRecs;        // the free record runs' side table (edits; block_edit.h)
    BlockEdit Edit;
    uint32_t Entries[kEntriesPerBlock]; // the nodes (the first Capacity of them exist)
    explicit Block(Memory* M) : FarPtrs(HookAllocator<FarPtr>(M)), GroupBase(HookAllocator<uint32_t>(M)), Streams(M),
                                Weight(HookAllocator<float>(M)), FreeRecs(HookAllocator<FreeRecordRun>(M)) {}
    // Stream 0's bytes: the built-in colour and normal records (AttrStride bytes each).
    Vec<uint8_t>& Records() { return Streams.Builtin.Bytes; }
    const Vec<uint8_t>& Records() const { return Streams.Builtin.Bytes; }
};

// The bytes of a block's storage with Capacity node slots (sizeof(Block) for a full one).
inline size_t BlockBytes(uint32_t Capacity) { return sizeof(Block) - sizeof(uint32_t) * size_t(kEntriesPerBlock - Capacity); }
inline size_t BlockBytes(const Block& B) { return BlockBytes(B.Capacity); }

// The channel table of a scene that has user channels (design 2.1, 2.2), with the root's value of
// each channel: the value at the root cell, which a ray stopped above the root's children shows.
// Channel c < Builtins is a built-in (stream 0); channel c >= Builtins is stream c - Builtins + 1,
// whose stride is the channel's value size.
struct SceneChannels
{
    ChannelTable Table;
    uint32_t Builtins = 0;
    ChannelValue Root[kMaxChannels] = {};
};

// A scene's material palette where it differs from the default (design 2.10).
struct ScenePalette
{
    sbr_palette_entry Entries[SBR_PALETTE_SIZE];
};
// The default entry's albedo on each channel: trace/shading.h's SBR_SHADE_BASE, the grey of a
// scene without colours (the renderer checks that they agree).
constexpr float kPaletteAlbedo = 0.6f;

// Records of the nodes at slots [8g, Slot) of block B's group g = Slot / 8: the occupied masks of
// the group's 8 words packed into one 64-bit word (byte t: slot 8g + t), the bytes at and past
// Slot masked off, one population count. Branch-free: a loop over the Slot % 8 words before it
// mispredicts its exit. The words at and past Slot are read but never counted (blocks with a
// directory keep the unused words of their last group 0: ClearGroupTail).
inline uint32_t GroupRank(const Block& B, uint32_t Slot)
{
    const uint32_t* W = B.Entries + (Slot & ~7u);
    uint64_t M = 0;
    for (uint32_t T = 0; T < 8; ++T) M |= uint64_t(OccupiedMask(W[T])) << (8 * T);
    return BitCount64(M & ((uint64_t(1) << (8 * (Slot & 7u))) - 1u));
}
// The first attribute record of the node at Slot of block B (a used slot of a scene with
// attributes).
inline uint32_t FirstRecord(const Block& B, uint32_t Slot) { return B.GroupBase[Slot >> 3] + GroupRank(B, Slot); }
// Zeroes the words of block B's last group past its used slots, which GroupRank reads.
inline void ClearGroupTail(Block& B)
{
    for (uint32_t K = B.NextFreeSlot; K & 7u; ++K) B.Entries[K] = 0;
}
// The records of block B laid out as built (records packed in slot order: the last used slot's
// run ends them).
inline uint32_t BuiltRecordCount(const Block& B)
{
    if (B.NextFreeSlot == 0 || B.GroupBase.empty()) return 0;
    const uint32_t Last = B.NextFreeSlot - 1;
    return FirstRecord(B, Last) + PopCount(OccupiedMask(B.Entries[Last]));
}
// Builds block B's rank directory from its node words: the records of its NextFreeSlot nodes back
// to back in slot order from record 0, the layout of every built or loaded block (may throw).
void BuildDirectory(Block& B);

// Hooks the edit module (src/edit) defines: the core calls them without seeing the edit state.
struct EditState; // src/edit: undo log, change list, options (created by the first edit)
void DestroyEditState(sbr_svo& S) noexcept;
bool ValidateEdits(const sbr_svo& S, char* Problem, size_t ProblemSize);
size_t EditStateBytes(const sbr_svo& S) noexcept;

} // namespace sbr

// The scene (opaque to users).
struct sbr_svo
{
    sbr::Memory Mem;
    uint32_t MaxDepth = 0;
    int32_t ScaleExponent = 0;
    sbr_dvec3 Origin{0, 0, 0};
    double VoxelSize = 1.0;
    bool HasColour = false;
    bool HasNormal = false;
    uint32_t AttrStride = 0;    // bytes per attribute record (0: no attributes)
    uint32_t ColourOffset = 0;  // byte offset of the colour channel in a record
    uint32_t NormalOffset = 0;  // byte offset of the normal channel in a record
    sbr::NodeRef Root{0, 0};
    uint32_t RootAttr[2] = {0, 0}; // colour and normal of the whole scene (LOD at the root)
    // The channel table and the user channels' root values; null when the scene has only the
    // built-ins (whose table BuiltinChannels(HasColour, HasNormal) gives).
    sbr::SceneChannels* Channels = nullptr;
    // The palette: null while every entry is the default (DefaultPalette). PaletteChanged: an
    // entry changed since the last SBR_TakeChanges, which reports and clears it.
    sbr::ScenePalette* Palette = nullptr;
    bool PaletteChanged = false;
    // The voxels [0, Extent) a region made by SBR_CopyRegion holds (the part a replace-paste of it
    // overwrites); 0 on every axis: the whole cube. Edits and compaction keep it; files do not.
    uint32_t Extent[3] = {0, 0, 0};
    sbr::Vec<sbr::Block*> Blocks;
    struct Arena
    {
        void* Ptr;
        size_t Bytes;
    };
    sbr::Vec<Arena> Arenas; // blocks allocated together (a bulk build), freed with the scene
    sbr::EditState* Edit = nullptr; // dynamic edit state (src/edit), null until the first edit
    // A build sizes the scene's last block to the slots it fills (a small scene then holds a few
    // KiB of nodes, not a whole block): set for scenes that are read far more than edited.
    bool SizedBlocks = false;

    explicit sbr_svo(const sbr_allocator& A)
        : Blocks(sbr::HookAllocator<sbr::Block*>(&Mem)), Arenas(sbr::HookAllocator<Arena>(&Mem))
    {
        Mem.Hooks = A;
    }
    ~sbr_svo();
    sbr_svo(const sbr_svo&) = delete;
    sbr_svo& operator=(const sbr_svo&) = delete;

    uint32_t Node(sbr::NodeRef R) const { return Blocks[R.Blk]->Entries[R.Slot]; }
    // Location of the first stored child of the node at R.
    sbr::NodeRef FirstChild(sbr::NodeRef R) const { return FirstChildOf(R, Node(R)); }
    // The same, given the node's word N (read already).
    sbr::NodeRef FirstChildOf(sbr::NodeRef R, uint32_t N) const
    {
        if (!sbr::IsFar(N)) return {R.Blk, sbr::ChildPtr(N)};
        const sbr::FarPtr& F = Blocks[R.Blk]->FarPtrs[sbr::ChildPtr(N)];
        return {F.BlkIndex, F.NodeOffset};
    }
    // Location of the stored child in octant Oct (must be occupied and not a leaf).
    sbr::NodeRef Child(sbr::NodeRef R, uint32_t Oct) const
    {
        sbr::NodeRef C = FirstChild(R);
        C.Slot += sbr::PopCount(sbr::NonLeafMask(Node(R)) & ((1u << Oct) - 1u));
        return C;
    }
    // Index of the attribute record of (node, octant) in its block's record arrays (octant must be
    // occupied, the scene must have attributes). Every reader finds records through this one
    // function, so how the per-node offsets are stored is its business alone.
    uint32_t RecordIndex(sbr::NodeRef R, uint32_t Oct) const
    {
        const sbr::Block* B = Blocks[R.Blk];
        uint32_t Rank = sbr::PopCount(sbr::OccupiedMask(B->Entries[R.Slot]) & ((1u << Oct) - 1u));
        return sbr::FirstRecord(*B, R.Slot) + Rank;
    }
    // Attribute record of (node, octant) (octant must be occupied), or null without attributes.
    const uint8_t* Attr(sbr::NodeRef R, uint32_t Oct) const
    {
        if (!AttrStride) return nullptr;
        return Blocks[R.Blk]->Records().data() + size_t(RecordIndex(R, Oct)) * AttrStride;
    }
    // User channels (streams 1..); 0 for scenes with the built-ins only.
    uint32_t UserChannels() const { return Channels ? Channels->Table.Count - Channels->Builtins : 0; }
    // Whether the blocks hold record offsets: the scene has built-in attributes or user channels.
    bool HasRecords() const { return AttrStride != 0 || Channels != nullptr; }
    // The value of user stream Stream (>= 1, stride Stride) at record Index of block Blk.
    const uint8_t* StreamValue(uint32_t Blk, uint32_t Stream, uint32_t Stride, uint32_t Index) const
    {
        const sbr::RecordStream& St = Blocks[Blk]->Streams[Stream];
        return St.Uniform ? St.Bytes.data() : St.Bytes.data() + size_t(Index) * Stride;
    }
    // Allocates a new empty block and returns its index.
    uint32_t NewBlock();
    // Appends Count new empty blocks in one allocation (fewer page faults for bulk builds); the
    // last one holds LastSlots node slots (rounded up to a multiple of 8; at most a full block).
    void NewBlocks(size_t Count, uint32_t LastSlots = sbr::kEntriesPerBlock);
    // Gives every sized block its full storage (may throw, changing nothing then): edits take
    // node slots up to kEntriesPerBlock in any block.
    void FullBlocks();
};

namespace sbr {
// Colour (RGBA8) and normal of (node, octant); zero for channels the scene lacks.
void ReadAttr(const sbr_svo& S, NodeRef R, uint32_t Oct, uint32_t& Colour, sbrv3& Normal);
// The scene's channel table: its SceneChannels' table, or the built-ins'.
ChannelTable ChannelsOf(const sbr_svo& S);
// Channel C's value (ValueBytes bytes, zeros after them) at record Index of block Blk (the root
// cell's value when Blk is kNoRecordBlock). C must be below the table's count.
constexpr uint32_t kNoRecordBlock = 0xFFFFFFFFu;
void ReadChannelValue(const sbr_svo& S, uint32_t C, uint32_t Blk, uint32_t Index, ChannelValue& Out);
// The public record handle (sbr_ray_hit.Record) of record Index of block Blk; never 0, which means
// "no record".
inline uint64_t PackRecord(uint32_t Blk, uint32_t Index) { return ((uint64_t(Blk) << 32) | Index) + 1; }
// Records a block holds (the record index space every stream shares).
uint32_t BlockRecordCount(const sbr_svo& S, const Block& B);
} // namespace sbr

namespace sbr {
// The SBR_PALETTE_SIZE default entries.
const sbr_palette_entry* DefaultPalette();
// S's SBR_PALETTE_SIZE palette entries (its own or the default ones).
inline const sbr_palette_entry* PaletteOf(const sbr_svo& S) { return S.Palette ? S.Palette->Entries : DefaultPalette(); }
// SBR_OK, or SBR_ERROR_INVALID_ARGUMENT naming Function, Entries[Index] (palette entry First +
// Index) and the field: a non-finite value, albedo, roughness or metalness outside [0, 1], a
// negative emission.
sbr_result CheckPaletteEntry(const char* Function, uint32_t First, uint32_t Index, const sbr_palette_entry& E);
// The range and pointer checks of the palette calls (SBR_SetPalette and SBR_GetPalette, the
// world's): Owner (named OwnerName) and Entries (named Name) non-null, First + Count within it.
sbr_result CheckPaletteRange(const char* Function, const void* Owner, const char* OwnerName, uint32_t First, uint32_t Count,
                             const void* Entries, const char* Name);
// Writes checked entries [First, First + Count) (within the palette) into S's palette; true when
// an entry changed. Sets no change flag (SBR_SetPalette does; a loader need not). May throw
// std::bad_alloc, leaving the palette as it was.
bool WritePalette(sbr_svo& S, uint32_t First, uint32_t Count, const sbr_palette_entry* Entries);
// Whether every entry of S's palette is the default one.
bool PaletteIsDefault(const sbr_svo& S);
// To's palette becomes From's (may throw std::bad_alloc, leaving To's as it was).
void CopyPalette(sbr_svo& To, const sbr_svo& From);
// The "material" channel that the importers declare (mesh and .vox): u8 x 1, MODE, default 0;
// its values index the palette.
sbr_channel_desc MaterialChannelDesc();
} // namespace sbr

namespace sbr {
// Parameters every new scene needs, however it is built.
struct SceneParams
{
    uint32_t MaxDepth;
    int32_t ScaleExponent;
    sbr_dvec3 Origin;
    double VoxelSize; // 0: 2^(ScaleExponent - MaxDepth)
    sbr_allocator Allocator;
    bool HasColour, HasNormal;
    const ChannelDesc* Channels = nullptr; // user channels (checked by CheckSceneParams)
    uint32_t ChannelCount = 0;
    bool SizedBlocks = false; // sbr_svo::SizedBlocks
};
// Public declarations (sbr_channel_desc) as the core's ChannelDesc: at most kMaxChannels + 1 of
// them are kept, so that a longer list still fails AddChannels' count check.
struct PublicChannels
{
    ChannelDesc Descs[kMaxChannels + 1];
    uint32_t Count = 0;
    PublicChannels(const sbr_channel_desc* Channels, uint32_t Count);
    // Sets P's channels to these.
    void Into(SceneParams& P) const
    {
        P.Channels = Count ? Descs : nullptr;
        P.ChannelCount = Count;
    }
};
// SBR_OK, or a failure naming Function and the bad parameter.
sbr_result CheckSceneParams(const char* Function, const SceneParams& P);
// A scene with no blocks yet (throws std::bad_alloc).
sbr_svo* NewScene(const SceneParams& P);
// Gives S (which has no channel table yet) the checked table T: its built-ins are S's, its user
// channels follow; every root value starts at the channel's default (throws std::bad_alloc).
void AttachChannels(sbr_svo& S, const ChannelTable& T);

// Counts a scene under construction (its own object included) against B, which must outlive it
// or the detach; DetachBudget when the build has succeeded (its later edits are not bounded).
void AttachBudget(sbr_svo& S, Budget& B);
void DetachBudget(sbr_svo& S) noexcept;

// Destroys a scene under construction unless released.
struct SceneOwner
{
    sbr_svo* S;
    explicit SceneOwner(sbr_svo* Scene) : S(Scene) {}
    ~SceneOwner() { if (S) SBR_DestroyScene(S); }
    SceneOwner(const SceneOwner&) = delete;
    SceneOwner& operator=(const SceneOwner&) = delete;
    sbr_svo* Release() { sbr_svo* R = S; S = nullptr; return R; }
};
} // namespace sbr

namespace sbr {
// The attribute of an interior octant from its children's sums (W voxels; C and N are sums of
// W * colour and W * normal): count-weighted mean colour, normalised mean normal. Opposite normals
// that cancel (a thin wall seen from both sides) fall back to the axis of largest magnitude, or
// +Y, so the record always holds a unit normal. Used by construction and by edits alike.
// The byte and block counts of sbr_scene_stats (Blocks, FarPtrs, GeometryBytes, AttributeBytes,
// TotalBytes) without walking the tree: what SBR_GetSceneStats reports for them.
void SceneBytes(const sbr_svo& S, sbr_scene_stats& Stats);
void SummariseAttributes(double W, const double C[3], const double N[3], bool HasColour, bool HasNormal,
                         uint32_t& Colour, uint32_t& Normal);
} // namespace sbr
