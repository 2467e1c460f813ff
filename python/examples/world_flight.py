#!/usr/bin/python3
"""Fly over a streamed world: the W8 terrain (or a Python generator) generated on demand around a
moving camera within a memory budget, a crater dug where the view ray meets the ground, and the
last frame written to a PNG.

    /usr/bin/python3 python/examples/world_flight.py [--frames 20] [--far] [--python] [--out flight.png]
"""
import argparse
import math

import numpy as np

import sabre


class Hills:
    """An example user generator: rolling hills h(x, z) = 40 + 12 sin(x / 50) cos(z / 70). The world
    calls shape() from its worker threads with boxes [x, x+size) x [y, y+size) x [z, z+size) of
    world voxels (Python ints, any size, 2^40 out as well)."""

    def height(self, x, z):
        return 40 + 12 * math.sin(x / 50) * math.cos(z / 70)

    def shape(self, x, y, z, size):
        if y >= 52:
            return sabre.EMPTY
        if y + size <= 28:
            return sabre.FULL
        if size == 1:
            return sabre.PARTIAL if y + 0.5 < self.height(x + 0.5, z + 0.5) else sabre.EMPTY
        return sabre.PARTIAL

    def colour(self, x, y, z, size):
        return (70, 140, 60) if y > 35 else (150, 120, 80)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=20)
    p.add_argument("--far", action="store_true", help="fly 2^40 voxels out (the same ground)")
    p.add_argument("--python", action="store_true", help="use the Python generator (small and slow)")
    p.add_argument("--out", default="flight.png")
    a = p.parse_args(argv)

    x0 = 1 << 40 if a.far else 0
    if a.python:
        hills = Hills()
        make = lambda cam: sabre.World(hills.shape, colour=hills.colour, name="hills", camera=cam, tile_log2=5,
                                       tile_layers=2, view_distance=120.0, workers=2)
        eye_y, step = 70, 2
    else:
        make = lambda cam: sabre.World("w8_terrain", camera=cam, tile_log2=7, tile_layers=2, view_distance=600.0,
                                       budget_bytes=256 << 20)
        eye_y, step = 200, 8
    cam = sabre.WorldCamera((x0, eye_y, x0), (1, -0.35, 0.2), width=160, height=90, eye_offset=(0, 0, 0.5))
    with make(cam) as world:
        for t in range(a.frames):
            cam = sabre.WorldCamera((x0 + step * t, eye_y, x0), (1, -0.35, 0.2), width=160, height=90,
                                    eye_offset=(0, 0, 0.5))
            world.update(cam)  # never waits for generation
            image = world.render(cam, threads=1)
        world.settle(cam)  # everything the camera asks for, at full detail
        hit = world.cast_rays(np.array([cam.eye]), np.array([cam.forward]), offsets=np.array([cam.eye_offset]))
        if hit["hit"][0]:
            removed = world.brush(tuple(int(v) for v in hit["voxel"][0]), "sphere", "remove", (0.5, 0.5, 0.5),
                                  radius=6)
            print("crater of %d voxels at %s" % (removed, tuple(int(v) for v in hit["voxel"][0])))
        image = world.render(cam, shadows=True, threads=1)
        s = world.stats()
        print("tiles resident %d, resident %.1f MiB of %.0f MiB" % (s["tiles_resident"], s["resident_bytes"] / 2**20,
                                                                 s["budget_bytes"] / 2**20))
    sabre.write_png(a.out, image)
    print("wrote " + a.out)


if __name__ == "__main__":
    main()
