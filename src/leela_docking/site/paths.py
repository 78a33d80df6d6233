"""How far a robot has to drive to each station: path lengths on the site's occupancy grid.

The grid is a nav_msgs/OccupancyGrid's content (``OccupancyGrid.from_message_fields``) or a
map_server map (``load_map_yaml``: its yaml and pgm). ``path_lengths`` searches it for a robot of
radius ``robot_radius``; ``straight_distances`` stands in when no map is loaded. Both take and give
metres in the map frame.
"""
from __future__ import annotations

import functools
import heapq
import math
import os
from dataclasses import dataclass
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from ..core.config import read_choice, read_number, read_pose2d, read_string
from ..core.errors import ConfigError

UNKNOWN = -1                 # nav_msgs/OccupancyGrid: unknown; 0..100 occupancy (%)
YAW_TOLERANCE = 1e-6         # rad: a map origin turned by less is not turned
SQRT2 = math.sqrt(2.0)


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """An occupancy grid in the map frame, axis-parallel.

    ``resolution`` (m per cell); ``origin_x``, ``origin_y`` (m, map): the lower-left corner of
    cell (0, 0); ``cells[row, col]`` (int8, read-only): row 0 is the lowest y, col 0 the lowest x;
    values as nav_msgs/OccupancyGrid: -1 unknown, 0 free .. 100 occupied.
    """

    resolution: float
    origin_x: float
    origin_y: float
    cells: np.ndarray

    def __post_init__(self):
        if not (math.isfinite(self.resolution) and self.resolution > 0.0):
            raise ValueError(f"occupancy grid: resolution must be > 0 m, got {self.resolution!r}")
        if not (math.isfinite(self.origin_x) and math.isfinite(self.origin_y)):
            raise ValueError(f"occupancy grid: origin must be finite, got ({self.origin_x!r}, {self.origin_y!r})")
        cells = np.asarray(self.cells)
        if cells.ndim != 2 or cells.size == 0 or not np.issubdtype(cells.dtype, np.integer):
            raise ValueError(f"occupancy grid: cells must be a non-empty 2D integer array, "
                             f"got {cells.dtype} of shape {cells.shape}")
        if cells.min() < UNKNOWN or cells.max() > 100:
            raise ValueError(f"occupancy grid: cells must be -1 (unknown) or 0..100, got "
                             f"{cells.min()}..{cells.max()}")
        cells = cells.astype(np.int8)          # a copy: the caller's array stays the caller's
        cells.setflags(write=False)
        object.__setattr__(self, "cells", cells)

    @property
    def width(self) -> int:
        """Cells along x."""
        return self.cells.shape[1]

    @property
    def height(self) -> int:
        """Cells along y."""
        return self.cells.shape[0]

    def cell_of(self, x: float, y: float) -> Optional[Tuple[int, int]]:
        """(row, col) of the cell holding the map point (x, y) (m), None outside the grid."""
        col = math.floor((x - self.origin_x) / self.resolution)
        row = math.floor((y - self.origin_y) / self.resolution)
        if 0 <= row < self.height and 0 <= col < self.width:
            return row, col
        return None

    @staticmethod
    def from_message_fields(resolution: float, origin_x: float, origin_y: float, origin_yaw: float,
                            width: int, height: int, data: Sequence[int]) -> "OccupancyGrid":
        """The grid of a nav_msgs/OccupancyGrid: ``info.resolution``, the origin's x, y (m) and
        yaw (rad, must be 0: a turned map is refused), ``info.width``, ``info.height`` and
        ``data`` (row-major, row 0 the lowest y). ValueError when they do not fit together."""
        if not abs(origin_yaw) <= YAW_TOLERANCE:
            raise ValueError(f"occupancy grid: origin yaw must be 0 (an axis-parallel map), got {origin_yaw!r} rad")
        if width <= 0 or height <= 0 or len(data) != width * height:
            raise ValueError(f"occupancy grid: data has {len(data)} cells, width x height is "
                             f"{width} x {height}")
        cells = np.asarray(data, dtype=np.int16).reshape(height, width)   # int16: no wrap-around
        return OccupancyGrid(float(resolution), float(origin_x), float(origin_y), cells)


def load_map_yaml(path: str) -> OccupancyGrid:
    """The map of a map_server yaml file and its binary pgm (P5), as map_server publishes it.

    The yaml's ``image`` (relative to the yaml's folder), ``resolution``, ``origin`` [x, y, yaw]
    (yaw must be 0), ``negate``, ``occupied_thresh``, ``free_thresh`` and ``mode`` (trinary, the
    default, or scale) are read. A pixel's occupancy is (255 - value) / 255 (value / 255 with
    negate): above occupied_thresh 100, below free_thresh 0, else -1 (trinary) or scaled in
    1..99. Image row 0 is the top: it becomes the grid's highest row. ConfigError naming the
    file and the field for anything wrong.
    """
    import yaml  # PyYAML ships with ROS; imported here so the module loads without it
    with open(path) as f:
        data = yaml.safe_load(f)
    if not isinstance(data, Mapping):
        raise ConfigError(path, "must be a map_server yaml mapping (image, resolution, origin, ...)")
    prefix = f"{path}:"
    image = read_string(data, "image", prefix=prefix)
    resolution = read_number(data, "resolution", prefix=prefix, minimum=0.0, strict_minimum=True)
    origin = read_pose2d(data.get("origin"), prefix + "origin")
    if not abs(origin.yaw) <= YAW_TOLERANCE:
        raise ConfigError(prefix + "origin", f"yaw must be 0 (an axis-parallel map), got {origin.yaw!r}")
    negate = read_choice(data, "negate", (0, 1), 0, prefix=prefix)
    occupied_thresh = read_number(data, "occupied_thresh", prefix=prefix, minimum=0.0, maximum=1.0)
    free_thresh = read_number(data, "free_thresh", prefix=prefix, minimum=0.0, maximum=occupied_thresh)
    mode = read_choice(data, "mode", ("trinary", "scale"), "trinary", prefix=prefix)
    image_path = image if os.path.isabs(image) else os.path.join(os.path.dirname(path), image)
    pixels = _read_pgm(image_path, prefix + "image").astype(np.float64)
    occupancy = pixels / 255.0 if negate else (255.0 - pixels) / 255.0
    if mode == "trinary":
        cells = np.full(pixels.shape, UNKNOWN, np.int16)
    else:
        ratio = (occupancy - free_thresh) / max(occupied_thresh - free_thresh, 1e-12)
        cells = np.clip(1 + np.floor(98 * ratio), 1, 99).astype(np.int16)   # map_server's int8 cast
    cells[occupancy > occupied_thresh] = 100
    cells[occupancy < free_thresh] = 0
    return OccupancyGrid(resolution, origin.x, origin.y, cells[::-1])


def _read_pgm(path: str, name: str) -> np.ndarray:
    """A binary (P5) pgm's pixels, rows from the top, scaled to 0..255."""
    with open(path, "rb") as f:
        raw = f.read()
    fields: List[bytes] = []
    pos = 0
    while len(fields) < 4 and pos < len(raw):
        if raw[pos:pos + 1].isspace():
            pos += 1
        elif raw[pos:pos + 1] == b"#":                   # a comment to the end of its line
            end = raw.find(b"\n", pos)
            pos = len(raw) if end < 0 else end + 1
        else:
            end = pos
            while end < len(raw) and not raw[end:end + 1].isspace():
                end += 1
            fields.append(raw[pos:end])
            pos = end
    if len(fields) < 4 or fields[0] != b"P5" or not all(f.isdigit() for f in fields[1:]):
        raise ConfigError(name, f"{path} is not a binary pgm (P5 width height maxval)")
    width, height, maxval = (int(f) for f in fields[1:])
    dtype = np.dtype(np.uint8) if maxval < 256 else np.dtype(">u2")
    data = raw[pos + 1:]                                              # one whitespace, then data
    pixels = np.frombuffer(data[:len(data) // dtype.itemsize * dtype.itemsize], dtype)
    if width == 0 or height == 0 or not 0 < maxval < 65536 or pixels.size < width * height:
        raise ConfigError(name, f"{path}: {pixels.size} pixels for {width} x {height} "
                          f"(maxval {maxval})")
    pixels = pixels[:width * height].reshape(height, width)
    return pixels if maxval == 255 else np.round(pixels * (255.0 / maxval))


# -- distances -------------------------------------------------------------------------------------
def _point(xy: Sequence[float], name: str) -> Tuple[float, float]:
    try:
        x, y = (float(v) for v in xy)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be (x, y) in m, got {xy!r}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError(f"{name} must be finite, got {xy!r}")
    return x, y


def straight_distances(start_xy: Sequence[float], goals_xy: Sequence[Sequence[float]]) -> List[float]:
    """Straight-line distance (m) from ``start_xy`` to each of ``goals_xy`` (m, map): the
    distances when no map is loaded. ValueError for a non-finite point."""
    x, y = _point(start_xy, "start_xy")
    return [math.hypot(gx - x, gy - y) for gx, gy in (_point(g, "goals_xy[]") for g in goals_xy)]


def path_lengths(grid: OccupancyGrid, start_xy: Sequence[float], goals_xy: Sequence[Sequence[float]],
                 robot_radius: float, occupied_threshold: int = 65, unknown_free: bool = False,
                 planning_resolution: float = 0.10) -> List[float]:
    """The length (m) of the shortest path on ``grid`` for a round robot of ``robot_radius`` (m)
    from ``start_xy`` to each of ``goals_xy`` (m, map); math.inf where there is none.

    Cells of ``occupied_threshold`` or more are obstacles; every cell whose centre is within
    ``robot_radius`` of an obstacle cell's centre is blocked (the inflation); unknown cells are
    blocked, not inflated, unless ``unknown_free``. The search runs on cells of
    ``planning_resolution`` (m; rounded down to a multiple of the map's resolution, at least one):
    a coarse cell is blocked if any of its cells is. It moves 8-connected (diagonally only where both side cells
    are open) between cell centres, so a length is up to 8 % longer than the straight line in
    open space, and off by up to a planning cell where the points lie in their cells.

    A start in a blocked cell (a robot docked at a station stands within its radius of it) may
    leave through blocked cells that are not obstacle or unknown cells and whose centres lie
    within 2 * ``robot_radius`` of the start; its own cell is always open. A goal in a blocked
    cell (outside that escape), off the grid, or walled off is inf; a start off the grid makes
    every length inf. ValueError for a non-finite point or a bad radius or resolution.

    The search stops when every goal is settled; in the worst case (a goal walled off) it visits
    every open cell: about 1-2 s for a 2000 x 2000 map at 0.05 m (1000 x 1000 planning cells).
    """
    start = _point(start_xy, "start_xy")
    goals = [_point(g, "goals_xy[]") for g in goals_xy]
    if not (math.isfinite(robot_radius) and robot_radius >= 0.0):
        raise ValueError(f"robot_radius must be >= 0 m, got {robot_radius!r}")
    if not (math.isfinite(planning_resolution) and planning_resolution > 0.0):
        raise ValueError(f"planning_resolution must be > 0 m, got {planning_resolution!r}")
    if not 1 <= occupied_threshold <= 100:
        raise ValueError(f"occupied_threshold must be in [1, 100], got {occupied_threshold!r}")
    lengths = [math.inf] * len(goals)
    if grid.cell_of(*start) is None:
        return lengths
    k = max(1, int(math.floor(planning_resolution / grid.resolution + 1e-9)))
    blocked, hard = _planning_masks(grid, robot_radius, occupied_threshold, unknown_free, k)
    step = k * grid.resolution

    def coarse_cell(x: float, y: float) -> Optional[Tuple[int, int]]:
        fine = grid.cell_of(x, y)
        return None if fine is None else (fine[0] // k, fine[1] // k)

    start_cell = coarse_cell(*start)
    passable = ~blocked
    if not passable[start_cell]:
        rows, cols = np.indices(passable.shape)
        cx = grid.origin_x + (cols + 0.5) * step
        cy = grid.origin_y + (rows + 0.5) * step
        near = np.hypot(cx - start[0], cy - start[1]) < 2.0 * robot_radius
        passable |= near & ~hard
        passable[start_cell] = True
    targets: Dict[Tuple[int, int], List[int]] = {}
    for i, goal in enumerate(goals):
        cell = coarse_cell(*goal)
        if cell is not None and passable[cell]:
            targets.setdefault(cell, []).append(i)
    for cell, length in _grid_distances(passable, start_cell, list(targets)).items():
        for i in targets[cell]:
            lengths[i] = length * step
    return lengths


@functools.lru_cache(maxsize=4)
def _planning_masks(grid: OccupancyGrid, robot_radius: float, occupied_threshold: int, unknown_free: bool,
                    k: int) -> Tuple[np.ndarray, np.ndarray]:
    """(blocked, hard) planning cells of ``grid``: computed once per grid and robot (a grid is
    immutable and hashed by identity), not at every request. Read-only arrays."""
    cells = grid.cells
    obstacle = cells >= occupied_threshold
    hard = obstacle if unknown_free else obstacle | (cells == UNKNOWN)
    blocked = hard | _inflate(obstacle, robot_radius / grid.resolution)
    blocked, hard = _coarsen(blocked, k), _coarsen(hard, k)
    blocked.flags.writeable = False
    hard.flags.writeable = False
    return blocked, hard


def _inflate(obstacle: np.ndarray, radius_cells: float) -> np.ndarray:
    """Cells whose centres lie within ``radius_cells`` of an obstacle cell's centre (Euclidean)."""
    import cv2  # only here: the rest of the site core needs no OpenCV
    distance = cv2.distanceTransform((~obstacle).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    return obstacle | (distance <= radius_cells + 1e-6)


def _coarsen(mask: np.ndarray, k: int) -> np.ndarray:
    """``mask`` in k x k blocks: a block is True if any cell is; the partial blocks at the top and
    right edge are padded with True (off the map)."""
    if k == 1:
        return mask
    h, w = mask.shape
    padded = np.ones((-(-h // k) * k, -(-w // k) * k), bool)
    padded[:h, :w] = mask
    return padded.reshape(padded.shape[0] // k, k, padded.shape[1] // k, k).any(axis=(1, 3))


def _grid_distances(passable: np.ndarray, start: Tuple[int, int],
                    targets: List[Tuple[int, int]]) -> Dict[Tuple[int, int], float]:
    """Dijkstra (heapq) from ``start`` over the passable cells, 8-connected (unit and sqrt(2)
    steps, no corner cutting), until every target is settled: target -> distance (cells) for
    those reached."""
    if not targets:
        return {}
    h, w = passable.shape
    stride = w + 2                       # a closed border: no move leaves the grid
    open_ = np.zeros((h + 2, stride), bool)
    open_[1:-1, 1:-1] = passable
    inner = (slice(1, -1), slice(1, -1))

    def side(dr: int, dc: int) -> np.ndarray:
        return open_[1 + dr:h + 1 + dr, 1 + dc:w + 1 + dc]

    north, south, east, west = side(1, 0), side(-1, 0), side(0, 1), side(0, -1)
    moves = ((east, 1, 1.0), (west, -1, 1.0), (north, stride, 1.0), (south, -stride, 1.0),
             (side(1, 1) & north & east, stride + 1, SQRT2),
             (side(1, -1) & north & west, stride - 1, SQRT2),
             (side(-1, 1) & south & east, -stride + 1, SQRT2),
             (side(-1, -1) & south & west, -stride - 1, SQRT2))
    # Per cell a bit mask of its allowed moves, and per mask value the list of (offset, cost).
    allowed = np.zeros((h + 2, stride), np.uint8)
    for bit, (ok, _, _) in enumerate(moves):
        allowed[inner] |= (ok & passable).astype(np.uint8) << bit
    steps = [[(off, cost) for bit, (_, off, cost) in enumerate(moves) if mask >> bit & 1]
             for mask in range(256)]
    allowed_moves = allowed.ravel().tolist()

    def index(cell: Tuple[int, int]) -> int:
        return (cell[0] + 1) * stride + cell[1] + 1

    dist = [math.inf] * allowed.size
    source = index(start)
    dist[source] = 0.0
    remaining = {index(t) for t in targets}
    heap = [(0.0, source)]
    pop, push = heapq.heappop, heapq.heappush
    while heap:
        d, i = pop(heap)
        if d > dist[i]:
            continue                      # a stale entry: i was settled shorter
        if i in remaining:
            remaining.discard(i)
            if not remaining:
                break
        for off, cost in steps[allowed_moves[i]]:
            j = i + off
            nd = d + cost
            if nd < dist[j]:
                dist[j] = nd
                push(heap, (nd, j))
    return {t: dist[index(t)] for t in targets if index(t) not in remaining}
