"""Compiled scorers kept on disk between runs, so that a run with a model file it has
already compiled for the same action grid and target loads the scorer's weights instead
of compiling them (seconds for the 3,240-action grid; ``benchmarks/scorer_cache.py``).

An entry is ``scorers/<key>.npy`` (the weights) and ``scorers/<key>.json`` (their sha256,
shape and dtype) under :func:`cache_dir`. The key hashes everything
the weights depend on: the model file's sha256 (from its sidecar), the blend, the bytes
of the action grid and of the Lyapunov distance map, the scorer's format version, and
numpy's and scipy's versions.

The cache only ever costs or saves time, never changes a result: both files are written
atomically under names of the writer's own, so two processes may fill one entry at once;
an entry that does not match its checksum (a truncated or damaged file) is a miss and is
written anew; a folder that cannot be written is said once in the log and otherwise
ignored. ``PILE_DRAKE_CACHE=off`` turns it off.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from pathlib import Path

import numpy as np
import scipy

from ...util.files import atomic_path

FORMAT = "pile_drake.scorer_cache/1"
#: the cache keeps at most this many bytes of weights; the least recently used go first
MAX_BYTES = 2**30

_log = logging.getLogger(__name__)
_warned = False


def cache_dir() -> Path | None:
    """Where the scorers are kept: ``$PILE_DRAKE_CACHE/scorers``, else
    ``$XDG_CACHE_HOME/pile_drake/scorers``, else ``~/.cache/pile_drake/scorers``; None
    when ``PILE_DRAKE_CACHE`` is ``off``."""
    root = os.environ.get("PILE_DRAKE_CACHE", "")
    if root.strip().lower() == "off":
        return None
    if not root:
        try:
            base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
        except RuntimeError:  # no home folder to be found: nowhere to keep them
            return None
        root = Path(base) / "pile_drake"
    return Path(root) / "scorers"


def _array_digest(array) -> str:
    a = np.ascontiguousarray(array, dtype=float)
    h = hashlib.sha256(repr(a.shape).encode())
    h.update(a.tobytes())
    return h.hexdigest()


def scorer_key(model_sha256: str, blend: str, actions, distances, version: int) -> str:
    """The cache key of the scorer of the model file with sha256 ``model_sha256`` under
    ``blend``, for ``actions`` (A, 4) (m, rad) and the Lyapunov distance map
    ``distances`` (N, N) (m), at scorer format ``version``. numpy's and scipy's versions
    are part of it too: another version may round a compile's sums differently, and a
    cached scorer must equal a fresh one bit for bit."""
    parts = {
        "model_sha256": model_sha256,
        "blend": blend,
        "actions": _array_digest(actions),
        "distances": _array_digest(distances),
        "version": int(version),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
    }
    return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()[:40]


def load_weights(key: str, shape: tuple[int, int]) -> np.ndarray | None:
    """The float32 weights of entry ``key``, or None when the cache is off, the entry is
    missing, or its files do not match their checksum or ``shape``."""
    folder = cache_dir()
    if folder is None:
        return None
    try:
        meta = json.loads((folder / f"{key}.json").read_text())
        weights = np.load(folder / f"{key}.npy", allow_pickle=False)
    except (OSError, ValueError, EOFError):  # missing, unreadable, truncated
        return None
    if (
        not isinstance(meta, dict)
        or meta.get("format") != FORMAT
        or weights.dtype != np.float32
        or weights.shape != tuple(shape)
        or hashlib.sha256(np.ascontiguousarray(weights).data).hexdigest() != meta.get("sha256")
    ):
        return None
    try:
        os.utime(folder / f"{key}.npy")  # recently used: pruned last
    except OSError:
        pass
    return weights


def store_weights(key: str, weights: np.ndarray) -> None:
    """Keep ``weights`` (float32) as entry ``key``. A folder that cannot be written costs
    only the speed: a warning, once per process."""
    folder = cache_dir()
    if folder is None:
        return
    weights = np.ascontiguousarray(weights, dtype=np.float32)
    meta = {
        "format": FORMAT,
        "sha256": hashlib.sha256(weights.data).hexdigest(),
        "shape": list(weights.shape),
        "dtype": "float32",
    }
    try:
        # The weights first: a reader that finds the new checksum finds the new weights.
        with atomic_path(folder / f"{key}.npy", private=True) as tmp, open(tmp, "wb") as f:
            np.save(f, weights, allow_pickle=False)
        with atomic_path(folder / f"{key}.json", private=True) as tmp:
            tmp.write_text(json.dumps(meta, indent=2))
        _prune(folder)
    except OSError as err:
        _warn_once(f"compiled scorers are not cached: {folder} cannot be written ({err.strerror or err})")


def _prune(folder: Path) -> None:
    """Remove the least recently used entries beyond :data:`MAX_BYTES`."""
    entries = []
    for path in folder.glob("*.npy"):
        try:
            st = path.stat()
        except OSError:  # another process removed it
            continue
        entries.append((st.st_mtime, st.st_size, path))
    total = sum(size for _, size, _ in entries)
    for _, size, path in sorted(entries, key=lambda e: e[0]):
        if total <= MAX_BYTES:
            break
        for p in (path, path.with_suffix(".json")):
            p.unlink(missing_ok=True)
        total -= size


def _warn_once(message: str) -> None:
    global _warned
    if not _warned:
        _warned = True
        _log.warning(message)
