"""Files written whole or not at all, and metadata read with errors that say what is wrong.

Every result, model and page the package writes goes through :func:`atomic_path`: the
content is written to a temporary file beside the target and renamed over it only once
complete, so a crash, a full disk or Ctrl-C mid-write never leaves a truncated file where
a good one was expected, and a failed write leaves no temporary file behind.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import secrets
from pathlib import Path

#: The errors of a write the file system refused for want of room (ENOSPC, EDQUOT, EFBIG).
FULL_DISK = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)


@contextlib.contextmanager
def atomic_path(path, suffix: str = "", private: bool = False):
    """Yield a temporary path beside ``path`` to write to; on success it replaces
    ``path`` (creating the folder), on an exception it is removed. ``suffix`` is appended
    to the temporary name for writers that insist on an extension (``np.savez`` adds
    ``.npz`` to any name without it). ``private`` gives the temporary file a name of this
    process's own, for files that several processes may write at once (a shared cache):
    the fixed name would let one writer truncate or rename another's half-written file."""
    path = Path(path)
    if path.exists() and not path.is_file() and not path.is_dir():
        # A device or a pipe (--json /dev/stdout): written to as it is; a rename would
        # replace /dev/null with a regular file.
        yield path
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    own = f".{os.getpid()}.{secrets.token_hex(4)}" if private else ""
    tmp = path.with_name(f"{path.name}{own}.tmp{suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    except OSError as err:
        if err.errno in FULL_DISK and err.filename != str(path):
            # Name the file the user asked for, not the temporary one that failed.
            raise OSError(err.errno, os.strerror(err.errno), str(path)) from err
        raise
    finally:
        if tmp.exists():
            tmp.unlink()


def atomic_write_text(path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_path`)."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def atomic_write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_path`)."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def atomic_write_json(path, data, indent: int = 2, **kwargs) -> Path:
    """``data`` as JSON at ``path``, atomically; ``kwargs`` go to :func:`json.dumps`
    (``allow_nan=False`` for result files, so a NaN is an error, not invalid JSON)."""
    return atomic_write_text(path, json.dumps(data, indent=indent, **kwargs))


def read_json(path, what: str, expected_format: str | None = None) -> dict:
    """The JSON document at ``path``: FileNotFoundError if missing, ValueError if it is
    not valid JSON or (with ``expected_format``) not of that format."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{what} {str(path)!r} does not exist")
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise ValueError(f"{what} {str(path)!r} is truncated or corrupt (not valid JSON: {err})") from None
    if expected_format is not None and doc.get("format") != expected_format:
        raise ValueError(f"{str(path)!r} is not a {expected_format} file (format {doc.get('format')!r})")
    return doc


def shipped_models_dir() -> Path:
    """The folder of the shipped models (the package data ``pile_drake.models``: the arm
    scene, and ``foresight/`` with the trained foresight models), found by
    :mod:`importlib.resources` in a source checkout, an editable or a wheel install."""
    import importlib.resources

    root = importlib.resources.files("pile_drake.models")
    if not isinstance(root, Path):  # pragma: no cover - only a zipped install has no folder
        raise FileNotFoundError(f"the shipped models are not a folder on disk ({root!r}): install pile-drake unzipped")
    return root


def check_output(path, what: str, folder: bool = False) -> Path:
    """Check, before any work, that ``path`` can be written: a file path that is not a
    folder (or, with ``folder``, a path that is not a file), inside a folder that exists
    or can be made, writable (tested by creating and removing a file there: permissions
    alone do not say so for root or a read-only mount). Raises ValueError naming ``what``
    (e.g. ``--json``); writes nothing that stays."""
    import tempfile

    path = Path(path)
    if folder:
        if path.exists() and not path.is_dir():
            raise ValueError(f"{what}: {str(path)!r} is a file, not a folder")
    elif path.is_dir():
        raise ValueError(f"{what}: {str(path)!r} is a folder; give a file name")
    existing = path if folder and path.is_dir() else path.parent
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise ValueError(f"{what}: cannot create {str(path)!r}: {str(existing)!r} is a file")
    try:
        with tempfile.NamedTemporaryFile(dir=existing, prefix=".pile_drake_probe_"):
            pass
    except OSError as err:
        raise ValueError(f"{what}: cannot write in {str(existing)!r} ({err.strerror or err})") from None
    if not folder and path.exists():
        try:
            with open(path, "ab"):
                pass
        except OSError as err:
            raise ValueError(f"{what}: cannot write {str(path)!r} ({err.strerror or err})") from None
    return path


def format_path(path, suffix: str) -> Path:
    """The file of ``path`` in a format whose files end in ``suffix``: ``path`` itself
    when its name ends so, else ``path`` with ``suffix`` appended. A suffix the user
    wrote is never cut or replaced (``model_v1.5`` is ``model_v1.5.npz``, not
    ``model_v1.npz``, which ``Path.with_suffix`` would make of it)."""
    p = Path(path)
    return p if p.name.endswith(suffix) else p.with_name(p.name + suffix)


def sibling_path(path, suffix: str, other: str) -> Path:
    """The companion of a file of a format ending in ``suffix``: its name with that
    suffix replaced by ``other`` (``model_v1.5.npz`` -> ``model_v1.5.json``)."""
    p = format_path(path, suffix)
    return p.with_name(p.name[: -len(suffix)] + other)


def missing_file_message(what: str, given, path: Path) -> str:
    """Why the file of a ``what`` is not at ``path`` (``given`` with its format's suffix
    appended, or ``given`` itself), quoting the path as the user gave it: it does not
    exist, it is a folder, or ``given`` is a file of another format."""
    given, path = str(given), Path(path)
    suffix = str(path)[len(given) :] if str(path).startswith(given) else ""
    if Path(given).is_dir():
        return f"{what} {given!r} is a folder, not a file"
    if suffix and Path(given).is_file():
        article = "an" if what[:1].lower() in "aeiou" else "a"
        return f"{given!r} is not {article} {what} file: one ends in {suffix} (and {str(path)!r} does not exist)"
    also = f" (nor {str(path)!r})" if str(path) != given else ""
    return f"{what} {given!r} does not exist{also}"


def format_file(given, suffix: str, what: str, hint: str = "") -> Path:
    """The existing file of a ``what`` named ``given`` (:func:`format_path` with
    ``suffix``); FileNotFoundError with :func:`missing_file_message` (then ``hint``, e.g.
    how to make one) when there is none."""
    path = format_path(given, suffix)
    if not path.is_file():
        raise FileNotFoundError(missing_file_message(what, given, path) + (f" ({hint})" if hint else ""))
    return path
