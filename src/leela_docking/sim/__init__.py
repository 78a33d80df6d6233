"""The simulator's physics, sensors and stand-ins (SPEC 6), kept apart from the docking logic.

Plain Python + numpy, no rospy: ``nodes/leela_simulator``, ``nodes/fake_marker`` and
``nodes/fake_move_base`` only translate ROS parameters, topics and timers to these modules.
"""
