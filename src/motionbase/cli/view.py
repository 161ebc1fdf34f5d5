"""``motionbase view``: the machine in the browser (meshcat), live or as one HTML page. Any machine:
its parameters and motion as the motion commands read them, its leg forces by ``--method``
(:func:`motionbase.cli.motion.leg_forces_by`), its drawing and workspace drawing as the machine's
viewer part says (:class:`motionbase.viz.Visualizer`, :func:`motionbase.viz.workspace_drawing`)."""

from __future__ import annotations

import argparse

import numpy as np

from ..trajectory import Trajectory
from ._common import UsageError, machine_params, motion_args, motion_name, trajectory_of
from .motion import leg_forces_by


def _frames(t: np.ndarray, fps: float) -> np.ndarray:
    """Indices of the samples an animation at most ``fps`` frames per second shows (first and last
    always), so that a long flight does not become a page of hundreds of megabytes."""
    slots = np.floor((t - t[0]) * fps + 1e-9)
    keep = np.flatnonzero(np.concatenate([[True], np.diff(slots) > 0]))
    if keep[-1] != t.size - 1:
        keep = np.append(keep, t.size - 1)
    return keep


def cmd_view(args: argparse.Namespace) -> None:
    import signal

    if not args.speed > 0:
        raise UsageError(f"--speed must be > 0, got {args.speed:g}")
    if args.loops < 0:
        raise UsageError(f"--loops must be >= 0, got {args.loops}")
    if args.html and not args.html.endswith((".html", ".htm")):
        raise UsageError(f"{args.html}: --html writes a web page; name the file *.html")
    if args.html and not args.fps > 0:
        raise UsageError(f"--fps must be > 0, got {args.fps:g}")
    if not args.html:
        from ..viz import check_host

        try:
            check_host(args.view_host)
        except ValueError as exc:
            reason = str(exc).split(": ", 1)[-1]
            raise UsageError(f"--view-host {args.view_host or repr('')}: {reason}") from None
    params = machine_params(args)
    traj = trajectory_of(args, params)
    if args.html:  # a page shows at most --fps frames a second: the forces of those frames only
        keep = _frames(traj.t, args.fps)
        traj = Trajectory(traj.t[keep], traj.x[keep], traj.dx[keep], traj.ddx[keep])
    t, x = traj.t, traj.x
    f = leg_forces_by(args.method, params, traj)
    from ..machines import part
    from ..viz import ARROW_LENGTH

    act = part(params, "actuator")   # what a leg's force is: its unit, what each sign does
    drawn = ARROW_LENGTH * part(params, "viewer").SIZE
    legend = (f"forces by {args.method}: red {act.FORCE_SIGNS[0]}, blue {act.FORCE_SIGNS[1]}, peak "
              f"{np.abs(f).max():.0f} {act.FORCE_UNIT} = {drawn:g} m")
    from .. import viz

    drawing: bool | dict = args.workspace
    if args.workspace:
        try:
            options, words = viz.workspace_drawing(params)
        except viz.WorkspaceDrawingError as exc:
            raise UsageError(f"--workspace: {exc}") from None
        drawing = options or True
        legend += f"; {words}"
    if args.html:
        viz.write_html(args.html, params, t, x, f, workspace=drawing)
        print(f"wrote {args.html}: {t.size} frames over {t[-1] - t[0]:g} s, {legend}")
        return

    def stop(signum, frame):  # SIGTERM ends like Ctrl-C: through the finally below
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, stop)
    vis = None
    try:
        vis = viz.visualizer_for(params, host=args.view_host)
        if args.workspace:
            vis.show_workspace(**(drawing if isinstance(drawing, dict) else {}))
        print(f"meshcat viewer: {vis.url}", flush=True)
        print(f"playing {motion_name(args)} "
              f"({'until Ctrl-C' if args.loops == 0 else f'{args.loops} time(s)'}); {legend}", flush=True)
        vis.play(traj.t, traj.x, f, speed=args.speed, loops=args.loops)
    except KeyboardInterrupt:
        print("stopped", flush=True)
    finally:
        if vis is not None:
            vis.close()
        signal.signal(signal.SIGTERM, previous)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("view", help="watch a motion in the browser (meshcat), or write it as HTML")
    motion_args(p)
    p.add_argument("--method", choices=("noc", "pinocchio", "fast"), default="noc",
                   help="how the drawn leg forces are computed (default noc)")
    p.add_argument("--massless-legs", action="store_true", help="legs of zero mass")
    p.add_argument("--html", metavar="FILE.html",
                   help="write a self-contained animated page instead of serving live")
    p.add_argument("--loops", type=int, default=0, help="times to play live; 0 = until Ctrl-C (default)")
    p.add_argument("--speed", type=float, default=1.0, help="playback speed factor (default 1)")
    p.add_argument("--fps", type=float, default=30.0,
                   help="at most this many frames per second of motion in an --html page (default 30)")
    p.add_argument("--workspace", action="store_true",
                   help="also draw the workspace boundary beside the machine, with the current pose")
    p.add_argument("--view-host", metavar="HOST", default="127.0.0.1",
                   help="the address the viewer's web page is served on (default 127.0.0.1: this computer "
                        "only; 0.0.0.0: every interface, for a browser on another computer; the drawing "
                        "commands' socket stays on 127.0.0.1)")
    p.set_defaults(func=cmd_view)
