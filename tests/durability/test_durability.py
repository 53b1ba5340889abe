"""fxcb.durability: stress histories, S-N curves, rainflow and Miner damage.

Reference values are closed forms derived in the comments: Basquin's law
N = N_ref (S_ref/S)^m, the mean-stress formulas (Goodman, Gerber, Morrow, SWT), the
rainflow count of constant-amplitude and two-level block histories (derived below),
and numpy's eigvalsh for the principal stresses.  Damage tolerances are 1e-12
relative: the counted ranges are exact sample values, so only round-off remains.
"""
from __future__ import annotations

import math
import tracemalloc

import numpy as np
import pytest

pytest.importorskip("fatpack")

from fxcb.durability import fatigue, sn, stress  # noqa: E402

RTOL = 1e-12
M, S_REF, N_REF = 5.0, 200.0, 1e6          # Basquin: N = 1e6 (200 MPa / S_a)^5


def basquin(s_a: float, m: float = M, s_ref: float = S_REF, n_ref: float = N_REF) -> float:
    return n_ref * (s_ref / s_a) ** m


def cosine_blocks(*blocks: tuple[float, int, float], per_cycle: int = 64) -> np.ndarray:
    """Concatenated blocks y = mean − a cos(2π t), t = 0 … n (n full cycles, starting
    and ending in a valley, sampled exactly at the extremes)."""
    parts = []
    for a, n, mean in blocks:
        t = np.linspace(0.0, n, n * per_cycle + 1)
        y = mean - a * np.cos(2 * np.pi * t)
        y[::per_cycle // 2] = mean + a * np.where(np.arange(y[::per_cycle // 2].size) % 2, 1, -1)
        parts.append(y)
    return np.concatenate(parts)


CURVE = sn.SNCurve(slope=M, reference_stress=S_REF, reference_cycles=N_REF, unit="MPa",
                   ultimate_strength=600.0, fracture_strength=900.0)


# ----------------------------------------------------------------- constant amplitude

@pytest.mark.parametrize("residue", ["repeat", "half"])
def test_constant_amplitude_valley_start(residue):
    # n cycles between −a and a starting and ending in a valley: both residue rules
    # count exactly n cycles of range 2a → D = n / N(a).
    a, n = 150.0, 37
    y = cosine_blocks((a, n, 0.0))
    d = fatigue.history_damage(y, CURVE, "MPa", residue=residue)
    assert d == pytest.approx(n / basquin(a), rel=RTOL)


def test_constant_amplitude_zero_start_residue_rules():
    # y = a sin(2π t), n cycles: reversals 0, a, −a, …, a, −a, 0.  One pass closes n − 1
    # cycles of range 2a and leaves 0, a, −a, 0.  "repeat" closes that residue into one
    # more full cycle (D = n/N(a)); "half" (ASTM) counts its ranges a, 2a, a as half
    # cycles: D = (n − 1 + ½)/N(a) + 2 · ½ / N(a/2).
    a, n = 120.0, 25
    t = np.linspace(0.0, n, 64 * n + 1)
    y = a * np.sin(2 * np.pi * t)
    y[16::32] = a * np.where(np.arange(y[16::32].size) % 2, -1, 1)   # exact extremes
    y[-1] = 0.0
    assert fatigue.history_damage(y, CURVE, "MPa", residue="repeat") == \
        pytest.approx(n / basquin(a), rel=RTOL)
    half = (n - 0.5) / basquin(a) + 1.0 / basquin(a / 2)
    assert fatigue.history_damage(y, CURVE, "MPa", residue="half") == pytest.approx(half, rel=RTOL)


def test_join_reversals_keeps_the_valley_fatpack_drops():
    # [0, 1, −1] then [−2, 3]: the fall 1 → −1 continues to −2 before the rise to 3, so
    # −1 is no reversal and −2 is (by inspection).  fatpack 0.7.8's concatenate_reversals
    # returns [0, 1, −1, 3] (the reason join_reversals exists: if this assertion fails
    # after a fatpack upgrade, the workaround may go).
    import fatpack

    np.testing.assert_array_equal(fatigue.join_reversals([0.0, 1.0, -1.0], [-2.0, 3.0]),  # type: ignore[arg-type]  # an array-like, converted inside
                                  [0.0, 1.0, -2.0, 3.0])
    np.testing.assert_array_equal(fatigue.join_reversals([0.0, -1.0, 1.0], [2.0, -3.0]),  # type: ignore[arg-type]  # an array-like, converted inside
                                  [0.0, -1.0, 2.0, -3.0])          # the mirror case
    np.testing.assert_array_equal(fatigue.join_reversals([0.0, 1.0, -1.0], [0.0, -3.0]),  # type: ignore[arg-type]  # an array-like, converted inside
                                  [0.0, 1.0, -1.0, 0.0, -3.0])     # nothing to drop
    assert list(fatpack.concatenate_reversals(np.array([0.0, 1.0, -1.0]),
                                              np.array([-2.0, 3.0]))) == [0.0, 1.0, -1.0, 3.0]


def test_repeated_residue_where_fatpack_join_would_miscount():
    # y = −1, 3, −2, 1, 0 is its own rainflow residue (no four-point cycle closes:
    # |3 − (−2)| = 5 > |−1 − 3| = 4, |−2 − 1| = 3 > |1 − 0| = 1).  Repeated, it ends
    # falling (1 → 0), falls on into the next block (0 → −1) and rises (−1 → 3): the
    # join of the bug.  Hand count of the periodic history, started at its maximum:
    # 3, −2, 1, −1, 3 (0 lies on the fall 1 → −1); the four points −2, 1, −1, 3 close
    # (1, −1) (range 2 ≤ 3 and ≤ 4), then 3, −2, 3 closes (3, −2): per repetition one
    # cycle of range 2, mean 0, and one of range 5, mean 0.5.  fatpack's join keeps 0
    # and drops −1, which gives ranges 1 and 5 instead.
    cyc = fatigue.rainflow(np.array([-1.0, 3.0, -2.0, 1.0, 0.0]), residue="repeat")
    order = np.argsort(cyc.ranges)
    np.testing.assert_array_equal(cyc.ranges[order], [2.0, 5.0])
    np.testing.assert_array_equal(cyc.means[order], [0.0, 0.5])
    np.testing.assert_array_equal(cyc.counts, [1.0, 1.0])
    # Miner per repetition (Basquin, no correction): 1/N(1) + 1/N(2.5), exact ranges
    d = fatigue.history_damage(np.array([-1.0, 3.0, -2.0, 1.0, 0.0]) * 100.0, CURVE, "MPa")
    assert d == pytest.approx(1 / basquin(100.0) + 1 / basquin(250.0), rel=RTOL)
    # what fatpack's own join would count (the README quotes it): ranges 1 and 5
    import fatpack

    rest = np.array([-1.0, 3.0, -2.0, 1.0, 0.0])
    wrong, _ = fatpack.find_rainflow_cycles(fatpack.concatenate_reversals(rest, rest))
    assert sorted(np.abs(np.diff(np.asarray(wrong).reshape(-1, 2), axis=1)).ravel()) == [1.0, 5.0]
    # ASTM half cycles of the same residue: ranges 4, 5, 3, 1, each ½
    half = fatigue.rainflow(np.array([-1.0, 3.0, -2.0, 1.0, 0.0]), residue="half")
    np.testing.assert_array_equal(half.ranges, [4.0, 5.0, 3.0, 1.0])
    np.testing.assert_array_equal(half.counts, [0.5] * 4)


@pytest.mark.parametrize("correction, s_ar", [
    # S_a = 100, S_m = 150, S_u = 600, σ'_f = 900 (MPa)
    ("none", 100.0),
    ("goodman", 100.0 / (1 - 150.0 / 600.0)),            # 133.33…
    ("gerber", 100.0 / (1 - (150.0 / 600.0) ** 2)),      # 106.67…
    ("morrow", 100.0 / (1 - 150.0 / 900.0)),             # 120
    ("swt", math.sqrt((150.0 + 100.0) * 100.0)),         # 158.11…
])
def test_constant_amplitude_mean_stress(correction, s_ar):
    a, n, mean = 100.0, 40, 150.0
    y = cosine_blocks((a, n, mean))
    d = fatigue.history_damage(y, CURVE, "MPa", correction=correction)
    assert d == pytest.approx(n / basquin(s_ar), rel=RTOL)


def test_compressive_mean_gets_no_credit_and_swt_compression_is_harmless():
    a, n = 100.0, 10
    y = cosine_blocks((a, n, -150.0))
    # Goodman with S_m < 0: taken as S_m = 0 (conservative): D = n / N(a).
    assert fatigue.history_damage(y, CURVE, "MPa", correction="goodman") == \
        pytest.approx(n / basquin(a), rel=RTOL)
    # SWT: S_max = −50 < 0 → no damage.
    assert fatigue.history_damage(y, CURVE, "MPa", correction="swt") == 0.0


def test_range_curve_equals_amplitude_curve_at_double_stress():
    # A range curve with S_ref,range = 2 S_ref,amplitude is the same curve.
    rng_curve = sn.SNCurve(M, 2 * S_REF, N_REF, "MPa", measure="range")
    y = cosine_blocks((90.0, 12, 0.0))
    assert fatigue.history_damage(y, rng_curve, "MPa") == pytest.approx(12 / basquin(90.0), rel=RTOL)


# ----------------------------------------------------------------- two-level blocks

@pytest.mark.parametrize("a1, n1, a2, n2", [(180.0, 30, 60.0, 400), (60.0, 400, 180.0, 30)])
def test_two_level_block_miner_sum(a1, n1, a2, n2):
    # Derivation (history repeated, residue "repeat"): blocks y = −a cos(2π t) of n1
    # cycles at a1 then n2 at a2, valleys at both block ends.  With a1 > a2, the last
    # valley −a2 of block 2 is followed by the −a1 of the next repetition (lower), so
    # it is no reversal: per repetition the reversals are n1 + 1 valleys −a1, n1 peaks
    # a1, n2 peaks a2 and n2 − 1 valleys −a2.  The n2 − 1 inner valleys close n2 − 1
    # cycles of range 2 a2; the one remaining peak a2 between two −a1 valleys closes
    # the transition cycle (−a1, a2), amplitude (a1 + a2)/2; the rest are n1 cycles
    # of range 2 a1.  For a1 < a2 the roles swap (block 1 loses one cycle).  So
    #     D = n_big/N(a_big) + (n_small − 1)/N(a_small) + 1/N((a1 + a2)/2).
    y = cosine_blocks((a1, n1, 0.0), (a2, n2, 0.0))
    (a_big, n_big), (a_small, n_small) = sorted([(a1, n1), (a2, n2)], reverse=True)
    ref = n_big / basquin(a_big) + (n_small - 1) / basquin(a_small) + 1 / basquin(0.5 * (a1 + a2))
    assert fatigue.history_damage(y, CURVE, "MPa") == pytest.approx(ref, rel=RTOL)
    c = fatigue.rainflow(y)
    assert c.counts.sum() == n1 + n2                       # one transition cycle replaces one
    assert np.count_nonzero(np.isclose(c.ranges, a1 + a2)) == 1


# ------------------------------------------------------- endurance limit and knee

def test_endurance_limit_cycles_below_do_no_damage():
    curve = sn.SNCurve(M, S_REF, N_REF, "MPa", endurance_limit=80.0)
    assert fatigue.history_damage(cosine_blocks((79.0, 1000, 0.0)), curve, "MPa") == 0.0
    d = fatigue.history_damage(cosine_blocks((81.0, 1000, 0.0)), curve, "MPa")
    assert d == pytest.approx(1000 / basquin(81.0), rel=RTOL)
    # Two levels, the small one below the limit: only the big cycles and the transition
    # cycle (amplitude (150 + 50)/2 = 100 > 80) count (derivation above).
    y = cosine_blocks((150.0, 20, 0.0), (50.0, 500, 0.0))
    ref = 20 / basquin(150.0) + 1 / basquin(100.0)
    assert fatigue.history_damage(y, curve, "MPa") == pytest.approx(ref, rel=RTOL)


def test_knee_second_slope_and_knee_as_limit():
    n_k, m2 = 5e6, 9.0
    s_k = S_REF * (N_REF / n_k) ** (1 / M)                 # 200 · 0.2^(1/5) = 145.0 MPa
    curve = sn.SNCurve(M, S_REF, N_REF, "MPa", knee_cycles=n_k, slope_after_knee=m2)
    assert curve.knee_stress == pytest.approx(s_k, rel=RTOL)
    for s in (170.0, 160.0):                               # above the knee: slope m
        assert curve.cycles_to_failure(np.array([s]))[0] == pytest.approx(basquin(s), rel=RTOL)
    for s in (140.0, 100.0):                               # below: N = N_k (S_k/S)^m2
        ref = n_k * (s_k / s) ** m2
        assert fatigue.history_damage(cosine_blocks((s, 50, 0.0)), curve, "MPa") == \
            pytest.approx(50 / ref, rel=RTOL)
    # Slope change: damage ratio of two amplitudes is (S1/S2)^m above, ^m2 below.
    d = [fatigue.history_damage(cosine_blocks((s, 10, 0.0)), curve, "MPa")
         for s in (180.0, 160.0, 140.0, 120.0)]
    assert d[0] / d[1] == pytest.approx((180 / 160) ** M, rel=1e-10)
    assert d[2] / d[3] == pytest.approx((140 / 120) ** m2, rel=1e-10)
    # A knee without a second slope is an endurance limit at S_k.
    flat = sn.SNCurve(M, S_REF, N_REF, "MPa", knee_cycles=n_k)
    assert fatigue.history_damage(cosine_blocks((s_k * 0.99, 100, 0.0)), flat, "MPa") == 0.0
    assert fatigue.history_damage(cosine_blocks((s_k * 1.01, 100, 0.0)), flat, "MPa") == \
        pytest.approx(100 / basquin(s_k * 1.01), rel=RTOL)
    # Knee with second slope and a cut-off below the knee.
    cut = sn.SNCurve(M, S_REF, N_REF, "MPa", knee_cycles=n_k, slope_after_knee=m2,
                     endurance_limit=90.0)
    assert fatigue.history_damage(cosine_blocks((89.0, 100, 0.0)), cut, "MPa") == 0.0
    assert fatigue.history_damage(cosine_blocks((91.0, 100, 0.0)), cut, "MPa") == \
        pytest.approx(100 / (n_k * (s_k / 91.0) ** m2), rel=RTOL)


# ----------------------------------------------------------------------- units

def test_units_are_converted_and_checked():
    y_mpa = cosine_blocks((150.0, 7, 20.0))
    ref = fatigue.history_damage(y_mpa, CURVE, "MPa", correction="goodman")
    assert fatigue.history_damage(y_mpa * 1e6, CURVE, "Pa", correction="goodman") == \
        pytest.approx(ref, rel=RTOL)
    with pytest.raises(ValueError, match="unit"):
        fatigue.history_damage(y_mpa, CURVE, "psi")
    with pytest.raises(ValueError, match="sn.unit"):
        sn.SNCurve(M, S_REF, N_REF, "N/mm^2")
    with pytest.raises(ValueError, match="sn.slope"):
        sn.SNCurve(-3.0, S_REF, N_REF, "MPa")
    with pytest.raises(ValueError, match="sn.ultimate_strength"):
        fatigue.history_damage(y_mpa, sn.SNCurve(M, S_REF, N_REF, "MPa"), "MPa",
                               correction="goodman")
    with pytest.raises(ValueError, match="mean_stress_correction"):
        fatigue.history_damage(y_mpa, CURVE, "MPa", correction="walker")


# -------------------------------------------------------- tensors and scalars

def _random_voigt(rng, n, gdim):
    return rng.normal(size=(n, 6 if gdim == 3 else 3)) * 100.0


def _full(v):
    xx, yy, zz, yz, xz, xy = v
    return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


def test_principal_and_von_mises_against_eigvalsh():
    rng = np.random.default_rng(3)
    v = _random_voigt(rng, 500, 3)
    v[0] = [50, 50, 50, 0, 0, 0]                           # hydrostatic (triple root)
    v[1] = [10, 10, -5, 0, 0, 0]                           # double root
    ref = np.linalg.eigvalsh(np.array([_full(x) for x in v]))
    np.testing.assert_allclose(stress.principal(v), ref, rtol=0, atol=1e-9 * np.abs(ref).max())
    # von Mises = √(3 J2) from the principal stresses.
    s1, s2, s3 = ref.T
    vm = np.sqrt(0.5 * ((s1 - s2) ** 2 + (s2 - s3) ** 2 + (s3 - s1) ** 2))
    np.testing.assert_allclose(stress.von_mises(v), vm, rtol=1e-12, atol=1e-9)
    # Plane stress: the in-plane eigenvalues; σ_vM from the 3D formula with σzz = 0.
    w = _random_voigt(rng, 200, 2)
    ref2 = np.linalg.eigvalsh(np.array([[[a, c], [c, b]] for a, b, c in w]))
    np.testing.assert_allclose(stress.principal(w), ref2, rtol=1e-12, atol=1e-9)
    w3 = np.column_stack([w[:, 0], w[:, 1], 0 * w[:, 0], 0 * w[:, 0], 0 * w[:, 0], w[:, 2]])
    np.testing.assert_allclose(stress.von_mises(w), stress.von_mises(w3), rtol=1e-12)


def test_scalar_quantities():
    v = np.array([[-300.0, 100.0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 50.0]])
    np.testing.assert_allclose(stress.scalar_stress(v), [-300.0, 50.0])       # abs-max
    np.testing.assert_allclose(stress.scalar_stress(v, "max-principal"), [100.0, 50.0])
    np.testing.assert_allclose(stress.scalar_stress(v, "min-principal"), [-300.0, -50.0])
    vm = np.sqrt(300.0 ** 2 + 300 * 100 + 100 ** 2)                         # σ1=100, σ3=−300
    np.testing.assert_allclose(stress.scalar_stress(v, "signed-von-mises"),
                               [-vm, math.sqrt(3) * 50.0])
    np.testing.assert_allclose(stress.scalar_stress(v, "sxy"), [0.0, 50.0])
    # Plane stress counts σ_zz = 0 as a principal stress.
    np.testing.assert_allclose(stress.scalar_stress(np.array([[100.0, 40.0, 0.0]]),
                                                    "min-principal"), [0.0])
    with pytest.raises(ValueError, match="quantity"):
        stress.scalar_stress(v, "tresca")
    with pytest.raises(ValueError, match="szz"):
        stress.scalar_stress(np.array([[1.0, 2.0, 3.0]]), "szz")


def test_combine_is_the_modal_sum():
    rng = np.random.default_rng(0)
    shapes = rng.normal(size=(7, 6, 4))
    q = rng.normal(size=(11, 4))
    ref = np.einsum("tj,ncj->tnc", q, shapes)
    np.testing.assert_allclose(stress.combine(shapes, q), ref, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(stress.combine(shapes, q[3]), ref[3], rtol=1e-13, atol=1e-13)
    with pytest.raises(ValueError, match="coordinates"):
        stress.combine(shapes, q[:, :3])


# ------------------------------------------------------------- fields, chunks

def _modal_problem(n_nodes=300, n_steps=900, r=3, seed=1):
    rng = np.random.default_rng(seed)
    shapes = rng.normal(size=(n_nodes, 6, r)) * 40.0
    t = np.linspace(0, 3, n_steps)
    q = np.column_stack([np.sin(2 * np.pi * (j + 1) * t + j) for j in range(r)])
    return shapes, q


@pytest.mark.slow
def test_field_damage_chunks_equal_node_by_node():
    shapes, q = _modal_problem()
    full = stress.combine(shapes, q)                       # (T, N, 6), small here
    y = stress.scalar_stress(full, "signed-von-mises")
    ref = np.array([fatigue.history_damage(y[:, k], CURVE, "MPa", correction="goodman")
                    for k in range(y.shape[1])])
    assert np.all(ref > 0)
    for max_bytes in (1, 200_000, 10**9):                 # 1 node, a few, all at once
        res = fatigue.modal_damage(shapes, q, CURVE, "MPa", quantity="signed-von-mises",
                                   correction="goodman", max_bytes=max_bytes)
        np.testing.assert_allclose(res.damage, ref, rtol=1e-12)
        np.testing.assert_array_equal(res.nodes, np.arange(shapes.shape[0]))
        got = fatigue.field_damage(y, CURVE, "MPa", correction="goodman", max_bytes=max_bytes)
        np.testing.assert_allclose(got.damage, ref, rtol=1e-12)
    np.testing.assert_allclose(res.peak, np.abs(y).max(axis=0), rtol=1e-12)
    assert res.hot_spots(1)[0] == int(np.argmax(ref))
    sub = fatigue.modal_damage(shapes, q, CURVE, "MPa", quantity="signed-von-mises",
                               correction="goodman", nodes=np.array([5, 2]))
    np.testing.assert_allclose(sub.damage, ref[[5, 2]], rtol=1e-12)


def test_field_damage_reads_an_hdf5_dataset_block_by_block(tmp_path):
    h5py = pytest.importorskip("h5py")
    shapes, q = _modal_problem(n_nodes=40, n_steps=500)
    y = stress.scalar_stress(stress.combine(shapes, q))
    ref = fatigue.field_damage(y, CURVE, "MPa").damage
    with h5py.File(tmp_path / "h.h5", "w") as fh:
        fh["y"] = y
    with h5py.File(tmp_path / "h.h5", "r") as fh:
        got = fatigue.field_damage(fh["y"], CURVE, "MPa", max_bytes=50_000)
    np.testing.assert_allclose(got.damage, ref, rtol=1e-12)
    assert sn.SNCurve(np.int64(5), np.float64(200.0), 1e6, "MPa").slope == 5  # type: ignore[arg-type]  # an array-like, converted inside


@pytest.mark.slow
def test_field_memory_is_bounded_by_the_block_size():
    # 2000 steps × 4000 nodes × 6 components is 384 MB as one array; with 4 MB blocks
    # the traced peak (numpy allocations included) stays below 4 MB plus the inputs
    # and a fixed allowance, and does not grow with the node count.
    n_steps, r, budget = 2000, 4, 4 * 2**20
    peaks = []
    for n_nodes in (1000, 4000):
        shapes, q = _modal_problem(n_nodes, n_steps, r, seed=2)
        tracemalloc.start()
        base = tracemalloc.get_traced_memory()[0]
        fatigue.modal_damage(shapes, q, CURVE, "MPa", max_bytes=budget)
        peaks.append(tracemalloc.get_traced_memory()[1] - base)
        tracemalloc.stop()
    full = n_steps * 4000 * 6 * 8
    assert peaks[1] < 2 * budget + 1 * 2**20, peaks
    assert peaks[1] < full / 40
    assert peaks[1] < 1.5 * peaks[0] + 2**20, peaks       # independent of the node count
