"""Every shipped example runs.  Component specs are reduced by every method in
tests/reduce/test_every_method.py (``test_every_method_on_every_example``), the scenes beside them
in tests/scene/test_scene.py (``test_shipped_*``); here: the scenes that no other test runs
(found by name, so that a new one cannot be left out), and the Python examples that
need no optional package.

Reference values: the paper's extended beam (fxcb/data/paper_beam.json: Table 3's
first frequency 88.64 Hz, the static deflections −0.0214 m at node 5 and 0.0322 m at
the free end); the meshed pipeline's own frequencies for the matrices example (the
same matrices, reduced by the same operations: 1e-10, as tests/assemble/test_matrices.py).
"""
from __future__ import annotations

import json
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from paths import ROOT

EXAMPLES = ROOT / "examples"
RUN_ELSEWHERE = {"base_excitation_scene.toml", "paper_extended_step.toml",
                 "spinup_beam_scene.toml", "extended_rod3d_step_scene.toml",   # test_scene.py
                 "bracket_pulse_scene.toml"}                      # test_durability_walk.py
SCENES = sorted(p for p in EXAMPLES.rglob("*.toml") if "\n[model]" in "\n" + p.read_text())
COARSE = {"mesh": {"size": 1.2e-2, "order": 1}}    # about a thousand DOFs


def _toml(data: dict, prefix: str = "") -> str:
    """Nested dicts → TOML (enough for specs and scenes: tables, arrays of tables)."""
    plain, tables, arrays = [], [], []
    for k, v in data.items():
        if isinstance(v, dict):
            tables.append((k, v))
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            arrays.append((k, v))
        else:
            plain.append(f"{k} = {json.dumps(v)}")
    out = "\n".join(plain) + "\n"
    for k, v in tables:
        out += f"\n[{prefix}{k}]\n" + _toml(v, f"{prefix}{k}.")
    for k, items in arrays:
        for item in items:
            out += f"\n[[{prefix}{k}]]\n" + _toml(item, f"{prefix}{k}.")
    return out


def test_every_scene_example_is_run_somewhere():
    """The scenes run below and those run by test_scene.py are all the shipped ones."""
    here = {p.name for p in SCENES} - RUN_ELSEWHERE
    assert here == {"conrod_pulse_scene.toml"}, here


@pytest.mark.slow
@pytest.mark.parametrize("path", [p for p in SCENES if p.name not in RUN_ELSEWHERE],
                         ids=lambda p: p.name)
def test_scene_example_runs(path, tmp_path):
    """The scene as shipped, on a coarse P1 copy of the spec its model file comes from
    (``<name>.toml`` beside the examples), for its first 200 steps: it runs, exit 0,
    with finite final values."""
    import math

    scene = tomllib.loads(path.read_text())
    model = scene["model"]
    if "file" in model:
        spec = tomllib.loads((EXAMPLES / f"{Path(model['file']).stem}.toml").read_text())
        spec.update(COARSE)
        spec["output"]["file"] = str(tmp_path / "model.h5")
        (tmp_path / "spec.toml").write_text(_toml(spec))
        scene["model"] = {"spec": str(tmp_path / "spec.toml")}
    step = float(scene["time"]["step"])
    scene["time"]["end"] = 200 * step
    (tmp_path / "scene.toml").write_text(_toml(scene))
    r = subprocess.run([sys.executable, "-m", "fxcb", "simulate", str(tmp_path / "scene.toml"),
                        "--out", str(tmp_path / "o"), "--cache", str(tmp_path / "cache"),
                        "--json"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    final = json.loads(r.stdout)["final"]
    assert final and all(math.isfinite(v) for v in final.values())


def test_paper_beam_example():
    """examples/paper_beam.py prints the improved CB 2 frequencies and static
    deflections of the paper's extended beam: within 0.5 % of Table 3's 88.64 Hz and of
    the paper's −0.0214 m (node 5) and 0.0322 m (free end), the paper's own rounding
    and the 12-element beam (the values measured: 88.64 Hz, −2.1443e-2 m, 3.2169e-2 m)."""
    r = subprocess.run([sys.executable, str(EXAMPLES / "paper_beam.py")], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    first = float(re.search(r"improved CB 2 \[Hz\]: \[\s*([\d.]+)", r.stdout).group(1))
    assert first == pytest.approx(88.64, rel=5e-3)
    m = re.search(r"node 5 v = (\S+) m, free end v = (\S+) m", r.stdout)
    assert float(m.group(1)) == pytest.approx(-0.0214, rel=5e-3)
    assert float(m.group(2)) == pytest.approx(0.0322, rel=5e-3)


@pytest.mark.slow
def test_matrices_example(tmp_path):
    """examples/matrices_rod.py on the short coarse rod of tests/assemble/test_matrices.py (a
    third as long, joint A at 2/3 of it, mesh size 2 r): the OP4 and Matrix
    Market round trips reduce to the meshed pipeline's frequencies, 0 or round-off with
    the PETSc backend (1e-10) and within 2e-9 with scipy's (tests/assemble/test_matrices.py: the
    conditioning floor of the slender rod), and the spec it writes is valid."""
    spec = tomllib.loads((EXAMPLES / "extended_rod3d.toml").read_text())
    length = spec["geometry"]["length"] / 3
    spec["geometry"]["length"] = length
    spec["interfaces"]["A"]["at"] = [2 * length / 3, 0.0, 0.0]
    spec["mesh"]["size"] = 2 * spec["geometry"]["radius"]
    spec["output"] = {"file": str(tmp_path / "rod.h5"), "xdmf": False}
    (tmp_path / "rod.toml").write_text(_toml(spec))
    r = subprocess.run([sys.executable, str(EXAMPLES / "matrices_rod.py"), str(tmp_path / "m"),
                        str(tmp_path / "rod.toml")], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    got = re.findall(r"(PETSc|scipy) backend: max \|f / f_meshed - 1\| = (\S+)", r.stdout)
    assert len(got) == 4, r.stdout
    for backend, value in got:
        assert float(value) <= (1e-10 if backend == "PETSc" else 2e-9), (backend, value)
    # the spec it writes (reduced by `fxcb reduce` in tests/assemble/test_matrices.py) parses
    from fxcb import spec as specmod

    written = specmod.load(tmp_path / "m" / "rod_matrices.toml")
    assert written.geometry.kind == "matrices" and written.reduction.modes == 12


@pytest.mark.slow
def test_the_readme_prints_what_make_demo_prints(tmp_path):
    """The README's worked example is the main job's output: its header line and its
    frequency table, row for row, are what `fxcb reduce` prints on the embedded
    default (a mesh or solver change that moves them shows here, not in a user's
    first run)."""
    import contextlib
    import io

    from fxcb.cli import main

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(io.StringIO()):
        assert main(["reduce", "--out", str(tmp_path / "demo.h5")]) == 0
    printed = buf.getvalue().splitlines()
    readme = (ROOT / "README.md").read_text()
    block = readme[readme.index("extended_rod3d: improved-cb-2"):].split("```")[0].splitlines()

    def table(lines: list[str]) -> list[str]:
        return [ln for ln in lines if ln.startswith("| ") or ln.startswith("extended_rod3d:")]

    assert table(block) == table(printed)
