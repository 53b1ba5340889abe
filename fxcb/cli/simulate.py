"""``fxcb simulate``: run a scene (or, with --paper, the paper's dynamic responses)."""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

DEFAULT_OUT = Path("results/scenes")
DEFAULT_CACHE = Path("results/.cache")
PAPER_OUT = Path("results/paper")


def add_parser(sub: Any) -> None:
    """Register ``fxcb simulate``."""
    p = sub.add_parser(
        "simulate",
        help="simulate a scene: loads, damping and reference motion on a reduced body",
        description=(
            "Simulate a scene (TOML): a reduced model (file, component spec reduced on the "
            "fly and cached by the hash of its inputs, or the paper's 1D beam), loads, "
            "damping and the reference motion.  Only the effects the scene calls for are "
            "computed; the run prints each with its reason.  Writes DIR/history.csv, one PNG "
            "per requested quantity and DIR/summary.json (effects, final, timings_s).  "
            "With --paper (no SCENE) it reproduces the paper's dynamic responses (600 N "
            "step, 3 percent modal damping) and writes dynamic_*.png and dynamic.json to "
            f"{PAPER_OUT}."
        ),
    )
    p.add_argument("scene", nargs="?", type=Path, metavar="SCENE.toml", help="scene file")
    p.add_argument("--out", type=Path, metavar="DIR",
                   help=f"output directory (default: {DEFAULT_OUT}/<scene name>, or "
                        f"{PAPER_OUT} with --paper)")
    p.add_argument("--json", action="store_true",
                   help="print summary.json on stdout (progress still goes to stderr)")
    p.add_argument("--cache", type=Path, default=DEFAULT_CACHE, metavar="DIR",
                   help=f"cache of models reduced from specs (default: {DEFAULT_CACHE})")
    p.add_argument("--paper", action="store_true",
                   help="reproduce the paper's dynamic responses (Figs 8-9, Fig. 3)")
    p.add_argument("--rod", action="store_true",
                   help="with --paper: also the FEniCSx rods of examples/ (reduced once, cached)")
    p.set_defaults(func=run)


def _say(t0: float) -> Callable[[str], None]:
    def say(msg: str) -> None:
        from fxcb.errors import set_stage

        set_stage(msg.strip().split(" (")[0].split(";")[0][:80])
        print(f"[fxcb {time.perf_counter() - t0:6.1f} s] {msg}", file=sys.stderr, flush=True)
    return say


def spec_key(spec: Any, method: str | None) -> str:
    """Hash of everything a reduced model depends on: the spec, the method override,
    the fxcb version and the model schema.
    """
    from fxcb import __version__
    from fxcb.modelio import SCHEMA_VERSION
    from fxcb.spec import to_dict

    payload = {"spec": to_dict(spec), "method": method, "fxcb": __version__,
               "schema": SCHEMA_VERSION, "files": input_file_hashes(spec)}
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()


def input_file_hashes(spec: Any) -> dict[str, str]:
    """sha256 of the contents of every file the spec reads (its geometry file, or a
    matrix model's K, M and nodes files), so that an edited file never reuses a model
    reduced from the old one.
    """
    out = {}
    params = spec.geometry.as_dict()
    for key in ("path", "stiffness", "mass", "nodes"):   # a part's file; a matrix model's
        path = params.get(key)
        if not path:
            continue
        digest = hashlib.sha256()
        try:
            with open(path, "rb") as fh:
                for block in iter(lambda: fh.read(1 << 20), b""):
                    digest.update(block)
        except OSError as exc:
            raise OSError(f"geometry.{key}: {path}: cannot read ({exc.strerror or exc})") from None
        out[str(path)] = digest.hexdigest()
    return out


def cached_model(spec_path: Path, method: str | None, cache: Path,
                 say: Callable[[str], None] = lambda _m: None,
                 modes: int | None = None, prestress: bool = False) -> Any:
    """The reduced model of a spec, from ``cache`` when its inputs' hash matches,
    otherwise reduced now and stored there (atomically).  ``prestress`` (a rotating
    scene) sets the spec's ``output.prestress``, which is part of the hash.
    """
    from dataclasses import replace

    from fxcb import modelio
    from fxcb import spec as specmod
    from fxcb.scene.run import body_of_spec, refuse_stiffening
    from fxcb.vocabulary import Method

    spec = specmod.load(spec_path)
    if prestress:                             # before anything is read
        refuse_stiffening(spec, spec_path)
    if method is not None:
        spec = replace(spec, reduction=replace(spec.reduction, method=Method(method)))
    if modes is not None:                  # the scene's model.modes (in the key: the spec)
        spec = replace(spec, reduction=replace(spec.reduction, modes=modes))
    if prestress:
        spec = replace(spec, output=replace(spec.output, prestress=True))
    key = spec_key(spec, method)
    path = cache / f"{spec.name}-{spec.reduction.method}-{key[:16]}.h5"
    if path.is_file():
        try:
            body = modelio.load(path)
        except (ValueError, OSError) as exc:
            print(f"fxcb: note: cache entry {path} is unreadable ({str(exc).split(': ', 1)[-1]}); "
                  "recomputing it", file=sys.stderr, flush=True)
        else:
            say(f"model: cached {path}")
            return body
    say(f"model: reducing {spec_path} ({spec.reduction.method}); cache {path}")
    body = body_of_spec(spec, progress=lambda s: say(f"  {s}"))
    modelio.write(body, path)
    return body


def render(summary: dict[str, Any]) -> str:
    """The effects report and final values as text."""
    lines = [f"scene {summary['scene']}: model {summary['model']['name']} "
             f"({summary['model']['method']}, {summary['model']['modes']} modes), "
             f"{summary['steps']} steps of {summary['step_s']:g} s, integrator "
             f"{summary['integrator']}", "", "effects:"]
    for e in summary["effects"]:
        lines.append(f"  [{'x' if e['included'] else ' '}] {e['name']}: {e['reason']}")
    if summary.get("final_rate_rad_s") is not None:
        rest = summary["frequencies_hz"][:len(summary["rotating_frequencies_hz"])]
        lines += ["", f"frequencies at the final rate Ω = {summary['final_rate_rad_s']:.6g} "
                      "rad/s (the rotating terms above; at rest in brackets):",
                  "  " + ", ".join(f"{f:.2f} ({f0:.2f}) Hz" for f, f0 in
                                   zip(summary["rotating_frequencies_hz"], rest, strict=True))]
    lines += ["", "final values:"]
    for k, v in summary["final"].items():
        lines.append(f"  {k} = {v:.6g}")
    lines.append("timings [s]: " + ", ".join(f"{k} {v:.3f}" for k, v in summary["timings_s"].items()))
    lines.append("wrote " + ", ".join(summary["files"]))
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """``fxcb simulate``: run a scene file (or the paper's cases with ``--paper``)."""
    if args.paper:
        if args.scene is not None:
            raise ValueError("--paper: runs the paper's responses; give no SCENE with it")
        return run_paper(args)
    if args.rod:
        raise ValueError("--rod: only with --paper")
    if args.scene is None:
        raise ValueError("SCENE.toml: missing (or use --paper)")
    from fxcb.modelio.files import (
        atomic_write_set,
        check_dir_creatable,
        figure_writer,
        strict_json,
        text_writer,
    )
    from fxcb.scene import load
    from fxcb.scene.run import run as run_scene

    t0 = time.perf_counter()
    say = _say(t0)
    scene = load(args.scene)
    out = args.out if args.out is not None else DEFAULT_OUT / scene.name
    try:
        check_dir_creatable(out)     # created when the results are written
    except (OSError, ValueError) as exc:
        raise OSError(f"--out: {exc}") from None
    result = run_scene(scene, progress=say,
                       load_spec_model=lambda p, m, n=None, pre=False: cached_model(
                           p, m, args.cache, say, n, pre))
    t_w = time.perf_counter()
    import numpy as np

    header = ",".join(("t",) + result.columns)
    data = np.column_stack([result.time, result.values])

    def write_csv(tmp: Path) -> None:
        np.savetxt(tmp, data, delimiter=",", header=header, comments="", fmt="%.9e")

    members: list[tuple[Path, Callable[[Path], None]]] = [(out / "history.csv", write_csv)]
    from fxcb.scene.plots import history_figures

    for q, fig in history_figures(result).items():
        members.append((out / f"{q}.png", figure_writer(fig, 110)))
    files = [str(m[0]) for m in members]
    timings = dict(result.timings_s)
    timings["write"] = time.perf_counter() - t_w
    timings["total"] = time.perf_counter() - t0
    summary = {
        "scene": scene.name, "source": scene.source, "model": result.model,
        "integrator": result.integrator, "steps": scene.steps, "step_s": scene.step,
        "end_s": scene.end, "frequencies_hz": result.frequencies_hz.tolist(),
        "final_rate_rad_s": result.final_rate,
        "rotating_frequencies_hz": result.rotating_frequencies_hz.tolist(),
        "effects": [e.as_dict() for e in result.effects], "final": result.final(),
        "timings_s": timings, "files": files + [str(out / "summary.json")],
    }
    text = strict_json(summary, "summary.json", indent=2)
    # history, plots and summary are one set: all new, or the old ones untouched
    atomic_write_set([*members, (out / "summary.json", text_writer(text))])
    print(text if args.json else render(summary))
    return 0


def run_paper(args: argparse.Namespace) -> int:
    """``fxcb simulate --paper``: the paper's beam cases, 1D and 3D, beside its values."""
    from fxcb.modelio.files import (
        atomic_write_set,
        check_dir_creatable,
        figure_writer,
        strict_json,
        text_writer,
    )
    from fxcb.scene import paper
    from fxcb.scene.plots import paper_figure

    t0 = time.perf_counter()
    say = _say(t0)
    out = args.out if args.out is not None else PAPER_OUT
    try:
        check_dir_creatable(out)     # created when the results are written
    except OSError as exc:
        raise OSError(f"--out: {exc}") from None
    rods = None
    if args.rod:
        from fxcb.spec import default_spec_path

        spec_dir = default_spec_path().parent
        rods = paper.rod_bodies(spec_dir, lambda p, m: cached_model(p, m, args.cache, say), say)
    say("integrate the paper's load case on every basis")
    study = paper.dynamic_study(rod_bodies=rods)
    members: list[tuple[Path, Callable[[Path], None]]] = []
    names = {"extended_node5": "dynamic_extended_node5.png",
             "extended_free_end": "dynamic_extended_free_end.png",
             "simply_supported_mid": "dynamic_simply_supported_mid.png"}
    for case, fname in names.items():
        members.append((out / fname, figure_writer(paper_figure(study[case]), 120)))
    summ = paper.summary(study)
    summ["settings"] = {"load_n": paper.LOAD_N, "modal_damping_ratio": paper.ZETA,
                        "end_s": 1.0, "step_s": 1e-5, "integrator": "exact-modal",
                        "rod": bool(args.rod)}
    text = strict_json(summ, "dynamic.json", indent=2)
    members.append((out / "dynamic.json", text_writer(text)))
    files = [str(p) for p in atomic_write_set(members)]     # one set
    if args.json:
        print(text)
        return 0
    lines = ["| response | basis | model | final [m] | paper [m] | rel. diff |",
             "|---|---|---|---:|---:|---:|"]
    for case, e in summ.items():
        if case == "settings":
            continue
        for model in ("beam1d", "rod3d"):
            for r in e[model].values():
                lines.append(f"| {case} | {r['label']} | {model} | {r['final']:+.4e} | "
                             f"{e['paper_static']:+.3e} | {r['rel_to_paper']:+.2%} |")
    print("\n".join(lines))
    print("wrote " + ", ".join(files))
    return 0
