"""Zero-size cases are ordinary cases: one interface fully clamped (no free interface
DOF, no output point: an empty completeness load set), a Guyan reduction
(``fixed_interface_modes = 0``: an eigen solve of no pairs), and the blocked solve of
no right-hand side.

Reference values: Euler–Bernoulli cantilever, β₁L = 1.8751,
f₁ = β₁² / (2π L²) · √(E I / (ρ A)) with I / A = h² / 12, for the bar of
examples/parts/bar.geo (L = 0.2 m, section 0.02 × 0.012 m, steel): 250.7 Hz in the
thin direction, 417.9 Hz in the wide one.  At L/h = 17 shear and rotary inertia lower
them by ~0.3 % (Timoshenko), the P2 mesh of 8 mm raises them by less: 1 % covers both.
"""
from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from paths import ROOT

from fxcb.cli import main

BAR = ROOT / "examples" / "bar_msh.toml"
METHODS = ("normal-modes", "cb", "cb-orthogonal", "improved-cb-1", "improved-cb-2")
INERTIA = ("ux", "uy", "uz", "rx", "ry", "rz")   # the inertia loads of the completeness check


def _toml(d: dict) -> str:
    from adversarial.helpers import dump_toml

    return dump_toml(d)


def _cantilever(tmp_path: Path, method: str, **reduction) -> Path:
    """examples/bar_msh.toml without its tip interface: a bar clamped at its root."""
    d = tomllib.loads(BAR.read_text())
    del d["interfaces"]["tip"]
    d["geometry"]["path"] = str(ROOT / "examples" / "parts" / "bar.msh")
    d["reduction"]["method"] = method
    d["reduction"].update(reduction)
    d["output"]["file"] = str(tmp_path / f"{method}.h5")
    spec = tmp_path / f"{method}.toml"
    spec.write_text(_toml(d))
    return spec


def _euler_bernoulli_hz(width: float) -> float:
    e, rho, length, beta = 2.1e11, 7850.0, 0.2, 1.8751
    return beta**2 / (2 * math.pi * length**2) * math.sqrt(e / rho) * width / math.sqrt(12)


def _reduce(spec: Path, capsys) -> dict:
    code = main(["reduce", str(spec), "--json", "--no-xdmf"])
    out = capsys.readouterr()
    assert code == 0, out.err
    return json.loads(out.out)


@pytest.mark.slow
@pytest.mark.parametrize("method", METHODS)
def test_a_cantilever_with_one_interface_reduces_with_every_method(tmp_path, capsys, method):
    """One interface, all six of its DOFs held: improved-cb-1/-2 and normal-modes have no
    free interface DOF and no output point (zero completeness loads: MUMPS refuses zero
    right-hand sides, INFOG(1) = -45, which used to stop them with exit 3)."""
    s = _reduce(_cantilever(tmp_path, method), capsys)
    assert s["verified"] and Path(s["output"]).is_file()
    f = np.asarray(s["frequencies_hz"])
    elastic = f[f > 1.0]
    # cb and cb-orthogonal do not impose the reference conditions: a free-free model
    # with the root's 6 DOFs as coordinates; the others are clamped cantilevers
    if method in ("cb", "cb-orthogonal"):
        assert s["rigid_modes"] == 6
        return
    for j, width in enumerate((0.012, 0.02)):
        ref = _euler_bernoulli_hz(width)
        assert abs(elastic[j] / ref - 1) < 0.01, (elastic[:2], ref)
    c = s["static_completeness"]
    # no interface or point load (the empty set of those); the six rigid-body
    # acceleration loads remain (fxcb.pipeline.completeness.inertia_loads)
    assert c is not None and c["labels"] == [f"inertia.{d}" for d in INERTIA]
    assert len(c["full"]) == 6


@pytest.mark.slow
def test_the_clamped_methods_agree_on_a_cantilever(tmp_path, capsys):
    """With every interface DOF held, improved-cb-1/-2's basis is the fixed-interface
    modes of the clamped part, i.e. its normal modes: the same ω² to solver precision
    (1e-8 relative: two eigen solves, each checked to a residual of 1e-10)."""
    f = {m: np.asarray(_reduce(_cantilever(tmp_path, m), capsys)["frequencies_hz"])
         for m in ("normal-modes", "improved-cb-1", "improved-cb-2")}
    n = min(len(v) for v in f.values())
    for m in ("improved-cb-1", "improved-cb-2"):
        np.testing.assert_allclose(f[m][:n], f["normal-modes"][:n], rtol=1e-8)


@pytest.mark.parametrize("method", ("cb", "cb-orthogonal", "improved-cb-1", "improved-cb-2"))
def test_guyan_reduction_writes_its_model(tmp_path, capsys, method):
    """``fixed_interface_modes = 0`` is the Guyan reduction: the fixed-interface eigen
    solve has no pair, its check has no minimum ω² (it used to record ∞, which the
    writer's finiteness guard refused: exit 3 in the write stage)."""
    d = tomllib.loads(BAR.read_text())
    d["geometry"]["path"] = str(ROOT / "examples" / "parts" / "bar.msh")
    d["reduction"].update(method=method, fixed_interface_modes=0)
    d["output"]["file"] = str(tmp_path / "guyan.h5")
    spec = tmp_path / "guyan.toml"
    spec.write_text(_toml(d))
    s = _reduce(spec, capsys)
    assert s["verified"] and Path(s["output"]).is_file()
    fixed = [c for c in s["verification"] if c["stage"] == "fixed-interface"]
    assert fixed and fixed[0]["count"] == 0 and fixed[0]["min_omega2_relative"] is None


def test_a_blocked_solve_of_no_right_hand_side_is_empty():
    from petsc4py import PETSc

    from fxcb.la_petsc import factor_solve, factorize

    a = PETSc.Mat().createAIJ((3, 3), nnz=1, comm=PETSc.COMM_SELF)
    for i in range(3):
        a.setValue(i, i, 2.0)
    a.assemble()
    ksp = factorize(a)
    out = factor_solve(ksp, np.zeros((3, 0)))
    assert out.shape == (3, 0)
    np.testing.assert_allclose(factor_solve(ksp, np.ones((3, 1))), 0.5 * np.ones((3, 1)))
    ksp.destroy()
    a.destroy()


@pytest.mark.slow
def test_an_output_point_has_one_name_in_labels_warnings_and_exports(tmp_path, capsys):
    """Output point j is ``point<j>`` (0-based, its row of ``output.points``) in the
    completeness labels (and so in the completeness warning), in the Exudyn manifest
    and as a scene location; it used to be ``point <j+1>`` in the labels."""
    from fxcb.vocabulary import point_index, point_name

    spec = _cantilever(tmp_path, "improved-cb-2")
    d = tomllib.loads(spec.read_text())
    d["output"]["points"] = [[0.2, 0.0, 0.0], [0.1, 0.0, 0.0]]
    spec.write_text(_toml(d))
    s = _reduce(spec, capsys)
    labels = s["static_completeness"]["labels"]
    assert labels == [f"{point_name(j)}.{c}" for j in (0, 1) for c in ("ux", "uy", "uz")] \
        + [f"inertia.{d}" for d in INERTIA]
    assert main(["export", s["output"], "--to", "exudyn", "--out", str(tmp_path / "x"),
                 "--json"]) == 0
    manifest = json.loads(capsys.readouterr().out)
    assert [p["name"] for p in manifest["points"]] == ["point0", "point1"]
    assert [point_index(point_name(j)) for j in (0, 7, 12)] == [0, 7, 12]
    assert point_index("points") is None and point_index("tip") is None


@pytest.mark.parametrize("method,extra", [("improved-cb-2", {"output": {"stress": True}}),
                                          ("normal-modes", {"reduction": {"residual_vectors": True}})])
def test_residual_vectors_of_an_empty_load_set_are_none(tmp_path, capsys, method, extra):
    """Residual vectors (explicit, or the default with output.stress) on the clamped
    cantilever without output points: no interface or point load (the Rayleigh–Ritz
    step used to fail on the 0 × 0 pencil of an empty load set); only the body-force
    (inertia) loads, if the load set has them, add residual vectors."""
    spec = _cantilever(tmp_path, method)
    d = tomllib.loads(spec.read_text())
    for table, values in extra.items():
        d[table].update(values)
    spec.write_text(_toml(d))
    s = _reduce(spec, capsys)
    c = s["static_completeness"]
    assert s["verified"] and all(lab.startswith("inertia.") for lab in c["labels"])
    assert c["residual_vectors"] <= len(c["labels"])
    assert len(s["frequencies_hz"]) == 6 + c["residual_vectors"]
