"""What every command checks before it starts, how it writes its result, and how it stops
when interrupted.

The rule: bad input stops before any work with one line that names the flag and what was
wrong (exit 2); Ctrl-C or SIGTERM stops cleanly with one line saying what was kept
(exit 130)."""

from __future__ import annotations

from ..foresight.registry import SHIPPED
from ..util.files import atomic_write_json, check_output

LEARNED = tuple(SHIPPED)  # the models that load a file: what --model-path can point at


class Interrupted(Exception):
    """Raised by a command after Ctrl-C / SIGTERM once it has written what was finished;
    the message says what was kept. ``pile-drake`` exits 130."""


def flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def reject(args, names, reason: str) -> None:
    """A ValueError for the first of the flags ``names`` that was given: it does not
    apply (``reason`` says why)."""
    for name in names:
        value = getattr(args, name, None)
        if value not in (None, False):
            raise ValueError(f"{flag(name)} does not apply {reason}")


def check_outputs(args, files=(), folders=()) -> None:
    """Every output flag that was given can be written (:func:`check_output`)."""
    for name in files:
        if getattr(args, name, None):
            check_output(getattr(args, name), flag(name))
    for name in folders:
        if getattr(args, name, None):
            check_output(getattr(args, name), flag(name), folder=True)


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
