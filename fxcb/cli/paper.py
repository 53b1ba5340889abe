"""``fxcb paper``: reproduce the paper's Tables 2–4 and static responses."""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from fxcb.modelio.files import atomic_write_set, ensure_dir, figure_writer, strict_json, text_writer

DEFAULT_OUT = Path("results/paper")

_TITLES = {
    "table2_simply_supported_hz": "Table 2 — simply supported beam (joints at nodes 1 and 13) [Hz]",
    "table3_extended_hz": "Table 3 — extended beam (joints at nodes 1 and 9) [Hz]",
    "table4_extended_hz": "Table 4 — extended beam, improved CB [Hz]",
}
_STATIC_PAPER = {
    "simply_supported_mid_node_v": ("simply_supported_mid_node_v", None),
    "extended_node5_v": ("extended_node5_v_ansys_and_improved_cb",
                         "extended_node5_v_cb_free_free"),
    "extended_free_end_v": ("extended_free_end_v_ansys_and_improved_cb",
                            "extended_free_end_v_cb_free_free"),
}


def add_parser(sub: Any) -> None:
    """Register ``fxcb paper``."""
    p = sub.add_parser(
        "paper",
        help="reproduce the paper's beam example (Tables 2-4, statics)",
        description=(
            "Reproduce Tables 2, 3 and 4 and the static responses of Wang, Niu & Feng "
            "(2023) on the embedded 12-element Euler-Bernoulli beam, printing each "
            "paper value beside fxcb's with the relative difference.  Writes "
            "DIR/tables.json, DIR/tables.md, DIR/deformed_extended.png and "
            "DIR/cb_convergence.png."
        ),
    )
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, metavar="DIR",
                   help=f"output directory (default: {DEFAULT_OUT})")
    p.add_argument("--json", action="store_true", help="print tables.json on stdout instead of text")
    p.set_defaults(func=run)


def _rel(ours: float, theirs: float) -> str:
    if theirs == 0.0:
        return f"(|f| = {abs(ours):.1e})"
    return f"{(ours - theirs) / theirs:+.3%}"  # negative: smaller in magnitude


def render(tables: dict[str, Any], ref: dict[str, Any]) -> str:
    """Markdown: each table with the paper's value, fxcb's and the difference."""
    out: list[str] = []
    for key, title in _TITLES.items():
        out += [f"### {title}", "", "| column | mode | paper | fxcb | rel. diff |",
                "|---|---:|---:|---:|---:|"]
        for col, ours in tables[key].items():
            for j, (f, p) in enumerate(zip(ours, ref[key][col], strict=False)):
                out.append(f"| {col} | {j + 1} | {p:.2f} | {f:.2f} | {_rel(f, p)} |")
        out.append("")
    st, rs = tables["statics"], ref["statics"]
    out += [f"### Static response to a {st['load_n']:.0f} N transverse load [m]", "",
            "| quantity | basis | paper | fxcb | rel. diff | closed form |",
            "|---|---|---:|---:|---:|---:|"]
    for qty, (paper_key, paper_ff_key) in _STATIC_PAPER.items():
        closed = st["closed_form"][qty]
        for basis, value in st[qty].items():
            if basis.startswith("cb_free_free"):
                p = rs.get(paper_ff_key) if paper_ff_key else rs[paper_key]
            else:
                p = rs[paper_key]
            ps = f"{p:.3e}" if p is not None else "—"
            rel = _rel(value, p) if p is not None else "—"
            out.append(f"| {qty} | {basis} | {ps} | {value:.4e} | {rel} | {closed:.4e} |")
    out.append("")
    s = tables["settings"]
    kept = s["fixed_interface_modes_kept"]
    note = "" if kept == s["fixed_interface_modes"] else (
        f" ({kept} kept on the extended beam, to keep a repeated frequency whole)")
    out.append(f"Settings: {s['elements']} elements ({s['dofs']} DOFs), "
               f"{s['retained_modes']} retained modes, k = {s['fixed_interface_modes']} "
               f"fixed-interface modes{note}.")
    return "\n".join(out) + "\n"


def run(args: argparse.Namespace) -> int:
    """Compute the paper's example and write its tables and figures."""
    from fxcb import paper, plots

    out = ensure_dir(args.out)
    result = paper.run()
    ref = paper.reference_values()
    tables = result.tables
    text = strict_json(tables, "tables.json", indent=2)
    md = render(tables, ref)
    closed = paper.closed_form_statics(result.beam)
    fig = plots.deformed_beam(
        result.beam.section, result.fields["extended"],
        {5: closed["extended_node5_v"], 13: closed["extended_free_end_v"]},
        joints=paper.EXTENDED.joint_nodes,
        title="Extended beam under 600 N at node 5 (cf. Fig. 10)",
    )
    conv_fig = plots.cb_convergence(paper.convergence())
    atomic_write_set([                   # one set: all new, or the old ones untouched
        (out / "tables.json", text_writer(text + "\n")),
        (out / "tables.md", text_writer("# fxcb paper — the beam example\n\n" + md)),
        (out / "deformed_extended.png", figure_writer(fig, 120)),
        (out / "cb_convergence.png", figure_writer(conv_fig, 120))])
    if args.json:
        print(text)
    else:
        print(md)
        print(f"wrote {out}/tables.json, tables.md, deformed_extended.png, cb_convergence.png")
    return 0
