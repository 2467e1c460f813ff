"""Sabre from Python: sparse voxel octree scenes with a numpy-first API.

Axis order and units (the one convention of the whole package)
--------------------------------------------------------------
* A voxel is named by integer coordinates ``(x, y, z)``, each in ``[0, scene.size)``
  (``scene.size == 2**scene.depth``). Coordinate arrays are ``(N, 3)``, columns x, y, z.
* A dense volume is indexed ``volume[x, y, z]`` (x first: ``volume.shape == (X, Y, Z)``), so
  ``np.argwhere(volume)`` gives exactly the coordinates ``Scene.from_dense(volume)`` stores.
* ``y`` is up for the built-in terrain, the cameras and the lighting.
* World positions are float64 ``(x, y, z)``: ``world = scene.origin + voxel * scene.voxel_size``;
  voxel ``(i, j, k)`` spans ``[i, i+1) x [j, j+1) x [k, k+1)`` voxels, its centre at ``i + 0.5``...
  Brushes take centres and sizes in voxels (``world=True``: world units); cameras and rays are in
  world units.
* Colours are linear RGBA8: ``(N, 4)`` uint8 arrays (or ``(N,)`` uint32 with R in the low byte);
  a single colour is a tuple of 3 or 4 integers 0..255. Rendered images are sRGB-encoded
  ``(height, width, 4)`` uint8 arrays, row 0 at the top. Normals are ``(N, 3)`` float32.
* ``scene.voxels()`` returns the coordinates in Morton order with their channels, and
  ``Scene.empty(depth, ...).insert(coords, **channels)`` rebuilds exactly the same voxels.

Errors from the library raise :class:`SabreError` (``str(e)`` is the library's message, ``e.code``
and ``e.name`` the result code); a progress callback that returns True raises :class:`Cancelled`.
Bad arguments raise ``TypeError`` (dtype) or ``ValueError`` (shape, NaN, a closed scene).

Worlds (:class:`World`): unbounded worlds of tiles streamed within a memory budget, in 64-bit
world voxel coordinates (``(N, 3)`` int64 arrays; a camera's eye is three Python ints plus an
offset). A world's calls run one at a time; a Python generator's functions are called from the
world's worker threads, each call taking the GIL.

Threads: every long call releases the GIL. Readers of a scene (query, raycast, voxels, render,
save, copy_region, palette, and paste of its source) may run on it from several threads at once;
edits (paste into it included, and setting the palette) wait for them and hold it alone.

The material palette (``Scene.palette``): a ``(256,)`` numpy structured array with the C layout of
``sbr_palette_entry`` (``albedo`` (3,) float32 linear RGB, ``roughness``, ``metalness`` float32,
``emission`` (3,) float32, ``user`` uint32), so ``palette["albedo"]`` is ``(256, 3)``. Getting it
returns a copy; assign it back (or a real ``(256, 9)`` array of albedo, roughness, metalness,
emission, which keeps the user words), or ``set_palette(entries, first)`` for part of it.
"""

from ._sabre import (  # noqa: F401
    EMPTY,
    FULL,
    MAX_DEPTH,
    PARTIAL,
    VERSION,
    Camera,
    Cancelled,
    SabreError,
    Scene,
    World,
    WorldCamera,
    w8_terrain_height,
    write_png,
)

__all__ = [
    "EMPTY",
    "PARTIAL",
    "FULL",
    "MAX_DEPTH",
    "VERSION",
    "Camera",
    "Cancelled",
    "SabreError",
    "Scene",
    "World",
    "WorldCamera",
    "w8_terrain_height",
    "write_png",
    "load",
    "voxel_to_world",
]

# A world's workers may need the GIL while they stop: close the open worlds before the
# interpreter goes.
import atexit as _atexit

from ._sabre import _close_worlds

_atexit.register(_close_worlds)

__version__ = "%d.%d.%d" % (VERSION // 10000, VERSION // 100 % 100, VERSION % 100)


def load(path, **kwargs):
    """Read a scene file: the same as ``Scene.load(path, **kwargs)``."""
    return Scene.load(path, **kwargs)


def voxel_to_world(scene, coords):
    """World positions ((N, 3) float64) of the minimum corners of (N, 3) voxel coordinates; add
    ``0.5 * scene.voxel_size`` for their centres."""
    import numpy as np

    c = np.asarray(coords)
    if c.ndim != 2 or c.shape[1] != 3:
        raise ValueError("sabre: coords must have shape (N, 3)")
    return np.asarray(scene.origin, dtype=np.float64) + c.astype(np.float64) * scene.voxel_size
