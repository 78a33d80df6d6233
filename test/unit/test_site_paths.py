"""Path lengths for the station manager (leela_docking.site.paths): the grid and its readers
(nav_msgs fields, map_server yaml + pgm, the repository's room301 map) and the search around
obstacles, through inflation, unknown space and the coarse planning grid."""
import math
import os

import numpy as np
import pytest

yaml = pytest.importorskip("yaml")

from leela_docking.core.errors import ConfigError  # noqa: E402
from leela_docking.core.room import FREE, OCCUPIED, UNKNOWN, load_room, occupancy_grid  # noqa: E402
from leela_docking.site.paths import (OccupancyGrid, load_map_yaml, path_lengths,  # noqa: E402
                                      straight_distances)
from leela_docking.core.station import StationDatabase  # noqa: E402

CONFIG = os.path.join(os.path.dirname(__file__), "..", "..", "config")
ROOM301_YAML = os.path.join(CONFIG, "map", "room301.yaml")


def octile(a, b):
    """Length (cells) of an 8-connected grid path of a x b cells in open space."""
    return max(a, b) + (math.sqrt(2.0) - 1.0) * min(a, b)


def open_grid(n=100, resolution=0.05):
    return OccupancyGrid(resolution, 0.0, 0.0, np.zeros((n, n), np.int8))


# -- the grid --------------------------------------------------------------------------------------
def test_message_fields_are_row_major_from_the_lowest_row():
    grid = OccupancyGrid.from_message_fields(0.5, -1.0, 2.0, 0.0, 3, 2, [0, 100, -1, 0, 0, 50])
    assert (grid.width, grid.height) == (3, 2)
    assert grid.cells.tolist() == [[0, 100, -1], [0, 0, 50]]
    assert grid.cell_of(-0.3, 2.2) == (0, 1)                     # the 100, row 0 at the lowest y
    assert grid.cells[grid.cell_of(0.4, 2.9)] == 50
    assert grid.cell_of(-1.01, 2.2) is None and grid.cell_of(0.0, 3.0) is None


@pytest.mark.parametrize("args, text", [
    ((0.05, 0.0, 0.0, 0.1, 2, 2, [0] * 4), "yaw"),
    ((0.05, 0.0, 0.0, 0.0, 2, 2, [0] * 3), "data has 3 cells"),
    ((0.05, 0.0, 0.0, 0.0, 2, 2, [0, 0, 101, 0]), "-1 \\(unknown\\) or 0..100"),
    ((0.05, 0.0, 0.0, 0.0, 2, 2, [0, 0, -2, 0]), "-1 \\(unknown\\) or 0..100"),
    ((0.0, 0.0, 0.0, 0.0, 2, 2, [0] * 4), "resolution"),
    ((0.05, math.nan, 0.0, 0.0, 2, 2, [0] * 4), "origin"),
])
def test_bad_message_fields_are_refused(args, text):
    with pytest.raises(ValueError, match=text):
        OccupancyGrid.from_message_fields(*args)


def test_the_grid_keeps_its_own_read_only_copy():
    cells = np.zeros((2, 2), np.int16)
    grid = OccupancyGrid(0.1, 0.0, 0.0, cells)
    cells[0, 0] = 100
    assert grid.cells[0, 0] == 0 and grid.cells.dtype == np.int8
    with pytest.raises(ValueError):
        grid.cells[0, 0] = 100
    with pytest.raises(ValueError, match="2D integer"):
        OccupancyGrid(0.1, 0.0, 0.0, np.zeros(4, np.int8))
    with pytest.raises(ValueError, match="2D integer"):
        OccupancyGrid(0.1, 0.0, 0.0, np.zeros((2, 2)))


def test_the_room301_map_loads_as_the_room_it_was_drawn_from():
    grid = load_map_yaml(ROOM301_YAML)
    assert (grid.width, grid.height) == (92, 92)
    assert (grid.resolution, grid.origin_x, grid.origin_y) == (0.05, -0.64, -2.80)
    stations = StationDatabase.from_yaml_file(os.path.join(CONFIG, "stations.yaml"))
    image, origin = occupancy_grid(load_room("room301"), tuple(stations))
    assert origin == pytest.approx((grid.origin_x, grid.origin_y))
    expected = np.select([image == FREE, image == OCCUPIED, image == UNKNOWN], [0, 100, -1], 7)[::-1]
    np.testing.assert_array_equal(grid.cells, expected)
    body = stations.get("room301_middle").pose.transform_point(-0.1, 0.0)
    assert grid.cells[grid.cell_of(*body)] == 100                   # the middle station's body
    assert grid.cells[grid.cell_of(3.0, 1.0)] == 0                  # in the room
    assert grid.cells[grid.cell_of(3.64, 1.0)] == 0                 # the last free cell before
    assert grid.cells[grid.cell_of(3.68, 1.0)] == 100               # the wall at x = 3.66
    assert grid.cells[grid.cell_of(3.8, 1.0)] == -1                 # behind it


def write_map(tmp_path, pixels, header_comment=True, magic=b"P5", **fields):
    pgm = tmp_path / "m.pgm"
    height, width = pixels.shape
    comment = b"# a comment\n" if header_comment else b""
    pgm.write_bytes(magic + b"\n" + comment + f"{width} {height}\n255\n".encode() + pixels.astype(np.uint8).tobytes())
    data = dict(image="m.pgm", resolution=0.1, origin=[1.0, 2.0, 0.0], negate=0,
                occupied_thresh=0.65, free_thresh=0.196)
    data.update(fields)
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


PIXELS = np.array([[0, 254, 205],        # the top row of the image
                   [254, 254, 50]])       # occupancy 205 / 255 = 0.80: occupied


def test_a_map_server_map_is_read_as_map_server_publishes_it(tmp_path):
    grid = load_map_yaml(write_map(tmp_path, PIXELS))
    assert grid.cells.tolist() == [[0, 0, 100], [100, 0, -1]]     # flipped: row 0 is the bottom
    assert (grid.resolution, grid.origin_x, grid.origin_y) == (0.1, 1.0, 2.0)
    negated = load_map_yaml(write_map(tmp_path, 255 - PIXELS, negate=1))
    np.testing.assert_array_equal(negated.cells, grid.cells)
    scaled = load_map_yaml(write_map(tmp_path, np.array([[128]]), mode="scale"))
    assert 1 <= scaled.cells[0, 0] <= 99                            # between the thresholds


@pytest.mark.parametrize("fields, magic, name", [
    (dict(origin=[1.0, 2.0, 0.5]), b"P5", "origin"),
    (dict(origin=[1.0, 2.0]), b"P5", "origin"),
    (dict(resolution=-0.1), b"P5", "resolution"),
    (dict(mode="raw"), b"P5", "mode"),
    (dict(free_thresh=0.9), b"P5", "free_thresh"),
    (dict(), b"P2", "image"),
])
def test_a_bad_map_names_the_field(tmp_path, fields, magic, name):
    with pytest.raises(ConfigError) as err:
        load_map_yaml(write_map(tmp_path, PIXELS, magic=magic, **fields))
    assert err.value.name.endswith("m.yaml:" + name)


def test_a_truncated_pgm_is_refused(tmp_path):
    path = write_map(tmp_path, PIXELS)
    pgm = tmp_path / "m.pgm"
    pgm.write_bytes(pgm.read_bytes()[:-2])
    with pytest.raises(ConfigError, match="4 pixels for 3 x 2"):
        load_map_yaml(path)


# -- path lengths ----------------------------------------------------------------------------------
def test_straight_distances():
    assert straight_distances((1.0, 1.0), [(4.0, 5.0), (1.0, 1.0)]) == [5.0, 0.0]
    with pytest.raises(ValueError, match="finite"):
        straight_distances((math.nan, 0.0), [(1.0, 1.0)])
    with pytest.raises(ValueError, match="goals_xy"):
        straight_distances((0.0, 0.0), [(1.0, math.inf)])


def test_open_space_lengths_between_cell_centres():
    grid = open_grid()
    straight, diagonal, same = path_lengths(grid, (1.02, 1.02), [(4.02, 1.02), (3.02, 3.02), (1.07, 1.0)], 0.2)
    assert straight == pytest.approx(3.0)
    assert diagonal == pytest.approx(20 * math.sqrt(2.0) * 0.1)
    assert same == 0.0
    assert path_lengths(grid, (1.0, 1.0), [], 0.2) == []


def test_a_u_shaped_obstacle_makes_the_path_longer_on_a_400_x_400_grid():
    # A cup 10 x 10 m open to +y, walls 0.1 m thick; the robot inside, the goal outside the right
    # arm (fine columns 300..301, rows up to 299): over the arm's top it goes.
    cells = np.zeros((400, 400), np.int8)
    cells[100:102, 100:302] = 100
    cells[100:300, 100:102] = 100
    cells[100:300, 300:302] = 100
    grid = OccupancyGrid(0.05, 0.0, 0.0, cells)
    start, goal = (10.0, 7.5), (16.0, 10.0)
    length, = path_lengths(grid, start, [goal], robot_radius=0.2)
    # On the 0.1 m planning cells the arm inflated by 0.2 m blocks columns 148..152 up to row
    # 151 but for its rounded top corners: start (75, 100) -> (151, 147) -> diagonally to
    # (152, 148) -> (152, 152) -> (151, 153) -> the goal (100, 160).
    known = 0.1 * (octile(76, 47) + math.sqrt(2.0) + 4 + math.sqrt(2.0) + octile(51, 7))
    assert abs(length - known) <= 0.1                              # within one planning cell
    assert length > 2.0 * math.hypot(goal[0] - start[0], goal[1] - start[1])
    # Without the inflation the path hugs the arm: shorter, still around it.
    thin, = path_lengths(grid, start, [goal], robot_radius=0.0)
    assert 2.0 * math.hypot(6.0, 2.5) < thin < length
    # The same cup closed at the top: the goal is walled off.
    closed = cells.copy()
    closed[298:300, 100:302] = 100
    assert path_lengths(OccupancyGrid(0.05, 0.0, 0.0, closed), start, [goal], 0.2) == [math.inf]


def test_unreachable_off_grid_and_blocked_goals_are_inf():
    cells = np.zeros((100, 100), np.int8)
    cells[40:60, 40] = cells[40:60, 59] = cells[40, 40:60] = cells[59, 40:60] = 100   # a closed box
    grid = OccupancyGrid(0.05, 0.0, 0.0, cells)
    inside, wall, near_wall, outside, off = path_lengths(
        grid, (0.5, 0.5), [(2.5, 2.5), (2.0, 2.5), (2.5, 1.85), (4.5, 4.5), (5.5, 1.0)], robot_radius=0.2)
    assert inside == wall == near_wall == off == math.inf
    straight = 0.1 * 40 * math.sqrt(2.0)                  # through the box
    assert straight + 0.5 < outside < 1.2 * straight            # around it
    # Start off the grid: every goal is inf.
    assert path_lengths(grid, (-0.1, 0.5), [(0.5, 0.5), (4.5, 4.5)], 0.2) == [math.inf, math.inf]
    # Closer than the radius to the box only: the same goal is reachable for a thinner robot.
    assert path_lengths(grid, (0.5, 0.5), [(2.5, 1.85)], 0.05)[0] < math.inf


def test_a_docked_robot_leaves_the_inflated_cells_in_front_of_its_station():
    cells = np.zeros((100, 100), np.int8)
    cells[:, 20:24] = 100                       # a wall (the station's body) at x 1.0 .. 1.2 m
    grid = OccupancyGrid(0.05, 0.0, 0.0, cells)
    docked = (1.35, 2.5)                        # 0.15 m from the face, robot radius 0.25 m
    away, = path_lengths(grid, docked, [(4.0, 2.5)], robot_radius=0.25)
    assert away == pytest.approx(2.65, abs=0.1)
    assert path_lengths(grid, docked, [(1.35, 4.5)], robot_radius=0.25) == [math.inf]  # goal too close


def test_the_escape_from_inflated_cells_reaches_two_radii():
    cells = np.zeros((100, 100), np.int8)
    cells[40:44, :60] = cells[52:56, :60] = 100   # a corridor y 2.2 .. 2.6 m, open at x = 3 m
    grid = OccupancyGrid(0.05, 0.0, 0.0, cells)
    # 0.4 m wide: every cell of it is within the 0.25 m radius of a wall.
    near_exit, = path_lengths(grid, (2.82, 2.42), [(4.02, 2.42)], robot_radius=0.25)
    assert near_exit == pytest.approx(1.2)                     # escapes within 0.5 m: straight out
    assert path_lengths(grid, (1.02, 2.42), [(4.02, 2.42)], robot_radius=0.25) == [math.inf]
    assert path_lengths(grid, (1.02, 2.42), [(4.02, 2.42)], robot_radius=0.1)[0] == pytest.approx(3.0)


def test_unknown_space_blocks_unless_unknown_free():
    cells = np.zeros((60, 60), np.int8)
    cells[:, 30:33] = -1
    grid = OccupancyGrid(0.05, 0.0, 0.0, cells)
    assert path_lengths(grid, (0.5, 1.5), [(2.5, 1.5)], 0.1) == [math.inf]
    free, = path_lengths(grid, (0.5, 1.5), [(2.5, 1.5)], 0.1, unknown_free=True)
    assert free == pytest.approx(2.0, abs=0.1)


def test_the_occupied_threshold():
    cells = np.zeros((60, 60), np.int8)
    cells[:, 30] = 50
    grid = OccupancyGrid(0.05, 0.0, 0.0, cells)
    assert path_lengths(grid, (0.5, 1.5), [(2.5, 1.5)], 0.1)[0] == pytest.approx(2.0, abs=0.1)
    assert path_lengths(grid, (0.5, 1.5), [(2.5, 1.5)], 0.1, occupied_threshold=50) == [math.inf]


def test_the_coarse_planning_grid_is_conservative():
    cells = np.full((60, 60), 0, np.int8)
    cells[30, :] = 100
    cells[30, 41] = 0                           # a one-cell (0.05 m) gap in a wall
    grid = OccupancyGrid(0.05, 0.0, 0.0, cells)
    fine, = path_lengths(grid, (2.05, 0.5), [(2.05, 2.5)], 0.0, planning_resolution=0.05)
    assert fine == pytest.approx(2.0, abs=0.05)
    # At 0.1 m the gap shares its planning cell with the wall: closed.
    assert path_lengths(grid, (2.05, 0.5), [(2.05, 2.5)], 0.0) == [math.inf]
    # A planning resolution finer than the map's is the map's.
    assert path_lengths(grid, (2.05, 0.5), [(2.05, 2.5)], 0.0, planning_resolution=0.01) == [fine]


def test_no_corner_cutting_through_a_diagonal_wall():
    cells = np.zeros((40, 40), np.int8)
    for i in range(40):
        cells[i, 39 - i] = 100                  # cells touching only at their corners
    grid = OccupancyGrid(0.1, 0.0, 0.0, cells)
    assert path_lengths(grid, (0.5, 0.5), [(3.5, 3.5)], 0.0) == [math.inf]
    assert path_lengths(grid, (0.5, 0.5), [(0.5, 2.5)], 0.0)[0] == pytest.approx(2.0)


def test_the_room301_docked_robot_reaches_the_other_station():
    grid = load_map_yaml(ROOM301_YAML)
    stations = StationDatabase.from_yaml_file(os.path.join(CONFIG, "stations.yaml"))
    docked = stations.get("room301").pose.compose(stations.get("room301").mating_pose(0.18))
    approach = stations.get("room301_middle").approach_pose()
    body = stations.get("room301_middle").pose.transform_point(-0.1, 0.0)
    to_approach, to_body = path_lengths(grid, (docked.x, docked.y), [(approach.x, approach.y), body], 0.2)
    straight = math.hypot(approach.x - docked.x, approach.y - docked.y)
    # The middle station's body stands on the straight line: around it (about 0.13 m longer for
    # the 0.2 m radius), at most 8 % (octile) and two cells more.
    assert straight + 0.1 < to_approach < 1.08 * (straight + 0.13) + 0.2
    assert to_body == math.inf


@pytest.mark.parametrize("kwargs, text", [
    (dict(start_xy=(math.nan, 0.0)), "start_xy"),
    (dict(goals_xy=[(0.0, math.inf)]), "goals_xy"),
    (dict(goals_xy=[(0.0,)]), "goals_xy"),
    (dict(robot_radius=-0.1), "robot_radius"),
    (dict(planning_resolution=0.0), "planning_resolution"),
    (dict(occupied_threshold=0), "occupied_threshold"),
])
def test_bad_arguments_are_value_errors(kwargs, text):
    args = dict(grid=open_grid(), start_xy=(1.0, 1.0), goals_xy=[(2.0, 2.0)], robot_radius=0.2)
    args.update(kwargs)
    with pytest.raises(ValueError, match=text):
        path_lengths(**args)
