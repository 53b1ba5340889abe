"""`fxcb study` machinery on a tiny grid (the rod at two coarse meshes, P1 and P2, two
values of k): the CSV columns, the Pareto logic, summary.md, that points of one mesh
reuse it from build_component's cache, and that a sweep over k alone factorises K_ii
once.  The figures of the full study are in results/study/ (not checked here)."""
import csv
import json
import math

import pytest
from paths import EXAMPLES

pytest.importorskip("dolfinx")

from pngcheck import assert_png  # noqa: E402

from fxcb import spec as specmod  # noqa: E402
from fxcb import study  # noqa: E402
from fxcb.cli import main  # noqa: E402

ROD = EXAMPLES / "extended_rod3d.toml"


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["study", str(ROD), "--out", str(out), "--orders", "1", "2",
                     "--sizes", "2", "--k", "2", "4", "--reference", "2", "--in-process",
                     "--json"])
    assert code == 0
    return json.loads(buf.getvalue()), out


@pytest.mark.slow
def test_csv_has_the_issue_columns_and_one_row_per_point(tiny):
    _, out = tiny
    rows = list(csv.DictReader((out / "study.csv").open()))
    assert len(rows) == 4                                   # 2 orders × 1 size × 2 k
    need = ["geometry", "order", "mesh_size", "dofs", "k_modes", "t_total_s",
            "peak_rss_mb", "max_rel_err"]
    need += [study.column(s) for s in ("mesh", "assemble", "factorise", "static modes",
                                       "fixed-interface eigen", "second stage",
                                       "verification", "write")]
    assert set(need) <= set(rows[0])
    for r in rows:
        assert r["geometry"] == "extended_rod3d" and r["verified"] == "True"
        assert float(r["t_total_s"]) > 0 and float(r["peak_rss_mb"]) > 0
        assert int(r["dofs"]) > 0 and 0 <= float(r["max_rel_err"]) < math.inf
        parts = sum(float(r[study.column(s)]) for s in
                    ("mesh", "assemble", "interfaces", "factorise", "static modes",
                     "fixed-interface eigen", "second stage", "verification", "outputs",
                     "prestress", "write")) + float(r["t_reduce_other_s"])
        assert float(r["t_total_s"]) == pytest.approx(parts, rel=1e-3, abs=1e-3)
    assert {(r["order"], r["k_modes"]) for r in rows} == {("1", "2"), ("1", "4"),
                                                          ("2", "2"), ("2", "4")}
    # one panel, 120 dpi × (6.2 in, 4.8 in); the points and axes make it non-blank
    assert_png(out / "pareto.png", (744, 576))


@pytest.mark.slow
def test_reference_is_the_normal_mode_solution_at_its_own_mesh(tiny):
    result, _ = tiny
    ref = result["references"]["extended_rod3d"]
    assert len(ref["frequencies_hz"]) == study.N_FREQ and ref["order"] == 2
    p2 = [r for r in result["rows"] if r["order"] == 2]
    # P2 at the reference mesh: CB converges to the normal modes from above as k grows.
    errs = [r["max_rel_err"] for r in sorted(p2, key=lambda r: r["k_modes"])]
    assert errs[-1] <= errs[0]
    assert all(r["f1_hz"] >= ref["frequencies_hz"][0] * (1 - 1e-9) for r in p2)


@pytest.mark.slow
def test_summary_names_the_thresholds_and_the_front(tiny):
    _, out = tiny
    text = (out / "summary.md").read_text()
    for th in ("1 %", "0.1 %", "0.01 %"):
        assert f"| {th} |" in text
    assert "Pareto front" in text and "extended_rod3d" in text
    assert "fxcb study" in text                           # the regenerating command


def test_pareto_set_logic():
    pts = [(1.0, 0.5), (2.0, 0.1), (2.0, 0.2), (3.0, 0.1), (0.5, 0.9), (4.0, 0.01),
           (math.nan, 0.0), (5.0, math.inf)]
    assert study.pareto(pts) == [4, 0, 1, 5]
    assert study.pareto([]) == []
    rows = [study.StudyRow("g", 1, 1.0, 1.0, 2, t_total_s=t, max_rel_err=e) for t, e in pts]
    assert study.cheapest(rows, 0.1) == rows[1]
    assert study.cheapest(rows, 0.05) == rows[5]
    assert study.cheapest(rows, 1e-3) is None
    assert study.relative_error([1.0, 2.0], [1.0, 2.0, 3.0]) == math.inf  # type: ignore[arg-type]  # an array-like, converted inside


@pytest.mark.slow
def test_a_sweep_over_k_reuses_the_mesh_and_factorises_once():
    from fxcb.reduce.petsc import FACTORISATIONS

    spec = specmod.load(ROD)
    before = dict(FACTORISATIONS)
    rows = study.run_group(spec, 1, 2.0, [2, 3, 5], reference_hz=None)
    assert [r.k_modes for r in rows] == [2, 3, 5]
    assert all(r.verified for r in rows)
    assert "mesh" not in rows[0].cache_hits
    for r in rows[1:]:                                     # build_component's cache hits
        assert {"mesh", "assemble", "interfaces"} <= set(r.cache_hits)
        assert "factorise" in r.cache_hits
        assert r.t("factorise") == rows[0].t("factorise")     # charged, not re-run
    assert FACTORISATIONS["kii"] - before.get("kii", 0) == 1
    # each point still verifies its own solve (a Sturm count per point)
    assert FACTORISATIONS["sturm"] - before.get("sturm", 0) == 3
