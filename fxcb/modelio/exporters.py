"""The exporters of ``fxcb export --to``, registered in one place.

Each :class:`Exporter` has every part: its name (the ``--to`` word), its docs entry,
its writer (a model → the files written) and its report (the lines ``fxcb export``
prints, and the manifest ``--json`` prints).  The command offers exactly the names of
:data:`EXPORTERS` and dispatches through it; :func:`check_exporters` refuses, at
import, an entry without a part.  A new exporter is one module (its writer) plus one
entry here and its test.
"""
from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

from fxcb.modelio.body import FlexibleBody

__all__ = ["EXPORTERS", "Exporter", "check_exporters"]


@dataclass(frozen=True)
class Exporter:
    """One export target.

    Attributes:
        name: the word of ``--to``.
        doc: its docs entry (what is written, for which program).
        write: (model, output directory, file stem) → the files written.
        report: (model, the files written) → the lines to print.
        manifest: the files written → the text ``--json`` prints.
    """

    name: str
    doc: str
    write: Callable[[FlexibleBody, Path, str], tuple[Path, ...]]
    report: Callable[[FlexibleBody, tuple[Path, ...]], list[str]]
    manifest: Callable[[tuple[Path, ...]], str]


def _exudyn_write(body: FlexibleBody, out: Path, stem: str) -> tuple[Path, ...]:
    from fxcb.modelio.exudyn import export

    return tuple(export(body, out, stem=stem))


def _exudyn_report(body: FlexibleBody, files: tuple[Path, ...]) -> list[str]:
    h5, js = files
    meta = json.loads(js.read_text())
    lines = [f"{body.name}: {meta['modes']} modes, {meta['nodes']} nodes → Exudyn "
             "ObjectFFRFreducedOrder"]
    for name, i in meta["interfaces"].items():
        lines.append(f"  interface {name}: {len(i['mesh_nodes'])} surface nodes, constrained "
                     f"axes {i['constrained_axes']} (x y z rx ry rz)")
    pp = meta.get("post_processing", {})
    if pp.get("stress"):
        lines.append("  stress modes (StressLocal, xx yy zz yz xz xy) at every mesh node"
                     + (", strain modes under strainModes" if pp.get("strain") else ""))
    lines.append(f"wrote {h5} and {js}")
    return lines


def check_exporters(entries: tuple[Exporter, ...]) -> MappingProxyType[str, Exporter]:
    """The registry of ``entries`` by name, after checking that each has every part.

    Raises:
        RuntimeError: naming the exporter that lacks a part or is given twice.
    """
    out: dict[str, Exporter] = {}
    for e in entries:
        if not e.name or e.name in out:
            raise RuntimeError(f"exporter {e.name!r}: empty or registered twice")
        if not e.doc.strip() or not all(callable(f) for f in (e.write, e.report, e.manifest)):
            raise RuntimeError(f"exporter {e.name!r} lacks a part (doc, write, report, manifest)")
        out[e.name] = e
    return MappingProxyType(out)


#: The export targets by name.
EXPORTERS: MappingProxyType[str, Exporter] = check_exporters((
    Exporter("exudyn",
             "DIR/<stem>.exudyn.hdf5, the data of Exudyn's "
             "FEM.ObjectFFRFreducedOrderInterface (load it with cms.LoadFromFile and add it "
             "with cms.AddObjectFFRFreducedOrder), computed from the model's inertia "
             "invariants, and DIR/<stem>.exudyn.json with the interface surface nodes, the "
             "axes the reference conditions constrain and the output points' nearest mesh "
             "nodes; with output.stress the stress modes as its postProcessingModes "
             "(Exudyn's StressLocal at every mesh node) and the strain modes as strainModes",
             _exudyn_write, _exudyn_report, lambda files: files[1].read_text()),
))
