"""Top-down plot of the docking paths of a simulation run (the results JSON of
leela_docking_testing), in the station frame, with the approach point, the target T of guidance
2a and the mating point; for a run of several robots (leela_docking_fleet_report's JSON) every
robot's paths in the room, coloured by robot, with the stations and the walls.

    python3 -m leela_docking.analysis.trajectories RESULTS.json [--out PNG] [--stations-file F]
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from typing import Iterable, List, Optional, Sequence

from ..core.config import package_file
from ..core.geometry import Pose2D
from ..core.robot_model import default_connector_x
from ..core.station import Station, StationDatabase
from .report import _pyplot


def to_station_frame(station: Station, map_points: Iterable[Sequence[float]]) -> List[Pose2D]:
    """Map poses [x, y, yaw] as the station frame sees them."""
    return [Pose2D(*p).relative_to(station.pose) for p in map_points]


def plot_docking_paths(cycles: Sequence[dict], station: Station, robot_connector_x: float,
                       path: str) -> int:
    """Draw every cycle's recorded docking path (``cycle["path"]``: map poses [x, y, yaw]) and
    write a PNG to ``path``. Returns how many paths were drawn."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8.5, 3.6))
    drawn = 0
    for c in cycles:
        poses = to_station_frame(station, c.get("path") or [])
        if not poses:
            continue
        # Plot with the station on the left and the normal pointing right, y as a viewer sees it.
        xs, ys = [p.x for p in poses], [p.y for p in poses]
        ok = c.get("docked")
        ax.plot(xs, ys, lw=1.1, alpha=0.8, color="tab:blue" if ok else "tab:red",
                label=None if drawn else "docking path (red: failed)")
        ax.plot(xs[0], ys[0], "o", ms=3, color="0.4")
        drawn += 1
    half = station.face_width / 2.0
    ax.fill_between([-station.depth, 0.0], -half, half, color="0.75", label="station body")
    for m in station.markers:
        ax.plot([0.0, 0.0], [m.y - station.marker_size / 2, m.y + station.marker_size / 2], lw=4, color="k")
    mating = station.mating_pose(robot_connector_x)
    for name, x, style in (("approach point", station.approach_distance, "s"),
                           ("target T (2a)", station.target_distance, "^"),
                           ("mating point", mating.x, "*")):
        ax.plot(x, 0.0, style, ms=9, label=name)
    ax.axhline(0.0, color="0.5", lw=0.6, ls=":")
    ax.set_aspect("equal")
    ax.set_xlabel("distance from the station face along its normal [m]")
    ax.set_ylabel("lateral offset [m]")
    ax.set_title(f"Docking paths, station {station.name} ({drawn} cycles, from move_base's stop)")
    ax.legend(fontsize=8, loc="lower right", ncol=2)
    ax.set_xlim(-station.depth - 0.05, max(station.approach_distance + 0.25, ax.get_xlim()[1]))
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return drawn


def plot_fleet_paths(cycles: Sequence[dict], stations: StationDatabase, room,
                     collisions: "Optional[int]", path: str) -> int:
    """Every robot's docking paths (``cycle["robot"]``, ``cycle["path"]``: map poses) in the map,
    with the stations' bodies and the room's walls; a PNG at ``path``. How many paths were drawn.
    ``collisions`` None: the simulator's count never arrived."""
    from ..core.room import body_corners
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 7.0))
    colours = {}
    drawn = 0
    for c in cycles:
        points = c.get("path") or []
        if not points:
            continue
        robot = c.get("robot", "?")
        first = robot not in colours
        colour = colours.setdefault(robot, f"C{len(colours)}")
        xs, ys = [p[0] for p in points], [p[1] for p in points]
        ax.plot(xs, ys, lw=1.1, alpha=0.85, color=colour, ls="-" if c.get("docked") else "--",
                label=robot if first else None)
        ax.plot(xs[0], ys[0], "o", ms=3, color=colour)
        drawn += 1
    for s in stations:
        corners = body_corners(s)
        ax.fill([p[0] for p in corners], [p[1] for p in corners], color="0.6")
        a = s.approach_pose()
        ax.plot(a.x, a.y, "s", ms=5, color="0.3")
        ax.annotate(s.name, (s.pose.x, s.pose.y), textcoords="offset points", xytext=(4, 8), fontsize=8)
    if room is not None:
        ax.plot([room.min_x, room.max_x, room.max_x, room.min_x, room.min_x],
                [room.min_y, room.min_y, room.max_y, room.max_y, room.min_y], color="k", lw=1.5)
    ax.set_aspect("equal")
    ax.set_xlabel("map x [m]")
    ax.set_ylabel("map y [m]")
    ax.set_title(f"Docking paths of {len(colours)} robots ({drawn} docks, dashed: failed; "
                 f"{'unknown' if collisions is None else collisions} collisions)")
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return drawn


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("results", help="results JSON written by leela_docking_testing (results_file)")
    parser.add_argument("--out", help="PNG to write (default: the results file with .png)")
    parser.add_argument("--stations-file", default=package_file("config", "stations.yaml"))
    args = parser.parse_args(argv)
    with open(args.results) as f:
        results = json.load(f)
    out = args.out or os.path.splitext(args.results)[0] + ".png"
    if "robots" in results:          # several robots: the room
        from ..core.room import load_room
        meta = next(iter(results["robots"].values())).get("meta", {})
        stations = StationDatabase.from_yaml_file(meta.get("stations_file") or args.stations_file)
        drawn = plot_fleet_paths(results["cycles"], stations, load_room(), results.get("collisions"), out)
        print(f"trajectories: {drawn} docking paths of {len(results['robots'])} robots in {out}")
        return 0 if drawn or not results["cycles"] else 1
    meta = results.get("meta", {})
    station = StationDatabase.from_yaml_file(meta.get("stations_file") or args.stations_file).get(
        meta.get("station", "room301"))
    drawn = plot_docking_paths(results["cycles"], station, meta.get("robot_connector_x") or default_connector_x(), out)
    print(f"trajectories: {drawn} docking paths in {out}")
    return 0 if drawn or not results["cycles"] else 1


if __name__ == "__main__":
    sys.exit(main())
