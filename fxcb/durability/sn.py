"""S-N (Wöhler) curves and mean-stress corrections.

Basquin's law through a reference point (N_ref, S_ref), slope m:

    N(S) = N_ref (S_ref / S)^m                      for S ≥ S_k (or without a knee),

with an optional knee at N_k, S_k = S_ref (N_ref / N_k)^(1/m), below which either a
second slope m₂ holds,

    N(S) = N_k (S_k / S)^m₂                         for S < S_k,

or (no m₂) the knee is an endurance limit, N = ∞; an optional endurance limit S_e
(cut-off) gives N = ∞ for S < S_e in every case.  S is the stress amplitude
(``measure = "amplitude"``, materials data: S_a = Δσ/2) or the range
(``measure = "range"``, e.g. welded details) of a cycle, in ``unit``.  Cycles at
S = S_e or S = S_k count with the curve's value there (the cut-off is strict).

Mean-stress corrections give the equivalent fully reversed amplitude S_ar of a cycle
with amplitude S_a and mean S_m (S_u: ultimate strength; σ'_f: true fracture strength):

* ``none``:    S_ar = S_a;
* ``goodman``: S_ar = S_a / (1 − S_m/S_u);
* ``gerber``:  S_ar = S_a / (1 − (S_m/S_u)²);
* ``morrow``:  S_ar = S_a / (1 − S_m/σ'_f);
* ``swt``:     S_ar = √(S_max S_a), S_max = S_m + S_a; cycles with S_max ≤ 0 do no damage.

Goodman, Gerber and Morrow give compressive means no credit (S_m < 0 is taken as 0,
the conservative practice); S_m ≥ S_u (resp. σ'_f) gives S_ar = ∞ (failure in one
cycle).  The equivalent range is 2 S_ar.  The curves and corrections are evaluated with
fatpack (its endurance curves and stress correctors; Gerber is not in fatpack).
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from fxcb.arrays import FloatArray

#: Stress units understood, with their factor to Pa.
STRESS_UNITS: dict[str, float] = {"Pa": 1.0, "kPa": 1e3, "MPa": 1e6, "GPa": 1e9}

CORRECTIONS: tuple[str, ...] = ("none", "goodman", "gerber", "morrow", "swt")
MEASURES: tuple[str, ...] = ("amplitude", "range")


def _positive(name: str, value: float | None, optional: bool = False) -> None:
    if value is None and optional:
        return
    if value is None or not isinstance(value, numbers.Real) or isinstance(value, bool) \
            or not math.isfinite(value) or value <= 0:
        raise ValueError(f"sn.{name} must be a positive number, got {value!r}")


@dataclass(frozen=True)
class SNCurve:
    """A Basquin S-N curve with optional knee, second slope and endurance limit.

    Attributes:
        slope: Basquin exponent m (N S^m = const above the knee) [-].
        reference_stress: S_ref at ``reference_cycles`` [unit], amplitude or range.
        reference_cycles: N_ref [cycles].
        unit: stress unit of every stress of the curve ("Pa", "kPa", "MPa", "GPa").
        measure: "amplitude" (S = Δσ/2) or "range" (S = Δσ).
        knee_cycles: N_k of the knee, or None (one slope everywhere).
        slope_after_knee: m₂ below the knee; None with a knee: N = ∞ below S_k.
        endurance_limit: S_e [unit]; stresses below it do no damage; None: none.
        ultimate_strength: S_u [unit] for Goodman and Gerber.
        fracture_strength: σ'_f [unit] for Morrow.
    """

    slope: float
    reference_stress: float
    reference_cycles: float
    unit: str
    measure: str = "amplitude"
    knee_cycles: float | None = None
    slope_after_knee: float | None = None
    endurance_limit: float | None = None
    ultimate_strength: float | None = None
    fracture_strength: float | None = None

    def __post_init__(self) -> None:
        _positive("slope", self.slope)
        _positive("reference_stress", self.reference_stress)
        _positive("reference_cycles", self.reference_cycles)
        for name in ("knee_cycles", "slope_after_knee", "endurance_limit",
                     "ultimate_strength", "fracture_strength"):
            _positive(name, getattr(self, name), optional=True)
        if self.unit not in STRESS_UNITS:
            raise ValueError(f"sn.unit must be one of {', '.join(STRESS_UNITS)}, "
                             f"got {self.unit!r}")
        if self.measure not in MEASURES:
            raise ValueError(f"sn.measure must be one of {', '.join(MEASURES)}, "
                             f"got {self.measure!r}")
        if self.slope_after_knee is not None and self.knee_cycles is None:
            raise ValueError("sn.slope_after_knee needs sn.knee_cycles")

    @property
    def knee_stress(self) -> float | None:
        """S_k = S_ref (N_ref / N_k)^(1/m) [unit], or None without a knee."""
        if self.knee_cycles is None:
            return None
        return float(self.reference_stress
                     * (self.reference_cycles / self.knee_cycles) ** (1 / self.slope))

    def in_unit(self, unit: str) -> SNCurve:
        """The same curve with its stresses expressed in ``unit``."""
        if unit not in STRESS_UNITS:
            raise ValueError(f"stress unit must be one of {', '.join(STRESS_UNITS)}, "
                             f"got {unit!r}")
        f = STRESS_UNITS[self.unit] / STRESS_UNITS[unit]

        def conv(v: float | None) -> float | None:
            return None if v is None else v * f

        return replace(self, unit=unit, reference_stress=self.reference_stress * f,
                       endurance_limit=conv(self.endurance_limit),
                       ultimate_strength=conv(self.ultimate_strength),
                       fracture_strength=conv(self.fracture_strength))

    def _fatpack(self) -> Any:
        """The fatpack endurance curve of this curve (fatpack has no type hints)."""
        import fatpack

        m, s_ref, n_ref = float(self.slope), float(self.reference_stress), float(self.reference_cycles)
        if self.knee_cycles is None:
            if self.endurance_limit is None:
                curve = fatpack.LinearEnduranceCurve(s_ref)
                curve.Nc, curve.m = n_ref, m
                return curve
            # One slope with a cut-off: a trilinear curve whose knee and cut-off
            # both sit at S_e.
            n_e = n_ref * (s_ref / self.endurance_limit) ** m
            curve = fatpack.TriLinearEnduranceCurve(s_ref)
            curve.Nc, curve.m1, curve.m2, curve.Nd, curve.Nl = n_ref, m, m, n_e, n_e
            return curve
        n_k = float(self.knee_cycles)
        m2 = float(self.slope_after_knee) if self.slope_after_knee is not None else m
        s_k = s_ref * (n_ref / n_k) ** (1 / m)             # = self.knee_stress
        if self.slope_after_knee is None:
            s_cut = max(s_k, self.endurance_limit or 0.0)
        else:
            s_cut = self.endurance_limit
        if s_cut is None:
            curve = fatpack.BiLinearEnduranceCurve(s_ref)
            curve.Nc, curve.m1, curve.m2, curve.Nd = n_ref, m, m2, n_k
            return curve
        # N at the cut-off on the curve (the second segment if below the knee; a cut-off
        # at or above the knee makes the second slope irrelevant).
        if s_cut >= s_k:
            m2, n_l = m, n_ref * (s_ref / s_cut) ** m
        else:
            n_l = n_k * (s_k / s_cut) ** m2
        curve = fatpack.TriLinearEnduranceCurve(s_ref)
        curve.Nc, curve.m1, curve.m2, curve.Nd, curve.Nl = n_ref, m, m2, n_k, n_l
        return curve

    def cycles_to_failure(self, stress: FloatArray) -> FloatArray:
        """N(S) [cycles] for stresses S (amplitude or range per ``measure``) [unit];
        ∞ where the curve gives no damage, 0 for S = ∞.
        """
        s = np.asarray(stress, dtype=float)
        flat = s.reshape(-1)
        out = np.full(flat.shape, np.inf)
        finite = np.isfinite(flat) & (flat > 0)
        if np.any(finite):
            out[finite] = self._fatpack().get_endurance(flat[finite])
        out[np.isposinf(flat)] = 0.0
        return out.reshape(s.shape)


def equivalent_amplitude(amplitude: FloatArray, mean: FloatArray, correction: str,
                         curve: SNCurve | None = None) -> FloatArray:
    """The equivalent fully reversed amplitude S_ar of cycles (amplitude S_a, mean S_m,
    same unit as ``curve``), by the module's correction formulas.

    Raises:
        ValueError: unknown correction, or the strength it needs is not in the curve.
    """
    import fatpack

    sa = np.asarray(amplitude, float)
    sm = np.broadcast_to(np.asarray(mean, float), sa.shape)
    if correction not in CORRECTIONS:
        raise ValueError(f"sn.mean_stress_correction must be one of {', '.join(CORRECTIONS)}, "
                         f"got {correction!r}")
    if correction == "none":
        return sa.copy()
    if correction == "swt":
        smax = sm + sa
        out = np.zeros_like(sa)
        ok = (smax > 0) & (sa > 0)
        if np.any(ok):   # fatpack works on ranges: Δσ_eq = √(2 S_max Δσ) = 2 S_ar
            out[ok] = 0.5 * fatpack.find_swt_equivalent_stress(2.0 * sa[ok], sm[ok])
        return out
    key = "fracture_strength" if correction == "morrow" else "ultimate_strength"
    strength = getattr(curve, key, None) if curve is not None else None
    if strength is None:
        raise ValueError(f"sn.{key}: the {correction} mean-stress correction needs it")
    pos = np.maximum(sm, 0.0)
    ratio = pos / strength
    out = np.full_like(sa, np.inf)
    ok = ratio < 1.0
    if correction == "gerber":
        out[ok] = sa[ok] / (1.0 - ratio[ok] ** 2)
    else:   # goodman, morrow: S_a / (1 − S_m / S)
        fn = fatpack.find_morrow_equivalent_stress if correction == "morrow" \
            else fatpack.find_goodman_equivalent_stress
        out[ok] = fn(sa[ok], pos[ok], strength)
    out[sa == 0] = 0.0
    return out


def from_table(table: Any) -> tuple[SNCurve, str]:
    """The S-N curve and mean-stress correction of an ``[sn]`` TOML table.

    Keys (stresses in ``unit``; any other key is an error naming it)::

        [sn]
        unit = "MPa"                 # required: Pa | kPa | MPa | GPa
        measure = "amplitude"        # or "range"
        slope = 5.0                  # Basquin m (required)
        reference_stress = 200.0     # S_ref at reference_cycles (required)
        reference_cycles = 2e6       # N_ref (required)
        knee_cycles = 2e6            # optional knee N_k
        slope_after_knee = 9.0       # optional m₂ below the knee
        endurance_limit = 80.0       # optional cut-off S_e
        ultimate_strength = 900.0    # S_u (goodman, gerber)
        fracture_strength = 1500.0   # σ'_f (morrow)
        mean_stress_correction = "none"   # none | goodman | gerber | morrow | swt

    Args:
        table: a :class:`fxcb.tomlread.Table` on the ``sn`` table.

    Raises:
        fxcb.tomlread.SpecError: a key is missing, of the wrong type, or unknown.
    """
    unit = table.string("unit", choices=tuple(STRESS_UNITS))
    if unit is None:
        raise table.fail("unit", f"required: the stress unit of the curve "
                                 f"({', '.join(STRESS_UNITS)})")
    values: dict[str, Any] = {"unit": unit,
                              "measure": table.string("measure", "amplitude", MEASURES)}
    for key in ("slope", "reference_stress", "reference_cycles"):
        v = table.number(key, positive=True)
        if v is None:
            raise table.fail(key, "required")
        values[key] = v
    for key in ("knee_cycles", "slope_after_knee", "endurance_limit", "ultimate_strength",
                "fracture_strength"):
        values[key] = table.number(key, positive=True)
    correction = table.string("mean_stress_correction", "none", CORRECTIONS)
    table.finish()
    try:
        curve = SNCurve(**values)
        if correction in ("goodman", "gerber") and curve.ultimate_strength is None:
            raise ValueError(f"sn.ultimate_strength: the {correction} mean-stress correction "
                             "needs it")
        if correction == "morrow" and curve.fracture_strength is None:
            raise ValueError("sn.fracture_strength: the morrow mean-stress correction needs it")
    except ValueError as exc:      # "sn.<key> <detail>" or "sn.<key>: <detail>"
        head, _, rest = str(exc).partition(" ")
        raise table.fail(head.rstrip(":").removeprefix("sn."), rest) from None
    return curve, correction
