"""
The paper's extended beam, improved Craig–Bampton method 2
==========================================================

The 12-element Euler–Bernoulli frame of Wang, Niu & Feng (Actuators 2023, 12, 65,
Table 1) with joints at O (x = 0) and A (x = 2L/3), reduced with improved CB method 2
(k = 12 fixed-interface modes) under the paper's reference conditions
u_O = v_O = v_A = 0. ``fxcb paper`` prints the same numbers for every method.

Stored values and their sources:

* frequencies: the paper's Table 4, normal modes of the simply supported basis
  (88.64, 209.40, 606.26, 1014.15 Hz); fxcb reproduces every nonzero frequency of
  Tables 2–4 within 0.06 % (the paper prints two decimals of a model whose own
  improved-CB values sit 0.034 % above its normal modes), so the check is 0.06 %;
* statics, 600 N at node 5: the Euler–Bernoulli closed forms P l³/(48 EI) at node 5
  and P l² c/(16 EI) at the free end (span l = 2L/3, overhang c = L/3); Hermite
  elements are nodally exact, the rest is modal truncation (0.2 % allowed).
"""
import matplotlib.pyplot as plt
import numpy as np

from fxcb import paper
from fxcb.beam1d import assemble, dof, paper_beam
from fxcb.reduce import improved_cb_2, static_response

beam = assemble(paper_beam())
n = beam.section.dofs
partition = paper.EXTENDED.partition(n)  # boundary: u, v, θ of nodes 1 and 9
reference = paper.EXTENDED.reference(n)  # u1 = v1 = v9 = 0
model = improved_cb_2(beam.stiffness, beam.mass, partition, n_fixed=12,
                      reference=reference)
f = model.frequencies_hz[:4]
print("improved CB 2 [Hz]:", np.round(f, 2))

# %%
# The frequencies against the paper's Table 4 (normal modes, simply supported).
TABLE4_HZ = np.array([88.64, 209.40, 606.26, 1014.15])  # paper, Table 4
rel = f / TABLE4_HZ - 1
print("relative difference to Table 4:", np.array2string(rel, precision=5))
assert np.all(np.abs(rel) < 6e-4), rel

# %%
# The static response to 600 N at node 5 against the closed forms.
s = paper_beam()
E, I, L, P = s.youngs_modulus, s.second_moment, s.length, 600.0
span, overhang = 2 * L / 3, L / 3
closed = {"node 5": -P * span**3 / (48 * E * I),
          "free end": P * span**2 * overhang / (16 * E * I)}
q = static_response(model, paper.EXTENDED.load(n))
got = {"node 5": q[dof(5, "v")], "free end": q[dof(13, "v")]}
for where in closed:
    print(f"{where}: v = {got[where]:+.4e} m, "
          f"closed form {closed[where]:+.4e} m "
          f"({got[where] / closed[where] - 1:+.3%})")
    assert abs(got[where] / closed[where] - 1) < 2e-3

# %%
# The first four frequencies converge from above as k grows (Rayleigh–Ritz).
ks = np.arange(2, 21)
fk = np.array([
    improved_cb_2(beam.stiffness, beam.mass, partition, n_fixed=int(k),
                  reference=reference).frequencies_hz[:4]
    for k in ks])
fig, ax = plt.subplots(figsize=(6, 3.5))
for j in range(4):
    ax.semilogy(ks, fk[:, j] / TABLE4_HZ[j] - 1 + 1e-7, "o-", ms=3,
                label=f"mode {j + 1}")
ax.set_xlabel("fixed-interface modes k")
ax.set_ylabel("f / f(Table 4) − 1")
ax.legend()
fig.tight_layout()
assert np.all(np.diff(fk[:, 0]) <= 1e-9 * fk[0, 0])     # never rises with k
