"""Push datasets in chunked zarr stores, written chunk by chunk so collection resumes.

Layout of a store (one zarr group):

- ``before``, ``after``: (S, N, N) float32 images, chunked ``chunk`` samples at a time
- ``action``: (S, 4) float64; ``bin``: (S,) int16 push-length bin; ``pile_seed``: (S,)
  int64; ``carrots``: (S,) int32
- ``chunk_done``: (chunks,) bool, one flag per zarr chunk, set only after that chunk's
  data is written: a collection killed at any point loses at most the chunks in flight,
  and a restart redoes exactly the chunks whose flag is unset
- attributes: ``config`` (the :class:`~pile_drake.core.collect.CollectConfig`),
  ``format`` (this layout's version)
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Callable

import numpy as np
import zarr
from tqdm import tqdm

from .collect import CollectConfig, make_chunk
from .executor import map_unordered

FORMAT = "pile_drake.push_dataset/1"
FIELDS = {
    "before": np.float32,
    "after": np.float32,
    "action": np.float64,
    "bin": np.int16,
    "pile_seed": np.int64,
    "carrots": np.int32,
}


def _shape(name: str, config: CollectConfig) -> tuple[tuple, tuple]:
    s, n, c = config.samples, config.resolution, config.chunk
    if name in ("before", "after"):
        return (s, n, n), (c, n, n)
    if name == "action":
        return (s, 4), (c, 4)
    return (s,), (c,)


def open_for_writing(path, config: CollectConfig) -> zarr.Group:
    """Create the store, or reopen an interrupted one with the same configuration."""
    path = Path(path)
    wanted = json.loads(json.dumps(config.to_dict()))
    if path.exists():
        group = zarr.open_group(str(path), mode="a")
        found = group.attrs.get("config")
        if group.attrs.get("format") != FORMAT or found is None:
            raise ValueError(f"{path} exists but is not a pile_drake push dataset; choose another --out")
        if found != wanted:
            diff = sorted(k for k in set(found) | set(wanted) if found.get(k) != wanted.get(k))
            raise ValueError(
                f"{path} holds a collection with a different configuration ({', '.join(diff)} {'differs' if len(diff) == 1 else 'differ'}); "
                "use the same arguments to resume it, or another --out"
            )
        return group
    group = zarr.open_group(str(path), mode="w")
    for name, dtype in FIELDS.items():
        shape, chunks = _shape(name, config)
        group.create_array(name, shape=shape, chunks=chunks, dtype=dtype, fill_value=0)
    group.create_array("chunk_done", shape=(config.chunks,), chunks=(1,), dtype=bool, fill_value=False)
    group.attrs["format"] = FORMAT
    group.attrs["config"] = wanted
    return group


def collect(
    config: CollectConfig,
    path,
    workers: int = 1,
    progress: bool = True,
    on_chunk: Callable[[int], None] | None = None,
    executor=None,
) -> Path:
    """Collect ``config.samples`` pairs into the zarr store at ``path``.

    Resumes an interrupted collection of the same configuration: chunks already flagged
    done are neither recomputed nor rewritten. ``on_chunk(k)`` is called after chunk
    ``k`` is safely written (tests use it to interrupt a collection). ``executor``
    (:mod:`pile_drake.core.executor`, e.g. Ray) overrides the local pool of ``workers``."""
    config.validate()
    group = open_for_writing(path, config)
    done = group["chunk_done"][:]
    todo = [k for k in range(config.chunks) if not done[k]]
    cfg = config.to_dict()
    jobs = [(cfg, k * config.chunk, min((k + 1) * config.chunk, config.samples)) for k in todo]
    already = config.samples - sum(hi - lo for _, lo, hi in jobs)
    with tqdm(total=config.samples, initial=already, desc=f"collect {config.kind}", unit="pair",
              disable=not progress) as bar:
        for (_, lo, hi), data in map_unordered(make_chunk, jobs, workers, executor):
            for name in FIELDS:
                group[name][lo:hi] = data[name]
            k = lo // config.chunk
            group["chunk_done"][k] = True  # only after the chunk's data is on disk
            bar.update(hi - lo)
            if on_chunk is not None:
                on_chunk(k)
    return Path(path)


class PushDataset:
    """Read access to a completed (or partially completed) push dataset."""

    def __init__(self, path):
        self.path = Path(path)
        if not self.path.exists():
            raise FileNotFoundError(f"dataset {str(self.path)!r} does not exist")
        try:
            self.group = zarr.open_group(str(self.path), mode="r")
        except Exception as err:  # zarr raises several types for a non-store folder
            raise ValueError(f"{str(self.path)!r} is not a zarr store: {err}") from None
        if self.group.attrs.get("format") != FORMAT:
            raise ValueError(f"{str(self.path)!r} is not a pile_drake push dataset")
        self.config = CollectConfig.from_dict(self.group.attrs["config"])
        self._done = self.group["chunk_done"][:]

    @property
    def complete(self) -> bool:
        return bool(self._done.all())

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

    def arrays(self, indices=None) -> dict:
        """All fields as numpy arrays (of ``indices``, default every written sample)."""
        idx = self.valid_indices() if indices is None else np.asarray(indices)
        if not self.complete and indices is None and len(idx) == 0:
            raise ValueError(f"dataset {str(self.path)!r} has no written chunk yet")
        return {name: self.group[name][:][idx] for name in FIELDS}

    def digest(self) -> str:
        """SHA-256 over every field of every written sample: equal digests, equal data."""
        import hashlib

        h = hashlib.sha256()
        for name, arr in self.arrays().items():
            h.update(name.encode())
            h.update(np.ascontiguousarray(arr).tobytes())
        return h.hexdigest()
