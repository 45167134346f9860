"""The on-disk format of a push dataset: one chunked zarr group, and what creating,
opening and checking it takes.

Layout of a store (one zarr group):

- ``before``, ``after``: (S, N, N) float32 images, chunked ``chunk`` samples at a time
- ``action``: (S, 4) float64; ``bin``: (S,) int16 push-length bin; ``pile_seed``: (S,)
  int64; ``carrots``: (S,) int32
- ``chunk_sha256``: (chunks, fields, 32) uint8, chunked one data chunk at a time: row
  ``[k, f]`` is the SHA-256 of field ``f`` (in the order of :data:`FIELDS`, also in the
  array's ``fields`` attribute) over chunk ``k``'s samples, the exact little-endian bytes
  of the stored dtype, C order. Written after the chunk's data and before its flag.
- ``chunk_done``: (chunks,) bool, one flag per zarr chunk, set only after that chunk's
  data and checksums are written: a collection killed at any point loses at most the
  chunks in flight, and a restart redoes exactly the chunks whose flag is unset. Every
  flag is written out (as False) when the store is created, so a missing flag file is
  damage, not "not done".
- attributes: ``config`` (the :class:`~pile_drake.data.collect.CollectConfig`),
  ``format`` (this layout's version), and ``finished`` (when the collection finished, UTC
  ISO 8601, written once every done flag is set). The flags are the truth: a store with
  every flag set is whole, with or without ``finished`` (stores collected before it was
  recorded have none), and one with a flag unset is partial.

A collection holds the store's writer lock (:mod:`.store_lock`) while it creates or
writes it."""

from __future__ import annotations

import hashlib
import json
import shutil
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import zarr

from .collect import CollectConfig

FORMAT = "pile_drake.push_dataset/2"
OLD_FORMATS = ("pile_drake.push_dataset/1",)  # no checksums: refused
FIELDS = {
    "before": np.float32,
    "after": np.float32,
    "action": np.float64,
    "bin": np.int16,
    "pile_seed": np.int64,
    "carrots": np.int32,
}
DETAILED = 8  # bad chunks described in full in an error; the rest are only named
FINISHED = "finished"  # the attribute saying when the collection finished


def _shape(name: str, config: CollectConfig) -> tuple[tuple, tuple]:
    s, n, c = config.samples, config.resolution, config.chunk
    if name in ("before", "after"):
        return (s, n, n), (c, n, n)
    if name == "action":
        return (s, 4), (c, 4)
    if name == "chunk_done":
        return (config.chunks,), (1,)
    if name == "chunk_sha256":
        return (config.chunks, len(FIELDS), 32), (1, len(FIELDS), 32)
    return (s,), (c,)


def array_layout(config: CollectConfig) -> dict:
    """name -> (shape, chunk shape, dtype) of every array of a store of ``config``."""
    dtypes = {**FIELDS, "chunk_done": np.bool_, "chunk_sha256": np.uint8}
    return {name: (*_shape(name, config), np.dtype(dtype)) for name, dtype in dtypes.items()}


def chunk_checksums(data: dict) -> np.ndarray:
    """(fields, 32) uint8: the SHA-256 of each field of one chunk's samples (``data[name]``,
    in the stored dtype), over its little-endian bytes in C order."""
    out = np.empty((len(FIELDS), 32), dtype=np.uint8)
    for f, (name, dtype) in enumerate(FIELDS.items()):
        arr = np.ascontiguousarray(data[name], dtype=np.dtype(dtype).newbyteorder("<"))
        out[f] = np.frombuffer(hashlib.sha256(arr).digest(), dtype=np.uint8)
    return out


def error_text(err: Exception) -> str:
    text = str(err).splitlines()[0] if str(err) else ""
    return f"{type(err).__name__}: {text}" if text else type(err).__name__


def chunk_label(k: int, config: CollectConfig) -> str:
    lo, hi = k * config.chunk, min((k + 1) * config.chunk, config.samples)
    return f"chunk {k} (samples {lo}-{hi - 1})"


def open_group(path: Path, mode: str, what: str) -> zarr.Group:
    try:
        return zarr.open_group(str(path), mode=mode)
    except Exception as err:  # zarr raises several types for a non-store or damaged folder
        raise ValueError(f"{what} {str(path)!r} is not a readable zarr store ({error_text(err)})") from None


def check_format(group: zarr.Group, path: Path, what: str, advice: str = "") -> None:
    found = group.attrs.get("format")
    if found in OLD_FORMATS:
        raise ValueError(
            f"{what} {str(path)!r} was written by an older pile_drake without checksums ({found}); "
            "collect it again into a new --out"
        )
    if found != FORMAT or group.attrs.get("config") is None:
        raise ValueError(f"{what} {str(path)!r} is not a pile_drake push dataset{advice}")


def open_for_writing(path, config: CollectConfig) -> zarr.Group:
    """Create the store, or reopen an interrupted one with the same configuration."""
    path = Path(path)
    wanted = json.loads(json.dumps(config.to_dict()))
    if path.exists():
        group = open_group(path, "a", "--out")
        check_format(group, path, "--out", "; choose another --out")
        found = group.attrs.get("config")
        if found != wanted:
            if not isinstance(found, dict):
                raise ValueError(f"--out {str(path)!r} has a damaged config attribute; collect into a new --out")
            diff = sorted(k for k in set(found) | set(wanted) if found.get(k) != wanted.get(k))
            raise ValueError(
                f"{path} holds a collection with a different configuration ({', '.join(diff)} {'differs' if len(diff) == 1 else 'differ'}); "
                "use the same arguments to resume it, or another --out"
            )
        return group
    # Built beside the target and renamed into place: a kill while the arrays are being
    # created leaves a hidden temporary folder, never a half-made store that every rerun
    # would refuse.
    building = path.with_name(f".{path.name}.creating")
    if building.exists():
        shutil.rmtree(building)  # a creation killed earlier: nothing in it was collected
    group = zarr.open_group(str(building), mode="w")
    for name, (shape, chunks, dtype) in array_layout(config).items():
        arr = group.create_array(
            name,
            shape=shape,
            chunks=chunks,
            dtype=dtype,
            fill_value=0,
            config={"write_empty_chunks": True} if name == "chunk_done" else None,
        )
        if name == "chunk_sha256":
            arr.attrs["fields"] = list(FIELDS)
        if name == "chunk_done":
            arr[:] = False  # every flag on disk: a missing one is then damage
    group.attrs["format"] = FORMAT
    group.attrs["config"] = wanted
    building.rename(path)
    return zarr.open_group(str(path), mode="a")


def mark_finished(group: zarr.Group) -> None:
    """Record that every chunk of ``group`` is written (kept if already recorded)."""
    if FINISHED not in group.attrs:
        group.attrs[FINISHED] = datetime.now(UTC).isoformat(timespec="seconds")


def mark_unfinished(group: zarr.Group) -> None:
    """Take back :func:`mark_finished`, before a done flag is cleared (a repair)."""
    if FINISHED in group.attrs:
        del group.attrs[FINISHED]
