"""Top-down drawings of a scene: rooms, walls, doors, labelled objects, an episode.

:func:`draw_scene` draws on a matplotlib ``Axes``; :func:`save_topdown` writes a PNG.
Rooms are tinted by type, walls black, doors as gaps; each object is its footprint in
its own colour with its category written on it (targets in bold, distractors in italics);
an episode adds its start (a triangle pointing along the heading), its view points
(green dots) and its geodesic shortest path (dashed blue), and the target instances are
outlined in green.
"""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.patches as mpatches  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ROOM_TINT = {
    "living_room": "#f3e6cf", "bedroom": "#e6e0ef", "kitchen": "#e4efe0", "bathroom": "#dcecf2",
    "hallway": "#ece9e4",
}
LABEL = {"tv_monitor": "tv", "decor_plant": "decor plant"}


def draw_scene(ax, spec, episode=None, path=None, grid=None, pose=None, labels: bool = True) -> None:
    """Draw ``spec`` (and optionally an episode, its path, the free grid, a pose) on ``ax``."""
    x0, y0, x1, y1 = spec.bounds
    if grid is not None:
        gx0, gy0 = grid.origin
        h, w = grid.shape
        ax.imshow(np.where(grid.free, 1.0, np.nan), origin="lower", cmap="Greys", vmin=0, vmax=8, alpha=0.5,
                  extent=(gx0, gx0 + w * grid.res, gy0, gy0 + h * grid.res), interpolation="nearest", zorder=1)
    for r in spec.rooms:
        rx0, ry0, rx1, ry1 = r.rect
        ax.add_patch(mpatches.Rectangle((rx0, ry0), rx1 - rx0, ry1 - ry0, color=ROOM_TINT.get(r.type, "#eeeeee"),
                                        zorder=0))
        if labels:
            ax.text(rx0 + 0.12, ry1 - 0.12, r.name.replace("_", " "), fontsize=7, color="#6b5b45", va="top",
                    ha="left", zorder=6)
    for b in spec.wall_boxes():
        k = b.corners()
        ax.add_patch(mpatches.Polygon(k, closed=True, color="#222222", zorder=4))
    targets = set(episode.target_instances) if episode is not None else set()
    for o in spec.objects:
        k = o.footprint().corners()
        edge = "#1a9e3a" if o.instance_id in targets else "#333333"
        ax.add_patch(mpatches.Polygon(k, closed=True, facecolor=o.color, edgecolor=edge,
                                      linewidth=2.2 if o.instance_id in targets else 0.6, zorder=3))
        # a tick on the front edge shows which way the object faces
        fx, fy = math.cos(o.yaw), math.sin(o.yaw)
        cx, cy = o.center
        d = o.size[1] / 2
        ax.plot([cx + fx * d * 0.6, cx + fx * d], [cy + fy * d * 0.6, cy + fy * d], color="white", lw=1, zorder=3.5)
        if labels:
            text = LABEL.get(o.category, o.category)
            ax.text(cx, cy, f"{text}\n#{o.instance_id}", fontsize=6, ha="center", va="center", zorder=7,
                    fontweight="bold" if o.is_target else "normal", fontstyle="normal" if o.is_target else "italic",
                    bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.75))
    if episode is not None:
        vp = np.asarray(episode.view_points)
        if len(vp):
            ax.scatter(vp[:, 0], vp[:, 1], s=3, color="#2bb24c", alpha=0.6, zorder=5, label="view points")
        if path is not None and len(path) > 1:
            ax.plot(path[:, 0], path[:, 1], "--", color="#1f5fbf", lw=1.6, zorder=6,
                    label=f"shortest path {episode.geodesic:.2f} m")
        _agent(ax, episode.start, "#d62728", "start")
    if pose is not None:
        _agent(ax, pose, "#9467bd", "agent")
    ax.set_xlim(x0 - 0.2, x1 + 0.2)
    ax.set_ylim(y0 - 0.2, y1 + 0.2)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def _agent(ax, pose, color, label) -> None:
    x, y, th = (float(v) for v in pose)
    ax.add_patch(mpatches.Circle((x, y), 0.18, facecolor=color, edgecolor="white", alpha=0.9, zorder=8, label=label))
    ax.annotate("", xy=(x + 0.45 * math.cos(th), y + 0.45 * math.sin(th)), xytext=(x, y),
                arrowprops=dict(arrowstyle="-|>", color=color, lw=1.5), zorder=9)


def save_topdown(spec, out, episode=None, path=None, grid=None, pose=None, title: str | None = None,
                 dpi: int = 130) -> None:
    """Write the top-down drawing of ``spec`` to the PNG ``out``."""
    x0, y0, x1, y1 = spec.bounds
    scale = 7.5 / max(x1 - x0, y1 - y0, 1.0)
    fig, ax = plt.subplots(figsize=(max(4.0, (x1 - x0) * scale + 1.2), max(3.5, (y1 - y0) * scale + 1.0)))
    try:
        draw_scene(ax, spec, episode=episode, path=path, grid=grid, pose=pose)
        if title is None:
            title = spec.name
            if episode is not None:
                title += f" - find {episode.target}" + ("" if episode.feasible else " (infeasible)")
        ax.set_title(title, fontsize=10)
        if episode is not None:
            ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.11), ncol=3, fontsize=7, frameon=False)
        fig.tight_layout()
        fig.savefig(out, dpi=dpi)
    finally:
        plt.close(fig)
