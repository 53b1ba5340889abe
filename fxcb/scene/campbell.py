"""The Campbell diagram of a stored body: its frequencies against a constant rotation
rate Ω about an axis through one of its interfaces.

In the rotating frame the free, undamped motion of the elastic coordinates is
(:mod:`fxcb.scene.rotating`, with Ω constant: no Euler terms, and the centrifugal load
only shifts the equilibrium)

    M̄ p̈ + Ω G ṗ + (K̄ + Ω² (K_soft + K_G)) p = 0,

with the Coriolis (gyroscopic, skew) G, the spin softening K_soft (≤ 0) and the
geometric stiffening K_G of the centrifugal prestress (the model file's unit states
combined by :func:`fxcb.modelio.prestress.combine`).  In the decoupled coordinates of
:func:`fxcb.scene.system.build` (M̄ = I) the state-space matrix

    A(Ω) = [[0, I], [−K(Ω), −Ω G]]

has eigenvalues λ = ±iω for a stable conservative system; the frequencies are
ω / 2π of the r eigenvalues with Im λ ≥ 0 (a divergent mode, K(Ω) no longer positive,
shows as 0 Hz).  Modes are followed from one rate to the next by the MAC of their
displacement eigenvectors (|aᴴb|² / (|a|² |b|²)), so a curve keeps its mode where
two cross.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fxcb.arrays import FloatArray
from fxcb.modelio import FlexibleBody
from fxcb.scene.system import ModalSystem


@dataclass(frozen=True)
class Campbell:
    """Frequencies against the rotation rate.

    Attributes:
        rates: (n,) Ω [rad/s].
        frequencies_hz: (n, r) frequency of each tracked mode at each rate [Hz]; column
            j is the mode that is j-th at the first rate.
        axis: (3,) unit rotation axis (body frame).
        joint: Interface the axis passes through.
        terms: The terms included ("geometric stiffening", "spin softening",
            "Coriolis").
    """

    rates: FloatArray
    frequencies_hz: FloatArray
    axis: FloatArray
    joint: str
    terms: tuple[str, ...]


def _mac(a: FloatArray, b: FloatArray) -> FloatArray:
    num = np.abs(a.conj().T @ b) ** 2
    den = np.outer(np.sum(np.abs(a) ** 2, axis=0), np.sum(np.abs(b) ** 2, axis=0))
    return np.asarray(num / np.where(den > 0, den, 1.0))


def campbell(body: FlexibleBody, rates: FloatArray, axis: FloatArray | None = None,
             joint: str | None = None, stiffening: bool = True, softening: bool = True,
             coriolis: bool = True, system: ModalSystem | None = None) -> Campbell:
    """The frequencies of ``body`` rotating at each of ``rates`` (module docstring).

    Args:
        body: The stored model (with ``geometric_stiffness`` unless ``stiffening`` is
            off).
        rates: Rotation rates Ω [rad/s].
        axis: Rotation axis (3,), normalised here; default z.
        joint: The interface the axis passes through; default the first.
        stiffening: Include the geometric stiffening K_G.
        softening: Include the spin softening K_soft.
        coriolis: Include the Coriolis coupling G.
        system: The decoupled body to use (a scene's, with its joints); default
            :func:`fxcb.scene.system.build` of ``body``.

    Raises:
        ValueError: an unknown joint, a zero axis, a 2D body about an in-plane axis,
            or a model without geometric stiffness while ``stiffening`` is on.
    """
    from scipy.optimize import linear_sum_assignment

    from fxcb.scene.rotating import RotatingTerms
    from fxcb.scene.system import build

    n = np.array([0.0, 0.0, 1.0]) if axis is None else np.asarray(axis, float).reshape(3)
    if not np.linalg.norm(n) > 0:
        raise ValueError("--axis: the rotation axis must be a non-zero vector")
    n = n / np.linalg.norm(n)
    if not body.interface_names:
        raise ValueError(f"{body.name}: the model has no interface for the axis to pass through")
    name = joint or body.interface_names[0]
    if name not in body.interface_names:
        raise ValueError(f"--about: no interface {name!r} (the model has "
                         f"{', '.join(body.interface_names)})")
    system = system if system is not None else build(body)
    position = np.asarray(body.interface_positions[body.interface_names.index(name)], float)
    terms = RotatingTerms.build(system, n, position, stiffening)
    r = system.size
    k0 = np.diag(system.omega2)
    k2 = np.zeros((r, r))
    if softening:
        k2 += terms.softening
    if stiffening:
        k2 += terms.stiffening
    g = terms.coriolis if coriolis else np.zeros((r, r))
    rates = np.asarray(rates, float)
    freqs = np.zeros((rates.size, r))
    prev: FloatArray | None = None
    for i, w in enumerate(rates):
        a = np.block([[np.zeros((r, r)), np.eye(r)], [-(k0 + w**2 * k2), -w * g]])
        lam, vec = np.linalg.eig(a)
        order = np.argsort(-lam.imag)[:r]          # Im λ ≥ 0, highest first
        order = order[np.argsort(lam[order].imag)]
        f = np.clip(lam[order].imag, 0.0, None) / (2 * np.pi)
        shapes = vec[:r, order]
        if prev is not None:                       # column j continues curve j
            rows, cols = linear_sum_assignment(-_mac(prev, shapes))
            pick = cols[np.argsort(rows)]
            f, shapes = f[pick], shapes[:, pick]
        freqs[i] = f
        prev = shapes
    included = tuple(t for t, on in (("geometric stiffening", stiffening),
                                     ("spin softening", softening),
                                     ("Coriolis", coriolis)) if on)
    return Campbell(rates=rates, frequencies_hz=freqs, axis=n, joint=name, terms=included)
