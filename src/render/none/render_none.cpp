// The GPU rendering API in a build without OpenGL (CMake SABRE_WITH_GL=OFF): every call fails
// with SBR_ERROR_UNSUPPORTED, so programs link and run the same either way.
#include "render/none/no_gl.h"
#include "core/scene.h"

using sbr::nogl::Refuse;

extern "C" {

SBR_API sbr_result SBR_CreateRenderData(const sbr_svo*, const sbr_render_data_options*, sbr_render_data** Out)
{
    if (Out) *Out = nullptr;
    return Refuse("SBR_CreateRenderData");
}
SBR_API void SBR_DestroyRenderData(sbr_render_data*) {}
SBR_API sbr_result SBR_SetRenderShader(sbr_render_data*, const char*)
{
    return Refuse("SBR_SetRenderShader");
}
SBR_API sbr_result SBR_UpdateRenderData(sbr_render_data*, const sbr_svo*, const uint32_t*, size_t, sbr_gpu_update_stats*)
{
    return Refuse("SBR_UpdateRenderData");
}

SBR_API sbr_result SBR_UpdateRenderDataRanges(sbr_render_data*, const sbr_svo*, const sbr_block_change*, size_t, uint32_t,
                                              sbr_gpu_update_stats*)
{
    return Refuse("SBR_UpdateRenderDataRanges");
}
SBR_API sbr_result SBR_UpdateRenderDataBlockRanges(sbr_render_data*, const sbr_svo*, const sbr_block_range*, size_t, uint32_t,
                                                   sbr_gpu_update_stats*)
{
    return Refuse("SBR_UpdateRenderDataBlockRanges");
}
SBR_API sbr_result SBR_DrawRenderData(sbr_render_data*, const sbr_view_data*, const sbr_render_options*, const sbr_gpu_target*,
                                      sbr_gpu_frame_stats*)
{
    return Refuse("SBR_DrawRenderData");
}
SBR_API sbr_result SBR_GetRenderDataInfo(const sbr_render_data*, sbr_render_data_info*)
{
    return Refuse("SBR_GetRenderDataInfo");
}
SBR_API sbr_result SBR_RenderImageGPU(const sbr_svo*, const sbr_view_data*, const sbr_render_options*, uint8_t*, float*,
                                      sbr_gpu_frame_stats*)
{
    return Refuse("SBR_RenderImageGPU");
}

} // extern "C"
