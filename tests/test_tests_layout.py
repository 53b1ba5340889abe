"""The layout of tests/ itself (tests/README.md): tests/ is on sys.path, so none of its
folders or helper modules may be named like a module found elsewhere (a folder
tests/geometry/ made ``import geometry`` the empty namespace in every script that put
tests/ on its path), and the test files of the folders without ``__init__.py`` are
modules by their bare names, so no two may share one.
"""
from __future__ import annotations

import importlib.machinery
import sys
from collections import Counter

from paths import TESTS


def _found_elsewhere(name: str) -> list[str]:
    """Where ``name`` imports from outside tests/: the path entries but tests/ and its
    folders, and every other finder on sys.meta_path (the editable install's).
    """
    paths = [p for p in sys.path if p and not p.startswith(str(TESTS))]
    where = []
    spec = importlib.machinery.PathFinder.find_spec(name, paths)
    if spec is not None and spec.loader is not None:
        where.append(str(spec.origin))
    for finder in sys.meta_path:
        if finder is importlib.machinery.PathFinder or not hasattr(finder, "find_spec"):
            continue
        spec = finder.find_spec(name, None)
        origin = str(spec.origin) if spec is not None else ""
        if spec is not None and spec.loader is not None and not origin.startswith(str(TESTS)):
            where.append(f"{origin} ({getattr(finder, '__name__', type(finder).__name__)})")
    return where


def test_no_folder_or_helper_of_tests_shadows_a_module():
    names = sorted({p.name for p in TESTS.iterdir() if p.is_dir() and not p.name.startswith((".", "_"))}
                   | {p.stem for p in TESTS.glob("*.py") if p.stem != "conftest"})
    shadowing = {n: w for n in names if (w := _found_elsewhere(n))}
    assert not shadowing, f"rename these parts of tests/: {shadowing}"


def test_the_checker_finds_a_shadowed_package():
    """The check itself: ``geometry`` (the package at the root) and ``numpy`` are found."""
    assert _found_elsewhere("geometry")
    assert _found_elsewhere("numpy")


def test_test_file_names_are_unique_outside_packages():
    plain = [p for p in TESTS.rglob("test_*.py") if not (p.parent / "__init__.py").exists()]
    repeated = sorted(n for n, k in Counter(p.name for p in plain).items() if k > 1)
    assert not repeated, f"test files of the same name in two folders: {repeated}"


def _test_module_imports(source: str) -> list[str]:
    """The ``test_*`` modules ``source`` imports by bare name."""
    import ast

    names = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and not node.level:
            names.append(node.module or "")
    return [n for n in names if n.split(".")[0].startswith("test_")]


def test_no_test_imports_another_test_file_by_its_bare_name():
    """A test file is importable by its bare name only from its own folder (pytest puts
    that folder on sys.path when it collects it), so ``from test_exudyn import ...`` in
    another folder works or fails with the order of collection: shared code lives in a
    helper module at the top of tests/.  The scripts of tests/mpi/ set their own path.
    """
    assert _test_module_imports("from test_exudyn import _exudyn\n") == ["test_exudyn"]
    bad = [f"{p.relative_to(TESTS)}: {names}" for p in sorted(TESTS.rglob("*.py"))
           if p.parent.name != "mpi" and (names := _test_module_imports(p.read_text()))]
    assert not bad, "\n".join(bad)
