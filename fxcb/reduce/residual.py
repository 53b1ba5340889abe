"""Residual vectors (static completeness), Nastran RESVEC-like, on scipy sparse K, M.

A truncated basis Φ (n × r) misses the static flexibility of the load points: the
static response x = K⁻¹ f to a unit load f at an interface DOF or load point is not in
span Φ.  Residual vectors restore it:

1. X = K_ff⁻¹ F_f for the p unit loads F (n × p), with the supports (``fixed``) removed
   (K_ff must be positive definite: the supports remove every rigid motion);
2. the retained part is removed M-orthogonally, X ← X − Φ (ΦᵀMΦ)⁻¹ ΦᵀM X (twice, for
   round-off);
3. linearly dependent directions are dropped: each column of X is scaled to unit
   energy xᵀKx (responses to loads of different kinds are decades apart), then X is
   K-orthonormalised through the eigen-decomposition of XᵀKX, keeping eigenvalues
   above ``rtol`` (the share of its own response's energy, i.e. of the static
   compliance, a direction carries);
4. a Rayleigh–Ritz step on (XᵀKX, XᵀMX) makes the vectors mutually K- and
   M-orthogonal (RᵀMR = I, RᵀKR = diag ω²).

R is then M-orthogonal to Φ by construction, and K-orthogonal to Φ whenever Φ holds
eigenvectors of (K, M) (ΦᵀK R = Λ ΦᵀM R = 0); for a Ritz basis (e.g. Craig–Bampton) the
remaining coupling ΦᵀK R is reported (``k_coupling``), and :func:`augment` re-diagonalises
[Φ R] as a whole.  [Φ R] spans every static load case of the loads F exactly, so the
reduced static compliance at the load DOFs equals the full one.  Units: R per unit
mass-normalised coordinate [length / √mass]; ω² [1/s²].

The algebra (steps 2–4) is :func:`from_responses`, written on products and Gram
matrices only, so that the PETSc pipeline (distributed rows, K and M as PETSc
matrices, X from its own factorisation) and the scipy functions here share it.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from fxcb.arrays import FloatArray, IndexArray


@dataclass(frozen=True)
class ResidualVectors:
    """Residual vectors of a basis.

    Attributes:
        vectors: R (n × p'), p' ≤ p, zero at the fixed DOFs, RᵀMR = I.
        omega2: (p',) ω² = RᵀKR (ascending) [1/s²].
        dropped: loads whose static response was already in span Φ (or dependent).
        m_coupling: max |ΦᵀM R| / (‖Φ‖_M ‖R‖_M) (round-off).
        k_coupling: max |ΦᵀK R| relative to max(ΦᵀKΦ, RᵀKR) (0 for eigenvector Φ).
    """

    vectors: FloatArray
    omega2: FloatArray
    dropped: int
    m_coupling: float
    k_coupling: float


@dataclass(frozen=True)
class Completeness:
    """Static completeness of a reduced basis: the compliance at each load, full
    C = fᵀ K_ff⁻¹ f and reduced C̄ = (Ψᵀf)ᵀ (ΨᵀKΨ)⁻¹ (Ψᵀf) (Galerkin: C̄ ≤ C).

    Attributes:
        labels: (p,) one name per unit load ('O.ux', 'point0.uy', …).
        full: (p,) C [length/force, or rad/(force·length) for rotations].
        reduced: (p,) C̄ of the basis as stored (with its residual vectors, if any).
        before: (p,) C̄ of the basis before residual vectors were added (= reduced
            without them).
        residual_vectors: number of residual vectors in the basis.
        point_nodes: (n_points, gdim) the mesh node each output point is loaded at.
    """

    labels: tuple[str, ...]
    full: IndexArray
    reduced: FloatArray
    before: FloatArray
    residual_vectors: int
    point_nodes: FloatArray

    @property
    def ratio(self) -> FloatArray:
        """C̄ / C per load (p,); 1 for a statically complete basis."""
        return _ratio(self.reduced, self.full)

    @property
    def ratio_before(self) -> FloatArray:
        """C̄ / C per load without the residual vectors (p,)."""
        return _ratio(self.before, self.full)

    def worst(self) -> tuple[str, float]:
        """(label, 1 − C̄/C) of the load with the largest compliance deficit."""
        if not self.labels:
            return "", 0.0
        deficit = 1.0 - self.ratio
        j = int(np.argmax(deficit))
        return self.labels[j], float(deficit[j])


def _ratio(reduced: FloatArray, full: IndexArray) -> FloatArray:
    full = np.asarray(full, float)
    return np.divide(reduced, full, out=np.ones_like(full), where=full > 0)


Apply = Callable[[FloatArray], FloatArray]
Gram = Callable[[FloatArray, FloatArray], FloatArray]


def _serial_gram(a: FloatArray, b: FloatArray) -> FloatArray:
    return a.T @ b


def from_responses(x: FloatArray, phi: FloatArray, kmul: Apply, mmul: Apply,
                   gram: Gram = _serial_gram, rtol: float = 1e-10) -> ResidualVectors:
    """Steps 2–4 of the module docstring on given static responses X = K_ff⁻¹ F.

    Args:
        x: (n_local, p) static responses (local rows under MPI).
        phi: (n_local, r) retained basis, same rows.
        kmul: X ↦ local rows of K X.
        mmul: X ↦ local rows of M X.
        gram: (A, B) ↦ Aᵀ B summed over the processes (replicated).
        rtol: energy xᵀKx (relative to that of its own response) below which a
            direction counts as dependent.

    Returns:
        The :class:`ResidualVectors` (rows as ``x``).
    """
    phi = np.asarray(phi, float)
    mphi = mmul(phi) if phi.shape[1] else phi
    g_phi = gram(phi, mphi) if phi.shape[1] else np.zeros((0, 0))

    def project_out(v: FloatArray) -> FloatArray:
        if phi.shape[1] == 0:
            return v
        for _ in range(2):
            v = v - phi @ np.linalg.solve(g_phi, gram(mphi, v))
        return v

    x = np.asarray(x, float)
    # each response to unit energy first (xᵀKx = fᵀK⁻¹f, its compliance): loads of
    # different kinds and units (a unit force, a unit moment, the inertia load of a unit
    # acceleration) give responses decades apart, and a direction is dependent relative
    # to its own response only.  The energy, not the M-norm, decides: what is left after
    # the modes are removed is stiff and light, and the static compliance a dropped
    # direction would take with it is its share of the energy.
    norm2 = np.einsum("ii->i", gram(x, kmul(x))) if x.shape[1] else np.zeros(0)
    norm = np.sqrt(np.clip(norm2, 0.0, None))
    x = x / np.where(norm > 0.0, norm, 1.0)
    x = project_out(x)
    g = gram(x, kmul(x))
    w, v = np.linalg.eigh(0.5 * (g + g.T))
    keep = w > rtol
    basis = project_out(x @ (v[:, keep] / np.sqrt(w[keep])))
    if basis.shape[1]:
        kr = gram(basis, kmul(basis))
        mr = gram(basis, mmul(basis))
        lam, y = sla.eigh(0.5 * (kr + kr.T), 0.5 * (mr + mr.T))
    else:   # no load (e.g. one interface fully held, no output point), or none new
        lam, y = np.zeros(0), np.zeros((0, 0))
    r = basis @ y
    if phi.shape[1] and r.shape[1]:
        m_norm = np.sqrt(max(float(np.max(np.abs(np.diag(g_phi)))), 1e-300))
        mc = float(np.abs(gram(mphi, r)).max() / m_norm)
        kphi = gram(phi, kmul(phi))
        kscale = max(float(np.abs(np.diag(kphi)).max()), float(np.abs(lam).max()))
        kc = float(np.abs(gram(phi, kmul(r))).max() / kscale)
    else:
        mc = kc = 0.0
    return ResidualVectors(vectors=r, omega2=lam, dropped=int(np.count_nonzero(~keep)),
                           m_coupling=mc, k_coupling=kc)


def rayleigh_ritz(b: FloatArray, kmul: Apply, mmul: Apply,
                  gram: Gram = _serial_gram) -> tuple[FloatArray, FloatArray, FloatArray,
                                                      FloatArray]:
    """Re-diagonalise a basis B (n_local × s): (Y, ω², K_B, M_B) with
    (K_B − ω² M_B) Y = 0, K_B = BᵀKB, M_B = BᵀMB (s × s), YᵀM_B Y = I, ω² ascending;
    the new basis is Ψ = B Y (ΨᵀMΨ = I, ΨᵀKΨ = diag ω²).
    """
    kb = gram(b, kmul(b))
    mb = gram(b, mmul(b))
    kb, mb = 0.5 * (kb + kb.T), 0.5 * (mb + mb.T)
    lam, y = sla.eigh(kb, mb)
    return y, lam, kb, mb


def reduced_compliance(psi: FloatArray, kmul: Apply, loads: FloatArray,
                       gram: Gram = _serial_gram) -> FloatArray:
    """The reduced compliance diag C̄ = diag (ΨᵀF)ᵀ (ΨᵀKΨ)⁻¹ (ΨᵀF) (p,) of a basis Ψ
    for loads F (same rows).
    """
    kr = gram(psi, kmul(psi))
    fr = gram(psi, loads)
    if fr.size == 0:
        return np.zeros(loads.shape[1])
    sol = np.linalg.lstsq(0.5 * (kr + kr.T), fr, rcond=None)[0]
    return cast(FloatArray, np.einsum("ij,ij->j", fr, sol))


def unit_loads(n: int, dofs: list[int] | IndexArray) -> FloatArray:
    """F (n × p): a unit load at each of the DOF indices ``dofs``."""
    idx = np.asarray(dofs, dtype=np.int64)
    if idx.size and (idx.min() < 0 or idx.max() >= n):
        raise ValueError(f"load DOFs must lie in 0 … {n - 1}")
    f = np.zeros((n, idx.size))
    f[idx, np.arange(idx.size)] = 1.0
    return f


def residual_vectors(k: sp.spmatrix, m: sp.spmatrix, modes: FloatArray, loads: FloatArray,
                     fixed: Sequence[int] | FloatArray = (), rtol: float = 1e-10) -> ResidualVectors:
    """Residual vectors of the retained ``modes`` for the static ``loads``.

    Args:
        k: sparse symmetric stiffness (n × n).
        m: sparse symmetric mass (n × n).
        modes: Φ (n × r), retained basis (zero at ``fixed``).
        loads: F (n × p) load vectors (e.g. :func:`unit_loads` at interface DOFs and
            load points).
        fixed: supported DOF indices (must remove all rigid motion).
        rtol: relative M-norm² below which a residual direction counts as dependent
            (1e-10: well above the round-off of the projection, ~1e-16 κ).

    Returns:
        The :class:`ResidualVectors`.

    Raises:
        ValueError: shapes do not match, or K_ff is singular (rigid motion left).
    """
    k, m = sp.csc_matrix(k), sp.csr_matrix(m)
    n = k.shape[0]
    phi = np.asarray(modes, float).reshape(n, -1)
    f = np.asarray(loads, float).reshape(n, -1)
    free = np.setdiff1d(np.arange(n), np.asarray(fixed, dtype=np.int64))
    kff = k[free][:, free]
    try:
        lu = spla.splu(sp.csc_matrix(kff))
    except RuntimeError as exc:
        raise ValueError(f"residual vectors: K on the free DOFs is singular ({exc}); the "
                         "supports must remove every rigid motion") from None
    x = np.zeros((n, f.shape[1]))
    x[free] = lu.solve(f[free])
    if not np.all(np.isfinite(x)):
        raise ValueError("residual vectors: K on the free DOFs is singular")
    return from_responses(x, phi, lambda v: k @ v, lambda v: m @ v, rtol=rtol)


def augment(k: sp.spmatrix, m: sp.spmatrix, modes: FloatArray,
            residual: ResidualVectors) -> tuple[FloatArray, FloatArray]:
    """The augmented basis [Φ R] re-diagonalised by a Rayleigh–Ritz step: (Ψ, ω²) with
    ΨᵀMΨ = I, ΨᵀKΨ = diag ω² (ascending).  For eigenvector Φ the retained modes come
    back unchanged (up to sign).
    """
    b = np.hstack([np.asarray(modes, float), residual.vectors])
    kb = b.T @ (k @ b)
    mb = b.T @ (m @ b)
    lam, y = sla.eigh(0.5 * (kb + kb.T), 0.5 * (mb + mb.T))
    return b @ y, lam


def static_compliance(k: sp.spmatrix, loads: FloatArray, basis: FloatArray | None = None,
                      fixed: Sequence[int] | FloatArray = ()) -> FloatArray:
    """The static compliance C = Fᵀ K⁻¹ F (p × p) at the loads, full (``basis`` None,
    K_ff solved directly) or reduced, C̄ = (ΨᵀF)ᵀ (ΨᵀKΨ)⁻¹ (ΨᵀF).
    """
    k = sp.csc_matrix(k)
    f = np.asarray(loads, float).reshape(k.shape[0], -1)
    if basis is None:
        free = np.setdiff1d(np.arange(k.shape[0]), np.asarray(fixed, dtype=np.int64))
        x = spla.splu(sp.csc_matrix(k[free][:, free])).solve(f[free])
        return cast(FloatArray, f[free].T @ x)
    psi = np.asarray(basis, float)
    kr = psi.T @ (k @ psi)
    fr = psi.T @ f
    return cast(FloatArray, fr.T @ np.linalg.solve(0.5 * (kr + kr.T), fr))


def compliance_ratio(k: sp.spmatrix, basis: FloatArray, loads: FloatArray,
                     fixed: Sequence[int] | FloatArray = ()) -> FloatArray:
    """Reduced over full static compliance at each load, diag(C̄) / diag(C) (p,): 1 for
    a statically complete basis, below 1 where the truncation stiffens the body
    (a Galerkin basis never makes it more flexible).
    """
    full = np.diag(static_compliance(k, loads, fixed=fixed))
    reduced = np.diag(static_compliance(k, loads, basis))
    return reduced / full
