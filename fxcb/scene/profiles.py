"""Time profiles of loads and of the prescribed rotation rate (numpy, vectorised).

A load is a fixed vector times a scalar profile s(t) [-]:

* ``step``:     s = 1 for t ≥ start, 0 before;
* ``ramp``:     s rises linearly from 0 at ``start`` to 1 at ``start + duration``;
* ``harmonic``: s = sin(2π f (t − start) + φ) for t ≥ start;
* ``table``:    s piecewise linear through the (t, s) pairs, constant beyond them.

The integrators take the forcing piecewise linear between the time steps; that is
exact for a step or a ramp whose break points lie on the time grid, and for a table
sampled on it.

The rotation rate Ω(t) [rad/s] (:class:`RateProfile`):

* ``constant``: Ω = rate;
* ``ramp``:     Ω = rate · t / ramp_time up to ramp_time, then rate;
* ``spin-up``:  the smooth spin-up of Kane, Ryan & Banerjee (J. Guidance 10(2), 1987),
  Ω = (Ω_s/T) (t − (T/2π) sin(2π t/T)) for t < T, then Ω_s: Ω̇ = (Ω_s/T)(1 − cos 2πt/T)
  starts and ends at zero;
* ``table``:    Ω piecewise linear through (t, Ω) pairs.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np

from fxcb.arrays import FloatArray

LOAD_KINDS = ("step", "ramp", "harmonic", "table")
RATE_KINDS = ("constant", "ramp", "spin-up", "table")


@dataclass(frozen=True)
class Profile:
    """A scalar load profile s(t) [-] (see the module docstring).

    Attributes:
        kind: one of :data:`LOAD_KINDS`.
        start: t₀ [s] (step, ramp, harmonic).
        duration: ramp length [s].
        frequency_hz: harmonic frequency f [Hz].
        phase_deg: harmonic phase φ [deg].
        table: ((t, s), …) pairs with increasing t (table).
    """

    kind: str = "step"
    start: float = 0.0
    duration: float = 0.0
    frequency_hz: float = 0.0
    phase_deg: float = 0.0
    table: tuple[tuple[float, float], ...] = ()

    def __call__(self, t: FloatArray) -> FloatArray:
        """The load factor s(t) at the times ``t``."""
        t = np.asarray(t, float)
        if self.kind == "step":
            return (t >= self.start).astype(float)
        if self.kind == "ramp":
            if self.duration <= 0.0:
                return (t >= self.start).astype(float)
            return np.clip((t - self.start) / self.duration, 0.0, 1.0)
        if self.kind == "harmonic":
            phase = np.deg2rad(self.phase_deg)
            s = np.sin(2 * np.pi * self.frequency_hz * (t - self.start) + phase)
            return np.where(t >= self.start, s, 0.0)
        if self.kind == "table":
            tt, ss = np.array(self.table, float).T
            return np.interp(t, tt, ss)
        raise ValueError(f"profile: unknown kind {self.kind!r}")


@dataclass(frozen=True)
class RateProfile:
    """A prescribed rotation rate Ω(t) [rad/s], its derivative and the angle.

    Attributes:
        kind: one of :data:`RATE_KINDS`.
        rate: final (or constant) rate Ω_s [rad/s].
        ramp_time: T [s] (ramp, spin-up).
        table: ((t, Ω), …) pairs (table).
    """

    kind: str = "constant"
    rate: float = 0.0
    ramp_time: float = 0.0
    table: tuple[tuple[float, float], ...] = ()

    def omega(self, t: FloatArray) -> FloatArray:
        """The rotation rate Ω(t) [rad/s]."""
        t = np.asarray(t, float)
        big_t = self.ramp_time
        if self.kind == "constant":
            return np.full_like(t, self.rate)
        if self.kind == "ramp":
            return self.rate * np.clip(t / big_t, 0.0, 1.0) if big_t > 0 else np.full_like(t, self.rate)
        if self.kind == "spin-up":
            tc = np.clip(t, 0.0, big_t)
            w = self.rate / big_t * (tc - big_t / (2 * np.pi) * np.sin(2 * np.pi * tc / big_t))
            return np.where(t >= big_t, self.rate, w)
        tt, ww = np.array(self.table, float).T
        return np.interp(t, tt, ww)

    def omega_dot(self, t: FloatArray) -> FloatArray:
        """The angular acceleration dΩ/dt [rad/s²]."""
        t = np.asarray(t, float)
        big_t = self.ramp_time
        if self.kind == "constant":
            return np.zeros_like(t)
        if self.kind == "ramp":
            return np.where((t >= 0) & (t < big_t), self.rate / big_t, 0.0) if big_t > 0 \
                else np.zeros_like(t)
        if self.kind == "spin-up":
            a = self.rate / big_t * (1 - np.cos(2 * np.pi * t / big_t))
            return np.where((t >= 0) & (t < big_t), a, 0.0)
        tt, ww = np.array(self.table, float).T
        slopes = np.diff(ww) / np.diff(tt)
        idx = np.searchsorted(tt, t, side="right") - 1
        inside = (idx >= 0) & (idx < slopes.size)
        return np.where(inside, slopes[np.clip(idx, 0, slopes.size - 1)], 0.0)

    def angle(self, t: FloatArray) -> FloatArray:
        """θ(t) = ∫₀ᵗ Ω dt [rad] (closed form; trapezoidal for a table)."""
        t = np.asarray(t, float)
        big_t, w = self.ramp_time, self.rate
        if self.kind == "constant":
            return w * t
        if self.kind == "ramp":
            if big_t <= 0:
                return w * t
            tc = np.clip(t, 0.0, big_t)
            return w * tc**2 / (2 * big_t) + w * np.clip(t - big_t, 0.0, None)
        if self.kind == "spin-up":
            tc = np.clip(t, 0.0, big_t)
            k = big_t / (2 * np.pi)
            inside = w / big_t * (tc**2 / 2 + k**2 * (np.cos(tc / k) - 1))
            return cast(FloatArray, inside + w * np.clip(t - big_t, 0.0, None))
        grid = np.union1d(np.array(self.table, float)[:, 0], t)
        cum = np.concatenate([[0.0], np.cumsum(np.diff(grid) * 0.5 *
                                               (self.omega(grid[1:]) + self.omega(grid[:-1])))])
        return np.interp(t, grid, cum - np.interp(0.0, grid, cum))

    def max_rate(self, t_end: float) -> float:
        """The largest |Ω| reached up to ``t_end`` [rad/s]."""
        grid = np.linspace(0.0, t_end, 2001)
        if self.kind == "table":
            grid = np.union1d(grid, [p[0] for p in self.table if 0.0 <= p[0] <= t_end])
        return float(np.max(np.abs(self.omega(grid))))

    def accelerates(self, t_end: float) -> bool:
        """True when Ω̇ ≠ 0 somewhere in [0, t_end]."""
        if self.kind == "constant":
            return False
        if self.kind in ("ramp", "spin-up"):
            return self.rate != 0.0 and self.ramp_time > 0.0
        grid = np.array([p[0] for p in self.table])
        mid = 0.5 * (grid[1:] + grid[:-1])
        mid = mid[mid <= t_end]
        return bool(np.any(self.omega_dot(mid) != 0.0))
