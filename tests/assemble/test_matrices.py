"""Bring your own matrices: Matrix Market, OP4 and DMIG round trips of fxcb's own
assembled K and M, and the reduction of the read matrices against the meshed path.

References: the written matrices themselves (a round trip must give them back), and
the meshed pipeline's frequencies (`fxcb.pipeline.component.build_component` with the PETSc
backend) for the same mesh, interfaces and reference conditions.  With the PETSc
backend the matrix path repeats the pipeline's operations on the same bits (T as a
Coupling, Tᵀ (K T), MUMPS, SLEPc), so the frequencies agree to round-off (1e-10 asked).
With the scipy backend (SuperLU, ARPACK) the same problem is solved independently; the
lowest pair of the slender P2 rod is then limited by its conditioning: a backward-stable
solve perturbs λ by ~ε λ_max / λ_1 relative (ε = 2.2e-16, λ_max / λ_1 ~ 1e7 here),
measured up to 6e-10, so that comparison uses 2e-9.
"""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from fxcb.assemble.matrices import (
    SYMMETRY_RTOL,
    load_matrices,
    make_model,
    petsc_to_scipy,
    read_dmig,
    read_matrix_market,
    read_op4,
    relative_difference,
    write_dmig,
    write_matrix_market,
    write_nodes,
    write_op4,
)
from fxcb.reduce.matrices import GridInterface, couple_matrices, reduce_matrices

FREQ_RTOL = 1e-10       # PETSc backend: same operations as the meshed path
SCIPY_RTOL = 2e-9       # scipy backend: independent solvers, conditioning floor above


def _meshed(short: bool):
    """The default spec (extended rod, improved CB 2, 19 341 DOFs) or, ``short``, the
    same rod a third as long (joint A at 2/3 of it) on a mesh of size 2 r."""
    import tomllib

    from fxcb import spec as specmod
    from fxcb.pipeline.component import build_component

    data = tomllib.loads(specmod.default_spec_path().read_text())
    data["output"].pop("points", None)
    data["output"].pop("loads", None)         # they name the points dropped here
    if short:
        length = data["geometry"]["length"] / 3
        data["geometry"]["length"] = length
        data["interfaces"]["A"]["at"] = [2 * length / 3, 0.0, 0.0]
        data["mesh"]["size"] = 2 * data["geometry"]["radius"]
    s = specmod.parse(data)
    # the full K is exported below: a one-shot build would release it after coupling
    return s, build_component(s, keep_stiffness=True)


def _export(cm, tmp_path):
    """K, M, nodes and interface grid sets of a component model, written in all three
    formats (grid id = mesh node index + 1)."""
    ops = cm.coupled.assembled.operators
    space = ops.space
    k = petsc_to_scipy(ops.stiffness)
    m = petsc_to_scipy(ops.mass)
    xyz = space.tabulate_dof_coordinates()[:, :3]
    ids = np.arange(1, xyz.shape[0] + 1)
    files = {
        "k_mtx": write_matrix_market(tmp_path / "k.mtx", k, "fxcb rod K [N/m]"),
        "m_mtx": write_matrix_market(tmp_path / "m.mtx", m, "fxcb rod M [kg]"),
        "nodes": write_nodes(tmp_path / "rod.nodes", ids, xyz),
        "op4": write_op4(tmp_path / "rod.op4", {"KAA": k, "MAA": m}),
    }
    interfaces = [GridInterface(s.name, tuple(int(i) + 1 for i in s.nodes), s.coupling,
                                tuple(float(v) for v in s.position))  # type: ignore[arg-type]  # three coordinates
                  for s in cm.coupling.interfaces]
    return k, m, ids, xyz, files, interfaces


@pytest.fixture(scope="module")
def coarse(tmp_path_factory):
    """The short rod (a few thousand DOFs)."""
    s, cm = _meshed(True)
    tmp = tmp_path_factory.mktemp("mat")
    return (s, cm, *_export(cm, tmp))


@pytest.mark.slow   # > 1.3 s: keeps the fast tier under 90 s
def test_round_trips_bit_for_bit(coarse):
    """The files, and the models read from them, give back exactly what was written."""
    from scipy.io import mmread

    from fxcb.assemble.matrices import read_op4_matrices

    _, _, k, m, ids, xyz, files, _ = coarse
    assert relative_difference(mmread(str(files["k_mtx"])), k) == 0.0
    assert relative_difference(mmread(str(files["m_mtx"])), m) == 0.0
    raw = read_op4_matrices(files["op4"])
    assert relative_difference(raw["KAA"], k) == 0.0 and relative_difference(raw["MAA"], m) == 0.0
    mm = read_matrix_market(files["k_mtx"], files["m_mtx"], files["nodes"])
    op4 = read_op4(files["op4"], files["nodes"])
    for model in (mm, op4):
        assert relative_difference(model.stiffness, k) == 0.0
        assert relative_difference(model.mass, m) == 0.0
        assert np.array_equal(model.coordinates, xyz) and np.array_equal(model.grid_ids, ids)
        assert model.dof_component[:6].tolist() == [1, 2, 3, 1, 2, 3]
    same = load_matrices(files["op4"], nodes=files["nodes"])
    assert relative_difference(same.stiffness, op4.stiffness) == 0.0


@pytest.mark.slow
def test_dmig_round_trip(coarse, tmp_path):
    """DMIG's large-field double precision (16 characters, "-1.234567890D+10") keeps
    10–11 significant digits: each entry agrees to 5e-10 of itself (measured 1e-10 of
    the largest entry); GRID coordinates likewise."""
    _, _, k, m, ids, xyz, files, _ = coarse
    small = sp.csr_matrix(k[:300, :300]), sp.csr_matrix(m[:300, :300])
    model = make_model(*small, ids[:100], xyz[:100])
    path = write_dmig(tmp_path / "rod.bdf", model)
    back = read_dmig(path)
    for got, a in ((back.stiffness, model.stiffness), (back.mass, model.mass)):
        want = np.triu(a.toarray())             # what was written: the upper triangle
        assert np.array_equal(got.toarray(), got.toarray().T)
        diff = np.abs(np.triu(got.toarray()) - want)
        assert np.all(diff <= 5e-10 * np.abs(want))
    assert np.allclose(back.coordinates, xyz[:100], rtol=5e-10, atol=1e-10 * np.abs(xyz).max())
    assert back.dof_grid[:4].tolist() == [1, 1, 1, 2]


def _check_frequencies(s, cm, files, interfaces):
    from fxcb.reduce.petsc import PetscBackend

    args = (s.reference.conditions, s.reduction.method, s.reduction.fixed_interface_modes,
            s.reduction.retained_modes)
    op4 = read_op4(files["op4"], files["nodes"])
    mm = read_matrix_market(files["k_mtx"], files["m_mtx"], files["nodes"])
    for model in (op4, mm):
        red = reduce_matrices(model, interfaces, *args, backend=PetscBackend(s.reduction.solver))
        np.testing.assert_allclose(red.frequencies_hz, cm.frequencies_hz, rtol=FREQ_RTOL)
        assert all(not c.failures for c in red.reduced.checks)
    red = reduce_matrices(op4, interfaces, *args)
    np.testing.assert_allclose(red.frequencies_hz, cm.frequencies_hz, rtol=SCIPY_RTOL)


@pytest.mark.slow
def test_coarse_frequencies_match_meshed_path(coarse):
    s, cm, _, _, _, _, files, interfaces = coarse
    _check_frequencies(s, cm, files, interfaces)


@pytest.mark.slow
def test_default_position_is_grid_mean(coarse):
    """Without positions the interface node sits at the mean of its grids; for the
    rod's circular sections that is on the axis, and the frequencies follow within the
    offset's effect (the section's node mean lies within 1e-9 r of the axis)."""
    s, cm, _, _, _, _, files, interfaces = coarse
    model = read_op4(files["op4"], files["nodes"])
    plain = [GridInterface(i.name, i.grids, i.coupling) for i in interfaces]
    coupled = couple_matrices(model, plain)
    for i in interfaces:
        np.testing.assert_allclose(coupled.positions[i.name], i.position, atol=1e-12)


@pytest.mark.slow
def test_default_rod_frequencies_match_meshed_path(tmp_path):
    """The default rod (19 341 DOFs): OP4 and Matrix Market paths agree to 1e-10."""
    s, cm = _meshed(False)
    _, _, _, _, files, interfaces = _export(cm, tmp_path)
    _check_frequencies(s, cm, files, interfaces)


def test_rigid_coupling_on_six_dof_grids():
    """With 6 DOFs per grid, a rigid interface moves its grids rigidly: translations
    u_s = t + θ × (x_s − x_n) and rotations θ_s = θ (columns of T for the node DOFs);
    averaging leaves the grid rotations as coordinates."""
    rng = np.random.default_rng(3)
    xyz = rng.random((8, 3))
    n = 48
    a = sp.random(n, n, density=0.3, random_state=4)
    k = a @ a.T + sp.identity(n)
    model = make_model(k, sp.identity(n), np.arange(11, 19), xyz)
    coupled = couple_matrices(model, [GridInterface("A", (11, 12, 13), "rigid", (0.1, 0.2, 0.3)),
                                      GridInterface("B", (16, 17, 18), "averaging")])
    t = coupled.projection.toarray()
    a_cols = coupled.interface_index[:6]
    x_n = np.array([0.1, 0.2, 0.3])
    for g in range(3):
        d = xyz[g] - x_n
        for comp in range(6):
            q = np.zeros(6)
            q[comp] = 1.0
            u = t[6 * g:6 * g + 6, a_cols] @ q
            expect = np.concatenate([q[:3] + np.cross(q[3:], d), q[3:]])
            np.testing.assert_allclose(u, expect, atol=1e-14)
    # the averaging interface: rotations of grids 16–18 stay identity coordinates
    for g in (5, 6, 7):
        rot_rows = t[6 * g + 3:6 * g + 6]
        assert np.all(np.count_nonzero(rot_rows, axis=1) == 1)
    # 8·6 DOFs − 3 grids·6 (rigid A) + 6 node DOFs − 6 pivots (averaging B) + 6
    assert coupled.stiffness.shape[0] == 48 - 18 + 6 - 6 + 6


@pytest.mark.parametrize("change, match", [
    (lambda k, m, i, x: (k[:, :-1], m, i, x), r"src: K is 9 × 8, not square"),
    (lambda k, m, i, x: (k + sp.csr_matrix(([1.0], ([0], [1])), shape=k.shape), m, i, x),
     r"src: K is not symmetric"),
    (lambda k, m, i, x: (k, m[:6, :6], i, x), r"src: K is 9 × 9 but M is 6 × 6"),
    (lambda k, m, i, x: (k, m, i[:2], x[:2]), r"src: 9 matrix rows for the 2 grids of src"),
    (lambda k, m, i, x: (k, m, np.array([1, 1, 2]), x), r"src: grid id 1 is listed twice"),
])
def test_model_checks(change, match):
    k = sp.csr_matrix(np.diag(np.arange(1.0, 10.0)))
    m = sp.identity(9, format="csr")
    ids, xyz = np.array([1, 2, 3]), np.zeros((3, 3))
    with pytest.raises(ValueError, match=match):
        make_model(*change(k, m, ids, xyz), source="src")  # type: ignore[misc]  # change() returns the four positionals


def test_reader_errors(tmp_path):
    bad = tmp_path / "k.mtx"
    bad.write_text("not a matrix\n")
    nodes = write_nodes(tmp_path / "n.nodes", [1], [[0, 0, 0]])
    with pytest.raises(ValueError, match=r"k\.mtx: not a readable Matrix Market file"):
        read_matrix_market(bad, bad, nodes)
    with pytest.raises(FileNotFoundError, match=r"missing\.op4"):
        read_op4(tmp_path / "missing.op4", nodes)
    op4 = write_op4(tmp_path / "a.op4", {"KAA": sp.identity(3)})
    with pytest.raises(ValueError, match=r"a\.op4: no matrix 'MAA' \(the file has KAA\)"):
        read_op4(op4, nodes)
    with pytest.raises(ValueError, match=r"k\.txt: unsupported matrix file type"):
        load_matrices(tmp_path / "k.txt")
    (tmp_path / "bad.nodes").write_text("1 0 0\n")
    both = write_op4(tmp_path / "b.op4", {"KAA": sp.identity(3), "MAA": sp.identity(3)})
    with pytest.raises(ValueError, match=r"bad\.nodes: line 1: expected 'grid x y z'"):
        read_op4(both, tmp_path / "bad.nodes")
    assert read_op4(both, nodes).n == 3
    assert SYMMETRY_RTOL < 1e-9


def _matrices_spec(s, files, interfaces, fmt="op4", conditions=None, method=None):
    """A geometry.kind = "matrices" spec of the exported rod (TOML text): the same
    interfaces (grid sets, node positions), conditions and method as the meshed spec."""
    import json

    geo = {"op4": f'stiffness = "{files["op4"]}"\nnodes = "{files["nodes"]}"',
           "mtx": f'stiffness = "{files["k_mtx"]}"\nmass = "{files["m_mtx"]}"\n'
                  f'nodes = "{files["nodes"]}"'}[fmt]
    conds = conditions if conditions is not None else list(s.reference.conditions)
    lines = ['name = "rod_matrices"', "[geometry]", 'kind = "matrices"', geo]
    for i in interfaces:
        lines += [f"[interfaces.{i.name}]", f"grids = {list(i.grids)}",
                  f'coupling = "{i.coupling}"', f"node = {list(i.position)}"]
    lines += ["[reference]", f"conditions = {json.dumps(conds)}", "[reduction]",
              f'method = "{method or s.reduction.method.value}"',
              f"fixed_interface_modes = {s.reduction.fixed_interface_modes}"]
    if s.reduction.modes is not None:
        lines.append(f"modes = {s.reduction.modes}")
    return "\n".join(lines) + "\n"


@pytest.mark.slow
def test_fxcb_reduce_of_a_matrices_spec(coarse, tmp_path):
    """`fxcb reduce` on geometry.kind = "matrices" (OP4 and Matrix Market): the meshed
    path's frequencies to 1e-10 (same operations on the same bits), a model file with
    the grids as nodes and no XDMF, and the mass of the meshed model's invariants."""
    import json
    import subprocess
    import sys

    from fxcb import modelio
    from fxcb.pipeline.gather import to_body

    s, cm, *_, files, interfaces = coarse
    meshed = to_body(cm)
    for fmt in ("op4", "mtx"):
        spec = tmp_path / f"rod_{fmt}.toml"
        spec.write_text(_matrices_spec(s, files, interfaces, fmt))
        out = tmp_path / f"rod_{fmt}.h5"
        run = subprocess.run([sys.executable, "-m", "fxcb", "reduce", str(spec), "--out",
                              str(out), "--json"], capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, run.stderr
        got = json.loads(run.stdout)
        np.testing.assert_allclose(got["frequencies_hz"], cm.frequencies_hz, rtol=FREQ_RTOL)
        assert got["xdmf"] is None and got["verified"]
        body = modelio.load(out)
        assert body.cell_type == "none" and body.cells.shape[0] == 0
        assert body.node_coordinates.shape == (files["nodes"].read_text().count("\n") - 1, 3)
        # mass and inertia: the same consistent M, the same rigid-body fields
        assert body.inertia["mass"] == pytest.approx(meshed.inertia["mass"], rel=1e-12)
        np.testing.assert_allclose(body.inertia["inertia"], meshed.inertia["inertia"],
                                   rtol=1e-10, atol=1e-12 * np.abs(meshed.inertia["inertia"]).max())
    assert not list(tmp_path.glob("*.xdmf"))
    text = subprocess.run([sys.executable, "-m", "fxcb", "reduce", str(spec), "--out",
                           str(out)], capture_output=True, text=True, timeout=300).stdout
    assert "no XDMF: a matrix model has no cells" in text


@pytest.mark.slow
@pytest.mark.parametrize("method, mean_axis", [
    ("normal-modes", False), ("cb", False), ("cb-orthogonal", False), ("improved-cb-1", False),
    ("cb-orthogonal", True), ("cb", True)])
def test_every_method_of_a_matrices_spec(coarse, method, mean_axis):
    """Every method, nodal and mean-axis reference conditions: the matrices spec gives
    the meshed spec's frequencies to 1e-10 (same operations on the same bits)."""
    from dataclasses import replace

    from fxcb.pipeline.component import build_component
    from fxcb.pipeline.matrix_component import build_matrix_component
    from fxcb.spec import ReferenceSpec, parse
    from fxcb.tomlread import tomllib

    s, _, *_, files, interfaces = coarse
    conds = "mean-axis" if mean_axis else None
    text = _matrices_spec(s, files, interfaces, "mtx", conds, method)
    mat = parse(tomllib.loads(text))
    red = replace(s.reduction, method=method, modes=8)
    mat = replace(mat, reduction=red)
    ref = ReferenceSpec("mean-axis") if mean_axis else s.reference
    meshed = build_component(replace(s, reduction=red, reference=ref), prestress=False)
    got = build_matrix_component(mat)
    f_ref = meshed.frequencies_hz
    assert got.frequencies_hz.size == f_ref.size
    # near-zero (rigid-body) frequencies are round-off of the same operations: compared
    # on the scale of the largest frequency
    np.testing.assert_allclose(got.frequencies_hz, f_ref, rtol=FREQ_RTOL,
                               atol=FREQ_RTOL * f_ref.max())


@pytest.mark.slow
def test_output_points_by_grid_id(coarse):
    """Output points of a matrix model are grid ids: the model file's point basis at
    grids on the axis at x = L/2 and at the free end equals the meshed pipeline's point
    basis at the same nodes' coordinates (there interpolation is the nodal value),
    to 1e-12 of max |Φ| (the same operations on the same bits; the meshed side
    interpolates in its cell: round-off of the P2 shape functions, measured 2.5e-15),
    and the model file names them grid<id> for scenes."""
    from dataclasses import replace

    from fxcb.pipeline.component import build_component
    from fxcb.pipeline.gather import matrices_to_body, to_body
    from fxcb.pipeline.matrix_component import build_matrix_component
    from fxcb.spec import OutputSpec, parse
    from fxcb.tomlread import tomllib

    s, _, _, _, ids, xyz, files, interfaces = coarse
    length = float(xyz[:, 0].max())
    picks = [int(np.argmin(np.linalg.norm(xyz - p, axis=1)))
             for p in ([length / 2, 0, 0], [length, 0, 0])]
    grids = [int(ids[i]) for i in picks]
    text = _matrices_spec(s, files, interfaces, "mtx") + f"[output]\npoints = {grids}\n"
    mat = matrices_to_body(build_matrix_component(parse(tomllib.loads(text))))
    points = tuple(tuple(float(v) for v in xyz[i]) for i in picks)
    meshed = to_body(build_component(replace(s, output=OutputSpec(
        file=s.output.file, points=points, xdmf=False)), prestress=False))
    np.testing.assert_array_equal(mat.output_points, xyz[picks])
    scale = np.abs(meshed.node_basis).max()
    np.testing.assert_allclose(mat.point_basis, meshed.point_basis, rtol=0, atol=1e-12 * scale)
    assert mat.provenance["point_names"] == [f"grid{g}" for g in grids]
