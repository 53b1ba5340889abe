"""The ``stress`` output quantity of scenes.

Reference: Euler–Bernoulli statics of the extended rod (supports O at x = 0 and A at
a = 2L/3, a load P at the free end x = L): between the supports the bending moment is
M(x) = −P (c/a) x, c = L/3, so at x = L/3 on the top fibre (y = h/2) of the plane-stress
strip σ_xx = M (h/2) / (t h³/12), |σ_xx| = P L / (t h²) · (x_node / (L/3)) at the surface
node nearest the point.  A step load with ζ = 0.9 has settled to the static value by
t = 0.2 s (e^(−ζ ω₁ t) ≈ e^(−100)).  Tolerance 0.5 %: P2 nodal stresses on the
surface and the deviation of the 2D strip from the beam, far (≫ h) from the supports
and the load (measured: +0.001 %).

The maximum over a surface group is checked against an independent evaluation: the
full stress field Σ_j p_j σ_j of the stored shapes on the nodes the geometry puts on the
group (x = x_A for the cut "x=0.3048", x = L for "end_xL"), von Mises by its formula
and σ₁ by numpy's eigvalsh of the 3 × 3 tensor (σ_zz = 0: plane stress), maxima by
numpy; 1e-12 relative (the same products in another order: round-off only).
"""
from __future__ import annotations

import tomllib

import numpy as np
import pytest
from paths import ROOT

pytest.importorskip("dolfinx")

from fxcb import modelio  # noqa: E402
from fxcb import spec as S  # noqa: E402
from fxcb.pipeline.component import build_component, to_body  # noqa: E402
from fxcb.scene import parse  # noqa: E402
from fxcb.scene.run import run  # noqa: E402

L, H, T = 0.4572, 5.499e-3, 5.759e-3          # examples/extended_rod2d.toml
P = 10.0                                       # N


@pytest.fixture(scope="module")
def body(tmp_path_factory):
    data = tomllib.loads((ROOT / "examples" / "extended_rod2d.toml").read_text())
    data = S.with_overrides(data, {
        "mesh.size": 1.4e-3, "reduction.modes": 6, "output.stress": True,
        "output.points": [[L / 3, 0.0], [L, 0.0], [L / 3, H / 2]]})
    b = to_body(build_component(S.parse(data)))
    return b, modelio.write(b, tmp_path_factory.mktemp("m") / "rod.h5")


def _scene(model, quantities, points):
    return parse({
        "model": {"file": str(model)},
        "loads": [{"kind": "force", "at": "point1", "force": [0.0, -P]}],
        "damping": {"modal_ratio": 0.9},
        "time": {"end": 0.2, "step": 1e-4},
        "output": {"points": points, "quantities": quantities, "every": 100},
    })


@pytest.mark.slow
def test_stress_at_the_top_fibre_settles_to_the_beam_value(body):
    body, path = body
    res = run(_scene(path, ["stress", "modal"], ["point2"]), body=body)
    final = res.final()
    node = int(np.argmin(np.linalg.norm(body.node_coordinates - [L / 3, H / 2], axis=1)))
    x_node = body.node_coordinates[node, 0]
    expected = P * L / (T * H**2) * (x_node / (L / 3))
    assert abs(body.node_coordinates[node, 1] - H / 2) < 1e-9 * L    # a surface node
    assert abs(final["point2.sxx"]) == pytest.approx(expected, rel=0.005)
    assert abs(final["point2.syy"]) < 0.005 * expected
    # the column is Σ p_j σ_j of the recorded modal coordinates (linear recovery)
    p = np.array([final[f"p{k + 1}"] for k in range(body.stress_shapes.shape[2])])
    np.testing.assert_allclose(final["point2.sxx"], body.stress(p, nodes=[node])[0, 0],
                               rtol=1e-9)
    assert final["max_von_mises"] >= final["point2.von_mises"] * (1 - 1e-12)


def test_stress_needs_stress_shapes_and_a_material_point(body):
    import dataclasses

    body, path = body
    bare = dataclasses.replace(body, stress_shapes=None, stress_components=())
    with pytest.raises(ValueError, match="output.quantities: stress needs a model with stress"):
        run(_scene(path, ["stress"], ["point2"]), body=bare)
    with pytest.raises(ValueError, match="output.points: 'A' is an interface node"):
        run(_scene(path, ["stress"], ["A"]), body=body)


def _independent_maxima(body, x0, p):
    """max over the nodes at x = x0 of σ_vM and σ₁ (eigvalsh), per step."""
    nodes = np.flatnonzero(np.abs(body.node_coordinates[:, 0] - x0) < 1e-9 * L)
    assert nodes.size >= 5                          # P2 nodes across the height
    sig = np.einsum("nvr,tr->tnv", body.stress_shapes[nodes], p)     # xx, yy, xy
    t = np.zeros(sig.shape[:2] + (3, 3))
    t[..., 0, 0], t[..., 1, 1] = sig[..., 0], sig[..., 1]
    t[..., 0, 1] = t[..., 1, 0] = sig[..., 2]
    vm = np.sqrt(sig[..., 0]**2 - sig[..., 0] * sig[..., 1] + sig[..., 1]**2
                 + 3 * sig[..., 2]**2)
    return vm.max(axis=1), np.linalg.eigvalsh(t)[..., -1].max(axis=1)


def test_group_maxima_equal_an_independent_evaluation(body):
    from fxcb.scene.stress import group_maxima

    body, _ = body
    r = body.stress_shapes.shape[2]
    p = np.random.default_rng(3).normal(size=(40, r)) * 1e-3
    cols, vals = group_maxima(body, ("x=0.3048", "end_xL"), p)
    assert cols == ["x=0.3048.max_von_mises", "x=0.3048.max_principal",
                    "end_xL.max_von_mises", "end_xL.max_principal"]
    for k, x0 in enumerate((2 * L / 3, L)):
        vm, s1 = _independent_maxima(body, x0, p)
        scale = np.abs(vm).max()
        assert scale > 0
        np.testing.assert_allclose(vals[:, 2 * k], vm, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(vals[:, 2 * k + 1], s1, rtol=0, atol=1e-12 * scale)
    assert np.all(vals[:, 1] >= 0)                  # plane stress: σ_zz = 0 is principal


def test_scene_records_the_group_maxima_of_its_modal_history(body):
    body, path = body
    scene = parse({
        "model": {"file": str(path)},
        "loads": [{"kind": "force", "at": "point1", "force": [0.0, -P]}],
        "damping": {"modal_ratio": 0.9},
        "time": {"end": 0.2, "step": 1e-4},
        "output": {"points": ["point2"], "quantities": ["stress", "modal"], "every": 100,
                   "groups": ["x=0.3048"]},
    })
    res = run(scene, body=body)
    r = body.stress_shapes.shape[2]
    p = np.column_stack([res.column(f"p{k + 1}") for k in range(r)])
    vm, s1 = _independent_maxima(body, 2 * L / 3, p)
    scale = np.abs(vm).max()
    assert scale > 0
    np.testing.assert_allclose(res.column("x=0.3048.max_von_mises"), vm, rtol=0,
                               atol=1e-12 * scale)
    np.testing.assert_allclose(res.column("x=0.3048.max_principal"), s1, rtol=0,
                               atol=1e-12 * scale)
    # the group's maximum is at most the body's
    assert np.all(res.column("x=0.3048.max_von_mises") <= res.column("max_von_mises")
                  * (1 + 1e-12))


def test_group_maxima_name_the_key_on_bad_groups(body):
    import dataclasses

    from fxcb.scene.stress import group_maxima

    body, _ = body
    p = np.zeros((2, body.stress_shapes.shape[2]))
    with pytest.raises(ValueError, match=r"output\.groups: no surface group 'shank' in "
                                         r"extended_rod2d \(it has end_x0, end_xL, x=0"):
        group_maxima(body, ("shank",), p)
    old = dataclasses.replace(body, surface_groups={})
    with pytest.raises(ValueError, match=r"output\.groups: .*schema version 3"):
        group_maxima(old, ("end_xL",), p)
    bare = dataclasses.replace(body, stress_shapes=None)
    with pytest.raises(ValueError, match=r"output\.groups: .*needs a model with stress"):
        group_maxima(bare, ("end_xL",), p)


@pytest.mark.parametrize("output, match", [
    ({"quantities": ["modal"], "groups": ["end_xL"]}, r'output\.groups: .*needs "stress"'),
    ({"quantities": ["stress"], "groups": "end_xL"}, r"output\.groups: expected a list"),
    ({"quantities": ["stress"], "groups": ["a", "a"]}, r"output\.groups: a group is named twice"),
])
def test_scene_groups_key_is_checked(body, output, match):
    from fxcb.scene.spec import SpecError

    with pytest.raises(SpecError, match=match):
        parse({"model": {"file": str(body[1])}, "time": {"end": 0.1, "step": 0.01},
               "output": output})


def test_simulate_refuses_an_unknown_group_before_writing(body, tmp_path, capsys):
    from fxcb.cli import main

    _, path = body
    scene = tmp_path / "s.toml"
    scene.write_text(f"""model = {{ file = "{path}" }}
time = {{ end = 0.01, step = 1e-3 }}
output = {{ quantities = ["stress"], groups = ["shank"] }}
""")
    out = tmp_path / "out"
    assert main(["simulate", str(scene), "--out", str(out)]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("fxcb: ")]
    assert len(err) == 1
    assert err[0].startswith("fxcb: error: output.groups: no surface group 'shank'")
    assert not out.exists()


@pytest.mark.slow
def test_simulate_writes_a_stress_scene_with_its_figure(body, tmp_path):
    """A scene whose ``[output] quantities = ["stress"]`` runs through the CLI to the
    end: its history, its stress figure and its summary are written (the plot entry of
    every quantity comes from the quantity registry, so none can be missing).  The
    recorded column is checked against Σ p_j σ_j of the stored shapes (the stress
    recovery is linear in the modal coordinates; 1e-6 relative: the CSV keeps 10
    significant digits).
    """
    from fxcb.cli import main

    b, path = body
    scene = tmp_path / "s.toml"
    scene.write_text(f"""model = {{ file = "{path}" }}
loads = [{{ kind = "force", at = "point1", force = [0.0, -{P}] }}]
damping = {{ modal_ratio = 0.9 }}
time = {{ end = 0.02, step = 1e-4 }}
output = {{ points = ["point2"], quantities = ["stress", "modal"], every = 50 }}
""")
    out = tmp_path / "out"
    assert main(["simulate", str(scene), "--out", str(out)]) == 0
    assert (out / "stress.png").stat().st_size > 0
    assert (out / "summary.json").is_file()
    header = (out / "history.csv").read_text().splitlines()[0].split(",")
    data = np.loadtxt(out / "history.csv", delimiter=",", skiprows=1)
    last = dict(zip(header, data[-1], strict=True))
    node = int(np.argmin(np.linalg.norm(b.node_coordinates - [L / 3, H / 2], axis=1)))
    p = np.array([last[f"p{k + 1}"] for k in range(b.stress_shapes.shape[2])])
    assert last["point2.sxx"] == pytest.approx(b.stress(p, nodes=[node])[0, 0], rel=1e-6)
