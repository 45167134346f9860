"""Push datasets in chunked zarr stores (:mod:`.store`), written chunk by chunk so collection
resumes, and verified chunk by chunk when read.

Reading (:class:`PushDataset`) checks the layout up front and every chunk it returns
against its checksums, so a missing, truncated or garbled chunk file is an error naming
the chunk, never zeros or a codec traceback; :func:`collect` on an existing store
re-collects exactly the chunks that fail. Commands read through :func:`open_dataset`: a
store another process is collecting into is refused, and a partial one is read only when
asked for.
"""

from __future__ import annotations

import errno
import hashlib
import logging
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
import zarr
from tqdm import tqdm

from ..util.executor import map_unordered
from ..util.files import FULL_DISK
from .collect import CollectConfig, make_chunk
from .store import (
    DETAILED,
    FIELDS,
    FINISHED,
    array_layout,
    check_format,
    chunk_checksums,
    chunk_label,
    error_text,
    mark_finished,
    mark_unfinished,
    open_for_writing,
    open_group,
)
from .store_lock import check_not_written, writing

log = logging.getLogger(__name__)


def collect(
    config: CollectConfig,
    path,
    workers: int = 1,
    progress: bool = True,
    on_chunk: Callable[[int], None] | None = None,
    executor=None,
    physics_class=None,
) -> Path:
    """Collect ``config.samples`` pairs into the zarr store at ``path``.

    Resumes an interrupted collection of the same configuration: chunks already flagged
    done and whose data match their checksums are neither recomputed nor rewritten; done
    chunks that fail verification (a missing, truncated or garbled file) have their flag
    cleared and are collected again. ``on_chunk(k)`` is called after chunk ``k`` is
    safely written (tests use it to interrupt a collection). ``executor``
    (:mod:`pile_drake.util.executor`, e.g. Ray) overrides the local pool of ``workers``.
    ``physics_class`` is the engine of a ``plant: multibody`` collection, stepping with the
    settings ``config.engine`` records (:func:`pile_drake.scenario.collection_engine`
    gives both).

    Holds the store's writer lock throughout (:class:`~.store_lock.StoreBusy` if another
    process holds it), and records the store as ``finished`` once every chunk is flagged
    done. A full disk (or a read-only one) is an OSError naming the store: the chunk in
    flight is not flagged done, so rerunning after freeing space collects it again."""
    config.validate()
    if config.plant != "pymunk" and (physics_class is None or not config.engine):
        raise ValueError(
            f"a {config.plant} collection needs its physics class and its engine's settings in "
            "CollectConfig.engine (pile_drake.scenario.collection_engine gives both)"
        )
    path = Path(path)
    with writing(path):
        try:
            _collect_held(config, path, workers, progress, on_chunk, executor, physics_class)
        except OSError as err:
            if err.errno not in (*FULL_DISK, errno.EROFS) or err.filename == str(path):
                raise
            # Name the store the user asked for, not the chunk file zarr was writing.
            raise OSError(err.errno, os.strerror(err.errno), str(path)) from err
    return path


def _collect_held(config, path: Path, workers, progress, on_chunk, executor, physics_class) -> None:
    """:func:`collect`'s work, with the store's writer lock held."""
    group = open_for_writing(path, config)
    existing = PushDataset(path)  # checks the layout (ValueError on damaged metadata)
    bad = existing.verify()
    done = existing._done.copy()
    if bad:
        log.warning(
            "%s: re-collecting %d damaged chunk%s: %s",
            path,
            len(bad),
            "" if len(bad) == 1 else "s",
            ", ".join(chunk_label(k, config) for k in bad),
        )
        mark_unfinished(group)  # before any flag is cleared: the attribute never says whole wrongly
        flags = group["chunk_done"].with_config({"write_empty_chunks": True})
        for k in bad:
            flags[k] = False  # before any rewrite: a kill during the repair leaves it not done
            done[k] = False
    todo = [k for k in range(config.chunks) if not done[k]]
    cfg = config.to_dict()
    jobs = [(cfg, k * config.chunk, min((k + 1) * config.chunk, config.samples), physics_class) for k in todo]
    already = config.samples - sum(hi - lo for _, lo, hi, _ in jobs)
    sha = group["chunk_sha256"]
    with tqdm(
        total=config.samples, initial=already, desc=f"collect {config.kind}", unit="pair", disable=not progress
    ) as bar:
        for (_, lo, hi, _), data in map_unordered(make_chunk, jobs, workers, executor):
            k = lo // config.chunk
            data = {name: np.asarray(data[name], dtype=dtype) for name, dtype in FIELDS.items()}
            for name in FIELDS:
                group[name][lo:hi] = data[name]
            sha[k] = chunk_checksums(data)  # of exactly what was written
            group["chunk_done"][k] = True  # only after the chunk's data and checksums are on disk
            bar.update(hi - lo)
            if on_chunk is not None:
                on_chunk(k)
    mark_finished(group)  # every flag is set: those done before, and every chunk just written


class PushDataset:
    """Read access to a completed (or partially completed) push dataset.

    Opening checks the store's layout (format, configuration, every array's shape, dtype
    and chunks) and raises ValueError naming what is wrong; :meth:`arrays` checks every
    chunk it returns against the checksums written at collection."""

    def __init__(self, path):
        self.path = Path(path)
        if not self.path.exists():
            raise FileNotFoundError(f"dataset {str(self.path)!r} does not exist")
        self.group = open_group(self.path, "r", "dataset")
        check_format(self.group, self.path, "dataset")
        try:
            self.config = CollectConfig.from_dict(self.group.attrs["config"])
            self.config.validate()
        except Exception as err:
            raise ValueError(f"dataset {str(self.path)!r} has a damaged config attribute ({error_text(err)})") from None
        self._arrays = {name: self._check_array(name, *spec) for name, spec in array_layout(self.config).items()}
        fields = self._arrays["chunk_sha256"].attrs.get("fields")
        if fields != list(FIELDS):
            raise ValueError(
                f"dataset {str(self.path)!r} is damaged: chunk_sha256 lists fields {fields!r}, "
                f"expected {list(FIELDS)!r}"
            )
        self._done, self._flag_faults = self._read_flags()

    def _damaged(self, what: str) -> ValueError:
        return ValueError(f"dataset {str(self.path)!r} is damaged: {what}; collect it again into a new --out")

    def _check_array(self, name: str, shape: tuple, chunks: tuple, dtype: np.dtype) -> zarr.Array:
        try:
            arr = self.group[name]
        except Exception as err:  # a damaged zarr.json: JSONDecodeError, KeyError of a field, ...
            if not (self.path / name / "zarr.json").exists():
                raise self._damaged(f"it has no array {name!r}") from None
            raise self._damaged(f"the metadata of array {name!r} cannot be read ({error_text(err)})") from None
        if not isinstance(arr, zarr.Array):
            raise self._damaged(f"{name!r} is not an array")
        for what, found, wanted in (
            ("shape", tuple(arr.shape), shape),
            ("chunk shape", tuple(arr.chunks), chunks),
            ("dtype", np.dtype(arr.dtype), dtype),
        ):
            if found != wanted:
                raise self._damaged(f"array {name!r} has {what} {found}, expected {wanted} for its configuration")
        return arr

    def _chunk_file(self, name: str, k: int) -> Path:
        arr = self._arrays[name]
        key = arr.metadata.encode_chunk_key((k,) + (0,) * (arr.ndim - 1))
        return self.path.joinpath(name, *key.split("/"))

    def _read_flags(self) -> tuple[np.ndarray, dict]:
        """The done flags, and {chunk: problem} for flags that are unreadable or missing
        (such a chunk counts as done, so that reading it fails and collect redoes it)."""
        arr, faults = self._arrays["chunk_done"], {}
        try:
            done = arr[:]
        except Exception:
            done = np.zeros(arr.shape, dtype=bool)
            for k in range(len(done)):
                try:
                    done[k] = arr[k]
                except Exception as err:
                    faults[k] = f"its done flag is unreadable ({error_text(err)})"
        for k in range(len(done)):
            if k not in faults and not self._chunk_file("chunk_done", k).exists():
                faults[k] = "its done flag file is missing"
        done[list(faults)] = True
        return done, faults

    @property
    def complete(self) -> bool:
        return bool(self._done.all())

    @property
    def finished(self) -> str | None:
        """When the collection finished (UTC, ISO 8601), or None: for a partial store,
        and for a whole one collected before the time was recorded."""
        return self.group.attrs.get(FINISHED) if self.complete else None

    def extent(self) -> str:
        """How much of the collection is written: '90 of 300 pairs: 9 of 30 chunks'."""
        return f"{len(self)} of {self.config.samples} pairs: {self.chunks_written} of {self.config.chunks} chunks"

    @property
    def chunks_written(self) -> int:
        """How many chunks are flagged written (whether or not their data verify)."""
        return int(self._done.sum())

    def valid_indices(self) -> np.ndarray:
        """Indices of samples whose chunk has been written."""
        c = self.config.chunk
        idx = np.arange(self.config.samples)
        return idx[self._done[idx // c]]

    def __len__(self) -> int:
        return len(self.valid_indices())

    @property
    def resolution(self) -> int:
        return self.config.resolution

    def _read_verified(self, chunks) -> tuple[dict, dict]:
        """(every field as a whole numpy array, {chunk: [problem, ...]}) with ``chunks``
        (done chunks) checked against their checksums. Chunks not in ``chunks`` may hold
        anything (zeros, or what a killed write left)."""
        chunks = sorted(int(k) for k in chunks)
        c, s = self.config.chunk, self.config.samples
        problems = {k: [self._flag_faults[k]] for k in chunks if k in self._flag_faults}
        unreadable = set()  # (chunk, field) pairs that failed to decode

        def read(name):
            arr = self._arrays[name]
            try:
                return arr[:]  # fast: zarr decodes the chunks concurrently
            except Exception:  # some chunk does not decode: find which, chunk by chunk
                out = np.zeros(arr.shape, dtype=arr.dtype)
                for k in chunks:
                    sel = slice(k, k + 1) if name == "chunk_sha256" else slice(k * c, min((k + 1) * c, s))
                    try:
                        out[sel] = arr[sel]
                    except Exception as err:
                        unreadable.add((k, name))
                        problems.setdefault(k, []).append(f"{name} unreadable ({error_text(err)})")
                return out

        data = {name: read(name) for name in FIELDS}
        sha = read("chunk_sha256")
        for k in chunks:
            if (k, "chunk_sha256") in unreadable:
                continue
            if not sha[k].any():
                problems.setdefault(k, []).append("its checksums are missing")
                continue
            lo, hi = k * c, min((k + 1) * c, s)
            got = chunk_checksums({name: data[name][lo:hi] for name in FIELDS})
            for f, name in enumerate(FIELDS):
                if (k, name) not in unreadable and not np.array_equal(got[f], sha[k, f]):
                    missing = not self._chunk_file(name, k).exists()
                    problems.setdefault(k, []).append(
                        f"{name} does not match its checksum{' (its chunk file is missing)' if missing else ''}"
                    )
        return data, problems

    def verify(self) -> list[int]:
        """Indices of the chunks flagged done whose data fail their checksums (or do not
        decode, or whose flag is damaged); empty for a sound store. Never raises for a
        bad chunk (a damaged layout already failed when the dataset was opened)."""
        done = np.flatnonzero(self._done)
        return sorted(self._read_verified(done)[1]) if len(done) else []

    def _bad_chunks_error(self, problems: dict) -> ValueError:
        bad = sorted(problems)
        parts = [f"{chunk_label(k, self.config)}: {', '.join(problems[k])}" for k in bad[:DETAILED]]
        if len(bad) > DETAILED:
            parts.append("and likewise " + ", ".join(chunk_label(k, self.config) for k in bad[DETAILED:]))
        return ValueError(
            f"dataset {str(self.path)!r} is damaged: {len(bad)} chunk{'' if len(bad) == 1 else 's'} "
            f"{'fails' if len(bad) == 1 else 'fail'} verification: {'; '.join(parts)}; rerun the same "
            f"`pile-drake collect` command (same --out and arguments) to re-collect {'it' if len(bad) == 1 else 'them'}"
        )

    def arrays(self, indices=None) -> dict:
        """All fields as numpy arrays (of ``indices``, default every written sample), every
        chunk they come from checked against its checksums: ValueError naming each bad
        chunk rather than wrong data."""
        idx = self.valid_indices() if indices is None else np.asarray(indices, dtype=np.int64)
        if not self.complete and indices is None and len(idx) == 0:
            raise ValueError(f"dataset {str(self.path)!r} has no written chunk yet")
        if idx.size and (idx.min() < 0 or idx.max() >= self.config.samples):
            raise ValueError(f"sample indices must be in [0, {self.config.samples}) for dataset {str(self.path)!r}")
        chunks = np.unique(idx // self.config.chunk)
        pending = [int(k) for k in chunks if not self._done[k]]
        if pending:
            raise ValueError(
                f"dataset {str(self.path)!r}: the requested samples include chunks not collected yet "
                f"({', '.join(chunk_label(k, self.config) for k in pending)})"
            )
        data, problems = self._read_verified(chunks)
        if problems:
            raise self._bad_chunks_error(problems)
        return {name: data[name][idx] for name in FIELDS}

    def digest(self) -> str:
        """SHA-256 over every field of every written sample: equal digests, equal data."""
        h = hashlib.sha256()
        for name, arr in self.arrays().items():
            h.update(name.encode())
            h.update(np.ascontiguousarray(arr).tobytes())
        return h.hexdigest()


def open_dataset(path, partial: bool = False) -> PushDataset:
    """The dataset at ``path``, to be read whole: :class:`~.store_lock.StoreBusy` while
    another process collects into it (even with ``partial``), and a ValueError saying how
    much is there when its collection has not finished, unless ``partial`` (its written
    chunks are then the dataset: :meth:`PushDataset.arrays`; a store with none is refused
    either way)."""
    check_not_written(path)
    data = PushDataset(path)
    if data.complete:
        return data
    rerun = "rerun the same `pile-drake collect` command (same --out and arguments)"
    if not data.chunks_written:
        raise ValueError(f"dataset {str(data.path)!r} has no written chunk yet; {rerun} to collect it")
    if not partial:
        raise ValueError(
            f"dataset {str(data.path)!r} is partial: {data.chunks_written} of {data.config.chunks} chunks "
            f"({len(data)} of {data.config.samples} pairs) are collected; {rerun} to finish it, or pass "
            "--partial to use what is there"
        )
    return data
