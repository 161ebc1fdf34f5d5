"""What every command group shares: the parser, the motion options, output and errors."""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import numpy as np

from ..machines.rph3 import kinematics as kin
from ..params import Parameters, load_params, machine_of  # noqa: F401 (machine_of: the CLI's name for it)
from ..tables import format_table, write_table, write_text_atomic
from ..trajectory import MANOEUVRES, SPLINES, Trajectory, load_trajectory_csv, manoeuvre

__all__ = ["PARAMS_HELP", "UsageError", "Parser", "motion_args", "output_arg", "params_of", "trajectory_of",
           "emit", "json_output", "output_file", "table_output", "write_json", "check_folder", "positive",
           "refuse_if_too_large", "motion_name"]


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


def motion_args(p: argparse.ArgumentParser, trajectory: bool = True, required: bool = True) -> None:
    """``--manoeuvre`` | ``--trajectory`` and the manoeuvre's options, ``--params``."""
    src = p.add_mutually_exclusive_group(required=required)
    src.add_argument("--manoeuvre", "--maneuver", choices=MANOEUVRES, help="one of the paper's manoeuvres")
    if trajectory:
        src.add_argument("--trajectory", metavar="FILE.csv",
                         help="own motion: CSV with columns t,h,phi,psi "
                              "[,dh,dphi,dpsi,ddh,ddphi,ddpsi]")
        p.add_argument("--spline", choices=SPLINES, default="quintic",
                       help="how rates are obtained from --trajectory samples (default quintic)")
    p.add_argument("--period", type=float, default=3.0, help="manoeuvre period T in s (default 3)")
    p.add_argument("--samples", type=int, default=301, help="samples over [0, T] (default 301)")
    p.add_argument("--heave", type=float, default=1.2,
                   help="heave h in m held during roll and pitch (default 1.2)")
    p.add_argument("--params", metavar="FILE.toml", help=PARAMS_HELP)


def output_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--output", metavar="FILE.csv|FILE.json",
                   help="write the table to a file instead of stdout")


def params_of(args: argparse.Namespace) -> Parameters:
    return load_params(args.params)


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


def trajectory_of(args: argparse.Namespace, params: Parameters, check: bool = True,
                  bytes_per_sample: int = 2000) -> Trajectory:
    """The motion named by ``--manoeuvre`` or ``--trajectory``; outside the workspace is an error
    (``check=False`` leaves that to the caller, e.g. ``motionbase check``).

    A manoeuvre whose samples would need more memory than is available (the command's
    ``bytes_per_sample``, measured with ``/usr/bin/time -v`` on 10^6 samples) is refused
    before anything is allocated."""
    if getattr(args, "trajectory", None):
        traj = load_trajectory_csv(args.trajectory, spline=args.spline)
        if check:
            kin.check_workspace(params, traj.x, label=f"{args.trajectory}: row", first=1)
        return traj
    if args.samples < 2:
        raise UsageError(f"--samples must be >= 2, got {args.samples}")
    positive(args, period=args.period)
    refuse_if_too_large(args.samples, bytes_per_sample, f"{args.command} --manoeuvre {args.manoeuvre}")
    traj = manoeuvre(args.manoeuvre, period=args.period, samples=args.samples, heave=args.heave,
                     heave_range=tuple(params.heave_range))
    if check:
        kin.check_workspace(params, traj.x)
    return traj


def motion_name(args: argparse.Namespace) -> str:
    return args.manoeuvre or args.trajectory


def table_output(args: argparse.Namespace) -> str | None:
    """A table ``--output`` (CSV or JSON), checked before any work is done."""
    return output_file(args.output, (".csv", ".json"), "a table (CSV or JSON)")


def emit(columns: dict[str, np.ndarray], output: str | None) -> None:
    if output:
        try:
            write_table(output, columns)
        except (ValueError, OSError) as exc:
            raise UsageError(f"{exc}") from None
    else:
        print(format_table(columns))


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
