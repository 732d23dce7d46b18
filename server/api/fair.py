"""Threads that take turns between clients (`FairPool`), for the analyses (gait searches,
branches, robustness: up to seconds each). Each client's calls wait in a queue of their own,
and a free thread takes the oldest call of the next client in the round, so a client that asks
for many analyses waits for its own: another client's call starts after at most one call of
each client ahead of it in the round, not after the whole backlog. At most `per_client` calls
of one client are queued or running at once (`ClientBusy` beyond), which bounds what a flood
of requests holds.
"""

from __future__ import annotations

from collections import Counter, OrderedDict, deque
from collections.abc import Callable
from concurrent.futures import Future
from threading import Condition, Thread
from typing import Any

_Call = tuple[Future, Callable[..., Any], tuple[Any, ...]]


class ClientBusy(RuntimeError):
    """A client already has `per_client` calls queued or running."""


class FairPool:
    """`threads` worker threads serving the clients' queues round robin."""

    def __init__(self, threads: int, per_client: int, name: str) -> None:
        if threads < 1 or per_client < 1:
            raise ValueError(f"threads and per_client must be >= 1 (got {threads}, {per_client})")
        self.threads = threads
        self.per_client = per_client
        self._cond = Condition()
        self._queues: OrderedDict[str, deque[_Call]] = OrderedDict()  # in the order of the round
        self._held: Counter[str] = Counter()  # calls queued or running, per client
        self._closed = False
        self._workers = [
            Thread(target=self._work, name=f"{name}_{k}", daemon=True) for k in range(threads)
        ]
        for worker in self._workers:
            worker.start()

    def submit(self, client: str, fn: Callable[..., Any], *args: Any) -> Future:
        """fn(*args) on a worker thread in `client`'s turn; its future."""
        future: Future = Future()
        with self._cond:
            if self._closed:
                raise RuntimeError("the analysis threads are shut down")
            held = self._held[client]
            if held >= self.per_client:
                raise ClientBusy(
                    f"{held} analyses of this client are queued or running; at most "
                    f"{self.per_client} at once: wait for one to finish"
                )
            self._held[client] = held + 1
            self._queues.setdefault(client, deque()).append((future, fn, args))
            self._cond.notify()
        return future

    def held(self, client: str) -> int:
        """Calls of `client` queued or running."""
        with self._cond:
            return self._held[client]

    def _next(self) -> tuple[str, _Call] | None:
        """The oldest call of the first client in the round, which goes to the back of it (the
        condition is held); None once shut down and drained."""
        while not self._queues:
            if self._closed:
                return None
            self._cond.wait()
        client, queue = next(iter(self._queues.items()))
        call = queue.popleft()
        del self._queues[client]
        if queue:
            self._queues[client] = queue
        return client, call

    def _release(self, client: str) -> None:
        """One call of `client` is over (the condition is held)."""
        self._held[client] -= 1
        if self._held[client] <= 0:
            del self._held[client]

    def _work(self) -> None:
        while True:
            with self._cond:
                item = self._next()
            if item is None:
                return
            client, (future, fn, args) = item
            try:
                if future.set_running_or_notify_cancel():  # not cancelled while it waited
                    try:
                        future.set_result(fn(*args))
                    except BaseException as exc:  # noqa: BLE001 - the caller gets it
                        future.set_exception(exc)
            finally:
                with self._cond:
                    self._release(client)

    def shutdown(self, wait: bool = True, cancel_futures: bool = False) -> None:
        """No new calls; with cancel_futures the waiting ones are cancelled, else they run."""
        with self._cond:
            self._closed = True
            if cancel_futures:
                for client, queue in self._queues.items():
                    for future, _, _ in queue:
                        future.cancel()
                        self._release(client)
                self._queues.clear()
            self._cond.notify_all()
        if wait:
            for worker in self._workers:
                worker.join()
