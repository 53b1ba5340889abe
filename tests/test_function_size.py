"""No function of fxcb/ or geometry/ over 80 lines without its reason: a function longer
than :data:`LIMIT` lines must say why in its docstring, in a paragraph that starts
"Not split:".  Read from the source (ast), so that a new long function fails here.
"""
from __future__ import annotations

import ast

from paths import ROOT

LIMIT = 80


def test_long_functions_give_their_reason():
    bad = []
    for pkg in ("fxcb", "geometry"):
        for path in sorted((ROOT / pkg).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    length = node.end_lineno - node.lineno + 1  # type: ignore[operator]  # a parsed node has its end line
                    if length > LIMIT and "Not split:" not in (ast.get_docstring(node) or ""):
                        bad.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name} "
                                   f"({length} lines)")
    assert not bad, "split these or say why (a 'Not split:' paragraph):\n" + "\n".join(bad)
