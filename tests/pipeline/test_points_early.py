"""An output point inside a part's bounding box but outside its mesh (in a bore of a
.msh part) is refused right after meshing, exit 2 with one line naming
``output.points[j]``, before the interfaces, the reduction or any eigen solve — not
after them.  Reference: the geometry written here (the bore's axis is outside the
material by construction)."""
from __future__ import annotations

import gmsh
import pytest
from adversarial.helpers import dump_toml, error_line, run_fxcb

from geometry.common import ensure_session


def _plate_with_bore(path):
    """A plate 100 × 40 × 8 mm (in m) with a bore of radius 6 mm at x = 50 mm, meshed P1,
    physical groups body, root (x = 0) and tip (x = 0.1)."""
    ensure_session()
    gmsh.clear()
    gmsh.model.add("bored")
    occ = gmsh.model.occ
    plate = occ.addBox(0, 0, 0, 0.1, 0.04, 0.008)
    bore = occ.addCylinder(0.05, 0.02, -0.001, 0, 0, 0.01, 0.006)
    occ.cut([(3, plate)], [(3, bore)])
    occ.synchronize()
    gmsh.model.addPhysicalGroup(3, [t for _, t in gmsh.model.getEntities(3)], 1)
    gmsh.model.setPhysicalName(3, 1, "body")
    for name, x in (("root", 0.0), ("tip", 0.1)):
        faces = gmsh.model.getEntitiesInBoundingBox(x - 1e-6, -1, -1, x + 1e-6, 1, 1, 2)
        tag = gmsh.model.addPhysicalGroup(2, [t for _, t in faces])
        gmsh.model.setPhysicalName(2, tag, name)
    gmsh.option.setNumber("Mesh.MeshSizeMax", 0.008)
    try:
        gmsh.model.mesh.generate(3)
        gmsh.write(str(path))
    finally:
        gmsh.option.setNumber("Mesh.MeshSizeMax", 1e22)
        gmsh.clear()


@pytest.mark.slow
def test_a_point_in_a_bore_of_a_msh_part_is_refused_before_any_solve(tmp_path):
    _plate_with_bore(tmp_path / "bored.msh")
    spec = {
        "name": "bored", "geometry": {"kind": "file", "path": "bored.msh"},
        "mesh": {"size": 0.008, "order": 1},
        "material": {"youngs_modulus": 2.1e11, "poissons_ratio": 0.3, "density": 7850},
        "interfaces": {"root": {"group": "root"}, "tip": {"group": "tip"}},
        "reference": {"conditions": ["root.ux", "root.uy", "root.uz", "root.rx", "root.ry",
                                     "root.rz"]},
        "reduction": {"method": "improved-cb-2", "modes": 4},
        "output": {"file": "out/bored.h5", "xdmf": False, "points": [[0.05, 0.02, 0.004]]},
    }
    (tmp_path / "bored.toml").write_text(dump_toml(spec))
    r = run_fxcb(["reduce", "bored.toml"], cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    line = error_line(r.stderr)
    assert "output.points[0]" in line
    stages = [ln.split("]", 1)[1].strip() for ln in r.stderr.splitlines() if ln.startswith("[fxcb")]
    assert stages == ["mesh"], stages           # refused before assembly and any solve
    assert not (tmp_path / "out" / "bored.h5").exists()
