"""The rotating run of a scene: the floating-frame terms it includes, integrated by
Newmark average acceleration, and the frequencies at the final rate.
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from fxcb.arrays import FloatArray
from fxcb.scene.effects import Effect, switched
from fxcb.scene.spec import Scene

__all__ = ["final_frequencies", "percent_progress", "run_rotating"]


def final_frequencies(scene: Scene, system: Any, effects: list[Effect]) -> tuple[float, FloatArray]:
    """Ω at the end of a rotating scene and the frequencies there (the included terms)."""
    from fxcb.scene.campbell import campbell

    on = {e.key: e.included for e in effects if e.key}
    assert scene.motion.rate is not None           # a rotating scene has its rate
    rate = float(scene.motion.rate.omega(np.array([scene.end]))[0])
    c = campbell(system.body, np.array([0.0, rate]), np.asarray(scene.motion.axis, float),
                 scene.motion.joint, stiffening=on["geometric_stiffening"],
                 softening=on["spin_softening"], coriolis=on["coriolis"], system=system)
    return rate, c.frequencies_hz[-1]


def percent_progress(say: Callable[[str], None], n: int) -> Callable[[float], None] | None:
    """A progress callback for a long Newmark run of ``n`` steps (None under 20 000)."""
    if n < 20000:
        return None
    return lambda f: say(f"integrate: {100 * f:3.0f} %")


def run_rotating(scene: Scene, system: Any, t: FloatArray, g_modal: FloatArray,
                 grav: FloatArray | None, effects: list[Effect],
                 say: Callable[[str], None]) -> tuple[FloatArray, FloatArray]:
    """Integrate a rotating scene in the rotating body frame: the floating-frame terms
    (:class:`fxcb.scene.rotating.RotatingTerms`; Coriolis Ω G, spin softening and
    geometric stiffening Ω² (K_ω, K_G), Euler Ω̇ and the centrifugal load Ω²) each
    chosen by :func:`fxcb.scene.effects.switch`, gravity turned into the body frame by
    θ(t), Newmark average acceleration.  Appends the effects to ``effects``.

    Returns:
        η (n + 1, r) and η̇ (n + 1, r) at the times ``t``.
    """
    from fxcb.scene import newmark
    from fxcb.scene.rotating import RotatingTerms, rotation_matrix

    motion = scene.motion
    rate = motion.rate
    assert rate is not None and motion.joint is not None   # the parser's rotation rules
    body = system.body
    loc = system.location(motion.joint, "motion.joint")
    if not loc.interface:
        raise ValueError(f"motion.joint: {motion.joint!r} is an output point; the axis passes "
                         "through an interface node")
    axis = np.asarray(motion.axis, float)
    w_max = rate.max_rate(scene.end)
    accel = rate.accelerates(scene.end)
    where = f"about {list(np.round(axis, 6))} through {motion.joint}, |Ω| ≤ {w_max:.6g} rad/s"
    stiff = switched(scene, "geometric_stiffening", True,
                     f"the frame rotates {where}: centrifugal prestress stiffens "
                     "the body (geometric stiffness from the model file)")
    on_stiff = stiff.included
    terms = RotatingTerms.build(system, axis, loc.position, on_stiff)
    omega, omega_dot = rate.omega(t), rate.omega_dot(t)
    cor = switched(scene, "coriolis", True, f"the frame rotates {where}")
    soft = switched(scene, "spin_softening", True, f"the frame rotates {where}")
    cf = switched(scene, "centrifugal_load", True, f"the frame rotates {where}")
    eul = switched(scene, "euler", accel,
                   f"ω(t) changes ({rate.kind} profile)" if accel
                   else "ω is constant: no angular acceleration")
    on_cor, on_soft, on_cf, on_eul = cor.included, soft.included, cf.included, eul.included
    effects += [cor, soft, cf, eul, stiff]
    r = system.size
    f = g_modal.copy()
    c_terms, k_terms = [], []
    if on_cor:
        c_terms.append((omega, terms.coriolis))
    w2 = omega**2
    if on_soft:
        k_terms.append((w2, terms.softening))
    if on_stiff:
        k_terms.append((w2, terms.stiffening))
    if on_eul:
        k_terms.append((omega_dot, terms.euler))
        f += np.outer(omega_dot, terms.euler_load)
    if on_cf:
        f += np.outer(w2, terms.centrifugal_load)
    if grav is not None:
        theta = rate.angle(t)
        g3 = np.zeros(3)
        g3[:grav.size] = grav
        gb = np.array([rotation_matrix(axis, th).T @ g3 for th in theta])[:, :system.gdim]
        f += system.to_modal(gb @ np.asarray(body.inertia["modal_translation"]))
        effects.append(Effect("gravity", True, "loads: gravity, turned into the rotating "
                              "body frame by θ(t)"))
    effects.append(Effect("Newmark integration", True,
                          "rotating frame: time-varying coupled coefficients (average "
                          "acceleration, unconditionally stable)"))
    say(f"integrate {t.size - 1} steps (Newmark, {r} coupled modes)")
    eta, eta_t, _ = newmark.integrate(np.eye(r), np.diag(system.damping), np.diag(system.omega2),
                                      c_terms, k_terms, f, t[1] - t[0],
                                      progress=percent_progress(say, t.size - 1))
    return eta, eta_t
