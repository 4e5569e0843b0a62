"""The tick's deadline wait: one wake-up on a timerfd, never before the deadline."""

import asyncio
import sys
import time

import pytest

from flyer.clock import DeadlineTimer, sleep_until

linux = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="timerfd is Linux's")


@linux
async def test_the_timer_returns_at_its_deadlines_never_before_one_wakeup_each():
    timer = DeadlineTimer.open()
    assert timer is not None
    try:
        deadline = time.monotonic()
        for _ in range(20):
            deadline += 0.005
            await timer.wait_until(deadline)
            assert time.monotonic() >= deadline  # the OS's clock, not ours: never early
        assert timer.wakeups == 20  # one readiness of the fd per deadline
    finally:
        timer.close()


@linux
async def test_other_tasks_run_while_the_timer_waits():
    """sleep_until blocks the loop for its last GUARD_S; the timer never does."""
    timer = DeadlineTimer.open()
    assert timer is not None
    turns = 0

    async def other():
        nonlocal turns
        while True:
            turns += 1
            await asyncio.sleep(0)

    task = asyncio.create_task(other())
    try:
        await asyncio.sleep(0)
        before = turns
        await timer.wait_until(time.monotonic() + 0.003)
        assert turns > before + 1  # the loop kept turning until the deadline
    finally:
        task.cancel()
        timer.close()


@linux
async def test_a_past_deadline_returns_at_once_and_a_cancelled_wait_leaves_it_usable():
    timer = DeadlineTimer.open()
    assert timer is not None
    try:
        await asyncio.wait_for(timer.wait_until(time.monotonic() - 1.0), 1.0)
        waiting = asyncio.create_task(timer.wait_until(time.monotonic() + 10.0))
        await asyncio.sleep(0)
        waiting.cancel()
        with pytest.raises(asyncio.CancelledError):
            await waiting
        deadline = time.monotonic() + 0.002
        await asyncio.wait_for(timer.wait_until(deadline), 1.0)  # re-armed: the new deadline
        assert time.monotonic() >= deadline
    finally:
        timer.close()


async def test_sleep_until_never_returns_early():
    deadline = time.monotonic() + 0.004
    await sleep_until(deadline)
    assert time.monotonic() >= deadline
