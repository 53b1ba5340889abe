"""The prestress (centrifugal stiffening) states stored beside the model: their keys,
unit loads and how they combine; the contract of the model file's optional
``/geometric_stiffness`` group (:mod:`fxcb.modelio.hdf5`).

A body rotating with angular velocity ω about an axis through c carries, in its
rotating frame, the centrifugal body force per unit mass

    b(x) = −ω × (ω × (x − c)) = B (x − c),      B = |ω|² I − ω ωᵀ  (symmetric).

Linear in B and in c, so every prestress state follows from a few unit states:

* ``rotation_ab``: body force per unit mass b = E_ab x with E_aa = e_a e_aᵀ and
  E_ab = e_a e_bᵀ + e_b e_aᵀ (a < b), i.e. b = e_a x_a, resp. e_a x_b + e_b x_a;
* ``acceleration_d``: uniform body force per unit mass b = e_d (a unit gravity).

For each, the static problem K u = f_b is solved with the model's reference
conditions as supports (they remove all rigid motion, so K_r is positive definite),
the Cauchy stress σ⁰ = λ tr ε(u) I + 2 μ ε(u) is formed, and the geometric stiffness

    k_G(w, v) = ∫ σ⁰_ij ∂_i w_k ∂_j v_k t dx     (t = thickness in 2D, 1 in 3D)

is assembled with DOLFINx and projected onto the basis, K̄_G = Φᵀ K_G Φ (r × r,
[N/m per unit of the load], i.e. per (rad/s)² or per m/s²); that solve is
:func:`fxcb.assemble.prestress.prestress_stiffness`.
:func:`combine` rebuilds K̄_G for any rotation and gravity.  In 2D (plane stress)
only the in-plane components exist (rotation about z).
"""
from __future__ import annotations

import numpy as np

from fxcb.arrays import FloatArray

AXES = "xyz"


def keys(gdim: int) -> tuple[str, ...]:
    """The unit load states stored for a ``gdim``-dimensional body."""
    rot = [f"rotation_{AXES[a]}{AXES[b]}" for a in range(gdim) for b in range(a, gdim)]
    return tuple(rot) + tuple(f"acceleration_{AXES[d]}" for d in range(gdim))


def unit_load(key: str, gdim: int) -> tuple[FloatArray, FloatArray]:
    """(E, c) of the body force per unit mass b(x) = E x + c of a stored key."""
    e = np.zeros((gdim, gdim))
    c = np.zeros(gdim)
    kind, axes = key.split("_")
    idx = [AXES.index(ch) for ch in axes]
    if kind == "rotation":
        a, b = idx
        e[a, b] = 1.0
        e[b, a] = 1.0
    elif kind == "acceleration":
        c[idx[0]] = 1.0
    else:
        raise ValueError(f"geometric_stiffness: unknown key {key!r}")
    return e, c


def combine(geometric: dict[str, FloatArray], gdim: int, omega: FloatArray | None = None,
            centre: FloatArray | None = None, gravity: FloatArray | None = None) -> FloatArray:
    """K̄_G for a rotation ω about an axis through ``centre`` plus a uniform body
    force per unit mass ``gravity`` (both in the body frame).

    Args:
        geometric: the stored unit states (:func:`keys`), each (r, r).
        gdim: 2 or 3.
        omega: angular velocity (3,) [rad/s]; in 2D only ω_z may be non-zero.
        centre: a point of the axis (gdim,) [length].
        gravity: body force per unit mass (gdim,) [m/s²].

    Returns:
        K̄_G (r, r): the geometric stiffness of that prestress.

    Raises:
        ValueError: a needed state is missing from the model, or a 2D body is given a
            rotation about an in-plane axis.
    """
    missing = [k for k in keys(gdim) if k not in geometric]
    if missing:
        raise ValueError(f"geometric_stiffness: the model file has no {', '.join(missing)}")
    r = next(iter(geometric.values())).shape[0]
    out = np.zeros((r, r))
    body = np.zeros(gdim)
    if omega is not None:
        w = np.asarray(omega, float).reshape(3)
        if gdim == 2 and np.any(w[:2] != 0.0):
            raise ValueError("motion.axis: a 2D (in-plane) model can only rotate about z")
        bmat = (w @ w) * np.eye(3) - np.outer(w, w)
        bmat = bmat[:gdim, :gdim]
        for a in range(gdim):
            for b in range(a, gdim):
                out += bmat[a, b] * geometric[f"rotation_{AXES[a]}{AXES[b]}"]
        c = np.zeros(gdim) if centre is None else np.asarray(centre, float).reshape(gdim)
        body -= bmat @ c
    if gravity is not None:
        body += np.asarray(gravity, float).reshape(gdim)
    for d in range(gdim):
        if body[d] != 0.0:
            out += body[d] * geometric[f"acceleration_{AXES[d]}"]
    return out


def with_signs(geometric: dict[str, FloatArray], sign: FloatArray) -> dict[str, FloatArray]:
    """The states for modes whose signs were flipped by ``sign`` (r,): S K̄_G S."""
    s = np.multiply.outer(sign, sign)
    return {k: v * s for k, v in geometric.items()}


def unit_loads(gdim: int) -> tuple[tuple[str, FloatArray, FloatArray], ...]:
    """(key, E, c) of every stored state of a ``gdim``-dimensional body, in
    :func:`keys` order.
    """
    return tuple((k, *unit_load(k, gdim)) for k in keys(gdim))
