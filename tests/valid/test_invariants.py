"""Invariants as the oracle of the generated suite: relations any correct reduction
keeps, whatever the numbers are.  Each states its tolerance and why.

* Rayleigh–Ritz: a reduced model is a Galerkin projection, so its ω²_j bound the full
  model's (same mesh, same supports) from above, and a nested, larger basis comes
  closer.
* improved-cb-1 and improved-cb-2 span the same space when nothing is truncated (the
  paper's claim that their statics agree): equal static compliance at every load.
* cb-orthogonal free-free against the mean-axis normal modes: the same bound, and its
  elastic modes satisfy the mean-axis conditions.
* SI = mm-t-s; E × c scales ω² by c; a rigid motion of the part has zero strain energy
  and zero stress; rotating or mirroring the part leaves its frequencies unchanged.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from adversarial.helpers import dump_toml
from paths import ROOT

from fxcb.cli import main
from valid.cases import PARTS, Case, spec_of

# Two eigen solves, each verified to a backward residual ≤ 1e-10 of ‖K‖ (fxcb's check):
# the computed ω² carry relative errors far below 1e-8, so a bound or an identity that
# holds exactly in exact arithmetic holds to 1e-8.
EIGEN_RTOL = 1e-8


@pytest.fixture(scope="module", autouse=True)
def _files(tmp_path_factory):
    from valid.cases import write_p2_msh

    write_p2_msh(tmp_path_factory.mktemp("files"))


def _reduce(tmp_path: Path, spec: dict, tag: str, capsys) -> dict:
    spec = json.loads(json.dumps(spec))
    spec["output"]["file"] = str(tmp_path / f"{tag}.h5")
    spec["output"]["xdmf"] = False
    path = tmp_path / f"{tag}.toml"
    path.write_text(dump_toml(spec))
    code = main(["reduce", str(path), "--json"])
    out = capsys.readouterr()
    assert code == 0, out.err[-2000:]
    return json.loads(out.out)


def _base(geometry: str = "rod3d", reference: str = "paper", method: str = "improved-cb-2",
          order: int = 1, units: str = "SI", interfaces: int = 2, tmp: Path = Path(".")) -> dict:
    return spec_of(Case(geometry, interfaces, "rigid", reference, method, order,
                        "mumps-cholesky", "none", units), tmp)


def _omega2(summary: dict) -> np.ndarray:
    return (2 * np.pi * np.asarray(summary["frequencies_hz"])) ** 2


@pytest.mark.parametrize("geometry,reference", [("rod3d", "paper"), ("conrod2d", "clamped"),
                                                ("msh-p1", "pinned-pinned")])
def test_rayleigh_ritz_bounds_and_convergence(tmp_path, capsys, geometry, reference):
    """ω²_j(improved-cb-2, k) ≥ ω²_j(full normal modes) for the lowest six, and the error
    falls from k = 4 to k = 16 (nested spans: the first 4 fixed-interface modes are
    among the first 16)."""
    spec = _base(geometry, reference, tmp=tmp_path)
    full = dict(spec, reduction={"method": "normal-modes", "modes": 6})
    w_full = _omega2(_reduce(tmp_path, full, "full", capsys))
    errs = []
    for k in (4, 16):
        red = dict(spec, reduction={"method": "improved-cb-2", "fixed_interface_modes": k,
                                    "modes": 6})
        w = _omega2(_reduce(tmp_path, red, f"k{k}", capsys))
        assert np.all(w >= w_full * (1 - EIGEN_RTOL)), (k, w / w_full - 1)
        errs.append(w / w_full - 1)
    assert np.all(errs[1] <= errs[0] + EIGEN_RTOL), errs


def test_improved_cb_1_and_2_statics_agree(tmp_path, capsys):
    """Without truncation (all coordinates kept) improved-cb-1 and -2 span the same
    space: the reduced static compliance at every interface DOF and output point is the
    same, to the round-off of two different factorisations of the same K̂_ff (1e-8)."""
    spec = _base("rod3d", "paper", tmp=tmp_path)
    spec["output"]["points"] = [[0.1524, 0.0, 0.0], [0.4572, 0.0, 0.0]]
    out = {}
    for m in ("improved-cb-1", "improved-cb-2"):
        red = dict(spec, reduction={"method": m, "fixed_interface_modes": 10})
        out[m] = _reduce(tmp_path, red, m, capsys)["static_completeness"]
    a, b = out["improved-cb-1"], out["improved-cb-2"]
    assert a["labels"] == b["labels"] and len(a["labels"]) > 0
    np.testing.assert_allclose(a["reduced"], b["reduced"], rtol=EIGEN_RTOL)


def test_cb_orthogonal_free_free_against_the_mean_axis_normal_modes(tmp_path, capsys):
    """cb-orthogonal on a free-free part (reference "mean-axis": the rigid motions are
    left out of the coordinates, as for the mean-axis normal modes) bounds the mean-axis
    normal modes from above, and its elastic modes are M-orthogonal to the rigid
    motions (the mean-axis conditions), as recorded by the verification (≤ 1e-8: the
    orthonormality tolerance of the checks)."""
    spec = _base("rod3d", "mean-axis", tmp=tmp_path)
    full = _reduce(tmp_path, dict(spec, reduction={"method": "normal-modes", "modes": 6}),
                   "ma", capsys)
    cbo = _reduce(tmp_path, dict(spec, reduction={"method": "cb-orthogonal",
                                                  "fixed_interface_modes": 12, "modes": 6}),
                  "cbo", capsys)
    assert full["rigid_modes"] == cbo["rigid_modes"]
    w_full, w = _omega2(full), _omega2(cbo)
    assert w.size == w_full.size == 6 and w_full[0] > 0
    assert np.all(w >= w_full * (1 - EIGEN_RTOL)), w / w_full - 1
    errors = [c["mean_axis_error"] for c in cbo["verification"] if c["mean_axis_error"] is not None]
    assert errors and max(errors) <= 1e-8


@pytest.mark.slow
@pytest.mark.parametrize("geometry", ["msh-p1", "conrod2d"])
def test_cb_without_reference_conditions_is_plain_craig_bampton(tmp_path, capsys, geometry):
    """reference.conditions = [] with method cb (plain Craig–Bampton: constraint modes
    and fixed-interface modes, interface DOFs physical, paper Eqs. 16–25).  Φ_CB depends
    only on the boundary/interior partition (Eqs. 20, 22, 24), not on any reference
    condition, so cb with none, with the paper's conditions, clamped and mean-axis
    give the same K̂, M̂ and the same free-free spectrum — equal to the round-off of
    the same computation (1e-8, EIGEN_RTOL); the model file records no condition.
    Rayleigh–Ritz against the full free-free problem (mean-axis normal modes on the
    same mesh): the first 3 (2D) or 6 (3D) solutions are the rigid-body modes
    (ω = 0), each elastic ω² lies above the full one, and the error falls from k = 4
    to k = 16 fixed-interface modes (nested spans)."""
    from fxcb import modelio

    n_rigid = 3 if geometry == "conrod2d" else 6
    spec = _base(geometry, "none", method="cb", tmp=tmp_path)
    spec["reduction"] = {"method": "cb", "fixed_interface_modes": 8}
    none = _reduce(tmp_path, spec, "none", capsys)
    assert modelio.load(none["output"]).reference_conditions == ()
    f_none = np.asarray(none["frequencies_hz"])
    for ref in ("paper", "clamped", "mean-axis"):
        other = _base(geometry, ref, method="cb", tmp=tmp_path)
        other["reduction"] = dict(spec["reduction"])
        f = np.asarray(_reduce(tmp_path, other, ref, capsys)["frequencies_hz"])
        assert f.size == f_none.size, ref
        np.testing.assert_allclose(f[n_rigid:], f_none[n_rigid:], rtol=EIGEN_RTOL,
                                   err_msg=ref)
    full = _base(geometry, "mean-axis", tmp=tmp_path)
    full["reduction"] = {"method": "normal-modes", "modes": 6}
    w_full = _omega2(_reduce(tmp_path, full, "full", capsys))      # elastic only
    errs = []
    for k in (4, 16):
        spec["reduction"] = {"method": "cb", "fixed_interface_modes": k}
        w = _omega2(_reduce(tmp_path, spec, f"k{k}", capsys))
        np.testing.assert_array_equal(w[:n_rigid], 0.0)
        w_el = w[n_rigid:n_rigid + w_full.size]
        assert w_el.size == w_full.size
        assert np.all(w_el >= w_full * (1 - EIGEN_RTOL)), (k, w_el / w_full - 1)
        errs.append(w_el / w_full - 1)
    assert np.all(errs[1] <= errs[0] + EIGEN_RTOL), errs


@pytest.mark.parametrize("method,output,key", [
    ("cb", "prestress", "output.prestress"),
    ("cb", "residual-vectors", "reduction.residual_vectors"),
    ("normal-modes", "none", "reference.conditions"),
    ("cb-orthogonal", "none", "reference.conditions"),
    ("improved-cb-2", "none", "reference.conditions"),
])
def test_what_needs_supports_refuses_no_reference_conditions(tmp_path, capsys, method,
                                                             output, key):
    """Without reference conditions there are no supports: the prestress states'
    static problem and residual vectors' static corrections cannot be posed, and every
    method but cb needs conditions (or "mean-axis"): exit 2, one line naming the key,
    nothing written."""
    spec = spec_of(Case("rod3d", 2, "rigid", "none", method, 1, "mumps-cholesky", output,
                        "SI"), tmp_path / "model")
    path = tmp_path / "spec.toml"
    path.write_text(dump_toml(spec))
    code = main(["reduce", str(path), "--json"])
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.startswith("fxcb: error:")]
    assert code == 2 and len(lines) == 1 and key in lines[0], err[-1000:]
    assert not (tmp_path / "model").exists() or not any((tmp_path / "model").iterdir())


def test_static_load_cases_refuse_no_reference_conditions(tmp_path, capsys):
    """fxcb static solves load cases under the supports; cb without reference
    conditions has none: exit 2, one line naming reference.conditions."""
    spec = spec_of(Case("rod3d", 2, "rigid", "none", "cb", 1, "mumps-cholesky", "none",
                        "SI"), tmp_path / "model")
    path = tmp_path / "spec.toml"
    path.write_text(dump_toml(spec))
    code = main(["static", str(path), "--out", str(tmp_path / "static")])
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("fxcb: error:")]
    assert code == 2 and len(lines) == 1 and "reference.conditions" in lines[0], lines


def test_si_and_mm_t_s_on_a_gmsh_built_rod(tmp_path, capsys):
    """The rod built by gmsh in SI and in mm-t-s (lengths × 1e3, E × 1e-6, ρ × 1e-12)
    is the same model: the builders mesh in coordinates divided by the body's size
    (geometry.common.Frame), so both get the same mesh up to the factor 1e3 (same DOF
    count), and the same elements give the same frequencies to the eigen tolerance
    (1e-8, EIGEN_RTOL: two verified solves of matrices that differ by round-off only).
    Before the builders were scale-free the two meshes differed (1380 DOFs in SI, 942
    in mm-t-s at P1, h = 2r) and the first frequencies by 14 % (109.9 against
    125.3 Hz)."""
    a = _reduce(tmp_path, _base(units="SI", tmp=tmp_path), "si", capsys)
    b = _reduce(tmp_path, _base(units="mm-t-s", tmp=tmp_path), "mm", capsys)
    assert a["dofs"]["full"] == b["dofs"]["full"]
    np.testing.assert_allclose(b["frequencies_hz"], a["frequencies_hz"], rtol=EIGEN_RTOL)


def test_si_and_mm_t_s_agree_on_a_msh_part(tmp_path, capsys):
    """bar.msh (metres) in SI against its copy scaled to millimetres in mm-t-s: the same
    elements, so the same frequencies to 1e-8."""
    a = _reduce(tmp_path, _base("msh-p1", "clamped", units="SI", tmp=tmp_path), "si", capsys)
    b = _reduce(tmp_path, _base("msh-p1", "clamped", units="mm-t-s", tmp=tmp_path), "mm", capsys)
    np.testing.assert_allclose(b["frequencies_hz"], a["frequencies_hz"], rtol=EIGEN_RTOL)


def test_a_msh_read_as_mm_scales_as_a_thousand_times_smaller_part(tmp_path, capsys):
    """A .msh has no unit: bar.msh (written in metres) read in mm-t-s is a bar 1000×
    smaller of the same material, so f ∝ 1/L exactly on the same mesh (1e-8).  Its
    free-free second stage mixes interface masses 1e-12 of the modal ones: the dense
    solve must not depend on that scale (it failed before: "a zero-energy motion
    besides the 6 rigid-body motions", then a mode-relative residual of 0.2)."""
    spec = _base("msh-p1", "paper", method="cb", units="SI", tmp=tmp_path)
    a = _reduce(tmp_path, spec, "si", capsys)
    spec["units"] = {"system": "mm-t-s"}
    spec["material"] |= {"youngs_modulus": 2.1e5, "density": 7.85e-9}
    b = _reduce(tmp_path, spec, "mm", capsys)
    np.testing.assert_allclose(b["frequencies_hz"], 1e3 * np.asarray(a["frequencies_hz"]),
                               rtol=EIGEN_RTOL)


@pytest.mark.parametrize("c", [4.0, 0.01])
def test_scaling_e_scales_omega2(tmp_path, capsys, c):
    """K is linear in E, M does not depend on it: ω²(c E) = c ω²(E) exactly (1e-8)."""
    spec = _base("conrod2d", "paper", order=2, tmp=tmp_path)
    a = _reduce(tmp_path, spec, "e1", capsys)
    spec["material"]["youngs_modulus"] *= c
    b = _reduce(tmp_path, spec, "ec", capsys)
    np.testing.assert_allclose(_omega2(b), c * _omega2(a), rtol=EIGEN_RTOL)


@pytest.mark.parametrize("geometry", ["rod3d", "conrod2d"])
def test_a_rigid_motion_has_no_strain_energy_and_no_stress(tmp_path, capsys, geometry):
    """cb keeps the interface DOFs as coordinates: moving every interface node as one
    rigid body (a translation, and a small rotation about the first interface node)
    with the modal coordinates at rest is a rigid motion of the whole part, exact for
    rigid couplings.  Its strain energy qᵀK̄q and its stress Σ q_j σ_j vanish to the
    round-off of K̄ (1e-9 of the energy and stress of a unit elastic coordinate)."""
    from fxcb import modelio

    spec = _base(geometry, "paper", method="cb", order=2, tmp=tmp_path)
    spec["output"]["stress"] = True
    s = _reduce(tmp_path, spec, "cb", capsys)
    body = modelio.load(s["output"])
    labels = list(body.coordinate_labels)
    pos = {n: np.asarray(p, float) for n, p in zip(body.interface_names,
                                                   body.interface_positions, strict=True)}
    x0 = pos[body.interface_names[0]]
    k = body.stiffness
    scale_e = float(np.max(np.abs(np.diag(k))))
    scale_s = float(np.max(np.abs(body.stress_shapes)))  # type: ignore[arg-type]  # set in this case; None fails the test
    d = body.gdim
    motions = []
    for axis in range(d):                                   # translations
        motions.append((np.eye(3)[axis], np.zeros(3)))
    motions.append((np.zeros(3), np.array([0.0, 0.0, 1e-3])))   # rotation about z
    if d == 3:
        motions.append((np.zeros(3), np.array([1e-3, 0.0, 0.0])))
    for u, theta in motions:
        q = np.zeros(len(labels))
        for j, lab in enumerate(labels):
            name, _, dof = lab.partition(".")
            if name not in pos:
                continue                                    # a modal coordinate: at rest
            r = np.zeros(3)
            r[:d] = pos[name][:d] - x0[:d]
            disp = u + np.cross(theta, r)
            value = {"ux": disp[0], "uy": disp[1], "uz": disp[2],
                     "rx": theta[0], "ry": theta[1], "rz": theta[2]}[dof]
            q[j] = value
        amp = float(np.max(np.abs(q)))
        assert amp > 0
        energy = q @ k @ q
        assert abs(energy) <= 1e-9 * scale_e * amp**2, (u, theta, energy)
        sigma = body.stress(q)
        assert np.max(np.abs(sigma)) <= 1e-9 * scale_s * amp, (u, theta)


def _transformed_msh(path: Path, a: np.ndarray) -> Path:
    """examples/parts/bar.msh with every node moved to A x (A orthogonal: a rotation,
    or a mirror with det A = −1); same elements, same groups."""
    import gmsh

    from geometry.common import ensure_session

    ensure_session()
    gmsh.clear()
    gmsh.merge(str(PARTS / "bar.msh"))
    try:
        tags, xyz, _ = gmsh.model.mesh.getNodes()
        moved = np.asarray(xyz).reshape(-1, 3) @ a.T
        for t, x in zip(tags, moved, strict=True):
            gmsh.model.mesh.setNode(int(t), x.tolist(), [])
        gmsh.write(str(path))
    finally:
        gmsh.clear()
    return path


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    k = axis / np.linalg.norm(axis)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * kx @ kx


@pytest.mark.parametrize("kind", ["rotation", "mirror"])
def test_rotating_or_mirroring_the_part_leaves_its_frequencies(tmp_path, capsys, kind):
    """The bar's mesh moved by an orthogonal map (a rotation by 0.7 rad about (1, 2, 3),
    or the mirror x → −x): an isotropic material gives the same K and M up to the
    orthogonal change of basis, so the same frequencies to round-off (1e-8).  The
    interfaces follow their groups; the clamped root needs no axis."""
    a = _rotation(np.array([1.0, 2.0, 3.0]), 0.7) if kind == "rotation" else np.diag([-1.0, 1, 1])
    spec = _base("msh-p1", "clamped", method="improved-cb-2", tmp=tmp_path)
    ref = _reduce(tmp_path, spec, "ref", capsys)
    spec["geometry"]["path"] = str(_transformed_msh(tmp_path / "moved.msh", a))
    moved = _reduce(tmp_path, spec, "moved", capsys)
    np.testing.assert_allclose(moved["frequencies_hz"], ref["frequencies_hz"], rtol=EIGEN_RTOL)


def test_direct_and_iterative_solvers_agree(tmp_path, capsys):
    """reduction.solver = "iterative" (CG + GAMG) against MUMPS on the same spec: the
    same frequencies to 1e-6 — the eigen checks hold both to a residual of 1e-10 of
    ‖K‖, but the iterative K_ii solves converge to a relative residual of ~1e-10 only,
    and the fixed-interface modes inherit it (measured agreement ~1e-9)."""
    spec = _base("conrod2d", "paper", order=2, tmp=tmp_path)
    a = _reduce(tmp_path, spec, "direct", capsys)
    spec["reduction"]["solver"] = "iterative"
    b = _reduce(tmp_path, spec, "iterative", capsys)
    np.testing.assert_allclose(b["frequencies_hz"], a["frequencies_hz"], rtol=1e-6)


@pytest.mark.slow
def test_direct_and_iterative_prestress_states_agree(tmp_path, capsys):
    """The prestress stage's static solves of the unit body-force states with
    reduction.solver = "iterative" (CG + GAMG, given the body's rigid motions as the
    near-nullspace) against MUMPS on the same clamped rod3d, cb-orthogonal, P1: the
    same K̄_G of every state.  The modes themselves agree to ~1e-9 (test above); K̄_G
    is linear in the static solution, which CG leaves with a relative residual of
    1e-10, so 1e-6 of the largest entry of each K̄_G.  Before the near-nullspace was
    given, CG stalled (2000 iterations, issue 19)."""
    from fxcb import modelio

    spec = spec_of(Case("rod3d", 2, "rigid", "clamped", "cb-orthogonal", 1, "mumps-cholesky",
                        "prestress", "SI"), tmp_path)
    spec["reduction"]["modes"] = 12         # the 6 rigid-body modes and 6 elastic ones
    a = modelio.load(_reduce(tmp_path, spec, "direct", capsys)["output"])
    spec["reduction"]["solver"] = "iterative"
    b = modelio.load(_reduce(tmp_path, spec, "iterative", capsys)["output"])
    assert np.count_nonzero(np.asarray(a.frequencies_hz) > 0) == 6
    np.testing.assert_allclose(b.frequencies_hz, a.frequencies_hz, rtol=1e-6)
    assert a.geometric_stiffness and set(a.geometric_stiffness) == set(b.geometric_stiffness)
    for key, kg in a.geometric_stiffness.items():
        # the two solvers' modes may differ by signs and, in the round rod's repeated
        # bending pairs, by a rotation: Φ_b = Φ_a Q, Q orthogonal, so K̄_G,b = Qᵀ K̄_G,a Q
        # and the eigenvalues of K̄_G are what both must share
        scale = float(np.max(np.abs(kg)))
        assert scale > 0, key
        np.testing.assert_allclose(np.linalg.eigvalsh(b.geometric_stiffness[key]),
                                   np.linalg.eigvalsh(kg), atol=1e-6 * scale, err_msg=key)


@pytest.mark.mpi
@pytest.mark.slow
@pytest.mark.parametrize("geometry,method", [("rod3d", "improved-cb-2"), ("msh-p2", "cb"),
                                             ("conrod2d", "normal-modes")])
def test_serial_and_two_ranks_agree(tmp_path, geometry, method):
    """``mpirun -n 2 fxcb reduce`` against the serial run on generated cases: the same
    frequencies to 1e-6 (the distributed eigen solves converge to the same checked
    residual from different start vectors; tests/reduce/test_mpi.py measures ~1e-9)."""
    import subprocess
    import sys

    from mpirun import mpirun

    from valid.cases import write_p2_msh

    if geometry == "msh-p2":
        write_p2_msh(tmp_path)
    spec = _base(geometry, "paper", method=method, tmp=tmp_path)
    spec["output"]["xdmf"] = False
    path = tmp_path / "spec.toml"
    path.write_text(dump_toml(spec))
    root = ROOT
    r = subprocess.run([sys.executable, "-m", "fxcb", "reduce", str(path), "--json",
                        "--out", str(tmp_path / "serial.h5")], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    par = json.loads(mpirun(2, root / "fxcb" / "__main__.py", "reduce", str(path), "--json",
                            "--out", str(tmp_path / "mpi.h5")))
    np.testing.assert_allclose(par["frequencies_hz"], json.loads(r.stdout)["frequencies_hz"],
                               rtol=1e-6)
