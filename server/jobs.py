"""Stability-map jobs: each runs `walker_core.stability_map` (or `stability_map_energy`) in a
background thread that farms the grid cells out to a shared process pool, so neither the event
loop nor the GIL of the server process does the work.

A job's id is a hash of its request, so identical requests share one job and reuse its result.
At most `max_active` jobs are queued or running at once; finished ones are kept (LRU) up to
`max_finished`. Jobs live in the memory of one server process.
"""

from __future__ import annotations

import contextlib
import hashlib
import multiprocessing
import os
import threading
from collections import OrderedDict
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Any

from . import limits as L
from .schemas import StabilityMapRequest

ACTIVE = ("queued", "running")


class TooManyJobs(Exception):
    """More than `max_active` map jobs would be running."""


def _lower_priority() -> None:  # process-pool initializer: the API answers first
    with contextlib.suppress(OSError):
        os.nice(10)


def job_id(request: StabilityMapRequest) -> str:
    """Stable id of a request (same fields, same values -> same id)."""
    text = request.model_dump_json(exclude_none=True)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


@dataclass
class Job:
    id: str
    request: StabilityMapRequest
    total: int
    status: str = "queued"  # queued | running | finished | cancelled | failed
    done: int = 0
    error: str | None = None
    result: dict[str, Any] | None = None
    cancel: threading.Event = field(default_factory=threading.Event)

    def view(self, include_result: bool = True) -> dict[str, Any]:
        """The MapJob response body."""
        return {
            "id": self.id,
            "status": self.status,
            "done": self.done,
            "total": self.total,
            "request": self.request.model_dump(exclude_none=True),
            "error": self.error,
            "result": self.result if include_result else None,
        }


def run_map(request: StabilityMapRequest, executor: Executor, progress, cancel) -> dict[str, Any]:
    """Compute one map with walker_core; returns `StabilityMap.to_dict()`."""
    import walker_core

    base = walker_core.WalkerParams(**request.base_params())
    angles = request.touchdown_angles.values()
    if request.kind == "angle_stiffness":
        result = walker_core.stability_map(
            request.energy, angles, request.stiffnesses.values(), base_params=base,
            executor=executor, progress=progress, cancel=cancel,
        )  # fmt: skip
    else:
        result = walker_core.stability_map_energy(
            request.stiffness, angles, request.energies.values(), base_params=base,
            executor=executor, progress=progress, cancel=cancel,
        )  # fmt: skip
    return result.to_dict()


class MapJobs:
    """The job table and the process pool (created on the first job)."""

    def __init__(
        self,
        workers: int = L.MAP_WORKERS,
        max_active: int = L.MAX_MAP_JOBS,
        max_finished: int = L.MAX_FINISHED_MAPS,
        runner=run_map,
    ) -> None:
        self.workers = workers
        self.max_active = max_active
        self.max_finished = max_finished
        self._runner = runner
        self._jobs: OrderedDict[str, Job] = OrderedDict()
        self._lock = threading.Lock()
        self._executor: ProcessPoolExecutor | None = None
        self._threads: list[threading.Thread] = []

    def _pool(self) -> ProcessPoolExecutor:
        if self._executor is None:
            self._executor = ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=multiprocessing.get_context("spawn"),
                initializer=_lower_priority,
            )
        return self._executor

    def submit(self, request: StabilityMapRequest) -> tuple[Job, bool]:
        """The job for `request` and whether it was newly started (False: reused)."""
        jid = job_id(request)
        with self._lock:
            job = self._jobs.get(jid)
            if job is not None and job.status in ("finished", *ACTIVE):
                self._jobs.move_to_end(jid)
                return job, False
            active = sum(j.status in ACTIVE for j in self._jobs.values())
            if active >= self.max_active:
                raise TooManyJobs(
                    f"{active} stability maps are already being computed; at most "
                    f"{self.max_active} at once: wait for one to finish or DELETE one"
                )
            total = request.touchdown_angles.num * (
                request.stiffnesses.num if request.kind == "angle_stiffness"
                else request.energies.num
            )  # fmt: skip
            job = Job(jid, request, total)
            self._jobs[jid] = job
            self._jobs.move_to_end(jid)
            self._prune()
            executor = self._pool()
        thread = threading.Thread(target=self._run, args=(job, executor), daemon=True,
                                  name=f"map-{jid}")  # fmt: skip
        self._threads = [t for t in self._threads if t.is_alive()] + [thread]
        thread.start()
        return job, True

    def _run(self, job: Job, executor: Executor) -> None:
        if job.cancel.is_set():
            return
        job.status = "running"

        def progress(done: int, total: int) -> None:
            job.done, job.total = int(done), int(total)

        try:
            result = self._runner(job.request, executor, progress, job.cancel)
        except Exception as exc:  # MapCancelled, a broken pool, or a bug: reported, not raised
            if job.cancel.is_set():
                job.status = "cancelled"
            else:
                job.status = "failed"
                job.error = f"{type(exc).__name__}: {exc}"
            return
        if job.cancel.is_set():
            job.status = "cancelled"
            return
        job.result = result
        job.done = job.total
        job.status = "finished"

    def _prune(self) -> None:
        done = [j for j in self._jobs.values() if j.status not in ACTIVE]
        for j in done[: max(0, len(done) - self.max_finished)]:
            del self._jobs[j.id]

    def get(self, jid: str) -> Job | None:
        with self._lock:
            return self._jobs.get(jid)

    def cancel(self, jid: str) -> Job | None:
        with self._lock:
            job = self._jobs.get(jid)
            if job is not None and job.status in ACTIVE:
                job.cancel.set()
                job.status = "cancelled"
            return job

    def shutdown(self) -> None:
        """Cancel every running job and stop the pool."""
        with self._lock:
            for job in self._jobs.values():
                if job.status in ACTIVE:
                    job.cancel.set()
                    job.status = "cancelled"
        for t in self._threads:
            t.join(timeout=5.0)
        if self._executor is not None:
            self._executor.shutdown(wait=True, cancel_futures=True)
            self._executor = None
