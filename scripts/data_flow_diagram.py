"""Draws docs/images/data_flow.png, the README's picture of the nodes and topics of a docking.

    .venv/bin/python scripts/data_flow_diagram.py [OUT.png]

Boxes are nodes (the docking core's pure modules inside it), arrows the topics between them.
"""
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.patches import FancyBboxPatch

NODE = "#dbe9f6"
CORE = "#fde9c9"
SAFE = "#e3f1dc"
HARDWARE = "#eeeeee"

# name: (x centre, y centre, width, label, colour)
BOXES = {
    "camera": (1.0, 6.0, 1.5, "camera\n(cv_camera)", HARDWARE),
    "detector": (3.2, 6.0, 1.9, "marker_detector", NODE),
    "lidar": (1.0, 4.3, 1.5, "lidar\n(rplidar_ros)", HARDWARE),
    "safety": (3.2, 4.3, 1.9, "lidarSafety", SAFE),
    "connector_hw": (1.0, 2.6, 1.5, "dock connector\n(serial)", HARDWARE),
    "connector": (3.2, 2.6, 1.9, "dock_connector", NODE),
    "client": (7.6, 8.0, 3.2, "leela_dock / leela_undock / test loop\n(action clients; move_base first)", NODE),
    "core": (7.6, 4.3, 3.6, "", CORE),
    "move_base": (12.0, 6.6, 1.9, "move_base\n(teleop)", NODE),
    "mux": (12.0, 4.3, 1.9, "mux_cmdvel", SAFE),
    "watchdog": (12.0, 2.6, 1.9, "cmd_vel_watchdog", SAFE),
    "motors": (12.0, 0.7, 1.9, "motor driver", HARDWARE),
    "standby": (8.6, 0.7, 1.9, "cmd_vel_standby", SAFE),
}
HEIGHT = {"core": 3.4, "client": 0.9}


def box(ax, name):
    x, y, w, label, colour = BOXES[name]
    h = HEIGHT.get(name, 0.9)
    ax.add_patch(FancyBboxPatch((x - w / 2, y - h / 2), w, h, boxstyle="round,pad=0.05",
                                facecolor=colour, edgecolor="#444444", linewidth=1))
    if label:
        ax.text(x, y, label, ha="center", va="center", fontsize=8.5)


def arrow(ax, start, end, label="", offset=(0.0, 0.12), **style):
    ax.annotate("", xy=end, xytext=start,
                arrowprops=dict(arrowstyle="-|>", color="#333333", lw=1, shrinkA=0, shrinkB=0, **style))
    if label:
        ax.text((start[0] + end[0]) / 2 + offset[0], (start[1] + end[1]) / 2 + offset[1], label,
                ha="center", va="bottom", fontsize=7, family="monospace")


def main(out):
    fig, ax = plt.subplots(figsize=(11, 7))
    ax.set_xlim(0, 13.2)
    ax.set_ylim(0, 8.8)
    ax.axis("off")
    for name in BOXES:
        box(ax, name)
    # the docking core and its pure modules, one after the other
    ax.text(7.6, 5.75, "leela_docking_core", ha="center", va="center", fontsize=9.5, weight="bold")
    steps = ["session: fresh or unsafe inputs, plausibility gates",
             "perception: markers fused, station tracked in odom",
             "docking: the state machine (SEARCH, DOCK, MATE, UNDOCK)",
             "guidance (graceful, 1 .. 3b) + control: the command"]
    for i, text in enumerate(steps):
        ax.text(7.6, 5.25 - i * 0.62, text, ha="center", va="center", fontsize=7.5,
                bbox=dict(boxstyle="round,pad=0.2", facecolor="white", edgecolor="#bbbbbb"))
    arrow(ax, (1.75, 6.0), (2.25, 6.0), "image", offset=(0, 0.1))
    arrow(ax, (1.75, 4.3), (2.25, 4.3), "scan", offset=(0, 0.1))
    arrow(ax, (1.75, 2.6), (2.25, 2.6), "", offset=(0, 0.1))
    arrow(ax, (4.15, 6.0), (5.8, 5.6), "ar_pose_marker", offset=(0.1, 0.1))
    arrow(ax, (4.15, 4.3), (5.8, 4.3), "obstacle_detected", offset=(0, 0.06))
    arrow(ax, (4.15, 2.6), (5.8, 3.0), "dock_endstop\nbattery_state", offset=(0, 0.12))
    arrow(ax, (7.6, 7.55), (7.6, 6.0), "action leela_docking", offset=(1.05, -0.1))
    arrow(ax, (9.4, 4.3), (11.05, 4.3), "cmd_vel_docking", offset=(0, 0.06))
    arrow(ax, (12.0, 6.15), (12.0, 4.75), "cmd_vel_nav", offset=(-0.62, -0.1))
    arrow(ax, (12.0, 3.85), (12.0, 3.05), "cmd_vel_mux", offset=(-0.62, -0.12))
    arrow(ax, (12.0, 2.15), (12.0, 1.15), "cmd_vel", offset=(-0.45, -0.1))
    arrow(ax, (9.55, 0.7), (11.05, 0.7), "cmd_vel zeros if\nthe watchdog dies", offset=(0, 0.06))
    arrow(ax, (11.05, 2.45), (9.3, 1.0), "~heartbeat", offset=(-0.25, 0.05))
    arrow(ax, (6.6, 1.35), (6.6, 2.6), "odom", offset=(-0.3, -0.1))
    ax.text(6.6, 1.15, "odometry carries the station\nestimate between camera frames", ha="center",
            va="top", fontsize=7, style="italic")
    ax.text(0.2, 8.5, "leela_docking: nodes and topics of a docking", fontsize=11, weight="bold")
    ax.text(0.2, 0.35, "orange: the docking core; green: the safety chain (a stale command or a stale"
            " obstacle flag stops the robot);\ngrey: hardware and its drivers", fontsize=7.5)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    here = os.path.dirname(os.path.abspath(__file__))
    main(sys.argv[1] if len(sys.argv) > 1 else os.path.join(here, "..", "docs", "images", "data_flow.png"))
