"""Teaching a charging station: its map pose and marker layout measured from detections.

The robot stands localised (tf map -> base_link) with the new station in view. Each camera frame
(``TeachFrame``: map_T_base at the image stamp, and the frame's marker detections) gives one
station pose in the map; ``teach`` averages them (circular mean for yaw), reports their scatter,
measures each marker's y and z on the face, and returns a complete stations.yaml entry.
``check_new_station`` refuses a name or marker id already in use and (through StationDatabase's
own validation) a body that overlaps another station's. ``appended_text`` adds the entry to an
output file. nodes/teach_station gathers the frames and writes the file; docs/teach_station.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Dict, Iterable, List, NamedTuple, Optional, Sequence, Tuple

from ..core.config import at_least, in_range, positive
from ..core.errors import ConfigError
from ..core.geometry import Pose2D, circular_mean, wrap_angle
from ..core.perception import estimate_station_in_base, observation_from_camera
from ..core.session import MarkerSighting
from ..core.station import Station, StationDatabase, StationMarker


class TeachError(Exception):
    """A refusal: nothing is written, the node exits non-zero with this text."""


@dataclass
class TeachParams:
    """Parameters of nodes/teach_station (private namespace). The tuning defaults are written to
    config/teach_station.yaml (leela_docking.params.config_files); the station's own description (name,
    markers, sizes, files) comes from the launch file's args (``STATION_FIELDS``)."""

    window: float = 3.0                   # s (ROS time) of camera frames collected: 42 frames at
                                          #   the camera's 14 Hz, enough to average the noise
    min_frames: int = 20                  # 1, fewer frames with every marker seen: refused (the
                                          #   station is not in view, or badly lit)
    max_scatter_xy: float = 0.01          # m, std of the per-frame x or y above this: refused (the
                                          #   robot moved, or the markers are read too far away)
    max_scatter_yaw: float = 0.035        # rad (2 deg), likewise for the per-frame yaw
    max_marker_range: float = 1.5         # m, detections farther than this are left out: the
                                          #   detector's noise grows as d^2 (1 m: < 1 cm)
    tf_timeout: float = 0.5               # s (wall) to wait for map -> base_link at an image stamp
    start_timeout: float = 10.0           # s (wall) to wait for the first camera frame
    map_frame: str = "map"
    base_frame: str = "base_link"
    detections_topic: str = "ar_pose_marker"
    # The station's description, as the launch file's args give it (not in the config file).
    name: str = ""                        # the new station's name
    output: str = ""                      # YAML file the entry is appended to (created if absent)
    stations_file: str = ""               # stations to check against; "" = the package's
    marker_ids: str = ""                  # its marker ids, e.g. "6,7,8"
    centre_marker_id: int = -1            # 1, the marker the station frame is centred on;
                                          #   -1 = the middle one of marker_ids
    marker_size: float = 0.05             # m, side of the black square
    dictionary: str = "DICT_APRILTAG_36h11"
    approach_distance: float = 0.80       # m, approach point from the face (the shipped stations')
    target_distance: float = 0.45         # m, guidance target point from the face
    connector_offset: float = 0.0         # m, contact plates ahead of the marker face
    face_width: float = 0.40              # m, the body across the face
    depth: float = 0.20                   # m, from the face back to the rear
    height: float = 0.30                  # m, top of the body above the floor
    wall_gap: float = 0.0                 # m, face to the wall behind; 0 = free-standing


# Fields describing the station rather than tuning the measurement: launch args, not config.
STATION_FIELDS = ("name", "output", "stations_file", "marker_ids", "centre_marker_id", "marker_size",
                  "dictionary", "approach_distance", "target_distance", "connector_offset",
                  "face_width", "depth", "height", "wall_gap")

TEACH_CHECKS = {
    "window": in_range(0.1, 60.0, note="s"),
    "min_frames": at_least(1),
    "max_scatter_xy": positive,
    "max_scatter_yaw": positive,
    "max_marker_range": positive,
    "tf_timeout": positive,
    "start_timeout": positive,
    "marker_size": positive,
    "approach_distance": positive,
    "target_distance": positive,
    "face_width": positive,
    "depth": positive,
    "height": positive,
    "wall_gap": at_least(0.0, "(0: free-standing)"),
}


def marker_ids_of(params: TeachParams) -> Tuple[int, ...]:
    """The marker ids of ``params.marker_ids`` ("6,7,8"); TeachError when empty, malformed or
    repeated."""
    text = str(params.marker_ids).strip().strip("[]")
    try:
        ids = tuple(int(part) for part in text.replace(" ", ",").split(",") if part.strip())
    except ValueError:
        raise TeachError(f"marker_ids must be integers separated by commas, got {params.marker_ids!r}")
    if not ids or min(ids) < 0:
        raise TeachError(f"marker_ids must list the station's marker ids (>= 0), got {params.marker_ids!r}")
    if len(set(ids)) != len(ids):
        raise TeachError(f"marker_ids lists an id twice: {list(ids)}")
    return ids


def centre_id_of(params: TeachParams) -> int:
    ids = marker_ids_of(params)
    if params.centre_marker_id < 0:
        return ids[len(ids) // 2]
    if params.centre_marker_id not in ids:
        raise TeachError(f"centre_marker_id {params.centre_marker_id} is not one of marker_ids {list(ids)}")
    return params.centre_marker_id


class TeachFrame(NamedTuple):
    """One camera frame: where base_link was in the map at its stamp, and its detections."""

    stamp: float
    map_T_base: Pose2D
    detections: Tuple[MarkerSighting, ...]


class Scatter(NamedTuple):
    """Standard deviations of the per-frame station poses (m, m, rad) and their number."""

    x: float
    y: float
    yaw: float
    frames: int


class TeachResult(NamedTuple):
    station: Station               # as the entry describes it (rounded)
    entry: Dict[str, Any]          # the stations.yaml entry
    scatter: Scatter
    frames_total: int              # frames received
    frames_incomplete: int         # frames left out: a marker of the station missing in them
    marker_scatter: Dict[int, Tuple[float, float]]  # id -> std of its y, z on the face (m)


class _Sighting(NamedTuple):
    observation: Any   # perception.MarkerObservation, in base_link
    x: float           # marker centre in the map (m)
    y: float
    z: float           # its height above the floor (base_link lies on the floor)
    normal_yaw: float  # its face normal in the map (rad)


def _sightings(frame: TeachFrame, ids: Sequence[int], max_range: float) -> Optional[Dict[int, _Sighting]]:
    """The frame's markers of ``ids`` in the map; None unless every one of them is seen."""
    seen: Dict[int, _Sighting] = {}
    for d in frame.detections:
        if d.marker_id not in ids or d.marker_id in seen:
            continue
        t = d.camera_T_marker.translation
        if not (math.isfinite(float(t[2])) and 0.0 < float(t[2]) and math.hypot(*t.tolist()) <= max_range):
            continue
        o = observation_from_camera(d.marker_id, d.base_T_camera, d.camera_T_marker)
        if o is None:
            continue
        z = float(d.base_T_camera.compose(d.camera_T_marker).translation[2])
        x, y = frame.map_T_base.transform_point(o.x, o.y)
        seen[d.marker_id] = _Sighting(o, x, y, z, wrap_angle(frame.map_T_base.yaw + o.normal_yaw))
    return seen if len(seen) == len(ids) else None


def _mean_pose(poses: Sequence[Pose2D]) -> Pose2D:
    n = len(poses)
    return Pose2D(sum(p.x for p in poses) / n, sum(p.y for p in poses) / n,
                  circular_mean([p.yaw for p in poses]))


def _std(values: Sequence[float]) -> float:
    n = len(values)
    mean = sum(values) / n
    return math.sqrt(sum((v - mean) ** 2 for v in values) / n)


def _scatter(poses: Sequence[Pose2D], mean: Pose2D) -> Scatter:
    return Scatter(_std([p.x for p in poses]), _std([p.y for p in poses]),
                   _std([wrap_angle(p.yaw - mean.yaw) for p in poses]), len(poses))


def teach(frames: Sequence[TeachFrame], params: TeachParams) -> TeachResult:
    """The station of ``params`` measured from ``frames``; TeachError for too few complete frames
    or a scatter above the limits.

    Two passes: the first puts the station frame on the centre marker, its heading the mean face
    normal, and measures the markers' y and z on the face from there; the second fuses each frame
    with that layout as the docking core does (``estimate_station_in_base``: the rigid fit of the
    marker centres weighs in the heading, the normals alone are noisy) and averages the poses.
    """
    ids = marker_ids_of(params)
    centre = centre_id_of(params)
    complete = [(f, s) for f in frames for s in [_sightings(f, ids, params.max_marker_range)] if s is not None]
    if len(complete) < params.min_frames:
        raise TeachError(f"only {len(complete)} of {len(frames)} camera frames saw every marker "
                         f"{list(ids)} (min_frames {params.min_frames}): is the whole face in view, "
                         f"within {params.max_marker_range} m?")
    # Pass 1: a provisional station pose per frame, then the layout measured in their mean.
    provisional = _mean_pose([Pose2D(s[centre].x, s[centre].y, circular_mean([m.normal_yaw for m in s.values()]))
                              for _, s in complete])
    layout: Dict[int, Tuple[List[float], List[float]]] = {i: ([], []) for i in ids}
    for _, s in complete:
        centre_y = provisional.inverse().transform_point(s[centre].x, s[centre].y)[1]
        for i in ids:
            layout[i][0].append(provisional.inverse().transform_point(s[i].x, s[i].y)[1] - centre_y)
            layout[i][1].append(s[i].z)
    markers = tuple(StationMarker(i, 0.0 if i == centre else round(sum(ys) / len(ys), 3),
                                  round(sum(zs) / len(zs), 3)) for i, (ys, zs) in layout.items())
    marker_scatter = {i: (_std(ys), _std(zs)) for i, (ys, zs) in layout.items()}
    model = _station(params, Pose2D(), markers, centre)
    # Pass 2: each frame fused with the measured layout, as the core reads the station.
    poses = []
    for frame, s in complete:
        estimate = estimate_station_in_base(model, [m.observation for m in s.values()])
        if estimate is not None:
            poses.append(frame.map_T_base.compose(estimate.base_T_station))
    mean = _mean_pose(poses)
    scatter = _scatter(poses, mean)
    if scatter.x > params.max_scatter_xy or scatter.y > params.max_scatter_xy:
        raise TeachError(f"the frames disagree: std x {scatter.x * 1e3:.1f} mm, y {scatter.y * 1e3:.1f} mm "
                         f"over {scatter.frames} frames (max_scatter_xy {params.max_scatter_xy * 1e3:.1f} mm): "
                         "keep the robot still, nearer the station")
    if scatter.yaw > params.max_scatter_yaw:
        raise TeachError(f"the frames disagree: std yaw {math.degrees(scatter.yaw):.2f} deg over "
                         f"{scatter.frames} frames (max_scatter_yaw {math.degrees(params.max_scatter_yaw):.2f} deg)")
    entry = station_entry(_station(params, mean, markers, centre))
    return TeachResult(Station.from_dict(entry), entry, scatter, len(frames), len(frames) - len(complete),
                       marker_scatter)


def _station(params: TeachParams, pose: Pose2D, markers: Tuple[StationMarker, ...], centre: int) -> Station:
    return Station(name=params.name, pose=pose, markers=markers, centre_marker_id=centre,
                   marker_size=params.marker_size, approach_distance=params.approach_distance,
                   target_distance=params.target_distance, connector_offset=params.connector_offset,
                   dictionary=params.dictionary, face_width=params.face_width, depth=params.depth,
                   height=params.height, wall_gap=params.wall_gap or None)


def station_entry(station: Station) -> Dict[str, Any]:
    """The stations.yaml entry of ``station``: pose to 0.1 mm and 1e-4 rad, markers to 1 mm."""
    return {
        "name": station.name,
        "pose": {"x": round(station.pose.x, 4), "y": round(station.pose.y, 4), "yaw": round(station.pose.yaw, 4)},
        "markers": [{"id": m.id, "y": round(m.y, 3), "z": round(m.z, 3)} for m in station.markers],
        "centre_marker_id": station.centre_marker_id,
        "marker_size": station.marker_size,
        "dictionary": station.dictionary,
        "approach_distance": station.approach_distance,
        "target_distance": station.target_distance,
        "connector_offset": station.connector_offset,
        "contact_lateral_tolerance": station.contact_lateral_tolerance,
        "contact_yaw_tolerance": station.contact_yaw_tolerance,
        "face_width": station.face_width,
        "depth": station.depth,
        "height": station.height,
        "wall_gap": station.wall_gap,
    }


def stations_in(data: Any, source: str) -> List[Station]:
    """The stations of a parsed stations file (None: an empty or absent file)."""
    if data is None:
        return []
    if not isinstance(data, dict) or not isinstance(data.get("stations"), list):
        raise TeachError(f"{source}: not a stations file (a mapping with a list 'stations')")
    try:
        return [Station.from_dict(s) for s in data["stations"]]
    except ConfigError as error:
        raise TeachError(f"{source}: {error}")


def check_names_and_ids(params: TeachParams, others: Iterable[Tuple[str, Station]]) -> None:
    """TeachError when ``params``' name or a marker id is already used by one of ``others``
    ((file, station) pairs): checked before collecting, it needs no detections."""
    if not params.name:
        raise TeachError("name must be given: the new station's name")
    ids = set(marker_ids_of(params))
    centre_id_of(params)
    for source, s in others:
        if s.name == params.name:
            raise TeachError(f"station '{params.name}' is already in {source}: choose another name "
                             "(or remove it there to teach it again)")
        shared = sorted(ids & set(s.marker_ids))
        if shared:
            raise TeachError(f"marker id(s) {shared} are already used by station '{s.name}' in {source}: "
                             "every station needs its own ids")


def check_new_station(station: Station, others: Iterable[Tuple[str, Station]]) -> StationDatabase:
    """The database of ``others`` with ``station`` added; TeachError for a name or id in use or
    a body that overlaps another station's (StationDatabase's own validation). A station listed
    in several files (the same name) counts once."""
    unique: Dict[str, Station] = {}
    for _, s in others:
        unique.setdefault(s.name, s)
    params = TeachParams(name=station.name, marker_ids=",".join(str(i) for i in station.marker_ids),
                         centre_marker_id=station.centre_marker_id)
    check_names_and_ids(params, others)
    try:
        return StationDatabase(list(unique.values()) + [station])
    except ConfigError as error:
        raise TeachError(f"station '{station.name}' cannot join the others: {error}")


def entry_yaml(entry: Dict[str, Any]) -> str:
    """The entry as one item of a block ``stations:`` list, in config/stations.yaml's layout."""
    def value(v: Any) -> str:
        return "null" if v is None else repr(v) if isinstance(v, float) else str(v)
    p = entry["pose"]
    lines = [f"  - name: {entry['name']}",
             "    # Taught by nodes/teach_station (docs/teach_station.md).",
             f"    pose: {{x: {value(p['x'])}, y: {value(p['y'])}, yaw: {value(p['yaw'])}}}",
             "    markers:"]
    lines += [f"      - {{id: {m['id']}, y: {value(m['y'])}, z: {value(m['z'])}}}" for m in entry["markers"]]
    lines += [f"    {k}: {value(v)}" for k, v in entry.items() if k not in ("name", "pose", "markers")]
    return "\n".join(lines) + "\n"


def appended_text(current: Optional[str], entry: Dict[str, Any]) -> str:
    """The output file's new text: ``current`` (None: no file yet) with ``entry`` appended to its
    ``stations`` list. Appended as text, so the file's comments stay; re-dumped only when the
    list is not the file's last block (then the comments are lost, the data is not)."""
    import yaml
    if current is None or not current.strip():
        return "stations:\n" + entry_yaml(entry)
    data = yaml.safe_load(current)
    stations_in(data, "output")
    text = current if current.endswith("\n") else current + "\n"
    text += entry_yaml(entry)
    try:
        if yaml.safe_load(text) == dict(data, stations=data["stations"] + [entry]):
            return text
    except yaml.YAMLError:
        pass
    return yaml.safe_dump(dict(data, stations=data["stations"] + [entry]), sort_keys=False)


def format_report(result: TeachResult) -> str:
    """What the node prints: the pose, the scatter, the frames and the marker layout."""
    s, sc = result.station, result.scatter
    lines = [f"taught station '{s.name}': x {s.pose.x:.4f} m, y {s.pose.y:.4f} m, "
             f"yaw {s.pose.yaw:.4f} rad ({math.degrees(s.pose.yaw):.2f} deg)",
             f"scatter over {sc.frames} frames: std x {sc.x * 1e3:.2f} mm, y {sc.y * 1e3:.2f} mm, "
             f"yaw {math.degrees(sc.yaw):.3f} deg ({result.frames_incomplete} of {result.frames_total} "
             "frames left out: a marker missing)"]
    for m in s.markers:
        sy, sz = result.marker_scatter.get(m.id, (math.nan, math.nan))
        lines.append(f"marker {m.id}: y {m.y:+.3f} m, z {m.z:.3f} m (std {sy * 1e3:.1f} mm, {sz * 1e3:.1f} mm)"
                     + (" centre" if m.id == s.centre_marker_id else ""))
    return "\n".join(lines)

