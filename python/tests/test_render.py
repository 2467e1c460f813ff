"""Images: render() equals the C API's images byte for byte (render_ref.cpp, SBR_RenderImageCPU
and SBR_RenderImageGPU), is written in place, and rejects bad arguments."""
import math
import os
import subprocess

import numpy as np
import pytest

import sabre
from conftest import BUNNY

REF = os.environ.get("SABRE_RENDER_REF")
SHADINGS = ["full", "depth", "normals", "albedo"]


def c_api_image(tmp_path, scene, w, h, eye, target, fov, shading, gpu):
    if not REF:
        pytest.skip("SABRE_RENDER_REF is not set (run through ctest)")
    path = tmp_path / "scene.sbr"
    scene.save(str(path), sync=False)
    out = tmp_path / "image.raw"
    args = [REF, str(path), str(w), str(h), *map(repr, eye), *map(repr, target), repr(fov),
            str(SHADINGS.index(shading)), "1" if gpu else "0", str(out)]
    subprocess.run(args, check=True)
    return np.fromfile(out, dtype=np.uint8).reshape(h, w, 4)


@pytest.fixture(scope="module")
def bunny():
    return sabre.Scene.import_gltf(str(BUNNY), 7)


@pytest.mark.parametrize("shading", SHADINGS)
def test_cpu_render_equals_c_api(tmp_path, bunny, shading):
    eye, target, fov = (0.9, 0.7, -0.8), (0.05, 0.1, 0.0), math.radians(50)
    vmin, vmax, wmin, wmax = bunny.bounds()
    c = np.add(wmin, wmax) / 2
    eye = tuple(c + np.array(eye) * (wmax[0] - wmin[0]) * 1.5)
    target = tuple(c + np.array(target))
    cam = sabre.Camera.look_at(eye, target, fov_y=fov)
    img = bunny.render(cam, 96, 64, shading=shading)
    assert img.shape == (64, 96, 4) and img.dtype == np.uint8
    ref = c_api_image(tmp_path, bunny, 96, 64, eye, target, fov, shading, False)
    assert np.array_equal(img, ref)
    # a real image: the bunny covers part of it
    assert 0.05 < (img != img[0, 0]).any(axis=2).mean() < 0.95


def test_gpu_render_equals_c_api(tmp_path, bunny, gpu_available):
    if not gpu_available:
        with pytest.raises(sabre.SabreError, match="headless"):
            bunny.render(sabre.Camera.frame(bunny, 8, 8), 8, 8, gpu=True)
        return
    vmin, vmax, wmin, wmax = bunny.bounds()
    c = tuple(np.add(wmin, wmax) / 2)
    eye = tuple(np.array(c) + np.array([0.0, 0.2, -2.5]) * (wmax[0] - wmin[0]))
    cam = sabre.Camera.look_at(eye, c, fov_y=0.8)
    img = bunny.render(cam, 80, 60, gpu=True)
    ref = c_api_image(tmp_path, bunny, 80, 60, eye, c, 0.8, "full", True)
    assert np.array_equal(img, ref)
    # An edit reaches the GPU copy: the image follows the CPU renderer's change.
    before = img.copy()
    cpu_before = bunny.render(cam, 80, 60)
    bunny.brush("sphere", "remove", c, radius=0.3 * (wmax[0] - wmin[0]), world=True)
    after = bunny.render(cam, 80, 60, gpu=True)
    cpu_after = bunny.render(cam, 80, 60)
    assert not np.array_equal(cpu_before, cpu_after)
    assert not np.array_equal(before, after)
    ref_after = c_api_image(tmp_path, bunny, 80, 60, eye, c, 0.8, "full", True)
    assert np.array_equal(after, ref_after)


def test_render_in_place_and_depth():
    s = sabre.Scene.sphere(6)
    cam = sabre.Camera.frame(s, 40, 30)
    out = np.zeros((30, 40, 4), np.uint8)
    res = s.render(cam, 40, 30, out=out)
    assert res is out and np.shares_memory(res, out)
    assert np.array_equal(out, s.render(cam, 40, 30))
    rgba, depth = s.render(cam, 40, 30, depth=True, shading="depth")
    assert depth.shape == (30, 40) and depth.dtype == np.float32
    assert np.isinf(depth).any() and np.isfinite(depth).any()
    assert (rgba[np.isinf(depth)][:, :3] == 0).all()  # misses are black in depth shading
    own = s.render(cam, 40, 30)
    assert own.flags.owndata and own.flags.c_contiguous


def test_render_bad_inputs():
    s = sabre.Scene.sphere(4)
    cam = sabre.Camera.frame(s, 8, 8)
    with pytest.raises(ValueError):
        s.render(cam, 0, 8)
    with pytest.raises(ValueError):
        s.render(cam, 8, 8, shading="toon")
    with pytest.raises(ValueError):
        s.render(cam, 8, 8, out=np.zeros((8, 9, 4), np.uint8))
    with pytest.raises(TypeError):
        s.render(cam, 8, 8, out=np.zeros((8, 8, 4), np.float32))
    with pytest.raises(ValueError):
        s.render(cam, 8, 8, out=np.zeros((8, 16, 4), np.uint8)[:, ::2])
    with pytest.raises(ValueError):
        s.render(cam, 8, 8, light_dir=(0, float("nan"), 1))
    with pytest.raises(ValueError):
        sabre.Camera.look_at((0, 0, 0), (0, float("nan"), 1))
    with pytest.raises(sabre.SabreError):
        sabre.Camera.look_at((0, 0, 0), (0, 0, 0))  # no direction
    with pytest.raises(ValueError):
        sabre.Camera.frame(sabre.Scene.empty(4), 8, 8)
    with pytest.raises(TypeError):
        s.render("camera", 8, 8)


def test_write_png(tmp_path):
    img = np.zeros((5, 7, 4), np.uint8)
    img[..., 0] = 255
    img[..., 3] = 255
    p = tmp_path / "red.png"
    sabre.write_png(str(p), img)
    data = p.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and int.from_bytes(data[16:20], "big") == 7
    with pytest.raises(TypeError):
        sabre.write_png(str(p), np.zeros((5, 7, 3), np.uint8))
    with pytest.raises(sabre.SabreError):
        sabre.write_png(str(tmp_path / "no" / "dir.png"), img)


def test_gpu_without_egl_is_a_clear_error(tmp_path):
    # No EGL vendor library: the lazy context cannot be made, and the error says what is missing.
    import subprocess
    import sys

    code = ("import sabre\n"
            "s = sabre.Scene.sphere(4)\n"
            "try:\n"
            "    s.render(sabre.Camera.frame(s, 8, 8), 8, 8, gpu=True)\n"
            "    print('rendered')\n"
            "except sabre.SabreError as e:\n"
            "    print(e.name, e)\n"
            "print(s.render(sabre.Camera.frame(s, 8, 8), 8, 8).shape)\n")
    env = dict(os.environ, __EGL_VENDOR_LIBRARY_FILENAMES=str(tmp_path / "none.json"))
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    first, second = r.stdout.splitlines()[:2]
    assert first.startswith("SBR_ERROR_UNSUPPORTED") and "headless OpenGL 4.5 context through EGL" in first
    assert second == "(8, 8, 4)"  # the CPU renderer still works


def material_shell(rng):
    """A shell with a u8 "material" channel (mode), entries 0..7 of a random palette."""
    n = 32
    g = np.indices((n, n, n)).reshape(3, -1).T
    r = np.linalg.norm(g + 0.5 - n / 2, axis=1)
    coords = g[(r < 0.45 * n) & (r > 0.45 * n - 2)].astype(np.int32)
    material = ((coords[:, 0] // 4 + coords[:, 1] // 4 + coords[:, 2] // 4) % 8).astype(np.uint8)
    s = sabre.Scene.from_voxels(coords, 5, channels={"material": material}, reductions={"material": "mode"})
    p = s.palette
    p["albedo"][:8] = rng.random((8, 3), dtype=np.float32)
    s.palette = p
    return s


ALBEDO_SHADER = """vec3 sbr_user_shade(SbrHit H)
{
    return sbr_palette(sbr_channel_uint(H, SBR_CHANNEL_material, 0u)).Albedo;
}
"""


def test_user_shader_equals_the_built_in_shading(rng, gpu_available):
    # A user shader returning the material's palette albedo renders what albedo shading renders (the
    # CPU ray caster's image, >= 99.9% of pixels), on this thread's GPU copy and another's, and follows
    # a palette change. A shader that does not compile names its line and the previous one stays;
    # shading='user' without a shader, or on the CPU, is refused.
    if not gpu_available:
        pytest.skip("no headless OpenGL 4.5 context")
    s = material_shell(rng)
    cam = sabre.Camera.frame(s, 96, 72)
    with pytest.raises(sabre.SabreError, match="SBR_SHADING_USER|shader"):
        s.render(cam, 96, 72, gpu=True, shading="user")
    s.set_render_shader(ALBEDO_SHADER)
    user = s.render(cam, 96, 72, gpu=True, shading="user")
    cpu = s.render(cam, 96, 72, shading="albedo")
    assert (user == cpu).all(axis=2).mean() >= 0.999
    assert len(np.unique(cpu.reshape(-1, 4), axis=0)) > 4  # several materials in view
    with pytest.raises(sabre.SabreError, match="user shader line 3"):
        s.set_render_shader("vec3 sbr_user_shade(SbrHit H)\n{\n    return vec3(1.0) +;\n}\n")
    assert (s.render(cam, 96, 72, gpu=True, shading="user") == user).all()
    # Another thread's GPU copy gets the shader at its first render.
    import threading
    out = {}
    t = threading.Thread(target=lambda: out.setdefault("img", s.render(cam, 96, 72, gpu=True, shading="user")))
    t.start()
    t.join()
    assert (out["img"] == user).all()
    # A palette change reaches the user shader too.
    p = s.palette
    p["albedo"][:8] = p["albedo"][:8][::-1]
    s.palette = p
    s.set_render_shader(ALBEDO_SHADER)
    again = s.render(cam, 96, 72, gpu=True, shading="user")
    assert (again == s.render(cam, 96, 72, shading="albedo")).all(axis=2).mean() >= 0.999
    assert not (again == user).all()
    s.set_render_shader(None)
    with pytest.raises(sabre.SabreError):
        s.render(cam, 96, 72, gpu=True, shading="user")
    with pytest.raises(ValueError, match="gpu=True"):
        s.render(cam, 96, 72, shading="user")
