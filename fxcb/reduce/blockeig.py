"""Block shift-invert Krylov–Schur for the lowest eigenpairs of K φ = λ M φ, K and M
symmetric positive definite, written over two callables so that the factorisation of
K is applied to *blocks* of vectors (MUMPS MatMatSolve: many right-hand sides per
pass over the factor).

The operator is T = K⁻¹ M, self-adjoint in the M inner product, with eigenvalues
θ = 1/λ; the wanted λ are the largest θ.  A block Krylov–Schur decomposition

    T V = V H + U B,    Vᵀ M V = I,  Uᵀ M V = 0,  Uᵀ M U = I

(V: n × m basis, H: m × m symmetric, U: the next block, n × b, B: b × m) is expanded
one block at a time, W = T U = K⁻¹ (M U) in one blocked solve, with full
M-reorthogonalisation (two passes of block classical Gram–Schmidt) and an
M-Cholesky-QR of the new block; on reaching ``max_basis`` columns it is restarted
thick (Stewart 2001): H = Y Θ Yᵀ, V ← V Y_p, H ← Θ_p, B ← B Y_p for the p wanted
pairs plus a margin.  The residual of a Ritz pair (θ, x = V y) is T x − θ x = U B y,
so ‖T x − θ x‖_M = ‖B y‖₂; a pair has converged when ‖B y‖₂ ≤ tol · θ (SLEPc's
relative test).  Pairs wanted for their eigenvalue only (a caller's look-ahead beyond
the modes it keeps) converge when the Kato–Temple bound of the eigenvalue error,
‖B y‖₂² / δ (δ: the gap from θ to the other Ritz values, less the residual), is below
VALUE_RTOL · θ.  Rows are the local rows of each process; every inner product is a
small dense Gram matrix summed over the processes (``allsum``), so the result does
not depend on the partition beyond round-off.  The callers verify the result
independently (:mod:`fxcb.reduce.verify`).
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from fxcb.arrays import FloatArray, IndexArray

#: solve(R) → K⁻¹ R for local rows R (n_local × b).
BlockSolve = Callable[[FloatArray], FloatArray]
#: mult(X) → M X for local rows X (n_local × b).
BlockMult = Callable[[FloatArray], FloatArray]
#: allsum(A) → Σ over the processes of the small replicated array A.
AllSum = Callable[[FloatArray], FloatArray]
#: accurate(λ) → how many of the lowest estimates λ (ascending) are wanted with their
#: vectors; the rest only for their eigenvalues.
Accurate = Callable[[FloatArray], int]
# A second Gram–Schmidt pass runs when a column kept less than this fraction of its
# M-norm in the first (the DGKS criterion, η = 1/√2).
DGKS_ETA = 2.0 ** -0.5
# With M V kept, M W is updated by differences; where a column cancelled below this
# fraction of its norm the update has lost more than ~1e-10 relative, and M W is formed.
RECOMPUTE_RTOL = 1e-6
# Directions of a new block below this fraction of ‖T U‖_M are dropped as rounding
# noise (a few ε times the number of basis columns).
DEFLATION_RTOL = 1e-13
# An eigenvalue wanted without its vector has converged when the Kato–Temple bound of
# its relative error, ‖r‖² / (δ θ), is below this: 1e4 below the 1e-6 at which callers
# call two eigenvalues one repeated value (fxcb.reduce.backend.CLUSTER_RTOL).
VALUE_RTOL = 1e-10


class BlockEigenError(RuntimeError):
    """The block iteration did not converge (or lost M-definiteness)."""


@dataclass(frozen=True)
class BlockResult:
    """The converged lowest pairs: ``omega2`` (count,) ascending, ``vectors`` local
    rows (n_local × count), M-orthonormal; ``solves`` right-hand sides applied, in
    ``blocks`` blocked solves; ``products`` blocked M products; ``restarts`` thick
    restarts.
    """

    omega2: FloatArray
    vectors: FloatArray
    solves: int
    blocks: int
    products: int
    restarts: int


def start_block(global_rows: IndexArray, b: int) -> FloatArray:
    """A deterministic start block of the given global row indices (n_local × b): a
    hash of (row, column), so it is the same for every partition into processes.
    """
    i = np.asarray(global_rows, dtype=np.uint64)[:, None]
    j = np.arange(b, dtype=np.uint64)[None, :]
    z = i * np.uint64(1_000_003) + j + np.uint64(0x9E3779B97F4A7C15)    # splitmix64
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    return (z >> np.uint64(11)).astype(float) / 2.0**53 - 0.5


def _m_cholqr(w: FloatArray, mw: FloatArray, allsum: AllSum) -> tuple[FloatArray, FloatArray,
                                                                        FloatArray]:
    """W = Q R with Qᵀ M Q = I, from M W (no further M product): Cholesky-QR done twice
    (CholQR2), so that the M-orthonormality of Q is at round-off even for an
    ill-conditioned W; returns Q, M Q, R.
    """
    q, mq = w, mw
    r = np.eye(w.shape[1])
    for _ in range(2):
        g = allsum(q.T @ mq)
        try:
            ri = np.linalg.cholesky(0.5 * (g + g.T)).T
        except np.linalg.LinAlgError:
            raise BlockEigenError("block Krylov–Schur: the new block is M-rank-deficient") \
                from None
        rinv = sla.solve_triangular(ri, np.eye(ri.shape[0]), lower=False)
        q, mq = q @ rinv, mq @ rinv
        r = ri @ r
    return q, mq, r


def _value_converged(theta: FloatArray, res: FloatArray, lo: int, hi: int) -> FloatArray:
    """For the Ritz values θ (all of them, descending) with residuals ``res``: whether
    each of θ[lo:hi] is known to VALUE_RTOL relative by the Kato–Temple bound
    |θ − θ*| ≤ ‖r‖² / δ, δ = (distance to the nearest other Ritz value) − ‖r‖.
    """
    ok = np.zeros(hi - lo, dtype=bool)
    for j in range(lo, hi):
        others = np.delete(theta, j)
        gap = float(np.min(np.abs(others - theta[j]))) - res[j] if others.size else np.inf
        ok[j - lo] = gap > 0 and res[j] ** 2 <= VALUE_RTOL * abs(theta[j]) * gap
    return ok


def _smooth(x: FloatArray, solve: BlockSolve, mult: BlockMult,
            allsum: AllSum) -> tuple[FloatArray, FloatArray]:
    """One step of subspace iteration on the converged Ritz vectors X, then
    Rayleigh–Ritz: X' = K⁻¹ M X, (X'ᵀ K X') z = λ (X'ᵀ M X') z with X'ᵀ K X' = X'ᵀ M X
    (no K product).  The Krylov residual block U of a nearly invariant subspace is
    dominated by rounding noise, which K amplifies by up to λ_max/λ in K X − λ M X;
    K⁻¹ removes that noise (and gains a factor λ_j/λ_{count+1} in accuracy).
    """
    mx = mult(x)
    xs = solve(mx)
    a = allsum(xs.T @ mx)
    b = allsum(xs.T @ mult(xs))
    lam, z = sla.eigh(0.5 * (a + a.T), 0.5 * (b + b.T))
    return lam, xs @ z


def _new_block(w: FloatArray, mw: FloatArray, basis: FloatArray, c: FloatArray, scale: float,
               mult: BlockMult, allsum: AllSum, fill: int
               ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The next block from W (M-orthogonalised against ``basis``, T U = basis c + W):
    W = Q R with Qᵀ M Q = I and Q M-orthogonal to the basis; returns Q, M Q, R and the
    updated c, so that T U = basis c + Q R still holds.

    Directions of W below DEFLATION_RTOL · ``scale`` (‖T U‖_M) are rounding noise of a
    nearly invariant subspace (converged pairs): they are dropped (their rows of R are
    zero) and replaced by fresh start directions, so the block keeps its width.
    """
    b = w.shape[1]
    g = allsum(w.T @ mw)
    s_val, p = np.linalg.eigh(0.5 * (g + g.T))
    keep = s_val > (DEFLATION_RTOL * scale) ** 2
    if np.all(keep) and s_val[0] > (1e-6 * scale) ** 2:
        # well-conditioned W: CholQR2 keeps Q M-orthogonal to the basis (no product)
        q, mq, r = _m_cholqr(w, mw, allsum)
        return q, mq, r, c
    inv = p[:, keep] / np.sqrt(s_val[keep])
    q, mq = w @ inv, mw @ inv
    r = np.sqrt(s_val[keep])[:, None] * p[:, keep].T                      # W = Q R
    # the small directions carry relative rounding noise: orthogonalise once more
    ci = allsum(basis.T @ mq)
    q = q - basis @ ci
    c = c + ci @ r
    mq = mult(q)
    q, mq, rc = _m_cholqr(q, mq, allsum)
    r = rc @ r
    missing = b - q.shape[1]
    if missing:
        z = start_block(np.arange(q.shape[0]) + 7919 * (fill + 1), missing)
        full = np.hstack([basis, q])
        mz = mult(z)
        for _ in range(2):
            zi = allsum(full.T @ mz)
            z = z - full @ zi
            mz = mult(z)
        z, mz, _ = _m_cholqr(z, mz, allsum)
        q, mq = np.hstack([q, z]), np.hstack([mq, mz])
        r = np.vstack([r, np.zeros((missing, b))])
    return q, mq, r, c


def lowest_pairs(solve: BlockSolve, mult: BlockMult, allsum: AllSum, start: FloatArray,
                 count: int, tol: float = 1e-12, max_basis: int | None = None,
                 max_restarts: int = 200, keep_m: bool = False,
                 accurate: Accurate | None = None) -> BlockResult:
    """The ``count`` smallest eigenpairs of (K, M) by block shift-invert Krylov–Schur.

    Not split: one block Krylov–Schur iteration whose state (the block, the locked
    pairs, the shift and its factorisation) lives across the loop.

    Args:
        solve: R ↦ K⁻¹ R on local rows (one blocked solve per call).
        mult: X ↦ M X on local rows.
        allsum: sum of a small array over the processes.
        start: start block (n_local × b); its width b is the block size.
        count: number of wanted pairs (≤ the global size).
        tol: convergence test ‖T x − θ x‖_M ≤ tol · θ.
        max_basis: basis columns before a thick restart (default count + 3 b).
        max_restarts: give up after this many restarts.
        keep_m: also keep M V (twice the basis memory), so that the
            reorthogonalisation needs one M product per block instead of two or three.
        accurate: how many of the lowest pairs are wanted with their vectors, given
            the current eigenvalue estimates (default: all ``count``); the others
            converge to their eigenvalues only (VALUE_RTOL), and their vectors are the
            unsmoothed Ritz vectors, not converged to ``tol``.

    Returns:
        The pairs λ = 1/θ [same units as K/M], ascending, M-orthonormal vectors.

    Raises:
        BlockEigenError: not converged within ``max_restarts`` restarts.
    """
    n_local, b = start.shape
    if count == 0:
        return BlockResult(np.zeros(0), np.zeros((n_local, 0)), 0, 0, 0, 0)
    m_max = max_basis if max_basis is not None else count + 3 * b
    keep = min(count + max(b // 2, 2), m_max - b)
    # [V | U]: basis and next block, in place; column-major, so that the leading
    # columns V are one contiguous array for the BLAS (no copy per product)
    store = np.empty((n_local, m_max + b), order="F")
    mstore = np.empty((n_local, m_max + b), order="F") if keep_m else None    # M [V | U]
    u, mu, _ = _m_cholqr(start, mult(start), allsum)
    products = 1
    m = 0                                       # columns of V
    store[:, :b] = u
    if mstore is not None:
        mstore[:, :b] = mu
    h = np.zeros((0, 0))
    coup = np.zeros((b, 0))                     # B: T V = V H + U B
    solves = blocks = restarts = 0
    while True:
        # -- expand by one block: U = store[:, m:m+b] ------------------------------------
        w = solve(mu)
        solves += w.shape[1]
        blocks += 1
        basis = store[:, :m + b]
        # full M-reorthogonalisation: block classical Gram–Schmidt, a second pass when
        # the first cancelled (DGKS; "twice is enough", Giraud et al. 2005); M W is
        # formed anew after each pass, so that Q and M Q stay exact
        mw = mult(w)
        products += 1
        before = np.sqrt(np.abs(allsum(np.einsum("ij,ij->j", w, mw))))
        scale = float(before.max())
        c = allsum(basis.T @ mw)
        w -= basis @ c
        if mstore is None:
            mw = mult(w)
            products += 1
        else:
            mw -= mstore[:, :m + b] @ c
        after = np.sqrt(np.abs(allsum(np.einsum("ij,ij->j", w, mw))))
        if np.any(after < DGKS_ETA * before):
            # cancellation: the first pass left rounding errors of the size of what
            # remains (Daniel, Gragg, Kaufman, Stewart 1976): once more
            ci = allsum(basis.T @ mw)
            w -= basis @ ci
            c += ci
            if mstore is None:
                mw = mult(w)
                products += 1
            else:
                mw -= mstore[:, :m + b] @ ci
        if mstore is not None and np.any(after < RECOMPUTE_RTOL * before):
            # M W by differences has lost digits (error ~ ε ‖M W‖ before / after)
            mw = mult(w)
            products += 1
        q, mq, r, c = _new_block(w, mw, basis, c, scale, mult, allsum, fill=blocks)
        c_bot = c[m:]
        h_new = np.zeros((m + b, m + b))
        h_new[:m, :m] = h
        h_new[m:, :m] = coup
        h_new[:m, m:] = coup.T
        h_new[m:, m:] = 0.5 * (c_bot + c_bot.T)
        h = h_new
        coup = np.zeros((b, m + b))
        coup[:, m:] = r
        m += b
        mu = mq
        if m + b <= m_max:
            store[:, m:m + b] = q
            if mstore is not None:
                mstore[:, m:m + b] = mq
        u = q
        if m < count:
            continue
        # -- Rayleigh–Ritz and convergence ---------------------------------------------
        theta, y = np.linalg.eigh(h)
        order = np.argsort(-theta)
        theta, y = theta[order], y[:, order]
        res = np.linalg.norm(coup @ y, axis=0)
        n_acc = count if accurate is None else \
            min(max(int(accurate(1.0 / theta[:count])), 0), count)
        ok = res[:count] <= tol * np.abs(theta[:count])
        ok[n_acc:] |= _value_converged(theta, res, n_acc, count)
        if np.all(ok):
            lam, x = np.zeros(0), np.zeros((n_local, 0))
            if n_acc:
                lam, x = _smooth(store[:, :m] @ y[:, :n_acc], solve, mult, allsum)
            if n_acc < count:
                lam = np.concatenate([lam, 1.0 / theta[n_acc:count]])
                x = np.hstack([x, store[:, :m] @ y[:, n_acc:count]])
            return BlockResult(lam, x, solves + n_acc, blocks + int(n_acc > 0),
                               products + 2 * int(n_acc > 0), restarts)
        if m + b <= m_max:
            continue
        if restarts >= max_restarts:
            worst = float(np.max(res[:count] / np.abs(theta[:count])))
            raise BlockEigenError(f"block Krylov–Schur: {int(np.sum(ok))} of {count} pairs "
                                  f"converged after {restarts} restarts (worst relative "
                                  f"residual {worst:.1e})")
        # -- thick restart -----------------------------------------------------------------
        restarts += 1
        store[:, :keep] = store[:, :m] @ y[:, :keep]
        if mstore is not None:
            mstore[:, :keep] = mstore[:, :m] @ y[:, :keep]
            mstore[:, keep:keep + b] = mu
        m = keep
        store[:, m:m + b] = u
        h = np.diag(theta[:keep])
        coup = coup @ y[:, :keep]
