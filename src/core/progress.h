// Progress reporting and cancellation for long calls (builds, imports, loads).
#pragma once

#include "core/error.h"

namespace sbr {

// A client's progress callback (sbr_progress_fn) for one long call. Only the calling thread
// reports (worker 0 of ParallelFor), so calls are serialised and, with Report skipping anything
// not past the last fraction, never decrease. A request to stop throws Cancelled, which
// ParallelFor hands back to the caller after the other workers finish their current task, and
// RunCancellable turns into SBR_ERROR_CANCELLED.
struct Cancelled
{
};

struct ProgressReporter
{
    sbr_progress_fn Fn = nullptr;
    void* UserData = nullptr;
    double Last = -1;

    // Report Fraction if it is past the last one; throws Cancelled when the client asks to stop.
    void Report(double Fraction)
    {
        if (!Fn || Fraction <= Last) return;
        Last = Fraction;
        if (Fn(Fraction, UserData)) throw Cancelled{};
    }
};

// Runs Body (which reports through P, and must leave nothing behind when Cancelled unwinds it),
// then reports 1.0, whose answer is ignored: the work is done, too late to cancel.
template <typename F>
sbr_result RunCancellable(const char* Function, ProgressReporter& P, F&& Body)
{
    try
    {
        Body();
    }
    catch (const Cancelled&)
    {
        return Fail(SBR_ERROR_CANCELLED, "%s: cancelled by the progress callback at %.3f", Function, P.Last);
    }
    if (P.Fn) P.Fn(1.0, P.UserData);
    return SBR_OK;
}

} // namespace sbr
