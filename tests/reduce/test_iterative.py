"""The iterative path (reduction.solver = "iterative": CG + GAMG with the rigid-body
near-nullspace, inexact shift-invert Krylov–Schur) against the direct path (MUMPS
Cholesky), serial and on 2 MPI ranks; its automatic choice when the factor would not
fit; and its failures (exit 3 for a solve that does not converge, exit 2 for a method
it cannot serve).

Reference values: the direct path on the same K̂, M̂ — an independent solve (a sparse
LDLᵀ factorisation instead of Krylov iterations), computed in the test, never stored
output of the code under test.  Tolerance 1e-6 relative: the issue's target; CG stops
at ‖r‖ ≤ 1e-10 ‖b‖, so the Galerkin products differ from the direct ones by ~1e-10 to
1e-9 (measured 1e-10 on the rod, 3e-11 on the conrod), which leaves room for the
partition-dependent GAMG hierarchy on 2 ranks.
"""
from __future__ import annotations

import functools
import json
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from adversarial.helpers import check_failure, dump_toml, run_fxcb
from paths import EXAMPLES, MPI_SCRIPTS

sys.path.insert(0, str(MPI_SCRIPTS))

import iterative_cases  # noqa: E402

RTOL = 1e-6
DIRECT, ITER = "mumps-cholesky", "iterative"


@functools.cache
def _pencil(case: str, solvers: tuple[str, ...]) -> dict:
    """Serial reductions, shared by the tests (the serial direct one is the reference
    of both the serial and the 2-rank comparison)."""
    return iterative_cases.pencil(case, solvers)


def _assert_same(ref: dict, got: dict, what: str) -> None:
    """Basis-independent equality of two improved-cb-1 reductions (iterative_cases)."""
    a, b = np.array(ref["pencil"]), np.array(got["pencil"])
    assert a.shape == b.shape
    np.testing.assert_allclose(b, a, rtol=RTOL, err_msg=f"{what}: eigenvalues of (K̃, M̃)")
    np.testing.assert_allclose(got["fixed"], ref["fixed"], rtol=RTOL,
                               err_msg=f"{what}: fixed-interface ω²")
    for key in ("k_bb", "m_bb"):
        x, y = np.array(ref[key]), np.array(got[key])
        err = np.abs(y - x).max() / np.abs(x).max()
        assert err < RTOL, f"{what}: {key} differs by {err:.2e} of its largest entry"


@pytest.mark.slow
@pytest.mark.parametrize("case", ["rod", "conrod"])
def test_iterative_equals_direct_serial(case):
    ref, res = _pencil(case, (DIRECT,)), _pencil(case, (ITER,))
    _assert_same(ref[DIRECT], res[ITER], f"{case}, serial")
    checks = res[ITER]["checks"]
    assert checks[0]["solver"] == ITER and checks[0]["stage"] == "fixed-interface"
    # the factor fits here, so the Sturm count ran on the iterative path too
    assert checks[0]["sturm_count"] == checks[0]["sturm_expected"]
    assert checks[0]["sturm_skipped"] is None


def _on_two_ranks(*args: str) -> dict:
    """``mpi/iterative_cases.py ARGS`` under ``mpirun -n 2``: its JSON line (rank 0)."""
    exe = shutil.which("mpirun")
    if exe is None:
        pytest.skip("mpirun is not installed")
    cmd = [exe, "-n", "2"] + (["--allow-run-as-root"] if os.geteuid() == 0 else [])
    cmd += ["--oversubscribe", sys.executable, str(MPI_SCRIPTS / "iterative_cases.py"), *args]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env)
    assert r.returncode == 0, r.stderr[-2000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


@pytest.mark.slow
@pytest.mark.mpi
def test_iterative_equals_direct_on_two_ranks():
    out = _on_two_ranks("rod,conrod", DIRECT, ITER)
    for case in ("rod", "conrod"):
        assert out[case]["ranks"] == 2
        _assert_same(out[case][DIRECT], out[case][ITER], f"{case}, 2 ranks")
        serial = _pencil(case, (DIRECT,))
        _assert_same(serial[DIRECT], out[case][ITER], f"{case}, 2-rank iterative vs serial direct")


def _conrod_spec(tmp_path: Path, **over: object) -> Path:
    from fxcb import spec as specmod

    data = tomllib.loads((EXAMPLES / "conrod3d.toml").read_text())
    data = specmod.with_overrides(data, {"mesh.size": 0.01, "reduction.fixed_interface_modes": 6,
                                         "reduction.modes": 6, "output.xdmf": False,
                                         "output.file": str(tmp_path / "out" / "c.h5"),
                                         **over})
    path = tmp_path / "c.toml"
    path.write_text(dump_toml(data))
    return path


@pytest.mark.slow
def test_iterative_path_is_chosen_when_the_factor_does_not_fit(tmp_path):
    """FXCB_MEMORY_GB = 0.1: the process alone holds more than that (about 0.19 GB with
    DOLFINx and PETSc loaded; gmsh meshes in a child process), so the estimated K_ii
    factor cannot fit; the reduction takes the iterative path, says so in one
    line, skips the Sturm count (recorded with its reason) and still verifies; its
    frequencies equal a direct run's (the reference, run without the limit)."""
    spec = _conrod_spec(tmp_path)
    r = run_fxcb(["reduce", spec, "--json"], tmp_path, extra_env={"FXCB_MEMORY_GB": "0.1"})
    assert r.returncode == 0, r.stderr[-2000:]
    notes = [ln for ln in r.stderr.splitlines() if "iterative path" in ln]
    assert len(notes) == 1 and notes[0].startswith("fxcb: note: reduction.solver:")
    assert "FXCB_MEMORY_GB=0.1" in notes[0]
    res = json.loads(r.stdout)
    fixed = res["verification"][0]
    assert fixed["solver"] == ITER
    assert fixed["sturm_count"] is None
    assert "factor of K_ii" in fixed["sturm_skipped"]
    assert not fixed["failures"]
    from fxcb.modelio import load

    body = load(tmp_path / "out" / "c.h5")
    assert body.provenance["solver"]["factorisation"] == ITER
    assert body.provenance["solver"]["requested"] == DIRECT
    assert body.verification[0]["sturm_skipped"] == fixed["sturm_skipped"]
    ref = run_fxcb(["reduce", spec, "--json"], tmp_path)
    assert ref.returncode == 0, ref.stderr[-2000:]
    direct = json.loads(ref.stdout)
    assert direct["verification"][0]["solver"] == DIRECT
    np.testing.assert_allclose(res["frequencies_hz"], direct["frequencies_hz"], rtol=RTOL)


@pytest.mark.slow
def test_unconverged_iterative_solve_is_exit_3_and_writes_nothing(tmp_path):
    """Three CG iterations (PETSc's -fxcb_kii_ksp_max_it, the documented knob) cannot
    reach rtol 1e-10: a failed numerical stage, not a model."""
    spec = _conrod_spec(tmp_path, **{"reduction.solver": ITER})
    r = run_fxcb(["reduce", spec], tmp_path,
                 extra_env={"PETSC_OPTIONS": "-fxcb_kii_ksp_max_it 3"})
    line = check_failure(r, ("did not converge",), code=3)
    assert "3 of 3 iterations" in line
    assert not (tmp_path / "out" / "c.h5").exists()


@pytest.mark.slow   # > 1.3 s: keeps the fast tier under 90 s
def test_normal_modes_refuse_the_iterative_solver(tmp_path):
    """normal-modes shift-inverts the constrained K by a factorisation; the iterative
    path serves the K_ii solves of the CB methods only: exit 2, one line naming the key."""
    spec = _conrod_spec(tmp_path, **{"reduction.solver": ITER,
                                     "reduction.method": "normal-modes"})
    line = check_failure(run_fxcb(["reduce", spec], tmp_path), ("reduction.solver",), code=2)
    assert "normal-modes" in line


def test_factor_estimate_against_measured_mumps_factors():
    """budget.factor_bytes against MUMPS's own counts that were not used in the fit:
    INFOG(29) = 110 933 346 entries and INFOG(22) = 1041 MB for the P2 conrod K_ii at
    204 168 DOFs (results/benchmarks/levers.json, run 'baseline'); nnz(K_ii) there is
    taken as 74.6 per row, the measured density of the same mesh family."""
    from fxcb import budget

    n = 204168.0
    est = budget.factor_bytes(n, 74.6 * n)
    assert 0.9 < est / (1041 * 2**20) < 1.3


@pytest.mark.slow
def test_stages_after_an_automatic_iterative_reduction_factorise_nothing(tmp_path,
                                                                         monkeypatch):
    """A model the factor did not fit for (FXCB_MEMORY_GB = 0.2) must not be factorised
    by the stages after the reduction either: the prestress (K_G) solves, the
    completeness solves and the interface compliance use the path the reduction took
    (they used the spec's MUMPS solver).  Reference: the same stages on the direct path
    of the same spec, to 1e-6 (an independent solve)."""
    from fxcb import spec as specmod
    from fxcb.la_petsc import FACTORISATIONS
    from fxcb.pipeline.completeness import interface_compliance
    from fxcb.pipeline.component import build_component

    spec = specmod.load(_conrod_spec(tmp_path))
    direct = build_component(spec, prestress=True)
    c_direct = interface_compliance(direct)
    monkeypatch.setenv("FXCB_MEMORY_GB", "0.2")
    before = dict(FACTORISATIONS)
    cm = build_component(spec, prestress=True)
    c_iter = interface_compliance(cm)
    assert cm.reduced.solver_used(spec.reduction.solver) == ITER
    assert dict(FACTORISATIONS) == before, "a stage factorised after the iterative path"
    np.testing.assert_allclose(cm.reduced.frequencies_hz, direct.reduced.frequencies_hz,
                               rtol=RTOL)
    assert c_direct is not None and c_iter is not None
    np.testing.assert_allclose(c_iter, c_direct, rtol=RTOL)
    # K_G is in modal coordinates, each mode known up to its sign: align the signs by
    # the modes' overlap (no two of these modes are degenerate), K_G → S K_G S.
    sign = np.sign(np.einsum("ij,ij->j", cm.full_modes, direct.full_modes))
    assert np.all(sign != 0)
    for key, kg in direct.prestress.items():
        scale = np.abs(kg).max()
        np.testing.assert_allclose(sign[:, None] * cm.prestress[key] * sign[None, :], kg,
                                   rtol=0, atol=RTOL * scale)


def _assert_same_completeness(ref: dict, got: dict, what: str) -> None:
    """Full and reduced compliances at every load, to RTOL (the reference: the direct
    path's MUMPS solves of the same K̂, an independent solve)."""
    assert got["labels"] == ref["labels"] and len(ref["labels"]) > 6, what
    for key in ("full", "reduced"):
        np.testing.assert_allclose(got[key], ref[key], rtol=RTOL, err_msg=f"{what}: {key}")
    np.testing.assert_allclose(got["frequencies_hz"], ref["frequencies_hz"], rtol=RTOL,
                               err_msg=f"{what}: frequencies")


def _assert_condensed_on_the_reduction_solver(krylov: dict, what: str) -> None:
    """The completeness stage of an iterative improved-cb-2 build solves on the
    reduction's CG + GAMG of K_ii (static condensation), not on a hierarchy of its
    own on K_ff (prefix fxcb_static_): the one whose set-up failed on 2 ranks at 1M
    DOFs.  The static modes take one CG solve per boundary DOF (6 here), the
    completeness stage at least one more per load."""
    assert krylov.get("fxcb_static_solves", 0) == 0, f"{what}: a second CG + GAMG on K_ff"
    assert krylov.get("fxcb_kii_solves", 0) > 6, f"{what}: completeness solved elsewhere"


@pytest.mark.slow
def test_iterative_completeness_condenses_on_the_reduction_solver_serial():
    ref = iterative_cases.completeness((DIRECT,))[DIRECT]
    got = iterative_cases.completeness((ITER,))[ITER]
    _assert_same_completeness(ref, got, "serial")
    _assert_condensed_on_the_reduction_solver(got["krylov"], "serial")


@pytest.mark.slow
@pytest.mark.mpi
def test_iterative_completeness_condenses_on_the_reduction_solver_on_two_ranks():
    out = _on_two_ranks("completeness", DIRECT, ITER)
    assert out["ranks"] == 2
    _assert_same_completeness(out[DIRECT], out[ITER], "2 ranks")
    _assert_condensed_on_the_reduction_solver(out[ITER]["krylov"], "2 ranks")
    serial = iterative_cases.completeness((DIRECT,))[DIRECT]
    _assert_same_completeness(serial, out[ITER], "2-rank iterative vs serial direct")
