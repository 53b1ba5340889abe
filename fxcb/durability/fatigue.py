"""Rainflow counting and Palmgren–Miner damage, for one history or a whole field.

A scalar stress history y(t) (see :func:`fxcb.durability.stress.scalar_stress`) is
reduced to its exact reversals (turning points; the first and last samples count as
reversals, plateaus collapse, no load-class binning), whose closed cycles are found by
fatpack's four-point rainflow algorithm (ISO 12110-2, Amzallag et al. 1994).  The
residue (the open reversals left after one pass) is treated by ``residue``:

* ``"repeat"`` (default): the history is one repetition of a duty cycle; the residue is
  joined to itself (:func:`join_reversals`: the join re-filtered to exact reversals,
  not fatpack's ``concatenate_reversals``) and counted again, so every cycle closes
  and the damage is the damage per repetition;
* ``"half"``: ASTM E1049-85: each residue range counts as half a cycle.

Each cycle i of range Δσ_i and mean σ_m,i has amplitude S_a,i = Δσ_i/2; the
mean-stress correction (:func:`fxcb.durability.sn.equivalent_amplitude`) gives S_ar,i
and the S-N curve N_i = N(S_ar,i) (or N(2 S_ar,i) for a range curve).  Palmgren–Miner:

    D = Σ_i n_i / N_i         (n_i = 1 for a full cycle, ½ for a residue half cycle).

Fields are processed node block by node block (each block at most ``max_bytes`` with
its work arrays), so memory stays bounded for any number of nodes.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from fxcb.arrays import AnyArray, FloatArray, IndexArray
from fxcb.durability.sn import SNCurve, equivalent_amplitude
from fxcb.durability.stress import (
    DEFAULT_MAX_BYTES,
    DEFAULT_QUANTITY,
    chunk_size,
    history_chunks,
    scalar_stress,
)

RESIDUES: tuple[str, ...] = ("repeat", "half")

# Tensors per row block of the scalar-stress evaluation: its ~30 work arrays stay in
# the CPU cache (measured 2–3× faster than whole-block passes).
_CACHE_ELEMENTS = 8192


@dataclass(frozen=True)
class Cycles:
    """Rainflow cycles of one history.

    Attributes:
        ranges: (k,) Δσ [stress].
        means: (k,) σ_m [stress].
        counts: (k,) 1 for a full cycle, 0.5 for a half cycle [-].
    """

    ranges: FloatArray
    means: FloatArray
    counts: FloatArray

    @property
    def amplitudes(self) -> FloatArray:
        """(k,) S_a = Δσ/2 [stress]."""
        return 0.5 * self.ranges


@dataclass(frozen=True)
class FieldDamage:
    """Miner damage per node of a field history.

    Attributes:
        damage: (n_nodes,) D per node (per repetition for ``residue = "repeat"``) [-].
        peak: (n_nodes,) max_t |y| of the counted scalar stress [unit].
        cycles: (n_nodes,) number of counted cycles (half cycles count ½) [-].
        nodes: (n_nodes,) the node indices these rows belong to.
        quantity: the scalar stress counted.
        correction: the mean-stress correction.
        residue: "repeat" or "half".
        unit: the stress unit of ``peak`` (and of the curve used).
        n_steps: samples in the history.
    """

    damage: FloatArray
    peak: FloatArray
    cycles: FloatArray
    nodes: IndexArray
    quantity: str
    correction: str
    residue: str
    unit: str
    n_steps: int

    def hot_spots(self, count: int = 10) -> IndexArray:
        """Indices (into the rows) of the ``count`` most damaged nodes, worst first."""
        order = np.argsort(-self.damage, kind="stable")
        return order[:count]


def reversals(y: FloatArray) -> FloatArray:
    """The exact reversals of a history: first sample, every turning point, last sample
    (repeated values collapse to one).  (n,) → (k,), k ≤ n; a constant history gives
    its one value.
    """
    y = np.asarray(y, dtype=float).reshape(-1)
    if y.size == 0:
        return y
    keep = np.flatnonzero(np.diff(y) != 0.0) + 1
    z = np.concatenate([y[:1], y[keep]])
    if z.size < 3:
        return cast(FloatArray, z)
    dz = np.diff(z)
    turn = np.flatnonzero(dz[:-1] * dz[1:] < 0.0) + 1
    return cast(FloatArray, z[np.concatenate([[0], turn, [z.size - 1]])])


def join_reversals(first: FloatArray, second: FloatArray) -> FloatArray:
    """The exact reversals of ``first`` followed by ``second`` (two reversal sequences).

    Used instead of ``fatpack.concatenate_reversals`` (0.7.8), which keeps the wrong
    point at the join when the two directions around it disagree: where ``first``
    ends falling, the join falls further and ``second`` starts rising, it keeps
    ``first[-1]`` and drops the valley ``second[0]`` (``[0, 1, -1] + [-2, 3]`` gives
    ``[0, 1, -1, 3]``, not ``[0, 1, -2, 3]``), and it drops the valley ``first[-1]``
    where the join rises instead (mirror cases alike).  A residue joined to itself
    (``residue = "repeat"``) meets exactly this, and the lost range changes the cycles
    (``tests/durability/test_durability.py``).  Here the join is re-filtered with
    :func:`reversals`, which only compares neighbours: O(n), and exact by construction.

    Args:
        first: (n₁,) the first reversal sequence [stress].
        second: (n₂,) the reversal sequence that follows it [stress].

    Returns:
        (k,) the reversals of their concatenation, k ≤ n₁ + n₂.
    """
    return reversals(np.concatenate([np.asarray(first, float).reshape(-1),
                                     np.asarray(second, float).reshape(-1)]))


def _cycles_of_reversals(rev: FloatArray, residue: str) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(from, to, count) of the rainflow cycles of a reversal sequence."""
    import fatpack

    if rev.size < 2:
        empty = np.zeros(0)
        return empty, empty, empty
    closed, rest = fatpack.find_rainflow_cycles(rev)
    closed = np.asarray(closed, float).reshape(-1, 2)
    rest = np.asarray(rest, float).reshape(-1)
    if residue == "repeat":
        if rest.size >= 2:
            again, _ = fatpack.find_rainflow_cycles(join_reversals(rest, rest))
            again = np.asarray(again, float).reshape(-1, 2)
        else:
            again = np.zeros((0, 2))
        pairs = np.vstack([closed, again])
        counts = np.ones(pairs.shape[0])
    else:
        half = np.column_stack([rest[:-1], rest[1:]]) if rest.size >= 2 else np.zeros((0, 2))
        pairs = np.vstack([closed, half])
        counts = np.concatenate([np.ones(closed.shape[0]), np.full(half.shape[0], 0.5)])
    return pairs[:, 0], pairs[:, 1], counts


def _check_residue(residue: str) -> None:
    if residue not in RESIDUES:
        raise ValueError(f"fatigue.residue must be one of {', '.join(RESIDUES)}, got {residue!r}")


def rainflow(y: FloatArray, residue: str = "repeat") -> Cycles:
    """Rainflow cycles of a scalar history y (n,) [stress]."""
    _check_residue(residue)
    a, b, n = _cycles_of_reversals(reversals(y), residue)
    return Cycles(ranges=np.abs(b - a), means=0.5 * (a + b), counts=n)


def _cycle_damage(ranges: FloatArray, means: FloatArray, counts: FloatArray,
                  curve: SNCurve, correction: str) -> FloatArray:
    s_ar = equivalent_amplitude(0.5 * ranges, means, correction, curve)
    s = s_ar if curve.measure == "amplitude" else 2.0 * s_ar
    with np.errstate(divide="ignore"):
        return counts / curve.cycles_to_failure(s)


def damage(cycles: Cycles, curve: SNCurve, unit: str, correction: str = "none") -> float:
    """Palmgren–Miner D = Σ n_i / N_i of counted cycles whose stresses are in ``unit``
    (the curve is converted to it).
    """
    c = curve.in_unit(unit)
    return float(np.sum(_cycle_damage(cycles.ranges, cycles.means, cycles.counts, c, correction)))


def history_damage(y: FloatArray, curve: SNCurve, unit: str, correction: str = "none",
                   residue: str = "repeat") -> float:
    """Miner damage of one scalar history y (n,) [unit]."""
    return damage(rainflow(y, residue), curve, unit, correction)


def _block_damage(block: FloatArray, curve: SNCurve, correction: str,
                  residue: str) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(damage, peak, cycles) per column of a (n_steps, c) block (curve in its unit)."""
    c = block.shape[1]
    a_all, b_all, n_all, col = [], [], [], []
    for j in range(c):
        a, b, n = _cycles_of_reversals(reversals(block[:, j]), residue)
        a_all.append(a)
        b_all.append(b)
        n_all.append(n)
        col.append(np.full(a.size, j, dtype=np.int64))
    a, b, n = (np.concatenate(v) for v in (a_all, b_all, n_all))
    where = np.concatenate(col)
    d = _cycle_damage(np.abs(b - a), 0.5 * (a + b), n, curve, correction)
    peak = np.abs(block).max(axis=0) if block.shape[0] else np.zeros(c)
    return (np.bincount(where, weights=d, minlength=c).astype(np.float64), peak,
            np.bincount(where, weights=n, minlength=c).astype(np.float64))


def field_damage(history: Any, curve: SNCurve, unit: str, correction: str = "none",
                 residue: str = "repeat", quantity: str = "given",
                 max_bytes: int = DEFAULT_MAX_BYTES) -> FieldDamage:
    """Miner damage per node of a scalar field history.

    Args:
        history: (n_steps, n_nodes) scalar stress [unit]: a numpy array, a memory map
            or an h5py dataset (read one column block at a time).
        curve: the S-N curve (converted to ``unit``).
        unit: stress unit of ``history``.
        correction: mean-stress correction (:data:`fxcb.durability.sn.CORRECTIONS`).
        residue: "repeat" or "half" (module docstring).
        quantity: a label of what ``history`` holds, kept in the result.
        max_bytes: bound of one block with its work arrays.
    """
    _check_residue(residue)
    c = curve.in_unit(unit)
    n_steps, n_nodes = (int(v) for v in history.shape)
    step = chunk_size(n_steps, 1, max_bytes, temporaries=6)
    d, peak, cyc = np.zeros(n_nodes), np.zeros(n_nodes), np.zeros(n_nodes)
    for lo in range(0, n_nodes, step):
        hi = min(lo + step, n_nodes)
        block = np.asarray(history[:, lo:hi], dtype=float)
        d[lo:hi], peak[lo:hi], cyc[lo:hi] = _block_damage(block, c, correction, residue)
    return FieldDamage(damage=d, peak=peak, cycles=cyc, nodes=np.arange(n_nodes),
                       quantity=quantity, correction=correction, residue=residue,
                       unit=unit, n_steps=n_steps)


def modal_damage(shapes: FloatArray, q: FloatArray, curve: SNCurve, unit: str,
                 quantity: str = DEFAULT_QUANTITY, correction: str = "none",
                 residue: str = "repeat", nodes: IndexArray | None = None,
                 max_bytes: int = DEFAULT_MAX_BYTES) -> FieldDamage:
    """Miner damage per node from stress shapes and a modal coordinate history.

    σ(t) = Σ_j q_j(t) σ_j is formed one node block at a time
    (:func:`fxcb.durability.stress.history_chunks`), reduced to the scalar ``quantity``
    (:func:`fxcb.durability.stress.scalar_stress`), counted and summed; no block holds
    more than about ``max_bytes``.

    Args:
        shapes: (n_nodes, n_v, r) stress shapes [unit per unit q].
        q: (n_steps, r) modal coordinates.
        curve: the S-N curve (converted to ``unit``).
        unit: stress unit of ``shapes`` (the model's unit system, e.g. "Pa").
        quantity: scalar stress counted (default: abs-max principal).
        correction: mean-stress correction, as in :func:`field_damage`.
        residue: "repeat" or "half", as in :func:`field_damage`.
        nodes: optional node indices (default: all).
        max_bytes: bound of one block with its work arrays.
    """
    _check_residue(residue)
    c = curve.in_unit(unit)
    qq = np.atleast_2d(np.asarray(q, float))
    scalar_stress(np.zeros((1, np.asarray(shapes).shape[1])), quantity)   # validate early
    out_d, out_p, out_c, out_n = [], [], [], []
    for sel, block in history_chunks(shapes, qq, nodes, max_bytes):
        y = np.empty(block.shape[:2])
        rows = max(1, _CACHE_ELEMENTS // max(block.shape[1], 1))
        for t0 in range(0, block.shape[0], rows):          # cache-sized row blocks
            y[t0:t0 + rows] = scalar_stress(block[t0:t0 + rows], quantity)
        del block
        d, p, n = _block_damage(y, c, correction, residue)
        out_d.append(d)
        out_p.append(p)
        out_c.append(n)
        out_n.append(sel)
    def cat(v: list[AnyArray], dt: type = float) -> AnyArray:
        return np.concatenate(v) if v else np.zeros(0, dt)

    return FieldDamage(damage=cat(out_d), peak=cat(out_p), cycles=cat(out_c),
                       nodes=cat(out_n, np.int64), quantity=quantity, correction=correction,
                       residue=residue, unit=unit, n_steps=int(qq.shape[0]))
