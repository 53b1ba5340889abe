"""Assemble: DOLFINx meshes and linear-elastic mass and stiffness operators."""
