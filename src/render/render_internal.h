// Internal entry points of the GPU renderer for white-box tests.
#pragma once

#include "sabre/sabre.h"

#include <cstdint>

namespace sbr {
namespace gl {
// Compiles Source as a compute shader on Rd's context, as the kernel is compiled (the same error
// reporting), then deletes it.
sbr_result CompileComputeForTest(sbr_render_data* Rd, const char* Source);
// Runs a test kernel over Rd's scene buffers (bound as for a frame): Body is compiled after the
// kernel's configuration, svo_layout.h, svo_gpu.glsl, traverse.h and shading.h (in raycast.comp's
// place), declares layout(local_size_x = 64) and writes a buffer of OutWords words at binding
// SBR_BIND_TEST (zeroed first); it is dispatched over ceil(Invocations / 64) work groups and
// the buffer read back into Out.
sbr_result RunKernelForTest(sbr_render_data* Rd, const char* Body, uint32_t Invocations, uint32_t OutWords, uint32_t* Out);
} // namespace gl
} // namespace sbr
