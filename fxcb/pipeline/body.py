"""One "spec → reduced body" for meshed and matrix models, at the top of the pipeline.

The kind-specific part sits behind one protocol, :class:`Pipeline`: how a spec's model
is built and verified (:func:`fxcb.pipeline.component.build_component` for a mesh,
:func:`fxcb.pipeline.matrix_component.build_matrix_component` for a user's K and M),
how it is gathered into its stored form (:mod:`fxcb.pipeline.gather`), and what the
model offers (cells, hence XDMF mode shapes, stress and prestress; several processes).
:data:`PIPELINES` maps every geometry kind to its pipeline, checked at import to
cover exactly :data:`geometry.kinds.GEOMETRY_KINDS`; callers ask
:func:`pipeline_for` (or :func:`reduced_body`) and never branch on the kind.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Protocol

from fxcb.spec import ComponentSpec
from fxcb.vocabulary import MATRICES_KIND
from geometry.kinds import GEOMETRY_KINDS, MESHED_KINDS

if TYPE_CHECKING:
    from fxcb.modelio import FlexibleBody
    from fxcb.pipeline.matrix_component import MatrixComponent
    from fxcb.pipeline.types import ComponentModel

__all__ = ["PIPELINES", "Component", "Pipeline", "check_pipelines", "pipeline_for",
           "reduced_body"]

#: A verified reduced model of one component, of either pipeline.
Component = Any        # ComponentModel | MatrixComponent (the same read-only surface)
Progress = Callable[[str], None] | None


class Pipeline(Protocol):
    """The kind-specific part of "spec → reduced body".

    Attributes:
        name: what the pipeline reduces ("mesh", "matrices").
        has_elements: whether the model has cells: XDMF mode shapes, stress shapes,
            the geometric stiffness of the prestress stage, mesh regeneration.
        parallel: whether it runs on several processes.
    """

    @property
    def name(self) -> str:
        """What the pipeline reduces."""
        ...

    @property
    def has_elements(self) -> bool:
        """Whether the model has cells."""
        ...

    @property
    def parallel(self) -> bool:
        """Whether it runs on several processes."""
        ...

    def build(self, spec: ComponentSpec, comm: Any = None, progress: Progress = None,
              cache: dict[str, Any] | None = None, prestress: bool | None = None,
              keep_stiffness: bool = False) -> Component:
        """The verified reduced model of ``spec`` (collective on ``comm``)."""
        ...

    def gather(self, model: Component) -> FlexibleBody | None:
        """Its stored form (rank 0; None on the other ranks)."""
        ...


@dataclass(frozen=True)
class MeshPipeline:
    """gmsh geometry → DOLFINx K, M → coupling → reduction (:mod:`fxcb.pipeline.component`)."""

    name: str = "mesh"
    has_elements: bool = True
    parallel: bool = True

    def build(self, spec: ComponentSpec, comm: Any = None, progress: Progress = None,
              cache: dict[str, Any] | None = None, prestress: bool | None = None,
              keep_stiffness: bool = False) -> ComponentModel:
        """:func:`fxcb.pipeline.component.build_component`."""
        from fxcb.pipeline.component import build_component

        return build_component(spec, comm, progress=progress, cache=cache,
                               prestress=prestress, keep_stiffness=keep_stiffness)

    def gather(self, model: Component) -> FlexibleBody | None:
        """:func:`fxcb.pipeline.gather.to_body` (collective)."""
        from fxcb.pipeline.gather import to_body

        return to_body(model)


@dataclass(frozen=True)
class MatrixPipeline:
    """A user's K and M with grid points (:mod:`fxcb.pipeline.matrix_component`),
    serial, no cells.
    """

    name: str = "matrices"
    has_elements: bool = False
    parallel: bool = False

    def build(self, spec: ComponentSpec, comm: Any = None, progress: Progress = None,
              cache: dict[str, Any] | None = None, prestress: bool | None = None,
              keep_stiffness: bool = False) -> MatrixComponent:
        """:func:`fxcb.pipeline.matrix_component.build_matrix_component`; ValueError
        naming ``geometry.kind`` on more than one process.  ``cache``, ``prestress``
        and ``keep_stiffness`` have nothing to act on (no mesh, no elements).
        """
        from mpi4py import MPI

        from fxcb.pipeline.matrix_component import build_matrix_component

        if (comm or MPI.COMM_WORLD).size > 1:
            raise ValueError("geometry.kind: a matrix model is reduced on one process")
        return build_matrix_component(spec, progress=progress)

    def gather(self, model: Component) -> FlexibleBody | None:
        """:func:`fxcb.pipeline.gather.matrices_to_body`."""
        from fxcb.pipeline.gather import matrices_to_body

        return matrices_to_body(model)


MESH = MeshPipeline()
MATRICES = MatrixPipeline()


def check_pipelines(table: Mapping[str, Pipeline]) -> MappingProxyType[str, Pipeline]:
    """``table`` after checking that it gives every geometry kind exactly one pipeline.

    Raises:
        RuntimeError: naming the kinds without a pipeline or unknown to the vocabulary.
    """
    missing = [k for k in GEOMETRY_KINDS if k not in table]
    unknown = [k for k in table if k not in GEOMETRY_KINDS]
    if missing or unknown:
        raise RuntimeError(f"geometry kinds without a pipeline: {missing}; pipelines for "
                           f"unknown kinds: {unknown}")
    return MappingProxyType(dict(table))


#: Every geometry kind → its pipeline.
PIPELINES: MappingProxyType[str, Pipeline] = check_pipelines(
    {**{kind: MESH for kind in MESHED_KINDS}, MATRICES_KIND: MATRICES})


def pipeline_for(spec: ComponentSpec) -> Pipeline:
    """The pipeline of the spec's geometry kind."""
    return PIPELINES[spec.geometry.kind]


def reduced_body(spec: ComponentSpec, comm: Any = None, progress: Progress = None,
                 **options: Any) -> tuple[Component, FlexibleBody | None]:
    """Spec → the verified reduced model and its stored form (rank 0; None on the other
    ranks), for any geometry kind.  ``options``: ``cache``, ``prestress``,
    ``keep_stiffness`` of :meth:`Pipeline.build`.
    """
    pipe = pipeline_for(spec)
    model = pipe.build(spec, comm, progress, **options)
    return model, pipe.gather(model)
