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

from fxcb.beam1d import BeamSection, assemble, dof
from fxcb.constrain import fixed_dofs
from fxcb.reduce import normal_modes
from fxcb.spec import ComponentSpec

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
    frequencies_hz: np.ndarray


_END_GROUPS = ("end_x0", "end_xL")


def _joint_x(iface, length: float) -> float | None:
    if iface.at is not None:
        return float(iface.at[0])
    if iface.group == "end_x0":
        return 0.0
    if iface.group == "end_xL":
        return length
    return None


def applies(spec: ComponentSpec) -> bool:
    """A 1D reference exists for rods whose joints are all cross-sections (``at``
    points, or the end groups ``end_x0`` / ``end_xL``)."""
    return spec.geometry.kind in ("rod2d", "rod3d") and all(
        i.at is not None or i.group in _END_GROUPS for i in spec.interfaces
    ) and not spec.reference.mean_axis


def beam_reference(spec: ComponentSpec, count: int) -> BeamReference:
    """Normal modes of the 1D frame equivalent to ``spec`` (see the module docstring)."""
    import geometry

    if not applies(spec):
        raise ValueError(f"{spec.name}: no 1D beam reference for this component")
    scale = {"SI": 1.0, "mm-t-s": 1e3}[spec.units.system]
    defaults = geometry.DEFAULTS[spec.geometry.kind]
    par = {k: float(spec.geometry.param(k, v * scale)) for k, v in defaults.items()}
    length = par["length"]
    if spec.geometry.kind == "rod2d":
        area, second = par["height"] * par["thickness"], par["thickness"] * par["height"] ** 3 / 12
    else:
        area, second = np.pi * par["radius"] ** 2, np.pi * par["radius"] ** 4 / 4
    xs = {i.name: _joint_x(i, length) for i in spec.interfaces}
    elements = next((ne for ne in range(12, MAX_ELEMENTS + 1, 12)
                     if all(abs(x / length * ne - round(x / length * ne)) < 1e-9 for x in xs.values())),
                    None)
    if elements is None:
        raise ValueError(f"{spec.name}: joint positions do not fall on a 1D grid of ≤ "
                         f"{MAX_ELEMENTS} elements")
    elements = max(elements, 48)
    section = BeamSection(length=length, density=spec.material.density,
                          youngs_modulus=spec.material.youngs_modulus, area=area,
                          second_moment=second, elements=elements)
    beam = assemble(section)
    joints = {name: int(round(x / length * elements)) + 1 for name, x in xs.items()}
    conds = [c for c in spec.reference.conditions if c.split(".")[1] in _COMPONENT]
    idx = [dof(joints[c.split(".")[0]], _COMPONENT[c.split(".")[1]]) for c in conds]
    model = normal_modes(beam.stiffness, beam.mass, count, fixed_dofs(section.dofs, idx, conds))
    return BeamReference(section, joints, tuple(conds), model.frequencies_hz[:count])


def in_plane_modes(frequencies_hz: np.ndarray, node_basis: np.ndarray) -> np.ndarray:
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
