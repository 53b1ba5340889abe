"""Embedded 1D reference: the paper's planar Euler–Bernoulli frame (Section 4, Table 1).

Each node carries (u, v, θ): axial displacement [m], transverse displacement [m] and
rotation [rad].  Elements are the classical two-node frame element: a linear bar in u
and a cubic Hermite beam in (v, θ), both with consistent mass.  The paper's beam has
12 elements and 13 nodes; node k (1-based) sits at x = (k − 1) L / 12.

This module depends on numpy/scipy only; it is the reference every other stage is
checked against.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from fxcb.arrays import FloatArray

DOFS_PER_NODE = 3
COMPONENTS = ("u", "v", "theta")


@dataclass(frozen=True)
class BeamSection:
    """Material and section of a straight planar beam (SI units).

    Attributes:
        length: L [m].
        density: ρ [kg/m³].
        youngs_modulus: E [Pa].
        area: A [m²].
        second_moment: I [m⁴] about the bending axis.
        elements: number of equal elements.
    """

    length: float
    density: float
    youngs_modulus: float
    area: float
    second_moment: float
    elements: int

    def __post_init__(self) -> None:
        for key in ("length", "density", "youngs_modulus", "area", "second_moment"):
            value = getattr(self, key)
            if not np.isfinite(value) or value <= 0.0:
                raise ValueError(f"beam.{key} must be a positive number, got {value!r}")
        if int(self.elements) != self.elements or self.elements < 1:
            raise ValueError(f"beam.elements must be a positive integer, got {self.elements!r}")

    @property
    def nodes(self) -> int:
        """Number of nodes, elements + 1."""
        return self.elements + 1

    @property
    def dofs(self) -> int:
        """Number of DOFs, 3 per node (u, v, θ)."""
        return DOFS_PER_NODE * self.nodes

    @property
    def mass(self) -> float:
        """Total mass ρ A L [kg]."""
        return self.density * self.area * self.length


def paper_beam(elements: int = 12) -> BeamSection:
    """The beam of Table 1 of Wang, Niu & Feng (2023): L = 0.4572 m, ρ = 7840 kg/m³,
    E = 2.068e11 Pa, A = 3.167e-5 m², I = 7.981e-11 m⁴, 12 elements.
    """
    return BeamSection(
        length=4.572e-1,
        density=7.840e3,
        youngs_modulus=2.068e11,
        area=3.167e-5,
        second_moment=7.981e-11,
        elements=elements,
    )


def dof(node: int, component: str) -> int:
    """Global 0-based DOF index of ``component`` ('u', 'v' or 'theta') at 1-based ``node``."""
    if component not in COMPONENTS:
        raise ValueError(f"component must be one of {COMPONENTS}, got {component!r}")
    if node < 1:
        raise ValueError(f"node numbers are 1-based, got {node}")
    return DOFS_PER_NODE * (node - 1) + COMPONENTS.index(component)


def node_dofs(node: int) -> tuple[int, int, int]:
    """The three DOF indices (u, v, θ) of 1-based ``node``."""
    return tuple(dof(node, c) for c in COMPONENTS)  # type: ignore[return-value]


def element_matrices(section: BeamSection) -> tuple[FloatArray, FloatArray]:
    """Element stiffness and consistent mass of one frame element, 6 × 6, DOF order
    (u₁, v₁, θ₁, u₂, v₂, θ₂).

    k_bar = EA/l [[1, −1], [−1, 1]],  m_bar = ρAl/6 [[2, 1], [1, 2]];
    k_beam = EI/l³ [[12, 6l, −12, 6l], …],  m_beam = ρAl/420 [[156, 22l, 54, −13l], …].
    """
    l = section.length / section.elements
    ea, ei, rho_a = (
        section.youngs_modulus * section.area,
        section.youngs_modulus * section.second_moment,
        section.density * section.area,
    )
    bar_k = ea / l * np.array([[1.0, -1.0], [-1.0, 1.0]])
    bar_m = rho_a * l / 6.0 * np.array([[2.0, 1.0], [1.0, 2.0]])
    beam_k = ei / l**3 * np.array(
        [
            [12.0, 6 * l, -12.0, 6 * l],
            [6 * l, 4 * l**2, -6 * l, 2 * l**2],
            [-12.0, -6 * l, 12.0, -6 * l],
            [6 * l, 2 * l**2, -6 * l, 4 * l**2],
        ]
    )
    beam_m = rho_a * l / 420.0 * np.array(
        [
            [156.0, 22 * l, 54.0, -13 * l],
            [22 * l, 4 * l**2, 13 * l, -3 * l**2],
            [54.0, 13 * l, 156.0, -22 * l],
            [-13 * l, -3 * l**2, -22 * l, 4 * l**2],
        ]
    )
    ke = np.zeros((6, 6))
    me = np.zeros((6, 6))
    axial, bending = [0, 3], [1, 2, 4, 5]
    ke[np.ix_(axial, axial)] = bar_k
    me[np.ix_(axial, axial)] = bar_m
    ke[np.ix_(bending, bending)] = beam_k
    me[np.ix_(bending, bending)] = beam_m
    return ke, me


@dataclass(frozen=True)
class BeamModel:
    """Assembled beam: K [N/m, N, N·m] and M [kg, kg·m, kg·m²], both n × n sparse CSR,
    n = 3 (elements + 1); ``x`` holds the node positions [m].
    """

    section: BeamSection
    stiffness: sp.csr_matrix
    mass: sp.csr_matrix
    x: FloatArray

    def rigid_modes(self) -> FloatArray:
        """The three in-plane rigid-body motions, n × 3: axial and transverse
        translation, and rotation about the origin (v = x θ₀, θ = θ₀).
        """
        n = self.section.dofs
        r = np.zeros((n, 3))
        r[0::3, 0] = 1.0
        r[1::3, 1] = 1.0
        r[1::3, 2] = self.x
        r[2::3, 2] = 1.0
        return r


def assemble(section: BeamSection) -> BeamModel:
    """Assemble the global K and M of ``section`` (sparse, symmetric)."""
    ke, me = element_matrices(section)
    rows, cols, kv, mv = [], [], [], []
    for e in range(section.elements):
        idx = np.arange(3 * e, 3 * e + 6)
        r, c = np.meshgrid(idx, idx, indexing="ij")
        rows.append(r.ravel())
        cols.append(c.ravel())
        kv.append(ke.ravel())
        mv.append(me.ravel())
    n = section.dofs
    shape = (n, n)
    rows_a, cols_a = np.concatenate(rows), np.concatenate(cols)
    k = sp.csr_matrix((np.concatenate(kv), (rows_a, cols_a)), shape=shape)
    m = sp.csr_matrix((np.concatenate(mv), (rows_a, cols_a)), shape=shape)
    x = np.linspace(0.0, section.length, section.nodes)
    return BeamModel(section=section, stiffness=k, mass=m, x=x)


def deflection_curve(section: BeamSection, q: FloatArray,
                     points_per_element: int = 8) -> tuple[FloatArray, FloatArray]:
    """Transverse deflection v(x) between the nodes from the cubic Hermite shape
    functions of each element; returns (x, v), both (elements · points_per_element + 1,).
    """
    l = section.length / section.elements
    xi = np.linspace(0.0, 1.0, points_per_element + 1)[:-1]
    h1 = 1 - 3 * xi**2 + 2 * xi**3
    h2 = l * (xi - 2 * xi**2 + xi**3)
    h3 = 3 * xi**2 - 2 * xi**3
    h4 = l * (-(xi**2) + xi**3)
    xs, vs = [], []
    for e in range(section.elements):
        v1, t1, v2, t2 = q[3 * e + 1], q[3 * e + 2], q[3 * e + 4], q[3 * e + 5]
        xs.append(e * l + xi * l)
        vs.append(h1 * v1 + h2 * t1 + h3 * v2 + h4 * t2)
    xs.append(np.array([section.length]))
    vs.append(np.array([q[3 * section.elements + 1]]))
    return np.concatenate(xs), np.concatenate(vs)
