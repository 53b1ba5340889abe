"""Every command's outputs are one set (issue 20, items 6-8): a directory in the way of
any member, or a full disk at any member, leaves the earlier set exactly as it was —
exit 2, one line in words naming the path (no errno, no temporary's name) — and no
temporary behind.  Concurrent runs into one output give one run's whole set."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from adversarial.helpers import (
    base_rod2d,
    check_failure,
    dump_toml,
    env,
    example,
    run_fxcb,
    snapshot,
    temporaries,
)

SN = '[sn]\nunit = "MPa"\nslope = 5.0\nreference_stress = 100.0\nreference_cycles = 2e6\n'


def _blocked(r: subprocess.CompletedProcess, blocker: Path, d: Path, before: dict) -> None:
    # the path as given (relative to the run's directory, or absolute)
    line = check_failure(r, ((str(blocker), f"{blocker.parent.name}/{blocker.name}"),
                             "directory is in the way"), watched=[d], before=before)
    assert "Errno" not in line and ".fxcb." not in line, line


@pytest.fixture(scope="module")
def rod2d(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("rod2d")
    (d / "spec.toml").write_text(dump_toml(base_rod2d()))
    r = run_fxcb(["reduce", "spec.toml", "--out", "out/m.h5", "--plot"], d)
    assert r.returncode == 0, r.stderr
    return d


@pytest.mark.parametrize("member", ["m_modes.h5", "m_modes.xdmf", "m_modes.png"])
def test_reduce_directory_in_the_way(rod2d, member, tmp_path):
    """`fxcb reduce --plot` with a directory where one of its four files goes: the
    earlier model, XDMF pair and plot stay as they were (the model file first of all)."""
    import shutil

    d = tmp_path / "w"
    shutil.copytree(rod2d, d)
    out = d / "out"
    target = out / member
    if target.exists():
        target.unlink()
    target.mkdir()
    before = snapshot(out)
    r = run_fxcb(["reduce", "spec.toml", "--out", "out/m.h5", "--plot"], d)
    _blocked(r, target, out, before)


@pytest.fixture(scope="module")
def rod3d(tmp_path_factory) -> Path:
    """A 3D rod with stress shapes (exportable, fatigue-ready) and a 4-period history."""
    d = tmp_path_factory.mktemp("rod3d")
    spec = example("extended_rod3d.toml", mesh__size=6e-3, mesh__order=1)
    spec["reduction"]["fixed_interface_modes"] = 4
    spec["reduction"]["modes"] = 4
    spec.setdefault("output", {})["stress"] = True
    (d / "spec.toml").write_text(dump_toml(spec))
    r = run_fxcb(["reduce", "spec.toml", "--out", "m.h5", "--no-xdmf", "--json"], d)
    assert r.returncode == 0, r.stderr
    from fxcb import modelio

    body = modelio.load(d / "m.h5")
    rr = body.stress_shapes.shape[2]
    t = np.arange(161) / 40.0
    q = np.zeros((t.size, rr))
    q[:, 0] = 1e-3 * np.sin(2 * np.pi * t)
    np.savetxt(d / "q.csv", np.column_stack([t, q]), delimiter=",")
    (d / "sn.toml").write_text(SN)
    return d


def test_export_directory_in_the_way(rod3d, tmp_path):
    """`fxcb export` with a directory at its .json: no .hdf5 left without it."""
    out = tmp_path / "x"
    (out / "m.exudyn.json").mkdir(parents=True)
    before = snapshot(out)
    r = run_fxcb(["export", rod3d / "m.h5", "--to", "exudyn", "--out", out], tmp_path)
    _blocked(r, out / "m.exudyn.json", out, before)
    assert not (out / "m.exudyn.hdf5").exists()


@pytest.mark.parametrize("member", ["d.png", "d_hotspots.csv", "d.xdmf"])
def test_fatigue_directory_in_the_way(rod3d, member, tmp_path):
    """`fxcb fatigue` writes its four files as one set: a directory at any of them
    leaves neither d.h5 nor d.xdmf (nor anything else)."""
    out = tmp_path / "f"
    (out / member).mkdir(parents=True)
    before = snapshot(out)
    r = run_fxcb(["fatigue", rod3d / "m.h5", rod3d / "q.csv", "--sn", rod3d / "sn.toml",
                  "--out", out / "d"], tmp_path)
    _blocked(r, out / member, out, before)


def test_campbell_plot_is_a_directory(rod3d, tmp_path):
    (tmp_path / "c.png").mkdir()
    before = snapshot(tmp_path)
    r = run_fxcb(["campbell", rod3d / "m.h5", "--rate", "0:100:3", "--no-stiffening",
                  "--plot", tmp_path / "c.png"], tmp_path)
    _blocked(r, tmp_path / "c.png", tmp_path, before)


def _scene(name: str = "s", force: float = -10.0) -> dict:
    return {"name": name, "model": {"beam": "simply_supported", "method": "normal-modes",
                                    "modes": 4},
            "loads": [{"kind": "force", "at": "node7", "force": [0.0, force]}],
            "time": {"end": 0.02, "step": 1e-5},
            "output": {"points": ["node7"], "quantities": ["displacement"]}}


@pytest.mark.parametrize("member", ["summary.json", "displacement.png"])
def test_simulate_directory_in_the_way(member, tmp_path):
    """`fxcb simulate`: history.csv is not left when summary.json (or a plot) cannot be
    written; an earlier run's set stays whole."""
    (tmp_path / "s.toml").write_text(dump_toml(_scene()))
    assert run_fxcb(["simulate", "s.toml", "--out", "o"], tmp_path).returncode == 0
    out = tmp_path / "o"
    (out / member).unlink()
    (out / member).mkdir()
    (tmp_path / "s.toml").write_text(dump_toml(_scene(force=-20.0)))
    before = snapshot(out)
    r = run_fxcb(["simulate", "s.toml", "--out", "o"], tmp_path)
    _blocked(r, out / member, out, before)


def _mount(path: Path, size: int) -> bool:
    import shutil

    path.mkdir(exist_ok=True)
    if os.geteuid() != 0 or shutil.which("mount") is None:
        return False
    return subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
                          capture_output=True).returncode == 0


def test_fatigue_full_disk_at_the_png(rod3d, tmp_path):
    """A disk with room for the XDMF pair but not the PNG and table: exit 2 naming the
    disk's file, nothing left on it."""
    ref = tmp_path / "ref"
    r = run_fxcb(["fatigue", rod3d / "m.h5", rod3d / "q.csv", "--sn", rod3d / "sn.toml",
                  "--out", ref / "d"], tmp_path)
    assert r.returncode == 0, r.stderr
    pair = (ref / "d.h5").stat().st_size + (ref / "d.xdmf").stat().st_size
    size = (pair // 4096 + 2) * 4096
    assert (ref / "d.png").stat().st_size > 4096       # the PNG does not fit beside it
    disk = tmp_path / "disk"
    if not _mount(disk, size):
        pytest.skip("cannot mount a tmpfs (needs root)")
    try:
        r = run_fxcb(["fatigue", rod3d / "m.h5", rod3d / "q.csv", "--sn", rod3d / "sn.toml",
                      "--out", disk / "d"], tmp_path)
        check_failure(r, (str(disk), "disk is full"), watched=[disk], before={})
        assert not any(disk.iterdir())
    finally:
        subprocess.run(["umount", str(disk)], capture_output=True)


@pytest.mark.slow
def test_concurrent_simulate_runs_give_one_whole_set(tmp_path):
    """Two scenes at once into one --out, four rounds: the history, the plot and the
    summary always come from the same run (the last row of history.csv is the
    summary's final value), never a mixture."""
    for n, force in (("a", -10.0), ("b", -20.0)):
        (tmp_path / f"{n}.toml").write_text(dump_toml(_scene(n, force)))
    for _ in range(4):
        procs = [subprocess.Popen([sys.executable, "-m", "fxcb", "simulate", f"{n}.toml",
                                   "--out", "out"], cwd=tmp_path, env=env(),
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                 for n in "ab"]
        for p in procs:
            _, err = p.communicate(timeout=300)
            assert p.returncode == 0, err
        out = tmp_path / "out"
        assert not temporaries(out)
        summary = json.loads((out / "summary.json").read_text())
        header = (out / "history.csv").read_text().splitlines()[0].split(",")
        last = np.loadtxt(out / "history.csv", delimiter=",", skiprows=1)[-1]
        for k, v in summary["final"].items():
            assert last[header.index(k)] == pytest.approx(v, rel=1e-6), (k, summary["scene"])
