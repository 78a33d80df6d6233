"""leela_docking: autonomous docking of a differential-drive robot to a charging station.

The modules of this package are the pure core (no rospy): nodes in ``nodes/`` translate ROS
messages, parameters and timers to them. See docs/architecture.md for the data flow.
"""
