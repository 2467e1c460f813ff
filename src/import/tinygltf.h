// tinygltf (Debian libtinygltf-dev) as the importer uses it: no stb_image inside tinygltf (the
// importer decodes textures itself, with a size cap) and no image writing. Every translation unit
// must include it through this header, so that the class layout and defaults agree.
#pragma once
#ifndef TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE
#endif
#ifndef TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#endif
#include <tiny_gltf.h>
