"""Work estimates checked before the work: what this machine can hold.

A run is refused (``ValueError`` naming the key, so exit 2) when its estimate exceeds
the machine's physical memory, read with ``os.sysconf`` (``SC_PHYS_PAGES`` ×
``SC_PAGE_SIZE``), or the memory given by the ``FXCB_MEMORY_GB`` environment variable
(``fxcb --memory-gb``) on a bigger machine or a share of a smaller one.

Estimates (all deliberately on the low side, so that only work that cannot fit is
refused):

* a mesh of element size h on a body of volume V (area A in 2D) has about
  c_p V / h³ (c_p A / h²) nodes, c_1 = 1.2, c_2 = 8 in 3D and c_1 = 1.2, c_2 = 4.6 in 2D
  (gmsh 4.8 on a box, h = 1/20 of its length, boundary layers included); gdim DOFs per
  node;
* the pipeline needs about 36 kB per DOF for P2 tetrahedra (measured: 458 715 DOFs,
  16.7 GB peak on the connecting rod), 12 kB for P1 tetrahedra and 8 kB / 3 kB for P2 / P1
  triangles (fewer couplings per row);
* the pipeline on the iterative path (``reduction.solver = "iterative"``, no
  factorisation) needs about ITERATIVE_BYTES_PER_DOF (3D; measured on the connecting
  rod, benchmarks/scale.py); a 3D mesh is refused only when even that does not fit,
  since a factor that would not fit makes the reduction take the iterative path;
* the MUMPS Cholesky factor of a 3D K_ii of n rows and nnz entries holds about
  c · nnz · n^(1/3) entries of 8 bytes (nested-dissection fill grows as n^(4/3) in
  3D, George 1973; c fitted to MUMPS's INFOG(29) on the connecting rod,
  :data:`FACTOR_C`: fitted exponent of n 1.43 for P2), and MUMPS's workspace is
  MUMPS_WORKSPACE times that;
* a scene of n = end / step steps stores at least 8 bytes × 16 values per step;
* a sweep of N points keeps a row of at least 1 kB per point.

This module has no dependency beyond the standard library.
"""
from __future__ import annotations

import functools
import math
import os
from collections.abc import Callable
from typing import cast

ENV = "FXCB_MEMORY_GB"
NODES_PER_CELL: dict[tuple[int, int], float] = {(3, 1): 1.2, (3, 2): 8.0,
                                                (2, 1): 1.2, (2, 2): 4.6}
BYTES_PER_DOF: dict[tuple[int, int], float] = {(3, 1): 12e3, (3, 2): 36e3,
                                               (2, 1): 3e3, (2, 2): 8e3}
#: The iterative path's need per DOF (3D; 2D meshes keep BYTES_PER_DOF, whose factor
#: is small): P2 from the conrod on that path, 9.6 GB resident in the fixed-interface
#: solve and 13.0 GB peak at 1 015 047 DOFs (benchmarks/scale.py,
#: results/benchmarks/scale; low side, as every estimate here); P1 scaled by its entries
#: per row (39 against 74), not measured.
ITERATIVE_BYTES_PER_DOF: dict[tuple[int, int], float] = {(3, 1): 5e3, (3, 2): 10e3}
#: Factor entries ≈ c · nnz(K_ii) · n^(1/3) (MUMPS Cholesky, its default ordering),
#: fitted to INFOG(29) of K_ii of the connecting rod (examples/conrod3d.toml, mesh.size
#: 8, 5, 3.5, 3 mm): P2 (74 entries per row) c = 0.117, 0.109, 0.119, 0.123 at 9 942,
#: 28 545, 71 649 and 107 532 rows, and 110.9e6 entries at 204 168 DOFs
#: (results/benchmarks/levers.json) against 107.6e6 predicted; P1 (39 per row)
#: c = 0.184, 0.207 at 15 180 and 44 097 rows.  The larger of each, for rows denser
#: than FACTOR_DENSE_ROW (P2) or not (P1).
FACTOR_C: dict[bool, float] = {True: 0.125, False: 0.21}
FACTOR_DENSE_ROW = 55.0
#: MUMPS's memory (INFOG(22), all processes) per byte of factor entries: 1041 MB for
#: 846 MB of entries at 204 168 DOFs (results/benchmarks/levers.json).
MUMPS_WORKSPACE = 1.23
#: Memory the direct path needs beside the factor, as a fraction of it (the checks'
#: products, the basis, the Sturm count's second LDLᵀ made after the first is released).
FACTOR_MARGIN = 1.25
BYTES_PER_STEP = 8.0 * 16
BYTES_PER_SWEEP_POINT = 1e3
#: The most elements gmsh 4.8 meshes along a cylinder in bounded time: its surface mesher
#: takes time growing faster than the square of them (measured, rod3d at h = 2r, P1, a
#: loaded 2-core machine: 4 000 along in 10.8 s, 8 000 in 28 s, 10 000 in 166 s with
#: the machine shared by several runs, 22 860 not finished in 10 min).
MAX_ELEMENTS_ALONG = 10_000
GMSH_RELATIVE_TOLERANCE = 1e-8
"""gmsh's geometric tolerance relative to the body's extent (Geometry.Tolerance 1e-8
on a unit box): a mesh size or a body dimension below it cannot be meshed faithfully."""


def memory_bytes() -> float:
    """The memory the estimates are judged against [bytes]: ``FXCB_MEMORY_GB`` if set,
    otherwise the machine's physical memory.

    Raises:
        ValueError: naming ``FXCB_MEMORY_GB`` when it is not a positive number.
    """
    text = os.environ.get(ENV)
    if text:
        try:
            gb = float(text)
        except ValueError:
            gb = math.nan
        if not (math.isfinite(gb) and gb > 0):
            raise ValueError(f"{ENV}: expected a positive number of gigabytes, got {text!r}")
        return gb * 1e9
    try:
        return float(os.sysconf("SC_PHYS_PAGES")) * float(os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError):       # pragma: no cover - every Linux has both
        return math.inf


INPUT_ENV = "FXCB_MAX_INPUT_BYTES"
"""Environment variable: the largest geometry or matrix file read [bytes]."""


def check_environment() -> None:
    """Check fxcb's environment variables before any work, so that a bad value is
    blamed on the variable, not on the key whose check first reads it.

    Raises:
        ValueError: naming ``FXCB_MEMORY_GB`` or ``FXCB_MAX_INPUT_BYTES`` when it is
            set but not a finite positive number (bytes: a whole number).
    """
    memory_bytes()
    text = os.environ.get(INPUT_ENV)
    if text:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and value >= 1 and value < 2.0**63):
            raise ValueError(f"{INPUT_ENV}: expected a positive whole number of bytes, got "
                             f"{text!r}")


def _gb(x: float) -> str:
    return f"{x / 1e9:.3g} GB"


def _over(what: str, need: float, have: float) -> str:
    return (f"{what} needs about {_gb(need)} or more, beyond this machine's {_gb(have)} "
            f"(set {ENV} on a bigger machine)")


def resident_bytes() -> float:
    """This process's resident memory now [bytes] (VmRSS; 0 where /proc is missing)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:       # pragma: no cover - Linux has /proc
        pass
    return 0.0


def return_freed_memory() -> bool:
    """Give the C heap's freed pages back to the system (glibc ``malloc_trim(0)``).

    PETSc and MUMPS allocate with ``malloc``; what they free stays in the process's
    heap, counted in its resident memory and unusable by the large numpy arrays that
    follow (those are ``mmap``-ed), until the heap is trimmed.  Returns whether it was
    done (False off glibc).
    """
    trim = _malloc_trim()
    if trim is None:                        # pragma: no cover - not glibc
        return False
    trim(0)
    return True


@functools.cache
def _malloc_trim() -> Callable[[int], int] | None:
    """The C library's ``malloc_trim`` (glibc), or None where it has none."""
    import ctypes
    import ctypes.util

    try:
        fn = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6").malloc_trim
    except (OSError, AttributeError):       # pragma: no cover - not glibc
        return None
    fn.argtypes, fn.restype = [ctypes.c_size_t], ctypes.c_int
    return cast("Callable[[int], int]", fn)


def factor_bytes(n: float, nnz: float) -> float:
    """Estimated MUMPS memory for the Cholesky factor of a 3D stiffness of ``n`` rows
    and ``nnz`` stored entries [bytes]: MUMPS_WORKSPACE · 8 · c · nnz · n^(1/3), with
    c = FACTOR_C by the entries per row.
    """
    c = FACTOR_C[nnz > FACTOR_DENSE_ROW * n]
    return float(MUMPS_WORKSPACE * 8.0 * c * nnz * max(n, 1.0) ** (1.0 / 3.0))


def factor_overflow(n: float, nnz: float, held: float) -> str | None:
    """Why a factorisation of an ``n``-row matrix with ``nnz`` entries would not fit
    beside the ``held`` bytes the processes hold now, or None when it fits
    (:func:`factor_bytes` × FACTOR_MARGIN against :func:`memory_bytes`).
    """
    need = factor_bytes(n, nnz) * FACTOR_MARGIN
    have = memory_bytes()
    if held + need <= have:
        return None
    src = f"{ENV}={os.environ[ENV]}" if os.environ.get(ENV) else "physical memory"
    return (f"the estimated factor of K_ii ({n:.3g} rows) needs about {_gb(need)} beside "
            f"the {_gb(held)} held, more than the {_gb(have)} of memory ({src})")


def estimated_dofs(extents: tuple[float, ...], fill: float, size: float, gdim: int,
                   order: int) -> float:
    """DOFs of a mesh of element size ``size`` on a body whose bounding box has the
    ``gdim`` ``extents`` and which fills the fraction ``fill`` of it (module docstring).
    """
    cells = fill
    for e in extents[:gdim]:
        cells *= e / size            # a product of ratios: no overflow of size ** gdim
    return gdim * NODES_PER_CELL[(gdim, order)] * cells


def check_mesh(extents: dict[str, float], fill: float, size: float, gdim: int, order: int,
               size_key: str = "mesh.size",
               coarsest: tuple[str, float] | None = None,
               along: tuple[str, float] | None = None) -> None:
    """Refuse a mesh that this machine cannot hold, a size below gmsh's tolerance, a
    size coarser than gmsh can mesh the body with, or more elements along a cylinder
    than gmsh meshes in bounded time (:data:`MAX_ELEMENTS_ALONG`).

    Args:
        extents: the body's bounding-box extents [length unit], keyed by the spec key
            that sets each (``geometry.length``, …), gdim of them.
        fill: the fraction of the box the body fills (π/4 for a cylinder).
        size: the element size [length unit].
        gdim: 2 or 3.
        order: 1 or 2.
        size_key: the key naming the element size.
        coarsest: (the key that sets it, the coarsest element size [length unit] gmsh
            meshes the body with), e.g. a rod's diameter; None: no such bound.
        along: (the key that sets it, the length [length unit] of a cylinder the body
            is), whose elements along it are bounded; None: no such bound.

    Raises:
        ValueError: naming ``size_key`` (and the largest extent's key when that extent
            is what makes the mesh too large).
    """
    values = list(extents.values())
    largest_key = max(extents, key=lambda k: extents[k])
    largest = extents[largest_key]
    if size < GMSH_RELATIVE_TOLERANCE * largest:
        raise ValueError(f"{size_key}: {size:g} is below gmsh's geometric tolerance "
                         f"({GMSH_RELATIVE_TOLERANCE:g} of the body's extent {largest:g}, "
                         f"{largest_key})")
    smallest_key = min(extents, key=lambda k: extents[k])
    if extents[smallest_key] < GMSH_RELATIVE_TOLERANCE * largest:
        raise ValueError(f"{smallest_key}: {extents[smallest_key]:g} is below gmsh's "
                         f"geometric tolerance ({GMSH_RELATIVE_TOLERANCE:g} of the body's "
                         f"extent {largest:g}, {largest_key}): a degenerate body")
    if coarsest is not None and along is not None and \
            along[1] / coarsest[1] > MAX_ELEMENTS_ALONG:
        key, most = coarsest
        at_most = estimated_dofs(tuple(values), fill, most, gdim, order)
        raise ValueError(f"{key}: the body is too slender for gmsh to mesh in bounded time: "
                         f"at the coarsest {size_key} it can mesh ({most:g}, set by {key}) "
                         f"it has {along[1] / most:.3g} elements along {along[0]}, more "
                         f"than {MAX_ELEMENTS_ALONG} (gmsh's time grows faster than their "
                         f"square); that mesh has about {at_most:.3g} DOFs")
    if coarsest is not None and size > coarsest[1] * (1.0 + 1e-9):
        key, most = coarsest
        at_most = estimated_dofs(tuple(values), fill, most, gdim, order)
        raise ValueError(f"{size_key}: {size:g} is coarser than gmsh can mesh this body "
                         f"with (at most {most:g}, set by {key}; coarser elements make "
                         "it refine the surface by itself or never finish); at "
                         f"{size_key} = {most:g} the mesh has about {at_most:.3g} DOFs")
    dofs = estimated_dofs(tuple(values), fill, size, gdim, order)
    # 3D: the iterative path (no factor) is taken when the factor would not fit
    need = dofs * ITERATIVE_BYTES_PER_DOF.get((gdim, order), BYTES_PER_DOF[(gdim, order)])
    have = memory_bytes()
    if need > have:
        raise ValueError(f"{size_key}: {size:g} on a body {largest:g} across ({largest_key}) "
                         f"gives about {dofs:.3g} DOFs; " + _over("the model", need, have))
    if along is not None and along[1] / size > MAX_ELEMENTS_ALONG:
        raise ValueError(f"{size_key}: {size:g} gives {along[1] / size:.3g} elements along "
                         f"{along[0]} ({along[1]:g}), more than the {MAX_ELEMENTS_ALONG} "
                         f"gmsh meshes in bounded time (its time grows faster than their "
                         f"square); use {size_key} ≥ {along[1] / MAX_ELEMENTS_ALONG:.3g} "
                         f"(about {dofs:.3g} DOFs as given)")


def check_steps(end: float, step: float, key: str = "time") -> None:
    """Refuse a scene whose end / step time steps this machine cannot store.

    Raises:
        ValueError: naming ``<key>.step`` (the key of the time table).
    """
    n = end / step
    need = n * BYTES_PER_STEP
    have = memory_bytes()
    if not math.isfinite(n) or need > have:
        raise ValueError(f"{key}.step: end / step = {n:.3g} time steps; "
                         + _over("storing them", need, have))


def check_points(n: int, key: str = "--set") -> None:
    """Refuse a sweep of ``n`` points that this machine cannot keep.

    Raises:
        ValueError: naming ``key``.
    """
    need = n * BYTES_PER_SWEEP_POINT
    have = memory_bytes()
    if need > have:
        raise ValueError(f"{key}: {n} sweep points; " + _over("the sweep", need, have))


def check_cells(cells: float, gdim: int, order: int, key: str) -> None:
    """Refuse, before meshing, a mesh of about ``cells`` cells (a refined mesh's
    estimate, :func:`geometry.refine.refined_cells`) that this machine cannot hold:
    gdim · c_p · cells DOFs (module docstring) at the pipeline's bytes per DOF.

    Raises:
        ValueError: naming ``key``.
    """
    dofs = gdim * NODES_PER_CELL[(gdim, order)] * cells
    need = dofs * ITERATIVE_BYTES_PER_DOF.get((gdim, order), BYTES_PER_DOF[(gdim, order)])
    have = memory_bytes()
    if not need <= have:
        raise ValueError(f"{key}: the refined mesh would have about {dofs:.3g} DOFs; "
                         + _over("the model", need, have))


def check_dofs(dofs: float, gdim: int, order: int, key: str) -> None:
    """Refuse, right after meshing, a mesh of ``dofs`` DOFs that this machine cannot
    hold (the pipeline's bytes per DOF, as :func:`check_mesh`).

    Raises:
        ValueError: naming ``key``.
    """
    need = dofs * ITERATIVE_BYTES_PER_DOF.get((gdim, order), BYTES_PER_DOF[(gdim, order)])
    have = memory_bytes()
    if not need <= have:
        raise ValueError(f"{key}: the refined mesh has {dofs:.3g} DOFs; "
                         + _over("the model", need, have))
