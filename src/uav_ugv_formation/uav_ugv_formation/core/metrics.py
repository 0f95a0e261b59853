"""Metrics of Sec. 7.1: Table 2 (TVF task), deployment switch time and final distances.

Table 2 reports, per robot over the TVF tracking task, the "overshoot" of
e^x and e^y and the mean of |e^x|, |e^y|. The printed overshoots of e^y in
Case 2 are negative, so the overshoot is the signed value of largest
magnitude (the peak of the error, with its sign), not max(e).
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

# Table 2 of the paper, per case, per robot R1..R3.
PAPER_TABLE2: dict[int, dict[str, list[float]]] = {
    1: {"overshoot_ex": [0.51, 0.76, 2.62], "overshoot_ey": [0.18, 0.93, 0.31],
        "mean_abs_ex": [0.24, 0.33, 0.54], "mean_abs_ey": [0.14, 0.32, 0.24]},
    2: {"overshoot_ex": [0.32, 0.55, 1.23], "overshoot_ey": [-0.11, -0.05, 0.23],
        "mean_abs_ex": [0.14, 0.11, 0.16], "mean_abs_ey": [0.06, 0.11, 0.13]},
}
TABLE2_ROWS = ("overshoot_ex", "overshoot_ey", "mean_abs_ex", "mean_abs_ey")
PAPER_DEPLOYMENT_SWITCH_S = 4.9


def signed_peak(x: np.ndarray) -> float:
    """The sample of largest |x|, with its sign (Table 2's overshoot)."""
    x = np.asarray(x, dtype=float)
    return float(x[int(np.argmax(np.abs(x)))]) if x.size else float("nan")


def table2(e_x: np.ndarray, e_y: np.ndarray) -> dict[str, float]:
    """Table 2 cells for one robot from its Task-2 error samples ``e_x``, ``e_y`` (T,) [m]: signed overshoots and mean |e| [m]."""
    return {"overshoot_ex": signed_peak(e_x), "overshoot_ey": signed_peak(e_y),
            "mean_abs_ex": float(np.mean(np.abs(e_x))), "mean_abs_ey": float(np.mean(np.abs(e_y)))}


def format_table2(ours: dict[int, Sequence[dict[str, float]]], names: Sequence[str], with_paper: bool = True) -> str:
    """Text table: for each case and row, ours beside the paper's value per robot."""
    lines = []
    for case in sorted(ours):
        paper = PAPER_TABLE2.get(case, {}) if with_paper else {}
        lines.append(f"Case {case}" + "".join(f" | {n:>15s}" for n in names))
        lines.append(f"{'':22s}" + "".join(f" | {'ours':>7s} {'paper':>7s}" for _ in names))
        for row in TABLE2_ROWS:
            cells = []
            for j, _ in enumerate(names):
                p = paper.get(row, [])
                pv = f"{p[j]:7.2f}" if j < len(p) else f"{'-':>7s}"
                cells.append(f" | {ours[case][j][row]:7.3f} {pv}")
            lines.append(f"  {row:20s}" + "".join(cells))
    return "\n".join(lines)
