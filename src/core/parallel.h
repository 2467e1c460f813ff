// The one thread policy of the library: how many workers a call gets (ThreadCount) and how work is
// spread over them (ParallelFor). Every multi-threaded pass goes through these two, so a call's
// Threads option means the same everywhere and never exceeds SBR_MAX_THREADS.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace sbr {

// Workers for a call's Threads option: 0 means all hardware threads; at most SBR_MAX_THREADS.
uint32_t ThreadCount(uint32_t Requested);

// Runs Fn(Index, Worker) for every Index in [0, Count) on at most Threads workers (the calling
// thread is worker 0). Tasks are handed out one at a time in increasing order. The first exception
// stops the hand-out; the workers finish their current task and it is rethrown to the caller.
// When no more threads can be started, the ones running (at least the caller) do the work.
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

// Long-lived workers for work that outlives one call (a streamed world's generation): Start runs
// Fn(Worker) on up to Count new threads, each until Fn returns; Join waits for all of them. The
// caller owns the stop condition (Fn returns when told to). Returns the threads started, which is
// fewer than Count when the system refuses more (ThreadCount bounds Count as for every pass).
class WorkerThreads
{
public:
    WorkerThreads() = default;
    WorkerThreads(const WorkerThreads&) = delete;
    WorkerThreads& operator=(const WorkerThreads&) = delete;
    ~WorkerThreads() { Join(); }
    uint32_t Start(uint32_t Count, const std::function<void(uint32_t)>& Fn)
    {
        const uint32_t N = ThreadCount(Count);
        for (uint32_t I = 0; I < N; ++I)
        {
            try
            {
                Pool_.emplace_back(Fn, I);
            }
            catch (...)
            {
                break;
            }
        }
        return uint32_t(Pool_.size());
    }
    void Join()
    {
        for (auto& Th : Pool_)
            if (Th.joinable()) Th.join();
        Pool_.clear();
    }
    uint32_t Size() const { return uint32_t(Pool_.size()); }

private:
    std::vector<std::thread> Pool_;
};

} // namespace sbr
