"""A ``.geo`` is a gmsh program (issue 20, items 1–5 and 9).

Two guards: the check of the source on gmsh's own tokens, which accepts untrusted only
the geometry subset of the language, and the confined child process in which gmsh
reads every ``.geo`` and STEP file (``geometry.confine``).  The language tricks that
got past the old check go through ``fxcb reduce`` (each failed on the code before this
change: it ran the hidden directive, exited 0 with nothing written, 1, 139, or hung);
the confinement itself is tested on ``geometry.confine.run`` directly, bypassing the
check, with small limits (``FXCB_GEO_TIMEOUT_S``, ``FXCB_GEO_MEMORY_MB``) so that each
case takes seconds.
"""
from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from adversarial.helpers import (
    base_rod2d,
    check_failure,
    dump_toml,
    env,
    example,
    run_fxcb,
    snapshot,
)

GOOD_GEO = """SetFactory("OpenCASCADE");
Rectangle(1) = {0, 0, 0, 0.4572, 5.499e-3};
Physical Surface("body") = {1};
Physical Curve("left") = {4};
"""

ROOT_ONLY = pytest.mark.skipif(os.geteuid() != 0 or not sys.platform.startswith("linux"),
                               reason="namespaces and the user change need root on Linux")


def _spec(d: Path, geo: str, trust: bool = False, name: str = "part.geo") -> Path:
    (d / name).write_text(geo)
    data = base_rod2d()
    data["geometry"] = {"kind": "file", "path": name, "thickness": 5.759e-3}
    if trust:
        data["geometry"]["trust_geo_code"] = True
    data["interfaces"] = {"O": {"group": "left"}}
    data["reference"] = {"conditions": ["O.ux", "O.uy", "O.rz"]}
    data["output"].pop("points", None)
    (d / "spec.toml").write_text(dump_toml(data))
    return d / "spec.toml"


def _refused(d: Path, geo: str, expect: tuple, trust: bool = False,
             extra_env: dict[str, str] | None = None, timeout: float = 120,
             name: str = "part.geo") -> str:
    """reduce exits 2 with one line, writes nothing, and no MARKER appears."""
    _spec(d, geo.replace("{m}", str(d / "MARKER")), trust)
    before = snapshot(d)
    r = run_fxcb(["reduce", "spec.toml", "--out", "out/model.h5", "--json"], d,
                 timeout=timeout, extra_env=extra_env)
    line = check_failure(r, (name,) + expect, watched=[d], before=before)
    assert r.stdout == "", r.stdout[:500]           # --json: nothing but JSON, here nothing
    assert not (d / "MARKER").exists()
    return line


# ----------------------------------------------------------------- language tricks


@pytest.mark.parametrize("hidden,what", [
    ('System "touch {m}";', "'system'"),
    ('Printf("x") > "{m}";', "'printf >'"),
    ("Exit;", "'exit'"),
])
def test_string_escape_hides_no_directive(hidden, what, tmp_path):
    r"""Item 1: gmsh 4.8's strings have no escape: in ``Printf("a\\"); X //");`` the
    string ends at the backslash's quote and X runs.  The old tokenizer read ``\\"`` as
    an escape and saw one string: System ran (the marker appeared), Exit ended the run
    with status 0 and nothing written."""
    _refused(tmp_path, GOOD_GEO + 'Printf("a\\"); ' + hidden + ' //");\n', (":5:", what))


def test_single_quoted_string_is_a_string(tmp_path):
    """gmsh 4.8 also reads '…' as a string (no escape either): in
    ``Printf('a"'); System "…"; Printf('"');`` the double quotes are characters of the
    single-quoted strings and System runs.  The old tokenizer knew only "…" strings and
    saw System inside one: it ran (the marker appeared)."""
    _refused(tmp_path, GOOD_GEO + "Printf('a\"'); System \"touch {m}\"; Printf('\"');\n",
             (":5:", "'system'"))


@pytest.mark.parametrize("src", [
    "General[0].Terminal = 1;",
    'General[0].AbortOnError = 4; Error("x");',
    "Solver[0].Executable0 = \"sh\";",
    "View[0].Visible = 0;",
])
def test_indexed_option_is_refused(src, tmp_path):
    """Item 2: ``General[0].Terminal = 1`` printed gmsh's debug lines on stdout (--json
    was not JSON); ``General[0].AbortOnError = 4; Error("x");`` ended the process with
    status 1 and no message."""
    _refused(tmp_path, GOOD_GEO + src + "\n", (":5:", "trust_geo_code"))


def test_trusted_include_of_any_name_is_checked(tmp_path):
    """Item 3: a trusted .geo including a file not named *.geo with ``Exit;`` exited 0
    with nothing written (only *.geo includes were followed)."""
    (tmp_path / "part.inc").write_text("L = 1;\nExit;\n")
    _refused(tmp_path, GOOD_GEO + 'Include "part.inc";\n', ("'exit'",), trust=True,
             name="part.inc:2")


def test_mesh_command_in_the_file_is_refused_before_gmsh_meshes(tmp_path):
    """Item 4: ``Mesh.MeshSizeMax = 1e-6; Mesh 2;`` meshed inside the merge, before the
    size guard (for minutes, at 2e10 triangles' worth): now refused as a command
    outside the subset, before gmsh runs."""
    t = time.monotonic()
    _refused(tmp_path, GOOD_GEO + "Mesh.MeshSizeMax = 1e-6; Mesh 2;\n", (":5:", "'Mesh'"))
    assert time.monotonic() - t < 60


@pytest.mark.slow
def test_memory_bomb_is_one_line(tmp_path):
    """Item 4: ``x() = {1:1e10};`` (80 GB of list) crashed fxcb with SIGSEGV (exit 139).
    It is plain arithmetic, in the subset: the child's address-space limit (600 MiB
    here) stops it; exit 2, one line naming the file and the limit."""
    _refused(tmp_path, GOOD_GEO + "x() = {1:1e10};\n", ("FXCB_GEO_MEMORY_MB",),
             extra_env={"FXCB_GEO_MEMORY_MB": "600", "FXCB_GEO_TIMEOUT_S": "60"})


@pytest.mark.slow
def test_crash_of_a_trusted_geo_is_one_line(tmp_path):
    """A trusted .geo that kills its own gmsh process with SIGSEGV (``$PPID`` of the
    shell is gmsh's process): before, that was fxcb itself (exit 139, no message); now
    the child dies, exit 2 with one line."""
    _refused(tmp_path, GOOD_GEO + 'System "kill -SEGV $PPID";\n', ("SIGSEGV",), trust=True)


@pytest.mark.slow
def test_infinite_loop_times_out(tmp_path):
    """A .geo that loops for ever (in the subset: a For over 1e15 values) is killed at
    the wall-clock limit: exit 2, one line naming the file and FXCB_GEO_TIMEOUT_S."""
    t = time.monotonic()
    _refused(tmp_path, GOOD_GEO + "For i In {1:1e15}\n  a = i;\nEndFor\n",
             ("FXCB_GEO_TIMEOUT_S",), extra_env={"FXCB_GEO_TIMEOUT_S": "4"})
    assert time.monotonic() - t < 60


PARAM_GEO = """SetFactory("OpenCASCADE");
Include "dims.geo";
DefineConstant[ H = {5.499e-3, Min 1e-3, Max 1e-2, Name "Parameters/H"} ];
Rectangle(1) = {0, 0, 0, L, H};
Physical Surface("body") = {1};
Physical Curve("left") = {4};
Physical Curve("right") = {2};
"""


@pytest.mark.slow
def test_trust_geo_code_works_with_groups_points_and_parameters(tmp_path):
    """Item 5: with ``trust_geo_code = true`` a .geo that needs it (an Include) was
    refused whenever the spec used groups, shapes, points or parameters: the pre-checks
    re-read the file untrusted.  Now the run succeeds; and the parameter is applied: a
    cantilever's first frequency ∝ H (Euler–Bernoulli, f ∝ sqrt(EI/ρA)/L² ∝ H), so
    halving H halves it (to 1 %: shear and rotary inertia, (H/L)² ≈ 1.4e-4, and the
    P2 discretisation, two elements across either section, are far below that)."""
    (tmp_path / "dims.geo").write_text("L = 0.4572;\n")

    def run(h: float) -> float:
        (tmp_path / "part.geo").write_text(PARAM_GEO)
        data = base_rod2d()
        data["geometry"] = {"kind": "file", "path": "part.geo", "thickness": 5.759e-3,
                            "trust_geo_code": True, "parameters": {"H": h}}
        data["interfaces"] = {"O": {"group": "left"}, "A": {"group": "right"}}
        data["reference"] = {"conditions": ["O.ux", "O.uy", "O.rz"]}
        data["reduction"].update(method="cb", modes=2, fixed_interface_modes=6)
        data["output"]["points"] = [[0.2, h / 2]]
        data["mesh"].update(size=h / 2, order=2)      # two P2 elements across, either H
        (tmp_path / "spec.toml").write_text(dump_toml(data))
        r = run_fxcb(["reduce", "spec.toml", "--out", "out/model.h5", "--json",
                      "--no-xdmf"], tmp_path)
        assert r.returncode == 0, r.stderr[-2000:]
        out = json.loads(r.stdout)
        return float(out["frequencies_hz"][out["rigid_modes"]])

    # cb stores the free-free body's modes: after its rigid ones, the first bending
    # mode, f ∝ H at fixed L whatever the supports
    f1, f2 = run(5.499e-3), run(5.499e-3 / 2)
    assert f2 / f1 == pytest.approx(0.5, rel=1e-2)


# ------------------------------------------------------- fxcb inspect on a bare .geo


def test_inspect_refuses_an_untrusted_geo_and_names_its_option(tmp_path):
    """``fxcb inspect`` reads a bare file (no spec, so no geometry.trust_geo_code): a
    .geo with a System call is refused by the check of the source, exit 2, one line
    naming the file, the line and the option that trusts it (--trust-geo-code); the
    command never ran (no marker).  Before the option existed the line told the user
    to set a spec key that inspect has no way to read."""
    marker = tmp_path / "MARKER"
    p = _geo(tmp_path, f'System "touch {marker}";\n', "part.geo")
    before = snapshot(tmp_path)
    r = run_fxcb(["inspect", p, "--json"], tmp_path)
    check_failure(r, ("part.geo:5:", "'system'", "--trust-geo-code"), watched=[tmp_path],
                  before=before)
    assert r.stdout == "" and not marker.exists()


def test_inspect_with_trust_geo_code_runs_the_geo(tmp_path):
    """``fxcb inspect --trust-geo-code`` trusts the .geo as the spec key does for
    ``reduce``: its System call runs (the marker appears, written beside the file:
    outside any scratch directory, with the user's rights) and the report is the file's
    (GOOD_GEO's groups, its rectangle's area 0.4572 × 5.499e-3 m², OpenCASCADE's
    measure, to 1e-9).  Before the option, inspect could not read such a file at all
    (argparse refused the option, exit 2)."""
    marker = tmp_path / "MARKER"
    p = _geo(tmp_path, f'System "touch {marker}";\n', "part.geo")
    r = run_fxcb(["inspect", p, "--json", "--trust-geo-code"], tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    assert marker.exists()
    report = json.loads(r.stdout)
    names = {g["name"] for g in report["groups"]}
    assert {"body", "left"} <= names, names
    area = sum(c["measure"] for c in report["cells"])
    assert area == pytest.approx(0.4572 * 5.499e-3, rel=1e-9)


def test_inspect_help_says_a_trusted_geo_runs_outside_the_confinement():
    r = run_fxcb(["inspect", "--help"], Path("."))
    assert r.returncode == 0
    text = " ".join(r.stdout.split())
    assert "--trust-geo-code" in text and "outside the confinement" in text


# ----------------------------------------------------------------- the confinement


def _geo(tmp_path: Path, extra: str, name: str = "c.geo") -> Path:
    p = tmp_path / name
    p.write_text(GOOD_GEO + extra)
    return p


def _inspect(p: Path, trust: bool) -> dict:
    from geometry.confine import run

    result, _ = run("inspect", p, trust, values={}, length_unit="m")
    return result


@ROOT_ONLY
def test_no_write_outside_the_scratch_directory(tmp_path):
    """An untrusted .geo's System (the check is bypassed here) cannot write outside its
    scratch directory: not beside the file, not in /tmp; Printf > fails.  The same file
    trusted does write (so the command really runs)."""
    outside = tmp_path / "OUTSIDE"
    in_tmp = Path("/tmp") / f"fxcb-test-{os.getpid()}-{time.monotonic_ns()}"
    p = _geo(tmp_path, f'System "touch {outside} {in_tmp}";\n')
    res = _inspect(p, trust=False)
    assert res["confinement"] == {"network": True, "filesystem": True, "user": True}
    assert not outside.exists() and not in_tmp.exists()
    with pytest.raises(ValueError, match="Unable to open file"):
        _inspect(_geo(tmp_path, f'Printf("x") > "{outside}";\n', "w.geo"), trust=False)
    assert not outside.exists()
    _inspect(p, trust=True)
    assert outside.exists() and in_tmp.exists()
    in_tmp.unlink()


@ROOT_ONLY
def test_no_network(tmp_path):
    """An untrusted .geo cannot reach a server listening on this machine's loopback (it
    is in a network namespace of its own); trusted, the same command connects."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(1)
    server.settimeout(5)
    port = server.getsockname()[1]
    # (a gmsh string has no escape: no double quote inside)
    cmd = f"bash -c 'echo hi > /dev/tcp/127.0.0.1/{port}'"
    p = _geo(tmp_path, f'System "{cmd}";\n')
    _inspect(p, trust=False)
    server.settimeout(0.5)
    with pytest.raises(TimeoutError):
        server.accept()
    server.settimeout(10)
    _inspect(p, trust=True)
    conn, _ = server.accept()
    assert conn.recv(2) == b"hi"
    conn.close()
    server.close()


@ROOT_ONLY
def test_no_signal_to_fxcb(tmp_path):
    """The confined child runs as another user: it cannot kill fxcb."""
    p = _geo(tmp_path, f'System "kill -KILL {os.getpid()}";\n')
    _inspect(p, trust=False)          # still here


def test_terminal_output_never_reaches_fxcb(tmp_path, capfd):
    """gmsh's terminal output (General.Terminal, Printf) is the child's, captured."""
    _inspect(_geo(tmp_path, 'General.Terminal = 1; Printf("NOISE-%g", 42);\n'), trust=False)
    out, err = capfd.readouterr()
    assert "NOISE" not in out and "NOISE" not in err


@pytest.mark.parametrize("extra,match,env_", [
    ("x() = {1:1e10};\n", "SIGSEGV", {"FXCB_GEO_MEMORY_MB": "400"}),
    ("For i In {1:1e15}\n a = i;\nEndFor\n", "did not finish within 3 s",
     {"FXCB_GEO_TIMEOUT_S": "3"}),
    ('System "kill -SEGV $PPID";\n', "SIGSEGV", {}),
    ("Exit;\n", "Exit", {}),
    ('System "kill -ABRT $PPID";\n', "SIGABRT", {}),
])
def test_what_ends_the_child_is_one_error_naming_the_file(extra, match, env_, tmp_path,
                                                          monkeypatch):
    """A memory bomb, an endless loop, a segfault, an Exit, an abort: each is a
    ValueError naming the file, raised within the limits; the scratch directory is
    removed."""
    for k, v in env_.items():
        monkeypatch.setenv(k, v)
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", None)
    p = _geo(tmp_path, extra)
    t = time.monotonic()
    with pytest.raises(ValueError, match=match) as info:
        _inspect(p, trust=False)
    assert str(p) in str(info.value) and "\n" not in str(info.value)
    assert time.monotonic() - t < 30
    assert not list(tmp_path.glob("fxcb-gmsh-*"))


# ----------------------------------------------------------------- signals (item 9)


def _child_processes(tag: str) -> list[int]:
    """Processes whose command line holds ``tag`` (the gmsh children of one run)."""
    found = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                cmd = (d / "cmdline").read_bytes().decode(errors="replace")
            except OSError:
                continue
            if "geometry.confine_child" in cmd and tag in cmd:
                found.append(int(d.name))
    return found


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize("case", ["geo", "rod3d"])
def test_signal_during_meshing_ends_the_run(case, sig, tmp_path):
    """Item 9: SIGINT while gmsh meshed killed fxcb with no message (status −2), and
    once was ignored (the run went on).  Now, in the gmsh child (a .geo that loops; a
    3D rod meshed finely), the signal ends the run at once with one line and status
    128 + N, nothing written, the child killed and its scratch directory removed."""
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    if case == "geo":
        _spec(tmp_path, GOOD_GEO + "For i In {1:1e15}\n  a = i;\nEndFor\n")
    else:
        data = example("extended_rod3d.toml", mesh__size=1.2e-3, mesh__order=2)
        (tmp_path / "spec.toml").write_text(dump_toml(data))
    e = env()
    e["TMPDIR"] = str(scratch)
    e["FXCB_MEMORY_GB"] = "1000"
    before = snapshot(tmp_path)
    proc = subprocess.Popen([sys.executable, "-m", "fxcb", "reduce", "spec.toml", "--out",
                             "out/model.h5"], cwd=tmp_path, env=e, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        # gmsh's child (for the .geo, the pre-checks' read that loops; for the rod, its
        # meshing), then well inside its work; (before the child existed: 30 s in)
        deadline = time.monotonic() + 30
        while not _child_processes(str(scratch)) and time.monotonic() < deadline:
            assert proc.poll() is None, proc.communicate()[1][-2000:]
            time.sleep(0.1)
        time.sleep(1.5)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 128 + int(sig), err[-2000:]
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("[fxcb")]
    assert lines == [f"fxcb: interrupted ({sig.name}); nothing was written"], err[-2000:]
    assert snapshot(tmp_path) == {k: v for k, v in before.items()}
    assert not _child_processes(str(scratch))
    assert list(scratch.iterdir()) == []

