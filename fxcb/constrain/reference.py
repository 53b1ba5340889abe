"""Reference conditions as constraint projections (paper Eq. 6).

Homogeneous conditions C q = 0 on the n elastic coordinates are imposed through a
basis B_r (n × n_r) of null(C): q = B_r q_r, and the constrained operators are

    K_r = B_rᵀ K B_r,    M_r = B_rᵀ M B_r                                   (Eq. 6)

Every reduced coordinate q_r[j] is one of the original coordinates, ``kept[j]``: for
nodal DOF selections B_r is a plain column selection of the identity (no dense work);
for general linear conditions the c "pivot" coordinates are eliminated,
q_p = −C_p⁻¹ C_o q_o, so B_r is the identity plus c dense rows.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from fxcb.arrays import FloatArray, IndexArray
from fxcb.vocabulary import MEAN_AXIS

# Pivots whose |R_jj| falls below this fraction of the largest one mark linearly
# dependent conditions (relative, so independent of the units of C).
DEPENDENT_CONDITION_RTOL = 1e-10


@dataclass(frozen=True)
class ConstraintBasis:
    """B_r of Eq. (6).

    Attributes:
        matrix: B_r, sparse n × n_r.
        kept: (n_r,) original coordinate index of each reduced coordinate.
        removed: indices of the eliminated coordinates (fixed DOFs or pivots).
    """

    matrix: sp.csr_matrix
    kept: IndexArray
    removed: IndexArray

    @property
    def is_selection(self) -> bool:
        """True when B_r is a column selection of the identity."""
        return bool(self.matrix.nnz == self.kept.size)

    def project(self, a: sp.spmatrix) -> sp.csr_matrix:
        """B_rᵀ A B_r (Eq. 6), sparse; a plain index slice for selections."""
        if self.is_selection:
            return sp.csr_matrix(a.tocsr()[self.kept][:, self.kept])
        b = self.matrix
        return sp.csr_matrix(b.T @ a @ b)

    def expand(self, q_r: FloatArray) -> FloatArray:
        """Full coordinates q = B_r q_r for a vector (n_r,) or block (n_r, m)."""
        return np.asarray(self.matrix @ q_r)

    def reduced_index(self, full: Sequence[int] | IndexArray) -> IndexArray:
        """Positions in q_r of the original coordinates ``full``; those eliminated are
        dropped.
        """
        lookup = {int(k): j for j, k in enumerate(self.kept)}
        return np.array([lookup[int(i)] for i in full if int(i) in lookup], dtype=np.int64)


@dataclass(frozen=True)
class ReferenceConditions:
    """Homogeneous reference conditions C q = 0.

    Build them with :func:`fixed_dofs`, :func:`linear_conditions` or
    :func:`mean_axis`.  ``fixed`` are DOFs set to zero; ``rows`` (c × n, sparse) are
    further linear conditions; ``labels`` name each condition for messages and files.
    """

    name: str
    n: int
    fixed: tuple[int, ...] = ()
    rows: sp.csr_matrix | None = None
    labels: tuple[str, ...] = field(default=())

    @property
    def count(self) -> int:
        """Number of conditions c (rows of the constraint)."""
        return len(self.fixed) + (0 if self.rows is None else self.rows.shape[0])

    def involved(self) -> IndexArray:
        """Sorted indices of every coordinate that some condition touches."""
        idx = set(self.fixed)
        if self.rows is not None:
            idx.update(np.unique(self.rows.tocoo().col).tolist())
        return np.array(sorted(idx), dtype=np.int64)

    def matrix(self) -> sp.csr_matrix:
        """C, sparse c × n: the fixed DOFs first, then the linear rows."""
        sel = sp.csr_matrix(
            (np.ones(len(self.fixed)), (np.arange(len(self.fixed)), list(self.fixed))),
            shape=(len(self.fixed), self.n),
        )
        return sel if self.rows is None else sp.csr_matrix(sp.vstack([sel, self.rows]))

    def basis(self, protect: Sequence[int] | IndexArray = ()) -> ConstraintBasis:
        """B_r, a basis of null(C).

        Args:
            protect: coordinates that should stay reduced coordinates (e.g. interface
                DOFs); linear conditions choose their pivots elsewhere when possible.

        Raises:
            ValueError: conditions that are linearly dependent.
        """
        fixed = np.array(sorted(set(self.fixed)), dtype=np.int64)
        if fixed.size != len(self.fixed):
            raise ValueError(f"reference '{self.name}': a DOF is fixed twice")
        free = np.setdiff1d(np.arange(self.n), fixed)
        if self.rows is None or self.rows.shape[0] == 0:
            b = sp.csr_matrix(
                (np.ones(free.size), (free, np.arange(free.size))), shape=(self.n, free.size)
            )
            return ConstraintBasis(matrix=b, kept=free, removed=fixed)
        # Linear rows act on the coordinates left free by the fixed DOFs.
        c = self.rows.tocsc()[:, free].toarray()
        protected = np.isin(free, np.asarray(protect, dtype=np.int64))
        # Prefer unprotected pivots: scale protected columns down before pivoting.
        weights = np.where(protected, 1e-3, 1.0)
        _, r, perm = sla.qr(c * weights, mode="economic", pivoting=True)
        diag = np.abs(np.diag(r))
        ncond = c.shape[0]
        if diag.size < ncond or diag[-1] <= DEPENDENT_CONDITION_RTOL * diag[0]:
            raise ValueError(
                f"reference '{self.name}': the {ncond} linear conditions are dependent "
                "(or depend on the fixed DOFs)"
            )
        piv_local = np.sort(perm[:ncond])
        other_local = np.setdiff1d(np.arange(free.size), piv_local)
        g = -np.linalg.solve(c[:, piv_local], c[:, other_local])  # q_p = G q_o
        n_r = other_local.size
        coo_rows = [free[other_local]]
        coo_cols = [np.arange(n_r)]
        coo_vals = [np.ones(n_r)]
        gi, gj = np.nonzero(g)
        coo_rows.append(free[piv_local][gi])
        coo_cols.append(gj)
        coo_vals.append(g[gi, gj])
        b = sp.csr_matrix(
            (np.concatenate(coo_vals), (np.concatenate(coo_rows), np.concatenate(coo_cols))),
            shape=(self.n, n_r),
        )
        removed = np.sort(np.concatenate([fixed, free[piv_local]]))
        return ConstraintBasis(matrix=b, kept=free[other_local], removed=removed)


def fixed_dofs(n: int, dofs: Sequence[int], labels: Sequence[str] | None = None,
               name: str = "fixed") -> ReferenceConditions:
    """Conditions q[d] = 0 for each d in ``dofs`` (the common nodal case)."""
    dofs_t = tuple(int(d) for d in dofs)
    for d in dofs_t:
        if not 0 <= d < n:
            raise ValueError(f"reference '{name}': DOF {d} is outside 0..{n - 1}")
    labs = tuple(labels) if labels is not None else tuple(f"q[{d}]" for d in dofs_t)
    if len(labs) != len(dofs_t):
        raise ValueError(f"reference '{name}': {len(labs)} labels for {len(dofs_t)} DOFs")
    return ReferenceConditions(name=name, n=n, fixed=dofs_t, labels=labs)


def linear_conditions(c: sp.spmatrix | FloatArray, labels: Sequence[str] | None = None,
                      name: str = "linear", fixed: Sequence[int] = ()) -> ReferenceConditions:
    """General conditions C q = 0 (C: c × n), optionally with fixed DOFs as well."""
    c_sp = sp.csr_matrix(c)
    labs = tuple(labels) if labels is not None else tuple(f"C[{i}]" for i in range(c_sp.shape[0]))
    fixed_t = tuple(int(d) for d in fixed)
    return ReferenceConditions(
        name=name, n=c_sp.shape[1], fixed=fixed_t, rows=c_sp,
        labels=tuple(f"q[{d}]" for d in fixed_t) + labs,
    )


def mean_axis(mass: sp.spmatrix, rigid_modes: FloatArray,
              labels: Sequence[str] | None = None) -> ReferenceConditions:
    """Mean-axis (Tisserand) conditions Φ_rigidᵀ M q = 0: the elastic deformation has
    no momentum or angular momentum relative to the frame; the constrained modes are
    the free-free elastic modes.  ``rigid_modes`` is n × r.
    """
    r = np.asarray(rigid_modes, dtype=float)
    if r.ndim != 2 or r.shape[0] != mass.shape[0]:
        raise ValueError(f"mean-axis: rigid modes of shape {r.shape} do not match M {mass.shape}")
    c = (mass.T @ r).T
    labs = labels if labels is not None else [f"mean-axis[{i}]" for i in range(r.shape[1])]
    return linear_conditions(c, labels=labs, name=MEAN_AXIS)
