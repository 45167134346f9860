"""What every command checks before it starts, how it writes its result, and how it stops
when interrupted.

The rule: bad input stops before any work with one line that names the flag and what was
wrong (exit 2); Ctrl-C or SIGTERM stops cleanly with one line saying what was kept
(exit 130)."""

from __future__ import annotations

import re
from pathlib import Path

from ..foresight.base import describe_sidecar
from ..foresight.registry import SHIPPED
from ..util.files import atomic_write_json, check_output

LEARNED = tuple(SHIPPED)  # the models that load a file: what --model-path can point at


class Interrupted(Exception):
    """Raised by a command after Ctrl-C / SIGTERM once it has written what was finished;
    the message says what was kept. ``pile-drake`` exits 130."""


def flag(name: str) -> str:
    return "--" + name.replace("_", "-")


# Configuration fields whose flag has another name; any other field is named by the flag
# of the same name where the command has one (ClosedLoopScenario.seed -> --seed).
FIELD_FLAGS = {
    "PileParams.count": "carrots",
    "CollectConfig.carrots_min": "carrots",
    "CollectConfig.carrots_max": "carrots",
    "ClosedLoopScenario.oracle_max_simulated": "oracle_subset",
    "Board.side": "board_side",
}
_QUALIFIED = re.compile(r"\b([A-Z][A-Za-z0-9]*)\.([a-z_][a-z0-9_]*)\b")


def name_flags(message: str, args) -> str:
    """``message`` with the configuration fields it names (``PileParams.count``) replaced
    by the flags of ``args``'s command that set them (``--carrots``): the user wrote the
    flag, not the field. A field no flag of the command set (one the scenario file gave)
    stays as it is."""

    def flag_of(match: re.Match) -> str:
        dest = FIELD_FLAGS.get(match.group(0), match.group(2))
        given = dest != "func" and getattr(args, dest, None) is not None  # not a value from the YAML
        return flag(dest) if given else match.group(0)

    return _QUALIFIED.sub(flag_of, message)


def reject(args, names, reason: str) -> None:
    """A ValueError for the first of the flags ``names`` that was given: it does not
    apply (``reason`` says why)."""
    for name in names:
        value = getattr(args, name, None)
        if value not in (None, False):
            raise ValueError(f"{flag(name)} does not apply {reason}")


# The formats of output flags whose writer picks the format from the name (a name without
# a suffix gets the first). A name it cannot write stops before any work, not after the run it would hold.
_FIGURE = (".png", ".pdf", ".svg", ".jpg", ".jpeg")  # matplotlib
_PHOTO = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp")  # OpenCV
OUTPUT_FORMATS = {"images": _FIGURE, "plot": _FIGURE, "overlay": _PHOTO, "save_frame": _PHOTO, "record": (".html",)}


def check_format(name: str, value: str) -> None:
    """ValueError unless output flag ``name``'s file ``value`` is of a format its writer
    writes (:data:`OUTPUT_FORMATS`)."""
    formats = OUTPUT_FORMATS.get(name)
    suffix = Path(value).suffix.lower()
    if formats and suffix and suffix not in formats:
        raise ValueError(f"{flag(name)}: {value!r} must be a {', '.join(formats)} file")


def check_outputs(args, files=(), folders=()) -> None:
    """Every output flag that was given can be written (:func:`check_output`), in a format
    its writer knows (:func:`check_format`), and none names an input of the same command
    or another output (:func:`check_no_overwrite`)."""
    for name in files:
        if getattr(args, name, None):
            check_format(name, getattr(args, name))
            check_output(getattr(args, name), flag(name))
    for name in folders:
        if getattr(args, name, None):
            check_output(getattr(args, name), flag(name), folder=True)
    check_no_overwrite(args, tuple(files) + tuple(folders))


def _same_file(a: Path, b: Path) -> bool:
    """The same file or folder: one resolved path, or one inode (a hard link)."""
    if a.resolve() == b.resolve():
        return True
    try:
        sa, sb = a.stat(), b.stat()
    except OSError:
        return False
    return (sa.st_dev, sa.st_ino) == (sb.st_dev, sb.st_ino)


def _paths_of(value) -> list[str]:
    if isinstance(value, str):
        return [value]
    if isinstance(value, (list, tuple)):
        return [v for v in value if isinstance(v, str)]
    return []


def check_no_overwrite(args, outputs) -> None:
    """ValueError, before any work, when an output flag names the file of an input flag
    (an existing file named by any other flag) or of another output: writing it would
    destroy what the command reads, or one result would replace the other."""
    given = [(name, getattr(args, name)) for name in outputs if getattr(args, name, None)]
    for i, (name, value) in enumerate(given):
        out = Path(value)
        for other, other_value in given[:i]:
            if _same_file(out, Path(other_value)):
                raise ValueError(f"{flag(name)} and {flag(other)} name the same file {value!r}; give each its own")
        for key, field in vars(args).items():
            if key in outputs or key == "func":
                continue
            for text in _paths_of(field):
                path = Path(text)
                if path.exists() and _same_file(out, path):
                    raise ValueError(
                        f"{flag(name)} {value!r} is also {flag(key)} {text!r}: writing it would overwrite an "
                        f"input of this command; choose another output path"
                    )


def check_model_sidecar(sidecar, model: str, what: str = "--out", network_of_bin: bool = False) -> None:
    """ValueError, before any work, when writing a ``model`` model would replace the JSON
    ``sidecar`` of another model: a switched-linear model ``m`` (``m.npz``, ``m.json``)
    and a DVF-Affine model ``m`` (index ``m.json``) share a name, and so do DVF-Affine
    ``m``'s bin 0 (``m_bin0.json``) and a model ``m_bin0``; the second would leave the
    first unloadable. ``network_of_bin``: ``sidecar`` is that of one of the model's bins."""
    import json

    sidecar = Path(sidecar)
    if not sidecar.is_file():
        return
    try:
        doc = json.loads(sidecar.read_text())
    except (OSError, ValueError):
        doc = None
    is_bin = isinstance(doc, dict) and doc.get("model") == "dvf-affine" and "bin" in doc
    if isinstance(doc, dict) and doc.get("model") == model and is_bin == network_of_bin:
        return
    raise ValueError(
        f"{what}: {str(sidecar)!r} is {describe_sidecar(doc)}, which this {model} model would overwrite; "
        f"choose another {what}"
    )


def check_model_path(model_names, model_path) -> None:
    """``--model-path`` names one learned model's file."""
    if not model_path:
        return
    names = list(dict.fromkeys(model_names))
    if len(names) != 1 or names[0] not in LEARNED:
        raise ValueError(
            f"--model-path is the file of one learned model ({', '.join(LEARNED)}); "
            f"it does not apply to {', '.join(names)}"
        )


def write_result_json(path, data) -> None:
    """A result file, written whole or not at all; NaN is an error, not invalid JSON."""
    atomic_write_json(path, data, allow_nan=False)
