"""The interface coupling in PETSc: the distributed sparse projection T and the coupled
operators K̂ = Tᵀ K T, M̂ = Tᵀ M T (the constrain layer's only PETSc module).
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from petsc4py import PETSc

from fxcb.la_petsc import comm_of

if TYPE_CHECKING:
    from fxcb.constrain.interfaces import Coupling


def coupling_matrix(coupling: Coupling, like: Any, node_columns_only: bool = False) -> Any:
    """T (n_full × n_reduced) of an interface coupling, with the row layout of the
    operator ``like`` and columns [kept DOFs of each process | interface-node DOFs on
    the last process].  Built from local CSR arrays in one call.

    ``node_columns_only``: T_P, the dependent rows without their entries in kept
    columns (an averaging pivot DOF then follows its interface node alone,
    u_p = A_p⁻¹ q_n; see :func:`preconditioning_stiffness`).
    """
    comm = comm_of(like)
    lo, hi = like.getOwnershipRange()
    kept = coupling.kept
    mine = (kept >= lo) & (kept < hi)
    n_cols_local = int(mine.sum())
    if comm.rank == comm.size - 1:
        n_cols_local += coupling.n_reduced - kept.size
    sel = (coupling.dep_rows >= lo) & (coupling.dep_rows < hi)
    if node_columns_only:
        sel &= coupling.dep_cols >= kept.size
    rows = np.concatenate([kept[mine], coupling.dep_rows[sel]]) - lo
    cols = np.concatenate([np.flatnonzero(mine), coupling.dep_cols[sel]])
    vals = np.concatenate([np.ones(int(mine.sum())), coupling.dep_vals[sel]])
    order = np.lexsort((cols, rows))
    rows, cols, vals = rows[order], cols[order], vals[order]
    indptr = np.zeros(hi - lo + 1, dtype=PETSc.IntType)
    np.add.at(indptr, rows + 1, 1)
    indptr = np.cumsum(indptr).astype(PETSc.IntType)
    t = PETSc.Mat().createAIJ(size=((hi - lo, coupling.n_full), (n_cols_local, coupling.n_reduced)),
                              csr=(indptr, cols.astype(PETSc.IntType), vals), comm=like.getComm())
    t.assemble()
    return t


def couple_operators(k: Any, m: Any, coupling: Coupling) -> tuple[Any, Any, Any]:
    """K̂ = Tᵀ K T and M̂ = Tᵀ M T (:func:`triple_product`); returns (K̂, M̂, T)."""
    t = coupling_matrix(coupling, k)
    return triple_product(k, t), triple_product(m, t), t


def has_surface_fill(coupling: Coupling) -> bool:
    """Whether a dependent DOF depends on kept DOFs (an averaging coupling's pivots,
    u_p = A_p⁻¹ (q_n − A_o u_o)): then K̂ = Tᵀ K T has a dense block over each such
    surface, among the interior coordinates of Craig–Bampton.
    """
    return bool(np.any(coupling.dep_cols < coupling.kept.size))


def preconditioning_stiffness(k: Any, coupling: Coupling) -> Any | None:
    """K̂_P = T_Pᵀ K T_P (:func:`coupling_matrix` with ``node_columns_only``), the
    sparse operator GAMG is built on for CG on K̂ (None when K̂ has no surface fill).

    Under an averaging (RBE3-like) coupling each of the nd pivot DOFs of a surface
    depends on every other DOF of it, so K̂'s interior block K̂_ii holds a dense
    (3 n_s)² block per surface, which smoothed aggregation coarsens badly (on a P1
    conrod3d CG took ~150 iterations per solve against ~18 with rigid couplings; a P2
    part in mm-t-s did not finish in 10 min).  T_P drops exactly those dependencies,
    so K̂_P's interior block is K[kept, kept] (the pivots held by the interface
    nodes): the mesh's own sparse, SPD elasticity operator.  The two differ by
    K_kp C + Cᵀ K_pk + Cᵀ K_pp C (C the pivots' rows on the kept DOFs), of rank
    ≤ 2 nd per averaging surface, which :class:`fxcb.la_petsc.LowRankCorrected`
    adds back to GAMG of K̂_P exactly (Woodbury).
    """
    if not has_surface_fill(coupling):
        return None
    t_p = coupling_matrix(coupling, k, node_columns_only=True)
    out = triple_product(k, t_p)
    t_p.destroy()
    return out


def triple_product(a: Any, t: Any) -> Any:
    """Tᵀ A T as Tᵀ (A T) (MatMatMult, then MatTransposeMatMult): the same matrix as
    MatPtAP, ~6× faster for this T (identity rows plus a few dense columns) than
    PETSc 3.18's default PtAP algorithm (116k DOFs: 0.32 s against 1.83 s).

    The product keeps A T and its symbolic data (in parallel, the transpose and
    communication buffers) referenced for reuse; petsc4py 3.18 has no MatProductClear,
    so the result is returned as a plain copy and the product destroyed, which frees
    them (P2 conrod, 211k DOFs, K̂ and M̂ together: 0.38 GB less held serially,
    1.25 GB less summed over 2 ranks; results/benchmarks/memory_stages.md).
    """
    at = a.matMult(t)
    product = t.transposeMatMult(at)
    at.destroy()
    out = product.copy()
    product.destroy()
    return out
