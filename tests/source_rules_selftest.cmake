# ctest driver (cmake -P): cmake/CheckSourceRules.cmake fails where it must. Writes a small tree
# with one break of each rule, runs the check on it and expects a failure naming each file and
# line; then removes the breaks and expects the same tree to pass.
#   cmake -D SABRE_SOURCE_DIR=<repository root> -D WORK_DIR=<scratch folder> -P tests/source_rules_selftest.cmake
cmake_minimum_required(VERSION 3.25)

set(_tree "${WORK_DIR}/tree")
file(REMOVE_RECURSE "${_tree}")

function(put rel)
  string(JOIN "\n" _text ${ARGN})
  file(WRITE "${_tree}/${rel}" "${_text}\n")
endfunction()

function(check expect_rc out)
  execute_process(
    COMMAND "${CMAKE_COMMAND}" -D "SABRE_SOURCE_DIR=${_tree}" -P "${SABRE_SOURCE_DIR}/cmake/CheckSourceRules.cmake"
    RESULT_VARIABLE _rc OUTPUT_VARIABLE _out ERROR_VARIABLE _err)
  set(_all "${_out}${_err}")
  message(STATUS "check (expecting ${expect_rc}):\n${_all}")
  if(expect_rc STREQUAL "fail" AND _rc EQUAL 0)
    message(FATAL_ERROR "selftest: the check passed a tree that breaks the rules")
  elseif(expect_rc STREQUAL "pass" AND NOT _rc EQUAL 0)
    message(FATAL_ERROR "selftest: the check failed a tree that follows the rules")
  endif()
  set(${out} "${_all}" PARENT_SCOPE)
endfunction()

# The tree: a public header, two modules, one client. Each break is on a known line.
put(include/sabre/sabre.h "#pragma once")
put(src/core/bits.h "#pragma once" "inline int Low(unsigned X) { return __builtin_ctz(X)\; }")
put(src/core/error.h "#pragma once" "#if defined(__GNUC__)" "void Fail(const char*, ...) __attribute__((format(printf, 1, 2)))\;" "#endif")
put(src/build/build.h "#pragma once" "#include \"core/bits.h\"")
put(src/core/scene.cpp
  "#include \"core/error.h\""
  "#include \"sabre/sabre.h\""
  "// [[gnu::cold]] in a comment is allowed"
  "#include \"build/build.h\""                         # line 4: core includes build
  "[[gnu::cold]] void Cold() {}")                      # line 5: an attribute outside bits.h
put(apps/tool/main.cpp
  "#include <sabre/sabre.h>"
  "#include \"helper.h\""
  "#include \"../../src/core/error.h\""                # line 3: a client includes src/
  "#include <core/bits.h>"                             # line 4: the same through -I src
  "#include <vector>")
put(apps/tool/helper.h "#pragma once")
put(src/extra/extra.h "#pragma once")                  # a folder of src/ without a row in the table

check(fail _out)
foreach(_expect
    "src/core/scene.cpp:4: module core may include only core and the public API, not build"
    "src/core/scene.cpp:5: compiler extension"
    "apps/tool/main.cpp:3: apps/ may include only the public API"
    "apps/tool/main.cpp:4: apps/ may include only the public API"
    "src/extra/extra.h:1: src/extra/ is not in the dependency table")
  string(FIND "${_out}" "${_expect}" _at)
  if(_at EQUAL -1)
    message(FATAL_ERROR "selftest: the check did not report '${_expect}'")
  endif()
endforeach()
string(REGEX MATCHALL "\n[^\n]*:[0-9]+: " _reports "\n${_out}")
list(LENGTH _reports _count)
if(NOT _count EQUAL 5)
  message(FATAL_ERROR "selftest: expected 5 reports, got ${_count}")
endif()

# The same tree without the breaks passes.
put(src/core/scene.cpp "#include \"core/error.h\"" "#include \"sabre/sabre.h\"" "// [[gnu::cold]] in a comment is allowed")
put(apps/tool/main.cpp "#include <sabre/sabre.h>" "#include \"helper.h\"" "#include <vector>")
file(REMOVE_RECURSE "${_tree}/src/extra")
check(pass _out)
message(STATUS "selftest: the source-rule check reports each break and passes the tree without them")
