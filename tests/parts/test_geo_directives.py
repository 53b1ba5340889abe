""".geo files: the directives that run commands, include files or exit are refused
(issue 9, defect 9.8); harmless text is accepted.  Each docstring names the defect it
covers; each failed before its fix."""
from __future__ import annotations

import pytest
from adversarial.helpers import (
    check_failure,
    dump_toml,
    run_fxcb,
    snapshot,
)
from runs import RECT_GEO, geo_spec

# ----------------------------------------------------------------- 9.8
from geometry.fromfile import GEO_UNSAFE, check_geo  # noqa: E402

DIRECTIVE_SOURCES = {
    "system": 'System "touch {m}";',
    "systemcall": 'SystemCall "touch {m}";',
    "nonblockingsystemcall": 'NonBlockingSystemCall "touch {m}";',
    "onelabrun": 'OnelabRun("x", "touch {m}");',
    "sendtoserver": 'SendToServer "x";',
    "include": 'Include "other.geo";',
    "merge": 'Merge "other.msh";',
    "mergewithboundingbox": 'MergeWithBoundingBox "other.msh";',
    "shapefromfile": 'v() = ShapeFromFile("other.step");',
    "save": 'Save "{m}";',
    "print": 'Print "{m}";',
    "createdir": 'CreateDir "{m}";',
    "deletefile": 'DeleteFile "{m}";',
    "renamefile": 'RenameFile "a", "{m}";',
    "plugin": 'Plugin(Skin).Run;',
    "sleep": 'Sleep 100;',
    "delete model": 'Delete Model;',
    "solver": 'Solver.Executable0 = "/bin/sh";',
    "general": 'General.OptionsFileName = "{m}";',
    "exit": 'Exit;',
    "abort": 'Abort;',
    "printf >": 'Printf("x") > "{m}";',
}


def test_every_listed_directive_has_a_case():
    assert set(DIRECTIVE_SOURCES) == set(GEO_UNSAFE)


@pytest.mark.parametrize("name", sorted(DIRECTIVE_SOURCES))
@pytest.mark.parametrize("variant", ["plain", "upper", "after-comment", "split-lines"])
def test_geo_directive_is_refused(name, variant, tmp_path):
    """9.8: a user .geo is a gmsh program (System runs a shell command, Printf > writes a
    file, Exit ends the process with status 0 and nothing written): each such directive
    is refused, naming the file and line, in any letter case and layout."""
    src = DIRECTIVE_SOURCES[name].format(m=tmp_path / "marker")
    if variant == "upper":
        src = src.upper()
    elif variant == "after-comment":
        src = "/* a comment; System \"x\"; */ // line comment\n" + src
    elif variant == "split-lines":
        src = src.replace(" ", "\n  ", 1) if " " in src else src
    text = 'SetFactory("OpenCASCADE");\nPoint(1) = {0, 0, 0};\n' + src + "\n"
    path = tmp_path / "p.geo"
    path.write_text(text)
    with pytest.raises(ValueError) as info:
        check_geo(path, trust=False)
    msg = str(info.value)
    assert f"{path}:" in msg and f"'{name}'" in msg
    line = int(msg.split(f"{path}:")[1].split(":")[0])
    assert line >= 3


@pytest.mark.parametrize("src", [
    'Printf("System Exit Include %g", 1);',            # words inside strings
    '// System "rm -rf /";\n/* Exit; */',                # comments
    'Mesh.Save = 1; x = Mesh.Print;',                    # option fields are not commands
    'systemic = 1; exit_code = 2; Printf("a %g", 3);',   # identifiers that contain them
])
def test_geo_harmless_text_is_accepted(src, tmp_path):
    """9.8: strings, comments and longer identifiers are not directives."""
    path = tmp_path / "p.geo"
    path.write_text(src + "\n")
    check_geo(path, trust=False)


@pytest.mark.parametrize("src,what", [
    ('/* never closed', "unterminated"),
    ('s = "never closed;', "unterminated"),
    ('Point(1) = {0, 0, 0}; \u00a7', "unexpected character"),
])
def test_geo_that_cannot_be_tokenized_is_refused(src, what, tmp_path):
    path = tmp_path / "p.geo"
    path.write_text(src)
    with pytest.raises(ValueError, match=what):
        check_geo(path, trust=False)


def test_trusted_geo_may_include_but_never_exit(tmp_path):
    """9.8: with geometry.trust_geo_code = true, an Include runs; an Exit in the included
    file is refused all the same (gmsh would end the process with status 0)."""
    (tmp_path / "other.geo").write_text("L = 1;\n")
    main = tmp_path / "p.geo"
    main.write_text('Include "other.geo";\nPoint(1) = {0, 0, 0};\n')
    with pytest.raises(ValueError, match="trust_geo_code"):
        check_geo(main, trust=False)
    check_geo(main, trust=True)
    (tmp_path / "other.geo").write_text("L = 1;\nExit;\n")
    with pytest.raises(ValueError, match="other.geo:2: 'exit'"):
        check_geo(main, trust=True)
    main.write_text('Include StrCat("oth", "er.geo");\n')
    with pytest.raises(ValueError, match="computed file name"):
        check_geo(main, trust=True)


@pytest.mark.slow
def test_system_in_geo_runs_nothing_through_the_cli(tmp_path):
    """9.8: through the CLI, a .geo with System is refused before gmsh runs it: the
    shell command's marker file is never created, exit 2, one line naming file:line."""
    marker = tmp_path / "PWNED"
    spec = geo_spec(tmp_path, RECT_GEO.format(L=0.4572, H=5.499e-3)
                    + f'System "touch {marker}";\n')
    (tmp_path / "spec.toml").write_text(dump_toml(spec))
    before = snapshot(tmp_path)
    r = run_fxcb(["reduce", "spec.toml", "--out", "out/model.h5"], tmp_path)
    check_failure(r, ("part.geo:6", "trust_geo_code"), watched=[tmp_path], before=before)
    assert not marker.exists()


@pytest.mark.slow
def test_exit_in_geo_is_not_success(tmp_path):
    """9.8: a .geo ending in Exit ended fxcb with status 0 and nothing written."""
    spec = geo_spec(tmp_path, RECT_GEO.format(L=0.4572, H=5.499e-3) + "Exit;\n")
    spec["geometry"]["trust_geo_code"] = True
    (tmp_path / "spec.toml").write_text(dump_toml(spec))
    before = snapshot(tmp_path)
    r = run_fxcb(["reduce", "spec.toml", "--out", "out/model.h5"], tmp_path)
    check_failure(r, ("part.geo:6", "exit"), watched=[tmp_path], before=before)
