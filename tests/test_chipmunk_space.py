"""The import-time check of the private pymunk API that chipmunk_space drives."""

import ast
import importlib.metadata
import inspect
import sys
import types

import pytest

from pile_drake.pile import chipmunk_space


def _version_in(version: str, spec: str) -> bool:
    try:
        from packaging.specifiers import SpecifierSet
    except ImportError:  # by hand: comma-separated clauses of >=, <=, >, <, ==, != and a release

        def key(v):
            return tuple(int(p) for p in v.split("+")[0].split("."))

        def padded(a, b):
            n = max(len(a), len(b))
            return a + (0,) * (n - len(a)), b + (0,) * (n - len(b))

        ops = {
            ">=": lambda a, b: a >= b,
            "<=": lambda a, b: a <= b,
            "==": lambda a, b: a == b,
            "!=": lambda a, b: a != b,
            ">": lambda a, b: a > b,
            "<": lambda a, b: a < b,
        }
        for clause in spec.split(","):
            clause = clause.strip()
            op = next(o for o in ops if clause.startswith(o))  # two-character operators first
            if not ops[op](*padded(key(version), key(clause[len(op) :].strip()))):
                return False
        return True
    return SpecifierSet(spec).contains(version, prereleases=True)


@pytest.mark.parametrize("packaging", [True, False], ids=["packaging", "by-hand"])
def test_version_check_helper_can_say_no(packaging, monkeypatch):
    if not packaging:
        monkeypatch.setitem(sys.modules, "packaging.specifiers", None)  # makes its import fail
    assert _version_in("7.4.0", ">=7.0,<7.5")
    assert not _version_in("7.5.0", ">=7.0,<7.5")
    assert not _version_in("6.11.1", ">=7.0,<7.5")


def test_installed_pymunk_passes_and_is_in_the_tested_range():
    assert chipmunk_space.check_private_api(chipmunk_space.lib, chipmunk_space.ffi) == []
    chipmunk_space.require_private_api(chipmunk_space.lib, chipmunk_space.ffi)  # no raise
    version = importlib.metadata.version("pymunk")
    assert chipmunk_space.installed_pymunk_version() == version
    assert _version_in(version, chipmunk_space.TESTED_PYMUNK), (version, chipmunk_space.TESTED_PYMUNK)


def test_checked_names_are_exactly_those_the_code_uses():
    tree = ast.parse(inspect.getsource(chipmunk_space))
    called = {
        n.attr
        for n in ast.walk(tree)
        if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name) and n.value.id == "lib"
    }
    made = {
        n.args[0].value
        for n in ast.walk(tree)
        if isinstance(n, ast.Call)
        and isinstance(n.func, ast.Attribute)
        and n.func.attr == "new"
        and isinstance(n.func.value, ast.Name)
        and n.func.value.id == "ffi"
        and n.args
        and isinstance(n.args[0], ast.Constant)
    }
    assert len(chipmunk_space.PRIVATE_FUNCTIONS) == len(set(chipmunk_space.PRIVATE_FUNCTIONS))
    assert called == set(chipmunk_space.PRIVATE_FUNCTIONS)
    assert made == set(chipmunk_space.PRIVATE_TYPES)


class _FakeFFI:
    def __init__(self, lacking):
        self.lacking = lacking

    def typeof(self, ctype):
        if ctype in self.lacking:
            raise ValueError(f"undefined type name {ctype}")  # cffi's ffi.error stands here
        return ctype


def _fake_lib(lacking):
    return types.SimpleNamespace(**{n: object() for n in chipmunk_space.PRIVATE_FUNCTIONS if n not in lacking})


def test_check_reports_a_missing_function_and_a_missing_type():
    assert chipmunk_space.check_private_api(_fake_lib(()), _FakeFFI(())) == []
    missing = chipmunk_space.check_private_api(_fake_lib({"cpSpaceStep"}), _FakeFFI({"cpVect[]"}))
    assert missing == ["lib.cpSpaceStep", "ffi type 'cpVect[]'"]
    with pytest.raises(ImportError, match=r"lib\.cpSpaceStep, ffi type 'cpVect\[\]'"):
        chipmunk_space.require_private_api(_fake_lib({"cpSpaceStep"}), _FakeFFI({"cpVect[]"}))


def test_error_names_the_missing_symbol_the_installed_version_and_the_tested_range(monkeypatch):
    monkeypatch.setattr(chipmunk_space, "PRIVATE_FUNCTIONS", chipmunk_space.PRIVATE_FUNCTIONS + ("cpNoSuchFunction",))
    with pytest.raises(ImportError) as raised:
        chipmunk_space.require_private_api(chipmunk_space.lib, chipmunk_space.ffi)
    message = str(raised.value)
    assert "lib.cpNoSuchFunction" in message
    assert "lib.cpSpaceStep" not in message  # only what is missing
    assert f"pymunk {importlib.metadata.version('pymunk')}" in message
    assert chipmunk_space.TESTED_PYMUNK in message
    assert f'pip install "pymunk{chipmunk_space.TESTED_PYMUNK}"' in message


def test_error_when_the_private_module_itself_is_gone(monkeypatch):
    monkeypatch.setitem(sys.modules, "pymunk._chipmunk", None)  # makes its import fail
    with pytest.raises(ImportError) as raised:
        chipmunk_space.load_private_api()
    message = str(raised.value)
    assert "pymunk._chipmunk" in message
    assert importlib.metadata.version("pymunk") in message
    assert f'pip install "pymunk{chipmunk_space.TESTED_PYMUNK}"' in message


def test_the_package_pins_pymunk_to_the_tested_releases():
    import re
    import tomllib
    from pathlib import Path

    deps = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())["project"][
        "dependencies"
    ]
    (pin,) = [d for d in deps if re.match(r"pymunk\b", d)]
    assert pin.replace(" ", "") == "pymunk" + chipmunk_space.TESTED_PYMUNK.replace(" ", "")
