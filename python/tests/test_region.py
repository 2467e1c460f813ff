"""copy_region and paste against a dense numpy reference (occupancy and colour per voxel), and
their bad inputs."""
import numpy as np
import pytest

import sabre
from conftest import all_coords, dense_of

WHITE = (255, 255, 255, 255)


def random_scene(rng, depth, fill=0.4, colour=True):
    """A scene from a random dense volume, and that volume's occupancy and colours."""
    n = 1 << depth
    occ = rng.random((n, n, n)) < fill
    col = rng.integers(0, 256, (n, n, n, 4), dtype=np.uint8)
    col[~occ] = 0
    s = sabre.Scene.from_dense(occ, depth, colour=col if colour else None)
    return s, occ, col


def state(scene):
    """(occupancy, colour) of every voxel of the scene, as dense [x, y, z] arrays (colour 0 where empty)."""
    n = scene.size
    q = scene.query(all_coords(n))
    occ = q["occupied"].reshape(n, n, n)
    col = q["colour"].reshape(n, n, n, 4).copy() if scene.has_colour else np.zeros((n, n, n, 4), np.uint8)
    col[~occ] = 0
    assert np.array_equal(dense_of(scene), occ)
    scene.validate()
    return occ, col


def paste_ref(occ, col, src_occ, src_col, extent, offset, mode):
    """Pastes the source's voxels [0, extent) at offset into (occ, col), in place, as sabre.h
    describes; returns (voxels changed, clipped)."""
    n = occ.shape[0]
    off = np.array(offset)
    lo, hi = np.maximum(off, 0), np.minimum(off + np.array(extent), n)
    clipped = bool((off < 0).any() or (off + np.array(extent) > n).any())
    if (hi <= lo).any():
        return 0, clipped
    d = tuple(slice(a, b) for a, b in zip(lo, hi))
    s = tuple(slice(a - o, b - o) for a, b, o in zip(lo, hi, off))
    so, sc = src_occ[s], src_col[s]
    before_occ, before_col = occ[d].copy(), col[d].copy()
    if mode == "replace":
        occ[d] = so
        col[d] = np.where(so[..., None], sc, 0)
    elif mode == "union":
        occ[d] |= so
        col[d] = np.where(so[..., None], sc, col[d])
    else:
        occ[d] &= ~so
        col[d] = np.where(so[..., None], 0, col[d])
    changed = (before_occ != occ[d]) | (occ[d] & (before_col != col[d]).any(axis=-1))
    return int(changed.sum()), clipped


def test_copy_then_paste_back_is_the_original(rng):
    s, occ, col = random_scene(rng, 5)
    lo, hi = (3, 9, 1), (21, 14, 30)  # unaligned, 19 x 6 x 30
    r = s.copy_region(lo, hi)
    assert r.depth == 5 and r.has_colour and not r.has_normal
    assert np.allclose(r.origin, np.array(s.origin) + np.array(lo) * s.voxel_size)
    assert r.voxel_size == s.voxel_size
    r_occ, r_col = state(r)
    box = tuple(slice(a, b + 1) for a, b in zip(lo, hi))
    ext = tuple(b - a + 1 for a, b in zip(lo, hi))
    inside = tuple(slice(0, e) for e in ext)
    assert np.array_equal(r_occ[inside], occ[box])
    assert np.array_equal(r_col[inside], col[box])
    assert r_occ.sum() == occ[box].sum()  # nothing outside the box

    # Carve the box out of the original, paste the copy back: the original again.
    s.delete(np.argwhere(occ[box]) + np.array(lo))
    changed, clipped = s.paste(r, lo)
    assert not clipped and changed == occ[box].sum()
    got_occ, got_col = state(s)
    assert np.array_equal(got_occ, occ) and np.array_equal(got_col, col)

    # The whole scene copied and pasted into an empty one: the same voxels.
    whole = s.copy_region((0, 0, 0), (31, 31, 31))
    e = sabre.Scene.empty(5, colour=True)
    assert e.paste(whole, (0, 0, 0), mode="union") == (occ.sum(), False)
    got_occ, got_col = state(e)
    assert np.array_equal(got_occ, occ) and np.array_equal(got_col, col)


def test_copy_clips_the_box_to_the_scene(rng):
    s, occ, col = random_scene(rng, 4)
    r = s.copy_region(np.array([-5, 2, 7], np.int64), [10, 40, 9])  # numpy and Python integers
    r_occ, r_col = state(r)
    assert r.depth == 4  # 11 x 14 x 3 needs a 16-cube
    assert np.allclose(r.origin, np.array(s.origin) + np.array([0, 2, 7]) * s.voxel_size)
    assert np.array_equal(r_occ[:11, :14, :3], occ[0:11, 2:16, 7:10])
    assert np.array_equal(r_col[:11, :14, :3], col[0:11, 2:16, 7:10])
    assert r_occ.sum() == occ[0:11, 2:16, 7:10].sum()
    # The clipped box is the extent a replace-paste overwrites: an all-empty copy clears exactly it.
    t = sabre.Scene.empty(4, colour=True)
    t.insert(np.array([[2, 2, 2]], np.int32))
    empty = t.copy_region((10, 10, 10), (20, 12, 11))  # 6 x 3 x 2 once clipped, no voxel in it
    assert empty.stats()["voxels"] == 0
    d, dc = state(s)
    n, c = paste_ref(d, dc, *state(empty), (6, 3, 2), (5, 1, 13), "replace")
    assert s.paste(empty, (5, 1, 13)) == (n, c)
    assert np.array_equal(state(s)[0], d)


@pytest.mark.parametrize("mode", ["replace", "union", "subtract"])
def test_paste_at_unaligned_offsets_with_clipping(rng, mode):
    src, s_occ, s_col = random_scene(rng, 5, fill=0.5)
    lo, hi = (5, 2, 9), (17, 12, 28)  # 13 x 11 x 20, inside a 32-cube
    region = src.copy_region(lo, hi)
    ext = tuple(b - a + 1 for a, b in zip(lo, hi))
    r_occ, r_col = state(region)
    dst, occ, col = random_scene(rng, 5, fill=0.3)
    for offset in [(7, 3, 1), (25, -3, 5), (-6, 27, -11), (31, 31, 31), (-13, 0, 0), (40, 0, 0), (1, 2, 3)]:
        want = paste_ref(occ, col, r_occ, r_col, ext, offset, mode)
        got = dst.paste(region, offset, mode)
        assert got == want, (offset, got, want)
        got_occ, got_col = state(dst)
        assert np.array_equal(got_occ, occ), offset
        assert np.array_equal(got_col, col), offset


def test_paste_between_channel_sets(rng):
    # Source without colours into a scene with them: pasted voxels are white.
    src, s_occ, _ = random_scene(rng, 4, colour=False)
    region = src.copy_region((1, 1, 1), (9, 6, 12))
    dst, occ, col = random_scene(rng, 5)
    r_occ, _ = state(region)
    white = np.zeros(r_occ.shape + (4,), np.uint8)
    white[r_occ] = WHITE
    want = paste_ref(occ, col, r_occ, white, (9, 6, 12), (20, 3, 22), "union")
    assert dst.paste(region, (20, 3, 22), "union") == want
    got_occ, got_col = state(dst)
    assert np.array_equal(got_occ, occ) and np.array_equal(got_col, col)
    # Source with colours into one without: occupancy only.
    plain = sabre.Scene.empty(5)
    cregion = dst.copy_region((0, 0, 0), (15, 15, 15))
    d_occ = np.zeros((32, 32, 32), bool)
    d_occ[3:19, 4:20, 5:21] = occ[:16, :16, :16]
    changed, clipped = plain.paste(cregion, (3, 4, 5), "replace")
    assert (changed, clipped) == (occ[:16, :16, :16].sum(), False)
    assert np.array_equal(dense_of(plain), d_occ) and not plain.has_colour


def test_region_bad_inputs(rng):
    s, occ, col = random_scene(rng, 4)
    r = s.copy_region((0, 0, 0), (7, 7, 7))
    for bad in ((1, 2), (1, 2, 3, 4), np.zeros((1, 3), np.int32), np.zeros((3, 1), np.int32)):
        with pytest.raises(ValueError):
            s.copy_region(bad, (9, 9, 9))
        with pytest.raises(ValueError):
            s.paste(r, bad)
    for bad in ((1.5, 2, 3), (1.0, 2.0, 3.0), np.array([1, 2, 3], np.float32), "abc", 7, (True, 0, 0), None,
                ("a", 1, 2)):
        with pytest.raises(TypeError):
            s.copy_region((0, 0, 0), bad)
        with pytest.raises(TypeError):
            s.paste(r, bad)
    with pytest.raises(ValueError, match="int32"):
        s.copy_region((0, 0, 0), (2**31, 1, 1))
    with pytest.raises(ValueError, match="int32"):
        s.paste(r, (0, -(2**31) - 1, 0))
    with pytest.raises(sabre.SabreError) as e:
        s.copy_region((5, 2, 2), (4, 9, 9))  # min above max on x
    assert e.value.name == "SBR_ERROR_INVALID_ARGUMENT"
    with pytest.raises(sabre.SabreError) as e:
        s.copy_region((16, 0, 0), (20, 3, 3))  # meets no voxel of the scene
    assert e.value.name == "SBR_ERROR_OUT_OF_RANGE"
    with pytest.raises(ValueError, match="mode"):
        s.paste(r, (0, 0, 0), "intersect")
    with pytest.raises(ValueError, match="itself"):
        s.paste(s, (1, 0, 0))
    with pytest.raises(TypeError):
        s.paste(np.zeros((4, 4, 4), bool), (0, 0, 0))
    # None of the failures changed anything; a paste entirely outside changes nothing and is clipped.
    assert s.paste(r, (16, 0, 0), "replace") == (0, True)
    assert s.paste(r, (-8, 0, 0), "union") == (0, True)
    got_occ, got_col = state(s)
    assert np.array_equal(got_occ, occ) and np.array_equal(got_col, col)


def test_region_closed_scenes(rng):
    s, occ, _ = random_scene(rng, 4)
    r = s.copy_region((2, 2, 2), (9, 9, 9))
    closed = sabre.Scene.sphere(4)
    closed.close()
    with pytest.raises(ValueError, match="closed"):
        closed.copy_region((0, 0, 0), (3, 3, 3))
    with pytest.raises(ValueError, match="closed"):
        closed.paste(r, (0, 0, 0))
    with pytest.raises(ValueError, match="closed"):
        s.paste(closed, (0, 0, 0))
    assert np.array_equal(dense_of(s), occ)
    # A copy lives on after its source is closed, and the other way round.
    s.close()
    assert r.stats()["voxels"] == occ[2:10, 2:10, 2:10].sum()
    r2 = r.copy_region((0, 0, 0), (3, 3, 3))
    r.close()
    assert np.array_equal(dense_of(r2)[:4, :4, :4], occ[2:6, 2:6, 2:6])
