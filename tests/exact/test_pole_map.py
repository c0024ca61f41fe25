"""The pole map draws the certificate's exact poles and the filter's zeros where they are."""

from __future__ import annotations

import numpy as np
import pytest
from figure_checks import assert_readable, figure_problems
from matplotlib.figure import Figure

from imdob.exact.certificate import certify_poles
from imdob.exact.figures import pole_map


def _points(ax, marker: str) -> np.ndarray:
    pts = [
        complex(x, y)
        for line in ax.get_lines()
        if line.get_marker() == marker
        for x, y in zip(line.get_xdata(), line.get_ydata(), strict=True)
    ]
    return np.array(sorted(pts, key=lambda z: (z.imag, z.real)))


def test_paper_pole_map_places_poles_on_the_frequencies_and_zeros_at_minus_one_over_sigma():
    fig = pole_map(certify_poles([0, 2, 3, 5], sigma="1e-3"))
    left, right = fig.axes
    expected = np.array(sorted([0, 2j, -2j, 3j, -3j, 5j, -5j], key=lambda z: (z.imag, z.real)))
    assert np.array_equal(_points(left, "x"), expected)  # exact poles, drawn at their values
    assert np.array_equal(_points(left, "o"), expected)
    # (s + 1000)^7: one marker with multiplicity 7, at -1/sigma (closed form for roots at -1)
    assert np.array_equal(_points(right, "o"), [-1000])
    assert [t.get_text() for t in right.texts] == ["×7"]
    assert "verified" in left.get_title() and "NOT" not in left.get_title()


def test_complex_alpha_roots_give_the_zeros_roots_over_sigma():
    roots = [-1, -2 + 1j, -2 - 1j]
    fig = pole_map(certify_poles([0, 1.5], sigma=0.01, alpha_poles=roots))  # nu = 3
    zeros = _points(fig.axes[1], "o")
    reference = np.array(sorted([r / 0.01 for r in roots], key=lambda z: (z.imag, z.real)))
    np.testing.assert_allclose(zeros, reference, rtol=1e-12)  # CRootOf evaluated to double


def test_certificate_plot_is_the_pole_map():
    fig = certify_poles([0, 2]).plot()
    assert [ax.get_title() for ax in fig.axes] == [
        ax.get_title() for ax in pole_map(certify_poles([0, 2])).axes
    ]


def test_symbolic_certificate_has_no_pole_map():
    with pytest.raises(ValueError, match="numeric certificate"):
        pole_map(certify_poles([0, 2], symbolic=True))


@pytest.mark.parametrize(
    ("frequencies", "sigma", "alpha_poles"),
    [([0, 2, 3, 5], "1e-3", None), ([0, 1.5], 0.01, [-1, -2 + 1j, -2 - 1j]), ([7], 0.1, None)],
)
def test_pole_map_reads_tick_labels_apart_no_empty_axes_one_legend(frequencies, sigma, alpha_poles):
    assert_readable(pole_map(certify_poles(frequencies, sigma=sigma, alpha_poles=alpha_poles)))


def test_the_figure_check_finds_run_together_labels_empty_axes_and_extra_legends():
    fig = Figure(figsize=(3, 2))
    crowded, empty = fig.subplots(1, 2)
    crowded.plot([-1200, 200], [0, 1], label="line")
    crowded.set_xticks(np.arange(-1200, 201, 200))  # as the pole map's right panel had them
    crowded.legend()
    empty.plot([1.0, 2.0], [np.nan, np.nan])  # as a panel of nothing but NaN and a note
    empty.text(0.5, 0.5, "no torque noise", transform=empty.transAxes)
    empty.axhline(0.0)
    empty.legend(handles=crowded.get_lines())
    problems = figure_problems(fig)
    assert any("x tick labels" in p and "overlap" in p for p in problems)
    assert any(p.startswith("axes 1") and p.endswith("is empty") for p in problems)
    assert "2 legends, expected 1" in problems
