"""
Rainflow counting and Miner's rule on a two-level history
=========================================================

``fxcb fatigue`` forms the stress history of every node from the model's stress
shapes and a modal history, counts it by rainflow and sums Palmgren–Miner damage on
an S-N curve. The counting and the sum are :mod:`fxcb.durability` (numpy and
fatpack, no mesh needed); this example runs them on one scalar history: 200 fully
reversed cycles of amplitude 400 MPa, then 5000 of 250 MPa, repeated as a block.

The S-N curve is ``examples/durability/sn_steel.toml``'s (Basquin slope 5 through
330 MPa at N_k = 10⁶, slope 15 below the knee), without its mean-stress correction
(the cycles are fully reversed, so Goodman would change nothing).

Stored values and their source: the closed-form Miner sum
D = n₁ / N(S₁) + n₂ / N(S₂) with N(S) = N_k (S_k / S)^m, m = 5 above the knee and
15 below it; rainflow of this history counts exactly n₁ and n₂ cycles, so the
check is to round-off (1e-9).
"""
import matplotlib.pyplot as plt
import numpy as np

from fxcb.durability.fatigue import history_damage, rainflow
from fxcb.durability.sn import SNCurve

curve = SNCurve(slope=5.0, reference_stress=330.0, reference_cycles=1e6,
                unit="MPa", measure="amplitude", knee_cycles=1e6,
                slope_after_knee=15.0)
n1, s1, n2, s2 = 200, 400.0, 5000, 250.0
y = np.concatenate([np.tile([s1, -s1], n1), np.tile([s2, -s2], n2)])

cycles = rainflow(y, residue="repeat")
amplitudes = cycles.ranges / 2
for s in (s1, s2):
    count = cycles.counts[np.isclose(amplitudes, s)].sum()
    print(f"amplitude {s:5.0f} MPa: {count:g} cycles")

# %%
# Miner's sum against the closed form.
def cycles_to_failure(s):
    """N(S) of the two-slope Basquin curve (knee at 330 MPa, 10⁶ cycles)."""
    return 1e6 * (330.0 / s) ** (5.0 if s >= 330.0 else 15.0)


closed = n1 / cycles_to_failure(s1) + n2 / cycles_to_failure(s2)
d = history_damage(y, curve, "MPa")
print(f"damage per block: {d:.6e} "
      f"(closed form {closed:.6e}, {d / closed - 1:+.1e})")
assert abs(d / closed - 1) < 1e-9

s = np.geomspace(100, 600, 200)
fig, ax = plt.subplots(figsize=(6, 3.5))
ax.loglog(curve.cycles_to_failure(s), s, label="S-N curve (sn_steel.toml)")
ax.loglog([cycles_to_failure(s1), cycles_to_failure(s2)], [s1, s2], "o",
          label="the two levels")
ax.set_xlabel("cycles to failure N")
ax.set_ylabel("stress amplitude S [MPa]")
ax.legend()
fig.tight_layout()
