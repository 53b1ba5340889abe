"""Mode families across the points of a parametric sweep, tracked by the modal
assurance criterion, so that a family keeps its shape when two modes swap order.

The MAC of two mode shapes φ, ψ, fields on a part Ω, is

    MAC(φ, ψ) = (φ, ψ)² / ((φ, φ) (ψ, ψ))    ∈ [0, 1], 1 for parallel shapes,

with the inner product (φ, ψ) = ∫_Ω φ · ψ dΩ, evaluated with nodal volume weights
w_n (each cell's measure shared equally by its nodes): Σ_n w_n φ_n · ψ_n.  The weights
keep a finely meshed region (a bore with many elements) from counting more than its
share of the part; without cells every node weighs the same.

Shapes of two sweep points live on different meshes of different parts, so the shapes
of point j + 1 are taken at the nodes of point j through a correspondence
χ: Ω_j → Ω_{j+1} (at the node of point j + 1 nearest to χ(x) for each node x of
point j).  Two correspondences are tried at each step:

* ``same place``: χ(x) = x.  Right where the part keeps its place and changes
  locally: a pocket, web or flange widened, a boss or a hole resized, a section
  widened inside a fixed frame.  Material that point j has and point j + 1 lacks
  takes the shape of the nearest material left (an O(change) perturbation of the
  MAC).
* ``bounding box``: χ maps the axis-aligned bounding box of point j affinely onto
  that of point j + 1, axis by axis.  Exact for a part that scales per axis
  (a length, width or height of a bar changed); wrong where fixed-size features sit
  in a box that grows.

The correspondence whose optimal assignment has the larger summed MAC is used (a
wrong correspondence lowers the MAC of the shapes that belong together; it does not
raise the MAC of shapes that are orthogonal on both parts).  Families are then
assigned: the modes of point j + 1 are matched one-to-one to the families' modes at
point j by the assignment that maximises the summed MAC (Hungarian algorithm,
``scipy.optimize.linear_sum_assignment``).  Family k starts as mode k of the first
point.

Limits: a change that neither keeps a region in place nor scales with the bounding
box (a feature that moves by a large fraction of its own size between two points, a
rotation of the part, a change of topology that removes the region a mode lives in)
is followed by neither correspondence.  The MAC of each step is reported
(``Families.mac``); a low value (below :data:`LOW_MAC`) means the points are too far
apart for the families to be trusted: sweep with more points.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fxcb.arrays import FloatArray, IndexArray

CORRESPONDENCES = ("same place", "bounding box")
"""The correspondences tried between consecutive points (module docstring)."""

LOW_MAC = 0.8
"""A family's MAC below this between two points: the tracking is not to be trusted."""


def mac_matrix(a: FloatArray, b: FloatArray, weights: FloatArray | None = None
               ) -> FloatArray:
    """MAC of every pair of columns: (r_a × r_b) for shapes a (n × r_a), b (n × r_b),
    in the inner product Σ_i w_i a_i b_i (``weights`` (n,), default 1).
    """
    wb = b if weights is None else weights[:, None] * b
    num = (a.T @ wb) ** 2
    wa = a if weights is None else weights[:, None] * a
    den = np.outer(np.einsum("ij,ij->j", a, wa), np.einsum("ij,ij->j", b, wb))
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)
    return np.asarray(out)


def normalised(xyz: FloatArray) -> FloatArray:
    """Coordinates (N, d) mapped into their bounding box, [0, 1] per axis."""
    lo, hi = xyz.min(axis=0), xyz.max(axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    return np.asarray((xyz - lo) / span)


def nodal_weights(xyz: FloatArray, cells: IndexArray | None) -> FloatArray:
    """(N,) volume (area in 2D) weights of the nodes: each simplex's measure, from its
    d + 1 corner nodes (the first ones in VTK order, also for second-order cells),
    shared equally by all its nodes.  Ones without cells.
    """
    n, d = xyz.shape
    if cells is None or len(cells) == 0 or cells.shape[1] < d + 1:
        return np.ones(n)
    corners = xyz[cells[:, : d + 1]]                         # (c, d + 1, d)
    edges = corners[:, 1:] - corners[:, :1]                  # (c, d, d)
    measure = np.abs(np.linalg.det(edges)) / (2.0 if d == 2 else 6.0)
    w = np.zeros(n)
    np.add.at(w, cells.ravel(), np.repeat(measure / cells.shape[1], cells.shape[1]))
    return w if np.any(w > 0) else np.ones(n)


def mapped(xyz_from: FloatArray, xyz_to: FloatArray, how: str) -> FloatArray:
    """The points ``xyz_from`` (N, d) of one part carried onto the other part, whose
    nodes are ``xyz_to``, by the correspondence ``how`` (:data:`CORRESPONDENCES`).
    """
    if how == "same place":
        return xyz_from
    if how == "bounding box":
        lo, hi = xyz_to.min(axis=0), xyz_to.max(axis=0)
        return np.asarray(lo + normalised(xyz_from) * (hi - lo))
    raise ValueError(f"correspondence: {how!r} is not one of {', '.join(CORRESPONDENCES)}")


def resample(xyz_from: FloatArray, basis_from: FloatArray, xyz_to: FloatArray,
             how: str = "bounding box") -> FloatArray:
    """Shapes (N_from, d, r) taken at the node nearest each of ``xyz_to`` carried onto
    the part of ``xyz_from`` by ``how``, flattened to ((N_to · d) × r).
    """
    from scipy.spatial import cKDTree

    _, idx = cKDTree(xyz_from).query(mapped(xyz_to, xyz_from, how))
    picked = basis_from[idx]
    return np.asarray(picked.reshape(-1, picked.shape[-1]))


@dataclass(frozen=True)
class Families:
    """Mode families over the sweep points.

    Attributes:
        modes: (points, families) index of each family's mode at each point (0-based).
        mac: (points, families) MAC of each family's shape against its shape at the
            previous point (1 at the first point).
        correspondence: (points,) the correspondence used to reach each point from
            the previous one ("" at the first point; :data:`CORRESPONDENCES`).
    """

    modes: IndexArray
    mac: FloatArray
    correspondence: tuple[str, ...] = ()

    def values(self, per_point: Sequence[FloatArray]) -> FloatArray:
        """(points, families): ``per_point[j][modes[j, k]]``, e.g. the frequencies."""
        return np.array([np.asarray(v)[self.modes[j]] for j, v in enumerate(per_point)])


def track(coordinates: Sequence[FloatArray], bases: Sequence[FloatArray], count: int,
          cells: Sequence[IndexArray | None] | None = None,
          correspondences: Sequence[str] = CORRESPONDENCES) -> Families:
    """Families of the first ``count`` modes across the points.

    Args:
        coordinates: Per point, the node coordinates (N_j, d).
        bases: Per point, the natural mode shapes at those nodes (N_j, d, r_j),
            r_j ≥ count (modes, not CB coordinates).
        count: Number of families.
        cells: Per point, the cells (n_c, nodes per cell) for the volume weights
            (:func:`nodal_weights`); None: equal weights.
        correspondences: The correspondences tried (default both).

    Returns:
        The family → mode index and MAC tables, and the correspondence of each step.
    """
    from scipy.optimize import linear_sum_assignment

    n = len(bases)
    modes = np.zeros((n, count), dtype=np.int64)
    mac = np.ones((n, count))
    used = [""]
    modes[0] = np.arange(count)
    for j in range(1, n):
        xyz_prev = coordinates[j - 1]
        weights = nodal_weights(xyz_prev, None if cells is None else cells[j - 1])
        w = np.repeat(weights, xyz_prev.shape[1])             # per nodal component
        prev = bases[j - 1].reshape(-1, bases[j - 1].shape[-1])[:, modes[j - 1]]
        best: tuple[float, str, FloatArray, FloatArray, FloatArray] | None = None
        for how in correspondences:
            here = resample(coordinates[j], bases[j], xyz_prev, how)
            m = mac_matrix(prev, here, w)                     # (count, r_j)
            rows, cols = linear_sum_assignment(-m)
            total = float(m[rows, cols].sum())
            if best is None or total > best[0]:
                best = (total, how, m, rows, cols)
        assert best is not None
        _, how, m, rows, cols = best
        modes[j, rows] = cols
        mac[j, rows] = m[rows, cols]
        used.append(how)
    return Families(modes=modes, mac=mac, correspondence=tuple(used))
