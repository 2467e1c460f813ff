// Shared parts of the Python extension `sabre._sabre`: the scene object with its reader/writer
// lock, the translation of library errors into exceptions, the progress and callback bridges and
// the numpy array checks. The extension uses the public C API only.
#pragma once

#include "sabre/sabre.h"

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <atomic>
#include <map>
#include <memory>
#include <functional>
#include <mutex>
#include <optional>
#include <shared_mutex>
#include <string>
#include <thread>
#include <vector>

namespace py = pybind11;

namespace sabre_py {

// A failed library call: the result code and the library's message (SBR_GetLastError, read on the
// thread that made the call). Translated into sabre.SabreError (sabre.Cancelled for
// SBR_ERROR_CANCELLED) with the attributes `code` (the sbr_result value) and `name`.
struct LibraryError
{
    sbr_result Code;
    std::string Message;
};

// Throws LibraryError for R unless it is SBR_OK. Call on the thread that made the call.
void Check(sbr_result R);

// The progress bridge: a Python callable called with the fraction done (from the thread that made
// the call, with the GIL taken for it); a true return value cancels. An exception raised by the
// callable, or by a Python sampler, cancels the call too and is raised again by Finish.
struct Callbacks
{
    py::object Progress; // None: no reports
    std::optional<py::error_already_set> Error;
    std::mutex ErrorMutex; // samplers may fail on several worker threads at once
    std::atomic<bool> Failed{false};
    bool UserCancelled = false;

    static int ProgressThunk(double Fraction, void* UserData);
    // Keeps the first error (with the GIL held) and asks the call to stop.
    void Fail(py::error_already_set&& E);
    // With the GIL held, after the call: raises the callback's error if there was one, else checks R.
    void Finish(sbr_result R);
};

class Scene;
using ScenePtr = std::shared_ptr<Scene>;

// One headless render data per thread that renders a scene on the GPU, with the edit generation it
// was last brought up to and the user shader generation it compiled.
struct GpuCopy
{
    sbr_render_data* RenderData = nullptr;
    uint64_t Generation = 0;
    uint64_t ShaderGeneration = 0;
};

// A scene handle. Readers (queries, ray casts, renders, saves) share the lock; writers (edits,
// compaction, close) hold it alone. Every wait for the lock happens with the GIL released, so a
// thread blocked on a scene never blocks the interpreter.
class Scene
{
public:
    explicit Scene(sbr_svo* S) : S_(S) {}
    ~Scene();
    Scene(const Scene&) = delete;
    Scene& operator=(const Scene&) = delete;

    // Call with the GIL released. Throw ValueError once the scene is closed, and RuntimeError when
    // the calling thread already holds the scene for writing (a callback using the scene it
    // reports on would wait for itself).
    std::shared_lock<std::shared_mutex> Read() const;
    // The write lock, with the holding thread recorded while it is held.
    struct WriteLock
    {
        std::unique_lock<std::shared_mutex> Lock;
        std::atomic<std::thread::id>* Writer;
        ~WriteLock() { Writer->store(std::thread::id()); }
    };
    WriteLock Write();

    // The handle, for a caller that holds one of the locks.
    sbr_svo* Handle() const { return S_; }
    // Marks the scene edited (call while holding the write lock): GPU copies re-upload.
    void Edited() { ++Generation_; }
    // The GPU copy of the calling thread, created (headless) or brought up to date as needed,
    // the user shader included. Call while holding the read lock.
    sbr_render_data* GpuForThisThread();
    // The GPU user shader (SBR_SetRenderShader; Source NULL removes it): compiled at once into this
    // thread's GPU copy (a compile error throws, and the previous shader stays), and into the other
    // threads' copies at their next GPU render. Call while holding the read lock.
    void SetUserShader(const char* Source);
    // Frees the scene and its GPU copies (with the GIL released); later calls raise ValueError.
    void Close();
    bool Closed() const { return S_ == nullptr; }

private:
    void CheckNotWriter() const;
    void DestroyAll();

    sbr_svo* S_;
    mutable std::shared_mutex Lock_;
    std::atomic<std::thread::id> Writer_{};
    std::atomic<uint64_t> Generation_{1};
    std::mutex GpuLock_;
    std::map<std::thread::id, GpuCopy> Gpu_;
    std::string UserShader_;      // the shader's source (under GpuLock_)
    bool HasUserShader_ = false;
    uint64_t ShaderGeneration_ = 0; // bumped by each SetUserShader that took effect
};

// Wraps a new scene (takes ownership).
ScenePtr Wrap(sbr_svo* S);

// The three ways a call runs, each with the GIL released while the library works:
// Reading: with the scene's read lock, Fn(handle)'s result checked;
template <typename F>
void Reading(const Scene& S, F&& Fn)
{
    py::gil_scoped_release NoGil;
    auto L = S.Read();
    Check(Fn(S.Handle()));
}
// Writing: with the write lock, the scene marked edited on success; the result is returned (to
// Check, or to Callbacks::Finish with the GIL back);
template <typename F>
sbr_result Writing(Scene& S, F&& Fn)
{
    py::gil_scoped_release NoGil;
    auto L = S.Write();
    const sbr_result R = Fn(S.Handle());
    if (R == SBR_OK) S.Edited();
    return R;
}
// Creating: Fn(&scene) makes a new scene, wrapped once the result is checked (through CB when the
// call has callbacks).
template <typename F>
ScenePtr Creating(Callbacks* CB, F&& Fn)
{
    sbr_svo* S = nullptr;
    sbr_result R;
    {
        py::gil_scoped_release NoGil;
        R = Fn(&S);
    }
    if (CB) CB->Finish(R);
    else Check(R);
    return Wrap(S);
}

// The optional channel arguments of a batch or a voxel list for N entries, checked.
struct ChannelArgs
{
    std::optional<py::array_t<uint32_t, py::array::c_style>> Colours;
    std::optional<py::array_t<float, py::array::c_style>> Normals;
    ChannelArgs(const py::object& Colour, const py::object& Normal, size_t N);
    const uint32_t* ColourData() const { return Colours ? Colours->data() : nullptr; }
    const float* NormalData() const { return Normals ? Normals->data() : nullptr; }
    // The batch calls' per-entry values (null arrays where the argument was None).
    sbr_voxel_values Values() const
    {
        sbr_voxel_values V{};
        V.Colours = ColourData();
        V.Normals = reinterpret_cast<const sbrv3*>(NormalData());
        return V;
    }
};

// The user channels of a voxel list for N entries, checked: {name: array}, each (N,) or (N, C)
// (C in 1..4) of uint8, uint16, uint32, float16 or float32; reductions {name: "mean" | "mode" |
// "min" | "max" | "any"} (default mean). Empty when Channels is None.
// The numpy dtype name of a channel type ("uint8", ..., "float16", "float32").
const char* DtypeOfChannel(sbr_channel_type T);
struct UserChannelArgs
{
    std::vector<std::string> Names;
    std::vector<sbr_channel_desc> Descs; // Name points into Names
    std::vector<py::array> Arrays;       // C-contiguous
    std::vector<const void*> Values;     // Arrays' data, for sbr_voxel_list_desc.ChannelValues
    UserChannelArgs(const py::object& Channels, const py::object& Reductions, size_t N);
};

// ---- user channels shared by scenes and worlds (channels.cpp) --------------------------------
// A channel table (every channel's SBR_GetChannelInfo of a scene, SBR_GetWorldChannels of a
// world) and the index of a channel by name (SBR_FindChannel / SBR_FindWorldChannel: an unknown
// name raises SabreError).
struct ChannelTableArg
{
    std::vector<sbr_channel_info> Info;
    std::function<uint32_t(const std::string&)> Find;
};
ChannelTableArg SceneChannelTable(const Scene& S);
// The user-channel arrays of a batch for N entries ({name: (N,) or (N, C) array of the channel's
// dtype and components}; a built-in, another dtype or shape refused), indexed by channel for
// sbr_voxel_values.Channels (Into sets Channels and ChannelCount where any was given).
struct BatchChannels
{
    std::vector<py::array> Arrays;
    std::vector<const void*> Ptrs;
    BatchChannels(const ChannelTableArg& T, const py::object& Channels, size_t N);
    void Into(sbr_voxel_values& V) const;
};
// Room for every user channel's value of N query entries (sbr_voxel_query_arrays.Channels, set by
// Into) and the {name: (N,) or (N, C) array} of them.
struct QueryChannels
{
    std::vector<py::array> Arrays;
    std::vector<void*> Ptrs;
    QueryChannels(const ChannelTableArg& T, size_t N);
    void Into(sbr_voxel_query_arrays& Q);
    py::dict Dict(const ChannelTableArg& T) const;
};
// One value of a channel of type Type with Components components from a Python number
// (Components 1) or a sequence of Components numbers: integers within the type's range, finite
// floats (float16 rounded by SBR_HalfFromFloat). TypeError / ValueError naming What.
sbr_value ValueArg(sbr_channel_type Type, uint32_t Components, const py::handle& V, const std::string& What);
// Channel declarations without values (a world's): {name: dtype or (dtype, components)} of
// uint8, uint16, uint32, float16 or float32 (components 1..4), reductions {name: "mean" | "mode"
// | "min" | "max" | "any"} (default mean), defaults {name: value} (default 0).
struct ChannelDecls
{
    std::vector<std::string> Names;
    std::vector<sbr_channel_desc> Descs; // Name points into Names
    ChannelDecls(const py::object& Channels, const py::object& Reductions, const py::object& Defaults);
};

// ---- palettes shared by scenes and worlds (palette.cpp) ---------------------------------------
// SBR_PALETTE_SIZE entries as a (256,) structured array of sbr_palette_entry records.
py::array PaletteArray(const sbr_palette_entry* Entries);
// Entries First.. from Value: the structured dtype (N,) or a real (N, 9) array, whose entries keep
// the user words Current(First, N) gives (Whole: exactly SBR_PALETTE_SIZE entries).
std::vector<sbr_palette_entry> PaletteArg(const py::handle& Value, uint32_t First, bool Whole,
                                          const std::function<std::vector<sbr_palette_entry>(uint32_t, uint32_t)>& Current);

// ---- numpy inputs ---------------------------------------------------------------------------
// Every array argument is checked here: its dtype kind, its shape, and that it is C-contiguous.
// An array of exactly the native type that is already contiguous is used in place (no copy);
// others of an accepted kind are converted to a contiguous copy; anything else raises TypeError
// (dtype) or ValueError (shape), naming the argument.

// (N, 3) integer coordinates as int32 (sbr_ivec3); values outside int32 raise ValueError.
py::array_t<int32_t, py::array::c_style> Coords(const py::handle& A, const char* Name);
// (N, 3) real values as double (sbr_dvec3); NaN or infinity raise ValueError when Finite.
py::array_t<double, py::array::c_style> Vec3d(const py::handle& A, const char* Name, bool Finite);
// Colours for N entries: (N, 4) uint8 RGBA or (N,) uint32 packed (R in the low byte).
py::array_t<uint32_t, py::array::c_style> Colours(const py::handle& A, const char* Name, size_t N);
// Normals for N entries: (N, 3) real, as float (sbrv3).
py::array_t<float, py::array::c_style> Normals(const py::handle& A, const char* Name, size_t N);

// A 3-vector argument (a sequence of three numbers), checked finite.
sbr_dvec3 Vec3Arg(const py::handle& V, const char* Name);
// Three integers (a sequence or 1-D array; floats and booleans raise TypeError, another length
// ValueError) into Out; false when one is beyond int64 (then 0).
bool IntTripleArg(const py::handle& V, const char* Name, int64_t Out[3]);
// A voxel coordinate argument: three integers within int32 (IntTripleArg; a value beyond int32
// raises ValueError).
sbr_ivec3 IVec3Arg(const py::handle& V, const char* Name);
// A colour argument: a sequence of 3 or 4 integers 0..255 (linear RGB(A)), packed RGBA8.
uint32_t ColourArg(const py::handle& V, const char* Name);

// The render options of a render() call (shading name, lod_pixels, shadows, light direction, sky
// and background colours, threads), checked.
sbr_render_options RenderOptionsArg(const std::string& Shading, double LodPixels, bool Shadows, const py::object& LightDir,
                                    const py::object& Sky, const py::object& Background, unsigned Threads);

// Allocates an uninitialised C-contiguous array of the given shape.
template <typename T>
py::array_t<T, py::array::c_style> NewArray(std::vector<py::ssize_t> Shape)
{
    return py::array_t<T, py::array::c_style>(Shape);
}

// ---- Python callables as samplers -------------------------------------------------------------
// Called from the library's worker threads, each call taking the GIL: shape(x, y, z, size) of the
// box [x, x+size) x [y, y+size) x [z, z+size) -> EMPTY, PARTIAL or FULL; colour(...) -> RGB
// 0..255 (linear); normal(...) -> a vector. An exception, or a result of the wrong kind, goes to
// CB (asking the call to stop) and the box reads as empty (zero); after one, no call is made.
sbr_shape_class CallShape(const py::object& Fn, int64_t X, int64_t Y, int64_t Z, int64_t Size, Callbacks* CB);
sbrv3 CallData(const py::object& Fn, bool IsColour, int64_t X, int64_t Y, int64_t Z, int64_t Size, Callbacks* CB);

// ---- the parts of the module ------------------------------------------------------------------
void BindErrors(py::module_& M);
void BindBuild(py::module_& M, py::class_<Scene, ScenePtr>& C);
void BindEdit(py::class_<Scene, ScenePtr>& C);
void BindRegion(py::class_<Scene, ScenePtr>& C);
void BindRead(py::class_<Scene, ScenePtr>& C);
void BindChannels(py::class_<Scene, ScenePtr>& C);
void BindPalette(py::class_<Scene, ScenePtr>& C);
void BindRender(py::module_& M, py::class_<Scene, ScenePtr>& C);
void BindWorld(py::module_& M);

} // namespace sabre_py
