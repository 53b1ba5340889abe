"""
A plane-stress rod through the whole pipeline
=============================================

gmsh meshes a 2D rod (P2 triangles), DOLFINx assembles K and M, the end sections are
tied rigidly to interface nodes O and B, and improved CB method 2 reduces it under
u_O = v_O = v_B = 0 (simply supported). ``fxcb reduce examples/simply_supported_rod2d.toml``
runs the same pipeline on a finer mesh.

Stored values and their sources: the simply supported Euler–Bernoulli beam,
f_n = (n² π / 2 L²) √(EI / ρA) with A = h t, I = t h³ / 12, and its first-order
Timoshenko correction (shear and rotary inertia), f_n / f_n,EB − 1 ≈
−½ (n π r_g / L)² (1 + E / (κ G)) with r_g = h / √12, E / G = 2 (1 + ν) and κ = 5/6
(Timoshenko & Young, *Vibration problems in engineering*): −0.025 % for mode 1,
−0.39 % for mode 4. Checks: within 0.5 % of Euler–Bernoulli, and within 0.05 % of
the Timoshenko estimate (what is left is the coarse mesh and the neglected
higher-order terms of the estimate).
"""
import math

import matplotlib.pyplot as plt
import numpy as np

from fxcb.pipeline.component import build_component
from fxcb.spec import parse

L, h, t = 0.4572, 5.499e-3, 5.759e-3
E, nu, rho = 2.068e11, 0.3, 7840.0
spec = parse({
    "name": "gallery_rod2d",
    "geometry": {"kind": "rod2d", "length": L, "height": h, "thickness": t},
    "mesh": {"size": 2.75e-3, "order": 2},
    "material": {"youngs_modulus": E, "poissons_ratio": nu, "density": rho},
    "interfaces": {"O": {"at": [0.0, 0.0]}, "B": {"at": [L, 0.0]}},
    "reference": {"conditions": ["O.ux", "O.uy", "B.uy"]},
    "reduction": {"method": "improved-cb-2", "fixed_interface_modes": 12,
                  "modes": 6},
    "output": {"file": "gallery_rod2d.h5", "xdmf": False},
})
cm = build_component(spec)
f = np.asarray(cm.reduced.frequencies_hz)
print("fxcb [Hz]:", np.round(f, 2))

# %%
# The bending frequencies against Euler–Bernoulli. The rod's modes include axial
# ones (the first near c / 2L ≈ 5.6 kHz), so each beam frequency is
# matched with the nearest computed one.
A, I = h * t, t * h**3 / 12
beam = np.array([k * k * math.pi / (2 * L * L) * math.sqrt(E * I / (rho * A))
                 for k in range(1, 5)])
near = np.array([f[np.argmin(np.abs(f - b))] for b in beam])
rel = near / beam - 1
for k, (fb, fe, r) in enumerate(zip(beam, near, rel, strict=True), 1):
    print(f"mode {k}: fxcb {fe:9.2f} Hz, "
          f"Euler–Bernoulli {fb:9.2f} Hz, {r:+.3%}")
assert np.all(np.abs(rel) < 5e-3), rel
kappa, rg = 5 / 6, h / math.sqrt(12)
shear = 1 + 2 * (1 + nu) / kappa          # 1 + E / (κ G)
timoshenko = np.array([-0.5 * (k * math.pi * rg / L) ** 2 * shear
                       for k in range(1, 5)])
print("Timoshenko estimate of the difference [%]:",
      np.array2string(100 * timoshenko, precision=3))
assert np.all(np.abs(rel - timoshenko) < 5e-4), rel - timoshenko

fig, ax = plt.subplots(figsize=(6, 3.5))
ax.plot(range(1, 5), 100 * rel, "o-", label="fxcb")
ax.plot(range(1, 5), 100 * timoshenko, "x--", label="Timoshenko, first order")
ax.legend(loc="upper right")
ax.axhline(0, color="grey", lw=0.8)
ax.set_xlabel("bending mode")
ax.set_ylabel("fxcb / Euler–Bernoulli − 1 [%]")
fig.tight_layout()
