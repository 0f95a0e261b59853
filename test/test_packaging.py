"""Packaging truth: package.xml declares every runtime dependency the package imports, and nothing it does not;
requirements.txt pins each pip distribution behind them; the tree passes its lint (ruff.toml).

Imports are read from the source with ``ast`` (every module of the package, lazy imports inside functions
included), so an import added without its ``<exec_depend>`` fails here, not on a robot.
"""
from __future__ import annotations

import ast
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PKG = REPO / "src" / "uav_ugv_formation"
SOURCE = PKG / "uav_ugv_formation"

# import name -> (rosdep key in package.xml, pip distribution pinned in requirements.txt or None for ROS packages).
# Keys of pip-only packages follow rosdep's python.yaml convention "<name>-pip".
THIRD_PARTY = {
    "numpy": ("python3-numpy", "numpy"),
    "scipy": ("python3-scipy", "scipy"),
    "yaml": ("python3-yaml", "PyYAML"),
    "matplotlib": ("python3-matplotlib", "matplotlib"),
    "mcap": ("python3-mcap-pip", "mcap"),
    "rosbags": ("python3-rosbags-pip", "rosbags"),
    "foxglove": ("python3-foxglove-sdk-pip", "foxglove-sdk"),
}
ROS_PACKAGES = {"rclpy", "ament_index_python", "builtin_interfaces", "diagnostic_msgs", "geometry_msgs", "nav_msgs",
                "rosgraph_msgs", "sensor_msgs", "std_msgs", "tf2_msgs", "uav_ugv_msgs", "visualization_msgs"}


def imported_modules(root: Path) -> dict[str, set[str]]:
    """Top-level names of the absolute imports under ``root`` -> the files that import them."""
    found: dict[str, set[str]] = {}
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            for n in names:
                found.setdefault(n.split(".")[0], set()).add(str(path.relative_to(root)))
    return found


def exec_depends(package_xml: Path) -> set[str]:
    root = ET.parse(package_xml).getroot()
    return {e.text.strip() for tag in ("exec_depend", "depend") for e in root.iter(tag) if e.text}


def runtime_imports() -> dict[str, set[str]]:
    return {m: f for m, f in imported_modules(SOURCE).items()
            if m not in sys.stdlib_module_names and m not in ("__future__", "uav_ugv_formation")}


def test_every_runtime_import_is_declared_in_package_xml():
    declared = exec_depends(PKG / "package.xml")
    unknown = {m: sorted(f) for m, f in runtime_imports().items() if m not in THIRD_PARTY and m not in ROS_PACKAGES}
    assert not unknown, f"imports this test does not map to a rosdep key (add them to THIRD_PARTY/ROS_PACKAGES): {unknown}"
    missing = {m: sorted(f) for m, f in runtime_imports().items()
               if (THIRD_PARTY[m][0] if m in THIRD_PARTY else m) not in declared}
    assert not missing, f"imported but not an <exec_depend> of package.xml: {missing}"


def test_package_xml_declares_nothing_the_package_does_not_import():
    used = {THIRD_PARTY[m][0] if m in THIRD_PARTY else m for m in runtime_imports()}
    stale = exec_depends(PKG / "package.xml") - used
    assert not stale, f"<exec_depend> of package.xml that no module imports: {sorted(stale)}"


def test_requirements_pin_every_pip_dependency():
    pins = {}
    for line in (REPO / "requirements.txt").read_text().splitlines():
        m = re.match(r"^([A-Za-z0-9_.\-]+)==(\S+)", line.strip())
        if m:
            pins[m.group(1).lower()] = m.group(2)
    needed = {THIRD_PARTY[m][1].lower() for m in runtime_imports() if m in THIRD_PARTY}
    assert needed <= set(pins), f"imported, not pinned in requirements.txt: {sorted(needed - set(pins))}"
    for tool in ("ruff", "psutil"):             # the lint below and bench/perf.py
        assert tool in pins, f"{tool} is not pinned in requirements.txt"


def test_the_import_scan_sees_lazy_imports(tmp_path):
    """The scan is not vacuous: an import inside a function, a dotted one, and relative ones are classified."""
    (tmp_path / "m.py").write_text("import os\nfrom . import x\ndef f():\n    import mcap.writer\n"
                                   "    from scipy.spatial import transform\n")
    assert imported_modules(tmp_path) == {"os": {"m.py"}, "mcap": {"m.py"}, "scipy": {"m.py"}}


def _ruff(*args: str) -> subprocess.CompletedProcess:
    try:
        return subprocess.run([sys.executable, "-m", "ruff", *args], cwd=REPO, capture_output=True, text=True,
                              timeout=300)
    except FileNotFoundError:               # pragma: no cover - python itself missing
        pytest.fail("python -m ruff could not start")


def test_the_tree_passes_ruff():
    """ruff.toml's rules (pyflakes F, syntax E9, bugbear B) over src/, bench/, test/, scripts/: no finding."""
    r = _ruff("check", "--no-cache", "--output-format", "concise", ".")
    assert "No module named ruff" not in r.stderr, "ruff is not installed: run scripts/setup.sh (requirements.txt pins it)"
    assert r.returncode == 0, f"ruff check found faults:\n{r.stdout}{r.stderr}"


def test_ruff_catches_a_planted_fault(tmp_path):
    """The lint is live: an undefined name and a mutable default are reported with ruff.toml's rules."""
    bad = tmp_path / "bad.py"
    bad.write_text("def f(x=[]):\n    return undefined_name + x\n")
    r = _ruff("check", "--no-cache", "--config", str(REPO / "ruff.toml"), "--output-format", "concise", str(bad))
    assert r.returncode == 1 and "F821" in r.stdout and "B006" in r.stdout, r.stdout + r.stderr
