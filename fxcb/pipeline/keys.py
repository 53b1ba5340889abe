"""The cache keys of the component pipeline: what each cached stage's result depends
on, hashed from the spec (:func:`fxcb.spec.to_dict`), so that a sweep or a study reuses
a mesh, a coupling or a prestress state exactly when nothing it depends on changed.
"""
from __future__ import annotations

from fxcb.pipeline.prechecks import cuts_and_groups, file_faces
from fxcb.spec import ComponentSpec


def mesh_key(spec: ComponentSpec) -> str:
    """Hash of what the mesh and the assembled operators depend on (geometry, mesh,
    material, units and the cut positions of the interfaces).
    """
    import hashlib
    import json

    from fxcb.spec import to_dict

    d = to_dict(spec)
    cuts, _ = cuts_and_groups(spec)
    payload = {k: d.get(k) for k in ("geometry", "mesh", "material", "units")}
    payload["cuts"] = cuts
    payload["face_groups"] = [list(g) for g in file_faces(spec).new_groups]
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()

def coupling_key(spec: ComponentSpec) -> str:
    """Hash of the mesh key plus the interfaces (what T and K̂, M̂ depend on)."""
    import hashlib
    import json

    from fxcb.spec import to_dict

    d = to_dict(spec)
    payload = {"mesh": mesh_key(spec), "interfaces": d.get("interfaces")}
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()

def prestress_key(spec: ComponentSpec) -> str:
    """Hash of what the prestress states depend on: everything of the spec but the
    ``[output]`` table, the name and the load cases (mesh, material, interfaces,
    reference, reduction).
    """
    import hashlib
    import json

    from fxcb.spec import to_dict

    d = to_dict(spec)
    payload = {k: v for k, v in d.items() if k not in ("output", "name", "load_cases",
                                                        "zones")}
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()
