"""The versioned HDF5 reduced-model file (h5py; readable without pickle).

Layout (``schema_version`` = 4; version 3 is the same without ``/zones``, version 2
also without ``/strain`` and ``/surface_groups``, version 1 also without ``/stress`` and
``/static_completeness``; all still load)::

    /                       attrs: schema_version, name, method, gdim, units (JSON)
    /reduced/stiffness      (r, r)     /reduced/mass (r, r)
    /reduced/frequencies_hz (r,)       /reduced/coordinate_labels (r,) str
    /interfaces/names, positions (n_if, gdim), couplings, dof_labels, basis (n_if·nd, r)
    /reference/conditions   (c,) str
    /points/coordinates (p, gdim)      /points/basis (p, gdim, r)
    /modes/node_coordinates (N, gdim)  /modes/node_basis (N, gdim, r)   [gzip]
    /modes/cells (n_cells, k)          attrs cell_type                   [gzip]
    /inertia/<invariant>               arrays, attrs units
    /verification           attr 'json'
    /provenance             attr 'json'
    /interface_surfaces/<name>/nodes, weights (n_s,)  optional: each interface's
                            surface nodes and coupling weights (Σ w x = the node)
    /geometric_stiffness/<state>  (r, r)   optional: K̄_G of unit prestress states
                                  (rotation_ab, acceleration_d; fxcb.assemble.geometric)
    /damping                attrs: kind ("none" | "modal" | "rayleigh"), modal_ratios,
                            rayleigh_alpha [1/s], rayleigh_beta [s]   (optional group)

Every dataset carries an attribute ``unit`` (:func:`dataset_units`; "1" for a pure
number, "none" for names and indices), and the root the attributes
``mode_normalisation``, ``basis_unit`` (the unit [Φ] of a column of Φ),
``inertia_reference_point`` and ``dof_order``, so that the next program needs no
other document.
    /stress/shapes          (N, n_v, r) optional [gzip]: σ_j at /modes/node_coordinates
                            (same node order), attrs unit, components (Voigt order),
                            layout, recovery; σ(q) = Σ_j q_j shapes[:, :, j]
    /static_completeness/   labels (p,), full (p,), reduced (p,), before (p,)
                            compliances, point_nodes; attrs residual_vectors, unit
    /strain/shapes          (N, n_e, r) optional [gzip] (version 3): ε_j at the same
                            nodes, tensor components (3D xx, yy, zz, yz, xz, xy; 2D
                            xx, yy, zz, xy), attrs unit "1 per unit generalized
                            coordinate", components, layout, recovery,
                            youngs_modulus, poissons_ratio; ε(q) = Σ_j q_j shapes[:, :, j]
    /surface_groups/        (version 3, optional) names (g,), offsets (g + 1,),
                            nodes (Σ n_g,): group k's nodes are
                            nodes[offsets[k]:offsets[k + 1]], indices into
                            /modes/node_coordinates (a flat layout: any group name)
    /zones/<NAME>           (version 4, optional) (n_z,) int64 [gzip]: the sorted
                            indices into /modes/node_coordinates of the nodes of zone
                            NAME of the spec's [zones.NAME] (names: letters, digits,
                            '_', '-'), attrs unit "none", selector (the zone's spec table
                            as JSON, lengths in /attrs units), length_unit
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fxcb.arrays import FloatArray
from fxcb.modelio.body import READABLE_VERSIONS, Completeness, FlexibleBody
from fxcb.modelio.files import atomic_write, bytes_writer, strict_json


def _strings(values: tuple[str, ...]) -> FloatArray:
    import h5py

    return np.array(values, dtype=h5py.string_dtype())


def _read_strings(ds: Any) -> tuple[str, ...]:
    return tuple(v.decode() if isinstance(v, bytes) else str(v) for v in ds[()])


@dataclass(frozen=True)
class Filters:
    """The HDF5 filters of the model file's large datasets (mode, stress and strain
    shapes, cells, node sets), chunked as h5py chooses.

    Attributes:
        compression: "gzip" (any HDF5 reads it), "lzf" (faster, h5py only) or None.
        level: the gzip level 1–9 (None: h5py's default 4); unused otherwise.
        shuffle: the byte-shuffle filter before compression (groups the bytes of equal
            significance of the floats: smaller files at the same speed).
    """

    compression: str | None = "gzip"
    level: int | None = None
    shuffle: bool = True

    def kwargs(self) -> dict[str, Any]:
        """The keyword arguments of ``h5py.Group.create_dataset``."""
        if self.compression is None:
            return {}
        out: dict[str, Any] = {"compression": self.compression, "shuffle": self.shuffle}
        if self.compression == "gzip" and self.level is not None:
            out["compression_opts"] = self.level
        return out


#: The filters fxcb writes with.
DEFAULT_FILTERS = Filters()


def write(body: FlexibleBody, path: str | Path, filters: Filters = DEFAULT_FILTERS) -> Path:
    """Write ``body`` atomically to ``path`` (HDF5), its large datasets with ``filters``."""
    target = Path(path)
    return atomic_write(target, bytes_writer(to_bytes(body, filters)))


def check_consistent(body: FlexibleBody) -> None:
    """The shapes the file layout promises: r coordinates in K̄, M̄, the interface,
    point and node bases, at most r frequencies, all finite.

    Raises:
        NumericalFailure: naming the inconsistent or non-finite field.
    """
    from fxcb.errors import NumericalFailure, require_finite

    r = int(np.shape(body.stiffness)[0]) if np.ndim(body.stiffness) == 2 else -1
    shapes = {"reduced/stiffness": np.shape(body.stiffness), "reduced/mass": np.shape(body.mass)}
    for key, shape in shapes.items():
        if shape != (r, r):
            raise NumericalFailure(f"write: {body.name}: {key} has shape {shape}, not ({r}, {r})")
    for key, arr in (("interfaces/basis", body.interface_basis), ("points/basis", body.point_basis),
                     ("modes/node_basis", body.node_basis)):
        a = np.asarray(arr)
        if a.size and a.shape[-1] != r:
            raise NumericalFailure(f"write: {body.name}: {key} has {a.shape[-1]} columns for "
                                   f"{r} coordinates")
    nf = np.size(body.frequencies_hz)
    if not 0 < nf <= r:
        raise NumericalFailure(f"write: {body.name}: {nf} frequencies for {r} coordinates")
    if len(body.coordinate_labels) != r:
        raise NumericalFailure(f"write: {body.name}: {len(body.coordinate_labels)} coordinate "
                               f"labels for {r} coordinates")
    n_nodes = int(np.shape(body.node_coordinates)[0])
    for key, arr3 in (("stress/shapes", body.stress_shapes),
                      ("strain/shapes", body.strain_shapes)):
        if arr3 is not None and (np.ndim(arr3) != 3 or np.shape(arr3)[0] != n_nodes
                                 or np.shape(arr3)[2] != r):
            raise NumericalFailure(f"write: {body.name}: {key} has shape {np.shape(arr3)}, "
                                   f"not ({n_nodes}, components, {r})")
    for what, sets in (("surface group", body.surface_groups), ("zone", body.zones)):
        for key, nodes in sets.items():
            a = np.asarray(nodes)
            if a.ndim != 1 or (a.size and (a.min() < 0 or a.max() >= n_nodes)):
                raise NumericalFailure(f"write: {body.name}: {what} {key!r} indexes nodes "
                                       f"outside 0 … {n_nodes - 1}")
    clash = sorted(set(body.zones) & set(body.surface_groups))
    if clash:
        raise NumericalFailure(f"write: {body.name}: zone {clash[0]!r} has the name of a "
                               "surface group")
    for key, arr in (("reduced/stiffness", body.stiffness), ("reduced/mass", body.mass),
                     ("reduced/frequencies_hz", body.frequencies_hz),
                     ("interfaces/basis", body.interface_basis),
                     ("points/basis", body.point_basis), ("modes/node_basis", body.node_basis),
                     ("modes/node_coordinates", body.node_coordinates)):
        require_finite(arr, f"write: {body.name}: {key}")


def to_bytes(body: FlexibleBody, filters: Filters = DEFAULT_FILTERS) -> bytes:
    """The model file's bytes, built in memory (so that a full disk is met by one plain
    write that fxcb checks, not inside the HDF5 library).
    """
    import io

    import h5py

    check_consistent(body)
    buf = io.BytesIO()
    with h5py.File(buf, "w") as f:
        f.attrs["schema_version"] = body.schema_version
        f.attrs["format"] = "fxcb reduced flexible body"
        f.attrs["name"] = body.name
        f.attrs["method"] = body.method
        f.attrs["gdim"] = body.gdim
        f.attrs["units"] = json.dumps(body.units)
        g = f.create_group("reduced")
        g["stiffness"] = body.stiffness
        g["mass"] = body.mass
        g["frequencies_hz"] = body.frequencies_hz
        g["coordinate_labels"] = _strings(body.coordinate_labels)
        g = f.create_group("interfaces")
        g["names"] = _strings(body.interface_names)
        g["positions"] = body.interface_positions
        g["couplings"] = _strings(body.interface_couplings)
        g["dof_labels"] = _strings(body.interface_dof_labels)
        g["basis"] = body.interface_basis
        f.create_group("reference")["conditions"] = _strings(body.reference_conditions)
        g = f.create_group("points")
        g["coordinates"] = body.output_points
        g["basis"] = body.point_basis
        g = f.create_group("modes")
        g.create_dataset("node_coordinates", data=body.node_coordinates, **filters.kwargs())
        g.create_dataset("node_basis", data=body.node_basis, **filters.kwargs())
        g.create_dataset("cells", data=body.cells, **filters.kwargs())
        g["cells"].attrs["cell_type"] = body.cell_type
        g = f.create_group("inertia")
        for key, value in body.inertia.items():
            g[key] = np.asarray(value)
        f.create_group("verification").attrs["json"] = strict_json(list(body.verification),
                                                                "write: verification")
        f.create_group("provenance").attrs["json"] = strict_json(body.provenance, "write: provenance")
        if body.interface_surfaces:
            g = f.create_group("interface_surfaces")
            for key, value in body.interface_surfaces.items():
                h = g.create_group(key)
                h["nodes"] = np.asarray(value["nodes"], dtype=np.int64)
                h["weights"] = np.asarray(value["weights"], dtype=float)
        if body.geometric_stiffness:
            g = f.create_group("geometric_stiffness")
            g.attrs["units"] = "force/length per (rad/s)^2 (rotation_*) or per " \
                               "length/s^2 (acceleration_*)"
            for key, value in body.geometric_stiffness.items():
                g[key] = np.asarray(value)
        if body.damping:
            g = f.create_group("damping")
            for key, value in body.damping.items():
                g.attrs[key] = value
        _write_durability(f, body, filters)
        _annotate(f, body)
    return buf.getvalue()


def load(path: str | Path) -> FlexibleBody:
    """Read a reduced-model file written by :func:`write`.

    Raises:
        ValueError: not an fxcb file, or a schema version this fxcb cannot read.
    """
    import h5py

    from fxcb.modelio.files import settled

    p = Path(path)
    src = settled(p)          # a set interrupted after its commit point is completed first
    if not src.is_file():
        raise FileNotFoundError(f"{p}: no such model file")
    try:
        f = h5py.File(src, "r")
    except (OSError, ValueError) as exc:
        raise ValueError(f"{p}: not an HDF5 file ({_first_line(exc)})") from None
    try:
        with f:
            body = _read(f, p)
    except (KeyError, OSError, TypeError, AttributeError, IndexError, RuntimeError,
            json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{p}: not a complete fxcb model file ({_first_line(exc)})") from None
    from fxcb.errors import NumericalFailure

    try:
        check_consistent(body)
    except NumericalFailure as exc:
        raise ValueError(f"{p}: inconsistent model file ({str(exc).split(': ', 2)[-1]})") from None
    return body


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0][:200] if text else type(exc).__name__


def _read(f: Any, p: Path) -> FlexibleBody:
    version = f.attrs.get("schema_version", -1)
    try:
        version = int(version)
    except (TypeError, ValueError):
        raise ValueError(f"{p}: schema_version {version!r} is not an integer") from None
    if version not in READABLE_VERSIONS:
        raise ValueError(f"{p}: schema_version {version} is not supported "
                         f"(this fxcb reads {', '.join(map(str, READABLE_VERSIONS))})")
    inertia = {}
    for key in f["inertia"]:
        v = f["inertia"][key][()]
        inertia[key] = float(v) if np.ndim(v) == 0 else np.asarray(v)
    return FlexibleBody(
        schema_version=version,
        name=str(f.attrs["name"]),
        method=str(f.attrs["method"]),
        units=json.loads(f.attrs["units"]),
        gdim=int(f.attrs["gdim"]),
        stiffness=f["reduced/stiffness"][()],
        mass=f["reduced/mass"][()],
        frequencies_hz=f["reduced/frequencies_hz"][()],
        coordinate_labels=_read_strings(f["reduced/coordinate_labels"]),
        interface_names=_read_strings(f["interfaces/names"]),
        interface_positions=f["interfaces/positions"][()],
        interface_couplings=_read_strings(f["interfaces/couplings"]),
        interface_dof_labels=_read_strings(f["interfaces/dof_labels"]),
        interface_basis=f["interfaces/basis"][()],
        reference_conditions=_read_strings(f["reference/conditions"]),
        output_points=f["points/coordinates"][()],
        point_basis=f["points/basis"][()],
        node_coordinates=f["modes/node_coordinates"][()],
        node_basis=f["modes/node_basis"][()],
        cell_type=str(f["modes/cells"].attrs["cell_type"]),
        cells=f["modes/cells"][()],
        inertia=inertia,
        verification=tuple(json.loads(f["verification"].attrs["json"])),
        provenance=json.loads(f["provenance"].attrs["json"]),
        geometric_stiffness={k: f["geometric_stiffness"][k][()]
                             for k in f["geometric_stiffness"]}
        if "geometric_stiffness" in f else {},
        interface_surfaces={k: {"nodes": f["interface_surfaces"][k]["nodes"][()],
                                "weights": f["interface_surfaces"][k]["weights"][()]}
                            for k in f["interface_surfaces"]}
        if "interface_surfaces" in f else {},
        damping={k: _attr(v) for k, v in f["damping"].attrs.items()}
        if "damping" in f else {},
        **_read_durability(f),
    )


def _attr(v: Any) -> Any:
    """An HDF5 attribute as a plain Python value (str, float or a float array)."""
    if isinstance(v, bytes):
        return v.decode()
    if isinstance(v, np.ndarray):
        return np.asarray(v, float)
    if isinstance(v, np.generic):
        return v.item()
    return v


def basis_unit(body: FlexibleBody) -> str:
    """The unit [Φ] of a column of Φ: 1/mass^0.5 for M-orthonormal modes; for plain
    Craig–Bampton, 1 for the constraint-mode columns (unit interface motion) and
    1/mass^0.5 for the fixed-interface modes.
    """
    mass = body.units.get("mass", "kg")
    if body.method == "cb":
        return f"1 (constraint modes: unit interface motion), 1/{mass}^0.5 (fixed-interface modes)"
    return f"1/{mass}^0.5"


def dataset_units(body: FlexibleBody) -> dict[str, str]:
    """Dataset path → its unit, in the body's unit system."""
    u = body.units
    length, mass, force = u.get("length", "m"), u.get("mass", "kg"), u.get("force", "N")
    phi = "[Φ]"
    return {
        "reduced/stiffness": f"{force}/{length} · {phi}^2 (1/s^2 for M-orthonormal modes)",
        "reduced/mass": f"{mass} · {phi}^2 (1 for M-orthonormal modes)",
        "reduced/frequencies_hz": "Hz",
        "reduced/coordinate_labels": "none",
        "interfaces/names": "none", "interfaces/couplings": "none",
        "interfaces/dof_labels": "none",
        "interfaces/positions": length,
        "interfaces/basis": f"{length} · {phi} (translations), rad · {phi} per {length} of "
                            "modal coordinate (rotations)",
        "reference/conditions": "none",
        "points/coordinates": length,
        "points/basis": f"{length} · {phi}",
        "modes/node_coordinates": length,
        "modes/node_basis": f"{length} · {phi}",
        "modes/cells": "none",
        "inertia/mass": mass,
        "inertia/centre_of_mass": length,
        "inertia/inertia": f"{mass}·{length}^2",
        "inertia/modal_translation": f"{mass}·{length} · {phi}",
        "inertia/modal_rotation": f"{mass}·{length}^2 · {phi}",
        "inertia/modal_products": f"{mass}·{length}^2 · {phi}^2",
        "inertia/position_modal": f"{mass}·{length}^2 · {phi}",
        "static_completeness/labels": "none",
        **{f"static_completeness/{k}": f"{length}/{force} (translations), "
                                       f"rad/({force}·{length}) (rotations)"
           for k in ("full", "reduced", "before")},
        "static_completeness/point_nodes": length,
        "surface_groups/names": "none", "surface_groups/offsets": "none",
        "surface_groups/nodes": "none",
        **{f"zones/{k}": "none" for k in body.zones},
        **{f"geometric_stiffness/{k}":
           f"{force}/{length} · {phi}^2 per (rad/s)^2" if k.startswith("rotation")
           else f"{force}/{length} · {phi}^2 per {length}/s^2"
           for k in body.geometric_stiffness},
    }


def _annotate(f: Any, body: FlexibleBody) -> None:
    """The ``unit`` of every dataset and the root attributes of the module docstring."""
    import h5py

    units = dataset_units(body)

    def visit(name: str, obj: Any) -> None:
        # a dataset written with its own unit (stress shapes) keeps it
        if isinstance(obj, h5py.Dataset) and "unit" not in obj.attrs:
            obj.attrs["unit"] = units.get(name, "1")

    f.visititems(visit)
    if body.method == "cb":
        norm = ("Craig-Bampton (paper Eqs. 16-25): constraint modes of unit interface "
                "motion, fixed-interface modes M-orthonormal (phi^T M phi = 1); the "
                "coordinates are not M-orthonormal (reduced/mass is full)")
    else:
        norm = ("M-orthonormal: Phi^T M Phi = I, Phi^T K Phi = diag(omega^2); each mode "
                "signed so that its largest nodal component is positive")
    f.attrs["mode_normalisation"] = norm
    f.attrs["basis_unit"] = basis_unit(body)
    f.attrs["inertia_reference_point"] = (
        "the origin of the model's coordinates (the body frame), [0, 0, 0] "
        f"{body.units.get('length', 'm')}: inertia/inertia is about it, not about the "
        "centre of mass")
    dofs = "ux, uy, uz, rx, ry, rz" if body.gdim == 3 else "ux, uy, rz"
    f.attrs["dof_order"] = (
        f"modes/node_basis and points/basis: (node, component x, y{', z' if body.gdim == 3 else ''}, "
        f"mode); interfaces/basis: rows interface by interface, each {dofs} "
        "(interfaces/dof_labels), columns the coordinates (reduced/coordinate_labels); "
        "nodes sorted by (x, y, z)")


def _write_durability(f: Any, body: FlexibleBody, filters: Filters) -> None:
    """The groups of versions 2 to 4: stress and strain shapes, static completeness,
    surface groups, zones (each when present).
    """
    if body.stress_shapes is not None:
        g = f.create_group("stress")
        ds = g.create_dataset("shapes", data=body.stress_shapes, **filters.kwargs())
        ds.attrs["unit"] = f"{body.stress_unit} per unit generalized coordinate"
        ds.attrs["components"] = ",".join(body.stress_components)
        ds.attrs["layout"] = ("(node, component, coordinate): nodes as /modes/node_coordinates, "
                              "Voigt components in the order of 'components' (tensor "
                              "shear components), one column per generalized coordinate; "
                              "sigma(q) = sum_j q_j shapes[:, :, j]")
        ds.attrs["recovery"] = "L2 projection onto the displacement space's Lagrange nodes"
    if body.strain_shapes is not None:
        g = f.create_group("strain")
        ds = g.create_dataset("shapes", data=body.strain_shapes, **filters.kwargs())
        ds.attrs["unit"] = "1 per unit generalized coordinate"
        ds.attrs["components"] = ",".join(body.strain_components)
        ds.attrs["layout"] = ("(node, component, coordinate): nodes as /modes/node_coordinates, "
                              "tensor components in the order of 'components' (eps_xy = "
                              "gamma_xy / 2; in 2D plane stress zz is the out-of-plane "
                              "-nu/(1-nu) (eps_xx + eps_yy)), one column per generalized "
                              "coordinate; eps(q) = sum_j q_j shapes[:, :, j]")
        ds.attrs["recovery"] = ("the isotropic compliance C^-1 applied to /stress/shapes at "
                                "each node, equal to the L2 projection of the element strains "
                                "(one homogeneous material)")
        for key in ("youngs_modulus", "poissons_ratio"):
            if key in body.material:
                ds.attrs[key] = float(body.material[key])
        if "youngs_modulus" in body.material:
            ds.attrs["youngs_modulus_unit"] = body.stress_unit
    if body.surface_groups:
        g = f.create_group("surface_groups")
        names = sorted(body.surface_groups)
        sizes = [np.asarray(body.surface_groups[k]).size for k in names]
        g["names"] = _strings(tuple(names))
        g["offsets"] = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        g.create_dataset("nodes", **filters.kwargs(), data=np.concatenate(
            [np.asarray(body.surface_groups[k], dtype=np.int64) for k in names]))
        g.attrs["definition"] = ("the mesh nodes on the facets of each facet physical group "
                                 "(surfaces in 3D, curves in 2D, cut sections included), "
                                 "indices into /modes/node_coordinates")
    if body.zones:
        g = f.create_group("zones")
        g.attrs["definition"] = ("the mesh nodes of each [zones.NAME] of the spec, indices "
                                 "into /modes/node_coordinates (sorted)")
        selectors = body.provenance.get("spec", {}).get("zones", {})
        for name in sorted(body.zones):
            ds = g.create_dataset(name, data=np.asarray(body.zones[name], dtype=np.int64),
                                  **filters.kwargs())
            ds.attrs["selector"] = json.dumps(selectors.get(name, {}), sort_keys=True,
                                           allow_nan=False)
            ds.attrs["length_unit"] = body.units.get("length", "m")
    c = body.static_completeness
    if c is not None:
        g = f.create_group("static_completeness")
        g["labels"] = _strings(c.labels)
        for key in ("full", "reduced", "before"):
            g[key] = getattr(c, key)
        g["point_nodes"] = c.point_nodes
        g.attrs["residual_vectors"] = c.residual_vectors
        length, force = body.units.get("length", "m"), body.units.get("force", "N")
        g.attrs["unit"] = f"{length}/{force} (translations), rad/({force} {length}) (rotations)"
        g.attrs["definition"] = ("compliance f^T K^-1 f of a unit load at each interface DOF "
                                 "and output-point node, supports = reference conditions; "
                                 "'reduced' with the stored basis, 'before' without its "
                                 "residual vectors")


def _read_durability(f: Any) -> dict[str, Any]:
    out: dict[str, Any] = {}
    if "stress" in f:
        ds = f["stress/shapes"]
        out["stress_shapes"] = ds[()]
        out["stress_components"] = tuple(str(ds.attrs["components"]).split(","))
    if "strain" in f:
        ds = f["strain/shapes"]
        out["strain_shapes"] = ds[()]
        out["strain_components"] = tuple(str(ds.attrs["components"]).split(","))
        out["material"] = {k: float(ds.attrs[k]) for k in ("youngs_modulus", "poissons_ratio")
                           if k in ds.attrs}
    if "surface_groups" in f:
        g = f["surface_groups"]
        off, nodes = g["offsets"][()], g["nodes"][()]
        names = _read_strings(g["names"])
        if off.shape != (len(names) + 1,) or off[0] != 0 or np.any(np.diff(off) < 0) \
                or off[-1] != nodes.size:
            raise KeyError("surface_groups/offsets do not match names and nodes")
        out["surface_groups"] = {k: nodes[off[i]:off[i + 1]] for i, k in enumerate(names)}
    if "zones" in f:
        out["zones"] = {k: np.asarray(f["zones"][k][()], dtype=np.int64) for k in f["zones"]}
    if "static_completeness" in f:
        g = f["static_completeness"]
        out["static_completeness"] = Completeness(
            labels=_read_strings(g["labels"]), full=g["full"][()], reduced=g["reduced"][()],
            before=g["before"][()], residual_vectors=int(g.attrs["residual_vectors"]),
            point_nodes=g["point_nodes"][()])
    return out
