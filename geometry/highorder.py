"""High-order meshing: mesh generation, curved second-order nodes, and straightening of
curved elements that came out inverted.
"""
from __future__ import annotations

import gmsh
import numpy as np

from fxcb.arrays import IndexArray

from .session import run_gmsh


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


def _straighten(element_type: int, rows: IndexArray) -> None:
    """Set each non-vertex node of the given elements (rows of node tags) to the
    midpoint of its edge's two vertices.
    """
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


def inverted_elements(gdim: int) -> dict[int, IndexArray]:
    """Element type -> node-tag rows of the gdim-elements whose Jacobian is not
    positive at all their nodes and barycentre.

    The Jacobian J = Σ_k x_k ⊗ ∇N_k is evaluated with numpy.  gmsh's tetrahedra are
    positively oriented; for planar triangles the signed in-plane determinant is compared
    with the orientation of most elements.
    """
    node_tags, node_xyz, _ = gmsh.model.mesh.getNodes()
    xyz = np.zeros((int(np.max(node_tags)) + 1, 3))
    xyz[np.asarray(node_tags, dtype=np.int64)] = np.reshape(node_xyz, (-1, 3))
    bad: dict[int, IndexArray] = {}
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


def scale_nodes(scale: float) -> None:
    """Multiply every mesh node's coordinates by ``scale`` (x ← scale · x; the CAD stays
    as it was: only the mesh is used after this).
    """
    tags, xyz, _ = gmsh.model.mesh.getNodes(returnParametricCoord=False)
    x = np.asarray(xyz, float).reshape(-1, 3) * scale
    for t, p in zip(tags.tolist(), x.tolist(), strict=True):
        gmsh.model.mesh.setNode(t, p, [])


def mesh_order(gdim: int) -> int:
    """Geometric order of the cells of dimension gdim in the current model (0 if none)."""
    orders = {gmsh.model.mesh.getElementProperties(t)[2] for t in gmsh.model.mesh.getElementTypes(gdim)}
    return max(orders) if orders else 0
