"""Boundary / interior partition of the elastic coordinates (paper Eq. 16)."""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fxcb.arrays import IndexArray


@dataclass(frozen=True)
class Partition:
    """q_f = [q_bᵀ, q_iᵀ]ᵀ (Eq. 16).

    Attributes:
        n: number of coordinates.
        boundary: (n_b,) sorted boundary indices (interface DOFs), in the order of the
            identity block of Φ_CB.
        interior: (n_i,) the remaining indices, sorted.
        boundary_labels: a name per boundary DOF (e.g. 'O.ux' or 'u1').
    """

    n: int
    boundary: IndexArray
    interior: IndexArray
    boundary_labels: tuple[str, ...]

    @classmethod
    def from_boundary(cls, n: int, boundary: Sequence[int] | IndexArray,
                      labels: Sequence[str] | None = None) -> Partition:
        """The partition with the given boundary indices (and labels); the rest is interior."""
        b = np.asarray(list(boundary), dtype=np.int64)
        if np.unique(b).size != b.size:
            raise ValueError("partition: a boundary DOF is listed twice")
        if b.size and (b.min() < 0 or b.max() >= n):
            raise ValueError(f"partition: boundary DOF outside 0..{n - 1}")
        labs = tuple(labels) if labels is not None else tuple(f"q[{i}]" for i in b)
        if len(labs) != b.size:
            raise ValueError(f"partition: {len(labs)} labels for {b.size} boundary DOFs")
        order = np.argsort(b)
        interior = np.setdiff1d(np.arange(n), b)
        if interior.size == 0:
            raise ValueError("partition: no interior DOFs left")
        return cls(n=n, boundary=b[order], interior=interior,
                   boundary_labels=tuple(labs[i] for i in order))

    @property
    def n_boundary(self) -> int:
        """Number of boundary DOFs n_b."""
        return int(self.boundary.size)

    @property
    def n_interior(self) -> int:
        """Number of interior DOFs n_i."""
        return int(self.interior.size)
