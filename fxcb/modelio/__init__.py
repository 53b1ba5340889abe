"""Model I/O: the versioned reduced-model file, XDMF mode shapes, atomic writes.

Only this package and the CLI touch files.
"""
from fxcb.modelio.body import SCHEMA_VERSION, UNITS, FlexibleBody
from fxcb.modelio.hdf5 import load, write

__all__ = ["SCHEMA_VERSION", "UNITS", "FlexibleBody", "load", "write"]
