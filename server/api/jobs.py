"""Stability-map jobs: each runs `walker_core.stability_map` (or `stability_map_energy`) in a
background thread that farms the grid cells out to a shared process pool, so neither the event
loop nor the GIL of the server process does the work.

A job's id is a hash of its request, so identical requests share one job and reuse its result.
At most `max_active` jobs are queued or running at once; finished ones are kept (LRU) up to
`max_finished`. Jobs live in the memory of the server process that runs them; with
`shared_dir` (set by `walker serve --workers N > 1`) every worker also mirrors its jobs' state
to `<id>.json` there, so any worker can report progress, return the result, or cancel a job
(through a `<id>.cancel` marker file) that another worker runs.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import multiprocessing
import os
import threading
import time
from collections import OrderedDict
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import limits as L
from .encoding import dumps
from .schemas import StabilityMapRequest

ACTIVE = ("queued", "running")
SHARED_DIR_ENV = "WALKER_MAP_JOBS_DIR"
_WRITE_INTERVAL = 0.25  # s between progress writes to the shared directory


class TooManyJobs(Exception):
    """More than `max_active` map jobs would be running."""


def _lower_priority() -> None:  # process-pool initializer: the API answers first
    with contextlib.suppress(OSError):
        os.nice(10)


def _warm_worker() -> None:
    """Import walker_core and load its gait kernels in a pool process."""
    import walker_core

    walker_core.find_gaits(walker_core.WalkerParams())


def job_id(request: StabilityMapRequest) -> str:
    """Stable id of a request (same fields, same values -> same id)."""
    text = request.model_dump_json(exclude_none=True)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


class _Cancel:
    """cancel.is_set() for walker_core: this process's event, or another worker's marker file."""

    def __init__(self, marker: Path | None) -> None:
        self.event = threading.Event()
        self.marker = marker

    def set(self) -> None:
        self.event.set()

    def is_set(self) -> bool:
        if not self.event.is_set() and self.marker is not None and self.marker.exists():
            self.event.set()
        return self.event.is_set()


@dataclass
class Job:
    id: str
    request: StabilityMapRequest
    total: int
    status: str = "queued"  # queued | running | finished | cancelled | failed
    done: int = 0
    error: str | None = None
    result: dict[str, Any] | None = None
    cancel: _Cancel = field(default_factory=lambda: _Cancel(None))

    def view(self) -> dict[str, Any]:
        """The MapJob response body."""
        return {
            "id": self.id,
            "status": self.status,
            "done": self.done,
            "total": self.total,
            "request": self.request.model_dump(exclude_none=True),
            "error": self.error,
            "result": self.result,
        }

    @classmethod
    def from_view(cls, view: dict[str, Any]) -> Job:
        return cls(
            id=view["id"], request=StabilityMapRequest.model_validate(view["request"]),
            total=view["total"], status=view["status"], done=view["done"], error=view["error"],
            result=view["result"],
        )  # fmt: skip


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
        shared_dir: str | Path | None = None,
    ) -> None:
        self.workers = workers
        self.max_active = max_active
        self.max_finished = max_finished
        self.shared_dir = Path(shared_dir) if shared_dir else None
        self._runner = runner
        self._jobs: OrderedDict[str, Job] = OrderedDict()
        self._lock = threading.Lock()
        self._executor: ProcessPoolExecutor | None = None
        self._threads: list[threading.Thread] = []

    # ----- shared directory (several server workers) -----
    def _path(self, jid: str, suffix: str) -> Path | None:
        return None if self.shared_dir is None else self.shared_dir / f"{jid}{suffix}"

    def _publish(self, job: Job) -> None:
        path = self._path(job.id, ".json")
        if path is None:
            return
        tmp = path.with_suffix(f".{os.getpid()}.{threading.get_ident()}.tmp")
        try:
            tmp.write_bytes(dumps(job.view()))
            os.replace(tmp, path)
        except OSError:  # a full or vanished directory only costs the other workers the view
            with contextlib.suppress(OSError):
                tmp.unlink()

    def _remote(self, jid: str) -> Job | None:
        path = self._path(jid, ".json")
        if path is None or not path.is_file():
            return None
        try:
            job = Job.from_view(json.loads(path.read_bytes()))
        except (OSError, ValueError, KeyError):
            return None
        marker = self._path(jid, ".cancel")
        if job.status in ACTIVE and marker is not None and marker.exists():
            job.status = "cancelled"
        return job

    def _remote_active(self) -> int:
        if self.shared_dir is None:
            return 0
        count = 0
        for path in self.shared_dir.glob("*.json"):
            jid = path.stem
            if jid in self._jobs:
                continue
            job = self._remote(jid)
            count += job is not None and job.status in ACTIVE
        return count

    # ----- the API -----
    def submit(self, request: StabilityMapRequest) -> tuple[Job, bool]:
        """The job for `request` and whether it was newly started (False: reused)."""
        jid = job_id(request)
        with self._lock:
            job = self._jobs.get(jid) or self._remote(jid)
            if job is not None and job.status in ("finished", *ACTIVE):
                if jid in self._jobs:
                    self._jobs.move_to_end(jid)
                return job, False
            active = sum(j.status in ACTIVE for j in self._jobs.values()) + self._remote_active()
            if active >= self.max_active:
                raise TooManyJobs(
                    f"{active} stability maps are already being computed; at most "
                    f"{self.max_active} at once: wait for one to finish or DELETE one"
                )
            total = request.touchdown_angles.num * (
                request.stiffnesses.num if request.kind == "angle_stiffness"
                else request.energies.num
            )  # fmt: skip
            marker = self._path(jid, ".cancel")
            if marker is not None:
                with contextlib.suppress(OSError):
                    marker.unlink()
            job = Job(jid, request, total, cancel=_Cancel(marker))
            self._jobs[jid] = job
            self._jobs.move_to_end(jid)
            self._prune()
            self._publish(job)
            executor = self._pool()
        thread = threading.Thread(target=self._run, args=(job, executor), daemon=True,
                                  name=f"map-{jid}")  # fmt: skip
        self._threads = [t for t in self._threads if t.is_alive()] + [thread]
        thread.start()
        return job, True

    def get(self, jid: str) -> Job | None:
        with self._lock:
            job = self._jobs.get(jid)
        return job if job is not None else self._remote(jid)

    def cancel(self, jid: str) -> Job | None:
        with self._lock:
            job = self._jobs.get(jid)
            if job is not None:
                if job.status in ACTIVE:
                    job.cancel.set()
                    job.status = "cancelled"
                    self._publish(job)
                return job
        job = self._remote(jid)
        if job is not None and job.status in ACTIVE:
            marker = self._path(jid, ".cancel")
            with contextlib.suppress(OSError):
                marker.touch()
            job.status = "cancelled"
        return job

    def warm(self) -> None:
        """Start the pool processes now (in the background), so the first map starts at once."""
        with self._lock:
            pool = self._pool()
        for _ in range(self.workers):
            pool.submit(_warm_worker)

    def shutdown(self) -> None:
        """Cancel every running job and stop the pool."""
        with self._lock:
            for job in self._jobs.values():
                if job.status in ACTIVE:
                    job.cancel.set()
                    job.status = "cancelled"
                    self._publish(job)
        for t in self._threads:
            t.join(timeout=5.0)
        if self._executor is not None:
            self._executor.shutdown(wait=True, cancel_futures=True)
            self._executor = None

    # ----- internals -----
    def _pool(self) -> ProcessPoolExecutor:
        if self._executor is None:
            self._executor = ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=multiprocessing.get_context("spawn"),
                initializer=_lower_priority,
            )
        return self._executor

    def _run(self, job: Job, executor: Executor) -> None:
        if job.cancel.is_set():
            return
        job.status = "running"
        self._publish(job)
        last = [0.0]

        def progress(done: int, total: int) -> None:
            job.done, job.total = int(done), int(total)
            now = time.monotonic()
            if now - last[0] >= _WRITE_INTERVAL:
                last[0] = now
                self._publish(job)

        try:
            result = self._runner(job.request, executor, progress, job.cancel)
        except Exception as exc:  # MapCancelled, a broken pool, or a bug: reported, not raised
            if job.cancel.is_set():
                job.status = "cancelled"
            else:
                job.status = "failed"
                job.error = f"{type(exc).__name__}: {exc}"
        else:
            if job.cancel.is_set():
                job.status = "cancelled"
            else:
                job.result = result
                job.done = job.total
                job.status = "finished"
        self._publish(job)

    def _prune(self) -> None:
        done = [j for j in self._jobs.values() if j.status not in ACTIVE]
        for j in done[: max(0, len(done) - self.max_finished)]:
            del self._jobs[j.id]
            for suffix in (".json", ".cancel"):
                path = self._path(j.id, suffix)
                if path is not None:
                    with contextlib.suppress(OSError):
                        path.unlink()
