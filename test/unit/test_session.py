"""DockingSession: input freshness, marker plausibility gates, the mux watch and health, with
time as an input (the node only feeds it)."""
import math
import os

import numpy as np
import pytest

from leela_docking.core.docking import DockingParams
from leela_docking.core.errors import ConfigError, DockingCommand, DockingError, DockingResult, DockingState
from leela_docking.core.geometry import Pose2D, Transform3D
from leela_docking.core.session import (LATE_STEP_PERIODS, DockingSession, MarkerSighting, SessionParams,
                                        read_core_params)
from leela_docking.core.station import StationDatabase

STATIONS = StationDatabase.from_yaml_file(
    os.path.join(os.path.dirname(__file__), "..", "..", "config", "stations.yaml"))
STATION = STATIONS.get("room301")
# Camera optical frame (z forward, x right, y down) 0.1 m ahead of base_link, 0.2 m up.
BASE_T_CAMERA = Transform3D(np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]),
                            np.array([0.1, 0.0, 0.2]))
APPROACH = Pose2D(0.80, 0.0, math.pi)      # station_T_base at the approach point


def pose3d(p: Pose2D) -> Transform3D:
    c, s = math.cos(p.yaw), math.sin(p.yaw)
    return Transform3D(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), np.array([p.x, p.y, 0.0]))


def detections(station_T_base: Pose2D, ids=(0, 1, 2), scale=1.0):
    """Exact detections of the station's markers from the robot at ``station_T_base``."""
    base_T_station = pose3d(station_T_base.inverse())
    out = []
    for marker_id in ids:
        camera_T_marker = BASE_T_CAMERA.inverse().compose(base_T_station).compose(
            STATION.marker(marker_id).station_T_marker())
        out.append(MarkerSighting(marker_id, BASE_T_CAMERA,
                                   Transform3D(camera_T_marker.rotation, camera_T_marker.translation * scale)))
    return out


def session(**params):
    return DockingSession(DockingParams(), SessionParams(**params), STATION, STATIONS)


def fed(now=10.0, **params):
    """A session with fresh odometry (odom = station frame), obstacle 0 and an open endstop."""
    s = session(**params)
    for k in range(int(now * 50) - 100, int(now * 50) + 1):
        s.on_odometry(k / 50.0, APPROACH)
    s.on_obstacle(now, 0)
    s.on_endstop(now, False)
    s.on_battery(now, -0.3)
    return s


def step_until_result(s, t, period, limit=60.0):
    """Step ``s`` every ``period`` s from ``t`` until a step ends the goal: (that output, its time)."""
    end = t + limit
    while t < end:
        out = s.step(t)
        if out.result is not None:
            return out, t
        t += period
    raise AssertionError(f"no result within {limit:g} s")


def test_fresh_inputs_pass_through():
    s = fed()
    i = s.inputs(10.0)
    assert (i.obstacle, i.endstop, i.charging_current, i.obstacle_note) == (0, False, -0.3, "")


def test_stale_obstacle_code_means_both_zones_blocked():
    s = fed()
    assert s.inputs(10.0 + s.params.obstacle_max_age).obstacle == 0
    i = s.inputs(10.0 + s.params.obstacle_max_age + 0.01)
    assert i.obstacle == 15 and "old" in i.obstacle_note


def test_never_received_obstacle_code_means_both_zones_blocked():
    s = session()
    i = s.inputs(1.0)
    assert i.obstacle == 15 and "no obstacle_detected" in i.obstacle_note


def test_stale_endstop_is_unknown_never_closed():
    s = fed()
    s.on_endstop(10.0, True)
    assert s.inputs(12.0).endstop is True
    assert s.inputs(10.0 + s.params.endstop_max_age + 0.01).endstop is None


def test_endstop_closed_time_restarts_after_a_break_or_a_gap():
    s = fed()
    s.on_endstop(10.0, True)
    s.on_endstop(11.0, True)
    assert s.inputs(11.5).endstop_closed_for == pytest.approx(1.5)
    s.on_endstop(11.6, False)
    s.on_endstop(11.7, True)
    assert s.inputs(12.0).endstop_closed_for == pytest.approx(0.3)
    s.on_endstop(20.0, True)        # after a gap longer than endstop_max_age
    assert s.inputs(20.5).endstop_closed_for == pytest.approx(0.5)


def test_stale_or_absent_battery_gives_no_current():
    s = fed()
    s.on_battery(10.0, 1.2, voltage=13.9)
    assert s.inputs(11.0).charging_current == 1.2 and s.inputs(11.0).battery_voltage == 13.9
    assert math.isnan(s.inputs(10.0 + s.params.battery_max_age + 0.1).charging_current)
    s.on_battery(11.0, 1.2, present=False)
    assert math.isnan(s.inputs(11.0).charging_current)


def test_bad_obstacle_code_counts_as_both_zones_and_is_counted():
    s = fed()
    assert "not 0..15" in s.on_obstacle(10.0, 255)
    assert s.inputs(10.0).obstacle == 15 and s.dropped["bad_obstacle_code"] == 1


def test_exact_detections_update_the_tracker():
    s = fed()
    assert s.on_markers(10.0, 10.0, detections(APPROACH)) == []
    pose = s.inputs(10.0).station_pose
    assert pose.x == pytest.approx(0.80, abs=1e-6) and pose.y == pytest.approx(0.0, abs=1e-6)
    assert s.tracker.markers_visible == 3


@pytest.mark.parametrize("scale, reason", [(1e9, "out_of_range"), (-1.0, "behind_camera")])
def test_implausible_marker_poses_are_dropped_and_counted(scale, reason):
    s = fed()
    problems = s.on_markers(10.0, 10.0, detections(APPROACH, ids=(1,), scale=scale))
    assert [r for r, _ in problems] == [reason]
    assert s.tracker.odom_T_station is None and s.dropped[reason] == 1


def test_a_marker_at_1e9_m_does_not_move_an_existing_estimate():
    s = fed()
    s.on_markers(10.0, 10.0, detections(APPROACH))
    before = s.tracker.odom_T_station
    s.on_markers(10.0, 10.0, detections(APPROACH, ids=(1,), scale=1e9))
    assert s.tracker.odom_T_station == before


def test_non_finite_and_unknown_id_detections_are_dropped():
    s = fed()
    nan = Transform3D(np.eye(3), np.array([np.nan, 0.0, 1.0]))
    problems = s.on_markers(10.0, 10.0, [MarkerSighting(1, BASE_T_CAMERA, nan),
                                         MarkerSighting(999, BASE_T_CAMERA, Transform3D.identity())])
    assert sorted(r for r, _ in problems) == ["not_finite", "unknown_id"]
    assert s.tracker.odom_T_station is None


@pytest.mark.parametrize("stamp, reason", [(11.0, "stamp_in_future"), (5.0, "outside_odometry")])
def test_detections_stamped_outside_the_odometry_history_are_dropped(stamp, reason):
    s = fed()
    problems = s.on_markers(10.0, stamp, detections(APPROACH))
    assert {r for r, _ in problems} == {reason} and s.tracker.odom_T_station is None


def test_mux_switched_away_while_held_ends_the_goal_with_mux_unavailable():
    s = fed()
    s.on_mux_selected("/cmd_vel_nav")
    s.start(DockingCommand.DOCK, 10.0)
    s.mux_taken("/cmd_vel_docking")
    s.on_mux_selected("/cmd_vel_docking")
    assert s.step(10.0).result is None
    s.on_mux_selected("/cmd_vel_nav")       # the mux restarted on its first input
    out = s.step(10.1)
    assert out.result == DockingResult.MUX_UNAVAILABLE and "switched to /cmd_vel_nav" in out.message
    assert out.command == (0.0, 0.0)


def test_stale_selected_message_before_the_confirmation_is_not_a_loss():
    s = fed()
    s.start(DockingCommand.DOCK, 10.0)
    s.mux_taken("/cmd_vel_docking")
    s.on_mux_selected("/cmd_vel_nav")       # the latched old value, arriving late
    assert s.step(10.0).result is None


def test_unreachable_mux_ends_the_goal_after_its_timeout():
    s = fed()
    s.start(DockingCommand.DOCK, 10.0)
    s.mux_taken("/cmd_vel_docking")
    s.mux_reachable(10.0, False)
    assert s.step(10.0 + s.params.mux_lost_timeout).result is None
    assert s.step(10.0 + s.params.mux_lost_timeout + 0.01).result == DockingResult.MUX_UNAVAILABLE


def test_health_reports_ages_drops_and_stale_inputs():
    s = fed()
    s.on_markers(10.0, 10.0, detections(APPROACH, ids=(1,), scale=1e9))
    h = s.health(10.2)
    assert h.level == 0 and h.ages["odom"] == pytest.approx(0.2) and h.dropped == {"out_of_range": 1}
    h = s.health(14.0)
    assert h.level == 1 and "obstacle_detected" in h.message and "dock_endstop" in h.message
    s.start(DockingCommand.DOCK, 14.0)
    assert s.health(14.0).level == 2 and s.health(14.0).state == DockingState.SEARCHING_STATION


def test_detections_per_second_over_the_window():
    s = fed()
    for k in range(14):
        s.on_markers(10.0 + k / 14.0, 9.0 + k / 14.0, detections(APPROACH))
    assert s.health(11.0).detections_per_second == pytest.approx(14 / s.params.rate_window)


def test_core_params_are_checked_by_name():
    with pytest.raises(ConfigError, match="'~obstacle_max_age'"):
        read_core_params({"obstacle_max_age": 0.0}, "~")
    with pytest.raises(ConfigError, match="'~tracker_smoothing'"):
        read_core_params({"tracker_smoothing": 1.5}, "~")
    with pytest.raises(ConfigError, match="'~obstacle_max_aeg'"):
        read_core_params({"obstacle_max_aeg": 1.0}, "~")


def test_endstop_must_be_fresher_while_mating():
    s = fed()
    s.machine.state = DockingState.MATING
    s.on_endstop(10.0, False)
    assert s.inputs(10.0 + s.params.endstop_max_age_mating).endstop is False
    assert s.inputs(10.0 + s.params.endstop_max_age_mating + 0.01).endstop is None


def test_connector_not_present_makes_the_endstop_unknown():
    s = fed()
    s.on_endstop(10.0, False)
    s.on_battery(10.0, math.nan, present=False)   # dock_connector: no fresh frame from the connector
    assert s.inputs(10.1).endstop is None
    s.on_battery(10.2, 0.0, present=True)
    assert s.inputs(10.3).endstop is False


def test_an_unknown_endstop_comes_with_its_reason():
    assert "no dock_endstop received yet" in session().inputs(1.0).endstop_note
    s = fed()
    assert s.inputs(10.1).endstop_note == ""
    i = s.inputs(10.0 + s.params.endstop_max_age + 0.2)
    assert i.endstop is None and i.endstop_note.startswith("dock_endstop 3.2 s old (limit 3 s)")
    s.machine.state = DockingState.MATING
    assert "(limit 0.5 s)" in s.inputs(10.0 + s.params.endstop_max_age_mating + 0.1).endstop_note
    s.on_endstop(11.0, False)
    s.on_battery(11.0, math.nan, present=False)
    i = s.inputs(11.1)
    assert i.endstop is None and "present=False" in i.endstop_note


def test_a_new_goal_starts_from_a_clean_station_estimate():
    """What the camera saw before the goal (the robot may have been carried or teleported since)
    is not used: the estimate comes back with the first detection of the goal."""
    s = fed()
    s.on_markers(10.0, 10.0, detections(APPROACH))
    assert s.inputs(10.0).station_pose is not None
    s.start(0, 10.0)
    assert s.inputs(10.0).station_pose is None and s.inputs(10.0).last_marker_seen == -math.inf
    s.on_markers(10.02, 10.0, detections(APPROACH))
    assert s.inputs(10.02).station_pose.x == pytest.approx(0.80, abs=1e-6)


def test_an_estimate_older_than_its_maximum_age_is_dropped():
    s = fed(estimate_max_age=5.0)
    s.on_markers(10.0, 10.0, detections(APPROACH))
    for k in range(1, 300):                    # odometry goes on, the camera sees nothing
        s.on_odometry(10.0 + k / 50.0, APPROACH)
    assert s.inputs(14.9).station_pose is not None
    assert s.inputs(15.1).station_pose is None and s.tracker.odom_T_station is None


def test_a_goal_names_the_station_to_dock_to():
    """A goal's station (the station manager's choice) replaces the current one from that
    goal on: its markers feed the estimate, the other station's are ignored; "" keeps it."""
    middle = STATIONS.get("room301_middle")
    s = fed()
    s.start(DockingCommand.DOCK, 10.0, "room301_middle")
    assert s.station is middle and s.machine.station is middle
    assert s.machine.mating_pose == middle.mating_pose(s.machine.params.robot_connector_x)
    s.on_markers(10.02, 10.0, detections(APPROACH))          # room301's ids 0, 1, 2: not ours now
    assert s.inputs(10.02).station_pose is None
    s.cancel()
    s.start(DockingCommand.DOCK, 11.0, "")
    assert s.station is middle
    s.cancel()
    s.start(DockingCommand.DOCK, 12.0, "room301")
    assert s.station is STATION


def test_a_goal_for_an_unknown_station_is_an_invalid_command_and_changes_nothing():
    s = fed()
    with pytest.raises(DockingError) as raised:
        s.start(DockingCommand.DOCK, 10.0, "room999")
    assert raised.value.result == DockingResult.INVALID_COMMAND
    assert "room999" in str(raised.value) and "room301_middle" in str(raised.value)
    assert s.station is STATION and not s.active


def test_the_station_changes_only_between_goals():
    s = fed()
    s.start(DockingCommand.DOCK, 10.0)
    with pytest.raises(RuntimeError):
        s.machine.set_station(STATIONS.get("room301_middle"))


# -- fail-safe, part 2 ---------------------------------------------------------------

def test_a_clock_step_back_makes_every_input_stale_until_it_arrives_again():
    """Wall clock set back 20 s (NTP): an old arrival time must not count as fresh for 20 s."""
    s = fed()
    s.on_markers(10.0, 10.0, detections(APPROACH))
    s.start(DockingCommand.DOCK, 10.0)
    s.on_markers(10.0, 10.0, detections(APPROACH))
    assert s.step(10.0).state == DockingState.DOCKING_STATION
    out = s.step(-10.0)                       # lidarSafety dead since: obstacle_detected never again
    assert s.clock_steps == 1 and "stepped back 20.000 s" in s.last_clock_step
    i = s.inputs(-10.0)
    assert i.obstacle == 15 and i.endstop is None and math.isnan(i.charging_current)
    assert i.last_marker_seen == -math.inf and i.odom_pose is None
    assert out.command == (0.0, 0.0) and out.result is None   # stands still, waits for odometry
    # A fresh input counts again once it arrives.
    s.on_obstacle(-9.9, 0)
    s.on_odometry(-9.9, APPROACH)
    assert s.inputs(-9.9).obstacle == 0 and s.inputs(-9.9).odom_pose == APPROACH
    # Odometry that never comes back ends the goal after odometry_timeout.
    s2 = fed()
    s2.start(DockingCommand.DOCK, 10.0)
    s2.step(10.0)
    out, t = step_until_result(s2, -10.0, 0.1)
    assert out.result == DockingResult.ODOMETRY_LOST and t - (-10.0) <= 1.0 + 0.15


def test_a_stalled_process_waking_before_its_odometry_is_not_a_lost_odometry():
    """The process stood still 1.4 s (a loaded machine; 0.35 s of wall time at real-time factor
    4) and its timer woke before its odometry thread: the gap is not odometry's silence."""
    s = fed()
    s.start(DockingCommand.DOCK, 10.0)
    s.step(10.0)
    s.step(10.1)
    out = s.step(11.5)                         # odometry last at 10.0: 1.5 s old
    assert out.result is None and s.late_steps == 1
    s.on_odometry(11.5, APPROACH)
    assert s.step(11.6).result is None and s.late_steps == 1


def test_a_goal_sent_before_any_odometry_stands_still_and_waits_for_it():
    """A goal sent as the graph comes up (the core not yet connected to /odom) waits, standing
    still, up to odometry_wait; odometry arriving within it lets the goal go on."""
    s = session()
    s.on_obstacle(0.9, 0)
    s.on_endstop(0.9, False)
    s.start(DockingCommand.DOCK, 1.0)
    out = s.step(1.0)
    assert out.result is None and out.command == (0.0, 0.0) and "no odometry received yet" in out.notice
    out = s.step(1.0 + s.machine.params.odometry_wait - 0.1)
    assert out.result is None and out.command == (0.0, 0.0)
    now = 1.0 + s.machine.params.odometry_wait
    s.on_odometry(now, APPROACH)
    s.on_obstacle(now, 0)
    s.on_endstop(now, False)
    assert s.step(now).result is None


def test_a_goal_without_any_odometry_ends_odometry_lost_after_odometry_wait():
    s = session()
    s.start(DockingCommand.DOCK, 1.0)
    out, t = step_until_result(s, 1.0, 0.1)
    wait = s.machine.params.odometry_wait
    assert out.result == DockingResult.ODOMETRY_LOST and "none received yet" in out.message
    assert wait < t - 1.0 <= wait + 0.15 and out.command == (0.0, 0.0)


def test_odometry_that_stopped_is_lost_even_when_every_step_is_late():
    """Steps every 0.5 s (5 periods) while odometry is dead: each counts 3 periods of silence."""
    s = fed()
    s.start(DockingCommand.DOCK, 10.0)
    out, t = step_until_result(s, 10.0, 0.5)
    assert out.result == DockingResult.ODOMETRY_LOST and out.command == (0.0, 0.0)
    assert t - 10.0 <= 1.0 / (LATE_STEP_PERIODS * 0.1) * 0.5 + 0.5 and s.late_steps >= 3


def test_the_station_memory_is_the_last_contact_carried_by_odometry():
    """After a dock the session remembers the station; the next goal's prior puts the robot at
    the face (the rule against turning there), and moves with odometry."""
    s = fed()
    docked = s.machine.mating_pose                     # station_T_base at contact
    for k in range(501, 520):
        s.on_odometry(k / 50.0, docked)                 # odom frame = station frame here
    s.on_endstop(10.4, True)
    s.on_battery(10.4, 1.5)
    s.on_markers(10.4, 10.38, detections(docked))
    s.start(DockingCommand.DOCK, 10.4)
    t = 10.4
    while s.machine.active:
        s.on_odometry(t, docked)
        s.on_endstop(t, True)
        s.on_battery(t, 1.5)
        s.step(t)
        t += 0.1
    assert s.machine.result == DockingResult.SUCCESS
    s.start(DockingCommand.DOCK, t)
    prior = s.inputs(t).prior_station_pose
    assert prior is not None and prior.distance_to(docked.x, docked.y) < 1e-9
    assert s.machine.face_gap(prior) < 0.0


def test_camera_frames_without_markers_count_as_the_camera_delivering():
    s = fed()
    assert s.inputs(10.0).last_camera_frame == -math.inf
    s.on_markers(10.0, 9.98, [])
    assert s.inputs(10.1).last_camera_frame == 10.0


def test_the_localisation_gives_the_maps_station_pose_while_fresh():
    s = fed()
    robot_in_map = STATION.pose.compose(Pose2D(1.2, 0.1, math.pi))
    s.on_localisation(10.0, robot_in_map)
    mapped = s.inputs(10.2).map_station_pose
    assert mapped.x == pytest.approx(1.2) and mapped.y == pytest.approx(0.1)
    assert abs(mapped.yaw - math.pi) < 1e-9 or abs(mapped.yaw + math.pi) < 1e-9
    assert s.inputs(10.0 + s.params.localisation_max_age + 0.1).map_station_pose is None   # stale


def test_a_non_finite_localisation_is_dropped_and_counted():
    s = fed()
    s.on_localisation(10.0, Pose2D(math.nan, 0.0, 0.0))
    assert s.inputs(10.0).map_station_pose is None and s.dropped["bad_localisation"] == 1


# -- the station seen off its stations file pose -------------------------------------------------
def seen_at(offset: Pose2D, ids=(0, 1, 2), localised=True, now=10.0):
    """A DOCK goal's session whose robot stands at APPROACH from the station, which really stands
    at its file pose moved by ``offset`` (station frame); the localisation (if any) is exact."""
    s = fed(now)
    s.start(DockingCommand.DOCK, now)
    if localised:
        s.on_localisation(now, STATION.pose.compose(offset).compose(APPROACH))
    s.on_markers(now, now, detections(APPROACH, ids))
    s.step(now)
    return s


def test_a_station_seen_off_its_file_pose_is_named_in_health_and_in_the_result():
    s = seen_at(Pose2D(0.0, 0.12, 0.02))
    seen = s.fresh_station_offset
    assert seen.station == "room301" and seen.moved
    assert seen.distance == pytest.approx(0.12, abs=1e-6) and seen.angle == pytest.approx(0.02, abs=1e-6)
    expected = STATION.pose.compose(Pose2D(0.0, 0.12, 0.02))
    assert seen.observed.distance_to(expected.x, expected.y) < 1e-6
    h = s.health(10.0)
    assert h.level >= 1 and "station room301 seen 0.120 m" in h.message and h.station_offset == seen
    out = s.cancel(DockingResult.PREEMPTED, "goal cancelled")
    assert out.message.startswith("goal cancelled; station room301 seen 0.120 m")
    assert "update the stations file" in out.message


def test_a_station_within_the_limits_is_reported_but_not_as_moved():
    s = seen_at(Pose2D(0.03, -0.02, 0.01))
    assert s.fresh_station_offset is not None and not s.fresh_station_offset.moved
    assert s.health(10.0).level == 0
    assert s.cancel().message == "goal cancelled"


@pytest.mark.parametrize("ids, localised", [((1,), True), ((0, 1, 2), False)])
def test_no_view_of_the_station_without_two_markers_or_without_localisation(ids, localised):
    s = seen_at(Pose2D(0.0, 0.2, 0.0), ids=ids, localised=localised)
    assert s.fresh_station_offset is None and s.goal_station_offset is None
    assert s.health(10.0).station_offset is None


def test_the_view_of_the_station_goes_stale_and_a_new_goal_forgets_it():
    s = seen_at(Pose2D(0.0, 0.2, 0.0))
    later = 10.0 + SessionParams().station_observed_max_age + 0.1
    for k in range(1, 10):
        s.on_odometry(10.0 + k * (later - 10.0) / 9, APPROACH)
    s.on_localisation(later, STATION.pose.compose(Pose2D(0.0, 0.2, 0.0)).compose(APPROACH))
    s.on_obstacle(later, 0)
    s.on_endstop(later, False)
    s.step(later)
    assert s.fresh_station_offset is None and s.goal_station_offset.moved   # the goal still knows
    s.cancel()
    s.start(DockingCommand.DOCK, later)
    assert s.goal_station_offset is None


def test_a_ghost_of_the_station_is_dropped_and_counted_once_the_estimate_is_confident():
    """Every detection repeated 0.25 m to the camera's left (a reflection): once five real ones
    agreed, the ghosts are dropped (contradicts_estimate) and the estimate stays."""
    s = fed()
    for k in range(5):
        assert s.on_markers(10.0, 10.0 - 0.5 + 0.1 * k, detections(APPROACH)) == []
    ghost = [d._replace(camera_T_marker=Transform3D(d.camera_T_marker.rotation,
                                                   d.camera_T_marker.translation + np.array([-0.25, 0.0, 0.0])))
             for d in detections(APPROACH)]
    problems = s.on_markers(10.0, 10.0, ghost)
    assert [r for r, _ in problems] == ["contradicts_estimate"] and "a reflection" in problems[0][1]
    assert s.dropped["contradicts_estimate"] == 1
    pose = s.inputs(10.0).station_pose
    assert pose.x == pytest.approx(0.80, abs=1e-6) and pose.y == pytest.approx(0.0, abs=1e-6)
