"""A flexible slider-crank in Exudyn: the 3D connecting rod reduced by fxcb, its stresses
and fatigue damage.

The rod of examples/conrod3d_stress.toml (centre distance l = 150 mm, improved CB
method 2, residual vectors on, stress shapes) is exported with
``fxcb export --to exudyn`` and driven as a slider-crank: the big-end interface node
follows a crank pin of radius r = 50 mm (a GenericJoint to ground whose offset is the
prescribed pin motion, free rotation about z), the small-end node carries a piston of
m_p = 0.4 kg sliding on the x axis (a point mass held in y and z, a spherical joint to
the rod).  The crank speed ramps smoothly (quintic velocity profile) to a constant
3000 rpm in 0.1 s, with 2 % stiffness-proportional damping at the rod's first
frequency.  Checks, printed with their references:

* the small-end force at each top dead centre against the analytic slider-crank
  m_p r ω² (1 + r/l) (rigid rod, the rod's own mass does not load the piston pin);
* the rigid limit: the same rod with K̄ × 10⁴ follows the rigid piston position
  x_p = r cos θ + √(l² − r² sin² θ);
* the axial stress σ_xx at mid-shank (Exudyn's modal coordinates through fxcb's
  stress shapes, σ(q) = Σ q_j σ_j) at top dead centre against N / A, and over the
  last revolution at the two fibres against N / A ∓ M c / I: N and M the axial force
  and bending moment at the cut from the rigid-body inertia loading of the piston and
  of the rod between the small end and the cut (rigid slider-crank kinematics at
  constant ω, the rod's acceleration field integrated over its stored tetrahedra, the
  piston-pin force from the moment balance of the whole rod about the crank pin); at
  TDC the rod's angular acceleration vanishes and so does M;
* the fatigue damage of one revolution at the hot spot (Miner, examples/durability/
  sn_steel.toml) and its growth with crank speed (a small sweep, plotted).

The references are closed forms: the slider-crank's kinematics and d'Alembert forces,
and N / A, M c / I of the shank section, A and I integrated over the part's own mesh
cut at the shank station (:func:`fxcb.scene.mechanism.mesh_section`; whatever the
part, not the built-in conrod's w × t).

The mechanism, its Exudyn run and its checks are the library's
(:mod:`fxcb.scene.mechanism`, also ``fxcb mechanism``); this script only chooses the
runs, the damage sweep and the figure.

    .venv/bin/python examples/slider_crank_exudyn.py [--out DIR] [--spec SPEC.toml]
    .venv/bin/python examples/slider_crank_exudyn.py --quick --out DIR

Every file goes to DIR (default: the repository's results/local/slider_crank,
ignored by git), from any working directory.  The full run uses
DIR/conrod3d_stress.h5 (``fxcb reduce SPEC --out DIR/conrod3d_stress.h5``,
mesh.size = 4 mm, if it is missing) and simulates
0.16 s (a 0.1 s ramp, three revolutions at speed, Δt = 1e-4 s) at 2000, 3000 and
4000 rpm plus the rigid limit.  ``--quick`` reduces the same spec at mesh.size = 8 mm
into the output directory, ramps in 0.04 s, runs two revolutions at Δt = 2e-4 s and
only 3000 rpm plus the rigid limit: the same checks and one damage number.  Both write
``slider_crank.json`` (every number they print) and ``slider_crank.png``.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from fxcb.scene.mechanism import SliderCrank, SliderCrankRun, mesh_section

ROOT = Path(__file__).resolve().parents[1]
R_CRANK, M_PISTON = 0.05, 0.4          # m, kg (issue 12 §4)

#: The two modes of the example: mesh size [m], time step [s], ramp and end time [s],
#: the speeds of the damage sweep [rpm].
FULL = {"mesh_size": 0.004, "step": 1e-4, "ramp": 0.1, "end": 0.16,
        "rpm": (2000.0, 3000.0, 4000.0)}
QUICK = {"mesh_size": 0.008, "step": 2e-4, "ramp": 0.04, "end": 0.085, "rpm": (3000.0,)}

__all__ = ["main", "mesh_section"]


def _setup(rpm: float, mode: dict, stiffness_factor: float = 1.0) -> SliderCrank:
    """The rod's big end on the crank pin, its small end on the piston, until ``end``."""
    revolutions = (mode["end"] - mode["ramp"]) * rpm / 60
    return SliderCrank(crank="big", piston="small", radius=R_CRANK, rpm=rpm,
                       piston_mass=M_PISTON, step=mode["step"], revolutions=revolutions,
                       ramp=mode["ramp"], stiffness_factor=stiffness_factor)


def main(argv: list[str] | None = None) -> dict:
    """Run the example (``--quick`` or the full run); returns the report it writes."""
    ap = argparse.ArgumentParser(description="A flexible slider-crank in Exudyn.")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "local" / "slider_crank",
                    help="output directory (default: results/local/slider_crank of the "
                         "repository, ignored by git)")
    ap.add_argument("--spec", type=Path, default=ROOT / "examples" / "conrod3d_stress.toml",
                    help="the rod's spec: two interfaces small and big, stress shapes")
    ap.add_argument("--quick", action="store_true",
                    help="mesh.size 8 mm (reduced into --out), a 0.04 s ramp, two "
                         "revolutions at dt = 2e-4 s, 3000 rpm only")
    ap.add_argument("--step", type=float, help="time step [s]")
    ap.add_argument("--end", type=float, help="simulated time [s]")
    ap.add_argument("--rpm", type=float, nargs="+", help="speeds of the damage sweep")
    args = ap.parse_args(argv)
    mode = dict(QUICK if args.quick else FULL)
    for key in ("step", "end", "rpm"):
        if getattr(args, key) is not None:
            mode[key] = getattr(args, key)
    args.out = args.out.expanduser().absolute()
    args.out.mkdir(parents=True, exist_ok=True)


    from fxcb import modelio
    from fxcb.cli.fatigue import read_sn
    from fxcb.durability.fatigue import modal_damage
    from fxcb.modelio.exudyn import interface_weights
    from fxcb.scene import mechanism as M

    spec_file = args.spec.expanduser().absolute()
    model = args.out / f"{spec_file.stem}.h5"
    if args.quick:
        _reduce(spec_file, model, mode["mesh_size"])
    elif not model.is_file():
        subprocess.run([sys.executable, "-m", "fxcb", "reduce", str(spec_file), "--out",
                        str(model), "--no-xdmf"], check=True)
    body = modelio.load(model)
    report: dict = {"model": str(model), "quick": bool(args.quick),
                    "mesh_size_m": float(body.provenance["spec"]["mesh"]["size"]),
                    "coordinates": int(body.stiffness.shape[0]),
                    "residual_vectors": body.static_completeness.residual_vectors,
                    "interface_surface_nodes": {k: int(interface_weights(body, k)[0].size)
                                                for k in body.interface_names}}
    wall: dict[str, float] = {}

    def timed(name: str, setup: SliderCrank) -> SliderCrankRun:
        run = M.simulate(body, setup)
        wall[name] = run.wall_s
        return run

    # 1. flexible rod at 3000 rpm: the pin force at TDC
    res = timed("3000 rpm", _setup(3000.0, mode))
    f_ref = M.tdc_force_reference(res.setup, res.length)
    idx = M.tdc_indices(res)
    f_tdc = np.abs(res.force[idx, 0])
    report["tdc_force_n"] = f_tdc.tolist()
    report["tdc_force_reference_n"] = f_ref
    report["tdc_force_rel_err"] = float(np.max(np.abs(f_tdc / f_ref - 1)))

    # 2. rigid limit: K̄ × 1e4; the piston position against the closed form
    rig = timed("rigid limit", _setup(3000.0, mode, stiffness_factor=1e4))
    report["stroke_m"] = 2 * R_CRANK
    report["rigid_piston_max_err_m"] = M.piston_error(rig)
    report["flexible_piston_max_dev_m"] = M.piston_error(res)

    # 3. mid-shank σ_xx: N/A at TDC, N/A ∓ M c/I at the fibres over the last revolution
    report["mid_shank"] = _si(M.shank_check(body, res))

    # 4. damage of one revolution at the hot spot, and a speed sweep
    curve, correction, opts = read_sn(ROOT / "examples" / "durability" / "sn_steel.toml")
    sweep = []
    for rpm in mode["rpm"]:
        run = res if rpm == 3000.0 else timed(f"{rpm:g} rpm", _setup(rpm, mode))
        t = run.t
        one = (t >= t[-1] - 2 * np.pi / run.setup.omega)      # the last revolution
        dmg = modal_damage(body.stress_shapes, run.q[one], curve, body.stress_unit,
                           quantity=opts.quantity, correction=correction, residue="repeat")
        i = int(np.argmax(dmg.damage))
        node = int(dmg.nodes[i])
        sweep.append({"rpm": rpm, "damage_per_revolution": float(dmg.damage[i]),
                      "node": node, "node_position_m": body.node_coordinates[node].tolist(),
                      "peak_stress_pa": float(dmg.peak[i])})
    report["damage_sweep"] = sweep
    report["settings"] = {"step_s": mode["step"], "end_s": mode["end"],
                          "ramp_s": mode["ramp"], "rpm": list(mode["rpm"])}
    report["simulation_wall_s"] = wall
    (args.out / "slider_crank.json").write_text(json.dumps(report, indent=1))
    _plot(res, rig, f_ref, report["mid_shank"], sweep, args.out / "slider_crank.png")
    print(json.dumps({k: v for k, v in report.items() if k != "mid_shank"}, indent=1))
    print(json.dumps({k: v for k, v in report["mid_shank"].items() if k != "history"},
                     indent=1))
    return report


#: The library's keys of :func:`fxcb.scene.mechanism.shank_check` → the report's (SI).
_SI_KEYS = {"area": "area_m2", "second_moment": "second_moment_m4", "cut_xi": "cut_x_m",
            "section_centroid_eta": "section_centroid_y_m",
            "tdc_axial_force": "tdc_axial_force_n", "tdc_moment": "tdc_moment_nm",
            "tdc_sigma_ref": "tdc_sigma_ref_pa", "tdc_sigma": "tdc_sigma_xx_pa",
            "revolution_max_sigma_ref": "revolution_max_sigma_ref_pa",
            "axial_max_ref": "axial_max_ref_pa", "bending_max_ref": "bending_max_ref_pa",
            "bending_max_fe": "bending_max_fe_pa"}


def _si(shank: dict) -> dict:
    """The shank check with the report's key names (the model is in SI units)."""
    out = {_SI_KEYS.get(k, k): v for k, v in shank.items() if k != "history"}
    h = shank["history"]
    out["history"] = {"theta_rad": h["theta_rad"],
                      **{f"{f}_sigma_xx_pa": h[f"{f}_sigma"] for f in ("top", "bottom")},
                      **{f"{f}_ref_pa": h[f"{f}_ref"] for f in ("top", "bottom")}}
    return out


def _reduce(spec_file: Path, model: Path, mesh_size: float) -> None:
    """The spec reduced at another mesh size into ``model`` (no XDMF)."""
    import tomllib

    from fxcb import modelio
    from fxcb import spec as S
    from fxcb.pipeline.component import build_component, to_body

    data = tomllib.loads(spec_file.read_text())
    spec = S.parse(S.with_overrides(data, {"mesh.size": mesh_size, "output.xdmf": False,
                                           "output.file": str(model)}))
    modelio.write(to_body(build_component(spec)), model)




def _plot(res, rig, f_ref, shank, sweep, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 4, figsize=(17, 3.8))
    from fxcb.scene.mechanism import rigid_piston

    t = res.t
    ax[0].plot(t, res.force[:, 0], lw=0.8, label="flexible rod (Exudyn)")
    ax[0].axhline(f_ref, color="k", ls="--", lw=0.8, label="m_p r ω² (1 + r/l)")
    ax[0].axhline(-f_ref, color="k", ls="--", lw=0.8)
    ax[0].set_ylim(-3 * f_ref, 3 * f_ref)
    ax[0].set_xlabel("t [s]")
    ax[0].set_ylabel("piston-pin force x [N]")
    ax[0].legend(fontsize=7)
    for run, label in ((rig, "K̄ × 10⁴ (rigid limit)"), (res, "flexible rod")):
        dev = run.x_piston - rigid_piston(run.theta, R_CRANK, run.length)
        ax[1].plot(run.t, dev * 1e6, lw=0.8, label=label)
    ax[1].set_xlabel("t [s]")
    ax[1].set_ylabel("piston x − rigid slider-crank [µm]")
    ax[1].legend(fontsize=7)
    h = shank["history"]
    deg = np.degrees(np.asarray(h["theta_rad"]) - 2 * np.pi * np.floor(h["theta_rad"][0]
                                                                        / (2 * np.pi)))
    for fibre, colour in (("top", "C0"), ("bottom", "C1")):
        ax[2].plot(deg, np.asarray(h[f"{fibre}_sigma_xx_pa"]) / 1e6, color=colour, lw=1.0,
                   label=f"{fibre} fibre, fxcb stress shapes")
        ax[2].plot(deg, np.asarray(h[f"{fibre}_ref_pa"]) / 1e6, color=colour, ls="--", lw=0.8,
                   label=f"{fibre}: N/A ∓ M c/I")
    ax[2].set_xlabel("crank angle [deg]")
    ax[2].set_ylabel("mid-shank σ_xx [MPa]")
    ax[2].legend(fontsize=6)
    rpm = [s["rpm"] for s in sweep]
    ax[3].loglog(rpm, [s["damage_per_revolution"] for s in sweep], "o-")
    ax[3].set_xlabel("crank speed [rpm]")
    ax[3].set_ylabel("hot-spot damage per revolution")
    ax[3].grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
