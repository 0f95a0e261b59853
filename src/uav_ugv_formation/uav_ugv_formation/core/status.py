"""Exit statuses of every command of the project: one table, one enum.

A run never exits 0 when something failed. Every command (the batch
simulator, ``run_scenario.sh`` and the Python supervisor it calls, each node,
the recorder, ``report.sh``, ``replay.sh``, the Robotino bridge and emulator) exits with one
of these:

======  ========================  ==================================================================
status  name                      meaning
======  ========================  ==================================================================
0       SUCCESS                   the run completed: every robot reached the curve (or the scenario
                                  allows the partial deployment), no node failed, the recording is
                                  complete, no error bound was exceeded
1       FAILURE                   an unexpected internal error (a bug: a traceback is printed)
2       BAD_INPUT                 bad scenario, parameter or command-line argument; one line names
                                  the key, parameter or option
3       DEPLOYMENT_INCOMPLETE     Task 1 ended by its time limit with some robot off the true curve;
                                  one line names each such robot and its distance
4       NODE_FAILURE              a node died, was duplicated, or stopped making progress; one line
                                  names the node and why
5       RECORDING_INCOMPLETE      the recorder died, or the bag holds fewer messages than were
                                  published, or it was not closed cleanly
6       DIVERGED                  a state or command became non-finite, or a tracking error exceeded
                                  its documented bound
130     INTERRUPTED               SIGINT or SIGTERM (Ctrl-C): stopped on request
======  ========================  ==================================================================

When several apply, the most severe is reported, in this order:
INTERRUPTED, BAD_INPUT, NODE_FAILURE, DIVERGED, DEPLOYMENT_INCOMPLETE,
RECORDING_INCOMPLETE, FAILURE; every cause found is still printed, one line each.
"""
from __future__ import annotations

from enum import IntEnum
from typing import Any, Iterable, Mapping


class ExitStatus(IntEnum):
    """Process exit statuses (see the module docstring for the table)."""

    SUCCESS = 0
    FAILURE = 1
    BAD_INPUT = 2
    DEPLOYMENT_INCOMPLETE = 3
    NODE_FAILURE = 4
    RECORDING_INCOMPLETE = 5
    DIVERGED = 6
    INTERRUPTED = 130


#: Most severe first (what :func:`most_severe` reports when several causes apply).
SEVERITY: tuple[ExitStatus, ...] = (
    ExitStatus.INTERRUPTED, ExitStatus.BAD_INPUT, ExitStatus.NODE_FAILURE, ExitStatus.DIVERGED,
    ExitStatus.DEPLOYMENT_INCOMPLETE, ExitStatus.RECORDING_INCOMPLETE, ExitStatus.FAILURE, ExitStatus.SUCCESS)


def most_severe(statuses: Iterable[int]) -> ExitStatus:
    """The status to exit with when several causes apply (SUCCESS for none).

    An integer that is not an :class:`ExitStatus` (a crash's signal status, say)
    counts as FAILURE.
    """
    found = set()
    for s in statuses:
        try:
            found.add(ExitStatus(int(s)))
        except ValueError:
            found.add(ExitStatus.FAILURE)
    for s in SEVERITY:
        if s in found:
            return s
    return ExitStatus.SUCCESS


def summary_verdict(summary: Mapping[str, Any]) -> tuple[ExitStatus, list[str]]:
    """Exit status and one line per problem, from a run summary (batch simulator or node graph).

    The summary's contract (both producers fill it):

    * ``deployment.complete`` (bool): every robot within ``deployment.tolerance_m``
      of the true curve when Task 1 ended; ``deployment.off_curve`` maps each robot
      that was not to its true distance [m]; ``deployment.partial_allowed`` (bool)
      is true when the scenario accepts that (then the status stays SUCCESS and
      the lines are still returned, as warnings);
    * ``diverged``: null, or a list of one-line reasons (non-finite state, an
      error bound exceeded).
    """
    statuses: list[ExitStatus] = []
    lines: list[str] = []
    dep = summary.get("deployment") or {}
    if dep.get("complete") is False:
        off = dep.get("off_curve") or {}
        lines += [f"deployment incomplete: {name} is {float(d):.3f} m from the curve" for name, d in off.items()]
        if not off:
            lines.append("deployment incomplete")
        if not dep.get("partial_allowed", False):
            statuses.append(ExitStatus.DEPLOYMENT_INCOMPLETE)
    for reason in summary.get("diverged") or []:
        lines.append(f"diverged: {reason}")
        statuses.append(ExitStatus.DIVERGED)
    return most_severe(statuses), lines


__all__ = ["ExitStatus", "SEVERITY", "most_severe", "summary_verdict"]
