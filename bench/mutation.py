"""Mutation testing of the physics in core/ with mutmut 3 (bench/mutation.md has the figures).

    python bench/mutation.py [--tests-rev REV] [--workdir DIR] [--max-children 2] [--modules m1,m2]
                             [--physics | --functions f1,f2] [--resume] [--summary-only]
                             [--survivors FILE] [--out bench/results/mutation.json]

Builds a scratch project in DIR (default: $TMPDIR/uav_ugv_mutation[_REV]) that mutmut can work in
without touching the repository: the package as ``src/uav_ugv_formation`` (mutmut's module names
come from the path under ``src/``), ``test/`` (from git revision REV with ``--tests-rev``, e.g.
``main`` for the score before a change), ``config/`` and a ``setup.cfg`` with the ``[mutmut]``
section: the physics modules of core/ (:data:`MODULES`) are mutated and the fast unit tests of
:data:`TESTS` run (no graph, no DDS, no subprocess: a run of the 13 modules takes tens of minutes
on 2 cores; the slow simulator tests would multiply that). Then ``mutmut run`` (only the venv on
the path, never the colcon install, so nothing unmutated shadows the mutants), and a summary per
module of killed / survived / timeout / suspicious / no tests, from mutmut's own ``.meta`` files,
and the survivors counted by function. The score is (killed + timeout) / (killed + survived +
timeout + suspicious + no tests): a mutant no test runs counts as not killed.
``--physics`` (or ``--functions``) mutates only the functions of :data:`PHYSICS` (and counts only
them); ``--resume`` after a stopped run tests only the mutants still undecided;
``--retest-survivors`` retests only the survivors, with test/ taken afresh (after adding tests). ``--survivors FILE`` writes the diff of every surviving mutant (``mutmut show``) for review.
Prints figures; asserts nothing. mutmut is pinned in bench/requirements-mutation.txt and is not a
dependency of the project or of CI.
"""
from __future__ import annotations

import argparse
import fnmatch
import json
import os
import shutil
import subprocess
import sys
import tarfile
import tempfile
import time
from collections import Counter
from io import BytesIO
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / "src" / "uav_ugv_formation" / "uav_ugv_formation"

# core/ modules with physics (the maths of the paper and the robot models)
MODULES = ("metrics", "ugv", "torque", "kinematic", "tvf", "efd", "ipf", "deployment", "quadrotor",
           "leader_reference", "projection", "robotino", "se2")
# fast unit tests of those modules (the slow simulator, graph and subprocess tests are left out)
TESTS = ("test_metrics.py", "test_ugv.py", "test_torque.py", "test_quadrotor.py", "test_kinematic.py", "test_tvf.py",
         "test_efd.py", "test_ipf.py", "test_deployment.py", "test_leader.py", "test_projection.py",
         "test_robotino.py")
# the functions with physics, for ``--physics``: the four planted bugs' modules whole, and of quadrotor.py its
# model (6)-(9), PID (48) and (47), not its scenario parsers or leader bookkeeping
PHYSICS = ("metrics.*", "torque.*", "ugv.*", "kinematic.*", "quadrotor.rotor_speed_mix", "quadrotor.thrust_direction",
           "quadrotor.state_derivative", "quadrotor.rk4_step", "quadrotor.Pid.update",
           "quadrotor.QuadrotorLeader._attitude_reference")


def mutant_pattern(function: str) -> str:
    """``quadrotor.Pid.update`` -> mutmut's fnmatch pattern of that function's mutants (``ugv.*``: a module)."""
    module, _, rest = function.partition(".")
    prefix = f"uav_ugv_formation.core.{module}."
    if rest in ("", "*"):
        return prefix + "*"
    cls, _, meth = rest.rpartition(".")
    return prefix + (f"xǁ{cls}ǁ{meth}__mutmut_*" if cls else f"x_{rest}__mutmut_*")


# mutmut's own exit-code classes (mutmut/stats.py), grouped as the figures quote them
GROUP = {"caught by type check": "killed", "segfault": "suspicious", "check was interrupted by user": "not checked"}


def _status(code: int | None) -> str:
    from mutmut.stats import status_by_exit_code     # mutmut is a bench-only dependency
    status = status_by_exit_code[code]
    return GROUP.get(status, status)


def _function(key: str) -> str:
    """``uav_ugv_formation.core.torque.xǁVelocityServoǁtorques__mutmut_3`` -> ``torque.VelocityServo.torques``."""
    name = key.rsplit("__mutmut_", 1)[0].split("uav_ugv_formation.core.", 1)[-1]
    module, _, func = name.partition(".")
    if func.startswith("xǁ"):                      # a method: xǁClassǁmethod
        return f"{module}." + func[2:].replace("ǁ", ".")
    return f"{module}.{func[2:] if func.startswith('x_') else func}"   # a function: x_name


def build(workdir: Path, tests_rev: str | None, modules: list[str], tests: list[str]) -> list[str]:
    """Lay out the scratch project; return the test files present."""
    if workdir.exists():
        shutil.rmtree(workdir)
    workdir.mkdir(parents=True)
    shutil.copytree(PACKAGE, workdir / "src" / "uav_ugv_formation", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(REPO / "config", workdir / "config")
    if tests_rev is None:
        shutil.copytree(REPO / "test", workdir / "test", ignore=shutil.ignore_patterns("__pycache__"))
    else:
        blob = subprocess.run(["git", "-C", str(REPO), "archive", "--format=tar", tests_rev, "test"], check=True,
                              capture_output=True).stdout
        with tarfile.open(fileobj=BytesIO(blob)) as tar:
            tar.extractall(workdir, filter="data")
    present = [t for t in tests if (workdir / "test" / t).is_file()]
    only = "\n".join(f"    src/uav_ugv_formation/core/{m}.py" for m in modules)
    selection = "\n".join(f"    test/{t}" for t in present)
    (workdir / "setup.cfg").write_text(
        "[mutmut]\n"
        "source_paths = src\n"
        f"only_mutate =\n{only}\n"
        f"pytest_add_cli_args_test_selection =\n{selection}\n"
        "pytest_add_cli_args =\n    -p\n    no:cacheprovider\n    -q\n"
        "also_copy =\n    config\n")
    return present


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "AMENT_PREFIX_PATH", "COLCON_PREFIX_PATH")}
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    return env


def _selected(key: str, patterns: list[str] | None) -> bool:
    return patterns is None or any(fnmatch.fnmatch(key, p) for p in patterns)


def unchecked(workdir: Path, patterns: list[str] | None, status: str = "not checked") -> list[str]:
    """The mutants of ``patterns`` with this status (undecided: to resume a stopped run; survived: to retest)."""
    out = []
    for meta in sorted((workdir / "mutants" / "src").rglob("*.py.meta")):
        codes = json.loads(meta.read_text())["exit_code_by_key"]
        out += [k for k, c in codes.items() if _status(c) == status and _selected(k, patterns)]
    return out


def refresh_tests(workdir: Path, tests_rev: str | None) -> None:
    """Replace the scratch project's test/ (and mutmut's copy of it) by the tests of REV or the working tree."""
    for dst in (workdir, workdir / "mutants"):
        shutil.rmtree(dst / "test", ignore_errors=True)
        if tests_rev is None:
            shutil.copytree(REPO / "test", dst / "test", ignore=shutil.ignore_patterns("__pycache__"))
        else:
            blob = subprocess.run(["git", "-C", str(REPO), "archive", "--format=tar", tests_rev, "test"],
                                  check=True, capture_output=True).stdout
            with tarfile.open(fileobj=BytesIO(blob)) as tar:
                tar.extractall(dst, filter="data")


def summarise(workdir: Path, patterns: list[str] | None = None) -> dict:
    per_module: dict[str, Counter] = {}
    survivors: list[str] = []
    for meta in sorted((workdir / "mutants" / "src").rglob("*.py.meta")):
        module = meta.name[:-len(".py.meta")]
        codes = {k: c for k, c in json.loads(meta.read_text())["exit_code_by_key"].items() if _selected(k, patterns)}
        if not codes:
            continue
        counts = Counter(_status(c) for c in codes.values())
        per_module[module] = counts
        survivors += [k for k, c in codes.items() if _status(c) == "survived"]
    rows = {}
    for module, c in per_module.items():
        total = sum(c.values())
        decided = c["killed"] + c["survived"] + c["timeout"] + c["suspicious"] + c["no tests"]
        rows[module] = {**{k: c[k] for k in ("killed", "survived", "timeout", "suspicious", "no tests",
                                             "skipped", "not checked")}, "total": total,
                        "score": round((c["killed"] + c["timeout"]) / decided, 4) if decided else None}
    tot = Counter()
    for c in per_module.values():
        tot.update(c)
    decided = tot["killed"] + tot["survived"] + tot["timeout"] + tot["suspicious"] + tot["no tests"]
    by_function = Counter(_function(k) for k in survivors)
    return {"modules": rows, "survivors": sorted(survivors), "survivors_by_function": dict(by_function.most_common()),
            "total": {**{k: tot[k] for k in ("killed", "survived", "timeout", "suspicious", "no tests", "skipped",
                                             "not checked")}, "total": sum(tot.values()),
                      "score": round((tot["killed"] + tot["timeout"]) / decided, 4) if decided else None}}


def print_table(summary: dict) -> None:
    cols = ("killed", "survived", "timeout", "suspicious", "no tests", "total", "score")
    print(f"{'module':18s}" + "".join(f"{c:>11s}" for c in cols))
    for module, row in sorted(summary["modules"].items()) + [("TOTAL", summary["total"])]:
        cells = [f"{row[c]:11d}" if c != "score" else
                 (f"{100 * row[c]:10.1f}%" if row[c] is not None else f"{'-':>11s}") for c in cols]
        print(f"{module:18s}" + "".join(cells))
    print("survivors by function:")
    for name, n in summary["survivors_by_function"].items():
        print(f"  {n:4d}  {name}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tests-rev", default=None, help="take test/ from this git revision (default: the working tree)")
    ap.add_argument("--workdir", type=Path, default=None)
    ap.add_argument("--max-children", type=int, default=2)
    ap.add_argument("--modules", default=",".join(MODULES), help="comma-separated core modules to mutate")
    ap.add_argument("--functions", default=None,
                    help="comma-separated functions to mutate, e.g. quadrotor.state_derivative,ugv.* (default all)")
    ap.add_argument("--physics", action="store_true", help="--functions of the physics preset (PHYSICS)")
    ap.add_argument("--resume", action="store_true",
                    help="keep DIR and test only the mutants not decided yet (after a stopped run)")
    ap.add_argument("--retest-survivors", action="store_true",
                    help="keep DIR, take test/ afresh (REV or the working tree) and retest only the survivors "
                         "(mutmut collects the new tests' coverage first)")
    ap.add_argument("--summary-only", action="store_true", help="only summarise an existing DIR")
    ap.add_argument("--survivors", type=Path, default=None, help="write the diff of every survivor here")
    ap.add_argument("--out", type=Path, default=None, help="write the figures as JSON here")
    args = ap.parse_args(argv)
    suffix = f"_{args.tests_rev}" if args.tests_rev else ""
    workdir = args.workdir or Path(tempfile.gettempdir()) / f"uav_ugv_mutation{suffix}"
    modules = [m.strip() for m in args.modules.split(",") if m.strip()]
    functions = list(PHYSICS) if args.physics else (args.functions.split(",") if args.functions else None)
    patterns = [mutant_pattern(f.strip()) for f in functions] if functions else None
    wall = None
    if not args.summary_only:
        names = patterns or []
        if args.retest_survivors and workdir.exists():
            names = unchecked(workdir, patterns, "survived")
            refresh_tests(workdir, args.tests_rev)
            print(f"mutation: retesting {len(names)} survivors in {workdir} with fresh tests", flush=True)
        elif args.resume and workdir.exists():
            names = unchecked(workdir, patterns)
            print(f"mutation: resuming {len(names)} undecided mutants in {workdir}", flush=True)
        else:
            present = build(workdir, args.tests_rev, modules, list(TESTS))
            print(f"mutation: {len(modules)} modules, {len(present)} test files, in {workdir}", flush=True)
        t0 = time.monotonic()
        proc = None
        if names or not (args.resume or args.retest_survivors):
            proc = subprocess.run([sys.executable, "-m", "mutmut", "run", "--max-children", str(args.max_children),
                                   *names], cwd=workdir, env=_env(), stdout=subprocess.DEVNULL,
                                  stderr=subprocess.PIPE, text=True)
        wall = time.monotonic() - t0
        if proc is not None and proc.returncode != 0:
            print(proc.stderr[-3000:], file=sys.stderr)
            print(f"mutation: mutmut run exited {proc.returncode}", file=sys.stderr)
            return 1
    summary = summarise(workdir, patterns)
    summary.update({"tests_rev": args.tests_rev or "working tree", "modules_mutated": modules, "functions": functions,
                    "tests": list(TESTS), "wall_s": round(wall, 1) if wall is not None else None,
                    "max_children": args.max_children})
    print_table(summary)
    if wall is not None:
        print(f"wall time {wall:.0f} s with --max-children {args.max_children}")
    if args.survivors:
        with args.survivors.open("w") as fh:
            for name in summary["survivors"]:
                show = subprocess.run([sys.executable, "-m", "mutmut", "show", name], cwd=workdir, env=_env(),
                                      capture_output=True, text=True)
                fh.write(f"=== {name}\n{show.stdout}\n")
    if args.out:
        args.out.write_text(json.dumps(summary, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
