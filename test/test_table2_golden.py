"""Golden test: the batch simulator reproduces README "Figures" (Sec. 7.1 Table 2), every cell, to 1e-3.

The graph and bag tests compare the graph with the simulator through the same ``table2()``, so a wrong
metric or a wrong law would pass them; this test compares with numbers typed by hand instead.

GOLDEN holds the PUBLISHED figures of README.md, section "Figures" (seed 7, dt = 0.02 s), typed from the
README table, not computed: they are the reference. If a change moves a cell by more than 1e-3 m, either
the change is wrong or the README table (and this copy) must be updated, saying why and by how much.
The README rounds to 1 mm, so a cell within 1e-3 of it is the same figure. The second test checks that
the README still prints these numbers, so the two cannot drift apart silently.
"""
import re
from pathlib import Path

import pytest

from uav_ugv_formation.core.scenario import load_scenario
from uav_ugv_formation.core.sim import simulate

REPO = Path(__file__).resolve().parents[1]

# README "Figures", Sec. 7.1: our value per robot R1, R2, R3 (the published figures; Case 1 has no
# e_y overshoot row there).
GOLDEN: dict[int, dict[str, tuple[float, float, float]]] = {
    1: {"overshoot_ex": (3.032, 3.127, 3.295),
        "mean_abs_ex": (0.377, 0.506, 0.385),
        "mean_abs_ey": (0.115, 0.094, 0.080)},
    2: {"overshoot_ex": (0.082, 0.105, 0.225),
        "overshoot_ey": (-0.076, 0.144, -0.169),
        "mean_abs_ex": (0.009, 0.011, 0.018),
        "mean_abs_ey": (0.005, 0.010, 0.011)},
}
# README: "Deployment ends at 12.06 s (Case 2; 11.56 s in Case 1)".
GOLDEN_SWITCH_S = {1: 11.56, 2: 12.06}
README_ROW = {"overshoot_ex": "overshoot e_x (m)", "overshoot_ey": "overshoot e_y (m)",
              "mean_abs_ex": "mean \\|e_x\\| (m)", "mean_abs_ey": "mean \\|e_y\\| (m)"}
TOL = 1e-3


@pytest.fixture(scope="module")
def runs():
    return {case: simulate(load_scenario(REPO / "config" / f"sim_case{case}.yaml")) for case in (1, 2)}


@pytest.mark.parametrize("case", [1, 2])
def test_table2_every_cell_matches_the_published_figures(runs, case):
    res = runs[case]
    assert list(res.scenario.robot_names) == ["ugv1", "ugv2", "ugv3"]
    ours = res.table2()
    for row, want in GOLDEN[case].items():
        for j, value in enumerate(want):
            assert ours[j][row] == pytest.approx(value, abs=TOL), (case, row, f"R{j + 1}")
    assert res.switch_time_s == pytest.approx(GOLDEN_SWITCH_S[case], abs=1e-9)


def test_readme_prints_the_golden_figures():
    text = (REPO / "README.md").read_text()
    figures = text[text.index("## Figures"):]
    for case, rows in GOLDEN.items():
        for row, want in rows.items():
            label = f"| Case {case} {README_ROW[row]} |"
            line = next((ln for ln in figures.splitlines() if ln.startswith(label)), None)
            assert line is not None, label
            ours = [float(re.split(r"\s*/\s*", cell.strip())[0].replace("\u2212", "-"))
                    for cell in line[len(label):].strip(" |").split("|")]
            assert ours == list(want), (case, row)
    assert "Deployment ends at 12.06 s (Case 2; 11.56 s in Case 1)" in figures
