"""One-line warnings where a model is known to be poor, and notes on what a method
does with the spec.  Warnings are advice, not errors: the run goes on.

Rules (each gives at most one line):

* **P1 in bending.**  ``mesh.order = 1`` on a slender generated part (length over
  section depth ≥ :data:`SLENDER`): linear triangles and tetrahedra lock in bending and
  overestimate the bending frequencies (+25 % at h = r, +2.9 % at h = r/4 on a rod,
  measured on this stack).
* **Near-incompressible P2 on a coarse mesh.**  ν ≥ :data:`NU_NEAR_INCOMPRESSIBLE`
  with ``mesh.order = 2`` and fewer than :data:`COARSE_LAYERS` elements across the
  thinnest section: displacement elements lock volumetrically as ν → 0.5 unless the
  mesh resolves the section.
* **Retained modes near the cut-off.**  A CB basis represents modes well only well
  below its highest fixed-interface mode: a warning when the highest retained
  frequency exceeds :data:`CUTOFF_FRACTION` × the highest fixed-interface frequency
  (raise ``reduction.fixed_interface_modes``).  The residual vectors of a
  residual-augmented basis (the top ``completeness.residual_vectors`` coordinates)
  are static corrections, not modes, and are left out of the rule.
* **cb with listed reference conditions.**  The original Craig–Bampton basis keeps
  every interface DOF as a coordinate: the listed conditions are not applied (the
  model is free-free; the paper's point, Wang, Niu & Feng 2023, Sec. 3), and
  ``reduction.modes`` counts the elastic modes of the reduced problem that are stored
  and reported beside its rigid ones.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from fxcb.spec import ComponentSpec
from fxcb.vocabulary import Method

SLENDER = 5.0
NU_NEAR_INCOMPRESSIBLE = 0.49
COARSE_LAYERS = 4.0
CUTOFF_FRACTION = 0.5


def _depth_and_length(spec: ComponentSpec) -> tuple[float, float] | None:
    """(thinnest section depth, length) of a generated part [spec length unit]."""
    from geometry.kinds import KINDS, x_extent
    from geometry.params import resolved

    kind = spec.geometry.kind
    depth = KINDS[kind].depth
    if depth is None:                      # not known before meshing (files, matrices)
        return None
    par = resolved(kind, spec.geometry.as_dict(), spec.units.system)
    lo, hi = x_extent(kind, spec.geometry.as_dict(), spec.units.system) or (0.0, 0.0)
    return depth(par), hi - lo


def spec_warnings(spec: ComponentSpec) -> list[str]:
    """The warnings and notes a spec calls for before any work (module docstring)."""
    out: list[str] = []
    dims = _depth_and_length(spec)
    if dims is not None and spec.mesh is not None and spec.material is not None:
        depth, length = dims
        if spec.mesh.order == 1 and length >= SLENDER * depth:
            out.append(f"warning: mesh.order = 1 on a slender part (length/depth = "
                       f"{length / depth:.3g}): linear elements lock in bending and "
                       "overestimate its bending frequencies; use mesh.order = 2")
        nu = spec.material.poissons_ratio
        if spec.mesh.order == 2 and nu >= NU_NEAR_INCOMPRESSIBLE and \
                spec.mesh.size > depth / COARSE_LAYERS:
            out.append(f"warning: material.poissons_ratio = {nu:g} (nearly incompressible) "
                       f"with {depth / spec.mesh.size:.2g} P2 elements across the section: "
                       f"volumetric locking stiffens it; use mesh.size ≤ "
                       f"{depth / COARSE_LAYERS:.3g}")
    if spec.reduction.method is Method.CB and spec.reference.supported:
        modes = spec.reduction.modes
        kept = (f"; reduction.modes = {modes}: {modes} elastic modes are stored beside the "
                "rigid ones") if modes is not None else ""
        out.append("note: reduction.method = cb: reference.conditions "
                   f"({', '.join(spec.reference.conditions)}) are not applied — the "
                   "Craig-Bampton basis keeps every interface DOF, so the model is "
                   "free-free; improved-cb-1/-2 impose them" + kept)
    return out


def model_warnings(cm: Any) -> list[str]:
    """The warnings a reduced model calls for (the cut-off rule of the module docstring).

    Args:
        cm: a :class:`fxcb.pipeline.component.ComponentModel`.
    """
    red = cm.reduced
    if red.method is Method.CB and cm.spec.reduction.modes is None:
        return []         # every mode of the CB basis is reported: the top ones always are
    from fxcb.pipeline.gather import stored_frequencies

    fixed = getattr(red, "fixed_interface_omega2", None)
    freqs = stored_frequencies(cm)
    if fixed is None or len(fixed) == 0 or len(freqs) == 0:
        return []
    f_cut = math.sqrt(max(float(max(fixed)), 0.0)) / (2.0 * math.pi)
    # The top n_res coordinates of a residual-augmented basis are static corrections,
    # not modes (their "frequencies" are Rayleigh quotients of the residual vectors):
    # the rule applies to the modes below them.
    completeness = getattr(cm, "completeness", None)
    n_res = completeness.residual_vectors if completeness is not None else 0
    modes = np.sort(np.asarray(freqs, dtype=float))[:len(freqs) - n_res]
    if modes.size == 0:
        return []
    f_top = float(modes[-1])
    if f_cut > 0 and f_top > CUTOFF_FRACTION * f_cut:
        return [f"warning: the highest retained mode ({f_top:.4g} Hz) is above "
                f"{CUTOFF_FRACTION:g} × the highest fixed-interface mode ({f_cut:.4g} Hz): "
                "it is poorly represented; raise reduction.fixed_interface_modes or lower "
                "reduction.modes"]
    return []
