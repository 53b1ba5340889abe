"""The layout: every module of fxcb/ and geometry/ has one place in one order, bottom to
top, and imports only modules before it; there is no import circle; PETSc is imported
in one module per layer.  Read from the source (ast), so that a new import that breaks
the layering fails here, not in review.

Every import counts, at module level, inside a function or under ``TYPE_CHECKING``:
each is a dependency of the design.  ``from fxcb import paper`` counts as an import of
``fxcb.paper`` (not of the package ``fxcb``), so that a lower layer cannot reach a
higher one through its package.  A package's ``__init__`` stands above its own modules
(it may re-export them; they may not import it).
"""
from __future__ import annotations

import ast
from pathlib import Path

from paths import ROOT

#: The layers bottom to top, and inside each its modules bottom to top.  A module may
#: import only modules listed before it.  A new module gets its place here.
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("shared", ("fxcb", "fxcb.arrays", "fxcb.errors", "fxcb.vocabulary", "fxcb.tomlread", "fxcb.budget",
                "fxcb.scratch",
                "fxcb.timing", "fxcb.la_petsc", "fxcb.data")),
    # numpy/fatpack only, no other fxcb module but the shared ones
    ("durability", ("fxcb.durability.stress", "fxcb.durability.sn",
                    "fxcb.durability.fatigue", "fxcb.durability.superpose",
                    "fxcb.durability")),
    ("geometry", ("geometry.params", "geometry.filecheck", "geometry.session", "geometry.refine",
                  "geometry.highorder", "geometry.cuts", "geometry.common", "geometry.confine",
                  "geometry.rod", "geometry.conrod", "geometry.parameters", "geometry.fromfile",
                  "geometry.inspect", "geometry.select", "geometry.kinds", "geometry",
                  "geometry.confine_child")),   # the child process runs the whole package
    ("assemble", ("fxcb.assemble.elasticity", "fxcb.assemble.mesh", "fxcb.assemble.surfaces",
                  "fxcb.assemble.zones", "fxcb.assemble.matrices", "fxcb.assemble.inertia",
                  "fxcb.assemble.prestress",
                  "fxcb.assemble.stress", "fxcb.assemble.loads", "fxcb.assemble")),
    ("constrain", ("fxcb.constrain.partition", "fxcb.constrain.reference",
                   "fxcb.constrain.interfaces", "fxcb.constrain.petsc", "fxcb.constrain")),
    ("beam1d", ("fxcb.beam1d",)),
    ("reduce", ("fxcb.reduce.verify", "fxcb.reduce.residual", "fxcb.reduce.blockeig",
                "fxcb.reduce.backend", "fxcb.reduce.model", "fxcb.reduce.scipy",
                "fxcb.reduce.statics", "fxcb.reduce.petsc.settings",
                "fxcb.reduce.petsc.common", "fxcb.reduce.petsc.checks",
                "fxcb.reduce.petsc.iterative", "fxcb.reduce.petsc.block",
                "fxcb.reduce.petsc.direct", "fxcb.reduce.petsc", "fxcb.reduce.methods",
                "fxcb.reduce.matrices", "fxcb.reduce")),
    ("paper", ("fxcb.paper", "fxcb.plots")),
    ("modelio", ("fxcb.modelio.files", "fxcb.modelio.body", "fxcb.modelio.calculix",
                 "fxcb.modelio.prestress",
                 "fxcb.modelio.hdf5", "fxcb.modelio.xdmf", "fxcb.modelio.exudyn",
                 "fxcb.modelio.exporters",
                 "fxcb.modelio")),
    ("spec", ("fxcb.spec.loads", "fxcb.spec.values", "fxcb.spec.refine", "fxcb.spec.types",
              "fxcb.spec.geometry", "fxcb.spec.data", "fxcb.spec")),
    # result types at the bottom, the stages above them, the orchestration on top
    ("pipeline", ("fxcb.pipeline.types", "fxcb.pipeline.prechecks",
                  "fxcb.pipeline.zones", "fxcb.pipeline.reference1d", "fxcb.pipeline.completeness",
                  "fxcb.pipeline.stress_shapes", "fxcb.pipeline.matrix_component",
                  "fxcb.pipeline.keys", "fxcb.pipeline.stages",
                  "fxcb.pipeline.gather", "fxcb.pipeline.component", "fxcb.pipeline.body",
                  "fxcb.pipeline.static",
                  "fxcb.pipeline.advice",
                  "fxcb.pipeline")),
    ("study", ("fxcb.study.ranks", "fxcb.study.families",
               "fxcb.study.rows", "fxcb.study.sweep_rows", "fxcb.study.sweep",
               "fxcb.study.report", "fxcb.study.run", "fxcb.study.plan", "fxcb.study")),
    ("scene", ("fxcb.scene.profiles", "fxcb.scene.modal", "fxcb.scene.newmark",
               "fxcb.scene.system", "fxcb.scene.stress", "fxcb.scene.quantities", "fxcb.scene.terms",
               "fxcb.scene.plots", "fxcb.scene.beam", "fxcb.scene.spec", "fxcb.scene.effects",
               "fxcb.scene.rotating", "fxcb.scene.campbell", "fxcb.scene.outputs",
               "fxcb.scene.forcing", "fxcb.scene.rotating_run", "fxcb.scene.run",
               "fxcb.scene.paper", "fxcb.scene.mechanism", "fxcb.scene")),
    ("cli", ("fxcb.cli.export", "fxcb.cli.fatigue", "fxcb.cli.inspect", "fxcb.cli.campbell",
             "fxcb.cli.paper", "fxcb.cli.reduce", "fxcb.cli.sweep", "fxcb.cli.simulate",
             "fxcb.cli.study", "fxcb.cli.static", "fxcb.cli.mechanism", "fxcb.cli",
             "fxcb.__main__")),
)
ORDER = [m for _layer, modules in LAYERS for m in modules]
LAYER_OF = {m: layer for layer, modules in LAYERS for m in modules}
PETSC_HOMES = {"fxcb/la_petsc.py", "fxcb/constrain/petsc.py",
               # the reduce layer's backend, one package split by solver path
               *(f"fxcb/reduce/petsc/{m}.py" for m in ("common", "checks", "iterative",
                                                       "block", "direct")),
               "fxcb/pipeline/gather.py"}   # gather: only to record the library versions


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted([*ROOT.glob("fxcb/**/*.py"), *ROOT.glob("geometry/**/*.py")]):
        rel = path.relative_to(ROOT).with_suffix("")
        parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
        out[".".join(parts)] = path
    return out


def _imports(module: str, source: str, is_package: bool, known: set[str]) -> list[str]:
    """The modules ``source`` (of ``module``) imports, each resolved to a module of
    ``known`` where one matches: ``from a import b`` is ``a.b`` when that is a module,
    else ``a``; relative imports resolved in the package; others as written.
    """
    names = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                package = module.split(".") if is_package else module.split(".")[:-1]
                package = package[: len(package) - node.level + 1]
                base = ".".join(package + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                names.append(sub if sub in known else base)
    return [_resolve(n, known) for n in names]


def _resolve(name: str, known: set[str]) -> str:
    """``name`` or its longest prefix that is a module of ``known`` (``fxcb.spec.X`` →
    ``fxcb.spec``); unchanged when none is.
    """
    probe = name
    while probe not in known and "." in probe:
        probe = probe.rsplit(".", 1)[0]
    return probe if probe in known else name


def _graph() -> dict[str, list[str]]:
    modules = _modules()
    known = set(modules)
    return {m: sorted(set(_imports(m, p.read_text(), p.name == "__init__.py", known)) - {m})
            for m, p in modules.items()}


def _ours(name: str) -> bool:
    return name.split(".")[0] in ("fxcb", "geometry")


def _violations(graph: dict[str, list[str]]) -> list[str]:
    rank = {m: i for i, m in enumerate(ORDER)}
    bad = []
    for module, targets in graph.items():
        for name in targets:
            if _ours(name) and rank[name] > rank[module]:
                bad.append(f"{module} ({LAYER_OF[module]}) imports {name} "
                           f"({LAYER_OF[name]}), which stands above it")
    return bad


def test_every_module_has_a_place_in_the_order():
    missing = sorted(set(_modules()) - set(ORDER))
    stale = sorted(set(ORDER) - set(_modules()))
    assert not missing, f"modules in no layer of LAYERS: {missing}"
    assert not stale, f"LAYERS lists modules that do not exist: {stale}"
    assert len(ORDER) == len(set(ORDER)), "a module is listed twice in LAYERS"


def test_every_module_imports_only_the_modules_before_it():
    bad = _violations(_graph())
    assert not bad, "\n".join(bad)


def test_there_is_no_import_circle():
    """Tarjan's strongly connected components of the import graph: none with two or
    more modules (every import counts, lazy ones too).
    """
    graph = {m: [t for t in ts if _ours(t)] for m, ts in _graph().items()}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    circles: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, []):
            if w not in graph:
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                circles.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    assert not circles, f"import circles: {circles}"


def test_an_import_through_the_package_counts_as_the_module_it_names():
    """The checker itself: ``from fxcb import paper`` (and its relative and lazy forms)
    in a module below ``fxcb.paper`` is a violation, not an import of ``fxcb``.
    """
    known = set(_modules())
    for source in ("from fxcb import paper\n",
                   "def f():\n    from fxcb import budget, paper\n",
                   "from .. import paper\n"):
        found = _imports("fxcb.constrain.partition", source, False, known)
        assert "fxcb.paper" in found, (source, found)
        assert _violations({"fxcb.constrain.partition": found}), source
    # the package's own attributes are the package
    assert _imports("fxcb.cli", "from fxcb import __version__\n", True, known) == ["fxcb"]


def test_petsc_is_imported_in_one_module_per_layer():
    bad = []
    known = set(_modules())
    for module, path in _modules().items():
        rel = str(path.relative_to(ROOT))
        uses = [n for n in _imports(module, path.read_text(), path.name == "__init__.py", known)
                if n.split(".")[0] in ("petsc4py", "slepc4py")]
        if uses and rel not in PETSC_HOMES:
            bad.append(f"{rel} imports {', '.join(sorted(set(uses)))}")
    assert not bad, "\n".join(bad)
