// The world GPU API in a build without OpenGL (CMake SABRE_WITH_GL=OFF): every call fails with
// SBR_ERROR_UNSUPPORTED, so programs link and run the same either way.
#include "render/none/no_gl.h"

using sbr::nogl::Refuse;

extern "C" {

SBR_API sbr_result SBR_CreateWorldRenderData(const sbr_world*, const sbr_world_render_options*, sbr_world_render_data** Out)
{
    if (Out) *Out = nullptr;
    return Refuse("SBR_CreateWorldRenderData");
}
SBR_API void SBR_DestroyWorldRenderData(sbr_world_render_data*) {}
SBR_API sbr_result SBR_SetWorldRenderShader(sbr_world_render_data*, const char*) { return Refuse("SBR_SetWorldRenderShader"); }
SBR_API sbr_result SBR_UpdateWorldRenderData(sbr_world_render_data*, const sbr_world*, uint32_t, sbr_world_gpu_stats* Out)
{
    if (Out) *Out = sbr_world_gpu_stats{};
    return Refuse("SBR_UpdateWorldRenderData");
}
SBR_API sbr_result SBR_GetWorldRenderDataStats(const sbr_world_render_data*, sbr_world_gpu_stats* Out)
{
    if (Out) *Out = sbr_world_gpu_stats{};
    return Refuse("SBR_GetWorldRenderDataStats");
}
SBR_API sbr_result SBR_DrawWorld(sbr_world_render_data*, const sbr_world*, const sbr_world_camera*, const sbr_render_options*,
                                 const sbr_gpu_target*, sbr_world_frame_stats* Out)
{
    if (Out) *Out = sbr_world_frame_stats{};
    return Refuse("SBR_DrawWorld");
}
SBR_API sbr_result SBR_RenderWorldGPU(const sbr_world*, const sbr_world_camera*, const sbr_render_options*, uint8_t*, float*,
                                      sbr_gpu_frame_stats* Out)
{
    if (Out) *Out = sbr_gpu_frame_stats{};
    return Refuse("SBR_RenderWorldGPU");
}

} // extern "C"
