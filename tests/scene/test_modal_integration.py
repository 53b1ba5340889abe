"""The exact modal integrator (fxcb.scene.modal.integrate) against closed forms.

References: the free vibration of a damped oscillator,
η(t) = e^(−ζωt) (η₀ cos ω_d t + (η̇₀ + ζωη₀)/ω_d sin ω_d t), ω_d = ω √(1 − ζ²), and the
static response g/ω² of a mode whose transient has died within one step.  Tolerances:
1e-10 relative to the amplitude (the integrator is exact on its grid; what is left is
the round-off of the matrix exponential and of the recurrence over 200 steps).
"""
from __future__ import annotations

import numpy as np

from fxcb.scene.modal import integrate


def test_free_vibration_from_initial_conditions_is_the_closed_form():
    w, z, h, n = 10.0, 0.05, 0.01, 200
    eta0, vel0 = 0.3, -1.2
    eta, vel = integrate(np.array([w * w]), np.array([2 * z * w]), h, np.zeros((n + 1, 1)),
                         np.array([eta0]), np.array([vel0]))
    t = h * np.arange(n + 1)
    wd = w * np.sqrt(1 - z * z)
    c = (vel0 + z * w * eta0) / wd
    exact = np.exp(-z * w * t) * (eta0 * np.cos(wd * t) + c * np.sin(wd * t))
    exact_v = -z * w * exact + np.exp(-z * w * t) * wd * (-eta0 * np.sin(wd * t)
                                                          + c * np.cos(wd * t))
    np.testing.assert_allclose(eta[:, 0], exact, rtol=0, atol=1e-10 * abs(eta0))
    np.testing.assert_allclose(vel[:, 0], exact_v, rtol=0, atol=1e-10 * abs(vel0) * w)


def test_a_mode_damped_out_within_one_step_is_its_static_response():
    """ω = 1e6 rad/s, ζ = 0.9, h = 1 ms: e^(−ζωh) = e^(−900) is 0 in double precision,
    so the step's transition matrix is 0.  A step load g = 1 from t = 0 then gives
    η = g/ω² at every later grid time.  Before, this raised LinAlgError (singular
    matrix): every stiff, heavily damped scene with a load at t = 0 failed.
    """
    w, z, h, n = 1e6, 0.9, 1e-3, 20
    eta, vel = integrate(np.array([w * w]), np.array([2 * z * w]), h, np.ones((n + 1, 1)))
    assert eta[0, 0] == 0.0 and vel[0, 0] == 0.0
    np.testing.assert_allclose(eta[1:, 0], 1.0 / w**2, rtol=1e-10)
    np.testing.assert_allclose(vel[1:, 0], 0.0, atol=1e-10 / w)
