"""Python threads calling in parallel: readers share a scene, writers of different scenes run at
once, a writer and readers of one scene serialise, Python samplers are called from the library's
worker threads, and GPU renders get a context per thread. Every result is checked against the same
work done serially."""
import threading

import numpy as np

import sabre
from conftest import all_coords, dense_of


def run_threads(fns):
    errors = []
    results = [None] * len(fns)

    def wrap(i, fn):
        try:
            results[i] = fn()
        except BaseException as e:  # noqa: BLE001 - reported below
            errors.append(e)

    ts = [threading.Thread(target=wrap, args=(i, f)) for i, f in enumerate(fns)]
    for t in ts:
        t.start()
    for t in ts:
        t.join(timeout=300)
        assert not t.is_alive(), "a thread did not finish (deadlock?)"
    if errors:
        raise errors[0]
    return results


def test_parallel_readers_of_one_scene():
    s = sabre.Scene.sphere(6)
    cam = sabre.Camera.frame(s, 48, 32)
    coords = all_coords(64)[::7]
    want_q = s.query(coords)
    want_img = s.render(cam, 48, 32, threads=1)
    rng = np.random.default_rng(5)
    o = rng.normal(size=(200, 3)) * 2 + 0.5
    d = 0.5 - o
    want_r = s.raycast(o, d)
    want_v = s.voxels()[0]

    def reader(k):
        def f():
            for _ in range(3):
                if k % 4 == 0:
                    assert np.array_equal(s.query(coords)["colour"], want_q["colour"])
                elif k % 4 == 1:
                    assert np.array_equal(s.render(cam, 48, 32, threads=1), want_img)
                elif k % 4 == 2:
                    assert np.array_equal(s.raycast(o, d)["distance"], want_r["distance"])
                else:
                    assert np.array_equal(s.voxels()[0], want_v)
            return True
        return f

    assert all(run_threads([reader(k) for k in range(8)]))


def test_parallel_writers_of_different_scenes():
    rng = np.random.default_rng(9)
    batches = [rng.integers(0, 32, (800, 3)).astype(np.int32) for _ in range(6)]

    def work(b):
        s = sabre.Scene.empty(5)
        s.insert(b)
        s.delete(b[::3])
        s.brush("sphere", "add", (16.2, 16.1, 16.3), radius=4.1)
        return dense_of(s)

    serial = [work(b) for b in batches]
    parallel = run_threads([lambda b=b: work(b) for b in batches])
    for a, b in zip(serial, parallel):
        assert np.array_equal(a, b)


def test_writer_and_readers_of_one_scene():
    s = sabre.Scene.empty(5, colour=True)
    rng = np.random.default_rng(3)
    batches = [rng.integers(0, 32, (500, 3)).astype(np.int32) for _ in range(20)]
    stop = threading.Event()

    def writer():
        for b in batches:
            s.insert(b, colour=np.full((len(b), 4), 7, np.uint8))
        stop.set()

    def reader():
        counts = []
        while not stop.is_set():
            counts.append(s.stats()["voxels"])
            q = s.query(batches[0])
            # a reader never sees half an edit: the first batch is all in or all out
            assert q["occupied"].all() or not q["occupied"].any()
        # only inserts: the count never goes down
        assert counts == sorted(counts)
        return True

    run_threads([writer, reader, reader])
    ref = np.zeros((32, 32, 32), bool)
    for b in batches:
        ref[b[:, 0], b[:, 1], b[:, 2]] = True
    assert np.array_equal(dense_of(s), ref)


def test_python_sampler_on_worker_threads_with_other_python_threads():
    def shape(x, y, z, size):
        if x >= 16:
            return sabre.EMPTY
        return sabre.FULL if x + size <= 16 else sabre.PARTIAL

    ref = dense_of(sabre.Scene.box(6, (0, 0, 0), (16, 64, 64), colour=False, normals=False))
    results = run_threads([lambda: dense_of(sabre.Scene.from_function(6, shape, threads=4)) for _ in range(3)])
    for r in results:
        assert np.array_equal(r, ref)


def test_gpu_render_per_thread(gpu_available):
    if not gpu_available:
        return
    s = sabre.Scene.sphere(6)
    cam = sabre.Camera.frame(s, 32, 24)
    want = s.render(cam, 32, 24, gpu=True)
    images = run_threads([lambda: s.render(cam, 32, 24, gpu=True) for _ in range(3)])
    for img in images:
        assert np.array_equal(img, want)
    s.close()  # frees every thread's GPU copy


def test_pastes_in_opposite_directions_do_not_deadlock():
    # Two threads paste a into b and b into a at once, many times: each paste holds its source for
    # reading and its destination alone, so the two orders must not wait for each other. The result
    # equals the same pastes done serially in some order; with union-pastes of the whole scenes
    # both end up as the union of the two.
    rng = np.random.default_rng(11)
    va, vb = rng.random((2, 32, 32, 32)) < 0.2
    a, b = sabre.Scene.from_dense(va), sabre.Scene.from_dense(vb)
    run_threads([lambda: [a.paste(b, (0, 0, 0), "union") for _ in range(20)],
                 lambda: [b.paste(a, (0, 0, 0), "union") for _ in range(20)]])
    assert np.array_equal(dense_of(a), va | vb) and np.array_equal(dense_of(b), va | vb)


def test_copy_region_runs_beside_other_readers():
    s = sabre.Scene.sphere(6)
    want = dense_of(s)[10:40, 5:50, 20:30]
    results = run_threads([lambda: dense_of(s.copy_region((10, 5, 20), (39, 49, 29)))[:30, :45, :10]
                           for _ in range(4)])
    for r in results:
        assert np.array_equal(r, want)
