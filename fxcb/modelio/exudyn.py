"""Export a reduced model to Exudyn (``ObjectFFRFreducedOrder``), without Exudyn.

Exudyn's ``FEM.ObjectFFRFreducedOrderInterface`` normally computes its data from a
``FEMinterface`` holding the full mass matrix.  Every term it needs is an inertia
invariant that the fxcb model file already stores (consistent mass, M = M_s ⊗ I₃),
so the export writes the interface's own file directly — HDF5 in the layout of
``exudyn.advancedUtilities.SaveDictToHDF5`` (plain h5py, no pickle) — to be read by

    cms = exudyn.FEM.ObjectFFRFreducedOrderInterface()
    cms.LoadFromFile("<stem>.exudyn.hdf5")
    cms.AddObjectFFRFreducedOrder(mbs, ...)

With Ψ (3N × r) the mode shapes at the N mesh nodes, Ψ̃ its node-wise skew
matrices (3N × 3r), x̃ those of the node positions (3N × 3), Φ_t = 1_N ⊗ I₃, and the
invariants S_ab^kl = ∫ρ φ_k,a φ_l,b, P_ab^k = ∫ρ x_a φ_k,b, S_t = ∫ρ Φ,
S_r = ∫ρ x × Φ (``FlexibleBody.inertia``):

    Ψ̃ᵀMΨ   [3k + c, l]        = −ε_cab S_ab^kl
    Ψ̃ᵀMΨ̃   [3k + c, 3l + d]   = δ_cd Σ_a S_aa^kl − S_dc^kl
    Φ_tᵀMΨ  [:, k]             = S_t[:, k]
    Φ_tᵀMΨ̃  [:, 3k:3k+3]       = skew(S_t[:, k])
    x̃ᵀMΨ    [:, k]             = −S_r[:, k]
    x̃ᵀMΨ̃    [c, 3k + d]        = δ_cd Σ_a P_aa^k − P_dc^k
    x̃ᵀMx̃                       = ∫ρ(|x|² I − x xᵀ) (``inertia``),  Mtt = m I₃.

Beside it ``<stem>.exudyn.json`` lists what a multibody model needs to attach joints
and loads: for each interface the mesh nodes of its surface with the coupling's own weights
(recorded in the model file; Σ w_i x_i is the interface node, so that a
``MarkerSuperElementRigid`` sits exactly there), the
axes its reference conditions constrain (Exudyn ``GenericJoint`` order x, y, z,
rx, ry, rz), and for each output point its nearest mesh node.

A model reduced with ``output.stress`` also carries its stress modes as the
interface's ``postProcessingModes`` (:func:`post_processing_modes`), so that Exudyn's
``SensorSuperElement(outputVariableType=StressLocal, meshNodeNumber=k)`` and its
contour plot show the stress Σ_j σ_j q_j at mesh node k, and the strain modes under
``strainModes`` in the same layout (``StrainLocal``).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, cast

import numpy as np

from fxcb.arrays import FloatArray, IndexArray
from fxcb.modelio.body import FlexibleBody
from fxcb.modelio.files import atomic_write_set, bytes_writer, strict_json
from fxcb.vocabulary import NODE_DOFS, point_name

EPS = np.zeros((3, 3, 3))
EPS[0, 1, 2] = EPS[1, 2, 0] = EPS[2, 0, 1] = 1.0
EPS[0, 2, 1] = EPS[2, 1, 0] = EPS[1, 0, 2] = -1.0
RIGID_FOLLOW_RTOL = 1e-8
EXUDYN_VOIGT = ("xx", "yy", "zz", "yz", "xz", "xy")   # Exudyn's stress/strain order
AXES6 = NODE_DOFS[3]          # x y z rx ry rz: the joint-axes order of the manifest


def _skew(v: FloatArray) -> FloatArray:
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def cms_terms(body: FlexibleBody) -> dict[str, Any]:
    """The ObjectFFRFreducedOrderInterface dictionary of a 3D body (module docstring)."""
    if body.gdim != 3:
        raise ValueError(f"{body.name}: Exudyn's ObjectFFRFreducedOrder is spatial; export a 3D "
                         f"model (this one is {body.gdim}D)")
    inv = body.inertia
    need = ("mass", "centre_of_mass", "inertia", "modal_translation", "modal_rotation",
            "modal_products", "position_modal")
    missing = [k for k in need if k not in inv]
    if missing:
        raise ValueError(f"{body.name}: the model file lacks the inertia invariants "
                         f"{', '.join(missing)}")
    r = body.stiffness.shape[0]
    n_nodes = body.node_coordinates.shape[0]
    s = np.asarray(inv["modal_products"])          # (3, 3, r, r)
    p = np.asarray(inv["position_modal"])          # (3, 3, r)
    s_t = np.asarray(inv["modal_translation"])     # (3, r)
    s_r = np.asarray(inv["modal_rotation"])        # (3, r)
    m = float(inv["mass"])
    chi = np.asarray(inv["centre_of_mass"], float)
    psi_t_psi = -np.einsum("cab,abkl->kcl", EPS, s).reshape(3 * r, r)
    tr_s = np.einsum("aakl->kl", s)
    pp = np.einsum("cd,kl->kcld", np.eye(3), tr_s) - np.transpose(s, (2, 1, 3, 0))
    psi_t_psi_t = pp.reshape(3 * r, 3 * r)
    phit_psi_t = np.hstack([_skew(s_t[:, k]) for k in range(r)])
    tr_p = np.einsum("aak->k", p)
    xp = np.einsum("cd,k->ckd", np.eye(3), tr_p) - np.transpose(p, (1, 2, 0))
    x_psi_t = xp.reshape(3, 3 * r)
    trigs = surface_triangles(body)
    return {
        "modeBasis": body.node_basis.reshape(3 * n_nodes, r),
        "trigList": trigs,
        "postProcessingModes": post_processing_modes(body, "stress"),
        "massMatrixReduced": np.asarray(body.mass, float),
        "stiffnessMatrixReduced": np.asarray(body.stiffness, float),
        "infoList": np.array([r, n_nodes, 3, 4, 7, 7 + r], dtype=np.int64),
        "rigidBodyNodeType": "NodeType.RotationEulerParameters",
        "xRef": body.node_coordinates.reshape(-1).astype(float),
        "inertiaLocal": np.asarray(inv["inertia"], float),
        "Mtt": m * np.eye(3),
        "totalMass": m,
        "chiU": chi,
        "chiUtilde": _skew(chi),
        "mPsiTildePsi": psi_t_psi,
        "mPsiTildePsiTilde": psi_t_psi_t,
        "mPhitTPsi": s_t.copy(),
        "mPhitTPsiTilde": phit_psi_t,
        "mXRefTildePsi": -s_r,
        "mXRefTildePsiTilde": x_psi_t,
        "fileVersion": 1,
        "type": "ObjectFFRFreducedOrderInterface",
        "strainModes": post_processing_modes(body, "strain"),
    }


def post_processing_modes(body: FlexibleBody, kind: str) -> dict[str, Any]:
    """The stress (or strain) modes in the layout of ``ObjectFFRFreducedOrder``'s
    ``outputVariableModeBasis``; {} when the model holds none.

    Exudyn (``FEM.ObjectFFRFreducedOrderInterface.AddObjectFFRFreducedOrder``, and its
    sensor ``SensorSuperElement(outputVariableType=StressLocal, meshNodeNumber=k)``)
    evaluates the stress at mesh node k as σ_k[c] = Σ_j X[k, 6 j + c] q_j, with the
    components c in its order xx, yy, zz, yz, xz, xy.  From fxcb's shapes S (N, n_v, r)
    in the order ``stress_components``: X[k, 6 j + c] = S[k, perm(c), j], the rows in
    the node order of ``node_coordinates`` (that of ``modeBasis`` and ``xRef``).
    Strains are tensor components (ε_yz, not γ_yz), as both in fxcb and in Exudyn's own
    ``ComputePostProcessingModes``.

    Args:
        body: a 3D model.
        kind: "stress" (``OutputVariableType.StressLocal``, stress unit of the model)
            or "strain" (``OutputVariableType.StrainLocal``, [-]).

    Returns:
        {'matrix': X (N, 6 r) float64, 'outputVariableType': 'OutputVariableType.…'}
        or {}.
    """
    if kind == "stress":
        shapes, comps, ovt = body.stress_shapes, body.stress_components, "StressLocal"
    else:
        shapes, comps, ovt = body.strain_shapes, body.strain_components, "StrainLocal"
    if shapes is None:
        return {}
    perm = [list(comps).index(c) for c in EXUDYN_VOIGT]
    s = np.asarray(shapes, dtype=float)[:, perm, :]            # (N, 6, r)
    matrix = np.ascontiguousarray(s.transpose(0, 2, 1)).reshape(s.shape[0], 6 * s.shape[2])
    return {"matrix": matrix, "outputVariableType": f"OutputVariableType.{ovt}"}


def surface_triangles(body: FlexibleBody) -> FloatArray:
    """Boundary triangles (corner nodes) of a tetrahedral mesh, (n_t, 3)."""
    if body.cell_type != "tetrahedron" or body.cells.size == 0:
        return np.zeros((0, 3), dtype=np.int64)
    c = body.cells[:, :4]
    faces = np.vstack([c[:, [0, 2, 1]], c[:, [0, 1, 3]], c[:, [1, 2, 3]], c[:, [0, 3, 2]]])
    key = np.sort(faces, axis=1)
    _, idx, count = np.unique(key, axis=0, return_index=True, return_counts=True)
    return cast(FloatArray, faces[idx[count == 1]].astype(np.int64))


def interface_weights(body: FlexibleBody, name: str) -> tuple[IndexArray, FloatArray]:
    """Mesh nodes of an interface's surface and the weights that put a
    ``MarkerSuperElementRigid`` at the interface node: the coupling's own weights
    recorded in the model file (Σ w_i x_i = x_n), rigid or averaging.  A file written
    before they were recorded gets the nodes of :func:`interface_nodes` and the weights
    nearest to equal ones with that centre (:func:`fxcb.constrain.interfaces.centred_weights`
    is not imported here: the same correction, written out).
    """
    j = body.interface_names.index(name)
    if name in body.interface_surfaces:
        rec = body.interface_surfaces[name]
        return np.asarray(rec["nodes"], dtype=np.int64), np.asarray(rec["weights"], float)
    nodes = interface_nodes(body, name)
    x = body.node_coordinates[nodes]
    w = np.full(nodes.size, 1.0 / nodes.size)
    c = np.vstack([np.ones(nodes.size), x.T])
    target = np.concatenate([[1.0], np.asarray(body.interface_positions[j], float)])
    mu = np.linalg.lstsq((c * w) @ c.T, target - c @ w, rcond=1e-12)[0]
    return nodes, w + w * (c.T @ mu)


def interface_nodes(body: FlexibleBody, name: str) -> IndexArray:
    """Mesh nodes of an interface's surface (see the module docstring)."""
    j = body.interface_names.index(name)
    x_i = np.asarray(body.interface_positions[j], float)
    xyz = body.node_coordinates
    scale = float(np.ptp(xyz, axis=0).max()) or 1.0
    if body.interface_couplings[j] == "rigid":
        rows = body.interface_rows(name)                   # (6, r)
        t, th = rows[:3], rows[3:6]
        d = xyz - x_i                                      # (N, 3)
        pred = t[None, :, :] + np.cross(th.T[None, :, :], d[:, None, :]).transpose(0, 2, 1)
        amp = float(np.abs(body.node_basis).max()) or 1.0
        res = np.abs(body.node_basis - pred).max(axis=(1, 2)) / amp
        nodes = np.flatnonzero(res < RIGID_FOLLOW_RTOL)
    else:
        spec_if = body.provenance.get("spec", {}).get("interfaces", {}).get(name, {})
        at = spec_if.get("at")
        if at is None:
            raise ValueError(f"{body.name}: interface {name} couples by averaging over a physical "
                             "group whose nodes the model file does not record")
        nodes = np.flatnonzero(np.abs(xyz[:, 0] - float(at[0])) < 1e-9 * scale)
    if nodes.size < 3:
        raise ValueError(f"{body.name}: found {nodes.size} surface nodes for interface {name}")
    return nodes


def manifest(body: FlexibleBody, cms_name: str) -> dict[str, Any]:
    """The JSON companion of the export (joints, loads, units)."""
    ifs = {}
    for j, name in enumerate(body.interface_names):
        nodes, weights = interface_weights(body, name)
        axes = [1 if f"{name}.{a}" in body.reference_conditions else 0 for a in AXES6]
        ifs[name] = {"position": body.interface_positions[j].tolist(),
                     "coupling": body.interface_couplings[j],
                     "mesh_nodes": nodes.tolist(),
                     "weights": weights.tolist(),
                     "constrained_axes": axes}
    pts = []
    for i, x in enumerate(body.output_points):
        d = np.linalg.norm(body.node_coordinates - x, axis=1)
        k = int(np.argmin(d))
        pts.append({"name": point_name(i), "position": np.asarray(x).tolist(), "nearest_node": k,
                    "distance": float(d[k])})
    return {
        "format": "fxcb export for Exudyn ObjectFFRFreducedOrder (FEM.ObjectFFRFreducedOrderInterface)",
        "cms_file": cms_name,
        "load_with": "cms = exudyn.FEM.ObjectFFRFreducedOrderInterface(); "
                     f"cms.LoadFromFile('{cms_name}'); cms.AddObjectFFRFreducedOrder(mbs, ...)",
        "model": body.name, "method": body.method, "units": body.units,
        "modes": int(body.stiffness.shape[0]), "frequencies_hz": body.frequencies_hz.tolist(),
        "nodes": int(body.node_coordinates.shape[0]),
        "reference_conditions": list(body.reference_conditions),
        "joint_axes_order": list(AXES6),
        "interfaces": ifs, "points": pts,
        "damping": damping_manifest(body),
        "post_processing": {
            "stress": body.stress_shapes is not None,
            "strain": body.strain_shapes is not None,
            "components": list(EXUDYN_VOIGT),
            "stress_unit": body.stress_unit,
            "note": "postProcessingModes holds the stress modes (OutputVariableType.StressLocal, "
                    "SensorSuperElement(meshNodeNumber=k)); strainModes the strain modes "
                    "(tensor components): set cms.postProcessingModes to them before "
                    "AddObjectFFRFreducedOrder for StrainLocal",
        },
    }


def damping_matrix(body: FlexibleBody) -> FloatArray | None:
    """C̄ (r × r) of the model's stored damping, None when it stores none.

    Rayleigh: C̄ = α M̄ + β K̄.  Modal ratios ζ_j: with the M̄-orthonormal eigenvectors
    V of (K̄, M̄) (Vᵀ M̄ V = I, Vᵀ K̄ V = diag ω²), C̄ = M̄ V diag(2 ζ_j ω_j) Vᵀ M̄, so
    that Vᵀ C̄ V = diag(2 ζ_j ω_j) (rigid-body modes, ω = 0, undamped).
    """
    import scipy.linalg as sla

    d = body.damping
    k, m = np.asarray(body.stiffness, float), np.asarray(body.mass, float)
    if d.get("kind") == "rayleigh":
        return float(d["rayleigh_alpha"]) * m + float(d["rayleigh_beta"]) * k
    if d.get("kind") == "modal":
        lam, v = sla.eigh(0.5 * (k + k.T), 0.5 * (m + m.T))
        omega = np.sqrt(np.clip(lam, 0.0, None))
        zeta = np.asarray(d["modal_ratios"], float)
        return np.asarray(m @ v @ np.diag(2.0 * zeta * omega) @ v.T @ m)
    return None


def damping_manifest(body: FlexibleBody) -> dict[str, Any]:
    """The stored damping for the manifest: kind, its parameters, Exudyn's arguments
    (Rayleigh: ``massProportionalDamping`` α, ``stiffnessProportionalDamping`` β of
    ``AddObjectFFRFreducedOrder``) and the reduced damping matrix C̄ (r × r, for
    ``ObjectFFRFreducedOrder``'s ``dampingMatrixReduced``).
    """
    d = body.damping
    c = damping_matrix(body)
    if c is None:
        return {"kind": "none"}
    out: dict[str, Any] = {"kind": d["kind"], "dampingMatrixReduced": c.tolist()}
    if d["kind"] == "rayleigh":
        out.update(massProportionalDamping=float(d["rayleigh_alpha"]),
                   stiffnessProportionalDamping=float(d["rayleigh_beta"]))
    else:
        out["modal_ratios"] = np.asarray(d["modal_ratios"], float).tolist()
    return out


def _save_dict(group: Any, data: dict[str, Any]) -> None:
    """Exudyn's SaveDictToHDF5 layout: every item carries a 'datatype' attribute."""
    import h5py

    for key, item in data.items():
        if isinstance(item, dict):
            sub = group.create_group(key)
            sub.attrs["datatype"] = "dict"
            _save_dict(sub, item)
        elif isinstance(item, np.ndarray):
            group.create_dataset(key, data=item)
            group[key].attrs["datatype"] = "ndarray"
        elif isinstance(item, str):
            group.create_dataset(key, data=item, dtype=h5py.string_dtype(encoding="utf-8"))
            group[key].attrs["datatype"] = "str"
        elif isinstance(item, (bool, int, float)):
            group.create_dataset(key, data=item)
            group[key].attrs["datatype"] = type(item).__name__
        else:
            raise TypeError(f"exudyn export: cannot store {key} of type {type(item).__name__}")


def export(body: FlexibleBody, out_dir: str | Path, stem: str | None = None) -> tuple[Path, Path]:
    """Write ``<stem>.exudyn.hdf5`` and ``<stem>.exudyn.json`` into ``out_dir``
    (atomically); returns both paths.
    """
    import h5py

    out = Path(out_dir)
    stem = stem or body.name
    terms = cms_terms(body)
    meta = manifest(body, f"{stem}.exudyn.hdf5")

    import io

    buf = io.BytesIO()
    with h5py.File(buf, "w") as f:      # in memory: a full disk is met by a checked write
        _save_dict(f, terms)
    js_text = strict_json(meta, f"{stem}.exudyn.json", indent=2)
    h5, js = atomic_write_set([(out / f"{stem}.exudyn.hdf5", bytes_writer(buf.getvalue())),
                               (out / f"{stem}.exudyn.json", bytes_writer(js_text.encode()))])
    return h5, js
