"""The live driver's messages to the operator (stderr), written so that they can never hold the loop.

A write to stderr blocks when nobody drains it: a pipe whose reader is busy (64 KiB of buffer), a
stalled ssh session, a paused terminal. Seen: a flood of garbage control datagrams, each refusal one
line, filled the pipe of a script that read stderr at the end, and one tick of the 500 Hz loop took
9.8 s. So the loop never writes itself:

- :meth:`Messages.say` puts the line in a bounded queue (``capacity`` lines; beyond it lines are
  counted as lost) and returns; a daemon thread writes the queue to the stream, blocking there if it
  must (the GIL is released while it waits);
- lines of one ``kind`` (a refusal's reason, say) go out at most once per ``interval`` seconds; the
  ones held back are counted and the next line of that kind, or :meth:`close`, says how many;
- nothing raises: a dead terminal (``BrokenPipeError``) ends the writing, not the loop.

:meth:`close` waits (up to ``timeout`` s) for the queue to be written: the run's summary follows it.
"""

from __future__ import annotations

import sys
import threading
import time
from collections import deque

__all__ = ["Messages"]


class Messages:
    """Operator messages (module docstring). ``stream`` ``None`` is the process's stderr at each write;
    ``prefix`` goes before every line."""

    def __init__(self, stream=None, prefix: str = "motionbase: ", capacity: int = 256,
                 interval: float = 1.0, clock=time.monotonic) -> None:
        self.stream = stream
        self.prefix = prefix
        self.interval = float(interval)
        self.clock = clock
        self.lost = 0
        self._queue: deque[str] = deque()
        self._capacity = int(capacity)
        self._last: dict[str, float] = {}
        self._held: dict[str, int] = {}
        self._cv = threading.Condition(threading.RLock())   # re-entrant: a signal handler may say too
        self._closing = False
        self._dead = False
        self._thread = threading.Thread(target=self._write, name="motionbase-messages", daemon=True)
        self._thread.start()

    def say(self, message: str, kind: str | None = None) -> None:
        """Queue one line (never blocks, never raises). ``kind``: lines of that kind at most once per
        ``interval``."""
        try:
            if kind is not None:
                now = self.clock()
                if now - self._last.get(kind, -float("inf")) < self.interval:
                    self._held[kind] = self._held.get(kind, 0) + 1
                    return
                self._last[kind] = now
                held = self._held.pop(kind, 0)
                if held:
                    message += f" (and {held} more like it in the last {self.interval:g} s)"
            self._put(self.prefix + message)
        except Exception:  # noqa: BLE001 - a message must never stop the loop
            pass

    def _put(self, line: str) -> None:
        with self._cv:
            if len(self._queue) >= self._capacity:
                self.lost += 1
                return
            self._queue.append(line)
            self._cv.notify()

    def _write(self) -> None:
        while True:
            with self._cv:
                while not self._queue and not self._closing:
                    self._cv.wait()
                if not self._queue:
                    return
                line = self._queue.popleft()
            if self._dead:
                continue
            try:
                stream = self.stream if self.stream is not None else sys.stderr
                stream.write(line + "\n")
                stream.flush()
            except Exception:  # noqa: BLE001 - a dead terminal: the rest is dropped
                self._dead = True

    def close(self, timeout: float = 2.0) -> None:
        """Say how many lines of each kind were held back, write what is queued (up to ``timeout`` s),
        and end the writer."""
        for kind, n in list(self._held.items()):
            self._put(f"{self.prefix}... {n} more {kind} lines held back")
        self._held.clear()
        if self.lost:
            self._put(f"{self.prefix}... {self.lost} messages lost (stderr was not read fast enough)")
        with self._cv:
            self._closing = True
            self._cv.notify()
        self._thread.join(timeout)
