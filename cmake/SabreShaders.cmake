# The GLSL sources become C++ strings at build time (cmake/EmbedShaders.cmake); the generated file
# lives in the build folder and is never committed. The node layout, the traversal and the shading
# are C++ headers that the kernels paste in, so they are embedded too.
#   sabre_embed_shaders(<out-var>)  sets <out-var> to the generated .cpp and defines the target
#                                   sabre_shaders that produces it.
function(sabre_embed_shaders out_var)
  set(_root "${PROJECT_SOURCE_DIR}")
  set(_files
    "${_root}/src/core/svo_layout.h"
    "${_root}/src/trace/traverse.h"
    "${_root}/src/trace/shading.h"
    "${_root}/shaders/svo_gpu.glsl"
    "${_root}/shaders/pixel_common.glsl"
    "${_root}/shaders/raycast.comp"
    "${_root}/shaders/world_raycast.comp"
    "${_root}/shaders/beam.comp"
    "${_root}/shaders/depth_grey.comp"
    "${_root}/shaders/present.vert"
    "${_root}/shaders/present.frag")
  set(_symbols kSvoLayoutH kTraverseH kShadingH kSvoGpuGlsl kPixelCommonGlsl kRaycastComp kWorldRaycastComp kBeamComp kDepthGreyComp kPresentVert kPresentFrag)
  set(_out "${PROJECT_BINARY_DIR}/generated/sabre_shaders.cpp")
  # Lists travel to the script with '|' separators (a ';' would split the command line).
  string(JOIN "|" _files_arg ${_files})
  string(JOIN "|" _symbols_arg ${_symbols})
  add_custom_command(
    OUTPUT "${_out}"
    COMMAND "${CMAKE_COMMAND}" "-DOUT=${_out}" "-DFILES_ARG=${_files_arg}" "-DSYMBOLS_ARG=${_symbols_arg}"
            -P "${_root}/cmake/EmbedShaders.cmake"
    DEPENDS ${_files} "${_root}/cmake/EmbedShaders.cmake"
    COMMENT "Embedding the GLSL shaders"
    VERBATIM)
  add_custom_target(sabre_shaders DEPENDS "${_out}")
  set(${out_var} "${_out}" PARENT_SCOPE)
endfunction()
