"""A capture decoded, and the signs of its cues judged by the game's own other fields.

:func:`decode_capture` runs a protocol's decoder over the datagrams of a capture (:mod:`.pcap`) as a
live source would, and keeps per sample the arrival time, the game's clock, the cues, the game's other
fields the decoder reads (speed, steering, attitude, world velocity and axes) and the datagrams dropped
since the sample before, by reason.

:func:`check_signs` judges each channel against references that do not come from the decoded cue
itself. A verdict is ``passed`` true or false, or ``None`` when the capture holds no phase that shows
it (parked or straight, braking, cornering, rotating). On a failure it gives the ``[source.PROTOCOL]``
correction (:mod:`.corrections`) that mends it.

========== ==================================================================================== =======
channel    reference                                                                              needs
========== ==================================================================================== =======
gravity    median ``fz`` parked (< 0.5 m/s) or on straights (> 15 m/s, ``|steer| < 0.05``) within    speed
           2.5 m/s^2 of ``-g`` (0: missing; ``-2 g``: twice; ``+g``: ``fz`` reversed)
fx, fy, fz the game's world velocity differentiated, in the car's axes, with gravity from its        velocity,
           attitude: the correlation of each component's motion part with the decoded one's > 0    axes
fy, r      cornering (> 15 m/s, ``|steer| > 0.1``): the sign of the steering on >= 80 % of the        steer
           samples
fx         braking (the game's speed falling faster than 3 m/s^2): median ``fx < 0``                speed
p, q, r    the attitude's own change (Euler kinematics): the same sign on >= 80 % of the samples     attitude
           where both exceed 0.05 rad/s (samples whose rates the decoder took from the attitude
           itself are left out)
========== ==================================================================================== =======
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from .corrections import SourceCorrection
from .sources import decoder_fields, new_decoder
from .sources.frames import G, gravity_body
from .telemetry import PacketError

__all__ = ["DecodedCapture", "Verdict", "decode_capture", "check_signs", "correction_for"]


@dataclass
class DecodedCapture:
    """The samples of a capture (:func:`decode_capture`): ``t_ns`` arrival (ns since the epoch),
    ``game_t`` the game's clock (s), ``f`` (N, 3), ``omega`` (N, 3), ``fields`` one dict a sample,
    ``dropped`` one Counter a sample (the datagrams dropped since the sample before), ``drops`` all."""

    kind: str
    t_ns: np.ndarray
    game_t: np.ndarray
    f: np.ndarray
    omega: np.ndarray
    fields: list
    dropped: list
    drops: Counter = field(default_factory=Counter)

    @property
    def t(self) -> np.ndarray:
        """Arrival time in s from the first datagram of the capture."""
        return (self.t_ns - self.first_ns) * 1e-9

    first_ns: int = 0

    def column(self, key: str, n: int = 1) -> np.ndarray:
        """A field of every sample (NaN where the game did not give it), ``(N,)`` or ``(N, n)``."""
        out = np.full((len(self.fields), n), np.nan)
        for i, fl in enumerate(self.fields):
            v = fl.get(key)
            if v is not None:
                out[i] = v
        return out[:, 0] if n == 1 else out


def decode_capture(datagrams, kind: str, correction: SourceCorrection | None = None) -> DecodedCapture:
    """Every datagram of ``datagrams`` (:class:`~.pcap.Datagram`) through a fresh ``kind`` decoder."""
    dec = new_decoder(kind)
    t_ns, game_t, f, w, fields, dropped = [], [], [], [], [], []
    since: Counter = Counter()
    drops: Counter = Counter()
    for d in datagrams:
        try:
            t, fk, wk = dec(d.payload)
            if correction is not None:
                fk, wk = correction.apply(fk, wk, decoder_fields(dec).get("attitude"))
        except PacketError as exc:
            since[exc.reason] += 1
            drops[exc.reason] += 1
            continue
        except Exception:  # noqa: BLE001 - as a live source: never raise on bytes
            since["malformed"] += 1
            drops["malformed"] += 1
            continue
        t_ns.append(d.t_ns)
        game_t.append(t)
        f.append(fk)
        w.append(wk)
        fields.append(dict(decoder_fields(dec)))
        dropped.append(since)
        since = Counter()
    first = datagrams[0].t_ns if len(datagrams) else 0
    return DecodedCapture(kind, np.array(t_ns, dtype=np.int64), np.array(game_t, float),
                          np.array(f, float).reshape(-1, 3), np.array(w, float).reshape(-1, 3), fields,
                          dropped, drops, first)


@dataclass
class Verdict:
    channel: str
    passed: bool | None
    detail: str
    fix: SourceCorrection | None = None

    def line(self, kind: str) -> str:
        head = {True: "PASS", False: "FAIL", None: "----"}[self.passed]
        text = f"{head} {self.channel}: {self.detail}"
        if self.fix is not None:
            text += f"; write in the --cueing file: {self.fix.to_toml(kind).replace(chr(10), '  ')}"
        return text


def _derivative(t: np.ndarray, x: np.ndarray, max_dt: float = 0.2) -> np.ndarray:
    """Backward differences over the samples before (NaN across a gap longer than ``max_dt``)."""
    out = np.full_like(x, np.nan, dtype=float)
    dt = np.diff(t)
    ok = (dt > 0) & (dt < max_dt)
    d = np.diff(x, axis=0)
    out[1:][ok] = d[ok] / dt[ok].reshape((-1,) + (1,) * (x.ndim - 1))
    return out


def _share(a: np.ndarray, b: np.ndarray) -> tuple[int, float]:
    n = int(a.size)
    return n, float(np.mean(np.sign(a) == np.sign(b))) if n else math.nan


def _rates_from_attitude(t: np.ndarray, att: np.ndarray) -> np.ndarray:
    """Body rates from the attitude's own change (Euler kinematics, Stevens & Lewis eq. 1.4-4)."""
    a = att.copy()
    a[:, 2] = np.unwrap(a[:, 2])
    d = _derivative(t, a)
    mid = a
    sf, cf = np.sin(mid[:, 0]), np.cos(mid[:, 0])
    st, ct = np.sin(mid[:, 1]), np.cos(mid[:, 1])
    dphi, dth, dpsi = d[:, 0], d[:, 1], d[:, 2]
    return np.stack([dphi - dpsi * st, dth * cf + dpsi * sf * ct, dpsi * cf * ct - dth * sf], 1)


def check_signs(cap: DecodedCapture, phases=None) -> list[Verdict]:
    """The verdicts of every channel (module docstring). ``phases`` (one label a sample: ``still``,
    ``brake``, ``right``, ``left`` or ``""``), from the live check's prompts, stand in for the game's
    speed and steering where the protocol gives none: still is parked; in ``brake`` the fifth of the
    samples with the largest ``|fx|`` motion part is the braking (a car brakes harder than it
    accelerates); in ``right`` and ``left`` the samples with ``|fy| > 1 m/s^2`` are the corner."""
    t = cap.game_t
    f, w = cap.f, cap.omega
    speed, steer = cap.column("speed"), cap.column("steer")
    att = cap.column("attitude", 3)
    out: list[Verdict] = []
    label = np.array(phases if phases is not None else [""] * len(f), dtype=object)
    # gravity: steady phases
    steady = (speed < 0.5) | ((speed > 15) & (np.abs(steer) < 0.05))
    if np.isnan(speed).all():
        steady = label == "still"
    if np.isnan(speed).all() and not steady.any():
        out.append(Verdict("gravity", None, "the protocol gives no speed to find parked or straight driving"))
    elif steady.sum() < 5:
        out.append(Verdict("gravity", None, f"{int(steady.sum())} parked or straight samples: too few"))
    else:
        fz = float(np.median(f[steady, 2]))
        text = (f"median fz {fz:+.2f} m/s^2 on {int(steady.sum())} parked or straight samples "
                f"(expected {-G:.2f})")
        candidates = {-G: None, 0.0: SourceCorrection(gravity="add"),
                      -2 * G: SourceCorrection(gravity="remove"), G: SourceCorrection(invert=("fz",))}
        nearest = min(candidates, key=lambda c: abs(fz - c))
        out.append(Verdict("gravity", nearest == -G and abs(fz + G) < 2.5, text, candidates[nearest]))
    # the forces' motion part against the game's world velocity
    vel, fwd, right, up = (cap.column(k, 3) for k in ("velocity", "forward", "right", "up"))
    acc = _derivative(t, vel)
    ref = np.stack([np.einsum("ij,ij->i", acc, fwd), np.einsum("ij,ij->i", acc, right),
                    -np.einsum("ij,ij->i", acc, up)], 1)
    grav = np.array([gravity_body(a[0], a[1]) if np.isfinite(a[:2]).all() else (0.0, 0.0, G) for a in att]) \
        if len(att) else np.zeros((0, 3))
    motion = f + grav
    moving = np.isfinite(ref).all(1) & (speed > 5)
    for j, ch in enumerate(("fx", "fy", "fz")):
        if moving.sum() < 10:
            out.append(Verdict(ch, None, "the protocol gives no world velocity and axes "
                               "(or too few samples)"))
            continue
        r = float(np.corrcoef(motion[moving, j], ref[moving, j])[0, 1])
        slope = float(np.polyfit(ref[moving, j], motion[moving, j], 1)[0])
        out.append(Verdict(ch, r > 0.3, f"motion part against the game's own velocity: correlation {r:+.2f}, "
                           f"slope {slope:+.2f} on {int(moving.sum())} samples",
                           SourceCorrection(invert=(ch,)) if r < -0.3 else None))
    # braking
    dv = _derivative(t, speed)
    braking = (dv < -3.0) & (speed > 5)
    if np.isnan(speed).all() and (label == "brake").any():
        k = np.where(label == "brake")[0]
        strongest = k[np.argsort(-np.abs(f[k, 0]))][:max(3, k.size // 5)]
        braking = np.zeros(len(f), bool)
        braking[strongest] = True
    if braking.sum() >= 3:
        fx = float(np.median(f[braking, 0]))
        out.append(Verdict("fx braking", fx < 0, f"median fx {fx:+.2f} m/s^2 on {int(braking.sum())} braking "
                           "samples", SourceCorrection(invert=("fx",)) if fx > 0 else None))
    else:
        out.append(Verdict("fx braking", None,
                           "no braking in the capture (speed falling faster than 3 m/s^2)"))
    # cornering
    corner = (speed > 15) & (np.abs(steer) > 0.1)
    side = np.sign(steer)
    if np.isnan(steer).all() and np.isin(label, ("right", "left")).any():
        side = np.where(label == "right", 1.0, np.where(label == "left", -1.0, 0.0))
        corner = (side != 0) & (np.abs(f[:, 1]) > 1.0)
    for ch, j, wf in (("fy cornering", 1, f), ("r cornering", 2, w)):
        sel = corner & (np.abs(wf[:, j]) > 1e-6)
        if sel.sum() < 5:
            out.append(Verdict(ch, None,
                               f"{int(sel.sum())} cornering samples (> 15 m/s, |steer| > 0.1): too few"))
            continue
        n, share = _share(wf[sel, j], side[sel])
        name = ch.split()[0]
        out.append(Verdict(ch, share >= 0.8,
                           f"the steering's sign on {round(share * n)} of {n} cornering samples",
                           SourceCorrection(invert=(name,)) if share <= 0.2 else None))
    # rates against the attitude's change
    # the rates the decoder took from the attitude itself prove nothing against it
    known = np.isfinite(att).all(1)
    ok = known & np.array([fl.get("rates_from") != "angles" for fl in cap.fields], bool)
    ref_w = (_rates_from_attitude(t, np.where(known[:, None], att, np.nan)) if ok.any()
             else np.full_like(w, np.nan))
    for j, ch in enumerate(("p", "q", "r")):
        sel = ok & np.isfinite(ref_w[:, j]) & (np.abs(ref_w[:, j]) > 0.05) & (np.abs(w[:, j]) > 0.05)
        if sel.sum() < 5:
            out.append(Verdict(ch, None, f"{int(sel.sum())} samples rotating faster than 0.05 rad/s in both "
                               "the rate and the attitude's change: too few"))
            continue
        n, share = _share(w[sel, j], ref_w[sel, j])
        out.append(Verdict(ch, share >= 0.8,
                           f"the attitude's change has its sign on {round(share * n)} of {n} samples",
                           SourceCorrection(invert=(ch,)) if share <= 0.2 else None))
    return out


def correction_for(verdicts: list[Verdict]) -> SourceCorrection | None:
    """One correction that mends every failed verdict that names one (``None``: nothing to mend)."""
    inv, grav = [], "as-decoded"
    for v in verdicts:
        if v.passed is False and v.fix is not None:
            inv += [c for c in v.fix.invert if c not in inv]
            grav = v.fix.gravity if v.fix.gravity != "as-decoded" else grav
    return SourceCorrection(tuple(inv), {}, grav) if inv or grav != "as-decoded" else None
