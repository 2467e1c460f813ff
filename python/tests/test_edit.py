"""Batch edits and brushes against a dense numpy reference, and their bad inputs."""
import numpy as np
import pytest

import sabre
from conftest import all_coords, dense_of

WHITE = (255, 255, 255, 255)


class Reference:
    """Occupancy and colour per voxel, updated entry by entry in array order (sabre.h's rules:
    the last entry for a voxel wins, inserts without colours are opaque white, paint leaves empty
    voxels empty)."""

    def __init__(self, n):
        self.occ = np.zeros((n, n, n), bool)
        self.col = np.zeros((n, n, n, 4), np.uint8)

    def insert(self, coords, colour=None):
        for i, (x, y, z) in enumerate(coords):
            self.occ[x, y, z] = True
            self.col[x, y, z] = WHITE if colour is None else colour[i]

    def delete(self, coords):
        for x, y, z in coords:
            self.occ[x, y, z] = False
            self.col[x, y, z] = 0

    def paint(self, coords, colour):
        for i, (x, y, z) in enumerate(coords):
            if self.occ[x, y, z]:
                self.col[x, y, z] = colour[i]

    def check(self, scene):
        n = self.occ.shape[0]
        q = scene.query(all_coords(n))
        assert np.array_equal(q["occupied"].reshape(n, n, n), self.occ)
        got = q["colour"].reshape(n, n, n, 4)
        assert np.array_equal(got[self.occ], self.col[self.occ])
        assert np.array_equal(dense_of(scene), self.occ)
        scene.validate()


def test_random_edits_match_reference(rng):
    n = 32
    s = sabre.Scene.empty(5, colour=True)
    ref = Reference(n)
    for step in range(6):
        c = rng.integers(0, n, (1500, 3)).astype(np.int32)
        col = rng.integers(0, 256, (1500, 4), dtype=np.uint8)
        r = s.insert(c, colour=col)
        before = ref.occ.sum()
        ref.insert(c, col)
        assert r["changed"] >= ref.occ.sum() - before
        d = rng.integers(0, n, (700, 3)).astype(np.int32)
        s.delete(d)
        ref.delete(d)
        p = rng.integers(0, n, (900, 3)).astype(np.int32)
        pc = rng.integers(0, 256, (900, 4), dtype=np.uint8)
        s.paint(p, colour=pc)
        ref.paint(p, pc)
        ref.check(s)


def test_insert_without_colour_is_white_and_last_entry_wins():
    s = sabre.Scene.empty(4, colour=True)
    c = np.array([[1, 2, 3], [1, 2, 3], [4, 4, 4]], np.int32)
    col = np.array([[1, 2, 3, 255], [9, 8, 7, 255], [5, 5, 5, 255]], np.uint8)
    s.insert(c, colour=col)
    q = s.query(c)
    assert q["colour"][0].tolist() == [9, 8, 7, 255] and q["colour"][2].tolist() == [5, 5, 5, 255]
    s.insert(np.array([[0, 0, 0]], np.int32))
    assert s.query(np.array([[0, 0, 0]]))["colour"][0].tolist() == list(WHITE)


def test_voxels_insert_round_trip_is_exact(rng):
    src = sabre.Scene.sphere(6, centre=(30.2, 33.1, 29.7), radius=20.3)  # colours and normals, coarse leaves
    coords, ch = src.voxels()
    dst = sabre.Scene.empty(6, colour=True, normal=True)
    dst.insert(coords, **ch)
    c2, ch2 = dst.voxels()
    assert np.array_equal(coords, c2)
    assert np.array_equal(ch["colour"], ch2["colour"])
    assert np.array_equal(ch["normal"], ch2["normal"])
    # and in a shuffled order, through other dtypes
    perm = rng.permutation(len(coords))
    dst2 = sabre.Scene.empty(6, colour=True, normal=True)
    dst2.insert(coords[perm].astype(np.int64), colour=ch["colour"][perm], normal=ch["normal"][perm].astype(np.float64))
    c3, ch3 = dst2.voxels()
    assert np.array_equal(coords, c3) and np.array_equal(ch["colour"], ch3["colour"])
    assert np.array_equal(ch["normal"], ch3["normal"])


def test_non_contiguous_inputs_give_the_same_result(rng):
    c = rng.integers(0, 16, (400, 6)).astype(np.int32)[:, ::2]  # strided columns
    assert not c.flags.c_contiguous
    a = sabre.Scene.empty(4)
    a.insert(c)
    b = sabre.Scene.empty(4)
    b.insert(np.ascontiguousarray(c))
    assert np.array_equal(a.voxels()[0], b.voxels()[0])
    cf = np.asfortranarray(c)
    a.delete(cf[:100])
    b.delete(np.ascontiguousarray(c[:100]))
    assert np.array_equal(a.voxels()[0], b.voxels()[0])


def test_edit_bad_inputs():
    s = sabre.Scene.empty(4, colour=True)
    good = np.zeros((2, 3), np.int32)
    for fn in (s.insert, s.delete, s.paint):
        with pytest.raises(TypeError):
            fn(good.astype(np.float32))
        with pytest.raises(TypeError):
            fn(np.array([["a", "b", "c"]]))
        with pytest.raises(ValueError):
            fn(np.zeros((2, 4), np.int32))
        with pytest.raises(ValueError):
            fn(np.zeros(6, np.int32))
        with pytest.raises(ValueError):
            fn(np.array([[0, 0, 2**40]]))  # beyond int32
    with pytest.raises(ValueError):
        s.insert(good, colour=np.zeros((3, 4), np.uint8))
    with pytest.raises(TypeError):
        s.insert(good, colour=np.zeros((2, 4), np.float32))
    with pytest.raises(ValueError):
        s.insert(good, normal=np.array([[0, np.nan, 1], [0, 0, 1]], np.float32))
    # Outside the scene: a library error naming the entry, and nothing changed.
    s.insert(np.array([[1, 1, 1]], np.int32))
    with pytest.raises(sabre.SabreError) as e:
        s.insert(np.array([[2, 2, 2], [16, 0, 0]], np.int32))
    assert e.value.name == "SBR_ERROR_OUT_OF_RANGE"
    assert s.stats()["voxels"] == 1
    r = s.insert(np.array([[2, 2, 2], [16, 0, 0], [-1, 0, 0]], np.int32), skip_out_of_range=True)
    assert r["skipped"] == 2 and s.stats()["voxels"] == 2


def test_brushes_match_numpy():
    n = 32
    s = sabre.Scene.empty(5, colour=True)
    i = np.arange(n) + 0.5
    x, y, z = np.meshgrid(i, i, i, indexing="ij")
    ball = (x - 15.3) ** 2 + (y - 16.2) ** 2 + (z - 14.9) ** 2 <= 9.3**2
    changed = s.brush("sphere", "add", (15.3, 16.2, 14.9), radius=9.3, colour=(200, 10, 10))
    assert changed == ball.sum()
    box = (np.abs(x - 10.2) <= 4.1) & (np.abs(y - 20.4) <= 6.0) & (np.abs(z - 15.1) <= 30)
    s.brush("box", "remove", (10.2, 20.4, 15.1), half_extent=(4.1, 6.0, 30))
    ref = ball & ~box
    assert np.array_equal(dense_of(s), ref)
    small = (x - 20.1) ** 2 + (y - 16.2) ** 2 + (z - 14.9) ** 2 <= 4.2**2
    painted = s.brush("sphere", "paint", (20.1, 16.2, 14.9), radius=4.2, colour=(1, 2, 3))
    assert painted == (small & ref).sum()
    q = s.query(np.argwhere(ref).astype(np.int32))
    expect = np.where((small[ref])[:, None], [1, 2, 3, 255], [200, 10, 10, 255])
    assert np.array_equal(q["colour"], expect)
    with pytest.raises(ValueError):
        s.brush("cone", "add", (1, 1, 1), radius=1)
    with pytest.raises(ValueError):
        s.brush("sphere", "grow", (1, 1, 1), radius=1)
    with pytest.raises(ValueError):
        s.brush("sphere", "add", (1, float("nan"), 1), radius=1)
    with pytest.raises(ValueError):
        s.brush("sphere", "add", (1, 1, 1), radius=-2)
    with pytest.raises(ValueError):
        s.brush("box", "add", (1, 1, 1))
    with pytest.raises(ValueError):
        s.brush("sphere", "add", (1, 1, 1), radius=2, colour=(300, 0, 0))


def test_compact_and_options():
    s = sabre.Scene.sphere(6)
    s.set_edit_options(compact_waste=-1)
    s.brush("sphere", "remove", (32, 32, 32), radius=20)
    before = dense_of(s)
    seen = []
    with pytest.raises(sabre.Cancelled):
        s.compact(progress=lambda f: seen.append(f) or True)
    assert np.array_equal(dense_of(s), before)
    s.compact(progress=lambda f: seen.append(f))
    assert seen[-1] == 1.0
    assert np.array_equal(dense_of(s), before)


def test_closed_scene_raises():
    s = sabre.Scene.sphere(4)
    s.close()
    assert s.closed
    c = np.zeros((1, 3), np.int32)
    for call in (lambda: s.insert(c), lambda: s.delete(c), lambda: s.paint(c), lambda: s.query(c),
                 lambda: s.voxels(), lambda: s.stats(), lambda: s.depth, lambda: s.save("x.sbr"),
                 lambda: s.brush("sphere", "add", (1, 1, 1), radius=1), lambda: s.compact(),
                 lambda: s.raycast(np.zeros((1, 3)), np.ones((1, 3))), lambda: s.to_bytes(),
                 lambda: s.render(sabre.Camera.look_at((0, 0, -1), (0, 0, 0)), 4, 4)):
        with pytest.raises(ValueError, match="closed"):
            call()
    s.close()  # twice is fine
    with sabre.Scene.sphere(4) as t:
        assert t.stats()["voxels"] > 0
    assert t.closed


def test_callback_using_its_own_scene_fails_instead_of_deadlocking():
    s = sabre.Scene.sphere(6)
    s.set_edit_options(compact_waste=-1)
    s.brush("sphere", "remove", (32, 32, 32), radius=20)
    before = dense_of(s)
    with pytest.raises(RuntimeError, match="already changing the scene"):
        s.compact(progress=lambda f: s.stats())
    assert np.array_equal(dense_of(s), before)
    s.compact()  # the scene is usable again
    assert np.array_equal(dense_of(s), before)


def test_insert_paint_query_with_channels(rng):
    # A u8 "material" (mode) and an f32 x 2 "heat" channel: inserts give some channels (the others
    # take their defaults, 0 here), paints rewrite one channel and keep the other, and query()
    # returns every channel, against dense numpy references of both.
    n = 32
    coords = np.unique(rng.integers(0, n, (1500, 3)), axis=0).astype(np.int32)
    material = rng.integers(0, 5, len(coords), dtype=np.uint8)
    heat = rng.normal(size=(len(coords), 2)).astype(np.float32)
    s = sabre.Scene.from_voxels(coords, 5, channels={"material": material, "heat": heat}, reductions={"material": "mode"})
    occ = np.zeros((n, n, n), bool)
    mat = np.zeros((n, n, n), np.uint8)
    hot = np.zeros((n, n, n, 2), np.float32)
    occ[tuple(coords.T)] = True
    mat[tuple(coords.T)] = material
    hot[tuple(coords.T)] = heat
    for step in range(6):
        new = np.unique(rng.integers(0, n, (200, 3)), axis=0).astype(np.int32)
        m = rng.integers(0, 5, len(new), dtype=np.uint8)
        s.insert(new, channels={"material": m})
        occ[tuple(new.T)] = True
        mat[tuple(new.T)] = m
        hot[tuple(new.T)] = 0
        target = np.unique(rng.integers(0, n, (300, 3)), axis=0).astype(np.int32)
        h = rng.normal(size=(len(target), 2)).astype(np.float32)
        s.paint(target, channels={"heat": h})
        painted = occ[tuple(target.T)]
        hot[tuple(target[painted].T)] = h[painted]
        gone = np.unique(rng.integers(0, n, (100, 3)), axis=0).astype(np.int32)
        s.delete(gone)
        occ[tuple(gone.T)] = False
        mat[tuple(gone.T)] = 0
        hot[tuple(gone.T)] = 0
        s.validate()
    every = np.ascontiguousarray(np.argwhere(np.ones((n, n, n), bool)), dtype=np.int32)
    q = s.query(every)
    assert set(q["channels"]) == {"material", "heat"}
    assert np.array_equal(q["occupied"], occ[tuple(every.T)])
    assert np.array_equal(q["channels"]["material"], mat[tuple(every.T)])
    assert np.array_equal(q["channels"]["heat"], hot[tuple(every.T)])
    with pytest.raises(TypeError):
        s.insert(new, channels={"material": m.astype(np.int64)})
    with pytest.raises(ValueError):
        s.paint(target, channels={"heat": h[:, 0].copy()})
    with pytest.raises(sabre.SabreError):
        s.insert(new, channels={"nosuch": m})
