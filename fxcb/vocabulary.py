"""The words fxcb's layers share, defined once: reduction methods and their rules,
interface couplings, node DOF names, factorisations, geometry kinds, unit systems and
their length scale.

This module imports nothing from fxcb (nor any third-party package), so every layer
may import it.  Equation numbers refer to Wang, Niu & Feng, Actuators 2023, 12, 65.
"""
from __future__ import annotations

from enum import Enum
from types import MappingProxyType


class Method(str, Enum):
    """The reduction methods (paper Sections 3 and 5), with the rules each follows."""

    NORMAL_MODES = "normal-modes"      # Eqs. 10–15
    CB = "cb"                          # Eqs. 16–25, non-orthogonal Φ_CB
    CB_ORTHOGONAL = "cb-orthogonal"    # Eqs. 26–31
    IMPROVED_CB_1 = "improved-cb-1"    # Eqs. 32–37
    IMPROVED_CB_2 = "improved-cb-2"    # Eqs. 38–43

    @classmethod
    def parse(cls, value: str | Method) -> Method:
        """The method named ``value``.

        Raises:
            ValueError: naming ``reduction.method`` and listing the methods.
        """
        try:
            return cls(value)
        except ValueError:
            names = ", ".join(m.value for m in cls)
            raise ValueError(f"reduction.method: {value!r} is not one of {names}") from None

    @property
    def orthogonal(self) -> bool:
        """Whether the transformation is M-orthonormal (K̄ = diag ω², M̄ = I)."""
        return self in (Method.NORMAL_MODES, Method.CB_ORTHOGONAL, Method.IMPROVED_CB_2)

    @property
    def needs_nodal_reference(self) -> bool:
        """Whether the method imposes nodal reference conditions itself (improved CB,
        Eqs. 33 and 38): mean-axis (free-free) does not fit it.
        """
        return self in (Method.IMPROVED_CB_1, Method.IMPROVED_CB_2)

    @property
    def uses_interfaces(self) -> bool:
        """Whether the method needs a boundary/interior partition (every CB variant)."""
        return self is not Method.NORMAL_MODES

    @property
    def keeps_rigid_modes(self) -> bool:
        """Whether a mean-axis (free-free) model keeps its rigid-body modes among its
        coordinates: only the non-orthogonal CB, whose coordinates are physical.
        """
        return self is Method.CB


#: The method of a spec (and of a scene's beam) that names none.
DEFAULT_METHOD = Method.IMPROVED_CB_2


class CouplingKind(str, Enum):
    """How an interface node is tied to its surface."""

    RIGID = "rigid"            # the surface moves as a rigid body with the node
    AVERAGING = "averaging"    # the node follows the surface's least-squares rigid motion


COUPLINGS: tuple[str, ...] = tuple(c.value for c in CouplingKind)

#: DOF names of an interface node, per dimension, in the order of q̂.
NODE_DOFS: MappingProxyType[int, tuple[str, ...]] = MappingProxyType({
    2: ("ux", "uy", "rz"),
    3: ("ux", "uy", "uz", "rx", "ry", "rz"),
})
DOFS_2D = NODE_DOFS[2]
DOFS_3D = NODE_DOFS[3]

#: The prefix of an output point's name: point j (0-based, the row of ``output.points``)
#: is ``point<j>`` in scenes, exports, completeness labels and messages alike.
POINT_PREFIX = "point"


def point_name(j: int) -> str:
    """The name of output point ``j`` (0-based row of ``output.points``), e.g. 'point0'."""
    return f"{POINT_PREFIX}{j}"


def point_index(name: str) -> int | None:
    """The row j of a ``point<j>`` name (:func:`point_name`), or None for any other."""
    digits = name[len(POINT_PREFIX):]
    return int(digits) if name.startswith(POINT_PREFIX) and digits.isdigit() else None


#: The rigid-body motions of a body per dimension (3 in 2D, 6 in 3D).
RIGID_MOTIONS: MappingProxyType[int, int] = MappingProxyType({2: 3, 3: 6})

#: Reference-condition word for the mean-axis (free-free) frame.
MEAN_AXIS = "mean-axis"

#: The K_ii solvers of ``reduction.solver``, by name → PETSc PC type: sparse
#: factorisations (MUMPS Cholesky or LU), or "iterative" (no factorisation: conjugate
#: gradients preconditioned by PETSc's algebraic multigrid GAMG with the rigid-body
#: near-nullspace, and shift-invert on those CG solves for the fixed-interface modes;
#: :mod:`fxcb.reduce.petsc`).
SOLVERS: MappingProxyType[str, str] = MappingProxyType({
    "mumps-cholesky": "cholesky",
    "mumps-lu": "lu",
    "iterative": "gamg",
})
#: The solver that needs no factorisation (and the direct ones, which do).
ITERATIVE = "iterative"
DIRECT_SOLVERS: tuple[str, ...] = tuple(s for s in SOLVERS if s != ITERATIVE)

#: Fixed-interface eigen solvers: "block" (block shift-invert Krylov–Schur on blocked
#: MUMPS solves, :mod:`fxcb.reduce.blockeig`) or SLEPc's "krylov-schur" (one solve per
#: Krylov vector), kept as a fallback.
EIGENSOLVERS: tuple[str, ...] = ("block", "krylov-schur")

#: The geometry kind of a user's own K and M with grid points (no mesh, no gmsh
#: builder); every kind, with its dimension and parts, is in :data:`geometry.kinds.KINDS`.
MATRICES_KIND = "matrices"

#: Unit systems → the name of each unit.
UNITS: MappingProxyType[str, MappingProxyType[str, str]] = MappingProxyType({
    "SI": MappingProxyType({"length": "m", "mass": "kg", "time": "s", "force": "N",
                            "stress": "Pa", "frequency": "Hz"}),
    "mm-t-s": MappingProxyType({"length": "mm", "mass": "t", "time": "s", "force": "N",
                                "stress": "MPa", "frequency": "Hz"}),
})
UNIT_SYSTEMS: tuple[str, ...] = tuple(UNITS)

#: Length of the system's unit per metre: the geometry builders' defaults are in
#: metres, so a default d [m] is d · LENGTH_SCALE[system] in the spec's unit.
LENGTH_SCALE: MappingProxyType[str, float] = MappingProxyType({"SI": 1.0, "mm-t-s": 1e3})
