"""The supervisor stops an interrupted search for certain, even when asyncio loses a cancel.

Python 3.11's `asyncio.wait_for` returns the result instead of raising when a cancellation
arrives just as what it waits for completes; the search waits that way on every position
update, so an operator's abort once let a flight search on to the victim (a flaky
`test_operator_abort_after_garbage`). This reproduces that moment exactly.
"""

from __future__ import annotations

import asyncio

from companion.flight.supervisor import _stop


async def test_a_search_that_swallows_a_cancel_is_stopped_all_the_same() -> None:
    loop = asyncio.get_running_loop()
    position = loop.create_future()
    moves: list[int] = []

    async def search() -> str:
        await asyncio.wait_for(position, 10)  # as Wire.wait_for waits for a position
        for step in range(1000):  # then flies on, one move at a time
            moves.append(step)
            await asyncio.sleep(0.001)
        return "found"

    task = asyncio.create_task(search())
    await asyncio.sleep(0)  # the search waits for its position update
    position.set_result(None)  # the update arrives in the same loop iteration as...
    await _stop(task)  # ...the supervisor's cancel
    assert task.cancelled()
    assert len(moves) < 200  # stopped within a re-cancel period, not at the end
