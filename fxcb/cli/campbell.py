"""``fxcb campbell``: the frequencies of a stored model against its rotation rate."""
from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from fxcb.arrays import FloatArray

MAX_RATE = 1.0e6
"""Largest rotation rate accepted [rad/s] (about 10⁷ rpm, beyond any rotor)."""
MAX_RATES = 10_000
"""Most rates in one diagram (each is an eigen solve)."""


def parse_rates(text: str) -> FloatArray:
    """``START:STOP:N`` → N rates [rad/s], ends included.

    Raises:
        ValueError: naming ``--rate``, for anything but finite 0 ≤ START ≤ STOP ≤
            :data:`MAX_RATE` and an integer 1 ≤ N ≤ :data:`MAX_RATES`.
    """
    parts = text.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        start, stop, count = float(parts[0]), float(parts[1]), float(parts[2])
    except ValueError:
        raise ValueError(f"--rate: expected START:STOP:N in rad/s, got {text!r}") from None
    if not (math.isfinite(start) and math.isfinite(stop)):
        raise ValueError(f"--rate: START and STOP must be finite numbers, got {text!r}")
    if not 0 <= start <= stop <= MAX_RATE:
        raise ValueError(f"--rate: need 0 <= START <= STOP <= {MAX_RATE:g} rad/s, got {text!r}")
    if not (math.isfinite(count) and count == int(count) and 1 <= count <= MAX_RATES):
        raise ValueError(f"--rate: N must be a whole number from 1 to {MAX_RATES}, got "
                         f"{parts[2]!r}")
    return np.linspace(start, stop, int(count))


def parse_axis(text: str) -> FloatArray:
    """``x``, ``y``, ``z`` or ``NX,NY,NZ`` → a unit vector (scaled by its largest
    component first, so that neither 1e200 nor 1e-200 over- or underflows).

    Raises:
        ValueError: naming ``--axis``, for anything but three finite numbers, not all 0.
    """
    named = {"x": [1.0, 0.0, 0.0], "y": [0.0, 1.0, 0.0], "z": [0.0, 0.0, 1.0]}
    if text.strip() in named:
        return np.array(named[text.strip()])
    try:
        v = np.array([float(c) for c in text.split(",")])
    except ValueError:
        v = np.zeros(0)
    if v.size != 3 or not np.all(np.isfinite(v)):
        raise ValueError(f"--axis: expected x, y, z or three finite numbers 'nx,ny,nz', got "
                         f"{text!r}")
    top = float(np.max(np.abs(v)))
    if top == 0.0:
        raise ValueError(f"--axis: the zero vector has no direction, got {text!r}")
    v = v / top
    return v / np.linalg.norm(v)


def add_parser(sub: Any) -> None:
    """Register ``fxcb campbell``."""
    p = sub.add_parser(
        "campbell",
        help="frequencies of a reduced model against the rotation rate (Campbell diagram)",
        description=(
            "The frequencies of a reduced-model file rotating at constant rates Ω about an "
            "axis through one of its interfaces: K̄ + Ω² (K_G + K_soft) with the stored "
            "geometric stiffness of the centrifugal prestress (K_G), spin softening "
            "(K_soft) and the Coriolis coupling Ω G (fxcb.scene.campbell).  Prints a "
            "table (rad/s, Hz), or JSON; --plot draws the diagram."
        ),
    )
    p.add_argument("model", type=Path, metavar="MODEL.h5", help="reduced-model file")
    p.add_argument("--rate", required=True, metavar="START:STOP:N",
                   help="rotation rates [rad/s], N points, ends included")
    p.add_argument("--axis", default="z",
                   metavar="x|y|z|NX,NY,NZ", help="rotation axis in the body frame (default z)")
    p.add_argument("--about", metavar="INTERFACE",
                   help="interface the axis passes through (default: the first)")
    p.add_argument("--modes", type=int, default=6, help="number of curves (default 6)")
    p.add_argument("--no-coriolis", action="store_true", help="leave out the Coriolis coupling")
    p.add_argument("--no-softening", action="store_true", help="leave out spin softening")
    p.add_argument("--no-stiffening", action="store_true",
                   help="leave out the geometric (centrifugal) stiffening")
    p.add_argument("--json", action="store_true", help="print the table as JSON")
    p.add_argument("--plot", type=Path, metavar="PNG", help="draw the diagram to this file")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Compute and print (or plot) the Campbell diagram of ``args.model``."""
    from fxcb import modelio
    from fxcb.scene.campbell import campbell

    if args.modes < 1:
        raise ValueError(f"--modes: must be positive, got {args.modes}")
    rates, axis = parse_rates(args.rate), parse_axis(args.axis)
    body = modelio.load(args.model)
    if not args.no_stiffening and not body.geometric_stiffness:
        why = ("a matrix model has no elements to assemble it on" if body.cell_type == "none"
               else "reduce its spec with [output] prestress = true")
        raise ValueError(f"{args.model}: no geometric stiffness K_G ({why}); --no-stiffening "
                         "gives the diagram with spin softening and Coriolis alone")
    c = campbell(body, rates, axis, args.about, stiffening=not args.no_stiffening,
                 softening=not args.no_softening, coriolis=not args.no_coriolis)
    k = min(args.modes, c.frequencies_hz.shape[1])
    f = c.frequencies_hz[:, :k]
    if args.plot is not None:
        from fxcb.modelio.files import atomic_write
        from fxcb.plots import _figure

        fig = _figure(figsize=(7.5, 4.5), layout="constrained")
        ax = fig.add_subplot(1, 1, 1)
        for j in range(k):
            ax.plot(c.rates, f[:, j], marker="o", ms=3, label=f"mode {j + 1} (at Ω = 0)")
        ax.plot(c.rates, c.rates / (2 * np.pi), ls="--", color="0.5", lw=1,
                label="1 per revolution (Ω / 2π)")
        ax.set_xlabel("rotation rate Ω [rad/s]")
        ax.set_ylabel("frequency [Hz]")
        ax.set_title(f"{body.name}: Campbell diagram, axis {np.round(c.axis, 4).tolist()} "
                     f"through {c.joint}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        atomic_write(args.plot, lambda p: fig.savefig(p, dpi=110, format="png"))
    if args.json:
        print(json.dumps({"model": str(args.model), "axis": c.axis.tolist(), "joint": c.joint,
                          "terms": list(c.terms), "rates_rad_s": c.rates.tolist(),
                          "modes": {str(j + 1): f[:, j].tolist() for j in range(k)},
                          "plot": str(args.plot) if args.plot else None}, indent=1,
                         allow_nan=False))
        return 0
    head = "| Ω [rad/s] | " + " | ".join(f"mode {j + 1} [Hz]" for j in range(k)) + " |"
    lines = [f"{body.name}: frequencies against the rotation rate about "
             f"{np.round(c.axis, 4).tolist()} through {c.joint} ({', '.join(c.terms) or 'no terms'};"
             " curves followed by MAC, numbered at Ω = 0)", "", head,
             "|" + "---:|" * (k + 1)]
    lines += [f"| {w:g} | " + " | ".join(f"{v:.2f}" for v in row) + " |"
              for w, row in zip(c.rates, f, strict=True)]
    if args.plot is not None:
        lines.append(f"wrote {args.plot}")
    print("\n".join(lines))
    return 0
