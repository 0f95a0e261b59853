"""Plant the four one-line physics bugs of issue #14 in a scratch copy and run the core tests on each.

    python bench/planted_bugs.py [--tests-rev REV] [--tests FILE ...] [--out bench/results/planted.json]

For each bug: copy ``src/``, ``config/`` and ``test/`` (``test/`` from git revision
REV when ``--tests-rev`` is given, e.g. ``main``, to see what the old suite caught)
into a temporary directory, replace the one line, run pytest on the core and
simulator test files (those that need no DDS: the same set every time, or
``--tests``) with the scratch ``src`` first on PYTHONPATH (subprocess tests
included), and list the tests that fail. A clean run (no bug) comes first: it
must pass, else the figures mean nothing. The working tree is never modified.
Prints a table; writes JSON. Asserts nothing (the tests that kill each bug are
in the suite; this script shows which ones do).
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tarfile
import tempfile
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CORE = "src/uav_ugv_formation/uav_ugv_formation/core"


@dataclass(frozen=True)
class Plant:
    """One deliberate one-line bug: the file, the exact original text, its replacement."""

    name: str
    path: str
    old: str
    new: str


PLANTS = (
    Plant("Table 2 overshoot made unsigned", f"{CORE}/metrics.py",
          'return float(x[int(np.argmax(np.abs(x)))]) if x.size else float("nan")',
          'return float(np.max(np.abs(x))) if x.size else float("nan")'),
    Plant("delta dropped from tau_d", f"{CORE}/ugv.py",
          "out[:, :, 0] = 0.7 * np.exp(-0.5 * t) + 0.3 * dl * np.cos(2.0 * t)",
          "out[:, :, 0] = 0.7 * np.exp(-0.5 * t) + 0.3 * np.cos(2.0 * t)"),
    Plant("F(v) feed-forward of (41) dropped", f"{CORE}/torque.py",
          "f = M @ self.vc_dot(v_c, dt) + self.params.V_m(v[1]) @ v_c + self.model.friction(v[0], v[1])",
          "f = M @ self.vc_dot(v_c, dt) + self.params.V_m(v[1]) @ v_c"),
    Plant("gyroscopic sign flipped", f"{CORE}/quadrotor.py",
          "- p.Jr * thetad * omega_r / p.Ix",
          "+ p.Jr * thetad * omega_r / p.Ix"),
)

# The core and simulator tests: every test file that needs neither DDS nor a ROS install.
CORE_TESTS = ("test_certify.py", "test_deploy_anywhere.py", "test_deploy_batch.py", "test_deployment.py",
              "test_efd.py", "test_field.py", "test_ipf.py", "test_kinematic.py", "test_leader.py",
              "test_metrics.py", "test_projection.py", "test_quadrotor.py", "test_robotino.py",
              "test_scenario_errors.py", "test_sim.py", "test_status.py", "test_table2_golden.py",
              "test_torque.py", "test_ugv.py", "test_equation_index.py")


def _copy_tree(dst: Path, tests_rev: str | None) -> None:
    for name in ("src", "config"):
        shutil.copytree(REPO / name, dst / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    for name in ("README.md", "docs"):
        src = REPO / name
        (shutil.copytree if src.is_dir() else shutil.copy2)(src, dst / name)
    if tests_rev is None:
        shutil.copytree(REPO / "test", dst / "test", ignore=shutil.ignore_patterns("__pycache__"))
        return
    blob = subprocess.run(["git", "-C", str(REPO), "archive", "--format=tar", tests_rev, "test"],
                          check=True, capture_output=True).stdout
    with tarfile.open(fileobj=BytesIO(blob)) as tar:
        tar.extractall(dst, filter="data")


def _plant(root: Path, plant: Plant) -> None:
    path = root / plant.path
    text = path.read_text()
    if text.count(plant.old) != 1:
        raise SystemExit(f"planted_bugs: {plant.path}: the line to replace occurs {text.count(plant.old)} times "
                         f"(expected once): {plant.old!r}")
    path.write_text(text.replace(plant.old, plant.new))


def _run_tests(root: Path, files: list[str]) -> dict:
    present = [f for f in files if (root / "test" / f).is_file()]
    xml = root / "junit.xml"
    env = dict(os.environ)
    env["PYTHONPATH"] = str(root / "src" / "uav_ugv_formation") + os.pathsep + env.get("PYTHONPATH", "")
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", f"--junitxml={xml}",
                           *[f"test/{f}" for f in present]], cwd=root, env=env, capture_output=True, text=True)
    wall = time.monotonic() - t0
    failed, total = [], 0
    if xml.is_file():
        for case in ET.parse(xml).getroot().iter("testcase"):
            total += 1
            if case.find("failure") is not None or case.find("error") is not None:
                failed.append(f"{Path(case.get('classname', '').replace('.', '/')).name}.py::{case.get('name')}")
    return {"returncode": proc.returncode, "tests": total, "failed": failed, "files": present,
            "wall_s": round(wall, 1), "tail": proc.stdout.strip().splitlines()[-1:] if proc.stdout else []}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tests-rev", default=None, help="take test/ from this git revision (default: the working tree)")
    ap.add_argument("--tests", nargs="*", default=list(CORE_TESTS), help="test files under test/ to run")
    ap.add_argument("--only", type=int, nargs="*", default=None, help="indices of the plants to run (default all)")
    ap.add_argument("--out", type=Path, default=None, help="write the figures as JSON here")
    args = ap.parse_args(argv)
    report: dict = {"tests_rev": args.tests_rev or "working tree", "plants": []}
    plants = [(i, p) for i, p in enumerate(PLANTS) if args.only is None or i in args.only]
    with tempfile.TemporaryDirectory(prefix="planted_") as tmp:
        clean = Path(tmp) / "clean"
        _copy_tree(clean, args.tests_rev)
        base = _run_tests(clean, args.tests)
        report["clean"] = base
        print(f"clean: {base['tests']} tests, {len(base['failed'])} failed ({base['wall_s']} s)"
              f" over {len(base['files'])} files", flush=True)
        for i, plant in plants:
            root = Path(tmp) / f"plant{i}"
            _copy_tree(root, args.tests_rev)
            _plant(root, plant)
            res = _run_tests(root, args.tests)
            res["name"], res["path"] = plant.name, plant.path
            report["plants"].append(res)
            caught = sorted(set(res["failed"]) - set(base["failed"]))
            res["caught_by"] = caught
            print(f"[{i}] {plant.name} ({Path(plant.path).name}): {len(caught)} of {res['tests']} tests fail"
                  f" ({res['wall_s']} s)", flush=True)
            for name in caught:
                print(f"      {name}")
            shutil.rmtree(root, ignore_errors=True)
    if args.out:
        args.out.write_text(json.dumps(report, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
