"""Every JSON file fxcb writes is strict JSON (issue 9, defect 9.13), read from the
source of fxcb/."""
from __future__ import annotations

from paths import ROOT


def test_every_json_write_is_strict():
    """9.13: every JSON file fxcb writes parses with a strict parser: no json.dump(s)
    in fxcb/ writes a file or stdout without allow_nan=False or strict_json (hashes and
    the study's worker protocol are not outputs)."""
    root = ROOT / "fxcb"
    exempt = ("sha256", "FXCB_STUDY", 'attrs["units"]', "json.dumps(job)")
    offenders = []
    for p in root.rglob("*.py"):
        text = p.read_text()
        start = 0
        while (i := text.find("json.dump", start)) >= 0:
            j = text.index("(", i)
            depth, k = 0, j
            while True:                      # the call's text, to its closing paren
                depth += {"(": 1, ")": -1}.get(text[k], 0)
                if depth == 0:
                    break
                k += 1
            call = text[i:k + 1]
            line = text[text.rfind("\n", 0, i) + 1:text.find("\n", k)]
            if "allow_nan=False" not in call and not any(e in line for e in exempt):
                offenders.append(f"{p.relative_to(root.parent)}: {line.strip()}")
            start = k
    assert not offenders, "\n".join(offenders)
