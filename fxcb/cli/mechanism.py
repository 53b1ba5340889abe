"""``fxcb mechanism``: a reduced model driven as a mechanism in Exudyn.

``--kind slider-crank``: the ``--crank`` interface follows a crank pin of radius
``--radius``, the ``--piston`` interface carries a piston of ``--piston-mass`` on the
x axis (:mod:`fxcb.scene.mechanism`).  Outputs, written as one set into ``--out``
after the run: ``history.csv`` (time and the model's r coordinates per step, the
format of ``fxcb fatigue``) and ``mechanism.json`` (the set-up and the checks: the
piston-pin force at each top dead centre against m_p r ω² (1 + r/l), the piston's
deviation from the rigid slider-crank, and with stress shapes the mid-shank stress
against N / A and N / A ∓ M c / I of the part's own section).

``--kind pendulum``: a revolute joint to ground at the ``--pivot`` interface about
the body's z axis, gravity ``--gravity`` along −y, released at rest from ``--angle``
degrees; mechanism.json checks the period against T = 4 √(I_O / (m g d)) K(sin²(θ₀/2))
(and the small-angle T₀ = 2π √(I_O / (m g d))) and the pivot reaction at each pass
through the bottom against m g + m ω² d, m, d and I_O from the model's rigid-body
invariants.

``--keep-from`` chooses the samples that go into history.csv
(:func:`fxcb.scene.mechanism.history_window`): by default a slider-crank keeps whole
revolutions after the ramp (top dead centre to top dead centre), a pendulum all.
"""
from __future__ import annotations

import argparse
import math
import re
import sys
from pathlib import Path
from typing import Any

import numpy as np

KINDS = ("slider-crank", "pendulum")


def add_parser(sub: Any) -> None:
    """Register ``fxcb mechanism``."""
    p = sub.add_parser(
        "mechanism",
        help="drive a reduced model as a slider-crank or a pendulum in Exudyn; writes the "
             "modal history for fxcb fatigue",
        description=("Drive MODEL.h5 in Exudyn and write DIR/history.csv (the input of fxcb "
                     "fatigue) and DIR/mechanism.json (the set-up and its closed-form "
                     "checks).  --kind slider-crank: the connecting rod of a slider-crank "
                     "(crank pin at --crank, piston at --piston, rod length the distance of "
                     "the two interfaces).  --kind pendulum: a physical pendulum hinged at "
                     "--pivot about the body's z axis, gravity along -y, released at rest "
                     "from --angle; checked against the exact period (complete elliptic "
                     "integral) and the pivot reaction m g + m w^2 d at the bottom.  "
                     "Progress goes to stderr."),
    )
    p.add_argument("model", type=Path, metavar="MODEL.h5")
    p.add_argument("--kind", choices=KINDS, default="slider-crank")
    sc = p.add_argument_group("slider-crank")
    sc.add_argument("--crank", metavar="NAME", help="the interface on the crank pin (big end)")
    sc.add_argument("--piston", metavar="NAME",
                    help="the interface on the piston pin (small end)")
    sc.add_argument("--radius", type=float, help="crank radius [model length]")
    sc.add_argument("--rpm", type=float, help="crank speed after the ramp")
    sc.add_argument("--piston-mass", type=float, help="piston mass [model mass]")
    sc.add_argument("--step", type=float, help="time step [s] (default 2e-4)")
    sc.add_argument("--revolutions", type=float,
                    help="turns at constant speed after the ramp (default 2)")
    sc.add_argument("--ramp", type=float, help="duration of the smooth start [s] (default 0.04)")
    pe = p.add_argument_group("pendulum")
    pe.add_argument("--pivot", metavar="NAME", help="the interface on the pivot")
    pe.add_argument("--angle", type=float,
                    help="release angle from the hanging position [degree], 0 <= angle < 180 "
                         "(default 10)")
    pe.add_argument("--gravity", type=float,
                    help="g along -y [model length/s^2] (default 9.80665 m/s^2 in the "
                         "model's units)")
    pe.add_argument("--periods", type=float,
                    help="duration in exact rigid periods (default 2)")
    pe.add_argument("--steps-per-period", type=int,
                    help="time steps per small-angle period (default 400)")
    p.add_argument("--damping", type=float, default=0.02, dest="damping_ratio",
                   help="stiffness-proportional damping ratio at the first frequency "
                        "(default 0.02)")
    p.add_argument("--keep-from", default="auto", metavar="auto|start|T",
                   help="the samples written to history.csv: 'auto' (default) keeps whole "
                        "revolutions of a slider-crank after its ramp, from the first top "
                        "dead centre to the last (all samples after the ramp when there are "
                        "fewer than two), and every sample of a pendulum; 'start' every "
                        "sample; a number T the samples with t >= T [s]")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output directory")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.add_argument("--json", action="store_true", help="print mechanism.json on stdout")
    p.set_defaults(func=run)


_SLIDER = {"crank": "--crank", "piston": "--piston", "radius": "--radius", "rpm": "--rpm",
           "piston_mass": "--piston-mass", "step": "--step", "revolutions": "--revolutions",
           "ramp": "--ramp"}
_PENDULUM = {"pivot": "--pivot", "angle": "--angle", "gravity": "--gravity",
             "periods": "--periods", "steps_per_period": "--steps-per-period"}
_OPTION = {**_SLIDER, **_PENDULUM, "damping_ratio": "--damping", "axis": "--axis",
           "keep_from": "--keep-from"}
_REQUIRED = {"slider-crank": ("crank", "piston", "radius", "rpm", "piston_mass"),
             "pendulum": ("pivot",)}


def _named(exc: ValueError) -> ValueError:
    """The library's ``key: …`` message with the command's option name."""
    text = str(exc)
    m = re.match(r"(\w+): ", text)
    if m and m.group(1) in _OPTION:
        return ValueError(_OPTION[m.group(1)] + text[len(m.group(1)):])
    return exc


def _options(args: argparse.Namespace) -> dict[str, Any]:
    """The kind's options given on the command line (after checking that the other
    kind's are not, and that the kind's required ones are).
    """
    mine, other = (_SLIDER, _PENDULUM) if args.kind == "slider-crank" else (_PENDULUM, _SLIDER)
    for key, flag in other.items():
        if getattr(args, key) is not None:
            raise ValueError(f"{flag}: not an option of --kind {args.kind}")
    for key in _REQUIRED[args.kind]:
        if getattr(args, key) is None:
            raise ValueError(f"{_OPTION[key]}: required for --kind {args.kind}")
    return {k: getattr(args, k) for k in mine if getattr(args, k) is not None}


def run(args: argparse.Namespace) -> int:
    """``fxcb mechanism``: check everything, run, then write the output set."""
    from fxcb import modelio
    from fxcb.modelio.files import atomic_write_set, bytes_writer, check_dir_creatable, strict_json
    from fxcb.scene import mechanism as M

    given = _options(args)
    if not (math.isfinite(args.damping_ratio) and args.damping_ratio >= 0):
        raise ValueError(f"--damping: must be ≥ 0 (got {args.damping_ratio!r})")
    keep_t = None
    if args.keep_from not in ("auto", "start"):
        try:
            keep_t = float(args.keep_from)
        except ValueError:
            raise ValueError(f"--keep-from: 'auto', 'start' or a time in s (got "
                             f"{args.keep_from!r})") from None
        if not (math.isfinite(keep_t) and keep_t >= 0):
            raise ValueError(f"--keep-from: must be a time ≥ 0 s (got {args.keep_from!r})")
    check_dir_creatable(args.out)
    try:
        body = modelio.load(args.model)
    except FileNotFoundError as exc:
        raise ValueError(str(exc)) from None
    if args.kind == "pendulum":
        return _pendulum(args, body, M.Pendulum(**{"angle": 10.0, **given,
                                                   "damping_ratio": args.damping_ratio}),
                         keep_t)
    setup = M.SliderCrank(**given, damping_ratio=args.damping_ratio)
    try:
        M.check_setup(body, setup)
        _keep_within(keep_t, setup.end_time)
        res = M.simulate(body, setup, progress=None if args.quiet else sys.stderr)
        keep, what = M.history_window(res, args.keep_from)
    except ValueError as exc:
        raise _named(exc) from None
    idx = M.tdc_indices(res)
    f_ref = M.tdc_force_reference(setup, res.length)
    f_tdc = np.abs(res.force[idx, 0])
    report: dict[str, Any] = {
        "model": str(args.model), "kind": args.kind,
        "setup": {"crank": setup.crank, "piston": setup.piston, "radius": setup.radius,
                  "rpm": setup.rpm, "piston_mass": setup.piston_mass, "step_s": setup.step,
                  "revolutions": setup.revolutions, "ramp_s": setup.ramp,
                  "damping_ratio": setup.damping_ratio, "end_time_s": setup.end_time},
        "rod_length": res.length, "coordinates": int(res.q.shape[1]),
        "steps": int(res.t.size), "simulation_wall_s": res.wall_s,
        "tdc_force": f_tdc.tolist(), "tdc_force_reference": f_ref,
        "tdc_force_rel_err": float(np.max(np.abs(f_tdc / f_ref - 1))) if idx.size else None,
        "piston_deviation_from_rigid": M.piston_error(res),
        "history": "history.csv", "history_window": _window(res.t, keep, what, args.keep_from),
    }
    if body.stress_shapes is not None:
        try:
            shank = M.shank_check(body, res)
        except ValueError as exc:
            report["mid_shank"] = {"skipped": str(exc)}
        else:
            report["mid_shank"] = {k: v for k, v in shank.items() if k != "history"}
    text = strict_json(report, "mechanism.json", indent=1)
    out = Path(args.out)
    atomic_write_set([(out / "history.csv", bytes_writer(M.history_csv(res, keep).encode())),
                      (out / "mechanism.json", bytes_writer(text.encode()))])
    if args.json:
        print(text)
        return 0
    print(f"{body.name}: slider-crank at {setup.rpm:g} rpm, l = {res.length:.6g}, "
          f"{res.t.size} steps, {res.q.shape[1]} coordinates")
    if idx.size:
        print(f"  piston-pin force at TDC: {', '.join(f'{f:.6g}' for f in f_tdc)} "
              f"(m_p r ω² (1 + r/l) = {f_ref:.6g}; max rel. diff. "
              f"{report['tdc_force_rel_err']:.3g})")
    shank = report.get("mid_shank", {})
    if shank.get("tdc_rel_err") is not None:
        print(f"  mid-shank σ at TDC vs N/A: max rel. diff. {shank['tdc_rel_err']:.3g}; "
              f"over the last revolution vs N/A ∓ Mc/I: {shank['revolution_rel_err']:.3g} "
              f"(A = {shank['area']:.6g}, I = {shank['second_moment']:.6g} from the mesh)")
    _wrote(args, out, keep.size, what)
    return 0


def _window(t: Any, keep: Any, what: str, keep_from: str) -> dict[str, Any]:
    return {"keep_from": keep_from, "rows": int(keep.size), "from_s": float(t[keep[0]]),
            "to_s": float(t[keep[-1]]), "what": what}


def _wrote(args: argparse.Namespace, out: Path, rows: int, what: str) -> None:
    print(f"  history.csv: {rows} samples, {what}")
    print(f"wrote {out / 'history.csv'} and {out / 'mechanism.json'}")
    print(f"next: fxcb fatigue {args.model} {out / 'history.csv'} --sn SN.toml")


def _keep_within(keep_t: float | None, end: float) -> None:
    """Refuse a ``--keep-from`` time after the run's end before the run."""
    if keep_t is not None and keep_t > end:
        raise ValueError(f"--keep-from: {keep_t:g} s is after the run's end ({end:g} s)")


def _pendulum(args: argparse.Namespace, body: Any, setup: Any, keep_t: float | None) -> int:
    """``--kind pendulum``: run, check against the rigid pendulum, write the set."""
    from fxcb.modelio.files import atomic_write_set, bytes_writer, strict_json
    from fxcb.scene import mechanism as M

    try:
        _keep_within(keep_t, setup.periods * M.pendulum_rigid(body, setup).period)
        res = M.simulate_pendulum(body, setup, progress=None if args.quiet else sys.stderr)
        keep, what = M.history_window(res, args.keep_from)
    except ValueError as exc:
        raise _named(exc) from None
    checks = M.pendulum_checks(res)
    report: dict[str, Any] = {
        "model": str(args.model), "kind": args.kind,
        "setup": {"pivot": setup.pivot, "angle_deg": setup.angle,
                  "gravity": res.rigid.gravity, "periods": setup.periods,
                  "steps_per_period": setup.steps_per_period,
                  "damping_ratio": setup.damping_ratio,
                  "end_time_s": setup.periods * res.rigid.period},
        "coordinates": int(res.q.shape[1]), "steps": int(res.t.size),
        "simulation_wall_s": res.wall_s, **checks,
        "history": "history.csv", "history_window": _window(res.t, keep, what, args.keep_from),
    }
    text = strict_json(report, "mechanism.json", indent=1)
    out = Path(args.out)
    atomic_write_set([(out / "history.csv", bytes_writer(M.history_csv(res, keep).encode())),
                      (out / "mechanism.json", bytes_writer(text.encode()))])
    if args.json:
        print(text)
        return 0
    rig = res.rigid
    print(f"{body.name}: pendulum at {setup.pivot} from {setup.angle:g}°, m = {rig.mass:.6g}, "
          f"d = {rig.arm:.6g}, I_O = {rig.inertia:.6g}, {res.t.size} steps, "
          f"{res.q.shape[1]} coordinates")
    if checks["period"] is not None:
        print(f"  period {checks['period']:.6g} s (exact rigid T = {rig.period:.6g} s, "
              f"rel. diff. {checks['period_rel_err']:.3g}; small-angle T₀ = "
              f"{rig.small_angle_period:.6g} s)")
    if checks["bottom_reaction"]:
        print(f"  pivot reaction at the bottom: "
              f"{', '.join(f'{f:.6g}' for f in checks['bottom_reaction'])} "
              f"(m g + m ω² d = {rig.bottom_reaction:.6g}; max rel. diff. "
              f"{checks['bottom_reaction_rel_err']:.3g})")
    _wrote(args, out, keep.size, what)
    return 0
