// A headless OpenGL context through EGL: no window system, no DISPLAY. The surfaceless platform
// (EGL_MESA_platform_surfaceless) first, then the device platform (EGL_EXT_platform_device: hardware
// devices, then software ones such as llvmpipe). eglGetDisplay(EGL_DEFAULT_DISPLAY) is not used: it
// fails without DISPLAY on Mesa.
#pragma once

#include "render/gl_api.h"
#include "sabre/sabre.h"

#include <string>

namespace sbr {
namespace gl {

struct EglContext
{
    EGLDisplay Dpy = EGL_NO_DISPLAY;
    EGLContext Ctx = EGL_NO_CONTEXT;
    std::string Platform; // "surfaceless" or "device N/M (extensions)"
};

// Platform: 0 surfaceless then device, 1 surfaceless only, 2 device only. Creates an OpenGL core
// context of version Major.Minor (or fails), and makes it current on the calling thread.
sbr_result CreateHeadless(const char* Function, const Api& G, int Platform, int Major, int Minor, bool Debug,
                          EglContext& Out);
void DestroyHeadless(const Api& G, EglContext& C) noexcept;

// Makes C current for the lifetime of the scope (when C holds a context), then restores the EGL
// binding that was current before.
class CurrentScope
{
public:
    CurrentScope(const Api& G, const EglContext& C);
    ~CurrentScope();
    bool Ok() const { return Ok_; }
    CurrentScope(const CurrentScope&) = delete;
    CurrentScope& operator=(const CurrentScope&) = delete;

private:
    const Api& G_;
    bool Switched_ = false, Ok_ = true;
    EGLDisplay PrevDpy_ = EGL_NO_DISPLAY;
    EGLContext PrevCtx_ = EGL_NO_CONTEXT;
    EGLSurface PrevDraw_ = EGL_NO_SURFACE, PrevRead_ = EGL_NO_SURFACE;
};

} // namespace gl
} // namespace sbr
