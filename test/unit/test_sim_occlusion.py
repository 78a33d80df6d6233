"""Bodies that hide markers from the simulated cameras (leela_docking.sim.occlusion) and the fake
detector (fake_marker.observe_markers) and lockstep world that use them: another station's
body, a robot, a person; beside and above a body the markers stay in view, and a station's own
body never hides its markers."""
import math
import os

import numpy as np
import pytest

from leela_docking.core.geometry import Pose2D, Transform3D
from leela_docking.sim.fake_marker import CameraParams, map_T_marker, observe_markers
from leela_docking.sim.fleet import body_at
from leela_docking.sim.lidar import box_segments
from leela_docking.sim.occlusion import (Occluders, PrismSet, box_prism, cylinder_prism, in_front,
                                         paint_order, person_prisms, robot_prism, scene_of, segment_prisms,
                                         station_prism)
from leela_docking.core.station import StationDatabase

CONFIG = os.path.join(os.path.dirname(__file__), "..", "..", "config")
STATIONS = StationDatabase.from_yaml_file(os.path.join(CONFIG, "stations.yaml"))
ONE = STATIONS.get("room301")
MIDDLE = STATIONS.get("room301_middle")
EXACT = CameraParams(dropout=0.0, position_noise_along=0.0, position_noise_lateral=0.0,
                     rotation_noise_deg=0.0, rotation_noise_deg_per_m=0.0)
# base_link -> camera_optical_frame as in config/leela.urdf: x=0.15, z=0.17, then optical axes.
BASE_R_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
FOOTPRINT = (-0.18, 0.18, -0.14, 0.14)     # config/leela.urdf's base_link box
ROBOT_HEIGHT = 0.19


def camera_of_robot(pose: Pose2D) -> Transform3D:
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    map_T_base = Transform3D(np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]), np.array([pose.x, pose.y, 0.0]))
    return map_T_base.compose(Transform3D(BASE_R_OPTICAL, np.array([0.15, 0.0, 0.17])))


def facing(station, distance, lateral=0.0) -> Pose2D:
    """The robot ``distance`` m out on ``station``'s normal and ``lateral`` m to its side, turned
    to the station's centre marker."""
    p = station.pose.compose(Pose2D(distance, lateral, 0.0))
    return Pose2D(p.x, p.y, math.atan2(station.pose.y - p.y, station.pose.x - p.x))


def seen(pose, stations=STATIONS.stations, occluders=None, params=EXACT):
    return sorted(o.marker_id for o in observe_markers(stations, camera_of_robot(pose), params,
                                                       occluders=occluders))


def test_a_robot_2_m_in_front_of_room301_sees_none_of_its_markers_behind_room301_middle():
    pose = ONE.pose.compose(Pose2D(2.0, 0.0, math.pi))
    # room301_middle's body stands between: no marker of room301, although it is in range and
    # in view (room301 alone: all three).
    assert not set(seen(pose)) & set(ONE.marker_ids)
    assert seen(pose, (ONE,)) == sorted(ONE.marker_ids)
    # Farther back, behind room301_middle's face: its own markers in view, room301's still hidden.
    farther = ONE.pose.compose(Pose2D(2.3, 0.05, math.pi))
    assert seen(farther) == [4, 5]
    assert seen(farther, (ONE,)) == sorted(ONE.marker_ids)


def test_the_markers_are_seen_where_the_line_of_sight_passes_beside_the_body():
    beside = facing(ONE, 2.3, -0.3)
    assert seen(beside) == sorted(ONE.marker_ids)
    # and from the approach points, each station's own three
    for station in STATIONS:
        assert set(station.marker_ids) <= set(seen(station.approach_pose()))


def test_a_low_body_hides_nothing_above_it_a_taller_one_does():
    pose = ONE.approach_pose()
    low = [box_prism(ONE.pose, 0.3, 0.5, -0.3, 0.3, 0.0, 0.10)]     # the markers' corners are at 0.145 m and up
    assert seen(pose, (ONE,), low) == sorted(ONE.marker_ids)
    tall = [low[0]._replace(z_max=0.30)]
    assert seen(pose, (ONE,), tall) == []
    # Hanging above the line of sight (a table top from 0.25 m up): nothing hidden either.
    table = [low[0]._replace(z_min=0.25, z_max=0.75)]
    assert seen(pose, (ONE,), table) == sorted(ONE.marker_ids)


@pytest.mark.parametrize("offset", [0.0, 0.03])
def test_a_station_never_hides_its_own_markers(offset):
    """From everywhere in front (also with contact plates standing out of the face, so that the
    body reaches in front of the markers), a station's own body hides none of its markers."""
    station = ONE.__class__(**dict(ONE.__dict__, connector_offset=offset))
    rng = np.random.default_rng(3)
    own = scene_of((station,))
    corners = np.array([map_T_marker(station, m).apply(c)
                        for m in station.markers
                        for c in ((0.025, 0.025, 0.0), (-0.025, 0.025, 0.0), (0.025, -0.025, 0.0), (-0.025, -0.025, 0.0))])
    for _ in range(200):
        pose = facing(station, rng.uniform(0.2, 2.0), rng.uniform(-1.0, 1.0))
        origin = camera_of_robot(pose).translation
        assert not own.blocked(origin, corners, station.name).any()
    assert seen(station.approach_pose(), (station,)) == sorted(station.marker_ids)
    if offset > 0:
        # Not by the tolerance: the plates' part of the body lies in front of the markers.
        assert own.blocked(camera_of_robot(station.approach_pose()).translation, corners).all()


def test_a_person_crossing_hides_the_markers_and_beside_the_line_of_sight_does_not():
    pose = ONE.approach_pose()                             # 0.8 m out, facing the station
    walking_across = ONE.pose.compose(Pose2D(0.4, 0.0, math.pi / 2))
    person = person_prisms(walking_across)
    assert len(person) == 3 and max(p.z_max for p in person) == pytest.approx(1.7)
    assert seen(pose, occluders=person) == []
    assert seen(pose, occluders=person_prisms(ONE.pose.compose(Pose2D(0.4, 0.5, math.pi / 2)))) == \
        sorted(ONE.marker_ids)
    # A post (3 cm in radius) in front of the centre marker only.
    leg = [cylinder_prism(*ONE.pose.transform_point(0.2, 0.0), 0.03, 0.85)]
    assert seen(pose, occluders=leg) == [0, 2]


def test_another_robot_hides_the_markers_behind_it():
    pose = ONE.approach_pose()
    other = body_at(ONE.pose.compose(Pose2D(0.45, 0.0, 0.3)), FOOTPRINT)
    assert seen(pose, occluders=[robot_prism(other, ROBOT_HEIGHT)]) == []
    aside = body_at(ONE.pose.compose(Pose2D(0.45, 0.6, 0.3)), FOOTPRINT)
    assert seen(pose, occluders=[robot_prism(aside, ROBOT_HEIGHT)]) == sorted(ONE.marker_ids)


def test_with_the_centre_only_one_centre_decides():
    centre_only = CameraParams(**dict(EXACT.__dict__, require_all_corners=False))
    pose = ONE.approach_pose()
    # A thin post in front of marker 1's corner but clear of its centre.
    post = [cylinder_prism(*ONE.pose.transform_point(0.3, 0.0135), 0.004, 0.5)]
    assert seen(pose, occluders=post) == [0, 2]
    assert seen(pose, occluders=post, params=centre_only) == [0, 1, 2]


def test_occluders_groups_and_their_version():
    occ = Occluders()
    v = occ.version
    occ.set("person", person_prisms(Pose2D(0.3, -0.69, 1.5)))
    occ.set("robot/b", [robot_prism(body_at(Pose2D(1.0, 0.5, 0.0), FOOTPRINT), ROBOT_HEIGHT)])
    assert occ.names == ("person", "robot/b") and len(occ.prisms()) == 4 and occ.version > v
    scene = scene_of(STATIONS.stations, occ)
    assert scene is scene_of(STATIONS.stations, occ)                 # cached while unchanged
    assert len(scene) == 6
    assert occ.remove("person") and not occ.remove("person")
    assert len(scene_of(STATIONS.stations, occ)) == 3
    occ.clear()
    assert occ.prisms() == ()


def test_blocked_agrees_with_sampling_the_segment():
    rng = np.random.default_rng(7)
    prisms = [box_prism(Pose2D(0.0, 0.0, 0.4), -0.2, 0.2, -0.1, 0.1, 0.0, 0.3),
              cylinder_prism(1.0, 0.5, 0.15, 1.0, 0.2),
              robot_prism(body_at(Pose2D(-0.8, 0.7, 2.0), FOOTPRINT), ROBOT_HEIGHT, 0.02)]
    scene = PrismSet(prisms)

    def inside(p, q):
        x, y, z = q
        if not p.z_min < z < p.z_max:
            return False
        poly = p.polygon
        for a, b in zip(poly, np.roll(poly, -1, axis=0)):
            if (b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0]) <= 0.0:
                return False
        return True
    origins = rng.uniform([-1.5, -1.0, 0.0], [1.5, 1.5, 0.6], (60, 3))
    points = rng.uniform([-1.5, -1.0, 0.0], [1.5, 1.5, 0.6], (60, 3))
    t = np.linspace(0.0, 0.998, 800)
    disagree = 0
    for o, p in zip(origins, points):
        expected = any(inside(pr, o + s * (p - o)) for pr in prisms for s in t)
        disagree += bool(scene.blocked(o, p[None])[0]) != expected
    assert disagree <= 1                 # a segment grazing a body within the sampling step


def test_segment_prisms_make_a_lidar_obstacle_a_wall_with_a_height():
    walls = segment_prisms(box_segments(ONE.pose.compose(Pose2D(0.4, 0.0, 0.0)), 0.1, 0.3), 0.5)
    assert len(walls) == 4
    assert seen(ONE.approach_pose(), occluders=walls) == []


def test_paint_order_puts_what_hides_another_after_it():
    a = station_prism(ONE).polygon
    b = station_prism(MIDDLE).polygon
    behind_middle = (2.2, -0.5)
    assert in_front(behind_middle, b, a) is True and in_front(behind_middle, a, b) is False
    assert paint_order(behind_middle, [b, a], [0.6, 2.3]) == [1, 0]        # room301 first, whatever the distances
    between = (0.8, -0.6)                         # between the two: neither can hide the other
    assert in_front(between, a, b) is None
    assert paint_order(between, [a, b], [0.9, 0.9]) in ([0, 1], [1, 0])
    assert paint_order(between, [a, b], [0.5, 0.9]) == [1, 0]            # then by distance, far first


def test_the_lockstep_worlds_obstacles_reach_its_camera():
    """The person crossing in the lockstep world (faults) is in the lidar's world and, with its
    height, in the camera's: it hides the markers while it stands in the line of sight, and it
    leaves both worlds when it has crossed."""
    from leela_docking.sim.lockstep import pose3d
    from leela_docking.verification import runner, suites
    config = suites.draw_runs(suites.load_suite("faults", STATIONS), 1, STATIONS)[0]
    world, station, _ = runner.build_world(config)
    camera = world.camera
    assert camera.occluders is world.occluders
    camera.params = EXACT
    world.sim.teleport(station.approach_pose())

    def markers():
        map_T_camera = pose3d(world.sim.truth).compose(world.true_base_T_camera)
        return sorted(i for i, _ in camera.observe(map_T_camera, None, 0.0, world.now))
    assert markers() == sorted(station.marker_ids)
    world._start_crossing()
    world.tick()
    assert world.occluders.names == ("person",) and "person" in world.sim.lidar_world.dynamic
    some = none = 0
    while world._crossing is not None:              # 4 s at 0.5 m/s, 50 ticks a second
        now = markers()
        some += now != sorted(station.marker_ids)
        none += now == []
        world.tick()
    assert some > 25 and none >= 3                  # the legs pass the line of sight
    assert world.occluders.names == () and "person" not in world.sim.lidar_world.dynamic
    assert markers() == sorted(station.marker_ids)


def test_a_fleet_gives_each_camera_the_other_robots_bodies():
    from leela_docking.sim.fleet import Fleet
    fleet = Fleet(STATIONS.stations, {"a": ONE.approach_pose(), "b": ONE.pose.compose(Pose2D(0.3, 0.0, 0.3))})
    bodies = fleet.camera_bodies("a")
    assert len(bodies) == 1 and bodies[0].z_max == pytest.approx(fleet.geometry.height)
    assert seen(ONE.approach_pose(), occluders=bodies) == []              # b stands in a's line of sight
    # a's own body holds a's camera and would hide everything: each camera gets the others' only.
    assert seen(ONE.approach_pose(), occluders=fleet.camera_bodies("b")) == []
    fleet.teleport("b", ONE.pose.compose(Pose2D(0.3, 0.8, 0.3)))
    assert seen(ONE.approach_pose(), occluders=fleet.camera_bodies("a")) == sorted(ONE.marker_ids)
