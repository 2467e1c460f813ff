// The refusal every GPU call gives in a build without OpenGL (CMake SABRE_WITH_GL=OFF), shared by
// the scene and world stubs so that both say the same thing.
#pragma once

#include "core/error.h"

namespace sbr::nogl {

inline sbr_result Refuse(const char* Function)
{
    return Fail(SBR_ERROR_UNSUPPORTED, "%s: this build of Sabre has no OpenGL renderer (configured with SABRE_WITH_GL=OFF)",
                Function);
}

} // namespace sbr::nogl
