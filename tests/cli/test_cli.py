"""The ``fxcb`` command line: outputs, JSON contract, error contract."""
import json
import subprocess
import sys

import pytest
from pngcheck import assert_png

from fxcb.cli import main


@pytest.mark.slow
def test_paper_writes_tables_and_plots(tmp_path, capsys, paper_ref):
    out = tmp_path / "paper"
    assert main(["paper", "--out", str(out), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    on_disk = json.loads((out / "tables.json").read_text())
    assert printed == on_disk
    assert (out / "tables.md").stat().st_size > 0
    # figure sizes of fxcb.plots (8 × 4.5 in and 9 × 4 in) at the 120 dpi of fxcb paper
    assert_png(out / "deformed_extended.png", (960, 540))
    assert_png(out / "cb_convergence.png", (1080, 480))
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporaries left
    for table in ("table2_simply_supported_hz", "table3_extended_hz", "table4_extended_hz"):
        for col, values in printed[table].items():
            assert len(values) == len(paper_ref[table][col])
    md = (out / "tables.md").read_text()
    assert "| normal_mode_simply_supported | 1 | 88.64 |" in md  # paper value beside ours


def test_output_path_that_is_a_file_is_one_line_exit_2(tmp_path, capsys):
    blocker = tmp_path / "blocker.txt"
    blocker.write_text("keep me")
    assert main(["paper", "--out", str(blocker / "sub")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    # the line names the offending path (not just any word that the path contains)
    assert len(err) == 1 and str(blocker) in err[0], err
    assert blocker.read_text() == "keep me"


def test_console_entry_point_help():
    r = subprocess.run([sys.executable, "-m", "fxcb", "paper", "--help"],
                       capture_output=True, text=True, check=True)
    assert "Tables 2, 3 and 4" in r.stdout
