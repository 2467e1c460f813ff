"""Shared fixtures of the binding's tests. Run by ctest (label `python`) with PYTHONPATH set to
<build>/python, SABRE_RENDER_REF (the C API's renderer, render_ref.cpp) and SABRE_SOURCE_DIR."""
import os
import pathlib

import numpy as np
import pytest

import sabre

SOURCE_DIR = pathlib.Path(os.environ.get("SABRE_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
BUNNY = SOURCE_DIR / "assets" / "bunny.glb"


def dense_of(scene):
    """The scene's occupancy as a dense bool array [x, y, z], from its voxel list."""
    n = scene.size
    grid = np.zeros((n, n, n), dtype=bool)
    coords, _ = scene.voxels()
    grid[coords[:, 0], coords[:, 1], coords[:, 2]] = True
    return grid


def all_coords(n):
    """Every voxel coordinate of an n^3 grid, (n^3, 3) int32, in [x, y, z] C order of a dense array."""
    return np.ascontiguousarray(np.argwhere(np.ones((n, n, n), dtype=bool)), dtype=np.int32)


@pytest.fixture
def rng():
    return np.random.default_rng(1234)


@pytest.fixture(scope="session")
def gpu_available():
    """True when a headless EGL context with OpenGL 4.5 can be made (llvmpipe counts)."""
    if os.environ.get("SABRE_WITH_GL", "1") in ("0", "OFF", "FALSE", ""):
        return False
    s = sabre.Scene.sphere(4)
    try:
        s.render(sabre.Camera.frame(s, 8, 8), 8, 8, gpu=True)
        return True
    except sabre.SabreError:
        return False
    finally:
        s.close()
