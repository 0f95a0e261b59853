"""Fast DDS shared-memory files that no process holds any more ("zombies"), removed after a run.

A Fast DDS participant with the shared-memory transport (the default on one host) creates a segment
(``/dev/shm/fastrtps_<id>`` and ``fastrtps_<id>_el``, about 0.5 MB) and port files
(``fastrtps_port<N>``, ``..._el``, ``sem.fastrtps_port<N>_mutex``), and deletes them when it is
deleted. A process that never deletes its participant leaves them behind: one that was SIGKILLed (the
supervisor's last resort, the fault tests' injections) or one whose DDS teardown was cut short
(:mod:`ros.teardown`). Nothing else removes them: a full test suite left 355 segments (about 170 MB
of RAM in the tmpfs) and 5 ports here.

:func:`clean_zombies` runs Fast DDS's own tool, ``fastdds shm clean`` (``tools/fastdds`` of the
``fastdds`` wheel in the venv): a file is a zombie when no process holds its lock (``fcntl`` on the
``_el`` file), so the files of live participants, this host's other runs included, are kept.
"""
from __future__ import annotations

import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Optional


@dataclass(frozen=True)
class ShmCleaned:
    """What ``fastdds shm clean`` removed (its own counts) and found still in use."""

    ports: int
    segments: int
    ports_in_use: int
    segments_in_use: int

    def line(self) -> str:
        return (f"removed {self.segments} zombie Fast DDS shared-memory segments and {self.ports} ports "
                f"(left by killed or cut-short processes); {self.segments_in_use} segments in use kept")


def fastdds_tool() -> Optional[Path]:
    """``tools/fastdds/fastdds.py`` of the environment this Python runs in, if the ``fastdds`` wheel put it there."""
    tool = Path(sys.prefix) / "tools" / "fastdds" / "fastdds.py"
    return tool if tool.is_file() else None


def parse_clean(output: str) -> Optional[ShmCleaned]:
    """The four counts of ``fastdds shm clean``'s report, or None when it printed no such report."""
    def count(what: str) -> Optional[int]:
        m = re.search(rf"^(\d+) {what}$", output, re.MULTILINE)
        return int(m[1]) if m else None

    got = [count(w) for w in ("zombie ports cleaned", "zombie segments cleaned", "ports in use", "segments in use")]
    if any(c is None for c in got):
        return None
    return ShmCleaned(*got)   # type: ignore[arg-type]


def clean_zombies(timeout_s: float = 10.0) -> Optional[ShmCleaned]:
    """Remove the zombie shared-memory files of every Fast DDS participant on this host; None when the tool is
    not installed, fails or prints no report (the files then stay, as before: nothing depends on it)."""
    tool = fastdds_tool()
    if tool is None:
        return None
    try:
        proc = subprocess.run([sys.executable, str(tool), "shm", "clean"], capture_output=True, text=True,
                              timeout=timeout_s)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return parse_clean(proc.stdout) if proc.returncode == 0 else None
