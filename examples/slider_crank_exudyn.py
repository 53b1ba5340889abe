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
cut at the shank station (:func:`mesh_section`; whatever the part, not the built-in
conrod's w × t).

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
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
R_CRANK, M_PISTON = 0.05, 0.4          # m, kg (issue 12 §4)

#: The two modes of the example: mesh size [m], time step [s], ramp and end time [s],
#: the speeds of the damage sweep [rpm].
FULL = {"mesh_size": 0.004, "step": 1e-4, "ramp": 0.1, "end": 0.16,
        "rpm": (2000.0, 3000.0, 4000.0)}
QUICK = {"mesh_size": 0.008, "step": 2e-4, "ramp": 0.04, "end": 0.085, "rpm": (3000.0,)}


def crank_angle(t: float, omega: float, ramp: float) -> tuple[float, float]:
    """(θ, θ̇) of the smooth start: θ̇ = ω s(t/T), s(τ) = 10τ³ − 15τ⁴ + 6τ⁵."""
    if t >= ramp:
        return omega * (t - ramp / 2), omega
    tau = t / ramp
    return (omega * ramp * (2.5 * tau**4 - 3 * tau**5 + tau**6),
            omega * (10 * tau**3 - 15 * tau**4 + 6 * tau**5))


def simulate(cms_file: Path, meta: dict, rpm: float, t_end: float, step: float, ramp: float,
             stiffness_factor: float = 1.0, damping_ratio: float = 0.02) -> dict:
    """One run; returns the sampled time, crank angle, piston x, small-end force and
    the modal coordinates."""
    import exudyn as exu
    from exudyn.FEM import ObjectFFRFreducedOrderInterface
    from exudyn.itemInterface import (
        GenericJoint,
        MarkerBodyRigid,
        MarkerNodeCoordinate,
        MarkerNodePosition,
        MarkerSuperElementPosition,
        MarkerSuperElementRigid,
        NodePointGround,
        ObjectConnectorCoordinate,
        ObjectGround,
        SphericalJoint,
        VGenericJoint,
        VSphericalJoint,
    )

    omega = rpm * 2 * np.pi / 60
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    cms = ObjectFFRFreducedOrderInterface()
    cms.LoadFromFile(str(cms_file))
    if stiffness_factor != 1.0:
        cms.stiffnessMatrixReduced = cms.stiffnessMatrixReduced * stiffness_factor
    length = float(np.linalg.norm(np.subtract(meta["interfaces"]["big"]["position"],
                                              meta["interfaces"]["small"]["position"])))
    f1 = meta["frequencies_hz"][0] * np.sqrt(stiffness_factor)
    beta = 2 * damping_ratio / (2 * np.pi * f1)
    rot = np.diag([-1.0, -1.0, 1.0])                 # body x → global −x (Rz(π))
    small0 = np.array([R_CRANK + length, 0.0, 0.0])
    ffrf = cms.AddObjectFFRFreducedOrder(mbs, positionRef=small0.tolist(),
                                         rotationMatrixRef=rot.tolist(),
                                         stiffnessProportionalDamping=beta)["oFFRFreducedOrder"]
    ground = mbs.AddObject(ObjectGround(referencePosition=[0, 0, 0]))
    big = meta["interfaces"]["big"]
    m_big = mbs.AddMarker(MarkerSuperElementRigid(
        bodyNumber=ffrf, offset=[0, 0, 0], meshNodeNumbers=np.array(big["mesh_nodes"]),
        weightingFactors=np.array(big["weights"])))
    pin0 = [R_CRANK, 0.0, 0.0]
    m_pin = mbs.AddMarker(MarkerBodyRigid(bodyNumber=ground, localPosition=pin0))

    def pin_offset(mbs_, t, item, offset):
        th, _ = crank_angle(t, omega, ramp)
        return [R_CRANK * (np.cos(th) - 1), R_CRANK * np.sin(th), 0, 0, 0, 0]

    def pin_offset_t(mbs_, t, item, offset):
        th, w = crank_angle(t, omega, ramp)
        return [-R_CRANK * np.sin(th) * w, R_CRANK * np.cos(th) * w, 0, 0, 0, 0]

    mbs.AddObject(GenericJoint(markerNumbers=[m_pin, m_big], constrainedAxes=[1, 1, 1, 1, 1, 0],
                               offsetUserFunction=pin_offset, offsetUserFunction_t=pin_offset_t,
                               visualization=VGenericJoint(show=False)))
    small = meta["interfaces"]["small"]
    m_small = mbs.AddMarker(MarkerSuperElementPosition(
        bodyNumber=ffrf, meshNodeNumbers=np.array(small["mesh_nodes"]),
        weightingFactors=np.array(small["weights"])))
    piston = mbs.CreateMassPoint(referencePosition=small0.tolist(), physicsMass=M_PISTON,
                                 show=False)
    n_piston = mbs.GetObject(piston)["nodeNumber"]
    m_piston = mbs.AddMarker(MarkerNodePosition(nodeNumber=n_piston))
    # the pin joint: x, y (z follows from the big-end joint; constraining it too would
    # make the planar mechanism over-constrained)
    pin_joint = mbs.AddObject(SphericalJoint(markerNumbers=[m_piston, m_small],
                                             constrainedAxes=[1, 1, 0],
                                             visualization=VSphericalJoint(show=False)))
    n_ground = mbs.AddNode(NodePointGround(referenceCoordinates=[0, 0, 0]))
    for axis in (1, 2):                              # the piston slides along x
        mg = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=n_ground, coordinate=0))
        mp = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=n_piston, coordinate=axis))
        mbs.AddObject(ObjectConnectorCoordinate(markerNumbers=[mg, mp]))
    n_modal = mbs.GetObject(ffrf)["nodeNumbers"][1]
    samples: dict[str, list] = {"t": [], "theta": [], "x_piston": [], "force": [], "q": []}

    def record(mbs_, t):
        # the crank angle of the recorded state itself: the angle of the big-end node
        # about the crank axis (the prescribed θ(t) is one step ahead of the state a
        # pre-step function sees)
        pin = mbs_.GetMarkerOutput(m_big, exu.OutputVariableType.Position)
        samples["t"].append(t)
        samples["theta"].append(float(np.arctan2(pin[1], pin[0])))
        samples["x_piston"].append(mbs_.GetNodeOutput(n_piston, exu.OutputVariableType.Position)[0])
        samples["force"].append(list(mbs_.GetObjectOutput(pin_joint, exu.OutputVariableType.Force)))
        samples["q"].append(list(mbs_.GetNodeOutput(n_modal, exu.OutputVariableType.Coordinates)))
        return True

    mbs.SetPreStepUserFunction(record)
    mbs.Assemble()
    settings = exu.SimulationSettings()
    settings.timeIntegration.numberOfSteps = int(round(t_end / step))
    settings.timeIntegration.endTime = t_end
    settings.timeIntegration.verboseMode = 0
    settings.timeIntegration.generalizedAlpha.spectralRadius = 0.8
    settings.timeIntegration.newton.useModifiedNewton = True
    settings.solutionSettings.writeSolutionToFile = False
    ok = mbs.SolveDynamic(settings)
    if not ok:
        raise RuntimeError(f"Exudyn's dynamic solver did not converge at {rpm} rpm")
    out = {k: np.asarray(v) for k, v in samples.items()}
    out["theta"] = np.unwrap(out["theta"])
    return out | {"omega": omega, "length": length, "ramp": ramp}


def tdc_indices(res: dict) -> np.ndarray:
    """Samples nearest each top dead centre θ = 2πk after the ramp."""
    th, t = res["theta"], res["t"]
    ks = np.arange(int(np.ceil(th[t >= res["ramp"]][0] / (2 * np.pi))),
                   int(th[-1] // (2 * np.pi)) + 1)
    return np.array([int(np.argmin(np.abs(th - 2 * np.pi * k))) for k in ks])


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

    py = [sys.executable, "-m", "fxcb"]
    spec_file = args.spec.expanduser().absolute()
    model = args.out / f"{spec_file.stem}.h5"
    if args.quick:
        _reduce(spec_file, model, mode["mesh_size"])
    elif not model.is_file():
        subprocess.run([*py, "reduce", str(spec_file), "--out", str(model), "--no-xdmf"],
                       check=True)
    subprocess.run([*py, "export", "--to", "exudyn", str(model), "--out", str(args.out)],
                   check=True, capture_output=True)
    body = modelio.load(model)
    meta = json.loads((args.out / f"{model.stem}.exudyn.json").read_text())
    cms = args.out / f"{model.stem}.exudyn.hdf5"
    step, end, ramp = mode["step"], mode["end"], mode["ramp"]
    report: dict = {"model": str(model), "quick": bool(args.quick),
                    "mesh_size_m": float(body.provenance["spec"]["mesh"]["size"]),
                    "coordinates": int(body.stiffness.shape[0]),
                    "residual_vectors": body.static_completeness.residual_vectors,
                    "interface_surface_nodes": {k: len(v["mesh_nodes"])
                                                for k, v in meta["interfaces"].items()}}
    wall: dict[str, float] = {}

    def timed(name: str, *a, **kw) -> dict:
        t0 = time.perf_counter()
        out = simulate(*a, **kw)
        wall[name] = time.perf_counter() - t0
        return out

    # 1. flexible rod at 3000 rpm: the pin force at TDC
    res = timed("3000 rpm", cms, meta, 3000.0, end, step, ramp)
    omega, length = res["omega"], res["length"]
    f_ref = M_PISTON * R_CRANK * omega**2 * (1 + R_CRANK / length)
    idx = tdc_indices(res)
    f_tdc = np.abs(res["force"][idx, 0])
    report["tdc_force_n"] = f_tdc.tolist()
    report["tdc_force_reference_n"] = f_ref
    report["tdc_force_rel_err"] = float(np.max(np.abs(f_tdc / f_ref - 1)))

    # 2. rigid limit: K̄ × 1e4; the piston position against the closed form
    rig = timed("rigid limit", cms, meta, 3000.0, end, step, ramp, stiffness_factor=1e4)
    report["stroke_m"] = 2 * R_CRANK
    report["rigid_piston_max_err_m"] = _piston_error(rig)
    report["flexible_piston_max_dev_m"] = _piston_error(res)

    # 3. mid-shank σ_xx: N/A at TDC, N/A ∓ M c/I at the fibres over the last revolution
    report["mid_shank"] = _shank_check(body, res, idx, mode["mesh_size"])

    # 4. damage of one revolution at the hot spot, and a speed sweep
    curve, correction, opts = read_sn(ROOT / "examples" / "durability" / "sn_steel.toml")
    sweep = []
    for rpm in mode["rpm"]:
        run = res if rpm == 3000.0 else timed(f"{rpm:g} rpm", cms, meta, rpm, end, step, ramp)
        w = rpm * 2 * np.pi / 60
        t = run["t"]
        one = (t >= t[-1] - 2 * np.pi / w)             # the last revolution
        dmg = modal_damage(body.stress_shapes, run["q"][one], curve, body.stress_unit,
                           quantity=opts.quantity, correction=correction, residue="repeat")
        i = int(np.argmax(dmg.damage))
        node = int(dmg.nodes[i])
        sweep.append({"rpm": rpm, "damage_per_revolution": float(dmg.damage[i]),
                      "node": node, "node_position_m": body.node_coordinates[node].tolist(),
                      "peak_stress_pa": float(dmg.peak[i])})
    report["damage_sweep"] = sweep
    report["settings"] = {"step_s": step, "end_s": end, "ramp_s": ramp,
                          "rpm": list(mode["rpm"])}
    report["simulation_wall_s"] = wall
    (args.out / "slider_crank.json").write_text(json.dumps(report, indent=1))
    _plot(res, rig, f_ref, report["mid_shank"], sweep, args.out / "slider_crank.png")
    print(json.dumps({k: v for k, v in report.items() if k != "mid_shank"}, indent=1))
    print(json.dumps({k: v for k, v in report["mid_shank"].items() if k != "history"},
                     indent=1))
    return report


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


def rigid_piston(theta: np.ndarray, length: float) -> np.ndarray:
    """Piston position of the rigid slider-crank, x_p = r cos θ + √(l² − r² sin² θ)."""
    return R_CRANK * np.cos(theta) + np.sqrt(length**2 - (R_CRANK * np.sin(theta))**2)


def _piston_error(res: dict) -> float:
    """max |x_p − x_p,rigid(θ)| after the ramp [m]."""
    late = res["t"] >= res["ramp"]
    return float(np.max(np.abs(res["x_piston"][late]
                               - rigid_piston(res["theta"][late], res["length"]))))


def rigid_kinematics(theta: np.ndarray, omega: float, length: float) -> dict:
    """The rigid slider-crank at constant ω, per crank angle θ (n,), with the rod's
    frame e_x from the small end S to the crank pin B, e_y = e_z × e_x:

        x_S = r c + l D,  D = √(1 − λ² s²),  λ = r / l,  c, s = cos θ, sin θ,
        ẋ_S = ω x',  ẍ_S = ω² x'',  x' = −r s − r λ s c / D,
        x'' = −r c − r λ ((c² − s²) / D + λ² s² c² / D³),

    the rod's angular velocity φ̇ = (v_B − v_S)·e_y / l and acceleration
    φ̈ = (a_B − a_S)·e_y / l, with v_B = r ω (−s, c), a_B = −r ω² (c, s).

    Returns:
        'a_s' (n, 2) a_S in the rod's frame [m/s²], 'x_s' (n,) [m], 'phi_t' (n,)
        [rad/s], 'phi_tt' (n,) [rad/s²], 'e_x', 'e_y' (n, 2) global.
    """
    r, lam = R_CRANK, R_CRANK / length
    c, s = np.cos(theta), np.sin(theta)
    d = np.sqrt(1 - lam**2 * s**2)
    x_s = r * c + length * d
    x1 = -r * s - r * lam * s * c / d
    x2 = -r * c - r * lam * ((c**2 - s**2) / d + lam**2 * s**2 * c**2 / d**3)
    e_x = np.column_stack([r * c - x_s, r * s]) / length
    e_y = np.column_stack([-e_x[:, 1], e_x[:, 0]])
    v_rel = np.column_stack([-r * omega * s - omega * x1, r * omega * c])
    a_s = np.column_stack([omega**2 * x2, np.zeros_like(x2)])
    a_rel = np.column_stack([-r * omega**2 * c, -r * omega**2 * s]) - a_s
    return {"x_s": x_s, "e_x": e_x, "e_y": e_y,
            "phi_t": np.einsum("ij,ij->i", v_rel, e_y) / length,
            "phi_tt": np.einsum("ij,ij->i", a_rel, e_y) / length,
            "a_s": np.column_stack([np.einsum("ij,ij->i", a_s, e_x),
                                    np.einsum("ij,ij->i", a_s, e_y)])}


def cut_loads(body, rho: float, theta: np.ndarray, omega: float, length: float,
              cut: float) -> tuple[np.ndarray, np.ndarray]:
    """Axial force N (tension +) and bending moment M (about z, on the small-end part)
    at ξ = ``cut`` of the rod, per crank angle (d'Alembert, rigid kinematics of
    :func:`rigid_kinematics`, rod frame, ξ from the small end):

        a(ξ, η) = a_S + φ̈ (−η, ξ) − φ̇² (ξ, η),
        G_y = Σ_rod m_i [(ξ_i − l) a_y,i − η_i a_x,i] / l     (moments about B),
        G_x from the piston, G · x̂ = m_p ẍ_S (the slider's reaction is along ŷ),
        N = G_x + Σ_seg m_i a_x,i,    M = Σ_seg m_i [(ξ_i − c) a_y,i − η_i a_x,i] − c G_y,

    G the force of the rod on the piston, "seg" the tetrahedra with centroid ξ < c,
    each a point mass ρ V at its centroid (exact for the forces of a linear
    acceleration field; the moments miss each tetrahedron's own rotary inertia);
    volumes from the stored cells' vertices.

    Returns:
        (N (n,) [N], M (n,) [N m]); the beam stress is σ_xx = N / A − M η / I_z.
    """
    p = body.node_coordinates[body.cells[:, :4]]
    vol = np.abs(np.einsum("ij,ij->i", p[:, 1] - p[:, 0],
                           np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 0]))) / 6
    xi, eta = p[:, :, 0].mean(axis=1), p[:, :, 1].mean(axis=1)
    m = rho * vol
    k = rigid_kinematics(theta, omega, length)
    ax = k["a_s"][:, :1] - k["phi_tt"][:, None] * eta - k["phi_t"][:, None] ** 2 * xi
    ay = k["a_s"][:, 1:] + k["phi_tt"][:, None] * xi - k["phi_t"][:, None] ** 2 * eta
    g_y = ((xi - length) * ay - eta * ax) @ m / length
    # G · x̂ = G_x (e_x · x̂) + G_y (e_y · x̂) = m_p a_S · x̂
    a_s_x = k["a_s"][:, 0] * k["e_x"][:, 0] + k["a_s"][:, 1] * k["e_y"][:, 0]
    g_x = (M_PISTON * a_s_x - g_y * k["e_y"][:, 0]) / k["e_x"][:, 0]
    seg = xi < cut
    normal = g_x + ax[:, seg] @ m[seg]
    moment = ((xi[seg] - cut) * ay[:, seg] - eta[seg] * ax[:, seg]) @ m[seg] - cut * g_y
    return normal, moment


def _shank_check(body, res: dict, idx: np.ndarray, mesh_size: float) -> dict:
    """σ_xx at mid-shank from the modal coordinates: the section mean against N / A at
    TDC, each fibre's mean against N / A ∓ M c / I over the last revolution."""
    length, omega = res["length"], res["omega"]
    spec = body.provenance["spec"]
    rho = float(spec["material"]["density"])
    xyz = body.node_coordinates                      # body frame: small end at x = 0
    half = max(1.5e-3, 0.51 * mesh_size / 2)         # at least one column of P2 nodes
    nodes = np.flatnonzero(np.abs(xyz[:, 0] - length / 2) < half)
    cut = float(xyz[nodes, 0].mean())
    sec = mesh_section(xyz, body.cells[:, :4], cut)
    area, inertia = sec["area"], sec["second_moment"]
    n_tdc, m_tdc = cut_loads(body, rho, res["theta"][idx], omega, length, cut)
    sxx_tdc = body.stress(res["q"][idx], nodes=nodes)[:, :, 0].mean(axis=1)
    out = {"area_m2": area, "second_moment_m4": inertia, "cut_x_m": cut,
           "section_centroid_y_m": sec["centroid_y"],
           "section_nodes": int(nodes.size), "segment_mass_kg": _segment_mass(body, rho, cut),
           "tdc_axial_force_n": n_tdc.tolist(), "tdc_moment_nm": m_tdc.tolist(),
           "tdc_sigma_ref_pa": (n_tdc / area).tolist(), "tdc_sigma_xx_pa": sxx_tdc.tolist(),
           "tdc_rel_err": float(np.max(np.abs(sxx_tdc / (n_tdc / area) - 1)))}
    t = res["t"]
    one = t >= t[-1] - 2 * np.pi / omega            # the last revolution
    n_t, m_t = cut_loads(body, rho, res["theta"][one], omega, length, cut)
    fibres = {}
    for name, side, edge in (("top", 1.0, sec["y_max"]), ("bottom", -1.0, sec["y_min"])):
        c = side * (edge - sec["centroid_y"])            # extreme fibre from the centroid
        sel = nodes[side * (xyz[nodes, 1] - sec["centroid_y"]) > 0.99 * c]
        eta = float(xyz[sel, 1].mean()) - sec["centroid_y"]
        fe = body.stress(res["q"][one], nodes=sel)[:, :, 0].mean(axis=1)
        fibres[name] = (sel.size, fe, n_t / area - m_t * eta / inertia)
    scale = max(float(np.abs(ref).max()) for _, _, ref in fibres.values())
    err = max(float(np.abs(fe - ref).max()) for _, fe, ref in fibres.values())
    bend_fe = 0.5 * (fibres["top"][1] - fibres["bottom"][1])
    bend_ref = 0.5 * (fibres["top"][2] - fibres["bottom"][2])
    out |= {"fibre_nodes": [fibres["top"][0], fibres["bottom"][0]],
            "revolution_max_sigma_ref_pa": scale,
            "revolution_rel_err": err / scale,
            "axial_max_ref_pa": float(np.abs(n_t / area).max()),
            "bending_max_ref_pa": float(np.abs(bend_ref).max()),
            "bending_max_fe_pa": float(np.abs(bend_fe).max()),
            "history": {"theta_rad": res["theta"][one].tolist(),
                        **{f"{k}_sigma_xx_pa": v[1].tolist() for k, v in fibres.items()},
                        **{f"{k}_ref_pa": v[2].tolist() for k, v in fibres.items()}}}
    return out


def mesh_section(xyz: np.ndarray, tets: np.ndarray, x: float) -> dict:
    """The section of a tetrahedral mesh by the plane ξ = ``x``: area A, centroid ȳ and
    second moment I_z = ∫ (y − ȳ)² dA [m⁴] (bending in the x–y plane), and the y
    extent, integrated exactly over the polygons where the plane cuts each
    tetrahedron (a triangle or a convex quadrangle, fanned into triangles, with
    ∫_T y² dA = A_T (y₁² + y₂² + y₃² + y₁y₂ + y₂y₃ + y₃y₁) / 6).

    Straight-sided cells (``tets`` (m, 4) vertex rows of ``xyz`` (n, 3)) are cut
    exactly; a plane through a vertex layer would leave the faces lying in it to
    neither side, so the plane is moved off the vertices by 1e-9 of the mesh length.
    """
    p = xyz[tets]                                        # (m, 4, 3)
    span = float(np.ptp(xyz[:, 0])) or 1.0
    while np.any(np.abs(p[:, :, 0] - x) < 1e-9 * span):
        x += 3e-9 * span
    d = p[:, :, 0] - x
    cut = p[(d.min(axis=1) < 0) & (d.max(axis=1) > 0)]
    dc = cut[:, :, 0] - x
    area = first = second = 0.0
    y_lo, y_hi = np.inf, -np.inf
    for q, dq in zip(cut, dc, strict=True):
        pts = [q[a] + dq[a] / (dq[a] - dq[b]) * (q[b] - q[a])
               for a, b in ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))
               if dq[a] * dq[b] < 0]
        yz = np.asarray(pts)[:, 1:]
        mid = yz.mean(axis=0)
        yz = yz[np.argsort(np.arctan2(yz[:, 1] - mid[1], yz[:, 0] - mid[0]))]
        y_lo, y_hi = min(y_lo, float(yz[:, 0].min())), max(y_hi, float(yz[:, 0].max()))
        for k in range(1, len(yz) - 1):
            t = yz[[0, k, k + 1]]
            a = 0.5 * abs((t[1, 0] - t[0, 0]) * (t[2, 1] - t[0, 1])
                          - (t[2, 0] - t[0, 0]) * (t[1, 1] - t[0, 1]))
            y = t[:, 0]
            area += a
            first += a * y.sum() / 3
            second += a * (y @ y + y[0] * y[1] + y[1] * y[2] + y[2] * y[0]) / 6
    ybar = first / area
    return {"area": area, "centroid_y": ybar, "second_moment": second - area * ybar**2,
            "y_min": y_lo, "y_max": y_hi, "x": x}


def _segment_mass(body, rho: float, cut: float) -> float:
    """Mass of the rod between its small end and ξ = ``cut`` [kg] (stored tetrahedra)."""
    p = body.node_coordinates[body.cells[:, :4]]
    vol = np.abs(np.einsum("ij,ij->i", p[:, 1] - p[:, 0],
                           np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 0]))) / 6
    return float(rho * vol[p[:, :, 0].mean(axis=1) < cut].sum())


def _plot(res, rig, f_ref, shank, sweep, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 4, figsize=(17, 3.8))
    t = res["t"]
    ax[0].plot(t, res["force"][:, 0], lw=0.8, label="flexible rod (Exudyn)")
    ax[0].axhline(f_ref, color="k", ls="--", lw=0.8, label="m_p r ω² (1 + r/l)")
    ax[0].axhline(-f_ref, color="k", ls="--", lw=0.8)
    ax[0].set_ylim(-3 * f_ref, 3 * f_ref)
    ax[0].set_xlabel("t [s]")
    ax[0].set_ylabel("piston-pin force x [N]")
    ax[0].legend(fontsize=7)
    for run, label in ((rig, "K̄ × 10⁴ (rigid limit)"), (res, "flexible rod")):
        dev = run["x_piston"] - rigid_piston(run["theta"], run["length"])
        ax[1].plot(run["t"], dev * 1e6, lw=0.8, label=label)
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
