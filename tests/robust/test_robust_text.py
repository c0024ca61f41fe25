"""imdob.robust.text: the text of ``imdob lmi`` is the typed result's.

The ratio set of the paper's arm (72 pairs, a common P_psi found and verified) gives every line
of a found certificate; a planted search status and scan point check the others.
"""

from __future__ import annotations

import dataclasses

import pytest

from imdob.robust.analysis import robust_analysis
from imdob.robust.text import CHECK_STATEMENT, check_text, point_text, robust_text
from imdob.scenario.model import load_scenario


@pytest.fixture(scope="module")
def result():
    return robust_analysis(load_scenario(), "ratio", scale=False)


def _line(text: str, start: str) -> str:
    return next(x for x in text.splitlines() if x.strip().startswith(start))


def test_found_certificate_lines(result):
    text = robust_text(result)
    v, search = result.verification, result.search
    assert _line(text, "pairs").endswith(result.uncertainty.description)
    assert f"max Re eig = {result.hurwitz.value:.6g}" in _line(text, "A_psi Hurwitz on")
    assert _line(text, "A_psi Hurwitz on").startswith(
        f"  A_psi Hurwitz on {result.dense.n_samples} pairs: yes"
    )
    assert _line(text, "common P_psi on") == (
        f"  common P_psi on {result.uncertainty.n_samples} pairs: yes ({search.message})"
    )
    assert f"= {search.rho:.6g}" in _line(text, "rho =")
    assert f"exp(-{search.decay:.4g} t)" in _line(text, "rho =")
    assert f"P_cond = {v.P_max_eig / v.P_min_eig:.4g}" in _line(text, "certificate")
    assert f"<= {result.worst_lmi_eig:.6g} on the searched pairs" in text
    assert _line(text, f"verified on {v.lmi.size} denser pairs").endswith(
        f"= {v.margin:.6g} -> (15) holds there"
    )
    assert "admissible scale" not in text  # scale=False: no bisection
    assert text.endswith(f"{result.seconds:.2f} s (scan, search, verification)")


def test_planted_inconclusive_search_and_point(result):
    search = dataclasses.replace(
        result.search,
        status="inconclusive",
        message="a planted message",
        tried=({"method": "first"}, {"method": "second"}),
    )
    scan = dataclasses.replace(result.hurwitz, where={"index": 4, "ratio": 1.23456})
    planted = dataclasses.replace(result, search=search, hurwitz=scan, verification=None)
    text = robust_text(planted)
    assert "at ratio = 1.235)" in _line(text, "A_psi Hurwitz on")
    assert _line(text, "common P_psi on").endswith("inconclusive (a planted message)")
    assert _line(text, "tried") == "  tried        first; second"
    assert "rho =" not in text


def test_point_and_check_text():
    assert point_text({"index": 7, "q2": -0.5, "payload": None}) == "q2 = -0.5"
    assert point_text({"index": 7}) == "index 7"
    check = {"proof": "P", "claim": "a claim", "detail": "a detail"}
    assert check_text("c.npz", check, "the pairs").splitlines() == [
        "Certificate c.npz: holds (P)",
        "  claim        a claim",
        "  pairs        the pairs",
        "  checked      a detail",
        f"  note         {CHECK_STATEMENT}",
    ]
