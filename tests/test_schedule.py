"""The loop thread's real-time priority (motionbase.live.schedule), judged by what the operating system
reports of the thread, of a thread and a process it starts, and by what it refuses."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import threading

import pytest
from livetools import free_port

from motionbase.live.schedule import PRIORITY, SchedulingError, current_policy, raise_priority, realtime


def test_the_loop_thread_is_real_time_in_the_block_and_what_it_starts_is_not():
    """Inside ``realtime``: SCHED_FIFO at PRIORITY for this thread (as the kernel reports it); a thread
    and a process started there are time-shared (SCHED_RESET_ON_FORK: the log writer, the virtual
    machine and the viewer must not take the cores from the simulator); after it, the old policy."""
    assert current_policy() == "other"
    with realtime("auto") as (granted, what):
        if not granted:
            pytest.skip(f"this host refuses a real-time priority: {what}")
        assert os.sched_getscheduler(0) & ~os.SCHED_RESET_ON_FORK == os.SCHED_FIFO
        assert os.sched_getparam(0).sched_priority == PRIORITY
        seen = []
        th = threading.Thread(target=lambda: seen.append(os.sched_getscheduler(0)))
        th.start()
        th.join()
        child = subprocess.run([sys.executable, "-c", "import os; print(os.sched_getscheduler(0))"],
                               capture_output=True, text=True, check=True)
    assert seen == [os.SCHED_OTHER]
    assert int(child.stdout) == os.SCHED_OTHER
    assert current_policy() == "other" and os.sched_getparam(0).sched_priority == 0


def test_a_refused_priority_is_said_and_on_refuses_to_run(monkeypatch):
    def refuse(*args):
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    granted, what = raise_priority("auto")
    assert not granted and "not permitted" in what and "rtprio" in what
    with pytest.raises(SchedulingError, match="--realtime on"):
        raise_priority("on")
    assert raise_priority("off") == (False, "time-shared scheduling (--realtime off)")
    with pytest.raises(ValueError, match="expected one of auto, on, off"):
        raise_priority("fast")


def test_live_realtime_on_without_permission_exits_2_with_one_line():
    """The operating system itself refuses (the capability taken away with setpriv when run as root):
    ``live --realtime on`` says so in one line and exits 2 before the first command."""
    cmd = [sys.executable, "-m", "motionbase", "live", "--source", f"udp-json:{free_port()}", "--realtime",
           "on", "--duration", "1"]
    if os.geteuid() == 0:
        if shutil.which("setpriv") is None:
            pytest.skip("no setpriv to take CAP_SYS_NICE away from root")
        cmd = ["setpriv", "--bounding-set=-sys_nice", "--inh-caps=-sys_nice", *cmd]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "--realtime on: no real-time priority: not permitted" in lines[0], r.stderr
