"""Reproduction of the paper's beam example (Sections 4–5, Tables 2–4, statics).

Computes everything in memory and returns plain dictionaries; writing files is the
CLI's job.  The paper's values come from ``fxcb/data/paper_beam.json`` (transcribed
from Wang, Niu & Feng 2023).

Settings the paper does not state, chosen here and reported in the output:

* six modes for the normal-mode bases and the truncated free-free CB basis (the
  tables list six frequencies); the improved CB bases keep all n_b − 3 + k
  orthogonal modes, so that methods 1 and 2 span the same space;
* k = 12 fixed-interface modes for every CB basis (twice the retained count; the
  convergence study shows the first six CB frequencies within 0.02 % of the
  all-modes limit at this k).  On the extended beam modes 12 and 13 of the
  fixed-interface problem coincide, so 13 are kept (a truncation never splits a
  repeated frequency);
* a 600 N transverse load (−y) at node 7 (simply supported) or node 5 (extended),
  which reproduces the three converged displacements the paper gives.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources
from typing import Any, cast

import numpy as np

from fxcb.arrays import FloatArray
from fxcb.beam1d import BeamModel, assemble, dof, node_dofs, paper_beam
from fxcb.constrain import Partition, ReferenceConditions, fixed_dofs
from fxcb.reduce import (
    ReducedModel,
    cb_orthogonal,
    constrained_static_response,
    craig_bampton,
    floating_frame_static_response,
    improved_cb_1,
    improved_cb_2,
    normal_modes,
    static_response,
)

N_MODES = 6
N_FIXED = 12
LOAD_N = 600.0


def reference_values() -> dict[str, Any]:
    """The paper's numbers (``fxcb/data/paper_beam.json``)."""
    text = resources.files("fxcb.data").joinpath("paper_beam.json").read_text()
    return cast(dict[str, Any], json.loads(text))


@dataclass(frozen=True)
class Configuration:
    """One of the paper's two joint layouts (Fig. 2)."""

    name: str
    joint_nodes: tuple[int, int]
    load_node: int

    def partition(self, n: int) -> Partition:
        """Boundary = all three DOFs of both joint nodes (Eq. 32)."""
        dofs, labels = [], []
        for node in self.joint_nodes:
            dofs += list(node_dofs(node))
            labels += [f"u{node}", f"v{node}", f"theta{node}"]
        return Partition.from_boundary(n, dofs, labels)

    def reference(self, n: int) -> ReferenceConditions:
        """u_O = v_O = v_A = 0 (Section 4)."""
        o, a = self.joint_nodes
        return fixed_dofs(n, [dof(o, "u"), dof(o, "v"), dof(a, "v")],
                          [f"u{o}", f"v{o}", f"v{a}"], name="simply-supported")

    def load(self, n: int) -> FloatArray:
        """The configuration's static load vector (n,) [N]."""
        f = np.zeros(n)
        f[dof(self.load_node, "v")] = -LOAD_N
        return f


SIMPLY_SUPPORTED = Configuration("simply_supported", (1, 13), 7)
EXTENDED = Configuration("extended", (1, 9), 5)


@dataclass(frozen=True)
class Bases:
    """The reduced models of one configuration."""

    normal_free_free: ReducedModel
    normal_supported: ReducedModel
    cb_free_free: ReducedModel
    cb_free_free_orthogonal: ReducedModel
    improved_1: ReducedModel
    improved_2: ReducedModel


def bases(beam: BeamModel, config: Configuration, n_fixed: int = N_FIXED,
          n_modes: int = N_MODES) -> Bases:
    """The reduced models of every method for one configuration of the paper's beam."""
    k, m, n = beam.stiffness, beam.mass, beam.section.dofs
    part, ref = config.partition(n), config.reference(n)
    return Bases(
        normal_free_free=normal_modes(k, m, n_modes),
        normal_supported=normal_modes(k, m, n_modes, ref),
        cb_free_free=craig_bampton(k, m, part, n_fixed),
        cb_free_free_orthogonal=cb_orthogonal(k, m, part, n_fixed, n_modes),
        improved_1=improved_cb_1(k, m, part, n_fixed, ref),
        improved_2=improved_cb_2(k, m, part, n_fixed, ref),
    )


def _hz(model: ReducedModel, count: int) -> list[float]:
    return [float(f) for f in model.frequencies_hz[:count]]


def statics(beam: BeamModel, config: Configuration, b: Bases) -> dict[str, FloatArray]:
    """Displacement fields q (n,) [m, rad] under the configuration's load, per basis.

    The free-free CB basis has no static solution of its own (three rigid modes); two
    readings of "joints at O and A" are computed:

    * ``cb_free_free``: the joints as constraints on the modal coordinates of the
      truncated free-free basis (its rigid modes stand in for the reference
      coordinates);
    * ``cb_free_free_reference_frame_only``: the joints fix the reference frame only
      (rigid coordinates held), and the elastic modes deform freely.
    """
    n = beam.section.dofs
    f = config.load(n)
    joints = config.reference(n)
    return {
        "normal_mode": static_response(b.normal_supported, f),
        "improved_cb_method1": static_response(b.improved_1, f),
        "improved_cb_method2": static_response(b.improved_2, f),
        "cb_free_free": constrained_static_response(b.cb_free_free_orthogonal, joints, f),
        "cb_free_free_reference_frame_only": floating_frame_static_response(
            b.cb_free_free_orthogonal, f),
    }


def closed_form_statics(beam: BeamModel) -> dict[str, float]:
    """Euler–Bernoulli: simply supported mid-span v = −P L³/(48 EI); extended beam
    (span l = 2L/3, overhang c = L/3, load at mid-span) v_mid = −P l³/(48 EI) and
    free-end v = +P l² c/(16 EI).
    """
    s = beam.section
    ei = s.youngs_modulus * s.second_moment
    l, c = 2.0 * s.length / 3.0, s.length / 3.0
    return {
        "simply_supported_mid_node_v": -LOAD_N * s.length**3 / (48.0 * ei),
        "extended_node5_v": -LOAD_N * l**3 / (48.0 * ei),
        "extended_free_end_v": LOAD_N * l**2 * c / (16.0 * ei),
    }


@dataclass(frozen=True)
class PaperRun:
    """Everything ``fxcb paper`` reports."""

    tables: dict[str, Any]
    fields: dict[str, dict[str, FloatArray]]
    beam: BeamModel


def run(n_fixed: int = N_FIXED) -> PaperRun:
    """Compute Tables 2–4 and the static responses."""
    ref = reference_values()
    beam = assemble(paper_beam())
    n = beam.section.dofs
    ss, ext = bases(beam, SIMPLY_SUPPORTED, n_fixed), bases(beam, EXTENDED, n_fixed)

    def length(table: str, column: str) -> int:
        return len(ref[table][column])

    t2 = "table2_simply_supported_hz"
    t3 = "table3_extended_hz"
    t4 = "table4_extended_hz"
    tables: dict[str, Any] = {
        t2: {
            "cb_free_free": _hz(ss.cb_free_free, length(t2, "cb_free_free")),
            "normal_mode_free_free": _hz(ss.normal_free_free, length(t2, "normal_mode_free_free")),
            "normal_mode_simply_supported": _hz(ss.normal_supported,
                                                length(t2, "normal_mode_simply_supported")),
        },
        t3: {
            "cb_free_free": _hz(ext.cb_free_free, length(t3, "cb_free_free")),
            "normal_mode_free_free": _hz(ext.normal_free_free, length(t3, "normal_mode_free_free")),
            "normal_mode_simply_supported": _hz(ext.normal_supported,
                                                length(t3, "normal_mode_simply_supported")),
        },
        t4: {
            "cb_free_free": _hz(ext.cb_free_free, length(t4, "cb_free_free")),
            "improved_cb_method1_simply_supported": _hz(
                ext.improved_1, length(t4, "improved_cb_method1_simply_supported")),
            "improved_cb_method2_simply_supported": _hz(
                ext.improved_2, length(t4, "improved_cb_method2_simply_supported")),
            "normal_mode_free_free": _hz(ext.normal_free_free, length(t4, "normal_mode_free_free")),
            "normal_mode_simply_supported": _hz(ext.normal_supported,
                                                length(t4, "normal_mode_simply_supported")),
        },
    }
    ss_q, ext_q = statics(beam, SIMPLY_SUPPORTED, ss), statics(beam, EXTENDED, ext)
    mid, n5, tip = dof(7, "v"), dof(5, "v"), dof(13, "v")
    tables["statics"] = {
        "load_n": LOAD_N,
        "simply_supported_mid_node_v": {k: float(q[mid]) for k, q in ss_q.items()},
        "extended_node5_v": {k: float(q[n5]) for k, q in ext_q.items()},
        "extended_free_end_v": {k: float(q[tip]) for k, q in ext_q.items()},
        "closed_form": closed_form_statics(beam),
    }
    tables["settings"] = {
        "elements": beam.section.elements,
        "dofs": n,
        "retained_modes": N_MODES,
        "fixed_interface_modes": n_fixed,
        "fixed_interface_modes_kept": int(ext.improved_2.fixed_interface_omega2.size),
        "cb_boundary": {"simply_supported": "nodes 1, 13 (u, v, theta)",
                        "extended": "nodes 1, 9 (u, v, theta)"},
        "reference_conditions": {"simply_supported": "u1 = v1 = v13 = 0",
                                 "extended": "u1 = v1 = v9 = 0"},
    }
    tables["verification"] = {
        f"{cfg}.{name}": [c.as_dict() for c in getattr(bs, name).checks]
        for cfg, bs in (("simply_supported", ss), ("extended", ext))
        for name in Bases.__dataclass_fields__
    }
    return PaperRun(tables=tables, fields={"simply_supported": ss_q, "extended": ext_q},
                    beam=beam)


def convergence(max_fixed: int | None = None, count: int = 4) -> dict[str, Any]:
    """First ``count`` frequencies against the number k of fixed-interface modes, for
    improved CB (method 2) and original free-free CB on the extended beam, with the
    normal-mode limits they approach from above (Rayleigh–Ritz).
    """
    beam = assemble(paper_beam())
    k, m, n = beam.stiffness, beam.mass, beam.section.dofs
    part, ref = EXTENDED.partition(n), EXTENDED.reference(n)
    n_int = part.n_interior
    ks = list(range(0, (n_int if max_fixed is None else max_fixed) + 1))
    improved = [improved_cb_2(k, m, part, kk, ref).frequencies_hz[:count].tolist()
                for kk in ks if 3 + kk >= count]
    ks_imp = [kk for kk in ks if 3 + kk >= count]
    free = [craig_bampton(k, m, part, kk).frequencies_hz[3:3 + count].tolist()
            for kk in ks if 6 + kk >= 3 + count]
    ks_free = [kk for kk in ks if 6 + kk >= 3 + count]
    return {
        "k_improved": ks_imp,
        "improved_cb_method2_hz": improved,
        "normal_mode_simply_supported_hz": normal_modes(k, m, count, ref).frequencies_hz.tolist(),
        "k_free_free": ks_free,
        "cb_free_free_flexible_hz": free,
        "normal_mode_free_free_flexible_hz": normal_modes(k, m, 3 + count).frequencies_hz[3:].tolist(),
    }
