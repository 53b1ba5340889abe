"""fxcb: Craig–Bampton reduced flexible-body models with reference conditions.

Pipeline: geometry → assemble → constrain → reduce → modelio → scene → cli.
"""
__version__ = "0.1.0"
