find_package(GTest REQUIRED) # Debian: libgtest-dev
include(SabreTest)

file(MAKE_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}/output")

# ---- one GoogleTest executable per module (each also built as <name>_tiny) ----------------
sabre_add_test(svo SOURCES svo_test.cpp LABELS unit)
sabre_add_test(raycast SOURCES raycast_test.cpp LABELS unit)
sabre_add_test(render SOURCES render_test.cpp LABELS unit)
sabre_add_test(errors SOURCES errors_test.cpp LABELS unit)
sabre_add_test(import SOURCES import_test.cpp LABELS unit)
# The shared test meshes (../shared/data/meshes next to the repository; tests skip without them).
foreach(_t import import_tiny)
  target_compile_definitions(${_t} PRIVATE SABRE_MESH_DIR="${PROJECT_SOURCE_DIR}/../shared/data/meshes")
endforeach()
sabre_add_test(edit SOURCES edit_test.cpp LABELS unit)
sabre_add_test(batch SOURCES batch_test.cpp LABELS unit)
sabre_add_test(region SOURCES region_test.cpp LABELS unit) # SBR_CopyRegion, SBR_PasteRegion
sabre_add_test(edit_slow SOURCES edit_slow_test.cpp LABELS slow)
sabre_add_test(voxels SOURCES voxels_test.cpp LABELS unit)
sabre_add_test(io SOURCES io_test.cpp LABELS unit)
sabre_add_test(tile_store SOURCES tile_store_test.cpp LABELS unit)
# `sabre world` as a real process (default build only; the render's depth frame through w8_check).
sabre_add_test(world_cli SOURCES world_cli_test.cpp LABELS unit)
if(SABRE_BUILD_TOOLS)
  target_compile_definitions(world_cli PRIVATE "SABRE_CLI=\"$<TARGET_FILE:sabre_cli>\"")
  add_dependencies(world_cli sabre_cli)
  if(SABRE_BUILD_BENCH)
    target_compile_definitions(world_cli PRIVATE "SABRE_W8_CHECK=\"$<TARGET_FILE:w8_check>\"")
    add_dependencies(world_cli w8_check)
  endif()
endif()
# W8's independent checker (bench/w8_check) on synthetic dumps written from the formula. Neither
# links the library, so there is no _tiny variant.
if(SABRE_BUILD_BENCH)
  add_executable(w8_checker w8_checker_test.cpp)
  sabre_target_defaults(w8_checker)
  target_compile_features(w8_checker PRIVATE cxx_std_17)
  target_compile_definitions(w8_checker PRIVATE "SABRE_W8_CHECK=\"$<TARGET_FILE:w8_check>\""
    SABRE_TEST_OUTPUT_DIR="${CMAKE_CURRENT_BINARY_DIR}/output")
  target_link_libraries(w8_checker PRIVATE GTest::gtest GTest::gtest_main)
  add_dependencies(w8_checker w8_check)
  gtest_discover_tests(w8_checker TEST_PREFIX "w8_checker." DISCOVERY_MODE PRE_TEST
    WORKING_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}" PROPERTIES LABELS unit)
endif()
set(SABRE_MESH_DIR "${PROJECT_SOURCE_DIR}/../shared/data/meshes" CACHE PATH "The shared test meshes (bunny_lowres.glb, ...)")
if(SABRE_BUILD_TOOLS)
  # The command-line tests run the real `sabre` binary (only in the default build, not io_tiny).
  target_compile_definitions(io PRIVATE "SABRE_CLI=\"$<TARGET_FILE:sabre_cli>\""
    "SABRE_MESH_DIR=\"${SABRE_MESH_DIR}\"")
  add_dependencies(io sabre_cli)
endif()

# Channel tables (docs/design/attributes.md, 2.1): declaration checks, reductions, binary16.
sabre_add_test(channel SOURCES channel_test.cpp LABELS unit)
# Scenes with user channels (design step 2b): builds against a dense reference, queries, refusals.
sabre_add_test(channel_scene SOURCES channel_scene_test.cpp LABELS unit)
sabre_add_test(channel_edit SOURCES channel_edit_test.cpp LABELS unit) # edits of scenes with user channels
# The material palette and the shading hooks (design 2.9, 2.10): palette calls, palette shading and
# the CPU shading callback against per-pixel references.
sabre_add_test(palette SOURCES palette_test.cpp LABELS unit)
# The importers' "material" channel (design step 7): glTF materials against an area reference,
# .vox colour indices and palette round trip, refusals.
sabre_add_test(material SOURCES material_test.cpp LABELS unit)
# Old files load: the committed version 1 files in tests/data (v1_fixtures.h) against today's build.
# make_v1_fixtures[_tiny] DIR is the program that wrote them (run it only to add a fixture).
sabre_add_test(v1_files SOURCES v1_files_test.cpp LABELS unit)
sabre_add_test(scene_v2 SOURCES scene_v2_test.cpp LABELS unit) # scene files version 2: channels round trip, forged tables
foreach(_v "" _tiny)
  add_executable(make_v1_fixtures${_v} make_v1_fixtures.cpp)
  sabre_target_defaults(make_v1_fixtures${_v})
  target_compile_features(make_v1_fixtures${_v} PRIVATE cxx_std_17)
  target_compile_definitions(make_v1_fixtures${_v} PRIVATE "SABRE_FIXTURE_SUFFIX=\"${_v}\"")
endforeach()
target_link_libraries(make_v1_fixtures PRIVATE sabre_static)
target_link_libraries(make_v1_fixtures_tiny PRIVATE sabre_tiny)

# Framing: occupied bounds, SBR_FrameView, and `sabre render`'s default camera (default build only).
sabre_add_test(frame SOURCES frame_test.cpp LABELS unit)
if(SABRE_BUILD_TOOLS)
  target_compile_definitions(frame PRIVATE "SABRE_CLI=\"$<TARGET_FILE:sabre_cli>\"")
  add_dependencies(frame sabre_cli)
endif()
# The colour convention end to end: the library's renders and the `sabre` tool (colour_tiny: the
# library part only).
sabre_add_test(colour SOURCES colour_test.cpp LABELS unit)
if(SABRE_BUILD_TOOLS)
  target_compile_definitions(colour PRIVATE "SABRE_CLI=\"$<TARGET_FILE:sabre_cli>\"")
  add_dependencies(colour sabre_cli)
endif()

# ---- reliability (docs/RELIABILITY.md): fault injection, threads, soak -----------------------
sabre_add_test(faults SOURCES faults_test.cpp LABELS unit)
sabre_add_test(concurrency SOURCES concurrency_test.cpp LABELS unit)
sabre_add_test(soak SOURCES soak_test.cpp LABELS unit)           # 1 million edits
sabre_add_test(world SOURCES world_test.cpp LABELS unit)
sabre_add_test(world_store SOURCES world_store_test.cpp LABELS unit)
sabre_add_test(world_edit SOURCES world_edit_test.cpp LABELS unit)
sabre_add_test(world_channel SOURCES world_channel_test.cpp LABELS unit) # worlds with user channels
sabre_add_test(soak_long SOURCES soak_test.cpp LABELS slow)      # 10 million edits, by hand
# The GPU copy under fault injection (render data create and update): the same file, GPU tests only.
if(SABRE_WITH_GL)
  sabre_add_test(faults_gpu SOURCES faults_test.cpp LABELS gpu)
  foreach(_t faults_gpu faults_gpu_tiny)
    target_compile_definitions(${_t} PRIVATE SABRE_FAULTS_GPU=1)
  endforeach()
endif()
foreach(_t faults faults_tiny)
  target_compile_definitions(${_t} PRIVATE SABRE_FAULTS_MESH_DIR="${PROJECT_SOURCE_DIR}/../shared/data/meshes")
endforeach()
foreach(_t soak_long soak_long_tiny)
  target_compile_definitions(${_t} PRIVATE SABRE_SOAK_EDITS=10000000)
endforeach()

# Every fuzz target's saved crashes (fuzz/regressions/<target>/) replayed by an ordinary program,
# so they run in every build, the sanitizer stage included (scripts/ci_fuzz.sh keeps new ones).
file(GLOB _fuzz_targets CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/fuzz/fuzz_*.cpp")
foreach(_src IN LISTS _fuzz_targets)
  get_filename_component(_fuzz "${_src}" NAME_WE)
  add_executable(replay_${_fuzz} "${_src}" "${PROJECT_SOURCE_DIR}/fuzz/replay_main.cpp")
  sabre_target_defaults(replay_${_fuzz})
  target_compile_features(replay_${_fuzz} PRIVATE cxx_std_17)
  target_compile_definitions(replay_${_fuzz} PRIVATE SVO_ENTRIES_PER_BLOCK=${SABRE_ENTRIES_PER_BLOCK})
  target_include_directories(replay_${_fuzz} PRIVATE "${PROJECT_SOURCE_DIR}/src")
  target_link_libraries(replay_${_fuzz} PRIVATE sabre_static)
  add_test(NAME fuzz_replay_${_fuzz} COMMAND replay_${_fuzz} "${PROJECT_SOURCE_DIR}/fuzz/regressions/${_fuzz}")
  set_tests_properties(fuzz_replay_${_fuzz} PROPERTIES LABELS unit)
endforeach()

if(SABRE_WITH_GL)
  # The shaders through glslangValidator (no GPU); the renderer on the GPU, headless through EGL.
  sabre_add_test(render_shaders SOURCES render_shaders_test.cpp LABELS unit)
  sabre_add_test(render_gl SOURCES render_gl_test.cpp LABELS gpu)
  # Worlds on the GPU against the CPU world renderer (headless through EGL).
  sabre_add_test(world_gpu SOURCES world_gpu_test.cpp LABELS gpu)
  # A world's channels and palette on the GPU against the CPU world renderer.
  sabre_add_test(world_gpu_channel SOURCES world_gpu_channel_test.cpp LABELS gpu)
endif()

# ---- the public headers are C99 ---------------------------------------------------------
set(SABRE_C99_FLAGS -std=c99 -pedantic -Werror -Wall -Wextra)
# As a test of its own, so a header that stops being C99 shows up in ctest output by name.
add_test(NAME c99_headers
  COMMAND ${CMAKE_C_COMPILER} ${SABRE_C99_FLAGS} -fsyntax-only
          -I "${PROJECT_SOURCE_DIR}/include" "${CMAKE_CURRENT_SOURCE_DIR}/c99_headers.c")
# And linked against the shared library: the C ABI resolves and reports the header's version.
add_executable(c99_version c99_headers.c)
target_compile_options(c99_version PRIVATE ${SABRE_C99_FLAGS})
set_target_properties(c99_version PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_link_libraries(c99_version PRIVATE sabre)
add_test(NAME c99_version COMMAND c99_version)
set_tests_properties(c99_headers c99_version PROPERTIES LABELS unit)

# ---- the source rules (docs/ARCHITECTURE.md): which module includes which, and compiler builtins
# only in src/core/bits.h; the self-test proves the check reports each kind of break ------------
add_test(NAME source_rules
  COMMAND ${CMAKE_COMMAND} -D SABRE_SOURCE_DIR=${PROJECT_SOURCE_DIR} -P ${PROJECT_SOURCE_DIR}/cmake/CheckSourceRules.cmake)
add_test(NAME source_rules_selftest
  COMMAND ${CMAKE_COMMAND} -D SABRE_SOURCE_DIR=${PROJECT_SOURCE_DIR}
    -D WORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/source_rules_selftest
    -P ${CMAKE_CURRENT_SOURCE_DIR}/source_rules_selftest.cmake)
set_tests_properties(source_rules source_rules_selftest PROPERTIES LABELS unit)

# ---- a downstream project, via find_package after install and via add_subdirectory --------
foreach(_mode install subdirectory)
  add_test(NAME consumer_${_mode}
    COMMAND ${CMAKE_COMMAND}
      -D MODE=${_mode}
      -D SABRE_SOURCE_DIR=${PROJECT_SOURCE_DIR}
      -D SABRE_BINARY_DIR=${PROJECT_BINARY_DIR}
      -D CONSUMER_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
      -D WORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer_${_mode}
      -D CONFIG=$<CONFIG>
      -D GENERATOR=${CMAKE_GENERATOR}
      -D C_COMPILER=${CMAKE_C_COMPILER}
      -D CXX_COMPILER=${CMAKE_CXX_COMPILER}
      -D INSTALL_LIBDIR=${CMAKE_INSTALL_LIBDIR}
      -D ENTRIES_PER_BLOCK=${SABRE_ENTRIES_PER_BLOCK}
      -D SANITIZE=${SABRE_SANITIZE}
      -P ${PROJECT_SOURCE_DIR}/cmake/RunConsumerTest.cmake)
  set_tests_properties(consumer_${_mode} PROPERTIES LABELS unit TIMEOUT 600)
endforeach()

# c99_headers.c must include every public header: catch a new header nobody added there.
file(GLOB _public_headers CONFIGURE_DEPENDS RELATIVE "${PROJECT_SOURCE_DIR}/include"
     "${PROJECT_SOURCE_DIR}/include/sabre/*.h")
file(READ "${CMAKE_CURRENT_SOURCE_DIR}/c99_headers.c" _c99_source)
foreach(_h IN LISTS _public_headers)
  string(FIND "${_c99_source}" "#include <${_h}>" _at)
  if(_at EQUAL -1)
    message(FATAL_ERROR "tests/c99_headers.c must #include <${_h}> (every public header must compile as C99)")
  endif()
endforeach()

# ---- the viewer (apps/viewer) in a real window under Xvfb, on llvmpipe ----------------------
if(SABRE_VIEWER_BUILT)
  add_executable(viewer_test viewer_test.cpp)
  sabre_target_defaults(viewer_test)
  target_compile_features(viewer_test PRIVATE cxx_std_17)
  target_include_directories(viewer_test SYSTEM PRIVATE "${SABRE_STB_INCLUDE_DIR}")
  # Public API only, through the shared library the viewer uses (its saved scenes need the same
  # entries per block).
  target_link_libraries(viewer_test PRIVATE sabre GTest::gtest GTest::gtest_main "${SABRE_STB_LIBRARY}")
  target_compile_definitions(viewer_test PRIVATE "SABRE_VIEWER=\"$<TARGET_FILE:sabre_viewer>\""
    "SABRE_VIEWER_BUNNY=\"${PROJECT_SOURCE_DIR}/assets/bunny.glb\""
    "SABRE_VIEWER_TEST_OUT=\"${CMAKE_CURRENT_BINARY_DIR}/output\"")
  add_dependencies(viewer_test sabre_viewer)
  gtest_discover_tests(viewer_test TEST_PREFIX viewer_test. DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
    WORKING_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}" PROPERTIES LABELS gpu TIMEOUT 300)
endif()
