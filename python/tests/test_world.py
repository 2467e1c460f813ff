"""sabre.World: streamed worlds from Python, checked against independent references: the W8
formula evaluated here (math.sin, column by column) for tile contents, queries and ray hits; a
settled (synchronous) world for a streamed one; a dense numpy model for edits; user channels from
Python value functions against their formulas, edits with values against a dense model, and the
palette kept in a store."""
import math
import threading

import numpy as np
import pytest

import sabre

TAU = 6.283185307179586476925286766559
T = 5  # tiles of 32 voxels: small, so that the tests stay quick
SIDE = 1 << T
LAYERS = 5  # y in [0, 160): the W8 terrain's heights lie in [34, 158]


def w8_height(x, z):
    """h(x, z) of WORKLOADS.md's W8 terrain, evaluated left to right in double."""
    p = float(x % 65536)
    q = float(z % 65536)
    return math.floor(
        96.0
        + 40.0 * math.sin(TAU * p / 4096.0) * math.cos(TAU * q / 2048.0)
        + 16.0 * math.sin(TAU * (p + q) / 512.0)
        + 6.0 * math.sin(TAU * p / 64.0) * math.sin(TAU * q / 128.0)
    )


def heights(x0, z0, nx, nz):
    """The height field over columns [x0, x0 + nx) x [z0, z0 + nz), indexed [x, z]."""
    return np.array([[w8_height(x0 + i, z0 + k) for k in range(nz)] for i in range(nx)], dtype=np.int64)


def pack(rgb):
    """SBR_PackColour of a float colour: each channel float32(v) * 255 rounded half away, alpha 255."""
    c = [int(math.floor(float(np.float32(v) * np.float32(255.0)) + 0.5)) for v in rgb]
    return c[0] | c[1] << 8 | c[2] << 16 | 255 << 24


SAND, GRASS, ROCK = pack((0.76, 0.70, 0.50)), pack((0.30, 0.55, 0.25)), pack((0.50, 0.48, 0.45))


def packed(rgba):
    """(N, 4) uint8 RGBA as (N,) packed uint32 (R in the low byte)."""
    c = np.asarray(rgba).astype(np.uint32)
    return c[..., 0] | c[..., 1] << 8 | c[..., 2] << 16 | c[..., 3] << 24


def band(y):
    y = np.asarray(y)
    return np.where(y < 70, SAND, np.where(y < 120, GRASS, ROCK)).astype(np.uint32)


def camera(x=0, z=0, y=140, direction=(1, -0.6, 0.2), w=64, h=36):
    return sabre.WorldCamera((x, y, z), direction, width=w, height=h, eye_offset=(0.0, 0.0, 0.5))


def world(cam=None, **kw):
    args = dict(tile_log2=T, tile_layers=LAYERS, view_distance=96.0, workers=2)
    args.update(kw)
    return sabre.World("w8_terrain", camera=cam or camera(), **args)


def tile_dense(scene, level):
    """A tile scene's occupancy as a dense [x, y, z] array of its own voxels."""
    n = scene.size
    grid = np.zeros((n, n, n), dtype=bool)
    coords, _ = scene.voxels()
    grid[coords[:, 0], coords[:, 1], coords[:, 2]] = True
    return grid


def formula_tile(tx, ty, tz):
    """The full-resolution occupancy of tile (tx, ty, tz) from the formula, [x, y, z]."""
    h = heights(tx * SIDE, tz * SIDE, SIDE, SIDE)
    y = ty * SIDE + np.arange(SIDE)
    return (y[None, :, None] >= 0) & (y[None, :, None] < h[:, None, :])


def reduce(full, level):
    """The level-of-detail reduction: a coarse voxel is occupied when any voxel of its block is."""
    k = 1 << level
    n = full.shape[0] // k
    return full.reshape(n, k, n, k, n, k).any(axis=(1, 3, 5))


def test_tiles_equal_the_formula_and_coarse_levels_its_reduction():
    cam = camera()
    with world(cam, full_detail_distance=40.0) as w:
        w.settle(cam)
        t = w.tiles()
        levels = set(int(v) for v in t["level"])
        assert 0 in levels and max(levels) > 0  # both full and coarse tiles are checked
        checked = 0
        for tile, level in zip(t["tile"], t["level"]):
            got = w.tile_scene(tuple(int(v) for v in tile))
            assert got is not None
            scene, lv = got
            assert lv == level
            want = reduce(formula_tile(*(int(v) for v in tile)), int(level))
            assert scene.size == SIDE >> int(level)
            np.testing.assert_array_equal(tile_dense(scene, lv), want)
            if level == 0 and want.any():
                coords, ch = scene.voxels()
                y = int(tile[1]) * SIDE + coords[:, 1]
                np.testing.assert_array_equal(packed(ch["colour"]), band(y))
            checked += 1
            if checked >= 24:
                break
        assert checked >= 8


def test_queries_equal_the_formula_at_the_origin_and_2_40(rng):
    for x0 in (0, 1 << 40, -(1 << 33)):
        cam = camera(x=x0, z=x0)
        with world(cam, view_distance=64.0) as w:
            xs = x0 + rng.integers(-300, 300, 200)
            zs = x0 + rng.integers(-300, 300, 200)
            ys = rng.integers(0, SIDE * LAYERS, 200)
            v = np.stack([xs, ys, zs], axis=1).astype(np.int64)
            q = w.query(v)
            h = np.array([w8_height(int(x), int(z)) for x, z in zip(xs, zs)])
            want = ys < h
            np.testing.assert_array_equal(q["occupied"], want)
            np.testing.assert_array_equal(packed(q["colour"])[want], band(ys[want]))
            assert q["normal"].dtype == np.float32 and q["normal"].shape == (200, 3)
            # h(x, z) of the library agrees with the formula.
            assert all(sabre.w8_terrain_height(int(x), int(z)) == w8_height(int(x), int(z)) for x, z in zip(xs[:20], zs[:20]))


def march(origin, offset, d, max_t):
    """The first voxel of the formula's terrain along a ray (Amanatides and Woo over voxels), and the
    distance to its entry point; None on a miss."""
    p = [float(offset[k]) for k in range(3)]
    cell = [int(origin[k]) + math.floor(p[k]) for k in range(3)]
    frac = [p[k] - math.floor(p[k]) for k in range(3)]
    n = math.sqrt(sum(c * c for c in d))
    u = [c / n for c in d]
    step, nxt, delta = [0] * 3, [math.inf] * 3, [math.inf] * 3
    for k in range(3):
        if u[k] > 0:
            step[k], delta[k], nxt[k] = 1, 1 / u[k], (1 - frac[k]) / u[k]
        elif u[k] < 0:
            step[k], delta[k], nxt[k] = -1, -1 / u[k], frac[k] / -u[k]
    t = 0.0
    while t <= max_t:
        if 0 <= cell[1] < w8_height(cell[0], cell[2]):
            return tuple(cell), t
        k = min(range(3), key=lambda i: nxt[i])
        t = nxt[k]
        nxt[k] += delta[k]
        cell[k] += step[k]
    return None


def test_rays_hit_the_formulas_terrain(rng):
    for x0 in (0, 1 << 40):
        cam = camera(x=x0, z=x0, y=180)
        with world(cam, view_distance=128.0, full_detail_distance=1e6) as w:
            w.settle(cam)
            n = 40
            origins = np.tile(np.array([[x0, 180, x0]], dtype=np.int64), (n, 1))
            offsets = np.tile([[0.25, 0.5, 0.75]], (n, 1))
            dirs = np.stack([rng.uniform(-1, 1, n), rng.uniform(-1.5, -0.6, n), rng.uniform(-1, 1, n)], axis=1)
            r = w.cast_rays(origins, dirs, offsets=offsets, max_distance=120.0)
            for i in range(n):
                ref = march((x0, 180, x0), offsets[i], dirs[i], 120.0)
                assert bool(r["hit"][i]) == (ref is not None)
                if ref is None:
                    assert r["distance"][i] == np.inf
                    continue
                assert tuple(int(c) for c in r["voxel"][i]) == ref[0]
                assert r["level"][i] == 0
                assert abs(r["distance"][i] - ref[1]) < 1e-6
                assert packed(r["colour"][i]) == band(ref[0][1])
            # Straight down: the top voxel of each column.
            xs = x0 + rng.integers(-60, 60, 30)
            zs = x0 + rng.integers(-60, 60, 30)
            o = np.stack([xs, np.full(30, 170), zs], axis=1).astype(np.int64)
            r = w.cast_rays(o, np.tile([[0.0, -1.0, 0.0]], (30, 1)), offsets=np.full((30, 3), 0.5))
            h = np.array([w8_height(int(x), int(z)) for x, z in zip(xs, zs)])
            np.testing.assert_array_equal(r["voxel"][:, 1], h - 1)
            np.testing.assert_allclose(r["distance"], 170.5 - h)
            np.testing.assert_array_equal(r["face_normal"], np.tile([[0, 1, 0]], (30, 1)))
            leaf = w.nearest_leaf_slot((int(xs[0]), 170, int(zs[0])), (0, -1, 0), offset=(0.5, 0.5, 0.5))
            free = w.nearest_free_slot((int(xs[0]), 170, int(zs[0])), (0, -1, 0), offset=(0.5, 0.5, 0.5))
            assert leaf == (int(xs[0]), int(h[0]) - 1, int(zs[0]))
            assert free == (int(xs[0]), int(h[0]), int(zs[0]))


def test_render_at_2_40_equals_render_at_the_origin():
    images = []
    for x0 in (0, 1 << 40):
        cam = camera(x=x0, z=x0)
        with world(cam) as w:
            w.settle(cam)
            rgba, depth = w.render(cam, depth=True, threads=1)
            assert rgba.shape == (36, 64, 4) and depth.shape == (36, 64)
            assert np.isfinite(depth).mean() > 0.3
            images.append((rgba, depth))
    np.testing.assert_array_equal(images[0][0], images[1][0])
    np.testing.assert_array_equal(images[0][1], images[1][1])


def test_render_gpu_equals_the_cpu_render(gpu_available):
    if not gpu_available:
        pytest.skip("no OpenGL 4.5")
    cam = camera()
    with world(cam) as w:
        w.settle(cam)
        cpu, cpu_depth = w.render(cam, depth=True, lod_pixels=1, shadows=True)
        gpu, gpu_depth = w.render(cam, depth=True, lod_pixels=1, shadows=True, gpu=True)
        assert gpu.shape == cpu.shape and gpu_depth.shape == cpu_depth.shape
        assert np.isfinite(cpu_depth).mean() > 0.3
        equal = np.all(gpu == cpu, axis=2).mean()
        assert equal >= 0.999, equal


def test_streamed_world_reaches_the_synchronous_worlds_tiles():
    cam = camera()
    with world(cam, workers=1) as ref:
        ref.settle(cam)
        want = ref.tiles()
        want_keys = {tuple(int(c) for c in t): int(l) for t, l in zip(want["tile"], want["level"])}
        with world(cam, workers=1) as w:
            for _ in range(100000):
                w.update(cam)
                s = w.stats()
                if s["tiles_queued"] == 0 and s["tiles_building"] == 0:
                    got = w.tiles()
                    got_keys = {tuple(int(c) for c in t): int(l) for t, l in zip(got["tile"], got["level"])}
                    if got_keys == want_keys:
                        break
            else:
                pytest.fail("the streamed world never reached the settled world's tiles")
            for key in list(want_keys)[:10]:
                a, _ = ref.tile_scene(key)
                b, _ = w.tile_scene(key)
                np.testing.assert_array_equal(tile_dense(a, 0), tile_dense(b, 0))
            np.testing.assert_array_equal(ref.render(cam, threads=1), w.render(cam, threads=1))
            assert w.stats()["resident_bytes_max"] <= w.stats()["budget_bytes"]


def test_edits_across_tile_borders_against_a_dense_model():
    x0 = 1 << 40
    cam = camera(x=x0, z=x0)
    with world(cam) as w:
        # Box [x0 - 20, x0 + 20) x [60, 140) x [x0 - 20, x0 + 20): four tile columns, three layers.
        lo = np.array([x0 - 20, 60, x0 - 20])
        n = (40, 80, 40)
        grid = np.stack(np.meshgrid(*[np.arange(k) for k in n], indexing="ij"), axis=-1).reshape(-1, 3) + lo
        h = heights(x0 - 20, x0 - 20, 40, 40)
        model = (grid[:, 1] < h[grid[:, 0] - lo[0], grid[:, 2] - lo[2]]).reshape(n)
        w.take_changes()
        # A remove sphere centred on a tile corner, then a red add sphere.
        c = np.array([x0 + 0.5, 100.5, x0 + 0.5])
        changed = w.brush((x0, 100, x0), "sphere", "remove", (0.5, 0.5, 0.5), radius=12)
        d2 = ((grid + 0.5 - c) ** 2).sum(axis=1).reshape(n)
        assert changed == int((model & (d2 <= 144)).sum())
        model &= ~(d2 <= 144)
        w.brush((x0, 100, x0), "sphere", "add", (0.5, 10.5, 0.5), radius=6, colour=(255, 0, 0))
        c2 = c + [0, 10, 0]
        d2b = ((grid + 0.5 - c2) ** 2).sum(axis=1).reshape(n)
        model |= d2b <= 36
        # Batch calls with int64 coordinates: a row through the border, deleted voxels, a paint.
        row = np.array([[x0 - 5 + i, 139, x0 + 3] for i in range(10)], dtype=np.int64)
        assert w.insert(row, colour=np.full(10, 0xFF00FF00, dtype=np.uint32))["changed"] == 10
        model[row[:, 0] - lo[0], row[:, 1] - lo[1], row[:, 2] - lo[2]] = True
        gone = np.array([[x0 - 1, 61, x0 - 1], [x0, 61, x0], [x0 + 7, 62, x0 - 9]], dtype=np.int64)
        assert w.delete(gone)["changed"] == int(model[gone[:, 0] - lo[0], gone[:, 1] - lo[1], gone[:, 2] - lo[2]].sum())
        model[gone[:, 0] - lo[0], gone[:, 1] - lo[1], gone[:, 2] - lo[2]] = False
        w.paint(row[:4], colour=np.full(4, 0xFF0000FF, dtype=np.uint32))
        w.insert_voxel((x0 + 15, 130, x0 - 15), colour=(0, 0, 255))
        w.delete_voxel((x0 - 15, 61, x0 + 15))
        model[35, 70, 5] = True
        model[5, 1, 35] = False
        q = w.query(grid.astype(np.int64))
        np.testing.assert_array_equal(q["occupied"].reshape(n), model)
        colours = packed(q["colour"]).reshape(n)
        assert (colours[d2b <= 36] == pack((1, 0, 0))).all()
        np.testing.assert_array_equal(colours[row[4:, 0] - lo[0], row[4:, 1] - lo[1], row[4:, 2] - lo[2]], 0xFF00FF00)
        np.testing.assert_array_equal(colours[row[:4, 0] - lo[0], row[:4, 1] - lo[1], row[:4, 2] - lo[2]], 0xFF0000FF)
        # Change events name the edited tiles (those the first sphere touches, at least).
        ch = w.take_changes()
        edited = {tuple(int(v) for v in t) for k, t in zip(ch["kind"], ch["tile"]) if k in (0, 2)}
        base = x0 >> T
        for dx in (-1, 0):
            for dz in (-1, 0):
                assert (base + dx, 100 >> T, base + dz) in edited
        assert w.stats()["dirty_tiles"] >= 4
        # Out of the tile layers: an error, and nothing changed.
        with pytest.raises(sabre.SabreError) as e:
            w.insert(np.array([[x0, 0, x0], [x0, SIDE * LAYERS, x0]], dtype=np.int64))
        assert e.value.name == "SBR_ERROR_OUT_OF_RANGE"
        assert w.insert(np.array([[x0, SIDE * LAYERS, x0]]), skip_out_of_range=True)["skipped"] == 1


def test_edits_survive_the_store(tmp_path):
    store = tmp_path / "store"
    cam = camera()
    with world(cam, store=str(store), create_store=True) as w:
        w.brush((40, 150, 40), "sphere", "add", (0.5, 0.5, 0.5), radius=5, colour=(255, 0, 0))
        w.save()
        assert w.stats()["dirty_tiles"] == 0 and w.stats()["store_bytes"] > 0
        assert w.take_errors() == []
    assert w8_height(40, 40) < 140 and w8_height(44, 40) < 140
    voxels = np.array([[40, 150, 40], [44, 150, 40], [40, 156, 40]], dtype=np.int64)
    with world(cam, store=str(store)) as w:
        q = w.query(voxels)
        np.testing.assert_array_equal(q["occupied"], [True, True, False])
        assert packed(q["colour"][0]) == pack((1, 0, 0))
        assert w.stats()["tiles_loaded"] >= 1
    # A store made for another generator is refused.
    with pytest.raises(sabre.SabreError):
        sabre.World("terrain", terrain={"scene_size": 256}, camera=cam, tile_log2=T, view_distance=64.0,
                    store=str(store))


class Plane:
    """A Python generator: the ground y < 40 plus a ball of radius 10 around (50, 60, 50), recording
    the threads that call it."""

    def __init__(self):
        self.threads = set()
        self.lock = threading.Lock()

    def occupied(self, x, y, z):
        return y < 40 or (x + 0.5 - 50) ** 2 + (y + 0.5 - 60) ** 2 + (z + 0.5 - 50) ** 2 <= 100

    def shape(self, x, y, z, size):
        with self.lock:
            self.threads.add(threading.get_ident())
        if y + size <= 40:
            return sabre.FULL
        if y >= 40 and (x >= 61 or x + size <= 39 or z >= 61 or z + size <= 39 or y >= 71 or y + size <= 49):
            return sabre.EMPTY
        if size == 1:
            return sabre.PARTIAL if self.occupied(x, y, z) else sabre.EMPTY
        return sabre.PARTIAL

    def colour(self, x, y, z, size):
        return (0, 200, 0) if y < 40 else (200, 0, 0)


def test_python_generator_from_worker_threads():
    g = Plane()
    cam = sabre.WorldCamera((50, 80, 50), (0.3, -1, 0.2), width=32, height=32)
    with sabre.World(g.shape, colour=g.colour, name="plane", camera=cam, tile_log2=4, tile_layers=6,
                     view_distance=40.0, full_detail_distance=1e6, workers=2) as w:
        w.settle(cam)
        assert len(g.threads - {threading.get_ident()}) >= 1  # called from the world's workers
        box = np.stack(np.meshgrid(np.arange(30, 70), np.arange(30, 80), np.arange(30, 70), indexing="ij"),
                       axis=-1).reshape(-1, 3)
        q = w.query(box.astype(np.int64))
        want = np.array([g.occupied(*v) for v in box])
        np.testing.assert_array_equal(q["occupied"], want)
        green = 0 | 200 << 8 | 255 << 24
        assert (packed(q["colour"])[want & (box[:, 1] < 40)] == green).all()
        # A call that raced the workers' GIL takes did not deadlock: another render works.
        assert w.render(cam, threads=1).shape == (32, 32, 4)


def test_python_generator_exception_is_raised():
    calls = []

    def shape(x, y, z, size):
        calls.append(1)
        if len(calls) > 20:
            raise KeyError("generator broke")
        return sabre.PARTIAL if y < 8 else sabre.EMPTY

    cam = sabre.WorldCamera((0, 20, 0), (1, -1, 0), width=8, height=8)
    with pytest.raises(KeyError, match="generator broke"):
        w = sabre.World(shape, camera=cam, tile_log2=4, view_distance=40.0, workers=1)
        w.settle(cam)
        w.settle(sabre.WorldCamera((5000, 20, 0), (1, -1, 0), width=8, height=8))


def test_gil_is_released_during_long_calls():
    cam = camera(w=32, h=32)
    ticks = []
    stop = threading.Event()

    def tick():
        while not stop.is_set():
            ticks.append(1)
            stop.wait(0.001)

    t = threading.Thread(target=tick)
    t.start()
    # Creating and settling generate a few thousand tiles, with the GIL released.
    with world(cam, view_distance=400.0, full_detail_distance=1e6, workers=1) as w:
        w.settle(cam)
    stop.set()
    t.join()
    assert len(ticks) > 1


def test_bad_arguments():
    cam = camera()
    w = world(cam)
    with pytest.raises(TypeError):
        w.query(np.zeros((3, 3), dtype=np.float64))
    with pytest.raises(ValueError):
        w.query(np.zeros((3, 2), dtype=np.int64))
    with pytest.raises(ValueError):
        w.cast_rays(np.zeros((2, 3), dtype=np.int64), np.zeros((3, 3)))
    with pytest.raises(sabre.SabreError):
        w.cast_rays(np.zeros((1, 3), dtype=np.int64), np.zeros((1, 3)))  # zero direction
    with pytest.raises(ValueError):
        w.brush((0, 0, 0), "cone", "add", (0, 0, 0), radius=1)
    with pytest.raises(ValueError):
        sabre.World("no_such_generator", camera=cam)
    with pytest.raises(TypeError):
        sabre.WorldCamera((0.5, 1, 2), (1, 0, 0))
    with pytest.raises(ValueError):
        w.query(np.array([[2**63 + 5, 0, 0]], dtype=np.uint64))
    w.close()
    assert w.closed
    with pytest.raises(ValueError):
        w.update(cam)
    assert sabre.World("w8_terrain", camera=cam, tile_log2=T, tile_layers=LAYERS, view_distance=32.0).stats()["tiles_resident"] > 0


# ---- user channels ------------------------------------------------------------------------------
class ChannelGround:
    """A Python generator with user channels: the ground y < g(x, z) in [6, 11), every leaf one voxel
    (FULL only at size 1), so that each voxel's values are the value functions' at that voxel: a
    uint8 "material" (x + 2y + 3z) mod 5 and a float32 x 2 "heat" (x / 4, y - z / 2)."""

    @staticmethod
    def ground(x, z):
        return 6 + (x * 7 + z * 13) % 5

    def shape(self, x, y, z, size):
        if y >= 11 or y + size <= 0:
            return sabre.EMPTY
        if size == 1:
            return sabre.FULL if 0 <= y < self.ground(x, z) else sabre.EMPTY
        return sabre.PARTIAL

    @staticmethod
    def material(x, y, z, size):
        return (x + 2 * y + 3 * z) % 5

    @staticmethod
    def heat(x, y, z, size):
        return (x / 4.0, y - z / 2.0)

    def dense(self, box):
        """Occupancy, material and heat of each voxel of box ((N, 3) ints), from the formulas."""
        x, y, z = box[:, 0], box[:, 1], box[:, 2]
        occ = (y >= 0) & (y < 6 + (x * 7 + z * 13) % 5)
        mat = np.where(occ, (x + 2 * y + 3 * z) % 5, 0).astype(np.uint8)
        heat = np.where(occ[:, None], np.stack([x / 4.0, y - z / 2.0], axis=1), 0).astype(np.float32)
        return occ, mat, heat


CHANNELS = {"material": np.uint8, "heat": (np.float32, 2)}


def channel_world(g, cam, **kw):
    args = dict(channels=CHANNELS, reductions={"material": "mode"},
                values={"material": g.material, "heat": g.heat}, name="channel_ground", camera=cam, tile_log2=4,
                tile_layers=1, view_distance=24.0, full_detail_distance=8.0, workers=2)
    args.update(kw)
    return sabre.World(g.shape, **args)


def region(x0, z0, nx, nz, ny=16):
    return np.stack(np.meshgrid(np.arange(x0, x0 + nx), np.arange(ny), np.arange(z0, z0 + nz), indexing="ij"),
                    axis=-1).reshape(-1, 3).astype(np.int64)


def test_world_channels_from_python_value_functions():
    g = ChannelGround()
    cam = sabre.WorldCamera((16, 30, 16), (0.4, -1, 0.3), width=24, height=16)
    box = region(-8, -8, 40, 40)
    occ, mat, heat = g.dense(box)
    # A synchronous build (settle), then the queries, against the formulas.
    with channel_world(g, cam) as ref:
        ref.settle(cam)
        assert [(c["name"], c["dtype"], c["components"], c["reduction"], c["builtin"]) for c in ref.channels()] == [
            ("material", "uint8", 1, "mode", False), ("heat", "float32", 2, "mean", False)]
        levels = set(int(v) for v in ref.tiles()["level"])
        assert max(levels) > 0  # coarse tiles too (their values are cut from the full tiles)
        want = ref.query(box)
        np.testing.assert_array_equal(want["occupied"], occ)
        np.testing.assert_array_equal(want["channels"]["material"], mat)
        np.testing.assert_array_equal(want["channels"]["heat"], heat)
        image = ref.render(cam, threads=1)
    # A streamed world (updates only) gives the same queries and, once it holds the settled tiles,
    # the same image.
    with channel_world(g, cam) as w:
        for _ in range(100000):
            w.update(cam)
            s = w.stats()
            if s["tiles_queued"] == 0 and s["tiles_building"] == 0:
                break
        got = w.query(box)
        for key in ("occupied",):
            np.testing.assert_array_equal(got[key], want[key])
        for name in CHANNELS:
            np.testing.assert_array_equal(got["channels"][name], want["channels"][name])
        w.settle(cam)
        np.testing.assert_array_equal(w.render(cam, threads=1), image)


def test_world_value_function_errors_are_raised():
    g = ChannelGround()
    cam = sabre.WorldCamera((8, 30, 8), (0.4, -1, 0.3), width=8, height=8)
    with pytest.raises(ValueError):
        channel_world(g, cam, values={"nosuch": g.material})
    with pytest.raises(ValueError):
        sabre.World("w8_terrain", camera=cam, channels=CHANNELS, values={"material": g.material})
    with pytest.raises(TypeError):
        channel_world(g, cam, channels={"material": np.float64})
    with pytest.raises(ValueError):
        channel_world(g, cam, channels={"material": (np.uint8, 5)})
    with pytest.raises(ValueError):
        channel_world(g, cam, reductions={"material": "median"})
    # A value function returning the wrong number of components: raised by the call that ran it.
    with pytest.raises(ValueError, match="heat"):
        channel_world(g, cam, values={"material": g.material, "heat": lambda x, y, z, s: 1.0})
    with pytest.raises(ValueError, match="material"):
        channel_world(g, cam, values={"material": lambda x, y, z, s: 300})


def test_world_edits_with_values_across_tile_borders_against_a_dense_model(rng):
    # The W8 terrain with two user channels at their defaults; edits across the borders of four
    # tile columns give values, checked against a dense numpy model of occupancy and both channels.
    x0 = 1 << 40
    cam = camera(x=x0, z=x0)
    defaults = {"heat": (1.5, -2.0)}
    with world(cam, channels=CHANNELS, reductions={"material": "mode"}, defaults=defaults) as w:
        lo = np.array([x0 - 20, 60, x0 - 20])
        n = (40, 80, 40)
        grid = np.stack(np.meshgrid(*[np.arange(k) for k in n], indexing="ij"), axis=-1).reshape(-1, 3) + lo
        h = heights(x0 - 20, x0 - 20, 40, 40)
        occ = (grid[:, 1] < h[grid[:, 0] - lo[0], grid[:, 2] - lo[2]]).reshape(n)
        mat = np.zeros(n, np.uint8)
        heat = np.zeros(n + (2,), np.float32)
        heat[occ] = defaults["heat"]

        def at(v):
            v = np.asarray(v) - lo
            return v[:, 0], v[:, 1], v[:, 2]

        q = w.query(grid.astype(np.int64))
        np.testing.assert_array_equal(q["channels"]["heat"].reshape(n + (2,)), heat)
        for step in range(3):
            new = np.unique(rng.integers(0, n, (150, 3)), axis=0) + lo
            m = rng.integers(0, 5, len(new), dtype=np.uint8)
            w.insert(new.astype(np.int64), channels={"material": m})
            occ[at(new)] = True
            mat[at(new)] = m
            heat[at(new)] = defaults["heat"]
            target = np.unique(rng.integers(0, n, (200, 3)), axis=0) + lo
            hv = rng.normal(size=(len(target), 2)).astype(np.float32)
            w.paint(target.astype(np.int64), channels={"heat": hv})
            painted = occ[at(target)]
            heat[tuple(a[painted] for a in at(target))] = hv[painted]
            gone = np.unique(rng.integers(0, n, (60, 3)), axis=0) + lo
            w.delete(gone.astype(np.int64))
            occ[at(gone)] = False
            mat[at(gone)] = 0
            heat[at(gone)] = 0
        # A paint sphere centred on a tile corner, giving material 4 and a heat.
        c = np.array([x0 + 0.5, 100.5, x0 + 0.5])
        d2 = ((grid + 0.5 - c) ** 2).sum(axis=1).reshape(n)
        w.brush((x0, 100, x0), "sphere", "paint", (0.5, 0.5, 0.5), radius=9,
                values={"material": 4, "heat": (0.25, 8.0)})
        inside = occ & (d2 <= 81)
        mat[inside] = 4
        heat[inside] = (0.25, 8.0)
        q = w.query(grid.astype(np.int64))
        np.testing.assert_array_equal(q["occupied"].reshape(n), occ)
        np.testing.assert_array_equal(q["channels"]["material"].reshape(n), mat)
        np.testing.assert_array_equal(q["channels"]["heat"].reshape(n + (2,)), heat)
        with pytest.raises(TypeError):
            w.insert(new.astype(np.int64), channels={"material": m.astype(np.int64)})
        with pytest.raises(sabre.SabreError):
            w.insert(new.astype(np.int64), channels={"nosuch": m})
        with pytest.raises(ValueError):
            w.brush((x0, 100, x0), "sphere", "paint", (0.5, 0.5, 0.5), radius=2, values={"material": 256})


def test_world_palette_is_kept_in_the_store(tmp_path):
    store = tmp_path / "store"
    cam = camera(w=32, h=24)
    args = dict(channels={"material": np.uint8}, reductions={"material": "mode"}, store=str(store))
    with world(cam, create_store=True, **args) as w:
        default = w.palette
        assert default.shape == (256,)
        w.settle(cam)
        w.brush((40, 140, 40), "sphere", "add", (0.5, 0.5, 0.5), radius=6, values={"material": 3})
        p = w.palette
        p["albedo"][3] = (1.0, 0.0, 0.0)
        p["emission"][3] = (0.5, 0.25, 0.0)
        p["user"][3] = 77
        w.palette = p
        w.set_palette(np.array([[0, 0.5, 1, 0.5, 0, 0, 0, 0, 0]], dtype=np.float32), first=0)
        want = w.palette
        assert want["user"][3] == 77 and tuple(want["albedo"][0]) == (0.0, 0.5, 1.0)
        w.settle(cam)
        image = w.render(cam, threads=1)
    assert (store / "palette.sbr").exists()
    with world(cam, **args) as w:
        np.testing.assert_array_equal(w.palette, want)
        w.settle(cam)
        np.testing.assert_array_equal(w.render(cam, threads=1), image)
    # A forged palette file is refused, naming it; removed, the default palette comes back.
    data = (store / "palette.sbr").read_bytes()
    (store / "palette.sbr").write_bytes(data[: len(data) // 2])
    with pytest.raises(sabre.SabreError) as e:
        world(cam, **args)
    assert e.value.name == "SBR_ERROR_CORRUPT" and "palette.sbr" in str(e.value)
    (store / "palette.sbr").unlink()
    with world(cam, **args) as w:
        np.testing.assert_array_equal(w.palette, default)
    with world(cam) as w:
        with pytest.raises(ValueError):
            w.palette = np.zeros((3, 9), np.float32)
        with pytest.raises(sabre.SabreError):
            w.set_palette(np.full((1, 9), 2.0, np.float32), first=5)  # albedo over 1
