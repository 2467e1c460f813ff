// OpenGL 4.5 and EGL entry points, loaded at run time (no link-time dependency on libGL/libEGL):
// libEGL.so.1 is opened with dlopen and every GL function comes from eglGetProcAddress, which
// under libglvnd returns dispatch stubs that serve any current context (EGL, GLX, ...).
#pragma once

#define EGL_NO_X11 1
#define EGL_EGL_PROTOTYPES 0
#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GL/glcorearb.h>

namespace sbr {
namespace gl {

#define SBR_GL_FUNCTIONS(X)                                                                        \
    X(PFNGLGETSTRINGPROC, glGetString)                                                             \
    X(PFNGLGETSTRINGIPROC, glGetStringi)                                                           \
    X(PFNGLGETINTEGERVPROC, glGetIntegerv)                                                         \
    X(PFNGLGETINTEGER64VPROC, glGetInteger64v)                                                     \
    X(PFNGLGETINTEGERI_VPROC, glGetIntegeri_v)                                                     \
    X(PFNGLGETERRORPROC, glGetError)                                                               \
    X(PFNGLENABLEPROC, glEnable)                                                                   \
    X(PFNGLDISABLEPROC, glDisable)                                                                 \
    X(PFNGLISENABLEDPROC, glIsEnabled)                                                             \
    X(PFNGLFINISHPROC, glFinish)                                                                   \
    X(PFNGLFLUSHPROC, glFlush)                                                                     \
    X(PFNGLDEBUGMESSAGECALLBACKPROC, glDebugMessageCallback)                                       \
    X(PFNGLDEBUGMESSAGECONTROLPROC, glDebugMessageControl)                                         \
    X(PFNGLCREATESHADERPROC, glCreateShader)                                                       \
    X(PFNGLSHADERSOURCEPROC, glShaderSource)                                                       \
    X(PFNGLCOMPILESHADERPROC, glCompileShader)                                                     \
    X(PFNGLGETSHADERIVPROC, glGetShaderiv)                                                         \
    X(PFNGLGETSHADERINFOLOGPROC, glGetShaderInfoLog)                                               \
    X(PFNGLDELETESHADERPROC, glDeleteShader)                                                       \
    X(PFNGLCREATEPROGRAMPROC, glCreateProgram)                                                     \
    X(PFNGLATTACHSHADERPROC, glAttachShader)                                                       \
    X(PFNGLDETACHSHADERPROC, glDetachShader)                                                       \
    X(PFNGLLINKPROGRAMPROC, glLinkProgram)                                                         \
    X(PFNGLGETPROGRAMIVPROC, glGetProgramiv)                                                       \
    X(PFNGLGETPROGRAMINFOLOGPROC, glGetProgramInfoLog)                                             \
    X(PFNGLDELETEPROGRAMPROC, glDeleteProgram)                                                     \
    X(PFNGLUSEPROGRAMPROC, glUseProgram)                                                           \
    X(PFNGLGETUNIFORMLOCATIONPROC, glGetUniformLocation)                                           \
    X(PFNGLPROGRAMUNIFORM1IPROC, glProgramUniform1i)                                               \
    X(PFNGLPROGRAMUNIFORM2IPROC, glProgramUniform2i)                                               \
    X(PFNGLPROGRAMUNIFORM1UIPROC, glProgramUniform1ui)                                             \
    X(PFNGLPROGRAMUNIFORM2UIPROC, glProgramUniform2ui)                                             \
    X(PFNGLPROGRAMUNIFORM4UIVPROC, glProgramUniform4uiv)                                           \
    X(PFNGLPROGRAMUNIFORM4IPROC, glProgramUniform4i)                                               \
    X(PFNGLPROGRAMUNIFORM1FPROC, glProgramUniform1f)                                               \
    X(PFNGLPROGRAMUNIFORM3FPROC, glProgramUniform3f)                                               \
    X(PFNGLPROGRAMUNIFORM1DPROC, glProgramUniform1d)                                               \
    X(PFNGLPROGRAMUNIFORM3DPROC, glProgramUniform3d)                                               \
    X(PFNGLCREATEBUFFERSPROC, glCreateBuffers)                                                     \
    X(PFNGLNAMEDBUFFERSTORAGEPROC, glNamedBufferStorage)                                           \
    X(PFNGLNAMEDBUFFERSUBDATAPROC, glNamedBufferSubData)                                           \
    X(PFNGLCOPYNAMEDBUFFERSUBDATAPROC, glCopyNamedBufferSubData)                                   \
    X(PFNGLDELETEBUFFERSPROC, glDeleteBuffers)                                                     \
    X(PFNGLBINDBUFFERBASEPROC, glBindBufferBase)                                                   \
    X(PFNGLCREATETEXTURESPROC, glCreateTextures)                                                   \
    X(PFNGLTEXTURESTORAGE2DPROC, glTextureStorage2D)                                               \
    X(PFNGLTEXTUREPARAMETERIPROC, glTextureParameteri)                                             \
    X(PFNGLDELETETEXTURESPROC, glDeleteTextures)                                                   \
    X(PFNGLBINDIMAGETEXTUREPROC, glBindImageTexture)                                               \
    X(PFNGLBINDTEXTUREUNITPROC, glBindTextureUnit)                                                 \
    X(PFNGLGETTEXTUREIMAGEPROC, glGetTextureImage)                                                 \
    X(PFNGLGETNAMEDBUFFERSUBDATAPROC, glGetNamedBufferSubData)                                     \
    X(PFNGLDISPATCHCOMPUTEPROC, glDispatchCompute)                                                 \
    X(PFNGLDISPATCHCOMPUTEINDIRECTPROC, glDispatchComputeIndirect)                                 \
    X(PFNGLBINDBUFFERPROC, glBindBuffer)                                                           \
    X(PFNGLCLEARTEXIMAGEPROC, glClearTexImage)                                                     \
    X(PFNGLMEMORYBARRIERPROC, glMemoryBarrier)                                                     \
    X(PFNGLCREATEQUERIESPROC, glCreateQueries)                                                     \
    X(PFNGLDELETEQUERIESPROC, glDeleteQueries)                                                     \
    X(PFNGLQUERYCOUNTERPROC, glQueryCounter)                                                       \
    X(PFNGLBEGINQUERYPROC, glBeginQuery)                                                           \
    X(PFNGLENDQUERYPROC, glEndQuery)                                                               \
    X(PFNGLGETQUERYOBJECTUI64VPROC, glGetQueryObjectui64v)                                         \
    X(PFNGLGETQUERYIVPROC, glGetQueryiv)                                                           \
    X(PFNGLCREATEVERTEXARRAYSPROC, glCreateVertexArrays)                                           \
    X(PFNGLBINDVERTEXARRAYPROC, glBindVertexArray)                                                 \
    X(PFNGLDELETEVERTEXARRAYSPROC, glDeleteVertexArrays)                                           \
    X(PFNGLDRAWARRAYSPROC, glDrawArrays)                                                           \
    X(PFNGLVIEWPORTPROC, glViewport)                                                               \
    X(PFNGLFENCESYNCPROC, glFenceSync)                                                             \
    X(PFNGLCLIENTWAITSYNCPROC, glClientWaitSync)                                                   \
    X(PFNGLDELETESYNCPROC, glDeleteSync)                                                           \
    X(PFNGLMAPNAMEDBUFFERRANGEPROC, glMapNamedBufferRange)                                         \
    X(PFNGLUNMAPNAMEDBUFFERPROC, glUnmapNamedBuffer)

#define SBR_EGL_FUNCTIONS(X)                                                                       \
    X(PFNEGLGETPROCADDRESSPROC, eglGetProcAddress)                                                 \
    X(PFNEGLQUERYSTRINGPROC, eglQueryString)                                                       \
    X(PFNEGLINITIALIZEPROC, eglInitialize)                                                         \
    X(PFNEGLTERMINATEPROC, eglTerminate)                                                           \
    X(PFNEGLBINDAPIPROC, eglBindAPI)                                                               \
    X(PFNEGLCHOOSECONFIGPROC, eglChooseConfig)                                                     \
    X(PFNEGLCREATECONTEXTPROC, eglCreateContext)                                                   \
    X(PFNEGLDESTROYCONTEXTPROC, eglDestroyContext)                                                 \
    X(PFNEGLMAKECURRENTPROC, eglMakeCurrent)                                                       \
    X(PFNEGLGETCURRENTCONTEXTPROC, eglGetCurrentContext)                                           \
    X(PFNEGLGETCURRENTDISPLAYPROC, eglGetCurrentDisplay)                                           \
    X(PFNEGLGETCURRENTSURFACEPROC, eglGetCurrentSurface)                                           \
    X(PFNEGLGETERRORPROC, eglGetError)

struct Api
{
#define SBR_GL_MEMBER(Type, Name) Type Name = nullptr;
    SBR_EGL_FUNCTIONS(SBR_GL_MEMBER)
    SBR_GL_FUNCTIONS(SBR_GL_MEMBER)
#undef SBR_GL_MEMBER
    // EGL extensions (null when absent).
    PFNEGLGETPLATFORMDISPLAYEXTPROC eglGetPlatformDisplayEXT = nullptr;
    PFNEGLQUERYDEVICESEXTPROC eglQueryDevicesEXT = nullptr;
    PFNEGLQUERYDEVICESTRINGEXTPROC eglQueryDeviceStringEXT = nullptr;
};

// The process-wide table, loaded on first use. Null (and *Why set) when libEGL.so.1 or one of the
// functions is missing.
const Api* Load(const char** Why);

} // namespace gl
} // namespace sbr
