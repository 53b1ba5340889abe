"""Why the 3D rod's centrifugal-stiffening coefficients differ from the 1D beam's
(tests/scene/test_scene_rod.py, ``test_rotation_prestress_matches_the_1d_beam``).

The quantity is the Rayleigh coefficient φᵀK̄_Gφ / φᵀM̄φ of the first two in-plane
bending modes for a unit rotation about z through O or through A, on the extended rod
(examples/extended_rod3d.toml with 24 modes, 40 fixed-interface modes) against the
embedded Euler–Bernoulli beam (N(x) = ρA(L² − x²)/2 about O).  Printed:

1. the coefficients with the spec's rigid joint sections and with averaging ones;
2. for the rigid model, K_G of the rotation state b = x e_x assembled on the same mesh
   and modes with the finite-element prestress σ⁰ and with the exact uniaxial stress
   σ⁰_xx = ρ(L² − x²)/2, and the share of their difference in slices of x.

Through A the coefficient is the difference of the rotation about O and x_A times the
uniform-acceleration state (for mode 2: 9.40 − 0.3048 × 32.8 = −0.61), so a relative
difference of each term is amplified there about sixteen times.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/prestress_rod_vs_beam.py [--size H]

(``--size``: mesh.size [m], default the spec's 3.175e-3 = r.)
"""
from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np

from fxcb import spec as S
from fxcb.modelio.prestress import combine
from fxcb.pipeline.component import build_component, material_of, to_body
from fxcb.scene.beam import beam_body

ROOT = Path(__file__).resolve().parents[1]
X_A = 0.3048          # joint A [m] (examples/extended_rod3d.toml)
RADIUS = 3.175e-3     # [m]


def _in_plane(basis: np.ndarray, count: int = 2) -> list[np.ndarray]:
    """The in-plane (x-y) member of each degenerate bending pair (no u_z, by SVD)."""
    out = []
    for k in range(count):
        pair = [2 * k, 2 * k + 1]
        _, _, vt = np.linalg.svd(basis[:, 2, pair], full_matrices=False)
        c = np.zeros(basis.shape[2])
        c[pair] = vt[-1]
        out.append(c)
    return out


SIZE = [RADIUS]       # mesh.size [m] (--size)


def _spec(coupling: str, prestress: bool) -> S.ComponentSpec:
    data = tomllib.loads((ROOT / "examples" / "extended_rod3d.toml").read_text())
    return S.parse(S.with_overrides(data, {
        "reduction.modes": 24, "reduction.fixed_interface_modes": 40, "mesh.size": SIZE[0],
        "output.prestress": prestress, "interfaces.O.coupling": coupling,
        "interfaces.A.coupling": coupling}))


def coefficients(beam: object) -> None:
    """Part 1: the test's quantity, rigid and averaging joint sections."""
    for coupling in ("rigid", "averaging"):
        body = to_body(build_component(_spec(coupling, True)))
        cs = _in_plane(body.node_basis)
        for name in ("O", "A"):
            c3 = body.interface_positions[body.interface_names.index(name)]
            c1 = beam.interface_positions[beam.interface_names.index(name)]
            kg3 = combine(body.geometric_stiffness, 3, omega=[0, 0, 1.0], centre=c3)
            kg1 = combine(beam.geometric_stiffness, 2, omega=[0, 0, 1.0], centre=c1)
            r3 = [(c @ kg3 @ c) / (c @ body.mass @ c) for c in cs]
            r1 = [kg1[j, j] / beam.mass[j, j] for j in range(2)]
            print(f"{coupling:9s} joints, rotation through {name}: 3D {r3[0]:+.5f} {r3[1]:+.5f}"
                  f"   1D {r1[0]:+.5f} {r1[1]:+.5f}   difference "
                  f"{r3[0] / r1[0] - 1:+.2%} {r3[1] / r1[1] - 1:+.2%}")


def local_split(beam: object) -> None:
    """Part 2: where the finite-element prestress of the rigid model departs from N/A."""
    import ufl
    from dolfinx import fem
    from dolfinx.fem.petsc import assemble_matrix, assemble_vector

    from fxcb.la_petsc import add_ghosts, factorize, matmul, owned_is, solve_restricted

    cm = build_component(_spec("rigid", False))
    phi = cm.full_modes
    cs = _in_plane(phi.reshape(-1, 3, phi.shape[1]))
    mass = cm.reduced.mass
    co = cm.coupled
    space = cm.space
    mat = material_of(cm.spec)
    lam, mu = mat.lame
    assert co.reference is not None
    iset = owned_is(co.k_hat, co.reference.basis().kept)
    k_r = co.k_hat.createSubMatrix(iset, iset)
    ksp = factorize(k_r, cm.spec.reduction.solver, prefix="bench_kg_")
    x = ufl.SpatialCoordinate(space.mesh)
    v, w = ufl.TestFunction(space), ufl.TrialFunction(space)
    b = assemble_vector(fem.form(mat.density * ufl.inner(ufl.as_vector([x[0], 0, 0]), v) * ufl.dx))
    add_ghosts(b)
    u_b = solve_restricted(ksp, co.t_mat, iset, b)     # the prestress stage's solve
    u0 = fem.Function(space)
    u0.x.array[:u_b.getLocalSize()] = u_b.getArray()
    u0.x.scatter_forward()
    eps = ufl.sym(ufl.grad(u0))
    sigma_fe = lam * ufl.tr(eps) * ufl.Identity(3) + 2 * mu * eps
    length = float(cm.spec.geometry.param("length"))
    s_xx = mat.density * (length**2 - x[0] ** 2) / 2
    sigma_1d = ufl.as_matrix([[s_xx, 0, 0], [0, 0, 0], [0, 0, 0]])
    r1 = np.array([beam.geometric_stiffness["rotation_xx"][j, j] / beam.mass[j, j]
                   for j in range(2)])

    def rayleigh(sigma: object, lo: float = -1.0, hi: float = 1.0) -> np.ndarray:
        inside = ufl.conditional(ufl.And(ufl.ge(x[0], lo), ufl.lt(x[0], hi)), 1.0, 0.0)
        kg = assemble_matrix(fem.form(inside * ufl.inner(ufl.dot(ufl.grad(w), sigma),
                                                         ufl.grad(v)) * ufl.dx))
        kg.assemble()
        red = phi.T @ matmul(kg, phi)
        kg.destroy()
        return np.array([(c @ red @ c) / (c @ mass @ c) for c in cs])

    fe, uni = rayleigh(sigma_fe), rayleigh(sigma_1d)
    print(f"rigid joints, b = x e_x: 1D beam {r1[0]:.5f} {r1[1]:.5f}; 3D with the FE "
          f"prestress {fe[0] / r1[0] - 1:+.3%} {fe[1] / r1[1] - 1:+.3%}; 3D with the uniaxial "
          f"N/A {uni[0] / r1[0] - 1:+.3%} {uni[1] / r1[1] - 1:+.3%}")
    edges = [0.0, 2 * RADIUS, X_A - 3 * RADIUS, X_A + 3 * RADIUS, length + 1e-9]
    names = ["within 2 r of the end face O", "the span", "within 3 r of the section A",
             "the overhang"]
    for name, lo, hi in zip(names, edges[:-1], edges[1:], strict=True):
        d = rayleigh(sigma_fe - sigma_1d, lo, hi) / r1
        print(f"  FE − uniaxial, {name:30s} x in [{lo:.4f}, {hi:.4f}): "
              f"{d[0]:+.3%} {d[1]:+.3%} of the 1D value")
    ksp.destroy()
    k_r.destroy()


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=float, default=RADIUS, help="mesh.size [m]")
    SIZE[0] = parser.parse_args().size
    print(f"mesh.size = {SIZE[0]:g} m")
    beam1d = beam_body("extended", "normal-modes", modes=6)
    coefficients(beam1d)
    local_split(beam1d)
