"""Scenes given to ``fxcb simulate``: every table and key × missing, wrong type, out of
range, non-finite, unknown, and malformed files.  The base scene is the paper's simply
supported 1D beam (4 normal modes, 10 steps: a fraction of a second), checked to run
by ``test_base_scene_runs``.  Each case must exit 2 with one line naming the key (or
the file), and leave no output directory behind."""
from __future__ import annotations

import copy
import json
from dataclasses import dataclass
from typing import Any

import pytest

from adversarial.helpers import check_failure, dump_toml, run_fxcb, snapshot

BASE = {
    "name": "adv",
    "model": {"beam": "simply_supported", "method": "normal-modes", "modes": 4},
    "loads": [{"kind": "force", "at": "node7", "force": [0.0, -10.0], "profile": "step"}],
    "damping": {"modal_ratio": 0.02},
    "time": {"end": 1e-3, "step": 1e-4},
    "output": {"points": ["node7"], "quantities": ["displacement"]},
}

DEL = object()


@dataclass(frozen=True)
class S:
    id: str
    edits: tuple          # ((dotted key, value or DEL), ...)
    expect: Any           # word(s) of the error line (a tuple: any of them)
    text: str | bytes | None = None   # the whole file instead of the edited base
    code: int = 2
    xfail: str | None = None


def _apply(data: dict, dotted: str, value: Any) -> None:
    parts = dotted.split(".")
    d: Any = data
    for p in parts[:-1]:
        d = d[int(p)] if isinstance(d, list) else d.setdefault(p, {})
    last = parts[-1]
    if isinstance(d, list):
        d[int(last)] = value
    elif value is DEL:
        d.pop(last, None)
    else:
        d[last] = copy.deepcopy(value)


NAN, INF = float("nan"), float("inf")
ROT = {"kind": "rotation", "joint": "O", "rate": 10.0}

CASES = [
    # model
    S("model-missing", (("model", DEL),), "model"),
    S("model-two-sources", (("model.file", "x.h5"),), "model.file"),
    S("model-beam-unknown", (("model.beam", "suspension-bridge"),), "model.beam"),
    S("model-method-unknown", (("model.method", "magic"),), "model.method"),
    S("model-modes-zero", (("model.modes", 0),), "model.modes"),
    S("model-modes-string", (("model.modes", "four"),), "model.modes"),
    S("model-modes-float", (("model.modes", 2.5),), "model.modes"),
    S("model-modes-huge", (("model.modes", 10**6),), "modes"),
    S("model-fim-negative", (("model.fixed_interface_modes", -1),),
      "model.fixed_interface_modes"),
    S("model-joints-unknown", (("model.joints", "glue"),), "model.joints"),
    S("model-unknown-key", (("model.colour", "red"),), "model.colour"),
    S("model-file-missing", (("model", {"file": "nope.h5"}),), ("model.file", "nope.h5")),
    S("model-spec-missing", (("model", {"spec": "nope.toml"}),), ("model.spec", "nope.toml")),
    S("model-file-with-method", (("model", {"file": "scene.toml", "method": "cb"}),),
      "model.method"),
    S("model-file-with-modes", (("model", {"file": "scene.toml", "modes": 3}),),
      "model.modes"),
    S("model-not-table", (("model", "beam"),), "model"),
    # loads
    S("loads-not-array", (("loads", 1),), "loads"),
    S("loads-kind-unknown", (("loads.0.kind", "pressure"),), "loads[0].kind"),
    S("loads-at-missing", (("loads.0.at", DEL),), "loads[0].at"),
    S("loads-at-unknown", (("loads.0.at", "node99"),), "node99"),
    S("loads-at-int", (("loads.0.at", 7),), "loads[0].at"),
    S("loads-force-missing", (("loads.0.force", DEL),), "loads[0].force"),
    S("loads-force-nan", (("loads.0.force", [0.0, NAN]),), "loads[0].force"),
    S("loads-force-inf", (("loads.0.force", [INF, 0.0]),), "loads[0].force"),
    S("loads-force-string", (("loads.0.force", "down"),), "loads[0].force"),
    S("loads-force-strings", (("loads.0.force", ["a", "b"]),), "loads[0].force"),
    S("loads-force-four", (("loads.0.force", [0.0, 1.0, 2.0, 3.0]),), "loads[0].force"),
    S("loads-force-3d-on-2d", (("loads.0.force", [0.0, 1.0, 2.0]),), ("force", "loads[0]")),
    S("loads-force-1e308", (("loads.0.force", [0.0, 1e308]),), ("integrate", "outputs"),
      code=3),
    S("loads-moment-two", (("loads.0.moment", [1.0, 2.0]),), "loads[0].moment"),
    S("loads-profile-unknown", (("loads.0.profile", "sawtooth"),), "loads[0].profile"),
    S("loads-ramp-no-duration", (("loads.0.profile", "ramp"),), "loads[0].duration"),
    S("loads-harmonic-no-frequency", (("loads.0.profile", "harmonic"),),
      "loads[0].frequency_hz"),
    S("loads-harmonic-frequency-nan", (("loads.0.profile", "harmonic"),
                                       ("loads.0.frequency_hz", NAN)), "loads[0].frequency_hz"),
    S("loads-table-decreasing", (("loads.0.profile", "table"),
                                 ("loads.0.table", [[0.0, 1.0], [0.0, 2.0]])), "loads[0].table"),
    S("loads-table-one-pair", (("loads.0.profile", "table"), ("loads.0.table", [[0.0, 1.0]])),
      "loads[0].table"),
    S("loads-start-negative", (("loads.0.start", -1.0),), "loads[0].start"),
    # unit strings (fxcb.tomlread.SI_UNITS): the wrong dimension, an unknown unit, none
    S("loads-table-time-in-rpm", (("loads.0.profile", "table"),
                                  ("loads.0.table", [["0 ms", 0.0], ["1 rpm", 1.0]])),
      ("loads[0].table[1][0]", "rpm")),
    S("loads-force-in-mm", (("loads.0.force", [0.0, "10 mm"]),), ("loads[0].force", "mm")),
    S("time-end-unknown-unit", (("time.end", "1 fortnight"),), ("time.end", "fortnight")),
    S("motion-rate-table-rate-in-ms", (("motion", {"kind": "rotation", "joint": "O",
                                                   "rate_profile": "table",
                                                   "rate_table": [[0.0, 0.0],
                                                                  ["1 ms", "10 ms"]]}),),
      ("motion.rate_table[1][1]", "ms")),
    S("motion-rate-table-no-unit", (("motion", {"kind": "rotation", "joint": "O",
                                                "rate_profile": "table",
                                                "rate_table": [[0.0, 0.0], ["1", 10.0]]}),),
      "motion.rate_table[1][0]"),
    S("loads-unknown-key", (("loads.0.colour", 1),), "loads[0].colour"),
    S("loads-item-not-table", (("loads", [1]),), "loads[0]"),
    S("gravity-twice", (("loads", [{"kind": "gravity", "acceleration": [0.0, -9.81]},
                                   {"kind": "gravity", "acceleration": [0.0, -9.81]}]),),
      "loads[1].kind"),
    S("gravity-no-acceleration", (("loads", [{"kind": "gravity"}]),), "loads[0].acceleration"),
    S("gravity-z-on-2d", (("loads", [{"kind": "gravity", "acceleration": [0.0, 0.0, -9.81]}]),),
      "gravity"),
    S("gravity-four", (("loads", [{"kind": "gravity", "acceleration": [0.0, 0.0, 0.0, 1.0]}]),),
      ("gravity", "acceleration")),
    # damping
    S("damping-ratio-critical", (("damping.modal_ratio", 1.0),), "damping.modal_ratio"),
    S("damping-ratio-negative", (("damping.modal_ratio", -0.1),), "damping.modal_ratio"),
    S("damping-ratio-nan", (("damping.modal_ratio", NAN),), "damping.modal_ratio"),
    S("damping-ratio-string", (("damping.modal_ratio", "3 %"),), "damping.modal_ratio"),
    S("damping-both", (("damping.rayleigh", [1.0, 1e-6]),), "damping.rayleigh"),
    S("damping-rayleigh-negative", (("damping", {"rayleigh": [-1.0, 0.0]}),), "damping.rayleigh"),
    S("damping-rayleigh-three", (("damping", {"rayleigh": [1.0, 0.0, 0.0]}),), "damping.rayleigh"),
    S("damping-unknown-key", (("damping.viscous", 1.0),), "damping.viscous"),
    # motion
    S("motion-kind-unknown", (("motion", {"kind": "teleport"}),), "motion.kind"),
    S("motion-rotation-no-joint", (("motion", {"kind": "rotation", "rate": 1.0}),),
      "motion.joint"),
    S("motion-axis-zero", (("motion", {**ROT, "axis": [0.0, 0.0, 0.0]}),), "motion.axis"),
    S("motion-axis-nan", (("motion", {**ROT, "axis": [0.0, NAN, 1.0]}),), "motion.axis"),
    S("motion-axis-two", (("motion", {**ROT, "axis": [0.0, 1.0]}),), "motion.axis"),
    S("motion-rate-missing", (("motion", {"kind": "rotation", "joint": "O"}),), "motion.rate"),
    S("motion-rate-nan", (("motion", {**ROT, "rate": NAN}),), "motion.rate"),
    S("motion-rate-string", (("motion", {**ROT, "rate": "fast"}),), "motion.rate"),
    S("motion-rate-1e200", (("motion", {**ROT, "rate": 1e200}),), "non-finite", code=3),
    S("motion-ramp-no-time", (("motion", {**ROT, "rate_profile": "ramp"}),),
      "motion.ramp_time"),
    S("motion-rate-profile-unknown", (("motion", {**ROT, "rate_profile": "wobble"}),),
      "motion.rate_profile"),
    S("motion-joint-unknown", (("motion", {**ROT, "joint": "Z"}),), ("motion.joint", "Z")),
    S("motion-joint-output-point", (("motion", {**ROT, "joint": "node7"}),), "motion.joint"),
    S("motion-base-no-acceleration", (("motion", {"kind": "base-acceleration"}),),
      "motion.acceleration"),
    S("motion-base-acceleration-3d", (("motion", {"kind": "base-acceleration",
                                                  "acceleration": [0.0, 1.0, 0.0]}),),
      "motion.acceleration"),
    S("motion-unknown-key", (("motion", {"kind": "fixed", "speed": 1.0}),), "motion.speed"),
    S("motion-interface-forces-rotating", (("motion", ROT), ("output.quantities",
                                                             ["interface_forces"])),
      "output.quantities"),
    S("motion-exact-modal-rotating", (("motion", ROT), ("effects", {"integrator": "exact-modal"})),
      "effects.integrator"),
    # time
    S("time-missing", (("time", DEL),), "time.end"),
    S("time-step-missing", (("time.step", DEL),), "time.step"),
    S("time-end-negative", (("time.end", -1.0),), "time.end"),
    S("time-step-zero", (("time.step", 0.0),), "time.step"),
    S("time-step-longer", (("time.step", 1.0),), "time.step"),
    S("time-not-whole", (("time.step", 3e-4),), "time.step"),
    S("time-end-nan", (("time.end", NAN),), "time.end"),
    S("time-end-inf", (("time.end", INF),), "time.end"),
    S("time-end-string", (("time.end", "one s"),), "time.end"),
    S("time-1e300-steps", (("time.end", 1e300), ("time.step", 1.0)), "time"),
    S("time-step-1e-12", (("time.step", 1e-12),), "time.step"),
    S("time-1e12-steps", (("time.end", 1e9), ("time.step", 1e-3)), "time.step"),
    S("time-unknown-key", (("time.start", 0.0),), "time.start"),
    # output
    S("output-points-string", (("output.points", "node7"),), "output.points"),
    S("output-points-unknown", (("output.points", ["nodeZ"]),), "nodeZ"),
    S("output-quantities-empty", (("output.quantities", []),), "output.quantities"),
    S("output-quantity-unknown", (("output.quantities", ["stress"]),), "output.quantities"),
    S("output-every-zero", (("output.every", 0),), "output.every"),
    S("output-every-float", (("output.every", 1.5),), "output.every"),
    S("output-no-points", (("output.points", []),), "output.points"),
    S("output-unknown-key", (("output.format", "csv"),), "output.format"),
    # effects
    S("effects-switch-maybe", (("effects", {"coriolis": "maybe"}),), "effects.coriolis"),
    S("effects-integrator-unknown", (("effects", {"integrator": "euler"}),),
      "effects.integrator"),
    S("effects-unknown-key", (("effects", {"magic": True}),), "effects.magic"),
    # the file itself
    S("top-unknown-key", (("colour", "red"),), "colour"),
    S("file-empty", (), "model", text=""),
    S("file-malformed", (), "scene.toml", text="[model\nbeam = 1\n"),
    S("file-not-utf8", (), "scene.toml", text=b"name = \"caf\xe9\"\n"),
    S("file-deep", (), "scene.toml", text="a = " + "[" * 3000 + "]" * 3000 + "\n"),
    S("file-binary", (), "scene.toml", text=bytes(range(256))),
]


def _param(s: S):
    marks = [pytest.mark.xfail(strict=True, reason=s.xfail)] if s.xfail else []
    return pytest.param(s, id=s.id, marks=marks)


def test_base_scene_runs(tmp_path):
    (tmp_path / "scene.toml").write_text(dump_toml(BASE))
    r = run_fxcb(["simulate", "scene.toml", "--out", "o", "--json"], tmp_path)
    assert r.returncode == 0, r.stderr
    json.loads((tmp_path / "o" / "summary.json").read_text(),
               parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))


def _limit_memory() -> None:
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (4 * 2**30, 4 * 2**30))


@pytest.mark.parametrize("s", [_param(s) for s in CASES])
def test_scene(s: S, tmp_path):
    if s.text is not None:
        content = s.text if isinstance(s.text, bytes) else s.text.encode()
    else:
        data = copy.deepcopy(BASE)
        for k, v in s.edits:
            _apply(data, k, v)
        content = dump_toml(data).encode()
    (tmp_path / "scene.toml").write_bytes(content)
    before = snapshot(tmp_path)
    r = run_fxcb(["simulate", "scene.toml", "--out", "o", "--cache", "cache"], tmp_path,
                 preexec_fn=_limit_memory)
    check_failure(r, (s.expect,), code=s.code, watched=[tmp_path], before=before)
    assert not (tmp_path / "o").exists()


def test_dev_zero_scene(tmp_path):
    r = run_fxcb(["simulate", "/dev/zero", "--out", "o"], tmp_path, timeout=30)
    check_failure(r, ("/dev/zero",), watched=[tmp_path], before={})
