// Attribute weights: Block::Weight holds, for every stored node of a scene with attributes, the
// voxels below it, so that an edit re-summarises a node's attributes (count-weighted means) from
// its children alone. The build does not store them; a scene's first attribute edit fills them.
// (The blocks' rank directories stay: edits keep them, edit/group_records.h.)
#include "core/parallel.h"
#include "edit/edit.h"

namespace sbr {

namespace {

// Fills the weights of the subtree at R (of level Level); with Split > Level, the nodes of level
// Split already have theirs (only the levels above them are summed).
float FillWeights(sbr_svo& S, NodeRef R, uint32_t Level, uint32_t Split = ~0u)
{
    if (Level == Split) return S.Blocks[R.Blk]->Weight[R.Slot];
    uint32_t W = S.Node(R);
    uint32_t H = S.MaxDepth - Level - 1;
    float Sum = float(PopCount(LeafMask(W))) * OctantVoxels(H);
    if (NonLeafMask(W))
    {
        NodeRef C = S.FirstChild(R);
        for (uint32_t I = 0, K = PopCount(NonLeafMask(W)); I < K; ++I)
            Sum += FillWeights(S, NodeRef{C.Blk, C.Slot + I}, Level + 1, Split);
    }
    S.Blocks[R.Blk]->Weight[R.Slot] = Sum;
    return Sum;
}

// The stored nodes of level L below R (of level Level) into Out (room for 8^(L - Level)).
void NodesAt(const sbr_svo& S, NodeRef R, uint32_t Level, uint32_t L, NodeRef* Out, size_t& N)
{
    if (Level == L)
    {
        Out[N++] = R;
        return;
    }
    const uint32_t W = S.Node(R);
    if (!NonLeafMask(W)) return;
    const NodeRef C = S.FirstChild(R);
    for (uint32_t I = 0, K = PopCount(NonLeafMask(W)); I < K; ++I) NodesAt(S, NodeRef{C.Blk, C.Slot + I}, Level + 1, L, Out, N);
}
} // namespace

void EnsureWeights(sbr_svo& S, EditState& E)
{
    if (!S.HasRecords() || E.Weights) return;
    try
    {
        for (Block* B : S.Blocks) B->Weight.resize(B->NextFreeSlot);
    }
    catch (...)
    {
        for (Block* B : S.Blocks) Vec<float>(HookAllocator<float>(&S.Mem)).swap(B->Weight);
        throw;
    }
    // The first attribute edit of a scene waits for this: on a large tree the subtrees of level 3
    // (up to 512) go to worker threads, and the levels above them are summed after.
    constexpr uint32_t kSplit = 3;
    const uint32_t Threads = ThreadCount(0);
    if (Threads > 1 && S.MaxDepth > kSplit + 1 && E.Used > (uint64_t(1) << 18))
    {
        NodeRef Tasks[1u << (3 * kSplit)];
        size_t N = 0;
        NodesAt(S, S.Root, 0, kSplit, Tasks, N);
        ParallelFor(N, Threads, [&](size_t I, uint32_t) { FillWeights(S, Tasks[I], kSplit); });
        FillWeights(S, S.Root, 0, kSplit);
    }
    else
        FillWeights(S, S.Root, 0);
    E.Weights = true;
}

} // namespace sbr
