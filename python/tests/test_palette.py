"""Scene.palette and set_palette against a numpy reference palette: the documented default, both
input forms (the structured dtype and a real (N, 9) array that keeps the user words), partial
writes, the copy semantics of the getter, region copies, and the refusals."""
import numpy as np
import pytest

import sabre


def default_palette():
    """The header's default entry, 256 times, as the structured dtype's fields."""
    p = np.zeros(256, dtype=sabre.Scene.sphere(3).palette.dtype)
    p["albedo"] = 0.6
    p["roughness"] = 1.0
    return p


def random_palette(rng, n=256):
    p = np.zeros(n, dtype=default_palette().dtype)
    p["albedo"] = rng.random((n, 3), dtype=np.float32)
    p["roughness"] = rng.random(n, dtype=np.float32)
    p["metalness"] = rng.random(n, dtype=np.float32)
    p["emission"] = rng.random((n, 3), dtype=np.float32) * 4
    p["user"] = rng.integers(0, 2**32, n, dtype=np.uint32)
    return p


def test_default_and_layout():
    s = sabre.Scene.sphere(4)
    p = s.palette
    assert p.shape == (256,)
    assert p.dtype.itemsize == 36
    assert p.dtype.names == ("albedo", "roughness", "metalness", "emission", "user")
    assert p["albedo"].shape == (256, 3) and p["albedo"].dtype == np.float32
    assert p.tobytes() == default_palette().tobytes()


def test_structured_round_trip_and_copy(rng):
    s = sabre.Scene.sphere(4)
    want = random_palette(rng)
    s.palette = want
    assert s.palette.tobytes() == want.tobytes()
    # The getter returns a copy: changing it changes nothing until it is assigned back.
    got = s.palette
    got["albedo"][5] = (1.0, 0.0, 0.0)
    assert s.palette.tobytes() == want.tobytes()
    s.palette = got
    want["albedo"][5] = (1.0, 0.0, 0.0)
    assert s.palette.tobytes() == want.tobytes()


def test_float_form_keeps_user_words(rng):
    s = sabre.Scene.sphere(4)
    want = random_palette(rng)
    s.palette = want
    f = rng.random((256, 9))  # float64, converted
    s.palette = f
    want["albedo"] = f[:, 0:3]
    want["roughness"] = f[:, 3]
    want["metalness"] = f[:, 4]
    want["emission"] = f[:, 5:8]
    assert s.palette.tobytes() == want.tobytes()


def test_partial_writes(rng):
    s = sabre.Scene.sphere(4)
    want = default_palette()
    part = random_palette(rng, 10)
    s.set_palette(part, first=100)
    want[100:110] = part
    assert s.palette.tobytes() == want.tobytes()
    f = rng.random((3, 9)).astype(np.float32)
    s.set_palette(f, 253)
    want["albedo"][253:] = f[:, 0:3]
    want["roughness"][253:] = f[:, 3]
    want["metalness"][253:] = f[:, 4]
    want["emission"][253:] = f[:, 5:8]
    assert s.palette.tobytes() == want.tobytes()
    # A region copy holds the palette.
    r = s.copy_region((0, 0, 0), (7, 7, 7))
    assert r.palette.tobytes() == want.tobytes()


def test_refusals_change_nothing(rng):
    s = sabre.Scene.sphere(4)
    want = random_palette(rng)
    s.palette = want

    def unchanged():
        assert s.palette.tobytes() == want.tobytes()

    bad = want.copy()
    bad["roughness"][7] = 1.5
    with pytest.raises(sabre.SabreError, match=r"Entries\[7\]\.Roughness"):
        s.palette = bad
    unchanged()
    bad = want.copy()
    bad["emission"][3, 1] = np.nan
    with pytest.raises(sabre.SabreError, match=r"Entries\[3\]\.Emission\.Y .* not finite"):
        s.palette = bad
    unchanged()
    with pytest.raises(sabre.SabreError, match="run past"):
        s.set_palette(want[:10], first=250)
    unchanged()
    with pytest.raises(sabre.SabreError, match="run past"):
        s.set_palette(np.zeros((10, 9)), first=250)
    unchanged()
    with pytest.raises(ValueError, match="256 entries"):
        s.palette = want[:10]
    with pytest.raises(ValueError, match=r"\(N, 9\)"):
        s.palette = np.zeros((256, 8))
    with pytest.raises(TypeError):
        s.palette = np.zeros(256, dtype=[("albedo", "<f4", (3,))])
    with pytest.raises(TypeError):
        s.palette = np.array(["a"] * 256)
    unchanged()
