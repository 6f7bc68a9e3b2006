"""docs/results.md from the reports: a number a report does not have (a sample too small
for it) is written as a dash, never a crash."""

from __future__ import annotations

from pipeline import results


def test_numbers_a_report_lacks_are_dashes():
    curve = {"points": [{"selection": "learned", "size": 3, "mean": None, "count": 0}]}
    calibration = {"ks": [0, 1], "s_hlp_mean": [None, 0.8123]}
    text = "\n".join(results._curve(curve, calibration))
    assert "s_HLP – (0 draws)" in text and "k = 0: –, k = 1: 0.812" in text
    held = {"trials": 0, "scenes": 0, "methods": {"line": {"s_hlp": None, "ci": None}},
            "ceiling": {}, "gap_closed": None}  # fmt: skip
    assert "- the straight-line rule: – [–, –]" in results._heldout(held)
