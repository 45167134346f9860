"""One writer at a time: an advisory ``fcntl.flock`` lock on a hidden file beside a store.

A collection holds the lock exclusively for its whole run, from before the store is
created (so two collections into one new ``--out`` never race over its hidden
``.NAME.creating`` folder) until its last chunk is flagged done. The kernel drops the lock
when the process ends, however it ends, so a killed collection never leaves a stale lock.
The lock file ``.NAME.lock`` holds the writer's pid, for the message a second process
gets; a writer that finishes removes it.

Readers never wait: they try a shared lock without blocking, only to see whether a writer
holds the store, and let it go at once."""

from __future__ import annotations

import contextlib
import fcntl
import os
import time
from pathlib import Path

# A reader holds its shared lock for microseconds: a writer waits that long for one to
# pass before it concludes that another writer holds the store.
WRITER_WAIT_S = 0.5


class StoreBusy(ValueError):
    """The store is being written by another process (a ValueError: bad input to a
    command, exit 2 from ``pile-drake``)."""


def lock_file(path) -> Path:
    """The lock file of the store at ``path``: ``.NAME.lock`` beside it."""
    path = Path(os.path.abspath(path))
    return path.with_name(f".{path.name}.lock")


def _holder(file: Path) -> str:
    """' (pid N)' of the writer recorded in ``file``, or '' if none is recorded yet."""
    try:
        text = file.read_text().strip()
    except OSError:
        return ""
    return f" (pid {text})" if text.isdigit() else ""


def _still_named(fd: int, file: Path) -> bool:
    """Whether the open file ``fd`` is still the one at ``file`` (a finished writer
    removes its lock file, so a lock won on the removed one guards nothing)."""
    try:
        return os.stat(file).st_ino == os.fstat(fd).st_ino
    except FileNotFoundError:
        return False


@contextlib.contextmanager
def writing(path, what: str = "--out"):
    """Hold the store at ``path`` for writing: :class:`StoreBusy` (naming ``what``, the
    store and the other writer's pid) if another process holds it."""
    file = lock_file(path)
    file.parent.mkdir(parents=True, exist_ok=True)
    deadline = time.monotonic() + WRITER_WAIT_S
    while True:
        fd = os.open(file, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            if time.monotonic() > deadline:
                raise StoreBusy(
                    f"{what} {str(path)!r} is being written by another process{_holder(file)}; "
                    "wait for it to finish, or collect into another --out"
                ) from None
            time.sleep(0.02)
            continue
        if _still_named(fd, file):
            break
        os.close(fd)
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield
    finally:
        file.unlink(missing_ok=True)  # while still holding it: the next writer makes its own
        os.close(fd)


def check_not_written(path, what: str = "dataset") -> None:
    """:class:`StoreBusy` if another process is writing the store at ``path``; never waits."""
    file = lock_file(path)
    try:
        fd = os.open(file, os.O_RDONLY)
    except FileNotFoundError:
        return  # no writer has held it since the last one finished
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        raise StoreBusy(
            f"{what} {str(path)!r} is being written by another process{_holder(file)}; wait for it to finish"
        ) from None
    finally:
        os.close(fd)  # lets the shared lock go
