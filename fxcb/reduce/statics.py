"""Static response of a reduced model, K̄ p = Φᵀ f, q = Φ p."""
from __future__ import annotations

from typing import cast

import numpy as np
import scipy.sparse as sp

from fxcb.arrays import BoolArray, FloatArray
from fxcb.constrain import ReferenceConditions
from fxcb.reduce.model import ReducedModel

# ω² below this fraction of the largest retained ω² is a rigid-body mode: the reduced
# stiffness is singular along it (relative, so unit-independent).
RIGID_RTOL = 1e-9


def rigid_mask(model: ReducedModel) -> BoolArray:
    """True for the rigid-body modes of ``model``: its first ``rigid_modes`` when the
    method was given the body's rigid motions (identified from the geometry); for a
    model reduced without them, the modes whose ω² is round-off (|ω²| below RIGID_RTOL
    of the largest).
    """
    lam = model.omega2
    if model.rigid_modes:
        return np.arange(lam.size) < model.rigid_modes
    return cast(BoolArray, np.abs(lam) <= RIGID_RTOL * np.max(np.abs(lam)))


def static_response(model: ReducedModel, load: FloatArray) -> FloatArray:
    """Q = Φ K̄⁻¹ Φᵀ f for a model whose reference conditions remove all rigid motion.

    Args:
        model: a reduced model with positive-definite reduced stiffness.
        load: nodal load vector f (n,) [N, N·m].

    Returns:
        The displacement q (n,) [m, rad].

    Raises:
        ValueError: the model keeps rigid-body modes (its static problem is singular).
    """
    if np.any(rigid_mask(model)):
        raise ValueError(
            f"{model.method.value}: the basis keeps {int(rigid_mask(model).sum())} rigid-body "
            "modes, so its static problem is singular; impose reference conditions"
        )
    rhs = model.transform.T @ load
    return model.transform @ np.linalg.solve(model.stiffness, rhs)


def constrained_static_response(model: ReducedModel, joints: ReferenceConditions,
                                load: FloatArray) -> FloatArray:
    """Joints imposed on the generalized coordinates: C Φ p = 0 with C from ``joints``.

    p = Z p', Z spanning null(C Φ); (Zᵀ K̄ Z) p' = Zᵀ Φᵀ f; q = Φ Z p'.  With a
    free-free basis the rigid modes stand in for the reference coordinates and the
    joints hold them, together with whatever the truncated elastic modes allow.
    """
    c = joints.matrix()
    cphi = np.asarray(sp.csr_matrix(c) @ model.transform)
    _, s, vt = np.linalg.svd(cphi)
    rank = int(np.sum(s > 1e-12 * s[0])) if s.size else 0
    z = vt[rank:].T
    k_z = z.T @ model.stiffness @ z
    p = z @ np.linalg.solve(k_z, z.T @ (model.transform.T @ load))
    return cast(FloatArray, model.transform @ p)


def floating_frame_static_response(model: ReducedModel, load: FloatArray) -> FloatArray:
    """Joints that fix only the reference frame: the rigid-mode coordinates are held at
    zero and the elastic modes respond freely, p_j = φ_jᵀ f / ω_j² (the deformation
    at the joints is left unconstrained).
    """
    if not np.allclose(model.mass, np.eye(model.size), atol=1e-10):
        raise ValueError(f"{model.method.value}: floating-frame statics needs an orthogonal basis")
    flex = ~rigid_mask(model)
    phi = model.transform[:, flex]
    return phi @ ((phi.T @ load) / model.omega2[flex])

