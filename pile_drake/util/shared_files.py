"""Files a worker needs, sent with its work rather than read from a disk it may not share.

A Ray worker on another node sees neither the head's working directory nor its files: a
model fitted into the report's work folder, or the folder of models ``--train`` made,
exists on the head alone. The head names each file a task needs by a
:class:`SharedFile` (made by its executor's ``share``): on the local pool, which shares
the head's disk, the file's own path; on Ray, its bytes put once in the object store.
The worker calls :func:`materialize` to get a folder holding the files under their names:
the head's own folder when it can see it, else a folder of this node's temporary
directory keyed by the files' digests, written once per node and checked against them.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class SharedFile:
    """One file a task needs: its ``name`` in its folder, its SHA-256, and where a worker
    finds it: ``path`` on a disk the worker shares, or ``data`` (its bytes, or a Ray
    ObjectRef of them)."""

    name: str
    sha256: str
    path: str | None = None
    data: object = None


def file_digest(path) -> str:
    """The SHA-256 of the file at ``path``."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def on_disk(path) -> SharedFile:
    """``path`` shared by its path: for workers on the head's own disk (the local pool)."""
    path = Path(path)
    return SharedFile(path.name, file_digest(path), path=str(path.resolve()))


def by_value(path, put=lambda data: data) -> SharedFile:
    """``path`` shared by its bytes, read once; ``put`` stores them where the workers
    fetch them (Ray's ``ray.put``: an ObjectRef in the SharedFile)."""
    path = Path(path)
    data = path.read_bytes()
    return SharedFile(path.name, hashlib.sha256(data).hexdigest(), data=put(data))


def shared_once(cache: dict, path, share) -> SharedFile:
    """``share(path)`` (:func:`on_disk`, :func:`by_value`), made once per version of the
    file: ``cache`` maps its resolved path, size and modification time to what was made,
    so that the many tasks of one model read and hash its file once."""
    path = Path(path).resolve()
    st = path.stat()
    key = (str(path), st.st_size, st.st_mtime_ns)
    if key not in cache:
        cache[key] = share(path)
    return cache[key]


def _bytes_of(shared: SharedFile) -> bytes:
    data = shared.data
    if not isinstance(data, bytes):
        import ray  # only a Ray task is given an ObjectRef

        data = ray.get(data)
    if hashlib.sha256(data).hexdigest() != shared.sha256:
        raise ValueError(f"shared file {shared.name!r} arrived damaged (its SHA-256 does not match)")
    return data


def materialize(files) -> Path:
    """The folder on this node that holds ``files`` (:class:`SharedFile`, all of one
    folder on the head) under their names."""
    files = tuple(files)
    if not files:
        raise ValueError("nothing to materialize")
    if all(f.path and Path(f.path).is_file() for f in files):
        folders = {Path(f.path).parent for f in files}
        if len(folders) == 1:
            return folders.pop()
    key = hashlib.sha256("".join(f"{f.name}:{f.sha256};" for f in sorted(files, key=lambda f: f.name)).encode())
    folder = Path(tempfile.gettempdir()) / "pile_drake_shared" / key.hexdigest()[:32]
    folder.mkdir(parents=True, exist_ok=True)
    for f in files:
        target = folder / f.name
        if target.is_file() and file_digest(target) == f.sha256:
            continue  # an earlier task on this node wrote it
        if f.data is None:
            raise FileNotFoundError(f"shared file {f.name!r} is neither on this node's disk nor sent with the task")
        tmp = target.with_name(f".{target.name}.{os.getpid()}.tmp")
        tmp.write_bytes(_bytes_of(f))
        os.replace(tmp, target)  # whole or not at all, whichever task of the node wins
    return folder
