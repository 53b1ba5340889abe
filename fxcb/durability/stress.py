"""Stress histories of a reduced body: σ(x, t) = Σ_j q_j(t) σ_j(x).

Stress shapes σ_j are stored per node in Voigt order (:data:`VOIGT_3D`:
xx, yy, zz, yz, xz, xy in 3D; :data:`VOIGT_2D`: xx, yy, xy in 2D plane stress), shape
(n_nodes, n_v, r) for r generalized coordinates, in the stress unit of the model's unit
system (Pa for SI, MPa for mm-t-s).  The tensor is linear in q; von Mises and the
principal stresses are not, so they are formed per time step from the tensor, never
combined from modal von Mises values.

The full field of a long history does not fit in memory (10⁵ steps × 10⁵ nodes × 6
components is 480 GB); :func:`history_chunks` yields it node block by node block, each
block of at most ``max_bytes``.
"""
from __future__ import annotations

from collections.abc import Iterator
from typing import cast

import numpy as np

from fxcb.arrays import FloatArray, IndexArray

VOIGT_3D: tuple[str, ...] = ("xx", "yy", "zz", "yz", "xz", "xy")
VOIGT_2D: tuple[str, ...] = ("xx", "yy", "xy")

#: Strain components (tensor components, ε_ij = γ_ij / 2).  3D as the stress; 2D plane
#: stress adds the out-of-plane ε_zz = −ν/(1−ν)(ε_xx + ε_yy), which is not zero.
STRAIN_3D: tuple[str, ...] = VOIGT_3D
STRAIN_2D: tuple[str, ...] = ("xx", "yy", "zz", "xy")

#: Scalar stresses for cycle counting (see :func:`scalar_stress`).
QUANTITIES: tuple[str, ...] = ("abs-max-principal", "signed-von-mises", "von-mises",
                               "max-principal", "min-principal", *(f"s{c}" for c in VOIGT_3D))

#: Default scalar for counting: the principal stress of largest magnitude, with its sign
#: (the usual default of stress-life durability tools for multiaxial fields without a
#: critical-plane search).
DEFAULT_QUANTITY = "abs-max-principal"

#: Default size of one node block of a history [bytes].
DEFAULT_MAX_BYTES = 256 * 2**20


def components(gdim: int) -> tuple[str, ...]:
    """The Voigt component names of a ``gdim``-dimensional body (2: plane stress)."""
    if gdim == 3:
        return VOIGT_3D
    if gdim == 2:
        return VOIGT_2D
    raise ValueError(f"gdim must be 2 or 3, got {gdim!r}")


def strain_components(gdim: int) -> tuple[str, ...]:
    """The strain component names of a ``gdim``-dimensional body (:data:`STRAIN_3D`,
    :data:`STRAIN_2D`).
    """
    if gdim == 3:
        return STRAIN_3D
    if gdim == 2:
        return STRAIN_2D
    raise ValueError(f"gdim must be 2 or 3, got {gdim!r}")


def compliance(stress: FloatArray, youngs_modulus: float, poissons_ratio: float,
               axis: int = 1) -> FloatArray:
    """Strain of Voigt stresses by the isotropic compliance, ε = C⁻¹ σ.

    3D (6 components on ``axis``, order :data:`VOIGT_3D`):

        ε_ii = ((1 + ν) σ_ii − ν tr σ) / E,      ε_ij = (1 + ν) σ_ij / E  (i ≠ j);

    2D plane stress (3 components xx, yy, xy → 4 components :data:`STRAIN_2D`):

        ε_xx = (σ_xx − ν σ_yy) / E,  ε_yy = (σ_yy − ν σ_xx) / E,
        ε_zz = −ν (σ_xx + σ_yy) / E,  ε_xy = (1 + ν) σ_xy / E.

    Linear, so it maps stress shapes σ_j to strain shapes ε_j, and nodal values of an
    L2-projected stress to those of the projected strain (one homogeneous material:
    the projection acts on every component alike).

    Args:
        stress: Voigt stresses, components on ``axis`` [unit of E].
        youngs_modulus: E [stress].
        poissons_ratio: ν [-].
        axis: the component axis.

    Returns:
        Strains (tensor components, dimensionless), components on ``axis``.
    """
    s = np.moveaxis(np.asarray(stress, float), axis, -1)
    e, nu = float(youngs_modulus), float(poissons_ratio)
    gdim = _gdim_of(s.shape[-1])
    out = np.empty(s.shape[:-1] + (len(strain_components(gdim)),))
    if gdim == 3:
        tr = s[..., 0] + s[..., 1] + s[..., 2]
        for k in range(3):
            out[..., k] = ((1 + nu) * s[..., k] - nu * tr) / e
        out[..., 3:] = s[..., 3:] * ((1 + nu) / e)
    else:
        out[..., 0] = (s[..., 0] - nu * s[..., 1]) / e
        out[..., 1] = (s[..., 1] - nu * s[..., 0]) / e
        out[..., 2] = -nu * (s[..., 0] + s[..., 1]) / e
        out[..., 3] = s[..., 2] * ((1 + nu) / e)
    return np.moveaxis(out, -1, axis)


def _gdim_of(nv: int) -> int:
    if nv == 6:
        return 3
    if nv == 3:
        return 2
    raise ValueError(f"a Voigt stress has 3 (2D) or 6 (3D) components, got {nv}")


def combine(shapes: FloatArray, q: FloatArray) -> FloatArray:
    """σ = Σ_j q_j σ_j for every time step.

    Args:
        shapes: (n_nodes, n_v, r) stress shapes σ_j [stress].
        q: (n_steps, r) modal coordinates (or (r,) for one state) [-].

    Returns:
        (n_steps, n_nodes, n_v) stresses (or (n_nodes, n_v) for one state) [stress].
    """
    s = np.asarray(shapes, float)
    qq = np.asarray(q, float)
    if s.ndim != 3:
        raise ValueError(f"stress shapes must be (n_nodes, n_v, r), got shape {s.shape}")
    single = qq.ndim == 1
    qq = np.atleast_2d(qq)
    if qq.shape[1] != s.shape[2]:
        raise ValueError(f"q has {qq.shape[1]} coordinates, the stress shapes {s.shape[2]}")
    n, nv, r = s.shape
    out = (qq @ s.reshape(n * nv, r).T).reshape(qq.shape[0], n, nv)
    return cast(FloatArray, out[0] if single else out)


def chunk_size(n_steps: int, n_v: int, max_bytes: int = DEFAULT_MAX_BYTES,
               temporaries: int = 10) -> int:
    """Nodes per block so that a block of (n_steps, nodes, n_v) float64 values plus
    ``temporaries`` scalar (n_steps, nodes) work arrays fit in ``max_bytes`` (≥ 1).
    """
    if max_bytes <= 0:
        raise ValueError(f"max_bytes must be positive, got {max_bytes!r}")
    per_node = 8 * max(n_steps, 1) * (n_v + temporaries)
    return max(1, int(max_bytes // per_node))


def history_chunks(shapes: FloatArray, q: FloatArray, nodes: IndexArray | None = None,
                   max_bytes: int = DEFAULT_MAX_BYTES) -> Iterator[tuple[IndexArray, FloatArray]]:
    """The stress history node block by node block.

    Args:
        shapes: (n_nodes, n_v, r) stress shapes [stress].
        q: (n_steps, r) modal coordinate history.
        nodes: optional node indices to restrict to (default: all).
        max_bytes: bound of one block with its work arrays (:func:`chunk_size`).

    Yields:
        (node indices (c,), stresses (n_steps, c, n_v)) for consecutive blocks.
    """
    s = np.asarray(shapes)
    qq = np.atleast_2d(np.asarray(q, float))
    if s.ndim != 3 or qq.shape[1] != s.shape[2]:
        raise ValueError(f"stress shapes {s.shape} and q {qq.shape} do not match: need "
                         "(n_nodes, n_v, r) and (n_steps, r)")
    idx = np.arange(s.shape[0]) if nodes is None else np.asarray(nodes, dtype=np.int64)
    nv, r = s.shape[1], s.shape[2]
    step = chunk_size(qq.shape[0], nv, max_bytes)
    for lo in range(0, idx.size, step):
        sel = idx[lo:lo + step]
        # Component-major product (n_steps, n_v, c): each component is one contiguous
        # slab per step; returned as the (n_steps, c, n_v) view.
        cm = np.ascontiguousarray(np.transpose(s[sel], (1, 0, 2))).reshape(nv * sel.size, r)
        out = (qq @ cm.T).reshape(qq.shape[0], nv, sel.size)
        del cm
        yield sel, np.moveaxis(out, 1, 2)


def von_mises(s: FloatArray) -> FloatArray:
    """Von Mises equivalent stress of Voigt stresses.

    Last axis 6 in 3D, 3 in 2D plane stress (σ_zz = 0):

        σ_vM = √(½[(σxx−σyy)² + (σyy−σzz)² + (σzz−σxx)²] + 3(σyz² + σxz² + σxy²)).

    Not linear in the modal coordinates: form it from the combined tensor.
    """
    gdim, c = _split(s)
    return _von_mises_c(gdim, c)


def _split(s: FloatArray) -> tuple[int, tuple[FloatArray, ...]]:
    s = np.asarray(s, float)
    gdim = _gdim_of(s.shape[-1])
    return gdim, tuple(s[..., k] for k in range(s.shape[-1]))


def _extremes_3d(c: tuple[FloatArray, ...]) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(σ₃, σ₂, σ₁) of 3D Voigt components, trigonometric solution of the deviator's
    characteristic cubic (θ ∈ [0, π/3] orders them).
    """
    xx, yy, zz, yz, xz, xy = c
    p = (xx + yy + zz) / 3.0
    dx, dy, dz = xx - p, yy - p, zz - p
    j2 = (dx * dx + dy * dy + dz * dz) / 2.0 + yz * yz + xz * xz + xy * xy
    j3 = dx * dy * dz + 2.0 * xy * yz * xz - dx * yz * yz - dy * xz * xz - dz * xy * xy
    del dx, dy, dz
    rr = np.sqrt(np.maximum(j2 / 3.0, 0.0))
    del j2
    with np.errstate(invalid="ignore", divide="ignore"):
        arg = j3 / (2.0 * rr ** 3)
    arg[~np.isfinite(arg)] = 0.0
    theta = np.arccos(np.clip(arg, -1.0, 1.0, out=arg)) / 3.0
    s1 = p + 2.0 * rr * np.cos(theta)
    s3 = p + 2.0 * rr * np.cos(theta + 2.0 * np.pi / 3.0)
    s2 = 3.0 * p - s1 - s3
    return s3, s2, s1


def _extremes_2d(c: tuple[FloatArray, ...]) -> tuple[FloatArray, FloatArray]:
    xx, yy, xy = c
    m = 0.5 * (xx + yy)
    rad = np.hypot(0.5 * (xx - yy), xy)
    return m - rad, m + rad


def principal(s: FloatArray) -> FloatArray:
    """Principal stresses, ascending, of Voigt stresses (…, 6) → (…, 3), or of 2D plane
    stress (…, 3) → (…, 2) in-plane values (the third, σ_zz = 0, is not included).

    Closed form (trigonometric solution of the characteristic cubic of the deviator),
    vectorised; agrees with ``numpy.linalg.eigvalsh`` to round-off.
    """
    gdim, c = _split(s)
    return np.stack(_extremes_3d(c) if gdim == 3 else _extremes_2d(c), axis=-1)


def _von_mises_c(gdim: int, c: tuple[FloatArray, ...]) -> FloatArray:
    if gdim == 2:
        xx, yy, xy = c
        return cast(FloatArray, np.sqrt(np.maximum(xx * xx - xx * yy + yy * yy + 3.0 * xy * xy, 0.0)))
    xx, yy, zz, yz, xz, xy = c
    j2 = ((xx - yy) ** 2 + (yy - zz) ** 2 + (zz - xx) ** 2) / 6.0 + yz * yz + xz * xz + xy * xy
    return cast(FloatArray, np.sqrt(np.maximum(3.0 * j2, 0.0, out=j2), out=j2))


def scalar_stress(s: FloatArray, quantity: str = DEFAULT_QUANTITY) -> FloatArray:
    """The scalar stress counted for fatigue, from Voigt stresses (…, n_v) → (…).

    Quantities (:data:`QUANTITIES`):

    * ``abs-max-principal`` (default): the principal stress of largest magnitude, with
      its sign (in 2D the out-of-plane principal σ_zz = 0 is included);
    * ``signed-von-mises``: σ_vM with the sign of the abs-max principal stress (keeps
      the reversals that unsigned von Mises folds away);
    * ``von-mises``: unsigned σ_vM (never negative: a fully reversed stress doubles its
      frequency, so counting it underestimates ranges; for viewing and comparison);
    * ``max-principal``, ``min-principal``: the algebraic extremes;
    * ``sxx``, ``syy``, ``szz``, ``syz``, ``sxz``, ``sxy``: one component.
    """
    gdim, c = _split(s)
    names = components(gdim)
    if quantity not in QUANTITIES:
        raise ValueError(f"quantity must be one of {', '.join(QUANTITIES)}; got {quantity!r}")
    if quantity.startswith("s") and quantity[1:] in VOIGT_3D:
        if quantity[1:] not in names:
            raise ValueError(f"quantity {quantity!r}: a {len(names)}-component (plane) stress "
                             f"has {', '.join('s' + k for k in names)}")
        return np.array(c[names.index(quantity[1:])], copy=True)
    if quantity == "von-mises":
        return _von_mises_c(gdim, c)
    if gdim == 3:
        lo, _, hi = _extremes_3d(c)
    else:                                   # plane stress: σ_zz = 0 is principal
        lo, hi = _extremes_2d(c)
        lo, hi = np.minimum(lo, 0.0), np.maximum(hi, 0.0)
    if quantity == "max-principal":
        return hi
    if quantity == "min-principal":
        return lo
    absmax = np.where(np.abs(hi) >= np.abs(lo), hi, lo)
    if quantity == "abs-max-principal":
        return absmax
    return np.copysign(_von_mises_c(gdim, c), np.where(absmax < 0, -1.0, 1.0))
