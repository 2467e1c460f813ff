# sabre_add_test(<name> SOURCES <files...> [LABELS <labels...>] [LIBRARIES <targets...>])
#
# Builds one GoogleTest executable per module, twice:
#   <name>       linked to sabre_static (SABRE_ENTRIES_PER_BLOCK nodes per block)
#   <name>_tiny  linked to sabre_tiny (64 nodes per block: far pointers in every scene)
# Both can include the internal headers under src/. Tests are discovered from the executables
# and named <name>.<Suite>.<Test> / <name>_tiny.<Suite>.<Test>; every one gets LABELS
# (default: unit).
#
# Every source must exist: a missing one is a configure error naming it, so a test cannot drop
# out of ctest unnoticed when its file is renamed or moved.
include(GoogleTest)

function(sabre_add_test name)
  cmake_parse_arguments(PARSE_ARGV 1 ARG "" "" "SOURCES;LABELS;LIBRARIES")
  if(NOT ARG_LABELS)
    set(ARG_LABELS unit)
  endif()
  if(NOT ARG_SOURCES)
    message(FATAL_ERROR "sabre_add_test(${name}): no SOURCES given")
  endif()
  set(_sources "")
  foreach(_src IN LISTS ARG_SOURCES)
    cmake_path(ABSOLUTE_PATH _src BASE_DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}" OUTPUT_VARIABLE _abs)
    if(NOT EXISTS "${_abs}")
      message(FATAL_ERROR "sabre_add_test(${name}): test source ${_abs} does not exist")
    endif()
    list(APPEND _sources "${_abs}")
  endforeach()

  # The internal definitions of the production build, for white-box tests on sabre_static.
  set(_variants "${name}" "${name}_tiny")
  set(_libs_${name} sabre_static)
  set(_defs_${name} SVO_ENTRIES_PER_BLOCK=${SABRE_ENTRIES_PER_BLOCK})
  set(_libs_${name}_tiny sabre_tiny)
  set(_defs_${name}_tiny "")
  foreach(_exe IN LISTS _variants)
    add_executable(${_exe} ${_sources})
    sabre_target_defaults(${_exe})
    target_compile_features(${_exe} PRIVATE cxx_std_17)
    set_target_properties(${_exe} PROPERTIES CXX_EXTENSIONS OFF)
    target_compile_definitions(${_exe} PRIVATE ${_defs_${_exe}}
      SABRE_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SABRE_TEST_OUTPUT_DIR="${CMAKE_CURRENT_BINARY_DIR}/output")
    target_include_directories(${_exe} PRIVATE "${PROJECT_SOURCE_DIR}/src")
    target_link_libraries(${_exe} PRIVATE ${_libs_${_exe}} ${ARG_LIBRARIES} GTest::gtest GTest::gtest_main)
    gtest_discover_tests(${_exe}
      TEST_PREFIX "${_exe}."
      DISCOVERY_MODE PRE_TEST
      DISCOVERY_TIMEOUT 60
      WORKING_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}"
      TEST_LIST ${_exe}_TESTS)
    # gtest_discover_tests(PROPERTIES LABELS a;b) keeps only the first label (CMake 3.25), so
    # label the discovered tests from a file ctest includes after the discovery.
    set(_label_file "${CMAKE_CURRENT_BINARY_DIR}/${_exe}_labels.cmake")
    file(GENERATE OUTPUT "${_label_file}" CONTENT
      "if(${_exe}_TESTS)\n  set_tests_properties(\${${_exe}_TESTS} PROPERTIES LABELS \"${ARG_LABELS}\")\nendif()\n")
    set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${_label_file}")
  endforeach()
endfunction()
