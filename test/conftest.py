"""Make the in-tree package importable before and after a colcon install; shared fixtures."""
import os
import sys

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(REPO, "src", "uav_ugv_formation"))


@pytest.fixture
def emulator():
    """Factory of emulated Robotinos (real HTTP servers on 127.0.0.1), all stopped at the end."""
    from uav_ugv_formation.drivers.robotino_emulator import RobotinoEmulator
    emus = []

    def make(**kw):
        e = RobotinoEmulator(**kw).start()
        emus.append(e)
        return e

    yield make
    for e in emus:
        e.stop()


def pytest_terminal_summary(terminalreporter):
    """Remove the Fast DDS shared-memory files that the tests' killed processes left (ros/shm.py), one line."""
    from uav_ugv_formation.ros.shm import clean_zombies
    cleaned = clean_zombies()
    if cleaned is not None and cleaned.segments + cleaned.ports:
        terminalreporter.write_line(f"[shm] {cleaned.line()}")
