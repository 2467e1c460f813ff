# ctest driver (cmake -P) for tests/consumer: builds and runs a downstream project against Sabre.
#   MODE=install       cmake --install the current build to a fresh prefix, then find_package(sabre)
#                      (and, with pkg-config, compile main.c from `pkg-config --cflags --libs sabre`)
#   MODE=subdirectory  add_subdirectory of the source tree
# Inputs: SABRE_SOURCE_DIR SABRE_BINARY_DIR CONSUMER_SOURCE_DIR WORK_DIR CONFIG GENERATOR
#         C_COMPILER CXX_COMPILER INSTALL_LIBDIR ENTRIES_PER_BLOCK SANITIZE
cmake_minimum_required(VERSION 3.25)

function(run)
  string(JOIN " " _line ${ARGN})
  message(STATUS "consumer: ${_line}")
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE _rc)
  if(NOT _rc EQUAL 0)
    message(FATAL_ERROR "consumer: failed (${_rc}): ${_line}")
  endif()
endfunction()

if(NOT CONFIG)
  set(CONFIG Release)
endif()
file(REMOVE_RECURSE "${WORK_DIR}")
file(MAKE_DIRECTORY "${WORK_DIR}")

set(_configure
  "${CMAKE_COMMAND}" -S "${CONSUMER_SOURCE_DIR}" -B "${WORK_DIR}/build" -G "${GENERATOR}"
  -D "CMAKE_C_COMPILER=${C_COMPILER}" -D "CMAKE_CXX_COMPILER=${CXX_COMPILER}"
  -D "CMAKE_BUILD_TYPE=${CONFIG}" -D "SABRE_EXPECTED_ENTRIES_PER_BLOCK=${ENTRIES_PER_BLOCK}")

if(MODE STREQUAL "install")
  set(_prefix "${WORK_DIR}/prefix")
  run("${CMAKE_COMMAND}" --install "${SABRE_BINARY_DIR}" --prefix "${_prefix}" --config "${CONFIG}")
  foreach(_f include/sabre/sabre.h "${INSTALL_LIBDIR}/libsabre.a" "${INSTALL_LIBDIR}/libsabre.so"
             "${INSTALL_LIBDIR}/cmake/sabre/sabreConfig.cmake" "${INSTALL_LIBDIR}/pkgconfig/sabre.pc")
    if(NOT EXISTS "${_prefix}/${_f}")
      message(FATAL_ERROR "consumer: the install lacks ${_f}")
    endif()
  endforeach()
  # Only the installed package may be found, never the build tree.
  run(${_configure} -D "CMAKE_PREFIX_PATH=${_prefix}" -D CMAKE_FIND_USE_PACKAGE_REGISTRY=OFF)
elseif(MODE STREQUAL "subdirectory")
  run(${_configure} -D "SABRE_SOURCE_DIR=${SABRE_SOURCE_DIR}")
else()
  message(FATAL_ERROR "consumer: MODE must be install or subdirectory, not '${MODE}'")
endif()

run("${CMAKE_COMMAND}" --build "${WORK_DIR}/build" --config "${CONFIG}" --parallel 2)
foreach(_kind shared static)
  run("${WORK_DIR}/build/consumer_${_kind}")
endforeach()

# pkg-config users: plain C compiler, flags from sabre.pc, the shared library.
if(MODE STREQUAL "install")
  find_program(_pkg_config pkg-config)
  if(_pkg_config)
    set(ENV{PKG_CONFIG_PATH} "${_prefix}/${INSTALL_LIBDIR}/pkgconfig")
    execute_process(COMMAND "${_pkg_config}" --cflags --libs sabre
                    OUTPUT_VARIABLE _flags OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE _rc)
    if(NOT _rc EQUAL 0)
      message(FATAL_ERROR "consumer: pkg-config --cflags --libs sabre failed")
    endif()
    separate_arguments(_flags UNIX_COMMAND "${_flags}")
    if(SANITIZE) # a sanitized libsabre.so needs its runtime first in the program's link
      list(PREPEND _flags "-fsanitize=${SANITIZE}")
    endif()
    run("${C_COMPILER}" -std=c99 "${CONSUMER_SOURCE_DIR}/main.c" ${_flags}
        "-Wl,-rpath,${_prefix}/${INSTALL_LIBDIR}" -o "${WORK_DIR}/consumer_pkgconfig")
    run("${WORK_DIR}/consumer_pkgconfig")
  endif()
endif()
message(STATUS "consumer: ${MODE} OK")
