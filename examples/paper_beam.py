"""The paper's extended beam (Fig. 2b) reduced with improved CB method 2, from Python.

Run:  .venv/bin/python examples/paper_beam.py
"""
import numpy as np

from fxcb import paper
from fxcb.beam1d import assemble, dof, paper_beam
from fxcb.reduce import improved_cb_2, normal_modes, static_response

beam = assemble(paper_beam())
n = beam.section.dofs
partition = paper.EXTENDED.partition(n)      # boundary: u, v, θ of nodes 1 (O) and 9 (A)
reference = paper.EXTENDED.reference(n)      # u1 = v1 = v9 = 0
model = improved_cb_2(beam.stiffness, beam.mass, partition, n_fixed=12, reference=reference)
exact = normal_modes(beam.stiffness, beam.mass, 4, reference)

print("improved CB 2 [Hz]:", np.round(model.frequencies_hz[:4], 2))
print("normal modes  [Hz]:", np.round(exact.frequencies_hz, 2))
q = static_response(model, paper.EXTENDED.load(n))
print(f"node 5 v = {q[dof(5, 'v')]:.4e} m, free end v = {q[dof(13, 'v')]:.4e} m")
