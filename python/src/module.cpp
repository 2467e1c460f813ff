// The extension module `sabre._sabre`: exceptions, the scene handle and its lock, the progress
// bridge and the checks of numpy inputs. The Python package `sabre` (python/sabre) wraps it.
#include "binding.h"

#include <cmath>
#include <cstring>

namespace sabre_py {
namespace {

PyObject* gSabreError = nullptr; // sabre.SabreError
PyObject* gCancelled = nullptr;  // sabre.Cancelled(SabreError)

} // namespace

void Check(sbr_result R)
{
    if (R != SBR_OK) throw LibraryError{R, SBR_GetLastError()};
}

// ---- progress and callbacks -------------------------------------------------------------------
int Callbacks::ProgressThunk(double Fraction, void* UserData)
{
    auto* C = static_cast<Callbacks*>(UserData);
    if (C->Failed.load()) return 1;
    if (C->Progress.is_none()) return 0;
    py::gil_scoped_acquire Gil;
    try
    {
        py::object R = C->Progress(Fraction);
        if (PyObject_IsTrue(R.ptr()) == 1)
        {
            C->UserCancelled = true;
            return 1;
        }
        return 0;
    }
    catch (py::error_already_set& E)
    {
        C->Fail(std::move(E));
        return 1;
    }
}

void Callbacks::Fail(py::error_already_set&& E)
{
    std::lock_guard<std::mutex> G(ErrorMutex);
    if (!Error) Error.emplace(std::move(E));
    Failed.store(true);
}

void Callbacks::Finish(sbr_result R)
{
    if (Error)
    {
        py::error_already_set E = *Error;
        Error.reset();
        throw E;
    }
    Check(R);
}

// ---- the scene ---------------------------------------------------------------------------------
Scene::~Scene()
{
    // Runs when the last reference goes; the GIL is released while the memory is freed.
    if (S_)
    {
        py::gil_scoped_release NoGil;
        DestroyAll();
    }
}

void Scene::CheckNotWriter() const
{
    if (Writer_.load() == std::this_thread::get_id())
        throw std::runtime_error("sabre: this thread is already changing the scene (a callback must not use the "
                                 "scene whose call it reports on)");
}

std::shared_lock<std::shared_mutex> Scene::Read() const
{
    CheckNotWriter();
    std::shared_lock<std::shared_mutex> L(Lock_);
    if (!S_) throw py::value_error("sabre: the scene is closed");
    return L;
}

Scene::WriteLock Scene::Write()
{
    CheckNotWriter();
    std::unique_lock<std::shared_mutex> L(Lock_);
    if (!S_) throw py::value_error("sabre: the scene is closed");
    Writer_.store(std::this_thread::get_id());
    return WriteLock{std::move(L), &Writer_};
}

sbr_render_data* Scene::GpuForThisThread()
{
    std::lock_guard<std::mutex> G(GpuLock_);
    GpuCopy& C = Gpu_[std::this_thread::get_id()];
    if (!C.RenderData)
    {
        sbr_render_data_options O{};
        O.Context = SBR_GL_CONTEXT_HEADLESS;
        sbr_render_data* RD = nullptr;
        const sbr_result R = SBR_CreateRenderData(S_, &O, &RD);
        if (R != SBR_OK)
        {
            Gpu_.erase(std::this_thread::get_id());
            throw LibraryError{R, std::string("render(gpu=True) needs a headless OpenGL 4.5 context through EGL: ") +
                                      SBR_GetLastError()};
        }
        C.RenderData = RD;
        C.Generation = Generation_.load();
    }
    else if (C.Generation != Generation_.load())
    {
        Check(SBR_UpdateRenderData(C.RenderData, S_, nullptr, 0, nullptr));
        C.Generation = Generation_.load();
    }
    if (C.ShaderGeneration != ShaderGeneration_)
    {
        Check(SBR_SetRenderShader(C.RenderData, HasUserShader_ ? UserShader_.c_str() : nullptr));
        C.ShaderGeneration = ShaderGeneration_;
    }
    return C.RenderData;
}

void Scene::SetUserShader(const char* Source)
{
    sbr_render_data* RD = GpuForThisThread();
    Check(SBR_SetRenderShader(RD, Source)); // the copies keep the previous shader on failure
    std::lock_guard<std::mutex> G(GpuLock_);
    HasUserShader_ = Source != nullptr;
    UserShader_ = Source ? Source : "";
    ++ShaderGeneration_;
    Gpu_[std::this_thread::get_id()].ShaderGeneration = ShaderGeneration_;
}

void Scene::DestroyAll()
{
    {
        std::lock_guard<std::mutex> G(GpuLock_);
        for (auto& KV : Gpu_) SBR_DestroyRenderData(KV.second.RenderData);
        Gpu_.clear();
    }
    SBR_DestroyScene(S_);
    S_ = nullptr;
}

void Scene::Close()
{
    py::gil_scoped_release NoGil;
    CheckNotWriter();
    std::unique_lock<std::shared_mutex> L(Lock_);
    if (S_) DestroyAll();
}

ScenePtr Wrap(sbr_svo* S)
{
    return std::make_shared<Scene>(S);
}

// ---- numpy inputs ------------------------------------------------------------------------------
namespace {

std::string ShapeText(const py::array& A)
{
    std::string T = "(";
    for (py::ssize_t I = 0; I < A.ndim(); ++I) T += (I ? ", " : "") + std::to_string(A.shape(I));
    return T + (A.ndim() == 1 ? ",)" : ")");
}

py::array AsArray(const py::handle& H, const char* Name)
{
    // Numpy arrays as they are; lists and tuples as numpy reads them.
    if (py::isinstance<py::array>(H)) return py::reinterpret_borrow<py::array>(H);
    py::array A = py::array::ensure(H);
    if (!A) throw py::type_error(std::string("sabre: ") + Name + " must be a numpy array");
    return A;
}

char Kind(const py::array& A)
{
    return A.dtype().kind();
}

void NeedRows(const py::array& A, const char* Name, py::ssize_t Cols, const char* What)
{
    if (A.ndim() != 2 || A.shape(1) != Cols)
        throw py::value_error(std::string("sabre: ") + Name + " must have shape (N, " + std::to_string(Cols) + ") (" + What +
                              "), not " + ShapeText(A));
}

} // namespace

py::array_t<int32_t, py::array::c_style> Coords(const py::handle& H, const char* Name)
{
    py::array A = AsArray(H, Name);
    if (Kind(A) != 'i' && Kind(A) != 'u')
        throw py::type_error(std::string("sabre: ") + Name + " must be an integer array (int32 is used in place), not " +
                             std::string(py::str(A.dtype())));
    NeedRows(A, Name, 3, "x, y, z voxel coordinates");
    if (A.dtype().is(py::dtype::of<int32_t>()) && (A.flags() & py::array::c_style))
        return py::reinterpret_borrow<py::array_t<int32_t, py::array::c_style>>(A);
    // Range check before narrowing: through int64 (uint64 beyond it is out of range anyway).
    py::array_t<int64_t, py::array::c_style | py::array::forcecast> Wide(A);
    const int64_t* W = Wide.data();
    const size_t N = size_t(Wide.size());
    py::array_t<int32_t, py::array::c_style> Out({A.shape(0), py::ssize_t(3)});
    int32_t* O = Out.mutable_data();
    for (size_t I = 0; I < N; ++I)
    {
        if (W[I] < INT32_MIN || W[I] > INT32_MAX)
            throw py::value_error(std::string("sabre: ") + Name + " entry " + std::to_string(I / 3) +
                                  " is outside the scene (beyond int32)");
        O[I] = int32_t(W[I]);
    }
    if (Kind(A) == 'u' && A.itemsize() == 8)
        for (size_t I = 0; I < N; ++I)
            if (W[I] < 0)
                throw py::value_error(std::string("sabre: ") + Name + " entry " + std::to_string(I / 3) +
                                      " is outside the scene (beyond int32)");
    return Out;
}

py::array_t<double, py::array::c_style> Vec3d(const py::handle& H, const char* Name, bool Finite)
{
    py::array A = AsArray(H, Name);
    if (Kind(A) != 'f' && Kind(A) != 'i' && Kind(A) != 'u')
        throw py::type_error(std::string("sabre: ") + Name + " must be a real array (float64 is used in place), not " +
                             std::string(py::str(A.dtype())));
    NeedRows(A, Name, 3, "x, y, z");
    py::array_t<double, py::array::c_style> D = py::array_t<double, py::array::c_style | py::array::forcecast>(A);
    if (Finite)
    {
        const double* P = D.data();
        for (size_t I = 0, N = size_t(D.size()); I < N; ++I)
            if (!std::isfinite(P[I]))
                throw py::value_error(std::string("sabre: ") + Name + " entry " + std::to_string(I / 3) +
                                      " is not finite (NaN or infinity)");
    }
    return D;
}

py::array_t<uint32_t, py::array::c_style> Colours(const py::handle& H, const char* Name, size_t N)
{
    py::array A = AsArray(H, Name);
    if (A.ndim() == 1)
    {
        if (!A.dtype().is(py::dtype::of<uint32_t>()))
            throw py::type_error(std::string("sabre: ") + Name + " of shape (N,) must be uint32 (packed RGBA8), not " +
                                 std::string(py::str(A.dtype())));
        if (size_t(A.shape(0)) != N)
            throw py::value_error(std::string("sabre: ") + Name + " has " + std::to_string(A.shape(0)) +
                                  " entries for " + std::to_string(N) + " voxels");
        return py::array_t<uint32_t, py::array::c_style | py::array::forcecast>(A);
    }
    if (!A.dtype().is(py::dtype::of<uint8_t>()))
        throw py::type_error(std::string("sabre: ") + Name + " of shape (N, 4) must be uint8 (RGBA8, linear), not " +
                             std::string(py::str(A.dtype())));
    NeedRows(A, Name, 4, "R, G, B, A bytes, or (N,) uint32 packed");
    if (size_t(A.shape(0)) != N)
        throw py::value_error(std::string("sabre: ") + Name + " has " + std::to_string(A.shape(0)) + " entries for " +
                              std::to_string(N) + " voxels");
    py::array_t<uint8_t, py::array::c_style> B = py::array_t<uint8_t, py::array::c_style | py::array::forcecast>(A);
    py::array_t<uint32_t, py::array::c_style> Out({py::ssize_t(N)});
    const uint8_t* P = B.data();
    uint32_t* O = Out.mutable_data();
    for (size_t I = 0; I < N; ++I)
        O[I] = uint32_t(P[4 * I]) | uint32_t(P[4 * I + 1]) << 8 | uint32_t(P[4 * I + 2]) << 16 | uint32_t(P[4 * I + 3]) << 24;
    return Out;
}

py::array_t<float, py::array::c_style> Normals(const py::handle& H, const char* Name, size_t N)
{
    py::array A = AsArray(H, Name);
    if (Kind(A) != 'f')
        throw py::type_error(std::string("sabre: ") + Name + " must be a float array (float32 is used in place), not " +
                             std::string(py::str(A.dtype())));
    NeedRows(A, Name, 3, "x, y, z normal components");
    if (size_t(A.shape(0)) != N)
        throw py::value_error(std::string("sabre: ") + Name + " has " + std::to_string(A.shape(0)) + " entries for " +
                              std::to_string(N) + " voxels");
    py::array_t<float, py::array::c_style> F = py::array_t<float, py::array::c_style | py::array::forcecast>(A);
    const float* P = F.data();
    for (size_t I = 0, K = size_t(F.size()); I < K; ++I)
        if (!std::isfinite(P[I]))
            throw py::value_error(std::string("sabre: ") + Name + " entry " + std::to_string(I / 3) + " is not finite");
    return F;
}

ChannelArgs::ChannelArgs(const py::object& Colour, const py::object& Normal, size_t N)
{
    if (!Colour.is_none()) Colours = sabre_py::Colours(Colour, "colour", N);
    if (!Normal.is_none()) Normals = sabre_py::Normals(Normal, "normal", N);
}

sbr_dvec3 Vec3Arg(const py::handle& V, const char* Name)
{
    double C[3];
    try
    {
        py::sequence S = py::reinterpret_borrow<py::sequence>(V);
        if (!py::isinstance<py::sequence>(V) && !py::isinstance<py::array>(V)) throw py::type_error("");
        if (py::len(V) != 3) throw py::value_error("");
        for (int I = 0; I < 3; ++I) C[I] = py::cast<double>(S[I]);
    }
    catch (py::error_already_set&)
    {
        throw py::type_error(std::string("sabre: ") + Name + " must be a sequence of three numbers");
    }
    catch (py::cast_error&)
    {
        throw py::type_error(std::string("sabre: ") + Name + " must be a sequence of three numbers");
    }
    catch (py::builtin_exception&)
    {
        throw py::type_error(std::string("sabre: ") + Name + " must be a sequence of three numbers");
    }
    for (double X : C)
        if (!std::isfinite(X)) throw py::value_error(std::string("sabre: ") + Name + " is not finite (NaN or infinity)");
    return sbr_dvec3{C[0], C[1], C[2]};
}

bool IntTripleArg(const py::handle& V, const char* Name, int64_t Out[3])
{
    const std::string Need = std::string("sabre: ") + Name + " must be a sequence of three integers";
    if (py::isinstance<py::str>(V) || (!py::isinstance<py::sequence>(V) && !py::isinstance<py::array>(V)))
        throw py::type_error(Need);
    if (py::isinstance<py::array>(V) && py::reinterpret_borrow<py::array>(V).ndim() != 1)
        throw py::value_error(Need + " (a 1-D array of 3)");
    py::sequence S = py::reinterpret_borrow<py::sequence>(V);
    if (py::len(S) != 3) throw py::value_error(Need + ", not " + std::to_string(py::len(S)) + " values");
    bool Fits = true;
    for (size_t I = 0; I < 3; ++I)
    {
        // Integers only (Python or numpy, through __index__): a float or a bool raises TypeError.
        py::object E = S[I];
        if (PyBool_Check(E.ptr())) throw py::type_error(Need + ", not booleans");
        PyObject* Index = PyNumber_Index(E.ptr());
        if (!Index)
        {
            PyErr_Clear();
            throw py::type_error(Need + ", not " + std::string(py::str(py::type::handle_of(E).attr("__name__"))));
        }
        int Overflow = 0;
        const long long X = PyLong_AsLongLongAndOverflow(Index, &Overflow);
        Py_DECREF(Index);
        Fits = Fits && !Overflow;
        Out[I] = Overflow ? 0 : int64_t(X);
    }
    return Fits;
}

sbr_ivec3 IVec3Arg(const py::handle& V, const char* Name)
{
    int64_t C[3];
    const bool Fits = IntTripleArg(V, Name, C);
    for (int64_t X : C)
        if (!Fits || X < INT32_MIN || X > INT32_MAX)
            throw py::value_error(std::string("sabre: ") + Name + " is outside the scene (beyond int32)");
    return sbr_ivec3{int32_t(C[0]), int32_t(C[1]), int32_t(C[2])};
}

uint32_t ColourArg(const py::handle& V, const char* Name)
{
    std::vector<long> C;
    try
    {
        if (!py::isinstance<py::sequence>(V) && !py::isinstance<py::array>(V)) throw py::type_error("");
        for (py::handle X : V) C.push_back(py::cast<long>(X));
    }
    catch (...)
    {
        throw py::type_error(std::string("sabre: ") + Name + " must be 3 or 4 integers 0..255 (linear RGB(A))");
    }
    if (C.size() != 3 && C.size() != 4)
        throw py::value_error(std::string("sabre: ") + Name + " must have 3 or 4 components (RGB or RGBA)");
    if (C.size() == 3) C.push_back(255);
    uint32_t P = 0;
    for (size_t I = 0; I < 4; ++I)
    {
        if (C[I] < 0 || C[I] > 255) throw py::value_error(std::string("sabre: ") + Name + " components must be 0..255");
        P |= uint32_t(C[I]) << (8 * I);
    }
    return P;
}

// ---- errors ------------------------------------------------------------------------------------
void BindErrors(py::module_& M)
{
    gSabreError = PyErr_NewExceptionWithDoc("sabre.SabreError",
                                            "A failed library call. str(e) is the library's message; e.code is the "
                                            "sbr_result value and e.name its name (e.g. 'SBR_ERROR_OUT_OF_RANGE').",
                                            nullptr, nullptr);
    gCancelled = PyErr_NewExceptionWithDoc("sabre.Cancelled", "A progress callback asked the call to stop.",
                                           gSabreError, nullptr);
    M.add_object("SabreError", py::handle(gSabreError));
    M.add_object("Cancelled", py::handle(gCancelled));
    py::register_exception_translator([](std::exception_ptr P) {
        try
        {
            if (P) std::rethrow_exception(P);
        }
        catch (const LibraryError& E)
        {
            PyObject* Cls = E.Code == SBR_ERROR_CANCELLED ? gCancelled : gSabreError;
            py::object Inst = py::reinterpret_steal<py::object>(PyObject_CallFunction(Cls, "s", E.Message.c_str()));
            if (!Inst) return; // the call set its own error
            Inst.attr("code") = int(E.Code);
            Inst.attr("name") = SBR_ResultString(E.Code);
            PyErr_SetObject(Cls, Inst.ptr());
        }
    });
}

} // namespace sabre_py

PYBIND11_MODULE(_sabre, M)
{
    using namespace sabre_py;
    M.doc() = "The compiled part of the sabre package (use `import sabre`).";
    BindErrors(M);
    M.attr("VERSION") = SBR_GetVersion();
    M.attr("MAX_DEPTH") = SBR_MAX_DEPTH;
    py::class_<Scene, ScenePtr> C(M, "Scene",
                                  "A sparse voxel octree scene. Build one with the Scene.from_* and Scene.* "
                                  "constructors; see the package documentation for the axis order and units.");
    C.def("close", &Scene::Close, "Free the scene now (it is freed anyway when the last reference goes). Any later "
                                  "call raises ValueError.");
    C.def_property_readonly("closed", &Scene::Closed, "True once close() was called.");
    BindBuild(M, C);
    BindEdit(C);
    BindRegion(C);
    BindRead(C);
    BindChannels(C);
    BindPalette(C);
    BindRender(M, C);
    BindWorld(M);
}
