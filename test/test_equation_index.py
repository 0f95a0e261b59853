"""The equation index of docs/maths.md: every cited function exists, cites its equation and documents its
arguments; every cited test exists; every equation (1)-(53) of the paper is in exactly one table.

The docstring rule follows python-control's tests/docstrings_test.py: a law's docstring names each of its
parameters (with unit and shape, which a reader checks; this test checks the name is there).
"""
import ast
import importlib
import inspect
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
N_EQUATIONS = 53            # the paper numbers its equations (1) to (53)
ROW = re.compile(r"^\|\s*([^|]+?)\s*\|(.*)\|\s*$")


def _section() -> str:
    text = (REPO / "docs" / "maths.md").read_text()
    start = text.index("## Equation index")
    end = text.find("\n## ", start + 1)
    return text[start:] if end < 0 else text[start:end]


def _tables() -> tuple[list[tuple[str, list[str], list[str]]], list[str]]:
    """(label, functions, tests) of the index rows; labels of the "not implemented" rows."""
    index, missing = [], []
    for line in _section().splitlines():
        m = ROW.match(line)
        if not m or m.group(1) in ("Eq.", "---"):
            continue
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip()[1:-1])]     # "\|" is a pipe in a cell
        if len(cells) == 4:
            index.append((cells[0], re.findall(r"`([\w.]+)`", cells[2]), re.findall(r"`([\w.]+::\w+)`", cells[3])))
        elif len(cells) == 2:
            missing.append(cells[0])
    return index, missing


INDEX, MISSING = _tables()


def _resolve(name: str):
    module, *attrs = name.split(".")
    obj = importlib.import_module(f"uav_ugv_formation.core.{module}")
    for a in attrs:
        obj = inspect.getattr_static(obj, a)
    return obj.fget if isinstance(obj, property) else getattr(obj, "__func__", obj)


def test_the_index_was_parsed():
    assert len(INDEX) >= 40 and len(MISSING) >= 5
    assert all(funcs and tests for _, funcs, tests in INDEX)


def test_every_equation_is_in_exactly_one_table():
    numbered = [label for label, _, _ in INDEX if re.fullmatch(r"\(\d+\)", label)] + MISSING
    assert sorted(numbered, key=lambda s: int(s.strip("()"))) == [f"({n})" for n in range(1, N_EQUATIONS + 1)]


@pytest.mark.parametrize("label,name", [(label, f) for label, funcs, _ in INDEX for f in funcs])
def test_cited_function_exists_and_cites_its_equation(label, name):
    obj = _resolve(name)
    doc = inspect.getdoc(obj) or ""
    assert label in doc, f"{name}: docstring does not cite {label}"


@pytest.mark.parametrize("name", sorted({f for _, funcs, _ in INDEX for f in funcs}))
def test_cited_function_documents_every_argument(name):
    obj = _resolve(name)
    if inspect.isclass(obj):
        return      # a class is cited for what its methods do together; they are cited on their own
    doc = inspect.getdoc(obj) or ""
    params = [p for p in inspect.signature(obj).parameters if p not in ("self", "cls")]
    undocumented = [p for p in params if not re.search(rf"(?<![\w.]){re.escape(p)}(?!\w)", doc)]
    assert not undocumented, f"{name}: docstring does not name {undocumented}"


def _test_names(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    return {n.name for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))}


@pytest.mark.parametrize("ref", sorted({t for _, _, tests in INDEX for t in tests}))
def test_cited_test_exists(ref):
    file, name = ref.split("::")
    path = REPO / "test" / file
    assert path.is_file(), ref
    assert name in _test_names(path), ref
