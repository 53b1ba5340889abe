"""Newmark average-acceleration integration (β = 1/4, γ = 1/2).

Of a linear system with time-varying coefficients,

    M η̈ + C(t) η̇ + K(t) η = f(t),

the coefficients given as constant matrices times scalar histories:
C(t) = C₀ + Σ_i c_i(t) C_i, K(t) = K₀ + Σ_i k_i(t) K_i.  Unconditionally stable
for constant coefficients, second order, no numerical damping (Newmark 1959;
Hughes, The Finite Element Method, 2000, §9.1).  One r × r solve per step.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from fxcb.arrays import FloatArray

BETA, GAMMA = 0.25, 0.5


def integrate(mass: FloatArray, c0: FloatArray, k0: FloatArray,
              c_terms: Sequence[tuple[FloatArray, FloatArray]],
              k_terms: Sequence[tuple[FloatArray, FloatArray]],
              forcing: FloatArray, h: float,
              eta0: FloatArray | None = None, eta_dot0: FloatArray | None = None,
              progress: Callable[[float], None] | None = None
              ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Integrate on the grid t_k = k h.

    Args:
        mass: M (r, r).
        c0: constant part of C (r, r).
        k0: constant part of K (r, r).
        c_terms: (history (n + 1,), matrix (r, r)) pairs added to C.
        k_terms: (history (n + 1,), matrix (r, r)) pairs added to K.
        forcing: f (n + 1, r).
        h: step [s].
        eta0: initial η (default 0).
        eta_dot0: initial η̇ (default 0).
        progress: called with the completed fraction about every 10 %.

    Returns:
        η, η̇, η̈, each (n + 1, r).
    """
    n1, r = forcing.shape
    eta = np.empty((n1, r))
    vel = np.empty((n1, r))
    acc = np.empty((n1, r))

    def c_at(k: int) -> FloatArray:
        c = c0.copy()
        for hist, mat in c_terms:
            if hist[k] != 0.0:
                c += hist[k] * mat
        return c

    def k_at(k: int) -> FloatArray:
        km = k0.copy()
        for hist, mat in k_terms:
            if hist[k] != 0.0:
                km += hist[k] * mat
        return km

    eta[0] = 0.0 if eta0 is None else eta0
    vel[0] = 0.0 if eta_dot0 is None else eta_dot0
    acc[0] = np.linalg.solve(mass, forcing[0] - c_at(0) @ vel[0] - k_at(0) @ eta[0])
    a0, a1 = 1.0 / (BETA * h * h), GAMMA / (BETA * h)
    a2, a3 = 1.0 / (BETA * h), 1.0 / (2 * BETA) - 1.0
    a4, a5 = GAMMA / BETA - 1.0, h * (GAMMA / (2 * BETA) - 1.0)
    tick = max(1, (n1 - 1) // 10)
    for k in range(n1 - 1):
        c, km = c_at(k + 1), k_at(k + 1)
        p, v, a = eta[k], vel[k], acc[k]
        rhs = forcing[k + 1] + mass @ (a0 * p + a2 * v + a3 * a) + c @ (a1 * p + a4 * v + a5 * a)
        p1 = np.linalg.solve(km + a1 * c + a0 * mass, rhs)
        a_new = a0 * (p1 - p) - a2 * v - a3 * a
        eta[k + 1] = p1
        acc[k + 1] = a_new
        vel[k + 1] = v + h * ((1 - GAMMA) * a + GAMMA * a_new)
        if progress is not None and (k + 1) % tick == 0:
            progress((k + 1) / (n1 - 1))
    return eta, vel, acc
