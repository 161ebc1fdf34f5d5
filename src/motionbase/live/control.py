"""Who may move the machine: the operator's control port, keyed with HMAC-SHA256.

A control datagram is one JSON object ``{"cmd": "engage"|"park"|"stop", "nonce": N, "mac":
HEX}`` with ``mac = HMAC-SHA256(key, "motionbase-control:<port>:<cmd>:<nonce>")`` in lowercase
hex, the key being the key file's bytes with surrounding white space stripped, ``port`` the
control port the datagram is for (a datagram signed for one machine's port is refused by
another's on the same key), and ``nonce`` the sender's wall clock in nanoseconds since the epoch
(:func:`sign` builds one; ``motionbase live-control`` sends it). The receiver takes a nonce only
when it lies within ``WINDOW_S`` (5 s) of its own clock and above every nonce accepted before: a
datagram recorded in an earlier run is stale, one replayed in this run is old, and a nonce from
the future (a fast clock, a forgery that cannot be signed anyway) is refused without becoming the
bar, so it locks nothing out. The two clocks must agree to within the window (NTP on both). A
datagram with a wrong or missing ``mac``, an unknown ``cmd``, a stale, future, replayed or older
``nonce``, from a sender not allowed, too long or not JSON is refused and counted under its reason;
none changes the state, none can stop the loop. An accepted one is logged with its sender. At most
a budget of datagrams is read per tick (a flood waits in the socket, or is dropped by the kernel).

Without a key the port must bind to ``127.0.0.1`` (then unkeyed local commands are taken,
with a warning). A key file that other users can read or write is refused, as ``ssh``
refuses such a private key.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import socket
import stat
import time
from collections import Counter
from pathlib import Path

from .sources import SourceError, bind_udp

__all__ = ["ControlError", "ControlPort", "read_key", "sign", "send_command", "COMMANDS", "WINDOW_S"]

COMMANDS = ("engage", "park", "stop")
_MAX = 1024
#: how far a nonce (the sender's clock, ns) may lie from the receiver's clock (s)
WINDOW_S = 5.0


class ControlError(ValueError):
    """A control port or key cannot be used (the message says why)."""


def read_key(path: str | Path) -> bytes:
    """The key of a key file (surrounding white space stripped); refused when others may read it."""
    p = Path(path)
    try:
        st = p.stat()
        data = p.read_bytes()
    except OSError as exc:
        raise ControlError(f"--control-key {path}: cannot read ({exc.strerror or exc})") from None
    if not stat.S_ISREG(st.st_mode):
        raise ControlError(f"--control-key {path}: not a file")
    if st.st_mode & 0o077:
        raise ControlError(f"--control-key {path}: permissions {stat.S_IMODE(st.st_mode):04o} are too open; "
                           f"the key must be readable by its owner only (chmod 600 {path})")
    key = data.strip()
    if len(key) < 16:
        raise ControlError(f"--control-key {path}: the key has {len(key)} bytes; use at least 16 "
                           "(e.g. head -c 32 /dev/urandom | base64 > KEYFILE)")
    return key


def _mac(key: bytes, port: int, cmd: str, nonce: int) -> str:
    return hmac.new(key, f"motionbase-control:{port}:{cmd}:{nonce}".encode(), hashlib.sha256).hexdigest()


def sign(key: bytes, cmd: str, nonce: int, port: int) -> bytes:
    """The datagram for ``cmd`` with ``nonce`` (the wall clock in ns) for the control port ``port``,
    signed with ``key``."""
    return json.dumps({"cmd": cmd, "nonce": nonce, "mac": _mac(key, port, cmd, nonce)}).encode()


class ControlPort:
    """The operator's UDP port (module docstring); :meth:`poll` hands accepted commands to the
    driver's :meth:`~motionbase.live.driver.Driver.request`."""

    def __init__(self, host: str, port: int, key: bytes | None, allow: frozenset[str] | None = None,
                 log=None, clock_ns=time.time_ns) -> None:
        if key is None and host != "127.0.0.1":
            raise ControlError(f"--control {host}:{port}: a control port on another address than 127.0.0.1 "
                               "needs --control-key FILE")
        try:
            self.sock = bind_udp(host, port, "--control")
        except SourceError as exc:
            raise ControlError(str(exc)) from None
        self.key = key
        self.allow = allow
        self.nonce = -1
        self.clock_ns = clock_ns
        self.refused: Counter[str] = Counter()
        self.accepted: list[tuple[float, str, str]] = []
        self.log = log or (lambda msg, kind=None: None)   # (line, kind): see live.messages
        self.address = self.sock.getsockname()

    def describe(self) -> str:
        keyed = "keyed (HMAC-SHA256)" if self.key is not None else "unkeyed, local only"
        return f"control on udp {self.address[0]}:{self.address[1]}, {keyed}"

    def _say(self, msg: str, kind: str | None = None) -> None:
        try:   # logging cannot stop the loop (a dead terminal raises BrokenPipeError)
            self.log(msg, kind)
        except Exception:  # noqa: BLE001
            pass

    def _refuse(self, reason: str, addr) -> None:
        self.refused[reason] += 1   # a flood is one line a second per reason (the summary counts all)
        self._say(f"control: refused from {addr[0]}:{addr[1]}: {reason}", f"control refused ({reason})")

    def poll(self, now: float, driver, budget: int = 32) -> None:
        for _ in range(budget):
            try:
                data, addr = self.sock.recvfrom(65536)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return
            try:
                self._handle(data, addr, now, driver)
            except Exception:  # noqa: BLE001 - a control datagram must never stop the loop
                self._refuse("malformed", addr)

    def _handle(self, data: bytes, addr, now: float, driver) -> None:
        if self.allow is not None and addr[0] not in self.allow:
            return self._refuse("sender not allowed", addr)
        if len(data) > _MAX:
            return self._refuse("too long", addr)
        if b"{" not in data[:16]:   # garbage refused before the JSON reader (an object opens early)
            return self._refuse("not JSON", addr)
        try:
            obj = json.loads(data)
        except (ValueError, UnicodeDecodeError):
            return self._refuse("not JSON", addr)
        if not isinstance(obj, dict):
            return self._refuse("not a JSON object", addr)
        cmd, nonce, mac = obj.get("cmd"), obj.get("nonce"), obj.get("mac")
        if cmd not in COMMANDS:
            return self._refuse("unknown cmd", addr)
        if self.key is not None:
            if isinstance(nonce, bool) or not isinstance(nonce, int):
                return self._refuse("no nonce", addr)
            if not isinstance(mac, str):
                return self._refuse("no mac", addr)
            want = _mac(self.key, self.address[1], cmd, nonce)
            if not hmac.compare_digest(want, mac):
                return self._refuse("bad mac", addr)
            skew = (nonce - self.clock_ns()) * 1e-9
            if skew < -WINDOW_S:
                return self._refuse("stale nonce", addr)
            if skew > WINDOW_S:
                return self._refuse("nonce from the future", addr)
            if nonce <= self.nonce:
                return self._refuse("replayed nonce", addr)
            self.nonce = nonce
        driver.request(cmd)
        self.accepted.append((now, cmd, f"{addr[0]}:{addr[1]}"))
        self._say(f"control: {cmd} from {addr[0]}:{addr[1]}")

    def close(self) -> None:
        self.sock.close()


def send_command(host: str, port: int, cmd: str, key: bytes | None) -> bytes:
    """Send one control datagram (signed when ``key`` is given, nonce = the clock in ns)."""
    if cmd not in COMMANDS:
        raise ControlError(f"unknown command {cmd!r}: expected {', '.join(COMMANDS)}")
    nonce = time.time_ns()
    data = sign(key, cmd, nonce, port) if key is not None else json.dumps({"cmd": cmd}).encode()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.sendto(data, (host, port))
    return data


