"""Scenario YAML: loading (every fault one line naming the file and the key, an old flat
key named with how it is written now) and dumping."""

from pathlib import Path

from ..pile.params import PLANTS
from ..util.config import check_mapping, filling, seal
from .closed_loop import ClosedLoopScenario
from .variants import CAMERAS

#: the flat keys of the scenario before it was typed, and how each is written now
OLD_KEYS = {
    "arm": "'arm' is now 'pusher: !Iiwa {}'",
    "arm_cycle": "'arm_cycle' is now 'pusher: !Iiwa {arm: {...}}'",
    "push_cycle": "'push_cycle' is now 'pusher: {push_cycle: {...}}' (with the arm 'pusher: !Iiwa {push_cycle: "
    "{...}}')",
    "rendered_camera": "'rendered_camera' is now 'camera: !RenderedCamera {...}'",
    "multibody": "'multibody' is now 'plant: !MultibodyPile {...}'",
    "horizon": "'horizon' is now 'planner: !BeamSearch {horizon: 2, beam: 4}'",
    "beam": "'beam' is now 'planner: !BeamSearch {horizon: 2, beam: 4}'",
    "adapt": "'adapt' is now 'adaptation: !RlsAdaptation {}'",
    "adapt_forgetting": "'adapt_forgetting' is now 'adaptation: !RlsAdaptation {forgetting: ...}'",
    "adapt_prior": "'adapt_prior' is now 'adaptation: !RlsAdaptation {prior: ...}'",
    "adapt_reference": "'adapt_reference' is now 'adaptation: !RlsAdaptation {reference: ...}'",
}
_OLD_NAMES = {"camera": ("raster", "rendered", "Camera", CAMERAS), "plant": ("pymunk", "multibody", "Pile", PLANTS)}


def check_old_keys(document) -> None:
    """Raise ValueError, one line saying how it is written now, for a key of the flat
    scenario (``arm: true``, ``camera: rendered``, ``horizon: 2``, ...)."""
    if not isinstance(document, dict):
        return
    for key in document:
        if key in OLD_KEYS:
            raise ValueError(OLD_KEYS[key])
    for key, (first, second, suffix, names) in _OLD_NAMES.items():
        value = document.get(key)
        if isinstance(value, str):
            tag = f"!{value.capitalize()}{suffix}"
            if value in names:
                raise ValueError(f"'{key}: {value}' is now '{key}: {tag} {{}}'")
            raise ValueError(
                f"scenario.{key} must be one of {', '.join(names)}, got {value!r} (written "
                f"'{key}: !{first.capitalize()}{suffix} {{}}' or '{key}: !{second.capitalize()}{suffix} "
                f"{{}}')"
            )


def check_yaml_structure(data: str, where: str) -> None:
    """ValueError, before anything is built or formatted, for a document whose meaning is
    not one: a key given twice in one mapping (YAML would keep the last), or anchors and
    aliases (``&a`` / ``*a``: a scenario needs none, and nested ones expand a few hundred
    bytes into gigabytes). Composes PyYAML's node graph only; syntax errors are left to
    the loader, which names them."""
    import yaml

    try:
        root = yaml.compose(data, Loader=yaml.SafeLoader)
    except yaml.YAMLError:
        return
    except RecursionError:  # PyYAML composes nested collections recursively
        raise ValueError(
            f"{where}: nested too deeply to read (a scenario's values are mappings and lists a few levels deep)"
        ) from None
    stack, seen = [root], set()
    while stack:
        node = stack.pop()
        if node is None:
            continue
        if id(node) in seen or getattr(node, "anchor", None):  # an alias is a node met twice
            raise ValueError(
                f"{where}: anchors and aliases (&name, *name) are not allowed in a scenario "
                f"(line {node.start_mark.line + 1})"
            )
        seen.add(id(node))
        if isinstance(node, yaml.MappingNode):
            lines = {}
            for key, value in node.value:
                if isinstance(key, yaml.ScalarNode):
                    if key.value in lines:
                        raise ValueError(
                            f"{where}: key {key.value!r} is given twice, at lines {lines[key.value]} and "
                            f"{key.start_mark.line + 1}; keep one"
                        )
                    lines[key.value] = key.start_mark.line + 1
                stack.extend((key, value))
        elif isinstance(node, yaml.SequenceNode):
            stack.extend(node.value)


def load_scenario(path=None, data: str | None = None) -> ClosedLoopScenario:
    """Load a scenario from a YAML file (or string); unspecified fields keep defaults.

    Anything wrong with the document (not YAML, empty, not a mapping, an unknown key at
    any depth, a value of the wrong type or out of range) raises ValueError with one line
    naming the file and the key (``scenario.yaml: 'pile.friction' must be in [0, 10], got
    -1.0``), before any work."""
    from pydrake.common.yaml import yaml_load, yaml_load_typed

    where = str(path) if path is not None else "scenario"
    if path is not None:
        p = Path(path)
        if not p.is_file():
            raise FileNotFoundError(
                f"scenario file {where!r} does not exist"
                if not p.exists()
                else f"scenario file {where!r} is not a file"
            )
        try:
            data = p.read_text()
        except (OSError, UnicodeDecodeError) as err:
            raise ValueError(f"{where}: cannot be read as text ({err})") from None
    if not data.strip():
        raise ValueError(f"{where}: the file is empty; a scenario holds ClosedLoopScenario fields, e.g. 'seed: 3'")
    check_yaml_structure(data, where)
    try:
        # private: a top-level '_key' is refused as unknown below, not dropped unseen (and a
        # key that is not a string, '1: 2', is not taken for one by the dropping)
        document = yaml_load(data=data, private=True)
    except Exception as err:  # PyYAML's parser and scanner errors, under Drake's loader
        mark = getattr(err, "problem_mark", None)
        problem = getattr(err, "problem", None) or " ".join(str(err).split())
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise ValueError(f"{where}: not valid YAML: {problem}{at}") from None
    if document is None:
        raise ValueError(f"{where}: the file is empty; a scenario holds ClosedLoopScenario fields, e.g. 'seed: 3'")
    if isinstance(document, dict) and "_tag" in document:
        raise ValueError(
            f"{where}: a scenario is an untagged mapping of ClosedLoopScenario fields, not {document['_tag']} {{...}}"
        )
    try:
        check_old_keys(document)
        check_mapping(ClosedLoopScenario, document)
        with filling():  # the loader sets the fields after it builds each object
            scenario = yaml_load_typed(schema=ClosedLoopScenario, data=data, retain_map_defaults=True)
        scenario.validate()
        seal(scenario)
    except (ValueError, RuntimeError, TypeError) as err:
        raise ValueError(f"{where}: {err}") from None
    return scenario


def dump_scenario(scenario: ClosedLoopScenario) -> str:
    from pydrake.common.yaml import yaml_dump_typed

    return yaml_dump_typed(scenario)
