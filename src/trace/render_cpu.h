// Internal entry to the CPU renderer (for tests): SBR_RenderImageCPU with the beam start switched
// on or off, and optionally every pixel's primary hit (W x H, row 0 at the top).
#ifndef SBR_SVO_RENDER_CPU_H
#define SBR_SVO_RENDER_CPU_H

#include "trace/traverse.h"

namespace sbr {

sbr_result RenderImageCPU(const sbr_svo* Scene, const sbr_view_data* View, const sbr_render_options* Options,
                          uint8_t* OutRGBA, float* OutDepth, sbr_render_stats* OutStats, bool Beam, sbr_tr_hit* OutHits);

} // namespace sbr

#endif
