"""Running many independent chunks of work in parallel, with progress and cancellation.

Used by the stability maps, the robustness maps and the rough-ground experiments: a process
pool by default (one worker per core; forked when the caller runs one thread, forkserver
otherwise), any `concurrent.futures.Executor`, or a `dask.distributed.Client`.
`progress(done, total)` is called from the calling thread as results arrive; when
`cancel.is_set()` becomes true, pending chunks are cancelled and `MapCancelled` is raised.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import queue
import signal
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any


class MapCancelled(Exception):
    """Raised when the `cancel` event of a map or experiment was set; pending work is cancelled."""


def pool_context() -> multiprocessing.context.BaseContext:
    """fork when this process runs a single thread (fast: workers inherit the compiled code);
    forkserver when other threads run (forking them is unsafe); spawn where fork is missing."""
    methods = multiprocessing.get_all_start_methods()
    if "fork" in methods and threading.active_count() == 1:
        return multiprocessing.get_context("fork")
    if "forkserver" in methods:
        return multiprocessing.get_context("forkserver")
    return multiprocessing.get_context("spawn")


def worker_init() -> None:
    """Pool workers ignore Ctrl-C: the calling process cancels them."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def is_dask_client(executor: Any) -> bool:
    return type(executor).__module__.startswith("distributed") and hasattr(executor, "gather")


def check_options(workers: Any, progress: Any, cancel: Any) -> None:
    """ValueError naming the option if workers / progress / cancel are not usable."""
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):  # fmt: skip
        raise ValueError(f"workers = {workers!r} is out of range: need an integer >= 1")
    if progress is not None and not callable(progress):
        raise ValueError("progress must be callable(done_cells, total_cells) or None")
    if cancel is not None and not hasattr(cancel, "is_set"):
        raise ValueError("cancel must have is_set() (e.g. a threading.Event) or be None")


def run_chunks(
    task: Callable[[Any], Any],
    chunks: Sequence[Any],
    *,
    executor: Any = None,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    cancel: Any = None,
    on_result: Callable[[Any], None],
    size: Callable[[Any], int] = len,
    warm_up: Callable[[], Any] | None = None,
    what: str = "map",
    in_process: bool = False,
) -> None:
    """Run `task(chunk)` for every chunk (task and chunks picklable) and pass each result to
    `on_result` in the calling thread. progress(done, total) counts `size(chunk)` units.

    in_process (without an executor): run the chunks in this process, in order."""
    check_options(workers, progress, cancel)
    total = sum(size(c) for c in chunks)

    def cancelled() -> bool:
        return cancel is not None and cancel.is_set()

    if progress is not None:
        progress(0, total)
    done_units = 0
    if executor is None and in_process:
        for chunk in chunks:
            if cancelled():
                raise MapCancelled(f"{what} cancelled")
            on_result(task(chunk))
            done_units += size(chunk)
            if progress is not None:
                progress(done_units, total)
        return
    own = executor is None
    if own:
        n_workers = workers or os.cpu_count() or 1
        n_workers = max(1, min(int(n_workers), len(chunks)))
        context = pool_context()
        if context.get_start_method() == "fork" and warm_up is not None:
            warm_up()  # compile (or load) the kernels once; the workers inherit them
        executor = cf.ProcessPoolExecutor(
            max_workers=n_workers, mp_context=context, initializer=worker_init
        )
    try:
        if is_dask_client(executor):
            futures = {executor.submit(task, c, pure=False): size(c) for c in chunks}
            pending = list(futures)
            while pending:
                if cancelled():
                    executor.cancel(pending)
                    raise MapCancelled(f"{what} cancelled")
                finished = [fut for fut in pending if fut.done()]
                if not finished:
                    time.sleep(0.02)
                    continue
                for fut in finished:
                    pending.remove(fut)
                    on_result(fut.result())
                    done_units += futures[fut]
                    if progress is not None:
                        progress(done_units, total)
        else:
            # each future reports to one queue when done: O(1) per result (cf.wait installs a
            # waiter on every pending future at every call)
            finished: queue.SimpleQueue = queue.SimpleQueue()
            futures = {}
            for c in chunks:
                fut = executor.submit(task, c)
                futures[fut] = size(c)
                fut.add_done_callback(finished.put)
            left = len(futures)
            while left:
                if cancelled():
                    for fut in futures:
                        fut.cancel()
                    raise MapCancelled(f"{what} cancelled")
                try:
                    fut = finished.get(timeout=0.1)
                except queue.Empty:
                    continue
                left -= 1
                on_result(fut.result())
                done_units += futures[fut]
                if progress is not None:
                    progress(done_units, total)
    finally:
        if own:
            executor.shutdown(wait=True, cancel_futures=True)
