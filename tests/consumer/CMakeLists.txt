# A downstream project using Sabre the two supported ways:
#   cmake -S tests/consumer -B b -DCMAKE_PREFIX_PATH=<install prefix>    (find_package)
#   cmake -S tests/consumer -B b -DSABRE_SOURCE_DIR=<repo>               (add_subdirectory)
cmake_minimum_required(VERSION 3.25)
project(sabre_consumer LANGUAGES C CXX)

set(SABRE_SOURCE_DIR "" CACHE PATH "Sabre source tree to add with add_subdirectory (empty: find_package)")
set(SABRE_EXPECTED_ENTRIES_PER_BLOCK 0 CACHE STRING "Block size the library must report (0: any)")

if(SABRE_SOURCE_DIR)
  add_subdirectory("${SABRE_SOURCE_DIR}" sabre)
else()
  find_package(sabre 0.1 REQUIRED CONFIG)
endif()

foreach(_kind shared static)
  set(_lib sabre::sabre)
  if(_kind STREQUAL "static")
    set(_lib sabre::sabre_static)
  endif()
  add_executable(consumer_${_kind} main.c)
  set_target_properties(consumer_${_kind} PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON)
  target_compile_definitions(consumer_${_kind} PRIVATE
    EXPECTED_ENTRIES_PER_BLOCK=${SABRE_EXPECTED_ENTRIES_PER_BLOCK})
  target_link_libraries(consumer_${_kind} PRIVATE ${_lib})
endforeach()
