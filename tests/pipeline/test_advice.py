"""Warnings and notes on a spec (fxcb.pipeline.advice) and the cut-off warning of a
run (issue 9)."""
from __future__ import annotations

import json

import pytest
from adversarial.helpers import (
    base_rod2d,
    dump_toml,
    run_fxcb,
)

# ----------------------------------------------------------------- warnings and notes


def _advice(mutate) -> list[str]:
    from fxcb import spec as specmod
    from fxcb.pipeline.advice import spec_warnings

    data = base_rod2d()
    mutate(data)
    return spec_warnings(specmod.parse(data))


def test_p1_on_a_slender_part_warns():
    """P1 triangles lock in bending: the 2D rod (L/h = 0.4572 / 5.499e-3 = 83) at P1
    gets the warning; at P2 it does not; a stubby rod (L = 4 h) at P1 does not."""
    w = _advice(lambda d: None)
    assert len(w) == 1 and w[0].startswith("warning: mesh.order = 1") and "83.1" in w[0]
    assert _advice(lambda d: d["mesh"].__setitem__("order", 2)) == []

    def stubby(d: dict) -> None:
        d["geometry"]["length"] = 0.022
        d["interfaces"]["A"]["at"] = [0.022, 0.0]
        d["output"]["points"] = []
        d["mesh"]["size"] = 2e-3

    assert _advice(stubby) == []


def test_near_incompressible_p2_on_a_coarse_mesh_warns():
    """ν = 0.495 at P2 with h = 5 mm across a 5.5 mm section (1.1 elements) warns;
    with h = 1 mm (5.5 elements, ≥ 4) it does not; ν = 0.3 never does."""
    def nu(value: float, size: float):
        def m(d: dict) -> None:
            d["material"]["poissons_ratio"] = value
            d["mesh"].update(order=2, size=size)
        return m

    w = _advice(nu(0.495, 5e-3))
    assert len(w) == 1 and "poissons_ratio = 0.495" in w[0]
    assert _advice(nu(0.495, 1e-3)) == []
    assert _advice(nu(0.3, 5e-3)) == []


@pytest.mark.slow
def test_cutoff_warning_and_cb_note_and_modes(tmp_path):
    """The cut-off rule (highest retained > 0.5 × highest fixed-interface frequency)
    fires for 8 modes on 6 fixed-interface modes and not for 3 on 20; cb with listed
    conditions says they are not applied and stores its rigid modes + `modes`."""
    def run(mutate) -> tuple[dict, list[str]]:
        spec = base_rod2d()
        spec["mesh"]["order"] = 2
        mutate(spec)
        (tmp_path / "spec.toml").write_text(dump_toml(spec))
        r = run_fxcb(["reduce", "spec.toml", "--out", "out/m.h5", "--json", "--no-xdmf"],
                     tmp_path)
        assert r.returncode == 0, r.stderr
        return json.loads(r.stdout), [ln for ln in r.stderr.splitlines()   # not completeness's
                                      if ln.startswith(("fxcb: warning", "fxcb: note"))
                                      and "static completeness" not in ln]

    _, lines = run(lambda d: d["reduction"].update(modes=8, fixed_interface_modes=6))
    assert len(lines) == 1 and "fixed-interface mode" in lines[0]
    _, lines = run(lambda d: d["reduction"].update(modes=3, fixed_interface_modes=20))
    assert lines == []
    # Residual vectors are static corrections stored above the modes: their Rayleigh
    # quotients lie far above the cut-off and must not raise the rule (they did), while
    # the modes below them still do.
    out, lines = run(lambda d: d["reduction"].update(modes=3, fixed_interface_modes=20,
                                                     residual_vectors=True))
    assert len(out["frequencies_hz"]) > 3                 # the residual vectors are stored
    assert lines == []
    _, lines = run(lambda d: d["reduction"].update(modes=8, fixed_interface_modes=6,
                                                   residual_vectors=True))
    assert len(lines) == 1 and "fixed-interface mode" in lines[0]
    out, lines = run(lambda d: d["reduction"].update(method="cb", modes=4,
                                                     fixed_interface_modes=20))
    assert len(lines) == 1 and "not applied" in lines[0]
    assert len(out["frequencies_hz"]) == out["rigid_modes"] + 4
    assert out["rigid_modes"] == 3        # free-free planar body: 3 rigid modes
