"""``fxcb mechanism``: a reduced model driven as a mechanism in Exudyn.

``--kind slider-crank``: the ``--crank`` interface follows a crank pin of radius
``--radius``, the ``--piston`` interface carries a piston of ``--piston-mass`` on the
x axis (:mod:`fxcb.scene.mechanism`).  Outputs, written as one set into ``--out``
after the run: ``history.csv`` (time and the model's r coordinates per step, the
format of ``fxcb fatigue``) and ``mechanism.json`` (the set-up and the checks: the
piston-pin force at each top dead centre against m_p r ω² (1 + r/l), the piston's
deviation from the rigid slider-crank, and with stress shapes the mid-shank stress
against N / A and N / A ∓ M c / I of the part's own section).
"""
from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path
from typing import Any

import numpy as np

KINDS = ("slider-crank",)


def add_parser(sub: Any) -> None:
    """Register ``fxcb mechanism``."""
    p = sub.add_parser(
        "mechanism",
        help="drive a reduced model as a slider-crank in Exudyn; writes the modal history "
             "for fxcb fatigue",
        description=("Drive MODEL.h5 as the connecting rod of a slider-crank in Exudyn "
                     "(crank pin at --crank, piston at --piston, rod length the distance of "
                     "the two interfaces) and write DIR/history.csv (the input of fxcb "
                     "fatigue) and DIR/mechanism.json (the set-up and its closed-form "
                     "checks).  Progress goes to stderr."),
    )
    p.add_argument("model", type=Path, metavar="MODEL.h5")
    p.add_argument("--kind", choices=KINDS, default="slider-crank")
    p.add_argument("--crank", required=True, metavar="NAME",
                   help="the interface on the crank pin (big end)")
    p.add_argument("--piston", required=True, metavar="NAME",
                   help="the interface on the piston pin (small end)")
    p.add_argument("--radius", type=float, required=True, help="crank radius [model length]")
    p.add_argument("--rpm", type=float, required=True, help="crank speed after the ramp")
    p.add_argument("--piston-mass", type=float, required=True, help="piston mass [model mass]")
    p.add_argument("--step", type=float, default=2e-4, help="time step [s] (default 2e-4)")
    p.add_argument("--revolutions", type=float, default=2.0,
                   help="turns at constant speed after the ramp (default 2)")
    p.add_argument("--ramp", type=float, default=0.04,
                   help="duration of the smooth start [s] (default 0.04)")
    p.add_argument("--damping", type=float, default=0.02, dest="damping_ratio",
                   help="stiffness-proportional damping ratio at the first frequency "
                        "(default 0.02)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output directory")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.add_argument("--json", action="store_true", help="print mechanism.json on stdout")
    p.set_defaults(func=run)


_OPTION = {"crank": "--crank", "piston": "--piston", "radius": "--radius", "rpm": "--rpm",
           "piston_mass": "--piston-mass", "step": "--step", "revolutions": "--revolutions",
           "ramp": "--ramp", "damping_ratio": "--damping", "axis": "--axis"}


def _named(exc: ValueError) -> ValueError:
    """The library's ``key: …`` message with the command's option name."""
    text = str(exc)
    m = re.match(r"(\w+): ", text)
    if m and m.group(1) in _OPTION:
        return ValueError(_OPTION[m.group(1)] + text[len(m.group(1)):])
    return exc


def run(args: argparse.Namespace) -> int:
    """``fxcb mechanism``: check everything, run, then write the output set."""
    from fxcb import modelio
    from fxcb.modelio.files import atomic_write_set, bytes_writer, check_dir_creatable, strict_json
    from fxcb.scene import mechanism as M

    check_dir_creatable(args.out)
    try:
        body = modelio.load(args.model)
    except FileNotFoundError as exc:
        raise ValueError(str(exc)) from None
    setup = M.SliderCrank(crank=args.crank, piston=args.piston, radius=args.radius,
                          rpm=args.rpm, piston_mass=args.piston_mass, step=args.step,
                          revolutions=args.revolutions, ramp=args.ramp,
                          damping_ratio=args.damping_ratio)
    try:
        M.check_setup(body, setup)
        res = M.simulate(body, setup, progress=None if args.quiet else sys.stderr)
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
        "history": "history.csv",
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
    atomic_write_set([(out / "history.csv", bytes_writer(M.history_csv(res).encode())),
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
    print(f"wrote {out / 'history.csv'} and {out / 'mechanism.json'}")
    print(f"next: fxcb fatigue {args.model} {out / 'history.csv'} --sn SN.toml")
    return 0
