"""One executor interface for parallel work: in-process, or a local process pool.

Work items must be picklable and the function importable from a core module, so worker
processes import the cores only (no Drake). Results come back as they finish, tagged with
their item, so a caller can write each one as soon as it exists.
"""

from __future__ import annotations

import multiprocessing as mp
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Callable, Iterable, Iterator


def map_unordered(fn: Callable, items: Iterable, workers: int = 1) -> Iterator[tuple[object, object]]:
    """Yield ``(item, fn(item))`` for every item, in completion order."""
    items = list(items)
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    if workers == 1 or len(items) <= 1:
        for item in items:
            yield item, fn(item)
        return
    # 'spawn' keeps workers free of whatever the parent imported (Drake, torch threads).
    with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as pool:
        futures = {pool.submit(fn, item): item for item in items}
        for future in as_completed(futures):
            yield futures[future], future.result()
