"""The accuracy/time study: what each digit of the first frequencies costs.

Execution is :mod:`fxcb.study.run`, the frozen records :mod:`fxcb.study.rows`, the
report (CSV, summary, Pareto plot) :mod:`fxcb.study.report`.

For a component spec it sweeps the mesh size, the element order (P1, P2) and the
number k of fixed-interface modes, and records per point the wall time of every stage,
the DOFs, the peak memory and the relative error of the first six frequencies against
a finer normal-mode solution (and, for rods, against the embedded 1D beam).

Points that share a mesh run together (:func:`run_group`): the mesh, the operators and
the couplings come from :func:`fxcb.pipeline.component.build_component`'s cache, and inside
:func:`fxcb.reduce.petsc.reuse_factorisations` the sweep over k factorises
K_ii and solves the static modes once; each point still runs and verifies its own
fixed-interface eigen solve.  Reused stages are *attributed* to every point at the
time measured when they were computed, so that ``t_total_s`` is the cost of that
setting on its own; ``t_wall_s`` is what the point took inside the sweep.

This package writes no files: it returns rows, text and figures; ``fxcb study``
(:mod:`fxcb.cli.study`) writes them and times the model write through a callback.
"""
from fxcb.study.report import (
    cheapest,
    csv_text,
    mark_pareto,
    pareto,
    plot,
    summary_markdown,
)
from fxcb.study.rows import (
    CSV_COLUMNS,
    N_FREQ,
    SHARED_STAGES,
    STAGES,
    SUB_STAGES,
    THRESHOLDS,
    TOP_STAGES,
    StudyReference,
    StudyRow,
    column,
)
from fxcb.study.run import (
    GRIDS,
    Grid,
    grid_for,
    peak_rss_mb,
    point_spec,
    reference_solution,
    relative_error,
    run_group,
    with_reference_error,
)

__all__ = ["CSV_COLUMNS", "GRIDS", "N_FREQ", "SHARED_STAGES", "STAGES", "SUB_STAGES",
           "THRESHOLDS", "TOP_STAGES", "Grid", "StudyReference", "StudyRow", "cheapest",
           "column", "csv_text", "grid_for", "mark_pareto", "pareto", "peak_rss_mb", "plot",
           "point_spec", "reference_solution", "relative_error", "run_group",
           "summary_markdown", "with_reference_error"]
