"""The embedded 1D beam as the reference of a rod component.

A rod2d or rod3d spec with joints at cross-sections maps onto the planar
Euler–Bernoulli frame of :mod:`fxcb.beam1d`: A = h t, I = t h³/12 (2D) or A = π r²,
I = π r⁴/4 (3D); joints become beam nodes; the in-plane conditions map as
ux → u, uy → v, rz → θ (out-of-plane and torsional conditions have no 1D
counterpart).  The 3D model's in-plane modes are picked out of its modes by where
their displacement lies (:func:`in_plane_modes`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fxcb.arrays import FloatArray, IndexArray
from fxcb.beam1d import BeamSection, assemble, dof
from fxcb.constrain import fixed_dofs
from fxcb.reduce import normal_modes
from fxcb.spec import ComponentSpec, InterfaceSpec
from geometry.kinds import BEAM_KINDS

_COMPONENT = {"ux": "u", "uy": "v", "rz": "theta"}
MAX_ELEMENTS = 240
# Modes whose frequencies differ by less than this (relative) are treated as one
# repeated pair when they are rotated onto the y and z directions.  A circular rod's
# bending pairs split by the mesh's asymmetry (1e-4 at h = r, up to ~1e-2 on coarse
# meshes) and lie far (> 50 %) from the neighbouring pairs.
PAIR_RTOL = 2e-2


@dataclass(frozen=True)
class BeamReference:
    """The 1D counterpart of a rod spec and its normal-mode frequencies [Hz]."""

    section: BeamSection
    joints: dict[str, int]
    conditions: tuple[str, ...]
    frequencies_hz: FloatArray


_END_GROUPS = ("end_x0", "end_xL")


def _joint_x(iface: InterfaceSpec, length: float) -> float | None:
    if iface.at is not None:
        return float(iface.at[0])
    if iface.group == "end_x0":
        return 0.0
    if iface.group == "end_xL":
        return length
    return None


def why_not(spec: ComponentSpec) -> str:
    """Why no 1D reference exists for ``spec`` ("" when one does): it exists for rods
    with nodal reference conditions whose joints are all cross-sections (``at``
    points, or the end groups ``end_x0`` / ``end_xL``).
    """
    if spec.geometry.kind not in BEAM_KINDS:
        return f"geometry.kind {spec.geometry.kind!r} is not a rod"
    if spec.reference.mean_axis:
        return "mean-axis (free-free) reference conditions"
    if spec.reference.none:
        return "no reference conditions (reference.conditions = [])"
    other = [i.name for i in spec.interfaces if i.at is None and i.group not in _END_GROUPS]
    if other:
        return f"interface(s) {', '.join(other)} are not cross-sections"
    if _grid(spec) is None:
        return (f"the joints do not fall on a 1D grid of at most {MAX_ELEMENTS} elements "
                "(one of 12, 24, …)")
    return ""


def _grid(spec: ComponentSpec) -> tuple[int, dict[str, float]] | None:
    """The 1D grid (elements, joint x by interface) of a rod spec whose joints are
    cross-sections, or None when no grid of at most MAX_ELEMENTS elements (a multiple
    of 12) has a node at every joint, or a joint lies outside [0, L].
    """
    from geometry.params import resolved

    length = resolved(spec.geometry.kind, spec.geometry.as_dict(), spec.units.system)["length"]
    xs: dict[str, float] = {}
    for i in spec.interfaces:
        x = _joint_x(i, length)
        if x is None or not 0.0 <= x <= length:
            return None
        xs[i.name] = x
    elements = next((ne for ne in range(12, MAX_ELEMENTS + 1, 12)
                     if all(abs(x / length * ne - round(x / length * ne)) < 1e-9
                            for x in xs.values())), None)
    return None if elements is None else (elements, xs)


def applies(spec: ComponentSpec) -> bool:
    """Whether a 1D reference exists for ``spec`` (see :func:`why_not`)."""
    return not why_not(spec)


@dataclass(frozen=True)
class BeamComparison:
    """A component's in-plane modes beside the embedded 1D beam.

    Attributes:
        applies: whether the 1D reference exists for the spec.
        reason: why not ("" when it applies).
        in_plane: indices of the model's in-plane modes (m,), ascending.
        reference_hz: the 1D beam's first frequencies [Hz] (c,).
        model_hz: the model's frequencies of its first min(m, c) in-plane modes [Hz].
    """

    applies: bool
    reason: str
    in_plane: IndexArray
    reference_hz: FloatArray
    model_hz: FloatArray

    @property
    def relative_difference(self) -> FloatArray:
        """(f − f_1D) / f_1D of the compared modes (min(m, c),)."""
        return self.model_hz / self.reference_hz[:self.model_hz.size] - 1.0

    @property
    def max_relative_error(self) -> float:
        """Max |f − f_1D| / f_1D over the compared modes (NaN when none)."""
        d = self.relative_difference
        return float(np.max(np.abs(d))) if d.size else float("nan")


def compare_to_beam(spec: ComponentSpec, frequencies_hz: FloatArray, node_basis: FloatArray,
                    count: int | None = None) -> BeamComparison:
    """The model's in-plane modes (:func:`in_plane_modes`) against the first ``count``
    frequencies of the 1D beam (:func:`beam_reference`); ``count`` defaults to the
    number of in-plane modes (at least 1).

    Args:
        spec: the component spec.
        frequencies_hz: the model's frequencies (r,) [Hz].
        node_basis: the model's nodal mode shapes (N, gdim, r).
        count: how many 1D frequencies to compute.
    """
    reason = why_not(spec)
    empty = np.zeros(0)
    if reason:
        return BeamComparison(False, reason, np.zeros(0, dtype=int), empty, empty)
    f = np.asarray(frequencies_hz, float)
    idx = in_plane_modes(f, node_basis)
    try:
        ref = beam_reference(spec, max(idx.size, 1) if count is None else count).frequencies_hz
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        # e.g. conditions that hold the 3D rod but leave the planar beam a mechanism
        return BeamComparison(False, f"the 1D beam cannot be solved ({exc})",
                              np.zeros(0, dtype=int), empty, empty)
    n = min(idx.size, ref.size)
    return BeamComparison(True, "", idx, np.asarray(ref, float), f[idx[:n]])


def beam_reference(spec: ComponentSpec, count: int) -> BeamReference:
    """Normal modes of the 1D frame equivalent to ``spec`` (see the module docstring)."""
    from geometry.params import resolved

    reason = why_not(spec)
    if reason:
        raise ValueError(f"{spec.name}: no 1D beam reference for this component ({reason})")
    par = resolved(spec.geometry.kind, spec.geometry.as_dict(), spec.units.system)
    length = par["length"]
    if spec.geometry.kind == "rod2d":
        area, second = par["height"] * par["thickness"], par["thickness"] * par["height"] ** 3 / 12
    else:
        area, second = np.pi * par["radius"] ** 2, np.pi * par["radius"] ** 4 / 4
    grid = _grid(spec)
    if grid is None:            # why_not() has said so already
        raise ValueError(f"{spec.name}: joint positions do not fall on a 1D grid of ≤ "
                         f"{MAX_ELEMENTS} elements")
    elements, xs = grid
    elements = max(elements, 48)
    material = spec.meshed[1]
    section = BeamSection(length=length, density=material.density,
                          youngs_modulus=material.youngs_modulus, area=area,
                          second_moment=second, elements=elements)
    beam = assemble(section)
    joints = {name: int(round(x / length * elements)) + 1 for name, x in xs.items()}
    conds = [c for c in spec.reference.conditions if c.split(".")[1] in _COMPONENT]
    idx = [dof(joints[c.split(".")[0]], _COMPONENT[c.split(".")[1]]) for c in conds]
    model = normal_modes(beam.stiffness, beam.mass, count, fixed_dofs(section.dofs, idx, conds))
    return BeamReference(section, joints, tuple(conds), model.frequencies_hz[:count])


def in_plane_modes(frequencies_hz: FloatArray, node_basis: FloatArray) -> IndexArray:
    """Indices of the modes that move in the x–y plane (bending in y and axial).

    ``node_basis`` is (N, gdim, r).  In 2D every mode is in-plane.  In 3D, a nearly
    repeated pair (circular rod: bending in y and z) is first rotated so that one
    member moves in y and the other in z; a mode is in-plane when more than 90 % of
    its nodal displacement (sum of squares) lies in x and y.
    """
    gdim, r = node_basis.shape[1], node_basis.shape[2]
    if gdim == 2:
        return np.arange(r)
    energy = np.einsum("nck,nck->ck", node_basis, node_basis)  # (3, r)
    frac_z = energy[2] / energy.sum(axis=0)
    out = []
    j = 0
    f = np.asarray(frequencies_hz)
    while j < r:
        if j + 1 < r and abs(f[j + 1] - f[j]) <= PAIR_RTOL * max(f[j], 1e-300):
            pair = node_basis[:, :, j:j + 2]
            zz = np.einsum("nk,nl->kl", pair[:, 2], pair[:, 2])
            tot = np.einsum("nck,ncl->kl", pair, pair)
            lam, vec = np.linalg.eigh(np.linalg.solve(tot, zz))
            # The member with the least z share is the in-plane one.
            if lam.min() < 0.1:
                out.append(j if abs(vec[0, np.argmin(lam)]) >= abs(vec[1, np.argmin(lam)]) else j + 1)
            j += 2
            continue
        if frac_z[j] < 0.1:
            out.append(j)
        j += 1
    return np.array(out, dtype=int)
