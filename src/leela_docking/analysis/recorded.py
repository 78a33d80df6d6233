"""Recorded images with known poses: the folder format, its loader and writer, and the
evaluation (the same statistics as the rendered sweeps, binned by distance).

Folder format (all paths relative to the folder)::

    camera_info.yaml   the camera's calibration in camera_calibration's YAML (as
                       config/camera_info.yaml): image_width, image_height, camera_matrix,
                       distortion_model (plumb_bob), distortion_coefficients, ...
    poses.csv          one row per image, a header row first:
                           image,tx,ty,tz,qx,qy,qz,qw[,stamp]
                       image: file name (png, jpg, ... any cv2.imread reads; colour or grey);
                       tx..qw: the true camera_T_station - the station frame (station.py: origin
                       on the floor under the centre marker, x out of the face, z up) in the
                       camera's optical frame (REP-103: z forward, x right, y down), metres and
                       a unit quaternion (x, y, z, w);
                       stamp (optional, s): capture time; default row index / 14 Hz. Rows are
                       processed in file order, the detectors tracking from row to row (reset
                       when the stamp jumps back or by more than 1 s).
    stations.yaml      optional: the station(s) as config/stations.yaml (default: the package's);
                       the station measured is the first, or the one named by --station.

Lines starting with '#' in poses.csv are comments.
"""
from __future__ import annotations

import csv
import io
import math
import os
from typing import Any, Dict, Iterable, List, NamedTuple, Optional, Sequence, Tuple

import numpy as np

from ..core.geometry import Transform3D
from ..core.station import Station, StationDatabase

POSES_FILE = "poses.csv"
CAMERA_INFO_FILE = "camera_info.yaml"
STATIONS_FILE = "stations.yaml"
COLUMNS = ("image", "tx", "ty", "tz", "qx", "qy", "qz", "qw")
DEFAULT_RATE = 14.0          # Hz, stamps of rows without one
MAX_GAP = 1.0                # s, a larger stamp gap (or a step back) resets the detectors


class RecordedFrame(NamedTuple):
    image: str                       # path (absolute, or as given)
    camera_T_station: Transform3D    # the truth
    stamp: float                     # s


class RecordedSet(NamedTuple):
    folder: str
    camera_info: Dict[str, Any]      # the YAML of camera_info.yaml
    station: Station
    frames: Tuple[RecordedFrame, ...]


class FormatError(ValueError):
    """A recorded folder that does not follow the format (the message names file and row)."""


def parse_poses(text: str, folder: str = "", source: str = POSES_FILE) -> List[RecordedFrame]:
    """The rows of a poses.csv text (see the module docstring). Raises FormatError."""
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    reader = csv.DictReader(io.StringIO("\n".join(lines)))
    header = [h.strip() for h in (reader.fieldnames or [])]
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise FormatError(f"{source}: header must have {','.join(COLUMNS)}[,stamp], missing {missing}")
    reader.fieldnames = header
    frames = []
    for k, row in enumerate(reader):
        line = k + 2
        try:
            values = [float(row[c]) for c in COLUMNS[1:]]
            stamp = float(row["stamp"]) if row.get("stamp") not in (None, "") else k / DEFAULT_RATE
        except (TypeError, ValueError):
            raise FormatError(f"{source} line {line}: tx..qw (and stamp) must be numbers, got {dict(row)}")
        if not all(math.isfinite(v) for v in values + [stamp]):
            raise FormatError(f"{source} line {line}: non-finite number")
        q = np.array(values[3:])
        if abs(float(np.linalg.norm(q)) - 1.0) > 1e-3:
            raise FormatError(f"{source} line {line}: quaternion (qx, qy, qz, qw) must be unit, |q| = {np.linalg.norm(q):.6f}")
        name = (row["image"] or "").strip()
        if not name:
            raise FormatError(f"{source} line {line}: empty image name")
        frames.append(RecordedFrame(os.path.join(folder, name) if folder else name,
                                    Transform3D.from_quaternion(values[:3], values[3:]), stamp))
    if not frames:
        raise FormatError(f"{source}: no rows")
    return frames


def format_poses(rows: Iterable[Tuple[str, Transform3D, float]]) -> str:
    """poses.csv text of (image name, camera_T_station, stamp) rows."""
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(COLUMNS + ("stamp",))
    for name, t, stamp in rows:
        q = t.quaternion()
        w.writerow([name] + [f"{v:.9g}" for v in list(np.asarray(t.translation)) + list(q)] + [f"{stamp:.6f}"])
    return out.getvalue()


def load_folder(folder: str, station_name: Optional[str] = None,
                default_stations: Optional[str] = None) -> RecordedSet:
    """Read a recorded folder's camera_info.yaml, poses.csv and station (images are read later).
    Raises FormatError (or OSError for a missing file)."""
    import yaml
    with open(os.path.join(folder, CAMERA_INFO_FILE)) as f:
        info = yaml.safe_load(f)
    if not isinstance(info, dict) or "camera_matrix" not in info:
        raise FormatError(f"{CAMERA_INFO_FILE}: not a camera_calibration YAML (no camera_matrix)")
    with open(os.path.join(folder, POSES_FILE)) as f:
        frames = parse_poses(f.read(), folder)
    path = os.path.join(folder, STATIONS_FILE)
    if not os.path.exists(path):
        path = default_stations
    if path is None:
        raise FormatError(f"no {STATIONS_FILE} in {folder} and no default stations file")
    db = StationDatabase.from_yaml_file(path)
    station = db.get(station_name) if station_name else db.stations[0]
    return RecordedSet(folder, info, station, tuple(frames))


def write_folder(folder: str, camera, frames: Sequence[Tuple[str, np.ndarray, Transform3D, float]],
                 stations_yaml: Optional[str] = None) -> None:
    """Write a recorded folder: ``frames`` are (file name, image, camera_T_station, stamp);
    ``camera`` a camera.model.CameraModel; ``stations_yaml`` a stations file to copy in."""
    import cv2
    import shutil
    import yaml
    os.makedirs(folder, exist_ok=True)
    with open(os.path.join(folder, CAMERA_INFO_FILE), "w") as f:
        yaml.safe_dump(camera.to_calibration(), f, sort_keys=False)
    for name, image, _, _ in frames:
        if not cv2.imwrite(os.path.join(folder, name), image):
            raise OSError(f"could not write {name}")
    with open(os.path.join(folder, POSES_FILE), "w") as f:
        f.write(format_poses((name, t, stamp) for name, _, t, stamp in frames))
    if stations_yaml:
        shutil.copyfile(stations_yaml, os.path.join(folder, STATIONS_FILE))


def evaluate(recorded: RecordedSet, detector_params=None, bin_width: float = 0.1):
    """Both detectors (sweeps.DetectorPair) over the recorded frames in order. Returns
    (observations, distance points binned by the true distance every ``bin_width`` m; a bin's
    distance is the mean true distance of its frames)."""
    import cv2
    from ..camera.model import CameraModel
    from . import sweeps
    camera = CameraModel.from_calibration(recorded.camera_info)
    pair = sweeps.DetectorPair(recorded.station, camera, detector_params)
    obs = []
    last = None
    for fr in recorded.frames:
        gray = cv2.imread(fr.image, cv2.IMREAD_GRAYSCALE)
        if gray is None:
            raise FormatError(f"cannot read image {fr.image}")
        if last is not None and not (0.0 <= fr.stamp - last <= MAX_GAP):
            pair.reset()
        last = fr.stamp
        obs.append(pair.observe(gray, fr.camera_T_station, fr.stamp))
    bins: Dict[int, List] = {}
    for o in obs:
        bins.setdefault(int(math.floor(o.distance / bin_width)), []).append(o)
    points = [sweeps.distance_point(float(np.mean([o.distance for o in b])), b, pair.centre)
              for _, b in sorted(bins.items())]
    return obs, points
