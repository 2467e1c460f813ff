// The one translation unit holding tinygltf's implementation (Debian libtinygltf-dev, header
// only here; nlohmann-json3-dev for its JSON). Compiled inside the project so that sanitizers and
// fuzzers see it. Images are not decoded by tinygltf: the importer installs its own loader and
// decodes only base colour textures, through stb_image with a size cap (image_decode.cpp).
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wsign-compare"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wunused-variable"
#endif
#define TINYGLTF_IMPLEMENTATION
#include "import/tinygltf.h"
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif
