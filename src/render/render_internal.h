// Internal entry points of the GPU renderer for white-box tests.
#pragma once

#include "sabre/sabre.h"

namespace sbr {
namespace gl {
// Compiles Source as a compute shader on Rd's context, as the kernel is compiled (the same error
// reporting), then deletes it.
sbr_result CompileComputeForTest(sbr_render_data* Rd, const char* Source);
} // namespace gl
} // namespace sbr
