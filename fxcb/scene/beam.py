"""The paper's 1D beam (fxcb.beam1d) as a stored-form :class:`FlexibleBody`, so that
scenes drive it exactly like a FEniCSx component: interface rows, output points at
every node, floating-frame inertia invariants and the geometric stiffness of
axial prestress.

Everything here is Euler–Bernoulli with consistent mass, exact by Gauss quadrature:

* a modal field's x-component is the bar interpolation of u, its y-component the
  cubic Hermite interpolation of (v, θ);
* inertia invariants ∫ρA φ_k,a φ_l,b dx and ∫ρA x_a φ_k,b dx (no rotary inertia, as
  the element's mass matrix has none);
* the geometric stiffness of an axial force N(x) [N], k_G = ∫ N v'(x) δv'(x) dx on
  the Hermite DOFs.  For the body force b per unit mass (b_x = E_xx x + c_x along the
  axis) and the single axial support at x_s that the reference conditions provide,
  the bar is statically determinate: N(x) = ∫_x^L ρA b_x ds for x > x_s and
  N(x) = −∫_0^x ρA b_x ds for x < x_s.  For rotation about the end O (x_s = 0),
  N(x) = ρAΩ²(L² − x²)/2.  Transverse body forces give no axial force (linear
  theory), so those states are zero.
"""
from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.sparse as sp

from fxcb.arrays import FloatArray
from fxcb.beam1d import BeamModel, BeamSection, assemble, dof, paper_beam
from fxcb.reduce import ReducedModel
from fxcb.vocabulary import DOFS_2D, Method

if TYPE_CHECKING:
    from fxcb.constrain import Partition, ReferenceConditions
    from fxcb.modelio import FlexibleBody

# 4-point Gauss–Legendre on [0, 1]: exact to degree 7 (N quadratic × H'H' quartic).
_GP, _GW = np.polynomial.legendre.leggauss(4)  # type: ignore[no-untyped-call]
_GP = 0.5 * (_GP + 1.0)
_GW = 0.5 * _GW

CONFIGURATIONS = ("simply_supported", "extended", "cantilever")


def _hermite(xi: FloatArray, l: float) -> tuple[FloatArray, FloatArray]:
    """Cubic Hermite shape functions (v1, θ1, v2, θ2) and their x-derivatives at ξ."""
    n = np.stack([1 - 3 * xi**2 + 2 * xi**3, l * (xi - 2 * xi**2 + xi**3),
                  3 * xi**2 - 2 * xi**3, l * (-(xi**2) + xi**3)], axis=-1)
    dn = np.stack([(-6 * xi + 6 * xi**2) / l, 1 - 4 * xi + 3 * xi**2,
                   (6 * xi - 6 * xi**2) / l, -2 * xi + 3 * xi**2], axis=-1)
    return n, dn


def _fields_at_gauss(section: BeamSection, basis: FloatArray) -> tuple[FloatArray, ...]:
    """x, weights and the (u, v) values of each column of ``basis`` (n × r) at every
    Gauss point: x (g,), w (g,) [m], comp (g, 2, r).
    """
    l = section.length / section.elements
    xs, ws, comps = [], [], []
    n_h, _ = _hermite(_GP, l)
    for e in range(section.elements):
        d = np.arange(3 * e, 3 * e + 6)
        u = np.outer(1 - _GP, basis[d[0]]) + np.outer(_GP, basis[d[3]])
        v = n_h @ basis[d[[1, 2, 4, 5]]]
        xs.append(e * l + _GP * l)
        ws.append(_GW * l)
        comps.append(np.stack([u, v], axis=1))
    return np.concatenate(xs), np.concatenate(ws), np.concatenate(comps)


def invariants(section: BeamSection, basis: FloatArray) -> dict[str, FloatArray | float]:
    """The floating-frame invariants of :class:`fxcb.pipeline.component.Invariants` for a basis
    (n × r) of the beam, body frame at node 1 with x along the axis (y = 0).
    """
    rho_a = section.density * section.area
    x, w, comp = _fields_at_gauss(section, basis)
    wr = rho_a * w
    s_t = np.einsum("g,gar->ar", wr, comp)
    products = np.einsum("g,gak,gbl->abkl", wr, comp, comp)
    pos = np.zeros((2, 2, basis.shape[1]))
    pos[0] = np.einsum("g,g,gbk->bk", wr, x, comp)            # ∫ρA x φ_k,b (y = 0)
    s_r = np.zeros((3, basis.shape[1]))
    s_r[2] = pos[0, 1] - pos[1, 0]
    mass = rho_a * section.length
    inertia = np.zeros((3, 3))
    second = rho_a * section.length**3 / 3.0
    inertia[1, 1] = inertia[2, 2] = second
    return {"mass": float(mass), "centre_of_mass": np.array([section.length / 2.0, 0.0]),
            "inertia": inertia, "modal_translation": s_t, "modal_rotation": s_r,
            "modal_products": products, "position_modal": pos}


def geometric_stiffness_1d(section: BeamSection,
                           axial_force: Callable[[FloatArray], FloatArray]) -> sp.csr_matrix:
    """k_G = ∫ N(x) H'ᵀ H' dx on the (v, θ) DOFs, n × n sparse, for an axial force
    N(x) [N] (positive in tension; exact for N up to quadratic).
    """
    l = section.length / section.elements
    _, dn = _hermite(_GP, l)
    rows, cols, vals = [], [], []
    for e in range(section.elements):
        nx = axial_force(e * l + _GP * l)
        ke = np.einsum("g,g,gi,gj->ij", _GW * l, nx, dn, dn)
        d = np.array([3 * e + 1, 3 * e + 2, 3 * e + 4, 3 * e + 5])
        r, c = np.meshgrid(d, d, indexing="ij")
        rows.append(r.ravel())
        cols.append(c.ravel())
        vals.append(ke.ravel())
    n = section.dofs
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(n, n))


def axial_force(section: BeamSection, e_xx: float, c_x: float, support: float
                ) -> Callable[[FloatArray], FloatArray]:
    """N(x) of the bar under the axial body force per unit mass b_x = e_xx x + c_x,
    held axially at x = ``support`` only (statically determinate).
    """
    rho_a, length = section.density * section.area, section.length

    def integral(a: FloatArray, b: float | FloatArray) -> FloatArray:   # ∫_a^b ρA b_x ds
        return rho_a * (e_xx * (b**2 - a**2) / 2.0 + c_x * (b - a))

    def n_of_x(x: FloatArray) -> FloatArray:
        x = np.asarray(x, float)
        return np.where(x >= support, integral(x, length), -integral(np.zeros_like(x), x))

    return n_of_x


def centrifugal_axial_force(section: BeamSection, rate: float = 1.0) -> Callable[[FloatArray], FloatArray]:
    """N(x) = ρAΩ²(L² − x²)/2 of a beam spinning at Ω about its end x = 0."""
    rho_a, length = section.density * section.area, section.length
    return lambda x: rho_a * rate**2 * (length**2 - np.asarray(x, float) ** 2) / 2.0


def _axial_support(model: ReducedModel, beam: BeamModel) -> float:
    ref = model.reference
    fixed = [] if ref is None else [i for i in ref.fixed if i % 3 == 0]
    if len(fixed) != 1:
        raise ValueError("model.beam: the geometric stiffness of the 1D beam needs exactly one "
                         "axial reference condition")
    return float(beam.x[fixed[0] // 3])


def configuration(name: str) -> Any:
    """The joint layout (:class:`fxcb.paper.Configuration`-like) of a 1D scene model."""
    from fxcb import paper

    if name == "simply_supported":
        return paper.SIMPLY_SUPPORTED
    if name == "extended":
        return paper.EXTENDED
    if name == "cantilever":
        return _Cantilever()
    raise ValueError(f"model.beam: {name!r} is not one of {', '.join(CONFIGURATIONS)}")


class _Cantilever:
    """Clamped at O (node 1): u1 = v1 = θ1 = 0, the frame of a beam driven at its root."""

    name = "cantilever"
    joint_nodes = (1,)

    def partition(self, n: int) -> Partition:
        from fxcb.constrain import Partition

        return Partition.from_boundary(n, [0, 1, 2], ["u1", "v1", "theta1"])

    def reference(self, n: int) -> ReferenceConditions:
        from fxcb.constrain import fixed_dofs

        return fixed_dofs(n, [dof(1, "u"), dof(1, "v"), dof(1, "theta")],
                          ["u1", "v1", "theta1"], name="clamped")


#: The bases a beam scene's ``model.modes`` truncates (the others keep every coordinate).
BEAM_TRUNCATED = frozenset({Method.NORMAL_MODES, Method.CB_ORTHOGONAL})


def reduce_beam(config_name: str, method: str, modes: int = 6, fixed_interface_modes: int = 12,
                elements: int = 12) -> tuple[BeamModel, ReducedModel]:
    """The beam and its reduced model for one of :data:`CONFIGURATIONS`, by the method
    registry (:data:`fxcb.reduce.methods.METHODS`): a method that imposes the reference
    conditions gets the configuration's joints; a free-free basis (cb, cb-orthogonal)
    keeps them with the model, so that a scene can impose them on its coordinates (or
    hold only the frame).  ``modes`` is the count of the normal modes and the
    truncation of cb-orthogonal (:data:`BEAM_TRUNCATED`); the other bases keep all
    their coordinates.
    """
    from dataclasses import replace

    from fxcb.reduce import reduce
    from fxcb.reduce.methods import METHODS

    beam = assemble(paper_beam(elements))
    cfg = configuration(config_name)
    k, m, n = beam.stiffness, beam.mass, beam.section.dofs
    meth = Method.parse(method)
    ref = cfg.reference(n)
    imposed = METHODS[meth].reference == "imposed"
    model = reduce(k, m, meth, partition=cfg.partition(n) if meth.uses_interfaces else None,
                   reference=ref if imposed else None, n_fixed=fixed_interface_modes,
                   n_modes=modes if meth in BEAM_TRUNCATED else None)
    return beam, model if imposed else replace(model, reference=ref)


def beam_body(config_name: str, method: str, modes: int = 6, fixed_interface_modes: int = 12,
              elements: int = 12, model: ReducedModel | None = None,
              beam: BeamModel | None = None) -> FlexibleBody:
    """A :class:`FlexibleBody` of the paper's beam (or a given reduced ``model`` of it).

    Interfaces are the joint nodes (O at node 1; A at node 9, or B at node 13) with the
    DOFs (ux, uy, rz) = (u, v, θ); the output points are all nodes, named
    ``node1`` … ``node13`` (the paper's numbering); reference conditions are those of
    the configuration (u1 = v1 = v_A = 0, or u1 = v1 = θ1 = 0 for the cantilever).
    """
    from fxcb.modelio import SCHEMA_VERSION, UNITS, FlexibleBody

    if model is None:
        beam, model = reduce_beam(config_name, method, modes, fixed_interface_modes, elements)
    assert beam is not None
    cfg = configuration(config_name)
    section = beam.section
    phi = model.transform
    r = phi.shape[1]
    nodes = section.nodes
    node_basis = np.stack([phi[0::3], phi[1::3]], axis=1)                   # (N, 2, r)
    names = {1: "O", 9: "A", 13: "B"}
    joint_nodes = cfg.joint_nodes
    if_names = tuple(names[j] for j in joint_nodes)
    if_rows = np.vstack([phi[3 * (j - 1):3 * j] for j in joint_nodes])
    labels = {"u": "ux", "v": "uy", "theta": "rz"}
    ref_labels: tuple[str, ...] = ()
    if model.reference is not None:
        ref_labels = tuple(
            f"{names[i // 3 + 1]}.{labels[('u', 'v', 'theta')[i % 3]]}"
            for i in model.reference.fixed)
    geo: dict[str, FloatArray] = {}
    if model.reference is not None and any(i % 3 == 0 for i in model.reference.fixed):
        support = _axial_support(model, beam)
        zero = np.zeros((r, r))
        for key, (e_xx, c_x) in {"rotation_xx": (1.0, 0.0), "acceleration_x": (0.0, 1.0)}.items():
            kg = geometric_stiffness_1d(section, axial_force(section, e_xx, c_x, support))
            geo[key] = phi.T @ (kg @ phi)
        for key in ("rotation_xy", "rotation_yy", "acceleration_y"):
            geo[key] = zero.copy()
    cells = np.column_stack([np.arange(nodes - 1), np.arange(1, nodes)])
    return FlexibleBody(
        schema_version=SCHEMA_VERSION, name=f"paper_beam_{config_name}", method=model.method.value,
        units=dict(UNITS["SI"]), gdim=2, stiffness=model.stiffness, mass=model.mass,
        frequencies_hz=model.frequencies_hz, coordinate_labels=model.coordinate_labels,
        interface_names=if_names,
        interface_positions=np.array([[beam.x[j - 1], 0.0] for j in joint_nodes]),
        interface_couplings=tuple("rigid" for _ in joint_nodes),
        interface_dof_labels=tuple(f"{n}.{c}" for n in if_names for c in DOFS_2D),
        interface_basis=if_rows, reference_conditions=ref_labels,
        output_points=np.column_stack([beam.x, np.zeros(nodes)]), point_basis=node_basis,
        node_coordinates=np.column_stack([beam.x, np.zeros(nodes)]), node_basis=node_basis,
        cell_type="interval", cells=cells, inertia=invariants(section, phi),
        verification=tuple(c.as_dict() for c in model.checks),
        provenance={"beam": {"configuration": config_name, "elements": section.elements,
                             "fixed_interface_modes": fixed_interface_modes, "modes": modes},
                    "point_names": [f"node{j + 1}" for j in range(nodes)]},
        geometric_stiffness=geo,
    )
