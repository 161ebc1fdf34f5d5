"""The loop thread's place in the operating system's scheduler: real-time when it may be.

On a busy computer (the simulator, its graphics, a flood of datagrams on the same cores) the ordinary
time-sharing scheduler hands the loop its core in slices of several milliseconds: measured on this
project's 2-core test host with two processes flooding the telemetry and control ports as fast as they
could, the largest gap between two commands at 500 Hz was 16-17 ms. A motion computer runs its
command loop at a real-time priority, which runs it the moment it is due, ahead of every time-shared
process. :func:`raise_priority` asks Linux for ``SCHED_FIFO`` (POSIX 1003.1b, ``sched_setscheduler(2)``)
for the calling thread only, with ``SCHED_RESET_ON_FORK`` so that the processes the loop starts (the
log writer, the virtual machine, the viewer) stay time-shared.

Permitted to root, to a process with ``CAP_SYS_NICE``, or to a user whose ``RLIMIT_RTPRIO`` allows it
(``/etc/security/limits.conf``: ``@motion - rtprio 60``). ``auto`` (the driver's default) takes it
when permitted and says so either way; ``on`` refuses to run without it; ``off`` leaves the thread as
it is.

A real-time thread that never sleeps would take its core from every other process; Linux then lets the
others run for 50 ms in each second (``sched_rt_runtime_us``, the fair server), which would be a 50 ms
gap in the commands. So under a real-time priority the loop sleeps until :data:`REALTIME_SPIN` before
each tick instead of spinning the whole period: the wake-up of a real-time thread is immediate (its
timer slack is zero), and the core is free for the others most of the period.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator

#: the SCHED_FIFO priority (1-99): below the kernel's threaded interrupt handlers (50 by default), which
#: bring the telemetry in, and above every time-shared process
PRIORITY = 40
#: s of busy-waiting before each tick under a real-time priority (module docstring)
REALTIME_SPIN = 0.3e-3
MODES = ("auto", "on", "off")


class SchedulingError(RuntimeError):
    """``--realtime on`` and the operating system refused the real-time priority."""


def raise_priority(mode: str = "auto", priority: int = PRIORITY) -> tuple[bool, str]:
    """Ask for ``SCHED_FIFO`` at ``priority`` for the calling thread (module docstring).

    Returns ``(granted, what)``: whether the thread now runs at a real-time priority, and one line for
    the operator. Raises :class:`SchedulingError` when ``mode == "on"`` and it was refused."""
    if mode not in MODES:
        raise ValueError(f"realtime mode {mode!r}: expected one of {', '.join(MODES)}")
    if mode == "off":
        return False, "time-shared scheduling (--realtime off)"
    why = ""
    if not hasattr(os, "sched_setscheduler"):
        why = "this operating system has no sched_setscheduler"
    else:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO | getattr(os, "SCHED_RESET_ON_FORK", 0),
                                  os.sched_param(priority))
        except PermissionError:
            why = ("not permitted: run as root, give the interpreter CAP_SYS_NICE, or allow your user "
                   "an rtprio in /etc/security/limits.conf")
        except OSError as exc:
            why = f"refused ({exc.strerror})"
    if why:
        if mode == "on":
            raise SchedulingError(f"--realtime on: no real-time priority: {why}")
        return False, f"time-shared scheduling: no real-time priority ({why})"
    return True, (f"real-time scheduling (SCHED_FIFO {priority}), busy-waiting {REALTIME_SPIN * 1e3:g} ms "
                  "before each tick")


@contextlib.contextmanager
def realtime(mode: str = "auto", priority: int = PRIORITY) -> Iterator[tuple[bool, str]]:
    """:func:`raise_priority` for the ``with`` block, the thread's own policy restored after it (a loop
    run in a program that goes on must not leave it real-time)."""
    saved = (os.sched_getscheduler(0), os.sched_getparam(0)) if hasattr(os, "sched_getscheduler") else None
    try:
        yield raise_priority(mode, priority)
    finally:
        if saved is not None:
            try:
                os.sched_setscheduler(0, *saved)
            except OSError:
                pass


def current_policy() -> str:
    """The calling thread's policy: ``fifo``, ``rr`` or ``other`` (for the tests and the summary)."""
    p = os.sched_getscheduler(0) & ~getattr(os, "SCHED_RESET_ON_FORK", 0)
    return {os.SCHED_FIFO: "fifo", os.SCHED_RR: "rr"}.get(p, "other")
