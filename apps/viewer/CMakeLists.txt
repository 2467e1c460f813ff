# sabre_viewer: a GLFW window with an OpenGL 4.5 core context, Dear ImGui (Debian's libimgui-dev:
# libimgui.a with the glfw and opengl3 backends) and the library's GPU renderer. Public API only.
find_package(glfw3 3.3 QUIET)                                  # Debian: libglfw3-dev
find_path(SABRE_IMGUI_INCLUDE_DIR imgui.h PATH_SUFFIXES imgui)  # Debian: libimgui-dev
find_library(SABRE_IMGUI_LIBRARY NAMES imgui)
find_library(SABRE_STB_LIBRARY NAMES stb)                       # stb_truetype for imgui's fonts
find_path(SABRE_CLI11_VIEWER_INCLUDE_DIR CLI/CLI.hpp)
if(NOT glfw3_FOUND OR NOT SABRE_IMGUI_INCLUDE_DIR OR NOT SABRE_IMGUI_LIBRARY OR NOT SABRE_STB_LIBRARY
   OR NOT SABRE_CLI11_VIEWER_INCLUDE_DIR OR NOT SABRE_WITH_GL)
  message(STATUS "sabre: the viewer is not built (needs SABRE_WITH_GL, libglfw3-dev, libimgui-dev, libstb-dev, "
                 "libcli11-dev: ./scripts/deps.sh)")
  set(SABRE_VIEWER_BUILT OFF PARENT_SCOPE)
  return()
endif()

add_executable(sabre_viewer main.cpp viewer.cpp viewer_input.cpp viewer_ui.cpp viewer_script.cpp viewer_world.cpp viewer_palette.cpp
  scene_loader.cpp edits.cpp materials.cpp script.cpp)
sabre_target_defaults(sabre_viewer)
target_compile_features(sabre_viewer PRIVATE cxx_std_17)
target_include_directories(sabre_viewer SYSTEM PRIVATE "${SABRE_IMGUI_INCLUDE_DIR}" "${SABRE_GL_INCLUDE_DIR}"
  "${SABRE_CLI11_VIEWER_INCLUDE_DIR}")
target_link_libraries(sabre_viewer PRIVATE sabre::sabre glfw "${SABRE_IMGUI_LIBRARY}" "${SABRE_STB_LIBRARY}"
  Threads::Threads ${CMAKE_DL_LIBS})
# The bundled bunny: found next to the executable (build tree: assets/, installed: ../share/sabre),
# or in the source tree.
target_compile_definitions(sabre_viewer PRIVATE SABRE_VIEWER_SOURCE_ASSETS="${PROJECT_SOURCE_DIR}/assets")
set_target_properties(sabre_viewer PROPERTIES
  CXX_EXTENSIONS OFF
  RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}"
  INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
set(SABRE_VIEWER_BUILT ON PARENT_SCOPE)

if(SABRE_INSTALL)
  install(TARGETS sabre_viewer RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}" COMPONENT sabre_runtime)
  install(FILES "${PROJECT_SOURCE_DIR}/assets/bunny.glb" "${PROJECT_SOURCE_DIR}/assets/SOURCES.md"
          DESTINATION "${CMAKE_INSTALL_DATADIR}/sabre" COMPONENT sabre_runtime)
endif()
