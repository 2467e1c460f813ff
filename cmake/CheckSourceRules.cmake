# ctest driver (cmake -P): the module layering and the compiler-portability rule, checked on the
# sources. Fails naming file and line for every break of a rule.
#   cmake -D SABRE_SOURCE_DIR=<repository root> -P cmake/CheckSourceRules.cmake
#
# Rule 1, includes. Every #include is resolved the way the compiler resolves it (a quoted name
# first next to the including file, then under src/ and include/; an angle name under src/ and
# include/; anything else is a system or third-party header and is not checked). The header it
# names belongs to a library module (the folder under src/), to the public API (include/), or to
# another top-level folder. A library module may include itself, the public API and the modules
# of its row below (docs/ARCHITECTURE.md has the same table); a folder of src/ without a row is an
# error, so a new module gets one. apps/, tools/, bench/ and python/ (the binding) are clients:
# they include the public API and their own folder's files, nothing of src/.
#
# Rule 2, compiler extensions. Compiler builtins, attributes and SIMD intrinsics live in
# src/core/bits.h (with a plain C++ fallback beside each), so that the sources build with any C++17
# compiler for any target: no other file of src/, apps/, tools/ or bench/ names __builtin_*,
# __attribute__, [[gnu::...]], __declspec, __forceinline, an intrinsics header (*intrin.h) or an
# intrinsic's names (_mm_*, __m128...) outside a // comment. The one exception is the printf-format
# attribute of Fail in src/core/error.h, which is behind #if defined(__GNUC__).
#
# Rule 3, size. A source of src/, apps/, tools/, bench/ or shaders/ has at most 700 lines, unless
# one of its lines says why it is longer: "size-limit: <reason>". Past that, a file is usually two
# jobs (the public header and the tests are not checked).
cmake_minimum_required(VERSION 3.25)

if(NOT SABRE_SOURCE_DIR)
  message(FATAL_ERROR "CheckSourceRules: pass -D SABRE_SOURCE_DIR=<repository root>")
endif()
set(_root "${SABRE_SOURCE_DIR}")

# ---- the dependency table: module -> the other modules it may include ----------------------
set(_modules core build trace edit render import io world world_gpu)
set(_may_core "")
set(_may_build core)
set(_may_trace core)
set(_may_edit core)
set(_may_render core trace)
set(_may_import core build)
set(_may_io core)
set(_may_world core build trace edit io)
set(_may_world_gpu core trace render world)
set(_clients apps tools bench python)

# Lines (a regular expression on the file's path relative to the root, and one on the line) that
# rule 2 lets through.
set(_ext_allowed_file "^src/core/bits\\.h$")
set(_ext_allowed_line_file "^src/core/error\\.h$")
set(_ext_allowed_line "__attribute__\\(\\(format\\(printf")
set(_ext_pattern "__builtin|__attribute__|<LB><LB>gnu::|__declspec|__forceinline|intrin\\.h|__m128|__m256|__m512|_mm_|_mm256_|_mm512_")

set(_errors 0)
function(report rel line text)
  string(REPLACE "<LB>" "[" text "${text}")
  string(REPLACE "<RB>" "]" text "${text}")
  string(REPLACE "<SC>" ";" text "${text}")
  string(STRIP "${text}" text)
  if(text STREQUAL "")
    message(NOTICE "${rel}:${line}: ${ARGN}")
  else()
    message(NOTICE "${rel}:${line}: ${ARGN}: ${text}")
  endif()
  math(EXPR _n "${_errors} + 1")
  set(_errors ${_n} PARENT_SCOPE)
endfunction()

# The owner of a file (absolute path): a module name, "public", or the top-level folder.
function(owner_of path out)
  file(RELATIVE_PATH _rel "${_root}" "${path}")
  if(_rel MATCHES "^src/([^/]+)/")
    set(${out} "${CMAKE_MATCH_1}" PARENT_SCOPE)
  elseif(_rel MATCHES "^include/")
    set(${out} public PARENT_SCOPE)
  elseif(_rel MATCHES "^([^/]+)/")
    set(${out} "${CMAKE_MATCH_1}" PARENT_SCOPE)
  else()
    set(${out} "." PARENT_SCOPE)
  endif()
endfunction()

# The file an include names, as the compiler finds it (empty: not in the tree).
function(resolve_include dir kind name out)
  set(_candidates "")
  if(kind STREQUAL "\"")
    list(APPEND _candidates "${dir}/${name}")
  endif()
  list(APPEND _candidates "${_root}/src/${name}" "${_root}/include/${name}")
  foreach(_c IN LISTS _candidates)
    if(EXISTS "${_c}" AND NOT IS_DIRECTORY "${_c}")
      cmake_path(NORMAL_PATH _c)
      set(${out} "${_c}" PARENT_SCOPE)
      return()
    endif()
  endforeach()
  set(${out} "" PARENT_SCOPE)
endfunction()

set(_globs "")
foreach(_top src apps tools bench python)
  foreach(_ext h hpp c cc cpp inl inc)
    list(APPEND _globs "${_root}/${_top}/*.${_ext}")
  endforeach()
endforeach()
file(GLOB_RECURSE _files ${_globs})
file(GLOB_RECURSE _shader_files "${_root}/shaders/*.comp" "${_root}/shaders/*.glsl" "${_root}/shaders/*.vert"
     "${_root}/shaders/*.frag")
set(_max_lines 700)
foreach(_file IN LISTS _files _shader_files)
  file(RELATIVE_PATH _rel "${_root}" "${_file}")
  file(READ "${_file}" _all)
  string(REGEX REPLACE "[^\n]" "" _newlines "${_all}")
  string(LENGTH "${_newlines}" _lines_in_file)
  if(_lines_in_file GREATER _max_lines)
    string(FIND "${_all}" "size-limit: " _why)
    if(_why EQUAL -1)
      report("${_rel}" ${_lines_in_file} "" "${_lines_in_file} lines, over ${_max_lines} with no \"size-limit: <reason>\" line (split it by job)")
    endif()
  endif()
endforeach()
list(SORT _files)
if(NOT _files)
  message(FATAL_ERROR "CheckSourceRules: no sources found under ${_root}")
endif()

foreach(_file IN LISTS _files)
  file(RELATIVE_PATH _rel "${_root}" "${_file}")
  owner_of("${_file}" _self)
  cmake_path(GET _file PARENT_PATH _dir)
  if(_self IN_LIST _modules)
    set(_may ${_self} public ${_may_${_self}})
  elseif(_self IN_LIST _clients)
    set(_may ${_self} public)
  elseif(_rel MATCHES "^src/[^/]+/")
    report("${_rel}" 1 "" "src/${_self}/ is not in the dependency table of cmake/CheckSourceRules.cmake (add its row)")
    continue()
  elseif(_rel MATCHES "^src/")
    report("${_rel}" 1 "" "a file directly in src/ belongs to no module (put it in a module's folder)")
    continue()
  else()
    continue()
  endif()

  # One list element per line: the characters CMake lists treat specially are escaped first.
  file(READ "${_file}" _text)
  string(REPLACE ";" "<SC>" _text "${_text}")
  string(REPLACE "[" "<LB>" _text "${_text}")
  string(REPLACE "]" "<RB>" _text "${_text}")
  string(REPLACE "\\" "/" _text "${_text}")
  string(REPLACE "\n" ";" _lines "${_text}")
  set(_check_ext ON)
  if(_rel MATCHES "${_ext_allowed_file}")
    set(_check_ext OFF)
  endif()

  set(_n 0)
  foreach(_line IN LISTS _lines)
    math(EXPR _n "${_n} + 1")
    if(_line MATCHES "^[ \t]*#[ \t]*include[ \t]*([<\"])([^>\"]+)[>\"]")
      set(_kind "${CMAKE_MATCH_1}")
      set(_name "${CMAKE_MATCH_2}")
      resolve_include("${_dir}" "${_kind}" "${_name}" _target)
      if(_target)
        owner_of("${_target}" _to)
        if(NOT _to IN_LIST _may)
          if(_self IN_LIST _clients)
            report("${_rel}" ${_n} "${_line}" "${_self}/ may include only the public API (sabre/sabre.h) and its own files, not ${_to}")
          else()
            set(_list ${_may_${_self}} ${_self})
            list(SORT _list)
            string(JOIN ", " _list ${_list})
            report("${_rel}" ${_n} "${_line}" "module ${_self} may include only ${_list} and the public API, not ${_to}")
          endif()
        endif()
      endif()
    endif()
    if(_check_ext AND _line MATCHES "${_ext_pattern}")
      string(REGEX REPLACE "//.*$" "" _code "${_line}")
      if(_code MATCHES "${_ext_pattern}")
        if(NOT (_rel MATCHES "${_ext_allowed_line_file}" AND _code MATCHES "${_ext_allowed_line}"))
          report("${_rel}" ${_n} "${_line}" "compiler extension outside src/core/bits.h (use its portable helper or macro)")
        endif()
      endif()
    endif()
  endforeach()
endforeach()

list(LENGTH _files _count)
if(_errors GREATER 0)
  message(FATAL_ERROR "CheckSourceRules: ${_errors} break(s) of the source rules in ${_count} files (see above)")
endif()
message(STATUS "CheckSourceRules: ${_count} files follow the include, compiler-extension and size rules")
