"""Shared machinery of the geometry builders: result type, gmsh session, validation, cuts.

Every builder follows the same sequence: :func:`start_model` (initialise gmsh if needed,
clear it, add a fresh model, reset the meshing options), build the CAD with the
OpenCASCADE kernel, :func:`fragment_at_cuts` so that the planes x = c are made of mesh
facets, define the physical groups with :class:`GroupRegistry`, and :func:`generate`
(mesh of dimension gdim, then curved second-order nodes for order 2; inverted curved
slivers are straightened).  gmsh steps that can fail mid-mesh go through
:func:`run_gmsh`, which keeps a failure from poisoning later builds in the process.

Lengths are in metres (SI).  The cell group is always named ``"body"``.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import gmsh
import numpy as np

def _restore_sigint_at_import() -> None:
    import signal
    import threading

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.default_int_handler)


_restore_sigint_at_import()   # importing gmsh resets SIGINT to the OS default

CELL_GROUP = "body"
"""Name of the physical group that holds every cell."""

CURVATURE_ELEMENTS = 12
"""Elements per 2π of boundary curvature used by builders with small holes."""

_BIG = 1.0e30

_session_started = False
"""True once this module has called gmsh.initialize() (gmsh 4.8 has no isInitialized)."""


@dataclass(frozen=True)
class GeometryResult:
    """A meshed gmsh model, left as gmsh's current model.

    Attributes:
        gdim: Geometric (and topological) dimension, 2 or 3.
        groups: Physical group name -> (dim, physical tag).  Tags are unique across
            dimensions; names on the same entities share one tag (e.g. "x=0" and
            "end_x0"), and the gmsh model carries the first name only.
        cell_group: Name of the cell group, always ``"body"``.
        axis_cuts: Sorted x positions [m] where the mesh is conforming and which have a
            group ``f"x={c:g}"`` (see :func:`cut_group_name`).
        kind: Builder kind ("rod2d", "rod3d", "conrod2d", "conrod3d", "file").
        parameters: Resolved parameters (defaults filled in), for provenance.
            Dimensions in metres; 2D kinds carry ``thickness`` [m] for plane stress.
        mesh_size: Characteristic element size [m] requested.
        order: Geometric order of the mesh, 1 or 2.
        x_extent: (x_min, x_max) [m] of the body.
        subdomains: Only for kind "file": further cell-dimension physical groups of the
            file, name -> gmsh entity tags.  They are removed from the gmsh model's
            physical groups, because ``gmshio.model_to_mesh`` would take their cells a
            second time.
        straightened: Order 2 only: number of curved elements that came out inverted
            and were given straight sides (normally 0; see ``common.generate``).
    """

    gdim: int
    groups: dict[str, tuple[int, int]]
    cell_group: str
    axis_cuts: tuple[float, ...]
    kind: str = ""
    parameters: dict[str, float | str] = field(default_factory=dict)
    mesh_size: float = 0.0
    order: int = 1
    x_extent: tuple[float, float] = (0.0, 0.0)
    subdomains: dict[str, tuple[int, ...]] = field(default_factory=dict)
    straightened: int = 0

    def group(self, name: str) -> tuple[int, int]:
        """(dim, physical tag) of a group; ValueError listing the groups if unknown."""
        try:
            return self.groups[name]
        except KeyError:
            raise ValueError(
                f"no physical group {name!r}; groups are {', '.join(sorted(self.groups))}"
            ) from None


# --------------------------------------------------------------------------- session


def ensure_session() -> None:
    """Initialise gmsh if needed and silence its terminal output.

    gmsh 4.8 has no ``isInitialized``: this module tracks its own initialisation, and
    re-initialises if someone called ``gmsh.finalize()`` since (``getCurrent`` raises
    then).  If the caller initialised gmsh itself, ``gmsh.initialize`` is a no-op.
    """
    global _session_started
    if _session_started:
        try:
            gmsh.model.getCurrent()
        except Exception:  # finalized behind our back
            _session_started = False
    if not _session_started:
        gmsh.initialize(readConfigFiles=False)
        _session_started = True
        _restore_sigint()
    gmsh.option.setNumber("General.Terminal", 0)


def _restore_sigint() -> None:
    """Importing gmsh resets SIGINT to the OS default (Ctrl-C kills the process with no
    clean-up); give Python its KeyboardInterrupt back so that partial outputs are
    removed."""
    import signal
    import threading

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.default_int_handler)


def close_session() -> None:
    """Finalise gmsh if this module initialised it (optional; e.g. at process end)."""
    global _session_started
    if _session_started:
        try:
            gmsh.finalize()
        except Exception:
            pass
        _session_started = False


def start_model(name: str, mesh_size: float, curvature_elements: int = 0) -> None:
    """Clear gmsh, add a fresh current model and reset the meshing options.

    Options are process-global in gmsh, so every option a builder relies on is set
    here on each call (parametric sweeps stay independent of earlier calls).

    Args:
        name: Model name.
        mesh_size: Characteristic element size [m] (``Mesh.MeshSizeMax``).
        curvature_elements: Elements per 2π of curvature (``Mesh.MeshSizeFromCurvature``),
            0 to switch curvature sizing off.
    """
    ensure_session()
    gmsh.clear()
    gmsh.model.add(name)
    set_mesh_options(mesh_size, curvature_elements)
    for key, value in (
        ("Mesh.ElementOrder", 1),
        ("Mesh.SecondOrderIncomplete", 0),
        ("Mesh.SecondOrderLinear", 0),
        ("Mesh.HighOrderOptimize", 0),
        ("Mesh.RecombineAll", 0),
        ("Mesh.Algorithm", 6),
        ("Mesh.Algorithm3D", 1),
        ("Mesh.MeshSizeFromPoints", 1),
        ("Mesh.MeshSizeExtendFromBoundary", 1),
        ("Mesh.MeshSizeFactor", 1.0),
    ):
        gmsh.option.setNumber(key, value)


def set_mesh_options(mesh_size: float, curvature_elements: int = 0) -> None:
    """Set the size options: max = mesh_size [m], min = 0, curvature sizing."""
    gmsh.option.setNumber("Mesh.MeshSizeMax", mesh_size)
    gmsh.option.setNumber("Mesh.MeshSizeMin", 0.0)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", curvature_elements)


def generate(gdim: int, order: int) -> int:
    """Mesh the current model in dimension gdim; order 2 gets curved P2 nodes.

    ``setOrder(2)`` places the new nodes on the CAD geometry (curved boundaries), which
    recovers the section properties that straight-sided elements lose.  Curving can
    invert thin elements (slivers next to a curved face, e.g. a cut close to an end or
    tangent to a hole): those are straightened (see :func:`straighten_inverted`).

    Returns:
        The number of curved elements that had to be straightened (0 for order 1).

    Raises:
        ValueError: naming ``mesh.size`` if gmsh reports an error while meshing.
    """
    errors = run_gmsh(lambda: gmsh.model.mesh.generate(gdim))
    if not errors and order == 2:
        errors = run_gmsh(lambda: gmsh.model.mesh.setOrder(2))
    if errors:
        raise ValueError(
            f"mesh.size: gmsh could not mesh the geometry: {errors[0]} (a cut tangent to a "
            "hole or very close to a face can cause this; try another mesh.size or move "
            "geometry.cuts)"
        )
    return straighten_inverted(gdim) if order == 2 else 0


def run_gmsh(step: Callable[[], object]) -> list[str]:
    """Run a gmsh step with errors logged instead of raised; return the error messages.

    gmsh 4.8 raises from inside mesh generation without releasing its internal lock:
    every later ``generate`` in the process then silently produces an empty mesh ("I'm
    busy! Ask me that later...") until ``gmsh.finalize()``.  With
    ``General.AbortOnError`` = 0 the step returns normally and the lock is released.
    """
    previous = gmsh.option.getNumber("General.AbortOnError")
    gmsh.option.setNumber("General.AbortOnError", 0)
    gmsh.logger.start()
    try:
        step()
        messages = gmsh.logger.get()
    finally:
        gmsh.logger.stop()
        gmsh.option.setNumber("General.AbortOnError", previous)
    return [m.removeprefix("Error: ") for m in messages if m.startswith("Error")]


def straighten_inverted(gdim: int, passes: int = 5) -> int:
    """Move the edge nodes of inverted curved elements to their edge midpoints.

    Straight-sided P2 elements are as valid as the P1 mesh; only the few inverted
    elements lose their curvature (their boundary edge nodes leave the CAD surface by
    the chord sagitta).  Repeated because a straightened shared node changes neighbours.
    gmsh's high-order optimisers were tried instead: they are slow on large meshes,
    fail on some slivers, and a failed "HighOrder" pass spoils a later "HighOrderElastic".

    Returns:
        Number of elements straightened.

    Raises:
        ValueError: naming ``mesh.size`` if elements are still inverted after that.
    """
    straightened = 0
    for _ in range(passes):
        bad = inverted_elements(gdim)
        if not bad:
            return straightened
        for element_type, rows in bad.items():
            straightened += len(rows)
            _straighten(element_type, rows)
    bad = inverted_elements(gdim)
    if bad:
        count = sum(len(rows) for rows in bad.values())
        raise ValueError(
            f"mesh.size: the mesh has {count} inverted elements even with straight sides; "
            "use another mesh.size, or keep geometry.cuts away from the ends and holes"
        )
    return straightened


def _straighten(element_type: int, rows: np.ndarray) -> None:
    """Set each non-vertex node of the given elements (rows of node tags) to the
    midpoint of its edge's two vertices."""
    _, dim, order, num_nodes, local, num_vertices = gmsh.model.mesh.getElementProperties(element_type)
    if order != 2:
        raise ValueError(f"mesh.order: cannot straighten elements of order {order}")
    ref = np.reshape(local, (num_nodes, dim))
    edges = []
    for k in range(num_vertices, num_nodes):
        pair = [
            (a, b)
            for a in range(num_vertices)
            for b in range(a + 1, num_vertices)
            if np.allclose((ref[a] + ref[b]) / 2, ref[k])
        ]
        edges.append((k, *pair[0]))
    done: set[int] = set()
    for row in rows:
        for k, a, b in edges:
            tag = int(row[k])
            if tag in done:
                continue
            xa = gmsh.model.mesh.getNode(int(row[a]))[0]
            xb = gmsh.model.mesh.getNode(int(row[b]))[0]
            gmsh.model.mesh.setNode(tag, list((np.asarray(xa) + np.asarray(xb)) / 2), [])
            done.add(tag)


def inverted_elements(gdim: int) -> dict[int, np.ndarray]:
    """Element type -> node-tag rows of the gdim-elements whose Jacobian is not
    positive at all their nodes and barycentre.

    The Jacobian J = Σ_k x_k ⊗ ∇N_k is evaluated with numpy.  gmsh's tetrahedra are
    positively oriented; for planar triangles the signed in-plane determinant is compared
    with the orientation of most elements.
    """
    node_tags, node_xyz, _ = gmsh.model.mesh.getNodes()
    xyz = np.zeros((int(np.max(node_tags)) + 1, 3))
    xyz[np.asarray(node_tags, dtype=np.int64)] = np.reshape(node_xyz, (-1, 3))
    bad: dict[int, np.ndarray] = {}
    for element_type in gmsh.model.mesh.getElementTypes(gdim):
        _, _, _, num_nodes, local, _ = gmsh.model.mesh.getElementProperties(element_type)
        points = np.zeros((num_nodes + 1, 3))
        points[:num_nodes, :gdim] = np.reshape(local, (num_nodes, gdim))
        points[num_nodes, :gdim] = 1.0 / (gdim + 1)
        _, grads, _ = gmsh.model.mesh.getBasisFunctions(element_type, points.ravel(), "GradLagrange")
        grads = np.reshape(grads, (len(points), num_nodes, 3))[:, :, :gdim]
        connectivity = np.asarray(gmsh.model.mesh.getElementsByType(element_type)[1], dtype=np.int64)
        rows = connectivity.reshape(-1, num_nodes)
        x = xyz[rows][:, :, :gdim]  # (elements, nodes, gdim)
        dets = np.array([np.linalg.det(np.einsum("eki,kj->eij", x, grad)) for grad in grads])
        if gdim == 2:
            dets *= 1.0 if np.median(dets[-1]) > 0.0 else -1.0
        inverted = dets.min(axis=0) <= 0.0
        if np.any(inverted):
            bad[element_type] = rows[inverted]
    return bad


def mesh_order(gdim: int) -> int:
    """Geometric order of the cells of dimension gdim in the current model (0 if none)."""
    orders = {gmsh.model.mesh.getElementProperties(t)[2] for t in gmsh.model.mesh.getElementTypes(gdim)}
    return max(orders) if orders else 0


# ------------------------------------------------------------------------ validation


def check_mesh_size(mesh_size: float) -> float:
    """mesh_size [m] as float; ValueError naming ``mesh.size`` unless finite and > 0."""
    value = _as_float(mesh_size, "mesh.size")
    if not value > 0.0:
        raise ValueError(f"mesh.size must be positive, got {mesh_size!r}")
    return value


def check_order(order: int) -> int:
    """order as int; ValueError naming ``mesh.order`` unless it is 1 or 2."""
    if isinstance(order, bool) or order not in (1, 2):
        raise ValueError(f"mesh.order must be 1 or 2, got {order!r}")
    return int(order)


def resolve_params(
    kind: str, params: Mapping[str, float | str], defaults: Mapping[str, float]
) -> dict[str, float]:
    """Fill in defaults and convert to float; reject unknown keys and non-finite values.

    Raises:
        ValueError: naming ``geometry.<key>`` (for unknown keys the message lists the
            valid keys).
    """
    unknown = [key for key in params if key not in defaults]
    if unknown:
        raise ValueError(
            f"geometry.{unknown[0]} is not a parameter of {kind}; "
            f"valid keys: {', '.join(defaults)}"
        )
    resolved = dict(defaults)
    for key, value in params.items():
        resolved[key] = _as_float(value, f"geometry.{key}")
    return resolved


def check_positive(values: Mapping[str, float], keys: Iterable[str] | None = None) -> None:
    """ValueError naming ``geometry.<key>`` for the first value that is not > 0."""
    for key in values if keys is None else keys:
        if not values[key] > 0.0:
            raise ValueError(f"geometry.{key} must be positive, got {values[key]!r}")


def _as_float(value: object, name: str) -> float:
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a number, got {value!r}")
    try:
        result = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(result):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return result


# ------------------------------------------------------------------------------ cuts


def cut_group_name(x: float) -> str:
    """Name of the section group at x = c [m]: ``f"x={c:g}"`` (e.g. "x=0.3048")."""
    return f"x={x + 0.0:g}"


def geometric_tolerance(x_extent: tuple[float, float], size: float) -> float:
    """Tolerance [m] for "lies on the plane x = c": 1e-6 of the body size, ≥ 1e-6 m.

    OpenCASCADE bounding boxes are padded by ~1e-7 m, so the tolerance must be larger.
    """
    return max(1.0e-6 * max(size, x_extent[1] - x_extent[0]), 1.0e-6)


def check_cuts(
    cuts: Sequence[float], x_extent: tuple[float, float], tol: float, ends_are_faces: bool
) -> tuple[float, ...]:
    """Validate cut positions against the body's x-extent; sorted, duplicates removed.

    Args:
        cuts: x positions [m].
        x_extent: (x_min, x_max) [m] of the body.
        tol: Geometric tolerance [m].
        ends_are_faces: True if the planes x = x_min and x = x_max are faces of the body
            (a rod); otherwise (a conrod, whose ends are tangent points) a cut must lie
            strictly inside.

    Raises:
        ValueError: naming ``geometry.cuts``.
    """
    if isinstance(cuts, (str, bytes)) or not isinstance(cuts, Sequence):
        raise ValueError(f"geometry.cuts must be a sequence of x positions, got {cuts!r}")
    x_min, x_max = x_extent
    by_name: dict[str, float] = {}
    for raw in cuts:
        c = _as_float(raw, "geometry.cuts") + 0.0
        inside = x_min + tol < c < x_max - tol
        at_end = abs(c - x_min) <= tol or abs(c - x_max) <= tol
        if not (inside or (ends_are_faces and at_end)):
            where = "[" if ends_are_faces else "("
            raise ValueError(
                f"geometry.cuts: the plane x = {c:g} does not intersect the body, "
                f"whose x-extent is {where}{x_min:g}, {x_max:g}{']' if ends_are_faces else ')'}"
            )
        name = cut_group_name(c)
        if name in by_name and abs(by_name[name] - c) > tol:
            raise ValueError(
                f"geometry.cuts: {by_name[name]!r} and {c!r} both give the group name {name!r}"
            )
        by_name[name] = c
    return tuple(sorted(by_name.values()))


def _cut_tool(gdim: int, c: float, box: tuple[float, ...]) -> tuple[int, int]:
    """A line (2D) or rectangle (3D) in the plane x = c covering the body's y(z)-box."""
    occ = gmsh.model.occ
    y0, z0, y1, z1 = box[1], box[2], box[4], box[5]
    pad = 0.1 * max(y1 - y0, z1 - z0) + 1.0e-3
    y0, y1, z0, z1 = y0 - pad, y1 + pad, z0 - pad, z1 + pad
    if gdim == 2:
        line = occ.addLine(occ.addPoint(c, y0, 0.0), occ.addPoint(c, y1, 0.0))
        return (1, line)
    corners = [occ.addPoint(c, y, z) for y, z in ((y0, z0), (y1, z0), (y1, z1), (y0, z1))]
    lines = [occ.addLine(corners[i], corners[(i + 1) % 4]) for i in range(4)]
    return (2, occ.addPlaneSurface([occ.addCurveLoop(lines)]))


def fragment_at_cuts(
    gdim: int, body: list[tuple[int, int]], cuts: Sequence[float], x_extent: tuple[float, float],
    tol: float,
) -> None:
    """Fragment the body with the planes x = c (not at the ends) and synchronize.

    The parts of the cutting planes outside the body are removed, so the model holds
    only the body's pieces; the sections x = c become shared faces (3D) / curves (2D).
    """
    occ = gmsh.model.occ
    occ.synchronize()
    interior = [c for c in cuts if x_extent[0] + tol < c < x_extent[1] - tol]
    if interior:
        box = gmsh.model.getBoundingBox(-1, -1)
        tools = [_cut_tool(gdim, c, box) for c in interior]
        occ.fragment(body, tools)
        occ.synchronize()
        free = [
            (gdim - 1, tag)
            for _, tag in gmsh.model.getEntities(gdim - 1)
            if len(gmsh.model.getAdjacencies(gdim - 1, tag)[0]) == 0
        ]
        if free:
            occ.remove(free, recursive=True)
    occ.synchronize()


def entities_on_plane(gdim: int, x: float, tol: float) -> list[int]:
    """Tags of the (gdim-1)-entities lying in the plane x = c [m] that bound the body.

    Candidates come from a loose bounding-box search (OpenCASCADE pads boxes by the
    shape tolerance, which booleans raise to ~5e-6 m); each is then checked by sampling
    its parametrisation: every sample must have |x − c| ≤ tol.
    """

    def on_plane(point: tuple[float, float, float]) -> bool:
        return abs(point[0] - x) <= tol

    loose = 1.0e3 * tol
    return _entities_where(gdim - 1, (x - loose, -_BIG, -_BIG, x + loose, _BIG, _BIG), on_plane)


def entities_on_cylinder(
    dim: int, centre: tuple[float, float], radius: float, z_range: tuple[float, float], tol: float
) -> list[int]:
    """Tags of the dim-entities on the circle/cylinder of the given radius [m] whose axis
    is parallel to z through centre (x, y) [m], within z_range; sampled like
    :func:`entities_on_plane`."""
    xc, yc = centre

    def on_cylinder(point: tuple[float, float, float]) -> bool:
        return abs(math.hypot(point[0] - xc, point[1] - yc) - radius) <= tol

    pad = radius + 1.0e3 * tol
    box = (xc - pad, yc - pad, z_range[0] - pad, xc + pad, yc + pad, z_range[1] + pad)
    return _entities_where(dim, box, on_cylinder)


def _entities_where(
    dim: int,
    box: tuple[float, float, float, float, float, float],
    predicate: Callable[[tuple[float, float, float]], bool],
    samples: int = 5,
) -> list[int]:
    """dim-entities inside box that bound a higher entity and satisfy predicate at
    samples (per parametric direction) points of their parametrisation."""
    tags = []
    for _, tag in gmsh.model.getEntitiesInBoundingBox(*box, dim):
        if dim < gmsh.model.getDimension() and len(gmsh.model.getAdjacencies(dim, tag)[0]) == 0:
            continue
        low, high = gmsh.model.getParametrizationBounds(dim, tag)
        steps = [i / (samples - 1) for i in range(samples)]
        if dim == 1:
            params = [low[0] + s * (high[0] - low[0]) for s in steps]
        else:
            params = [
                value
                for su in steps
                for sv in steps
                for value in (low[0] + su * (high[0] - low[0]), low[1] + sv * (high[1] - low[1]))
            ]
        xyz = gmsh.model.getValue(dim, tag, params)
        points = [(xyz[i], xyz[i + 1], xyz[i + 2]) for i in range(0, len(xyz), 3)]
        if points and all(predicate(point) for point in points):
            tags.append(tag)
    return sorted(tags)


class GroupRegistry:
    """Defines physical groups with tags unique across dimensions (1, 2, 3, …).

    A group on exactly the same entities as an existing one (e.g. a cut at x = 0 and
    "end_x0") becomes an alias: same (dim, tag), no second gmsh physical group.  DOLFINx
    meshtags hold one value per facet, so a second group would be lost there anyway.
    """

    def __init__(self) -> None:
        self.groups: dict[str, tuple[int, int]] = {}
        self._by_entities: dict[tuple[int, frozenset[int]], tuple[int, int]] = {}

    def add(self, name: str, dim: int, tags: Sequence[int]) -> None:
        """Add physical group name on the dim-entities tags (raises if empty/duplicate)."""
        if not tags:
            raise ValueError(f"geometry: group {name!r} would be empty")
        if name in self.groups:
            raise ValueError(f"geometry: group {name!r} defined twice")
        key = (dim, frozenset(int(t) for t in tags))
        if key in self._by_entities:
            self.groups[name] = self._by_entities[key]
            return
        tag = 1 + max((t for _, t in self.groups.values()), default=0)
        gmsh.model.addPhysicalGroup(dim, sorted(key[1]), tag)
        gmsh.model.setPhysicalName(dim, tag, name)
        self.groups[name] = (dim, tag)
        self._by_entities[key] = (dim, tag)

    def add_body(self, gdim: int) -> None:
        """Group "body" on all gdim-entities of the current model."""
        self.add(CELL_GROUP, gdim, [tag for _, tag in gmsh.model.getEntities(gdim)])

    def add_cuts(self, gdim: int, cuts: Sequence[float], tol: float) -> None:
        """One group ``f"x={c:g}"`` per cut: the (gdim-1)-entities in the plane x = c."""
        for c in cuts:
            tags = entities_on_plane(gdim, c, tol)
            if not tags:
                raise ValueError(f"geometry.cuts: the plane x = {c:g} does not intersect the body")
            self.add(cut_group_name(c), gdim - 1, tags)
