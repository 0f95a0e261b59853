"""bench/progress.py: remaining time at the average rate; one updating line on a terminal, plain lines otherwise."""
from __future__ import annotations

import io
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from progress import Progress, clock_text  # noqa: E402


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


class Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_remaining_time_is_the_average_rate_so_far():
    clock = Clock()
    bar = Progress("x", total=40.0, stream=io.StringIO(), now=clock)
    assert bar.remaining_s() != bar.remaining_s()          # nan before any work
    clock.t += 30.0
    bar.update(10.0, "a")
    assert bar.remaining_s() == pytest.approx(90.0)        # 30 s for 10 units: 30 units left -> 90 s
    clock.t += 30.0
    bar.update(30.0)
    assert bar.remaining_s() == pytest.approx(20.0)        # 60 s for 30 units: 10 left -> 20 s
    assert "75%" in bar.text() and "1:00 elapsed" in bar.text() and "~0:20 left: a" in bar.text()
    assert clock_text(3725) == "1:02:05" and clock_text(float("nan")) == "?"


def test_plain_lines_when_not_a_terminal():
    clock, out = Clock(), io.StringIO()
    bar = Progress("perf", total=4.0, stream=out, now=clock, plain_interval_s=10.0)
    bar.update(1.0, "run 1")
    clock.t += 1.0
    bar.update(1.5, "run 1")        # same step, within 10 s: no line
    clock.t += 1.0
    bar.update(2.0, "run 2")        # a new step: a line
    bar.close()
    lines = out.getvalue().split("\n")
    assert "\r" not in out.getvalue() and "\x1b" not in out.getvalue()
    assert [ln.split(": ", 1)[-1] for ln in lines if ln] == ["run 1", "run 2", "done"]
    assert lines[-2].startswith("[perf] 100%")


def test_one_updating_line_on_a_terminal():
    clock, out = Clock(), Tty()
    bar = Progress("paper", total=2.0, stream=out, now=clock, min_interval_s=0.2)
    for i in range(5):
        clock.t += 0.5
        bar.update(0.3 * i, "seed 7")
    text = out.getvalue()
    assert "\n" not in text                                  # never a new line while running
    assert text.count("\r") == 5 and text.count("\x1b[K") == 5
    bar.write("a table line")                               # erases the progress line, then a line of its own
    assert out.getvalue().endswith("\r\x1b[Ka table line\n")
    bar.close()
    assert out.getvalue().endswith("\x1b[K\n") and "100%" in out.getvalue().rsplit("\r", 1)[-1]


def test_stdout_guard_erases_the_line_before_prints(monkeypatch):
    out, stdout = Tty(), io.StringIO()
    monkeypatch.setattr(sys, "stdout", stdout)
    bar = Progress("perf", total=1.0, stream=out, now=Clock()).guard()
    bar.update(0.5, "rtf")
    print("figures")
    assert out.getvalue().endswith("\r\x1b[K") and stdout.getvalue() == "figures\n"
    bar.close()
    assert sys.stdout is stdout
