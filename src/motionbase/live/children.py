"""Sinks that run in a process of their own, off the real-time path: the virtual machine and the viewer.

The loop sends each a small datagram on loopback (``<I d B 3x 18d``: seq, t, state, then the
command's pose, rate and acceleration in six slots each, a 3-DOF machine's in the first three of
each); the child does its slow work (a stiff hydraulic plant,
a browser scene) on the other core and never delays a tick. A datagram with ``seq =
0xFFFFFFFF`` ends the child, which then reports.

- :class:`SimSink` (``--output sim``): the closed-loop plant of :mod:`motionbase.control`
  (hydraulic legs, computed torque with the hydraulic force loop, by default) fed with the
  commands as its reference, stepped over each command's interval: tracking error, chamber
  pressures and the forces the actuators really apply are logged (``--sim-log``) and
  summarised, so a command stream is judged against actuator dynamics before it meets a
  machine.
- :class:`ViewSink` (``--view``): the meshcat viewer following the machine at about 30 frames/s (the
  paper's machine or the Stewart platform, by the parameter file).
"""

from __future__ import annotations

import argparse
import math
import os
import socket
import struct
import subprocess
import sys
import time

import numpy as np

__all__ = ["SimSink", "ViewSink", "PACKET"]

PACKET = struct.Struct("<IdB3x18d")
#: where the pose, rate and acceleration start in the packet's 18 numbers
_X, _DX, _DDX = 0, 6, 12
_END = 0xFFFFFFFF


class _ChildSink:
    module = ""

    def __init__(self, args: list[str], every: int = 1, n_dof: int = 3) -> None:
        self.n_dof = int(n_dof)
        self._vals = np.zeros(18)
        self.rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.rx.bind(("127.0.0.1", 0))
        port = self.rx.getsockname()[1]
        self.rx.close()  # the child binds it; a race with another program is reported by the child
        # in a session of its own: a Ctrl-C at the terminal reaches the loop, which parks and then ends
        # the child with its end datagram (the child sees the whole park and writes its log)
        self.proc = subprocess.Popen([sys.executable, "-m", "motionbase.live.children", self.module,
                                      "--port", str(port), *args], stdin=subprocess.DEVNULL,
                                     stdout=subprocess.PIPE, text=True, start_new_session=True)
        # wait until the child has bound its port and compiled what it runs (a cold numba cache
        # takes tens of seconds): commands sent before would be lost
        try:
            line = self.proc.stdout.readline().split()
        except BaseException:   # interrupted while the child starts: it goes with us
            self.proc.kill()
            self.proc.wait()
            self.proc.stdout.close()
            raise
        if line != ["ready", str(self.n_dof)]:
            self.proc.kill()
            self.proc.wait()
            if line[:1] == ["ready"]:   # a child reading other slots would follow a wrong pose
                raise OSError(f"the {self.module} process reads {line[1:]} pose coordinates per command, "
                              f"the machine has {self.n_dof}")
            raise OSError(f"the {self.module} process did not start")
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setblocking(False)
        self.sock.connect(("127.0.0.1", port))
        self.every = max(1, int(every))
        self.dropped = 0
        self._buf = bytearray(PACKET.size)

    def send(self, seq: int, t: float, state: int, cmd: np.ndarray) -> None:
        if seq % self.every:
            return
        n, v = self.n_dof, self._vals
        v[_X:_X + n], v[_DX:_DX + n], v[_DDX:_DDX + n] = cmd[:n], cmd[n:2 * n], cmd[2 * n:3 * n]
        PACKET.pack_into(self._buf, 0, seq % _END, t, state, *v)   # never the end marker
        try:
            self.sock.send(self._buf)
        except OSError:
            self.dropped += 1

    def close(self, timeout: float = 30.0) -> None:
        try:
            self.sock.send(PACKET.pack(_END, 0.0, 0, *np.zeros(18)))
        except OSError:
            pass
        try:
            self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self.sock.close()
        self.proc.stdout.close()


class SimSink(_ChildSink):
    """``--output sim``: the virtual machine (module docstring)."""

    module = "sim"

    def __init__(self, params_path: str | None, actuator: str = "hydraulic", log: str | None = None,
                 n_dof: int = 3) -> None:
        args = ["--actuator", actuator] + (["--params", params_path] if params_path else []) \
            + (["--log", log] if log else [])
        super().__init__(args, n_dof=n_dof)
        self.actuator = actuator

    def describe(self) -> str:
        return f"sim ({self.actuator} legs, computed torque, in process {self.proc.pid})"


class ViewSink(_ChildSink):
    """``--view``: the machine in the browser (module docstring)."""

    module = "view"

    def __init__(self, params_path: str | None, rate: float, n_dof: int = 3, host: str = "127.0.0.1") -> None:
        super().__init__((["--params", params_path] if params_path else []) + ["--view-host", host],
                         every=int(round(rate / 30.0)), n_dof=n_dof)

    def describe(self) -> str:
        return "viewer (meshcat, 30 frames/s)"


# ---------------------------------------------------------------------------- the children
def _bind(port: int) -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", port))
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    sock.settimeout(1.0)
    return sock


def _ready(n: int) -> None:
    """Tell the parent the port is bound and the kernels compiled, and how many pose coordinates the
    child reads from each datagram (the parent checks it against its machine's)."""
    print(f"ready {n}", flush=True)


def _receive(sock: socket.socket):
    """The loop's datagrams until the end one, or until the loop's process is gone (a killed parent
    sends no end: seen, a viewer left running for good after its ``live`` was killed)."""
    parent = os.getppid()
    while True:
        try:
            data = sock.recv(1024)
        except TimeoutError:
            if os.getppid() != parent:
                return
            continue
        if len(data) != PACKET.size:
            continue
        v = PACKET.unpack(data)
        if v[0] == _END:
            return
        yield v


def _machine(args: argparse.Namespace):
    """The parameter file's machine (any machine's, by its ``machine`` key): its parameters, the number of
    its pose coordinates and their names."""
    from ..machines import load_machine_params, machine_for

    params = load_machine_params(args.params)
    names = tuple(machine_for(params).dof_names)
    return params, len(names), names


def _run_sim(args: argparse.Namespace) -> None:
    from ..control.controllers import Reference, Sensor, make_controller
    from ..control.plant import build_plant

    sock = _bind(args.port)
    params, n, names = _machine(args)
    plant = build_plant(params, args.actuator)
    ctrl = make_controller("ctc", params, plant, rate=500.0)
    sensor = Sensor()
    ref = Reference()
    s0, _ = plant.rest_state(np.asarray(params.neutral_pose))  # compile the plant's kernels now
    plant.step(s0.copy(), plant.rest_state(s0[:n])[1], 0.002)
    _ready(n)
    s = None
    rows = []
    t_prev = None
    for _, t, state, *c in _receive(sock):
        x = np.array(c[_X:_X + n])
        if s is None:
            s, _ = plant.rest_state(x)
            if hasattr(ctrl, "start"):
                ctrl.start(plant.forces(s, plant.rest_state(s[:n])[1]))
            t_prev = t
            continue
        dt = t - t_prev
        if not dt > 0:
            continue
        t_prev = t
        ref.x, ref.dx, ref.ddx = x, np.array(c[_DX:_DX + n]), np.array(c[_DDX:_DDX + n])
        m = sensor.measure(plant, s, dt, check=False)
        u = ctrl.update(t, m, ref)
        plant.step(s, u, dt, check=False)
        if not np.isfinite(s).all():
            print("motionbase: sim: the virtual machine's closed loop diverged", file=sys.stderr, flush=True)
            return
        mm = plant.measure(s)
        pa = mm.pa if mm.pa is not None else np.full(n, np.nan)
        pb = mm.pb if mm.pb is not None else np.full(n, np.nan)
        rows.append([t, state, *x, *s[:n], *plant.f, *pa, *pb])
    if not rows:
        print("motionbase: sim: no commands received", file=sys.stderr, flush=True)
        return
    R = np.array(rows)
    err = R[:, 2:2 + n] - R[:, 2 + n:2 + 2 * n]
    lin = [j for j, u in enumerate(plant.dof_units) if u == "m"]
    rot = [j for j, u in enumerate(plant.dof_units) if u == "rad"]
    mmerr = 1e3 * np.abs(err[:, lin]).max()
    mrad = 1e3 * np.abs(err[:, rot]).max()
    axes = plant.axis_names
    hydraulic = args.actuator == "hydraulic"
    f = R[:, 2 + 2 * n:2 + 3 * n]
    pmax = np.nanmax(R[:, 2 + 3 * n:2 + 5 * n]) if hydraulic else math.nan
    msg = (f"sim: {args.actuator} legs under computed torque followed {len(R)} commands: tracking error max "
           f"{mmerr:.3f} mm in {'/'.join(axes[j] for j in lin)}, {mrad:.3f} mrad in "
           f"{'/'.join(axes[j] for j in rot)}; applied leg forces {f.min() / 1e3:.2f} to "
           f"{f.max() / 1e3:.2f} kN")
    if math.isfinite(pmax):
        msg += f"; chamber pressure max {pmax / 1e5:.1f} bar"
    print(f"motionbase: {msg}", file=sys.stderr, flush=True)
    if args.log:
        from ..tables import write_table

        legs = range(1, n + 1)
        cols = (["t", "state", *(f"{a}_ref" for a in names), *names, *(f"f{i}" for i in legs),
                 *(f"pa{i}" for i in legs), *(f"pb{i}" for i in legs)])
        write_table(args.log, {c: R[:, k] for k, c in enumerate(cols)})


def _run_view(args: argparse.Namespace) -> None:
    from ..viz import visualizer_for

    sock = _bind(args.port)
    params, n, _ = _machine(args)
    with visualizer_for(params, host=args.view_host) as viz:
        print(f"motionbase: viewer at {viz.url}", file=sys.stderr, flush=True)
        _ready(n)
        last = 0.0
        for _, _, _, *c in _receive(sock):
            now = time.perf_counter()
            if now - last < 0.025:
                continue
            last = now
            viz.display(np.array(c[_X:_X + n]))


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(prog="python -m motionbase.live.children")
    p.add_argument("kind", choices=("sim", "view"))
    p.add_argument("--port", type=int, required=True)
    p.add_argument("--params")
    p.add_argument("--actuator", default="hydraulic")
    p.add_argument("--log")
    p.add_argument("--view-host", default="127.0.0.1")
    args = p.parse_args(argv)
    try:
        os.nice(10)  # the loop's process comes first when both cores are busy
    except OSError:
        pass
    try:
        (_run_sim if args.kind == "sim" else _run_view)(args)
    except (KeyboardInterrupt, BrokenPipeError):   # the parent gone before the run began (an early
        try:                                       # SIGTERM): nothing to say, nobody to say it to
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except OSError:
            pass


if __name__ == "__main__":
    main()
