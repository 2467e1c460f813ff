#!/usr/bin/python3
"""The Python binding against the C calls it wraps, in the same process (docs/PERFORMANCE.md,
section "Python"):

  PY_W3B  W3's 1,000,000 coordinates (bench.h's EditGen, seed 42, d = 10) inserted into the W2 shell
          (no attributes) and then deleted, from an (N, 3) int32 numpy array: Scene.insert /
          Scene.delete against SBR_InsertVoxels / SBR_DeleteVoxels called through ctypes on
          libsabre.so with the same array (W3B's "batch" variant);
  PY_W4   the W4 close camera (1280 x 720, depth shading, LOD off, with the depth image, d = 10):
          Scene.render into numpy against SBR_RenderImageCPU through ctypes into a numpy buffer.

Both sides start from the same scene (the binding's scene file image, loaded by each), run one
after the other --rounds times, --reps each, and are timed by wall clock and by the process's CPU
time (the figure to compare on a loaded machine). One JSON line per workload: the best of each
side and their ratio.

    /usr/bin/python3 bench/python_bench.py [--build build] [--reps 3] [--rounds 3] [--threads 1]
"""
import argparse
import ctypes as C
import json
import math
import pathlib
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]


def w3_coordinates(depth, count, seed=42):
    """bench.h's EditGen: xorshift64 (13, 7, 17), (s >> 11) % N, x then y then z."""
    n, s, mask = 1 << depth, seed, (1 << 64) - 1
    out = np.empty(3 * count, dtype=np.int32)
    for i in range(3 * count):
        s ^= (s << 13) & mask
        s ^= s >> 7
        s ^= (s << 17) & mask
        out[i] = (s >> 11) % n
    return out.reshape(count, 3)


class DVec3(C.Structure):
    _fields_ = [("X", C.c_double), ("Y", C.c_double), ("Z", C.c_double)]


class V3(C.Structure):
    _fields_ = [("X", C.c_float), ("Y", C.c_float), ("Z", C.c_float)]


class ViewData(C.Structure):  # sbr_view_data
    _fields_ = [("Position", DVec3), ("Forward", DVec3), ("Right", DVec3), ("Up", DVec3), ("FovY", C.c_double),
                ("Width", C.c_uint32), ("Height", C.c_uint32)]


class RenderOptions(C.Structure):  # sbr_render_options
    _fields_ = [("Shading", C.c_int), ("LodPixels", C.c_double), ("Threads", C.c_uint32), ("LightDir", V3),
                ("SkyColour", V3), ("Shadows", C.c_uint32), ("HasBackground", C.c_uint32), ("Background", V3)]


class BatchOptions(C.Structure):  # sbr_batch_options
    _fields_ = [("Threads", C.c_uint32), ("SkipOutOfRange", C.c_uint32)]


class BatchResult(C.Structure):  # sbr_batch_result
    _fields_ = [("VoxelsChanged", C.c_uint64), ("EntriesSkipped", C.c_uint64)]


class CApi:
    def __init__(self, path):
        self.lib = L = C.CDLL(str(path))
        L.SBR_LoadSceneFromMemory.argtypes = [C.c_char_p, C.c_size_t, C.c_void_p, C.POINTER(C.c_void_p)]
        L.SBR_DestroyScene.argtypes = [C.c_void_p]
        L.SBR_InsertVoxels.argtypes = [C.c_void_p, C.c_void_p, C.c_size_t, C.c_void_p, C.POINTER(BatchOptions),
                                       C.POINTER(BatchResult)]
        L.SBR_DeleteVoxels.argtypes = [C.c_void_p, C.c_void_p, C.c_size_t, C.POINTER(BatchOptions),
                                       C.POINTER(BatchResult)]
        L.SBR_RenderImageCPU.argtypes = [C.c_void_p, C.POINTER(ViewData), C.POINTER(RenderOptions), C.c_void_p,
                                         C.c_void_p, C.c_void_p]
        L.SBR_GetLastError.restype = C.c_char_p

    def check(self, r):
        if r != 0:
            raise RuntimeError(self.lib.SBR_GetLastError().decode())

    def load(self, data):
        s = C.c_void_p()
        self.check(self.lib.SBR_LoadSceneFromMemory(data, len(data), None, C.byref(s)))
        return s


def timed(fn):
    w0, c0 = time.perf_counter(), time.process_time()
    r = fn()
    return (time.perf_counter() - w0) * 1e3, (time.process_time() - c0) * 1e3, r


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--build", default=str(ROOT / "build"), help="the CMake build folder")
    p.add_argument("--reps", type=int, default=3)
    p.add_argument("--rounds", type=int, default=3, help="C runs and Python runs, alternating")
    p.add_argument("--threads", type=int, default=1)
    a = p.parse_args()
    build = pathlib.Path(a.build)
    sys.path.insert(0, str(build / "python"))
    import sabre

    api = CApi(build / "libsabre.so")
    t, d, count = a.threads, 10, 1_000_000
    n = 1 << d
    coords = w3_coordinates(d, count)
    shell = sabre.Scene.sphere(d, centre=(n / 2, n / 2, n / 2), radius=0.45 * n, shell=True, colour=False,
                               normals=False)
    image = shell.to_bytes()
    before = shell.stats()["voxels"]
    opts = BatchOptions(t, 0)

    # ---- PY_W3B
    res = {k: [] for k in ("py_ins", "py_del", "c_ins", "c_del")}
    ok = True
    for _ in range(a.rounds):
        for _ in range(a.reps):
            s = api.load(image)
            r = BatchResult()
            res["c_ins"].append(timed(lambda: api.check(api.lib.SBR_InsertVoxels(
                s, coords.ctypes.data, count, None, C.byref(opts), C.byref(r))))[:2])
            ok = ok and r.VoxelsChanged == 4997846 - before
            res["c_del"].append(timed(lambda: api.check(api.lib.SBR_DeleteVoxels(
                s, coords.ctypes.data, count, C.byref(opts), C.byref(r))))[:2])
            ok = ok and r.VoxelsChanged == 4997846 - 3998763
            api.lib.SBR_DestroyScene(s)
        for _ in range(a.reps):
            s = sabre.Scene.from_bytes(image)
            w, c, r1 = timed(lambda: s.insert(coords, threads=t))
            res["py_ins"].append((w, c))
            ok = ok and r1["changed"] == 4997846 - before and s.stats()["voxels"] == 4997846
            w, c, r2 = timed(lambda: s.delete(coords, threads=t))
            res["py_del"].append((w, c))
            ok = ok and r2["changed"] == 4997846 - 3998763 and s.stats()["voxels"] == 3998763
            s.close()

    def best(key, i):
        return min(x[i] for x in res[key]) * 1e6 / count  # ns per entry

    out = {"workload": "PY_W3B", "d": d, "entries": count, "threads": t, "rounds": a.rounds, "reps": a.reps,
           "peer": "SBR_InsertVoxels/SBR_DeleteVoxels through ctypes, same array", "count_ok": ok}
    for op in ("ins", "del"):
        out[f"py_{op}_cpu_ns"] = best(f"py_{op}", 1)
        out[f"c_{op}_cpu_ns"] = best(f"c_{op}", 1)
        out[f"{op}_cpu_ratio"] = out[f"py_{op}_cpu_ns"] / out[f"c_{op}_cpu_ns"]
        out[f"py_{op}_wall_ns"] = best(f"py_{op}", 0)
        out[f"c_{op}_wall_ns"] = best(f"c_{op}", 0)
        out[f"{op}_wall_ratio"] = out[f"py_{op}_wall_ns"] / out[f"c_{op}_wall_ns"]
    print(json.dumps(out))

    # ---- PY_W4
    w, h = 1280, 720
    fov = 60.0 * math.pi / 180.0
    cam = sabre.Camera.look_at((0.5, 0.62, -0.25), (0.5, 0.5, 0.5), (0, 1, 0), fov_y=fov)
    c_scene = api.load(image)
    view = ViewData(DVec3(*cam.position), DVec3(*cam.forward), DVec3(*cam.right), DVec3(*cam.up), fov, w, h)
    ro = RenderOptions()
    ro.Shading = 1  # SBR_SHADING_DEPTH
    ro.Threads = t
    c_rgba = np.empty((h, w, 4), np.uint8)
    c_depth = np.empty((h, w), np.float32)
    py, cc = [], []
    for _ in range(a.rounds):
        for _ in range(a.reps):
            cc.append(timed(lambda: api.check(api.lib.SBR_RenderImageCPU(
                c_scene, C.byref(view), C.byref(ro), c_rgba.ctypes.data, c_depth.ctypes.data, None)))[:2])
        for _ in range(a.reps):
            wl, cp, img = timed(lambda: shell.render(cam, w, h, shading="depth", threads=t, depth=True))
            py.append((wl, cp))
    rgba, depth = img
    same = bool(np.array_equal(rgba, c_rgba) and np.array_equal(depth, c_depth))
    api.lib.SBR_DestroyScene(c_scene)
    out = {"workload": "PY_W4", "d": d, "camera": "close", "width": w, "height": h, "threads": t,
           "rounds": a.rounds, "reps": a.reps, "peer": "SBR_RenderImageCPU through ctypes into numpy",
           "py_cpu_ms": min(x[1] for x in py), "c_cpu_ms": min(x[1] for x in cc),
           "py_wall_ms": min(x[0] for x in py), "c_wall_ms": min(x[0] for x in cc),
           "hits": int(np.isfinite(depth).sum()), "images_equal": same}
    out["cpu_ratio"] = out["py_cpu_ms"] / out["c_cpu_ms"]
    out["wall_ratio"] = out["py_wall_ms"] / out["c_wall_ms"]
    print(json.dumps(out))


if __name__ == "__main__":
    main()
