"""The ``motionbase`` command: a thin layer over the library, one module per command group.

User mistakes (bad options, bad files, poses outside the workspace, solvers that
do not converge) end with exit status 2 and one line on stderr, always prefixed
``motionbase: error:``; output files are written whole or not at all.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from .. import __version__
from ..params import ParameterError
from ..trajectory import TrajectoryError
from . import (
    control,
    cueing,
    identification,
    live,
    machines,
    motion,
    study,
    sweep,
    telemetry,
    view,
    workspace,
)
from ._common import Parser, UsageError
from .motion import KINEMATICS_COLUMNS, compare_rows, leg_forces_by, leg_forces_columns

__all__ = ["main", "build_parser", "UsageError", "KINEMATICS_COLUMNS", "compare_rows", "leg_forces_by",
           "leg_forces_columns"]

#: What ``motionbase --help`` says first.
DESCRIPTION = ("Kinematics, dynamics and engineering of flight and driving simulator motion bases: leg "
               "forces, workspace and limits, motion cueing, control, identification, design sweeps, and "
               "driving a machine live from a simulator or a game.")
#: The command groups, in the order ``motionbase --help`` lists them.
GROUPS = (motion, workspace, cueing, live, telemetry, control, identification, sweep, study, view, machines)


def build_parser() -> Parser:
    parser = Parser(prog="motionbase", description=DESCRIPTION,
                    epilog="Each command has --help. Conventions, limits and units: docs/model.md.")
    parser.add_argument("--version", action="version", version=f"motionbase {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for group in GROUPS:
        group.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status.

    The library's own warnings (e.g. :class:`~motionbase.noc.NOCAccuracyWarning`) are printed
    as ``motionbase: warning: ...`` lines; other libraries' warnings are not the user's
    business and are dropped."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        status = _run(argv)
    for w in caught:
        if w.category.__module__.startswith("motionbase"):
            print(f"motionbase: warning: {_one_line(w.message)}", file=sys.stderr)
    return status


#: the optional dependencies by top-level module, and the extra that installs each (pyproject.toml)
EXTRAS = {"jsbsim": "cueing", "daqp": "cueing", "ruckig": "cueing", "control": "control", "serial": "live",
          "dpkt": "live", "dask": "sweep", "distributed": "sweep", "pyarrow": "sweep", "optuna": "sweep",
          "vehiclemodels": "drive", "commonroad": "drive"}


class _CompileNotice:
    """Says once, on stderr, that a command is compiling its kernels when numba has spent more than
    ``after`` seconds compiling in it (the first run after an install: a cold cache), so that a long
    silence is explained; a warm start (kernels loaded from numba's cache in milliseconds) stays quiet.
    Listens to numba's ``numba:compile`` events."""

    def __init__(self, command: str, after: float = 2.0) -> None:
        import threading
        import time

        self.command, self.after, self._clock = command, float(after), time.perf_counter
        self._depth, self._since, self._spent = 0, 0.0, 0.0
        self._lock, self._done = threading.Lock(), threading.Event()
        self.said = False

    def on_start(self, event) -> None:
        with self._lock:
            if self._depth == 0:
                self._since = self._clock()
            self._depth += 1

    def on_end(self, event) -> None:
        with self._lock:
            self._depth -= 1
            if self._depth == 0:
                self._spent += self._clock() - self._since

    def _spent_now(self) -> float:
        with self._lock:
            return self._spent + (self._clock() - self._since if self._depth else 0.0)

    def _watch(self) -> None:
        while not self._done.wait(0.25):
            if self._spent_now() > self.after:
                self.said = True
                print(f"motionbase: {self.command}: compiling its kernels on first use (once: later runs "
                      "load them from numba's cache; `motionbase compile` prepares every command's at once)",
                      file=sys.stderr, flush=True)
                return

    def __enter__(self):
        import threading

        import numba.core.event as ev

        listener = self

        class _Listener(ev.Listener):
            def on_start(self, event) -> None:
                listener.on_start(event)

            def on_end(self, event) -> None:
                listener.on_end(event)

        self._listener = _Listener()
        ev.register("numba:compile", self._listener)
        self._thread = threading.Thread(target=self._watch, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        import numba.core.event as ev

        self._done.set()
        ev.unregister("numba:compile", self._listener)


def _run(argv: Sequence[str] | None) -> int:
    try:
        args = build_parser().parse_args(argv)
        if args.command in ("live", "compile"):   # live says so itself, before its port opens; compile is it
            status = args.func(args)  # None for success, or an exit status (1: "found problems")
        else:
            with _CompileNotice(args.command):
                status = args.func(args)
    except UsageError as exc:
        return _fail(exc)
    except ModuleNotFoundError as exc:   # an optional dependency this install does not have
        top = (exc.name or "").split(".")[0]
        if top not in EXTRAS:
            raise
        return _fail(f"{args.command}: needs {top}, which this install of motionbase does not have: "
                     f'pip install "motionbase[{EXTRAS[top]}]" (or "motionbase[all]")')
    except BrokenPipeError:  # the reader went away (| head): stop quietly, as other tools do
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except (ParameterError, TrajectoryError, ValueError, OSError) as exc:
        # FlightError, CueingError, WorkspaceError and the other specific errors are ValueErrors
        return _fail(exc)
    except KeyboardInterrupt:
        print("motionbase: interrupted", file=sys.stderr)
        return 130
    return 0 if status is None else int(status)


def _fail(exc: BaseException) -> int:
    print(f"motionbase: error: {_one_line(exc)}", file=sys.stderr)
    return 2


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())
