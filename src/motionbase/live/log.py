"""The per-tick log of ``motionbase live``, streamed to disk by a process of its own: bounded memory,
nothing lost on a crash, no work on the loop's core.

The loop fills one preallocated chunk of rows (one second of ticks) at a time and hands each full
chunk, as raw bytes, down a non-blocking pipe to a writer process (off the real-time path, as the
virtual machine and the viewer are: formatting a second of rows takes milliseconds of the
interpreter, which a thread would take from the loop). The loop never waits: bytes the pipe cannot
take now go on the next ticks; chunks beyond ``queue_chunks`` waiting are counted as lost. The
writer appends every chunk to the file and flushes it to the disk, so after the loop's process is
killed outright the file holds every tick the writer received, up to the last whole second:

- ``.csv``: the header (written by the loop before its first command), then one line per tick
  (``state`` and ``guard`` by name, numbers as exact reprs), readable at any moment;
- ``.parquet``: the chunks go to an Arrow IPC stream beside it (``FILE.parquet.arrows``, readable up
  to its last whole chunk by ``pyarrow.ipc.open_stream`` after a crash), which becomes the Parquet
  file at a clean exit (and is removed then).

The writer also keeps what the summary needs, and reports it when the loop closes the pipe: the
largest share of each limit used while running or fading, and the smoothness of the commanded poses
over the whole run (:class:`motionbase.motion.RunningSmoothness`), so no tick stays in memory.
"""

from __future__ import annotations

import argparse
import fcntl
import json
import os
import struct
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["LogWriter", "LogStats", "log_columns"]

_F_SETPIPE_SZ = 1031
_HEAD = struct.Struct("<I")   # rows in the chunk that follows


def log_columns(machine) -> tuple[str, ...]:
    """The log's columns for ``machine``: time, state, the inputs the cueing used, pose, rates,
    accelerations, legs, leg rates, forces, packet age, what the guard did."""
    m = machine
    return (("t", "state", "fx", "fy", "fz", "p", "q", "r") + m.dof_names
            + tuple(f"d{d}" for d in m.dof_names) + tuple(f"dd{d}" for d in m.dof_names)
            + tuple(f"q{i}" for i in m.leg_names) + tuple(f"dq{i}" for i in m.leg_names)
            + tuple(f"f{i}" for i in m.leg_names) + ("age", "guard"))


@dataclass
class LogStats:
    """What the writer reports at the end: rows written, rows lost (the loop's side and the writer's),
    the writer's error if any, the limits' largest shares, the smoothness of the commands."""

    rows: int = 0
    lost: int = 0
    error: str | None = None
    shares: dict | None = None
    smoothness: dict | None = None


class LogWriter:
    """The loop's side (module docstring): ``row()`` to fill, ``commit()`` when filled, ``close()`` at
    the end. ``path`` ``None``: nothing written, the statistics still kept."""

    def __init__(self, machine, path: str | Path | None, chunk: int = 500, dt: float | None = None,
                 queue_chunks: int = 16) -> None:
        self.machine = machine
        self.columns = log_columns(machine)
        self.path = None if path is None else Path(path)
        self.chunk = max(1, int(chunk))
        self._buf = np.empty((self.chunk, len(self.columns)))
        self._k = 0
        self._pending = bytearray()
        self._limit = queue_chunks * (self._buf.nbytes + _HEAD.size)
        self.lost = 0
        self.detached = False
        self.stats = LogStats()
        if self.path is not None and self.path.suffix.lower() != ".parquet":
            # the file and its header now, before the first command goes out: the writer process
            # takes seconds to start on a loaded host, and a run killed in those seconds would
            # otherwise leave no file at all; the writer appends
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with open(self.path, "w") as fh:
                fh.write(",".join(self.columns) + "\n")
        fd, self._params_file = tempfile.mkstemp(prefix="motionbase-log-", suffix=".toml")
        with os.fdopen(fd, "w") as fh:
            fh.write(machine.params.to_toml())
        args = [sys.executable, "-m", "motionbase.live.log", "--params", self._params_file,
                "--columns", str(len(self.columns)), "--dt", repr(float(dt if dt else 1.0 / self.chunk))]
        if self.path is not None:
            args += ["--path", str(self.path)]
        # a session of its own: a Ctrl-C at the terminal is the loop's to handle; the writer ends when
        # the pipe closes (a killed loop closes it too) and writes everything it has received first
        self.proc = subprocess.Popen(args, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     start_new_session=True)
        self._fd = self.proc.stdin.fileno()
        try:
            fcntl.fcntl(self._fd, _F_SETPIPE_SZ, 1 << 20)
        except OSError:
            pass
        os.set_blocking(self._fd, False)

    def row(self) -> np.ndarray:
        """The next row to fill (a view of the current chunk)."""
        return self._buf[self._k]

    def commit(self) -> None:
        """The row from :meth:`row` is filled: the chunk goes when it is full; pending bytes go on."""
        self._k += 1
        if self._k == self.chunk:
            self._queue(self.chunk)
        elif self._pending:
            self._flush()

    def _queue(self, n: int) -> None:
        if len(self._pending) + n * self._buf.shape[1] * 8 > self._limit:
            self.lost += n
        else:
            self._pending += _HEAD.pack(n)
            self._pending += self._buf[:n].tobytes()
        self._k = 0
        self._flush()

    def _flush(self) -> None:
        try:
            k = os.write(self._fd, self._pending)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:   # the writer is gone: its error comes with close()
            self.lost += len(self._pending) // (8 * self._buf.shape[1])
            self._pending.clear()
            return
        del self._pending[:k]

    def close(self, wait: bool = True) -> LogStats:
        """Send what is left, wait for the writer, read its report. ``wait`` false (a second Ctrl-C:
        stop now): what the pipe takes at once is sent, and the writer finishes the file on its own
        (its own session) while this process exits; its report is not waited for."""
        if self._k:
            self._queue(self._k)
        if not wait:
            self._flush()
            self.lost += len(self._pending) // (8 * self._buf.shape[1])
            self._pending.clear()
            for f in (self.proc.stdin, self.proc.stdout):
                try:
                    f.close()
                except OSError:
                    pass
            self.stats = LogStats(0, self.lost, f"finished in the background by process {self.proc.pid}")
            self.detached = True
            return self.stats
        try:
            os.set_blocking(self._fd, True)
            if self._pending:
                os.write(self._fd, self._pending)
                self._pending.clear()
            self.proc.stdin.close()
        except OSError:
            pass
        out = self.proc.stdout.read()
        self.proc.wait()
        try:
            os.unlink(self._params_file)
        except OSError:
            pass
        try:
            rep = json.loads(out.decode().strip().splitlines()[-1])
        except (ValueError, IndexError):
            rep = {"rows": 0, "lost": 0, "error": f"the log writer ended with status {self.proc.returncode}"}
        self.stats = LogStats(rep.get("rows", 0), rep.get("lost", 0) + self.lost, rep.get("error"),
                              rep.get("shares"), rep.get("smoothness"))
        return self.stats

    def smoothness(self):
        """The smoothness of every command logged (after :meth:`close`), a
        :class:`motionbase.motion.Smoothness`, or ``None``."""
        from ..motion import Smoothness

        s = self.stats.smoothness
        if not s:
            return None
        return Smoothness(tuple(s["dof_names"]), *(np.asarray(s[k], float) for k in (
            "acceleration_max", "jerk_p99", "jerk_max", "flip_share", "head", "limit_acceleration",
            "limit_jerk")))

    def shares(self) -> dict[str, float]:
        """The largest share of each given limit used while running or fading (after :meth:`close`)."""
        return dict(self.stats.shares or {})


# ---------------------------------------------------------------------------- the writer process
class _Writer:
    def __init__(self, machine, path: Path | None, columns: int, dt: float) -> None:
        from ..motion import RunningSmoothness

        self.machine = machine
        self.cols = log_columns(machine)
        assert len(self.cols) == columns
        self.path = path
        self.smooth = RunningSmoothness(machine, dt)
        self.rows = 0
        self.error = None
        self.max = {}
        p = machine.params
        names = machine.dof_names
        self._j = names.index("heave") if "heave" in names else names.index("h")
        lo, hi = p.heave_range
        self._mid, self._half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        from ..machines import part

        legs = part(p, "cueing").leg_limits(p)   # the actuators' limits, whatever they are (legs, cranks)
        self._stroke, self._vmax, self._frange = legs["length_range"], legs["speed_max"], legs["force_range"]
        self._fh = self._ipc = None
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
            if path.suffix.lower() == ".parquet":
                import pyarrow as pa

                self._stream = path.with_name(path.name + ".arrows")
                self._schema = pa.schema([(c, pa.string() if c in ("state", "guard") else pa.float64())
                                          for c in self.cols])
                self._sink = pa.OSFile(str(self._stream), "wb")
                self._ipc = pa.ipc.new_stream(self._sink, self._schema)
            else:
                self._fh = open(path, "a", buffering=1 << 20)   # the loop wrote the header

    def add(self, R: np.ndarray) -> None:
        from ..guard import CODE_NAMES
        from .driver import STATES

        n = self.machine.n_dof
        self.smooth.update(R[:, 8:8 + n], R[:, 8 + n:8 + 2 * n], R[:, 8 + 2 * n:8 + 3 * n])
        self._shares(R)
        if self._fh is not None:
            self._fh.write("".join(f"{float(r[0])!r},{STATES[int(r[1])]},"
                                   + ",".join(repr(float(v)) for v in r[2:-1])
                                   + f",{CODE_NAMES[int(r[-1])]}\n" for r in R))
            self._fh.flush()
            os.fsync(self._fh.fileno())
        elif self._ipc is not None:
            import pyarrow as pa

            cols = [pa.array([STATES[int(v)] for v in R[:, k]]) if c == "state" else
                    pa.array([CODE_NAMES[int(v)] for v in R[:, k]]) if c == "guard" else pa.array(R[:, k])
                    for k, c in enumerate(self.cols)]
            self._ipc.write_batch(pa.record_batch(cols, schema=self._schema))
            self._sink.flush()
        self.rows += R.shape[0]

    def _shares(self, R: np.ndarray) -> None:
        R = R[(R[:, 1] == 2) | (R[:, 1] == 3)]   # running and fading: what the cueing used
        if R.shape[0] == 0:
            return
        m = self.machine
        n, legs = m.n_dof, m.n_legs
        o = 8 + 3 * n
        q, dq, f = R[:, o:o + legs], R[:, o + legs:o + 2 * legs], R[:, o + 2 * legs:o + 3 * legs]
        new = {"heave_range": float(np.max(np.abs(R[:, 8 + self._j] - self._mid)) / self._half)}
        if self._stroke is not None:
            a, b = self._stroke
            new["length_range"] = float(np.max(np.abs(q - 0.5 * (a + b))) / (0.5 * (b - a)))
        if self._vmax is not None:
            new["speed_max"] = float(np.max(np.abs(dq)) / self._vmax)
        if self._frange is not None:
            a, b = self._frange
            new["force_range"] = float(max(np.max(f) / b if b > 0 else 0.0,
                                           np.min(f) / a if a < 0 else 0.0))
        for k, v in new.items():
            self.max[k] = max(self.max.get(k, 0.0), v)

    def finish(self) -> dict:
        if self._fh is not None:
            self._fh.close()
        if self._ipc is not None:
            import pyarrow as pa
            import pyarrow.parquet as pq

            from ..tables import atomic_output

            self._ipc.close()
            self._sink.close()
            with pa.OSFile(str(self._stream), "rb") as f:
                table = pa.ipc.open_stream(f).read_all()
            with atomic_output(str(self.path)) as tmp:
                pq.write_table(table, tmp)
            self._stream.unlink()
        sm = self.smooth.result()
        smooth = None if sm is None else {
            "dof_names": list(sm.dof_names), "acceleration_max": sm.acceleration_max.tolist(),
            "jerk_p99": sm.jerk_p99.tolist(), "jerk_max": sm.jerk_max.tolist(),
            "flip_share": sm.flip_share.tolist(), "head": sm.head_rms_above_hz.tolist(),
            "limit_acceleration": sm.limits_acceleration.tolist(), "limit_jerk": sm.limits_jerk.tolist()}
        return {"rows": self.rows, "lost": 0, "error": self.error, "shares": self.max or None,
                "smoothness": smooth}


def _read_exact(stream, n: int) -> bytes | None:
    data = b""
    while len(data) < n:
        part = stream.read(n - len(data))
        if not part:
            return None
        data += part
    return data


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(prog="python -m motionbase.live.log")
    p.add_argument("--params", required=True)
    p.add_argument("--columns", type=int, required=True)
    p.add_argument("--dt", type=float, required=True)
    p.add_argument("--path")
    args = p.parse_args(argv)
    from ..machines import load_machine_params, machine_for

    params = load_machine_params(args.params)
    try:   # the loop's temporary copy, read: gone now, even if the loop is killed before it cleans up
        os.unlink(args.params)
    except OSError:
        pass
    w = _Writer(machine_for(params), Path(args.path) if args.path else None, args.columns, args.dt)
    stdin = sys.stdin.buffer
    lost = 0
    while True:
        head = _read_exact(stdin, _HEAD.size)
        if head is None:
            break
        (n,) = _HEAD.unpack(head)
        body = _read_exact(stdin, n * args.columns * 8)
        if body is None:
            lost += n
            break
        try:
            w.add(np.frombuffer(body, np.float64).reshape(n, args.columns))
        except Exception as exc:  # noqa: BLE001 - report it at the end; keep reading the pipe
            lost += n
            if w.error is None:
                w.error = f"{type(exc).__name__}: {exc}"
    rep = w.finish()
    rep["lost"] = lost
    try:   # the loop may have stopped at once (a second Ctrl-C) and not wait for the report
        print(json.dumps(rep), flush=True)
    except OSError:
        pass


if __name__ == "__main__":
    main()
