"""Named choices compared across files: one enum each (the model: nav2_simple_commander's ``TaskResult``).

String choices are ``str`` enums whose values are the scenario's (and the
parameters') spelling, so a value read from YAML, a ROS parameter or a message
compares equal to its member (``Mode.LOCKSTEP == "lockstep"``); :class:`Phase`
is an ``IntEnum`` with the wire values of ``FormationShape.phase`` and
``TrackingState.phase`` (uint8: 1, 2, 3).
"""
from __future__ import annotations

import enum


class Choice(str, enum.Enum):
    """A string choice: ``str(x)`` and ``f"{x}"`` give its spelling."""

    def __str__(self) -> str:
        return str(self.value)


class Mode(Choice):
    """How the graph advances (node parameter ``mode``, ``run_scenario.sh --mode``; docs/graph.md)."""

    LOCKSTEP = "lockstep"   # the plant steps when every command of the step has arrived (deterministic)
    REALTIME = "realtime"   # the plant steps on a wall-clock timer (a real robot)


class RobotsKind(Choice):
    """What the robots are (``run_scenario.sh --robots``)."""

    SIM = "sim"                         # the simulated plant (ugv_plant)
    REST_EMULATOR = "rest-emulator"     # Robotino bridges to emulated robots on 127.0.0.1
    REST = "rest"                       # Robotino bridges to real robots (--hosts)


class Phase(enum.IntEnum):
    """The run's phase, as ``FormationShape.phase`` carries it."""

    DEPLOYMENT = 1   # Task 1 (16)-(24)
    TVF = 2          # Task 2 (25)-(33)
    DONE = 3         # the run ended


class XiW(Choice):
    """``tvf.gains.xi_w``: the ξ_w term of (31)/(33)."""

    OFF = "off"       # ξ_w = 0 (default)
    PAPER = "paper"   # eq. (33) as printed


class Switching(Choice):
    """``torque.switching``: s(e_v) of (45)."""

    SIGN = "sign"     # sign(e_v) (paper)
    SAT = "sat"       # sat(e_v/φ), boundary layer φ


class LeaderModel(Choice):
    """``leader.model``."""

    QUADROTOR = "quadrotor"   # (6)-(9) with the PID cascade (47)-(48)
    VIRTUAL = "virtual"       # state = reference (Sec. 7.2)


class FieldMethod(Choice):
    """``shape.ipf.method``: the deployment potential H of (16)-(22) (:mod:`field`)."""

    AUTO = "auto"
    EXACT = "exact"
    FIT = "fit"
    SIGNED_DISTANCE = "signed_distance"


class Fallback(Choice):
    """``shape.ipf.fallback``: what deploys when no IPF certifies."""

    NONE = "none"
    SIGNED_DISTANCE = "signed_distance"


class Parametrisation(Choice):
    """``shape.parametrisation`` of a points file before (2)."""

    ARCLENGTH = "arclength"
    INDEX = "index"


class CompareWith(Choice):
    """``compare_with``: print the paper's Table 2 beside ours."""

    TABLE2 = "table2"
    NONE = "none"

__all__ = ["Choice", "Mode", "RobotsKind", "Phase", "XiW", "Switching", "LeaderModel", "FieldMethod", "Fallback", "Parametrisation",
           "CompareWith"]
