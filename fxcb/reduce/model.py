"""The frozen result of every reduction method."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fxcb.arrays import FloatArray
from fxcb.constrain import Partition, ReferenceConditions
from fxcb.reduce.verify import ModeCheck
from fxcb.vocabulary import Method


@dataclass(frozen=True)
class ReducedModel:
    """A reduced flexible-body model q = Φ p of n physical coordinates.

    Attributes:
        method: how Φ was built.
        transform: Φ (n × r), the transformation used downstream.  The M-orthonormal
            modes for normal-modes, cb-orthogonal and improved-cb-2; Φ_CB (Eq. 24) for
            cb; Φ_CB^rc with its zeroed columns removed (Eq. 35) for improved-cb-1.
        stiffness: Φᵀ K Φ (r × r) [units of K for unit modal coordinates: N/m in SI].
        mass: Φᵀ M Φ (r × r) [units of M: kg in SI].
        modes: the M-orthonormal eigenvectors of the reduced pair in full coordinates
            (n × r); equal to ``transform`` for the orthogonal methods.
        omega2: the eigenvalues ω² [rad²/s²] of ``modes``, ascending.
        coordinate_labels: a name for each column of ``transform``.
        partition: the boundary/interior split (None for normal modes).
        reference: the reference conditions imposed (None: free-free).
        fixed_interface_omega2: ω² of the k fixed-interface modes (Eq. 22).
        checks: the verification figures of each eigen solve.
        rigid_modes: how many leading ``modes`` are rigid-body motions (ω² = 0),
            identified from the body's geometry, not from the size of ω².
    """

    method: Method
    transform: FloatArray
    stiffness: FloatArray
    mass: FloatArray
    modes: FloatArray
    omega2: FloatArray
    coordinate_labels: tuple[str, ...]
    partition: Partition | None
    reference: ReferenceConditions | None
    fixed_interface_omega2: FloatArray
    checks: tuple[ModeCheck, ...]
    rigid_modes: int = 0

    @property
    def frequencies_hz(self) -> FloatArray:
        """F = √max(ω², 0) / 2π [Hz]; the verification has already rejected any ω²
        below −round-off, so the clip only removes round-off of rigid modes.
        """
        return np.sqrt(np.clip(self.omega2, 0.0, None)) / (2.0 * np.pi)

    @property
    def size(self) -> int:
        """r, the number of generalized coordinates."""
        return int(self.transform.shape[1])

    def solver_used(self, requested: str) -> str:
        """The K_ii solver that produced this model's pairs: ``requested`` (the spec's
        ``reduction.solver``), or ``"iterative"`` where the reduction took the iterative
        path because the factor would not fit.  Later stages that solve with K̂
        (prestress, completeness, compliance) use it, so that a model the factor did
        not fit for is not factorised after all.
        """
        return next((c.solver for c in self.checks if c.solver), requested)
