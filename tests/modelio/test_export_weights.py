"""Issue 9.5: the Exudyn export attaches each joint at the interface node.

The export gave every node of a bore surface the same weight, so a joint sat at the
nodes' mean, not at the interface node (0.25 mm and 1.35 mm off on a STEP conrod with a
non-uniform bore mesh).  The model file now records, per interface, the surface nodes
and the coupling's own weights (consistent nodal areas centred on the node), for rigid
and averaging couplings, and the export passes them on.

The body below is a plate with two bores whose mesh a gmsh size field refines near one
side of bore ``a`` (1.2 mm there, 6 mm elsewhere): the nodes' plain mean is then 3.3 mm
from the bore's centroid (measured), so equal weights fail every check here by ~1e-1
relative, and the recorded ones must pass to 1e-12 — the round-off of sums over ~100
nodes of coordinates of order 0.1 m.
"""
from __future__ import annotations

import json
import os

import numpy as np
import pytest
from adversarial.helpers import dump_toml, run_fxcb

from fxcb.constrain.interfaces import InterfaceSurface, centred_weights, rigid_map

GEO = """SetFactory("OpenCASCADE");
Box(1) = {0, 0, 0, 0.1, 0.04, 0.02};
Cylinder(2) = {0.02, 0.02, -0.01, 0, 0, 0.04, 0.008};
Cylinder(3) = {0.08, 0.02, -0.01, 0, 0, 0.04, 0.008};
BooleanDifference(4) = { Volume{1}; Delete; }{ Volume{2, 3}; Delete; };
eps = 1e-6;
b1[] = Surface In BoundingBox{0.012 - eps, 0.012 - eps, -eps, 0.028 + eps, 0.028 + eps, 0.02 + eps};
b2[] = Surface In BoundingBox{0.072 - eps, 0.012 - eps, -eps, 0.088 + eps, 0.028 + eps, 0.02 + eps};
Physical Volume("body") = {4};
Physical Surface("bore_a") = {b1[]};
Physical Surface("bore_b") = {b2[]};
Point(100) = {0.012, 0.02, 0.01, 1.0};
Field[1] = Distance; Field[1].PointsList = {100};
Field[2] = Threshold; Field[2].InField = 1; Field[2].SizeMin = 0.0012; Field[2].SizeMax = 0.006;
Field[2].DistMin = 0.002; Field[2].DistMax = 0.012;
Background Field = 2;
"""
EXTENT = 0.1          # the plate's length [m]: the scale of the coordinate round-off
RTOL = 1e-12


def _spec(coupling_a: str, coupling_b: str) -> dict:
    return {
        "name": "bores",
        "geometry": {"kind": "file", "path": "bores.geo"},
        "mesh": {"size": 0.006, "order": 1},
        "material": {"youngs_modulus": 2.1e11, "poissons_ratio": 0.3, "density": 7850.0},
        "interfaces": {"a": {"group": "bore_a", "coupling": coupling_a},
                       "b": {"group": "bore_b", "coupling": coupling_b}},
        "reference": {"conditions": ["a.ux", "a.uy", "a.uz", "a.rx", "a.ry", "b.uy"]},
        "reduction": {"method": "improved-cb-2", "fixed_interface_modes": 8, "modes": 6},
        "output": {"xdmf": False},
    }


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    pytest.importorskip("dolfinx")
    d = tmp_path_factory.mktemp("bores")
    (d / "bores.geo").write_text(GEO)
    (d / "spec.toml").write_text(dump_toml(_spec("rigid", "averaging")))
    r = run_fxcb(["reduce", "spec.toml", "--out", "out/bores.h5"], d, timeout=600)
    assert r.returncode == 0, r.stderr
    r = run_fxcb(["export", "--to", "exudyn", "out/bores.h5", "--out", "out"], d)
    assert r.returncode == 0, r.stderr
    return d / "out", json.loads((d / "out" / "bores.exudyn.json").read_text())


@pytest.mark.slow
def test_weighted_centre_is_the_interface_node(exported):
    from fxcb import modelio

    out, meta = exported
    body = modelio.load(out / "bores.h5")
    assert set(body.interface_surfaces) == {"a", "b"}
    for name, info in meta["interfaces"].items():
        nodes, w = np.array(info["mesh_nodes"]), np.array(info["weights"])
        x, x_n = body.node_coordinates[nodes], np.array(info["position"])
        assert info["coupling"] == {"a": "rigid", "b": "averaging"}[name]
        assert abs(w.sum() - 1.0) < RTOL
        assert np.abs(w @ x - x_n).max() < RTOL * EXTENT
        assert np.array_equal(nodes, body.interface_surfaces[name]["nodes"])
    # the mesh is irregular: the plain mean of bore a's nodes is millimetres away
    a = meta["interfaces"]["a"]
    mean = body.node_coordinates[np.array(a["mesh_nodes"])].mean(axis=0)
    assert np.linalg.norm(mean - np.array(a["position"])) > 1e-3


@pytest.mark.exudyn
@pytest.mark.slow
def test_exudyn_marker_sits_at_the_interface_node(exported):
    """Exudyn's MarkerSuperElementRigid with the exported nodes and weights has its
    reference position at the interface node (1e-12 of the plate's length); with
    equal weights it is 3.3 mm (bore a) and 0.5 mm (bore b) away."""
    try:
        import exudyn as exu
    except ImportError as exc:
        if os.environ.get("CI") == "true":
            pytest.fail(f"exudyn is required under CI=true: {exc}")
        pytest.skip(f"exudyn not installed: {exc}")
    from exudyn.FEM import ObjectFFRFreducedOrderInterface
    from exudyn.itemInterface import MarkerSuperElementRigid

    out, meta = exported
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    cms = ObjectFFRFreducedOrderInterface()
    cms.LoadFromFile(str(out / "bores.exudyn.hdf5"))
    ffrf = cms.AddObjectFFRFreducedOrder(mbs)["oFFRFreducedOrder"]
    markers = {}
    for name, info in meta["interfaces"].items():
        nodes = np.array(info["mesh_nodes"])
        markers[name] = (
            mbs.AddMarker(MarkerSuperElementRigid(bodyNumber=ffrf, meshNodeNumbers=nodes,
                                                  weightingFactors=np.array(info["weights"]))),
            mbs.AddMarker(MarkerSuperElementRigid(bodyNumber=ffrf, meshNodeNumbers=nodes,
                                                  weightingFactors=np.full(nodes.size,
                                                                           1.0 / nodes.size))))
    mbs.Assemble()
    for name, (weighted, equal) in markers.items():
        x_n = np.array(meta["interfaces"][name]["position"])

        def at(marker: int) -> np.ndarray:
            return np.array(mbs.GetMarkerOutput(marker, exu.OutputVariableType.Position,
                                                exu.ConfigurationType.Reference))

        assert np.abs(at(weighted) - x_n).max() < RTOL * EXTENT
        assert np.abs(at(equal) - x_n).max() > 1e-4


def test_centred_weights_hold_both_constraints_and_keep_zeros():
    """Σ w = 1 and Σ w x = x_n to round-off; a zero weight (a P2 triangle's corner)
    stays zero; weights already centred are unchanged."""
    rng = np.random.default_rng(9)
    x = rng.random((40, 3))
    w = rng.random(40)
    w[::5] = 0.0
    w /= w.sum()
    target = w @ x + np.array([1e-3, -2e-3, 5e-4])
    c = centred_weights(w, x, target)
    assert abs(c.sum() - 1.0) < 1e-14
    assert np.abs(c @ x - target).max() < 1e-14
    assert np.all(c[::5] == 0.0)
    assert np.allclose(centred_weights(w, x, w @ x), w, rtol=0, atol=1e-15)


def test_averaging_with_weights_follows_a_rigid_motion_and_its_translation_is_the_mean():
    """The weighted averaging coupling (RBE3-like) reproduces a rigid motion of its
    surface exactly, and for a pure translation field u_s its translation is Σ w_s u_s
    (G is block-diagonal when Σ w_s (x_s − x_n) = 0)."""
    rng = np.random.default_rng(3)
    x = rng.random((30, 3))
    w = rng.random(30)
    w /= w.sum()
    x_n = w @ x
    surf = InterfaceSurface("s", "averaging", np.arange(30), x, x_n, w)
    a = surf.averaging_operator()                          # (6, 90)
    q = rng.standard_normal(6)
    u = np.einsum("sij,j->si", rigid_map(x - x_n), q).ravel()
    assert np.allclose(a @ u, q, rtol=0, atol=1e-12)
    field = rng.standard_normal((30, 3))
    assert np.allclose((a @ field.ravel())[:3], w @ field, rtol=0, atol=1e-12)


def test_recorded_surfaces_are_exported_as_given():
    """The export takes a model file's recorded nodes and weights as they are."""
    from dataclasses import replace

    from fxcb.modelio.exudyn import interface_weights
    from fxcb.scene.beam import beam_body

    body = beam_body("extended", "normal-modes")
    rec = {"nodes": np.array([0, 1]), "weights": np.array([0.25, 0.75])}
    b2 = replace(body, interface_surfaces={body.interface_names[0]: rec})
    nodes, w = interface_weights(b2, body.interface_names[0])
    assert nodes.tolist() == [0, 1] and w.tolist() == [0.25, 0.75]
