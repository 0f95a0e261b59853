"""Render a recorded bag the way ``config/foxglove/formation.json`` lays it out, as one PNG.

    render_scene BAG [--layout config/foxglove/formation.json] [--time T] --out scene.png

A stand-in for a Foxglove screenshot where the Foxglove app cannot run (it is
not installed here): everything drawn comes from the bag alone, through the
layout's own panels and message paths, as Foxglove would read them:

* ``3D`` panels: the markers of the panel's enabled topics as they stand at
  time T (each MarkerArray applied in order: ADD replaces (ns, id), DELETE
  removes it, DELETEALL clears), every marker placed through the bag's
  ``/tf_static`` and ``/tf`` (the latest transform at or before T along the
  chain from the marker's frame to the panel's ``followTf`` frame); the
  robots' and the leader's frames as axes;
* ``Plot`` panels: each path (``/topic.field.sub``) against its header stamp
  (``headerStamp``) or the log time (``receiveTime``), with T marked;
* ``StateTransitions`` panels: the same as steps;
* ``DiagnosticSummary`` panels: the statuses of the last DiagnosticArray at or before T.

Panels are arranged by the layout tree (``direction`` row/column,
``splitPercentage``). A bag without a topic or field the layout names is bad
input: exit 2 with one line naming it.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Optional

import numpy as np
from scipy.spatial.transform import Rotation

from ..core.stamps import stamp_s
from .reader import Bag, BagError, open_bag

LAYOUT_NAME = "formation.json"


def default_layout() -> Path:
    """config/foxglove/formation.json of the source tree (this file's, else the working directory's)."""
    here = Path(__file__).resolve().parents[3].parent / "config" / "foxglove" / LAYOUT_NAME
    return here if here.is_file() else Path("config") / "foxglove" / LAYOUT_NAME


TF_TOPICS = ("/tf_static", "/tf")
MARKER_ADD, MARKER_DELETE, MARKER_DELETEALL = 0, 2, 3
LEVELS = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}


# ----------------------------------------------------------------------------- message paths
def split_path(path: str) -> tuple[str, list[str]]:
    """'/ugv1/tracking.e_x' -> ('/ugv1/tracking', ['e_x'])."""
    topic, _, rest = path.partition(".")
    return topic, [p for p in rest.split(".") if p]


def resolve(msg: Any, fields: list[str]) -> Any:
    for f in fields:
        msg = getattr(msg, f)
    return msg


# ----------------------------------------------------------------------------- transforms
def transform_matrix(translation: Any, rotation: Any) -> np.ndarray:
    """Homogeneous (4, 4) of a geometry_msgs Transform's translation [m] and unit quaternion."""
    m = np.eye(4)
    m[:3, :3] = Rotation.from_quat([rotation.x, rotation.y, rotation.z, rotation.w]).as_matrix()
    m[:3, 3] = (translation.x, translation.y, translation.z)
    return m


@dataclass
class TfTree:
    """Every transform of a bag, by child frame: (stamp [s], parent, 4×4 parent<-child), sorted by stamp."""

    edges: dict[str, list[tuple[float, str, np.ndarray]]] = field(default_factory=dict)
    static: set[str] = field(default_factory=set)

    def add(self, tf: Any, static: bool) -> None:
        child = tf.child_frame_id
        self.edges.setdefault(child, []).append(
            (stamp_s(tf.header.stamp), tf.header.frame_id, transform_matrix(tf.transform.translation, tf.transform.rotation)))
        if static:
            self.static.add(child)

    def finish(self) -> None:
        for v in self.edges.values():
            v.sort(key=lambda e: e[0])

    def lookup(self, target: str, frame: str, t: float) -> Optional[np.ndarray]:
        """target <- frame at time t (latest transform at or before t; static ones at any t), or None."""
        m = np.eye(4)
        seen = set()
        while frame != target:
            if frame in seen or frame not in self.edges:
                return None
            seen.add(frame)
            chain = self.edges[frame]
            if frame in self.static:
                entry = chain[-1]
            else:
                stamps = [e[0] for e in chain]
                i = int(np.searchsorted(stamps, t, side="right")) - 1
                if i < 0:
                    return None
                entry = chain[i]
            _, parent, edge = entry
            m = edge @ m
            frame = parent
        return m


# ----------------------------------------------------------------------------- scene
@dataclass
class Primitive:
    """One marker placed in the fixed frame: kind, points (N, 3), colour, scale, text."""

    ns: str
    id: int
    kind: int
    points: np.ndarray
    colour: tuple[float, float, float, float]
    scale: tuple[float, float, float]
    text: str = ""


@dataclass
class Scene:
    """What the 3-D panel shows at time t."""

    t: float
    fixed_frame: str
    primitives: list[Primitive]
    frames: dict[str, np.ndarray]          # frame -> 4×4 pose in the fixed frame


def markers_at(arrays: Iterable[tuple[float, Any]], t: float) -> dict[tuple[str, int], Any]:
    """The markers standing at time t after applying every MarkerArray with stamp <= t in order."""
    state: dict[tuple[str, int], Any] = {}
    for s, arr in arrays:
        if s > t:
            break
        for m in arr.markers:
            if m.action == MARKER_DELETEALL:
                state.clear()
            elif m.action == MARKER_DELETE:
                state.pop((m.ns, m.id), None)
            else:
                state[(m.ns, m.id)] = m
    return state


def place(m: Any, tree: TfTree, fixed: str, t: float) -> Optional[Primitive]:
    """The marker's points (or its pose position) in the fixed frame at t; None if its frame is unknown."""
    frame_to_fixed = tree.lookup(fixed, m.header.frame_id, t)
    if frame_to_fixed is None:
        return None
    pose = transform_matrix(m.pose.position, m.pose.orientation)
    world = frame_to_fixed @ pose
    local = np.array([[p.x, p.y, p.z] for p in m.points]) if len(m.points) else np.zeros((1, 3))
    pts = (world[:3, :3] @ local.T).T + world[:3, 3]
    c = m.color
    return Primitive(m.ns, int(m.id), int(m.type), pts, (c.r, c.g, c.b, c.a), (m.scale.x, m.scale.y, m.scale.z),
                     m.text)


@dataclass
class BagData:
    """The decoded messages a layout needs: per topic (time [s], message), plus the TF tree."""

    bag: Bag
    series: dict[str, list[tuple[float, float, Any]]]      # topic -> (header stamp or nan, log time, msg)
    tree: TfTree
    end: float

    @classmethod
    def load(cls, bag: Bag, topics: set[str]) -> "BagData":
        missing = sorted(t for t in topics | set(TF_TOPICS) if t not in bag.topics)
        if missing:
            raise BagError("missing_topics", f"{bag.path}: no topic {', '.join(missing)} (the layout needs it)")
        series: dict[str, list] = {t: [] for t in topics}
        tree = TfTree()
        end = 0.0
        for raw in bag.messages(set(topics) | set(TF_TOPICS)):
            msg = bag.decode(raw)
            log = raw.log_time * 1e-9
            end = max(end, log)
            if raw.topic in TF_TOPICS:
                for tf in msg.transforms:
                    tree.add(tf, raw.topic == "/tf_static")
            if raw.topic in series:
                hdr = getattr(msg, "header", None)
                series[raw.topic].append((stamp_s(hdr.stamp) if hdr is not None else math.nan, log, msg))
        tree.finish()
        return cls(bag, series, tree, end)

    def values(self, path: str, header_stamp: bool) -> tuple[np.ndarray, np.ndarray]:
        topic, fields = split_path(path)
        rows = self.series[topic]
        try:
            v = [float(resolve(m, fields)) for _, _, m in rows]
        except AttributeError:
            raise BagError("missing_field", f"{self.bag.path}: {topic} has no field {'.'.join(fields)} "
                                            f"(layout path {path})") from None
        t = [(s if header_stamp and not math.isnan(s) else log) for s, log, _ in rows]
        return np.array(t), np.array(v)

    def scene(self, topics: list[str], fixed: str, t: float) -> Scene:
        arrays = sorted(((stamp_s(a.markers[0].header.stamp) if a.markers else log, a)
                         for topic in topics for _, log, a in self.series[topic]), key=lambda x: x[0])
        prims = [p for m in markers_at(arrays, t).values() if (p := place(m, self.tree, fixed, t)) is not None]
        frames = {f: m for f in self.tree.edges if (m := self.tree.lookup(fixed, f, t)) is not None}
        return Scene(t, fixed, prims, frames)


# ----------------------------------------------------------------------------- layout
def panel_topics(cfg: dict) -> set[str]:
    """Every topic the layout's panels read."""
    out: set[str] = set()
    for pid, c in cfg["configById"].items():
        kind = pid.split("!")[0]
        if kind == "3D":
            out |= {t for t, v in c.get("topics", {}).items() if v.get("visible", True)}
        elif kind in ("Plot", "StateTransitions"):
            out |= {split_path(p["value"])[0] for p in c["paths"]}
        elif kind.startswith("Diagnostic"):
            out.add(c.get("topicToRender", "/diagnostics"))
    return out


def _draw_3d(ax: Any, scene: Scene, box: tuple[float, float, float, float]) -> None:
    for p in scene.primitives:
        col = p.colour
        if p.kind in (4, 5):                       # LINE_STRIP, LINE_LIST
            pts = p.points
            if p.kind == 5:
                segs = pts.reshape(-1, 2, 3)
                for s in segs:
                    ax.plot(s[:, 0], s[:, 1], s[:, 2], color=col, lw=1.6)
            else:
                ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], color=col, lw=2.0)
        elif p.kind == 0 and len(p.points) >= 2:   # ARROW from two points
            a, b = p.points[0], p.points[1]
            ax.quiver(a[0], a[1], a[2], *(b - a), color=col, lw=1.8, arrow_length_ratio=0.25)
        elif p.kind in (1, 2, 3):                  # CUBE, SPHERE, CYLINDER at the pose
            c = p.points[0]
            ax.scatter([c[0]], [c[1]], [c[2]], color=[col], s=60 if p.kind == 2 else 90,
                       marker="o" if p.kind == 2 else "s", depthshade=False, edgecolors="k", linewidths=0.4)
        elif p.kind == 9:                          # TEXT_VIEW_FACING
            c = p.points[0]
            ax.text(c[0], c[1], c[2], p.text, color="white", fontsize=7, ha="center")
    for m in scene.frames.values():              # frame axes, as the 3-D panel draws them (those in view)
        o = m[:3, 3]
        if not (box[0] <= o[0] <= box[1] and box[2] <= o[1] <= box[3]):
            continue
        for k, colour in enumerate(("#e74c3c", "#2ecc71", "#3498db")):
            d = m[:3, k] * 1.5
            ax.plot([o[0], o[0] + d[0]], [o[1], o[1] + d[1]], [o[2], o[2] + d[2]], color=colour, lw=1.0)


def render(bag_path: Path, layout_path: Path, t: Optional[float], out: Path) -> Scene:
    """Draw the layout for ``bag_path`` at time t (default: the end) into ``out`` (PNG); the 3-D scene."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.gridspec import GridSpecFromSubplotSpec

    try:
        cfg = json.loads(Path(layout_path).read_text())
        cfg["configById"], cfg["layout"]
    except (OSError, ValueError, KeyError) as exc:
        raise BagError("bad_layout", f"{layout_path}: not a Foxglove layout ({exc})") from None
    bag = open_bag(bag_path)
    data = BagData.load(bag, panel_topics(cfg))
    t = data.end if t is None else float(t)
    fig = plt.figure(figsize=(16, 9), dpi=110, facecolor="#15161a")
    scenes: list[Scene] = []

    def style(ax: Any, title: str) -> None:
        ax.set_facecolor("#1e1f24")
        ax.set_title(title, color="#dddddd", fontsize=9, loc="left")
        ax.tick_params(colors="#aaaaaa", labelsize=7)
        for s in getattr(ax, "spines", {}).values():
            s.set_color("#444444")

    def panel(pid: str, spec: Any) -> None:
        c = cfg["configById"][pid]
        kind = pid.split("!")[0]
        if kind == "3D":
            ax = fig.add_subplot(spec, projection="3d")
            topics = [tp for tp, v in c.get("topics", {}).items() if v.get("visible", True)]
            sc = data.scene(topics, c.get("followTf", "map"), t)
            scenes.append(sc)
            pts = np.vstack([p.points for p in sc.primitives] or [np.zeros((1, 3))])
            lo, hi = pts.min(axis=0), pts.max(axis=0)
            mid, half = (lo + hi) / 2, max(float(np.max(hi[:2] - lo[:2])) / 2, 1.0)
            _draw_3d(ax, sc, (mid[0] - half, mid[0] + half, mid[1] - half, mid[1] + half))
            ax.set_facecolor(c.get("scene", {}).get("backgroundColor", "#15161a"))
            ax.set_title(f"3D ({sc.fixed_frame}) at t = {t:.2f} s: {', '.join(topics)}, /tf", color="#dddddd",
                         fontsize=9, loc="left")
            ax.set_xlim(mid[0] - half, mid[0] + half)
            ax.set_ylim(mid[1] - half, mid[1] + half)
            ax.set_zlim(0, max(hi[2], 1.0) * 1.2)
            ax.set_box_aspect((1, 1, 0.35))
            ax.view_init(elev=90 - float(c.get("cameraState", {}).get("phi", 50)),
                         azim=-90 + float(c.get("cameraState", {}).get("thetaOffset", 0)))
            for a in (ax.xaxis, ax.yaxis, ax.zaxis):
                a.set_pane_color((0.12, 0.12, 0.14, 1.0))
                a.label.set_color("#aaaaaa")
            ax.tick_params(colors="#888888", labelsize=6)
            ax.set_xlabel("x [m]", fontsize=7)
            ax.set_ylabel("y [m]", fontsize=7)
        elif kind in ("Plot", "StateTransitions"):
            ax = fig.add_subplot(spec)
            style(ax, c.get("title", pid))
            for p in c["paths"]:
                x, y = data.values(p["value"], p.get("timestampMethod", "receiveTime") == "headerStamp")
                lbl = p.get("label", p["value"])
                if kind == "Plot":
                    ax.plot(x, y, color=p.get("color"), lw=1.0, label=lbl)
                else:
                    ax.step(x, y, where="post", lw=1.5, label=lbl)
            ax.axvline(t, color="#f2bf1a", lw=0.8)
            ax.legend(fontsize=6, loc="upper right", facecolor="#2a2b30", labelcolor="#dddddd", framealpha=0.8)
            ax.grid(color="#333333", lw=0.5)
        elif kind.startswith("Diagnostic"):
            ax = fig.add_subplot(spec)
            style(ax, f"{c.get('title', pid)} ({c.get('topicToRender', '/diagnostics')}) at t = {t:.2f} s")
            ax.axis("off")
            rows = [m for s, log, m in data.series[c.get("topicToRender", "/diagnostics")]
                    if (s if not math.isnan(s) else log) <= t]
            lines = []
            if rows:
                for st in rows[-1].status:
                    kv = "  ".join(f"{k.key}={k.value}" for k in st.values[:4])
                    lines.append(f"[{LEVELS.get(int(st.level), st.level)}] {st.name}: {st.message}   {kv}")
            ax.text(0.0, 1.0, "\n".join(lines) or "(no diagnostics yet)", va="top", ha="left", color="#dddddd",
                    fontsize=7, family="monospace", transform=ax.transAxes)
        else:
            raise BagError("bad_layout", f"{layout_path}: panel {pid} is not drawn by this renderer")

    def node(n: Any, spec: Any) -> None:
        if isinstance(n, str):
            panel(n, spec)
            return
        p = float(n.get("splitPercentage", 50)) / 100
        ratios = [p, 1 - p]
        rows, cols = (1, 2) if n["direction"] == "row" else (2, 1)
        sub = GridSpecFromSubplotSpec(rows, cols, subplot_spec=spec, width_ratios=ratios if cols == 2 else None,
                                      height_ratios=ratios if rows == 2 else None, wspace=0.15, hspace=0.45)
        node(n["first"], sub[0])
        node(n["second"], sub[1])

    root = fig.add_gridspec(1, 1, left=0.03, right=0.99, top=0.96, bottom=0.06)
    node(cfg["layout"], root[0])
    fig.text(0.5, 0.01, f"{Path(bag_path).name} with {Path(layout_path).name}: rendered by bag/scene.py from the "
             "bag's own markers, /tf and the layout's message paths (not the Foxglove app)",
             color="#999999", fontsize=8, ha="center")
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, facecolor=fig.get_facecolor())
    plt.close(fig)
    return scenes[0] if scenes else Scene(t, "", [], {})


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(prog="render_scene", description=__doc__.splitlines()[0])
    ap.add_argument("bag")
    ap.add_argument("--layout", default=None, help="Foxglove layout JSON (default: config/foxglove/formation.json)")
    ap.add_argument("--time", type=float, default=None, help="seconds of log time (default: the end of the bag)")
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    try:
        sc = render(Path(args.bag), Path(args.layout or default_layout()), args.time, Path(args.out))
    except BagError as exc:
        print(f"render_scene: {exc}", file=sys.stderr)
        return 2
    print(f"render_scene: {args.out} at t = {sc.t:.2f} s: {len(sc.primitives)} markers, {len(sc.frames)} frames")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
