"""Top-down pictures of an episode from its trace: ``consistnav-bt render DIR EPISODE -o F``.

The picture (matplotlib) has two panels:

- the map: walls, objects (true target instances outlined in green, look-alikes and other
  furniture in grey, labelled), the view points, the start, the trajectory coloured by the
  executive state the agent was in, the frontier waypoints (orange crosses) and the
  candidates of the memory (circles shaded by confidence c_hat, failed ones crossed out),
  the current subgoal (a star);
- below it, the executive state over time: one coloured band per step.

``.png`` draws the whole episode (the last frame's frontiers and candidates). ``.gif``
animates it, one frame per trace frame (every 5 ticks by default); ``.mp4`` is the same
animation as H.264 video through ``imageio-ffmpeg`` (a dependency, which ships its own
ffmpeg binary); if that package is missing the command says so in one line.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

from consistnav_bt.algo.states import STATES
from consistnav_bt.errors import InputError
from consistnav_bt.outputs import check_output
from consistnav_bt.trials.trace import read_trace

#: A colour per executive state (SEARCH blue ... SUCCESS green, FAILOVER red).
STATE_COLORS: dict[str, str] = {
    "SEARCH": "#1e88e5", "SUSPECT": "#fdd835", "APPROACH": "#fb8c00", "VERIFY": "#8e24aa",
    "FINAL_APPROACH": "#00897b", "SUCCESS": "#43a047", "FAILOVER": "#e53935",
}
_OTHER = "#757575"
FORMATS = (".png", ".gif", ".mp4")


def _color(state: str | None) -> str:
    return STATE_COLORS.get(str(state), _OTHER)


def _object_patch(obj: dict, is_target: bool):
    from matplotlib.patches import Polygon

    w, d = obj["size"][0], obj["size"][1]
    c, s = np.cos(obj["yaw"]), np.sin(obj["yaw"])
    local = np.array([[d / 2, w / 2], [-d / 2, w / 2], [-d / 2, -w / 2], [d / 2, -w / 2]])
    corners = local @ np.array([[c, s], [-s, c]]) + np.asarray(obj["center"])
    return Polygon(corners, closed=True, facecolor="#c8e6c9" if is_target else "#e0e0e0",
                   edgecolor="#2e7d32" if is_target else "#9e9e9e", lw=1.5 if is_target else 0.8)


def draw(trace: dict, upto: int | None = None, record: dict | None = None):
    """A matplotlib figure of the episode up to step ``upto`` (the whole episode if None)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    steps = trace["steps"]
    n = len(steps) if upto is None else min(len(steps), upto + 1)
    scene = trace["scene"]
    fig = plt.figure(figsize=(7, 8))
    ax = fig.add_axes([0.06, 0.25, 0.9, 0.69])
    strip = fig.add_axes([0.06, 0.06, 0.9, 0.07])
    for x0, y0, x1, y1 in scene.get("walls", []):
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, color="#424242", lw=0))
    targets = set(scene.get("target_ids", []))
    for obj in scene.get("objects", []):
        is_t = obj["instance_id"] in targets
        ax.add_patch(_object_patch(obj, is_t))
        ax.text(obj["center"][0], obj["center"][1], obj["category"], fontsize=6, ha="center",
                va="center", color="#1b5e20" if is_t else "#616161")
    vp = np.asarray(scene.get("view_points") or [], dtype=float)
    if vp.size:
        ax.scatter(vp[:, 0], vp[:, 1], s=2, color="#a5d6a7", zorder=2)
    xy = np.asarray([s[:2] for s in steps[:n]], dtype=float)
    if len(xy):
        for i in range(1, len(xy)):
            ax.plot(xy[i - 1:i + 1, 0], xy[i - 1:i + 1, 1], color=_color(steps[i][3]), lw=2,
                    zorder=4)
        ax.scatter([xy[0, 0]], [xy[0, 1]], marker="o", s=50, color="black", zorder=5,
                   label="start")
        x, y, th = steps[n - 1][:3]
        ax.arrow(x, y, 0.3 * np.cos(th), 0.3 * np.sin(th), width=0.04, color="black", zorder=6)
    frames = [f for f in trace.get("frames", []) if f["step"] <= n - 1]
    if frames:
        frame = frames[-1]
        fr = np.asarray(frame.get("frontiers") or [], dtype=float)
        if fr.size:
            ax.scatter(fr[:, 0], fr[:, 1], marker="x", s=30, color="#ef6c00", zorder=5,
                       label="frontiers")
        for cx, cy, conf, failed in frame.get("candidates") or []:
            ax.scatter([cx], [cy], s=60, facecolor=plt.cm.viridis(conf), edgecolor="black",
                       zorder=6)
            if failed:
                ax.scatter([cx], [cy], marker="x", s=60, color="red", zorder=7)
        if frame.get("subgoal") is not None:
            ax.scatter([frame["subgoal"][0]], [frame["subgoal"][1]], marker="*", s=120,
                       color="#d81b60", zorder=7, label="subgoal")
    b = scene.get("bounds")
    if b:
        ax.set_xlim(b[0] - 0.3, b[2] + 0.3)
        ax.set_ylim(b[1] - 0.3, b[3] + 0.3)
    ax.set_aspect("equal")
    state = steps[n - 1][3] if n else None
    title = f"{trace['episode_id']}  target {trace['target']}  step {max(n - 1, 0)}  {state}"
    if record is not None and upto is None:
        title += f"\noutcome: {record.get('failure_cause')}"
    ax.set_title(title, fontsize=9)
    ax.legend(loc="upper right", fontsize=7)
    total = max(len(steps), 1)
    for i in range(n):
        strip.add_patch(Rectangle((i, 0), 1, 1, color=_color(steps[i][3]), lw=0))
    strip.set_xlim(0, total)
    strip.set_ylim(0, 1)
    strip.set_yticks([])
    strip.set_xlabel("step (executive state)", fontsize=8)
    handles = [Rectangle((0, 0), 1, 1, color=STATE_COLORS[s]) for s in STATES]
    strip.legend(handles, STATES, ncol=7, fontsize=6, frameon=False, loc="upper center",
                 bbox_to_anchor=(0.5, 1.75))
    return fig


def _pixels(fig) -> np.ndarray:
    import matplotlib.pyplot as plt

    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba())[:, :, :3].copy()
    plt.close(fig)
    return img


def render_episode(run_dir: str | Path, episode_id: str, out: str | Path, fps: int = 8,
                   record: dict | None = None) -> Path:
    """Write ``out`` (.png, .gif or .mp4) for ``episode_id`` of the run in ``run_dir``."""
    out = Path(out)
    suffix = out.suffix.lower()
    if suffix not in FORMATS:
        raise InputError(f"-o must end in {', '.join(FORMATS)}, not '{out.name}'", str(out),
                         code="bad-option")
    if suffix == ".mp4" and importlib.util.find_spec("imageio_ffmpeg") is None:
        raise InputError("mp4 needs the imageio-ffmpeg package (pip install imageio-ffmpeg); "
                         "or write a .gif or a .png", str(out), code="missing-ffmpeg")
    trace = read_trace(run_dir, episode_id)
    check_output(out, "-o")
    try:
        return _write(trace, out, suffix, fps, record)
    except OSError as exc:
        raise InputError(f"cannot write {out}: {exc.strerror or exc}", str(out),
                         code="bad-out") from None


def _write(trace: dict, out: Path, suffix: str, fps: int, record: dict | None) -> Path:
    if suffix == ".png":
        import matplotlib.pyplot as plt

        try:
            draw(trace, None, record).savefig(out, dpi=120)
        finally:
            plt.close("all")
        return out
    import imageio.v2 as imageio

    frames = [f["step"] for f in trace.get("frames", [])] or [len(trace["steps"]) - 1]
    images = [_pixels(draw(trace, step)) for step in frames]
    images.append(_pixels(draw(trace, None, record)))
    if suffix == ".gif":
        imageio.mimsave(out, images, duration=1.0 / fps, loop=0)
    else:
        imageio.mimsave(out, [_pad_to_block(im) for im in images], fps=fps, macro_block_size=1)
    return out


def _pad_to_block(image: np.ndarray, block: int = 16) -> np.ndarray:
    """``image`` padded with white to a multiple of ``block`` pixels (what H.264 encoders
    want), instead of letting the writer resize it."""
    h, w = image.shape[:2]
    ph, pw = (-h) % block, (-w) % block
    if not (ph or pw):
        return image
    return np.pad(image, ((0, ph), (0, pw), (0, 0)), constant_values=255)
