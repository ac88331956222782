"""One function over many inputs: in this process, in a local process pool, or on Dask.

Every batch command (``import``, ``segment``, ``classify``, ``track``,
``evaluate``, ...) composes the same call::

    for result in map_inputs(task, items, Workers(jobs=2)):
        ...

:class:`Workers` says where the work runs (``--jobs N`` local processes, or
``--scheduler tcp://host:port``, a running Dask distributed scheduler) and
:func:`map_inputs` runs ``task(item)`` (or ``task(item, shared)``) for every
item and yields the results **in input order**, whatever order they finish in,
so a parallel run prints exactly what ``--jobs 1`` prints.

How it behaves
--------------
- ``jobs=1`` and no scheduler runs in this process, one item after the
  other: nothing is pickled, nothing is started.
- Local pools start their workers fresh, from a fork server (Linux, macOS)
  or by ``spawn`` (Windows), never by forking the caller: ``task`` must be a
  module-level function and items and results picklable. ``shared`` (a model, the sessions of a
  cross-validation) is sent once to each worker process, not once per item.
- At most ``window`` items are in flight (submitted and not yet yielded), so
  memory stays bounded by the window, not by the number of inputs: with
  10,000 sessions only a few are ever loaded at once.
- The first item that raises stops the run: pending items are cancelled, the
  workers are stopped and the exception is raised in the caller with its
  original type and message (the project's exceptions build their message in
  ``__init__`` and cannot be rebuilt by ``pickle`` as they are; see
  :func:`_portable`). Ctrl-C stops the workers the same way.
- On Dask, ``shared`` is scattered to every worker once; the workers read the
  inputs from the paths they are given, so the paths must be ones the workers
  share (give absolute paths; see :meth:`Workers.worker_path`). ``distributed`` is the
  optional extra ``prehension[cluster]``.
"""

from __future__ import annotations

import contextlib
import copyreg
import enum
import os
import re
from collections import deque
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from itertools import islice
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from prehension.exit_codes import TERMINATED_EXIT

if TYPE_CHECKING:
    import multiprocessing.context
    import multiprocessing.process
    from concurrent.futures import Future, ProcessPoolExecutor

# multiprocessing and concurrent.futures are imported by the local pool that
# uses them: a run in this process (--jobs 1, the default) does not pay for
# them (10-15 ms of every command's start-up)

T = TypeVar("T")
R = TypeVar("R")

#: Items in flight per worker: enough to keep every worker busy while the
#: caller handles the results in order, few enough to bound memory.
ITEMS_PER_WORKER = 2
#: Seconds to wait for a Dask scheduler to answer before giving up.
CONNECT_TIMEOUT_S = 10
#: What ``--scheduler`` accepts: a Dask scheduler's TCP address.
_ADDRESS = re.compile(r"tcp://[^\s:/]+:\d{1,5}")


class _Missing(enum.Enum):
    """Marks "no shared argument" (None is a valid one); pickles as itself."""

    NOTHING = 0


_NOTHING: Any = _Missing.NOTHING


class SchedulerError(ConnectionError):
    """The Dask scheduler cannot be used: unreachable, or ``distributed`` is not installed."""


def cpu_count() -> int:
    """The cores this process may run on (``--jobs 0``)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # macOS, Windows
        return os.cpu_count() or 1


@dataclass(frozen=True)
class Workers:
    """Where a batch runs: ``jobs`` local processes, or the Dask ``scheduler``.

    Attributes
    ----------
    jobs : int
        Local worker processes; 0 means one per core, 1 runs in this process.
    scheduler : str or None
        Address ``tcp://host:port`` of a running Dask distributed scheduler;
        when given, ``jobs`` is ignored.
    """

    jobs: int = 1
    scheduler: str | None = None

    def __post_init__(self) -> None:
        check_jobs(self.jobs)
        if self.scheduler is not None:
            check_scheduler(self.scheduler)

    @property
    def processes(self) -> int:
        """Local worker processes (``jobs``, with 0 resolved to the core count)."""
        return self.jobs or cpu_count()

    @property
    def in_process(self) -> bool:
        """Whether the work runs in this process, one item after the other."""
        return self.scheduler is None and self.processes == 1

    def worker_path(self, path: str | os.PathLike[str]) -> Path:
        """``path`` as the workers must see it: absolute on a Dask cluster (its
        workers run in folders of their own), as given otherwise."""
        return Path(path).absolute() if self.scheduler is not None else Path(path)

    def __str__(self) -> str:
        return self.scheduler or f"{self.processes} local process(es)"


def check_jobs(jobs: int) -> int:
    """``jobs`` as a number of processes to ask for (0: all cores).

    Raises
    ------
    ValueError
        For a negative number or a non-integer.
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 0:
        raise ValueError(f"jobs: expected 0 (all cores) or a positive integer, got {jobs!r}")
    return jobs


def check_scheduler(address: str) -> str:
    """``address`` if it is a Dask scheduler address ``tcp://host:port``.

    Raises
    ------
    ValueError
        For anything else (``localhost:8786`` without the scheme, a path, ...).
    """
    if not isinstance(address, str) or not _ADDRESS.fullmatch(address):
        raise ValueError(f"scheduler: expected an address tcp://HOST:PORT "
                         f"(e.g. tcp://127.0.0.1:8786), got {address!r}")
    return address


def map_inputs(
    task: Callable[..., R],
    items: Iterable[T],
    workers: Workers = Workers(),
    *,
    shared: Any = _NOTHING,
    window: int | None = None,
    preload: Sequence[str] = (),
) -> Iterator[R]:
    """``task(item)`` (or ``task(item, shared)``) for each item, yielded in input order.

    Parameters
    ----------
    task : callable
        A module-level function (local pools and Dask pickle it by name).
    items : iterable
        Consumed lazily: only ``window`` items are taken ahead of the caller.
    workers : Workers
    shared : object, optional
        Passed as the second argument of every call; sent once per worker.
    window : int, optional
        Items in flight at most; default :data:`ITEMS_PER_WORKER` per worker.
    preload : sequence of str
        Modules the tasks import (besides ``task``'s own): a local pool imports
        them once, in the process its workers are forked from (see
        :func:`_pool_context`), instead of once in every worker.

    Yields
    ------
    The results, in the order of ``items``.

    Raises
    ------
    Exception
        The first exception a task raised (the rest of the work is cancelled).
    SchedulerError
        ``workers.scheduler`` cannot be reached or ``distributed`` is missing.
    """
    if workers.scheduler is not None:
        return _dask_map(task, items, workers.scheduler, shared, window)
    processes = workers.processes
    if isinstance(items, list | tuple):
        processes = min(processes, len(items))
    if processes <= 1:
        return _serial_map(task, items, shared)
    return _pool_map(task, items, processes, shared, window or ITEMS_PER_WORKER * processes,
                     (task.__module__, *preload))


def _serial_map(task: Callable[..., R], items: Iterable[T], shared: Any) -> Iterator[R]:
    for item in items:
        yield task(item) if shared is _NOTHING else task(item, shared)


# ---------------------------------------------------------------- worker side
#: The ``shared`` argument of this worker process (set once by :func:`_start_worker`).
_worker_shared: Any = _NOTHING


def _start_worker(shared: Any) -> None:
    """Initialise a pool process: keep ``shared``; leave Ctrl-C to the parent.

    The terminal sends SIGINT to the whole process group; the parent stops the
    workers itself (:func:`_stop`), so a worker ignores it rather than print a
    traceback of its own (it is already ignored when the process was started
    from the main thread, see :func:`_interrupts_held`).
    """
    import signal

    global _worker_shared
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _on_stop)
    _worker_shared = shared
    _one_thread_each()


class _TaskStopped(BaseException):
    """The parent stopped the pool (:func:`_stop`) while this worker ran a task."""


#: Whether this worker is inside a task now, and whether the parent asked it to stop.
_in_task = False
_stop_asked = False


def _on_stop(signum: int, frame: Any) -> None:
    """SIGTERM in a worker: end the task in progress (its ``finally`` blocks run), but
    never the process while the pool's machinery sends a result.

    A worker killed half-way through writing its result to the pool's pipe left
    the parent's reader waiting for the rest of the message for ever, and the
    interpreter waits for that reader at exit: a Ctrl-C of ``import --jobs 2``
    hung. Stopped this way the worker finishes the message, finds no more work
    (the pool is shut down) and ends; and if no word of that comes (the parent
    is gone: it and the group were signalled together), it ends itself after
    :data:`ORPHAN_GRACE_S`, since it holds the work queue's writing end too
    and would otherwise wait on it for ever.
    """
    global _stop_asked
    first = not _stop_asked
    _stop_asked = True
    if first:
        import threading

        timer = threading.Timer(ORPHAN_GRACE_S, os._exit, args=(TERMINATED_EXIT,))
        timer.daemon = True  # a worker told to leave does not wait for it
        timer.start()
    if _in_task and first:  # once: a second SIGTERM must not cut the task's clean-up short
        raise _TaskStopped()


def _one_thread_each() -> None:
    """One compute thread per worker: the pool has a process per core already, and
    OpenCV's own thread pool (one thread per core by default) would make each
    worker compete with the others for the same cores."""
    import sys

    cv2 = sys.modules.get("cv2")
    if cv2 is not None:
        cv2.setNumThreads(1)


def _pool_task(task: Callable[..., R], item: T) -> R:
    global _in_task
    if _stop_asked:
        raise _TaskStopped()
    _in_task = True
    try:
        return _call(task, item, _worker_shared)
    finally:
        _in_task = False


def _call(task: Callable[..., R], item: T, shared: Any) -> R:
    """Run one task in a worker; make its exception travel back intact."""
    try:
        return task(item) if shared is _NOTHING else task(item, shared)
    except Exception as exc:
        _portable(exc)
        raise


def _portable(exc: BaseException) -> None:
    """Let ``pickle`` rebuild ``exc`` (and what it wraps) with its type, message and attributes.

    ``pickle`` rebuilds an exception as ``type(exc)(*exc.args)``; an exception
    whose ``__init__`` takes other arguments than its message (``LogParseError(path,
    line, expected, found)``) then fails to unpickle in the parent. Registering
    :func:`_reduce_exception` for its type in this worker sends the finished
    message and the attributes instead.
    """
    seen: set[int] = set()
    current: BaseException | None = exc
    while current is not None and id(current) not in seen:
        seen.add(id(current))
        kind = type(current)
        if kind.__init__ is not BaseException.__init__ and kind.__module__ != "builtins":
            copyreg.pickle(kind, _reduce_exception)
        current = current.__cause__ or current.__context__


def _reduce_exception(exc: BaseException) -> tuple[Any, ...]:
    return _rebuild_exception, (type(exc), exc.args, dict(vars(exc)))


def _rebuild_exception(kind: type[BaseException], args: tuple[Any, ...],
                       state: dict[str, Any]) -> BaseException:
    exc = kind.__new__(kind, *args)
    exc.args = args
    vars(exc).update(state)
    return exc


# ------------------------------------------------------------------ local pool
def _pool_context(preload: Sequence[str]) -> multiprocessing.context.BaseContext:
    """How the pool's processes start: ``forkserver`` where there is one, else ``spawn``.

    Both start workers without the caller's state (no fork of a process that
    may hold threads, e.g. OpenCV's), so tasks are the same module-level
    functions either way. The fork server is one fresh process that imports
    the main module and ``preload`` once; each worker is then a fork of it and
    starts without importing numpy, OpenCV or SciPy again (about a second of
    CPU per worker under spawn). The server lives as long as this process, so
    later pools start faster still; its preload list is the first pool's.
    """
    import multiprocessing

    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(["__main__", *preload])
    return context


#: Seconds a stopped worker is given to end its task before it is killed (:func:`_stop`).
STOP_GRACE_S = 10.0
#: Seconds after its SIGTERM a worker that was not told to leave ends itself (:func:`_on_stop`).
ORPHAN_GRACE_S = 5.0


#: Thread-count variables of the BLAS and OpenMP libraries numpy may be built with,
#: and OpenCV's (a worker that imports cv2 after it started gets one thread too,
#: and so tracks without decoding ahead: tracking.video). They are read when the
#: library loads, so they must be in a worker's
#: environment before it imports numpy: the fork server is started afterwards.
THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
                    "OPENCV_FOR_THREADS_NUM")


def _pool_map(task: Callable[..., R], items: Iterable[T], processes: int, shared: Any,
              window: int, preload: Sequence[str]) -> Iterator[R]:
    # One BLAS thread per worker, as for OpenCV (_one_thread_each): on 2 cores,
    # evaluate --jobs 1 already kept both cores busy through OpenBLAS, and two
    # workers with two BLAS threads each took 43.9 s of CPU for 32.9 s of work,
    # 0.78x the wall time of --jobs 1 (bench_parallel, idle machine). A value
    # the user set is kept.
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    for name in THREAD_VARIABLES:
        os.environ.setdefault(name, "1")
    context = _pool_context(preload)
    before = set(multiprocessing.active_children())
    pool = ProcessPoolExecutor(processes, mp_context=context, initializer=_start_worker,
                               initargs=(shared,))
    pending: deque[Future[R]] = deque()
    finished = False
    try:
        source = iter(items)
        # the first submissions start the processes: they inherit an ignored SIGINT
        with _interrupts_held():
            pending.extend(pool.submit(_pool_task, task, item)
                           for item in islice(source, window))
        while pending:
            try:
                result = pending.popleft().result()
            except _TaskStopped:
                # the workers were sent SIGTERM from outside (a kill of the
                # process group): the run is stopped, as by Ctrl-C
                raise KeyboardInterrupt from None
            pending.extend(pool.submit(_pool_task, task, item) for item in islice(source, 1))
            yield result
        finished = True
    finally:
        if finished:
            pool.shutdown(wait=True)
        else:
            _stop(pool, pending, before)


@contextlib.contextmanager
def _interrupts_held() -> Iterator[None]:
    """SIGINT held back while worker processes are started, so that they start
    without it (a Ctrl-C while a worker still imports would print its traceback),
    and acted on once they have: a Ctrl-C then stops the run (:func:`_stop`)
    rather than being lost, or raised half-way through starting a process.

    The signal is *blocked* in this thread: a blocked signal stays pending and a
    process started meanwhile inherits the mask (across ``exec`` too), which is
    how :mod:`multiprocessing.resource_tracker` starts its own process. Another
    thread that does not block it (a decoder's) may still take it: the handler
    meanwhile only notes it. Ignoring it instead, as before, threw a Ctrl-C
    pressed in those first tenths of a second away: an ``--overwrite`` run went
    on, replaced every file and exited 0. Where there is no signal mask
    (Windows) it is ignored, as before.
    """
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    if not hasattr(signal, "pthread_sigmask"):
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            yield
        finally:
            signal.signal(signal.SIGINT, previous)
        return
    noted: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: noted.append(signum))
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})  # a pending one is noted now
        signal.signal(signal.SIGINT, previous)
    if noted and previous is not signal.SIG_IGN:
        raise KeyboardInterrupt  # what the command's own handler does with a Ctrl-C


def _stop(pool: ProcessPoolExecutor, pending: deque[Future[Any]],
          before: set[multiprocessing.process.BaseProcess]) -> None:
    """Cancel what is pending and end the pool's processes now (an error or Ctrl-C).

    A task already running would otherwise be waited for; its result is not
    wanted. The pool's processes are the children started since ``before``.
    """
    import multiprocessing

    for future in pending:
        future.cancel()
    pool.shutdown(wait=False, cancel_futures=True)
    started = [p for p in multiprocessing.active_children() if p not in before]
    for process in started:
        process.terminate()  # SIGTERM: the worker ends its task and then itself (_on_stop)
    for process in started:
        process.join(STOP_GRACE_S)
    stuck = [p for p in started if p.is_alive()]
    for process in stuck:  # a task deep in one C call: no clean way left
        process.kill()
    for process in stuck:
        process.join()
    if not stuck:
        pool.shutdown(wait=True)


# ------------------------------------------------------------------------ Dask
def _dask_map(task: Callable[..., R], items: Iterable[T], address: str, shared: Any,
              window: int | None) -> Iterator[R]:
    try:
        from distributed import Client
    except ImportError as exc:
        raise SchedulerError(
            f"--scheduler {address}: Dask distributed is not installed; expected "
            "pip install 'prehension[cluster]'") from exc
    try:
        client = Client(address, timeout=f"{CONNECT_TIMEOUT_S}s", set_as_default=False)
    except OSError as exc:
        raise SchedulerError(f"{address}: no Dask scheduler answered within "
                             f"{CONNECT_TIMEOUT_S} s ({exc})") from None
    return _dask_results(client, task, items, shared, window)


def _dask_results(client: Any, task: Callable[..., R], items: Iterable[T], shared: Any,
                  window: int | None) -> Iterator[R]:
    pending: deque[Any] = deque()
    with client:
        remote_shared = shared if shared is _NOTHING else client.scatter(shared, broadcast=True)
        threads = sum(client.nthreads().values()) or 1
        ahead = window or ITEMS_PER_WORKER * threads
        source = iter(items)

        def submit(item: T) -> Any:
            return client.submit(_call, task, item, remote_shared, pure=False)

        try:
            pending.extend(submit(item) for item in islice(source, ahead))
            while pending:
                result = pending.popleft().result()
                pending.extend(submit(item) for item in islice(source, 1))
                yield result
        finally:
            if pending:
                with contextlib.suppress(Exception):
                    client.cancel(list(pending))


__all__ = ["SchedulerError", "Workers", "check_jobs", "check_scheduler",
           "cpu_count", "map_inputs"]
