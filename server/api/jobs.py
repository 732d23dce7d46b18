"""Stability-map jobs: each runs `walker_core.stability_map` (or `stability_map_energy`) in a
background thread that farms the grid cells out to a shared process pool, so neither the event
loop nor the GIL of the server process does the work.

A job's id is a hash of its request, so identical requests share one job and reuse its result.
That id is no capability: each POST gets its own *ticket*, `<job id>.<random secret>`, and only
a live ticket reads (GET) or withdraws (DELETE) the job, so no client sees, steers or cancels a
map another one waits for. DELETE withdraws one ticket (a later GET of it is 404); the job is
cancelled and forgotten only when the last ticket of a queued or running job is withdrawn; a
finished map stays cached for identical requests. A job holds at most `max_tickets` live
tickets (429 beyond while it runs; a finished one retires its oldest instead), and tickets live
and die with their job, so they are bounded as the jobs are.

At most `max_active` jobs are queued or running at once; finished ones are kept (LRU) up to
`max_finished` and a byte budget on their encoded results. A pool whose worker process died
(`kill -9`, out of memory) is rebuilt for the next map, and `health()` says whether maps can be
computed. Jobs live in the memory of the server process that runs them; with `shared_dir` (set
by `walker serve --workers N > 1`) every worker also mirrors its jobs' state to `<id>.json`
there, so any worker can report progress, return the result, or cancel a job (through a
`<id>.cancel` marker file, which also marks it deleted, swept `CANCEL_MARKER_SECONDS` later) that
another worker runs. Tickets are
then one empty file each, `<ticket>.ticket`, issued and withdrawn under a lock on the directory
(`flock`), so that any worker accepts any worker's ticket and the last withdrawal, wherever it
happens, cancels the job.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import multiprocessing
import os
import re
import secrets
import threading
import time
from collections import OrderedDict
from collections.abc import Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

try:
    import fcntl
except ImportError:  # not POSIX: workers share no lock (tickets still work, less strictly)
    fcntl = None  # type: ignore[assignment]

from . import limits as L
from .encoding import dumps
from .schemas import StabilityMapRequest

ACTIVE = ("queued", "running")
SHARED = ("finished", *ACTIVE)  # a job an identical request shares
SHARED_DIR_ENV = "WALKER_MAP_JOBS_DIR"
_WRITE_INTERVAL = 0.25  # s between progress writes to the shared directory
_SECRET_BYTES = 12  # random bytes of a ticket: secrets.token_urlsafe(12), 16 characters
_TICKET = re.compile(r"([0-9a-f]{20})\.([A-Za-z0-9_-]{16})")  # <job id>.<secret>
_TICKET_SUFFIX = ".ticket"
CANCEL_MARKER_SECONDS = 600.0  # a cancelled job's marker (and view) is swept after this long


class TooManyJobs(Exception):
    """More than `max_active` map jobs would be running (429)."""


class TooManyTickets(TooManyJobs):
    """A queued or running job would hold more than `max_tickets` live tickets (429)."""


class TicketsUnavailable(Exception):
    """The shared directory does not take a new ticket (503)."""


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


def _parse(ticket: str) -> tuple[str, str] | None:
    """(job id, secret) of a well-formed ticket, else None (never a path outside the directory)."""
    m = _TICKET.fullmatch(ticket)
    return (m[1], m[2]) if m else None


class _TicketsInMemory:
    """The live tickets of each job, in this process (one server worker): job id -> secrets,
    oldest first."""

    def __init__(self) -> None:
        self._held: dict[str, dict[str, None]] = {}

    def add(self, jid: str, secret: str) -> None:
        self._held.setdefault(jid, {})[secret] = None

    def has(self, jid: str, secret: str) -> bool:
        return secret in self._held.get(jid, {})

    def remove(self, jid: str, secret: str) -> bool:
        """Withdraw one ticket; False if it was not live."""
        held = self._held.get(jid, {})
        if secret not in held:
            return False
        del held[secret]
        if not held:
            del self._held[jid]
        return True

    def held(self, jid: str) -> list[str]:
        return list(self._held.get(jid, {}))

    def drop(self, jid: str) -> None:
        self._held.pop(jid, None)


class _TicketsInFiles:
    """The live tickets as empty files `<job id>.<secret>.ticket` in the shared directory, which
    every server worker sees (oldest first by modification time)."""

    def __init__(self, root: Path) -> None:
        self.root = root

    def _file(self, jid: str, secret: str) -> Path:
        return self.root / f"{jid}.{secret}{_TICKET_SUFFIX}"

    def add(self, jid: str, secret: str) -> None:
        self._file(jid, secret).touch(exist_ok=False)  # OSError: the caller says why

    def has(self, jid: str, secret: str) -> bool:
        return self._file(jid, secret).is_file()

    def remove(self, jid: str, secret: str) -> bool:
        try:
            self._file(jid, secret).unlink()
        except OSError:
            return False
        return True

    def held(self, jid: str) -> list[str]:
        files = []
        for path in self.root.glob(f"{jid}.*{_TICKET_SUFFIX}"):
            with contextlib.suppress(OSError):  # withdrawn meanwhile
                files.append((path.stat().st_mtime_ns, path.name))
        return [name[len(jid) + 1 : -len(_TICKET_SUFFIX)] for _, name in sorted(files)]

    def drop(self, jid: str) -> None:
        for secret in self.held(jid):
            self.remove(jid, secret)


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
    result_bytes: int = 0  # length of the encoded result (the finished-maps budget)
    deleted: bool = False  # DELETEd: forgotten, never published again
    owner: str = field(default_factory=lambda: secrets.token_hex(8))  # in its shared-dir view

    def view(self, ticket: str) -> dict[str, Any]:
        """The MapJob response body for the holder of `ticket` (its `id`)."""
        return {
            "id": ticket,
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


class Submitted(NamedTuple):
    """What `MapJobs.submit` gives a POST."""

    job: Job
    ticket: str  # this POST's own: the `id` it answers, for GET and DELETE
    new: bool  # False: an identical request's job (running or finished), shared


def run_map(request: StabilityMapRequest, executor: Executor, progress, cancel) -> dict[str, Any]:
    """Compute one map with walker_core; returns `StabilityMap.to_dict()` (or, for kind
    'robustness', `RobustnessMap.to_dict()`)."""
    import walker_core

    base = walker_core.WalkerParams(**request.base_params())
    angles = request.touchdown_angles.values()
    if request.kind == "robustness":
        result = walker_core.robustness_map(
            request.energy, angles, request.stiffnesses.values(), base_params=base,
            executor=executor, progress=progress, cancel=cancel,
        )  # fmt: skip
    elif request.kind == "angle_stiffness":
        result = walker_core.stability_map(
            request.energy, angles, request.stiffnesses.values(), base_params=base,
            executor=executor, progress=progress, cancel=cancel, gaits=request.gaits,
        )  # fmt: skip
    else:
        result = walker_core.stability_map_energy(
            request.stiffness, angles, request.energies.values(), base_params=base,
            executor=executor, progress=progress, cancel=cancel, gaits=request.gaits,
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
        max_result_bytes: int = L.MAP_RESULTS_MAX_BYTES,
        max_tickets: int = L.MAX_MAP_TICKETS,
    ) -> None:
        self.workers = workers
        self.max_active = max_active
        self.max_finished = max_finished
        self.max_tickets = max_tickets
        self.shared_dir = Path(shared_dir) if shared_dir else None
        self._runner = runner
        self._jobs: OrderedDict[str, Job] = OrderedDict()
        self._tickets = (
            _TicketsInMemory() if self.shared_dir is None else _TicketsInFiles(self.shared_dir)
        )
        self._lock = threading.Lock()
        self.max_result_bytes = max_result_bytes
        self._executor: ProcessPoolExecutor | None = None
        self._threads: list[threading.Thread] = []
        self._warming: list[Future] = []  # the warm-up tasks of the current pool
        self.pool_error: str | None = None  # why the last pool could not be started
        self.restarts = 0  # pools rebuilt after a worker died

    # ----- shared directory (several server workers) -----
    def _path(self, jid: str, suffix: str) -> Path | None:
        return None if self.shared_dir is None else self.shared_dir / f"{jid}{suffix}"

    @contextlib.contextmanager
    def _workers_lock(self) -> Iterator[None]:
        """Excludes the other server workers (an exclusive `flock` of `tickets.lock` in the
        shared directory) while a ticket is issued or withdrawn; nothing without one."""
        with contextlib.ExitStack() as stack:
            if self.shared_dir is not None and fcntl is not None:
                # a vanished directory: the ticket files themselves fail, and say so
                with contextlib.suppress(OSError):
                    lock = stack.enter_context(open(self.shared_dir / "tickets.lock", "ab"))
                    fcntl.flock(lock, fcntl.LOCK_EX)
            yield  # closing the file releases the lock

    def _publish(self, job: Job) -> None:
        path = self._path(job.id, ".json")
        if path is None or job.deleted:
            return
        tmp = path.with_suffix(f".{os.getpid()}.{threading.get_ident()}.tmp")
        try:
            tmp.write_bytes(dumps({**job.view(job.id), "owner": job.owner}))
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
        if marker is not None and marker.exists():  # DELETEd by some worker
            return None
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
    def submit(self, request: StabilityMapRequest) -> Submitted:
        """A new ticket for the job of `request`: an identical request's queued, running or
        finished job (shared: nothing is computed twice), or a job started now."""
        jid = job_id(request)
        with self._lock, self._workers_lock():
            job = self._current(jid)
            if job is not None and job.status in SHARED:
                if jid in self._jobs:
                    self._jobs.move_to_end(jid)
                return Submitted(job, self._issue(job), False)
            active = sum(j.status in ACTIVE for j in self._jobs.values()) + self._remote_active()
            if active >= self.max_active:
                raise TooManyJobs(
                    f"{active} stability maps are already being computed; at most "
                    f"{self.max_active} at once: wait for one to finish or DELETE one"
                )
            total = request.touchdown_angles.num * (
                request.energies.num if request.kind == "angle_energy"
                else request.stiffnesses.num
            )  # fmt: skip
            marker = self._path(jid, ".cancel")
            if marker is not None:
                with contextlib.suppress(OSError):
                    marker.unlink()
            job = Job(jid, request, total, cancel=_Cancel(marker))
            self._tickets.drop(jid)  # those of an earlier (failed, cancelled) job of the request
            ticket = self._issue(job)
            self._jobs[jid] = job
            self._jobs.move_to_end(jid)
            self._prune()
            self._sweep_cancelled()
            self._publish(job)
            executor = self._pool()
        thread = threading.Thread(target=self._run, args=(job, executor), daemon=True,
                                  name=f"map-{jid}")  # fmt: skip
        self._threads = [t for t in self._threads if t.is_alive()] + [thread]
        thread.start()
        return Submitted(job, ticket, True)

    def get(self, ticket: str) -> Job | None:
        """The job of a live ticket; None if the ticket is unknown, forged or withdrawn, or its
        job expired or was cancelled (by any worker)."""
        with self._lock:
            jid = self._live(ticket)
            return None if jid is None else self._current(jid)

    def withdraw(self, ticket: str) -> Job | None:
        """DELETE: withdraw `ticket` (a later `get` of it is None) and return its job's state
        (None if the ticket was not live). The last live ticket of a queued or running job
        cancels and forgets the job, whichever worker runs it; a finished job stays cached."""
        with self._lock, self._workers_lock():
            parsed = _parse(ticket)
            if parsed is None or not self._tickets.remove(*parsed):
                return None
            jid = parsed[0]
            job = self._current(jid)
            if job is not None and job.status in ACTIVE and not self._tickets.held(jid):
                self._stop(job)
            return job

    def _current(self, jid: str) -> Job | None:
        """The job of request `jid` that its tickets refer to (the lock is held): this worker's,
        unless it failed or was cancelled and another worker has one; None if there is none
        (or it was cancelled)."""
        job = self._jobs.get(jid)
        if job is not None and job.cancel.is_set():  # cancelled by another worker (or stopping)
            marker = self._path(jid, ".cancel")
            if marker is None or marker.exists():
                self._forget(job)
            else:  # a newer job of the request started elsewhere: its files are left alone
                del self._jobs[jid]
                job.deleted = True
            job = None
        if job is None or job.status not in SHARED:
            job = self._remote(jid) or job
        return job

    def _live(self, ticket: str) -> str | None:
        """The job id of `ticket` if it is live (the lock is held)."""
        parsed = _parse(ticket)
        return parsed[0] if parsed is not None and self._tickets.has(*parsed) else None

    def _issue(self, job: Job) -> str:
        """A new ticket of `job` (the locks are held). At `max_tickets` live ones: TooManyTickets
        while the job is queued or running; a finished job retires its oldest ticket instead
        (its result is anyone's who posts the request, so a flood of POSTs must not lock the
        others out of it)."""
        held = self._tickets.held(job.id)
        if len(held) >= self.max_tickets:
            if job.status in ACTIVE:
                raise TooManyTickets(
                    f"{len(held)} tickets of this stability map are live; at most "
                    f"{self.max_tickets} per map: wait for it to finish or DELETE a ticket"
                )
            for secret in held[: len(held) - self.max_tickets + 1]:
                self._tickets.remove(job.id, secret)
        secret = secrets.token_urlsafe(_SECRET_BYTES)
        try:
            self._tickets.add(job.id, secret)
        except OSError as exc:
            raise TicketsUnavailable(
                f"the map jobs' shared directory takes no new ticket ({type(exc).__name__}: "
                f"{exc}): try again later"
            ) from exc
        return f"{job.id}.{secret}"

    def _stop(self, job: Job) -> None:
        """Cancel a queued or running job and forget it, here or (through its marker file) in
        the worker that runs it (the locks are held)."""
        job.status = "cancelled"
        if self._jobs.get(job.id) is job:
            self._forget(job)
            return
        marker = self._path(job.id, ".cancel")
        if marker is not None:
            with contextlib.suppress(OSError):
                marker.touch()

    def _forget(self, job: Job) -> None:
        """Drop a job, and its tickets, from the table and the shared directory (the lock is
        held)."""
        self._jobs.pop(job.id, None)
        self._tickets.drop(job.id)
        job.deleted = True
        job.cancel.set()
        json_path, marker = self._path(job.id, ".json"), self._path(job.id, ".cancel")
        if marker is not None:
            with contextlib.suppress(OSError):
                marker.touch()
        if json_path is not None:
            with contextlib.suppress(OSError):
                json_path.unlink()

    def health(self) -> str | None:
        """None if maps can be computed; else why not. A pool whose worker died is rebuilt
        (and warmed) here, so a health check heals it before the next map."""
        with self._lock:
            broken = self._executor is not None and self._broken(self._executor)
            if not broken and self.pool_error is None:
                failed = [f for f in self._warming if f.done() and f.exception() is not None]
                if not failed or len(failed) < len(self._warming):
                    return None
                exc = failed[0].exception()
                return f"the map worker processes fail to start: {type(exc).__name__}: {exc}"
            try:
                pool = self._pool()
                self._warming = [pool.submit(_warm_worker) for _ in range(self.workers)]
            except Exception as exc:  # reported, not raised
                return f"the map process pool cannot be started: {type(exc).__name__}: {exc}"
        return None

    def warm(self) -> None:
        """Start the pool processes now (in the background), so the first map starts at once."""
        with self._lock:
            pool = self._pool()
            self._warming = [pool.submit(_warm_worker) for _ in range(self.workers)]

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
    @staticmethod
    def _broken(executor: ProcessPoolExecutor) -> bool:
        return bool(getattr(executor, "_broken", False))

    def _new_pool(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_lower_priority,
        )

    def _pool(self) -> ProcessPoolExecutor:
        """The process pool (the lock is held): a new one if there is none or it is broken."""
        if self._executor is not None and self._broken(self._executor):
            old, self._executor = self._executor, None
            self.restarts += 1
            old.shutdown(wait=False, cancel_futures=True)
        if self._executor is None:
            try:
                self._executor = self._new_pool()
            except Exception as exc:
                self.pool_error = f"{type(exc).__name__}: {exc}"
                raise
            self.pool_error = None
            self._warming = []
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
        except BrokenProcessPool as exc:  # a worker died (kill -9, out of memory)
            job.status = "failed"
            job.error = (
                f"a map worker process died ({type(exc).__name__}: {exc}); the pool is "
                "rebuilt: submit the map again"
            )
            with self._lock:
                if self._executor is executor:  # rebuilt and warmed now: the next map starts
                    with contextlib.suppress(Exception):
                        pool = self._pool()
                        self._warming = [pool.submit(_warm_worker) for _ in range(self.workers)]
        except Exception as exc:  # MapCancelled or a bug: reported, not raised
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
                job.result_bytes = len(dumps(result))
                job.done = job.total
                job.status = "finished"
        with self._lock, self._workers_lock():
            self._prune()
        self._publish(job)

    def _sweep_cancelled(self, now: float | None = None) -> None:
        """Remove the marker files (and any view left beside them) of jobs cancelled more than
        `CANCEL_MARKER_SECONDS` ago, so that they do not pile up in the shared directory (the
        locks are held). By then the worker that ran such a job has long seen its marker and
        stopped; a new job of the same request removes its marker when it starts."""
        if self.shared_dir is None:
            return
        now = time.time() if now is None else now
        for marker in self.shared_dir.glob("*.cancel"):
            jid = marker.stem
            job = self._jobs.get(jid)
            with contextlib.suppress(OSError):
                if (
                    job is not None
                    and job.status in ACTIVE
                    or now - marker.stat().st_mtime < CANCEL_MARKER_SECONDS
                ):
                    continue
                if job is not None:  # this worker's, cancelled through the marker long ago
                    del self._jobs[jid]
                    self._tickets.drop(jid)
                    job.deleted = True
                self._path(jid, ".json").unlink(missing_ok=True)
                marker.unlink()

    def _superseded(self, job: Job) -> bool:
        """Whether another worker has started a newer job of job's request (after this one
        failed or was cancelled): the view in the shared directory is then that worker's."""
        path = self._path(job.id, ".json")
        if path is None:
            return False
        try:
            owner = json.loads(path.read_bytes()).get("owner")
        except (OSError, ValueError, AttributeError):
            return False
        return owner is not None and owner != job.owner

    def _prune(self) -> None:
        """Drop the least recently used finished jobs beyond `max_finished` or the byte budget,
        with their tickets and files unless a newer job of the request has them (the locks are
        held)."""
        done = [j for j in self._jobs.values() if j.status not in ACTIVE]
        held = sum(j.result_bytes for j in done)
        drop = []
        for j in done:
            if len(done) - len(drop) <= self.max_finished and held <= self.max_result_bytes:
                break
            drop.append(j)
            held -= j.result_bytes
        for j in drop:
            del self._jobs[j.id]
            if self._superseded(j):  # the tickets and files are the newer job's
                continue
            self._tickets.drop(j.id)
            for suffix in (".json", ".cancel"):
                path = self._path(j.id, suffix)
                if path is not None:
                    with contextlib.suppress(OSError):
                        path.unlink()
