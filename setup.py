#!/usr/bin/python3
"""The `sabre` Python package from the source tree, offline, with Debian's packages only:

    /usr/bin/python3 -m pip install --no-build-isolation .

setuptools runs the project's CMake build (SABRE_PYTHON=ON, no tests, tools, benchmarks or
viewer) in its build folder and packages python/sabre with the extension sabre._sabre, which links
the static library (no LD_LIBRARY_PATH needed). Extra CMake arguments: the CMAKE_ARGS environment
variable (e.g. CMAKE_ARGS="-DSABRE_WITH_GL=OFF"); parallel jobs: SABRE_JOBS (default: all cores).
numpy is not declared as a requirement: it comes from Debian (python3-numpy), which pip cannot
install offline.
"""
import os
import pathlib
import re
import shlex
import shutil
import subprocess
import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = pathlib.Path(__file__).resolve().parent


def version():
    text = (ROOT / "include" / "sabre" / "sabre.h").read_text()
    parts = [re.search(r"#define SABRE_VERSION_%s (\d+)" % p, text).group(1) for p in ("MAJOR", "MINOR", "PATCH")]
    return ".".join(parts)


class CMakeExtension(Extension):
    def __init__(self, name):
        super().__init__(name, sources=[])


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        target = pathlib.Path(self.get_ext_fullpath(ext.name)).resolve()
        build = pathlib.Path(self.build_temp).resolve() / "cmake"
        build.mkdir(parents=True, exist_ok=True)
        args = [
            "cmake", "-S", str(ROOT), "-B", str(build),
            "-DCMAKE_BUILD_TYPE=Release",
            "-DPython3_EXECUTABLE=" + sys.executable,
            "-DSABRE_PYTHON=ON", "-DSABRE_BUILD_TESTS=OFF", "-DSABRE_BUILD_TOOLS=OFF",
            "-DSABRE_BUILD_BENCH=OFF", "-DSABRE_BUILD_VIEWER=OFF", "-DSABRE_INSTALL=OFF",
        ] + shlex.split(os.environ.get("CMAKE_ARGS", ""))
        subprocess.run(args, check=True)
        jobs = os.environ.get("SABRE_JOBS", str(os.cpu_count() or 2))
        subprocess.run(["cmake", "--build", str(build), "--target", "_sabre", "--parallel", jobs], check=True)
        built = next((build / "python" / "sabre").glob("_sabre*.so"))
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(built, target)


setup(
    name="sabre",
    version=version(),
    description="Sparse voxel octree scenes: storage, construction, queries and ray casting (numpy binding)",
    packages=["sabre"],
    package_dir={"sabre": "python/sabre"},
    package_data={"sabre": ["*.pyi", "py.typed"]},
    ext_modules=[CMakeExtension("sabre._sabre")],
    cmdclass={"build_ext": CMakeBuild},
    # setuptools' folders (and the CMake build, under its temp folder) inside the usual build/,
    # apart from a CMake build there; SABRE_SETUP_BUILD_DIR moves them.
    options={
        "build": {"build_base": os.environ.get("SABRE_SETUP_BUILD_DIR", "build/python-setup")},
        "egg_info": {"egg_base": os.environ.get("SABRE_SETUP_BUILD_DIR", "build/python-setup")},
    },
    python_requires=">=3.9",
    zip_safe=False,
)
