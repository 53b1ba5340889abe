"""Runs of ``python -m fxcb reduce`` on a spec written to a directory, and a .geo part
spec, shared by the tests that drive the CLI in a subprocess."""
from __future__ import annotations

import json
from pathlib import Path

from adversarial.helpers import base_rod2d, dump_toml, run_fxcb


def reduce_ok(spec: dict, d: Path, *extra: str, name: str = "spec.toml") -> dict:
    (d / name).write_text(dump_toml(spec))
    r = run_fxcb(["reduce", name, "--out", "out/model.h5", "--json", *extra], d, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "Traceback" not in r.stderr
    return json.loads(r.stdout)



RECT_GEO = """SetFactory("OpenCASCADE");
Rectangle(1) = {{0, 0, 0, {L}, {H}}};
Physical Surface("body") = {{1}};
Physical Curve("end_x0") = {{4}};
Physical Curve("end_xL") = {{2}};
"""


def geo_spec(d: Path, geo_text: str, **mesh) -> dict:
    (d / "part.geo").write_text(geo_text)
    data = base_rod2d()
    data["geometry"] = {"kind": "file", "path": "part.geo", "thickness": 5.759e-3}
    data["interfaces"] = {"O": {"group": "end_x0"}, "A": {"group": "end_xL"}}
    data["mesh"].update(mesh)
    data["output"].pop("points", None)
    return data
