"""The sweep's CSV header comes from the fields of its row type, in the order the
documentation of ``fxcb sweep`` (fxcb/cli/sweep.py's docstring) lists the columns."""
import re

from fxcb.cli import sweep as sweep_cli
from fxcb.study.sweep_rows import Family, SweepRow, column_patterns, csv_header

# the column list of fxcb/cli/sweep.py's docstring, in its order
DOCUMENTED = ("<key>", "dofs", "t_total_s", "f<i>_hz", "mass_<unit>",
              "compliance_<I>.<dof>_<unit>", "model", "in_plane<i>_hz", "ref1d_<i>_hz",
              "families_by", "family<k>_hz", "family<k>_mode", "family<k>_mac")


def test_fields_give_the_documented_columns_in_order():
    assert column_patterns() == DOCUMENTED
    doc = re.sub(r"\s+", " ", sweep_cli.__doc__)
    where = [doc.index(f"``{p}``") for p in DOCUMENTED]
    assert where == sorted(where)


def _row(**kw):
    base = dict(key="geometry.length", value=0.3, dofs=120, t_total_s=1.5,
                frequencies_hz=(10.0, 20.0))
    return SweepRow(**{**base, **kw})


def test_header_expands_each_pattern_in_field_order():
    row = _row(mass_unit="t", mass=2.0, compliance=(("O.ux_mm_per_N", 1e-6),
                                                    ("O.rz_rad_per_Nmm", 2e-9)),
               model="m.h5", beam_hz=((10.0, 10.1), (20.0, 20.2)), families_by="same place",
               families=(Family(10.0, 1, 1.0), Family(20.0, 2, 0.99)))
    # the documented patterns, expanded by hand for two modes, two DOFs and two families
    assert csv_header([row]) == [
        "geometry.length", "dofs", "t_total_s", "f1_hz", "f2_hz", "mass_t",
        "compliance_O.ux_mm_per_N", "compliance_O.rz_rad_per_Nmm", "model",
        "in_plane1_hz", "ref1d_1_hz", "in_plane2_hz", "ref1d_2_hz", "families_by",
        "family1_hz", "family1_mode", "family1_mac", "family2_hz", "family2_mode",
        "family2_mac"]
    d = row.as_dict()
    assert list(d) == csv_header([row])
    assert (d["geometry.length"], d["family2_mode"], d["ref1d_2_hz"]) == (0.3, 2, 20.2)


def test_absent_fields_give_no_column_and_rows_union_in_first_seen_order():
    plain = _row(mass=1.0)                       # free-free: no compliance, no 1D beam
    assert csv_header([plain]) == ["geometry.length", "dofs", "t_total_s", "f1_hz",
                                   "f2_hz", "mass_kg"]
    more = _row(frequencies_hz=(10.0, 20.0, 30.0), mass=1.0, model="m.h5")
    assert csv_header([plain, more]) == ["geometry.length", "dofs", "t_total_s", "f1_hz",
                                         "f2_hz", "mass_kg", "f3_hz", "model"]
