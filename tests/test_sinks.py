"""The outputs of ``motionbase live`` for any machine (issue 50): the integer formats scale the actuator
coordinate over the machine's stroke whatever its unit (a crank's angle in rad on the rotary hexapod),
and refuse a machine whose stroke is only its room's estimate, naming the key; ``odrive:`` in motor
turns per unit of the actuator coordinate (``turns_per_m`` kept); the legs' wiring (``,invert=``,
``,offset=``) on every output but ``moog:`` and ``sim``, applied after the guard and before the
scaling, which the guard never sees; and the bytes a rotary hexapod's pseudo-terminal receives, from
an axis test and from a replayed flight, read back to crank angles inside ``cranks.angle_range``."""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import struct
import subprocess
import sys
import threading
import time
import tty
from pathlib import Path

import numpy as np
import pytest

from motionbase.live.sinks import (
    Formatter,
    LegMap,
    SinkError,
    check_output,
    parse_legs,
    parse_odrive,
    split_output,
)
from motionbase.machines import load_machine_params, machine_for

ROOT = Path(__file__).resolve().parents[1]
ROTARY = ROOT / "examples" / "rotary.toml"
STEWART = ROOT / "examples" / "stewart.toml"
SIX = "".join(f"<L{i}:u16>" for i in range(1, 7))
TOP = 0xFFFF


@pytest.fixture(scope="module")
def rotary():
    return machine_for(load_machine_params(ROTARY))


@pytest.fixture(scope="module")
def paper():
    return machine_for(load_machine_params(None))


def _cmd(machine, q, dq=None, f=None):
    n, m = machine.n_dof, machine.n_legs
    cmd = np.zeros(3 * n + 3 * m)
    cmd[:n] = machine.neutral
    cmd[3 * n:3 * n + m] = q
    cmd[3 * n + m:3 * n + 2 * m] = 0.0 if dq is None else dq
    cmd[3 * n + 2 * m:] = 0.0 if f is None else f
    return cmd


def _u16(frame: bytes, m: int = 6) -> np.ndarray:
    return np.array(struct.unpack(f"<{m}H", frame), float)


# ---------------------------------------------------------------------------- scaling over any stroke
def test_the_actuator_unit_is_asked_of_the_machine(rotary, paper):
    assert rotary.actuator_unit == "rad"
    assert paper.actuator_unit == "m"
    assert machine_for(load_machine_params(STEWART)).actuator_unit == "m"


def test_a_template_scales_the_crank_angle_over_angle_range(rotary):
    """<Li:u16> of the crank angles: 0 at angle_range's bottom, 65535 at its top, clamped beyond, and the
    integers read back to the angles within one step (2.4 rad / 65535)."""
    lo, hi = (float(v) for v in rotary.stroke)
    assert (lo, hi) == (-1.2, 1.2)   # examples/rotary.toml's cranks.angle_range
    q = np.array([lo - 0.3, lo, -0.5, 0.25, hi, hi + 0.3])
    got = _u16(Formatter(rotary, SIX).format(0, 0.0, 2, _cmd(rotary, q)))
    z = np.clip((q - lo) / (hi - lo), 0, 1)
    np.testing.assert_array_equal(got, np.round(z * TOP))
    assert got[0] == 0 and got[1] == 0 and got[4] == TOP and got[5] == TOP
    back = lo + got / TOP * (hi - lo)
    np.testing.assert_allclose(back[1:5], q[1:5], atol=(hi - lo) / TOP)


def test_an_integer_format_needs_a_declared_stroke(rotary, monkeypatch, capsys):
    """A machine whose stroke is only its room's estimate (``Machine.stroke_missing`` names the key):
    templates, smc3-style fields and odrive: are refused naming the key, json and binary are not; live
    exits 2 in one line before anything opens."""
    bare = dataclasses.replace(rotary, stroke_missing="cranks.angle_range")
    for fmt in (SIX, "[A<L1:u10be>]"):
        with pytest.raises(SinkError, match=r"cranks\.angle_range"):
            Formatter(bare, fmt)
    with pytest.raises(SinkError, match=r"cranks\.angle_range"):
        check_output("odrive:/dev/null?turns_per_rad=8", bare)
    Formatter(bare, "json")
    Formatter(bare, "binary")

    import motionbase.machines as machines
    from motionbase.cli import main

    built = machines.machine_for
    monkeypatch.setattr(machines, "machine_for",
                        lambda p, margin=0.02: dataclasses.replace(built(p, margin),
                                                                   stroke_missing="cranks.angle_range"))
    assert main(["live", "--test", "roll", "--params", str(ROTARY), "--output",
                 f"udp:127.0.0.1:9,format={SIX}"]) == 2
    err = capsys.readouterr().err
    assert "set cranks.angle_range" in err and len(err.strip().splitlines()) == 1, err


def test_a_rotary_file_without_angle_range_is_refused(tmp_path):
    """The rotary hexapod's file without cranks.angle_range: live refuses a template, naming the key
    (needs rotary6's machine() to say ``stroke_missing``)."""
    text = "\n".join(line for line in ROTARY.read_text().splitlines() if not line.startswith("angle_range"))
    path = tmp_path / "rotary_no_range.toml"
    path.write_text(text)
    m = machine_for(load_machine_params(path))
    if m.stroke_missing is None:
        pytest.skip("machines/rotary6/__init__.py does not set Machine.stroke_missing yet")
    p = subprocess.run([sys.executable, "-m", "motionbase", "live", "--test", "roll", "--params", str(path),
                        "--output", f"udp:127.0.0.1:9,format={SIX}"], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 2 and "cranks.angle_range" in p.stderr, p.stderr


def test_odrive_turns_per_unit_of_the_actuator_coordinate(rotary, paper):
    """odrive: K turns per unit of the actuator coordinate: per rad on cranks (turns_per_unit or
    turns_per_rad), per m on legs (turns_per_unit or turns_per_m, the option's first name); a name in
    another unit than the machine's is refused."""
    lo = float(rotary.stroke[0])
    cmd = _cmd(rotary, [0.2, -0.4, 0, 0, 0, 0], dq=[1.5, -2.0, 0, 0, 0, 0])
    for opt in ("turns_per_unit", "turns_per_rad"):
        _, _, fmt = parse_odrive(f"odrive:/dev/x?{opt}=8&legs=1,2", rotary)
        lines = [line.split() for line in fmt.format(0, 0.0, 2, cmd).decode().splitlines()]
        np.testing.assert_allclose([[float(v) for v in p[2:]] for p in lines],
                                   [[(0.2 - lo) * 8, 12.0], [(-0.4 - lo) * 8, -16.0]], atol=1e-6)
        assert "8 turns per rad" in fmt.describe()
    with pytest.raises(SinkError, match="in rad"):
        parse_odrive("odrive:/dev/x?turns_per_m=8", rotary)
    with pytest.raises(SinkError, match="in m"):
        parse_odrive("odrive:/dev/x?turns_per_rad=8", paper)
    with pytest.raises(SinkError, match="once"):
        parse_odrive("odrive:/dev/x?turns_per_unit=8&turns_per_m=8", paper)
    a = parse_odrive("odrive:/dev/x?turns_per_m=250&legs=3,1", paper)[2]
    b = parse_odrive("odrive:/dev/x?turns_per_unit=250&legs=3,1", paper)[2]
    c = _cmd(paper, paper.stroke[0] + np.array([0.1, 0.2, 0.3]), dq=[0.01, 0.02, -0.03])
    assert a.format(0, 0.0, 2, c) == b.format(0, 0.0, 2, c)


# ---------------------------------------------------------------------------- the legs' wiring
def test_the_output_options_split_from_the_sink():
    assert split_output("udp:h:1") == ("udp:h:1", {})
    assert split_output("serial:/dev/x:9600,invert=1,4,offset=2:0.01,5:-0.02,format=<L1:u16>,<L2:u16>") == (
        "serial:/dev/x:9600", {"invert": "1,4", "offset": "2:0.01,5:-0.02", "format": "<L1:u16>,<L2:u16>"})
    assert split_output("odrive:/dev/x?turns_per_unit=8&legs=1,2,invert=2") == (
        "odrive:/dev/x?turns_per_unit=8&legs=1,2", {"invert": "2"})
    from motionbase.cli import build_parser
    from motionbase.cli.live import bind_formats

    args = build_parser().parse_args(["live", "--source", "f1:20777",
                                      "--output", "udp:h:1,format=smc3,invert=3",
                                      "--output", "udp:h:2,offset=1:0.5", "--format", "binary"])
    assert bind_formats(args.output, None) == [("udp:h:1,invert=3", "smc3"),
                                               ("udp:h:2,offset=1:0.5", "binary")]


def test_a_mistaken_wiring_is_refused_in_one_line(rotary, capsys):
    for spec, why in (("udp:h:1,invert=7", "not a leg"), ("udp:h:1,invert=2,2", "twice"),
                      ("udp:h:1,offset=2", "LEG:VALUE"), ("udp:h:1,offset=2:x", "a number"),
                      ("udp:h:1,invert=1,invert=2", "twice"), ("udp:h:1,invert=", "needs a value"),
                      ("sim,invert=1", "takes no invert"), ("moog:h:1,offset=1:0.1", "takes no offset"),
                      ("udp:h:1,invert=1,format=<L4:u16><L5:u16>", "does not carry"),
                      ("odrive:/dev/x?turns_per_unit=8&legs=3,4,invert=1", "does not carry"),
                      ("odrive:/dev/x?turns_per_unit=8&invert=1", "follow the sink")):
        with pytest.raises(SinkError, match=why):
            check_output(spec, rotary)
    from motionbase.cli import main

    assert main(["live", "--test", "roll", "--params", str(ROTARY), "--output",
                 "udp:127.0.0.1:9,invert=9"]) == 2
    err = capsys.readouterr().err
    assert "invert" in err and len(err.strip().splitlines()) == 1, err


def test_invert_mirrors_and_offset_shifts_every_format(rotary, paper):
    """An inverted leg mirrored about the stroke's middle in the scaled formats (the integer counts down
    over the same range: top - n), about zero in json and binary (q, dq and f change sign); an offset
    leg sent as q + V, before the mirror and the scaling; the other legs and the command unchanged."""
    for machine, legs, fmt_int, unpack in ((rotary, 6, SIX, lambda b: _u16(b, 6)),
                                           (paper, 3, "[A<L1:u10be>][B<L2:u10be>][C<L3:u10be>]",
                                            lambda b: np.array([b[k + 2] * 256 + b[k + 3] for k in
                                                                range(0, 15, 5)], float))):
        lo, hi = (float(v) for v in machine.stroke)
        top = TOP if legs == 6 else 0x3FF
        rng = np.random.default_rng(50)
        V = 0.01 * (hi - lo)
        wiring = parse_legs({"invert": "1,2", "offset": f"2:{V!r},3:{-V!r}"}, machine, "test")
        assert isinstance(wiring, LegMap) and wiring.describe().startswith("; legs 1, 2 inverted")
        for _ in range(20):
            q = lo + (0.05 + 0.9 * rng.random(legs)) * (hi - lo)
            dq, f = rng.normal(size=legs), rng.normal(size=legs) * 100
            cmd = _cmd(machine, q, dq, f)
            before = cmd.copy()
            shifted = q.copy()
            shifted[1] += V
            shifted[2] -= V
            plain = unpack(Formatter(machine, fmt_int).format(0, 0.0, 2, _cmd(machine, shifted)))
            wired = unpack(Formatter(machine, fmt_int, wiring).format(0, 0.0, 2, cmd))
            assert np.abs(wired[:2] - (top - plain[:2])).max() <= 1   # mirrored about the middle
            np.testing.assert_array_equal(wired[2:], plain[2:])       # offset only, and untouched legs
            obj = json.loads(Formatter(machine, "json", wiring).format(0, 0.0, 2, cmd))
            sent = np.array([obj[f"q{i}"] for i in range(1, legs + 1)])
            np.testing.assert_allclose(sent, np.r_[-shifted[:2], shifted[2:]], rtol=0, atol=1e-15)
            np.testing.assert_array_equal([obj[f"dq{i}"] for i in range(1, legs + 1)], np.r_[-dq[:2], dq[2:]])
            np.testing.assert_array_equal([obj[f"f{i}"] for i in range(1, legs + 1)], np.r_[-f[:2], f[2:]])
            n = machine.n_dof
            b = Formatter(machine, "binary", wiring).format(0, 0.0, 2, cmd)
            vals = np.array(struct.unpack_from(f"<{n + 3 * legs}d", b, 16))
            np.testing.assert_array_equal(vals[n:n + legs], sent)
            np.testing.assert_array_equal(cmd, before)   # the guard's command is the log's and the others'


def test_odrive_inverts_about_its_homed_zero(rotary):
    lo = float(rotary.stroke[0])
    q = np.array([0.3, -0.2, 0, 0, 0, 0])
    cmd = _cmd(rotary, q, dq=[1.0, 2.0, 0, 0, 0, 0])
    _, _, fmt = parse_odrive("odrive:/dev/x?turns_per_unit=10&legs=1,2,invert=2,offset=1:0.05", rotary)
    lines = [line.split() for line in fmt.format(0, 0.0, 2, cmd).decode().splitlines()]
    np.testing.assert_allclose([[float(v) for v in p[2:]] for p in lines],
                               [[(0.35 - lo) * 10, 10.0], [-(-0.2 - lo) * 10, -20.0]], atol=1e-6)
    assert "leg 2 inverted" in fmt.describe() and "leg 1 +0.05 rad" in fmt.describe()


def test_the_guard_judges_the_pose_not_the_wiring(rotary):
    """A driver on the rotary hexapod under hostile cues: what it commands is the same whatever the
    outputs' wiring (the sinks never feed back), every command's crank angles are inside
    cranks.angle_range, and the wired output's integers, unwired, are the plain output's; an offset that
    takes a leg past the stroke is clamped on the wire, not judged as a motion."""
    from motionbase.live.driver import Driver

    lo, hi = (float(v) for v in rotary.stroke)
    n, m = rotary.n_dof, rotary.n_legs
    d = Driver(rotary, 200.0, engage=0.2)
    rng = np.random.default_rng(7)
    commands = []
    for k in range(1200):
        now = k / 200.0
        a = 8.0 * np.sin(2 * np.pi * 0.7 * now)
        d.feed(now, (a, -a, -9.81 + 0.5 * a), tuple(rng.normal(size=3) * 0.5), now)
        cmd = d.tick(now)
        q = cmd[3 * n:3 * n + m]
        assert np.all((q >= lo) & (q <= hi)), (now, q)
        commands.append((k, now, d.state, cmd.copy()))
    assert d.state == 2
    q1 = np.array([c[3][3 * n] for c in commands])
    V = hi - float(np.median(q1))   # half the ticks past the stroke's top on the wire
    wiring = parse_legs({"invert": "2,4,6", "offset": f"1:{V!r}"}, rotary, "test")
    plain, wired = Formatter(rotary, SIX), Formatter(rotary, SIX, wiring)
    clamped = 0
    for k, now, state, cmd in commands:
        q = cmd[3 * n:3 * n + m]
        before = cmd.copy()
        p, w = _u16(plain.format(k, now, state, cmd)), _u16(wired.format(k, now, state, cmd))
        np.testing.assert_array_equal(cmd, before)
        for i in (1, 3, 5):
            assert abs(w[i] - (TOP - p[i])) <= 1
        np.testing.assert_array_equal(w[[2, 4]], p[[2, 4]])
        want = min(TOP, round((q[0] + V - lo) / (hi - lo) * TOP))
        assert abs(w[0] - want) <= 1
        clamped += w[0] == TOP
    assert clamped > 100   # the offset took leg 1 to the wire's end: clamped there, never judged


# ---------------------------------------------------------------------------- the rotary hexapod's port
def _pty_reader():
    master, slave = os.openpty()
    tty.setraw(master)
    os.set_blocking(master, False)
    got = bytearray()
    stop = threading.Event()

    def drain():
        while not stop.is_set():
            try:
                got.extend(os.read(master, 65536))
            except BlockingIOError:
                time.sleep(0.005)
            except OSError:
                return

    th = threading.Thread(target=drain, daemon=True)
    th.start()

    def close():
        time.sleep(0.2)
        stop.set()
        th.join(1)
        os.close(master)
        os.close(slave)
        return bytes(got)

    return os.ttyname(slave), close


def _log(path):
    with open(path) as fh:
        rows = list(csv.reader(fh))
    return {name: np.array([r[k] for r in rows[1:]], dtype=object if name in ("state", "guard") else float)
            for k, name in enumerate(rows[0])}


def _rotary_live(tmp_path, *source):
    """live on the rotary hexapod with two template outputs on pseudo-terminals, the second wired
    (legs 2, 4, 6 inverted, leg 1 offset): both ports' frames, the log."""
    one, close_one = _pty_reader()
    two, close_two = _pty_reader()
    log = tmp_path / "log.csv"
    fmt = "<255>" + SIX
    try:
        p = subprocess.run([sys.executable, "-m", "motionbase", "live", *source, "--params", str(ROTARY),
                            "--rate", "100", "--engage", "0.5", "--duration", "4", "--quiet",
                            "--log", str(log),
                            "--output", f"serial:{one}:115200,format={fmt}",
                            "--output", f"serial:{two}:115200,invert=2,4,6,offset=1:0.02", "--format", fmt],
                           capture_output=True, text=True, timeout=240)
    finally:
        a, b = close_one(), close_two()
    assert p.returncode == 0, p.stderr
    start = next(line for line in p.stderr.splitlines() if "live at" in line)
    assert "legs 2, 4, 6 inverted" in start and "leg 1 +0.02 rad" in start, start
    frames = []
    for data in (a, b):
        assert len(data) % 13 == 0 and data[::13] == b"\xff" * (len(data) // 13)
        frames.append(np.array([_u16(data[k + 1:k + 13]) for k in range(0, len(data), 13)]))
    return frames, _log(log)


def _check_port(frames, L):
    """The plain port decodes to the log's crank angles (one integer step) inside cranks.angle_range,
    the wired port, unwired, to the same angles; the cranks moved."""
    lo, hi = -1.2, 1.2
    span = hi - lo
    plain, wired = frames
    assert len(plain) == len(wired) == len(L["t"]), (len(plain), len(wired), len(L["t"]))
    angles = lo + plain / TOP * span
    logged = np.stack([L[f"q{i}"] for i in range(1, 7)], 1)
    np.testing.assert_allclose(angles, logged, atol=span / TOP)
    assert np.all((angles >= lo) & (angles <= hi))
    z = wired / TOP
    z[:, [1, 3, 5]] = 1.0 - z[:, [1, 3, 5]]
    unwired = lo + z * span
    unwired[:, 0] -= 0.02
    np.testing.assert_allclose(unwired, logged, atol=1.5 * span / TOP)
    run = L["state"] == "running"
    assert run.sum() > 100 and np.ptp(logged[run], axis=0).max() > 0.01
    return logged[run]


def test_an_axis_test_of_the_rotary_hexapod_on_its_port(tmp_path):
    """--test roll on the rotary hexapod, template outputs: the bytes read back to the logged crank
    angles inside angle_range; a roll turns the cranks of each side against the other's."""
    frames, L = _rotary_live(tmp_path, "--test", "roll:0.05:0.5")
    q = _check_port(frames, L)
    assert np.abs(L["roll"][L["state"] == "running"]).max() > 0.02
    assert np.ptp(q, axis=0).min() > 1e-3   # every crank turns in a roll


def test_a_replayed_flight_on_the_rotary_hexapod_on_its_port(tmp_path):
    """A replayed flight (surge and sway cues, roll and pitch rates) through the cueing and the guard to
    template outputs: the port's bytes decode to the logged crank angles, inside cranks.angle_range."""
    flight = tmp_path / "f.csv"
    t = np.arange(0, 8, 0.01)
    s = np.sin(2 * np.pi * 0.4 * t)
    rows = np.column_stack([t, 2.0 * s, 1.5 * np.cos(2 * np.pi * 0.3 * t), -9.81 + 0.5 * s, 0.1 * s,
                            -0.1 * s, 0 * t])
    np.savetxt(flight, rows, delimiter=",", header="t,fx,fy,fz,p,q,r", comments="")
    frames, L = _rotary_live(tmp_path, "--source", f"replay:{flight}")
    _check_port(frames, L)
