"""Mode families across a sweep (fxcb.study.families): the correspondence between two
parts' nodes, the volume weights of the MAC, and a sweep of a non-uniformly changing
part whose first two bending families cross.

Reference values: analytic fields (cos kπx, whose MAC against each other is known: 1
for the same k on the same support, and small otherwise); the measure of a mesh
(its cells' areas sum to the square's); Euler–Bernoulli closed forms of a cantilever
(β₁L = 1.8751: f = (βL)² / (2π L²) √(E I / (ρ A)), I/A = t²/12 for
bending across the thickness t).
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from paths import DATA

from fxcb.study.families import mac_matrix, nodal_weights, track


def _rod(x: np.ndarray) -> np.ndarray:
    """Nodes (N, 3) of a thin rod along the given x stations (4 nodes per station)."""
    yz = np.array([[-0.01, -0.01], [0.01, -0.01], [-0.01, 0.01], [0.01, 0.01]])
    return np.array([[xi, y, z] for xi in x for y, z in yz])


def _shapes(xyz: np.ndarray, field) -> np.ndarray:
    """(N, 3, 4) shapes: u_z = field(k, x) for k = 1..4, other components zero."""
    out = np.zeros((len(xyz), 3, 4))
    for k in range(1, 5):
        out[:, 2, k - 1] = field(k, xyz[:, 0])
    return out


def _cases():
    x = np.linspace(0.0, 1.0, 201)
    a = _rod(x)
    # a part that grows a tab at its end (x in (1, 1.5]); the modes keep their shape on
    # the rod (cos kπx) and carry the end value onto the tab: "same place" is right
    tab = _rod(np.concatenate([x, np.linspace(1.0025, 1.5, 200)]))
    on_tab = _shapes(tab, lambda k, s: np.where(s <= 1.0, np.cos(k * np.pi * s),
                                                np.cos(k * np.pi)))
    # the same rod stretched to length 1.5 (cos kπx/1.5): "bounding box" is right
    long = _rod(1.5 * x)
    stretched = _shapes(long, lambda k, s: np.cos(k * np.pi * s / 1.5))
    base = _shapes(a, lambda k, s: np.cos(k * np.pi * s))
    return a, base, ((tab, on_tab, "same place"), (long, stretched, "bounding box"))


@pytest.mark.parametrize("which", [0, 1], ids=["tab-grows", "part-stretches"])
def test_the_right_correspondence_is_chosen(which):
    """The modes of the second part are given in reverse order: the families must find
    the permutation with MAC ≈ 1 (1 − 1e-6: nearest-node sampling on matching grids is
    exact here), and the single wrong correspondence alone must not (so the choice
    matters)."""
    a, base, cases = _cases()
    xyz, shapes, right = cases[which]
    shapes = shapes[..., ::-1]                                    # modes 4, 3, 2, 1
    fam = track([a, xyz], [base, shapes], 4)
    assert fam.correspondence == ("", right)
    assert fam.modes[1].tolist() == [3, 2, 1, 0]
    assert fam.mac[1].min() > 1 - 1e-6
    wrong = "bounding box" if right == "same place" else "same place"
    alone = track([a, xyz], [base, shapes], 4, correspondences=(wrong,))
    assert alone.mac[1].min() < 0.8 or alone.modes[1].tolist() != [3, 2, 1, 0]


def test_volume_weights_and_weighted_mac():
    """A unit square of two triangles, one of them split into four (a refined
    corner): the weights sum to the area 1, a node weighs a third of each triangle it is
    in (whatever the refinement), and the MAC of a field with itself is 1."""
    xyz = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0], [0.5, 0.5], [1, 0.5]], float)
    cells = np.array([[0, 2, 3], [0, 4, 5], [4, 1, 6], [4, 6, 5], [5, 6, 2]])
    w = nodal_weights(xyz, cells)
    assert w.sum() == pytest.approx(1.0, rel=1e-14)
    assert nodal_weights(xyz, None).tolist() == [1.0] * 7
    f = np.array([[1.0], [2.0], [0.5], [1.5], [0.1], [0.3], [0.7]])
    assert mac_matrix(f, f, w)[0, 0] == pytest.approx(1.0, rel=1e-14)
    assert w[1] == pytest.approx(0.125 / 3, rel=1e-14)            # one small triangle
    assert w[3] == pytest.approx(0.5 / 3, rel=1e-14)              # one large triangle


@pytest.fixture(scope="module")
def block_sweep(tmp_path_factory):
    import contextlib
    import io

    from fxcb.cli import main

    out = tmp_path_factory.mktemp("block")
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["sweep", str(DATA / "block_bar.toml"), "--set",
                     "geometry.parameters.width=0.0085:0.0165:3", "--out", str(out),
                     "--json"]) == 0
    return json.loads(buf.getvalue())["rows"]


@pytest.mark.slow
def test_crossing_families_of_a_non_uniformly_changing_part(block_sweep):
    """A bar (L = 0.2 m, height h = 12 mm) on a fixed square root block, its width w
    swept from 8.5 to 16.5 mm through h: the block stays, the bar widens.  Bending
    across w (∝ w) starts below bending across h (constant) and ends above it; the
    sorted modes 1, 2 swap planes between w = 8.5 and 12.5 mm, and the families must
    not.

    Family 1 (first bending across w) follows the cantilever closed form in w and
    family 2 (first bending across h) the constant one, within 4 %: the root block's
    own compliance at the clamp and shear soften the 3D part, the more the stiffer the
    bar (measured −1.5 % to −3.2 % for family 1, −2.1 % to −2.5 % for family 2).
    Improved CB 1: the basis columns are CB coordinates, so the families must be
    formed from the modes, not from the columns."""
    rows = block_sweep
    e, rho, length, h = 2.1e11, 7850.0, 0.2, 0.012     # tests/data/block_bar.toml, .geo

    def cantilever(beta_l, thickness):       # bending across ``thickness``
        return beta_l**2 / (2 * math.pi * length**2) * math.sqrt(e / rho) \
            * thickness / math.sqrt(12)

    w = np.array([r["geometry.parameters.width"] for r in rows])
    fam = {k: np.array([r[f"family{k}_hz"] for r in rows]) for k in (1, 2)}
    np.testing.assert_allclose(fam[1], cantilever(1.8751, w), rtol=0.04)
    np.testing.assert_allclose(fam[2], cantilever(1.8751, h), rtol=0.04)
    assert [r["family1_mode"] for r in rows] == [1, 2, 2]           # the order swaps …
    assert min(r[f"family{k}_mac"] for r in rows for k in (1, 2, 3, 4)) > 0.99  # … shapes not
    # without tracking, "mode 1" jumps from one plane to the other: the sorted f1 is
    # 29 % off the bending across w at the widest point
    f1 = np.array([r["f1_hz"] for r in rows])
    assert f1[-1] < 0.8 * cantilever(1.8751, w[-1])
