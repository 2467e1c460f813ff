// Headless EGL contexts (see egl_context.h).
#include "core/error.h"
#include "render/egl_context.h"

#include "core/scene.h"

#include <cstring>

namespace sbr {
namespace gl {

namespace {

bool HasExt(const char* List, const char* Name)
{
    if (!List) return false;
    const size_t N = std::strlen(Name);
    for (const char* P = List; (P = std::strstr(P, Name)) != nullptr; P += N)
        if ((P == List || P[-1] == ' ') && (P[N] == ' ' || P[N] == '\0')) return true;
    return false;
}

// Initialises Dpy and creates a current context on it; false (display terminated) on failure.
bool MakeContext(const Api& G, EGLDisplay Dpy, int Major, int Minor, bool Debug, EglContext& Out, std::string& Why)
{
    EGLint Maj = 0, Min = 0;
    if (Dpy == EGL_NO_DISPLAY || !G.eglInitialize(Dpy, &Maj, &Min))
    {
        Why += " (eglInitialize failed)";
        return false;
    }
    if (!G.eglBindAPI(EGL_OPENGL_API))
    {
        Why += " (no desktop OpenGL API)";
        G.eglTerminate(Dpy);
        return false;
    }
    EGLConfig Cfg = nullptr;
    const char* Ext = G.eglQueryString(Dpy, EGL_EXTENSIONS);
    if (!HasExt(Ext, "EGL_KHR_no_config_context") && !HasExt(Ext, "EGL_MESA_configless_context"))
    {
        const EGLint Want[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
        EGLint N = 0;
        if (!G.eglChooseConfig(Dpy, Want, &Cfg, 1, &N) || N < 1)
        {
            Why += " (no OpenGL config)";
            G.eglTerminate(Dpy);
            return false;
        }
    }
    const EGLint Attr[] = {EGL_CONTEXT_MAJOR_VERSION, Major, EGL_CONTEXT_MINOR_VERSION, Minor,
                           EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                           EGL_CONTEXT_OPENGL_DEBUG, Debug ? EGL_TRUE : EGL_FALSE, EGL_NONE};
    EGLContext Ctx = G.eglCreateContext(Dpy, Cfg, EGL_NO_CONTEXT, Attr);
    if (Ctx == EGL_NO_CONTEXT || !G.eglMakeCurrent(Dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, Ctx))
    {
        char B[96];
        std::snprintf(B, sizeof B, " (no OpenGL %d.%d core context: EGL error 0x%x)", Major, Minor, G.eglGetError());
        Why += B;
        if (Ctx != EGL_NO_CONTEXT) G.eglDestroyContext(Dpy, Ctx);
        G.eglTerminate(Dpy);
        return false;
    }
    Out.Dpy = Dpy;
    Out.Ctx = Ctx;
    return true;
}

} // namespace

sbr_result CreateHeadless(const char* Function, const Api& G, int Platform, int Major, int Minor, bool Debug,
                          EglContext& Out)
{
    Out = EglContext{};
    const char* Client = G.eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    if (!G.eglGetPlatformDisplayEXT)
        return Fail(SBR_ERROR_UNSUPPORTED, "%s: EGL has no eglGetPlatformDisplayEXT (client extensions: %s)", Function,
                    Client ? Client : "none");
    std::string Why;
    if (Platform != 2)
    {
        if (HasExt(Client, "EGL_MESA_platform_surfaceless"))
        {
            Why += "surfaceless";
            EGLDisplay Dpy = G.eglGetPlatformDisplayEXT(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
            if (MakeContext(G, Dpy, Major, Minor, Debug, Out, Why))
            {
                Out.Platform = "surfaceless";
                return SBR_OK;
            }
        }
        else Why += "no EGL_MESA_platform_surfaceless";
    }
    if (Platform != 1)
    {
        Why += "; ";
        if (G.eglQueryDevicesEXT && HasExt(Client, "EGL_EXT_platform_device"))
        {
            EGLDeviceEXT Devs[16];
            EGLint N = 0;
            if (!G.eglQueryDevicesEXT(16, Devs, &N)) N = 0;
            // Hardware devices first, then software ones (EGL_MESA_device_software: llvmpipe).
            for (int Pass = 0; Pass < 2; ++Pass)
                for (EGLint I = 0; I < N; ++I)
                {
                    const char* DExt = G.eglQueryDeviceStringEXT ? G.eglQueryDeviceStringEXT(Devs[I], EGL_EXTENSIONS) : nullptr;
                    const bool Software = HasExt(DExt, "EGL_MESA_device_software");
                    if (Software != (Pass == 1)) continue;
                    char Name[64];
                    std::snprintf(Name, sizeof Name, "device %d/%d", int(I), int(N));
                    Why += Name;
                    EGLDisplay Dpy = G.eglGetPlatformDisplayEXT(EGL_PLATFORM_DEVICE_EXT, Devs[I], nullptr);
                    if (MakeContext(G, Dpy, Major, Minor, Debug, Out, Why))
                    {
                        Out.Platform = std::string(Name) + (Software ? " (software)" : "");
                        return SBR_OK;
                    }
                    Why += ", ";
                }
            if (N == 0) Why += "no EGL devices";
        }
        else Why += "no EGL_EXT_platform_device";
    }
    return Fail(SBR_ERROR_UNSUPPORTED, "%s: no headless OpenGL %d.%d core context through EGL: %s", Function, Major, Minor,
                Why.c_str());
}

void DestroyHeadless(const Api& G, EglContext& C) noexcept
{
    if (C.Ctx != EGL_NO_CONTEXT)
    {
        if (G.eglGetCurrentContext() == C.Ctx) G.eglMakeCurrent(C.Dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
        G.eglDestroyContext(C.Dpy, C.Ctx);
    }
    // The display is left initialised: EGL displays are per process and shared, and another
    // context (the caller's, or another render data's) may still use it.
    C = EglContext{};
}

CurrentScope::CurrentScope(const Api& G, const EglContext& C) : G_(G)
{
    if (C.Ctx == EGL_NO_CONTEXT) return;
    PrevCtx_ = G.eglGetCurrentContext();
    if (PrevCtx_ == C.Ctx) return;
    PrevDpy_ = G.eglGetCurrentDisplay();
    PrevDraw_ = G.eglGetCurrentSurface(EGL_DRAW);
    PrevRead_ = G.eglGetCurrentSurface(EGL_READ);
    Ok_ = G.eglMakeCurrent(C.Dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, C.Ctx) == EGL_TRUE;
    Switched_ = Ok_;
}

CurrentScope::~CurrentScope()
{
    if (!Switched_) return;
    if (PrevCtx_ != EGL_NO_CONTEXT) G_.eglMakeCurrent(PrevDpy_, PrevDraw_, PrevRead_, PrevCtx_);
    // Otherwise our context stays current: releasing it would cost a flush per call, and nothing
    // else was current on this thread.
}

} // namespace gl
} // namespace sbr
