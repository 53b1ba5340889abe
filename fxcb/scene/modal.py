"""Piecewise-exact integration of decoupled damped modal oscillators.

Each modal coordinate obeys

    η̈ + c η̇ + ω² η = g(t),     g linear on every step [t_n, t_n + h].

With the state x = (η, η̇) and the augmented matrix (van Loan)

    F = [[0, 1, 0, 0], [−ω², −c, 1, 0], [0, 0, 0, 1], [0, 0, 0, 0]],   E = exp(F h),

one step is exact:  x_{n+1} = A x_n + Γ₀ g_n + Γ₁ g_{n+1},  A = E[:2, :2],
Γ₁ = E[:2, 3] / h, Γ₀ = E[:2, 2] − Γ₁.  This holds for any c ≥ 0 and ω ≥ 0
(rigid modes, over-damping) without case distinctions.

The recursion is a linear time-invariant filter, so it runs in compiled code: with
w_n = x_n − Γ₁ g_n, w_{n+1} = A w_n + B g_n (B = A Γ₁ + Γ₀), and

    η_n = [zero-state response of (A, B, e₁)](g)_n + Γ₁[0] g_n + e₁ᵀ Aⁿ w₀,

the first term by ``scipy.signal.lfilter`` with the transfer function
e₁ᵀ adj(zI − A) B / det(zI − A), the last from the same characteristic recursion
s_{n+2} = tr A s_{n+1} − det A s_n started from s_{−1}, s_{−2}.  Cost: a few
``lfilter`` passes of length n per mode (O(n r), no Python loop over steps).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fxcb.arrays import FloatArray


@dataclass(frozen=True)
class StepMatrices:
    """Exact one-step matrices of every mode: A (r, 2, 2), Γ₀, Γ₁ (r, 2)."""

    a: FloatArray
    g0: FloatArray
    g1: FloatArray


def step_matrices(omega2: FloatArray, damping: FloatArray, h: float) -> StepMatrices:
    """A, Γ₀, Γ₁ for modes with ω² (r,) [rad²/s²], damping c (r,) [1/s], step h [s]."""
    from scipy.linalg import expm

    r = omega2.size
    a = np.empty((r, 2, 2))
    g0 = np.empty((r, 2))
    g1 = np.empty((r, 2))
    for j in range(r):
        f = np.zeros((4, 4))
        f[0, 1] = 1.0
        f[1, 0], f[1, 1], f[1, 2] = -omega2[j], -damping[j], 1.0
        f[2, 3] = 1.0
        e = expm(f * h)
        a[j] = e[:2, :2]
        g1[j] = e[:2, 3] / h
        g0[j] = e[:2, 2] - g1[j]
    return StepMatrices(a, g0, g1)


def integrate(omega2: FloatArray, damping: FloatArray, h: float, forcing: FloatArray,
              eta0: FloatArray | None = None, eta_dot0: FloatArray | None = None
              ) -> tuple[FloatArray, FloatArray]:
    """Exact response of decoupled modes to forcing sampled on the time grid.

    Args:
        omega2: ω² (r,) [rad²/s²].
        damping: c (r,) [1/s] (c = 2ζω for modal damping).
        h: time step [s].
        forcing: g (n + 1, r) at t_k = k h, linear in between [force/mass units].
        eta0: initial η (r,) (default 0).
        eta_dot0: initial η̇ (r,) (default 0).

    Returns:
        η and η̇, each (n + 1, r), at the grid times.
    """
    from scipy.signal import lfilter

    g = np.asarray(forcing, float)
    n1, r = g.shape
    eta0 = np.zeros(r) if eta0 is None else np.asarray(eta0, float)
    eta_dot0 = np.zeros(r) if eta_dot0 is None else np.asarray(eta_dot0, float)
    sm = step_matrices(np.asarray(omega2, float), np.asarray(damping, float), h)
    eta = np.empty((n1, r))
    vel = np.empty((n1, r))
    zeros = np.zeros(n1)
    for j in range(r):
        a, g0, g1 = sm.a[j], sm.g0[j], sm.g1[j]
        b = a @ g1 + g0
        tr, det = a[0, 0] + a[1, 1], a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
        den = np.array([1.0, -tr, det])
        num_q = np.array([0.0, b[0], -a[1, 1] * b[0] + a[0, 1] * b[1]])
        num_v = np.array([0.0, b[1], a[1, 0] * b[0] - a[0, 0] * b[1]])
        gj = g[:, j]
        q = lfilter(num_q, den, gj) + g1[0] * gj
        v = lfilter(num_v, den, gj) + g1[1] * gj
        w0 = np.array([eta0[j], eta_dot0[j]]) - g1 * gj[0]
        if np.any(w0 != 0.0):
            # the free response A^k w0 by its recurrence x_k = tr x_{k-1} - det x_{k-2}
            # (Cayley-Hamilton), started from x_0 = w0 and x_1 = A w0: an impulse
            # response, with no inverse of A (which underflows to 0 for a mode damped
            # out within one step: e^(-ζωh) below the smallest double)
            w1 = a @ w0
            impulse = zeros.copy()
            impulse[0] = 1.0
            q += lfilter([w0[0], w1[0] - tr * w0[0]], den, impulse)
            v += lfilter([w0[1], w1[1] - tr * w0[1]], den, impulse)
        eta[:, j] = q
        vel[:, j] = v
    return eta, vel
