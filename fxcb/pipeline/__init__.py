"""The component pipeline: a spec in, a verified reduced model and its stored form out.

Its modules in import order, each importing only those before it (tests/test_layers.py):

- :mod:`~fxcb.pipeline.types`: the result types (``InterfaceInfo``, ``Assembled``,
  ``Coupled``, ``ComponentModel``) and the helpers every stage shares;
- :mod:`~fxcb.pipeline.prechecks`: what is checked before meshing;
- :mod:`~fxcb.pipeline.reference1d`: the 1-D beam reference of a rod;
- :mod:`~fxcb.pipeline.completeness` (stage residual), :mod:`~fxcb.pipeline.stress_shapes`
  (stage stress), :mod:`~fxcb.pipeline.matrix_component` (a matrix model's pipeline);
- :mod:`~fxcb.pipeline.gather`: the stored form of a component model;
- :mod:`~fxcb.pipeline.component`: the mesh stages and the orchestration
  (:func:`~fxcb.pipeline.component.build_component`);
- :mod:`~fxcb.pipeline.advice`: what to change after a run.
"""
