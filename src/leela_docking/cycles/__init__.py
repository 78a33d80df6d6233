"""The dock -> charge -> undock test cycle of nodes/leela_docking_testing and its run records,
which the robot, the ROS simulation and the lockstep verifier all write. Plain Python.
"""
