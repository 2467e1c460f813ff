# libFuzzer targets (clang only): the library sources compiled again with coverage and
# AddressSanitizer/UBSan, so that tinygltf, stb_image and the importer are all instrumented.
add_library(sabre_fuzz STATIC EXCLUDE_FROM_ALL ${SABRE_SOURCES})
sabre_library_defaults(sabre_fuzz ${SABRE_ENTRIES_PER_BLOCK})
target_compile_definitions(sabre_fuzz PUBLIC SBR_STATIC)
# sabre_library_defaults names include/ and src/ relative to the current folder: name them here.
target_include_directories(sabre_fuzz PUBLIC ${PROJECT_SOURCE_DIR}/include ${PROJECT_SOURCE_DIR}/src)
target_compile_options(sabre_fuzz PRIVATE -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -g)
target_link_libraries(sabre_fuzz PUBLIC Threads::Threads)

add_executable(fuzz_import fuzz_import.cpp)
target_compile_options(fuzz_import PRIVATE -fsanitize=fuzzer,address,undefined -g)
target_link_options(fuzz_import PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(fuzz_import PRIVATE sabre_fuzz)
target_compile_features(fuzz_import PRIVATE cxx_std_17)

# SBR_CreateSceneFromVoxels (docs/RELIABILITY.md); CI builds every fuzz/fuzz_*.cpp itself
# (scripts/ci_fuzz.sh, against the sanitizer build's libsabre.a).
add_executable(fuzz_voxels fuzz_voxels.cpp)
target_compile_options(fuzz_voxels PRIVATE -fsanitize=fuzzer,address,undefined -g)
target_link_options(fuzz_voxels PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(fuzz_voxels PRIVATE sabre_fuzz)
target_compile_features(fuzz_voxels PRIVATE cxx_std_17)

# Scene file loader (SBR_LoadSceneFromMemory), seeded by fuzz_make_corpus: docs/FORMAT.md, "Fuzzing".
add_executable(fuzz_load fuzz_load.cpp)
target_compile_options(fuzz_load PRIVATE -fsanitize=fuzzer,address,undefined -g)
target_link_options(fuzz_load PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(fuzz_load PRIVATE sabre_fuzz)
target_compile_features(fuzz_load PRIVATE cxx_std_17)
add_executable(fuzz_make_corpus make_corpus.cpp)
target_compile_options(fuzz_make_corpus PRIVATE -fsanitize=address,undefined -g)
target_link_options(fuzz_make_corpus PRIVATE -fsanitize=address,undefined)
target_link_libraries(fuzz_make_corpus PRIVATE sabre_fuzz)
target_compile_features(fuzz_make_corpus PRIVATE cxx_std_17)

# MagicaVoxel .vox importer (sbr::io::ImportVoxData), seeded by fuzz_make_corpus's .vox files.
add_executable(fuzz_vox fuzz_vox.cpp)
target_compile_options(fuzz_vox PRIVATE -fsanitize=fuzzer,address,undefined -g)
target_link_options(fuzz_vox PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(fuzz_vox PRIVATE sabre_fuzz)
target_compile_features(fuzz_vox PRIVATE cxx_std_17)

# Edits: single voxels, brushes, compaction and the nearest-slot edits on an empty scene
# (fuzz_edits.cpp: validator and voxel counts after every call).
add_executable(fuzz_edits fuzz_edits.cpp)
target_compile_options(fuzz_edits PRIVATE -fsanitize=fuzzer,address,undefined -g)
target_link_options(fuzz_edits PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(fuzz_edits PRIVATE sabre_fuzz)
target_compile_features(fuzz_edits PRIVATE cxx_std_17)

# The world's tile store (fuzz_tile_store.cpp: manifests as text and as files, stored tiles read
# and set aside), seeded by fuzz/regressions/fuzz_tile_store/.
add_executable(fuzz_tile_store fuzz_tile_store.cpp)
target_compile_options(fuzz_tile_store PRIVATE -fsanitize=fuzzer,address,undefined -g)
target_link_options(fuzz_tile_store PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(fuzz_tile_store PRIVATE sabre_fuzz)
target_compile_features(fuzz_tile_store PRIVATE cxx_std_17)
