"""Constrain: interface partitions and reference conditions."""
from fxcb.constrain.partition import Partition
from fxcb.constrain.reference import (
    ConstraintBasis,
    ReferenceConditions,
    fixed_dofs,
    linear_conditions,
    mean_axis,
)

__all__ = [
    "ConstraintBasis",
    "Partition",
    "ReferenceConditions",
    "fixed_dofs",
    "linear_conditions",
    "mean_axis",
]
