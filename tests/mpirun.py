"""Running a script under ``mpirun`` from a test, and an example spec with a coarser
mesh for the MPI-against-serial comparisons."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from paths import EXAMPLES


def mpirun(n: int, script: Path, *args: str, timeout: float = 300) -> str:
    exe = shutil.which("mpirun")
    if exe is None:
        pytest.skip("mpirun is not installed")
    cmd = [exe, "-n", str(n)]
    if os.geteuid() == 0:
        cmd.append("--allow-run-as-root")
    cmd += ["--oversubscribe", sys.executable, str(script), *args]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout


def _spec_copy(tmp_path: Path, name: str, size: float, **overrides: object) -> Path:
    """An example spec with a coarser mesh (MPI and serial build the same mesh)."""
    import tomllib

    from fxcb import spec as specmod

    data = tomllib.loads((EXAMPLES / name).read_text())
    data = specmod.with_overrides(data, {"mesh.size": size,
                                         **{k.replace("__", "."): v for k, v in overrides.items()}})
    out = tmp_path / name
    lines = []
    import json as _json

    def emit(prefix: str, table: dict) -> None:
        scalars = {k: v for k, v in table.items() if not isinstance(v, dict)}
        if prefix:
            lines.append(f"[{prefix}]")
        for k, v in scalars.items():
            lines.append(f"{k} = {_json.dumps(v)}")
        for k, v in table.items():
            if isinstance(v, dict):
                emit(f"{prefix}.{k}" if prefix else k, v)

    emit("", data)
    out.write_text("\n".join(lines) + "\n")
    return out
