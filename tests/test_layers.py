"""The package's layers (docs/architecture.md): a module imports only from its own layer or
below, the Drake-free rooms import no Drake, and nothing imports in a circle, neither two
modules nor two rooms of one layer.

Every import is read from the source (AST), the lazy ones inside functions included, so
an upward import or a circle fails here even if no test happens to run the code path that
holds it. The checks run on (module name, source text) pairs, so the checker's own test
needs no file written into the package.
"""

from __future__ import annotations

import ast
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "pile_drake"

# Lowest first. A module's room is the longest prefix of its dotted name here; its layer is
# the room's number. The table is docs/architecture.md's, which must list the same rooms.
LAYERS = {
    "pile_drake": 0,  # the package's __init__: the version only
    "pile_drake.models": 0,  # package data (the top-level models/ folder)
    "pile_drake.util": 0,
    "pile_drake.pile": 0,
    "pile_drake.task": 0,
    "pile_drake.vision": 0,
    "pile_drake.data": 0,
    "pile_drake.foresight": 1,
    "pile_drake.control": 2,
    "pile_drake.systems": 3,
    "pile_drake.multibody": 3,
    "pile_drake.arm": 4,
    "pile_drake.visualization": 4,
    "pile_drake.scenario": 5,
    "pile_drake.scenario_parts": 5,
    "pile_drake.diagram_steps": 5,
    "pile_drake.diagrams": 5,
    "pile_drake.hardware": 5,
    "pile_drake.loops": 6,
    "pile_drake.cli": 7,
    "pile_drake.report": 7,
}
DRAKE_FREE = (
    "pile_drake.util",
    "pile_drake.pile",
    "pile_drake.task",
    "pile_drake.vision",
    "pile_drake.data",
    "pile_drake.foresight",
    "pile_drake.control",
)


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def room(name: str) -> str:
    """The key of :data:`LAYERS` that ``name`` belongs to."""
    best = max((k for k in LAYERS if name == k or name.startswith(k + ".")), key=len, default=None)
    if best is None:
        raise AssertionError(f"module {name} is in no room: add it to LAYERS and docs/architecture.md")
    return best


def imports(name: str, text: str, is_package: bool = False) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in module ``name``'s source, lazy ones
    included; for ``from X import a, b`` both ``X`` and ``X.a``, ``X.b`` (which may be modules)."""
    package = name if is_package else name.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(text, name)):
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


SOURCES = {module_name(p): (p.read_text(), p.name == "__init__.py") for p in sorted(PACKAGE.rglob("*.py"))}
KNOWN = set(SOURCES) | {"pile_drake.models"}


def import_graph(sources) -> dict[str, list[tuple[int, str]]]:
    """Each module's imports of pile_drake's own modules and packages (a package stands for
    its ``__init__``; importing a name from a package is an import of the package)."""
    return {
        name: [(line, t) for line, t in imports(name, text, is_package) if t in KNOWN | set(sources)]
        for name, (text, is_package) in sources.items()
    }


def upward_imports(sources) -> list[str]:
    found = []
    for name, targets in import_graph(sources).items():
        here = room(name)
        for line, target in targets:
            there = room(target)
            if LAYERS[there] > LAYERS[here]:
                found.append(f"{name}:{line} ({here}) imports {target} ({there})")
    return found


def circles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one node (Tarjan), each sorted."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def module_circles(sources) -> list[list[str]]:
    # A module importing its own package's __init__ (or the reverse) is how packages export
    # names, not a circle of ideas; those edges are left out.
    def related(a, b):
        return a.startswith(b + ".") or b.startswith(a + ".")

    edges = {
        name: {t for _, t in targets if t != name and not related(name, t)}
        for name, targets in import_graph(sources).items()
    }
    return circles(edges)


def room_circles(sources) -> list[list[str]]:
    edges = {}
    for name, targets in import_graph(sources).items():
        edges.setdefault(room(name), set()).update(room(t) for _, t in targets if room(t) != room(name))
    return circles(edges)


def test_imports_run_one_way():
    found = upward_imports(SOURCES)
    assert not found, "imports from a higher layer:\n" + "\n".join(found)


def test_no_two_modules_import_each_other_in_a_circle():
    found = module_circles(SOURCES)
    assert not found, "modules that import each other in a circle (lazy imports included):\n" + "\n".join(
        " <-> ".join(c) for c in found
    )


def test_no_two_rooms_of_a_layer_import_each_other_in_a_circle():
    found = room_circles(SOURCES)
    assert not found, "rooms that import each other in a circle:\n" + "\n".join(" <-> ".join(c) for c in found)


def unresolved_imports(sources) -> list[str]:
    """``from pile_drake.X import ...`` (relative forms too) whose module X does not exist:
    a lazy import that would fail only when its code path runs."""
    found = []
    for name, (text, is_package) in sources.items():
        package = name if is_package else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(text, name)):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - node.level + 1]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module
                if target.split(".")[0] == "pile_drake" and target not in KNOWN | set(sources):
                    found.append(f"{name}:{node.lineno} imports from {target}, which does not exist")
    return found


def test_every_internal_import_names_a_module_that_exists():
    found = unresolved_imports(SOURCES)
    assert not found, "\n".join(found)


@pytest.mark.parametrize("package", DRAKE_FREE)
def test_the_cores_import_no_drake(package):
    found = [
        f"{name}:{line} imports {t}"
        for name, (text, is_package) in SOURCES.items()
        if room(name) == package
        for line, t in imports(name, text, is_package)
        if t.split(".")[0] in ("pydrake", "drake")
    ]
    assert not found, f"{package} must stay Drake-free:\n" + "\n".join(found)


def test_the_check_sees_a_lazy_upward_import_and_a_circle():
    """The checker itself, on modules that exist only in memory: a function-local import of
    a higher layer is caught, and so are two modules (and two rooms) that import each other."""
    probe = {
        "pile_drake.pile.probe": (
            "def f():\n    from ..loops.core_loop import run_core_loop\n    from ..task import probe_b\n",
            False,
        ),
        "pile_drake.task.probe_b": ("from ..pile import probe\n", False),
    }
    assert upward_imports(probe) == [
        "pile_drake.pile.probe:2 (pile_drake.pile) imports pile_drake.loops.core_loop (pile_drake.loops)"
    ]
    assert module_circles(probe) == [["pile_drake.pile.probe", "pile_drake.task.probe_b"]]
    assert room_circles(probe) == [["pile_drake.pile", "pile_drake.task"]]
    lost = {"pile_drake.scenario.probe": ("def f():\n    from .multibody.physics import MultibodyPilePhysics\n", False)}
    assert unresolved_imports(lost) == [
        "pile_drake.scenario.probe:2 imports from pile_drake.scenario.multibody.physics, which does not exist"
    ]


def test_every_room_is_in_the_architecture_notes():
    text = (ROOT / "docs" / "architecture.md").read_text()
    missing = [
        r
        for r in LAYERS
        if r not in ("pile_drake", "pile_drake.models") and f"`{r.removeprefix('pile_drake.')}" not in text
    ]
    assert not missing, f"docs/architecture.md does not list: {missing}"


def test_every_package_is_installed():
    """pyproject.toml lists the packages a wheel installs: every folder of the package with
    an __init__.py must be there, or a wheel install misses it."""
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    on_disk = {module_name(p.parent / "__init__.py") for p in PACKAGE.rglob("__init__.py")} | {"pile_drake.models"}
    assert listed == on_disk
    assert (ROOT / "models" / "__init__.py").is_file()
