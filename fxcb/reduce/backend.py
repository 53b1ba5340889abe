"""The linear-algebra backend protocol behind the reduction methods, and the numerics
every backend shares (spectrum thresholds, clusters, free-free shift, dense pencils).

A backend factorises sparse symmetric matrices and solves the generalized symmetric
eigenproblem K φ = λ M φ for its lowest eigenpairs in shift-invert form about σ ≤ 0:

    (K − σ M)⁻¹ M φ = μ φ,    λ = σ + 1/μ

The factorisation of K − σ M can be passed in, so that the one used for the static
constraint modes serves the eigen solve too (factorise once).  The numpy/scipy backend
is :mod:`fxcb.reduce.scipy`, the PETSc/SLEPc one :mod:`fxcb.reduce.petsc`.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, Protocol, cast

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from fxcb.arrays import FloatArray
from fxcb.reduce.verify import ModeCheck, norm1

if TYPE_CHECKING:
    from fxcb.constrain import ConstraintBasis, Partition

#: A sparse symmetric matrix of some backend (scipy.sparse, or a PETSc Mat).
Matrix = Any
#: gep(A, B, lo, hi) → eigenpairs lo..hi (ascending, 0-based) of A x = λ B x, B SPD.
DenseGEP = Callable[[FloatArray, FloatArray, int, int], tuple[FloatArray, FloatArray]]

# Spectrum thresholds, relative to the eigenvalue scale ‖K‖₁/‖M‖₁ (≈ λ_max), so that
# they do not depend on units.  Below RIGID_RTOL a standard-form eigenvalue is
# round-off of a rigid-body mode (LAPACK resolves λ to ~ε λ_max).
RIGID_RTOL = 1e-8
# Free-free shift: σ = −SHIFT_FRACTION λ_e, λ_e the lowest elastic eigenvalue, so that
# K − σM is SPD and the wanted pairs are well separated in μ; before λ_e is known,
# σ₀ = −COARSE_SHIFT_RTOL ‖K‖₁/‖M‖₁.
SHIFT_FRACTION = 1e-2
COARSE_SHIFT_RTOL = 1e-4
# Eigenvalues closer than this (relative) form one repeated eigenvalue: a truncation
# never splits such a cluster, since any basis of it is an equally valid answer and a
# split one would differ between solvers, runs and process counts.
CLUSTER_RTOL = 1e-6
# Extra pairs computed beyond a requested count, to see whether a cluster is split.
CLUSTER_LOOKAHEAD = 4
# Free body with its rigid-body motions R known (from the geometry) and deflated: the
# shift-invert solve runs about σ = −DEFLATED_SHIFT_RTOL λ̂_max, λ̂_max = max_i K_ii/M_ii.
# K − σM is then SPD with condition ~1e12; the backward error of a solve, ε‖K‖, leaves
# a rigid component of ~ε λ̂_max/|σ| that the deflation removes, and perturbs the
# elastic components by only ~ε² λ̂_max²/(|σ| λ_e) relative (< 1e-10 for
# λ_e/λ̂_max > 1e-11).  The wanted pairs then sit far above |σ|, as in a plain
# shift-invert about 0: no coarse pass, no threshold on a rigid eigenvalue's round-off.
DEFLATED_SHIFT_RTOL = 1e-12


def complete_cluster(omega2: FloatArray, count: int, scale: float) -> int:
    """The smallest n ≥ ``count`` such that pairs n−1 and n are not one repeated
    eigenvalue (|Δλ| > CLUSTER_RTOL · max(|λ|, RIGID_RTOL · scale)).

    Raises:
        ValueError: the cluster runs to the end of the computed pairs although more
            exist (the caller computed too few).
    """
    lam = np.asarray(omega2)
    n = count
    while 0 < n < lam.size:
        ref = max(abs(lam[n - 1]), abs(lam[n]), RIGID_RTOL * scale)
        if lam[n] - lam[n - 1] > CLUSTER_RTOL * ref:
            return n
        n += 1
    return n


def kept_count(omega2: FloatArray, accurate: int | None) -> int:
    """How many of the lowest computed pairs ``omega2`` a caller that wants
    ``accurate`` of them keeps: :func:`complete_cluster` from ``accurate`` (all of them
    when None).  The pairs beyond are a look-ahead wanted for their eigenvalues only.
    """
    lam = np.asarray(omega2)
    if accurate is None:
        return int(lam.size)
    return complete_cluster(lam, accurate, float(np.abs(lam).max()) if lam.size else 1.0)


class Factor(Protocol):
    """A factorisation of a sparse symmetric matrix A."""

    def solve(self, rhs: FloatArray) -> FloatArray:
        """A⁻¹ rhs for rhs of shape (n,) or (n, m)."""


@dataclass(frozen=True)
class EigenPairs:
    """Lowest eigenpairs: ``omega2`` (m,) ascending [rad²/s²] and M-orthonormal
    ``vectors`` (n × m).
    """

    omega2: FloatArray
    vectors: FloatArray
    n_rigid: int = 0


@dataclass(frozen=True)
class DenseModes:
    """The pairs of a small dense pencil and the stiffness they are exact for.

    Attributes:
        pairs: the lowest pairs, the ``pairs.n_rigid`` rigid-body modes first (ω² = 0).
        stiffness: K with the rigid null space imposed exactly, Πᵀ K Π with
            Π = I − P Pᵀ M (P the M-orthonormal rigid vectors); K itself without them.
        rigid_coupling: ρ = ‖L⁻¹ K P‖_F / λ_e (M = L Lᵀ), what that imposition dropped
            relative to the first elastic eigenvalue (None without rigid vectors).
        mean_axis_error: max |Pᵀ M φ_e| over the elastic modes (None without them).
    """

    pairs: EigenPairs
    stiffness: FloatArray
    rigid_coupling: float | None = None
    mean_axis_error: float | None = None


@dataclass(frozen=True)
class StaticAndFixed:
    """Φ_c (local interior rows × n_b), the fixed-interface pairs (local rows), their
    verification, and the global row range [lo, hi) this process owns of K.
    """

    static: FloatArray
    pairs: EigenPairs
    check: ModeCheck
    row_range: tuple[int, int]
    k_ii: Any = None
    m_ii: Any = None


class Backend(Protocol):
    """What the reduction methods need from a linear-algebra backend.

    Dense blocks (bases, mode vectors) are numpy arrays of the rows this process
    owns, in the backend's global order (all rows in serial); small reduced matrices
    (r × r) are replicated on every process.
    """

    name: str

    def size(self, a: Matrix) -> int:
        """Global number of rows of ``a``."""

    def project(self, a: Matrix, basis: ConstraintBasis) -> Matrix:
        """B_rᵀ A B_r (Eq. 6)."""

    def expand(self, basis: ConstraintBasis, x: FloatArray, full: Matrix) -> FloatArray:
        """B_r x for local rows x (n_r_local × m) → local rows of the space of ``full``
        (the matrix B_r was applied to).
        """

    def static_and_fixed_modes(self, k: Matrix, m: Matrix, partition: Partition,
                               n_fixed: int, rigid: FloatArray | None = None,
                               accurate: int | None = None) -> StaticAndFixed:
        """Φ_c = −K_ii⁻¹ K_ib (local interior rows × n_b) and the ``n_fixed`` lowest
        fixed-interface pairs of (K_ii, M_ii), from one factorisation of K_ii (or an
        iterative solver, given the body's rigid-body motions ``rigid``, local rows of
        K's coordinates, as its near-nullspace).  With ``accurate``, only the first
        :func:`kept_count` (``accurate``) pairs are wanted with their vectors (and
        verified); the others only for their eigenvalues (a backend may converge them
        less).
        """

    def factorize(self, a: Matrix) -> Any:
        """A factorisation of the sparse symmetric ``a`` (a :class:`Factor`, or the
        backend's own handle, e.g. a PETSc KSP).
        """

    def galerkin(self, a: Matrix, phi: FloatArray) -> FloatArray:
        """Φᵀ A Φ (replicated, symmetrised)."""

    def lowest_modes(self, k: Matrix, m: Matrix, count: int,
                     shift: float | None = 0.0, *,
                     rigid: FloatArray | None = None,
                     accurate: int | None = None) -> EigenPairs:
        """The ``count`` lowest eigenpairs by shift-invert about ``shift``;
        ``shift=None`` means K may be singular (free-free): the backend picks a small
        negative shift itself.  ``rigid`` (local rows, n × n_r): the body's rigid-body
        motions, known from its geometry; they are returned first (ω² = 0,
        ``n_rigid`` = n_r) and deflated from the solve of the elastic pairs, about
        σ = −DEFLATED_SHIFT_RTOL λ̂_max.  ``accurate``: only the first
        :func:`kept_count` (``accurate``) pairs are wanted with their vectors, the
        others (a look-ahead) for their eigenvalues (a backend may converge them less).
        """

    def dense_modes(self, k: FloatArray, m: FloatArray, count: int,
                    rigid: FloatArray | None = None) -> DenseModes:
        """The same for small replicated dense matrices (second stage), by
        :func:`dense_modes`: ``rigid`` (n × n_r) are the body's rigid-body motions in
        these coordinates when K is singular along them.
        """

    def allsum(self, x: FloatArray) -> FloatArray:
        """The sum of ``x`` over the processes (the identity in serial)."""

    def check(self, k: Matrix, m: Matrix, vectors: FloatArray, omega2: FloatArray,
              stage: str) -> ModeCheck:
        """Verify eigenpairs (see :mod:`fxcb.reduce.verify`)."""

    def count_below(self, k: Matrix, m: Matrix, shift: float) -> int | None:
        """Number of eigenvalues of (K, M) below ``shift`` from the inertia of
        K − shift·M (Sturm sequence); None when the backend cannot factor it so
        (a backend may say why in an attribute ``sturm_skipped``).
        """


def eigen_scale(k: sp.spmatrix | FloatArray, m: sp.spmatrix | FloatArray) -> float:
    """‖K‖₁/‖M‖₁ [rad²/s²], a unit-consistent proxy for λ_max."""
    return norm1(k) / norm1(m)


def free_free_shift(omega2: FloatArray, scale: float) -> float:
    """σ = −SHIFT_FRACTION λ_e from estimated eigenvalues (λ_e the lowest above the
    rigid threshold); −COARSE_SHIFT_RTOL · scale when all of them are rigid.
    """
    elastic = omega2[omega2 > RIGID_RTOL * scale]
    if elastic.size == 0:
        return -COARSE_SHIFT_RTOL * scale
    return -SHIFT_FRACTION * float(elastic.min())


def _m_orthonormalize(vectors: FloatArray, m: sp.spmatrix | FloatArray) -> FloatArray:
    """V L⁻ᵀ with L Lᵀ = Vᵀ M V: Gram–Schmidt in the M inner product, in eigenvalue
    order.  Shift-invert vectors are (K − σM)-orthogonal; when K − σM is ill-conditioned
    their M-orthogonality is only ~ε cond, and this restores it to ε.
    """
    gram = vectors.T @ np.asarray(m @ vectors)
    chol = np.linalg.cholesky(0.5 * (gram + gram.T))
    return cast(FloatArray, sla.solve_triangular(chol, vectors.T, lower=True).T)


def hybrid_dense_modes(k: FloatArray, m: FloatArray, count: int, gep: DenseGEP) -> EigenPairs:
    """The ``count`` lowest pairs of a small dense pencil, K possibly singular.

    A dense generalized symmetric solver ``gep`` is used in two forms joined at
    λ_split = √(λ_e ‖K‖₁/‖M‖₁):

    * the standard form K φ = λ M φ resolves every λ to ~ε λ_max: right for the
      upper part;
    * the inverse form M φ = μ (K − σM) φ, σ = −λ_e/100, resolves the low part (rigid
      and first elastic modes) to ~ε |λ − σ| instead.

    The union is M-orthonormalised in eigenvalue order.
    """
    n = k.shape[0]
    check_count(count, n)
    if count == 0:
        return EigenPairs(np.zeros(0), np.zeros((n, 0)))
    lam, vec = gep(k, m, 0, count - 1)
    scale = eigen_scale(k, m)
    sigma = free_free_shift(lam, scale)
    split = np.sqrt(-sigma / SHIFT_FRACTION * scale)
    n_low = int(np.count_nonzero(lam < split))
    if n_low:
        mu, low = gep(m, k - sigma * m, n - n_low, n - 1)
        order = np.argsort(-mu)
        lam, vec = lam.copy(), vec.copy()
        lam[:n_low] = sigma + 1.0 / mu[order]
        vec[:, :n_low] = low[:, order]
    return EigenPairs(lam, _m_orthonormalize(vec, m))


def _sym(a: FloatArray) -> FloatArray:
    return 0.5 * (a + a.T)


def _is_spd(a: FloatArray) -> bool:
    try:
        np.linalg.cholesky(_sym(a))
    except np.linalg.LinAlgError:
        return False
    return True


def spd_dense_modes(k: FloatArray, m: FloatArray, count: int, gep: DenseGEP) -> EigenPairs:
    """The ``count`` lowest pairs of a dense pencil with K and M SPD.

    ``gep`` is used in two forms joined at λ_split = √(λ_1 λ_max), both computed (no
    scale proxy):

    * the standard form K φ = λ M φ resolves λ_j to ~ε λ_max / λ_j relative: the
      upper part;
    * the inverse form M φ = μ K φ (σ = 0, K SPD) resolves λ_j to ~ε λ_j / λ_1: the
      lower part.

    Each λ_j is then resolved to ≤ ε √(λ_max/λ_1).  The result is M-orthonormalised
    in eigenvalue order.
    """
    n = k.shape[0]
    check_count(count, n)
    if count == 0:
        return EigenPairs(np.zeros(0), np.zeros((n, 0)))
    lam, vec = gep(k, m, 0, n - 1)
    split = np.sqrt(max(float(lam[0]), 0.0) * float(lam[-1]))
    lam, vec = lam[:count].copy(), vec[:, :count].copy()
    n_low = int(np.count_nonzero(lam < split))
    if n_low:
        mu, low = gep(m, k, n - n_low, n - 1)
        order = np.argsort(-mu)
        lam[:n_low] = 1.0 / mu[order]
        vec[:, :n_low] = low[:, order]
    return EigenPairs(lam, _m_orthonormalize(vec, m))


def rigid_dense_modes(k: FloatArray, m: FloatArray, count: int, gep: DenseGEP,
                      rigid: FloatArray) -> DenseModes:
    """The lowest pairs of a free body's dense pencil whose rigid-body motions R
    (n × n_r) are known: no threshold decides which eigenvalue is rigid.

    P = R L⁻ᵀ (LLᵀ = RᵀMR) are the rigid modes (ω² = 0).  The elastic ones solve the
    pencil restricted to the M-orthogonal complement, Q = null((M P)ᵀ):
    (Qᵀ K Q) y = λ (Qᵀ M Q) y, which is SPD (else the body has a zero-energy motion
    besides its rigid ones, a mechanism) and needs no shift (:func:`spd_dense_modes`).
    Round-off makes K P ≠ 0 in a reduced K (e.g. the Schur complement in CB
    coordinates); the pairs are exact for Πᵀ K Π, Π = I − P Pᵀ M, the same K with its
    rigid null space imposed, and ρ measures what that dropped.

    Raises:
        EigenCheckError: the restricted stiffness is not positive definite.
    """
    from fxcb.reduce.verify import EigenCheckError

    n, n_r = rigid.shape
    if not 0 <= n_r <= count <= n:
        raise ValueError(f"modes: {count} requested, with {n_r} rigid-body modes of {n}")
    p = _m_orthonormalize(rigid, m)
    q = np.linalg.qr(m @ p, mode="complete")[0][:, n_r:]
    k_c, m_c = _sym(q.T @ k @ q), _sym(q.T @ m @ q)
    if not _is_spd(k_c):
        raise EigenCheckError(
            f"second-stage: the reduced stiffness has a zero-energy motion besides the "
            f"{n_r} rigid-body motions (a mechanism, or interfaces that leave part of the "
            "body free)")
    elastic = spd_dense_modes(k_c, m_c, count - n_r, gep)
    e = q @ elastic.vectors
    vec = _m_orthonormalize(np.hstack([p, e]), m)
    proj = np.eye(n) - p @ (p.T @ m)
    k_free = _sym(proj.T @ k @ proj)
    rho = None
    mean_axis = float(np.abs(vec[:, :n_r].T @ m @ vec[:, n_r:]).max()) if count > n_r else 0.0
    if count > n_r:
        chol = np.linalg.cholesky(_sym(m))
        rho = float(np.linalg.norm(sla.solve_triangular(chol, k @ p, lower=True))
                    / elastic.omega2[0])
    omega2 = np.concatenate([np.zeros(n_r), elastic.omega2])
    return DenseModes(EigenPairs(omega2, vec, n_r), k_free, rho, mean_axis)


def dense_modes(k: FloatArray, m: FloatArray, count: int, gep: DenseGEP,
                rigid: FloatArray | None = None) -> DenseModes:
    """The lowest pairs of a small dense pencil: with the body's rigid motions by
    :func:`rigid_dense_modes`; a positive-definite K by :func:`spd_dense_modes`; a
    singular K whose rigid motions were not given by :func:`hybrid_dense_modes`
    (which has to tell rigid round-off from elastic eigenvalues by a threshold).
    """
    d = mass_scaling(m)
    k_s, m_s = _sym(d[:, None] * k * d[None, :]), _sym(d[:, None] * m * d[None, :])
    if rigid is not None and rigid.shape[1]:
        sol = rigid_dense_modes(k_s, m_s, count, gep, rigid / d[:, None])
    elif _is_spd(k_s):
        sol = DenseModes(spd_dense_modes(k_s, m_s, count, gep), k_s)
    else:
        sol = DenseModes(hybrid_dense_modes(k_s, m_s, count, gep), k_s)
    # back to the caller's coordinates: φ = D φ', K = D⁻¹ K' D⁻¹ (ρ and the mean-axis
    # error are invariant: Pᵀ M φ and L⁻¹ K P do not change under x = D x')
    pairs = replace(sol.pairs, vectors=d[:, None] * sol.pairs.vectors)
    return replace(sol, pairs=pairs, stiffness=_sym(sol.stiffness / d[:, None] / d[None, :]))


def mass_scaling(m: FloatArray) -> FloatArray:
    """D = diag(M)^(-1/2) (n,): the coordinate scaling x = D x' that gives D M D a unit
    diagonal.

    A reduced pencil mixes coordinates of different kinds and units (interface
    translations [m or mm], rotations [rad], mass-normalised modal amplitudes): in a
    part 1000× smaller M's interface diagonal is 1e-12 of its modal one.  Euclidean
    orthogonal transformations (the rigid complement's QR) and Cholesky tests of the
    unscaled pencil then lose every digit of the small coordinates.  (D K D, D M D)
    has the same eigenvalues, its eigenvectors are D⁻¹ φ, and its coordinates are all
    of unit modal mass: the dense solve no longer depends on the units or the size of
    the part (scaling the part only scales D K D by a constant).  M is SPD, so D is
    real.
    """
    diag = np.asarray(np.diag(m), dtype=float)
    if diag.size and not np.all(diag > 0):
        raise ValueError("the reduced mass matrix has a non-positive diagonal entry")
    return np.asarray(1.0 / np.sqrt(diag), dtype=np.float64)


def check_count(count: int, n: int) -> None:
    """An error naming ``modes`` unless 0 ≤ count ≤ n."""
    if count < 0 or count > n:
        raise ValueError(f"modes: {count} requested, but the problem has {n} DOFs")


