"""Readers: query, raycast (against a brute-force slab test over every voxel), world_to_voxel,
bounds, stats, zero-copy outputs, and their bad inputs."""
import numpy as np
import pytest

import sabre
from conftest import all_coords


def brute_force_rays(coords, origin, voxel_size, o, d):
    """Entry distance of each ray into the nearest occupied voxel box (slab test over every voxel)."""
    lo = origin + coords.astype(np.float64) * voxel_size  # (V, 3)
    hi = lo + voxel_size
    dn = d / np.linalg.norm(d, axis=1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / dn  # (R, 3)
        t1 = (lo[None, :, :] - o[:, None, :]) * inv[:, None, :]
        t2 = (hi[None, :, :] - o[:, None, :]) * inv[:, None, :]
    t1 = np.nan_to_num(t1, nan=-np.inf)
    t2 = np.nan_to_num(t2, nan=np.inf)
    tmin = np.minimum(t1, t2).max(axis=2)
    tmax = np.maximum(t1, t2).min(axis=2)
    hit = (tmax >= np.maximum(tmin, 0)) & (tmax > 0)
    entry = np.where(hit, np.maximum(tmin, 0), np.inf)
    best = entry.min(axis=1)
    which = entry.argmin(axis=1)
    with np.errstate(invalid="ignore"):
        unique = (np.abs(entry - best[:, None]) < 1e-9).sum(axis=1) == 1
    return best, which, unique


def test_raycast_matches_brute_force(rng):
    mask = rng.random((16, 16, 16)) < 0.04
    s = sabre.Scene.from_dense(mask, origin=(-1.0, 2.0, 0.5), voxel_size=0.125)
    coords, _ = s.voxels()
    centre = np.array(s.origin) + 8 * 0.125
    o = centre + rng.normal(size=(300, 3)) * 3.0
    d = centre + rng.normal(size=(300, 3)) * 0.5 - o
    r = s.raycast(o, d)
    best, which, unique = brute_force_rays(coords, np.array(s.origin), 0.125, o, d)
    assert np.array_equal(r["hit"], np.isfinite(best))
    h = r["hit"]
    assert h.sum() > 20
    assert np.allclose(r["distance"][h], best[h], atol=1e-9)
    assert np.isinf(r["distance"][~h]).all() and (r["voxel"][~h] == -1).all()
    u = h & unique
    assert np.array_equal(r["voxel"][u], coords[which[u]])
    assert (np.abs(r["face_normal"][h]).sum(axis=1) <= 1).all()
    # max_distance cuts the rays
    cut = s.raycast(o, d, max_distance=1e-3)
    assert not (cut["hit"] & (best > 1e-3 + 1e-9)).any()


def test_raycast_bad_inputs():
    s = sabre.Scene.sphere(4)
    o = np.zeros((2, 3))
    d = np.ones((2, 3))
    with pytest.raises(ValueError, match="not finite"):
        s.raycast(np.array([[0.0, np.nan, 0.0], [0, 0, 0]]), d)
    with pytest.raises(ValueError, match="not finite"):
        s.raycast(o, np.array([[np.inf, 1, 1], [1, 1, 1]]))
    with pytest.raises(ValueError, match="zero"):
        s.raycast(o, np.zeros((2, 3)))
    with pytest.raises(ValueError):
        s.raycast(o, np.ones((3, 3)))
    with pytest.raises(ValueError):
        s.raycast(np.zeros((2, 2)), np.ones((2, 2)))
    with pytest.raises(TypeError):
        s.raycast(np.array([["a", "b", "c"]]), d[:1])
    with pytest.raises(ValueError):
        s.raycast(o, d, max_distance=-1)
    # float32 and non-contiguous inputs are read as float64
    r = s.raycast(np.full((2, 3), -1.0, np.float32), np.ones((2, 6))[:, ::2])
    assert r["hit"].all()


def test_query_zero_copy_and_values():
    s = sabre.Scene.box(4, (0, 0, 0), (8, 16, 16), colour=(9, 8, 7))
    q = s.query(all_coords(16))
    assert q["occupied"].dtype == bool and q["depth"].dtype == np.uint8
    assert q["occupied"].sum() == 8 * 16 * 16
    # Coarse leaves: the 8x16x16 half is stored as two 8^3 leaves at depth 1 of 4.
    assert set(q["depth"][q["occupied"]].tolist()) == {1}
    assert (q["colour"][q["occupied"]] == (9, 8, 7, 255)).all()
    # the colour array is a view of the buffer the library wrote (no copy)
    assert q["colour"].base is not None and q["colour"].base.dtype == np.uint32
    # int32 C-contiguous coordinates are passed in place: the same pointer as numpy's
    c = all_coords(16)
    assert c.dtype == np.int32 and c.flags.c_contiguous
    with pytest.raises(sabre.SabreError) as e:
        s.query(np.array([[0, 0, 16]], np.int32))
    assert e.value.name == "SBR_ERROR_OUT_OF_RANGE"
    q2 = s.query(np.array([[0, 0, 16], [1, 1, 1]], np.int32), skip_out_of_range=True)
    assert q2["skipped"] == 1 and not q2["occupied"][0] and q2["occupied"][1]
    with pytest.raises(TypeError):
        s.query(np.zeros((1, 3), np.float64))
    with pytest.raises(ValueError):
        s.query(np.zeros((1, 3, 1), np.int32))


def test_voxels_zero_copy_and_order():
    s = sabre.Scene.sphere(5)
    coords, ch = s.voxels()
    assert coords.dtype == np.int32 and coords.flags.c_contiguous and coords.flags.owndata
    assert ch["colour"].dtype == np.uint8 and ch["colour"].base is not None  # a view of the uint32 list
    assert ch["normal"].dtype == np.float32 and ch["normal"].shape == (len(coords), 3)
    # Morton order: interleave the bits and check they increase
    def morton(c):
        code = np.zeros(len(c), np.uint64)
        for b in range(5):
            for a in range(3):
                code |= ((c[:, a].astype(np.uint64) >> np.uint64(b)) & np.uint64(1)) << np.uint64(3 * b + a)
        return code
    m = morton(coords)
    assert (np.diff(m.astype(np.int64)) > 0).all()


def test_world_to_voxel_and_bounds():
    s = sabre.Scene.box(4, (2, 3, 4), (5, 6, 7), origin=(10.0, 20.0, 30.0), voxel_size=0.5)
    p = np.array([[10.0, 20.0, 30.0], [10.26, 21.6, 37.99]])
    assert s.world_to_voxel(p).tolist() == [[0, 0, 0], [0, 3, 15]]
    w = sabre.voxel_to_world(s, np.array([[0, 3, 15]]))
    assert w.tolist() == [[10.0, 21.5, 37.5]]
    with pytest.raises(ValueError, match="not finite"):
        s.world_to_voxel(np.array([[np.nan, 0, 0]]))
    with pytest.raises(sabre.SabreError) as e:
        s.world_to_voxel(np.array([[0.0, 0, 0]]))
    assert e.value.name == "SBR_ERROR_OUT_OF_RANGE" and "entry 0" in str(e.value)
    vmin, vmax, wmin, wmax = s.bounds()
    assert vmin == (2, 3, 4) and vmax == (4, 5, 6)
    assert wmin == (11.0, 21.5, 32.0) and wmax == (12.5, 23.0, 33.5)
    st = s.stats()
    assert st["voxels"] == 27 and st["total_bytes"] > 0


def test_channel_scene_saves_and_loads(rng, tmp_path):
    # A u8 and an f32 channel (a vector of 2) on random voxels: the values read back equal the
    # arrays given, before and after a save and load (scene file version 2), and from bytes.
    coords = np.unique(rng.integers(0, 32, (2000, 3)), axis=0).astype(np.int32)
    n = len(coords)
    material = rng.integers(0, 12, n, dtype=np.uint8)
    heat = rng.normal(size=(n, 2)).astype(np.float32)
    s = sabre.Scene.from_voxels(coords, 5, channels={"material": material, "heat": heat},
                                reductions={"material": "mode"})
    path = str(tmp_path / "channels.svo")
    s.save(path)
    loaded = sabre.Scene.load(path, full_validation=True)
    again = sabre.Scene.from_bytes(s.to_bytes(), full_validation=True)
    for scene in (s, loaded, again):
        v = scene.values(coords)
        assert set(v) == {"material", "heat"}
        assert v["material"].dtype == np.uint8 and v["heat"].dtype == np.float32
        assert np.array_equal(v["material"], material)
        assert np.array_equal(v["heat"], heat)
    # Empty voxels read as zeros.
    empty = np.array([c for c in np.argwhere(np.ones((32, 32, 32), bool))[:4000] if not (c == coords).all(1).any()][:50],
                     dtype=np.int32)
    assert (loaded.values(empty)["material"] == 0).all() and (loaded.values(empty)["heat"] == 0).all()
    with pytest.raises(TypeError):
        sabre.Scene.from_voxels(coords, 5, channels={"bad": heat.astype(np.float64)})
    with pytest.raises(ValueError):
        sabre.Scene.from_voxels(coords, 5, channels={"material": material}, reductions={"material": "median"})
