"""The array types of fxcb's signatures, defined once.

``FloatArray`` is a real array of any shape (double precision unless a docstring says
otherwise: stress shapes may be stored in ``output.stress_precision``); ``IndexArray``
holds DOF, node, cell or row indices (DOLFINx gives int32, numpy int64: either);
``BoolArray`` is a mask.  Shapes and units are given by each function's docstring.
"""
from __future__ import annotations

from typing import Any, TypeAlias

import numpy as np
from numpy.typing import NDArray

FloatArray: TypeAlias = NDArray[np.float64]
IndexArray: TypeAlias = NDArray[np.integer[Any]]
BoolArray: TypeAlias = NDArray[np.bool_]
#: an array whose dtype the function does not fix (e.g. passed through unchanged)
AnyArray: TypeAlias = NDArray[Any]
