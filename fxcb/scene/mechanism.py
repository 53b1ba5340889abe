"""A mechanism on any part: a flexible slider-crank or pendulum in Exudyn from a reduced model.

Any reduced-model file with two interfaces becomes the connecting rod of a slider-crank:
the ``crank`` interface follows a crank pin of radius r about the global z axis, the
``piston`` interface carries a point mass m_p sliding on the global x axis.  The rod's
length l is the distance of the two interface positions and its axis
u = (x_crank − x_piston) / l; the crank axis is the body direction ``axis`` (default z)
made orthogonal to u.  The rod is placed with u along −x̂ and the piston end at
(r + l, 0, 0) (top dead centre, θ = 0).  The crank speed ramps smoothly (quintic
velocity profile) to ω = 2π rpm / 60 in ``ramp`` seconds, then runs ``revolutions``
turns at constant speed, with stiffness-proportional damping ζ at the first frequency.

:func:`simulate` runs it in Exudyn (the model exported with
:func:`fxcb.modelio.exudyn.export` into a temporary directory) and reports progress on
stderr; :func:`history_csv` writes the modal history in the CSV format of
``fxcb fatigue``; :func:`shank_check` compares the mid-shank axial stress with
N / A and N / A ∓ M c / I, A and I integrated over the part's own mesh
(:func:`mesh_section`).

References of the checks (closed forms, rigid slider-crank):

* piston-pin force at top dead centre: F = m_p r ω² (1 + r/l);
* piston position: x_p = r cos θ + √(l² − r² sin² θ).

The physical pendulum (:class:`Pendulum`, :func:`simulate_pendulum`,
:func:`pendulum_checks`): any model file hinged at one interface about the body's z
axis under gravity along −y, released at rest from θ₀; its references are the rigid
pendulum of the model's own invariants (m, centre of mass, inertia about the pivot):
T₀ = 2π √(I_O / (m g d)), T = 4 √(I_O / (m g d)) K(sin²(θ₀/2)) and the pivot reaction
m g + m ω² d at the bottom.  :func:`history_window` chooses the samples that go into
the fatigue history (whole revolutions after the ramp by default).
"""
from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO, cast

import numpy as np

from fxcb import scratch
from fxcb.arrays import FloatArray, IndexArray
from fxcb.modelio.body import FlexibleBody

__all__ = ["Pendulum", "PendulumRigid", "PendulumRun", "SliderCrank", "SliderCrankRun",
           "bottom_crossings", "crank_angle", "cut_loads", "history_csv", "history_window",
           "pendulum_checks", "pendulum_rigid", "simulate_pendulum",
           "mesh_section", "rigid_kinematics", "rigid_piston", "rod_frame", "shank_check",
           "simulate", "tdc_indices"]


@dataclass(frozen=True)
class SliderCrank:
    """A slider-crank set-up around a reduced model.

    Attributes:
        crank: the interface on the crank pin (big end).
        piston: the interface on the piston pin (small end).
        radius: crank radius r [length], 0 < r < l.
        rpm: the crank speed after the ramp [1/min].
        piston_mass: m_p [mass].
        step: the time step [s].
        revolutions: turns at constant speed after the ramp (> 0).
        ramp: the duration of the smooth start [s] (≥ 0).
        damping_ratio: stiffness-proportional damping ζ at the first frequency.
        stiffness_factor: K̄ × this factor (1e4: the rigid limit).
        axis: the crank axis in the body frame (made orthogonal to the rod axis).
    """

    crank: str
    piston: str
    radius: float
    rpm: float
    piston_mass: float
    step: float = 2e-4
    revolutions: float = 2.0
    ramp: float = 0.04
    damping_ratio: float = 0.02
    stiffness_factor: float = 1.0
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)

    @property
    def omega(self) -> float:
        """ω = 2π rpm / 60 [rad/s]."""
        return self.rpm * 2 * math.pi / 60

    @property
    def end_time(self) -> float:
        """Ramp + revolutions · 2π / ω [s]."""
        return self.ramp + self.revolutions * 2 * math.pi / self.omega


@dataclass(frozen=True)
class SliderCrankRun:
    """The sampled history of one run (n samples, r modal coordinates).

    Attributes:
        setup: the set-up that was run.
        length: the rod length l [length].
        t: (n,) time [s].
        theta: (n,) crank angle, unwrapped [rad].
        x_piston: (n,) piston position on x [length].
        force: (n, 3) force of the piston-pin joint [force].
        q: (n, r) the modal coordinates, the model's order.
        wall_s: the simulation's wall time [s].
    """

    setup: SliderCrank
    length: float
    t: FloatArray
    theta: FloatArray
    x_piston: FloatArray
    force: FloatArray
    q: FloatArray
    wall_s: float


def check_setup(body: FlexibleBody, setup: SliderCrank) -> float:
    """The rod length l after checking ``setup`` against ``body``.

    Raises:
        ValueError: naming the argument (``crank``, ``piston``, ``radius``, …) that is bad.
    """
    have = ", ".join(body.interface_names) or "none"
    for key in ("crank", "piston"):
        name = getattr(setup, key)
        if name not in body.interface_names:
            raise ValueError(f"{key}: {body.name} has no interface {name!r} (have {have})")
    if setup.crank == setup.piston:
        raise ValueError(f"piston: the same interface as crank ({setup.crank!r})")
    if body.node_coordinates.shape[1] != 3:
        raise ValueError(f"{body.name}: a slider-crank needs a 3D model")
    for key in ("radius", "rpm", "piston_mass", "step", "revolutions"):
        v = getattr(setup, key)
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{key}: must be a positive number (got {v!r})")
    if not (math.isfinite(setup.ramp) and setup.ramp >= 0):
        raise ValueError(f"ramp: must be ≥ 0 (got {setup.ramp!r})")
    if not (math.isfinite(setup.damping_ratio) and setup.damping_ratio >= 0):
        raise ValueError(f"damping_ratio: must be ≥ 0 (got {setup.damping_ratio!r})")
    length = float(np.linalg.norm(_position(body, setup.crank) - _position(body, setup.piston)))
    if not setup.radius < length:
        raise ValueError(f"radius: {setup.radius:g} must be below the rod length {length:g} "
                         f"(the distance of {setup.crank} and {setup.piston})")
    frame = rod_frame(body, setup)
    if frame is None:
        raise ValueError(f"axis: {setup.axis} is parallel to the rod axis")
    if setup.step > setup.end_time / 4:
        raise ValueError(f"step: {setup.step:g} s leaves fewer than 4 steps in "
                         f"{setup.end_time:g} s")
    return length


def _position(body: FlexibleBody, name: str) -> FloatArray:
    return np.asarray(body.interface_positions[body.interface_names.index(name)], float)


def rod_frame(body: FlexibleBody, setup: SliderCrank) -> FloatArray | None:
    """(3, 3) rows e₁, e₂, e₃ in the body frame: e₁ = u from piston to crank, e₃ the
    crank axis orthogonal to u, e₂ = e₃ × e₁ (the rod's transverse direction in the
    plane of motion); None when ``axis`` is parallel to u.
    """
    u = _position(body, setup.crank) - _position(body, setup.piston)
    u = u / np.linalg.norm(u)
    a = np.asarray(setup.axis, float)
    e3 = a - (a @ u) * u
    if not np.linalg.norm(e3) > 1e-9 * max(float(np.linalg.norm(a)), 1e-300):
        return None
    e3 /= np.linalg.norm(e3)
    return np.array([u, np.cross(e3, u), e3])


def crank_angle(t: float, omega: float, ramp: float) -> tuple[float, float]:
    """(θ, θ̇) of the smooth start: θ̇ = ω s(t/T), s(τ) = 10τ³ − 15τ⁴ + 6τ⁵, θ(0) = 0."""
    if t >= ramp:
        return omega * (t - ramp / 2), omega
    tau = t / ramp
    return (omega * ramp * (2.5 * tau**4 - 3 * tau**5 + tau**6),
            omega * (10 * tau**3 - 15 * tau**4 + 6 * tau**5))


def _progress(stream: TextIO | None, total: float) -> Callable[[float], None]:
    """A callback t → a line on ``stream`` at each 10 % of ``total`` simulated seconds."""
    t0 = time.perf_counter()
    state = {"next": 0.1}

    def report(t: float) -> None:
        if stream is None:
            return
        frac = t / total if total > 0 else 1.0
        if frac + 1e-9 >= state["next"]:
            while state["next"] <= frac + 1e-9:
                state["next"] += 0.1
            print(f"mechanism: {min(frac, 1.0):4.0%} (t = {t:.4g} of {total:.4g} s, "
                  f"{time.perf_counter() - t0:.0f} s wall)", file=stream, flush=True)

    return report


def simulate(body: FlexibleBody, setup: SliderCrank,
             progress: TextIO | None = sys.stderr) -> SliderCrankRun:
    """Run the slider-crank of ``setup`` on ``body`` in Exudyn.

    Not split: the Exudyn system is built in one scope: its user functions close over
    the items created before them.

    The crank interface is a GenericJoint to ground whose offset is the prescribed pin
    motion r (cos θ − 1, sin θ), rotation free about z; the piston interface is joined
    (x, y) to a point mass held in y and z.  Generalized-α (ρ∞ = 0.8), modified Newton.

    Args:
        body: a 3D reduced model with the two interfaces.
        setup: the mechanism.
        progress: where a line goes at each 10 % of the simulated time (None: silent).

    Returns:
        The history, sampled at each step.

    Raises:
        ValueError: a bad set-up (naming the argument) or Exudyn is not installed.
        fxcb.errors.NumericalFailure: Exudyn's solver did not converge.
    """
    from fxcb.errors import NumericalFailure
    from fxcb.modelio.exudyn import export, interface_weights

    length = check_setup(body, setup)
    try:
        import importlib

        exu: Any = importlib.import_module("exudyn")
        fem: Any = importlib.import_module("exudyn.FEM")
        ii: Any = importlib.import_module("exudyn.itemInterface")
    except ImportError as exc:
        raise ValueError(f"exudyn is not installed ({exc}); pip install exudyn") from None

    r, omega, ramp = setup.radius, setup.omega, setup.ramp
    frame = rod_frame(body, setup)
    assert frame is not None                         # check_setup refused it
    # global = R body: e₁ → −x̂, e₂ → −ŷ, e₃ → ẑ
    rot = np.diag([-1.0, -1.0, 1.0]) @ frame
    small0 = np.array([r + length, 0.0, 0.0])
    with scratch.directory("fxcb-mechanism-") as tmp:
        h5, _js = export(body, Path(tmp), stem="rod")
        cms = fem.ObjectFFRFreducedOrderInterface()
        cms.LoadFromFile(str(h5))
    if setup.stiffness_factor != 1.0:
        cms.stiffnessMatrixReduced = cms.stiffnessMatrixReduced * setup.stiffness_factor
    f1 = float(body.frequencies_hz[0]) * math.sqrt(setup.stiffness_factor)
    beta = 2 * setup.damping_ratio / (2 * math.pi * f1) if f1 > 0 else 0.0
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    origin = small0 - rot @ _position(body, setup.piston)
    ffrf = cms.AddObjectFFRFreducedOrder(mbs, positionRef=origin.tolist(),
                                         rotationMatrixRef=rot.tolist(),
                                         stiffnessProportionalDamping=beta)["oFFRFreducedOrder"]
    ground = mbs.AddObject(ii.ObjectGround(referencePosition=[0, 0, 0]))
    big_nodes, big_w = interface_weights(body, setup.crank)
    m_big = mbs.AddMarker(ii.MarkerSuperElementRigid(
        bodyNumber=ffrf, offset=[0, 0, 0], meshNodeNumbers=np.asarray(big_nodes),
        weightingFactors=np.asarray(big_w)))
    m_pin = mbs.AddMarker(ii.MarkerBodyRigid(bodyNumber=ground, localPosition=[r, 0.0, 0.0]))

    def pin_offset(mbs_: Any, t: float, item: Any, offset: Any) -> list[float]:
        th, _ = crank_angle(t, omega, ramp)
        return [r * (math.cos(th) - 1), r * math.sin(th), 0, 0, 0, 0]

    def pin_offset_t(mbs_: Any, t: float, item: Any, offset: Any) -> list[float]:
        th, w = crank_angle(t, omega, ramp)
        return [-r * math.sin(th) * w, r * math.cos(th) * w, 0, 0, 0, 0]

    # the joint frames: the ground's and the body's, free about global z; when the
    # body's z is not the crank axis, the body's is turned back by Rᵀ (the identity at
    # the start)
    turn = {} if np.allclose(frame[2], [0, 0, 1]) else {"rotationMarker1": rot.T.tolist()}
    mbs.AddObject(ii.GenericJoint(markerNumbers=[m_pin, m_big], constrainedAxes=[1, 1, 1, 1, 1, 0],
                               **turn,
                               offsetUserFunction=pin_offset, offsetUserFunction_t=pin_offset_t,
                               visualization=ii.VGenericJoint(show=False)))
    small_nodes, small_w = interface_weights(body, setup.piston)
    m_small = mbs.AddMarker(ii.MarkerSuperElementPosition(
        bodyNumber=ffrf, meshNodeNumbers=np.asarray(small_nodes),
        weightingFactors=np.asarray(small_w)))
    piston = mbs.CreateMassPoint(referencePosition=small0.tolist(),
                                 physicsMass=setup.piston_mass, show=False)
    n_piston = mbs.GetObject(piston)["nodeNumber"]
    m_piston = mbs.AddMarker(ii.MarkerNodePosition(nodeNumber=n_piston))
    # x, y only: z follows from the crank joint (the planar mechanism is otherwise
    # over-constrained)
    pin_joint = mbs.AddObject(ii.SphericalJoint(markerNumbers=[m_piston, m_small],
                                             constrainedAxes=[1, 1, 0],
                                             visualization=ii.VSphericalJoint(show=False)))
    n_ground = mbs.AddNode(ii.NodePointGround(referenceCoordinates=[0, 0, 0]))
    for coord in (1, 2):                             # the piston slides along x
        mg = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=n_ground, coordinate=0))
        mp = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=n_piston, coordinate=coord))
        mbs.AddObject(ii.ObjectConnectorCoordinate(markerNumbers=[mg, mp]))
    n_modal = mbs.GetObject(ffrf)["nodeNumbers"][1]
    rows: dict[str, list[Any]] = {"t": [], "theta": [], "x": [], "force": [], "q": []}
    end = setup.end_time
    tick = _progress(progress, end)

    def record(mbs_: Any, t: float) -> bool:
        # the crank angle of the recorded state itself (the big-end node about the
        # crank axis); the prescribed θ(t) is one step ahead of a pre-step state
        pin = mbs_.GetMarkerOutput(m_big, exu.OutputVariableType.Position)
        rows["t"].append(t)
        rows["theta"].append(math.atan2(pin[1], pin[0]))
        rows["x"].append(mbs_.GetNodeOutput(n_piston, exu.OutputVariableType.Position)[0])
        rows["force"].append(list(mbs_.GetObjectOutput(pin_joint, exu.OutputVariableType.Force)))
        rows["q"].append(list(mbs_.GetNodeOutput(n_modal, exu.OutputVariableType.Coordinates)))
        tick(t)
        return True

    mbs.SetPreStepUserFunction(record)
    mbs.Assemble()
    settings = exu.SimulationSettings()
    settings.timeIntegration.numberOfSteps = int(round(end / setup.step))
    settings.timeIntegration.endTime = end
    settings.timeIntegration.verboseMode = 0
    settings.timeIntegration.generalizedAlpha.spectralRadius = 0.8
    settings.timeIntegration.newton.useModifiedNewton = True
    settings.solutionSettings.writeSolutionToFile = False
    t0 = time.perf_counter()
    ok = mbs.SolveDynamic(settings)
    wall = time.perf_counter() - t0
    if not ok:
        raise NumericalFailure(f"mechanism: Exudyn's dynamic solver did not converge at "
                               f"{setup.rpm:g} rpm")
    q = np.asarray(rows["q"], float)
    if not np.all(np.isfinite(q)):
        raise NumericalFailure("mechanism: Exudyn's modal coordinates are not finite")
    if progress is not None:
        print(f"mechanism: done, {len(rows['t'])} steps in {wall:.1f} s", file=progress,
              flush=True)
    return SliderCrankRun(setup=setup, length=length, t=np.asarray(rows["t"], float),
                          theta=np.unwrap(np.asarray(rows["theta"], float)),
                          x_piston=np.asarray(rows["x"], float),
                          force=np.asarray(rows["force"], float), q=q, wall_s=wall)


def history_csv(run: SliderCrankRun | PendulumRun, keep: IndexArray | None = None) -> str:
    """The modal history in ``fxcb fatigue``'s CSV format: a header line
    ``time,q_1,…,q_r``, then one row per sample (time [s], the r coordinates in the
    model's order, 17 significant digits); only the samples ``keep`` (default all,
    see :func:`history_window`), times as simulated.
    """
    r = run.q.shape[1]
    sel = np.arange(run.t.size) if keep is None else keep
    lines = ["time," + ",".join(f"q_{j + 1}" for j in range(r))]
    lines += [",".join(f"{v:.17g}" for v in (t, *row)) for t, row in zip(run.t[sel], run.q[sel],
                                                                          strict=True)]
    return "\n".join(lines) + "\n"


def tdc_indices(run: SliderCrankRun) -> IndexArray:
    """Samples nearest each top dead centre θ = 2πk after the ramp (the initial state,
    t = 0, at rest, is never one), as indices into ``run``; (0,) when there is none.
    """
    th, t = run.theta, run.t
    late = np.flatnonzero((t >= run.setup.ramp) & (t > t[0]))
    if late.size == 0:
        return np.zeros(0, dtype=int)
    ks = np.arange(int(np.ceil(th[late[0]] / (2 * np.pi))), int(th[-1] // (2 * np.pi)) + 1)
    return np.array([late[int(np.argmin(np.abs(th[late] - 2 * np.pi * k)))] for k in ks],
                    dtype=int)


def tdc_force_reference(setup: SliderCrank, length: float) -> float:
    """F = m_p r ω² (1 + r/l) [force]: the piston-pin force of the rigid slider-crank at
    top dead centre (the rod's own mass loads the crank pin, not the piston pin).
    """
    return setup.piston_mass * setup.radius * setup.omega**2 * (1 + setup.radius / length)


def rigid_piston(theta: FloatArray, radius: float, length: float) -> FloatArray:
    """Piston position of the rigid slider-crank, x_p = r cos θ + √(l² − r² sin² θ)."""
    return cast(FloatArray, radius * np.cos(theta) + np.sqrt(length**2 - (radius * np.sin(theta)) ** 2))


def piston_error(run: SliderCrankRun) -> float:
    """Max |x_p − x_p,rigid(θ)| after the ramp [length]."""
    late = run.t >= run.setup.ramp
    return float(np.max(np.abs(run.x_piston[late]
                               - rigid_piston(run.theta[late], run.setup.radius, run.length))))


def rigid_kinematics(theta: FloatArray, omega: float, radius: float, length: float
                     ) -> dict[str, FloatArray]:
    """The rigid slider-crank at constant ω, per crank angle θ (n,), with the rod's
    frame e_x from the small end S to the crank pin B, e_y = e_z × e_x.

    The kinematics::

        x_S = r c + l D,  D = √(1 − λ² s²),  λ = r / l,  c, s = cos θ, sin θ,
        ẋ_S = ω x',  ẍ_S = ω² x'',  x' = −r s − r λ s c / D,
        x'' = −r c − r λ ((c² − s²) / D + λ² s² c² / D³),

    the rod's angular velocity φ̇ = (v_B − v_S)·e_y / l and acceleration
    φ̈ = (a_B − a_S)·e_y / l, with v_B = r ω (−s, c), a_B = −r ω² (c, s).

    Returns:
        'a_s' (n, 2) a_S in the rod's frame [m/s²], 'a_s_global' (n, 2), 'x_s' (n,) [m],
        'phi_t' (n,) [rad/s], 'phi_tt' (n,) [rad/s²], 'e_x', 'e_y' (n, 2) global.
    """
    r, lam = radius, radius / length
    c, s = np.cos(theta), np.sin(theta)
    d = np.sqrt(1 - lam**2 * s**2)
    x_s = r * c + length * d
    x1 = -r * s - r * lam * s * c / d
    x2 = -r * c - r * lam * ((c**2 - s**2) / d + lam**2 * s**2 * c**2 / d**3)
    e_x = np.column_stack([r * c - x_s, r * s]) / length
    e_y = np.column_stack([-e_x[:, 1], e_x[:, 0]])
    v_rel = np.column_stack([-r * omega * s - omega * x1, r * omega * c])
    a_s = np.column_stack([omega**2 * x2, np.zeros_like(x2)])
    a_rel = np.column_stack([-r * omega**2 * c, -r * omega**2 * s]) - a_s
    return {"x_s": x_s, "e_x": e_x, "e_y": e_y, "a_s_global": a_s,
            "phi_t": np.einsum("ij,ij->i", v_rel, e_y) / length,
            "phi_tt": np.einsum("ij,ij->i", a_rel, e_y) / length,
            "a_s": np.column_stack([np.einsum("ij,ij->i", a_s, e_x),
                                    np.einsum("ij,ij->i", a_s, e_y)])}


def _rod_coordinates(body: FlexibleBody, setup: SliderCrank) -> FloatArray:
    """(N, 3) node coordinates (ξ, η, ζ) in the rod frame, ξ from the piston end."""
    frame = rod_frame(body, setup)
    assert frame is not None
    return (body.node_coordinates - _position(body, setup.piston)) @ frame.T


def _tets(body: FlexibleBody) -> FloatArray:
    if body.cells is None or body.cells.ndim != 2 or body.cells.shape[1] < 4:
        raise ValueError(f"{body.name}: the model holds no tetrahedral cells for the "
                         "section check")
    return np.asarray(body.cells[:, :4])


def cut_loads(body: FlexibleBody, setup: SliderCrank, rho: float, theta: FloatArray,
              length: float, cut: float) -> tuple[FloatArray, FloatArray]:
    """Axial force N (tension +) and bending moment M (about e₃, on the piston-end part)
    at ξ = ``cut`` of the rod, per crank angle (d'Alembert, rigid kinematics of
    :func:`rigid_kinematics` at constant ω, rod frame, ξ from the piston end).

    The loads::

        a(ξ, η) = a_S + φ̈ (−η, ξ) − φ̇² (ξ, η),
        G_y = Σ_rod m_i [(ξ_i − l) a_y,i − η_i a_x,i] / l     (moments about B),
        G_x from the piston, G · x̂ = m_p ẍ_S (the slider's reaction is along ŷ),
        N = G_x + Σ_seg m_i a_x,i,    M = Σ_seg m_i [(ξ_i − c) a_y,i − η_i a_x,i] − c G_y,

    G the force of the rod on the piston, "seg" the tetrahedra with centroid ξ < c,
    each a point mass ρ V at its centroid (exact for the forces of a linear
    acceleration field; the moments miss each tetrahedron's own rotary inertia).

    Returns:
        (N (n,) [N], M (n,) [N m]); the beam stress is σ_ξξ = N / A − M η / I.
    """
    xyz = _rod_coordinates(body, setup)
    p = xyz[_tets(body)]
    vol = np.abs(np.einsum("ij,ij->i", p[:, 1] - p[:, 0],
                           np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 0]))) / 6
    xi, eta = p[:, :, 0].mean(axis=1), p[:, :, 1].mean(axis=1)
    m = rho * vol
    k = rigid_kinematics(theta, setup.omega, setup.radius, length)
    ax = k["a_s"][:, :1] - k["phi_tt"][:, None] * eta - k["phi_t"][:, None] ** 2 * xi
    ay = k["a_s"][:, 1:] + k["phi_tt"][:, None] * xi - k["phi_t"][:, None] ** 2 * eta
    g_y = ((xi - length) * ay - eta * ax) @ m / length
    g_x = (setup.piston_mass * k["a_s_global"][:, 0] - g_y * k["e_y"][:, 0]) / k["e_x"][:, 0]
    seg = xi < cut
    normal = g_x + ax[:, seg] @ m[seg]
    moment = ((xi[seg] - cut) * ay[:, seg] - eta[seg] * ax[:, seg]) @ m[seg] - cut * g_y
    return normal, moment


def mesh_section(xyz: FloatArray, tets: FloatArray, x: float) -> dict[str, float]:
    """The section of a tetrahedral mesh by the plane ξ = ``x``: area A, centroid ȳ and
    second moment I_z = ∫ (y − ȳ)² dA [length⁴] (bending in the x–y plane), and the y
    extent, integrated exactly over the polygons where the plane cuts each
    tetrahedron (a triangle or a convex quadrangle, fanned into triangles, with
    ∫_T y² dA = A_T (y₁² + y₂² + y₃² + y₁y₂ + y₂y₃ + y₃y₁) / 6).

    Straight-sided cells (``tets`` (m, 4) vertex rows of ``xyz`` (n, 3)) are cut
    exactly; a plane through a vertex layer would leave the faces lying in it to
    neither side, so the plane is moved off the vertices by 1e-9 of the mesh length.

    Raises:
        ValueError: the plane does not cut the mesh.
    """
    p = xyz[tets]                                        # (m, 4, 3)
    span = float(np.ptp(xyz[:, 0])) or 1.0
    while np.any(np.abs(p[:, :, 0] - x) < 1e-9 * span):
        x += 3e-9 * span
    d = p[:, :, 0] - x
    cut = p[(d.min(axis=1) < 0) & (d.max(axis=1) > 0)]
    dc = cut[:, :, 0] - x
    area = first = second = 0.0
    y_lo, y_hi = np.inf, -np.inf
    for q, dq in zip(cut, dc, strict=True):
        pts = [q[a] + dq[a] / (dq[a] - dq[b]) * (q[b] - q[a])
               for a, b in ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))
               if dq[a] * dq[b] < 0]
        yz = np.asarray(pts)[:, 1:]
        mid = yz.mean(axis=0)
        yz = yz[np.argsort(np.arctan2(yz[:, 1] - mid[1], yz[:, 0] - mid[0]))]
        y_lo, y_hi = min(y_lo, float(yz[:, 0].min())), max(y_hi, float(yz[:, 0].max()))
        for k in range(1, len(yz) - 1):
            t = yz[[0, k, k + 1]]
            a = 0.5 * abs((t[1, 0] - t[0, 0]) * (t[2, 1] - t[0, 1])
                          - (t[2, 0] - t[0, 0]) * (t[1, 1] - t[0, 1]))
            y = t[:, 0]
            area += a
            first += a * y.sum() / 3
            second += a * (y @ y + y[0] * y[1] + y[1] * y[2] + y[2] * y[0]) / 6
    if not area > 0:
        raise ValueError(f"the plane x = {x:g} does not cut the mesh")
    ybar = first / area
    return {"area": area, "centroid_y": ybar, "second_moment": second - area * ybar**2,
            "y_min": y_lo, "y_max": y_hi, "x": x}


def _axial_stress(body: FlexibleBody, q: FloatArray, nodes: IndexArray, u: FloatArray
                  ) -> FloatArray:
    """σ_uu = uᵀ σ u at ``nodes`` per sample, (n, len(nodes)) (Voigt xx yy zz yz xz xy)."""
    s = body.stress(q, nodes=nodes)
    out: FloatArray = (u[0] ** 2 * s[..., 0] + u[1] ** 2 * s[..., 1] + u[2] ** 2 * s[..., 2]
            + 2 * (u[1] * u[2] * s[..., 3] + u[0] * u[2] * s[..., 4] + u[0] * u[1] * s[..., 5]))
    return out


def shank_check(body: FlexibleBody, run: SliderCrankRun, density: float | None = None
                ) -> dict[str, Any]:
    """The rod's axial stress at mid-shank from the modal coordinates against beam
    statics of the rigid mechanism: the section mean against N / A at each top dead
    centre, each fibre's mean against N / A ∓ M c / I over the last revolution; A, I,
    ȳ and c integrated over the part's own mesh cut at ξ = l / 2 (:func:`mesh_section`),
    N and M from :func:`cut_loads`.

    Args:
        body: the model (stress shapes, tetrahedral cells).
        run: its slider-crank history.
        density: ρ [mass/length³]; default the spec's material.density.

    Returns:
        The section, the loads and stresses, their relative differences
        ('tdc_rel_err' against N / A; 'revolution_rel_err' the largest fibre
        difference over the revolution's largest reference stress) and the history.

    Raises:
        ValueError: no stress shapes, no cells or no density.
    """
    setup, length, omega = run.setup, run.length, run.setup.omega
    if body.stress_shapes is None:
        raise ValueError(f"{body.name}: the model holds no stress shapes (reduce it with "
                         "output.stress = true)")
    if density is None:
        try:
            density = float(body.provenance["spec"]["material"]["density"])
        except (KeyError, TypeError, ValueError):
            raise ValueError(f"{body.name}: no material.density recorded; pass the "
                             "density") from None
    tets = _tets(body)
    xyz = _rod_coordinates(body, setup)
    edges = np.linalg.norm(xyz[tets[:, 0]] - xyz[tets[:, 1]], axis=1)
    half = max(0.01 * length, 0.255 * float(np.median(edges)))
    nodes = np.flatnonzero(np.abs(xyz[:, 0] - length / 2) < half)
    if nodes.size == 0:
        raise ValueError(f"{body.name}: no nodes at mid-shank")
    cut = float(xyz[nodes, 0].mean())
    sec = mesh_section(xyz, tets, cut)
    area, inertia = sec["area"], sec["second_moment"]
    u = rod_frame(body, setup)[0]  # type: ignore[index]
    idx = tdc_indices(run)
    n_tdc, m_tdc = cut_loads(body, setup, density, run.theta[idx], length, cut)
    s_tdc = _axial_stress(body, run.q[idx], nodes, u).mean(axis=1)
    out: dict[str, Any] = {
        "area": area, "second_moment": inertia, "cut_xi": cut,
        "section_centroid_eta": sec["centroid_y"], "section_nodes": int(nodes.size),
        "tdc_axial_force": n_tdc.tolist(), "tdc_moment": m_tdc.tolist(),
        "tdc_sigma_ref": (n_tdc / area).tolist(), "tdc_sigma": s_tdc.tolist(),
        "tdc_rel_err": (float(np.max(np.abs(s_tdc / (n_tdc / area) - 1))) if idx.size
                        else None)}
    one = run.t >= run.t[-1] - 2 * np.pi / omega            # the last revolution
    n_t, m_t = cut_loads(body, setup, density, run.theta[one], length, cut)
    fibres = {}
    for name, side, edge in (("top", 1.0, sec["y_max"]), ("bottom", -1.0, sec["y_min"])):
        c = side * (edge - sec["centroid_y"])               # extreme fibre from the centroid
        sel = nodes[side * (xyz[nodes, 1] - sec["centroid_y"]) > 0.99 * c]
        if sel.size == 0:
            raise ValueError(f"{body.name}: no nodes on the {name} fibre at mid-shank")
        eta = float(xyz[sel, 1].mean()) - sec["centroid_y"]
        fe = _axial_stress(body, run.q[one], sel, u).mean(axis=1)
        fibres[name] = (sel.size, fe, n_t / area - m_t * eta / inertia)
    scale = max(float(np.abs(ref).max()) for _, _, ref in fibres.values())
    err = max(float(np.abs(fe - ref).max()) for _, fe, ref in fibres.values())
    bend_ref = 0.5 * (fibres["top"][2] - fibres["bottom"][2])
    bend_fe = 0.5 * (fibres["top"][1] - fibres["bottom"][1])
    out |= {"fibre_nodes": [fibres["top"][0], fibres["bottom"][0]],
            "revolution_max_sigma_ref": scale, "revolution_rel_err": err / scale,
            "axial_max_ref": float(np.abs(n_t / area).max()),
            "bending_max_ref": float(np.abs(bend_ref).max()),
            "bending_max_fe": float(np.abs(bend_fe).max()),
            "history": {"theta_rad": run.theta[one].tolist(),
                        **{f"{k}_sigma": v[1].tolist() for k, v in fibres.items()},
                        **{f"{k}_ref": v[2].tolist() for k, v in fibres.items()}}}
    return out


# ---------------------------------------------------------------------------------------
# The physical pendulum
# ---------------------------------------------------------------------------------------

STANDARD_GRAVITY = 9.80665                            # m/s²
_METRES = {"m": 1.0, "cm": 1e-2, "mm": 1e-3}


@dataclass(frozen=True)
class Pendulum:
    """A physical pendulum around a reduced model: a revolute joint to ground at the
    ``pivot`` interface about the body's z axis, gravity g along global −y, released at
    rest from ``angle`` (the centre of mass turned by that angle from below the pivot).

    Attributes:
        pivot: the interface on the pivot.
        angle: the release angle θ₀ [degree], 0 ≤ θ₀ < 180 (0: hanging at rest).
        gravity: g [length/s²] of the model's units; None: 9.80665 m/s² in them.
        periods: the duration in exact rigid periods T (> 0).
        steps_per_period: time steps per small-angle period T₀ (≥ 8).
        damping_ratio: stiffness-proportional damping ζ at the first frequency.
        stiffness_factor: K̄ × this factor (1e4: the rigid limit).
        spectral_radius: generalized-α's ρ∞ (0.5: the elastic ringing of the release,
            far above the step's frequency, is damped within a few steps; the
            pendulum's own mode, Ω h ≪ 1, keeps its period to second order).
    """

    pivot: str
    angle: float
    gravity: float | None = None
    periods: float = 2.0
    steps_per_period: int = 400
    damping_ratio: float = 0.02
    stiffness_factor: float = 1.0
    spectral_radius: float = 0.5


@dataclass(frozen=True)
class PendulumRigid:
    """The rigid pendulum of a model (the closed forms of its checks).

    Attributes:
        mass: m [mass].
        arm: d, the distance of the centre of mass from the pivot axis [length].
        inertia: I_O, the moment of inertia about the pivot axis [mass length²].
        gravity: g [length/s²].
        small_angle_period: T₀ = 2π √(I_O / (m g d)) [s].
        period: T = 4 √(I_O / (m g d)) K(k²), k = sin(θ₀/2) (T₀ at θ₀ = 0) [s].
        bottom_reaction: |F| = m g + m ω² d at θ = 0 with ω² = 2 m g d (1 − cos θ₀) / I_O
            (energy conservation) [force].
        direction: (3,) the unit arm (c − p) in the body's x–y plane, body frame.
    """

    mass: float
    arm: float
    inertia: float
    gravity: float
    small_angle_period: float
    period: float
    bottom_reaction: float
    direction: FloatArray


@dataclass(frozen=True)
class PendulumRun:
    """The sampled history of one pendulum run (n samples, r modal coordinates).

    Attributes:
        setup: the set-up that was run.
        rigid: its rigid pendulum.
        t: (n,) time [s].
        theta: (n,) the angle of the body frame from the hanging position [rad].
        force: (n, 3) the pivot joint's force, global frame [force].
        q: (n, r) the modal coordinates, the model's order.
        wall_s: the simulation's wall time [s].
    """

    setup: Pendulum
    rigid: PendulumRigid
    t: FloatArray
    theta: FloatArray
    force: FloatArray
    q: FloatArray
    wall_s: float


def default_gravity(body: FlexibleBody) -> float:
    """9.80665 m/s² in the model's length unit per second².

    Raises:
        ValueError: the model's units are not m, cm or mm with s (``gravity`` then).
    """
    length, time_unit = body.units.get("length"), body.units.get("time", "s")
    if length not in _METRES or time_unit != "s":
        raise ValueError(f"gravity: {body.name} is in {length}/{time_unit}; give g in them")
    return STANDARD_GRAVITY / _METRES[length]


def pendulum_rigid(body: FlexibleBody, setup: Pendulum) -> PendulumRigid:
    """The rigid pendulum of ``body`` about the z axis through the ``pivot`` interface.

    From the model's own rigid-body invariants (m, centre of mass c, inertia J about
    the body origin; parallel axis theorem)::

        I_O = J_zz − m (c_x² + c_y²) + m (d_x² + d_y²),  d = c − p,

    and the closed forms of :class:`PendulumRigid` (scipy.special.ellipk takes the
    parameter k²).

    Raises:
        ValueError: naming the argument (``pivot``, ``angle``, ``gravity``, …) that is
            bad, or the centre of mass on the pivot axis (d = 0: the period is infinite).
    """
    from scipy.special import ellipk

    have = ", ".join(body.interface_names) or "none"
    if setup.pivot not in body.interface_names:
        raise ValueError(f"pivot: {body.name} has no interface {setup.pivot!r} (have {have})")
    if body.node_coordinates.shape[1] != 3:
        raise ValueError(f"{body.name}: a pendulum needs a 3D model")
    if not (math.isfinite(setup.angle) and 0 <= setup.angle < 180):
        raise ValueError(f"angle: must be in [0, 180) degrees (got {setup.angle!r})")
    if setup.gravity is not None and not (math.isfinite(setup.gravity) and setup.gravity > 0):
        raise ValueError(f"gravity: must be a positive number (got {setup.gravity!r})")
    if not (math.isfinite(setup.periods) and setup.periods > 0):
        raise ValueError(f"periods: must be a positive number (got {setup.periods!r})")
    if not setup.steps_per_period >= 8:
        raise ValueError(f"steps_per_period: must be ≥ 8 (got {setup.steps_per_period!r})")
    if not (math.isfinite(setup.damping_ratio) and setup.damping_ratio >= 0):
        raise ValueError(f"damping_ratio: must be ≥ 0 (got {setup.damping_ratio!r})")
    if not 0 <= setup.spectral_radius <= 1:
        raise ValueError(f"spectral_radius: must be in [0, 1] (got {setup.spectral_radius!r})")
    inv = body.inertia
    missing = [k for k in ("mass", "centre_of_mass", "inertia") if k not in inv]
    if missing:
        raise ValueError(f"{body.name}: the model file lacks the inertia invariants "
                         f"{', '.join(missing)}")
    g = default_gravity(body) if setup.gravity is None else float(setup.gravity)
    m = float(inv["mass"])
    c = np.asarray(inv["centre_of_mass"], float)
    j_zz = float(np.asarray(inv["inertia"], float)[2, 2])
    dvec = c - _position(body, setup.pivot)
    dvec[2] = 0.0
    arm = float(np.linalg.norm(dvec))
    size = float(np.ptp(body.node_coordinates, axis=0).max()) or 1.0
    if not arm > 1e-9 * size:
        raise ValueError(f"pivot: the centre of mass lies on the axis through {setup.pivot!r} "
                         "(d = 0): the pendulum has no period")
    i_o = j_zz - m * (c[0] ** 2 + c[1] ** 2) + m * arm**2
    root = math.sqrt(i_o / (m * g * arm))
    th0 = math.radians(setup.angle)
    return PendulumRigid(mass=m, arm=arm, inertia=i_o, gravity=g,
                         small_angle_period=2 * math.pi * root,
                         period=4 * root * float(ellipk(math.sin(th0 / 2) ** 2)),
                         bottom_reaction=m * g + m * arm * 2 * m * g * arm
                         * (1 - math.cos(th0)) / i_o,
                         direction=dvec / arm)


def simulate_pendulum(body: FlexibleBody, setup: Pendulum,
                      progress: TextIO | None = sys.stderr) -> PendulumRun:
    """Run the pendulum of ``setup`` on ``body`` in Exudyn.

    Not split: the Exudyn system is built in one scope: its user functions close over
    the items created before them.

    The body is turned about z so that its arm d points at θ₀ from −ŷ, the pivot
    interface at the global origin; a GenericJoint to ground holds the pivot's
    MarkerSuperElementRigid in x, y, z, rx, ry (free about z); gravity is Exudyn's
    LoadMassProportional on the whole body.  Generalized-α (ρ∞ ``spectral_radius``), modified Newton,
    step T₀ / ``steps_per_period``, until ``periods`` · T.

    Args:
        body: a 3D reduced model with the pivot interface.
        setup: the pendulum.
        progress: where a line goes at each 10 % of the simulated time (None: silent).

    Returns:
        The history, sampled at each step (θ the turn of the body frame about z from
        the hanging position).

    Raises:
        ValueError: a bad set-up (naming the argument) or Exudyn is not installed.
        fxcb.errors.NumericalFailure: Exudyn's solver did not converge.
    """
    from fxcb.errors import NumericalFailure
    from fxcb.modelio.exudyn import export, interface_weights

    rigid = pendulum_rigid(body, setup)
    try:
        import importlib

        exu: Any = importlib.import_module("exudyn")
        fem: Any = importlib.import_module("exudyn.FEM")
        ii: Any = importlib.import_module("exudyn.itemInterface")
    except ImportError as exc:
        raise ValueError(f"exudyn is not installed ({exc}); pip install exudyn") from None
    th0 = math.radians(setup.angle)
    # R about z: R d̂ = (sin θ₀, −cos θ₀, 0)
    phi = math.atan2(-math.cos(th0), math.sin(th0)) - math.atan2(rigid.direction[1],
                                                                   rigid.direction[0])
    rot = np.array([[math.cos(phi), -math.sin(phi), 0.0], [math.sin(phi), math.cos(phi), 0.0],
                    [0.0, 0.0, 1.0]])
    origin = -rot @ _position(body, setup.pivot)
    with scratch.directory("fxcb-mechanism-") as tmp:
        h5, _js = export(body, Path(tmp), stem="pendulum")
        cms = fem.ObjectFFRFreducedOrderInterface()
        cms.LoadFromFile(str(h5))
    if setup.stiffness_factor != 1.0:
        cms.stiffnessMatrixReduced = cms.stiffnessMatrixReduced * setup.stiffness_factor
    f1 = float(body.frequencies_hz[0]) * math.sqrt(setup.stiffness_factor)
    beta = 2 * setup.damping_ratio / (2 * math.pi * f1) if f1 > 0 else 0.0
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    added = cms.AddObjectFFRFreducedOrder(mbs, positionRef=origin.tolist(),
                                          rotationMatrixRef=rot.tolist(),
                                          stiffnessProportionalDamping=beta,
                                          gravity=[0.0, -rigid.gravity, 0.0])
    ffrf = added["oFFRFreducedOrder"]
    ground = mbs.AddObject(ii.ObjectGround(referencePosition=[0, 0, 0]))
    nodes, weights = interface_weights(body, setup.pivot)
    m_pivot = mbs.AddMarker(ii.MarkerSuperElementRigid(
        bodyNumber=ffrf, offset=[0, 0, 0], meshNodeNumbers=np.asarray(nodes),
        weightingFactors=np.asarray(weights)))
    m_ground = mbs.AddMarker(ii.MarkerBodyRigid(bodyNumber=ground, localPosition=[0, 0, 0]))
    # the body marker's frame is the body's, turned by R about z at the start: the
    # constraints of rx and ry hold for any turn about z, so it needs no turning back;
    # the joint's frame is the ground's (ForceLocal is global)
    joint = mbs.AddObject(ii.GenericJoint(markerNumbers=[m_ground, m_pivot],
                                          constrainedAxes=[1, 1, 1, 1, 1, 0],
                                          visualization=ii.VGenericJoint(show=False)))
    n_ref = mbs.GetObject(ffrf)["nodeNumbers"][0]
    n_modal = mbs.GetObject(ffrf)["nodeNumbers"][1]
    rows: dict[str, list[Any]] = {"t": [], "phi": [], "force": [], "q": []}
    end = setup.periods * rigid.period
    step = rigid.small_angle_period / setup.steps_per_period
    tick = _progress(progress, end)

    def record(mbs_: Any, t: float) -> bool:
        a = np.asarray(mbs_.GetNodeOutput(n_ref, exu.OutputVariableType.RotationMatrix),
                       float).reshape(3, 3)
        rows["t"].append(t)
        rows["phi"].append(math.atan2(a[1, 0], a[0, 0]))
        rows["force"].append(list(mbs_.GetObjectOutput(joint, exu.OutputVariableType.ForceLocal)))
        rows["q"].append(list(mbs_.GetNodeOutput(n_modal, exu.OutputVariableType.Coordinates)))
        tick(t)
        return True

    mbs.SetPreStepUserFunction(record)
    mbs.Assemble()
    settings = exu.SimulationSettings()
    settings.timeIntegration.numberOfSteps = max(4, int(round(end / step)))
    settings.timeIntegration.endTime = end
    settings.timeIntegration.verboseMode = 0
    settings.timeIntegration.generalizedAlpha.spectralRadius = setup.spectral_radius
    settings.timeIntegration.newton.useModifiedNewton = True
    settings.solutionSettings.writeSolutionToFile = False
    t0 = time.perf_counter()
    ok = mbs.SolveDynamic(settings)
    wall = time.perf_counter() - t0
    if not ok:
        raise NumericalFailure("mechanism: Exudyn's dynamic solver did not converge "
                               f"(pendulum at {setup.angle:g}°)")
    q = np.asarray(rows["q"], float)
    if not np.all(np.isfinite(q)):
        raise NumericalFailure("mechanism: Exudyn's modal coordinates are not finite")
    if progress is not None:
        print(f"mechanism: done, {len(rows['t'])} steps in {wall:.1f} s", file=progress,
              flush=True)
    theta = th0 + np.unwrap(np.asarray(rows["phi"], float) - phi)
    return PendulumRun(setup=setup, rigid=rigid, t=np.asarray(rows["t"], float),
                       theta=theta, force=np.asarray(rows["force"], float), q=q,
                       wall_s=wall)


def bottom_crossings(run: PendulumRun) -> tuple[FloatArray, FloatArray]:
    """The passes through the bottom θ = 0 after the start: their times (linear
    interpolation between samples) [s] and the pivot force magnitude |F| there
    [force]; both (0,) when the pendulum never passes (θ₀ = 0, or too short a run).
    """
    th, t, f = run.theta, run.t, np.linalg.norm(run.force, axis=1)
    k = np.flatnonzero(th[:-1] * th[1:] < 0)
    if run.setup.angle == 0 or k.size == 0:
        return np.zeros(0), np.zeros(0)
    w = th[k] / (th[k] - th[k + 1])
    return t[k] + w * (t[k + 1] - t[k]), f[k] + w * (f[k + 1] - f[k])


def pendulum_checks(run: PendulumRun) -> dict[str, Any]:
    """The run against its rigid pendulum's closed forms (:class:`PendulumRigid`).

    The measured period is 2 (t_last − t_first) / (n − 1) of the n ≥ 2 bottom passes
    (half a period apart); the bottom reaction is |F| at each pass.

    Returns:
        The rigid figures, 'period' and 'period_rel_err' against T (and against T₀),
        'bottom_reaction' per pass and 'bottom_reaction_rel_err'; None where there is
        nothing to measure (fewer than two passes, or none).
    """
    rig = run.rigid
    times, forces = bottom_crossings(run)
    period = 2 * float(times[-1] - times[0]) / (times.size - 1) if times.size >= 2 else None
    return {
        "mass": rig.mass, "arm": rig.arm, "inertia_about_pivot": rig.inertia,
        "gravity": rig.gravity, "small_angle_period_reference": rig.small_angle_period,
        "period_reference": rig.period, "bottom_reaction_reference": rig.bottom_reaction,
        "bottom_passes": times.tolist(), "period": period,
        "period_rel_err": None if period is None else abs(period / rig.period - 1),
        "period_rel_diff_small_angle": (None if period is None
                                        else period / rig.small_angle_period - 1),
        "bottom_reaction": forces.tolist(),
        "bottom_reaction_rel_err": (float(np.max(np.abs(forces / rig.bottom_reaction - 1)))
                                    if forces.size else None),
    }


def history_window(run: SliderCrankRun | PendulumRun, keep_from: float | str = "auto"
                   ) -> tuple[IndexArray, str]:
    """The samples of ``run`` that go into the fatigue history, and what they are.

    ``keep_from``:

    * ``"auto"`` — a slider-crank keeps whole revolutions at constant speed: from the
      first top dead centre after the ramp to the last one (:func:`tdc_indices`, both
      included), so that the start-up transient is dropped and every cycle is counted
      whole; with fewer than two top dead centres it keeps t ≥ ramp.  A pendulum keeps
      everything (its release is the load case);
    * ``"start"`` — every sample;
    * a time T [s] — the samples with t ≥ T.

    Returns:
        (indices (k,) into ``run``, a one-line description).

    Raises:
        ValueError: ``keep_from`` is not ``auto``, ``start`` or a finite T ≥ 0 within
            the run (``keep_from: …``).
    """
    t = run.t
    if isinstance(keep_from, str) and keep_from not in ("auto", "start"):
        try:
            keep_from = float(keep_from)
        except ValueError:
            raise ValueError(f"keep_from: 'auto', 'start' or a time in s (got "
                             f"{keep_from!r})") from None
    if keep_from == "start" or (keep_from == "auto" and isinstance(run, PendulumRun)):
        return np.arange(t.size), "every sample"
    if keep_from == "auto":
        assert isinstance(run, SliderCrankRun)
        idx = tdc_indices(run)
        if idx.size >= 2:
            return (np.arange(idx[0], idx[-1] + 1),
                    f"{idx.size - 1} whole revolution(s) after the ramp (TDC to TDC)")
        keep = np.flatnonzero(t >= run.setup.ramp)
        return keep, "after the ramp (fewer than two top dead centres: no whole revolution)"
    value = float(keep_from)
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f"keep_from: must be a time ≥ 0 s (got {keep_from!r})")
    keep = np.flatnonzero(t >= value)
    if keep.size == 0:
        raise ValueError(f"keep_from: {value:g} s is after the run's end ({t[-1]:g} s)")
    return keep, f"t ≥ {value:g} s"
