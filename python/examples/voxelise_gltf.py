#!/usr/bin/python3
"""Voxelise a glTF model and write a PNG of it.

    /usr/bin/python3 python/examples/voxelise_gltf.py [model.glb] [--depth 8] [--out bunny.png]
                                                      [--width 640] [--height 480] [--gpu]

Without a model it voxelises the bunny of the repository's assets/ folder.
"""
import argparse
import pathlib
import sys

import sabre


def main(argv=None):
    default = pathlib.Path(__file__).resolve().parents[2] / "assets" / "bunny.glb"
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("model", nargs="?", default=str(default), help="a .glb or .gltf file")
    p.add_argument("--depth", type=int, default=8, help="2**depth voxels along the model's bounding cube")
    p.add_argument("--solid", action="store_true", help="fill the inside of a closed mesh")
    p.add_argument("--out", default="voxelised.png", help="the PNG to write")
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--gpu", action="store_true", help="render with OpenGL (a headless EGL context)")
    a = p.parse_args(argv)

    def progress(fraction):
        print(f"\rvoxelising {fraction:5.0%}", end="", file=sys.stderr)

    scene = sabre.Scene.import_gltf(a.model, a.depth, solid=a.solid, progress=progress)
    print(file=sys.stderr)
    stats = scene.stats()
    camera = sabre.Camera.frame(scene, a.width, a.height)
    image = scene.render(camera, a.width, a.height, gpu=a.gpu)
    sabre.write_png(a.out, image)
    print(f"{a.model}: {stats['voxels']} voxels at depth {a.depth}, {stats['total_bytes']} bytes; wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
