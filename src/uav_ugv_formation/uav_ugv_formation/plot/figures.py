"""Figs. 11-16 of the paper from a recorded run (``uav-ugv-report``'s PNGs; matplotlib, Agg).

Input: :class:`bag.report.RunData` (the bag's series) and the report dictionary of
:func:`bag.report.metrics` (for the switch stamp marked on the time plots).
Fig. 11 paths and formation curves; 12 H(x_j, y_j) in Task 1 (eq. (5) at the robots);
13 leader errors and inputs (eqs. (47)-(48)); 14 robot errors (23); 15 velocities and
references; 16 wheel torques (45). The deployment figure is :mod:`plot.deployment`.
"""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..core.formation import PHASE_DEPLOYMENT, PHASE_TVF
from ..core.kinematic import wrap_angle

if TYPE_CHECKING:
    from ..bag.report import RunData


def _fig(nrows: int, title: str, height: float = 2.6) -> tuple[Any, Any]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(nrows, 1, figsize=(8, height * nrows), sharex=True, squeeze=False)
    fig.suptitle(title)
    return fig, axes[:, 0]


def _save(fig: Any, path: Path, files: list[str]) -> None:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    files.append(str(path))


def _finish(fig: Any, axes: Any, ylabels: tuple[str, ...], rep: dict[str, Any], path: Path, files: list[str]) -> None:
    """Label the panels (one y label each, t on the last), legend on the first, the switch marked; save."""
    for a, label in zip(axes, ylabels):
        a.set_ylabel(label)
    axes[-1].set_xlabel("t (s)")
    axes[0].legend(fontsize=7)
    _mark_switch(axes, rep)
    _save(fig, path, files)


def _mark_switch(axes: Any, rep: dict[str, Any]) -> None:
    t = rep["deployment"]["switch_stamp_s"]
    if t is not None:
        for ax in axes:
            ax.axvline(t, color="k", lw=0.6, ls=":")


def write_figures(run: RunData, rep: dict[str, Any], out: Path) -> list[str]:
    """Figs. 11-16 of the paper as PNGs in ``out`` from a bag's ``run`` and its report ``rep``; returns the paths written."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files: list[str] = []
    # Fig. 11: paths and the formation curve at several times
    fig, ax = plt.subplots(figsize=(7, 7))
    tvf = [s for s in run.shapes if s.phase == PHASE_TVF]
    dep = [s for s in run.shapes if s.phase == PHASE_DEPLOYMENT]
    picks = ([dep[-1]] if dep else []) + [tvf[i] for i in np.linspace(0, len(tvf) - 1, min(5, len(tvf))).astype(int)]
    for n, s in enumerate(picks):
        pts = s.curve.sample(300)
        ax.plot(np.r_[pts[:, 0], pts[0, 0]], np.r_[pts[:, 1], pts[0, 1]], color=plt.cm.viridis(n / max(1, len(picks))),
                lw=0.9, label=f"curve t={s.t:.1f} s")
    for r in run.robots:
        src = run.odom.get(r) or run.tracking[r]
        ax.plot(src["x"], src["y"], lw=1.2, label=f"{r} path")
        ax.plot(src["x"][:1], src["y"][:1], "o", color=ax.lines[-1].get_color())
        for s in picks:
            j = int(np.argmin(np.abs(src["t"] - s.t)))
            ax.plot(src["x"][j], src["y"][j], "s", ms=4, color=ax.lines[-1].get_color())
    if run.leader is not None:
        ax.plot(run.leader["x"], run.leader["y"], "k--", lw=0.8, label="leader (xy)")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("Fig. 11: robot paths and formation curve")
    ax.legend(fontsize=6, loc="best")
    _save(fig, out / "fig11_paths.png", files)
    # Fig. 12: H(x_j, y_j) during deployment
    fig, axes = _fig(1, "Fig. 12: H(x_j, y_j) during deployment")
    for r in run.robots:
        tr = run.tracking[r]
        m = tr["phase"] == PHASE_DEPLOYMENT
        axes[0].plot(tr["t"][m], tr["h"][m], label=r)
    axes[0].set_ylabel("H")
    axes[0].set_xlabel("t (s)")
    axes[0].legend(fontsize=7)
    _save(fig, out / "fig12_h_deployment.png", files)
    # Fig. 13: leader errors and inputs
    if run.leader is not None:
        L = run.leader
        fig, axes = _fig(3, "Fig. 13: leader tracking errors and inputs")
        for k, lab in (("x", "x_d - x"), ("y", "y_d - y"), ("z", "z_d - z")):
            axes[0].plot(L["t"], L[k + "_r"] - L[k], label=lab)
        axes[0].set_ylabel("m")
        axes[1].plot(L["t"], wrap_angle(L["psi_r"] - L["psi"]), label="psi_d - psi")
        axes[1].set_ylabel("rad")
        for k in ("u_z", "u_phi", "u_theta", "u_psi"):
            axes[2].plot(L["t"], L[k], label=k)
        axes[2].set_ylabel("N, N m")
        axes[2].set_xlabel("t (s)")
        for a in axes:
            a.legend(fontsize=7)
        _mark_switch(axes, rep)
        _save(fig, out / "fig13_leader.png", files)
    # Fig. 14: robot tracking errors
    fig, axes = _fig(3, "Fig. 14: robot tracking errors")
    for r in run.robots:
        tr = run.tracking[r]
        for a, k in zip(axes, ("e_x", "e_y", "e_theta")):
            a.plot(tr["t"], tr[k], label=r)
            a.set_ylabel(k + (" (rad)" if k == "e_theta" else " (m)"))
    axes[-1].set_xlabel("t (s)")
    axes[0].legend(fontsize=7)
    _mark_switch(axes, rep)
    _save(fig, out / "fig14_tracking_errors.png", files)
    # Fig. 15: velocities
    if run.odom:
        fig, axes = _fig(2, "Fig. 15: robot velocities (odom) and references")
        for r in run.robots:
            od, tr = run.odom.get(r), run.tracking[r]
            if od is None:
                continue
            axes[0].plot(od["t"], od["v"], label=f"{r} v")
            axes[0].plot(tr["t"], tr["v_r"], "--", lw=0.7, color=axes[0].lines[-1].get_color())
            axes[1].plot(od["t"], od["w"], label=f"{r} w")
            axes[1].plot(tr["t"], tr["w_r"], "--", lw=0.7, color=axes[1].lines[-1].get_color())
        _finish(fig, axes, ("v (m/s)", "w (rad/s)"), rep, out / "fig15_velocities.png", files)
    # Fig. 16: torques
    if run.torques:
        fig, axes = _fig(2, "Fig. 16: wheel torques")
        for r in run.robots:
            tq = run.torques.get(r)
            if tq is None:
                continue
            axes[0].plot(tq["t"], tq["tau_r"], label=r)
            axes[1].plot(tq["t"], tq["tau_l"], label=r)
        _finish(fig, axes, ("tau_R (N m)", "tau_L (N m)"), rep, out / "fig16_torques.png", files)
    return files


__all__ = ["write_figures"]
