"""Table 2's cells (core/metrics.py) against closed forms of known signals.

The signal e(t) = a e^{-t/2} sin t on [0, 4π] (a damped oscillation, like a tracking error):

* its extremum of largest magnitude is the first one, where de/dt = 0, i.e. tan t = 2:
  t* = atan 2, e(t*) = a e^{-t*/2} · 2/√5 (sign of a), the later lobes being smaller by e^{-π/2};
* ∫_{kπ}^{(k+1)π} e^{-t/2} |sin t| dt = e^{-kπ/2} (1 + e^{-π/2}) / (1 + 1/4), so the mean of |e| over
  [0, 4π] is |a| (1 + e^{-π/2}) / (5/4) · Σ_{k=0}^{3} e^{-kπ/2} / (4π).

Table 2's "overshoot" is the signed peak (the paper prints negative overshoots of e^y in Case 2).
"""
import math

import numpy as np
import pytest

from uav_ugv_formation.core.metrics import PAPER_TABLE2, TABLE2_ROWS, format_table2, signed_peak, table2

T_END = 4.0 * math.pi
N = 200_000
T = T_END * np.arange(N) / N          # left Riemann samples: np.mean is the integral / T_END to O(1/N²)


def damped(a: float) -> np.ndarray:
    return a * np.exp(-T / 2.0) * np.sin(T)


def peak_closed_form(a: float) -> float:
    t_star = math.atan(2.0)
    return a * math.exp(-t_star / 2.0) * 2.0 / math.sqrt(5.0)


def mean_abs_closed_form(a: float) -> float:
    lobes = sum(math.exp(-k * math.pi / 2.0) for k in range(4))
    return abs(a) * (1.0 + math.exp(-math.pi / 2.0)) / 1.25 * lobes / T_END


def test_signed_peak_of_a_negative_first_lobe_keeps_its_sign():
    e = damped(-0.8)
    # -0.411359 m; neither max(e) (the second lobe, +0.0856 m) nor max|e| (+0.411359 m) is the overshoot
    assert signed_peak(e) == pytest.approx(peak_closed_form(-0.8), abs=1e-8)


def test_signed_peak_of_short_signals():
    assert signed_peak(np.array([0.1, -0.5, 0.3])) == -0.5
    assert signed_peak(np.array([-0.1, 0.5, -0.3])) == 0.5
    assert signed_peak(np.array([2.0])) == 2.0
    assert math.isnan(signed_peak(np.array([])))


def test_table2_cells_against_closed_forms():
    cells = table2(damped(0.6), damped(-0.8))
    assert set(cells) == set(TABLE2_ROWS)
    assert cells["overshoot_ex"] == pytest.approx(peak_closed_form(0.6), abs=1e-8)
    assert cells["overshoot_ey"] == pytest.approx(peak_closed_form(-0.8), abs=1e-8)
    assert cells["overshoot_ey"] < 0.0
    assert cells["mean_abs_ex"] == pytest.approx(mean_abs_closed_form(0.6), rel=1e-8)
    assert cells["mean_abs_ey"] == pytest.approx(mean_abs_closed_form(-0.8), rel=1e-8)
    # the means are of |e|, not of e: the mean of e itself is 0.66 of it here (alternating lobes)
    assert abs(np.mean(damped(-0.8))) < 0.75 * cells["mean_abs_ey"]


def test_paper_table2_is_the_printed_table():
    # Table 2 of the paper, typed from the text: Case 2 overshoots of e^y are negative for R1, R2.
    assert PAPER_TABLE2[1]["overshoot_ex"] == [0.51, 0.76, 2.62]
    assert PAPER_TABLE2[1]["mean_abs_ey"] == [0.14, 0.32, 0.24]
    assert PAPER_TABLE2[2]["overshoot_ey"] == [-0.11, -0.05, 0.23]
    assert PAPER_TABLE2[2]["mean_abs_ex"] == [0.14, 0.11, 0.16]


def test_format_table2_prints_ours_beside_the_paper():
    ours = {2: [{"overshoot_ex": 0.0825, "overshoot_ey": -0.0762, "mean_abs_ex": 0.0088, "mean_abs_ey": 0.0052}] * 3}
    text = format_table2(ours, ["ugv1", "ugv2", "ugv3"])
    lines = text.splitlines()
    assert lines[0].startswith("Case 2") and "ugv3" in lines[0]
    row = next(line for line in lines if "overshoot_ey" in line)
    assert row.split("|")[1].split() == ["-0.076", "-0.11"]
    assert row.split("|")[3].split() == ["-0.076", "0.23"]
    bare = next(line for line in format_table2(ours, ["ugv1"], with_paper=False).splitlines() if "mean_abs_ex" in line)
    assert bare.split("|")[1].split() == ["0.009", "-"]


def test_format_table2_layout_exactly():
    ours = {2: [{"overshoot_ex": 0.0825, "overshoot_ey": -0.0762, "mean_abs_ex": 0.0088, "mean_abs_ey": 0.0052}],
            5: [{"overshoot_ex": 1.0, "overshoot_ey": 2.0, "mean_abs_ex": 3.0, "mean_abs_ey": 4.0}]}
    lines = format_table2(ours, ["ugv1"]).splitlines()
    assert lines[0] == "Case 2 |            ugv1"
    assert lines[1] == " " * 22 + " |    ours   paper"
    assert lines[2] == "  overshoot_ex         |   0.083    0.32"      # paper Case 2, R1: 0.32
    # a case the paper does not have prints "-" for the paper's value
    assert lines[6] == "Case 5 |            ugv1"
    assert lines[8] == "  overshoot_ex         |   1.000       -"
    assert len(lines) == 2 * (2 + len(TABLE2_ROWS))
    # several robots: one column each, side by side
    three = format_table2({2: ours[2] * 3}, ["ugv1", "ugv2", "ugv3"]).splitlines()
    assert three[0] == "Case 2" + "".join(f" | {n:>15s}" for n in ("ugv1", "ugv2", "ugv3"))
    assert three[1] == " " * 22 + " |    ours   paper" * 3
