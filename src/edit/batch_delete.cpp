// The batch delete walk (batch_walk.h): one pass over the sorted codes with one open node a
// level, chains that held one voxel freed at once (FreeChain), and the drop of orphaned storage
// past the automatic compaction's limit (DropLimit, CompactForDelete).
#include "edit/batch_walk.h"

namespace sbr {
namespace batchwalk {

SBR_EDIT_INLINE bool GeometryWalk::FreeChain(NodeRef C, uint32_t H, uint64_t Code)
{
    struct Link
    {
        NodeRef At;
        uint32_t W;
    } Chain[SBR_MAX_DEPTH + 1];
    Block* const* Blocks = T.S.Blocks.data();
    uint32_t N = 0; // Chain[0, N): C and the nodes below it with a stored child
    for (NodeRef Cur = C;; --H)
    {
        const uint32_t W = Blocks[Cur.Blk]->Entries[Cur.Slot], Bit = 1u << (uint32_t(Code >> (3 * (H - 1))) & 7u);
        if (OccupiedMask(W) != Bit) return false;
        Chain[N] = Link{Cur, W};
        if (H == 1) break; // the voxel, alone in the chain's last node
        if (LeafMask(W) & Bit) return false; // a coarse leaf
        ++N;
        if (IsFar(W)) Cur = T.FirstChild(Cur, W);
        else Cur.Slot = ChildPtr(W);
    }
    if (Drop)
    {
        Dropped += N;
        return true;
    }
    // Chain[K] for K in [1, N] is the one-slot array of Chain[K - 1].
    NodeRef Run = Chain[N].At;
    uint32_t Size = 1;
    for (uint32_t K = N; K-- > 1;)
    {
        const NodeRef At = Chain[K].At;
        if (At.Blk == Run.Blk && At.Slot + 1 == Run.Slot && Size < 8)
        {
            Run.Slot = At.Slot;
            ++Size;
            continue;
        }
        Free(kFreeNodes, Run.Blk, Run.Slot, Size);
        Run = At;
        Size = 1;
    }
    if (N) Free(kFreeNodes, Run.Blk, Run.Slot, Size);
    for (uint32_t K = 0; K < N; ++K)
        if (IsFar(Chain[K].W)) Free(kFreeFar, Chain[K].At.Blk, ChildPtr(Chain[K].W), 1);
    return true;
}

bool GeometryWalk::Delete(NodeRef R0, uint32_t L0, size_t B, size_t E, bool Root)
{
    struct Frame
    {
        NodeRef R, First; // the node, its first stored child
        uint32_t W;       // its word as it was
        uint32_t Bit;     // its octant in the open node above
        uint32_t NLeaf, NOcc, Created;
        Made Kid[8];
    } Frames[SBR_MAX_DEPTH + 1];
    auto OpenAt = [&](Frame& F, NodeRef R, uint32_t Bit) {
        const uint32_t W = T.S.Node(R);
        F.R = R;
        F.W = W;
        F.Bit = Bit;
        F.NLeaf = LeafMask(W);
        F.NOcc = OccupiedMask(W);
        F.Created = 0;
        F.First = NonLeafMask(W) ? T.FirstChild(R, W) : NodeRef{0, 0};
    };
    // Closes the open node F (Top: R0): true when it ends empty and is gone (R0: not the root).
    auto CloseAt = [&](const Frame& F, bool Top) {
        if (F.NLeaf == LeafMask(F.W) && F.NOcc == OccupiedMask(F.W)) return false;
        if (!F.NOcc && !(Top && Root))
        {
            FreeBelow(F.R, F.W, F.First);
            return true;
        }
        Update(F.R, F.W, F.First, F.NLeaf, F.NOcc, F.Created, F.Kid);
        return false;
    };
    uint32_t Top = 0; // Frames[0, Top] are open; Frames[I] is at level L0 + I
    OpenAt(Frames[0], R0, 0);
    for (size_t I = B; I < E;)
    {
        const uint64_t Code = K[I];
        if (!Drop && ((I - B) & 1023u) == 1023u) Project(Seen + (I - B));
        if (I > B) // close the open nodes below the one where the paths of K[I - 1] and Code part
        {
            const uint32_t Part = D - 1 - HighBit64(K[I - 1] ^ Code) / 3; // that node's level
            while (L0 + Top > Part)
            {
                const Frame& F = Frames[Top--];
                if (CloseAt(F, false)) Frames[Top].NOcc &= ~F.Bit;
            }
        }
        for (;;) // down from the deepest open node
        {
            Frame& F = Frames[Top];
            const uint32_t H = D - L0 - Top, Oct = uint32_t(Code >> (3 * (H - 1))) & 7u, Bit = 1u << Oct;
            if (!(F.NOcc & Bit)) // empty already (or emptied by FreeChain)
            {
                ++I;
                break;
            }
            if (LeafMask(F.W) & Bit)
            {
                F.NLeaf &= ~Bit;
                if (H == 1) // the voxel
                {
                    F.NOcc &= ~Bit;
                    ++Changed;
                    ++I;
                    break;
                }
                // A coarse leaf: the codes in its box, [I, J), all of whose voxels it holds.
                const uint32_t Below = 3 * (H - 1);
                size_t J = I + 1;
                while (J < E && K[J] >> Below == Code >> Below) ++J;
                Changed += J - I;
                if (!Build(L0 + Top + 1, I, J, F.R.Blk, true, F.Kid[Oct])) F.NOcc &= ~Bit;
                else F.Created |= Bit;
                I = J;
                break;
            }
            const NodeRef C{F.First.Blk, F.First.Slot + PopCount(NonLeafMask(F.W) & (Bit - 1u))};
            if (FreeChain(C, H - 1, Code)) // the octant held the voxel alone
            {
                F.NOcc &= ~Bit;
                ++Changed;
                ++I;
                break;
            }
            OpenAt(Frames[++Top], C, Bit);
        }
    }
    for (; Top > 0; --Top)
        if (CloseAt(Frames[Top], false)) Frames[Top - 1].NOcc &= ~Frames[Top].Bit;
    Seen += E - B;
    if (Share) Share->Seen.fetch_add(E - B, std::memory_order_relaxed);
    return CloseAt(Frames[0], true);
}

uint64_t DropLimit(const EditState& E)
{
    if (!(E.CompactWaste >= 0)) return ~uint64_t(0);
    const double Limit = std::max(4096.0, E.CompactWaste * double(int64_t(E.Used)));
    if (!(Limit < 1e18)) return ~uint64_t(0);
    uint64_t Q = uint64_t(Limit) > E.Waste ? uint64_t(Limit) - E.Waste : 0u;
    while (!OverWaste(E, E.Waste + Q)) ++Q; // the first count over the limit (a step or two)
    return Q;
}

namespace {

// The node slots the delete of the voxel of Code alone frees: the chain of nodes with one
// occupied octant each that ends in it (as FreeChain frees it; never the root); 0 where the voxel
// is empty or part of a coarse leaf.
uint64_t ChainSlots(const sbr_svo& S, uint64_t Code)
{
    uint64_t Chain = 0; // the nodes that end the path so far with one occupied octant (below the root)
    NodeRef R = S.Root;
    for (uint32_t L = 0;; ++L)
    {
        const uint32_t H = S.MaxDepth - L, W = S.Node(R), Bit = 1u << (uint32_t(Code >> (3 * (H - 1))) & 7u);
        if (!(OccupiedMask(W) & Bit)) return 0;
        Chain = L > 0 && OccupiedMask(W) == Bit ? Chain + 1 : 0;
        if (LeafMask(W) & Bit) return H == 1 ? Chain : 0;
        const NodeRef C = S.FirstChildOf(R, W);
        R = NodeRef{C.Blk, C.Slot + PopCount(NonLeafMask(W) & (Bit - 1u))};
    }
}

} // namespace

void CompactForDelete(Transaction& T, uint64_t Dropped, uint32_t Workers)
{
    T.E.Waste += Dropped + T.QueuedSlots();
    try
    {
        CompactScene(T.S, nullptr, Workers);
    }
    catch (...)
    {
        throw CompactFailed{};
    }
    auto Drop = [](EditState& E) {
        E.Frees.clear();
        E.Log.clear();
        E.Snaps.clear();
    };
    Drop(T.E);
    for (size_t I = 0; I < T.PartCount; ++I) Drop(*T.Parts[I]);
}

} // namespace batchwalk
} // namespace sbr

namespace sbr {

using namespace batchwalk;

bool DeleteCompacts(sbr_svo& S, const uint64_t* Keys, size_t N)
{
    const size_t Step = std::max<size_t>(64, N / 1024);
    if (N < 256 * Step) return false;
    const uint64_t Limit = DropLimit(GetEditState(S));
    if (Limit == ~uint64_t(0)) return false;
    uint64_t Slots = 0, Samples = 0;
    for (size_t I = Step / 2; I < N; I += Step, ++Samples) Slots += ChainSlots(S, Keys[I]);
    return double(Slots) * double(N) >= 1.05 * double(Limit) * double(Samples);
}

uint64_t BatchDeleteGeometry(Transaction& T, const uint64_t* Keys, size_t N, bool Drop)
{
    if (!N) return 0;
    // A delete queues about three runs an entry (the voxel's chain, its array, a far slot): one
    // reservation instead of a doubling that copies (and first touches) the queue again and again.
    // (A walk that drops touches only the start of it; one that walks again after a failed
    // compaction finds the capacity there.)
    T.E.Frees.reserve(T.E.Frees.size() + 3 * N);
    GeometryWalk Wk{T, Keys, T.S.MaxDepth};
    if (Drop) Wk.DropAt = Wk.NextCheck = DropLimit(T.E);
    Wk.Expect = N;
    Wk.Delete(T.S.Root, 0, 0, N, true);
    if (Wk.Drop) CompactForDelete(T, Wk.Dropped, 1);
    return Wk.Changed;
}

} // namespace sbr
