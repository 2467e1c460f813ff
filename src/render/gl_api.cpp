// Run-time loading of EGL and OpenGL (see gl_api.h).
#include "render/gl_api.h"

#include <dlfcn.h>

#include <mutex>
#include <string>

namespace sbr {
namespace gl {

namespace {

Api gApi;
const Api* gLoaded = nullptr;
std::string gWhy;

void LoadOnce()
{
    void* Egl = dlopen("libEGL.so.1", RTLD_NOW | RTLD_LOCAL);
    if (!Egl)
    {
        const char* E = dlerror();
        gWhy = std::string("cannot load libEGL.so.1 (install libegl1 and a driver, e.g. Mesa's libegl-mesa0): ") +
               (E ? E : "unknown error");
        return;
    }
    Api A;
#define SBR_LOAD_EGL(Type, Name)                                                                  \
    A.Name = reinterpret_cast<Type>(dlsym(Egl, #Name));                                           \
    if (!A.Name)                                                                                  \
    {                                                                                             \
        gWhy = "libEGL.so.1 lacks " #Name;                                                        \
        return;                                                                                   \
    }
    SBR_EGL_FUNCTIONS(SBR_LOAD_EGL)
#undef SBR_LOAD_EGL
    // libOpenGL (glvnd) exports the core functions; eglGetProcAddress covers the rest.
    void* Gl = dlopen("libOpenGL.so.0", RTLD_NOW | RTLD_LOCAL);
#define SBR_LOAD_GL(Type, Name)                                                                   \
    A.Name = Gl ? reinterpret_cast<Type>(dlsym(Gl, #Name)) : nullptr;                             \
    if (!A.Name) A.Name = reinterpret_cast<Type>(A.eglGetProcAddress(#Name));                     \
    if (!A.Name)                                                                                  \
    {                                                                                             \
        gWhy = "the OpenGL library lacks " #Name;                                                 \
        return;                                                                                   \
    }
    SBR_GL_FUNCTIONS(SBR_LOAD_GL)
#undef SBR_LOAD_GL
    A.eglGetPlatformDisplayEXT =
        reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(A.eglGetProcAddress("eglGetPlatformDisplayEXT"));
    A.eglQueryDevicesEXT = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(A.eglGetProcAddress("eglQueryDevicesEXT"));
    A.eglQueryDeviceStringEXT =
        reinterpret_cast<PFNEGLQUERYDEVICESTRINGEXTPROC>(A.eglGetProcAddress("eglQueryDeviceStringEXT"));
    gApi = A;
    gLoaded = &gApi;
}

} // namespace

const Api* Load(const char** Why)
{
    static std::once_flag Once;
    std::call_once(Once, LoadOnce);
    if (!gLoaded && Why) *Why = gWhy.c_str();
    return gLoaded;
}

} // namespace gl
} // namespace sbr
