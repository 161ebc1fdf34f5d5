"""Commands of identification: ``excite`` (design the motion) and ``identify`` (fit the payload)."""

from __future__ import annotations

import argparse
import datetime
import math

from ._common import UsageError, json_output, output_file, write_json


def cmd_excite(args: argparse.Namespace) -> None:
    from ..identification.excitation import design_excitation
    from ..tables import write_table

    output_file(args.output, (".csv",), "a trajectory CSV")
    params, machine = _machine(args)
    names = _dof_names(params)
    machine.check_neutral(params, args.params)  # a neutral pose outside the workspace is refused first
    try:
        e = design_excitation(
            params, duration=args.duration, harmonics=args.harmonics, seed=args.seed, rate=args.rate
        )
    except ValueError as exc:  # the library names its arguments; the command names its options
        msg = str(exc)
        for name in ("duration", "rate", "harmonics"):
            if msg.startswith(name + " "):
                msg = f"--{msg}"
        raise UsageError(msg) from None
    tr = e.trajectory
    cols = {"t": tr.t}
    for j, n in enumerate(names):
        cols[n] = tr.x[:, j]
    for j, n in enumerate(names):
        cols[f"d{n}"] = tr.dx[:, j]
    for j, n in enumerate(names):
        cols[f"dd{n}"] = tr.ddx[:, j]
    write_table(args.output, cols)
    top = max(e.limit_share_used.items(), key=lambda kv: kv[1])
    print(f"condition number of the platform's scaled regressor: {e.condition_number:.4g}")
    print(
        f"wrote {args.output}: {tr.t.size} samples over {args.duration:g} s ({args.harmonics} harmonics of "
        f"{1 / e.period:.3g} Hz, {e.ramp:g} s ramps); largest share of a limit used: {top[0]} "
        f"{100 * top[1]:.0f} %"
    )


def cmd_identify(args: argparse.Namespace) -> None:
    from ..identification.data import load_measurements
    from ..identification.fit import IdentificationError, identify
    from ..tables import write_text_atomic

    output_file(args.output, (".toml",), "a parameter file")
    report = json_output(args, "report")
    if not 0 <= args.holdout < 0.9:
        raise UsageError(f"--holdout must be in [0, 0.9), got {args.holdout:g}")
    prior, machine = _machine(args)
    try:
        data = load_measurements(args.data, cutoff_hz=args.cutoff, dof_names=_dof_names(prior),
                                 n_legs=machine.N_LEGS)
    except IdentificationError as exc:
        note = machine.data_columns_note()   # the machine's columns, when they are not the spec's
        if note:
            raise UsageError(f"{exc}{note}") from None
        raise
    res = identify(prior, data.t, data.x, data.dx, data.ddx, data.f, known=args.known, holdout=args.holdout)
    header = (
        f"Identified by motionbase identify from {args.data} ({data.t.size} samples, "
        f"{datetime.date.today().isoformat()}).\n"
        f"Identified: {', '.join(res.unknown)}.\n"
        f"From {args.params or 'the default machine'}: {', '.join(res.from_prior) or 'nothing'}.\n"
        f"Rates: {data.rates}."
    )
    write_text_atomic(args.output, res.params.to_toml(header))
    p = machine.shared_parameters(res.params)
    com = ", ".join(f"{v:.4f}" for v in p.platform_com)
    rms = ", ".join(f"{v:.3g}" for v in res.residual_rms)
    print(
        f"platform: mass {p.platform_mass:.5g} kg, centre of mass [{com}] m; condition number "
        f"{res.cond:.3g}; residual RMS {rms} N"
    )
    if res.heldout:
        share = 100 * res.heldout["rms_share_of_peak"]
        print(f"held-out {res.heldout['samples']} samples: RMS {share:.2f} % of the peak force")
    for note in res.notes:
        print(f"note: {note}")
    print(f"wrote {args.output}")
    if report:
        rep = res.report()
        rep["data"] = {"file": args.data, "rates": data.rates}
        write_json(report, _finite(rep))


def _machine(args: argparse.Namespace):
    """The parameter file's parameters (of the machine it names) and that machine's part ``regressor``
    (its pose coordinates, legs and what the identification needs of it)."""
    from ..identification.regressor import part_of
    from ..machines import load_machine_params

    params = load_machine_params(args.params)
    return params, part_of(params)


def _dof_names(params) -> tuple[str, ...]:
    """The names of the machine's pose coordinates (its room's, without building the machine)."""
    from ..machines import room_of

    return tuple(room_of(params).DOF_NAMES)


def _finite(obj):
    """JSON without NaN or inf (None instead)."""
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "excite", help="design an exciting motion to identify the payload on (a --trajectory CSV)"
    )
    p.add_argument("--params", metavar="FILE.toml", help="parameter file (default: the spec's)")
    p.add_argument("--duration", type=float, default=30.0, help="seconds (default 30)")
    p.add_argument("--harmonics", type=int, default=5, help="harmonics per axis (default 5)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random starts (default 0)")
    p.add_argument("--rate", type=float, default=1000.0, help="samples per second (default 1000)")
    p.add_argument("--output", required=True, metavar="FILE.csv",
                   help="the excitation: a motion (t, h, phi, psi and rates; a stewart6 file's: t, surge .. "
                        "yaw and rates) to run on the machine and measure")
    p.set_defaults(func=cmd_excite)

    p = sub.add_parser(
        "identify", help="identify the platform's inertial parameters from measured motion and forces"
    )
    p.add_argument(
        "--data",
        required=True,
        metavar="FILE.csv",
        help="columns t,h,phi,psi,f1,f2,f3 [,dh,dphi,dpsi,ddh,ddphi,ddpsi] (a stewart6 file's: "
        "t,surge,sway,heave,roll,pitch,yaw,f1..f6 [,dsurge..ddyaw])",
    )
    p.add_argument(
        "--params", metavar="PRIOR.toml", help="the geometry and the known values (default: the spec's)"
    )
    p.add_argument(
        "--known",
        choices=("legs", "none"),
        default="legs",
        help="legs: the links' values come from --params and the platform is identified (default); "
        "none: every base parameter is identified, groups split by --params",
    )
    p.add_argument(
        "--cutoff",
        type=float,
        default=5.0,
        help="cut-off of the smoothing spline for missing rates, Hz (default 5)",
    )
    p.add_argument(
        "--holdout", type=float, default=0.2, help="share of the samples kept out to predict (default 0.2)"
    )
    p.add_argument("--output", required=True, metavar="IDENTIFIED.toml",
                   help="the parameter file with the identified inertial parameters")
    p.add_argument("--report", metavar="FILE.json",
                   help="also the fit: base parameters, standard deviations, residuals")
    p.set_defaults(func=cmd_identify)
