"""Checks of a user's geometry file that need no gmsh (so that the spec can run them
before anything heavy is imported): size limits, a ``.msh`` header that claims more
than the file holds, and the code of a ``.geo``: the directives of :data:`GEO_UNSAFE`
and every construct outside the geometry subset of the language
(:func:`geo_outside_subset`), both on gmsh's own tokens (:func:`geo_tokens`).  These
checks are the first guard only: gmsh runs every ``.geo`` in a confined child process
(:mod:`geometry.confine`).
"""
from __future__ import annotations

import os
import re
from pathlib import Path

GEO_UNSAFE: dict[str, str] = {
    "system": "runs a shell command",
    "systemcall": "runs a shell command",
    "nonblockingsystemcall": "runs a shell command",
    "onelabrun": "runs an external program",
    "sendtoserver": "talks to an external program",
    "include": "reads another file",
    "merge": "reads another file",
    "mergewithboundingbox": "reads another file",
    "shapefromfile": "reads another file",
    "save": "writes a file",
    "print": "writes a file",
    "createdir": "creates a directory",
    "deletefile": "deletes a file",
    "renamefile": "renames a file",
    "plugin": "runs a plugin (some write files)",
    "sleep": "pauses the process",
    "delete model": "deletes the model",
    "solver": "sets an external solver (Solver.* options)",
    "general": "sets process-wide options (General.* options)",
    "exit": "ends the process",
    "abort": "ends the process",
    "printf >": "writes a file (Printf redirected with > or >>)",
}
"""gmsh ``.geo`` directives refused unless ``geometry.trust_geo_code`` (lower case; the
language's commands from gmsh 4.8's parser that execute programs, touch other files,
set process-wide or solver options, or end the process)."""

TRUST_HINT = "set geometry.trust_geo_code = true to run it"
"""How a refused ``.geo`` is trusted: the end of its error line (``fxcb inspect``, which
reads a file without a spec, names its option instead)."""

GEO_NEVER = ("exit", "abort")
"""Refused even with ``trust_geo_code``: they end the process with nothing written."""

MAX_GEO_BYTES = 16 * 2**20
"""Largest ``.geo`` read (16 MiB)."""


# ----------------------------------------------------------------- file checks

def max_input_bytes() -> int:
    """Largest geometry file read: a quarter of the machine's memory (a mesh in gmsh,
    DOLFINx and the solvers takes several times its file size), at least 64 MiB;
    ``FXCB_MAX_INPUT_BYTES`` overrides it.
    """
    env = os.environ.get("FXCB_MAX_INPUT_BYTES")
    if env:
        try:
            return int(float(env))
        except ValueError:
            raise ValueError(f"FXCB_MAX_INPUT_BYTES: not a number: {env!r}") from None
    try:
        mem = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        mem = 8 * 2**30
    return max(mem // 4, 64 * 2**20)


def _check_size(path: Path, suffix: str) -> None:
    size = path.stat().st_size
    if size == 0:
        raise ValueError(f"{path}: the file is empty")
    limit = MAX_GEO_BYTES if suffix == ".geo" else max_input_bytes()
    if size > limit:
        raise ValueError(f"{path}: {size} bytes is larger than fxcb reads ({limit}; "
                         "FXCB_MAX_INPUT_BYTES overrides it)")


def check_msh_header(path: Path) -> None:
    """Refuse a ``.msh`` whose $Nodes/$Elements header claims more entries than the
    file can hold (each takes at least 2 bytes in ASCII), before gmsh tries to allocate
    them.

    Raises:
        ValueError: naming the file and the section.
    """
    size = path.stat().st_size
    with open(path, "rb") as fh:
        head = fh.read(4096)
        if not head.lstrip().startswith(b"$MeshFormat"):
            raise ValueError(f"{path}: not a gmsh .msh file (no $MeshFormat header)")
        fh.seek(0)
        version = None
        section = None
        for raw in fh:
            line = raw.strip()
            if section is None and line in (b"$MeshFormat", b"$Nodes", b"$Elements"):
                section = line
                continue
            if section == b"$MeshFormat":
                try:
                    version = float(line.split()[0])
                    binary = int(line.split()[1]) != 0
                except (ValueError, IndexError):
                    raise ValueError(f"{path}: unreadable $MeshFormat line") from None
                if binary:
                    return          # binary headers are checked by gmsh's reader
                section = b"done-format"
                continue
            if section in (b"$Nodes", b"$Elements"):
                fields = line.split()
                try:
                    nums = [int(float(x)) for x in fields[:2]]
                except ValueError:
                    raise ValueError(f"{path}: unreadable {section.decode()} header") from None
                count = nums[1] if (version or 0) >= 4 and len(nums) > 1 else (nums[0] if nums else 0)
                if count < 0 or count * 2 > size:
                    raise ValueError(f"{path}: the {section.decode()} header claims {count} "
                                     f"entries, more than a file of {size} bytes can hold")
                if section == b"$Elements":
                    return
                section = None
                continue
            if line.startswith(b"$End"):
                section = None


# ----------------------------------------------------------------- .geo lexer

_TOKEN = re.compile(r"""
    (?P<ws>[ \t\n\r\f\v]+)
  | (?P<line_comment>//[^\n]*)
  | (?P<block_comment>/\*.*?\*/)
  | (?P<string>"[^"]*"|'[^']*')
  | (?P<ident>[A-Za-z_][A-Za-z0-9_]*)
  | (?P<number>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)
  | (?P<op>\.\.\.|::|\|\||&&|\+\+|--|==|!=|<=|>=|>>|<<|\+=|-=|\*=|/=|[\x21\x23-\x26\x28-\x7e])
""", re.VERBOSE | re.DOTALL)


def geo_tokens(text: str, lower: bool = True) -> list[tuple[str, str, int]]:
    """(kind, text, line) of every token of a ``.geo`` source, comments and blanks
    dropped; kinds 'ident' (lower-cased unless ``lower`` is False), 'string', 'number',
    'op'.

    The rules are gmsh 4.8's lexer's (``Parser/Gmsh.l``): a string runs from ``"`` (or
    ``'``) to the next ``"`` (``'``), across lines, with no escape character (a
    backslash before a quote is a backslash, and the quote ends the string); ``//``
    comments end at a newline only, ``/* */`` comments do not nest.

    Raises:
        ValueError: an unterminated comment or string, or a character outside printable
            ASCII in code (the lexer refuses what it cannot classify).
    """
    out: list[tuple[str, str, int]] = []
    pos, line = 0, 1
    n = len(text)
    while pos < n:
        if text.startswith("/*", pos) and text.find("*/", pos + 2) < 0:
            raise ValueError(f"line {line}: unterminated /* comment")
        m = _TOKEN.match(text, pos)
        if m is None:
            if text.startswith("/*", pos):
                raise ValueError(f"line {line}: unterminated /* comment")
            if text[pos] in "\"'":
                raise ValueError(f"line {line}: unterminated string")
            raise ValueError(f"line {line}: unexpected character {text[pos]!r}")
        kind = m.lastgroup
        value = m.group()
        if kind == "ident":
            out.append(("ident", value.lower() if lower else value, line))
        elif kind in ("string", "number", "op"):
            out.append((kind, value, line))
        line += value.count("\n")
        pos = m.end()
    return out


_READS = ("include", "merge", "mergewithboundingbox")


def geo_directives(text: str) -> list[tuple[str, int, str | None]]:
    """The unsafe directives (keys of :data:`GEO_UNSAFE`) a ``.geo`` source uses, in
    order: (name, line, file) where file is the literal file name an Include/Merge reads
    (None when it is computed, or for other directives).  Any letter case counts (the
    check is conservative: gmsh itself is case-sensitive).  Tokens are gmsh's own
    (:func:`geo_tokens`).
    """
    toks = geo_tokens(text)
    found: list[tuple[str, int, str | None]] = []
    for i, (kind, value, line) in enumerate(toks):
        if kind != "ident":
            continue
        nxt = toks[i + 1] if i + 1 < len(toks) else ("", "", line)
        prev = toks[i - 1] if i > 0 else ("", "", line)
        if prev[0] == "op" and prev[1] == ".":
            continue                      # a field of an option, e.g. Mesh.Save...
        if value in ("solver", "general"):
            if nxt[1] in (".", "[", "~"):  # General.X, General[0].X
                found.append((value, line, None))
        elif value == "delete" and nxt[0] == "ident" and nxt[1] == "model":
            found.append(("delete model", line, None))
        elif value == "printf":
            depth = 0
            for _kind2, v2, _ in toks[i + 1:]:
                if v2 in ("(", "[", "{"):
                    depth += 1
                elif v2 in (")", "]", "}"):
                    depth -= 1
                elif v2 == ";":
                    break
                elif depth == 0 and v2 in (">", ">>"):
                    found.append(("printf >", line, None))
                    break
        elif value in GEO_UNSAFE and value not in ("solver", "general"):
            after = toks[i + 2] if i + 2 < len(toks) else ("", "", line)
            literal = (nxt[0] == "string" and after[1] == ";" and value in _READS)
            found.append((value, line, nxt[1][1:-1] if literal else None))
    return found


# ----------------------------------------------------------------- .geo allowlist

GEO_KEYWORDS_REFUSED = frozenset("""
    AbsolutePath AdaptMesh Alias AliasWithOptions Betti ClassifySurfaces CodeName
    Cohomology ColorTable CopyOptions Cpu CreateGeometry CreateTopology CurrentDir
    CurrentDirectory CurrentFileName DirName Draw Exists FileExists FixRelativePath
    GetEnv GetForced GetForcedStr GetNumber GetString GetStringValue GetValue
    GmshExecutableName Homology Levelset ListFromFile Memory MPI_Rank MPI_Size NewModel
    OnelabAction RecombineMesh RefineMesh RelocateMesh RenumberMeshElements
    RenumberMeshNodes ReorientMesh SetChanged SetMaxTag SetNumber SetPartition SetString
    SetTag StrRelative SyncModel T2 T3 TestLevel TextAttributes Today TotalMemory
    UndefineConstant UnsplitWindow
""".split())
"""gmsh 4.8 keywords outside the geometry subset fxcb runs untrusted: they read the
environment, other files or process state, or act on the process, the GUI or ONELAB."""

GEO_OPTION_CATEGORIES = ("Mesh", "Geometry")
"""The option categories an untrusted ``.geo`` may set (``Mesh.Algorithm = 6``); the
others (General, Solver, Print, PostProcessing, View, …) and indexed options
(``General[0].Terminal``) are refused."""

GEO_STATEMENTS = frozenset("""
    Affine Background BSpline Bezier Block BooleanDifference BooleanFragments
    BooleanIntersection BooleanUnion Box Call Chamfer Characteristic Circle Coherence
    Color Compound Cone Curve Cylinder DefineConstant Delete Dilate Disk Duplicata Ellipse
    Else ElseIf EndFor EndIf Error Extrude Field Fillet For Function Hide If Layers Line
    Macro MeshAlgorithm MeshSize MeshSizeFromBoundary Periodic Physical Plane Point
    Printf QuadTriAddVerts QuadTriNoNewVerts Recombine Rectangle Recursive Return Reverse
    Rotate Ruled SetFactory Show Smoother Sphere Spline Surface Symmetry ThickSolid
    ThruSections Torus Transfinite Translate Volume Warning Wedge Wire
""".split())
"""The words an untrusted ``.geo`` statement may start with (gmsh 4.8's geometry,
meshing-constraint, control-flow and message statements); any other statement must be
an assignment."""

_ASSIGN = frozenset(("=", "+=", "-=", "*=", "/=", "++", "--"))
_BLOCK_END = frozenset(("EndFor", "EndIf", "Else", "Return"))
_OPEN = {"(": ")", "[": "]", "{": "}"}


def _match(toks: list[tuple[str, str, int]], i: int) -> int:
    """Index of the bracket that closes the one at ``i`` (len(toks) if none)."""
    opener = toks[i][1]
    closer = _OPEN[opener]
    depth = 0
    for j in range(i, len(toks)):
        v = toks[j][1] if toks[j][0] == "op" else ""
        if v == opener:
            depth += 1
        elif v == closer:
            depth -= 1
            if depth == 0:
                return j
    return len(toks)


def geo_outside_subset(text: str) -> tuple[str, int, str] | None:
    """The first construct of a ``.geo`` source outside the subset fxcb runs without
    ``trust_geo_code``: (what, line, why), or None when every statement is in it.

    The subset: statements that start with a gmsh keyword other than
    :data:`GEO_KEYWORDS_REFUSED` (geometry, meshing constraints, loops, conditions,
    macros, ``Printf`` to the terminal), assignments to variables (``x = …``,
    ``x() = …``, ``x[i] += …``, ``x~{i} = …``) and assignments to ``Mesh.`` /
    ``Geometry.`` options.  A statement that starts with any other name is one of
    gmsh's named commands (``Mesh 3;``, ``Sleep 1;``, ``System "…";``) and is refused,
    as is any option of another category, an indexed option category
    (``General[0].X``) and a refused keyword anywhere.  Tokens are gmsh's own
    (:func:`geo_tokens`).
    """
    toks = geo_tokens(text, lower=False)
    starts = {0}
    n = len(toks)
    for i, (kind, value, _line) in enumerate(toks):
        if kind == "op" and value == ";":
            starts.add(i + 1)
        elif kind == "ident" and value in _BLOCK_END:
            starts.add(i + 1)
        elif kind == "ident" and value in ("If", "ElseIf", "For") and i + 1 < n \
                and toks[i + 1][1] == "(":
            starts.add(_match(toks, i + 1) + 1)
        elif kind == "ident" and value == "For" and i + 3 < n and toks[i + 2][1] == "In" \
                and toks[i + 3][1] == "{":
            starts.add(_match(toks, i + 3) + 1)
        elif kind == "ident" and value in ("Macro", "Function") and i + 1 < n:
            starts.add(i + 2)
    for i, (kind, value, line) in enumerate(toks):
        if kind != "ident":
            continue
        prev = toks[i - 1][1] if i > 0 and toks[i - 1][0] == "op" else ""
        if prev == "." or prev == "::":
            continue                                   # a field name: Mesh.Algorithm
        nxt = toks[i + 1][1] if i + 1 < n else ""
        if value in GEO_KEYWORDS_REFUSED:
            return value, line, "is outside the geometry subset of the language"
        if nxt == "." and value not in GEO_OPTION_CATEGORIES:
            return value + ".", line, "sets or reads an option outside Mesh. and Geometry."
        if nxt == "[" and value != "Field":
            close = _match(toks, i + 1)
            if close + 1 < n and toks[close + 1][1] == ".":
                return value + "[…].", line, "is an indexed option"
        if i in starts and value not in GEO_STATEMENTS and nxt != ".":
            j = i + 1
            if nxt == "~" and j + 1 < n and toks[j + 1][1] == "{":
                j = _match(toks, j + 1) + 1
            while j < n and toks[j][1] in ("(", "["):
                j = _match(toks, j) + 1
            after = toks[j][1] if j < n and toks[j][0] == "op" else ""
            if after not in _ASSIGN:
                return value, line, "is a gmsh command outside the geometry subset"
    return None


_DATA_SUFFIXES = (".msh", ".step", ".stp", ".brep", ".iges", ".igs", ".stl", ".vtk",
                  ".xao", ".unv", ".med", ".mesh", ".bdf", ".nas", ".inp", ".ply2", ".pos")
"""Suffixes gmsh's Merge reads as data; Merge of any other name parses it as .geo code,
and Include always does."""


def check_geo(path: Path, trust: bool, depth: int = 0) -> None:
    """Refuse a ``.geo`` that uses a directive of :data:`GEO_UNSAFE` or a construct
    outside the geometry subset (:func:`geo_outside_subset`) unless ``trust``;
    :data:`GEO_NEVER` always, also in every file a trusted ``.geo`` includes (whatever
    its name: gmsh reads an included file as code) or merges as code.

    This is the first guard; the second is that gmsh runs every ``.geo`` in a confined
    child process (:mod:`geometry.confine`).

    Raises:
        ValueError: naming the file and line.
    """
    if path.stat().st_size > MAX_GEO_BYTES:
        raise ValueError(f"{path}: larger than a .geo fxcb reads ({MAX_GEO_BYTES} bytes)")
    raw = path.read_bytes()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not a text .geo file (not UTF-8 at byte {exc.start})") from None
    if "\x00" in text:
        raise ValueError(f"{path}: not a text .geo file (NUL bytes)")
    try:
        found = geo_directives(text)
        outside = None if trust else geo_outside_subset(text)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}; fxcb reads only .geo files it can check") from None
    for name, line, arg in found:
        if name in GEO_NEVER:
            raise ValueError(f"{path}:{line}: '{name}' {GEO_UNSAFE[name]}; fxcb refuses it "
                             "(nothing would be written)")
        if not trust:
            raise ValueError(f"{path}:{line}: '{name}' {GEO_UNSAFE[name]}; a .geo is a gmsh "
                             f"program: {TRUST_HINT}")
        if name in _READS:
            if arg is None:
                raise ValueError(f"{path}:{line}: '{name}' of a computed file name; fxcb "
                                 "checks only literal names, even with trust_geo_code")
            other = (path.parent / arg) if not Path(arg).is_absolute() else Path(arg)
            if name == "include" or other.suffix.lower() not in _DATA_SUFFIXES:
                if depth >= 20:
                    raise ValueError(f"{path}:{line}: includes nested deeper than 20 files")
                if not other.is_file():
                    raise ValueError(f"{path}:{line}: '{name}' of a missing file {other}")
                check_geo(other, trust, depth + 1)
    if outside is not None:
        what, line, why = outside
        raise ValueError(f"{path}:{line}: '{what}' {why}; a .geo is a gmsh program: "
                         f"{TRUST_HINT}")


def check_file(path: Path, trust: bool = False, allow_empty: bool = False) -> None:
    """Every check of this module that applies to ``path``'s type (an empty file is
    refused unless ``allow_empty``: the spec's check leaves that to the reader).

    Raises:
        ValueError: naming the file.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if allow_empty and path.stat().st_size == 0:
        return
    _check_size(path, suffix)
    if suffix == ".geo":
        check_geo(path, trust)
    elif suffix == ".msh":
        check_msh_header(path)
