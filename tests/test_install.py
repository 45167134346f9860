"""The project installed as a wheel (``pip install .``, not editable) into a fresh virtual
environment finds its shipped models and scene files as package data.

No network is needed: the fresh venv sees the current environment's dependencies (drake,
torch, ...) through a ``.pth`` file naming the current site-packages. A directory listed
in a ``.pth`` file is added to ``sys.path`` but the ``.pth`` files inside it are not
processed, so the current environment's editable install of pile_drake (its
``__editable__`` finder) stays inactive there: the test checks that pile_drake cannot be
imported in the fresh venv before the wheel is installed. The wheel is built without
build isolation (setuptools comes from the current environment) and from a copy of the
source tree, so the build's ``build/`` and ``*.egg-info`` land in ``tmp_path``, never in
the checkout (and a stale ``build/lib`` in the checkout cannot leak into the wheel).
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
import json
import os
import shutil
import site
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

# What a source copy leaves out: the checkout's environments, build outputs and caches.
_TOP_LEVEL_SKIP = {".git", ".venv", "venv", "build", "dist", ".pytest_cache", "out", "demo_out", "report_work"}


def _ignore(directory, names):
    skip = {n for n in names if n == "__pycache__" or n.endswith(".egg-info") or n.endswith(".pyc")}
    if Path(directory).resolve() == REPO:
        skip |= _TOP_LEVEL_SKIP & set(names)
    return skip


def _current_site_dirs() -> list[str]:
    """The current environment's site-packages folders (where the dependencies are)."""
    dirs = [sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"], *site.getsitepackages()]
    if site.ENABLE_USER_SITE and os.path.isdir(site.getusersitepackages()):
        dirs.append(site.getusersitepackages())
    return list(dict.fromkeys(d for d in dirs if os.path.isdir(d)))


def _own_entries() -> dict:
    """pile_drake's entries in the current site-packages (its package, dist-info, editable
    finder and .pth), with their modification times."""
    return {
        str(p): p.stat().st_mtime_ns
        for d in _current_site_dirs()
        for p in Path(d).iterdir()
        if "pile_drake" in p.name or "pile-drake" in p.name
    }


def _clean_env() -> dict:
    env = dict(os.environ)
    for var in (
        "PILE_DRAKE_MODELS",
        "PILE_DRAKE_SCENE_MODELS",
        "PYTHONPATH",
        "PYTHONHOME",
        "PYTHONSTARTUP",
        "VIRTUAL_ENV",
        "PYTHONSAFEPATH",
    ):
        env.pop(var, None)
    for var in [v for v in env if v.startswith("PIP_")]:
        env.pop(var)
    env.update(
        PIP_CONFIG_FILE=os.devnull,
        PIP_DISABLE_PIP_VERSION_CHECK="1",
        PIP_NO_INPUT="1",
        PYTHONNOUSERSITE="1",
        MPLBACKEND="Agg",
    )
    return env


def _run(args, cwd, env, timeout=300):
    return subprocess.run([str(a) for a in args], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


def _check(proc):
    assert proc.returncode == 0, f"{proc.args} exited {proc.returncode}\nstdout:\n{proc.stdout}\nstderr:\n{proc.stderr}"
    return proc


def test_wheel_install_finds_shipped_models_and_scene(tmp_path):
    # Not imported here: importing setuptools replaces distutils in the test process.
    try:
        setuptools_version = importlib.metadata.version("setuptools")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("building without isolation needs setuptools in the current environment")
    major_minor = tuple(int(p) for p in setuptools_version.split(".")[:2])
    if major_minor < (70, 1) and importlib.util.find_spec("wheel") is None:
        pytest.skip("setuptools < 70.1 needs the wheel package to build a wheel")
    t0 = time.perf_counter()
    before = _own_entries()
    env = _clean_env()
    work = tmp_path / "work"  # the cwd of every run: the checkout is not on sys.path
    work.mkdir()

    # Without pip of its own where the current environment has one: Python 3.11's ensurepip
    # would also install its bundled setuptools 65, which shadows the current one and
    # cannot build a wheel without the wheel package.
    needs_own_pip = importlib.util.find_spec("pip") is None
    venv = tmp_path / "venv"
    _check(_run([sys.executable, "-m", "venv", *([] if needs_own_pip else ["--without-pip"]), venv], work, env))
    py = venv / "bin" / "python"
    new_site = Path(
        _check(_run([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], work, env)).stdout.strip()
    )
    assert new_site.is_relative_to(venv)
    if needs_own_pip:  # the current environment's setuptools builds the wheel, not ensurepip's
        for bundled in [
            *new_site.glob("setuptools"),
            *new_site.glob("setuptools-*"),
            *new_site.glob("_distutils_hack"),
            *new_site.glob("distutils-precedence.pth"),
            *new_site.glob("pkg_resources"),
        ]:
            shutil.rmtree(bundled) if bundled.is_dir() else bundled.unlink()
    (new_site / "_current_env_deps.pth").write_text("".join(f"{d}\n" for d in _current_site_dirs()))

    # The dependencies are visible, the editable install is not.
    probe = _check(
        _run(
            [
                py,
                "-c",
                "\n".join(
                    [
                        "import sys, pydrake, torch, numpy",
                        "try:\n    import pile_drake\nexcept ModuleNotFoundError:\n    print('no pile_drake')",
                        "else:\n    print('found', pile_drake.__file__)",
                        "print([m for m in sys.modules if 'editable' in m])",
                        "print([type(f).__name__ for f in sys.meta_path if 'editable' in type(f).__name__.lower()])",
                        f"print({str(REPO)!r} in sys.path)",
                    ]
                ),
            ],
            work,
            env,
        )
    ).stdout.split("\n")
    assert probe[:4] == ["no pile_drake", "[]", "[]", "False"], probe

    # Build and install the wheel from a copy of the source tree, offline. --ignore-installed:
    # the current environment's pile_drake metadata is visible through the .pth file, and
    # pip must not try to uninstall it.
    src = tmp_path / "src"
    shutil.copytree(REPO, src, ignore=_ignore)
    _check(
        _run(
            [
                py,
                "-m",
                "pip",
                "install",
                "--no-deps",
                "--no-build-isolation",
                "--no-index",
                "--ignore-installed",
                "-q",
                src,
            ],
            work,
            env,
        )
    )
    installed = new_site / "pile_drake"
    assert (venv / "bin" / "pile-drake").is_file()
    for rel in (
        "models/foresight/linear_nnls_32.npz",
        "models/foresight/linear_nnls_32.json",
        "models/package.xml",
        "models/arm_station.dmd.yaml",
        "models/iiwa14/iiwa14_primitive.urdf",
        "models/pusher_tool.urdf",
        "cli/__init__.py",
        "arm/scene.py",
    ):
        assert (installed / rel).is_file(), f"the wheel lacks pile_drake/{rel}"
    # Every shipped model file of the checkout is in the wheel.
    shipped = {
        p.relative_to(REPO / "models")
        for p in (REPO / "models").rglob("*")
        if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc"
    }
    missing = sorted(str(p) for p in shipped if not (installed / "models" / p).is_file())
    assert not missing, f"files of models/ missing from the wheel: {missing}"

    # Every module of the checkout is in the wheel (a package left out of pyproject's list is not).
    modules = {
        p.relative_to(REPO / "pile_drake") for p in (REPO / "pile_drake").rglob("*.py") if "__pycache__" not in p.parts
    }
    missing = sorted(str(p) for p in modules if not (installed / p).is_file())
    assert not missing, f"modules of pile_drake/ missing from the wheel (a package not in pyproject's list?): {missing}"

    # The package imported is the installed one, not the checkout.
    where = _check(
        _run(
            [
                py,
                "-c",
                "import pile_drake, pile_drake.models\n"
                "from pile_drake.util.files import shipped_models_dir\n"
                "print(pile_drake.__file__); print(shipped_models_dir())",
            ],
            work,
            env,
        )
    )
    package_file, models_dir = (Path(line) for line in where.stdout.split())
    assert package_file.is_relative_to(venv) and not package_file.is_relative_to(REPO), package_file
    assert models_dir == installed / "models", models_dir

    # The arm scene parses from the installed package data.
    scene = _check(
        _run(
            [
                py,
                "-c",
                "from pydrake.multibody.plant import MultibodyPlant\n"
                "from pile_drake.arm.scene import load_arm_scene, scene_models_dir\n"
                "s = load_arm_scene(MultibodyPlant(0.0))\n"
                "print(scene_models_dir()); print(s.plant.num_positions(s.arm))",
            ],
            work,
            env,
        )
    )
    scene_dir, arm_positions = scene.stdout.split()
    assert Path(scene_dir) == installed / "models" and int(arm_positions) == 7, scene.stdout

    # The installed command runs the loop with the shipped linear model.
    run = _check(
        _run(
            [
                venv / "bin" / "pile-drake",
                "run",
                "--model",
                "linear",
                "--pushes",
                "2",
                "--carrots",
                "30",
                "--no-progress",
                "--json",
                "out.json",
            ],
            work,
            env,
        )
    )
    result = json.loads((work / "out.json").read_text())
    assert result["model"] == "linear" and len(result["steps"]) == 2, run.stdout

    # A bad input is a clear error, not a traceback.
    bad = _run([venv / "bin" / "pile-drake", "run", "--target", "hexagon", "--pushes", "1", "--no-progress"], work, env)
    assert bad.returncode == 2, bad.stderr
    assert "hexagon" in bad.stderr and "Traceback" not in bad.stderr, bad.stderr

    # The current environment's install of pile_drake (editable or not) is untouched.
    assert _own_entries() == before, "the wheel install changed the current environment"
    print(f"wheel install check: {time.perf_counter() - t0:.1f} s")
