find_path(SABRE_CLI11_INCLUDE_DIR CLI/CLI.hpp DOC "Directory holding CLI/CLI.hpp (Debian: libcli11-dev)")
if(NOT SABRE_CLI11_INCLUDE_DIR)
  message(FATAL_ERROR "CLI/CLI.hpp not found: install libcli11-dev (./scripts/deps.sh), "
                      "set SABRE_CLI11_INCLUDE_DIR, or configure with -DSABRE_BUILD_TOOLS=OFF.")
endif()

# The `sabre` command line; uses only the public API, through the shared library.
add_executable(sabre_cli sabre_cli.cpp cli_scene.cpp cli_render.cpp cli_edit.cpp cli_convert.cpp cli_world.cpp)
sabre_target_defaults(sabre_cli)
target_include_directories(sabre_cli SYSTEM PRIVATE "${SABRE_CLI11_INCLUDE_DIR}")
target_link_libraries(sabre_cli PRIVATE sabre::sabre)
target_compile_features(sabre_cli PRIVATE cxx_std_17)
# `sabre voxelize` and `sabre render IN.glb` use the mesh importer where the library has one.
file(STRINGS "${PROJECT_SOURCE_DIR}/include/sabre/sabre.h" _sabre_glb REGEX "SBR_ImportGLBFile\\(")
if(_sabre_glb)
  target_compile_definitions(sabre_cli PRIVATE SABRE_HAVE_GLB_IMPORT=1)
endif()
set_target_properties(sabre_cli PROPERTIES
  OUTPUT_NAME sabre
  CXX_EXTENSIONS OFF
  RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}"
  INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")

if(SABRE_INSTALL)
  install(TARGETS sabre_cli RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}" COMPONENT sabre_runtime)
endif()
