"""Run a scene: choose the effects it calls for, integrate, and record the outputs.

Effects, each recorded with the reason it was included or left out:

* fixed frame (or a translating base): the linear modal equations decouple in the
  eigenbasis of (K̄, M̄) and are integrated piecewise-exactly
  (:mod:`fxcb.scene.modal`); no coupling term is computed and the rotating-frame
  module is not even imported;
* base acceleration a₀(t): the inertial load −S_tᵀ a₀(t) (still decoupled);
* gravity: only when the scene gives it, as the load S_tᵀ g;
* rotation: the floating-frame terms of :mod:`fxcb.scene.rotating` (Coriolis, spin
  softening, centrifugal and Euler loads, geometric stiffening), integrated by
  Newmark average acceleration (:mod:`fxcb.scene.newmark`);
* joint reactions (``interface_forces``): the forces the reference conditions exert,
  from the body's rigid-body equilibrium Ψ_cᵀ R = A_rig (p̈ + M̄⁻¹ C̄ ṗ) − Ψᵀ f_ext
  with A_rig = Ψᵀ M Φ = [S_t; S_r] and p̈ + M̄⁻¹C̄ṗ = M̄⁻¹(Φᵀ f − K̄ p) (fixed frames,
  statically determinate conditions).
"""
from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fxcb.arrays import FloatArray
from fxcb.modelio import FlexibleBody
from fxcb.scene import system as sysmod
from fxcb.scene.effects import Effect
from fxcb.scene.forcing import forcing
from fxcb.scene.outputs import outputs, reaction_conditions
from fxcb.scene.rotating_run import final_frequencies, percent_progress, run_rotating
from fxcb.scene.spec import Scene
from fxcb.vocabulary import DEFAULT_METHOD


@dataclass(frozen=True)
class SceneResult:
    """The recorded histories of a run.

    Attributes:
        scene: the scene.
        model: the body's name and method.
        time: (n_out,) [s].
        columns: output names, in order.
        values: (n_out, n_columns) histories.
        effects: every effect considered, included or not.
        integrator: 'exact-modal' or 'newmark'.
        timings_s: per-stage seconds.
        frequencies_hz: of the decoupled (non-rotating) basis.
        final_rate: a rotating scene's rate Ω at its end [rad/s] (None: not rotating).
        units: the model's unit names ({'length': 'm', …}; the figures' axes).
        rotating_frequencies_hz: the frequencies at ``final_rate`` with the rotating
            terms the scene includes (stiffening, softening, Coriolis;
            :func:`fxcb.scene.campbell.campbell`), tracked from the rest frequencies.
    """

    scene: Scene
    model: dict[str, Any]
    time: FloatArray
    columns: tuple[str, ...]
    values: FloatArray
    effects: tuple[Effect, ...]
    integrator: str
    timings_s: dict[str, float]
    frequencies_hz: FloatArray = field(default_factory=lambda: np.zeros(0))
    final_rate: float | None = None
    rotating_frequencies_hz: FloatArray = field(default_factory=lambda: np.zeros(0))
    units: Mapping[str, str] = field(default_factory=dict)

    def column(self, name: str) -> FloatArray:
        """The history of output ``name`` (n_out,)."""
        return self.values[:, self.columns.index(name)]

    def final(self) -> dict[str, float]:
        """Each output's last value."""
        return {c: float(v) for c, v in zip(self.columns, self.values[-1], strict=True)}

    def included(self) -> tuple[str, ...]:
        """The names of the effects that are included."""
        return tuple(e.name for e in self.effects if e.included)


def needs_prestress(scene: Scene) -> bool:
    """Whether the scene uses the model's geometric (centrifugal) stiffness: a rotating
    frame, unless ``effects.geometric_stiffening = false``.
    """
    return scene.motion.kind == "rotation" and scene.effects.get("geometric_stiffening") \
        is not False


def resolve_body(scene: Scene, load_spec_model: Callable[..., FlexibleBody] | None = None) -> FlexibleBody:
    """The scene's model as a :class:`FlexibleBody` (file, beam, or a spec through the
    caller's ``load_spec_model(spec, method, modes, prestress)``, which reduces/caches it;
    a rotating scene (:func:`needs_prestress`) reduces the spec with
    ``output.prestress = true``).

    Raises:
        ValueError: a model file without the geometric stiffness a rotating scene needs
            (one line naming the file).
    """
    src = scene.model
    if src.file is not None:
        from fxcb import modelio

        body = modelio.load(src.file)
        if needs_prestress(scene) and not body.geometric_stiffness:
            how = ("a matrix model has no elements to assemble it on"
                   if body.cell_type == "none" else "reduce it with [output] prestress = true")
            raise ValueError(f"model.file: {src.file}: no geometric stiffness for the rotating "
                             f"frame ({how}); or set effects.geometric_stiffening = false")
        return body
    if src.beam is not None:
        from fxcb.scene.beam import beam_body

        return beam_body(src.beam, src.method or DEFAULT_METHOD.value,
                         6 if src.modes is None else src.modes, src.fixed_interface_modes)
    assert src.spec is not None       # the scene's parser requires one of the three
    if load_spec_model is None:
        from fxcb import spec as specmod

        return reduce_spec(specmod.load(src.spec), src.method, src.modes, needs_prestress(scene))
    return load_spec_model(src.spec, src.method, src.modes, needs_prestress(scene))


def reduce_spec(spec: Any, method: str | None = None, modes: int | None = None,
                prestress: bool = False) -> FlexibleBody:
    """Reduce a component spec in memory (no cache), with the scene's method and
    number of modes when given; ``prestress`` also runs the prestress stage (as
    ``output.prestress = true`` would).
    """
    from dataclasses import replace

    from fxcb.vocabulary import Method

    if prestress:
        refuse_stiffening(spec, spec.source)
    if method is not None:
        spec = replace(spec, reduction=replace(spec.reduction, method=Method(method)))
    if modes is not None:
        spec = replace(spec, reduction=replace(spec.reduction, modes=modes))
    if prestress:
        spec = replace(spec, output=replace(spec.output, prestress=True))
    return body_of_spec(spec)


def refuse_stiffening(spec: Any, source: Any) -> None:
    """Stop (ValueError naming ``effects.geometric_stiffening``) when a rotating scene
    would need the geometric stiffness of ``spec`` and it is a matrix model, which has
    no elements to assemble it on.
    """
    from fxcb.pipeline.body import pipeline_for

    if not pipeline_for(spec).has_elements:
        raise ValueError(f"effects.geometric_stiffening: the rotating frame stiffens the "
                         f"body, but {source} is a matrix model, which has no elements to "
                         "assemble the geometric stiffness on; set "
                         "effects.geometric_stiffening = false")


def body_of_spec(spec: Any, progress: Callable[[str], None] | None = None) -> FlexibleBody:
    """The reduced model of a component spec, meshed or a matrix model, in memory
    (:func:`fxcb.pipeline.body.reduced_body`).
    """
    from fxcb.pipeline.body import reduced_body

    _model, body = reduced_body(spec, progress=progress)
    if body is None:                  # scenes run serially: rank 0 holds the body
        raise RuntimeError("scene: the reduced model was gathered on another process")
    return body


def run(scene: Scene, body: FlexibleBody | None = None,
        progress: Callable[[str], None] | None = None,
        load_spec_model: Callable[..., FlexibleBody] | None = None) -> SceneResult:
    """Simulate ``scene`` (with ``body`` if given, else its model source).

    Not split: the orchestration of the scene's named, timed stages in order, each one
    call.
    """
    say = progress or (lambda _m: None)
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    if body is None:
        say("model")
        body = resolve_body(scene, load_spec_model)
    timings["model"] = time.perf_counter() - t0
    t1 = time.perf_counter()
    modal_ratio: float | FloatArray | None = scene.damping.modal_ratio
    rayleigh = scene.damping.rayleigh
    from_model = modal_ratio is None and rayleigh is None and bool(body.damping)
    if from_model:                  # the damping stored with the model
        if body.damping.get("kind") == "modal":
            modal_ratio = np.asarray(body.damping["modal_ratios"], float)
        else:
            rayleigh = (float(body.damping["rayleigh_alpha"]),
                        float(body.damping["rayleigh_beta"]))
    system = sysmod.build(body, modal_ratio, rayleigh, scene.model.joints)
    gdim = system.gdim
    effects: list[Effect] = [Effect(n, True, r) for n, r in system.notes]
    if from_model:
        effects.append(Effect("damping", True, "no [damping] in the scene: the model file's "
                              f"{body.damping['kind']} damping"))
    elif modal_ratio is None and rayleigh is None:
        effects.append(Effect("damping", False, "no [damping] in the scene: undamped"))

    if "interface_forces" in scene.output.quantities:     # checked before integrating
        reaction_conditions(system)
    for name in scene.output.points:
        system.location(name, "output.points")
    if scene.output.groups:                                # checked before integrating
        from fxcb.scene.stress import group_maxima

        group_maxima(system.body, scene.output.groups, np.zeros((1, system.body.stiffness.shape[0])))
    n = scene.steps
    h = scene.step
    t = np.arange(n + 1) * h
    r = system.size
    loads = forcing(scene, system, t, effects)
    g_modal, rig_load, grav = loads.modal, loads.rigid, loads.gravity
    motion = scene.motion
    rotating = motion.kind == "rotation"

    integrator = scene.effects.integrator
    if integrator == "auto":
        integrator = "newmark" if rotating else "exact-modal"
    if rotating and integrator == "exact-modal":
        raise ValueError("effects.integrator: exact-modal integration needs a fixed frame; a "
                         "rotating frame couples the modes (use auto or newmark)")
    timings["set-up"] = time.perf_counter() - t1

    t2 = time.perf_counter()
    if not rotating:
        effects.append(Effect("rotating-frame terms", False,
                              f"motion.kind = {motion.kind}: the frame does not rotate, so no "
                              "Coriolis, centrifugal, Euler or stiffening term is computed"))
        if integrator == "exact-modal":
            from fxcb.scene import modal

            say(f"integrate {n} steps (piecewise-exact, {r} modes)")
            effects.append(Effect("decoupled modal integration", True,
                                  "fixed frame: the modal equations decouple; integrated "
                                  "piecewise-exactly for piecewise-linear forcing"))
            eta, eta_t = modal.integrate(system.omega2, system.damping, h, g_modal)
        else:
            from fxcb.scene import newmark

            effects.append(Effect("Newmark integration", True,
                                  "effects.integrator = newmark (average acceleration)"))
            eta, eta_t, _ = newmark.integrate(np.eye(r), np.diag(system.damping),
                                              np.diag(system.omega2), [], [], g_modal, h,
                                              progress=percent_progress(say, n))
    else:
        eta, eta_t = run_rotating(scene, system, t, g_modal, grav, effects, say)
    timings["integrate"] = time.perf_counter() - t2
    from fxcb.errors import require_finite

    require_finite(eta, "integrate: modal displacements")
    require_finite(eta_t, "integrate: modal velocities")
    final_rate, rotating_hz = None, np.zeros(0)
    if rotating:
        final_rate, rotating_hz = final_frequencies(scene, system, effects)

    t3 = time.perf_counter()
    columns, values = outputs(scene, system, t, eta, eta_t, g_modal, rig_load, rotating)
    timings["outputs"] = time.perf_counter() - t3
    require_finite(values, "outputs")
    every = scene.output.every
    sel = np.arange(0, n + 1, every)
    if sel[-1] != n:
        sel = np.append(sel, n)
    return SceneResult(
        scene=scene, model={"name": body.name, "method": body.method, "gdim": gdim,
                            "coordinates": int(body.stiffness.shape[0]), "modes": r},
        time=t[sel], columns=columns, values=values[sel], effects=tuple(effects),
        integrator=integrator, timings_s=timings,
        frequencies_hz=np.sqrt(system.omega2) / (2 * np.pi), final_rate=final_rate,
        rotating_frequencies_hz=rotating_hz, units=dict(body.units))
