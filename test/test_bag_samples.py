"""The recorded sample runs shipped in bags/: the report from each bag alone gives the run's figures."""
import json
import subprocess

import pytest

from graph_util import REPO, executable, require_graph

CELLS = ("overshoot_ex", "overshoot_ey", "mean_abs_ex", "mean_abs_ey")


@pytest.mark.parametrize("case", [1, 2])
def test_report_of_the_shipped_bag_matches_its_run(tmp_path, case):
    require_graph()
    bag = REPO / "bags" / f"sim_case{case}"
    run = json.loads((bag / "run_summary.json").read_text())
    counts = json.loads((bag / "counts.json").read_text())
    assert all(c["published"] == c["recorded"] for c in counts.values())
    p = subprocess.run([str(executable("report")), str(bag), "--out", str(tmp_path)], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr
    rep = json.loads((tmp_path / "report.json").read_text())
    assert rep["case"] == case
    assert rep["deployment"]["switch_time_s"] == pytest.approx(run["deployment"]["switch_time_s"], abs=1e-9)
    for name in run["robots"]:
        for cell in CELLS:
            assert rep["table2"][name][cell] == pytest.approx(run["tvf"][name][cell], abs=1e-12)
        assert rep["deployment"]["final_distance_m"][name]["true"] == pytest.approx(
            run["deployment"]["final_distance_m"][name], abs=1e-6)
    figures = sorted(f.name for f in tmp_path.glob("fig*.png"))
    assert len(figures) >= 5 and all((tmp_path / f).stat().st_size > 10_000 for f in figures)
    assert "Table 2" in p.stdout
