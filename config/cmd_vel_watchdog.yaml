# Parameters of cmd_vel_watchdog (private namespace): the last node before the motor driver,
# between the mux output cmd_vel_mux and cmd_vel. Units in the comments; timeout is ROS time (the
# simulated clock in simulation), wall_timeout the monotonic wall clock: a command is fresh only
# while it is fresh on both, so ROS time that stops (use_sim_time true, no /clock) stops the robot
# too. Every name is checked at start-up: a misspelt or out-of-range one stops the node with its
# name. (diagnostic_period, s, is diagnostic_updater's own private parameter and is accepted too.)
#
# A zero reaches cmd_vel at most timeout + 1/check_rate of ROS time (0.35 s here) and
# wall_timeout + 1/check_rate of wall time (0.45 s) after the last command, plus the message
# latency; the node refuses values that make either more than 0.5 s (the
# convention of diff_drive_controller's cmd_vel_timeout and twist_mux's timeouts). The docking
# core and move_base (controller_frequency) send at 10 Hz: a timeout of 0.3 s trips only when
# two messages in a row are missing. A teleop node must publish continuously (e.g.
# teleop_twist_keyboard _repeat_rate:=10, teleop_twist_joy's autorepeat), not only on key events.
#
# Generated from the parameter dataclasses by `python3 -m leela_docking.params.config_files --write`:
# change a default there, not here (leela_docking/params/config_files.py names the classes).

timeout: 0.3                   # s, a command older than this is stale: zero is commanded
# The backstop for a ROS time that stops (/use_sim_time true and no /clock, a stalled
# simulator): a command older than this by the monotonic wall clock is stale too, whatever ROS
# time says. timeout binds first whenever ROS time runs at least 0.75 (timeout/wall_timeout)
# of real time: always on a robot (ROS time is wall time), and at real_time_factor 4. Slower,
# the 10 Hz (ROS time) of the docking core and move_base still get no zero between their
# messages down to 0.25 of real time (one missing message tolerated down to 0.5).
# wall_timeout + 1/check_rate must be <= 0.5 s: 0.4 s leaves 50 ms for the message latency.
wall_timeout: 0.4              # s of wall time (monotonic), >= timeout
check_rate: 20.0               # Hz, staleness checks; while stale the zero is repeated at this rate
                               #   (a dropped message or a restarted motor driver still gets it)
warn_throttle: 5.0             # s of wall time, at most one warning of a kind (timeouts, rejected
                               #   commands) per period
# A dead or hung docking core keeps the mux on its input and would mask teleop and move_base:
# when the mux output has been silent this long while it selects release_input, the watchdog
# selects fallback_input (the core, if it comes back, ends its goal MUX_UNAVAILABLE).
release_after: 2.0             # s of silence on the mux output, of ROS and of wall time (the core
                               #   publishes at 10 Hz while it holds the mux); 0 = never
release_input: cmd_vel_docking # the mux input taken over by the docking core
fallback_input: cmd_vel_nav    # the mux input handed back to
mux_service: mux_cmdvel/select # topic_tools mux's select service
