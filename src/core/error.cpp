// Thread-local error messages and result names.
#include "core/error.h"
#include "core/scene.h"

#include <cstdarg>
#include <cstdio>
#include <cstring>

namespace {
thread_local char gLastError[512] = "";
}

namespace sbr {

sbr_result Fail(sbr_result Code, const char* Fmt, ...)
{
    // Formatted into a local buffer first: callers wrap the last message in a new one
    // (Fail(R, "%s: %s", Fn, SBR_GetLastError())), so an argument may point into gLastError.
    char Message[sizeof(gLastError)];
    va_list Args;
    va_start(Args, Fmt);
    std::vsnprintf(Message, sizeof(Message), Fmt, Args);
    va_end(Args);
    std::memcpy(gLastError, Message, sizeof(gLastError));
    return Code;
}

void ClearError() { gLastError[0] = '\0'; }

const char* WithoutPrefix(const char* Message, const char* Function)
{
    const size_t N = std::strlen(Function);
    if (std::strncmp(Message, Function, N) == 0 && Message[N] == ':' && Message[N + 1] == ' ') return Message + N + 2;
    return Message;
}

} // namespace sbr

extern "C" {

SBR_API const char* SBR_GetLastError(void) { return gLastError; }

SBR_API const char* SBR_ResultString(sbr_result Result)
{
    // Switch on the integer: a C caller may pass any value, and loading an out-of-range value
    // through the enum type is undefined in C++ (UBSan's enum check).
    int Value;
    std::memcpy(&Value, &Result, sizeof Value);
    switch (Value)
    {
    case SBR_OK: return "SBR_OK";
    case SBR_ERROR_INVALID_ARGUMENT: return "SBR_ERROR_INVALID_ARGUMENT";
    case SBR_ERROR_NULL_POINTER: return "SBR_ERROR_NULL_POINTER";
    case SBR_ERROR_OUT_OF_MEMORY: return "SBR_ERROR_OUT_OF_MEMORY";
    case SBR_ERROR_OUT_OF_RANGE: return "SBR_ERROR_OUT_OF_RANGE";
    case SBR_ERROR_IO: return "SBR_ERROR_IO";
    case SBR_ERROR_CORRUPT: return "SBR_ERROR_CORRUPT";
    case SBR_ERROR_UNSUPPORTED: return "SBR_ERROR_UNSUPPORTED";
    case SBR_ERROR_CANCELLED: return "SBR_ERROR_CANCELLED";
    case SBR_ERROR_INTERNAL: return "SBR_ERROR_INTERNAL";
    }
    return "SBR_ERROR_UNKNOWN";
}

SBR_API uint32_t SBR_GetVersion(void) { return SABRE_VERSION; }

} // extern "C"
