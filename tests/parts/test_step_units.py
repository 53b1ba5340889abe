"""STEP parts in SI and in mm-t-s (issue 9, defect 9.6): the same box gives the same
body in either unit system.  Runs go through ``python -m fxcb`` in a subprocess."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from runs import reduce_ok

# ----------------------------------------------------------------- 9.6


def _box_step(path: Path, unit: str = "M") -> None:
    import gmsh

    from geometry.common import ensure_session

    ensure_session()
    gmsh.clear()
    gmsh.model.add("box")
    gmsh.model.occ.addBox(0.0, 0.0, 0.0, 0.2, 0.02, 0.03)
    gmsh.model.occ.synchronize()
    gmsh.option.setString("Geometry.OCCTargetUnit", unit)  # the file records metres
    gmsh.write(str(path))
    gmsh.option.setString("Geometry.OCCTargetUnit", "")
    gmsh.clear()


@pytest.mark.slow
def test_step_in_si_and_mm_t_s(tmp_path):
    """9.6: units.system = "mm-t-s" with a STEP file read the geometry in metres (511 868
    Hz instead of 501 Hz).  The same 0.2 × 0.02 × 0.03 m steel box, free-free normal
    modes, in SI and in mm-t-s (lengths ×1e3, E in MPa, ρ in t/mm³): the frequencies
    in Hz agree to 1e-6 (a STEP file is meshed in metres and its nodes scaled to the
    spec's unit, so both runs have the same tetrahedra up to the scale; the unit systems
    are consistent, so only round-off separates them)."""
    step = tmp_path / "box.step"
    _box_step(step)
    common = {"reference": {"conditions": "mean-axis"},
              "reduction": {"method": "normal-modes", "modes": 10}}
    si = {"name": "box", "units": {"system": "SI"},
          "geometry": {"kind": "file", "path": "box.step"},
          "mesh": {"size": 0.1, "order": 2},
          "material": {"youngs_modulus": 2.1e11, "poissons_ratio": 0.3, "density": 7850.0},
          **common}
    mm = {**si, "units": {"system": "mm-t-s"}, "mesh": {"size": 100.0, "order": 2},
          "material": {"youngs_modulus": 2.1e5, "poissons_ratio": 0.3, "density": 7.85e-9}}
    (tmp_path / "si").mkdir()
    (tmp_path / "mm").mkdir()
    step_si = tmp_path / "si" / "box.step"
    step_mm = tmp_path / "mm" / "box.step"
    step_si.write_bytes(step.read_bytes())
    step_mm.write_bytes(step.read_bytes())
    f_si = np.array(reduce_ok(si, tmp_path / "si", "--no-xdmf")["frequencies_hz"])
    f_mm = np.array(reduce_ok(mm, tmp_path / "mm", "--no-xdmf")["frequencies_hz"])
    elastic = slice(6, None)          # six rigid-body modes first (free-free)
    assert f_si[6] > 1000.0           # a 0.2 m steel box bends above 1 kHz
    assert np.allclose(f_mm[elastic], f_si[elastic], rtol=1e-6, atol=0)
    from fxcb import modelio

    m_si = modelio.load(tmp_path / "si" / "out" / "model.h5").inertia["mass"]
    m_mm = modelio.load(tmp_path / "mm" / "out" / "model.h5").inertia["mass"]
    # mass ρ V = 7850 × 0.2 × 0.02 × 0.03 kg = 0.942 kg = 9.42e-4 t
    assert m_si == pytest.approx(0.942, rel=1e-9)
    assert m_mm == pytest.approx(0.942e-3, rel=1e-9)
