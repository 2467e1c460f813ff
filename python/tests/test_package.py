"""The package itself: its stubs and docstrings cover the compiled module, the examples and the
README's first Python block run from another folder, and the package installs (cmake --install,
pip install --no-build-isolation .) and imports without LD_LIBRARY_PATH."""
import ast
import os
import pathlib
import re
import subprocess
import sys

import numpy as np
import pytest

import sabre
from conftest import SOURCE_DIR

PY = sys.executable
STUBS = SOURCE_DIR / "python" / "sabre" / "_sabre.pyi"


def env_without_build_tree(**extra):
    env = {k: v for k, v in os.environ.items() if k not in ("LD_LIBRARY_PATH", "PYTHONPATH")}
    env.update(extra)
    return env


def stub_names():
    tree = ast.parse(STUBS.read_text())
    top, methods = set(), {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            top.add(node.name)
            methods[node.name] = {n.name for n in node.body if isinstance(n, ast.FunctionDef)} | {
                n.target.id for n in node.body if isinstance(n, ast.AnnAssign)}
        elif isinstance(node, ast.FunctionDef):
            top.add(node.name)
        elif isinstance(node, ast.AnnAssign):
            top.add(node.target.id)
    return top, methods


def public(obj):
    return {n for n in dir(obj) if not n.startswith("_")}


def test_stubs_cover_the_module_and_everything_has_a_docstring():
    top, methods = stub_names()
    assert public(sabre._sabre) <= top, public(sabre._sabre) - top
    for cls in ("Scene", "Camera", "World", "WorldCamera"):
        have = public(getattr(sabre, cls)) | {"__init__", "__enter__", "__exit__"} & set(dir(getattr(sabre, cls)))
        assert public(getattr(sabre, cls)) <= methods[cls], public(getattr(sabre, cls)) - methods[cls]
        assert methods[cls] - {"__init__", "__enter__", "__exit__"} <= have
    for name in public(sabre.Scene) - {"closed", "depth", "size", "origin", "voxel_size", "scale_exponent",
                                       "has_colour", "has_normal"}:
        assert getattr(sabre.Scene, name).__doc__, name
    for name in public(sabre.World) - {"closed"}:
        assert getattr(sabre.World, name).__doc__, name
    assert "x, y, z" in sabre.__doc__ and "volume[x, y, z]" in sabre.__doc__


def run_script(args, cwd):
    r = subprocess.run([PY, *args], cwd=cwd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    return r.stdout


def test_examples_run(tmp_path):
    out = run_script([str(SOURCE_DIR / "python" / "examples" / "voxelise_gltf.py"), "--depth", "6", "--width", "64",
                      "--height", "48", "--out", "bunny.png"], tmp_path)
    assert "wrote bunny.png" in out and (tmp_path / "bunny.png").read_bytes()[:4] == b"\x89PNG"
    out = run_script([str(SOURCE_DIR / "python" / "examples" / "carve_mask.py"), "--size", "32", "--out", "c.png"],
                     tmp_path)
    assert "carved" in out and (tmp_path / "c.png").exists()
    out = run_script([str(SOURCE_DIR / "python" / "examples" / "world_flight.py"), "--frames", "3", "--far",
                      "--out", "w.png"], tmp_path)
    assert "crater of" in out and (tmp_path / "w.png").read_bytes()[:4] == b"\x89PNG"
    out = run_script([str(SOURCE_DIR / "python" / "examples" / "world_flight.py"), "--python", "--frames", "2",
                      "--out", "p.png"], tmp_path)
    assert "wrote p.png" in out


def test_readme_first_python_block_runs(tmp_path):
    text = (SOURCE_DIR / "README.md").read_text()
    block = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    (tmp_path / "readme.py").write_text(block)
    out = run_script(["readme.py"], tmp_path)
    assert "[ True False]" in out and (tmp_path / "ball.png").exists()


def check_installed(site, tmp_path):
    so = next((site / "sabre").glob("_sabre*.so"))
    needed = subprocess.run(["readelf", "-d", str(so)], capture_output=True, text=True).stdout
    assert "libsabre" not in needed  # the static library is linked in
    code = ("import sabre, numpy as np; s = sabre.Scene.sphere(5); print(sabre.__file__); "
            "print(s.stats()['voxels'])")
    r = subprocess.run([PY, "-c", code], cwd=tmp_path, capture_output=True, text=True,
                       env=env_without_build_tree(PYTHONPATH=str(site)))
    assert r.returncode == 0, r.stderr
    file, voxels = r.stdout.split()
    assert file.startswith(str(site)) and int(voxels) == sabre.Scene.sphere(5).stats()["voxels"]
    assert (site / "sabre" / "_sabre.pyi").exists() and (site / "sabre" / "py.typed").exists()


def test_cmake_install(tmp_path):
    build = os.environ.get("SABRE_BUILD_DIR")
    if not build:
        pytest.skip("SABRE_BUILD_DIR is not set (run through ctest)")
    prefix = tmp_path / "prefix"
    subprocess.run(["cmake", "--install", build, "--prefix", str(prefix), "--component", "sabre_python"], check=True,
                   capture_output=True)
    site = next(prefix.glob("lib/python3*/*-packages"))
    check_installed(site, tmp_path)


def test_pip_install_from_the_source_tree(tmp_path):
    build = os.environ.get("SABRE_BUILD_DIR")
    if not build:
        pytest.skip("SABRE_BUILD_DIR is not set (run through ctest)")
    target = tmp_path / "site"
    env = env_without_build_tree(SABRE_SETUP_BUILD_DIR=str(pathlib.Path(build) / "python-pip"),
                                 CMAKE_ARGS=os.environ.get("SABRE_TEST_CMAKE_ARGS", ""),
                                 PIP_NO_INDEX="1", PIP_DISABLE_PIP_VERSION_CHECK="1")
    r = subprocess.run([PY, "-m", "pip", "install", "--no-build-isolation", "--no-index", "--target", str(target),
                        str(SOURCE_DIR)], cwd=tmp_path, capture_output=True, text=True, env=env, timeout=1500)
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-4000:]
    assert not list(SOURCE_DIR.glob("*.egg-info"))  # nothing written into the source tree
    check_installed(target, tmp_path)
