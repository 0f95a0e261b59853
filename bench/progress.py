"""Progress and remaining time for the long benchmark runs (bench/perf.py, bench/paper.py).

    from progress import Progress
    bar = Progress("perf", total=12.0)        # total work, in any unit (runs, weighted runs, seconds)
    bar.update(3.5, "rtf N = 6, recording")   # work done so far, and what is running now
    bar.advance(1.0, "...")                   # or: add to the work done
    bar.close("done")                         # final line (always a line of its own)

On a terminal (``stream.isatty()``) it keeps one line up to date (carriage
return and erase-to-end-of-line), at most every ``min_interval_s``; otherwise
(a log file, CI) it prints plain lines, at most one every ``plain_interval_s``
unless the described step changes. Remaining time = elapsed × (total − done) /
done, the average rate so far, so it is only as good as the weights given.
Writes to stderr by default, so the figures on stdout stay clean; on a
terminal, :meth:`guard` makes ``print`` to stdout first erase the progress line
(which the next update redraws), so tables and the line do not mix.
"""
from __future__ import annotations

import sys
import time
from typing import Callable, Optional, TextIO


def clock_text(seconds: float) -> str:
    """'1:05' for 65 s, '1:01:05' above an hour, '?' when unknown."""
    if seconds != seconds or seconds < 0 or seconds == float("inf"):
        return "?"
    s = int(round(seconds))
    h, rem = divmod(s, 3600)
    m, s = divmod(rem, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


class Progress:
    """One progress report of a run of ``total`` units of work."""

    def __init__(self, label: str, total: float, stream: Optional[TextIO] = None,
                 now: Callable[[], float] = time.monotonic, min_interval_s: float = 0.2,
                 plain_interval_s: float = 10.0) -> None:
        self.label = label
        self.total = max(float(total), 1e-12)
        self.stream = stream if stream is not None else sys.stderr
        self.now = now
        self.t0 = now()
        self.done = 0.0
        self.what = ""
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.min_interval = min_interval_s
        self.plain_interval = plain_interval_s
        self._last_shown = -float("inf")
        self._last_what: Optional[str] = None
        self._width = 0

    def remaining_s(self) -> float:
        """Seconds left at the average rate so far (nan before any work is done)."""
        if self.done <= 0.0:
            return float("nan")
        return (self.now() - self.t0) * max(self.total - self.done, 0.0) / self.done

    def text(self) -> str:
        frac = min(self.done / self.total, 1.0)
        return (f"[{self.label}] {100 * frac:3.0f}%  {clock_text(self.now() - self.t0)} elapsed, "
                f"~{clock_text(self.remaining_s())} left" + (f": {self.what}" if self.what else ""))

    def update(self, done: float, what: Optional[str] = None) -> None:
        self.done = min(max(float(done), 0.0), self.total)
        if what is not None:
            self.what = what
        now = self.now()
        if self.tty:
            if now - self._last_shown < self.min_interval and self.what == self._last_what:
                return
            line = self.text()
            self.stream.write("\r" + line + "\x1b[K")
        else:
            if now - self._last_shown < self.plain_interval and self.what == self._last_what:
                return
            self.stream.write(self.text() + "\n")
        self.stream.flush()
        self._last_shown = now
        self._last_what = self.what

    def advance(self, units: float = 1.0, what: Optional[str] = None) -> None:
        self.update(self.done + units, what)

    def guard(self) -> "Progress":
        """On a terminal: replace sys.stdout by a proxy that erases the progress line before each write."""
        if self.tty and not isinstance(sys.stdout, _Guarded):
            sys.stdout = _Guarded(sys.stdout, self)
        return self

    def _erase(self) -> None:
        if self._last_what is not None:
            self.stream.write("\r\x1b[K")
            self.stream.flush()
            self._last_what = None          # redraw at the next update

    def write(self, line: str) -> None:
        """A line of output that must not be overwritten by the progress line."""
        if self.tty:
            self._erase()
        self.stream.write(line.rstrip("\n") + "\n")
        self.stream.flush()

    def close(self, what: str = "done") -> None:
        self.done = self.total
        self.what = what
        self.stream.write(("\r" + self.text() + "\x1b[K\n") if self.tty else self.text() + "\n")
        self.stream.flush()
        self._last_what = None
        if isinstance(sys.stdout, _Guarded) and sys.stdout.bar is self:
            sys.stdout = sys.stdout.inner


class _Guarded:
    """sys.stdout, erasing the progress line before each write (terminal only)."""

    def __init__(self, inner: TextIO, bar: Progress) -> None:
        self.inner, self.bar = inner, bar

    def write(self, text: str) -> int:
        if text:
            self.bar._erase()
        return self.inner.write(text)

    def __getattr__(self, name: str):
        return getattr(self.inner, name)
