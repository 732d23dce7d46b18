"""The analysis threads take turns between clients (server/api/fair.py): a client's backlog
delays its own analyses, not another client's; a client's calls are bounded; a call cancelled
while it waits never runs."""

from __future__ import annotations

import threading
import time

import pytest

from server.api.fair import ClientBusy, FairPool


@pytest.fixture
def gate():
    gate = threading.Event()
    yield gate
    gate.set()


def _held_pool(gate: threading.Event, per_client: int = 8) -> tuple[FairPool, list[str]]:
    """A one-thread pool whose thread is held by client a's first call until `gate` is set."""
    pool = FairPool(1, per_client, "test-fair")
    order: list[str] = []
    entered = threading.Event()

    def first() -> str:
        entered.set()
        assert gate.wait(30)
        order.append("a0")
        return "a0"

    pool.submit("a", first)
    assert entered.wait(30)
    return pool, order


def test_another_clients_call_waits_for_one_turn_not_the_backlog(gate):
    pool, order = _held_pool(gate)
    futures = [pool.submit("a", order.append, f"a{k}") for k in range(1, 6)]
    futures.append(pool.submit("b", order.append, "b0"))
    gate.set()
    for f in futures:
        f.result(30)
    # the round: a's next call (a was in it first), then b's, then the rest of a's
    assert order == ["a0", "a1", "b0", "a2", "a3", "a4", "a5"], order
    assert pool.held("a") == pool.held("b") == 0
    pool.shutdown()


def test_a_clients_calls_are_bounded_and_the_others_are_not_refused(gate):
    pool, _ = _held_pool(gate, per_client=3)
    waiting = [pool.submit("a", str, k) for k in range(2)]  # with the running one: 3
    busy = "3 analyses of this client are queued or running; at most 3 at once"
    with pytest.raises(ClientBusy, match=busy):
        pool.submit("a", str, 9)
    other = pool.submit("b", str, 7)
    assert pool.held("a") == 3 and pool.held("b") == 1
    gate.set()
    assert [f.result(30) for f in waiting] == ["0", "1"] and other.result(30) == "7"
    assert pool.held("a") == 0
    assert pool.submit("a", str, 3).result(30) == "3"  # room again
    pool.shutdown()


def test_a_call_cancelled_while_it_waits_never_runs(gate):
    pool, order = _held_pool(gate)
    cancelled = pool.submit("a", order.append, "never")
    kept = pool.submit("a", order.append, "kept")
    assert cancelled.cancel()
    gate.set()
    kept.result(30)
    assert order == ["a0", "kept"] and pool.held("a") == 0
    pool.shutdown()


def test_errors_reach_the_caller_and_the_thread_goes_on():
    pool = FairPool(1, 4, "test-fair")
    with pytest.raises(ZeroDivisionError):
        pool.submit("a", lambda: 1 / 0).result(30)
    assert pool.submit("a", int, "5").result(30) == 5
    pool.shutdown()


def test_shutdown_cancels_the_waiting_calls_and_takes_no_new_ones(gate):
    pool, order = _held_pool(gate)
    waiting = pool.submit("b", order.append, "late")
    closer = threading.Thread(target=pool.shutdown, kwargs={"cancel_futures": True})
    closer.start()
    deadline = time.monotonic() + 30
    while not waiting.cancelled():  # shutdown cancels it while a0 still runs
        assert time.monotonic() < deadline
        time.sleep(0.01)
    assert closer.is_alive()  # and waits for a0
    gate.set()
    closer.join(30)
    assert not closer.is_alive() and order == ["a0"]
    with pytest.raises(RuntimeError, match="shut down"):
        pool.submit("a", str, 1)


def test_bad_sizes_are_refused():
    with pytest.raises(ValueError, match="threads and per_client must be >= 1"):
        FairPool(0, 1, "x")
