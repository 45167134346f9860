"""The package's layers (docs/architecture.md): a module imports only from its own layer or
below, ``core`` imports no Drake, and ``arm`` and ``visualization`` stay out of each other.

Every import is read from the source (AST), the lazy ones inside functions included, so
an upward import fails here even if no test happens to run the code path that holds it.
"""

from __future__ import annotations

import ast
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "pile_drake"

# Lowest first. A module's layer is that of the longest prefix of its dotted name here.
LAYERS = {
    "pile_drake": 0,  # the package's __init__: the version only
    "pile_drake.core": 0,
    "pile_drake.models": 0,  # package data (the top-level models/ folder)
    "pile_drake.foresight": 1,
    "pile_drake.systems": 2,
    "pile_drake.multibody": 2,  # Drake physics for the pile; beside systems, neither imports the other
    "pile_drake.arm": 3,
    "pile_drake.visualization": 3,
    "pile_drake.scenario": 4,
    "pile_drake.diagrams": 4,
    "pile_drake.hardware": 4,
    "pile_drake.loops": 5,
    "pile_drake.cli": 6,
    "pile_drake.report": 6,
}
# Beside each other in one layer, and self-contained: neither imports the other.
SEPARATE = {("pile_drake.arm", "pile_drake.visualization"), ("pile_drake.visualization", "pile_drake.arm")}
DRAKE_FREE = ("pile_drake.core", "pile_drake.foresight")


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def area(name: str) -> str:
    """The key of :data:`LAYERS` that ``name`` belongs to."""
    best = max((k for k in LAYERS if name == k or name.startswith(k + ".")), key=len, default=None)
    if best is None:
        raise AssertionError(f"module {name} is in no layer: add it to LAYERS and docs/architecture.md")
    return best


def imports(path: Path) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in ``path``, lazy ones included; for
    ``from X import a, b`` both ``X`` and ``X.a``, ``X.b`` (which may be modules)."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            out.append((node.lineno, target))
            out += [(node.lineno, f"{target}.{alias.name}") for alias in node.names]
    return out


def internal_imports(path: Path) -> list[tuple[int, str]]:
    """The imports of ``path`` that are modules or packages of pile_drake."""
    known = {module_name(p) for p in PACKAGE.rglob("*.py")} | {"pile_drake.models"}
    return [(line, t) for line, t in imports(path) if t in known]


SOURCES = sorted(PACKAGE.rglob("*.py"))


def upward_imports() -> list[str]:
    found = []
    for path in SOURCES:
        here = area(module_name(path))
        for line, target in internal_imports(path):
            there = area(target)
            if LAYERS[there] > LAYERS[here] or (here, there) in SEPARATE:
                found.append(f"{path.relative_to(ROOT)}:{line} ({here}) imports {target} ({there})")
    return found


def test_imports_run_one_way():
    found = upward_imports()
    assert not found, "imports from a higher layer (or between arm and visualization):\n" + "\n".join(found)


@pytest.mark.parametrize("package", DRAKE_FREE)
def test_the_cores_import_no_drake(package):
    found = [f"{p.relative_to(ROOT)}:{line} imports {t}" for p in SOURCES if area(module_name(p)) == package
             for line, t in imports(p) if t.split(".")[0] in ("pydrake", "drake")]
    assert not found, f"{package} must stay Drake-free:\n" + "\n".join(found)


def test_the_check_sees_a_lazy_upward_import(tmp_path, monkeypatch):
    """The checker itself: a function-local import of a higher layer is caught."""
    fake = PACKAGE / "core" / "_layer_probe.py"
    monkeypatch.setattr(f"{__name__}.SOURCES", [fake])
    fake.write_text("def f():\n    from ..loops.core_loop import run_core_loop\n    from ..core import board\n")
    try:
        assert upward_imports() == [
            "pile_drake/core/_layer_probe.py:2 (pile_drake.core) imports pile_drake.loops.core_loop (pile_drake.loops)"]
    finally:
        fake.unlink()


def test_every_package_is_installed():
    """pyproject.toml lists the packages a wheel installs: every folder of the package with
    an __init__.py must be there, or a wheel install misses it."""
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    on_disk = {module_name(p.parent / "__init__.py") for p in PACKAGE.rglob("__init__.py")} | {"pile_drake.models"}
    assert listed == on_disk
    assert (ROOT / "models" / "__init__.py").is_file()
