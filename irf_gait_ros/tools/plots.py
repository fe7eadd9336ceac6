"""Plots that redraw the paper's Figs 11-16 from plans (matplotlib, headless)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Polygon

from irf_gait_ros.planning.azr import foot_rectangle
from irf_gait_ros.tools.report import PlannedWalk, com_shift

_SIDE_COLOR = {"left": "tab:blue", "right": "tab:red"}


def _label(walk: PlannedWalk) -> str:
    g = walk.request
    radius = "straight" if np.isinf(g.radius_m) else f"r_c={g.radius_m:g} m"
    return f"{radius}, v={g.speed_mps * 3.6:.2f} km/h, {g.direction}"


def _grid(count: int, width: float, height: float) -> tuple[plt.Figure, np.ndarray]:
    """A figure with one panel per case, two columns when there is more than one case."""
    cols = 2 if count > 1 else 1
    rows = (count + cols - 1) // cols
    return plt.subplots(rows, cols, figsize=(width * cols, height * rows), squeeze=False)


def _save(fig: plt.Figure, path: Path, dpi: int = 100) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def draw_footprints(ax: plt.Axes, walk: PlannedWalk) -> None:
    robot = walk.config.robot
    for f in walk.footsteps.footholds:
        corners = foot_rectangle((f.x, f.y), f.yaw, robot.foot_length_m, robot.foot_width_m)
        ax.add_patch(Polygon(corners, closed=True, fill=False, ec=_SIDE_COLOR[f.side], lw=1.0))


def fig11_zmp_footprints(walk: PlannedWalk, path: Path) -> None:
    """Fig. 11: planned ZMP and footprints in the world."""
    fig, ax = plt.subplots(figsize=(7, 6))
    draw_footprints(ax, walk)
    zmp, com = walk.log.array("zmp"), walk.log.array("com")
    ax.plot(zmp[:, 0], zmp[:, 1], "k-", lw=1, label=f"ZMP ({walk.model})")
    ax.plot(com[:, 0], com[:, 1], "g-", lw=1.2, label="COM")
    ax.set_aspect("equal")
    ax.set_xlabel("world x [m]")
    ax.set_ylabel("world y [m]")
    ax.set_title(f"Fig. 11: ZMP and footprints, {_label(walk)}")
    ax.legend(loc="best")
    _save(fig, path, dpi=110)


def fig12_com_world(walks: list[PlannedWalk], path: Path, full: list | None = None) -> None:
    """Fig. 12: COM trajectories in the world (irf and lip on the same footsteps, and irf_full's
    plan log when ``full`` gives one per walk), one panel per case."""
    fig, axes = _grid(len(walks), 6, 5)
    for i, (ax, walk) in enumerate(zip(axes.flat, walks, strict=False)):
        draw_footprints(ax, walk)
        com, lip = walk.log.array("com"), walk.lip_log.array("com")
        ax.plot(com[:, 0], com[:, 1], "g-", lw=1.3, label=walk.model)
        if full is not None:
            f = full[i].array("com")
            ax.plot(f[:, 0], f[:, 1], "b:", lw=1.2, label="irf_full")
        ax.plot(lip[:, 0], lip[:, 1], "k--", lw=1.0, label="lip")
        ax.set_aspect("equal")
        ax.set_title(_label(walk), fontsize=9)
        ax.legend(fontsize=8)
    fig.suptitle("Fig. 12: COM trajectories (world)")
    _save(fig, path)


def fig13_com_irf(walks: list[PlannedWalk], path: Path, full: list | None = None) -> None:
    """Fig. 13: lateral COM in the IRF against the arc length, irf vs lip (and irf_full), with the ZMP."""
    fig, axes = plt.subplots(len(walks), 1, figsize=(9, 3.2 * len(walks)), squeeze=False)
    for i, (ax, walk) in enumerate(zip(axes[:, 0], walks, strict=True)):
        com, lip, zmp = walk.log.array("com_irf"), walk.lip_log.array("com_irf"), walk.log.array("zmp_irf")
        ax.plot(zmp[:, 1], zmp[:, 0] * 100, color="0.7", lw=0.8, label="ZMP (irf)")
        ax.plot(com[:, 1], com[:, 0] * 100, "g-", lw=1.3, label=f"COM ({walk.model})")
        if full is not None:
            f = full[i].array("com_irf")
            ax.plot(f[:, 1], f[:, 0] * 100, "b:", lw=1.2, label="COM (irf_full)")
        ax.plot(lip[:, 1], lip[:, 0] * 100, "k--", lw=1.0, label="COM (lip)")
        ax.set_ylabel("IRF x (right) [cm]")
        ax.set_title(_label(walk), fontsize=9)
        ax.legend(fontsize=8, ncol=3)
    axes[-1, 0].set_xlabel("IRF y (arc length) [m]")
    fig.suptitle("Fig. 13: COM in the involute reference frame")
    _save(fig, path)


def fig14_dzmp(walks: list[PlannedWalk], path: Path, full: list | None = None) -> None:
    """Fig. 14: the centrifugal ZMP shift of Eq 7 along the plan, and the COM shift it causes (and
    irf_full's COM shift from lip, when ``full`` is given)."""
    fig, axes = _grid(len(walks), 6, 3.4)
    for i, (ax, walk) in enumerate(zip(axes.flat, walks, strict=False)):
        t = walk.log.array("t")
        ax.plot(t, walk.log.array("dzmp") * 100, "m-", lw=1.2, label="dzmp (Eq 7)")
        ax.plot(t, com_shift(walk) * 100, "g-", lw=1.0, label="COM shift irf - lip")
        if full is not None:
            shift = full[i].array("com_irf")[:, 0] - walk.lip_log.array("com_irf")[:, 0]
            ax.plot(t, shift * 100, "b:", lw=1.0, label="COM shift irf_full - lip")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("[cm]")
        ax.set_title(_label(walk), fontsize=9)
        ax.legend(fontsize=8)
    fig.suptitle("Fig. 14: centrifugal ZMP shift")
    _save(fig, path)


def fig15_16_angles(walk: PlannedWalk, hip_path: Path, angle_path: Path) -> None:
    """Fig. 15: hip-yaw angles; Fig. 16: COM heading and foot yaws."""
    t = walk.log.array("t")
    feet = walk.feet
    fig, ax = plt.subplots(figsize=(9, 3.5))
    for side in ("left", "right"):
        ax.plot(t, np.degrees(feet[f"hip_yaw_{side}"]), color=_SIDE_COLOR[side], label=f"{side} hip yaw")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("[deg]")
    ax.set_title(f"Fig. 15: hip yaw (foot yaw - body yaw), {_label(walk)}", fontsize=10)
    ax.legend()
    _save(fig, hip_path)
    fig, ax = plt.subplots(figsize=(9, 3.5))
    ax.plot(t, np.degrees(walk.log.array("alpha")), "g-", lw=1.5, label="COM heading (body yaw)")
    for side in ("left", "right"):
        ax.plot(t, np.degrees(feet[f"{side}_yaw"]), color=_SIDE_COLOR[side], lw=1, label=f"{side} foot yaw")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("[deg]")
    ax.set_title("Fig. 16: COM heading and foot yaw", fontsize=10)
    ax.legend()
    _save(fig, angle_path)


def plan_figures(walk: PlannedWalk, out: Path) -> list[Path]:
    """All figures of one plan; returns the files written."""
    files = [
        out / "fig11_zmp_footprints.png",
        out / "fig12_com_world.png",
        out / "fig13_com_irf.png",
        out / "fig14_dzmp.png",
        out / "fig15_hip_yaw.png",
        out / "fig16_angles.png",
    ]
    fig11_zmp_footprints(walk, files[0])
    fig12_com_world([walk], files[1])
    fig13_com_irf([walk], files[2])
    fig14_dzmp([walk], files[3])
    fig15_16_angles(walk, files[4], files[5])
    return files


def schedule_top_view(data: dict, path: Path) -> None:
    """Top view of a planned schedule of velocity commands: footprints, COM and ZMP (world)."""
    fig, ax = plt.subplots(figsize=(7, 6))
    length, width = data["foot_size"]
    for f in data["footsteps"]:
        corners = foot_rectangle((f["x"], f["y"]), f["yaw"], length, width)
        ax.add_patch(Polygon(corners, closed=True, fill=False, ec=_SIDE_COLOR[f["side"]], lw=1.0))
    com, zmp = np.array(data["com"]), np.array(data["zmp"])
    ax.plot(zmp[:, 0], zmp[:, 1], "k-", lw=0.8, label="ZMP")
    ax.plot(com[:, 0], com[:, 1], "-", color="tab:green", lw=1.5, label="COM")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("velocity commands, planned")
    ax.legend(loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
