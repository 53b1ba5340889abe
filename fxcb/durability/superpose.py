"""Superposition of unit load cases into a load history (the quasi-static method of
nCode and other durability tools).

A linear static body under loads that vary slowly against its first natural frequency
has, at every instant, the static response to the loads of that instant.  With the
responses σ_i to unit load cases i = 1 … n (one unit force, one unit moment, one
unit acceleration, … each solved once, e.g. with ``fxcb static``) and the load
history L_i(t) (the load of case i at time t, in the unit of that case),

    σ(t) = Σ_i L_i(t) σ_i,

for stress, strain or displacement alike (any field linear in the loads; not von
Mises or principal stresses, which are derived from the superposed tensor).
Numpy only; no other fxcb module.
"""
from __future__ import annotations

from typing import cast

import numpy as np

from fxcb.arrays import FloatArray

__all__ = ["superpose"]


def superpose(unit_cases: FloatArray, history: FloatArray) -> FloatArray:
    """σ(t) = Σ_i L_i(t) σ_i for every time step.

    Args:
        unit_cases: (n_cases, …) the field of each unit load case, any trailing shape
            (e.g. (n_cases, n_nodes, n_v) Voigt stresses [stress per unit load]).
        history: (n_steps, n_cases) the load of each case at each step [unit of the
            case], or (n_cases,) for one state.

    Returns:
        (n_steps, …) the superposed fields (or (…) for a one-state ``history``)
        [stress].

    Raises:
        ValueError: naming ``unit_cases`` or ``history`` when the shapes disagree or a
            value is not finite.
    """
    cases = np.asarray(unit_cases, float)
    hist = np.asarray(history, float)
    if cases.ndim < 1:
        raise ValueError("unit_cases: expected an array (n_cases, …), got a scalar")
    single = hist.ndim == 1
    hist = np.atleast_2d(hist)
    if hist.ndim != 2:
        raise ValueError(f"history: expected (n_steps, n_cases), got shape {hist.shape}")
    if hist.shape[1] != cases.shape[0]:
        raise ValueError(f"history: {hist.shape[1]} load cases per step, unit_cases has "
                         f"{cases.shape[0]}")
    if not np.all(np.isfinite(hist)):
        raise ValueError("history: a value is not finite")
    if not np.all(np.isfinite(cases)):
        raise ValueError("unit_cases: a value is not finite")
    n = cases.shape[0]
    width = int(np.prod(cases.shape[1:], dtype=np.int64))
    out = (hist @ cases.reshape(n, width)).reshape((hist.shape[0], *cases.shape[1:]))
    return cast(FloatArray, out[0] if single else out)
