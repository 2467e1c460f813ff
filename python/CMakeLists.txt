# The Python binding: the extension sabre._sabre (pybind11, linked against the static library, so an
# installed package needs no LD_LIBRARY_PATH) and the pure-Python package python/sabre, laid out as
# an importable package in <build>/python/sabre and installed by `cmake --install` into
# SABRE_PYTHON_INSTALL_DIR. Its tests (pytest, label `python`) run from that folder.
set(_py_out "${PROJECT_BINARY_DIR}/python/sabre")

# NO_EXTRAS: no link-time optimisation (the library is linked as built) and no strip.
pybind11_add_module(_sabre MODULE NO_EXTRAS
  src/module.cpp src/build.cpp src/channels.cpp src/edit.cpp src/read.cpp src/palette.cpp src/region.cpp src/render.cpp
  src/world.cpp src/world_handle.cpp)
sabre_target_defaults(_sabre)
target_compile_features(_sabre PRIVATE cxx_std_17)
target_link_libraries(_sabre PRIVATE sabre_static Python3::NumPy)
set_target_properties(_sabre PROPERTIES LIBRARY_OUTPUT_DIRECTORY "${_py_out}")

# The package's Python files next to the extension.
file(GLOB _sabre_py_files CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/sabre/*.py"
     "${CMAKE_CURRENT_SOURCE_DIR}/sabre/*.pyi" "${CMAKE_CURRENT_SOURCE_DIR}/sabre/py.typed")
set(_copied "")
foreach(_f IN LISTS _sabre_py_files)
  get_filename_component(_n "${_f}" NAME)
  add_custom_command(OUTPUT "${_py_out}/${_n}" COMMAND ${CMAKE_COMMAND} -E copy_if_different "${_f}" "${_py_out}/${_n}"
                     DEPENDS "${_f}" VERBATIM)
  list(APPEND _copied "${_py_out}/${_n}")
endforeach()
add_custom_target(sabre_python_files ALL DEPENDS ${_copied})
add_dependencies(_sabre sabre_python_files)

if(SABRE_INSTALL)
  install(TARGETS _sabre LIBRARY DESTINATION "${SABRE_PYTHON_INSTALL_DIR}/sabre" COMPONENT sabre_python)
  install(FILES ${_sabre_py_files} DESTINATION "${SABRE_PYTHON_INSTALL_DIR}/sabre" COMPONENT sabre_python)
endif()

if(SABRE_BUILD_TESTS)
  # The C API's images for the byte-for-byte render tests.
  add_executable(python_render_ref tests/render_ref.cpp)
  sabre_target_defaults(python_render_ref)
  target_link_libraries(python_render_ref PRIVATE sabre_static)
  set(_env "PYTHONPATH=${PROJECT_BINARY_DIR}/python" "SABRE_RENDER_REF=$<TARGET_FILE:python_render_ref>"
           "SABRE_SOURCE_DIR=${PROJECT_SOURCE_DIR}" "SABRE_MESH_DIR=${SABRE_MESH_DIR}"
           "SABRE_WITH_GL=$<BOOL:${SABRE_WITH_GL}>" "PYTHONDONTWRITEBYTECODE=1"
           "SABRE_BUILD_DIR=${PROJECT_BINARY_DIR}"
           "SABRE_TEST_CMAKE_ARGS=-DCMAKE_C_COMPILER_LAUNCHER=${CMAKE_C_COMPILER_LAUNCHER} -DCMAKE_CXX_COMPILER_LAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER}")
  add_test(NAME python COMMAND "${Python3_EXECUTABLE}" -m pytest -q -p no:cacheprovider
           "${CMAKE_CURRENT_SOURCE_DIR}/tests" WORKING_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}")
  set_tests_properties(python PROPERTIES LABELS python ENVIRONMENT "${_env}" TIMEOUT 1800)
  add_dependencies(_sabre python_render_ref)
endif()
