"""The per-client cap on GUI callbacks in flight (app.viser_compat.lanes).

A stand-in for viser's GuiApi: a bound handler that, like viser's
``_handle_gui_updates``, applies the value on the event loop and submits the
control's callback to its ``_thread_executor`` without waiting. The callbacks
block on an event, so the tests decide when the pool's work finishes.
"""

from __future__ import annotations

import asyncio
import threading
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import pytest

from app.viser_compat.lanes import (
    MAX_WAITING_PRESSES,
    CallbackLanes,
    count_pool_work,
    run_counting,
)


class FakeGui:
    """Applies ``value`` to ``values[uuid]`` and runs the callback on the pool."""

    def __init__(self, pool: ThreadPoolExecutor) -> None:
        self._thread_executor: Any = pool
        self.values: dict[str, float] = {}
        self.applied: list[tuple[str, float]] = []  # what the callbacks saw, in order
        self.release = threading.Event()
        self.running = 0
        self.most_running = 0
        self._lock = threading.Lock()

    def callback(self, uuid: str, value: float) -> None:
        with self._lock:
            self.running += 1
            self.most_running = max(self.most_running, self.running)
        self.release.wait(10)
        with self._lock:
            self.running -= 1
            self.applied.append((uuid, value))

    async def handle(self, _client_id: int, message: tuple[str, float]) -> None:
        uuid, value = message
        self.values[uuid] = value
        self._thread_executor.submit(self.callback, uuid, value)


def offer(lanes: CallbackLanes, gui: FakeGui, client_id: int, uuid: str, value: float) -> Any:
    return lanes.offer(client_id, uuid, lambda: run_counting(gui.handle, client_id, (uuid, value)))


async def settle(lanes: CallbackLanes, timeout: float = 10.0) -> None:
    loop = asyncio.get_running_loop()
    end = loop.time() + timeout
    while lanes.clients() and loop.time() < end:
        await asyncio.sleep(0.01)
    assert not lanes.clients(), "the lanes did not drain"


def run_off_main(coro: Any) -> None:
    """Run ``coro`` on a fresh loop in its own thread: a browser test earlier in the
    session leaves Playwright's loop running on the main thread, and asyncio.run()
    refuses to nest."""
    failure: list[BaseException] = []

    def target() -> None:
        try:
            asyncio.run(coro)
        except BaseException as exc:  # re-raised on the test's thread
            failure.append(exc)

    worker = threading.Thread(target=target)
    worker.start()
    worker.join(60)
    assert not worker.is_alive(), "the scenario did not finish"
    if failure:
        raise failure[0]


@pytest.fixture
def pool() -> Any:
    with ThreadPoolExecutor(8) as executor:
        yield executor


def test_a_burst_runs_at_most_cap_callbacks_and_ends_at_the_last_value(
    pool: ThreadPoolExecutor,
) -> None:
    gui = FakeGui(pool)
    assert count_pool_work(gui.handle)
    lanes = CallbackLanes(cap=2)

    async def scenario() -> None:
        for value in range(20):
            await offer(lanes, gui, 7, "x", float(value))
        assert lanes.in_flight(7) == 2
        assert lanes.waiting(7) == 1  # one control: only its newest value waits
        assert gui.values["x"] == 1.0  # the two in flight were applied, the rest not yet
        gui.release.set()
        await settle(lanes)

    run_off_main(scenario())
    values = [v for _, v in gui.applied]
    assert gui.most_running <= 2
    # 19 is applied last (viser's stored value) and started only once a slot was
    # free; with two in flight, the callbacks may finish in either order.
    assert gui.values["x"] == 19.0
    assert sorted(values) == [0.0, 1.0, 19.0]
    assert values.index(19.0) >= 1
    assert lanes.coalesced == 17


def test_each_control_keeps_its_order_and_its_last_value(pool: ThreadPoolExecutor) -> None:
    gui = FakeGui(pool)
    count_pool_work(gui.handle)
    lanes = CallbackLanes(cap=1)
    sent: dict[str, list[float]] = {"a": [], "b": [], "c": []}

    async def scenario() -> None:
        for k in range(30):
            uuid = "abc"[k % 3] if k % 5 else "a"
            sent[uuid].append(float(k))
            await offer(lanes, gui, 1, uuid, float(k))
            if k == 12:
                gui.release.set()
                await asyncio.sleep(0.05)
                gui.release.clear()
        gui.release.set()
        await settle(lanes)

    run_off_main(scenario())
    assert gui.most_running == 1
    for uuid, values in sent.items():
        seen = [v for u, v in gui.applied if u == uuid]
        assert seen == sorted(seen), (uuid, seen)  # never an older value after a newer
        assert set(seen) <= set(values)
        assert seen[-1] == values[-1] and gui.values[uuid] == values[-1]


def test_a_busy_client_does_not_delay_another_clients_update(pool: ThreadPoolExecutor) -> None:
    hostile, honest = FakeGui(pool), FakeGui(pool)
    count_pool_work(hostile.handle)
    count_pool_work(honest.handle)
    honest.release.set()  # the honest callback itself is quick
    lanes = CallbackLanes(cap=2)

    async def scenario() -> None:
        for client_id in range(10, 70):  # 60 clients, each far more than its cap
            for value in range(25):
                await offer(lanes, hostile, client_id, f"s{value % 3}", float(value))
        # 120 hostile callbacks hold the pool's 8 threads; the rest wait in the lanes,
        # not in the pool's queue.
        assert sum(lanes.in_flight(c) for c in range(10, 70)) == 120
        assert pool._work_queue.qsize() <= 120  # type: ignore[attr-defined]
        await offer(lanes, honest, 1, "mine", 42.0)
        assert honest.values["mine"] == 42.0  # applied at once: it had a free slot
        hostile.release.set()
        await settle(lanes)

    run_off_main(scenario())
    assert honest.applied == [("mine", 42.0)]
    assert lanes.clients() == frozenset()


def test_a_failing_update_frees_its_slot_and_forget_drops_what_waits(
    pool: ThreadPoolExecutor,
) -> None:
    gui = FakeGui(pool)
    count_pool_work(gui.handle)
    lanes = CallbackLanes(cap=1)

    async def broken() -> Any:
        raise ValueError("broken handler")

    async def scenario() -> None:
        with pytest.raises(ValueError):
            await lanes.offer(3, "x", broken)
        assert lanes.in_flight(3) == 0 and lanes.clients() == frozenset()
        await offer(lanes, gui, 3, "x", 1.0)
        await offer(lanes, gui, 3, "y", 2.0)
        assert lanes.waiting(3) == 1
        lanes.forget(3)  # the browser left
        assert lanes.waiting(3) == 0
        gui.release.set()
        await settle(lanes)

    run_off_main(scenario())
    assert gui.applied == [("x", 1.0)]


def test_work_submitted_outside_a_lane_is_not_counted(pool: ThreadPoolExecutor) -> None:
    gui = FakeGui(pool)
    count_pool_work(gui.handle)
    count_pool_work(gui.handle)  # twice: still one proxy
    gui.release.set()

    async def scenario() -> None:
        inside = await run_counting(gui.handle, 1, ("x", 1.0))
        assert len(inside) == 1
        outside = gui._thread_executor.submit(gui.callback, "y", 2.0)
        outside.result(10)
        assert len(inside) == 1

    run_off_main(scenario())
    assert not isinstance(gui._thread_executor._rdl_inner, type(gui._thread_executor))
    with pytest.raises(ValueError):
        CallbackLanes(cap=0)


def test_each_press_of_a_button_runs_and_a_flood_of_presses_is_bounded(
    pool: ThreadPoolExecutor,
) -> None:
    gui = FakeGui(pool)
    count_pool_work(gui.handle)
    lanes = CallbackLanes(cap=1)

    async def scenario() -> None:
        for k in range(3):  # three clicks on one button while the first still runs
            await lanes.offer(
                1, "step", lambda k=k: run_counting(gui.handle, 1, ("step", float(k))), press=True
            )
        assert lanes.waiting(1) == 2  # none replaced another
        for k in range(3, 3 + MAX_WAITING_PRESSES + 5):
            await lanes.offer(
                1, "step", lambda k=k: run_counting(gui.handle, 1, ("step", float(k))), press=True
            )
        assert lanes.waiting(1) == MAX_WAITING_PRESSES
        assert lanes.dropped_presses == 2 + (MAX_WAITING_PRESSES + 5) - MAX_WAITING_PRESSES
        gui.release.set()
        await settle(lanes)

    run_off_main(scenario())
    ran = [v for u, v in gui.applied if u == "step"]
    assert ran == [float(k) for k in range(1 + MAX_WAITING_PRESSES)]  # in order, each once
