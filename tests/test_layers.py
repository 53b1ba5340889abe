"""The layout of README "Layout": each layer imports only the layers before it, and
PETSc is imported in one module per layer.  Read from the source (ast), so that a new
import that breaks the layering fails here, not in review."""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# rank of each layer (README table); a module may import ranks ≤ its own
SHARED = ("fxcb", "fxcb.vocabulary", "fxcb.tomlread", "fxcb.errors", "fxcb.budget",
          "fxcb.la_petsc", "fxcb.timing", "fxcb.data")
RANKS = [
    ("fxcb.durability", 0),   # numpy/fatpack only, imports no other fxcb module: shared
    ("geometry", 1),
    ("fxcb.assemble", 2),
    ("fxcb.constrain", 3),
    ("fxcb.beam1d", 4),
    ("fxcb.reduce", 4),
    ("fxcb.modelio", 5),
    ("fxcb.spec", 6), ("fxcb.spec_values", 6), ("fxcb.spec_types", 6), ("fxcb.spec_geometry", 6),
    ("fxcb.spec_data", 6), ("fxcb.prechecks", 6), ("fxcb.component", 6), ("fxcb.completeness", 6),
    ("fxcb.stress_shapes", 6), ("fxcb.matrix_component", 6), ("fxcb.gather", 6),
    ("fxcb.reference1d", 6), ("fxcb.advice", 6),
    ("fxcb.study", 6), ("fxcb.paper", 6), ("fxcb.plots", 6),
    ("fxcb.scene", 7),
    ("fxcb.cli", 8), ("fxcb.__main__", 8),
]
PETSC_HOMES = {"fxcb/la_petsc.py", "fxcb/constrain/petsc.py", "fxcb/reduce/petsc.py",
               "fxcb/gather.py"}   # gather: only to record the library versions


def _rank(module: str) -> int:
    if module in SHARED:
        return 0
    for prefix, rank in RANKS:
        if module == prefix or module.startswith(prefix + "."):
            return rank
    raise AssertionError(f"{module} is in no layer of the README table")


def _modules() -> list[tuple[str, Path]]:
    out = []
    for path in sorted([*ROOT.glob("fxcb/**/*.py"), *ROOT.glob("geometry/**/*.py")]):
        rel = path.relative_to(ROOT).with_suffix("")
        parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
        out.append((".".join(parts), path))
    return out


def _imports(module: str, path: Path) -> list[str]:
    tree = ast.parse(path.read_text())
    names = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:                                # relative: resolve in the package
                base = module.split(".")[: -node.level or None]
                if path.name == "__init__.py":
                    base = module.split(".")[: len(module.split(".")) - node.level + 1]
                names.append(".".join(base + ([node.module] if node.module else [])))
            else:
                names.append(node.module or "")
    return names


def test_every_layer_imports_only_the_layers_before_it():
    bad = []
    for module, path in _modules():
        own = _rank(module)
        for name in _imports(module, path):
            if name.split(".")[0] not in ("fxcb", "geometry"):
                continue
            if _rank(name) > own:
                bad.append(f"{module} (layer {own}) imports {name} (layer {_rank(name)})")
    assert not bad, "\n".join(bad)


def test_petsc_is_imported_in_one_module_per_layer():
    bad = []
    for _module, path in _modules():
        rel = str(path.relative_to(ROOT))
        uses = [n for n in _imports(_module, path) if n.split(".")[0] in ("petsc4py", "slepc4py")]
        if uses and rel not in PETSC_HOMES:
            bad.append(f"{rel} imports {', '.join(sorted(set(uses)))}")
    assert not bad, "\n".join(bad)
