"""What every command group shares: the parser, the motion options, output and errors."""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import numpy as np

from ..params import ParameterError, Parameters, load_params, machine_of  # noqa: F401 (machine_of: the CLI's name for it)
from ..tables import format_table, write_table, write_text_atomic
from ..trajectory import (
    SPLINES,
    DofManoeuvre,
    ManoeuvreRoom,
    Trajectory,
    dof_manoeuvres,
    join,
    load_trajectory_csv,
)

__all__ = ["PARAMS_HELP", "UsageError", "Parser", "motion_args", "output_arg", "params_of", "trajectory_of",
           "emit", "json_output", "output_file", "table_output", "write_json", "check_folder", "positive",
           "refuse_if_too_large", "motion_name", "manoeuvre_choice", "manoeuvre_names_of", "dof_motions",
           "manoeuvre_room", "machine_params", "machine_manoeuvre", "actuator_units"]


#: the help text of every --params option
PARAMS_HELP = "the machine's parameter file (TOML; default: the spec's machine)"


class UsageError(Exception):
    """A user mistake reported as one line on stderr with exit status 2."""


class Parser(argparse.ArgumentParser):
    def parse_known_args(self, args=None, namespace=None):
        # an unknown option is reported as such (with the closest one) before argparse's "one of
        # the arguments ... is required" hides it
        if args is not None and not any(isinstance(a, argparse._SubParsersAction) for a in self._actions):
            known = [o for a in self._actions for o in a.option_strings]
            for token in args:
                if token == "--":
                    break
                name = str(token).split("=")[0]
                if name.startswith("--") and name not in known and not any(k.startswith(name) for k in known):
                    self.error(f"unrecognized arguments: {token}")
        return super().parse_known_args(args, namespace)

    def error(self, message: str) -> None:  # one line, exit 2, the closest option suggested
        command = self.prog.removeprefix("motionbase").strip()
        if message.startswith("unrecognized arguments:"):
            import difflib

            known = [o for a in self._actions for o in a.option_strings if o.startswith("--")]
            for word in message.split(":", 1)[1].split():
                close = difflib.get_close_matches(word.split("=")[0], known, n=1, cutoff=0.6)
                if word.startswith("--") and close:
                    message += f" (did you mean {close[0]}?)"
                    break
        raise UsageError(f"{command}: {message}" if command else message)


#: what ``--manoeuvre`` takes, for the help
MANOEUVRE_HELP = ("the paper's machine: heave, roll, pitch, rph (the paper's manoeuvres, eq. 46, 48), "
                  "h, phi, psi (one coordinate from neutral, sized to the machine's workspace and "
                  "limits); a stewart6 machine: surge, sway, heave, roll, pitch, yaw (sized so), rph "
                  "(the machine comparison's +-0.1 m, +-15 deg, +-15 deg); both: all (every DOF "
                  "manoeuvre one after another; check: each checked, exit 0 only if all pass)")


def motion_args(p: argparse.ArgumentParser, trajectory: bool = True, required: bool = True) -> None:
    """``--manoeuvre`` | ``--trajectory`` and the manoeuvre's options, ``--params``.

    ``--manoeuvre`` takes the names of the machine's manoeuvres (:func:`manoeuvre_choice`, checked once
    the machine of ``--params`` is known); ``--period`` and ``--heave`` default to ``None`` (3 s and
    1.2 m for the paper's manoeuvres; a DOF manoeuvre's period is sized,
    :func:`motionbase.trajectory.dof_manoeuvres`)."""
    src = p.add_mutually_exclusive_group(required=required)
    src.add_argument("--manoeuvre", "--maneuver", metavar="NAME", help=MANOEUVRE_HELP)
    if trajectory:
        src.add_argument("--trajectory", metavar="FILE.csv",
                         help="own motion: CSV with columns t,h,phi,psi "
                              "[,dh,dphi,dpsi,ddh,ddphi,ddpsi]")
        p.add_argument("--spline", choices=SPLINES, default="quintic",
                       help="how rates are obtained from --trajectory samples (default quintic)")
    p.add_argument("--period", type=float, default=None,
                   help="manoeuvre period T in s (default 3; a DOF manoeuvre's: the shortest, at least 3, "
                        "that keeps leg speeds, leg forces and the [motion] limits within 90 %% of theirs)")
    p.add_argument("--samples", type=int, default=301, help="samples over [0, T] (default 301)")
    p.add_argument("--heave", type=float, default=None,
                   help="heave h in m held during the paper's roll and pitch (default 1.2)")
    p.add_argument("--extent", type=float, default=None, metavar="FRACTION",
                   help="how far a DOF manoeuvre goes: this fraction of the machine's excursion from "
                        "neutral, each way (default 0.8)")
    p.add_argument("--params", metavar="FILE.toml", help=PARAMS_HELP)


def _motion_part(machine):
    from ..machines import part

    return part(machine, "motion")


def manoeuvre_names_of(machine) -> tuple[str, ...]:
    """Every ``--manoeuvre`` name of ``machine`` (anything :func:`motionbase.machines.part` takes): its
    own manoeuvres, one DOF manoeuvre per pose coordinate and ``all``, in the order help lists them."""
    mp = _motion_part(machine)
    dofs = _dof_names(machine)
    own = tuple(n for n in mp.MANOEUVRES if n not in dofs)
    if mp.HEAVE_MANOEUVRES:   # the paper's manoeuvres first, as the paper lists them
        return own + dofs + ("all",)
    return dofs + own + ("all",)


def _dof_names(machine) -> tuple[str, ...]:
    from ..machines import room_of

    return tuple(room_of(machine).DOF_NAMES)


def manoeuvre_choice(args: argparse.Namespace, machine) -> str:
    """``--manoeuvre``'s name if ``machine`` (a machine model, its parameters or its room's name) has
    it; else a :class:`UsageError` (exit 2, one line) naming the machine's manoeuvres and the closest one.
    Options a manoeuvre does not take (``--heave``, ``--extent``) are refused here too."""
    import difflib

    from ..machines import ROOMS, has_part

    mp = _motion_part(machine)
    name = args.manoeuvre
    names = manoeuvre_names_of(machine)
    command = getattr(args, "command", None)
    where = f"{command}: " if command else ""
    label = mp.LABEL
    if name not in names:
        close = mp.SAME_AXIS.get(name)
        matches = difflib.get_close_matches(str(name).lower(), names, n=1, cutoff=0.5)
        close = close or (matches[0] if matches else None)
        other = {n for o in ROOMS if has_part(o, "motion") and _motion_part(o) is not mp
                 for n in manoeuvre_names_of(o)}
        why = f"{label} has no {name} axis" if name in other else f"not a manoeuvre of {label}"
        hint = f"; did you mean {close}?" if close else ""
        raise UsageError(f"{where}argument --manoeuvre: invalid choice: {name!r} ({why}; its manoeuvres: "
                         f"{', '.join(names)}{hint})")
    if getattr(args, "heave", None) is not None and name not in mp.HEAVE_MANOEUVRES:
        if mp.HEAVE_MANOEUVRES:
            raise UsageError(f"--heave: only for {mp.SHORT}'s {_and(mp.HEAVE_MANOEUVRES)}; {name} runs "
                             "about the neutral pose (geometry.neutral)")
        raise UsageError(f"--heave: only for manoeuvres that hold a heave during roll and pitch; "
                         f"{mp.SHORT}'s run about its neutral pose (geometry.neutral)")
    if getattr(args, "extent", None) is not None and name in mp.MANOEUVRES:
        dof = ", ".join(_dof_names(machine) + ("all",))
        raise UsageError(f"--extent: only for the DOF manoeuvres ({dof}); {name} has amplitudes of its own")
    extent = getattr(args, "extent", None)
    if extent is not None and not (np.isfinite(extent) and 0 < extent <= 1):
        raise UsageError(f"--extent must be a fraction in (0, 1], got {extent:g}")
    return name


def _and(names) -> str:
    names = list(names)
    return ", ".join(names[:-1]) + " and " + names[-1] if len(names) > 1 else "".join(names)


def manoeuvre_room(params) -> ManoeuvreRoom:
    """What :func:`motionbase.trajectory.dof_manoeuvres` needs of the machine ``params`` describes (any
    machine's parameters): its DOF names, neutral pose, excursions (the ``workspace`` command's),
    limits, leg rates and leg forces (the compiled kernels), all asked of the machine. A neutral pose
    outside the workspace raises (``ParameterError`` naming ``geometry.neutral`` for the paper's
    machine, ``ValueError`` for the six-axis machines)."""
    from ..machines import machine_model

    mp = _motion_part(params)
    neutral, ends = mp.excursions(params)
    model = machine_model(params)
    machine, shared = model.machine, mp.shared(params)

    def rates(x, dx):
        return model.inverse_kinematics(x, dx, check=False).dq

    def forces(x, dx, ddx):
        return model.leg_forces(x, dx, ddx, route="compiled", check=False)

    force_range = None if shared.force_range is None else tuple(map(float, shared.force_range))
    return ManoeuvreRoom(tuple(model.dof_names), tuple(model.dof_units), neutral, ends,
                         machine.acceleration_max, machine.jerk_max, shared.speed_max, force_range,
                         rates, forces)


def dof_motions(args: argparse.Namespace, params) -> list[DofManoeuvre]:
    """The DOF manoeuvres ``--manoeuvre`` names (one, or every one for ``all``) of the machine ``params``,
    with ``--samples``, ``--period`` and ``--extent``."""
    from ..machines import machine_for

    name = args.manoeuvre
    try:
        room = manoeuvre_room(params)
        return dof_manoeuvres(room, None if name == "all" else [name], samples=args.samples,
                              period=args.period, extent=getattr(args, "extent", None))
    except ParameterError:
        raise
    except ValueError as exc:   # the neutral pose outside the workspace: no excursion to size it by
        raise UsageError(f"--manoeuvre {name} on {machine_for(params).name}: {exc}") from None


def output_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--output", metavar="FILE.csv|FILE.json",
                   help="write the table to a file instead of stdout")


def params_of(args: argparse.Namespace) -> Parameters:
    return load_params(args.params)


#: the lowest command rate ``cue`` and ``live`` take: the cueing's shaper and the guard take one jerk-limited
#: step a tick, and their tracking law is made for ticks short against its 2 Hz bandwidth
MIN_MOTION_RATE_HZ = 10.0


def positive(args: argparse.Namespace, **names: float) -> None:
    """Refuse options that must be > 0 (given as ``option=value``), naming the option."""
    for name, value in names.items():
        if not (np.isfinite(value) and value > 0):
            raise UsageError(f"--{name.replace('_', '-')} must be > 0, got {value:g}")


def available_memory() -> int:
    """Bytes of memory available to a new allocation (``MemAvailable``; 4 GiB if unknown)."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return 4 << 30


def refuse_if_too_large(samples: int, bytes_per_sample: int, what: str) -> None:
    """Refuse up front a computation whose arrays would not fit in the available memory."""
    need = samples * bytes_per_sample
    have = available_memory()
    if need > 0.8 * have:
        raise UsageError(f"{what} of {samples} samples needs about {need / 1e9:.1f} GB of memory "
                         f"and {have / 1e9:.1f} GB are available; use fewer samples")


def trajectory_of(args: argparse.Namespace, params, check: bool = True,
                  bytes_per_sample: int = 2000) -> Trajectory:
    """The motion named by ``--manoeuvre`` or ``--trajectory`` on the machine ``params`` describes (any
    machine's parameters); outside the workspace is an error (``check=False`` leaves that to the caller,
    e.g. ``motionbase check``). ``--manoeuvre all`` is every DOF manoeuvre one after another. A CSV has
    the columns ``t`` and the machine's ``dof_names`` (rates ``d<name>``, ``dd<name>`` optional).

    A manoeuvre whose samples would need more memory than is available (the command's
    ``bytes_per_sample``, measured with ``/usr/bin/time -v`` on 10^6 samples) is refused
    before anything is allocated."""
    mp = _motion_part(params)
    names = _dof_names(params)
    if getattr(args, "trajectory", None):
        traj = load_trajectory_csv(args.trajectory, spline=getattr(args, "spline", "quintic"), names=names)
        if check:
            mp.check_poses(params, traj.x, label=f"{args.trajectory}: row", first=1, t=traj.t)
        return traj
    name = manoeuvre_choice(args, params)
    if args.samples < 2:
        raise UsageError(f"--samples must be >= 2, got {args.samples}")
    if args.period is not None:
        positive(args, period=args.period)
    count = len(names) if name == "all" else 1
    refuse_if_too_large(count * args.samples, bytes_per_sample, f"{args.command} --manoeuvre {name}")
    traj = machine_manoeuvre(params, name, args.samples, args.period, getattr(args, "extent", None),
                             getattr(args, "heave", None))
    if check:
        mp.check_poses(params, traj.x, label=f"{name}: sample", first=1, t=traj.t)
    return traj


def machine_manoeuvre(params, name: str, samples: int = 301, period: float | None = None,
                      extent: float | None = None, heave: float | None = None) -> Trajectory:
    """The manoeuvre ``name`` of the machine ``params`` describes, as ``--manoeuvre`` builds it: one of
    its own (its ``motion`` part's ``MANOEUVRES``) or a DOF manoeuvre (``all``: every one, joined)."""
    mp = _motion_part(params)
    if name in mp.MANOEUVRES:
        return mp.manoeuvre(params, name, samples, period, heave)
    args = argparse.Namespace(manoeuvre=name, samples=samples, period=period, extent=extent)
    return join([m.trajectory for m in dof_motions(args, params)])


def machine_params(args: argparse.Namespace):
    """The parameters of ``--params`` for any machine (:func:`motionbase.machines.load_machine_params`),
    with ``--massless-legs`` applied when the command has it."""
    from ..machines import load_machine_params

    params = load_machine_params(args.params)
    if getattr(args, "massless_legs", False):
        params = _motion_part(params).massless_legs(params)
    return params


def motion_name(args: argparse.Namespace) -> str:
    return args.manoeuvre or args.trajectory


def table_output(args: argparse.Namespace) -> str | None:
    """A table ``--output`` (CSV or JSON), checked before any work is done."""
    return output_file(args.output, (".csv", ".json"), "a table (CSV or JSON)")


def actuator_units(params, columns) -> dict[str, str]:
    """The units of the actuator columns (``q1``, ``dq1``, ``ddq1``, ``f1``, ``f1_noc``, ``df1``, ...)
    of a table, as the machine's part ``actuator`` names them (a leg: m and N; a crank: rad and N m)."""
    from ..machines import part

    a = part(params, "actuator")
    per = {"q": a.COORDINATE_UNIT, "dq": a.RATE_UNIT, "ddq": a.RATE_UNIT + "/s", "f": a.FORCE_UNIT,
           "df": a.FORCE_UNIT}
    out = {}
    for name in columns:
        stem = name.split("_")[0].rstrip("0123456789")
        if stem in per and name.split("_")[0][len(stem):].isdigit():
            out[name] = per[stem].replace("/s/s", "/s^2").replace(" ", "·")   # one field per header cell
    return out


def emit(columns: dict[str, np.ndarray], output: str | None, units: dict[str, str] | None = None) -> None:
    """A table to ``output`` (CSV or JSON) or stdout (with each column's unit, ``units`` first)."""
    if output:
        try:
            write_table(output, columns)
        except (ValueError, OSError) as exc:
            raise UsageError(f"{exc}") from None
    else:
        print(format_table(columns, units=units or True))


def output_file(path: str | None, suffixes: tuple[str, ...], what: str,
                option: str = "--output") -> str | None:
    """An output file, checked before any work is done: its suffix (one of ``suffixes``), an
    existing folder we may write into, not a folder itself. One wording for every command."""
    if not path:
        return path
    p = Path(path)
    if not path.lower().endswith(suffixes):
        names = " or ".join(f"*{s}" for s in suffixes)
        raise UsageError(f"{path}: {option} writes {what}; name the file {names}")
    if p.is_dir():
        raise UsageError(f"{path}: {option} must be a file, and this is a folder")
    folder = p.parent
    if not folder.is_dir():
        raise UsageError(f"{path}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise UsageError(f"{path}: cannot write into folder {folder} (permission denied)")
    return path


def json_output(args: argparse.Namespace, attr: str = "output") -> str | None:
    """A JSON ``--output`` (or ``--<attr>``), checked before any work is done."""
    return output_file(getattr(args, attr), (".json",), "JSON", f"--{attr}")


def write_json(path: str, obj: object) -> None:
    write_text_atomic(path, json.dumps(obj, indent=2, allow_nan=False) + "\n")


def check_folder(path: str, option: str = "--out") -> Path:
    """An output folder: created when missing; an existing file is refused."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise UsageError(f"{out}: {option} must be a folder, and this is a file")
    return out
