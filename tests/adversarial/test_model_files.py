"""Model files given to ``fxcb simulate`` (``model.file``) and ``fxcb export``:
truncated, empty, not HDF5, a directory, a wrong or missing schema version, each
required dataset missing, inconsistent shapes and non-finite values.  Each must exit 2
with one line naming the file, and write nothing.  The good file is the 3D rod
(extended_rod3d, 6 mm P1; 3D so that it can be exported), reduced once per module."""
from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from adversarial.helpers import check_failure, dump_toml, example, run_fxcb, snapshot


@pytest.fixture(scope="module")
def good_model(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("good")
    spec = example("extended_rod3d.toml", mesh__size=6e-3, mesh__order=1)
    spec["reduction"]["fixed_interface_modes"] = 8
    spec["reduction"]["modes"] = 6
    (d / "spec.toml").write_text(dump_toml(spec))
    r = run_fxcb(["reduce", "spec.toml", "--out", "model.h5", "--no-xdmf"], d)
    assert r.returncode == 0, r.stderr
    return d / "model.h5"


def _h5(edit: Callable) -> Callable[[Path], None]:
    def apply(p: Path) -> None:
        import h5py

        with h5py.File(p, "r+") as f:
            edit(f)
    return apply


def _del(name: str) -> Callable[[Path], None]:
    return _h5(lambda f: f.__delitem__(name))


def _replace(name: str, value) -> Callable[[Path], None]:
    def edit(f) -> None:
        del f[name]
        f[name] = value
    return _h5(edit)


def _attr(name: str, value) -> Callable[[Path], None]:
    def edit(f) -> None:
        if value is None:
            del f.attrs[name]
        else:
            f.attrs[name] = value
    return _h5(edit)


def _truncate(fraction: float) -> Callable[[Path], None]:
    def apply(p: Path) -> None:
        data = p.read_bytes()
        p.write_bytes(data[: int(len(data) * fraction)])
    return apply


def _write(content: bytes) -> Callable[[Path], None]:
    return lambda p: p.write_bytes(content)  # type: ignore[return-value]  # the byte count is dropped


def _nan_in(name: str) -> Callable[[Path], None]:
    def edit(f) -> None:
        a = f[name][()].astype(float)
        a.flat[0] = np.nan
        del f[name]
        f[name] = a
    return _h5(edit)


MUTATIONS: dict[str, Callable[[Path], None]] = {
    "truncated-half": _truncate(0.5),
    "truncated-header": _truncate(0.01),
    "empty": _write(b""),
    "text": _write(b"not a model\n"),
    "zeros": _write(bytes(4096)),
    "hdf5-empty": lambda p: (p.unlink(), __import__("h5py").File(p, "w").close()),  # type: ignore[dict-item,func-returns-value]  # a side effect inside a lambda
    "schema-99": _attr("schema_version", 99),
    "schema-missing": _attr("schema_version", None),
    "schema-string": _attr("schema_version", "one"),
    "name-missing": _attr("name", None),
    "units-not-json": _attr("units", "{not json"),
    "gdim-missing": _attr("gdim", None),
    "no-stiffness": _del("reduced/stiffness"),
    "no-mass": _del("reduced/mass"),
    "no-frequencies": _del("reduced/frequencies_hz"),
    "no-labels": _del("reduced/coordinate_labels"),
    "no-interfaces": _del("interfaces"),
    "no-interface-basis": _del("interfaces/basis"),
    "no-points": _del("points"),
    "no-modes": _del("modes"),
    "no-node-basis": _del("modes/node_basis"),
    "no-cells": _del("modes/cells"),
    "no-inertia": _del("inertia"),
    "no-verification": _del("verification"),
    "no-provenance": _del("provenance"),
    "stiffness-wrong-shape": _replace("reduced/stiffness", np.eye(3)),
    "mass-wrong-shape": _replace("reduced/mass", np.eye(2)),
    "frequencies-too-many": _replace("reduced/frequencies_hz", np.arange(1000.0)),
    "stiffness-nan": _nan_in("reduced/stiffness"),
    "mass-nan": _nan_in("reduced/mass"),
    "basis-nan": _nan_in("interfaces/basis"),
    "frequencies-nan": _nan_in("reduced/frequencies_hz"),
    "verification-not-json": _h5(lambda f: f["verification"].attrs.__setitem__("json", "[")),
}


@pytest.mark.parametrize("command", ["simulate", "export"])
@pytest.mark.parametrize("mutation", sorted(MUTATIONS))
def test_bad_model_file(mutation, command, good_model, tmp_path):
    model = tmp_path / "model.h5"
    shutil.copyfile(good_model, model)
    MUTATIONS[mutation](model)
    if command == "simulate":
        scene = {"name": "m", "model": {"file": "model.h5"}, "time": {"end": 1e-3, "step": 1e-4},
                 "output": {"points": ["A"], "quantities": ["displacement"]}}
        (tmp_path / "scene.toml").write_text(dump_toml(scene))
        args = ["simulate", "scene.toml", "--out", "o"]
    else:
        args = ["export", "model.h5", "--to", "exudyn", "--out", "o"]
    before = snapshot(tmp_path)
    r = run_fxcb(args, tmp_path)
    check_failure(r, ("model.h5",), watched=[tmp_path], before=before)
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


@pytest.mark.parametrize("command", ["simulate", "export"])
def test_model_file_is_a_directory(command, tmp_path):
    (tmp_path / "model.h5").mkdir()
    if command == "simulate":
        scene = {"name": "m", "model": {"file": "model.h5"}, "time": {"end": 1e-3, "step": 1e-4},
                 "output": {"points": ["A"], "quantities": ["displacement"]}}
        (tmp_path / "scene.toml").write_text(dump_toml(scene))
        args = ["simulate", "scene.toml", "--out", "o"]
    else:
        args = ["export", "model.h5", "--to", "exudyn", "--out", "o"]
    r = run_fxcb(args, tmp_path)
    check_failure(r, ("model.h5",), watched=[tmp_path], before=snapshot(tmp_path))


def test_good_model_exports(good_model, tmp_path):
    r = run_fxcb(["export", str(good_model), "--to", "exudyn", "--out", "o"], tmp_path)
    assert r.returncode == 0, r.stderr
