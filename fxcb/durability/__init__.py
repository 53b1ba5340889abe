"""Durability: stress histories from modal stress shapes, S-N curves and fatigue damage.

Pure numpy/scipy (plus fatpack for the rainflow counting and the endurance curves): it
works on a loaded model file, without DOLFINx.  The package imports nothing else from
fxcb but the shared TOML reader (:mod:`fxcb.tomlread`), so any layer may use it.

* :mod:`fxcb.durability.stress`: σ(t) = Σ_j q_j(t) σ_j, node chunks of a bounded size;
  von Mises, principal stresses and the scalar stresses used for counting;
* :mod:`fxcb.durability.sn`: :class:`~fxcb.durability.sn.SNCurve` (Basquin, knee,
  second slope, endurance limit, units) and the mean-stress corrections;
* :mod:`fxcb.durability.fatigue`: exact reversals, rainflow cycles (fatpack),
  Palmgren–Miner damage of one history or, chunk by chunk, of a whole field;
* :mod:`fxcb.durability.superpose`: σ(t) = Σ_i L_i(t) σ_i, unit load cases combined
  into a load history (quasi-static superposition).
"""
