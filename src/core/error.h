// The library's error channel: a thread-local last error (Fail, ClearError) and Guard, which every
// C entry point runs its body in so that no exception crosses the C API.
#pragma once

#include "sabre/sabre.h"

#include <exception>
#include <new>

namespace sbr {

// Records Message as this thread's last error and returns Code.
sbr_result Fail(sbr_result Code, const char* Fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
void ClearError();

// Message without a leading "Function: ", for wrapping a message in one that names Function already
// (the library's messages start with the name of the entry point that failed).
const char* WithoutPrefix(const char* Message, const char* Function);

// Runs Fn (returning sbr_result), mapping exceptions to result codes. Every C entry point uses it.
template <typename F>
sbr_result Guard(const char* Function, F&& Fn) noexcept
{
    try
    {
        ClearError();
        return Fn();
    }
    catch (const std::bad_alloc&)
    {
        return Fail(SBR_ERROR_OUT_OF_MEMORY, "%s: out of memory", Function);
    }
    catch (const std::exception& E)
    {
        return Fail(SBR_ERROR_INTERNAL, "%s: internal error: %s", Function, E.what());
    }
    catch (...)
    {
        return Fail(SBR_ERROR_INTERNAL, "%s: internal error", Function);
    }
}

} // namespace sbr
