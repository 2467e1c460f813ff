// Cameras and images: Camera (sbr_view_data without the image size), render() on the CPU or, with
// gpu=True, through a headless EGL context that each thread gets for a scene the first time it
// renders it on the GPU, and write_png.
#include "binding.h"

#include <cmath>

namespace sabre_py {
namespace {

sbrv3 LinearArg(const py::handle& V, const char* Name)
{
    const uint32_t P = ColourArg(V, Name);
    return sbrv3{float(P & 255u) / 255.0f, float(P >> 8 & 255u) / 255.0f, float(P >> 16 & 255u) / 255.0f};
}

sbr_shading Shading(const std::string& S)
{
    if (S == "full") return SBR_SHADING_FULL;
    if (S == "depth") return SBR_SHADING_DEPTH;
    if (S == "normals") return SBR_SHADING_NORMALS;
    if (S == "albedo") return SBR_SHADING_ALBEDO;
    if (S == "user") return SBR_SHADING_USER;
    throw py::value_error("sabre: shading must be 'full', 'depth', 'normals', 'albedo' or 'user', not '" + S + "'");
}

} // namespace

sbr_render_options RenderOptionsArg(const std::string& ShadingName, double LodPixels, bool Shadows,
                                    const py::object& LightDir, const py::object& Sky, const py::object& Background,
                                    unsigned Threads)
{
    if (!std::isfinite(LodPixels) || LodPixels < 0) throw py::value_error("sabre: lod_pixels must be finite and >= 0");
    sbr_render_options O{};
    O.Shading = Shading(ShadingName);
    O.LodPixels = LodPixels;
    O.Threads = Threads;
    O.Shadows = Shadows;
    if (!LightDir.is_none())
    {
        const sbr_dvec3 L = Vec3Arg(LightDir, "light_dir");
        O.LightDir = sbrv3{float(L.X), float(L.Y), float(L.Z)};
    }
    if (!Sky.is_none()) O.SkyColour = LinearArg(Sky, "sky");
    if (!Background.is_none())
    {
        O.HasBackground = 1;
        O.Background = LinearArg(Background, "background");
    }
    return O;
}

namespace {

// sbr_view_data's camera part; the image size is given to each render.
struct Camera
{
    sbr_dvec3 Position{0, 0, 0}, Forward{0, 0, 1}, Right{1, 0, 0}, Up{0, 1, 0};
    double FovY = 0;
};

sbr_view_data View(const Camera& C, uint32_t W, uint32_t H)
{
    sbr_view_data V{};
    V.Position = C.Position;
    V.Forward = C.Forward;
    V.Right = C.Right;
    V.Up = C.Up;
    V.FovY = C.FovY;
    V.Width = W;
    V.Height = H;
    return V;
}

Camera FromView(const sbr_view_data& V)
{
    Camera C;
    C.Position = V.Position;
    C.Forward = V.Forward;
    C.Right = V.Right;
    C.Up = V.Up;
    C.FovY = V.FovY;
    return C;
}

py::tuple Tuple3(const sbr_dvec3& V)
{
    return py::make_tuple(V.X, V.Y, V.Z);
}

py::object Render(Scene& S, const Camera& Cam, int W, int H, bool Gpu, const std::string& ShadingName, double LodPixels,
                  bool Shadows, const py::object& LightDir, const py::object& Sky, const py::object& Background,
                  unsigned Threads, bool WantDepth, const py::object& Out)
{
    if (W < 1 || H < 1 || W > 16384 || H > 16384) throw py::value_error("sabre: width and height must be 1..16384");
    const sbr_render_options O = RenderOptionsArg(ShadingName, LodPixels, Shadows, LightDir, Sky, Background, Threads);
    if (O.Shading == SBR_SHADING_USER && !Gpu)
        throw py::value_error("sabre: shading='user' needs gpu=True (the shader of set_render_shader; the CPU renderer's "
                              "user shading is a C callback, sbr_render_options.ShadeFn)");
    py::array_t<uint8_t, py::array::c_style> Rgba;
    if (Out.is_none())
        Rgba = NewArray<uint8_t>({H, W, 4});
    else
    {
        // The caller's array, written in place: it must be exactly (H, W, 4) uint8 and C-contiguous.
        if (!py::isinstance<py::array>(Out)) throw py::type_error("sabre: out must be a numpy array");
        py::array A = py::reinterpret_borrow<py::array>(Out);
        if (!A.dtype().is(py::dtype::of<uint8_t>())) throw py::type_error("sabre: out must be uint8");
        if (A.ndim() != 3 || A.shape(0) != H || A.shape(1) != W || A.shape(2) != 4)
            throw py::value_error("sabre: out must have shape (height, width, 4)");
        if (!(A.flags() & py::array::c_style)) throw py::value_error("sabre: out must be C-contiguous");
        if (!A.writeable()) throw py::value_error("sabre: out must be writeable");
        Rgba = py::reinterpret_borrow<py::array_t<uint8_t, py::array::c_style>>(A);
    }
    py::array_t<float, py::array::c_style> Depth;
    if (WantDepth) Depth = NewArray<float>({H, W});
    const sbr_view_data V = View(Cam, uint32_t(W), uint32_t(H));
    {
        uint8_t* P = Rgba.mutable_data();
        float* D = WantDepth ? Depth.mutable_data() : nullptr;
        py::gil_scoped_release NoGil;
        auto L = S.Read();
        if (Gpu)
        {
            sbr_render_data* RD = S.GpuForThisThread();
            sbr_gpu_target T{};
            T.RGBA = P;
            T.Depth = D;
            Check(SBR_DrawRenderData(RD, &V, &O, &T, nullptr));
        }
        else
            Check(SBR_RenderImageCPU(S.Handle(), &V, &O, P, D, nullptr));
    }
    if (WantDepth) return py::make_tuple(Rgba, Depth);
    return std::move(Rgba);
}

} // namespace

void BindRender(py::module_& M, py::class_<Scene, ScenePtr>& C)
{
    using namespace py::literals;
    py::class_<Camera> Cam(M, "Camera",
                           "A pinhole camera in world units: position, unit forward, right and up vectors, and the "
                           "vertical field of view fov_y in radians (0: 60 degrees). Image row 0 is at the top.");
    Cam.def(py::init([](const py::object& Position, const py::object& Forward, const py::object& Right,
                        const py::object& Up, double FovY) {
                Camera K;
                K.Position = Vec3Arg(Position, "position");
                K.Forward = Vec3Arg(Forward, "forward");
                K.Right = Vec3Arg(Right, "right");
                K.Up = Vec3Arg(Up, "up");
                if (!std::isfinite(FovY) || FovY < 0) throw py::value_error("sabre: fov_y must be finite and >= 0");
                K.FovY = FovY;
                return K;
            }),
            "position"_a, "forward"_a, "right"_a, "up"_a, "fov_y"_a = 0.0);
    Cam.def_static(
        "look_at",
        [](const py::object& Eye, const py::object& Target, const py::object& Up, double FovY) {
            sbr_view_data V{};
            V.FovY = FovY;
            Check(SBR_LookAt(&V, Vec3Arg(Eye, "eye"), Vec3Arg(Target, "target"), Vec3Arg(Up, "up")));
            return FromView(V);
        },
        "eye"_a, "target"_a, "up"_a = py::make_tuple(0, 1, 0), "fov_y"_a = 0.0,
        "A camera at eye looking at target (SBR_LookAt), world units.");
    Cam.def_static(
        "frame",
        [](const Scene& S, int W, int H, const py::object& Direction, const py::object& Up, double Fill, double FovY) {
            if (W < 1 || H < 1) throw py::value_error("sabre: width and height must be >= 1");
            sbr_occupied_bounds B{};
            Reading(S, [&](const sbr_svo* H) { return SBR_GetOccupiedBounds(H, &B); });
            if (B.Empty) throw py::value_error("sabre: Camera.frame: the scene is empty");
            sbr_view_data V{};
            V.Width = uint32_t(W);
            V.Height = uint32_t(H);
            V.FovY = FovY;
            Check(SBR_FrameView(&V, B.Min, B.Max, Vec3Arg(Direction, "direction"), Vec3Arg(Up, "up"), Fill));
            return FromView(V);
        },
        "scene"_a, "width"_a, "height"_a, "direction"_a = py::make_tuple(-0.6, -0.45, 0.65),
        "up"_a = py::make_tuple(0, 1, 0), "fill"_a = 0.0, "fov_y"_a = 0.0,
        "A camera looking along direction that frames the scene's occupied voxels (SBR_FrameView) in an image of "
        "width x height (fill: the share of the image the box spans, 0: 0.9).");
    Cam.def_property_readonly("position", [](const Camera& K) { return Tuple3(K.Position); });
    Cam.def_property_readonly("forward", [](const Camera& K) { return Tuple3(K.Forward); });
    Cam.def_property_readonly("right", [](const Camera& K) { return Tuple3(K.Right); });
    Cam.def_property_readonly("up", [](const Camera& K) { return Tuple3(K.Up); });
    Cam.def_property_readonly("fov_y", [](const Camera& K) { return K.FovY; });
    Cam.def("__repr__", [](const Camera& K) {
        return "Camera(position=" + std::string(py::repr(Tuple3(K.Position))) + ", forward=" +
               std::string(py::repr(Tuple3(K.Forward))) + ", fov_y=" + std::to_string(K.FovY) + ")";
    });

    C.def("render", &Render, "camera"_a, "width"_a, "height"_a, py::kw_only(), "gpu"_a = false, "shading"_a = "full",
          "lod_pixels"_a = 0.0, "shadows"_a = false, "light_dir"_a = py::none(), "sky"_a = py::none(),
          "background"_a = py::none(), "threads"_a = 0, "depth"_a = false, "out"_a = py::none(),
          "Ray cast an image: an (height, width, 4) uint8 RGBA array (sRGB-encoded colours, row 0 at the top), "
          "written by the library in place (into out when given: (height, width, 4) uint8, C-contiguous, returned "
          "as is). With depth=True returns (rgba, depth), depth (height, width) float32 world distances (inf on a "
          "miss). shading: 'full', 'depth', 'normals' or 'albedo'; sky, background: RGB 0..255 (linear). "
          "gpu=False: the CPU ray caster (SBR_RenderImageCPU). gpu=True: the OpenGL compute renderer; the first "
          "GPU render of a scene on a thread creates a headless EGL context and the scene's GPU copy for that "
          "thread (kept until the scene is closed, re-uploaded after edits); without a usable EGL/OpenGL 4.5 "
          "driver it raises SabreError saying so. The images of both equal the C API's byte for byte. "
          "shading='user' (gpu=True only) runs the shader of set_render_shader.");
    C.def(
        "set_render_shader",
        [](Scene& S, const py::object& Source) {
            const bool Remove = Source.is_none();
            const std::string Text = Remove ? std::string() : py::cast<std::string>(Source);
            py::gil_scoped_release NoGil;
            auto L = S.Read();
            S.SetUserShader(Remove ? nullptr : Text.c_str());
        },
        "source"_a,
        "The GPU user shading of render(gpu=True, shading='user') (SBR_SetRenderShader): GLSL 4.50 defining "
        "vec3 sbr_user_shade(SbrHit H), the linear RGB of a hit, with the helpers sbr_channel_uint, "
        "sbr_channel_float, sbr_channel_raw, sbr_palette and SBR_CHANNEL_<name> (sabre.h, SBR_SetRenderShader). "
        "Compiled at once, on this thread's GPU copy (created as render(gpu=True) does): a source that does not "
        "compile raises SabreError naming its line ('user shader line N: ...') and the previous shader stays. "
        "None removes the shader.");

    M.def(
        "write_png",
        [](const std::string& Path, const py::array& Rgba) {
            if (!Rgba.dtype().is(py::dtype::of<uint8_t>()) || Rgba.ndim() != 3 || Rgba.shape(2) != 4)
                throw py::type_error("sabre: write_png needs an (height, width, 4) uint8 array");
            py::array_t<uint8_t, py::array::c_style> A = py::array_t<uint8_t, py::array::c_style | py::array::forcecast>(Rgba);
            const uint32_t H = uint32_t(A.shape(0)), W = uint32_t(A.shape(1));
            sbr_result R;
            {
                const uint8_t* P = A.data();
                py::gil_scoped_release NoGil;
                R = SBR_WritePNG(Path.c_str(), P, W, H);
            }
            Check(R);
        },
        "path"_a, "rgba"_a, "Write an (height, width, 4) uint8 RGBA array as a PNG file (SBR_WritePNG).");
}

} // namespace sabre_py
