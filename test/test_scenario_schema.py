"""The scenario schema (core/sections.py) and docs/scenario.md's key tables agree: keys, defaults, units.

And the generic loader (core/schema.py) against hand-made sections: each kind of
value, the dotted key of each kind of error, defaults kept from the parent.
"""
from __future__ import annotations

import dataclasses
import enum
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import pytest
import yaml

from uav_ugv_formation.core import schema
from uav_ugv_formation.core.errors import ScenarioError
from uav_ugv_formation.core.sections import ScenarioFile

DOC = Path(__file__).resolve().parents[1] / "docs" / "scenario.md"
KEYS = {k: (f, tp) for k, f, tp in schema.walk(ScenarioFile)}


def _doc_rows() -> dict[str, str]:
    """dotted key -> the table row that documents it (section headings give the prefix)."""
    rows: dict[str, str] = {}
    prefix = ""
    for line in DOC.read_text().splitlines():
        head = re.match(r"## `(\w+)`", line)
        if line.startswith("## "):
            prefix = head.group(1) if head and "and" not in line else ""
        cell = re.match(r"\| ((?:`[\w.]+`(?:, )?)+) \|", line)
        if not cell or prefix is None:
            continue
        for name in re.findall(r"`([\w.]+)`", cell.group(1)):
            full = name if ("." in name and name.split(".")[0] in ("torque", "case1")) or not prefix else (
                f"{prefix}.{name}")
            rows[full] = line
    return rows


ROWS = _doc_rows()


def test_every_documented_key_is_in_the_schema():
    assert len(ROWS) > 40
    assert sorted(k for k in ROWS if k not in KEYS) == []


def test_every_schema_key_is_documented():
    """A key is documented by its own row, or named in its parent section's row (``leader.params``: ``mass g ...``)."""
    missing = []
    for k in KEYS:
        if k in ROWS or any(r.startswith(k + ".") for r in ROWS):
            continue
        parent, _, leaf = k.rpartition(".")
        while parent and parent not in ROWS:
            parent = parent.rpartition(".")[0]
        if not parent or (leaf not in ROWS[parent] and "see `core/" not in ROWS[parent]):
            missing.append(k)
    assert missing == []


def _literal(text: str):
    """A default as docs/scenario.md writes it ("2", "`sign`", "[1.5, 1.5]", "true"), or None when it is prose."""
    text = text.strip()
    tick = re.fullmatch(r"`([^`]+)`", text)
    if tick:
        return yaml.safe_load(tick.group(1))
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return None
    return value if isinstance(value, (bool, int, float, list)) else None


def _same(doc, default) -> bool:
    if isinstance(default, enum.Enum):
        default = default.value
    if isinstance(default, tuple):
        return isinstance(doc, list) and len(doc) == len(default) and all(_same(a, b) for a, b in zip(doc, default))
    if isinstance(default, bool) or isinstance(doc, bool):
        return doc is default
    if isinstance(default, (int, float)) and isinstance(doc, (int, float)):
        return math.isclose(doc, default)
    return doc == default


def _documented_defaults():
    for k, line in ROWS.items():
        cells = [c.strip() for c in line.strip("|").split("|")]
        m = re.fullmatch(r"no \((.*)\)", cells[1])
        text = m.group(1) if m else cells[1] if cells[1] not in ("yes", "no", "one of") else None
        if text is not None and (doc := _literal(text)) is not None:
            yield k, doc
        for inline in re.findall(r"`(\{[^`]*\})`", cells[2]):     # "{v: 0.1, w: 0.12}": the sub-keys' defaults
            mapping = yaml.safe_load(inline)
            if isinstance(mapping, dict) and all(isinstance(v, (int, float)) for v in mapping.values()):
                for sub, v in mapping.items():
                    yield f"{k}.{sub}", v


def test_documented_defaults_are_the_schema_defaults():
    checked = dict(_documented_defaults())
    assert len(checked) >= 25
    wrong = {k: (doc, default) for k, doc in checked.items()
             if not _same(doc, default := schema.default_of(KEYS[k][0]))
             and not (isinstance(doc, str) and not isinstance(default, str))}   # "`blend_s`": another key's value
    assert wrong == {}
    # gamma of (45): written once (core/torque.py), documented as such
    assert checked["torque.gamma"] == [1.15, 0.435]


UNIT = re.compile(r"(1/)?(m|s|rad|N|kg|N·m|N m|kg·m²|kg m²)(/(s|m|rad)²?)?²?")


def test_documented_units_are_the_schema_units():
    """A row that gives a unit in brackets gives the schema's; a schema unit is given by its row or its key's name."""
    wrong = {}
    for k, line in ROWS.items():
        unit = schema.info(KEYS[k][0]).unit
        if dataclasses.is_dataclass(KEYS[k][1]):
            continue                                     # a section: its keys carry the units
        brackets = [b.replace("·", " ") for b in re.findall(r"\[([^\[\]]+)\]", line.split("|")[3])
                    if all(UNIT.fullmatch(u) for u in b.split(", "))]
        if brackets and brackets[-1] != unit:
            wrong[k] = (brackets[-1], unit)
        elif unit and not brackets and not re.search(r"_(m|s)$", k):
            wrong[k] = ("no unit in docs", unit)
    assert wrong == {}


def test_required_keys_are_documented_as_required():
    for k, line in ROWS.items():
        req = [c.strip() for c in line.strip("|").split("|")][1]
        if req in ("yes", "no") or req.startswith("no ("):
            assert (req == "yes") == schema.required(KEYS[k][0]), k


# ----------------------------------------------------------------------------- the loader itself
class Colour(str, enum.Enum):
    RED = "red"
    BLUE = "blue"


@dataclass(frozen=True)
class Inner:
    gain: float = schema.key(2.0, "1/s", positive=True)
    limit: float = schema.key(math.inf, "m", nonneg=True, allow_inf=True)


@dataclass(frozen=True)
class Outer:
    count: int = schema.key(unit="", lo=1, hi=20)
    pair: tuple[float, float] = schema.key((1.0, 2.0), "m", positive=True)
    colour: Colour = schema.key(Colour.RED)
    on: bool = schema.key(False)
    inner: Inner = schema.key(factory=lambda: Inner(gain=3.0))
    note: Optional[str] = schema.key(None)

    def _check(self, k: str) -> None:
        if self.on and self.colour is Colour.BLUE:
            raise ScenarioError(f"{k}.on", "not with blue")


def test_loader_types_every_value_and_keeps_defaults():
    o = schema.load(Outer, {"count": 3, "pair": [0.5, 4], "colour": "blue", "inner": {"limit": 7}}, "top")
    assert o == Outer(count=3, pair=(0.5, 4.0), colour=Colour.BLUE, on=False, inner=Inner(gain=3.0, limit=7.0))
    assert isinstance(o.pair[1], float) and o.colour is Colour.BLUE
    # a nested section keeps its parent's default for keys not given (gain 3.0, not Inner's 2.0)
    assert schema.load(Outer, {"count": 1, "inner": {}}, "top").inner.gain == 3.0
    assert schema.load(Outer, {"count": 1, "inner": {"limit": float("inf")}}, "top").inner.limit == math.inf


@pytest.mark.parametrize("cfg, key, words", [
    ({}, "top.count", "missing required key"),
    ({"count": 1, "size": 2}, "top.size", "unknown key"),
    ({"count": 0}, "top.count", "from 1 to 20"),
    ({"count": True}, "top.count", "integer"),
    ({"count": 1, "pair": [1.0]}, "top.pair", "expected 2 values, got 1"),
    ({"count": 1, "pair": [1.0, -1.0]}, "top.pair[1]", "> 0"),
    ({"count": 1, "pair": [1.0, float("nan")]}, "top.pair[1]", "finite"),
    ({"count": 1, "colour": "green"}, "top.colour", "must be 'red' or 'blue', got 'green'"),
    ({"count": 1, "on": "yes"}, "top.on", "true or false"),
    ({"count": 1, "inner": {"gain": 0}}, "top.inner.gain", "> 0"),
    ({"count": 1, "inner": {"limit": -1}}, "top.inner.limit", ">= 0"),
    ({"count": 1, "inner": {"kp": 1}}, "top.inner.kp", "unknown key"),
    ({"count": 1, "on": True, "colour": "blue"}, "top.on", "not with blue"),
    ({"count": 1, "note": 5}, "top.note", "string"),
])
def test_loader_errors_name_the_dotted_key(cfg, key, words):
    with pytest.raises(ScenarioError) as err:
        schema.load(Outer, cfg, "top")
    assert err.value.key == key and words in str(err.value)
