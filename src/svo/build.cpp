// SVO construction from client samplers (report section 3.3).
//
// The tree is built top-down by classifying the 8 children of each partial box, but emitted
// bottom-up: a node's sibling array is written after its children's subtrees, so a box the
// shape sampler called PARTIAL that turns out to hold nothing is pruned before it is stored.
// The result is a depth-first (post-order) stream of sibling arrays. Subtrees below a fixed
// level are built in parallel into private streams, which are then packed into fixed-size
// blocks (a sibling array never straddles two blocks) with near or far child pointers.
#include "svo/scene.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <mutex>
#include <thread>

namespace sbr {
namespace {

struct Agg
{
    double W = 0;          // voxels represented
    double C[3] = {0, 0, 0}; // sum of W * colour
    double N[3] = {0, 0, 0}; // sum of W * normal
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
    T& operator[](size_t I) { return Chunks[I >> Shift][I & (kChunk - 1)]; }
    const T& operator[](size_t I) const { return Chunks[I >> Shift][I & (kChunk - 1)]; }
};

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
    Chunked<uint8_t, 18> ArraySizes; // sizes of the sibling arrays, in order
    Chunked<uint32_t, 18> Attrs;     // per stored node: one record (AttrWords words) per occupied child
    uint64_t Bias = 0;
    explicit Stream(Memory* M) : Masks(M), Children(M), ArraySizes(M), Attrs(M) {}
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
    Agg A;
    uint32_t Col[8];
    uint32_t Nrm[8];
};

struct Builder
{
    const sbr_svo* Scene;
    sbr_shape_sampler Shape;
    sbr_data_sampler Colour, Normal;
    uint32_t MaxDepth;
    uint32_t AttrWords; // 0, 1 or 2 (colour and/or normal)

    void Classify8(int32_t X, int32_t Y, int32_t Z, int32_t S, uint8_t& Occ, uint8_t& Full) const
    {
        if (Shape.ChildrenFn)
        {
            Occ = 0;
            Full = 0;
            Shape.ChildrenFn(sbr_box{{X, Y, Z}, S}, Scene, Shape.UserData, &Occ, &Full);
            Full &= Occ;
            return;
        }
        int32_t H = S / 2;
        uint32_t O = 0, F = 0;
        for (uint32_t I = 0; I < 8; ++I)
        {
            sbr_box B{{X + (int32_t(I & 1) * H), Y + (int32_t(I >> 1 & 1) * H), Z + (int32_t(I >> 2) * H)}, H};
            sbr_shape_class C = Shape.SamplerFn(B, Scene, Shape.UserData);
            if (C == SBR_SHAPE_PARTIAL) O |= 1u << I;
            if (C == SBR_SHAPE_FULL) { O |= 1u << I; F |= 1u << I; }
        }
        Occ = uint8_t(O);
        Full = uint8_t(F);
    }

    // Attributes of a leaf box; also its aggregate contribution.
    void SampleLeaf(const sbr_box& B, uint32_t& Col, uint32_t& Nrm, Agg& A) const
    {
        double W = double(B.Size) * double(B.Size) * double(B.Size);
        A.W = W;
        if (Colour.SamplerFn)
        {
            sbrv3 C = Colour.SamplerFn(B, Scene, Colour.UserData);
            Col = SBR_PackColour(C);
            sbrv3 Q = SBR_UnpackColour(Col);
            A.C[0] = W * Q.X; A.C[1] = W * Q.Y; A.C[2] = W * Q.Z;
        }
        if (Normal.SamplerFn)
        {
            sbrv3 N = Normal.SamplerFn(B, Scene, Normal.UserData);
            Nrm = SBR_PackNormal(N);
            sbrv3 Q = SBR_UnpackNormal(Nrm);
            A.N[0] = W * Q.X; A.N[1] = W * Q.Y; A.N[2] = W * Q.Z;
        }
    }

    // Build the node covering box (X, Y, Z, S), S >= 2. Returns false when nothing inside is
    // occupied. The node's children (if any) are appended to Out stream; the node itself is
    // returned in Out for its parent to store. Pre is for the top levels: when non-null and
    // S == *PreSize, the child subtrees come from already built task results instead.
    template <bool Attrs>
    bool Build(Stream& St, int32_t X, int32_t Y, int32_t Z, int32_t S, NodeOut<Attrs>& Out) const
    {
        uint8_t Occ, Full;
        Classify8(X, Y, Z, S, Occ, Full);
        if (!Occ) return false;
        int32_t H = S / 2;
        uint32_t Leaf = (H == 1) ? Occ : Full;
        uint32_t NonLeaf = Occ & ~Leaf & 0xFFu;
        NodeOut<Attrs> Kids[8];
        uint32_t KidOct[8];
        uint32_t NK = 0;
        if (!Attrs && H == 2)
        {
            // Children just above the voxels: classify their voxels here instead of recursing
            // (three quarters of all nodes are at this level).
            for (uint32_t M = NonLeaf; M; M &= M - 1)
            {
                uint32_t I = uint32_t(__builtin_ctz(M));
                uint8_t VOcc, VFull;
                Classify8(X + int32_t(I & 1) * 2, Y + int32_t(I >> 1 & 1) * 2, Z + int32_t(I >> 2) * 2, 2, VOcc, VFull);
                if (VOcc)
                {
                    Kids[NK].Masks = uint32_t(VOcc) | uint32_t(VOcc) << 8;
                    Kids[NK].Child = 0;
                    KidOct[NK++] = I;
                }
                else
                {
                    Occ &= ~(1u << I);
                }
            }
            if (!Occ) return false;
            Finish<Attrs>(St, X, Y, Z, S, Leaf, Occ, Kids, KidOct, NK, Out);
            return true;
        }
        for (uint32_t M = NonLeaf; M; M &= M - 1)
        {
            uint32_t I = uint32_t(__builtin_ctz(M));
            if (Build<Attrs>(St, X + int32_t(I & 1) * H, Y + int32_t(I >> 1 & 1) * H, Z + int32_t(I >> 2) * H, H,
                             Kids[NK]))
                KidOct[NK++] = I;
            else
                Occ &= ~(1u << I);
        }
        if (!Occ) return false;
        Finish<Attrs>(St, X, Y, Z, S, Leaf, Occ, Kids, KidOct, NK, Out);
        return true;
    }

    // Store the sibling array of the NK stored children and fill Out for the node.
    template <bool Attrs>
    void Finish(Stream& St, int32_t X, int32_t Y, int32_t Z, int32_t S, uint32_t Leaf, uint32_t Occ,
                NodeOut<Attrs>* Kids, const uint32_t* KidOct, uint32_t NK, NodeOut<Attrs>& Out) const
    {
        Out.Masks = (Leaf & 0xFFu) | (Occ << 8);
        Out.Child = 0;
        if (NK)
        {
            if (St.Bias + St.Masks.Size + NK >= 0xFFFFFFF0ull) throw std::bad_alloc(); // 32-bit node indices
            Out.Child = uint32_t(St.Bias + St.Masks.Size);
            for (uint32_t K = 0; K < NK; ++K)
            {
                St.Masks.PushBack(uint16_t(Kids[K].Masks));
                if (NonLeafMask(Kids[K].Masks)) St.Children.PushBack(Kids[K].Child);
            }
            St.ArraySizes.PushBack(uint8_t(NK));
            if constexpr (Attrs)
            {
                for (uint32_t K = 0; K < NK; ++K)
                {
                    uint32_t Cnt = PopCount(Kids[K].Masks >> 8);
                    for (uint32_t R = 0; R < Cnt; ++R)
                    {
                        if (Colour.SamplerFn) St.Attrs.PushBack(Kids[K].Col[R]);
                        if (Normal.SamplerFn) St.Attrs.PushBack(Kids[K].Nrm[R]);
                    }
                }
            }
        }
        if constexpr (Attrs)
        {
        int32_t H = S / 2;
        Agg Total;
        uint32_t Rank = 0, K = 0;
        for (uint32_t I = 0; I < 8; ++I)
        {
            if (!(Occ >> I & 1u)) continue;
            Agg A;
            uint32_t Col = 0, Nrm = 0;
            if (Leaf >> I & 1u)
            {
                sbr_box B{{X + int32_t(I & 1) * H, Y + int32_t(I >> 1 & 1) * H, Z + int32_t(I >> 2) * H}, H};
                SampleLeaf(B, Col, Nrm, A);
            }
            else
            {
                while (KidOct[K] != I) ++K;
                A = Kids[K].A;
                Summarise(A, Col, Nrm);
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
            (void)X; (void)Y; (void)Z; (void)S; (void)KidOct;
        }
    }

    // Interior attribute: count-weighted mean colour, normalised mean normal.
    void Summarise(const Agg& A, uint32_t& Col, uint32_t& Nrm) const
    {
        if (Colour.SamplerFn)
        {
            double W = A.W > 0 ? A.W : 1.0;
            Col = SBR_PackColour(sbrv3{float(A.C[0] / W), float(A.C[1] / W), float(A.C[2] / W)});
        }
        if (Normal.SamplerFn)
        {
            double L = std::sqrt(A.N[0] * A.N[0] + A.N[1] * A.N[1] + A.N[2] * A.N[2]);
            double W = A.W > 0 ? A.W : 1.0;
            // Opposite normals cancel (a thin wall seen from both sides): fall back to the
            // axis of largest magnitude, or +Y, so the record always holds a unit normal.
            if (L <= 1e-3 * W)
            {
                double Ax = std::fabs(A.N[0]), Ay = std::fabs(A.N[1]), Az = std::fabs(A.N[2]);
                sbrv3 F{0, 1, 0};
                if (L > 0)
                {
                    if (Ax >= Ay && Ax >= Az) F = sbrv3{A.N[0] > 0 ? 1.f : -1.f, 0, 0};
                    else if (Ay >= Az) F = sbrv3{0, A.N[1] > 0 ? 1.f : -1.f, 0};
                    else F = sbrv3{0, 0, A.N[2] > 0 ? 1.f : -1.f};
                }
                Nrm = SBR_PackNormal(F);
            }
            else
            {
                Nrm = SBR_PackNormal(sbrv3{float(A.N[0] / L), float(A.N[1] / L), float(A.N[2] / L)});
            }
        }
    }
};

// A subtree below the task level, built by one worker into its stream.
template <bool Attrs>
struct Task
{
    sbr_box Box;
    bool NonEmpty = false;
    NodeOut<Attrs> Out;
    uint32_t Worker = 0;
    size_t NodeBegin = 0, NodeEnd = 0;   // range in the worker's stream
    size_t ChildBegin = 0;
    size_t ArrBegin = 0, ArrEnd = 0;
    size_t AttrBegin = 0;
    uint64_t Base = 0;                   // global index of NodeBegin
};

// Top levels: the same recursion as Builder::Build, but boxes at TaskSize are either collected
// as tasks (Collect) or taken from finished tasks (Assemble), in the same depth-first order.
template <bool Attrs>
struct Top
{
    const Builder& B;
    int32_t TaskSize;
    Vec<Task<Attrs>>& Tasks;
    size_t Next = 0;

    void Collect(int32_t X, int32_t Y, int32_t Z, int32_t S)
    {
        uint8_t Occ, Full;
        B.Classify8(X, Y, Z, S, Occ, Full);
        int32_t H = S / 2;
        uint32_t Leaf = (H == 1) ? Occ : Full;
        for (uint32_t M = Occ & ~Leaf & 0xFFu; M; M &= M - 1)
        {
            uint32_t I = uint32_t(__builtin_ctz(M));
            int32_t CX = X + int32_t(I & 1) * H, CY = Y + int32_t(I >> 1 & 1) * H, CZ = Z + int32_t(I >> 2) * H;
            if (H == TaskSize)
            {
                Task<Attrs> T;
                T.Box = sbr_box{{CX, CY, CZ}, H};
                Tasks.push_back(T);
            }
            else
            {
                Collect(CX, CY, CZ, H);
            }
        }
    }

    bool Assemble(Stream& St, int32_t X, int32_t Y, int32_t Z, int32_t S, NodeOut<Attrs>& Out)
    {
        uint8_t Occ, Full;
        B.Classify8(X, Y, Z, S, Occ, Full);
        if (!Occ) return false;
        int32_t H = S / 2;
        uint32_t Leaf = (H == 1) ? Occ : Full;
        NodeOut<Attrs> Kids[8];
        uint32_t KidOct[8];
        uint32_t NK = 0;
        for (uint32_t M = Occ & ~Leaf & 0xFFu; M; M &= M - 1)
        {
            uint32_t I = uint32_t(__builtin_ctz(M));
            int32_t CX = X + int32_t(I & 1) * H, CY = Y + int32_t(I >> 1 & 1) * H, CZ = Z + int32_t(I >> 2) * H;
            bool Got;
            if (H == TaskSize)
            {
                Task<Attrs>& T = Tasks[Next++];
                Got = T.NonEmpty;
                if (Got)
                {
                    Kids[NK] = T.Out;
                    Kids[NK].Child = uint32_t(T.Base + (T.Out.Child - T.NodeBegin)); // global
                }
            }
            else
            {
                Got = Assemble(St, CX, CY, CZ, H, Kids[NK]);
            }
            if (Got) KidOct[NK++] = I;
            else Occ &= ~(1u << I);
        }
        if (!Occ) return false;
        B.template Finish<Attrs>(St, X, Y, Z, S, Leaf, Occ, Kids, KidOct, NK, Out);
        return true;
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
    const Vec<Region>& Regions;
    Vec<uint64_t> First;        // First[b]: global index of block b's slot 0; plus a sentinel
    Vec<size_t> StartRegion;    // per block: the region holding First[b]
    Vec<size_t> StartAttr;      // per block: attribute word cursor (in that region's stream) at First[b]
    Vec<size_t> StartChild;     // per block: Children cursor (in that region's stream) at First[b]

    Packer(sbr_svo& S, uint32_t W, const Vec<Region>& R)
        : Scene(S), AttrWords(W), Regions(R), First(HookAllocator<uint64_t>(&S.Mem)),
          StartRegion(HookAllocator<size_t>(&S.Mem)), StartAttr(HookAllocator<size_t>(&S.Mem)),
          StartChild(HookAllocator<size_t>(&S.Mem))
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
            size_t Node = R.NodeBegin;
            size_t Attr = R.AttrBegin;
            size_t Child = R.ChildBegin;
            for (size_t A = R.ArrBegin; A < R.ArrEnd; ++A)
            {
                uint32_t Size = R.St->ArraySizes[A];
                if (Fill + Size > kEntriesPerBlock)
                {
                    First.push_back(Global);
                    StartRegion.push_back(RI);
                    StartAttr.push_back(Attr);
                    StartChild.push_back(Child);
                    Fill = 0;
                }
                for (uint32_t K = 0; K < Size; ++K)
                {
                    uint32_t M = R.St->Masks[Node + K];
                    Child += NonLeafMask(M) != 0;
                    if (AttrWords) Attr += size_t(PopCount(M >> 8)) * AttrWords;
                }
                Node += Size;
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

    // 2. Fill block Bi (blocks are independent, so this runs in parallel).
    void Fill(size_t Bi)
    {
        Block& Blk = *Scene.Blocks[Bi];
        uint64_t Begin = First[Bi], End = First[Bi + 1];
        Blk.NextFreeSlot = uint32_t(End - Begin);
        size_t RI = StartRegion[Bi];
        size_t Attr = StartAttr[Bi];
        size_t ChildCur = StartChild[Bi];
        if (AttrWords)
        {
            // Exact sizes first, so the tables hold no slack.
            size_t Words = 0, R2 = RI;
            for (uint64_t G = Begin; G < End; ++G)
            {
                while (G >= Regions[R2].GlobalEnd) ++R2;
                const Region& R = Regions[R2];
                Words += size_t(PopCount(uint32_t(R.St->Masks[R.NodeBegin + size_t(G - R.GlobalBegin)]) >> 8)) * AttrWords;
            }
            Blk.AttrBase.reserve(size_t(End - Begin));
            Blk.AttrRecords.resize(Words * 4);
        }
        size_t OutWords = 0;
        for (uint64_t G = Begin; G < End; ++G)
        {
            while (G >= Regions[RI].GlobalEnd)
            {
                ++RI;
                Attr = Regions[RI].AttrBegin;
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
            if (AttrWords)
            {
                uint32_t Cnt = PopCount(Masks >> 8);
                Blk.AttrBase.push_back(uint32_t(OutWords / AttrWords));
                uint32_t* Dst = reinterpret_cast<uint32_t*>(Blk.AttrRecords.data());
                for (size_t K = 0; K < size_t(Cnt) * AttrWords; ++K) Dst[OutWords + K] = R.St->Attrs[Attr + K];
                OutWords += size_t(Cnt) * AttrWords;
                Attr += size_t(Cnt) * AttrWords;
            }
        }
        Blk.FarPtrs.shrink_to_fit();
    }
};

template <typename F>
void ParallelFor(size_t Count, uint32_t Threads, F&& Fn)
{
    std::atomic<size_t> Next{0};
    std::exception_ptr Error;
    std::mutex ErrorLock;
    auto Work = [&](uint32_t Worker) {
        try
        {
            for (size_t I; (I = Next.fetch_add(1)) < Count;) Fn(I, Worker);
        }
        catch (...)
        {
            std::lock_guard<std::mutex> L(ErrorLock);
            if (!Error) Error = std::current_exception();
            Next = Count;
        }
    };
    uint32_t N = uint32_t(std::max<size_t>(1, std::min<size_t>(Threads, Count)));
    std::vector<std::thread> Pool;
    try
    {
        for (uint32_t I = 1; I < N; ++I) Pool.emplace_back(Work, I);
    }
    catch (...)
    {
        // No more threads: the ones we have (at least this one) finish the work.
    }
    Work(0);
    for (auto& Th : Pool) Th.join();
    if (Error) std::rethrow_exception(Error);
}

template <bool Attrs>
void BuildAll(sbr_svo& Scene, const Builder& B, uint32_t Threads)
{
    const int32_t RootSize = int32_t(1) << Scene.MaxDepth;
    Memory* M = &Scene.Mem;
    NodeOut<Attrs> Root{};
    bool RootNonEmpty = false;

    // Streams: one per worker, plus the top levels' (last).
    Vec<Stream*> Streams{HookAllocator<Stream*>(M)};
    struct Cleanup
    {
        Vec<Stream*>& S;
        Memory* M;
        ~Cleanup()
        {
            for (Stream* P : S)
            {
                P->~Stream();
                M->Release(P, sizeof(Stream));
            }
        }
    } Clean{Streams, M};
    auto NewStream = [&]() {
        Streams.reserve(Streams.size() + 1);
        void* P = M->Allocate(sizeof(Stream), alignof(Stream));
        Streams.push_back(new (P) Stream(M));
        return Streams.back();
    };

    // Tasks are subtrees three levels below the root: up to 512 of them.
    uint32_t TaskLevel = Scene.MaxDepth >= 5 ? 3u : 0u;
    Vec<Task<Attrs>> Tasks{HookAllocator<Task<Attrs>>(M)};
    Vec<Region> Regions{HookAllocator<Region>(M)};
    Top<Attrs> T{B, RootSize >> TaskLevel, Tasks};

    sbr_box RootBox{{0, 0, 0}, RootSize};
    sbr_shape_class RootClass = B.Shape.SamplerFn(RootBox, &Scene, B.Shape.UserData);
    if (RootClass != SBR_SHAPE_EMPTY && TaskLevel > 0)
    {
        T.Collect(0, 0, 0, RootSize);
        uint32_t Workers = uint32_t(std::max<size_t>(1, std::min<size_t>(Threads, Tasks.size())));
        for (uint32_t I = 0; I < Workers; ++I) NewStream();
        ParallelFor(Tasks.size(), Workers, [&](size_t I, uint32_t W) {
            Task<Attrs>& Tk = Tasks[I];
            Stream& St = *Streams[W];
            Tk.Worker = W;
            Tk.NodeBegin = St.Masks.Size;
            Tk.ChildBegin = St.Children.Size;
            Tk.ArrBegin = St.ArraySizes.Size;
            Tk.AttrBegin = St.Attrs.Size;
            Tk.NonEmpty = B.Build<Attrs>(St, Tk.Box.Min.X, Tk.Box.Min.Y, Tk.Box.Min.Z, Tk.Box.Size, Tk.Out);
            Tk.NodeEnd = St.Masks.Size;
            Tk.ArrEnd = St.ArraySizes.Size;
        });
        uint64_t Base = 0;
        for (Task<Attrs>& Tk : Tasks)
        {
            Tk.Base = Base;
            if (Tk.NodeEnd > Tk.NodeBegin)
            {
                Regions.push_back(Region{Base, Base + (Tk.NodeEnd - Tk.NodeBegin), Streams[Tk.Worker], Tk.NodeBegin,
                                         Tk.ChildBegin, Tk.ArrBegin, Tk.ArrEnd, Tk.AttrBegin,
                                         uint32_t(Base - Tk.NodeBegin)});
            }
            Base += Tk.NodeEnd - Tk.NodeBegin;
        }
        if (Base >= 0xFFFFFFF0ull) throw std::bad_alloc(); // node indices are 32-bit
        Stream* TopSt = NewStream();
        TopSt->Bias = Base;
        RootNonEmpty = T.Assemble(*TopSt, 0, 0, 0, RootSize, Root);
    }
    else if (RootClass != SBR_SHAPE_EMPTY)
    {
        RootNonEmpty = B.Build<Attrs>(*NewStream(), 0, 0, 0, RootSize, Root);
    }
    if (!RootNonEmpty)
    {
        Regions.clear();
        Root = NodeOut<Attrs>{};
        Streams.reserve(Streams.size() + 1);
        NewStream();
    }
    // The root is the top stream's last sibling array, of size 1.
    Stream& TopSt = *Streams.back();
    uint64_t TopBase = RootNonEmpty ? TopSt.Bias : 0;
    if (!RootNonEmpty) TopSt.Bias = 0;
    TopSt.Masks.PushBack(uint16_t(Root.Masks));
    if (NonLeafMask(Root.Masks)) TopSt.Children.PushBack(Root.Child);
    TopSt.ArraySizes.PushBack(1);
    if constexpr (Attrs)
    {
        uint32_t Cnt = PopCount(Root.Masks >> 8);
        for (uint32_t R = 0; R < Cnt; ++R)
        {
            if (B.Colour.SamplerFn) TopSt.Attrs.PushBack(Root.Col[R]);
            if (B.Normal.SamplerFn) TopSt.Attrs.PushBack(Root.Nrm[R]);
        }
    }
    // Top-stream child indices are global already; a single-stream build used local ones,
    // which equal global ones because that stream starts at global 0.
    Regions.push_back(Region{TopBase, TopBase + TopSt.Masks.Size, &TopSt, 0, 0, 0, TopSt.ArraySizes.Size, 0, 0});
    uint64_t RootGlobal = TopBase + TopSt.Masks.Size - 1;

    Packer P(Scene, B.AttrWords, Regions);
    P.Plan();
    size_t NumBlocks = P.First.size() - 1;
    Scene.NewBlocks(NumBlocks);
    ParallelFor(NumBlocks, Threads, [&](size_t Bi, uint32_t) { P.Fill(Bi); });
    Scene.Root = P.Locate(RootGlobal, NumBlocks - 1);
    if constexpr (Attrs)
        if (RootNonEmpty) B.Summarise(Root.A, Scene.RootAttr[0], Scene.RootAttr[1]);
}

} // namespace

} // namespace sbr

extern "C" SBR_API sbr_result SBR_CreateScene(const sbr_scene_desc* Desc, sbr_svo** OutScene)
{
    return sbr::Guard("SBR_CreateScene", [&]() -> sbr_result {
        if (!OutScene) return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_CreateScene: OutScene is NULL");
        *OutScene = nullptr;
        if (!Desc) return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_CreateScene: Desc is NULL");
        if (Desc->MaxDepth < 1 || Desc->MaxDepth > SBR_MAX_DEPTH)
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_CreateScene: MaxDepth %u is outside 1..%d",
                             Desc->MaxDepth, SBR_MAX_DEPTH);
        if (Desc->ScaleExponent < SBR_MIN_SCALE_EXPONENT || Desc->ScaleExponent > SBR_MAX_SCALE_EXPONENT)
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_CreateScene: ScaleExponent %d is outside %d..%d",
                             Desc->ScaleExponent, SBR_MIN_SCALE_EXPONENT, SBR_MAX_SCALE_EXPONENT);
        if (!Desc->Shape.SamplerFn)
            return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_CreateScene: the shape sampler function is NULL");
        if (!(Desc->VoxelSize >= 0) || std::isinf(Desc->VoxelSize))
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_CreateScene: VoxelSize must be finite and >= 0");
        if (!std::isfinite(Desc->Origin.X) || !std::isfinite(Desc->Origin.Y) || !std::isfinite(Desc->Origin.Z))
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_CreateScene: Origin must be finite");
        if ((Desc->Allocator.Alloc == nullptr) != (Desc->Allocator.Free == nullptr))
            return sbr::Fail(SBR_ERROR_INVALID_ARGUMENT, "SBR_CreateScene: give both Allocator.Alloc and Allocator.Free, or neither");

        sbr::Memory Mem;
        Mem.Hooks = Desc->Allocator;
        void* Raw = Mem.Allocate(sizeof(sbr_svo), alignof(sbr_svo));
        sbr_svo* Scene = new (Raw) sbr_svo(Desc->Allocator);
        struct Owner
        {
            sbr_svo* S;
            ~Owner()
            {
                if (S) SBR_DestroyScene(S);
            }
        } Own{Scene};

        Scene->MaxDepth = Desc->MaxDepth;
        Scene->ScaleExponent = Desc->ScaleExponent;
        Scene->Origin = Desc->Origin;
        Scene->VoxelSize = Desc->VoxelSize > 0 ? Desc->VoxelSize
                                               : std::ldexp(1.0, Desc->ScaleExponent - int32_t(Desc->MaxDepth));
        Scene->HasColour = Desc->Colour.SamplerFn != nullptr;
        Scene->HasNormal = Desc->Normal.SamplerFn != nullptr;
        uint32_t Words = uint32_t(Scene->HasColour) + uint32_t(Scene->HasNormal);
        Scene->AttrStride = Words * 4;
        Scene->ColourOffset = 0;
        Scene->NormalOffset = Scene->HasColour ? 4 : 0;

        sbr::Builder B{Scene, Desc->Shape, Desc->Colour, Desc->Normal, Desc->MaxDepth, Words};
        uint32_t Threads = Desc->Threads ? Desc->Threads : std::max(1u, std::thread::hardware_concurrency());
        if (Words)
            sbr::BuildAll<true>(*Scene, B, Threads);
        else
            sbr::BuildAll<false>(*Scene, B, Threads);

        *OutScene = Scene;
        Own.S = nullptr;
        return SBR_OK;
    });
}
