"""The state machine, driven period by period with time as an input (no sleeping)."""
import math
import os

import pytest
import yaml

from leela_docking.core.control import Twist2D
from leela_docking.core.docking import BACK_OFF_LIMIT, DockingInputs, DockingParams, DockingStateMachine
from leela_docking.core.errors import ConfigError, DockingResult, DockingState, InvalidCommandError
from leela_docking.core.geometry import Pose2D, wrap_angle
from leela_docking.safety.zones import DOCK_ZONE, TURN_ZONE, UNDOCK_ZONE
from leela_docking.core.station import StationDatabase

STATION = StationDatabase.from_yaml_file(
    os.path.join(os.path.dirname(__file__), "..", "..", "config", "stations.yaml")).get("room301")
# The thesis' behaviour (no blind legs, re-acquire turn or retries), as the launch arg
# thesis_behaviour:=true loads it over the defaults.
with open(os.path.join(os.path.dirname(__file__), "..", "..", "config", "docking_thesis.yaml")) as _f:
    THESIS = yaml.safe_load(_f)
DT = 0.1
ODOM_T_STATION = Pose2D(1.0, -2.0, 0.4)   # arbitrary: the machine must not care where odom is


class World:
    """A kinematic robot in the station frame, with perfect perception unless told otherwise."""

    def __init__(self, params=None, robot=Pose2D(0.80, 0.0, math.pi), **kw):
        self.params = params or DockingParams(**kw)
        self.sm = DockingStateMachine(self.params, STATION)
        self.robot = robot
        self.now = 0.0
        self.visible = True          # station markers visible when the camera faces them
        self.odom_ok = True
        self.obstacle = 0
        self.endstop = False
        self.contact_x = STATION.mating_pose(self.params.robot_connector_x).x
        self.stuck = False
        self.opens_on_leaving = True  # the endstop opens once the plates leave the face
        self.charger_current = 1.5   # A into the battery while in contact (0: a dead charger)
        self.charger_voltage = math.nan  # V at the battery while in contact (NaN: not measured)
        self.endstop_known = True    # False: the endstop reading is stale
        self.endstop_note = ""       # why it is unknown, as the session says
        self.closed_since = None
        self.last_seen = self.last_centre = -math.inf
        self.localised = False       # True: the map's station pose (the true one) is given
        self.commands = []

    def faces_station(self):
        bearing = wrap_angle(self.robot.bearing_to(0.0, 0.0) - self.robot.yaw)
        return abs(bearing) < math.radians(30)

    def inputs(self):
        if self.visible and self.faces_station():
            self.last_seen = self.last_centre = self.now
        station_pose = self.robot if self.last_seen > -math.inf else None
        odom = ODOM_T_STATION.compose(self.robot) if self.odom_ok else None
        if self.endstop and self.closed_since is None:
            self.closed_since = self.now
        elif not self.endstop:
            self.closed_since = None
        endstop = self.endstop if self.endstop_known else None
        current = self.charger_current if self.endstop else 0.0
        voltage = self.charger_voltage if self.endstop else 12.5
        return DockingInputs(self.now, odom, self.now if self.odom_ok else -math.inf, station_pose,
                             self.last_seen, self.last_centre, 3 if self.last_seen == self.now else 0,
                             self.obstacle, endstop,
                             self.now - self.closed_since if endstop else 0.0, current, voltage,
                             endstop_note="" if self.endstop_known else self.endstop_note,
                             map_station_pose=self.robot if self.localised else None)

    def step(self):
        out = self.sm.step(self.inputs())
        self.commands.append(out)
        v, w = out.command
        if not self.stuck:
            nxt = self.robot.compose(Pose2D(v * DT, 0.0, w * DT))
            if nxt.x < self.contact_x:   # the face blocks the robot; contact closes the endstop
                nxt = Pose2D(self.contact_x, nxt.y, nxt.yaw)
                self.endstop = abs(nxt.y) < 0.02
            elif (self.opens_on_leaving and nxt.x > self.contact_x + 0.005
                  and self.robot.x <= self.contact_x + 0.005):
                self.endstop = False     # the plates parted
            self.robot = nxt
        self.now += DT
        return out

    def run(self, command, until=lambda out: out.result is not None, limit=3000):
        self.sm.start(command, self.now)
        for _ in range(limit):
            out = self.step()
            if until(out):
                return out
        raise AssertionError("did not finish")


def drive_until(w, predicate, limit=3000):
    for _ in range(limit):
        out = w.step()
        if predicate(out):
            return out
    raise AssertionError("condition never met")


def test_unknown_command_is_rejected_with_its_code():
    sm = DockingStateMachine(DockingParams(), STATION)
    with pytest.raises(InvalidCommandError) as err:
        sm.start(1, 0.0)
    assert err.value.result == DockingResult.INVALID_COMMAND
    assert sm.state == DockingState.IDLE


@pytest.mark.parametrize("variant, start", [
    ("2a", Pose2D(0.80, 0.0, math.pi)),
    ("2a", Pose2D(0.82, 0.08, math.pi + 0.08)),
    ("2a", Pose2D(0.75, -0.10, math.pi - 0.08)),
    ("1", Pose2D(0.80, 0.0, math.pi + 0.05)),
])
def test_docks_from_around_the_approach_point(variant, start):
    w = World(robot=start, guidance=variant)
    states = []
    out = w.run(0, until=lambda o: states.append(o.state) or o.result is not None)
    assert out.result == DockingResult.SUCCESS
    assert out.command == Twist2D(0.0, 0.0)
    assert abs(w.robot.y) < 0.02 and abs(wrap_angle(w.robot.yaw - math.pi)) < math.radians(6)
    seen = [s for i, s in enumerate(states) if i == 0 or s != states[i - 1]]
    # The centre marker is in view at once: the first period already leaves SEARCHING_STATION.
    assert seen[:3] == [DockingState.DOCKING_STATION, DockingState.MATING, DockingState.IDLE]


def test_variant_2a_passes_through_the_target_point():
    w = World(robot=Pose2D(0.80, 0.12, math.pi))
    closest = math.inf
    w.sm.start(0, 0.0)
    while w.sm.result is None:
        w.step()
        closest = min(closest, w.robot.distance_to(STATION.target_distance, 0.0))
    assert closest <= DockingParams().target_tolerance + 0.01


@pytest.mark.parametrize("min_wheel_speed", [0.0, 0.04])
def test_commands_respect_speed_and_acceleration_limits(min_wheel_speed):
    """Speed limits always; acceleration limits except where the wheel floor lifts a wheel to
    min_wheel_speed at once (weak motors start no slower) or stops one (a pivot on that wheel:
    its stop is immediate, as a full stop is, and its restart lifts it to the floor at once)."""
    w = World(robot=Pose2D(0.80, 0.1, math.pi + 0.2), min_wheel_speed=min_wheel_speed)
    w.run(0)
    p = w.params
    previous = Twist2D()
    for out in w.commands:
        assert abs(out.command.linear) <= p.cruise_speed + 1e-9
        assert abs(out.command.angular) <= p.max_angular_speed + 1e-9
        pivot = any(min(map(abs, wheels(c, p))) <= STOPPED_WHEEL for c in (previous, out.command))
        floor_jump = min_wheel_speed > 0 and pivot
        if out.command != Twist2D() and not floor_jump:   # stops are immediate on purpose
            assert abs(out.command.linear - previous.linear) <= p.max_linear_accel * DT + 1e-9
            assert abs(out.command.angular - previous.angular) <= p.max_angular_accel * DT + 1e-9
        previous = out.command


def wheels(command, p):
    half = 0.5 * p.wheel_separation * command.angular
    return command.linear - half, command.linear + half


# m/s: a wheel the floor stopped comes back from (v, w) as a round-off of about 1e-17 m/s.
STOPPED_WHEEL = 1e-12


def off_the_floor(commands, p):
    """The wheel speeds of ``commands`` between zero (STOPPED_WHEEL) and min_wheel_speed."""
    return [u for c in commands for u in map(abs, wheels(c, p)) if STOPPED_WHEEL < u < p.min_wheel_speed - 1e-9]


@pytest.mark.parametrize("start, visible", [
    (Pose2D(0.80, 0.1, math.pi + 0.2), True),           # an approach
    (Pose2D(1.2, 0.5, math.pi + 0.6), True),            # a curve from off the normal
    (Pose2D(0.8, 0.0, math.pi + 2.0), True),            # a search turn first
    (Pose2D(0.8, 0.0, 0.0), False),                     # searching, never finding it
])
def test_no_wheel_is_asked_for_less_than_its_breakaway(start, visible):
    """Every command of a goal: each wheel 0 or at least min_wheel_speed."""
    w = World(robot=start)
    w.visible = visible
    w.run(0)
    p = w.params
    speeds = [abs(u) for o in w.commands for u in wheels(o.command, p)]
    assert off_the_floor([o.command for o in w.commands], p) == []
    assert any(u > 0 for u in speeds)
    w = World(robot=DOCKED)
    w.endstop = True
    assert w.run(2).result == DockingResult.SUCCESS
    assert off_the_floor([o.command for o in w.commands], p) == []


def test_station_out_of_view_is_found_by_rotation():
    w = World(robot=Pose2D(0.8, 0.0, math.pi + 2.0), **THESIS)     # a steady turn
    w.run(0, until=lambda o: o.state == DockingState.DOCKING_STATION)
    assert all(0 < o.command.angular <= 0.15 and o.command.linear == 0 for o in w.commands[1:-1])
    assert w.faces_station()
    assert w.run(0).result == DockingResult.SUCCESS


def test_the_search_stops_and_looks_after_every_step():
    """Turn search_step, stand search_pause, turn again: two full turns, then STATION_NOT_FOUND."""
    w = World()
    w.visible = False
    p = w.params
    out = w.run(0)
    assert out.result == DockingResult.STATION_NOT_FOUND and "2 turns" in out.message
    turning = [abs(o.command.angular) > 1e-9 for o in w.commands]
    steps, pauses, turned, still = [], [], 0.0, 0
    for moving, o in zip(turning, w.commands):
        if moving:
            if still and steps:             # not the start period
                pauses.append(still * DT)
            still = 0
            turned += abs(o.command.angular) * DT
        else:
            if turned:
                steps.append(turned)
            turned = 0.0
            still += 1
    rate = w.sm.turn_rate(p.search_angular_speed)   # the bursts the weak motors can turn
    assert rate > p.search_angular_speed
    assert len(steps) >= 20 and len(pauses) >= 20
    # (odometry shows the turn one period late, and the motors lag: up to two periods beyond)
    assert all(step <= p.search_step + 2 * rate * DT + 1e-9 for step in steps)
    assert all(pause >= p.search_pause - DT - 1e-9 for pause in pauses)
    assert max(abs(o.command.angular) for o in w.commands) <= rate + 1e-9
    assert all(o.command.linear == 0.0 for o in w.commands)


def test_no_station_fails_after_two_turns():
    w = World()
    w.visible = False
    out = w.run(0)
    turned = sum(abs(o.command.angular) * DT for o in w.commands)
    assert out.result == DockingResult.STATION_NOT_FOUND
    assert 4 * math.pi - 0.2 <= turned <= 4 * math.pi + 0.2
    assert out.state == DockingState.IDLE and out.command == Twist2D()


def test_search_time_limit_when_the_robot_cannot_turn():
    w = World(search_timeout=20.0)
    w.visible, w.stuck = False, True
    out = w.run(0)
    assert out.result == DockingResult.STATION_NOT_FOUND and "20 s" in out.message
    assert 20.0 <= w.now <= 21.0


def test_markers_lost_mid_approach_abort():
    w = World(robot=Pose2D(1.0, 0.0, math.pi), **THESIS)
    w.run(0, until=lambda o: o.state == DockingState.DOCKING_STATION and w.robot.x < 0.9)
    w.visible = False
    lost_at = w.now
    out = drive_until(w, lambda o: o.result is not None)
    assert out.result == DockingResult.MARKERS_LOST
    assert w.params.markers_lost_timeout <= w.now - lost_at <= w.params.markers_lost_timeout + 2 * DT


def test_obstacle_stops_then_resumes():
    w = World(robot=Pose2D(1.0, 0.0, math.pi))
    w.sm.start(0, 0.0)
    drive_until(w, lambda o: o.state == DockingState.DOCKING_STATION and o.command.linear > 0.05)
    w.obstacle = 1
    out = w.step()
    assert out.command == Twist2D() and out.waiting_for_obstacle
    x = w.robot.x
    for _ in range(50):
        assert w.step().command == Twist2D()
    assert w.robot.x == x
    w.obstacle = 0
    out = drive_until(w, lambda o: o.result is not None)
    assert out.result == DockingResult.SUCCESS


def test_obstacle_that_stays_times_out():
    # (approach_blocked_timeout 0: the approach waits too, as mating and undocking do)
    w = World(robot=Pose2D(1.0, 0.0, math.pi), obstacle_timeout=5.0, approach_blocked_timeout=0.0)
    w.sm.start(0, 0.0)
    drive_until(w, lambda o: o.state == DockingState.DOCKING_STATION)
    w.obstacle = 3
    t0 = w.now
    out = drive_until(w, lambda o: o.result is not None)
    assert out.result == DockingResult.OBSTACLE_TIMEOUT
    assert 5.0 <= w.now - t0 <= 5.0 + 2 * DT


def test_zones_are_per_direction():
    # The undock zone does not stop docking, the dock zone does not stop undocking.
    w = World()
    w.obstacle = 2
    assert w.run(0).result == DockingResult.SUCCESS
    w.obstacle = 1
    assert w.run(2).result == DockingResult.SUCCESS
    w.robot, w.endstop = DOCKED, True
    w.obstacle = 2
    w.sm.start(2, w.now)
    assert w.step().waiting_for_obstacle


def test_endstop_that_never_closes_backs_off_and_fails():
    w = World(**THESIS)
    w.contact_x = -1.0          # no face: the robot drives on and never touches
    out = w.run(0)
    assert out.result == DockingResult.MATING_TIMEOUT
    states = [o.state for o in w.commands]
    assert DockingState.UNDOCKING in states[states.index(DockingState.MATING):]
    assert any(o.command.linear < 0 for o in w.commands)
    assert out.command == Twist2D()


def test_failed_back_off_reports_both():
    w = World(undock_timeout=3.0, **THESIS)
    w.contact_x = -1.0
    w.sm.start(0, 0.0)
    drive_until(w, lambda o: o.state == DockingState.UNDOCKING)
    w.stuck = True
    out = drive_until(w, lambda o: o.result is not None)
    assert out.result == DockingResult.UNDOCK_TIMEOUT and "MATING" not in out.message
    assert "no endstop contact" in out.message and "back-off failed" in out.message


def test_undock_drives_back_the_set_distance():
    w = World(robot=Pose2D(STATION.mating_pose(0.18).x, 0.0, math.pi))
    w.endstop = True
    out = w.run(2)
    assert out.result == DockingResult.SUCCESS
    travelled = w.robot.x - STATION.mating_pose(0.18).x
    assert w.params.undock_distance <= travelled <= w.params.undock_distance + 0.03
    assert abs(w.robot.y) < 1e-6


DOCKED = STATION.mating_pose(DockingParams().robot_connector_x)


def test_undock_time_limit():
    w = World(undock_timeout=4.0, robot=DOCKED)
    w.endstop = True
    w.stuck = True
    out = w.run(2)
    assert out.result == DockingResult.UNDOCK_TIMEOUT and 4.0 <= w.now <= 4.0 + 2 * DT


def test_already_docked_succeeds_without_moving():
    w = World(robot=DOCKED)
    w.endstop = True
    out = w.run(0)
    # Charging held for charge_confirm_time, standing still all along.
    assert out.result == DockingResult.SUCCESS and all(o.command == Twist2D() for o in w.commands)
    assert w.params.charge_confirm_time <= w.now <= w.params.charge_confirm_time + 2 * DT
    assert "already docked and charging" in out.message


def test_already_docked_with_no_estimate_counts_after_the_debounce_and_never_turns():
    w = World(robot=DOCKED)
    w.visible = False            # no station estimate: the closure must last contact_debounce
    w.endstop = True
    out = w.run(0)
    assert out.result == DockingResult.SUCCESS and "already docked" in out.message
    assert w.now >= w.params.contact_debounce
    assert all(o.command == Twist2D() for o in w.commands)


def test_endstop_pulse_while_searching_is_not_success():
    """1 s of endstop far from the station, no estimate yet: the robot pauses, then searches on."""
    w = World(robot=Pose2D(0.98, 0.0, 0.0))   # facing away from the station
    w.visible = False
    w.endstop = True
    w.sm.start(0, w.now)
    for _ in range(10):
        out = w.step()
        assert out.result is None and out.command == Twist2D()
    w.endstop = False
    outs = [w.step() for _ in range(int(w.params.search_pause / DT) + 3)]   # it looks first
    out = outs[-1]
    assert out.result is None and out.state == DockingState.SEARCHING_STATION and out.command.angular > 0


def test_contact_far_from_the_estimated_station_is_ignored():
    """The endstop closing 0.6 m from the station (by a fresh estimate) is a false contact."""
    w = World()
    w.endstop = True
    w.sm.start(0, w.now)
    out = w.step()
    assert out.result is None and "false contact" in out.notice
    assert w.sm.ignored_contacts == 1


def test_contact_without_charging_current_is_a_named_failure_and_the_robot_stays():
    w = World(charge_timeout=3.0)
    w.charger_current = 0.0
    out = w.run(0)
    assert out.result == DockingResult.NOT_CHARGING and "no charging current" in out.message
    assert w.endstop and out.command == Twist2D()


def test_a_full_battery_counts_as_charging_by_the_charger_voltage():
    w = World()
    w.charger_current = 0.03
    w.sm.start(0, w.now)
    out = drive_until(w, lambda o: o.result is not None)
    assert out.result == DockingResult.NOT_CHARGING     # World reports no voltage: current alone
    w = World()
    w.charger_current = 0.03
    w.charger_voltage = 13.8
    out = w.run(0)
    assert out.result == DockingResult.SUCCESS and "charger voltage 13.80 V" in out.message


def test_charging_not_required_succeeds_on_contact():
    w = World(require_charging=False)
    w.charger_current = 0.0
    out = w.run(0)
    assert out.result == DockingResult.SUCCESS and "charging not checked" in out.message


def test_unknown_endstop_while_mating_stops_and_fails_named():
    w = World(endstop_wait_timeout=1.0)
    w.sm.start(0, w.now)
    out = drive_until(w, lambda o: o.state == DockingState.MATING)
    w.endstop_known = False
    out = w.step()
    assert out.command == Twist2D()          # at once, not ramped down
    out = drive_until(w, lambda o: o.result is not None, limit=100)
    assert out.result == DockingResult.CONNECTOR_UNAVAILABLE
    assert all(o.command.linear <= 0.0 + 1e-9 for o in w.commands[-5:])


def test_connector_unavailable_says_why_the_endstop_is_unknown():
    w = World(endstop_wait_timeout=1.0)
    w.sm.start(0, w.now)
    drive_until(w, lambda o: o.state == DockingState.MATING)
    w.endstop_known = False
    w.endstop_note = "dock_connector has no fresh frame from the connector"
    out = w.step()
    assert "no fresh frame from the connector" in out.notice
    out = drive_until(w, lambda o: o.result is not None, limit=100)
    assert out.result == DockingResult.CONNECTOR_UNAVAILABLE
    assert out.message.startswith("endstop reading unknown for more than 1 s while mating, contact cannot "
                                  "be seen: dock_connector has no fresh frame")
    w = World(endstop_wait_timeout=1.0)   # no reason given: the generic one
    w.sm.start(0, w.now)
    drive_until(w, lambda o: o.state == DockingState.MATING)
    w.endstop_known = False
    out = drive_until(w, lambda o: o.result is not None, limit=100)
    assert "is dock_connector running?" in out.message


def test_unknown_endstop_never_counts_as_docked():
    w = World(robot=DOCKED)
    w.endstop = True
    w.endstop_known = False
    w.visible = False
    w.sm.start(0, w.now)
    for _ in range(50):
        out = w.step()
        assert out.result != DockingResult.SUCCESS


def test_undock_when_not_docked_is_refused():
    w = World()                    # at the approach point, endstop open
    out = w.run(2)
    assert out.result == DockingResult.NOT_DOCKED and len(w.commands) == 1
    assert out.command == Twist2D()


def test_undock_when_not_docked_allowed_by_parameter():
    w = World(undock_when_not_docked=True)
    out = w.run(2)
    assert out.result == DockingResult.SUCCESS


def test_undock_from_the_station_by_estimate_without_contact():
    w = World(robot=DOCKED)
    out = w.run(2)
    assert out.result == DockingResult.SUCCESS


def test_odometry_lost_stops_with_its_code():
    w = World()
    w.odom_ok = False
    out = w.run(0)
    assert out.result == DockingResult.ODOMETRY_LOST and out.command == Twist2D()


def test_cancel_stops_at_once():
    w = World(robot=Pose2D(1.0, 0.0, math.pi))
    w.sm.start(0, 0.0)
    drive_until(w, lambda o: o.command.linear > 0.05)
    out = w.sm.cancel()
    assert out.result == DockingResult.PREEMPTED and out.command == Twist2D()
    assert w.sm.step(w.inputs()).command == Twist2D()


@pytest.mark.parametrize("params, name", [
    ({"search_angular_speed": 0.2}, "search_angular_speed"),
    ({"cruise_speed": -0.1}, "cruise_speed"),
    ({"guidance": "7"}, "guidance"),
    ({"mating_timout": 3.0}, "mating_timout"),
    ({"undock_distance": "far"}, "undock_distance"),
])
def test_bad_parameters_name_themselves(params, name):
    with pytest.raises(ConfigError) as err:
        DockingParams.from_params(params, prefix="~")
    assert f"'~{name}'" in str(err.value)


def test_numeric_guidance_from_yaml():
    assert DockingParams.from_params({"guidance": 1}).guidance == "1"


def test_shipped_docking_yaml_is_complete_and_valid():
    import yaml
    from leela_docking.core.session import CoreNodeParams, SessionParams, read_core_params
    with open(os.path.join(os.path.dirname(__file__), "..", "..", "config", "docking.yaml")) as f:
        source = yaml.safe_load(f)
    node, session, machine = read_core_params(source, "~")
    assert machine == DockingParams()   # the YAML states the defaults, so both agree
    assert node == CoreNodeParams()
    assert session == SessionParams()
    # stations_file is set by the launch files (a package path), everything else lives here but
    # the robot's connector offset, which is the URDF's.
    assert set(source) | {"stations_file"} == (set(CoreNodeParams.__dataclass_fields__)
                                               | set(SessionParams.__dataclass_fields__)
                                               | set(DockingParams.__dataclass_fields__)) - {"robot_connector_x",
                                                                                            "robot_turn_radius"}


def test_the_connector_offset_is_the_urdfs_and_no_parameter():
    from leela_docking.core.robot_model import load_robot_geometry
    from leela_docking.core.session import read_core_params
    urdf_x = load_robot_geometry().connector_x
    assert DockingParams().robot_connector_x == urdf_x == pytest.approx(0.18)
    _, _, machine = read_core_params({}, "~")
    assert machine.robot_connector_x == urdf_x
    with pytest.raises(ConfigError, match="robot_connector_x.*no longer a parameter.*URDF"):
        read_core_params({"robot_connector_x": 0.2}, "/leela_docking_core/")


@pytest.mark.parametrize("variant", ["2b", "3a", "3b"])
@pytest.mark.parametrize("start", [Pose2D(0.80, 0.0, math.pi), Pose2D(0.82, 0.08, math.pi + 0.08),
                                   Pose2D(0.75, -0.10, math.pi - 0.08)])
def test_other_variants_dock_in_the_ideal_world(variant, start):
    w = World(robot=start, guidance=variant)
    out = w.run(0)
    assert out.result == DockingResult.SUCCESS, out.message
    assert abs(w.robot.y) < 0.02 and abs(wrap_angle(w.robot.yaw - math.pi)) < math.radians(8)


def test_a_closed_endstop_stops_a_searching_turn_at_once():
    w = World(robot=Pose2D(0.98, 0.0, 0.0))
    w.visible = False
    w.sm.start(0, w.now)
    drive_until(w, lambda o: o.command.angular >= w.params.search_angular_speed)
    w.endstop = True
    assert w.step().command == Twist2D()


# -- blind legs and the re-acquire turn -------------------------------------------------
def test_a_blind_leg_within_its_limits_goes_on_to_dock():
    """The markers leave the view mid-approach: on the odometry-carried estimate the robot drives
    on (up to blind_time and blind_distance) and docks once they are back."""
    w = World(robot=Pose2D(1.0, 0.0, math.pi), blind_time=10.0, blind_distance=1.0)
    w.run(0, until=lambda o: o.state == DockingState.DOCKING_STATION and w.robot.x < 0.9)
    w.visible = False
    drive_until(w, lambda o: w.now > 3.0 * w.params.markers_lost_timeout + 1.0)   # well past 1.5 s
    assert w.sm.result is None and w.robot.x < 0.7          # still approaching, blind
    w.visible = True
    assert drive_until(w, lambda o: o.result is not None).result == DockingResult.SUCCESS


@pytest.mark.parametrize("limit", ["blind_time", "blind_distance"])
def test_a_blind_leg_past_its_limit_is_markers_lost_without_a_re_acquire_turn(limit):
    # At 0.1 m/s the 0.2 m limit comes after markers_lost_timeout (1.5 s), where blindness starts.
    kw = dict(blind_time=20.0, blind_distance=2.0, reacquire_timeout=0.0, cruise_speed=0.1)
    kw[limit] = {"blind_time": 3.0, "blind_distance": 0.2}[limit]
    w = World(robot=Pose2D(1.2, 0.0, math.pi), **kw)
    w.run(0, until=lambda o: o.state == DockingState.DOCKING_STATION)
    w.visible = False
    start, lost_at = w.robot, w.now
    out = drive_until(w, lambda o: o.result is not None)
    assert out.result == DockingResult.MARKERS_LOST and "blind" in out.message
    if limit == "blind_time":
        assert 3.0 <= w.now - lost_at <= 3.0 + 2 * DT
    else:
        assert 0.2 <= start.distance_to(w.robot.x, w.robot.y) <= 0.2 + 0.1 * DT + 0.01


def test_the_re_acquire_turn_faces_the_estimated_station_and_finds_it():
    """Blind too long: the robot turns in place toward where the estimate puts the station, sees
    it again and docks."""
    # (no blind leg, and a slow turn: otherwise the approach itself turns the robot back to face
    # the station within markers_lost_timeout)
    w = World(robot=Pose2D(0.9, 0.1, math.pi), reacquire_timeout=30.0, min_wheel_speed=0.0,
              blind_time=0.0, blind_distance=0.0, max_angular_speed=0.3)
    w.run(0, until=lambda o: o.state == DockingState.DOCKING_STATION)
    w.robot = Pose2D(w.robot.x, w.robot.y, w.robot.yaw + math.radians(70))   # a bump
    w.visible = False                                                           # and a blackout
    drive_until(w, lambda o: "turning" in o.notice)
    toward = wrap_angle(w.robot.bearing_to(0.0, 0.0) - w.robot.yaw)
    out = drive_until(w, lambda o: abs(o.command.angular) > 0)
    assert "turning" in out.notice and out.command.linear == 0.0
    assert 0.0 < abs(out.command.angular) <= w.sm.turn_rate(w.params.search_angular_speed) + 1e-9
    assert math.copysign(1.0, out.command.angular) == math.copysign(1.0, toward)
    turned_at = w.robot
    drive_until(w, lambda o: abs(wrap_angle(w.robot.bearing_to(0.0, 0.0) - w.robot.yaw)) < 0.05)
    assert w.robot.distance_to(turned_at.x, turned_at.y) < 0.02     # in place
    w.visible = True
    assert drive_until(w, lambda o: o.result is not None).result == DockingResult.SUCCESS


def test_a_re_acquire_turn_that_finds_nothing_is_markers_lost_and_says_so():
    w = World(robot=Pose2D(0.9, 0.0, math.pi), reacquire_timeout=4.0, blind_time=0.0, blind_distance=0.0)
    w.run(0, until=lambda o: o.state == DockingState.DOCKING_STATION)
    w.visible = False
    lost_at = w.now
    out = drive_until(w, lambda o: o.result is not None)
    assert out.result == DockingResult.MARKERS_LOST and "re-acquire turn" in out.message
    timeout = w.params.markers_lost_timeout + 4.0
    assert timeout <= w.now - lost_at <= timeout + 2 * DT


@pytest.mark.parametrize("name, value", [("blind_time", -1.0), ("blind_distance", float("inf")),
                                         ("reacquire_timeout", -0.5), ("graceful_k_phi", 0.0),
                                         ("graceful_lambda", -2.0), ("graceful_final_distance", 0.0),
                                         ("graceful_handover_distance", 0.0), ("precontact_yaw", -0.01),
                                         ("search_step", 0.0), ("search_pause", -1.0),
                                         ("precontact_yaw", float("nan"))])
def test_new_behaviours_refuse_bad_parameters_by_name(name, value):
    with pytest.raises(ConfigError, match=name):
        DockingParams.from_params({name: value})


# -- the pre-contact check and retries -----------------------------------------------------
def test_misalignment_is_predicted_along_the_heading():
    sm = DockingStateMachine(DockingParams(precontact_yaw=0.0), STATION)   # the station's tolerance
    mating = STATION.mating_pose(sm.params.robot_connector_x)
    assert sm.misalignment(mating) == ""
    assert "mm off" in sm.misalignment(Pose2D(mating.x + 0.05, 0.03, math.pi))       # beside the plates
    # On the plates' line now, but heading 3 deg off: 5 cm on, they are 2.6 mm off; 0.5 m on, 26.
    assert sm.misalignment(Pose2D(mating.x + 0.05, 0.0, math.pi + math.radians(3))) == ""
    assert "mm off" in sm.misalignment(Pose2D(mating.x + 0.50, 0.0, math.pi + math.radians(3)))
    # Plates on the line, turned 7 deg (the tolerance is 8, times the margin 0.8).
    e, cx = math.radians(7), sm.params.robot_connector_x
    turned = Pose2D(mating.x + 0.005 + cx * (1 - math.cos(e)), cx * math.sin(e), math.pi + e)
    assert "deg off" in sm.misalignment(turned)


def test_precontact_yaw_sets_the_heading_limit_of_the_mating_start():
    sm = DockingStateMachine(DockingParams(precontact_yaw=math.radians(1.0)), STATION)
    mating = STATION.mating_pose(sm.params.robot_connector_x)
    assert sm.misalignment(Pose2D(mating.x + 0.05, 0.0, math.pi + math.radians(0.8))) == ""
    assert "deg off" in sm.misalignment(Pose2D(mating.x + 0.05, 0.0, math.pi + math.radians(1.3)))


class RailWorld(World):
    """A robot that cannot leave a line 30 mm beside the station's normal (while ``rail``)."""

    rail = True

    def step(self):
        out = super().step()
        if self.rail:
            self.robot = Pose2D(self.robot.x, 0.03, self.robot.yaw)
        return out


MATING_X = STATION.mating_pose(DockingParams().robot_connector_x).x


def test_a_bad_alignment_at_the_mating_start_backs_off_and_retries():
    w = RailWorld(robot=Pose2D(MATING_X + 0.12, 0.03, math.pi), max_retries=2)
    w.sm.start(0, 0.0)
    out = drive_until(w, lambda o: o.retries == 1)
    assert out.state == DockingState.DOCKING_STATION and "retry 1 of 2" in out.notice
    assert "off" in out.notice and "at the mating start" in out.notice
    backing = drive_until(w, lambda o: o.command.linear < 0)
    assert "backing off" in backing.notice
    w.rail = False                      # free again: the second approach lines up
    out = drive_until(w, lambda o: o.result is not None)
    assert out.result == DockingResult.SUCCESS and out.retries == 1
    retry_at = next(i for i, o in enumerate(w.commands) if o.retries == 1)
    far = max(o.distance_to_mating_point for o in w.commands[retry_at:])
    assert far >= w.params.retry_distance - 0.01         # backed off to the re-approach point


def test_retries_are_limited_then_the_mating_goes_on_as_before():
    w = RailWorld(robot=Pose2D(MATING_X + 0.12, 0.03, math.pi), max_retries=2, guidance="2a")
    out = w.run(0)
    assert out.result == DockingResult.MATING_TIMEOUT and out.retries == 2
    states = [o.state for o in w.commands]
    assert DockingState.MATING in states and DockingState.UNDOCKING in states   # the thesis' end


def test_without_retries_the_thesis_mating_is_unchanged():
    w = RailWorld(robot=Pose2D(MATING_X + 0.12, 0.03, math.pi), guidance="2a", **THESIS)
    out = w.run(0)
    assert out.result == DockingResult.MATING_TIMEOUT and all(o.retries == 0 for o in w.commands)


def test_beside_the_face_within_the_mating_start_distance_is_no_mating_start():
    """A start beside the station, as near the face as the mating start: its plates are far from
    the station's, so the approach goes on (graceful curves out and back) instead of mating."""
    w = World(robot=Pose2D(MATING_X + 0.03, 0.30, math.pi + math.radians(60)), max_retries=0)
    w.sm.start(0, 0.0)
    for _ in range(40):
        assert w.step().state != DockingState.MATING


@pytest.mark.parametrize("heading_off, capped", [(0.6, False), (1.2, True)])
def test_a_back_off_ends_at_the_retry_distance_or_twice_that_driven(heading_off, capped):
    """Backing off along a heading off the normal: it ends at retry_distance from the mating
    point, or once BACK_OFF_LIMIT times that is driven (nearly along the face it never gets
    there)."""
    class WideCamera(World):       # sees the station at any bearing
        def faces_station(self):
            return True

    cx = DockingParams().robot_connector_x
    w = WideCamera(robot=Pose2D(MATING_X + 0.04, cx * math.sin(heading_off), math.pi + heading_off),
                   max_retries=1)
    w.sm.start(0, 0.0)
    drive_until(w, lambda o: o.retries == 1)
    start = w.robot
    drive_until(w, lambda o: o.command.linear < 0)
    drive_until(w, lambda o: o.command.linear >= 0 and "backing off" not in o.notice)
    driven = start.distance_to(w.robot.x, w.robot.y)
    limit = BACK_OFF_LIMIT * w.params.retry_distance
    if capped:
        assert limit - 0.02 <= driven <= limit + 0.05
        assert w.robot.x - MATING_X < w.params.retry_distance
    else:
        assert driven < limit
        assert w.params.retry_distance <= w.robot.x - MATING_X <= w.params.retry_distance + 0.05


def test_a_mating_timeout_with_retries_left_approaches_again():
    w = World(max_retries=1, mating_timeout=3.0)
    w.contact_x = -1.0
    w.sm.start(0, 0.0)
    out = drive_until(w, lambda o: o.retries == 1)
    assert "no endstop contact" in out.notice and out.state == DockingState.DOCKING_STATION
    w.contact_x = STATION.mating_pose(w.params.robot_connector_x).x     # the face is there now
    assert drive_until(w, lambda o: o.result is not None).result == DockingResult.SUCCESS


@pytest.mark.parametrize("name, value", [("max_retries", -1), ("max_retries", 1.5),
                                         ("precontact_margin", 0.0), ("retry_distance", 0.0)])
def test_retry_parameters_are_refused_by_name(name, value):
    with pytest.raises(ConfigError, match=name):
        DockingParams.from_params({name: value})


def test_the_machine_says_which_guidance_leg_steers():
    """Aim.phase reaches the core's diagnostics through ``guidance_leg``: "" until the guidance
    steers, the variant's leg while it does, "" again at the next goal."""
    w = World(guidance="2a", robot=Pose2D(0.80, 0.1, math.pi))
    w.sm.start(0, w.now)
    assert w.sm.guidance_leg == ""
    legs = set()
    for _ in range(200):
        w.step()
        legs.add(w.sm.guidance_leg)
        if w.sm.result is not None:
            break
    assert {"target_point", "centre_marker"} <= legs
    w.sm.start(0, w.now)
    assert w.sm.guidance_leg == ""


# -- fail-safe, part 2 ---------------------------------------------------------------

def test_undock_with_the_wheels_slipping_is_still_docked_not_success():
    """Odometry says the undock distance was driven, the plates never left: STILL_DOCKED."""
    w = World(robot=DOCKED)
    w.endstop = True
    w.stuck = True                     # the robot does not move ...
    w.sm.start(2, w.now)
    odom = ODOM_T_STATION.compose(DOCKED)
    for k in range(200):               # ... while odometry counts 0.1 m/s backwards
        moved = odom.compose(Pose2D(-0.01 * k, 0.0, 0.0))
        out = w.sm.step(w.inputs()._replace(odom_pose=moved))
        w.now += DT
        if out.result is not None:
            break
    assert out.result == DockingResult.STILL_DOCKED and "endstop is still closed" in out.message
    assert out.command == Twist2D()


def test_undock_ends_still_docked_when_odometry_restarts_at_zero():
    w = World(robot=DOCKED)
    w.endstop = True
    w.stuck = True
    w.sm.start(2, w.now)
    w.step()
    w.odom_ok = True
    out = w.sm.step(w.inputs()._replace(odom_pose=Pose2D(0.0, 0.0, 0.0)))   # odometry restarted
    for _ in range(40):
        w.now += DT
        out = w.sm.step(w.inputs()._replace(odom_pose=Pose2D(0.0, 0.0, 0.0)))
        if out.result is not None:
            break
    assert out.result == DockingResult.STILL_DOCKED


def test_undock_is_still_docked_when_the_markers_show_the_robot_at_the_station():
    """Endstop open (or unknown), odometry 0.5 m back, but a fresh detection puts the plates at the face."""
    w = World(robot=DOCKED)
    w.endstop = True
    w.stuck = True
    w.sm.start(2, w.now)
    odom = ODOM_T_STATION.compose(DOCKED)
    out = None
    for k in range(200):
        inputs = w.inputs()._replace(odom_pose=odom.compose(Pose2D(-0.01 * k, 0.0, 0.0)),
                                     endstop=None, last_marker_seen=w.now, station_pose=DOCKED)
        out = w.sm.step(inputs)
        w.now += DT
        if out.result is not None:
            break
    assert out.result == DockingResult.STILL_DOCKED and "markers put the plates" in out.message


def test_undock_turns_its_heading_back_slowly():
    w = World(robot=Pose2D(DOCKED.x, 0.0, math.pi + 0.3), min_wheel_speed=0.0)
    w.endstop = True
    w.sm.start(2, w.now)
    w.step()
    w.robot = Pose2D(w.robot.x, w.robot.y, math.pi)     # knocked 0.3 rad off its docked heading
    outs = [w.step() for _ in range(20)]
    assert max(abs(o.command.angular) for o in outs) <= w.params.undock_max_angular_speed + 1e-9
    assert any(abs(o.command.angular) > 0.05 for o in outs)


def test_a_charger_voltage_while_discharging_is_not_charging():
    w = World(charge_timeout=3.0)
    w.charger_current = -1.5
    w.charger_voltage = 13.3
    out = w.run(0)
    assert out.result == DockingResult.NOT_CHARGING
    assert "discharging at -1.50 A" in out.message


def test_charging_must_hold_over_readings_not_one_sample():
    """One reading of charging current among readings without: not yet a success."""
    w = World(charge_timeout=3.0)
    inputs_of = w.inputs

    def flicker():
        i = inputs_of()
        charging = int(round(w.now / DT)) % 5 == 0      # one reading in five shows 1.5 A
        return i._replace(charging_current=1.5 if charging and w.endstop else 0.0, battery_time=w.now)
    w.inputs = flicker
    out = w.run(0)
    assert out.result == DockingResult.NOT_CHARGING
    w = World()
    w.inputs = lambda: World.inputs(w)._replace(battery_time=w.now)
    out = w.run(0)
    assert out.result == DockingResult.SUCCESS


def test_a_repeated_old_battery_reading_does_not_confirm_charging():
    """The same (stale within battery_max_age) reading re-sent: its arrival time does not advance."""
    w = World(charge_timeout=3.0)
    w.inputs = lambda: World.inputs(w)._replace(battery_time=0.0)
    out = w.run(0)
    assert out.result == DockingResult.NOT_CHARGING


@pytest.mark.parametrize("endstop_known, prior", [(False, True), (True, True), (False, False)])
def test_no_turn_in_place_at_the_face(endstop_known, prior):
    """At the face with the endstop unknown (dock_connector restarting) or open (2 cm out), the
    markers too near to be seen: move straight back off the face before any turn. With no
    estimate or memory at all there is nothing to go by."""
    start = Pose2D(DOCKED.x + 0.02, 0.0, math.pi)
    w = World(robot=start)
    w.visible = False
    w.endstop_known = endstop_known
    w.inputs = lambda: World.inputs(w)._replace(
        prior_station_pose=(ODOM_T_STATION.inverse().compose(ODOM_T_STATION.compose(w.robot))
                            if prior else None))
    w.sm.start(0, w.now)
    outs = [w.step() for _ in range(60)]
    first_turn = next((i for i, o in enumerate(outs) if abs(o.command.angular) > 1e-9), None)
    if not prior:   # it looks (search_pause), then turns
        assert first_turn is not None and first_turn < 5 + w.params.search_pause / DT
        return
    assert first_turn is not None, "it never went on to search"
    gap = w.sm.face_gap(w.robot)
    # Every turn happened with the turning circle clear of the station's body.
    assert all(o.command.linear <= 0.0 for o in outs[:first_turn])
    assert w.robot.x - start.x >= 0.05
    assert gap >= w.params.face_clearance - 0.01
    assert any("too near the station's face" in o.notice for o in outs)


def test_moving_off_the_face_is_gated_by_the_undock_zone():
    start = Pose2D(DOCKED.x + 0.02, 0.0, math.pi)
    w = World(robot=start)
    w.visible = False
    w.endstop_known = False
    w.inputs = lambda: World.inputs(w)._replace(prior_station_pose=w.robot)
    w.obstacle = 2                    # something behind the robot
    w.sm.start(0, w.now)
    outs = [w.step() for _ in range(30)]
    assert all(o.command == Twist2D() for o in outs) and outs[-1].waiting_for_obstacle
    assert (w.robot.x, w.robot.y) == (start.x, start.y)


def test_a_flickering_obstacle_times_out_on_blocked_time_within_the_window():
    """29.9 s blocked, 0.1 s clear, over and over: OBSTACLE_TIMEOUT, not a goal alive for hours."""
    w = World(robot=Pose2D(1.0, 0.0, math.pi), approach_blocked_timeout=0.0)
    w.sm.start(0, 0.0)
    drive_until(w, lambda o: o.state == DockingState.DOCKING_STATION)
    t0 = w.now
    for k in range(100000):
        w.obstacle = 0 if k % 300 == 299 else 3
        out = w.step()
        if out.result is not None:
            break
    assert out.result == DockingResult.OBSTACLE_TIMEOUT and "within 60 s" in out.message
    assert w.now - t0 <= w.params.obstacle_timeout + 2.0


def test_the_goal_deadline_ends_any_goal():
    w = World(robot=Pose2D(1.0, 0.0, math.pi), goal_timeout=20.0, obstacle_timeout=15.0,
              obstacle_window=15.0, approach_blocked_timeout=0.0)
    w.sm.start(0, 0.0)
    for k in range(100000):
        w.obstacle = 3 if (k // 100) % 2 == 0 else 0    # 10 s blocked, 10 s clear ...
        w.stuck = True                                   # ... and it never gets anywhere
        out = w.step()
        if out.result is not None:
            break
    assert out.result == DockingResult.DOCKING_TIMEOUT and "goal deadline" in out.message
    assert 20.0 <= w.now <= 20.0 + 2 * DT
    w = World(robot=DOCKED, goal_timeout=5.0, undock_timeout=100.0)
    w.endstop = True
    w.stuck = True
    out = w.run(2)
    assert out.result == DockingResult.UNDOCK_TIMEOUT and "goal deadline" in out.message


def test_a_clock_step_back_keeps_the_limits_counting():
    """The machine's own timers follow the caller's clock back: the obstacle wait still ends."""
    w = World(robot=Pose2D(1.0, 0.0, math.pi), obstacle_timeout=5.0, approach_blocked_timeout=0.0)
    w.sm.start(0, 100.0)
    w.now = 100.0
    drive_until(w, lambda o: o.state == DockingState.DOCKING_STATION)
    w.obstacle = 3
    for _ in range(20):
        w.step()
    w.now -= 50.0                      # the clock steps back 50 s
    t_step = w.now
    out = drive_until(w, lambda o: o.result is not None)
    assert out.result == DockingResult.OBSTACLE_TIMEOUT and w.now - t_step <= 5.0


@pytest.mark.parametrize("name, value", [("goal_timeout", 0.0), ("obstacle_window", 10.0),
                                         ("charge_confirm_time", -1.0), ("discharge_tolerance", math.nan),
                                         ("undock_max_angular_speed", 0.0), ("face_clearance", -0.1),
                                         ("undock_estimate_tolerance", -0.1)])
def test_fail_safe_parameters_are_refused_by_name(name, value):
    with pytest.raises(ConfigError) as err:
        DockingParams.from_params({name: value}, "~")
    assert f"~{name}" in str(err.value)


def test_moving_off_the_face_is_bounded_when_the_estimate_is_wrong():
    """A memory that says "at the face" wherever the robot goes: it moves off at most twice the
    clearance it needs, then searches (turns) - it does not drive away for ever."""
    w = World(robot=Pose2D(1.5, 0.0, math.pi))
    w.visible = False
    w.inputs = lambda: World.inputs(w)._replace(prior_station_pose=DOCKED)   # always "docked"
    w.sm.start(0, w.now)
    start = w.robot
    outs = [w.step() for _ in range(200)]
    assert any(abs(o.command.angular) > 0 for o in outs)
    limit = 2.0 * (w.params.robot_turn_radius + w.params.face_clearance)
    assert start.distance_to(w.robot.x, w.robot.y) <= limit + 0.05


def test_the_wheel_floor_keeps_the_path_or_stops_the_wheel():
    from leela_docking.core.control import floor_wheel_speeds
    b = 0.24
    assert floor_wheel_speeds(Twist2D(0.0, 0.2), 0.04, b) == pytest.approx((0.0, 2 * 0.04 / b))
    assert floor_wheel_speeds(Twist2D(0.0, 0.05), 0.04, b) == (0.0, 0.0)        # a ramp's end: stop
    assert floor_wheel_speeds(Twist2D(0.03, 0.0), 0.04, b) == pytest.approx((0.04, 0.0))
    v, w = floor_wheel_speeds(Twist2D(0.04, 0.1), 0.04, b)
    assert w / v == pytest.approx(0.1 / 0.04)                                  # the same arc
    v, w = floor_wheel_speeds(Twist2D(0.03, 0.5), 0.04, b, max_angular=0.5)     # would exceed 0.5
    assert abs(w) <= 0.5 and min(abs(v - w * b / 2), abs(v + w * b / 2)) == 0.0  # pivots instead
    assert floor_wheel_speeds(Twist2D(0.01, 0.0), 0.0, b) == (0.01, 0.0)       # 0: no floor


@pytest.mark.parametrize("value", [-0.01, math.nan, 0.3])   # 0.3: above every speed limit
def test_a_bad_minimum_wheel_speed_is_refused_by_name(value):
    with pytest.raises(ConfigError) as err:
        DockingParams.from_params({"min_wheel_speed": value}, "~")
    assert "~min_wheel_speed" in str(err.value)


def test_a_mating_start_turned_past_the_contact_heading_is_no_mating_start():
    """At the mating start distance, plates within the lateral tolerance, but 70 deg off facing
    the station: the plates cannot meet; no retry left: the guidance goes on, no mating."""
    robot = Pose2D(MATING_X + 0.03 * math.cos(math.radians(70)), 0.0, math.pi + math.radians(70))
    w = World(robot=robot, max_retries=0)
    w.sm.start(0, 0.0)
    assert w.step().state != DockingState.MATING


def test_the_re_acquire_turn_turns_in_bursts_the_motors_can_do():
    """The markers lost with the robot turned 90 deg away, no blind leg: the re-acquire turn
    asks each wheel for at least min_wheel_speed, and stops to look after each step."""
    w = World(robot=Pose2D(0.9, 0.0, math.pi), reacquire_timeout=30.0, blind_time=0.0, blind_distance=0.0)
    w.run(0, until=lambda o: o.state == DockingState.DOCKING_STATION)
    w.robot = Pose2D(w.robot.x, w.robot.y, w.robot.yaw + math.radians(90))
    w.visible = False
    outs = [w.step() for _ in range(60)]
    turning = [o for o in outs if "turning" in o.notice]
    assert turning and any(o.command == Twist2D() for o in turning)          # pauses to look
    p = w.params
    assert off_the_floor([o.command for o in outs], p) == []
    assert abs(wrap_angle(w.robot.bearing_to(0.0, 0.0) - w.robot.yaw)) < math.radians(45)


def test_the_search_waits_for_the_camera_and_looks_first():
    """A camera that has not delivered a frame yet (started late, or dead): the search stands
    still instead of turning past the station unseen; once frames come it looks first, then turns."""
    w = World(robot=Pose2D(0.8, 0.0, 0.0))            # facing away
    w.visible = False
    frames = {"last": -math.inf}
    w.inputs = lambda: World.inputs(w)._replace(last_camera_frame=frames["last"])
    w.sm.start(0, w.now)
    outs = [w.step() for _ in range(30)]
    assert all(o.command == Twist2D() for o in outs)
    assert "no camera frame" in outs[-1].notice
    start = w.now
    w.inputs = lambda: World.inputs(w)._replace(last_camera_frame=w.now)
    drive_until(w, lambda o: abs(o.command.angular) > 0)
    assert w.now - start >= w.params.search_pause - DT


# -- the zone of each motion: turning circle, approach blocked -------------------------------------
FACING_AWAY = Pose2D(1.0, 0.0, 0.0)     # 1 m out on the normal, the station behind: search turns


def test_a_turn_in_place_is_gated_by_the_turning_circle_not_the_dock_zone():
    """Something ahead in the dock zone but clear of the circle the body sweeps: the search turns."""
    w = World(robot=FACING_AWAY)
    w.obstacle = DOCK_ZONE
    w.sm.start(0, w.now)
    out = drive_until(w, lambda o: o.command.angular != 0.0, limit=50)
    assert out.command.linear == 0.0 and not out.waiting_for_obstacle
    w.obstacle = 0                          # (the approach would be blocked by it)
    assert drive_until(w, lambda o: o.result is not None).result == DockingResult.SUCCESS


def test_the_dock_zone_gates_turns_without_the_lidars_turning_circle():
    w = World(robot=FACING_AWAY, lidar_turn_zone=False)
    w.obstacle = DOCK_ZONE
    w.sm.start(0, w.now)
    outs = [w.step() for _ in range(30)]
    assert all(o.command == Twist2D() for o in outs) and outs[-1].waiting_for_obstacle


def test_too_near_something_to_turn_the_robot_backs_away_first_then_turns():
    w = World(robot=FACING_AWAY)
    w.obstacle = TURN_ZONE                  # a wall within the turning circle, nothing behind
    w.sm.start(0, w.now)
    out = drive_until(w, lambda o: o.command.linear < 0.0, limit=50)
    assert out.command.angular == 0.0 and "backing away" in out.notice
    start = w.robot
    drive_until(w, lambda o: start.distance_to(w.robot.x, w.robot.y) > 0.1)
    w.obstacle = 0                          # far enough from it now: the turn (once the ramp ends)
    drive_until(w, lambda o: o.command.angular != 0.0 and o.command.linear == 0.0, limit=50)
    assert drive_until(w, lambda o: o.result is not None).result == DockingResult.SUCCESS


@pytest.mark.parametrize("behind", [True, False])
def test_no_room_to_turn_ends_approach_blocked_in_seconds(behind):
    """The turning circle blocked for good; behind it blocked too, or clear but the back-away
    used up: APPROACH_BLOCKED after turn_blocked_timeout, never the 30 s obstacle timeout."""
    w = World(robot=FACING_AWAY)
    w.obstacle = TURN_ZONE | (UNDOCK_ZONE if behind else 0)
    w.sm.start(0, w.now)
    start, t0 = w.robot, w.now
    out = drive_until(w, lambda o: o.result is not None)
    assert out.result == DockingResult.APPROACH_BLOCKED and "no room to turn" in out.message
    backed = start.distance_to(w.robot.x, w.robot.y)
    if behind:
        assert backed == 0.0 and w.now - t0 <= w.params.turn_blocked_timeout + 1.0
    else:
        assert w.params.turn_backoff_distance - 0.02 <= backed <= w.params.turn_backoff_distance + 0.03
        assert w.now - t0 <= w.params.turn_blocked_timeout + 6.0
    assert all(o.command.angular == 0.0 for o in w.commands)       # it never turned


def test_a_body_in_the_approach_ends_approach_blocked_after_its_limit():
    w = World(robot=Pose2D(1.0, 0.0, math.pi))
    w.sm.start(0, w.now)
    drive_until(w, lambda o: o.state == DockingState.DOCKING_STATION and o.command.linear > 0.0)
    w.obstacle = DOCK_ZONE
    t0 = w.now
    waiting = w.step()
    assert waiting.waiting_for_obstacle and waiting.command == Twist2D()
    out = drive_until(w, lambda o: o.result is not None)
    assert out.result == DockingResult.APPROACH_BLOCKED and "dock zone" in out.message
    assert w.params.approach_blocked_timeout <= w.now - t0 <= w.params.approach_blocked_timeout + 2 * DT


def test_a_body_that_leaves_the_approach_in_time_is_waited_for():
    w = World(robot=Pose2D(1.0, 0.0, math.pi))
    w.sm.start(0, w.now)
    drive_until(w, lambda o: o.state == DockingState.DOCKING_STATION and o.command.linear > 0.0)
    w.obstacle = DOCK_ZONE
    for _ in range(int(0.8 * w.params.approach_blocked_timeout / DT)):
        assert w.step().waiting_for_obstacle
    w.obstacle = 0
    assert drive_until(w, lambda o: o.result is not None).result == DockingResult.SUCCESS


@pytest.mark.parametrize("name, value", [("turn_backoff_distance", -0.1), ("turn_blocked_timeout", 0.0),
                                         ("approach_blocked_timeout", math.nan)])
def test_bad_turn_and_approach_limits_are_refused_by_name(name, value):
    with pytest.raises(ConfigError) as err:
        DockingParams.from_params({name: value}, "~")
    assert "~" + name in str(err.value)


# -- the map's view of the station: where the search looks, STATION_OCCLUDED -----------------------
def test_a_station_in_view_by_the_map_but_unseen_is_occluded_within_seconds():
    """Localised, the station 1.5 m ahead, no marker (a body between): the robot stands and looks,
    then STATION_OCCLUDED after occluded_timeout; it never turns away."""
    w = World(robot=Pose2D(1.5, 0.0, math.pi))
    w.visible, w.localised = False, True
    t0 = w.now
    out = w.run(0)
    assert out.result == DockingResult.STATION_OCCLUDED and "1.5 m ahead" in out.message
    assert w.now - t0 <= w.params.occluded_timeout + 0.5
    assert all(o.command == Twist2D() for o in w.commands)


def test_without_localisation_an_unseen_station_is_searched_for_as_before():
    w = World(robot=Pose2D(1.5, 0.0, math.pi), search_turns=0.5)
    w.visible = False
    out = w.run(0)
    assert out.result == DockingResult.STATION_NOT_FOUND
    assert any(o.command.angular != 0.0 for o in w.commands)


@pytest.mark.parametrize("side, sense", [(1.0, -1.0), (-1.0, 1.0)])
def test_the_search_turns_toward_the_maps_station_by_the_shorter_way(side, sense):
    """The station 90 deg to the robot's right (side +1: the robot at the normal, heading +y turned
    so that the station is on its right): the first turn goes right."""
    w = World(robot=Pose2D(1.0, 0.0, math.pi + side * math.pi / 2))
    w.localised = True
    w.sm.start(0, w.now)
    out = drive_until(w, lambda o: o.command.angular != 0.0, limit=50)
    assert math.copysign(1.0, out.command.angular) == sense
    assert drive_until(w, lambda o: o.result is not None).result == DockingResult.SUCCESS


def test_a_station_seen_while_localised_docks_as_before():
    w = World(robot=Pose2D(1.2, 0.1, math.pi))
    w.localised = True
    assert w.run(0).result == DockingResult.SUCCESS


@pytest.mark.parametrize("name, value", [("map_view_angle", 0.0), ("map_view_distance", -1.0),
                                         ("occluded_timeout", math.inf), ("map_face_angle", 2.0)])
def test_bad_map_view_parameters_are_refused_by_name(name, value):
    with pytest.raises(ConfigError) as err:
        DockingParams.from_params({name: value}, "~")
    assert "~" + name in str(err.value)


@pytest.mark.parametrize("code", [15])
def test_an_unknown_lidar_waits_the_obstacle_timeout_not_the_short_limits(code):
    """15 (every zone and the unknown bit) is what a silent or blind lidar gives: the approach
    waits obstacle_timeout (no APPROACH_BLOCKED after 5 s, no back-away), then OBSTACLE_TIMEOUT."""
    w = World(robot=Pose2D(1.0, 0.0, math.pi), obstacle_timeout=8.0)
    w.sm.start(0, w.now)
    drive_until(w, lambda o: o.state == DockingState.DOCKING_STATION and o.command.linear > 0.0)
    w.obstacle = code
    t0 = w.now
    out = drive_until(w, lambda o: o.result is not None)
    assert out.result == DockingResult.OBSTACLE_TIMEOUT and w.now - t0 >= 8.0
    assert all(o.command.linear >= 0.0 for o in w.commands)


def test_a_real_body_in_every_zone_is_approach_blocked_in_seconds():
    """7 (a corner: walls in every zone, measured) is a body in the way, not an unknown lidar."""
    w = World(robot=Pose2D(1.0, 0.0, math.pi))
    w.sm.start(0, w.now)
    drive_until(w, lambda o: o.state == DockingState.DOCKING_STATION and o.command.linear > 0.0)
    w.obstacle = 7
    t0 = w.now
    out = drive_until(w, lambda o: o.result is not None)
    assert out.result == DockingResult.APPROACH_BLOCKED
    assert w.now - t0 <= w.params.approach_blocked_timeout + 2 * DT


def test_a_robot_at_the_faces_depth_turned_away_from_it_is_no_mating_start():
    """Beside the face's edge, 115 deg off facing the station (mid-curve from a start beside it):
    no retry backing off into whatever is behind; the guidance goes on and docks."""
    robot = Pose2D(MATING_X + 0.05, -0.19, math.pi - math.radians(115))
    w = World(robot=robot)
    w.endstop = False
    w.last_seen = w.last_centre = 0.0                # seen a moment ago
    w.sm.start(0, w.now)
    outs = [w.step() for _ in range(30)]
    assert not any("retry" in o.notice for o in outs)
    assert drive_until(w, lambda o: o.result is not None).result == DockingResult.SUCCESS
