"""`archie_video BAG`: a video of a run, rendered headless from its bag.

A matplotlib 3D stick figure from Pinocchio forward kinematics of the recorded joint states
and ground-truth pelvis pose: the legs' joints, the trunk, the soles as rectangles, on the
ground the support polygon (convex hull of the soles in contact: normal force above
`contact_n`) and the measured ZMP. One frame at every multiple of `interval_s` of sim time
from the first tick to the last (floor(duration / interval) + 1 frames), each the tick at or
just before that time. MP4 (ffmpeg) or GIF (Pillow): `auto` picks MP4 when ffmpeg is on PATH.
`--strip PNG` also writes a strip of a few frames side by side (for the README).
"""
from __future__ import annotations

import argparse
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from archie_description import load_model
from archie_interfaces.stamps import NS_PER_S
from archie_interfaces.vocabulary import LEGS

from .bag_frames import BagStates, read_states
from .tf_core import RobotTree

CHAINS = {leg: ["pelvis", f"{leg}_hip", f"{leg}_thigh", f"{leg}_shank", f"{leg}_ankle", f"{leg}_sole"] for leg in LEGS}
COLOURS = {"left": "#3373d9", "right": "#d94d33"}


def frame_ticks(stamps_ns: np.ndarray, interval_s: float) -> list[int]:
    """Index of the tick shown in each frame: one per interval from the first tick."""
    if len(stamps_ns) == 0:
        return []
    step = int(round(interval_s * NS_PER_S))
    n = int((int(stamps_ns[-1]) - int(stamps_ns[0])) // step) + 1
    targets = int(stamps_ns[0]) + step * np.arange(n, dtype=np.int64)
    return [int(i) for i in np.searchsorted(stamps_ns, targets, side="right") - 1]


def _hull(points: np.ndarray) -> np.ndarray:
    """2D convex hull (monotone chain), closed."""
    pts = sorted(map(tuple, np.round(points, 12)))
    if len(pts) < 3:
        return np.array(pts + pts[:1])

    def half(seq):
        out = []
        for p in seq:
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (p[1] - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (p[0] - out[-2][0])) <= 0:
                out.pop()
            out.append(p)
        return out
    lower, upper = half(pts), half(reversed(pts))
    h = lower[:-1] + upper[:-1]
    return np.array(h + h[:1])


def _nearest(table: dict, ns: int, tol_ns: int = 5_000_000):
    if ns in table:
        return table[ns]
    if not table:
        return None
    keys = np.fromiter(table.keys(), dtype=np.int64)
    k = int(keys[np.abs(keys - ns).argmin()])
    return table[k] if abs(k - ns) <= tol_ns else None


class Renderer:
    """Draws one frame per call on a reused figure (line data updated, not rebuilt)."""

    def __init__(self, tree: RobotTree, size_px=(480, 360), dpi=80):
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        self.tree, self.model = tree, tree.model
        self.fig = plt.figure(figsize=(size_px[0] / dpi, size_px[1] / dpi), dpi=dpi)
        self.ax = self.fig.add_subplot(projection="3d")
        ax = self.ax
        self.fig.subplots_adjust(0, 0, 1, 1)
        ax.set_box_aspect((0.8, 0.6, 1.1))
        ax.view_init(elev=15, azim=-60)
        ax.set_axis_off()  # tick labels cost most of a 3D frame; a ground grid shows the scale instead
        ax.set_zlim(0, 1.1)
        ax.set_ylim(-0.3, 0.3)
        self.grid = [ax.plot([], [], [], "-", color="#cccccc", lw=0.8)[0] for _ in range(16)]
        self.legs = {leg: ax.plot([], [], [], "o-", color=COLOURS[leg], lw=3, ms=4)[0] for leg in LEGS}
        self.soles = {leg: ax.plot([], [], [], "-", color=COLOURS[leg], lw=2)[0] for leg in LEGS}
        self.trunk = ax.plot([], [], [], "-", color="#444444", lw=6)[0]
        self.hips = ax.plot([], [], [], "-", color="#444444", lw=4)[0]
        self.support = ax.plot([], [], [], "-", color="#2a9d2a", lw=1.5)[0]
        self.zmp = ax.plot([], [], [], "x", color="#aa00aa", ms=9, mew=2)[0]
        self.title = self.fig.text(0.02, 0.95, "", fontsize=10)
        self.sole_corners = np.array([[sx * self.model.sole_length_m / 2, sy * self.model.sole_width_m / 2, 0, 1]
                                      for sx, sy in ((1, 1), (1, -1), (-1, -1), (-1, 1), (1, 1))])
        self.trunk_top = 2 * float(self.model.bodies["trunk"].com_in_body_m[2])

    def draw(self, st: BagStates, k: int, contact_n: float) -> np.ndarray:
        """RGB image (H, W, 3) of tick k."""
        poses = self.tree.link_poses(st.pelvis[k], st.q[k])
        ns = int(st.stamps_ns[k])
        for leg in LEGS:
            pts = np.array([poses[n][:3, 3] for n in CHAINS[leg]])
            self.legs[leg].set_data_3d(pts[:, 0], pts[:, 1], pts[:, 2])
            c = (poses[f"{leg}_sole"] @ self.sole_corners.T).T
            self.soles[leg].set_data_3d(c[:, 0], c[:, 1], c[:, 2])
        hips = np.array([poses[f"{leg}_hip"][:3, 3] for leg in LEGS])
        self.hips.set_data_3d(hips[:, 0], hips[:, 1], hips[:, 2])
        trunk = poses["trunk"]
        top = trunk[:3, :3] @ np.array([0, 0, self.trunk_top]) + trunk[:3, 3]
        self.trunk.set_data_3d([trunk[0, 3], top[0]], [trunk[1, 3], top[1]], [trunk[2, 3], top[2]])
        support = []
        for leg in LEGS:
            f = _nearest(st.normal_force_n.get(leg, {}), ns)
            if f is not None and f > contact_n:
                support.append((poses[f"{leg}_sole"] @ self.sole_corners[:4].T).T[:, :2])
        if support:
            h = _hull(np.vstack(support))
            self.support.set_data_3d(h[:, 0], h[:, 1], np.zeros(len(h)))
        else:
            self.support.set_data_3d([], [], [])
        z = _nearest(st.zmp, ns)
        if z is not None and np.isfinite(z).all():
            self.zmp.set_data_3d([z[0]], [z[1]], [0.0])
        else:
            self.zmp.set_data_3d([], [], [])
        x = float(st.pelvis[k][0, 3])
        self.ax.set_xlim(x - 0.4, x + 0.4)
        base = np.floor((x - 0.4) / 0.1) * 0.1  # 0.1 m ground grid under the robot
        for i, line in enumerate(self.grid[:10]):
            gx = base + 0.1 * i
            line.set_data_3d([gx, gx], [-0.3, 0.3], [0, 0])
        for i, line in enumerate(self.grid[10:]):
            gy = -0.25 + 0.1 * i
            line.set_data_3d([x - 0.4, x + 0.4], [gy, gy], [0, 0])
        self.title.set_text(f"t = {(ns - int(st.stamps_ns[0])) / NS_PER_S:5.2f} s")
        self.fig.canvas.draw()
        return np.asarray(self.fig.canvas.buffer_rgba())[:, :, :3].copy()


def render_video(bag, out: Path, interval_s: float = 0.1, fmt: str = "auto", contact_n: float = 5.0,
                 strip: Path | None = None, strip_frames: int = 6) -> dict:
    """Render the bag's run to `out` (suffix set by the format); returns what was written."""
    t0 = time.monotonic()
    tree = RobotTree(load_model())
    st = read_states(bag, tree.model.joint_names)
    if len(st.stamps_ns) == 0:
        raise ValueError(f"{bag}: no ticks with both joint states and a pelvis pose")
    if fmt == "auto":
        fmt = "mp4" if shutil.which("ffmpeg") else "gif"
    out = Path(out).with_suffix("." + fmt)
    ticks = frame_ticks(st.stamps_ns, interval_s)
    r = Renderer(tree)
    frames = [r.draw(st, k, contact_n) for k in ticks]
    import matplotlib.animation as anim
    import matplotlib.pyplot as plt
    fps = 1.0 / interval_s
    writer = anim.PillowWriter(fps=fps) if fmt == "gif" else anim.FFMpegWriter(fps=fps)
    h, w = frames[0].shape[:2]
    fig = plt.figure(figsize=(w / 80, h / 80), dpi=80)
    im = fig.figimage(frames[0])
    with writer.saving(fig, str(out), dpi=80):
        for f in frames:
            im.set_data(f)
            writer.grab_frame()
    plt.close(fig)
    if strip is not None:
        pick = np.linspace(0, len(frames) - 1, min(strip_frames, len(frames))).round().astype(int)
        plt.imsave(strip, np.hstack([frames[i] for i in pick]))
    plt.close(r.fig)
    return {"path": str(out), "format": fmt, "frames": len(frames), "interval_s": interval_s,
            "duration_s": (int(st.stamps_ns[-1]) - int(st.stamps_ns[0])) / NS_PER_S,
            "render_s": round(time.monotonic() - t0, 2), "strip": str(strip) if strip else None}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="archie_video", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bag", help="bag directory")
    ap.add_argument("--out", type=Path, default=None, help="output file (default: <bag>/../video.<format>)")
    ap.add_argument("--interval", type=float, default=0.1, help="sim time between frames in s (default 0.1)")
    ap.add_argument("--format", choices=("auto", "mp4", "gif"), default="auto",
                    help="auto (default): mp4 if ffmpeg is on PATH, else gif")
    ap.add_argument("--contact-n", type=float, default=5.0, help="normal force for a sole in contact (default 5 N)")
    ap.add_argument("--strip", type=Path, default=None, help="also write a PNG strip of frames")
    a = ap.parse_args(argv)
    if not a.interval > 0:
        ap.error("--interval must be > 0")
    if a.format == "mp4" and not shutil.which("ffmpeg"):
        ap.error("--format mp4 needs ffmpeg on PATH (or use gif)")
    out = a.out or Path(a.bag).resolve().parent / "video"
    try:
        r = render_video(a.bag, out, a.interval, a.format, a.contact_n, a.strip)
    except (ValueError, OSError) as exc:
        print(f"archie_video: error: {exc}", file=sys.stderr)
        return 1
    print(f"wrote {r['path']}: {r['frames']} frames every {r['interval_s']} s of a {r['duration_s']:.2f} s run "
          f"in {r['render_s']} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
