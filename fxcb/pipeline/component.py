"""The component pipeline's orchestration: :func:`build_component` runs the stages of
:mod:`fxcb.pipeline.stages` in order, reusing cached results under the keys of
:mod:`fxcb.pipeline.keys`.

spec → gmsh geometry → DOLFINx K, M (stages ``mesh``, ``assemble``) → interface nodes,
the sparse projection T, K̂ = Tᵀ K T, M̂ = Tᵀ M T and the nodal reference conditions
(``interfaces``) → the node sets of the ``[zones]`` (``zones``, only with zones) →
PETSc/SLEPc reduction (``reduce``) → static completeness and residual vectors
(``residual``) → mode shapes at the interfaces and points, inertia invariants
(``outputs``) → prestress stiffness (``prestress``) → stress shapes (``stress``, only
with ``output.stress``) → a frozen :class:`ComponentModel`.  No
files are written here; the gather into the stored form is
:func:`fxcb.pipeline.gather.to_body`; the result types are in :mod:`fxcb.pipeline.types`.

Beside it: :mod:`fxcb.pipeline.stages` (the stages), :mod:`fxcb.pipeline.keys` (the
cache keys), :mod:`fxcb.pipeline.prechecks` (what is checked before meshing),
:mod:`fxcb.pipeline.completeness` (stage residual), :mod:`fxcb.pipeline.stress_shapes`
(stage stress) and :mod:`fxcb.pipeline.matrix_component` (the same pipeline for a
matrix model).
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Any

from fxcb.assemble.inertia import Invariants
from fxcb.pipeline.completeness import (
    complete_component,
    condensed_responses,
    direct_responses,
    static_loads,
)
from fxcb.pipeline.keys import coupling_key, mesh_key, prestress_key
from fxcb.pipeline.prechecks import (
    early_reference_check,
)
from fxcb.pipeline.stages import (
    STAGE_RUNS,
    assemble_component,
    couple_component,
    finish_component,
    nodal_conditions,
    prestress_component,
    reduce_component,
    without_full_stiffness,
    zone_stage,
)
from fxcb.pipeline.stress_shapes import stress_component
from fxcb.pipeline.types import (
    Assembled,
    ComponentModel,
    Coupled,
    InterfaceInfo,
    material_of,
    without_rigid_modes,
)
from fxcb.spec import ComponentSpec
from fxcb.vocabulary import Method

__all__ = [
    "Assembled", "ComponentModel", "Coupled", "InterfaceInfo", "Invariants",
    "assemble_component", "build_component", "couple_component", "coupling_key",
    "without_full_stiffness", "without_rigid_modes", "finish_component", "material_of",
    "mesh_key", "prestress_component", "prestress_key", "reduce_component", "to_body", "STAGE_RUNS",
]



def build_component(spec: ComponentSpec, comm: Any = None,
                    progress: Callable[[str], None] | None = None,
                    cache: dict[str, Any] | None = None,
                    prestress: bool | None = None,
                    keep_stiffness: bool = False) -> ComponentModel:
    """Run the whole pipeline for ``spec`` on ``comm`` (default: COMM_WORLD).

    Not split: the orchestration: each named, timed stage in order, each one call; its
    length is the list of stages.

    ``cache`` (a dict owned by the caller, e.g. a parametric sweep) reuses the mesh and
    the assembled operators of an earlier call whose :func:`mesh_key` matches, and the
    coupled operators when :func:`coupling_key` matches too; reused stages report
    0 s and ``cache_hits`` lists them.  Without a cache (a one-shot run) nothing can
    reuse the full K once K̂ = Tᵀ K T exists, so it is released before the reduction
    (:func:`without_full_stiffness`; the model's ``coupled.assembled.operators.stiffness``
    is then None); pass a cache, or ``keep_stiffness=True`` (a caller that exports the
    full K, e.g. examples/matrices_rod.py), to keep it.  ``prestress`` runs the prestress stage
    (:func:`prestress_component`); None (default) follows the spec's
    ``output.prestress``.  Its states are cached too, under :func:`prestress_key`.
    """
    from mpi4py import MPI

    comm = comm or MPI.COMM_WORLD
    say = progress or (lambda _msg: None)
    early_reference_check(spec)
    hits: list[str] = []
    one_shot = cache is None and not keep_stiffness
    cache = {} if cache is None else cache
    mkey, ckey = "assembled:" + mesh_key(spec), "coupled:" + coupling_key(spec)
    if one_shot:
        coupled = without_full_stiffness(
            couple_component(assemble_component(spec, comm, say), spec, say))
    elif ckey in cache:
        coupled = cache[ckey]
        hits += ["mesh", "assemble", "interfaces"]
        # the cache key leaves out the reference conditions: they are the spec's own
        coupled = replace(coupled, reference=nodal_conditions(coupled.coupling,
                                                              coupled.interfaces, spec))
    else:
        if mkey in cache:
            assembled = cache[mkey]
            hits += ["mesh", "assemble"]
        else:
            assembled = cache[mkey] = assemble_component(spec, comm, say)
        coupled = cache[ckey] = couple_component(assembled, spec, say)
    timings = {"mesh": 0.0, "assemble": 0.0, "interfaces": 0.0}
    if "mesh" not in hits:
        timings.update(coupled.assembled.timings_s)
    if "interfaces" not in hits:
        timings.update(coupled.timings_s)
    zones = zone_stage(coupled, spec, say, timings)
    from fxcb.la_petsc import release_garbage
    from fxcb.reduce.petsc import PetscBackend

    # PETSc objects dropped by Python are destroyed only here, collectively
    ops_comm = coupled.k_hat.getComm()
    release_garbage(comm, ops_comm)
    # improved-cb-2: the completeness loads are solved on the reduction's K_ii solver
    # while it lives (static condensation), before the Sturm count factorises again
    loads = static_loads(coupled, spec, comm) if coupled.reference is not None else None
    condense = loads is not None and spec.reduction.method is Method.IMPROVED_CB_2
    direct = loads is not None and spec.reduction.method is Method.NORMAL_MODES
    backend = PetscBackend(spec.reduction.solver, comm=comm,
                           eigensolver=spec.reduction.eigensolver,
                           on_static=condensed_responses(coupled, loads, comm)
                           if condense and loads is not None else None,
                           on_factor=direct_responses(coupled, loads)
                           if direct and loads is not None else None)
    model, t_reduce = reduce_component(coupled, spec, comm, say, backend)
    release_garbage(comm, ops_comm)
    model, completeness, t_complete = complete_component(coupled, model, spec, comm, say,
                                                         backend, loads)
    release_garbage(comm, ops_comm)
    cm = finish_component(coupled, model, spec, comm, {**timings, **t_reduce, **t_complete},
                          say)
    release_garbage(comm, ops_comm)
    cm = replace(cm, completeness=completeness, zones=zones)
    if spec.output.prestress if prestress is None else prestress:
        pkey = "prestress:" + prestress_key(spec)
        if pkey in cache:
            cm = replace(cm, prestress=cache[pkey], timings_s={**cm.timings_s, "prestress": 0.0})
            hits.append("prestress")
        else:
            cm = prestress_component(cm, say)
            if cm.prestress:
                cache[pkey] = cm.prestress
    if spec.output.stress:
        cm = stress_component(cm, say)
    release_garbage(comm, ops_comm)
    return replace(cm, cache_hits=tuple(hits)) if hits else cm


def to_body(cm: ComponentModel) -> Any:
    """The stored form of ``cm`` (:func:`fxcb.pipeline.gather.to_body`)."""
    from fxcb.pipeline.gather import to_body as gather

    return gather(cm)
