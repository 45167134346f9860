"""Generated, not only listed (issue 30, part 11): hypothesis writes scenario YAML documents
and flag sets for ``pile-drake run`` and ``sweep``, and every one must keep the command
line's contract. It exits 0 with a valid result, or 2 with one line and nothing written;
it never prints a traceback, never runs past a bound, and never changes an input file.

tests/cli_cases.py lists the bad inputs someone thought of; this module makes up the
others. The keys come from the scenario dataclasses and the flags from the parser, so a
field or a flag added later is generated without anyone listing it. Each example is
kept small: a valid value of a key or flag that sets how much work a run does (pushes,
carrots, resolution, time steps, grid sizes, ...) is drawn from cheap values only,
while its invalid values (wrong type, out of range) are drawn freely.

``PILE_DRAKE_PROPERTY_EXAMPLES`` sets the number of examples (default 30);
benchmarks/cli_properties.py runs many more with these strategies.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import io
import json
import math
import os
import re
import shutil
import signal
import tempfile
import time
import typing
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pile_drake.cli import build_parser, main
from pile_drake.foresight.registry import MODEL_NAMES
from pile_drake.scenario import ClosedLoopScenario
from pile_drake.util.config import Range, variant_options

EXAMPLES = int(os.environ.get("PILE_DRAKE_PROPERTY_EXAMPLES", "30"))
EXAMPLE_SECONDS = 60  # one example past this fails as a hang (a SIGALRM), not the suite
SHAPES = ("square", "circle", "pentagon", "L", "ring")
MODELS_DIR = Path(__file__).resolve().parents[1] / "models" / "foresight"

# -- the scenario's keys, from its dataclasses -----------------------------------------


@dataclasses.dataclass(frozen=True)
class Leaf:
    """A scalar or list field of a scenario dataclass: its dotted key, type, default and
    allowed range."""

    key: str
    kind: object
    default: object
    allowed: Range | None
    infinite_ok: bool


@dataclasses.dataclass(frozen=True)
class Group:
    """A nested dataclass field (``pile``) or a variant field (``plant``: ``options``,
    written with a tag but for the first)."""

    key: str
    options: tuple  # of (tag or None, {name: Leaf | Group})


def _fields(cls, prefix: str = "") -> dict:
    hints = typing.get_type_hints(cls)
    out = {}
    for f in dataclasses.fields(cls):
        key, kind = prefix + f.name, hints[f.name]
        options = variant_options(kind)
        if options:
            tagged = [(None if i == 0 else f"!{o.__name__}", _fields(o, key + ".")) for i, o in enumerate(options)]
            # the first option may be tagged too (``plant: !PymunkPile {}``)
            tagged.append((f"!{options[0].__name__}", tagged[0][1]))
            out[f.name] = Group(key, tuple(tagged))
        elif dataclasses.is_dataclass(kind):
            out[f.name] = Group(key, ((None, _fields(kind, key + ".")),))
        else:
            default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
            allowed = getattr(cls, "RANGES", {}).get(f.name)
            out[f.name] = Leaf(key, kind, default, allowed, f.name in getattr(cls, "INFINITE_OK", ()))
    return out


SCENARIO_FIELDS = _fields(ClosedLoopScenario)

#: The keys whose valid values set how much work a run does, and the cheap valid values
#: drawn for them (their invalid values are drawn freely). pushes, pile.count and
#: resolution are bounded by the flags every example passes (FORCED_FLAGS).
COST_KEYS = {
    "pushes": st.integers(0, 2),
    "resolution": st.sampled_from([32, 16, 8, 4, 32]),  # the shipped linear model is 32x32
    "oracle_max_simulated": st.integers(1, 6),
    "pile.count": st.integers(1, 40),
    "pile.time_step": st.sampled_from([0.05, 0.1, 0.025]),
    "pile.substeps": st.integers(1, 6),
    "pile.solver_iterations": st.integers(1, 20),
    "pile.max_settle_time": st.floats(0.0, 5.0),
    "pile.hull_points": st.integers(3, 12),
    "action_grid.positions": st.integers(1, 9),
    "action_grid.headings": st.integers(1, 8),
    "action_grid.lengths": st.lists(st.floats(0.02, 0.2), min_size=1, max_size=5),
    "action_grid.extent": st.floats(0.0, 0.24),
    "pusher.push_cycle.period": st.sampled_from([4.0, 5.0, 6.0, 8.0]),
    "pusher.arm.time_step": st.sampled_from([0.002, 0.004, 0.005]),
    "pusher.arm.dt_contact": st.sampled_from([0.05, 0.1]),
    "camera.width": st.integers(8, 96),
    "camera.height": st.integers(8, 96),
    "plant.substeps": st.integers(1, 6),
    "plant.foot_count": st.integers(3, 8),
    # Known, handled elsewhere (issue 30): a beam search's cost is not bounded yet, and a
    # beam with horizon 1 is not refused; only cheap beam searches are generated.
    "planner.horizon": st.integers(2, 2),
    "planner.beam": st.integers(1, 3),
}
#: The variants a run takes long in: kept in one generated document of ten (scenario_texts).
RARE_TAGS = {"!Iiwa", "!RenderedCamera", "!MultibodyPile"}

# -- values of every YAML kind ----------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Raw:
    """A scalar written as is (``.nan``, ``0x1f``, ``yes``, ``~``)."""

    text: str


@dataclasses.dataclass(frozen=True)
class Mapping:
    """A YAML mapping: its items in order (a key may come twice) and its tag."""

    items: tuple
    tag: str | None = None
    block: bool = False


def yaml_float(x: float) -> str:
    """``x`` as a YAML 1.1 float that PyYAML reads as one: a '.' in the mantissa and a
    signed exponent (``1.0e+12``). The spelling YAML 1.1 reads as a string (``1e12``) is
    generated as a raw scalar of its own (:data:`scalars`)."""
    if math.isnan(x):
        return ".nan"
    if math.isinf(x):
        return ".inf" if x > 0 else "-.inf"
    text = repr(float(x))
    if "e" in text:
        mantissa, exponent = text.split("e")
        if "." not in mantissa:
            mantissa += ".0"
        if exponent[0] not in "+-":
            exponent = "+" + exponent
        text = f"{mantissa}e{exponent}"
    return text


PLAIN_WORD = re.compile(r"[A-Za-z][A-Za-z0-9_./-]*")
YAML_WORDS = re.compile(r"(?i)(y|n|yes|no|true|false|on|off|null|nan|inf)")


def yaml_string(s: str, style: int) -> str:
    if style == 0 and PLAIN_WORD.fullmatch(s) and not YAML_WORDS.fullmatch(s):
        return s
    if style == 1 and "'" not in s and "\n" not in s:
        return f"'{s}'"
    return json.dumps(s)  # a JSON string is a YAML double-quoted one


def flow(value) -> str:
    """``value`` as YAML flow text."""
    if isinstance(value, Raw):
        return value.text
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return "null"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return yaml_float(value)
    if isinstance(value, tuple):  # (string, style)
        return yaml_string(*value)
    if isinstance(value, str):
        return yaml_string(value, 2)
    if isinstance(value, list):
        return "[" + ", ".join(flow(v) for v in value) + "]"
    if isinstance(value, Mapping):
        body = "{" + ", ".join(f"{flow(k)}: {flow(v)}" for k, v in value.items) + "}"
        return f"{value.tag} {body}" if value.tag else body
    raise TypeError(value)


def block(mapping: Mapping, indent: int = 0) -> str:
    """A mapping as YAML block text, its nested block mappings indented under their key."""
    pad = " " * indent
    lines = []
    for key, value in mapping.items:
        if isinstance(value, Mapping) and value.block and value.items:
            tag = f" {value.tag}" if value.tag else ""
            lines.append(f"{pad}{flow(key)}:{tag}\n{block(value, indent + 2)}")
        else:
            lines.append(f"{pad}{flow(key)}: {flow(value)}\n")
    return "".join(lines)


words = st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)), max_size=12)
scalars = st.one_of(
    st.integers(-(10**6), 10**6),
    st.sampled_from([10**12, 10**30, -(10**30), 2**63, 2**63 - 1, -(2**63)]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([1e12, -1e12, 1e-300, 5e-324, 0.5, -0.0]),
    st.tuples(words, st.integers(0, 2)),
    st.sampled_from(["", "three", "linear", "square", "!Iiwa", "-", "1e12x"]).map(lambda s: (s, 1)),
    st.booleans(),
    st.none(),
    st.sampled_from(
        [
            "~",
            "yes",
            "off",
            "0x1f",
            "0o17",
            "1_000",
            "12:30",
            ".NaN",
            "-.Inf",
            "2.5e+3",
            "!!str 3",
            "1e12",
            "5e-1",
            "1E3",
        ]
    ).map(Raw),
)
TAGS = st.sampled_from(
    ["!Iiwa", "!ScriptedBar", "!MultibodyPile", "!PymunkPile", "!RenderedCamera", "!BeamSearch", "!Bogus", "!!map"]
)


def any_values(depth: int = 2):
    """Values of every YAML kind: scalars, lists and mappings (tagged or not) of them."""
    return st.recursive(
        scalars,
        lambda inner: st.one_of(
            st.lists(inner, max_size=4),
            st.builds(
                Mapping,
                st.lists(st.tuples(st.one_of(words, st.integers(-3, 3)), inner), max_size=3).map(tuple),
                st.one_of(st.none(), TAGS),
            ),
        ),
        max_leaves=6,
    )


def bad_numbers(leaf: Leaf):
    """Numbers a numeric ``leaf`` refuses: outside its range, not finite, fractional for
    an integer."""
    options = [st.just(math.nan), st.just(-math.inf)]
    r = leaf.allowed
    if r is not None and r.lo is not None:
        options.append(st.sampled_from([r.lo - 1, r.lo - 1e-3, -(10**30)]))
        if r.lo_open:
            options.append(st.just(r.lo))
    if r is not None and r.hi is not None:
        options.append(st.sampled_from([r.hi + 1, r.hi * 10 + 1, 10**30]))
    if leaf.kind is int:
        options.append(st.sampled_from([2.5, 0.5]))
    if not leaf.infinite_ok:
        options.append(st.just(math.inf))
    return st.one_of(options).map(lambda v: int(v) if leaf.kind is int and float(v).is_integer() else v)


def good_values(leaf: Leaf):
    """Valid values of ``leaf``, near its default (within its range), cheap for a cost key."""
    if leaf.key in COST_KEYS:
        return COST_KEYS[leaf.key]
    d = leaf.default
    if leaf.kind is bool:
        return st.booleans()
    if leaf.kind is str:
        return STRING_KEYS.get(leaf.key.rsplit(".", 1)[-1], st.just(d))
    if typing.get_origin(leaf.kind) is list:
        return st.just(list(d))
    if leaf.key == "norm":
        return st.sampled_from([1, 2, 2.0, math.inf])
    scale = st.sampled_from([1.0, 1.0, 0.5, 0.9, 1.1, 2.0])
    if leaf.kind is int:
        return scale.map(lambda s: max(int(round(d * s)), 0)).filter(
            lambda v: leaf.allowed is None or v in leaf.allowed
        )
    return scale.map(lambda s: d * s).filter(lambda v: leaf.allowed is None or v in leaf.allowed)


#: Valid-looking values of the string keys (the file names are those of the example's folder)
STRING_KEYS = {
    "model": st.sampled_from([m for m in MODEL_NAMES if not m.startswith("dvf")] + ["Linear", "dvf"]),
    "target": st.sampled_from([*SHAPES, "hexagon", "mask.png", "wide.png", "missing.png", "a_folder", ""]),
    "oracle_proposal": st.sampled_from(["auto", "random", "linear", "none"]),
    "model_path": st.sampled_from(["", "linear.npz", "missing.npz", "a_file.txt", "a_folder"]),
    "reference": st.sampled_from(["", "linear.npz", "missing.npz"]),
    "contact_approximation": st.sampled_from(["sap", "lagged", "tamsi", "similar", ""]),
}


def leaf_values(leaf: Leaf):
    """A value for ``leaf``: mostly valid; else a number it refuses, or anything at all
    (but for a cost key, whose valid values must stay cheap: only what it refuses)."""
    numeric = leaf.kind in (int, float)
    bad = bad_numbers(leaf) if numeric else st.nothing()
    wild = any_values()
    if leaf.key in COST_KEYS:
        # the wrong types only: a number drawn at random could be valid and dear
        wild = wild.filter(lambda v: not isinstance(v, int | float) or isinstance(v, bool))
        if typing.get_origin(leaf.kind) is list:
            wild = wild.filter(lambda v: not isinstance(v, list))
    return mostly(good_values(leaf), st.one_of(bad, wild), odds=4)


MISSPELT = st.one_of(
    st.sampled_from(["pushs", "seeds", "frction", "Pile", "_private", "_tag", "horizon", "arm", "pu\nshes", "\x1b[2J"]),
    st.sampled_from([1, True, None, 1.5]),  # keys that are not strings
)


def one_in(odds: int):
    """True in one draw of ``odds``. (Not ``integers(0, odds) == 0``: hypothesis draws
    the ends of a range often, so the rare case would come in one draw of three.)"""
    return st.integers(0, 9999).map(lambda i: 5000 <= i < 5000 + 10000 // odds)


def mostly(good, bad, odds: int):
    """``good``, but ``bad`` in one draw of ``odds``."""
    return one_in(odds).flatmap(lambda rare: bad if rare else good)


@st.composite
def mappings(draw, fields: dict, tag: str | None = None, depth: int = 0) -> Mapping:
    """A mapping of some of ``fields``' keys (and now and then an unknown or misspelt one,
    or, at the top, one given twice) with generated values."""
    size = min(len(fields), 4 if depth == 0 else 2)
    names = (
        draw(st.lists(st.sampled_from(sorted(fields)), min_size=min(size, 1), max_size=size, unique=True))
        if fields
        else []
    )
    items = []
    for name in names:
        items.append((name, draw(values_of(fields[name], depth))))
    if draw(one_in(10 + 10 * depth)):
        items.insert(draw(st.integers(0, len(items))), (draw(MISSPELT), draw(scalars)))
    if depth == 0 and items and draw(one_in(15)):  # a key given twice
        key, _ = draw(st.sampled_from(items))
        items.append((key, draw(scalars)))
    return Mapping(tuple(items), tag, block=draw(st.booleans()))


def values_of(entry, depth: int = 0):
    if isinstance(entry, Leaf):
        return leaf_values(entry)
    return mostly(
        st.sampled_from(entry.options).flatmap(lambda option: mappings(option[1], option[0], depth + 1)),
        any_values(),  # a scalar or list where a mapping belongs, or a tagged mapping of the wrong kind
        odds=6,
    )


def uses_rare(mapping: Mapping) -> bool:
    return (
        any(isinstance(v, Mapping) and (v.tag in RARE_TAGS or uses_rare(v)) for _, v in mapping.items)
        or mapping.tag in RARE_TAGS
    )


@st.composite
def scenario_texts(draw) -> str:
    """A scenario YAML document: keys of :class:`ClosedLoopScenario` (nested ones too)
    with generated values; now and then with anchors and aliases, or broken."""
    doc = draw(mappings(SCENARIO_FIELDS))
    # the slow variants (the arm, the rendered camera, Drake's pile) in one document of ten
    if uses_rare(doc) and not draw(one_in(10)):
        doc = Mapping(tuple((k, v) for k, v in doc.items if not (isinstance(v, Mapping) and uses_rare(v))), doc.tag)
    text = block(doc) if doc.items else draw(st.sampled_from(["", "{}\n", "# nothing\n", "---\n"]))
    damage = draw(mostly(st.just(None), st.integers(0, 3), odds=3))
    if damage == 0 and text:  # an anchor and its alias
        text += (
            "_defaults: &d {seed: 1}\nextra: *d\n"
            if draw(st.booleans())
            else text.replace(": ", ": &a ", 1) + "x: *a\n"
        )
    elif damage == 1 and text:  # broken syntax
        at = draw(st.integers(0, len(text)))
        text = (
            text[:at]
            + draw(st.sampled_from(["[", "{", ": :", "\t", '"', "- ", "\n  - x\n", "&", "*", "%"]))
            + text[at:]
        )
    elif damage == 2:  # not a mapping at the root
        text = draw(
            st.sampled_from(["- 1\n- 2\n", "3\n", "seed\n", "!Iiwa {seed: 1}\n", "[pushes: 1]\n", "? [1, 2]\n: 3\n"])
        )
    elif damage == 3 and draw(st.booleans()):  # nested deeper than the parser's recursion
        depth = draw(st.sampled_from([20, 400, 2000]))
        text = f"pile: {'[' * depth}{']' * depth}\n"
    elif damage == 3 and text:  # a second document
        text += "---\nseed: 2\n"
    return text


# -- flags, from the parser's own options ------------------------------------------------


def subcommand(name: str):
    """The parser of ``pile-drake NAME``."""
    import argparse

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices[name]


@functools.cache
def options_of(name: str) -> dict:
    """The options of ``pile-drake NAME``: flag -> argparse action."""
    return {a.option_strings[-1]: a for a in subcommand(name)._actions if a.option_strings and a.dest != "help"}


#: What a flag's value may be, by flag: (cheap valid values, invalid ones). A path flag's
#: values name the files of the example's folder (see make_inputs).
INTS_REFUSED = st.sampled_from(["-1", "x", "", "2.5", "1e3", str(10**30), "0x10", " "])
OUTPUTS = ("--json", "--images", "--plot", "--record")
OUTPUT_PATHS = st.sampled_from(
    ["out/result.json", "result.json", "a_folder", "a_file.txt/x.json", "deep/er/r.json", "", "r.txt", "new\nline"]
    + ["scenario.yaml", "scenario_link.yaml", "scenario_symlink.yaml", "mask.png", "linear.npz"]  # inputs, if named
)
FLAG_VALUES = {
    "--pushes": (st.integers(0, 2), st.sampled_from(["-1", "100001", "x", "", str(10**30)])),
    "--carrots": (st.integers(1, 40), st.sampled_from(["0", "-3", "2001", "x", "4.5"])),
    "--resolution": (st.sampled_from([32, 16, 8, 4, 32]), st.sampled_from(["3", "0", "-8", "65537", "x", "16.0"])),
    "--seed": (st.integers(0, 2**63 - 1), st.sampled_from(["-1", str(2**63), "x", ""])),
    # Known, handled elsewhere (issue 30): a beam search's cost is not bounded yet, and a
    # beam with horizon 1 is not refused: --beam comes only with --horizon 2 (see run_flags)
    "--horizon": (st.integers(1, 2), st.sampled_from(["0", "11", "-1", "x"])),
    "--beam": (st.integers(1, 3), st.sampled_from(["0", "1001", "x"])),
    "--oracle-subset": (st.integers(1, 6), st.sampled_from(["0", "-1", "1000001", "x"])),
    "--target-fill": (
        st.sampled_from(["0", "0.3", "0.6", "1", "1.0"]),
        st.sampled_from(["-0.1", "1.5", "nan", "inf", "x", ""]),
    ),
    "--norm": (
        st.sampled_from(["1", "2", "inf", "Infinity", "2.0"]),
        st.sampled_from(["3", "0", "nan", "-inf", "x", ""]),
    ),
    "--target": (
        st.sampled_from([*SHAPES, "mask.png"]),
        st.sampled_from(["hexagon", "wide.png", "missing.png", "a_folder", "", "a\nb"]),
    ),
    "--model-path": (
        st.sampled_from(["linear.npz"]),
        st.sampled_from(["missing.npz", "a_file.txt", "a_folder", "scenario.yaml", "", "x\ny.npz"]),
    ),
    "--scenario": (st.nothing(), st.sampled_from(["missing.yaml", "a_folder", "a_file.txt", "mask.png", ""])),
    "--lcm-url": (st.nothing(), st.sampled_from(["memq://", "http://x", ""])),
    "--calibration": (st.nothing(), st.sampled_from(["missing.json", "a_file.txt", "a_folder", "scenario.yaml"])),
    "--workers": (st.just(1), st.sampled_from(["0", "513", "x"])),
    "--status-timeout": (st.just("0.1"), st.sampled_from(["0", "-1", "nan", "inf", "x"])),
    **{
        flag: (st.just("out/" + flag[2:] + (".html" if flag == "--record" else ".png")), OUTPUT_PATHS)
        for flag in OUTPUTS
    },
}
#: Flags whose example waits for a person (--interactive: the Meshcat controls;
#: --keep-open with Meshcat: until Ctrl-C) or shows Meshcat for nothing: not generated.
NOT_GENERATED = {"--interactive", "--meshcat", "--help"}
#: Flags that apply to a run on hardware only (a simulated run refuses them)
HARDWARE_FLAGS = {
    "--hardware",
    "--lcm-url",
    "--calibration",
    "--status-timeout",
    "--command-timeout",
    "--image-timeout",
}
#: Flags every example passes (a valid value of each is cheap), so that no run is long
FORCED_FLAGS = ("--pushes", "--carrots")


def flag_values(flag: str, action):
    """The values of ``flag``: its cheap valid ones (or its choices) and what it refuses."""
    if flag in FLAG_VALUES:
        good, bad = FLAG_VALUES[flag]
    elif action.choices:
        choices = [c for c in action.choices if not str(c).startswith("dvf")]  # torch: 2 s to load
        good, bad = st.sampled_from(choices), st.sampled_from(["x", "", str(action.choices[0]).upper()])
    elif action.type is int:
        good, bad = st.integers(0, 3), INTS_REFUSED
    else:
        good, bad = st.sampled_from(["1", "x"]), st.sampled_from(["", "-1"])
    return mostly(good, bad, odds=12).map(str)


@st.composite
def flag_sets(draw, command: str, scenario: bool = False) -> list[str]:
    """A flag set for ``pile-drake COMMAND``: some of its options with generated values,
    always the flags that bound the work (:data:`FORCED_FLAGS`)."""
    options = {f: a for f, a in options_of(command).items() if f not in NOT_GENERATED}
    chosen = draw(st.lists(st.sampled_from(sorted(options)), max_size=4, unique=True))
    if not draw(one_in(4)):  # the hardware's flags, which refuse a simulated run, in one set of four
        chosen = [f for f in chosen if f not in HARDWARE_FLAGS]
    chosen = [f for f in FORCED_FLAGS if f in options and f not in chosen] + chosen
    if scenario and "--scenario" not in chosen:
        chosen.append("--scenario")
    argv = []
    for flag in chosen:
        action = options[flag]
        if action.nargs == 0:  # a switch
            argv.append(flag)
            continue
        value = "scenario.yaml" if flag == "--scenario" and scenario else draw(flag_values(flag, action))
        argv.extend([f"{flag}={value}"] if value.startswith("-") or draw(st.booleans()) else [flag, value])
    return argv


def is_cheap(argv: list[str]) -> bool:
    """Whether a flag set stays cheap and needs no person: --keep-open never with Meshcat;
    --arm, --plant multibody, --camera rendered and the oracle rarely together; --hardware
    only where it must be refused. (A beam search is at most 2 deep and 3 wide in
    :data:`FLAG_VALUES`, a beam with horizon 1 is refused.)"""
    flags = parsed(argv)
    if "--keep-open" in flags and "--record" in flags:
        return False
    slow = ("--arm" in flags) + (flags.get("--plant") == "multibody") + (flags.get("--camera") == "rendered")
    return slow <= 1 and not ("--hardware" in flags and "--calibration" not in flags and "--lcm-url" not in flags)


def parsed(argv: list[str]) -> dict:
    """flag -> its value as written (None for a switch)."""
    flags, i = {}, 0
    while i < len(argv):
        item = argv[i]
        if "=" in item:
            key, _, value = item.partition("=")
            flags[key] = value
        elif i + 1 < len(argv) and not argv[i + 1].startswith("--"):
            flags[item] = argv[i + 1]
            i += 1
        else:
            flags[item] = None
        i += 1
    return flags


# -- one example: its folder, the run, the contract --------------------------------------


def make_inputs(folder: Path, scenario_text: str | None) -> None:
    """The files an example's flags name: a scenario, a square and a wide mask, a model,
    a text file, a folder (``missing*`` and the output paths do not exist)."""
    import cv2

    (folder / "a_folder").mkdir()
    (folder / "a_file.txt").write_text("not a scenario: [\n")
    mask = np.zeros((32, 32), np.uint8)
    mask[8:24, 8:24] = 255
    cv2.imwrite(str(folder / "mask.png"), mask)
    cv2.imwrite(str(folder / "wide.png"), np.full((20, 30), 255, np.uint8))
    for suffix in (".npz", ".json"):
        shutil.copy(MODELS_DIR / f"linear_nnls_32{suffix}", folder / f"linear{suffix}")
    if scenario_text is not None:
        (folder / "scenario.yaml").write_text(scenario_text)
        os.link(folder / "scenario.yaml", folder / "scenario_link.yaml")  # the same file by another name
        (folder / "scenario_symlink.yaml").symlink_to("scenario.yaml")


def snapshot(folder: Path) -> dict:
    """Every path under ``folder``: a file's SHA-256, a folder's None."""
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else None
        for p in sorted(folder.rglob("*"))
    }


class Hang(BaseException):
    """An example ran past :data:`EXAMPLE_SECONDS` (a BaseException: no handler of the
    command may take it for its own)."""


@contextlib.contextmanager
def time_limit(seconds: float):
    """Raise :class:`Hang` in the block once it has run ``seconds`` (SIGALRM)."""

    def stop(signum, frame):
        raise Hang(f"ran past {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, stop)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


@dataclasses.dataclass
class Outcome:
    """What one example did: its exit code (None where ``main`` raised: ``raised`` is the
    exception's last traceback frames), what it printed, and the folder before and after."""

    code: int | None
    out: str
    err: str
    seconds: float
    before: dict
    after: dict
    result: str | None  # the --json file's text after exit 0
    raised: str | None = None


def where_raised(err: BaseException) -> str:
    """The exception and the innermost frame of the package it passed through."""
    import traceback

    frames = [f for f in traceback.extract_tb(err.__traceback__) if "pile_drake" in f.filename]
    at = f" at {Path(frames[-1].filename).name}:{frames[-1].lineno}" if frames else ""
    return f"{type(err).__name__}{at}: {str(err)[:200]}"


def run_in_folder(argv: list[str], scenario_text: str | None, seconds: float = EXAMPLE_SECONDS) -> Outcome:
    """``pile-drake ARGV`` in process, in a fresh folder (its working directory) holding
    the example's inputs; stdout and stderr captured, an exception out of ``main`` kept."""
    with tempfile.TemporaryDirectory(prefix="pile_drake_property_") as tmp:
        folder = Path(tmp)
        make_inputs(folder, scenario_text)
        before = snapshot(folder)
        out, err = io.StringIO(), io.StringIO()
        cwd, code, raised = os.getcwd(), None, None
        start = time.perf_counter()
        try:
            os.chdir(folder)
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), time_limit(seconds):
                try:
                    code = main(argv)
                except SystemExit as stop:  # argparse's own errors
                    code = stop.code
        except (Exception, Hang) as error:  # the traceback a user would see
            raised = where_raised(error)
        finally:
            os.chdir(cwd)
        seconds_taken = time.perf_counter() - start
        result = folder / (parsed(argv[1:]).get("--json") or "no-json")
        text = result.read_text() if code == 0 and result.is_file() else None
        return Outcome(code, out.getvalue(), err.getvalue(), seconds_taken, before, snapshot(folder), text, raised)


class Broken(AssertionError):
    """The contract broken by one example: ``kind`` says how (the same kind twice is one
    finding), the message what was run and what came out."""

    def __init__(self, kind: str, what: str, detail: str = ""):
        super().__init__(f"{kind}: {what}\n{detail}".rstrip())
        self.kind = kind


ERROR_LINE = re.compile(r"pile-drake( [a-z-]+)?: error: \S")
RESULT_KEYS = {"model", "target", "seed", "carrots", "resolution", "initial", "final", "steps"}


def refuse_nan(constant: str):
    raise ValueError(f"{constant} in a result file")


def check_contract(argv: list[str], outcome: Outcome) -> None:
    """The command line's contract for one example; raises :class:`Broken`."""
    what = f"pile-drake {' '.join(argv)}"
    if outcome.raised:
        raise Broken(f"raised {outcome.raised.split(': ')[0]}", what, outcome.raised)
    if "Traceback" in outcome.err:
        raise Broken("a traceback on stderr", what, outcome.err)
    if outcome.code not in (0, 2):
        raise Broken(f"exit {outcome.code}", what, outcome.err)
    flags = parsed(argv[1:])
    outputs = {flags[f] for f in OUTPUTS if flags.get(f)}
    before, after = outcome.before, outcome.after
    for path, digest in before.items():
        if digest is not None and path not in outputs and after.get(path) != digest:
            raise Broken("an input changed", what, path)
    if outcome.code == 2:
        lines = [line for line in outcome.err.splitlines() if line.strip()]
        if not (len(lines) == 1 and ERROR_LINE.match(lines[0])):
            raise Broken("exit 2 without one error line", what, outcome.err)
        if after != before:
            raise Broken("exit 2 with files written", what, str(sorted(set(after) ^ set(before))))
        return
    new = {p for p in after if p not in before}
    made = {str(Path(o)) for o in outputs} | {str(parent) for o in outputs for parent in Path(o).parents}
    if not new <= made:
        raise Broken("exit 0 with files it was not asked for", what, str(sorted(new - made)))
    missing = [path for path in outputs if not after.get(str(Path(path)))]
    if missing:
        raise Broken("exit 0 without its outputs", what, str(missing))
    check_result(argv[0], flags, outcome.result, what)


def check_result(command: str, flags: dict, result: str, what: str) -> None:
    """The --json result of an exit 0: strict JSON, with the runs asked for."""
    try:
        data = json.loads(result, parse_constant=refuse_nan)
    except ValueError as err:
        raise Broken("exit 0 with a result that is not JSON", what, str(err)) from None
    runs = [data] if command == "run" else data.get("runs", [])
    keys = RESULT_KEYS if command == "run" else {"summary", "runs"}
    if not (keys <= set(data) and runs):
        raise Broken("exit 0 with a result that lacks keys", what, str(sorted(keys - set(data))))
    for run in runs:
        if len(run["steps"]) != int(flags["--pushes"]) or run["carrots"] != int(flags["--carrots"]):
            raise Broken("exit 0 with other runs than asked for", what, f"{len(run['steps'])} steps, {run['carrots']}")
    if command == "run" and "--model" in flags and data["model"] != flags["--model"]:
        raise Broken("exit 0 with another model", what, data["model"])


def known_finding(argv: list[str], outcome: Outcome, broken: Broken) -> str | None:
    """What is known of a broken contract that these properties found and that is not
    fixed yet, else None. None is open now: the three found while they were built (an
    --images name matplotlib cannot write refused after the run, --record starting Meshcat
    before the model's file was checked, a sweep whose pile started inside the target
    dividing by zero) are fixed; a new one is listed here, with its cause, while it is."""
    return None


def check(argv: list[str], outcome: Outcome) -> None:
    """:func:`check_contract`, but for the :func:`known_finding` cases."""
    try:
        check_contract(argv, outcome)
    except Broken as broken:
        if known_finding(argv, outcome, broken) is None:
            raise


# -- the properties ----------------------------------------------------------------------


@st.composite
def run_examples(draw) -> tuple[list[str], str | None]:
    """(argv, scenario text or None) of ``pile-drake run``: a generated scenario in one
    example of two, generated flags always; --json always, to check the result."""
    text = draw(st.one_of(st.none(), scenario_texts(), scenario_texts()))
    argv = draw(flag_sets("run", scenario=text is not None).filter(is_cheap))
    if "--json" not in parsed(argv):
        argv += ["--json", "out/result.json"]
    return ["run", *argv, "--no-progress"], text


SWEEP_FLAGS = {
    "--models": st.one_of(
        st.lists(st.sampled_from(["linear", "identity", "oracle", "object-centric", "x"]), min_size=1, max_size=2).map(
            ",".join
        ),
        st.sampled_from(["", ",", " , "]),  # names no model: refused
    ),
    "--targets": st.lists(st.sampled_from([*SHAPES, "mask.png", "hexagon", ""]), min_size=1, max_size=2).map(",".join),
    "--seeds": st.sampled_from(["0", "1", "0-1", "3,5", "x", "", "2-1", "-1", "0-99999999"]),
}


@st.composite
def sweep_examples(draw) -> tuple[list[str], None]:
    """argv of ``pile-drake sweep``: at most two models, targets and seeds, or a hundred
    million seeds, which the cost bound refuses (so never with --accept-cost)."""
    argv = draw(flag_sets("sweep").filter(is_cheap))
    flags = parsed(argv)
    for flag, values in SWEEP_FLAGS.items():
        if flag in flags or draw(st.booleans()):
            argv = [a for a in argv if not a.startswith(flag)]
            argv += [f"{flag}={draw(values)}"]
    if "--seeds" not in parsed(argv):
        argv.append("--seeds=0")  # the default, 0-9, is ten runs
    if parsed(argv)["--seeds"] == "0-99999999":
        argv = [a for a in argv if a != "--accept-cost"]
    if "--json" not in parsed(argv):
        argv += ["--json", "out/result.json"]
    return ["sweep", *argv, "--no-progress"], None


PROPERTY_SETTINGS = settings(
    max_examples=EXAMPLES,
    deadline=None,
    database=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much, HealthCheck.data_too_large],
)


@PROPERTY_SETTINGS
@given(run_examples())
def test_a_generated_run_exits_0_with_a_result_or_2_with_one_line(example):
    argv, text = example
    check(argv, run_in_folder(argv, text))


@settings(PROPERTY_SETTINGS, max_examples=max(EXAMPLES // 4, 5))
@given(sweep_examples())
def test_a_generated_sweep_exits_0_with_a_result_or_2_with_one_line(example):
    argv, _ = example
    check(argv, run_in_folder(argv, None))


def test_the_strategies_reach_every_key_and_flag():
    """The generated keys and flags are the dataclasses' and the parser's: a renamed field
    or flag cannot drop out of the properties unseen."""
    keys = set()

    def walk(fields):
        for entry in fields.values():
            if isinstance(entry, Leaf):
                keys.add(entry.key)
            else:
                for _, sub in entry.options:
                    walk(sub)

    walk(SCENARIO_FIELDS)
    assert {"pile.friction", "pusher.push_cycle.period", "plant.substeps", "planner.beam", "seed"} <= keys
    assert set(COST_KEYS) <= keys, sorted(set(COST_KEYS) - keys)
    flags = set(options_of("run"))
    assert set(FLAG_VALUES) - {"--workers"} <= flags, sorted(set(FLAG_VALUES) - flags)
    assert NOT_GENERATED - {"--help"} <= flags and set(FORCED_FLAGS) <= flags


def test_the_yaml_writer_writes_what_it_means():
    """The rendered documents read back as the values they were made of (YAML 1.1 floats,
    tags, block and flow mappings), so a property's document is the one it describes."""
    import yaml

    doc = Mapping(
        (
            ("seed", 2**63),
            ("target_scale", 1e12),
            ("norm", math.inf),
            ("model", ("yes", 0)),
            ("pile", Mapping((("friction", -0.5), ("count", None)), block=True)),
            ("plant", Mapping((("substeps", 2),), "!MultibodyPile")),
        )
    )
    text = block(doc)

    class Loader(yaml.SafeLoader):
        pass

    Loader.add_multi_constructor("", lambda loader, tag, node: {"_tag": tag, **loader.construct_mapping(node)})
    assert yaml.load(text, Loader=Loader) == {
        "seed": 2**63,
        "target_scale": 1e12,
        "norm": math.inf,
        "model": "yes",
        "pile": {"friction": -0.5, "count": None},
        "plant": {"_tag": "!MultibodyPile", "substeps": 2},
    }
