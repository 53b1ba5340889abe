"""Paper tier: Tables 2–4 and the static responses of Wang, Niu & Feng (2023), Sections
4–5 (values in fxcb/data/paper_beam.json), plus Euler–Bernoulli closed forms."""
import numpy as np
import pytest

from fxcb import paper
from fxcb.beam1d import dof
from fxcb.reduce import craig_bampton, improved_cb_1, improved_cb_2, normal_modes


@pytest.fixture(scope="module")
def run():
    return paper.run()


TABLE_COLUMNS = [
    ("table2_simply_supported_hz", "normal_mode_free_free"),
    ("table2_simply_supported_hz", "normal_mode_simply_supported"),
    ("table2_simply_supported_hz", "cb_free_free"),
    ("table3_extended_hz", "normal_mode_free_free"),
    ("table3_extended_hz", "normal_mode_simply_supported"),
    ("table3_extended_hz", "cb_free_free"),
    ("table4_extended_hz", "improved_cb_method1_simply_supported"),
    ("table4_extended_hz", "improved_cb_method2_simply_supported"),
    ("table4_extended_hz", "normal_mode_simply_supported"),
    ("table4_extended_hz", "cb_free_free"),
]


@pytest.mark.parametrize("table,column", TABLE_COLUMNS)
def test_frequencies_match_the_paper(run, paper_ref, table, column):
    ours = np.array(run.tables[table][column])
    theirs = np.array(paper_ref[table][column])
    assert ours.shape == theirs.shape
    zero = theirs == 0.0
    assert np.all(ours[zero] < 1e-3)                    # the paper's rigid-body zeros
    np.testing.assert_allclose(ours[~zero], theirs[~zero], rtol=1e-3)  # 0.1 %


def _closed_forms(section):
    """Euler–Bernoulli, derived here: a simply supported span l with a mid-span load P
    deflects v = −P l³/(48 EI) under the load and rotates its supports by
    θ = P l²/(16 EI); an unloaded overhang c beyond a support then lifts its tip by
    θ c = P l² c/(16 EI)."""
    p, ei, length = 600.0, section.youngs_modulus * section.second_moment, section.length
    span, overhang = 2 * length / 3, length / 3
    return {
        "simply_supported_mid_node_v": -p * length**3 / (48 * ei),
        "extended_node5_v": -p * span**3 / (48 * ei),
        "extended_free_end_v": p * span**2 * overhang / (16 * ei),
    }


STATIC_PAPER_KEYS = {
    "simply_supported_mid_node_v": "simply_supported_mid_node_v",
    "extended_node5_v": "extended_node5_v_ansys_and_improved_cb",
    "extended_free_end_v": "extended_free_end_v_ansys_and_improved_cb",
}


@pytest.mark.parametrize("quantity", sorted(STATIC_PAPER_KEYS))
@pytest.mark.parametrize("basis", ["normal_mode", "improved_cb_method1", "improved_cb_method2"])
def test_static_response(run, paper_ref, quantity, basis):
    value = run.tables["statics"][quantity][basis]
    assert value == pytest.approx(paper_ref["statics"][STATIC_PAPER_KEYS[quantity]], rel=5e-3)
    assert value == pytest.approx(_closed_forms(run.beam.section)[quantity], rel=5e-3)


def test_closed_forms_reported_match_derivation(run):
    for key, value in _closed_forms(run.beam.section).items():
        assert run.tables["statics"]["closed_form"][key] == pytest.approx(value, rel=1e-14)


def test_json_mirrors_the_reference_keys(run, paper_ref):
    for table in ("table2_simply_supported_hz", "table3_extended_hz", "table4_extended_hz"):
        assert set(run.tables[table]) <= set(paper_ref[table])
    for qty in ("simply_supported_mid_node_v", "extended_node5_v", "extended_free_end_v"):
        assert {"normal_mode", "improved_cb_method1", "improved_cb_method2",
                "cb_free_free"} <= set(run.tables["statics"][qty])


def _extended(beam):
    n = beam.section.dofs
    return beam.stiffness, beam.mass, paper.EXTENDED.partition(n), paper.EXTENDED.reference(n)


def test_cb_with_all_fixed_interface_modes_equals_normal_modes(beam):
    k, m, part, ref = _extended(beam)
    n_int = part.n_interior
    exact_ff = normal_modes(k, m, 12).omega2[3:]
    cb = craig_bampton(k, m, part, n_int).omega2[3:12]
    np.testing.assert_allclose(cb, exact_ff[:9], rtol=1e-9)
    exact = normal_modes(k, m, 12, ref).omega2
    for method in (improved_cb_1, improved_cb_2):
        np.testing.assert_allclose(method(k, m, part, n_int, ref).omega2[:12], exact, rtol=1e-9)


def test_cb_converges_from_above(beam):
    """Rayleigh–Ritz: adding fixed-interface modes enlarges the trial space, so every
    CB eigenvalue decreases monotonically towards the normal-mode one."""
    k, m, part, ref = _extended(beam)
    exact = normal_modes(k, m, 4, ref).omega2
    previous = None
    for kk in range(1, part.n_interior + 1):
        lam = improved_cb_2(k, m, part, kk, ref).omega2[:4]
        lam = lam[: min(4, lam.size)]
        assert np.all(lam >= exact[: lam.size] * (1 - 1e-12))
        if previous is not None and previous.size == lam.size:
            assert np.all(lam <= previous * (1 + 1e-12))
        previous = lam


def test_methods_1_and_2_agree(beam):
    k, m, part, ref = _extended(beam)
    for kk in (2, 6, 12):
        one = improved_cb_1(k, m, part, kk, ref)
        two = improved_cb_2(k, m, part, kk, ref)
        assert one.omega2.size == two.omega2.size == 3 + one.fixed_interface_omega2.size
        np.testing.assert_allclose(one.omega2, two.omega2, rtol=1e-8)


def test_free_free_cb_readings_are_reported(run):
    """The paper's free-free CB statics (−7.12e-3, −7.17e-3) are reported beside both
    readings fxcb computes; here we only pin what each reading means physically."""
    st = run.tables["statics"]
    tip = st["extended_free_end_v"]
    node5 = st["extended_node5_v"]
    # Reading (a): joints on the modal coordinates of 6 free-free modes. It has 3
    # elastic modes to satisfy 3 joint conditions and the load: close to the
    # supported solution, but stiffer (Rayleigh–Ritz) — smaller deflection.
    closed = _closed_forms(run.beam.section)
    assert 0.9 < node5["cb_free_free"] / closed["extended_node5_v"] < 1.0
    # Reading (b): the deformation at joint A is left free, so v9 ≠ 0.
    q = run.fields["extended"]["cb_free_free_reference_frame_only"]
    assert abs(q[dof(9, "v")]) > 0.05 * abs(closed["extended_node5_v"])
    assert tip["cb_free_free_reference_frame_only"] != pytest.approx(closed["extended_free_end_v"], rel=0.5)
