#!/usr/bin/python3
"""Carve a scene from numpy masks: a block, a tunnel through it and a spherical bite, built from a
dense boolean volume, edited with coordinate arrays, checked against numpy and rendered to a PNG.

    /usr/bin/python3 python/examples/carve_mask.py [--size 64] [--out carved.png]
"""
import argparse
import sys

import numpy as np

import sabre


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--size", type=int, default=64, help="voxels along each axis (a power of two)")
    p.add_argument("--out", default="carved.png")
    a = p.parse_args(argv)
    n = a.size

    # Voxel centres, indexed [x, y, z] like every volume the package reads.
    c = np.arange(n) + 0.5
    x, y, z = np.meshgrid(c, c, c, indexing="ij")
    block = (np.abs(x - n / 2) < n * 0.35) & (np.abs(y - n / 2) < n * 0.25) & (np.abs(z - n / 2) < n * 0.35)
    tunnel = (x - n / 2) ** 2 + (y - n / 2) ** 2 < (n * 0.12) ** 2
    bite = (x - n * 0.85) ** 2 + (y - n * 0.75) ** 2 + (z - n * 0.2) ** 2 < (n * 0.3) ** 2

    # Colour by height: linear RGBA8 per voxel.
    colour = np.zeros((n, n, n, 4), np.uint8)
    colour[..., 0] = (y / n * 255).astype(np.uint8)
    colour[..., 1] = 120
    colour[..., 2] = 255 - colour[..., 0]
    colour[..., 3] = 255

    scene = sabre.Scene.from_dense(block, colour=colour)
    # Carve: delete the voxels of the tunnel and the bite that the block holds.
    carve = block & (tunnel | bite)
    scene.delete(np.argwhere(carve))
    # Paint the tunnel's walls (the block's voxels next to the tunnel) white.
    wall = block & ~carve & ((x - n / 2) ** 2 + (y - n / 2) ** 2 < (n * 0.12 + 1.5) ** 2)
    scene.paint(np.argwhere(wall), colour=np.full((int(wall.sum()), 4), 255, np.uint8))

    # The scene now holds exactly the numpy result.
    coords, channels = scene.voxels()
    result = np.zeros_like(block)
    result[tuple(coords.T)] = True
    expected = block & ~carve
    if not np.array_equal(result, expected):
        print("carve_mask: the scene differs from the numpy mask", file=sys.stderr)
        return 1

    camera = sabre.Camera.frame(scene, 640, 480, direction=(-0.7, -0.5, 0.6))
    sabre.write_png(a.out, scene.render(camera, 640, 480))
    print(f"carved {int(carve.sum())} voxels, painted {int(wall.sum())}; {len(coords)} left; wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
