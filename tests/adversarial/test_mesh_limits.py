"""A generated body that gmsh cannot mesh in bounded time is refused before meshing
(issue 20: a very slender rod, r = 1e-5 m, L/r ≈ 46 000, never finished meshing).

Two bounds (measured on this stack, gmsh 4.8; :func:`fxcb.budget.check_mesh`):

* the coarsest size is the rod's diameter (geometry.kinds, ``_rod3d_coarsest``): h = 2r
  meshes the default rod cleanly, h ≥ 3r makes gmsh's cylinder-surface mesher fail and
  refine by itself, and h = 317 r (the example's size) on the slender rod did not
  finish in 150 s;
* at most :data:`fxcb.budget.MAX_ELEMENTS_ALONG` (10 000) elements along the
  cylinder: gmsh's time grows faster than their square (at h = 2r: 4 000 along in
  10.8 s, 8 000 in 28 s, 10 000 in 166 s on a shared machine, 22 860 — the slender
  rod — not finished in 10 min).

So the slender rod cannot be meshed at any size: it is refused naming geometry.radius,
with the DOF estimate of :func:`fxcb.budget.estimated_dofs` at the coarsest size.
Every refusal is one line, exit 2.
"""
from __future__ import annotations

import math
import time

import pytest

from adversarial.helpers import check_failure, dump_toml, example, run_fxcb, snapshot


def _slender(tmp_path, **over):
    data = example("extended_rod3d.toml", geometry__radius=1e-5, **over)
    data["output"]["file"] = str(tmp_path / "out" / "model.h5")
    spec = tmp_path / "slender.toml"
    spec.write_text(dump_toml(data))
    return spec


def test_the_slender_rod_at_the_example_size_is_refused_before_meshing(tmp_path):
    """r = 1e-5 m at the example's mesh.size 3.175e-3 m (317 r): exit 2 at once (the
    spec check, well under the 150 s the mesher ran without finishing), one line
    naming geometry.radius, mesh.size and the estimate at mesh.size = 2r; nothing
    written.  The estimate: 3 · 8 · (π/4) · (L / 2r) · 1 DOFs at P2 (fxcb.budget's
    nodes per cell on the rod's box, L = 0.4572 m), computed here."""
    spec = _slender(tmp_path)
    out = tmp_path / "out"
    before = snapshot(out)
    t0 = time.monotonic()
    r = run_fxcb(["reduce", spec], tmp_path, timeout=60)
    assert time.monotonic() - t0 < 60
    line = check_failure(r, ["fxcb: error: geometry.radius:", "mesh.size", "too slender",
                             "2.29e+04 elements along"], 2, [out],
                         before)
    assert "] mesh" not in r.stderr          # refused before the mesh stage began
    dofs = 3 * 8.0 * (math.pi / 4) * (0.4572 / 2e-5)
    assert f"about {dofs:.3g} DOFs" in line, line


@pytest.mark.parametrize("system, scale", [("SI", 1.0), ("mm-t-s", 1e3)])
def test_the_coarsest_size_is_the_diameter_in_any_unit(system, scale):
    """mesh.size = 2r is accepted, 2r (1 + 1e-6) is refused, in SI and in mm-t-s alike
    (the bound is relative: the rod's own diameter)."""
    from fxcb import spec as specmod

    def data(size: float) -> dict:
        d = example("extended_rod3d.toml", geometry__radius=3e-3 * scale,
                    mesh__size=size * scale, units__system=system)
        d["output"].pop("points", None)
        d["output"].pop("loads", None)
        d["interfaces"]["A"]["at"] = [0.3048 * scale, 0.0, 0.0]
        d["geometry"]["length"] = 0.4572 * scale
        if system == "mm-t-s":
            d["material"] |= {"youngs_modulus": 2.068e5, "density": 7.84e-9}
        return d

    assert specmod.parse(data(6e-3)).mesh.size == pytest.approx(6e-3 * scale)
    with pytest.raises(ValueError, match=r"^mesh\.size: .*geometry\.radius.*DOFs"):
        specmod.parse(data(6e-3 * (1 + 1e-6)))


def _rod(radius: float, size: float, order: int = 1) -> dict:
    d = example("extended_rod3d.toml", geometry__radius=radius, mesh__size=size,
                mesh__order=order)
    d["output"].pop("points", None)
    d["output"].pop("loads", None)
    return d


def test_any_size_of_a_rod_too_slender_is_refused():
    """At the coarsest size (h = 2r) the slender rod has L / 2r = 22 860 elements along
    it, over 10 000: refused naming geometry.radius; a rod just within (L / 2r = 9 990)
    is accepted at h = 2r."""
    from fxcb import spec as specmod

    with pytest.raises(ValueError, match=r"^geometry\.radius: the body is too slender"):
        specmod.parse(_rod(1e-5, 2e-5))
    r = 0.4572 / (2 * 9990)
    assert specmod.parse(_rod(r, 2 * r)).mesh.size == pytest.approx(2 * r)


def test_too_many_elements_along_a_rod_are_refused(monkeypatch):
    """r = 1e-4 m (L / 2r = 2 286) at h = 2e-5 m: 22 860 elements along, over 10 000,
    refused naming mesh.size with the smallest size allowed, L / 10 000 = 4.57e-5 m
    (the memory given as 10 TB, so that the memory bound, checked first, passes)."""
    from fxcb import budget
    from fxcb import spec as specmod

    monkeypatch.setenv(budget.ENV, "1e4")
    with pytest.raises(ValueError, match=r"^mesh\.size: 2e-05 gives 2\.29e\+04 elements "
                                         r"along geometry\.length .*≥ 4\.57e-05"):
        specmod.parse(_rod(1e-4, 2e-5))
    assert specmod.parse(_rod(1e-4, 4.6e-5)).mesh.size == 4.6e-5
