"""The interface surface's rank test is free of the length unit and of the part's
size: G = Σ w RᵀR mixes translations (~1) and rotations (~ℓ², ℓ the lever arm), so a
test relative to its largest eigenvalue refused a rigid coupling on a 0.2 mm face (the
rotational eigenvalues ~ℓ² fell below 1e-10).  Reference: a face of 14 nodes that
determines every rigid motion at any size, and a line of nodes that cannot determine
the rotation about itself at any size."""
from __future__ import annotations

import numpy as np
import pytest

from fxcb.constrain.interfaces import InterfaceSurface


def _face(scale: float) -> np.ndarray:
    y, z = np.meshgrid(np.linspace(-0.01, 0.01, 7), np.linspace(-0.006, 0.006, 2))
    return scale * np.column_stack([np.zeros(y.size), y.ravel(), z.ravel()])


@pytest.mark.parametrize("scale", [1.0, 1e-3, 1e-6, 1e3])
@pytest.mark.parametrize("coupling", ["rigid", "averaging"])
def test_a_face_carries_a_coupling_at_any_size(scale, coupling):
    x = _face(scale)
    s = InterfaceSurface("root", coupling, np.arange(len(x)), x, x.mean(axis=0))
    assert s.gram().shape == (6, 6)


@pytest.mark.parametrize("scale", [1.0, 1e-3, 1e3])
def test_a_line_of_nodes_cannot_carry_the_rotation_about_it(scale):
    x = scale * np.column_stack([np.zeros(7), np.linspace(-0.01, 0.01, 7), np.zeros(7)])
    with pytest.raises(ValueError, match="interfaces.edge: 7 mesh nodes are too few.*ry"):
        InterfaceSurface("edge", "rigid", np.arange(7), x, x.mean(axis=0))
