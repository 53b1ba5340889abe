"""The Exudyn export: its terms against their definitions, the files, and Exudyn
itself as a live client (marker ``exudyn``).

Reference numbers: the ObjectFFRFreducedOrder terms are checked against their
definitions in Exudyn's FEM module (Ψ̃ᵀMΨ, … formed explicitly from a consistent
mass matrix M = M_s ⊗ I₃); the live test compares Exudyn's static deflection at
node 5 with fxcb's own, K̄⁻¹Φᵀf, to 1 % (the issue's criterion).
"""
from __future__ import annotations

import json

import numpy as np
import pytest
from exudyn_live import _exudyn
from paths import EXAMPLES

from fxcb.modelio import FlexibleBody
from fxcb.modelio.exudyn import cms_terms, surface_triangles


def _skew_blocks(v: np.ndarray) -> np.ndarray:
    """Exudyn's ComputeSkewMatrix: (3n,) → (3n, 3); (3n, m) → (3n, 3m)."""
    cols = v[:, None] if v.ndim == 1 else v
    n, m = cols.shape[0] // 3, cols.shape[1]
    out = np.zeros((3 * n, 3 * m))
    for j in range(m):
        for i in range(n):
            x, y, z = cols[3 * i:3 * i + 3, j]
            out[3 * i:3 * i + 3, 3 * j:3 * j + 3] = [[0, -z, y], [z, 0, -x], [-y, x, 0]]
    return out


def _random_body(n: int = 7, r: int = 4) -> tuple[FlexibleBody, np.ndarray]:
    rng = np.random.default_rng(0)
    a = rng.random((n, n))
    ms = a @ a.T + n * np.eye(n)
    x, psi = rng.random((n, 3)), rng.random((n, 3, r))
    s = np.einsum("ij,iak,jbl->abkl", ms, psi, psi)
    p = np.einsum("ij,ia,jbk->abk", ms, x, psi)
    inv = {"mass": float(ms.sum()), "centre_of_mass": ms.sum(axis=1) @ x / ms.sum(),
           "inertia": np.einsum("ij,ia,ja->", ms, x, x) * np.eye(3)
           - np.einsum("ij,ia,jb->ab", ms, x, x),
           "modal_translation": np.einsum("ij,jak->ak", ms, psi),
           "modal_rotation": np.array([p[1, 2] - p[2, 1], p[2, 0] - p[0, 2], p[0, 1] - p[1, 0]]),
           "modal_products": s, "position_modal": p}
    body = FlexibleBody(
        schema_version=1, name="random", method="normal-modes", units={}, gdim=3,
        stiffness=np.eye(r), mass=np.eye(r), frequencies_hz=np.ones(r),
        coordinate_labels=tuple(f"m{j}" for j in range(r)), interface_names=(),
        interface_positions=np.zeros((0, 3)), interface_couplings=(), interface_dof_labels=(),
        interface_basis=np.zeros((0, r)), reference_conditions=(),
        output_points=np.zeros((0, 3)), point_basis=np.zeros((0, 3, r)), node_coordinates=x,
        node_basis=psi, cell_type="tetrahedron", cells=np.zeros((0, 4), dtype=np.int64),
        inertia=inv)
    return body, np.kron(ms, np.eye(3))


def test_cms_terms_equal_their_definitions():
    """Every term from the invariants equals the FEM definition to round-off (1e-13)."""
    body, m = _random_body()
    d = cms_terms(body)
    n = body.node_coordinates.shape[0]
    psi = body.node_basis.reshape(3 * n, -1)
    psi_t = _skew_blocks(psi)
    x_ref = body.node_coordinates.reshape(-1)
    x_t = _skew_blocks(x_ref)
    phit = np.kron(np.ones(n), np.eye(3)).T
    ref = {"mPsiTildePsi": psi_t.T @ m @ psi, "mPsiTildePsiTilde": psi_t.T @ m @ psi_t,
           "mPhitTPsi": phit.T @ m @ psi, "mPhitTPsiTilde": phit.T @ m @ psi_t,
           "mXRefTildePsi": x_t.T @ m @ psi, "mXRefTildePsiTilde": x_t.T @ m @ psi_t,
           "inertiaLocal": x_t.T @ m @ x_t, "Mtt": phit.T @ m @ phit,
           "chiU": phit.T @ m @ x_ref / d["totalMass"], "xRef": x_ref, "modeBasis": psi}
    for k, v in ref.items():
        assert np.max(np.abs(d[k] - v)) <= 1e-13 * np.max(np.abs(v)), k


def test_surface_triangles_of_two_tets_sharing_a_face():
    body, _ = _random_body(n=5, r=1)
    from dataclasses import replace

    two = replace(body, cells=np.array([[0, 1, 2, 3], [1, 2, 3, 4]]))
    tris = surface_triangles(two)
    assert tris.shape == (6, 3)
    assert not any(set(t) == {1, 2, 3} for t in tris.tolist())    # the shared face is inside


def test_2d_model_export_is_one_line_exit_2(tmp_path, capsys):
    from fxcb import modelio
    from fxcb.cli import main
    from fxcb.scene.beam import beam_body

    path = modelio.write(beam_body("extended", "normal-modes"), tmp_path / "beam.h5")
    assert main(["export", "--to", "exudyn", str(path), "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "3D" in err[0]


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    pytest.importorskip("dolfinx")
    import tomllib

    from fxcb import modelio
    from fxcb import spec as S
    from fxcb.cli import main
    from fxcb.pipeline.component import build_component, to_body

    data = tomllib.loads((EXAMPLES / "extended_rod3d.toml").read_text())
    body = to_body(build_component(S.parse(data)))
    d = tmp_path_factory.mktemp("exudyn")
    path = modelio.write(body, d / "rod.h5")
    assert main(["export", "--to", "exudyn", str(path), "--out", str(d)]) == 0
    return body, d / "rod.exudyn.hdf5", json.loads((d / "rod.exudyn.json").read_text())


@pytest.mark.slow
def test_export_files_and_manifest(exported):
    body, h5, meta = exported
    import h5py

    with h5py.File(h5, "r") as f:
        assert f["type"][()].decode() == "ObjectFFRFreducedOrderInterface"
        assert all("datatype" in f[k].attrs for k in f)
        assert f["modeBasis"].shape == (3 * body.node_coordinates.shape[0], 12)
    assert meta["interfaces"]["O"]["constrained_axes"] == [1, 1, 1, 1, 0, 0]
    assert meta["interfaces"]["A"]["constrained_axes"] == [0, 1, 1, 0, 0, 0]
    for name in ("O", "A"):                    # the cut cross-sections: nodes at x = x_I
        nodes = meta["interfaces"][name]["mesh_nodes"]
        x_i = meta["interfaces"][name]["position"][0]
        assert len(nodes) >= 6
        assert np.allclose(body.node_coordinates[nodes, 0], x_i, atol=1e-9)


@pytest.mark.exudyn
@pytest.mark.slow
def test_exudyn_static_deflection_at_node5_matches_fxcb(exported):
    """Exudyn loads the export, joints at O (x, y, z, rx) and A (y, z) as the
    reference conditions, 600 N (−y) at the mesh node nearest node 5: its static
    deflection there agrees with fxcb's K̄⁻¹Φᵀf to 1e-6 (the same reduced matrices;
    Exudyn's static Newton iteration stops at its own tolerance: measured 1.6e-7), and
    with fxcb's output point node 5 (0.2 mm away, zero slope at mid-span) to 1 %
    (measured 1.0e-5)."""
    exu = _exudyn()
    from exudyn.FEM import ObjectFFRFreducedOrderInterface
    from exudyn.itemInterface import (
        GenericJoint,
        LoadForceVector,
        MarkerBodyRigid,
        MarkerSuperElementPosition,
        MarkerSuperElementRigid,
        ObjectGround,
        VGenericJoint,
    )

    body, h5, meta = exported
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    cms = ObjectFFRFreducedOrderInterface()
    cms.LoadFromFile(str(h5))
    ffrf = cms.AddObjectFFRFreducedOrder(mbs)["oFFRFreducedOrder"]
    ground = mbs.AddObject(ObjectGround(referencePosition=[0, 0, 0]))
    for info in meta["interfaces"].values():
        m_body = mbs.AddMarker(MarkerSuperElementRigid(
            bodyNumber=ffrf, meshNodeNumbers=np.array(info["mesh_nodes"]),
            weightingFactors=np.array(info["weights"])))
        m_ground = mbs.AddMarker(MarkerBodyRigid(bodyNumber=ground,
                                                 localPosition=list(info["position"])))
        mbs.AddObject(GenericJoint(markerNumbers=[m_ground, m_body],
                                   constrainedAxes=info["constrained_axes"],
                                   visualization=VGenericJoint(show=False)))
    node = meta["points"][0]["nearest_node"]
    m_load = mbs.AddMarker(MarkerSuperElementPosition(bodyNumber=ffrf, meshNodeNumbers=[node],
                                                      weightingFactors=[1.0]))
    mbs.AddLoad(LoadForceVector(markerNumber=m_load, loadVector=[0.0, -600.0, 0.0]))
    mbs.Assemble()
    settings = exu.SimulationSettings()
    settings.staticSolver.verboseMode = 0
    settings.solutionSettings.writeSolutionToFile = False   # no solution/ in the cwd
    assert mbs.SolveStatic(settings)
    u_exu = mbs.GetObjectOutputSuperElement(ffrf, exu.OutputVariableType.Displacement, node)
    rows = body.node_basis[node]
    u_fx = rows @ np.linalg.solve(body.stiffness, rows.T @ np.array([0.0, -600.0, 0.0]))
    assert abs(u_exu[1] - u_fx[1]) < 1e-6 * abs(u_fx[1])
    from fxcb.scene import system

    sy = system.build(body)
    g = sy.force_vector(sy.location("point0"), (0.0, -600.0, 0.0), None, "f")
    v5 = (sy.location("point0").rows @ np.linalg.solve(body.stiffness, g))[1]
    assert abs(u_exu[1] - v5) < 1e-2 * abs(v5)


def test_post_processing_modes_layout_and_component_order():
    """X[k, 6 j + c] = σ_j at node k, component c in Exudyn's order xx yy zz yz xz xy,
    whatever order the model stores (Exudyn's CMSObjectComputeNorm evaluates
    Σ_j X[:, 6 j + c] q_j); exact (a permutation and a reshape, no arithmetic)."""
    from dataclasses import replace

    from fxcb.modelio.exudyn import post_processing_modes

    body, _ = _random_body(n=5, r=3)
    rng = np.random.default_rng(1)
    stored = ("xy", "xx", "yz", "zz", "xz", "yy")             # a scrambled stored order
    s = rng.standard_normal((5, 6, 3))
    assert post_processing_modes(body, "stress") == {}
    pp = post_processing_modes(replace(body, stress_shapes=s, stress_components=stored),
                               "stress")
    assert pp["outputVariableType"] == "OutputVariableType.StressLocal"
    x = pp["matrix"]
    assert x.shape == (5, 18)
    for k in range(5):
        for j in range(3):
            for c, name in enumerate(("xx", "yy", "zz", "yz", "xz", "xy")):
                assert x[k, 6 * j + c] == s[k, stored.index(name), j]


@pytest.fixture(scope="module")
def exported_stress(tmp_path_factory):
    """The extended rod at two radii per element, 6 modes, with output.stress."""
    pytest.importorskip("dolfinx")
    import tomllib

    from fxcb import modelio
    from fxcb import spec as S
    from fxcb.cli import main
    from fxcb.pipeline.component import build_component, to_body

    data = tomllib.loads((EXAMPLES / "extended_rod3d.toml").read_text())
    data["mesh"]["size"] = 2 * data["geometry"]["radius"]
    data["reduction"].update(fixed_interface_modes=10, modes=6)
    data["output"].update(xdmf=False, stress=True)
    body = to_body(build_component(S.parse(data)))
    d = tmp_path_factory.mktemp("exudyn_stress")
    path = modelio.write(body, d / "rod.h5")
    assert main(["export", "--to", "exudyn", str(path), "--out", str(d)]) == 0
    return path, d / "rod.exudyn.hdf5", json.loads((d / "rod.exudyn.json").read_text())


@pytest.mark.exudyn
@pytest.mark.slow
def test_exudyn_stress_sensor_equals_fxcb_recovery(exported_stress):
    """Exudyn's own StressLocal (SensorSuperElement at mesh node k, and
    GetObjectOutputSuperElement) at given modal coordinates q equals fxcb's recovery
    ``modelio.load(path).stress(q)`` at the same node, component by component in
    Exudyn's order xx yy zz yz xz xy; likewise StrainLocal from ``strainModes`` against
    ``strain(q)``.  Reference: Exudyn's C++ evaluation of its outputVariableModeBasis.
    Both sides form Σ_j σ_j q_j in double precision from the same numbers (written at
    float64), so they agree to round-off: 1e-12 of the largest stress component
    (6 terms; 1e-15 expected), and the node order is the identity (mesh node k of
    Exudyn = node k of the model file)."""
    exu = _exudyn()
    from exudyn.advancedUtilities import LoadDictFromHDF5
    from exudyn.FEM import ObjectFFRFreducedOrderInterface
    from exudyn.itemInterface import SensorSuperElement

    from fxcb import modelio

    path, h5, meta = exported_stress
    assert meta["post_processing"]["stress"] and meta["post_processing"]["strain"]
    body = modelio.load(path)
    r = body.stiffness.shape[0]
    q = np.random.default_rng(2).standard_normal(r) * 1e-4
    nodes = [0, meta["points"][0]["nearest_node"], meta["points"][1]["nearest_node"],
             body.node_coordinates.shape[0] - 1]
    for kind, ovt, ref in (("stress", exu.OutputVariableType.StressLocal, body.stress(q)),
                           ("strain", exu.OutputVariableType.StrainLocal, body.strain(q))):
        sc = exu.SystemContainer()
        mbs = sc.AddSystem()
        cms = ObjectFFRFreducedOrderInterface()
        cms.LoadFromFile(str(h5))
        if kind == "strain":
            cms.postProcessingModes = LoadDictFromHDF5(str(h5))["strainModes"]
        added = cms.AddObjectFFRFreducedOrder(mbs)
        ffrf, generic = added["oFFRFreducedOrder"], added["nGenericODE2"]
        mbs.SetNodeParameter(generic, "initialCoordinates", list(q))
        sensors = [mbs.AddSensor(SensorSuperElement(bodyNumber=ffrf, meshNodeNumber=k,
                                                    outputVariableType=ovt,
                                                    storeInternal=True)) for k in nodes]
        mbs.Assemble()
        scale = float(np.abs(ref).max())
        assert scale > 0
        for k, s in zip(nodes, sensors, strict=True):
            via_sensor = np.asarray(mbs.GetSensorValues(s))
            direct = np.asarray(mbs.GetObjectOutputSuperElement(ffrf, ovt, k))
            assert via_sensor.shape == (6,)
            assert np.max(np.abs(via_sensor - ref[k])) <= 1e-12 * scale, (kind, k)
            assert np.max(np.abs(direct - ref[k])) <= 1e-12 * scale, (kind, k)
