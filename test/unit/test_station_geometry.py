"""One source for a station's body: the simulator's blocking face, the simulated lidar's box, the
rendered box and wall and lidarSafety's mask all read the Station."""
import dataclasses
import math

import numpy as np
import pytest

from leela_docking.core.geometry import Pose2D, Transform3D
from leela_docking.safety.zones import StationBox, in_stations, station_pose_3d
from leela_docking.sim.lidar import LidarParams, LidarWorld, cast
from leela_docking.sim.world import WorldParams, block_at_face
from leela_docking.core.station import Station, StationMarker

RCX = 0.18
# Odd numbers on purpose: a consumer with a constant of its own fails here.
STATION = Station(name="odd", pose=Pose2D(0.7, -0.3, 0.4),
                  markers=(StationMarker(3, 0.10, 0.17), StationMarker(4, 0.0, 0.17),
                           StationMarker(5, -0.10, 0.17)),
                  centre_marker_id=4, marker_size=0.05, approach_distance=0.8, target_distance=0.45,
                  face_width=0.52, depth=0.13, height=0.27, wall_gap=0.31)


def in_station(x, y):
    """A map point given in the station frame."""
    return STATION.pose.transform_point(x, y)


def test_the_simulator_blocks_across_the_stations_face_width():
    params = WorldParams(robot_connector_x=RCX)
    half = STATION.face_width / 2.0
    for lateral, blocked in ((half - 0.005, True), (half + 0.005, False), (-half + 0.005, True)):
        robot = [STATION.pose.compose(Pose2D(x + RCX, lateral, math.pi)) for x in (0.01, -0.03)]
        assert block_at_face(STATION, robot[0], robot[1], params)[1] == blocked, lateral


def test_the_simulated_lidar_sees_the_stations_box():
    world = LidarWorld.from_params(LidarParams(), [STATION])
    box = world.segments[4:]                       # after the room's 4 walls
    assert len(box) == 4
    # Rays along the station's x axis from in front: the face at x = 0; from behind: the rear at
    # -depth; along y from the side: the side at face_width / 2.
    origin = in_station(0.5, 0.0)
    assert cast(origin, np.array([STATION.pose.yaw + math.pi]), box)[0][0] == pytest.approx(0.5)
    origin = in_station(-0.6, 0.0)
    assert cast(origin, np.array([STATION.pose.yaw]), box)[0][0] == pytest.approx(0.6 - STATION.depth)
    origin = in_station(-0.05, 1.0)
    assert cast(origin, np.array([STATION.pose.yaw - math.pi / 2]), box)[0][0] == \
        pytest.approx(1.0 - STATION.face_width / 2.0)
    # A bare pose still gets a box (Station's default size), as before stations had bodies.
    assert len(LidarWorld.from_params(LidarParams(), [STATION.pose]).segments) == 8


def test_lidar_safetys_mask_is_the_stations_body():
    box = StationBox(*STATION.body())
    assert box == (-STATION.depth, 0.0, -STATION.face_width / 2.0, STATION.face_width / 2.0)
    lidar_T_station = Transform3D.identity().compose(station_pose_3d(0.0, 0.0, 0.0))
    points = np.array([[-0.10, 0.25, 0.0], [-0.14, 0.0, 0.0], [0.0, 0.27, 0.0]])
    assert list(in_stations(points, [(box, lidar_T_station)], 0.0)) == [True, False, False]


def test_the_renderer_draws_the_stations_box_and_its_wall():
    cv2 = pytest.importorskip("cv2")
    del cv2
    from leela_docking.camera.model import CameraModel
    from leela_docking.sim.render.params import RenderParams
    from leela_docking.sim.render.renderer import CameraRenderer
    from leela_docking.sim.render.textures import FaceTexture
    face = FaceTexture(STATION, RenderParams(), lambda pts: np.ones(len(pts)))
    assert (face.y_left, face.y_right) == pytest.approx((-0.26, 0.26))
    assert (face.z_bottom, face.z_top) == pytest.approx((0.0, 0.27))
    renderer = CameraRenderer(CameraModel.from_fov(320, 180, 60.0), [STATION])
    assert renderer.background.wall_poses == [STATION.wall_pose()]
    assert STATION.wall_pose() == pytest.approx(STATION.pose.compose(Pose2D(-0.31, 0.0, 0.0)))
    free = dataclasses.replace(STATION, wall_gap=None)
    assert CameraRenderer(CameraModel.from_fov(320, 180, 60.0), [free]).background.wall_poses == []


def test_a_free_standing_station_has_nothing_behind_it_in_the_render():
    pytest.importorskip("cv2")
    from leela_docking.camera.model import CameraModel
    from leela_docking.sim.render.params import RenderParams
    from leela_docking.sim.render.renderer import CameraRenderer
    clean = RenderParams(noise_sigma=0.0, shot_noise=0.0, vignetting=0.0, light_gradient_x=0.0,
                         light_gradient_y=0.0, light_gradient_z=0.0, exposure_time=0.0)
    info = CameraModel.from_fov(320, 180, 60.0)
    # A camera 1 m in front of the face at the markers' height, looking at them.
    c, s = math.cos(STATION.pose.yaw + math.pi), math.sin(STATION.pose.yaw + math.pi)
    base_r_optical = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    x, y = in_station(1.0, 0.0)
    camera = Transform3D(np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]) @ base_r_optical,
                         np.array([x, y, 0.17]))
    above = (slice(0, 40), slice(140, 180))          # above the box, at the image centre
    backed = CameraRenderer(info, [STATION], clean).render(camera)[above].astype(float)
    free = CameraRenderer(info, [dataclasses.replace(STATION, wall_gap=None)], clean).render(camera)[above]
    free = free.reshape(-1, 3).astype(float)
    assert np.ptp(free, axis=0).max() <= 1.0         # nothing there: the far room colour, flat
    assert np.abs(backed.reshape(-1, 3) - free).mean() > 10.0      # the wall, painted


@pytest.mark.parametrize("module, cls, moved, names", [
    ("leela_docking.sim.world", "WorldParams", "WORLD_MOVED", ["face_width"]),
    ("leela_docking.sim.lidar", "LidarParams", "LIDAR_MOVED", ["station_width", "station_depth"]),
    ("leela_docking.sim.render.params", "RenderParams", "RENDER_MOVED", ["face_width", "face_height", "station_depth"]),
])
def test_the_former_size_parameters_are_refused_naming_the_stations_file(module, cls, moved, names):
    import importlib
    from leela_docking.core.config import dataclass_from_params
    from leela_docking.core.errors import ConfigError
    if module.startswith("leela_docking.sim.render"):
        pytest.importorskip("cv2")
    m = importlib.import_module(module)
    for name in names:
        with pytest.raises(ConfigError, match=f"ns/{name}': is no longer a parameter: .*config/stations.yaml"):
            dataclass_from_params(getattr(m, cls), {name: 0.4}, "ns/", moved=getattr(m, moved))
