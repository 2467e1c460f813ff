// The world's workers: their loop (retired scenes first, then the next job off the queue), the
// retired scenes the main thread hands them to destroy, and stopping them.
#include "world/world.h"

#include "core/scene.h"

#include <vector>

namespace sbr {
namespace world {

void Retire(sbr_world& W, sbr_svo* Scene)
{
    if (!Scene) return;
    {
        std::lock_guard<std::mutex> G(W.Lock);
        if (!W.Hold && !W.Stop)
        {
            W.Retired.push_back(Scene);
            W.WorkReady.notify_one();
            return;
        }
    }
    SBR_DestroyScene(Scene);
}

bool DestroyRetired(sbr_world& W)
{
    std::vector<sbr_svo*> Take;
    {
        std::lock_guard<std::mutex> G(W.Lock);
        Take.swap(W.Retired);
    }
    for (sbr_svo* S : Take) SBR_DestroyScene(S);
    return !Take.empty();
}

void StartWorkers(sbr_world& W)
{
    W.Workers.Start(W.Desc.Workers, [&W](uint32_t) {
        std::unique_lock<std::mutex> G(W.Lock);
        while (!W.Stop)
        {
            // Retired scenes first (a settle waits for these too, and then sees the budget as they
            // leave it).
            if (!W.Retired.empty() && !W.Hold)
            {
                std::vector<sbr_svo*> Take;
                Take.swap(W.Retired);
                ++W.Reaping;
                G.unlock();
                for (sbr_svo* S : Take) SBR_DestroyScene(S);
                G.lock();
                --W.Reaping;
                W.WorkDone.notify_all();
                continue;
            }
            if (W.Pending.empty() || W.Hold)
            {
                W.WorkReady.wait(G);
                continue;
            }
            Job J = W.Pending.back();
            W.Pending.pop_back();
            ++W.Running;
            W.RunningKeys.push_back(J.Key);
            G.unlock();
            JobResult R = RunJob(W, J);
            G.lock();
            --W.Running;
            for (size_t I = 0; I < W.RunningKeys.size(); ++I)
                if (SameTile(W.RunningKeys[I], J.Key))
                {
                    W.RunningKeys.erase(W.RunningKeys.begin() + ptrdiff_t(I));
                    break;
                }
            W.Done.push_back(std::move(R));
            W.WorkDone.notify_all();
        }
    });
}

void StopWorkers(sbr_world& W)
{
    {
        std::lock_guard<std::mutex> G(W.Lock);
        W.Stop = true;
        W.Pending.clear();
        W.WorkReady.notify_all();
    }
    W.Workers.Join();
    DestroyRetired(W);
    for (JobResult& R : W.Done) SBR_DestroyScene(R.Scene);
    W.Done.clear();
}

} // namespace world
} // namespace sbr
