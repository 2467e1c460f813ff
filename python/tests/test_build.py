"""Scene constructors against numpy references: dense volumes, voxel lists, the built-in samplers,
Python callables, imports and files; their bad inputs; progress and cancellation."""
import numpy as np
import pytest

import sabre
from conftest import BUNNY, all_coords, dense_of


def sphere_mask(n, centre, radius):
    i = np.arange(n) + 0.5
    x, y, z = np.meshgrid(i, i, i, indexing="ij")
    return (x - centre[0]) ** 2 + (y - centre[1]) ** 2 + (z - centre[2]) ** 2 <= radius**2


def test_from_dense_holds_exactly_the_mask(rng):
    mask = rng.random((20, 9, 31)) < 0.3  # not cubic, not a power of two: depth 5
    s = sabre.Scene.from_dense(mask)
    assert s.depth == 5 and s.size == 32
    ref = np.zeros((32, 32, 32), dtype=bool)
    ref[:20, :9, :31] = mask
    assert np.array_equal(dense_of(s), ref)
    coords, ch = s.voxels()
    assert ch == {}  # no channels given, none stored
    # voxels() is in Morton order, and argwhere of the mask gives the same set.
    assert sorted(map(tuple, coords)) == sorted(map(tuple, np.argwhere(mask)))
    s.validate()


def test_from_dense_uint8_strided_and_colours(rng):
    full = rng.integers(0, 3, (16, 16, 16), dtype=np.uint8)
    strided = full[:, ::2, :]  # not C-contiguous: read through a copy
    assert not strided.flags.c_contiguous
    colour = rng.integers(0, 256, (16, 8, 16, 4), dtype=np.uint8)
    s = sabre.Scene.from_dense(strided, colour=colour)
    q = s.query(all_coords(16)[: 16 * 16 * 16])
    ref = np.zeros((16, 16, 16), dtype=bool)
    ref[:, :8, :] = strided != 0
    occ = q["occupied"].reshape(16, 16, 16)
    assert np.array_equal(occ, ref)
    got = q["colour"].reshape(16, 16, 16, 4)[:, :8, :][ref[:, :8, :]]
    assert np.array_equal(got, colour[ref[:, :8, :]])


def test_from_dense_bad_inputs():
    with pytest.raises(TypeError):
        sabre.Scene.from_dense(np.zeros((4, 4, 4), dtype=np.float32))
    with pytest.raises(TypeError):
        sabre.Scene.from_dense([[[1]]])
    with pytest.raises(ValueError):
        sabre.Scene.from_dense(np.zeros((4, 4), dtype=bool))
    with pytest.raises(ValueError):
        sabre.Scene.from_dense(np.zeros((9, 4, 4), dtype=bool), depth=3)
    with pytest.raises(ValueError):
        sabre.Scene.from_dense(np.zeros((4, 4, 4), dtype=bool), colour=np.zeros((4, 4, 4, 3), np.uint8))


def test_from_voxels_with_channels(rng):
    coords = rng.integers(0, 64, (3000, 3)).astype(np.int64)  # int64, as np.argwhere gives
    colour = rng.integers(0, 256, (3000, 4), dtype=np.uint8)
    normal = rng.normal(size=(3000, 3)).astype(np.float32)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    s = sabre.Scene.from_voxels(coords, 6, colour=colour, normal=normal)
    assert s.has_colour and s.has_normal
    # The first of repeated coordinates is kept.
    first = {}
    for i, c in enumerate(map(tuple, coords)):
        first.setdefault(c, i)
    keys = np.array(list(first.keys()), dtype=np.int32)
    idx = np.array(list(first.values()))
    q = s.query(keys)
    assert q["occupied"].all()
    assert np.array_equal(q["colour"], colour[idx])
    assert np.abs(q["normal"] - normal[idx]).max() < 1e-3  # octahedral 16+16 bits
    assert s.stats()["voxels"] == len(first)
    # packed uint32 colours are the same bytes
    packed = colour.view(np.uint32).reshape(-1)
    s2 = sabre.Scene.from_voxels(coords, 6, colour=packed)
    assert np.array_equal(s2.query(keys)["colour"], colour[idx])


def test_from_voxels_bad_inputs():
    good = np.zeros((4, 3), np.int32)
    with pytest.raises(TypeError):
        sabre.Scene.from_voxels(good.astype(np.float64), 4)
    with pytest.raises(ValueError):
        sabre.Scene.from_voxels(np.zeros((4, 2), np.int32), 4)
    with pytest.raises(ValueError):
        sabre.Scene.from_voxels(np.array([[0, 0, 16]]), 4)  # outside [0, 16)
    with pytest.raises(ValueError):
        sabre.Scene.from_voxels(np.array([[0, -1, 0]]), 4)
    with pytest.raises(ValueError):
        sabre.Scene.from_voxels(good, 4, colour=np.zeros((3, 4), np.uint8))  # 3 colours for 4 voxels
    with pytest.raises(TypeError):
        sabre.Scene.from_voxels(good, 4, colour=np.zeros((4, 4), np.int32))
    with pytest.raises(ValueError):
        sabre.Scene.from_voxels(good, 4, normal=np.full((4, 3), np.nan, np.float32))
    with pytest.raises(ValueError):
        sabre.Scene.from_voxels(good, 0)
    with pytest.raises(ValueError):
        sabre.Scene.from_voxels(good, 21)


def test_samplers_match_numpy():
    n = 32
    s = sabre.Scene.sphere(5, centre=(15.3, 16.1, 14.7), radius=9.4, colour=False, normals=False)
    assert np.array_equal(dense_of(s), sphere_mask(n, (15.3, 16.1, 14.7), 9.4))
    b = sabre.Scene.box(5, (2, 3, 4), (20, 9, 31), colour=(10, 20, 30))
    ref = np.zeros((n, n, n), bool)
    ref[2:20, 3:9, 4:31] = True
    assert np.array_equal(dense_of(b), ref)
    assert (b.voxels()[1]["colour"] == (10, 20, 30, 255)).all()
    t = sabre.Scene.terrain(6, seed=3)
    assert t.stats()["voxels"] > 0 and t.has_colour and t.has_normal
    shell = sabre.Scene.sphere(5, shell=True)
    assert 0 < shell.stats()["voxels"] < s.stats()["voxels"] * 4


def test_from_function_equals_sampler():
    # A box classified in Python: the same voxels as the built-in box sampler.
    lo, hi = np.array([3, 0, 5]), np.array([29, 17, 32])

    def shape(x, y, z, size):
        a = np.array([x, y, z])
        b = a + size
        if (b <= lo).any() or (a >= hi).any():
            return sabre.EMPTY
        if (a >= lo).all() and (b <= hi).all():
            return sabre.FULL
        return sabre.PARTIAL

    calls = []
    s = sabre.Scene.from_function(5, shape, colour=lambda x, y, z, size: (x * 8 % 256, 7, 9), threads=2,
                                  progress=lambda f: calls.append(f))
    ref = sabre.Scene.box(5, tuple(lo), tuple(hi), colour=False, normals=False)
    assert np.array_equal(dense_of(s), dense_of(ref))
    assert calls[-1] == 1.0 and calls == sorted(calls)
    coords, ch = s.voxels()
    assert s.has_colour and ch["colour"].shape == (len(coords), 4)


def test_from_function_errors_propagate():
    def bad(x, y, z, size):
        raise KeyError("from the sampler")

    with pytest.raises(KeyError, match="from the sampler"):
        sabre.Scene.from_function(5, bad)
    with pytest.raises(ValueError):
        sabre.Scene.from_function(5, lambda x, y, z, s: 7)
    with pytest.raises(TypeError):
        sabre.Scene.from_function(5, lambda x, y, z, s: "full")
    with pytest.raises(TypeError):
        sabre.Scene.from_function(5, 42)


def test_progress_cancels():
    seen = []

    def stop(f):
        seen.append(f)
        return True

    with pytest.raises(sabre.Cancelled) as e:
        sabre.Scene.sphere(7, progress=stop)
    assert e.value.name == "SBR_ERROR_CANCELLED" and isinstance(e.value, sabre.SabreError)
    assert seen == [0.0]

    def boom(f):
        raise RuntimeError("from progress")

    with pytest.raises(RuntimeError, match="from progress"):
        sabre.Scene.from_voxels(np.zeros((1, 3), np.int32), 6, progress=boom)


def test_gltf_and_vox_import(tmp_path):
    s = sabre.Scene.import_gltf(str(BUNNY), 6)
    assert s.depth == 6 and s.has_colour and s.has_normal and s.stats()["voxels"] > 100
    solid = sabre.Scene.import_gltf(str(BUNNY), 6, solid=True, colour=False, normals=False)
    assert solid.stats()["voxels"] > s.stats()["voxels"] and not solid.has_colour
    with pytest.raises(sabre.SabreError) as e:
        sabre.Scene.import_gltf(str(tmp_path / "missing.glb"), 6)
    assert "missing.glb" in str(e.value) and e.value.name == "SBR_ERROR_IO"
    vox = tmp_path / "bunny.vox"
    s.export_vox(str(vox))
    back = sabre.Scene.import_vox(str(vox))
    assert back.stats()["voxels"] == s.stats()["voxels"]
    with pytest.raises(sabre.SabreError):
        sabre.Scene.import_vox(str(tmp_path / "missing.vox"))


def test_material_import_and_vox_round_trip(tmp_path):
    s = sabre.Scene.import_gltf(str(BUNNY), 6, material=True)
    coords = np.argwhere(dense_of(s))
    assert len(coords) == s.stats()["voxels"]
    mat = s.values(coords)["material"]
    plain = sabre.Scene.import_gltf(str(BUNNY), 6)
    assert "material" not in plain.values(coords[:4])
    vox = tmp_path / "material.vox"
    s.export_vox(str(vox))
    back = sabre.Scene.import_vox(str(vox), material=True)
    np.testing.assert_array_equal(back.values(coords)["material"], mat)
    assert "material" not in sabre.Scene.import_vox(str(vox)).values(coords[:4])


def test_save_load_and_bytes(tmp_path, rng):
    mask = rng.random((16, 16, 16)) < 0.4
    colour = rng.integers(0, 256, (16, 16, 16, 4), dtype=np.uint8)
    s = sabre.Scene.from_dense(mask, colour=colour, origin=(1.0, -2.0, 0.5), voxel_size=0.25)
    p = tmp_path / "scene.sbr"
    s.save(str(p), sync=False)
    for back in (sabre.Scene.load(str(p)), sabre.load(str(p), full_validation=True), sabre.Scene.from_bytes(s.to_bytes())):
        c1, ch1 = s.voxels()
        c2, ch2 = back.voxels()
        assert np.array_equal(c1, c2) and np.array_equal(ch1["colour"], ch2["colour"])
        assert back.origin == (1.0, -2.0, 0.5) and back.voxel_size == 0.25
    data = bytearray(s.to_bytes())
    data[len(data) // 2] ^= 0xFF
    with pytest.raises(sabre.SabreError) as e:
        sabre.Scene.from_bytes(bytes(data))
    assert e.value.name == "SBR_ERROR_CORRUPT"
    with pytest.raises(sabre.SabreError):
        s.save(str(tmp_path / "no" / "such" / "folder.sbr"))
    with pytest.raises(sabre.SabreError):
        sabre.Scene.load(str(tmp_path / "missing.sbr"))


def test_empty_and_bad_placement():
    e = sabre.Scene.empty(8, colour=True)
    assert e.stats()["voxels"] == 0 and e.bounds() is None and e.has_colour and not e.has_normal
    coords, ch = e.voxels()
    assert coords.shape == (0, 3) and ch["colour"].shape == (0, 4)
    with pytest.raises(ValueError):
        sabre.Scene.empty(8, origin=(0, float("nan"), 0))
    with pytest.raises(ValueError):
        sabre.Scene.empty(8, voxel_size=-1.0)
    with pytest.raises(TypeError):
        sabre.Scene.empty(8, origin=(0, 0))


def test_constructor_bad_inputs(tmp_path):
    with pytest.raises(ValueError):
        sabre.Scene.sphere(5, radius=-1)
    with pytest.raises(ValueError):
        sabre.Scene.sphere(5, centre=(1, float("nan"), 1))
    with pytest.raises(TypeError):
        sabre.Scene.sphere(5, centre=(1, 2))
    with pytest.raises(ValueError):
        sabre.Scene.sphere(5, colour=(1, 2, 300))
    with pytest.raises(TypeError):
        sabre.Scene.box(5, (1, 2), (3, 4, 5))
    with pytest.raises(ValueError):
        sabre.Scene.terrain(0)
    with pytest.raises(ValueError):
        sabre.Scene.import_gltf(str(BUNNY), 0)
    with pytest.raises(ValueError):
        sabre.Scene.import_gltf(str(BUNNY), 6, bounds=((0, 0, 0),))
    with pytest.raises(sabre.Cancelled):
        sabre.Scene.import_gltf(str(BUNNY), 6, progress=lambda f: True)
    with pytest.raises(TypeError):
        sabre.Scene.from_bytes(12345)
    with pytest.raises(sabre.SabreError) as e:
        sabre.Scene.from_bytes(b"not a scene file")
    assert e.value.name == "SBR_ERROR_CORRUPT"
    not_vox = tmp_path / "x.vox"
    not_vox.write_bytes(b"VOX garbage")
    with pytest.raises(sabre.SabreError) as e:
        sabre.Scene.import_vox(str(not_vox))
    assert e.value.name == "SBR_ERROR_CORRUPT"
    with pytest.raises(sabre.SabreError) as e:
        sabre.Scene.empty(12).export_vox(str(tmp_path / "deep.vox"))
    assert e.value.name == "SBR_ERROR_UNSUPPORTED"
