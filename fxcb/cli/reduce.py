"""``fxcb reduce`` and ``fxcb modes``: build a reduced flexible-body model from a spec."""
from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from fxcb.durability.stress import components
from fxcb.vocabulary import UNITS
from geometry.kinds import BEAM_KINDS

DEFAULT_SPEC_HELP = "examples/extended_rod3d.toml"


def add_parsers(sub: Any) -> None:
    """Register ``fxcb reduce`` and ``fxcb modes``."""
    p = sub.add_parser(
        "reduce",
        help="build a reduced flexible-body model from a component spec",
        description=(
            "Mesh the component with gmsh, assemble K and M with DOLFINx, tie each joint "
            "surface to an interface node, impose the reference conditions and reduce "
            "with the spec's method (PETSc/SLEPc).  Every eigen solve is verified. "
            "Writes the reduced model (HDF5) and, unless output.xdmf = false, the mode "
            "shapes as XDMF beside it.  Without SPEC it runs the paper's extended beam "
            f"as a 3D solid rod ({DEFAULT_SPEC_HELP}) and prints it beside the embedded "
            "1D beam reference."
        ),
    )
    _common(p)
    p.set_defaults(func=run_reduce)
    q = sub.add_parser(
        "modes",
        help="normal modes of a component under its reference conditions",
        description=("The normal-mode approach (paper Eqs. 10-15) on the spec's component: "
                     "the spec's reduction method is replaced by normal-modes.  The model "
                     "file defaults to the spec's output.file with '_normal' added to its "
                     "stem (results/rod.h5 -> results/rod_normal.h5), so that it never "
                     "replaces the file 'fxcb reduce' writes for the same spec."),
    )
    _common(q)
    q.set_defaults(func=run_modes, default_suffix="_normal")


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", nargs="?", type=Path, metavar="SPEC.toml",
                   help=f"component spec (default: {DEFAULT_SPEC_HELP})")
    p.add_argument("--out", type=Path, metavar="FILE",
                   help="reduced-model file (default: the spec's output.file)")
    p.add_argument("--json", action="store_true",
                   help="print a JSON summary on stdout (progress still goes to stderr)")
    p.add_argument("--no-xdmf", action="store_true", help="do not write the XDMF mode shapes")
    p.add_argument("--allow-unverified", action="store_true",
                   help="turn a failed eigen check (residual, orthonormality, Sturm count) "
                        "into a loud warning recorded in the file, instead of an error")
    p.add_argument("--plot", action="store_true",
                   help="also draw the first mode shapes to <FILE stem>_modes.png")


def _load(path: Path | None) -> Any:
    from fxcb import spec as specmod

    return specmod.load(path if path is not None else specmod.default_spec_path())


def run_reduce(args: argparse.Namespace) -> int:
    """``fxcb reduce``: build, verify and write the spec's reduced model."""
    from fxcb.reduce.verify import allow_unverified

    with allow_unverified(args.allow_unverified):
        return _run(args, _load(args.spec))


def run_modes(args: argparse.Namespace) -> int:
    """``fxcb modes``: the same with the normal-mode approach."""
    s = _load(args.spec)
    from fxcb.vocabulary import Method

    red = replace(s.reduction, method=Method.NORMAL_MODES)
    from fxcb.reduce.verify import allow_unverified

    with allow_unverified(args.allow_unverified):
        return _run(args, replace(s, reduction=red))


def summary(cm: Any, output: str | None, xdmf: str | None) -> dict[str, Any]:
    """The ``--json`` summary of a component model."""
    freqs = cm.frequencies_hz.tolist()
    out: dict[str, Any] = {
        "name": cm.spec.name,
        "method": cm.reduced.method.value,
        "frequencies_hz": freqs,
        "reference_1d_hz": None,
        "dofs": {"full": cm.full_dofs, "coupled": cm.coupled_dofs, "reduced": cm.reduced.size},
        "rigid_modes": cm.rigid_modes,
        "timings_s": cm.timings_s,
        "verification": [c.as_dict() for c in cm.reduced.checks],
        "verified": all(not c.failures for c in cm.reduced.checks),
        "output": output,
        "xdmf": xdmf,
        "static_completeness": completeness_summary(cm.completeness),
        "stress_shapes": None if cm.stress_shapes is None else {
            "components": list(components(cm.gdim)),
            "unit": UNITS[cm.spec.units.system]["stress"]},
        # [zones.NAME] → how many nodes it holds (a matrix model has none)
        "zones": {name: int(nodes.size) for name, nodes in getattr(cm, "zones", ())},
    }
    return out


def completeness_summary(c: Any) -> dict[str, Any] | None:
    """The ``static_completeness`` entry of the summary (None for free-free bases)."""
    if c is None:
        return None
    return {"labels": list(c.labels), "full": c.full.tolist(), "reduced": c.reduced.tolist(),
            "ratio": c.ratio.tolist(), "ratio_without_residual_vectors": c.ratio_before.tolist(),
            "residual_vectors": c.residual_vectors,
            "point_nodes": c.point_nodes.tolist()}


def _deficits(cm: Any) -> tuple[list[tuple[str, float]], list[tuple[str, float]]]:
    """The completeness loads whose reduced compliance falls more than
    :data:`fxcb.pipeline.completeness.COMPLIANCE_WARNING` below the full one, as
    (label, 1 − C̄/C), split into those at the spec's ``output.loads`` (every load when
    it is not given) and the others; each list worst first.
    """
    from fxcb.pipeline.completeness import COMPLIANCE_WARNING

    c = cm.completeness
    if c is None or not c.labels:
        return [], []
    declared = cm.spec.output.loads
    deficit = 1.0 - c.ratio
    order = np.argsort(-deficit, kind="stable")
    low = [(c.labels[j], float(deficit[j])) for j in order if deficit[j] > COMPLIANCE_WARNING]
    if declared is None:
        return low, []
    return ([d for d in low if d[0] in declared], [d for d in low if d[0] not in declared])


def start_progress(out: Path, rank0: bool) -> Callable[[str], None]:
    """Make the directory of the output ``out`` (rank 0; an error names ``--out``) and
    return the progress reporter of the run: it sets the error stage and prints
    ``[fxcb <elapsed> s] <stage>`` on stderr (rank 0), timed from this call.
    """
    from fxcb.errors import set_stage
    from fxcb.modelio.files import ensure_dir

    if rank0:
        try:
            ensure_dir(out.parent.resolve())
        except OSError as exc:
            raise OSError(f"--out: {out}: {exc}") from None
    t0 = time.perf_counter()

    def progress(stage: str) -> None:
        set_stage(stage)
        if rank0:
            print(f"[fxcb {time.perf_counter() - t0:6.1f} s] {stage}", file=sys.stderr, flush=True)

    return progress


def completeness_warning(cm: Any) -> str | None:
    """One line when the reduced static compliance at a load the model is meant to
    carry (``output.loads``; default: every completeness load) falls more than
    :data:`fxcb.pipeline.completeness.COMPLIANCE_WARNING` below the full one, else None.
    """
    from fxcb.pipeline.completeness import COMPLIANCE_WARNING

    warn, _ = _deficits(cm)
    if not warn:
        return None
    c = cm.completeness
    label, deficit = warn[0]
    hint = "" if c.residual_vectors else "; reduction.residual_vectors = true restores it"
    return (f"fxcb: warning: static completeness: the {cm.reduced.size} coordinates keep "
            f"{1.0 - deficit:.1%} of the full static compliance at {label} ({len(warn)} of "
            f"{len(c.labels)} unit loads below {1.0 - COMPLIANCE_WARNING:.0%}){hint}")


def completeness_line(cm: Any) -> str | None:
    """The report's line on the loads outside ``output.loads`` whose compliance the
    basis does not keep (no load of the model acts there: not a warning), else None.
    """
    from fxcb.pipeline.completeness import COMPLIANCE_WARNING

    _, other = _deficits(cm)
    if not other:
        return None
    c = cm.completeness
    label, deficit = other[0]
    hint = "" if c.residual_vectors else "; reduction.residual_vectors = true restores them"
    return (f"static completeness: {len(other)} unit loads outside output.loads keep less "
            f"than {1.0 - COMPLIANCE_WARNING:.0%} of the full compliance, lowest "
            f"{1.0 - deficit:.1%} at {label} (no load of the model acts there){hint}")


def _run(args: argparse.Namespace, spec: Any) -> int:
    from mpi4py import MPI

    from fxcb.modelio.xdmf import mode_shapes as nodal_modes
    from fxcb.modelio.xdmf import write_model_and_modes
    from fxcb.pipeline import reference1d

    comm = MPI.COMM_WORLD
    rank0 = comm.rank == 0
    src = "--out" if args.out else "output.file"
    out = Path(args.out) if args.out else Path(spec.output.file)
    if out.suffix not in (".h5", ".hdf5") or not out.stem:
        raise ValueError(f"{src}: {out}: the reduced-model file must end in .h5")
    if out.is_dir():
        raise ValueError(f"{src}: {out} is a directory; give the model file's name")
    if not args.out:
        out = out.with_name(out.stem + getattr(args, "default_suffix", "") + out.suffix)
    progress = start_progress(out, rank0)

    from fxcb.pipeline.body import pipeline_for

    pipe = pipeline_for(spec)
    if not pipe.has_elements:          # no cells: no XDMF, no 1D-beam comparison
        return _run_matrices(args, spec, out, progress)
    from fxcb.pipeline.advice import model_warnings, spec_warnings

    if rank0:
        for line in spec_warnings(spec):
            print(f"fxcb: {line}", file=sys.stderr, flush=True)
    cm = pipe.build(spec, comm, progress=progress)
    warning = completeness_warning(cm)
    if warning and rank0:
        print(warning, file=sys.stderr, flush=True)
    if rank0:
        for line in model_warnings(cm):
            print(f"fxcb: {line}", file=sys.stderr, flush=True)
    progress("write")
    t_write = time.perf_counter()
    body = pipe.gather(cm)
    xdmf_path = None
    if body is not None:                      # rank 0 holds the gathered body
        want_xdmf = spec.output.xdmf and not args.no_xdmf
        extra = []
        if args.plot:                     # the PNG belongs to the same set
            from fxcb.modelio.files import figure_writer
            from fxcb.plots import mode_shapes

            extra.append((out.with_name(out.stem + "_modes.png"),
                          figure_writer(mode_shapes(body), 110)))
        written = write_model_and_modes(
            body, out, out.with_name(out.stem + "_modes.xdmf") if want_xdmf else None, extra)
        xdmf_path = (next(str(w) for w in written if w.suffix == ".xdmf") if want_xdmf
                     else None)
    cm = cm.with_timing("write", time.perf_counter() - t_write)
    if body is None:
        return 0
    result = summary(cm, str(out), xdmf_path)
    result["frequencies_hz"] = body.frequencies_hz.tolist()     # as stored (cb: modes)
    result["coordinate_kinds"] = list(body.coordinate_kinds())  # mode | residual vector
    # the modes at the nodes (for cb / improved-cb-1 the columns of node_basis are CB
    # coordinates, not modes)
    # the residual vectors are static corrections: no beam mode to pair them with
    n_res = result["coordinate_kinds"].count("residual vector")
    shapes = nodal_modes(body)[0]
    beam = reference1d.compare_to_beam(spec, cm.frequencies_hz[:cm.frequencies_hz.size - n_res],
                                       shapes[:, :, :shapes.shape[2] - n_res])
    if beam.applies:
        result["reference_1d_hz"] = beam.reference_hz.tolist()
        result["in_plane_modes"] = (beam.in_plane + 1).tolist()   # numbered from 1
    else:
        result["reference_1d_reason"] = beam.reason
    if args.json:
        from fxcb.modelio.files import strict_json

        print(strict_json(result, "--json summary", indent=2))
        return 0
    print(render(cm, result, beam))
    return 0


def _run_matrices(args: argparse.Namespace, spec: Any, out: Path, progress: Any) -> int:
    """``fxcb reduce`` of a matrix model (serial): the model file, no XDMF."""
    from fxcb import modelio
    from fxcb.pipeline.body import pipeline_for

    pipe = pipeline_for(spec)
    mc = pipe.build(spec, progress=progress)
    progress("write")
    t_write = time.perf_counter()
    body = pipe.gather(mc)
    assert body is not None            # serial: this process holds the body
    modelio.write(body, out)
    mc = mc.with_timing("write", time.perf_counter() - t_write)
    result = summary(mc, str(out), None)
    if args.json:
        from fxcb.modelio.files import strict_json

        print(strict_json(result, "--json summary", indent=2))
        return 0
    lines = [f"{result['name']}: {result['method']}, matrices "
             f"({mc.reduction.coupled.model.source}), {result['dofs']['full']} DOFs → "
             f"{result['dofs']['reduced']} coordinates", ""]
    if mc.rigid_modes:
        lines += [f"{mc.rigid_modes} rigid-body mode(s) found (frequency at round-off)", ""]
    lines += ["| mode | f [Hz] |", "|---:|---:|"]
    lines += [f"| {j + 1} | {f:.2f} |" for j, f in enumerate(result["frequencies_hz"])]
    lines += ["", "verification: " + "; ".join(
        f"{c['stage']}: residual {c['max_residual']:.1e}" for c in result["verification"]),
        "timings [s]: " + ", ".join(f"{k} {v:.2f}" for k, v in result["timings_s"].items()),
        f"wrote {out} (no XDMF: a matrix model has no cells)"]
    print("\n".join(lines))
    return 0


def render(cm: Any, result: dict[str, Any], beam: Any) -> str:
    """The human-readable report: frequencies beside the 1D beam (a
    :class:`fxcb.pipeline.reference1d.BeamComparison`), verification, timings.
    """
    lines = [f"{result['name']}: {result['method']}, {cm.gdim}D, P{cm.order}, "
             f"{result['dofs']['full']} DOFs → {result['dofs']['reduced']} coordinates", ""]
    n_rigid = int(result.get("rigid_modes", 0))
    if n_rigid:
        lines += [f"{n_rigid} rigid-body mode{'s' if n_rigid > 1 else ''} found (frequency "
                  "at round-off: the reference conditions leave them free)", ""]
    if beam.applies:
        lines += ["| mode | f [Hz] | in-plane | 1D beam [Hz] | rel. diff |",
                  "|---:|---:|:---:|---:|---:|"]
    else:                           # no 1D beam for this part: no beam columns
        lines += ["| mode | f [Hz] |", "|---:|---:|"]
    ref_of = {int(i): float(r) for i, r in zip(beam.in_plane, beam.reference_hz, strict=False)}
    in_plane = set(beam.in_plane.tolist())
    kinds = result.get("coordinate_kinds") or ["mode"] * len(result["frequencies_hz"])
    n_modes = kinds.count("mode")
    for j, f in enumerate(result["frequencies_hz"]):
        if kinds[j] != "mode":                 # a static correction, not a mode
            row = f"| {j + 1} (residual vector {j + 1 - n_modes}) | {f:.2f} |"
            lines.append(row + (" | | |" if beam.applies else ""))
            continue
        if not beam.applies:
            lines.append(f"| {j + 1} | {f:.2f} |")
            continue
        r = ref_of.get(j)
        mark = "yes" if j in in_plane else ""
        rs = f"{r:.2f}" if r is not None else ""
        rel = f"{(f - r) / r:+.3%}" if r else ""
        lines.append(f"| {j + 1} | {f:.2f} | {mark} | {rs} | {rel} |")
    if not beam.applies and cm.spec.geometry.kind in BEAM_KINDS:
        lines += ["", f"1D beam comparison: not applicable ({beam.reason})"]
    ver = result["verification"]
    lines += ["", "verification: " + "; ".join(
        f"{c['stage']}: residual {c['max_residual']:.1e}, ‖ΦᵀMΦ−I‖ {c['max_orthonormality_error']:.1e}"
        for c in ver)]
    extra = completeness_line(cm)
    if extra:
        lines.append(extra)
    if result["zones"]:
        lines.append("zones: " + ", ".join(f"{k} {n} nodes" for k, n in result["zones"].items()))
    lines.append("timings [s]: " + ", ".join(f"{k} {v:.2f}" for k, v in result["timings_s"].items()))
    lines.append(f"wrote {result['output']}" + (f" and {result['xdmf']}" if result["xdmf"] else ""))
    return "\n".join(lines)
