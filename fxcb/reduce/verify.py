"""Checks applied to every eigen solve.

For each retained pair (λ_j, φ_j) of K φ = λ M φ:

* residual      ‖K φ_j − λ_j M φ_j‖₂ / (‖K‖₁ ‖φ_j‖₂)  < RESIDUAL_RTOL
* orthonormality ‖Φᵀ M Φ − I‖_max                      < ORTHONORMALITY_ATOL
* mode-relative residual max(0, ‖r_j‖ − ρ_j) / (λ_j ‖M φ_j‖₂) < MODE_RESIDUAL_RTOL for
  the elastic modes (λ_j > RIGID_RTOL ‖K‖₁/‖M‖₁), where ρ_j = γ ‖ |K||φ_j| + λ_j |M||φ_j| ‖₂,
  γ = (nonzeros per row) · ε, bounds the rounding error of forming r_j at all.  The
  backward error above is lenient for low modes (a 1e-6 error in λ₁ moves it by only
  1e-6 λ₁/λ_max); this one catches that, down to what floating point can resolve;
* no eigenvalue below −RESIDUAL_RTOL · ‖K‖₁/‖M‖₁ (a negative λ beyond round-off means
  an indefinite K or a wrong shift).

Both measures are invariant to a change of units (K and M scaled by constants), so the
thresholds are relative.  A failed check raises :class:`EigenCheckError`.
"""
from __future__ import annotations

import sys
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp

from fxcb.arrays import FloatArray

# 1e-8: a converged Krylov–Schur / LAPACK pair reaches 1e-12 … 1e-15 here; 1e-8 leaves
# room for ill-conditioned shifts while still rejecting an unconverged vector.
RESIDUAL_RTOL = 1e-8
# A backward-stable eigensolver leaves residuals of ~c ε ‖K‖ ‖φ‖; below 100 ε ‖K‖ ‖φ‖
# the mode-relative residual is not judged (ill-conditioned pencils, λ_max/λ₁ ≳ 1e10).
BACKWARD_FLOOR = 100.0
# 1e-6 on the mode-relative residual: an eigenvalue error is quadratic in the vector
# error, so this bounds the relative error of λ_j to ~1e-12.
MODE_RESIDUAL_RTOL = 1e-6
# λ below RIGID_RTOL ‖K‖₁/‖M‖₁ is a rigid-body mode (round-off: ~1e-16 … 1e-14 here).
RIGID_RTOL = 1e-12
# 1e-10: M-orthonormality after the final normalisation is at round-off (~1e-14).
ORTHONORMALITY_ATOL = 1e-10
# ρ = ‖K P‖_{M⁻¹} / λ_e for the M-orthonormal rigid-body vectors P of a free body: the
# coupling between the rigid and the elastic block that round-off in a reduced K leaves
# (the rigid motions are known exactly from the geometry; see
# :func:`fxcb.reduce.backend.rigid_dense_modes`).  Imposing the exact null space drops
# it, which moves each elastic eigenvalue by at most ρ² relative (second-order
# perturbation across the gap λ_e), so ρ < 1e-3 keeps that below the 1e-6 of the
# mode-relative residual check.
RIGID_COUPLING_RTOL = 1e-3


class EigenCheckError(RuntimeError):
    """An eigen solve failed its residual, orthonormality, sign or Sturm check."""


_allow_unverified: ContextVar[bool] = ContextVar("fxcb_allow_unverified", default=False)


@contextmanager
def allow_unverified(enabled: bool = True) -> Iterator[None]:
    """Inside this block a failed check is a loud warning recorded in the check's
    ``failures`` instead of an :class:`EigenCheckError`.
    """
    token = _allow_unverified.set(enabled)
    try:
        yield
    finally:
        _allow_unverified.reset(token)


def _fail(stage: str, message: str, failures: list[str]) -> None:
    text = f"{stage}: {message}"
    if not _allow_unverified.get():
        raise EigenCheckError(text)
    warnings.warn(f"UNVERIFIED {text}", RuntimeWarning, stacklevel=3)
    print(f"fxcb: WARNING: unverified: {text}", file=sys.stderr, flush=True)
    failures.append(text)


@dataclass(frozen=True)
class ModeCheck:
    """Figures of one verified eigen solve.

    Attributes:
        stage: which solve ('fixed-interface', 'second-stage', 'normal-modes', ...).
        count: number of pairs checked.
        max_residual: max_j ‖K φ_j − λ_j M φ_j‖ / (‖K‖ ‖φ_j‖).
        max_mode_residual: max over elastic modes of ‖K φ − λ M φ‖ / (λ ‖M φ‖).
        max_orthonormality_error: ‖Φᵀ M Φ − I‖_max.
        min_omega2_relative: min_j λ_j / (‖K‖₁/‖M‖₁); None for a solve of no pairs
            (k = 0, e.g. a Guyan reduction's fixed-interface stage: no minimum).
        sturm_shift: σ of the Sturm-sequence check (None: not run).
        sturm_count: eigenvalues below σ by the inertia of K − σM.
        sturm_expected: eigenvalues below σ among those found.
        failures: failed checks (only under :func:`allow_unverified`).
        rigid_modes: how many of the pairs are the body's rigid-body motions, known
            from its geometry (ω² = 0 by construction; 0 for a supported body).
        rigid_coupling: ρ = ‖K P‖_{M⁻¹} / λ_e of those rigid vectors P (None: not
            measured, the rigid vectors were exact null vectors of K to the residual
            check's tolerance).
        mean_axis_error: max |Pᵀ M φ_e| over the elastic modes φ_e (P M-orthonormal):
            the mean-axis conditions ∫ρ φ dV = 0 and ∫ρ x × φ dV = 0 (None: no rigid
            vectors).
        sturm_skipped: why the Sturm count was not run (the iterative path, whose
            LDLᵀ factor would not fit in memory); None when it ran or was not asked.
        solver: the K_ii solver that produced the pairs (``reduction.solver``'s value,
            or "iterative" where it was chosen because the factor would not fit);
            None where no K_ii was solved (dense stages).
    """

    stage: str
    count: int
    max_residual: float
    max_mode_residual: float
    max_orthonormality_error: float
    min_omega2_relative: float | None
    sturm_shift: float | None = None
    sturm_count: int | None = None
    sturm_expected: int | None = None
    failures: tuple[str, ...] = ()
    rigid_modes: int = 0
    rigid_coupling: float | None = None
    mean_axis_error: float | None = None
    sturm_skipped: str | None = None
    solver: str | None = None

    def as_dict(self) -> dict[str, float | int | str | list[str] | None]:
        """The figures as a plain dict (for JSON and the model file)."""
        return {
            "stage": self.stage,
            "count": self.count,
            "max_residual": self.max_residual,
            "max_mode_residual": self.max_mode_residual,
            "max_orthonormality_error": self.max_orthonormality_error,
            "min_omega2_relative": self.min_omega2_relative,
            "sturm_shift": self.sturm_shift,
            "sturm_count": self.sturm_count,
            "sturm_expected": self.sturm_expected,
            "failures": list(self.failures),
            "rigid_modes": self.rigid_modes,
            "rigid_coupling": self.rigid_coupling,
            "mean_axis_error": self.mean_axis_error,
            "sturm_skipped": self.sturm_skipped,
            "solver": self.solver,
        }

    @property
    def verified(self) -> bool:
        """Whether every check passed."""
        return not self.failures


def norm1(a: sp.spmatrix | FloatArray) -> float:
    """‖A‖₁, the maximum absolute column sum."""
    if sp.issparse(a):
        return float(abs(a).sum(axis=0).max()) if a.shape[0] else 0.0
    return float(np.abs(a).sum(axis=0).max()) if a.size else 0.0


def _row_nnz(a: sp.spmatrix | FloatArray) -> int:
    if sp.issparse(a):
        return int(np.diff(sp.csr_matrix(a).indptr).max()) if a.shape[0] else 1
    return int(a.shape[1])


@dataclass(frozen=True)
class PairMeasures:
    """Per-pair quantities from which a check is judged, computed by a backend.

    Attributes:
        omega2: λ_j (m,).
        residual: ‖K φ_j − λ_j M φ_j‖₂ (m,).
        phi_norm: ‖φ_j‖₂ (m,).
        m_phi_norm: ‖M φ_j‖₂ (m,).
        rounding: γ ‖ |K||φ_j| + λ_j |M||φ_j| ‖₂ (m,), the rounding floor of the residual.
        gram: Φᵀ M Φ (m × m).
        k_norm, m_norm: ‖K‖₁, ‖M‖₁.
    """

    omega2: FloatArray
    residual: FloatArray
    phi_norm: FloatArray
    m_phi_norm: FloatArray
    rounding: FloatArray
    gram: FloatArray
    k_norm: float
    m_norm: float


def judge(stage: str, q: PairMeasures) -> ModeCheck:
    """Apply the thresholds to backend-computed measures; raise on failure."""
    lam = q.omega2
    if lam.size == 0:
        return ModeCheck(stage, 0, 0.0, 0.0, 0.0, None)
    if not (np.all(np.isfinite(lam)) and np.all(np.isfinite(q.residual))):
        raise EigenCheckError(f"{stage}: non-finite eigenvalues or vectors")
    res = q.residual / (q.k_norm * q.phi_norm)
    scale = q.k_norm / q.m_norm
    elastic = lam > RIGID_RTOL * scale
    # Floor: what forming Kφ can resolve (q.rounding), and at least what any
    # backward-stable solver leaves, BACKWARD_FLOOR ε ‖K‖ ‖φ‖.
    floor = np.maximum(q.rounding, BACKWARD_FLOOR * np.finfo(float).eps * q.k_norm * q.phi_norm)
    mode_res = np.maximum(q.residual[elastic] - floor[elastic], 0.0) / (
        lam[elastic] * q.m_phi_norm[elastic])
    orth = float(np.max(np.abs(q.gram - np.eye(lam.size))))
    lowest = float(lam.min() / scale)
    check = ModeCheck(stage, int(lam.size), float(res.max()),
                      float(mode_res.max()) if mode_res.size else 0.0, orth, lowest)
    failures: list[str] = []
    if check.max_residual > RESIDUAL_RTOL:
        worst = int(np.argmax(res))
        _fail(stage, f"mode {worst + 1} residual {check.max_residual:.2e} exceeds "
                     f"{RESIDUAL_RTOL:.0e}", failures)
    if check.max_mode_residual > MODE_RESIDUAL_RTOL:
        worst = int(np.flatnonzero(elastic)[np.argmax(mode_res)])
        _fail(stage, f"mode {worst + 1} mode-relative residual {check.max_mode_residual:.2e} "
                     f"exceeds {MODE_RESIDUAL_RTOL:.0e}", failures)
    if orth > ORTHONORMALITY_ATOL:
        _fail(stage, f"‖ΦᵀMΦ − I‖_max = {orth:.2e} exceeds {ORTHONORMALITY_ATOL:.0e}", failures)
    if lowest < -RESIDUAL_RTOL:
        _fail(stage, f"negative eigenvalue {lam.min():.3e} beyond round-off (indefinite K?)",
              failures)
    return replace(check, failures=tuple(failures))


def sturm_shift(omega2: FloatArray, keep: int) -> float:
    """σ for the Sturm check of the ``keep`` lowest of the computed ``omega2``: half way
    to the next computed eigenvalue, or 1e-3 above the last one.  Rigid modes (ω² ≈ 0,
    possibly −round-off) stay below any σ > 0.
    """
    lam = np.asarray(omega2)
    top = float(lam[keep - 1])
    if keep < lam.size:
        return 0.5 * (top + float(lam[keep]))
    return top + 1e-3 * max(abs(top), 1e-300)


def with_sturm(check: ModeCheck, shift: float, found: int | None, expected: int,
               skipped: str | None = None) -> ModeCheck:
    """Record the Sturm-sequence count (inertia of K − σM) and require it to equal the
    number of computed eigenvalues below σ: no mode missed, none spurious.
    ``found=None`` records that the backend could not count (no failure), ``skipped``
    why (e.g. its factor would not fit in memory).
    """
    failures = list(check.failures)
    if found is not None and found != expected:
        _fail(check.stage, f"Sturm count {found} eigenvalues below σ = {shift:.6g}, but "
                           f"{expected} were found (a mode is "
                           f"{'missing' if found > expected else 'spurious'})", failures)
    return replace(check, sturm_shift=float(shift), sturm_count=found,
                   sturm_expected=int(expected), failures=tuple(failures),
                   sturm_skipped=skipped if found is None else None)


def with_rigid(check: ModeCheck, n_rigid: int, mean_axis_error: float,
               coupling: float | None = None) -> ModeCheck:
    """Record the rigid-body modes of a free body and judge them: the elastic modes
    satisfy the mean-axis conditions (M-orthogonal to the rigid motions) to
    ORTHONORMALITY_ATOL, and the rigid/elastic coupling ρ left by round-off is below
    RIGID_COUPLING_RTOL.
    """
    failures = list(check.failures)
    if mean_axis_error > ORTHONORMALITY_ATOL:
        _fail(check.stage, f"mean-axis conditions: max |Pᵀ M φ| = {mean_axis_error:.2e} "
                           f"exceeds {ORTHONORMALITY_ATOL:.0e}", failures)
    if coupling is not None and not coupling < RIGID_COUPLING_RTOL:
        _fail(check.stage, f"rigid-body motions: coupling to the elastic modes "
                           f"{coupling:.2e} exceeds {RIGID_COUPLING_RTOL:.0e} of λ_e (the "
                           "reduced stiffness is not force-free under rigid motion)", failures)
    return replace(check, rigid_modes=int(n_rigid), rigid_coupling=coupling,
                   mean_axis_error=float(mean_axis_error), failures=tuple(failures))


def dense_count_below(k: FloatArray, m: FloatArray, shift: float) -> int:
    """Eigenvalues of (K, M) below σ: negative eigenvalues of K − σM (Sylvester), of
    D (K − σM) D with D = diag(M)^(-1/2) (a congruence: the same inertia), so that the
    count does not depend on the units of the coordinates
    (:func:`fxcb.reduce.backend.mass_scaling`).
    """
    mm = np.asarray(m, dtype=float)
    diag = np.diag(mm)
    d = 1.0 / np.sqrt(diag) if diag.size and np.all(diag > 0) else np.ones(diag.size)
    a = d[:, None] * (np.asarray(k) - shift * mm) * d[None, :]
    return int(np.count_nonzero(np.linalg.eigvalsh(0.5 * (a + a.T)) < 0.0))


def check_modes(k: sp.spmatrix | FloatArray, m: sp.spmatrix | FloatArray,
                vectors: FloatArray, omega2: FloatArray, stage: str) -> ModeCheck:
    """Verify eigenpairs of scipy/numpy matrices; raise :class:`EigenCheckError` naming
    the stage on failure.
    """
    phi = np.asarray(vectors)
    lam = np.asarray(omega2)
    if phi.ndim != 2 or phi.shape[1] != lam.size:
        raise EigenCheckError(f"{stage}: {lam.size} eigenvalues for vectors of shape {phi.shape}")
    if lam.size == 0:
        return judge(stage, PairMeasures(lam, lam, lam, lam, lam, np.zeros((0, 0)), 1.0, 1.0))
    kphi = np.asarray(k @ phi)
    mphi = np.asarray(m @ phi)
    gamma = _row_nnz(k) * np.finfo(float).eps
    aphi = np.abs(phi)
    rounding = gamma * np.linalg.norm(np.asarray(abs(k) @ aphi) + np.asarray(abs(m) @ aphi) * lam,
                                      axis=0)
    return judge(stage, PairMeasures(
        omega2=lam, residual=np.linalg.norm(kphi - mphi * lam, axis=0),
        phi_norm=np.linalg.norm(phi, axis=0), m_phi_norm=np.linalg.norm(mphi, axis=0),
        rounding=rounding, gram=phi.T @ mphi, k_norm=norm1(k), m_norm=norm1(m)))
