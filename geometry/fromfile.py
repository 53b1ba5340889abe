"""A user's geometry or mesh file: ``.msh`` (used as is), ``.geo`` or ``.step``/``.stp``.

The file's own physical groups are kept by name.  The cells must be covered by a
physical group: the only cell-dimension group, or the one named "body"; either way the
result's groups contain "body".  A STEP file has no physical groups, so "body" is made of
all its volumes (faces for a 2D STEP) and each boundary face (curve) becomes
"surface_<tag>" ("curve_<tag>").

Units: STEP files carry their length unit.  They are read in metres (gmsh's
``Geometry.OCCTargetUnit``), meshed there with ``mesh.size`` converted to metres, and
the mesh's nodes are then scaled into the spec's length unit (``length_unit``: "m" for
"SI", "mm" for "mm-t-s").  gmsh's meshing is not scale-invariant (the bracket's STEP
meshed in millimetres at size 4 and in metres at size 0.004 gives 942 and 943 nodes),
so this makes a spec in mm-t-s mesh exactly the SI mesh, scaled.  ``.geo`` and ``.msh``
files are unitless: their coordinates are taken in the spec's unit system as they
stand.

Mesh size: for ``.geo`` and STEP, ``mesh.size`` is the largest element size
(``Mesh.MeshSizeMax``); the sizes a ``.geo`` sets itself (point sizes, size fields)
refine below it down to ``mesh.size / 4`` (:data:`GEO_REFINEMENT`, ``Mesh.MeshSizeMin``),
so a bore refined by the file keeps its refinement and ``mesh.size`` still coarsens a
``.geo`` whose own sizes are far finer.  A ``.msh`` is used as it is: ``mesh.size`` is ignored (a one-line
note says so).

A ``.geo`` is a gmsh program.  Two guards stand between it and fxcb.  First, before gmsh
sees it, :func:`geometry.filecheck.check_geo` lexes it by gmsh 4.8's own rules (strings
without escapes, in double or single quotes) and refuses the directives that run a
command, read or write other files or end the process (:data:`GEO_UNSAFE`), and every
construct outside the geometry subset of the language (named commands such as
``Mesh 2;``, options other than ``Mesh.``/``Geometry.``, indexed options), unless the
spec sets ``geometry.trust_geo_code = true``.  ``Exit``/``Abort`` are refused even then,
also in every file a trusted ``.geo`` includes (whatever its name) or merges as code
(whose names must then be literal strings).  Second, gmsh reads every ``.geo`` and STEP
file in a separate, confined child process (:mod:`geometry.confine`: its own scratch
directory, memory, CPU, file-size and time limits, captured output, and as root no
network and no write outside the scratch directory) that hands back only the mesh as a
``.msh`` (read here after its header check); whatever ends that process (a crash, a
limit, ``Exit``) is one ``ValueError`` naming the file.  A trusted ``.geo`` runs in the
child too, with the limits, but without the network and file-system confinement.
"""
from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path

import gmsh

from fxcb.vocabulary import LENGTH_SCALE, UNITS

from .common import (
    CELL_GROUP,
    GeometryResult,
    GroupRegistry,
    generate,
    geometric_tolerance,
    mesh_order,
    run_gmsh,
    scale_nodes,
    set_mesh_options,
    start_model,
    straighten_inverted,
)
from .filecheck import (  # noqa: F401  (re-exported)
    GEO_NEVER,
    GEO_UNSAFE,
    MAX_GEO_BYTES,
    check_file,
    check_geo,
    geo_directives,
    geo_tokens,
    max_input_bytes,
)
from .refine import Refinement

SUFFIXES = (".msh", ".geo", ".step", ".stp")
"""File types accepted by :func:`build_file`."""

SCRIPTS = (".py",)
"""Programs that are not read as parts (:func:`unsupported`)."""


def unsupported(path: Path) -> str | None:
    """Why ``path`` is not a part file (None when its type is accepted).

    A gmsh-Python script is a program: running it would give it the user's rights, the
    file system and the network, with no way for fxcb to bound what it does (a
    ``.geo``'s few system directives can be refused token by token; Python's cannot).
    fxcb does not run it; the script's own output (``gmsh.write``) is a part file.
    """
    suffix = path.suffix.lower()
    if suffix in SCRIPTS:
        return (f"{path}: a gmsh-Python script is a program, which fxcb does not run; run "
                f"it yourself and give what it writes (gmsh.write(\"part.msh\") for the mesh "
                f"as is, or \"part.step\"), or for parameters to sweep a .geo with "
                f"DefineConstant[...]")
    if suffix not in SUFFIXES:
        return f"{path}: unsupported file type {path.suffix!r}; expected one of {', '.join(SUFFIXES)}"
    return None

FILE_KEYS = ("path", "thickness", "trust_geo_code", "length_unit")
"""Parameters of kind "file": ``path`` (str), the file to read, for a 2D body its
plane-stress ``thickness`` (required in 2D), ``trust_geo_code`` (bool, default false:
allow a ``.geo`` the whole language, :data:`GEO_UNSAFE` included, run without the
network and file-system confinement of :mod:`geometry.confine`) and ``length_unit``
("m" or "mm", the spec's unit system, set by the caller; default "m")."""



CAD_SCALE = {UNITS[s]["length"]: LENGTH_SCALE[s] for s in UNITS}
"""Spec length units (``length_unit``) per metre, the unit a STEP file is meshed in."""

GEO_REFINEMENT = 4.0
"""How much finer than ``mesh.size`` a file's own sizes may make the mesh."""

FILE_FILL = 0.1
"""The fraction of its bounding box a user part is assumed to fill for the size guard
(a low estimate: a connecting rod fills about 0.3 of its box)."""


def _check_budget(path: Path, box: Sequence[float], gdim: int, size: float, order: int) -> None:
    """The size guard of :mod:`fxcb.budget` on the file's bounding box, before meshing."""
    from fxcb.budget import check_mesh

    span = [box[3] - box[0], box[4] - box[1], box[5] - box[2]][:gdim]
    extents = {f"geometry.path ({path.name}, {'xyz'[d]} extent)": float(e)
               for d, e in enumerate(span)}
    check_mesh(extents, FILE_FILL, size, gdim, order)


def build_file(
    params: Mapping[str, float | str], mesh_size: float, order: int, cuts: Sequence[float],
    refine: Sequence[Refinement] = (),
) -> GeometryResult:
    """Read a file into a fresh gmsh model and mesh it (``.geo``/STEP) or keep its mesh.

    Not split: the file's path through gmsh (merge, checks, refinement, mesh or keep,
    groups, scaling) in the order gmsh needs it, inside one gmsh session.

    Args:
        params: ``{"path": str}``.
        mesh_size: Characteristic element size [spec length unit] for ``.geo``/STEP (a ``.msh`` mesh is
            kept as it is), already validated.
        order: 1 or 2, already validated.  A ``.msh`` of another order is converted with
            ``setOrder`` (without CAD the new nodes are straight).
        cuts: Must be empty (not supported for files).
        refine: Local sizes [spec length unit] (:mod:`geometry.refine`; a ``near``
            region's shape query resolved to its faces); not for a ``.msh``.

    Raises:
        ValueError: for unknown keys, cuts, an unsupported suffix, an unreadable file or a
            file without a physical group on its cells (the message names the path).
        FileNotFoundError: if the file does not exist (the message names the path).
    """
    unknown = [key for key in params if key not in FILE_KEYS]
    if unknown:
        raise ValueError(f"geometry.{unknown[0]} is not a parameter of file; valid keys: "
                         f"{', '.join(FILE_KEYS)}")
    if "path" not in params or not isinstance(params["path"], (str, Path)) or not str(params["path"]):
        raise ValueError(f"geometry.path must be a file name, got {params.get('path')!r}")
    if len(cuts) > 0:
        raise ValueError("geometry.cuts are not supported for kind 'file'; got " + repr(tuple(cuts)))
    path = Path(params["path"]).expanduser()
    suffix = path.suffix.lower()
    problem = unsupported(path)
    if problem:
        raise ValueError(problem)
    if not path.is_file():
        raise FileNotFoundError(f"geometry.path: no such file: {path}")
    trust = params.get("trust_geo_code", False)
    if not isinstance(trust, bool):
        raise ValueError(f"geometry.trust_geo_code must be true or false, got {trust!r}")
    unit = params.get("length_unit", "m")
    if unit not in ("m", "mm"):
        raise ValueError(f"geometry.length_unit must be 'm' or 'mm', got {unit!r}")
    check_file(path, trust)

    is_step = suffix in (".step", ".stp")
    # spec length units per unit of the gmsh model (a STEP is read in metres)
    scale = CAD_SCALE[unit] if is_step else 1.0
    if suffix == ".msh":
        start_model(path.stem or "file", 0.0)
        _merge(path, False)
        gdim = _model_dimension(path)
        _check_nodes(path)
        if mesh_order(gdim) == 0:
            raise ValueError(f"{path}: the file has no elements of dimension {gdim}")
        if mesh_order(gdim) != order:
            gmsh.model.mesh.setOrder(order)
        straightened = straighten_inverted(gdim) if order == 2 else 0
        if mesh_size > 0.0:
            _note(f"{path.name}: a .msh is used as it is; mesh.size is ignored")
        if refine:
            raise ValueError("mesh.refine: a .msh is used as it is: it cannot be refined")
    else:
        if not mesh_size > 0.0:
            raise ValueError("mesh.size: required for a .geo or STEP file")
        from .confine import run

        values = _onelab_numbers()
        # the refinements in the unit the file is meshed in (a STEP: metres)
        records = [r.scaled(1.0 / scale).record() for r in refine]
        result, data = run("mesh", path, trust, values=values, mesh_size=mesh_size,
                           order=order, scale=scale, refine=records)
        straightened = _handed_back(path, result, data)
        gdim = _model_dimension(path)
        _check_nodes(path)
        if mesh_order(gdim) != order:
            raise ValueError(f"{path}: the mesh handed back by gmsh is not of order {order}")

    groups, subdomains = _collect_groups(path, gdim)
    x = gmsh.model.mesh.getNodes()[1].reshape(-1, 3)[:, 0]
    return GeometryResult(
        gdim=gdim,
        groups=groups,
        cell_group=CELL_GROUP,
        axis_cuts=(),
        kind="file",
        parameters={"path": str(path), **({"thickness": float(params["thickness"])}
                                           if "thickness" in params else {})},
        # ("length_unit" and "trust_geo_code" are the spec's, recorded there)
        mesh_size=mesh_size,
        order=order,
        x_extent=(float(x.min()), float(x.max())),
        subdomains=subdomains,
        straightened=straightened,
    )



def _onelab_numbers() -> dict[str, float]:
    """The ONELAB numbers set in this process (the .geo parameters of the build, set by
    :func:`geometry.parameters.onelab_values`), handed to the child.
    """
    import json

    from .common import ensure_session

    ensure_session()
    data = json.loads(gmsh.onelab.get() or "{}")
    out = {}
    for entry in data.get("onelab", {}).get("parameters", []):
        name = str(entry.get("name", ""))
        values = entry.get("values") or []
        if entry.get("type") == "number" and len(values) == 1 and \
                not name.startswith(("Gmsh/", "ONELAB/")):
            out[name] = float(values[0])
    return out


def _model_dimension(path: Path) -> int:
    gdim = gmsh.model.getDimension()
    if gdim not in (2, 3):
        raise ValueError(f"{path}: expected a 2D or 3D model, got dimension {gdim}")
    box = gmsh.model.getBoundingBox(-1, -1)
    tol = geometric_tolerance((box[0], box[3]), max(box[4] - box[1], box[5] - box[2]))
    if gdim == 2 and max(abs(box[2]), abs(box[5])) > tol:
        raise ValueError(f"{path}: a 2D model must lie in the plane z = 0 (z from {box[2]:g} to {box[5]:g})")
    return int(gdim)


def _handed_back(path: Path, result: Mapping[str, object], data: bytes | None) -> int:
    """Read the child's mesh into a fresh model of this process; its straightened count."""
    from .confine import read_mesh

    straightened = result.get("straightened")
    if not isinstance(straightened, int) or data is None:
        raise ValueError(f"{path}: the gmsh process handed back an unreadable result")
    read_mesh(path, data)
    return straightened


def mesh_here(path: Path, out: Path, values: Mapping[str, float], mesh_size: float,
              order: int, scale: float, refine: Sequence[Refinement] = ()
              ) -> dict[str, object]:
    """Read a ``.geo`` or STEP file in this process and mesh it (the child's part of
    :func:`build_file`, :mod:`geometry.confine`): the size guard on its bounding box,
    ``mesh.size`` as the largest element size, the order, a STEP's groups and units;
    the mesh is written to ``out`` (``.msh`` 4.1, every element, binary).

    Args:
        path: The file (in the child's scratch directory unless trusted).
        out: The ``.msh`` to write.
        values: ONELAB numbers to set before reading (the .geo's parameters).
        mesh_size: Largest element size [spec length unit].
        order: 1 or 2.
        scale: Spec length units per unit of the gmsh model (a STEP is read in metres).
        refine: Local sizes in the gmsh model's unit (:func:`geometry.refine.prepare`).

    Returns:
        ``{"straightened": n}``: elements straightened by :func:`straighten_inverted`.

    Raises:
        ValueError: naming the file.
    """
    from .parameters import onelab_values

    suffix = path.suffix.lower()
    is_step = suffix in (".step", ".stp")
    start_model(path.stem or "file", mesh_size / scale)
    with onelab_values(path, values) if values else _nothing():
        _merge(path, is_step)
    gdim = gmsh.model.getDimension()
    if gdim not in (2, 3):
        raise ValueError(f"{path}: expected a 2D or 3D model, got dimension {gdim}")
    box = tuple(scale * v for v in gmsh.model.getBoundingBox(-1, -1))
    tol = geometric_tolerance((box[0], box[3]), max(box[4] - box[1], box[5] - box[2]))
    if gdim == 2 and max(abs(box[2]), abs(box[5])) > tol:
        raise ValueError(f"{path}: a 2D model must lie in the plane z = 0 (z from {box[2]:g} to {box[5]:g})")
    if is_step and not gmsh.model.getPhysicalGroups():
        _name_step_entities(gdim)
    _collect_groups(path, gdim, check_only=True)
    _check_budget(path, box, gdim, mesh_size, order)
    set_mesh_options(mesh_size / scale)
    # mesh.size caps every size; a .geo's own sizes refine down to mesh.size / 4
    # (see the module docstring); a STEP file has none: mesh.size alone
    if is_step:
        gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
    else:
        gmsh.option.setNumber("Mesh.MeshSizeMin", mesh_size / scale / GEO_REFINEMENT)
    gmsh.option.setNumber("Mesh.MeshSizeFactor", 1.0)
    gmsh.option.setNumber("Mesh.ElementOrder", 1)
    gmsh.model.mesh.clear()
    from .refine import check_meshed, prepare

    prepare(refine, mesh_size / scale, gdim, FILE_FILL, order)
    straightened = generate(gdim, order)
    check_meshed(refine, gdim, order)
    if scale != 1.0:
        scale_nodes(scale)
    _check_nodes(path)
    from .confine import write_mesh

    write_mesh(out)
    return {"straightened": int(straightened)}


@contextmanager
def _nothing() -> Iterator[None]:
    yield


def _merge(path: Path, is_step: bool) -> None:
    """gmsh.merge the file; gmsh errors become ValueError naming the path.  STEP is
    converted to metres.
    """
    if is_step:
        gmsh.option.setString("Geometry.OCCTargetUnit", "M")
    try:
        errors = run_gmsh(lambda: gmsh.merge(str(path)))
    except Exception as exc:  # gmsh raises plain Exception
        raise ValueError(f"{path}: gmsh could not read the file: {_first(str(exc))}") from None
    finally:
        if is_step:
            gmsh.option.setString("Geometry.OCCTargetUnit", "")
    if errors:
        raise ValueError(f"{path}: gmsh could not read the file: {_first(errors[0])}")


def _first(text: str) -> str:
    lines = text.strip().splitlines()
    return (lines[0] if lines else "unknown error")[:300]


def _note(message: str) -> None:
    import sys

    print(f"fxcb: note: {message}", file=sys.stderr, flush=True)


def _check_nodes(path: Path) -> None:
    """Every node coordinate finite."""
    import numpy as np

    xyz = gmsh.model.mesh.getNodes()[1]
    if xyz.size and not np.all(np.isfinite(xyz)):
        raise ValueError(f"{path}: the mesh has non-finite node coordinates (NaN or inf)")
    if xyz.size and float(np.max(np.abs(xyz))) > 1e15:
        raise ValueError(f"{path}: node coordinates up to {float(np.max(np.abs(xyz))):.3g} "
                         "are beyond any body fxcb can model")


def _name_step_entities(gdim: int) -> None:
    """Groups for a STEP file: "body" on all cells, one group per boundary entity."""
    registry = GroupRegistry()
    registry.add_body(gdim)
    prefix = "surface" if gdim == 3 else "curve"
    boundary = gmsh.model.getBoundary(gmsh.model.getEntities(gdim), combined=True, oriented=False)
    for _, tag in sorted({(d, abs(t)) for d, t in boundary}):
        registry.add(f"{prefix}_{tag}", gdim - 1, [tag])


def _collect_groups(path: Path, gdim: int, check_only: bool = False
                    ) -> tuple[dict[str, tuple[int, int]], dict[str, tuple[int, ...]]]:
    """The file's groups by name; identify "body"; drop other cell groups from the model
    (unless ``check_only``: then the model is left as it is).

    Unnamed groups are called ``f"group_{dim}_{tag}"``.
    """
    groups: dict[str, tuple[int, int]] = {}
    for dim, tag in gmsh.model.getPhysicalGroups():
        name = gmsh.model.getPhysicalName(dim, tag) or f"group_{dim}_{tag}"
        if name in groups:
            raise ValueError(f"{path}: physical group name {name!r} is used twice")
        groups[name] = (dim, tag)
    cell_groups = [name for name, (dim, _) in groups.items() if dim == gdim]
    if not cell_groups:
        raise ValueError(
            f"{path}: no physical group on the cells (dimension {gdim}); define one, "
            f"e.g. Physical {'Volume' if gdim == 3 else 'Surface'}(\"body\")"
        )
    if len(cell_groups) == 1:
        body = cell_groups[0]
    elif CELL_GROUP in cell_groups:
        body = CELL_GROUP
    else:
        raise ValueError(
            f"{path}: several cell groups ({', '.join(cell_groups)}) and none named 'body'"
        )
    body_entities = set(gmsh.model.getEntitiesForPhysicalGroup(*groups[body]).tolist())
    all_entities = {tag for _, tag in gmsh.model.getEntities(gdim)}
    if body_entities != all_entities:
        raise ValueError(
            f"{path}: the cell group {body!r} must hold every cell entity "
            f"({len(body_entities)} of {len(all_entities)})"
        )
    subdomains: dict[str, tuple[int, ...]] = {}
    if check_only:
        return groups, subdomains
    for name in cell_groups:
        if name != body:
            dim, tag = groups.pop(name)
            subdomains[name] = tuple(int(t) for t in gmsh.model.getEntitiesForPhysicalGroup(dim, tag))
            gmsh.model.removePhysicalGroups([(dim, tag)])
    groups[CELL_GROUP] = groups[body]
    return groups, subdomains
