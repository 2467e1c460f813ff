# sabre_bench: the workloads of shared/bench/WORKLOADS.md (W1..W7) and scene files (IO), one JSON object per
# line. Uses only the public C API, through the shared library, like an application would.
add_executable(sabre_bench sabre_bench.cpp bench_harness.cpp bench_build.cpp bench_edit.cpp bench_batch.cpp bench_render.cpp
  bench_io.cpp bench_region.cpp bench_world.cpp bench_channels.cpp)
sabre_target_defaults(sabre_bench)
target_link_libraries(sabre_bench PRIVATE sabre::sabre)
target_compile_features(sabre_bench PRIVATE cxx_std_17)
# Recorded in the "info" line, so a Debug build cannot pass for a benchmark run.
target_compile_definitions(sabre_bench PRIVATE "SABRE_BENCH_BUILD_TYPE=\"$<IF:$<BOOL:$<CONFIG>>,$<CONFIG>,none>\"")
set_target_properties(sabre_bench PROPERTIES
  CXX_EXTENSIONS OFF
  RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}")


# w8_check: W8's checks independent of the library (holes, detail and terrain_checksum from the
# formula, over the frames `sabre_bench --w8-dump DIR` writes). Links nothing of Sabre.
add_executable(w8_check w8_check.cpp)
sabre_target_defaults(w8_check)
target_compile_features(w8_check PRIVATE cxx_std_17)
target_link_libraries(w8_check PRIVATE Threads::Threads)
set_target_properties(w8_check PROPERTIES
  CXX_EXTENSIONS OFF
  RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}")
