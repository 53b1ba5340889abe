"""Static load cases: ``[[load_cases]]`` of a component spec (or of a load-case file)
for ``fxcb static``.

Each case (values in the spec's unit system)::

    [[load_cases]]
    name = "pull"                       # unique, letters, digits, _ and -
    gravity = [0.0, -9.81, 0.0]         # body force per unit mass [length/time²]
    acceleration = [0.0, 0.0, 0.0]      # the body's acceleration a: load −ρ a
    [load_cases.rotation]               # the body spins: centrifugal load ρ B (x − c)
    omega = [0.0, 0.0, 300.0]           # angular velocity [rad/s] (2D: about z only)
    centre = [0.0, 0.0, 0.0]            # a point of the axis [length] (default 0)
    [[load_cases.forces]]               # a force and a moment at an interface node
    interface = "small"
    force = [1000.0, 0.0, 0.0]          # [force], gdim components
    moment = [0.0, 0.0, 5.0]            # [force·length], 3 components (2D: 1, about z)
    [[load_cases.surfaces]]             # a uniform load on a face group
    group = "top"                       # a facet physical group of the mesh
    pressure = 1e6                      # [force/area], positive into the body
    traction = [0.0, 0.0, 1e5]          # [force/area] (pressure and/or traction)

Every key is checked here, before anything is meshed, except what only the mesh knows
(a ``file`` geometry's dimension, the face groups): those are checked when the load
vector is built, with the same one-line message naming the key.
"""
from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from fxcb.tomlread import SpecError, Table, error, suggest

__all__ = ["CASE_KEYS", "InterfaceLoad", "LoadCase", "Rotation", "SurfaceLoad", "parse_cases"]

CASE_KEYS = ("name", "gravity", "acceleration", "rotation", "forces", "surfaces")
CASE_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]*$")


@dataclass(frozen=True)
class InterfaceLoad:
    """A force (gdim,) and a moment (3 in 3D, 1 in 2D) on an interface node; ``key``
    is its spec path for messages.
    """

    interface: str
    force: tuple[float, ...]
    moment: tuple[float, ...]
    key: str


@dataclass(frozen=True)
class SurfaceLoad:
    """A uniform pressure (positive into the body) and/or traction on a face group."""

    group: str
    pressure: float | None
    traction: tuple[float, ...] | None
    key: str


@dataclass(frozen=True)
class Rotation:
    """Spin ω (3,) [rad/s] about the axis through ``centre`` (gdim,) [length]."""

    omega: tuple[float, float, float]
    centre: tuple[float, ...] | None
    key: str


@dataclass(frozen=True)
class LoadCase:
    """One static load case: the sum of its loads."""

    name: str
    gravity: tuple[float, ...] | None = None
    acceleration: tuple[float, ...] | None = None
    rotation: Rotation | None = None
    forces: tuple[InterfaceLoad, ...] = ()
    surfaces: tuple[SurfaceLoad, ...] = ()
    key: str = "load_cases[0]"

    @property
    def empty(self) -> bool:
        """Whether the case has no load at all."""
        return (self.gravity is None and self.acceleration is None and self.rotation is None
                and not self.forces and not self.surfaces)


def _sizes(gdim: int | None, full: bool = False) -> tuple[int, ...]:
    if gdim is None:
        return (2, 3)
    return (3,) if full else (gdim,)


def _tables(value: Any, key: str, source: str) -> list[Any]:
    if value is None:
        return []
    if not isinstance(value, list):
        raise error(key, f"expected an array of tables ([[{key.split('[')[0]}]]), got "
                         f"{type(value).__name__}", source)
    return value


def parse_cases(data: Any, interfaces: Sequence[str], gdim: int | None,
                source: str = "<spec>", key: str = "load_cases") -> tuple[LoadCase, ...]:
    """Validate the ``[[load_cases]]`` array.

    Args:
        data: the array as read from TOML (a list of tables).
        interfaces: the spec's interface names.
        gdim: the body's dimension, None when not known before meshing.
        source: the file, for messages.
        key: the array's key (``load_cases``).

    Returns:
        The cases, in file order (at least one).

    Raises:
        SpecError: one line naming the key (``load_cases[1].forces[0].interface: …``).
    """
    cases = _tables(data, key, source)
    if not cases:
        raise error(key, "no load case: give at least one [[load_cases]] table", source)
    out: list[LoadCase] = []
    seen: set[str] = set()
    for i, raw in enumerate(cases):
        path = f"{key}[{i}]"
        tbl = Table(raw, path, source)
        name = tbl.string("name")
        if name is None:
            raise tbl.fail("name", "required: a name for the case")
        if not CASE_NAME.match(name):
            raise tbl.fail("name", f"{name!r}: use letters, digits, '_' and '-'")
        if name in seen:
            raise tbl.fail("name", f"{name!r} names two load cases")
        seen.add(name)
        gravity = tbl.vector("gravity", _sizes(gdim))
        accel = tbl.vector("acceleration", _sizes(gdim))
        rotation = None
        if tbl.has("rotation"):
            rt = tbl.table("rotation")
            omega = rt.vector("omega", (3,))
            if omega is None:
                raise rt.fail("omega", "required: the angular velocity [rad/s], 3 components")
            if gdim == 2 and (omega[0] != 0.0 or omega[1] != 0.0):
                raise rt.fail("omega", "a 2D (in-plane) body can only rotate about z")
            rotation = Rotation(omega, rt.vector("centre", _sizes(gdim)), rt.key("omega"))
            rt.finish()
        forces = []
        for j, fraw in enumerate(_tables(tbl.raw("forces"), f"{path}.forces", source)):
            ft = Table(fraw, f"{path}.forces[{j}]", source)
            iface = ft.string("interface")
            if iface is None:
                raise ft.fail("interface", "required: the interface node the load acts on")
            if iface not in interfaces:
                raise ft.fail("interface", f"no interface {iface!r}" + suggest(iface, interfaces))
            force = ft.vector("force", _sizes(gdim))
            moment = ft.vector("moment", (1, 3) if gdim is None else (1,) if gdim == 2 else (3,))
            if force is None and moment is None:
                raise ft.fail("force", "give a force and/or a moment")
            ft.finish()
            forces.append(InterfaceLoad(iface, force or (), moment or (), ft.path))
        surfaces = []
        for j, sraw in enumerate(_tables(tbl.raw("surfaces"), f"{path}.surfaces", source)):
            st = Table(sraw, f"{path}.surfaces[{j}]", source)
            group = st.string("group")
            if group is None:
                raise st.fail("group", "required: the face group (a physical group name)")
            pressure = st.number("pressure")
            traction = st.vector("traction", _sizes(gdim))
            if pressure is None and traction is None:
                raise st.fail("pressure", "give a pressure and/or a traction")
            st.finish()
            surfaces.append(SurfaceLoad(group, pressure, traction, st.path))
        tbl.finish()
        case = LoadCase(name, gravity, accel, rotation, tuple(forces), tuple(surfaces), path)
        if case.empty:
            raise error(path, f"load case {name!r} has no load (give gravity, acceleration, "
                              "rotation, forces or surfaces)", source)
        out.append(case)
    return tuple(out)


def case_records(cases: Sequence[LoadCase]) -> list[dict[str, Any]]:
    """The ``[[load_cases]]`` array of ``cases`` as plain tables (absent loads left
    out): ``parse_cases(case_records(c), ...) == c`` for cases read at ``load_cases``.
    """
    out: list[dict[str, Any]] = []
    for c in cases:
        rec: dict[str, Any] = {"name": c.name}
        if c.gravity is not None:
            rec["gravity"] = list(c.gravity)
        if c.acceleration is not None:
            rec["acceleration"] = list(c.acceleration)
        if c.rotation is not None:
            rot: dict[str, Any] = {"omega": list(c.rotation.omega)}
            if c.rotation.centre is not None:
                rot["centre"] = list(c.rotation.centre)
            rec["rotation"] = rot
        if c.forces:
            rec["forces"] = [{"interface": f.interface,
                              **({"force": list(f.force)} if f.force else {}),
                              **({"moment": list(f.moment)} if f.moment else {})}
                             for f in c.forces]
        if c.surfaces:
            rec["surfaces"] = [{"group": s.group,
                                **({"pressure": s.pressure} if s.pressure is not None else {}),
                                **({"traction": list(s.traction)}
                                   if s.traction is not None else {})}
                               for s in c.surfaces]
        out.append(rec)
    return out


def check_dimension(case: LoadCase, gdim: int, source: str = "<spec>") -> None:
    """Check the vector sizes of ``case`` against the body's dimension (for a ``file``
    geometry, once the mesh is read): SpecError naming the key.
    """
    for name in ("gravity", "acceleration"):
        v = getattr(case, name)
        if v is not None and len(v) != gdim:
            raise error(f"{case.key}.{name}", f"expected {gdim} components for a {gdim}D body, "
                                              f"got {len(v)}", source)
    if case.rotation is not None:
        c = case.rotation.centre
        if c is not None and len(c) != gdim:
            raise error(f"{case.key}.rotation.centre", f"expected {gdim} components, got {len(c)}",
                        source)
        if gdim == 2 and any(case.rotation.omega[:2]):
            raise error(case.rotation.key, "a 2D (in-plane) body can only rotate about z", source)
    for f in case.forces:
        if f.force and len(f.force) != gdim:
            raise error(f"{f.key}.force", f"expected {gdim} components, got {len(f.force)}",
                        source)
        want = 1 if gdim == 2 else 3
        if f.moment and len(f.moment) != want:
            raise error(f"{f.key}.moment", f"expected {want} component{'s' * (want > 1)}, got "
                                           f"{len(f.moment)}", source)
    for s in case.surfaces:
        if s.traction is not None and len(s.traction) != gdim:
            raise error(f"{s.key}.traction", f"expected {gdim} components, got "
                                             f"{len(s.traction)}", source)


def cases_of(data: Mapping[str, Any], interfaces: Sequence[str], gdim: int | None,
             source: str) -> tuple[LoadCase, ...]:
    """The load cases of a TOML document (its top-level ``load_cases``); SpecError
    naming ``load_cases`` when there is none.
    """
    if "load_cases" not in data:
        raise SpecError("load_cases: no [[load_cases]] table" +
                        (f" [{source}]" if not source.startswith("<") else ""),
                        key="load_cases", source=source)
    return parse_cases(data["load_cases"], interfaces, gdim, source)
