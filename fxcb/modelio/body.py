"""The reduced flexible body as it is stored: one frozen object, replicated, in a
partition-independent order (no process-local rows, no solver handles).
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from fxcb.arrays import AnyArray, FloatArray, IndexArray
from fxcb.reduce.residual import Completeness
from fxcb.vocabulary import UNITS

__all__ = ["READABLE_VERSIONS", "SCHEMA_VERSION", "UNITS", "Completeness", "FlexibleBody"]

#: Version written.  2 adds the optional stress shapes and the static completeness;
#: 3 the optional strain shapes and the node sets of the mesh's surface groups; 4 the
#: optional node sets of the spec's zones (``[zones.NAME]``).  Files of versions 1 to 3
#: (without them) still load.
SCHEMA_VERSION = 4
READABLE_VERSIONS = (1, 2, 3, 4)


@dataclass(frozen=True)
class FlexibleBody:
    """A reduced flexible-body model, q = Φ p.

    Shapes use r generalized coordinates, n_if interfaces with nd DOFs each (3 in 2D,
    6 in 3D), p output points and N mesh nodes.

    Attributes:
        schema_version: file format version (:data:`SCHEMA_VERSION`).
        name: component name.
        method: reduction method.
        units: unit system, {'length': 'm', …}.
        gdim: 2 or 3.
        stiffness: reduced K̄ = Φᵀ K Φ (r × r) [force/length].
        mass: reduced M̄ = Φᵀ M Φ (r × r) [mass].
        frequencies_hz: (r,) natural frequencies of the reduced model.
        coordinate_labels: (r,) names of the generalized coordinates.
        interface_names: (n_if,) names.
        interface_positions: (n_if, gdim) node positions [length].
        interface_couplings: (n_if,) 'rigid' | 'averaging'.
        interface_dof_labels: (n_if·nd,) 'O.ux', …
        interface_basis: (n_if·nd, r) rows of Φ at the interface-node DOFs.
        reference_conditions: the imposed conditions ('O.ux', …) or ('mean-axis',).
        output_points: (p, gdim) [length].
        point_basis: (p, gdim, r) Φ interpolated at the output points.
        node_coordinates: (N, gdim) mesh nodes (DOF points), sorted by (x, y, z).
        node_basis: (N, gdim, r) the full mode shapes at those nodes.
        cell_type: 'triangle' or 'tetrahedron'.
        cells: (n_cells, nodes per cell) node indices, XDMF/VTK node order
            (vertices, then edge midpoints for P2).
        inertia: FFR invariants: 'mass', 'centre_of_mass', 'inertia',
            'modal_translation', 'modal_rotation', 'modal_products', 'position_modal'
            (see :class:`fxcb.pipeline.component.Invariants`).
        verification: figures of each eigen solve (stage → measures).
        provenance: spec, mesh statistics, element order, solver settings, software
            versions and timings (JSON-compatible).
        geometric_stiffness: optional (empty in files without it) projected geometric
            stiffness K̄_G (r × r) of unit body-force prestress states, keys
            'rotation_ab' (body force per unit mass E_ab x) and 'acceleration_d'
            (e_d) [N/m per (rad/s)², resp. per m/s²]; see :mod:`fxcb.modelio.prestress`.
        interface_surfaces: optional (empty in older files): per interface name,
            'nodes' (n_s,) indices into ``node_coordinates`` of its surface and
            'weights' (n_s,) the coupling's nodal weights, Σ w = 1 and
            Σ w_s x_s = the interface node (:func:`fxcb.constrain.interfaces.centred_weights`).
        damping: optional (empty: none stored) damping of the model, {"kind": "modal",
            "modal_ratios": (r,) ζ per mode} or {"kind": "rayleigh", "rayleigh_alpha":
            α [1/s], "rayleigh_beta": β [s]} for C = α M + β K.
        stress_shapes: optional (N, n_v, r) stress of each generalized coordinate at
            the nodes of ``node_coordinates`` (same order), Voigt components
            ``stress_components`` [stress unit of ``units`` per unit coordinate]; None
            when the model was reduced without ``output.stress``.
        stress_components: the Voigt order of ``stress_shapes`` (3D xx, yy, zz, yz, xz,
            xy; 2D plane stress xx, yy, xy), () without stress shapes.
        static_completeness: reduced against full static compliance at the interface
            DOFs and output points (None in version-1 files and mean-axis models).
        strain_shapes: optional (N, n_e, r) strain of each generalized coordinate at the
            nodes of ``node_coordinates``, tensor components ``strain_components``
            (ε_xy = γ_xy / 2) [1 per unit coordinate]; ε_j = C⁻¹ σ_j of the stored
            stress shapes (:func:`fxcb.durability.stress.compliance`), None without
            stress shapes and in files before version 3.
        strain_components: 3D xx, yy, zz, yz, xz, xy; 2D plane stress xx, yy, zz, xy
            (ε_zz = −ν/(1−ν)(ε_xx + ε_yy)); () without strain shapes.
        surface_groups: optional (empty in files before version 3): the mesh's facet
            physical groups (surfaces in 3D, curves in 2D, cut sections included),
            name → (n_g,) sorted indices into ``node_coordinates`` of the nodes on
            their facets.
        material: with strain shapes, the isotropic material they were formed with,
            {'youngs_modulus': E [stress unit], 'poissons_ratio': ν}; else empty.
        zones: optional (empty without ``[zones]`` and in files before version 4): the
            spec's stress zones, name → (n_z,) sorted indices into
            ``node_coordinates`` (:mod:`fxcb.pipeline.zones`); zone and surface-group
            names never coincide (:meth:`region_nodes` looks up either).
    """

    schema_version: int
    name: str
    method: str
    units: dict[str, str]
    gdim: int
    stiffness: FloatArray
    mass: FloatArray
    frequencies_hz: FloatArray
    coordinate_labels: tuple[str, ...]
    interface_names: tuple[str, ...]
    interface_positions: FloatArray
    interface_couplings: tuple[str, ...]
    interface_dof_labels: tuple[str, ...]
    interface_basis: FloatArray
    reference_conditions: tuple[str, ...]
    output_points: FloatArray
    point_basis: FloatArray
    node_coordinates: FloatArray
    node_basis: FloatArray
    cell_type: str
    cells: IndexArray
    inertia: dict[str, Any] = field(default_factory=dict)
    verification: tuple[dict[str, Any], ...] = ()
    provenance: dict[str, Any] = field(default_factory=dict)
    geometric_stiffness: dict[str, FloatArray] = field(default_factory=dict)
    interface_surfaces: dict[str, dict[str, AnyArray]] = field(default_factory=dict)
    damping: dict[str, Any] = field(default_factory=dict)
    stress_shapes: FloatArray | None = None
    stress_components: tuple[str, ...] = ()
    static_completeness: Completeness | None = None
    strain_shapes: FloatArray | None = None
    strain_components: tuple[str, ...] = ()
    surface_groups: dict[str, IndexArray] = field(default_factory=dict)
    material: dict[str, float] = field(default_factory=dict)
    zones: dict[str, IndexArray] = field(default_factory=dict)

    @property
    def residual_vectors(self) -> int:
        """How many coordinates are residual vectors (static corrections, not modes):
        the top ones of an orthogonal, residual-augmented basis
        (``static_completeness.residual_vectors``; 0 without).
        """
        c = self.static_completeness
        return int(c.residual_vectors) if c is not None else 0

    def coordinate_kinds(self) -> tuple[str, ...]:
        """'mode' or 'residual vector' for each stored frequency (ascending): the
        frequency of a residual vector is the Rayleigh quotient of a static correction,
        not a natural frequency of the part.
        """
        n = len(self.frequencies_hz)
        n_res = min(self.residual_vectors, n)
        return ("mode",) * (n - n_res) + ("residual vector",) * n_res

    @property
    def stress_unit(self) -> str:
        """Unit of the stresses (that of the Young's modulus, e.g. Pa)."""
        return self.units.get("stress", "Pa")

    def stress(self, q: FloatArray, nodes: IndexArray | None = None) -> FloatArray:
        """σ = Σ_j q_j σ_j at the nodes (linear in q; no DOLFINx needed).

        Args:
            q: (r,) one state or (n_steps, r) a history of the generalized coordinates.
            nodes: optional node indices (rows of ``node_coordinates``); default all.

        Returns:
            (N, n_v) or (n_steps, N, n_v) Voigt stresses, order ``stress_components``
            [:attr:`stress_unit`].

        Raises:
            ValueError: the model holds no stress shapes, or q has the wrong length.
        """
        from fxcb.durability.stress import combine

        if self.stress_shapes is None:
            raise ValueError(f"{self.name}: the model holds no stress shapes (reduce it with "
                             "output.stress = true)")
        shapes = self.stress_shapes if nodes is None else self.stress_shapes[np.asarray(nodes)]
        return combine(shapes, q)

    def strain(self, q: FloatArray, nodes: IndexArray | None = None) -> FloatArray:
        """ε = Σ_j q_j ε_j at the nodes (linear in q; no DOLFINx needed).

        Args:
            q: (r,) one state or (n_steps, r) a history of the generalized coordinates.
            nodes: optional node indices (rows of ``node_coordinates``); default all.

        Returns:
            (N, n_e) or (n_steps, N, n_e) strains, tensor components in the order
            ``strain_components`` [-].

        Raises:
            ValueError: the model holds no strain shapes, or q has the wrong length.
        """
        from fxcb.durability.stress import combine

        if self.strain_shapes is None:
            raise ValueError(f"{self.name}: the model holds no strain shapes (reduce it with "
                             "output.stress = true; files before schema version 3 have none)")
        shapes = self.strain_shapes if nodes is None else self.strain_shapes[np.asarray(nodes)]
        return combine(shapes, q)

    def group_nodes(self, name: str) -> IndexArray:
        """Indices into ``node_coordinates`` of the nodes of surface group ``name``.

        Raises:
            KeyError: no such group (the message lists those stored).
        """
        if name not in self.surface_groups:
            have = ", ".join(sorted(self.surface_groups)) or "none (schema version < 3)"
            raise KeyError(f"no surface group {name!r} in {self.name} (stored: {have})")
        return self.surface_groups[name]

    def region_names(self) -> tuple[str, ...]:
        """The names :meth:`region_nodes` knows: the zones, then the surface groups."""
        return tuple(sorted(self.zones)) + tuple(sorted(self.surface_groups))

    def region_nodes(self, name: str) -> IndexArray:
        """Indices into ``node_coordinates`` of zone ``name`` or, when no zone has that
        name, of surface group ``name`` (one name space: a zone never shadows a group).

        Raises:
            KeyError: neither (the message lists the zones and groups stored).
        """
        if name in self.zones:
            return np.asarray(self.zones[name], dtype=np.int64)
        if name in self.surface_groups:
            return np.asarray(self.surface_groups[name], dtype=np.int64)
        raise KeyError(f"no zone or surface group {name!r} in {self.name} (zones: "
                       f"{', '.join(sorted(self.zones)) or 'none'}; groups: "
                       f"{', '.join(sorted(self.surface_groups)) or 'none'})")

    def equals(self, other: FlexibleBody) -> bool:
        """Exact equality of every field (arrays elementwise)."""
        for f in fields(self):
            a, b = getattr(self, f.name), getattr(other, f.name)
            if not _equal(a, b):
                return False
        return True

    def interface_rows(self, name: str) -> FloatArray:
        """Rows of Φ for one interface node (nd × r)."""
        if name not in self.interface_names:
            raise KeyError(f"no interface {name!r} (have {', '.join(self.interface_names)})")
        nd = len(self.interface_dof_labels) // len(self.interface_names)
        j = self.interface_names.index(name)
        return self.interface_basis[j * nd:(j + 1) * nd]


def _equal(a: Any, b: Any) -> bool:
    if isinstance(a, Completeness) or isinstance(b, Completeness):
        return type(a) is type(b) and all(_equal(getattr(a, f.name), getattr(b, f.name))
                                          for f in fields(a))
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(np.asarray(a), np.asarray(b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=False))
    return bool(a == b)
