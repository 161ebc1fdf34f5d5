"""``motionbase live`` under faults and on its network surface: hostile packets mid-flight, lost
telemetry, signals, a loaded machine, senders not allowed, forged/unsigned/replayed control
datagrams, a fuzzed control port, a key file others can read."""

import json
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from livetools import Receiver, free_port, no_leftover_processes, start_live  # noqa: F401 (fixture)

from motionbase.live.control import sign
from motionbase.live.telemetry import encode_fgnetfdm
from motionbase.params import load_params
from motionbase.workspace import build_workspace

ROOT = Path(__file__).resolve().parents[1]
LIMITS = ROOT / "examples" / "limits.toml"


def packet(t, fx=0.0, q=0.0):
    return json.dumps({"t": t, "fx": fx, "fy": 0.0, "fz": -9.81, "p": 0.0, "q": q, "r": 0.0}).encode()


def send_flight(port, seconds, rate=60.0, src=("127.0.0.1", 0), hostile=False, stop=None):
    """A surge-and-pitch flight over udp-json; with ``hostile`` every 5th datagram is garbage."""
    rng = np.random.default_rng(5)
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(src)
    t0 = time.perf_counter()
    k = 0
    while time.perf_counter() - t0 < seconds and not (stop and stop.is_set()):
        t = k / rate
        s.sendto(packet(t, fx=2.0 * np.sin(0.5 * t), q=0.1 * np.sin(1.3 * t)), ("127.0.0.1", port))
        if hostile and k % 5 == 0:
            junk = [rng.bytes(int(rng.integers(1, 600))), packet(t)[:20], b'{"t": 1, "fx": NaN}',
                    json.dumps({"t": t + 0.001, "fx": float("nan"), "fy": 0, "fz": -9.81, "p": 0, "q": 0,
                                "r": 0}).encode(),
                    encode_fgnetfdm(0, 0, 0, 0, 0, (0, 0, -32.2), version=23),
                    json.dumps({"t": t + 0.002, "fx": 500.0, "fy": 0, "fz": -9.81, "p": 0, "q": 0,
                                "r": 0}).encode(),
                    packet(t - 3.0)]
            s.sendto(junk[(k // 5) % len(junk)], ("127.0.0.1", port))
        k += 1
        time.sleep(max(0.0, t0 + (k / rate) - time.perf_counter()))
    s.close()


def _motion_ok(rows):
    x = np.array([[r["h"], r["phi"], r["psi"]] for r in rows])
    dq = np.array([[r["dq1"], r["dq2"], r["dq3"]] for r in rows])
    f = np.array([[r["f1"], r["f2"], r["f3"]] for r in rows])
    p = load_params(LIMITS)
    assert np.abs(dq).max() <= p.speed_max
    assert p.force_range[0] <= f.min() and f.max() <= p.force_range[1]
    dt = np.diff([r["t"] for r in rows])
    # no jump: the legs move at most what the leg speed limit allows between two datagrams
    q = np.array([[r["q1"], r["q2"], r["q3"]] for r in rows])
    step = np.abs(np.diff(q, axis=0)).max(axis=1)
    k = int(np.argmax(step / dt))
    assert (step <= p.speed_max * dt * 1.01 + 1e-9).all(), (float(np.max(step / dt)), rows[k - 1:k + 2])
    from motionbase.workspace import check_poses

    assert check_poses(build_workspace(p), x).feasible.all()
    return x


def _fly_until(rx, port, done, what, src=("127.0.0.1", 0), timeout=30.0):
    """A flight sent until ``done(rx.states())`` (at most ``timeout`` s), then stopped."""
    stop = threading.Event()
    t = threading.Thread(target=send_flight, args=(port, timeout), kwargs={"src": src, "stop": stop})
    t.start()
    try:
        rx.wait_until(done, what, timeout)
    finally:
        stop.set()
        t.join()


def test_hostile_packets_lost_telemetry_and_sigint(tmp_path):
    src, out = free_port(), free_port()
    rx = Receiver(out)
    proc = start_live("--source", f"udp-json:{src}", "--output", f"udp:127.0.0.1:{out}",
                      "--params", str(LIMITS), "--park-after", "2", "--engage", "1.5", "--rate", "400",
                      "--log", str(tmp_path / "l.parquet"))
    rx.wait_for("parked")                     # ticking, parked, before any telemetry
    send_flight(src, 6.0, hostile=True)       # flight with garbage in it, then silence
    rx.wait_until(lambda s: s[-1] == "parked" and "parking" in s, "fading -> parking -> parked")
    states_after_loss = rx.states()
    _fly_until(rx, src, lambda s: s.count("running") == 2, "telemetry again: engaging, running")
    proc.send_signal(signal.SIGINT)          # while running: parks, exits 0
    _, err = proc.communicate(timeout=30)
    rx.close()
    assert proc.returncode == 0, err
    assert states_after_loss == ["parked", "engaging", "running", "fading", "parking", "parked"]
    assert rx.states()[-3:] == ["running", "parking", "parked"]
    x = _motion_ok(rx.rows)
    from motionbase.machines import machine_for

    np.testing.assert_allclose(x[-1], machine_for(load_params(LIMITS)).park, atol=1e-9)
    for reason in ("malformed", "non-finite", "specific force > 10 g", "out of order"):
        assert reason in err, err
    import pyarrow.parquet as pq

    log = pq.read_table(tmp_path / "l.parquet").to_pydict()
    assert set(log["state"]) == {"parked", "engaging", "running", "fading", "parking"}
    fx = np.array(log["fx"])
    assert np.isfinite(fx).all() and np.abs(fx).max() <= 2.0 + 1e-9  # no garbage reached the filter


@pytest.mark.realtime
def test_second_sigint_exits_at_once():
    src = free_port()
    proc = start_live("--source", f"udp-json:{src}", "--engage", "5")
    send_flight(src, 1.0)
    proc.send_signal(signal.SIGINT)
    time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    t0 = time.time()
    proc.wait(timeout=10)
    waited = time.time() - t0   # the process itself (its log writer may finish the file after it)
    _, err = proc.communicate(timeout=10)
    assert waited < 3 and proc.returncode == 130 and "second interrupt" in err, (waited, err)


def test_loaded_machine_keeps_every_limit():
    """Two busy processes on the two cores: ticks are late (overruns counted), commands stay inside."""
    src, out = free_port(), free_port()
    rx = Receiver(out)
    proc = start_live("--source", f"udp-json:{src}", "--output", f"udp:127.0.0.1:{out}",
                      "--params", str(LIMITS), "--engage", "1", "--duration", "6")
    hog = "import time\nt = time.time()\nwhile time.time() - t < 6: pass"
    hogs = [subprocess.Popen([sys.executable, "-c", hog]) for _ in range(2)]
    send_flight(src, 5.0)
    _, err = proc.communicate(timeout=40)
    for h in hogs:
        h.wait()
    rx.close()
    assert proc.returncode == 0, err
    assert "overruns" in err
    _motion_ok(rx.rows)


# ---------------------------------------------------------------------------- the network surface
def test_only_the_allowed_sender_engages():
    src, out = free_port(), free_port()
    rx = Receiver(out)
    proc = start_live("--source", f"udp-json:0.0.0.0:{src}", "--allow", "127.0.0.3", "--output",
                      f"udp:127.0.0.1:{out}", "--engage", "0.5")
    rx.wait_for("parked")
    send_flight(src, 1.5, src=("127.0.0.2", 0))  # a stranger: never engages
    stranger_states = rx.states()
    _fly_until(rx, src, lambda s: "running" in s, "the allowed sender: engaging, running",
               src=("127.0.0.3", 0))
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    rx.close()
    assert stranger_states == ["parked"]
    assert "engaging" in rx.states() and "running" in rx.states()
    assert "sender not allowed" in err and "127.0.0.2" in err


def _key(tmp_path, mode=0o600):
    k = tmp_path / "key"
    k.write_text("0123456789abcdef0123456789abcdef\n")
    k.chmod(mode)
    return k


def test_keyed_control(tmp_path):
    key = _key(tmp_path)
    src, out, ctl = free_port(), free_port(), free_port()
    rx = Receiver(out)
    proc = start_live("--source", f"udp-json:{src}", "--output", f"udp:127.0.0.1:{out}", "--engage", "0.5",
                      "--control", f"127.0.0.1:{ctl}", "--control-key", str(key))
    stop = threading.Event()
    flight = threading.Thread(target=send_flight, args=(src, 30.0), kwargs={"stop": stop})
    flight.start()
    time.sleep(2.0)
    c = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    k = key.read_bytes().strip()
    now = time.time_ns()
    forged = json.dumps({"cmd": "stop", "nonce": now, "mac": "0" * 64}).encode()
    unsigned = json.dumps({"cmd": "stop", "nonce": now}).encode()
    other_key = sign(b"not the key at all!!", "stop", now, ctl)
    rng = np.random.default_rng(2)
    fuzz = [rng.bytes(int(n)) for n in rng.integers(1, 2000, 30)] + [
        b"x" * 60000, b"[]", b"null", b'{"cmd": 5}', b'{"cmd": "stop", "nonce": "1", "mac": 7}',
        b'{"cmd": "launch", "nonce": 99, "mac": "ab"}', json.dumps({"cmd": "stop", "nonce": True}).encode()]
    for d in [forged, unsigned, other_key, *fuzz]:
        c.sendto(d, ("127.0.0.1", ctl))
    time.sleep(1.0)
    running_before = rx.states()[-1]
    park = sign(k, "park", time.time_ns(), ctl)
    c.sendto(park, ("127.0.0.1", ctl))  # accepted: parks and holds
    time.sleep(2.5)
    held = rx.states()[-1]
    c.sendto(sign(k, "engage", time.time_ns(), ctl), ("127.0.0.1", ctl))
    time.sleep(1.5)
    engaged_again = rx.states()[-1]
    c.sendto(park, ("127.0.0.1", ctl))  # replayed: refused
    time.sleep(0.5)
    c.sendto(sign(k, "stop", time.time_ns(), ctl), ("127.0.0.1", ctl))
    _, err = proc.communicate(timeout=30)
    stop.set()
    flight.join()
    rx.close()
    assert running_before == "running"
    assert held == "parked" and engaged_again == "running"
    assert proc.returncode == 0 and rx.states()[-2:] == ["parking", "parked"]
    for reason in ("bad mac", "no mac", "replayed nonce", "unknown cmd", "not JSON"):
        assert reason in err, (reason, err)
    assert "control: stop from 127.0.0.1" in err


def test_key_file_and_control_address_refused(tmp_path, capsys):
    from motionbase.cli import main

    key = _key(tmp_path, 0o644)
    for argv, expect in (
        (["live", "--source", "udp-json:5999", "--control", "5998", "--control-key", str(key)], "too open"),
        (["live", "--source", "udp-json:5999", "--control", "0.0.0.0:5998"], "needs --control-key"),
        (["live", "--source", "nope:1"], "expected one of"),
        (["live", "--source", "udp-json:99999"], "port must be"),
        (["live", "--source", "udp-json:5999", "--output", "serial:/dev/does-not-exist"], "cannot open"),
        (["live", "--source", "udp-json:5999", "--output", "udp:127.0.0.1:9", "--format", "<L9:u16>"],
         "legs 1 to 3"),
    ):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert expect in err and len(err.strip().splitlines()) == 1, err
    busy = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    busy.bind(("127.0.0.1", 0))
    port = busy.getsockname()[1]
    p = subprocess.run([sys.executable, "-m", "motionbase", "live", "--source", f"udp-json:{port}"],
                       capture_output=True, text=True, timeout=60)
    busy.close()
    assert p.returncode == 2 and "busy" in p.stderr and len(p.stderr.strip().splitlines()) == 1


def test_live_control_sender(tmp_path):
    key = _key(tmp_path)
    r = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    r.bind(("127.0.0.1", 0))
    r.settimeout(5)
    from motionbase.cli import main

    to = f"127.0.0.1:{r.getsockname()[1]}"
    assert main(["live-control", "--to", to, "--control-key", str(key), "park"]) == 0
    import hashlib
    import hmac

    obj = json.loads(r.recv(1024))
    r.close()
    port = int(to.rsplit(":", 1)[1])
    # the MAC binds the command, the nonce and the port it is for (docs/live.md, "Control")
    want = hmac.new(key.read_bytes().strip(), f"motionbase-control:{port}:park:{obj['nonce']}".encode(),
                    hashlib.sha256).hexdigest()
    assert obj["cmd"] == "park" and obj["mac"] == want and abs(obj["nonce"] - time.time_ns()) < 60e9


pytestmark = pytest.mark.filterwarnings("ignore::ResourceWarning")


def test_a_signed_park_from_the_operator_gets_through_when_allow_names_the_simulator(tmp_path):
    """--allow names the simulator (127.0.0.3); the operator signs a park from 127.0.0.1: the machine
    parks (--allow used to silence the control port too: "sender not allowed" while it kept running).
    --control-allow then restricts the control port on its own."""
    key = _key(tmp_path)
    src, out, ctl = free_port(), free_port(), free_port()
    rx = Receiver(out)
    proc = start_live("--source", f"udp-json:0.0.0.0:{src}", "--allow", "127.0.0.3", "--output",
                      f"udp:127.0.0.1:{out}", "--engage", "0.5", "--control", f"127.0.0.1:{ctl}",
                      "--control-key", str(key))
    rx.wait_for("parked")
    stop = threading.Event()
    flight = threading.Thread(target=send_flight, args=(src, 60.0),
                              kwargs={"src": ("127.0.0.3", 0), "stop": stop})
    flight.start()
    try:
        rx.wait_for("running")
        c = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        c.bind(("127.0.0.1", 0))
        c.sendto(sign(key.read_bytes().strip(), "park", time.time_ns(), ctl), ("127.0.0.1", ctl))
        rx.wait_until(lambda s: s[-2:] == ["parking", "parked"], "the operator's park")
    finally:
        stop.set()
        flight.join()
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    rx.close()
    assert "control: park from 127.0.0.1" in err and "1 commands accepted, 0 refused" in err
    # --control-allow restricts the control port: another operator's address is refused
    src, ctl = free_port(), free_port()
    proc = start_live("--source", f"udp-json:{src}", "--control", f"127.0.0.1:{ctl}", "--control-key",
                      str(key), "--control-allow", "127.0.0.5")
    c.sendto(sign(key.read_bytes().strip(), "stop", time.time_ns(), ctl), ("127.0.0.1", ctl))
    time.sleep(1.0)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    assert "refused from 127.0.0.1" in err and "sender not allowed" in err
