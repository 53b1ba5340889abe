"""The forcing of a scene run: point loads, gravity and base acceleration as modal
forces g(t) (for the η equations) and their rigid-body resultants Ψᵀ f_ext(t) (for the
joint reactions), sampled at the output times.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fxcb.arrays import FloatArray
from fxcb.scene import system as sysmod
from fxcb.scene.effects import Effect
from fxcb.scene.spec import Scene

__all__ = ["Forcing", "forcing"]


@dataclass(frozen=True)
class Forcing:
    """The external loads of a run, at the times t (n + 1,).

    Attributes:
        modal: (n + 1, r) the forcing of the η equations, Φᵀ f_ext(t) in the
            decoupled basis.
        rigid: (n + 1, 3 in 2D, 6 in 3D) the rigid-body resultant Ψᵀ f_ext(t)
            [force, force·length].
        gravity: the gravitational acceleration (gdim,) [m/s²], or None; in a rotating
            frame it is not in ``modal`` (it turns with the frame, the rotating run adds
            it).
    """

    modal: FloatArray
    rigid: FloatArray
    gravity: FloatArray | None


def forcing(scene: Scene, system: sysmod.ModalSystem, t: FloatArray,
            effects: list[Effect]) -> Forcing:
    """The point loads, the gravity (fixed frames: the constant body force S_tᵀ g) and
    the base acceleration a₀(t) (the inertial load −S_tᵀ a₀(t)) of ``scene``; appends
    the effect of each to ``effects``.

    Raises:
        ValueError: naming ``loads[<i>].*``, ``loads.gravity.acceleration`` or
            ``motion.acceleration``.
    """
    gdim = system.gdim
    n = t.size - 1
    r = system.size
    g_modal = np.zeros((n + 1, r))          # η-forcing
    rig_load = np.zeros((n + 1, 3 if gdim == 2 else 6))   # Ψᵀ f_ext(t)
    for i, load in enumerate(scene.loads):
        key = f"loads[{i}]"
        loc = system.location(load.at, f"{key}.at")
        g = system.to_modal(system.force_vector(loc, load.force, load.moment, key))
        s = load.profile(t)
        g_modal += np.outer(s, g)
        rig_load += np.outer(s, sysmod.resultant(system, np.array(load.force),
                                                 None if load.moment is None
                                                 else np.array(load.moment), loc.position))
        effects.append(Effect(f"point load at {load.at}", True,
                              f"{key}: {load.profile.kind} force {list(load.force)} N"))

    motion = scene.motion
    rotating = motion.kind == "rotation"
    grav = None
    if scene.gravity is not None:
        grav = np.asarray(scene.gravity, float)
        if grav.size == 3 and gdim == 2:
            if grav[2] != 0.0:
                raise ValueError("loads.gravity.acceleration: a 2D model has no z direction")
            grav = grav[:2]
        if grav.size != gdim:
            raise ValueError(f"loads.gravity.acceleration: {grav.size} components for a "
                             f"{gdim}D model")
    if grav is not None and not rotating:
        g_modal += system.to_modal(system.body_force_vector(grav))[None, :]
        rig_load += sysmod.body_resultant(system, grav)[None, :]
        effects.append(Effect("gravity", True, f"loads: gravity {list(grav)} m/s² "
                              "(constant body force S_tᵀ g)"))
    elif grav is None:
        effects.append(Effect("gravity", False, "the scene gives no gravity"))

    if motion.kind == "base-acceleration":
        a0 = np.asarray(motion.acceleration, float)
        if a0.size != gdim:
            raise ValueError(f"motion.acceleration: {a0.size} components for a {gdim}D model")
        assert motion.profile is not None    # the scene's parser gives a profile
        s = motion.profile(t)
        g_modal += np.outer(s, system.to_modal(system.body_force_vector(-a0)))
        rig_load += np.outer(s, sysmod.body_resultant(system, -a0))
        effects.append(Effect("base acceleration", True,
                              f"motion.kind = base-acceleration: inertial load −S_tᵀ a₀(t), "
                              f"a₀ = {list(a0)} m/s² × {motion.profile.kind}"))
    return Forcing(g_modal, rig_load, grav)
