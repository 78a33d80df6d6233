# Parameters of cmd_vel_standby (private namespace): the fail-safe for a cmd_vel_watchdog that is
# killed (until roslaunch respawns it) or hung (SIGSTOP). It publishes nothing while another node
# speaks on cmd_vel or the watchdog's heartbeat comes; after silence_timeout of wall time with
# neither it publishes a zero Twist on cmd_vel at rate, and falls silent again as soon as another
# node is heard. Both are wall time (monotonic): ROS time may stop. A zero reaches cmd_vel at
# most silence_timeout + 1/rate (0.3 s here) after the watchdog's last sign of life, plus the
# message latency; the node refuses values that make it more than 0.5 s. Every name is checked
# at start-up: a misspelt or out-of-range one stops the node with its name. (diagnostic_period,
# s, is diagnostic_updater's own private parameter and is accepted too.)
#
# Generated from the parameter dataclasses by `python3 -m leela_docking.params.config_files --write`:
# change a default there, not here (leela_docking/params/config_files.py names the classes).

# cmd_vel alone is no sign of life: while the watchdog forwards a slow sender (10 Hz of ROS
# time at a quarter of real time) it publishes only every 0.4 s of wall time. Its heartbeat
# comes at every check (20 Hz of wall time, or faster), whatever it forwards.
# silence_timeout + 1/rate must be <= 0.5 s: 0.3 s leaves 0.2 s for latency and scheduling.
silence_timeout: 0.25          # s of wall time with neither a cmd_vel message of another node
                               #   nor a watchdog heartbeat: zero is commanded (>= 0.1)
rate: 20.0                     # Hz of wall time, the checks; while standing in, the zero is
                               #   repeated at this rate
heartbeat_topic: cmd_vel_watchdog/heartbeat # std_msgs/Empty, one per watchdog check
