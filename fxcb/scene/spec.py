"""The scene file (TOML): what happens to a reduced flexible body.

Sections (every key is checked; a bad one stops with a one-line error naming it).
A value marked with a unit below ([s], [rad/s], [Hz], [N], [N m], [m/s²], [1/s]), also
inside ``table`` and ``rate_table`` pairs and the two Rayleigh coefficients, is a
number in SI or a string "<number> <unit>" (``"2 ms"``, ``"600 rpm"``, ``"0.6 kN"``;
the units of :data:`fxcb.tomlread.SI_UNITS`), converted in decimal arithmetic as a
spec's unit strings are::

    name = "paper_extended_step"

    [model]                  # exactly one of file / spec / beam
    file = "../results/extended_rod3d.h5"   # a reduced-model file (relative to the scene)
    spec = "extended_rod3d.toml"            # a component spec, reduced on the fly and
                                            # cached by the hash of its inputs
    beam = "extended"        # the paper's 1D beam: simply_supported | extended | cantilever
    method = "improved-cb-1" # beam: the basis; spec: replaces reduction.method
    modes = 6                # beam: normal modes / retained modes (cb-orthogonal);
                             # spec: replaces reduction.modes
    fixed_interface_modes = 12            # beam: k of the CB bases
    joints = "constrain"     # a basis with rigid modes: impose the reference conditions
                             # on its coordinates ("constrain") or hold only the frame
                             # ("frame-only")

    [[loads]]                # any number
    kind = "force"           # a point force at an interface node or an output point
    at = "point0"            # interface name (O, A, …), point<i>, or a named point (node5)
    force = [0, -600]        # [N], body-frame components (gdim)
    moment = [0]             # [N m], interface nodes only (1 component in 2D, 3 in 3D)
    profile = "step"         # step | ramp | harmonic | table
    start = 0.0              # [s]
    duration = 0.01          # ramp [s]
    frequency_hz = 50.0      # harmonic
    phase_deg = 0.0          # harmonic
    table = [[0, 0], [0.1, 1]]   # (t [s], factor); t may be "100 ms"

    [[loads]]
    kind = "gravity"
    acceleration = [0, -9.81]    # [m/s²], ground frame

    [damping]                # one of
    modal_ratio = 0.03       # ζ of every mode
    rayleigh = [0.0, 1e-5]   # C = α M + β K: [α 1/s, β s]; also ["0 1/s", "10 us"]

    [motion]
    kind = "fixed"           # fixed | rotation | base-acceleration
    joint = "O"              # rotation: the axis passes through this interface node
    axis = [0, 0, 1]         # rotation axis (body frame)
    rate_profile = "spin-up" # constant | ramp | spin-up | table
    rate = 200.0             # final rate Ω_s [rad/s]
    ramp_time = 0.5          # [s]
    rate_table = [[0, 0], [1, 10]]  # (t [s], Ω [rad/s]); also ["1 s", "600 rpm"]
    acceleration = [0, -9.81]   # base-acceleration: the frame's acceleration [m/s²]
    profile = "step"            # … times a load profile: profile, start, duration,
                                # frequency_hz, phase_deg, table as for [[loads]]

    [time]
    end = 0.5                # [s]
    step = 1e-5              # [s]

    [output]
    points = ["node5", "node13"]
    quantities = ["displacement"]   # displacement velocity modal interface_forces
                                    # strain_energy stress (needs stress shapes: at
                                    # the mesh node nearest each point, Voigt
                                    # components and von Mises, plus the maximum von
                                    # Mises over all nodes)
    groups = ["small_end"]   # with "stress": per step, the maximum von Mises and the
                             # maximum principal stress σ₁ over the nodes of each
                             # surface group or [zones.NAME] zone of the model
                             # (<group>.max_von_mises, <group>.max_principal)
                             # [stress unit of the model, Pa]
    every = 10               # store every n-th step

    [effects]                # optional overrides of the automatic choice
    geometric_stiffening = true     # true | false | "auto"; also spin_softening,
                                    # coriolis, euler, centrifugal_load
    integrator = "auto"      # auto | exact-modal | newmark
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fxcb.scene.profiles import LOAD_KINDS, RATE_KINDS, Profile, RateProfile
from fxcb.scene.quantities import QUANTITY_NAMES
from fxcb.scene.terms import TERM_KEYS
from fxcb.tomlread import SpecError, Table, read_toml  # noqa: F401  (SpecError: raised)
from fxcb.vocabulary import DEFAULT_METHOD

QUANTITIES = QUANTITY_NAMES      # the registry's names (fxcb.scene.quantities)
EFFECT_SWITCHES = TERM_KEYS       # the registry's keys (fxcb.scene.terms)
INTEGRATORS = ("auto", "exact-modal", "newmark")
MOTIONS = ("fixed", "rotation", "base-acceleration")
JOINTS = ("constrain", "frame-only")


@dataclass(frozen=True)
class ModelSource:
    """Where the reduced model comes from (exactly one of file, spec, beam)."""

    file: Path | None = None
    spec: Path | None = None
    beam: str | None = None
    method: str | None = None
    modes: int | None = 6             # beam: 6 by default; spec: replaces reduction.modes
    fixed_interface_modes: int = 12
    joints: str = "constrain"


@dataclass(frozen=True)
class PointLoad:
    """A point force (and, at interface nodes, moment) times a profile."""

    at: str
    force: tuple[float, ...]
    moment: tuple[float, ...] | None
    profile: Profile


@dataclass(frozen=True)
class Damping:
    """Modal ratio ζ, or Rayleigh (α [1/s], β [s]); both None: undamped."""

    modal_ratio: float | None = None
    rayleigh: tuple[float, float] | None = None


@dataclass(frozen=True)
class Motion:
    """The reference motion of the body frame."""

    kind: str = "fixed"
    joint: str | None = None
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    rate: RateProfile | None = None
    acceleration: tuple[float, ...] | None = None
    profile: Profile | None = None


@dataclass(frozen=True)
class Output:
    """What the scene records: output locations, quantities, the history stride and
    the surface groups whose maximum stress is recorded (with ``stress``).
    """
    points: tuple[str, ...] = ()
    quantities: tuple[str, ...] = ("displacement",)
    every: int = 1
    groups: tuple[str, ...] = ()


@dataclass(frozen=True)
class Effects:
    """Overrides: None = automatic, True/False = forced on/off."""

    switches: tuple[tuple[str, bool | None], ...] = ()
    integrator: str = "auto"

    def get(self, name: str) -> bool | None:
        """The switch ``name`` (None: decided automatically)."""
        return dict(self.switches).get(name)


@dataclass(frozen=True)
class Scene:
    """A validated scene.

    Attributes:
        name: scene name.
        model: the model source.
        loads: point loads.
        gravity: gravitational acceleration (gdim or 3,) [m/s²] in the ground frame, or
            None.
        damping: the damping model.
        motion: the reference motion.
        end: simulated time [s]; step: time step h [s].
        output: what is recorded.
        effects: overrides of the automatic effect selection.
        source: the file it came from (for messages).
    """

    name: str
    model: ModelSource
    loads: tuple[PointLoad, ...]
    gravity: tuple[float, ...] | None
    damping: Damping
    motion: Motion
    end: float
    step: float
    output: Output
    effects: Effects = field(default_factory=Effects)
    source: str = "<scene>"

    @property
    def steps(self) -> int:
        """Number of time steps n = round(end / step)."""
        return int(round(self.end / self.step))


PROFILE_KEYS = ("profile", "start", "duration", "frequency_hz", "phase_deg", "table")
KNOWN = {
    "": ("name", "model", "loads", "damping", "motion", "time", "output", "effects"),
    "model": ("file", "spec", "beam", "method", "modes", "fixed_interface_modes", "joints"),
    "loads": ("kind", "at", "force", "moment", "acceleration", *PROFILE_KEYS),
    "damping": ("modal_ratio", "rayleigh"),
    "motion": ("kind", "joint", "axis", "rate_profile", "rate", "ramp_time", "rate_table",
               "acceleration", *PROFILE_KEYS),
    "time": ("end", "step"),
    "output": ("points", "quantities", "every", "groups"),
    "effects": (*EFFECT_SWITCHES, "integrator"),
}
"""Every key of each scene table (suggestions for a misspelt one name any of them)."""


def _profile(r: Table) -> Profile:
    kind = r.string("profile", "step", LOAD_KINDS)
    start = r.number("start", 0.0, nonnegative=True, unit="time")
    if kind == "ramp":
        if not r.has("duration"):
            raise r.fail("duration", "a ramp profile needs duration [s]")
        return Profile("ramp", start=start,
                       duration=r.number("duration", positive=True, unit="time"))
    if kind == "harmonic":
        if not r.has("frequency_hz"):
            raise r.fail("frequency_hz", "a harmonic profile needs frequency_hz")
        return Profile("harmonic", start=start,
                       frequency_hz=r.number("frequency_hz", positive=True, unit="frequency"),
                       phase_deg=r.number("phase_deg", 0.0))
    if kind == "table":
        return Profile("table", table=r.pairs("table", ("time", None)))
    return Profile("step", start=start)


def _model(r: Table, base: Path) -> ModelSource:
    present = [k for k in ("file", "spec", "beam") if r.has(k)]
    if len(present) != 1:
        raise r.fail("file", "give exactly one of model.file, model.spec, model.beam"
                     + (f" (got {', '.join(present)})" if present else ""))
    from fxcb.reduce import Method

    method = r.string("method")
    if method is not None:
        try:
            Method.parse(method)
        except ValueError:
            names = ", ".join(m.value for m in Method)
            raise r.fail("method", f"{method!r} is not one of {names}") from None
    joints = r.string("joints", "constrain", JOINTS)
    modes = r.integer("modes", None, minimum=1)
    nfix = r.integer("fixed_interface_modes", 12, minimum=0)
    key = present[0]
    if key == "beam":
        from fxcb.scene.beam import CONFIGURATIONS

        beam = r.string("beam", choices=CONFIGURATIONS)
        return ModelSource(beam=beam, method=method or DEFAULT_METHOD.value,
                           modes=6 if modes is None else modes,
                           fixed_interface_modes=nfix, joints=joints)
    if "fixed_interface_modes" in r.data:
        raise r.fail("fixed_interface_modes", "only for model.beam (a spec sets its own "
                                              "reduction)")
    if key == "file" and modes is not None:
        raise r.fail("modes", "a model file has its modes; modes goes with spec or beam")
    path = Path(r.string(key))
    path = path if path.is_absolute() else base / path
    if not path.is_file():
        raise r.fail(key, f"{path}: no such file")
    if key == "file" and method is not None:
        raise r.fail("method", "a model file has its method; method goes with spec or beam")
    if key == "file":
        return ModelSource(file=path, method=method, joints=joints)
    return ModelSource(spec=path, method=method, joints=joints, modes=modes)


def parse(data: Mapping[str, Any], source: str = "<scene>", base: Path | None = None) -> Scene:
    """Validate a scene given as a parsed TOML mapping.

    Args:
        data: the TOML content.
        source: the file name, for messages.
        base: directory that relative model paths are resolved against.

    Raises:
        SpecError: a missing, unknown or invalid key (a ValueError whose message
            names it: ``key: message [file]``, unknown keys with a suggestion).
    """
    base = Path(".") if base is None else base
    top = Table(data, "", source)
    name = top.string("name", Path(source).stem if source != "<scene>" else "scene")
    if not top.has("model"):
        raise top.fail("model", "missing: a scene needs a [model] table")
    mr = top.table("model")
    model = _model(mr, base)
    mr.finish(KNOWN["model"])

    loads, gravity = _loads(top, source)
    damping = _damping(top)
    motion = _motion(top)
    end, step = _time(top)
    output = _output(top, motion)
    effects = _effects(top)
    top.finish(KNOWN[""])
    return Scene(name=name, model=model, loads=loads, gravity=gravity, damping=damping,
                 motion=motion, end=end, step=step, output=output, effects=effects,
                 source=source)


def _loads(top: Table, source: str) -> tuple[tuple[PointLoad, ...], tuple[float, ...] | None]:
    """``[[loads]]``: the point loads and the gravity vector (at most one)."""
    loads: list[PointLoad] = []
    gravity = None
    raw_loads = top.raw("loads", [])
    if not isinstance(raw_loads, list):
        raise top.fail("loads", "expected an array of tables [[loads]]")
    for i, item in enumerate(raw_loads):
        lr = Table(item, f"loads[{i}]", source)
        kind = lr.string("kind", "force", ("force", "gravity"))
        if kind == "gravity":
            if gravity is not None:
                raise lr.fail("kind", "gravity is given twice")
            if not lr.has("acceleration"):
                raise lr.fail("acceleration", "missing: gravity needs its acceleration vector")
            gravity = lr.vector("acceleration", unit="acceleration")
        else:
            at = lr.string("at")
            if at is None:
                raise lr.fail("at", "missing: an interface name or an output point")
            if not lr.has("force"):
                raise lr.fail("force", "missing: the force vector [N]")
            force = lr.vector("force", unit="force")
            moment = lr.vector("moment", (1, 3), unit="moment") if lr.has("moment") else None
            loads.append(PointLoad(at=at, force=force, moment=moment, profile=_profile(lr)))
        lr.finish(KNOWN["loads"])
    return tuple(loads), gravity


def _damping(top: Table) -> Damping:
    """``[damping]``: a modal ratio or Rayleigh's (α, β), not both."""
    dr = top.table("damping")
    if dr.has("modal_ratio") and dr.has("rayleigh"):
        raise dr.fail("rayleigh", "give modal_ratio or rayleigh, not both")
    ratio = dr.number("modal_ratio", nonnegative=True) if dr.has("modal_ratio") else None
    if ratio is not None and ratio >= 1.0:
        raise dr.fail("modal_ratio", f"must be below 1 (critical damping), got {ratio!r}")
    rayleigh = dr.vector("rayleigh", (2,), unit=("inverse time", "time")) \
        if dr.has("rayleigh") else None
    if rayleigh is not None and min(rayleigh) < 0:
        raise dr.fail("rayleigh", f"α and β must not be negative, got {list(rayleigh)}")
    dr.finish(KNOWN["damping"])
    return Damping(ratio, rayleigh)


def _motion(top: Table) -> Motion:
    """``[motion]``: fixed, rotation about a joint, or base acceleration."""
    mo = top.table("motion")
    kind = mo.string("kind", "fixed", MOTIONS)
    if kind == "rotation":
        joint = mo.string("joint")
        if joint is None:
            raise mo.fail("joint", "missing: the interface node the axis passes through")
        axis = mo.vector("axis", (3,), [0.0, 0.0, 1.0])
        norm = math.sqrt(sum(a * a for a in axis))
        if norm == 0.0:
            raise mo.fail("axis", "must not be the zero vector")
        rk = mo.string("rate_profile", "constant", RATE_KINDS)
        if not mo.has("rate") and rk != "table":
            raise mo.fail("rate", "missing: the rotation rate [rad/s]")
        if rk in ("constant", "table") and mo.has("ramp_time"):
            raise mo.fail("ramp_time", f"a {rk} rate profile has no ramp; use rate_profile "
                          "= \"ramp\" or \"spin-up\" with it, or remove ramp_time")
        if rk == "table":
            rate = RateProfile("table", table=mo.pairs("rate_table", ("time", "rate")))
        else:
            ramp = mo.number("ramp_time", positive=True, unit="time") \
                if rk in ("ramp", "spin-up") else 0.0
            if rk in ("ramp", "spin-up") and ramp is None:
                raise mo.fail("ramp_time", f"missing: a {rk} rate profile needs ramp_time")
            rate = RateProfile(rk, rate=mo.number("rate", unit="rate"), ramp_time=ramp or 0.0)
        motion = Motion("rotation", joint=joint, axis=tuple(a / norm for a in axis), rate=rate)
    elif kind == "base-acceleration":
        if not mo.has("acceleration"):
            raise mo.fail("acceleration", "missing: the frame acceleration [m/s²]")
        acc = mo.vector("acceleration", unit="acceleration")
        motion = Motion("base-acceleration", acceleration=acc, profile=_profile(mo))
    else:
        motion = Motion("fixed")
    mo.finish(KNOWN["motion"])
    return motion


def _time(top: Table) -> tuple[float, float]:
    """``[time]``: end and step [s], a whole number of steps within the budget."""
    tr = top.table("time")
    if not tr.has("end") or not tr.has("step"):
        raise tr.fail("end" if not tr.has("end") else "step", "missing: [time] needs end and step")
    end = tr.number("end", positive=True, unit="time")
    step = tr.number("step", positive=True, unit="time")
    if step > end:
        raise tr.fail("step", f"{step} s is longer than time.end = {end} s")
    from fxcb import budget

    try:
        budget.check_steps(end, step)
    except ValueError as exc:
        raise tr.fail("step", str(exc).partition(": ")[2]) from None
    n = end / step
    if abs(n - round(n)) > 1e-6 * max(n, 1.0):
        raise tr.fail("step", f"time.end = {end} s is not a whole number of steps of {step} s")
    tr.finish(KNOWN["time"])
    return end, step


def _output(top: Table, motion: Motion) -> Output:
    """``[output]``: points, quantities (registry names), every, groups."""
    orr = top.table("output")
    pts = orr.raw("points", [])
    if not isinstance(pts, list) or not all(isinstance(p, str) for p in pts):
        raise orr.fail("points", f"expected a list of location names, got {pts!r}")
    qs = orr.raw("quantities", ["displacement"])
    if not isinstance(qs, list) or not qs:
        raise orr.fail("quantities", f"expected a list from {', '.join(QUANTITIES)}")
    for q in qs:
        if q not in QUANTITIES:
            raise orr.fail("quantities", f"{q!r} is not one of {', '.join(QUANTITIES)}")
    if "interface_forces" in qs and motion.kind == "rotation":   # before any integration
        raise orr.fail("quantities", "interface_forces are computed for fixed or translating "
                                     "frames only (motion.kind = rotation)")
    every = orr.integer("every", 1, minimum=1)
    if any(q in ("displacement", "velocity") for q in qs) and not pts:
        raise orr.fail("points", "displacement/velocity outputs need at least one point")
    groups = orr.raw("groups", [])
    if not isinstance(groups, list) or not all(isinstance(g, str) and g for g in groups):
        raise orr.fail("groups", f"expected a list of surface-group or zone names, "
                                f"got {groups!r}")
    if len(set(groups)) != len(groups):
        raise orr.fail("groups", "a group is named twice")
    if groups and "stress" not in qs:
        raise orr.fail("groups", 'the maximum stress over a group needs "stress" in '
                                 "output.quantities")
    orr.finish(KNOWN["output"])
    return Output(tuple(pts), tuple(qs), every, tuple(groups))


def _effects(top: Table) -> Effects:
    """``[effects]``: the switches of the registry's terms and the integrator."""
    er = top.table("effects")
    switches = []
    for k in EFFECT_SWITCHES:
        if er.has(k):
            v = er.raw(k)
            if v == "auto":
                v = None
            elif not isinstance(v, bool):
                raise er.fail(k, f"expected true, false or \"auto\", got {v!r}")
            switches.append((k, v))
    integrator = er.string("integrator", "auto", INTEGRATORS)
    er.finish(KNOWN["effects"])
    return Effects(tuple(switches), integrator)


def load(path: str | Path) -> Scene:
    """Read and validate a scene file (model paths relative to its directory)."""
    p = Path(path)
    return parse(read_toml(p, "scene"), source=str(p), base=p.parent)
