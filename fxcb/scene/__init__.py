"""Scenes: simulate a reduced flexible body with only the effects the scene calls for.

``spec`` parses the scene TOML; ``run`` selects the effects and integrates (fixed
frame: piecewise-exact decoupled modes, :mod:`fxcb.scene.modal`; rotating frame:
the floating-frame terms of :mod:`fxcb.scene.rotating`, imported only then), with
``effects`` (what is included and why), ``forcing`` (loads, gravity, base
acceleration), ``rotating_run`` (the rotating-frame integration) and ``outputs``;
``beam`` wraps the paper's 1D beam as a model; ``paper`` reproduces the paper's
dynamic responses.  No module here writes files (the CLI does).
"""
from fxcb.scene.spec import Scene, load, parse

__all__ = ["Scene", "load", "parse"]
