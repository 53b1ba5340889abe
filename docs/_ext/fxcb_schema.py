"""Reference pages generated from fxcb's own code at build time, so that they cannot
drift from it.

Directives (each renders reStructuredText made from the running code):

``fxcb-keys`` ``component`` | ``scene``
    The keys of a component spec or a scene, table by table.  The set of keys comes
    from the schema the parsers validate against (:data:`fxcb.spec.types.TOP_KEYS`,
    :data:`~fxcb.spec.types.TABLE_KEYS`, :data:`~fxcb.spec.types.INTERFACE_KEYS`;
    :data:`fxcb.scene.spec.KNOWN`); the example value and the description of each key
    come from the annotated layout in the parser module's docstring
    (:mod:`fxcb.spec`, :mod:`fxcb.scene.spec`).  A key the schema has and the layout
    does not describe, or one the layout describes and the schema rejects, fails the
    build (a :class:`sphinx.errors.ExtensionError`).
``fxcb-docstring`` MODULE
    The prose of a module's docstring after its layout block, or all of it when it has
    none (section titles become rubrics).
``fxcb-geometry``
    The geometry kinds, their dimension, parameters, defaults and docs entries (the
    registry :data:`geometry.kinds.KINDS`).
``fxcb-units``
    The unit table (:data:`fxcb.tomlread.UNITS`) and the unit systems
    (:data:`fxcb.vocabulary.UNITS`).
``fxcb-vocabulary``
    Reduction methods, couplings, DOF names, solvers and eigensolvers
    (:mod:`fxcb.vocabulary`).
``fxcb-cli``
    ``fxcb --help`` and the help of every command, from :func:`fxcb.cli.build_parser`.
``fxcb-layout`` OBJECT
    The annotated TOML layout (the first ``::`` block) of a function's or module's
    docstring, e.g. ``fxcb.durability.sn.from_table``, as a TOML code block.
``fxcb-registry`` NAME
    The members of one registry (``method``, ``geometry``, ``quantity``, ``effect``,
    ``exporter``) with their docs entries, read from the registry itself, and the first
    paragraph of its module's docstring.
``fxcb-layers``
    The layers and their modules in import order, from ``LAYERS`` of
    ``tests/test_layers.py`` (the order the layout test enforces), each with the first
    line of its docstring.

Every inline literal of a page that names a file of the repository
(``fxcb/…``, ``geometry/…``, ``tests/…``, ``benchmarks/…``, ``examples/…``,
``docs/…``, ``.ci/…``) must exist: a moved or renamed file fails the build.
"""
from __future__ import annotations

import argparse
import ast
import importlib
import inspect
import re
import textwrap
from dataclasses import dataclass, field

from docutils import nodes
from docutils.parsers.rst import Directive, directives
from docutils.statemachine import StringList
from sphinx.errors import ExtensionError
from sphinx.util import logging
from sphinx.util.nodes import nested_parse_with_titles

ROOT = __import__("pathlib").Path(__file__).resolve().parents[2]
_LOG = logging.getLogger(__name__)
_REPO_PATH = re.compile(r"^(?:fxcb|geometry|tests|benchmarks|examples|docs|\.ci)/[\w./-]*$")


@dataclass
class Entry:
    """One key of the annotated layout: its example value and description."""

    key: str
    example: str
    text: list[str] = field(default_factory=list)


@dataclass
class Table:
    """One TOML table of the annotated layout (``""`` is the top level)."""

    name: str
    header: str
    note: list[str] = field(default_factory=list)
    entries: dict[str, Entry] = field(default_factory=dict)


_TABLE = re.compile(r"^(\[\[?)([A-Za-z_.]+)(\]\]?)\s*(?:#\s?(.*))?$")
_KEY = re.compile(r"^()([a-z_]+)\s*=\s*(.*?)$")


def layout_block(doc: str) -> tuple[list[str], list[str], list[str]]:
    """Split a module docstring into its prose before the first ``::`` block, that
    block (dedented) and the prose after it.
    """
    lines = doc.splitlines()
    for i, line in enumerate(lines):
        if line.rstrip().endswith("::"):
            j = i + 1
            while j < len(lines) and (not lines[j].strip() or lines[j].startswith(" ")):
                j += 1
            block = textwrap.dedent("\n".join(lines[i + 1:j])).strip("\n").splitlines()
            return lines[:i + 1], block, lines[j:]
    raise ExtensionError("fxcb-keys: the module docstring has no '::' layout block")


def _split_comment(value: str) -> tuple[str, str]:
    """Value and comment of ``value  # comment`` (a ``#`` inside quotes is kept)."""
    quote = ""
    for i, ch in enumerate(value):
        if ch in "\"'":
            quote = "" if quote == ch else (quote or ch)
        elif ch == "#" and not quote:
            return value[:i].rstrip(), value[i + 1:].strip()
    return value.rstrip(), ""


def parse_layout(block: list[str]) -> dict[str, Table]:
    """The tables, keys, example values and comments of an annotated TOML layout.

    A comment on a line of its own continues the description of the key (or table)
    above it; ``# key = value`` is a key shown commented out.  Interface sub-tables
    (``[interfaces.O]``) are read as the table ``interfaces``.
    """
    tables: dict[str, Table] = {"": Table("", "")}
    table = tables[""]
    last: Entry | None = None
    for raw in block:
        line = raw.strip()
        if not line:
            continue
        m = _TABLE.match(line)
        if m and not line.startswith("#"):
            name = m.group(2).split(".")[0]
            table = tables.setdefault(name, Table(name, f"{m.group(1)}{m.group(2)}{m.group(3)}"))
            if m.group(4):
                table.note.append(m.group(4))
            last = None
            continue
        if raw.startswith("#"):         # "# key = value  # comment" in the key column:
            head, comment = _split_comment(line.lstrip("#").strip())   # a key left out
        else:
            head, comment = _split_comment(line)
        k = _KEY.match(head) if head else None
        if k:
            entry = table.entries.setdefault(k.group(2), Entry(k.group(2), k.group(3)))
            if comment:
                entry.text.append(comment)
            last = entry
        elif line.startswith("#"):
            text = line.lstrip("#").strip()
            (last.text if last is not None and raw != line else table.note).append(text)
        elif last is not None:          # a value continued on the next line
            value, comment = _split_comment(line)
            last.example += " " + value
            if comment:
                last.text.append(comment)
    return tables


def schema(kind: str) -> dict[str, tuple[str, ...]]:
    """The keys each table accepts, as the parser validates them (``""``: top level)."""
    if kind == "component":
        from fxcb.spec.types import INTERFACE_KEYS, TABLE_KEYS, TOP_KEYS, ZONE_KEYS

        keys = {"": tuple(k for k in TOP_KEYS if k not in TABLE_KEYS
                          and k not in ("interfaces", "geometry", "zones")),
                **{t: tuple(v) for t, v in TABLE_KEYS.items()},
                "interfaces": tuple(INTERFACE_KEYS), "geometry": ("kind",),
                "zones": tuple(ZONE_KEYS)}
        return keys
    if kind == "scene":
        from fxcb.scene.spec import KNOWN

        top = tuple(k for k in KNOWN[""] if k not in KNOWN)
        return {"": top, **{t: tuple(v) for t, v in KNOWN.items() if t}}
    raise ExtensionError(f"fxcb-keys: unknown schema {kind!r} (component or scene)")


def geometry_params() -> set[str]:
    """Every parameter of every geometry kind."""
    from fxcb.spec.geometry import GEOMETRY_PARAMS

    return {p for params in GEOMETRY_PARAMS.values() for p in params}


def mentioned(table: Table | None, key: str) -> str | None:
    """The key of ``table`` whose description names ``key`` (as a word), or None."""
    if table is None:
        return None
    for other, e in table.entries.items():
        if re.search(rf"(?<![\w.]){re.escape(key)}(?![\w])", " ".join(e.text)):
            return other
    return None


MODULES = {"component": "fxcb.spec", "scene": "fxcb.scene.spec"}


def _cell(text: str) -> str:
    return text.replace("|", "\\|") if text else ""


def keys_rst(kind: str) -> list[str]:
    """The reStructuredText of the key tables of ``kind``; raises on drift."""
    module = importlib.import_module(MODULES[kind])
    _, block, _ = layout_block(inspect.getdoc(module) or "")
    tables = parse_layout(block)
    accepted = schema(kind)
    problems = []
    for name, keys in accepted.items():
        documented = set(tables[name].entries) if name in tables else set()
        extra_geometry = name == "geometry"
        for key in keys:
            if key not in documented and mentioned(tables.get(name), key) is None:
                problems.append(f"[{name or 'top level'}] {key}: accepted but not described")
        for key in sorted(documented - set(keys)):
            if not extra_geometry or key not in geometry_params():
                problems.append(f"[{name or 'top level'}] {key}: described but not accepted")
    for name in tables:
        if name not in accepted:
            problems.append(f"[{name}]: described but not a table of the schema")
    if problems:
        raise ExtensionError(
            f"fxcb-keys {kind}: the layout in the docstring of {MODULES[kind]} and the "
            "schema disagree:\n  " + "\n  ".join(problems))
    out = [f"Generated from the schema of :mod:`{MODULES[kind]}` at build time.", ""]
    for name in tables:                       # in the order of the layout
        table, keys = tables[name], accepted[name]
        title = table.header or "top level"
        out += [f".. rubric:: ``{title}``", ""]
        if table.note:
            out += [" ".join(table.note), ""]
        out += [".. list-table::", "   :header-rows: 1", "   :widths: 20 30 50", "   :width: 100%", "",
                "   * - key", "     - example", "     - meaning"]
        for key in keys:
            e = table.entries.get(key)
            if e is None:                      # described in another key's text
                out += [f"   * - ``{key}``", "     -",
                        f"     - see ``{mentioned(table, key)}``"]
                continue
            out += [f"   * - ``{key}``", f"     - ``{e.example}``" if e.example else "     -",
                    f"     - {_cell(' '.join(e.text))}" if e.text else "     -"]
        if name == "geometry":
            out += ["   * - *parameters*", "     -",
                    "     - every other key is a parameter of the kind (below)"]
        out.append("")
    return out


def prose_rst(module_name: str) -> list[str]:
    """The docstring prose after the layout block, section titles as rubrics."""
    module = importlib.import_module(module_name)
    doc = inspect.getdoc(module) or ""
    after = layout_block(doc)[2] if "::\n" in doc else doc.splitlines()
    out: list[str] = []
    i = 0
    while i < len(after):
        line = after[i]
        if i + 1 < len(after) and line.strip() and re.fullmatch(r"-{3,}", after[i + 1].strip()):
            out += [f".. rubric:: {line.strip()}", ""]
            i += 2
            continue
        out.append(line)
        i += 1
    return out


def geometry_rst() -> list[str]:
    """The geometry kinds: dimension, parameters, defaults in SI, docs entry."""
    from geometry.kinds import KINDS

    out = ["Generated from the registry :data:`geometry.kinds.KINDS` (defaults in metres; "
           "an mm-t-s spec scales them by 1000).", "",
           ".. list-table::", "   :header-rows: 1", "   :widths: 12 8 45 35", "   :width: 100%",
           "", "   * - kind", "     - dim", "     - parameters (default [m]; *required*)",
           "     - what it is"]
    for kind in KINDS.values():
        cells = []
        for p in kind.params:
            if p in kind.required:
                cells.append(f"``{p}`` (*required*)")
            elif p in kind.defaults:
                cells.append(f"``{p}`` ({kind.defaults[p]:g})")
            else:
                cells.append(f"``{p}``")
        out += [f"   * - ``{kind.name}``", f"     - {kind.gdim or 'from the file'}",
                f"     - {', '.join(cells)}", f"     - {_cell(kind.doc)}"]
    return out + [""]


def units_rst() -> list[str]:
    """The unit table and the unit systems."""
    from fxcb.tomlread import SPEC_DIMENSIONS, UNITS
    from fxcb.vocabulary import UNITS as SYSTEMS

    out = ["Generated from :data:`fxcb.tomlread.UNITS` and :data:`fxcb.vocabulary.UNITS`. "
           "A value is a plain number in the file's unit system or a string "
           "``\"<number> <unit>\"``; component specs accept the dimensions marked *spec* "
           "(converted into the spec's unit system), scenes the others (converted into SI).",
           "", ".. list-table::", "   :header-rows: 1", "   :widths: 20 10 70", "   :width: 100%", "",
           "   * - dimension", "     - where", "     - unit = factor to SI"]
    for dim, units in UNITS.items():
        cells = ", ".join(f"``{u}`` = {float(f):.10g}" for u, f in units.items())
        out += [f"   * - {dim}", f"     - {'spec' if dim in SPEC_DIMENSIONS else 'scene'}",
                f"     - {cells}"]
    out += ["", ".. list-table::", "   :header-rows: 1", "",
            "   * - system", *[f"     - {q}" for q in next(iter(SYSTEMS.values()))]]
    for name, units in SYSTEMS.items():
        out += [f"   * - ``{name}``", *[f"     - {u}" for u in units.values()]]
    return out + [""]


def vocabulary_rst() -> list[str]:
    """Methods (with their rules), couplings, DOF names, solvers, eigensolvers."""
    from fxcb import vocabulary as v

    out = ["Generated from :mod:`fxcb.vocabulary`.", "",
           ".. list-table:: reduction methods (``reduction.method``)", "   :header-rows: 1",
           "", "   * - method", "     - M-orthonormal basis", "     - needs nodal reference",
           "     - uses interfaces"]
    yes = {True: "yes", False: "no"}
    for m in v.Method:
        out += [f"   * - ``{m.value}``", f"     - {yes[m.orthogonal]}",
                f"     - {yes[m.needs_nodal_reference]}", f"     - {yes[m.uses_interfaces]}"]
    out += ["", f"- couplings (``interfaces.*.coupling``): "
            f"{', '.join(f'``{c}``' for c in v.COUPLINGS)}",
            f"- interface-node DOFs: 2D {', '.join(v.NODE_DOFS[2])}; "
            f"3D {', '.join(v.NODE_DOFS[3])}; or ``{v.MEAN_AXIS}``",
            f"- solvers (``reduction.solver``): "
            f"{', '.join(f'``{s}`` (PETSc PC {pc})' for s, pc in v.SOLVERS.items())}",
            f"- eigensolvers (``reduction.eigensolver``): "
            f"{', '.join(f'``{e}``' for e in v.EIGENSOLVERS)}",
            f"- unit systems (``units.system``): "
            f"{', '.join(f'``{s}``' for s in v.UNIT_SYSTEMS)}", ""]
    return out


def cli_rst() -> list[str]:
    """``fxcb --help`` and every command's help."""
    import os

    from fxcb.cli import build_parser

    os.environ["COLUMNS"] = "88"          # argparse wraps to the terminal: a fixed width
    parser = build_parser()
    parser.prog = "fxcb"
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    out = ["Generated from :func:`fxcb.cli.build_parser` at build time.", "",
           ".. code-block:: text", ""]
    out += ["   " + line for line in parser.format_help().splitlines()] + [""]
    for name, command in sub.choices.items():
        out += [f".. rubric:: ``fxcb {name}``", "", ".. code-block:: text", ""]
        out += ["   " + line for line in command.format_help().splitlines()] + [""]
    return out


def _first_line(module: str) -> str:
    """First line of a module's docstring, read from its source (nothing imported)."""
    base = ROOT.joinpath(*module.split("."))
    path = base / "__init__.py" if base.is_dir() else base.with_suffix(".py")
    if not path.is_file():
        raise ExtensionError(f"fxcb-layers: {module} has no source file ({path})")
    doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
    return doc.split("\n\n")[0].replace("\n", " ").strip()


def layers_rst() -> list[str]:
    """The layers of ``tests/test_layers.py`` and their modules, bottom to top."""
    tree = ast.parse((ROOT / "tests" / "test_layers.py").read_text(encoding="utf-8"))
    layers = None
    for node in tree.body:
        target = node.target if isinstance(node, ast.AnnAssign) else (
            node.targets[0] if isinstance(node, ast.Assign) else None)
        if isinstance(target, ast.Name) and target.id == "LAYERS" and node.value is not None:
            layers = ast.literal_eval(node.value)
    if not layers:
        raise ExtensionError("fxcb-layers: tests/test_layers.py defines no LAYERS")
    out = ["Generated from ``LAYERS`` in ``tests/test_layers.py``, the order the layout "
           "test enforces: a module imports only the modules above it in this table.", "",
           ".. list-table::", "   :header-rows: 1", "   :widths: 12 30 58", "   :width: 100%",
           "", "   * - layer", "     - module", "     - what it holds (its docstring)"]
    for layer, modules in layers:
        for i, module in enumerate(modules):
            out += [f"   * - {layer if i == 0 else ''}", f"     - ``{module}``",
                    f"     - {_cell(_first_line(module))}"]
    return out + [""]


def check_paths(app, doctree) -> None:  # noqa: ANN001
    """Warn (an error under -W) at every inline literal naming a missing repo file."""
    for node in doctree.findall(nodes.literal):
        text = node.astext().strip()
        if _REPO_PATH.match(text) and not (ROOT / text).exists():
            _LOG.warning(f"{text}: no such file in the repository", location=node)


class _Generated(Directive):
    """Base: parse the generated reStructuredText into the page."""

    has_content = False

    def lines(self) -> list[str]:
        raise NotImplementedError

    def run(self) -> list[nodes.Node]:
        container = nodes.container()
        source = self.state.document.current_source or "fxcb_schema"
        text = StringList(self.lines(), source=source)
        nested_parse_with_titles(self.state, text, container)
        return container.children


class Keys(_Generated):
    """``.. fxcb-keys:: component|scene``: the key tables."""

    required_arguments = 1

    def lines(self) -> list[str]:  # noqa: D102
        return keys_rst(self.arguments[0])


class Docstring(_Generated):
    """``.. fxcb-docstring:: MODULE``: the prose after its layout."""

    required_arguments = 1

    def lines(self) -> list[str]:  # noqa: D102
        return prose_rst(self.arguments[0])


class Geometry(_Generated):
    """``.. fxcb-geometry::``: the geometry kinds."""

    def lines(self) -> list[str]:  # noqa: D102
        return geometry_rst()


class Units(_Generated):
    """``.. fxcb-units::``: units and unit systems."""

    def lines(self) -> list[str]:  # noqa: D102
        return units_rst()


class Vocabulary(_Generated):
    """``.. fxcb-vocabulary::``: methods, couplings, solvers."""

    def lines(self) -> list[str]:  # noqa: D102
        return vocabulary_rst()


def layout_rst(dotted: str) -> list[str]:
    """The ``::`` layout block of the docstring of ``dotted`` as a TOML code block."""
    module_name, _, attr = dotted.rpartition(".")
    try:
        obj = getattr(importlib.import_module(module_name), attr)
    except (ImportError, AttributeError, ValueError):
        obj = importlib.import_module(dotted)
    _, block, _ = layout_block(inspect.getdoc(obj) or "")
    return [f"From the docstring of ``{dotted}``.", "", ".. code-block:: toml", ""] + [
        "   " + line if line else "" for line in block] + [""]


#: registry name → (module, table, the member's word, what its word is)
REGISTRIES = {
    "method": ("fxcb.reduce.methods", "METHODS", lambda e: e.method.value, "reduction.method"),
    "geometry": ("geometry.kinds", "KINDS", lambda e: e.name, "geometry.kind"),
    "quantity": ("fxcb.scene.quantities", "QUANTITIES", lambda e: e.name,
                 "output.quantities of a scene"),
    "effect": ("fxcb.scene.terms", "TERMS", lambda e: e.key, "effects.<key> of a scene"),
    "exporter": ("fxcb.modelio.exporters", "EXPORTERS", lambda e: e.name,
                 "fxcb export --to"),
}


def registry_rst(name: str) -> list[str]:
    """The members of registry ``name`` and their docs entries."""
    if name not in REGISTRIES:
        raise ExtensionError(f"fxcb-registry: unknown registry {name!r} "
                             f"({', '.join(REGISTRIES)})")
    module_name, table, word, where = REGISTRIES[name]
    module = importlib.import_module(module_name)
    entries = list(getattr(module, table).values())
    intro = (inspect.getdoc(module) or "").split("\n\n")[0].replace("\n", " ")
    out = [f"{intro} (``{module_name}.{table}``)", "",
           ".. list-table::", "   :header-rows: 1", "   :widths: 22 78", "   :width: 100%",
           "", f"   * - {where}", "     - docs entry"]
    for e in entries:
        if not e.doc.strip():
            raise ExtensionError(f"fxcb-registry {name}: {word(e)} has no docs entry")
        out += [f"   * - ``{word(e)}``", f"     - {_cell(e.doc.strip())}"]
    return out + [""]


class Registry(_Generated):
    """``.. fxcb-registry:: NAME``: the members of a registry and their docs entries."""

    required_arguments = 1

    def lines(self) -> list[str]:  # noqa: D102
        return registry_rst(self.arguments[0])


class Layout(_Generated):
    """``.. fxcb-layout:: OBJECT``: the annotated layout of a docstring."""

    required_arguments = 1

    def lines(self) -> list[str]:  # noqa: D102
        return layout_rst(self.arguments[0])


class Layers(_Generated):
    """``.. fxcb-layers::``: the layers and modules in import order."""

    def lines(self) -> list[str]:  # noqa: D102
        return layers_rst()


class Cli(_Generated):
    """``.. fxcb-cli::``: the help of every command."""

    def lines(self) -> list[str]:  # noqa: D102
        return cli_rst()


def setup(app):  # noqa: D103
    for name, cls in (("fxcb-keys", Keys), ("fxcb-docstring", Docstring),
                      ("fxcb-geometry", Geometry), ("fxcb-units", Units),
                      ("fxcb-vocabulary", Vocabulary), ("fxcb-cli", Cli),
                      ("fxcb-layers", Layers), ("fxcb-layout", Layout),
                      ("fxcb-registry", Registry)):
        directives.register_directive(name, cls)
    app.connect("doctree-read", check_paths)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
