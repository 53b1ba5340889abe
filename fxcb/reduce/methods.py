"""The normal-mode approach, Craig–Bampton and its orthogonal and improved variants.

All functions act on any symmetric sparse pair (K, M) of n physical coordinates and
return a frozen :class:`~fxcb.reduce.model.ReducedModel`.  Equation numbers refer to
Wang, Niu & Feng, Actuators 2023, 12, 65.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from types import MappingProxyType

import numpy as np
import scipy.sparse as sp

from fxcb import timing
from fxcb.arrays import FloatArray
from fxcb.constrain import ConstraintBasis, Partition, ReferenceConditions
from fxcb.reduce.backend import (
    CLUSTER_LOOKAHEAD,
    Backend,
    EigenPairs,
    Matrix,
    complete_cluster,
    kept_count,
)
from fxcb.reduce.model import ReducedModel
from fxcb.reduce.scipy import SCIPY
from fxcb.reduce.verify import (
    ModeCheck,
    check_modes,
    dense_count_below,
    sturm_shift,
    with_rigid,
    with_sturm,
)
from fxcb.vocabulary import Method


@dataclass(frozen=True)
class CBParts:
    """The pieces of Φ_CB for one partition (Eqs. 20, 23).  Under MPI the blocks hold
    the interior rows this rank owns; :func:`ritz` assembles Φ_CB from them.

    Attributes:
        partition: the boundary/interior split.
        static: Φ_c = −K_ii⁻¹ K_ib, n_i × n_b.
        fixed: Φ_f, n_i × k, M_ii-orthonormal.
        fixed_omega2: ω² of Φ_f (k,).
        check: verification of the fixed-interface solve.
        row_range: the global rows [lo, hi) of K this process owns.
    """

    partition: Partition
    static: FloatArray
    fixed: FloatArray
    fixed_omega2: FloatArray
    check: ModeCheck
    row_range: tuple[int, int]

    def labels(self) -> tuple[str, ...]:
        """A name for each column of Φ_CB: the boundary DOFs, then the fixed-interface modes."""
        k = self.fixed.shape[1]
        return self.partition.boundary_labels + tuple(f"fixed-interface {j + 1}" for j in range(k))


def ritz(parts: CBParts) -> FloatArray:
    """Rows [lo, hi) of Φ_CB = [[I, 0], [Φ_c, Φ_f]] (Eq. 24) in the global order, from
    the locally owned interior rows of Φ_c and Φ_f.
    """
    p = parts.partition
    lo, hi = parts.row_range
    nb, k = p.n_boundary, parts.fixed.shape[1]
    phi = np.zeros((hi - lo, nb + k))
    bmask = (p.boundary >= lo) & (p.boundary < hi)
    phi[p.boundary[bmask] - lo, np.flatnonzero(bmask)] = 1.0
    imask = (p.interior >= lo) & (p.interior < hi)
    rows = p.interior[imask] - lo
    phi[rows, :nb] = parts.static
    phi[rows, nb:] = parts.fixed
    return phi



def cb_parts(k: Matrix, m: Matrix, partition: Partition, n_fixed: int,
             backend: Backend = SCIPY, rigid: FloatArray | None = None) -> CBParts:
    """Static constraint modes Φ_c = −K_ii⁻¹ K_ib (Eq. 20) and the ``n_fixed`` lowest
    fixed-interface modes (K_ii − ω² M_ii) φ = 0 (Eq. 22), with one factorisation of
    K_ii serving both (shift-invert about σ = 0), or, on the PETSc backend's iterative
    path, CG with algebraic multigrid (and shift-invert on it), to which ``rigid`` (local rows of K's
    coordinates, n × n_r, the body's rigid-body motions) is the near-nullspace.
    """
    if partition.n != backend.size(k):
        raise ValueError(f"partition of {partition.n} DOFs for K of {backend.size(k)}")
    if not 0 <= n_fixed <= partition.n_interior:
        raise ValueError(
            f"reduction.fixed_interface_modes: {n_fixed} requested, but there are "
            f"{partition.n_interior} interior DOFs"
        )
    ask = min(n_fixed + CLUSTER_LOOKAHEAD, partition.n_interior) if n_fixed else 0
    # the look-ahead pairs beyond n_fixed are wanted for their eigenvalues only (is
    # mode n_fixed in a cluster? the Sturm shift above the kept ones)
    sf = backend.static_and_fixed_modes(k, m, partition, ask, rigid=rigid, accurate=n_fixed)
    lam = sf.pairs.omega2
    keep = kept_count(lam, n_fixed)
    if keep == ask and ask < partition.n_interior and n_fixed:
        raise ValueError(
            f"reduction.fixed_interface_modes: mode {n_fixed} lies in a cluster of repeated "
            f"frequencies wider than {CLUSTER_LOOKAHEAD} modes; request {ask} or more")
    check = replace(sf.check, solver=getattr(backend, "used_solver", None))
    if keep:
        sigma = sturm_shift(lam, keep)
        found = backend.count_below(sf.k_ii, sf.m_ii, sigma)
        check = with_sturm(check, sigma, found, int(np.count_nonzero(lam < sigma)),
                           skipped=getattr(backend, "sturm_skipped", None))
    return CBParts(partition, sf.static, sf.pairs.vectors[:, :keep], lam[:keep], check,
                   sf.row_range)


@dataclass(frozen=True)
class _Stage2:
    """The kept solutions of the second stage and the stiffness they are exact for."""

    omega2: FloatArray
    vectors: FloatArray
    check: ModeCheck
    stiffness: FloatArray
    n_rigid: int


def _second_stage(k_hat: FloatArray, m_hat: FloatArray, count: int | None,
                  backend: Backend, rigid: FloatArray | None = None) -> _Stage2:
    """[K̂ − ω² M̂] A = 0 (Eq. 27) → N (Eq. 28), M̂-orthonormal.

    ``rigid`` (n̂ × n_r): the body's rigid-body motions in the reduced coordinates
    when K̂ is free-free (CB without reference conditions); they are the first
    n_r solutions (ω² = 0) and the elastic ones are solved in their M̂-orthogonal
    complement (:func:`fxcb.reduce.backend.rigid_dense_modes`), so no threshold and no
    shift decide which eigenvalue is rigid however the pencil is scaled.
    """
    n = k_hat.shape[0]
    count = n if count is None else count
    if not 0 < count <= n:
        raise ValueError(f"reduction.modes: {count} requested, the reduced basis has {n}")
    n_rigid = 0 if rigid is None else int(rigid.shape[1])
    with timing.stage("second stage"):
        sol = backend.dense_modes(k_hat, m_hat, n, rigid)
    pairs, k_used = sol.pairs, sol.stiffness
    with timing.stage("verification"):
        check = check_modes(k_used, m_hat, pairs.vectors, pairs.omega2, "second-stage")
        if n_rigid:
            check = with_rigid(check, n_rigid, sol.mean_axis_error or 0.0, sol.rigid_coupling)
        keep = complete_cluster(pairs.omega2, max(count, n_rigid),
                                float(np.abs(pairs.omega2).max()))
        sigma = sturm_shift(pairs.omega2, keep)
        check = with_sturm(check, sigma, dense_count_below(k_used, m_hat, sigma),
                           int(np.count_nonzero(pairs.omega2 < sigma)))
    return _Stage2(pairs.omega2[:keep], pairs.vectors[:, :keep], check, k_used, n_rigid)


def boundary_rigid(rigid: FloatArray, partition: Partition, row_range: tuple[int, int],
                   n_fixed: int, backend: Backend) -> FloatArray:
    """The rigid motions R (local rows of K's coordinates) in CB coordinates,
    [R_b; 0]: Φ_CB [R_b; 0] = [R_b; Φ_c R_b] = R, since K R = 0 gives
    R_i = −K_ii⁻¹ K_ib R_b = Φ_c R_b (Eq. 20); replicated on every process.
    """
    lo, hi = row_range
    b = partition.boundary
    mine = (b >= lo) & (b < hi)
    rows = np.zeros((b.size, rigid.shape[1]))
    rows[mine] = rigid[b[mine] - lo]
    rows = backend.allsum(rows)
    return np.vstack([rows, np.zeros((n_fixed, rigid.shape[1]))])


def normal_modes(k: Matrix, m: Matrix, n_modes: int,
                 reference: ReferenceConditions | None = None,
                 backend: Backend = SCIPY, rigid: FloatArray | None = None) -> ReducedModel:
    """The normal-mode approach (Eqs. 10–15): the ``n_modes`` lowest mass-normalised
    modes of (B_rᵀ K B_r, B_rᵀ M B_r) (Eqs. 6, 11), expressed in full coordinates
    Φ = B_r A (n × n_modes).  Without ``reference`` the modes are free-free and
    include the rigid-body modes (ω = 0): give their motions as ``rigid`` (local rows
    of K's coordinates, n × n_r) and they are the first n_r modes by construction,
    the elastic ones being solved with them deflated.
    """
    basis = _basis(reference, backend.size(k))
    k_r, m_r = backend.project(k, basis), backend.project(m, basis)
    n_r = backend.size(k_r)
    if not 0 < n_modes <= n_r:
        raise ValueError(
            f"reduction.modes: {n_modes} requested, but the constrained problem has "
            f"{n_r} DOFs"
        )
    free = rigid if reference is None and rigid is not None and rigid.shape[1] else None
    n_rigid = 0 if free is None else int(free.shape[1])
    if n_modes < n_rigid:
        raise ValueError(f"reduction.modes: {n_modes} requested, fewer than the {n_rigid} "
                         "rigid-body modes of the free body")
    ask = min(n_modes + CLUSTER_LOOKAHEAD, n_r)
    with timing.stage("normal-mode eigen"):
        pairs = backend.lowest_modes(k_r, m_r, ask, shift=None, rigid=free,
                                     accurate=n_modes)
    keep = complete_cluster(pairs.omega2, n_modes, float(np.abs(pairs.omega2).max()))
    if keep == ask and ask < n_r:
        raise ValueError(f"reduction.modes: mode {n_modes} lies in a cluster of repeated "
                         f"frequencies wider than {CLUSTER_LOOKAHEAD} modes; request {ask} or more")
    sigma = sturm_shift(pairs.omega2, keep)
    expected = int(np.count_nonzero(pairs.omega2 < sigma))
    pairs = EigenPairs(pairs.omega2[:keep], pairs.vectors[:, :keep], n_rigid)
    n_modes = keep
    check = backend.check(k_r, m_r, pairs.vectors, pairs.omega2, "normal-modes")
    if n_rigid:
        # the mean-axis conditions ∫ρφ = 0, ∫ρ x × φ = 0: the rigid/elastic block of ΦᵀMΦ
        gram = backend.galerkin(m_r, pairs.vectors)[:n_rigid, n_rigid:]
        check = with_rigid(check, n_rigid, float(np.abs(gram).max()) if gram.size else 0.0)
    check = with_sturm(check, sigma, backend.count_below(k_r, m_r, sigma), expected)
    phi = backend.expand(basis, pairs.vectors, k)
    return ReducedModel(
        method=Method.NORMAL_MODES, transform=phi, stiffness=np.diag(pairs.omega2),
        mass=np.eye(n_modes), modes=phi, omega2=pairs.omega2,
        coordinate_labels=tuple(f"mode {j + 1}" for j in range(n_modes)),
        partition=None, reference=reference, fixed_interface_omega2=np.zeros(0),
        checks=(check,), rigid_modes=n_rigid,
    )


def craig_bampton(k: Matrix, m: Matrix, partition: Partition, n_fixed: int,
                  backend: Backend = SCIPY, rigid: FloatArray | None = None) -> ReducedModel:
    """Original (non-orthogonal) CB: Φ_CB = [[I, 0], [Φ_c, Φ_f]] (Eq. 24), with
    K̂ = Φ_CBᵀ K Φ_CB and M̂ = Φ_CBᵀ M Φ_CB (Eq. 26).  ``modes``/``omega2`` hold the
    solution of the reduced problem (Eq. 27), free-free (rigid modes included).

    With the body's rigid motions ``rigid`` (local rows, n × n_r) the rigid modes are
    identified exactly (:func:`boundary_rigid`) and the stored K̂ is the one with its
    rigid null space imposed (rigid motion of the body is exactly force-free, as a
    multibody code requires).
    """
    parts = cb_parts(k, m, partition, n_fixed, backend, rigid)
    phi = ritz(parts)
    k_hat, m_hat = backend.galerkin(k, phi), backend.galerkin(m, phi)
    r_cb = None if rigid is None else boundary_rigid(rigid, partition, parts.row_range,
                                                     parts.fixed.shape[1], backend)
    st = _second_stage(k_hat, m_hat, None, backend, r_cb)
    return ReducedModel(
        method=Method.CB, transform=phi, stiffness=st.stiffness, mass=m_hat,
        modes=phi @ st.vectors, omega2=st.omega2, coordinate_labels=parts.labels(),
        partition=partition, reference=None, fixed_interface_omega2=parts.fixed_omega2,
        checks=(parts.check, st.check), rigid_modes=st.n_rigid,
    )


def cb_orthogonal(k: Matrix, m: Matrix, partition: Partition, n_fixed: int,
                  n_modes: int | None = None, backend: Backend = SCIPY,
                  rigid: FloatArray | None = None) -> ReducedModel:
    """Orthogonal CB: Φ̄_CB = Φ_CB N (Eq. 31), N the ``n_modes`` lowest solutions of
    [K̂ − ω² M̂] A = 0 (Eqs. 27–28); all n_b + k of them by default.  ``rigid`` as in
    :func:`craig_bampton`: the first n_r modes are then the rigid-body modes.
    """
    parts = cb_parts(k, m, partition, n_fixed, backend, rigid)
    phi = ritz(parts)
    r_cb = None if rigid is None else boundary_rigid(rigid, partition, parts.row_range,
                                                     parts.fixed.shape[1], backend)
    st = _second_stage(backend.galerkin(k, phi), backend.galerkin(m, phi), n_modes, backend,
                       r_cb)
    return _orthogonal_model(Method.CB_ORTHOGONAL, phi @ st.vectors, st.omega2, partition,
                             None, parts, (parts.check, st.check), st.n_rigid)


def improved_cb_1(k: Matrix, m: Matrix, partition: Partition, n_fixed: int,
                  reference: ReferenceConditions, n_modes: int | None = None,
                  backend: Backend = SCIPY, rigid: FloatArray | None = None) -> ReducedModel:
    """Improved CB, method 1 (Eqs. 32–37): the reference conditions act on the identity
    block of Φ_CB, I_CB^r = B_CB^r I (Eq. 33).

    Eq. (35) is applied as Φ_CB^rc = Φ_CB diag(B_b, I_k), where B_b (n_b × (n_b − c))
    spans the boundary motions allowed by the conditions: for nodal conditions (the
    paper's B_CB^r = diag(0, 0, 1, 1, 0, 1), Eq. 34) the constrained unit displacements
    and their static modes are zeroed together, and those zero columns are removed,
    since they would make M̃ (Eq. 36) singular.  The frequencies then follow from
    [K̃ − ω² M̃] A = 0 (Eq. 37).  The conditions must involve boundary DOFs only.
    ``rigid`` (the body's rigid-body motions, local rows) serves the iterative K_ii
    solver only (:func:`cb_parts`).
    """
    outside = np.setdiff1d(reference.involved(), partition.boundary)
    if outside.size:
        raise ValueError(
            f"reference '{reference.name}': improved-cb-1 imposes conditions on the "
            f"boundary identity block only, but DOFs {outside.tolist()} are interior"
        )
    parts = cb_parts(k, m, partition, n_fixed, backend, rigid)
    phi_cb = ritz(parts)
    b_local = _boundary_basis(reference, partition)
    nb, kf = partition.n_boundary, parts.fixed.shape[1]
    select = sp.block_diag([b_local.matrix, sp.identity(kf)], format="csr")
    phi = np.asarray((select.T @ phi_cb.T).T)  # Φ_CB diag(B_b, I)
    k_t, m_t = backend.galerkin(k, phi), backend.galerkin(m, phi)
    st = _second_stage(k_t, m_t, n_modes, backend)
    omega2, a_mat, check = st.omega2, st.vectors, st.check
    labels = parts.labels()
    if b_local.is_selection:
        kept_labels = tuple(labels[j] for j in b_local.kept) + labels[nb:]
    else:
        kept_labels = tuple(f"boundary {j + 1}" for j in range(b_local.kept.size)) + labels[nb:]
    return ReducedModel(
        method=Method.IMPROVED_CB_1, transform=phi, stiffness=k_t, mass=m_t,
        modes=phi @ a_mat, omega2=omega2, coordinate_labels=kept_labels,
        partition=partition, reference=reference, fixed_interface_omega2=parts.fixed_omega2,
        checks=(parts.check, check),
    )


def improved_cb_2(k: Matrix, m: Matrix, partition: Partition, n_fixed: int,
                  reference: ReferenceConditions, n_modes: int | None = None,
                  backend: Backend = SCIPY, rigid: FloatArray | None = None) -> ReducedModel:
    """Improved CB, method 2 (Eqs. 38–43): the conditions act on K and M first,
    K^N = B_rᵀ K B_r, M^N = B_rᵀ M B_r (Eq. 38); then CB on the constrained pair
    (Eqs. 39–42) and orthogonalisation, Φ̄_CB^N = Φ_CB^N N^N (Eq. 43), returned in full
    coordinates B_r Φ̄_CB^N.  Constrained boundary DOFs leave the boundary set.
    ``rigid`` (the body's rigid-body motions, local rows) serves the iterative K_ii
    solver only (:func:`cb_parts`).
    """
    basis = reference.basis(protect=partition.boundary)
    b_red = basis.reduced_index(partition.boundary)
    lab = dict(zip(partition.boundary.tolist(), partition.boundary_labels, strict=False))
    labels = [lab[int(basis.kept[j])] for j in b_red]
    if basis.is_selection:
        # B_r selects coordinates: CB directly on K and M with the eliminated DOFs in
        # neither set (K_ii, K_ib and B_rᵀ K B_r Φ_n are the same numbers), so that no
        # constrained copy of K and M is formed; Φ is zero at the eliminated DOFs.
        boundary = basis.kept[b_red]
        order = np.argsort(boundary)
        part_n = Partition(n=partition.n, boundary=boundary[order],
                           interior=np.setdiff1d(basis.kept, boundary),
                           boundary_labels=tuple(labels[i] for i in order))
        parts = cb_parts(k, m, part_n, n_fixed, backend, rigid)
        phi = ritz(parts)
        st = _second_stage(backend.galerkin(k, phi), backend.galerkin(m, phi), n_modes,
                           backend)
        omega2, n_mat, check = st.omega2, st.vectors, st.check
        modes = phi @ n_mat
    else:
        k_n, m_n = backend.project(k, basis), backend.project(m, basis)
        part_n = Partition.from_boundary(backend.size(k_n), b_red, labels)
        parts = cb_parts(k_n, m_n, part_n, n_fixed, backend)
        phi_n = ritz(parts)
        st = _second_stage(backend.galerkin(k_n, phi_n), backend.galerkin(m_n, phi_n),
                           n_modes, backend)
        omega2, n_mat, check = st.omega2, st.vectors, st.check
        modes = backend.expand(basis, phi_n @ n_mat, k)
    return _orthogonal_model(Method.IMPROVED_CB_2, modes, omega2, partition, reference,
                             parts, (parts.check, check))


def _orthogonal_model(method: Method, modes: FloatArray, omega2: FloatArray,
                      partition: Partition, reference: ReferenceConditions | None,
                      parts: CBParts, checks: tuple[ModeCheck, ...],
                      n_rigid: int = 0) -> ReducedModel:
    r = omega2.size
    return ReducedModel(
        method=method, transform=modes, stiffness=np.diag(omega2), mass=np.eye(r),
        modes=modes, omega2=omega2,
        coordinate_labels=tuple(f"mode {j + 1}" for j in range(r)),
        partition=partition, reference=reference,
        fixed_interface_omega2=parts.fixed_omega2, checks=checks, rigid_modes=n_rigid,
    )


def _basis(reference: ReferenceConditions | None, n: int) -> ConstraintBasis:
    if reference is None:
        eye = sp.identity(n, format="csr")
        idx = np.arange(n)
        return ConstraintBasis(matrix=eye, kept=idx, removed=np.zeros(0, dtype=np.int64))
    if reference.n != n:
        raise ValueError(f"reference '{reference.name}' is for {reference.n} DOFs, K has {n}")
    return reference.basis()


def _boundary_basis(reference: ReferenceConditions, partition: Partition) -> ConstraintBasis:
    """B_b: the reference conditions restricted to the boundary coordinates."""
    local = {int(d): j for j, d in enumerate(partition.boundary)}
    fixed = [local[d] for d in reference.fixed]
    rows = None
    if reference.rows is not None:
        rows = sp.csr_matrix(reference.rows.tocsc()[:, partition.boundary])
    restricted = ReferenceConditions(
        name=reference.name, n=partition.n_boundary, fixed=tuple(fixed), rows=rows,
        labels=reference.labels,
    )
    return restricted.basis()


@dataclass(frozen=True)
class MethodCall:
    """The arguments of one reduction, the same for every method (:func:`reduce`)."""

    k: Matrix
    m: Matrix
    partition: Partition | None
    reference: ReferenceConditions | None
    n_fixed: int
    n_modes: int | None
    backend: Backend
    rigid: FloatArray | None

    @property
    def cb_partition(self) -> Partition:
        """The partition every CB method needs (ValueError when there is none)."""
        if self.partition is None:
            raise ValueError(f"{self.method_name} needs interfaces (a boundary partition)")
        return self.partition

    @property
    def nodal_reference(self) -> ReferenceConditions:
        """The reference conditions the improved methods need (ValueError when none)."""
        if self.reference is None:
            raise ValueError(f"{self.method_name} needs reference conditions")
        return self.reference

    method_name: str = ""


@dataclass(frozen=True)
class MethodEntry:
    """A reduction method with every part: its word, its builder and its rules.

    Attributes:
        method: the :class:`~fxcb.vocabulary.Method`.
        build: :class:`MethodCall` → the reduced model.
        reference: how the method treats reference conditions: "imposed" (the basis
            satisfies them: normal modes, improved CB), or "kept" (a free-free basis;
            the conditions go with the model for a scene to impose: cb, cb-orthogonal).
        doc: its docs entry (the paper's equations).
    """

    method: Method
    build: Callable[[MethodCall], ReducedModel]
    reference: str
    doc: str


def _normal(c: MethodCall) -> ReducedModel:
    if c.n_modes is None:
        raise ValueError("reduction.modes is required for normal-modes")
    return normal_modes(c.k, c.m, c.n_modes, c.reference, c.backend, c.rigid)


def _cb(c: MethodCall) -> ReducedModel:
    return craig_bampton(c.k, c.m, c.cb_partition, c.n_fixed, c.backend, c.rigid)


def _cb_orthogonal(c: MethodCall) -> ReducedModel:
    return cb_orthogonal(c.k, c.m, c.cb_partition, c.n_fixed, c.n_modes, c.backend, c.rigid)


def _improved(method: Callable[..., ReducedModel]) -> Callable[[MethodCall], ReducedModel]:
    """The builder of an improved CB method (:func:`improved_cb_1`, :func:`improved_cb_2`):
    both need the partition and the nodal reference conditions.
    """
    def build(c: MethodCall) -> ReducedModel:
        part = c.cb_partition
        return method(c.k, c.m, part, c.n_fixed, c.nodal_reference, c.n_modes, c.backend,
                      c.rigid)
    return build


def check_methods(entries: tuple[MethodEntry, ...]) -> MappingProxyType[Method, MethodEntry]:
    """The registry of ``entries`` by method, after checking that it is exhaustive (one
    entry per :class:`~fxcb.vocabulary.Method`, none twice) and that each has every part.

    Raises:
        RuntimeError: naming the method that is missing, doubled or incomplete.
    """
    out: dict[Method, MethodEntry] = {}
    for e in entries:
        if e.method in out:
            raise RuntimeError(f"reduction method {e.method.value!r} is registered twice")
        if not callable(e.build) or e.reference not in ("imposed", "kept") or not e.doc:
            raise RuntimeError(f"reduction method {e.method.value!r} lacks a part "
                               "(build, reference rule or doc)")
        out[e.method] = e
    missing = [m.value for m in Method if m not in out]
    if missing:
        raise RuntimeError(f"reduction methods without a registry entry: {', '.join(missing)}")
    return MappingProxyType(out)


#: Every reduction method, in the order of :class:`~fxcb.vocabulary.Method`.
METHODS: MappingProxyType[Method, MethodEntry] = check_methods((
    MethodEntry(Method.NORMAL_MODES, _normal, "imposed",
                "the normal-mode approach (Eqs. 10-15): the lowest modes under the "
                "reference conditions (none: mean-axis)"),
    MethodEntry(Method.CB, _cb, "kept",
                "Craig-Bampton (Eqs. 16-25): constraint modes and fixed-interface modes, "
                "non-orthogonal, physical boundary coordinates"),
    MethodEntry(Method.CB_ORTHOGONAL, _cb_orthogonal, "kept",
                "orthogonalised Craig-Bampton (Eqs. 26-31): the CB basis diagonalised"),
    MethodEntry(Method.IMPROVED_CB_1, _improved(improved_cb_1), "imposed",
                "improved CB 1 (Eqs. 32-37): the reference conditions imposed on the "
                "boundary block"),
    MethodEntry(Method.IMPROVED_CB_2, _improved(improved_cb_2), "imposed",
                "improved CB 2 (Eqs. 38-43): the reference conditions imposed, then "
                "orthogonalised"),
))


def reduce(k: Matrix, m: Matrix, method: Method | str, *,
           partition: Partition | None = None, reference: ReferenceConditions | None = None,
           n_fixed: int = 0, n_modes: int | None = None,
           backend: Backend = SCIPY, rigid: FloatArray | None = None) -> ReducedModel:
    """Dispatch to one method of :data:`METHODS` by name; see the individual functions
    for the equations.

    Args:
        k: symmetric sparse stiffness, n × n.
        m: symmetric sparse mass, n × n.
        method: one of :class:`Method`.
        partition: boundary/interior split (all CB methods).
        reference: reference conditions (normal-modes, improved-cb-1/2).
        n_fixed: number k of fixed-interface modes (CB methods).
        n_modes: modes kept (normal modes: required; CB: second-stage truncation).
        backend: the linear-algebra backend (default: numpy/scipy).
        rigid: the body's rigid-body motions (local rows of K's coordinates, n × n_r)
            for the methods whose problem is free-free (normal modes without
            reference conditions, cb, cb-orthogonal), and the near-nullspace of the
            iterative K_ii solver of every CB method.
    """
    meth = Method.parse(method)
    return METHODS[meth].build(MethodCall(k, m, partition, reference, n_fixed, n_modes,
                                          backend, rigid, meth.value))
