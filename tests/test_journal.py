"""The journal's write lock (motionbase.journal.KernelLock), judged by the kernel itself: a second
flock(2) on the lock file, asked without waiting, is refused while a holder lives and granted the
moment the holder is SIGKILLed (the optimisation killed and resumed is tests/test_sweep.py's)."""

from __future__ import annotations

import fcntl
import os
import signal
import subprocess
import sys

from motionbase.journal import KernelLock

_HOLD = """
import sys, time
from motionbase.journal import KernelLock
lock = KernelLock(sys.argv[1])
lock.acquire()
print("held", flush=True)
time.sleep(600)
"""


def _free(path: str) -> bool:
    """Whether the kernel grants an exclusive flock on ``path`` now (asked without waiting)."""
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    else:
        fcntl.flock(fd, fcntl.LOCK_UN)
        return True
    finally:
        os.close(fd)


def test_a_killed_holder_leaves_the_journal_unlocked(tmp_path):
    journal = str(tmp_path / "study.journal")
    proc = subprocess.Popen([sys.executable, "-c", _HOLD, journal], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "held"
        assert not _free(journal + ".flock")        # another process is kept out while it lives
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert _free(journal + ".flock")                # released by the kernel with its holder


def test_a_release_frees_what_its_acquisition_took(tmp_path):
    lock = KernelLock(str(tmp_path / "j"))
    assert lock.acquire()
    assert not _free(lock.path)
    lock.release()
    assert _free(lock.path)
    lock.release()                                  # a release without a hold does nothing
    assert _free(lock.path)
