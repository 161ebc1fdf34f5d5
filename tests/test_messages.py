"""live.messages: the operator's lines never hold the loop (a stream that blocks forever, a dead one),
repeated kinds go out once per interval with the count of those held back, nothing raises."""

from __future__ import annotations

import io
import os
import threading

from motionbase.live.messages import Messages


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_a_stream_that_never_drains_does_not_block_the_caller():
    """A pipe nobody reads: 20,000 lines (about 1 MB, 16 times its buffer) are said without blocking;
    the queue stays bounded and the lines beyond it are counted as lost."""
    r, w = os.pipe()
    stream = os.fdopen(w, "w")
    m = Messages(stream, capacity=64)
    done = threading.Event()

    def talk():
        for i in range(20_000):
            m.say(f"line {i} " + "x" * 40)
        done.set()

    th = threading.Thread(target=talk, daemon=True)
    th.start()
    assert done.wait(30.0), "say() blocked on a full stream"
    assert len(m._queue) <= 64 and m.lost > 19_000
    os.close(r)                # the reader goes away: the writer's thread gets EPIPE and ends
    m.close(timeout=5.0)
    assert not m._thread.is_alive()


def test_repeated_kinds_once_per_interval_with_the_count_held_back():
    out, clock = io.StringIO(), Clock()
    m = Messages(out, prefix="mb: ", interval=1.0, clock=clock)
    for _ in range(100):
        m.say("refused: not JSON", kind="refused")
    m.say("engaged")                       # no kind: always said
    clock.t = 1.5
    m.say("refused: not JSON", kind="refused")
    m.say("refused: not JSON", kind="refused")
    m.close()
    lines = out.getvalue().splitlines()
    assert lines == ["mb: refused: not JSON", "mb: engaged",
                     "mb: refused: not JSON (and 99 more like it in the last 1 s)",
                     "mb: ... 1 more refused lines held back"]


def test_a_dead_stream_never_raises():
    class Dead(io.StringIO):
        def write(self, s):
            raise BrokenPipeError(32, "Broken pipe")

    m = Messages(Dead())
    for _ in range(1000):
        m.say("hello")
    m.close()
    assert not m._thread.is_alive()
