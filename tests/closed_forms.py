"""Closed forms shared by several test modules (derived here, not from fxcb)."""
from __future__ import annotations

import math


def conrod_area(p: dict[str, float]) -> float:
    """Closed-form area [m²] of the conrod profile.

    Union of disc S (radius Rs at 0), disc B (radius Rb at c) and the rectangle
    [0, c] × [−w/2, w/2]; the discs are disjoint (Rs + Rb < c).  The rectangle overlaps
    each disc in the half-disc strip |y| ≤ w/2 on the rectangle's side:
    ∫_{−w/2}^{w/2} sqrt(a² − y²) dy = (w/2) sqrt(a² − w²/4) + a² asin(w / (2a)).
    The holes lie inside their discs and are subtracted whole.
    """
    c, w = p["centre_distance"], p["shank_width"]

    def strip(a: float) -> float:
        return (w / 2) * math.sqrt(a * a - w * w / 4) + a * a * math.asin(w / (2 * a))

    rs, rb = p["small_boss_radius"], p["big_boss_radius"]
    union = math.pi * (rs**2 + rb**2) + c * w - strip(rs) - strip(rb)
    return union - math.pi * (p["small_hole_radius"] ** 2 + p["big_hole_radius"] ** 2)
