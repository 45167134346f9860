"""One executor interface for parallel work: in-process, a local process pool, or Ray.

Data collection, the row-decomposed least-squares fits and closed-loop sweeps all hand
their work items to :func:`map_unordered`. Items must be picklable and the function
importable from a core module, so workers import the cores only (no Drake). Results come
back as they finish, tagged with their item, so a caller can write each one as soon as it
exists. Every item's result depends on the item alone, so the local pool and Ray give the
same results for the same seeds.

- ``LocalExecutor(workers)``: ``workers == 1`` runs in this process; more start a
  ``spawn`` process pool (no extra service) whose workers share the cores evenly
  (``OMP_NUM_THREADS`` and friends, unless already set) and die with the process that
  started them, however it ends (SIGKILL included), instead of finishing their task for
  nobody (:func:`_die_with_parent`).
- ``RayExecutor(address)``: Ray tasks. ``address="auto"`` joins a running cluster,
  ``"local"`` starts a local Ray instance (``num_cpus`` of them), anything else is passed
  to ``ray.init(address=...)`` once :func:`probe_ray_address` found something there (an
  absent cluster is refused in seconds, not retried for minutes). Ctrl-C and SIGTERM
  stop a map as on the local pool. Ray is imported only here, only when asked for.

Each executor's :class:`TaskClock` adds up what its tasks took, measured where they ran:
the report's header records it per section beside its cost model's projection.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed

# Thread pools that torch, OpenMP and BLAS size to the whole machine in each process.
_THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


def _share_cores(threads: int) -> None:
    """Pool-worker initializer: ``threads`` threads for each compute library, set before
    any of them is imported. Without it every worker sizes its pools to every core, and
    2 workers on 2 cores ran 4 busy threads (a fifth of the time in the kernel)."""
    for name in _THREAD_VARIABLES:
        os.environ.setdefault(name, str(threads))


# How often a pool worker checks that the process that started it is still there.
_PARENT_POLL_SECONDS = 0.5
_PR_SET_PDEATHSIG = 1  # from <linux/prctl.h>


def _die_with_parent(parent_pid: int, deathsig: bool) -> None:
    """Make this pool worker exit as soon as ``parent_pid`` (the process that started it)
    is gone. Without it a SIGKILLed ``pile-drake collect --workers 2`` left its workers
    running their chunks for a minute or more, for nobody.

    Two mechanisms, since neither covers every case alone:

    - ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` (Linux, when ``deathsig``): the kernel kills
      the worker the moment its parent dies, even while the worker is deep in C code
      holding the GIL. The kernel's "parent" is the *thread* that spawned the worker, and
      the signal also fires when that thread exits with the process still alive. Python
      3.11+'s pool spawns its 'spawn' workers from the thread that calls ``submit`` (the
      management thread only respawns with ``max_tasks_per_child``, unused here), so the
      parent sets ``deathsig`` only when that thread is the main thread, which lives as
      long as the process.
    - A daemon thread that polls ``os.getppid()`` every :data:`_PARENT_POLL_SECONDS` and
      calls ``os._exit(1)`` once the worker has been re-parented: the portable complement
      (other systems, a pool started from another thread). It also covers a parent that
      died before the ``prctl`` call, which the kernel would not signal.
    """
    if deathsig and sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):  # pragma: no cover - a libc without prctl
            pass
    if os.getppid() != parent_pid:
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(_PARENT_POLL_SECONDS)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watch, name="pile-drake-parent-watch", daemon=True).start()


def _init_worker(threads: int, parent_pid: int, deathsig: bool) -> None:
    """Pool-worker initializer: :func:`_share_cores` and :func:`_die_with_parent`; and
    Ctrl-C, which a terminal sends to the whole process group, is left to the parent: it
    stops the pool and keeps what was finished (a worker raising KeyboardInterrupt would
    only break the pool)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _share_cores(threads)
    _die_with_parent(parent_pid, deathsig)


class TaskClock:
    """What an executor's finished tasks took, added up: how many (``tasks``), their wall
    seconds and CPU seconds where they ran (``seconds``, ``cpu_seconds``), and the CPU
    seconds of those that ran in this process (``cpu_here``: a caller that measures its
    own CPU time takes them out, not to count them twice)."""

    def __init__(self):
        self.tasks, self.seconds, self.cpu_seconds, self.cpu_here = 0, 0.0, 0.0, 0.0

    def add(self, wall: float, cpu: float, pid: int) -> None:
        self.tasks += 1
        self.seconds += wall
        self.cpu_seconds += cpu
        if pid == os.getpid():
            self.cpu_here += cpu

    def snapshot(self) -> dict:
        return {
            "tasks": self.tasks,
            "seconds": self.seconds,
            "cpu_seconds": self.cpu_seconds,
            "cpu_here": self.cpu_here,
        }


def _timed_call(job):
    """Worker: ``fn(item)`` of ``job = (fn, item)``, with what it took where it ran: its
    result, wall seconds, CPU seconds (this process's, its threads included) and pid."""
    fn, item = job
    wall, cpu = time.perf_counter(), time.process_time()
    result = fn(item)
    return result, time.perf_counter() - wall, time.process_time() - cpu, os.getpid()


class LocalExecutor:
    def __init__(self, workers: int = 1):
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.workers = int(workers)
        self._shared: dict = {}  # shared_files.shared_once's cache
        self.clock = TaskClock()

    #: the workers see this process's disk: a task may read and write the head's files
    shares_disk = True

    @property
    def threads_per_worker(self) -> int:
        """Cores each pool worker may use: the machine's, shared evenly."""
        return max(1, (os.cpu_count() or 1) // self.workers)

    def map_unordered(self, fn: Callable, items: Iterable) -> Iterator[tuple[object, object]]:
        items = list(items)
        if self.workers == 1 or len(items) <= 1:
            for item in items:
                result, *took = _timed_call((fn, item))
                self.clock.add(*took)
                yield item, result
            return
        # 'spawn' keeps workers free of whatever the parent imported (Drake, torch threads).
        # The workers are spawned by submit() below, from this thread: see _die_with_parent.
        deathsig = threading.current_thread() is threading.main_thread()
        pool = ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=mp.get_context("spawn"),
            initializer=_init_worker,
            initargs=(self.threads_per_worker, os.getpid(), deathsig),
        )
        finished = False
        try:
            futures = {pool.submit(_timed_call, (fn, item)): item for item in items}
            for future in as_completed(futures):
                result, *took = future.result()
                self.clock.add(*took)
                yield futures[future], result
            finished = True
        finally:
            if finished:
                pool.shutdown(wait=True)
            else:
                # Interrupted (Ctrl-C, SIGTERM, an error, or the caller stopped iterating):
                # drop the queued items and end the workers now, rather than waiting for
                # every item to run for nobody.
                workers = list(getattr(pool, "_processes", {}).values())
                pool.shutdown(wait=False, cancel_futures=True)
                for process in workers:
                    process.terminate()
                for process in workers:
                    process.join(timeout=5)

    def share(self, path):
        """A :class:`~.shared_files.SharedFile` of ``path`` for this pool's tasks: its path
        (the workers share this disk)."""
        from .shared_files import on_disk, shared_once

        return shared_once(self._shared, path, on_disk)

    def __repr__(self) -> str:
        return f"LocalExecutor(workers={self.workers})"


#: How often Ray runs a task again whose worker died before it finished.
RAY_TASK_RETRIES = 3
# How long a Ray address may take to accept a TCP connection before it is refused: a GCS
# on a reachable host answers in milliseconds; an address that drops packets would
# otherwise keep ray.init retrying for minutes.
RAY_PROBE_SECONDS = 3.0
# Ray's defaults: the GCS port of ``ray start --head`` and the port of a ``ray://`` client server.
_RAY_PORTS = {"": 6379, "ray": 10001}


def _host_port(address: str) -> tuple[str, int]:
    """``(host, port)`` of ``host:port``, ``[v6]:port`` or ``ray://host:port`` (Ray's default
    port when none is given); ValueError naming the address when it is neither."""
    from urllib.parse import urlsplit

    scheme = address.split("://", 1)[0] if "://" in address else ""
    try:
        parts = urlsplit(address if scheme else f"//{address}")
        host, port = parts.hostname, parts.port
    except ValueError:
        host = port = None
    if not host or scheme not in _RAY_PORTS:
        raise ValueError(
            f"--ray-address {address!r}: not an address; give 'auto', 'local', host:port or ray://host:port"
        )
    return host, port or _RAY_PORTS[scheme]


def probe_ray_address(address: str, timeout: float = RAY_PROBE_SECONDS) -> None:
    """Raise ValueError, within about ``timeout`` seconds (s), unless a Ray cluster may answer at
    ``address``: for ``auto``, Ray's own lookup of a cluster running on this machine (or
    ``$RAY_ADDRESS``) finds one; for ``host:port``, the host resolves and its port accepts
    a TCP connection. Without it ``ray.init`` retried an unreachable address for minutes,
    and ``auto`` with no cluster ended in a traceback."""
    import socket

    def refuse(why: str):
        return ValueError(f"--ray-address {address!r}: no Ray cluster answers there ({why})")

    target = address
    if address == "auto":
        from ray._private.services import canonicalize_bootstrap_address_or_die

        try:
            target = canonicalize_bootstrap_address_or_die("auto")
        except ConnectionError:
            raise refuse("none runs on this machine: start one with 'ray start --head', or use 'local'") from None
    host, port = _host_port(target)
    try:
        socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except OSError:
        raise refuse(f"the host name {host!r} does not resolve") from None
    try:
        socket.create_connection((host, port), timeout=timeout).close()
    except TimeoutError:
        raise refuse(f"{host}:{port} did not answer in {timeout:g} s") from None
    except OSError as err:
        raise refuse(f"{host}:{port}: {(err.strerror or str(err)).lower()}") from None


def _no_failure_signal_handler() -> None:
    """Ray's switch for the Abseil failure-signal handler of the process that calls
    ray.init, read when its core worker starts (``$RAY_DISABLE_FAILURE_SIGNAL_HANDLER`` sets
    it at import, for every process Ray starts; set here, it is this process's alone)."""
    try:
        from ray._private import ray_constants
    except ImportError:  # pragma: no cover - another Ray layout: interrupts.deferred undoes it after ray.init
        return
    ray_constants.RAY_DISABLE_FAILURE_SIGNAL_HANDLER = True


@contextlib.contextmanager
def _ray_keeps_the_sigterm_handler():
    """Within the block, ``ray.init`` leaves SIGTERM's handler as it is: it sets one that
    calls ``sys.exit`` at its start, through this function of Ray's."""
    try:
        from ray._private import utils
    except ImportError:  # pragma: no cover - another Ray layout
        yield
        return
    original = utils.set_sigterm_handler
    utils.set_sigterm_handler = lambda handler: None
    try:
        yield
    finally:
        utils.set_sigterm_handler = original


class RayExecutor:
    def __init__(self, address: str = "auto", num_cpus: int | None = None):
        from . import interrupts

        if address not in ("local", "auto"):
            probe_ray_address(address)  # first: a wrong address is refused with or without Ray
        try:
            import ray
        except ImportError:  # pragma: no cover - depends on the environment
            raise ValueError("--ray-address needs Ray: pip install 'pile-drake[ray]'") from None
        self.ray = ray
        if not ray.is_initialized():
            if address == "auto":
                probe_ray_address(address)
            # With "local", an interrupt waits for ray.init to finish (a few seconds): cut in
            # its middle, it left Ray's half-started processes running (joining a cluster
            # starts none here, and may wait long on a slow one: it stays interruptible).
            # And ray.init replaces this
            # process's SIGTERM handler twice: in Python, at its start, with one that
            # exits at once (kept from doing so here), and near its end, in its C++ core,
            # with Abseil's failure handler, which aborts (exit 134, nothing written; not
            # installed in this process, Ray's workers keep theirs).
            _no_failure_signal_handler()
            starting = interrupts.deferred() if address == "local" else contextlib.nullcontext()
            with starting, _ray_keeps_the_sigterm_handler():
                try:
                    if address == "local":
                        # Loopback only: a local instance needs no other interface.
                        ray.init(
                            num_cpus=num_cpus,
                            include_dashboard=False,
                            log_to_driver=False,
                            _node_ip_address="127.0.0.1",
                        )
                    else:
                        ray.init(address=address, log_to_driver=False)
                except ConnectionError as err:  # something answered the probe, but not Ray's GCS
                    raise ValueError(f"--ray-address {address!r}: no Ray cluster answers there ({err})") from None
        self.address = address
        self._shared: dict = {}
        self.clock = TaskClock()

    #: a worker may be on another node: what a task reads goes with it, what it makes comes back
    shares_disk = False
    #: a task of one CPU computes on one thread (Ray sets OMP_NUM_THREADS=1 in its workers)
    threads_per_worker = 1

    def map_unordered(self, fn: Callable, items: Iterable) -> Iterator[tuple[object, object]]:
        ray = self.ray
        # A worker that dies (a node lost, a process killed) loses only its task, which Ray
        # runs again, a bounded number of times; a task's own exception is not retried.
        remote = ray.remote(max_retries=RAY_TASK_RETRIES)(_timed_call)
        pending = {remote.remote((fn, item)): item for item in items}
        # Stopped part-way (an interrupt, an error), the tasks left are not cancelled one by
        # one: ray.cancel of a task finishing that moment failed a check in Ray's core and
        # ended the program (exit 1, nothing written); they end with this driver, whose
        # job Ray ends when it disconnects.
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            ref = done[0]
            item = pending.pop(ref)
            result, *took = ray.get(ref)
            self.clock.add(*took)
            yield item, result

    def share(self, path):
        """A :class:`~.shared_files.SharedFile` of ``path`` for this executor's tasks: its
        bytes, put once in Ray's object store (a worker on another node does not see this
        disk); the same file shared again is the same object."""
        from .shared_files import by_value, shared_once

        return shared_once(self._shared, path, lambda p: by_value(p, self.ray.put))

    @property
    def workers(self) -> int:
        return int(self.ray.cluster_resources().get("CPU", 1))

    def __repr__(self) -> str:
        return f"RayExecutor(address={self.address!r})"


def make_executor(workers: int = 1, ray_address: str | None = None, num_cpus: int | None = None):
    """The local pool by default; Ray when ``ray_address`` is given."""
    if ray_address:
        return RayExecutor(ray_address, num_cpus=num_cpus or (workers if workers > 1 else None))
    return LocalExecutor(workers)


def map_unordered(fn: Callable, items: Iterable, workers: int = 1, executor=None) -> Iterator[tuple[object, object]]:
    """Yield ``(item, fn(item))`` for every item, in completion order, on ``executor``
    (default: a :class:`LocalExecutor` of ``workers``)."""
    executor = executor or LocalExecutor(workers)
    yield from executor.map_unordered(fn, items)


def map_with_progress(
    fn: Callable, items: Iterable, executor=None, desc: str = "", progress: bool = True, unit: str = "run"
) -> Iterator[tuple[object, object]]:
    """:func:`map_unordered` with a tqdm bar counting finished items."""
    from tqdm import tqdm

    items = list(items)
    with tqdm(total=len(items), desc=desc, unit=unit, disable=not progress) as bar:
        for item, result in map_unordered(fn, items, executor=executor):
            bar.update(1)
            yield item, result
