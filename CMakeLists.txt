cmake_minimum_required(VERSION 3.25)

# The version lives in one place: the SABRE_VERSION_* macros of the public header.
file(STRINGS "${CMAKE_CURRENT_SOURCE_DIR}/include/sabre/sabre.h" _sabre_version_lines
     REGEX "^#define SABRE_VERSION_(MAJOR|MINOR|PATCH) [0-9]+$")
foreach(_part MAJOR MINOR PATCH)
  string(REGEX REPLACE ".*#define SABRE_VERSION_${_part} ([0-9]+).*" "\\1" _sabre_${_part} "${_sabre_version_lines}")
endforeach()

project(sabre
  VERSION ${_sabre_MAJOR}.${_sabre_MINOR}.${_sabre_PATCH}
  DESCRIPTION "Sparse voxel octree scenes: storage, construction, queries and ray casting"
  LANGUAGES C CXX)

option(SABRE_BUILD_TESTS "Build the tests" ${PROJECT_IS_TOP_LEVEL})
option(SABRE_BUILD_TOOLS "Build the sabre command-line tool" ${PROJECT_IS_TOP_LEVEL})
option(SABRE_BUILD_BENCH "Build the benchmarks" ${PROJECT_IS_TOP_LEVEL})
option(SABRE_BUILD_VIEWER "Build the viewer application (apps/viewer; needs GLFW and Dear ImGui)" ${PROJECT_IS_TOP_LEVEL})
option(SABRE_INSTALL "Generate the install rules" ON)
option(SABRE_BUILD_FUZZERS "Build the libFuzzer targets under fuzz/ (clang only)" OFF)
option(SABRE_WERROR "Treat compiler warnings as errors" OFF)
set(SABRE_SANITIZE "" CACHE STRING "Sanitizers for all Sabre targets, e.g. address,undefined (empty: none)")
set(SABRE_ENTRIES_PER_BLOCK 32768 CACHE STRING "Nodes per SVO block (SVO_ENTRIES_PER_BLOCK), 16..32768")

if(NOT SABRE_ENTRIES_PER_BLOCK MATCHES "^[0-9]+$" OR SABRE_ENTRIES_PER_BLOCK LESS 16
   OR SABRE_ENTRIES_PER_BLOCK GREATER 32768)
  message(FATAL_ERROR "SABRE_ENTRIES_PER_BLOCK must be an integer in [16, 32768], got '${SABRE_ENTRIES_PER_BLOCK}'")
endif()

if(PROJECT_IS_TOP_LEVEL)
  if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
    set_property(CACHE CMAKE_BUILD_TYPE PROPERTY STRINGS Debug Release RelWithDebInfo MinSizeRel)
  endif()
  set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
endif()

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(SabreOptions) # sabre_target_defaults()
include(GNUInstallDirs)

set(THREADS_PREFER_PTHREAD_FLAG ON)
find_package(Threads REQUIRED)

find_path(SABRE_STB_INCLUDE_DIR stb_image_write.h PATH_SUFFIXES stb
          DOC "Directory holding stb_image_write.h (Debian: libstb-dev)")
if(NOT SABRE_STB_INCLUDE_DIR)
  message(FATAL_ERROR "stb_image_write.h not found: install libstb-dev (./scripts/deps.sh), "
                      "or set SABRE_STB_INCLUDE_DIR to the directory that holds it.")
endif()

# The mesh importer compiles tinygltf's header implementation itself (src/import/tinygltf_impl.cpp).
find_path(SABRE_TINYGLTF_INCLUDE_DIR tiny_gltf.h DOC "Directory holding tiny_gltf.h (Debian: libtinygltf-dev)")
find_path(SABRE_JSON_INCLUDE_DIR nlohmann/json.hpp DOC "Directory holding nlohmann/json.hpp (Debian: nlohmann-json3-dev)")
if(NOT SABRE_TINYGLTF_INCLUDE_DIR OR NOT SABRE_JSON_INCLUDE_DIR)
  message(FATAL_ERROR "tiny_gltf.h or nlohmann/json.hpp not found: install libtinygltf-dev and "
                      "nlohmann-json3-dev (./scripts/deps.sh).")
endif()

# Scene file checksums: xxHash, header only (XXH_INLINE_ALL), so nothing more is linked.
find_path(SABRE_XXHASH_INCLUDE_DIR xxhash.h DOC "Directory holding xxhash.h (Debian: libxxhash-dev)")
if(NOT SABRE_XXHASH_INCLUDE_DIR)
  message(FATAL_ERROR "xxhash.h not found: install libxxhash-dev (./scripts/deps.sh), "
                      "or set SABRE_XXHASH_INCLUDE_DIR to the directory that holds it.")
endif()

# ---- the library ------------------------------------------------------------------------
file(GLOB SABRE_SOURCES CONFIGURE_DEPENDS
  "${CMAKE_CURRENT_SOURCE_DIR}/src/core/*.cpp"
  "${CMAKE_CURRENT_SOURCE_DIR}/src/build/*.cpp"
  "${CMAKE_CURRENT_SOURCE_DIR}/src/trace/*.cpp"
  "${CMAKE_CURRENT_SOURCE_DIR}/src/edit/*.cpp"
  "${CMAKE_CURRENT_SOURCE_DIR}/src/import/*.cpp"
  "${CMAKE_CURRENT_SOURCE_DIR}/src/io/*.cpp"
  "${CMAKE_CURRENT_SOURCE_DIR}/src/world/*.cpp")
if(NOT SABRE_SOURCES)
  message(FATAL_ERROR "No library sources found under src/.")
endif()

# The GPU renderer (src/render, shaders/): OpenGL 4.5 compute shaders, headless through EGL. Only
# the headers are needed to build: libEGL and the GL functions are loaded at run time (dlopen), so
# the library runs, and reports SBR_ERROR_UNSUPPORTED from the GPU calls, where there is no driver.
find_path(SABRE_GL_INCLUDE_DIR GL/glcorearb.h DOC "Directory holding GL/glcorearb.h (Debian: libgl-dev)")
find_path(SABRE_EGL_INCLUDE_DIR EGL/egl.h DOC "Directory holding EGL/egl.h (Debian: libegl-dev)")
if(SABRE_GL_INCLUDE_DIR AND SABRE_EGL_INCLUDE_DIR)
  set(_sabre_gl_default ON)
else()
  set(_sabre_gl_default OFF)
endif()
option(SABRE_WITH_GL "Build the OpenGL renderer (default: on when the GL and EGL headers are found)" ${_sabre_gl_default})
if(SABRE_WITH_GL)
  if(NOT SABRE_GL_INCLUDE_DIR OR NOT SABRE_EGL_INCLUDE_DIR)
    message(FATAL_ERROR "SABRE_WITH_GL: GL/glcorearb.h or EGL/egl.h not found: install libgl-dev and libegl-dev "
                        "(./scripts/deps.sh), or configure with -DSABRE_WITH_GL=OFF.")
  endif()
  include(SabreShaders)
  sabre_embed_shaders(_sabre_shaders_cpp)
  file(GLOB _sabre_gl_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/render/*.cpp"
       "${CMAKE_CURRENT_SOURCE_DIR}/src/world_gpu/*.cpp")
  list(APPEND SABRE_SOURCES ${_sabre_gl_sources} "${_sabre_shaders_cpp}")
else()
  list(APPEND SABRE_SOURCES "${CMAKE_CURRENT_SOURCE_DIR}/src/render/none/render_none.cpp"
       "${CMAKE_CURRENT_SOURCE_DIR}/src/world_gpu/none/world_gpu_none.cpp")
endif()

# Compile flags shared by every build of the library sources.
function(sabre_library_defaults target entries_per_block)
  sabre_target_defaults(${target})
  target_compile_features(${target} PRIVATE cxx_std_17)
  target_compile_definitions(${target} PRIVATE SBR_BUILDING_LIBRARY SVO_ENTRIES_PER_BLOCK=${entries_per_block})
  target_include_directories(${target}
    PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_include_directories(${target} SYSTEM PRIVATE ${SABRE_STB_INCLUDE_DIR}
    ${SABRE_TINYGLTF_INCLUDE_DIR} ${SABRE_JSON_INCLUDE_DIR} ${SABRE_XXHASH_INCLUDE_DIR})
  set_target_properties(${target} PROPERTIES
    CXX_EXTENSIONS OFF
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON)
  if(SABRE_WITH_GL)
    target_include_directories(${target} SYSTEM PRIVATE ${SABRE_GL_INCLUDE_DIR} ${SABRE_EGL_INCLUDE_DIR})
    add_dependencies(${target} sabre_shaders)
  endif()
endfunction()

# One compile of the sources, position independent, shared by libsabre.so and libsabre.a.
add_library(sabre_objects OBJECT ${SABRE_SOURCES})
sabre_library_defaults(sabre_objects ${SABRE_ENTRIES_PER_BLOCK})
set_target_properties(sabre_objects PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_link_libraries(sabre_objects PRIVATE Threads::Threads)

add_library(sabre SHARED $<TARGET_OBJECTS:sabre_objects>)
add_library(sabre_static STATIC $<TARGET_OBJECTS:sabre_objects>)
# The public API is C: consumers inherit no C++ standard requirement.
foreach(_t sabre sabre_static)
  target_include_directories(${_t} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  set_target_properties(${_t} PROPERTIES OUTPUT_NAME sabre)
  if(SABRE_SANITIZE)
    target_link_options(${_t} PUBLIC -fsanitize=${SABRE_SANITIZE})
  endif()
endforeach()
set_target_properties(sabre PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
target_link_libraries(sabre PRIVATE Threads::Threads ${CMAKE_DL_LIBS})
target_link_libraries(sabre_static PUBLIC Threads::Threads ${CMAKE_DL_LIBS})
# Users of the static library must not see SBR_API as an import/export attribute.
target_compile_definitions(sabre_static INTERFACE SBR_STATIC)
add_library(sabre::sabre ALIAS sabre)
add_library(sabre::sabre_static ALIAS sabre_static)

# ---- tests, tools, benchmarks, the viewer ------------------------------------------------
# The viewer first: its tests (tests/viewer_test.cpp) need to know whether it is built.
set(SABRE_VIEWER_BUILT OFF)
if(SABRE_BUILD_VIEWER AND EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/apps/viewer/CMakeLists.txt")
  add_subdirectory(apps/viewer)
endif()

if(SABRE_BUILD_TESTS)
  # Same sources with 64 nodes per block, so that far pointers appear in every test scene.
  # Its definitions are PUBLIC: white-box tests include src/ headers whose layout depends on them.
  add_library(sabre_tiny STATIC EXCLUDE_FROM_ALL ${SABRE_SOURCES}) # built when a test needs it
  sabre_library_defaults(sabre_tiny 64)
  target_compile_definitions(sabre_tiny PUBLIC SBR_STATIC SVO_ENTRIES_PER_BLOCK=64)
  target_include_directories(sabre_tiny PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(sabre_tiny PUBLIC Threads::Threads ${CMAKE_DL_LIBS})

  enable_testing()
  add_subdirectory(tests)
endif()

# ---- the Python binding (python/) ---------------------------------------------------------
# On when pybind11 and numpy for the Debian interpreter (/usr/bin/python3, named explicitly) are
# found; off in the sanitizer builds (an instrumented extension cannot load into a plain
# interpreter). `pip install --no-build-isolation .` (setup.py) drives the same build.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python interpreter of the binding")
endif()
set(_sabre_python_default OFF)
if(NOT SABRE_SANITIZE AND NOT DEFINED SABRE_PYTHON OR SABRE_PYTHON)
  find_package(Python3 COMPONENTS Interpreter Development.Module NumPy QUIET)
  if(Python3_FOUND)
    find_package(pybind11 CONFIG QUIET)
  endif()
  if(Python3_FOUND AND pybind11_FOUND)
    set(_sabre_python_default ON)
  endif()
endif()
option(SABRE_PYTHON "Build the Python binding (python/; default: on when pybind11 and numpy are found)" ${_sabre_python_default})
if(SABRE_PYTHON)
  if(NOT Python3_FOUND OR NOT pybind11_FOUND)
    message(FATAL_ERROR "SABRE_PYTHON: pybind11 or numpy for ${Python3_EXECUTABLE} not found: install pybind11-dev, "
                        "python3-dev and python3-numpy (./scripts/deps.sh), or configure with -DSABRE_PYTHON=OFF.")
  endif()
  if(Python3_SITEARCH MATCHES "dist-packages")
    set(_sabre_py_site dist-packages)
  else()
    set(_sabre_py_site site-packages)
  endif()
  set(SABRE_PYTHON_INSTALL_DIR "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/${_sabre_py_site}"
      CACHE STRING "Where `cmake --install` puts the sabre package, relative to the prefix (or absolute)")
  add_subdirectory(python)
endif()

if(SABRE_BUILD_TOOLS AND EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/tools/CMakeLists.txt")
  add_subdirectory(tools)
endif()

if(SABRE_BUILD_BENCH AND EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt")
  add_subdirectory(bench)
endif()

if(SABRE_BUILD_FUZZERS)
  if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    add_subdirectory(fuzz)
  else()
    message(WARNING "SABRE_BUILD_FUZZERS needs clang (libFuzzer); fuzzers not built with ${CMAKE_CXX_COMPILER_ID}")
  endif()
endif()

# ---- install ----------------------------------------------------------------------------
if(SABRE_INSTALL)
  include(SabreInstall)
endif()
