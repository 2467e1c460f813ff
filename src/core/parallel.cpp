#include "core/parallel.h"

#include "sabre/sabre.h"

namespace sbr {

uint32_t ThreadCount(uint32_t Requested)
{
    if (Requested) return std::min<uint32_t>(Requested, SBR_MAX_THREADS);
    return std::max(1u, std::min<uint32_t>(std::thread::hardware_concurrency(), SBR_MAX_THREADS));
}

} // namespace sbr
