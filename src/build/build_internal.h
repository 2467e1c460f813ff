// Shared machinery of the two construction paths (samplers: build.cpp; voxel lists:
// build_voxels.cpp): post-order streams of sibling arrays, their attribute runs, and the packer
// that lays them out in blocks with near or far child pointers.
#pragma once

#include "core/bits.h"
#include "core/parallel.h"
#include "core/progress.h"
#include "core/scene.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace sbr {
namespace build {

struct HeightField;

// Out[i] = SBR_PackNormal(In[i]) for i < Count, two at a time (normal_batch.cpp).
void PackNormals(const sbrv3* In, size_t Count, uint32_t* Out);

// The attribute sums of a subtree, from which an interior node's attributes are averaged.
struct Aggregate
{
    double W;    // voxels represented
    double C[3]; // sum of W * colour
    double N[3]; // sum of W * normal
    static Aggregate Zero() { return Aggregate{0, {0, 0, 0}, {0, 0, 0}}; }
};

// An append-only array in fixed-size chunks: no copying on growth, and chunks of 2 MiB of
// nodes suit huge pages.
template <typename T, size_t Shift>
struct Chunked
{
    static constexpr size_t kChunk = size_t(1) << Shift;
    Memory* Mem;
    Vec<T*> Chunks;
    size_t Size = 0;
    explicit Chunked(Memory* M) : Mem(M), Chunks(HookAllocator<T*>(M)) {}
    ~Chunked()
    {
        for (T* C : Chunks) Mem->Release(C, kChunk * sizeof(T));
    }
    Chunked(const Chunked&) = delete;
    Chunked& operator=(const Chunked&) = delete;
    void PushBack(const T& V)
    {
        if ((Size >> Shift) == Chunks.size())
        {
            Chunks.reserve(Chunks.size() + 1);
            Chunks.push_back(static_cast<T*>(Mem->Allocate(kChunk * sizeof(T), alignof(T))));
        }
        Chunks[Size >> Shift][Size & (kChunk - 1)] = V;
        ++Size;
    }
    // Appends V[0..N).
    void Append(const T* V, size_t N)
    {
        while (N)
        {
            if ((Size >> Shift) == Chunks.size())
            {
                Chunks.reserve(Chunks.size() + 1);
                Chunks.push_back(static_cast<T*>(Mem->Allocate(kChunk * sizeof(T), alignof(T))));
            }
            const size_t At = Size & (kChunk - 1), K = std::min(N, kChunk - At);
            T* Dst = Chunks[Size >> Shift] + At;
            if (K <= 16)
                for (size_t I = 0; I < K; ++I) Dst[I] = V[I]; // short runs (a sibling array's): no call
            else
                std::memcpy(Dst, V, K * sizeof(T));
            Size += K;
            V += K;
            N -= K;
        }
    }
    // Appends the bytes of [From, From + N) to Out (a byte vector with the capacity for them: no
    // zero fill before the copy).
    template <typename ByteVec>
    void AppendBytes(size_t From, size_t N, ByteVec& Out) const
    {
        while (N)
        {
            const size_t At = From & (kChunk - 1), K = std::min(N, kChunk - At);
            const uint8_t* Src = reinterpret_cast<const uint8_t*>(Chunks[From >> Shift] + At);
            Out.insert(Out.end(), Src, Src + K * sizeof(T));
            From += K;
            N -= K;
        }
    }
    T& operator[](size_t I) { return Chunks[I >> Shift][I & (kChunk - 1)]; }
    const T& operator[](size_t I) const { return Chunks[I >> Shift][I & (kChunk - 1)]; }
};

// A worker's memo of the attribute packing (SBR_PackColour / SBR_PackNormal and the quantised
// value each decodes to): pure functions of their inputs' bits, so a direct-mapped table keyed by
// those bits returns exactly what packing again would. Samplers return few distinct values
// (colour bands, one normal per column), so most leaves hit, and so do most interior colours.
struct PackMemo
{
    static constexpr uint32_t kSlots = 1024;
    struct Slot
    {
        uint32_t Key[3];
        uint32_t Packed;
        sbrv3 Quantised;
    };
    Slot Colour[kSlots], Normal[kSlots];
    PackMemo()
    {
        const Slot C{{0, 0, 0}, SBR_PackColour(sbrv3{0, 0, 0}), SBR_UnpackColour(SBR_PackColour(sbrv3{0, 0, 0}))};
        const Slot N{{0, 0, 0}, SBR_PackNormal(sbrv3{0, 0, 0}), SBR_UnpackNormal(SBR_PackNormal(sbrv3{0, 0, 0}))};
        for (uint32_t I = 0; I < kSlots; ++I)
        {
            Colour[I] = C;
            Normal[I] = N;
        }
    }
    template <uint32_t (*Pack)(sbrv3), sbrv3 (*Unpack)(uint32_t)>
    static const Slot& Lookup(Slot* Table, sbrv3 V)
    {
        uint32_t K[3];
        std::memcpy(K, &V, sizeof K);
        Slot& S = Table[((K[0] * 0x9E3779B1u) ^ (K[1] * 0x85EBCA77u) ^ (K[2] * 0xC2B2AE3Du)) >> 22];
        if (S.Key[0] != K[0] || S.Key[1] != K[1] || S.Key[2] != K[2])
        {
            std::memcpy(S.Key, K, sizeof K);
            S.Packed = Pack(V);
            S.Quantised = Unpack(S.Packed);
        }
        return S;
    }
    const Slot& PackColour(sbrv3 V) { return Lookup<SBR_PackColour, SBR_UnpackColour>(Colour, V); }
    const Slot& PackNormal(sbrv3 V) { return Lookup<SBR_PackNormal, SBR_UnpackNormal>(Normal, V); }
};
static_assert(sizeof(sbrv3) == 3 * sizeof(uint32_t), "sbrv3 is three floats");

// One worker's output: a post-order sequence of sibling arrays with their attribute runs.
// Masks holds every node (leaf mask | occupied mask << 8); Children holds, in the same order,
// the first-child index of just the nodes that have stored children (most nodes, those just
// above the voxels, have none, so this keeps the temporary stream at about 3 bytes a node).
// Child indices are positions in Masks plus Bias (0 for workers; the global index of the
// stream's first node for the top levels, whose indices are global).
struct Stream
{
    Chunked<uint16_t, 20> Masks;
    Chunked<uint32_t, 19> Children;
    // Per sibling array, in order: its size (low 4 bits) and how many of its nodes have stored
    // children (high 4 bits), so the packer plans blocks without reading the nodes.
    Chunked<uint8_t, 18> ArraySizes;
    Chunked<uint8_t, 18> ArrayRecords; // attributes only: records of the array's nodes (<= 64)
    Chunked<uint32_t, 18> Attrs;       // per stored node: one record (AttrWords words) per occupied child
    uint64_t Bias = 0;
    PackMemo Memo; // the worker's packing memo (the sampler build's leaves)
    explicit Stream(Memory* M) : Masks(M), Children(M), ArraySizes(M), ArrayRecords(M), Attrs(M) {}
};

// What building a node returns to its parent: its masks, the stream index of its first child
// and, with attributes, the records of its occupied children and their aggregate.
template <bool Attrs>
struct NodeOut
{
    uint32_t Masks;
    uint32_t Child;
};
template <>
struct NodeOut<true>
{
    uint32_t Masks;
    uint32_t Child;
    Aggregate A;
    uint32_t Col[8];
    uint32_t Nrm[8];
};

// Emits sibling arrays and computes interior attributes (count-weighted mean colour,
// normalised mean normal).
struct Emitter
{
    bool HasColour = false;
    bool HasNormal = false;

    // Store the sibling array of the NK stored children and fill Out for the node.
    // LeafAttr(Octant, Col, Nrm, Aggregate) gives the attributes of a leaf child.
    template <bool Attrs, typename LeafFn>
    void Finish(Stream& St, uint32_t Leaf, uint32_t Occ, NodeOut<Attrs>* Kids, const uint32_t* KidOct, uint32_t NK,
                NodeOut<Attrs>& Out, LeafFn&& LeafAttr) const
    {
        Out.Masks = (Leaf & 0xFFu) | (Occ << 8);
        Out.Child = NK ? PushSiblings<Attrs>(St, Kids, NK) : 0;
        if constexpr (Attrs)
        {
            // The stored children's records first, back to back: they are independent chains of
            // divisions and square roots that overlap in the pipeline.
            uint32_t KidCol[8] = {}, KidNrm[8] = {};
            SummariseKids(St.Memo, Kids, NK, KidCol, KidNrm);
            Aggregate Total = Aggregate::Zero();
            uint32_t Rank = 0, K = 0;
            for (uint32_t I = 0; I < 8; ++I)
            {
                if (!(Occ >> I & 1u)) continue;
                Aggregate A = Aggregate::Zero();
                uint32_t Col = 0, Nrm = 0;
                if (Leaf >> I & 1u)
                {
                    LeafAttr(I, Col, Nrm, A);
                }
                else
                {
                    while (KidOct[K] != I) ++K;
                    A = Kids[K].A;
                    Col = KidCol[K];
                    Nrm = KidNrm[K];
                }
                Out.Col[Rank] = Col;
                Out.Nrm[Rank] = Nrm;
                ++Rank;
                Total.W += A.W;
                for (int C = 0; C < 3; ++C) { Total.C[C] += A.C[C]; Total.N[C] += A.N[C]; }
            }
            Out.A = Total;
        }
        else
        {
            (void)KidOct;
            (void)LeafAttr;
        }
    }

    // Appends the sibling array of the NK stored children Kids (their masks, child indices and
    // records) to St and returns the index of its first node.
    template <bool Attrs>
    uint32_t PushSiblings(Stream& St, const NodeOut<Attrs>* Kids, uint32_t NK) const
    {
        const uint32_t First = PushSiblingNodes<Attrs>(St, Kids, NK);
        if constexpr (Attrs)
        {
            uint32_t Words[8 * 8 * 2];
            uint32_t Records = 0, W = 0;
            for (uint32_t K = 0; K < NK; ++K)
            {
                const uint32_t Cnt = PopCount(Kids[K].Masks >> 8);
                Records += Cnt;
                for (uint32_t R = 0; R < Cnt; ++R)
                {
                    if (HasColour) Words[W++] = Kids[K].Col[R];
                    if (HasNormal) Words[W++] = Kids[K].Nrm[R];
                }
            }
            PushSiblingRecords(St, Words, W, Records);
        }
        return First;
    }

    // PushSiblings' first part: the array's masks and child indices (St.Masks, Children,
    // ArraySizes). Returns the index of its first node.
    template <bool Attrs>
    uint32_t PushSiblingNodes(Stream& St, const NodeOut<Attrs>* Kids, uint32_t NK) const
    {
        if (St.Bias + St.Masks.Size + NK >= 0xFFFFFFF0ull) throw std::bad_alloc(); // 32-bit node indices
        const uint32_t First = uint32_t(St.Bias + St.Masks.Size);
        uint16_t Masks[8];
        uint32_t Children[8];
        uint32_t WithChildren = 0;
        for (uint32_t K = 0; K < NK; ++K)
        {
            Masks[K] = uint16_t(Kids[K].Masks);
            if (NonLeafMask(Kids[K].Masks)) Children[WithChildren++] = Kids[K].Child;
        }
        St.Masks.Append(Masks, NK);
        St.Children.Append(Children, WithChildren);
        St.ArraySizes.PushBack(uint8_t(NK | WithChildren << 4));
        return First;
    }

    // PushSiblings' second part, with attributes: the array's Records records, W words (per
    // record its colour word, then its normal word, each where the scene has it).
    void PushSiblingRecords(Stream& St, const uint32_t* Words, uint32_t W, uint32_t Records) const
    {
        St.ArrayRecords.PushBack(uint8_t(Records));
        St.Attrs.Append(Words, W);
    }

    // Col[J] and Nrm[J] = Summarise(Kids[J].A), the same bits, for J < NK (each left as it is where
    // the scene lacks that attribute): the colours through the
    // worker's memo (interior colours repeat), the mean normals packed two at a time.
    template <bool Attrs>
    void SummariseKids(PackMemo& Memo, const NodeOut<Attrs>* Kids, uint32_t NK, uint32_t* Col, uint32_t* Nrm) const
    {
        // The means' divisions and square roots of kids J and J + 1 in the two lanes of a Double2
        // (a lone last kid in both).
        sbrv3 Dir[8];
        uint32_t At[8], ND = 0;
        for (uint32_t J = 0; J < NK; J += 2)
        {
            const Aggregate& A0 = Kids[J].A;
            const Aggregate& A1 = Kids[J + 1 < NK ? J + 1 : J].A;
            const Double2 W = D2Set(A0.W > 0 ? A0.W : 1.0, A1.W > 0 ? A1.W : 1.0);
            float C[3][2] = {}, D[3][2] = {};
            if (HasColour)
                for (int K = 0; K < 3; ++K) D2StoreFloats(C[K], D2Set(A0.C[K], A1.C[K]) / W);
            Double2 N[3];
            for (int K = 0; K < 3; ++K) N[K] = D2Set(A0.N[K], A1.N[K]);
            const Double2 L = D2Sqrt(N[0] * N[0] + N[1] * N[1] + N[2] * N[2]);
            const uint32_t Long = MaskBits(L > D2Splat(1e-3) * W);
            if (HasNormal)
                for (int K = 0; K < 3; ++K) D2StoreFloats(D[K], N[K] / L);
            for (uint32_t Lane = 0; Lane < 2 && J + Lane < NK; ++Lane)
            {
                const uint32_t I = J + Lane;
                if (HasColour) Col[I] = Memo.PackColour(sbrv3{C[0][Lane], C[1][Lane], C[2][Lane]}).Packed;
                if (!HasNormal) continue;
                if (Long >> Lane & 1u)
                {
                    Dir[ND] = sbrv3{D[0][Lane], D[1][Lane], D[2][Lane]};
                    At[ND++] = I;
                    continue;
                }
                const Aggregate& A = Kids[I].A;
                uint32_t Unused = 0;
                SummariseAttributes(A.W, A.C, A.N, false, true, Unused, Nrm[I]); // a degenerate mean
            }
        }
        if (!ND) return;
        uint32_t Packed[8];
        PackNormals(Dir, ND, Packed);
        for (uint32_t K = 0; K < ND; ++K) Nrm[At[K]] = Packed[K];
    }

    // Interior attribute: count-weighted mean colour, normalised mean normal.
    void Summarise(const Aggregate& A, uint32_t& Col, uint32_t& Nrm) const
    {
        SummariseAttributes(A.W, A.C, A.N, HasColour, HasNormal, Col, Nrm);
    }
};

// A run of consecutive global node indices that lives in one stream.
struct Region
{
    uint64_t GlobalBegin, GlobalEnd;
    const Stream* St;
    size_t NodeBegin, ChildBegin, ArrBegin, ArrEnd, AttrBegin;
    uint32_t Delta; // global child index = stored child index + Delta (mod 2^32)
};

// Packs the regions (in order) into blocks and converts child indices to block pointers.
struct Packer
{
    sbr_svo& Scene;
    uint32_t AttrWords;
    bool Records; // the blocks get record offsets (built-in attributes or user channels)
    const Vec<Region>& Regions;
    Vec<uint64_t> First;        // First[b]: global index of block b's slot 0; plus a sentinel
    Vec<size_t> StartRegion;    // per block: the region holding First[b]
    Vec<size_t> StartAttr;      // per block: attribute word cursor (in that region's stream) at First[b]
    Vec<size_t> StartChild;     // per block: Children cursor (in that region's stream) at First[b]
    Vec<size_t> BlockWords;     // per block: its attribute words (its arrays' records times AttrWords)

    Packer(sbr_svo& S, uint32_t W, const Vec<Region>& R)
        : Scene(S), AttrWords(W), Records(S.HasRecords()), Regions(R), First(HookAllocator<uint64_t>(&S.Mem)),
          StartRegion(HookAllocator<size_t>(&S.Mem)), StartAttr(HookAllocator<size_t>(&S.Mem)),
          StartChild(HookAllocator<size_t>(&S.Mem)), BlockWords(HookAllocator<size_t>(&S.Mem))
    {
    }

    // 1. Assign sibling arrays to blocks (a sibling array never straddles two blocks).
    void Plan()
    {
        uint64_t Global = 0;
        uint32_t Fill = kEntriesPerBlock;
        for (size_t RI = 0; RI < Regions.size(); ++RI)
        {
            const Region& R = Regions[RI];
            size_t Attr = R.AttrBegin;
            size_t Child = R.ChildBegin;
            for (size_t A = R.ArrBegin; A < R.ArrEnd; ++A)
            {
                uint32_t Packed = R.St->ArraySizes[A];
                uint32_t Size = Packed & 15u;
                if (Fill + Size > kEntriesPerBlock)
                {
                    First.push_back(Global);
                    StartRegion.push_back(RI);
                    StartAttr.push_back(Attr);
                    StartChild.push_back(Child);
                    BlockWords.push_back(0);
                    Fill = 0;
                }
                Child += Packed >> 4;
                if (AttrWords)
                {
                    const size_t Words = size_t(R.St->ArrayRecords[A]) * AttrWords;
                    Attr += Words;
                    BlockWords.back() += Words;
                }
                Fill += Size;
                Global += Size;
            }
        }
        First.push_back(Global);
    }

    NodeRef Locate(uint64_t G, size_t Hint) const
    {
        if (G >= First[Hint] && G < First[Hint + 1]) return NodeRef{uint32_t(Hint), uint32_t(G - First[Hint])};
        size_t B = size_t(std::upper_bound(First.begin(), First.end(), G) - First.begin()) - 1;
        return NodeRef{uint32_t(B), uint32_t(G - First[B])};
    }

    // 2. Fill block Bi (blocks are independent, so this runs in parallel). A block's records are
    // consecutive in each region's stream: they are copied one run per region it spans.
    void Fill(size_t Bi)
    {
        Block& Blk = *Scene.Blocks[Bi];
        uint64_t Begin = First[Bi], End = First[Bi + 1];
        Blk.NextFreeSlot = uint32_t(End - Begin);
        size_t RI = StartRegion[Bi];
        size_t Attr = StartAttr[Bi], RunFrom = Attr;
        size_t ChildCur = StartChild[Bi];
        Vec<uint8_t>& Recs = Blk.Records();
        if (AttrWords) Recs.reserve(BlockWords[Bi] * 4); // exact: the tables hold no slack
        if (Records) Blk.GroupBase.reserve((size_t(End - Begin) + 7) / 8);
        uint32_t RecordCount = 0; // records so far
        for (uint64_t G = Begin; G < End; ++G)
        {
            while (G >= Regions[RI].GlobalEnd)
            {
                if (AttrWords) Regions[RI].St->Attrs.AppendBytes(RunFrom, Attr - RunFrom, Recs);
                ++RI;
                Attr = RunFrom = Regions[RI].AttrBegin;
                ChildCur = Regions[RI].ChildBegin;
            }
            const Region& R = Regions[RI];
            uint32_t Masks = R.St->Masks[R.NodeBegin + size_t(G - R.GlobalBegin)];
            uint32_t Word = Masks & 0xFFFFu;
            if (NonLeafMask(Masks))
            {
                uint64_t CG = uint32_t(R.St->Children[ChildCur++] + R.Delta);
                NodeRef C = Locate(CG, Bi);
                if (C.Blk == Bi)
                {
                    Word = MakeNode(Masks, Masks >> 8, C.Slot, false);
                }
                else
                {
                    uint32_t FI = uint32_t(Blk.FarPtrs.size());
                    Blk.FarPtrs.push_back(FarPtr{C.Blk, C.Slot});
                    Word = MakeNode(Masks, Masks >> 8, FI, true);
                }
            }
            Blk.Entries[G - Begin] = Word;
            if (Records)
            {
                if (!((G - Begin) & 7u)) Blk.GroupBase.push_back(RecordCount); // the rank directory
                const uint32_t Cnt = PopCount(Masks >> 8);
                RecordCount += Cnt;
                Attr += size_t(Cnt) * AttrWords;
            }
        }
        if (AttrWords) Regions[RI].St->Attrs.AppendBytes(RunFrom, Attr - RunFrom, Recs);
        Blk.FarPtrs.shrink_to_fit();
        if (Records) ClearGroupTail(Blk);
    }
};

// Lays out the streams of a finished build (Regions in global order; the last stream holds
// the top levels) in blocks, appends the root as the final sibling array and sets the scene's
// root and root attribute.
template <bool Attrs>
void PackScene(sbr_svo& Scene, Vec<Stream*>& Streams, Vec<Region>& Regions, NodeOut<Attrs>& Root, bool RootNonEmpty,
               const Emitter& E, uint32_t AttrWords, uint32_t Threads)
{
    Memory* M = &Scene.Mem;
    if (!RootNonEmpty)
    {
        Regions.clear();
        Root = NodeOut<Attrs>{};
        Streams.reserve(Streams.size() + 1);
        void* P = M->Allocate(sizeof(Stream), alignof(Stream));
        Streams.push_back(new (P) Stream(M));
    }
    // The root is the top stream's last sibling array, of size 1.
    Stream& TopSt = *Streams.back();
    uint64_t TopBase = RootNonEmpty ? TopSt.Bias : 0;
    if (!RootNonEmpty) TopSt.Bias = 0;
    TopSt.Masks.PushBack(uint16_t(Root.Masks));
    if (NonLeafMask(Root.Masks)) TopSt.Children.PushBack(Root.Child);
    TopSt.ArraySizes.PushBack(uint8_t(1u | (NonLeafMask(Root.Masks) ? 1u : 0u) << 4));
    if constexpr (Attrs)
    {
        uint32_t Cnt = PopCount(Root.Masks >> 8);
        TopSt.ArrayRecords.PushBack(uint8_t(Cnt));
        for (uint32_t R = 0; R < Cnt; ++R)
        {
            if (E.HasColour) TopSt.Attrs.PushBack(Root.Col[R]);
            if (E.HasNormal) TopSt.Attrs.PushBack(Root.Nrm[R]);
        }
    }
    // Top-stream child indices are global already; a single-stream build used local ones,
    // which equal global ones because that stream starts at global 0.
    Regions.push_back(Region{TopBase, TopBase + TopSt.Masks.Size, &TopSt, 0, 0, 0, TopSt.ArraySizes.Size, 0, 0});
    uint64_t RootGlobal = TopBase + TopSt.Masks.Size - 1;

    Packer P(Scene, AttrWords, Regions);
    P.Plan();
    size_t NumBlocks = P.First.size() - 1;
    Scene.NewBlocks(NumBlocks, Scene.SizedBlocks && NumBlocks ? uint32_t(P.First[NumBlocks] - P.First[NumBlocks - 1])
                                                             : kEntriesPerBlock);
    ParallelFor(NumBlocks, Threads, [&](size_t Bi, uint32_t) { P.Fill(Bi); });
    Scene.Root = P.Locate(RootGlobal, NumBlocks - 1);
    if constexpr (Attrs)
        if (RootNonEmpty) E.Summarise(Root.A, Scene.RootAttr[0], Scene.RootAttr[1]);
}

// Owns the streams of one build.
struct StreamSet
{
    Memory* M;
    Vec<Stream*> Streams;
    explicit StreamSet(Memory* Mem) : M(Mem), Streams(HookAllocator<Stream*>(Mem)) {}
    ~StreamSet()
    {
        for (Stream* P : Streams)
        {
            P->~Stream();
            M->Release(P, sizeof(Stream));
        }
    }
    Stream* New()
    {
        Streams.reserve(Streams.size() + 1);
        void* P = M->Allocate(sizeof(Stream), alignof(Stream));
        Streams.push_back(new (P) Stream(M));
        return Streams.back();
    }
};

// Where one parallel task's subtree lies in its worker's stream, and (once placed) the global
// index of its first node.
struct TaskSpan
{
    uint32_t Worker = 0;
    size_t NodeBegin = 0, NodeEnd = 0;
    size_t ChildBegin = 0;
    size_t ArrBegin = 0, ArrEnd = 0;
    size_t AttrBegin = 0;
    uint64_t Base = 0;

    // Marks the stream's end as the task's (still empty) span, before the task builds into it.
    void Open(const Stream& St, uint32_t W)
    {
        Worker = W;
        NodeBegin = NodeEnd = St.Masks.Size;
        ChildBegin = St.Children.Size;
        ArrBegin = ArrEnd = St.ArraySizes.Size;
        AttrBegin = St.Attrs.Size;
    }
    // Extends the span over what the task appended.
    void Close(const Stream& St)
    {
        NodeEnd = St.Masks.Size;
        ArrEnd = St.ArraySizes.Size;
    }
    // The global index of a child index the task's build returned (a position in its stream).
    uint32_t GlobalChild(uint32_t Child) const { return uint32_t(Base + (Child - NodeBegin)); }
};

// Gives the tasks (each with a Span member), in order, consecutive global node indices and appends
// a region for each non-empty one. Returns the number of nodes placed, the top stream's Bias.
template <typename TaskT>
uint64_t PlaceTasks(Vec<TaskT>& Tasks, const Vec<Stream*>& Streams, Vec<Region>& Regions)
{
    uint64_t Base = 0;
    for (TaskT& T : Tasks)
    {
        TaskSpan& S = T.Span;
        S.Base = Base;
        if (S.NodeEnd > S.NodeBegin)
            Regions.push_back(Region{Base, Base + (S.NodeEnd - S.NodeBegin), Streams[S.Worker], S.NodeBegin,
                                     S.ChildBegin, S.ArrBegin, S.ArrEnd, S.AttrBegin, uint32_t(Base - S.NodeBegin)});
        Base += S.NodeEnd - S.NodeBegin;
    }
    if (Base >= 0xFFFFFFF0ull) throw std::bad_alloc(); // node indices are 32-bit
    return Base;
}

// Progress over the parallel tasks of a build: the fraction goes from From to To as tasks finish,
// reported by worker 0 (the calling thread) only.
struct TaskProgress
{
    ProgressReporter& Prog;
    double From, PerTask;
    std::atomic<size_t> Finished{0};

    TaskProgress(ProgressReporter& P, double FromFraction, double ToFraction, size_t Tasks)
        : Prog(P), From(FromFraction), PerTask((ToFraction - FromFraction) / double(std::max<size_t>(1, Tasks)))
    {
    }
    void TaskDone(uint32_t Worker)
    {
        if (!Prog.Fn) return;
        const size_t Done = Finished.fetch_add(1, std::memory_order_relaxed) + 1;
        if (Worker == 0) Prog.Report(From + PerTask * double(Done));
    }
};

} // namespace build

// The scene Desc describes (Level 0: the full build, as SBR_CreateScene), reduced to leaves of
// 2^Level sampler voxels without building its deeper levels: a tree of depth Desc.MaxDepth - Level, voxel size Desc.VoxelSize x 2^Level, equal
// node for node and record for record to the full build's tree truncated at that depth (its
// interior records there becoming leaf records). Every full-resolution leaf is still sampled (the
// records are the means of the leaves), but nothing below the cut is stored. Desc's samplers are
// called on the calling thread and on Desc.Threads workers, as by SBR_CreateScene; the caller
// checks Desc (no memory limit: the allocator's hooks bound it).
//
// Field, when given, is the tile as a height field (build/height_field.h) that Desc's samplers
// describe: the tree is built from its columns instead (the same tree, faster).
// *OutVoxels (optional): the occupied voxels at the samplers' resolution the leaves stand for, when
// the scene has attributes (their aggregate; 0 without attributes).
// Desc's user channels (Channels, ChannelSamplers) are built at Level 0 only (SBR_ERROR_INTERNAL
// otherwise).
sbr_result CreateReducedScene(const sbr_scene_desc& Desc, uint32_t Level, sbr_svo** OutScene,
                              const build::HeightField* Field = nullptr, double* OutVoxels = nullptr);
} // namespace sbr
