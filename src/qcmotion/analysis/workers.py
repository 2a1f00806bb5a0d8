"""Running independent tasks on local worker processes or a Dask cluster; local workers
die with their parent.

A local worker asks the kernel (Linux ``prctl(PR_SET_PDEATHSIG, SIGKILL)``) to be killed
when the process that started it dies, and runs a watchdog thread that exits when its
parent process id changes (every platform). So a ``SIGKILL`` of a ``qcm sweep`` or ``qcm
reproduce`` driver leaves no orphaned worker computing (or writing) on. Each local worker
runs one Numba thread (``NUMBA_NUM_THREADS=1`` unless set): the processes are the
parallelism.

Results are yielded in the calling thread only (no callback runs on an executor or
progress thread). Workers are spawned with SIGINT ignored: a terminal's Ctrl-C reaches the
driver alone, which kills its workers and ends with one ``KeyboardInterrupt``.

Example:
    >>> sorted(run_tasks(pow, [(2, 3), (3, 2)], workers=1))
    [(0, 8), (1, 9)]
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence

__all__ = ["run_tasks", "die_with_parent"]

_PR_SET_PDEATHSIG = 1


def _watch_parent(parent: int) -> None:
    while True:
        if os.getppid() != parent:
            os._exit(1)
        time.sleep(0.5)


def die_with_parent(parent: int) -> None:
    """Make this process exit when process ``parent`` (its parent) dies.

    Arguments:
        parent: the parent's pid as the parent saw it (if it already died, exit now).
    """
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:  # the parent died before the request took effect
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True,
                     name="qcm-parent-watchdog").start()


def _worker_init(parent: int) -> None:
    """Initializer of a local worker: one Numba thread, dies with ``parent``."""
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    die_with_parent(parent)


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """Ignore SIGINT while workers are spawned: they inherit the disposition, so a
    terminal's Ctrl-C (sent to the whole process group) reaches only the driver, which
    stops them (no traceback from every worker)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def _kill(pool) -> None:
    for proc in list(getattr(pool, "_processes", {}).values()):
        with contextlib.suppress(OSError, AttributeError):
            proc.kill()


def _local(fn, tasks, workers) -> Iterator[tuple[int, object]]:
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    pool = ProcessPoolExecutor(min(workers, len(tasks)), mp_context=mp.get_context("spawn"),
                               initializer=_worker_init, initargs=(os.getpid(),))
    try:
        with _sigint_ignored():  # workers are spawned by submit()
            futs = {pool.submit(fn, *args): i for i, args in enumerate(tasks)}
        pending = set(futs)
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                yield futs[fut], fut.result()
    except BaseException:  # interrupted, failed or abandoned: stop the workers now
        _kill(pool)
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _dask(fn, tasks, client) -> Iterator[tuple[int, object]]:
    from distributed import as_completed

    futs = {client.submit(fn, *args, pure=False): i for i, args in enumerate(tasks)}
    try:
        for fut in as_completed(list(futs)):
            yield futs[fut], fut.result()
    except BaseException:
        client.cancel(list(futs))
        raise


def run_tasks(fn: Callable, tasks: Sequence[tuple], workers: int = 1,
              client=None) -> Iterator[tuple[int, object]]:
    """Yield ``(index, fn(*tasks[index]))`` as tasks finish (any order). Close the
    generator (``contextlib.closing``) when leaving early: that kills the local workers.

    Arguments:
        fn: a picklable module-level function.
        tasks: argument tuples.
        workers: local processes (1, or a single task: this process).
        client: a ``distributed.Client`` (then ``workers`` is ignored).
    """
    if client is not None:
        yield from _dask(fn, tasks, client)
    elif workers == 1 or len(tasks) <= 1:
        for i, args in enumerate(tasks):
            yield i, fn(*args)
    else:
        yield from _local(fn, tasks, workers)
