# Parameters of cmd_vel_watchdog (private namespace): the last node before the motor driver,
# between the mux output cmd_vel_mux and cmd_vel. Units in the comments; ROS time (the simulated
# clock in simulation). Every name is checked at start-up: a misspelt or out-of-range one stops
# the node with its name. (diagnostic_period, s, is diagnostic_updater's own private parameter
# and is accepted too.)
#
# A zero reaches cmd_vel at most timeout + 1/check_rate after the last command (0.35 s here,
# plus the message latency); the node refuses values that make this more than 0.5 s (the
# convention of diff_drive_controller's cmd_vel_timeout and twist_mux's timeouts). The docking
# core and move_base (controller_frequency) send at 10 Hz: a timeout of 0.3 s trips only when
# two messages in a row are missing. A teleop node must publish continuously (e.g.
# teleop_twist_keyboard _repeat_rate:=10, teleop_twist_joy's autorepeat), not only on key events.
#
# Generated from the parameter dataclasses by `python3 -m leela_docking.config_files --write`:
# change a default there, not here (leela_docking/config_files.py names the classes).

timeout: 0.3                   # s, a command older than this is stale: zero is commanded
check_rate: 20.0               # Hz, staleness checks; while stale the zero is repeated at this rate
                               #   (a dropped message or a restarted motor driver still gets it)
warn_throttle: 5.0             # s, at most one warning of a kind (timeouts, rejected commands) per
                               #   period
# A dead or hung docking core keeps the mux on its input and would mask teleop and move_base:
# when the mux output has been silent this long while it selects release_input, the watchdog
# selects fallback_input (the core, if it comes back, ends its goal MUX_UNAVAILABLE).
release_after: 2.0             # s of silence on the mux output (the core publishes at 10 Hz while
                               #   it holds the mux); 0 = never
release_input: cmd_vel_docking # the mux input taken over by the docking core
fallback_input: cmd_vel_nav    # the mux input handed back to
mux_service: mux_cmdvel/select # topic_tools mux's select service
