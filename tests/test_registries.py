"""The registries: every member of each has every part, an unknown or half-registered
member is refused at import (by the registry's own check, exercised here on broken
entry lists), and dispatch goes through the registry, never by falling through to a
default.

References: the parts a member needs are those listed in each registry's docstring;
the docs entry of a member is checked against the spec reference it belongs to (the
docstring of :mod:`fxcb.spec` for methods, of :mod:`fxcb.scene.spec` for quantities),
which is the text users read.
"""
from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
from paths import ROOT

from fxcb import spec as specmod
from fxcb.reduce.methods import METHODS, MethodEntry, check_methods
from fxcb.scene import spec as scenespec
from fxcb.scene.quantities import QUANTITIES, Quantity, check_registry
from fxcb.vocabulary import Method

# --- reduction methods --------------------------------------------------------------


def test_every_method_has_every_part():
    assert list(METHODS) == list(Method)
    for meth, entry in METHODS.items():
        assert entry.method is meth
        assert callable(entry.build)
        assert entry.reference in ("imposed", "kept")
        assert entry.doc.strip()
        # docs entry: the spec reference lists the method's word
        assert re.search(rf"\b{re.escape(meth.value)}\b", specmod.__doc__ or ""), meth


def test_a_missing_or_doubled_method_is_refused():
    entries = tuple(METHODS.values())
    with pytest.raises(RuntimeError, match="improved-cb-2"):
        check_methods(entries[:-1])
    with pytest.raises(RuntimeError, match="registered twice"):
        check_methods(entries + entries[:1])
    broken = dataclasses.replace(entries[0], reference="sometimes")
    with pytest.raises(RuntimeError, match="lacks a part"):
        check_methods((broken, *entries[1:]))
    assert isinstance(entries[0], MethodEntry)


@pytest.mark.parametrize("method", list(Method))
def test_dispatch_reaches_each_method(method):
    """Each method's beam model is that method's (a fall-through to a default method
    would return another's), and the reference rule of its entry holds: the joints'
    conditions are imposed by the basis or kept with a free-free one.  The paper's
    clamped-free beam (Table 1 data) is the test body.
    """
    from fxcb.scene.beam import reduce_beam

    _beam, model = reduce_beam("cantilever", method.value, modes=4, fixed_interface_modes=6)
    assert model.method is method
    assert model.reference is not None
    assert np.all(np.isfinite(model.frequencies_hz))


# --- scene quantities ---------------------------------------------------------------


def test_every_quantity_has_every_part():
    assert tuple(QUANTITIES) == scenespec.QUANTITIES
    for name, q in QUANTITIES.items():
        assert q.name == name and q.doc.strip() and q.axis.strip()
        assert callable(q.column)
        assert (q.at_point is None) != (q.record is None), name
        # docs entry: the scene spec reference lists the quantity
        assert re.search(rf"\b{name}\b", scenespec.__doc__ or ""), name


def test_a_half_registered_quantity_is_refused():
    entries = tuple(QUANTITIES.values())
    no_builder = Quantity("x", "doc", "axis", lambda c: False)
    with pytest.raises(RuntimeError, match="exactly one builder"):
        check_registry((*entries, no_builder))
    with pytest.raises(RuntimeError, match="no axis"):
        check_registry((Quantity("x", "doc", " ", lambda c: False, record=lambda r: ([], [])),))
    with pytest.raises(RuntimeError, match="twice"):
        check_registry(entries + entries[:1])


def test_an_unknown_quantity_is_a_spec_error():
    with pytest.raises(scenespec.SpecError, match="output.quantities"):
        scenespec.parse({"model": {"beam": "cantilever"}, "time": {"end": 0.01, "step": 1e-3},
                         "output": {"quantities": ["pressure"]}})


@pytest.mark.parametrize("name", [q for q in QUANTITIES if q != "stress"])
def test_each_quantity_plots_the_columns_it_records(name):
    """The plot entry of a quantity claims exactly the columns its builder recorded, and
    no other quantity's entry claims them (a beam scene; stress needs stress shapes:
    tests/scene/test_scene_stress.py).
    """
    from fxcb.scene import parse
    from fxcb.scene.plots import history_figures
    from fxcb.scene.run import run

    scene = parse({"model": {"beam": "cantilever", "method": "improved-cb-2"},
                   "time": {"end": 0.01, "step": 1e-3},
                   "output": {"points": ["node13"], "quantities": [name]}})
    result = run(scene)
    assert result.columns
    for c in result.columns:
        owners = [q for q, entry in QUANTITIES.items() if entry.column(c)]
        assert owners == [name], (c, owners)
    figs = history_figures(result)
    assert list(figs) == [name]


def test_stress_columns_belong_to_stress_only():
    """The columns :func:`fxcb.scene.stress.point_stresses` and
    :func:`fxcb.scene.stress.group_maxima` name (Voigt components in 2D and 3D, von
    Mises, the group maxima) are claimed by the stress entry alone.
    """
    from fxcb.scene.stress import GROUP_COLUMNS

    cols = [f"point2.s{c}" for c in ("xx", "yy", "zz", "yz", "xz", "xy")]
    cols += ["point2.von_mises", "max_von_mises"] + [f"end_xL.{c}" for c in GROUP_COLUMNS]
    for c in cols:
        assert [q for q, e in QUANTITIES.items() if e.column(c)] == ["stress"], c


# --- effect terms of rotating scenes ------------------------------------------------


def test_every_effect_term_has_every_part():
    from fxcb.scene.terms import TERMS, Term, check_terms

    assert scenespec.EFFECT_SWITCHES == tuple(TERMS)
    for key, term in TERMS.items():
        assert term.key == key and term.label.strip() and term.doc.strip()
        assert re.search(rf"\b{key}\b", scenespec.__doc__ or ""), key
    with pytest.raises(RuntimeError, match="twice"):
        check_terms((*TERMS.values(), Term("other", TERMS["euler"].label, "doc")))
    with pytest.raises(RuntimeError, match="lacks a part"):
        check_terms((Term("x", "", "doc"),))


def _spin_scene():
    from fxcb.scene import parse

    return parse({"model": {"beam": "cantilever", "method": "normal-modes", "modes": 4},
                  "motion": {"kind": "rotation", "joint": "O", "axis": [0.0, 0.0, 1.0],
                             "rate_profile": "ramp", "rate": 100.0, "ramp_time": 0.01},
                  "time": {"end": 0.02, "step": 1e-3},
                  "output": {"points": ["node13"], "quantities": ["displacement"]}})


def test_effects_are_found_by_key_not_by_label(monkeypatch):
    """Relabelling every term changes what a run reports, not what it computes: the
    frequencies at the final rate (stiffening, softening and Coriolis on) are the same
    to the last bit.  Before, the final frequencies looked the terms up by label, so a
    renamed label silently dropped the term.
    """
    from types import MappingProxyType

    from fxcb.scene import terms
    from fxcb.scene.run import run

    before = run(_spin_scene())
    relabelled = MappingProxyType({k: dataclasses.replace(t, label=f"term {k}")
                                   for k, t in terms.TERMS.items()})
    monkeypatch.setattr(terms, "TERMS", relabelled)
    after = run(_spin_scene())
    assert {e.name for e in after.effects} >= {f"term {k}" for k in terms.TERM_KEYS}
    assert before.rotating_frequencies_hz.size
    np.testing.assert_array_equal(after.rotating_frequencies_hz,
                                  before.rotating_frequencies_hz)
    # and the terms matter: without stiffening and softening the frequencies differ
    assert not np.array_equal(before.rotating_frequencies_hz, before.frequencies_hz)


# --- exporters ----------------------------------------------------------------------


def test_every_exporter_has_every_part_and_is_offered_by_the_command(capsys):
    from fxcb.cli import main
    from fxcb.modelio.exporters import EXPORTERS, Exporter, check_exporters

    assert EXPORTERS
    for name, e in EXPORTERS.items():
        assert e.name == name and e.doc.strip()
        assert all(callable(f) for f in (e.write, e.report, e.manifest))
    with pytest.raises(SystemExit):
        main(["export", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for name, e in EXPORTERS.items():     # docs entry: the command's help carries it
        assert f"--to {name} writes" in text and " ".join(e.doc.split())[:40] in text
    entry = next(iter(EXPORTERS.values()))
    with pytest.raises(RuntimeError, match="lacks a part"):
        check_exporters((dataclasses.replace(entry, doc=""),))
    with pytest.raises(RuntimeError, match="twice"):
        check_exporters((entry, entry))
    assert isinstance(entry, Exporter)


def test_an_unknown_export_target_is_refused(capsys, tmp_path):
    from fxcb.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["export", str(tmp_path / "m.h5"), "--to", "adams"])
    assert exc.value.code == 2
    assert "invalid choice: 'adams'" in capsys.readouterr().err


# --- geometry kinds -----------------------------------------------------------------


def test_every_geometry_kind_has_every_part():
    # the kinds are listed once, in the registry: nothing else names them
    import fxcb.vocabulary as vocabulary
    from fxcb.spec.geometry import GEOMETRY_PARAMS
    from fxcb.vocabulary import MATRICES_KIND
    from geometry.kinds import BEAM_KINDS, KINDS, MESHED_KINDS
    assert not {"GEOMETRY_DIM", "GEOMETRY_KINDS", "MESHED_KINDS", "ROD_KINDS"} & set(dir(vocabulary))
    assert MATRICES_KIND in KINDS and KINDS[MATRICES_KIND].builder is None
    assert tuple(k for k, e in KINDS.items() if e.builder is not None) == MESHED_KINDS
    assert set(BEAM_KINDS) == {"rod2d", "rod3d"}    # the 1D beam of the paper applies to rods
    for name, kind in KINDS.items():
        assert kind.name == name and kind.gdim in (None, 2, 3) and kind.doc.strip()
        assert GEOMETRY_PARAMS[name] == kind.params
        assert callable(kind.check)
        if kind.defaults:            # a generated body: everything checked before meshing
            assert kind.builder and kind.extent and kind.budget and kind.depth
            assert kind.depth(kind.defaults) > 0
            extents, fill = kind.budget(kind.defaults, kind.extent(kind.defaults))
            assert extents and all(v > 0 for v in extents.values()) and 0 < fill <= 1
        # docs entry: the spec reference names the kind
        assert re.search(rf"\b{name}\b", specmod.__doc__ or ""), name


def test_a_missing_doubled_or_half_registered_kind_is_refused():
    from geometry.kinds import KINDS, check_kinds

    entries = tuple(KINDS.values())
    assert entries[-1].name == "matrices"           # the kind the pipeline layer needs
    with pytest.raises(RuntimeError, match="'matrices' .* is not registered"):
        check_kinds(entries[:-1])
    with pytest.raises(RuntimeError, match="twice"):
        check_kinds(entries + entries[:1])
    with pytest.raises(RuntimeError, match="builder, x-extent, mesh budget"):
        check_kinds((dataclasses.replace(entries[0], budget=None), *entries[1:]))
    with pytest.raises(RuntimeError, match="lacks a part"):
        check_kinds((dataclasses.replace(entries[0], doc=""), *entries[1:]))


def test_build_refuses_a_kind_without_a_builder():
    import geometry

    with pytest.raises(ValueError, match="geometry.kind"):
        geometry.build("matrices", {}, 0.1, 1)
    with pytest.raises(ValueError, match="geometry.kind"):
        geometry.build("torus", {}, 0.1, 1)



# --- component pipelines --------------------------------------------------------------


def test_every_geometry_kind_has_one_pipeline():
    from fxcb.pipeline.body import PIPELINES, check_pipelines
    from geometry.kinds import GEOMETRY_KINDS, KINDS

    assert tuple(PIPELINES) == GEOMETRY_KINDS
    for kind, pipe in PIPELINES.items():
        assert callable(pipe.build) and callable(pipe.gather) and pipe.name
        # cells exactly where gmsh builds a mesh
        assert pipe.has_elements == (KINDS[kind].builder is not None), kind
    with pytest.raises(RuntimeError, match="without a pipeline"):
        check_pipelines({k: p for k, p in PIPELINES.items() if k != "matrices"})


def test_no_module_branches_on_the_matrices_kind_outside_its_own():
    """The word "matrices" as a geometry kind (or MATRICES_KIND) is compared with only
    in the spec reader, the vocabulary, the geometry registry and the pipeline registry;
    every other module asks the pipeline (read from the source with ast).
    """
    import ast

    root = ROOT
    allowed = {"fxcb/vocabulary.py", "fxcb/pipeline/body.py", "geometry/kinds.py"}
    bad = []
    for path in sorted([*root.glob("fxcb/**/*.py"), *root.glob("geometry/**/*.py")]):
        rel = str(path.relative_to(root))
        if rel in allowed or rel.startswith("fxcb/spec/"):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Compare):
                names = [n for n in ast.walk(node)
                         if (isinstance(n, ast.Constant) and n.value == "matrices")
                         or (isinstance(n, ast.Name) and n.id == "MATRICES_KIND")]
                if names:
                    bad.append(f"{rel}:{node.lineno}")
    assert not bad, bad


def test_figure_axes_name_the_model_units():
    """The plot entry's axis label is in the model's units (fxcb.vocabulary.UNITS): a
    mm-t-s model's displacements are in mm, not m.  Before, every figure said m, N, J.
    """
    from fxcb.scene import parse
    from fxcb.scene.beam import beam_body
    from fxcb.scene.plots import history_figures
    from fxcb.scene.run import run
    from fxcb.vocabulary import UNITS

    scene = parse({"model": {"beam": "cantilever", "method": "improved-cb-2"},
                   "time": {"end": 0.01, "step": 1e-3},
                   "output": {"points": ["node13"],
                              "quantities": ["displacement", "velocity", "interface_forces"]}})
    si = beam_body("cantilever", "improved-cb-2", 6, 12)
    assert si.units["length"] == "m"
    labels = {q: f.axes[0].get_ylabel() for q, f in history_figures(run(scene, body=si)).items()}
    assert labels == {"displacement": "displacement [m, rad]",
                      "velocity": "velocity [m/s, rad/s]",
                      "interface_forces": "reaction [N, N m]"}
    mm = dataclasses.replace(si, units=dict(UNITS["mm-t-s"]))
    labels = {q: f.axes[0].get_ylabel() for q, f in history_figures(run(scene, body=mm)).items()}
    assert labels["displacement"] == "displacement [mm, rad]"
    assert labels["velocity"] == "velocity [mm/s, rad/s]"
    assert labels["interface_forces"] == "reaction [N, N mm]"
